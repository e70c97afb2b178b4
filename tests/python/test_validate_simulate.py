"""Every dist/*.fmu is a valid FMI 2.0 CS FMU and simulates through fmpy with an input table."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from fmu_tools import real_outputs


def test_validate_fmu_reports_no_problems(fmu):
    problems = validate_fmu(str(fmu.path))
    assert problems == [], f"{fmu.name}: validate_fmu found problems:\n" + "\n".join(problems)


def test_model_description_is_co_simulation_only(fmu):
    assert fmu.md.fmiVersion == "2.0"
    assert fmu.md.coSimulation is not None
    assert fmu.md.modelExchange is None
    assert fmu.path.stem == fmu.md.modelName
    assert (fmu.unzipdir / "binaries" / "linux64" / f"{fmu.md.coSimulation.modelIdentifier}.so").is_file()
    assert (fmu.unzipdir / "resources" / "manifest.json").is_file()


def _step_amplitude(v):
    lo = None if v.min is None else float(v.min)
    hi = None if v.max is None else float(v.max)
    start = float(v.start) if v.start is not None else 0.0
    if lo is not None and hi is not None:
        return start, 0.25 * (hi - lo) if start + 0.25 * (hi - lo) <= hi else -0.25 * (hi - lo)
    if lo is not None:
        return max(start, lo), 10.0
    if hi is not None:
        return min(start, hi), -10.0
    return start, 10.0


def input_table(md, stop):
    """Real inputs: start value, then a step of a quarter of their range (or 10 units) at 1/3 of
    the run, a ramp back to the start over the last third."""
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    t = [0.0, stop / 3, stop / 3, 2 * stop / 3, stop]
    dtype = [("time", np.float64)] + [(v.name, np.float64) for v in inputs]
    rows = []
    for i, ti in enumerate(t):
        row = [ti]
        for v in inputs:
            base, amp = _step_amplitude(v)
            row.append(base if i < 2 or i == 4 else base + amp)
        rows.append(tuple(row))
    return np.array(rows, dtype=dtype), inputs


def test_simulate_with_input_table(fmu):
    de = fmu.md.defaultExperiment
    stop = min(float(de.stopTime) if de and de.stopTime else 10.0, 10.0)
    step = float(de.stepSize) if de and de.stepSize else 0.01
    table, inputs = input_table(fmu.md, stop)
    res = simulate_fmu(
        str(fmu.path), stop_time=stop, output_interval=step, input=table, validate=True
    )
    assert res["time"][0] == 0.0
    assert math.isclose(res["time"][-1], stop, rel_tol=1e-9)
    assert np.all(np.diff(res["time"]) > 0)
    assert len(res) == pytest.approx(stop / step + 1, abs=1)
    outs = real_outputs(fmu.md)
    assert outs, f"{fmu.name} has no Real outputs"
    for v in outs:
        assert np.all(np.isfinite(res[v.name])), f"{fmu.name}.{v.name} is not finite"
    # The inputs reach the FMU: fmpy sets input(t) before fmi2DoStep(t, h) and records after
    # it, so the value read back at t + h is the table interpolated at t.
    recorded = simulate_fmu(
        str(fmu.path), stop_time=stop, output_interval=step, input=table,
        output=[v.name for v in inputs],
    )
    t = recorded["time"][1:]
    for v in inputs:
        expected = np.interp(t - step, table["time"], table[v.name])
        far = np.abs(t - step - stop / 3) > 1.5 * step  # either side of the jump
        assert np.allclose(recorded[v.name][1:][far], expected[far], atol=1e-9), v.name
