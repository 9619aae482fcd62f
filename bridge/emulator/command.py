"""``neotaxis emulate``: the emulated serial robot, as a process of its own.

    neotaxis emulate [--pty [--link PATH] | --tcp 127.0.0.1:PORT] [--scenario FILE] [--set KEY=VALUE ...]
                     [--experiment N] [--layout start|chain] [--baud 9600] [--speed N] [--throttle N]
                     [--faults SPEC] [--record FILE.jsonl] [--report FILE.json] [--seed N]
                     [--hc11 [--onboard [--network som|kmeans|tkm] [--forgetting on|off]]]

Plays the robot's side of protocol v1 over a real pseudo-terminal (the default) or a loopback TCP
port, backed by the simulated light world of Experiment ``--experiment`` (1) of ``--scenario``
(default ``sims/scenarios/table1.toml``; ``--set`` changes a value of it, as for ``neotaxis
experiment``; ``--seed`` seeds the world's noise and the faults). The lights stand still where
``--layout`` puts them (:func:`sims.scenario.fixed_lights`): ``start`` (the default), each at its
``relative_deg`` from the robot's starting heading; ``chain``, each ``relative_deg`` further round from
the light switched on before it, as a lab lays Table 1 out for a robot that turns to face each light.

The first line of stdout, flushed as soon as the port is ready, is what the host opens: the ``--link``
path, the pty's path, or ``socket://127.0.0.1:PORT``. Runs until SIGINT or SIGTERM, then exits 0 and
prints the injected fault counts on stderr, how far the robot fell behind the wall clock (a robot that
falls behind also says so when it first does, see :mod:`bridge.emulator.emulator`), and, with ``--hc11``,
the line ``firmware sha256=<hex> instructions=<n> cycles=<n> headroom=<x>``. ``--report FILE.json`` also
writes them as data, when it stops: ``{"faults": {"to_robot": {...}, "to_host": {...}, "disconnects": n,
"resets": n}, "robot": {"robot_s", "behind_s", "slips"}, "firmware": null}``, with ``--hc11``
``"firmware": {"sha256", "instructions", "cycles", "headroom"}`` (:meth:`Hc11Backend.report
<bridge.emulator.hc11.Hc11Backend.report>`; ``headroom`` is ``null`` before the board ran).

``--throttle N`` slows the robot on purpose to at most N robot seconds per wall second of its work, as on
a busy machine.

``--onboard`` runs the onboard image (``bridge/firmware/neotaxis-onboard.s19``, ``docs/onboard.md``): the
chip itself classifies, decides and turns the robot, from reset, whether a host is attached or not. Its
EEPROM holds the parameter block of ``--network`` (``som``), ``--forgetting`` (``on``) and ``--seed``, with
the turn times of the emulated robot's turning rate.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    from bridge.emulator.hc11 import Hc11Backend
    from bridge.emulator.transport import End
    from sims.world import LightWorld

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``emulate`` flags."""
    # nothing of sims here: it loads torch, and flags are checked (and --help shown) before it is needed
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--pty", action="store_true", help="serve on a new pseudo-terminal (the default)")
    where.add_argument(
        "--tcp", metavar="127.0.0.1:PORT", help="serve on a loopback TCP port (0: any free port)"
    )
    parser.add_argument(
        "--link", type=Path, metavar="PATH", help="with --pty: a symbolic link kept pointing at the pty"
    )
    parser.add_argument(
        "--scenario", type=Path, metavar="FILE", help="scenario TOML (default: sims/scenarios/table1.toml)"
    )
    parser.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a value of the scenario only (world.noise_lsb=2, timing.lead_in=3.025), read as a TOML value; repeatable",
    )
    parser.add_argument("--experiment", type=int, default=1, help="which experiment of the scenario (1)")
    parser.add_argument(
        "--layout",
        metavar="start|chain",
        default="start",
        help="start: each light at its relative_deg from the starting heading (default); chain: each relative_deg "
        "further round from the light switched on before it (the demo's)",
    )
    parser.add_argument(
        "--baud", type=int, default=9600, help="baud rate the robot's bytes are paced at (9600)"
    )
    parser.add_argument("--speed", type=float, default=1.0, help="robot seconds per wall-clock second, at most 32 (1)")
    parser.add_argument(
        "--throttle",
        type=float,
        default=None,
        metavar="N",
        help="slow the robot on purpose: at most N robot seconds per wall second of its work (a busy machine)",
    )
    parser.add_argument(
        "--faults", default="", metavar="SPEC", help="e.g. drop=0.02,flip=0.01,garbage=0.01,disconnect=30"
    )
    parser.add_argument(
        "--record", type=Path, metavar="FILE.jsonl", help="write the ground truth, one line per frame"
    )
    parser.add_argument(
        "--report", type=Path, metavar="FILE.json", help="write the fault counts and the firmware's report at exit"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the world's noise and of the faults (0)")
    parser.add_argument(
        "--hc11",
        action="store_true",
        help="run the 68HC11 firmware (bridge/firmware/neotaxis.s19) on the emulated board instead",
    )
    parser.add_argument(
        "--onboard",
        action="store_true",
        help="with --hc11: the onboard image, the chip decides and turns (docs/onboard.md)",
    )
    parser.add_argument("--network", default="som", choices=("som", "kmeans", "tkm"), help="--onboard's (som)")
    parser.add_argument("--forgetting", default="on", choices=("on", "off"), help="--onboard's (on)")


def run(args: argparse.Namespace) -> int:
    """Run the emulated robot until SIGINT or SIGTERM."""
    from bridge.emulator.emulator import Emulator, check_speed, check_throttle
    from bridge.emulator.faults import FaultSpec
    from bridge.emulator.recorder import Recorder
    from bridge.emulator.transport import parse_tcp_address

    stopping = False

    def stop(signum: int, frame: FrameType | None) -> None:
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)  # one that comes while starting ends the loop before its first turn
    try:
        if args.link is not None and args.tcp is not None:
            raise ValueError("--link goes with --pty, not with --tcp")
        check_speed(args.speed)
        check_throttle(args.throttle)
        if args.hc11 and args.baud != 9600:
            raise ValueError(f"--hc11: the firmware's SCI runs at 9600 baud (BAUD = $30), got --baud {args.baud}")
        if args.onboard and not args.hc11:
            raise ValueError("--onboard runs on the emulated 68HC11: it goes with --hc11")
        faults = FaultSpec.parse(args.faults)
        address = parse_tcp_address(args.tcp) if args.tcp is not None else None
        import torch  # only once the flags are good: it takes a second or two to load

        from bridge.daemon import check_in_a_folder
        from bridge.emulator.simulated import SimulatedRobot, experiment_world
        from sims.settings import assignment, check_baudrate, check_seed

        check_in_a_folder("--report", args.report)  # found now, not when it stops
        check_baudrate(args.baud)

        world = experiment_world(
            args.scenario,
            seed=check_seed(args.seed),
            experiment=args.experiment,
            layout=args.layout,
            overrides=[assignment(text) for text in args.settings],
        )
        torch.set_num_threads(1)  # one robot's tiny tensors: threads would only spin beside the host
        end, record = _open(args, address)
    except ValueError as error:
        print(f"neotaxis emulate: {error}", file=sys.stderr)
        return 2
    try:
        hc11 = _hc11_backend(world, args) if args.hc11 else None
        emulator = Emulator(
            hc11 if hc11 is not None else SimulatedRobot(world, keep_truths=record is not None),
            end,
            baudrate=args.baud,
            speed=args.speed,
            faults=faults,
            seed=args.seed,
            recorder=Recorder(record, args.baud) if record is not None else None,
            throttle=args.throttle,
            warn=lambda line: print(f"neotaxis emulate: {line}", file=sys.stderr, flush=True),
        )
        print(end.url, flush=True)
        emulator.run(lambda: stopping)
    finally:
        end.close()
        if record is not None:
            record.close()
    faults_injected = {
        "to_robot": emulator.to_robot.counts,
        "to_host": emulator.to_host.counts,
        "disconnects": emulator.disconnects,
        "resets": emulator.resets,
    }
    print(f"neotaxis emulate: faults injected {json.dumps(faults_injected)}", file=sys.stderr)
    robot = {"robot_s": round(emulator.t, 3), "behind_s": round(emulator.behind_s, 3), "slips": emulator.slips}
    print(
        f"neotaxis emulate: robot time {robot['robot_s']:.3f} s, behind the wall clock {robot['behind_s']:.3f} s "
        f"in {robot['slips']} slips",
        file=sys.stderr,
    )
    firmware = hc11.report() if hc11 is not None else None
    if hc11 is not None:
        print(f"neotaxis emulate: {hc11.firmware_line()} headroom={hc11.headroom():.2f}", file=sys.stderr)
    if args.report is not None:
        return _write_report(args.report, {"faults": faults_injected, "robot": robot, "firmware": firmware})
    return 0


