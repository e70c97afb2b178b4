"""Measurement sets whose cause is outside the effect catalogue (a wheel-speed sensor scale
error, an accelerometer bias) must not be 'explained' by a catalogue effect: diagnose says
"none" or "parameter", and compare still shows where the model fails."""

from __future__ import annotations

import csv
import json
import subprocess

import pytest

from fmu_tools import DIST, REPO, target_dir

EXE = target_dir() / "release" / "hevfmu"
FMU = DIST / "VehicleBody.fmu"


def corrupt(src, dst, column, fn):
    rows = list(csv.reader(open(src)))
    k = rows[0].index(column)
    with open(dst, "w") as f:
        f.write(",".join(rows[0]) + "\n")
        for r in rows[1:]:
            r = list(r)
            r[k] = repr(fn(float(r[k])))
            f.write(",".join(r) + "\n")


@pytest.fixture(scope="module")
def clean_set(tmp_path_factory):
    d = tmp_path_factory.mktemp("ooc")
    m = d / "clean.csv"
    subprocess.run([str(EXE), "synth", "--fmu", str(FMU), "--cycle", "udds", "--section", "0,300", "--seed", "21",
                    "--out", str(m)], check=True, cwd=REPO, capture_output=True)
    return m


CASES = [
    ("speed_sensor_scale", "speed", lambda v: 1.04 * v, (1.04, 0.0)),
    ("accelerometer_bias", "acceleration", lambda a: a + 0.15, (1.0, 0.15)),
]


def diagnose(m, out, *extra):
    subprocess.run([str(EXE), "diagnose", "--fmu", str(FMU), "--measurements", str(m), "--out", str(out), *extra],
                   check=True, cwd=REPO, capture_output=True)
    d = json.loads((out / "diagnosis.json").read_text())
    warnings = json.loads((out / "diagnosis_details.json").read_text())["warnings"]
    return d, warnings


@pytest.mark.parametrize("kind,column,fn,truth", CASES)
def test_out_of_catalogue_causes_are_not_claimed_as_effects(tmp_path, clean_set, kind, column, fn, truth):
    m = tmp_path / f"{kind}.csv"
    corrupt(clean_set, m, column, fn)
    d, _ = diagnose(m, tmp_path / "diag")
    assert d["verdict"] in ("none", "parameter"), d["ranking"][:2]
    # The corrupted signal's sensor calibration is the top candidate, its gain and offset
    # intervals cover what was put into the column.
    top = d["ranking"][0]
    assert d["verdict"] == "parameter" and top["candidate"] == f"sensor({column})", d["ranking"][:2]
    for field, value in zip(("gain", "offset"), truth):
        e = top["parameters"][f"sensor({column}).{field}"]
        assert e["ci_low"] <= value <= e["ci_high"], (field, e)
    cmp = tmp_path / "cmp"
    subprocess.run([str(EXE), "compare", "--fmu", str(FMU), "--measurements", str(m), "--out", str(cmp), "--quiet"],
                   check=True, cwd=REPO, capture_output=True)
    c = json.loads((cmp / "compare.json").read_text())
    text = json.dumps(c)
    assert "windows" in text
    signals = c.get("signals", c)
    flagged = [s for s in (signals if isinstance(signals, list) else []) if s.get("windows")]
    assert flagged, "compare shows where the model fails"
    assert (cmp / "report.html").stat().st_size > 10_000
    # The fitted calibration given back to compare as sets removes the failure.
    sets = [f"--set=sensor({column}).{f}={top['parameters'][f'sensor({column}).{f}']['value']}" for f in ("gain", "offset")]
    fixed = tmp_path / "fixed"
    subprocess.run([str(EXE), "compare", "--fmu", str(FMU), "--measurements", str(m), "--out", str(fixed), "--quiet", *sets],
                   check=True, cwd=REPO, capture_output=True)
    after = {s["name"]: s for s in json.loads((fixed / "compare.json").read_text())["signals"]}
    before = {s["name"]: s for s in signals}
    assert after[column]["metrics"]["rmse"] < 0.3 * before[column]["metrics"]["rmse"], (before[column]["metrics"], after[column]["metrics"])


