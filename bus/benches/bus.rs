//! `cargo bench -p spherebot-bus`: lockstep round trip (command, one 1 ms
//! plant step, reply) against a bare ping-pong of the same messages over the
//! same library and loop, and the plant step alone; then total steps/s with
//! N = 1, 10, 100 robots (one client thread per robot, one process).
//! Plant and controller run on threads of this process; iceoryx2 still goes
//! through shared memory and its event sockets, Zenoh through loopback TCP.
//!
//! Fleets: the compute limit is `AutoFleet::step` in-process over all cores
//! (RK4, 1 ms steps, paper-fig3: four robots per SIMD block, what
//! `serve --fleet` steps), measured in the same run before and after the bus
//! runs, beside the scalar `Fleet::step` (the limit before the lanes); then
//! batched lockstep (one fleet command and one reply per step, one
//! controller thread sharing the cores with the fleet plant) over iceoryx2
//! and Zenoh at 100 and 1000 robots, as robot-steps/s and as a percentage of
//! that limit, and the median latency of one batched round trip.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use spherebot_bus::serve::{serve_with, Server};
use spherebot_bus::zenoh_bus::{self, ZenohMode, ZenohOptions};
use spherebot_bus::{Client, ConnectOptions, FleetClient, ServeControl, ServeOptions, Transport};
use spherebot_plant::{AutoFleet, Fleet, Inputs, Plant, Scenario, SolverSettings};

const DT: f64 = 1e-3;

struct Stats {
    median: f64,
    p99: f64,
}

fn stats(mut v: Vec<f64>) -> Stats {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    Stats { median: at(0.5), p99: at(0.99) }
}

fn us(s: f64) -> String {
    format!("{:8.2} µs", s * 1e6)
}

fn inputs(k: usize) -> Inputs {
    Inputs::new(1.0 + 0.1 * (k as f64 * 0.01).sin(), 0.0)
}

fn plant_step_alone(n: usize, with_outputs: bool) -> Stats {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let mut p: Plant = sc.plant().expect("plant");
    let mut v = Vec::with_capacity(n);
    for k in 0..n + n / 10 {
        let t0 = Instant::now();
        p.step(DT, inputs(k)).expect("step");
        if with_outputs {
            std::hint::black_box(p.outputs());
        }
        if k >= n / 10 {
            v.push(t0.elapsed().as_secs_f64());
        }
    }
    stats(v)
}

fn round_trips(client: &mut Client, n: usize) -> Stats {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    client.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    let mut v = Vec::with_capacity(n);
    for k in 0..n + n / 10 {
        let t0 = Instant::now();
        client.step(DT, inputs(k)).expect("step");
        if k >= n / 10 {
            v.push(t0.elapsed().as_secs_f64());
        }
    }
    stats(v)
}

fn connect(t: &Transport, robot: &str) -> Client {
    let mut o = ConnectOptions::new(t.clone(), robot);
    o.timeout = Duration::from_secs(30);
    Client::connect(&o).expect("connect")
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").expect("bind").local_addr().expect("addr").port()
}

fn zopts() -> ZenohOptions {
    ZenohOptions { endpoint: format!("tcp/127.0.0.1:{}", free_port()), mode: ZenohMode::Peer, config_file: None }
}

/// (bare, lockstep) round trips for one transport.
fn measure(name: &str, t: Transport, n: usize, step: &Stats, step_out: &Stats) {
    let ctl = ServeControl::silent();
    let robot = format!("bench-{}-{name}", std::process::id());
    // Zenoh: one plant session (port) each for the bare and the lockstep server.
    let (bare_t, lock_t) = match &t {
        Transport::Zenoh(_) => (Transport::Zenoh(zopts()), Transport::Zenoh(zopts())),
        _ => (t.clone(), t.clone()),
    };
    let spawn = |transport: Transport, robot: String, kind: Server| {
        let ctl = ctl.clone();
        let opts = ServeOptions::new(transport, robot);
        std::thread::spawn(move || serve_with(&opts, kind, &ctl).expect("serve"))
    };
    let handles = vec![
        spawn(bare_t.clone(), format!("{robot}-bare"), Server::Bare),
        spawn(lock_t.clone(), robot.clone(), Server::Plant),
    ];
    let mut bare_client = connect(&bare_t, &format!("{robot}-bare"));
    let bare = round_trips(&mut bare_client, n);
    let mut lock_client = connect(&lock_t, &robot);
    let lock = round_trips(&mut lock_client, n);
    let ratio = lock.median / (bare.median + step.median);
    let ratio_out = lock.median / (bare.median + step_out.median);
    println!(
        "{name:18} bare RTT median {} p99 {} | lockstep RTT median {} p99 {} | RTT/(bare+step) = {ratio:.3}, RTT/(bare+step+outputs) = {ratio_out:.3}",
        us(bare.median),
        us(bare.p99),
        us(lock.median),
        us(lock.p99)
    );
    drop((bare_client, lock_client));
    ctl.stop();
    for h in handles {
        let _ = h.join();
    }
}

