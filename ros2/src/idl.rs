//! Interface definitions (`.msg` / `.srv` / `.action` text kept in `ros2/interfaces/`),
//! their type descriptions and REP 2011 type hashes (RIHS01), and the
//! `ros2msg` schema text that MCAP recordings carry.
//!
//! The hash is computed here from the definitions, by the rule of rosidl's
//! `rosidl_generator_type_description`: the type description of the type and
//! of every type it references (sorted by name), each field as `name` and
//! `type` (`type_id`, `capacity`, `string_capacity`, `nested_type_name`),
//! default values removed, written as JSON with `", "` and `": "` separators
//! and hashed with SHA-256. A service is the type with the fields
//! `request_message`, `response_message` and `event_message`; its event
//! message is `<Srv>_Event { service_msgs/ServiceEventInfo info;
//! <Srv>_Request[<=1] request; <Srv>_Response[<=1] response }`. An empty
//! message has the one field `uint8 structure_needs_at_least_one_member`.
//! An action is expanded into its messages and services as rosidl expands it
//! ([`ACTION_PARTS`]); each generated service is hashed like any `.srv`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use sha2::{Digest, Sha256};

use crate::error::IdlError;

/// The definition files: (path under `interfaces/`, text), each path written once.
macro_rules! definition_files {
    ($($path:literal),* $(,)?) => {
        &[$(($path, include_str!(concat!("../interfaces/", $path)))),*]
    };
}

/// Every interface definition file of the crate: (path under `interfaces/`, text).
pub const DEFINITION_FILES: &[(&str, &str)] = definition_files![
    "builtin_interfaces/msg/Time.msg",
    "geometry_msgs/msg/Point.msg",
    "geometry_msgs/msg/Pose.msg",
    "geometry_msgs/msg/PoseWithCovariance.msg",
    "geometry_msgs/msg/Quaternion.msg",
    "geometry_msgs/msg/Transform.msg",
    "geometry_msgs/msg/TransformStamped.msg",
    "geometry_msgs/msg/Twist.msg",
    "geometry_msgs/msg/TwistWithCovariance.msg",
    "geometry_msgs/msg/Vector3.msg",
    "nav_msgs/msg/Odometry.msg",
    "rosgraph_msgs/msg/Clock.msg",
    "sensor_msgs/msg/Imu.msg",
    "sensor_msgs/msg/JointState.msg",
    "service_msgs/msg/ServiceEventInfo.msg",
    "action_msgs/msg/GoalInfo.msg",
    "action_msgs/msg/GoalStatus.msg",
    "action_msgs/msg/GoalStatusArray.msg",
    "action_msgs/srv/CancelGoal.srv",
    "simulation_interfaces/action/SimulateSteps.action",
    "simulation_interfaces/msg/Result.msg",
    "simulation_interfaces/msg/SimulationState.msg",
    "simulation_interfaces/msg/SimulatorFeatures.msg",
    "simulation_interfaces/srv/GetSimulationState.srv",
    "simulation_interfaces/srv/GetSimulatorFeatures.srv",
    "simulation_interfaces/srv/ResetSimulation.srv",
    "simulation_interfaces/srv/SetSimulationState.srv",
    "simulation_interfaces/srv/StepSimulation.srv",
    "std_msgs/msg/Float64MultiArray.msg",
    "std_msgs/msg/Header.msg",
    "std_msgs/msg/MultiArrayDimension.msg",
    "std_msgs/msg/MultiArrayLayout.msg",
    "std_msgs/msg/String.msg",
    "tf2_msgs/msg/TFMessage.msg",
    "unique_identifier_msgs/msg/UUID.msg",
];

/// The value type of a field (REP 2011's `FIELD_TYPE_*` without the container suffix).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ValueType {
    /// A primitive type, with its REP 2011 type id (2 … 16).
    Primitive(&'static str, u8),
    /// `string`, or `string<=N` (bound in `string_capacity`).
    String,
    /// `wstring`.
    WString,
    /// A nested message, fully qualified `pkg/msg/Name`.
    Nested(String),
}

/// How a field repeats its value type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    /// A single value.
    Single,
    /// `T[N]`.
    Array(u64),
    /// `T[<=N]`.
    BoundedSequence(u64),
    /// `T[]`.
    UnboundedSequence,
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// Field name.
    pub name: String,
    /// Value type.
    pub value: ValueType,
    /// Container.
    pub container: Container,
    /// `string<=N` bound, 0 if unbounded.
    pub string_capacity: u64,
}

