"""neotorch: habituation-based novelty detection as online PyTorch modules (Marsland, Nehmzow & Shapiro, 2000)."""

from neotorch.agent import Agent, AgentConfig, AgentStep
from neotorch.alarm import Alarm
from neotorch.clusterer import Clusterer, ClusterStep, PrototypeClusterer
from neotorch.grow_when_required import GrowWhenRequired
from neotorch.habituation import Habituation
from neotorch.lag_vector import LagVector
from neotorch.neotaxis import Neotaxis, NeotaxisConfig, NeotaxisStep
from neotorch.neural_gas import NeuralGas
from neotorch.novelty_detector import DetectorConfig, NoveltyDetector
from neotorch.novelty_filter import NoveltyFilter, NoveltyResult
from neotorch.online_kmeans import OnlineKMeans
from neotorch.ring_som import RingSOM
from neotorch.robot import Robot, SensorFrame
from neotorch.stream_scaler import StreamScaler
from neotorch.temporal_kohonen_map import TemporalKohonenMap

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
    "RingSOM",
    "Robot",
    "SensorFrame",
    "StreamScaler",
    "TemporalKohonenMap",
]
