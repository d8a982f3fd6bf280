//! Write the bus's generated bindings (the C header and the Python ctypes
//! module) under the workspace root given as the only argument. Run through
//! `cargo xtask bindings`.

use std::path::PathBuf;
use std::process::ExitCode;

use spherebot_bus::bindings::{c_header, python_module, C_HEADER_PATH, PYTHON_MODULE_PATH};

fn main() -> ExitCode {
    let Some(root) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: bindings <workspace root>");
        return ExitCode::FAILURE;
    };
    for (rel, text) in [(C_HEADER_PATH, c_header()), (PYTHON_MODULE_PATH, python_module())] {
        let path = root.join(rel);
        if let Err(e) = std::fs::write(&path, text) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        eprintln!("wrote {}", path.display());
    }
    ExitCode::SUCCESS
}
