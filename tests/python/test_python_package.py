"""The `spherebot` Python package (python/, the Rust core through PyO3),
installed into .venv by scripts/test.sh from target/wheels/:

- `Plant` stepped as `spherebot simulate` steps is bit-identical to its CSV;
- a `Fleet` robot (RK4 lanes, dopri5) is bit-identical to its own `Plant`;
- `Client` and `FleetClient` over iceoryx2 and Zenoh are bit-identical to
  the served plant's own run (`spherebot simulate` of the same scenario);
- every error path raises the documented exception, and nothing changes;
- Ctrl-C stops a long `simulate`;
- the gymnasium environments pass `check_env`, run 1000 vector envs, and a
  random rollout ends without NaN;
- the wheel installs into a fresh virtual environment with only numpy and
  gymnasium, and README.md's example runs there.

    scripts/build-python.sh
    .venv/bin/python -m pytest -q tests/python/test_python_package.py
"""

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import spherebot
from conftest import CLI, ROOT, library_run

TIME_LIMIT = 120


def steps_like_simulate(n_rows=None, duration=10.0, interval=0.01):
    """The step ends `Scenario::drive` uses for a constant-input scenario: k / (1 / interval)."""
    per_second = round(1.0 / interval)
    n = n_rows if n_rows is not None else round(duration * per_second)
    return [k / per_second for k in range(1, n + 1)]


def bits(a):
    return np.asarray(a, dtype=np.float64).view(np.uint64)


@pytest.fixture(scope="module")
def fig3(cli, tmp_path_factory):
    return library_run(cli, "paper-fig3", tmp_path_factory.mktemp("fig3"))


# --- the library ------------------------------------------------------------


def test_names_are_the_model_names(fig3):
    assert fig3.dtype.names == ("t",) + spherebot.OUTPUTS
    assert spherebot.INPUTS == ("tau_drive", "tau_steer")
    assert "R" in spherebot.PARAMETERS and "lean0" in spherebot.INITIAL
    assert spherebot.__version__ == re.search(r'^version = "(.+)"', (ROOT / "Cargo.toml").read_text(), re.M)[1]


def test_plant_stepped_as_simulate_steps_is_the_csv_bit_for_bit(fig3):
    p = spherebot.Plant("paper-fig3")
    rows = [p.output_array()]
    t = 0.0
    for end in steps_like_simulate(len(fig3) - 1):
        p.step(end - t)
        t = end
        rows.append(p.output_array())
    got = np.array(rows)
    want = np.column_stack([fig3[n] for n in spherebot.OUTPUTS])
    assert got.shape == want.shape == (1001, len(spherebot.OUTPUTS))
    assert (bits(got) == bits(want)).all(), f"{(bits(got) != bits(want)).sum()} values differ"
    assert p.t == fig3["t"][-1]


def test_simulate_is_the_cli_csv_bit_for_bit(fig3):
    cols = spherebot.simulate("paper-fig3")
    assert list(cols) == ["t", *spherebot.OUTPUTS]
    for name in fig3.dtype.names:
        assert (bits(cols[name]) == bits(fig3[name])).all(), name


def test_state_round_trip():
    p = spherebot.Plant("paper-fig4", integrator="rk4")
    p.step(0.25, 0.5, -0.2)
    saved, out = p.get_state(), p.output_array()
    p.step(0.5, 1.0, 1.0)
    p.set_state(saved)
    assert (bits(p.output_array()) == bits(out)).all() and p.t == 0.25
    q = spherebot.Plant("paper-fig4", integrator="rk4")
    q.set_state(saved)
    a, b = p.step(0.1, 0.3, 0.0), q.step(0.1, 0.3, 0.0)
    assert a == b and (bits(p.output_array()) == bits(q.output_array())).all()


