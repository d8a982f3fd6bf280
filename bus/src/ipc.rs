//! Layer 4: the iceoryx2 transport. Per robot, pub/sub + event services in
//! both directions (`spherebot/<robot>/command`, `…/command/event`,
//! `…/state`, `…/state/event`). Zero-copy loans; the plant waits in a WaitSet
//! on the command event (an idle plant uses no CPU) or, with `spin`, polls.
//! It only moves messages: the protocol is the server's (spherebot-proto),
//! the loop the serve module's.
//!
//! **Bounded, and no command lost.** Each pub/sub service buffers a fixed
//! number of samples per publisher–subscriber connection
//! ([`crate::bounds`]). The state services are streams: safe overflow on,
//! a full buffer drops its oldest sample (KEEP_LAST). The command services
//! are request queues and have **no** safe overflow: iceoryx2's safe
//! overflow would replace a controller's oldest waiting command with its
//! newest, without a word, and a controller waits for the reply to each.
//! Instead the controllers' publishers discard a sample that does not fit
//! (`BackpressureStrategy::DiscardData`, never block), `send` then counts 0
//! recipients, and the controller learns it at once as
//! [`TransportError::Busy`]: nothing was delivered, nothing was done (the
//! client re-sends the same `seq` every `resend`). Why not a Busy reply from
//! the plant, as over Zenoh: the plant's one thread is the one that is busy
//! (that is why the buffer is full), and a second thread draining the buffer
//! to answer Busy would be one more queue to bound; the sender's own `send`
//! already knows, with no extra message.

use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::{NodeView, NodeWaitFailure};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::waitset::{WaitSet, WaitSetRunResult};

use crate::bounds::{IOX_COMMAND_BUFFER, IOX_FLEET_BUFFER, IOX_STATE_BUFFER};
use crate::fleet::{Entries, FleetHandler};
use crate::msg::{
    Command, FleetCommand, FleetStateMsg, RobotInput, RobotStateMsg, StateMsg, WireMessage, STATE_FLAG_PERIODIC,
};
use crate::transport::{
    ControllerTransport, FleetBody, FleetControllerTransport, FleetPlantTransport, PeerEvent, PlantBody, PlantSide,
    PlantTransport, Request, TransportError,
};

/// A message as iceoryx2 carries it: the same bytes ([`WireMessage`] is a
/// plain `#[repr(C)]` value), under the type name the bindings declare.
#[derive(Debug, Clone, Copy, Default)]
#[repr(transparent)]
struct Shm<T>(T);

// SAFETY: `Shm<T>` is `repr(transparent)` over a `WireMessage`: a `repr(C)`
// struct of integers, floats and arrays of them with explicit padding, no
// pointers or references, the same layout in every process and in the C and
// Python bindings, which declare the same type name.
#[allow(unsafe_code)]
unsafe impl<T: WireMessage> ZeroCopySend for Shm<T> {
    unsafe fn type_name() -> &'static str {
        T::TYPE_NAME
    }
}

#[allow(unsafe_code)]
impl<T> Shm<T> {
    /// The messages of a received slice payload, without a copy.
    fn unwrap_slice(s: &[Shm<T>]) -> &[T] {
        // SAFETY: `Shm<T>` is `repr(transparent)` over `T`, so a slice of one
        // is a slice of the other with the same length and lifetime.
        unsafe { core::slice::from_raw_parts(s.as_ptr().cast::<T>(), s.len()) }
    }

    /// Messages to send as a slice payload, without a copy.
    fn wrap_slice(s: &[T]) -> &[Shm<T>] {
        // SAFETY: as in `unwrap_slice`, the other way round.
        unsafe { core::slice::from_raw_parts(s.as_ptr().cast::<Shm<T>>(), s.len()) }
    }
}

/// Event id: a command (or a state) is waiting.
const EV_DATA: usize = 1;
/// Event id: a notifier was created (a peer connected).
const EV_CREATED: usize = 2;
/// Event id: a notifier was dropped (a peer left cleanly).
const EV_DROPPED: usize = 3;
/// Event id: a notifier's node died (a peer was killed), seen after dead-node cleanup.
const EV_DEAD: usize = 4;
/// How often a plant sweeps for dead nodes (and, spinning, checks for termination).
const HOUSEKEEPING: Duration = Duration::from_millis(250);

