//! The controller host of `tests/tests/bus_netns.rs`: run inside the
//! controller's network namespace by that test (not useful on its own).
//!
//! `netns_driver ENDPOINT PREFIX_A PREFIX_B FLEET N NF PAUSE_MS`: one Zenoh
//! session in client mode to the router at ENDPOINT, one
//! `spherebot_bus::Client` per robot (`PREFIX_A-0 … PREFIX_A-(N-1)`, the same
//! for B) and one `FleetClient` of the fleet FLEET (NF robots, its own
//! session). Every robot is driven on its own thread, one step every
//! PAUSE_MS, each step compared bit for bit with its own library plant
//! (`Plant::step`); the fleet's robots likewise, one fleet step at a time.
//! Host A's and the fleet's controllers have the timeout
//! `netns::LOSS_TIMEOUT` (a lost host is an error within the lease + 2 s),
//! host B's `netns::OUTAGE_TIMEOUT` (they ride out a link outage longer than
//! the lease). Lines on stdout (the test timestamps them as they come):
//!
//! - `driving` once every robot is reset and stepping;
//! - `log LEVEL MESSAGE`: the bus client's log (`plant `nsa-3` left the bus …`);
//! - `lost NAME STEPS KIND MESSAGE`: robot NAME's step failed (`PlantGone`,
//!   `Timeout`) after STEPS good steps; it stops, its rows kept; for the
//!   fleet one line per robot, `FLEET[i]`;
//! - `restarted NAME SESSION`: (after `restarted` on stdin) robot NAME met
//!   its new plant (`PlantRestarted`), reset, drives again;
//! - `resumed LABEL SECS` (after `mark LABEL GROUPS` on stdin, GROUPS some of
//!   `a`, `b`, `f`): every robot of those groups has made two more steps;
//! - `progress A B F` (after `progress` on stdin): the steps so far of host
//!   A's robots, of B's (sums) and of the fleet;
//! - after `stop` on stdin: each robot reads its plant's state (`get`: its
//!   time is the library's, so the last step was not taken twice) and
//!   prints `rows NAME R_DT R_IN RUN SESSIONS ROWS HASH` per run (the test
//!   recomputes the hash with the library; SESSIONS: 1 if the plant's
//!   session never changed within the run), then `stopped`.
//!
//! Any mismatch or unexpected error panics (non-zero exit, message on stderr).

use std::io::{BufRead, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{channel, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use spherebot_bus::zenoh_bus::ZenohController;
use spherebot_bus::{Client, ClientError, ConnectOptions, FleetClient, Transport, ZenohMode, ZenohOptions};
use spherebot_plant::{Inputs, Plant, Scenario};
use spherebot_tests::netns::{dt, inputs, RowHash, FLEET_BASE, LOSS_TIMEOUT, OUTAGE_TIMEOUT};

/// The controllers' re-send period: the client's default (200 ms, backing
/// off to 2 s). Without the back-off, re-sends to a silent host queued up in
/// the router (TCP loses nothing) until it dropped the host, and from 50
/// controllers that backlog stalled the router for the other hosts' robots
/// on the same controller session; this test is what showed it.
const RESEND: Duration = Duration::from_millis(200);

fn say(s: &str) {
    let mut o = std::io::stdout().lock();
    writeln!(o, "{s}").expect("stdout");
    o.flush().expect("flush");
}

/// The bus library's log lines, on stdout as `log LEVEL MESSAGE`.
struct Stdout;
impl log::Log for Stdout {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.target().starts_with("spherebot")
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            say(&format!("log {} {}", r.level(), r.args()));
        }
    }
    fn flush(&self) {}
}

fn library() -> Plant {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    Plant::new(sc.params, sc.initial, sc.solver).expect("plant")
}

fn kind(e: &ClientError) -> &'static str {
    match e {
        ClientError::PlantGone(_) => "PlantGone",
        ClientError::Timeout { .. } => "Timeout",
        ClientError::PlantRestarted { .. } => "PlantRestarted",
        _ => "other",
    }
}

/// What the threads share: the stop flag and every robot's step count (for `mark`).
struct Shared {
    stop: AtomicBool,
    pause: Duration,
    progress: Vec<AtomicU64>,
}

/// One run of a robot: its rows so far.
struct Run {
    hash: RowHash,
    session: u64,
    same_session: bool,
}

