"""Reliability: unplugs, resets and line cuts on every path, with real processes over real pseudo-terminals and
loopback TCP.

* A robot replaced while the port was gone (the emulator stopped and a new one started on the same ``--link``
  path or TCP port: a robot that reset while unplugged) is seen as a reset, once, and robot time goes on from
  where it was; the Python robot and the 68HC11 firmware, over a pty and over TCP.
* An unplug of the same robot (the emulator's end closed and reopened) is a reconnect and no reset.
* A cut between the daemon's read and its write never blocks it: the write returns at once, the reads return
  at their timeout, and the daemon's counters keep their period through the outage; a robot that stops
  reading (SIGSTOP) costs bounded writes, not a hang.
"""

from __future__ import annotations

import io
import itertools
import json
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import torch
from processes import emulator, unplug
from test_daemon import daemon, lines, wait_for

from bridge.cli import main
from bridge.daemon import WAIT_S, Daemon, build_agent
from bridge.protocol.host_link import RobotReset
from bridge.serial_port import Backoff
from bridge.serial_robot import Reconnect, SerialFrame, SerialRobot
from bridge.telemetry import TelemetryLog
from sims.settings import Settings

STILL = torch.zeros(1, 2)


@contextmanager
def robot_at(url: str) -> Iterator[SerialRobot]:
    robot = SerialRobot(url, read_timeout_s=0.01, backoff=Backoff(initial_s=0.05, max_s=0.2))
    try:
        yield robot
    finally:
        robot.close()


def frames(robot: SerialRobot, count: int, timeout_s: float = 20.0) -> list[SerialFrame]:
    """The next ``count`` frames, a command after each (as the daemon); reads that time out while the port is
    gone are waited through, up to ``timeout_s`` in all."""
    got: list[SerialFrame] = []
    deadline = time.monotonic() + timeout_s
    while len(got) < count:
        assert time.monotonic() < deadline, f"{len(got)} of {count} frames within {timeout_s} s"
        try:
            got.append(robot.read(timeout_s=0.25))
        except TimeoutError:
            continue
        robot.drive(STILL)
    return got


def place(kind: str, tmp_path: Path) -> list[str]:
    """Where the emulator serves: a pty behind a ``--link`` path, or a loopback TCP port."""
    return ["--pty", "--link", str(tmp_path / "robot")] if kind == "pty" else ["--tcp", "127.0.0.1:0"]


@pytest.mark.parametrize("backend", ["python", "hc11"])
@pytest.mark.parametrize("kind", ["pty", "tcp"])
def test_a_robot_that_resets_while_unplugged_is_seen_and_robot_time_goes_on(
    tmp_path: Path, kind: str, backend: str
) -> None:
    # every 1.5 s of robot time the line is cut and the robot reset meanwhile: its power-on HELLO goes to a
    # line nobody has open (flushed from the new pty when the host opens it; sent before the host connects, on TCP)
    flags = ["--hc11"] if backend == "hc11" else ["--speed", "2"]
    faults = ["--faults", "disconnect=1.5,reset=1.5"]
    with emulator(tmp_path, *place(kind, tmp_path), *flags, *faults) as (url, _), robot_at(url) as robot:
        got = frames(robot, 80)
        counters, events = robot.counters(), robot.pop_events()
    assert counters["robot_resets"] >= 2 and counters["robot_resets"] == counters["reconnects"], counters
    assert len([e for e in events if isinstance(e, RobotReset)]) == counters["robot_resets"]
    stamps = [f.sample.robot_ms for f in got]
    steps = [b - a for a, b in itertools.pairwise(stamps)]
    assert min(steps) > 0  # monotonic across every reset
    # across a reset, time goes on by the new robot's own time since its power-on: never a wrap's worth
    assert max(steps) < 2_000, steps
    assert counters["duplicates"] == counters["out_of_order"] == 0


