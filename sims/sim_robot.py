"""The simulated robot: :class:`neotorch.neotaxis.Robot` over a :class:`~sims.world.LightWorld`."""

from __future__ import annotations

import torch
from torch import Tensor

from neotorch.neotaxis.robot import SensorFrame
from sims.world import LightWorld

__all__ = ["SimRobot"]


class SimRobot:
    """``B`` simulated robots, one per world of a :class:`~sims.world.LightWorld`.

    :meth:`read` is the robot's sensor timer: it advances each world to its next sample time (every
    ``world.sample_period`` seconds, 0.05 by default, varied by the world's sampling jitter), moving the
    robot with the held wheel command on the way, and returns that sample with the world's clock as the
    timestamp. :meth:`drive` and :meth:`stop` change the held command and take no time: simulated time
    passes only in :meth:`read`, as on a robot whose host reacts faster than its sensor timer.

    The agent has no heading sensor; the ground truth stays in :attr:`world` (``world.true_heading``,
    ``world.light_angles()``, ``world.lit()``) for scoring and telemetry.

    Example:
        >>> from sims.lights import LightSpec
        >>> robot = SimRobot(LightWorld([[LightSpec(bearing_deg=0.0, distance=1.0)]] * 2))
        >>> frame = robot.read()
        >>> frame.readings.shape, frame.timestamp.tolist()
        (torch.Size([2, 4]), [0.05, 0.05])
        >>> robot.drive(torch.tensor([[-1.0, 1.0], [0.0, 0.0]]))
        >>> round(robot.turn_rate, 4)
        3.3333
    """

    def __init__(self, world: LightWorld) -> None:
        self.world = world

    @property
    def batch_size(self) -> int:
        """``B``, the number of robots (worlds)."""
        return self.world.batch_size

    @property
    def sensors(self) -> int:
        """Light sensors per robot."""
        return self.world.sensors

    @property
    def sensor_bearings(self) -> Tensor:
        """``(sensors,)`` float64: each sensor's direction, radians counter-clockwise from the heading."""
        return self.world.sensor_bearings

    @property
    def turn_rate(self) -> float:
        """Nominal turn rate, rad/s counter-clockwise at wheels ``(-1, +1)``: ``2 max_speed / wheel_base``.

        Turning by ``a`` radians open loop takes ``|a| / turn_rate`` seconds; with wheel noise the real
        turn differs from it.
        """
        return self.world.drive.nominal_turn_rate

    def read(self) -> SensorFrame:
        """Advance to each robot's next sample time and return that sample."""
        return self.world.sample()

    def drive(self, wheels: Tensor) -> None:
        """Hold the wheel command ``(B, 2)`` ``(left, right)`` in ``[-1, 1]``."""
        self.world.set_wheels(wheels.to(torch.float64))

    def stop(self) -> None:
        """Stop both wheels of every robot."""
        self.world.set_wheels(torch.zeros_like(self.world.wheels))

    def __repr__(self) -> str:
        return f"SimRobot(batch_size={self.batch_size}, turn_rate={self.turn_rate:.4g} rad/s)"
