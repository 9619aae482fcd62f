"""The paper's robot brain: the neotaxis system of Figure 4 and the agent that drives a robot with it.

Built from the library's modules (:mod:`neotorch`), which know nothing of it; one job a module:

* :mod:`~neotorch.neotaxis.networks`: the clustering networks the system can use (:data:`NETWORKS`) and
  :func:`resolve`, which fills in every setting a configuration leaves to its network;
* :mod:`~neotorch.neotaxis.config`: :class:`NeotaxisConfig`, the system's settings;
* :mod:`~neotorch.neotaxis.comparator`: :func:`comparator`, which sensor a robot turns to;
* :mod:`~neotorch.neotaxis.system`: :class:`Neotaxis`, the batched bank of novelty filters with its evidence
  and comparator;
* :mod:`~neotorch.neotaxis.agent`: :class:`Agent`, the loop that turns a robot towards what is novel;
* :mod:`~neotorch.neotaxis.robot`: :class:`Robot`, the interface every robot offers the agent.
"""

from neotorch.neotaxis.agent import DWELL, HOLD, READY, TURN, Agent, AgentConfig, AgentStep, run
from neotorch.neotaxis.comparator import comparator
from neotorch.neotaxis.config import NeotaxisConfig
from neotorch.neotaxis.networks import NETWORKS, Network, Resolved, network, resolve
from neotorch.neotaxis.robot import Robot, SensorFrame
from neotorch.neotaxis.system import Neotaxis, NeotaxisStep

__all__ = [
    "DWELL",
    "HOLD",
    "NETWORKS",
    "READY",
    "TURN",
    "Agent",
    "AgentConfig",
    "AgentStep",
    "Neotaxis",
    "NeotaxisConfig",
    "NeotaxisStep",
    "Network",
    "Resolved",
    "Robot",
    "SensorFrame",
    "comparator",
    "network",
    "resolve",
    "run",
]