def _write_report(path: Path, report: dict[str, Any]) -> int:
    """Write the ``--report`` file (whole or not at all: a reader never sees half of it); 1 if it cannot be."""
    partial = path.with_name(path.name + ".partial")
    try:
        partial.write_text(json.dumps(report) + "\n", encoding="utf-8")
        partial.replace(path)
    except OSError as error:
        print(f"neotaxis emulate: --report {path}: cannot be written ({error})", file=sys.stderr)
        return 1
    return 0


def _open(args: argparse.Namespace, address: tuple[str, int] | None) -> tuple[End, TextIO | None]:
    """The emulator's end of the line and the ``--record`` file, opened.

    Raises:
        ValueError: the port cannot be opened or the file cannot be written (what the flag gave, and why).
    """
    from bridge.emulator.transport import PtyEnd, TcpEnd

    try:
        end: End = TcpEnd(*address) if address is not None else PtyEnd(args.link)
    except OSError as error:
        flag = f"--tcp {args.tcp}" if address is not None else f"--link {args.link}" if args.link else "--pty"
        raise ValueError(f"{flag}: cannot open the port ({error})") from error
    try:
        return end, args.record.open("w", encoding="utf-8") if args.record is not None else None
    except OSError as error:
        end.close()
        raise ValueError(f"--record {args.record}: cannot be written ({error})") from error


def _hc11_backend(world: LightWorld, args: argparse.Namespace) -> Hc11Backend:
    """The firmware on the emulated 68HC11 board (imported only for ``--hc11``): the host image, or with
    ``--onboard`` the onboard image with the parameter block for this world's robot."""
    from bridge.emulator.hc11 import Hc11Backend

    if not args.onboard:
        return Hc11Backend(world)
    from bridge.emulator.hc11 import onboard_robot

    return Hc11Backend(world, onboard_robot(world, args.network, forgetting=args.forgetting == "on", seed=args.seed))
