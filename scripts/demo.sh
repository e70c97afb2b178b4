#!/usr/bin/env bash
# The main job end to end on the embedded defaults: build, package every FMU, and run the demo
# study through fmpy (a VehicleBody coast-down), writing its CSV and plot under out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash packaging/build.sh dist
.venv/bin/python scripts/coast_down.py --fmu dist/VehicleBody.fmu --out out/coast_down
echo "demo: results in out/coast_down/ (coast_down.csv, coast_down.png)"
