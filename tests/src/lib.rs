//! Shared helpers for the cross-crate tests: the workspace root, the
//! `spherebot` binary, free loopback ports, scratch directories and a
//! watchdog that keeps a hung test from hanging the run.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc::{channel, RecvTimeoutError, Sender};
use std::time::Duration;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace").to_path_buf()
}

/// The release `spherebot` binary (`cargo build --release -p spherebot-cli`
/// if it is missing; the test command builds the whole workspace first).
pub fn spherebot_bin() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target"));
    let exe = target.join("release/spherebot");
    if !exe.exists() {
        let st = Command::new(env!("CARGO"))
            .args(["build", "--release", "-p", "spherebot-cli"])
            .current_dir(root())
            .status()
            .expect("cargo build");
        assert!(st.success(), "building spherebot failed");
    }
    exe
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").expect("bind").local_addr().expect("addr").port()
}

/// A file path in a scratch directory of this test process.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("{prefix}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("scratch directory");
    d.join(name)
}

/// Abort the whole test binary if the test holding the returned sender is
/// still running after `secs` (drop the sender to disarm it).
pub fn watchdog(secs: u64, name: &'static str) -> Sender<()> {
    let (tx, rx) = channel::<()>();
    std::thread::spawn(move || {
        if let Err(RecvTimeoutError::Timeout) = rx.recv_timeout(Duration::from_secs(secs)) {
            eprintln!("watchdog: {name} still running after {secs} s, aborting");
            std::process::abort();
        }
    });
    tx
}
