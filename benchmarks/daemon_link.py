"""Benchmark: does the bridge daemon keep up with the robot's full sensor rate at 9600 baud?

Three figures:

1. *Frames handled per frame the link carried*: the emulated robot (``neotaxis emulate``, a separate
   process on a pty, paced at 9600 baud in robot time) sends sensor frames every 50 ms; the daemon's
   loop (:class:`bridge.daemon.Daemon`, telemetry to a file) handles them for ``--seconds`` of robot
   time. The ratio is the frames the daemon handled over the frames the emulator's record says it
   sent in that span (1.0: none missed), and the wall time it took beside the robot time over the
   speed (equal: both kept pace; longer: the emulated robot fell behind the wall clock and its time
   slipped, ``behind`` in robot seconds, or frames waited in the port's buffer). ``watchdog`` is the
   fraction of the robot's frames sent with its link watchdog holding the motors (0: every command
   came within ``watchdog_ms`` of robot time). Run at speed 1 (the real robot's rate) and at faster
   robot clocks, which multiply the frame rate and the baud rate alike, to show the headroom.
2. *Processing time per sensor frame as a fraction of its wire time*: one daemon cycle without the
   port (decode the frame's bytes with the host link, the agent's step, the ``WHEELS`` command
   encoded, the ``frame`` record written as JSON to memory), median over many frames, divided by
   the sensor frame's time on the wire at 9600 baud 8N1 (10 bits a byte).
3. *The emulated Python robot's cost per sample*: one sampling instant of ``neotaxis emulate``'s robot
   without the port (:class:`bridge.emulator.simulated.SimulatedRobot`: its one-world simulator moved to the
   instant, the sensors read, the ``SENSORS`` frame encoded, the record's truth kept), median over many
   samples, and the fastest robot clock one free core gives it (the sample period over that cost), beside
   the largest ``--speed`` accepted (:data:`bridge.emulator.emulator.MAX_SPEED`). The world's step and
   sensor reading are most of it.

Run: ``.venv/bin/python -m benchmarks daemon_link`` or
``.venv/bin/python -m benchmarks.daemon_link [--seconds 10] [--speeds 1 4 16] [--network kmeans]``
"""

from __future__ import annotations

import argparse
import io
import os
import select
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import torch

from benchmarks.timing import median_seconds
from bridge.daemon import Daemon, build_agent, open_robot
from bridge.emulator.emulator import MAX_SPEED
from bridge.emulator.simulated import SimulatedRobot, experiment_world
from bridge.protocol.codec import encode_frame, wire_time
from bridge.protocol.host_link import HostLink, Sample
from bridge.protocol.messages import Hello, Sensors, Wheels
from bridge.serial_robot import wheel_command
from bridge.telemetry import TelemetryLog, read_records
from neotorch.neotaxis.robot import SensorFrame
from sims.sensors import FULL_SCALE
from sims.settings import Settings, with_values

ROOT = Path(__file__).resolve().parent.parent

BAUD = 9600
PERIOD_S = 0.05


def link_ratio(speed: float, seconds: float, network: str) -> tuple[int, int, float]:
    """Frames handled, frames carried, and wall seconds, for ``seconds`` of robot time at ``speed``."""
    handled, carried, wall, _, _ = link_run(speed, seconds, network)
    return handled, carried, wall


