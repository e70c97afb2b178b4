#!/usr/bin/env bash
# Installs what building and testing need, on a fresh machine, without questions:
# libclang (bindgen in fmi-sys), a Python venv with fmpy, and the cargo dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."

# libclang itself (libclang.so, libclang-14.so.1, ...), not its siblings such as libclang-cpp.so.14,
# which some images carry without libclang and which bindgen rejects.
have_libclang() {
  ldconfig -p 2>/dev/null | grep -Eq '[[:space:]]libclang(-[0-9.]+)?\.so' && return 0
  compgen -G '/usr/lib/llvm-*/lib/libclang.so*' >/dev/null ||
    compgen -G '/usr/lib/llvm-*/lib/libclang-[0-9]*.so*' >/dev/null
}

apt_install() {
  export DEBIAN_FRONTEND=noninteractive
  local SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  # Wait for a dpkg lock held by another apt (a second setup, unattended upgrades at boot)
  # instead of failing at once.
  local wait=(-o DPkg::Lock::Timeout=600)
  $SUDO apt-get "${wait[@]}" update -qq
  $SUDO apt-get "${wait[@]}" install -y -qq "$@" >/dev/null
}

if ! have_libclang; then
  echo "setup: installing libclang-dev (needed by bindgen for the FMI 2.0 headers)"
  apt_install libclang-dev
fi

# --pgo (scripts/demo.sh): an llvm-profdata new enough for this rustc's raw profiles, for the
# profile-guided build (packaging/build.sh --pgo); Debian 12's newest is llvm-19. Without one
# the build goes on without a profile.
if [ "${1:-}" = "--pgo" ] && ! compgen -G '/usr/lib/llvm-19/bin/llvm-profdata' >/dev/null &&
  ! compgen -G '/usr/lib/llvm-2[0-9]/bin/llvm-profdata' >/dev/null &&
  ! compgen -G "$(rustc --print sysroot)/lib/rustlib/*/bin/llvm-profdata" >/dev/null; then
  echo "setup: installing llvm-19 (llvm-profdata for the profile-guided build)"
  apt_install llvm-19 || echo "setup: llvm-19 not available; the build will go without a profile"
fi

if ! command -v chromium >/dev/null 2>&1; then
  echo "setup: installing chromium (the HTML reports are checked in a real browser)"
  apt_install chromium
fi

if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import fmpy, pytest, numpy, matplotlib, pythonfmu" 2>/dev/null; then
  echo "setup: creating the Python venv .venv with fmpy"
  python3 -m venv .venv
  .venv/bin/pip install -q --disable-pip-version-check -r requirements.txt
fi

cargo fetch -q
