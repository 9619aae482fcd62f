"""``neotaxis run --onboard`` as a real process against ``neotaxis emulate --hc11 --onboard`` over a real pty: the
robot's telemetry in the log, its learned state checkpointed, restored after the robot resets and on a restart;
and what ``--onboard`` refuses (a v1 robot, the host agent's flags and checkpoints)."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from processes import emulator, stop_process
from test_daemon import daemon, lines, run_daemon, wait_for

from bridge.checkpoint import load_onboard_checkpoint, save_checkpoint, snapshot
from bridge.cli import main
from bridge.protocol import FIRMWARE_HC11, STATE_BYTES
from neotorch.neotaxis import Neotaxis, NeotaxisConfig

DARK = ("--set", "timing.lead_in=600")  # the lights stay off: the dark is all the robot learns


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


def test_a_robot_that_speaks_v1_only_is_refused(tmp_path: Path) -> None:
    with emulator(tmp_path, "--hc11", "--pty") as (port, process):
        rc, stderr = run_daemon(tmp_path, "--onboard", "--port", port, "--log", str(tmp_path / "log.jsonl"))
        assert stop_process(process) == 0
    assert rc == 2
    assert "answers in protocol v1 only (firmware 0x6811): --onboard needs a robot with the onboard firmware" in stderr


def test_onboard_refuses_the_host_agents_flags_and_checkpoints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--onboard", "--port", "loop://", "--network", "som"]) == 2
    assert "--onboard: the robot's own parameter block sets its network" in capsys.readouterr().err
    host = tmp_path / "host.pt"
    save_checkpoint(host, snapshot(Neotaxis(1, 4, NeotaxisConfig(network="kmeans"))))
    assert main(["run", "--onboard", "--port", "loop://", "--checkpoint", str(host)]) == 2
    assert "a checkpoint of the host's agent (neotaxis run), not an onboard robot's" in capsys.readouterr().err
