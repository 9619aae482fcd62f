"""The neotaxis system: comparator, bypass, evidence rule, twins, masking, seeding, state."""

from __future__ import annotations

import math

import pytest
import torch
from torch import Tensor

from neotorch import GrowWhenRequired
from neotorch.neotaxis import NETWORKS, Agent, Neotaxis, NeotaxisConfig, comparator


def test_comparator_picks_the_largest_novelty_among_candidates() -> None:
    novelty = torch.tensor([[0.5, 0.9, 0.7, 0.1]])
    candidate = torch.tensor([[True, False, True, False]])
    new = torch.zeros(1, 4, dtype=torch.bool)
    reading = torch.tensor([[0.9, 0.9, 0.1, 0.1]])
    assert comparator(novelty, candidate, new, reading).tolist() == [2]


def test_bypass_favours_new_candidates_and_the_stronger_reading_among_them() -> None:
    novelty = torch.tensor([[1.0, 0.6, 0.95, 0.99]])
    candidate = torch.tensor([[True, True, True, False]])
    new = torch.tensor([[False, True, True, True]])  # sensor 3 is new but not a candidate
    reading = torch.tensor([[0.9, 0.3, 0.5, 1.0]])
    assert comparator(novelty, candidate, new, reading).tolist() == [2]
    assert comparator(novelty, candidate, new, reading, bypass=False).tolist() == [0]


def test_comparator_without_candidates_and_ties() -> None:
    none = torch.zeros(2, 3, dtype=torch.bool)
    values = torch.tensor([[0.8, 0.8, 0.8], [0.8, 0.8, 0.8]])
    assert comparator(values, none, none, values).tolist() == [-1, -1]
    every = torch.ones(2, 3, dtype=torch.bool)
    assert comparator(values, every, none, values).tolist() == [0, 0]
    assert comparator(values, every, every, values).tolist() == [0, 0]


class Scripted(Neotaxis):
    """The system with its filters replaced by a script of novelty values (and ``new`` flags)."""

    def __init__(
        self, script: list[list[float]], new: list[list[bool]] | None = None, **config: object
    ) -> None:
        super().__init__(1, len(script[0]), NeotaxisConfig(network="kmeans", **config))  # type: ignore[arg-type]
        self.script = iter(script)
        self.new_script = iter(new) if new is not None else None

    def _classify(self, inputs: Tensor, active: Tensor | None) -> tuple[Tensor, Tensor, Tensor]:
        novelty = torch.tensor(next(self.script))
        new = (
            torch.tensor(next(self.new_script))
            if self.new_script
            else torch.zeros(novelty.shape, dtype=torch.bool)
        )
        return novelty, torch.zeros(novelty.shape, dtype=torch.long), new


def decisions(system: Neotaxis, frames: int, readings: Tensor | None = None) -> list[int]:
    x = readings if readings is not None else torch.full((1, system.sensors), 0.1)
    return [int(system(x).decision[0]) for _ in range(frames)]


def test_a_change_alone_does_not_make_a_candidate() -> None:
    # five novel cycles (a change passing through the lag vector), then familiar again
    script = [[0.1]] * 3 + [[1.0]] * 5 + [[0.05]] * 10
    assert decisions(Scripted(script, confirm=6, span=16), len(script)) == [-1] * len(script)


def test_evidence_counts_novel_cycles_within_the_span() -> None:
    # a flashing stimulus: novel four cycles in eight, the rest familiar
    pattern = [[0.9]] * 4 + [[0.1]] * 4
    script = pattern * 3
    out = decisions(Scripted(script, confirm=6, span=16), len(script))
    # the sixth novel cycle is the second of the second flash (index 9); familiar cycles never decide
    assert out.index(0) == 9
    assert all(d == -1 for d, n in zip(out, script, strict=True) if n[0] <= 0.4)


def test_paper_comparator_acts_on_the_first_novel_cycle() -> None:
    script = [[0.1, 0.1], [0.1, 0.5], [0.3, 0.1]]
    assert decisions(Scripted(script, confirm=1, span=1), 3) == [-1, 1, -1]


def test_threshold_is_exclusive() -> None:
    assert decisions(Scripted([[0.4]] * 3, confirm=1, span=1), 3) == [-1, -1, -1]


