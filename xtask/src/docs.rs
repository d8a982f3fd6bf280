//! The generated parts of the Markdown pages: each is a block between
//! `<!-- generated: NAME -->` and `<!-- end: NAME -->`, written here from the
//! declarations (the message layouts, kinds and status codes of
//! `spherebot-proto`, the plant's names, the snapshot formats). `cargo xtask
//! docs` rewrites them; the test below fails when a committed page differs.

use std::fmt::Write as _;
use std::path::Path;

use spherebot_plant::names::Value;
use spherebot_plant::{Outputs, Plant, Scenario, SolverSettings, SNAPSHOT_MAGIC, SNAPSHOT_VERSION};
use spherebot_proto::core::field;
use spherebot_proto::msg::{
    FleetKind, Kind, Status, WireField, WireType, COMMAND_FIELDS, COMMAND_MAGIC, COMMAND_SIZE, FLEET_COMMAND_FIELDS,
    FLEET_COMMAND_MAGIC, FLEET_COMMAND_SIZE, FLEET_FORMAT_VERSION, FLEET_STATE_FIELDS, FLEET_STATE_MAGIC,
    FLEET_STATE_SIZE, FORMAT_VERSION, RETIRED_STATUS_CODES, ROBOT_INPUT_FIELDS, ROBOT_INPUT_SIZE, ROBOT_STATE_FIELDS,
    ROBOT_STATE_SIZE, STATE_FIELDS, STATE_MAGIC, STATE_SIZE,
};
use spherebot_proto::WireMessage;

/// One generated block: the page (relative to the workspace root), its name and its text.
pub struct Block {
    pub page: &'static str,
    pub name: &'static str,
    pub text: String,
}

const PROTOCOL: &str = "docs/protocol.md";
const MODEL: &str = "docs/model.md";

/// A Markdown table from its header and rows.
fn table<const N: usize>(header: [&str; N], rows: impl IntoIterator<Item = [String; N]>) -> String {
    let mut t = format!("| {} |\n|{}\n", header.join(" | "), "---|".repeat(N));
    for r in rows {
        let _ = writeln!(t, "| {} |", r.join(" | "));
    }
    t
}

fn rust_type(t: WireType) -> &'static str {
    match t {
        WireType::U16 => "u16",
        WireType::U32 => "u32",
        WireType::U64 => "u64",
        WireType::I32 => "i32",
        WireType::F64 => "f64",
    }
}

/// Python's `struct` code of a wire type.
fn struct_code(t: WireType) -> char {
    match t {
        WireType::U16 => 'H',
        WireType::U32 => 'I',
        WireType::U64 => 'Q',
        WireType::I32 => 'i',
        WireType::F64 => 'd',
    }
}

fn struct_format(fields: &[WireField]) -> String {
    let mut f = String::from("<");
    for w in fields {
        if w.count > 1 {
            f.push_str(&w.count.to_string());
        }
        f.push(struct_code(w.ty));
    }
    f
}

fn layout(fields: &[WireField]) -> String {
    table(
        ["field", "type", "offset", "size"],
        fields.iter().map(|w| {
            let ty = match w.count {
                1 => rust_type(w.ty).to_string(),
                n => format!("{}[{n}]", rust_type(w.ty)),
            };
            [format!("`{}`", w.name), format!("`{ty}`"), w.offset.to_string(), (w.count * w.ty.size()).to_string()]
        }),
    )
}

fn magic(m: Option<u32>) -> String {
    match m {
        Some(m) => format!("`0x{m:08X}` (`{}`)", String::from_utf8_lossy(&m.to_le_bytes())),
        None => "–".into(),
    }
}

/// The six messages: (name, direction, type name, magic, size, layout).
type Message = (&'static str, &'static str, &'static str, Option<u32>, usize, &'static [WireField]);

