"""Grow When Required (Marsland, Shapiro & Nehmzow, 2002): a network that adds nodes as inputs need them."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Self

import torch
from torch import Tensor

from neotorch._fixed import Fixed
from neotorch._validation import check_count, check_fraction, check_positive
from neotorch.clusterer import Clusterer, squared_distances
from neotorch.habituation import Habituation

#: the largest ``max_age``: ages are int16 (``edge_age``), and ``max_age + 1`` must be one
MAX_EDGE_AGE = torch.iinfo(torch.int16).max - 1


def firing_step(tau: float, alpha: float) -> tuple[float, float]:
    """``(M, Q)``: one step of a firing counter that fires (``S = 1``) is ``h <- h * M + Q``.

    The exact step of :class:`~neotorch.Habituation` (``y0 = 1``, no recovery), computed by it in float64.

    >>> [round(c, 4) for c in firing_step(3.33, 1.05)]
    [0.7296, 0.0129]
    """
    counter = Habituation(1, tau=tau, alpha=alpha, forgetting=False, dtype=torch.float64)
    decay, offset = counter.coefficients(torch.ones(1, dtype=torch.float64))
    return float(decay), float(offset)


#: the entries of the winner's edge row that its step reads through the per-age tables: "no edge" and the winner
#: itself (the diagonal, marked so during the step); every other entry is an edge's age, 0 to the int16 maximum
NO_EDGE, ITSELF = -1, -2


class _Search(NamedTuple):
    """The part of a step's plan every training step needs, found without side effects."""

    diff: Tensor  # (filters, units, dim): x - w
    distance2: Tensor  # (filters, units): ||x - w||^2, +inf on inactive slots
    best: Tensor  # (filters,): s, the nearest active node (meaningless where young)
    slot: Tensor  # (filters,): s as a flat index into a (filters, units) table
    nearest: Tensor  # (filters,): ||x - w_s||^2
    firing: Tensor  # (filters,): h_s


class _Trained(NamedTuple):
    """What a training step did."""

    winner: Tensor  # (filters,)
    slot: Tensor  # (filters,): the winner as a flat index into a (filters, units) table
    reinitialised: Tensor  # (filters, units) bool, or Clusterer._no_units where no slot was
    refused: Tensor | None  # (filters,) bool: the filters that refused an insertion; None: those due (see _due)
    search: _Search
    changed: bool  # whether a node went in or out, or an edge was cut (then a node may have gone)


class _Constants(NamedTuple):
    """A step's constants as tensors (an op with a tensor costs less than one with a Python number), derived from
    the settings: a plain attribute, not buffers (each read of a buffer costs about a microsecond), rebuilt with the
    module's device and dtype."""

    column_slots: Tensor  # (filters, units): entries (f, j, 0) of the edge table as flat indices; plus s, the column of s
    renewed: Tensor  # (filters,) int16: 0, the age of a renewed edge
    itself: Tensor  # (filters,) int16: ITSELF, the mark of s in its own row
    two: Tensor  # 2 (long): fewer nodes make a filter young
    capacity: Tensor  # units (long)
    far: Tensor  # (filters, 1): +inf
    match_distance2: Tensor  # (ln a_T)^2
    trained: Tensor  # h_T
    next_age: Tensor  # the per-age tables (see GrowWhenRequired._age_tables)
    rate_of: Tensor
    decay_of: Tensor
    offset_of: Tensor


class _Plan(NamedTuple):
    """What a step will do, found without side effects (shared by the winner search and learning)."""

    diff: Tensor  # (filters, units, dim): x - w
    distance2: Tensor  # (filters, units): ||x - w||^2, +inf on inactive slots
    best: Tensor  # (filters,): s, the nearest active node (meaningless where young)
    slot: Tensor  # (filters,): s as a flat index into a (filters, units) table
    firing: Tensor  # (filters,): h_s
    free: Tensor  # (filters,): the lowest free slot (0 where none is free)
    nodes: Tensor  # (filters,): active nodes
    young: Tensor  # (filters,) bool: fewer than two nodes, the input becomes a node
    insert: Tensor  # (filters,) bool: a node is inserted between s and the input
    refused: Tensor  # (filters,) bool: an insertion was due but every slot is in use
    new_node: Tensor  # (filters,) bool: young or inserting, the winner is the free slot
    winner: Tensor  # (filters,): the free slot where young or inserting, else s