impl Field {
    /// REP 2011 `type_id`.
    pub fn type_id(&self) -> u8 {
        let base = match &self.value {
            ValueType::Primitive(_, id) => *id,
            ValueType::String if self.string_capacity > 0 => 21,
            ValueType::String => 17,
            ValueType::WString => 18,
            ValueType::Nested(_) => 1,
        };
        base + match self.container {
            Container::Single => 0,
            Container::Array(_) => 48,
            Container::BoundedSequence(_) => 96,
            Container::UnboundedSequence => 144,
        }
    }

    /// REP 2011 `capacity`.
    pub fn capacity(&self) -> u64 {
        match self.container {
            Container::Array(n) | Container::BoundedSequence(n) => n,
            _ => 0,
        }
    }

    /// REP 2011 `nested_type_name` (empty for non-nested fields).
    pub fn nested_type_name(&self) -> &str {
        match &self.value {
            ValueType::Nested(n) => n,
            _ => "",
        }
    }
}

/// One individual type description: a type name (`pkg/msg/Name`) and its fields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeDescription {
    /// `pkg/msg/Name`, `pkg/srv/Name`, `pkg/srv/Name_Request`, …
    pub type_name: String,
    /// Fields in declaration order.
    pub fields: Vec<Field>,
    /// The definition text as written (for `ros2msg` schemas); empty for
    /// generated types (service and event types).
    pub text: String,
}

fn primitive(t: &str) -> Option<(&'static str, u8)> {
    Some(match t {
        "int8" => ("int8", 2),
        "uint8" => ("uint8", 3),
        // rosidl maps the .msg `char` to uint8 and `byte` to octet.
        "char" => ("uint8", 3),
        "int16" => ("int16", 4),
        "uint16" => ("uint16", 5),
        "int32" => ("int32", 6),
        "uint32" => ("uint32", 7),
        "int64" => ("int64", 8),
        "uint64" => ("uint64", 9),
        "float32" => ("float32", 10),
        "float64" => ("float64", 11),
        "bool" => ("bool", 15),
        "byte" => ("byte", 16),
        _ => return None,
    })
}

fn parse_bound(s: &str, line: usize, type_name: &str) -> Result<u64, IdlError> {
    s.parse::<u64>().map_err(|_| IdlError::Syntax {
        type_name: type_name.to_string(),
        line,
        reason: format!("bad bound {s:?}"),
    })
}

/// Parse the fields of one `.msg` text (comments, blank lines and constants
/// skipped). `package` resolves unqualified nested types; `Header` is
/// `std_msgs/msg/Header` as in rosidl.
pub fn parse_msg(type_name: &str, package: &str, text: &str) -> Result<Vec<Field>, IdlError> {
    let mut fields = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let syntax = |reason: &str| IdlError::Syntax {
            type_name: type_name.to_string(),
            line: line_no,
            reason: reason.to_string(),
        };
        let mut parts = line.split_whitespace();
        let ty = parts.next().ok_or_else(|| syntax("missing type"))?;
        let rest: String = parts.collect::<Vec<_>>().join(" ");
        if rest.is_empty() {
            return Err(syntax("missing field name"));
        }
        // A constant: `TYPE NAME = VALUE` (or `TYPE NAME=VALUE`).
        let name_part = rest.split_whitespace().next().unwrap_or("");
        if rest.contains('=') && (name_part.contains('=') || rest[name_part.len()..].trim_start().starts_with('=')) {
            continue;
        }
        let name = name_part.to_string();
        if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') || name.is_empty() {
            return Err(syntax("bad field name"));
        }
        // Container suffix.
        let (base, container) = match ty.find('[') {
            None => (ty, Container::Single),
            Some(p) => {
                let inner = ty[p + 1..].strip_suffix(']').ok_or_else(|| syntax("unclosed '['"))?;
                let c = if inner.is_empty() {
                    Container::UnboundedSequence
                } else if let Some(n) = inner.strip_prefix("<=") {
                    Container::BoundedSequence(parse_bound(n, line_no, type_name)?)
                } else {
                    Container::Array(parse_bound(inner, line_no, type_name)?)
                };
                (&ty[..p], c)
            }
        };
        let (value, string_capacity) = if let Some((n, id)) = primitive(base) {
            (ValueType::Primitive(n, id), 0)
        } else if base == "string" {
            (ValueType::String, 0)
        } else if let Some(b) = base.strip_prefix("string<=") {
            (ValueType::String, parse_bound(b, line_no, type_name)?)
        } else if base == "wstring" {
            (ValueType::WString, 0)
        } else {
            let nested = match base.split('/').collect::<Vec<_>>().as_slice() {
                ["Header"] => "std_msgs/msg/Header".to_string(),
                [name] => format!("{package}/msg/{name}"),
                [pkg, name] => format!("{pkg}/msg/{name}"),
                [pkg, "msg", name] => format!("{pkg}/msg/{name}"),
                _ => return Err(syntax("bad type name")),
            };
            (ValueType::Nested(nested), 0)
        };
        fields.push(Field { name, value, container, string_capacity });
    }
    Ok(fields)
}

