//! Serving robots: options, the realtime clock, and `serve` (N robots, one
//! thread each, over either transport).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use spherebot_plant::Inputs;

use crate::core::PlantServer;
use crate::msg::StateMsg;

/// How the plant's time advances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// One step per Step command, of the command's dt.
    Lockstep,
    /// Steps of 1/rate s at wall-clock rate with the latest command's torques
    /// held; the state is published after every step.
    Realtime {
        /// Steps (and publications) per second.
        rate: f64,
    },
}

/// Which bus.
#[derive(Debug, Clone, PartialEq)]
pub enum Transport {
    /// iceoryx2 shared memory (same host).
    Iceoryx2 {
        /// `global.prefix` override (tests), else the global config's.
        prefix: Option<String>,
        /// Poll instead of waiting on events.
        spin: bool,
    },
    /// Zenoh.
    Zenoh(crate::zenoh_bus::ZenohOptions),
}

/// What to serve.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The bus.
    pub transport: Transport,
    /// Robot name; with `robots` > 1 the robots are `NAME-0 … NAME-(N-1)`.
    pub robot: String,
    /// Number of robots (independent plants, one thread each).
    pub robots: usize,
    /// Clock.
    pub clock: Clock,
}

impl ServeOptions {
    /// The served robot names.
    pub fn robot_names(&self) -> Vec<String> {
        if self.robots <= 1 {
            vec![self.robot.clone()]
        } else {
            (0..self.robots).map(|i| format!("{}-{i}", self.robot)).collect()
        }
    }
}

/// Shared by the robot threads: the stop flag and logging.
#[derive(Clone, Default)]
pub struct ServeControl {
    stop: Arc<AtomicBool>,
    housekeeper: Arc<AtomicBool>,
    peers: Arc<std::sync::atomic::AtomicI64>,
    quiet: bool,
    silent: bool,
}

impl ServeControl {
    /// Quiet: no per-event log lines (the `serving` lines are still printed).
    pub fn new(quiet: bool) -> Self {
        ServeControl { stop: Arc::default(), housekeeper: Arc::default(), peers: Arc::default(), quiet, silent: false }
    }
    /// No output at all (benchmarks).
    pub fn silent() -> Self {
        ServeControl { silent: true, ..Self::new(true) }
    }
    /// Controllers connected to any robot of this process (as far as events tell).
    pub fn peers(&self) -> i64 {
        self.peers.load(Ordering::SeqCst)
    }
    /// A robot saw controllers connect (+) or leave (−).
    pub fn add_peers(&self, delta: i64) {
        self.peers.fetch_add(delta, Ordering::SeqCst);
    }
    /// True for exactly one robot thread: the one that cleans up dead nodes
    /// for the whole process (one sweep per process, not one per robot).
    pub fn claim_housekeeping(&self) -> bool {
        self.housekeeper.compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst).is_ok()
    }
    /// Ask every robot thread to stop.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }
    /// Stop requested?
    pub fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
    /// A robot is up: prints `serving <robot> session <hex>` on stdout.
    pub fn started(&self, robot: &str, session: u64) {
        if self.silent {
            return;
        }
        println!("serving {robot} session {session:016x}");
    }
    /// An event worth a line on stderr.
    pub fn log(&self, robot: &str, msg: &str) {
        if !self.quiet {
            eprintln!("[{robot}] {msg}");
        }
    }
    /// A robot stopped.
    pub fn finished(&self, robot: &str, s: &PlantServer) {
        if self.silent {
            return;
        }
        eprintln!("[{robot}] stopped after {} replies, {} steps, {} overruns", s.replies, s.steps, s.overruns);
    }
}

/// The realtime clock of one robot (does nothing in lockstep).
pub struct Ticker {
    period: Option<Duration>,
    next: Instant,
}

impl Ticker {
    /// For a clock.
    pub fn new(clock: Clock) -> Self {
        let period = match clock {
            Clock::Lockstep => None,
            Clock::Realtime { rate } => Some(Duration::from_secs_f64(1.0 / rate)),
        };
        Ticker { period, next: Instant::now() + period.unwrap_or_default() }
    }

    /// Time to the next tick (None in lockstep).
    pub fn until_next(&self) -> Option<Duration> {
        self.period.map(|_| self.next.saturating_duration_since(Instant::now()))
    }

    /// If a tick is due: step the plant one period with the held torques,
    /// count an overrun when late by more than a period, and return the state
    /// to publish.
    pub fn tick(&mut self, server: &mut PlantServer) -> Option<StateMsg> {
        let period = self.period?;
        let now = Instant::now();
        if now < self.next {
            return None;
        }
        let late = now - self.next;
        if let Some(plant) = server.plant_mut() {
            let inputs: Inputs = plant.inputs();
            if plant.step(period.as_secs_f64(), inputs).is_ok() {
                server.steps += 1;
            }
        }
        let took = now.elapsed();
        self.next += period;
        if late > period || took > period {
            server.overruns += 1;
            // Do not try to catch up a backlog: resume the rate from now.
            if self.next < Instant::now() {
                self.next = Instant::now() + period;
            }
        }
        Some(server.state_now())
    }
}

/// Serve every robot of `opts`, one thread each, until stopped (or a robot fails).
pub fn serve(opts: &ServeOptions, ctl: &ServeControl) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let names = opts.robot_names();
    match &opts.transport {
        Transport::Iceoryx2 { prefix, spin } => {
            let handles: Vec<_> = names
                .into_iter()
                .map(|name| {
                    let (prefix, spin, clock, ctl) = (prefix.clone(), *spin, opts.clock, ctl.clone());
                    std::thread::Builder::new()
                        .name(format!("plant-{name}"))
                        .spawn(move || {
                            let r = crate::ipc::serve_robot(&name, prefix.as_deref(), spin, clock, &ctl);
                            if r.is_err() {
                                ctl.stop();
                            }
                            r
                        })
                        .expect("spawn")
                })
                .collect();
            let mut first = Ok(());
            for h in handles {
                let r = h.join().map_err(|_| "a plant thread panicked")?;
                if first.is_ok() {
                    first = r;
                }
            }
            first
        }
        Transport::Zenoh(z) => crate::zenoh_bus::serve(z, &names, opts.clock, ctl),
    }
}