@pytest.mark.parametrize("kind,column,fn,truth", CASES[1:])
def test_without_sensor_candidates_the_calibration_is_a_lead(tmp_path, clean_set, kind, column, fn, truth):
    # Sensors left out of the ranking (and a short list of physical candidates, to keep it
    # quick): nothing explains the accelerometer's bias, and the warning names the column's
    # calibration. (The speed sensor's scale is then a drag-area or wheel-radius "parameter".)
    m = tmp_path / f"{kind}.csv"
    corrupt(clean_set, m, column, fn)
    d, warnings = diagnose(m, tmp_path / "diag", "--no-sensor-candidates", "--candidates", "drag_area,driveline_losses")
    assert d["verdict"] == "none", d["ranking"][:2]
    assert not any(r["candidate"].startswith("sensor(") for r in d["ranking"])
    hints = [w for w in warnings if "check its calibration" in w]
    assert len(hints) == 1 and hints[0].startswith(f"{column}: the measured trace is "), warnings
    words = hints[0].split()
    assert abs(float(words[5]) - truth[0]) < 0.003 and abs(float(words[9]) - truth[1]) < 0.03, hints[0]


def test_a_speed_column_in_km_h_is_named_and_not_diagnosed(tmp_path, clean_set):
    # A unit slip is no sensor calibration and no physics: compare names it in compare.json
    # and diagnose stops on it with a message naming the file, the column and the unit.
    m = tmp_path / "kmh.csv"
    corrupt(clean_set, m, "speed", lambda v: 3.6 * v)
    cmp = tmp_path / "cmp"
    subprocess.run([str(EXE), "compare", "--fmu", str(FMU), "--measurements", str(m), "--out", str(cmp), "--quiet"],
                   check=True, cwd=REPO, capture_output=True)
    c = json.loads((cmp / "compare.json").read_text())
    assert len(c["unit_slips"]) == 1 and c["unit_slips"][0].startswith("speed:"), c["unit_slips"]
    assert "looks logged in km/h" in c["unit_slips"][0]
    r = subprocess.run([str(EXE), "diagnose", "--fmu", str(FMU), "--measurements", str(m), "--out", str(tmp_path / "d")],
                       cwd=REPO, capture_output=True, text=True)
    assert r.returncode != 0
    assert "kmh.csv" in r.stderr and "km/h" in r.stderr, r.stderr
    assert not (tmp_path / "d" / "diagnosis.json").exists()


def test_a_time_column_in_ms_and_a_torque_in_kn_m_are_named(tmp_path, clean_set):
    # A time in ms is refused before the run (it would span a thousand times the record),
    # naming the file and the unit; --ignore-unit-slips goes on. A drive torque in kN.m is told
    # by rerunning the plant with it read so: a unit slip in compare.json, and diagnose stops.
    ms = tmp_path / "ms.csv"
    corrupt(clean_set, ms, "time", lambda t: 1000.0 * t)
    r = subprocess.run([str(EXE), "compare", "--fmu", str(FMU), "--measurements", str(ms), "--out",
                        str(tmp_path / "c_ms"), "--quiet"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode != 0
    assert "ms.csv: the time column looks logged in ms" in r.stderr, r.stderr
    assert not (tmp_path / "c_ms" / "compare.json").exists()
    knm = tmp_path / "knm.csv"
    corrupt(clean_set, knm, "drive_torque", lambda x: 1e-3 * x)
    cmp = tmp_path / "c_knm"
    subprocess.run([str(EXE), "compare", "--fmu", str(FMU), "--measurements", str(knm), "--out", str(cmp), "--quiet"],
                   check=True, cwd=REPO, capture_output=True)
    c = json.loads((cmp / "compare.json").read_text())
    assert any("input column 'drive_torque' looks logged in kN.m" in w for w in c["unit_slips"]), c["unit_slips"]
    r = subprocess.run([str(EXE), "diagnose", "--fmu", str(FMU), "--measurements", str(knm), "--out",
                        str(tmp_path / "d")], cwd=REPO, capture_output=True, text=True)
    assert r.returncode != 0
    assert "knm.csv" in r.stderr and "kN.m" in r.stderr, r.stderr
