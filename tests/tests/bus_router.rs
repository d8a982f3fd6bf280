//! Zenoh through a router, and the realtime clock's overrun count, with
//! `spherebot serve` as a process (`target/release/spherebot`, built here if
//! missing). Everything on 127.0.0.1, multicast scouting off, each test under
//! a watchdog.

use spherebot_tests::{free_port, spherebot_bin as bin, watchdog};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command as Proc, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use spherebot_bus::msg::STATE_FLAG_PERIODIC;
use spherebot_bus::zenoh_bus;
use spherebot_bus::{Client, Command, ConnectOptions, State, StateMsg, Status, Transport, ZenohMode, ZenohOptions};
use spherebot_plant::{Inputs, Plant, Scenario, SolverSettings};
use zenoh::Wait;

static N: AtomicU32 = AtomicU32::new(0);

fn robot_name(what: &str) -> String {
    format!("router-{what}-{}-{}", std::process::id(), N.fetch_add(1, Ordering::SeqCst))
}

/// A `spherebot` child process, SIGKILLed on drop, with its stderr collected.
struct Plant_ {
    child: Child,
    stderr: Arc<Mutex<String>>,
}

impl Drop for Plant_ {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Plant_ {
    fn log(&self) -> String {
        self.stderr.lock().expect("lock").clone()
    }
}

/// `spherebot serve ARGS`, returned once it printed `serving … session …`.
fn serve(args: &[&str]) -> Plant_ {
    let mut child = Proc::new(bin())
        .arg("serve")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn spherebot serve");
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
    let out = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if line.starts_with("serving ") {
                let _ = tx.send(line);
            }
        }
    });
    let p = Plant_ { child, stderr };
    if rx.recv_timeout(Duration::from_secs(20)).is_err() {
        panic!("plant did not print `serving … session …`: {}", p.log());
    }
    p
}

fn connect(z: ZenohOptions, robot: &str) -> Client {
    let mut o = ConnectOptions::new(Transport::Zenoh(z), robot);
    o.timeout = Duration::from_secs(20);
    o.resend = Duration::from_millis(100);
    Client::connect(&o).expect("connect")
}

fn inputs(k: u32) -> Inputs {
    let t = k as f64;
    Inputs::new(1.0 + 0.5 * (0.1 * t).sin(), 0.2 * (0.07 * t).cos())
}

fn dt(k: u32) -> f64 {
    [0.001, 0.0025, 0.01, 0.004][k as usize % 4]
}

/// A Zenoh router in this process, listening on 127.0.0.1 only.
fn router(port: u16) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"router\"").expect("mode");
    c.insert_json5("listen/endpoints", &format!("[\"tcp/127.0.0.1:{port}\"]")).expect("listen");
    c.insert_json5("connect/endpoints", "[]").expect("connect");
    c.insert_json5("scouting/multicast/enabled", "false").expect("scouting");
    zenoh::open(c).wait().expect("open router")
}

#[test]
fn zenoh_client_mode_through_a_router_is_bit_identical() {
    let _w = watchdog(120, "zenoh router");
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let router = router(port);
    let robot = robot_name("lockstep");
    let plant = serve(&["--transport", "zenoh", "--zenoh-mode", "client", "--endpoint", &endpoint, "--robot", &robot]);
    // The plant (a client: it listens nowhere) becomes known to the router
    // (its liveliness token propagates asynchronously: ask until it is there).
    let t0 = Instant::now();
    loop {
        let replies = router
            .liveliness()
            .get(format!("spherebot/{robot}/alive/plant"))
            .timeout(Duration::from_secs(2))
            .wait()
            .expect("liveliness get");
        if let Ok(Some(reply)) = replies.recv_timeout(Duration::from_secs(2)) {
            assert!(reply.result().is_ok(), "liveliness reply: {reply:?}");
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "the router never saw the plant's token: {}", plant.log());
        std::thread::sleep(Duration::from_millis(50));
    }

    let z = ZenohOptions { endpoint: endpoint.clone(), mode: ZenohMode::Client, config_file: None };
    let mut client = connect(z, &robot);
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let solver = SolverSettings::dopri5(1e-9, 1e-9);
    let r = client.reset(&sc.params, &sc.initial, &solver).expect("reset");
    let mut direct = Plant::new(sc.params, sc.initial, solver).expect("plant");
    assert_eq!(r.time, 0.0);
    assert_eq!(r.outputs, direct.outputs().to_array(), "initial outputs");
    let steps = 300;
    for k in 0..steps {
        let s = client.step(dt(k), inputs(k)).expect("step");
        direct.step(dt(k), inputs(k)).expect("direct step");
        assert_eq!(s.seq, k as u64 + 1);
        assert_eq!(s.session, r.session);
        assert_eq!(s.time.to_bits(), direct.time().to_bits(), "time at step {k}");
        let want = direct.outputs().to_array();
        for (i, (a, b)) in s.outputs.iter().zip(want.iter()).enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "output {i} at step {k}: {a} vs {b}");
        }
    }
    eprintln!("router: {steps} lockstep steps bit-identical, t = {} s", direct.time());
    drop(client);
    drop(plant);
    router.close().wait().expect("close router");
}

