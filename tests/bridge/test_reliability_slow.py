"""Reliability: a robot slower than the wall clock loses nothing and says so (docs/protocol.md, *The emulated
robots' line*).

The emulated robot is slowed on purpose (``neotaxis emulate --throttle N``: at most N robot seconds per wall second
of its work) below the ``--speed`` asked for, so it falls behind the wall clock the whole time, as on a busy
machine: every frame still comes, 50 ms of robot time after the one before, no byte is lost either way, the
commands still turn the robot, and the record and stderr say how far it fell behind.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
import torch
from processes import emulator, stop_process
from test_emulator_process import records

from bridge.serial_robot import SerialRobot

LOST = ("crc_errors", "framing_errors", "oversize", "unknown_type", "seq_gaps", "robot_rx_errors", "robot_overruns")


@pytest.mark.parametrize(("backend", "speed", "throttle"), [("python", "4", "1"), ("hc11", "1", "0.5")])
def test_a_robot_that_falls_behind_the_wall_clock_loses_no_byte_and_says_so(
    tmp_path: Path, backend: str, speed: str, throttle: str
) -> None:
    record = tmp_path / "truth.jsonl"
    flags = ["--hc11"] if backend == "hc11" else []
    with emulator(tmp_path, *flags, "--speed", speed, "--throttle", throttle, "--record", str(record)) as (
        url,
        process,
    ):
        with SerialRobot(url, read_timeout_s=0.01) as robot:
            stamps = []
            for _ in range(40):
                frame = robot.read(timeout_s=10.0)
                stamps.append(frame.sample.robot_ms)
                robot.drive(torch.tensor([[-0.5, 0.5]]))
            counters = robot.counters()
        assert stop_process(process) == 0
    stderr = (tmp_path / "emulator.stderr").read_text()
    assert [b - a for a, b in itertools.pairwise(stamps)] == [50] * 39  # every frame, on the robot's timer
    assert {key: counters[key] for key in LOST} == dict.fromkeys(LOST, 0), counters
    assert counters["watchdog_trips"] == 0  # every command came in time, in the robot's time
    rows = records(record)
    by_ms = {round(r["t"] * 1000): r for r in rows}
    turned = (by_ms[stamps[-1]]["heading_deg"] - by_ms[stamps[19]]["heading_deg"]) % 360
    assert 80 < turned < 110  # 20 frames (1 s) at (-0.5, 0.5): about 96 degrees, as at full speed
    behind = [r["behind_ms"] for r in rows]
    assert behind == sorted(behind) and behind[-1] > 1000  # it fell behind, and kept falling
    assert stderr.count("the robot fell behind the wall clock") == 1
    assert "robot time runs slower; bytes keep their baud rate in robot time" in stderr
    assert "behind the wall clock" in stderr.splitlines()[-1 if backend == "python" else -2]
