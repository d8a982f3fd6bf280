//! Layer 4: the Zenoh transport. Per robot, a queryable `spherebot/<robot>/cmd`
//! (command bytes in, state bytes out), a liveliness token
//! `spherebot/<robot>/alive/plant` (controllers hold
//! `…/alive/controller/<id>`) with a second one that says where the plant
//! runs, `spherebot/<robot>/alive/plant/<zid>/<host>` (its session's Zenoh id
//! and host name; [`alive_robots`] reads both), and, with the realtime clock, state
//! publications on `spherebot/<robot>/state`. Queries are handed from
//! Zenoh's RX task to the robot's thread through a bounded queue
//! ([`crate::bounds::ZENOH_ROBOT_QUEUE`]): when it is full, the RX task
//! answers the query at once with `Busy` ([`crate::core::busy_reply`]), so
//! no query is dropped silently and the RX task never blocks (a blocked RX
//! task stalls the whole session, liveliness included). Liveliness changes
//! go through rings that drop the oldest. No physics and no logging on the
//! RX task. It only moves bytes.

use std::cell::Cell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use zenoh::handlers::{FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, Querier, Query, QueryTarget, Queryable, Reply};
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

use crate::bounds::{ZENOH_FLEET_QUEUE, ZENOH_LIVELINESS_DEPTH, ZENOH_ROBOT_QUEUE, ZENOH_STATE_DEPTH};
use crate::fleet::{Entries, FleetHandler};
use crate::msg::{Command, FleetCommand, FleetStateMsg, RobotInput, RobotStateMsg, StateMsg};
use crate::transport::{
    ControllerTransport, FleetBody, FleetControllerTransport, FleetPlantTransport, PeerEvent, PlantBody, PlantSide,
    PlantTransport, Request, TransportError,
};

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

fn zerr(op: impl Into<String>) -> impl FnOnce(zenoh::Error) -> TransportError {
    TransportError::bus("zenoh", op)
}

/// The session config: the file if given, else peer/client on the explicit
/// endpoint with multicast scouting off.
pub fn config(o: &ZenohOptions, plant: bool) -> Result<zenoh::Config, TransportError> {
    if let Some(f) = &o.config_file {
        return zenoh::Config::from_file(f).map_err(zerr(format!("read config file {}", f.display())));
    }
    let mut c = zenoh::Config::default();
    let ep = format!("[\"{}\"]", o.endpoint);
    let set = |c: &mut zenoh::Config, k: &str, v: &str| c.insert_json5(k, v).map_err(zerr(format!("config {k}")));
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, TX_DATA_QUEUE_KEY, &TX_DATA_BATCHES.to_string())?;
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
            set(&mut c, "connect/retry", RETRY)?;
        }
        (ZenohMode::Client, _) => {
            set(&mut c, "mode", "\"client\"")?;
            set(&mut c, "connect/endpoints", &ep)?;
            // A client whose router went (a restart, a link outage past the lease)
            // reconnects by itself; retry every 100 ms backing off to 1 s, not 1 s
            // to 4 s, so it is back within a second of the router (docs/fleets.md).
            set(&mut c, "connect/retry", RETRY)?;
        }
    }
    Ok(c)
}

/// Batches (of up to 64 KiB each) that the data-priority transmission
/// queue of a link holds: Zenoh's largest, against its default of 2. A
/// message longer than the queue is fragmented only as fast as the link's
/// transmission task frees batches, and its sender waits batch by batch (a
/// 1000-robot fleet reply is 336 KiB, six batches; docs/benchmarks.md has
/// what that cost). The batches are allocated when first needed.
pub const TX_DATA_BATCHES: usize = 16;

/// The Zenoh config key that [`TX_DATA_BATCHES`] is set under.
pub const TX_DATA_QUEUE_KEY: &str = "transport/link/tx/queue/size/data";