class GrowWhenRequired(Clusterer):
    r"""Grow When Required: a network of nodes and edges that inserts a node when no node matches well enough.

    Each filter holds up to ``units`` nodes in fixed-capacity slots (``active`` marks the ones in use) and
    an undirected graph of aged edges between them. It starts empty; the first two inputs of a filter become
    its first two nodes, joined by an edge of age 0 (those two steps adapt and habituate nothing, and each
    winner is new). From then on, one training step with input ``x``, for every filter at once:

    1. ``s`` and ``t``, the nearest and second-nearest active nodes (squared Euclidean distance, ties to the
       lower index); the edge ``s``-``t`` is made, or its age set to 0.
    2. The activity of the best node is :math:`a = \exp(-\lVert x - w_s \rVert)` (compared with the threshold
       as :math:`\lVert x - w_s \rVert^2 > (\ln a_T)^2`, the same condition without a square root). If
       ``a < activity_threshold`` and ``h_s < firing_threshold`` (the best node matches badly although it has
       already fired a lot) and a slot is free, a node ``r`` goes into the lowest free slot at
       :math:`w_r = (w_s + x) / 2` with :math:`h_r = 1`, joined to ``s`` and ``t`` by edges of age 0, and the
       edge ``s``-``t`` is removed. With every slot in use, nothing is inserted and ``refused_insertions``
       counts the step.
    3. Otherwise ``s`` and each of its neighbours ``i`` (the nodes it has an edge with) move towards ``x``,
       each by its own firing counter from before this step:

       .. math:: w_s \leftarrow w_s + \epsilon_b h_s (x - w_s), \qquad
                 w_i \leftarrow w_i + \epsilon_n h_i (x - w_i).

    4. Every edge of ``s`` ages by one; edges older than ``max_age`` are removed, and a node left without any
       edge is deactivated (its slot becomes free).
    5. The firing counters habituate by Stanley's model with ``S = 1`` and no recovery, the exact step of
       :class:`~neotorch.Habituation` (``y0 = 1``): ``s`` with ``tau_winner``, its neighbours (after step 4,
       so ``r`` after an insertion) with ``tau_neighbour``,

       .. math:: h \leftarrow h_\infty + (h - h_\infty) e^{-\alpha / \tau}, \qquad h_\infty = 1 - 1/\alpha.

    The winner is ``s``, or ``r`` when a node was inserted, or the new node during the first two steps; the
    step reports those new slots as re-initialised, so that a :class:`~neotorch.NoveltyFilter` resets their
    synapses to ``y0`` and a reused slot carries nothing over. The firing counters decide insertion (and scale
    the learning); novelty, ``new`` and forgetting come from the novelty filter's habituation as for every
    network. :meth:`neighbours` are the winner's graph neighbours.

    Without side effects (:meth:`~neotorch.Clusterer.winner`, and every step in eval mode) the winner is the
    slot the input would take: the free slot where the filter has fewer than two nodes or an insertion is due,
    otherwise ``s``. Such a slot is inactive, and a novelty filter scores it as a fresh unit (``y0``, new).

    :meth:`~neotorch.Clusterer.reset_state` forgets which nodes have fired and keeps the network (nodes,
    edges, counters); :meth:`reset_parameters` empties it.

    Everything runs batched over filters (masks, gathers and scatters); a step touches one row of the edge
    table and the entries of its column that may change, so its cost grows with ``units``, not its square.

    Args:
        units: the capacity, slots per filter (>= 2). The network grows only as far as the inputs need;
            memory is ``filters * units^2`` int16 edge ages plus ``filters * units * dim`` weights.
        dim: input dimension (6 for the robot's lag vector).
        activity_threshold: ``a_T`` in ``(0, 1]``: a node whose activity is below it matches badly. An input
            at distance ``d`` from every node has activity ``exp(-d)``, so ``a_T = 0.9`` asks for a node
            within 0.105 of each input (readings normalised to ``[0, 1]``); lower values make fewer, coarser
            nodes.
        firing_threshold: ``h_T`` in ``(0, 1]``: only a node whose counter has fallen below it (that has
            been trained) spawns a new one. With the default counter constants a winner's counter falls below
            0.1 after ten wins; a threshold at or below ``1 - 1/alpha`` is never reached, and the network then
            never grows past two nodes.
        lr_winner: ``epsilon_b`` in ``(0, 1]``, the best node's learning rate.
        lr_neighbour: ``epsilon_n`` in ``(0, 1]``, its neighbours' (usually much smaller than ``lr_winner``).
        tau_winner: the time constant (> 0) of the winner's firing counter, in steps.
        tau_neighbour: the time constant (> 0) of its neighbours' counters.
        alpha: the counters' ``alpha`` (> 0); they level off at ``1 - 1/alpha`` (clamped at 0 when
            ``alpha < 1``).
        max_age: the age (an int in ``[1, 32766]``) beyond which an edge is removed; an edge ages each time
            one of its ends is best, and is renewed each time its two ends are best and second best.
        filters: the number of independent networks.
        generator: accepted for the common clusterer signature; the network starts empty and its rules draw no
            random numbers, so nothing depends on it.
        device, dtype: as for :class:`~neotorch.Clusterer`.

    Shape:
        - input: ``(filters, dim)``.
        - output: ``(filters,)`` long, the winners.

    Buffers:
        - ``weight`` ``(filters, units, dim)``: node positions (0 in slots never used).
        - ``active`` ``(filters, units)`` bool: the slots holding a node; starts all False.
        - ``firing`` ``(filters, units)``: the firing counters ``h``, habituation values starting at 1.
        - ``edge_age`` ``(filters, units, units)`` int16, symmetric: the age of the edge ``i``-``j``,
          ``-1`` where there is none (and on the diagonal).
        - ``fired`` ``(filters, units)`` bool: whether the node in the slot has won (False on free slots).
        - ``refused_insertions`` ``(filters,)`` long: steps at which a node was due but the capacity was full.

    Example (the first two inputs make nodes 0 and 1; 0.1 twice trains node 0 and its neighbour; 0.6 matches
    node 1 badly after node 1 has fired, so node 2 goes in halfway between them and takes the edges)::

        >>> gwr = GrowWhenRequired(units=4, dim=1, activity_threshold=0.8, firing_threshold=0.9)
        >>> [int(gwr(torch.tensor([[v]]))) for v in (0.0, 1.0, 0.1, 0.1, 0.6)]
        [0, 1, 0, 0, 2]
        >>> gwr.active
        tensor([[ True,  True,  True, False]])
        >>> gwr.weight.flatten()
        tensor([0.0167, 0.9827, 0.7913, 0.0000])
        >>> gwr.edge_age[0]
        tensor([[-1, -1,  0, -1],
                [-1, -1,  1, -1],
                [ 0,  1, -1, -1],
                [-1, -1, -1, -1]], dtype=torch.int16)
        >>> gwr.firing
        tensor([[0.5545, 0.6475, 0.9326, 1.0000]])
    """

    #: nodes are inserted and removed as it runs
    grows = True

    firing: Tensor
    edge_age: Tensor
    refused_insertions: Tensor
    #: settings, fixed at construction (derived state depends on them)
    activity_threshold = Fixed[float]()
    firing_threshold = Fixed[float]()
    lr_winner = Fixed[float]()
    lr_neighbour = Fixed[float]()
    tau_winner = Fixed[float]()
    tau_neighbour = Fixed[float]()
    alpha = Fixed[float]()
    max_age = Fixed[int]()

    def __init__(
        self,
        units: int = 100,
        dim: int = 6,
        *,
        activity_threshold: float = 0.9,
        firing_threshold: float = 0.1,
        lr_winner: float = 0.1,
        lr_neighbour: float = 0.01,
        tau_winner: float = 3.33,
        tau_neighbour: float = 14.3,
        alpha: float = 1.05,
        max_age: int = 50,
        filters: int = 1,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype | None = None,
    ) -> None:
        check_count("units", units, minimum=2)
        super().__init__(units, dim, filters=filters, generator=generator, device=device, dtype=dtype)
        self.activity_threshold = check_fraction("activity_threshold", activity_threshold)
        self.firing_threshold = check_fraction("firing_threshold", firing_threshold)
        self.lr_winner = check_fraction("lr_winner", lr_winner)
        self.lr_neighbour = check_fraction("lr_neighbour", lr_neighbour)
        self.tau_winner = check_positive("tau_winner", tau_winner)
        self.tau_neighbour = check_positive("tau_neighbour", tau_neighbour)
        self.alpha = check_positive("alpha", alpha)
        self.max_age = check_count("max_age", max_age)
        if self.max_age > MAX_EDGE_AGE:
            raise ValueError(
                f"max_age: expected an int in [1, {MAX_EDGE_AGE}] (ages are int16), got {max_age!r}"
            )
        self._winner_step = firing_step(self.tau_winner, self.alpha)
        self._neighbour_step = firing_step(self.tau_neighbour, self.alpha)
        self._clamp = not Habituation(1, tau=1.0, alpha=self.alpha).stays_in_range(1.0)
        device = self.weight.device
        self.register_buffer("firing", torch.ones(filters, units, dtype=self.weight.dtype, device=device))
        self.register_buffer(
            "edge_age", torch.full((filters, units, units), -1, dtype=torch.int16, device=device)
        )
        self.register_buffer("refused_insertions", torch.zeros(filters, dtype=torch.long, device=device))
        self._constants = self._build_constants()
        self.reset_parameters()

    # ----------------------------------------------------------------------------------------- public API

    def neighbours(self, winner: Tensor) -> Tensor:
        """``(filters, units)`` bool: the nodes joined to each filter's ``winner`` by an edge."""
        return self._edge_row(winner).ge(0)

    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """Empty every network: no nodes, no edges, counters at 1, ``refused_insertions`` at 0.

        ``generator`` is accepted for the common signature; nothing is drawn.
        """
        with torch.no_grad():
            self.weight.zero_()
            self.active.fill_(False)
            self.fired.fill_(False)
            self.firing.fill_(1.0)
            self.edge_age.fill_(-1)
            self.refused_insertions.zero_()

    def _build_constants(self) -> _Constants:
        """The step's constants on ``weight``'s device, in its dtype where they are real numbers."""
        device, dtype = self.weight.device, self.weight.dtype
        filters, units = self.filters, self.units

        def number(value: float) -> Tensor:
            return torch.tensor(value, dtype=dtype, device=device)

        return _Constants(
            torch.arange(filters * units, device=device).mul_(units).view(filters, units),
            torch.zeros(filters, dtype=torch.int16, device=device),
            torch.full((filters,), ITSELF, dtype=torch.int16, device=device),
            torch.tensor(2, device=device),
            torch.tensor(units, device=device),
            torch.full((filters, 1), math.inf, dtype=dtype, device=device),
            number(math.log(self.activity_threshold) ** 2),
            number(self.firing_threshold),
            *self._age_tables(),
        )

    def _age_tables(self) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Tables indexed by an entry ``a`` of the winner's edge row during a mature step (an age from 0 to the int16
        maximum, ``NO_EDGE`` or ``ITSELF``, as negative indices counted from the end), the step's arithmetic as look-ups:

        * ``next_age`` (int16): the entry after the step, ``a + 1`` for an edge of age ``a < max_age``, ``-1`` for an
          older one (cut), for no edge and for the winner itself;
        * ``rate_of``: the learning rate, ``epsilon_n`` for an edge (a neighbour), ``epsilon_b`` for the winner itself,
          0 for no edge (so that ``w += rate_of[a] * h * (x - w)``);
        * ``decay_of``, ``offset_of``: the firing counter's step ``h <- h * M + Q``, the neighbours' for an edge that
          stays (``a < max_age``), the winner's for itself, ``M = 1, Q = 0`` (no change) for no edge or an edge cut.

        In ``weight``'s dtype, so that each look-up holds the same number as the Python scalar it replaces.
        """
        device, dtype = self.weight.device, self.weight.dtype
        ages = torch.iinfo(torch.int16).max + 1
        stays = torch.arange(ages, device=device) < self.max_age

        def table(kept: float, cut: float, itself: float, none: float) -> Tensor:
            values = torch.full((ages + 2,), kept, dtype=dtype, device=device)
            values[:ages].masked_fill_(stays.logical_not(), cut)
            values[ITSELF], values[NO_EDGE] = itself, none
            return values

        (neighbour_decay, neighbour_offset), (winner_decay, winner_offset) = self._neighbour_step, self._winner_step
        next_age = torch.arange(1, ages + 3, device=device)  # a + 1
        next_age[:ages].masked_fill_(stays.logical_not(), -1)
        next_age[ITSELF:] = -1
        return (
            next_age.to(torch.int16),
            table(self.lr_neighbour, self.lr_neighbour, self.lr_winner, 0.0),
            table(neighbour_decay, 1.0, winner_decay, 1.0),
            table(neighbour_offset, 0.0, winner_offset, 0.0),
        )

    def _apply(self, fn: Callable[[Tensor], Tensor], recurse: bool = True) -> Self:
        # the constants are derived: rebuilt on the new device and in the new dtype rather than rounded from the old
        super()._apply(fn, recurse)  # type: ignore[no-untyped-call]  # torch leaves _apply unannotated
        self._constants = self._build_constants()
        return self

    def extra_repr(self) -> str:
        return (
            f"{super().extra_repr()}, activity_threshold={self.activity_threshold}, "
            f"firing_threshold={self.firing_threshold}, lr_winner={self.lr_winner}, "
            f"lr_neighbour={self.lr_neighbour}, tau_winner={self.tau_winner}, "
            f"tau_neighbour={self.tau_neighbour}, alpha={self.alpha}, max_age={self.max_age}"
        )

    # ------------------------------------------------------------------------------------------ the step

    def _search(self, x: Tensor, *, full: bool = False) -> _Search:
        """The nearest node; ``full``: every slot is known to be in use (then no distance is masked)."""
        diff, distance2 = squared_distances(x, self.weight)
        if not full:
            distance2 = torch.where(self.active, distance2, self._constants.far)
        best = distance2.argmin(1)
        slot = best + self._first_slot
        return _Search(diff, distance2, best, slot, distance2.take(slot), self.firing.take(slot))

    def _due(self, nearest: Tensor, firing: Tensor) -> Tensor:
        """Whether ``s`` matches badly (``a < a_T``, as ``||x - w_s||^2 > (ln a_T)^2``) and has fired enough
        (``h_s < h_T``), whether or not the filter is young; any shape."""
        constants = self._constants
        return torch.gt(nearest, constants.match_distance2).logical_and_(torch.lt(firing, constants.trained))

    def _plan(self, x: Tensor, search: _Search | None = None) -> _Plan:
        diff, distance2, best, slot, nearest, firing = self._search(x) if search is None else search
        due = self._due(nearest, firing)
        nodes = self.active.sum(1)
        young = nodes < 2
        due.logical_and_(young.logical_not())
        free = self.active.to(torch.uint8).argmin(1)  # the lowest free slot (0 where none is free)
        full = nodes == self.units
        insert = due > full  # due and not full
        refused = due.logical_and_(full)
        new_node = insert | young
        winner = torch.where(new_node, free, best)
        return _Plan(diff, distance2, best, slot, firing, free, nodes, young, insert, refused, new_node, winner)

    def _winner(self, x: Tensor) -> Tensor:
        return self._plan(x).winner

    def _winner_prototype(self, x: Tensor) -> tuple[Tensor, Tensor]:
        # where the step puts a new node (a free slot as the winner), that node's position
        plan = self._plan(x)
        nearest, position = self._placement(plan, x)
        return plan.winner, torch.where(plan.new_node.unsqueeze(1), position, nearest)

    def _placement(self, plan: _Plan, x: Tensor) -> tuple[Tensor, Tensor]:
        """``(w_s, position)`` ``(filters, dim)``: the nearest node, and where a new node goes (the input for one
        of the first two, halfway between ``w_s`` and the input for an insertion)."""
        nearest = self.weight.view(-1, self.dim).index_select(0, plan.slot)
        return nearest, torch.where(plan.insert.unsqueeze(1), (nearest + x) / 2, x)

    def _learn(self, x: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor]:
        if not self.training:
            return self._winner(x), self._no_units
        step = self._train(x, active, full=False)
        refused = step.refused
        self.refused_insertions.add_(self._due(step.search.nearest, step.search.firing) if refused is None else refused)
        return step.winner, step.reinitialised

    def _learn_sequence(self, xs: Tensor) -> tuple[Tensor, Tensor, Tensor | None]:
        # _train step by step, with what a sequence lets it know or defer: whether every slot is in use (which changes
        # only where a node goes in or out), the refused insertions (counted once), and the fired flags over each run
        # of steps that change no node and cut no edge (Clusterer._first_wins, against the flags before the run; a
        # node the step after the run frees has its flag cleared then, and is not marked)
        fired, full = self.fired, bool(self.active.all())
        winners: list[Tensor] = []
        news: list[Tensor] = []
        fresh: list[Tensor] = []
        refused: list[Tensor] = []
        due: list[tuple[Tensor, Tensor]] = []
        run, before = 0, fired  # the steps at the end not yet recorded, and the flags before them

        def record_run(end: int) -> None:  # the run of steps before step `end`
            new, won = self._first_wins(torch.stack(winners[end - run : end]), before)
            fired.logical_or_(won.logical_and_(self.active))
            news.extend(new)

        for x in xs:
            step = self._train(x, None, full=full)
            winners.append(step.winner)
            fresh.append(step.reinitialised)
            if step.refused is None:
                due.append((step.search.nearest, step.search.firing))
            else:
                refused.append(step.refused)
            if not step.changed:
                if run == 0:
                    before = fired.clone()
                run += 1
                continue
            if run:
                record_run(len(winners) - 1)
                run = 0
            news.append(self._record_wins(step.slot, step.reinitialised, None))
            full = bool(self.active.all())
        if run:
            record_run(len(winners))
        if due:
            nearest, firing = (torch.stack(column) for column in zip(*due, strict=True))
            refused.append(self._due(nearest, firing).sum(0))
        self.refused_insertions.add_(torch.stack(refused).sum(0))
        return self._stack_steps(list(zip(winners, news, fresh, strict=True)))

    def _train(self, x: Tensor, active: Tensor | None, *, full: bool) -> _Trained:
        """One training step where ``active``; ``full``: every filter is known to have every slot in use (no node
        can go in, and none is young), so that the step need not test for it."""
        # one pass over the row of s in the edge table, written back with its column (the table is symmetric);
        # flat indices (take, index_select, put_) cost fewer ops than gathers along a dimension. The row's entries
        # index the per-age tables (see _age_tables), which give every entry's new age, learning rate and counter
        # step at once. A quiet step (every filter learns, none is young or has a node due where a slot is free:
        # every filter adapts, and any insertion due is refused) skips the plan's masks.
        # (buffers and constants read once into locals: each read of a buffer costs about a microsecond)
        search = self._search(x, full=full)
        constants, firing, edge_age = self._constants, self.firing, self.edge_age
        s, slot = search.best, search.slot
        # young, or due with a slot free
        due = None if full else self._due(search.nearest, search.firing)
        quiet = active is None and (
            due is None or not bool(self.active.sum(1).lt(torch.where(due, constants.capacity, constants.two)).any())
        )
        second = search.distance2.put_(slot, constants.far).argmin(1)

        # the row of s: s-t is made (adapting) or cut (inserting), s-r made (inserting, or for the second input),
        # s marked as itself
        rows = edge_age.view(-1, self.units)
        edges = rows.index_select(0, slot)
        reinitialised = self._no_units
        if quiet:
            winner, refused = s, due  # (a due insertion is refused: every slot is in use)
            winner_slot = slot
            edges.put_(second.add_(self._first_slot), constants.renewed).put_(slot, constants.itself)
        else:
            plan = self._plan(x, search)
            winner, r, young, insert, refused, new_node = (
                plan.winner, plan.free, plan.young, plan.insert, plan.refused, plan.new_node
            )
            mature = young.logical_not()
            joins_s = insert | (plan.nodes == 1)
            if active is not None:  # a filter not active makes no node and no edge, moves and counts nothing
                young, insert, refused, mature, joins_s, new_node = (
                    t & active for t in (young, insert, refused, mature, joins_s, new_node)
                )
            adapt = mature > insert  # mature and not inserting
            # entries not to change point at the diagonal, which always holds -1
            at = torch.stack((second.where(mature, s), r.where(joins_s, s)), 1)
            edges.scatter_(1, at, torch.stack((adapt, joins_s), 1).to(torch.int16).sub_(1))
            edges.scatter_(1, s.unsqueeze(1), ITSELF)
            winner_slot = winner + self._first_slot
            # the new node: the first two inputs, or r halfway between s and x (joined to t)
            if bool(new_node.any()):
                reinitialised = self._insert(plan, x, second, new_node, insert)

        # adaptation of s and its neighbours, each by its own counter (before this step)
        entries = edges.long()
        rate = constants.rate_of.take(entries).mul_(firing)
        if not quiet:
            rate.mul_(adapt.unsqueeze(1))
        self.weight.addcmul_(rate.unsqueeze(2), search.diff)

        # the edges of s age (in a mature filter); old ones go, and so do the nodes they leave isolated
        aged = constants.next_age.take(entries)
        if not quiet:
            aged = torch.where(mature.unsqueeze(1), aged, edges.clamp_min_(NO_EDGE))
        cut = int(entries.amax()) >= self.max_age
        rows.index_copy_(0, slot, aged)
        edge_age.put_(constants.column_slots + s.unsqueeze(1), aged)
        if cut:
            old = entries >= self.max_age
            self._deactivate_isolated(old if quiet else old.logical_and_(mature.unsqueeze(1)))

        # the firing counters habituate: s as the winner (not its own neighbour), its remaining neighbours as
        # neighbours
        decay, offset = constants.decay_of.take(entries), constants.offset_of.take(entries)
        if not quiet:
            still = mature.logical_not().unsqueeze(1)
            decay.masked_fill_(still, 1.0)
            offset.masked_fill_(still, 0.0)
        firing.mul_(decay).add_(offset)
        if self._clamp:
            firing.clamp_(0.0, 1.0)

        return _Trained(winner, winner_slot, reinitialised, refused, search, cut or reinitialised is not self._no_units)

    def _insert(self, plan: _Plan, x: Tensor, second: Tensor, new_node: Tensor, insert: Tensor) -> Tensor:
        """Put the new nodes in (the first two inputs, or ``r`` halfway between ``s`` and ``x``, joined to ``t``);
        return the ``(filters, units)`` mask of the slots (re)initialised."""
        units, r = self.units, plan.free
        reinitialised = torch.zeros_like(self.active).scatter_(1, r.unsqueeze(1), new_node.unsqueeze(1))
        r_slot = r + self._first_slot
        _, position = self._placement(plan, x)
        flat = self.weight.view(-1, self.dim)
        flat.index_copy_(0, r_slot, torch.where(new_node.unsqueeze(1), position, flat.index_select(0, r_slot)))
        self.active.logical_or_(reinitialised)
        self.firing.masked_fill_(reinitialised, 1.0)
        first_edge = self._first_slot * units
        r_t = torch.stack((r * units + second.where(insert, r), second.where(insert, r) * units + r), 1)
        self.edge_age.view(-1).put_(r_t.add_(first_edge.unsqueeze(1)),
                                    insert.to(torch.int16).sub_(1).unsqueeze(1).expand(-1, 2).contiguous())
        return reinitialised

    # ------------------------------------------------------------------------------------- edge helpers

    def _edge_row(self, node: Tensor) -> Tensor:
        """``(filters, units)``: a copy of row ``node[f]`` of each filter's edge table."""
        return self.edge_age.view(-1, self.units).index_select(0, node + self._first_slot)

    def _deactivate_isolated(self, candidates: Tensor) -> None:
        """Free the slots among ``candidates`` ``(filters, units)`` bool whose node has no edge left."""
        filt, node = candidates.nonzero(as_tuple=True)
        keeps = self.edge_age[filt, node].ge(0).any(1)
        self.active.index_put_((filt, node), keeps)
        self.fired.index_put_((filt, node), self.fired[filt, node] & keeps)
