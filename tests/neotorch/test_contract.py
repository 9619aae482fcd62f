"""The module contract, checked for every neotorch module listed in ``CASES``.

To put a new module under the contract, add one line to ``CASES``: ``clusterer(MyNet, units=..., dim=...)`` for a
:class:`~neotorch.Clusterer`, ``novelty(MyNet, ...)`` for it inside a :class:`~neotorch.NoveltyFilter`, or a
:class:`Case` for anything else.

The contract: a ``state_dict`` round trip gives the same next 100 outputs; so does pickling; ``.to(float64)``
moves every buffer; the same seed gives the same buffers; ``eval()`` changes no buffer (and forward in eval
mode changes none, unless the module is a delay line that must keep shifting); nothing requires grad or builds a
graph; ``filters=4`` equals four separate single filters bit for bit in float64; ``forward(x, active=mask)``
leaves the rows not active bit for bit as they were and steps the active ones exactly as those filters alone;
the side-effect-free method agrees with ``forward``; repr names the settings; bad input raises ValueError
saying expected and got; inside ``torch.inference_mode()`` the results are the same and the buffers stay usable
outside it; construction with a generator leaves torch's global generator alone.
"""

from __future__ import annotations

import copy
import math
import pickle
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pytest
import torch
from torch import Tensor, nn

from neotorch import (
    Clusterer,
    GrowWhenRequired,
    Habituation,
    LagVector,
    NeuralGas,
    NoveltyDetector,
    NoveltyFilter,
    OnlineKMeans,
    RingSOM,
    TemporalKohonenMap,
)
from neotorch._fixed import Fixed

F64 = torch.float64

#: make(filters, dtype, generator) -> module
Make = Callable[[int, torch.dtype, torch.Generator], nn.Module]
#: inputs(module, steps, generator) -> (steps, *one step's input shape), in the module's dtype
Inputs = Callable[[nn.Module, int, torch.Generator], Tensor]


@dataclass(frozen=True)
class Case:
    """One module under the contract."""

    name: str
    make: Make
    inputs: Inputs
    #: the side-effect-free counterpart of forward (winner, score), if the module has one
    peek: Callable[[nn.Module, Tensor], Any] | None = None
    #: False for a delay line, which keeps shifting in eval mode (it has nothing to learn)
    frozen_in_eval: bool = True
    #: True for a module that takes any numeric input and converts it (the stream detector): only bad shapes and
    #: non-finite values are refused
    converts_input: bool = False
    #: True where forward returns the module's state (the synapses' efficacy), which a masked-out row keeps
    returns_state: bool = False
    #: False for the stream detector, which takes no row mask: a series without a reading at some step simply has
    #: none (with timestamps, its next reading comes after a gap)
    masks: bool = True


def module_dtype(module: nn.Module) -> torch.dtype:
    return next(b for b in module.buffers() if b.is_floating_point()).dtype


def readings(shape: Callable[[nn.Module], tuple[int, ...]]) -> Inputs:
    """Inputs uniform on [0, 1) of ``shape(module)`` per step."""

    def draw(module: nn.Module, steps: int, generator: torch.Generator) -> Tensor:
        drawn = torch.rand(steps, *shape(module), generator=generator, dtype=F64)
        return drawn.to(module_dtype(module))

    return draw


def clusterer_inputs(module: nn.Module) -> tuple[int, ...]:
    inner = module.clusterer if isinstance(module, NoveltyFilter) else module
    assert isinstance(inner, Clusterer)
    return (inner.filters, inner.dim)


def clusterer(cls: Callable[..., Clusterer], **settings: Any) -> Case:
    """A clusterer under the contract, built as ``cls(**settings, filters=, generator=, dtype=)``."""

    def make(filters: int, dtype: torch.dtype, generator: torch.Generator) -> nn.Module:
        return cls(**settings, filters=filters, generator=generator, dtype=dtype)

    def peek(module: nn.Module, x: Tensor) -> Any:
        assert isinstance(module, Clusterer)
        return module.winner(x)

    return Case(f"{cls.__name__}{settings}", make, readings(clusterer_inputs), peek)