def link_run(speed: float, seconds: float, network: str) -> tuple[int, int, float, float, float]:
    """:func:`link_ratio`'s figures, and the fraction of frames sent with the watchdog tripped and the robot
    seconds the emulated robot fell behind the wall clock."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    with tempfile.TemporaryDirectory(prefix="neotaxis-bench-") as folder:
        record, log = Path(folder) / "truth.jsonl", Path(folder) / "run.jsonl"
        command = [sys.executable, "-m", "bridge", "emulate", "--pty", "--speed", f"{speed:g}", "--record", str(record)]
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
        try:
            assert process.stdout is not None
            ready, _, _ = select.select([process.stdout], [], [], 60)
            port = process.stdout.readline().strip() if ready else ""
            if not port:
                raise RuntimeError("the emulated robot did not start")
            config = with_values(Settings(), {"daemon.port": port, "system.network": network})
            robot = open_robot(config)
            handled: list[int] = []
            with log.open("w", encoding="utf-8") as file:
                daemon = Daemon(
                    robot,
                    build_agent(config, robot.sensors, robot.sensor_bearings),
                    TelemetryLog(file),
                    on_step=lambda sample, step: handled.append(sample.robot_ms),
                )
                start = time.monotonic()
                try:
                    daemon.run(steps=round(seconds / PERIOD_S))
                finally:
                    daemon.close()
                wall = time.monotonic() - start
        finally:
            process.terminate()
            process.wait(10)
        rows = [r for r in read_records(record) if handled[0] <= round(r["t"] * 1000) <= handled[-1]]
    held = sum(1 for r in rows if r["watchdog"]) / max(len(rows), 1)
    return len(handled), len(rows), wall, held, rows[-1]["behind_ms"] / 1000 if rows else 0.0


def processing_per_frame(network: str, frames: int = 1200) -> tuple[float, int]:
    """Median seconds of one daemon cycle without the port, and the sensor frame's size on the wire."""
    config = with_values(Settings(), {"system.network": network})
    bearings = torch.tensor([0.0, 90.0, 180.0, 270.0], dtype=torch.float64).deg2rad()
    agent = build_agent(config, 4, bearings)
    link = HostLink(baudrate=BAUD)
    link.connect(0.0)
    link.data_to_send()
    link.receive(encode_frame(Hello(1, 1, 4, 50, 500, 0), seq=0), 0.0)
    log = TelemetryLog(io.StringIO())
    generator = torch.Generator().manual_seed(0)
    counts = torch.randint(20, 240, (frames, 4), generator=generator).tolist()
    wire = [encode_frame(Sensors(time_ms=(50 * k) % 65536, cmd_seq=0, flags=0, readings=tuple(c)), seq=(k + 1) % 256)
            for k, c in enumerate(counts)]  # fmt: skip
    state = {"k": 0}

    def cycle() -> None:
        k = state["k"]
        state["k"] += 1
        events = link.receive(wire[k], 0.05 * k)
        sample = next(e for e in events if isinstance(e, Sample))
        readings = torch.tensor([sample.readings], dtype=torch.get_default_dtype()) / FULL_SCALE
        step = agent.step(SensorFrame(readings, torch.tensor([sample.robot_s], dtype=torch.float64)))
        left, right = (wheel_command(float(v)) for v in step.wheels[0])
        link.send(Wheels(left=left, right=right))
        link.data_to_send()
        log.write("frame", seq=sample.seq, robot_ms=sample.robot_ms, readings=list(sample.readings),
                  novelty=[round(v, 6) for v in step.novelty[0].tolist()])  # fmt: skip
        if isinstance(log.file, io.StringIO) and log.file.tell() > 1 << 20:
            log.file.seek(0)
            log.file.truncate()

    seconds = median_seconds({"cycle": cycle}, calls=100, rounds=(frames - 100) // 100, warmup=100)["cycle"]
    return seconds, len(wire[0])


def robot_per_sample(samples: int = 1200) -> float:
    """Median seconds of one sampling instant of the emulated Python robot (world, sensors, frame, truth)."""
    robot = SimulatedRobot(experiment_world(seed=0))
    state = {"t": 0.0}

    def sample() -> None:
        state["t"] += PERIOD_S
        robot.advance(state["t"])
        robot.truths()

    return median_seconds({"sample": sample}, calls=100, rounds=(samples - 100) // 100, warmup=100)["sample"]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--seconds", type=float, default=10.0, help="robot seconds per link run (10)")
    parser.add_argument("--speeds", type=float, nargs="+", default=[1.0, 4.0, 16.0], help="robot clock speeds")
    parser.add_argument("--network", default="kmeans")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    per_frame, size = processing_per_frame(args.network)
    on_wire = wire_time(size, BAUD)
    print(f"daemon_link ({args.network}, torch threads 1)")
    print(f"  sensor frame: {size} bytes on the wire = {on_wire * 1e3:.2f} ms at {BAUD} baud; one every {PERIOD_S * 1e3:.0f} ms")
    print(f"  processing per frame (no port): {per_frame * 1e3:.3f} ms = {per_frame / on_wire:.3f} of its wire time, "
          f"{per_frame / PERIOD_S:.3f} of the sample period")  # fmt: skip
    per_sample = robot_per_sample()
    print(f"  emulated Python robot per sample (no port): {per_sample * 1e3:.3f} ms: one free core gives "
          f"--speed {PERIOD_S / per_sample:.0f} (accepted up to {MAX_SPEED:g})")  # fmt: skip
    print(f"  {'speed':>6} {'equiv. baud':>11} {'frames/s':>8} {'carried':>8} {'handled':>8} {'handled/carried':>15} "
          f"{'wall s':>7} {'robot s/speed':>13} {'behind s':>8} {'watchdog':>8}")  # fmt: skip
    for speed in args.speeds:
        handled, carried, wall, held, behind = link_run(speed, args.seconds, args.network)
        print(f"  {speed:>6g} {BAUD * speed:>11.0f} {speed / PERIOD_S:>8.0f} {carried:>8} {handled:>8} "
              f"{handled / max(carried, 1):>15.3f} {wall:>7.2f} {args.seconds / speed:>13.2f} {behind:>8.2f} "
              f"{held:>8.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
