"""The person beside a real robot (`tartarus learn --body nxt --operator`, docs/nxt.md,
"Operator mode"): a real arena's lamp is switched by hand, and a robot is put back at its
start between test episodes. The trainer asks; the operator answers when it is done.

Only for `tartarus learn`'s own robots: in a zenoh swarm a node waiting for a person would
fall silent and be taken for hung.
"""

from __future__ import annotations

import sys
from typing import IO, Protocol

from tartarus_py.core.errors import TartarusError

__all__ = ["NoOperator", "Operator", "TerminalOperator"]


class NoOperator(TartarusError, RuntimeError):
    """Nobody answered (the input ended): the run cannot go on as planned (one line)."""


class Operator(Protocol):
    """Asked by the trainer; returns once the person has done it."""

    def lamp(self, on: bool, iteration: int) -> None: ...
    def place(self, condition: str, episode: int) -> None: ...


class TerminalOperator:
    """Asks on `out` and waits for a line on `into` (a terminal, or a script answering)."""

    def __init__(self, robot: int, into: IO[str] | None = None, out: IO[str] | None = None):
        self.robot, self.into, self.out = robot, into or sys.stdin, out or sys.stdout
        self.asked = 0

    def _ask(self, what: str) -> None:
        self.asked += 1
        print(f"robot {self.robot}: {what}, then press Enter", file=self.out, flush=True)
        if not self.into.readline():  # end of input: nobody will answer
            raise NoOperator(f"robot {self.robot}: no operator answered ({what})")

    def lamp(self, on: bool, iteration: int) -> None:
        self._ask(f"switch the lamp {'ON' if on else 'OFF'} (iteration {iteration})")

    def place(self, condition: str, episode: int) -> None:
        self._ask(f"put the robot at its start for test episode {episode + 1}, light {condition}")
