"""Protocol v1 conformance of the 68HC11 firmware, run on the emulated board.

The firmware is driven through :class:`bridge.hc11.robot.Hc11Robot` with the project's codec, and held
against the Python reference robot (:class:`bridge.protocol.robot_link.RobotLink`) on the same vectors
(``docs/protocol.md``) and the same byte streams.
"""

from __future__ import annotations

import itertools
import random

import pytest
from vectors import ACCEPTED, DROPPED  # read from docs/protocol.md

from bridge.firmware import RAM_SYMBOLS, STACK
from bridge.hc11.robot import Hc11Robot
from bridge.protocol import (
    FIRMWARE_HC11,
    Config,
    ConfigAck,
    Direction,
    Flags,
    Frame,
    FrameDecoder,
    Hello,
    HelloRequest,
    HostMessage,
    Message,
    Sensors,
    Status,
    StatusRequest,
    Stop,
    Wheels,
    encode_frame,
)
from bridge.protocol.robot_link import RobotLink

BYTE_SECONDS = 10 / 9615  # one 8N1 byte at BAUD = $30


class Rig:
    """A host on the other end of the emulated board's serial line."""

    def __init__(self, ram_fill: int = 0x00) -> None:
        self.robot = Hc11Robot(ram_fill=ram_fill)
        self.decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
        self.seq = 0
        self.received: list[tuple[float, Frame]] = []  # (time the closing delimiter arrived, frame)

    def send(self, *messages: HostMessage) -> int:
        """Put ``messages`` on the line back to back; returns the seq of the last."""
        data = b""
        for message in messages:
            data += encode_frame(message, self.seq)
            self.seq = (self.seq + 1) % 256
        self.robot.receive(data)
        return (self.seq - 1) % 256

    def run(self, seconds: float) -> None:
        self.robot.run_until(self.robot.seconds + seconds)
        for at, byte in self.robot.take_timed_output():
            self.received.extend((at, frame) for frame in self.decoder.feed(bytes([byte]), now=at))

    def messages(self, kind: type = object) -> list[Message]:
        """The messages received so far (of the class ``kind``), oldest first."""
        return [frame.message for _, frame in self.received if isinstance(frame.message, kind)]

    def sensors(self) -> list[Sensors]:
        return [m for m in self.messages(Sensors) if isinstance(m, Sensors)]

    def status(self) -> Status:
        self.send(StatusRequest())
        self.run(0.06)
        statuses = [m for m in self.messages(Status) if isinstance(m, Status)]
        return statuses[-1]


def replies(messages: list[Message]) -> list[Message]:
    """The answers among a robot's messages: everything but samples and the power-on HELLO."""
    return [
        m for m in messages if not isinstance(m, Sensors) and not (isinstance(m, Hello) and m.reason == 1)
    ]


def python_robot_after(wire: bytes) -> tuple[RobotLink, list[Message]]:
    link = RobotLink(sensors=4, firmware_id=FIRMWARE_HC11)
    link.receive(wire, now_ms=5)
    decoded = FrameDecoder(Direction.ROBOT_TO_HOST).feed(link.data_to_send(), now=0.0)
    return link, [frame.message for frame in decoded]


HOST_VECTORS = [(m, seq, wire) for m, seq, wire in ACCEPTED if m.DIRECTION is Direction.HOST_TO_ROBOT]


@pytest.mark.parametrize(("message", "seq", "wire"), HOST_VECTORS, ids=[repr(v[0]) for v in HOST_VECTORS])
def test_accepted_vector_has_the_python_robots_effect(message: Message, seq: int, wire: bytes) -> None:
    rig = Rig()
    rig.robot.receive(wire)
    rig.run(0.07)
    link, python_messages = python_robot_after(wire)
    assert replies(rig.messages()) == replies(python_messages)
    left, right = rig.robot.wheels()
    assert (round(left * 127), round(right * 127)) == link.wheels
    first = rig.sensors()[0]
    assert first.cmd_seq == link.cmd_seq
    assert not first.flags & Flags.RX_ERROR
    assert rig.status() == link.status()