fn messages() -> [Message; 6] {
    use spherebot_proto::msg::{Command, FleetCommand, FleetStateMsg, RobotInput, RobotStateMsg, StateMsg};
    [
        ("Command", "controller → plant", Command::TYPE_NAME, Some(COMMAND_MAGIC), COMMAND_SIZE, COMMAND_FIELDS),
        ("State", "plant → controller", StateMsg::TYPE_NAME, Some(STATE_MAGIC), STATE_SIZE, STATE_FIELDS),
        (
            "FleetCommand",
            "controller → plant (header)",
            FleetCommand::TYPE_NAME,
            Some(FLEET_COMMAND_MAGIC),
            FLEET_COMMAND_SIZE,
            FLEET_COMMAND_FIELDS,
        ),
        ("RobotInput", "controller → plant (entry)", RobotInput::TYPE_NAME, None, ROBOT_INPUT_SIZE, ROBOT_INPUT_FIELDS),
        (
            "FleetState",
            "plant → controller (header)",
            FleetStateMsg::TYPE_NAME,
            Some(FLEET_STATE_MAGIC),
            FLEET_STATE_SIZE,
            FLEET_STATE_FIELDS,
        ),
        (
            "RobotState",
            "plant → controller (entry)",
            RobotStateMsg::TYPE_NAME,
            None,
            ROBOT_STATE_SIZE,
            ROBOT_STATE_FIELDS,
        ),
    ]
}

fn protocol_blocks() -> Vec<Block> {
    let b = |name, text| Block { page: PROTOCOL, name, text };
    let mut statuses: Vec<(u16, [String; 3])> = Status::ALL
        .iter()
        .map(|s| (*s as u16, [(*s as u16).to_string(), format!("`{s:?}`"), s.describe().to_string()]))
        .collect();
    for code in RETIRED_STATUS_CODES {
        statuses.push((code, [code.to_string(), "(retired)".into(), "never sent, never reused".into()]));
    }
    statuses.sort_by_key(|(c, _)| *c);
    let initial: Vec<&str> = spherebot_plant::InitialConditions::names().collect();
    let params: Vec<&str> = spherebot_plant::Params::names().collect();
    let solver: Vec<&str> = SolverSettings::FIELDS.iter().map(|f| f.name).collect();
    let mut index = Vec::new();
    for (i, n) in initial.iter().enumerate() {
        index.push([(field::INITIAL as usize + i).to_string(), format!("`initial[{i}]`"), format!("`{n}`")]);
    }
    for (i, n) in params.iter().enumerate() {
        index.push([(field::PARAMS as usize + i).to_string(), format!("`params[{i}]`"), format!("`{n}`")]);
    }
    for (i, n) in solver.iter().enumerate() {
        index.push([(field::SOLVER_INTEGRATOR as usize + i).to_string(), format!("`solver_{n}`"), format!("`{n}`")]);
    }
    for (at, n) in [(field::TAU_DRIVE, "tau_drive"), (field::TAU_STEER, "tau_steer")] {
        index.push([at.to_string(), format!("`{n}`"), format!("`{n}`")]);
    }
    let msgs = messages();
    let layout_of = |name: &str| layout(msgs.iter().find(|m| m.0 == name).expect("a message").5);
    vec![
        b(
            "format-version",
            table(
                ["constant", "messages", "value"],
                [
                    ["`FORMAT_VERSION`".into(), "Command, State".into(), FORMAT_VERSION.to_string()],
                    [
                        "`FLEET_FORMAT_VERSION`".into(),
                        "FleetCommand, FleetState".into(),
                        FLEET_FORMAT_VERSION.to_string(),
                    ],
                ],
            ),
        ),
        b(
            "message-sizes",
            table(
                ["message", "direction", "iceoryx2 type name", "magic", "size"],
                msgs.iter().map(|m| [m.0.into(), m.1.into(), format!("`{}`", m.2), magic(m.3), m.4.to_string()]),
            ),
        ),
        b(
            "kinds",
            table(
                ["kind", "name", "meaning"],
                Kind::ALL.map(|k| [(k as u16).to_string(), format!("`{k:?}`"), k.describe().into()]),
            ),
        ),
        b("status-codes", table(["code", "name", "meaning"], statuses.into_iter().map(|(_, r)| r))),
        b("field-index", table(["index", "field", "name"], index)),
        b("command-layout", layout_of("Command")),
        b("state-layout", layout_of("State")),
        b(
            "fleet-kinds",
            table(
                ["kind", "name", "meaning"],
                FleetKind::ALL.map(|k| [(k as u16).to_string(), format!("`{k:?}`"), k.describe().into()]),
            ),
        ),
        b("fleet-command-layout", layout_of("FleetCommand")),
        b("robot-input-layout", layout_of("RobotInput")),
        b("fleet-state-layout", layout_of("FleetState")),
        b("robot-state-layout", layout_of("RobotState")),
        b(
            "step-budget",
            format!(
                "The plant's default step budget is **{}** internal steps (`spherebot serve --step-budget N` sets \
                 another).\n",
                spherebot_proto::core::DEFAULT_STEP_BUDGET
            ),
        ),
        b("request-queues", bounds_table(&spherebot_proto::bounds::REQUEST_QUEUES)),
        b("stream-depths", bounds_table(&spherebot_proto::bounds::STREAMS)),
        b(
            "flood-rss-bound",
            format!(
                "Under a flood of commands the plant's RSS grows by less than **{}** MiB (after a first flood \
                 as warm-up).\n",
                spherebot_proto::bounds::FLOOD_RSS_GROWTH_MIB
            ),
        ),
        b(
            "python-struct-formats",
            table(
                ["message", "struct format", "size"],
                msgs.iter().map(|m| [m.0.into(), format!("`{}`", struct_format(m.5)), m.4.to_string()]),
            ),
        ),
    ]
}

