//! The C header and the Python ctypes module describe exactly the Rust layout
//! of the bus messages (field offsets and sizes).

use std::collections::BTreeMap;
use std::mem::{offset_of, size_of};
use std::path::{Path, PathBuf};
use std::process::Command as Proc;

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
for name, t in (("command", m.Command), ("state", m.State)):
    for f, _ in t._fields_:
        print(f"{name}.{f.lstrip('_')} {getattr(t, f).offset}")
    print(f"{name}.sizeof {ctypes.sizeof(t)}")
assert m.Command.type_name() == "spherebot::Command" and m.State.type_name() == "spherebot::State"
"#;
    let out = Proc::new("python3").arg("-c").arg(py).arg(root().join("bus/python")).output().expect("run python3");
    assert!(out.status.success(), "python failed: {}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(parse(&String::from_utf8_lossy(&out.stdout)), rust);
}

#[test]
fn rust_type_names_are_explicit() {
    use iceoryx2::prelude::ZeroCopySend;
    // SAFETY: type_name only returns the static name given by #[type_name].
    let (c, s) = unsafe { (Command::type_name(), StateMsg::type_name()) };
    assert_eq!(c, "spherebot::Command");
    assert_eq!(s, "spherebot::State");
}