@pytest.mark.parametrize(("case", "direction", "wire", "counter"), DROPPED, ids=[row[0] for row in DROPPED])
def test_dropped_vector_is_counted_as_by_the_python_robot(
    case: str, direction: Direction, wire: bytes, counter: str
) -> None:
    rig = Rig()
    rig.robot.receive(wire)
    rig.run(0.07)
    link, python_messages = python_robot_after(wire)
    assert replies(rig.messages()) == replies(python_messages) == []
    assert rig.sensors()[0].flags & Flags.RX_ERROR
    assert rig.status() == link.status()
    if direction is Direction.HOST_TO_ROBOT:
        assert getattr(rig.status(), counter) == 1


def test_firmware_hello_reproduces_its_vector_byte_for_byte() -> None:
    (wire,) = [w for m, seq, w in ACCEPTED if isinstance(m, Hello) and m.firmware_id == FIRMWARE_HC11]
    rig = Rig()
    rig.send(HelloRequest())
    rig.run(0.04)
    stream = b"".join(encode_frame(frame.message, frame.seq) for _, frame in rig.received[:2])
    assert stream.endswith(wire)
    assert rig.received[0][1] == Frame(0, Hello(1, FIRMWARE_HC11, 4, 50, 500, reason=1))


def test_handshake_and_reset_flag() -> None:
    rig = Rig()
    rig.run(0.12)
    assert all(s.flags & Flags.RESET for s in rig.sensors())
    rig.send(HelloRequest())
    rig.run(0.12)
    hellos = [m for m in rig.messages(Hello) if isinstance(m, Hello)]
    assert [h.reason for h in hellos] == [1, 0]
    assert not rig.sensors()[-1].flags & Flags.RESET


def test_sensors_at_the_configured_period_with_timestamps_of_the_sampling_instant() -> None:
    rig = Rig()
    rig.robot.set_sensors([0.0, 0.25, 0.5, 1.0])
    rig.run(0.3)
    default = rig.sensors()
    assert [s.time_ms for s in default] == [50, 100, 150, 200, 250]
    assert all(s.readings == (0, 64, 128, 255) for s in default)
    # each frame leaves at its sampling instant: its closing delimiter 15 bytes after time_ms, plus the
    # start-up before the first tick and the time to build the frame (under 3 ms), the same every time
    lags = [
        at - frame.message.time_ms / 1000
        for at, frame in rig.received[1:]
        if isinstance(frame.message, Sensors)
    ]
    assert len(lags) == 5 and all(15 * BYTE_SECONDS <= lag <= 15 * BYTE_SECONDS + 0.003 for lag in lags)
    assert max(lags) - min(lags) < 0.0005
    rig.send(Config(key=1, value=20))
    rig.run(0.5)
    acks = rig.messages(ConfigAck)
    assert acks == [ConfigAck(key=1, value=20, result=0)]
    times = [s.time_ms for s in rig.sensors()[len(default) :]]
    assert len(times) >= 20
    assert {b - a for a, b in itertools.pairwise(times[1:])} == {20}


def test_wheel_commands_drive_the_motor_pins() -> None:
    rig = Rig()
    cases = [((100, -100), (100 / 127, -100 / 127)), ((-128, 127), (-1.0, 1.0)), ((0, 5), (0.0, 5 / 127))]
    for (left, right), expected in cases:
        seq = rig.send(Wheels(left=left, right=right))
        rig.run(0.07)
        assert rig.robot.wheels() == pytest.approx(expected, abs=1e-3)
        assert rig.sensors()[-1].cmd_seq == seq
    seq = rig.send(Stop())
    rig.run(0.07)
    assert rig.robot.wheels() == (0.0, 0.0)
    assert rig.sensors()[-1].cmd_seq == seq


