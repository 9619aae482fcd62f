"""``neotaxis run`` as a real process against ``neotaxis emulate`` as another, over a real pty or loopback TCP.

Every test starts its own processes, bounds their time, and kills them in ``finally``. Robot time
runs ``--speed`` times the wall clock except in the one real-speed test.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Any, cast

import pytest
import torch
from processes import ENV, ROOT, emulator

from bridge.checkpoint import CheckpointWriter, load_checkpoint, restore, snapshot
from bridge.cli import main
from bridge.daemon import Daemon, build_agent
from bridge.serial_robot import SerialRobot
from bridge.telemetry import TelemetryLog, open_log, read_records
from neotorch.neotaxis import Neotaxis, NeotaxisConfig
from sims.settings import Settings, SettingsError, resolve

RUN_TIMEOUT_S = 90.0
COUNTER_KEYS = ("crc_errors", "framing_errors", "oversize", "unknown_type", "seq_gaps", "reconnects", "robot_flags")


@contextmanager
def daemon(tmp_path: Path, *args: str) -> Iterator[subprocess.Popen[str]]:
    """Start ``neotaxis run ARGS`` (stderr to ``daemon.stderr``); kill it on the way out."""
    with (tmp_path / "daemon.stderr").open("w") as stderr:
        process = subprocess.Popen(
            [sys.executable, "-m", "bridge", "run", *args],
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            text=True,
            cwd=ROOT,
            env=ENV,
        )
        try:
            yield process
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()


def run_daemon(tmp_path: Path, *args: str) -> tuple[int, str]:
    """Run ``neotaxis run ARGS`` to the end; its exit status and stderr."""
    with daemon(tmp_path, *args) as process:
        rc = process.wait(RUN_TIMEOUT_S)
    return rc, (tmp_path / "daemon.stderr").read_text()


def wait_for(condition: Callable[[], bool], what: str, timeout_s: float = RUN_TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def lines(path: Path, kind: str | None = None) -> list[dict[str, Any]]:
    return list(read_records(path, kind)) if path.exists() else []


def recorded_frames(path: Path) -> set[tuple[int, int]]:
    """``(frame_seq, robot_ms)`` of every sensor frame the emulated robot sent."""
    return {(r["frame_seq"], round(r["t"] * 1000)) for r in lines(path)}


def check_telemetry(log: Path, frames: int) -> dict[str, Any]:
    """The common shape of a finished daemon's log; returns its last counters record."""
    records = lines(log)
    assert {r["type"] for r in records} <= {"frame", "decision", "link", "counters"}
    got = [r for r in records if r["type"] == "frame"]
    assert len(got) == frames
    for r in got:
        assert isinstance(r["seq"], int) and 0 <= r["seq"] <= 255
        assert isinstance(r["robot_ms"], int)
        assert len(r["readings"]) == 4 and all(isinstance(v, int) and 0 <= v <= 255 for v in r["readings"])
        assert len(r["novelty"]) == 4 and all(0.0 <= v <= 1.0 for v in r["novelty"])
    stamps = [r["robot_ms"] for r in got]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    counters = [r for r in records if r["type"] == "counters"]
    assert counters and counters[-1] is records[-1]  # the last word is the final counters
    for r in counters:
        assert all(isinstance(r[key], int) and not isinstance(r[key], bool) for key in COUNTER_KEYS)
    gaps = [b["host_s"] - a["host_s"] for a, b in itertools.pairwise(counters)]
    assert all(gap <= 1.6 for gap in gaps), gaps  # at least once a second (with scheduling slack)
    states = [(r["previous"], r["state"]) for r in records if r["type"] == "link" and r["event"] == "state"]
    assert states and states[0] == ("down", "up")
    assert all(a != b for a, b in states) and all(s[1] != t[1] for s, t in itertools.pairwise(states))
    return counters[-1]


