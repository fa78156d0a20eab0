#!/usr/bin/env bash
# Sets up a fresh machine that has only cargo, python3 and pip: a virtualenv
# in .venv with mdgsim built from source (maturin comes from PyPI through
# pip's build isolation) and the test dependencies. Safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."

# rust-toolchain.toml pins 1.95.0; where the machine's stable toolchain is
# that release but not registered under its number, register it offline
# rather than let rustup try to download it.
if command -v rustup >/dev/null 2>&1 && ! rustup toolchain list | grep -q '^1\.95\.0'; then
  stable_dir="$(rustup toolchain list -v | awk '/^stable/ {print $NF; exit}')"
  if [ -n "$stable_dir" ] && "$stable_dir/bin/rustc" --version | grep -q '^rustc 1\.95\.0'; then
    rustup toolchain link 1.95.0 "$stable_dir"
  fi
fi

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet -e '.[test]'
export PYO3_PYTHON="$PWD/.venv/bin/python"
