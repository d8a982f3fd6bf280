//! Zenoh transport: per robot, a queryable `spherebot/<robot>/cmd` (command
//! bytes in, state bytes out), a liveliness token `spherebot/<robot>/alive/plant`
//! (controllers hold `…/alive/controller/<id>`), and, with the realtime clock,
//! state publications on `spherebot/<robot>/state`. Queries are handed from
//! Zenoh's RX task to the robot's thread through FIFO channels: no physics on
//! the RX task.

use std::cell::Cell;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use zenoh::handlers::{FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, Querier, QueryTarget, Reply};
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

use crate::client::{ClientError, Exchange};
use crate::core::PlantServer;
use crate::msg::{Command, StateMsg};
use crate::serve::{Clock, ServeControl, Ticker};

type E = Box<dyn std::error::Error + Send + Sync>;

/// Zenoh session mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZenohMode {
    /// Peer: the plant listens on the endpoint, controllers connect to it.
    Peer,
    /// Client: both sides connect to a router at the endpoint.
    Client,
}

/// How to open a Zenoh session.
#[derive(Debug, Clone, PartialEq)]
pub struct ZenohOptions {
    /// The endpoint: the plant's listen endpoint (peer) or the router's (client).
    pub endpoint: String,
    /// Peer or client.
    pub mode: ZenohMode,
    /// A Zenoh config file used as it is instead of the settings above.
    pub config_file: Option<PathBuf>,
}

impl Default for ZenohOptions {
    fn default() -> Self {
        ZenohOptions { endpoint: "tcp/127.0.0.1:7447".into(), mode: ZenohMode::Peer, config_file: None }
    }
}

fn zerr(what: &str) -> impl FnOnce(zenoh::Error) -> E + '_ {
    move |e| format!("zenoh: {what}: {e}").into()
}

/// The session config: the file if given, else peer/client on the explicit
/// endpoint with multicast scouting off.
pub fn config(o: &ZenohOptions, plant: bool) -> Result<zenoh::Config, E> {
    if let Some(f) = &o.config_file {
        return zenoh::Config::from_file(f).map_err(zerr("config file"));
    }
    let mut c = zenoh::Config::default();
    let ep = format!("[\"{}\"]", o.endpoint);
    let set = |c: &mut zenoh::Config, k: &str, v: &str| c.insert_json5(k, v).map_err(zerr("config"));
    set(&mut c, "scouting/multicast/enabled", "false")?;
    match (o.mode, plant) {
        (ZenohMode::Peer, true) => {
            set(&mut c, "mode", "\"peer\"")?;
            set(&mut c, "listen/endpoints", &ep)?;
        }
        (ZenohMode::Peer, false) => {
            set(&mut c, "mode", "\"peer\"")?;
            set(&mut c, "listen/endpoints", "[]")?;
            set(&mut c, "connect/endpoints", &ep)?;
            // Reconnect quickly to a restarted plant (defaults: 1 s, backing off to 4 s).
            set(&mut c, "connect/retry", "{period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2}")?;
        }
        (ZenohMode::Client, _) => {
            set(&mut c, "mode", "\"client\"")?;
            set(&mut c, "connect/endpoints", &ep)?;
        }
    }
    Ok(c)
}

/// Key of a robot's command queryable.
pub fn cmd_key(robot: &str) -> String {
    format!("spherebot/{robot}/cmd")
}

