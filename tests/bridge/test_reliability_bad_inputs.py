"""Reliability: bad input at every command is one line on stderr naming the file, key or flag, and exit 2.

A table per command (``run``, ``emulate``, ``demo``, ``experiment``, ``replay``, ``figure1``) of inputs a user
or an attacker gives: settings that would make the robot unsafe or the link unusable (a turning rate near 0,
baud rates and timeouts no line or timer takes), values no float or timer holds, documents nested past any
parser, scenario files that are empty, unknown, or out of every range, ports that can never be serial ports.
Each runs in this process, with the command's work replaced by a failure (an input that got through would
reach it): so a case is refused before anything starts (no port opened, no emulator, no simulation), at once.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from bridge.cli import main

TABLE1 = Path(__file__).resolve().parents[2] / "sims" / "scenarios" / "table1.toml"
NESTED = "[" * 3000 + "]" * 3000


def scenario(tmp_path: Path, old: str, new: str) -> str:
    """The shipped Table 1 scenario with ``old`` (which must be in it) replaced by ``new``, as a file."""
    text = TABLE1.read_text()
    assert old in text, old
    path = tmp_path / "scenario.toml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


def config(tmp_path: Path, text: str) -> str:
    path = tmp_path / "settings.toml"
    path.write_text(text)
    return str(path)


Argv = Callable[[Path], list[str]]
#: per command: (id, the arguments given the test's folder, what the one line must say; ``{tmp}``: the folder)
Case = tuple[str, Argv, str]

RUN: list[Case] = [
    ("a network that runs on the chip", lambda t: ["--network", "onboard-som"],
     "system.network: expected a network the host runs (som, tkm, kmeans, gas, gwr), got 'onboard-som'"),
    ("the host's network for the onboard robot", lambda t: ["--onboard", "--forgetting", "off"],
     "--onboard: the robot's own parameter block sets its network and forgetting"),
    ("turn rate near 0", lambda t: ["--config", config(t, "[agent]\nturn_rate_dps = 1e-300\n")],
     ("configuration file '{tmp}/settings.toml': agent.turn_rate_dps: expected a number (float) from 1 to 36000, "
      "got 1e-300 (the robot's turning rate times a turn")),
    ("the smallest float as a turn rate", lambda t: ["--set", "agent.turn_rate_dps=5e-324"],
     "--set: agent.turn_rate_dps: expected a number (float) from 1 to 36000, got 5e-324"),
    ("a baud rate no line takes", lambda t: ["--config", config(t, "[daemon]\nbaudrate = " + "1" + "0" * 30 + "\n")],
     "daemon.baudrate: expected an integer from 1200 to 4000000, got 1" + "0" * 30 + " (below 1200 baud"),
    ("a baud rate too slow for a frame a period", lambda t: ["--set", "daemon.baudrate=300"],
     "--set: daemon.baudrate: expected an integer from 1200 to 4000000, got 300"),
    ("an infinite read timeout", lambda t: ["--config", config(t, "[link]\nread_timeout_s = inf\n")],
     "link.read_timeout_s: expected a number (float) in (0, 1], got inf (float)"),
    ("a read timeout no timer holds", lambda t: ["--config", config(t, "[link]\nread_timeout_s = 1e300\n")],
     "link.read_timeout_s: expected a number (float) in (0, 1], got 1e+300 (one wait for bytes"),
    ("a handshake timeout no timer holds", lambda t: ["--set", "link.handshake_timeout_s=1e300"],
     "--set: link.handshake_timeout_s: expected a number (float) in (0, 600], got 1e+300"),
    ("an open timeout of forever", lambda t: ["--set", "link.open_timeout_s=1e300"],
     "--set: link.open_timeout_s: expected a number (float) in (0, 86400], got 1e+300"),
    ("a link that never goes down", lambda t: ["--set", "link.down_after_s=1e300"],
     "--set: link.down_after_s: expected a number (float) in (0, 60], got 1e+300"),
    ("a value nested past any parser", lambda t: ["--config", config(t, f"[agent]\nsettle = {NESTED}\n")],
     "configuration file '{tmp}/settings.toml': not valid TOML: nested too deeply"),
    ("a --set nested past any parser", lambda t: ["--set", f"agent.settle={NESTED}"], "nested too deeply"),
    ("a seed beyond 64 bits", lambda t: ["--config", config(t, "[daemon]\nseed = 100000000000000000000000\n")],
     "daemon.seed: expected an integer from -2**63 to 2**63 - 1, got 100000000000000000000000"),
    ("NaN checkpoint period", lambda t: ["--checkpoint-every", "nan"],
     "--checkpoint-every: daemon.checkpoint_every: expected a number (float) > 0, got nan"),
    ("a folder as the configuration", lambda t: ["--config", str(t)], "configuration file '{tmp}': cannot be read"),
    ("a configuration that is not there", lambda t: ["--config", str(t / "none.toml")],
     "configuration file '{tmp}/none.toml': not found"),
    ("an unknown table", lambda t: ["--config", config(t, "[deamon]\nport = 'x'\n")],
     "deamon: unknown table; valid tables: daemon, link, system, agent"),
    ("no steps", lambda t: ["--steps", "0"], "--steps: expected a positive number of cycles, got 0"),
    ("a turn that never starts", lambda t: ["--config", config(t, "[agent]\nturn_speed = 0\n")],
     "configuration file '{tmp}/settings.toml': agent: turn_speed must be in (0, 1], got 0.0"),
]
EMULATE: list[Case] = [
    ("an empty scenario", lambda t: ["--scenario", config(t, "")],
     "scenario file '{tmp}/settings.toml': world: missing table; the file needs world, timing, kinds, experiment"),
    ("/dev/null as the scenario", lambda t: ["--scenario", "/dev/null"], "scenario file '/dev/null': world: missing table"),
    ("a scenario without [timing]", lambda t: ["--scenario", scenario(t, "[timing]", "[timings]")],
     "scenario file '{tmp}/scenario.toml': timing: missing table; the file needs world, timing, kinds, experiment"),
    ("an unknown key", lambda t: ["--scenario", scenario(t, "noise_lsb = 1.0", "noise = 1.0")],
     "world.noise: unknown key; valid keys: sample_period, sample_jitter, noise_lsb"),
    ("a NaN bearing", lambda t: ["--scenario", scenario(t, 'relative_deg = 90.0', 'relative_deg = nan')],
     "experiment.0.stages.0.relative_deg: expected a number (float)"),
    ("no stages", lambda t: ["--set", "experiment.0.stages=[]"],
     "--set: experiment.0.stages: expected a list of at least one item, got []"),
    ("a lead-in before the start", lambda t: ["--scenario", scenario(t, "lead_in = 3.025", "lead_in = -1")],
     "timing.lead_in: expected a number (float) from 0 to 3600, got -1"),
    ("a light at the end of the universe", lambda t: ["--set", "world.distance=1e308"],
     "--set: world.distance: expected a number (float) in (0, 1000], got 1e+308 (metres"),
    ("a sample period of nothing", lambda t: ["--set", "world.sample_period=1e-300"],
     "--set: world.sample_period: expected a number (float) from 0.001 to 10, got 1e-300"),
    ("a stage of forever", lambda t: ["--set", "timing.stage=1e300"],
     "--set: timing.stage: expected a number (float) in (0, 3600], got 1e+300"),
    ("a scenario nested past any parser", lambda t: ["--scenario", config(t, f"[world]\nnoise_lsb = {NESTED}\n")],
     "not valid TOML: nested too deeply"),
    ("a speed no machine gives", lambda t: ["--speed", "1000"], "--speed: expected a positive finite number up to 32, got 1000.0"),
    ("a NaN speed", lambda t: ["--speed", "nan"], "--speed: expected a positive finite number up to 32, got nan"),
    ("a throttle of 0", lambda t: ["--throttle", "0"], "--throttle: expected a positive finite number up to 32, got 0.0"),
    ("a baud rate of 0", lambda t: ["--baud", "0"], "--baud: expected an integer from 1200 to 4000000, got 0"),
    ("a baud rate no line takes", lambda t: ["--baud", "1" + "0" * 30], "--baud: expected an integer from 1200 to 4000000"),
    ("a reset never", lambda t: ["--faults", "reset=inf"], "--faults: reset is a positive number of seconds, got inf"),
    ("a NaN disconnect", lambda t: ["--faults", "disconnect=nan"], "--faults: disconnect is a positive number of seconds"),
    ("no such experiment", lambda t: ["--experiment", "9"], "no experiment 9; experiments: [1, 2, 3]"),
    ("a seed beyond 64 bits", lambda t: ["--seed", str(2**63)], "--seed: expected an integer from -2**63 to 2**63 - 1"),
]
DEMO: list[Case] = [
    ("a speed of 0", lambda t: ["--speed", "0"], "--speed: expected a positive finite number up to 32, got 0.0"),
    ("a negative throttle", lambda t: ["--throttle", "-1"], "--throttle: expected a positive finite number up to 32"),
    ("an empty scenario", lambda t: ["--scenario", config(t, "")], "world: missing table"),
    ("a window that is no number", lambda t: ["--set", "timing.window=abc"],
     "--set: timing.window: expected a number (float) in (0, 3600], got 'abc' (str)"),
    ("turn rate near 0", lambda t: ["--set", "agent.turn_rate_dps=1e-300"],
     "--set: agent.turn_rate_dps: expected a number (float) from 1 to 36000, got 1e-300"),
    ("a baud rate no line takes", lambda t: ["--config", config(t, "[daemon]\nbaudrate = 1e30\n")],
     "daemon.baudrate: expected an integer from 1200 to 4000000, got 1e+30 (float)"),
]
EXPERIMENT: list[Case] = [
    ("a tau that is no number", lambda t: ["table1", "--set", "system.tau=abc"],
     "--set: system.tau: expected a number (float), got 'abc' (str)"),
    ("a light at the end of the universe", lambda t: ["table1", "--set", "world.distance=1e308"],
     "--set: world.distance: expected a number (float) in (0, 1000], got 1e+308"),
    ("no stages", lambda t: ["table1", "--set", "experiment.1.stages=[]"],
     "--set: experiment.1.stages: expected a list of at least one item, got []"),
    ("an empty scenario", lambda t: ["table1", "--scenario", config(t, "")], "world: missing table"),
    ("no seeds", lambda t: ["table1", "--seeds", "0"], "--seeds must be >= 1, got 0"),
    ("values the system refuses together", lambda t: ["table1", "--set", "system.tau=0", "--config",
     config(t, "[system]\nalpha = 1\n")], "configuration file '{tmp}/settings.toml', --set: system: tau: expected"),
    ("no jitter", lambda t: ["patterns", "--set", "timing.jitter=[]"],
     "--set: timing.jitter: expected a list of at least one item, got []"),
    ("a pattern segment of forever", lambda t: ["patterns", "--set", "timing.segment=1e300"],
     "--set: timing.segment: expected a number (float) in (0, 3600], got 1e+300"),
]
REPLAY: list[Case] = [
    ("a log that is not there", lambda t: [str(t / "none.jsonl")], "{tmp}/none.jsonl: cannot be read"),
    ("a log that is not JSON", lambda t: [config(t, "not json\n{}\n")], "{tmp}/settings.toml:1: not a JSON object"),
    ("a folder as the log", lambda t: [str(t)], "{tmp}: cannot be read"),
    ("a tau that is no number", lambda t: [config(t, "{}\n"), "--set", "system.tau=abc"],
     "--set: system.tau: expected a number (float), got 'abc' (str)"),
]
FIGURE1: list[Case] = [
    ("an output folder that cannot be made", lambda t: ["--out", "/proc/neotaxis/figure1"],
     "--out /proc/neotaxis/figure1: cannot be written"),
]


def csv(tmp_path: Path, text: str) -> str:
    path = tmp_path / "readings.csv"
    path.write_text(text)
    return str(path)


DETECT: list[Case] = [
    ("a cell that is no number", lambda t: [csv(t, "a,b\n1,x\n")], "readings.csv:2: column 'b': expected a number, got 'x'"),
    ("a column that is not there", lambda t: [csv(t, "a,b\n1,2\n"), "--column", "zz"], "no column 'zz'; columns: a, b"),
    ("times that go back", lambda t: [csv(t, "t,v\n2,1\n1,2\n"), "--time-column", "t"],
     "column 't': expected times that do not decrease, got '1' after '2'"),
    ("a file that is not there", lambda t: [str(t / "missing.csv")], "missing.csv: cannot be read as CSV"),
    ("a setting of the wrong type", lambda t: [csv(t, "a\n1\n"), "--set", "detector.tau=abc"],
     "--set: detector.tau: expected a number (float), got 'abc' (str)"),
]

PROGRAM: list[Case] = [
    ("no port", lambda t: [], "no port: give --port URL (or --dry-run)"),
    ("turn times that are not four", lambda t: ["--turn-ms", "0,471,x,-471"], "--turn-ms: expected four integers"),
    ("a turn time too long", lambda t: ["--turn-ms", "0,40000,0,0"], "turn_ms: expected 4 integers in -30000..30000"),
    ("a seed no generator takes", lambda t: ["--seed", str(2**64)], "--seed: expected an integer from -2**63"),
    ("a baud rate no port goes at", lambda t: ["--baud", "0"], "--baud: expected an integer from 1200 to 4000000"),
]

DETECT_BENCHMARK: list[Case] = [
    ("a folder with no labels", lambda t: [str(t)], "combined_windows.json': cannot be read as JSON"),
    ("a setting of the wrong type", lambda t: [str(t), "--set", "detector.tau=abc"],
     "--set: detector.tau: expected a number (float), got 'abc' (str)"),
]


@pytest.fixture
def nothing_starts(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Every command's work fails the test if reached (a bad input got through); signal handlers restored."""

    def reached(*args: object, **kwargs: object) -> None:
        pytest.fail("the input was accepted: the command went on to run")

    import subprocess

    import bridge.daemon
    import bridge.emulator.emulator
    import bridge.serial_robot
    import sims.experiments.cli

    monkeypatch.setattr(bridge.daemon, "open_robot", reached)
    monkeypatch.setattr(bridge.serial_robot, "SerialRobot", reached)  # neotaxis program's robot
    monkeypatch.setattr(subprocess, "Popen", reached)  # the demo's emulated robot
    monkeypatch.setattr(bridge.emulator.emulator.Emulator, "run", reached)
    monkeypatch.setattr(sims.experiments.cli, "_run", reached)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in handlers.items():
            signal.signal(s, handler)


