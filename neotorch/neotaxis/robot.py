"""The robot as the neotaxis agent sees it: a batched :class:`typing.Protocol`.

Anything that reads light sensors with its own clock and drives two wheels is a :class:`Robot`:
the simulated robots of :mod:`sims` (``B`` independent worlds in one tensor) and the serial robot
of :mod:`bridge` (``B = 1``). The agent loop is written against this interface only, so nothing in it
knows which robot it drives.

Conventions, shared by every implementation:

* ``readings``: ``(B, sensors)`` floating point, each the sensor's 8-bit A/D count divided by 255,
  so in ``[0, 1]``.
* ``timestamp``: ``(B,)`` float64, seconds on the robot's own clock (monotonic, unwrapped). Turns and
  settle periods are timed by these timestamps, never by the host's clock.
* ``wheels``: ``(B, 2)`` floating point, ``(left, right)`` as fractions of the maximum wheel speed in
  ``[-1, 1]``; positive drives forwards. The latest command wins and is held until the next one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from torch import Tensor


@dataclass(frozen=True)
class SensorFrame:
    """One sample of every sensor of ``B`` robots.

    Attributes:
        readings: ``(B, sensors)``, A/D counts / 255, in ``[0, 1]``.
        timestamp: ``(B,)`` float64, robot time in seconds at which the sample was taken.
    """

    readings: Tensor
    timestamp: Tensor


@runtime_checkable
class Robot(Protocol):
    """A batch of ``B`` robots with light sensors and differential drive."""

    @property
    def batch_size(self) -> int:
        """``B``, the number of independent robots driven together."""
        ...

    @property
    def sensors(self) -> int:
        """Number of light sensors per robot."""
        ...

    @property
    def sensor_bearings(self) -> Tensor:
        """``(sensors,)`` float64: each sensor's direction, radians counter-clockwise from the heading."""
        ...

    def read(self) -> SensorFrame:
        """Wait for and return the next sensor frame (sampled on the robot's own timer)."""
        ...

    def drive(self, wheels: Tensor) -> None:
        """Command wheel speeds ``(B, 2)`` in ``[-1, 1]``; held until the next command."""
        ...

    def stop(self) -> None:
        """Stop both wheels of every robot."""
        ...
