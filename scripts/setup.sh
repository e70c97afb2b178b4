#!/usr/bin/env bash
# Installs what building and testing need, on a fresh machine, without questions:
# libclang (bindgen in fmi-sys), a Python venv with fmpy, and the cargo dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."

have_libclang() {
  ldconfig -p 2>/dev/null | grep -q 'libclang[-.0-9]*\.so' && return 0
  ls /usr/lib/llvm-*/lib/libclang*.so* >/dev/null 2>&1
}

apt_install() {
  export DEBIAN_FRONTEND=noninteractive
  local SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq "$@" >/dev/null
}

if ! have_libclang; then
  echo "setup: installing libclang-dev (needed by bindgen for the FMI 2.0 headers)"
  apt_install libclang-dev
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
