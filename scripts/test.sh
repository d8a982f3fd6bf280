#!/usr/bin/env bash
# The test command: installs what the tests need, builds the release
# profile (the only one CI builds), packages the FMU, and runs every test:
# the Rust tests of the whole workspace, the Python interop tests and the
# 3-D replay page in headless Chromium.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
scripts/build-viewer.sh
cargo build --release --workspace --all-targets
cargo xtask fmu
cargo test --release --workspace --no-fail-fast
.venv/bin/python -m pytest -q tests/python
(cd viewer && node --test test/)