/// Every realtime publication waiting within `wait`, oldest first.
fn drain(client: &mut Client, wait: Duration) -> Vec<State> {
    let mut v = Vec::new();
    let deadline = Instant::now() + wait;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match client.poll_periodic(left.max(Duration::from_millis(1))).expect("poll") {
            Some(s) => {
                assert_ne!(s.flags & STATE_FLAG_PERIODIC, 0);
                v.push(s);
            }
            None if left.is_zero() => return v,
            None => {}
        }
    }
}

/// A realtime plant at `rate`; after a reset and one Step (held torques),
/// publications are collected for `secs` of wall time. Returns (the Step's
/// reply, the publications, the wall time from the reset to the Get, the Get's reply).
fn realtime_run(rate: &str, secs: f64) -> (State, Vec<State>, f64, State, Plant_) {
    let robot = robot_name("realtime");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let plant = serve(&[
        "--transport",
        "zenoh",
        "--endpoint",
        &endpoint,
        "--robot",
        &robot,
        "--clock",
        "realtime",
        "--rate",
        rate,
        "-q",
    ]);
    let z = ZenohOptions { endpoint, mode: ZenohMode::Peer, config_file: None };
    let mut client = connect(z, &robot);
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let t0 = Instant::now();
    let r = client.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    assert_eq!(r.time, 0.0);
    let step = client.step(0.01, Inputs::new(0.7, 0.0)).expect("set torques");
    let mut pubs = Vec::new();
    let end = t0 + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        pubs.extend(drain(&mut client, Duration::from_millis(20)));
    }
    let get = client.get().expect("get");
    let wall = t0.elapsed().as_secs_f64();
    // Publications of this run since the torques are held (the plant publishes from its start).
    pubs.retain(|s| s.client == client.id() && s.session == r.session && s.seq >= step.seq);
    (step, pubs, wall, get, plant)
}