fn throughput(name: &str, t: Transport, robots: usize, secs: f64) {
    let ctl = ServeControl::silent();
    let robot = format!("tp-{}-{name}-{robots}", std::process::id());
    let opts = ServeOptions { robots, ..ServeOptions::new(t.clone(), robot) };
    let names = opts.robot_names();
    let c = ctl.clone();
    let handles = vec![std::thread::spawn(move || spherebot_bus::serve(&opts, &c).expect("serve"))];
    // One Zenoh session for all clients of this controller process.
    let zsession = match &t {
        Transport::Zenoh(z) => {
            Some(zenoh_bus::ZenohController::open(z, Duration::from_secs(30)).expect("zenoh session"))
        }
        _ => None,
    };
    let total = Arc::new(AtomicU64::new(0));
    // Connect and reset every client first, then all step for the same window.
    let go = Arc::new(AtomicU64::new(0));
    let ready = Arc::new(AtomicU64::new(0));
    let clients: Vec<_> = names
        .iter()
        .cloned()
        .map(|n| {
            let (t, total, go, ready, zs) = (t.clone(), total.clone(), go.clone(), ready.clone(), zsession.clone());
            std::thread::spawn(move || {
                let sc = Scenario::builtin("paper-fig3").expect("builtin");
                let mut c = match (&t, zs) {
                    (Transport::Zenoh(z), Some(s)) => {
                        let id = spherebot_bus::random_id();
                        let ex =
                            zenoh_bus::ZenohController::with_session(s, &z.endpoint, &n, id, Duration::from_secs(30))
                                .expect("connect");
                        let (timeout, resend) = (Duration::from_secs(30), Duration::from_millis(200));
                        Client::with_transport(Box::new(ex), id, &n, timeout, resend)
                    }
                    _ => connect(&t, &n),
                };
                c.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
                ready.fetch_add(1, Ordering::SeqCst);
                while go.load(Ordering::SeqCst) == 0 {
                    std::thread::sleep(Duration::from_millis(1));
                }
                let t0 = Instant::now();
                let mut k = 0;
                while t0.elapsed().as_secs_f64() < secs {
                    c.step(DT, inputs(k)).expect("step");
                    k += 1;
                }
                total.fetch_add(k as u64, Ordering::Relaxed);
            })
        })
        .collect();
    let wait0 = Instant::now();
    while ready.load(Ordering::SeqCst) < robots as u64 && wait0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    go.store(1, Ordering::SeqCst);
    let t0 = Instant::now();
    for c in clients {
        c.join().expect("client");
    }
    let wall = t0.elapsed().as_secs_f64();
    let steps = total.load(Ordering::Relaxed);
    println!("{name:18} N = {robots:3}: {steps:8} steps in {wall:.2} s = {:9.0} steps/s", steps as f64 / wall);
    ctl.stop();
    for h in handles {
        let _ = h.join();
    }
}

fn rk4_fleet_plants(robots: usize) -> Vec<Plant> {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    vec![Plant::new(sc.params, sc.initial, SolverSettings::rk4(DT)).expect("plant"); robots]
}

fn fleet_inputs(robots: usize, k: usize) -> Vec<Inputs> {
    (0..robots).map(|i| inputs(k + i)).collect()
}

/// In-process robot-steps/s of `step` (all cores) on `robots` robots for `secs`.
fn in_process(name: &str, robots: usize, secs: f64, mut step: impl FnMut(&[Inputs])) -> f64 {
    let u = fleet_inputs(robots, 0);
    for _ in 0..10 {
        step(&u);
    }
    let t0 = Instant::now();
    let mut k = 0u64;
    while t0.elapsed().as_secs_f64() < secs {
        step(&u);
        k += 1;
    }
    let rate = (k * robots as u64) as f64 / t0.elapsed().as_secs_f64();
    println!("{name:27} N = {robots:4}: {k:7} fleet steps = {rate:9.0} robot-steps/s");
    rate
}

/// The compute limit, `AutoFleet::step` in-process (lanes, all cores), and
/// the scalar `Fleet::step`: (limit, scalar) robot-steps/s.
fn fleet_limit(robots: usize, secs: f64) -> (f64, f64) {
    let mut auto = AutoFleet::new(rk4_fleet_plants(robots));
    assert!(auto.is_laned(), "an RK4 fleet steps on lanes");
    let limit = in_process("AutoFleet::step (limit)", robots, secs, |u| {
        auto.step(DT, u).expect("step");
    });
    let mut fleet = Fleet::new(rk4_fleet_plants(robots));
    let scalar = in_process("Fleet::step (scalar)", robots, secs, |u| {
        fleet.step(DT, u).expect("step");
    });
    (limit, scalar)
}

