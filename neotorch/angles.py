"""Angles wrapped into one turn: the one function the agent, the simulator and the bridge share.

Angles are counter-clockwise. A wrapped angle lies within half a turn either way; which end of that
interval an exact half turn takes is the ``half_turn`` argument:

* ``"positive"`` (the default): ``(-half, half]``, a half turn is ``+half``. The agent's turns: a
  decision for the sensor behind turns counter-clockwise. Bearings the bridge reports (degrees,
  ``full_turn=360``) are in ``(-180, 180]``.
* ``"negative"``: ``[-half, half)``, a half turn is ``-half``. The simulator's headings and light
  directions (:mod:`sims.drive`, :mod:`sims.world`).

The same function takes a tensor (element-wise) or a float::

    wrapped = ((angle + half) mod full_turn) - half,   then, for "positive", -half becomes +half

where ``mod`` takes the sign of the divisor (``torch.remainder`` for tensors, ``%`` for floats).

Example:
    >>> import torch
    >>> [round(a, 4) for a in wrap_angle(torch.tensor([3 * math.pi / 2, -math.pi, math.pi / 4])).tolist()]
    [-1.5708, 3.1416, 0.7854]
    >>> [round(a, 4) for a in wrap_angle(torch.tensor([math.pi, 7.0]), half_turn="negative").tolist()]
    [-3.1416, 0.7168]
    >>> wrap_angle(270.0, 360.0), wrap_angle(-180.0, 360.0), wrap_angle(-541.0, 360.0)
    (-90.0, 180.0, 179.0)
"""

from __future__ import annotations

import math
from typing import Literal, overload

import torch
from torch import Tensor

__all__ = ["HALF_TURNS", "wrap_angle"]

#: The values of ``half_turn``: the sign an exact half turn takes.
HALF_TURNS = ("positive", "negative")


@overload
def wrap_angle(
    angle: float, full_turn: float = ..., *, half_turn: Literal["positive", "negative"] = ...
) -> float: ...
@overload
def wrap_angle(
    angle: Tensor, full_turn: float = ..., *, half_turn: Literal["positive", "negative"] = ...
) -> Tensor: ...
def wrap_angle(
    angle: float | Tensor, full_turn: float = 2 * math.pi, *, half_turn: Literal["positive", "negative"] = "positive"
) -> float | Tensor:
    """``angle`` wrapped into ``(-full_turn / 2, full_turn / 2]`` (``half_turn="negative"``: ``[-full_turn / 2,
    full_turn / 2)``), in radians by default (``full_turn=360.0`` for degrees).

    Args:
        angle: a float, or a tensor of any shape (wrapped element-wise, same dtype and device).
        full_turn: the size of one turn in the unit of ``angle``.
        half_turn: the sign of an exact half turn, ``"positive"`` or ``"negative"``.
    """
    if half_turn not in HALF_TURNS:
        raise ValueError(f"half_turn: expected one of {', '.join(HALF_TURNS)}, got {half_turn!r}")
    half = full_turn / 2
    if isinstance(angle, Tensor):
        wrapped = torch.remainder(angle + half, full_turn) - half
        if half_turn == "negative":
            return wrapped
        return torch.where(wrapped == -half, torch.full_like(wrapped, half), wrapped)
    number = (float(angle) + half) % full_turn - half
    return half if number == -half and half_turn == "positive" else number