@pytest.mark.parametrize(
    ("config", "ack"),
    [
        (Config(key=1, value=9), ConfigAck(1, 50, 2)),
        (Config(key=1, value=1001), ConfigAck(1, 50, 2)),
        (Config(key=2, value=49), ConfigAck(2, 500, 2)),
        (Config(key=2, value=10001), ConfigAck(2, 500, 2)),
        (Config(key=9, value=7), ConfigAck(9, 0, 1)),
        (Config(key=1, value=1000), ConfigAck(1, 1000, 0)),
        (Config(key=2, value=50), ConfigAck(2, 50, 0)),
    ],
)
def test_config_is_acknowledged_as_by_the_python_robot(config: Config, ack: ConfigAck) -> None:
    rig = Rig()
    rig.send(config)
    rig.run(0.05)
    _, python_messages = python_robot_after(encode_frame(config, 0))
    assert rig.messages(ConfigAck) == [ack] == replies(python_messages)
    rig.send(HelloRequest())
    rig.run(0.05)
    hello = rig.messages(Hello)[-1]
    assert isinstance(hello, Hello)
    in_force = {1: hello.sample_period_ms, 2: hello.watchdog_ms}
    assert in_force.get(ack.key, 0) == ack.value or ack.result == 1


def test_watchdog_off_never_trips() -> None:
    rig = Rig()
    rig.send(Config(key=2, value=0))
    rig.run(1.5)
    assert rig.status().watchdog_trips == 0
    assert not any(s.flags & Flags.WATCHDOG for s in rig.sensors())


def test_link_watchdog_stops_the_motors_within_watchdog_ms() -> None:
    rig = Rig()
    rig.send(Config(key=2, value=200))
    rig.run(0.05)
    rig.send(Wheels(left=60, right=60))
    rig.run(0.02)
    commanded = rig.robot.seconds - 0.02 + 9 * BYTE_SECONDS  # when the WHEELS frame was complete
    while rig.robot.wheels() != (0.0, 0.0):
        rig.run(0.001)
        assert rig.robot.seconds < commanded + 0.3
    assert 0.199 <= rig.robot.seconds - commanded <= 0.203
    rig.run(0.1)
    assert rig.sensors()[-1].flags & Flags.WATCHDOG
    assert rig.status().watchdog_trips == 1
    rig.send(Wheels(left=60, right=60))
    rig.run(0.06)
    assert not rig.sensors()[-1].flags & Flags.WATCHDOG and rig.robot.wheels()[0] > 0


def test_a_watchdog_turned_on_after_a_long_silence_trips_at_once_as_on_the_python_robot() -> None:
    """The age of the last command is held at 10 s (the longest watchdog_ms), so its 16 bits never wrap."""
    rig = Rig()
    rig.send(Config(key=2, value=0))
    rig.run(0.05)
    memory: bytearray = rig.robot.board.cpu.mem

    def word(name: str) -> int:
        return (memory[RAM_SYMBOLS[name]] << 8) | memory[RAM_SYMBOLS[name] + 1]

    silent = (word("ms") - 60_000) % 65536  # as if the last command had come 60 s ago
    memory[RAM_SYMBOLS["last_cmd_ms"] : RAM_SYMBOLS["last_cmd_ms"] + 2] = silent.to_bytes(2, "big")
    rig.run(0.002)
    assert (word("ms") - word("last_cmd_ms")) % 65536 == 10_000
    rig.run(6.0)  # 66 s without a command: a 16-bit age would have wrapped round to 464 ms
    rig.send(Config(key=2, value=500))
    rig.run(0.015)  # the CONFIG (10 bytes, 10.4 ms) is in; the next tick trips
    assert word("wdog_ms") == 500 and memory[RAM_SYMBOLS["flags"]] & Flags.WATCHDOG
    python = RobotLink(watchdog_ms=0)
    python.receive(encode_frame(Config(key=2, value=500), 0), now_ms=66_050)
    python.receive(b"", now_ms=66_051)
    assert python.watchdog_tripped


