"""``B`` independent light worlds, each with one differential-drive robot with light sensors."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Self

import torch
from torch import Tensor, nn

from neotorch.angles import wrap_angle
from neotorch.neotaxis.robot import SensorFrame
from sims import random
from sims.drive import DifferentialDrive, arc_step
from sims.lights import LightBank, LightSpec
from sims.sensors import FULL_SCALE, LightSensors, quantise

__all__ = ["LightWorld"]

_STREAMS = (random.SENSOR_NOISE, random.WHEEL_NOISE, random.SAMPLE_JITTER)
_DEFAULT_DRIVE = DifferentialDrive()
_DEFAULT_SENSORS = LightSensors()


class LightWorld(nn.Module):
    """``B`` worlds stepped together: a robot in a plane lit by ``L`` point lights, per world.

    The worlds share the robot's geometry and the sensor model; everything else (lights, seeds, poses,
    clocks) is per world, and no world's motion or noise depends on any other world or on ``B``.

    **State** (buffers, one row per world):

    ===============  ===========  ========================  =====================================
    buffer           shape        units                     range
    ===============  ===========  ========================  =====================================
    ``pose``         ``(B, 3)``   m, m, rad (float64)       heading in ``[-pi, pi)``, 0 along +x,
                                                            counter-clockwise positive
    ``time``         ``(B,)``     s of simulated time       ``>= 0`` (float64)
    ``wheels``       ``(B, 2)``   fraction of max speed     ``[-1, 1]``, ``(left, right)``, held
    ``steps``        ``(B,)``     int64 count               wheel-noise draws so far (calls of step)
    ``samples``      ``(B,)``     int64 count               sensor samples so far
    ``seeds``        ``(B,)``     int64                     any; world ``b``'s random streams
    ===============  ===========  ========================  =====================================

    plus ``initial_pose`` (what :meth:`reset` restores), ``keys`` (the per-world stream keys) and the
    :class:`~sims.lights.LightBank` ``lights``.

    **Dynamics.** :meth:`step` advances every world by ``dt`` seconds with its held wheel command,
    integrated exactly along the arc (see :mod:`sims.drive`); a wheel's ground speed is
    ``command * max_speed``, times ``(1 + wheel_noise * z)`` with ``z`` drawn per wheel per step.

    **Sampling.** :meth:`sample` is the robot's sensor timer: it advances each world by its next sample
    interval, ``max(sample_period + sample_jitter * z, sample_period / 10)`` with ``z`` drawn per sample
    (``z = 0`` without jitter), and then reads the sensors. Jitter varies the time between readings, the
    cause the paper gives for the SOM's spurious readings; the lights keep following simulated time.

    **Sensor model** (see :mod:`sims.sensors`): a reading, in ``[0, 1]`` in steps of 1/255, is
    ``clamp(round(255 (ambient + sum_l I_l(t) max(0, cos phi)**k / (1 + (d/d0)**2)) + sigma z), 0, 255)``
    divided by 255, with ``I_l(t)`` the brightness of light ``l`` at the world's time (see
    :mod:`sims.lights`), ``phi`` the angle between the sensor's axis and the light, ``d`` its distance.

    **Ground truth** for scoring and telemetry (the agent sees none of it): :attr:`true_heading`,
    :meth:`light_angles`, :meth:`lit`, :meth:`switched_on`; :meth:`place_light` moves a light relative
    to where a robot faces.

    **Seeding.** Every random number is a pure function of (world seed, stream, counter, index)
    (:mod:`sims.random`): sensor noise is keyed by the sample count and the sensor, wheel noise by the step
    count and the wheel, jitter by the sample count. The same seeds give the same run bit for bit, and a
    world in a batch runs exactly as it does alone.

    Args:
        lights: per world, the list of its lights (worlds may hold different numbers: shorter lists are
            padded with dark lights).
        seeds: ``B`` integer seeds; default ``0, 1, ..., B - 1``.
        drive: the robot's :class:`~sims.drive.DifferentialDrive`.
        sensors: the :class:`~sims.sensors.LightSensors` model.
        sample_period: nominal seconds between samples; 0.05 (20 Hz) as the paper's robot protocol.
        sample_jitter: standard deviation of the time between samples, seconds; 0 for a perfect timer.
            A few milliseconds models a polled loop.
        initial_pose: ``(3,)`` or ``(B, 3)`` ``(x, y, heading)`` in metres and radians; default the
            origin facing +x.
        device: where the state lives.
        dtype: floating dtype of the readings :meth:`sense` returns (state is always float64).
            ``world.to(dtype)`` (or ``.float()``, ``.half()``, ``.double()``) sets it too and leaves the
            state in float64; ``world.to(device)`` moves everything.

    Example:
        >>> import torch
        >>> lamp = LightSpec(bearing_deg=90.0, distance=1.0, schedule=((0.075, float("inf")),))
        >>> world = LightWorld([[lamp]], seeds=[3])
        >>> world.sample().readings                          # t = 0.05 s: still dark
        tensor([[0.1020, 0.1020, 0.1020, 0.1020]])
        >>> world.sample().readings                          # t = 0.10 s: the lamp is on, on sensor 1
        tensor([[0.1020, 0.5020, 0.1020, 0.1020]])
        >>> world.set_wheels(torch.tensor([[-1.0, 1.0]]))    # spin counter-clockwise
        >>> world.step(torch.pi / 2 / world.drive.nominal_turn_rate)
        >>> world.sense()                                    # the lamp is now ahead
        tensor([[0.5020, 0.1020, 0.1020, 0.1020]])
    """

    seeds: Tensor
    keys: Tensor
    initial_pose: Tensor
    pose: Tensor
    time: Tensor
    wheels: Tensor
    steps: Tensor
    samples: Tensor
    _bearings: Tensor
    _sensor_index: Tensor
    _wheel_index: Tensor
    _jitter_index: Tensor

    def __init__(
        self,
        lights: Sequence[Sequence[LightSpec]],
        seeds: Sequence[int] | Tensor | None = None,
        *,
        drive: DifferentialDrive = _DEFAULT_DRIVE,
        sensors: LightSensors = _DEFAULT_SENSORS,
        sample_period: float = 0.05,
        sample_jitter: float = 0.0,
        initial_pose: Sequence[float] | Tensor | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__()
        if not sample_period > 0:
            raise ValueError(f"sample_period must be > 0 seconds, got {sample_period}")
        if not sample_jitter >= 0:
            raise ValueError(f"sample_jitter must be >= 0 seconds, got {sample_jitter}")
        self.lights = LightBank(lights, device=device)
        batch = self.lights.batch_size
        self.drive = drive
        self.sensor_model = sensors
        self.sample_period = float(sample_period)
        self.sample_jitter = float(sample_jitter)
        self.dtype = dtype if dtype is not None else torch.get_default_dtype()
        seed_tensor = torch.as_tensor(list(range(batch)) if seeds is None else seeds, device=device)
        if seed_tensor.shape != (batch,) or seed_tensor.is_floating_point():
            raise ValueError(f"seeds must be {batch} integers (one per world), got {seed_tensor.tolist()}")
        seed_tensor = seed_tensor.to(torch.int64)
        pose = torch.zeros(batch, 3, dtype=torch.float64, device=device)
        if initial_pose is not None:
            given = torch.as_tensor(initial_pose, dtype=torch.float64, device=device)
            if given.shape not in ((3,), (batch, 3)):
                raise ValueError(
                    f"initial_pose must have shape (3,) or ({batch}, 3), got {tuple(given.shape)}"
                )
            pose += given
        pose[:, 2] = wrap_angle(pose[:, 2], half_turn="negative")
        self.register_buffer("seeds", seed_tensor)
        self.register_buffer("keys", torch.stack([random.stream_key(seed_tensor, s) for s in _STREAMS], -1))
        self.register_buffer("initial_pose", pose)
        self.register_buffer("pose", pose.clone())
        self.register_buffer("time", torch.zeros(batch, dtype=torch.float64, device=device))
        self.register_buffer("wheels", torch.zeros(batch, 2, dtype=torch.float64, device=device))
        self.register_buffer("steps", torch.zeros(batch, dtype=torch.int64, device=device))
        self.register_buffer("samples", torch.zeros(batch, dtype=torch.int64, device=device))
        self.register_buffer("_bearings", sensors.bearings(device), persistent=False)
        self.register_buffer("_sensor_index", torch.arange(sensors.sensors, device=device), persistent=False)
        self.register_buffer("_wheel_index", torch.arange(2, device=device), persistent=False)
        self.register_buffer(
            "_jitter_index", torch.zeros(1, dtype=torch.int64, device=device), persistent=False
        )

    def _apply(self, fn: Callable[[Tensor], Tensor], recurse: bool = True) -> Self:
        # a floating dtype change (.to(dtype), .float(), .half(), .double()) is the readings' dtype: the
        # pose, the clock and the lights stay float64 and only follow a change of device
        device = self.time.device
        wide, narrow = (fn(torch.zeros((), dtype=dtype, device=device)) for dtype in (torch.float64, torch.float32))
        changed = wide if wide.dtype != torch.float64 else narrow if narrow.dtype != torch.float32 else None
        if changed is None:
            super()._apply(fn, recurse)  # type: ignore[no-untyped-call]  # torch leaves _apply unannotated
        else:
            self.dtype = changed.dtype
            super()._apply(lambda t: t.to(device=changed.device), recurse)  # type: ignore[no-untyped-call]
        return self

    @property
    def batch_size(self) -> int:
        """``B``, the number of worlds."""
        return self.pose.shape[0]

    @property
    def sensors(self) -> int:
        """Light sensors per robot."""
        return self.sensor_model.sensors

    @property
    def sensor_bearings(self) -> Tensor:
        """``(sensors,)`` float64, radians counter-clockwise from the heading."""
        return self._bearings

    @property
    def true_heading(self) -> Tensor:
        """``(B,)`` float64 ground-truth headings in ``[-pi, pi)`` (for scoring; the agent has none)."""
        return self.pose[:, 2]

    @torch.no_grad()
    def reset(self) -> None:
        """Back to the initial poses at time 0, wheels stopped, counters zeroed (the same run follows)."""
        self.pose.copy_(self.initial_pose)
        self.time.zero_()
        self.wheels.zero_()
        self.steps.zero_()
        self.samples.zero_()

    @torch.no_grad()
    def set_wheels(self, wheels: Tensor) -> None:
        """Hold the wheel command ``(B, 2)`` ``(left, right)`` in ``[-1, 1]`` until the next one."""
        if wheels.shape != (self.batch_size, 2):
            raise ValueError(f"wheels must have shape ({self.batch_size}, 2), got {tuple(wheels.shape)}")
        if not bool(torch.isfinite(wheels).all()) or bool((wheels.abs() > 1).any()):
            raise ValueError(f"wheel commands must be finite and in [-1, 1], got {wheels.tolist()}")
        self.wheels.copy_(wheels)

    @torch.no_grad()
    def step(self, dt: float | Tensor) -> None:
        """Advance every world by ``dt`` seconds (a float, or ``(B,)`` per world) with the held command."""
        interval = torch.as_tensor(dt, dtype=torch.float64, device=self.time.device).expand(self.batch_size)
        if not bool((interval >= 0).all()) or not bool(torch.isfinite(interval).all()):
            raise ValueError(f"dt must be finite and >= 0 seconds, got {interval.tolist()}")
        self._advance(interval)

    def _advance(self, interval: Tensor) -> None:
        """:meth:`step` by ``(B,)`` float64 seconds known to be valid."""
        speeds = self.wheels * self.drive.max_speed
        if self.drive.wheel_noise > 0:
            z = random.normal(self.keys[:, 1], self.steps, self._wheel_index)
            speeds = speeds * (1.0 + z * self.drive.wheel_noise)
        self.pose.copy_(arc_step(self.pose, speeds, self.drive.wheel_base, interval))
        self.time += interval
        self.steps += 1

    def next_interval(self) -> Tensor:
        """``(B,)`` float64 seconds until each world's next sample (jittered, see the class docstring)."""
        if self.sample_jitter == 0:
            return torch.full_like(self.time, self.sample_period)
        z = random.normal(self.keys[:, 2], self.samples, self._jitter_index)[:, 0]
        return (z * self.sample_jitter + self.sample_period).clamp_min(self.sample_period * 0.1)

    def counts(self) -> Tensor:
        """``(B, sensors)`` float64 A/D counts (integral, ``0..255``) at the present state; no side effects.

        The noise is that of the present sample number, so calling it twice gives the same counts.
        """
        value = self.sensor_model.value(self.pose, self.lights.position, self.lights.brightness(self.time))
        noise_lsb = self.sensor_model.noise_lsb
        noise = random.normal(self.keys[:, 0], self.samples, self._sensor_index) if noise_lsb > 0 else value
        return quantise(value, noise, noise_lsb)

    def sense(self) -> Tensor:
        """``(B, sensors)`` readings, counts / 255 in ``[0, 1]``, in the world's dtype; no side effects."""
        return (self.counts() / float(FULL_SCALE)).to(self.dtype)

    @torch.no_grad()
    def sample(self) -> SensorFrame:
        """Advance to each world's next sample time, read the sensors, and count the sample."""
        self._advance(self.next_interval())
        frame = SensorFrame(readings=self.sense(), timestamp=self.time.clone())
        self.samples += 1
        return frame

    def lit(self) -> Tensor:
        """``(B, L)`` bool: which lights shine now (schedule and flash cycle), for telemetry."""
        return self.lights.lit(self.time)

    def switched_on(self) -> Tensor:
        """``(B, L)`` bool: which lights are switched on now by their schedules (flashing or not)."""
        return self.lights.switched_on(self.time)

    @torch.no_grad()
    def place_light(
        self, light: int, bearing: float | Tensor, distance: float | Tensor, where: Tensor | None = None
    ) -> None:
        """Move light ``light`` to ``bearing`` radians from each robot's present true heading (counter-
        clockwise), ``distance`` metres from it; only in the worlds where ``where`` ``(B,)`` is true.

        For scenarios that place a stimulus relative to where the robot faces when it appears (say, on a
        given sensor, or at least 90 degrees away). ``bearing`` and ``distance`` are floats or ``(B,)``.
        """
        if not 0 <= light < self.lights.lights:
            raise ValueError(f"light must be in [0, {self.lights.lights}), got {light}")
        angle = torch.as_tensor(bearing, dtype=torch.float64, device=self.pose.device) + self.pose[:, 2]
        reach = torch.as_tensor(distance, dtype=torch.float64, device=self.pose.device)
        target = self.pose[:, :2] + reach.unsqueeze(-1) * torch.stack(
            (torch.cos(angle), torch.sin(angle)), -1
        )
        if where is not None:
            target = torch.where(where.unsqueeze(-1), target, self.lights.position[:, light])
        self.lights.position[:, light] = target

    def light_angles(self) -> Tensor:
        """``(B, L)`` float64 radians in ``[-pi, pi)``: each light's direction from the robot, relative to
        its true heading (positive: to the left). For scoring turns."""
        offset = self.lights.position - self.pose[:, None, :2]
        return wrap_angle(torch.atan2(offset[..., 1], offset[..., 0]) - self.pose[:, 2:3], half_turn="negative")

    def extra_repr(self) -> str:
        return (
            f"worlds={self.batch_size}, lights={self.lights.lights}, {self.drive}, {self.sensor_model}, "
            f"sample_period={self.sample_period}, sample_jitter={self.sample_jitter}"
        )
