"""``neotaxis figure1`` through the command-line entry point, into a temporary folder."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import pytest

from bridge.cli import main


def test_figure1_writes_png_json_csv_and_prints_only_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["figure1", "--out", str(tmp_path), "--json"]) == 0
    captured = capsys.readouterr()
    document = json.loads(captured.out)  # stdout holds the JSON document and nothing else
    assert "figure1: wrote" in captured.err
    assert (tmp_path / "figure1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "figure1.json").read_text()) == document
    assert [s["alpha"] for s in document["series"]] == [1.05, 1.2]
    assert document["stimulus"][149:151] == [1.0, 0.0] and document["stimulus"][199:201] == [0.0, 1.0]
    for s in document["series"]:
        y = s["efficacy"]
        low = 1 - 1 / s["alpha"]
        assert y[1] == pytest.approx(low + (1 - low) * math.exp(-s["alpha"] / 20), abs=1e-12)
        assert y[150] < 0.2 and y[200] > 0.9 and y[-1] < 0.2
    with (tmp_path / "figure1.csv").open() as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ["t", "stimulus", "efficacy_alpha_1.05", "efficacy_alpha_1.2"]
    assert len(rows) == 1 + len(document["t"])
    assert float(rows[151][2]) == document["series"][0]["efficacy"][150]


def test_figure1_euler_without_json_prints_nothing_on_stdout(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["figure1", "--out", str(tmp_path / "euler"), "--integrator", "euler"]) == 0
    captured = capsys.readouterr()
    assert captured.out == ""
    document = json.loads((tmp_path / "euler" / "figure1.json").read_text())
    assert document["integrator"] == "euler"
    assert document["series"][0]["efficacy"][1] == pytest.approx(1 + (1.05 * 0 - 1) / 20, abs=1e-15)


def test_figure1_without_matplotlib_says_how_to_install_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib...` raise ImportError
    assert main(["figure1", "--out", str(tmp_path)]) == 1
    assert "neotaxis[plot]" in capsys.readouterr().err
    assert (tmp_path / "figure1.json").exists() and not (tmp_path / "figure1.png").exists()