@pytest.mark.parametrize("integrator", ["rk4", "dopri5"])
def test_a_fleet_robot_is_its_plant_bit_for_bit(integrator):
    n = 9  # two full SIMD blocks and one robot
    rng = np.random.default_rng(19)
    f = spherebot.Fleet(n, "paper-fig3", integrator=integrator, threads=2)
    plants = [spherebot.Plant("paper-fig3", integrator=integrator) for _ in range(n)]
    for k in range(150):
        u = rng.uniform(-1.0, 1.0, size=(n, 2))
        status = f.step(0.01, u)
        assert status.dtype == np.uint16 and (status <= 1).all()
        for i, p in enumerate(plants):
            p.step(0.01, *u[i])
    out = f.outputs()
    assert out.shape == (n, len(spherebot.OUTPUTS))
    for i, p in enumerate(plants):
        assert (bits(out[i]) == bits(p.output_array())).all(), f"robot {i}"
        assert f.t[i] == p.t
        assert f.get_state(i) == p.get_state()


def test_fleet_reset_robot():
    f = spherebot.Fleet(5, "paper-fig3")
    start = f.outputs()[3].copy()
    for _ in range(10):
        f.step(0.01, np.ones((5, 2)))
    f.reset_robot(3)
    assert (bits(f.outputs()[3]) == bits(start)).all() and f.t[3] == 0.0 and f.t[0] > 0.0


# --- errors -------------------------------------------------------------------


def test_unknown_and_out_of_bounds_names_are_parameter_errors():
    with pytest.raises(spherebot.ParameterError, match=r"unknown name `Radius`; the valid names are: R, l, "):
        spherebot.Plant(Radius=0.3)
    with pytest.raises(ValueError, match=r"parameter `R` = -1 is invalid: it must be finite and > 0"):
        spherebot.Plant(R=-1)
    with pytest.raises(spherebot.ParameterError, match="`m_shell` must be a real number, got str"):
        spherebot.Plant(m_shell="heavy")
    with pytest.raises(spherebot.ParameterError, match="`max_steps` = -3 is invalid: it must be finite and >= 1"):
        spherebot.Plant(max_steps=-3)
    with pytest.raises(spherebot.ParameterError, match="`max_steps` must be an integer, got float"):
        spherebot.Plant(max_steps=2.5)
    with pytest.raises(spherebot.ParameterError, match="unknown integrator `euler`: use dopri5 or rk4"):
        spherebot.Plant(integrator="euler")
    with pytest.raises(spherebot.ParameterError, match="unknown scenario `fig9`: give a built-in name"):
        spherebot.Plant("fig9")
    with pytest.raises(spherebot.ParameterError, match="unknown name `duration`"):
        spherebot.Plant(duration=3.0)  # a run's setting, for simulate only
    with pytest.raises(spherebot.ParameterError, match="duration"):
        spherebot.simulate(duration=-1.0)
    with pytest.raises(spherebot.ParameterError, match="at least 1 robot"):
        spherebot.Fleet(0)


def test_step_errors_carry_the_status_and_change_nothing():
    p = spherebot.Plant()
    p.step(0.1)
    before, t = p.get_state(), p.t
    cases = [
        ((float("nan"),), "InvalidDt", 13),
        ((-0.01,), "InvalidDt", 13),
        ((0.01, float("inf"), 0.0), "NonFinite", 12),
        ((0.01, 0.0, float("nan")), "NonFinite", 12),
    ]
    for args, name, code in cases:
        with pytest.raises(spherebot.StepError) as e:
            p.step(*args)
        assert (e.value.status, e.value.status_name) == (code, name), args
        assert e.value.detail == str(e.value)
        assert p.get_state() == before and p.t == t
    q = spherebot.Plant(integrator="rk4")  # RK4 refuses a step over max_steps before stepping
    with pytest.raises(spherebot.StepError) as e:
        q.step(1e6)
    assert (e.value.status, e.value.status_name, q.t) == (16, "TooManySteps", 0.0)
    with pytest.raises(spherebot.StateError, match="snapshot"):
        p.set_state(b"not a state")
    with pytest.raises(spherebot.StateError):
        p.set_state(before[:-3])
    assert p.get_state() == before


def test_fleet_input_errors_change_nothing():
    f = spherebot.Fleet(3)
    before = f.outputs()
    with pytest.raises(ValueError, match=r"shape \(3, 2\) \(one row per robot\); got \[3, 3\]"):
        f.step(0.01, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="float64 numpy array of shape .3, 2.; got ndarray with dtype int64"):
        f.step(0.01, np.zeros((3, 2), dtype=np.int64))
    with pytest.raises(ValueError, match="got list"):
        f.step(0.01, [[0.0, 0.0]] * 3)
    u = np.zeros((3, 2))
    u[2, 1] = np.inf
    with pytest.raises(spherebot.StepError) as e:
        f.step(0.01, u)
    assert e.value.status_name == "NonFinite" and e.value.robot == 2
    status = f.step(float("nan"), np.zeros((3, 2)))
    assert list(status) == [13, 13, 13]
    assert (bits(f.outputs()) == bits(before)).all() and (f.t == 0).all()
    with pytest.raises(ValueError, match="out of range"):
        f.get_state(3)