def test_end_to_end_over_a_pty(tmp_path: Path) -> None:
    record, log, checkpoint = tmp_path / "truth.jsonl", tmp_path / "run.jsonl", tmp_path / "state.pt"
    with emulator(tmp_path, "--pty", "--speed", "4", "--record", str(record)) as (port, _):
        rc, stderr = run_daemon(
            tmp_path, "--port", port, "--steps", "300", "--log", str(log), "--checkpoint", str(checkpoint)
        )
    assert rc == 0, stderr
    final = check_telemetry(log, 300)
    assert final["frames_handled"] == 300 and final["crc_errors"] == 0 and final["reconnects"] == 0
    sent = recorded_frames(record)
    assert {(r["seq"], r["robot_ms"]) for r in lines(log, "frame")} <= sent
    assert "neotaxis run: link up" in stderr  # the status line
    assert len(stderr.splitlines()) <= 300 / 20 / 4 * 2 + 6  # at most about once a second
    state = load_checkpoint(checkpoint)
    assert state["system"]["network"] == "kmeans" and state["sensors"] == 4


def test_end_to_end_over_loopback_tcp(tmp_path: Path) -> None:
    log = tmp_path / "run.jsonl"
    with emulator(tmp_path, "--tcp", "127.0.0.1:0", "--speed", "4") as (url, _):
        assert url.startswith("socket://127.0.0.1:")
        rc, stderr = run_daemon(tmp_path, "--port", url, "--steps", "120", "--log", str(log), "--network", "som")
    assert rc == 0, stderr
    assert check_telemetry(log, 120)["frames_handled"] == 120


def test_real_speed(tmp_path: Path) -> None:
    log = tmp_path / "run.jsonl"
    with emulator(tmp_path, "--pty", "--speed", "1") as (port, _):
        start = time.monotonic()
        rc, stderr = run_daemon(tmp_path, "--port", port, "--steps", "30", "--log", str(log))
        elapsed = time.monotonic() - start
    assert rc == 0, stderr
    stamps = [r["robot_ms"] for r in lines(log, "frame")]
    gaps = [b - a for a, b in itertools.pairwise(stamps)]
    assert len(stamps) == 30 and all(gap > 0 and gap % 50 == 0 for gap in gaps)  # on the robot's 50 ms timer
    assert gaps.count(50) >= 25  # (a frame cut short by a stall on a busy machine is dropped, not misread)
    assert elapsed >= (stamps[-1] - stamps[0]) / 1000  # robot time ran no faster than the wall clock


def test_faults_count_and_no_decision_on_a_damaged_frame(tmp_path: Path) -> None:
    record, log = tmp_path / "truth.jsonl", tmp_path / "run.jsonl"
    faults = "drop=0.02,flip=0.01,garbage=0.01"
    with emulator(tmp_path, "--pty", "--speed", "4", "--faults", faults, "--seed", "3", "--record", str(record)) as (port, _):
        rc, stderr = run_daemon(tmp_path, "--port", port, "--steps", "250", "--log", str(log))
    assert rc == 0, stderr
    final = lines(log, "counters")[-1]
    assert final["frames_handled"] == 250
    assert final["crc_errors"] + final["framing_errors"] > 0 and final["seq_gaps"] > 0
    sent = recorded_frames(record)
    frames = lines(log, "frame")
    assert {(r["seq"], r["robot_ms"]) for r in frames} <= sent  # every frame acted on was sent as it came
    assert {(r["seq"], r["robot_ms"]) for r in lines(log, "decision")} <= sent
    counts = [r["crc_errors"] + r["framing_errors"] for r in lines(log, "counters")]
    assert counts == sorted(counts) and counts[-1] > counts[0]  # rising while it runs


def test_unplug_reconnects_and_resumes(tmp_path: Path) -> None:
    link, log = tmp_path / "robot", tmp_path / "run.jsonl"
    with emulator(tmp_path, "--pty", "--link", str(link), "--speed", "4", "--faults", "disconnect=4") as (port, _):
        assert port == str(link)
        rc, stderr = run_daemon(tmp_path, "--port", port, "--steps", "300", "--log", str(log))
    assert rc == 0, stderr
    reconnects = [r for r in lines(log, "link") if r["event"] == "reconnect"]
    assert reconnects, stderr
    final = lines(log, "counters")[-1]
    assert final["reconnects"] >= 1 and final["frames_handled"] == 300
    records = lines(log)
    first = records.index(reconnects[0])
    assert any(r["type"] == "frame" for r in records[first:])  # frames again after the reconnect


