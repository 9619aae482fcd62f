r"""The onboard system: the 68HC11 firmware's fixed-point novelty filters, comparator and turns, bit for bit.

The onboard firmware (``bridge/firmware``, the ``neotaxis-onboard.s19`` image) runs the whole neotaxis
system on the robot's 68HC711E9: every sample period it classifies each of the four sensors' inputs with
a novelty filter of 12 units, runs the evidence and the comparator with its bypass, and turns the robot
towards the winning sensor, timed by its own millisecond clock. :class:`Onboard` is the same arithmetic in
integer tensors for ``B`` robots at once: the same winners, efficacies, decisions and turn times as the
chip, bit for bit (the tests hold the two against each other on the emulated board), so the simulator can
run the chip's arithmetic for a whole batch of robots (the ``onboard-*`` networks of the experiments).

**Numbers.** Readings, weights and efficacies are bytes: a reading is the A/D count ``0..255`` (the float
system's reading times 255), a weight is in the same units, an efficacy ``e`` stands for ``e / 255``.
``255`` is reserved for a synapse that has never fired: a unit's synapse is ``255`` exactly until the unit
first wins, and every habituation step keeps a fired one at or below ``254``. So the paper's bypass ("the
winner has never fired") is ``novelty == 255`` and needs no flag bits.

**Dither.** Two steps move a byte by a fraction of a difference: learning (``w += lr (x - w)``) and
habituation. Rounded to the nearest byte, a small rate stalls (K-means' 0.02 moves nothing while ``|x - w| <
25``), and so does a slow recovery (a time constant of 150 steps moves an efficacy 10 counts below its
resting level by 0.07 a step). Both are *dithered*: the exact change is formed with 8 fraction bits
(``Q8.8``), a dither byte ``r`` is added to the fraction and the sum truncated,

.. math:: \Delta = \lfloor (q + r) / 256 \rfloor, \qquad E[\Delta] = q / 256,

so every step is unbiased and nothing stalls. The dither bytes come from a 16-bit xorshift generator
(Marsaglia's (7, 9, 8) triple, period 65535, seeded per robot): two draws per sensor per cycle (one for
learning, one for habituation), the high byte of each new state, spread over the units of a step by a
Weyl offset (unit ``i`` adds ``159 i`` mod 256), so that each one's dither is uniform and two units of one
step round differently. The initial weights are the generator's first draws (sensor,
unit, component order), as the float filters draw theirs uniformly on ``[0, 1)``.

**The filter, per sensor and cycle** (the float system's rules, :mod:`neotorch.neotaxis`):

1. the lag vector takes the reading (the SOM and K-means see the reading and the five before, the first
   reading filling all six; the TKM sees the newest reading);
2. SOM and K-means: the winner ``k`` has the smallest squared distance ``sum_c (x_c - w_kc)^2`` (exact, 24
   bits), ties to the lower unit. TKM: every unit's activity ``a = floor(a G / 256) + K[|x - w|]`` (``G`` the
   leak, ``K`` the kernel table in 1/16384, 0 from 224 counts on), the winner has the largest, ties to the
   lower unit;
3. novelty ``n``: the lowest efficacy among the winner's *twins* (units within ``resolution`` counts of the
   winner's prototype in every component, the winner included; ``resolution = 0``: the winner alone);
   an input farther than ``vigilance`` counts from the winner's prototype in some component has novelty
   255 (new). The winner is new exactly when ``n == 255``;
4. learning: the winner and its ring neighbours within ``radius`` (in the order ``k - radius .. k +
   radius``, unit ``j`` of them with the dither ``r + 159 j`` for all its components) move by ``sign(d)
   floor((|d| L + r) / 256)`` per component, ``d = x - w`` and ``L = lr * 256``;
   the TKM keeps a trace ``tr = 64 (x - w) + sign(tr) floor(|tr| G / 256)`` (1/64 counts) per unit and moves
   by ``sign(tr) floor((floor(|tr| L / 256) + r / 4) / 64)``, clamped to ``0..255``;
5. habituation, each synapse towards its target with the exact step's complement ``k = 1 - exp(-alpha / tau)``
   in ``Q0.16``: ``e += sign(T - e) floor((floor(|T - e| k / 256) + r) / 256)``. The winner goes towards
   ``T_h = 255 (1 - 1/alpha)`` with ``tau`` (and stays at or below 254). With forgetting, the other fired
   synapses recover towards ``T_r = 254`` with ``recovery_tau``; a never-fired synapse stays at 255.
   Recovery is slow (150 cycles), so the chip applies it to one sensor per cycle in turn (``phase``), four
   cycles' worth at once: ``k = 1 - exp(-4 alpha / recovery_tau)``, the exact step over four cycles.

**The comparator**: a sensor is novel when ``n > threshold`` (``0.4 * 255 = 102``); its last 16 novel bits
are kept, and it is a candidate when novel now and novel in at least ``confirm`` of the last ``span``
cycles; it is *fresh* when it was novel and new within the span. Fresh candidates come first (bypass) and
the strongest reading among them wins; otherwise the candidate of the largest novelty; ties to the lower
sensor.

**Modes and turns** (the float agent's, :mod:`neotorch.neotaxis.agent`, timed in the chip's 16-bit milliseconds,
wrapping every 65.536 s; a time ``t`` is *due* for a deadline ``u`` when ``(t - u) mod 65536 < 32768``):
from the first sample the robot holds still for ``warmup_ms`` (HOLD); a TURN ends at the first sample at or
after its deadline, and a HOLD of ``settle_ms`` follows; then READY. The filters see every sample but those
taken while turning. A decision taken while READY for a sensor whose ``turn_ms`` is not 0 starts a turn of
``|turn_ms|`` milliseconds (positive: counter-clockwise) from the sample's time: the chip switches its
motors on when it decides and off at that deadline, on its 1 ms tick.

Example (one robot, a light appearing on the left sensor)::

    >>> import torch
    >>> params = OnboardParams.for_network("kmeans", turn_ms=(0, 471, 942, -471))
    >>> chip = Onboard(1, params, seeds=[7])
    >>> dark = torch.tensor([[26, 26, 26, 26]])
    >>> light = torch.tensor([[26, 230, 26, 26]])
    >>> outs = [chip.cycle(dark if k < 60 else light, torch.tensor([50 * k])) for k in range(80)]
    >>> [(k, int(o.decision), int(o.until)) for k, o in enumerate(outs) if o.decision >= 0]
    [(66, 1, 3771)]
    >>> int(outs[67].mode), int(outs[77].mode)     # turning (blind), then holding still
    (1, 2)
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, NamedTuple

import torch
from torch import Tensor, nn

from neotorch.angles import wrap_angle
from neotorch.neotaxis.agent import AgentConfig, AgentStep
from neotorch.neotaxis.config import NeotaxisConfig
from neotorch.neotaxis.networks import network, resolve
from neotorch.neotaxis.robot import SensorFrame

__all__ = [
    "EEPROM_SIZE",
    "HOLD",
    "NETWORK_CODES",
    "READY",
    "START",
    "TURN",
    "Onboard",
    "OnboardCycle",
    "OnboardParams",
    "kernel_table",
    "seed16",
    "xorshift16",
]

#: modes (the chip's ``omode`` byte; the float agent's READY, TURN and HOLD), and START before the first sample
READY, TURN, HOLD, START = 0, 1, 2, 3
#: units per filter (the paper's robot had room for twelve)
UNITS = 12
#: readings in a lag vector (the SOM and K-means)
LAG = 6
#: the never-fired sentinel, and the highest efficacy a fired synapse keeps
NEVER_FIRED, FIRED_MAX = 255, 254
#: the Weyl offset between the dither bytes of two elements of one step (odd, about 256 / golden ratio)
WEYL = 159
#: networks the chip runs, and their code in the parameter block
NETWORK_CODES = {"som": 0, "kmeans": 1, "tkm": 2}
#: the parameter block's first two bytes: "N" and the layout version
MAGIC, LAYOUT = 0x4E, 0x01
#: bytes of the block that the checksum covers, the kernel table's offset in it, and the whole block
PARAM_BYTES, KERNEL_OFFSET, EEPROM_SIZE = 35, 64, 512
#: distances (counts) the TKM's kernel table covers; farther ones weigh 0
KERNEL_SPAN = 224
#: the kernel's peak: activities are kept in units of 1/16384 of it
KERNEL_ONE = 16383

_MASK16 = 0xFFFF


def xorshift16(state: Tensor) -> Tensor:
    """One step of the 16-bit xorshift generator ``x ^= x << 7; x ^= x >> 9; x ^= x << 8`` (period 65535).

    >>> xorshift16(torch.tensor([1, 0xACE1])).tolist()
    [33153, 54031]
    """
    x = state ^ ((state << 7) & _MASK16)
    x = x ^ (x >> 9)
    return x ^ ((x << 8) & _MASK16)


def seed16(seed: int) -> int:
    """The chip's generator seed (``1..65535``) for an integer seed: ``seed mod 65535 + 1``.

    >>> seed16(0), seed16(65535), seed16(-1)
    (1, 1, 65535)
    """
    return int(seed) % 65535 + 1


def kernel_table(width: float) -> tuple[int, ...]:
    """The TKM's kernel ``K[d] = round(16383 exp(-0.5 (d / 255)^2 / width^2))`` for ``d = 0..223`` counts
    (farther inputs weigh 0; for widths up to 0.2 that drops at most one step of 1/16384).

    >>> table = kernel_table(0.2)
    >>> len(table), table[:3], table[51], table[223]
    (224, (16383, 16380, 16370), 9937, 1)
    """
    if not 0 < width <= 0.25:
        raise ValueError(f"width: expected a kernel width in (0, 0.25] (reading units), got {width!r}")
    return tuple(round(KERNEL_ONE * math.exp(-0.5 * (d / 255) ** 2 / width**2)) for d in range(KERNEL_SPAN))


def _counts(value: float) -> int:
    """A threshold in reading units as whole A/D counts, floored (``x / 255 > v`` is ``x > floor(255 v)``)."""
    return math.floor(255 * value + 1e-9)


def _complement_q16(alpha: float, tau: float) -> int:
    """``1 - exp(-alpha / tau)`` in Q0.16, at least 1 (the exact habituation step's share of the distance)."""
    return max(1, min(_MASK16, round(65536 * (1.0 - math.exp(-alpha / tau)))))


@dataclass(frozen=True)
class OnboardParams:
    """The onboard firmware's settings: the parameter block in the chip's EEPROM (``$B600``).

    Build it with :meth:`for_network` from the project's float settings; :meth:`to_eeprom` gives the
    bytes the chip reads, :meth:`from_eeprom` reads them back.

    Attributes:
        network: ``"som"``, ``"kmeans"`` or ``"tkm"``.
        start_mode: 1: the chip decides from reset (onboard); 0: it starts as the host's I/O (protocol v1).
        seed: the generator's seed, ``1..65535`` (the initial weights and the dither).
        lr: the learning rate times 256, ``1..255`` (0.25: 64; 0.02: 5; 0.05: 13). TKM: at most 150.
        radius: ring neighbours on each side that learn with the winner (0: K-means), ``0..5``.
        vigilance: counts; an input farther than this from the winner's prototype in some component is
            new (0: off). 0.25 of the span is 63.
        resolution: counts; twins lie within this of the winner's prototype in every component (0: off).
        threshold: counts; a sensor is novel when its novelty exceeds it (0.4 of the span: 102).
        confirm, span: novel cycles among the last ``span`` (``1..16``) a candidate needs.
        forgetting: fired synapses that do not win recover towards ``recovery_target``.
        bypass: candidates won by a never-fired unit within the span come first.
        habituation_target, habituation_rate: the winner's target (counts) and step share (Q0.16).
        recovery_target, recovery_rate: the same for recovery (target at most 254), the rate of four
            cycles' recovery (each sensor recovers every fourth cycle).
        gamma: the TKM's leak times 256 (0.4: 102); at most 191 (0.746), so that activities fit 16 bits.
        warmup_ms, settle_ms: milliseconds held still from the first sample, and after every turn.
        turn_ms: per sensor, milliseconds of turning to face it (positive counter-clockwise; 0: no turn).
        turn_speed: the wheel command while turning, ``1..127``.
        kernel: the TKM's kernel table (:func:`kernel_table`, 224 entries of 0..16383).
    """

    network: str = "som"
    start_mode: int = 1
    seed: int = 1
    lr: int = 64
    radius: int = 1
    vigilance: int = 63
    resolution: int = 3
    threshold: int = 102
    confirm: int = 6
    span: int = 16
    forgetting: bool = True
    bypass: bool = True
    habituation_target: int = 12
    habituation_rate: int = 6532
    recovery_target: int = FIRED_MAX
    recovery_rate: int = 1810
    gamma: int = 102
    warmup_ms: int = 1500
    settle_ms: int = 4000
    turn_ms: tuple[int, ...] = (0, 471, 942, -471)
    turn_speed: int = 127
    kernel: tuple[int, ...] = field(default=kernel_table(0.2), repr=False)

    def __post_init__(self) -> None:
        if self.network not in NETWORK_CODES:
            raise ValueError(f"network: expected one of {', '.join(NETWORK_CODES)}, got {self.network!r}")
        checks: list[tuple[str, int, int]] = [
            ("start_mode", 0, 1),
            ("seed", 1, _MASK16),
            ("lr", 1, 150 if self.network == "tkm" else 255),
            ("radius", 0, 5),
            ("vigilance", 0, 255),
            ("resolution", 0, 255),
            ("threshold", 0, 254),
            ("span", 1, 16),
            ("confirm", 1, self.span),
            ("habituation_target", 0, FIRED_MAX),
            ("habituation_rate", 1, _MASK16),
            ("recovery_target", 0, FIRED_MAX),
            ("recovery_rate", 1, _MASK16),
            ("gamma", 0, 191),  # the activities stay below 2^16
            ("warmup_ms", 0, 30000),
            ("settle_ms", 0, 30000),
            ("turn_speed", 1, 127),
        ]
        for name, low, high in checks:
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
                raise ValueError(f"{name}: expected an integer in {low}..{high}, got {value!r}")
        if len(self.turn_ms) != 4 or not all(-30000 <= int(t) <= 30000 for t in self.turn_ms):
            raise ValueError(f"turn_ms: expected 4 integers in -30000..30000 (one per sensor), got {self.turn_ms!r}")
        if len(self.kernel) != KERNEL_SPAN or not all(0 <= int(v) <= KERNEL_ONE for v in self.kernel):
            raise ValueError(f"kernel: expected {KERNEL_SPAN} integers in 0..{KERNEL_ONE} (kernel_table(width))")

    @classmethod
    def from_settings(
        cls,
        system: NeotaxisConfig,
        agent: AgentConfig | None = None,
        *,
        seed: int = 0,
        turn_ms: Sequence[int] = (0, 471, 942, -471),
    ) -> OnboardParams:
        """The float system's settings, quantised for the chip: ``system`` (its network ``"som"``,
        ``"kmeans"``, ``"tkm"`` or their ``"onboard-"`` entries, with the settings it leaves to the
        network filled in by :func:`~neotorch.neotaxis.resolve`) and ``agent``'s warm-up, settle period and
        turning speed (``None``: :class:`~neotorch.neotaxis.AgentConfig`'s defaults).

        Rates are rounded to 1/256 (the learning rate, the TKM's leak) or 1/65536 (the habituation
        steps' shares, exact over one cycle and, for recovery, four); the thresholds of strict
        comparisons (novelty above ``threshold``, a component farther than ``vigilance``) and the twins'
        ``resolution`` (within) are floored to counts, which is the same test on 8-bit readings. The
        ``seed`` is a robot's integer seed (the chip's generator starts at :func:`seed16` of it, as
        :class:`Onboard`'s ``seeds`` do); ``turn_ms`` comes from the robot's turning rate
        (:func:`turn_times`).

        >>> from neotorch.neotaxis import NeotaxisConfig
        >>> p = OnboardParams.from_settings(NeotaxisConfig(network="onboard-som", threshold=0.5))
        >>> p.network, p.lr, p.radius, p.vigilance, p.resolution, p.threshold, p.settle_ms
        ('som', 64, 1, 63, 3, 127, 4000)
        >>> OnboardParams.from_settings(NeotaxisConfig(network="kmeans", units=16))
        Traceback (most recent call last):
        ...
        ValueError: units: the chip runs 12 only, got 16

        Raises:
            ValueError: a network the chip does not run, or a setting it cannot carry out (units other
                than 12, a lag other than 6, the Euler integrator, a stimulus to the neighbours, a filter
                shared by the sensors, a dwell, the scan after a turn), or a value out of the chip's range.
        """
        agent = agent or AgentConfig()
        spec = network(system.network)
        chip = spec.onboard or system.network
        if chip not in NETWORK_CODES:
            choices = ", ".join([*NETWORK_CODES, *(f"onboard-{n}" for n in NETWORK_CODES)])
            raise ValueError(f"network: the chip runs {choices}, got {system.network!r}")
        resolved = resolve(system, agent)
        carried: dict[str, tuple[object, object]] = {
            "units": (resolved.units, UNITS),
            "lag": (system.lag, LAG),
            "integrator": (system.integrator, "exact"),
            "neighbour_stimulus": (system.neighbour_stimulus, 0.0),
            "shared_filter": (system.shared_filter, False),
            "dwell": (resolved.dwell, 0.0),
            "scan_on_novelty": (agent.scan_on_novelty, False),
        }
        for name, (value, runs) in carried.items():
            if value != runs:
                raise ValueError(f"{name}: the chip runs {runs!r} only, got {value!r}")
        defaults = {k: v.default for k, v in inspect.signature(spec.build).parameters.items()}
        options = {**defaults, **resolved.options}
        kernel = {"kernel": kernel_table(float(options["width"]))} if chip == "tkm" else {}
        return cls(
            network=chip,
            seed=seed16(seed),
            lr=round(256 * float(options["lr"])),
            radius=int(options.get("radius", 0)),
            vigilance=_counts(resolved.vigilance),
            resolution=_counts(system.resolution),
            threshold=_counts(system.threshold),
            confirm=resolved.confirm,
            span=system.span,
            forgetting=system.forgetting,
            bypass=system.bypass,
            habituation_target=max(0, round(255 * (1 - 1 / system.alpha))),
            habituation_rate=_complement_q16(system.alpha, resolved.tau),
            recovery_rate=_complement_q16(4 * system.alpha, resolved.recovery_tau),
            gamma=round(256 * float(options.get("gamma", 0.4))),
            warmup_ms=round(1000 * agent.warmup),
            settle_ms=round(1000 * resolved.settle),
            turn_ms=tuple(int(t) for t in turn_ms),
            turn_speed=max(1, round(127 * agent.turn_speed)),
            **kernel,  # type: ignore[arg-type]
        )

    @classmethod
    def for_network(
        cls,
        network: str,
        *,
        forgetting: bool = True,
        seed: int = 0,
        turn_ms: Sequence[int] = (0, 471, 942, -471),
        **changes: Any,
    ) -> OnboardParams:
        """The project's documented settings for ``network`` (:meth:`from_settings` of the default
        :class:`~neotorch.neotaxis.NeotaxisConfig` and :class:`~neotorch.neotaxis.AgentConfig`): the
        learning rates (SOM 0.25, K-means 0.02, TKM 0.05), the SOM's vigilance 0.25, twins within 3
        counts, tau 10 and recovery tau 150 cycles with alpha 1.05, threshold 0.4, 6 of 16, bypass on, the
        TKM's leak 0.4 and kernel width 0.2, warm-up 1.5 s, settle 4 s (TKM 6 s). ``changes`` override any
        attribute.

        >>> p = OnboardParams.for_network("kmeans", seed=3)
        >>> p.lr, p.radius, p.vigilance, p.threshold, p.habituation_target, p.seed
        (5, 0, 0, 102, 12, 4)
        """
        system = NeotaxisConfig(network=f"onboard-{network}" if network in NETWORK_CODES else network, forgetting=forgetting)
        return replace(cls.from_settings(system, seed=seed, turn_ms=turn_ms), **changes)

    def to_eeprom(self) -> bytes:
        """The 512-byte EEPROM block: the settings (35 bytes, checksummed), then the kernel at offset 64
        (224 big-endian 16-bit entries).

        >>> block = OnboardParams().to_eeprom()
        >>> block[:4].hex(), len(block), sum(block[:35]) % 256
        ('4e010100', 512, 0)
        >>> OnboardParams.from_eeprom(block) == OnboardParams()
        True
        """
        head = bytearray([MAGIC, LAYOUT, self.start_mode, NETWORK_CODES[self.network]])
        head += self.seed.to_bytes(2, "big")
        head += bytes([self.lr, self.radius, self.vigilance, self.resolution, self.threshold])
        head += bytes([self.confirm, self.span, int(self.forgetting) | int(self.bypass) << 1])
        head += bytes([self.habituation_target]) + self.habituation_rate.to_bytes(2, "big")
        head += bytes([self.recovery_target]) + self.recovery_rate.to_bytes(2, "big")
        head += bytes([self.gamma]) + self.warmup_ms.to_bytes(2, "big") + self.settle_ms.to_bytes(2, "big")
        for t in self.turn_ms:
            head += int(t).to_bytes(2, "big", signed=True)
        head += bytes([self.turn_speed])
        head += bytes([(-sum(head)) % 256])
        assert len(head) == PARAM_BYTES
        kernel = b"".join(int(v).to_bytes(2, "big") for v in self.kernel)
        return bytes(head) + bytes(KERNEL_OFFSET - PARAM_BYTES) + kernel

    @classmethod
    def from_eeprom(cls, block: bytes) -> OnboardParams:
        """The settings in an EEPROM block written by :meth:`to_eeprom`.

        Raises:
            ValueError: the block is shorter than 512 bytes, its magic, layout or checksum is wrong, or a
                value is out of range.
        """
        if len(block) < EEPROM_SIZE:
            raise ValueError(f"expected an EEPROM block of {EEPROM_SIZE} bytes, got {len(block)}")
        if block[0] != MAGIC or block[1] != LAYOUT:
            raise ValueError(
                f"expected a parameter block starting {MAGIC:02x} {LAYOUT:02x}, got {block[0]:02x} {block[1]:02x}"
            )
        if sum(block[:PARAM_BYTES]) % 256:
            raise ValueError("parameter block checksum mismatch")
        names = {code: name for name, code in NETWORK_CODES.items()}
        if block[3] not in names:
            raise ValueError(f"network code: expected one of {sorted(names)}, got {block[3]}")

        def word(at: int, signed: bool = False) -> int:
            return int.from_bytes(block[at : at + 2], "big", signed=signed)

        return cls(
            network=names[block[3]],
            start_mode=block[2],
            seed=word(4),
            lr=block[6],
            radius=block[7],
            vigilance=block[8],
            resolution=block[9],
            threshold=block[10],
            confirm=block[11],
            span=block[12],
            forgetting=bool(block[13] & 1),
            bypass=bool(block[13] & 2),
            habituation_target=block[14],
            habituation_rate=word(15),
            recovery_target=block[17],
            recovery_rate=word(18),
            gamma=block[20],
            warmup_ms=word(21),
            settle_ms=word(23),
            turn_ms=tuple(word(25 + 2 * s, signed=True) for s in range(4)),
            turn_speed=block[33],
            kernel=tuple(word(KERNEL_OFFSET + 2 * d) for d in range(KERNEL_SPAN)),
        )

    @property
    def dim(self) -> int:
        """Components of a prototype: 6 (the lag vector) or 1 (the TKM's newest reading)."""
        return 1 if self.network == "tkm" else LAG

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data (the kernel left out)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "kernel"}


