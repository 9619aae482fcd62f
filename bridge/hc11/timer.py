"""The main timer: the free-running counter TCNT, five output compares with their pins, and overflow.

TCNT counts E cycles divided by the prescaler (TMSK2 bits PR1-PR0: 1, 4, 8 or 16; writable only in the
first 64 cycles after reset) from 0 at reset, so its value is computed from the cycle counter, never
stepped. Output compare ``n`` sets its flag in TFLG1 when TCNT becomes equal to TOCn, and acts on its
pin: OC2-OC5 drive PA6-PA3 as TCTL1 says (none, toggle, clear, set); OC1 drives every pin whose OC1M bit
is set to its OC1D bit. CFORC forces those actions now, without a flag. TOF (TFLG2) sets on the wrap.

A pin that OC1 sets and OCn clears is a PWM output: high for ``(TOCn - TOC1) mod 65536`` counts of
every 65536 (:meth:`Timer.duty`). That is how the firmware drives the motors with no interrupts.

Interrupts: OCnF with OCnI (vectors ``$FFE8`` .. ``$FFE0``, OC1 first), TOF with TOI (``$FFDE``).

>>> timer = Timer()
>>> timer.write(0, 0x1C, 0x07); timer.write(0, 0x1D, 0xD0)   # TOC4 = 2000
>>> timer.write(0, 0x22, 0x10)                               # OC4I
>>> timer.next_event()
2000
>>> timer.sync(2000); hex(timer.pending() or 0)
'0xffe2'
"""

from __future__ import annotations

from bridge.hc11.registers import (
    CFORC,
    NEVER,
    OC1D,
    OC1M,
    PORTA,
    TCNT,
    TCTL1,
    TFLG1,
    TFLG2,
    TMSK1,
    TMSK2,
    TOC1,
    VECTOR_OC,
    VECTOR_TOF,
    Reader,
    Writer,
)

_PRESCALE = (1, 4, 8, 16)
#: flag / enable / force bit of output compare n in TFLG1, TMSK1 and CFORC
OC_BIT = {1: 0x80, 2: 0x40, 3: 0x20, 4: 0x10, 5: 0x08}
#: the Port A pin that output compare n (2-5) drives
OC_PIN = {2: 0x40, 3: 0x20, 4: 0x10, 5: 0x08}
TOF = 0x80
PROTECTED_CYCLES = 64


