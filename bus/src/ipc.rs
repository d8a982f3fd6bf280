//! iceoryx2 transport: per robot, pub/sub + event services in both directions
//! (`spherebot/<robot>/command`, `…/command/event`, `…/state`, `…/state/event`).
//! Zero-copy loans; the plant waits in a WaitSet on the command event (an idle
//! plant uses no CPU) or, with `spin`, polls.

use std::time::{Duration, Instant};

use iceoryx2::node::NodeWaitFailure;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use crate::client::{ClientError, Exchange};
use crate::core::PlantServer;
use crate::msg::{Command, StateMsg};
use crate::serve::{Clock, ServeControl};

/// Event id: a command (or a state) is waiting.
const EV_DATA: usize = 1;
/// Event id: a notifier was created (a peer connected).
const EV_CREATED: usize = 2;
/// Event id: a notifier was dropped (a peer left cleanly).
const EV_DROPPED: usize = 3;
/// Event id: a notifier's node died (a peer was killed), seen after dead-node cleanup.
const EV_DEAD: usize = 4;

type E = Box<dyn std::error::Error + Send + Sync>;

fn err<T: std::fmt::Debug>(what: &str) -> impl FnOnce(T) -> E + '_ {
    move |e| format!("iceoryx2: {what}: {e:?}").into()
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

/// Ports of one side.
struct Ports<Tx: core::fmt::Debug + ZeroCopySend + 'static, Rx: core::fmt::Debug + ZeroCopySend + 'static> {
    node: Node<ipc::Service>,
    publisher: Publisher<ipc::Service, Tx, ()>,
    notifier: Notifier<ipc::Service>,
    subscriber: Subscriber<ipc::Service, Rx, ()>,
    listener: Option<Listener<ipc::Service>>,
}

fn event_service(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, E> {
    node.service_builder(&name.try_into().map_err(err("service name"))?)
        .event()
        .notifier_created_event(EventId::new(EV_CREATED))
        .notifier_dropped_event(EventId::new(EV_DROPPED))
        .notifier_dead_event(EventId::new(EV_DEAD))
        .open_or_create()
        .map_err(err(name))
}

fn ports<Tx, Rx>(
    config: &Config,
    tx: &str,
    rx: &str,
    with_listener: bool,
    signals: SignalHandlingMode,
) -> Result<Ports<Tx, Rx>, E>
where
    Tx: core::fmt::Debug + ZeroCopySend + 'static,
    Rx: core::fmt::Debug + ZeroCopySend + 'static,
{
    let node = NodeBuilder::new()
        .config(config)
        .signal_handling_mode(signals)
        .create::<ipc::Service>()
        .map_err(err("node"))?;
    let tx_ps = node
        .service_builder(&tx.try_into().map_err(err("service name"))?)
        .publish_subscribe::<Tx>()
        .subscriber_max_buffer_size(8)
        .open_or_create()
        .map_err(err(tx))?;
    let rx_ps = node
        .service_builder(&rx.try_into().map_err(err("service name"))?)
        .publish_subscribe::<Rx>()
        .subscriber_max_buffer_size(8)
        .open_or_create()
        .map_err(err(rx))?;
    let tx_ev = event_service(&node, &format!("{tx}/event"))?;
    let rx_ev = event_service(&node, &format!("{rx}/event"))?;
    let publisher = tx_ps.publisher_builder().create().map_err(err("publisher"))?;
    let subscriber = rx_ps.subscriber_builder().create().map_err(err("subscriber"))?;
    let notifier = tx_ev.notifier_builder().create().map_err(err("notifier"))?;
    let listener = if with_listener { Some(rx_ev.listener_builder().create().map_err(err("listener"))?) } else { None };
    Ok(Ports { node, publisher, notifier, subscriber, listener })
}

fn send<T: core::fmt::Debug + ZeroCopySend + 'static>(
    publisher: &Publisher<ipc::Service, T, ()>,
    notifier: &Notifier<ipc::Service>,
    value: T,
) -> Result<(), E> {
    let sample = publisher.loan_uninit().map_err(err("loan"))?;
    sample.write_payload(value).send().map_err(err("send"))?;
    notifier.notify_with_custom_event_id(EventId::new(EV_DATA)).map_err(err("notify"))?;
    Ok(())
}

/// The iceoryx2 config: the global one, or one with its `global.prefix` replaced
/// (tests use a unique prefix so parallel runs and crash leftovers never meet).
pub fn config(prefix: Option<&str>) -> Result<Config, E> {
    // iceoryx2 logs warnings (e.g. "no config file was loaded") to stderr;
    // keep errors only unless IOX2_LOG_LEVEL says otherwise.
    static LOG: std::sync::Once = std::sync::Once::new();
    LOG.call_once(|| set_log_level_from_env_or(LogLevel::Error));
    let mut cfg = Config::global_config().clone();
    if let Some(p) = prefix {
        cfg.global.prefix = FileName::new(p.as_bytes()).map_err(err("prefix"))?;
    }
    Ok(cfg)
}

/// Serve one robot until `ctl` says stop. Runs on the calling thread.
pub fn serve_robot(robot: &str, prefix: Option<&str>, spin: bool, clock: Clock, ctl: &ServeControl) -> Result<(), E> {
    serve_impl(robot, prefix, spin, clock, ctl, false)
}

/// Benchmarks: the same loop and messages, but every command is answered at
/// once with a reply echoing its seq and client, without a plant (bare ping-pong).
pub fn serve_bare(robot: &str, prefix: Option<&str>, spin: bool, ctl: &ServeControl) -> Result<(), E> {
    serve_impl(robot, prefix, spin, Clock::Lockstep, ctl, true)
}