def turn_times(bearings_rad: Sequence[float], turn_rate_dps: float) -> tuple[int, ...]:
    """Milliseconds of turning to face each sensor (its bearing wrapped into ``(-180, 180]``; + is ccw).

    >>> turn_times([0.0, math.pi / 2, math.pi, 3 * math.pi / 2], 190.99)
    (0, 471, 942, -471)
    """
    if not turn_rate_dps > 0:
        raise ValueError(f"turn_rate_dps: expected degrees per second > 0, got {turn_rate_dps!r}")
    return tuple(round(1000.0 * wrap_angle(math.degrees(b), 360.0) / turn_rate_dps) for b in bearings_rad)


class OnboardCycle(NamedTuple):
    """What the chip made of one sample of ``B`` robots with ``S`` sensors (integers, as in its RAM).

    Attributes:
        novelty: ``(B, S)`` each sensor's novelty, ``0..255`` (255: new).
        winner: ``(B, S)`` the winning unit.
        evidence: ``(B, S)`` novel cycles among the last ``span``.
        decision: ``(B,)`` the sensor acted on, ``-1`` for none (a decision counts only when READY).
        mode: ``(B,)`` the mode after the sample (:data:`READY`, :data:`TURN`, :data:`HOLD`).
        until: ``(B,)`` the deadline of the current turn or hold, milliseconds mod 65536.
        turned: ``(B,)`` bool, a turn started at this sample; ended: ``(B,)`` bool, one ended at it.
        seen: ``(B,)`` bool, the filters saw this sample (not turning).
    """

    novelty: Tensor
    winner: Tensor
    evidence: Tensor
    decision: Tensor
    mode: Tensor
    until: Tensor
    turned: Tensor
    ended: Tensor
    seen: Tensor


