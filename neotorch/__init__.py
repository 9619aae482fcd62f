"""neotorch: habituation-based novelty detection as online PyTorch modules (Marsland, Nehmzow & Shapiro, 2000).

The library: habituable synapses (:class:`Habituation`), the clustering networks (:class:`RingSOM`,
:class:`TemporalKohonenMap`, :class:`OnlineKMeans`, :class:`NeuralGas`, :class:`GrowWhenRequired`), the novelty
filter built from them (:class:`NoveltyFilter`) and the delay line that feeds it (:class:`LagVector`). The paper's
robot brain built from these lives in :mod:`neotorch.neotaxis`; its main names (:class:`Neotaxis`,
:class:`Agent`, ...) can be imported from here too, and are loaded on first use, so that importing the library
does not import the brain.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from neotorch.alarm import Alarm
from neotorch.clusterer import Clusterer, ClusterStep, PrototypeClusterer, RingClusterer
from neotorch.grow_when_required import GrowWhenRequired
from neotorch.habituation import Habituation
from neotorch.lag_vector import LagVector
from neotorch.neural_gas import NeuralGas
from neotorch.novelty_detector import DetectorConfig, NoveltyDetector
from neotorch.novelty_filter import NoveltyFilter, NoveltyResult
from neotorch.online_kmeans import OnlineKMeans
from neotorch.ring_som import RingSOM
from neotorch.stream_scaler import StreamScaler
from neotorch.temporal_kohonen_map import TemporalKohonenMap

if TYPE_CHECKING:
    from neotorch.neotaxis import (
        Agent,
        AgentConfig,
        AgentStep,
        Neotaxis,
        NeotaxisConfig,
        NeotaxisStep,
        Robot,
        SensorFrame,
    )

#: the brain's names offered here, imported from :mod:`neotorch.neotaxis` when first asked for
_BRAIN = ("Agent", "AgentConfig", "AgentStep", "Neotaxis", "NeotaxisConfig", "NeotaxisStep", "Robot", "SensorFrame")

__all__ = [
    "Agent",
    "AgentConfig",
    "AgentStep",
    "Alarm",
    "ClusterStep",
    "Clusterer",
    "DetectorConfig",
    "GrowWhenRequired",
    "Habituation",
    "LagVector",
    "Neotaxis",
    "NeotaxisConfig",
    "NeotaxisStep",
    "NeuralGas",
    "NoveltyDetector",
    "NoveltyFilter",
    "NoveltyResult",
    "OnlineKMeans",
    "PrototypeClusterer",
    "RingClusterer",
    "RingSOM",
    "Robot",
    "SensorFrame",
    "StreamScaler",
    "TemporalKohonenMap",
]


def __getattr__(name: str) -> Any:
    if name in _BRAIN:
        return getattr(importlib.import_module("neotorch.neotaxis"), name)
    raise AttributeError(f"module 'neotorch' has no attribute {name!r}")
