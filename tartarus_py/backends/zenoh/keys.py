"""Every zenoh key expression of a run, built in one place (docs/zenoh.md).

tartarus/<run>/node/<id>/rx/<src>  node <id>'s inbox, frames from node <src>: its neighbours'
                                   broadcasts and unicasts (a node listens on .../rx/*)
tartarus/<run>/node/<id>/now/<src> the same for frames <id> answers at once (a hello: they
                                   wake the node; inbox.py)
tartarus/<run>/topo/<id>           node <id>'s share of each topology epoch (controller only;
                                   also a queryable, which node <id> alone may ask)
tartarus/<run>/ctl                 go / quiesce / collect / stop / beat (controller only)
tartarus/<run>/status/<id>         a node's signed readiness, heartbeat, solved / hosted changes
tartarus/<run>/report/<id>         a node's final counters
tartarus/<run>/alive/<id>          a node's liveliness token (a hint for observers: the
                                   controller believes signed statuses only)
tartarus/<run>/spec                the run's parameters (controller's queryable)
tartarus/<run>/watch               the controller's snapshots for observers (watch.py)
tartarus/<run>/join                where a node that joins from elsewhere asks for its id
                                   (controller's queryable; tartarus/*/join finds waiting runs)
tartarus/<run>/join/<id>           where it claims id <id> under node accounts: the router
                                   lets only node-<id> ask there

The sender is part of every key a node puts on, so a router rule can let node i put only on
keys ending in i (session.py, the node ACL), and a receiver refuses a frame whose signed
sender is not its key's (docs/zenoh.md, "Frames and identities").
"""

from __future__ import annotations

import re

__all__ = ["Keys", "valid_run_id"]

_RUN = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


def valid_run_id(run: str) -> bool:
    """Run ids go inside key expressions: no '/', '*', '$', '#', '?' or spaces."""
    return bool(_RUN.match(run))


class Keys:
    """The key expressions of run `run`."""

    JOIN_ALL = "tartarus/*/join"

    def __init__(self, run: str) -> None:
        if not valid_run_id(run):
            raise ValueError(f"run id {run!r} must be 1-64 letters, digits, '.', '_' or '-'")
        self.run = run
        self.root = f"tartarus/{run}"
        self.topo_all = f"{self.root}/topo/*"
        self.ctl = f"{self.root}/ctl"
        self.status_all = f"{self.root}/status/*"
        self.report_all = f"{self.root}/report/*"
        self.alive_all = f"{self.root}/alive/*"
        self.spec = f"{self.root}/spec"
        self.join = f"{self.root}/join"
        self.watch = f"{self.root}/watch"
        self.join_ids = f"{self.root}/join/*"

    def topo(self, node: int) -> str:
        """Node `node`'s share of the topology epochs."""
        return f"{self.root}/topo/{node}"

    def join_as(self, node: int) -> str:
        """Where a node claims id `node` (under node accounts only node-<id> may ask)."""
        return f"{self.root}/join/{node}"

    def rx(self, node: int, src: int) -> str:
        """Where node `src` puts a frame for node `node`."""
        return f"{self.root}/node/{node}/rx/{src}"

    def inbox(self, node: int) -> str:
        """What node `node` listens on: frames from every sender."""
        return f"{self.root}/node/{node}/rx/*"

    def now(self, node: int, src: int) -> str:
        """Where node `src` puts a frame that node `node` answers at once."""
        return f"{self.root}/node/{node}/now/{src}"

    def prompt_inbox(self, node: int) -> str:
        """What node `node` listens on for frames it answers at once."""
        return f"{self.root}/node/{node}/now/*"

    def status(self, node: int) -> str:
        return f"{self.root}/status/{node}"

    def report(self, node: int) -> str:
        return f"{self.root}/report/{node}"

    def alive(self, node: int) -> str:
        return f"{self.root}/alive/{node}"

    @staticmethod
    def node_of(key: str) -> int | None:
        """The node id that ends a key ('.../status/<id>', '.../rx/<src>'), else None. Only
        ASCII digits of at most 10 are ids ('³'.isdigit() is true, and int('³') raises)."""
        last = key.rpartition("/")[2]
        if 0 < len(last) <= 10 and last.isascii() and last.isdigit():
            return int(last)
        return None

    @staticmethod
    def run_of(key: str) -> str:
        """The run id of a 'tartarus/<run>/...' key."""
        parts = key.split("/")
        return parts[1] if len(parts) > 1 else ""
