#!/usr/bin/env bash
# Runs every test: formatting, lints, Rust unit and integration tests, packaging, pytest+fmpy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo fmt --all -- --check
cargo clippy --all-targets -- -D warnings
# The integration tests host the debug cdylib as an FMU binary.
cargo build --lib
cargo test --all-targets
bash packaging/build.sh dist
.venv/bin/python -m pytest -q tests/python
