//! The C header and the Python ctypes module describe exactly the Rust layout
//! of the bus messages (field offsets and sizes).

use std::collections::BTreeMap;
use std::mem::{offset_of, size_of};
use std::path::{Path, PathBuf};
use std::process::Command as Proc;

use spherebot_bus::msg::{FleetCommand, FleetStateMsg, RobotInput, RobotStateMsg};
use spherebot_bus::{Command, StateMsg};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace").to_path_buf()
}

macro_rules! fields {
    ($t:ty, $prefix:literal, $( $f:ident ),* ) => {{
        let mut m = BTreeMap::new();
        $( m.insert(format!("{}.{}", $prefix, stringify!($f).trim_start_matches('_')), offset_of!($t, $f)); )*
        m.insert(format!("{}.sizeof", $prefix), size_of::<$t>());
        m
    }};
}

fn rust_layout() -> BTreeMap<String, usize> {
    let mut m = fields!(
        Command,
        "command",
        magic,
        version,
        kind,
        flags,
        _pad0,
        seq,
        session,
        client,
        dt,
        tau_drive,
        tau_steer,
        initial,
        params,
        solver_integrator,
        _pad1,
        solver_rtol,
        solver_atol,
        solver_max_step,
        solver_min_step,
        solver_max_steps
    );
    m.extend(fields!(
        StateMsg,
        "state",
        magic,
        version,
        status,
        detail,
        flags,
        seq,
        session,
        client,
        time,
        internal_steps,
        overruns,
        outputs,
        value
    ));
    m.extend(fields!(
        FleetCommand,
        "fleet_command",
        magic,
        version,
        kind,
        flags,
        count,
        seq,
        session,
        client,
        dt,
        robots,
        first,
        initial,
        params,
        solver_integrator,
        _pad0,
        solver_rtol,
        solver_atol,
        solver_max_step,
        solver_min_step,
        solver_max_steps
    ));
    m.extend(fields!(RobotInput, "robot_input", tau_drive, tau_steer));
    m.extend(fields!(
        FleetStateMsg,
        "fleet_state",
        magic,
        version,
        status,
        detail,
        count,
        seq,
        session,
        client,
        robots,
        robot,
        value
    ));
    m.extend(fields!(RobotStateMsg, "robot_state", status, _pad0, detail, internal_steps, time, value, outputs));
    m
}

fn parse(text: &str) -> BTreeMap<String, usize> {
    text.lines()
        .filter_map(|l| {
            let (k, v) = l.split_once(' ')?;
            Some((k.to_string(), v.trim().parse().ok()?))
        })
        .collect()
}

