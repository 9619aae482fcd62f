"""The peer libraries a user might pick instead, each doing its own online step on one input vector.

The peers run other algorithms (MiniSom: a rectangular SOM without habituation; River: K-means and Half-Space
Trees), so only their cost per sample is compared, never their output. They come from the ``bench`` extra
(``pip install -e .[bench]``: MiniSom 2.3.6, River 0.27.0) and are imported only here.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

Stepper = Callable[[], object]


def minisom_map(units: int, dim: int, seed: int = 0) -> object:
    """A ``1 x units`` MiniSom map, learning rate 0.25, Gaussian neighbourhood of sigma 1."""
    from minisom import MiniSom

    return MiniSom(1, units, dim, sigma=1.0, learning_rate=0.25, random_seed=seed)


def minisom_step(units: int, stream: npt.NDArray[np.floating]) -> Stepper:
    """MiniSom's online step on one sample of ``stream`` ``(T, dim)`` (cycled): ``winner`` then ``update``."""
    som = minisom_map(units, stream.shape[1])
    rows = itertools.cycle(list(stream))
    clock = iter(range(1 << 62))

    def step() -> object:
        x = next(rows)
        winner = som.winner(x)  # type: ignore[attr-defined]
        som.update(x, winner, next(clock) % 1000, 1000)  # type: ignore[attr-defined]
        return winner

    return step


def river_kmeans_step(units: int, stream: npt.NDArray[np.floating]) -> Stepper:
    """River ``KMeans(n_clusters=units)``: ``learn_one`` and ``predict_one`` (the winner) on one sample."""
    from river import cluster

    model = cluster.KMeans(n_clusters=units, halflife=0.25, seed=0)
    rows = itertools.cycle(_as_dicts(stream))

    def step() -> object:
        x = next(rows)
        model.learn_one(x)  # type: ignore[no-untyped-call]
        return model.predict_one(x)  # type: ignore[no-untyped-call]

    return step


def river_half_space_trees_step(stream: npt.NDArray[np.floating]) -> Stepper:
    """River ``HalfSpaceTrees`` (its defaults: 10 trees of height 8, window 250): ``score_one`` + ``learn_one``."""
    from river import anomaly

    model = anomaly.HalfSpaceTrees(seed=0)
    rows = itertools.cycle(_as_dicts(stream))

    def step() -> object:
        x = next(rows)
        score = model.score_one(x)  # type: ignore[no-untyped-call]
        model.learn_one(x)  # type: ignore[no-untyped-call]
        return score

    return step


def _as_dicts(stream: npt.NDArray[np.floating]) -> list[dict[int, float]]:
    return [dict(enumerate(row.tolist())) for row in stream]

