"""Lights: kinds, schedules, phase, padding, and building from scenario tables."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from sims.lights import LightBank, LightSpec, pattern_durations

F64 = torch.float64
INF = math.inf


def lit_at(spec: LightSpec, times: list[float]) -> list[bool]:
    """The light's state at each time, evaluated one time at a time."""
    bank = LightBank([[spec]])
    return [bool(bank.lit(torch.tensor([t], dtype=F64))[0, 0]) for t in times]


def test_constant_light_follows_its_schedule() -> None:
    lamp = LightSpec(position=(1.0, 0.0), schedule=((1.0, 2.0), (3.0, INF)))
    assert lit_at(lamp, [0.0, 0.99, 1.0, 1.5, 1.999, 2.0, 2.5, 3.0, 1e6]) == [
        False,
        False,
        True,
        True,
        True,
        False,
        False,
        True,
        True,
    ]


def test_flashing_light_by_hand() -> None:
    # period 0.4 s, duty 0.25: on for 0.1 s of every 0.4 s, cycle restarting at switch-on (t = 2)
    flash = LightSpec(kind="flashing", position=(0.0, 1.0), period=0.4, duty=0.25, schedule=((2.0, INF),))
    times = [1.95, 2.05, 2.15, 2.35, 2.45, 2.55, 2.85, 100.05, 100.15]
    assert lit_at(flash, times) == [False, True, False, False, True, False, True, True, False]


def test_phase_starts_the_cycle_part_way() -> None:
    flash = LightSpec(kind="flashing", position=(0.0, 1.0), period=0.4, duty=0.5, phase=0.2)
    assert lit_at(flash, [0.05, 0.15, 0.25, 0.35]) == [False, False, True, True]


def test_cycle_restarts_at_every_switch_on() -> None:
    flash = LightSpec(
        kind="flashing", position=(0.0, 1.0), period=1.0, duty=0.5, schedule=((0.0, 0.7), (0.9, INF))
    )
    # without the restart t = 1.0 would be in the off half of the second period; with it, 0.1 s into a flash
    assert lit_at(flash, [0.6, 0.8, 1.0, 1.35, 1.45]) == [False, False, True, True, False]


def test_pattern_short_short_long_long() -> None:
    durations = pattern_durations("SSLL", short=0.1, long=0.3, gap=0.1)
    assert durations == (0.1, 0.1, 0.1, 0.1, 0.3, 0.1, 0.3, 0.1)
    light = LightSpec(kind="pattern", position=(1.0, 1.0), pattern=durations)
    grid = [0.05 + 0.1 * i for i in range(24)]  # 2 cycles of 1.2 s, sampled mid-segment
    # on .1 off .1 | on .1 off .1 | on .3 off .1 | on .3 off .1, one character per 0.1 s
    assert "".join("1" if on else "0" for on in lit_at(light, grid)) == "101011101110" * 2


def test_bank_evaluates_worlds_with_their_own_times_and_padding() -> None:
    a = LightSpec(position=(1.0, 0.0))
    b = LightSpec(kind="flashing", position=(0.0, 1.0), period=0.2, duty=0.5)
    bank = LightBank([[a, b], [b]])
    assert (bank.batch_size, bank.lights) == (2, 2)
    times = torch.tensor([0.15, 0.05], dtype=F64)
    assert bank.lit(times).tolist() == [[True, False], [True, False]]
    assert bank.brightness(times).tolist() == [[0.8, 0.0], [0.8, 0.0]]
    assert bank.switched_on(times).tolist() == [[True, True], [True, False]]  # the padding is never on
    assert bank.intensity[1, 1] == 0.0


def test_light_placement() -> None:
    assert LightSpec(bearing_deg=90.0, distance=2.0).xy() == pytest.approx((0.0, 2.0))
    assert LightSpec(position=(1.0, -1.0)).xy() == (1.0, -1.0)
    beside = LightSpec(relative_deg=-90.0, distance=2.0)
    assert beside.xy() == pytest.approx((0.0, -2.0))  # before its first switch-on: robot at the origin
    assert beside.placement() == (-math.pi / 2, 2.0)
    assert math.isnan(LightSpec(position=(1.0, 0.0)).placement()[0])
    bank = LightBank([[beside, LightSpec(position=(1.0, 0.0))]])
    assert bank.relative[0, 0] == -math.pi / 2 and bool(bank.relative[0, 1].isnan())
    assert bank.reach.tolist() == [[2.0, 0.0]]


