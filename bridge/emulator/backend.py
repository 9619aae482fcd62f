"""The seam between the emulator's front (port, pacing, speed, faults, recording) and the robot behind it.

A robot behind the emulated port is anything with :class:`RobotBackend`'s three methods: it is told
the host bytes that arrived and the robot time they arrived, is asked what it transmitted up to a
robot time, and reports the ground truth of the world at each of its sampling instants. The Python
robot (:class:`~bridge.emulator.simulated.SimulatedRobot`: the reference :class:`~bridge.protocol.RobotLink`
in a simulated light world) is one; a 68HC11 board model running the firmware, which produces its
bytes itself as cycle-timed serial traffic, is another.

Robot time is in seconds since the robot's power-on, the clock of its frames' timestamps; the
front calls with non-decreasing times and never skips a :meth:`RobotBackend.advance` to a time it
then passes to :meth:`RobotBackend.receive`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

__all__ = ["RobotBackend", "Truth"]


@dataclass(frozen=True)
class Truth:
    """The simulated world at one sampling instant, for the ``--record`` file.

    Attributes:
        robot_ms: the robot time of the sample, ms since power-on (not wrapped).
        heading_deg: the robot's true heading, degrees counter-clockwise, in ``[-180, 180)``.
        lights: per light, whether it shines at that instant.
        wheels: ``(left, right)`` wheel speeds in force from that instant on (after a watchdog trip
            at it), fractions of full speed.
    """

    robot_ms: int
    heading_deg: float
    lights: tuple[bool, ...]
    wheels: tuple[float, float]


@runtime_checkable
class RobotBackend(Protocol):
    """A robot behind the emulated serial port."""

    def receive(self, data: bytes, t: float) -> None:
        """Host bytes ``data`` arrived at the robot's serial input at robot time ``t`` (s)."""
        ...

    def advance(self, t: float) -> bytes:
        """Run the robot until robot time ``t`` (s); the bytes it transmitted since the last call."""
        ...

    def truths(self) -> list[Truth]:
        """The ground truth at each sampling instant since the last call, oldest first."""
        ...

    def reset(self) -> None:
        """Power the robot off and on now: it starts again as at power-on (its clock and counters from 0, its
        power-on ``HELLO``, its motors stopped); the world around it stays as it is."""
        ...