fn err<E: Into<crate::transport::BoxError>>(op: impl Into<String>) -> impl FnOnce(E) -> TransportError {
    TransportError::bus("iceoryx2", op)
}

/// The iceoryx2 service names of one robot.
pub fn service_names(robot: &str) -> [String; 4] {
    [
        format!("spherebot/{robot}/command"),
        format!("spherebot/{robot}/command/event"),
        format!("spherebot/{robot}/state"),
        format!("spherebot/{robot}/state/event"),
    ]
}

/// A pub/sub service of single `T` messages.
type Single<T> = PubSubFactory<ipc::Service, Shm<T>, ()>;
/// A pub/sub service of a header `H` with a slice of `T`.
type Sliced<H, T> = PubSubFactory<ipc::Service, [Shm<T>], Shm<H>>;

/// Ports of one side. The service factories are held for the ports' life:
/// each side keeps all four services alive (a spinning plant has no command
/// listener, yet peers open `…/command/event`).
struct Ports<Tx: WireMessage, Rx: WireMessage> {
    publisher: Publisher<ipc::Service, Shm<Tx>, ()>,
    notifier: Notifier<ipc::Service>,
    subscriber: Subscriber<ipc::Service, Shm<Rx>, ()>,
    listener: Option<Listener<ipc::Service>>,
    services: (Single<Tx>, Single<Rx>),
    _events: (EventFactory<ipc::Service>, EventFactory<ipc::Service>),
    node: Node<ipc::Service>,
}

/// How a pub/sub service buffers: samples per publisher–subscriber
/// connection, and whether a full buffer drops its oldest sample (safe
/// overflow: a stream) or refuses the new one (a request queue).
#[derive(Debug, Clone, Copy)]
struct Depth {
    buffer: usize,
    safe_overflow: bool,
}

impl Depth {
    /// The depth of service `name` (from [`service_names`] or
    /// [`fleet_service_names`]): a request queue for `…/command`, else a stream.
    fn of(name: &str, fleet: bool) -> Depth {
        let command = name.ends_with("/command");
        let buffer = match (fleet, command) {
            (true, _) => IOX_FLEET_BUFFER,
            (false, true) => IOX_COMMAND_BUFFER,
            (false, false) => IOX_STATE_BUFFER,
        };
        Depth { buffer, safe_overflow: !command }
    }
}

/// A command sent to `reached` subscribers, whose nodes are
/// `subscriber_nodes` (listed only when none was reached): none reached
/// while a live plant subscribes means its buffer for this controller is
/// full, the plant is busy: [`TransportError::Busy`]. No subscriber, or
/// only the ones of dead processes (a killed plant keeps its subscriber, and
/// its full buffer, until its resources are cleaned up), is a plant not up:
/// the client re-sends, as to a plant that has not started yet.
fn delivered(
    reached: usize,
    config: &Config,
    subscriber_nodes: impl FnOnce() -> Vec<UniqueNodeId>,
    capacity: usize,
) -> Result<(), TransportError> {
    if reached > 0 {
        return Ok(());
    }
    let nodes = subscriber_nodes();
    let mut alive = false;
    if !nodes.is_empty() {
        let _ = Node::<ipc::Service>::list(config, |state| match &state {
            NodeState::Alive(v) if nodes.contains(v.id()) => {
                alive = true;
                CallbackProgression::Stop
            }
            _ => CallbackProgression::Continue,
        });
    }
    match alive {
        true => Err(TransportError::Busy { transport: "iceoryx2", capacity }),
        false => Ok(()),
    }
}

/// The node ids of every subscriber that `list` (a service's `list_subscribers`) reports.
fn node_ids(list: impl FnOnce(&mut dyn FnMut(UniqueNodeId))) -> Vec<UniqueNodeId> {
    let mut v = Vec::new();
    list(&mut |id| v.push(id));
    v
}

fn node(config: &Config, signals: SignalHandlingMode) -> Result<Node<ipc::Service>, TransportError> {
    NodeBuilder::new().config(config).signal_handling_mode(signals).create::<ipc::Service>().map_err(err("create node"))
}

fn service_name(name: &str) -> Result<ServiceName, TransportError> {
    name.try_into().map_err(err(format!("service name {name}")))
}

