"""OPTION ($1039), the system configuration register: A/D power-up and the COP timeout rate.

ADPU (bit 7) powers the A/D converter. CR1-CR0 (bits 1-0) select the COP timeout and, like the other
time-protected bits, can be written only in the first 64 E cycles after reset.

>>> option = OptionRegister()
>>> option.write(10, 0x81); option.adpu, option.cop_rate
(True, 1)
>>> option.write(100, 0x03); option.adpu, option.cop_rate
(False, 1)
"""

from __future__ import annotations

from bridge.hc11.registers import OPTION, Reader, Untimed, Writer

ADPU = 0x80
PROTECTED_CYCLES = 64


class OptionRegister(Untimed):
    """OPTION, with its time-protected bits."""

    def __init__(self) -> None:
        self.reset(0)

    def reset(self, now: int) -> None:
        self.value = 0x10  # DLY set, CR = 0
        self._origin = now

    @property
    def adpu(self) -> bool:
        return bool(self.value & ADPU)

    @property
    def cop_rate(self) -> int:
        """CR1-CR0: the COP timeout is ``2**(15 + 2 * rate)`` E cycles."""
        return self.value & 0x03

    def write(self, now: int, value: int) -> None:
        keep = 0x03 if now - self._origin >= PROTECTED_CYCLES else 0x00
        self.value = (value & ~keep & 0xFF) | (self.value & keep)

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        return {OPTION: (lambda now: self.value, self.write)}