def test_from_dict_and_its_errors() -> None:
    spec = LightSpec.from_dict(
        {
            "kind": "pattern",
            "bearing_deg": 180,
            "distance": 1,
            "pattern": [1, 2],
            "schedule": [[0, INF]],
            "name": "p",
        }
    )
    assert spec == LightSpec(
        kind="pattern", bearing_deg=180, distance=1, pattern=(1.0, 2.0), schedule=((0.0, INF),), name="p"
    )
    with pytest.raises(ValueError, match=r"unknown light keys \['colour'\]; valid keys: .*bearing_deg"):
        LightSpec.from_dict({"position": [0, 1], "colour": "red"})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kind": "strobe", "position": (0.0, 0.0)}, "valid kinds: constant, flashing, pattern"),
        ({}, "place a light"),
        ({"position": (0.0, 0.0), "bearing_deg": 3.0, "distance": 1.0}, "place a light"),
        ({"bearing_deg": 3.0}, "place a light"),
        ({"relative_deg": 3.0}, "place a light"),
        ({"relative_deg": 3.0, "bearing_deg": 3.0, "distance": 1.0}, "place a light"),
        ({"relative_deg": math.inf, "distance": 1.0}, "relative_deg must be finite"),
        ({"kind": "flashing", "position": (0.0, 0.0), "duty": 0.0}, "duty"),
        ({"kind": "pattern", "position": (0.0, 0.0), "pattern": (1.0, 2.0, 3.0)}, "even-length"),
        ({"position": (0.0, 0.0), "schedule": ((2.0, 1.0),)}, "sorted, disjoint"),
        ({"position": (0.0, 0.0), "schedule": ((0.0, 2.0), (1.0, 3.0))}, "sorted, disjoint"),
        ({"position": (0.0, 0.0), "intensity": -1.0}, "intensity"),
    ],
)
def test_invalid_lights_are_refused(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        LightSpec(**kwargs)  # type: ignore[arg-type]


def test_flash_code_errors() -> None:
    with pytest.raises(ValueError, match="'S' and 'L'"):
        pattern_durations("SX", short=0.1, long=0.2, gap=0.1)


def test_bank_rejects_wrong_time_shape() -> None:
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        LightBank([[LightSpec(position=(0.0, 0.0))]]).lit(torch.zeros(2, dtype=F64))


def reference_lit(spec: LightSpec, t: float) -> tuple[bool, float]:
    """The light's state at ``t`` by plain Python, and the distance of ``t`` from the nearest edge."""
    for on, off in spec.schedule:
        if on <= t < off:
            cycle = spec.cycle()
            clock = (t - on + spec.phase) % sum(cycle)
            ends = [sum(cycle[: i + 1]) for i in range(len(cycle))]
            segment = sum(1 for end in ends if end <= clock)
            edges = [abs(t - on), abs(t - off)] + [abs(clock - e) for e in [0.0, *ends]]
            return segment % 2 == 0, min(edges)
    edges = [abs(t - x) for interval in spec.schedule for x in interval]
    return False, min(edges, default=math.inf)


durations = st.floats(0.01, 2.0)


@settings(max_examples=80, deadline=None)
@given(
    kind=st.sampled_from(["constant", "flashing", "pattern"]),
    period=durations,
    duty=st.floats(0.05, 1.0),
    pattern=st.lists(durations, min_size=1, max_size=4).map(
        lambda ons: tuple(d for on in ons for d in (on, on / 2))
    ),
    phase=st.floats(0.0, 3.0),
    starts=st.lists(st.floats(0.0, 5.0), min_size=1, max_size=3),
    times=st.lists(st.floats(0.0, 40.0), min_size=1, max_size=20),
)
def test_lit_matches_a_plain_python_reference(
    kind: str,
    period: float,
    duty: float,
    pattern: tuple[float, ...],
    phase: float,
    starts: list[float],
    times: list[float],
) -> None:
    schedule, clock = [], 0.0
    for gap in starts:
        schedule.append((clock + gap, clock + gap + 3.0))
        clock += gap + 3.5
    spec = LightSpec(
        kind=kind,
        position=(0.0, 1.0),
        period=period,
        duty=duty,
        pattern=pattern,
        phase=phase,
        schedule=tuple(schedule),
    )
    bank = LightBank([[spec]] * len(times))
    got = bank.lit(torch.tensor(times, dtype=F64))[:, 0].tolist()
    for t, lit in zip(times, got, strict=True):
        expected, margin = reference_lit(spec, t)
        if margin > 1e-9:  # exactly at an edge, float rounding may fall either way
            assert lit == expected, (t, spec)