class Timer:
    """TCNT, TOC1-TOC5 with their pins on Port A, TFLG1/TMSK1, TFLG2/TMSK2, driven by the cycle counter."""

    def __init__(self) -> None:
        self.reset(0)

    def reset(self, now: int) -> None:
        self._origin = now
        self._tick = 0  # TCNT ticks since reset, as of the last sync
        self._now = now
        self.prescale = 1
        self.toc = {n: 0xFFFF for n in OC_BIT}
        self.tctl1 = self.oc1m = self.oc1d = 0
        self.tmsk1 = self.tflg1 = self.tmsk2 = self.tflg2 = 0
        self.pins = 0  # Port A output levels PA7-PA3

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        table: dict[int, tuple[Reader | None, Writer | None]] = {}
        for offset in (PORTA, CFORC, OC1M, OC1D, TCNT, TCNT + 1, TCTL1, TMSK1, TFLG1, TMSK2, TFLG2):
            table[offset] = (self._reader(offset), self._writer(offset))
        for n in OC_BIT:
            for half in (0, 1):
                offset = TOC1 + 2 * (n - 1) + half
                table[offset] = (self._reader(offset), self._writer(offset))
        return table

    def _reader(self, offset: int) -> Reader:
        return lambda now: self.read(now, offset)

    def _writer(self, offset: int) -> Writer:
        return lambda now, value: self.write(now, offset, value)

    @property
    def tcnt(self) -> int:
        """TCNT as of the last sync."""
        return self._tick & 0xFFFF

    def sync(self, now: int) -> None:
        tick = (now - self._origin) // self.prescale
        elapsed = tick - self._tick
        if elapsed > 0:
            matches = []
            for n, compare in self.toc.items():
                distance = (compare - self._tick) & 0xFFFF or 0x10000
                if distance <= elapsed:
                    matches.append((distance, n))
            for _, n in sorted(matches):
                self.tflg1 |= OC_BIT[n]
                self._compare_action(n)
            if (tick >> 16) != (self._tick >> 16):
                self.tflg2 |= TOF
            self._tick = tick
        self._now = now

    def _compare_action(self, n: int) -> None:
        if n == 1:
            self.pins = (self.pins & ~self.oc1m) | (self.oc1d & self.oc1m)
            return
        mode = (self.tctl1 >> (2 * (5 - n))) & 0x03
        pin = OC_PIN[n]
        if mode == 1:
            self.pins ^= pin
        elif mode == 2:
            self.pins &= ~pin
        elif mode == 3:
            self.pins |= pin

    def next_event(self) -> int:
        soonest = NEVER
        for n, compare in self.toc.items():
            if self.tmsk1 & OC_BIT[n] and not self.tflg1 & OC_BIT[n]:
                distance = (compare - self._tick) & 0xFFFF or 0x10000
                soonest = min(soonest, self._cycle_of(self._tick + distance))
        if self.tmsk2 & TOF and not self.tflg2 & TOF:
            soonest = min(soonest, self._cycle_of((self._tick | 0xFFFF) + 1))
        return soonest

    def _cycle_of(self, tick: int) -> int:
        return self._origin + tick * self.prescale

    def pending(self) -> int | None:
        active = self.tflg1 & self.tmsk1
        for n, bit in OC_BIT.items():
            if active & bit:
                return VECTOR_OC[n]
        if self.tflg2 & self.tmsk2 & TOF:
            return VECTOR_TOF
        return None

    def duty(self, n: int) -> float:
        """The fraction of the time the pin of output compare ``n`` (2-5) is high.

        1 or 0 for a static pin; for a pin that OC1 sets and OCn clears (or OC1 clears and OCn sets),
        the PWM duty from TOC1 and TOCn.
        """
        pin = OC_PIN[n]
        mode = (self.tctl1 >> (2 * (5 - n))) & 0x03
        if self.oc1m & pin and mode in (2, 3):
            high = ((self.toc[n] - self.toc[1]) & 0xFFFF) / 0x10000
            sets = bool(self.oc1d & pin)
            if sets and mode == 2:
                return high
            if not sets and mode == 3:
                return 1.0 - high
        return 1.0 if self.pins & pin else 0.0

    def read(self, now: int, offset: int) -> int:
        if offset == TCNT:
            return self.tcnt >> 8
        if offset == TCNT + 1:
            return self.tcnt & 0xFF
        if TOC1 <= offset < TOC1 + 10:
            compare = self.toc[(offset - TOC1) // 2 + 1]
            return compare >> 8 if (offset - TOC1) % 2 == 0 else compare & 0xFF
        values = {
            PORTA: self.pins,
            CFORC: 0,
            OC1M: self.oc1m,
            OC1D: self.oc1d,
            TCTL1: self.tctl1,
            TMSK1: self.tmsk1,
            TFLG1: self.tflg1,
            TMSK2: self.tmsk2,
            TFLG2: self.tflg2,
        }
        return values[offset]

    def write(self, now: int, offset: int, value: int) -> None:
        if TOC1 <= offset < TOC1 + 10:
            n = (offset - TOC1) // 2 + 1
            if (offset - TOC1) % 2 == 0:
                self.toc[n] = (value << 8) | (self.toc[n] & 0xFF)
            else:
                self.toc[n] = (self.toc[n] & 0xFF00) | value
        elif offset == PORTA:
            driven = self.oc1m | self._oc_driven()
            self.pins = (self.pins & driven) | (value & ~driven & 0xF8)
        elif offset == CFORC:
            for n, bit in OC_BIT.items():
                if value & bit:
                    self._compare_action(n)
        elif offset == OC1M:
            self.oc1m = value & 0xF8
        elif offset == OC1D:
            self.oc1d = value & 0xF8
        elif offset == TCTL1:
            self.tctl1 = value
        elif offset == TMSK1:
            self.tmsk1 = value
        elif offset == TFLG1:
            self.tflg1 &= ~value  # write 1 to clear
        elif offset == TMSK2:
            protected = now - self._origin < PROTECTED_CYCLES  # PR1-PR0 are time-protected
            if protected:
                self.prescale = _PRESCALE[value & 0x03]
            self.tmsk2 = (value & 0xFC) | (value & 0x03 if protected else self.tmsk2 & 0x03)
        elif offset == TFLG2:
            self.tflg2 &= ~value
        # TCNT is read-only outside test modes

    def _oc_driven(self) -> int:
        driven = 0
        for n, pin in OC_PIN.items():
            if (self.tctl1 >> (2 * (5 - n))) & 0x03:
                driven |= pin
        return driven