#[test]
fn realtime_clock_overruns_are_counted_and_reported() {
    let _w = watchdog(120, "realtime overruns");
    // A rate that is not finite and > 0 is refused before anything is served.
    for bad in ["0", "-5", "inf", "NaN"] {
        let out = Proc::new(bin())
            .args(["serve", "--transport", "zenoh", "--robot", "x", "--endpoint", "tcp/127.0.0.1:1"])
            .args(["--clock", "realtime", &format!("--rate={bad}")])
            .output()
            .expect("spawn");
        assert!(!out.status.success(), "--rate {bad} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--rate must be finite and > 0"), "--rate {bad}: {err}");
    }

    // 1 MHz: a period of 1 µs, shorter than one plant step plus one publication.
    // Driven over a raw Zenoh session whose state subscriber never blocks (a
    // callback keeping the latest): see `rust_client_survives_a_1_mhz_realtime_plant`
    // for why not `spherebot_bus::Client`.
    let robot = robot_name("realtime-raw");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let plant = serve(&[
        "--transport",
        "zenoh",
        "--endpoint",
        &endpoint,
        "--robot",
        &robot,
        "--clock",
        "realtime",
        "--rate",
        "1000000",
        "-q",
    ]);
    let z = ZenohOptions { endpoint, mode: ZenohMode::Peer, config_file: None };
    let session = zenoh::open(zenoh_bus::config(&z, false).expect("config")).wait().expect("open");
    let id = 0x5eed_0000_0000_0001u64;
    let latest: Arc<Mutex<Option<State>>> = Arc::default();
    let l2 = latest.clone();
    let _sub = session
        .declare_subscriber(format!("spherebot/{robot}/state"))
        .callback(move |s| {
            if let Ok(m) = StateMsg::decode(&s.payload().to_bytes()) {
                *l2.lock().expect("lock") = Some(m);
            }
        })
        .wait()
        .expect("subscriber");
    let ask = |cmd: &Command| -> State {
        let t0 = Instant::now();
        loop {
            assert!(t0.elapsed() < Duration::from_secs(30), "no reply to {:?} ({})", cmd.kind, plant.log());
            let replies = session
                .get(zenoh_bus::cmd_key(&robot))
                .payload(cmd.encode().to_vec())
                .timeout(Duration::from_secs(5))
                .wait()
                .expect("get");
            if let Ok(Some(reply)) = replies.recv_timeout(Duration::from_secs(5)) {
                if let Ok(sample) = reply.result() {
                    return StateMsg::decode(&sample.payload().to_bytes()).expect("state");
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let r = ask(&Command::reset(0, id, &sc.params, &sc.initial, &sc.solver));
    assert_eq!(r.status, Status::Ok as u16, "reset: {r:?}");
    let step = ask(&Command::step(1, r.session, id, 0.01, Inputs::new(0.7, 0.0)));
    assert_eq!(step.status, Status::Ok as u16, "step: {step:?}");
    let wait_pub = |after: &State| -> State {
        let t0 = Instant::now();
        loop {
            assert!(t0.elapsed() < Duration::from_secs(30), "no new publication ({})", plant.log());
            if let Some(s) = *latest.lock().expect("lock") {
                if s.client == id && s.seq >= 1 && s.time > after.time {
                    return s;
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    let wall0 = Instant::now();
    let first = wait_pub(&step);
    std::thread::sleep(Duration::from_millis(500));
    let last = wait_pub(&first);
    let wall = wall0.elapsed().as_secs_f64();
    for s in [&first, &last] {
        assert_ne!(s.flags & STATE_FLAG_PERIODIC, 0);
        assert_eq!(s.outputs[25], 0.7, "tau_drive held");
    }
    // The plant keeps stepping and counts the slots it misses.
    assert!(last.time > first.time, "time advances at 1 MHz: {} .. {}", first.time, last.time);
    assert!(last.overruns > first.overruns, "overruns grow at 1 MHz: {} .. {}", first.overruns, last.overruns);
    let steps = ((last.time - first.time) / 1e-6).round() as u64;
    let overruns = last.overruns - first.overruns;
    // Nearly every 1 µs slot overruns: count at least half of the steps taken.
    assert!(overruns * 2 >= steps, "{overruns} overruns counted over {steps} steps at 1 MHz");
    // Replies carry the count too.
    let get = ask(&Command { seq: 2, session: r.session, client: id, ..Default::default() });
    assert_eq!(get.status, Status::Ok as u16, "get: {get:?}");
    assert!(step.overruns <= first.overruns);
    assert!(get.overruns >= last.overruns, "Get reply overruns {} < published {}", get.overruns, last.overruns);
    assert!(get.time >= last.time);
    eprintln!(
        "1 MHz: {wall:.3} s wall between publications at sim time {:.6} and {:.6} s: {steps} steps, overruns {} -> {} (+{overruns}); replies: Step {} overruns, Get t = {:.6} s, {} overruns",
        first.time, last.time, first.overruns, last.overruns, step.overruns, get.time, get.overruns
    );
    drop(_sub);
    session.close().wait().expect("close");
    drop(plant);

    // 100 Hz for 0.3 s: time advances, in whole periods, no faster than the wall clock.
    let (_, pubs, wall, get, plant) = realtime_run("100", 0.3);
    assert!(!pubs.is_empty(), "no realtime publications at 100 Hz ({})", plant.log());
    let last = pubs.last().expect("last");
    assert!(last.time > 0.0, "time advances at 100 Hz");
    for s in &pubs {
        let periods = s.time / 0.01;
        assert!((periods - periods.round()).abs() < 1e-6, "time {} is not a multiple of 1/rate", s.time);
    }
    assert!(get.time <= wall + 0.02, "sim time {} ahead of wall time {wall}", get.time);
    eprintln!(
        "100 Hz: {} publications in {wall:.3} s wall, sim time {:.3} s (Get {:.3} s), {} overruns",
        pubs.len(),
        last.time,
        get.time,
        get.overruns
    );
}

/// Regression: the Rust client against a 1 MHz realtime plant timed out. Its
/// state subscriber was a bounded FIFO (Zenoh's default, 256) that
/// `Client::step`/`get` do not drain while waiting for a reply; once full, the
/// subscriber callback blocked the session's RX task, so the reply never came.
/// The subscriber is now a ring that drops the oldest publication, and the
/// plant publishes with congestion control Drop.
#[test]
fn rust_client_survives_a_1_mhz_realtime_plant() {
    let _w = watchdog(120, "client at 1 MHz");
    let (step, pubs, _, get, _plant) = realtime_run("1000000", 0.5);
    assert!(!pubs.is_empty());
    assert!(get.overruns >= step.overruns);
}
