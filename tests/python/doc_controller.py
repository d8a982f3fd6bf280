#!/usr/bin/env python3
"""A Python controller of `spherebot serve`, written only from
docs/protocol.md: every layout, magic, version, kind and status it uses is
read from that page's tables (`protocol_doc.py`), and it packs and unpacks
the little-endian bytes itself with `struct` (nothing imported from the
project's code). Drives paper-fig3 in lockstep and writes a CSV like
`spherebot simulate`.

    spherebot serve --transport zenoh --robot r1 --endpoint tcp/127.0.0.1:7447 &
    python tests/python/doc_controller.py --transport zenoh --robot r1 --endpoint tcp/127.0.0.1:7447 --out py.csv
    spherebot serve --transport iceoryx2 --robot r2 &
    python tests/python/doc_controller.py --transport iceoryx2 --robot r2 --out py.csv
"""

import argparse
import math
import random
import sys

from bus_links import IoxLink, ZenohLink
from protocol_doc import Protocol

P = Protocol()
OK = (P.status["Ok"], P.status["WarningContact"])


def paper_fig3():
    """docs/model.md's paper-fig3 parameters and initial state, in the Command's order."""
    r, i_shell = 0.3, 0.3
    m_shell = i_shell / (0.4 * r * r)
    params = [r, 0.15, m_shell, 25.0 - 6.0 - m_shell, 6.0, i_shell, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 9.81, 0.0, 0.0, 1.0]
    initial = [0.0] * 12
    initial[P.field_index["lean0"]] = math.pi / 4
    return params, initial


SOLVER = dict(solver_integrator=0, solver_rtol=1e-10, solver_atol=1e-10, solver_max_step=0.0,
              solver_min_step=1e-12, solver_max_steps=500_000)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--transport", choices=["zenoh", "iceoryx2"], required=True)
    ap.add_argument("--robot", required=True)
    ap.add_argument("--endpoint", default="tcp/127.0.0.1:7447", help="Zenoh endpoint of the plant")
    ap.add_argument("--prefix", help="iceoryx2 global.prefix (as `serve --iox-prefix`)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--interval", type=float, default=0.01)
    ap.add_argument("--timeout", type=float, default=20.0)
    a = ap.parse_args()

    if a.transport == "zenoh":
        link = ZenohLink(a.robot, a.endpoint, a.timeout)
    else:
        link = IoxLink(a.robot, a.prefix, a.timeout)
    client = random.getrandbits(63) | 1

    def exchange(seq, **fields):
        s = link.request(P.command(seq=seq, client=client, **fields))
        if s["status"] not in OK:
            raise RuntimeError(f"plant error status {s['status']} at seq {seq} (value {s['value']})")
        return s

    params, initial = paper_fig3()
    session = exchange(0, kind=P.kinds["Reset"], initial=initial, params=params, **SOLVER)["session"]
    seq = 1
    s = exchange(seq, kind=P.kinds["SetInputs"], session=session, tau_drive=1.0)
    rows = [(0.0, s["outputs"])]
    # The output times of `spherebot simulate`: k/N for an interval of 1/N s, else k*interval.
    n = math.ceil(a.duration / a.interval * (1.0 - 1e-12))
    per_second = round(1.0 / a.interval)
    exact = per_second >= 1 and abs(1.0 / per_second - a.interval) <= 1e-15 * a.interval
    t = 0.0
    for k in range(1, n + 1):
        target = min(k / per_second if exact else k * a.interval, a.duration)
        seq += 1
        s = exchange(seq, kind=P.kinds["Step"], session=session, dt=target - t, tau_drive=1.0)
        t = target
        rows.append((t, s["outputs"]))
    link.close()
    with open(a.out, "w") as f:
        f.write("t," + ",".join(P.outputs) + "\n")
        for t, o in rows:
            f.write(repr(t) + "," + ",".join(repr(v) for v in o) + "\n")
    print(f"{len(rows)} rows, session {session:016x}", file=sys.stderr)


if __name__ == "__main__":
    main()
