"""``neotaxis detect`` and ``neotaxis detect-benchmark``: outputs, plots, and clear errors for files that cannot be used."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from bridge.cli import main


def write(path: Path, rows: list[list[object]]) -> Path:
    path.write_text("\n".join(",".join(str(cell) for cell in row) for row in rows) + "\n", encoding="utf-8")
    return path


def plant(tmp_path: Path, readings: int = 300) -> Path:
    """Two channels every minute; a jump in the temperature at the end."""
    rows: list[list[object]] = [["timestamp", "temperature", "pressure"]]
    for k in range(readings):
        minute = f"2021-03-01 {k // 60:02d}:{k % 60:02d}:00"
        rows.append([minute, round(20 + 2 * math.sin(k / 9), 3), round(1000 + 5 * math.cos(k / 13), 3)])
    rows[-1][1] = 60.0
    return write(tmp_path / "plant.csv", rows)


def test_detect_writes_scores_alarms_and_a_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    file = plant(tmp_path)
    out, png = tmp_path / "scores.csv", tmp_path / "scores.png"
    assert main(["detect", str(file), "--out", str(out), "--plot", str(png), "--set", "detector.warmup=100"]) == 0
    text = capsys.readouterr().out
    assert "300 readings of temperature, pressure" in text and "alarm at row 299, 2021-03-01 04:59:00" in text
    with out.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["timestamp", "temperature", "pressure", "score", "score_temperature", "score_pressure",
                             "alarm", "alarm_on"]  # fmt: skip
    assert rows[-1]["alarm"] == "1" and float(rows[-1]["score_temperature"]) == float(rows[-1]["score"])
    assert sum(int(r["alarm"]) for r in rows) >= 1 and png.stat().st_size > 1000


def test_detect_json_names_columns_settings_and_alarms(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    file = plant(tmp_path)
    assert main(["detect", str(file), "--column", "temperature", "--network", "gas", "--json",
                 "--set", "alarm.threshold=0.8", "--set", "detector.warmup=100"]) == 0  # fmt: skip
    document = json.loads(capsys.readouterr().out)
    assert document["columns"] == ["temperature"] and document["time_column"] == "timestamp"
    assert document["detector"]["network"] == "gas" and document["alarm"]["threshold"] == 0.8
    assert document["alarms"][-1]["row"] == 299 and document["readings"] == 300


@pytest.mark.parametrize(
    "rows, flags, message",
    [
        ([["t", "x"], [0, 1.0], [1, 2.0]], ["--column", "y", "--time-column", "t"], "no column 'y'; columns: t, x"),
        ([["t", "x"], [0, 1.0], [1, "high"]], ["--time-column", "t"], ":3: column 'x': expected a number, got 'high'"),
        ([["t", "x"], [0, 1.0], [1, ""]], ["--time-column", "t"], ":3: column 'x': expected a number, got ''"),
        ([["t", "x"], [5, 1.0], [4, 2.0]], ["--time-column", "t"],
         ":3: column 't': expected times that do not decrease, got '4' after '5'"),
        ([["t", "x"], ["noon", 1.0]], ["--time-column", "t"], "column 't': expected a number or a date"),
        ([["t", "x"], [0, 1.0, 3]], ["--time-column", "t"], ":2: expected 2 cells, got 3"),
        ([["t", "x"]], [], "expected a header row and at least one row of readings"),
        ([["t", "x"], [0, 1.0]], ["--set", "detector.units=many"], "--set: detector.units: expected an integer, got 'many'"),
        ([["t", "x"], [0, 1.0]], ["--set", "detector.unit=3"], "detector.unit: unknown key; valid keys: network,"),
        ([["t", "x"], [0, 1.0]], ["--set", "units=3"], "--set: units: unknown table 'units'; valid tables: detector, alarm"),
        ([["t", "x"], [0, 1.0]], ["--set", "alarm.release=0.9"], "release: expected a finite number <= threshold"),
    ],
)
def test_detect_refuses_what_it_cannot_use(tmp_path: Path, capsys: pytest.CaptureFixture[str], rows: list[list[object]],
                                           flags: list[str], message: str) -> None:  # fmt: skip
    file = write(tmp_path / "bad.csv", rows)
    assert main(["detect", str(file), *flags]) == 2
    assert message in capsys.readouterr().err


def collection(tmp_path: Path) -> Path:
    """Two labelled files in the public benchmarks' layout (one with two channels) and one without labels."""
    for name, shift in (("machines/a.csv", 9.0), ("machines/b.csv", -7.0)):
        rows: list[list[object]] = [["timestamp", "value"]]
        for k in range(600):
            value = 3 * math.sin(k / 6) + (shift if 450 <= k < 470 else 0.0)
            rows.append([f"2020-01-{1 + k // 288:02d} {(k % 288) * 5 // 60:02d}:{(k % 288) * 5 % 60:02d}:00", value])
        (tmp_path / "data" / "machines").mkdir(parents=True, exist_ok=True)
        write(tmp_path / "data" / name, rows)
    write(tmp_path / "data" / "machines" / "unlabelled.csv", [["timestamp", "value"], ["2020-01-01 00:00:00", 1]])
    labels = {"machines/a.csv": [["2020-01-02 12:10:00", "2020-01-02 14:40:00"]],
              "machines/b.csv": [["2020-01-02 12:10:00", "2020-01-02 14:40:00"]]}  # fmt: skip
    (tmp_path / "labels").mkdir()
    (tmp_path / "labels" / "combined_windows.json").write_text(json.dumps(labels), encoding="utf-8")
    return tmp_path


def test_detect_benchmark_scores_a_collection(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = collection(tmp_path)
    assert main(["detect-benchmark", str(root), "--detector", "neotaxis", "--json",
                 "--set", "detector.warmup=100"]) == 0  # fmt: skip
    document = json.loads(capsys.readouterr().out)
    assert document["files"] == 2 and document["unlabelled"] == ["machines/unlabelled.csv"]
    result = document["results"][0]
    assert result["detector"] == "neotaxis" and result["windows"] == 2 and result["detected"] == 2
    assert result["score"] > 50 and set(result["groups"]) == {"machines"}


def test_detect_benchmark_refuses_a_window_outside_its_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = collection(tmp_path)
    labels = {"machines/a.csv": [["2030-01-01 00:00:00", "2030-01-02 00:00:00"]]}
    (root / "labels" / "combined_windows.json").write_text(json.dumps(labels), encoding="utf-8")
    assert main(["detect-benchmark", str(root), "--detector", "neotaxis"]) == 2
    assert "machines/a.csv: the window [2030-01-01 00:00:00, 2030-01-02 00:00:00] holds no reading" in capsys.readouterr().err
