"""``neotaxis demo``: Experiment 1 of the paper's Table 1, end to end through the serial path, with no hardware.

::

    neotaxis demo [--json] [--speed N] [--network som|tkm|kmeans|ng] [--forgetting on|off]
                  [--scenario FILE] [--config FILE.toml] [--set KEY=VALUE ...] [--seed N]
                  [--log FILE.jsonl] [--record FILE.jsonl] [--hc11 [--onboard]] [--throttle N]

``--throttle N`` slows the emulated robot on purpose (``neotaxis emulate --throttle``: a busy machine).
With ``--hc11`` the robot is the 68HC11 firmware on the emulated board (``neotaxis emulate --hc11``)
at ``--speed`` :data:`HC11_SPEED` by default, and stderr also gets the line
``firmware sha256=<hex> instructions=<n> cycles=<n>``: the SHA-256 of the image's data bytes in address
order, and the instructions and E-clock cycles the emulated chip executed (from the emulator's
``--report``).

With ``--hc11 --onboard`` the robot is the onboard image (``neotaxis emulate --hc11 --onboard``,
``docs/onboard.md``): every decision and every turn is the emulated chip's own, with its EEPROM set for
``--network`` (``som``, the default here, ``kmeans`` or ``tkm``), ``--forgetting`` and ``--seed``; no host
commands it. The
turns are read off the emulator's record (a turn starts where its wheels start and ends where they stop)
and scored by the same rule.

The demo orchestrates; the emulator lays the world out:

1. Starts the emulated robot as a process of its own (``neotaxis emulate --pty --layout chain --record
   ... --report ...``) in Experiment 1's light world, robot time running ``--speed`` times the wall
   clock (default :data:`DEFAULT_SPEED`: the 43 s of the experiment take about 22 s, the whole demo about
   30 s). Faster clocks work too, but the host's delays grow with them in robot time: a wheel command
   that leaves late makes an open-loop turn long or short, so on a busy machine turns land less well
   above about 4.
2. Runs the daemon's loop (:class:`bridge.daemon.Daemon`) against it through the real serial path
   (a pseudo-terminal, protocol v1 at 9600 baud in robot time) until the experiment's end. The
   agent's turning rate is the emulated robot's (from the scenario's wheel base and top speed) unless
   the settings give ``agent.turn_rate_dps``.
3. Scores each stage with the experiments' rule (:mod:`sims.experiments.scoring`) from the
   EMULATOR's recorded true heading, not from what the daemon believes: the stage's first
   comparator-driven turn that starts within ``timing.window`` of its event is a ``turn`` if it ends
   within ``timing.tolerance_deg`` of the light switched at that event, ``other`` if it ends anywhere
   else, and without one the stage is ``none``.

The lights' layout is the emulator's ``--layout chain`` (:func:`sims.scenario.fixed_lights`): the
emulated world keeps each light where it is put (it does not move lights with the robot, as the
simulator's Table 1 runs do), so each light switched on stands ``relative_deg`` further round from the
light before it, as a lab would lay Experiment 1 out. With the shipped scenario that is A at 90
degrees, B at 180 and C at 270: a robot that faced each light in turn meets the next one on its left
sensor, as in the paper. Light bearings for scoring are taken from the origin (turns are made in place).

The lights' timing: the lead-in is moved half a sample period off the robot's sampling grid
(:func:`off_the_grid`, handed to the emulator as ``--set timing.lead_in=...``), so that no flash edge
coincides with a sample.

Settings (:mod:`sims.settings`): ``--config`` and ``--set`` as for ``neotaxis run``; scenario keys
(``--set world.noise_lsb=2``) go to the emulator's world and to the scoring alike. ``--network``,
``--forgetting`` and ``--seed`` are ``system.network``, ``system.forgetting`` and ``daemon.seed``
(the seed of the filters and of the emulated world's noise); ``--log`` is the daemon's telemetry
(``daemon.log``). The demo's robot is its own emulator and it keeps no checkpoint, so ``daemon.port``,
``daemon.baudrate``, ``daemon.checkpoint`` and ``daemon.checkpoint_every``, when given, are named on
stderr as not used.

Output: a table on stderr, one row per stage (expected action, observed action, heading change,
frames received) and a summary line; with ``--json`` stdout holds only JSON: a list, one object per
stage, with ``stage``, ``name``, ``expected`` (``"turn"`` or ``"none"``), ``observed`` (``"turn"``,
``"none"`` or ``"other"``), ``heading_change_deg`` (the signed change of true heading over the
stage's first comparator-driven turn, in ``(-180, 180]``, ``null`` if none) and ``frames_received``
(sensor frames the daemon decoded from the stage's event to the next). Exit status 0 once the run
is complete (whatever it observed), 1 if the emulated robot could not be started or reached, 2 for
bad arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import select
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO, Any, TextIO

from neotorch.angles import wrap_angle
from sims.settings import Assignment, Resolved, Settings

__all__ = [
    "DEFAULT_SPEED",
    "StageResult",
    "configure",
    "emulator_report",
    "off_the_grid",
    "run",
    "run_demo",
    "score",
    "settled_headings",
]

#: Robot seconds per wall-clock second by default: Experiment 1's 43 s take about 22 s.
DEFAULT_SPEED = 2.0
#: Robot seconds per wall-clock second with ``--hc11``: the emulated chip runs about 1.5 times real time.
HC11_SPEED = 1.0
#: Wall seconds the onboard demo waits for the emulated robot's time to advance before giving up.
STALL_S = 60.0
#: How long the emulated robot may take to start and print its port.
START_TIMEOUT_S = 60.0
#: The daemon's settings the demo has no use for: its robot is its own emulator, and it keeps no checkpoint.
UNUSED = ("daemon.port", "daemon.baudrate", "daemon.checkpoint", "daemon.checkpoint_every")
#: The settings ``--onboard`` passes on to the chip (its parameter block); the others are not used.
ONBOARD_SET = ("system.network", "system.forgetting")


@dataclass(frozen=True)
class StageResult:
    """One stage of the demo, as printed (the JSON object's fields)."""

    stage: int
    name: str
    expected: str
    observed: str
    heading_change_deg: float | None
    frames_received: int


def off_the_grid(lead_in: float, sample_period: float) -> float:
    """``lead_in`` moved to half a sample period after a sampling instant (3.0 s becomes 3.025 s at 20 Hz).

    The lights' switch-ons and flash edges then fall between the robot's samples, never on them: a
    flash edge at a sampling instant is decided by rounding (see :mod:`sims.lights`), and the emulated
    robot's clock rounds differently from sample to sample, which would make a regular flash look
    irregular.

    >>> off_the_grid(3.0, 0.05), off_the_grid(3.025, 0.05), off_the_grid(3.04, 0.05)
    (3.025, 3.025, 3.025)
    """
    return round((math.floor(lead_in / sample_period + 1e-9) + 0.5) * sample_period, 9)


def settled_headings(records: Sequence[dict[str, Any]]) -> dict[int, float]:
    """Robot ms of each recorded frame -> the true heading at the first recorded frame at or after it
    with both wheels stopped (the heading the robot comes to rest at); frames after the last stop are left out.

    >>> rows = [{"t": 0.0, "heading_deg": 0.0, "wheels": [0, 0]}, {"t": 0.05, "heading_deg": 5.0, "wheels": [-1, 1]},
    ...         {"t": 0.1, "heading_deg": 9.0, "wheels": [0, 0]}, {"t": 0.15, "heading_deg": 9.0, "wheels": [-1, 1]}]
    >>> settled_headings(rows)
    {100: 9.0, 50: 9.0, 0: 0.0}
    """
    settled: dict[int, float] = {}
    rest: float | None = None
    for record in reversed(records):
        if not any(record["wheels"]):
            rest = float(record["heading_deg"])
        if rest is not None:
            settled[round(float(record["t"]) * 1000)] = rest
    return settled


def score(
    stages: Sequence[Any],
    light_bearings_deg: Sequence[float],
    frames: Sequence[tuple[int, bool, bool]],
    headings: dict[int, float],
    *,
    forgetting: bool,
    window: float,
    tolerance_deg: float,
    end_ms: int,
) -> list[StageResult]:
    """Score every stage from the daemon's turns and the emulator's true headings, by the experiments' rule.

    Args:
        stages: the variant's :class:`~sims.scenario.Stage` s.
        light_bearings_deg: each light's bearing from the origin, degrees.
        frames: per frame the daemon handled, in order: ``(robot_ms, turn started, turn done)``.
        headings: robot ms -> the true heading (degrees) the robot comes to rest at, from the emulator's
            record (:func:`settled_headings`): a turn ends where the robot stopped, which is a
            command's latency after the frame at which the agent stopped it.
        forgetting: which of a stage's expectations applies.
        window, tolerance_deg: the scoring rule's (``[timing]``).
        end_ms: robot time of the experiment's end (the last stage's frames count up to it).

    A frame with no recorded heading (it never came from the emulator) cannot have been the start
    or end of a turn the emulator made, and is left out of the turns.
    """
    import torch

    from sims.experiments.scoring import first_turn, observe, turns_of

    known = [f for f in frames if f[0] in headings]
    time_s = torch.tensor([[ms / 1000] for ms, _, _ in known], dtype=torch.float64).reshape(-1, 1)
    started = torch.tensor([[s] for _, s, _ in known], dtype=torch.bool).reshape(-1, 1)
    done = torch.tensor([[d] for _, _, d in known], dtype=torch.bool).reshape(-1, 1)
    heading = torch.tensor([headings[ms] for ms, _, _ in known], dtype=torch.float64)
    bearings = torch.tensor(list(light_bearings_deg), dtype=torch.float64)
    offsets = torch.deg2rad(wrap_angle(bearings[None, :] - heading[:, None], 360.0)).unsqueeze(1)
    turns = turns_of(time_s, started, done, offsets)[0] if known else []
    heading_at = {round(ms / 1000, 6): headings[ms] for ms, _, _ in known}
    results = []
    for k, stage in enumerate(stages):
        stop_s = stages[k + 1].time if k + 1 < len(stages) else end_ms / 1000
        observed = observe(turns, event=stage.time, window=window, light=stage.light, tolerance_deg=tolerance_deg)
        first = first_turn(turns, event=stage.time, window=window)
        change = None
        if first is not None:
            change = round(wrap_angle(heading_at[round(first.end, 6)] - heading_at[round(first.start, 6)], 360.0), 2)
        received = sum(1 for ms, _, _ in frames if stage.time <= ms / 1000 < stop_s)
        expected = stage.expected["on" if forgetting else "off"]
        results.append(StageResult(stage.number, stage.name, expected, observed, change, received))
    return results


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis demo``."""
    from bridge.daemon import add_agent_flags
    from sims.settings import add_settings_flags

    add_agent_flags(parser)
    add_settings_flags(parser, scenario=True)
    parser.add_argument("--json", action="store_true", help="print only JSON on stdout (the table goes to stderr)")
    parser.add_argument(
        "--speed",
        type=float,
        default=None,
        help=f"robot seconds per wall-clock second (default {DEFAULT_SPEED:g}; {HC11_SPEED:g} with --hc11)",
    )
    parser.add_argument("--scenario", type=Path, metavar="FILE", help="scenario TOML (default: sims/scenarios/table1.toml)")
    parser.add_argument("--seed", type=int, help="seeds the emulated world's noise and the filters, daemon.seed (0)")
    parser.add_argument("--log", type=Path, metavar="FILE.jsonl", help="also keep the daemon's telemetry, daemon.log")
    parser.add_argument("--record", type=Path, metavar="FILE.jsonl", help="also keep the emulator's ground truth")
    parser.add_argument(
        "--hc11", action="store_true", help="the robot is the 68HC11 firmware on the emulated board (emulate --hc11)"
    )
    parser.add_argument(
        "--onboard", action="store_true", help="with --hc11: the onboard image decides and turns (docs/onboard.md)"
    )
    parser.add_argument(
        "--throttle", type=float, metavar="N", help="slow the emulated robot on purpose (emulate --throttle N)"
    )


def _first_line(process: subprocess.Popen[str], timeout_s: float, errors: Path) -> str:
    """The port the emulator printed; if it printed none, why (the last line of its stderr, in ``errors``)."""
    if process.stdout is None:
        raise RuntimeError("the emulator's stdout is not a pipe")
    ready, _, _ = select.select([process.stdout], [], [], timeout_s)
    line = process.stdout.readline().strip() if ready else ""
    if line:
        return line
    if not ready:
        raise RuntimeError(f"the emulated robot printed no port within {timeout_s:g} s")
    try:
        status = process.wait(10)  # its stdout ended: it is exiting
    except subprocess.TimeoutExpired:
        status = None
    said = errors.read_text(encoding="utf-8", errors="replace").strip().splitlines()
    raise RuntimeError(
        f"the emulated robot exited (status {status}) without printing its port: {said[-1] if said else 'it said nothing'}"
    )


def _stop(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        process.terminate()
    try:
        process.wait(10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def run_demo(
    settings: Settings,
    *,
    speed: float,
    scenario: Path | None,
    overrides: Sequence[Assignment] = (),
    progress: IO[str],
    record: Path | None = None,
    hc11: bool = False,
    onboard: bool = False,
    throttle: float | None = None,
    turn_rate_given: bool = False,
) -> list[StageResult]:
    """Run the demo (see the module docstring) and return its stages; ``progress`` gets what happens.

    Args:
        settings: the daemon's (``daemon.seed`` seeds the filters and the emulated world; ``daemon.log``
            keeps the telemetry).
        scenario, overrides: the scenario file (``None``: the shipped one) and its ``--set`` values.
        turn_rate_given: ``settings.agent.turn_rate_dps`` was given; otherwise the emulated robot's is used.
        onboard: the onboard image decides (with ``hc11``); the demo only waits for the experiment's end.
    """
    from bridge.emulator.hc11 import firmware_line
    from bridge.telemetry import read_records
    from sims.drive import DifferentialDrive
    from sims.scenario import fixed_lights, load_scenario
    from sims.settings import assignment

    loaded = load_scenario(scenario, overrides)
    lead_in = off_the_grid(float(loaded.timing["lead_in"]), float(loaded.world["sample_period"]))
    overrides = [*overrides, assignment(f"timing.lead_in={lead_in!r}")]
    variant = next(v for v in load_scenario(scenario, overrides).variants() if v.experiment == 1)
    world, timing = loaded.world, loaded.timing
    if not turn_rate_given:
        drive = DifferentialDrive(wheel_base=world["wheel_base"], max_speed=world["max_speed"])
        turn_rate_dps = math.degrees(drive.nominal_turn_rate) * settings.agent.turn_speed
        settings = replace(settings, agent=replace(settings.agent, turn_rate_dps=turn_rate_dps))
    seed = settings.daemon.seed
    with tempfile.TemporaryDirectory(prefix="neotaxis-demo-") as folder:
        record = record or Path(folder) / "emulator.jsonl"
        report = Path(folder) / "emulator.json"
        command = [
            sys.executable, "-m", "bridge", "emulate", "--pty", "--layout", "chain", "--experiment", "1",
            "--record", str(record), "--report", str(report), "--speed", f"{speed:g}", "--seed", str(seed),
        ] + (["--scenario", str(scenario)] if scenario is not None else [])  # fmt: skip
        command += [part for one in overrides for part in ("--set", one.text)] + (["--hc11"] if hc11 else [])
        if onboard:
            on = "on" if settings.system.forgetting else "off"
            command += ["--onboard", "--network", settings.system.network, "--forgetting", on]
        command += [f"--throttle={throttle:g}"] if throttle is not None else []
        root = str(Path(__file__).resolve().parent.parent)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
        print(f"neotaxis demo: starting the emulated robot ({' '.join(command[1:])})", file=progress)
        errors_file = Path(folder) / "emulator.stderr"
        log = settings.daemon.log
        with errors_file.open("w") as errors, _maybe_open(Path(log) if log is not None else None) as log_file:
            process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=errors, text=True, env=env)
            try:
                port = _first_line(process, START_TIMEOUT_S, errors_file)
                if onboard:
                    print(
                        f"neotaxis demo: the onboard chip decides ({settings.system.network}, forgetting "
                        f"{'on' if settings.system.forgetting else 'off'}); Experiment 1 takes {variant.end:g} s "
                        "of robot time",
                        file=progress,
                    )
                    frames = turns_in_record(_wait_for_robot_time(record, variant.end, speed, process))
                else:
                    frames = _run_daemon(settings, port, round(variant.end * 1000), log_file, progress)
            finally:
                _stop(process)
        headings = settled_headings(list(read_records(record)))
        said = emulator_report(report, errors_file)
        robot_time = said["robot"]
        print(
            f"neotaxis demo: the emulated robot ran {robot_time['robot_s']:.3f} s of robot time, behind the wall "
            f"clock {robot_time['behind_s']:.3f} s in {robot_time['slips']} slips",
            file=progress,
        )
        if hc11:
            firmware = said["firmware"]
            print(firmware_line(firmware), file=progress)
            headroom = "inf" if firmware["headroom"] is None else f"{firmware['headroom']:.2f}"
            print(f"neotaxis demo: the emulated 68HC11 can run {headroom} times real time here", file=progress)
    return score(
        variant.stages,
        [float(light.bearing_deg or 0.0) for light in fixed_lights(variant, "chain")],
        frames,
        headings,
        forgetting=settings.system.forgetting,
        window=float(timing["window"]),
        tolerance_deg=float(timing["tolerance_deg"]),
        end_ms=round(variant.end * 1000),
    )


def _run_daemon(
    settings: Settings, port: str, end_ms: int, log_file: TextIO | None, progress: IO[str]
) -> list[tuple[int, bool, bool]]:
    """The daemon's loop against the robot on ``port`` until robot time ``end_ms``; per frame it handled
    ``(robot_ms, a comparator turn started, one ended)``."""
    from bridge.daemon import Daemon, build_agent, open_robot
    from bridge.telemetry import TelemetryLog

    frames: list[tuple[int, bool, bool]] = []
    settings = replace(settings, daemon=replace(settings.daemon, port=port))
    robot = open_robot(settings)
    print(
        f"neotaxis demo: robot on {port}; network {settings.system.network}, forgetting "
        f"{'on' if settings.system.forgetting else 'off'}; Experiment 1 takes {end_ms / 1000:g} s of "
        "robot time",
        file=progress,
    )
    agent = build_agent(settings, robot.sensors, robot.sensor_bearings)
    daemon = Daemon(
        robot,
        agent,
        TelemetryLog(log_file),
        on_step=lambda sample, step: frames.append(
            (sample.robot_ms, bool(step.turn[0] != 0), bool(step.turn_done[0]))
        ),
    )
    start = time.monotonic()
    try:
        daemon.run(until_robot_ms=end_ms)
    finally:
        daemon.close()
    print(
        f"neotaxis demo: {daemon.frames_handled} frames in {time.monotonic() - start:.1f} s, "
        f"{daemon.decisions} decisions; link counters {_drops(daemon.counters())}",
        file=progress,
    )
    return frames


def turns_in_record(records: Sequence[dict[str, Any]]) -> list[tuple[int, bool, bool]]:
    """Per recorded frame ``(robot_ms, a turn started, a turn ended)``, read off the wheels: a turn starts at
    the last frame before they move (the sample the chip decided on) and ends at the first with them stopped.

    >>> turns_in_record([{"t": 0.0, "wheels": [0, 0]}, {"t": 0.05, "wheels": [-1, 1]}, {"t": 0.1, "wheels": [0, 0]}])
    [(0, True, False), (50, False, False), (100, False, True)]
    """
    moving = [any(record["wheels"]) for record in records]
    return [
        (
            round(float(record["t"]) * 1000),
            not moving[k] and k + 1 < len(moving) and moving[k + 1],
            k > 0 and moving[k - 1] and not moving[k],
        )
        for k, record in enumerate(records)
    ]


def _wait_for_robot_time(
    record: Path, end_s: float, speed: float, process: subprocess.Popen[str]
) -> list[dict[str, Any]]:
    """The emulator's record once its robot time reaches ``end_s`` (the chip runs alone meanwhile). A busy
    machine slows the board down, which only takes longer; a robot time that stops advancing is an error.

    Raises:
        RuntimeError: the emulator exits first, or its robot time does not advance for :data:`STALL_S`.
    """
    from bridge.telemetry import read_records

    reached, since = -1.0, time.monotonic()
    while True:
        if process.poll() is not None:
            raise RuntimeError(f"the emulated robot exited (status {process.returncode}) before the experiment's end")
        rows = list(read_records(record)) if record.exists() else []
        now = float(rows[-1]["t"]) if rows else -1.0
        if now >= end_s:
            return rows
        if now > reached:
            reached, since = now, time.monotonic()
        elif time.monotonic() - since > STALL_S:
            raise RuntimeError(f"the emulated robot's time stopped at {max(reached, 0):g} s for {STALL_S:g} s")
        time.sleep(max(0.2, min(2.0, 0.05 / speed * 10)))


def emulator_report(path: Path, errors: Path) -> dict[str, Any]:
    """The emulator's ``--report``; if it wrote none, why (the last line of its stderr)."""
    try:
        report: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        said = errors.read_text(encoding="utf-8", errors="replace").strip().splitlines()
        raise RuntimeError(
            f"the emulated robot wrote no report ({error}): {said[-1] if said else 'it said nothing'}"
        ) from error
    return report


