"""Benchmark 6, the bridge: the daemon's processing time per sensor frame against the frame's wire time at 9600 baud.

The measurements are :mod:`benchmarks.daemon_link`'s (the bridge's own benchmark): one daemon cycle without the
port (decode the frame with the host link, the agent's step, the ``WHEELS`` command encoded, the telemetry record
written), median over many frames, divided by the sensor frame's time on the wire at 9600 baud 8N1; and, in the
full run, frames the daemon handled per frame the emulated robot sent, over a real pty at a 16 x robot clock.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import torch

from benchmarks.daemon_link import BAUD, PERIOD_S, link_ratio, processing_per_frame
from benchmarks.report import Result, Target
from bridge.protocol.codec import wire_time

NETWORK = "som"


def run(quick: bool = False) -> Result:
    torch.set_num_threads(1)
    per_frame, size = processing_per_frame(NETWORK, frames=400 if quick else 1200)
    on_wire = wire_time(size, BAUD)
    result = Result("bridge_frame", f"the daemon's work per sensor frame ({NETWORK} network) at {BAUD} baud",
                    ["figure", "value"])  # fmt: skip
    result.rows += [
        ["sensor frame on the wire", f"{size} bytes = {on_wire * 1e3:.2f} ms"],
        ["processing per frame (no port)", f"{per_frame * 1e3:.3f} ms"],
        ["processing / wire time", f"{per_frame / on_wire:.3f}"],
        ["processing / sample period", f"{per_frame / PERIOD_S:.3f} (a frame every {PERIOD_S * 1e3:.0f} ms)"],
    ]
    if not quick:
        speed = 16.0
        handled, carried, wall = link_ratio(speed, 10.0, NETWORK)
        result.rows.append([(f"frames handled / carried over a pty, robot clock x {speed:g} ({BAUD * speed:.0f} "
                            "baud equivalent, 10 robot s)"), f"{handled} / {carried} in {wall:.2f} s wall"])  # fmt: skip
    result.notes.append("torch threads 1; medians of round-robin batches of 100 cycles")
    result.targets.append(Target("processing per sensor frame / its wire time at 9600 baud", per_frame / on_wire, 0.1))
    return result


def main(argv: Sequence[str] = ()) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks bridge_frame", description=__doc__)
    parser.add_argument("--quick", action="store_true")
    print(run(parser.parse_args(list(argv)).quick).text())


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
