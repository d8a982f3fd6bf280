//! Layer 4: the iceoryx2 transport. Per robot, pub/sub + event services in
//! both directions (`spherebot/<robot>/command`, `…/command/event`,
//! `…/state`, `…/state/event`). Zero-copy loans; the plant waits in a WaitSet
//! on the command event (an idle plant uses no CPU) or, with `spin`, polls.
//! It only moves messages: the protocol is the server's (spherebot-proto),
//! the loop the serve module's.

use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::node::NodeWaitFailure;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::waitset::{WaitSet, WaitSetRunResult};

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

/// A robot pub/sub service of messages `T`.
type Factory<T> = PubSubFactory<ipc::Service, Shm<T>, ()>;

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

/// Ports of one side. The service factories are held for the ports' life:
/// each side keeps all four services alive (a spinning plant has no command
/// listener, yet peers open `…/command/event`).
struct Ports<Tx: WireMessage, Rx: WireMessage> {
    publisher: Publisher<ipc::Service, Shm<Tx>, ()>,
    notifier: Notifier<ipc::Service>,
    subscriber: Subscriber<ipc::Service, Shm<Rx>, ()>,
    listener: Option<Listener<ipc::Service>>,
    _services: (Factory<Tx>, Factory<Rx>),
    _events: (EventFactory<ipc::Service>, EventFactory<ipc::Service>),
    node: Node<ipc::Service>,
}

fn event_service(node: &Node<ipc::Service>, name: &str) -> Result<EventFactory<ipc::Service>, TransportError> {
    node.service_builder(&name.try_into().map_err(err(format!("service name {name}")))?)
        .event()
        .notifier_created_event(EventId::new(EV_CREATED))
        .notifier_dropped_event(EventId::new(EV_DROPPED))
        .notifier_dead_event(EventId::new(EV_DEAD))
        .open_or_create()
        .map_err(err(format!("open event service {name}")))
}

fn ports<Tx, Rx>(
    config: &Config,
    tx: &str,
    rx: &str,
    with_listener: bool,
    signals: SignalHandlingMode,
) -> Result<Ports<Tx, Rx>, TransportError>
where
    Tx: WireMessage,
    Rx: WireMessage,
{
    let node = NodeBuilder::new()
        .config(config)
        .signal_handling_mode(signals)
        .create::<ipc::Service>()
        .map_err(err("create node"))?;
    let tx_ps = node
        .service_builder(&tx.try_into().map_err(err(format!("service name {tx}")))?)
        .publish_subscribe::<Shm<Tx>>()
        .subscriber_max_buffer_size(8)
        .open_or_create()
        .map_err(err(format!("open service {tx}")))?;
    let rx_ps = node
        .service_builder(&rx.try_into().map_err(err(format!("service name {rx}")))?)
        .publish_subscribe::<Shm<Rx>>()
        .subscriber_max_buffer_size(8)
        .open_or_create()
        .map_err(err(format!("open service {rx}")))?;
    let tx_ev = event_service(&node, &format!("{tx}/event"))?;
    let rx_ev = event_service(&node, &format!("{rx}/event"))?;
    let publisher = tx_ps.publisher_builder().create().map_err(err("create publisher"))?;
    let subscriber = rx_ps.subscriber_builder().create().map_err(err("create subscriber"))?;
    let notifier = tx_ev.notifier_builder().create().map_err(err("create notifier"))?;
    let listener =
        if with_listener { Some(rx_ev.listener_builder().create().map_err(err("create listener"))?) } else { None };
    Ok(Ports { publisher, notifier, subscriber, listener, _services: (tx_ps, rx_ps), _events: (tx_ev, rx_ev), node })
}

