//! Shared helpers of the master tests (included with `#[path]` by `master_me.rs` and
//! `master_fmi3.rs`): both archives packaged once by `cargo xtask fmu` (through the FMU tests'
//! helper), opened by the project's master, and the `spherebot` CLI runs compared with the
//! library's.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

#[path = "fmu_support.rs"]
mod fmu_support;

pub use fmu_support::{fmu_archive, fmu_dir, target_dir};
use spherebot_master::Fmu;

/// The FMI 2.0 archive (CS and ME), packaged on demand.
pub fn fmi2_archive() -> PathBuf {
    fmu_archive()
}

/// The FMI 3.0 archive, packaged on demand (by the same `cargo xtask fmu`).
pub fn fmi3_archive() -> PathBuf {
    fmu_dir();
    target_dir().join("fmu").join("SphericalRobot-fmi3.fmu")
}

/// The FMI 2.0 FMU opened by the master (unpacked once per process).
pub fn fmu2() -> &'static Fmu {
    static F: OnceLock<Fmu> = OnceLock::new();
    F.get_or_init(|| Fmu::open(fmi2_archive()).expect("open SphericalRobot.fmu"))
}

/// The FMI 3.0 FMU opened by the master (unpacked once per process).
pub fn fmu3() -> &'static Fmu {
    static F: OnceLock<Fmu> = OnceLock::new();
    F.get_or_init(|| Fmu::open(fmi3_archive()).expect("open SphericalRobot-fmi3.fmu"))
}

/// A CSV as a header and numeric rows.
pub fn read_csv(p: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("read {}: {e}", p.display()));
    let mut lines = text.lines();
    let header = lines.next().expect("a header").split(',').map(str::to_string).collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            l.split(',').map(|v| v.trim().parse::<f64>().unwrap_or_else(|_| panic!("not a number: {v}"))).collect()
        })
        .collect();
    (header, rows)
}

/// Run `spherebot` with `args`; its stderr on success, a panic with it otherwise.
pub fn spherebot(args: &[&str]) -> String {
    let out = Command::new(spherebot_tests::spherebot_bin()).args(args).output().expect("spherebot runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "spherebot {args:?} failed:\n{err}");
    err
}

/// `spherebot cosim --fmu fmu --interface interface` on paper-fig3 against `spherebot
/// simulate`: the same rows, every column within `tol` (absolute, scaled by max(1, |library
/// value|)). Returns the cosim's stderr and the largest scaled difference.
pub fn cosim_matches_simulate(fmu: &std::path::Path, interface: &str, tag: &str, tol: f64) -> (String, f64) {
    let dir = spherebot_tests::scratch("spherebot-master-test", tag);
    std::fs::create_dir_all(&dir).unwrap();
    let lib_csv = dir.join("lib.csv");
    let fmu_csv = dir.join("fmu.csv");
    spherebot(&["simulate", "--scenario", "paper-fig3", "--out", lib_csv.to_str().unwrap()]);
    let log = spherebot(&[
        "cosim",
        "--fmu",
        fmu.to_str().unwrap(),
        "--interface",
        interface,
        "--scenario",
        "paper-fig3",
        "--out",
        fmu_csv.to_str().unwrap(),
    ]);
    let (h1, lib) = read_csv(&lib_csv);
    let (h2, run) = read_csv(&fmu_csv);
    assert_eq!(h1, h2, "same columns");
    assert_eq!(lib.len(), run.len(), "same rows");
    assert_eq!(lib.len(), 1001, "paper-fig3: 10 s every 10 ms, and t = 0");
    let mut worst = (0.0f64, String::new());
    for (a, b) in lib.iter().zip(&run) {
        assert_eq!(a[0], b[0], "same output times");
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            let d = (x - y).abs() / x.abs().max(1.0);
            assert!(d.is_finite(), "t = {}: {} = {y}", a[0], h1[k]);
            if d > worst.0 {
                worst = (d, format!("{} at t = {}: library {x}, {interface} {y}", h1[k], a[0]));
            }
        }
    }
    assert!(worst.0 <= tol, "largest difference {:e} (tolerance {tol:e}): {}", worst.0, worst.1);
    (log, worst.0)
}
