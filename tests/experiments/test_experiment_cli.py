"""``neotaxis experiment``: JSON on stdout with exactly the documented fields, errors as exit code 2."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from bridge.cli import main

ROW_FIELDS = {
    "experiment",
    "forgetting",
    "stage",
    "stage_name",
    "placement",
    "network",
    "expected",
    "observed",
    "offset_deg",
    "noise_lsb",
    "matched",
}
SHORT = ["--set", "timing.stage=6.0", "--set", "timing.lead_in=2.0", "--set", "timing.window=3.0"]


def test_table1_json_has_24_rows_per_network_with_the_issue_fields(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # system.network narrows the sweep as --network does
    code = main(["experiment", "table1", "--set", "system.network=kmeans", "--seeds", "2", "--json", *SHORT])
    captured = capsys.readouterr()
    assert code == 0
    rows = json.loads(captured.out)
    assert "Table 1" in captured.err  # the human-readable table goes to stderr
    assert len(rows) == 24
    assert all(set(row) == ROW_FIELDS for row in rows)
    for row in rows:
        assert row["experiment"] in (1, 2, 3) and row["forgetting"] in ("on", "off")
        assert row["network"] == "kmeans" and row["expected"] in ("turn", "none")
        assert len(row["observed"]) == len(row["offset_deg"]) == 2
        assert set(row["observed"]) <= {"turn", "none", "other"}
        assert row["matched"] == sum(o == row["expected"] for o in row["observed"]) / 2
        placed = row["experiment"] in (2, 3) and row["stage"] == 3
        assert (row["placement"] in ("same", "different")) if placed else row["placement"] is None
    assert [r["stage"] for r in rows if r["experiment"] == 1 and r["forgetting"] == "on"] == [1, 2, 3, 4]


def test_seed_start_runs_the_seeds_from_k_as_they_run_among_others(capsys: pytest.CaptureFixture[str]) -> None:
    def observed(*flags: str) -> list[list[str]]:
        base = ["experiment", "table1", "--network", "tkm", "--forgetting", "on", "--json", *SHORT]
        assert main([*base, *flags]) == 0
        return [row["observed"] for row in json.loads(capsys.readouterr().out)]

    together = observed("--seeds", "3", "--seed-start", "1000")
    assert observed("--seeds", "1", "--seed-start", "1002") == [o[2:] for o in together]
    assert main(["experiment", "patterns", "--seeds", "1", "--seed-start", "-1", "--network", "kmeans", "--json"]) == 0
    assert main(["experiment", "table1", "--seeds", "2", "--seed-start", str(2**63 - 1)]) == 2
    assert "--seed-start + --seeds - 1: expected an integer" in capsys.readouterr().err


def test_patterns_and_scan_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "experiment",
                "patterns",
                "--network",
                "kmeans",
                "--seeds",
                "2",
                "--json",
                "--set",
                "timing.segment=4.0",
            ]
        )
        == 0
    )
    patterns = json.loads(capsys.readouterr().out)
    assert [(p["network"], p["jitter_s"]) for p in patterns] == [("kmeans", 0.0), ("kmeans", 0.01)]
    assert all(0.0 <= p["familiar_called_novel"] <= 1.0 and 0 <= p["new_called_novel"] <= 1 for p in patterns)
    assert (
        main(
            [
                "experiment",
                "scan",
                "--network",
                "kmeans",
                "--forgetting",
                "off",
                "--seeds",
                "1",
                "--json",
                "--set",
                "timing.scan_stage=8.0",
                "--set",
                "timing.lead_in=2.0",
            ]
        )
        == 0
    )
    scan = json.loads(capsys.readouterr().out)
    assert [(r["scan_on_novelty"], r["forgetting"]) for r in scan["already_seen"]] == [
        (False, "off"),
        (True, "off"),
    ]
    assert {r["placement"] for r in scan["fragile_rows"]} <= {"same", None}


def test_bad_settings_exit_2_with_a_message(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["experiment", "table1", "--set", "world.nosie=1"]) == 2
    assert "--set: world.nosie: unknown key; valid keys: sample_period, sample_jitter, noise_lsb," in capsys.readouterr().err
    assert main(["experiment", "table1", "--set", "system.tua=1"]) == 2
    assert "--set: system.tua: unknown key; valid keys: network, tuned_network, units," in capsys.readouterr().err
    assert main(["experiment", "patterns", "--set", "kinds.fast.period=1"]) == 2  # a Table 1 table
    err = capsys.readouterr().err
    assert "--set: kinds.fast.period: unknown table 'kinds'; valid tables: daemon, link, system, agent, world, timing, patterns" in err
    assert main(["experiment", "table1", "--set", "timing.window=0"]) == 2
    assert "--set: timing.window: expected a number (float) in (0, 3600], got 0" in capsys.readouterr().err


def test_plot_writes_the_trajectory_and_novelty_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        [
            "experiment",
            "table1",
            "--network",
            "kmeans",
            "--forgetting",
            "on",
            "--seeds",
            "1",
            "--plot",
            str(tmp_path),
            *SHORT,
            "--set",
            "daemon.port=/dev/ttyUSB0",  # a setting of the daemon's: named as not used
        ]
    )
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["novelty_kmeans_on.png", "trajectory_kmeans_on.png"]
    assert all(p.stat().st_size > 10_000 for p in tmp_path.iterdir())
    out = capsys.readouterr()
    assert "Table 1, profile default" in out.out  # without --json the table is on stdout
    assert "neotaxis experiment: not used by table1: daemon.port" in out.err


def test_progress_bar_only_on_a_terminal(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from sims.experiments.runner import progress

    progress(10, "sweep")(5)
    assert capsys.readouterr().err == ""  # stderr is not a terminal under pytest
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    bar = progress(10, "sweep")
    bar(5)
    bar(10)
    err = capsys.readouterr().err
    assert "sweep [###############...............] 5/10" in err and err.endswith("10/10\n")


def test_exposure_json_names_the_same_sensor_and_what_it_saw(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["experiment", "exposure", "--network", "kmeans", "--forgetting", "on", "--seeds", "2", "--json", *SHORT]
    assert main(argv) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["network"], r["forgetting"], r["experiment"], r["sensor"], r["runs"]) for r in rows] == [
        ("kmeans", "on", 2, 1, 2),  # the copy lands on the left sensor (relative_deg.same = 90)
        ("kmeans", "on", 3, 1, 2),
    ]
    # the first copy is stage 2's light in Experiment 2 and stage 1's in Experiment 3: at most one and two
    # 6 s stages of 20 frames a second before the copy's event
    assert 0 <= rows[0]["frames_seen_min"] <= rows[0]["frames_seen_median"] <= rows[0]["frames_seen_max"] <= 120
    assert 0 <= rows[1]["frames_seen_min"] <= rows[1]["frames_seen_max"] <= 240
    for r in rows:
        assert r["span"] == 16 and 0 <= r["novel_frames_median"] <= 16
        assert 0.0 <= r["novelty_min_mean"] <= r["novelty_mean"] <= 1.0
