"""End to end: ``neotaxis emulate`` as a separate process, driven by a SerialRobot over a real pty or loopback TCP.

Every test starts its own emulator (and host) processes, bounds their time, and kills them in
``finally``. Robot time runs ``--speed`` times faster than the wall clock, except in the one
real-speed test.
"""

from __future__ import annotations

import itertools
import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import torch
from processes import ENV, ROOT, emulator, first_line, stop_process

from bridge.serial_robot import Reconnect, SerialRobot

PERIOD = 0.05


def records(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def read_frames(robot: SerialRobot, count: int, wheels: tuple[float, float] = (0.0, 0.0)) -> list[float]:
    """Read ``count`` frames, sending ``wheels`` after each (as the daemon does); their timestamps."""
    stamps = []
    for _ in range(count):
        frame = robot.read(timeout_s=10.0)
        assert frame.readings.shape == (1, robot.sensors)
        assert bool(((frame.readings >= 0) & (frame.readings <= 1)).all())
        stamps.append(float(frame.timestamp[0]))
        robot.drive(torch.tensor([wheels]))
    return stamps


def assert_evenly_spaced(stamps: list[float]) -> None:
    gaps = [round(b - a, 6) for a, b in itertools.pairwise(stamps)]
    assert set(gaps) == {PERIOD}, gaps


def test_pty_link_end_to_end_with_record(tmp_path: Path) -> None:
    link, record = tmp_path / "robot", tmp_path / "truth.jsonl"
    with emulator(tmp_path, "--pty", "--link", str(link), "--speed", "5", "--record", str(record)) as (
        url,
        process,
    ):
        assert url == str(link)
        with SerialRobot(url) as robot:
            assert (robot.batch_size, robot.sensors) == (1, 4)
            stamps = read_frames(robot, 40, wheels=(-0.5, 0.5))
            counters = robot.counters()
        time.sleep(0.2)  # the STOP sent by close() reaches the robot
        assert stop_process(process) == 0
    assert_evenly_spaced(stamps)
    assert counters["crc_errors"] == counters["framing_errors"] == counters["seq_gaps"] == 0
    truth = {round(r["t"], 3): r for r in records(record)}
    assert all(round(t, 3) in truth for t in stamps)
    headings = [truth[round(t, 3)]["heading_deg"] for t in stamps]
    turned = (headings[15] - headings[5]) % 360  # 0.5 s at (-0.5, 0.5): 48 degrees counter-clockwise
    assert 40 < turned < 56
    after = [r for r in records(record) if r["t"] > stamps[-1]]
    stopped = next(r for r in after if r["wheels"] == [0.0, 0.0])
    assert not stopped["watchdog"]  # stopped by the STOP of close(), before the watchdog


def test_loopback_tcp_end_to_end(tmp_path: Path) -> None:
    with emulator(tmp_path, "--tcp", "127.0.0.1:0", "--speed", "5") as (url, _):
        assert url.startswith("socket://127.0.0.1:")
        with SerialRobot(url) as robot:
            stamps = read_frames(robot, 30)
            assert robot.counters()["crc_errors"] == 0
    assert_evenly_spaced(stamps)


def test_real_speed(tmp_path: Path) -> None:
    with emulator(tmp_path, "--pty") as (url, _), SerialRobot(url) as robot:
        read_frames(robot, 2)
        start = time.monotonic()
        stamps = read_frames(robot, 20)
        elapsed = time.monotonic() - start
    assert_evenly_spaced(stamps)
    assert 0.5 < elapsed < 2.0  # 20 frames of a 20 Hz robot: about a second of wall time (a busy host lags)


def test_faults_raise_counters_and_no_damaged_frame_is_accepted(tmp_path: Path) -> None:
    record = tmp_path / "truth.jsonl"
    faults = "drop=0.02,flip=0.01,garbage=0.01"
    with (
        emulator(tmp_path, "--speed", "20", "--faults", faults, "--record", str(record)) as (url, _),
        SerialRobot(url) as robot,
    ):
        stamps = read_frames(robot, 250, wheels=(0.3, -0.3))
        counters = robot.counters()
    sent = {round(r["t"], 3) for r in records(record)}
    assert all(round(t, 3) in sent for t in stamps)  # every accepted timestamp is one the robot sent
    assert all(b > a for a, b in itertools.pairwise(stamps))
    assert all(round((t / PERIOD) % 1, 6) in (0, 1) for t in stamps)
    assert counters["crc_errors"] + counters["framing_errors"] > 10
    assert counters["seq_gaps"] > 10
    assert counters["robot_rx_errors"] > 0  # the robot saw damaged commands too
    assert len(sent) > len(stamps)


def test_unplug_and_reconnect_through_the_link(tmp_path: Path) -> None:
    link = tmp_path / "robot"
    with (
        emulator(tmp_path, "--link", str(link), "--speed", "10", "--faults", "disconnect=2") as (url, _),
        SerialRobot(url) as robot,
    ):
        stamps = read_frames(robot, 160)
        counters = robot.counters()
        reconnects = [e for e in robot.pop_events() if isinstance(e, Reconnect)]
    assert counters["reconnects"] >= 2
    assert len(reconnects) == counters["reconnects"]
    assert all(b > a for a, b in itertools.pairwise(stamps))
    assert stamps[-1] > 4.0  # frames kept coming after two disconnects (at 2 s and 4 s)


HOST = """
import sys, time
from bridge.protocol import HostLink, Wheels
from bridge.serial_port import SerialPort
port, link = SerialPort(sys.argv[1], timeout=0.01), HostLink()
link.connect(time.monotonic())
for n in range(10**9):
    port.write(link.data_to_send())
    link.receive(port.read(), time.monotonic())
    link.send(Wheels(left=76, right=76))
    if n == 50:
        print("driving", flush=True)
"""


def test_watchdog_stops_the_motors_when_the_host_is_killed(tmp_path: Path) -> None:
    record = tmp_path / "truth.jsonl"
    with emulator(tmp_path, "--speed", "5", "--record", str(record)) as (url, _):
        host = subprocess.Popen(
            [sys.executable, "-c", HOST, url], stdout=subprocess.PIPE, text=True, cwd=ROOT, env=ENV
        )
        try:
            assert first_line(host, "the host") == "driving"
            host.send_signal(signal.SIGKILL)
            host.wait(10)
            time.sleep(0.4)  # 2 s of robot time
        finally:
            stop_process(host)
    lines = records(record)
    final = lines[-1]["cmd_seq"]
    before = max(i for i, r in enumerate(lines) if r["cmd_seq"] != final)
    commanded = lines[before + 1]["t"]  # the first frame after the last command arrived
    tripped = next(r for r in lines if r["watchdog"] and r["t"] > commanded)
    assert 0.45 < tripped["t"] - commanded <= 0.55 + 1e-6  # within the 500 ms watchdog, at a sample
    assert all(r["wheels"] == [0.0, 0.0] and r["watchdog"] for r in lines if r["t"] >= tripped["t"])
    assert any(r["wheels"] == [pytest.approx(76 / 127)] * 2 for r in lines if r["t"] < tripped["t"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--faults", "drip=0.1"], "unknown fault 'drip'"),
        (["--tcp", "0.0.0.0:5555"], "loopback only"),
        (["--tcp", "127.0.0.1:0", "--link", "/tmp/x"], "--link goes with --pty"),
        (["--speed", "0"], "--speed: expected a positive finite number up to 32, got 0.0"),
        (["--speed", "inf"], "--speed: expected a positive finite number up to 32, got inf"),
        (["--speed", "1e6"], "--speed: expected a positive finite number up to 32, got 1000000.0"),
        (["--seed", str(2**63)], f"--seed: expected an integer from -2**63 to 2**63 - 1, got {2**63}"),
    ],
)
def test_bad_arguments_exit_2_with_a_message(args: list[str], message: str) -> None:
    done = emulate_to_the_end(*args)
    assert done.returncode == 2
    assert message in done.stderr
    assert done.stdout == ""


def emulate_to_the_end(*args: str) -> subprocess.CompletedProcess[str]:
    """``neotaxis emulate ARGS`` run to its end (within 60 s)."""
    return subprocess.run(
        [sys.executable, "-m", "bridge", "emulate", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=ENV,
        timeout=60,
        check=False,
    )


@pytest.mark.parametrize("flag", ["--tcp", "--link", "--record", "--scenario"])
def test_a_port_or_file_that_cannot_be_opened_exits_2_with_a_message(tmp_path: Path, flag: str) -> None:
    with socket.create_server(("127.0.0.1", 0)) as busy:
        value = {
            "--tcp": f"127.0.0.1:{busy.getsockname()[1]}",  # a port another program listens on
            "--link": str(tmp_path / "missing" / "robot"),
            "--record": str(tmp_path / "missing" / "truth.jsonl"),
            "--scenario": str(tmp_path),  # a folder
        }[flag]
        done = emulate_to_the_end(flag, value)
    assert (done.returncode, done.stdout) == (2, "")
    said = f"scenario file {value!r}: " if flag == "--scenario" else f"{flag} {value}: "
    assert f"neotaxis emulate: {said}" in done.stderr and "Traceback" not in done.stderr
    assert not list(tmp_path.iterdir())  # nothing left behind
