"""Run the benchmarks named on the command line (default: all of them), printing each one's table."""

from __future__ import annotations

import argparse
import importlib

#: benchmark module name (in this package) -> what it measures
BENCHMARKS: dict[str, str] = {
    "robot_step": "the four-filter robot step (LagVector + NoveltyFilter(RingSOM, Habituation)) against NumPy",
    "sims_world": "one sensor sample of B simulated light worlds",
    "grow_when_required": "NoveltyFilter(GrowWhenRequired) at capacity 12, 100, 1000, dim 6, 64, B = 1, 64",
    "daemon_link": "the bridge daemon at 9600 baud: frames handled per frame carried, processing per frame vs wire time",
    "table1_sweep": "the whole Table 1 sweep (3 networks x 2 forgetting settings x 20 seeds) as batches, wall time",
    "hc11_headroom": "the emulated 68HC11 running the firmware: times faster than the real chip, idle to full duplex",
}


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"benchmarks to run (default: all): {', '.join(BENCHMARKS)}")
    args = parser.parse_args()
    unknown = [name for name in args.names if name not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark {', '.join(unknown)}; expected one of {', '.join(BENCHMARKS)}")
    for name in args.names or list(BENCHMARKS):
        importlib.import_module(f"benchmarks.{name}").main(())


if __name__ == "__main__":
    main()