/// One controller and the library plant it is compared with.
struct Robot {
    name: String,
    k: u32,
    client: Client,
    direct: Plant,
    runs: Vec<Run>,
}

impl Robot {
    fn reset(&mut self) {
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        let r = self
            .client
            .reset(&sc.params, &sc.initial, &sc.solver)
            .unwrap_or_else(|e| panic!("{}: reset: {e}", self.name));
        self.direct = library();
        assert_eq!(r.outputs, self.direct.outputs().to_array(), "{}: initial outputs", self.name);
        self.runs.push(Run { hash: RowHash::default(), session: r.session, same_session: true });
    }

    /// Step until stopped, each step compared with the library's to the bit;
    /// a failed step ends the drive with a `lost` line (returns true).
    fn drive(&mut self, sh: &Shared) -> bool {
        while !sh.stop.load(Ordering::SeqCst) {
            let run = self.runs.last_mut().expect("a run");
            let steps = run.hash.rows;
            let (dt, u) = (dt(self.k, steps), inputs(self.k, steps));
            let s = match self.client.step(dt, u) {
                Ok(s) => s,
                Err(e @ (ClientError::PlantGone(_) | ClientError::Timeout { .. })) => {
                    say(&format!("lost {} {steps} {} {e}", self.name, kind(&e)));
                    return true;
                }
                Err(e) => panic!("{}: step {steps}: {e}", self.name),
            };
            self.direct.step(dt, u).expect("library step");
            assert_eq!(s.time.to_bits(), self.direct.time().to_bits(), "{}: time at step {steps}", self.name);
            let want = self.direct.outputs().to_array();
            for (i, (a, b)) in s.outputs.iter().zip(want.iter()).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "{}: output {i} at step {steps}: {a} vs {b}", self.name);
            }
            run.same_session &= s.session == run.session;
            run.hash.add(s.time, &s.outputs);
            sh.progress[self.k as usize].fetch_add(1, Ordering::SeqCst);
            std::thread::sleep(sh.pause);
        }
        false
    }

    /// The plant host is back (a new process): `PlantRestarted`, then reset.
    fn restart(&mut self) {
        let mut tries = 0;
        let steps = self.runs.last().map_or(0, |r| r.hash.rows);
        loop {
            match self.client.step(dt(self.k, steps), inputs(self.k, steps)) {
                Err(ClientError::PlantRestarted { old, new }) => {
                    assert_ne!(old, new, "{}", self.name);
                    say(&format!("restarted {} {new:016x}", self.name));
                    break;
                }
                Err(ClientError::PlantGone(_) | ClientError::Timeout { .. }) if tries < 3 => tries += 1,
                other => panic!("{}: after the restart, wanted PlantRestarted, got {other:?}", self.name),
            }
        }
        self.reset();
    }

    /// The plant's time now is the library's (the last step was taken once); the rows of each run.
    fn finish(&mut self, lost: bool) {
        if !lost {
            let s = self.client.get().unwrap_or_else(|e| panic!("{}: get: {e}", self.name));
            assert_eq!(s.time.to_bits(), self.direct.time().to_bits(), "{}: the plant's time at the end", self.name);
        }
        for (i, r) in self.runs.iter().enumerate() {
            let same = if r.same_session { 1 } else { 0 };
            let h = r.hash;
            say(&format!("rows {} {} {} {} {same} {} {:016x}", self.name, self.k, self.k, i + 1, h.rows, h.hash));
        }
    }
}

/// What a robot's thread is asked to do (each controller lives on its own
/// thread: a `Client` is not `Send`).
#[derive(Clone, Copy)]
enum Job {
    /// Reset and drive until stopped or lost.
    Drive,
    /// The plant host is back: `PlantRestarted`, reset, drive.
    Restart,
    /// Read the plant's state, print the rows.
    Finish,
}

/// What a controller thread tells the main thread.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Done {
    /// Reset: stepping.
    Started,
    /// The drive ended (stopped or lost).
    Ended,
    /// The rows are printed.
    Finished,
}

