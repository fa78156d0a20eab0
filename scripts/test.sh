#!/usr/bin/env bash
# The whole test suite from a fresh machine: setup, formatting, lints, the
# Rust tests of every crate, then pytest (which also runs stubtest).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh

cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace
MPLBACKEND=Agg .venv/bin/python -m pytest
