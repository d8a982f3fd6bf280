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

/// What `tests/tests/bus_netns.rs` and its controller host (`netns_driver`)
/// share: the torques and step sizes each robot is driven with, the hash of
/// a robot's rows, and the client timeouts of the fault scenarios.
pub mod netns {
    use spherebot_plant::{Inputs, Plant, Scenario};
    use std::time::Duration;

    /// The Zenoh link lease of the plant and controller sessions: zenoh's
    /// default `transport.link.tx.lease` (bus/src/zenoh_bus.rs `config` sets
    /// none). The router (`--lease-ms`) drops a silent plant host after the
    /// plant's lease, since each side expires a link after the lease its peer announced.
    pub const LEASE: Duration = Duration::from_secs(10);
    /// The client timeout of the controllers of the hosts that are lost (A,
    /// the fleet host): a lost host is an error (`PlantGone` once the router
    /// has dropped it, after the lease; else `Timeout`) within the lease plus 2 s.
    pub const LOSS_TIMEOUT: Duration = Duration::from_secs(11);
    /// The client timeout of host B's controllers: longer than B's link
    /// outage (lease + 3 s) and its reconnection, so they ride it out.
    pub const OUTAGE_TIMEOUT: Duration = Duration::from_secs(30);
    /// The robot index of the fleet's step sizes (its robots' torques are those of `FLEET_BASE + i`).
    pub const FLEET_BASE: u32 = 1000;

    /// Robot `r`'s torques at step `k`.
    pub fn inputs(r: u32, k: u64) -> Inputs {
        let t = k as f64 + 13.0 * r as f64;
        Inputs::new(0.8 + 0.5 * (0.1 * t).sin(), 0.3 * (0.07 * t).cos())
    }

    /// Robot `r`'s step size at step `k`.
    pub fn dt(r: u32, k: u64) -> f64 {
        [0.001, 0.0025, 0.01, 0.004][(k + r as u64) as usize % 4]
    }

    /// FNV-1a over the bits of each row's time and outputs, in order.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct RowHash {
        /// Rows hashed.
        pub rows: u64,
        /// The hash.
        pub hash: u64,
    }

    impl Default for RowHash {
        fn default() -> Self {
            RowHash { rows: 0, hash: 0xcbf2_9ce4_8422_2325 }
        }
    }

    impl RowHash {
        /// Add one row.
        pub fn add(&mut self, time: f64, outputs: &[f64]) {
            for x in std::iter::once(time).chain(outputs.iter().copied()) {
                for b in x.to_bits().to_le_bytes() {
                    self.hash = (self.hash ^ b as u64).wrapping_mul(0x0100_0000_01b3);
                }
            }
            self.rows += 1;
        }
    }

    /// The library's (`Plant::step`) first `n` rows of a robot stepped with
    /// `dt(r_dt, k)` and `inputs(r_in, k)` from the built-in `paper-fig3`.
    pub fn library_rows(r_dt: u32, r_in: u32, n: u64) -> RowHash {
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        let mut p = Plant::new(sc.params, sc.initial, sc.solver).expect("plant");
        let mut h = RowHash::default();
        for k in 0..n {
            p.step(dt(r_dt, k), inputs(r_in, k)).expect("library step");
            h.add(p.time(), &p.outputs().to_array());
        }
        h
    }
}
