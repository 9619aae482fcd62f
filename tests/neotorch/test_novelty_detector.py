"""NoveltyDetector: hand-computed scores, update = score_series bit for bit, time, inputs, the score's properties."""

from __future__ import annotations

import copy
import math
import pickle
import warnings
from typing import Any

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from neotorch import DetectorConfig, NoveltyDetector

F64 = torch.float64


def seeded(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def detector(channels: int = 1, **kwargs: Any) -> NoveltyDetector:
    return NoveltyDetector(channels, generator=seeded(), dtype=F64, **kwargs)


def wavy(steps: int, channels: int = 1, series: int | None = None, seed: int = 0) -> np.ndarray:
    """A noisy cycle per channel (and series), in raw units far from [0, 1], with a spike and a level shift."""
    rng = np.random.default_rng(seed)
    shape = (steps, channels) if series is None else (series, steps, channels)
    k = np.arange(steps).reshape(-1, 1)
    values = 40 + 8 * np.sin(2 * np.pi * k / 37 + np.arange(channels)) + rng.normal(0, 0.4, shape)
    values[..., steps // 2, :] += 30
    values[..., 3 * steps // 4 :, :] -= 10
    return values


def test_hand_computed_scores_on_a_tiny_stream() -> None:
    """Four readings through two K-means prototypes, worked out from the documented rules."""
    tau, recovery, alpha, weight, contrast = 2.0, 4.0, 1.05, 0.5, 1.0
    d = NoveltyDetector(network="kmeans", units=2, lr=0.5, lag=2, tau=tau, recovery_tau=recovery, alpha=alpha,
                        habituation_weight=weight, contrast=contrast, scaler="fixed", low=0.0, high=10.0, warmup=2,
                        generator=seeded(), dtype=F64)  # fmt: skip
    scores = [float(d.update(r)) for r in (2.0, 4.0, 4.0, 8.0)]
    # scaled: 0.2, 0.4, 0.4, 0.8; windows (newest first): [.2 .2], [.4 .2], [.4 .4], [.8 .4]
    # step 0: both prototypes start on [.2 .2]; step 1: prototype 0 (the tie's lower index) learns -> [.3 .2],
    # the newest error is .2 (e = .04), and prototype 1 is placed on [.4 .2] after the step; both score 0 (warm-up)
    resting = 1 - 1 / alpha
    decay = math.exp(-alpha / tau)
    reference = (0.0 + 0.04) / 2  # the mean of e over steps 0 and 1
    # step 2: [.4 .4] is nearest to prototype 1 ([.4 .2]), whose newest component is exact (e = 0); prototype 1
    # has never fired (h = 1): the score is the habituation weight
    assert scores[:3] == pytest.approx([0.0, 0.0, weight], abs=1e-12)
    reference += (0.0 - reference) / 3
    # step 3: prototype 1 moved to [.4 .3]; [.8 .4] is nearest to it, the newest error is .4 (e = .16); it won
    # once, so h = decay
    mismatch = 0.16 / (0.16 + contrast**2 * reference)
    expected = 1 - (1 - weight * decay) * (1 - mismatch)
    assert scores[3] == pytest.approx(expected, abs=1e-12)
    assert resting < float(d.filter.habituation.efficacy[0, 1]) < 1


CONFIGS = [
    {},
    {"network": "kmeans"},
    {"network": "gas", "units": 8},
    {"network": "som", "units": 8, "delay": 3},
    {"scaler": "quantile", "warmup": 40, "units": 10},
    {"network": "kmeans", "init": "random", "forgetting": False},
    {"resolution": 0.05, "vigilance": 0.3},
]


@pytest.mark.parametrize("settings_", CONFIGS, ids=lambda s: ",".join(f"{k}={v}" for k, v in s.items()) or "defaults")
def test_update_equals_score_series_bit_for_bit(settings_: dict[str, Any]) -> None:
    values = wavy(250)
    warmup = settings_.pop("warmup", 50)
    stepped, recorded = detector(**settings_, warmup=warmup), detector(**settings_, warmup=warmup)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        one = torch.stack([stepped.update(v) for v in values[:, 0]])
        two = torch.cat((recorded.score_series(values[:150, 0]), recorded.score_series(values[150:, 0])))
    assert one.dtype == two.dtype == F64 and torch.equal(one, two)
    assert stepped.state_dict().keys() == recorded.state_dict().keys()
    for name, value in stepped.state_dict().items():
        other = recorded.state_dict()[name]
        assert (torch.equal(value, other) if isinstance(value, torch.Tensor) else value == other), name


@pytest.mark.parametrize("joint", [False, True])
def test_series_and_channels_with_times_step_as_recorded(joint: bool) -> None:
    """B = 2 series of 3 channels with irregular times and a gap: update = score_series, and each series = alone."""
    values = wavy(300, channels=3, series=2)
    times = np.cumsum(np.full((2, 300), 60.0), axis=1)
    times[0, 200:] += 3600.0  # a gap of an hour in series 0
    times[1] += np.random.default_rng(1).uniform(0, 20, 300).cumsum()  # jitter
    together = detector(3, series=2, joint=joint, warmup=40)
    stepped = detector(3, series=2, joint=joint, warmup=40)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        recorded = together.score_series(values, times)
        one = torch.stack([stepped.update(values[:, k], times[:, k]) for k in range(300)], 1)
        alone = [detector(3, joint=joint, warmup=40).score_series(values[b], times[b]) for b in range(2)]
    assert recorded.shape == (2, 300) and torch.equal(recorded, one)
    for b in range(2):
        assert torch.equal(recorded[b], alone[b])


def test_score_has_no_side_effects_and_agrees_with_update() -> None:
    values = wavy(200)[:, 0]
    times = np.arange(200.0) * 5
    times[150:] += 500  # a gap before reading 150
    d = detector(warmup=30)
    for k, (value, t) in enumerate(zip(values, times, strict=True)):
        before = copy.deepcopy(d.state_dict())
        peeked = d.score(value, t)
        after = d.state_dict()
        assert all(torch.equal(v, after[n]) if isinstance(v, torch.Tensor) else v == after[n] for n, v in before.items())
        assert torch.equal(peeked, d.update(value, t)), k


def test_a_gap_lets_every_synapse_recover_by_exactly_that_time() -> None:
    """Readings 1 s apart, then one 11 s later: 10 steps of recovery, then the reading's own step (S = 0 but for the
    winner), so every synapse but the winner's is 11 steps of recovery further on."""
    d = detector(warmup=5, recovery_tau=30.0, network="kmeans")
    for k in range(40):
        d.update(math.sin(k), float(k))
    synapses = d.filter.habituation
    before = synapses.efficacy.clone()
    d.update(0.3, 50.0)
    expected = 1 - (1 - before) * math.exp(-d.config.alpha * 11 / 30.0)
    matches = torch.isclose(synapses.efficacy, expected, rtol=0, atol=1e-12)
    assert int((~matches).sum()) == 1  # the winner's habituated instead
    assert bool((synapses.efficacy[~matches] < before[~matches]).all())


def test_regular_times_score_as_steps() -> None:
    values = wavy(300)[:, 0]
    plain = detector(warmup=40).score_series(values)
    timed = detector(warmup=40).score_series(values, 1000.0 + 300.0 * np.arange(300))
    assert torch.equal(plain, timed)


def test_readings_of_any_numeric_kind_are_accepted() -> None:
    d = NoveltyDetector(warmup=3)
    for reading in (1.0, 2, np.float64(3.0), torch.tensor(4.0, dtype=F64), np.array([5.0]), [6.0],
                    torch.tensor([7.0], dtype=torch.float16)):  # fmt: skip
        score = d.update(reading)
        assert score.shape == () and 0.0 <= float(score) <= 1.0
    assert d.score_series(np.linspace(0, 1, 10)).shape == (10,)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda d: d.update([1.0, 2.0]), r"reading: expected shape \(1,\) \(channels,\)"),
        (lambda d: d.update(float("nan")), "expected finite values"),
        (lambda d: d.update("warm"), "expected numbers"),
        (lambda d: d.score_series(np.zeros((4, 2))), r"series: expected shape \(T, 1\)"),
        (lambda d: d.score_series(np.zeros(4), [0.0, 2.0, 1.0, 3.0]), "times that do not decrease, got 1.0 after 2.0"),
        (lambda d: d.score_series(np.zeros(4), [0.0, 1.0]), r"times: expected \(T,\) or \(series, T\)"),
        (lambda d: d.score_series(np.zeros(2), [0.0, math.inf]), "finite times"),
    ],
)
def test_bad_input_says_what_was_expected(call: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call(NoveltyDetector())


def test_times_that_go_back_between_calls_are_refused() -> None:
    d = NoveltyDetector()
    d.update(1.0, 10.0)
    with pytest.raises(ValueError, match="got 9.0 after 10.0"):
        d.update(1.0, 9.0)


@pytest.mark.parametrize(
    "settings_, message",
    [
        ({"network": "tree"}, "network: expected one of kmeans, gas, som, gwr"),
        ({"scaler": "fixed"}, "low and high: expected both with scaler='fixed'"),
        ({"low": 0.0, "high": 1.0}, "neither otherwise"),
        ({"habituation_weight": 2.0}, r"habituation_weight: expected a number in \[0, 1\]"),
        ({"unit": 3}, "unknown setting 'unit'; valid settings: "),
        ({"time_unit": 0.0}, "time_unit: expected a finite number > 0"),
    ],
)
def test_bad_settings_name_the_setting(settings_: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        NoveltyDetector(**settings_)


def test_out_of_range_readings_are_counted_and_warned_about_once() -> None:
    d = NoveltyDetector(warmup=10)
    d.score_series(np.linspace(0.0, 1.0, 10))
    with pytest.warns(RuntimeWarning, match="out_of_range"):
        d.update(3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d.update(-2.0)
        d.update(0.5)
    assert int(d.scaler.out_of_range.sum()) == 2


def test_the_spike_and_the_shift_stand_out_and_the_cycle_does_not() -> None:
    values = wavy(1200)[:, 0]
    scores = detector(warmup=200).score_series(values)
    assert float(scores[600]) > 0.8 and float(scores[900:903].max()) > 0.7
    assert float(scores[300:590].max()) < 0.6


def test_eval_freezes_the_detector() -> None:
    values = wavy(300)[:, 0]
    d = detector(warmup=40)
    d.score_series(values[:200])
    state = copy.deepcopy(d.state_dict())
    d.eval()
    frozen = d.score_series(values[200:])
    assert frozen.shape == (100,) and torch.equal(d.update(values[250]), d.score(values[250]))
    after = d.state_dict()
    assert all(torch.equal(v, after[n]) if isinstance(v, torch.Tensor) else v == after[n] for n, v in state.items())


def test_state_dict_and_pickle_round_trips_continue_the_stream() -> None:
    values = wavy(300)[:, 0]
    original = detector(warmup=40, network="gwr")
    original.score_series(values[:150], np.arange(150.0))
    restored = NoveltyDetector(warmup=40, network="gwr", dtype=F64, generator=seeded(9))
    restored.load_state_dict(original.state_dict())
    pickled = pickle.loads(pickle.dumps(original))
    rest = values[150:], np.arange(150.0, 300.0)
    expected = original.score_series(*rest)
    assert torch.equal(restored.score_series(*rest), expected)
    assert torch.equal(pickled.score_series(*rest), expected)


def test_per_channel_scores_and_their_maximum() -> None:
    values = wavy(200, channels=2)
    d, e = detector(2, warmup=40), detector(2, warmup=40)
    per = d.score_series(values, per_channel=True)
    assert per.shape == (200, 2) and torch.equal(per.amax(1), e.score_series(values))
    with pytest.raises(ValueError, match="joint filter"):
        detector(2, joint=True).score_series(values, per_channel=True)


def test_a_config_object_and_keywords_combine() -> None:
    d = NoveltyDetector(config=DetectorConfig(units=7), lag=3)
    assert (d.config.units, d.config.lag) == (7, 3) and "units=7" in repr(d)


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1), st.floats(0, 1), st.floats(0, 1))
def test_the_score_is_monotone_in_both_parts_and_in_0_1(y_a: float, y_b: float, m_a: float, m_b: float,
                                                        weight: float) -> None:  # fmt: skip
    d = NoveltyDetector(habituation_weight=weight, dtype=F64)
    novelty = torch.tensor([min(y_a, y_b), max(y_a, y_b)], dtype=F64)
    mismatch = torch.tensor([min(m_a, m_b), max(m_a, m_b)], dtype=F64)
    low = d._combine(novelty[:1], mismatch[:1])
    high_y = d._combine(novelty[1:], mismatch[:1])
    high_m = d._combine(novelty[:1], mismatch[1:])
    for score in (low, high_y, high_m):
        assert 0.0 <= float(score) <= 1.0
    assert float(high_y) >= float(low) - 1e-15 and float(high_m) >= float(low) - 1e-15