/// The event service `{service}/event`.
fn event_service(node: &Node<ipc::Service>, service: &str) -> Result<EventFactory<ipc::Service>, TransportError> {
    let name = format!("{service}/event");
    node.service_builder(&service_name(&name)?)
        .event()
        .notifier_created_event(EventId::new(EV_CREATED))
        .notifier_dropped_event(EventId::new(EV_DROPPED))
        .notifier_dead_event(EventId::new(EV_DEAD))
        .open_or_create()
        .map_err(err(format!("open event service {name}")))
}

fn ports<Tx: WireMessage, Rx: WireMessage>(
    config: &Config,
    tx: &str,
    rx: &str,
    with_listener: bool,
    signals: SignalHandlingMode,
) -> Result<Ports<Tx, Rx>, TransportError> {
    let node = node(config, signals)?;
    let (tx_ps, rx_ps) = (service(&node, tx)?, service(&node, rx)?);
    let (tx_ev, rx_ev) = (event_service(&node, tx)?, event_service(&node, rx)?);
    // Never wait for a full subscriber buffer (see the module's documentation).
    let publisher = tx_ps
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(err("create publisher"))?;
    let subscriber = rx_ps.subscriber_builder().create().map_err(err("create subscriber"))?;
    let notifier = tx_ev.notifier_builder().create().map_err(err("create notifier"))?;
    let listener =
        if with_listener { Some(rx_ev.listener_builder().create().map_err(err("create listener"))?) } else { None };
    Ok(Ports { publisher, notifier, subscriber, listener, services: (tx_ps, rx_ps), _events: (tx_ev, rx_ev), node })
}

/// The pub/sub service `name` of single messages, buffered as [`Depth::of`] says.
fn service<T: WireMessage>(node: &Node<ipc::Service>, name: &str) -> Result<Single<T>, TransportError> {
    let depth = Depth::of(name, false);
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<Shm<T>>()
        .subscriber_max_buffer_size(depth.buffer)
        .enable_safe_overflow(depth.safe_overflow)
        .open_or_create()
        .map_err(err(format!("open service {name}")))
}

/// Send `value` and notify; returns the subscribers it reached (no notification when none).
fn send<T: WireMessage>(
    publisher: &Publisher<ipc::Service, Shm<T>, ()>,
    notifier: &Notifier<ipc::Service>,
    value: T,
) -> Result<usize, TransportError> {
    let sample = publisher.loan_uninit().map_err(err("loan"))?;
    let reached = sample.write_payload(Shm(value)).send().map_err(err("send"))?;
    if reached > 0 {
        notifier.notify_with_custom_event_id(EventId::new(EV_DATA)).map_err(err("notify"))?;
    }
    Ok(reached)
}

/// A controller's ports by `open` (`ports`, `fleet_ports`) on the
/// services `names`: it sends commands and receives states, and waits on
/// events unless `spin`.
fn controller_ports<P>(
    names: [String; 4],
    prefix: Option<&str>,
    spin: bool,
    open: impl FnOnce(&Config, &str, &str, bool, SignalHandlingMode) -> Result<P, TransportError>,
) -> Result<P, TransportError> {
    let [cmd, _, state, _] = names;
    open(&config(prefix)?, &cmd, &state, !spin, SignalHandlingMode::Disabled)
}

/// The iceoryx2 config: the global one, or one with its `global.prefix` replaced
/// (tests use a unique prefix so parallel runs and crash leftovers never meet).
pub fn config(prefix: Option<&str>) -> Result<Config, TransportError> {
    // iceoryx2 logs warnings (e.g. "no config file was loaded") to stderr;
    // keep errors only unless IOX2_LOG_LEVEL says otherwise.
    static LOG: std::sync::Once = std::sync::Once::new();
    LOG.call_once(|| set_log_level_from_env_or(LogLevel::Error));
    let mut cfg = Config::global_config().clone();
    if let Some(p) = prefix {
        cfg.global.prefix = FileName::new(p.as_bytes()).map_err(err(format!("prefix {p}")))?;
    }
    Ok(cfg)
}

/// Remove the resources of dead nodes (crashed plants or controllers) under
/// a prefix; returns how many nodes were cleaned up.
pub fn cleanup_dead_nodes(prefix: Option<&str>) -> Result<u64, TransportError> {
    let node = node(&config(prefix)?, SignalHandlingMode::Disabled)?;
    Ok(node.try_cleanup_dead_nodes().cleanups)
}

