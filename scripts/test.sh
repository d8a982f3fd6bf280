#!/usr/bin/env bash
# The test command: installs what the tests need, checks formatting, lints
# and docs with warnings denied, builds the release profile (the only one CI
# builds), packages the FMU, and runs every test: the Rust tests of the whole
# workspace (property tests included), the Python package (built into
# target/wheels/ and installed into .venv), the Python interop tests and the
# 3-D replay page in headless Chromium.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== test.sh: %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

step "setup"
scripts/setup.sh
step "build the 3-D viewer bundle"
scripts/build-viewer.sh
step "cargo fmt --check"
cargo fmt --all -- --check
step "build (release)"
cargo build --release --workspace --all-targets
step "clippy, warnings denied"
cargo clippy --release --workspace --all-targets -- -D warnings
step "rustdoc, warnings denied"
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --workspace
step "package the FMU"
cargo xtask fmu
step "Rust tests"
cargo test --release --workspace --no-fail-fast
step "build the Python package and install it into .venv"
scripts/build-python.sh
step "Python interop tests"
.venv/bin/python -m pytest -q tests/python
(cd viewer && node --test test/)
