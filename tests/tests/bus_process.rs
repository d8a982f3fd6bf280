//! `spherebot serve` / `spherebot drive` as processes: drive matches simulate,
//! a SIGKILLed controller is cleaned up and the next one served, a killed and
//! restarted plant is noticed (new session, clear error). Needs the release
//! binary: `cargo build --release -p spherebot-cli` (built here if missing).

use spherebot_tests::{free_port, scratch, spherebot_bin as bin, watchdog};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command as Proc, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use spherebot_bus::{Client, ClientError, ConnectOptions, Transport, ZenohMode, ZenohOptions};
use spherebot_plant::{Inputs, Scenario};

static N: AtomicU32 = AtomicU32::new(0);

/// A child process killed on drop, with its stderr collected.
struct Proc_ {
    child: Child,
    stderr: Arc<Mutex<String>>,
    session: Option<u64>,
}

impl Drop for Proc_ {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Proc_ {
    fn log(&self) -> String {
        self.stderr.lock().expect("lock").clone()
    }
    fn sigkill(&mut self) {
        self.child.kill().expect("kill");
        self.child.wait().expect("wait");
    }
}

fn spawn(args: &[String], wait_serving: bool) -> Proc_ {
    let mut child =
        Proc::new(bin()).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn spherebot");
    let stderr = Arc::new(Mutex::new(String::new()));
    let err = child.stderr.take().expect("stderr");
    let s2 = stderr.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let mut s = s2.lock().expect("lock");
            s.push_str(&line);
            s.push('\n');
        }
    });
    let mut session = None;
    let out = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if let Some(hex) = line.split("session ").nth(1) {
                let _ = tx.send(u64::from_str_radix(hex.trim(), 16).expect("hex session"));
            }
        }
    });
    if wait_serving {
        session = Some(rx.recv_timeout(Duration::from_secs(20)).expect("plant printed `serving … session …`"));
    }
    Proc_ { child, stderr, session }
}

struct Bus {
    args: Vec<String>,
    transport: Transport,
    robot: String,
}

impl Drop for Bus {
    fn drop(&mut self) {
        // Leave nothing behind in /dev/shm and /tmp/iceoryx2 from the plants killed here.
        if let Transport::Iceoryx2 { prefix, .. } = &self.transport {
            let _ = spherebot_bus::ipc::cleanup_dead_nodes(prefix.as_deref());
        }
    }
}

fn bus(zenoh: bool) -> Bus {
    let n = N.fetch_add(1, Ordering::SeqCst);
    let robot = format!("proc-{}-{n}", std::process::id());
    if zenoh {
        let ep = format!("tcp/127.0.0.1:{}", free_port());
        Bus {
            args: vec![
                "--transport".into(),
                "zenoh".into(),
                "--robot".into(),
                robot.clone(),
                "--endpoint".into(),
                ep.clone(),
            ],
            transport: Transport::Zenoh(ZenohOptions { endpoint: ep, mode: ZenohMode::Peer, config_file: None }),
            robot,
        }
    } else {
        let prefix = format!("sbp{}x{n}_", std::process::id());
        Bus {
            args: vec![
                "--transport".into(),
                "iceoryx2".into(),
                "--robot".into(),
                robot.clone(),
                "--iox-prefix".into(),
                prefix.clone(),
            ],
            transport: Transport::Iceoryx2 { prefix: Some(prefix), spin: false },
            robot,
        }
    }
}

fn serve(b: &Bus) -> Proc_ {
    let mut a = vec!["serve".to_string()];
    a.extend(b.args.iter().cloned());
    spawn(&a, true)
}

fn read_csv(p: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(p).expect("csv");
    text.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().expect("number")).collect()).collect()
}

fn simulate_csv() -> Vec<Vec<f64>> {
    let out = scratch("spherebot-bus", "simulate.csv");
    let st = Proc::new(bin())
        .args(["simulate", "--scenario", "paper-fig3", "-q", "--out"])
        .arg(&out)
        .status()
        .expect("simulate");
    assert!(st.success());
    read_csv(&out)
}

