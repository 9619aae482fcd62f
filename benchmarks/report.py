"""What a suite benchmark reports: a table, notes (checks, threads, compile times) and targets, as text or JSON."""

from __future__ import annotations

import os
import platform
from dataclasses import asdict, dataclass, field
from importlib import metadata
from typing import Any

import numpy as np
import torch


@dataclass
class Target:
    """A performance target as a ratio: ``measured <= limit`` (or ``>=`` where ``at_least``)."""

    what: str
    measured: float
    limit: float
    at_least: bool = False
    aim: float | None = None

    @property
    def met(self) -> bool:
        return self.measured >= self.limit if self.at_least else self.measured <= self.limit

    def line(self) -> str:
        sign = ">=" if self.at_least else "<="
        aim = "" if self.aim is None else f", aim {sign} {self.aim:g}"
        return f"{'met' if self.met else 'MISSED'}: {self.what} {self.measured:.3g} (target {sign} {self.limit:g}{aim})"


@dataclass
class Result:
    """One benchmark's outcome: ``rows`` under ``columns``, with free-text ``notes`` and ratio ``targets``."""

    name: str
    title: str
    columns: list[str]
    rows: list[list[Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    targets: list[Target] = field(default_factory=list)

    def text(self) -> str:
        """A Markdown table with the title above it and the notes and targets below."""
        cells = [[_cell(value) for value in row] for row in self.rows]
        lines = [f"## {self.name}: {self.title}", "", "| " + " | ".join(self.columns) + " |",
                 "|" + "|".join(" --- " for _ in self.columns) + "|"]  # fmt: skip
        lines += ["| " + " | ".join(row) + " |" for row in cells]
        lines += [""] + [f"- {note}" for note in self.notes] + [f"- {target.line()}" for target in self.targets]
        return "\n".join(lines) + "\n"

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        for target, data in zip(self.targets, out["targets"], strict=True):
            data["met"] = target.met
        return out


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def machine() -> dict[str, Any]:
    """The machine and the versions every figure was taken with."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as file:
            model = next(line.split(":", 1)[1].strip() for line in file if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    versions = {"python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__}
    for peer in ("minisom", "river"):
        try:
            versions[peer] = metadata.version(peer)
        except metadata.PackageNotFoundError:
            versions[peer] = "not installed"
    try:
        load = " / ".join(f"{value:.1f}" for value in os.getloadavg())
    except OSError:
        load = "unknown"
    return {"cpu": model, "cores": os.cpu_count(), "load_average_1_5_15": load, "versions": versions,
            "torch_default_threads": torch.get_num_threads()}  # fmt: skip


def machine_text(info: dict[str, Any]) -> str:
    versions = ", ".join(f"{name} {version}" for name, version in info["versions"].items())
    return (f"machine: {info['cpu']}, {info['cores']} cores, load average {info['load_average_1_5_15']}; "
            f"{versions}")  # fmt: skip
