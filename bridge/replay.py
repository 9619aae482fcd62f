"""``neotaxis replay``: a recorded sensor stream through any novelty filter, offline.

::

    neotaxis replay FILE.jsonl [--network som|tkm|kmeans|ng] [--forgetting on|off] [--config FILE.toml]
                    [--set KEY=VALUE ...] [--seed N]

Reads the sensor frames of a JSON Lines file: the daemon's ``frame`` records (``robot_ms`` and
``readings`` as 8-bit counts) or any record with ``readings`` and a robot time ``t`` in seconds (an
emulator record that carries readings). Other records (``decision``, ``link``, ``counters``) are
passed over. Each frame goes, in order, through the neotaxis system of the chosen network (the
filters of every sensor, the comparator and its bypass: :class:`neotorch.neotaxis.Neotaxis`; the
``[system]`` settings of ``--config`` and ``--set`` set the rest, ``--seed`` is ``daemon.seed``),
learning as it goes. Nothing moves, so every frame
is seen, also those the robot took while turning.

stdout gets one JSON object per frame: ``{"type": "frame", "seq", "robot_ms", "readings", "novelty",
"decision"}`` (``decision``: the sensor the comparator chose, -1 for none); stderr gets a summary.
A frame line whose readings are not counts in 0..255 of the stream's sensor count, or whose robot
time is not a finite number, is dropped and counted; a file with no usable frame is an error.

Example:
    >>> import io, json, tempfile
    >>> path = Path(tempfile.mkdtemp()) / "frames.jsonl"
    >>> lines = [{"type": "frame", "seq": k % 256, "robot_ms": 50 * k, "readings": [25, 25, 25, 25]}
    ...          for k in range(40)]
    >>> lines += [{"type": "frame", "seq": 0, "robot_ms": 2000 + 50 * k, "readings": [25, 230, 25, 25]}
    ...           for k in range(12)]
    >>> _ = path.write_text("\\n".join(json.dumps(line) for line in lines) + "\\n")
    >>> frames, dropped = read_frames(path)
    >>> len(frames), dropped
    (52, 0)
    >>> out = replay(frames, NeotaxisConfig(network="kmeans"), seed=0)
    >>> [o["decision"] for o in out[20:40]] == [-1] * 20  # the dark has become familiar
    True
    >>> sorted({o["decision"] for o in out[40:]})  # the light on sensor 1 is novel
    [-1, 1]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from bridge.daemon import build_system
from bridge.telemetry import read_records
from neotorch.neotaxis import NeotaxisConfig
from sims.sensors import FULL_SCALE
from sims.settings import Settings, SettingsError

__all__ = ["RecordedFrame", "configure", "read_frames", "replay", "run"]


@dataclass(frozen=True)
class RecordedFrame:
    """One recorded sensor frame: its sequence number (``None`` if not recorded), robot ms, 8-bit counts."""

    seq: int | None
    robot_ms: int
    readings: tuple[int, ...]


def _frame(record: dict[str, Any]) -> RecordedFrame | None:
    """The frame in ``record``, or ``None`` if it is not a usable one."""
    readings = record.get("readings")
    if not isinstance(readings, list) or not readings:
        return None
    if not all(isinstance(r, int) and not isinstance(r, bool) and 0 <= r <= FULL_SCALE for r in readings):
        return None
    robot_ms_field, t = record.get("robot_ms"), record.get("t")
    if isinstance(robot_ms_field, int) and not isinstance(robot_ms_field, bool):
        robot_ms = robot_ms_field
    elif isinstance(t, int) and not isinstance(t, bool):
        robot_ms = t * 1000
    elif isinstance(t, float) and math.isfinite(t * 1000):
        robot_ms = round(t * 1000)
    else:
        return None  # no robot time, or one that is not a finite number (JSON's NaN, Infinity, 1e400)
    seq = record.get("seq", record.get("frame_seq"))
    return RecordedFrame(seq if isinstance(seq, int) else None, robot_ms, tuple(readings))


def read_frames(path: str | Path) -> tuple[list[RecordedFrame], int]:
    """The sensor frames of a JSON Lines file, and how many frame-like lines were dropped as unusable.

    A record is frame-like when it is of ``type`` ``frame`` or carries ``readings``; one of another
    sensor count than the first usable frame is dropped too.

    Raises:
        ValueError: the file cannot be read or a line other than the last is not JSON.
    """
    frames: list[RecordedFrame] = []
    dropped = 0
    try:
        records = list(read_records(path))
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: cannot be read ({error})") from error
    for record in records:
        if record.get("type") != "frame" and "readings" not in record:
            continue
        frame = _frame(record)
        if frame is None or (frames and len(frame.readings) != len(frames[0].readings)):
            dropped += 1
            continue
        frames.append(frame)
    return frames, dropped


def replay(frames: Sequence[RecordedFrame], config: NeotaxisConfig, *, seed: int = 0) -> list[dict[str, Any]]:
    """Run ``frames`` through a fresh system of ``config`` (filters drawn from ``seed``); one output per frame.

    Raises:
        SettingsError: the filters refuse a setting of ``config``.
    """
    if not frames:
        return []
    system = build_system(config, len(frames[0].readings), seed)
    out = []
    for frame in frames:
        readings = torch.tensor([frame.readings], dtype=torch.get_default_dtype()) / FULL_SCALE
        step = system(readings)
        out.append(
            {
                "type": "frame",
                "seq": frame.seq,
                "robot_ms": frame.robot_ms,
                "readings": list(frame.readings),
                "novelty": [round(v, 6) for v in step.novelty[0].tolist()],
                "decision": int(step.decision[0]),
            }
        )
    return out


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis replay``."""
    from bridge.daemon import add_agent_flags
    from sims.settings import add_settings_flags

    parser.add_argument("file", type=Path, metavar="FILE.jsonl", help="the daemon's log (frame records) or a recording")
    add_agent_flags(parser)
    add_settings_flags(parser)
    parser.add_argument("--seed", type=int, help="seed of the filters' initial weights, daemon.seed (default 0)")


def run(args: argparse.Namespace) -> int:
    """Replay the file and print each frame's novelty and decision."""
    from bridge.daemon import agent_flags
    from sims.settings import read_settings

    try:
        flags = {**agent_flags(args), "daemon.seed": ("--seed", args.seed)}
        config = read_settings(args, Settings(), flags=flags).settings
        frames, dropped = read_frames(args.file)
        if not frames:
            raise ValueError(f"{args.file}: no sensor frames (records with readings) to replay")
        outputs = replay(frames, config.system, seed=config.daemon.seed)
    except (SettingsError, ValueError) as error:
        print(f"neotaxis replay: {error}", file=sys.stderr)
        return 2
    for output in outputs:
        sys.stdout.write(json.dumps(output) + "\n")
    sys.stdout.flush()
    decisions = sum(o["decision"] >= 0 for o in outputs)
    print(
        f"neotaxis replay: {len(frames)} frames through {config.system.network} "
        f"(forgetting {'on' if config.system.forgetting else 'off'}), {decisions} frames with a decision, "
        f"{dropped} unusable frame lines dropped",
        file=sys.stderr,
    )
    return 0