def test_sigkill_mid_drive_the_robot_stops_within_the_watchdog_time(tmp_path: Path) -> None:
    record, config = tmp_path / "truth.jsonl", tmp_path / "slow.toml"
    # slow turns (a quarter turn takes 2.4 s of robot time), so that the daemon is easily caught mid-turn
    config.write_text("[agent]\nturn_speed = 0.2\nturn_rate_dps = 38.2\n")
    with emulator(tmp_path, "--pty", "--speed", "2", "--record", str(record)) as (port, _):
        with daemon(tmp_path, "--port", port, "--config", str(config)) as process:
            wait_for(lambda: any(any(r["wheels"]) for r in lines(record)), "the daemon to turn the robot")
            killed_at = lines(record)[-1]["t"]  # (read before the kill: on a busy machine the watchdog may
            process.send_signal(signal.SIGKILL)  # have tripped by the time the record is read after it)
            process.wait(10)
        wait_for(lambda: lines(record)[-1]["t"] > killed_at + 1.5, "the emulator to run on", 20)
    rows = lines(record)
    after = [r for r in rows if r["t"] >= killed_at]
    assert any(after[0]["wheels"]), "the robot was turning when the daemon died"
    applied = [r for r in rows if r["cmd_seq"] == rows[-1]["cmd_seq"]]
    since = applied[0]["t"]  # the first frame that echoed the daemon's last command
    tripped = next(r for r in rows if r["t"] >= since and r["watchdog"])
    assert tripped["t"] - since <= 0.5 + 0.05 + 1e-9  # the watchdog (500 ms), to the next frame
    assert all(r["wheels"] == [0.0, 0.0] and r["watchdog"] for r in rows if r["t"] >= tripped["t"])


def test_sigterm_stops_the_robot_checkpoints_and_a_restart_resumes(tmp_path: Path) -> None:
    record, log, checkpoint = tmp_path / "truth.jsonl", tmp_path / "run.jsonl", tmp_path / "state.pt"
    with emulator(tmp_path, "--pty", "--speed", "4", "--record", str(record)) as (port, _):
        with daemon(tmp_path, "--port", port, "--log", str(log), "--checkpoint", str(checkpoint)) as process:
            wait_for(lambda: len(lines(log, "frame")) >= 150, "150 frames")
            process.send_signal(signal.SIGTERM)
            assert process.wait(20) == 0
        saved = load_checkpoint(checkpoint)
        assert lines(log)[-1]["type"] == "counters" and lines(log)[-1]["checkpoints_written"] >= 1
        # the robot was told to stop: its last applied command leaves the wheels at rest
        assert lines(record)[-1]["wheels"] == [0.0, 0.0]
        # a restart resumes: its first frame's novelty is the saved state's, and one frame later so is its state
        resumed = tmp_path / "resumed.pt"
        resumed.write_bytes(checkpoint.read_bytes())
        log2 = tmp_path / "run2.jsonl"
        rc, stderr = run_daemon(tmp_path, "--port", port, "--steps", "1", "--log", str(log2), "--checkpoint", str(resumed))
    assert rc == 0, stderr
    first = lines(log2, "frame")[0]
    system = Neotaxis(1, 4, NeotaxisConfig(network="kmeans"), generator=torch.Generator().manual_seed(123))
    restore(system, saved)
    step = system(torch.tensor([first["readings"]], dtype=torch.get_default_dtype()) / 255)
    assert [round(v, 6) for v in step.novelty[0].tolist()] == first["novelty"]
    after = load_checkpoint(resumed)["state"]
    ours = snapshot(system)["state"]
    assert after.keys() == ours.keys()
    for key, value in ours.items():
        assert torch.equal(value, after[key]) if isinstance(value, torch.Tensor) else value == after[key], key