def test_new_within_the_span_favours_a_sensor() -> None:
    script = [[0.9, 0.0]] * 6 + [[0.95, 0.9]] * 6
    new = [[False, True]] * 12
    out = decisions(Scripted(script, new, confirm=6, span=8), 12)
    assert out[5] == 0  # sensor 0 has six novel cycles first
    assert out[11] == 1  # then sensor 1, new, wins against the more novel sensor 0


def kmeans_system(**config: object) -> Neotaxis:
    return Neotaxis(1, 1, NeotaxisConfig(network="kmeans", units=3, lag=1, **config), dtype=torch.float64)  # type: ignore[arg-type]


def test_twins_merge_novelty_and_new() -> None:
    """A never-fired unit sitting on a habituated unit's prototype does not make the input new."""
    for resolution, expected in ((3 / 255, (0.3, False)), (0.0, (1.0, True))):
        system = kmeans_system(resolution=resolution)
        clusterer, habituation = system.filter.clusterer, system.filter.habituation
        with torch.no_grad():
            clusterer.weight.copy_(torch.tensor([[[0.5], [0.5 + 1 / 255], [0.9]]], dtype=torch.float64))
            clusterer.fired.copy_(torch.tensor([[False, True, False]]))
            habituation.efficacy.copy_(torch.tensor([[1.0, 0.3, 1.0]], dtype=torch.float64))
        step = system(torch.tensor([[0.5]], dtype=torch.float64))
        assert int(step.winner[0, 0]) == 0
        assert (round(float(step.novelty[0, 0]), 6), bool(step.new[0, 0])) == expected


def test_a_node_put_into_a_reused_slot_is_new_not_the_slots_old_occupant() -> None:
    """Twin merging reads the node a step puts into a free slot, not the node deleted from it earlier."""
    system = Neotaxis(1, 1, NeotaxisConfig(network="gwr", units=3, lag=1), dtype=torch.float64)
    gwr, habituation = system.filter.clusterer, system.filter.habituation
    assert isinstance(gwr, GrowWhenRequired)
    with torch.no_grad():  # nodes 0 and 2, habituated; slot 1 last held a node at 0.5 that had fired
        gwr.weight.copy_(torch.tensor([[[0.1], [0.5], [0.9]]], dtype=torch.float64))
        gwr.active.copy_(torch.tensor([[True, False, True]]))
        gwr.firing.fill_(0.05)
        gwr.edge_age[0, 0, 2] = gwr.edge_age[0, 2, 0] = 0
        gwr.fired.copy_(torch.tensor([[True, True, True]]))
        habituation.efficacy.copy_(torch.tensor([[0.2, 0.2, 0.2]], dtype=torch.float64))
    step = system(torch.tensor([[0.5]], dtype=torch.float64))  # far from 0.1 and 0.9: a node goes into slot 1
    assert int(step.winner[0, 0]) == 1 and bool(gwr.active[0, 1])
    assert float(gwr.weight[0, 1, 0]) == pytest.approx(0.3)  # halfway between node 0 and the input
    assert (float(step.novelty[0, 0]), bool(step.new[0, 0])) == (1.0, True)


def test_vigilance_makes_an_input_far_from_its_winner_novel() -> None:
    for vigilance, expected in ((0.25, (1.0, True)), (0.0, (0.3, False))):
        system = kmeans_system(resolution=0.0, vigilance=vigilance, recruit=0.0)
        clusterer, habituation = system.filter.clusterer, system.filter.habituation
        with torch.no_grad():
            clusterer.weight.copy_(torch.tensor([[[0.1], [0.95], [0.99]]], dtype=torch.float64))
            clusterer.fired.fill_(True)
            habituation.efficacy.copy_(torch.tensor([[0.3, 1.0, 1.0]], dtype=torch.float64))
        step = system(torch.tensor([[0.5]], dtype=torch.float64))  # 0.4 from unit 0, its nearest
        assert int(step.winner[0, 0]) == 0
        assert (round(float(step.novelty[0, 0]), 6), bool(step.new[0, 0])) == expected


def test_inactive_robots_are_left_exactly_as_they_were() -> None:
    g = torch.Generator().manual_seed(1)
    system = Neotaxis(3, 4, NeotaxisConfig(network="som"), generator=g, dtype=torch.float64)
    x = torch.rand(3, 4, generator=g, dtype=torch.float64)
    system(x)
    before = {k: v.clone() for k, v in system.state_dict().items() if isinstance(v, Tensor)}
    system(torch.rand(3, 4, generator=g, dtype=torch.float64), active=torch.tensor([True, False, True]))
    after = system.state_dict()
    for key, old in before.items():
        new = after[key]
        rows = old.shape[0] // 3
        assert torch.equal(new[rows : 2 * rows], old[rows : 2 * rows]), key


