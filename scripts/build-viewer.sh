#!/usr/bin/env bash
# Build the 3-D replay page's script: install the pinned npm packages of
# viewer/ (three.js, esbuild, playwright-core; exact versions from
# viewer/package-lock.json) and bundle + minify the page script with the parts
# of three.js it uses into target/viewer/viewer.js (not in git). `spherebot
# view` and `--view` embed that file. Needs Node (scripts/setup.sh installs
# Debian's nodejs and npm).
set -euo pipefail
cd "$(dirname "$0")/../viewer"
if [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
    npm ci --no-audit --no-fund --loglevel=error
fi
node build.mjs "${1:-../target/viewer/viewer.js}"
