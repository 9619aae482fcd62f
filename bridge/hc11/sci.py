"""The serial communications interface (SCI): receive and transmit shift registers, flags, byte timing.

A byte takes ``10 bits x 16 x SCP x 2**SCR`` E cycles on the wire, from the BAUD register's prescaler
``SCP`` (bits 5-4: 1, 3, 4 or 13) and rate select ``SCR`` (bits 2-0); ``BAUD = $30`` at a 2 MHz E clock
is 2080 cycles a byte, 9615 baud. Bytes from the host join a line queue and are shifted in back to back
at that rate; each completed byte lands in the receive data register and sets RDRF. A byte that
completes while RDRF is still set is lost and sets OR (overrun), as on the chip: the register keeps the
older byte. Reading SCSR with RDRF or OR set and then SCDR clears them.

A write to SCDR goes to the transmit data register (TDRE clears) and on to the shift register as soon
as that is free (TDRE sets again); TC sets when the shift register runs empty. Finished bytes come
out of :meth:`Sci.take_output` with the cycle their stop bit ended. The idle-line, framing-error and
noise flags are not modelled (a pseudo-terminal has no line noise to model).

Interrupt (vector ``$FFD6``): TIE and TDRE, TCIE and TC, RIE and (RDRF or OR).

>>> sci = Sci()
>>> sci.write_baud(0, 0x30); sci.write_sccr2(0, 0x0C)
>>> sci.byte_cycles
2080
>>> sci.receive(b"A", at=0); sci.sync(2080)
>>> hex(sci.read_scsr(2080)), chr(sci.read_scdr(2080)), hex(sci.read_scsr(2080))
('0xe0', 'A', '0xc0')
"""

from __future__ import annotations

from collections import deque

from bridge.hc11.registers import BAUD, NEVER, SCCR1, SCCR2, SCDR, SCSR, VECTOR_SCI, Reader, Writer

TDRE, TC, RDRF, OR = 0x80, 0x40, 0x20, 0x08
TIE, TCIE, RIE, TE, RE = 0x80, 0x40, 0x20, 0x08, 0x04
_PRESCALER = (1, 3, 4, 13)


def byte_cycles(baud_register: int) -> int:
    """E cycles per 8N1 byte (10 bits) for a BAUD register value.

    >>> byte_cycles(0x30), byte_cycles(0x33)
    (2080, 16640)
    """
    return 10 * 16 * _PRESCALER[(baud_register >> 4) & 0x03] * (1 << (baud_register & 0x07))


class Sci:
    """The SCI of a 68HC11, driven lazily from the E-clock cycle counter.

    Attributes:
        overruns: bytes lost because RDRF was still set when they completed (the OR events).
        dropped: bytes that arrived while the receiver was disabled (RE clear).
    """

    def __init__(self) -> None:
        self._line: deque[tuple[int, int]] = deque()  # (earliest start cycle, byte) from the host
        self._rx_free_at = 0  # cycle the receive shift register finishes its current byte
        self._output: list[tuple[int, int]] = []
        self.overruns = 0
        self.dropped = 0
        self.reset(0)

    def reset(self, now: int) -> None:
        self.baud = 0x04  # the reset value of BAUD (SCR = 4): 1200 baud at 2 MHz
        self.sccr1 = 0
        self.sccr2 = 0
        self.status = TDRE | TC
        self._rdr = 0
        self._tdr: int | None = None
        self._shifting: int | None = None
        self._shift_done = NEVER
        self._seen = 0  # SCSR flags read since they were last cleared
        self._now = now

    @property
    def byte_cycles(self) -> int:
        return byte_cycles(self.baud)

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        return {
            BAUD: (lambda now: self.baud, self.write_baud),
            SCCR1: (lambda now: self.sccr1, self._write_sccr1),
            SCCR2: (lambda now: self.sccr2, self.write_sccr2),
            SCSR: (self.read_scsr, lambda now, value: None),
            SCDR: (self.read_scdr, self.write_scdr),
        }

    # -- the host's side of the wire ---------------------------------------------------------------------
    def receive(self, data: bytes, at: int) -> None:
        """Bytes the host put on the line at cycle ``at``; they are shifted in back to back from then."""
        for byte in data:
            self._line.append((at, byte))

    def take_output(self, until: int) -> list[tuple[int, int]]:
        """Transmitted ``(cycle, byte)`` pairs whose stop bit ended by cycle ``until``, removed from the SCI."""
        self.sync(until)
        done = [item for item in self._output if item[0] <= until]
        self._output = self._output[len(done) :]
        return done

    # -- lazy state ----------------------------------------------------------------------------------------
    def sync(self, now: int) -> None:
        self._sync_receive(now)
        self._sync_transmit(now)
        self._now = now

    def _sync_receive(self, now: int) -> None:
        cycles = self.byte_cycles
        while self._line:
            arrival, byte = self._line[0]
            done = max(arrival, self._rx_free_at) + cycles
            if done > now:
                return
            self._line.popleft()
            self._rx_free_at = done
            if not self.sccr2 & RE:
                self.dropped += 1
            elif self.status & RDRF:
                self.status |= OR
                self.overruns += 1
            else:
                self._rdr = byte
                self.status |= RDRF

    def _sync_transmit(self, now: int) -> None:
        while self._shifting is not None and self._shift_done <= now:
            self._output.append((self._shift_done, self._shifting))
            self._shifting = None
            if self._tdr is not None:
                self._start_shift(self._tdr, self._shift_done)
                self._tdr = None
            else:
                self._shift_done = NEVER
                self.status |= TC

    def _start_shift(self, byte: int, at: int) -> None:
        self._shifting = byte
        self._shift_done = at + self.byte_cycles
        self.status |= TDRE
        self.status &= ~TC

    def next_event(self) -> int:
        line = max(self._line[0][0], self._rx_free_at) + self.byte_cycles if self._line else NEVER
        return min(line, self._shift_done)

    def pending(self) -> int | None:
        enable = self.sccr2
        flags = self.status
        if (
            (enable & TIE and flags & TDRE)
            or (enable & TCIE and flags & TC)
            or (enable & RIE and flags & (RDRF | OR))
        ):
            return VECTOR_SCI
        return None

    # -- registers -------------------------------------------------------------------------------------------
    def write_baud(self, now: int, value: int) -> None:
        self.baud = value

    def _write_sccr1(self, now: int, value: int) -> None:
        self.sccr1 = value

    def write_sccr2(self, now: int, value: int) -> None:
        self.sccr2 = value

    def read_scsr(self, now: int) -> int:
        self._seen = self.status & (RDRF | OR)
        return self.status

    def read_scdr(self, now: int) -> int:
        if self._seen:
            self.status &= ~self._seen
            self._seen = 0
        return self._rdr

    def write_scdr(self, now: int, value: int) -> None:
        if not self.sccr2 & TE:
            return
        if self._shifting is None:
            self._start_shift(value, now)
        else:
            self._tdr = value
            self.status &= ~TDRE