def novelty(cls: Callable[..., Clusterer], neighbour_stimulus: float = 0.0, *, habituation: dict[str, Any],
            rules: dict[str, float] | None = None, **settings: Any) -> Case:
    """``cls(**settings)`` inside a NoveltyFilter with ``Habituation(units, **habituation)`` and the novelty
    ``rules`` (``resolution``, ``vigilance``)."""

    def make(filters: int, dtype: torch.dtype, generator: torch.Generator) -> nn.Module:
        inner = cls(**settings, filters=filters, generator=generator, dtype=dtype)
        synapses = Habituation(inner.units, **habituation, filters=filters, dtype=dtype)
        return NoveltyFilter(inner, synapses, neighbour_stimulus=neighbour_stimulus, **(rules or {}))

    def peek(module: nn.Module, x: Tensor) -> Any:
        assert isinstance(module, NoveltyFilter)
        return module.score(x)

    name = f"NoveltyFilter({cls.__name__}{settings}, {habituation}, {neighbour_stimulus}, {rules or {}})"
    return Case(name, make, readings(clusterer_inputs), peek)


def habituation_stimuli(module: nn.Module, steps: int, generator: torch.Generator) -> Tensor:
    assert isinstance(module, Habituation)
    shape = (steps, module.filters, module.units)
    levels = torch.tensor([0.0, 0.5, 1.0, 2.5], dtype=F64)
    return levels[torch.randint(0, 4, shape, generator=generator)].to(module_dtype(module))


def habituation(**settings: Any) -> Case:
    def make(filters: int, dtype: torch.dtype, generator: torch.Generator) -> nn.Module:
        return Habituation(5, **settings, filters=filters, dtype=dtype)

    return Case(f"Habituation{settings}", make, habituation_stimuli, returns_state=True)


def lag_vector(length: int) -> Case:
    def make(filters: int, dtype: torch.dtype, generator: torch.Generator) -> nn.Module:
        return LagVector(length, filters, dtype=dtype)

    def shape(module: nn.Module) -> tuple[int, ...]:
        assert isinstance(module, LagVector)
        return (module.filters,)

    return Case(f"LagVector({length})", make, readings(shape), frozen_in_eval=False)


def detector(channels: int, **settings: Any) -> Case:
    """A NoveltyDetector of ``channels`` per series, one series per filter row of the contract (the rows of its
    modules are series times channels, so the contract's batch test needs ``channels=1``)."""

    def make(filters: int, dtype: torch.dtype, generator: torch.Generator) -> nn.Module:
        return NoveltyDetector(channels, series=filters, **settings, generator=generator, dtype=dtype)

    def shape(module: nn.Module) -> tuple[int, ...]:
        assert isinstance(module, NoveltyDetector)
        return (module.series, module.channels)

    def peek(module: nn.Module, x: Tensor) -> Any:
        assert isinstance(module, NoveltyDetector)
        return module.score(x)

    return Case(f"NoveltyDetector({channels}, {settings})", make, readings(shape), peek, converts_input=True,
                masks=False)


HABITUATION = {"tau": 3.33, "alpha": 1.05, "recovery_tau": 40.0}

CASES: list[Case] = [
    clusterer(RingSOM, units=5, dim=3),
    clusterer(RingSOM, units=7, dim=2, lr=0.5, radius=2),
    clusterer(TemporalKohonenMap, units=5, dim=1, width=0.3),
    clusterer(TemporalKohonenMap, units=6, dim=2, gamma=0.0, radius=0),
    clusterer(OnlineKMeans, units=5, dim=3),
    clusterer(NeuralGas, units=5, dim=3, decay=1.0),
    novelty(RingSOM, 0.3, habituation=HABITUATION, units=5, dim=3),
    novelty(TemporalKohonenMap, habituation={"tau": 20.0, "alpha": 1.2, "forgetting": False}, units=5, width=0.3),
    novelty(OnlineKMeans, habituation={"tau": 2.0, "alpha": 0.5, "integrator": "euler"}, units=5, dim=3),
    novelty(NeuralGas, habituation=HABITUATION, units=5, dim=3),
    clusterer(GrowWhenRequired, units=6, dim=3),
    novelty(GrowWhenRequired, 0.3, habituation=HABITUATION, units=5, dim=2, max_age=2, firing_threshold=0.6),
    novelty(RingSOM, 0.3, habituation=HABITUATION, rules={"resolution": 0.1, "vigilance": 0.3}, units=5, dim=3),
    novelty(TemporalKohonenMap, habituation=HABITUATION, rules={"vigilance": 0.2}, units=5, width=0.3),
    novelty(GrowWhenRequired, habituation=HABITUATION, rules={"resolution": 0.15, "vigilance": 0.25}, units=5, dim=2,
            max_age=2, firing_threshold=0.6),
    habituation(tau=3.0, alpha=1.05),
    habituation(tau=2.0, alpha=0.5, forgetting=False, integrator="euler"),
    habituation(tau=3.0, alpha=1.2, recovery_tau=50.0, dt=0.5),
    lag_vector(6),
    detector(1, units=6, warmup=5),
    detector(1, network="kmeans", units=8, warmup=5, lag=3, scaler="quantile"),
]


