"""The board model on the m68hc11 core: reset, our interrupts, the WAI idle mechanism, the workarounds,
and each peripheral against hand-computed timing."""

from __future__ import annotations

import pytest

from bridge.hc11.board import INTERRUPT_CYCLES, Board
from bridge.hc11.registers import VECTOR_COP, VECTOR_ILLEGAL, VECTOR_RESET
from bridge.hc11.sci import OR, RDRF, TC, TDRE, Sci
from bridge.hc11.srecord import image_of
from bridge.hc11.timer import Timer

OC4_VECTOR = 0xFFE2
# lds #$00FF; ldd #2000; std TOC4; ldaa #OC4I; staa TMSK1; cli; loop: wai; bra loop
TICK_MAIN = bytes.fromhex("8E00FF CC07D0 FD101C 8610 B71022 0E 3E 20FD")
# ldd TOC4; addd #2000; std TOC4; ldaa #OC4F; staa TFLG1; rti
TICK_ISR = bytes.fromhex("FC101C C307D0 FD101C 8610 B71023 3B")


def board_with(program: bytes, *, vectors: dict[int, int] | None = None, cop: bool = False) -> Board:
    """A board whose EPROM holds ``program`` at $D000, reset vector $D000, and the given vectors."""
    chunks = {0xD000: program, VECTOR_RESET: bytes([0xD0, 0x00])}
    for vector, address in (vectors or {}).items():
        chunks[vector] = address.to_bytes(2, "big")
    return Board(image_of(chunks), cop_enabled=cop)


def tick_board() -> Board:
    isr = 0xD000 + len(TICK_MAIN)
    return board_with(TICK_MAIN + TICK_ISR, vectors={OC4_VECTOR: isr})


def test_reset_fetches_the_vector_and_masks_interrupts() -> None:
    board = board_with(bytes.fromhex("20FE"))
    assert board.cpu.pc == 0xD000 and board.cpu.ccr == 0xD0
    assert board.resets == {VECTOR_RESET: 1}


def test_sp_unchanged_after_10000_wai_wakeups() -> None:
    board = tick_board()
    board.run_until(2000 + 100)  # the first tick taken and returned: asleep in WAI again
    asleep_sp = board.cpu.sp
    assert board.cpu.waiting and asleep_sp == 0xFF - 9
    board.run_until(2000 * 10_000 + 100)
    assert board.interrupts[OC4_VECTOR] == 10_000
    assert board.cpu.waiting and board.cpu.sp == asleep_sp
    # the waits were skipped, not stepped: 8 instructions a wake-up
    assert board.instructions == 7 + 8 * 10_000
    assert board.idle_cycles > 0.9 * board.cpu.cycles


def test_interrupt_stacks_the_context_in_chip_order_and_costs_cycles() -> None:
    # lds #$FF; ldd #$0100; std TOC4; ldaa #OC4I; staa TMSK1; ldaa #$11; ldab #$22; ldx #$3344;
    # ldy #$5566; cli; spin: bra spin
    main = bytes.fromhex("8E00FF CC0100 FD101C 8610 B71022 8611 C622 CE3344 18CE5566 0E 20FE")
    spin = 0xD000 + len(main) - 2
    isr = spin + 2
    board = board_with(main + bytes.fromhex("20FE"), vectors={OC4_VECTOR: isr})
    board.run_until(0x100)
    assert board.cpu.pc == spin and board.interrupts[OC4_VECTOR] == 0
    before = board.cpu.cycles
    board.run_until(0x100 + 4)
    assert board.cpu.pc == isr and board.interrupts[OC4_VECTOR] == 1
    assert board.cpu.cycles - before >= INTERRUPT_CYCLES
    stacked = bytes(board.cpu.mem[0xF7:0x100])  # CCR, B, A, X, Y, PC upwards from SP + 1
    assert stacked[1:] == bytes([0x22, 0x11, 0x33, 0x44, 0x55, 0x66, spin >> 8, spin & 0xFF])
    assert not stacked[0] & 0x10 and board.cpu.ccr & 0x10
    assert board.cpu.sp == 0xF6


