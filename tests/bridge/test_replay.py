"""``neotaxis replay``: frames read from the daemon's log and from recordings, run through any network offline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from bridge.cli import main
from bridge.replay import RecordedFrame, read_frames, replay
from neotorch.neotaxis import NeotaxisConfig


def write(path: Path, records: list[Any], tail: str = "") -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in records) + tail)
    return path


def stream(frames: int = 60) -> list[dict[str, Any]]:
    dark = [{"type": "frame", "seq": k % 256, "robot_ms": 50 * k, "readings": [25, 25, 25, 25]} for k in range(frames)]
    light = [
        {"type": "frame", "seq": (frames + k) % 256, "robot_ms": 50 * (frames + k), "readings": [25, 25, 230, 25]}
        for k in range(15)
    ]
    return [{"type": "link", "event": "state"}, *dark, {"type": "counters", "crc_errors": 0}, *light]


def test_frames_of_a_daemon_log_and_of_a_recording(tmp_path: Path) -> None:
    frames, dropped = read_frames(write(tmp_path / "log.jsonl", stream()))
    assert len(frames) == 75 and dropped == 0
    assert frames[0] == RecordedFrame(0, 0, (25, 25, 25, 25)) and frames[-1].readings == (25, 25, 230, 25)
    recording = [{"t": 0.05 * k, "frame_seq": k, "readings": [1, 2, 3], "heading_deg": 0.0} for k in range(3)]
    frames, dropped = read_frames(write(tmp_path / "rec.jsonl", recording))
    assert [(f.seq, f.robot_ms) for f in frames] == [(0, 0), (1, 50), (2, 100)]


def test_bad_frame_lines_are_dropped_and_counted(tmp_path: Path) -> None:
    records = [
        {"type": "frame", "seq": 1, "robot_ms": 0, "readings": [1, 2, 3, 4]},
        {"type": "frame", "seq": 2, "robot_ms": 50, "readings": [1, 2, 3, 256]},  # not a count
        {"type": "frame", "seq": 3, "robot_ms": 100, "readings": [1, 2, 3]},  # another sensor count
        {"type": "frame", "seq": 4, "readings": [1, 2, 3, 4]},  # no time
        {"type": "frame", "seq": 5, "robot_ms": 150, "readings": "1234"},
        {"type": "frame", "seq": 6, "robot_ms": 200, "readings": [True, 2, 3, 4]},
        {"type": "frame", "seq": 7, "robot_ms": 250, "readings": [1.5, 2, 3, 4]},
        {"type": "frame", "seq": 8, "robot_ms": 300, "readings": [4, 3, 2, 1]},
    ]
    frames, dropped = read_frames(write(tmp_path / "log.jsonl", records, tail='{"type": "fra'))
    assert [f.seq for f in frames] == [1, 8] and dropped == 6


def test_a_broken_line_inside_the_file_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    path.write_text('{"type": "frame"}\nnot json\n{"type": "counters"}\n')
    with pytest.raises(ValueError, match=r"log.jsonl:2: not a JSON object"):
        read_frames(path)


@pytest.mark.parametrize("network", ["som", "tkm", "kmeans", "gas"])
def test_replay_is_deterministic_and_decides_on_the_new_light(tmp_path: Path, network: str) -> None:
    frames, _ = read_frames(write(tmp_path / "log.jsonl", stream()))
    config = NeotaxisConfig(network=network)
    first, second = replay(frames, config, seed=2), replay(frames, config, seed=2)
    assert first == second and len(first) == 75
    assert all(0.0 <= v <= 1.0 for out in first for v in out["novelty"])
    assert all(out["decision"] == -1 for out in first[40:60])  # the dark is familiar
    assert any(out["decision"] == 2 for out in first[60:])  # the light on sensor 2 is new


def test_replay_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path / "log.jsonl", stream())
    assert main(["replay", str(path), "--network", "ng"]) == 0
    out = capsys.readouterr()
    outputs = [json.loads(line) for line in out.out.splitlines()]
    assert len(outputs) == 75 and all(o["type"] == "frame" for o in outputs)
    assert "75 frames through gas" in out.err
    assert main(["replay", str(write(tmp_path / "empty.jsonl", [{"type": "counters"}]))]) == 2
    assert "no sensor frames" in capsys.readouterr().err
    config = tmp_path / "bad.toml"
    config.write_text("[system]\nunits = 2.5\n")
    assert main(["replay", str(path), "--config", str(config)]) == 2
    assert "system.units: expected an integer, got 2.5" in capsys.readouterr().err


def test_a_frame_whose_robot_time_is_not_a_finite_number_is_dropped_and_counted(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    lines = [
        '{"type": "frame", "seq": 1, "robot_ms": 0, "readings": [1, 2, 3, 4]}',
        '{"frame_seq": 2, "t": Infinity, "readings": [1, 2, 3, 4]}',
        '{"frame_seq": 3, "t": NaN, "readings": [1, 2, 3, 4]}',
        '{"frame_seq": 4, "t": 1e400, "readings": [1, 2, 3, 4]}',
        '{"type": "frame", "seq": 5, "robot_ms": true, "readings": [1, 2, 3, 4]}',
        '{"frame_seq": 6, "t": 1' + "0" * 400 + ', "readings": [1, 2, 3, 4]}',  # a whole number of s
        '{"type": "frame", "seq": 7, "robot_ms": 50, "readings": [1, 2, 3, 4]}',
    ]
    path.write_text("\n".join(lines) + "\n")
    frames, dropped = read_frames(path)
    assert [f.seq for f in frames] == [1, 6, 7] and dropped == 4
    assert frames[1].robot_ms == 10**403


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ("tau = nan", "system.tau: expected a number (float), got nan"),
        ("alpha = -1", "system: alpha: expected a finite number > 0, got -1.0"),
        ("units = 1000000000000", "system: the filters cannot be built with these settings"),
    ],
)
def test_system_settings_the_filters_refuse_are_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], settings: str, message: str
) -> None:
    config = tmp_path / "system.toml"
    config.write_text(f"[system]\n{settings}\n")
    assert main(["replay", str(write(tmp_path / "log.jsonl", stream(5))), "--config", str(config)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.startswith("neotaxis replay: ") and message in out.err


def test_a_seed_the_generators_do_not_take_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path / "log.jsonl", stream(5))
    assert main(["replay", str(path), "--seed", str(2**64)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and f"neotaxis replay: --seed: daemon.seed: expected an integer from -2**63 to 2**63 - 1, got {2**64}" in out.err
    assert main(["replay", str(path), "--seed", str(-(2**63))]) == 0


@pytest.mark.parametrize("line", ["[" * 100_000, '{"robot_ms": ' + "9" * 5000 + "}"])
def test_a_line_json_cannot_hold_is_an_error_naming_it(tmp_path: Path, line: str) -> None:
    path = tmp_path / "log.jsonl"
    path.write_text('{"type": "frame", "robot_ms": 0, "readings": [1, 2, 3, 4]}\n' + line + "\n")
    with pytest.raises(ValueError, match=r"log.jsonl:2: not a JSON object"):
        read_frames(path)
