"""VehicleBody physics through fmpy: coast-down against the closed form, hill hold on a 10 %
grade, and the energy balance drive_work = kinetic + potential + dissipated."""

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_tools import REPO

_spec = importlib.util.spec_from_file_location("coast_down", REPO / "scripts" / "coast_down.py")
coast_down = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(coast_down)

INPUT_DTYPE = [("time", float), ("drive_torque", float), ("brake_torque", float),
               ("road_grade", float)]


def phases_table(phases):
    """[(duration, drive, brake, grade), ...] -> an input table with steps between phases."""
    rows, t = [], 0.0
    for dur, drive, brake, grade in phases:
        rows.append((t, drive, brake, grade))
        t += dur
        rows.append((t, drive, brake, grade))
    return np.array(rows, dtype=INPUT_DTYPE), t


@pytest.mark.parametrize("f1", [None, 0.0], ids=["default_f1", "f1_zero"])
def test_coast_down_from_20_m_s_matches_the_closed_form(vehicle_body, f1):
    overrides = {} if f1 is None else {"rolling_f1": f1}
    p = coast_down.parameters(str(vehicle_body.path), overrides)
    res = coast_down.simulate(str(vehicle_body.path), v0=20.0, stop=60.0, step=0.01,
                              overrides=overrides)
    v_ref = coast_down.analytic_speed(p, 20.0, res["time"])
    worst = np.max(np.abs(res["speed"] - v_ref))
    assert worst < 1e-6, f"max speed deviation {worst} m/s"
    assert res["speed"][-1] > 0  # still rolling after 60 s: no stop inside the comparison
    # the resistive forces are the closed-form ones at the simulated speed
    a, b, c, m_eq = coast_down.coefficients(p)
    np.testing.assert_allclose(res["rolling_resistance_force"], a + c * res["speed"], rtol=1e-12)
    np.testing.assert_allclose(res["aero_drag_force"], b * res["speed"] ** 2, rtol=1e-12)
    # acceleration: the mean over each communication step, (v(t) - v(t - h)) / h, which is
    # the closed form's acceleration at mid-step; the instantaneous value before the first step
    inst = -(a + c * res["speed"] + b * res["speed"] ** 2) / m_eq
    assert res["acceleration"][0] == pytest.approx(inst[0], rel=1e-9)
    np.testing.assert_allclose(res["acceleration"][1:],
                               np.diff(res["speed"]) / np.diff(res["time"]), rtol=1e-9)
    v_mid = coast_down.analytic_speed(p, 20.0, res["time"][1:] - 0.005)
    np.testing.assert_allclose(res["acceleration"][1:],
                               -(a + c * v_mid + b * v_mid ** 2) / m_eq, rtol=1e-6)


def test_coast_down_stops_at_the_predicted_time_and_stays_held(vehicle_body):
    p = coast_down.parameters(str(vehicle_body.path))
    t_stop = coast_down.stop_time(p, 5.0)
    res = coast_down.simulate(str(vehicle_body.path), v0=5.0, stop=math.ceil(t_stop) + 10,
                              step=0.01)
    t, v = res["time"], res["speed"]
    stopped = np.flatnonzero(v == 0.0)
    assert stopped.size, "never stopped"
    t_first = t[stopped[0]]
    assert abs(t_first - t_stop) <= 0.011, f"stopped at {t_first} s, closed form {t_stop} s"
    after = slice(stopped[0], None)
    assert np.all(v[after] == 0.0), "started moving again"
    assert np.all(res["held"][after]), "not held at rest"
    assert np.all(res["distance"][after] == res["distance"][stopped[0]])
    assert np.all(v >= 0.0), "rolling resistance pushed the vehicle backwards"
    assert np.max(np.abs(v - coast_down.analytic_speed(p, 5.0, t))) < 1e-3