fn serve_impl(
    robot: &str,
    prefix: Option<&str>,
    spin: bool,
    clock: Clock,
    ctl: &ServeControl,
    bare: bool,
) -> Result<(), E> {
    let cfg = config(prefix)?;
    let [cmd, _, state, _] = service_names(robot);
    // SIGINT/SIGTERM end the loop, so the plant removes its resources on the way out.
    let p: Ports<StateMsg, Command> = ports(&cfg, &state, &cmd, !spin, SignalHandlingMode::HandleTerminationRequests)?;
    let mut server = PlantServer::new();
    server.realtime = matches!(clock, Clock::Realtime { .. });
    ctl.started(robot, server.session());
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(err("waitset"))?;
    let _guard = match &p.listener {
        Some(l) => Some(waitset.attach_notification(l).map_err(err("attach"))?),
        None => None,
    };
    let housekeeper = ctl.claim_housekeeping();
    // Dead-node sweeps run once at start and then only while a controller is
    // connected (blocking mode counts notifier created/dropped/dead events of
    // all robots; spin mode cannot, so it always sweeps): an idle plant with
    // nobody connected sleeps.
    let mut first_sweep = true;
    let housekeeping = Duration::from_millis(250);
    let mut last_housekeeping = Instant::now();
    let mut ticker = crate::serve::Ticker::new(clock);
    while !ctl.stopping() {
        // Wait: a command event, the next realtime tick, or housekeeping.
        let mut wait = housekeeping.saturating_sub(last_housekeeping.elapsed());
        if let Some(d) = ticker.until_next() {
            wait = wait.min(d);
        }
        if let Some(listener) = &p.listener {
            let r = waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, wait)
                .map_err(err("wait"))?;
            if r == WaitSetRunResult::TerminationRequest {
                ctl.log(robot, "termination requested");
                ctl.stop();
            }
            listener
                .try_wait(|ev| match ev.id.as_value() {
                    EV_CREATED => {
                        ctl.add_peers(ev.count as i64);
                        ctl.log(robot, "a controller connected")
                    }
                    EV_DROPPED => {
                        ctl.add_peers(-(ev.count as i64));
                        ctl.log(robot, "a controller disconnected")
                    }
                    EV_DEAD => {
                        ctl.add_peers(-(ev.count as i64));
                        ctl.log(robot, "a controller died; its resources were cleaned up")
                    }
                    _ => {}
                })
                .map_err(err("listener"))?;
        } else {
            core::hint::spin_loop();
        }
        while let Some(sample) = p.subscriber.receive().map_err(err("receive"))? {
            let cmd = *sample.payload();
            drop(sample);
            let reply = if bare { crate::core::bare_reply(&cmd, server.session()) } else { server.handle(&cmd) };
            send(&p.publisher, &p.notifier, reply)?;
        }
        if let Some(state) = ticker.tick(&mut server) {
            send(&p.publisher, &p.notifier, state)?;
        }
        if last_housekeeping.elapsed() >= housekeeping {
            last_housekeeping = Instant::now();
            if spin && matches!(p.node.wait(Duration::ZERO), Err(NodeWaitFailure::TerminationRequest)) {
                ctl.log(robot, "termination requested");
                ctl.stop();
            }
            let sweep = housekeeper && (spin || first_sweep || ctl.peers() > 0);
            first_sweep = false;
            let cleanups = if sweep { p.node.try_cleanup_dead_nodes().cleanups } else { 0 };
            if cleanups > 0 {
                ctl.log(robot, &format!("cleaned up {cleanups} dead node(s) (a peer process died)"));
            }
        }
    }
    ctl.finished(robot, &server);
    Ok(())
}

/// Remove the resources of dead nodes (crashed plants or controllers) under
/// a prefix; returns how many nodes were cleaned up.
pub fn cleanup_dead_nodes(prefix: Option<&str>) -> Result<u64, E> {
    let cfg = config(prefix)?;
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(err("node"))?;
    Ok(node.try_cleanup_dead_nodes().cleanups)
}

/// The controller side of one robot over iceoryx2.
pub struct IpcExchange {
    p: Ports<Command, StateMsg>,
    spin: bool,
}

impl IpcExchange {
    /// Open (or create, if the plant is not up yet) the robot's services.
    pub fn connect(robot: &str, prefix: Option<&str>, spin: bool) -> Result<Self, ClientError> {
        let cfg = config(prefix).map_err(|e| ClientError::Transport(e.to_string()))?;
        let [cmd, _, state, _] = service_names(robot);
        let p = ports(&cfg, &cmd, &state, !spin, SignalHandlingMode::Disabled)
            .map_err(|e| ClientError::Transport(e.to_string()))?;
        Ok(IpcExchange { p, spin })
    }
}

impl Exchange for IpcExchange {
    fn send_command(&mut self, cmd: &Command) -> Result<(), ClientError> {
        send(&self.p.publisher, &self.p.notifier, *cmd).map_err(|e| ClientError::Transport(e.to_string()))
    }

    fn recv_state(&mut self, timeout: Duration) -> Result<Option<StateMsg>, ClientError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.p.subscriber.receive().map_err(|e| ClientError::Transport(format!("{e:?}")))? {
                return Ok(Some(*s.payload()));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            match (&self.p.listener, self.spin) {
                (Some(l), false) => {
                    l.timed_wait(|_| {}, deadline - now).map_err(|e| ClientError::Transport(format!("{e:?}")))?;
                }
                _ => core::hint::spin_loop(),
            }
        }
    }
}