@pytest.mark.parametrize(("network", "shared"), [("som", False), ("tkm", False), ("kmeans", True), ("gas", False),
                                               ("gwr", False)])
def test_a_robot_masked_out_in_a_batch_equals_the_robot_alone_masked_out(network: str, shared: bool) -> None:
    """Robot b, inactive in some frames of a batch, says and learns what it would alone with the same mask."""
    g = torch.Generator().manual_seed(4)
    xs = torch.rand(60, 3, 4, generator=g, dtype=torch.float64)
    masks = torch.rand(60, 3, generator=g) < 0.7
    masks[0] = True
    config = NeotaxisConfig(network=network, shared_filter=shared, confirm=2, span=4)
    batch = Neotaxis(3, 4, config, seeds=[5, 6, 7], dtype=torch.float64)
    alone = [Neotaxis(1, 4, config, seeds=[seed], dtype=torch.float64) for seed in (5, 6, 7)]
    decided = 0
    for x, mask in zip(xs, masks, strict=True):
        together = batch(x, active=mask)
        decided += int((together.decision >= 0).sum())
        for b, single in enumerate(alone):
            out = single(x[b : b + 1], active=mask[b : b + 1])
            for u, v in zip(together, out, strict=True):
                assert torch.equal(u[b : b + 1], v)
    assert decided > 0  # the comparator was exercised too
    for b, single in enumerate(alone):
        for key, value in single.state_dict().items():
            if isinstance(value, Tensor):
                rows = value.shape[0]
                assert torch.equal(batch.state_dict()[key][b * rows : (b + 1) * rows], value), key


def test_constructing_a_system_with_seeds_or_a_generator_leaves_the_global_generator_alone() -> None:
    state = torch.random.get_rng_state()
    for name in [n for n, spec in NETWORKS.items() if spec.onboard is None]:  # the float networks
        system = Neotaxis(2, 4, NeotaxisConfig(network=name), seeds=[1, 2])
        Agent(system, torch.zeros(4, dtype=torch.float64))
        Neotaxis(2, 4, NeotaxisConfig(network=name), generator=torch.Generator().manual_seed(0))
    assert torch.equal(torch.random.get_rng_state(), state)


@pytest.mark.parametrize("network", ["som", "tkm", "kmeans", "gas"])
def test_a_robot_in_a_batch_equals_the_robot_alone(network: str) -> None:
    g = torch.Generator().manual_seed(2)
    xs = torch.rand(40, 3, 4, generator=g, dtype=torch.float64)
    batch = Neotaxis(3, 4, NeotaxisConfig(network=network), seeds=[5, 6, 7], dtype=torch.float64)
    alone = Neotaxis(1, 4, NeotaxisConfig(network=network), seeds=[6], dtype=torch.float64)
    for x in xs:
        together, single = batch(x), alone(x[1:2])
        for a, b in zip(together, single, strict=True):
            assert torch.equal(a[1:2], b)


def test_state_dict_round_trip_gives_the_same_future() -> None:
    g = torch.Generator().manual_seed(3)
    xs = torch.rand(30, 2, 4, generator=g)
    first = Neotaxis(2, 4, NeotaxisConfig(network="tkm"), seeds=[0, 1])
    for x in xs[:10]:
        first(x)
    second = Neotaxis(2, 4, NeotaxisConfig(network="tkm"), seeds=[8, 9])
    second.load_state_dict(first.state_dict())
    for x in xs[10:]:
        a, b = first(x), second(x)
        assert all(torch.equal(u, v) for u, v in zip(a, b, strict=True))


def test_shared_filter_makes_a_stimulus_familiar_to_every_sensor() -> None:
    config = NeotaxisConfig(network="kmeans", shared_filter=True, forgetting=False)
    system = Neotaxis(1, 2, config, seeds=[0])
    dark, lit_left = torch.tensor([[0.1, 0.1]]), torch.tensor([[0.1, 0.6]])
    for _ in range(30):
        system(dark)
    for _ in range(60):
        system(lit_left)
    for _ in range(30):
        system(dark)
    lit_front = torch.tensor([[0.6, 0.1]])
    outs = [system(lit_front) for _ in range(12)]
    assert all(int(o.decision[0]) == -1 for o in outs)
    assert float(outs[-1].novelty[0, 0]) <= config.threshold