// A 1000-robot fleet reply fits the queue whole.
const _: () = assert!(
    spherebot_proto::msg::FLEET_STATE_SIZE + 1000 * spherebot_proto::msg::ROBOT_STATE_SIZE <= TX_DATA_BATCHES * 65_535
);

/// The reconnection period of controllers and client-mode plants (Zenoh's `connect/retry`).
const RETRY: &str = "{period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2}";

/// Key of a robot's command queryable.
pub fn cmd_key(robot: &str) -> String {
    format!("spherebot/{robot}/cmd")
}

/// Key of a robot's plant liveliness token (held while the robot is served).
pub fn plant_alive_key(robot: &str) -> String {
    format!("spherebot/{robot}/alive/plant")
}

/// Key of the token that says where a robot's plant runs: the plant's
/// session id (`zid`) and its host name, as chunks under [`plant_alive_key`].
pub fn plant_where_key(robot: &str, zid: &str, host: &str) -> String {
    format!("{}/{zid}/{host}", plant_alive_key(robot))
}

/// This machine's host name as one key-expression chunk: letters, digits,
/// `.`, `-` and `_` kept, anything else `_` (`unknown` if it cannot be read).
pub fn host_chunk() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default();
    let s: String = raw
        .trim()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') { c } else { '_' })
        .collect();
    if s.is_empty() {
        "unknown".into()
    } else {
        s
    }
}

/// A robot whose plant is alive on the bus, read from liveliness tokens.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct AliveRobot {
    /// Robot name.
    pub robot: String,
    /// The plant session's Zenoh id (from [`plant_where_key`]), if announced.
    pub zid: Option<String>,
    /// The plant's host name, if announced.
    pub host: Option<String>,
}

/// The robots alive on the bus that `session` reaches, across hosts and
/// routers: a liveliness query on `spherebot/<pattern>/alive/plant/**`
/// (`pattern` is a key-expression chunk such as `*` or `fleet-*`), collected
/// for at most `timeout`. Sorted by robot name; a robot whose plant runs in
/// two places is listed twice.
pub fn alive_robots(session: &Session, pattern: &str, timeout: Duration) -> Result<Vec<AliveRobot>, TransportError> {
    let key = format!("{}/**", plant_alive_key(pattern));
    let replies =
        session.liveliness().get(&key).timeout(timeout).wait().map_err(zerr(format!("liveliness get {key}")))?;
    let deadline = Instant::now() + timeout;
    let mut bare = std::collections::BTreeSet::new();
    let mut placed = std::collections::BTreeSet::new();
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match replies.recv_timeout(left) {
            Ok(Some(reply)) => {
                let Ok(sample) = reply.result() else { continue };
                let k = sample.key_expr().as_str();
                let Some(rest) = k.strip_prefix("spherebot/") else { continue };
                if let Some(robot) = rest.strip_suffix("/alive/plant") {
                    bare.insert(robot.to_string());
                } else {
                    let mut it = rest.rsplitn(3, '/');
                    let (Some(host), Some(zid), Some(head)) = (it.next(), it.next(), it.next()) else { continue };
                    if let Some(robot) = head.strip_suffix("/alive/plant") {
                        placed.insert(AliveRobot {
                            robot: robot.to_string(),
                            zid: Some(zid.to_string()),
                            host: Some(host.to_string()),
                        });
                    }
                }
            }
            // Timed out, or every reply is in (the channel closed).
            Ok(None) | Err(_) => break,
        }
    }
    // A plant that announces only the bare token (an older build) is listed without a place.
    let mut out: Vec<AliveRobot> = placed.into_iter().filter(|r| bare.contains(&r.robot)).collect();
    for robot in bare {
        if !out.iter().any(|r| r.robot == robot) {
            out.push(AliveRobot { robot, zid: None, host: None });
        }
    }
    out.sort();
    Ok(out)
}

/// The plant side of every robot of one serve call: one Zenoh session.
pub struct ZenohPlantSide {
    session: Session,
    zid: String,
    host: String,
}

