"""The co-simulation runner (`hevfmu simulate`) on FMUs it did not build (pythonfmu), against
fmpy.ssp.simulate_ssp in Jacobi mode, on the shipped systems, and on broken input."""

from __future__ import annotations

import subprocess
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_tools import DIST, REPO, target_dir

EXE = target_dir() / "release" / "hevfmu"

GAIN_PY = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real

    class Gain(Fmi2Slave):
        author = "hevfmu tests"
        description = "y = k u"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.k = 2.0
            self.u = 0.0
            self.y = 0.0
            self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability="tunable"))
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            self.y = self.k * self.u
            return True
''')

SSD = '''<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="mixed">
  <ssd:System name="mixed">
    <ssd:ParameterBindings><ssd:ParameterBinding source="resources/parameters.ssv"/></ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="body" source="resources/VehicleBody.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="{target}" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="speed" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="gain" source="resources/Gain.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="body" startConnector="speed" endElement="gain" endConnector="u"/>
      <ssd:Connection startElement="gain" startConnector="y" endElement="body" endConnector="{target}"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="20"/>
</ssd:SystemStructureDescription>
'''

SSV = '''<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p">
  <ssv:Parameters>
    <ssv:Parameter name="body.initial_speed"><ssv:Real value="20"/></ssv:Parameter>
    <ssv:Parameter name="gain.k"><ssv:Real value="{k}"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
