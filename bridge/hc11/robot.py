"""The firmware on the emulated board, seen as a robot on a serial line: bytes in, bytes out, sensors, wheels.

:class:`Hc11Robot` is the seam between the board and whatever drives it (the emulator front, the
tests): host bytes go into the SCI's line at the current emulated time and are shifted in at the
line's baud rate; transmitted bytes come out with the time their stop bit ended; the simulated world
sets the four light sensors' input levels (AN0-AN3) and reads the wheel speeds off the motor pins.

>>> robot = Hc11Robot()
>>> robot.run_until(0.07)
>>> from bridge.protocol import Direction, FrameDecoder
>>> [f.message.__class__.__name__ for f in FrameDecoder(Direction.ROBOT_TO_HOST).feed(robot.take_output(), 0.07)]
['Hello', 'Sensors']
>>> robot.wheels()
(0.0, 0.0)
"""

from __future__ import annotations

from collections.abc import Sequence

from bridge.firmware import IMAGE
from bridge.hc11.board import Board
from bridge.hc11.registers import E_CLOCK_HZ
from bridge.hc11.srecord import Image, load_srecords

#: the light sensors' A/D channels, sensor 0 first
SENSOR_CHANNELS = 4


class Hc11Robot:
    """The reference firmware (or ``image``) running on an emulated 68HC711E9 board.

    Args:
        image: the firmware image; default the committed ``bridge/firmware/neotaxis.s19``.
        cop_enabled: the COP watchdog runs (a firmware that stops servicing it is reset).
        ram_fill: RAM contents at power-on (tests paint RAM to measure the stack's high-water mark).
        eeprom: bytes programmed into the EEPROM from ``$B600`` before power-on (the onboard image's
            parameter block, ``neotorch.neotaxis.onboard.OnboardParams.to_eeprom``); ``None`` keeps the image's.
    """

    def __init__(
        self,
        image: Image | None = None,
        *,
        cop_enabled: bool = True,
        ram_fill: int = 0x00,
        eeprom: bytes | None = None,
    ) -> None:
        self.image = image if image is not None else load_srecords(IMAGE)
        self.board = Board(self.image, cop_enabled=cop_enabled, ram_fill=ram_fill, eeprom=eeprom)

    def __repr__(self) -> str:
        return (
            f"Hc11Robot(firmware={self.image.sha256()[:12]}, seconds={self.seconds:.3f}, "
            f"instructions={self.board.instructions}, cycles={self.board.cpu.cycles})"
        )

    @property
    def seconds(self) -> float:
        """Emulated time since power-on."""
        return self.board.seconds

    def receive(self, data: bytes) -> None:
        """Bytes from the host, put on the line now; the SCI shifts them in at its baud rate."""
        self.board.sci.receive(data, at=self.board.cpu.cycles)

    def run_until(self, seconds: float) -> None:
        """Run the firmware up to emulated time ``seconds`` (no-op when that is past)."""
        self.board.run_until(round(seconds * E_CLOCK_HZ))

    def take_output(self) -> bytes:
        """The bytes transmitted so far that were not taken yet (each one whole, stop bit sent)."""
        return bytes(byte for _, byte in self.take_timed_output())

    def take_timed_output(self) -> list[tuple[float, int]]:
        """Like :meth:`take_output`, with the emulated time each byte's stop bit ended."""
        return [
            (cycle / E_CLOCK_HZ, byte) for cycle, byte in self.board.sci.take_output(self.board.cpu.cycles)
        ]

    def set_sensors(self, levels: Sequence[float]) -> None:
        """The light sensors' input levels (AN0 = sensor 0, ...) as fractions of the A/D's span."""
        if len(levels) != SENSOR_CHANNELS:
            raise ValueError(f"expected {SENSOR_CHANNELS} sensor levels, got {len(levels)}")
        self.board.adc.set_inputs(levels)

    def wheels(self) -> tuple[float, float]:
        """(left, right) wheel speeds as signed fractions of full speed, from the motor pins now."""
        self.board.timer.sync(self.board.cpu.cycles)
        return self.board.motors.wheels()
