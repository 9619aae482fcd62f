"""The COP (computer operating properly) watchdog: serviced by writing $55 then $AA to COPRST.

When enabled (CONFIG's NOCOP bit programmed to 0), the COP resets the chip through the vector at $FFFA
unless the $55/$AA sequence arrives within its timeout: ``2**(15 + 2 * CR)`` E cycles, CR from OPTION
(16.4 ms, 65.5 ms, 262 ms or 1.05 s at a 2 MHz E clock). The board asks :meth:`Cop.expired` at the
cycle of :meth:`Cop.next_event`.

>>> from bridge.hc11.option import OptionRegister
>>> cop = Cop(OptionRegister(), enabled=True)
>>> cop.next_event()
32768
>>> cop.write(1000, 0x55); cop.write(1010, 0xAA); cop.next_event()
33778
"""

from __future__ import annotations

from bridge.hc11.option import OptionRegister
from bridge.hc11.registers import COPRST, NEVER, Reader, Writer


class Cop:
    """The COP timer; ``enabled=False`` models a part whose CONFIG has NOCOP set.

    Attributes:
        services: completed $55/$AA sequences.
        timeouts: COP resets.
    """

    def __init__(self, option: OptionRegister, enabled: bool = True) -> None:
        self.option = option
        self.enabled = enabled
        self.services = 0
        self.timeouts = 0
        self.reset(0)

    def reset(self, now: int) -> None:
        self._armed = False
        self._cleared_at = now

    def timeout_cycles(self) -> int:
        return 1 << (15 + 2 * self.option.cop_rate)

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        return {COPRST: (lambda now: 0, self.write)}

    def write(self, now: int, value: int) -> None:
        if value == 0x55:
            self._armed = True
        elif value == 0xAA and self._armed:
            self._armed = False
            self._cleared_at = now
            self.services += 1

    def sync(self, now: int) -> None:
        pass

    def next_event(self) -> int:
        return self._cleared_at + self.timeout_cycles() if self.enabled else NEVER

    def expired(self, now: int) -> bool:
        """The timeout has run out by cycle ``now`` (the chip resets)."""
        return self.enabled and now >= self.next_event()

    def pending(self) -> int | None:
        return None
