"""Run benchmarks: ``python -m benchmarks [--json] [--quick] [--all] [NAME ...]``.

With no names, the benchmark suite runs (:data:`SUITE`, six benchmarks, each checking first that neotorch and
the NumPy or Python reference compute the same winners on the same stream), printing one Markdown table per
benchmark, with its thread counts, checks and targets; ``--json`` prints one JSON document instead, ``--quick``
shortens every benchmark (under a minute in all). The other benchmarks (:data:`BENCHMARKS`) run by name, or all
with ``--all``; they print their own text (kept as text in ``--json``).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import sys
import time
from typing import Any

from benchmarks.report import Result, machine, machine_text

#: the benchmark suite: module name (in this package, with ``run(quick) -> Result``) -> what it measures
SUITE: dict[str, str] = {
    "robot_step": "1. the four-filter robot step through the public API, beside NumPy, MiniSom and River",
    "throughput": "2. batched throughput at B = 1024, 16384, 131072 filters, 1 and 2 threads, beside NumPy",
    "sequence": "3. forward_sequence over a recorded stream (T = 10000, B = 1 and 4) beside a plain-Python loop",
    "large_filters": "4. 100 x 64 and 1000 x 512 filters at B = 1 and 64, beside NumPy and MiniSom",
    "neotaxis_loop": "5. the simulator: batched robot-steps per second of the whole neotaxis loop",
    "bridge_frame": "6. the bridge: processing per sensor frame against its wire time at 9600 baud",
}

#: more benchmarks, run by name (module name -> what it measures); each has ``main(argv)`` printing its table
BENCHMARKS: dict[str, str] = {
    "sims_world": "one sensor sample of B simulated light worlds",
    "grow_when_required": "NoveltyFilter(GrowWhenRequired) at capacity 12, 100, 1000, dim 6, 64, B = 1, 64",
    "daemon_link": "the bridge daemon at 9600 baud: frames handled per frame carried, processing per frame vs wire time",
    "table1_sweep": "the whole Table 1 sweep (3 networks x 2 forgetting settings x 20 seeds) as batches, wall time",
    "hc11_headroom": "the emulated 68HC11 running the firmware: times faster than the real chip, idle to full duplex",
    "detection": "the stream detector's detection quality on synthetic labelled streams beside River's, cost per reading",
}


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    known = {**SUITE, **BENCHMARKS}
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"benchmarks to run (default: the suite): {', '.join(known)}")  # fmt: skip
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of tables")
    parser.add_argument("--quick", action="store_true", help="shorter runs of the suite (under a minute)")
    parser.add_argument("--all", action="store_true", help="the suite and every other benchmark")
    args = parser.parse_args()
    unknown = [name for name in args.names if name not in known]
    if unknown:
        parser.error(f"unknown benchmark {', '.join(unknown)}; expected one of {', '.join(known)}")
    names = args.names or (list(known) if args.all else list(SUITE))
    info = machine()
    if not args.json:
        print(machine_text(info) + "\n")
    report: dict[str, Any] = {"machine": info, "quick": args.quick, "benchmarks": []}
    for name in names:
        module = importlib.import_module(f"benchmarks.{name}")
        start = time.perf_counter()
        if name in SUITE:
            result: Result = module.run(args.quick)
            entry: dict[str, Any] = result.as_json()
            if not args.json:
                print(result.text())
        else:
            text = io.StringIO()
            with contextlib.redirect_stdout(text if args.json else sys.stdout):
                module.main(())
            entry = {"name": name, "text": text.getvalue()}
        entry["wall_s"] = round(time.perf_counter() - start, 2)
        report["benchmarks"].append(entry)
        if not args.json:
            print(f"({name}: {entry['wall_s']:.1f} s)\n", flush=True)
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        print()


if __name__ == "__main__":
    main()
