"""The agent loop: the neotaxis system driving any :class:`~neotorch.neotaxis.Robot`, one cycle per frame.

Each sensor frame goes to :class:`~neotorch.neotaxis.Neotaxis`; when the comparator picks a sensor the
robot turns to face that sensor's direction. The robot has no heading sensor, so turns are open loop:
turning in place at wheel command ``(-u, u)`` (counter-clockwise; ``(u, -u)`` clockwise) for
``|angle| / turn_rate`` seconds, timed by the robot's own frame timestamps, never by the host's clock.
On the last frame of a turn the wheel command is scaled down so that the remainder is covered by one
more frame interval (the last interval seen), which keeps the overshoot well below a sample's worth.

Every robot is in one of four modes, and the rules of each are:

========  ===============================  ==========================  ==========================
mode      wheels                           filters                     decisions
========  ===============================  ==========================  ==========================
READY     stopped                          learn from every frame      acted on
DWELL     stopped                          learn from every frame      one is waiting (redirect)
TURN      turning (comparator or scan)     see nothing (blind)         none
HOLD      stopped                          learn from every frame      none (settle / pause)
========  ===============================  ==========================  ==========================

* A robot starts in HOLD for ``warmup`` seconds from its first frame: its filters learn the
  surroundings before the first decision (every unit is new at first).
* A comparator-driven turn to sensor bearing ``b`` turns by ``b`` wrapped into ``(-180, 180]`` degrees
  (the shorter way). A decision for a sensor that already faces forwards (``b = 0``) moves nothing.
* With a ``dwell``, a decision is not acted on at once: the robot keeps still for ``dwell`` seconds
  (DWELL), its filters watching what was decided on, so that the detecting sensor learns the stimulus
  before it turns away; then the turn it decided on starts. The turn is reported (``AgentStep.turn``)
  on the frame it starts, the decision on the frame it was made.
* With ``redirect`` the comparator keeps choosing while the robot dwells: a decision for another sensor
  that is more novel than the waiting decision was when it was made replaces it, and the dwell starts again
  on it. An event that comes while the robot watches something that was only just novel is then answered
  rather than lost, while the odd noisy cycle of a sensor that knows its stimulus (only just above the
  threshold) does not take the robot from a clear event; a decision for the sensor being watched changes
  nothing.
* After a turn the robot holds still for ``settle`` seconds: the filters learn the stimuli that now
  fall on other sensors (a known light landing on another sensor is new to that sensor's filter) and
  the lag vectors refill with readings taken standing still; then it is READY again.
* With ``calm > 0`` the settle period (and the warm-up) is per sensor: a sensor that has been calm (not
  novel) for ``calm`` cycles in a row since the robot stopped may decide before the period is over (the
  decision ends it); the others wait for it to end. A known light that landed on another sensor keeps that
  sensor out of the comparator while it learns it, and an event on a sensor that has settled is acted on at
  once rather than lost in a hold that outlasts it. Rule of thumb: the evidence span.
* With ``skip_ahead`` a sensor that faces forwards is never a candidate: the robot already faces what it
  sees, and its novelty would otherwise hide a novel sensor elsewhere.
* ``scan_on_novelty`` (the paper's fix, end of section 4): after a comparator-driven turn the robot
  pauses ``scan_pause`` seconds, then four times turns a further 90 degrees counter-clockwise and
  pauses, so every sensor's filter sees every stimulus; the fourth quarter turn brings it back to the
  heading the comparator chose, and the settle period follows. Scan rotations are not decisions.

The learned state (the filters, the modes and their deadlines) lives in buffers, so
``state_dict()`` checkpoints the agent and ``load_state_dict()`` resumes it.

Example:
    >>> import torch
    >>> from neotorch.neotaxis import Neotaxis, NeotaxisConfig, SensorFrame
    >>> system = Neotaxis(1, 4, NeotaxisConfig(network="kmeans"), generator=torch.Generator().manual_seed(0))
    >>> agent = Agent(system, torch.tensor([0.0, 90.0, 180.0, 270.0]).deg2rad(),
    ...               AgentConfig(turn_rate_dps=90.0, settle=1.0, dwell=0.0))
    >>> def frame(k, light):
    ...     readings = torch.tensor([[0.1, 0.9 if light else 0.1, 0.1, 0.1]])
    ...     return SensorFrame(readings, torch.tensor([0.05 * k], dtype=torch.float64))
    >>> steps = [agent.step(frame(k, light=k >= 40)) for k in range(80)]
    >>> [(k, round(float(s.turn[0]), 3)) for k, s in enumerate(steps) if s.turn[0] != 0]
    [(45, 1.571)]
    >>> [k for k, s in enumerate(steps) if s.turn_done[0]]   # 90 degrees at 90 degrees/s: 20 frames
    [65]
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any, NamedTuple

import torch
from torch import Tensor, nn

from neotorch._validation import check_non_negative
from neotorch.angles import wrap_angle
from neotorch.neotaxis.networks import resolve
from neotorch.neotaxis.robot import Robot, SensorFrame
from neotorch.neotaxis.system import Neotaxis

__all__ = ["DWELL", "HOLD", "READY", "TURN", "Agent", "AgentConfig", "AgentStep", "run"]

#: Modes of :class:`Agent` (values of ``AgentStep.mode``).
READY, TURN, HOLD, DWELL = 0, 1, 2, 3
#: Seconds of slack when comparing a timestamp with a deadline (sums of sample periods round).
_EPSILON = 1e-6


@dataclass(frozen=True)
class AgentConfig:
    """How the agent moves. The defaults are the project's choices (``--profile default``).

    Args:
        turn_rate_dps: the robot's turning rate in place at wheel command ``turn_speed``, degrees per
            second (a calibration of the robot; the simulated robot's is ``2 * v * u / wheel_base``).
        turn_speed: wheel command for turning, a fraction of full speed in ``(0, 1]``.
        settle: seconds to hold still after every turn (decisions suspended, filters learning);
            ``None`` takes the network's tuned value (:attr:`~neotorch.neotaxis.Network.settle`: 10 s
            for the tuned networks, with ``calm``; 4 s otherwise). Rule of thumb: long enough for a known
            flashing light to become boring on a sensor that has not seen it; 4 s is ten slow-flash periods.
        scan_on_novelty: rotate through 360 degrees, pausing every 90, after each comparator turn.
        scan_pause: seconds to pause at each quarter of a scan.
        dwell: seconds to keep still between a decision and its turn (filters learning, decisions
            suspended but for a redirect); ``None`` takes the network's tuned value
            (:attr:`~neotorch.neotaxis.Network.dwell`: 2 s, the Neural Gas none). Rule of thumb: long enough for
            the detecting sensor to become bored of the stimulus, short enough that the turn still comes
            while it is new.
        redirect: while dwelling, a decision for another sensor that is more novel than the waiting one was
            replaces it and restarts the dwell (``False``: the robot turns to what it decided on first,
            whatever happens meanwhile).
        warmup: seconds to hold still from the first frame before the first decision (every unit is
            new at first, so every sensor is novel until its filter has learned the surroundings).
        calm: cycles a sensor must have been calm (not novel) in a row since the robot stopped before it
            may decide during the settle period or the warm-up; 0 suspends every decision until the period
            ends; ``None`` takes the network's (:attr:`~neotorch.neotaxis.Network.calm`).
        skip_ahead: a sensor facing forwards (bearing 0) is never a candidate.
    """

    turn_rate_dps: float = 180.0
    turn_speed: float = 1.0
    settle: float | None = None
    scan_on_novelty: bool = False
    scan_pause: float = 1.6
    warmup: float = 1.5
    dwell: float | None = None
    redirect: bool = True
    calm: int | None = None
    skip_ahead: bool = True

    def __post_init__(self) -> None:
        if not (self.turn_rate_dps > 0 and math.isfinite(self.turn_rate_dps)):
            raise ValueError(
                f"turn_rate_dps must be a positive number of degrees/s, got {self.turn_rate_dps}"
            )
        if not 0 < self.turn_speed <= 1:
            raise ValueError(f"turn_speed must be in (0, 1], got {self.turn_speed}")
        for name in ("settle", "scan_pause", "warmup", "dwell"):
            value = getattr(self, name)
            if value is not None:
                check_non_negative(name, value)
        if self.calm is not None and (isinstance(self.calm, bool) or not isinstance(self.calm, int) or self.calm < 0):
            raise ValueError(f"calm must be a whole number of cycles >= 0, got {self.calm!r}")

    @classmethod
    def paper(cls, **changes: Any) -> AgentConfig:
        """The paper's agent as written: it acts on every decision at once (no dwell, settle period or warm-up), and
        a decision for the front sensor is one (it moves nothing)."""
        return replace(cls(), settle=0.0, warmup=0.0, dwell=0.0, calm=0, skip_ahead=False, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data."""
        return asdict(self)


