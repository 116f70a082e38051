"""Tests of the pneumatic sustained-force seat (platforms/seat.py) against the seed's Appendix C
table, analytic pneumatics and invariants."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from platforms.errors import InputError
from platforms.seat import (
    CHAMBER_NAMES,
    SeatParams,
    SustainedForceSeat,
    orifice_mass_flow,
)

SEAT = SustainedForceSeat()
P = SEAT.params
RANGE = SEAT.operating_range()
UNIFORM = RANGE.uniform_load_g


def _seed_close(model, seed, last_digit):
    """Within 2 % of the seed's figure, or within half a unit of its last printed digit."""
    return abs(model - seed) <= max(0.02 * abs(seed), 0.5 * last_digit)


# --------------------------------------------------------------------------------------------------
# the seed's table (Gum 1973, Appendix C)
# --------------------------------------------------------------------------------------------------

SEED_ROWS = [
    # load_g, tuberosity N, rest N, tuberosity Pa, rest Pa, printed resolution of the pressures
    (1.0, 175.0, 375.0, 13.7e3, 5.8e3, 0.1e3),
    (3.0, 525.0, 25.0, 41.1e3, 0.4e3, 0.1e3),
    ("uniform", 90.0, 460.0, 7.1e3, 7.1e3, 0.1e3),
]


@pytest.mark.parametrize("load_g, f_t, f_r, p_t, p_r, res", SEED_ROWS)
def test_allocation_reproduces_seed_table(load_g, f_t, f_r, p_t, p_r, res):
    n = UNIFORM if load_g == "uniform" else load_g
    a = SEAT.allocate(n)
    assert _seed_close(a.tuberosity_force, f_t, 1.0)
    assert _seed_close(a.rest_force, f_r, 1.0)
    assert _seed_close(a.tuberosity_pressure, p_t, res)
    assert _seed_close(a.rest_pressure, p_r, res)
    # every compartment carries the same (rest) pressure with no lateral force
    np.testing.assert_allclose(a.compartment_pressures, a.rest_pressure, rtol=1e-12)
    assert not a.clipped


def test_seed_areas_and_weight():
    assert len(P.compartment_area) == 14
    assert P.rest_area == pytest.approx(0.0650, rel=1e-12)
    assert P.tuberosity_area == 0.0128
    assert P.body_seat_weight == 550.0
    assert P.tuberosity_pressure_1g == pytest.approx(13.7e3, rel=0.01)
    # Figure 48: 8, 9, 12, 13 equal; 5, 6 equal and smaller; 7, 10, 11, 14 equal; 2, 3 equal; 1, 4 equal
    a = dict(zip(range(1, 15), P.compartment_area))
    assert a[8] == a[9] == a[12] == a[13] > a[5] == a[6]
    assert a[7] == a[10] == a[11] == a[14] and a[2] == a[3] and a[1] == a[4]


def test_uniform_row_is_the_seed_0_51_g():
    # the seed prints 0.51 g for the uniform-pressure row
    assert UNIFORM == pytest.approx(0.51, rel=0.02)
    a = SEAT.allocate(UNIFORM)
    assert a.tuberosity_pressure == pytest.approx(a.rest_pressure, rel=1e-12)


# --------------------------------------------------------------------------------------------------
# allocation invariants
# --------------------------------------------------------------------------------------------------

def test_vectorised_equals_scalar():
    n = np.array([0.2, 1.0, 1.7, 3.0])
    ny = np.array([0.0, 0.1, -0.15, 0.05])
    a = SEAT.allocate(n, ny)
    assert a.compartment_pressures.shape == (4, 14) and a.block_forces.shape == (4, 2)
    for i in range(4):
        b = SEAT.allocate(n[i], ny[i])
        np.testing.assert_allclose(a.block_forces[i], b.block_forces)
        np.testing.assert_allclose(a.compartment_pressures[i], b.compartment_pressures)
        assert a.seat_tilt[i] == pytest.approx(b.seat_tilt)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.05, 3.1), st.floats(-0.3, 0.3))
