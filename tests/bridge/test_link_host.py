"""The host side of the link, on hand-made timelines, and host and robot links talking to each other."""

from __future__ import annotations

import logging
from typing import TypeVar

import pytest
from vectors import ROBOT_TIME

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
from bridge.protocol.host_link import (
    ConfigDone,
    Handshake,
    HostLink,
    LinkChange,
    LinkEvent,
    LinkState,
    RequestFailed,
    RobotReset,
    Sample,
    StatusReport,
    unwrap_ms,
)
from bridge.protocol.robot_link import RobotLink

E = TypeVar("E")

HELLO_RESET = Hello(1, 0x0100, 4, 50, 500, 1)
HELLO = Hello(1, 0x0100, 4, 50, 500, 0)


class Robot:
    """The robot end of a test: numbers what it sends, decodes what the host sent."""

    def __init__(self) -> None:
        self.seq = 0
        self.decoder = FrameDecoder(Direction.HOST_TO_ROBOT)

    def frame(self, message: Message) -> bytes:
        wire = encode_frame(message, self.seq % 256)
        self.seq += 1
        return wire

    def sensors(self, time_ms: int, flags: int = 0, cmd_seq: int = 0) -> bytes:
        return self.frame(Sensors(time_ms % 65536, cmd_seq, flags, (1, 2, 3, 4)))

    def read(self, host: HostLink) -> list[Message]:
        return [frame.message for frame in self.decoder.feed(host.data_to_send(), now=0.0)]


def of_type(events: list[LinkEvent], kind: type[E]) -> list[E]:
    return [event for event in events if isinstance(event, kind)]


def handshaken(host: HostLink | None = None) -> tuple[HostLink, Robot]:
    host, robot = host or HostLink(), Robot()
    host.connect(now=0.0)
    host.receive(robot.frame(HELLO), now=0.01)
    robot.read(host)
    return host, robot


def test_connect_sends_stop_then_hello_request_numbered_from_zero() -> None:
    host = HostLink()
    host.connect(now=0.0)
    decoder = FrameDecoder(Direction.HOST_TO_ROBOT)
    assert [(f.seq, f.message) for f in decoder.feed(host.data_to_send(), now=0.0)] == [
        (0, Stop()),
        (1, HelloRequest()),
    ]
    host.send(Wheels(left=1, right=2))
    assert [(f.seq, f.message) for f in decoder.feed(host.data_to_send(), now=0.0)] == [
        (2, Wheels(left=1, right=2))
    ]


def test_handshake_and_samples_on_the_unwrapped_robot_clock() -> None:
    host, robot = HostLink(), Robot()
    host.connect(now=0.0)
    events = host.receive(
        robot.frame(HELLO) + robot.sensors(65_500) + robot.sensors(14) + robot.sensors(64), now=0.1
    )
    assert of_type(events, Handshake) == [Handshake(HELLO)]
    assert host.handshaken
    assert [e.robot_ms for e in of_type(events, Sample)] == [65_500, 65_550, 65_600]
    assert host.counters.seq_gaps == 0


def test_unwrap() -> None:
    assert unwrap_ms(0, 50) == 50
    assert unwrap_ms(65_535, 0) == 65_536
    assert unwrap_ms(3 * 65_536 + 100, 99) == 4 * 65_536 + 99


def test_liveness_changes_once_each_and_rejoins(caplog: pytest.LogCaptureFixture) -> None:
    host, robot = HostLink(stale_periods=3, down_after_s=1.0), Robot()
    caplog.set_level(logging.INFO, logger="bridge.protocol.host_link")
    changes: list[LinkEvent] = []
    changes += of_type(host.receive(robot.sensors(50), now=10.0), LinkChange)
    for now in (10.1, 10.149, 10.15, 10.2, 10.9, 10.999):
        changes += of_type(host.tick(now), LinkChange)
    changes += of_type(host.tick(11.0), LinkChange)
    changes += of_type(host.tick(12.0), LinkChange)
    changes += of_type(host.receive(robot.sensors(2050), now=12.05), LinkChange)
    assert changes == [
        LinkChange(LinkState.UP, LinkState.DOWN, 10.0),
        LinkChange(LinkState.STALE, LinkState.UP, 10.15),
        LinkChange(LinkState.DOWN, LinkState.STALE, 11.0),
        LinkChange(LinkState.UP, LinkState.DOWN, 12.05),
    ]
    assert [r.getMessage() for r in caplog.records] == [
        "link down -> up",
        "link up -> stale",
        "link stale -> down",
        "link down -> up",
    ]