@pytest.mark.parametrize("kind", ["pty", "tcp"])
def test_an_unplug_of_the_same_robot_is_a_reconnect_and_no_reset(tmp_path: Path, kind: str) -> None:
    where = place(kind, tmp_path)
    with emulator(tmp_path, *where, "--speed", "8", "--faults", "disconnect=3") as (url, _), robot_at(url) as robot:
        got = frames(robot, 150)
        counters = robot.counters()
        reconnects = [e for e in robot.pop_events() if isinstance(e, Reconnect)]
    stamps = [f.sample.robot_ms for f in got]
    assert counters["reconnects"] >= 1 and len(reconnects) == counters["reconnects"]
    assert counters["robot_resets"] == 0, counters  # the same robot: its flag says it did not reset
    assert all(b > a for a, b in itertools.pairwise(stamps))
    assert max(b - a for a, b in itertools.pairwise(stamps)) < 5_000  # no jump: time went on with the robot's


def test_the_daemon_through_a_cut_between_its_read_and_its_write_and_a_reset_while_unplugged(tmp_path: Path) -> None:
    """The daemon's loop in process; the emulator is killed just after a frame was read (the command then has no
    line), stays away 3 s, and a new one comes at the same path."""
    link = tmp_path / "robot"
    out = io.StringIO()
    cycles: list[tuple[float, float]] = []  # (start, duration) of every cycle during the outage
    with emulator(tmp_path, "--pty", "--link", str(link), "--speed", "2") as (url, process):
        robot = SerialRobot(url, read_timeout_s=0.01, reconnect_timeout_s=60.0, backoff=Backoff(0.05, 0.2))
        agent = build_agent(Settings(), robot.sensors, robot.sensor_bearings)
        origin = time.monotonic()
        daemon = Daemon(robot, agent, TelemetryLog(out, clock=lambda: time.monotonic() - origin))  # host_s: since origin
        daemon.run(steps=20)
        read = robot.read

        def read_then_cut(timeout_s: float | None = None) -> SerialFrame:
            frame = read(timeout_s)
            unplug(process, link)  # between the read and the write
            return frame

        robot.read = read_then_cut  # type: ignore[method-assign]
        began = time.monotonic()
        daemon.cycle()
        assert time.monotonic() - began < 1.0  # the command found no line, and did not wait for one
        robot.read = read  # type: ignore[method-assign]
    try:
        outage_ends = time.monotonic() + 3.0
        while time.monotonic() < outage_ends:
            start = time.monotonic()
            assert daemon.cycle() is None
            cycles.append((start - origin, time.monotonic() - start))
        with emulator(tmp_path, "--pty", "--link", str(link), "--speed", "2"):
            daemon.run(steps=daemon.frames_handled + 20)
    finally:
        daemon.close()
    assert max(duration for _, duration in cycles) < WAIT_S + 0.5  # every wait ends on time through the outage
    records = [json.loads(line) for line in out.getvalue().splitlines()]
    counters = [r for r in records if r["type"] == "counters"]
    during = [r["host_s"] for r in counters if cycles[0][0] <= r["host_s"] <= cycles[-1][0] + cycles[-1][1]]
    assert len(during) >= 2 and all(b - a <= 1.6 for a, b in itertools.pairwise(during))  # at least once a second
    final = counters[-1]
    # the failed write's outage (and, on a busy machine, one more if the new robot took a second to speak)
    assert final["robot_resets"] == 1 and final["reconnects"] >= 1
    assert [r["event"] for r in records if r["type"] == "link"].count("robot_reset") == 1
    stamps = [r["robot_ms"] for r in records if r["type"] == "frame"]
    assert len(stamps) == 41 and all(b > a for a, b in itertools.pairwise(stamps))