def test_force_and_moment_balance(load_g, lateral_g):
    a = SEAT.allocate(load_g, lateral_g)
    area = np.asarray(P.compartment_area)
    y = np.asarray(P.compartment_y)
    s, h, w = P.tuberosity_spacing, P.com_height, P.body_seat_weight
    rest = float(np.sum(a.compartment_pressures * area))
    assert rest == pytest.approx(float(a.rest_force), rel=1e-9, abs=1e-9)
    # left + right + rest = normal component of the seat weight (550 N when not tilted)
    total = a.left_block_force + a.right_block_force + a.rest_force
    assert total == pytest.approx(w * math.cos(a.seat_tilt), rel=1e-12)
    # moment balance of the body on the tilted seat: sum y N = W h sin(tilt)
    moment = float(np.sum(a.compartment_pressures * area * y)) + s / 2 * (a.right_block_force - a.left_block_force)
    assert moment == pytest.approx(w * h * math.sin(a.seat_tilt), abs=1e-9)
    # every constraint holds (clipped or not)
    assert a.left_block_force >= -1e-6 and a.right_block_force >= -1e-6
    assert np.all(a.compartment_pressures >= -1e-6)
    if not a.clipped:
        assert a.tuberosity_force == pytest.approx(P.tuberosity_force_1g * load_g)


def test_no_lateral_force_sums_to_seat_weight():
    n = np.linspace(0.0, RANGE.max_load_g, 50)
    a = SEAT.allocate(n)
    np.testing.assert_allclose(a.left_block_force + a.right_block_force + a.rest_force, 550.0, rtol=1e-12)
    np.testing.assert_allclose(a.left_block_force, a.right_block_force)
    np.testing.assert_allclose(a.seat_tilt, 0.0)


def test_lateral_shifts_load_to_the_left_and_tilts_left_down():
    a = SEAT.allocate(1.0, 0.1)
    # block differential = aircraft side-load shift 2 W n_y h / s scaled by F_t1 / W
    expected = 2 * P.tuberosity_force_1g * 0.1 * P.com_height / P.tuberosity_spacing
    assert a.left_block_force - a.right_block_force == pytest.approx(expected)
    assert a.left_block_force + a.right_block_force == pytest.approx(175.0)
    assert a.seat_tilt == pytest.approx(-math.atan(0.1))
    left = np.asarray(P.compartment_y) < 0
    assert np.all(a.compartment_pressures[left] > a.compartment_pressures[~left])
    # the left block is lower (z down) than the right one by s sin|tilt|
    zl, zr = a.block_positions
    assert zl - zr == pytest.approx(P.tuberosity_spacing * math.sin(-a.seat_tilt))
    # mirror symmetry
    b = SEAT.allocate(1.0, -0.1)
    np.testing.assert_allclose(b.block_forces, a.block_forces[::-1])
    assert b.seat_tilt == pytest.approx(-a.seat_tilt)


def test_seat_lowering_is_the_aircraft_cushion_deflection():
    a = SEAT.allocate(np.array([0.5, 1.0, 3.0]))
    np.testing.assert_allclose(a.seat_lowering, (np.array([0.5, 1.0, 3.0]) - 1) * 275.0 / 1.21e4)


# --------------------------------------------------------------------------------------------------
# range of operation and clipping
# --------------------------------------------------------------------------------------------------

def test_operating_range_supports_0_5_to_3_g():
    assert RANGE.max_load_g == pytest.approx(550.0 / 175.0)
    assert RANGE.upper_limit.startswith("rest force")
    assert RANGE.min_load_g == 0.0
    assert RANGE.lower_limit.startswith("block force")
    assert RANGE.cue_range_g == pytest.approx((0.517, 3.143), abs=1e-3)
    # the non-binding limits really are looser by default
    assert RANGE.bounds["piston pressure <= supply"] > RANGE.max_load_g
    assert RANGE.bounds["block stroke down"] > RANGE.max_load_g
    assert RANGE.bounds["block stroke up"] < 0.0