fn send<T: WireMessage>(
    publisher: &Publisher<ipc::Service, Shm<T>, ()>,
    notifier: &Notifier<ipc::Service>,
    value: T,
) -> Result<(), TransportError> {
    let sample = publisher.loan_uninit().map_err(err("loan"))?;
    sample.write_payload(Shm(value)).send().map_err(err("send"))?;
    notifier.notify_with_custom_event_id(EventId::new(EV_DATA)).map_err(err("notify"))?;
    Ok(())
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
    let cfg = config(prefix)?;
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(err("create node"))?;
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
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(err("create waitset"))?;
        let _guard = match &p.listener {
            Some(l) => Some(waitset.attach_notification(l).map_err(err("attach listener"))?),
            None => None,
        };
        let housekeeper = self.housekeeper.compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst).is_ok();
        let mut t = IpcPlant {
            p: &p,
            waitset: &waitset,
            spin: self.spin,
            housekeeper,
            peers: &self.peers,
            first_sweep: true,
            last_housekeeping: Instant::now(),
        };
        body(&mut t)
    }

    fn run_fleet(&self, fleet: &str, body: FleetBody<'_>) -> Result<(), TransportError> {
        self.run_fleet_impl(fleet, body)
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

    /// Every 250 ms: dead-node sweeps (one robot per process, and only at
    /// start or while a controller is connected: blocking mode counts
    /// notifier created/dropped/dead events of all robots; spin mode cannot,
    /// so it always sweeps), and, spinning, the termination check.
    fn housekeeping(&mut self, events: &mut dyn FnMut(PeerEvent)) {
        if self.last_housekeeping.elapsed() < HOUSEKEEPING {
            return;
        }
        self.last_housekeeping = Instant::now();
        if self.spin && matches!(self.p.node.wait(Duration::ZERO), Err(NodeWaitFailure::TerminationRequest)) {
            events(PeerEvent::TerminationRequested);
        }
        let sweep = self.housekeeper && (self.spin || self.first_sweep || self.peers.load(Ordering::SeqCst) > 0);
        self.first_sweep = false;
        let nodes = if sweep { self.p.node.try_cleanup_dead_nodes().cleanups } else { 0 };
        if nodes > 0 {
            events(PeerEvent::CleanedUp { nodes });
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
        self.housekeeping(events);
        let deadline = Instant::now() + timeout.min(HOUSEKEEPING.saturating_sub(self.last_housekeeping.elapsed()));
        match &self.p.listener {
            Some(listener) => {
                let wait = deadline.saturating_duration_since(Instant::now());
                let r = self
                    .waitset
                    .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, wait)
                    .map_err(err("wait"))?;
                if r == WaitSetRunResult::TerminationRequest {
                    events(PeerEvent::TerminationRequested);
                }
                let peers = self.peers;
                listener
                    .try_wait(|ev| {
                        let count = ev.count;
                        match ev.id.as_value() {
                            EV_CREATED => {
                                peers.fetch_add(count as i64, Ordering::SeqCst);
                                events(PeerEvent::Connected { count, who: None })
                            }
                            EV_DROPPED => {
                                peers.fetch_sub(count as i64, Ordering::SeqCst);
                                events(PeerEvent::Left { count, who: None })
                            }
                            EV_DEAD => {
                                peers.fetch_sub(count as i64, Ordering::SeqCst);
                                events(PeerEvent::Died { count })
                            }
                            _ => {}
                        }
                    })
                    .map_err(err("listener"))?;
                self.take()
            }
            None => loop {
                if let Some(r) = self.take()? {
                    return Ok(Some(r));
                }
                if Instant::now() >= deadline {
                    return Ok(None);
                }
                core::hint::spin_loop();
            },
        }
    }

    fn reply(&mut self, state: &StateMsg) -> Result<(), TransportError> {
        send(&self.p.publisher, &self.p.notifier, *state)
    }

    fn publish(&mut self, state: &StateMsg) -> Result<(), TransportError> {
        send(&self.p.publisher, &self.p.notifier, *state)
    }
}

/// The controller side of one robot over iceoryx2. Every subscriber of a
/// robot's `state` service receives every sample (pub/sub); this side drops
/// the replies addressed to other controllers, so [`ControllerTransport::recv`]
/// returns only this controller's replies and the realtime publications.
pub struct IpcController {
    p: Ports<Command, StateMsg>,
    spin: bool,
    client: u64,
}

impl IpcController {
    /// Open (or create, if the plant is not up yet) the robot's services, for
    /// the controller with id `client`.
    pub fn connect(robot: &str, prefix: Option<&str>, spin: bool, client: u64) -> Result<Self, TransportError> {
        let cfg = config(prefix)?;
        let [cmd, _, state, _] = service_names(robot);
        let p = ports(&cfg, &cmd, &state, !spin, SignalHandlingMode::Disabled)?;
        Ok(IpcController { p, spin, client })
    }
}