/// Serve robots over one Zenoh session, one thread per robot.
pub fn serve(o: &ZenohOptions, names: &[String], clock: Clock, ctl: &ServeControl) -> Result<(), E> {
    let session = zenoh::open(config(o, true)?).wait().map_err(zerr("open"))?;
    ctl.log("zenoh", &format!("plant session {} ({:?}, endpoint {})", session.zid(), o.mode, o.endpoint));
    let handles: Vec<_> = names
        .iter()
        .cloned()
        .map(|name| {
            let (session, ctl) = (session.clone(), ctl.clone());
            std::thread::Builder::new()
                .name(format!("plant-{name}"))
                .spawn(move || {
                    let r = serve_robot(&session, &name, clock, &ctl);
                    if let Err(e) = &r {
                        eprintln!("[{name}] {e}");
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

/// Benchmarks: serve one robot name with bare replies (no plant), same loop and messages.
pub fn serve_bare(o: &ZenohOptions, robot: &str, ctl: &ServeControl) -> Result<(), E> {
    let session = zenoh::open(config(o, true)?).wait().map_err(zerr("open"))?;
    serve_impl(&session, robot, Clock::Lockstep, ctl, true)
}

fn serve_robot(session: &Session, robot: &str, clock: Clock, ctl: &ServeControl) -> Result<(), E> {
    serve_impl(session, robot, clock, ctl, false)
}

fn serve_impl(session: &Session, robot: &str, clock: Clock, ctl: &ServeControl, bare: bool) -> Result<(), E> {
    let queryable = session.declare_queryable(cmd_key(robot)).wait().map_err(zerr("queryable"))?;
    // Publications are the realtime clock's (and observers' copies): a slow
    // subscriber must not stall the plant, so congestion drops them; lockstep
    // replies travel as query replies, which are not dropped.
    let publisher = session
        .declare_publisher(format!("spherebot/{robot}/state"))
        .congestion_control(CongestionControl::Drop)
        .express(true)
        .wait()
        .map_err(zerr("publisher"))?;
    let log_ctl = ctl.clone();
    let log_robot = robot.to_string();
    let _controllers = session
        .liveliness()
        .declare_subscriber(format!("spherebot/{robot}/alive/controller/*"))
        .callback(move |s: Sample| {
            let what = if s.kind() == SampleKind::Put { "connected" } else { "left" };
            log_ctl.log(&log_robot, &format!("controller {} {what}", s.key_expr()));
        })
        .wait()
        .map_err(zerr("liveliness subscriber"))?;
    let _token = session
        .liveliness()
        .declare_token(format!("spherebot/{robot}/alive/plant"))
        .wait()
        .map_err(zerr("liveliness token"))?;
    let mut server = PlantServer::new();
    server.realtime = matches!(clock, Clock::Realtime { .. });
    ctl.started(robot, server.session());
    let mut ticker = Ticker::new(clock);
    while !ctl.stopping() {
        let wait = ticker.until_next().unwrap_or(Duration::from_millis(250)).min(Duration::from_millis(250));
        let q = queryable.recv_timeout(wait).map_err(zerr("queryable recv"))?;
        if let Some(query) = q {
            let reply = match query.payload() {
                Some(p) => {
                    let bytes = p.to_bytes();
                    match Command::decode(&bytes) {
                        Ok(cmd) if bare => crate::core::bare_reply(&cmd, server.session()),
                        Ok(cmd) => server.handle(&cmd),
                        Err(_) => server.malformed(&bytes),
                    }
                }
                None => server.malformed(&[]),
            };
            query.reply(query.key_expr().clone(), reply.encode().to_vec()).wait().map_err(zerr("reply"))?;
            drop(query);
        }
        if let Some(state) = ticker.tick(&mut server) {
            publisher.put(state.encode().to_vec()).wait().map_err(zerr("publish"))?;
        }
    }
    ctl.finished(robot, &server);
    Ok(())
}

/// The controller side of one robot over Zenoh.
pub struct ZenohExchange {
    _session: Session,
    querier: Querier<'static>,
    pending: Option<FifoChannelHandler<Reply>>,
    plant_alive: Subscriber<FifoChannelHandler<Sample>>,
    /// State publications (the realtime clock's, or observers' copies), in a
    /// ring that drops the oldest: a controller busy with its own commands
    /// must never back up Zenoh's receive task (which would stall the
    /// replies it waits for).
    periodic: Subscriber<RingChannelHandler<Sample>>,
    gone: Cell<bool>,
    _token: LivelinessToken,
}

impl ZenohExchange {
    /// Open a session, wait (at most `timeout`) for the plant's liveliness
    /// token, declare this controller's token and the querier.
    pub fn connect(o: &ZenohOptions, robot: &str, timeout: Duration) -> Result<Self, ClientError> {
        let session = Self::open(o, timeout)?;
        Self::with_session(session, &o.endpoint, robot, timeout)
    }

    /// Open a controller-side session (client mode: retried while the router is not up, bounded).
    pub fn open(o: &ZenohOptions, timeout: Duration) -> Result<Session, ClientError> {
        let start = Instant::now();
        let cfg = config(o, false).map_err(|e| ClientError::Transport(e.to_string()))?;
        // A client-mode session fails at once while the router is not up: retry, bounded.
        let session = loop {
            match zenoh::open(cfg.clone()).wait() {
                Ok(s) => break s,
                Err(e) if start.elapsed() < timeout => {
                    let _ = e;
                    std::thread::sleep(Duration::from_millis(100));
                }
                Err(e) => return Err(ClientError::Transport(format!("zenoh open: {e}"))),
            }
        };
        Ok(session)
    }

    /// Over an open session (many robots' clients may share one session).
    pub fn with_session(session: Session, endpoint: &str, robot: &str, timeout: Duration) -> Result<Self, ClientError> {
        let t = |e: E| ClientError::Transport(e.to_string());
        let start = Instant::now();
        let plant_alive = session
            .liveliness()
            .declare_subscriber(format!("spherebot/{robot}/alive/plant"))
            .history(true)
            .wait()
            .map_err(|e| t(zerr("liveliness")(e)))?;
        let mut told = false;
        loop {
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Err(ClientError::Timeout { robot: robot.into(), secs: timeout.as_secs_f64() });
            }
            if !told && start.elapsed() > Duration::from_millis(500) {
                eprintln!("waiting for plant `{robot}` on {endpoint} (up to {:.0} s)…", timeout.as_secs_f64());
                told = true;
            }
            match plant_alive.recv_timeout(left.min(Duration::from_millis(500))) {
                Ok(Some(s)) if s.kind() == SampleKind::Put => break,
                Ok(_) => {}
                Err(e) => return Err(ClientError::Transport(format!("zenoh: {e}"))),
            }
        }
        let periodic = session
            .declare_subscriber(format!("spherebot/{robot}/state"))
            .with(RingChannel::new(64))
            .wait()
            .map_err(|e| t(zerr("subscriber")(e)))?;
        let querier = session
            .declare_querier(cmd_key(robot))
            .consolidation(ConsolidationMode::None)
            .target(QueryTarget::BestMatching)
            .timeout(timeout)
            .wait()
            .map_err(|e| t(zerr("querier")(e)))?;
        let token = session
            .liveliness()
            .declare_token(format!("spherebot/{robot}/alive/controller/{:016x}", crate::core::random_id()))
            .wait()
            .map_err(|e| t(zerr("token")(e)))?;
        Ok(ZenohExchange {
            _session: session,
            querier,
            pending: None,
            plant_alive,
            periodic,
            gone: Cell::new(false),
            _token: token,
        })
    }
}

impl Exchange for ZenohExchange {
    fn send_command(&mut self, cmd: &Command) -> Result<(), ClientError> {
        let rx = self
            .querier
            .get()
            .payload(cmd.encode().to_vec())
            .wait()
            .map_err(|e| ClientError::Transport(format!("zenoh get: {e}")))?;
        self.pending = Some(rx);
        Ok(())
    }

    fn recv_state(&mut self, timeout: Duration) -> Result<Option<StateMsg>, ClientError> {
        let Some(rx) = &self.pending else {
            return match self.periodic.recv_timeout(timeout) {
                Ok(Some(s)) => Ok(StateMsg::decode(&s.payload().to_bytes()).ok()),
                _ => Ok(None),
            };
        };
        match rx.recv_timeout(timeout) {
            Ok(Some(reply)) => match reply.result() {
                Ok(sample) => match StateMsg::decode(&sample.payload().to_bytes()) {
                    Ok(s) => {
                        self.pending = None;
                        Ok(Some(s))
                    }
                    Err(e) => Err(ClientError::Transport(format!("undecodable reply: {e}"))),
                },
                Err(e) => Err(ClientError::Transport(format!("zenoh reply error: {e:?}"))),
            },
            Ok(None) => Ok(None),
            Err(_) => {
                // The query ended without a reply (no queryable matched yet): wait, let the client re-send.
                self.pending = None;
                std::thread::sleep(timeout.min(Duration::from_millis(20)));
                Ok(None)
            }
        }
    }

    fn plant_gone(&self) -> bool {
        while let Ok(Some(s)) = self.plant_alive.try_recv() {
            self.gone.set(s.kind() == SampleKind::Delete);
        }
        self.gone.get()
    }
}