def test_stroke_can_bind():
    seat = SustainedForceSeat(dataclasses.replace(P, block_stroke_down=0.02))
    rng = seat.operating_range()
    assert rng.upper_limit == "block stroke down"
    assert rng.max_load_g == pytest.approx(1 + 0.02 / P.sink_per_g)


def test_out_of_range_commands_are_clipped_and_reported():
    a = SEAT.allocate(np.array([-0.5, 1.0, 4.0]))
    np.testing.assert_array_equal(a.clipped, [True, False, True])
    np.testing.assert_allclose(a.load_g, [0.0, 1.0, RANGE.max_load_g])
    np.testing.assert_allclose(a.command_load_g, [-0.5, 1.0, 4.0])
    assert a.rest_force[2] == pytest.approx(0.0, abs=1e-9)
    assert np.all(a.tuberosity_force >= 0)


def test_excess_lateral_is_scaled_to_the_limit():
    a = SEAT.allocate(1.0, 1.0)
    assert a.clipped and 0 < a.lateral_g < 1.0
    # the binding constraint here is the right block reaching zero force: n_y = n s / (2 h)
    limit = P.tuberosity_spacing / (2 * P.com_height)
    assert a.lateral_g == pytest.approx(limit, rel=1e-6)
    assert a.right_block_force == pytest.approx(0.0, abs=1e-4)


# --------------------------------------------------------------------------------------------------
# orifice flow
# --------------------------------------------------------------------------------------------------

def test_choked_flow_matches_the_0_0404_rule():
    area, p_up, temp = 1e-6, 5e5, 293.15
    mdot = orifice_mass_flow(area, p_up, 1e5, temp)
    assert mdot == pytest.approx(0.0404 * area * p_up / math.sqrt(temp), rel=2e-3)
    # choked: independent of the downstream pressure below the critical ratio
    assert orifice_mass_flow(area, p_up, 0.2e5, temp) == pytest.approx(mdot, rel=1e-12)


def test_orifice_flow_continuous_at_critical_ratio_and_zero_at_equal_pressure():
    b = (2 / 2.4) ** (1.4 / 0.4)
    lo = orifice_mass_flow(1e-6, 3e5, 3e5 * b * (1 - 1e-9))
    hi = orifice_mass_flow(1e-6, 3e5, 3e5 * b * (1 + 1e-9))
    assert hi == pytest.approx(lo, rel=1e-6)
    assert orifice_mass_flow(1e-6, 3e5, 3e5) == 0.0
    assert orifice_mass_flow(1e-6, 2e5, 3e5) == 0.0
    # unchoked flow falls monotonically as the downstream pressure rises
    pd = np.linspace(1.6e5, 2.99e5, 50)
    assert np.all(np.diff(orifice_mass_flow(1e-6, 3e5, pd)) < 0)


# --------------------------------------------------------------------------------------------------
# pneumatic dynamics
# --------------------------------------------------------------------------------------------------

def _block_tau_analytic(params):
    """tau = band V / (n R T C_d A Psi_choked(p_s)) -- choked fill from the supply at 1 g."""
    q = params
    gam = q.heat_capacity_ratio
    psi = q.supply_pressure * math.sqrt(gam / (q.gas_constant * q.temperature)
                                        * (2 / (gam + 1)) ** ((gam + 1) / (gam - 1)))
    area = q.discharge_coefficient * math.pi / 4 * q.block_fill_diameter ** 2
    return q.block_pressure_band * q.piston_volume / (
        q.polytropic_index * q.gas_constant * q.temperature * area * psi)


