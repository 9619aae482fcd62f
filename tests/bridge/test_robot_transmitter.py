"""The robot's transmitter: at a sampling instant while the line is busy, the newest sample wins.

At 9600 baud a ``SENSORS`` frame of four sensors (15 bytes) takes 15.625 ms, longer than the
shortest sample period (10 ms). Both robots (the Python reference :class:`RobotLink` and the
68HC11 firmware) send the newest sample when the transmitter frees, never a backlog.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

from bridge.emulator.backend import RobotBackend
from bridge.emulator.hc11 import Hc11Backend
from bridge.emulator.pacing import Pacer
from bridge.emulator.simulated import SimulatedRobot, experiment_world
from bridge.protocol import (
    Config,
    ConfigAck,
    Direction,
    Flags,
    FrameDecoder,
    Hello,
    HelloRequest,
    Sensors,
    Status,
    StatusRequest,
    encode_frame,
    wire_time,
)
from bridge.protocol.robot_link import TAKE_AHEAD_BYTES, RobotLink

PERIOD_MS = 10
SENSORS_MS = 1000 * wire_time(15, 9600)  # 15.625 ms: a 12-byte body, 13 COBS-encoded, 2 delimiters


def assert_paced_by_the_line(times: list[int], period_ms: int) -> None:
    """Sample times on the robot's grid, each taken after the frame before began: never a backlog.

    Frames go back to back, each carrying the newest sample when it is taken (up to
    ``TAKE_AHEAD_BYTES`` byte times before the line frees), so ``j`` frames after a sample at ``t``
    the sample is later than ``t + j * wire - period - take ahead``.
    """
    ahead_ms = 1000 * wire_time(TAKE_AHEAD_BYTES, 9600)
    assert all(t % period_ms == times[0] % period_ms for t in times)
    assert all(b > a for a, b in itertools.pairwise(times))
    for k, start in enumerate(times):
        for j, later in enumerate(times[k + 1 : k + 40], start=1):
            assert later - start > j * SENSORS_MS - period_ms - ahead_ms, (k, j, times[k : k + j + 1])


def drive(link: RobotLink, until_ms: int, on_ms: Callable[[int], None] = lambda ms: None) -> bytes:
    """Run ``link`` millisecond by millisecond, as a robot on its timer; the bytes it transmitted."""
    out = bytearray()
    for now in range(until_ms + 1):
        on_ms(now)
        while link.sample_due(now) is not None:
            link.send_sample((1, 2, 3, 4))
        out += link.data_to_send(now)
    return bytes(out)


def messages_of(data: bytes) -> list[object]:
    decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
    messages: list[object] = [f.message for f in decoder.feed(data, now=0.0)]
    assert decoder.counters.seq_gaps == 0  # a replaced sample never took a sequence number
    return messages


def sample_times(messages: list[object]) -> list[int]:
    return [m.time_ms for m in messages if isinstance(m, Sensors)]


def test_newest_sample_replaces_the_waiting_one_hand_computed() -> None:
    # Byte time 1.0417 ms; the transmitter takes the next frame 2 byte times (2.083 ms) before the line frees.
    # HELLO (16 bytes) 0..16.67; sample 10 taken at 14.58, on the line 16.67..32.29; sample 20 waits,
    # and at 30 (take at 30.21) gives way to 30: 32.29..47.92; 40 taken at 45.83, 47.92..63.54;
    # 50 gives way to 60 (take at 61.46); 70 taken at 77.08; 80 gives way to 90 (take at 92.71).
    link = RobotLink(sensors=4, sample_period_ms=PERIOD_MS)
    times = sample_times(messages_of(drive(link, 95)))
    assert times == [10, 30, 40, 60, 70, 90]
    assert link.samples_replaced == 3


def test_a_robot_at_10_ms_is_paced_by_the_line_with_a_bounded_queue() -> None:
    link = RobotLink(sensors=4, sample_period_ms=PERIOD_MS)
    pacer = Pacer(9600)
    worst_queue, latencies = 0, []
    decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
    for now in range(3001):
        while link.sample_due(now) is not None:
            link.send_sample((0, 85, 170, 255))
        pacer.push(link.data_to_send(now), now / 1000)
        worst_queue = max(worst_queue, len(pacer))
        for frame in decoder.feed(pacer.pop_due(now / 1000), now / 1000):
            if isinstance(frame.message, Sensors):
                latencies.append(now - frame.message.time_ms)
    assert decoder.counters.seq_gaps == 0
    assert worst_queue <= 2 * 15  # at most the frame on the line and the one taken behind it
    assert max(latencies) <= PERIOD_MS + 2 * SENSORS_MS + 1
    assert abs(len(latencies) - 3000 / SENSORS_MS) <= 2  # the line's rate, not the sampling rate
    # 300 instants: each one sent, replaced, or still between the link and the host (at most 3)
    assert 0 <= 300 - len(latencies) - link.samples_replaced <= 3


def test_a_replaced_sample_hands_its_rx_error_on() -> None:
    link = RobotLink(sensors=4, sample_period_ms=PERIOD_MS)

    def noise(now: int) -> None:
        if now == 15:  # reported in sample 20, which waits behind 10 and gives way to 30
            link.receive(b"\x00\x05\x01\x02\x00", now_ms=now)

    sensors = [m for m in messages_of(drive(link, 35, noise)) if isinstance(m, Sensors)]
    assert [(s.time_ms, bool(s.flags & Flags.RX_ERROR)) for s in sensors] == [(10, False), (30, True)]


def test_replies_are_never_dropped_and_go_before_the_waiting_sample() -> None:
    link = RobotLink(sensors=4, sample_period_ms=PERIOD_MS)
    host_seq = iter(range(256))

    def host(now: int) -> None:
        if now == 21:  # the line is busy with sample 10 and sample 20 waits
            wire = b"".join(
                encode_frame(m, next(host_seq))
                for m in (StatusRequest(), HelloRequest(), Config(key=2, value=300))
            )
            link.receive(wire, now_ms=now)

    messages = messages_of(drive(link, 200, host))
    kinds = [type(m).__name__ for m in messages]
    assert kinds[:5] == ["Hello", "Sensors", "Status", "Hello", "ConfigAck"]
    assert isinstance(messages[2], Status) and isinstance(messages[3], Hello)
    assert messages[4] == ConfigAck(key=2, value=300, result=0)
    assert_paced_by_the_line(sample_times(messages), PERIOD_MS)


def run_at_10_ms(backend: RobotBackend, seconds: float) -> list[int]:
    backend.advance(0.002)
    backend.receive(encode_frame(Config(key=1, value=PERIOD_MS), 0), 0.002)
    out = b"".join(backend.advance(0.002 + k * 0.005) for k in range(1, int(seconds / 0.005)))
    return sample_times(messages_of(out))


def test_firmware_and_python_robot_follow_the_same_rule_at_10_ms() -> None:
    python = run_at_10_ms(SimulatedRobot(experiment_world(seed=5)), 1.5)
    firmware = run_at_10_ms(Hc11Backend(experiment_world(seed=5)), 1.5)
    for times in (python, firmware):
        assert_paced_by_the_line(times, PERIOD_MS)
        assert {b - a for a, b in itertools.pairwise(times)} == {10, 20}
    assert abs(len(python) - len(firmware)) <= 1  # both at the line's rate (the phases differ a little)
    assert len(firmware) >= 1400 / SENSORS_MS