/// The plant side of every robot of one serve call over iceoryx2.
pub struct IpcPlantSide {
    cfg: Config,
    spin: bool,
    /// One robot thread sweeps for dead nodes for the whole process.
    housekeeper: Arc<AtomicBool>,
    /// Controllers connected to any robot of this process, as far as events tell.
    peers: Arc<AtomicI64>,
}

impl IpcPlantSide {
    /// Under `prefix` (else the config's); `spin` polls instead of waiting on events.
    pub fn new(prefix: Option<&str>, spin: bool) -> Result<Self, TransportError> {
        Ok(IpcPlantSide { cfg: config(prefix)?, spin, housekeeper: Arc::default(), peers: Arc::default() })
    }
}

impl PlantSide for IpcPlantSide {
    fn run(&self, robot: &str, body: PlantBody<'_>) -> Result<(), TransportError> {
        let [cmd, _, state, _] = service_names(robot);
        // SIGINT/SIGTERM end the loop, so the plant removes its resources on the way out.
        let p: Ports<StateMsg, Command> =
            ports(&self.cfg, &state, &cmd, !self.spin, SignalHandlingMode::HandleTerminationRequests)?;
        with_waitset(p.listener.as_ref(), |waitset| {
            let housekeeper =
                self.housekeeper.compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst).is_ok();
            let mut t = IpcPlant {
                p: &p,
                waitset,
                spin: self.spin,
                housekeeper,
                peers: &self.peers,
                first_sweep: true,
                last_housekeeping: Instant::now(),
            };
            body(&mut t)
        })
    }

    fn run_fleet(&self, fleet: &str, body: FleetBody<'_>) -> Result<(), TransportError> {
        self.run_fleet_impl(fleet, body)
    }
}

/// Run `body` with a waitset (SIGINT/SIGTERM seen) that wakes on `listener`, if any.
fn with_waitset(
    listener: Option<&Listener<ipc::Service>>,
    body: impl FnOnce(&WaitSet<ipc::Service>) -> Result<(), TransportError>,
) -> Result<(), TransportError> {
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(err("create waitset"))?;
    let _guard = match listener {
        Some(l) => Some(waitset.attach_notification(l).map_err(err("attach listener"))?),
        None => None,
    };
    body(&waitset)
}

/// Until `deadline`, wait for what `take` takes (a command): with a
/// listener, once on the waitset (termination requests and the listener's
/// peer events go to `events`; `peers`, if given, counts the connected
/// controllers), then `take`; without one, spinning on `take`.
fn wait_for<R>(
    waitset: &WaitSet<ipc::Service>,
    listener: Option<&Listener<ipc::Service>>,
    deadline: Instant,
    peers: Option<&AtomicI64>,
    events: &mut dyn FnMut(PeerEvent),
    mut take: impl FnMut() -> Result<Option<R>, TransportError>,
) -> Result<Option<R>, TransportError> {
    let Some(listener) = listener else {
        loop {
            if let Some(r) = take()? {
                return Ok(Some(r));
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            core::hint::spin_loop();
        }
    };
    let wait = deadline.saturating_duration_since(Instant::now());
    let r = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, wait).map_err(err("wait"))?;
    if r == WaitSetRunResult::TerminationRequest {
        events(PeerEvent::TerminationRequested);
    }
    let count_peers = |op: fn(&AtomicI64, i64, Ordering) -> i64, count: u64| {
        if let Some(p) = peers {
            op(p, count as i64, Ordering::SeqCst);
        }
    };
    listener
        .try_wait(|ev| {
            let count = ev.count;
            match ev.id.as_value() {
                EV_CREATED => {
                    count_peers(AtomicI64::fetch_add, count);
                    events(PeerEvent::Connected { count, who: None })
                }
                EV_DROPPED => {
                    count_peers(AtomicI64::fetch_sub, count);
                    events(PeerEvent::Left { count, who: None })
                }
                EV_DEAD => {
                    count_peers(AtomicI64::fetch_sub, count);
                    events(PeerEvent::Died { count })
                }
                _ => {}
            }
        })
        .map_err(err("listener"))?;
    take()
}

/// Until `deadline`, wait for a data event on `listener` (none: spin once);
/// `false` once the deadline has passed.
fn wait_data(listener: Option<&Listener<ipc::Service>>, deadline: Instant) -> Result<bool, TransportError> {
    let now = Instant::now();
    if now >= deadline {
        return Ok(false);
    }
    match listener {
        Some(l) => {
            l.timed_wait(|_| {}, deadline - now).map_err(err("wait"))?;
        }
        None => core::hint::spin_loop(),
    }
    Ok(true)
}

