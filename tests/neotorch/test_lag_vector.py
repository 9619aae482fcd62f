"""LagVector: order, the first reading filling the window, independence of filters, reset, eval."""

from __future__ import annotations

import torch

from neotorch import LagVector


def test_newest_first_and_filled_with_the_first_reading() -> None:
    lag = LagVector(length=4, filters=2)
    assert torch.equal(lag(torch.tensor([0.1, 0.5])), torch.tensor([[0.1] * 4, [0.5] * 4]))
    lag(torch.tensor([0.2, 0.6]))
    out = lag(torch.tensor([0.3, 0.7]))
    assert torch.allclose(out, torch.tensor([[0.3, 0.2, 0.1, 0.1], [0.7, 0.6, 0.5, 0.5]]))
    for reading in (0.4, 0.5):
        out = lag(torch.tensor([reading, 0.0]))
    assert torch.allclose(out[0], torch.tensor([0.5, 0.4, 0.3, 0.2]))  # the oldest readings have left


def test_output_is_not_a_view_of_the_buffer() -> None:
    lag = LagVector(length=3)
    out = lag(torch.tensor([0.5]))
    lag(torch.tensor([0.9]))
    assert out.tolist() == [[0.5, 0.5, 0.5]]


def test_reset_state_refills_from_the_next_reading() -> None:
    lag = LagVector(length=3)
    lag(torch.tensor([0.5]))
    lag.reset_state()
    assert lag(torch.tensor([0.25])).tolist() == [[0.25, 0.25, 0.25]]


def test_shifts_in_eval_mode_too() -> None:
    lag = LagVector(length=2).eval()
    lag(torch.tensor([0.5]))
    assert lag(torch.tensor([0.25])).tolist() == [[0.25, 0.5]]


def test_length_one_is_the_reading() -> None:
    lag = LagVector(length=1, dtype=torch.float64)
    lag(torch.tensor([0.5], dtype=torch.float64))
    assert lag(torch.tensor([0.25], dtype=torch.float64)).tolist() == [[0.25]]


def test_primed_travels_in_the_state_dict() -> None:
    lag = LagVector(length=3)
    lag(torch.tensor([0.5]))
    fresh = LagVector(length=3)
    fresh.load_state_dict(lag.state_dict())
    assert fresh.primed and fresh(torch.tensor([0.25])).tolist() == [[0.25, 0.5, 0.5]]