fn drive_matches_simulate(zenoh: bool, controller_first: bool) {
    let b = bus(zenoh);
    let out = scratch("spherebot-bus", &format!("drive-{}.csv", b.robot));
    let mut args: Vec<String> = vec!["drive".into()];
    args.extend(b.args.iter().cloned());
    args.extend(["--scenario", "paper-fig3", "-q", "--timeout", "30", "--out"].map(String::from));
    args.push(out.display().to_string());
    let (drive, plant) = if controller_first {
        let d = spawn(&args, false);
        std::thread::sleep(Duration::from_millis(800));
        (d, serve(&b))
    } else {
        let p = serve(&b);
        (spawn(&args, false), p)
    };
    let mut drive = drive;
    let st = drive.child.wait().expect("drive");
    assert!(st.success(), "drive failed: {}\nplant: {}", drive.log(), plant.log());
    let got = read_csv(&out);
    let want = simulate_csv();
    assert_eq!(got.len(), want.len());
    assert_eq!(got.len(), 1001);
    let mut worst = 0.0f64;
    for (a, b) in got.iter().zip(want.iter()) {
        for (x, y) in a.iter().zip(b.iter()) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(worst <= 1e-6, "drive vs simulate differ by {worst}");
}

#[test]
fn iceoryx2_drive_matches_simulate() {
    let _w = watchdog(120, "iceoryx2 drive");
    drive_matches_simulate(false, false);
}

#[test]
fn zenoh_drive_started_before_the_plant_matches_simulate() {
    let _w = watchdog(120, "zenoh drive");
    drive_matches_simulate(true, true);
}

fn killed_controller_then_next_one(zenoh: bool) {
    let b = bus(zenoh);
    let plant = serve(&b);
    let mut args: Vec<String> = vec!["drive".into()];
    args.extend(b.args.iter().cloned());
    // A long run (many small steps) to be killed in the middle of.
    args.extend(["--scenario", "paper-fig3", "-q", "--output-interval", "0.00001"].map(String::from));
    let mut victim = spawn(&args, false);
    std::thread::sleep(Duration::from_millis(700));
    assert!(victim.child.try_wait().expect("try_wait").is_none(), "victim ended early: {}", victim.log());
    victim.sigkill();
    if !zenoh {
        // The plant notices the dead node and cleans it up.
        let t0 = Instant::now();
        while !plant.log().contains("dead") {
            assert!(
                t0.elapsed() < Duration::from_secs(15),
                "plant did not notice the dead controller: {}",
                plant.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    } else {
        let t0 = Instant::now();
        while !plant.log().contains(" left") {
            assert!(
                t0.elapsed() < Duration::from_secs(15),
                "plant did not notice the controller leaving: {}",
                plant.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    // The next controller is served from a fresh reset, exactly like a direct run.
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let mut o = ConnectOptions::new(b.transport.clone(), &b.robot);
    o.timeout = Duration::from_secs(20);
    let mut c = Client::connect(&o).expect("connect");
    let r = c.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    assert_eq!(Some(r.session), plant.session);
    let mut direct = sc.plant().expect("plant");
    for _ in 0..100 {
        let s = c.step(0.01, Inputs::new(1.0, 0.0)).expect("step");
        direct.step(0.01, Inputs::new(1.0, 0.0)).expect("direct");
        assert_eq!(s.outputs, direct.outputs().to_array());
    }
}

#[test]
fn iceoryx2_sigkilled_controller_is_cleaned_up_and_the_next_served() {
    let _w = watchdog(120, "iceoryx2 killed controller");
    killed_controller_then_next_one(false);
}

#[test]
fn zenoh_sigkilled_controller_is_noticed_and_the_next_served() {
    let _w = watchdog(120, "zenoh killed controller");
    killed_controller_then_next_one(true);
}

fn restarted_plant(zenoh: bool) {
    let b = bus(zenoh);
    let mut plant = serve(&b);
    let first = plant.session.expect("session");
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let mut o = ConnectOptions::new(b.transport.clone(), &b.robot);
    o.timeout = Duration::from_secs(10);
    let mut c = Client::connect(&o).expect("connect");
    c.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    for _ in 0..10 {
        c.step(0.01, Inputs::new(1.0, 0.0)).expect("step");
    }
    plant.sigkill();
    let plant2 = serve(&b);
    let second = plant2.session.expect("session");
    assert_ne!(first, second, "a restarted plant has a new session id");
    // The controller's next step gets a clear error, never a silent continuation.
    let mut saw = None;
    for _ in 0..3 {
        match c.step(0.01, Inputs::new(1.0, 0.0)) {
            Err(ClientError::PlantGone(_)) => {}
            Err(e @ ClientError::PlantRestarted { .. }) => {
                saw = Some(e);
                break;
            }
            other => panic!("expected PlantRestarted, got {other:?}"),
        }
    }
    let e = saw.expect("PlantRestarted");
    assert!(e.to_string().contains("plant restarted: state lost, reset needed"), "{e}");
    assert!(matches!(e, ClientError::PlantRestarted { old, new } if old == first && new == second), "{e:?}");
    // A reset starts a fresh run on the new plant.
    let r = c.reset(&sc.params, &sc.initial, &sc.solver).expect("reset after restart");
    assert_eq!(r.session, second);
    assert_eq!(r.time, 0.0);
    c.step(0.01, Inputs::new(1.0, 0.0)).expect("step after reset");
}

#[test]
fn iceoryx2_killed_and_restarted_plant_is_a_clear_error() {
    let _w = watchdog(120, "iceoryx2 restarted plant");
    restarted_plant(false);
}

#[test]
fn zenoh_killed_and_restarted_plant_is_a_clear_error() {
    let _w = watchdog(120, "zenoh restarted plant");
    restarted_plant(true);
}

#[test]
fn many_robots_in_one_process_are_independent() {
    let _w = watchdog(120, "robots");
    let b = bus(false);
    let mut a = vec!["serve".to_string()];
    a.extend(b.args.iter().cloned());
    a.extend(["--robots", "4", "-q"].map(String::from));
    let plant = spawn(&a, true);
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let mut clients: Vec<Client> = (0..4)
        .map(|i| {
            let mut o = ConnectOptions::new(b.transport.clone(), &format!("{}-{i}", b.robot));
            o.timeout = Duration::from_secs(20);
            let mut c = Client::connect(&o).expect("connect");
            c.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
            c
        })
        .collect();
    let mut direct: Vec<_> = (0..4).map(|_| sc.plant().expect("plant")).collect();
    for k in 0..50 {
        for (i, c) in clients.iter_mut().enumerate() {
            let u = Inputs::new(0.5 * i as f64, 0.01 * k as f64);
            let s = c.step(0.01, u).expect("step");
            direct[i].step(0.01, u).expect("direct");
            assert_eq!(s.outputs, direct[i].outputs().to_array());
        }
    }
    drop(plant);
}

#[test]
fn iceoryx2_drive_started_before_the_plant_matches_simulate() {
    let _w = watchdog(120, "iceoryx2 drive first");
    drive_matches_simulate(false, true);
}

/// Regression: the Zenoh plant had no SIGINT/SIGTERM handling
/// and died without its exit summary. Now both transports stop cleanly on
/// either signal, exit 0 and print `stopped after …`.
fn signal_stops_with_summary(zenoh: bool, signal: &str) {
    let b = bus(zenoh);
    let mut plant = serve(&b);
    // Serve something first, so the summary has counts in it.
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let mut o = ConnectOptions::new(b.transport.clone(), &b.robot);
    o.timeout = Duration::from_secs(20);
    let mut c = Client::connect(&o).expect("connect");
    c.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    c.step(0.01, Inputs::new(1.0, 0.0)).expect("step");
    let st = Proc::new("kill").args([signal, &plant.child.id().to_string()]).status().expect("kill");
    assert!(st.success());
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = plant.child.try_wait().expect("try_wait") {
            break s;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "plant still running after {signal}: {}", plant.log());
        std::thread::sleep(Duration::from_millis(20));
    };
    // The stderr reader may lag the exit a moment.
    let t1 = Instant::now();
    while !plant.log().contains("stopped after") && t1.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(status.success(), "plant exit {status:?} after {signal}: {}", plant.log());
    assert!(plant.log().contains(&format!("[{}] stopped after 2 replies, 1 steps", b.robot)), "{}", plant.log());
}

#[test]
fn zenoh_plant_stops_on_sigterm_with_its_summary() {
    let _w = watchdog(60, "zenoh sigterm");
    signal_stops_with_summary(true, "-TERM");
}

#[test]
fn zenoh_plant_stops_on_sigint_with_its_summary() {
    let _w = watchdog(60, "zenoh sigint");
    signal_stops_with_summary(true, "-INT");
}

#[test]
fn iceoryx2_plant_stops_on_sigterm_with_its_summary() {
    let _w = watchdog(60, "iceoryx2 sigterm");
    signal_stops_with_summary(false, "-TERM");
}

#[test]
fn zenoh_a_killed_plant_is_reported_at_once_and_the_rows_so_far_are_kept() {
    let _w = watchdog(120, "zenoh plant killed mid-drive");
    let b = bus(true);
    let mut plant = serve(&b);
    let out = scratch("spherebot-bus", &format!("killed-{}.csv", b.robot));
    let mut a = vec!["drive".to_string()];
    a.extend(b.args.iter().cloned());
    a.extend(["--scenario", "paper-fig3", "--duration", "100000", "--timeout", "8", "--out"].map(String::from));
    a.push(out.display().to_string());
    let mut drive = spawn(&a, false);
    std::thread::sleep(Duration::from_millis(1500));
    plant.sigkill();
    let killed = Instant::now();
    let reported = loop {
        if drive.log().contains(&format!("plant `{}` left the bus (its liveliness token went)", b.robot)) {
            break killed.elapsed();
        }
        assert!(killed.elapsed() < Duration::from_secs(30), "no report of the plant leaving:\n{}", drive.log());
        std::thread::sleep(Duration::from_millis(10));
    };
    let st = drive.child.wait().expect("drive ends");
    let failed = killed.elapsed();
    eprintln!("plant killed: reported after {reported:?}, the drive ended after {failed:?} (its timeout 8 s)");
    // Within the Zenoh lease (10 s) plus 2 s; on one host the session's close is seen at once.
    assert!(reported < Duration::from_secs(12), "reported after {reported:?}");
    assert!(!st.success(), "the drive fails: {}", drive.log());
    assert!(drive.log().contains("left the bus"), "{}", drive.log());
    let rows = read_csv(&out);
    assert!(rows.len() > 10, "the rows so far are written ({} rows)", rows.len());
}
