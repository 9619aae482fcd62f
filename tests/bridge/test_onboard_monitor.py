"""``neotaxis run --onboard`` as a real process against ``neotaxis emulate --hc11 --onboard`` over a real pty: the
robot's telemetry in the log, its learned state checkpointed, restored after the robot resets and on a restart;
``neotaxis program`` programming the robot's parameter block; and what they refuse (a v1 robot, the host agent's
flags and checkpoints, bad flags)."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest
from processes import ENV, ROOT, emulator, stop_process
from test_daemon import daemon, lines, run_daemon, wait_for

from bridge.checkpoint import load_onboard_checkpoint, save_checkpoint, snapshot
from bridge.cli import main
from bridge.protocol import FIRMWARE_HC11, STATE_BYTES
from neotorch.neotaxis import Neotaxis, NeotaxisConfig
from neotorch.neotaxis.onboard import OnboardParams

DARK = ("--set", "timing.lead_in=600")
PROGRAM = ("--network", "kmeans", "--forgetting", "off", "--seed", "4")


def program(port: str) -> subprocess.CompletedProcess[str]:
    """``neotaxis program PROGRAM --port PORT``, run to its end."""
    command = [sys.executable, "-m", "bridge", "program", *PROGRAM, "--port", port]
    return subprocess.run(command, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120, check=False)  # the lights stay off: the dark is all the robot learns


def links(log: Path) -> list[str]:
    return [r["event"] for r in lines(log, "link")]


def test_the_monitor_logs_checkpoints_and_restores_the_robots_learned_state_across_a_reset(tmp_path: Path) -> None:
    log, checkpoint = tmp_path / "run.jsonl", tmp_path / "robot.pt"
    with emulator(tmp_path, "--hc11", "--onboard", "--pty", "--speed", "2", "--faults", "reset=8", *DARK) as (port, _):
        args = ("--onboard", "--port", port, "--log", str(log), "--checkpoint", str(checkpoint), "--checkpoint-every", "1")
        with daemon(tmp_path, *args) as process:
            wait_for(lambda: "state_restored" in links(log), "a restore after the robot's reset")
            wait_for(lambda: len(lines(log, "frame")) > len(frames_before(log)) + 10, "frames after the restore")
            process.send_signal(signal.SIGTERM)
            assert process.wait(60) == 0, (tmp_path / "daemon.stderr").read_text()
        events = links(log)
        (handshake, *_) = [r for r in lines(log, "link") if r["event"] == "handshake"]
        assert (handshake["version"], handshake["firmware"]) == (2, FIRMWARE_HC11 + 1)
        assert events.index("state_read") < events.index("robot_reset") < events.index("state_restored")
        frames = lines(log, "frame")
        assert {"winner", "new", "novelty", "mode", "readings"} <= set(frames[-1])
        after = frames[len(frames_before(log)) :][:10]  # (that it is exactly what it learned: test_onboard_link)
        assert all(f["new"] == [False] * 4 and max(f["novelty"]) < 0.6 for f in after)  # the dark is familiar
        saved = load_onboard_checkpoint(checkpoint)
        assert saved["firmware"] == FIRMWARE_HC11 + 1 and saved["state"].numel() == STATE_BYTES
        assert lines(log, "counters")[-1]["state_reads"] >= 2
        # a restart resumes: the checkpoint goes onto the robot before anything is read from it
        again = tmp_path / "again.jsonl"
        args = ("--onboard", "--port", port, "--log", str(again), "--checkpoint", str(checkpoint), "--steps", "120")
        rc, stderr = run_daemon(tmp_path, *args)
        assert rc == 0, stderr
        transfers = [e for e in links(again) if e.startswith("state_") and e != "state_failed"]
        assert transfers[0] == "state_restored"  # (the robot still resets every 8 s: a restore may need a retry)


def frames_before(log: Path) -> list[dict[str, object]]:
    """The frame records before the (first) restore."""
    records = list(lines(log))
    end = next((i for i, r in enumerate(records) if r.get("event") == "state_restored"), len(records))
    return [r for r in records[:end] if r["type"] == "frame"]


def test_neotaxis_program_programs_the_block_and_a_robot_that_speaks_v1_only_is_refused(tmp_path: Path) -> None:
    expected = OnboardParams.for_network("kmeans", forgetting=False, seed=4).to_eeprom()[:35]
    with emulator(tmp_path, "--hc11", "--onboard", "--pty") as (port, process):
        done = program(port)
        assert stop_process(process) == 0
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == expected.hex(" ")
    with emulator(tmp_path, "--hc11", "--pty") as (port, process):
        rc, stderr = run_daemon(tmp_path, "--onboard", "--port", port, "--log", str(tmp_path / "log.jsonl"))
        refused = program(port)
        assert stop_process(process) == 0
    assert rc == 2
    assert "answers in protocol v1 only (firmware 0x6811): --onboard needs a robot with the onboard firmware" in stderr
    assert refused.returncode == 2 and "it has no parameter block to program" in refused.stderr


def test_program_checks_its_flags_and_prints_the_block_without_a_port(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["program", "--dry-run", "--network", "tkm", "--turn-ms", "0,400,800,-400", "--start", "host"]) == 0
    block = OnboardParams.for_network("tkm", turn_ms=(0, 400, 800, -400), start_mode=0).to_eeprom()[:35]
    assert capsys.readouterr().out.strip() == block.hex(" ")
    assert main(["program", "--dry-run", "--turn-ms", "0,400"]) == 2
    assert "--turn-ms: expected four integers (milliseconds per sensor), got '0,400'" in capsys.readouterr().err
    assert main(["program"]) == 2
    assert "no port: give --port URL (or --dry-run)" in capsys.readouterr().err


def test_onboard_refuses_the_host_agents_flags_and_checkpoints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--onboard", "--port", "loop://", "--network", "som"]) == 2
    assert "--onboard: the robot's own parameter block sets its network" in capsys.readouterr().err
    host = tmp_path / "host.pt"
    save_checkpoint(host, snapshot(Neotaxis(1, 4, NeotaxisConfig(network="kmeans"))))
    assert main(["run", "--onboard", "--port", "loop://", "--checkpoint", str(host)]) == 2
    assert "a checkpoint of the host's agent (neotaxis run), not an onboard robot's" in capsys.readouterr().err
