"""The EEPROM's programming register PPROG ($103B): how the firmware erases and programs its EEPROM bytes.

The E9's 512 bytes of EEPROM at ``$B600-$B7FF`` read like ROM. To change a byte the firmware latches it
(EELAT), writes the address (and, to program, the data), switches the programming voltage on (EEPGM), waits
at least 10 ms and switches it off:

* erase (ERASE with BYTE: one byte; with ROW: its 16-byte row; neither: all 512) sets the bytes to ``$FF``;
* program clears bits: the byte becomes ``old & data`` (so a byte is erased first, then programmed).

The board hands writes to the EEPROM's addresses to :meth:`Eeprom.latch` while EELAT is set (they are
ignored otherwise). A programming pulse shorter than 10 ms changes nothing and is counted in
:attr:`Eeprom.short_pulses`. Reads while EELAT is set are not modelled (they read the array).

>>> memory = bytearray(0x10000); memory[0xB600] = 0x5A
>>> eeprom = Eeprom(memory)
>>> eeprom.write(0, 0x16); eeprom.latch(0xB600, 0); eeprom.write(10, 0x17); eeprom.write(20_010, 0x00)
>>> hex(memory[0xB600])
'0xff'
>>> eeprom.write(30_000, 0x02); eeprom.latch(0xB600, 0x3C); eeprom.write(30_010, 0x03); eeprom.write(30_100, 0x00)
>>> hex(memory[0xB600]), eeprom.short_pulses
('0xff', 1)
"""

from __future__ import annotations

from bridge.hc11.registers import E_CLOCK_HZ, PPROG, Reader, Untimed, Writer

EEPROM_START, EEPROM_END = 0xB600, 0xB7FF
#: PPROG's bits
BYTE, ROW, ERASE, EELAT, EEPGM = 0x10, 0x08, 0x04, 0x02, 0x01
#: the shortest programming pulse that takes (10 ms)
PULSE_CYCLES = E_CLOCK_HZ // 100


class Eeprom(Untimed):
    """PPROG and the latch of the EEPROM's array (``memory``, the CPU's).

    Attributes:
        programmed: bytes erased or programmed; short_pulses: pulses under 10 ms (nothing changed).
    """

    def __init__(self, memory: bytearray) -> None:
        self.memory = memory
        self.programmed = 0
        self.short_pulses = 0
        self.reset(0)

    def reset(self, now: int) -> None:
        self.pprog = 0
        self._address: int | None = None
        self._data = 0xFF
        self._since: int | None = None

    @property
    def latched(self) -> bool:
        """EELAT is set: writes to the EEPROM's addresses go to its latch."""
        return bool(self.pprog & EELAT)

    def latch(self, address: int, value: int) -> None:
        """A write to the EEPROM's ``address`` while latched: the address and data to erase or program."""
        self._address, self._data = address, value

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        return {PPROG: (lambda now: self.pprog, self.write)}

    def write(self, now: int, value: int) -> None:
        before = self.pprog
        self.pprog = value & 0xFF
        if value & EEPGM and not before & EEPGM:
            self._since = now
        elif before & EEPGM and not value & EEPGM and self._since is not None:
            if now - self._since >= PULSE_CYCLES:
                self._apply(before)
            else:
                self.short_pulses += 1
            self._since = None
        if not value & EELAT:
            self._address = None

    def _apply(self, mode: int) -> None:
        memory, address = self.memory, self._address
        if mode & ERASE:
            if mode & BYTE and address is not None:
                span = range(address, address + 1)
            elif mode & ROW and address is not None:
                start = address & ~0x0F
                span = range(start, start + 16)
            else:
                span = range(EEPROM_START, EEPROM_END + 1)
            for where in span:
                memory[where] = 0xFF
            self.programmed += len(span)
        elif address is not None:
            memory[address] &= self._data
            self.programmed += 1