def test_hill_hold_on_a_10_percent_grade_and_roll_back(vehicle_body):
    p = coast_down.parameters(str(vehicle_body.path))
    grade = math.atan(0.10)
    m, g, r = p["mass"], p["gravity"], p["wheel_radius"]
    pull = m * g * math.sin(grade)
    static_roll = p["rolling_f0"] * m * g * math.cos(grade)
    needed = (pull - static_roll) * r
    table, stop = phases_table([(10.0, 0.0, 1.01 * needed, grade),
                                (2.0, 0.0, 0.5 * needed, grade)])
    res = simulate_fmu(str(vehicle_body.path), stop_time=stop, output_interval=0.01,
                       input=table,
                       output=["speed", "acceleration", "distance", "held", "brake_force",
                               "grade_force", "rolling_resistance_force"])
    t = res["time"]
    hold = t <= 10.0 + 1e-9
    assert np.all(res["speed"][hold] == 0.0)
    assert np.all(res["distance"][hold] == 0.0)
    assert np.all(res["acceleration"][hold] == 0.0)
    assert np.all(res["held"][hold])
    np.testing.assert_allclose(res["grade_force"][hold], pull, rtol=1e-12)
    # the brake only acts as far as needed to hold: less than requested
    np.testing.assert_allclose(res["brake_force"][hold][1:], pull - static_roll, rtol=1e-9)
    assert np.all(res["brake_force"][hold] <= 1.01 * needed / r + 1e-9)
    # too little brake: rolls back with the hand-computed acceleration
    back = t > 10.0 + 1e-9
    assert np.all(res["speed"][back] < 0.0)
    assert not np.any(res["held"][back])
    expected_a = -(pull - static_roll - 0.5 * needed / r) / (
        m + p["rotating_inertia"] / r ** 2)
    first = np.flatnonzero(back)[0]
    assert res["acceleration"][first] == pytest.approx(expected_a, rel=0.01)
    assert res["distance"][-1] < 0.0


ENERGY_SCENARIOS = {
    # drive up a hill, cruise, brake to a stop, roll down without drive, stop and hold again
    "hill_cruise_brake": [(20.0, 900.0, 0.0, 0.03), (30.0, 350.0, 0.0, 0.0),
                          (15.0, 0.0, 900.0, -0.02), (20.0, 0.0, 0.0, -0.04),
                          (20.0, 0.0, 1500.0, -0.04)],
    # released on a 10 % hill: rolls back, then the brake stops and holds it
    "roll_back": [(20.0, 0.0, 0.0, 0.1), (10.0, 0.0, 3000.0, 0.1)],
    # forwards, backwards through zero speed, forwards again, brake to a stop
    "through_zero": [(5.0, 500.0, 0.0, 0.0), (5.0, -900.0, 0.0, 0.0), (5.0, 900.0, 0.0, 0.0),
                     (5.0, -900.0, 0.0, 0.0), (10.0, 0.0, 2000.0, 0.0)],
}


@pytest.mark.parametrize("scenario", sorted(ENERGY_SCENARIOS))
def test_energy_balance_within_a_tenth_of_a_percent(vehicle_body, scenario):
    table, stop = phases_table(ENERGY_SCENARIOS[scenario])
    res = simulate_fmu(str(vehicle_body.path), stop_time=stop, output_interval=0.05,
                       input=table,
                       output=["speed", "drive_work", "kinetic_energy", "potential_energy",
                               "dissipated_energy", "held"])
    w = res["drive_work"]
    e = res["kinetic_energy"] + res["potential_energy"] + res["dissipated_energy"]
    scale = np.maximum(np.maximum(np.abs(w), res["dissipated_energy"]), 1.0)
    residual = np.abs(w - e) / scale
    meaningful = scale > 1000.0
    worst = residual[meaningful].max()
    i = int(np.argmax(np.where(meaningful, residual, 0)))
    assert worst < 1e-3, f"energy residual {worst:.2e} at t = {res['time'][i]} s"
    assert res["dissipated_energy"][-1] > 0
    if scenario != "through_zero":
        assert res["potential_energy"][-1] != 0
    assert np.all(np.diff(res["dissipated_energy"]) >= -1e-9), "dissipated energy decreased"
    assert res["speed"][-1] == 0.0 and res["held"][-1], "should end held at rest"


def test_reverse_coast_down_mirrors_the_forward_one(vehicle_body):
    fwd = coast_down.simulate(str(vehicle_body.path), v0=20.0, stop=20.0, step=0.01)
    rev = coast_down.simulate(str(vehicle_body.path), v0=-20.0, stop=20.0, step=0.01)
    assert np.array_equal(rev["speed"], -fwd["speed"])
    assert np.array_equal(rev["distance"], -fwd["distance"])
    assert np.array_equal(rev["aero_drag_force"], -fwd["aero_drag_force"])  # signed
    assert np.array_equal(rev["rolling_resistance_force"], fwd["rolling_resistance_force"])


def test_coast_down_script_writes_csv_and_png(vehicle_body, tmp_path):
    out = tmp_path / "cd"
    proc = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "coast_down.py"), "--fmu", str(vehicle_body.path),
         "--out", str(out), "--tolerance", "1e-6"],
        capture_output=True, text=True, cwd=REPO, timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "max deviation from the analytic solution" in proc.stdout
    csv_path, png_path = out / "coast_down.csv", out / "coast_down.png"
    assert png_path.stat().st_size > 10_000
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert data["time_s"][0] == 0.0 and data["time_s"][-1] == pytest.approx(60.0)
    assert data["speed_m_s"][0] == 20.0
    assert np.max(np.abs(data["speed_m_s"] - data["analytic_speed_m_s"])) < 1e-6
