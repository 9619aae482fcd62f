"""The River adapter passes River's own estimator checks (on a small local stream instead of River's download)."""

from __future__ import annotations

import math
import random
from collections.abc import Iterator
from typing import Any

import pytest

checks = pytest.importorskip("river.checks")
pytest.importorskip("sklearn")  # River's ROC AUC check uses it

from neotorch.river_adapter import RiverNoveltyDetector


def stream(readings: int) -> list[tuple[dict[str, float], int]]:
    """Three features of a noisy cycle; every 17th reading after the warm-up has a spike on the first (label 1)."""
    rng = random.Random(0)
    out = []
    for k in range(readings):
        x = {"a": math.sin(k / 5) + rng.gauss(0, 0.05), "b": math.cos(k / 7) + rng.gauss(0, 0.05), "c": float(k % 3)}
        label = int(k > 30 and k % 17 == 0)
        if label:
            x["a"] = 5.0
        out.append((x, label))
    return out


def local_datasets(model: Any, scale: int = 1) -> Iterator[list[tuple[dict[str, float], int]]]:
    yield stream(80 * min(scale, 2))


def test_river_estimator_checks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(checks, "_yield_datasets", local_datasets)
    model = RiverNoveltyDetector(warmup=16, units=8, seed=0)
    names = []
    for check in checks.yield_checks(model):
        check(model.clone())
        names.append(check.__name__)
    assert {"check_roc_auc", "check_shuffle_features_no_impact", "check_predict_one_pure",
            "check_emerging_features", "check_clone_is_independent"} <= set(names)  # fmt: skip


def test_score_one_is_the_largest_feature_score_and_unseen_features_score_0() -> None:
    model = RiverNoveltyDetector(warmup=24, seed=0)
    for x, _ in stream(100):
        model.learn_one(x)
    quiet = {"a": 0.0, "b": 1.0}
    assert model.score_one({"unseen": 3.0}) == 0.0
    assert model.score_one({**quiet, "a": 5.0}) == max(model.score_one({"a": 5.0}), model.score_one({"b": 1.0}))
    with pytest.raises(ValueError, match="units: expected an int >= 1"):
        RiverNoveltyDetector(units=0)
