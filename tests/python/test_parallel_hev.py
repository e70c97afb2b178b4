"""ParallelHev through fmpy: every configuration replays the UDDS actuator commands recorded
from the closed-loop hev12_iw system (open loop) with finite, physical outputs, and halving the
internal step changes the fuel used by less than 0.1 %."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_tools import DIST, REPO, target_dir

PLANT = DIST / "ParallelHev.fmu"
SYSTEM = DIST / "systems" / "hev12_iw.ssp"
INPUTS = ["throttle", "gear_request", "motor_torque_request", "brake_torque_request", "engine_on"]


@pytest.fixture(scope="module")
def recorded_inputs(tmp_path_factory):
    assert PLANT.exists() and SYSTEM.exists(), "run packaging/build.sh first"
    out = tmp_path_factory.mktemp("rec") / "hev12_iw.csv"
    exe = target_dir() / "release" / "hevfmu"
    subprocess.run([str(exe), "simulate", str(SYSTEM), "-o", str(out), "--quiet"], check=True, cwd=REPO)
    header = out.read_text().splitlines()[0].split(",")
    raw = np.loadtxt(out, delimiter=",", skiprows=1)
    data = {name: raw[:, i] for i, name in enumerate(header)}
    dtype = [("time", float), ("throttle", float), ("gear_request", np.int32),
             ("motor_torque_request", float), ("brake_torque_request", float), ("engine_on", np.bool_), ("road_grade", float)]
    table = np.zeros(raw.shape[0], dtype=dtype)
    table["time"] = data["time"]
    for name in INPUTS:
        table[name] = data["pms." + name]
    return table


def replay(inputs, start_values, output_interval=1.0):
    return simulate_fmu(str(PLANT), stop_time=1369.0, step_size=0.01, output_interval=output_interval,
                        start_values=start_values, input=inputs,
                        output=["vehicle_speed", "distance", "fuel_used", "battery_soc", "engine_speed", "gear", "energy_residual", "total_losses"])


@pytest.mark.parametrize("configuration,variant,mass", [(0, 12, 980.0), (1, 5, 1130.0), (1, 12, 1130.0), (2, 5, 1130.0), (2, 12, 1130.0)])
def test_udds_replay_is_finite_and_physical(recorded_inputs, configuration, variant, mass):
    r = replay(recorded_inputs, {"configuration": configuration, "motor_variant": variant, "mass": mass})
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name].astype(float))), name
    # Open loop, a regenerative torque command held at rest can reverse the car slowly; that is
    # physics, not a fault. Only absurd speeds are.
    assert np.all(np.abs(r["vehicle_speed"]) < 40)
    assert np.all(np.diff(r["fuel_used"]) >= -1e-9), "fuel used never decreases"
    assert np.all((r["battery_soc"] >= 0) & (r["battery_soc"] <= 1))
    assert np.all((r["gear"] >= 0) & (r["gear"] <= 5))
    assert r["distance"][-1] > 2000, "the replayed commands move the car"
    assert r["engine_speed"].max() < 700
    assert abs(r["energy_residual"][-1]) < 0.005 * r["total_losses"][-1]
    if configuration == 0:
        assert r["battery_soc"][-1] == pytest.approx(1.0), "no motors, no battery use"


def test_halving_the_internal_step_changes_udds_fuel_by_less_than_a_tenth_of_a_percent(recorded_inputs):
    a = replay(recorded_inputs, {"configuration": 2, "motor_variant": 12, "internal_step": 0.001}, 100.0)
    b = replay(recorded_inputs, {"configuration": 2, "motor_variant": 12, "internal_step": 0.0005}, 100.0)
    fa, fb = a["fuel_used"][-1], b["fuel_used"][-1]
    assert fa > 50
    assert abs(fa - fb) / fa < 1e-3, (fa, fb)
