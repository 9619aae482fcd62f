"""The novelty filter: a clustering network whose winner signals through a habituable synapse (section 2.2)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Self

import torch
from torch import Tensor, nn

from neotorch._fixed import Fixed
from neotorch._grad_mode import without_grad
from neotorch._rows import check_active
from neotorch._validation import check_input, check_non_negative
from neotorch.clusterer import Clusterer
from neotorch.habituation import Habituation

#: elements per ``(chunk, filters, units)`` table in :meth:`NoveltyFilter.forward_sequence` (bounds its memory)
SEQUENCE_CHUNK = 1 << 20


class NoveltyResult(NamedTuple):
    """What a :class:`NoveltyFilter` reports for one input (or, from ``forward_sequence``, stacked over time).

    Attributes:
        novelty: ``(filters,)``, the winner's synaptic efficacy before this step's habituation: ``y0`` for a unit
            that has never been stimulated, falling towards ``y0 - 1/alpha`` as it keeps winning. High = novel.
        winner: ``(filters,)`` long, the winning unit.
        new: ``(filters,)`` bool, whether the winner had never fired before (the paper's bypass).
    """

    novelty: Tensor
    winner: Tensor
    new: Tensor


class NoveltyFilter(nn.Module):
    r"""A novelty filter: ``clusterer`` classifies the input, the winner's habituable synapse gives the output.

    For each filter, one step of :meth:`forward`:

    1. the clusterer takes ``x`` and picks the winner ``k`` (learning, in training);
    2. the output is ``novelty = y_k``, the efficacy of the winner's synapse *before* this step, and ``new``
       whether ``k`` had never fired;
    3. the synapses habituate for one step with stimulus ``S_k = 1`` for the winner,
       ``S_j = neighbour_stimulus`` for its topological neighbours and ``S = 0`` for the rest (which, with
       ``forgetting``, recover towards ``y0``; without it, stay as they are). See :class:`~neotorch.Habituation`.

    So an input that keeps winning the same unit produces less and less output, while an input that wins a
    rarely used unit stands out. In eval mode nothing changes (``forward`` is :meth:`score`). ``forward(x,
    active=mask)``, with a ``(filters,)`` bool mask, lets only the filters whose row is True learn; the others
    report what :meth:`score` says and keep every buffer exactly as it was (a robot that is turning, say).

    **Novelty rules** (options, off by default; :meth:`score` applies them as :meth:`forward` does). Let ``p`` be
    the winner's prototype (its weight row; for a growing clusterer's free slot, the position the step gives the
    unit it puts there, which is compared as a fresh, never-fired unit with efficacy ``y0``):

    * *Twins* (``resolution > 0``): the units ``i`` in use with :math:`\max_d |w_{i d} - p_d| \le`
      ``resolution`` are the winner's twins (the winner included). The novelty is the lowest efficacy among
      them, and ``new`` holds only if none of them has ever fired. Units that learn with the winner at the full
      rate (ring neighbours) converge onto its prototype; without merging, a never-fired one that wins by a hair
      of noise (or, on an exact tie, by the lower index) makes a familiar input look brand new. The price: a
      habituated unit dragged onto a new input's prototype makes that input boring sooner. Rule of thumb: two to
      three times the input noise.
    * *Vigilance* (``vigilance > 0``): an input ``x`` with :math:`\max_d |x_d - p_d| >` ``vigilance`` has no
      unit standing for it, so it is novel whatever the winner's habituation: novelty ``y0``, ``new``. A map that
      has seen one input for a long time collapses onto it (every unit dragged there as some winner's
      neighbour); a new input is then won by a habituated unit and would pass unnoticed. Rule of thumb: more than
      the noise and the transients of a known input, less than the swing of a new one.

    * *Recruitment* (``recruit > 0``, clusterers of fixed size): in training, an input ``x`` with
      :math:`\max_d |x_d - p_d| >` ``recruit`` is given the unit that has gone longest without winning (one that
      never won first, lowest index first): its weights become ``x``, its synapse ``y0``, it has not fired, and it
      wins this step. A fixed network has a unit for each input it has learned and none for one unlike them all;
      vigilance makes such an input novel, recruitment also gives it a unit of its own, which then habituates to
      it as it is watched (so a second copy of it is familiar) instead of dragging a habituated unit that stands for
      something else onto it. :meth:`score` reports such an input as vigilance does: novelty ``y0``, ``new``.

    With a rule on, a training step first scores ``x`` (the rules read the state before the step) and then learns.

    For a clusterer of fixed topology the per-winner habituation coefficients are tabulated once, so the
    habituation step is two table look-ups and an in-place multiply-add. A growing clusterer (``grows``) gives
    its neighbours with every step; the slots it re-initialises get their synapses reset to ``y0`` before the
    winner is read, so a new unit reports ``y0`` and habituates as it wins. Where a growing clusterer's
    side-effect-free winner is a free slot (the one a step would fill), :meth:`score` reports it as such a new
    unit.

    Args:
        clusterer: any :class:`~neotorch.Clusterer`; its ``units`` and ``filters`` must match ``habituation``'s.
        habituation: the synapses, :class:`~neotorch.Habituation` with one synapse per unit.
        neighbour_stimulus: the stimulus (>= 0) given to the synapses of the winner's ring neighbours
            (a reading of the paper's beta as a neighbour rate); 0, the default, stimulates the winner only.
            Refused for a fixed clusterer without neighbours, where it would do nothing.
        resolution: the twins' distance (>= 0, in input units, per component); 0, the default, merges nothing.
        vigilance: the vigilance distance (>= 0, in input units, per component); 0, the default, switches it off.
        recruit: the recruitment distance (>= 0, in input units, per component); 0, the default, switches it off.
            Refused for a growing clusterer, which inserts units of its own.

    Shape:
        - ``x``: ``(filters, dim)``; ``forward_sequence`` takes ``(T, filters, dim)``.
        - output: :class:`NoveltyResult` of ``(filters,)`` tensors (``(T, filters)`` from ``forward_sequence``).

    Example::

        >>> from neotorch import RingSOM
        >>> nf = NoveltyFilter(RingSOM(units=4, dim=2, generator=torch.Generator().manual_seed(0)),
        ...                    Habituation(4, tau=3.33, alpha=1.05))
        >>> x = torch.tensor([[0.2, 0.9]])
        >>> [round(float(nf(x).novelty), 3) for _ in range(4)]
        [1.0, 0.742, 0.555, 0.417]
        >>> nf.score(torch.tensor([[0.9, 0.1]]))
        NoveltyResult(novelty=tensor([1.]), winner=tensor([0]), new=tensor([True]))

    With vigilance, an input far from every prototype is novel however habituated its winner is::

        >>> from neotorch import OnlineKMeans
        >>> def two_units(**rules: float) -> NoveltyFilter:
        ...     km = OnlineKMeans(units=2, dim=1, generator=torch.Generator().manual_seed(0))
        ...     _ = km.weight.copy_(torch.tensor([[[0.2], [0.9]]]))
        ...     return NoveltyFilter(km, Habituation(2, tau=3.33, alpha=1.05), **rules)
        >>> plain, vigilant = two_units(), two_units(vigilance=0.25)
        >>> for _ in range(3):
        ...     _ = plain(torch.tensor([[0.2]])), vigilant(torch.tensor([[0.2]]))
        >>> plain.score(torch.tensor([[0.5]]))  # won by unit 0, which has learnt 0.2 well
        NoveltyResult(novelty=tensor([0.4174]), winner=tensor([0]), new=tensor([False]))
        >>> vigilant.score(torch.tensor([[0.5]]))  # but it lies 0.3 from 0.2
        NoveltyResult(novelty=tensor([1.]), winner=tensor([0]), new=tensor([True]))
    """

    _decay_table: Tensor
    _offset_table: Tensor
    last_won: Tensor
    clock: Tensor
    #: settings, fixed at construction (derived state depends on them)
    neighbour_stimulus = Fixed[float]()
    resolution = Fixed[float]()
    vigilance = Fixed[float]()
    recruit = Fixed[float]()

    def __init__(
        self,
        clusterer: Clusterer,
        habituation: Habituation,
        *,
        neighbour_stimulus: float = 0.0,
        resolution: float = 0.0,
        vigilance: float = 0.0,
        recruit: float = 0.0,
    ) -> None:
        super().__init__()
        if (clusterer.filters, clusterer.units) != (habituation.filters, habituation.units):
            raise ValueError(
                "NoveltyFilter: expected a habituation of the clusterer's (filters, units) = "
                f"{(clusterer.filters, clusterer.units)}, got {(habituation.filters, habituation.units)}"
            )
        if (clusterer.weight.dtype, clusterer.weight.device) != (
            habituation.efficacy.dtype,
            habituation.efficacy.device,
        ):
            raise ValueError(
                f"NoveltyFilter: expected clusterer and habituation with one dtype and device, got "
                f"{clusterer.weight.dtype} on {clusterer.weight.device} and "
                f"{habituation.efficacy.dtype} on {habituation.efficacy.device}"
            )
        self.neighbour_stimulus = check_non_negative("neighbour_stimulus", neighbour_stimulus)
        if self.neighbour_stimulus > 0 and not clusterer.grows and not bool(clusterer.neighbour_table().any()):
            raise ValueError(
                f"neighbour_stimulus: {type(clusterer).__name__} has no neighbours to stimulate; "
                "expected 0 or a clusterer with a ring (RingSOM, TemporalKohonenMap)"
            )
        self.resolution = check_non_negative("resolution", resolution)
        self.vigilance = check_non_negative("vigilance", vigilance)
        self.recruit = check_non_negative("recruit", recruit)
        if self.recruit > 0 and clusterer.grows:
            raise ValueError(
                f"recruit: {type(clusterer).__name__} grows units of its own; expected 0 or a clusterer of fixed size"
            )
        self._rules = self.resolution > 0 or self.vigilance > 0 or self.recruit > 0
        # an input farther than this from the winner's prototype is scored as novel and new (vigilance, recruitment)
        self._mismatch = min((d for d in (self.vigilance, self.recruit) if d > 0), default=0.0)
        self.clusterer = clusterer
        self.habituation = habituation
        self._clamp = not habituation.stays_in_range(max(1.0, self.neighbour_stimulus))
        # the per-winner tables hold every step's coefficients: a fixed topology's, and a growing network's that
        # stimulates its winner only (its graph changes, but no neighbour is stimulated)
        self._tabulated = not clusterer.grows or self.neighbour_stimulus == 0
        decay, offset = self._tabulate()
        self.register_buffer("_decay_table", decay, persistent=False)
        self.register_buffer("_offset_table", offset, persistent=False)
        # recruitment's memory: the step at which each unit last won (-1: never), and each filter's step count
        device = clusterer.weight.device
        self.register_buffer("last_won", torch.full((clusterer.filters, clusterer.units), -1, device=device))
        self.register_buffer("clock", torch.zeros(clusterer.filters, dtype=torch.long, device=device))

    def _tabulate(self) -> tuple[Tensor, Tensor]:
        """``(units, units)`` tables: row ``k`` holds the habituation coefficients for a step that ``k`` wins."""
        table = self.clusterer.neighbour_table()
        stimulus = table.to(self.habituation.efficacy.dtype) * self.neighbour_stimulus
        stimulus.fill_diagonal_(1.0)
        return self.habituation.coefficients(stimulus)

    def _apply(self, fn: Callable[[Tensor], Tensor], recurse: bool = True) -> Self:
        # the tables are derived: recompute them in the new dtype rather than round the old ones
        super()._apply(fn, recurse)  # type: ignore[no-untyped-call]  # torch leaves _apply unannotated
        self._decay_table, self._offset_table = self._tabulate()
        return self

    @without_grad
    def forward(
        self,
        x: Tensor,
        *,
        active: Tensor | None = None,
        idle: float | Tensor | None = None,
        validate: bool = True,
    ) -> NoveltyResult:
        """One step: the novelty of ``x`` ``(filters, dim)``, then learning and habituation (training only).

        ``active`` ``(filters,)`` bool: the filters that learn (``None``: all). The others report what they would
        have (as :meth:`score`) and keep their clusterer and synapses exactly as they were.

        ``idle``: time in which no input came before ``x`` (a number, or one per filter ``(filters,)``; ``>= 0``,
        in the synapses' time unit, that of ``tau`` and ``dt``). Every synapse first recovers for that long with
        no stimulus (:class:`~neotorch.Habituation` with ``S = 0``, by exactly as much as that time allows; nothing
        without forgetting), then ``x`` takes its step. For irregularly timed inputs: a gap in the stream is idle
        time, and the input after it is read against the recovered synapses.
        """
        if validate:
            self.clusterer.check_input(x)
            if active is not None:
                check_active("NoveltyFilter active", active, self.clusterer.filters, self.habituation.efficacy)
            if idle is not None:
                idle = self.habituation.check_step(idle)
        return self._step(x, active, idle)

    @without_grad
    def score(self, x: Tensor, *, idle: float | Tensor | None = None, validate: bool = True) -> NoveltyResult:
        """What :meth:`forward` would report for ``x`` (after ``idle`` time) now, with no side effects."""
        if validate:
            self.clusterer.check_input(x)
            if idle is not None:
                idle = self.habituation.check_step(idle)
        return self._score(x, idle)

    def _recovery(self, idle: float | Tensor) -> tuple[Tensor, Tensor]:
        """The affine step ``(M, Q)`` of every synapse over ``idle`` time without stimulus."""
        synapses = self.habituation
        length = idle.unsqueeze(1) if isinstance(idle, Tensor) else idle
        return synapses.coefficients(torch.zeros_like(synapses.efficacy), length)

    @without_grad
    def forward_sequence(self, xs: Tensor, *, validate: bool = True) -> NoveltyResult:
        """:meth:`forward` over a recorded stream ``xs`` ``(T, filters, dim)``; results stacked to ``(T, filters)``.

        Exactly the same results and final state as ``T`` calls of :meth:`forward`; the input is checked once.
        In training, with no novelty rule and every step's coefficients tabulated (a fixed topology, or a growing
        network with ``neighbour_stimulus=0``), the clusterer runs over a chunk of the stream and then the synapses
        do (neither reads the other's state): the same arithmetic in fewer ops per step.
        """
        clusterer = self.clusterer
        if validate:
            expected = f"(T, {clusterer.filters}, {clusterer.dim}) (T, filters, dim)"
            if not isinstance(xs, Tensor) or xs.dim() != 3:
                got = tuple(xs.shape) if isinstance(xs, Tensor) else type(xs).__name__
                raise ValueError(f"NoveltyFilter sequence: expected a tensor of shape {expected}, got {got}")
            shape = (xs.shape[0], clusterer.filters, clusterer.dim)
            check_input("NoveltyFilter sequence", xs, shape, "(T, filters, dim)", clusterer.weight)
        if len(xs) == 0:
            filters = clusterer.filters
            efficacy = self.habituation.efficacy
            return NoveltyResult(
                efficacy.new_empty(0, filters),
                torch.empty(0, filters, dtype=torch.long, device=efficacy.device),
                torch.empty(0, filters, dtype=torch.bool, device=efficacy.device),
            )
        if not self.training or self._rules or not self._tabulated:  # (recruitment is a rule)
            results = [self._step(x) for x in xs]
            return NoveltyResult(*(torch.stack(column) for column in zip(*results, strict=True)))
        # tabulated coefficients, training: the clusterer and the synapses do not read each other's state, so each runs
        # over a chunk of the stream in turn (the same arithmetic as step by step, in fewer ops per step); the
        # chunk bounds the (chunk, filters, units) coefficient tables to about SEQUENCE_CHUNK elements each
        chunk = max(1, SEQUENCE_CHUNK // (clusterer.filters * clusterer.units))
        parts = [self._learn_sequence(xs[start : start + chunk]) for start in range(0, len(xs), chunk)]
        return NoveltyResult(*(torch.cat(column) for column in zip(*parts, strict=True)))

    def _learn_sequence(self, xs: Tensor) -> NoveltyResult:
        """Training steps over ``xs`` ``(T, filters, dim)`` with tabulated coefficients, results ``(T, filters)``."""
        winner, new, reinitialised = self.clusterer._learn_sequence(xs)
        steps, filters = winner.shape
        flat = winner.view(-1)
        decay = self._decay_table.index_select(0, flat).view(steps, filters, -1)
        offset = self._offset_table.index_select(0, flat).view(steps, filters, -1)
        if reinitialised is not None:
            # a (re)initialised unit starts afresh at y0 before its step: that step is y0 * M + Q whatever it held
            y0 = self.habituation.y0
            offset = torch.where(reinitialised, torch.addcmul(offset, torch.full_like(decay, y0), decay), offset)
            decay = decay.masked_fill(reinitialised, 0.0)
        before = self.habituation.advance_sequence(decay, offset, clamp=self._clamp)
        at = winner.unsqueeze(2)
        novelty = before.gather(2, at).squeeze(2)
        if reinitialised is not None:  # such a unit is always its step's winner
            novelty.masked_fill_(reinitialised.gather(2, at).squeeze(2), self.habituation.y0)
        return NoveltyResult(novelty, winner, new)

    def reset_state(self) -> None:
        """Restore every synapse to ``y0`` and the clusterer's running state (``fired`` and the like)."""
        self.clusterer.reset_state()
        self.habituation.reset_state()
        self.last_won.fill_(-1)
        self.clock.zero_()

    def _step(self, x: Tensor, active: Tensor | None = None, idle: float | Tensor | None = None) -> NoveltyResult:
        if not self.training:
            return self._score(x, idle)
        if self.recruit > 0:
            self._recruit(x, active)
        if self._rules or active is not None:
            # the rules read the state before the step, and the filters not active report what they would: score,
            # then learn (where any filter learns)
            result = self._score(x, idle)
            if idle is not None:
                self.habituation.advance(*self._recovery(idle), clamp=True, active=active)
            if active is None or bool(active.any()):
                self._learn(x, active)
            return result
        if idle is not None:  # the idle time first: every synapse recovers, then x takes its step
            self.habituation.advance(*self._recovery(idle), clamp=True)
        return self._learn(x, None)

    def _learn(self, x: Tensor, active: Tensor | None) -> NoveltyResult:
        """One training step where ``active``: the clusterer learns, the synapses habituate; the result without the
        rules (in the filters not active, not what :meth:`score` says)."""
        # (modules and buffers read once into locals: each attribute read of one costs about a microsecond)
        clusterer, habituation = self.clusterer, self.habituation
        efficacy = habituation.efficacy
        if self._tabulated:  # the neighbours are in the tables: no per-step look-up
            winner, slot, new, reinitialised = clusterer._advance(x, active)
            if clusterer.grows:  # a (re)initialised unit starts afresh, before it is read and habituates
                efficacy.masked_fill_(reinitialised, habituation.y0)
            if self.recruit > 0:  # (the clock is recruitment's only: it costs nothing without)
                won = self.clock if active is None else self.clock.where(active, self.last_won.take(slot))
                self.last_won.view(-1).index_copy_(0, slot, won)
                self.clock.add_(1 if active is None else active.long())
            novelty = efficacy.take(slot)
            habituation.advance(
                self._decay_table.index_select(0, winner),
                self._offset_table.index_select(0, winner),
                clamp=self._clamp,
                active=active,
            )
            return NoveltyResult(novelty, winner, new)
        step = clusterer._step(x, active)
        # a (re)initialised unit starts afresh, before it is read and habituates
        efficacy.masked_fill_(step.reinitialised, habituation.y0)
        novelty = efficacy.gather(1, step.winner.unsqueeze(1)).squeeze(1)
        stimulus = step.neighbours.to(efficacy.dtype).mul_(self.neighbour_stimulus)
        stimulus.scatter_(1, step.winner.unsqueeze(1), 1.0)
        habituation.advance(*habituation.coefficients(stimulus), clamp=self._clamp, active=active)
        return NoveltyResult(novelty, step.winner, step.new)

    def _recruit(self, x: Tensor, active: Tensor | None) -> None:
        """Give each input farther than ``recruit`` from its winner's prototype the least recently won unit."""
        clusterer = self.clusterer
        _, prototype = clusterer._winner_prototype(x)
        far = (x - prototype).abs_().amax(-1).gt(self.recruit)
        if active is not None:
            far.logical_and_(active)
        if not bool(far.any()):
            return
        rows = far.nonzero().squeeze(1)
        unit = self.last_won.index_select(0, rows).argmin(1)
        clusterer.weight[rows, unit] = x.index_select(0, rows)
        clusterer.fired[rows, unit] = False
        clusterer._recruited(rows, unit, x)
        self.habituation.efficacy[rows, unit] = self.habituation.y0

    def _score(self, x: Tensor, idle: float | Tensor | None = None) -> NoveltyResult:
        """The step's report without side effects; after ``idle`` time, read from the synapses' recovered copy."""
        clusterer, synapses = self.clusterer, self.habituation
        efficacy = synapses.efficacy
        if idle is not None:
            decay, offset = self._recovery(idle)
            efficacy = torch.addcmul(offset, efficacy, decay).clamp_(0.0, synapses.y0)
        if not self._rules:
            winner = clusterer._winner(x)
            novelty, new = self._read(winner, efficacy)
        else:
            winner, prototype = clusterer._winner_prototype(x)
            novelty, new = self._apply_rules(x, winner, prototype, efficacy)
        return NoveltyResult(novelty, winner, new)

    def _read(self, winner: Tensor, efficacy: Tensor) -> tuple[Tensor, Tensor]:
        """``(novelty, new)`` of the ``winner``: its synapse's ``efficacy``, and whether it has never fired."""
        clusterer, habituation = self.clusterer, self.habituation
        index = winner.unsqueeze(1)
        novelty = efficacy.gather(1, index).squeeze(1)
        new = clusterer.fired.gather(1, index).squeeze(1).logical_not_()
        if clusterer.grows:  # a free slot as the winner: the unit a step would initialise there
            fresh = clusterer.active.gather(1, index).squeeze(1).logical_not_()
            novelty.masked_fill_(fresh, habituation.y0)
            new.logical_or_(fresh)
        return novelty, new

    def _apply_rules(
        self, x: Tensor, winner: Tensor, prototype: Tensor, efficacy: Tensor
    ) -> tuple[Tensor, Tensor]:
        """``(novelty, new)`` of the ``winner`` under the twins and vigilance rules (see the class docstring)."""
        clusterer, habituation = self.clusterer, self.habituation
        if self.resolution > 0:
            twins = (clusterer.weight - prototype.unsqueeze(1)).abs_().amax(-1).le(self.resolution)
            if clusterer.grows:  # twins among the slots in use; a free slot as the winner counts as the new unit
                twins.logical_and_(clusterer.active)
                novelty, new = self._read(winner, efficacy)
                novelty = torch.minimum(novelty, efficacy.where(twins, math.inf).amin(-1))
                new.logical_and_((twins & clusterer.fired).any(-1).logical_not_())
            else:  # the winner is its own twin (at distance 0)
                novelty = efficacy.where(twins, math.inf).amin(-1)
                new = twins.logical_and_(clusterer.fired).any(-1).logical_not_()
        else:
            novelty, new = self._read(winner, efficacy)
        if self._mismatch > 0:
            mismatch = (x - prototype).abs_().amax(-1).gt(self._mismatch)
            novelty.masked_fill_(mismatch, habituation.y0)
            new.logical_or_(mismatch)
        return novelty, new

    def extra_repr(self) -> str:
        return (
            f"neighbour_stimulus={self.neighbour_stimulus}, resolution={self.resolution}, vigilance={self.vigilance}, "
            f"recruit={self.recruit}"
        )