def refused(capsys: pytest.CaptureFixture[str], argv: list[str], says: str) -> None:
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err  # one line
    assert says in err, err


def cases(command: str, table: list[Case]) -> pytest.MarkDecorator:
    return pytest.mark.parametrize(("argv", "says"), [(c[1], c[2]) for c in table], ids=[f"{command}: {c[0]}" for c in table])


@cases("run", RUN)
def test_run_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["run", "--port", str(tmp_path / "robot"), *argv(tmp_path)], says.format(tmp=tmp_path))


@cases("emulate", EMULATE)
def test_emulate_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["emulate", "--tcp", "127.0.0.1:0", *argv(tmp_path)], says.format(tmp=tmp_path))


@cases("demo", DEMO)
def test_demo_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["demo", *argv(tmp_path)], says.format(tmp=tmp_path))


@cases("experiment", EXPERIMENT)
def test_experiment_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["experiment", *argv(tmp_path)], says.format(tmp=tmp_path))


@cases("replay", REPLAY)
def test_replay_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["replay", *argv(tmp_path)], says.format(tmp=tmp_path))


@cases("figure1", FIGURE1)
def test_figure1_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["figure1", *argv(tmp_path)], says.format(tmp=tmp_path))


@cases("detect", DETECT)
def test_detect_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["detect", *argv(tmp_path)], says)


@cases("detect-benchmark", DETECT_BENCHMARK)
def test_detect_benchmark_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["detect-benchmark", *argv(tmp_path)], says)


@cases("program", PROGRAM)
def test_program_refuses_bad_input_in_one_line(
    argv: Argv, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], nothing_starts: None
) -> None:
    refused(capsys, ["program", *argv(tmp_path)], says)


def test_every_command_has_a_table() -> None:
    from bridge.cli import COMMANDS

    tables = {
        "run": RUN,
        "emulate": EMULATE,
        "demo": DEMO,
        "experiment": EXPERIMENT,
        "replay": REPLAY,
        "figure1": FIGURE1,
        "detect": DETECT,
        "detect-benchmark": DETECT_BENCHMARK,
        "program": PROGRAM,
    }
    assert set(COMMANDS) <= set(tables), set(COMMANDS) - set(tables)