/// A table of request queues or streams (`spherebot_proto::bounds`).
fn bounds_table(bounds: &[spherebot_proto::bounds::Bound]) -> String {
    table(
        ["transport", "what", "depth", "per", "when full"],
        bounds
            .iter()
            .map(|b| [b.transport.into(), b.what.into(), b.depth.to_string(), b.per.into(), b.when_full.into()]),
    )
}

fn model_blocks() -> Vec<Block> {
    let b = |name, text| Block { page: MODEL, name, text };
    let outputs = table(
        ["index", "name", "unit", "value reference", "paper", "meaning"],
        Outputs::FIELDS.iter().enumerate().map(|(i, f)| {
            [
                i.to_string(),
                format!("`{}`", f.name),
                f.unit.into(),
                f.vr.map_or("–".into(), |v| v.to_string()),
                f.symbol.into(),
                f.description.into(),
            ]
        }),
    );
    let fmu = Outputs::FIELDS.iter().filter(|f| f.vr.is_some()).count();
    let not_fmu: Vec<String> =
        Outputs::FIELDS.iter().filter(|f| f.vr.is_none()).map(|f| format!("`{}`", f.name)).collect();
    let count = format!(
        "{} outputs (`N_OUTPUTS`); the FMU exposes {fmu} of them (all but {}).\n",
        Outputs::FIELDS.len(),
        not_fmu.join(" and ")
    );
    let sc = Scenario::builtin("paper-fig3").expect("a built-in scenario");
    let snapshot = Plant::new(sc.params, sc.initial, sc.solver).expect("valid").snapshot().to_bytes().len();
    let formats = table(
        ["format", "magic", "version", "size"],
        [
            [
                "plant snapshot (`Snapshot::to_bytes`)".into(),
                format!("`{}`", String::from_utf8_lossy(&SNAPSHOT_MAGIC)),
                SNAPSHOT_VERSION.to_string(),
                snapshot.to_string(),
            ],
            [
                "FMU state (`fmu/src/state_bytes.rs`)".into(),
                format!("`{}`", String::from_utf8_lossy(&spherebot_fmu::state_bytes::MAGIC)),
                spherebot_fmu::state_bytes::VERSION.to_string(),
                "–".into(),
            ],
        ],
    );
    let number = |v: Value| match v {
        Value::Integer(i) => i.to_string(),
        Value::Real(x) if x != 0.0 && x.abs() < 1e-3 => format!("{x:e}"),
        Value::Real(x) => x.to_string(),
    };
    let solver = table(
        ["setting", "default", "bound", "meaning"],
        SolverSettings::FIELDS.iter().map(|f| {
            let default = match f.name {
                "integrator" => format!("`{}`", SolverSettings::default().integrator.name()),
                _ => number(f.default_value()),
            };
            [format!("`{}`", f.name), default, f.bounds.describe(), f.description.into()]
        }),
    );
    vec![b("outputs", outputs), b("output-count", count), b("snapshot-format", formats), b("solver-settings", solver)]
}

