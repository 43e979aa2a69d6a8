"""backends/zenoh/links.py: which frames a node takes, by the epoch they were sent in."""

from collections import Counter

from tartarus_py.backends.zenoh.control import AHEAD, Share
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.links import KEEP_EPOCHS, Links
from tartarus_py.core.wire import Envelope
from tartarus_py.experiments.rows import LOST


def _links(epochs: int) -> Links:
    links = Links(None, Keys("r"), 0)  # admit() never touches the session
    links.add([Share(epoch=e, node=0, nbrs=[1]) for e in range(epochs)])
    return links


def test_a_frame_from_a_known_epoch_of_a_neighbour_is_taken_once():
    links, rejected = _links(4), Counter()
    env = Envelope(1, 2, 7, -1, None)
    assert links.admit(env, rejected) and not links.admit(env, rejected)
    assert rejected == {"replay": 1}


def test_epochs_the_controller_cannot_have_published_are_a_forgery_not_the_runs_loss():
    links, rejected = _links(4), Counter()  # epochs 0..3 known
    late = max(links.adj) + AHEAD + 1  # a publication still on its way: the run's own loss
    for seq, epoch in enumerate([late, late + 1, 10**12, 2**62], 1):
        assert not links.admit(Envelope(1, epoch, seq, -1, None), rejected)
    assert rejected == {"epoch": 1, "epoch-future": 3}
    assert "epoch-future" not in LOST and "epoch" in LOST
    old = _links(KEEP_EPOCHS + 10)  # epoch 0 forgotten: a frame that waited too long
    assert not old.admit(Envelope(1, 0, 1, -1, None), rejected) and rejected["epoch"] == 2


def test_a_node_keeps_only_its_own_share_of_an_epoch():
    """Each node is sent its own share (topology.py); a share of another node's, however it
    came, teaches it nothing."""
    links = Links(None, Keys("r"), 0)
    links.add([Share(epoch=0, node=1, nbrs=[0, 2]), Share(epoch=1, node=0, nbrs=[2])])
    assert links.adj == {1: frozenset({2})}