def test_eprom_writes_are_ignored_and_counted() -> None:
    board = board_with(bytes.fromhex("8655 B7D100 20FE"))
    before = board.cpu.mem[0xD100]
    board.run_until(50)
    assert board.cpu.mem[0xD100] == before and board.rom_writes == 1


def test_illegal_opcode_traps_through_its_vector() -> None:
    handler = 0xD010
    board = board_with(
        bytes.fromhex("8E00FF 41") + bytes(12) + bytes.fromhex("20FE"), vectors={VECTOR_ILLEGAL: handler}
    )
    board.run_until(100)
    assert board.illegal_opcodes == 1 and board.cpu.pc == handler
    assert bytes(board.cpu.mem[0xFE:0x100]) == bytes([0xD0, 0x03])  # PC of the illegal opcode


@pytest.mark.parametrize("service", [False, True])
def test_cop_resets_an_unserviced_chip(service: bool) -> None:
    # loop: ldaa #$55; staa COPRST; ldaa #$AA; staa COPRST; bra loop   (or: bra *)
    program = bytes.fromhex("8655 B7103A 86AA B7103A 20F4") if service else bytes.fromhex("20FE")
    board = board_with(program, vectors={VECTOR_COP: 0xD000}, cop=True)
    board.run_until(3 * 2**15)
    assert board.cop.timeouts == (0 if service else 2)
    assert board.resets[VECTOR_COP] == (0 if service else 2)


def test_sci_byte_time_follows_baud_and_overrun_loses_the_new_byte() -> None:
    sci = Sci()
    sci.write_baud(0, 0x30)
    sci.write_sccr2(0, 0x0C)
    sci.receive(b"AB", at=100)
    assert sci.next_event() == 100 + 2080
    sci.sync(100 + 2079)
    assert not sci.read_scsr(2179) & RDRF
    sci.sync(100 + 2 * 2080)
    status = sci.read_scsr(4260)
    assert status & RDRF and status & OR and sci.overruns == 1
    assert sci.read_scdr(4260) == ord("A")
    assert not sci.read_scsr(4260) & (RDRF | OR)


def test_sci_transmits_back_to_back_with_tdre_and_tc() -> None:
    sci = Sci()
    sci.write_baud(0, 0x30)
    sci.write_sccr2(0, 0x08)
    sci.write_scdr(0, 1)
    assert sci.read_scsr(0) & TDRE and not sci.read_scsr(0) & TC
    sci.write_scdr(10, 2)
    assert not sci.read_scsr(10) & TDRE
    assert sci.take_output(2079) == []
    assert sci.take_output(4160) == [(2080, 1), (4160, 2)]
    assert sci.read_scsr(4160) & TC


def test_timer_counts_with_its_protected_prescaler() -> None:
    timer = Timer()
    timer.write(10, 0x24, 0x03)  # PR = 16, inside the first 64 cycles
    timer.sync(1600)
    assert timer.tcnt == 100
    timer.write(2000, 0x24, 0x00)  # too late: ignored
    timer.sync(3200)
    assert timer.tcnt == 200 and timer.prescale == 16


def test_timer_flags_each_compare_once_per_wrap() -> None:
    timer = Timer()
    timer.write(0, 0x1C, 0x00)
    timer.write(0, 0x1D, 0x10)  # TOC4 = 16
    timer.sync(15)
    assert not timer.tflg1 & 0x10
    timer.sync(16)
    assert timer.tflg1 & 0x10
    timer.write(16, 0x23, 0x10)  # clear
    timer.sync(16 + 65535)
    assert not timer.tflg1 & 0x10
    timer.sync(16 + 65536)
    assert timer.tflg1 & 0x10 and timer.tflg2 & 0x80
