"""PowerSplitBus effect catalogue through fmpy: the controller commands of 120 s of the closed-loop
bus_tcrl system replayed open loop with each catalogue effect switched away from its nominal
setting (and with all of them on) give finite outputs, a mechanical ledger that closes, and a
change in at least one of the effect's declared signals."""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_tools import DIST, REPO, target_dir

PLANT = DIST / "PowerSplitBus.fmu"
SYSTEM = DIST / "systems" / "bus_tcrl.ssp"
INPUTS = ["fuel_rate_command", "mg1_load", "mg2_load", "brake_pressure", "road_grade"]
STOP = 120.0
GRADE_TABLE = "0:0,150:0.01,400:0.01,500:-0.01"


def catalogue():
    with zipfile.ZipFile(PLANT) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    starts = {}
    for v in root.iter("ScalarVariable"):
        b = v.find("Boolean")
        if b is not None:
            starts[v.get("name")] = b.get("start") == "true"
    effects = {e.get("name"): (e.get("flag"), e.get("signals").split()) for e in root.iter("Effect")}
    presets = {p.get("name"): p.get("effects").split() for p in root.iter("Preset")}
    return effects, presets, starts


@pytest.fixture(scope="module")
def recorded_inputs(tmp_path_factory):
    assert PLANT.exists() and SYSTEM.exists(), "run packaging/build.sh first"
    out = tmp_path_factory.mktemp("rec") / "bus_tcrl.csv"
    exe = target_dir() / "release" / "hevfmu"
    cmd = [str(exe), "simulate", str(SYSTEM), "-o", str(out), "--quiet", "--stop", str(STOP)]
    for name in INPUTS:
        cmd += ["--output", "plant." + name]
    subprocess.run(cmd, check=True, cwd=REPO)
    header = out.read_text().splitlines()[0].split(",")
    raw = np.loadtxt(out, delimiter=",", skiprows=1)
    table = np.zeros(raw.shape[0], dtype=[("time", float)] + [(n, float) for n in INPUTS])
    table["time"] = raw[:, header.index("time")]
    for name in INPUTS:
        table[name] = raw[:, header.index("plant." + name)]
    return table


def replay(inputs, start_values):
    return simulate_fmu(str(PLANT), stop_time=STOP, step_size=0.01, output_interval=0.1,
                        start_values={"grade_table": GRADE_TABLE, **start_values}, input=inputs)


@pytest.fixture(scope="module")
def nominal(recorded_inputs):
    return replay(recorded_inputs, {})


def check_physical(r):
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name].astype(float))), name
    # Open loop: an uphill grade or extra losses slow the bus (no driver makes up for them), so
    # this only checks that it moves (the nominal replay covers about 750 m, with the grade table about 220 m).
    assert r["distance"][-1] > 100, "the replayed commands move the bus"
    # The ledger books every source and sink (the carrier hold's stops of the engine too):
    # what is left is quadrature error.
    assert abs(r["energy_residual"][-1]) < 1e-5 * r["engine_work"][-1] + 5.0


def test_nominal_replay_is_physical(nominal):
    check_physical(nominal)


@pytest.mark.parametrize("effect", sorted(catalogue()[0]))
def test_each_effect_moves_its_signals(recorded_inputs, nominal, effect):
    effects, _, starts = catalogue()
    flag, signals = effects[effect]
    r = replay(recorded_inputs, {flag: not starts[flag]})
    check_physical(r)
    moved = {s: float(np.max(np.abs(r[s].astype(float) - nominal[s].astype(float)))) for s in signals}
    assert any(d > 1e-6 * (1.0 + np.max(np.abs(nominal[s].astype(float)))) for s, d in moved.items()), moved


def test_all_effects_together(recorded_inputs):
    effects, presets, _ = catalogue()
    assert sorted(presets["all"]) == sorted(effects)
    assert presets["rigid_minimal"] == []
    r = replay(recorded_inputs, {effects[e][0]: True for e in presets["all"]})
    check_physical(r)
