"""A measurement set that no code of this project made: fmpy simulates the VehicleBody FMU with
an effect switched on through its parameters, numpy adds the sensor noise and fmpy's own
`write_csv` writes the CSV (quoted names, the Boolean `held` as True / False). `hevfmu diagnose` must find the effect and its values on it as it does on `synth`'s sets
(which share the project's sensor model, driver and CSV writer with the diagnosis, and so could
hide a mistake both make)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import write_csv

from fmu_tools import DIST, REPO, target_dir

EXE = target_dir() / "release" / "hevfmu"
FMU = DIST / "VehicleBody.fmu"

# Open-loop wheel torques (time s, drive N m, brake N m), linear between the knots: launches,
# cruising, coasting, engine braking (negative drive, where a loss adds drag rather than taking
# drive away) and braking to rest.
KNOTS = [
    (0, 0, 0), (3, 0, 0), (6, 450, 0), (20, 450, 0), (24, 160, 0), (60, 160, 0), (62, 0, 0),
    (80, 0, 0), (82, 0, 500), (95, 0, 500), (100, 0, 0), (104, 600, 0), (115, 600, 0),
    (118, 250, 0), (160, 250, 0), (163, -80, 0), (185, -80, 0), (187, 0, 900), (200, 0, 900),
]
STOP_S = 200.0
TRUTH = {"driveline_loss_constant": 14.0, "driveline_loss_fraction": 0.07}
SIGMA = {"speed": 0.02, "acceleration": 0.03, "distance": 0.05, "wheel_speed": 0.05}


def make_set(path, exact=()):
    t = np.arange(0.0, STOP_S + 1e-9, 0.1)
    kt = np.array([k[0] for k in KNOTS], float)
    drive = np.interp(t, kt, [k[1] for k in KNOTS])
    brake = np.interp(t, kt, [k[2] for k in KNOTS])
    inputs = np.zeros(len(t), dtype=[("time", float), ("drive_torque", float), ("brake_torque", float)])
    inputs["time"], inputs["drive_torque"], inputs["brake_torque"] = t, drive, brake
    res = simulate_fmu(
        str(FMU), stop_time=STOP_S, output_interval=0.1, input=inputs,
        start_values={"effect_driveline_losses": True, **TRUTH},
        output=[*SIGMA, "held", *exact],
    )
    rng = np.random.default_rng(11)
    names = ["time", "drive_torque", "brake_torque", *SIGMA, "held", *exact]
    record = np.zeros(len(res), dtype=[(n, bool if n == "held" else float) for n in names])
    record["time"] = res["time"]
    record["drive_torque"] = np.interp(res["time"], t, drive)
    record["brake_torque"] = np.interp(res["time"], t, brake)
    for name, sigma in SIGMA.items():
        record[name] = res[name] + rng.normal(0.0, sigma, len(res))
    record["held"] = res["held"]
    for name in exact:
        record[name] = res[name]
    write_csv(str(path), record)


def test_an_effect_hidden_by_fmpy_is_found_with_its_values(tmp_path):
    m = tmp_path / "fmpy_made.csv"
    make_set(m)
    text = m.read_text()
    # What the test is about: fmpy's own format, quoted names and Python's Booleans.
    assert text.startswith('"time","drive_torque"') and ",True" in text and ",False" in text
    out = tmp_path / "D"
    proc = subprocess.run(
        [str(EXE), "diagnose", "--fmu", str(FMU), "--measurements", str(m), "--out", str(out), "--apply"],
        cwd=REPO, capture_output=True, text=True,
    )
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    assert d["verdict"] == "effect", proc.stdout
    top = d["ranking"][0]
    assert top["candidate"] == "driveline_losses", proc.stdout
    # The Boolean held agrees sample for sample: weighed by its quantisation (1 / sqrt 12),
    # not by a scatter of zero.
    sigmas = {s["signal"]: s["noise_sigma"] for s in
              json.loads((out / "diagnosis_details.json").read_text())["fitted_signals"]}
    assert abs(sigmas["held"] - 12 ** -0.5) < 1e-9, sigmas
    assert 0.015 < sigmas["speed"] < 0.025, sigmas
    for name, truth in TRUTH.items():
        p = top["parameters"][name]
        assert p["ci_low"] <= truth <= p["ci_high"], (name, p, truth)
    # --apply: every signal's error falls to within 1.5 times the noise the set was given.
    applied = d["apply"]
    assert applied["candidate"] == "driveline_losses"
    for s in applied["signals"]:
        if s["signal"] in SIGMA:
            assert s["rmse_after"] < 1.5 * SIGMA[s["signal"]], s
            assert s["reduction_percent"] > 70.0, s


def test_a_column_without_noise_is_named(tmp_path):
    m = tmp_path / "exact.csv"
    make_set(m, exact=("tractive_force",))
    out = tmp_path / "D"
    proc = subprocess.run(
        [str(EXE), "diagnose", "--fmu", str(FMU), "--measurements", str(m), "--out", str(out),
         "--candidates", "driveline_losses", "--no-mismatches"],
        cwd=REPO, capture_output=True, text=True,
    )
    assert proc.returncode == 0, proc.stderr
    warnings = json.loads((out / "diagnosis_details.json").read_text())["warnings"]
    named = [w for w in warnings if "no scatter from sample to sample" in w]
    assert len(named) == 1 and named[0].startswith("tractive_force shows"), warnings
