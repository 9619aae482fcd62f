"""The neotaxis system's settings: :class:`NeotaxisConfig`.

Settings left ``None`` are the network's (:class:`~neotorch.neotaxis.Network`); a system keeps its configuration
with them filled in (:func:`~neotorch.neotaxis.resolve`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

from neotorch._validation import check_non_negative, check_positive
from neotorch.neotaxis.networks import network, resolve

__all__ = ["NeotaxisConfig"]


@dataclass(frozen=True)
class NeotaxisConfig:
    """The system's settings. The defaults are the project's documented choices (``--profile default``).

    Args:
        network: a name in :data:`~neotorch.neotaxis.NETWORKS` (``"som"``, ``"tkm"``, ``"kmeans"``, ``"gas"``,
            ``"gwr"``).
        tuned_network: build the network with the project's settings (:attr:`Network.tuned`)
            rather than its class defaults (the paper's).
        units: units per clustering network (the paper's robot had room for 12; the capacity of a
            growing one); ``None`` takes the network's (:attr:`Network.units`: 12, GWR 50).
        lag: lag vector length for the lagged networks (the paper: the reading and the previous five).
        tau: habituation time constant, in cycles (Stanley's ``tau``); ``None`` takes the network's
            (:attr:`Network.tau`: 10; ring SOM, K-means, GWR 2; TKM 11). 10 keeps a unit that wins every
            cycle above the threshold for nine cycles (exact step, alpha 1.05): long enough to collect
            ``confirm`` novel cycles from a new constant stimulus with margin, short enough that a known
            stimulus landing on another sensor is boring within the settle period.
        alpha: Stanley's ``alpha``; the resting level under constant stimulus is ``1 - 1/alpha``.
        recovery_tau: time constant, in cycles, of recovery while a unit does not fire (with
            forgetting); ``None`` takes the network's (:attr:`Network.recovery_tau`: 150, TKM 300);
            equal to ``tau`` is Stanley's single equation. Much slower than ``tau``, so that a flashing
            light, whose lag vectors spread over several units that each fire only now and then, does
            become boring.
        integrator: ``"exact"`` or ``"euler"`` (see :class:`neotorch.Habituation`).
        forgetting: whether units that do not fire recover (Table 1's "forgetting on").
        neighbour_stimulus: the stimulus given to the winner's ring neighbours' synapses (networks
            without neighbours, K-means and Neural Gas, ignore it).
        resolution: units whose weights lie within this of the winner's in every component (reading
            units; 3/255 is three 8-bit steps) are its *twins*: the novelty is their lowest efficacy
            and the winner is new only if none has fired (see above). Rule of thumb: two to three
            times the sensor noise. 0 switches merging off (the paper's filter as written).
        vigilance: an input farther than this from the winner's prototype in some component (reading
            units) is novel and new whatever the winner's habituation; 0 switches it off, ``None``
            takes the network's tuned value (:attr:`Network.vigilance`; 0 with the paper profile).
            Rule of thumb: more than the noise and the transients of a known input, less than the
            swing of a new light (0.4 at 1 m here).
        recruit: an input farther than this from the winner's prototype in some component (reading units)
            is given the unit that has gone longest without winning, reset as new (the networks of fixed
            size, see :class:`neotorch.NoveltyFilter`); 0 switches it off, ``None`` takes the network's
            (:attr:`Network.recruit`; 0 with the paper profile). A fixed network otherwise has no unit for
            an input unlike all it has learned, and the habituation of the unit nearest to it (the dark's,
            say) decides its novelty.
        threshold: the boredom threshold; novelty at or below it is ignored.
        confirm: novel cycles among the last ``span`` a sensor needs to be a candidate (1: the
            paper's comparator as written; ``>= lag`` keeps a change's transitional lag vectors from
            turning the robot on their own); ``None`` takes the network's (:attr:`Network.confirm`: 6, the
            ring SOM 7).
        span: cycles over which the evidence is counted. Rule of thumb: about two periods of the
            slowest flashing stimulus that should count as one stimulus.
        bypass: favour candidates won by a never-fired unit within the span.
        shared_filter: one novelty filter per robot for all its sensors.
    """

    network: str = "som"
    tuned_network: bool = True
    units: int | None = None
    lag: int = 6
    tau: float | None = None
    alpha: float = 1.05
    recovery_tau: float | None = None
    integrator: str = "exact"
    forgetting: bool = True
    neighbour_stimulus: float = 0.0
    resolution: float = 3.0 / 255.0
    vigilance: float | None = None
    recruit: float | None = None
    threshold: float = 0.4
    confirm: int | None = None
    span: int = 16
    bypass: bool = True
    shared_filter: bool = False

    def __post_init__(self) -> None:
        network(self.network)
        if (self.units is not None and self.units < 1) or self.lag < 1:
            raise ValueError(f"units and lag must be >= 1, got units={self.units}, lag={self.lag}")
        confirm = resolve(self).confirm
        if not 1 <= confirm <= self.span:
            given = "" if self.confirm is not None else f" (the {self.network} network's)"
            raise ValueError(f"need 1 <= confirm <= span cycles, got confirm={confirm}{given}, span={self.span}")
        if not 0.0 <= self.threshold < 1.0:
            raise ValueError(f"threshold must be in [0, 1), got {self.threshold}")
        for check, names in (
            (check_positive, ("tau", "alpha", "recovery_tau")),
            (check_non_negative, ("resolution", "neighbour_stimulus", "vigilance", "recruit")),
        ):
            for name in names:
                if (value := getattr(self, name)) is not None:  # None: the network's value
                    check(name, value)

    @classmethod
    def paper(cls, **changes: Any) -> NeotaxisConfig:
        """The paper's constants (section 4), as this project reads them (``--profile paper``).

        ``tau = 0.1`` read as the rate of a discrete (Euler) update: a time constant of 10 cycles;
        ``alpha = 0.5`` (its resting level is negative; the efficacy is clamped at 0); the same
        equation for recovery (``recovery_tau = tau``, no separate recovery rate); 12 units;
        ``beta = 0.1`` read as the stimulus given to the winner's ring neighbours; threshold 0.4; the comparator as written (``confirm = span =
        1``: the first novel cycle decides); no twin merging, vigilance or recruitment; the networks at their
        class defaults (learning rate 0.25, the TKM's kernel width 1).
        """
        return replace(
            cls(),
            units=12,
            tau=10.0,
            alpha=0.5,
            recovery_tau=10.0,
            integrator="euler",
            neighbour_stimulus=0.1,
            threshold=0.4,
            confirm=1,
            span=1,
            resolution=0.0,
            vigilance=0.0,
            recruit=0.0,
            tuned_network=False,
            **changes,
        )

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data."""
        return asdict(self)