@contextmanager
def _maybe_open(path: Path | None) -> Iterator[TextIO | None]:
    if path is None:
        yield None
        return
    with path.open("w", encoding="utf-8") as handle:
        yield handle


def _drops(counters: dict[str, int]) -> str:
    keys = ("crc_errors", "framing_errors", "oversize", "unknown_type", "seq_gaps", "reconnects")
    return ", ".join(f"{key} {counters[key]}" for key in keys)


def table(results: Sequence[StageResult]) -> str:
    """The human-readable table of the stages, with a summary line."""
    lines = [f"{'stage':<24} {'paper':<6} {'robot':<6} {'heading change':>14} {'frames':>7}"]
    for r in results:
        change = "-" if r.heading_change_deg is None else f"{r.heading_change_deg:+.1f} deg"
        mark = "" if r.observed == r.expected else "   <- differs from the paper"
        lines.append(
            f"{f'{r.stage} {r.name}':<24} {r.expected:<6} {r.observed:<6} {change:>14} {r.frames_received:>7}{mark}"
        )
    matched = sum(r.observed == r.expected for r in results)
    lines.append(f"{matched} of {len(results)} stages as in the paper's Table 1 (Experiment 1)")
    return "\n".join(lines)


def _onboard_network(resolved: Resolved, onboard: bool) -> Resolved:
    """``resolved`` with the chip's network for ``--onboard`` (``onboard-kmeans`` is ``kmeans`` there; none
    given: ``som``, the chip's network that matches its float network in every row of Table 1).

    Raises:
        ValueError: ``--onboard`` with a network the chip does not run, or a chip's network without it.
    """
    from neotorch.neotaxis import network

    name = resolved.settings.system.network if "system.network" in resolved.given or not onboard else "som"
    chip = network(name).onboard
    if onboard:
        if chip is None and name not in ("som", "kmeans", "tkm"):
            raise ValueError(f"--onboard runs som, kmeans or tkm, got network {name!r}")
        system = replace(resolved.settings.system, network=chip or name)
        return resolved._replace(settings=replace(resolved.settings, system=system))
    if chip is not None:
        raise ValueError(f"network {name!r} runs on the chip: --hc11 --onboard --network {chip}")
    return resolved