def test_time_constant_is_the_analytic_orifice_capacitance_value():
    tc = SEAT.time_constants(1.0)
    assert tc.fill[14] == pytest.approx(_block_tau_analytic(P), rel=1e-9)
    assert tc.fill.shape == tc.vent.shape == (len(CHAMBER_NAMES),)
    # the vent port is sized for a symmetric small-signal response at 1 g
    assert tc.vent[14] == pytest.approx(tc.fill[14], rel=0.01)
    assert SEAT.time_constant == pytest.approx(tc.fill[14], rel=0.01)


def test_the_cached_1g_figures_are_those_computed_afresh():
    seat = SustainedForceSeat(SeatParams(block_vent_diameter=P.block_vent_diameter * 1.5))
    tc = seat.time_constants(1.0)
    assert seat.time_constant == seat.time_constant == 2.0 / (1.0 / tc.fill[14] + 1.0 / tc.vent[14])
    assert seat.time_constant != SEAT.time_constant  # its own, not the first seat's
    rest = seat.rest_block_forces
    np.testing.assert_array_equal(rest, seat.allocate(1.0, 0.0).block_forces)
    assert rest.shape == (2,) and not rest.flags.writeable  # shared by every caller: not to be changed


def test_linear_system_named_signals_gain_and_pole():
    sys = SEAT.linear_system()
    assert sys.input_labels == ["load_g_command"]
    assert sys.output_labels == ["tuberosity_pressure", "tuberosity_force"]
    dc = np.asarray(sys.dcgain()).ravel()
    assert dc[0] == pytest.approx(P.tuberosity_force_1g / P.tuberosity_area)   # 13.7 kPa/g
    assert dc[1] == pytest.approx(P.tuberosity_force_1g)                         # 175 N/g
    assert np.real(sys.poles()[0]) == pytest.approx(-1 / SEAT.time_constant)


def _t63(t, y, k0):
    """Time from t[k0] to 63.2 % of the way from y[k0] to y[-1] (linear interpolation)."""
    f = (y - y[k0]) / (y[-1] - y[k0])
    level = 1 - math.exp(-1)
    i = int(np.argmax(f >= level))
    return float(np.interp(level, f[i - 1:i + 1], t[i - 1:i + 1]) - t[k0])


T_STEP = np.arange(0.0, 1.2, 1e-3)
K0 = 100


def _step(a, b, seat=SEAT):
    return seat.simulate(T_STEP, np.where(np.arange(T_STEP.size) >= K0, b, a))


@pytest.mark.parametrize("target", [1.02, 0.98])
def test_small_step_time_constant_matches_linear_model(target):
    r = _step(1.0, target)
    tau = _t63(T_STEP, r.tuberosity_pressure, K0)
    assert tau == pytest.approx(SEAT.time_constant, rel=0.05)
    # and it is first order: at 3 tau the response is 95 % there
    k3 = K0 + int(round(3 * SEAT.time_constant / 1e-3))
    frac = (r.tuberosity_pressure[k3] - r.tuberosity_pressure[K0]) / (
        r.tuberosity_pressure[-1] - r.tuberosity_pressure[K0])
    assert frac == pytest.approx(1 - math.exp(-3), abs=0.01)


def test_small_step_matches_linear_simulation():
    import control

    r = _step(1.0, 1.02)
    u = np.where(np.arange(T_STEP.size) >= K0, 0.02, 0.0)
    lin = control.forced_response(SEAT.linear_system(), T_STEP, u)
    y_lin = np.asarray(lin.outputs)[0] + P.tuberosity_pressure_1g
    # one 1 ms sample of zero-order-hold lag at most
    assert np.max(np.abs(r.tuberosity_pressure - y_lin)) < 0.02 * 0.02 * P.tuberosity_pressure_1g


