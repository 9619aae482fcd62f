"""Reliability: the robot's link watchdog, measured. A host that dies leaves the motors running for
``watchdog_ms`` and not a millisecond more (docs/protocol.md, *The link watchdog*).

Measured three ways: the Python robot in process over many command arrival times (the trip instant read off
the simulated heading, in a world without wheel noise: a turn at a known rate stops when the watchdog
trips); the 68HC11 firmware on the emulated board (the trip read off its motor pins); and a host process
killed mid-turn beside ``neotaxis emulate``, the trip read off the emulator's record.
"""

from __future__ import annotations

import math
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import ENV, ROOT, emulator, first_line, stop_process
from test_emulator_process import records

from bridge.emulator.simulated import SimulatedRobot, experiment_world
from bridge.hc11.robot import Hc11Robot
from bridge.protocol import DEFAULT_WATCHDOG_MS, Wheels, encode_frame, wire_time
from bridge.protocol.robot_link import RobotLink

WATCHDOG_S = DEFAULT_WATCHDOG_MS / 1000
FRAME = encode_frame(Wheels(left=-127, right=127), seq=3)


def noiseless_robot() -> SimulatedRobot:
    return SimulatedRobot(experiment_world(seed=0, overrides=["world.wheel_noise=0"]))


def test_the_python_robot_trips_within_a_millisecond_of_watchdog_ms_after_the_last_command() -> None:
    rng = random.Random(7)
    latencies = []
    for _ in range(30):
        robot = noiseless_robot()
        sent = 1.0 + rng.random() * 0.2
        robot.advance(sent)
        robot.receive(FRAME, sent)
        arrived = sent + wire_time(len(FRAME), 9600)  # the stop bit of the frame's last byte
        robot.advance(sent + 0.6)
        headings = [math.radians(t.heading_deg) for t in robot.truths()]
        turned = math.remainder(headings[-1] - headings[0], 2 * math.pi) % (2 * math.pi)
        turning_s = turned / robot.world.drive.nominal_turn_rate  # the wheels ran at full turn this long
        latencies.append(turning_s)
        assert robot.link.watchdog_trips == 2  # at 0.5 s (no command since power-on), and this one
        fed_ms = math.floor(arrived * 1000 + 1e-6)  # the robot's millisecond the command arrived in
        assert arrived + turning_s == pytest.approx(fed_ms / 1000 + WATCHDOG_S, abs=1e-9)  # tripped at fed_ms + 500
    early = [round((WATCHDOG_S - s) * 1000, 3) for s in latencies]
    # in (watchdog_ms - 1, watchdog_ms] after the last byte (to the robot's clock: its millisecond is floored)
    assert all(-1e-6 <= ms < 1.0 for ms in early), early
    assert max(early) - min(early) > 0.5  # ... spread over the millisecond: not quantised to the sample period


def test_the_watchdog_trips_at_its_own_instant_between_samples() -> None:
    link = RobotLink(sensors=4)
    link.receive(FRAME, now_ms=1234)
    assert link.watchdog_due_ms == 1734 and link.next_sample_ms == 50
    link.tick(1733)
    assert link.wheels == (-127, 127) and not link.watchdog_tripped
    link.tick(1734)
    assert link.wheels == (0, 0) and link.watchdog_tripped and link.watchdog_due_ms is None


def test_the_firmware_trips_within_a_millisecond_of_watchdog_ms_after_the_last_command() -> None:
    robot = Hc11Robot()
    step = 0.0001  # look at the motor pins every 0.1 ms of emulated time
    spans = []
    for sent in (1.0, 2.0004, 3.0007):
        robot.run_until(sent)
        robot.receive(FRAME)
        on = off = None
        t = sent
        while off is None and t < sent + 0.6:
            t += step
            robot.run_until(t)
            wheels = robot.wheels()
            if on is None and wheels != (0.0, 0.0):
                on = t
            elif on is not None and wheels == (0.0, 0.0):
                off = t
        assert on is not None and off is not None, (on, off)
        spans.append(off - on)
    # from the command applied (its last byte in and handled) to the motors stopped: watchdog_ms, within 1 ms
    assert all(abs(span - WATCHDOG_S) <= 0.001 + step for span in spans), spans


HOST = """
import sys, time
from bridge.protocol import HostLink, Wheels
from bridge.protocol.host_link import Sample
from bridge.serial_port import SerialPort
port, link = SerialPort(sys.argv[1], timeout=0.01), HostLink()
link.connect(time.monotonic())
samples = 0
while True:
    port.write(link.data_to_send())
    for event in link.receive(port.read(), time.monotonic()):
        if isinstance(event, Sample):
            samples += 1
            link.send(Wheels(left=-60, right=60))  # as the daemon: one command per frame
            if samples == 30:
                print("turning", flush=True)
"""


def test_host_killed_mid_turn_the_python_robot_stops_watchdog_ms_after_the_last_command(tmp_path: Path) -> None:
    scenario, record = tmp_path / "steady.toml", tmp_path / "truth.jsonl"
    scenario.write_text(
        (ROOT / "sims" / "scenarios" / "table1.toml").read_text().replace("wheel_noise = 0.02", "wheel_noise = 0.0")
    )
    with emulator(tmp_path, "--speed", "2", "--scenario", str(scenario), "--record", str(record)) as (url, _):
        host = subprocess.Popen([sys.executable, "-c", HOST, url], stdout=subprocess.PIPE, text=True, cwd=ROOT, env=ENV)
        try:
            assert first_line(host, "the host") == "turning"
            host.send_signal(signal.SIGKILL)
            host.wait(10)
            deadline = time.monotonic() + 30
            while not any(r["watchdog"] for r in records(record)[30:]) or len(records(record)) < 60:
                assert time.monotonic() < deadline, "no watchdog trip in the record"
                time.sleep(0.1)
        finally:
            stop_process(host)
    rows = records(record)
    rate = math.degrees(2 * 0.2 / 0.12) * 60 / 127  # degrees a second at (-60, 60): the scenario's drive
    stopped = next(k for k, r in enumerate(rows) if k > 30 and r["wheels"] == [0.0, 0.0])
    before, after = rows[stopped - 1], rows[stopped]
    assert after["watchdog"]
    # the trip instant, from the heading the robot turned past its last sample before the trip
    tripped = before["t"] + ((after["heading_deg"] - before["heading_deg"]) % 360) / rate
    last = rows[-1]["cmd_seq"]
    applied = next(r for r in rows if r["cmd_seq"] == last)  # the first sample after the last command arrived
    previous = rows[rows.index(applied) - 1]  # ... which arrived after this one
    assert previous["t"] - 0.001 < tripped - WATCHDOG_S <= applied["t"] + 1e-6
    assert 1e-4 < tripped - before["t"] < 0.05 - 1e-4  # between two samples: on the watchdog's own timer
    assert all(r["wheels"] == [0.0, 0.0] and r["watchdog"] for r in rows[stopped:])
