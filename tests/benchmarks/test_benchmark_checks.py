"""Each benchmark's correctness check passes on a short stream: neotorch and the references choose the same winners.

The checks raise SystemExit on a disagreement; here they run on short streams only (no timing).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from benchmarks import robot_step, sequence
from benchmarks.reference import (
    NumpyFilter,
    PythonFilter,
    check_same,
    paper_filter,
    repeating_stream,
    uniform_stream,
)


def test_robot_step_check_passes() -> None:
    assert robot_step.check_same_filter(300) >= 0


@pytest.mark.parametrize("filters", [1, 4])
def test_sequence_check_passes(filters: int) -> None:
    assert sequence.check_sequence(filters, 300) >= 0


@pytest.mark.parametrize(("units", "dim", "sparse"), [(12, 6, False), (100, 64, False), (100, 64, True)])
def test_numpy_reference_check_passes(units: int, dim: int, sparse: bool) -> None:
    model = paper_filter(units, dim, 8, torch.float64)
    reference = NumpyFilter(model.clusterer.weight.numpy(), sparse=sparse)
    assert check_same("test", model, reference, uniform_stream(60, 8, dim, seed=0)) >= 0


def test_check_catches_a_different_filter() -> None:
    model = paper_filter(12, 6, 2, torch.float64)
    other = PythonFilter(np.random.default_rng(9).random((2, 12, 6)))  # other initial weights
    with pytest.raises(SystemExit, match="different winners"):
        check_same("test", model, other, repeating_stream(50, 2, 6, seed=0))
