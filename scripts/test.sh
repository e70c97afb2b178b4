#!/usr/bin/env bash
# Runs every test: formatting, lints, Rust unit and integration tests, packaging, pytest+fmpy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo fmt --all -- --check
cargo clippy --all-targets -- -D warnings
# The integration tests host the cdylib of their own build as an FMU binary.
cargo build --lib
# The measurement-workflow tests run hundreds of simulations each: in a debug build they take
# a quarter of an hour, in release about three minutes. They run in release after packaging
# (which builds the release library); every other target, and any new test file, in debug.
# runner_profile runs whole systems three times (in debug 100 s, mostly zipping debug FMUs).
heavy="diagnose diagnose_sweep diagnose_system runner_profile"
light=()
for f in tests/*.rs; do
  n=$(basename "$f" .rs)
  case " $heavy " in *" $n "*) ;; *) light+=(--test "$n") ;; esac
done
cargo test --lib --bins --examples --benches "${light[@]}"
bash packaging/build.sh dist
cargo test --release $(for n in $heavy; do printf -- '--test %s ' "$n"; done)
.venv/bin/python -m pytest -q tests/python
