"""Motors, gearboxes and loads (book 9.1), against the book's numbers and
against derivations made here independently of app/engine/motor.py and app/engine/drive.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from app.engine.drive import Drive, effective_pulley, load_figures, matched_pulley, ratio_table
from app.engine.errors import ModelError
from app.engine.motor import Motor, lift_power
from tests.helpers import assert_close

RPM = 2 * math.pi / 60


def consistent_motor(voltage=24.0, rpm=6000.0, resistance=2.0, inertia=1e-5) -> Motor:
    """A datasheet whose k_V and k_T agree: stall torque V² / (R ω0)."""
    w0 = rpm * RPM
    return Motor.create(voltage=voltage, stall_torque=voltage**2 / (resistance * w0),
                        no_load_rpm=rpm, resistance=resistance, rotor_inertia=inertia)


EXAMPLE = dict(voltage=24, stall_torque=0.5, no_load_rpm=6000, resistance=2, rotor_inertia=1e-5)


def test_lifting_a_75_kg_passenger_at_one_metre_a_second_needs_735_75_watts():
    assert lift_power(75, 1.0) == pytest.approx(735.75, abs=1e-9)
    # "so provision must be made for 1.5 kilowatts per passenger" at 50% efficiency
    motor = Motor.create(**EXAMPLE, efficiency=0.5)
    assert motor.supply_power(lift_power(75, 1.0)) == pytest.approx(1471.5)


def test_a_one_watt_motor_lifts_one_kilogram_at_about_ten_centimetres_a_second():
    assert 1.0 / lift_power(1.0, 1.0) == pytest.approx(0.1, rel=0.02)


def test_constants_from_the_datasheet():
    m = Motor.create(**EXAMPLE)
    # k_V = V 60 / (2 pi rpm), k_T = stall torque R / V, as printed in 9.1.1
    assert m.k_v == pytest.approx(24 * 60 / (2 * math.pi * 6000))
    assert m.k_t == pytest.approx(0.5 * 2 / 24)
    assert m.stall_current == pytest.approx(12.0)
    assert m.no_load_speed == pytest.approx(200 * math.pi)
    assert m.time_constant == pytest.approx(1e-5 * 2 / (m.k_v * m.k_t))
    assert m.warnings == ()  # 8% apart: within the 10% allowed


def test_a_datasheet_whose_constants_differ_by_more_than_ten_percent_is_warned():
    m = Motor.create(voltage=24, stall_torque=0.7, no_load_rpm=6000, resistance=2)
    assert m.k_mismatch > 0.1
    assert len(m.warnings) == 1 and "k_V" in m.warnings[0] and "k_T" in m.warnings[0]


def test_torque_speed_line_and_power_balance():
    m = Motor.create(**EXAMPLE)
    w = np.linspace(0, m.no_load_speed, 101)
    assert_close(m.torque([0.0, m.no_load_speed]), [0.5, 0.0], atol=1e-12)
    assert_close(m.torque(w), 0.5 * (1 - w / m.no_load_speed), atol=1e-12)
    i = (24 - m.k_v * w) / 2
    assert_close(m.current(w), i, atol=1e-12)
    assert_close(m.heat(w), i**2 * 2, atol=1e-9)
    assert_close(m.power(w), m.k_t * w * (24 - m.k_v * w) / 2, atol=1e-9)
    # Supply power = heat + generated power k_V ω i (9.1.1), whatever the datasheet says.
    assert_close(24 * i, m.heat(w) + m.k_v * w * i, atol=1e-9)


def test_maximum_power_is_at_half_the_no_load_speed_and_equals_the_heat_there():
    m = consistent_motor()
    best = minimize_scalar(lambda w: -float(m.power(w)), bounds=(0, m.no_load_speed),
                           method="bounded", options={"xatol": 1e-9})
    assert best.x == pytest.approx(m.no_load_speed / 2, rel=1e-6)
    assert m.speed_at_max_power == pytest.approx(m.no_load_speed / 2)
    assert m.max_power == pytest.approx(-best.fun, rel=1e-9)
    assert float(m.heat(m.speed_at_max_power)) == pytest.approx(m.max_power, rel=1e-12)
    assert float(m.power([0.0, m.no_load_speed]).max()) == pytest.approx(0.0, abs=1e-12)


def test_the_unloaded_motor_reaches_63_percent_of_its_speed_in_one_time_constant():
    m = consistent_motor()
    k_t, k_v = m.stall_torque * m.resistance / m.voltage, m.voltage / m.no_load_speed
    sol = solve_ivp(lambda t, w: k_t * (m.voltage - k_v * w) / (m.resistance * m.rotor_inertia),
                    (0, m.time_constant), [0.0], rtol=1e-10, atol=1e-12)
    assert sol.y[0, -1] / m.no_load_speed == pytest.approx(1 - math.exp(-1), rel=1e-6)


def test_the_matched_pulley_gives_the_greatest_peak_acceleration():
    m, M = Motor.create(**EXAMPLE), 5.0
    k = m.k_t

    def accel(r):  # the book: r (k V / R) / (I + M r²)
        return r * (k * 24 / 2) / (1e-5 + M * r**2)

    best = minimize_scalar(lambda r: -accel(r), bounds=(1e-6, 0.1), method="bounded",
                           options={"xatol": 1e-12})
    assert matched_pulley(m, M) == pytest.approx(best.x, rel=1e-5)
    assert M * matched_pulley(m, M) ** 2 == pytest.approx(1e-5)
    r = np.geomspace(1e-4, 1e-2, 9)
    assert_close(load_figures(m, r, M)["max_acceleration"], accel(r), atol=1e-9)


def test_doubling_the_ratio_costs_20_percent_and_3_7_times_halves_the_acceleration():
    table = ratio_table(Motor.create(**EXAMPLE), 5.0, factors=[1.0, 2.0, 3.7, 2 + math.sqrt(3)])
    rel = table["relative_acceleration"]
    assert rel[0] == pytest.approx(1.0)
    assert rel[1] == pytest.approx(0.8)  # "reduced from its optimum by only 20%"
    assert rel[2] == pytest.approx(0.5, abs=0.005)  # "multiplied by 3.7 before ... halved"
    assert rel[3] == pytest.approx(0.5)
    # "this will reduce the top speed by the same factor of 3.7"
    assert table["top_speed"][0] / table["top_speed"][2] == pytest.approx(3.7)


def test_doubling_the_ratio_halves_the_standing_torque_and_quarters_its_heat():
    table = ratio_table(Motor.create(**EXAMPLE), 2.0, standing=2.0 * 9.81, factors=[1.0, 2.0])
    assert table["standing_torque"][1] == pytest.approx(table["standing_torque"][0] / 2)
    assert table["holding_heat"][1] == pytest.approx(table["holding_heat"][0] / 4)


@settings(max_examples=60, deadline=None)
@given(
    volts=st.floats(3, 100), rpm=st.floats(500, 20000), ohm=st.floats(0.1, 20),
    inertia=st.floats(1e-7, 1e-3), mass=st.floats(0.01, 100), n=st.floats(0.1, 20),
)
def test_peak_acceleration_against_the_ratio_follows_2n_over_1_plus_n_squared(
    volts, rpm, ohm, inertia, mass, n
):
    m = consistent_motor(volts, rpm, ohm, inertia)
    rel = ratio_table(m, mass, factors=[n])["relative_acceleration"][0]
    assert rel == pytest.approx(2 * n / (1 + n * n), rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    stall=st.floats(0.05, 5), inertia=st.floats(1e-6, 1e-3), mass=st.floats(0.1, 50),
    force_share=st.floats(0, 0.9), eff=st.floats(0.2, 1.0), r=st.floats(1e-4, 1e-2),
)
def test_top_speed_balances_the_standing_torque_and_holding_heat_is_i_squared_r(
    stall, inertia, mass, force_share, eff, r
):
    m = Motor.create(voltage=24, stall_torque=stall, no_load_rpm=3000, resistance=1.5,
                     rotor_inertia=inertia)
    force = force_share * stall * eff / r  # a force the motor can hold
    f = load_figures(m, r, mass, standing=force, efficiency=eff)
    motor_torque = float(m.torque(float(f["top_speed"]) / r))
    assert motor_torque == pytest.approx(force * r / eff, rel=1e-9, abs=1e-12)
    i = force * r / eff / m.k_t
    assert float(f["holding_heat"]) == pytest.approx(i * i * 1.5, rel=1e-9, abs=1e-15)
    # the book: holding takes the power of that torque at the no-load speed
    assert float(f["holding_supply_power"]) == pytest.approx(force * r / eff * m.no_load_speed)
    # net torque accelerates motor and reflected load together
    a = float(f["max_acceleration"])
    assert (inertia + mass * r * r / eff) * a / r == pytest.approx(stall - force * r / eff)


DRIVE = {"motor": {"voltage": 24, "stall_torque": 0.5, "no_load_rpm": 6000, "resistance": 2,
                   "rotor_inertia": 1e-5},
         "ratio": 10, "mechanism": "screw", "lead": 0.005, "efficiency": 0.4, "load": 20,
         "standing": 50}


def test_effective_pulley_of_each_mechanism():
    base = {"motor": DRIVE["motor"], "ratio": 4, "load": 1}
    assert Drive.from_dict({**base, "mechanism": "gear"}).pulley == pytest.approx(0.25)
    assert Drive.from_dict({**base, "mechanism": "pulley", "radius": 0.03}).pulley == (
        pytest.approx(0.0075))
    assert Drive.from_dict({**base, "mechanism": "rack", "radius": 0.02}).pulley == (
        pytest.approx(0.005))
    # a 5 mm lead: 5 mm per screw turn, 4 motor turns per screw turn
    screw = Drive.from_dict({**base, "mechanism": "screw", "lead": 0.005})
    assert screw.pulley * 2 * math.pi * 4 == pytest.approx(0.005)


def test_effective_pulley_names_the_missing_length():
    with pytest.raises(ModelError, match="screw drive needs its lead"):
        effective_pulley("screw", 4, 0.03, None)
    with pytest.raises(ModelError, match="rack drive needs its radius"):
        effective_pulley("rack", 4, None, 0.005)


@settings(max_examples=40, deadline=None)
@given(fraction=st.floats(0.05, 0.95), ratio=st.floats(2, 200), load=st.floats(0.01, 50),
       standing=st.floats(0, 0.5))
def test_drive_limits_hold_all_the_way_to_the_planned_top_speed(fraction, ratio, load, standing):
    d = Drive.from_dict({"motor": DRIVE["motor"], "ratio": ratio, "mechanism": "pulley",
                         "radius": 0.02, "load": load, "standing": standing,
                         "speed_fraction": fraction})
    r = 0.02 / ratio
    top = r * d.motor.no_load_speed * (1 - standing * r / 0.5)
    assert d.speed_limit == pytest.approx(fraction * top)
    # At every speed up to the limit the motor has the torque for the acceleration limit.
    v = np.linspace(0, d.speed_limit, 50)
    available = 0.5 * (1 - v / r / d.motor.no_load_speed) - standing * r
    needed = (1e-5 + load * r * r) * d.acceleration_limit / r
    assert np.all(available >= needed * (1 - 1e-9))


def test_drive_round_trips_and_names_its_faults():
    d = Drive.from_dict(DRIVE, "limb 'z': drive")
    assert Drive.from_dict(d.to_dict()) == d
    assert d.matched_ratio == pytest.approx(10 * d.pulley / math.sqrt(0.4 * 1e-5 / 20))


@pytest.mark.parametrize(
    "change, words",
    [
        ({"mechanism": "belt"}, "unknown mechanism 'belt'"),
        ({"lead": None, "radius": 0.1}, "screw mechanism has no radius"),
        ({"efficiency": 1.5}, "efficiency must be below 1"),
        ({"ratio": 0}, "ratio must be more than zero"),
        ({"load": -1}, "load must be zero or more"),
        ({"standing": 1e5}, "at or above its stall torque"),
        ({"wheels": 4}, "unknown field 'wheels'"),
        ({"motor": {"voltage": 24}}, "motor has no stall_torque"),
        ({"motor": {**DRIVE["motor"], "resistance": "two"}}, "resistance must be a number"),
        ({"motor": {**DRIVE["motor"], "no_load_rpm": math.inf}}, "no_load_rpm is not a finite"),
    ],
)
def test_bad_drives_are_refused_with_the_field_named(change, words):
    data = {k: v for k, v in {**DRIVE, **change}.items() if v is not None}
    with pytest.raises(ModelError, match="limb 'z': drive") as e:
        Drive.from_dict(data, "limb 'z': drive")
    assert words in str(e.value)
