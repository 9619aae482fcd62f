"""The onboard system's reference (neotorch.neotaxis.onboard): its fixed-point steps against hand-computed values, its
parameter block, batching and state; the firmware is held against it in tests/bridge/test_onboard_firmware.py."""

from __future__ import annotations

import math
from typing import Any

import pytest
import torch

from neotorch.neotaxis import NETWORKS, AgentConfig, Neotaxis, NeotaxisConfig
from neotorch.neotaxis.agent import AgentStep
from neotorch.neotaxis.onboard import (
    HOLD,
    READY,
    TURN,
    Onboard,
    OnboardParams,
    _habituate,
    kernel_table,
    seed16,
    turn_times,
    xorshift16,
)
from neotorch.neotaxis.robot import SensorFrame


def test_for_network_quantises_the_project_settings() -> None:
    som = OnboardParams.for_network("som")
    # tau 10, alpha 1.05: 1 - exp(-0.105) = 0.09967 of 65536; recovery tau 150, four cycles: 1 - exp(-0.028)
    assert (som.habituation_rate, som.recovery_rate) == (6532, 1810)
    assert (som.habituation_target, som.recovery_target, som.threshold) == (12, 254, 102)  # 0.0476, -, 0.4 of 255
    assert (som.lr, som.radius, som.vigilance, som.resolution) == (64, 1, 63, 3)
    kmeans, tkm = OnboardParams.for_network("kmeans"), OnboardParams.for_network("tkm")
    assert (kmeans.lr, kmeans.radius, kmeans.vigilance) == (5, 0, 0)  # 0.02 -> 5/256
    assert (tkm.lr, tkm.gamma, tkm.settle_ms, tkm.dim) == (13, 102, 6000, 1)
    assert OnboardParams.for_network("som", seed=0).seed == seed16(0) == 1


def test_the_chips_networks_are_the_float_algorithms_with_the_chips_settings() -> None:
    for name in ("som", "kmeans", "tkm"):
        chip = NETWORKS[f"onboard-{name}"]
        assert chip.onboard == name and chip.build is NETWORKS[name].build and chip.units == 12
        default = OnboardParams.from_settings(NeotaxisConfig(network=f"onboard-{name}"))
        assert default == OnboardParams.for_network(name)
    with pytest.raises(ValueError, match="'onboard-som' is the onboard firmware's whole system"):
        Neotaxis(1, 4, NeotaxisConfig(network="onboard-som"))


def test_from_settings_quantises_the_settings_given() -> None:
    system = NeotaxisConfig(network="onboard-kmeans", tau=20.0, threshold=0.3, forgetting=False, confirm=4, span=8)
    p = OnboardParams.from_settings(system, AgentConfig(settle=2.5, warmup=0.5, turn_speed=0.5), seed=9)
    assert p.habituation_rate == round(65536 * (1 - math.exp(-1.05 / 20)))  # 3353
    assert (p.threshold, p.forgetting, p.confirm, p.span, p.seed) == (76, False, 4, 8, 10)  # 0.3 * 255 = 76.5
    assert (p.settle_ms, p.warmup_ms, p.turn_speed) == (2500, 500, 64)
    tkm = OnboardParams.from_settings(NeotaxisConfig(network="onboard-tkm", vigilance=0.1, resolution=0.0))
    assert (tkm.vigilance, tkm.resolution, tkm.kernel) == (25, 0, kernel_table(0.2))
    # a strict threshold floored to counts is the same test on 8-bit readings: 102/255 is not above 0.4
    assert OnboardParams.from_settings(NeotaxisConfig(network="onboard-som", threshold=0.4)).threshold == 102


@pytest.mark.parametrize(
    ("system", "agent", "message"),
    [
        ({"integrator": "euler"}, {}, "integrator: the chip runs 'exact' only, got 'euler'"),
        ({"units": 16}, {}, "units: the chip runs 12 only, got 16"),
        ({"lag": 4}, {}, "lag: the chip runs 6 only"),
        ({"shared_filter": True}, {}, "shared_filter"),
        ({"neighbour_stimulus": 0.1}, {}, "neighbour_stimulus"),
        ({}, {"dwell": 1.0}, "dwell: the chip runs 0.0 only, got 1.0"),
        ({}, {"scan_on_novelty": True}, "scan_on_novelty"),
        ({"network": "gwr"}, {}, "network: the chip runs som, kmeans, tkm, onboard-som"),
        ({"network": "onboard-tkm", "tuned_network": False}, {}, r"width: expected a kernel width in \(0, 0.25\]"),
    ],
)
def test_from_settings_refuses_what_the_chip_cannot_run(
    system: dict[str, Any], agent: dict[str, Any], message: str
) -> None:
    config = NeotaxisConfig(**{"network": "onboard-som", **system})
    with pytest.raises(ValueError, match=message):
        OnboardParams.from_settings(config, AgentConfig(**agent))


