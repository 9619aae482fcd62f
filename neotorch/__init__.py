"""neotorch: habituation-based novelty detection as online PyTorch modules (Marsland, Nehmzow & Shapiro, 2000)."""

from neotorch.clusterer import Clusterer, ClusterStep, PrototypeClusterer
from neotorch.habituation import Habituation
from neotorch.online_kmeans import OnlineKMeans
from neotorch.ring_som import RingSOM
from neotorch.robot import Robot, SensorFrame

__all__ = [
    "ClusterStep",
    "Clusterer",
    "Habituation",
    "OnlineKMeans",
    "PrototypeClusterer",
    "RingSOM",
    "Robot",
    "SensorFrame",
]