impl ZenohPlantSide {
    /// Open the plant's session.
    pub fn new(o: &ZenohOptions) -> Result<Self, TransportError> {
        let session = zenoh::open(config(o, true)?).wait().map_err(zerr("open session"))?;
        let (zid, host) = (session.zid().to_string(), host_chunk());
        log::info!("zenoh plant session {zid} on host {host} ({:?}, endpoint {})", o.mode, o.endpoint);
        Ok(ZenohPlantSide { session, zid, host })
    }
}

impl PlantSide for ZenohPlantSide {
    fn run(&self, robot: &str, body: PlantBody<'_>) -> Result<(), TransportError> {
        let session = &self.session;
        let queue = BoundedQueries::declare(session, cmd_key(robot), ZENOH_ROBOT_QUEUE, |bytes, session| {
            crate::core::busy_reply(bytes, session, ZENOH_ROBOT_QUEUE).encode().to_vec()
        })?;
        // Publications are the realtime clock's (and observers' copies): a slow
        // subscriber must not stall the plant, so congestion drops them; lockstep
        // replies travel as query replies, which are not dropped.
        let publisher = session
            .declare_publisher(format!("spherebot/{robot}/state"))
            .congestion_control(CongestionControl::Drop)
            .express(true)
            .wait()
            .map_err(zerr("declare publisher"))?;
        let controllers = controllers(session, robot)?;
        // Where the plant runs first, then the token controllers wait for: a
        // controller that sees the plant alive can also see where.
        let _where = token(session, plant_where_key(robot, &self.zid, &self.host))?;
        let _token = token(session, plant_alive_key(robot))?;
        let mut t = ZenohPlant { queue, publisher, controllers, pending: None };
        body(&mut t)
    }

    fn run_fleet(&self, fleet: &str, body: FleetBody<'_>) -> Result<(), TransportError> {
        self.run_fleet_impl(fleet, body)
    }
}

/// A queryable whose queries wait in a bounded queue for the plant's
/// thread. The queue is filled on Zenoh's RX task, which must never block:
/// a query that finds it full is answered there and then with `busy(bytes,
/// session)` (the plant's session, once [`BoundedQueries::session`] is set),
/// never dropped silently. A query is small (its payload and a handle), and
/// the queue's slots are allocated once: a flood costs at most `capacity`
/// queries of memory.
struct BoundedQueries {
    _queryable: Queryable<()>,
    rx: Receiver<Query>,
    session: Arc<AtomicU64>,
}

impl BoundedQueries {
    fn declare(
        session: &Session,
        key: String,
        capacity: usize,
        busy: impl Fn(&[u8], u64) -> Vec<u8> + Send + Sync + 'static,
    ) -> Result<Self, TransportError> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Query>(capacity);
        let id = Arc::new(AtomicU64::new(0));
        let sid = id.clone();
        let queryable = session
            .declare_queryable(key)
            .callback(move |query| match tx.try_send(query) {
                Ok(()) => {}
                Err(TrySendError::Full(query)) => {
                    let bytes = query.payload().map(|p| p.to_bytes()).unwrap_or_default();
                    let reply = busy(&bytes, sid.load(Ordering::Relaxed));
                    // An error here is the querier's link going: nothing to answer.
                    let _ = query.reply(query.key_expr().clone(), reply).wait();
                }
                // The plant's thread has ended (the queryable goes with it): the query ends unanswered.
                Err(TrySendError::Disconnected(_)) => {}
            })
            .wait()
            .map_err(zerr("declare queryable"))?;
        Ok(BoundedQueries { _queryable: queryable, rx, session: id })
    }

    /// The next query, waiting at most `timeout`.
    fn recv_timeout(&self, timeout: Duration) -> Option<Query> {
        // Disconnected cannot be: the queryable's callback holds the sender.
        self.rx.recv_timeout(timeout).ok()
    }

    /// The session id Busy replies carry.
    fn session(&self, session: u64) {
        self.session.store(session, Ordering::Relaxed);
    }
}