const EMPTY_MEMBER: &str = "structure_needs_at_least_one_member";

fn non_empty(mut fields: Vec<Field>) -> Vec<Field> {
    if fields.is_empty() {
        fields.push(Field {
            name: EMPTY_MEMBER.into(),
            value: ValueType::Primitive("uint8", 3),
            container: Container::Single,
            string_capacity: 0,
        });
    }
    fields
}

fn nested(name: &str, ty: &str, container: Container) -> Field {
    Field { name: name.into(), value: ValueType::Nested(ty.into()), container, string_capacity: 0 }
}

/// The parts of a `.srv` (2) or `.action` (3) text, split at its `---` lines.
fn split_parts<const N: usize>(type_name: &str, text: &str) -> Result<[String; N], IdlError> {
    let mut parts: [String; N] = std::array::from_fn(|_| String::new());
    let mut i = 0;
    for l in text.lines() {
        if l.trim() == "---" {
            i += 1;
            if i == N {
                return Err(IdlError::Syntax {
                    type_name: type_name.into(),
                    line: 0,
                    reason: format!("more than {} '---' lines", N - 1),
                });
            }
        } else {
            parts[i].push_str(l);
            parts[i].push('\n');
        }
    }
    if i + 1 != N {
        return Err(IdlError::Syntax {
            type_name: type_name.into(),
            line: 0,
            reason: format!("{i} '---' lines, expected {}", N - 1),
        });
    }
    Ok(parts)
}

fn insert(types: &mut BTreeMap<String, TypeDescription>, type_name: &str, fields: Vec<Field>, text: String) {
    types.insert(type_name.into(), TypeDescription { type_name: type_name.into(), fields: non_empty(fields), text });
}

/// A service `tn` (`pkg/srv/Name`, or `pkg/action/Name_SendGoal`, …) from its
/// request and response fields (and their text): `tn_Request`,
/// `tn_Response`, `tn_Event` and the service type itself.
fn add_service(
    types: &mut BTreeMap<String, TypeDescription>,
    tn: &str,
    request: (Vec<Field>, String),
    response: (Vec<Field>, String),
) {
    let (rq, rs, ev) = (format!("{tn}_Request"), format!("{tn}_Response"), format!("{tn}_Event"));
    insert(types, &rq, request.0, request.1);
    insert(types, &rs, response.0, response.1);
    let ev_fields = vec![
        nested("info", "service_msgs/msg/ServiceEventInfo", Container::Single),
        nested("request", &rq, Container::BoundedSequence(1)),
        nested("response", &rs, Container::BoundedSequence(1)),
    ];
    insert(types, &ev, ev_fields, String::new());
    let srv_fields = vec![
        nested("request_message", &rq, Container::Single),
        nested("response_message", &rs, Container::Single),
        nested("event_message", &ev, Container::Single),
    ];
    insert(types, tn, srv_fields, String::new());
}

/// The types rosidl makes of one `pkg/action/Name.action` (rosidl_parser's
/// `Action`), as suffixes of `pkg/action/Name`: the three messages of the
/// file, the two services and the feedback message, and the action type.
pub const ACTION_PARTS: &[&str] = &["_Goal", "_Result", "_Feedback", "_SendGoal", "_GetResult", "_FeedbackMessage", ""];

/// `unique_identifier_msgs/msg/UUID`, the goal id of every action.
const UUID: &str = "unique_identifier_msgs/msg/UUID";

