#!/usr/bin/env bash
# Install everything the build and the tests need, on a fresh Debian machine:
# system packages with apt (bindgen's libclang for fmi-sys, fontconfig and
# freetype for the plots, a font, binutils' strip and nm for packaging and
# checking the FMU, iproute2 and util-linux's unshare for the network-namespace
# test) and the Python tools for the interop tests
# (pinned in tests/python/requirements.txt) into the local virtual
# environment .venv; Node (Debian's nodejs and npm, unless a node is on PATH)
# and Chromium for the 3-D replay page and its browser test, whose npm
# packages (viewer/package-lock.json) scripts/build-viewer.sh installs.
# Safe to run again: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(libclang-dev libfontconfig1-dev libfreetype-dev pkg-config fonts-dejavu-core binutils chromium iproute2 util-linux coreutils)
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing Debian packages: ${missing[*]}"
    sudo_cmd=""
    [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
    $sudo_cmd apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
    echo "setup: creating the Python virtual environment .venv"
    python3 -m venv .venv
fi
if ! .venv/bin/python -m pip install -q --disable-pip-version-check --only-binary=:all: -r tests/python/requirements.txt; then
    echo "setup: pip could not install tests/python/requirements.txt" >&2
    exit 1
fi
echo "setup: done"
