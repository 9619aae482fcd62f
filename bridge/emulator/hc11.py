"""The firmware on the emulated board as the robot behind ``neotaxis emulate --hc11``.

:class:`Hc11Backend` is a :class:`~bridge.emulator.backend.RobotBackend`: the emulator front hands it
host bytes and robot times; it runs the board (:class:`~bridge.hc11.robot.Hc11Robot`) to each time
and returns what the SCI transmitted. The simulated light world is tied to the chip's pins:

* the firmware's sampling instants are the A/D sweeps it reads; at each, the world moves to that
  instant and its four 8-bit counts become the input levels of AN0-AN3 (``count / 255`` of the span,
  which the converter turns back into the same count);
* the wheel speeds are read off the motor pins every millisecond of robot time, and the world's
  wheels follow them from that instant.

Robot time is the board's E-clock time since power-on, and it is the front's robot time: the front
runs the board in slices of at most 20 ms and takes host bytes onto the SCI's line at the board's own
time, where they are shifted in at 9600 baud of that time however slow the board runs against the wall
clock (a board that falls behind slips; see :mod:`bridge.emulator.emulator`). The firmware's millisecond clock counts
its 1 ms ticks (output compare 4) since reset, which is what a :class:`~bridge.emulator.backend.Truth`
carries as ``robot_ms`` so that the recorder pairs it with the frame's ``time_ms``.

The headroom (:meth:`Hc11Backend.headroom`) is how many times faster than real time the emulation
ran: robot seconds advanced per wall second spent running the board.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import torch

from bridge.emulator.backend import Truth
from bridge.firmware import ONBOARD_IMAGE
from bridge.hc11.registers import E_CLOCK_HZ, VECTOR_OC
from bridge.hc11.robot import Hc11Robot
from bridge.hc11.srecord import load_srecords
from sims.sensors import FULL_SCALE
from sims.world import LightWorld

__all__ = ["Hc11Backend", "firmware_line"]

#: E cycles between looks at the motor pins (1 ms)
WHEEL_POLL_CYCLES = E_CLOCK_HZ // 1000
TICK_VECTOR = VECTOR_OC[4]


def firmware_line(report: dict[str, Any]) -> str:
    """The line ``firmware sha256=<hex> instructions=<n> cycles=<n>`` of a :meth:`Hc11Backend.report`.

    >>> firmware_line({"sha256": "ab" * 32, "instructions": 5, "cycles": 9, "headroom": None})[:24]
    'firmware sha256=abababab'
    """
    return f"firmware sha256={report['sha256']} instructions={report['instructions']} cycles={report['cycles']}"


def onboard_robot(world: LightWorld, network: str, *, forgetting: bool = True, seed: int = 0) -> Hc11Robot:
    """The onboard image on the board, its EEPROM programmed for ``network`` and the world's robot: the
    project's settings (:meth:`neotorch.neotaxis.onboard.OnboardParams.for_network`) with the turn times of the world's
    turning rate at full wheel command, and the generator seeded from ``seed``."""
    from neotorch.neotaxis.onboard import OnboardParams, turn_times

    turns = turn_times(world.sensor_bearings.tolist(), math.degrees(world.drive.nominal_turn_rate))
    params = OnboardParams.for_network(network, forgetting=forgetting, seed=seed, turn_ms=turns)
    return Hc11Robot(load_srecords(ONBOARD_IMAGE), eeprom=params.to_eeprom())


class Hc11Backend:
    """The 68HC11 firmware on the emulated board, in a one-robot :class:`~sims.world.LightWorld`.

    Args:
        world: a light world of one robot (``B = 1``) at time 0, with four sensors.
        robot: the emulated board (default: the committed firmware image, COP on).
        clock: wall clock for the headroom, monotonic seconds.

    Raises:
        ValueError: the world holds more than one robot, or not four sensors.
    """

    def __init__(
        self,
        world: LightWorld,
        robot: Hc11Robot | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if world.batch_size != 1 or world.sensors != 4:
            raise ValueError(
                f"Hc11Backend: expected a world of one robot with 4 sensors, got B = {world.batch_size}, "
                f"{world.sensors} sensors"
            )
        self.world = world
        self.robot = robot if robot is not None else Hc11Robot()
        self.robot.board.adc.source = self._sample
        self._clock = clock
        self._busy = 0.0
        self._truths: list[Truth] = []
        self._wheels = (0.0, 0.0)

    def __repr__(self) -> str:
        return f"Hc11Backend({self.robot!r}, headroom={self.headroom():.1f})"

    def receive(self, data: bytes, t: float) -> None:
        """Host bytes onto the SCI's line at ``t``: they wait there and are shifted in at its baud rate."""
        self._run_until(t)
        self.robot.receive(data)

    def advance(self, t: float) -> bytes:
        """Run the board to ``t`` (the front's slice); the bytes it sent meanwhile."""
        self._run_until(t)
        return self.robot.take_output()

    def truths(self) -> list[Truth]:
        truths, self._truths = self._truths, []
        return truths

    def reset(self) -> None:
        """Power the chip off and on: the reset vector, every peripheral at its reset state."""
        self.robot.board.reset()

    def headroom(self) -> float:
        """Robot seconds per wall second spent running the board (inf before any run)."""
        return self.robot.seconds / self._busy if self._busy > 0 else math.inf

    def report(self) -> dict[str, str | int | float | None]:
        """What the chip ran, as data: the ``sha256`` of the image's data bytes in address order, the
        ``instructions`` and E-clock ``cycles`` it executed, and its :meth:`headroom` (``None`` before any run).
        """
        board = self.robot.board
        headroom = self.headroom()
        return {
            "sha256": self.robot.image.sha256(),
            "instructions": board.instructions,
            "cycles": board.cpu.cycles,
            "headroom": headroom if math.isfinite(headroom) else None,
        }

    def firmware_line(self) -> str:
        """``firmware sha256=<hex> instructions=<n> cycles=<n>``: what the chip ran (:meth:`report`)."""
        return firmware_line(self.report())

    def _run_until(self, t: float) -> None:
        began = self._clock()
        board = self.robot.board
        target = round(t * E_CLOCK_HZ)
        while board.cpu.cycles < target:
            board.run_until(min(target, board.cpu.cycles + WHEEL_POLL_CYCLES))
            wheels = self.robot.wheels()
            if wheels != self._wheels:
                self._move_to(self.robot.seconds)
                self._wheels = wheels
                self.world.set_wheels(torch.tensor([wheels], dtype=torch.float64))
        self._move_to(self.robot.seconds)
        self._busy += self._clock() - began

    def _sample(self, cycle: int) -> Sequence[float]:
        board = self.robot.board
        self._move_to(cycle / E_CLOCK_HZ)
        counts = [int(c) for c in self.world.counts()[0].tolist()]
        with torch.no_grad():
            self.world.samples += 1  # the next sample's noise is a new draw
        self._truths.append(
            Truth(
                robot_ms=board.interrupts[TICK_VECTOR],  # ticks since reset: the firmware's ms clock
                heading_deg=math.degrees(float(self.world.true_heading[0])),
                lights=tuple(bool(lit) for lit in self.world.lit()[0].tolist()),
                wheels=self._wheels,
            )
        )
        return [c / FULL_SCALE for c in counts]

    def _move_to(self, t: float) -> None:
        dt = t - float(self.world.time[0])
        if dt > 0:
            self.world.step(dt)
