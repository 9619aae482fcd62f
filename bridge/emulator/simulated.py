"""The Python robot behind the emulated port: the reference :class:`~bridge.protocol.RobotLink` in a light world.

:class:`SimulatedRobot` is a :class:`~bridge.emulator.backend.RobotBackend`. Host bytes come in as
through a UART: each is received when its stop bit has arrived, one byte time (``10 / baud``) after
the one before (bytes put on the line while it is busy wait their turn), so a command takes effect
when its last byte is in, about 9 ms after the host wrote a ``WHEELS`` frame at 9600 baud, as on the
68HC11 board. Wheel commands move the simulated robot of a one-world :class:`sims.world.LightWorld`
from that instant; at each of the link's sampling instants the world is moved to that instant and its
sensors' 8-bit counts go into the ``SENSORS`` frame (the world moves only then and when the wheels
change: a step of the world is the robot's main cost). The world's own sampling jitter is not used:
this robot samples on its timer, which is the point of protocol v1. The link watchdog runs on that
timer too: a trip stops the simulated wheels at its own instant (:attr:`RobotLink.watchdog_due_ms
<bridge.protocol.robot_link.RobotLink.watchdog_due_ms>`), between ``watchdog_ms - 1`` and
``watchdog_ms`` after the last command's last byte arrived, whatever the sampling instants.

:func:`experiment_world` builds the world of a scenario file (``sims/scenarios/*.toml``, the format
of :mod:`sims.scenario`); without one, Experiment 1 of ``table1.toml``, its lights standing still
where a layout puts them (:func:`sims.scenario.fixed_lights`).

>>> robot = SimulatedRobot(experiment_world(seed=0))
>>> from bridge.protocol import Direction, FrameDecoder
>>> frames = FrameDecoder(Direction.ROBOT_TO_HOST).feed(robot.advance(0.1), now=0.0)
>>> [type(f.message).__name__ for f in frames]
['Hello', 'Sensors', 'Sensors']
>>> robot.truths()[-1]
Truth(robot_ms=100, heading_deg=0.0, lights=(False, False, False), wheels=(0.0, 0.0))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from bridge.emulator.backend import Truth
from bridge.emulator.pacing import Pacer
from bridge.protocol.robot_link import RobotLink
from sims.world import LightWorld

if TYPE_CHECKING:
    from sims.settings import Assignment

__all__ = ["SimulatedRobot", "experiment_world"]

WHEEL_SCALE = 127


def experiment_world(
    scenario: str | Path | None = None,
    *,
    seed: int = 0,
    experiment: int = 1,
    layout: str = "start",
    overrides: Sequence[str | Assignment] = (),
) -> LightWorld:
    """The one-world light world of ``experiment`` in a scenario file (default: ``table1.toml``) with
    ``overrides``, its lights laid out by ``layout``.

    Raises:
        ValueError: the file is missing or invalid, or has no such experiment (the valid ones are listed).
    """
    from sims.scenario import fixed_lights, load_scenario

    loaded = load_scenario(scenario, overrides)
    variants = loaded.variants()
    chosen = [v for v in variants if v.experiment == experiment]
    if not chosen:
        numbers = sorted({v.experiment for v in variants})
        raise ValueError(f"scenario {loaded.source}: no experiment {experiment}; experiments: {numbers}")
    return loaded.make_world([fixed_lights(chosen[0], layout)], [seed])


class SimulatedRobot:
    """A :class:`~bridge.protocol.RobotLink` whose sensors and wheels are those of a simulated robot.

    Args:
        world: a :class:`~sims.world.LightWorld` of one world (``B = 1``), at time 0.
        link: the robot's protocol state (default: a fresh :class:`RobotLink` with the world's sensor
            count, 50 ms sampling and a 500 ms watchdog).
        keep_truths: keep each sample's :class:`~bridge.emulator.backend.Truth` for :meth:`truths`
            (``False``, when nobody records them, saves reading the lights at every sample).

    Raises:
        ValueError: the world holds more than one robot.
    """

    def __init__(self, world: LightWorld, link: RobotLink | None = None, *, keep_truths: bool = True) -> None:
        if world.batch_size != 1:
            raise ValueError(
                f"SimulatedRobot: expected a world of one robot (B = 1), got B = {world.batch_size}"
            )
        self.world = world
        self.link = link or RobotLink(sensors=world.sensors)
        link = self.link
        #: what a power-on makes the link again (the settings it started with, whatever CONFIG changed since)
        self._power_on = (link.sensors, link.firmware_id, link.sample_period_ms, link.watchdog_ms, link.baudrate)
        self._epoch = 0.0  # robot time of the last power-on (the link's clock counts from it)
        self._now = 0.0  # robot time the robot has been run to
        self._truths: list[Truth] = []
        self._keep_truths = keep_truths
        self._held: tuple[int, int] = (0, 0)
        self._line = Pacer(self.link.baudrate)  # host bytes on their way in

    def __repr__(self) -> str:
        return f"SimulatedRobot(link={self.link!r}, t={float(self.world.time[0]):.3f} s)"

    def receive(self, data: bytes, t: float) -> None:
        self._run_until(t)
        self._line.push(data, t)

    def advance(self, t: float) -> bytes:
        self._run_until(t)
        return self.link.data_to_send(self._ms(t))

    def truths(self) -> list[Truth]:
        truths, self._truths = self._truths, []
        return truths

    def reset(self) -> None:
        sensors, firmware_id, period_ms, watchdog_ms, baudrate = self._power_on
        self.link = RobotLink(
            sensors, firmware_id=firmware_id, sample_period_ms=period_ms, watchdog_ms=watchdog_ms, baudrate=baudrate
        )
        self._epoch = self._now  # the new link's clock counts from now
        self._line.clear()  # bytes on their way in are lost with the receiver that was taking them
        self._hold_wheels(self._now)

    def _ms(self, t: float) -> int:
        """Robot time ``t`` (s, since the emulator's start) on the link's millisecond clock (since its power-on)."""
        return _ms(t - self._epoch)

    def _run_until(self, t: float) -> None:
        """Everything up to robot time ``t`` in order: sampling instants, watchdog trips, received host bytes."""
        while True:
            byte_at = self._line.next_due()
            watchdog_ms = self.link.watchdog_due_ms
            sample_ms = self.link.next_sample_ms
            sample_at = self._epoch + sample_ms / 1000
            watchdog_at = math.inf if watchdog_ms is None else self._epoch + watchdog_ms / 1000
            if byte_at is not None and byte_at <= t and byte_at < min(sample_at, watchdog_at):
                self.link.receive(self._line.pop_due(byte_at), self._ms(byte_at))
                self._hold_wheels(byte_at)
            elif watchdog_ms is not None and watchdog_at <= t and watchdog_at < sample_at:
                self.link.tick(watchdog_ms)  # the link watchdog on its own timer: the motors stop now
                self._hold_wheels(watchdog_at)
            elif sample_at <= t:
                self._sample(sample_at, sample_ms)
            else:
                self._now = max(self._now, t)
                return

    def _sample(self, at: float, robot_ms: int) -> None:
        """The sampling instant ``at`` (``robot_ms`` on the robot's clock): the world moved there, its counts
        sent, its truth kept."""
        self._move_to(at)
        counts = self.world.counts()[0]
        self.link.send_sample([int(c) for c in counts.tolist()])
        with torch.no_grad():
            self.world.samples += 1  # the sensor noise of the next sample is a new draw
        self._hold_wheels(at)  # the watchdog may have stopped the motors at this instant
        if self._keep_truths:
            self._truths.append(
                Truth(
                    robot_ms=robot_ms,
                    heading_deg=math.degrees(float(self.world.true_heading[0])),
                    lights=tuple(bool(lit) for lit in self.world.lit()[0].tolist()),
                    wheels=(self._held[0] / WHEEL_SCALE, self._held[1] / WHEEL_SCALE),
                )
            )

    def _move_to(self, t: float) -> None:
        dt = t - float(self.world.time[0])
        if dt > 0:
            self.world.step(dt)

    def _hold_wheels(self, t: float) -> None:
        """The link's wheels from robot time ``t`` on (the world moves to ``t`` first if they change)."""
        if self.link.wheels != self._held:
            self._move_to(t)  # the wheels held so far drove the robot until now
            self._held = self.link.wheels
            self.world.set_wheels(torch.tensor([self._held], dtype=torch.float64) / WHEEL_SCALE)


def _ms(t: float) -> int:
    """Robot seconds as the robot's millisecond counter (floor, with a guard against 0.3 * 1000 = 299.99...)."""
    return math.floor(t * 1000 + 1e-6)
