#!/usr/bin/env bash
# Build the Python package (python/: the PyO3 extension over the Rust core)
# into target/wheels/ with maturin (from .venv, installed by scripts/setup.sh),
# in the release profile and target directory the rest of the workspace
# uses, and install it into .venv. Run after scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
rm -f target/wheels/spherebot-*.whl
.venv/bin/maturin build --release --quiet -m python/Cargo.toml --out target/wheels
wheel=$(ls target/wheels/spherebot-*.whl)
.venv/bin/python -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$wheel"
echo "build-python: installed $wheel ($(du -k "$wheel" | cut -f1) kB) into .venv"