def seeded(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def build(case: Case, *, filters: int = 2, dtype: torch.dtype = F64, seed: int = 0) -> nn.Module:
    return case.make(filters, dtype, seeded(seed))


def tensors(output: Any) -> tuple[Tensor, ...]:
    """A module's output as a tuple of tensors (a tensor, or a NamedTuple of them)."""
    return (output,) if isinstance(output, Tensor) else tuple(output)


def run(module: nn.Module, xs: Tensor) -> list[tuple[Tensor, ...]]:
    return [tensors(module(x)) for x in xs]


def assert_same_outputs(a: list[tuple[Tensor, ...]], b: list[tuple[Tensor, ...]]) -> None:
    assert len(a) == len(b)
    for step, (left, right) in enumerate(zip(a, b, strict=True)):
        for u, v in zip(left, right, strict=True):
            assert u.dtype == v.dtype and torch.equal(u, v), f"step {step}"


def buffers(module: nn.Module) -> dict[str, Tensor]:
    return {name: b.clone() for name, b in module.named_buffers()}


def assert_same_buffers(a: dict[str, Tensor], b: dict[str, Tensor]) -> None:
    assert a.keys() == b.keys()
    for name, value in a.items():
        assert torch.equal(value, b[name]), name


def warmed(case: Case, **kwargs: Any) -> tuple[nn.Module, Tensor]:
    """A module after 10 training steps, and 100 more inputs for it."""
    module = build(case, **kwargs)
    xs = case.inputs(module, 110, seeded(99))
    run(module, xs[:10])
    return module, xs[10:]


@pytest.fixture(params=CASES, ids=lambda case: case.name)
def case(request: pytest.FixtureRequest) -> Case:
    result: Case = request.param
    return result


def test_state_dict_round_trip(case: Case) -> None:
    original, xs = warmed(case)
    restored = build(case, seed=1)
    restored.load_state_dict(original.state_dict())
    assert_same_buffers(buffers(original), buffers(restored))
    assert_same_outputs(run(original, xs), run(restored, xs))


def test_pickle_round_trip(case: Case) -> None:
    original, xs = warmed(case)
    restored = pickle.loads(pickle.dumps(original))
    assert_same_outputs(run(original, xs), run(restored, xs))
    deep = copy.deepcopy(original)
    assert_same_outputs(run(restored, xs), run(deep, xs))


def test_to_float64_moves_every_buffer(case: Case) -> None:
    module = build(case, dtype=torch.float32)
    xs = case.inputs(module, 3, seeded(5))
    run(module, xs)
    module.to(F64)
    floating = [b for b in module.buffers() if b.is_floating_point()]
    assert floating and all(b.dtype == F64 for b in floating)
    outputs = run(module, xs.to(F64))
    assert all(t.dtype == F64 for out in outputs for t in out if t.is_floating_point())
    if (case.peek is not None or isinstance(module, (Habituation, LagVector))) and not case.converts_input:
        with pytest.raises(ValueError, match="expected dtype torch.float64"):
            module(xs[0])


def test_same_seed_same_buffers(case: Case) -> None:
    assert_same_buffers(buffers(build(case, seed=3)), buffers(build(case, seed=3)))
    a, b = build(case, seed=3), build(case, seed=3)
    xs = case.inputs(a, 20, seeded(6))
    assert_same_outputs(run(a, xs), run(b, xs))


def test_eval_changes_no_buffer(case: Case) -> None:
    module, xs = warmed(case)
    before = buffers(module)
    twin = copy.deepcopy(module)
    module.eval()
    assert_same_buffers(before, buffers(module))
    frozen = run(module, xs[:20])
    if case.frozen_in_eval:
        assert_same_buffers(before, buffers(module))
    else:  # a delay line behaves the same in both modes
        assert_same_outputs(frozen, run(twin, xs[:20]))


def test_no_grad_and_no_parameters(case: Case) -> None:
    module = build(case)
    assert list(module.parameters()) == []
    xs = case.inputs(module, 5, seeded(7)).requires_grad_(True)
    for x in xs:
        for out in tensors(module(x)):
            assert not out.requires_grad and out.grad_fn is None
        if case.peek is not None:
            for out in tensors(case.peek(module, x)):
                assert not out.requires_grad and out.grad_fn is None
    assert not any(b.requires_grad for b in module.buffers())


def split(case: Case, batched: nn.Module) -> list[nn.Module]:
    """Single-filter modules holding the rows of ``batched``, one per filter."""
    state = batched.state_dict()
    tensors_ = {name: value for name, value in state.items() if isinstance(value, Tensor)}
    filters = next(iter(tensors_.values())).shape[0]
    for name, value in tensors_.items():
        assert value.shape[0] == filters, f"persistent buffer {name} lacks the leading filters dimension"
    singles = []
    for i in range(filters):
        single = build(case, filters=1, seed=100 + i)
        sliced = {name: value[i : i + 1].clone() for name, value in tensors_.items()}
        single.load_state_dict({**state, **sliced})  # extra (non-tensor) state is shared by all filters
        singles.append(single)
    return singles


def test_four_filters_equal_four_single_filters(case: Case) -> None:
    batched = build(case, filters=4, seed=8)
    singles = split(case, batched)
    xs = case.inputs(batched, 40, seeded(10))
    together = run(batched, xs)
    for i, single in enumerate(singles):
        alone = run(single, xs[:, i : i + 1])
        assert_same_outputs([tuple(t[i : i + 1] for t in out) for out in together], alone)


def same_bits(a: Tensor, b: Tensor) -> bool:
    """Equal bit for bit (floating point values compared as integers: -0.0 is not 0.0, NaN is NaN)."""
    if a.is_floating_point():
        as_int = {torch.float64: torch.int64, torch.float32: torch.int32}[a.dtype]
        return a.dtype == b.dtype and torch.equal(a.view(as_int), b.view(as_int))
    return torch.equal(a, b)


@pytest.mark.parametrize("case", [c for c in CASES if c.masks], ids=lambda case: case.name)
def test_a_mask_steps_the_active_filters_only(case: Case) -> None:
    """Rows not active keep every buffer bit for bit and report what they would have; active rows step exactly
    as those filters alone (with masks of every kind: none, all, some)."""
    batched, xs = warmed(case, filters=4, seed=8)
    singles = split(case, batched)
    masks = torch.rand(30, 4, generator=seeded(13)) < 0.5
    masks[0], masks[1] = False, True
    for x, mask in zip(xs[:30], masks, strict=True):
        before = {name: value.clone() for name, value in batched.state_dict().items() if isinstance(value, Tensor)}
        together = tensors(batched(x, active=mask))
        after = batched.state_dict()
        for i, single in enumerate(singles):
            row = x[i : i + 1]
            if bool(mask[i]):
                alone = tensors(single(row))
            else:
                for name, value in before.items():
                    assert same_bits(after[name][i], value[i]), f"{name}, row {i} not active"
                # what the filter would have said (a throwaway copy's step), or for synapses their efficacy
                alone = tensors(single.efficacy if case.returns_state else copy.deepcopy(single)(row))
            assert_same_outputs([tuple(t[i : i + 1] for t in together)], [alone])
    for i, single in enumerate(singles):
        for name, value in single.state_dict().items():
            if isinstance(value, Tensor):
                assert same_bits(batched.state_dict()[name][i : i + 1], value), f"{name}, row {i}"


def fixed_settings(module: nn.Module) -> list[str]:
    """The names of the module's settings that are fixed at construction (:class:`neotorch._fixed.Fixed`)."""
    return sorted({name for cls in type(module).__mro__ for name, value in vars(cls).items() if isinstance(value, Fixed)})


def test_settings_are_fixed_at_construction(case: Case) -> None:
    """A setting the module derived state from cannot be changed afterwards (it would silently do nothing)."""
    module = build(case)
    names = fixed_settings(module)
    assert names
    for name in names:
        value = getattr(module, name)
        with pytest.raises(AttributeError, match=f"{type(module).__name__}.{name} is fixed at construction"):
            setattr(module, name, value)
        assert getattr(module, name) == value
    assert fixed_settings(copy.deepcopy(module)) == names
    assert all(getattr(pickle.loads(pickle.dumps(module)), name) == getattr(module, name) for name in names)


def test_construction_with_a_generator_leaves_the_global_generator_alone(case: Case) -> None:
    state = torch.random.get_rng_state()
    build(case, filters=3, seed=4)
    assert torch.equal(torch.random.get_rng_state(), state)


@pytest.mark.parametrize("case", [c for c in CASES if c.peek is not None], ids=lambda case: case.name)
def test_peek_has_no_side_effects_and_agrees_with_forward(case: Case) -> None:
    assert case.peek is not None
    module, xs = warmed(case)
    for x in xs[:20]:
        before = buffers(module)
        peeked = tensors(case.peek(module, x))
        assert_same_buffers(before, buffers(module))
        assert_same_outputs([peeked], [tensors(module(x))])


def test_repr_names_the_settings(case: Case) -> None:
    module = build(case)
    text = repr(module)
    assert text.startswith(type(module).__name__ + "(")
    assert module.extra_repr() and "filters=2" in text


def bad_inputs(module: nn.Module, good: Tensor) -> list[tuple[object, str]]:
    """(input, the message it must raise) for a module whose valid input looks like ``good``."""
    nan = good.clone()
    nan.view(-1)[0] = math.nan
    inf = good.clone()
    inf.view(-1)[-1] = math.inf
    return [
        (good[..., :-1] if good.shape[-1] > 1 else good.unsqueeze(0), f"expected shape {tuple(good.shape)}"),
        (good.unsqueeze(0), f"expected shape {tuple(good.shape)}"),
        (good.to(torch.float32), f"expected dtype {good.dtype}"),
        ((good * 100).long(), f"expected dtype {good.dtype}"),
        (nan, "expected finite values, got NaN or infinite"),
        (inf, "expected finite values, got NaN or infinite"),
        (good.tolist(), "expected a torch.Tensor"),
    ]


def test_bad_input_raises_value_error_saying_expected_and_got(case: Case) -> None:
    module, xs = warmed(case)
    before = buffers(module)
    calls: list[Callable[[Any], Any]] = [module]
    if case.peek is not None:
        peek = case.peek
        calls.append(lambda x: peek(module, x))
    refused = bad_inputs(module, xs[0])
    if case.converts_input:  # other dtypes and lists are converted; shapes and values are still checked
        refused = [(bad, message) for bad, message in refused if not message.startswith(("expected dtype", "expected a"))]
    for call in calls:
        for bad, message in refused:
            with pytest.raises(ValueError, match=re.escape(message)) as raised:
                call(bad)
            assert "got" in str(raised.value)
    masks = ((torch.ones(3, dtype=torch.bool), "got shape (3,)"), (torch.ones(2), "got dtype torch.float32"),
             ([True, False], "got list"))
    for mask, got in masks if case.masks else ():
        with pytest.raises(ValueError, match=re.escape(f"expected a bool tensor of shape (2,) (filters,) on cpu, {got}")):
            module(xs[0], active=mask)
    assert_same_buffers(before, buffers(module))


def test_inference_mode_gives_the_same_results_and_leaves_usable_buffers(case: Case) -> None:
    inside, outside = build(case, seed=11), build(case, seed=11)
    xs = case.inputs(inside, 30, seeded(12))
    with torch.inference_mode():
        early = run(inside, xs[:20])
    assert_same_outputs(early, run(outside, xs[:20]))
    assert not any(b.is_inference() for b in inside.buffers())
    assert_same_outputs(run(inside, xs[20:]), run(outside, xs[20:]))
