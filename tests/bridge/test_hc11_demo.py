"""``neotaxis demo --hc11``: the daemon drives the 68HC11 firmware on the emulated board through Experiment 1.

The real thing end to end: the emulator process runs the committed firmware image on the instruction-level
board behind a real pseudo-terminal, the daemon's loop drives it through the serial path, and the stages are
scored from the emulator's recorded true heading. The board is held to half the chip's speed (``--throttle 0.5``),
so that it falls behind the wall clock the whole run, as a slow board on a busy machine does: it must still lose
no byte and show all four turns. About 90 s of wall time (43 s of robot time at half speed).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from processes import ENV

from bridge.firmware import IMAGE
from bridge.hc11.srecord import load_srecords
from bridge.telemetry import read_records


def test_demo_with_the_firmware_in_the_loop_shows_experiment_1(tmp_path: Path) -> None:
    log = tmp_path / "run.jsonl"
    process = subprocess.run(
        [sys.executable, "-m", "bridge", "demo", "--hc11", "--throttle", "0.5", "--json", "--seed", "0", "--log", str(log)],
        check=False,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=ENV,
        timeout=420,
    )
    assert process.returncode == 0, process.stderr
    stages = json.loads(process.stdout)
    assert [(s["stage"], s["expected"]) for s in stages] == [(1, "turn"), (2, "turn"), (3, "turn"), (4, "turn")]
    assert [s["observed"] for s in stages] == ["turn"] * 4, process.stderr
    assert all(150 <= s["frames_received"] <= 200 for s in stages), stages
    line = re.search(r"firmware sha256=([0-9a-f]{64}) instructions=(\d+) cycles=(\d+)", process.stderr)
    assert line is not None, process.stderr
    assert line.group(1) == load_srecords(IMAGE).sha256()
    assert int(line.group(3)) > int(line.group(2)) > 0
    behind = re.search(r"ran ([0-9.]+) s of robot time, behind the wall clock ([0-9.]+) s in (\d+) slips", process.stderr)
    assert behind is not None, process.stderr
    assert float(behind.group(1)) > 43 and float(behind.group(2)) > 20  # at most half speed: 21.5 s behind or more
    counters = [r for r in read_records(log) if r["type"] == "counters"][-1]
    lost = ("crc_errors", "framing_errors", "oversize", "unknown_type", "seq_gaps", "robot_rx_errors", "robot_overruns")
    assert {key: counters[key] for key in lost} == dict.fromkeys(lost, 0)  # not a byte lost either way
