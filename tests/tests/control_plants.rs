//! `spherebot control` over each way of reaching the plant:
//! the FMU through the project's master (`--fmu`, the packaged
//! `target/fmu/SphericalRobot.fmu`), and a served plant over iceoryx2 and
//! over Zenoh (`--transport`, a `spherebot serve` spawned here with a unique
//! robot name, iceoryx2 prefix and a free loopback port). Each of the three
//! waypoint sets of the issue is run once per plant access; its CSV is judged
//! here, independently of the controller's own report:
//! - every waypoint reached, in order, within the radius, before the set's
//!   time bound;
//! - |tau_drive|, |tau_steer| ≤ 3 N·m at every row;
//! - contact_fz > 0 and √(fx² + fy²) ≤ contact_fz (friction coefficient 1) at
//!   every row, and no contact warning from inside a step;
//! - the same rows as the in-process run of `spherebot control` (the FMU and
//!   the bus step the same library, so the closed loop is reproduced).
//!
//! The in-process runs themselves are checked in `control/tests/waypoints.rs`.

#[path = "fmu_support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::{Child, Command as Proc, Stdio};
use std::time::Duration;

use spherebot_tests::{free_port, scratch, spherebot_bin as bin, watchdog};

/// The three waypoint sets with their time bounds, s.
const SETS: [(&str, &str, f64); 3] = [
    ("square", "3,0 3,3 0,3 0,0", 90.0),
    ("figure-eight", "2,2 4,0 2,-2 0,0 -2,2 -4,0 -2,-2 0,0", 180.0),
    ("behind", "-3,0", 60.0),
];
const RADIUS: f64 = 0.2;
const MAX_TORQUE: f64 = 3.0;

struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Csv {
    fn read(p: &Path) -> Csv {
        let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let mut lines = text.lines();
        let header = lines.next().expect("header").split(',').map(String::from).collect();
        let rows = lines.map(|l| l.split(',').map(|v| v.parse().expect("number")).collect()).collect();
        Csv { header, rows }
    }
    fn col(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
    }
}

fn waypoints(s: &str) -> Vec<[f64; 2]> {
    s.split_whitespace()
        .map(|p| {
            let (a, b) = p.split_once(',').expect("x,y");
            [a.parse().expect("x"), b.parse().expect("y")]
        })
        .collect()
}

/// Judge one run's CSV; returns the arrival times.
fn judge(what: &str, csv: &Csv, wps: &[[f64; 2]], bound: f64) -> Vec<f64> {
    let [t, x, y, td, ts, fx, fy, fz] =
        ["t", "x", "y", "tau_drive", "tau_steer", "contact_fx", "contact_fy", "contact_fz"].map(|c| csv.col(c));
    let mut arrivals = Vec::new();
    for r in &csv.rows {
        while let Some(w) = wps.get(arrivals.len()) {
            if (r[x] - w[0]).hypot(r[y] - w[1]) <= RADIUS {
                arrivals.push(r[t]);
            } else {
                break;
            }
        }
        assert!(r[td].abs() <= MAX_TORQUE, "{what}: tau_drive {} at t = {}", r[td], r[t]);
        assert!(r[ts].abs() <= MAX_TORQUE, "{what}: tau_steer {} at t = {}", r[ts], r[t]);
        assert!(r[fz] > 0.0, "{what}: lift-off at t = {}", r[t]);
        assert!(r[fx].hypot(r[fy]) <= r[fz], "{what}: slip at t = {}", r[t]);
    }
    assert_eq!(arrivals.len(), wps.len(), "{what}: reached only {arrivals:?}");
    assert!(arrivals.last().copied().unwrap_or(f64::INFINITY) <= bound, "{what}: arrivals {arrivals:?}");
    arrivals
}

/// Run `spherebot control` with `plant_args`; returns its CSV.
fn control(what: &str, set: &(&str, &str, f64), plant_args: &[String]) -> Csv {
    let out = scratch("spherebot-control", &format!("{what}-{}.csv", set.0));
    let o = Proc::new(bin())
        .args(["control", "--waypoints", set.1, "--timeout", &set.2.to_string(), "--out"])
        .arg(&out)
        .args(plant_args)
        .stdin(Stdio::null())
        .output()
        .expect("run spherebot control");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{what} {}: spherebot control failed:\n{err}", set.0);
    assert!(!err.contains("warning"), "{what} {}: {err}", set.0);
    Csv::read(&out)
}

/// Every set through `plant_args`, judged and compared with the in-process run.
fn all_sets(what: &str, plant_args: &[String]) {
    for set in &SETS {
        let wps = waypoints(set.1);
        let got = control(what, set, plant_args);
        let arrivals = judge(&format!("{what} {}", set.0), &got, &wps, set.2);
        let lib = control("in-process", set, &[]);
        assert_eq!(got.header, lib.header);
        assert_eq!(got.rows.len(), lib.rows.len(), "{what} {}: rows", set.0);
        let worst = got
            .rows
            .iter()
            .zip(&lib.rows)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(p, q)| (p - q).abs()))
            .fold(0.0, f64::max);
        assert!(worst <= 1e-9, "{what} {}: differs from the in-process run by {worst}", set.0);
        eprintln!("{what} {}: arrivals {arrivals:?}, max |difference| from in-process {worst:e}", set.0);
    }
}

#[test]
fn fmu_reaches_every_set() {
    let _dog = watchdog(600, "fmu_reaches_every_set");
    let fmu: PathBuf = support::fmu_archive();
    all_sets("fmu", &["--fmu".to_string(), fmu.display().to_string()]);
}

/// A served plant, killed on drop (its iceoryx2 resources then removed).
struct Served {
    child: Child,
    iox_prefix: Option<String>,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Some(p) = &self.iox_prefix {
            let _ = spherebot_bus::ipc::cleanup_dead_nodes(Some(p.as_str()));
        }
    }
}

fn serve(args: &[String], iox_prefix: Option<String>) -> Served {
    let mut child = Proc::new(bin())
        .arg("serve")
        .args(args)
        .arg("-q")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn spherebot serve");
    let out = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let line = rx.recv_timeout(Duration::from_secs(20)).expect("the plant printed `serving …`");
    assert!(line.starts_with("serving"), "{line}");
    Served { child, iox_prefix }
}

#[test]
fn iceoryx2_reaches_every_set() {
    let _dog = watchdog(600, "iceoryx2_reaches_every_set");
    let (robot, prefix) = (format!("ctl-{}", std::process::id()), format!("sbctl{}_", std::process::id()));
    let bus: Vec<String> =
        ["--transport", "iceoryx2", "--robot", &robot, "--iox-prefix", &prefix].map(String::from).to_vec();
    let _plant = serve(&bus, Some(prefix.clone()));
    all_sets("iceoryx2", &bus);
}

#[test]
fn zenoh_reaches_every_set() {
    let _dog = watchdog(600, "zenoh_reaches_every_set");
    let robot = format!("ctl-{}", std::process::id());
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let bus: Vec<String> =
        ["--transport", "zenoh", "--robot", &robot, "--endpoint", &endpoint].map(String::from).to_vec();
    let _plant = serve(&bus, None);
    all_sets("zenoh", &bus);
}
