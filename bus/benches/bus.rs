//! `cargo bench -p spherebot-bus`: lockstep round trip (command, one 1 ms
//! plant step, reply) against a bare ping-pong of the same messages over the
//! same library and loop, and the plant step alone; then total steps/s with
//! N = 1, 10, 100 robots (one client thread per robot, one process).
//! Plant and controller run on threads of this process; iceoryx2 still goes
//! through shared memory and its event sockets, Zenoh through loopback TCP.
//!
//! Fleets: the compute limit is `AutoFleet::step` in-process over all cores
//! (RK4, 1 ms steps, paper-fig3: four robots per SIMD block, what
//! `serve --fleet` steps), beside the scalar `Fleet::step` (the limit before
//! the lanes); then batched lockstep (one fleet command and one reply per
//! step, one controller thread sharing the cores with the fleet plant) over
//! iceoryx2 and Zenoh at 100 and 1000 robots, as a percentage of that limit,
//! and the bare echo of the same messages (`Server::Bare`) as the
//! transport's own round trip b, with the share t / (t + b) that a fleet
//! step t at the limit would get if it simply added to it. All of these are
//! measured in interleaved rounds of short slices, every percentage against
//! the limit of its own round: the machine drifts by more than the effects.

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

/// The in-process fleets of one size: the compute limit, `AutoFleet::step`
/// (lanes, all cores), and the scalar `Fleet::step` beside it.
struct InProcess {
    auto: AutoFleet,
    scalar: Fleet,
    robots: usize,
}

impl InProcess {
    fn new(robots: usize) -> Self {
        let auto = AutoFleet::new(rk4_fleet_plants(robots));
        assert!(auto.is_laned(), "an RK4 fleet steps on lanes");
        InProcess { auto, scalar: Fleet::new(rk4_fleet_plants(robots)), robots }
    }

    /// (limit, scalar) robot-steps/s, each for `secs`.
    fn rates(&mut self, secs: f64) -> (f64, f64) {
        let (robots, auto, scalar) = (self.robots, &mut self.auto, &mut self.scalar);
        let limit = in_process("AutoFleet::step (limit)", robots, secs, |u| {
            auto.step(DT, u).expect("step");
        });
        let scalar = in_process("Fleet::step (scalar)", robots, secs, |u| {
            scalar.step(DT, u).expect("step");
        });
        (limit, scalar)
    }
}

/// One served fleet (`serve_fleet` on a thread of this process, the plant
/// or the bare echo of the same messages) and its controller, kept up
/// across the rounds.
struct Served {
    ctl: ServeControl,
    handle: std::thread::JoinHandle<()>,
    client: FleetClient,
    inputs: Vec<Inputs>,
}

impl Served {
    fn start(name: &str, t: Transport, kind: Server, robots: usize) -> Self {
        let ctl = ServeControl::silent();
        let fleet = format!("fleet-{}-{robots}-{}", std::process::id(), name.replace(' ', "_"));
        let opts = ServeOptions::new(t.clone(), &fleet);
        let c2 = ctl.clone();
        let handle = std::thread::spawn(move || spherebot_bus::serve_fleet(&opts, kind, 0, &c2).expect("serve"));
        let mut o = ConnectOptions::new(t, &fleet);
        o.timeout = Duration::from_secs(60);
        let mut client = FleetClient::connect(&o).expect("connect");
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        client.reset(robots, &sc.params, &sc.initial, &SolverSettings::rk4(DT), &[]).expect("reset");
        let inputs = fleet_inputs(robots, 0);
        for _ in 0..10 {
            client.step(DT, &inputs).expect("step");
        }
        Served { ctl, handle, client, inputs }
    }

    /// Batched lockstep for `secs`: (robot-steps/s, round trips in s).
    fn run(&mut self, secs: f64) -> (f64, Vec<f64>) {
        let mut rtt = Vec::new();
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            let s = Instant::now();
            self.client.step(DT, &self.inputs).expect("step");
            rtt.push(s.elapsed().as_secs_f64());
        }
        let rate = (rtt.len() * self.inputs.len()) as f64 / t0.elapsed().as_secs_f64();
        (rate, rtt)
    }

    fn stop(self) {
        drop(self.client);
        self.ctl.stop();
        let _ = self.handle.join();
    }
}

/// Median, least and greatest of `v`.
fn spread(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (s[s.len() / 2], s[0], s[s.len() - 1])
}