/// Expand an action `tn` = `pkg/action/Name` as rosidl_parser does:
/// `Name_Goal`, `Name_Result`, `Name_Feedback` (the three parts of the file);
/// `Name_SendGoal` { `UUID goal_id`, `Name_Goal goal` } → { `bool accepted`,
/// `builtin_interfaces/Time stamp` }; `Name_GetResult` { `UUID goal_id` } →
/// { `int8 status`, `Name_Result result` }; `Name_FeedbackMessage`
/// { `UUID goal_id`, `Name_Feedback feedback` }; and the action type
/// (rosidl_generator_type_description): `goal`, `result`, `feedback`,
/// `send_goal_service`, `get_result_service`, `feedback_message`.
fn add_action(types: &mut BTreeMap<String, TypeDescription>, tn: &str, pkg: &str, text: &str) -> Result<(), IdlError> {
    let [goal, result, feedback] = split_parts::<3>(tn, text)?;
    let t = |suffix: &str| format!("{tn}{suffix}");
    for (suffix, part) in [("_Goal", goal), ("_Result", result), ("_Feedback", feedback)] {
        let fields = parse_msg(&t(suffix), pkg, &part)?;
        insert(types, &t(suffix), fields, part);
    }
    let one = Container::Single;
    let prim = |name: &str, p: (&'static str, u8)| Field {
        name: name.into(),
        value: ValueType::Primitive(p.0, p.1),
        container: one,
        string_capacity: 0,
    };
    add_service(
        types,
        &t("_SendGoal"),
        (vec![nested("goal_id", UUID, one), nested("goal", &t("_Goal"), one)], String::new()),
        (vec![prim("accepted", ("bool", 15)), nested("stamp", "builtin_interfaces/msg/Time", one)], String::new()),
    );
    add_service(
        types,
        &t("_GetResult"),
        (vec![nested("goal_id", UUID, one)], String::new()),
        (vec![prim("status", ("int8", 2)), nested("result", &t("_Result"), one)], String::new()),
    );
    insert(
        types,
        &t("_FeedbackMessage"),
        vec![nested("goal_id", UUID, one), nested("feedback", &t("_Feedback"), one)],
        String::new(),
    );
    let action_fields = vec![
        nested("goal", &t("_Goal"), one),
        nested("result", &t("_Result"), one),
        nested("feedback", &t("_Feedback"), one),
        nested("send_goal_service", &t("_SendGoal"), one),
        nested("get_result_service", &t("_GetResult"), one),
        nested("feedback_message", &t("_FeedbackMessage"), one),
    ];
    insert(types, tn, action_fields, String::new());
    Ok(())
}

/// A `RIHS01` type hash (the 32 bytes of the SHA-256).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TypeHash(pub [u8; 32]);

impl std::fmt::Display for TypeHash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RIHS01_")?;
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

/// All type descriptions of the crate's interfaces, by type name.
#[derive(Debug, Clone)]
pub struct Registry {
    types: BTreeMap<String, TypeDescription>,
}

impl Registry {
    /// Parse every file of [`DEFINITION_FILES`].
    pub fn builtin() -> Result<Self, IdlError> {
        Self::from_files(DEFINITION_FILES.iter().copied())
    }

