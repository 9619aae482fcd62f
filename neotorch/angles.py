"""Angles wrapped into one turn: the convention shared by the agent, the simulator and the bridge.

Angles are counter-clockwise. A wrapped angle lies in ``(-half, half]`` of a full turn, so a half turn
is ``+half`` (an exact half turn is made counter-clockwise): ``(-pi, pi]`` radians, ``(-180, 180]``
degrees with ``full_turn=360``. The same function takes a tensor (element-wise) or a float::

    wrapped = ((angle + half) mod full_turn) - half,   then -half becomes +half

where ``mod`` takes the sign of the divisor (``torch.remainder`` for tensors, ``%`` for floats).

Example:
    >>> import torch
    >>> [round(a, 4) for a in wrap_angle(torch.tensor([3 * math.pi / 2, -math.pi, math.pi / 4])).tolist()]
    [-1.5708, 3.1416, 0.7854]
    >>> wrap_angle(270.0, 360.0), wrap_angle(-180.0, 360.0), wrap_angle(-541.0, 360.0)
    (-90.0, 180.0, 179.0)
"""

from __future__ import annotations

import math
from typing import overload

import torch
from torch import Tensor

__all__ = ["wrap_angle"]

@overload
def wrap_angle(angle: float, full_turn: float = ...) -> float: ...
@overload
def wrap_angle(angle: Tensor, full_turn: float = ...) -> Tensor: ...
def wrap_angle(angle: float | Tensor, full_turn: float = 2 * math.pi) -> float | Tensor:
    """``angle`` wrapped into ``(-full_turn / 2, full_turn / 2]`` (radians by default; ``360.0`` for degrees).

    Args:
        angle: a float, or a tensor of any shape (wrapped element-wise, same dtype and device).
        full_turn: the size of one turn in the unit of ``angle``.
    """
    half = full_turn / 2
    if isinstance(angle, Tensor):
        wrapped = torch.remainder(angle + half, full_turn) - half
        return torch.where(wrapped == -half, torch.full_like(wrapped, half), wrapped)
    number = (float(angle) + half) % full_turn - half
    return half if number == -half else number
