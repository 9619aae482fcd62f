"""The clusterer contract shared by every clustering network of the novelty filter, and its shared maths."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, NamedTuple, Self

import torch
from torch import Tensor, nn

from neotorch._fixed import Fixed
from neotorch._grad_mode import without_grad
from neotorch._rows import check_active, rows
from neotorch._validation import check_count, check_fraction, check_input


class ClusterStep(NamedTuple):
    """What one step of a :class:`Clusterer` reports.

    Attributes:
        winner: ``(filters,)`` long, the winning unit of each filter.
        new: ``(filters,)`` bool, whether the winner had never fired before this step.
        neighbours: ``(filters, units)`` bool, the winner's topological neighbours (the winner itself excluded);
            all False for a clusterer without a topology.
        reinitialised: ``(filters, units)`` bool, the unit slots this step (re)initialised, whose synapses a
            novelty filter must reset; all False for a network of fixed size.

    The tensors may be shared constants or views of the clusterer's tables: treat them as read-only.
    """

    winner: Tensor
    new: Tensor
    neighbours: Tensor
    reinitialised: Tensor


def squared_distances(x: Tensor, weight: Tensor) -> tuple[Tensor, Tensor]:
    """``(diff, d2)``: ``diff = x - w`` ``(filters, units, dim)`` and ``d2 = ||x - w||^2`` ``(filters, units)``.

    The difference is returned so that a learning step can reuse it (``w += rate * diff``).

    >>> diff, d2 = squared_distances(torch.tensor([[1.0, 1.0]]), torch.tensor([[[0.0, 0.0], [1.0, 3.0]]]))
    >>> d2
    tensor([[2., 4.]])
    """
    diff = x.unsqueeze(1) - weight
    return diff, torch.linalg.vecdot(diff, diff)


def ring_mask(units: int, radius: int, *, device: torch.device | str | None = None) -> Tensor:
    """``(units, units)`` bool: ``[k, i]`` is True where unit ``i`` lies within ``radius`` of ``k`` on the ring.

    Units ``0`` and ``units - 1`` are neighbours; the diagonal (``k`` itself) is True.

    >>> ring_mask(4, 1).int()
    tensor([[1, 1, 0, 1],
            [1, 1, 1, 0],
            [0, 1, 1, 1],
            [1, 0, 1, 1]], dtype=torch.int32)
    """
    index = torch.arange(units, device=device)
    apart = (index.unsqueeze(1) - index.unsqueeze(0)).abs()
    return torch.minimum(apart, units - apart) <= radius


def initial_weights(
    filters: int,
    units: int,
    dim: int,
    *,
    generator: torch.Generator | None,
    device: torch.device | str | None,
    dtype: torch.dtype | None,
) -> Tensor:
    """Initial prototypes: independent draws, uniform on ``[0, 1)``, shape ``(filters, units, dim)``.

    Light-sensor readings are normalised to ``[0, 1]``, so every unit starts somewhere a reading can be, and
    different readings are nearest to different units. Drawn on the CPU from ``generator`` (or the global
    generator), so a seed gives the same weights on every device.

    >>> initial_weights(1, 2, 3, generator=torch.Generator().manual_seed(0), device=None, dtype=None).shape
    torch.Size([1, 2, 3])
    """
    drawn = torch.rand(filters, units, dim, generator=generator, dtype=dtype or torch.get_default_dtype())
    return drawn.to(device)


class Clusterer(nn.Module):
    """Base class of the clustering networks: ``filters`` independent networks of ``units`` units, learning online.

    **Contract for users.** One time step takes ``x`` of shape ``(filters, dim)``:

    * :meth:`step` ``(x, active=None) -> ClusterStep``: finds each filter's winner and, only when
      ``self.training``, learns in place (weights, any temporal state, the ``fired`` flags). In eval mode it
      changes no buffer. ``active``, a ``(filters,)`` bool mask, lets only those filters learn: the others
      report the winner they would choose (as :meth:`winner`) and keep every buffer row exactly as it was.
    * :meth:`forward` ``(x, active=None) -> winner`` ``(filters,)`` long: ``step(x, active).winner``.
    * :meth:`winner` ``(x)``: the winner that :meth:`step` would choose now, with no side effects.
    * :meth:`neighbours` ``(winner) -> (filters, units)`` bool: the winner's topological neighbours.
    * :meth:`reset_state` clears the running state (``fired`` and any temporal state), keeping the weights;
      :meth:`reset_parameters` draws new weights.

    Nothing builds an autograd graph. Ties (equal distances or activities) go to the lower unit index, unless a
    clusterer documents another rule; note that units converged onto one prototype tie only to within rounding,
    so which of them wins is then decided by the last bits of the distances. ``validate=False`` skips the input
    checks (shape, dtype, device, finite). The public methods enter ``torch.no_grad()`` only when grad mode is
    on and an input requires grad (otherwise no op can record a graph, and entering costs microseconds per
    call); a caller that has checked the input and holds no tensor that requires grad may call the bare
    :meth:`_step` (as :class:`~neotorch.NoveltyFilter` does).

    Buffers (every persistent buffer has the leading ``filters`` dimension):

    * ``weight`` ``(filters, units, dim)``: the prototypes, drawn by :func:`initial_weights` from ``generator``.
    * ``fired`` ``(filters, units)`` bool: whether the unit has ever won (in training).
    * ``active`` ``(filters, units)`` bool: the unit slots in use. All True for a network of fixed size.

    **Contract for authors of a clusterer.** Subclass and implement :meth:`_learn` ``(x, active) -> (winner,
    reinitialised)``: find the winner of every filter with :meth:`_best` (which honours the ``active`` slots) and,
    only if ``self.training``, update ``weight`` (and the clusterer's own state) in place, in the filters whose
    row of the ``active`` mask is True (every filter for ``None``; the other rows must stay bit for bit as they
    were, for example by a learning rate of 0 or :func:`neotorch._rows.update_rows`); return the winner
    ``(filters,)`` long and the ``(filters, units)`` bool mask of slots it (re)initialised (``self._no_units`` for
    none; never in a row not active).
    Implement :meth:`_winner` ``(x)``, the same winner without side effects. The base class validates, turns
    grad mode off, computes ``new``, and keeps ``fired`` (clearing re-initialised slots, then marking
    winners). A clusterer with a fixed ring topology overrides :meth:`neighbour_table`; a growing network sets
    the class attribute ``grows = True`` (so that :meth:`_best` skips inactive units and a novelty filter takes
    ``neighbours`` and ``reinitialised`` from every step instead of tabulating them), keeps ``active`` up to
    date and overrides :meth:`neighbours`; its :meth:`_winner` may name a free (inactive) slot, the one a step
    would initialise for that input, which a novelty filter then scores as a new unit, and then
    :meth:`_winner_prototype` says where that unit would be. Register every buffer once in ``__init__`` and change
    it in place.

    Args:
        units: units per network (the robot's memory held 12).
        dim: input dimension (6 for a lag vector of six readings, 1 for the newest reading).
        filters: the number of independent networks (one per sensor on the robot).
        generator: the :class:`torch.Generator` that draws the initial weights (``None``: the global one).
        device, dtype: where and in what precision the buffers live.
    """

    #: whether units are added and removed as it runs (then ``active`` is honoured and topology is per step)
    grows: ClassVar[bool] = False

    weight: Tensor
    fired: Tensor
    active: Tensor
    _no_units: Tensor
    _first_slot: Tensor
    _all_true: Tensor
    #: settings, fixed at construction (derived state depends on them)
    units = Fixed[int]()
    dim = Fixed[int]()
    filters = Fixed[int]()

    def __init__(
        self,
        units: int,
        dim: int,
        *,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__()
        self.units = check_count("units", units)
        self.dim = check_count("dim", dim)
        self.filters = check_count("filters", filters)
        self.register_buffer(
            "weight", initial_weights(filters, units, dim, generator=generator, device=device, dtype=dtype)
        )
        self.register_buffer("fired", torch.zeros(filters, units, dtype=torch.bool, device=device))
        self.register_buffer("active", torch.ones(filters, units, dtype=torch.bool, device=device))
        self.register_buffer(
            "_no_units", torch.zeros(filters, units, dtype=torch.bool, device=device), persistent=False
        )
        # slots: a unit's flat index in a (filters, units) table, filter * units + unit (see _advance)
        self.register_buffer(
            "_first_slot", torch.arange(filters, device=device).mul_(units), persistent=False
        )
        self.register_buffer("_all_true", torch.ones(filters, dtype=torch.bool, device=device), persistent=False)

    # ----------------------------------------------------------------------------------------- public API

    def forward(self, x: Tensor, *, active: Tensor | None = None, validate: bool = True) -> Tensor:
        """One step (learning only in training mode, only where ``active``); returns the winner ``(filters,)`` long."""
        return self.step(x, active=active, validate=validate).winner

    @without_grad
    def step(self, x: Tensor, *, active: Tensor | None = None, validate: bool = True) -> ClusterStep:
        """One step: the winner, whether it is new, its neighbours and any re-initialised slots.

        ``active`` ``(filters,)`` bool: the filters that learn (``None``: all); the others are left as they were.
        """
        if validate:
            self.check_input(x)
            if active is not None:
                check_active(f"{type(self).__name__} active", active, self.filters, self.weight)
        return self._step(x, active)

    def _step(self, x: Tensor, active: Tensor | None = None) -> ClusterStep:
        """:meth:`step` without the input checks and the no-grad context (for callers that provide both)."""
        winner, _, new, reinitialised = self._advance(x, active)
        return ClusterStep(winner, new, self.neighbours(winner), reinitialised)

    def _advance(self, x: Tensor, active: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """:meth:`_step` without looking up the neighbours: ``(winner, slot, new, reinitialised)``.

        ``slot`` ``(filters,)`` is each winner's flat index into a ``(filters, units)`` table
        (``filter * units + winner``), for ``take``/``put_``, which cost fewer ops than ``gather``/``scatter_``
        along a dimension; a novelty filter of fixed topology reads its synapses with it, and tabulates the
        topology per winner instead of looking up the neighbours.
        """
        winner, reinitialised = self._learn(x, active)
        slot = winner + self._first_slot
        return winner, slot, self._record_wins(slot, reinitialised, active), reinitialised

    def _record_wins(self, slot: Tensor, reinitialised: Tensor, active: Tensor | None) -> Tensor:
        """The ``fired`` bookkeeping of a step whose winners are at ``slot`` (see :meth:`_advance`); returns ``new``."""
        fired = self.fired
        new = fired.take(slot).logical_not_()
        if self.training:
            if reinitialised is not self._no_units:  # a growing network (re)initialised slots: never fired
                fired.logical_and_(reinitialised.logical_not())
            # a filter not active keeps its winner's flag as it was (not new: it had fired)
            fired.put_(slot, self._all_true if active is None else new.logical_not().logical_or_(active))
        return new

    def _learn_sequence(self, xs: Tensor) -> tuple[Tensor, Tensor, Tensor | None]:
        """Training steps over ``xs`` ``(T, filters, dim)``: ``(winner, new, reinitialised)``, ``(T, filters)`` and
        ``(T, filters, units)`` (``None`` where no step (re)initialised a slot). Requires ``self.training``.

        The same results and final state as ``T`` calls of :meth:`_advance`. A growing network steps through
        them (and may override this with a cheaper loop, stacked by :meth:`_stack_steps`); a network of fixed size
        with fewer ops: the weights learn step by step (:meth:`_learn`), while the
        ``fired`` bookkeeping, which depends only on the winners, is done once for the stream. A winner is new at
        step ``t`` when it had not fired before the stream and ``t`` is its first win in the stream.
        """
        if self.grows:
            return self._stack_steps([(winner, new, fresh) for winner, _, new, fresh in map(self._advance, xs)])
        winner = torch.stack([self._learn(x, None)[0] for x in xs])
        new, won = self._first_wins(winner, self.fired)
        self.fired.logical_or_(won)
        return winner, new, None

    def _first_wins(self, winner: Tensor, fired: Tensor) -> tuple[Tensor, Tensor]:
        """``(new, won)`` of training steps won by ``winner`` ``(T, filters)`` that (re)initialise no slot, against
        ``fired`` before them: ``new`` ``(T, filters)``, a step's winner that had not fired and first wins there;
        ``won`` ``(filters, units)`` bool, the units that won a step."""
        steps = len(winner)
        by_filter = winner.t()
        when = torch.arange(steps, device=winner.device).expand_as(by_filter)
        first = torch.full_like(fired, steps, dtype=torch.long).scatter_reduce_(1, by_filter, when, "amin")
        new = first.gather(1, by_filter).eq(when).logical_and_(fired.gather(1, by_filter).logical_not_())
        return new.t().contiguous(), first < steps

    def _stack_steps(self, steps: list[tuple[Tensor, Tensor, Tensor]]) -> tuple[Tensor, Tensor, Tensor | None]:
        """``(winner, new, reinitialised)`` of each step stacked over time, as :meth:`_learn_sequence` returns them."""
        winner = torch.stack([step[0] for step in steps])
        new = torch.stack([step[1] for step in steps])
        fresh = [step[2] for step in steps]
        if all(slots is self._no_units for slots in fresh):
            return winner, new, None
        return winner, new, torch.stack(fresh)

    @without_grad
    def winner(self, x: Tensor, *, validate: bool = True) -> Tensor:
        """The winner ``(filters,)`` long that :meth:`step` would choose for ``x`` now; no side effects."""
        if validate:
            self.check_input(x)
        return self._winner(x)

    def _winner_prototype(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """``(winner, prototype)``: :meth:`_winner` and the prototype ``(filters, dim)`` it stands for; no side effects.

        The prototype is the winner's weight; a growing network whose winner is a free slot overrides this with
        the position a step would give the unit it puts there.
        """
        winner = self._winner(x)
        return winner, self.weight.gather(1, winner.view(-1, 1, 1).expand(-1, 1, self.dim)).squeeze(1)

    def _recruited(self, rows: Tensor, unit: Tensor, x: Tensor) -> None:
        """A novelty filter has just given unit ``unit[j]`` of filter ``rows[j]`` the input ``x[rows[j]]`` as its
        weights (recruitment), to win this step. A clusterer whose winner depends on state of its own (the TKM's
        leaky activity) makes it win; here the nearest unit wins, so nothing needs doing."""

    def neighbour_table(self) -> Tensor:
        """``(units, units)`` bool: ``[k, i]`` True where unit ``i`` is a neighbour of unit ``k`` (``k`` excluded).

        No topology here: all False. Ring clusterers override it.
        """
        return torch.zeros(self.units, self.units, dtype=torch.bool, device=self.weight.device)

    def neighbours(self, winner: Tensor) -> Tensor:
        """``(filters, units)`` bool: the neighbours of each filter's ``winner`` (read-only)."""
        return self._no_units

    @without_grad
    def reset_state(self) -> None:
        """Forget which units have fired (and any temporal state); the weights stay."""
        self.fired.fill_(False)

    @without_grad
    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """Draw new initial weights (see :func:`initial_weights`) and mark every slot active."""
        drawn = initial_weights(
            self.filters, self.units, self.dim, generator=generator, device=None, dtype=self.weight.dtype
        )
        self.weight.copy_(drawn)
        self.active.fill_(True)

    def check_input(self, x: Tensor) -> None:
        """Raise ValueError unless ``x`` is a finite ``(filters, dim)`` tensor of the module's dtype and device."""
        check_input(f"{type(self).__name__} input", x, (self.filters, self.dim), "(filters, dim)", self.weight)

    def extra_repr(self) -> str:
        return f"units={self.units}, dim={self.dim}, filters={self.filters}"

    # ------------------------------------------------------------------------------------ for subclasses

    def _learn(self, x: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor]:
        """Find the winners and, if training, learn in place where ``active``; return ``(winner, reinitialised)``."""
        raise NotImplementedError(f"{type(self).__name__} must implement _learn(x, active)")

    def _winner(self, x: Tensor) -> Tensor:
        """The winners ``(filters,)`` long for ``x``, without side effects."""
        raise NotImplementedError(f"{type(self).__name__} must implement _winner(x)")

    def _best(self, score: Tensor, *, largest: bool) -> Tensor:
        """The index ``(filters,)`` of the best active unit by ``score`` ``(filters, units)``; ties to the lower."""
        if largest:
            if self.grows:
                score = score.masked_fill(self.active.logical_not(), float("-inf"))
            return score.argmax(1)
        if self.grows:
            score = score.masked_fill(self.active.logical_not(), float("inf"))
        return score.argmin(1)


#: the size ``units * dim`` from which a :class:`PrototypeClusterer` moves only the rows that learn (measured with
#: ``benchmarks/large_filters.py``: at 12 x 6 and 100 x 64 the full update costs less or the same, at
#: 1000 x 512 the sparse one costs less)
SPARSE_FROM = 16384


class PrototypeClusterer(Clusterer):
    r"""Competitive learning with a rate table indexed by the winner (ring SOM, online K-means, TKM).

    By default the winner ``k`` is the unit nearest to ``x`` (smallest squared Euclidean distance) and in training
    every unit moves by

    .. math:: w_i \leftarrow w_i + R_{k i} (x - w_i),

    with ``R`` a ``(units, units)`` table of learning rates (``lr`` on the winner's neighbourhood, 0 elsewhere),
    applied as one in-place ``addcmul_`` that reuses the difference computed for the distances. A subclass may
    choose the winner and the direction of the move differently (the Temporal Kohonen Map does) and keep the
    table, which also gives :meth:`neighbour_table` and :meth:`neighbours`.

    **Sparse update.** Where every winner moves the same number of units, few of many (``4 * moved <= units``),
    and the filter is large (``units * dim >= SPARSE_FROM``), :meth:`_move` updates only the rows that move:
    it gathers them, applies the same ``addcmul`` to them, and writes them back. The rows that move get the same
    bits as from the full update, and the others are left exactly as they were (the full update adds
    ``0 * (x - w)``, which changes no finite weight), so the two paths give identical weights; at 1000 x 512 the
    sparse one skips a multiply-add over the whole table.

    Args:
        units, dim, filters, generator, device, dtype: as for :class:`Clusterer`.
        neighbourhood: ``(units, units)`` bool, ``[k, i]`` True where unit ``i`` learns when ``k`` wins
            (the diagonal must be True).
        lr: the learning rate (``0 < lr <= 1``).
        neighbour_lr: the learning rate of the units that learn with the winner (``0 < neighbour_lr <= 1``);
            ``None``, the default: ``lr``.
    """

    _rates: Tensor
    _neighbours: Tensor
    _moving: Tensor
    _moving_rates: Tensor
    lr = Fixed[float]()
    neighbour_lr = Fixed[float]()

    def __init__(
        self,
        units: int,
        dim: int,
        *,
        neighbourhood: Tensor,
        lr: float,
        neighbour_lr: float | None = None,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        super().__init__(units, dim, filters=filters, generator=generator, device=device, dtype=dtype)
        self.lr = check_fraction("lr", lr)
        self.neighbour_lr = self.lr if neighbour_lr is None else check_fraction("neighbour_lr", neighbour_lr)
        learns = neighbourhood.to(device=self.weight.device, dtype=torch.bool)
        if tuple(learns.shape) != (units, units) or not bool(learns.diagonal().all()):
            raise ValueError(
                f"neighbourhood: expected a ({units}, {units}) bool table with a True diagonal (the winner "
                f"learns), got shape {tuple(learns.shape)}"
            )
        eye = torch.eye(units, dtype=torch.bool, device=self.weight.device)
        self.register_buffer("_neighbours", learns & ~eye, persistent=False)
        self.register_buffer("_rates", self._rate_table(), persistent=False)
        moved = learns.sum(1)
        self._sparse = units * dim >= SPARSE_FROM and bool((moved == moved[0]).all()) and 4 * int(moved[0]) <= units
        # for the sparse update (empty without it): the units each winner moves (units, moved) and their rates
        # (units, moved, 1)
        moving = learns.nonzero()[:, 1].view(units, -1) if self._sparse else learns.new_empty(units, 0).long()
        self.register_buffer("_moving", moving, persistent=False)
        self.register_buffer("_moving_rates", self._moving_rate_table(), persistent=False)

    def _rate_table(self) -> Tensor:
        """``(units, units, 1)``: ``lr`` on the diagonal (the winner, row), ``neighbour_lr`` where a unit learns with
        it, in ``weight``'s dtype."""
        rates = self._neighbours.to(self.weight.dtype) * self.neighbour_lr
        rates.fill_diagonal_(self.lr)
        return rates.unsqueeze(2).contiguous()

    def _apply(self, fn: Callable[[Tensor], Tensor], recurse: bool = True) -> Self:
        # the rates are derived: recompute them in the new dtype rather than round the old ones
        super()._apply(fn, recurse)  # type: ignore[no-untyped-call]  # torch leaves _apply unannotated
        self._rates = self._rate_table()
        self._moving_rates = self._moving_rate_table()
        return self

    def _moving_rate_table(self) -> Tensor:
        """``(units, moved, 1)``: the rates of the units each winner moves (sparse update), from ``_rates``."""
        return self._rates.squeeze(2).gather(1, self._moving).unsqueeze(2)

    def neighbour_table(self) -> Tensor:
        return self._neighbours

    def neighbours(self, winner: Tensor) -> Tensor:
        return self._neighbours.index_select(0, winner)

    def _learn(self, x: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor]:
        diff, d2 = squared_distances(x, self.weight)
        winner = self._best(d2, largest=False)
        if self.training:
            self._move(winner, diff, active)
        return winner, self._no_units

    def _move(self, winner: Tensor, direction: Tensor, active: Tensor | None) -> None:
        """``w_i += R[k, i] * direction_i`` in place for each filter's winner ``k`` (``direction``: like ``weight``),
        in the filters that are ``active`` (the others move by a rate of 0, which changes no finite weight).

        Only the rows that move are touched where the sparse update applies (see the class docstring).
        """
        if not self._sparse:
            rates = self._rates.index_select(0, winner)
            if active is not None:
                rates.mul_(rows(active, rates))
            self.weight.addcmul_(rates, direction)
            return
        moving = self._moving.index_select(0, winner).add_(self._first_slot.unsqueeze(1)).view(-1)
        rates = self._moving_rates.index_select(0, winner)
        if active is not None:
            rates.mul_(rows(active, rates))
        rates = rates.view(-1, 1)
        weight = self.weight.view(-1, self.dim)
        moved = torch.addcmul(weight.index_select(0, moving), rates, direction.reshape(-1, self.dim).index_select(0, moving))
        weight.index_copy_(0, moving, moved)

    def _winner(self, x: Tensor) -> Tensor:
        return self._best(squared_distances(x, self.weight)[1], largest=False)

    def extra_repr(self) -> str:
        rates = f"lr={self.lr}" if self.neighbour_lr == self.lr else f"lr={self.lr}, neighbour_lr={self.neighbour_lr}"
        return f"{super().extra_repr()}, {rates}"



class RingClusterer(PrototypeClusterer):
    """A :class:`PrototypeClusterer` whose units form a ring: the winner and the units within ``radius`` of it learn.

    Unit 0 and unit ``units - 1`` are neighbours (:func:`ring_mask`). The base of the ring SOM and the Temporal
    Kohonen Map, which differ in how they choose the winner and the direction of the move.

    Args:
        units, dim, lr, neighbour_lr, filters, generator, device, dtype: as for :class:`PrototypeClusterer`.
        radius: how many units on each side of the winner learn with it (an int >= 0; 0: the winner only).
    """

    radius = Fixed[int]()

    def __init__(
        self,
        units: int,
        dim: int,
        *,
        lr: float,
        radius: int,
        neighbour_lr: float | None = None,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        reach = check_count("radius", radius, minimum=0)
        super().__init__(
            units,
            dim,
            neighbourhood=ring_mask(check_count("units", units), reach),
            lr=lr,
            neighbour_lr=neighbour_lr,
            filters=filters,
            generator=generator,
            device=device,
            dtype=dtype,
        )
        self.radius = reach

    def extra_repr(self) -> str:
        return f"{super().extra_repr()}, radius={self.radius}"
