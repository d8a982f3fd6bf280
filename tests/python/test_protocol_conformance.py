"""Black-box conformance of `spherebot serve` to docs/protocol.md, over
Zenoh and iceoryx2: every struct format, size, magic, version, kind, status
code and field index comes from the page's generated tables (parsed from
the Markdown by protocol_doc.py, not from the generated module), and every
reply is checked against what the page says it is.

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_protocol_conformance.py
"""

import math
import os
import threading
import time
import random
import socket
import struct
import subprocess
from pathlib import Path

import pytest

from bus_links import IoxFleetLink, IoxLink, ZenohFleetLink, ZenohLink, fleet_command, fleet_reply
from doc_controller import SOLVER, paper_fig3
from protocol_doc import Protocol

P = Protocol()
ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "spherebot"
S = P.status
ANSWERED = {"zenoh": set(), "iceoryx2": set()}  # status names each transport was seen to answer
# iceoryx2 has no Busy reply: a full request queue refuses the sample, and the sender's `send` reports
# it (0 subscribers reached; docs/protocol.md, "Bounded memory"). The flood test records each status a
# transport raised at the sender here, and the last test requires exactly these there, not as replies.
RAISED_AT_SENDER = {"zenoh": set(), "iceoryx2": {S["Busy"]}}
AT_SENDER = {"zenoh": set(), "iceoryx2": set()}
CMD = P.layouts["Command"]


