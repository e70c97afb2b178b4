"""The two papers' studies end to end through the `hevfmu study` command on the packaged
systems: the summaries have the fields the README promises, and the figures that the study
claims (TCRL keeps every peak under the threshold without changing the drive; the bus's
strategy sustains its charge) hold on the computed traces, not on typed-in numbers."""

from __future__ import annotations

import csv
import json
import subprocess

import pytest

from fmu_tools import DIST, target_dir

EXE = target_dir() / "release" / "hevfmu"


def _study(name: str, out) -> object:
    if not EXE.exists():
        pytest.fail(f"{EXE} is missing: scripts/test.sh builds it before pytest")
    proc = subprocess.run(
        [str(EXE), "study", name, "--out", str(out), "--dist", str(DIST), "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "summary.json").read_text())


def _soc(path) -> list[float]:
    with open(path, newline="") as f:
        return [float(r["plant.battery_soc"]) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def bus(tmp_path_factory):
    out = tmp_path_factory.mktemp("bus-jerk")
    return out, _study("bus-jerk", out)


def test_bus_jerk_summary_lists_the_peaks_with_their_source_and_transition(bus):
    out, s = bus
    assert s["peaks"], "the original strategy has jerk peaks on a city cycle"
    for p in s["peaks"]:
        assert {"time_s", "jerk_before", "jerk_after", "source", "transition"} <= p.keys()
        assert abs(p["jerk_before"]) > s["threshold_m_s3"]
        assert p["source"] in ("MG1", "MG2", "engine")
        assert " -> " in p["transition"]
    for f in ("bus_original.csv", "bus_tcrl.csv", "jerk.png"):
        assert (out / f).stat().st_size > 0


def test_tcrl_keeps_every_peak_under_the_threshold_and_the_drive_unchanged(bus):
    _, s = bus
    assert s["peaks_after_above_threshold"] == 0
    assert all(abs(p["jerk_after"]) < s["threshold_m_s3"] for p in s["peaks"])
    assert s["max_abs_jerk_after"] < s["threshold_m_s3"] < s["max_abs_jerk_before"]
    assert s["speed_rms_diff_mps"] < 0.05
    assert abs(s["distance_after_m"] - s["distance_before_m"]) < 0.01 * s["distance_before_m"]


def test_the_bus_strategy_sustains_its_charge_and_would_not_without_the_soc_feedback(
    bus, tmp_path
):
    out, s = bus
    for f in ("bus_original.csv", "bus_tcrl.csv"):
        soc = _soc(out / f)
        assert soc[0] == pytest.approx(s["soc_start"])
        # Within a few per cent of the start over the whole 864 s, not only at the end.
        assert max(abs(x - soc[0]) for x in soc) < 0.06, f
    assert abs(s["soc_end_before"] - s["soc_start"]) < 0.06
    assert abs(s["soc_end_after"] - s["soc_start"]) < 0.06
    # The same system at a fixed EVT-E engine torque charges on every EVT-E stretch: the
    # feedback is what holds the charge.
    csv_path = tmp_path / "fixed.csv"
    proc = subprocess.run(
        [
            str(EXE),
            "simulate",
            str(DIST / "systems" / "bus_tcrl.ssp"),
            "--quiet",
            "--set",
            "ctl.evte_soc_gain=0",
            "-o",
            str(csv_path),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    fixed = _soc(csv_path)
    assert fixed[-1] - fixed[0] > 0.15


def test_parallel_hev_summary_has_the_five_vehicles_next_to_the_paper(tmp_path):
    s = _study("parallel-hev", tmp_path)
    names = [r["vehicle"] for r in s]
    assert names == ["conventional", "hev5_dif", "hev12_dif", "hev5_iw", "hev12_iw"]
    for r in s:
        assert {"distance_km", "fuel_ml", "km_per_l", "final_soc"} <= r.keys()
        # UDDS is 11.99 km; the driver follows it.
        assert r["distance_km"] == pytest.approx(11.99, rel=0.02)
        assert r["km_per_l"] == pytest.approx(r["distance_km"] / (r["fuel_ml"] / 1000.0))
        assert r["paper_fuel_ml"] > 0
    conv = s[0]
    # Every hybrid uses less fuel than the conventional car, as in the paper's Table 2.
    assert all(r["fuel_ml"] < conv["fuel_ml"] for r in s[1:])
