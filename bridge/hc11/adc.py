"""The 8-bit A/D converter: ADCTL and the result registers ADR1-ADR4.

Each channel's input is a fraction of the reference span (VRL = 0, VRH = 1); a conversion gives
``clamp(round(255 * input), 0, 255)``. Writing ADCTL starts a sequence of four conversions, 32 E cycles
each; CCF sets when all four are done. The results follow the inputs (the model takes the conversion
at the instant of the read, which a scan at 64 us a sweep approximates). MULT (bit 4) converts channels CD-CC-00..11 (AN0-AN3 for ``$30``), otherwise four conversions
of one channel. With the converter unpowered (OPTION ADPU clear) the results read 0.

>>> from bridge.hc11.option import OptionRegister
>>> option = OptionRegister(); option.write(0, 0x80)
>>> adc = Adc(option, channels=8)
>>> adc.set_inputs([0.5, 1.0, 0.0, 0.1]); adc.write(0, 0x30)
>>> [adc.read(200, 0x31 + k) for k in range(4)], hex(adc.read(200, 0x30))
([128, 255, 0, 26], '0xb0')
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from bridge.hc11.option import OptionRegister
from bridge.hc11.registers import ADCTL, ADR1, ADR4, Reader, Untimed, Writer

CCF, MULT = 0x80, 0x10
SEQUENCE_CYCLES = 4 * 32


def convert(level: float) -> int:
    """The 8-bit count for an input at ``level`` of the reference span.

    >>> convert(0.5), convert(-0.2), convert(1.7)
    (128, 0, 255)
    """
    return max(0, min(255, round(255 * level)))


class Adc(Untimed):
    """The A/D converter, with its analog inputs set from outside (the simulated sensors).

    Args:
        option: OPTION, for ADPU.
        channels: analog inputs AN0..AN(channels-1).

    Attributes:
        source: when set, called with the cycle of each conversion sweep the firmware reads (reads
            within :data:`SEQUENCE_CYCLES` of each other belong to one sweep) to set the inputs; this
            is how a simulated world learns the sampling instants of the firmware.
    """

    def __init__(self, option: OptionRegister, channels: int = 8) -> None:
        self.option = option
        self.inputs = [0.0] * channels
        self.source: Callable[[int], Sequence[float]] | None = None
        self._sweep = -SEQUENCE_CYCLES
        self.reset(0)

    def reset(self, now: int) -> None:
        self.adctl = 0
        self._started = now

    def set_inputs(self, levels: Sequence[float]) -> None:
        """Input levels AN0, AN1, ... as fractions of the reference span; later channels keep theirs."""
        if len(levels) > len(self.inputs):
            raise ValueError(f"expected at most {len(self.inputs)} input levels, got {len(levels)}")
        self.inputs[: len(levels)] = [float(level) for level in levels]

    def _channels(self) -> list[int]:
        group = self.adctl & 0x0F
        if self.adctl & MULT:
            return [(group & 0x0C) + k for k in range(4)]
        return [group] * 4

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        table: dict[int, tuple[Reader | None, Writer | None]] = {ADCTL: (self._read_adctl, self.write)}
        for offset in range(ADR1, ADR4 + 1):
            table[offset] = (self._result_reader(offset), None)
        return table

    def _result_reader(self, offset: int) -> Reader:
        return lambda now: self.read(now, offset)

    def _converted(self, now: int) -> bool:
        return now - self._started >= SEQUENCE_CYCLES

    def _read_adctl(self, now: int) -> int:
        return self.adctl | (CCF if self._converted(now) else 0)

    def read(self, now: int, offset: int) -> int:
        if offset == ADCTL:
            return self._read_adctl(now)
        if not self.option.adpu:
            return 0
        if self.source is not None and now - self._sweep >= SEQUENCE_CYCLES:
            self._sweep = now
            self.set_inputs(self.source(now))
        channel = self._channels()[offset - ADR1]
        return convert(self.inputs[channel]) if channel < len(self.inputs) else 0

    def write(self, now: int, value: int) -> None:
        self.adctl = value & 0x3F
        self._started = now
