"""StreamScaler, Alarm and the window score: hand-worked cases, step = series, the sweep against brute force."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import torch

from neotorch import Alarm, StreamScaler
from neotorch.detection_score import point_weights, probation, score_collection, sigma

F64 = torch.float64


@pytest.mark.parametrize("method", ["range", "quantile"])
@pytest.mark.parametrize("warmup", [5, 60, 500])
def test_scaler_series_equals_its_steps(method: str, warmup: int) -> None:
    xs = torch.randn(300, 3, dtype=F64, generator=torch.Generator().manual_seed(warmup)).cumsum(0)
    stepped = StreamScaler(3, method=method, warmup=warmup, dtype=F64)
    recorded = StreamScaler(3, method=method, warmup=warmup, dtype=F64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        one = torch.stack([stepped(x) for x in xs])
        two = torch.cat((recorded.series(xs[:100]), recorded.series(xs[100:])))
    assert torch.equal(one, two)
    for name, value in stepped.state_dict().items():
        assert torch.equal(value, recorded.state_dict()[name]), name


def test_scaler_range_warms_up_then_holds_and_clips() -> None:
    scaler = StreamScaler(1, warmup=2, margin=0.5, dtype=F64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out = [float(scaler(torch.tensor([x], dtype=F64))) for x in (4.0, 8.0, 6.0, 9.0, 100.0, 0.0)]
    assert out == [0.5, 1.0, 0.5, 1.25, 1.5, -0.5]
    assert int(scaler.out_of_range) == 3 and float(scaler.low) == 4.0 and float(scaler.high) == 8.0


def test_scaler_quantile_follows_a_shifted_level_and_range_does_not() -> None:
    rng = np.random.default_rng(0)
    xs = torch.tensor(np.concatenate((rng.normal(0, 1, 500), rng.normal(10, 1, 3000))), dtype=F64).unsqueeze(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        tracked = StreamScaler(1, method="quantile", warmup=200, horizon=200.0, dtype=F64).series(xs)
        fixed = StreamScaler(1, method="range", warmup=200, dtype=F64).series(xs)
    assert 0.0 < float(tracked[-500:].mean()) < 1.0 and float(fixed[-500:].mean()) == 1.5


def test_scaler_fixed_range_and_bad_settings() -> None:
    scaler = StreamScaler(2, method="fixed", value_range=(0.0, 255.0), dtype=F64)
    assert torch.equal(scaler(torch.tensor([0.0, 51.0], dtype=F64)), torch.tensor([0.0, 0.2], dtype=F64))
    with pytest.raises(ValueError, match="value_range: expected"):
        StreamScaler(1, method="fixed")
    with pytest.raises(ValueError, match="low < high"):
        StreamScaler(1, method="fixed", value_range=(1.0, 1.0))
    with pytest.raises(ValueError, match="method: expected one of"):
        StreamScaler(1, method="zscore")


def test_alarm_hysteresis_and_refractory_in_steps_and_time() -> None:
    scores = [0.1, 0.9, 0.6, 0.85, 0.3, 0.95, 0.2, 0.9]
    assert Alarm(0.8).series(scores).onset.tolist() == [False, True, False, True, False, True, False, True]
    held = Alarm(0.8, release=0.5).series(scores)
    assert held.onset.tolist() == [False, True, False, False, False, True, False, True]
    assert held.active.tolist() == [False, True, True, True, False, True, False, True]
    spaced = Alarm(0.8, release=0.5, refractory=5).series(scores)
    assert spaced.onset.tolist() == [False, True, False, False, False, False, False, True]
    times = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 100.0, 101.0]
    timed = Alarm(0.8, release=0.5, refractory=50.0).series(scores, times)
    assert timed.onset.tolist() == [False, True, False, False, False, False, False, True]
    alarm = Alarm(0.8, release=0.5, refractory=50.0)
    assert [alarm.update(s, t) for s, t in zip(scores, times, strict=True)] == timed.onset.tolist()


def test_alarm_bad_settings_and_times() -> None:
    with pytest.raises(ValueError, match="release: expected a finite number <= threshold"):
        Alarm(0.5, release=0.7)
    alarm = Alarm(0.5)
    alarm.update(0.1, 3.0)
    with pytest.raises(ValueError, match="do not decrease"):
        alarm.update(0.1, 2.0)


def test_window_weights_by_hand() -> None:
    w = point_weights(40, [(20, 29)], probation_length=5)
    assert w.windows == 1 and list(w.window[:5]) == [-2] * 5 and w.window[20] == 0 and w.window[30] == -1
    assert w.value[20] == pytest.approx(1.0) and w.value[29] == pytest.approx(sigma(-0.1) / sigma(-1.0))
    assert w.value[10] == -1.0 and w.value[32] == pytest.approx(sigma(3 / 9))
    assert probation(40) == 6 and math.isclose(sigma(0.5), -0.8482836399575129)


def test_best_threshold_is_the_best_of_every_threshold() -> None:
    rng = np.random.default_rng(3)
    for trial in range(20):
        lengths = rng.integers(40, 120, 3)
        weights = [point_weights(int(n), [(int(n) // 2, int(n) // 2 + 8)]) for n in lengths]
        scores = [np.round(rng.random(int(n)), 1) for n in lengths]  # ties on purpose
        best = score_collection(scores, weights)
        brute = max(score_collection(scores, weights, threshold=t).normalised
                    for t in [math.inf, *np.unique(np.concatenate(scores))])  # fmt: skip
        assert best.normalised == pytest.approx(brute, abs=1e-9), trial


def test_never_detecting_scores_0_and_perfect_scores_100() -> None:
    weights = [point_weights(200, [(100, 119)]), point_weights(300, [(150, 169), (250, 269)])]
    never = [np.zeros(200), np.zeros(300)]
    perfect = [np.zeros(200), np.zeros(300)]
    perfect[0][100] = perfect[1][150] = perfect[1][250] = 1.0
    assert score_collection(never, weights, threshold=0.5).normalised == 0.0
    assert score_collection(perfect, weights).normalised == pytest.approx(100.0)
    always = [np.ones(200), np.ones(300)]
    assert score_collection(always, weights, threshold=0.5).normalised < -100