/// The project crates each crate of the workspace depends on (normal
/// dependencies of its `Cargo.toml`), as a table of the README.
fn crate_dependencies(root: &Path) -> Result<String, String> {
    let read = |p: &Path| -> Result<toml::Table, String> {
        let text = std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        text.parse::<toml::Table>().map_err(|e| format!("{}: {e}", p.display()))
    };
    let ws = read(&root.join("Cargo.toml"))?;
    let members = ws["workspace"]["members"].as_array().ok_or("workspace.members is not a list")?;
    let mut rows = Vec::new();
    for m in members.iter().filter_map(|m| m.as_str()) {
        let t = read(&root.join(m).join("Cargo.toml"))?;
        let name = t["package"]["name"].as_str().unwrap_or(m).to_string();
        let deps: Vec<String> = t
            .get("dependencies")
            .and_then(|d| d.as_table())
            .map(|d| d.keys().filter(|k| k.starts_with("spherebot-")).map(|k| format!("`{k}`")).collect())
            .unwrap_or_default();
        rows.push([format!("`{name}`"), format!("`{m}/`"), if deps.is_empty() { "–".into() } else { deps.join(", ") }]);
    }
    Ok(table(["crate", "folder", "depends on (project crates)"], rows))
}

/// Every generated block of every page.
pub fn blocks(root: &Path) -> Result<Vec<Block>, String> {
    let mut v = protocol_blocks();
    v.extend(model_blocks());
    v.push(Block { page: "README.md", name: "crate-dependencies", text: crate_dependencies(root)? });
    Ok(v)
}

/// `text` (the page `page`) with every generated block replaced by its
/// current text; an error names a marker that has no block, a block whose
/// marker is missing, or an unterminated block.
pub fn render(page: &str, text: &str, blocks: &[Block]) -> Result<String, String> {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let mut seen = Vec::new();
    while let Some(at) = rest.find("<!-- generated: ") {
        let after = &rest[at + "<!-- generated: ".len()..];
        let name = after.split(" -->").next().unwrap_or_default();
        let open = format!("<!-- generated: {name} -->\n");
        let close = format!("<!-- end: {name} -->");
        let Some(end) = rest[at..].find(&close) else {
            return Err(format!("{page}: block `{name}` has no `{close}`"));
        };
        let block = blocks
            .iter()
            .find(|b| b.page == page && b.name == name)
            .ok_or_else(|| format!("{page}: no generator for block `{name}` (see xtask/src/docs.rs)"))?;
        out.push_str(&rest[..at]);
        out.push_str(&open);
        out.push_str(&block.text);
        out.push_str(&close);
        rest = &rest[at + end + close.len()..];
        seen.push(name.to_string());
    }
    out.push_str(rest);
    if let Some(b) = blocks.iter().find(|b| b.page == page && !seen.iter().any(|s| s == b.name)) {
        return Err(format!("{page}: the marker `<!-- generated: {} -->` is missing", b.name));
    }
    Ok(out)
}

/// The pages that carry generated blocks.
pub fn pages(blocks: &[Block]) -> Vec<&'static str> {
    let mut p: Vec<&str> = blocks.iter().map(|b| b.page).collect();
    p.dedup();
    p
}

/// Rewrite every page under `root` (`check`: only report); returns the pages that were (or would be) changed.
pub fn update(root: &Path, check: bool) -> Result<Vec<String>, String> {
    let blocks = blocks(root)?;
    let mut changed = Vec::new();
    for page in pages(&blocks) {
        let path = root.join(page);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let new = render(page, &text, &blocks)?;
        if new != text {
            changed.push(page.to_string());
            if !check {
                std::fs::write(&path, new).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            }
        }
    }
    Ok(changed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
    }

    #[test]
    fn committed_pages_match_the_declarations() {
        let stale = update(&root(), true).unwrap();
        assert!(stale.is_empty(), "generated blocks are out of date in {stale:?}: run `cargo xtask docs` and commit");
    }

    #[test]
    fn a_hand_edit_inside_a_block_is_found() {
        let blocks = blocks(&root()).unwrap();
        let text = std::fs::read_to_string(root().join(PROTOCOL)).unwrap();
        let edited = text.replacen("| `StaleSeq` |", "| `Stale` |", 1);
        assert_ne!(edited, text, "the status table has a `StaleSeq` row");
        assert_eq!(render(PROTOCOL, &edited, &blocks).unwrap(), text);
        let unknown = text.replacen("<!-- generated: kinds -->", "<!-- generated: kindz -->", 1);
        assert!(render(PROTOCOL, &unknown, &blocks).unwrap_err().contains("kindz"));
    }

    #[test]
    fn struct_formats_count_every_field() {
        for m in messages() {
            let n: usize = m.5.iter().map(|w| w.count * w.ty.size()).sum();
            assert_eq!(n, m.4, "{}: the fields cover the message, no implicit padding", m.0);
        }
    }
}
