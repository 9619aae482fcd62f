"""The emulated board: the ``m68hc11`` CPU core, our peripherals on its memory hooks, our interrupts.

A 68HC711E9 in single-chip mode: 512 bytes of RAM at ``$0000-$01FF``, registers at ``$1000-$103F``
(:mod:`.registers`), 512 bytes of EEPROM at ``$B600-$B7FF``, EPROM at ``$D000-$FFFF`` with the vectors at
the top; nothing else answers. The package is a CPU core only; everything else is this layer, through the
core's public interface (registers, ``mem``, ``step()``, ``cycles``, hooks):

* Peripherals (:mod:`.timer`, :mod:`.sci`, :mod:`.adc`, :mod:`.motors`, :mod:`.cop`, :mod:`.option`)
  compute their state lazily from the cycle counter: at every access to one of their registers, and
  when the cycle of their next event is reached.
* Interrupts are delivered here: the pending source of highest priority (the timer's, then the SCI) is
  taken between instructions when the I bit is clear. The context (PC, Y, X, A, B, CCR) is pushed by
  writing memory at SP, I is set, PC is loaded from the vector, and the entry costs
  :data:`INTERRUPT_CYCLES`.

Workarounds for the defects of ``m68hc11`` 0.2.0, each tested in ``tests/bridge/test_hc11_board.py``:

* The idle mechanism is **WAI with our own wake-up**: WAI stacks the context and sets ``waiting``; the
  board then skips the cycle counter ahead to the next peripheral event and, when an interrupt is
  taken, only loads the vector (the context is on the stack already). The package's own timer, which
  stacks the context a second time after WAI, is never enabled, and ``run()`` (which clears
  ``waiting``) and ``call()`` (no timer, no cycles for interrupts) are never used.
* Reset fetches PC from the vector at ``$FFFE`` (``$FFFA`` after a COP timeout) and sets CCR to ``$D0``.
* Writes to the EPROM are ignored (counted in :attr:`Board.rom_writes`), as on the chip; the EEPROM takes
  them only through its programming register (:mod:`.eeprom`), and :meth:`Board.program_eeprom` fills it
  from outside, as a programmer does; writes where the chip has no memory are dropped and counted
  (:attr:`Board.unmapped_writes`): the test of a firmware's RAM budget.
* An illegal opcode traps through ``$FFF8`` with the context stacked, instead of raising.
* Our hooks are installed first, so they win over any later one.

>>> from bridge.hc11.srecord import image_of
>>> program = bytes.fromhex("8E00FF 0E 3E 20FD")         # lds #$FF; cli; loop: wai; bra loop
>>> board = Board(image_of({0xD000: program, 0xFFFE: bytes([0xD0, 0x00])}), cop_enabled=False)
>>> board.run_until(1000)
>>> board.instructions, board.cpu.waiting, hex(board.cpu.sp), board.idle_cycles > 900
(3, True, '0xf6', True)
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from m68hc11 import HC11, IllegalOpcode

from bridge.hc11.adc import Adc
from bridge.hc11.cop import Cop
from bridge.hc11.eeprom import EEPROM_END, EEPROM_START, Eeprom
from bridge.hc11.motors import MotorOutputs
from bridge.hc11.option import OptionRegister
from bridge.hc11.registers import (
    E_CLOCK_HZ,
    REGISTER_BASE,
    REGISTER_END,
    VECTOR_COP,
    VECTOR_ILLEGAL,
    VECTOR_RESET,
    Peripheral,
    Reader,
    Writer,
)
from bridge.hc11.sci import Sci
from bridge.hc11.srecord import Image
from bridge.hc11.timer import Timer

RAM_END = 0x01FF
EPROM_START = 0xD000
#: E cycles to stack the context and fetch the vector
INTERRUPT_CYCLES = 12
CCR_AT_RESET = 0xD0  # S, X and I set
_I_BIT = 0x10


class Board:
    """A 68HC711E9 board running ``image``.

    Args:
        image: the firmware (data bytes and addresses); loaded into memory as is.
        cop_enabled: the COP watchdog runs (CONFIG's NOCOP programmed to 0), as the firmware expects.
        ram_fill: the byte every RAM location holds at power-on (real RAM holds garbage; tests paint it).
        eeprom: bytes programmed into the EEPROM from ``$B600`` before power-on (:meth:`program_eeprom`).

    Attributes:
        cpu: the ``m68hc11.HC11`` core.
        timer, sci, adc, motors, cop, option, eeprom: the peripherals.
        instructions: instructions executed; ``cpu.cycles`` counts E cycles.
        idle_cycles: cycles skipped while the CPU waited in WAI.
        interrupts: interrupts taken since the last reset, by vector; resets: resets by vector
            (power-on included).
        rom_writes: ignored writes to the EPROM or (not latched) the EEPROM; unmapped_writes: writes where the chip has no
            memory (above the RAM, outside the registers and the ROMs); illegal_opcodes: traps through ``$FFF8``.
    """

    def __init__(
        self, image: Image, *, cop_enabled: bool = True, ram_fill: int = 0x00, eeprom: bytes | None = None
    ) -> None:
        self.cpu = HC11(ram_fill=ram_fill)
        for address, data in image.segments():
            self.cpu.load(data, address)
        if eeprom is not None:
            self.program_eeprom(eeprom)
        self.option = OptionRegister()
        self.cop = Cop(self.option, enabled=cop_enabled)
        self.timer = Timer()
        self.sci = Sci()
        self.adc = Adc(self.option)
        self.motors = MotorOutputs(self.timer)
        self.eeprom = Eeprom(self.cpu.mem)
        # interrupt priority order: the timer's sources, then the SCI
        self._peripherals: list[Peripheral] = [
            self.timer,
            self.sci,
            self.adc,
            self.motors,
            self.option,
            self.cop,
            self.eeprom,
        ]
        # the ones with events or interrupts; the others are synced when their registers are touched
        self._active: list[Peripheral] = [self.timer, self.sci, self.cop]
        # an access to these may change an interrupt or the next event; COPRST only moves the COP's
        # deadline later, and the A/D and the ports raise no interrupts
        eventful = (self.timer, self.sci, self.option)
        self._registers: dict[int, tuple[Peripheral, Reader | None, Writer | None, bool]] = {}
        for peripheral in self._peripherals:
            for offset, (read, write) in peripheral.registers().items():
                self._registers[offset] = (peripheral, read, write, peripheral in eventful)
        self.cpu.on_read(REGISTER_BASE, REGISTER_END, self._read_register)
        self.cpu.on_write(REGISTER_BASE, REGISTER_END, self._write_register)
        self.cpu.on_write(RAM_END + 1, 0xFFFF, self._write_outside_ram)
        self.instructions = 0
        self.idle_cycles = 0
        self.interrupts: Counter[int] = Counter()
        self.resets: Counter[int] = Counter()
        self.rom_writes = 0
        self.unmapped_writes = 0
        self.illegal_opcodes = 0
        self._vector: int | None = None
        self._next_event = 0
        self.reset()

    # -- execution -----------------------------------------------------------------------------------------
    def reset(self, vector: int = VECTOR_RESET) -> None:
        """Reset the chip: peripherals to their reset state, CCR to $D0, PC from ``vector``."""
        cpu = self.cpu
        for peripheral in self._peripherals:
            peripheral.reset(cpu.cycles)
        cpu.ccr = CCR_AT_RESET
        cpu.waiting = cpu.stopped = False
        cpu.pc = self._word(vector)
        self.resets[vector] += 1
        self.interrupts.clear()
        self._next_event = 0

    def run_until(self, cycle: int) -> None:
        """Run until the E-clock cycle counter reaches ``cycle``; waits in WAI are skipped, not stepped."""
        cpu = self.cpu
        step = cpu.step
        while cpu.cycles < cycle:
            if cpu.cycles >= self._next_event:
                self._update()
            if self._vector is not None and not cpu.ccr & _I_BIT:
                self._interrupt(self._vector)
            elif cpu.waiting or cpu.stopped:
                wake = min(self._next_event, cycle)
                self.idle_cycles += wake - cpu.cycles
                cpu.cycles = wake
            else:
                try:
                    step()
                except IllegalOpcode:
                    self._trap(VECTOR_ILLEGAL)
                    self.illegal_opcodes += 1
                self.instructions += 1

    @property
    def seconds(self) -> float:
        """Emulated time: E-clock cycles since power-on in seconds."""
        return float(self.cpu.cycles / E_CLOCK_HZ)

    def _update(self) -> None:
        now = self.cpu.cycles
        active = self._active
        for peripheral in active:
            peripheral.sync(now)
        if self.cop.expired(now):
            self.cop.timeouts += 1
            self.reset(VECTOR_COP)
        self._vector = None
        for peripheral in active:
            vector = peripheral.pending()
            if vector is not None:
                self._vector = vector
                break
        self._next_event = min(self.timer.next_event(), self.sci.next_event(), self.cop.next_event())

    def _interrupt(self, vector: int) -> None:
        cpu = self.cpu
        if cpu.waiting:
            cpu.waiting = False  # WAI has stacked the context already
            cpu.ccr |= _I_BIT
            cpu.pc = self._word(vector)
        else:
            self._trap(vector)
        self.interrupts[vector] += 1
        self._next_event = 0

    def _trap(self, vector: int) -> None:
        """Stack the context as the chip does (PC low byte first, CCR last), mask, and vector."""
        cpu = self.cpu
        for byte in (
            cpu.pc & 0xFF,
            cpu.pc >> 8,
            cpu.y & 0xFF,
            cpu.y >> 8,
            cpu.x & 0xFF,
            cpu.x >> 8,
            cpu.a,
            cpu.b,
            cpu.ccr,
        ):
            cpu.write8(cpu.sp, byte)
            cpu.sp = (cpu.sp - 1) & 0xFFFF
        cpu.ccr |= _I_BIT
        cpu.pc = self._word(vector)
        cpu.cycles += INTERRUPT_CYCLES

    def _word(self, address: int) -> int:
        memory: bytearray = self.cpu.mem
        return (memory[address] << 8) | memory[address + 1]

    # -- memory hooks ---------------------------------------------------------------------------------------
    def _read_register(self, address: int) -> int:
        entry = self._registers.get(address - REGISTER_BASE)
        if entry is None:
            return int(self.cpu.mem[address])
        peripheral, read, _, eventful = entry
        if read is None:
            return int(self.cpu.mem[address])
        now = self.cpu.cycles
        peripheral.sync(now)
        if eventful:
            self._next_event = 0
        return int(read(now))

    def _write_register(self, address: int, value: int) -> None:
        entry = self._registers.get(address - REGISTER_BASE)
        if entry is None:
            self.cpu.mem[address] = value
            return
        peripheral, _, write, eventful = entry
        if write is None:
            self.cpu.mem[address] = value
            return
        now = self.cpu.cycles
        peripheral.sync(now)
        write(now, value)
        if eventful:
            self._next_event = 0

    def _write_outside_ram(self, address: int, value: int) -> None:
        if EEPROM_START <= address <= EEPROM_END and self.eeprom.latched:
            self.eeprom.latch(address, value)
        elif address >= EPROM_START or EEPROM_START <= address <= EEPROM_END:
            self.rom_writes += 1
        else:
            self.unmapped_writes += 1

    def watch(self, address: int, callback: Callable[[int, int], None]) -> None:
        """Call ``callback(cycle, value)`` after every write of the firmware to the RAM byte at ``address``
        (an instrument for tests and measurements: the write itself is unchanged)."""
        if not 0 <= address <= RAM_END:
            raise ValueError(f"watch: expected a RAM address in $0000-${RAM_END:04X}, got ${address:04X}")
        cpu = self.cpu

        def write(where: int, value: int) -> None:
            cpu.mem[where] = value
            callback(cpu.cycles, value)

        cpu.on_write(address, address, write)

    def program_eeprom(self, data: bytes, offset: int = 0) -> None:
        """Program ``data`` into the EEPROM from ``$B600 + offset``, as a programmer does (not the firmware).

        Raises:
            ValueError: the data would not fit in the 512 bytes.
        """
        start = EEPROM_START + offset
        if offset < 0 or start + len(data) - 1 > EEPROM_END:
            raise ValueError(
                f"EEPROM: expected data within {EEPROM_END - EEPROM_START + 1} bytes from $B600, got "
                f"{len(data)} bytes at offset {offset}"
            )
        self.cpu.mem[start : start + len(data)] = data
