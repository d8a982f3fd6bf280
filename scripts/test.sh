#!/usr/bin/env bash
# The test command: installs what the tests need, builds the release
# profile (the only one CI builds), packages the FMU, and runs every test:
# the Rust tests of the whole workspace and the Python interop tests.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
cargo build --release --workspace --all-targets
cargo xtask fmu
cargo test --release --workspace --no-fail-fast
.venv/bin/python -m pytest -q tests/python