/// The liveliness subscriber to the controllers of robot or fleet `name`
/// (a ring of [`ZENOH_LIVELINESS_DEPTH`]: the oldest change is dropped, the RX task never waits).
fn controllers(session: &Session, name: &str) -> Result<Subscriber<RingChannelHandler<Sample>>, TransportError> {
    let key = format!("spherebot/{name}/alive/controller/*");
    session
        .liveliness()
        .declare_subscriber(key)
        .with(RingChannel::new(ZENOH_LIVELINESS_DEPTH))
        .wait()
        .map_err(zerr("declare liveliness subscriber"))
}

/// A liveliness token on `key`.
fn token(session: &Session, key: String) -> Result<LivelinessToken, TransportError> {
    session.liveliness().declare_token(key).wait().map_err(zerr("declare liveliness token"))
}

/// The controllers that came or left since the last call, as peer events.
fn peer_events(controllers: &Subscriber<RingChannelHandler<Sample>>, events: &mut dyn FnMut(PeerEvent)) {
    while let Ok(Some(s)) = controllers.try_recv() {
        let who = Some(s.key_expr().to_string());
        events(if s.kind() == SampleKind::Put {
            PeerEvent::Connected { count: 1, who }
        } else {
            PeerEvent::Left { count: 1, who }
        });
    }
}

struct ZenohPlant {
    queue: BoundedQueries,
    publisher: Publisher<'static>,
    controllers: Subscriber<RingChannelHandler<Sample>>,
    pending: Option<Query>,
}

impl PlantTransport for ZenohPlant {
    fn recv(
        &mut self,
        timeout: Duration,
        events: &mut dyn FnMut(PeerEvent),
    ) -> Result<Option<Request>, TransportError> {
        peer_events(&self.controllers, events);
        let Some(query) = self.queue.recv_timeout(timeout) else {
            return Ok(None);
        };
        let bytes = query.payload().map(|p| p.to_bytes().to_vec()).unwrap_or_default();
        self.pending = Some(query);
        Ok(Some(Request::Bytes(bytes)))
    }

    fn reply(&mut self, state: &StateMsg) -> Result<(), TransportError> {
        // The query is dropped right after its reply: that ends it for the querier.
        if let Some(query) = self.pending.take() {
            query.reply(query.key_expr().clone(), state.encode().to_vec()).wait().map_err(zerr("reply"))?;
        }
        Ok(())
    }

    fn publish(&mut self, state: &StateMsg) -> Result<(), TransportError> {
        self.publisher.put(state.encode().to_vec()).wait().map_err(zerr("publish"))
    }

    fn serving(&mut self, session: u64) {
        self.queue.session(session);
    }
}

/// What the controller sides of robots and fleets hold: the session, the
/// querier of the plant's command key, the replies of the query in flight,
/// the plant's liveliness and this controller's token.
struct Querying {
    _session: Session,
    querier: Querier<'static>,
    pending: Option<FifoChannelHandler<Reply>>,
    plant_alive: Subscriber<RingChannelHandler<Sample>>,
    gone: Cell<bool>,
    _token: LivelinessToken,
}

/// Wait (until `timeout` after `start`) for the liveliness token `key` of
/// `what` (`plant`, `fleet plant`) `name`; past half a second, a log line
/// names `endpoint` if given. Returns the subscriber, which goes on
/// watching the token.
fn wait_for_plant(
    session: &Session,
    key: String,
    what: &str,
    name: &str,
    endpoint: Option<&str>,
    start: Instant,
    timeout: Duration,
) -> Result<Subscriber<RingChannelHandler<Sample>>, TransportError> {
    let plant_alive = session
        .liveliness()
        .declare_subscriber(key)
        .history(true)
        .with(RingChannel::new(ZENOH_LIVELINESS_DEPTH))
        .wait()
        .map_err(zerr("declare liveliness subscriber"))?;
    let mut tell = endpoint;
    loop {
        let left = timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            return Err(TransportError::NoPlant { robot: name.into(), secs: timeout.as_secs_f64() });
        }
        if let Some(endpoint) = tell.filter(|_| start.elapsed() > Duration::from_millis(500)) {
            log::info!("waiting for plant `{name}` on {endpoint} (up to {:.0} s)…", timeout.as_secs_f64());
            tell = None;
        }
        match plant_alive.recv_timeout(left.min(Duration::from_millis(500))) {
            Ok(Some(s)) if s.kind() == SampleKind::Put => return Ok(plant_alive),
            Ok(_) => {}
            Err(e) => return Err(zerr(format!("wait for the {what}'s liveliness token"))(e)),
        }
    }
}