def run(args: argparse.Namespace) -> int:
    """Run the demo and print its stages."""
    from bridge.daemon import agent_flags, check_distinct_files, check_in_a_folder
    from bridge.emulator.emulator import check_speed, check_throttle
    from bridge.serial_port import Disconnected
    from sims.scenario import tables
    from sims.settings import SettingsError, read_settings

    if args.speed is None:
        args.speed = HC11_SPEED if args.hc11 else DEFAULT_SPEED
    try:
        check_speed(args.speed)
        check_throttle(args.throttle)
        flags = {
            **agent_flags(args),
            "daemon.seed": ("--seed", args.seed),
            "daemon.log": ("--log", None if args.log is None else str(args.log)),
        }
        resolved = read_settings(args, Settings(), flags=flags, scenario_tables=tables("table1"))
        log = resolved.settings.daemon.log
        check_distinct_files(log=log, record=args.record, scenario=args.scenario, configuration=args.config)
        check_in_a_folder("--log" if args.log is not None else "daemon.log", log)
        check_in_a_folder("--record", args.record)  # found before the run, not after it
        if args.onboard and not args.hc11:
            raise ValueError("--onboard runs on the emulated 68HC11: it goes with --hc11")
        resolved = _onboard_network(resolved, args.onboard)
        unused = [key for key in UNUSED if key in resolved.given]
        if args.onboard:  # the chip's EEPROM holds the network's documented settings for --network and --forgetting
            unused += [k for k in resolved.given if k.partition(".")[0] in ("system", "agent") and k not in ONBOARD_SET]
        if unused:
            print(f"neotaxis demo: not used by the demo: {', '.join(unused)}", file=sys.stderr)
    except (SettingsError, ValueError) as error:
        print(f"neotaxis demo: {error}", file=sys.stderr)
        return 2
    try:
        results = run_demo(
            resolved.settings,
            speed=args.speed,
            scenario=args.scenario,
            overrides=resolved.scenario,
            progress=sys.stderr,
            record=args.record,
            hc11=args.hc11,
            onboard=args.onboard,
            throttle=args.throttle,
            turn_rate_given="agent.turn_rate_dps" in resolved.given,
        )
    except ValueError as error:
        print(f"neotaxis demo: {error}", file=sys.stderr)
        return 2
    except (RuntimeError, Disconnected, OSError) as error:
        print(f"neotaxis demo: {error}", file=sys.stderr)
        return 1
    print(table(results), file=sys.stderr)
    if args.json:
        print(json.dumps([r.__dict__ for r in results], indent=None))
    return 0