impl ControllerTransport for IpcController {
    fn send(&mut self, cmd: &Command) -> Result<(), TransportError> {
        send(&self.p.publisher, &self.p.notifier, *cmd)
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
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            match (&self.p.listener, self.spin) {
                (Some(l), false) => {
                    l.timed_wait(|_| {}, deadline - now).map_err(err("wait"))?;
                }
                _ => core::hint::spin_loop(),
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
/// Samples a fleet subscriber buffers (lockstep has one in flight, plus re-sent duplicates).
const FLEET_BUFFER: usize = 4;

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
    _tx_service: PubSubFactory<ipc::Service, [Shm<Tx>], Shm<TxH>>,
    _rx_service: PubSubFactory<ipc::Service, [Shm<Rx>], Shm<RxH>>,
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
    let node = NodeBuilder::new()
        .config(config)
        .signal_handling_mode(signals)
        .create::<ipc::Service>()
        .map_err(err("create node"))?;
    let tx_ps = node
        .service_builder(&tx.try_into().map_err(err(format!("service name {tx}")))?)
        .publish_subscribe::<[Shm<Tx>]>()
        .user_header::<Shm<TxH>>()
        .subscriber_max_buffer_size(FLEET_BUFFER)
        .open_or_create()
        .map_err(err(format!("open service {tx}")))?;
    let rx_ps = node
        .service_builder(&rx.try_into().map_err(err(format!("service name {rx}")))?)
        .publish_subscribe::<[Shm<Rx>]>()
        .user_header::<Shm<RxH>>()
        .subscriber_max_buffer_size(FLEET_BUFFER)
        .open_or_create()
        .map_err(err(format!("open service {rx}")))?;
    let tx_ev = event_service(&node, &format!("{tx}/event"))?;
    let rx_ev = event_service(&node, &format!("{rx}/event"))?;
    let publisher = tx_ps
        .publisher_builder()
        .initial_max_slice_len(FLEET_INITIAL_SLICE)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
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

type PlantFleetPorts = FleetPorts<FleetStateMsg, RobotStateMsg, FleetCommand, RobotInput>;

impl IpcPlantSide {
    fn run_fleet_impl(&self, fleet: &str, body: FleetBody<'_>) -> Result<(), TransportError> {
        let [cmd, _, state, _] = fleet_service_names(fleet);
        let p: PlantFleetPorts =
            fleet_ports(&self.cfg, &state, &cmd, !self.spin, SignalHandlingMode::HandleTerminationRequests)?;
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(err("create waitset"))?;
        let _guard = match &p.listener {
            Some(l) => Some(waitset.attach_notification(l).map_err(err("attach listener"))?),
            None => None,
        };
        // The first call sweeps at once (dead nodes of a crashed predecessor).
        let first = Instant::now().checked_sub(HOUSEKEEPING).unwrap_or_else(Instant::now);
        let mut t = IpcFleetPlant { p: &p, waitset: &waitset, last_housekeeping: first };
        body(&mut t)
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

    /// Every 250 ms: the dead-node sweep and (spinning) the termination check.
    fn housekeeping(&mut self, events: &mut dyn FnMut(PeerEvent)) {
        if self.last_housekeeping.elapsed() < HOUSEKEEPING {
            return;
        }
        self.last_housekeeping = Instant::now();
        if self.p.listener.is_none()
            && matches!(self.p.node.wait(Duration::ZERO), Err(NodeWaitFailure::TerminationRequest))
        {
            events(PeerEvent::TerminationRequested);
        }
        let nodes = self.p.node.try_cleanup_dead_nodes().cleanups;
        if nodes > 0 {
            events(PeerEvent::CleanedUp { nodes });
        }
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
        self.housekeeping(events);
        let deadline = Instant::now() + timeout.min(HOUSEKEEPING);
        match &self.p.listener {
            Some(listener) => {
                let wait = deadline.saturating_duration_since(Instant::now());
                let r = self
                    .waitset
                    .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, wait)
                    .map_err(err("wait"))?;
                if r == WaitSetRunResult::TerminationRequest {
                    events(PeerEvent::TerminationRequested);
                }
                listener
                    .try_wait(|ev| match ev.id.as_value() {
                        EV_CREATED => events(PeerEvent::Connected { count: ev.count, who: None }),
                        EV_DROPPED => events(PeerEvent::Left { count: ev.count, who: None }),
                        EV_DEAD => events(PeerEvent::Died { count: ev.count }),
                        _ => {}
                    })
                    .map_err(err("listener"))?;
                self.answer(handler)
            }
            None => loop {
                if self.answer(handler)? {
                    return Ok(true);
                }
                if Instant::now() >= deadline {
                    return Ok(false);
                }
                core::hint::spin_loop();
            },
        }
    }
}

/// The controller side of one fleet over iceoryx2 (one sample each way per command).
pub struct IpcFleetController {
    p: FleetPorts<FleetCommand, RobotInput, FleetStateMsg, RobotStateMsg>,
    spin: bool,
    client: u64,
}

impl IpcFleetController {
    /// Open (or create, if the plant is not up yet) the fleet's services, for
    /// the controller with id `client`.
    pub fn connect(fleet: &str, prefix: Option<&str>, spin: bool, client: u64) -> Result<Self, TransportError> {
        let cfg = config(prefix)?;
        let [cmd, _, state, _] = fleet_service_names(fleet);
        let p = fleet_ports(&cfg, &cmd, &state, !spin, SignalHandlingMode::Disabled)?;
        Ok(IpcFleetController { p, spin, client })
    }
}

impl FleetControllerTransport for IpcFleetController {
    fn send(&mut self, cmd: &FleetCommand, entries: &[RobotInput]) -> Result<(), TransportError> {
        let mut s = self.p.publisher.loan_slice_uninit(entries.len()).map_err(err("loan"))?;
        *s.user_header_mut() = Shm(FleetCommand { count: entries.len() as u32, ..*cmd });
        s.write_from_slice(Shm::wrap_slice(entries)).send().map_err(err("send"))?;
        self.p.notifier.notify_with_custom_event_id(EventId::new(EV_DATA)).map_err(err("notify"))?;
        Ok(())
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
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            match (&self.p.listener, self.spin) {
                (Some(l), false) => {
                    l.timed_wait(|_| {}, deadline - now).map_err(err("wait"))?;
                }
                _ => core::hint::spin_loop(),
            }
        }
    }
}
