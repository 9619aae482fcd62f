"""Scoring a stage from the robot's motion: the same rule for every row of every experiment.

The observation of a stage is

* ``"turn"`` when the first comparator-driven turn that starts after the stage's event, within the
  stage window, ends facing the light switched on or off at that event: within ``tolerance_deg`` (45)
  of its bearing, measured from the simulator's true heading;
* ``"other"`` when that turn ends facing anything else;
* ``"none"`` when no comparator-driven turn starts in the window.

Scan rotations are not decisions and never appear here. The inputs are the turns of one robot,
:class:`Turn`, extracted from a recording by :func:`turns_of`.

Example:
    >>> turns = [Turn(start=3.4, end=3.9, offsets=(0.1, 2.0))]
    >>> observe(turns, event=3.0, window=4.0, light=0), observe(turns, event=3.0, window=4.0, light=1)
    ('turn', 'other')
    >>> observe(turns, event=4.0, window=4.0, light=0)
    'none'
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from torch import Tensor

__all__ = ["OBSERVATIONS", "Turn", "first_turn", "observe", "turns_of"]

#: The possible observations of a stage.
OBSERVATIONS = ("turn", "none", "other")


@dataclass(frozen=True)
class Turn:
    """One comparator-driven turn of one robot.

    Attributes:
        start: robot time (s) of the frame at which the turn was commanded.
        end: robot time (s) of the frame at which it was stopped.
        offsets: radians, each light's direction from the true heading when the turn ended.
    """

    start: float
    end: float
    offsets: tuple[float, ...]


def first_turn(turns: Sequence[Turn], *, event: float, window: float) -> Turn | None:
    """The first of ``turns`` that starts within ``window`` seconds of ``event`` (``None``: none does)."""
    return next((t for t in sorted(turns, key=lambda t: t.start) if event <= t.start < event + window), None)


def observe(
    turns: Sequence[Turn], *, event: float, window: float, light: int, tolerance_deg: float = 45.0
) -> str:
    """The observation of the stage whose event at ``event`` seconds concerns light ``light``."""
    turn = first_turn(turns, event=event, window=window)
    if turn is None:
        return "none"
    return "turn" if abs(turn.offsets[light]) <= math.radians(tolerance_deg) else "other"


def turns_of(time: Tensor, started: Tensor, done: Tensor, offsets: Tensor) -> list[list[Turn]]:
    """The comparator-driven turns of every robot of a recording.

    Args:
        time: ``(T, B)`` frame timestamps.
        started: ``(T, B)`` bool, a comparator-driven turn was commanded at this frame.
        done: ``(T, B)`` bool, a comparator-driven turn was stopped at this frame.
        offsets: ``(T, B, L)`` each light's angle from the true heading at each frame.

    A turn still running at the last frame ends there.
    """
    frames, robots = time.shape
    result: list[list[Turn]] = []
    for b in range(robots):
        starts = started[:, b].nonzero().flatten().tolist()
        ends = done[:, b].nonzero().flatten().tolist()
        turns = []
        for s in starts:
            e = next((e for e in ends if e > s), frames - 1)
            turns.append(Turn(float(time[s, b]), float(time[e, b]), tuple(offsets[e, b].tolist())))
        result.append(turns)
    return result