    /// Parse definition files given as (`pkg/msg/Name.msg`, `pkg/srv/Name.srv`
    /// or `pkg/action/Name.action`, text). An action is expanded as rosidl
    /// expands it (see [`ACTION_PARTS`]).
    pub fn from_files<'a>(files: impl IntoIterator<Item = (&'a str, &'a str)>) -> Result<Self, IdlError> {
        let mut types = BTreeMap::new();
        for (path, text) in files {
            let bad = || IdlError::BadPath(path.to_string());
            let (stem, kind) = if let Some(s) = path.strip_suffix(".msg") {
                (s, "msg")
            } else if let Some(s) = path.strip_suffix(".srv") {
                (s, "srv")
            } else if let Some(s) = path.strip_suffix(".action") {
                (s, "action")
            } else {
                return Err(bad());
            };
            let parts: Vec<&str> = stem.split('/').collect();
            let [pkg, dir, name] = parts.as_slice() else { return Err(bad()) };
            if *dir != kind {
                return Err(bad());
            }
            let tn = format!("{pkg}/{kind}/{name}");
            match kind {
                "msg" => {
                    let fields = non_empty(parse_msg(&tn, pkg, text)?);
                    types.insert(tn.clone(), TypeDescription { type_name: tn, fields, text: text.to_string() });
                }
                "srv" => {
                    let [req, resp] = split_parts::<2>(&tn, text)?;
                    let rq_fields = parse_msg(&format!("{tn}_Request"), pkg, &req)?;
                    let rs_fields = parse_msg(&format!("{tn}_Response"), pkg, &resp)?;
                    add_service(&mut types, &tn, (rq_fields, req), (rs_fields, resp));
                }
                _ => add_action(&mut types, &tn, pkg, text)?,
            }
        }
        let reg = Registry { types };
        // Every nested type must resolve.
        for td in reg.types.values() {
            for f in &td.fields {
                if let ValueType::Nested(n) = &f.value {
                    if !reg.types.contains_key(n) {
                        return Err(IdlError::Unresolved { type_name: td.type_name.clone(), missing: n.clone() });
                    }
                }
            }
        }
        Ok(reg)
    }

    /// One type's own description.
    pub fn get(&self, type_name: &str) -> Option<&TypeDescription> {
        self.types.get(type_name)
    }

    /// Every type name known.
    pub fn type_names(&self) -> impl Iterator<Item = &str> {
        self.types.keys().map(String::as_str)
    }

    fn lookup(&self, type_name: &str) -> Result<&TypeDescription, IdlError> {
        self.types.get(type_name).ok_or_else(|| IdlError::UnknownType(type_name.to_string()))
    }

    /// The names of every type `type_name` references, directly or not, sorted.
    pub fn referenced(&self, type_name: &str) -> Result<Vec<String>, IdlError> {
        let mut seen = std::collections::BTreeSet::new();
        let mut queue: Vec<String> =
            self.lookup(type_name)?.fields.iter().filter_map(|f| nonempty(f.nested_type_name())).collect();
        while let Some(t) = queue.pop() {
            if seen.insert(t.clone()) {
                queue.extend(self.lookup(&t)?.fields.iter().filter_map(|f| nonempty(f.nested_type_name())));
            }
        }
        Ok(seen.into_iter().collect())
    }

    /// The hashable JSON text of REP 2011 (defaults removed), exactly as
    /// rosidl's `json.dumps(..., separators=(', ', ': '))` writes it.
    pub fn hashable_json(&self, type_name: &str) -> Result<String, IdlError> {
        let mut s = String::from("{\"type_description\": ");
        write_td(&mut s, self.lookup(type_name)?);
        s.push_str(", \"referenced_type_descriptions\": [");
        for (i, r) in self.referenced(type_name)?.iter().enumerate() {
            if i > 0 {
                s.push_str(", ");
            }
            write_td(&mut s, self.lookup(r)?);
        }
        s.push_str("]}");
        Ok(s)
    }

    /// The RIHS01 type hash of a message or service type (`pkg/msg/Name`, `pkg/srv/Name`).
    pub fn type_hash(&self, type_name: &str) -> Result<TypeHash, IdlError> {
        let json = self.hashable_json(type_name)?;
        Ok(TypeHash(Sha256::digest(json.as_bytes()).into()))
    }

    /// The `ros2msg` schema text of a message type as rosbag2 writes it in
    /// MCAP: the type's own definition, then each referenced type after a
    /// line of 80 `=` and `MSG: pkg/msg/Name`.
    pub fn ros2msg_schema(&self, type_name: &str) -> Result<String, IdlError> {
        let mut s = self.lookup(type_name)?.text.clone();
        for r in self.referenced(type_name)? {
            let td = self.lookup(&r)?;
            if !s.ends_with('\n') {
                s.push('\n');
            }
            let _ = write!(s, "{}\nMSG: {}\n{}", "=".repeat(80), r, td.text);
        }
        Ok(s)
    }
}

fn nonempty(s: &str) -> Option<String> {
    (!s.is_empty()).then(|| s.to_string())
}

fn json_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "\\u{:04x}", u);
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn write_td(out: &mut String, td: &TypeDescription) {
    out.push_str("{\"type_name\": ");
    json_str(out, &td.type_name);
    out.push_str(", \"fields\": [");
    for (i, f) in td.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str("{\"name\": ");
        json_str(out, &f.name);
        let _ = write!(
            out,
            ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": ",
            f.type_id(),
            f.capacity(),
            f.string_capacity
        );
        json_str(out, f.nested_type_name());
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// The DDS type name rmw_zenoh puts in key expressions:
/// `pkg/msg/Name` → `pkg::msg::dds_::Name_` (and so for `srv` and `action`).
pub fn dds_type_name(type_name: &str) -> Result<String, IdlError> {
    let parts: Vec<&str> = type_name.split('/').collect();
    match parts.as_slice() {
        [pkg, kind @ ("msg" | "srv" | "action"), name] if !pkg.is_empty() && !name.is_empty() => {
            Ok(format!("{pkg}::{kind}::dds_::{name}_"))
        }
        _ => Err(IdlError::UnknownType(type_name.to_string())),
    }
}