def test_frame_cut_off_is_a_framing_error_and_the_rest_skipped() -> None:
    rig = Rig()
    wire = encode_frame(Wheels(left=9, right=9), seq=0)
    rig.robot.receive(wire[:4])
    rig.run(0.1)
    rig.robot.receive(wire[4:])
    rig.run(0.05)
    status = rig.status()
    assert (status.framing_errors, status.crc_errors) == (1, 0)
    assert rig.robot.wheels() == (0.0, 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_garbage_is_counted_as_by_the_python_robot(seed: int) -> None:
    rng = random.Random(seed)
    frames = [encode_frame(Wheels(left=rng.randrange(-127, 128), right=3), seq=i) for i in range(30)]
    stream = bytearray(b"".join(frames))
    for _ in range(25):
        position = rng.randrange(len(stream))
        stream[position] = rng.choice([0, rng.randrange(256)])
    for _ in range(3):
        at = rng.randrange(len(stream))
        stream[at:at] = bytes(rng.randrange(1, 256) for _ in range(rng.randrange(20, 45)))
    wire = bytes(stream) + b"\x00"
    rig = Rig()
    rig.robot.receive(wire)
    rig.run(len(wire) * BYTE_SECONDS + 0.02)
    link = RobotLink(sensors=4, firmware_id=FIRMWARE_HC11)
    link.receive(wire, now_ms=5)
    mine, theirs = rig.status(), link.status()
    assert mine == theirs
    assert rig.sensors()[-1].cmd_seq == link.cmd_seq
    assert rig.robot.board.illegal_opcodes == 0 and sum(rig.robot.board.resets.values()) == 1


def test_full_duplex_burst_loses_nothing_and_the_stack_stays_in_its_section() -> None:
    rig = Rig()
    lowest_sp = [0xFFFF]
    cpu = rig.robot.board.cpu

    def watch(step: object) -> None:
        lowest_sp[0] = min(lowest_sp[0], cpu.sp)

    cpu.set_trace(watch)
    rig.send(Config(key=1, value=10))  # the most robot-to-host traffic the firmware makes
    rig.run(0.05)
    last = 0
    for i in range(300):
        last = rig.send(Wheels(left=(i % 255) - 127, right=127 - (i % 255)))
        if i % 25 == 24:
            rig.send(StatusRequest(), HelloRequest(), Config(key=2, value=500))
    rig.run(340 * 9 * BYTE_SECONDS + 0.1)
    assert rig.status() == Status(0, 0, 0, 0, 0, 0)
    samples = rig.sensors()
    assert samples[-1].cmd_seq == last
    assert all(not s.flags & (Flags.OVERRUN | Flags.RX_ERROR) for s in samples)
    board = rig.robot.board
    assert board.sci.overruns == 0 and rig.decoder.counters.drops() == 0
    assert board.cop.timeouts == 0 and board.cop.services > 1000
    # the deepest byte the stack wrote (SP points at the next free byte) is inside .stack
    assert STACK.start <= lowest_sp[0] + 1 < STACK.stop - 9


def test_firmware_idles_in_wai_with_the_stack_pointer_unchanged_after_10000_wakeups() -> None:
    rig = Rig()
    board = rig.robot.board

    def settle() -> int:
        while not board.cpu.waiting:  # finish the interrupt in progress
            board.run_until(board.cpu.cycles + 1)
        return int(board.cpu.sp)

    rig.run(0.1)
    asleep = settle()
    ticks = board.interrupts[0xFFE2]
    rig.run(10.0)
    assert board.interrupts[0xFFE2] - ticks >= 10_000
    assert settle() == asleep
    assert board.idle_cycles > 0.8 * board.cpu.cycles