/// Every 250 ms (`last`: when it last ran): spinning, the termination
/// check (else the waitset sees termination requests), then, if `sweep()`
/// says so, the dead-node sweep.
fn housekeeping(
    node: &Node<ipc::Service>,
    last: &mut Instant,
    spin: bool,
    sweep: impl FnOnce() -> bool,
    events: &mut dyn FnMut(PeerEvent),
) {
    if last.elapsed() < HOUSEKEEPING {
        return;
    }
    *last = Instant::now();
    if spin && matches!(node.wait(Duration::ZERO), Err(NodeWaitFailure::TerminationRequest)) {
        events(PeerEvent::TerminationRequested);
    }
    let nodes = if sweep() { node.try_cleanup_dead_nodes().cleanups } else { 0 };
    if nodes > 0 {
        events(PeerEvent::CleanedUp { nodes });
    }
}

struct IpcPlant<'a> {
    p: &'a Ports<StateMsg, Command>,
    waitset: &'a WaitSet<ipc::Service>,
    spin: bool,
    housekeeper: bool,
    peers: &'a AtomicI64,
    first_sweep: bool,
    last_housekeeping: Instant,
}

impl IpcPlant<'_> {
    fn take(&self) -> Result<Option<Request>, TransportError> {
        match self.p.subscriber.receive().map_err(err("receive"))? {
            Some(sample) => Ok(Some(Request::Command(sample.payload().0))),
            None => Ok(None),
        }
    }
}

impl PlantTransport for IpcPlant<'_> {
    fn recv(
        &mut self,
        timeout: Duration,
        events: &mut dyn FnMut(PeerEvent),
    ) -> Result<Option<Request>, TransportError> {
        // Samples already waiting are taken first (their events were consumed
        // by the wait that found the first of them).
        if let Some(r) = self.take()? {
            return Ok(Some(r));
        }
        // Dead-node sweeps: one robot per process, and only at start or while
        // a controller is connected (blocking mode counts notifier
        // created/dropped/dead events of all robots; spin mode cannot, so it
        // always sweeps).
        let sweep = || {
            let sweep = self.housekeeper && (self.spin || self.first_sweep || self.peers.load(Ordering::SeqCst) > 0);
            self.first_sweep = false;
            sweep
        };
        housekeeping(&self.p.node, &mut self.last_housekeeping, self.spin, sweep, events);
        let deadline = Instant::now() + timeout.min(HOUSEKEEPING.saturating_sub(self.last_housekeeping.elapsed()));
        wait_for(self.waitset, self.p.listener.as_ref(), deadline, Some(self.peers), events, || self.take())
    }

    fn reply(&mut self, state: &StateMsg) -> Result<(), TransportError> {
        // A stream (safe overflow): a slow controller loses its oldest states, never blocks the plant.
        send(&self.p.publisher, &self.p.notifier, *state).map(drop)
    }

    fn publish(&mut self, state: &StateMsg) -> Result<(), TransportError> {
        send(&self.p.publisher, &self.p.notifier, *state).map(drop)
    }
}

/// The controller side of one robot over iceoryx2. Every subscriber of a
/// robot's `state` service receives every sample (pub/sub); this side drops
/// the replies addressed to other controllers, so [`ControllerTransport::recv`]
/// returns only this controller's replies and the realtime publications.
pub struct IpcController {
    p: Ports<Command, StateMsg>,
    client: u64,
}

impl IpcController {
    /// Open (or create, if the plant is not up yet) the robot's services, for
    /// the controller with id `client`.
    pub fn connect(robot: &str, prefix: Option<&str>, spin: bool, client: u64) -> Result<Self, TransportError> {
        Ok(IpcController { p: controller_ports(service_names(robot), prefix, spin, ports)?, client })
    }
}

