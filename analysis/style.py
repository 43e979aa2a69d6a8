"""One look for every figure tartarus draws (docs/results.md, "Figures").

Every figure is drawn inside `style()`: the same fonts, sizes and grid, from the style file
`STYLE_FILE` (tartarus.mplstyle), which users may apply to their own figures. Colours come from
`PALETTE` (Okabe & Ito's, ordered so that neighbours differ in lightness as well as hue) and
are always paired with a second cue — a marker, a hatch or a line style — so that a figure
printed in grayscale still tells its series apart. Sequential data use `SEQUENTIAL`, whose
lightness rises monotonically.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import matplotlib

__all__ = [
    "HATCHES",
    "LINES",
    "MARKERS",
    "PACKETS",
    "PALETTE",
    "SEQUENTIAL",
    "SOLVED",
    "STYLE_FILE",
    "series",
    "style",
    "styled",
]

F = TypeVar("F", bound=Callable[..., Any])

PALETTE = ("#0072B2", "#E69F00", "#000000", "#56B4E9", "#D55E00", "#009E73", "#CC79A7", "#F0E442")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
LINES = ("-", "--", ":", "-.")
HATCHES = ("", "//", "..", "xx", "\\\\", "++")
SEQUENTIAL = "cividis"
SOLVED = ("#e3e3e3", "#3a3a3a")  # a node: unsolved (light grey), solved (dark grey)
PACKETS = PALETTE[:2] + PALETTE[3:]  # iPkts: every colour but black, which a solved node is

# The rc settings live in a matplotlib style file, so users can draw their own figures in
# the same look: matplotlib.style.use(STYLE_FILE).
STYLE_FILE = Path(__file__).with_name("tartarus.mplstyle")
_RC = matplotlib.rc_params_from_file(str(STYLE_FILE), use_default_template=False)


def series(i: int) -> tuple[str, str]:
    """(colour, marker) of the i-th series of a figure: in grayscale the marker tells it.
    Never black: a figure may mark its chosen ones black (the evolution figure's best)."""
    return PACKETS[i % len(PACKETS)], MARKERS[i % len(MARKERS)]


@contextlib.contextmanager
def style() -> Iterator[None]:
    """Draw inside this: every tartarus figure has the same look."""
    with matplotlib.rc_context(_RC):
        yield


def styled(draw: F) -> F:
    """A figure function that draws inside `style()` (every command's figures use it)."""

    @functools.wraps(draw)
    def inner(*args: Any, **kwargs: Any) -> Any:
        with style():
            return draw(*args, **kwargs)

    return inner  # type: ignore[return-value]
