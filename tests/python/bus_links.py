"""The two transports of `spherebot serve` as seen from a Python controller,
written from docs/protocol.md: send a Command's bytes, get back the State
that answers it (same `seq` and `client`), re-sending while none comes.

    link = ZenohLink("r1", "tcp/127.0.0.1:7447")   # one query per command
    link = IoxLink("r1", prefix=None)              # zero-copy pub/sub + events
    state = link.request(command_bytes)            # a dict, protocol_doc.Layout.unpack
"""

import ctypes
import struct
import time

from protocol_doc import Protocol

P = Protocol()
STATE_MAGIC = P.messages["State"]["magic"]
# `State.flags` bit 0: a realtime-clock publication, not a reply (docs/protocol.md, State).
FLAG_PERIODIC = 1


def _iox_node(prefix, base):
    """An iceoryx2 node under `prefix` (as `serve --iox-prefix`) and a builder of the services under `base`."""
    import iceoryx2 as iox2

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    cfg = iox2.config.global_config()
    if prefix:
        cfg.global_cfg.prefix = iox2.FileName.new(prefix)
    node = iox2.NodeBuilder.new().config(cfg).create(iox2.ServiceType.Ipc)
    return node, lambda name: node.service_builder(iox2.ServiceName.new(base + name))


def _key(command):
    """The (seq, client) of a Command's bytes, where the Command layout puts them."""
    lay = P.layouts["Command"]

    def word(name):
        at = lay.offset(name)
        return struct.unpack_from("<Q", command, at)[0] if len(command) >= at + 8 else 0

    return word("seq"), word("client")


def _answers(state, command):
    seq, client = _key(command)
    return state["magic"] == STATE_MAGIC and state["seq"] == seq and state["client"] == client \
        and not state["flags"] & FLAG_PERIODIC


class ZenohLink:
    # The query key and the plant's liveliness token under `spherebot/<name>/`.
    KEY, ALIVE = "cmd", "alive/plant"

    def __init__(self, name, endpoint, timeout=20.0):
        import zenoh

        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
        self.session = zenoh.open(conf)
        self.key, self.timeout = f"spherebot/{name}/{self.KEY}", timeout
        deadline = time.monotonic() + timeout
        while not list(self.session.liveliness().get(f"spherebot/{name}/{self.ALIVE}", timeout=1.0)):
            if time.monotonic() > deadline:
                raise TimeoutError(f"spherebot/{name}/{self.ALIVE} not found on {endpoint}")
            time.sleep(0.1)

    def request_raw(self, payload):
        """The reply's bytes to any payload (first reply; re-sent while no queryable answers)."""
        for _ in range(50):
            for reply in self.session.get(self.key, payload=payload, timeout=self.timeout):
                return reply.ok.payload.to_bytes()
            time.sleep(0.05)
        raise TimeoutError("no reply from the plant")

    def request(self, command):
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            s = P.state(self.request_raw(command))
            if _answers(s, command):
                return s
        raise TimeoutError("no matching reply from the plant")

    def close(self):
        self.session.close()


class IoxLink:
    def __init__(self, robot, prefix=None, timeout=20.0):
        import iceoryx2 as iox2

        self.iox2, self.timeout = iox2, timeout
        self.cmd_type = P.layouts["Command"].ctype(P.messages["Command"]["type_name"])
        self.state_type = P.layouts["State"].ctype(P.messages["State"]["type_name"])
        node, service = _iox_node(prefix, f"spherebot/{robot}")
        # A command that does not fit the plant's buffer is not delivered (`send_copy` returns 0:
        # Busy at the sender, docs/protocol.md "Bounded memory") rather than waited for.
        self.publisher = (service("/command").publish_subscribe(self.cmd_type).open().publisher_builder()
                          .backpressure_strategy(iox2.BackpressureStrategy.DiscardData).create())
        self.subscriber = service("/state").publish_subscribe(self.state_type).open().subscriber_builder().create()
        self.notifier = service("/command/event").event().open().notifier_builder().create()
        self.listener = service("/state/event").event().open().listener_builder().create()
        self.node = node

    def request(self, command):
        iox2 = self.iox2
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self.publisher.send_copy(self.cmd_type.from_buffer_copy(command)):
                self.notifier.notify_with_custom_event_id(iox2.EventId.new(1))
            resend = time.monotonic() + 0.1
            while time.monotonic() < resend:
                sample = self.subscriber.receive()
                if sample is None:
                    self.listener.timed_wait(iox2.Duration.from_millis(20))
                    continue
                s = P.state(bytes(sample.payload().contents))
                if _answers(s, command):
                    return s
        raise TimeoutError("no reply from the plant")

    def close(self):
        for port in (self.listener, self.notifier, self.subscriber, self.publisher):
            port.delete()


