"""The bus protocol as docs/protocol.md states it, read from the page's
tables and nothing else: versions, magics, sizes, iceoryx2 type names,
kinds, status codes, field layouts and `struct` formats, and the output
names of docs/model.md. The documentation-only controllers and the
conformance test build every message from this, so a table that disagrees
with the plant fails them.
"""

import ctypes
import re
import struct
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROTOCOL = ROOT / "docs" / "protocol.md"
MODEL = ROOT / "docs" / "model.md"

# A field type of the layout tables: its `struct` code and its ctypes type.
TYPES = {
    "u16": ("H", ctypes.c_uint16),
    "u32": ("I", ctypes.c_uint32),
    "i32": ("i", ctypes.c_int32),
    "u64": ("Q", ctypes.c_uint64),
    "f64": ("d", ctypes.c_double),
}


def tables(path):
    """Every Markdown table of `path` after a `<!-- generated: NAME -->` marker, as NAME -> rows of cells."""
    out, name, rows = {}, None, None
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"<!-- generated: ([a-z0-9-]+) -->", line)
        if m:
            name, rows = m.group(1), []
            continue
        if name and line.startswith("<!-- end: "):
            out[name] = rows
            name = None
            continue
        if name is not None and line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                rows.append(cells)
    return out


def code(cell):
    """The text inside backticks of a cell, else the cell."""
    m = re.search(r"`([^`]*)`", cell)
    return m.group(1) if m else cell


def _by_header(rows):
    header = rows[0]
    return [dict(zip(header, r)) for r in rows[1:]]


class Layout:
    """One message's fields: name, type, count (1 or the array length), offset, size."""

    def __init__(self, rows):
        self.fields = []
        for r in _by_header(rows):
            m = re.fullmatch(r"([a-z0-9]+)(?:\[(\d+)\])?", code(r["type"]))
            base, count = m.group(1), int(m.group(2) or 1)
            self.fields.append((code(r["field"]), base, count, int(r["offset"]), int(r["size"])))
        self.format = "<" + "".join((f"{n}" if n > 1 else "") + TYPES[t][0] for _, t, n, _, _ in self.fields)
        self.struct = struct.Struct(self.format)

    def offset(self, name):
        return next(o for f, _, _, o, _ in self.fields if f == name)

    def pack(self, **values):
        """The message's bytes; a field not given is 0."""
        flat = []
        for f, t, n, _, _ in self.fields:
            v = values.pop(f, [0] * n if n > 1 else 0)
            flat.extend(list(v) + [0] * (n - len(v)) if n > 1 else [v])
        if values:
            raise KeyError(f"no such fields: {sorted(values)}")
        return self.struct.pack(*flat)

    def unpack(self, data):
        v, out, i = self.struct.unpack(data), {}, 0
        for f, _, n, _, _ in self.fields:
            out[f] = list(v[i:i + n]) if n > 1 else v[i]
            i += n
        return out

    def ctype(self, type_name):
        """A ctypes structure of this layout whose `type_name()` is the iceoryx2 type name."""
        fields = [(f, TYPES[t][1] * n if n > 1 else TYPES[t][1]) for f, t, n, _, _ in self.fields]
        return type(type_name, (ctypes.Structure,), {"_fields_": fields, "type_name": staticmethod(lambda: type_name)})


class Protocol:
    def __init__(self, path=PROTOCOL, model=MODEL):
        t = tables(path)
        self.tables = t
        versions = {code(r["constant"]): int(r["value"]) for r in _by_header(t["format-version"])}
        self.format_version = versions["FORMAT_VERSION"]
        self.fleet_format_version = versions["FLEET_FORMAT_VERSION"]
        self.messages = {}
        for r in _by_header(t["message-sizes"]):
            magic = code(r["magic"])
            self.messages[r["message"]] = {
                "type_name": code(r["iceoryx2 type name"]),
                "magic": int(magic, 16) if magic.startswith("0x") else None,
                "size": int(r["size"]),
            }
        self.kinds = {code(r["name"]): int(r["kind"]) for r in _by_header(t["kinds"])}
        self.fleet_kinds = {code(r["name"]): int(r["kind"]) for r in _by_header(t["fleet-kinds"])}
        self.status = {code(r["name"]): int(r["code"]) for r in _by_header(t["status-codes"]) if r["name"].startswith("`")}
        self.field_index = {code(r["name"]): int(r["index"]) for r in _by_header(t["field-index"])}
        self.layouts = {
            "Command": Layout(t["command-layout"]),
            "State": Layout(t["state-layout"]),
            "FleetCommand": Layout(t["fleet-command-layout"]),
            "RobotInput": Layout(t["robot-input-layout"]),
            "FleetState": Layout(t["fleet-state-layout"]),
            "RobotState": Layout(t["robot-state-layout"]),
        }
        self.struct_formats = {r["message"]: (code(r["struct format"]), int(r["size"])) for r in _by_header(t["python-struct-formats"])}
        self.outputs = [code(r["name"]) for r in _by_header(tables(model)["outputs"])]
        budget = re.search(r"<!-- generated: step-budget -->\n.*?\*\*(\d+)\*\*", path.read_text(encoding="utf-8"), re.S)
        self.step_budget = int(budget.group(1))
        # (transport, "robot" | "fleet") -> how many commands the plant queues before Busy.
        self.request_queues = {(r["transport"].lower(), r["what"].split()[0]): int(r["depth"])
                               for r in _by_header(t["request-queues"])}
        rss = re.search(r"<!-- generated: flood-rss-bound -->\n.*?\*\*(\d+)\*\*", path.read_text(encoding="utf-8"), re.S)
        self.flood_rss_mib = int(rss.group(1))

    def command(self, **values):
        """A Command's bytes with this page's magic and version unless given."""
        values.setdefault("magic", self.messages["Command"]["magic"])
        values.setdefault("version", self.format_version)
        return self.layouts["Command"].pack(**values)

    def state(self, data):
        return self.layouts["State"].unpack(data)
