"""End to end: ``neotaxis emulate --hc11``, the firmware on the emulated board behind a real pty, driven by
a SerialRobot at real speed (the board runs about one to two times faster than the chip)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import ENV, ROOT, emulator, stop_process
from test_emulator_process import assert_evenly_spaced, read_frames, records

from bridge.firmware import IMAGE
from bridge.hc11.srecord import load_srecords
from bridge.serial_robot import SerialRobot


def test_firmware_behind_a_pty_turns_the_simulated_robot(tmp_path: Path) -> None:
    link, record, report = tmp_path / "robot", tmp_path / "truth.jsonl", tmp_path / "report.json"
    with emulator(
        tmp_path, "--hc11", "--pty", "--link", str(link), "--record", str(record), "--report", str(report)
    ) as (url, process):
        with SerialRobot(url) as robot:
            assert (robot.batch_size, robot.sensors) == (1, 4)
            stamps = read_frames(robot, 30, wheels=(-0.5, 0.5))
            counters = robot.counters()
        time.sleep(0.2)  # the STOP sent by close() reaches the robot
        assert stop_process(process) == 0
    assert_evenly_spaced(stamps[1:])
    assert counters["crc_errors"] == counters["framing_errors"] == counters["seq_gaps"] == 0
    truth = {round(r["t"], 3): r for r in records(record)}
    assert all(round(t, 3) in truth for t in stamps)
    headings = [truth[round(t, 3)]["heading_deg"] for t in stamps]
    turned = (headings[25] - headings[5]) % 360  # 1 s at (-0.5, 0.5): about 96 degrees counter-clockwise
    assert 80 < turned < 110
    stderr = (tmp_path / "emulator.stderr").read_text()
    line = re.search(r"firmware sha256=([0-9a-f]{64}) instructions=(\d+) cycles=(\d+) headroom=", stderr)
    assert line is not None, stderr
    assert line.group(1) == load_srecords(IMAGE).sha256()
    assert int(line.group(2)) > 0 and int(line.group(3)) > 2_000_000 * 1.5
    firmware = json.loads(report.read_text())["firmware"]  # the same, as data
    assert (firmware["sha256"], firmware["instructions"], firmware["cycles"]) == (
        line.group(1),
        int(line.group(2)),
        int(line.group(3)),
    )
    assert firmware["headroom"] > 0


def test_hc11_refuses_another_baud_rate() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "bridge", "emulate", "--hc11", "--baud", "19200"],
        check=False,
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=ENV,
        timeout=60,
    )
    assert done.returncode == 2 and "9600" in done.stderr


def test_demo_needs_the_report_of_the_emulator(tmp_path: Path) -> None:
    from bridge.demo import emulator_report

    errors = tmp_path / "emulator.stderr"
    errors.write_text("neotaxis emulate: faults injected {}\n")
    with pytest.raises(RuntimeError, match="wrote no report .*: neotaxis emulate: faults injected"):
        emulator_report(tmp_path / "report.json", errors)
