//! Layer 5: serving robots. One serve loop ([`serve_robot`]) over any
//! [`PlantTransport`], and one spawner ([`serve`]: N robots, one thread
//! each). Nothing is printed: what happens goes to the [`ServeControl`]'s
//! event sink as [`ServeEvent`]s, and the caller decides what to show.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::core::{bare_reply, Clock, PlantServer, Ticker};
use crate::fleet::{BareFleet, FleetHandler, FleetServer};
use crate::id::random_id;
use crate::msg::{Command, Status};
use crate::select::Transport;
use crate::transport::{PeerEvent, PlantSide, PlantTransport, Request, TransportError};

/// The longest a robot thread waits before it looks at its stop flag again.
const IDLE: Duration = Duration::from_millis(250);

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
    /// The most internal steps a Reset may allow one Step (docs/protocol.md, "Step budget").
    pub step_budget: u64,
}

impl ServeOptions {
    /// One robot named `robot` on `transport`, in lockstep, with the default step budget.
    pub fn new(transport: Transport, robot: impl Into<String>) -> Self {
        ServeOptions {
            transport,
            robot: robot.into(),
            robots: 1,
            clock: Clock::Lockstep,
            step_budget: crate::core::DEFAULT_STEP_BUDGET,
        }
    }

    /// The served robot names.
    pub fn robot_names(&self) -> Vec<String> {
        if self.robots <= 1 {
            vec![self.robot.clone()]
        } else {
            (0..self.robots).map(|i| format!("{}-{i}", self.robot)).collect()
        }
    }
}

/// What a serving robot reports.
#[derive(Debug, Clone, PartialEq)]
pub enum ServeEvent<'a> {
    /// The robot is up with this session id.
    Started {
        /// Robot name.
        robot: &'a str,
        /// The plant's session id.
        session: u64,
    },
    /// The transport noticed something about peers or the process.
    Peer {
        /// Robot name.
        robot: &'a str,
        /// What.
        event: &'a PeerEvent,
    },
    /// The realtime clock halted the run: a step failed (published with this status).
    ClockHalted {
        /// Robot name.
        robot: &'a str,
        /// The step's error status.
        status: Status,
        /// Its value (see [`Status`]).
        value: f64,
    },
    /// The robot stopped.
    Stopped {
        /// Robot name.
        robot: &'a str,
        /// Commands answered.
        replies: u64,
        /// Plant steps taken.
        steps: u64,
        /// Realtime overruns.
        overruns: u64,
    },
}