def fleet_command(header, entries=()):
    """A FleetCommand's bytes (this page's magic and version unless given; `count` = the entries) and its entries'."""
    header.setdefault("magic", P.messages["FleetCommand"]["magic"])
    header.setdefault("version", P.fleet_format_version)
    header.setdefault("count", len(entries))
    entry = P.layouts["RobotInput"]
    return P.layouts["FleetCommand"].pack(**header), b"".join(entry.pack(**e) for e in entries)


def fleet_reply(head, body):
    """(FleetState header dict, RobotState entry dicts) of a reply's bytes."""
    h = P.layouts["FleetState"].unpack(head)
    size = P.messages["RobotState"]["size"]
    # The header's `count` says how many entries follow (an iceoryx2 payload view may be longer).
    if len(body) < h["count"] * size:
        raise ValueError(f"{len(body)} bytes for {h['count']} entries")
    entries = [P.layouts["RobotState"].unpack(body[i * size:(i + 1) * size]) for i in range(h["count"])]
    return h, entries


def _fleet_answers(h, header):
    seq, client = _key(header)
    return h["magic"] == P.messages["FleetState"]["magic"] and h["seq"] == seq and h["client"] == client


class ZenohFleetLink(ZenohLink):
    KEY, ALIVE = "fleet", "alive/fleet"

    def fleet_request(self, header, entries):
        size = P.messages["FleetState"]["size"]
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            b = self.request_raw(header + entries)
            h, e = fleet_reply(b[:size], b[size:])
            if _fleet_answers(h, header):
                return h, e
        raise TimeoutError("no matching reply from the fleet plant")


class IoxFleetLink:
    def __init__(self, fleet, prefix=None, timeout=20.0, robots=16):
        import iceoryx2 as iox2

        self.iox2, self.timeout = iox2, timeout
        names = {m: P.messages[m]["type_name"] for m in ("FleetCommand", "RobotInput", "FleetState", "RobotState")}
        self.types = {m: P.layouts[m].ctype(n) for m, n in names.items()}
        node, service = _iox_node(prefix, f"spherebot/{fleet}/fleet")
        t = self.types
        cmd = service("/command").publish_subscribe(iox2.Slice[t["RobotInput"]]).user_header(t["FleetCommand"]).open()
        state = service("/state").publish_subscribe(iox2.Slice[t["RobotState"]]).user_header(t["FleetState"]).open()
        self.publisher = (cmd.publisher_builder().initial_max_slice_len(robots)
                          .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
                          .backpressure_strategy(iox2.BackpressureStrategy.DiscardData).create())
        self.subscriber = state.subscriber_builder().create()
        self.notifier = service("/command/event").event().open().notifier_builder().create()
        self.listener = service("/state/event").event().open().listener_builder().create()
        self.node = node

    def send(self, header, entries):
        """Send the header as the sample's user header and the entries as its slice; the subscribers
        reached (0: not delivered, the plant's buffer is full)."""
        n = len(entries) // P.messages["RobotInput"]["size"]
        sample = self.publisher.loan_slice_uninit(n)
        ctypes.memmove(ctypes.addressof(sample.user_header().contents), header, len(header))
        if n:
            ctypes.memmove(sample.payload().as_ptr(), entries, len(entries))
        reached = sample.assume_init().send()
        if reached:
            self.notifier.notify_with_custom_event_id(self.iox2.EventId.new(1))
        return reached

    def fleet_request(self, header, entries):
        """Send the header as the sample's user header and the entries as its slice."""
        iox2 = self.iox2
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            self.send(header, entries)
            resend = time.monotonic() + 0.2
            while time.monotonic() < resend:
                s = self.subscriber.receive()
                if s is None:
                    self.listener.timed_wait(iox2.Duration.from_millis(20))
                    continue
                h, e = fleet_reply(bytes(s.user_header().contents), bytes(s.payload().as_memory_view()))
                if _fleet_answers(h, header):
                    return h, e
        raise TimeoutError("no reply from the fleet plant")

    def close(self):
        for port in (self.listener, self.notifier, self.subscriber, self.publisher):
            port.delete()
