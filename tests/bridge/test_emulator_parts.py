"""The emulator's parts, in process: the simulated robot, pacing, faults, the recorder, the two ends."""

from __future__ import annotations

import io
import json
import os
import socket
from pathlib import Path

import pytest

from bridge.emulator import FaultInjector, FaultSpec, Pacer, PtyEnd, Recorder, RobotBackend, TcpEnd
from bridge.emulator.backend import Truth
from bridge.emulator.emulator import MAX_LAG_S, Emulator
from bridge.emulator.simulated import SimulatedRobot, experiment_world
from bridge.emulator.transport import parse_tcp_address
from bridge.protocol import Direction, FrameDecoder, HelloRequest, Sensors, Wheels, encode_frame
from bridge.serial_port import SerialPort
from sims.scenario import SCENARIOS


def sensors_frames(data: bytes) -> list[Sensors]:
    frames = FrameDecoder(Direction.ROBOT_TO_HOST).feed(data, now=0.0)
    return [f.message for f in frames if isinstance(f.message, Sensors)]


def test_simulated_robot_is_a_backend_and_samples_on_its_timer() -> None:
    robot = SimulatedRobot(experiment_world(seed=0))
    assert isinstance(robot, RobotBackend)
    frames = sensors_frames(robot.advance(1.0) + robot.advance(1.001) + robot.advance(1.2))
    assert [m.time_ms for m in frames] == list(range(50, 1201, 50))
    assert [t.robot_ms for t in robot.truths()] == list(range(50, 1201, 50))


def test_simulated_robot_turns_with_wheels_and_the_watchdog_stops_it() -> None:
    robot = SimulatedRobot(experiment_world(seed=0))
    robot.advance(1.0)
    wheels = encode_frame(Wheels(left=-127, right=127), seq=0)
    robot.receive(wheels, t=1.0)
    arrived = 1.0 + len(wheels) * 10 / 9600  # the stop bit of the last byte, 9.4 ms later
    robot.advance(arrived - 0.0005)
    assert robot.link.wheels == (0, 0)  # a UART: the frame is not in yet
    robot.advance(arrived)
    assert robot.link.wheels == (-127, 127)
    robot.advance(1.3)
    truths = robot.truths()
    turn_rate = robot.world.drive.nominal_turn_rate
    # from the frame's arrival to 1.3 s at full turn rate, within the 2 % wheel noise
    assert truths[-1].heading_deg == pytest.approx(57.2958 * (1.3 - arrived) * turn_rate, rel=0.05)
    assert truths[-1].wheels == (-1.0, 1.0)
    robot.advance(2.0)  # the watchdog trips 500 ms after the command, at 1.509 s
    after = robot.truths()
    stopped = [t for t in after if t.wheels == (0.0, 0.0)]
    assert stopped[0].robot_ms == 1550  # the first sampling instant after the trip stops the wheels
    assert stopped[-1].heading_deg == stopped[0].heading_deg


def test_scenario_world_and_unknown_experiment() -> None:
    world = experiment_world(SCENARIOS / "table1.toml", seed=3, experiment=2)
    assert world.batch_size == 1
    with pytest.raises(ValueError, match=r"no experiment 9; experiments: \[1, 2, 3\]"):
        experiment_world(experiment=9)
    with pytest.raises(ValueError, match=r"patterns.toml': kinds: missing table; the file needs world, timing, kinds, experiment"):
        experiment_world(SCENARIOS / "patterns.toml")  # the emulator reads the Table 1 format
    with pytest.raises(ValueError, match="not found"):
        experiment_world("/nonexistent.toml")