/// An event sink.
pub type EventSink = Arc<dyn Fn(&ServeEvent<'_>) + Send + Sync>;

/// Shared by the robot threads: the stop flag and the event sink.
#[derive(Clone, Default)]
pub struct ServeControl {
    stop: Arc<AtomicBool>,
    sink: Option<EventSink>,
}

impl ServeControl {
    /// No events reported (benchmarks, tests).
    pub fn silent() -> Self {
        Self::default()
    }
    /// Events go to `sink` (called on the robots' threads).
    pub fn with_sink(sink: impl Fn(&ServeEvent<'_>) + Send + Sync + 'static) -> Self {
        ServeControl { stop: Arc::default(), sink: Some(Arc::new(sink)) }
    }
    /// Ask every robot thread to stop.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }
    /// Stop requested?
    pub fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
    /// The stop flag itself (e.g. for a signal handler: set it to stop).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }
    fn emit(&self, e: &ServeEvent<'_>) {
        if let Some(s) = &self.sink {
            s(e)
        }
    }
}

/// What a robot thread runs: the plant, or a bare echo (benchmarks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Server {
    /// The plant behind the protocol.
    Plant,
    /// Every command answered at once with [`bare_reply`], no plant (benchmarks).
    Bare,
}

/// The serve loop of one robot over an open plant transport, until `ctl`
/// says stop (or the transport reports a termination request).
pub fn serve_robot(
    t: &mut dyn PlantTransport,
    robot: &str,
    (clock, step_budget): (Clock, u64),
    server_kind: Server,
    ctl: &ServeControl,
) -> Result<(), TransportError> {
    let mut server = PlantServer::with_session(random_id());
    server.realtime = matches!(clock, Clock::Realtime { .. });
    server.set_step_budget(step_budget);
    t.serving(server.session());
    ctl.emit(&ServeEvent::Started { robot, session: server.session() });
    let mut now = Instant::now;
    let mut ticker = Ticker::new(clock, now());
    let mut halted = false;
    let mut on_event = |event: PeerEvent| {
        if event == PeerEvent::TerminationRequested {
            ctl.stop();
        }
        ctl.emit(&ServeEvent::Peer { robot, event: &event });
    };
    while !ctl.stopping() {
        let wait = ticker.until_next(now()).unwrap_or(IDLE).min(IDLE);
        if let Some(req) = t.recv(wait, &mut on_event)? {
            let reply = match (req, server_kind) {
                (Request::Command(cmd), Server::Plant) => server.handle(&cmd),
                (Request::Command(cmd), Server::Bare) => bare_reply(&cmd, server.session()),
                (Request::Bytes(b), kind) => match (Command::decode(&b), kind) {
                    (Ok(cmd), Server::Plant) => server.handle(&cmd),
                    (Ok(cmd), Server::Bare) => bare_reply(&cmd, server.session()),
                    (Err(_), _) => server.malformed(&b),
                },
            };
            t.reply(&reply)?;
        }
        if let Some(state) = ticker.tick(&mut now, &mut server) {
            match server.clock_fault() {
                Some(status) if !halted => {
                    halted = true;
                    ctl.emit(&ServeEvent::ClockHalted { robot, status, value: state.value });
                }
                None => halted = false,
                _ => {}
            }
            t.publish(&state)?;
        }
    }
    ctl.emit(&ServeEvent::Stopped {
        robot,
        replies: server.replies(),
        steps: server.steps(),
        overruns: server.overruns,
    });
    Ok(())
}

/// Serve every robot of `opts`, one thread each, until stopped (or a robot
/// fails: then the others are stopped too and the first error returned).
pub fn serve(opts: &ServeOptions, ctl: &ServeControl) -> Result<(), TransportError> {
    serve_with(opts, Server::Plant, ctl)
}

/// [`serve`] with a choice of server (benchmarks serve [`Server::Bare`]).
pub fn serve_with(opts: &ServeOptions, kind: Server, ctl: &ServeControl) -> Result<(), TransportError> {
    let side: Arc<dyn PlantSide> = Arc::from(opts.transport.plant_side()?);
    let mut handles = Vec::new();
    for name in opts.robot_names() {
        let (side, robot_ctl, clock) = (side.clone(), ctl.clone(), (opts.clock, opts.step_budget));
        let thread_name = name.clone();
        let h = std::thread::Builder::new().name(format!("plant-{name}")).spawn(move || {
            let r = side.run(&thread_name, &mut |t| serve_robot(t, &thread_name, clock, kind, &robot_ctl));
            if r.is_err() {
                robot_ctl.stop();
            }
            r
        });
        match h {
            Ok(h) => handles.push((name, h)),
            Err(source) => {
                ctl.stop();
                for (_, h) in handles {
                    let _ = h.join();
                }
                return Err(TransportError::Spawn { robot: name, source });
            }
        }
    }
    let mut first = Ok(());
    for (name, h) in handles {
        let r = h.join().unwrap_or(Err(TransportError::Panicked(name)));
        if first.is_ok() {
            first = r;
        }
    }
    first
}

/// Serve one fleet named `opts.robot` (its robots behind one fleet
/// command/reply pair) on `opts.transport`, until stopped. Lockstep only
/// (`opts.clock` and `opts.robots` are not used): the fleet is stepped by
/// its commands, in parallel on a pool of `threads` threads (0: one per
/// core) that this serve loop owns.
pub fn serve_fleet(
    opts: &ServeOptions,
    kind: Server,
    threads: usize,
    ctl: &ServeControl,
) -> Result<(), TransportError> {
    let fleet = opts.robot.as_str();
    let side = opts.transport.plant_side()?;
    let pool = spherebot_plant::pool(threads).map_err(|e| TransportError::Spawn {
        robot: fleet.to_string(),
        source: std::io::Error::other(e.to_string()),
    })?;
    let mut server = FleetServer::with_session(random_id()).on(pool.clone());
    server.step_budget = opts.step_budget;
    let mut bare = BareFleet { session: random_id() };
    let session = if kind == Server::Bare { bare.session } else { server.session() };
    // The loop runs on a thread of the pool: a fleet step then starts on the
    // thread that received its command, and only the pool's other threads
    // are woken for it (not every thread, with this one waiting on them).
    let r = pool.install(|| {
        side.run_fleet(fleet, &mut |t| {
            // Announced once the transport's services exist, as for a robot.
            ctl.emit(&ServeEvent::Started { robot: fleet, session });
            let mut on_event = |event: PeerEvent| {
                if event == PeerEvent::TerminationRequested {
                    ctl.stop();
                }
                ctl.emit(&ServeEvent::Peer { robot: fleet, event: &event });
            };
            let handler: &mut dyn FleetHandler = match kind {
                Server::Plant => &mut server,
                Server::Bare => &mut bare,
            };
            while !ctl.stopping() {
                t.serve_one(IDLE, &mut on_event, handler)?;
            }
            Ok(())
        })
    });
    ctl.emit(&ServeEvent::Stopped { robot: fleet, replies: server.replies, steps: server.steps, overruns: 0 });
    r
}
