#!/usr/bin/env bash
# The main job end to end on the embedded defaults: build, package every FMU and system, run the
# demo studies, and write their reports under out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --pgo
# Profile-guided (about a fifth faster; the same numbers to the last bit); without a usable
# llvm-profdata it builds without a profile.
bash packaging/build.sh dist --pgo
target="${CARGO_TARGET_DIR:-target}"
hevfmu="$target/pgo/use/release/hevfmu"
[ -x "$hevfmu" ] || hevfmu="$target/release/hevfmu"
.venv/bin/python scripts/coast_down.py --fmu dist/VehicleBody.fmu --out out/coast_down
"$hevfmu" study parallel-hev --out out/parallel-hev --dist dist
"$hevfmu" study bus-jerk --out out/bus-jerk --dist dist
# The measurement loop on the shipped example set: compare, diagnose, apply the top candidate.
"$hevfmu" compare --fmu dist/VehicleBody.fmu --measurements data/examples/vehicle_body_udds600.csv --out out/loop/compare --quiet
"$hevfmu" diagnose --fmu dist/VehicleBody.fmu --measurements data/examples/vehicle_body_udds600.csv --out out/loop/diagnose --apply
echo "demo: VehicleBody coast-down in out/coast_down/ (coast_down.csv, coast_down.png)"
echo "demo: parallel-HEV Table 2 in out/parallel-hev/ (summary.json, <vehicle>.csv, *_activity.png, soc.png)"
echo "demo: bus jerk Tables 3-4 in out/bus-jerk/ (summary.json, bus_original.csv, bus_tcrl.csv, jerk.png)"
echo "demo: measurement loop in out/loop/ (compare/report.html, diagnose/diagnosis.json, diagnose/report.html)"