def test_ctrl_c_stops_a_long_simulate():
    # 10^4 s on RK4 at 1 ms: 10^7 steps, far longer than the test waits.
    code = "import spherebot; print('go', flush=True); spherebot.simulate(duration=1e4, integrator='rk4')"
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "go"
    time.sleep(0.5)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=20)
    took = time.monotonic() - t0
    print(f"simulate stopped {took:.3f} s after SIGINT")
    assert "KeyboardInterrupt" in err, err
    assert took < 2.0


# --- the bus ------------------------------------------------------------------


def serve(args):
    p = subprocess.Popen([str(CLI), "serve", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()  # "serving <robot> session <hex>"
    assert line.startswith("serving"), line + p.stderr.read()
    return p


def free_endpoint():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def bus(transport, tag, fleet=False):
    """(serve arguments, client keywords) for a unique name on `transport`."""
    name = f"py{tag}{os.getpid()}"
    extra = ["--fleet"] if fleet else []
    if transport == "iceoryx2":
        prefix = f"sbpk{tag}{os.getpid()}_"
        return ["--transport", "iceoryx2", "--robot", name, "--iox-prefix", prefix, *extra], dict(prefix=prefix), name
    ep = free_endpoint()
    return ["--transport", "zenoh", "--robot", name, "--endpoint", ep, *extra], dict(endpoint=ep), name


@pytest.mark.parametrize("transport", ["iceoryx2", "zenoh"])
def test_client_is_the_served_plants_run_bit_for_bit(transport, fig3):
    args, kw, name = bus(transport, "c")
    plant = serve(args)
    try:
        # The timeout bounds the wait for a plant that has gone (it may come back within it).
        c = spherebot.Client(transport, robot=name, timeout=3, **kw)
        first = c.reset("paper-fig3")
        rows = [[first[n] for n in spherebot.OUTPUTS]]
        t = 0.0
        for end in steps_like_simulate(len(fig3) - 1):
            r = c.step(end - t)
            t = end
            rows.append([r[n] for n in spherebot.OUTPUTS])
        assert r["t"] == fig3["t"][-1]
        with pytest.raises(spherebot.StepError) as e:
            c.step(0.01, float("nan"), 0.0)
        assert e.value.status_name == "NonFinite"
        with pytest.raises(spherebot.StepError) as e:
            c.step(-1.0)
        assert e.value.status_name == "InvalidDt"
        assert c.get()["t"] == r["t"]
    finally:
        plant.kill()
        plant.wait(timeout=20)
    want = np.column_stack([fig3[n] for n in spherebot.OUTPUTS])
    assert (bits(np.array(rows)) == bits(want)).all()
    # The plant has gone: a defined error, within the timeout.
    c2 = c
    t0 = time.monotonic()
    with pytest.raises(spherebot.BusError) as e:
        c2.step(0.01)
    took = time.monotonic() - t0
    print(f"{transport}: the plant's loss reported as {e.value.kind} after {took:.2f} s (timeout 3 s)")
    assert e.value.kind == ("plant_gone" if transport == "zenoh" else "timeout"), e.value.kind
    assert took < 8


@pytest.mark.parametrize("transport", ["iceoryx2", "zenoh"])
def test_fleet_client_is_the_served_fleets_run_bit_for_bit(transport):
    args, kw, name = bus(transport, "f", fleet=True)
    plant = serve(args)
    n = 5
    try:
        c = spherebot.FleetClient(transport, fleet=name, timeout=20, **kw)
        r = c.reset(n, "paper-fig4", integrator="rk4")
        assert c.robots == n and r["outputs"].shape == (n, len(spherebot.OUTPUTS))
        local = [spherebot.Plant("paper-fig4", integrator="rk4") for _ in range(n)]
        rng = np.random.default_rng(20)
        for _ in range(50):
            u = rng.uniform(-1, 1, size=(n, 2))
            r = c.step(0.01, u)
            for i, p in enumerate(local):
                p.step(0.01, *u[i])
        assert (r["status"] <= 1).all()
        for i, p in enumerate(local):
            assert (bits(r["outputs"][i]) == bits(p.output_array())).all(), f"robot {i}"
            assert r["t"][i] == p.t
        with pytest.raises(ValueError, match=r"shape \(5, 2\)"):
            c.step(0.01, np.zeros((4, 2)))
    finally:
        plant.terminate()
        plant.wait(timeout=20)


def test_client_errors():
    with pytest.raises(spherebot.ParameterError, match="unknown transport `tcp`: use iceoryx2 or zenoh"):
        spherebot.Client("tcp")
    with pytest.raises(spherebot.ParameterError, match="unknown zenoh_mode `router`"):
        spherebot.Client("zenoh", zenoh_mode="router")
    with pytest.raises(spherebot.ParameterError, match="`timeout` = -1"):
        spherebot.Client("zenoh", timeout=-1)
    t0 = time.monotonic()
    with pytest.raises(spherebot.BusError) as e:
        spherebot.Client("zenoh", robot=f"nobody{os.getpid()}", endpoint=free_endpoint(), timeout=1.0)
    assert e.value.kind == "timeout" and "spherebot serve --robot nobody" in str(e.value)
    assert time.monotonic() - t0 < 10


# --- gymnasium ----------------------------------------------------------------


def test_check_env_and_a_random_rollout():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    import spherebot.gym as sg

    env = gymnasium.make("spherebot/Waypoints-v0")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=7)
    assert obs.shape == (len(sg.OBSERVATIONS),) and obs.dtype == np.float32
    steps, ret = 0, 0.0
    while True:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        ret += r
        assert np.isfinite(obs).all() and np.isfinite(r)
        if term or trunc:
            break
    assert trunc and steps == round(sg.TIME_LIMIT / sg.PERIOD), (steps, info)
    print(f"random rollout: {steps} steps, return {ret:.3f}, waypoint {info['waypoint']}")
    # The same seed, the same episode.
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    assert (a == b).all()


def test_a_vector_env_of_1000_robots_matches_the_single_env():
    import gymnasium

    import spherebot.gym  # noqa: F401

    n = 1000
    venv = gymnasium.make_vec("spherebot/Waypoints-v0", num_envs=n, vectorization_mode="vector_entry_point")
    assert venv.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=100)
    assert obs.shape == (n, 15) and obs.dtype == np.float32
    rng = np.random.default_rng(1)
    acts = [rng.uniform(-3, 3, size=(n, 2)).astype(np.float32) for _ in range(30)]
    hist = []
    for a in acts:
        obs, r, term, trunc, info = venv.step(a)
        assert np.isfinite(obs).all() and np.isfinite(r).all()
        hist.append((obs[17].copy(), r[17]))
    # Robot 17 is the single env seeded 117 under the same actions.
    env = gymnasium.make("spherebot/Waypoints-v0").unwrapped
    o, _ = env.reset(seed=117)
    for (vo, vr), a in zip(hist, acts):
        o, r, *_ = env.step(a[17])
        assert (o == vo).all() and r == vr


