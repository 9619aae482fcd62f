"""SerialRobot against small scripted robots: a reset mid-stream, a robot that falls silent, bad input.

The scripted robots are separate processes running the emulator's front (:class:`bridge.emulator.Emulator`
on a pty) with a :class:`bridge.emulator.RobotBackend` of a few lines around the reference
:class:`bridge.protocol.RobotLink`: the seam a 68HC11 board model plugs into too.
"""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import torch
from processes import ENV, ROOT

from bridge.emulator import PtyEnd
from bridge.protocol.host_link import Handshake, LinkChange, LinkState, RobotReset
from bridge.serial_port import Backoff, Disconnected
from bridge.serial_robot import Reconnect, SerialRobot

ROBOT = """
import sys
from bridge.emulator import Emulator, PtyEnd
from bridge.protocol import RobotLink

class Scripted:
    '''RobotLink with constant readings that resets at `reset_at` s and falls silent at `mute_at` s.'''

    def __init__(self, reset_at, mute_at):
        self.link, self.epoch, self.reset_at, self.mute_at = RobotLink(sensors=3), 0.0, reset_at, mute_at

    def _ms(self, t):
        if t >= self.reset_at:
            self.link, self.epoch, self.reset_at = RobotLink(sensors=3), self.reset_at, float("inf")
        return int((t - self.epoch) * 1000)

    def receive(self, data, t):
        self.link.receive(data, self._ms(t))

    def advance(self, t):
        now = self._ms(t)
        while self.link.sample_due(now) is not None:
            self.link.send_sample((0, 128, 255))
        data = self.link.data_to_send()
        return data if t < self.mute_at else b""

    def truths(self):
        return []

end = PtyEnd()
emulator = Emulator(Scripted(float(sys.argv[1]), float(sys.argv[2])), end)
print(end.url, flush=True)
emulator.run(lambda: False)
"""


@contextmanager
def scripted_robot(reset_at: float = math.inf, mute_at: float = math.inf) -> Iterator[str]:
    process = subprocess.Popen(
        [sys.executable, "-c", ROBOT, str(reset_at), str(mute_at)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=ENV,
    )
    try:
        assert process.stdout is not None
        yield process.stdout.readline().strip()
    finally:
        process.kill()
        process.wait(10)


def test_robot_reset_mid_stream_is_handshaken_again_and_time_goes_on() -> None:
    with scripted_robot(reset_at=0.6) as url, SerialRobot(url) as robot:
        assert robot.sensors == 3
        frames = [robot.read(timeout_s=5.0) for _ in range(20)]
        events = robot.pop_events()
        counters = robot.counters()
    stamps = [float(f.timestamp[0]) for f in frames]
    assert all(b > a for a, b in itertools.pairwise(stamps))
    assert counters["robot_resets"] == 1
    assert counters["reconnects"] == 0
    resets = [e for e in events if isinstance(e, RobotReset)]
    assert len(resets) == 1 and resets[0].hello is not None
    assert isinstance(events[-1], Handshake) or any(
        isinstance(e, Handshake) for e in events[events.index(resets[0]) :]
    )
    assert torch.equal(frames[-1].readings, torch.tensor([[0.0, 128 / 255, 1.0]]))


def test_a_silent_robot_goes_stale_then_down_and_the_port_is_reopened() -> None:
    with scripted_robot(mute_at=0.5) as url, SerialRobot(url, read_timeout_s=0.01) as robot:
        while True:
            try:
                robot.read(timeout_s=0.3)
            except TimeoutError:
                break
        with pytest.raises(TimeoutError, match="no sensor frame within 1.0 s"):
            robot.read(timeout_s=1.0)
        events = robot.pop_events()
    states = [e.state for e in events if isinstance(e, LinkChange)]
    assert states[-2:] == [LinkState.STALE, LinkState.DOWN]
    assert [e.reason for e in events if isinstance(e, Reconnect)] == ["link down: no valid frame for 1.0 s"]


def test_a_read_returns_at_its_timeout_while_the_port_is_gone_and_a_later_read_reconnects(tmp_path: Path) -> None:
    link = tmp_path / "robot"
    backoff = Backoff(initial_s=0.05, max_s=0.2)
    with scripted_robot() as first:
        link.symlink_to(first)
        robot = SerialRobot(str(link), read_timeout_s=0.01, reconnect_timeout_s=10.0, backoff=backoff)
        robot.read(timeout_s=5.0)
    try:  # the robot's process and its pty are gone, and so is the link to it: unplugged
        link.unlink()
        with pytest.raises(TimeoutError):
            while True:  # frames that arrived before the port went away come first
                robot.read(timeout_s=0.5)
        start = time.monotonic()
        with pytest.raises(TimeoutError, match=r"no sensor frame within 0.5 s \(port gone, reopening\)"):
            robot.read(timeout_s=0.5)
        assert time.monotonic() - start < 1.5  # not the 10 s a reconnect may take
        with scripted_robot() as second:
            link.symlink_to(second)
            frame = robot.read(timeout_s=5.0)
            assert torch.equal(frame.readings, torch.tensor([[0.0, 128 / 255, 1.0]]))
            events = robot.pop_events()
            assert robot.counters()["reconnects"] == 1, [e for e in events if isinstance(e, Reconnect)]
            assert len([e for e in events if isinstance(e, Reconnect)]) == 1  # one outage, however many reads
            # the link's liveness went on while the port was gone: stale, down, then up on the new port
            states = [e.state for e in events if isinstance(e, LinkChange)]
            assert states[-3:] == [LinkState.STALE, LinkState.DOWN, LinkState.UP]
            assert any(isinstance(e, Handshake) for e in events)
    finally:
        robot.close()


def test_a_read_with_a_timeout_returns_in_time_whatever_the_ports_read_timeout() -> None:
    with scripted_robot(mute_at=0.5) as url, SerialRobot(url, read_timeout_s=3.0, down_after_s=30.0) as robot:
        with pytest.raises(TimeoutError):
            while True:  # the frames before the robot fell silent
                robot.read(timeout_s=0.3)
        start = time.monotonic()
        with pytest.raises(TimeoutError, match="no sensor frame within 0.2 s"):
            robot.read(timeout_s=0.2)
        assert time.monotonic() - start < 1.0  # not the port's 3 s


def test_drive_checks_its_input() -> None:
    with scripted_robot() as url, SerialRobot(url) as robot:
        with pytest.raises(ValueError, match=r"expected wheels of shape \(1, 2\), got \(2,\)"):
            robot.drive(torch.tensor([0.5, 0.5]))
        with pytest.raises(ValueError, match="expected a finite wheel speed"):
            robot.drive(torch.tensor([[math.nan, 0.0]]))
        robot.drive(torch.tensor([[3.0, -3.0]]))  # clamped to full speed
        assert robot.sensor_bearings.tolist() == pytest.approx([0.0, 2 * math.pi / 3, 4 * math.pi / 3])


def test_sensor_bearings_must_match_the_robot() -> None:
    with scripted_robot() as url, pytest.raises(ValueError, match="has 3 sensors, got 4 sensor_bearings"):
        SerialRobot(url, sensor_bearings=[0.0, 1.0, 2.0, 3.0])


def test_no_answer_to_the_handshake_is_a_clear_error() -> None:
    end = PtyEnd()  # a port with nobody behind it
    try:
        with pytest.raises(
            Disconnected, match=r"no HELLO from the robot within 0.3 s \(is it a protocol-v1 robot"
        ):
            SerialRobot(end.url, handshake_timeout_s=0.3)
    finally:
        end.close()