'''


@pytest.fixture(scope="module")
def gain_fmu(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("pythonfmu")
    (d / "Gain.py").write_text(GAIN_PY)
    subprocess.run([str(Path(__import__("sys").executable).parent / "pythonfmu"), "build", "-f", "Gain.py", "-d", str(d)],
                   cwd=d, check=True, capture_output=True)
    return d / "Gain.fmu"


def make_ssp(path: Path, gain: Path, target="brake_torque", k=30.0) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", SSD.format(target=target))
        z.writestr("resources/parameters.ssv", SSV.format(k=k))
        z.write(DIST / "VehicleBody.fmu", "resources/VehicleBody.fmu")
        z.write(gain, "resources/Gain.fmu")
    return path


def run(*args, check=True):
    return subprocess.run([str(EXE), "simulate", *map(str, args), "--quiet"], cwd=REPO, capture_output=True,
                          text=True, check=check)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    raw = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: raw[:, i] for i, name in enumerate(header)}


def fmpy_ssp(ssp: Path, stop: float, step: float):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv
    ps = read_ssv(str(ssp), resource="resources/parameters.ssv")
    return simulate_ssp(str(ssp), stop_time=stop, step_size=step, parameter_set=ps)


def assert_same(ours: dict, theirs, columns):
    # fmpy labels each row with the time at the start of the step that produced it.
    # fmpy accumulates t += h and may take one step more; compare the common part.
    n = min(len(theirs), len(ours["time"]) - 1)
    assert n > 10
    for c in columns:
        a = ours[c][1:n + 1]
        b = np.asarray(theirs[c][:n], dtype=float)
        # Relative to the magnitude, with values below 1 compared absolutely.
        rel = np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0))
        assert rel < 1e-9, (c, rel)


def test_runner_hosts_a_pythonfmu_fmu_and_matches_fmpy_in_jacobi_mode(tmp_path, gain_fmu):
    ssp = make_ssp(tmp_path / "mixed.ssp", gain_fmu)
    out = tmp_path / "r.csv"
    run(ssp, "-o", out, "--jacobi", "--step", "0.1")
    ours = read_csv(out)
    assert ours["time"][-1] == pytest.approx(20.0)
    theirs = fmpy_ssp(ssp, 20.0, 0.1)
    assert_same(ours, theirs, ["body.speed", "gain.y"])
    # The brake (y = k v) slows the car: the loop really is closed.
    assert ours["body.speed"][-1] < 5.0
    # Gauss-Seidel differs from Jacobi but stays close.
    run(ssp, "-o", tmp_path / "gs.csv", "--step", "0.1")
    gs = read_csv(tmp_path / "gs.csv")
    assert not np.array_equal(gs["body.speed"], ours["body.speed"])
    assert abs(gs["body.speed"][-1] - ours["body.speed"][-1]) < 0.5


def compare_rmse(ssp: Path, csv: Path, out: Path, *extra) -> float:
    import json
    subprocess.run([str(EXE), "compare", "--system", str(ssp), "--measurements", str(csv), "--out", str(out),
                    "--quiet", *extra], cwd=REPO, capture_output=True, text=True, check=True)
    report = json.loads((out / "compare.json").read_text())
    (signal,) = [s for s in report["signals"] if s["name"] == "body.speed"]
    return signal["metrics"]["rmse"]


def test_compare_jacobi_reproduces_a_record_that_fmpy_ssp_made(tmp_path, gain_fmu):
    # A record of the closed loop made by fmpy.ssp (the Jacobi master), relabelled with each
    # step's end time (fmpy labels a step's results with its start) and given the initial state.
    ssp = make_ssp(tmp_path / "mixed.ssp", gain_fmu)
    theirs = fmpy_ssp(ssp, 20.0, 0.1)
    record = tmp_path / "record.csv"
    rows = ["time,body.speed", "0,20"] + [f"{float(t) + 0.1},{float(v)}"
                                          for t, v in zip(theirs["time"], theirs["body.speed"])]
    record.write_text("\n".join(rows) + "\n")
    jacobi = compare_rmse(ssp, record, tmp_path / "jacobi", "--jacobi")
    gauss_seidel = compare_rmse(ssp, record, tmp_path / "gs")
    assert jacobi < 1e-9, jacobi
    # The default master is another co-simulation of the same loop: close, but not the record.
    assert 1e-3 < gauss_seidel < 0.5, gauss_seidel
    report = __import__("json").loads((tmp_path / "jacobi" / "compare.json").read_text())
    assert report["master"]["algorithm"] == "jacobi"
    assert "Jacobi master" in (tmp_path / "jacobi" / "report.html").read_text()


def test_shipped_hybrid_system_matches_fmpy_in_jacobi_mode(tmp_path):
    ssp = DIST / "systems" / "hev12_iw.ssp"
    out = tmp_path / "hev.csv"
    run(ssp, "-o", out, "--jacobi", "--stop", "60")
    ours = read_csv(out)
    theirs = fmpy_ssp(ssp, 60.0, 0.01)
    cols = [c for c in ours if c != "time" and c in theirs.dtype.names]
    assert "plant.vehicle_speed" in cols and "pms.throttle" in cols
    assert_same(ours, theirs, cols)
    assert ours["plant.vehicle_speed"].max() > 5.0, "the driver follows the cycle"
    # fmpy's rows as a record (every 10th, as a 10 Hz log): compare names the clock offset
    # from the driver's cycle speed, and --time-shift takes it out.
    names = ["plant.vehicle_speed", "plant.engine_speed", "driver.cycle_speed"]
    record = tmp_path / "fmpy_record.csv"
    rows = [",".join(["time", *names])] + [",".join(str(float(r[n])) for n in ["time", *names])
                                           for r in theirs[::10]]
    record.write_text("\n".join(rows) + "\n")
    args = ["compare", "--system", str(ssp), "--measurements", str(record), "--step", "0.01", "--jacobi",
            "--quiet"]
    as_labelled = subprocess.run([str(EXE), *args, "--out", str(tmp_path / "c1")], cwd=REPO,
                                 capture_output=True, text=True, check=True)
    assert "driver.cycle_speed depends on time alone, yet it leads the model" in as_labelled.stderr
    assert "pass --time-shift 0.01 " in as_labelled.stderr
    moved = subprocess.run([str(EXE), *args, "--time-shift", "0.01", "--out", str(tmp_path / "c2")],
                           cwd=REPO, capture_output=True, text=True, check=True)
    assert "depends on time alone" not in moved.stderr
    import json
    rmse = {d: {s["name"]: s["metrics"]["rmse"] for s in
                json.loads((tmp_path / d / "compare.json").read_text())["signals"]} for d in ("c1", "c2")}
    assert rmse["c2"]["driver.cycle_speed"] < 1e-9 < rmse["c1"]["driver.cycle_speed"]
    assert rmse["c2"]["plant.engine_speed"] < 0.5 * rmse["c1"]["plant.engine_speed"], rmse
    assert rmse["c2"]["plant.vehicle_speed"] < 0.01 * rmse["c1"]["plant.vehicle_speed"], rmse


def test_a_clock_signal_is_compared_not_fitted(tmp_path):
    # fmpy.ssp runs hev12_iw with the engine lag switched on through its parameter set; the
    # record keeps fmpy's labels (a step early) and the driver's exact cycle speed. Fitted,
    # that column's residual (the clock's, the same for every candidate) drowned the lag: the
    # verdict was "none". It is compared, not fitted, and the lag is found.
    import copy
    import json
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv
    ssp = DIST / "systems" / "hev12_iw.ssp"
    ps = read_ssv(str(ssp), resource="resources/parameters.ssv")
    real = next(p for p in ps.parameters if p.type == "Real")
    lag, flag = copy.copy(real), copy.copy(real)
    lag.name, lag.value = "plant.engine_lag_time_constant", 0.25
    flag.name, flag.type, flag.value = "plant.effect_engine_lag", "Boolean", True
    ps.parameters += [lag, flag]
    r = simulate_ssp(str(ssp), stop_time=60.0, step_size=0.01, parameter_set=ps)[::10]
    rng = np.random.default_rng(11)
    noisy = {"plant.vehicle_speed": 0.05, "plant.engine_speed": 1.0}
    names = [*noisy, "driver.cycle_speed"]
    rows = ["time," + ",".join(names)]
    for row in r:
        cells = [float(row[n]) + (rng.normal(0.0, noisy[n]) if n in noisy else 0.0) for n in names]
        rows.append(",".join(str(x) for x in [float(row["time"]), *cells]))
    record = tmp_path / "record.csv"
    record.write_text("\n".join(rows) + "\n")
    out = tmp_path / "d"
    done = subprocess.run([str(EXE), "diagnose", "--system", str(ssp), "--measurements", str(record), "--out",
                           str(out), "--step", "0.01", "--jacobi", "--candidates", "plant.engine_lag",
                           "--no-mismatches", "--no-sensor-candidates", "--quiet"], cwd=REPO,
                          capture_output=True, text=True, check=True)
    assert "driver.cycle_speed depends on time alone, which no candidate changes" in done.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    assert d["verdict"] == "effect", d["ranking"][:1]
    assert d["ranking"][0]["candidate"] == "plant.engine_lag"
    tau = d["ranking"][0]["parameters"]["plant.engine_lag_time_constant"]
    assert 0.15 < tau["value"] < 0.35, tau


def test_failure_half_way_keeps_results_and_names_fmu_time_and_status(tmp_path, gain_fmu):
    # y = k v fed to the drive torque with an absurd gain overflows to inf: the body refuses it.
    ssp = make_ssp(tmp_path / "bad.ssp", gain_fmu, target="drive_torque", k=1e308)
    out = tmp_path / "bad.csv"
    r = run(ssp, "-o", out, "--step", "0.1", check=False)
    assert r.returncode != 0
    assert "body" in r.stderr and "t = " in r.stderr and "fmi2Error" in r.stderr, r.stderr
    rows = out.read_text().splitlines()
    assert rows[0].startswith("time,") and len(rows) >= 2, "what was computed is kept"


def test_broken_and_hostile_archives_give_clear_errors(tmp_path):
    junk = tmp_path / "junk.ssp"
    junk.write_bytes(b"PK\x03\x04 not really a zip")
    r = run(junk, "-o", tmp_path / "x.csv", check=False)
    assert r.returncode != 0 and "junk.ssp" in r.stderr and "zip" in r.stderr
    evil = tmp_path / "evil.ssp"
    with zipfile.ZipFile(evil, "w") as z:
        z.writestr("SystemStructure.ssd", "<x/>")
        z.writestr("../../escaped.txt", "boom")
    r = run(evil, "-o", tmp_path / "y.csv", check=False)
    assert r.returncode != 0 and "escape" in r.stderr
    assert not (tmp_path.parent / "escaped.txt").exists()
    nossd = tmp_path / "nossd.ssp"
    with zipfile.ZipFile(nossd, "w") as z:
        z.writestr("readme.txt", "no system here")
    r = run(nossd, "-o", tmp_path / "z.csv", check=False)
    assert r.returncode != 0 and "SystemStructure.ssd" in r.stderr


@pytest.mark.parametrize("name", ["conventional", "hev5_dif", "hev12_dif", "hev5_iw", "hev12_iw", "bus_original", "bus_tcrl"])
def test_every_shipped_system_loads_and_runs_in_fmpy(name, tmp_path):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd
    ssp = DIST / "systems" / f"{name}.ssp"
    ssd = read_ssd(str(ssp))  # validates against the SSP 1.0 schema
    assert len(ssd.system.elements) == 3
    # fmpy.ssp applies no parameter set of its own and cannot set String parameters: run it on
    # the FMUs' start values for a few seconds.
    r = simulate_ssp(str(ssp), stop_time=2.0, step_size=0.01)
    assert len(r) >= 199
    ours = tmp_path / "r.csv"
    run(ssp, "-o", ours, "--stop", "2")
    assert read_csv(ours)["time"][-1] == pytest.approx(2.0)