/// Batched lockstep over a transport: (robot-steps/s, median round trip s).
fn fleet_batched(name: &str, t: Transport, robots: usize, secs: f64) -> (f64, Stats) {
    let ctl = ServeControl::silent();
    let fleet = format!("fleet-{}-{robots}-{}", std::process::id(), name.replace(' ', "_"));
    let opts = ServeOptions::new(t.clone(), &fleet);
    let c2 = ctl.clone();
    let h = std::thread::spawn(move || spherebot_bus::serve_fleet(&opts, Server::Plant, 0, &c2).expect("serve"));
    let mut o = ConnectOptions::new(t.clone(), &fleet);
    o.timeout = Duration::from_secs(60);
    let mut c = FleetClient::connect(&o).expect("connect");
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    c.reset(robots, &sc.params, &sc.initial, &SolverSettings::rk4(DT), &[]).expect("reset");
    let u = fleet_inputs(robots, 0);
    for _ in 0..10 {
        c.step(DT, &u).expect("step");
    }
    let mut rtt = Vec::new();
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < secs {
        let s = Instant::now();
        c.step(DT, &u).expect("step");
        rtt.push(s.elapsed().as_secs_f64());
    }
    let wall = t0.elapsed().as_secs_f64();
    let rate = (rtt.len() * robots) as f64 / wall;
    drop(c);
    ctl.stop();
    let _ = h.join();
    (rate, stats(rtt))
}

fn fleets(prefix: &Option<String>, secs: f64) {
    let mut rows = Vec::new();
    for robots in [100, 1000] {
        let before = fleet_limit(robots, secs);
        let ipc = fleet_batched("iceoryx2", Transport::Iceoryx2 { prefix: prefix.clone(), spin: false }, robots, secs);
        let zen = fleet_batched("zenoh", Transport::Zenoh(zopts()), robots, secs);
        let after = fleet_limit(robots, secs);
        rows.push((robots, before, after, ipc, zen));
    }
    println!(
        "\nbatched lockstep, RK4 1 ms, one controller; % of the compute limit (AutoFleet on lanes in-process, \
         mean of before and after the bus runs); the scalar Fleet beside it"
    );
    println!("| robots | compute limit (robot-steps/s) | scalar Fleet (limit ÷ scalar) | batched iceoryx2 | batched Zenoh | RTT iceoryx2 (median / p99) | RTT Zenoh (median / p99) |");
    println!("|---|---|---|---|---|---|---|");
    for (robots, (l1, s1), (l2, s2), (ri, si), (rz, sz)) in rows {
        let (limit, scalar) = (0.5 * (l1 + l2), 0.5 * (s1 + s2));
        println!(
            "| {robots} | {limit:.0} ({l1:.0} / {l2:.0}) | {scalar:.0} ({:.2}×) | {ri:.0} = {:.1} % | {rz:.0} = {:.1} % | {} / {} | {} / {} |",
            limit / scalar,
            100.0 * ri / limit,
            100.0 * rz / limit,
            us(si.median).trim(),
            us(si.p99).trim(),
            us(sz.median).trim(),
            us(sz.p99).trim()
        );
    }
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` runs this as a quick smoke test.
    // `cargo bench --workspace --bench bus -- --fleets-only`: the fleet table alone.
    let quick = !std::env::args().any(|a| a == "--bench");
    let n = if quick { 200 } else { 20_000 };
    let nz = if quick { 200 } else { 5_000 };
    let secs = if quick { 0.2 } else { 2.0 };
    let prefix = Some(format!("sbbench{}_", std::process::id()));
    if std::env::args().any(|a| a == "--fleets-only") {
        fleets(&prefix, secs);
        return;
    }
    let step = plant_step_alone(n, false);
    println!("plant step alone (dt = 1 ms)            median {} p99 {}", us(step.median), us(step.p99));
    let step_out = plant_step_alone(n, true);
    println!("plant step + outputs() (what a reply carries) median {} p99 {}", us(step_out.median), us(step_out.p99));
    measure("iceoryx2 spin", Transport::Iceoryx2 { prefix: prefix.clone(), spin: true }, n, &step, &step_out);
    measure("iceoryx2 blocking", Transport::Iceoryx2 { prefix: prefix.clone(), spin: false }, n, &step, &step_out);
    measure("zenoh", Transport::Zenoh(ZenohOptions::default()), nz, &step, &step_out);
    for robots in [1, 10, 100] {
        throughput("iceoryx2 blocking", Transport::Iceoryx2 { prefix: prefix.clone(), spin: false }, robots, secs);
    }
    for robots in [1, 10, 100] {
        throughput("zenoh", Transport::Zenoh(zopts()), robots, secs);
    }
    fleets(&prefix, secs);
}