def test_pacer_spaces_bytes_at_the_baud_rate() -> None:
    pacer = Pacer(9600)
    pacer.push(bytes(96), t=0.0)
    assert len(pacer.pop_due(0.0501)) == 48
    pacer.push(b"x", t=0.06)  # queued behind the rest
    assert pacer.pop_due(0.11) == bytes(48) + b"x"  # 97 bytes: 0.101 s
    assert pacer.next_due() is None
    pacer.push(b"late", t=5.0)
    assert pacer.pop_due(5.0 + 2.5 * 10 / 9600) == b"la"  # an idle line starts when the bytes come
    pacer.clear()
    assert len(pacer) == 0
    with pytest.raises(ValueError, match="positive integer baud rate, got 0"):
        Pacer(0)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("drop=2", r"drop is a probability in \[0, 1\], got 2.0"),
        ("flip", "expected flip=NUMBER, got 'flip'"),
        ("garbage=lots", "expected garbage=NUMBER"),
        ("disconnect=0", "disconnect is a positive number of seconds"),
        ("noise=0.1", "unknown fault 'noise'; valid faults: drop, flip, garbage, disconnect"),
        ("drop=0.1,flip=0.01,drop=0.5", "drop given twice: 'drop=0.1' and 'drop=0.5'"),
    ],
)
def test_fault_spec_errors(spec: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        FaultSpec.parse(spec)


def test_fault_injection_is_seeded_and_near_its_rates() -> None:
    spec = FaultSpec.parse("drop=0.02,flip=0.01,garbage=0.01")
    data = bytes(range(256)) * 100
    first, second = FaultInjector(spec, seed=5), FaultInjector(spec, seed=5)
    assert first.corrupt(data) == second.corrupt(data)
    assert FaultInjector(spec, seed=6).corrupt(data) != FaultInjector(spec, seed=5).corrupt(data)
    assert 0.015 < first.counts["drop"] / len(data) < 0.025
    assert 0.007 < first.counts["flip"] / len(data) < 0.013
    assert 0.007 < first.counts["garbage"] / len(data) < 0.013
    assert FaultInjector(FaultSpec(), seed=0).corrupt(data) == data


def test_recorder_pairs_frames_with_their_truth() -> None:
    robot = SimulatedRobot(experiment_world(seed=0))
    out = io.StringIO()
    recorder = Recorder(out)
    robot.receive(encode_frame(HelloRequest(), 0) + encode_frame(Wheels(left=64, right=64), 1), t=0.0)
    for step in range(1, 9):
        t = step * 0.05
        recorder.tap(robot.advance(t), robot.truths(), t, behind_ms=7 * step)
    lines = [json.loads(line) for line in out.getvalue().splitlines()]
    assert [line["t"] for line in lines] == pytest.approx([0.05 * k for k in range(1, 9)])
    assert set(lines[0]) == {"t", "frame_seq", "heading_deg", "lights", "cmd_seq", "wheels", "watchdog", "behind_ms"}
    assert [line["behind_ms"] for line in lines] == [7 * step for step in range(1, 9)]
    assert [line["frame_seq"] for line in lines] == list(range(2, 10))  # after the two HELLOs
    assert lines[-1]["cmd_seq"] == 1
    assert lines[-1]["wheels"] == [pytest.approx(64 / 127)] * 2
    assert lines[-1]["lights"] == [False, False, False]
    assert not any(line["watchdog"] for line in lines)


def test_recorder_keeps_a_frame_handed_over_in_slices_far_apart() -> None:
    """A board that lags the front (a busy host) hands a frame over in pieces, seconds apart in the front's
    time; the robot's own bytes are never interrupted, so the frame is still recorded."""
    robot = SimulatedRobot(experiment_world(seed=0))
    out = io.StringIO()
    recorder = Recorder(out)
    data = robot.advance(0.1)
    truths = robot.truths()
    middle = len(data) // 2
    recorder.tap(data[:middle], truths, 0.1)
    recorder.tap(data[middle:], [], 5.0)
    assert [json.loads(line)["t"] for line in out.getvalue().splitlines()] == pytest.approx([0.05, 0.1])


def test_pty_end_reopens_under_a_new_name_and_keeps_the_link(tmp_path: Path) -> None:
    link = tmp_path / "robot"
    end = PtyEnd(link)
    try:
        assert end.url == str(link)
        assert os.readlink(link) == end.path
        port = SerialPort(str(link), timeout=0.05)
        end.write(b"\x00hi\x00")
        assert port.read() == b"\x00hi\x00"
        port.write(b"ok")
        assert end.read() == b"ok"
        old = end.path
        end.reopen()
        assert os.readlink(link) == end.path
        assert end.path != old or os.path.exists(end.path)
        port.close()
    finally:
        end.close()
    assert not link.exists()


@pytest.mark.parametrize(("host", "url"), [("127.0.0.1", "socket://127.0.0.1:"), ("::1", "socket://[::1]:")])
def test_tcp_end_serves_one_host_at_a_time(host: str, url: str) -> None:
    end = TcpEnd(host, 0)
    try:
        assert end.url == f"{url}{end.port}"
        end.write(b"nobody")  # no host: lost
        with socket.create_connection((host, end.port)) as client:
            client.sendall(b"abc")
            data = b""
            for _ in range(200):
                data += end.read()
                if data:
                    break
            assert data == b"abc"
            end.write(b"xyz")
            assert client.recv(10) == b"xyz"
            end.reopen()
            assert client.recv(10) == b""
        port = SerialPort(end.url, timeout=0.05)  # the URL is one the host opens
        try:
            for _ in range(200):
                end.read()  # (takes the host's connection)
                end.write(b"hi")
                if port.read():
                    break
            else:
                raise AssertionError(f"nothing came through {end.url}")
        finally:
            port.close()
    finally:
        end.close()


def test_tcp_address_is_loopback_only() -> None:
    assert parse_tcp_address("localhost:5555") == ("localhost", 5555)
    with pytest.raises(ValueError, match="loopback only"):
        parse_tcp_address("0.0.0.0:5555")
    with pytest.raises(ValueError, match="expected HOST:PORT"):
        parse_tcp_address("127.0.0.1")


def test_pty_link_never_replaces_a_file_that_is_not_a_link(tmp_path: Path) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("the lab's notes")
    with pytest.raises(FileExistsError, match="not a symbolic link"):
        PtyEnd(notes)
    assert notes.read_text() == "the lab's notes" and not notes.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    stale = tmp_path / "robot"
    stale.symlink_to(tmp_path / "gone")  # left by an emulator that was killed: replaced
    end = PtyEnd(stale)
    try:
        assert os.readlink(stale) == end.path
    finally:
        end.close()


class IdleRobot:
    """A backend that never sends (what the disconnect schedule needs)."""

    def receive(self, data: bytes, t: float) -> None:
        pass

    def advance(self, t: float) -> bytes:
        return b""

    def truths(self) -> list[Truth]:
        return []


class CountingEnd:
    """An end of the line that counts its reopenings; a pipe to wait on."""

    url = "counting://"

    def __init__(self) -> None:
        self.reopened = 0
        self._read, self.writer = os.pipe()
        os.set_blocking(self._read, False)

    def fileno(self) -> int:
        return self._read

    def read(self) -> bytes:
        try:
            return os.read(self._read, 4096)
        except BlockingIOError:
            return b""

    def write(self, data: bytes) -> None:
        pass

    def reopen(self) -> None:
        self.reopened += 1

    def close(self) -> None:
        os.close(self._read)
        os.close(self.writer)


def run_wall_clock(emulator: Emulator, now: list[float], until: float, step: float = 0.005) -> None:
    """Turn the loop of ``emulator`` every ``step`` s of a fake wall clock ``now`` up to ``until``."""
    while now[0] < until - 1e-9:
        now[0] = min(until, now[0] + step)
        emulator.turn()


def test_disconnects_keep_their_period_in_robot_time_and_a_stall_slips_robot_time() -> None:
    now = [0.0]
    end = CountingEnd()
    try:
        emulator = Emulator(IdleRobot(), end, faults=FaultSpec(disconnect=1.0), clock=lambda: now[0])
        run_wall_clock(emulator, now, 1.5)
        assert end.reopened == 1  # at 1 s
        assert emulator.t == pytest.approx(1.5) and emulator.behind_s == 0.0
        now[0] = 6.2  # the emulator was held up (a loaded machine, SIGSTOP) for 4.7 s
        for _ in range(5):
            emulator.turn()
            now[0] += 0.001
        # a stopped robot's clock stopped with it: robot time goes on from where it was, not in a burst
        assert emulator.t < 1.6 and emulator.behind_s == pytest.approx(4.7, abs=0.06) and emulator.slips == 1
        assert end.reopened == 1
        run_wall_clock(emulator, now, 6.2 + 0.5)  # robot time 2 s: the next period of the schedule
        assert (end.reopened, emulator.disconnects) == (2, 2)
    finally:
        end.close()


class SlowRobot(IdleRobot):
    """A backend whose work takes ``cost`` wall seconds per robot second (on the fake clock ``now``)."""

    def __init__(self, now: list[float], cost: float) -> None:
        self.now, self.cost, self.t = now, cost, 0.0
        self.received: list[tuple[float, bytes]] = []

    def receive(self, data: bytes, t: float) -> None:
        self.received.append((t, data))

    def advance(self, t: float) -> bytes:
        self.now[0] += (t - self.t) * self.cost
        self.t = t
        return b""


def test_a_robot_that_cannot_keep_up_slips_and_says_so_and_gets_host_bytes_at_its_own_time() -> None:
    now, said = [0.0], []
    end = CountingEnd()
    try:
        robot = SlowRobot(now, cost=2.0)  # half real time
        emulator = Emulator(robot, end, clock=lambda: now[0], warn=said.append)
        run_wall_clock(emulator, now, 4.0, step=0.0005)
        assert emulator.t == pytest.approx(2.0, abs=0.1)  # it ran at half the wall clock's pace
        assert emulator.behind_s == pytest.approx(2.0, abs=0.1)
        assert emulator.robot_time() - emulator.t <= MAX_LAG_S + 1e-9  # never further behind than that
        assert len(said) == 1 and "fell behind the wall clock" in said[0]
        os.write(end.writer, b"\x00host\x00")
        at = emulator.t
        emulator.turn()
        assert robot.received == [(at, b"\x00host\x00")]  # at the robot's time when they arrived, not the wall's
    finally:
        end.close()
