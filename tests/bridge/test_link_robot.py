"""The robot side of the link (the Python reference robot), on hand-made timelines."""

from __future__ import annotations

import pytest

from bridge.protocol import (
    Config,
    ConfigAck,
    Direction,
    Flags,
    FrameDecoder,
    Hello,
    HelloRequest,
    Message,
    Sensors,
    Status,
    StatusRequest,
    Stop,
    Wheels,
    encode_frame,
)
from bridge.protocol.robot_link import RobotLink

READINGS = (10, 20, 30, 40)


class Host:
    """The host end of a test: numbers what it sends, decodes what the robot sent."""

    def __init__(self) -> None:
        self.seq = 0
        self.decoder = FrameDecoder(Direction.ROBOT_TO_HOST)

    def frame(self, message: Message) -> bytes:
        wire = encode_frame(message, self.seq)
        self.seq += 1
        return wire

    def read(self, robot: RobotLink) -> list[Message]:
        return [frame.message for frame in self.decoder.feed(robot.data_to_send(), now=0.0)]


def sample_until(robot: RobotLink, now_ms: int) -> list[int]:
    """Serve every sampling instant up to ``now_ms``; their times."""
    instants = []
    while (at := robot.sample_due(now_ms)) is not None:
        robot.send_sample(READINGS)
        instants.append(at)
    return instants


def sensors(messages: list[Message]) -> list[Sensors]:
    return [m for m in messages if isinstance(m, Sensors)]


def test_power_on_hello_then_reset_flag_until_hello_request() -> None:
    robot, host = RobotLink(sensors=4), Host()
    assert host.read(robot) == [Hello(1, 0x0100, 4, 50, 500, 1)]
    assert sample_until(robot, 100) == [50, 100]
    robot.receive(host.frame(HelloRequest()), now_ms=120)
    sample_until(robot, 150)
    messages = host.read(robot)
    assert [m.flags & Flags.RESET for m in sensors(messages)] == [Flags.RESET, Flags.RESET, 0]
    assert Hello(1, 0x0100, 4, 50, 500, 0) in messages


def test_samples_are_evenly_spaced_and_stamps_wrap() -> None:
    robot, host = RobotLink(sensors=4), Host()
    robot.receive(host.frame(Wheels(left=0, right=0)), now_ms=0)
    assert sample_until(robot, 49) == []
    assert sample_until(robot, 175) == [50, 100, 150]
    assert sample_until(robot, 65_600)[-3:] == [65_500, 65_550, 65_600]
    stamps = [m.time_ms for m in sensors(host.read(robot))]
    assert stamps[:3] == [50, 100, 150]
    assert stamps[-3:] == [65_500, 14, 64]


def test_send_sample_checks_the_readings() -> None:
    with pytest.raises(ValueError, match="expected 4 readings, got 3"):
        RobotLink(sensors=4).send_sample((1, 2, 3))
    with pytest.raises(ValueError, match=r"readings\[0\]"):
        RobotLink(sensors=1).send_sample((256,))


def test_constructor_checks_ranges() -> None:
    with pytest.raises(ValueError, match=r"sensors in \[1, 24\], got 25"):
        RobotLink(sensors=25)
    with pytest.raises(ValueError, match="sample_period_ms 5 is out of range"):
        RobotLink(sample_period_ms=5)
    with pytest.raises(ValueError, match="watchdog_ms 20 is out of range"):
        RobotLink(watchdog_ms=20)


def test_wheels_and_stop_apply_at_once_and_echo_their_seq() -> None:
    robot, host = RobotLink(sensors=4), Host()
    robot.receive(host.frame(Wheels(left=-128, right=90)), now_ms=10)
    assert robot.wheels == (-127, 90)
    robot.receive(host.frame(Wheels(left=5, right=6)) + host.frame(Wheels(left=7, right=8)), now_ms=20)
    assert robot.wheels == (7, 8)
    sample_until(robot, 50)
    robot.receive(host.frame(Stop()), now_ms=60)
    assert robot.wheels == (0, 0)
    sample_until(robot, 100)
    assert [m.cmd_seq for m in sensors(host.read(robot))] == [2, 3]