def _due(now: Tensor, deadline: Tensor) -> Tensor:
    """``now`` is at or after ``deadline`` on the 16-bit millisecond clock."""
    return ((now - deadline) & _MASK16) < 0x8000


def _dither(base: Tensor, count: int) -> Tensor:
    """``(..., count)`` dither bytes ``(base + 159 i) mod 256`` for the elements ``i`` of one step."""
    offsets = torch.arange(count, device=base.device, dtype=base.dtype) * WEYL
    return (base.unsqueeze(-1) + offsets) & 0xFF


class Onboard(nn.Module):
    """The onboard firmware's system for ``B`` robots: fixed-point filters, comparator, modes and turns.

    Args:
        batch_size: ``B``, robots run together.
        params: the chip's settings (:class:`OnboardParams`); every robot shares them, except its seed.
        seeds: one integer per robot; robot ``b``'s generator starts at :func:`seed16` of it (``None``: every
            robot starts at ``params.seed``).
        sensor_bearings: ``(S,)`` radians, for reporting a turn's angle (default ``0, 90, 180, 270`` degrees).
        device: where the state lives.

    Buffers (integer tensors, the chip's RAM; :meth:`reset_state` puts them to their power-on values):
        weight ``(B, S, 12, D)``, efficacy ``(B, S, 12)``, lag ``(B, S, 6)``, activity and trace
        ``(B, S, 12)`` (TKM), recent ``(B, S)`` (novel bits, newest in bit 0), age ``(B, S)`` (cycles since
        the last novel and new one, held at 255), mode, until, rng, phase (the sensor that recovers next),
        last_ms ``(B,)``.

    :meth:`cycle` is the chip's sample cycle on A/D counts and its millisecond clock; :meth:`step` is the
    same behind the float agent's interface (:class:`neotorch.neotaxis.agent.AgentStep`), for the simulator.
    """

    weight: Tensor
    efficacy: Tensor
    lag: Tensor
    activity: Tensor
    trace: Tensor
    recent: Tensor
    age: Tensor
    mode: Tensor
    until: Tensor
    rng: Tensor
    phase: Tensor
    last_ms: Tensor
    direction: Tensor
    bearings: Tensor
    _turn_ms: Tensor
    _kernel: Tensor
    _offsets: Tensor

    def __init__(
        self,
        batch_size: int,
        params: OnboardParams | None = None,
        *,
        seeds: Sequence[int] | None = None,
        sensor_bearings: Tensor | None = None,
        device: torch.device | str | None = None,
    ) -> None:
        super().__init__()
        if batch_size < 1:
            raise ValueError(f"batch_size: expected >= 1, got {batch_size}")
        self.params = params = params or OnboardParams()
        self.batch_size = batch_size
        self.sensors = sensors = len(params.turn_ms)
        if seeds is not None and len(seeds) != batch_size:
            raise ValueError(f"seeds: expected one integer per robot ({batch_size}), got {len(seeds)}")
        self._seeds = [params.seed] * batch_size if seeds is None else [seed16(s) for s in seeds]
        b, s, u, d = batch_size, sensors, UNITS, params.dim

        def zeros(*shape: int) -> Tensor:
            return torch.zeros(shape, dtype=torch.long, device=device)

        self.register_buffer("weight", zeros(b, s, u, d))
        self.register_buffer("efficacy", zeros(b, s, u))
        self.register_buffer("lag", zeros(b, s, LAG))
        self.register_buffer("activity", zeros(b, s, u))
        self.register_buffer("trace", zeros(b, s, u))
        self.register_buffer("recent", zeros(b, s))
        self.register_buffer("age", zeros(b, s))
        self.register_buffer("mode", zeros(b))
        self.register_buffer("until", zeros(b))
        self.register_buffer("rng", zeros(b))
        self.register_buffer("phase", zeros(b))
        self.register_buffer("last_ms", zeros(b))
        self.register_buffer("direction", zeros(b))
        if sensor_bearings is None:
            sensor_bearings = torch.arange(sensors, dtype=torch.float64) * (2 * math.pi / sensors)
        self.register_buffer("bearings", sensor_bearings.to(device=device, dtype=torch.float64), persistent=False)
        self.register_buffer("_turn_ms", torch.tensor(params.turn_ms, dtype=torch.long, device=device), persistent=False)
        self.register_buffer("_kernel", torch.tensor(params.kernel, dtype=torch.long, device=device), persistent=False)
        moved = torch.arange(-params.radius, params.radius + 1, dtype=torch.long, device=device)
        self.register_buffer("_offsets", moved, persistent=False)
        self.reset_state()

    @classmethod
    def for_robots(
        cls,
        system: NeotaxisConfig,
        agent: AgentConfig,
        seeds: Sequence[int],
        *,
        sensor_bearings: Tensor,
        device: torch.device | str | None = None,
    ) -> Onboard:
        """The chip's system for ``len(seeds)`` robots with these sensors (the simulator's): the float
        settings quantised (:meth:`OnboardParams.from_settings`), the turn times from the agent's turning
        rate ``agent.turn_rate_dps`` (:func:`turn_times`).

        >>> from neotorch.neotaxis import AgentConfig, NeotaxisConfig
        >>> bearings = torch.tensor([0.0, 90.0, 180.0, 270.0], dtype=torch.float64).deg2rad()
        >>> system, agent = NeotaxisConfig(network="onboard-som"), AgentConfig(turn_rate_dps=190.99)
        >>> chip = Onboard.for_robots(system, agent, [0, 1], sensor_bearings=bearings)
        >>> chip.params.network, chip.params.turn_ms, chip.batch_size
        ('som', (0, 471, 942, -471), 2)
        """
        turns = turn_times(sensor_bearings.tolist(), agent.turn_rate_dps)
        params = OnboardParams.from_settings(system, agent, turn_ms=turns)
        return cls(len(seeds), params, seeds=seeds, sensor_bearings=sensor_bearings, device=device)

    @torch.no_grad()
    def reset_state(self) -> None:
        """The state after a reset: weights drawn from each robot's seed, synapses never fired, no sample."""
        rng = torch.tensor(self._seeds, dtype=torch.long, device=self.rng.device)
        draws = []
        for _ in range(self.weight[0].numel()):
            rng = xorshift16(rng)
            draws.append(rng >> 8)
        self.weight.copy_(torch.stack(draws, -1).view_as(self.weight))
        self.rng.copy_(rng)
        self.efficacy.fill_(NEVER_FIRED)
        self.lag.zero_()
        self.activity.zero_()
        self.trace.zero_()
        self.recent.zero_()
        self.age.fill_(255)
        self.mode.fill_(START)
        self.until.zero_()
        self.phase.zero_()
        self.last_ms.zero_()
        self.direction.zero_()

    def _draw(self, rng: Tensor) -> tuple[Tensor, Tensor]:
        """``(new state, dither byte)``: one step of every robot's generator and the high byte."""
        state = xorshift16(rng)
        return state, state >> 8

    @torch.no_grad()
    def cycle(self, counts: Tensor, time_ms: Tensor) -> OnboardCycle:
        """One sample cycle: ``counts`` ``(B, S)`` A/D counts ``0..255`` taken at ``time_ms`` ``(B,)`` (mod 65536)."""
        p = self.params
        b, s = self.batch_size, self.sensors
        x = counts.to(self.weight.device, torch.long)
        t = time_ms.to(self.weight.device, torch.long) & _MASK16
        if x.shape != (b, s) or t.shape != (b,):
            raise ValueError(f"expected counts ({b}, {s}) and time_ms ({b},), got {tuple(x.shape)} and {tuple(t.shape)}")
        if bool(((x < 0) | (x > 255)).any()):
            raise ValueError("counts: expected A/D counts in 0..255")
        mode, until = self.mode, self.until
        first = mode == START
        mode.masked_fill_(first, HOLD)
        until.copy_(torch.where(first, (t + p.warmup_ms) & _MASK16, until))
        due = _due(t, until)
        ended = (mode == TURN) & due
        released = (mode == HOLD) & due
        mode.masked_fill_(ended, HOLD)
        until.copy_(torch.where(ended, (t + p.settle_ms) & _MASK16, until))
        mode.masked_fill_(released, READY)
        seen = mode != TURN

        novelty, winner = self._filters(x, first, seen)
        novel = novelty > p.threshold
        recent = ((self.recent << 1) | novel.long()) & _MASK16
        fresh_now = novelty == NEVER_FIRED
        age = torch.where(fresh_now, torch.zeros_like(self.age), (self.age + 1).clamp(max=255))
        keep = seen.unsqueeze(1)
        self.recent.copy_(torch.where(keep, recent, self.recent))
        self.age.copy_(torch.where(keep, age, self.age))
        evidence = _popcount16(self.recent & ((1 << p.span) - 1))
        candidate = novel & (evidence >= p.confirm) & keep
        fresh = candidate & (age < p.span) if p.bypass else torch.zeros_like(candidate)
        decision = _comparator(candidate, fresh, novelty, x)
        decision = decision.masked_fill(mode != READY, -1)
        turn = self._turn_ms.index_select(0, decision.clamp(min=0))
        turned = (decision >= 0) & (turn != 0)
        mode.masked_fill_(turned, TURN)
        until.copy_(torch.where(turned, (t + turn.abs()) & _MASK16, until))
        self.direction.copy_(torch.where(turned, turn.sign(), self.direction))
        return OnboardCycle(novelty, winner, evidence, decision, mode.clone(), until.clone(), turned, ended, seen)

    def _filters(self, x: Tensor, first: Tensor, seen: Tensor) -> tuple[Tensor, Tensor]:
        """Every sensor's filter step (only robots that ``seen``); returns novelty and winner ``(B, S)``."""
        p = self.params
        weight, efficacy = self.weight, self.efficacy
        lag = torch.where(first.view(-1, 1, 1), x.unsqueeze(-1).expand_as(self.lag), self.lag)
        lag = torch.cat([x.unsqueeze(-1), lag[..., :-1]], -1)
        v = x.unsqueeze(-1) if p.network == "tkm" else lag  # (B, S, D)
        diff = v.unsqueeze(2) - weight  # (B, S, U, D)
        activity, trace = self.activity, self.trace
        if p.network == "tkm":
            far = diff.abs().clamp(max=KERNEL_SPAN - 1).view(-1)
            kernel = self._kernel.index_select(0, far).view_as(diff).squeeze(-1)
            kernel = kernel.masked_fill(diff.abs().squeeze(-1) >= KERNEL_SPAN, 0)
            activity = ((activity * p.gamma) >> 8) + kernel
            winner = activity.argmax(-1)
            trace = 64 * diff.squeeze(-1) + trace.sign() * ((trace.abs() * p.gamma) >> 8)
        else:
            winner = diff.square().sum(-1).argmin(-1)
        index = winner.unsqueeze(-1)
        prototype = weight.gather(2, index.unsqueeze(-1).expand(-1, -1, 1, p.dim)).squeeze(2)  # (B, S, D)
        if p.resolution > 0:
            twins = (weight - prototype.unsqueeze(2)).abs().amax(-1) <= p.resolution
            novelty = efficacy.masked_fill(~twins, NEVER_FIRED).amin(-1)
        else:
            novelty = efficacy.gather(2, index).squeeze(2)
        if p.vigilance > 0:
            far = (v - prototype).abs().amax(-1) > p.vigilance
            novelty = novelty.masked_fill(far, NEVER_FIRED)

        rng, learn_byte, hab_byte = self.rng, [], []
        for _ in range(self.sensors):
            rng, byte = self._draw(rng)
            learn_byte.append(byte)
            rng, byte = self._draw(rng)
            hab_byte.append(byte)
        learn_r, hab_r = torch.stack(learn_byte, 1), torch.stack(hab_byte, 1)  # (B, S)

        units = (winner.unsqueeze(-1) + self._offsets) % UNITS  # (B, S, M), moved units in order
        moved = units.unsqueeze(-1).expand(-1, -1, -1, p.dim)
        if p.network == "tkm":
            tr = trace.gather(2, units).unsqueeze(-1)  # (B, S, M, 1)
            dither = _dither(learn_r, units.shape[-1]).unsqueeze(-1)
            step = (((tr.abs() * p.lr) >> 8) + (dither >> 2)) >> 6
            new_w = (weight.gather(2, moved) + tr.sign() * step).clamp(0, 255)
        else:
            d = v.unsqueeze(2) - weight.gather(2, moved)  # (B, S, M, D)
            dither = _dither(learn_r, units.shape[-1]).unsqueeze(-1)  # one per moved unit
            new_w = weight.gather(2, moved) + d.sign() * ((d.abs() * p.lr + dither) >> 8)
        learned = weight.scatter(2, moved, new_w)

        hab_dither = _dither(hab_r, UNITS)
        won = torch.zeros_like(efficacy, dtype=torch.bool).scatter_(2, index, True)
        toward_h = _habituate(efficacy, p.habituation_target, p.habituation_rate, hab_dither).clamp(max=FIRED_MAX)
        e = torch.where(won, toward_h, efficacy)
        if p.forgetting:
            turn = torch.arange(self.sensors, device=e.device) == self.phase.unsqueeze(1)  # (B, S)
            recovering = ~won & (efficacy != NEVER_FIRED) & turn.unsqueeze(-1)
            e = torch.where(recovering, _habituate(efficacy, p.recovery_target, p.recovery_rate, hab_dither), e)

        keep = seen.view(-1, 1, 1)
        self.lag.copy_(torch.where(keep, lag, self.lag))
        self.weight.copy_(torch.where(keep.unsqueeze(-1), learned, weight))
        self.efficacy.copy_(torch.where(keep, e, efficacy))
        if p.network == "tkm":
            self.activity.copy_(torch.where(keep, activity, self.activity))
            self.trace.copy_(torch.where(keep, trace, self.trace))
        self.rng.copy_(torch.where(seen, rng, self.rng))
        self.phase.copy_(torch.where(seen, (self.phase + 1) % self.sensors, self.phase))
        return novelty, winner

    @torch.no_grad()
    def step(self, frame: SensorFrame) -> AgentStep:
        """The cycle behind the float agent's interface: a :class:`neotorch.neotaxis.robot.SensorFrame` in, an
        :class:`neotorch.neotaxis.agent.AgentStep` out (wheels turning at ``turn_speed`` while TURN, scaled down on
        the last frame of a turn so that it ends at its deadline, as the chip's motors stop on their tick)."""
        counts = (frame.readings.to(torch.float64) * 255).round().clamp(0, 255).long()
        t = (frame.timestamp.to(torch.float64) * 1000).round().long() & _MASK16
        interval = (t - self.last_ms) & _MASK16
        started = self.mode != START
        self.last_ms.copy_(t)
        out = self.cycle(counts, t)
        remaining = ((self.until - t) & _MASK16).masked_fill(out.mode != TURN, 0)
        fraction = torch.where(
            started & (interval > 0), (remaining.double() / interval.clamp(min=1).double()).clamp(max=1.0), 1.0
        )
        speed = (self.params.turn_speed / 127) * fraction * self.direction.double() * (out.mode == TURN).double()
        wheels = torch.stack([-speed, speed], -1).to(frame.readings.dtype)
        angle = wrap_angle(self.bearings.index_select(0, out.decision.clamp(min=0)))
        turn = angle.masked_fill(~out.turned, 0.0)
        return AgentStep(
            wheels=wheels,
            decision=out.decision,
            turn=turn,
            turn_done=out.ended,
            mode=out.mode,
            novelty=out.novelty.to(frame.readings.dtype) / 255,
            winner=out.winner,
            new=out.novelty == NEVER_FIRED,
        )

    def extra_repr(self) -> str:
        p = self.params
        return f"batch_size={self.batch_size}, network={p.network!r}, forgetting={p.forgetting}, lr={p.lr}/256"


def _habituate(e: Tensor, target: int, rate: int, dither: Tensor) -> Tensor:
    """The dithered habituation step of efficacies ``e`` towards ``target`` with the share ``rate`` (Q0.16)."""
    d = target - e
    return e + d.sign() * ((((d.abs() * rate) >> 8) + dither) >> 8)


def _popcount16(v: Tensor) -> Tensor:
    """The number of set bits of 16-bit integers."""
    bits = torch.arange(16, device=v.device)
    return ((v.unsqueeze(-1) >> bits) & 1).sum(-1)


def _comparator(candidate: Tensor, fresh: Tensor, novelty: Tensor, reading: Tensor) -> Tensor:
    """Fresh candidates by strongest reading, else candidates by largest novelty; ties lower; -1 for none."""
    use_fresh = fresh.any(-1, keepdim=True)
    pool = torch.where(use_fresh, fresh, candidate)
    key = torch.where(use_fresh, reading, novelty)
    sensors = key.shape[-1]
    order = torch.arange(sensors, 0, -1, device=key.device)
    score = torch.where(pool, key * (sensors + 1) + order, torch.full_like(key, -1))
    choice = score.argmax(-1)
    return torch.where(pool.any(-1), choice, torch.full_like(choice, -1))
