"""``neotaxis figure1``: the paper's Figure 1, habituation curves for two values of alpha.

Stanley's model with ``tau = 20`` and ``y0 = 1``; series 1 ``alpha = 1.05``, series 2 ``alpha = 1.2``. The
stimulus is ``S = 1`` for ``t < 150``, ``S = 0`` for ``150 <= t < 200`` and ``S = 1`` again from ``t = 200``:
the efficacy drops, recovers once the stimulus is removed (forgetting), and drops again.

Writes ``figure1.png`` (needs matplotlib, the ``plot`` extra), ``figure1.json`` and ``figure1.csv`` into the
output folder. ``--json`` prints the JSON document on stdout and nothing else; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import torch

from neotorch.habituation import INTEGRATORS, Habituation

TAU = 20.0
Y0 = 1.0
ALPHAS = (1.05, 1.2)
STIMULUS_OFF = (150, 200)
STEPS = 300


def stimulus(t: int) -> float:
    """Figure 1's stimulus at step ``t``."""
    return 0.0 if STIMULUS_OFF[0] <= t < STIMULUS_OFF[1] else 1.0


def curves(*, steps: int = STEPS, integrator: str = "exact") -> dict[str, Any]:
    """The Figure 1 curves: efficacy at ``t = 0 .. steps`` for each alpha, in float64.

    Returns a JSON-ready document: the settings, ``t``, ``stimulus`` (``S(t)``, applied over ``[t, t + 1)``;
    the last entry is ``None``) and ``series``, one ``{"alpha", "efficacy"}`` per curve.

    >>> document = curves(steps=200)
    >>> [round(s["efficacy"][150], 4) for s in document["series"]]
    [0.0481, 0.1668]
    """
    synapses = [
        Habituation(1, tau=TAU, alpha=alpha, y0=Y0, integrator=integrator, dtype=torch.float64) for alpha in ALPHAS
    ]
    series = []
    for synapse in synapses:
        values = [float(synapse.efficacy[0, 0])]
        for t in range(steps):
            values.append(float(synapse(torch.full((1, 1), stimulus(t), dtype=torch.float64))[0, 0]))
        series.append({"alpha": synapse.alpha, "efficacy": values})
    return {
        "figure": "Marsland, Nehmzow & Shapiro (2000), Figure 1",
        "tau": TAU,
        "y0": Y0,
        "integrator": integrator,
        "t": list(range(steps + 1)),
        "stimulus": [stimulus(t) for t in range(steps)] + [None],
        "series": series,
    }


def write_csv(document: dict[str, Any], path: Path) -> None:
    """One row per time step: ``t``, ``stimulus`` and one efficacy column per alpha."""
    columns = [f"efficacy_alpha_{s['alpha']}" for s in document["series"]]
    with path.open("w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(["t", "stimulus", *columns])
        for row, t in enumerate(document["t"]):
            s = document["stimulus"][row]
            writer.writerow([t, "" if s is None else s, *(f"{x['efficacy'][row]:.17g}" for x in document["series"])])


def write_png(document: dict[str, Any], path: Path) -> None:
    """The two curves as a PNG, drawn headless with matplotlib (imported here, so it stays optional)."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 4.0), layout="constrained")
    axes = figure.subplots()
    axes.axvspan(*STIMULUS_OFF, color="0.9", label="S(t) = 0")
    for number, s in enumerate(document["series"], start=1):
        axes.plot(document["t"], s["efficacy"], label=f"series {number}: alpha = {s['alpha']}")
    axes.set_xlabel("t")
    axes.set_ylabel("synaptic efficacy y(t)")
    axes.set_ylim(0, 1.05)
    axes.set_title(f"Habituation (tau = {document['tau']}, y0 = {document['y0']}, {document['integrator']} step)")
    axes.legend(loc="upper left", bbox_to_anchor=(0.1, 0.8))
    figure.savefig(path, dpi=100)


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``neotaxis figure1``."""
    parser.add_argument("--out", type=Path, default=Path("out/figure1"), help="output folder (default: out/figure1)")
    parser.add_argument("--json", action="store_true", help="print the values as JSON on stdout, and nothing else")
    parser.add_argument("--integrator", choices=INTEGRATORS, default="exact", help="habituation step (default: exact)")


def run(args: argparse.Namespace) -> int:
    """Compute the curves, write PNG, JSON and CSV into ``args.out``; 1 if the PNG could not be drawn."""
    document = curves(integrator=args.integrator)
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "figure1.json").write_text(json.dumps(document, indent=1) + "\n")
        write_csv(document, out / "figure1.csv")
    except OSError as error:
        print(f"figure1: --out {out}: cannot be written ({error.strerror or error})", file=sys.stderr)
        return 2
    print(f"figure1: wrote {out / 'figure1.json'} and {out / 'figure1.csv'}", file=sys.stderr)
    for s in document["series"]:
        lowest = min(s["efficacy"][: STIMULUS_OFF[0] + 1])
        print(f"figure1: alpha = {s['alpha']}: lowest efficacy before t = 150 is {lowest:.4f}, "
              f"at t = 200 {s['efficacy'][STIMULUS_OFF[1]]:.4f}", file=sys.stderr)
    if args.json:
        print(json.dumps(document))
    try:
        write_png(document, out / "figure1.png")
    except ImportError:
        print("figure1: matplotlib is not installed, so no PNG was drawn; install the plot extra with "
              "`pip install 'neotaxis[plot]'` (or run `bash scripts/setup`)", file=sys.stderr)
        return 1
    print(f"figure1: wrote {out / 'figure1.png'}", file=sys.stderr)
    return 0