def test_on_a_port_reopened_after_an_outage_silence_counts_from_the_reopening() -> None:
    host, robot = HostLink(stale_periods=3, down_after_s=1.0), Robot()
    host.connect(now=0.0)
    host.receive(robot.frame(HELLO) + robot.sensors(50), now=0.05)
    host.connect(now=30.0)  # the port was gone for half a minute, without a tick in between
    changes = of_type(host.tick(30.5), LinkChange)
    assert changes == [LinkChange(LinkState.STALE, LinkState.UP, 30.5)]  # not down: the new port is 0.5 s old
    assert of_type(host.tick(31.0), LinkChange) == [LinkChange(LinkState.DOWN, LinkState.STALE, 31.0)]


def test_stale_follows_the_robots_sample_period() -> None:
    host, robot = HostLink(), Robot()
    host.receive(robot.frame(Hello(1, 0x0100, 4, 200, 500, 0)), now=0.0)
    assert host.stale_after_s == pytest.approx(0.6)
    assert host.tick(0.5) == []
    assert of_type(host.tick(0.6), LinkChange) == [LinkChange(LinkState.STALE, LinkState.UP, 0.6)]


def test_damaged_frames_are_not_signs_of_life() -> None:
    host, robot = HostLink(), Robot()
    host.receive(robot.sensors(50), now=0.0)
    bad = bytearray(robot.sensors(100))
    bad[5] ^= 1
    assert host.receive(bytes(bad), now=0.9) == [LinkChange(LinkState.STALE, LinkState.UP, 0.9)]
    assert host.tick(1.0) == [LinkChange(LinkState.DOWN, LinkState.STALE, 1.0)]
    assert host.counters.crc_errors == 1


def test_hello_with_reason_reset_is_a_reset_and_time_goes_on() -> None:
    host, robot = handshaken()
    host.receive(robot.sensors(30_000) + robot.sensors(30_050), now=1.0)
    reboot = Robot()
    events = host.receive(reboot.frame(HELLO_RESET) + reboot.sensors(50, flags=Flags.RESET), now=2.0)
    assert of_type(events, RobotReset) == [RobotReset(HELLO_RESET)]
    assert [e.robot_ms for e in of_type(events, Sample)] == [30_100]
    assert not host.handshaken
    assert reboot.read(host) == [Stop(), HelloRequest()]
    assert host.counters.seq_gaps == 0  # a HELLO restarts the comparison


def test_reset_flag_after_the_handshake_is_a_reset_when_the_hello_was_lost() -> None:
    host, robot = handshaken()
    host.receive(robot.sensors(1000), now=1.0)
    events = host.receive(Robot().sensors(50, flags=Flags.RESET | Flags.WATCHDOG), now=2.0)
    assert of_type(events, RobotReset) == [RobotReset(None)]
    assert host.flags == Flags.RESET | Flags.WATCHDOG
    assert robot.read(host) == [Stop(), HelloRequest()]
    # Until the robot answers, its RESET flag is expected, not another reset.
    assert of_type(host.receive(Robot().sensors(100, flags=Flags.RESET), now=2.05), RobotReset) == []


def test_requests_are_stop_and_wait_with_retries() -> None:
    host, robot = handshaken(HostLink(stale_periods=100, down_after_s=10.0))
    host.request(Config(key=1, value=20), now=1.0)
    host.request(StatusRequest(), now=1.0)
    assert robot.read(host) == [Config(key=1, value=20)]  # the status request waits its turn
    assert host.tick(1.2) == []
    assert robot.read(host) == []
    host.tick(1.25)
    assert robot.read(host) == [Config(key=1, value=20)]
    events = host.receive(robot.frame(ConfigAck(2, 500, 0)), now=1.3)  # not the answer: another key
    assert of_type(events, ConfigDone) == [ConfigDone(ConfigAck(2, 500, 0))]
    assert robot.read(host) == []
    host.receive(robot.frame(ConfigAck(1, 20, 0)), now=1.35)
    assert robot.read(host) == [StatusRequest()]
    for now in (1.6, 1.85, 2.1):
        host.tick(now)
    assert robot.read(host) == [StatusRequest()] * 3
    assert of_type(host.tick(2.35), RequestFailed) == [RequestFailed(StatusRequest(), 4)]
    assert host.tick(5.0) == []
    assert robot.read(host) == []


def test_status_report() -> None:
    host, robot = handshaken()
    status = Status(1, 2, 3, 4, 5, 6)
    assert of_type(host.receive(robot.frame(status), now=0.1), StatusReport) == [StatusReport(status)]


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="expected down_after_s > 0, got 0"):
        HostLink(down_after_s=0)
    with pytest.raises(ValueError, match="request_retries as an integer >= 0, got -1"):
        HostLink(request_retries=-1)