fn pct((med, lo, hi): (f64, f64, f64)) -> String {
    format!("{:.1} % ({:.1}–{:.1})", 100.0 * med, 100.0 * lo, 100.0 * hi)
}

/// The fleet table. The machine drifts (the limit alone moves by a fifth
/// within a minute), so the figures are taken in `rounds` rounds of short
/// slices, each round measuring the limit, both transports and their bare
/// echoes back to back; every percentage is of the limit of its own round,
/// and the table gives the median and the range over the rounds.
fn fleets(prefix: &Option<String>, secs: f64, rounds: usize) {
    let slice = secs / rounds as f64;
    let ipc_t = || Transport::Iceoryx2 { prefix: prefix.clone(), spin: false };
    let mut rows = Vec::new();
    for robots in [100, 1000] {
        let mut local = InProcess::new(robots);
        let mut ipc = Served::start("iceoryx2", ipc_t(), Server::Plant, robots);
        let mut zen = Served::start("zenoh", Transport::Zenoh(zopts()), Server::Plant, robots);
        let mut ipc_bare = Served::start("iceoryx2 bare", ipc_t(), Server::Bare, robots);
        let mut zen_bare = Served::start("zenoh bare", Transport::Zenoh(zopts()), Server::Bare, robots);
        let (mut limits, mut speedups) = (Vec::new(), Vec::new());
        let (mut of_ipc, mut of_zen, mut share_ipc, mut share_zen) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut rtt_ipc, mut rtt_zen, mut bare_ipc, mut bare_zen) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..rounds {
            let (limit, scalar) = local.rates(slice);
            let (ri, ti) = ipc.run(slice);
            let (rz, tz) = zen.run(slice);
            let (_, bi) = ipc_bare.run(slice);
            let (_, bz) = zen_bare.run(slice);
            // One fleet step at the limit, t, and its share if it simply added
            // to the bare echo's round trip of the same messages, b.
            let t = robots as f64 / limit;
            let (bi, bz) = (stats(bi).median, stats(bz).median);
            limits.push(limit);
            speedups.push(limit / scalar);
            of_ipc.push(ri / limit);
            of_zen.push(rz / limit);
            share_ipc.push(t / (t + bi));
            share_zen.push(t / (t + bz));
            rtt_ipc.extend(ti);
            rtt_zen.extend(tz);
            bare_ipc.push(bi);
            bare_zen.push(bz);
        }
        for s in [ipc, zen, ipc_bare, zen_bare] {
            s.stop();
        }
        let (si, sz) = (stats(rtt_ipc), stats(rtt_zen));
        let (bi, bz) = (spread(&bare_ipc).0, spread(&bare_zen).0);
        rows.push((
            robots,
            spread(&limits),
            spread(&speedups),
            spread(&of_ipc),
            spread(&of_zen),
            spread(&share_ipc),
            spread(&share_zen),
            si,
            sz,
            bi,
            bz,
        ));
    }
    println!(
        "\nbatched lockstep, RK4 1 ms, one controller, {rounds} interleaved rounds of {slice:.2} s per figure; \
         % of the compute limit (AutoFleet on lanes in-process) of the same round: median (range over the rounds); \
         t / (t + b): the share left if one fleet step at the limit (t) simply added to the bare echo's round trip \
         of the same messages (b)"
    );
    println!("| robots | compute limit (robot-steps/s) | limit ÷ scalar Fleet | batched iceoryx2 | batched Zenoh | t / (t + b) iceoryx2 | t / (t + b) Zenoh | RTT iceoryx2 (median / p99) | RTT Zenoh (median / p99) | bare echo RTT b, iceoryx2 / Zenoh (median) |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (robots, limit, speedup, oi, oz, ci, cz, si, sz, bi, bz) in rows {
        println!(
            "| {robots} | {:.0} ({:.0}–{:.0}) | {:.2}× ({:.2}–{:.2}) | {} | {} | {} | {} | {} / {} | {} / {} | {} / {} |",
            limit.0,
            limit.1,
            limit.2,
            speedup.0,
            speedup.1,
            speedup.2,
            pct(oi),
            pct(oz),
            pct(ci),
            pct(cz),
            us(si.median).trim(),
            us(si.p99).trim(),
            us(sz.median).trim(),
            us(sz.p99).trim(),
            us(bi).trim(),
            us(bz).trim()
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
    let rounds = if quick { 2 } else { 7 };
    if std::env::args().any(|a| a == "--fleets-only") {
        fleets(&prefix, 2.0 * secs, rounds);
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
    fleets(&prefix, 2.0 * secs, rounds);
}
