//! The controller host of `tests/tests/bus_netns.rs`: run inside the
//! controller's network namespace by that test (not useful on its own).
//!
//! `netns_driver ENDPOINT PREFIX_A PREFIX_B N STEPS`: one Zenoh session in
//! client mode to the router at ENDPOINT, one `spherebot_bus::Client` per
//! robot (`PREFIX_A-0 … PREFIX_A-(N-1)`, the same for B), each stepped
//! against its own library plant (`Plant::step`) and compared bit for bit.
//! Phases are started by lines on stdin and end with a line on stdout:
//!
//! - (start) all 2N robots: reset, STEPS steps → `phase1 ok`
//! - `killed` (host A's plant was SIGKILLed): A's controllers step and must
//!   fail with `PlantGone`, `Timeout` or `PlantRestarted`; B's step on for
//!   STEPS more, bit-identical → `phase2 ok <a's errors>`
//! - `restarted` (host A serves again): A's controllers get `PlantRestarted`,
//!   reset, and step STEPS, bit-identical; B steps STEPS more → `phase3 ok`
//!
//! Any mismatch or unexpected error panics (non-zero exit, message on stderr).

use std::io::BufRead;
use std::sync::mpsc::{channel, Sender};
use std::time::Duration;

use spherebot_bus::zenoh_bus::ZenohController;
use spherebot_bus::{Client, ClientError, ZenohMode, ZenohOptions};
use spherebot_plant::{Inputs, Plant, Scenario};

/// One controller and the library plant it is compared with.
struct Robot {
    name: String,
    k: u32,
    client: Client,
    direct: Plant,
    steps: u32,
}

fn inputs(r: u32, k: u32) -> Inputs {
    let t = k as f64 + 13.0 * r as f64;
    Inputs::new(0.8 + 0.5 * (0.1 * t).sin(), 0.3 * (0.07 * t).cos())
}

fn dt(r: u32, k: u32) -> f64 {
    [0.001, 0.0025, 0.01, 0.004][(k + r) as usize % 4]
}

impl Robot {
    fn reset(&mut self) {
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        let r = self
            .client
            .reset(&sc.params, &sc.initial, &sc.solver)
            .unwrap_or_else(|e| panic!("{}: reset: {e}", self.name));
        self.direct = Plant::new(sc.params, sc.initial, sc.solver).expect("plant");
        self.steps = 0;
        assert_eq!(r.outputs, self.direct.outputs().to_array(), "{}: initial outputs", self.name);
    }

    /// `n` steps, each compared with the library's to the bit.
    fn step(&mut self, n: u32) {
        for _ in 0..n {
            let (dt, u) = (dt(self.k, self.steps), inputs(self.k, self.steps));
            let s = self.client.step(dt, u).unwrap_or_else(|e| panic!("{}: step {}: {e}", self.name, self.steps));
            self.direct.step(dt, u).expect("library step");
            assert_eq!(s.time.to_bits(), self.direct.time().to_bits(), "{}: time at step {}", self.name, self.steps);
            let want = self.direct.outputs().to_array();
            for (i, (a, b)) in s.outputs.iter().zip(want.iter()).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "{}: output {i} at step {}: {a} vs {b}", self.name, self.steps);
            }
            self.steps += 1;
        }
    }
}

fn wait_line(want: &str) {
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line).expect("stdin");
    assert_eq!(line.trim(), want, "driver expected `{want}` on stdin");
}

fn say(s: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    writeln!(o, "{s}").expect("stdout");
    o.flush().expect("flush");
}

/// What a robot's thread is asked to do (each controller lives on its own
/// thread: a `Client` is not `Send`).
#[derive(Clone, Copy)]
enum Job {
    /// Reset and step.
    Run(u32),
    /// Step on.
    Step(u32),
    /// Step once with the plant host dead: the bus client's error, by name.
    ExpectDown,
    /// The plant host is back: `PlantRestarted`, then reset and step.
    ExpectRestart(u32),
}

