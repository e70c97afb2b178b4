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


@pytest.mark.parametrize("kind,column,fn", [
    ("speed_sensor_scale", "speed", lambda v: 1.04 * v),
    ("accelerometer_bias", "acceleration", lambda a: a + 0.15),
])
def test_out_of_catalogue_causes_are_not_claimed_as_effects(tmp_path, clean_set, kind, column, fn):
    m = tmp_path / f"{kind}.csv"
    corrupt(clean_set, m, column, fn)
    out = tmp_path / "diag"
    subprocess.run([str(EXE), "diagnose", "--fmu", str(FMU), "--measurements", str(m), "--out", str(out)],
                   check=True, cwd=REPO, capture_output=True)
    d = json.loads((out / "diagnosis.json").read_text())
    assert d["verdict"] in ("none", "parameter"), d["ranking"][:2]
    # With nothing in the catalogue to blame, the corrupted signal is put down to its sensor,
    # with the scale or offset that was put into it, and no other signal is.
    warnings = json.loads((out / "diagnosis_details.json").read_text())["warnings"]
    hints = [w for w in warnings if "check its calibration" in w]
    if d["verdict"] == "none":
        assert len(hints) == 1 and hints[0].startswith(f"{column}: the measured trace is "), warnings
        gain, offset = (1.04, 0.0) if column == "speed" else (1.0, 0.15)
        words = hints[0].split()
        assert abs(float(words[5]) - gain) < 0.003 and abs(float(words[9]) - offset) < 0.03, hints[0]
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
