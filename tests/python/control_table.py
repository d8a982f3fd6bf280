#!/usr/bin/env python3
"""The waypoint controller's figures for every waypoint set and
every way of reaching the plant: `spherebot control` in-process, through the
FMU (--fmu) and over a served plant (iceoryx2, Zenoh), and the Python
examples (Zenoh; ROS 2, square only). Each run's CSV is judged here: arrival
times (the true position within 0.2 m of each waypoint, in order), the
largest |tau_drive| and |tau_steer|, the smallest contact_fz and the largest
friction ratio sqrt(fx² + fy²)/fz over the rows (one per 10 ms control
instant). Prints a Markdown table.

    cargo build --release -p spherebot-cli && cargo xtask fmu
    .venv/bin/python tests/python/control_table.py
"""

import csv
import math
import os
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
BIN = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "spherebot"
FMU = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "fmu" / "SphericalRobot.fmu"
EX = ROOT / "examples" / "python"
SETS = [("square", "3,0 3,3 0,3 0,0", 90), ("figure-eight", "2,2 4,0 2,-2 0,0 -2,2 -4,0 -2,-2 0,0", 180),
        ("behind", "-3,0", 60)]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def figures(path, wps):
    rows = list(csv.DictReader(open(path)))
    arr = []
    td = ts = ratio = 0.0
    fz = math.inf
    for r in rows:
        g = {k: float(v) for k, v in r.items()}
        while len(arr) < len(wps) and math.hypot(g["x"] - wps[len(arr)][0], g["y"] - wps[len(arr)][1]) <= 0.2:
            arr.append(g["t"])
        td, ts = max(td, abs(g["tau_drive"])), max(ts, abs(g["tau_steer"]))
        if "contact_fz" in g:
            fz = min(fz, g["contact_fz"])
            ratio = max(ratio, math.hypot(g["contact_fx"], g["contact_fy"]) / g["contact_fz"])
    return arr, td, ts, fz, ratio


def serve(args):
    p = subprocess.Popen([str(BIN), "serve", *args, "-q"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert p.stdout.readline().startswith("serving")
    return p


def main():
    tmp = Path(tempfile.mkdtemp(prefix="control-table-"))
    pid = os.getpid()
    port = free_port()
    iox = ["--transport", "iceoryx2", "--robot", f"tab{pid}", "--iox-prefix", f"sbtab{pid}_"]
    zen = ["--transport", "zenoh", "--robot", f"tab{pid}", "--endpoint", f"tcp/127.0.0.1:{port}"]
    plants = [serve(iox), serve(zen)]
    accesses = [("in-process", []), ("FMU", ["--fmu", str(FMU)]), ("iceoryx2", iox), ("Zenoh", zen)]
    out = []
    try:
        for name, spec, bound in SETS:
            wps = [tuple(map(float, p.split(","))) for p in spec.split()]
            for access, args in accesses:
                csv_path = tmp / f"{name}-{access}.csv"
                subprocess.run([str(BIN), "control", "--waypoints", spec, "--timeout", str(bound), "-q", "--out",
                                str(csv_path), *args], check=True, timeout=600)
                out.append((name, f"`spherebot control` {access}", figures(csv_path, wps)))
                same = csv_path.read_bytes() == (tmp / f"{name}-in-process.csv").read_bytes()
                print(f"{name}, {access}: CSV {'byte-identical to' if same else 'DIFFERS from'} the in-process one",
                      file=sys.stderr)
            if name == "square":
                csv_path = tmp / "square-python.csv"
                subprocess.run([sys.executable, str(EX / "zenoh_waypoints.py"), "--robot", f"tab{pid}", "--endpoint",
                                f"tcp/127.0.0.1:{port}", "--waypoints", spec, "--out", str(csv_path)], check=True,
                               timeout=600, stderr=subprocess.DEVNULL)
                out.append((name, "Python example, Zenoh", figures(csv_path, wps)))
        rport = free_port()
        csv_path = tmp / "square-ros2.csv"
        ctl = subprocess.Popen([sys.executable, str(EX / "ros2_waypoints.py"), "--robot", f"tabros{pid}", "--listen",
                                "--endpoint", f"tcp/127.0.0.1:{rport}", "--step", "0.01", "--out", str(csv_path)],
                               stderr=subprocess.DEVNULL)
        node = subprocess.Popen([str(BIN), "serve", "--transport", "ros2", "--robot", f"tabros{pid}", "--endpoint",
                                 f"tcp/127.0.0.1:{rport}", "--scenario", "steer-from-rest", "--step", "0.01", "-q"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        plants.append(node)
        assert ctl.wait(timeout=600) == 0
        square = [tuple(map(float, p.split(","))) for p in SETS[0][1].split()]
        out.append(("square", "Python example, ROS 2", figures(csv_path, square)))
    finally:
        for p in plants:
            p.terminate()
            p.wait(timeout=20)
    print("| set | plant access | arrival times (s) | max \\|tau_drive\\| (N·m) | max \\|tau_steer\\| (N·m) "
          "| min contact_fz (N) | max friction ratio |")
    print("|---|---|---|---|---|---|---|")
    for name, access, (arr, td, ts, fz, ratio) in out:
        fzs = "—" if fz == math.inf else f"{fz:.2f}"
        rs = "—" if fz == math.inf else f"{ratio:.4f}"
        print(f"| {name} | {access} | {', '.join(f'{t:.2f}' for t in arr)} | {td:.3f} | {ts:.3f} | {fzs} | {rs} |")


if __name__ == "__main__":
    main()
