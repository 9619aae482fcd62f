"""``neotaxis detect``: novelty scores and alarms for every reading of a CSV file.

::

    neotaxis detect FILE.csv [--column NAME ...] [--time-column NAME] [--network NAME] [--set key=value ...]
                    [--out scores.csv] [--plot out.png] [--json]

The file has a header row and one row per reading. Each ``--column`` is one channel (default: every column but the
time column); ``--time-column`` names the readings' times, numbers or ISO dates (``2014-02-19 10:50:00``; default:
a column named ``timestamp`` if there is one, else none, and every row is one step). The readings go, in order and
in one pass, through :class:`neotorch.NoveltyDetector` (each reading scored before it is learnt), and the scores
through :class:`neotorch.alarm.Alarm`.

Settings (``--set``, repeatable): ``detector.KEY=VALUE`` for any field of :class:`neotorch.DetectorConfig`
(``detector.units=48``, ``detector.joint=true``), ``alarm.threshold``, ``alarm.release`` (hysteresis) and
``alarm.refractory`` (in readings, or in the time column's unit when there is one). ``--network`` is
``detector.network``. With a time column and no ``detector.time_unit``, the time unit is the median interval
between readings.

Output: a summary on stdout (readings, alarms with their rows, readings outside the learned range), or with
``--json`` one JSON document; ``--out`` writes a CSV with the time (if any), the readings, ``score`` (the largest
channel score), ``score_NAME`` per channel (several independent channels), ``alarm`` (1 where an alarm starts) and
``alarm_on`` (1 while one is on); ``--plot`` draws the channels, the score, the threshold and the alarms (needs
the ``plot`` extra). Exit codes: 0, or 2 for a file or setting that cannot be used: a missing column, a cell that is
not a number, times that go backwards (the message names the file, row and column).

Example:
    >>> import tempfile
    >>> from bridge.cli import main
    >>> folder = Path(tempfile.mkdtemp())
    >>> rows = ["time,temperature"] + [f"{k},{20 + (k % 24) / 4}" for k in range(400)] + ["400,35"]
    >>> _ = (folder / "plant.csv").write_text("\\n".join(rows) + "\\n")
    >>> main(["detect", str(folder / "plant.csv"), "--time-column", "time", "--json"])  # doctest: +ELLIPSIS
    {"file": ..., "readings": 401, ..., "alarms": [...{"row": 400, "time": "400", "score": ...}]...}
    0
    >>> read_table(folder / "plant.csv", ["pressure"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: .../plant.csv: no column 'pressure'; columns: time, temperature
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import dataclass, fields, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch

from neotorch.alarm import Alarm
from neotorch.novelty_detector import DETECTOR_NETWORKS, DetectorConfig, NoveltyDetector
from sims.settings import SettingsError

__all__ = ["AlarmSettings", "SettingsError", "Table", "configure", "detector_config", "read_table", "run"]

FloatArray = npt.NDArray[np.float64]

#: the time column taken when ``--time-column`` is not given, if the file has it
DEFAULT_TIME_COLUMN = "timestamp"


@dataclass(frozen=True)
class AlarmSettings:
    """The ``alarm`` settings of the command (see :class:`neotorch.alarm.Alarm`).

    Args:
        threshold: the score at which an alarm starts. 0.7: above the scores of a familiar input on a never-fired
            prototype (``habituation_weight``, 0.5) and of inputs a little farther than usual, below those of
            inputs nothing covers.
        release: the score below which an alarm ends (``None``: the threshold).
        refractory: the shortest span between two alarms' starts, in readings or in the time column's unit.
    """

    threshold: float = 0.7
    release: float | None = None
    refractory: float = 0.0

    def __post_init__(self) -> None:
        self.alarm()  # the alarm's own checks

    def alarm(self) -> Alarm:
        """A fresh :class:`~neotorch.alarm.Alarm` of these settings."""
        return Alarm(self.threshold, release=self.release, refractory=self.refractory)


# ---------------------------------------------------------------------------------------------- reading a table


@dataclass(frozen=True)
class Table:
    """The readings of a CSV file.

    Attributes:
        path: the file.
        names: the value columns, one per channel.
        values: ``(T, channels)``.
        time_column: the time column's name, or ``None``.
        times: ``(T,)`` the times as numbers (seconds for dates), or ``None``.
        time_text: the time cells as written, or ``None``.
    """

    path: Path
    names: list[str]
    values: FloatArray
    time_column: str | None
    times: FloatArray | None
    time_text: list[str] | None


def timestamp_seconds(text: str) -> float:
    """A time cell as a number: a number as it is, an ISO date as seconds since the epoch (UTC unless it says).

    >>> timestamp_seconds("12.5"), timestamp_seconds("1970-01-02 00:00:00")
    (12.5, 86400.0)
    """
    try:
        return float(text)
    except ValueError:
        pass
    stamp = datetime.fromisoformat(text.strip())
    return (stamp if stamp.tzinfo is not None else stamp.replace(tzinfo=UTC)).timestamp()


def sampling_interval(times: FloatArray) -> float | None:
    """The median of the positive intervals between ``times`` (``None`` if there is none): a recorded series' time
    unit, which one odd first interval cannot set.

    >>> sampling_interval(np.array([0.0, 60.0, 360.0, 660.0, 660.0, 960.0]))
    300.0
    """
    steps = np.diff(times)
    steps = steps[steps > 0]
    return float(np.median(steps)) if len(steps) else None


def read_table(path: str | Path, columns: list[str] | None = None, time_column: str | None = None) -> Table:
    """The value ``columns`` (default: all but the time column) and the times of the CSV file ``path``.

    ``time_column=None`` takes a column named ``timestamp`` if there is one.

    Raises:
        ValueError: the file cannot be read, has no rows, lacks a column, holds a cell that is not a number (or,
            in the time column, not a time), or its times decrease; the message names the row and column.
    """
    file = Path(path)
    try:
        with file.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise ValueError(f"{file}: cannot be read as CSV ({error})") from error
    rows = [row for row in rows if row]
    if len(rows) < 2:
        raise ValueError(f"{file}: expected a header row and at least one row of readings, got {len(rows)} rows")
    header = [name.strip() for name in rows[0]]
    if time_column is None and DEFAULT_TIME_COLUMN in header:
        time_column = DEFAULT_TIME_COLUMN
    wanted = columns or [name for name in header if name != time_column]
    for name in [*wanted, *([time_column] if time_column else [])]:
        if name not in header:
            raise ValueError(f"{file}: no column {name!r}; columns: {', '.join(header)}")
    if not wanted:
        raise ValueError(f"{file}: no value column besides the time column {time_column!r}")
    index = [header.index(name) for name in wanted]
    values = np.empty((len(rows) - 1, len(wanted)))
    times = np.empty(len(rows) - 1) if time_column else None
    texts: list[str] = []
    for number, row in enumerate(rows[1:]):
        line = number + 2  # the header is line 1
        if len(row) != len(header):
            raise ValueError(f"{file}:{line}: expected {len(header)} cells, got {len(row)}")
        for c, k in enumerate(index):
            try:
                values[number, c] = float(row[k])
            except ValueError:
                raise ValueError(f"{file}:{line}: column {wanted[c]!r}: expected a number, got {row[k]!r}") from None
            if not math.isfinite(values[number, c]):
                raise ValueError(f"{file}:{line}: column {wanted[c]!r}: expected a finite number, got {row[k]!r}")
        if times is not None and time_column is not None:
            cell = row[header.index(time_column)]
            try:
                times[number] = timestamp_seconds(cell)
            except ValueError:
                raise ValueError(
                    f"{file}:{line}: column {time_column!r}: expected a number or a date like 2014-02-19 10:50:00, "
                    f"got {cell!r}"
                ) from None
            if number and times[number] < times[number - 1]:
                raise ValueError(
                    f"{file}:{line}: column {time_column!r}: expected times that do not decrease, got {cell!r} "
                    f"after {texts[-1]!r}"
                )
            texts.append(cell)
    return Table(file, wanted, values, time_column, times, texts if times is not None else None)


# ---------------------------------------------------------------------------------------------- settings


def detector_config(assignments: list[str], network: str | None = None) -> tuple[DetectorConfig, AlarmSettings]:
    """The detector's and the alarm's settings after ``--network`` and each ``--set TABLE.KEY=VALUE``.

    Values are read as TOML values (``48``, ``0.5``, ``true``; a bare word is a string) and checked by the
    project's one validator (:mod:`sims.settings`) against the settings' types, then by the settings' own rules;
    the error names the key and the door.

    >>> detector_config(["detector.units=48", "alarm.threshold=0.8"])[0].units
    48
    >>> detector_config(["detector.units=many"])
    Traceback (most recent call last):
    ...
    sims.settings.SettingsError: --set: detector.units: expected an integer, got 'many' (str)
    """
    from sims.settings import assignment, check_table

    tables: dict[str, Any] = {"detector": DetectorConfig(), "alarm": AlarmSettings()}
    given = [assignment(f"detector.network={network}", "--network")] if network is not None else []
    given += [assignment(text) for text in assignments]
    values: dict[str, dict[str, Any]] = {name: {} for name in tables}
    for one in given:
        if one.table not in tables:
            raise SettingsError(one.key, f"unknown table {one.table!r}; valid tables: {', '.join(tables)}", one.where)
        key = one.key.partition(".")[2]
        try:
            values[one.table].update(check_table(one.table, {key: one.value}, type(tables[one.table])))
        except SettingsError as error:
            raise error.came_in_by(one.where) from None
    out = []
    for name, base in tables.items():
        try:
            out.append(replace(base, **values[name]))
        except ValueError as error:
            raise SettingsError(name, str(error)) from error
    detector, alarm = out
    return detector, alarm


# ---------------------------------------------------------------------------------------------- the command


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis detect``."""
    parser.add_argument("file", type=Path, metavar="FILE.csv", help="the readings: a header row, one row per reading")
    parser.add_argument("--column", action="append", metavar="NAME",
                        help="a value column, one channel (repeatable; default: every column but the time)")  # fmt: skip
    parser.add_argument("--time-column", metavar="NAME", help=f"the readings' times (default: {DEFAULT_TIME_COLUMN!r}"
                        " if there is one, else every row is one step)")  # fmt: skip
    parser.add_argument("--network", choices=list(DETECTOR_NETWORKS), help="the clustering network (detector.network)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="detector.KEY=VALUE or alarm.threshold|release|refractory=VALUE (repeatable)")  # fmt: skip
    parser.add_argument("--out", type=Path, metavar="scores.csv", help="write the scores and alarms as CSV")
    parser.add_argument("--plot", type=Path, metavar="out.png", help="draw the readings, scores and alarms")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random draws (init=random; 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of the summary")


def run(args: argparse.Namespace) -> int:
    """Score the file; returns the exit code."""
    try:
        config, alarm_settings = detector_config(args.set, args.network)
        table = read_table(args.file, args.column, args.time_column)
    except ValueError as error:
        print(f"neotaxis detect: {error}", file=sys.stderr)
        return 2
    if table.times is not None and config.time_unit is None:
        config = replace(config, time_unit=sampling_interval(table.times))
    detector = NoveltyDetector(len(table.names), config=config, dtype=torch.float64,
                               generator=torch.Generator().manual_seed(args.seed))  # fmt: skip
    per_channel = len(table.names) > 1 and not config.joint
    scores = detector.score_series(table.values, table.times, per_channel=per_channel).numpy()
    channel_scores = scores if per_channel else None
    score = scores.max(1) if per_channel else scores
    alarms = alarm_settings.alarm().series(score, table.times)
    outside = int(detector.scaler.out_of_range.sum())
    found = [{"row": int(i), "time": table.time_text[i] if table.time_text else None, "score": float(score[i])}
             for i in np.flatnonzero(alarms.onset)]  # fmt: skip
    try:
        if args.out is not None:
            write_scores(args.out, table, score, channel_scores, alarms.onset, alarms.active)
        if args.plot is not None:
            plot_scores(args.plot, table, score, alarms.onset, alarm_settings.threshold)
    except OSError as error:
        print(f"neotaxis detect: cannot write {error.filename}: {error.strerror}", file=sys.stderr)
        return 2
    except ImportError:
        print("neotaxis detect: --plot needs matplotlib (the plot extra: pip install neotaxis[plot])", file=sys.stderr)
        return 2
    if args.json:
        document = {"file": str(table.path), "columns": table.names, "time_column": table.time_column,
                    "readings": len(score), "out_of_range": outside, "max_score": float(score.max()),
                    "alarm": {field.name: getattr(alarm_settings, field.name) for field in fields(alarm_settings)},
                    "detector": config.to_dict(), "alarms": found}  # fmt: skip
        print(json.dumps(document))
        return 0
    print(f"{table.path}: {len(score)} readings of {', '.join(table.names)}; {len(found)} alarms at threshold "
          f"{alarm_settings.threshold} (largest score {float(score.max()):.3f})")  # fmt: skip
    for alarm in found:
        where = f"row {alarm['row']}" + (f", {alarm['time']}" if alarm["time"] is not None else "")
        print(f"  alarm at {where}: score {alarm['score']:.3f}")
    if outside:
        print(f"  {outside} readings fell outside the range learnt over the first {config.warmup} (clipped beyond "
              f"{config.margin} of it; see detector.scaler and detector.warmup)")  # fmt: skip
    return 0


def write_scores(path: Path, table: Table, score: FloatArray, channel_scores: FloatArray | None,
                 onset: npt.NDArray[np.bool_], active: npt.NDArray[np.bool_]) -> None:  # fmt: skip
    """The ``--out`` CSV: time (if any), readings, score, per-channel scores, alarm, alarm_on."""
    header = ([table.time_column] if table.time_column else []) + table.names + ["score"]
    if channel_scores is not None:
        header += [f"score_{name}" for name in table.names]
    header += ["alarm", "alarm_on"]
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for i in range(len(score)):
            row: list[object] = [table.time_text[i]] if table.time_text else []
            row += [repr(float(v)) for v in table.values[i]] + [f"{score[i]:.6f}"]
            if channel_scores is not None:
                row += [f"{v:.6f}" for v in channel_scores[i]]
            row += [int(onset[i]), int(active[i])]
            writer.writerow(row)


def plot_scores(path: Path, table: Table, score: FloatArray, onset: npt.NDArray[np.bool_], threshold: float) -> None:
    """The ``--plot`` PNG: one panel per channel, the score panel with the threshold, alarms marked in every panel."""
    from matplotlib.figure import Figure

    x = table.times if table.times is not None else np.arange(len(score), dtype=np.float64)
    panels = len(table.names) + 1
    figure = Figure(figsize=(10, 1.8 * panels + 0.6))
    axes = figure.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]
    alarm_x = x[onset]
    for axis, name, column in zip(axes, table.names, table.values.T, strict=False):
        axis.plot(x, column, lw=0.7, color="tab:blue")
        axis.set_ylabel(name)
    axes[-1].plot(x, score, lw=0.7, color="tab:red")
    axes[-1].axhline(threshold, color="gray", lw=0.8, ls="--")
    axes[-1].set_ylim(-0.02, 1.02)
    axes[-1].set_ylabel("score")
    for axis in axes:
        for at in alarm_x:
            axis.axvline(at, color="tab:orange", lw=0.8, alpha=0.8)
    axes[-1].set_xlabel(table.time_column or "reading")
    axes[0].set_title(f"{table.path.name}: novelty score, {int(onset.sum())} alarms", fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=100)