def test_eeprom_block_round_trips_and_is_checked() -> None:
    params = OnboardParams.for_network("tkm", forgetting=False, seed=41, turn_ms=(0, -300, 20, 900))
    block = params.to_eeprom()
    assert OnboardParams.from_eeprom(block) == params
    assert block[2:4] == bytes([1, 2]) and block[13] == 0b10  # onboard, TKM; bypass on, forgetting off
    assert block[25:33] == bytes.fromhex("0000fed40014 0384".replace(" ", ""))
    with pytest.raises(ValueError, match="checksum"):
        OnboardParams.from_eeprom(block[:6] + bytes([block[6] ^ 1]) + block[7:])
    with pytest.raises(ValueError, match="starting 4e 01"):
        OnboardParams.from_eeprom(bytes([0xFF]) * 512)


@pytest.mark.parametrize(
    ("change", "message"),
    [({"lr": 0}, "lr"), ({"span": 17}, "span"), ({"confirm": 7, "span": 6}, "confirm"), ({"network": "gas"}, "network")],
)
def test_out_of_range_settings_are_refused_naming_them(change: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        OnboardParams(**change)  # type: ignore[arg-type]


def test_xorshift16_is_a_bijection_of_the_nonzero_states_with_one_cycle() -> None:
    states = torch.arange(1, 65536)
    assert len(set(xorshift16(states).tolist())) == 65535 and int(xorshift16(states).min()) == 1
    x, length = 1, 0
    while True:
        x ^= (x << 7) & 0xFFFF
        x ^= x >> 9
        x ^= (x << 8) & 0xFFFF
        length += 1
        if x == 1:
            break
    assert length == 65535


def test_habituation_step_by_hand_and_unbiased_over_the_dither() -> None:
    e = torch.tensor([255, 11, 200])
    # towards 12 with 6532/65536: 255: floor(243 * 6532 / 256) = 6200, 24.2 counts down; 11: 25, 0.1 up;
    # 200: 4796, 18.7 down. Dither 0 truncates, dither 255 rounds everything but an exact step up
    low = _habituate(e, 12, 6532, torch.zeros(3, dtype=torch.long))
    high = _habituate(e, 12, 6532, torch.full((3,), 255))
    assert low.tolist() == [231, 11, 182] and high.tolist() == [230, 12, 181]
    # a slow recovery never stalls: its mean step over the 256 dither values is the exact one
    dither = torch.arange(256)
    for start in (100, 250, 253):
        steps = _habituate(torch.full((256,), start), 254, 457, dither) - start
        exact = ((254 - start) * 457 // 256) / 256
        assert float(steps.double().mean()) == pytest.approx(exact, abs=1 / 256)
        assert start == 253 or int(steps.max()) >= 1


def test_a_turn_is_timed_from_the_sample_and_the_modes_follow_the_agent() -> None:
    params = OnboardParams.for_network("kmeans", warmup_ms=1000, settle_ms=200, turn_ms=(0, 120, 240, -120))
    chip = Onboard(1, params, seeds=[3])
    dark, light = torch.tensor([[26] * 4]), torch.tensor([[26, 26, 26, 240]])
    modes, decisions, untils = [], [], []
    for k in range(60):
        out = chip.cycle(dark if k < 30 else light, torch.tensor([65000 + 50 * k]))  # the ms clock wraps
        modes.append(int(out.mode))
        decisions.append(int(out.decision))
        untils.append(int(out.until))
    assert modes[:20] == [HOLD] * 20 and modes[20] == READY  # 1 s of warm-up from the first sample
    first = next(k for k, d in enumerate(decisions) if d >= 0)
    assert first > 30 and decisions[first] == 3 and modes[first] == TURN
    assert untils[first] == (65000 + 50 * first + 120) % 65536  # the right sensor: 120 ms clockwise
    assert modes[first + 1 : first + 4] == [TURN, TURN, HOLD]  # blind until a sample after the deadline
    assert untils[first + 3] == (65000 + 50 * (first + 3) + 200) % 65536


def test_robots_in_a_batch_run_as_if_alone() -> None:
    params = OnboardParams.for_network("som", warmup_ms=200, settle_ms=300)
    gen = torch.Generator().manual_seed(0)
    counts = torch.randint(0, 256, (60, 3, 4), generator=gen).cumsum(0) % 256
    together = Onboard(3, params, seeds=[5, 6, 7])
    alone = [Onboard(1, params, seeds=[s]) for s in (5, 6, 7)]
    for k in range(60):
        t = torch.full((3,), 50 * k)
        out = together.cycle(counts[k], t)
        for b, chip in enumerate(alone):
            mine = chip.cycle(counts[k, b : b + 1], t[:1])
            assert out.novelty[b].tolist() == mine.novelty[0].tolist() and int(out.decision[b]) == int(mine.decision)
    assert torch.equal(together.weight[1], alone[1].weight[0]) and torch.equal(together.rng[2:], alone[2].rng)


def test_state_dict_round_trip_resumes_bit_for_bit() -> None:
    params = OnboardParams.for_network("tkm")
    first, second = Onboard(2, params, seeds=[1, 2]), Onboard(2, params, seeds=[9, 9])
    counts = torch.tensor([[30, 200, 30, 30], [90, 90, 90, 10]])
    for k in range(20):
        first.cycle(counts, torch.full((2,), 50 * k))
    second.load_state_dict(first.state_dict())
    for k in range(20, 40):
        a, b = first.cycle(counts, torch.full((2,), 50 * k)), second.cycle(counts, torch.full((2,), 50 * k))
        assert torch.equal(a.novelty, b.novelty) and torch.equal(a.until, b.until)
    assert torch.equal(first.trace, second.trace)


def test_step_is_the_agents_interface_with_the_last_frame_of_a_turn_scaled() -> None:
    params = OnboardParams.for_network("kmeans", warmup_ms=0, turn_ms=(0, 120, 240, -120))
    chip = Onboard(1, params, seeds=[3])
    steps: list[AgentStep] = []
    for k in range(40):
        readings = torch.tensor([[0.1, 0.1 if k < 10 else 0.9, 0.1, 0.1]])
        steps.append(chip.step(SensorFrame(readings, torch.tensor([0.05 * k], dtype=torch.float64))))
    k = next(i for i, s in enumerate(steps) if s.turn[0] != 0)
    assert float(steps[k].turn[0]) == pytest.approx(math.pi / 2) and int(steps[k].decision[0]) == 1
    assert steps[k].wheels.tolist() == [[-1.0, 1.0]]  # counter-clockwise at full speed for 50 of 120 ms
    assert steps[k + 1].wheels[0].tolist() == pytest.approx([-1.0, 1.0])
    assert steps[k + 2].wheels[0].tolist() == pytest.approx([-0.4, 0.4])  # the last 20 ms of the turn
    assert bool(steps[k + 3].turn_done[0]) and steps[k + 3].wheels.abs().sum() == 0


def test_turn_times_and_kernel() -> None:
    assert turn_times([0.0, math.pi / 2, math.pi, -math.pi / 2], 90.0) == (0, 1000, 2000, -1000)
    kernel = kernel_table(0.2)
    assert kernel[0] == 16383 and kernel[51] == round(16383 * math.exp(-0.5)) and kernel[-1] == 1
    for width in (0.0, 0.3):
        with pytest.raises(ValueError, match="width"):
            kernel_table(width)


def test_the_tkm_kernel_weighs_nothing_from_224_counts_and_its_activity_stays_in_16_bits() -> None:
    params = OnboardParams.for_network("tkm", gamma=191, warmup_ms=0)
    chip = Onboard(1, params)
    chip.weight.zero_()
    chip.cycle(torch.tensor([[0, 0, 223, 224]]), torch.tensor([0]))
    assert chip.activity[0, :, 0].tolist() == [16383, 16383, 1, 0]
    for k in range(1, 200):  # an input on the prototypes with the slowest leak: the largest activity there is
        chip.cycle(torch.tensor([[0, 0, 223, 224]]), torch.tensor([50 * k]))
    assert int(chip.activity[0, 0].max()) == 64520  # under 16383 * 256 / (256 - 191) = 64524 < 2^16


def test_pickles_moves_and_says_what_it_runs() -> None:
    import pickle

    chip = Onboard(2, OnboardParams.for_network("som"), seeds=[1, 2])
    chip.cycle(torch.tensor([[10, 20, 30, 40], [50, 60, 70, 80]]), torch.tensor([0, 0]))
    copy = pickle.loads(pickle.dumps(chip))
    assert all(torch.equal(a, b) for a, b in zip(chip.state_dict().values(), copy.state_dict().values(), strict=True))
    assert all(t.dtype == torch.long for t in chip.state_dict().values())
    assert repr(chip) == "Onboard(batch_size=2, network='som', forgetting=True, lr=64/256)"
    assert chip.to("cpu").weight.device.type == "cpu"
