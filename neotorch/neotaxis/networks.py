"""The clustering networks the neotaxis system can use, and the settings each one brings.

:data:`NETWORKS` maps a name to a :class:`Network`: the clusterer's class and the project's settings for it.
A configuration (:class:`~neotorch.neotaxis.NeotaxisConfig`, :class:`~neotorch.neotaxis.AgentConfig`) may
leave some settings to its network (``None``); :func:`resolve` fills in every one of them at once, for the
system and the agent alike.

>>> sorted(NETWORKS)
['gas', 'gwr', 'kmeans', 'onboard-kmeans', 'onboard-som', 'onboard-tkm', 'som', 'tkm']
>>> from neotorch.neotaxis import NeotaxisConfig
>>> resolve(NeotaxisConfig(network="gwr"))
Resolved(units=50, tau=2.0, recovery_tau=150.0, vigilance=0.0, recruit=0.0, options={'firing_threshold': 1.0, 'activity_threshold': 0.85}, confirm=6, settle=10.0, calm=16, dwell=2.0)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from neotorch.clusterer import Clusterer
from neotorch.grow_when_required import GrowWhenRequired
from neotorch.neural_gas import NeuralGas
from neotorch.online_kmeans import OnlineKMeans
from neotorch.ring_som import RingSOM
from neotorch.temporal_kohonen_map import TemporalKohonenMap

if TYPE_CHECKING:
    from neotorch.neotaxis.agent import AgentConfig
    from neotorch.neotaxis.config import NeotaxisConfig

__all__ = ["NETWORKS", "Network", "Resolved", "network", "resolve"]


@dataclass(frozen=True)
class Network:
    """A clustering network the system can use.

    Attributes:
        build: makes the clusterer: a :class:`~neotorch.Clusterer` class, or anything called like one
            (``build(units=, dim=, filters=, generator=, device=, dtype=, **options)``, ``units`` the
            capacity of a growing network).
        lagged: whether it sees the lag vector (``True``) or the newest reading only (``--profile default``).
        paper_lagged: the same for the paper profile (``tuned_network`` off); ``None``: as ``lagged``. The paper's
            TKM sees the newest reading only (section 4), the project's the lag vector.
        tuned: the project's settings of the network's own parameters (``--profile default``); the
            paper profile uses the class defaults, which are the paper's (learning rate 0.25, the
            TKM's kernel width 1).
        vigilance: the project's vigilance for this network (see :class:`~neotorch.neotaxis.NeotaxisConfig`;
            with ``tuned``: the paper profile has none).
        units, tau, recovery_tau: the project's network size and habituation time constants for this
            network (see :class:`~neotorch.neotaxis.NeotaxisConfig`).
        recruit: the project's recruitment distance for this network (see
            :class:`~neotorch.neotaxis.NeotaxisConfig`; with ``tuned``: the paper profile has none).
        settle: the project's settle period for this network, seconds (see
            :class:`~neotorch.neotaxis.AgentConfig`): how long a robot holds still after a turn.
        calm: the project's calm count for this network, cycles (see :class:`~neotorch.neotaxis.AgentConfig`):
            how long a sensor must have been calm before it may decide during the settle period.
        dwell: the project's dwell for this network, seconds (see :class:`~neotorch.neotaxis.AgentConfig`):
            how long a robot keeps watching what it decided on before it turns.
        confirm: the project's evidence for this network: novel cycles among the last ``span`` a sensor needs
            to be a candidate (see :class:`~neotorch.neotaxis.NeotaxisConfig`).
        onboard: for the chip's networks, the network the 68HC11's onboard firmware runs (``"som"``,
            ``"kmeans"``, ``"tkm"``): the robot's whole system is then the firmware's fixed-point one
            (:class:`~neotorch.neotaxis.onboard.Onboard`, its settings these quantised), not the float
            :class:`~neotorch.neotaxis.Neotaxis`; ``build`` and the rest are the float network it stands for.
            ``None``: a float network.
    """

    build: Callable[..., Clusterer]
    lagged: bool
    tuned: Mapping[str, float] = field(default_factory=dict)
    paper_lagged: bool | None = None
    vigilance: float = 0.0
    recruit: float = 0.0
    units: int = 12
    tau: float = 10.0
    recovery_tau: float = 150.0
    settle: float = 4.0
    calm: int = 0
    dwell: float = 0.0
    confirm: int = 6
    onboard: str | None = None

    def input_lagged(self, tuned: bool) -> bool:
        """Whether the network sees the lag vector, with the project's settings (``tuned``) or the paper's."""
        return self.lagged if tuned or self.paper_lagged is None else self.paper_lagged


# The tuned settings (docs/robustness.md, "Mechanisms", measures each by taking it away over the scenario family):
# - every network but the Neural Gas (which has no tuned settings) watches what it decided on for 2 s before it
#   turns (dwell), so that the detecting sensor has learned the stimulus: a second copy on that sensor is familiar
#   without forgetting. It habituates fast (tau 2 cycles) so that 2 s is enough, and forgets slowly (recovery 150
#   cycles): with forgetting a copy a stage later is novel again. While it watches, a decision for another sensor
#   more novel than the waiting one was takes its place (the agent's redirect): with forgetting, a flash watched for
#   a whole stage is now and then novel just above the threshold, and a decision on it just before a light went off
#   used to take the robot away from the event.
# - the settle period after a turn is per sensor (calm 16 cycles, at most 10 s): a sensor that has learned what
#   the turn brought onto it decides at once, one that has not stays out of the comparator until it has.
# - the fixed networks (ring SOM, K-means, TKM) have 24 units, vigilance 0.1 and recruitment at 0.1: an input unlike
#   every prototype gets the least recently used unit of its own, which habituates to it while it is watched, rather
#   than pulling a habituated unit (the dark's, say) onto it. K-means learns slowly (lr 0.02); the ring SOM keeps the
#   paper's 0.25 for the winner and moves its neighbours at a tenth of that (0.025), so that the units around a
#   winner keep standing for what they stood for.
# - the ring SOM needs 7 novel cycles of the last 16 to decide (the others 6): a step in a reading (a light going
#   off) gives lag - 1 = 5 lag vectors that mix the two levels, each new to a sensor that never saw that step, and
#   the SOM's fast learning makes the odd noisy cycle novel too; with 6, that sixth cycle decides whether the step
#   alone turns the robot (Experiment 1's light off without forgetting: 0.68 of the seeds kept it still).
# - the TKM (the paper's sees the newest reading only) sees the lag vector, as the others do, and has their settings
#   (24 units, vigilance and recruitment 0.1, tau 2, recovery 150, settle 10 s, calm 16, dwell 2 s). One reading at a
#   time, a slow flash's bright readings win the unit that a constant light as bright won, so a sensor that watched A
#   for the dwell finds B familiar; the lag vector tells them apart. Three changes make its units stand for what they
#   win, as the others' do: (1) the plain Kohonen move (trace_gamma 0, Chappell and Taylor's update): with the paper's
#   discounted sum a prototype converges to the leaky mean of the inputs it wins, which for a flash in the lag vector
#   lies about gamma x 0.4 = 0.16 off the input in the components that just changed, beyond the recruitment distance,
#   so after a few seconds of watching a flash every phase of it recruits a fresh unit again and is novel; (2) a
#   recruited unit wins the step it is recruited in (it is given the activity for that, see TemporalKohonenMap),
#   otherwise the unit whose leaky activity carries the last inputs keeps winning, far from the input, and the input is
#   novel and recruits again every cycle; (3) only the winner learns (radius 0): recruitment hands out the least
#   recently used unit, so ring neighbours stand for unrelated stimuli (successive phases of a flash, say), and
#   dragging them along (even at a tenth of the rate) moves them off what they stand for. Its kernel width is 0.4
#   (6 components: 0.2 and 0.4 measure the same).
# - GWR ("Grow When Required") inserts a node whenever an input matches none (firing threshold 1, activity
#   threshold 0.85), in up to 50 slots; recruitment is its own insertion.
#: Network name -> :class:`Network`. Adding a clusterer to the system is one entry here.
NETWORKS: dict[str, Network] = {
    "som": Network(
        RingSOM, lagged=True, tuned={"neighbour_lr": 0.025}, vigilance=0.1, recruit=0.1, units=24, tau=2.0, settle=10.0,
        calm=16, dwell=2.0, confirm=7,
    ),
    "tkm": Network(
        TemporalKohonenMap, lagged=True, paper_lagged=False,
        tuned={"lr": 0.05, "width": 0.4, "radius": 0, "trace_gamma": 0.0}, vigilance=0.1, recruit=0.1, units=24,
        tau=2.0, settle=10.0, calm=16, dwell=2.0,
    ),
    "kmeans": Network(
        OnlineKMeans, lagged=True, tuned={"lr": 0.02}, vigilance=0.1, recruit=0.1, units=24, tau=2.0, settle=10.0,
        calm=16, dwell=2.0,
    ),
    "gas": Network(NeuralGas, lagged=True),
    "gwr": Network(
        GrowWhenRequired,
        lagged=True,
        tuned={"firing_threshold": 1.0, "activity_threshold": 0.85},
        units=50,
        tau=2.0,
        recovery_tau=150.0,
        settle=10.0,
        calm=16,
        dwell=2.0,
    ),
}
# The onboard firmware's networks (docs/onboard.md): the float network's settings, in the chip's arithmetic.
# Their settings are the chip's own (its parameter block, docs/onboard.md), fixed here: 12 units, no dwell.
NETWORKS.update(
    {
        "onboard-som": Network(
            RingSOM, lagged=True, vigilance=0.25, units=12, tau=10.0, recovery_tau=150.0, settle=4.0, onboard="som"
        ),
        "onboard-kmeans": Network(
            OnlineKMeans, lagged=True, tuned={"lr": 0.02}, units=12, tau=10.0, recovery_tau=150.0, settle=4.0,
            onboard="kmeans",
        ),
        "onboard-tkm": Network(
            TemporalKohonenMap, lagged=False, tuned={"lr": 0.05, "width": 0.2}, units=12, tau=10.0,
            recovery_tau=150.0, settle=6.0, onboard="tkm",
        ),
    }
)


def network(name: str) -> Network:
    """The registered network ``name``.

    >>> network("hopfield")
    Traceback (most recent call last):
    ...
    ValueError: unknown network 'hopfield'; valid networks: som, tkm, kmeans, gas, gwr, onboard-som, onboard-kmeans, onboard-tkm
    """
    if name not in NETWORKS:
        raise ValueError(f"unknown network {name!r}; valid networks: {', '.join(NETWORKS)}")
    return NETWORKS[name]


@dataclass(frozen=True)
class Resolved:
    """Every setting a configuration may leave to its network, resolved: the configuration's value where it
    gives one, the network's (:class:`Network`) where it leaves ``None``.

    Attributes:
        units, tau, recovery_tau, vigilance, recruit: the system's (:class:`~neotorch.neotaxis.NeotaxisConfig`);
            the network's vigilance and recruitment apply with ``tuned_network`` only (0 without).
        options: the network's own settings for its constructor: :attr:`Network.tuned` with
            ``tuned_network``, none without (the class defaults, the paper's).
        confirm: the system's (:class:`~neotorch.neotaxis.NeotaxisConfig`), cycles.
        settle, calm, dwell: the agent's (:class:`~neotorch.neotaxis.AgentConfig`): seconds, cycles, seconds.
    """

    units: int
    tau: float
    recovery_tau: float
    vigilance: float
    recruit: float
    options: Mapping[str, float]
    confirm: int
    settle: float
    calm: int
    dwell: float


def resolve(system: NeotaxisConfig, agent: AgentConfig | None = None) -> Resolved:
    """The settings ``system`` and ``agent`` leave to ``system.network``, filled in (``agent=None``: all of the
    agent's are the network's). The one place where "``None``: the network's value" is decided.

    >>> from neotorch.neotaxis import AgentConfig, NeotaxisConfig
    >>> r = resolve(NeotaxisConfig(network="som", tau=5.0), AgentConfig(settle=1.0))
    >>> r.units, r.tau, r.vigilance, r.settle, r.dwell
    (24, 5.0, 0.1, 1.0, 2.0)
    >>> resolve(NeotaxisConfig.paper(network="som")).vigilance
    0.0
    """
    spec = network(system.network)
    tuned = system.tuned_network

    def given(value: float | None, default: float) -> float:
        return default if value is None else value

    return Resolved(
        units=spec.units if system.units is None else system.units,
        tau=given(system.tau, spec.tau),
        recovery_tau=given(system.recovery_tau, spec.recovery_tau),
        vigilance=given(system.vigilance, spec.vigilance if tuned else 0.0),
        recruit=given(system.recruit, spec.recruit if tuned else 0.0),
        options=dict(spec.tuned) if tuned else {},
        confirm=spec.confirm if system.confirm is None else system.confirm,
        settle=given(None if agent is None else agent.settle, spec.settle),
        calm=spec.calm if agent is None or agent.calm is None else agent.calm,
        dwell=given(None if agent is None else agent.dwell, spec.dwell),
    )