impl ControllerTransport for IpcController {
    fn send(&mut self, cmd: &Command) -> Result<(), TransportError> {
        let reached = send(&self.p.publisher, &self.p.notifier, *cmd)?;
        let subscribers = || {
            node_ids(|push| {
                self.p.services.0.dynamic_config().list_subscribers(|d| {
                    push(d.node_id);
                    CallbackProgression::Continue
                })
            })
        };
        delivered(reached, self.p.node.config(), subscribers, IOX_COMMAND_BUFFER)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<StateMsg>, TransportError> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(s) = self.p.subscriber.receive().map_err(err("receive"))? {
                let s = s.payload().0;
                if s.client == self.client || s.flags & STATE_FLAG_PERIODIC != 0 {
                    return Ok(Some(s));
                }
            }
            if !wait_data(self.p.listener.as_ref(), deadline)? {
                return Ok(None);
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Fleets: one zero-copy sample each way per fleet step.
// ---------------------------------------------------------------------------

/// The iceoryx2 service names of one fleet (command, its event, state, its event).
pub fn fleet_service_names(fleet: &str) -> [String; 4] {
    [
        format!("spherebot/{fleet}/fleet/command"),
        format!("spherebot/{fleet}/fleet/command/event"),
        format!("spherebot/{fleet}/fleet/state"),
        format!("spherebot/{fleet}/fleet/state/event"),
    ]
}

/// Slice length the fleet publishers start with; they grow (power of two) for larger fleets.
const FLEET_INITIAL_SLICE: usize = 128;

/// Ports of one side of a fleet: the sent message is `[Tx]` with header `TxH`.
struct FleetPorts<TxH, Tx, RxH, Rx>
where
    TxH: WireMessage,
    Tx: WireMessage,
    RxH: WireMessage,
    Rx: WireMessage,
{
    publisher: Publisher<ipc::Service, [Shm<Tx>], Shm<TxH>>,
    notifier: Notifier<ipc::Service>,
    subscriber: Subscriber<ipc::Service, [Shm<Rx>], Shm<RxH>>,
    listener: Option<Listener<ipc::Service>>,
    _tx_service: Sliced<TxH, Tx>,
    _rx_service: Sliced<RxH, Rx>,
    _events: (EventFactory<ipc::Service>, EventFactory<ipc::Service>),
    node: Node<ipc::Service>,
}

fn fleet_ports<TxH, Tx, RxH, Rx>(
    config: &Config,
    tx: &str,
    rx: &str,
    with_listener: bool,
    signals: SignalHandlingMode,
) -> Result<FleetPorts<TxH, Tx, RxH, Rx>, TransportError>
where
    TxH: WireMessage,
    Tx: WireMessage,
    RxH: WireMessage,
    Rx: WireMessage,
{
    let node = node(config, signals)?;
    let (tx_ps, rx_ps) = (fleet_service(&node, tx)?, fleet_service(&node, rx)?);
    let (tx_ev, rx_ev) = (event_service(&node, tx)?, event_service(&node, rx)?);
    let publisher = tx_ps
        .publisher_builder()
        .initial_max_slice_len(FLEET_INITIAL_SLICE)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(err("create publisher"))?;
    let subscriber = rx_ps.subscriber_builder().create().map_err(err("create subscriber"))?;
    let notifier = tx_ev.notifier_builder().create().map_err(err("create notifier"))?;
    let listener =
        if with_listener { Some(rx_ev.listener_builder().create().map_err(err("create listener"))?) } else { None };
    Ok(FleetPorts {
        publisher,
        notifier,
        subscriber,
        listener,
        _tx_service: tx_ps,
        _rx_service: rx_ps,
        _events: (tx_ev, rx_ev),
        node,
    })
}

/// The pub/sub service `name` of a header `H` with a slice of `T`.
fn fleet_service<H: WireMessage, T: WireMessage>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Sliced<H, T>, TransportError> {
    let depth = Depth::of(name, true);
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<[Shm<T>]>()
        .user_header::<Shm<H>>()
        .subscriber_max_buffer_size(depth.buffer)
        .enable_safe_overflow(depth.safe_overflow)
        .open_or_create()
        .map_err(err(format!("open service {name}")))
}

type PlantFleetPorts = FleetPorts<FleetStateMsg, RobotStateMsg, FleetCommand, RobotInput>;

impl IpcPlantSide {
    fn run_fleet_impl(&self, fleet: &str, body: FleetBody<'_>) -> Result<(), TransportError> {
        let [cmd, _, state, _] = fleet_service_names(fleet);
        let p: PlantFleetPorts =
            fleet_ports(&self.cfg, &state, &cmd, !self.spin, SignalHandlingMode::HandleTerminationRequests)?;
        with_waitset(p.listener.as_ref(), |waitset| {
            // The first call sweeps at once (dead nodes of a crashed predecessor).
            let first = Instant::now().checked_sub(HOUSEKEEPING).unwrap_or_else(Instant::now);
            body(&mut IpcFleetPlant { p: &p, waitset, last_housekeeping: first })
        })
    }
}

struct IpcFleetPlant<'a> {
    p: &'a PlantFleetPorts,
    waitset: &'a WaitSet<ipc::Service>,
    last_housekeeping: Instant,
}

impl IpcFleetPlant<'_> {
    /// Answer the next waiting command, if any: the reply's entries are
    /// written straight into the loaned sample.
    fn answer(&self, handler: &mut dyn FleetHandler) -> Result<bool, TransportError> {
        let Some(sample) = self.p.subscriber.receive().map_err(err("receive"))? else {
            return Ok(false);
        };
        let header = handler.handle(&sample.user_header().0, Entries::Typed(Shm::unwrap_slice(sample.payload())));
        drop(sample);
        let mut out = self.p.publisher.loan_slice_uninit(header.count as usize).map_err(err("loan"))?;
        *out.user_header_mut() = Shm(header);
        let out = out.write_from_fn(|i| Shm(handler.entry(i)));
        out.send().map_err(err("send"))?;
        self.p.notifier.notify_with_custom_event_id(EventId::new(EV_DATA)).map_err(err("notify"))?;
        Ok(true)
    }
}

impl FleetPlantTransport for IpcFleetPlant<'_> {
    fn serve_one(
        &mut self,
        timeout: Duration,
        events: &mut dyn FnMut(PeerEvent),
        handler: &mut dyn FleetHandler,
    ) -> Result<bool, TransportError> {
        if self.answer(handler)? {
            return Ok(true);
        }
        housekeeping(&self.p.node, &mut self.last_housekeeping, self.p.listener.is_none(), || true, events);
        let deadline = Instant::now() + timeout.min(HOUSEKEEPING);
        let answered = wait_for(self.waitset, self.p.listener.as_ref(), deadline, None, events, || {
            Ok(self.answer(handler)?.then_some(()))
        })?;
        Ok(answered.is_some())
    }
}

