"""The neotaxis system of the paper's Figure 4: one novelty filter per sensor, a comparator and a bypass.

Every cycle each sensor's reading is classified by its own novelty filter (a clustering network whose
winning unit passes its output through a habituable synapse, :class:`neotorch.NoveltyFilter`). The
networks see the sensor's lag vector (the current reading and the previous five,
:class:`neotorch.LagVector`); the paper's Temporal Kohonen Map (``--profile paper``) keeps its own
history and sees the newest reading only. The filters of all sensors of all ``B`` robots run as one
batched bank of ``B * sensors`` filters (or ``B`` filters with ``shared_filter``).

The novelty of a sensor (section 3 of the paper, with the rules this project adds):

* *Novelty*: the efficacy, before this cycle's habituation, of the winner's synapse, merged over the
  winner's *twins* (units whose prototype lies within ``resolution`` of the winner's in every
  component): the lowest efficacy among them; and *new* only if none of them has ever fired.
* *Vigilance* (per network; the ring SOM's is 0.25): an input farther than ``vigilance`` from the
  winner's prototype in some component is novel (novelty 1, new) whatever the winner's habituation.
  A ring SOM that has seen only darkness for a long time collapses onto it; a new light would
  otherwise be won by a habituated dark unit and pass unnoticed.
* *Novel*: a sensor is novel in a cycle when its novelty exceeds the boredom ``threshold`` (0.4).

Twins and vigilance are the novelty filter's own rules (:class:`neotorch.NoveltyFilter`, its
``resolution`` and ``vigilance``), which the system configures.

The comparator and its bypass:

* *Evidence*: a sensor is a *candidate* when it is novel now and has been novel in at least
  ``confirm`` of the last ``span`` cycles (6 of 16). A change of reading takes ``lag - 1`` = 5
  cycles to pass through the lag vector, and the transitional vectors of a change between two known
  inputs are novel in themselves: with ``confirm > lag - 1`` a change alone cannot make a candidate,
  the input that follows it must be novel too (so switching off a light whose dark is familiar gives
  no response without forgetting). Counting within a span rather than demanding consecutive cycles
  lets a flashing light through, whose on and off windows alternate between novel and familiar
  units. ``confirm = span = 1`` is the paper's comparator as written.
* *Bypass*: a candidate that was won by a never-fired unit within the span is *new*. New candidates
  are favoured over all others; of several new candidates the one with the strongest current reading
  wins ("if two new signals were detected simultaneously, the stronger one was used"). Without a new
  candidate, the candidate with the largest novelty wins. Remaining ties go to the lower sensor index.
* Otherwise nothing happens and the cycle repeats (decision ``-1``).

The system decides; it does not move. Turning towards the winning sensor, and when the robot is
blind or deciding, is :class:`~neotorch.neotaxis.Agent`'s job. Robots marked inactive in a call (those
that are turning) are left exactly as they were: their filters, lag vectors and evidence do not move,
because each module is told which of its rows take the step (its ``active`` mask), not by undoing it.

``shared_filter`` (the paper's other suggestion, end of section 4): one novelty filter per robot
watches all its sensors, fed each cycle with the sensors' inputs one after another in sensor order;
the memory of which sensor saw what is each sensor's own lag vector, novelty and evidence, which pick
the direction. A stimulus one sensor has learned is then familiar to all of them.

Example:
    >>> import torch
    >>> g = torch.Generator().manual_seed(0)
    >>> system = Neotaxis(batch_size=2, sensors=4, config=NeotaxisConfig(network="kmeans"), generator=g)
    >>> dark = torch.full((2, 4), 0.1)
    >>> for _ in range(40):
    ...     step = system(dark)
    >>> bool((step.decision == -1).all())
    True
    >>> light = dark.clone(); light[0, 1] = 0.9
    >>> decisions = [system(light).decision.tolist() for _ in range(12)]
    >>> [d for d in decisions if d != [-1, -1]][0]
    [1, -1]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import NamedTuple

import torch
from torch import Tensor, nn

from neotorch.habituation import Habituation
from neotorch.lag_vector import LagVector
from neotorch.neotaxis.comparator import comparator
from neotorch.neotaxis.config import NeotaxisConfig
from neotorch.neotaxis.networks import network, resolve
from neotorch.novelty_filter import NoveltyFilter

__all__ = ["Neotaxis", "NeotaxisStep"]


class NeotaxisStep(NamedTuple):
    """What the system made of one sensor frame of ``B`` robots with ``S`` sensors.

    Attributes:
        novelty: ``(B, S)`` each sensor's novelty (its winner's efficacy before habituating).
        winner: ``(B, S)`` long, each sensor's winning unit.
        new: ``(B, S)`` bool, the winner had never fired before.
        evidence: ``(B, S)`` long, cycles among the last ``span`` in which each sensor was novel.
        decision: ``(B,)`` long, the sensor the comparator chose, ``-1`` for none.
    """

    novelty: Tensor
    winner: Tensor
    new: Tensor
    evidence: Tensor
    decision: Tensor


class Neotaxis(nn.Module):
    """Per-sensor novelty filters, comparator and bypass for ``B`` robots (the paper's Figure 4).

    Args:
        batch_size: ``B``, robots (worlds) driven together.
        sensors: ``S``, light sensors per robot.
        config: a :class:`NeotaxisConfig`; kept as :attr:`config` with the settings it leaves to the
            network (``None``) filled in with the network's.
        generator: draws the clusterers' initial weights (``None``: torch's global generator, as
            torch's own modules do).
        seeds: one integer per robot instead of ``generator``: robot ``b``'s filters are drawn as if
            it were alone, from a generator seeded with ``seeds[b]``, so that its run does not depend
            on the batch it is in. Neither ``seeds`` nor ``generator`` touches the global generator.

    Shape:
        ``forward(readings (B, S), active (B,) bool or None, eligible (B, S) bool or None)`` ->
        :class:`NeotaxisStep`.

    Buffers:
        recent_novel: ``(B, S, span)`` bool, whether each sensor was novel in each of the last
            ``span`` cycles (newest first).
        recent_new: ``(B, S, span)`` bool, whether its winner had never fired, in each of them.
    """

    recent_novel: Tensor
    recent_new: Tensor
    lag: LagVector | None

    def __init__(
        self,
        batch_size: int,
        sensors: int,
        config: NeotaxisConfig | None = None,
        *,
        generator: torch.Generator | None = None,
        seeds: Sequence[int] | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__()
        if batch_size < 1 or sensors < 1:
            raise ValueError(f"batch_size and sensors must be >= 1, got {batch_size} and {sensors}")
        config = config or NeotaxisConfig()
        spec = network(config.network)
        if spec.onboard is not None:
            raise ValueError(
                f"network {config.network!r} is the onboard firmware's whole system in the chip's arithmetic: "
                "build it with neotorch.neotaxis.onboard.Onboard.for_robots, not Neotaxis"
            )
        settings = resolve(config)
        units, tau, recovery_tau, options = settings.units, settings.tau, settings.recovery_tau, settings.options
        self.config = config = replace(
            config,
            units=units,
            tau=tau,
            recovery_tau=recovery_tau,
            vigilance=settings.vigilance,
            recruit=settings.recruit,
            confirm=settings.confirm,
        )
        self.confirm = settings.confirm  #: novel cycles among the last ``span`` that make a sensor a candidate
        self.batch_size = batch_size
        self.sensors = sensors
        filters = batch_size if config.shared_filter else batch_size * sensors
        lagged = spec.input_lagged(config.tuned_network)
        dim = config.lag if lagged else 1
        if seeds is not None and len(seeds) != batch_size:
            raise ValueError(f"seeds must hold one integer per robot ({batch_size}), got {len(seeds)}")
        clusterer = spec.build(
            units=units,
            dim=dim,
            filters=filters,
            # with seeds, the bank's own draws are replaced below: drawn from a generator of their own, not torch's
            generator=torch.Generator() if seeds is not None else generator,
            device=device,
            dtype=dtype,
            **options,
        )
        if seeds is not None:
            per = filters // batch_size
            state = clusterer.state_dict(keep_vars=True)
            for b, seed in enumerate(seeds):
                alone = spec.build(
                    units=units,
                    dim=dim,
                    filters=per,
                    generator=torch.Generator().manual_seed(int(seed)),
                    device=device,
                    dtype=dtype,
                    **options,
                )
                for name, tensor in alone.state_dict().items():
                    state[name][b * per : (b + 1) * per].copy_(tensor)
        habituation = Habituation(
            units,
            tau=tau,
            alpha=config.alpha,
            forgetting=config.forgetting,
            recovery_tau=recovery_tau,
            integrator=config.integrator,
            filters=filters,
            device=device,
            dtype=dtype,
        )
        # the neighbours' stimulus (the paper's beta) is for the networks of fixed ring topology (SOM, TKM); K-means,
        # the Neural Gas and GWR (whose graph neighbours change every step) get none
        ringed = bool(clusterer.neighbour_table().any())
        neighbour_stimulus = config.neighbour_stimulus if ringed else 0.0
        self.filter = NoveltyFilter(
            clusterer,
            habituation,
            neighbour_stimulus=neighbour_stimulus,
            resolution=config.resolution,
            vigilance=settings.vigilance,
            recruit=settings.recruit,
        )
        # every sensor keeps its own lag vector, also with a shared filter
        self.lag = (
            LagVector(config.lag, filters=batch_size * sensors, device=device, dtype=dtype)
            if lagged
            else None
        )
        shape = (batch_size, sensors, config.span)
        self.register_buffer("recent_novel", torch.zeros(shape, dtype=torch.bool, device=device))
        self.register_buffer("recent_new", torch.zeros(shape, dtype=torch.bool, device=device))

    def reset_state(self) -> None:
        """Forget the running state (fired units, habituation, lag vectors, evidence); weights stay."""
        self.filter.reset_state()
        if self.lag is not None:
            self.lag.reset_state()
        self.recent_novel.zero_()
        self.recent_new.zero_()

    @torch.no_grad()
    def forward(
        self, readings: Tensor, active: Tensor | None = None, eligible: Tensor | None = None
    ) -> NeotaxisStep:
        """Classify one frame, update the evidence and run the comparator.

        Args:
            readings: ``(B, S)`` sensor readings in ``[0, 1]``.
            active: ``(B,)`` bool, robots whose filters see this frame; the others are left exactly as
                they were (their outputs say what their filters would have made of the frame, and their
                decision is -1). ``None``: all. The mask goes through the bank to every module (the
                filters, the lag vectors, the evidence): a robot that is not active is not stepped.
            eligible: ``(B, S)`` bool, the sensors that may be candidates this cycle (the others learn and
                count evidence as usual, but the comparator does not choose them); ``None``: all.
        """
        b, s = self.batch_size, self.sensors
        if readings.shape != (b, s):
            raise ValueError(f"readings must have shape ({b}, {s}), got {tuple(readings.shape)}")
        if active is not None:
            if active.shape != (b,) or active.dtype != torch.bool:
                raise ValueError(
                    f"active must have shape ({b},) and dtype torch.bool, got {tuple(active.shape)} {active.dtype}"
                )
            if bool(active.all()):
                active = None
        if eligible is not None and (eligible.shape != (b, s) or eligible.dtype != torch.bool):
            raise ValueError(
                f"eligible must have shape ({b}, {s}) and dtype torch.bool, got {tuple(eligible.shape)} {eligible.dtype}"
            )
        # the rows of the robots' sensors' lag vectors (and filters), and of the filters (one per robot if shared)
        sensor_rows = None if active is None else active.repeat_interleave(s)
        filter_rows = active if self.config.shared_filter else sensor_rows
        x = readings.to(self.recent_new.device, self._dtype()).reshape(b * s)
        inputs = self.lag(x, active=sensor_rows) if self.lag is not None else x.unsqueeze(-1)
        if self.config.shared_filter:
            per_sensor = inputs.reshape(b, s, -1)
            outs = [self._classify(per_sensor[:, k], filter_rows) for k in range(s)]
            novelty, winner, new = (torch.stack(parts, -1) for parts in zip(*outs, strict=True))
        else:
            novelty, winner, new = (t.reshape(b, s) for t in self._classify(inputs, filter_rows))
        novel = novelty > self.config.threshold
        recent_novel = torch.cat([novel.unsqueeze(-1), self.recent_novel[..., :-1]], -1)
        recent_new = torch.cat([(novel & new).unsqueeze(-1), self.recent_new[..., :-1]], -1)
        if active is not None:
            still = ~active.reshape(b, 1, 1)
            recent_novel = torch.where(still, self.recent_novel, recent_novel)
            recent_new = torch.where(still, self.recent_new, recent_new)
        self.recent_novel.copy_(recent_novel)
        self.recent_new.copy_(recent_new)
        evidence = recent_novel.sum(-1)
        candidate = novel & (evidence >= self.confirm)
        if eligible is not None:
            candidate.logical_and_(eligible)
        if bool(candidate.any()):
            decision = comparator(
                novelty, candidate, recent_new.any(-1), readings.to(novelty.dtype), bypass=self.config.bypass
            )
            if active is not None:
                decision.masked_fill_(~active, -1)
        else:  # most cycles have no candidate: the comparator would choose none
            decision = torch.full((b,), -1, dtype=torch.long, device=novelty.device)
        return NeotaxisStep(novelty, winner, new, evidence, decision)

    def _classify(self, inputs: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor, Tensor]:
        """One step of the filter bank, ``active`` its filters that learn: ``(novelty, winner, new)`` of ``inputs``
        ``(filters, dim)``."""
        out = self.filter(inputs, active=active)
        return out.novelty, out.winner, out.new

    def _dtype(self) -> torch.dtype:
        """The floating point type the filters hold (follows ``.to(dtype)``): their synapses' efficacy's."""
        return self.filter.habituation.efficacy.dtype

    def extra_repr(self) -> str:
        c = self.config
        return (
            f"batch_size={self.batch_size}, sensors={self.sensors}, network={c.network!r}, units={c.units}, "
            f"tau={c.tau}, recovery_tau={c.recovery_tau}, threshold={c.threshold}, confirm={c.confirm}, "
            f"bypass={c.bypass}, shared_filter={c.shared_filter}"
        )
