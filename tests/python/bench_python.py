#!/usr/bin/env python3
"""The Python package's figures, each beside its baseline measured in the
same run (interleaved rounds, the best of each), as a ratio:

1. ``Plant.step`` from Python (1 ms RK4) against the same steps in Rust;
2. ``Fleet.step`` of 1000 robots (RK4 lanes) against the Rust ``LaneFleet``;
3. the native vector environment's ``step`` (1000 envs) against the raw
   ``Fleet.step`` it makes (dopri5, 0.01 s);
4. paper-fig3 (100 s) through ``spherebot.simulate`` against the in-process
   time ``spherebot simulate`` prints.

    scripts/build-python.sh
    .venv/bin/python tests/python/bench_python.py [--rounds 7]
"""

import argparse
import re
import subprocess
import time
from pathlib import Path

import gymnasium
import numpy as np

import spherebot
import spherebot.gym  # noqa: F401
from spherebot import _native

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "spherebot"


def best(f, rounds):
    return min(f() for _ in range(rounds))


def plant_step(n=20000):
    p = spherebot.Plant("paper-fig3", integrator="rk4")
    step = p.step
    t0 = time.perf_counter()
    for _ in range(n):
        step(1e-3, 1.0, 0.0)
    return (time.perf_counter() - t0) / n


def rust_plant_step(n=20000):
    return _native._bench_plant_steps(n, 1e-3, "rk4") / n


def fleet_step(robots=1000, steps=100, threads=0):
    f = spherebot.Fleet(robots, "paper-fig3", threads=threads)
    u = np.ones((robots, 2))
    t0 = time.perf_counter()
    for _ in range(steps):
        f.step(1e-3, u)
    return (time.perf_counter() - t0) / steps


def rust_fleet_step(robots=1000, steps=100, threads=0):
    return _native._bench_fleet_steps(robots, steps, 1e-3, "rk4", threads) / steps


def vector_env_step(n=1000, steps=50):
    env = gymnasium.make_vec("spherebot/Waypoints-v0", num_envs=n, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    a = np.full((n, 2), 0.5, dtype=np.float32)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(a)
    return (time.perf_counter() - t0) / steps


def raw_fleet_dopri5_step(n=1000, steps=50):
    f = spherebot.Fleet(n, None, integrator="dopri5", friction_coefficient=1.0)
    u = np.full((n, 2), 0.5)
    t0 = time.perf_counter()
    for _ in range(steps):
        f.step(0.01, u)
    return (time.perf_counter() - t0) / steps


# paper-fig3 run 100 s (10 001 rows): the CLI prints its time to 1 ms.
SIM_SECONDS = 100


def simulate_py():
    t0 = time.perf_counter()
    spherebot.simulate("paper-fig3", duration=SIM_SECONDS)
    return time.perf_counter() - t0


def simulate_cli():
    r = subprocess.run([str(CLI), "simulate", "--scenario", "paper-fig3", "--duration", str(SIM_SECONDS), "--out", "/dev/null"],
                       capture_output=True, text=True, check=True)
    return float(re.search(r"simulated in ([0-9.]+) s", r.stderr)[1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    a = ap.parse_args()
    pairs = [
        ("Plant.step, 1 ms RK4 (per step)", plant_step, rust_plant_step, "Rust Plant::step"),
        ("Fleet.step, 1000 robots, RK4 1 ms (per step)", fleet_step, rust_fleet_step, "Rust LaneFleet::step"),
        ("vector env step, 1000 envs (per step)", vector_env_step, raw_fleet_dopri5_step, "raw Fleet.step, dopri5 0.01 s"),
        (f"spherebot.simulate('paper-fig3', duration={SIM_SECONDS})", simulate_py, simulate_cli, "`spherebot simulate` in-process"),
    ]
    print(f"spherebot {spherebot.__version__}, SIMD path {spherebot.simd_path()}, best of {a.rounds} interleaved rounds")
    got = {name: [] for name, *_ in pairs}
    base = {name: [] for name, *_ in pairs}
    for _ in range(a.rounds):
        for name, f, g, _ in pairs:
            got[name].append(f())
            base[name].append(g())
    print(f"{'figure':48} {'value':>12} {'baseline':>12} {'ratio':>7}  baseline")
    for name, _, _, bname in pairs:
        x, y = min(got[name]), min(base[name])
        unit, k = ("µs", 1e6) if y < 1e-2 else ("ms", 1e3)
        print(f"{name:48} {x * k:>9.3f} {unit} {y * k:>9.3f} {unit} {x / y:>7.3f}  {bname}")
        if name.startswith("Plant.step"):
            print(f"{'  Python overhead per step':48} {(x - y) * 1e6:>9.3f} µs")


if __name__ == "__main__":
    main()