def test_large_step_is_slew_limited():
    r = _step(1.0, 3.0)
    tau = _t63(T_STEP, r.tuberosity_pressure, K0)
    assert tau > 1.3 * SEAT.time_constant
    # the rise rate never exceeds the choked full-open fill rate of the pistons
    q = P
    gam = q.heat_capacity_ratio
    psi = q.supply_pressure * math.sqrt(gam / (q.gas_constant * q.temperature)
                                        * (2 / (gam + 1)) ** ((gam + 1) / (gam - 1)))
    area = q.discharge_coefficient * math.pi / 4 * q.block_fill_diameter ** 2
    slew_piston = q.polytropic_index * q.gas_constant * q.temperature * area * psi / q.piston_volume
    slew_tub = slew_piston * 2 * q.piston_area / q.tuberosity_area
    rate = np.diff(r.tuberosity_pressure) / 1e-3
    assert rate.max() <= slew_tub * 1.001
    assert rate.max() >= 0.99 * slew_tub           # and it does saturate
    assert np.all(r.valve_opening[K0 + 1:K0 + 50, 14:] == 1.0)


def test_steady_state_equals_allocate():
    t = np.arange(0.0, 4.0, 0.01)
    n = np.where(t < 0.5, 1.0, 2.5)
    ny = np.where(t < 0.5, 0.0, 0.1)
    r = SEAT.simulate(t, n, ny)
    a = SEAT.allocate(2.5, 0.1)
    np.testing.assert_allclose(r.block_forces[-1], a.block_forces, rtol=1e-4)
    np.testing.assert_allclose(r.compartment_pressures[-1], a.compartment_pressures, rtol=2e-3, atol=5.0)
    assert r.felt_load_g[-1] == pytest.approx(2.5, rel=1e-4)
    assert r.felt_lateral_g[-1] == pytest.approx(0.1, rel=1e-3)
    assert r.seat_tilt[-1] == pytest.approx(float(a.seat_tilt), rel=1e-3)
    assert r.seat_lowering[-1] == pytest.approx(float(a.seat_lowering), rel=1e-3)
    # it starts in the steady state of the first command
    np.testing.assert_allclose(r.block_forces[0], SEAT.allocate(1.0).block_forces)


@settings(max_examples=10, deadline=None)
@given(st.lists(st.floats(-1.0, 4.5), min_size=3, max_size=8), st.floats(-0.5, 0.5))
def test_pressures_stay_between_atmosphere_and_supply(levels, lateral):
    t = np.arange(0.0, 2.0, 0.01)
    n = np.repeat(levels, -(-t.size // len(levels)))[: t.size]
    r = SEAT.simulate(t, n, lateral * np.sin(3 * t))
    top = P.supply_pressure - P.atmospheric_pressure
    for p in (r.compartment_pressures, r.piston_pressures):
        assert np.all(p >= 0.0) and np.all(p <= top)
    assert np.all(r.block_forces >= 0.0)
    assert np.all(np.abs(r.valve_opening) <= 1.0)
    # clipping is flagged exactly where the reference differs from the command
    ref = r.reference
    changed = (ref.command_load_g != ref.load_g) | (ref.command_lateral_g != ref.lateral_g)
    np.testing.assert_array_equal(r.clipped, changed)
    assert np.all(r.clipped[(n < 0) | (n > RANGE.max_load_g)])


def test_simulate_shapes():
    t = np.arange(0.0, 0.5, 0.01)
    r = SEAT.simulate(t, np.ones_like(t))
    assert r.compartment_pressures.shape == (t.size, 14)
    assert r.piston_pressures.shape == r.block_forces.shape == (t.size, 2)
    assert r.tuberosity_pressure.shape == r.seat_tilt.shape == (t.size,)
    assert r.valve_opening.shape == (t.size, 16)
    np.testing.assert_allclose(r.tuberosity_pressure, P.tuberosity_pressure_1g)


# --------------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("change, name", [
    (dict(tuberosity_area=-0.01), "tuberosity_area"),
    (dict(compartment_area=(0.005,) * 13 + (-0.001,)), "compartment_area"),
    (dict(compartment_area=(0.005,) * 13), "compartment_area"),
    (dict(compartment_volume=(0.0,) + P.compartment_volume[1:]), "compartment_volume"),
    (dict(piston_volume=0.0), "piston_volume"),
    (dict(supply_pressure=9e4), "supply_pressure"),
    (dict(temperature=float("nan")), "temperature"),
    (dict(compartment_y=(0.0,) * 14), "compartment_y"),
    (dict(tuberosity_force_1g=600.0), "tuberosity_force_1g"),
    (dict(piston_volume=10**400), "piston_volume"),   # an int no float holds (OverflowError before)
])
def test_bad_params_raise_input_error_naming_the_argument(change, name):
    with pytest.raises(InputError, match=name):
        SeatParams(**change)


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        P.body_seat_weight = 600.0