#[test]
fn c_header_matches_rust_layout() {
    let rust = rust_layout();
    let dir = std::env::temp_dir().join(format!("spherebot-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let mut c =
        String::from("#include <stdio.h>\n#include <stddef.h>\n#include \"spherebot_bus.h\"\nint main(void) {\n");
    for k in rust.keys() {
        let (s, f) = k.split_once('.').expect("dotted");
        let ty = format!("spherebot_{s}");
        if f == "sizeof" {
            c.push_str(&format!("  printf(\"{k} %zu\\n\", sizeof({ty}));\n"));
        } else {
            c.push_str(&format!("  printf(\"{k} %zu\\n\", offsetof({ty}, {f}));\n"));
        }
    }
    c.push_str("  return 0;\n}\n");
    let src = dir.join("layout.c");
    std::fs::write(&src, c).expect("write c");
    let exe = dir.join("layout");
    let out = Proc::new("cc")
        .args(["-std=c11", "-Wall", "-Werror", "-I"])
        .arg(root().join("bus/include"))
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("run cc");
    assert!(out.status.success(), "cc failed: {}", String::from_utf8_lossy(&out.stderr));
    let out = Proc::new(&exe).output().expect("run layout");
    assert_eq!(parse(&String::from_utf8_lossy(&out.stdout)), rust);
}

#[test]
fn python_module_matches_rust_layout() {
    let rust = rust_layout();
    let py = r#"
import sys, ctypes
sys.path.insert(0, sys.argv[1])
import spherebot_msgs as m
for name, t in (("command", m.Command), ("state", m.State), ("fleet_command", m.FleetCommand),
                ("robot_input", m.RobotInput), ("fleet_state", m.FleetState), ("robot_state", m.RobotState)):
    for f, _ in t._fields_:
        print(f"{name}.{f.lstrip('_')} {getattr(t, f).offset}")
    print(f"{name}.sizeof {ctypes.sizeof(t)}")
assert m.Command.type_name() == "spherebot::Command" and m.State.type_name() == "spherebot::State"
for t in (m.FleetCommand, m.RobotInput, m.FleetState, m.RobotState):
    assert t.type_name() == "spherebot::" + t.__name__
"#;
    let out = Proc::new("python3").arg("-c").arg(py).arg(root().join("bus/python")).output().expect("run python3");
    assert!(out.status.success(), "python failed: {}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(parse(&String::from_utf8_lossy(&out.stdout)), rust);
}

#[test]
fn rust_type_names_are_explicit() {
    use spherebot_proto::WireMessage;
    assert_eq!(Command::TYPE_NAME, "spherebot::Command");
    assert_eq!(StateMsg::TYPE_NAME, "spherebot::State");
    assert_eq!(
        [FleetCommand::TYPE_NAME, RobotInput::TYPE_NAME, FleetStateMsg::TYPE_NAME, RobotStateMsg::TYPE_NAME],
        ["spherebot::FleetCommand", "spherebot::RobotInput", "spherebot::FleetState", "spherebot::RobotState"]
    );
}

const REGENERATE: &str = "run `cargo xtask bindings` to regenerate it, and commit the result";

fn assert_committed(rel: &str, generated: &str) {
    let path = root().join(rel);
    let committed =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}; {REGENERATE}", path.display()));
    assert!(
        committed == generated,
        "{} is out of date with proto/src/msg.rs and the plant's declaration of its names: {REGENERATE}",
        path.display()
    );
}

#[test]
fn committed_c_header_is_up_to_date() {
    use spherebot_bus::bindings::{c_header, C_HEADER_PATH};
    assert_committed(C_HEADER_PATH, &c_header());
}

#[test]
fn committed_python_module_is_up_to_date() {
    use spherebot_bus::bindings::{python_module, PYTHON_MODULE_PATH};
    assert_committed(PYTHON_MODULE_PATH, &python_module());
}

/// What the Rust side says the Python module must hold, one `key value` per line.
fn rust_description() -> BTreeMap<String, String> {
    use spherebot_bus::msg::*;
    use spherebot_plant::{InitialConditions, Outputs, Params};
    let mut m = BTreeMap::new();
    let join = |it: &mut dyn Iterator<Item = &'static str>| it.collect::<Vec<_>>().join(",");
    m.insert("OUTPUT_NAMES".into(), join(&mut Outputs::names()));
    m.insert("PARAM_NAMES".into(), join(&mut Params::names()));
    m.insert("INITIAL_NAMES".into(), join(&mut InitialConditions::names()));
    for (k, v) in [
        ("COMMAND_MAGIC", COMMAND_MAGIC as usize),
        ("STATE_MAGIC", STATE_MAGIC as usize),
        ("FORMAT_VERSION", FORMAT_VERSION as usize),
        ("N_INITIAL", N_INITIAL),
        ("N_PARAMS", N_PARAMS),
        ("N_OUTPUTS", N_OUTPUTS),
        ("STATE_FLAG_PERIODIC", STATE_FLAG_PERIODIC as usize),
        ("COMMAND_SIZE", COMMAND_SIZE),
        ("STATE_SIZE", STATE_SIZE),
        ("FLEET_COMMAND_MAGIC", FLEET_COMMAND_MAGIC as usize),
        ("FLEET_STATE_MAGIC", FLEET_STATE_MAGIC as usize),
        ("FLEET_FORMAT_VERSION", FLEET_FORMAT_VERSION as usize),
        ("MAX_FLEET_ROBOTS", MAX_FLEET_ROBOTS as usize),
        ("FLEET_COMMAND_SIZE", FLEET_COMMAND_SIZE),
        ("ROBOT_INPUT_SIZE", ROBOT_INPUT_SIZE),
        ("FLEET_STATE_SIZE", FLEET_STATE_SIZE),
        ("ROBOT_STATE_SIZE", ROBOT_STATE_SIZE),
    ] {
        m.insert(k.into(), v.to_string());
    }
    for s in Status::ALL {
        m.insert(format!("status.{}", s as u16), s.name().into());
    }
    for k in Kind::ALL {
        m.insert(format!("kind.{}", k.name()), (k as u16).to_string());
    }
    for k in FleetKind::ALL {
        m.insert(format!("fleet_kind.{}", k.name()), (k as u16).to_string());
    }
    for (t, fields) in [
        ("command", COMMAND_FIELDS),
        ("state", STATE_FIELDS),
        ("fleet_command", FLEET_COMMAND_FIELDS),
        ("robot_input", ROBOT_INPUT_FIELDS),
        ("fleet_state", FLEET_STATE_FIELDS),
        ("robot_state", ROBOT_STATE_FIELDS),
    ] {
        for f in fields {
            m.insert(format!("{t}.{}", f.name), format!("{} {} {}", f.offset, f.ty.size() * f.count, f.count));
        }
    }
    m
}

/// The generated Python module's names, codes, constants, sizes and offsets
/// are the Rust side's (regression: nothing checked the Python names or the
/// status codes before; a renamed output or a renumbered status fails here).
#[test]
fn python_module_names_and_codes_match_rust() {
    let py = r#"
import sys, ctypes
sys.path.insert(0, sys.argv[1])
import spherebot_msgs as m
print("OUTPUT_NAMES " + ",".join(m.OUTPUT_NAMES))
print("PARAM_NAMES " + ",".join(m.PARAM_NAMES))
print("INITIAL_NAMES " + ",".join(m.INITIAL_NAMES))
for k in ("COMMAND_MAGIC", "STATE_MAGIC", "FORMAT_VERSION", "N_INITIAL", "N_PARAMS", "N_OUTPUTS",
          "STATE_FLAG_PERIODIC"):
    print(k, getattr(m, k))
print("COMMAND_SIZE", ctypes.sizeof(m.Command))
print("STATE_SIZE", ctypes.sizeof(m.State))
for k in ("FLEET_COMMAND_MAGIC", "FLEET_STATE_MAGIC", "FLEET_FORMAT_VERSION", "MAX_FLEET_ROBOTS"):
    print(k, getattr(m, k))
for k, t in (("FLEET_COMMAND_SIZE", m.FleetCommand), ("ROBOT_INPUT_SIZE", m.RobotInput),
             ("FLEET_STATE_SIZE", m.FleetState), ("ROBOT_STATE_SIZE", m.RobotState)):
    print(k, ctypes.sizeof(t))
    assert getattr(m, k) == ctypes.sizeof(t), k
for code, name in m.STATUS.items():
    print(f"status.{code} {name}")
    assert getattr(m, "STATUS_" + name.upper()) == code, name
for k in dir(m):
    if k.startswith("KIND_"):
        print(f"kind.{k[5:].lower()} {getattr(m, k)}")
    if k.startswith("FLEET_KIND_"):
        print(f"fleet_kind.{k[11:].lower()} {getattr(m, k)}")
for name, t in (("command", m.Command), ("state", m.State), ("fleet_command", m.FleetCommand),
                ("robot_input", m.RobotInput), ("fleet_state", m.FleetState), ("robot_state", m.RobotState)):
    for f, ty in t._fields_:
        d = getattr(t, f)
        n = getattr(ty, "_length_", 1)
        print(f"{name}.{f} {d.offset} {d.size} {n}")
"#;
    let out = Proc::new("python3").arg("-c").arg(py).arg(root().join("bus/python")).output().expect("run python3");
    assert!(out.status.success(), "python failed: {}", String::from_utf8_lossy(&out.stderr));
    let got: BTreeMap<String, String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_once(' ').map(|(k, v)| (k.to_string(), v.trim().to_string())))
        .collect();
    let want = rust_description();
    for (k, v) in &want {
        assert_eq!(got.get(k), Some(v), "Python module disagrees with Rust on {k}");
    }
    assert_eq!(got.len(), want.len(), "Python module has entries Rust does not: {:?}", {
        got.keys().filter(|k| !want.contains_key(*k)).collect::<Vec<_>>()
    });
}