class AgentStep(NamedTuple):
    """What the agent did with one frame of ``B`` robots with ``S`` sensors.

    Attributes:
        wheels: ``(B, 2)`` the wheel command sent.
        decision: ``(B,)`` long, the sensor the comparator chose and the agent acted on, -1 for none.
        turn: ``(B,)`` float64, radians of the comparator-driven turn started at this frame (0: none).
        turn_done: ``(B,)`` bool, a comparator-driven turn finished at this frame.
        mode: ``(B,)`` long, the mode after this frame (:data:`READY`, :data:`TURN`, :data:`HOLD`).
        novelty: ``(B, S)`` novelty per sensor (for robots that were turning: what the filters would
            have said; they learned nothing).
        winner: ``(B, S)`` long, winning unit per sensor.
        new: ``(B, S)`` bool, the winner had never fired.
    """

    wheels: Tensor
    decision: Tensor
    turn: Tensor
    turn_done: Tensor
    mode: Tensor
    novelty: Tensor
    winner: Tensor
    new: Tensor


class Agent(nn.Module):
    """The neotaxis agent for ``B`` robots: decides with a :class:`Neotaxis`, turns open loop.

    Args:
        system: the neotaxis system (its ``batch_size`` and ``sensors`` are the robots').
        sensor_bearings: ``(S,)`` each sensor's direction, radians counter-clockwise from the heading.
        config: an :class:`AgentConfig`; kept as :attr:`config` with the settings it leaves to the network
            (``None``: ``settle``, ``dwell``) filled in with the network's (:func:`~neotorch.neotaxis.resolve`).

    Buffers:
        bearings: ``(S,)`` float64, the sensor bearings wrapped into ``(-pi, pi]``.
        mode: ``(B,)`` long, :data:`READY`, :data:`DWELL`, :data:`TURN` or :data:`HOLD`.
        until: ``(B,)`` float64, robot time at which the current dwell, turn or hold ends.
        pending: ``(B,)`` float64, radians of the turn decided on, while dwelling.
        pending_novelty: ``(B,)`` float64, the novelty of the sensor decided on when the decision was made, while
            dwelling (a redirect must exceed it).
        direction: ``(B,)`` float64, +1 counter-clockwise, -1 clockwise, for the current turn.
        scan_left: ``(B,)`` long, quarter turns of a scan still to come.
        comparator_turn: ``(B,)`` bool, the current turn is comparator-driven (not a scan rotation).
        last_time: ``(B,)`` float64, timestamp of the previous frame (NaN before the first).
        quiet: ``(B, S)`` long, cycles each sensor has been calm in a row since the robot stopped (counted up
            to ``calm``: a sensor that has settled stays settled until the robot moves).
    """

    bearings: Tensor
    mode: Tensor
    until: Tensor
    pending: Tensor
    pending_novelty: Tensor
    direction: Tensor
    scan_left: Tensor
    comparator_turn: Tensor
    last_time: Tensor
    quiet: Tensor

    def __init__(self, system: Neotaxis, sensor_bearings: Tensor, config: AgentConfig | None = None) -> None:
        super().__init__()
        if sensor_bearings.shape != (system.sensors,):
            raise ValueError(
                f"sensor_bearings must have shape ({system.sensors},), got {tuple(sensor_bearings.shape)}"
            )
        self.system = system
        settings = resolve(system.config, config or AgentConfig())
        self._settle, self._dwell, self._calm = settings.settle, settings.dwell, settings.calm
        self.config = replace(config or AgentConfig(), settle=self._settle, dwell=self._dwell, calm=self._calm)
        self._redirect = self.config.redirect and self._dwell > 0  # (without a dwell no robot ever waits)
        device = system.recent_new.device
        b = system.batch_size
        self.register_buffer("bearings", wrap_angle(sensor_bearings.to(device, torch.float64)))
        self.register_buffer("mode", torch.full((b,), READY, dtype=torch.long, device=device))
        self.register_buffer("until", torch.zeros(b, dtype=torch.float64, device=device))
        self.register_buffer("pending", torch.zeros(b, dtype=torch.float64, device=device))
        self.register_buffer("pending_novelty", torch.zeros(b, dtype=torch.float64, device=device))
        self.register_buffer("direction", torch.zeros(b, dtype=torch.float64, device=device))
        self.register_buffer("scan_left", torch.zeros(b, dtype=torch.long, device=device))
        self.register_buffer("comparator_turn", torch.zeros(b, dtype=torch.bool, device=device))
        self.register_buffer("last_time", torch.full((b,), math.nan, dtype=torch.float64, device=device))
        self.register_buffer("quiet", torch.zeros(b, system.sensors, dtype=torch.long, device=device))

    @property
    def settle(self) -> float:
        """Seconds held still after each turn: the configured value, or the network's (the configuration's)."""
        return self._settle

    @property
    def dwell(self) -> float:
        """Seconds between a decision and its turn: the configured value, or the network's (the configuration's)."""
        return self._dwell

    @property
    def turn_rate(self) -> float:
        """Radians per second at the turning wheel command."""
        return math.radians(self.config.turn_rate_dps)

    def reset_state(self) -> None:
        """Forget everything: the system's learning and the motion state."""
        self.system.reset_state()
        self.mode.fill_(READY)
        self.until.zero_()
        self.pending.zero_()
        self.pending_novelty.zero_()
        self.direction.zero_()
        self.scan_left.zero_()
        self.comparator_turn.zero_()
        self.last_time.fill_(math.nan)
        self.quiet.zero_()

    @torch.no_grad()
    def step(self, frame: SensorFrame) -> AgentStep:
        """One cycle: classify the frame, act on a decision or carry on turning or holding."""
        # each buffer is read once (module attribute look-ups cost as much as a small kernel at B = 1)
        mode, until, direction, scan_left, comparator_turn, last_time = (
            self.mode, self.until, self.direction, self.scan_left, self.comparator_turn, self.last_time
        )  # fmt: skip
        b = self.system.batch_size
        t = frame.timestamp.to(until.device, torch.float64)
        if t.shape != (b,):
            raise ValueError(f"frame timestamp must have shape ({b},), got {tuple(t.shape)}")
        cfg = self.config
        interval = torch.nan_to_num(t - last_time, nan=0.0)
        first = last_time.isnan()
        last_time.copy_(t)
        # a robot starts by holding still for the warm-up: its filters learn the surroundings
        mode.masked_fill_(first, HOLD)
        until.copy_(torch.where(first, t + cfg.warmup, until))

        # turns and holds that end at this frame (a robot that ends a turn now holds, it has not held)
        due = t >= until - _EPSILON
        ended = (mode == TURN) & due
        holding = (mode == HOLD) & due
        released = (mode == DWELL) & due
        turn_done = ended & comparator_turn
        # most frames end nothing: the mode changes below are then skipped (they would change nothing)
        if bool((ended | holding).any()):
            scanning = scan_left > 0
            hold_for = torch.where(scanning, cfg.scan_pause, self.settle)
            mode.masked_fill_(ended, HOLD)
            until.copy_(torch.where(ended, t + hold_for, until))
            comparator_turn.masked_fill_(ended, False)
            # holds that end at this frame: the next quarter of a scan, or READY
            quarter = holding & scanning
            scan_left.sub_(quarter.long())
            mode.masked_fill_(holding & ~quarter, READY)
            self._start_turn(quarter, torch.full_like(t, math.pi / 2), t)

        # the filters see the frames of robots standing still; decisions count when READY, and with calm > 0 those of
        # the calm sensors of a robot settling (or warming up) too
        calm = self._calm
        # the sensors that may be candidates whatever the mode: all, or all but those facing forwards
        eligible = self.bearings.ne(0).expand(b, -1) if cfg.skip_ahead else None
        # robots that may decide without settling: READY, and with a redirect those dwelling
        ready = mode == READY
        if self._redirect:
            dwelling = (mode == DWELL) & ~released
            ready = ready | dwelling
        if calm > 0:
            quiet = self.quiet
            quiet.masked_fill_((ended | first).unsqueeze(-1), 0)
            settling = (mode == HOLD) & (scan_left == 0)
            deciding = ready | settling
            settled = ready.unsqueeze(-1) | (settling.unsqueeze(-1) & quiet.ge(calm))
            eligible = settled if eligible is None else settled.logical_and_(eligible)
        else:
            deciding = ready
        still = mode != TURN
        out = self.system(frame.readings, active=still, eligible=eligible)
        decision = out.decision.masked_fill(~deciding, -1)
        if calm > 0:
            counting = still.unsqueeze(-1) & quiet.lt(calm)
            quiet.copy_(quiet.where(~counting, (quiet + 1).masked_fill_(out.novelty > self.system.config.threshold, 0)))
            mode.masked_fill_(settling & (decision >= 0), READY)  # a decision taken while settling ends the hold
        chosen = decision.clamp(min=0)
        angle = self.bearings[chosen]
        strength = out.novelty.gather(-1, chosen.unsqueeze(-1)).squeeze(-1)
        if self._redirect:  # a dwelling robot takes a decision for another sensor more novel than the waiting one
            redirect = (angle != self.pending) & (strength > self.pending_novelty)
            decision.masked_fill_(dwelling & ~redirect, -1)
        moves = (decision >= 0) & (angle != 0)
        if self.dwell > 0:  # a decision waits while the robot watches; the dwells that end now turn
            if bool(moves.any()):
                mode.masked_fill_(moves, DWELL)
                until.copy_(torch.where(moves, t + self.dwell, until))
                self.pending.copy_(torch.where(moves, angle, self.pending))
                self.pending_novelty.copy_(torch.where(moves, strength, self.pending_novelty))
            moves, angle = released, torch.where(released, self.pending, angle)
        if bool(moves.any()):
            self._start_turn(moves, angle, t)
            comparator_turn.logical_or_(moves)
            if cfg.scan_on_novelty:
                scan_left.masked_fill_(moves, 4)

        # wheels: full turning speed, scaled down on the last frame of a turn
        remaining = (until - t).clamp(min=0.0)
        fraction = torch.where(interval > 0, (remaining / interval.clamp(min=1e-9)).clamp(max=1.0), 1.0)
        speed = cfg.turn_speed * fraction * (mode == TURN).to(torch.float64) * direction
        wheels = torch.stack([-speed, speed], -1).to(frame.readings.dtype)
        turn = angle.masked_fill(~moves, 0.0)
        return AgentStep(wheels, decision, turn, turn_done, mode.clone(), out.novelty, out.winner, out.new)

    def _start_turn(self, which: Tensor, angle: Tensor, t: Tensor) -> None:
        duration = angle.abs() / self.turn_rate
        self.mode.masked_fill_(which, TURN)
        self.until.copy_(torch.where(which, t + duration, self.until))
        self.direction.copy_(torch.where(which, torch.sign(angle), self.direction))

    def extra_repr(self) -> str:
        c = self.config
        return (
            f"turn_rate_dps={c.turn_rate_dps}, settle={self.settle}, calm={self._calm}, dwell={self.dwell}, "
            f"redirect={c.redirect}, "
            f"skip_ahead={c.skip_ahead}, scan_on_novelty={c.scan_on_novelty}, scan_pause={c.scan_pause}"
        )


def run(agent: Agent, robot: Robot, frames: int) -> list[AgentStep]:
    """Drive ``robot`` with ``agent`` for ``frames`` sensor frames; returns every step. Stops the robot."""
    if robot.batch_size != agent.system.batch_size or robot.sensors != agent.system.sensors:
        raise ValueError(
            f"agent is for {agent.system.batch_size} robots with {agent.system.sensors} sensors, "
            f"robot has {robot.batch_size} with {robot.sensors}"
        )
    steps = []
    try:
        for _ in range(frames):
            step = agent.step(robot.read())
            robot.drive(step.wheels)
            steps.append(step)
    finally:
        robot.stop()
    return steps
