#!/usr/bin/env bash
# Builds the release library and writes dist/<Model>.fmu for every model.
# Usage: packaging/build.sh [OUT_DIR] [--pgo]
#
# --pgo builds a profile-guided release (about 19 % faster closed-loop runs here): an
# instrumented build runs a training workload (the benchmark's closed-loop UDDS, every shipped
# system with and without its plant's effects, the lone VehicleBody), llvm-profdata merges the
# counts, and the library and the hevfmu binary are rebuilt with them in target/pgo/. The
# numbers it computes are the same to the last bit (no floating-point rewrites: only inlining
# and code layout follow the profile). Without a usable llvm-profdata it says so and builds
# without a profile.
set -euo pipefail
cd "$(dirname "$0")/.."
out=dist
pgo=0
for a in "$@"; do
  case "$a" in
    --pgo) pgo=1 ;;
    -*) echo "build.sh: unknown option $a (usage: packaging/build.sh [OUT_DIR] [--pgo])" >&2; exit 2 ;;
    *) out="$a" ;;
  esac
done
target="${CARGO_TARGET_DIR:-target}"

package() { # BIN LIB OUT: every FMU, then every system as an .ssp
  "$1" package --lib "$2" --out "$3"
  if [ -d systems ]; then
    for d in systems/*/; do
      [ -f "$d/SystemStructure.ssd" ] || continue
      "$1" pack-ssp "$d" --fmus "$3" --out "$3/systems/$(basename "$d").ssp"
    done
  fi
}

# An llvm-profdata that reads this rustc's raw profiles: the rustup llvm-tools one if present
# (same LLVM), else the newest one installed. Older LLVMs read newer raw profiles only while the
# raw format stays; if it does not, merging fails and the build goes on without a profile.
find_profdata() {
  local host sysroot
  host=$(rustc -vV | sed -n 's/^host: //p')
  sysroot=$(rustc --print sysroot)
  if [ -x "$sysroot/lib/rustlib/$host/bin/llvm-profdata" ]; then
    echo "$sysroot/lib/rustlib/$host/bin/llvm-profdata"
    return
  fi
  local best
  best=$(ls -d /usr/lib/llvm-*/bin/llvm-profdata 2>/dev/null | sort -V | tail -1 || true)
  [ -n "$best" ] && echo "$best" && return
  command -v llvm-profdata || true
}

# The training workload: what the FMUs spend their time on in the benchmark, the studies and
# the measurement workflow.
train() { # BIN DIST WORK
  local bin="$1" d="$2" w="$3" s fx
  "$bin" bench --no-fmpy --system "$d/systems/hev12_iw.ssp" >/dev/null
  for s in "$d"/systems/*.ssp; do
    "$bin" simulate "$s" --stop 100 --quiet --out "$w/plain.csv" >/dev/null
    plant=$(basename "$s" .ssp)
    case "$plant" in bus*) model=PowerSplitBus ;; *) model=ParallelHev ;; esac
    fx=()
    for f in $("$bin" effects --fmu "$d/$model.fmu" | grep -o 'effect_[a-z_]*' | sort -u); do
      fx+=(--set "plant.$f=true")
    done
    "$bin" simulate "$s" --stop 100 --quiet --out "$w/effects.csv" "${fx[@]}" >/dev/null
  done
  local m=data/examples/vehicle_body_udds600.csv
  "$bin" compare --fmu "$d/VehicleBody.fmu" --measurements "$m" --out "$w/compare" --quiet >/dev/null
  fx=()
  for f in $("$bin" effects --fmu "$d/VehicleBody.fmu" | grep -o 'effect_[a-z_]*' | sort -u); do
    fx+=(--set "$f=true")
  done
  "$bin" compare --fmu "$d/VehicleBody.fmu" --measurements "$m" --out "$w/compare" --quiet "${fx[@]}" >/dev/null
  # The fits and tests of diagnose (its linear algebra is in the hevfmu binary).
  "$bin" diagnose --fmu "$d/VehicleBody.fmu" --measurements "$m" --out "$w/diagnose" \
    --candidates mass,driveline_losses >/dev/null
}

if [ "$pgo" = 1 ]; then
  profdata=$(find_profdata)
  if [ -z "$profdata" ]; then
    echo "build.sh: no llvm-profdata found; building without a profile" >&2
    pgo=0
  fi
fi

if [ "$pgo" = 1 ]; then
  work="$target/pgo/work"
  rm -rf "$work" && mkdir -p "$work/raw"
  rm -f "$target/pgo/use/release/hevfmu" # it exists afterwards only if this build made it
  echo "build.sh: instrumented build for the profile"
  CARGO_TARGET_DIR="$target/pgo/gen" RUSTFLAGS="-Cprofile-generate=$(realpath "$work/raw")" \
    cargo build --release --lib --bin hevfmu
  gen="$target/pgo/gen/release"
  package "$gen/hevfmu" "$gen/libhevfmu.so" "$work/dist" >/dev/null
  rm -f "$work"/raw/*.profraw # the packaging's own counts are not the workload
  echo "build.sh: training run"
  train "$gen/hevfmu" "$work/dist" "$work"
  if "$profdata" merge -o "$work/merged.profdata" "$work"/raw/*.profraw; then
    echo "build.sh: optimised build with the profile"
    CARGO_TARGET_DIR="$target/pgo/use" RUSTFLAGS="-Cprofile-use=$(realpath "$work/merged.profdata")" \
      cargo build --release --lib --bin hevfmu
    use="$target/pgo/use/release"
    package "$use/hevfmu" "$use/libhevfmu.so" "$out"
    echo "build.sh: profile-guided FMUs in $out; its hevfmu is $use/hevfmu"
    exit 0
  fi
  echo "build.sh: $profdata cannot merge this rustc's profiles; building without a profile" >&2
fi

cargo build --release --lib --bin hevfmu
package "$target/release/hevfmu" "$target/release/libhevfmu.so" "$out"