def test_bad_input_raises_clear_errors() -> None:
    system = Neotaxis(2, 4)
    with pytest.raises(ValueError, match=r"readings must have shape \(2, 4\)"):
        system(torch.zeros(4))
    with pytest.raises(ValueError, match=r"active must have shape \(2,\)"):
        system(torch.zeros(2, 4), active=torch.ones(3, dtype=torch.bool))
    with pytest.raises(ValueError, match="unknown network 'hopfield'; valid networks: som, tkm"):
        NeotaxisConfig(network="hopfield")
    with pytest.raises(ValueError, match="confirm <= span"):
        NeotaxisConfig(confirm=9, span=8)
    with pytest.raises(ValueError, match="one integer per robot"):
        Neotaxis(2, 4, seeds=[1])
    for name, value, expected in (
        ("tau", math.nan, "> 0"),
        ("alpha", -1.0, "> 0"),
        ("recovery_tau", 0.0, "> 0"),
        ("resolution", math.nan, ">= 0"),
        ("vigilance", math.inf, ">= 0"),
        ("neighbour_stimulus", -0.1, ">= 0"),
    ):
        with pytest.raises(ValueError, match=f"^{name}: expected a finite number {expected}"):
            NeotaxisConfig(**{name: value})  # type: ignore[arg-type]


def test_paper_profile_is_the_papers_constants() -> None:
    paper = NeotaxisConfig.paper(network="kmeans")
    assert (paper.tau, paper.alpha, paper.threshold, paper.neighbour_stimulus) == (10.0, 0.5, 0.4, 0.1)
    assert (paper.recovery_tau, paper.integrator, paper.confirm, paper.resolution) == (10.0, "euler", 1, 0.0)
    assert paper.units == 12 and Neotaxis(1, 4, NeotaxisConfig.paper(network="gwr")).config.units == 12
    assert "network='som'" in repr(Neotaxis(1, 4))


def test_settings_left_to_the_network_take_its_values_and_given_ones_win() -> None:
    for name, expected in (("som", (24, 2.0, 150.0, 0.1)), ("gwr", (50, 2.0, 150.0, 0.0))):
        system = Neotaxis(1, 4, NeotaxisConfig(network=name))
        config, habituation, filter_ = system.config, system.filter.habituation, system.filter
        assert (config.units, config.tau, config.recovery_tau, config.vigilance) == expected
        assert (habituation.units, habituation.tau, habituation.recovery_tau, filter_.vigilance) == expected
        assert filter_.resolution == config.resolution == 3 / 255
    given = Neotaxis(1, 4, NeotaxisConfig(network="gwr", units=7, tau=5.0, recovery_tau=40.0, vigilance=0.1)).config
    assert (given.units, given.tau, given.recovery_tau, given.vigilance) == (7, 5.0, 40.0, 0.1)
    paper = Neotaxis(1, 4, NeotaxisConfig.paper(network="som"))
    assert (paper.config.vigilance, paper.filter.vigilance, paper.filter.resolution) == (0.0, 0.0, 0.0)
    # the tuned network's own settings reach its constructor, and only with tuned_network
    tuned = Neotaxis(1, 4, NeotaxisConfig(network="tkm")).filter.clusterer.extra_repr()
    assert tuned.startswith("units=24, dim=6,") and tuned.endswith("radius=0, gamma=0.4, width=0.4, trace_gamma=0.0")
    # the paper's TKM sees the newest reading only, with its class defaults
    paper_tkm = Neotaxis(1, 4, NeotaxisConfig.paper(network="tkm")).filter.clusterer.extra_repr()
    assert paper_tkm == "units=12, dim=1, filters=4, lr=0.25, radius=1, gamma=0.4, width=1.0"
    assert Neotaxis(1, 4, NeotaxisConfig(network="tkm", tuned_network=False)).filter.clusterer.extra_repr().endswith(
        "width=1.0"
    )
    assert "units=50, tau=2.0, recovery_tau=150.0" in repr(Neotaxis(1, 4, NeotaxisConfig(network="gwr")))
