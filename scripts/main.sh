#!/usr/bin/env bash
# The main job: build, package the FMU, and run paper-fig3 through it with
# the project's own FMI 2.0 master, writing CSV and a plot; also the same
# scenario with the plant library directly, for comparison.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
cargo build --release --workspace
cargo xtask fmu
mkdir -p out
target/release/spherebot cosim --fmu target/fmu/SphericalRobot.fmu --scenario paper-fig3 \
    --out out/fig3-fmu.csv --plot out/fig3-fmu.png
target/release/spherebot simulate --scenario paper-fig3 --out out/fig3.csv --plot out/fig3.png
echo "main: wrote target/fmu/SphericalRobot.fmu, out/fig3-fmu.csv, out/fig3-fmu.png, out/fig3.csv, out/fig3.png"