def test_host_and_robot_links_together() -> None:
    """20 Hz commands for 1 s, then the host goes silent: the watchdog stops the motors 500 ms later."""
    host, robot = HostLink(), RobotLink(sensors=4)
    host.connect(now=0.0)
    samples: list[Sample] = []
    for now_ms in range(0, 2001, 5):
        if now_ms % 50 == 25 and now_ms < 1000:
            host.send(Wheels(left=64, right=-64))
        robot.receive(host.data_to_send(), now_ms=now_ms)
        while robot.sample_due(now_ms) is not None:
            robot.send_sample((0, 85, 170, 255))
        events = host.receive(robot.data_to_send(), now=now_ms / 1000)
        samples += [e for e in events if isinstance(e, Sample)]
    assert host.handshaken
    assert [s.robot_ms for s in samples] == list(range(50, 2001, 50))
    assert not any(s.flags & Flags.RESET for s in samples)  # the HELLO_REQ came before the first sample
    tripped = [s.robot_ms for s in samples if s.flags & Flags.WATCHDOG]
    assert tripped[0] == 975 + 500 + 25  # last command at 975 ms: tripped at 1475, first seen at 1500
    assert all(s.flags & Flags.WATCHDOG for s in samples if s.robot_ms >= 1500)
    assert samples[10].cmd_seq == samples[9].cmd_seq + 1
    assert robot.wheels == (0, 0)
    assert host.counters.drops() == host.counters.seq_gaps == 0


def test_the_power_on_hello_of_the_first_robot_seen_is_not_a_reset() -> None:
    host, robot = HostLink(), Robot()
    host.connect(now=0.0)
    robot.read(host)
    events = host.receive(robot.frame(HELLO_RESET) + robot.frame(HELLO), now=0.01)
    assert of_type(events, RobotReset) == []
    assert of_type(events, Handshake) == [Handshake(HELLO)]
    assert robot.read(host) == []  # the HELLO_REQ of connect() was enough


class Timeline:
    """Feeds a host the events of one row of the robot time table (``docs/protocol.md``) and says what it made of them."""

    def __init__(self) -> None:
        self.host, self.robot = handshaken(HostLink(down_after_s=1.0))
        self.now = 0.05
        self.last = b""

    def feed(self, event: str) -> list[str]:
        host, robot = self.host, self.robot
        drops = host.samples_dropped.as_dict()
        if event == "reopen":
            host.connect(self.now)
            return []
        if event == "silence":
            self.now += 2.0
            return [] if of_type(host.tick(self.now), Sample) == [] else ["sample?"]
        if event == "=":
            wire = self.last
        elif event in ("hello", "hello!"):
            if event == "hello!":
                robot.seq = 0
            wire = robot.frame(HELLO_RESET if event == "hello!" else HELLO)
        else:
            wire = robot.sensors(int(event.rstrip("!")), flags=Flags.RESET if event.endswith("!") else 0)
        self.last = wire
        self.now += 0.05
        results = []
        for e in host.receive(wire, self.now):
            if isinstance(e, RobotReset):
                results.append("reset")
            elif isinstance(e, Sample):
                results.append(str(e.robot_ms))
        after = host.samples_dropped.as_dict()
        results += [name for name in drops if after[name] > drops[name]]
        return results


@pytest.mark.parametrize(("case", "events", "results"), ROBOT_TIME, ids=[row[0] for row in ROBOT_TIME])
def test_robot_time_vectors_of_the_protocol_document(case: str, events: list[str], results: list[str]) -> None:
    timeline = Timeline()
    assert [r for event in events for r in timeline.feed(event)] == results


def test_robot_time_never_goes_back_whatever_the_stamps() -> None:
    import random

    rng = random.Random(13)
    for _ in range(200):
        timeline = Timeline()
        times = []
        stamp = rng.randrange(65536)
        for _ in range(40):
            kind = rng.random()
            if kind < 0.6:
                stamp = (stamp + rng.choice([50, 100, 50, 50])) % 65536
                event = str(stamp)
            elif kind < 0.7:
                event = "="
            elif kind < 0.85:
                event = str(rng.randrange(65536))
            elif kind < 0.9:
                event = "reopen"
            else:
                stamp = rng.randrange(200)
                event = f"{stamp}!"
            times += [int(r) for r in timeline.feed(event) if r.isdigit()]
        assert times == sorted(times) and len(set(times)) == len(times)