impl Querying {
    /// Declare the querier of `key` and the token of controller `client` of `name`.
    fn new(
        session: Session,
        plant_alive: Subscriber<RingChannelHandler<Sample>>,
        key: String,
        name: &str,
        client: u64,
        timeout: Duration,
    ) -> Result<Self, TransportError> {
        let querier = session
            .declare_querier(key)
            .consolidation(ConsolidationMode::None)
            .target(QueryTarget::BestMatching)
            // A command that meets a full queue (here, or in a router whose
            // link to a silent plant host backs up) is dropped, not waited
            // for: waiting would stall every other robot's traffic on the
            // same link. The lockstep re-send covers a dropped command (same
            // seq; a duplicate is answered from the plant's stored reply).
            .congestion_control(CongestionControl::Drop)
            .timeout(timeout)
            .wait()
            .map_err(zerr("declare querier"))?;
        let token = token(&session, format!("spherebot/{name}/alive/controller/{client:016x}"))?;
        Ok(Querying { _session: session, querier, pending: None, plant_alive, gone: Cell::new(false), _token: token })
    }

    /// Send a query with `payload`; its replies are the pending ones.
    fn query(&mut self, payload: Vec<u8>) -> Result<(), TransportError> {
        self.pending = Some(self.querier.get().payload(payload).wait().map_err(zerr("query"))?);
        Ok(())
    }