def test_the_tables_agree_with_each_other():
    """The layouts, the struct formats and the sizes of the page are one description."""
    assert P.format_version == P.fleet_format_version, "one version number for every message"
    for name, layout in P.layouts.items():
        fmt, size = P.struct_formats[name]
        assert layout.format == fmt, name
        assert struct.calcsize(fmt) == size == P.messages[name]["size"], name
        end = 0
        for field, _, _, offset, fsize in layout.fields:
            assert offset == end, f"{name}.{field}: no implicit padding"
            end = offset + fsize
        assert end == size, name
    assert len(P.outputs) == dict(P.layouts["State"].unpack(bytes(P.messages["State"]["size"])))["outputs"].__len__()
    assert set(S) >= {"Ok", "Malformed", "BadVersion", "NonFinite", "InvalidDt", "StaleSeq", "SeqGap",
                      "SessionMismatch", "NeedsReset", "BadReset", "FleetSize"}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(transport, name, fleet=False, tag=None):
    """A `spherebot serve` and the arguments a link needs to reach it (iceoryx2: a prefix of this
    process and `tag`)."""
    if not BIN.exists():
        pytest.fail(f"{BIN} missing: cargo build --release -p spherebot-cli", pytrace=False)
    args = ["serve", "--transport", transport, "--robot", name]
    if transport == "zenoh":
        where = f"tcp/127.0.0.1:{free_port()}"
        args += ["--endpoint", where]
    else:
        where = f"sbconf{os.getpid()}{tag or ('f' if fleet else 'r')}_"
        args += ["--iox-prefix", where]
    if fleet:
        args.append("--fleet")
    p = subprocess.Popen([str(BIN), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    assert line.startswith("serving"), line + p.stderr.read()
    return p, where


def stop(p):
    p.terminate()
    try:
        p.wait(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait(timeout=20)


@pytest.fixture(params=["zenoh", "iceoryx2"])
def robot(request):
    name = f"conf-{request.param}-{os.getpid()}"
    p, where = serve(request.param, name)
    link = ZenohLink(name, where) if request.param == "zenoh" else IoxLink(name, where)
    link.name, link.where = name, where  # for a second controller
    yield request.param, link
    link.close()
    stop(p)


@pytest.fixture(params=["zenoh", "iceoryx2"])
def fleet(request):
    name = f"conffleet-{request.param}-{os.getpid()}"
    p, where = serve(request.param, name, fleet=True)
    link = ZenohFleetLink(name, where) if request.param == "zenoh" else IoxFleetLink(name, where)
    yield request.param, link
    link.close()
    stop(p)


def reset_fields():
    params, initial = paper_fig3()
    return dict(kind=P.kinds["Reset"], initial=initial, params=params, **SOLVER)


def check(reply, status, detail=None, value=None, what=""):
    got = (reply["status"], reply["detail"], reply["value"])
    assert reply["status"] == S[status], f"{what}: want {status} ({S[status]}), got {got}"
    if detail is not None:
        assert reply["detail"] == detail, f"{what}: detail {got}"
    if value is not None:
        same = (math.isnan(value) and math.isnan(reply["value"])) or reply["value"] == value
        assert same, f"{what}: value {got}"


def test_robot_protocol(robot):
    transport, link = robot
    client = random.getrandbits(63) | 1

    def ask(**f):
        f.setdefault("client", client)
        r = link.request(P.command(**f))
        ANSWERED[transport].add(r["status"])
        return r

    r = ask(seq=0, **reset_fields())
    check(r, "Ok", 0, 0.0, "Reset")
    assert (r["magic"], r["version"]) == (P.messages["State"]["magic"], P.format_version)
    session = r["session"]
    assert session != 0 and r["time"] == 0.0
    step = dict(kind=P.kinds["Step"], session=session, dt=0.01, tau_drive=1.0)
    first = ask(seq=1, **step)
    check(first, "Ok", what="Step")
    assert first["time"] == 0.01 and first["outputs"][P.outputs.index("lean")] != 0.0
    assert ask(seq=1, **step) == first, "a duplicate gets the stored reply"

    # Refused before the sequence: none of these uses seq 2.
    check(ask(seq=2, **{**step, "version": P.format_version + 1}), "BadVersion", P.format_version + 1, 0.0, "version")
    for field in ("flags", "_pad0", "_pad1"):
        check(ask(seq=2, **step, **{field: 7}), "Malformed", CMD.offset(field), 7.0, f"reserved {field}")
    for kind in (0, 99):
        check(ask(seq=2, **{**step, "kind": kind}), "Malformed", CMD.offset("kind"), float(kind), f"kind {kind}")
    if transport == "zenoh":  # iceoryx2's typed samples cannot carry another size
        short = P.command(seq=2, **{**step, "client": client})[:100]
        r = P.state(link.request_raw(short))
        check(r, "Malformed", 0xFFFFFFFF, 100.0, "wrong size")
        assert (r["seq"], r["client"]) == (2, client), "seq and client read from the bytes"
        bad_magic = P.command(seq=2, magic=0x11223344, **{**step, "client": client})
        check(P.state(link.request_raw(bad_magic)), "Malformed", 0, float(0x11223344), "wrong magic")
    check(ask(seq=2, **{**step, "session": session ^ 1}), "SessionMismatch", what="foreign session")
    check(ask(seq=2, **{**step, "session": 0}), "NeedsReset", what="session 0 on a Step")
    check(ask(seq=2, **{**step, "client": client ^ 2}), "NeedsReset", what="another controller")
    check(ask(seq=3, **step), "SeqGap", 0, 1.0, "seq ahead")
    check(ask(seq=0, **step), "StaleSeq", 0, 1.0, "seq behind")
    bad = reset_fields()
    first_param = min(i for name, i in P.field_index.items() if name in ("R", "l", "g"))
    bad["params"][P.field_index["R"] - first_param] = -1.0
    check(ask(seq=10, **bad), "BadReset", P.field_index["R"], -1.0, "negative R")

    # Plant errors of a Step use their seq; the state stays.
    check(ask(seq=2, **{**step, "dt": 0.0}), "InvalidDt", 0, 0.0, "dt 0")
    check(ask(seq=3, **{**step, "dt": float("nan")}), "InvalidDt", 0, float("nan"), "dt NaN")
    check(ask(seq=4, **{**step, "tau_steer": float("inf")}), "NonFinite", P.field_index["tau_steer"], float("inf"),
          "tau_steer inf")
    r = ask(seq=5, **step)
    check(r, "Ok", what="the run goes on")
    assert r["time"] == 0.02, "none of the refused commands stepped"
    r = ask(seq=6, kind=P.kinds["Get"], session=session)
    check(r, "Ok", what="Get")
    assert r["time"] == 0.02

    # An integrator limit: one internal step allowed, a step of 1 s needs more.
    check(ask(seq=20, **{**reset_fields(), "solver_max_steps": 1}), "Ok", what="Reset with max_steps 1")
    r = ask(seq=21, **{**step, "dt": 1.0})
    check(r, "TooManySteps", 0, what="a step needing more internal steps than allowed")
    assert math.isfinite(r["value"]) and r["time"] == 0.0, "value = the lean; the state stays"

    # The plant's step budget bounds what a Reset may ask (docs/protocol.md, "Step budget").
    check(ask(seq=25, **{**reset_fields(), "solver_max_steps": P.step_budget + 1}), "BadReset",
          P.field_index["max_steps"], float(P.step_budget + 1), "max_steps over the step budget")
    check(ask(seq=26, **{**reset_fields(), "solver_max_steps": P.step_budget}), "Ok", what="max_steps = the budget")

    # A tolerance that dopri5 cannot meet with a smallest step of 20 ms.
    check(ask(seq=30, **{**reset_fields(), "solver_rtol": 1e-14, "solver_atol": 1e-14, "solver_min_step": 0.02}),
          "Ok", what="Reset with rtol 1e-14 and min_step 0.02")
    r = ask(seq=31, **{**step, "dt": 0.1, "tau_drive": 3.0})
    check(r, "Tolerance", 0, what="a tolerance the smallest step cannot meet")
    assert math.isfinite(r["value"]) and r["time"] == 0.0, "value = the lean; the state stays"

    # Slip: little friction and a hard drive. The step is carried out, with the warning.
    slippery = reset_fields()
    slippery["params"][P.field_index["friction_coefficient"] - first_param] = 0.001
    check(ask(seq=40, **slippery), "Ok", what="Reset with friction 0.001")
    r = ask(seq=41, **{**step, "tau_drive": 3.0})
    check(r, "WarningContact", 2, what="slip")
    assert r["time"] == 0.01 and 0.0 <= r["value"] <= 0.01, "carried out; value = the time of the slip"


def test_fleet_protocol(fleet):
    transport, link = fleet
    client = random.getrandbits(63) | 1
    n = 3

    def ask(entries=(), **h):
        h.setdefault("client", client)
        h, e = link.fleet_request(*fleet_command(h, entries))
        ANSWERED[transport].update([h["status"], *(x["status"] for x in e)])
        return h, e

    h, e = ask(seq=0, robots=n, **{k: v for k, v in reset_fields().items() if k != "kind"},
               kind=P.fleet_kinds["Reset"])
    check(h, "Ok", what="fleet Reset")
    assert (h["magic"], h["version"], h["count"]) == (P.messages["FleetState"]["magic"], P.fleet_format_version, n)
    session = h["session"]
    torques = [dict(tau_drive=1.0, tau_steer=0.0)] * n
    step = dict(kind=P.fleet_kinds["Step"], session=session, robots=n, dt=0.01)
    h, e = ask(torques, seq=1, **step)
    check(h, "Ok", what="fleet Step")
    assert len(e) == n and all(x["status"] == S["Ok"] and x["time"] == 0.01 for x in e)
    assert e[0]["outputs"] == e[2]["outputs"], "the same robot, the same numbers"
    one_bad = [torques[0], dict(tau_drive=float("nan"), tau_steer=0.0), torques[2]]
    h, e = ask(one_bad, seq=2, **step)
    check(h, "Ok", what="one robot's NaN torque")
    assert [x["status"] for x in e] == [S["Ok"], S["NonFinite"], S["Ok"]]
    assert e[1]["detail"] == P.field_index["tau_drive"] and e[1]["time"] == 0.01
    assert e[0]["time"] == e[2]["time"] == 0.02

    check(ask(torques[:2], seq=3, **step)[0], "FleetSize", n, 2.0, "two entries for three robots")
    check(ask(torques, seq=3, **{**step, "version": 99})[0], "BadVersion", 99, what="fleet version")
    check(ask(torques, seq=3, flags=1, **step)[0], "Malformed", P.layouts["FleetCommand"].offset("flags"), 1.0,
          "fleet reserved flags")
    check(ask(torques, seq=5, **step)[0], "SeqGap", what="fleet seq ahead")
    check(ask(seq=9, robots=0, kind=P.fleet_kinds["Reset"], **{k: v for k, v in reset_fields().items() if k != "kind"})[0],
          "FleetSize", 65536, 0.0, "zero robots")
    # The short Step used seq 3 (a refused Step uses its seq): sent again, the stored reply.
    check(ask(torques, seq=3, **step)[0], "FleetSize", n, 2.0, "seq 3 again: the stored reply")
    h, e = ask(torques, seq=4, **step)
    check(h, "Ok", what="the fleet goes on")
    assert [round(x["time"], 12) for x in e] == [0.03, 0.02, 0.03]

    # ResetRobots: robot 1 starts again; the others keep their time.
    reset_robots = dict(kind=P.fleet_kinds["ResetRobots"], session=session, robots=n,
                        **{k: v for k, v in reset_fields().items() if k != "kind"})
    h, e = ask([torques[0]], seq=5, first=1, **reset_robots)
    check(h, "Ok", what="ResetRobots robot 1")
    assert [round(x["time"], 12) for x in e] == [0.03, 0.0, 0.03]
    check(ask(seq=6, first=1, **reset_robots)[0], "FleetSize", n, 1.0, "ResetRobots with no entries")
    # (a refused command of the sequence uses its seq, as above)
    check(ask([torques[0]] * 2, seq=7, first=2, **reset_robots)[0], "FleetSize", n, 4.0, "ResetRobots past the end")
    h, e = ask(seq=8, kind=P.fleet_kinds["Get"], session=session, robots=n)
    check(h, "Ok", what="fleet Get")
    assert [round(x["time"], 12) for x in e] == [0.03, 0.0, 0.03], "the refused ResetRobots changed nothing"

    # Per-robot integrator limits: with max_steps 1, a step of 1 s is TooManySteps for every robot.
    limited = {k: v for k, v in reset_fields().items() if k != "kind"}
    h, _ = ask(seq=10, robots=n, kind=P.fleet_kinds["Reset"], **{**limited, "solver_max_steps": 1})
    check(h, "Ok", what="fleet Reset with max_steps 1")
    session = h["session"]
    h, e = ask(torques, seq=11, **{**step, "session": session, "dt": 1.0})
    check(h, "Ok", what="fleet step of 1 s")
    assert all(x["status"] == S["TooManySteps"] and x["time"] == 0.0 and math.isfinite(x["value"]) for x in e)
    h, e = ask(seq=12, robots=n, kind=P.fleet_kinds["Reset"],
               **{**limited, "solver_rtol": 1e-14, "solver_atol": 1e-14, "solver_min_step": 0.02})
    session = h["session"]
    h, e = ask([dict(tau_drive=3.0, tau_steer=0.0)] * n, seq=13, **{**step, "session": session, "dt": 0.1})
    check(h, "Ok", what="fleet step past the tolerance")
    assert all(x["status"] == S["Tolerance"] and x["time"] == 0.0 for x in e)
    slippery = limited
    slippery["params"][P.field_index["friction_coefficient"] - P.field_index["R"]] = 0.001
    h, e = ask(seq=14, robots=n, kind=P.fleet_kinds["Reset"], **slippery)
    session = h["session"]
    h, e = ask([dict(tau_drive=3.0, tau_steer=0.0)] * n, seq=15, **{**step, "session": session})
    check(h, "Ok", what="fleet step with slip")
    assert all(x["status"] == S["WarningContact"] and x["detail"] == 2 and x["time"] == 0.01 for x in e)
    h, _ = ask(seq=16, robots=n, kind=P.fleet_kinds["Reset"], **{**limited, "solver_max_steps": P.step_budget + 1})
    check(h, "BadReset", P.field_index["max_steps"], float(P.step_budget + 1), "fleet max_steps over the step budget")


def rss_kb(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


class Flood:
    """One plant on one transport, a run at the step budget, and a second controller (`flooder`) that
    sends commands without waiting for their replies while the plant is busy with a 1e6 s Step."""

    def __init__(self, transport, fleet):
        self.transport, self.fleet = transport, fleet
        kind = "fleet" if fleet else "robot"
        self.capacity = P.request_queues[(transport, kind)]
        self.name = f"flood{kind}-{transport}-{os.getpid()}"
        self.p, where = serve(transport, self.name, fleet=fleet, tag="flood" + kind[0])
        if fleet:
            make = ZenohFleetLink if transport == "zenoh" else IoxFleetLink
        else:
            make = ZenohLink if transport == "zenoh" else IoxLink
        self.owner, self.flooder = make(self.name, where), make(self.name, where)
        self.client = random.getrandbits(63) | 1
        self.rounds = 0

    def close(self):
        self.owner.close()
        self.flooder.close()
        stop(self.p)

    def _reset(self):
        fields = {**reset_fields(), "solver_max_steps": P.step_budget}
        if self.fleet:
            fields["kind"] = P.fleet_kinds["Reset"]
            h, _ = self.owner.fleet_request(*fleet_command(dict(seq=0, client=self.client, robots=1, **fields)))
            return h
        return self.owner.request(P.command(seq=0, client=self.client, **fields))

    def _long_step(self, session):
        if self.fleet:
            return fleet_command(dict(kind=P.fleet_kinds["Step"], seq=1, client=self.client, session=session,
                                      robots=1, dt=1e6), [dict(tau_drive=1.0, tau_steer=0.0)])
        return P.command(seq=1, client=self.client, kind=P.kinds["Step"], session=session, dt=1e6, tau_drive=1.0)

    def _flood_command(self, client, session):
        """A Get of another controller: NeedsReset when the plant gets to it."""
        if self.fleet:
            return fleet_command(dict(kind=P.fleet_kinds["Get"], seq=1, client=client, session=session, robots=1))
        return P.command(seq=1, client=client, kind=P.kinds["Get"], session=session)

    def run(self, n):
        """n commands sent while the plant steps; returns {client: status} of the answered (Zenoh) or
        delivered (iceoryx2) ones, and the clients refused at the sender (iceoryx2)."""
        r = self._reset()
        check(r, "Ok", what="Reset at the budget")
        self.session = session = r["session"]
        self.rounds += 1
        # Other controllers than the run's owner, new ones each round.
        clients = [self.client ^ ((self.rounds << 24) + 2 * k + 2) for k in range(n)]
        long_step = self._long_step(session)
        cmds = [self._flood_command(c, session) for c in clients]
        busy_step = threading.Thread(target=self._send_long_step, args=(long_step,))
        busy_step.start()
        time.sleep(0.1)  # the plant has taken the Step and is busy with it
        t0 = time.monotonic()
        if self.transport == "zenoh":
            key = self.flooder.key
            payloads = [b"".join(c) if self.fleet else c for c in cmds]
            handlers = [self.flooder.session.get(key, payload=c, timeout=60.0) for c in payloads]
            flood_s = time.monotonic() - t0
            still_busy = busy_step.is_alive()
            replies = {}
            for c, h in zip(clients, handlers):
                got = [self._state(x.ok.payload.to_bytes()) for x in h]
                assert len(got) == 1, f"client {c:x}: {len(got)} replies, want exactly one"
                assert (got[0]["seq"], got[0]["client"]) == (1, c), "a reply echoes seq and client"
                replies[c] = got[0]
            refused = []
        else:
            reached = [self._iox_send(c) for c in cmds]
            flood_s = time.monotonic() - t0
            still_busy = busy_step.is_alive()
            refused = [c for c, k in zip(clients, reached) if k == 0]
            replies = self._iox_replies({c for c, k in zip(clients, reached) if k})
        busy_step.join(timeout=60)
        assert still_busy, f"the plant finished its Step before the flood was sent ({flood_s:.3f} s)"
        check(self.long_reply, "Ok" if self.fleet else "TooManySteps", what="the long Step")
        return replies, refused, flood_s

    def _state(self, b):
        if self.fleet:
            size = P.messages["FleetState"]["size"]
            return fleet_reply(b[:size], b[size:])[0]
        return P.state(b)

    def _send_long_step(self, long_step):
        if self.transport == "zenoh":
            self.long_reply = self.owner.fleet_request(*long_step)[0] if self.fleet else self.owner.request(long_step)
            return
        # iceoryx2: sent once (re-sends would be answered too, and crowd the flooder's state buffer).
        o = self.owner
        if self.fleet:
            assert o.send(*long_step) == 1
        else:
            assert o.publisher.send_copy(o.cmd_type.from_buffer_copy(long_step)) == 1
            o.notifier.notify_with_custom_event_id(o.iox2.EventId.new(1))
        # The owner's state buffer drops its oldest sample first, so the reply may be pushed out by the
        # replies to the flood (sent to every subscriber): then the same command again gets the stored reply.
        deadline = time.monotonic() + 3
        self.long_reply = None
        while self.long_reply is None and time.monotonic() < deadline:
            sample = o.subscriber.receive()
            if sample is None:
                o.listener.timed_wait(o.iox2.Duration.from_millis(20))
                continue
            if self.fleet:
                s = P.layouts["FleetState"].unpack(bytes(sample.user_header().contents))
            else:
                s = P.state(bytes(sample.payload().contents))
            if (s["client"], s["seq"]) == (self.client, 1):
                self.long_reply = s
        if self.long_reply is None:
            self.long_reply = o.fleet_request(*long_step)[0] if self.fleet else o.request(long_step)

    def _iox_send(self, cmd):
        f = self.flooder
        if self.fleet:
            return f.send(*cmd)
        reached = f.publisher.send_copy(f.cmd_type.from_buffer_copy(cmd))
        if reached:
            f.notifier.notify_with_custom_event_id(f.iox2.EventId.new(1))
        return reached

    def _iox_replies(self, want):
        """The flooder's replies to the delivered commands (its state buffer holds them all: the plant
        answers at most `capacity` of them, after the long Step's reply, and the oldest is dropped first)."""
        f, got = self.flooder, {}
        deadline = time.monotonic() + 30
        while set(got) != want and time.monotonic() < deadline:
            sample = f.subscriber.receive()
            if sample is None:
                f.listener.timed_wait(f.iox2.Duration.from_millis(20))
                continue
            if self.fleet:
                s = P.layouts["FleetState"].unpack(bytes(sample.user_header().contents))
            else:
                s = P.state(bytes(sample.payload().contents))
            if s["client"] in want:
                assert s["client"] not in got, "one reply per command"
                got[s["client"]] = s
        return got


@pytest.mark.parametrize("fleet", [False, True], ids=["robot", "fleet"])
@pytest.mark.parametrize("transport", ["zenoh", "iceoryx2"])
def test_a_flood_is_answered_busy_never_dropped_and_the_rss_stays_bounded(transport, fleet):
    """More commands than the request queue holds, while the plant is busy: each is answered exactly
    once (NeedsReset when the plant gets to it, else Busy; iceoryx2: delivered and answered, or refused
    at the sender), none lost; a second, larger flood leaves the plant's RSS within the page's bound."""
    f = Flood(transport, fleet)
    try:
        n = 4 * f.capacity
        replies, refused, flood_s = f.run(n)
        statuses = [r["status"] for r in replies.values()]
        ANSWERED[transport].update(statuses)
        busy = statuses.count(S["Busy"]) + len(refused)
        if refused:
            AT_SENDER[transport].add(S["Busy"])
        assert len(replies) + len(refused) == n, "every command answered or refused at the sender, none lost"
        assert set(statuses) <= {S["NeedsReset"], S["Busy"]}, statuses
        for r in replies.values():
            if r["status"] == S["Busy"]:
                assert r["detail"] == f.capacity, "Busy's detail is the queue's capacity"
                assert r["session"] == f.session, "Busy carries the plant's session"
        assert n - busy <= f.capacity, f"{n - busy} taken, more than the queue's {f.capacity}"
        assert busy >= n - f.capacity, f"only {busy} of {n} Busy with a queue of {f.capacity}"
        if transport == "iceoryx2":
            assert S["Busy"] not in statuses, "iceoryx2: Busy is raised at the sender, never a reply"
            assert len(replies) == f.capacity, "the buffer took exactly its capacity"
        before = rss_kb(f.p.pid)
        big = 1000 if transport == "zenoh" else 200
        replies, refused, big_s = f.run(big)
        after = rss_kb(f.p.pid)
        assert len(replies) + len(refused) == big
        big_busy = [r["status"] for r in replies.values()].count(S["Busy"]) + len(refused)
        print(f"flood {transport} {'fleet' if fleet else 'robot'}: {n} commands in {flood_s:.3f} s, {busy} Busy "
              f"(queue {f.capacity}); then {big} in {big_s:.3f} s, {big_busy} Busy; plant RSS {before} kB -> "
              f"{after} kB ({after - before:+d} kB, bound {P.flood_rss_mib} MiB)")
        assert after - before < P.flood_rss_mib * 1024, f"RSS grew by {after - before} kB"
    finally:
        f.close()


def test_every_documented_status_was_answered():
    """Runs after the protocol tests: each transport answered every status of the page's table, except
    those it raises at the sender (RAISED_AT_SENDER: iceoryx2's Busy), which the flood test saw raised."""
    documented = set(S.values())  # the retired code has no name, so it is not in S
    for transport, seen in ANSWERED.items():
        at_sender = RAISED_AT_SENDER[transport]
        missing = sorted(name for name, code in S.items() if code in documented - seen - at_sender)
        assert not missing, f"{transport}: never answered {missing}"
        unseen = sorted(name for name, code in S.items() if code in at_sender - AT_SENDER[transport])
        assert not unseen, f"{transport}: never raised at the sender {unseen}"
        answered = sorted(name for name, code in S.items() if code in at_sender & seen)
        assert not answered, f"{transport}: answered {answered}, which it should raise at the sender"


def test_a_long_step_keeps_a_second_controller_waiting_at_most_the_budget(robot):
    """A Step of 1e6 s at the default budget: TooManySteps, and meanwhile another controller is answered."""
    transport, link = robot
    name, where = link.name, link.where
    other = ZenohLink(name, where) if transport == "zenoh" else IoxLink(name, where)
    client = random.getrandbits(63) | 1
    r = link.request(P.command(seq=0, client=client, **{**reset_fields(), "solver_max_steps": P.step_budget}))
    check(r, "Ok", what="Reset at the budget")
    long_step = P.command(seq=1, client=client, kind=P.kinds["Step"], session=r["session"], dt=1e6, tau_drive=1.0)
    got = {}

    def first():
        t0 = time.monotonic()
        got["long"] = link.request(long_step)
        got["long_s"] = time.monotonic() - t0

    th = threading.Thread(target=first)
    th.start()
    time.sleep(0.05)
    t0 = time.monotonic()
    r2 = other.request(P.command(seq=0, client=client ^ 4, kind=P.kinds["Get"], session=r["session"]))
    waited = time.monotonic() - t0
    th.join(timeout=60)
    other.close()
    check(got["long"], "TooManySteps", 0, what="the 1e6 s Step")
    assert got["long"]["time"] == 0.0, "the state stays"
    check(r2, "NeedsReset", what="the second controller, not the owner")
    print(f"{transport}: the 1e6 s Step took {got['long_s']:.3f} s; the second controller waited {waited:.3f} s")
    # A bound on liveness, not a benchmark: today's default budget takes about 1 s (docs/benchmarks.md).
    assert waited < 10.0, f"the second controller waited {waited:.1f} s"
