#!/usr/bin/env python3
"""Coast-down demo: a VehicleBody FMU rolls out from 20 m/s on a flat road with no drive and no
brake, simulated through fmpy. Writes the trajectory as CSV and a plot (speed against the
closed-form solution, and the resistive forces), and prints the largest speed deviation.

    python scripts/coast_down.py --fmu dist/VehicleBody.fmu --out out/coast_down

The closed form: with no drive, brake or grade the speed obeys
    m_eq dv/dt = -(A + C v + B v^2),  A = f0 m g,  C = f0 f1 m g,  B = rho CdA / 2,
    m_eq = m + J_rot / r^2,
so, for 4AB > C^2 (any realistic vehicle), with k = sqrt(4AB - C^2) / (2B),
    v(t) = k tan(phi0 - B k t / m_eq) - C / (2B),   phi0 = atan((v0 + C/(2B)) / k),
until v reaches 0 at t_stop = (phi0 - atan(C / (2 B k))) m_eq / (B k); the vehicle then stays
at rest (rolling resistance holds it on a flat road).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

PARAMS = ("mass", "wheel_radius", "rotating_inertia", "drag_area", "air_density",
          "rolling_f0", "rolling_f1", "gravity")
FORCES = ("rolling_resistance_force", "aero_drag_force")


def parameters(fmu: str, overrides: dict[str, float] | None = None) -> dict[str, float]:
    """Start values of the VehicleBody parameters from the FMU's modelDescription."""
    from fmpy import read_model_description

    md = read_model_description(fmu)
    p = {v.name: float(v.start) for v in md.modelVariables if v.name in PARAMS}
    missing = set(PARAMS) - set(p)
    if missing:
        raise SystemExit(f"{fmu} is not a VehicleBody FMU (no {sorted(missing)})")
    p.update(overrides or {})
    return p


def coefficients(p: dict[str, float]) -> tuple[float, float, float, float]:
    """(A, B, C, m_eq) of m_eq dv/dt = -(A + C v + B v^2)."""
    w = p["mass"] * p["gravity"]
    a = p["rolling_f0"] * w
    c = p["rolling_f0"] * p["rolling_f1"] * w
    b = 0.5 * p["air_density"] * p["drag_area"]
    m_eq = p["mass"] + p["rotating_inertia"] / p["wheel_radius"] ** 2
    return a, b, c, m_eq


def stop_time(p: dict[str, float], v0: float) -> float:
    a, b, c, m_eq = coefficients(p)
    k = math.sqrt(4 * a * b - c * c) / (2 * b)
    phi0 = math.atan((v0 + c / (2 * b)) / k)
    return (phi0 - math.atan(c / (2 * b * k))) * m_eq / (b * k)


def analytic_speed(p: dict[str, float], v0: float, t) -> np.ndarray:
    """Closed-form coast-down speed at times t (array), 0 after the stop."""
    a, b, c, m_eq = coefficients(p)
    if b <= 0 or 4 * a * b <= c * c:
        raise ValueError("the closed form needs drag > 0 and 4AB > C^2")
    k = math.sqrt(4 * a * b - c * c) / (2 * b)
    phi0 = math.atan((v0 + c / (2 * b)) / k)
    t = np.asarray(t, dtype=float)
    t_stop = stop_time(p, v0)
    v = k * np.tan(phi0 - b * k * np.minimum(t, t_stop) / m_eq) - c / (2 * b)
    return np.where(t >= t_stop, 0.0, np.maximum(v, 0.0))


def simulate(fmu: str, v0: float = 20.0, stop: float = 60.0, step: float = 0.01,
             overrides: dict[str, float] | None = None):
    """Run the coast-down through fmpy with an all-zero input table."""
    from fmpy import simulate_fmu

    table = np.array(
        [(0.0, 0.0, 0.0, 0.0), (stop, 0.0, 0.0, 0.0)],
        dtype=[("time", float), ("drive_torque", float), ("brake_torque", float),
               ("road_grade", float)],
    )
    start_values = {"initial_speed": v0, **(overrides or {})}
    return simulate_fmu(
        fmu, stop_time=stop, output_interval=step, input=table, start_values=start_values,
        output=["speed", "acceleration", "distance", *FORCES, "held"],
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", default="dist/VehicleBody.fmu")
    ap.add_argument("--out", default="out/coast_down")
    ap.add_argument("--v0", type=float, default=20.0, help="initial speed [m/s]")
    ap.add_argument("--stop", type=float, default=60.0, help="stop time [s]")
    ap.add_argument("--step", type=float, default=0.01, help="communication step [s]")
    ap.add_argument("--tolerance", type=float, default=None,
                    help="exit with status 1 if the max deviation exceeds this [m/s]")
    args = ap.parse_args(argv)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    p = parameters(args.fmu)
    res = simulate(args.fmu, args.v0, args.stop, args.step)
    t = res["time"]
    v_ref = analytic_speed(p, args.v0, t)
    dev = np.abs(res["speed"] - v_ref)
    worst = float(dev.max())
    t_worst = float(t[int(dev.argmax())])

    csv_path = out / "coast_down.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "speed_m_s", "analytic_speed_m_s", "acceleration_m_s2",
                    "distance_m", "rolling_resistance_force_N", "aero_drag_force_N", "held"])
        for i in range(len(t)):
            w.writerow([repr(float(t[i])), repr(float(res["speed"][i])), repr(float(v_ref[i])),
                        repr(float(res["acceleration"][i])), repr(float(res["distance"][i])),
                        repr(float(res["rolling_resistance_force"][i])),
                        repr(float(res["aero_drag_force"][i])), int(bool(res["held"][i]))])

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5))
    ax1.plot(t, res["speed"], label="FMU (fmpy)", lw=2)
    ax1.plot(t, v_ref, "--", label="closed form", lw=1.2, color="k")
    ax1.set_ylabel("speed [m/s]")
    ax1.set_title(f"VehicleBody coast-down from {args.v0:g} m/s (max deviation {worst:.2e} m/s)")
    ax1.legend()
    ax1.grid(True, alpha=0.3)
    ax2.plot(t, res["rolling_resistance_force"], label="rolling resistance")
    ax2.plot(t, res["aero_drag_force"], label="aerodynamic drag")
    ax2.plot(t, res["rolling_resistance_force"] + res["aero_drag_force"], label="total", lw=2)
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("resistive force [N]")
    ax2.legend()
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    png_path = out / "coast_down.png"
    fig.savefig(png_path, dpi=110)
    plt.close(fig)

    print(f"wrote {csv_path} and {png_path}")
    print(f"final speed {float(res['speed'][-1]):.6f} m/s after {float(t[-1]):g} s, "
          f"distance {float(res['distance'][-1]):.3f} m")
    print(f"max deviation from the analytic solution: {worst:.3e} m/s at t = {t_worst:g} s")
    if args.tolerance is not None and worst > args.tolerance:
        print(f"deviation exceeds the tolerance {args.tolerance:g} m/s", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