/// The fleet's controller: NF robots, one fleet step at a time.
fn fleet_thread(fleet: String, nf: usize, slot: usize, endpoint: String, sh: Arc<Shared>, done: Sender<Done>) {
    let z = ZenohOptions { endpoint, mode: ZenohMode::Client, config_file: None };
    let mut opts = ConnectOptions::new(Transport::Zenoh(z), &fleet);
    opts.timeout = LOSS_TIMEOUT;
    opts.resend = RESEND;
    let mut c = FleetClient::connect(&opts).unwrap_or_else(|e| panic!("{fleet}: connect: {e}"));
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let states =
        c.reset(nf, &sc.params, &sc.initial, &sc.solver, &[]).unwrap_or_else(|e| panic!("{fleet}: reset: {e}"));
    let mut direct: Vec<Plant> = (0..nf).map(|_| library()).collect();
    for (i, (s, p)) in states.iter().zip(&direct).enumerate() {
        assert_eq!(s.outputs, p.outputs().to_array(), "{fleet}[{i}]: initial outputs");
    }
    let session = c.session();
    let mut hashes = vec![RowHash::default(); nf];
    let mut u: Vec<Inputs> = Vec::with_capacity(nf);
    let mut steps = 0u64;
    done.send(Done::Started).expect("main");
    let lost = loop {
        if sh.stop.load(Ordering::SeqCst) {
            break false;
        }
        let dt = dt(FLEET_BASE, steps);
        u.clear();
        u.extend((0..nf).map(|i| inputs(FLEET_BASE + i as u32, steps)));
        let states = match c.step(dt, &u) {
            Ok(s) => s,
            Err(e @ (ClientError::PlantGone(_) | ClientError::Timeout { .. })) => {
                // The fleet's host is lost: every robot of it, by name.
                for i in 0..nf {
                    say(&format!("lost {fleet}[{i}] {steps} {} {e}", kind(&e)));
                }
                break true;
            }
            Err(e) => panic!("{fleet}: step {steps}: {e}"),
        };
        for (i, (s, p)) in states.iter().zip(direct.iter_mut()).enumerate() {
            p.step(dt, u[i]).expect("library step");
            assert_eq!(s.time.to_bits(), p.time().to_bits(), "{fleet}[{i}]: time at step {steps}");
            for (j, (a, b)) in s.outputs.iter().zip(p.outputs().to_array().iter()).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "{fleet}[{i}]: output {j} at step {steps}: {a} vs {b}");
            }
            hashes[i].add(s.time, &s.outputs);
        }
        assert_eq!(c.header().session, session, "{fleet}: the fleet's session changed");
        steps += 1;
        sh.progress[slot].fetch_add(1, Ordering::SeqCst);
        std::thread::sleep(sh.pause);
    };
    done.send(Done::Ended).expect("main");
    // Wait for `stop` (a Finish of every thread), then the rows.
    while !sh.stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(20));
    }
    if !lost {
        let states = c.get().unwrap_or_else(|e| panic!("{fleet}: get: {e}"));
        for (i, (s, p)) in states.iter().zip(&direct).enumerate() {
            assert_eq!(s.time.to_bits(), p.time().to_bits(), "{fleet}[{i}]: the plant's time at the end");
        }
    }
    for (i, h) in hashes.iter().enumerate() {
        let r_in = FLEET_BASE + i as u32;
        say(&format!("rows {fleet}[{i}] {FLEET_BASE} {r_in} 1 1 {} {:016x}", h.rows, h.hash));
    }
    done.send(Done::Finished).expect("main");
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    assert_eq!(a.len(), 7, "usage: netns_driver ENDPOINT PREFIX_A PREFIX_B FLEET N NF PAUSE_MS");
    let (endpoint, pa, pb, fleet) = (a[0].clone(), &a[1], &a[2], a[3].clone());
    let n: usize = a[4].parse().expect("N");
    let nf: usize = a[5].parse().expect("NF");
    let pause = Duration::from_millis(a[6].parse().expect("PAUSE_MS"));
    static LOGGER: Stdout = Stdout;
    log::set_logger(&LOGGER).map(|()| log::set_max_level(log::LevelFilter::Info)).expect("logger");
    let z = ZenohOptions { endpoint: endpoint.clone(), mode: ZenohMode::Client, config_file: None };
    let session = ZenohController::open(&z, Duration::from_secs(20)).expect("open the controller session");
    let sh = Arc::new(Shared {
        stop: AtomicBool::new(false),
        pause,
        progress: (0..2 * n + 1).map(|_| AtomicU64::new(0)).collect(),
    });
    // One thread per controller, all on the one session; jobs in, completions out.
    let (done_tx, done) = channel::<Done>();
    let mut jobs: Vec<Sender<Job>> = Vec::new();
    for (h, prefix) in [pa, pb].into_iter().enumerate() {
        for i in 0..n {
            let name = format!("{prefix}-{i}");
            let k = (h * n + i) as u32;
            let timeout = if h == 0 { LOSS_TIMEOUT } else { OUTAGE_TIMEOUT };
            let (tx, rx) = channel::<Job>();
            let (session, endpoint, done_tx, sh) = (session.clone(), endpoint.clone(), done_tx.clone(), sh.clone());
            std::thread::spawn(move || {
                let id = 0x6e65_7400_0000_0000 | ((h as u64) << 16) | i as u64;
                let ex = ZenohController::with_session(session, &endpoint, &name, id, Duration::from_secs(20))
                    .unwrap_or_else(|e| panic!("{name}: connect: {e}"));
                let client = Client::with_transport(Box::new(ex), id, &name, timeout, RESEND);
                let mut r = Robot { name, k, client, direct: library(), runs: Vec::new() };
                let mut lost = false;
                for job in rx {
                    let done = match job {
                        Job::Drive | Job::Restart => {
                            if matches!(job, Job::Drive) {
                                r.reset();
                            } else {
                                r.restart();
                            }
                            done_tx.send(Done::Started).expect("main");
                            lost = r.drive(&sh);
                            Done::Ended
                        }
                        Job::Finish => {
                            r.finish(lost);
                            Done::Finished
                        }
                    };
                    if done_tx.send(done).is_err() {
                        break;
                    }
                }
            });
            jobs.push(tx);
        }
    }
    let (fsh, fdone) = (sh.clone(), done_tx.clone());
    let fleet_name = fleet.clone();
    std::thread::spawn(move || fleet_thread(fleet_name, nf, 2 * n, endpoint, fsh, fdone));
    // A controller that panicked (a mismatch: its message is on stderr) never answers.
    let mut counts = [0usize; 3];
    let mut wait = |what: Done, total: usize| {
        while counts[what as usize] < total {
            let d = done.recv_timeout(Duration::from_secs(100)).expect("a controller gave no answer (see its panic)");
            counts[d as usize] += 1;
        }
    };
    for tx in &jobs {
        tx.send(Job::Drive).expect("a controller thread died (see its panic above)");
    }
    wait(Done::Started, 2 * n + 1);
    say("driving");
    // Drives started (robots and fleet): each ends once.
    let mut drives = 2 * n + 1;
    for line in std::io::stdin().lock().lines() {
        let line = line.expect("stdin");
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["mark", label, groups] => {
                let mut slots: Vec<usize> = Vec::new();
                for g in groups.chars() {
                    match g {
                        'a' => slots.extend(0..n),
                        'b' => slots.extend(n..2 * n),
                        'f' => slots.push(2 * n),
                        _ => panic!("mark: unknown group `{g}`"),
                    }
                }
                let from: Vec<u64> = slots.iter().map(|&s| sh.progress[s].load(Ordering::SeqCst)).collect();
                let (sh, label, t0) = (sh.clone(), label.to_string(), Instant::now());
                std::thread::spawn(move || loop {
                    if slots.iter().zip(&from).all(|(&s, &f)| sh.progress[s].load(Ordering::SeqCst) >= f + 2) {
                        say(&format!("resumed {label} {:.3}", t0.elapsed().as_secs_f64()));
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(5));
                });
            }
            ["progress"] => {
                let sum = |r: std::ops::Range<usize>| r.map(|s| sh.progress[s].load(Ordering::SeqCst)).sum::<u64>();
                say(&format!("progress {} {} {}", sum(0..n), sum(n..2 * n), sum(2 * n..2 * n + 1)));
            }
            ["restarted"] => {
                // Host A is back (a new plant process, new session); its drives had ended (lost).
                for tx in &jobs[..n] {
                    tx.send(Job::Restart).expect("a controller thread died (see its panic above)");
                }
                drives += n;
                wait(Done::Started, drives);
                say("driving again");
            }
            ["stop"] => break,
            other => panic!("driver: unknown command {other:?}"),
        }
    }
    sh.stop.store(true, Ordering::SeqCst);
    wait(Done::Ended, drives);
    for tx in &jobs {
        tx.send(Job::Finish).expect("a controller thread died (see its panic above)");
    }
    // The robots' Finish, and the fleet's rows.
    wait(Done::Finished, 2 * n + 1);
    say("stopped");
}
