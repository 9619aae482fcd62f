"""Lights of the light world: constant, flashing and patterned, each switched on and off on a schedule.

A light is described as plain data by a :class:`LightSpec` (what a scenario file holds), and the lights
of ``B`` worlds are held together as tensors by a :class:`LightBank`.

Every kind of light is one repeating *cycle* of alternating on and off durations, starting with "on":

==========  ====================================  =====================================
kind        parameters                            cycle (seconds)
==========  ====================================  =====================================
constant    (none)                                ``(1, 0)``: always on
flashing    ``period``, ``duty``                  ``(duty * period, (1 - duty) * period)``
pattern     ``pattern = (on, off, on, off, ...)``  the pattern itself
==========  ====================================  =====================================

Brightness follows simulated time ``t`` (seconds), never a step count. A light shines when ``t`` lies in
one of its schedule's intervals ``[on, off)`` and its cycle is in an "on" part, where the cycle clock
restarts at every switch-on::

    c(t)   = (t - on_k + phase) mod cycle_length        (on_k: start of the interval holding t)
    lit(t) = [on_k <= t < off_k] and [c(t) falls in an even-numbered (on) segment of the cycle]
    I(t)   = intensity * lit(t)

So a flashing light starts with a flash when switched on (``phase = 0``), and ``phase`` (seconds) starts
it part-way through its cycle.

Sampling a light exactly at one of its edges is ill-conditioned in floating point (``1.2 - 1.0`` is just
below ``0.2``). A real robot's timer is not locked to the lights either: put switch-on times off the
sample grid, e.g. half a sample period after a nominal sample instant (``3.025`` s at 20 Hz), so that a
flash of 0.2 s gives exactly 4 samples on.

Example:
    >>> import torch
    >>> slow = LightSpec(kind="flashing", bearing_deg=90.0, distance=1.0, period=0.4, duty=0.5,
    ...                  schedule=((1.0, float("inf")),))
    >>> bank = LightBank.from_specs([[slow]])
    >>> times = torch.tensor([0.5, 1.05, 1.15, 1.25, 1.35, 1.45], dtype=torch.float64)
    >>> [bool(bank.lit(t.reshape(1))[0, 0]) for t in times]
    [False, True, True, False, False, True]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import torch
from torch import Tensor, nn

__all__ = ["LIGHT_KINDS", "LightBank", "LightSpec", "pattern_durations"]

#: The kinds of light a :class:`LightSpec` may have.
LIGHT_KINDS = ("constant", "flashing", "pattern")
_ALWAYS = ((0.0, math.inf),)


def pattern_durations(code: str, *, short: float, long: float, gap: float) -> tuple[float, ...]:
    """The on/off durations of a flash code such as ``"SSLL"`` (short-short-long-long).

    Each letter is a flash (``S``: ``short`` seconds on, ``L``: ``long`` seconds on) followed by ``gap``
    seconds off.

    >>> pattern_durations("SLSL", short=0.1, long=0.3, gap=0.1)
    (0.1, 0.1, 0.3, 0.1, 0.1, 0.1, 0.3, 0.1)
    """
    on = {"S": short, "L": long}
    bad = sorted(set(code.upper()) - set(on))
    if not code or bad:
        raise ValueError(f"flash code must be a non-empty string of 'S' and 'L', got {code!r}")
    if min(short, long) <= 0 or gap < 0:
        raise ValueError(f"need short > 0, long > 0, gap >= 0; got {short}, {long}, {gap}")
    durations: list[float] = []
    for letter in code.upper():
        durations += [on[letter], gap]
    return tuple(durations)


@dataclass(frozen=True)
class LightSpec:
    """One light, as plain data (the form a scenario file describes).

    Place a light by ``position``, by ``bearing_deg`` and ``distance`` from the world's origin (where the
    robot starts unless told otherwise), or by ``relative_deg`` and ``distance`` from the robot itself:
    such a light is moved, just before each of its switch-ons, to ``relative_deg`` degrees from the
    robot's true heading at that moment (see :class:`~sims.world.LightWorld`), so that it lands on a
    chosen sensor whatever the robot did before.

    Args:
        kind: ``"constant"``, ``"flashing"`` or ``"pattern"``.
        position: ``(x, y)`` in metres, world frame.
        bearing_deg: direction from the origin, degrees counter-clockwise from the world's x axis (the
            robot's default initial heading).
        distance: metres from the origin (with ``bearing_deg``) or from the robot (with
            ``relative_deg``).
        relative_deg: direction from the robot at each switch-on, degrees counter-clockwise from its
            true heading (90: on the left sensor of the paper's robot). Until its first switch-on the
            light stands where it would for a robot at the origin facing +x.
        intensity: reading it adds, as a fraction of the A/D's full scale, to a sensor facing it at zero
            distance (the sensor model scales it by angle and distance). Rule of thumb: 0.5-0.9 so that
            ambient plus light stays below saturation.
        period: seconds per flash cycle (``"flashing"``). The paper's robot sampled at 20 Hz; a slow
            flash of 4 samples on, 4 off is ``period = 0.4``, a fast one of 2 and 2 is ``0.2``.
        duty: fraction of the period the light is on (``"flashing"``), in ``(0, 1]``.
        pattern: alternating on/off durations in seconds starting with "on", even length
            (``"pattern"``); see :func:`pattern_durations`.
        phase: seconds into the cycle at each switch-on.
        schedule: intervals ``(on, off)`` in seconds of simulated time, sorted and disjoint, during which
            the light is switched on; ``off`` may be ``inf``. Default: on from time 0 for ever.
        name: a label for telemetry and plots.
    """

    kind: str = "constant"
    position: tuple[float, float] | None = None
    bearing_deg: float | None = None
    distance: float | None = None
    relative_deg: float | None = None
    intensity: float = 0.8
    period: float = 0.4
    duty: float = 0.5
    pattern: tuple[float, ...] = ()
    phase: float = 0.0
    schedule: tuple[tuple[float, float], ...] = _ALWAYS
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in LIGHT_KINDS:
            raise ValueError(f"unknown light kind {self.kind!r}; valid kinds: {', '.join(LIGHT_KINDS)}")
        ways = (self.position is not None, self.bearing_deg is not None, self.relative_deg is not None)
        if sum(ways) != 1 or (self.distance is None) != (self.position is not None):
            raise ValueError(
                "place a light by position=(x, y), by bearing_deg and distance, or by relative_deg and "
                f"distance (one of the three); got position={self.position}, bearing_deg={self.bearing_deg}, "
                f"relative_deg={self.relative_deg}, distance={self.distance}"
            )
        for name in ("bearing_deg", "relative_deg"):
            if (angle := getattr(self, name)) is not None and not math.isfinite(angle):
                raise ValueError(f"{name} must be finite degrees, got {angle}")
        if self.position is not None and len(self.position) != 2:
            raise ValueError(f"position must be (x, y), got {self.position}")
        if self.distance is not None and not self.distance >= 0:
            raise ValueError(f"distance must be >= 0 metres, got {self.distance}")
        if not (math.isfinite(self.intensity) and self.intensity >= 0):
            raise ValueError(f"intensity must be finite and >= 0, got {self.intensity}")
        if self.kind == "flashing" and not (self.period > 0 and 0 < self.duty <= 1):
            raise ValueError(f"flashing needs period > 0 and 0 < duty <= 1, got {self.period}, {self.duty}")
        if self.kind == "pattern" and not (
            len(self.pattern) % 2 == 0
            and min(self.pattern, default=-1.0) >= 0
            and sum(self.pattern) > 0
            and self.pattern[0] > 0
        ):
            raise ValueError(
                "pattern must be an even-length sequence of on/off durations >= 0 seconds, starting with "
                f"an on duration > 0; got {self.pattern}"
            )
        if not math.isfinite(self.phase):
            raise ValueError(f"phase must be finite seconds, got {self.phase}")
        last = -math.inf
        for interval in self.schedule:
            if len(interval) != 2:
                raise ValueError(f"schedule intervals are (on, off) pairs, got {interval}")
            on, off = interval
            if not (math.isfinite(on) and on >= last and off > on):
                raise ValueError(
                    "schedule must be sorted, disjoint (on, off) intervals with finite on < off; "
                    f"got {self.schedule}"
                )
            last = off

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> LightSpec:
        """Build from a scenario table, e.g. ``{"kind": "flashing", "bearing_deg": 90, "distance": 1}``.

        Lists become tuples; unknown keys raise a :class:`ValueError` that lists the valid ones.

        >>> LightSpec.from_dict({"kind": "constant", "position": [1, 0], "schedule": [[2, 5]]}).schedule
        ((2.0, 5.0),)
        """
        valid = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - valid)
        if unknown:
            raise ValueError(f"unknown light keys {unknown}; valid keys: {', '.join(sorted(valid))}")
        values = dict(data)
        if values.get("position") is not None:
            x, y = values["position"]
            values["position"] = (float(x), float(y))
        if "pattern" in values:
            values["pattern"] = tuple(float(d) for d in values["pattern"])
        if "schedule" in values:
            values["schedule"] = tuple((float(on), float(off)) for on, off in values["schedule"])
        return cls(**values)

    def xy(self) -> tuple[float, float]:
        """The light's position ``(x, y)`` in metres (for a light placed relative to the robot: before its
        first switch-on, as for a robot at the origin facing +x)."""
        if self.position is not None:
            return self.position
        bearing = self.bearing_deg if self.bearing_deg is not None else self.relative_deg
        distance = self.distance
        if bearing is None or distance is None:  # excluded by __post_init__; narrows the types
            raise ValueError("a light needs position, or bearing_deg or relative_deg and distance")
        angle = math.radians(bearing)
        return (distance * math.cos(angle), distance * math.sin(angle))

    def placement(self) -> tuple[float, float]:
        """``(radians from the robot's heading, metres)`` for a light placed relative to the robot;
        ``(nan, 0)`` for one placed in the world frame."""
        if self.relative_deg is None or self.distance is None:
            return (math.nan, 0.0)
        return (math.radians(self.relative_deg), self.distance)

    def cycle(self) -> tuple[float, ...]:
        """The light's repeating on/off durations (seconds), starting with "on"."""
        if self.kind == "constant":
            return (1.0, 0.0)
        if self.kind == "flashing":
            on = self.duty * self.period
            return (on, self.period - on)
        return self.pattern


class LightBank(nn.Module):
    """The lights of ``B`` worlds, ``L`` lights each, as tensors; worlds may differ in every parameter.

    Worlds with fewer lights than the largest are padded with dark lights (intensity 0, never on), so
    ``L`` is the largest number of lights in any world.

    Shape:
        ``lit(t)`` and ``brightness(t)``: ``t`` ``(B,)`` float64 seconds -> ``(B, L)``.

    Buffers:
        position: ``(B, L, 2)`` float64, metres.
        intensity: ``(B, L)`` float64, fractions of full scale.
        cycle_ends: ``(B, L, P)`` float64, cumulative ends of the cycle's on/off segments, seconds
            (padded with the cycle length, which is never reached).
        cycle_length: ``(B, L)`` float64, seconds.
        phase: ``(B, L)`` float64, seconds.
        schedule: ``(B, L, K, 2)`` float64, switch-on and switch-off times, padded with ``(inf, inf)``.
        relative: ``(B, L)`` float64, radians from the robot's heading at which a light placed relative
            to the robot (:attr:`LightSpec.relative_deg`) is put at each switch-on; NaN for the others.
        reach: ``(B, L)`` float64, metres from the robot for those lights (0 for the others).
    """

    position: Tensor
    intensity: Tensor
    cycle_ends: Tensor
    cycle_length: Tensor
    phase: Tensor
    schedule: Tensor
    relative: Tensor
    reach: Tensor

    def __init__(
        self, specs: Sequence[Sequence[LightSpec]], device: torch.device | str | None = None
    ) -> None:
        super().__init__()
        if len(specs) == 0:
            raise ValueError("need at least one world (a list of lights per world), got none")
        lights = max(1, max(len(world) for world in specs))
        segments = max([2] + [len(spec.cycle()) for world in specs for spec in world])
        intervals = max([1] + [len(spec.schedule) for world in specs for spec in world])
        dark = LightSpec(position=(0.0, 0.0), intensity=0.0, schedule=())
        padded = [list(world) + [dark] * (lights - len(world)) for world in specs]

        def table(rows: Sequence[Sequence[Any]]) -> Tensor:
            return torch.tensor(rows, dtype=torch.float64, device=device)

        cycles = [
            [list(spec.cycle()) + [0.0] * (segments - len(spec.cycle())) for spec in world]
            for world in padded
        ]
        ends = table(cycles).cumsum(-1)
        self.register_buffer("position", table([[spec.xy() for spec in world] for world in padded]))
        self.register_buffer("intensity", table([[spec.intensity for spec in world] for world in padded]))
        self.register_buffer("cycle_ends", ends)
        self.register_buffer("cycle_length", ends[..., -1].clone())
        self.register_buffer("phase", table([[spec.phase for spec in world] for world in padded]))
        never = [(math.inf, math.inf)]
        self.register_buffer(
            "schedule",
            table(
                [
                    [list(spec.schedule) + never * (intervals - len(spec.schedule)) for spec in world]
                    for world in padded
                ]
            ),
        )
        # lights placed relative to the robot: (radians from its heading, metres), NaN and 0 for the others
        placed = table([[spec.placement() for spec in world] for world in padded])
        self.register_buffer("relative", placed[..., 0].clone())
        self.register_buffer("reach", placed[..., 1].clone())

    @classmethod
    def from_specs(
        cls, specs: Sequence[Sequence[LightSpec]], device: torch.device | str | None = None
    ) -> LightBank:
        """The bank of ``len(specs)`` worlds, world ``b`` holding the lights ``specs[b]``."""
        return cls(specs, device=device)

    @property
    def batch_size(self) -> int:
        """``B``."""
        return self.intensity.shape[0]

    @property
    def lights(self) -> int:
        """``L``, lights per world (after padding)."""
        return self.intensity.shape[1]

    def switched_on(self, t: Tensor) -> Tensor:
        """``(B, L)`` bool: whether each light's schedule has it switched on at times ``t`` ``(B,)``."""
        return self._interval(t).any(-1)

    def lit(self, t: Tensor) -> Tensor:
        """``(B, L)`` bool: whether each light shines at times ``t`` ``(B,)`` (schedule and cycle)."""
        active = self._interval(t)
        since = torch.where(active, self.schedule[..., 0], 0.0).sum(-1)
        clock = torch.remainder(t.unsqueeze(-1) - since + self.phase, self.cycle_length)
        segment = (self.cycle_ends <= clock.unsqueeze(-1)).sum(-1)
        return active.any(-1) & (segment % 2 == 0)

    def brightness(self, t: Tensor) -> Tensor:
        """``(B, L)`` float64: ``I(t) = intensity * lit(t)``."""
        return torch.where(self.lit(t), self.intensity, 0.0)

    def _interval(self, t: Tensor) -> Tensor:
        """``(B, L, K)`` bool: which schedule interval holds ``t``."""
        if t.shape != (self.batch_size,):
            raise ValueError(f"t must have shape ({self.batch_size},), got {tuple(t.shape)}")
        now = t.to(torch.float64).reshape(-1, 1, 1)
        return (self.schedule[..., 0] <= now) & (now < self.schedule[..., 1])

    def extra_repr(self) -> str:
        return f"worlds={self.batch_size}, lights={self.lights}"
