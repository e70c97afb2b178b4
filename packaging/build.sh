#!/usr/bin/env bash
# Builds the release library and writes dist/<Model>.fmu for every model.
# Usage: packaging/build.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-dist}"
cargo build --release --lib --bin hevfmu
target="${CARGO_TARGET_DIR:-target}"
"$target/release/hevfmu" package --lib "$target/release/libhevfmu.so" --out "$out"
# Systems: systems/<name>/SystemStructure.ssd -> $out/systems/<name>.ssp
if [ -d systems ]; then
  for d in systems/*/; do
    [ -f "$d/SystemStructure.ssd" ] || continue
    name=$(basename "$d")
    "$target/release/hevfmu" pack-ssp "$d" --fmus "$out" --out "$out/systems/$name.ssp"
  done
fi