/// The controller side of one fleet over iceoryx2 (one sample each way per command).
pub struct IpcFleetController {
    p: FleetPorts<FleetCommand, RobotInput, FleetStateMsg, RobotStateMsg>,
    client: u64,
}

impl IpcFleetController {
    /// Open (or create, if the plant is not up yet) the fleet's services, for
    /// the controller with id `client`.
    pub fn connect(fleet: &str, prefix: Option<&str>, spin: bool, client: u64) -> Result<Self, TransportError> {
        Ok(IpcFleetController { p: controller_ports(fleet_service_names(fleet), prefix, spin, fleet_ports)?, client })
    }
}

impl FleetControllerTransport for IpcFleetController {
    fn send(&mut self, cmd: &FleetCommand, entries: &[RobotInput]) -> Result<(), TransportError> {
        let mut s = self.p.publisher.loan_slice_uninit(entries.len()).map_err(err("loan"))?;
        *s.user_header_mut() = Shm(FleetCommand { count: entries.len() as u32, ..*cmd });
        let reached = s.write_from_slice(Shm::wrap_slice(entries)).send().map_err(err("send"))?;
        if reached > 0 {
            self.p.notifier.notify_with_custom_event_id(EventId::new(EV_DATA)).map_err(err("notify"))?;
        }
        let subscribers = || {
            node_ids(|push| {
                self.p._tx_service.dynamic_config().list_subscribers(|d| {
                    push(d.node_id);
                    CallbackProgression::Continue
                })
            })
        };
        delivered(reached, self.p.node.config(), subscribers, IOX_FLEET_BUFFER)
    }

    fn recv(
        &mut self,
        timeout: Duration,
        entries: &mut Vec<RobotStateMsg>,
    ) -> Result<Option<FleetStateMsg>, TransportError> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(s) = self.p.subscriber.receive().map_err(err("receive"))? {
                let h = s.user_header().0;
                if h.client == self.client {
                    entries.clear();
                    entries.extend_from_slice(Shm::unwrap_slice(s.payload()));
                    return Ok(Some(h));
                }
            }
            if !wait_data(self.p.listener.as_ref(), deadline)? {
                return Ok(None);
            }
        }
    }
}