# --- the wheel in a fresh environment -------------------------------------------


def test_the_wheel_installs_into_a_fresh_venv_and_the_readme_example_runs(tmp_path):
    wheels = sorted((ROOT / "target" / "wheels").glob("spherebot-*.whl"))
    assert wheels, "no wheel in target/wheels: scripts/build-python.sh builds it"
    pins = {
        l.split("==")[0].lower(): l.strip()
        for l in (ROOT / "tests" / "python" / "requirements.txt").read_text().splitlines()
        if "==" in l and not l.startswith("#")
    }
    need = [pins[k] for k in ("numpy", "gymnasium", "cloudpickle", "farama-notifications", "typing_extensions")]
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", "--only-binary=:all:"]
    subprocess.run([*pip, *need], check=True, timeout=300)
    subprocess.run([*pip, "--no-deps", str(wheels[-1])], check=True, timeout=120)
    listed = subprocess.run([str(py), "-m", "pip", "list", "--format=freeze"], capture_output=True, text=True).stdout
    names = {l.split("==")[0].lower() for l in listed.split()} - {"pip", "setuptools"}
    assert names == {"numpy", "gymnasium", "cloudpickle", "farama-notifications", "typing_extensions", "spherebot"}, listed
    readme = (ROOT / "README.md").read_text()
    example = re.search(r"<!-- python-example -->\n```python\n(.*?)```", readme, re.S)
    assert example, "README.md has no python example block"
    script = tmp_path / "example.py"
    script.write_text(example[1])
    r = subprocess.run([str(py), str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    print(r.stdout)


# --- docs/python.md -------------------------------------------------------------


def test_docs_python_examples(capsys):
    """Every ```python block of docs/python.md, in order, in one namespace."""
    text = (ROOT / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 6
    ns = {}
    for k, code in enumerate(blocks):
        exec(compile(code, f"docs/python.md block {k + 1}", "exec"), ns)
    print(capsys.readouterr().out)


def test_docs_observation_table_is_the_code():
    import spherebot.gym as sg

    text = (ROOT / "docs" / "python.md").read_text()
    table = text[text.index("| entries | what |"):].split("\n\n")[0]
    names = [n for row in table.splitlines()[2:] for n in re.findall(r"`(\w+)`", row.split("|")[1])]
    assert tuple(names) == sg.OBSERVATIONS
    assert f"a float32 `Box` of {len(sg.OBSERVATIONS)}" in text
    for fact in (f"Period** {sg.PERIOD} s", f"{sg.FIX_RATE:.0f} Hz", f"within {sg.RADIUS} m", f"truncated at {sg.TIME_LIMIT:.0f} s",
                 f"{sg.WAYPOINTS} waypoints", f"disc of {sg.SPREAD:.0f} m", f"Box([-{sg.MAX_TORQUE:.0f}, -{sg.MAX_TORQUE:.0f}], [{sg.MAX_TORQUE:.0f}, {sg.MAX_TORQUE:.0f}])",
                 f"+{sg.REACHED_BONUS:.0f} on reaching", f"−{-sg.CONTACT_PENALTY:.0f} for each step"):
        assert fact in text, fact


def test_the_env_against_a_served_plant_is_the_in_process_env():
    import gymnasium

    import spherebot.gym  # noqa: F401

    args, kw, name = bus("iceoryx2", "e")
    plant = serve(args)
    try:
        remote = gymnasium.make("spherebot/Waypoints-v0", transport="iceoryx2", robot=name, timeout=10, **kw).unwrapped
        local = gymnasium.make("spherebot/Waypoints-v0").unwrapped
        a, _ = remote.reset(seed=5)
        b, _ = local.reset(seed=5)
        assert (a == b).all()
        rng = np.random.default_rng(5)
        for _ in range(200):
            u = rng.uniform(-3, 3, size=2).astype(np.float32)
            ra, rb = remote.step(u), local.step(u)
            assert (ra[0] == rb[0]).all() and ra[1:4] == rb[1:4]
    finally:
        plant.terminate()
        plant.wait(timeout=20)


def test_the_vector_env_against_a_served_fleet_is_the_in_process_one():
    import gymnasium

    import spherebot.gym  # noqa: F401

    args, kw, name = bus("iceoryx2", "v", fleet=True)
    plant = serve(args)
    n = 6
    try:
        make = lambda **k: gymnasium.make_vec("spherebot/Waypoints-v0", num_envs=n,
                                               vectorization_mode="vector_entry_point", **k)
        remote, local = make(transport="iceoryx2", fleet=name, timeout=10, **kw), make()
        a, _ = remote.reset(seed=9)
        b, _ = local.reset(seed=9)
        assert (a == b).all()
        rng = np.random.default_rng(9)
        for k in range(150):
            u = rng.uniform(-3, 3, size=(n, 2)).astype(np.float32)
            ra, rb = remote.step(u), local.step(u)
            assert all((x == y).all() for x, y in zip(ra[:4], rb[:4])), k
            if k == 20:
                # Force an autoreset of robots 1 and 4 (their next step starts them over).
                for env in (remote, local):
                    env.unwrapped._autoreset[[1, 4]] = True
    finally:
        plant.terminate()
        plant.wait(timeout=20)