@pytest.mark.parametrize("args, name", [
    ((float("nan"),), "load_g"),
    ((np.ones((3, 2)),), "load_g"),
    ((1.0, float("inf")), "lateral_g"),
    ((np.ones(3), np.ones(4)), "lateral_g"),
    (("heavy",), "load_g"),
    ((10**400,), "load_g"),   # an int no float holds (OverflowError before)
])
def test_bad_allocate_commands(args, name):
    with pytest.raises(InputError, match=name):
        SEAT.allocate(*args)


def test_bad_simulate_inputs():
    t = np.arange(0.0, 1.0, 0.01)
    with pytest.raises(InputError, match="t: expected uniform"):
        SEAT.simulate(np.r_[t, 1.5], np.ones(t.size + 1))
    with pytest.raises(InputError, match="t:"):
        SEAT.simulate(t[::-1], np.ones_like(t))
    with pytest.raises(InputError, match="command_load_g"):
        SEAT.simulate(t, np.ones(t.size - 1))
    bad = np.ones_like(t)
    bad[5] = np.nan
    with pytest.raises(InputError, match="command_load_g"):
        SEAT.simulate(t, bad)
    with pytest.raises(InputError, match="lateral_g"):
        SEAT.simulate(t, np.ones_like(t), np.ones((t.size, 2)))
    with pytest.raises(InputError, match="max_step"):
        SEAT.simulate(t, np.ones_like(t), max_step=0.0)
    # An int no float holds raised OverflowError (math.isfinite) here and in linear_system.
    with pytest.raises(InputError, match="max_step"):
        SEAT.simulate(t, np.ones_like(t), max_step=10**400)
    # 1e-300 never returned; 2e7 sub-steps take about half an hour.
    with pytest.raises(InputError, match=r"max_step: expected a finite number >= 1e-06 s, got 1e-300"):
        SEAT.simulate(t, np.ones_like(t), max_step=1e-300)
    long = np.arange(3) * 1e5
    with pytest.raises(InputError, match=r"max_step: expected at most 2e\+06 sub-steps in all, got 10000000 per sample"):
        SEAT.simulate(long, np.ones(3))
    with pytest.raises(InputError, match="load_g"):
        SEAT.linear_system(10**400)
    with pytest.raises(InputError, match="load_g"):
        SEAT.linear_system(load_g=5.0)
    with pytest.raises(InputError, match="params"):
        SustainedForceSeat(params={"body_seat_weight": 550})


def test_seat_parameters_round_trip_through_a_dict():
    # What a tune records of its seat (its JSON result) gives the same seat back.
    import json

    from cueing import toml_io

    params = SeatParams(com_height=0.3, compartment_area=tuple(0.9 * a for a in SeatParams().compartment_area))
    back = toml_io.from_dict(SeatParams, json.loads(json.dumps(toml_io.to_dict(params))))
    assert back == params and isinstance(back.compartment_area, tuple)
    with pytest.raises(InputError, match=r"compartment_area: expected an array of numbers, got \[0.1, 'x'\]"):
        toml_io.from_dict(SeatParams, {"compartment_area": [0.1, "x"]})
