"""End to end: ``neotaxis emulate --hc11 --onboard``, the onboard image deciding on the emulated board with
no host attached: it turns the simulated robot towards the light that comes on at its left;
``neotaxis demo --hc11 --onboard``, Experiment 1 on the chip, one seed with short stages; and the flags of
``emulate`` and ``demo`` for it."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import ENV, ROOT, emulator, stop_process

from bridge.cli import main
from bridge.firmware import ONBOARD_IMAGE
from bridge.hc11.srecord import load_srecords


def test_the_onboard_chip_turns_the_robot_by_itself(tmp_path: Path) -> None:
    record = tmp_path / "truth.jsonl"
    args = ("--hc11", "--onboard", "--network", "kmeans", "--pty", "--record", str(record))
    with emulator(tmp_path, *args, "--set", "timing.lead_in=1.6") as (_, process):
        deadline = time.monotonic() + 90  # robot time may run at half the wall clock's on a busy machine
        rows: list[dict[str, object]] = []
        while time.monotonic() < deadline:
            time.sleep(0.5)
            rows = [json.loads(line) for line in record.read_text().splitlines() if line.endswith("}")]
            if rows and float(rows[-1]["t"]) > 3.5:  # type: ignore[arg-type]
                break
        assert stop_process(process) == 0
    lit = [r for r in rows if r["lights"] == [True, False, False]]
    assert lit and float(rows[-1]["t"]) > 3.5  # type: ignore[arg-type]
    heading = float(rows[-1]["heading_deg"])  # type: ignore[arg-type]
    assert 75 < heading < 100  # the light is at 90 degrees: one counter-clockwise turn of 471 ms
    assert all(r["wheels"] == [0.0, 0.0] for r in rows if float(r["t"]) < 1.6)  # type: ignore[arg-type]
    stderr = (tmp_path / "emulator.stderr").read_text()
    assert f"firmware sha256={load_srecords(ONBOARD_IMAGE).sha256()}" in stderr


def test_the_onboard_demo_scores_experiment_1_from_the_chips_own_turns() -> None:
    """Short stages (5 s) at up to 4 times real time: a busy machine only makes the run take longer (the
    record is the chip's time), and every sample of every stage is in it."""
    stages = ["--set", "timing.stage=5.0", "--set", "timing.lead_in=2.0", "--set", "timing.window=3.0"]
    command = [sys.executable, "-m", "bridge", "demo", "--hc11", "--onboard", "--seed", "0", "--speed", "4"]
    done = subprocess.run(
        [*command, *stages, "--json"], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=900, check=False
    )
    assert done.returncode == 0, done.stderr
    results = json.loads(done.stdout)
    assert [r["stage"] for r in results] == [1, 2, 3, 4]
    assert [r["frames_received"] for r in results] == [100] * 4  # 5 s of 50 ms samples each, none lost
    first = results[0]
    assert first["observed"] == "turn" and 80 < first["heading_change_deg"] < 95  # the left light, at 90 degrees
    assert f"firmware sha256={load_srecords(ONBOARD_IMAGE).sha256()}" in done.stderr
    assert "the onboard chip decides (som, forgetting on)" in done.stderr  # the SOM unless a network is given


def test_onboard_flags_are_checked_before_anything_starts(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--onboard"]) == 2
    assert "--onboard runs on the emulated 68HC11: it goes with --hc11" in capsys.readouterr().err
    assert main(["demo", "--hc11", "--onboard", "--network", "gwr"]) == 2
    out = capsys.readouterr()
    assert "--onboard runs som, kmeans or tkm, got network 'gwr'" in out.err and "starting" not in out.err
    assert main(["demo", "--network", "onboard-som"]) == 2  # the chip's network runs on the chip only
    assert "network 'onboard-som' runs on the chip: --hc11 --onboard --network som" in capsys.readouterr().err
    assert main(["emulate", "--onboard"]) == 2
    assert "--onboard runs on the emulated 68HC11: it goes with --hc11" in capsys.readouterr().err