impl Robot {
    fn job(&mut self, job: Job) -> String {
        match job {
            Job::Run(n) => {
                self.reset();
                self.step(n);
                "ok".into()
            }
            Job::Step(n) => {
                self.step(n);
                "ok".into()
            }
            Job::ExpectDown => match self.client.step(dt(self.k, self.steps), inputs(self.k, self.steps)) {
                Err(ClientError::PlantGone(_)) => "PlantGone".into(),
                Err(ClientError::Timeout { .. }) => "Timeout".into(),
                Err(ClientError::PlantRestarted { .. }) => "PlantRestarted".into(),
                Err(e) => panic!("{}: unexpected error after the kill: {e}", self.name),
                Ok(s) => panic!("{}: a step answered after its plant host was killed: {s:?}", self.name),
            },
            Job::ExpectRestart(n) => {
                // The first command of the old run meets the new plant: PlantRestarted
                // (a few tries while the new plant's routes reach this host).
                let mut tries = 0;
                loop {
                    match self.client.step(dt(self.k, self.steps), inputs(self.k, self.steps)) {
                        Err(ClientError::PlantRestarted { old, new }) => {
                            assert_ne!(old, new, "{}", self.name);
                            break;
                        }
                        Err(ClientError::PlantGone(_) | ClientError::Timeout { .. }) if tries < 3 => tries += 1,
                        other => panic!("{}: after the restart, wanted PlantRestarted, got {other:?}", self.name),
                    }
                }
                self.reset();
                self.step(n);
                "ok".into()
            }
        }
    }
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    assert_eq!(a.len(), 5, "usage: netns_driver ENDPOINT PREFIX_A PREFIX_B N STEPS");
    let (endpoint, pa, pb) = (a[0].clone(), &a[1], &a[2]);
    let n: u32 = a[3].parse().expect("N");
    let steps: u32 = a[4].parse().expect("STEPS");
    let z = ZenohOptions { endpoint: endpoint.clone(), mode: ZenohMode::Client, config_file: None };
    // Short enough that a dead host's controllers give up within the test's
    // time; a step through the router takes well under a millisecond.
    let timeout = Duration::from_secs(5);
    let session = ZenohController::open(&z, Duration::from_secs(20)).expect("open the controller session");
    // One thread per controller, all on the one session; jobs in, results out.
    let (done_tx, done) = channel::<(usize, String)>();
    let mut jobs: Vec<Sender<Job>> = Vec::new();
    for (h, prefix) in [pa, pb].into_iter().enumerate() {
        for i in 0..n {
            let name = format!("{prefix}-{i}");
            let k = h as u32 * n + i;
            let (tx, rx) = channel::<Job>();
            let (session, endpoint, done_tx) = (session.clone(), endpoint.clone(), done_tx.clone());
            std::thread::spawn(move || {
                let id = 0x6e65_7400_0000_0000 | ((h as u64) << 16) | i as u64;
                let ex = ZenohController::with_session(session, &endpoint, &name, id, Duration::from_secs(20))
                    .unwrap_or_else(|e| panic!("{name}: connect: {e}"));
                let client = Client::with_transport(Box::new(ex), id, &name, timeout, Duration::from_millis(200));
                let sc = Scenario::builtin("paper-fig3").expect("builtin");
                let direct = Plant::new(sc.params, sc.initial, sc.solver).expect("plant");
                let mut r = Robot { name, k, client, direct, steps: 0 };
                for job in rx {
                    let out = r.job(job);
                    if done_tx.send((k as usize, out)).is_err() {
                        break;
                    }
                }
            });
            jobs.push(tx);
        }
    }
    let n = n as usize;
    // Give `job_a` to host A's robots and `job_b` to host B's (None: nothing), and collect the results.
    let run = |job_a: Option<Job>, job_b: Option<Job>| -> Vec<(usize, String)> {
        let mut want = 0;
        for (k, tx) in jobs.iter().enumerate() {
            if let Some(j) = if k < n { job_a } else { job_b } {
                tx.send(j).expect("a controller thread died (see its panic above)");
                want += 1;
            }
        }
        // A controller that panicked (a mismatch: its message is on stderr) never answers.
        (0..want)
            .map(|_| {
                done.recv_timeout(Duration::from_secs(100)).expect("a controller gave no result (see its panic above)")
            })
            .collect()
    };

    // Phase 1: every robot of both hosts.
    run(Some(Job::Run(steps)), Some(Job::Run(steps)));
    say(&format!("phase1 ok {} robots x {steps} steps", 2 * n));

    // Phase 2: host A is gone.
    wait_line("killed");
    let results = run(Some(Job::ExpectDown), Some(Job::Step(steps)));
    let count = |what: &str| results.iter().filter(|(k, e)| *k < n && e == what).count();
    say(&format!(
        "phase2 ok PlantGone={} Timeout={} PlantRestarted={}",
        count("PlantGone"),
        count("Timeout"),
        count("PlantRestarted")
    ));

    // Phase 3: host A is back (a new plant process, new session).
    wait_line("restarted");
    run(Some(Job::ExpectRestart(steps)), Some(Job::Step(steps)));
    say(&format!("phase3 ok {n} robots of host A reset and stepped again, host B at {} steps", 3 * steps));
}