    /// The reply to the pending query, through `decode`, waiting at most
    /// `timeout` (`None`: none came, or no query is pending).
    fn reply<T>(
        &mut self,
        timeout: Duration,
        decode: impl FnOnce(&[u8]) -> Result<T, TransportError>,
    ) -> Result<Option<T>, TransportError> {
        let Some(rx) = &self.pending else {
            return Ok(None);
        };
        match rx.recv_timeout(timeout) {
            Ok(Some(reply)) => match reply.result() {
                Ok(sample) => {
                    let s = decode(&sample.payload().to_bytes())?;
                    self.pending = None;
                    Ok(Some(s))
                }
                Err(e) => Err(TransportError::Bus {
                    transport: "zenoh",
                    op: "query".into(),
                    source: format!("error reply: {}", e.payload().try_to_string().unwrap_or_default()).into(),
                }),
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

    /// Has the plant's liveliness token gone?
    fn plant_gone(&self) -> bool {
        while let Ok(Some(s)) = self.plant_alive.try_recv() {
            self.gone.set(s.kind() == SampleKind::Delete);
        }
        self.gone.get()
    }
}

/// The controller side of one robot over Zenoh.
pub struct ZenohController {
    q: Querying,
    /// State publications (the realtime clock's, or observers' copies), in a
    /// ring that drops the oldest: a controller busy with its own commands
    /// must never back up Zenoh's receive task (which would stall the
    /// replies it waits for).
    periodic: Subscriber<RingChannelHandler<Sample>>,
}

impl ZenohController {
    /// Open a session, wait (at most `timeout`) for the plant's liveliness
    /// token, declare this controller's token (`client` = its id) and the querier.
    pub fn connect(o: &ZenohOptions, robot: &str, client: u64, timeout: Duration) -> Result<Self, TransportError> {
        let session = Self::open(o, timeout)?;
        Self::with_session(session, &o.endpoint, robot, client, timeout)
    }

    /// Open a controller-side session (client mode: retried while the router is not up, bounded).
    pub fn open(o: &ZenohOptions, timeout: Duration) -> Result<Session, TransportError> {
        let start = Instant::now();
        let cfg = config(o, false)?;
        // A client-mode session fails at once while the router is not up: retry, bounded.
        loop {
            match zenoh::open(cfg.clone()).wait() {
                Ok(s) => return Ok(s),
                Err(_) if start.elapsed() < timeout => std::thread::sleep(Duration::from_millis(100)),
                Err(e) => return Err(zerr("open session")(e)),
            }
        }
    }

    /// Over an open session (many robots' clients may share one session).
    pub fn with_session(
        session: Session,
        endpoint: &str,
        robot: &str,
        client: u64,
        timeout: Duration,
    ) -> Result<Self, TransportError> {
        let start = Instant::now();
        let plant_alive =
            wait_for_plant(&session, plant_alive_key(robot), "plant", robot, Some(endpoint), start, timeout)?;
        let periodic = session
            .declare_subscriber(format!("spherebot/{robot}/state"))
            .with(RingChannel::new(ZENOH_STATE_DEPTH))
            .wait()
            .map_err(zerr("declare subscriber"))?;
        let q = Querying::new(session, plant_alive, cmd_key(robot), robot, client, timeout)?;
        Ok(ZenohController { q, periodic })
    }
}

impl ControllerTransport for ZenohController {
    fn send(&mut self, cmd: &Command) -> Result<(), TransportError> {
        self.q.query(cmd.encode().to_vec())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<StateMsg>, TransportError> {
        let decode = |b: &[u8]| {
            StateMsg::decode(b).map_err(|source| TransportError::Decode { transport: "zenoh", what: "state", source })
        };
        if self.q.pending.is_none() {
            return match self.periodic.recv_timeout(timeout) {
                Ok(Some(s)) => Ok(decode(&s.payload().to_bytes()).ok()),
                _ => Ok(None),
            };
        }
        self.q.reply(timeout, decode)
    }

    fn plant_gone(&self) -> bool {
        self.q.plant_gone()
    }
}

// ---------------------------------------------------------------------------
// Fleets: one query per fleet step (header + N entries each way).
// ---------------------------------------------------------------------------

/// Key of a fleet's command queryable.
pub fn fleet_key(fleet: &str) -> String {
    format!("spherebot/{fleet}/fleet")
}

/// Key of a fleet plant's liveliness token.
pub fn fleet_alive_key(fleet: &str) -> String {
    format!("spherebot/{fleet}/alive/fleet")
}

impl ZenohPlantSide {
    fn run_fleet_impl(&self, fleet: &str, body: FleetBody<'_>) -> Result<(), TransportError> {
        let session = &self.session;
        let queue = BoundedQueries::declare(session, fleet_key(fleet), ZENOH_FLEET_QUEUE, |bytes, session| {
            let mut out = Vec::new();
            crate::fleet::busy_reply(bytes, session, ZENOH_FLEET_QUEUE)
                .encode_into(&|_| RobotStateMsg::default(), &mut out);
            out
        })?;
        let controllers = controllers(session, fleet)?;
        let _token = token(session, fleet_alive_key(fleet))?;
        let mut t = ZenohFleetPlant { queue, controllers };
        body(&mut t)
    }
}

struct ZenohFleetPlant {
    queue: BoundedQueries,
    controllers: Subscriber<RingChannelHandler<Sample>>,
}

impl FleetPlantTransport for ZenohFleetPlant {
    fn serve_one(
        &mut self,
        timeout: Duration,
        events: &mut dyn FnMut(PeerEvent),
        handler: &mut dyn FleetHandler,
    ) -> Result<bool, TransportError> {
        peer_events(&self.controllers, events);
        self.queue.session(handler.session());
        let Some(query) = self.queue.recv_timeout(timeout) else {
            return Ok(false);
        };
        let bytes = query.payload().map(|p| p.to_bytes()).unwrap_or_default();
        let header = match FleetCommand::decode(&bytes) {
            Ok((cmd, entries)) => handler.handle(&cmd, Entries::Bytes(entries)),
            Err(_) => handler.malformed(&bytes),
        };
        let mut out = Vec::new();
        header.encode_into(&|i| handler.entry(i), &mut out);
        // The query is dropped right after its reply: that ends it for the querier.
        query.reply(query.key_expr().clone(), out).wait().map_err(zerr("reply"))?;
        Ok(true)
    }
}

/// The controller side of one fleet over Zenoh.
pub struct ZenohFleetController {
    q: Querying,
    buf: Vec<u8>,
}

impl ZenohFleetController {
    /// Open a session, wait (at most `timeout`) for the fleet plant's
    /// liveliness token, declare this controller's token and the querier.
    pub fn connect(o: &ZenohOptions, fleet: &str, client: u64, timeout: Duration) -> Result<Self, TransportError> {
        let start = Instant::now();
        let session = ZenohController::open(o, timeout)?;
        let plant_alive = wait_for_plant(&session, fleet_alive_key(fleet), "fleet plant", fleet, None, start, timeout)?;
        let q = Querying::new(session, plant_alive, fleet_key(fleet), fleet, client, timeout)?;
        Ok(ZenohFleetController { q, buf: Vec::new() })
    }
}

impl FleetControllerTransport for ZenohFleetController {
    fn send(&mut self, cmd: &FleetCommand, entries: &[RobotInput]) -> Result<(), TransportError> {
        cmd.encode_into(entries, &mut self.buf);
        self.q.query(self.buf.clone())
    }

    fn recv(
        &mut self,
        timeout: Duration,
        entries: &mut Vec<RobotStateMsg>,
    ) -> Result<Option<FleetStateMsg>, TransportError> {
        if self.q.pending.is_none() {
            std::thread::sleep(timeout);
            return Ok(None);
        }
        self.q.reply(timeout, |b| {
            FleetStateMsg::decode_into(b, entries).map_err(|source| TransportError::FleetDecode {
                transport: "zenoh",
                what: "state",
                source,
            })
        })
    }

    fn plant_gone(&self) -> bool {
        self.q.plant_gone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Client-mode sessions (plants and controllers) and peer controllers
    /// reconnect every 100 ms … 1 s; a plant peer only listens.
    #[test]
    fn sessions_reconnect_quickly() {
        for (mode, plant) in [(ZenohMode::Client, true), (ZenohMode::Client, false), (ZenohMode::Peer, false)] {
            let c = config(&ZenohOptions { mode, ..Default::default() }, plant).expect("config");
            let r: String = c.get_json("connect/retry").expect("retry").split_whitespace().collect();
            assert!(
                r.contains("\"period_init_ms\":100") && r.contains("\"period_max_ms\":1000"),
                "{mode:?} {plant}: {r}"
            );
        }
    }

    /// Every session's data queue holds a 1000-robot fleet reply whole, and
    /// docs/protocol.md's session settings say so.
    #[test]
    fn a_fleet_reply_fits_the_transmission_queue() {
        for mode in [ZenohMode::Peer, ZenohMode::Client] {
            for plant in [true, false] {
                let c = config(&ZenohOptions { mode, ..Default::default() }, plant).expect("config");
                let q = c.get_json(TX_DATA_QUEUE_KEY).expect("queue size");
                assert_eq!(q, TX_DATA_BATCHES.to_string(), "{mode:?} {plant}");
            }
        }
        let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md")).expect("docs");
        let row = format!("`{TX_DATA_QUEUE_KEY}` {TX_DATA_BATCHES} ");
        assert!(doc.contains(&row), "docs/protocol.md does not say {row}");
    }
}
