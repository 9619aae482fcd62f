"""Differential-drive kinematics with exact arc integration.

A robot with two wheels ``wheel_base`` metres apart, driven at ground speeds ``v_l`` and ``v_r`` (m/s),
moves with forward speed and turn rate::

    v     = (v_r + v_l) / 2
    omega = (v_r - v_l) / wheel_base          (counter-clockwise positive)

For wheel speeds held constant over a step ``dt`` the motion is an arc of a circle, integrated exactly
(no Euler error): with the turn ``dtheta = omega dt``, the robot moves along the chord of the arc,
whose length is ``v dt sinc(dtheta / 2)`` (``sinc(x) = sin(x) / x``, ``sinc(0) = 1``) and whose
direction is the mean heading ``theta + dtheta / 2``::

    x'     = x + v dt sinc(dtheta / 2) cos(theta + dtheta / 2)
    y'     = y + v dt sinc(dtheta / 2) sin(theta + dtheta / 2)
    theta' = wrap(theta + dtheta)                     (wrap into [-pi, pi): neotorch.angles.wrap_angle)

This one formula is the straight line when ``v_l = v_r`` (``dtheta = 0``) and rotation in place when
``v_l = -v_r`` (``v = 0``), with no branch and no division by a small ``omega``.

Example:
    >>> import math, torch
    >>> pose = torch.zeros(1, 3, dtype=torch.float64)
    >>> speeds = torch.tensor([[-0.1, 0.1]], dtype=torch.float64)      # spin counter-clockwise
    >>> drive = DifferentialDrive(wheel_base=0.1, max_speed=0.1)
    >>> quarter = math.pi / 2 / drive.nominal_turn_rate                # seconds to turn 90 degrees
    >>> out = arc_step(pose, speeds, drive.wheel_base, torch.tensor([quarter], dtype=torch.float64))
    >>> [round(v, 6) for v in out[0].tolist()]
    [0.0, 0.0, 1.570796]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from neotorch.angles import wrap_angle

__all__ = ["DifferentialDrive", "arc_step"]


def arc_step(pose: Tensor, speeds: Tensor, wheel_base: float, dt: Tensor) -> Tensor:
    """The pose after ``dt`` seconds at constant wheel speeds, integrated exactly along the arc.

    Args:
        pose: ``(B, 3)`` float64 ``(x, y, heading)``, metres and radians.
        speeds: ``(B, 2)`` float64 ground speeds ``(left, right)`` of the wheels, m/s.
        wheel_base: distance between the wheels, metres.
        dt: ``(B,)`` float64 seconds, ``>= 0``.

    Returns:
        ``(B, 3)`` float64, the new pose, heading wrapped into ``[-pi, pi)``.
    """
    left, right = speeds[:, 0], speeds[:, 1]
    forward = (left + right) * 0.5
    turn = (right - left) * (dt / wheel_base)
    chord = forward * dt * torch.sinc(turn * (0.5 / math.pi))
    mean_heading = pose[:, 2] + turn * 0.5
    return torch.stack(
        (
            pose[:, 0] + chord * torch.cos(mean_heading),
            pose[:, 1] + chord * torch.sin(mean_heading),
            wrap_angle(pose[:, 2] + turn, half_turn="negative"),
        ),
        dim=1,
    )


@dataclass(frozen=True)
class DifferentialDrive:
    """The robot's drive: geometry, speed limit and wheel-speed noise.

    Wheel commands are fractions of ``max_speed`` in ``[-1, 1]``. With ``wheel_noise = sigma`` each
    wheel's ground speed over a step is ``command * max_speed * (1 + sigma * z)`` with ``z`` a standard
    normal drawn per wheel per step: the error is proportional to the commanded speed, so a stopped
    robot stays put.

    Args:
        wheel_base: metres between the wheels. The paper's Fischer Technik robot: about 0.12.
        max_speed: ground speed of a wheel at command 1, m/s.
        wheel_noise: relative standard deviation of each wheel's speed per step; 0.02-0.1 is a
            plausible range for small geared DC motors without encoders.
    """

    wheel_base: float = 0.12
    max_speed: float = 0.2
    wheel_noise: float = 0.0

    def __post_init__(self) -> None:
        if not (self.wheel_base > 0 and math.isfinite(self.wheel_base)):
            raise ValueError(f"wheel_base must be a positive number of metres, got {self.wheel_base}")
        if not (self.max_speed > 0 and math.isfinite(self.max_speed)):
            raise ValueError(f"max_speed must be a positive speed in m/s, got {self.max_speed}")
        if not (0 <= self.wheel_noise < 1):
            raise ValueError(f"wheel_noise must be in [0, 1), got {self.wheel_noise}")

    @property
    def nominal_turn_rate(self) -> float:
        """Turn rate in rad/s, counter-clockwise, at wheels ``(-1, +1)``: ``2 max_speed / wheel_base``.

        An agent without encoders times open-loop turns by it: turning by ``a`` radians takes
        ``|a| / nominal_turn_rate`` seconds at wheels ``(-sign(a), +sign(a))``.

        >>> round(DifferentialDrive(wheel_base=0.12, max_speed=0.2).nominal_turn_rate, 4)
        3.3333
        """
        return 2.0 * self.max_speed / self.wheel_base
