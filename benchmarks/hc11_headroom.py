"""Benchmark: how many times faster than the real chip the emulated 68HC11 runs the firmware.

The headroom is emulated seconds per wall second: the board model (``bridge.hc11``) on the
``m68hc11`` core, running ``bridge/firmware/neotaxis.s19`` with its WAI waits skipped. At least 1.0
is needed to stream at 9600 baud behind ``neotaxis emulate --hc11 --speed 1``. Three loads:

* *idle*: no host; ``SENSORS`` every 50 ms (31 % of the robot-to-host line);
* *streaming*: a ``WHEELS`` command after every ``SENSORS`` frame, as the daemon sends them;
* *full duplex*: 10 ms sampling (the transmitter always busy) and ``WHEELS`` back to back on the
  host-to-robot line (100 % of both directions).

Run: ``.venv/bin/python -m benchmarks hc11_headroom`` or
``.venv/bin/python -m benchmarks.hc11_headroom [--seconds 5] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence

from bridge.hc11.robot import Hc11Robot
from bridge.protocol import Config, Wheels, encode_frame

BYTE_SECONDS = 10 / 9615


def idle(robot: Hc11Robot, seconds: float) -> None:
    robot.run_until(robot.seconds + seconds)


def streaming(robot: Hc11Robot, seconds: float) -> None:
    end = robot.seconds + seconds
    seq = 0
    while robot.seconds < end:
        robot.receive(encode_frame(Wheels(left=40, right=-40), seq=seq))
        seq = (seq + 1) % 256
        robot.run_until(robot.seconds + 0.05)
        robot.take_output()


def full_duplex(robot: Hc11Robot, seconds: float) -> None:
    robot.receive(encode_frame(Config(key=1, value=10), seq=0))
    robot.run_until(robot.seconds + 0.05)
    frames = int(seconds / (9 * BYTE_SECONDS))
    robot.receive(b"".join(encode_frame(Wheels(left=i % 100, right=3), seq=i % 256) for i in range(frames)))
    robot.run_until(robot.seconds + seconds)
    robot.take_output()


LOADS: dict[str, Callable[[Hc11Robot, float], None]] = {
    "idle": idle,
    "streaming": streaming,
    "full duplex": full_duplex,
}


def measure(load: Callable[[Hc11Robot, float], None], seconds: float) -> tuple[float, float, float]:
    """(headroom, instructions per wall second, fraction of cycles skipped in WAI) for one run."""
    robot = Hc11Robot()
    robot.run_until(0.1)
    board = robot.board
    start_seconds, start_instructions, start_idle = robot.seconds, board.instructions, board.idle_cycles
    start_cycles = board.cpu.cycles
    began = time.perf_counter()
    load(robot, seconds)
    wall = time.perf_counter() - began
    emulated = robot.seconds - start_seconds
    idle_fraction = (board.idle_cycles - start_idle) / (board.cpu.cycles - start_cycles)
    return emulated / wall, (board.instructions - start_instructions) / wall, idle_fraction


def main(argv: Sequence[str] = ()) -> None:
    """Print the table; ``argv`` are the flags (none: the defaults)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="emulated seconds per run (5)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per load; the best is shown (3)")
    args = parser.parse_args(list(argv))
    print(f"best of {args.repeats} x {args.seconds:g} emulated s; E clock 2 MHz")
    print("| load | headroom (x real time) | instructions / wall s | cycles idle in WAI |")
    print("| --- | --- | --- | --- |")
    for name, load in LOADS.items():
        runs = [measure(load, args.seconds) for _ in range(args.repeats)]
        headroom, rate, idle_fraction = max(runs)
        print(f"| {name} | {headroom:.2f} | {rate / 1000:.0f} k | {idle_fraction:.0%} |")


if __name__ == "__main__":
    main(sys.argv[1:])
