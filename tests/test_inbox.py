"""The zenoh node's receive path (tartarus_py/backends/zenoh/inbox.py), over a real router."""

from __future__ import annotations

import time

import pytest

from tartarus_py.backends.zenoh.inbox import Inbox
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.session import (
    client_config,
    open_session,
    router_config,
    router_locators,
)
from tartarus_py.config import ZenohSettings
from tartarus_py.core.wire import Wire
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.nodes import Controller
from tartarus_py.ipm.messages import Hello, HelloReply, Migrate

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow


def test_only_types_a_receiver_answers_at_once_are_prompt():
    assert OrGateSharing.wire.prompt == frozenset({Hello})
    assert not {Controller, HelloReply, Migrate} & OrGateSharing.wire.prompt
    assert Wire(Controller).prompt == frozenset()


def _take(inbox, want, seconds=10.0):
    got, end = [], time.monotonic() + seconds
    while len(got) < want and time.monotonic() < end:
        f = inbox.frame()
        if f is None:
            inbox.wait(0.05)
        else:
            got.append(f)
    return got


def test_frames_wait_in_order_answered_ones_first_and_control_wakes_the_loop():
    keys = Keys("r1")
    with open_session(router_config(ZenohSettings(listen="tcp/127.0.0.1:0"))) as r:
        loc = router_locators(r)[0]
        z = ZenohSettings()
        with (
            open_session(client_config(z, loc), joining=loc) as a,
            open_session(client_config(z, loc), joining=loc) as b,
        ):
            inbox = Inbox(b, keys, 3, ("ctl", "topo"))
            try:
                time.sleep(0.3)  # the subscriptions reach the router
                for i in range(5):
                    a.put(keys.rx(3, 7), b"data%d" % i)
                time.sleep(0.3)  # queued in the channel, the loop not told
                a.put(keys.now(3, 9), b"hello")
                # A control frame ends a long wait (a bound, not a timing: no hang).
                a.put(keys.ctl, b"go")
                end = time.monotonic() + 10
                while not inbox.cq and time.monotonic() < end:
                    inbox.wait(30.0)
                assert inbox.control() == ("ctl", b"go") and inbox.control() is None
                got = _take(inbox, 6)
                # The answered frame first, then the rest in the order they were sent, each
                # with the sender its key names.
                assert got == [(b"hello", 9)] + [(b"data%d" % i, 7) for i in range(5)]
                # A key that names no sender: -1, which no envelope matches (refused as
                # `source` by the interpreter); another node's inbox is never seen.
                a.put(keys.rx(3, 7) + "x", b"odd")
                a.put(keys.rx(4, 7), b"not ours")
                a.put(keys.topo(3), b"epochs")
                assert _take(inbox, 2, seconds=1.0) == [(b"odd", -1)]
                assert inbox.control() == ("topo", b"epochs")
            finally:
                inbox.close()
