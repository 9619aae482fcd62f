"""``neotaxis demo``: the scoring of stages by hand, its settings and scenario checked first, and the JSON it prints (a real run)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from processes import ENV

from bridge.cli import main
from bridge.demo import off_the_grid, score, settled_headings
from sims.scenario import SCENARIOS, Stage


def stage(number: int, light: int, time: float, on: str = "turn", off: str = "turn") -> Stage:
    return Stage(number, f"stage {number}", light, "on", time, {"on": on, "off": off})


def test_score_by_hand() -> None:
    # lights at 90 and 180 degrees; frames every 100 ms from 0 to 2.9 s
    frames = [(ms, False, False) for ms in range(0, 3000, 100)]
    # a turn commanded at 0.5 s and stopped at 1.0 s; another commanded at 2.2 s, stopped at 2.6 s
    frames[5] = (500, True, False)
    frames[10] = (1000, False, True)
    frames[22] = (2200, True, False)
    frames[26] = (2600, False, True)
    headings = {ms: 0.0 for ms, _, _ in frames}
    headings.update({ms: 85.0 for ms in range(600, 2300, 100)})  # came to rest at 85 degrees
    headings.update({ms: 85.0 - 120.0 for ms in range(2300, 3000, 100)})  # then at -35 degrees
    stages = [stage(1, 0, 0.2), stage(2, 1, 1.5, on="none"), stage(3, 1, 2.0)]
    results = score(
        stages, [90.0, 180.0], frames, headings, forgetting=True, window=1.0, tolerance_deg=45.0, end_ms=3000
    )
    assert [(r.stage, r.expected, r.observed, r.heading_change_deg, r.frames_received) for r in results] == [
        (1, "turn", "turn", 85.0, 13),  # the turn at 0.5 s ends 5 degrees from light 0; frames 0.2 to 1.4 s
        (2, "none", "other", -120.0, 5),  # the turn at 2.2 s starts within 1 s of 1.5 s and ends 145 from light 1
        (3, "turn", "other", -120.0, 10),  # the same turn is stage 3's first too
    ]
    off = score(stages, [90.0, 180.0], frames, headings, forgetting=False, window=0.2, tolerance_deg=45.0, end_ms=3000)
    assert [r.observed for r in off] == ["none", "none", "none"]  # no turn starts within 0.2 s of an event
    assert [r.heading_change_deg for r in off] == [None, None, None]


def test_frames_missing_from_the_record_are_left_out_of_turns() -> None:
    frames = [(0, False, False), (100, True, False), (200, False, True), (300, False, False)]
    headings = {0: 0.0, 200: 90.0, 300: 90.0}  # the frame at 100 ms was never sent by the emulator
    results = score([stage(1, 0, 0.0)], [90.0], frames, headings, forgetting=True, window=1, tolerance_deg=45, end_ms=400)
    assert results[0].observed == "none" and results[0].frames_received == 4


def test_settled_headings_are_where_the_robot_came_to_rest() -> None:
    rows = [
        {"t": 0.0, "heading_deg": 0.0, "wheels": [0.0, 0.0]},
        {"t": 0.05, "heading_deg": 9.5, "wheels": [-1.0, 1.0]},
        {"t": 0.1, "heading_deg": 19.0, "wheels": [-0.4, 0.4]},
        {"t": 0.15, "heading_deg": 22.0, "wheels": [0.0, 0.0]},
        {"t": 0.2, "heading_deg": 22.0, "wheels": [0.0, 0.0]},
    ]
    assert settled_headings(rows) == {0: 0.0, 50: 22.0, 100: 22.0, 150: 22.0, 200: 22.0}


def test_the_emulator_lays_the_demo_world_out_and_takes_scenario_values() -> None:
    from bridge.emulator.simulated import experiment_world

    world = experiment_world(layout="chain", overrides=["timing.lead_in=4.025", "world.intensity=0.5"])
    assert world.lights.position[0].flatten().tolist() == pytest.approx([0.0, 1.0, -1.0, 0.0, 0.0, -1.0], abs=1e-12)
    assert world.lights.intensity[0].tolist() == [0.5, 0.5, 0.5]  # A at 90 degrees, B at 180, C at -90
    assert float(world.lights.schedule[0, 0, 0, 0]) == 4.025  # A switched on after the lead-in
    assert experiment_world().lights.position[0].flatten().tolist() == pytest.approx([0.0, 1.0] * 3, abs=1e-12)


def test_emulate_refuses_settings_that_are_not_the_scenarios(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "bridge", "emulate", "--set", "system.tau=5"],
        check=False,
        capture_output=True,
        text=True,
        env=ENV,
        timeout=60,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == (
        "neotaxis emulate: --set: system: unknown table; valid tables: world, timing, kinds, experiment, family\n"
    )


@pytest.mark.parametrize(("lead_in", "moved"), [(3.0, 3.025), (3.025, 3.025), (3.049, 3.025), (0.0, 0.025), (2.05, 2.075)])
def test_the_lead_in_is_moved_half_a_sample_period_off_the_grid(lead_in: float, moved: float) -> None:
    assert off_the_grid(lead_in, 0.05) == moved


def test_demo_json(tmp_path: Path) -> None:
    process = subprocess.run(
        [sys.executable, "-m", "bridge", "demo", "--json", "--speed", "6", "--seed", "1"],
        check=False,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=ENV,
        timeout=120,
    )
    assert process.returncode == 0, process.stderr
    stages = json.loads(process.stdout)  # stdout is JSON only
    assert isinstance(stages, list) and [s["stage"] for s in stages] == [1, 2, 3, 4]
    for s in stages:
        assert {"stage", "expected", "observed", "heading_change_deg", "frames_received"} <= set(s)
        assert s["expected"] == "turn"  # Experiment 1 with forgetting on
        assert s["observed"] in ("turn", "none", "other")
        change = s["heading_change_deg"]
        assert (change is None) == (s["observed"] == "none")
        assert change is None or -180.0 < change <= 180.0
        assert isinstance(s["frames_received"], int) and 150 <= s["frames_received"] <= 200
    assert "stages as in the paper's Table 1" in process.stderr


def test_demo_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for speed in ("0", "inf", "nan", "1e6"):
        assert main(["demo", "--speed", speed]) == 2
        assert f"--speed: expected a positive finite number up to 32, got {float(speed)}" in capsys.readouterr().err
    assert main(["demo", "--seed", str(-(2**63) - 1)]) == 2
    assert f"--seed: daemon.seed: expected an integer from -2**63 to 2**63 - 1, got {-(2**63) - 1}" in capsys.readouterr().err
    assert main(["demo", "--scenario", str(tmp_path / "none.toml")]) == 2
    out = capsys.readouterr()
    assert "not found" in out.err and out.out == ""
    for flag in ("--log", "--record"):
        missing = tmp_path / "missing" / "out.jsonl"
        assert main(["demo", flag, str(missing)]) == 2
        out = capsys.readouterr()
        assert f"{flag} {str(missing)!r}: expected in a folder" in out.err and "starting" not in out.err


def test_an_emulator_that_cannot_start_is_reported_with_its_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    record = tmp_path / "truth.jsonl"
    record.mkdir()  # a folder where the record should go: the emulator cannot open it and exits 2
    assert main(["demo", "--record", str(record)]) == 1
    err = capsys.readouterr().err
    assert "neotaxis demo: the emulated robot exited (status 2) without printing its port: " in err
    assert f"--record {record}: cannot be written" in err


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("window = 4.0", 'window = "4 s"'), "timing.window: expected a number (float) in (0, 3600], got '4 s' (str)"),
        (("sample_period = 0.05", "sample_period = nan"), "world.sample_period: expected a number (float) from 0.001 to 10, got nan"),
        (("lead_in = 3.025", 'lead_in = "x"'), "timing.lead_in: expected a number (float) from 0 to 3600, got 'x' (str)"),
        (("wheel_base = 0.12", 'wheel_base = "x"'), "world.wheel_base: expected a number (float) in (0, 10], got 'x' (str)"),
    ],
)
def test_a_scenario_number_that_is_not_one_is_refused_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: tuple[str, str], message: str
) -> None:
    text = SCENARIOS.joinpath("table1.toml").read_text()
    assert edit[0] in text
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(text.replace(edit[0], edit[1], 1))
    assert main(["demo", "--scenario", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert f"neotaxis demo: scenario file {str(scenario)!r}: {message}" in err and "starting the emulated robot" not in err


def test_one_file_for_the_log_and_the_record_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    same = tmp_path / "run.jsonl"
    assert main(["demo", "--log", str(same), "--record", str(same)]) == 2
    err = capsys.readouterr().err
    assert "the log and the record are one file" in err and "starting the emulated robot" not in err