def test_watchdog_trips_at_its_time_and_frames_keep_coming() -> None:
    robot, host = RobotLink(sensors=4, watchdog_ms=500), Host()
    robot.receive(host.frame(Wheels(left=50, right=50)), now_ms=120)
    sample_until(robot, 600)
    assert robot.wheels == (50, 50)
    assert not robot.watchdog_tripped
    sample_until(robot, 650)  # 120 + 500 = 620 passed
    assert robot.wheels == (0, 0)
    assert robot.watchdog_trips == 1
    sample_until(robot, 1000)
    flags = [(m.time_ms, bool(m.flags & Flags.WATCHDOG)) for m in sensors(host.read(robot))]
    assert flags[-9:] == [(600, False)] + [(t, True) for t in range(650, 1001, 50)]
    robot.receive(host.frame(Wheels(left=10, right=10)), now_ms=1010)
    assert robot.wheels == (10, 10)
    assert not robot.flags & Flags.WATCHDOG


def test_watchdog_runs_from_power_on_and_zero_turns_it_off() -> None:
    robot = RobotLink(sensors=4)
    sample_until(robot, 500)
    assert robot.watchdog_tripped
    assert robot.watchdog_trips == 1
    host = Host()
    off = RobotLink(sensors=4)
    off.receive(host.frame(Config(key=2, value=0)), now_ms=10)
    sample_until(off, 20_000)
    assert not off.watchdog_tripped
    assert host.read(off)[1] == ConfigAck(2, 0, 0)


@pytest.mark.parametrize(
    ("config", "ack"),
    [
        (Config(key=1, value=20), ConfigAck(1, 20, 0)),
        (Config(key=1, value=5), ConfigAck(1, 50, 2)),
        (Config(key=2, value=49), ConfigAck(2, 500, 2)),
        (Config(key=2, value=10_000), ConfigAck(2, 10_000, 0)),
        (Config(key=9, value=3), ConfigAck(9, 0, 1)),
    ],
)
def test_config_is_acknowledged(config: Config, ack: ConfigAck) -> None:
    robot, host = RobotLink(sensors=4), Host()
    robot.receive(host.frame(config), now_ms=10)
    assert host.read(robot)[1:] == [ack]


def test_sample_period_change_moves_the_next_instant() -> None:
    robot, host = RobotLink(sensors=4), Host()
    assert sample_until(robot, 100) == [50, 100]
    robot.receive(host.frame(Config(key=1, value=20)), now_ms=130)
    assert sample_until(robot, 200) == [130, 150, 170, 190]
    robot.receive(host.frame(Config(key=1, value=200)), now_ms=195)
    assert sample_until(robot, 600) == [390, 590]


def test_status_counts_dropped_frames_and_rx_error_flags_one_sample() -> None:
    robot, host = RobotLink(sensors=4), Host()
    good = host.frame(Stop())
    bad = bytearray(host.frame(Stop()))
    bad[3] ^= 0x40
    robot.receive(good + bytes(bad) + host.frame(Wheels(left=1, right=1)), now_ms=10)
    robot.receive(b"\x00" + b"\x11" * 40 + b"\x00", now_ms=20)
    sample_until(robot, 100)
    robot.receive(host.frame(StatusRequest()), now_ms=110)
    messages = host.read(robot)
    assert [bool(m.flags & Flags.RX_ERROR) for m in sensors(messages)] == [True, False]
    assert messages[-1] == Status(
        crc_errors=1, framing_errors=0, oversize=1, unknown_type=0, overruns=0, watchdog_trips=0
    )


def test_robot_frames_are_numbered_from_zero() -> None:
    robot = RobotLink(sensors=2)
    decoder = FrameDecoder(Direction.ROBOT_TO_HOST)
    robot.send_sample((1, 2))
    robot.send_sample((3, 4))
    assert [f.seq for f in decoder.feed(robot.data_to_send(), now=0.0)] == [0, 1, 2]
    assert decoder.counters.seq_gaps == 0
