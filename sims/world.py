"""``B`` independent light worlds, each with one differential-drive robot with light sensors."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, Self, TypeVar

import torch
from torch import Tensor, nn

from neotorch.angles import wrap_angle
from neotorch.neotaxis.robot import SensorFrame
from sims import random
from sims.drive import DifferentialDrive, arc_step
from sims.lights import LightBank, LightSpec
from sims.sensors import FULL_SCALE, LightSensors, quantise

__all__ = ["LightWorld"]

_Model = TypeVar("_Model", DifferentialDrive, LightSensors)
_STREAMS = (random.SENSOR_NOISE, random.WHEEL_NOISE, random.SAMPLE_JITTER)
_DEFAULT_DRIVE = DifferentialDrive()
_DEFAULT_SENSORS = LightSensors()


class LightWorld(nn.Module):
    """``B`` worlds stepped together: a robot in a plane lit by ``L`` point lights, per world.

    The worlds share the robot's geometry (sensor directions and lobe, fall-off, wheel base, speed) and
    the sample period; everything else is per world: lights, seeds, poses, clocks, and the values a
    family of scenarios varies (ambient light, sensor noise, wheel noise, sampling jitter; the lights'
    intensity, placement, schedules and flash cycles are the lights'). No world's motion or noise
    depends on any other world or on ``B``.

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
    ``placed``       ``(B, L)``   int64 count               switch-ons each light has been placed for
    ===============  ===========  ========================  =====================================

    plus ``initial_pose`` (what :meth:`reset` restores), ``keys`` (the per-world stream keys) and the
    :class:`~sims.lights.LightBank` ``lights``.

    **Per-world values** (buffers, ``(B,)`` float64, fixed at construction):

    ================  ==========================  =================================================
    buffer            units                       from
    ================  ==========================  =================================================
    ``ambient``       fraction of full scale      each world's :class:`~sims.sensors.LightSensors`
    ``noise_lsb``     8-bit steps                 each world's :class:`~sims.sensors.LightSensors`
    ``wheel_noise``   relative speed error        each world's :class:`~sims.drive.DifferentialDrive`
    ``sample_jitter`` seconds                     ``sample_jitter``
    ================  ==========================  =================================================

    **Dynamics.** :meth:`step` advances every world by ``dt`` seconds with its held wheel command,
    integrated exactly along the arc (see :mod:`sims.drive`); a wheel's ground speed is
    ``command * max_speed``, times ``(1 + wheel_noise * z)`` with ``z`` drawn per wheel per step.

    **Lights placed relative to the robot** (:attr:`~sims.lights.LightSpec.relative_deg`): at the start
    of every advance (:meth:`step`, :meth:`sample`), a light whose next switch-on comes before the end
    of the advance, or within one ``sample_period`` of now, is moved to ``relative_deg`` from the
    robot's true heading at that moment, ``distance`` from it (as :meth:`place_light` does): it is
    placed where the robot faces at its last sample before it shines.

    **Sampling.** :meth:`sample` is the robot's sensor timer: it advances each world by its next sample
    interval, ``max(sample_period + sample_jitter * z, sample_period / 10)`` with ``z`` drawn per sample
    and ``sample_jitter`` the world's (``z = 0`` without jitter), and then reads the sensors. Jitter
    varies the time between readings, the cause the paper gives for the SOM's spurious readings; the
    lights keep following simulated time.

    **Sensor model** (see :mod:`sims.sensors`): a reading, in ``[0, 1]`` in steps of 1/255, is
    ``clamp(round(255 (ambient + sum_l I_l(t) max(0, cos phi)**k / (1 + (d/d0)**2)) + sigma z), 0, 255)``
    divided by 255, with ``I_l(t)`` the brightness of light ``l`` at the world's time (see
    :mod:`sims.lights`), ``phi`` the angle between the sensor's axis and the light, ``d`` its distance,
    and ``ambient`` and ``sigma`` (``noise_lsb``) the world's.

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
        drive: the robot's :class:`~sims.drive.DifferentialDrive`, or one per world (they may differ in
            ``wheel_noise`` only).
        sensors: the :class:`~sims.sensors.LightSensors` model, or one per world (they may differ in
            ``ambient`` and ``noise_lsb`` only).
        sample_period: nominal seconds between samples; 0.05 (20 Hz) as the paper's robot protocol.
        sample_jitter: standard deviation of the time between samples, seconds, for every world or one
            per world; 0 for a perfect timer. A few milliseconds models a polled loop.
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

    Worlds that differ in their values, and a lamp placed on each robot's right sensor as it comes on:
        >>> beside = LightSpec(relative_deg=-90.0, distance=1.0, schedule=((0.075, float("inf")),))
        >>> pair = LightWorld([[beside]] * 2, sensors=[LightSensors(ambient=a) for a in (0.1, 0.2)],
        ...                   initial_pose=torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
        >>> _ = pair.sample(); (pair.sample().readings * 255).round()
        tensor([[ 26.,  26.,  26., 128.],
                [ 51.,  51.,  51., 153.]])
    """

    seeds: Tensor
    keys: Tensor
    initial_pose: Tensor
    pose: Tensor
    time: Tensor
    wheels: Tensor
    steps: Tensor
    samples: Tensor
    placed: Tensor
    ambient: Tensor
    noise_lsb: Tensor
    wheel_noise: Tensor
    sample_jitter: Tensor
    _bearings: Tensor
    _sensor_index: Tensor
    _wheel_index: Tensor
    _jitter_index: Tensor

    def __init__(
        self,
        lights: Sequence[Sequence[LightSpec]],
        seeds: Sequence[int] | Tensor | None = None,
        *,
        drive: DifferentialDrive | Sequence[DifferentialDrive] = _DEFAULT_DRIVE,
        sensors: LightSensors | Sequence[LightSensors] = _DEFAULT_SENSORS,
        sample_period: float = 0.05,
        sample_jitter: float | Sequence[float] | Tensor = 0.0,
        initial_pose: Sequence[float] | Tensor | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__()
        if not sample_period > 0:
            raise ValueError(f"sample_period must be > 0 seconds, got {sample_period}")
        self.lights = LightBank(lights, device=device)
        batch = self.lights.batch_size
        drives = _per_world("drive", drive, DifferentialDrive, batch, ("wheel_noise",))
        models = _per_world("sensors", sensors, LightSensors, batch, ("ambient", "noise_lsb"))
        #: the geometry every world shares (world 0's model; the per-world values are the buffers)
        self.drive, self.sensor_model = drives[0], models[0]
        self.sample_period = float(sample_period)

        def values(numbers: float | Sequence[float] | Tensor, name: str) -> Tensor:
            given = torch.as_tensor(numbers, dtype=torch.float64, device=device)
            given = given.expand(batch) if given.dim() == 0 else given
            if given.shape != (batch,):
                raise ValueError(
                    f"{name} must be one number or {batch} (one per world), got {given.tolist()}"
                )
            return given.clone()

        jitter = values(sample_jitter, "sample_jitter")
        if not bool((jitter >= 0).all()) or not bool(torch.isfinite(jitter).all()):
            raise ValueError(f"sample_jitter must be >= 0 seconds, got {jitter.tolist()}")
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
        self.register_buffer(
            "placed", torch.zeros(self.lights.relative.shape, dtype=torch.int64, device=device)
        )
        self.register_buffer("ambient", values([m.ambient for m in models], "ambient"), persistent=False)
        self.register_buffer(
            "noise_lsb", values([m.noise_lsb for m in models], "noise_lsb"), persistent=False
        )
        self.register_buffer(
            "wheel_noise", values([d.wheel_noise for d in drives], "wheel_noise"), persistent=False
        )
        self.register_buffer("sample_jitter", jitter, persistent=False)
        # which per-frame work any world needs (the values are fixed for the world's life)
        self._placing = not bool(self.lights.relative.isnan().all())
        self._wheel_noisy = bool((self.wheel_noise > 0).any())
        self._sensor_noisy = bool((self.noise_lsb > 0).any())
        self._jittery = bool((jitter > 0).any())
        self.register_buffer("_bearings", self.sensor_model.bearings(device), persistent=False)
        self.register_buffer(
            "_sensor_index", torch.arange(self.sensor_model.sensors, device=device), persistent=False
        )
        self.register_buffer("_wheel_index", torch.arange(2, device=device), persistent=False)
        self.register_buffer(
            "_jitter_index", torch.zeros(1, dtype=torch.int64, device=device), persistent=False
        )

    def _apply(self, fn: Callable[[Tensor], Tensor], recurse: bool = True) -> Self:
        # a floating dtype change (.to(dtype), .float(), .half(), .double()) is the readings' dtype: the
        # pose, the clock and the lights stay float64 and only follow a change of device
        device = self.time.device
        wide, narrow = (
            fn(torch.zeros((), dtype=dtype, device=device)) for dtype in (torch.float64, torch.float32)
        )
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
        self.placed.zero_()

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
        if self._placing:
            self._place_due(interval)
        speeds = self.wheels * self.drive.max_speed
        if self._wheel_noisy:
            z = random.normal(self.keys[:, 1], self.steps, self._wheel_index)
            speeds = speeds * (1.0 + z * self.wheel_noise.unsqueeze(-1))
        self.pose.copy_(arc_step(self.pose, speeds, self.drive.wheel_base, interval))
        self.time += interval
        self.steps += 1

    def next_interval(self) -> Tensor:
        """``(B,)`` float64 seconds until each world's next sample (jittered, see the class docstring)."""
        if not self._jittery:
            return torch.full_like(self.time, self.sample_period)
        z = random.normal(self.keys[:, 2], self.samples, self._jitter_index)[:, 0]
        return (z * self.sample_jitter + self.sample_period).clamp_min(self.sample_period * 0.1)

    def counts(self) -> Tensor:
        """``(B, sensors)`` float64 A/D counts (integral, ``0..255``) at the present state; no side effects.

        The noise is that of the present sample number, so calling it twice gives the same counts.
        """
        value = self.sensor_model.value(
            self.pose, self.lights.position, self.lights.brightness(self.time), self.ambient
        )
        if not self._sensor_noisy:
            return quantise(value, value, 0.0)
        noise = random.normal(self.keys[:, 0], self.samples, self._sensor_index)
        return quantise(value, noise, self.noise_lsb.unsqueeze(-1))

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

    def _place_due(self, interval: Tensor) -> None:
        """Place the lights whose next switch-on comes within this advance or the next sample period."""
        lights = self.lights
        upcoming = lights.schedule[..., 0].gather(
            -1, self.placed.clamp(max=lights.schedule.shape[2] - 1)[..., None]
        )
        upcoming = upcoming[..., 0].masked_fill(self.placed >= lights.schedule.shape[2], math.inf)
        horizon = self.time + torch.maximum(interval, torch.full_like(interval, self.sample_period))
        due = (upcoming <= horizon.unsqueeze(-1)) & ~lights.relative.isnan()
        if not bool(due.any()):
            return
        for light in due.any(0).nonzero().flatten().tolist():
            self.place_light(light, lights.relative[:, light], lights.reach[:, light], where=due[:, light])
        self.placed += due.long()

    def light_angles(self) -> Tensor:
        """``(B, L)`` float64 radians in ``[-pi, pi)``: each light's direction from the robot, relative to
        its true heading (positive: to the left). For scoring turns."""
        offset = self.lights.position - self.pose[:, None, :2]
        return wrap_angle(torch.atan2(offset[..., 1], offset[..., 0]) - self.pose[:, 2:3], half_turn="negative")

    def extra_repr(self) -> str:
        per_world = ", ".join(
            f"{name}={_span(getattr(self, name))}"
            for name in ("ambient", "noise_lsb", "wheel_noise", "sample_jitter")
        )
        return (
            f"worlds={self.batch_size}, lights={self.lights.lights}, {self.drive}, {self.sensor_model}, "
            f"sample_period={self.sample_period}, {per_world}"
        )


def _span(values: Tensor) -> str:
    """One number, or the range ``low..high`` of a per-world value."""
    low, high = float(values.min()), float(values.max())
    return f"{low:g}" if low == high else f"{low:g}..{high:g}"


def _per_world(
    name: str, given: Any, cls: type[_Model], batch: int, varying: tuple[str, ...]
) -> list[_Model]:
    """``given`` (one model, or one per world) as ``batch`` models; they may differ in ``varying`` only."""
    if isinstance(given, cls):
        return [given] * batch
    models = list(given)
    if len(models) != batch or not all(isinstance(m, cls) for m in models):
        raise ValueError(f"{name} must be one {cls.__name__} or {batch} (one per world), got {len(models)}")
    shared = {field: getattr(models[0], field) for field in varying}
    for b, model in enumerate(models):
        if replace(model, **shared) != models[0]:
            raise ValueError(
                f"{name}: the worlds' models may differ in {', '.join(varying)} only; world {b} has "
                f"{model}, world 0 {models[0]}"
            )
    return models