def command(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """Run ``neotaxis ARGS`` in this process; its exit status and stderr."""
    rc = main(list(args))
    return rc, capsys.readouterr().err


def test_bad_configuration_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "bad.toml"
    config.write_text("[system]\nthreshold = 'high'\n")
    rc, stderr = command(capsys, "run", "--port", "loop://", "--config", str(config))
    assert rc == 2
    assert "system.threshold: expected a number (float), got 'high'" in stderr
    config.write_text("[daemon]\nprot = 'x'\n")
    rc, stderr = command(capsys, "run", "--config", str(config))
    assert rc == 2 and "daemon.prot: unknown key; valid keys: port," in stderr
    rc, stderr = command(capsys, "run", "--port", "loop://", "--steps", "0")
    assert rc == 2 and "--steps: expected a positive number of cycles, got 0" in stderr


def test_bad_checkpoint_is_refused_and_left_alone(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    checkpoint = tmp_path / "state.pt"
    checkpoint.write_bytes(b"\x80\x04 this is not a checkpoint")
    rc, stderr = command(capsys, "run", "--port", "loop://", "--checkpoint", str(checkpoint))
    assert rc == 2 and f"checkpoint {str(checkpoint)!r}: damaged or not a checkpoint" in stderr
    assert checkpoint.read_bytes() == b"\x80\x04 this is not a checkpoint"


def test_no_robot_on_the_port(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "quick.toml"
    config.write_text("[link]\nopen_timeout_s = 0.3\nhandshake_timeout_s = 0.3\n")
    rc, stderr = command(capsys, "run", "--port", str(tmp_path / "no-such-port"), "--config", str(config))
    assert rc == 1 and "no-such-port" in stderr
    rc, stderr = command(capsys, "run", "--port", "loop://", "--config", str(config))
    assert rc == 1 and "no HELLO from the robot" in stderr
    rc, stderr = command(capsys, "run", "--steps", "5")
    assert rc == 2 and "no port: give --port URL" in stderr


@pytest.mark.parametrize("text", ['{"type": "frame"', ""])
def test_read_records_skips_a_torn_last_line(tmp_path: Path, text: str) -> None:
    path = tmp_path / "log.jsonl"
    path.write_text(json.dumps({"type": "counters", "crc_errors": 0}) + "\n" + text)
    assert [r["type"] for r in read_records(path)] == ["counters"]


@pytest.mark.parametrize(
    ("before", "kept"),
    [
        ('{"type": "frame"}\n{"type": "fra', '{"type": "frame"}\n'),  # torn by a killed writer: cut off
        ('{"type": "frame"}\n', '{"type": "frame"}\n'),  # whole: kept
        ('{"ty' + "x" * 10_000, ""),  # nothing whole in it, over more than one block
        ("", ""),
    ],
)
def test_a_log_appended_to_after_a_torn_last_line_stays_readable(tmp_path: Path, before: str, kept: str) -> None:
    path = tmp_path / "log.jsonl"
    path.write_text(before)
    with open_log(path) as handle:
        handle.write(json.dumps({"type": "link"}) + "\n")
    assert path.read_text() == kept + '{"type": "link"}\n'
    assert [r["type"] for r in read_records(path)] == [*(["frame"] if kept else []), "link"]
    with open_log(tmp_path / "new.jsonl") as handle:  # a missing log is created
        assert handle.tell() == 0


def test_system_settings_the_filters_refuse_are_a_configuration_error() -> None:
    bearings = torch.tensor([0.0, 1.5, 3.1, 4.7], dtype=torch.float64)
    for text, message in [
        ("[system]\ntau = -1\n", "system: tau: expected a finite number > 0, got -1.0"),
        ("[system]\nunits = 1000000000000\n", "system: the filters cannot be built with these settings"),
    ]:
        with pytest.raises(SettingsError, match=re.escape(message)):
            build_agent(resolve(Settings(), config_text=text).settings, 4, bearings)


def test_a_checkpoint_with_no_folder_to_go_in_is_refused_at_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    checkpoint = tmp_path / "missing" / "state.pt"
    rc, stderr = command(capsys, "run", "--port", "loop://", "--checkpoint", str(checkpoint))
    assert rc == 2
    assert f"checkpoint {str(checkpoint)!r}: expected in a folder, there is no {str(checkpoint.parent)!r}" in stderr


class QuietRobot:
    """What :meth:`Daemon.close` asks of a serial robot, with no line behind it."""

    def __init__(self) -> None:
        self.closed = False
        self.link = SimpleNamespace(state=SimpleNamespace(value="up"))

    def read(self, timeout_s: float | None = None) -> Any:
        raise TimeoutError("no frame")

    def close(self) -> None:
        self.closed = True

    def pop_events(self) -> list[Any]:
        return []

    def counters(self) -> dict[str, int]:
        return dict.fromkeys(COUNTER_KEYS, 0)


def test_a_final_checkpoint_that_cannot_be_written_is_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "gone"
    folder.mkdir()
    writer = CheckpointWriter(folder / "state.pt")
    folder.rmdir()  # the folder went away while the daemon ran
    robot = QuietRobot()
    agent = build_agent(Settings(), 4, torch.tensor([0.0, 1.5, 3.1, 4.7], dtype=torch.float64))
    Daemon(cast(SerialRobot, robot), agent, TelemetryLog(None), writer=writer).close()
    assert robot.closed and writer.errors == 1
    assert f"neotaxis run: checkpoint failed: {folder / 'state.pt'}: " in capsys.readouterr().err


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (a file that is always full)")
def test_a_log_that_will_not_take_records_is_reported_once_and_counted(capsys: pytest.CaptureFixture[str]) -> None:
    agent = build_agent(Settings(), 4, torch.tensor([0.0, 1.5, 3.1, 4.7], dtype=torch.float64))
    robot = QuietRobot()
    full = open("/dev/full", "a", encoding="utf-8")  # noqa: SIM115 (closed below: closing it fails too)
    try:
        log = TelemetryLog(full)
        daemon = Daemon(cast(SerialRobot, robot), agent, log)
        assert daemon.cycle() is None  # no frame: housekeeping, the first counters
        daemon.close()  # the last counters
        assert robot.closed and log.written == 0 and log.errors == 2 and daemon.counters()["log_errors"] == 2
    finally:
        with contextlib.suppress(OSError):
            full.close()
    err = capsys.readouterr().err
    assert err.count("neotaxis run: telemetry log: cannot write (/dev/full: [Errno 28] No space left") == 1


def test_one_file_for_the_log_and_the_checkpoint_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # the log's lines would go into the checkpoint (and into the void once a checkpoint replaced the file)
    monkeypatch.chdir(tmp_path)
    rc, stderr = command(capsys, "run", "--port", "loop://", "--log", "run.jsonl", "--checkpoint", f"{tmp_path}/run.jsonl")
    assert rc == 2 and "the log and the checkpoint are one file" in stderr
    config = tmp_path / "daemon.toml"
    config.write_text("[daemon]\nport = 'loop://'\n")
    rc, stderr = command(capsys, "run", "--config", str(config), "--log", str(config))
    assert rc == 2 and "the configuration and the log are one file" in stderr
    assert config.read_text() == "[daemon]\nport = 'loop://'\n" and not (tmp_path / "run.jsonl").exists()


def test_a_link_that_would_go_down_between_frames_is_refused_at_the_handshake(tmp_path: Path) -> None:
    config = tmp_path / "link.toml"
    config.write_text("[link]\ndown_after_s = 0.05\n")  # the sample period: down between any two frames
    with emulator(tmp_path, "--tcp", "127.0.0.1:0", "--speed", "4") as (url, _):
        rc, stderr = run_daemon(tmp_path, "--port", url, "--config", str(config), "--steps", "20")
    assert rc == 2
    assert "link.down_after_s: expected more than the robot's sample period (50 ms), got 0.05 s" in stderr


def test_every_agent_mode_has_a_name_in_the_log() -> None:
    from bridge.daemon import MODES
    from neotorch.neotaxis import agent

    modes = {getattr(agent, name) for name in agent.__all__ if name.isupper()}
    assert set(MODES) == modes == {agent.READY, agent.DWELL, agent.TURN, agent.HOLD}
    assert MODES[agent.DWELL] == "dwell"