def test_a_robot_that_stops_reading_costs_bounded_writes_and_comes_back(tmp_path: Path) -> None:
    with emulator(tmp_path, "--pty", "--speed", "2") as (url, process), robot_at(url) as robot:
        frames(robot, 5)
        process.send_signal(signal.SIGSTOP)  # frozen: nothing reads the host's bytes, nothing is sent
        try:
            drives = 0
            while robot.counters()["write_timeouts"] == 0:  # until the pty's buffer (some 20 KB) is full
                assert drives < 20_000, "the pty's buffer never filled"
                robot.drive(STILL)
                drives += 1
            waits = []
            for _ in range(10):
                began = time.monotonic()
                robot.drive(STILL)
                waits.append(time.monotonic() - began)
            with pytest.raises(TimeoutError):
                for _ in range(8):
                    robot.read(timeout_s=0.25)  # the frames already in the port's buffer, then nothing
        finally:
            process.send_signal(signal.SIGCONT)
        assert max(waits) < 0.5, waits  # each gave up at the port's timeout (10 ms), with scheduling slack
        assert robot.counters()["write_timeouts"] >= 10
        frames(robot, 10)  # and it goes on once the robot runs again


@pytest.mark.parametrize(
    ("port", "says"),
    [
        ("{tmp}", "a folder, not a serial port"),
        ("{tmp}/notes.txt", "a file, not a serial port"),
        ("/dev/null", "a device that is not a terminal"),
        ("socket://:", "expected socket://HOST:PORT with a port number from 1 to 65535"),
        ("socket://localhost", "expected socket://HOST:PORT"),
        ("socket://127.0.0.1:99999", "expected socket://HOST:PORT"),
        ("rfc2217://:", "expected rfc2217://HOST:PORT"),
        ("nonsense://x", "unknown kind of port 'nonsense://'; known: socket://, rfc2217://, loop://"),
    ],
)
def test_a_port_that_can_never_be_a_serial_port_is_refused_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], port: str, says: str
) -> None:
    (tmp_path / "notes.txt").write_text("not a robot")
    port = port.format(tmp=tmp_path)
    began = time.monotonic()
    assert main(["run", "--port", port, "--steps", "1"]) == 2  # a bad setting, not a robot out of reach
    assert time.monotonic() - began < 5.0  # at once: not the 10 s of retries a port that may come back gets
    err = capsys.readouterr().err
    assert err == f"neotaxis run: port {port!r}: {says}" + err.split(says, 1)[1] and err.count("\n") == 1, err
    for internal in ("Traceback", "<=", "NoneType", "debug|info", "[Errno"):
        assert internal not in err


def test_a_port_that_is_not_there_yet_is_waited_for_and_then_named_in_words(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "quick.toml"
    config.write_text("[link]\nopen_timeout_s = 0.3\n")
    for port, says in [(str(tmp_path / "ttyUSB9"), "No such file or directory"), ("socket://127.0.0.1:1", "refused")]:
        assert main(["run", "--port", port, "--config", str(config)]) == 1  # may come: tried, then given up
        err = capsys.readouterr().err
        assert f"cannot open {port} at 9600 baud: " in err and says in err and "[Errno" not in err, err


def test_sigterm_while_the_robot_is_unplugged_stops_the_daemon_at_once_with_its_last_words(tmp_path: Path) -> None:
    link, log, checkpoint = tmp_path / "robot", tmp_path / "run.jsonl", tmp_path / "state.pt"
    with (
        emulator(tmp_path, "--pty", "--link", str(link), "--speed", "2") as (url, robot_process),
        daemon(tmp_path, "--port", url, "--log", str(log), "--checkpoint", str(checkpoint)) as process,
    ):
        wait_for(lambda: len(lines(log, "frame")) >= 20, "20 frames")
        unplug(robot_process, link)  # for good
        wait_for(lambda: any(r["event"] == "reconnect" for r in lines(log, "link")), "the outage to be seen")
        time.sleep(1.5)  # well into the outage: the daemon is reopening the port
        process.send_signal(signal.SIGTERM)
        began = time.monotonic()
        assert process.wait(20) == 0
        assert time.monotonic() - began < 5.0
    records = lines(log)
    assert records[-1]["type"] == "counters" and records[-1]["reconnects"] == 1
    assert records[-1]["checkpoints_written"] >= 1 and checkpoint.exists()
    assert len([r for r in records if r["type"] == "counters"]) >= 3  # at least once a second, outage included
