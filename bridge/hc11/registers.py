"""The on-chip register block: addresses, bits, and the interface every modelled peripheral offers the board.

Registers sit at ``$1000-$103F`` after reset. A peripheral claims register offsets and is brought up to
date lazily: the board calls :meth:`Peripheral.sync` with the current E-clock cycle before any access and
whenever the cycle of the peripheral's :meth:`Peripheral.next_event` is reached.

>>> f"${REGISTER_BASE + SCDR:04X}"
'$102F'
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

#: E clock of an 8 MHz crystal: 2 MHz
E_CLOCK_HZ = 2_000_000
REGISTER_BASE = 0x1000
REGISTER_END = 0x103F
#: no event pending
NEVER = 1 << 62

# offsets in the register block
PORTA, PORTB, CFORC, OC1M, OC1D, TCNT = 0x00, 0x04, 0x0B, 0x0C, 0x0D, 0x0E
TOC1, TOC2, TOC3, TOC4, TOC5 = 0x16, 0x18, 0x1A, 0x1C, 0x1E
TCTL1, TMSK1, TFLG1, TMSK2, TFLG2 = 0x20, 0x22, 0x23, 0x24, 0x25
BAUD, SCCR1, SCCR2, SCSR, SCDR = 0x2B, 0x2C, 0x2D, 0x2E, 0x2F
ADCTL, ADR1, ADR2, ADR3, ADR4 = 0x30, 0x31, 0x32, 0x33, 0x34
OPTION, COPRST, PPROG = 0x39, 0x3A, 0x3B

# interrupt vectors, highest priority first (the chip's fixed order, HPRIO at reset)
VECTOR_RESET, VECTOR_COP, VECTOR_ILLEGAL = 0xFFFE, 0xFFFA, 0xFFF8
VECTOR_OC = {1: 0xFFE8, 2: 0xFFE6, 3: 0xFFE4, 4: 0xFFE2, 5: 0xFFE0}
VECTOR_TOF, VECTOR_SCI = 0xFFDE, 0xFFD6

Reader = Callable[[int], int]
Writer = Callable[[int, int], None]


class Peripheral(Protocol):
    """What the board needs from a modelled peripheral."""

    def registers(self) -> dict[int, tuple[Reader | None, Writer | None]]:
        """Offset in the register block -> (read(now) -> byte, write(now, byte)); None: plain memory."""
        ...

    def sync(self, now: int) -> None:
        """Bring the state up to E-clock cycle ``now`` (never called with a cycle earlier than the last)."""
        ...

    def next_event(self) -> int:
        """The cycle of the next change that may raise an interrupt or reset the chip (:data:`NEVER`)."""
        ...

    def pending(self) -> int | None:
        """The vector of this peripheral's highest-priority interrupt that is flagged and enabled."""
        ...

    def reset(self, now: int) -> None:
        """The state after a reset at cycle ``now``."""
        ...


class Untimed:
    """The part of :class:`Peripheral` for one that keeps no time and raises no interrupt: its state changes only
    when its registers are accessed, so :meth:`sync` has nothing to do, there is no event and nothing pending."""

    def sync(self, now: int) -> None:
        """Nothing to bring up to date."""

    def next_event(self) -> int:
        """:data:`NEVER`."""
        return NEVER

    def pending(self) -> int | None:
        """No interrupt."""
        return None
