"""The ``neotaxis`` command: one entry point, one module per subcommand.

Each subcommand lives in the module named in :data:`COMMANDS`, beside the code it runs, which defines
``configure(parser: argparse.ArgumentParser) -> None`` (adds its flags) and
``run(args: argparse.Namespace) -> int`` (does the work, returns the exit code).
Only the module of the command being run is imported, so ``neotaxis --help``
stays fast and a command never pays for another's dependencies.

Why the front door stands in ``bridge``: imports point one way, ``bridge`` -> ``sims`` -> ``neotorch``
(the bridge drives the agent and emulates its robot in the simulator's world; the simulator runs the
agent; the library knows neither). ``bridge`` is the top of that order, so it is the one package whose
module may name every command, the simulator's (``experiment``) as well as its own, without an import
that runs back up. What the commands share sits as low as its users need: the settings that
``experiment``, ``run``, ``demo`` and ``replay`` read (``--config``, ``--set``) in :mod:`sims.settings`.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

#: subcommand name -> (module that implements it, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "figure1": ("sims.experiments.figure1", "the paper's Figure 1: habituation curves for two values of alpha"),
    "emulate": ("bridge.emulator.command", "the emulated serial robot on a pseudo-terminal or loopback TCP port"),
    "experiment": ("sims.experiments.cli", "the paper's experiments on the simulator: table1, patterns, scan, exposure"),
    "run": ("bridge.daemon", "the bridge daemon: the neotaxis agent driving a robot on a serial port"),
    "replay": ("bridge.replay", "a recorded sensor stream (the daemon's frame records) through any filter, offline"),
    "program": ("bridge.program", "the onboard robot's parameter block, programmed over its serial line"),
    "demo": ("bridge.demo", "Experiment 1 through the serial path: the emulated robot driven by the daemon, scored"),
    "detect": ("bridge.detect", "novelty scores and alarms for every reading of a CSV file"),
    "detect-benchmark": ("bridge.detect_benchmark", "score detectors on a labelled collection (the public benchmarks' layout)"),
}


def build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    """The parser, with the flags of the subcommand named by ``argv[0]`` (if any) filled in."""
    parser = argparse.ArgumentParser(
        prog="neotaxis",
        description="Novelty detection for robot neotaxis (Marsland, Nehmzow & Shapiro, 2000).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, summary) in COMMANDS.items():
        command_parser = sub.add_parser(name, help=summary, description=summary)
        if argv and argv[0] == name:
            importlib.import_module(module).configure(command_parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``neotaxis`` command line; returns the process exit code."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(arguments).parse_args(arguments)
    module = importlib.import_module(COMMANDS[args.command][0])
    code: int = module.run(args)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
