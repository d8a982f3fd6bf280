//! Lockstep over both transports, with the plant served in-process on a
//! thread: bit-identical to `Plant` run directly, and the protocol's answers
//! to malformed, duplicate, stale and foreign-session commands and to a
//! stalling controller. Every test runs under a watchdog.

use spherebot_tests::{free_port, watchdog};
use std::sync::atomic::{AtomicU32, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use spherebot_bus::zenoh_bus::{self, ZenohMode, ZenohOptions};
use spherebot_bus::{
    Client, ClientError, Clock, Command, ConnectOptions, ServeControl, ServeOptions, Status, Transport,
};
use spherebot_plant::{Inputs, Plant, Scenario, SolverSettings};

static N: AtomicU32 = AtomicU32::new(0);

struct Served {
    ctl: ServeControl,
    handle: Option<JoinHandle<()>>,
    transport: Transport,
    robot: String,
}

impl Drop for Served {
    fn drop(&mut self) {
        self.ctl.stop();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Serve one robot on a thread; a unique iceoryx2 prefix / Zenoh port per call.
fn serve(zenoh: bool, spin: bool) -> Served {
    let n = N.fetch_add(1, Ordering::SeqCst);
    let robot = format!("lockstep-{}-{n}", std::process::id());
    let transport = if zenoh {
        Transport::Zenoh(ZenohOptions {
            endpoint: format!("tcp/127.0.0.1:{}", free_port()),
            mode: ZenohMode::Peer,
            config_file: None,
        })
    } else {
        Transport::Iceoryx2 { prefix: Some(format!("sbt{}x{n}_", std::process::id())), spin }
    };
    served(transport, robot, Clock::Lockstep)
}

/// Serve `robot` over `transport` on a thread of this process.
fn served(transport: Transport, robot: String, clock: Clock) -> Served {
    let ctl = ServeControl::silent();
    let c2 = ctl.clone();
    let opts = ServeOptions { clock, ..ServeOptions::new(transport.clone(), &robot) };
    let handle = std::thread::spawn(move || spherebot_bus::serve(&opts, &c2).expect("serve"));
    Served { ctl, handle: Some(handle), transport, robot }
}

fn connect(s: &Served) -> Client {
    let mut o = ConnectOptions::new(s.transport.clone(), &s.robot);
    o.timeout = Duration::from_secs(20);
    o.resend = Duration::from_millis(100);
    Client::connect(&o).expect("connect")
}

fn inputs(k: u32) -> Inputs {
    let t = k as f64;
    Inputs::new(1.0 + 0.5 * (0.1 * t).sin(), 0.2 * (0.07 * t).cos())
}

fn dt(k: u32) -> f64 {
    [0.001, 0.0025, 0.01, 0.004][k as usize % 4]
}

fn bit_identical(zenoh: bool, spin: bool, solver: SolverSettings) {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let served = serve(zenoh, spin);
    let mut client = connect(&served);
    let r = client.reset(&sc.params, &sc.initial, &solver).expect("reset");
    let mut plant = Plant::new(sc.params, sc.initial, solver).expect("plant");
    assert_eq!(r.outputs, plant.outputs().to_array(), "initial outputs");
    for k in 0..400 {
        let s = client.step(dt(k), inputs(k)).expect("step");
        plant.step(dt(k), inputs(k)).expect("direct step");
        assert_eq!(s.seq, k as u64 + 1);
        assert_eq!(s.time.to_bits(), plant.time().to_bits(), "time at step {k}");
        let want = plant.outputs().to_array();
        for (i, (a, b)) in s.outputs.iter().zip(want.iter()).enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "output {i} at step {k}: {a} vs {b}");
        }
    }
}

#[test]
fn iceoryx2_blocking_lockstep_is_bit_identical() {
    let _w = watchdog(120, "iceoryx2 blocking");
    bit_identical(false, false, SolverSettings::default());
}

#[test]
fn iceoryx2_spin_lockstep_is_bit_identical_rk4() {
    let _w = watchdog(120, "iceoryx2 spin");
    bit_identical(false, true, SolverSettings::rk4(5e-4));
}

#[test]
fn zenoh_lockstep_is_bit_identical() {
    let _w = watchdog(120, "zenoh");
    bit_identical(true, false, SolverSettings::dopri5(1e-9, 1e-9));
}

fn protocol_faults(zenoh: bool) {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let served = serve(zenoh, false);
    let mut client = connect(&served);
    let mut plant = Plant::new(sc.params, sc.initial, sc.solver).expect("plant");
    client.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    let (id, session) = (client.id(), client.session());
    for k in 0..5 {
        client.step(0.01, inputs(k)).expect("step");
        plant.step(0.01, inputs(k)).expect("direct");
    }
    // Duplicate of the last step: the stored reply, not a second step.
    let last = Command::step(5, session, id, 0.01, inputs(4));
    let dup = client.exchange_raw(&last).expect("duplicate");
    assert_eq!(dup.status, Status::Ok as u16);
    assert_eq!(dup.time.to_bits(), plant.time().to_bits(), "duplicate must not step again");
    // Stale sequence number.
    let stale = client.exchange_raw(&Command::step(3, session, id, 0.01, inputs(0))).expect("stale");
    assert_eq!(stale.status, Status::StaleSeq as u16);
    // Out of order (skips ahead).
    let gap = client.exchange_raw(&Command::step(9, session, id, 0.01, inputs(0))).expect("gap");
    assert_eq!(gap.status, Status::SeqGap as u16);
    // Wrong session: what a controller of a restarted plant would send.
    let foreign = client.exchange_raw(&Command::step(6, session ^ 1, id, 0.01, inputs(0))).expect("foreign");
    assert_eq!(foreign.status, Status::SessionMismatch as u16);
    assert_eq!(Status::SessionMismatch.describe(), "plant restarted: state lost, reset needed");
    // Malformed over the typed transport: bad magic; bad version.
    let bad_magic = client.exchange_raw(&Command { magic: 0, seq: 6, client: id, session, ..Default::default() });
    assert_eq!(bad_magic.expect("malformed").status, Status::Malformed as u16);
    let bad_version = Command { version: 99, ..Command::step(6, session, id, 0.01, inputs(0)) };
    assert_eq!(client.exchange_raw(&bad_version).expect("version").status, Status::BadVersion as u16);
    // A plant error is reported and the state stays.
    match client.step(-1.0, inputs(0)) {
        Err(ClientError::Plant { status: Some(Status::InvalidDt), .. }) => {}
        other => panic!("expected InvalidDt, got {other:?}"),
    }
    match client.step(0.01, Inputs::new(f64::NAN, 0.0)) {
        Err(ClientError::Plant { status: Some(Status::NonFinite), .. }) => {}
        other => panic!("expected NonFinite, got {other:?}"),
    }
    // A stalling controller: the plant waits and loses no step.
    std::thread::sleep(Duration::from_millis(1500));
    let s = client.step(0.01, inputs(5)).expect("after stall");
    plant.step(0.01, inputs(5)).expect("direct");
    assert_eq!(s.time.to_bits(), plant.time().to_bits());
    assert_eq!(s.outputs, plant.outputs().to_array());
    // A second controller without a reset is told to reset; the first goes on.
    let mut other = connect(&served);
    let r = other.exchange_raw(&Command::step(1, session, other.id(), 0.01, inputs(0))).expect("other");
    assert_eq!(r.status, Status::NeedsReset as u16);
    let s = client.step(0.01, inputs(6)).expect("first goes on");
    plant.step(0.01, inputs(6)).expect("direct");
    assert_eq!(s.outputs, plant.outputs().to_array());
}

#[test]
fn iceoryx2_protocol_faults() {
    let _w = watchdog(120, "iceoryx2 faults");
    protocol_faults(false);
}

#[test]
fn zenoh_protocol_faults() {
    let _w = watchdog(120, "zenoh faults");
    protocol_faults(true);
}

#[test]
fn zenoh_malformed_bytes_get_an_error_reply() {
    use zenoh::Wait;
    let _w = watchdog(60, "zenoh malformed");
    let served = serve(true, false);
    // Wait until the plant is up (a normal client waits for its liveliness token).
    let mut client = connect(&served);
    let Transport::Zenoh(z) = &served.transport else { unreachable!() };
    let session = zenoh::open(zenoh_bus::config(z, false).expect("config")).wait().expect("open");
    for payload in [vec![1u8, 2, 3], vec![0u8; spherebot_bus::COMMAND_SIZE]] {
        let replies = session
            .get(zenoh_bus::cmd_key(&served.robot))
            .payload(payload)
            .timeout(Duration::from_secs(10))
            .wait()
            .expect("get");
        let reply = replies.recv_timeout(Duration::from_secs(10)).expect("recv").expect("a reply");
        let bytes = reply.result().expect("ok reply").payload().to_bytes().to_vec();
        let s = spherebot_bus::StateMsg::decode(&bytes).expect("state");
        assert_eq!(s.status, Status::Malformed as u16);
    }
    // The plant keeps serving.
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    client.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    client.step(0.01, inputs(0)).expect("step");
}

fn realtime(zenoh: bool) {
    let n = N.fetch_add(1, Ordering::SeqCst);
    let robot = format!("realtime-{}-{n}", std::process::id());
    let clock = Clock::Realtime { rate: 200.0 };
    let transport = if zenoh {
        Transport::Zenoh(ZenohOptions {
            endpoint: format!("tcp/127.0.0.1:{}", free_port()),
            mode: ZenohMode::Peer,
            config_file: None,
        })
    } else {
        Transport::Iceoryx2 { prefix: Some(format!("sbt{}x{n}_", std::process::id())), spin: false }
    };
    let served = served(transport, robot, clock);
    let mut client = connect(&served);
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    client.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    // A Step command only sets the held torques; the clock steps the plant.
    let r = client.step(0.01, Inputs::new(0.7, 0.0)).expect("set torques");
    assert_eq!(r.outputs[25], 0.7, "tau_drive held");
    let mut last = r.time;
    let mut seen = 0;
    let t0 = std::time::Instant::now();
    while seen < 5 {
        assert!(t0.elapsed() < Duration::from_secs(20), "no realtime publications");
        if let Some(s) = client.poll_periodic(Duration::from_millis(200)).expect("poll") {
            assert_ne!(s.flags & spherebot_bus::msg::STATE_FLAG_PERIODIC, 0);
            if seen == 0 && s.time <= r.time {
                // A tick published before the command was answered (over Zenoh
                // it comes on the subscriber, not with the reply, and may be
                // read after it): it shows the torques before the command.
                continue;
            }
            assert!(s.time > last, "time advances: {} after {last}", s.time);
            assert_eq!(s.outputs[25], 0.7);
            last = s.time;
            seen += 1;
        }
    }
    // Steps are whole clock periods.
    let periods = last / 0.005;
    assert!((periods - periods.round()).abs() < 1e-6, "time {last} is not a multiple of 1/rate");
}

#[test]
fn iceoryx2_realtime_clock_holds_torques_and_publishes() {
    let _w = watchdog(60, "iceoryx2 realtime");
    realtime(false);
}

#[test]
fn zenoh_realtime_clock_holds_torques_and_publishes() {
    let _w = watchdog(60, "zenoh realtime");
    realtime(true);
}

/// Regression: a `--spin` plant created no `command/event`
/// service (its factory was dropped with no listener attached), so a
/// controller that opens it, as the README's Python snippet does, failed.
#[test]
fn spin_plant_holds_all_four_iceoryx2_services() {
    use iceoryx2::prelude::*;
    let _w = watchdog(60, "spin services");
    let served = serve(false, true);
    // The plant is up once a client gets a reply.
    let mut client = connect(&served);
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    client.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    drop(client);
    let Transport::Iceoryx2 { prefix, .. } = &served.transport else { unreachable!() };
    let cfg = spherebot_bus::ipc::config(prefix.as_deref()).expect("config");
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("node");
    let [_, cmd_event, _, state_event] = spherebot_bus::ipc::service_names(&served.robot);
    for name in [cmd_event, state_event] {
        let service_name: ServiceName = name.as_str().try_into().expect("name");
        node.service_builder(&service_name).event().open().unwrap_or_else(|e| panic!("open {name}: {e:?}"));
    }
}

/// Regression: over iceoryx2 every controller of a robot
/// received every reply. A controller's transport now returns only replies
/// with its own `client` id (and realtime publications).
#[test]
fn iceoryx2_controller_gets_no_other_controllers_replies() {
    use spherebot_bus::ipc::IpcController;
    use spherebot_bus::transport::ControllerTransport;
    let _w = watchdog(60, "iceoryx2 foreign replies");
    let served = serve(false, false);
    let Transport::Iceoryx2 { prefix, .. } = &served.transport else { unreachable!() };
    let mut bystander = IpcController::connect(&served.robot, prefix.as_deref(), false, 0xb0b).expect("bystander");
    let mut client = connect(&served);
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    client.reset(&sc.params, &sc.initial, &sc.solver).expect("reset");
    for k in 0..5 {
        client.step(0.01, inputs(k)).expect("step");
    }
    let mut foreign = 0;
    while let Some(s) = bystander.recv(Duration::from_millis(300)).expect("recv") {
        assert_eq!(s.client, 0xb0b, "another controller's reply delivered: {s:?}");
        foreign += 1;
    }
    assert_eq!(foreign, 0);
    // Its own replies do arrive.
    bystander.send(&Command { seq: 1, session: client.session(), client: 0xb0b, ..Default::default() }).expect("send");
    let r = bystander.recv(Duration::from_secs(10)).expect("recv").expect("its own reply");
    assert_eq!((r.client, r.status), (0xb0b, Status::NeedsReset as u16));
}

/// A transport failure keeps its cause: `ClientError` → `TransportError` → the bus library's error.
#[test]
fn transport_errors_keep_their_source_chain() {
    use std::error::Error;
    let mut o =
        ConnectOptions::new(Transport::Iceoryx2 { prefix: Some("a/b/not a file name".into()), spin: false }, "chain");
    o.timeout = Duration::from_secs(1);
    let e = Client::connect(&o).err().expect("an invalid prefix is refused");
    let t = e.source().expect("ClientError has the transport error as source");
    assert!(t.to_string().contains("iceoryx2"), "{t}");
    assert!(t.source().is_some(), "the transport error has iceoryx2's error as source: {t}");
}

/// A controller transport that answers `Busy` to the first `busy` sends
/// (as a Zenoh plant with a full queue does), then Ok; counts the sends.
struct BusyThenOk {
    busy: u32,
    sent: std::sync::Arc<AtomicU32>,
    pending: Option<Command>,
}

impl spherebot_bus::transport::ControllerTransport for BusyThenOk {
    fn send(&mut self, cmd: &Command) -> Result<(), spherebot_bus::TransportError> {
        self.sent.fetch_add(1, Ordering::SeqCst);
        self.pending = Some(*cmd);
        Ok(())
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<spherebot_bus::StateMsg>, spherebot_bus::TransportError> {
        let Some(c) = self.pending.take() else {
            std::thread::sleep(timeout);
            return Ok(None);
        };
        let n = self.sent.load(Ordering::SeqCst);
        let status = if n <= self.busy { Status::Busy } else { Status::Ok };
        Ok(Some(spherebot_bus::StateMsg {
            status: status as u16,
            seq: c.seq,
            client: c.client,
            session: 9,
            ..Default::default()
        }))
    }
}

/// A Busy reply did nothing: the client re-sends the same command after
/// `resend`, backing off, and only a timeout with nothing but Busy is `ClientError::Busy`.
#[test]
fn busy_is_resent_after_the_resend_period_and_reported_after_the_timeout() {
    let _w = watchdog(60, "busy re-send");
    let sent = std::sync::Arc::new(AtomicU32::new(0));
    let ex = BusyThenOk { busy: 3, sent: sent.clone(), pending: None };
    let mut c = Client::with_transport(Box::new(ex), 5, "busy", Duration::from_secs(5), Duration::from_millis(50));
    let t0 = std::time::Instant::now();
    let r = c.exchange_raw(&Command { seq: 1, client: 5, ..Default::default() }).expect("Ok after three Busy");
    assert_eq!(r.status, Status::Ok as u16);
    assert_eq!(sent.load(Ordering::SeqCst), 4, "the same command sent again after each Busy");
    assert!(t0.elapsed() >= Duration::from_millis(150), "each re-send waits out the re-send period");

    let sent = std::sync::Arc::new(AtomicU32::new(0));
    let ex = BusyThenOk { busy: u32::MAX, sent: sent.clone(), pending: None };
    let mut c = Client::with_transport(Box::new(ex), 5, "busy", Duration::from_millis(400), Duration::from_millis(50));
    match c.exchange_raw(&Command { seq: 1, client: 5, ..Default::default() }) {
        Err(ClientError::Busy { robot, secs }) => assert_eq!((robot.as_str(), secs), ("busy", 0.4)),
        other => panic!("want ClientError::Busy, got {other:?}"),
    }
    let n = sent.load(Ordering::SeqCst);
    // Backed off: sent at 0, 50, 150 and 350 ms (then 750 ms, past the timeout).
    assert!((3..=5).contains(&n), "re-sent after 50, 100, 200 ms within 400 ms, not in a busy loop: {n}");
}

/// The back-off doubles up to 2 s, or up to the first period if that is longer.
#[test]
fn the_resend_back_off_has_a_ceiling() {
    use spherebot_bus::client::{resend_ceiling, RESEND_CEILING};
    assert_eq!(RESEND_CEILING, Duration::from_secs(2));
    assert_eq!(resend_ceiling(Duration::from_millis(200)), Duration::from_secs(2));
    assert_eq!(resend_ceiling(Duration::from_secs(5)), Duration::from_secs(5));
}

/// iceoryx2: a controller's commands are never overwritten. While the plant
/// is busy with a long Step, a controller that sends without waiting has
/// `IOX_COMMAND_BUFFER` commands delivered (each answered), and the rest
/// refused at its `send` (`TransportError::Busy`), none lost in between.
#[test]
fn iceoryx2_full_command_buffer_refuses_at_the_sender() {
    use spherebot_bus::bounds::IOX_COMMAND_BUFFER;
    use spherebot_bus::ipc::IpcController;
    use spherebot_bus::transport::ControllerTransport;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    let _w = watchdog(120, "iceoryx2 full command buffer");
    let served = serve(false, false);
    let Transport::Iceoryx2 { prefix, .. } = served.transport.clone() else { unreachable!() };
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    // The plant is up (a first controller's re-sends wait for it)...
    connect(&served).reset(&sc.params, &sc.initial, &sc.solver).expect("the plant is up");
    // ... so the owner needs no re-sends during the long Step (about 0.7 s): their replies would
    // crowd the flooder's state buffer (8, the oldest dropped first). It does need one after it:
    // the state stream is every controller's, and the flood's 8 replies, published right after
    // the owner's, can push the owner's out of its own buffer before it reads it. The re-send
    // gets the stored reply.
    let mut o = ConnectOptions::new(served.transport.clone(), &served.robot);
    o.resend = Duration::from_secs(2);
    let mut owner = Client::connect(&o).expect("connect");
    let solver = SolverSettings { max_steps: spherebot_bus::core::DEFAULT_STEP_BUDGET, ..sc.solver };
    owner.reset(&sc.params, &sc.initial, &solver).expect("reset");
    let session = owner.session();
    let (go, started) = std::sync::mpsc::channel::<()>();
    let (ready, flooder_ready) = std::sync::mpsc::channel::<()>();
    let stepped = Arc::new(AtomicBool::new(false));
    let done = stepped.clone();
    let robot = served.robot.clone();
    // The flooder, on its own thread: the long Step blocks this one.
    let flood = std::thread::spawn(move || {
        let mut flooder = IpcController::connect(&robot, prefix.as_deref(), false, 0xf100d).expect("flooder");
        ready.send(()).expect("ready");
        started.recv().expect("go");
        std::thread::sleep(Duration::from_millis(100));
        let (mut delivered, mut refused) = (Vec::new(), 0);
        for seq in 1..=4 * IOX_COMMAND_BUFFER as u64 {
            match flooder.send(&Command { seq, session, client: 0xf100d, ..Default::default() }) {
                Ok(()) => delivered.push(seq),
                Err(spherebot_bus::TransportError::Busy { capacity, .. }) => {
                    assert_eq!(capacity, IOX_COMMAND_BUFFER);
                    refused += 1
                }
                Err(e) => panic!("send: {e}"),
            }
        }
        assert!(!done.load(Ordering::SeqCst), "the plant was still busy with the long Step during the flood");
        // Each delivered command is answered (NeedsReset: not the run's owner), in order.
        let mut answered = Vec::new();
        while answered.len() < delivered.len() {
            let s = flooder.recv(Duration::from_secs(10)).expect("recv").expect("a reply to each delivered command");
            assert_eq!(s.status, Status::NeedsReset as u16);
            answered.push(s.seq);
        }
        (delivered, refused, answered)
    });
    flooder_ready.recv().expect("the flooder is connected");
    go.send(()).expect("go");
    let long = owner.step(1e6, Inputs::new(1.0, 0.0));
    stepped.store(true, Ordering::SeqCst);
    assert!(
        matches!(long, Err(ClientError::Plant { status: Some(Status::TooManySteps), .. })),
        "the long Step: {long:?}"
    );
    let (delivered, refused, answered) = flood.join().expect("flooder");
    assert_eq!(delivered.len(), IOX_COMMAND_BUFFER, "the buffer took exactly its capacity");
    assert_eq!(refused, 3 * IOX_COMMAND_BUFFER);
    assert_eq!(answered, delivered);
}

/// Zenoh: a plant whose request queue is full answers each further query
/// at once, from Zenoh's receive task, with `Busy` (the query's seq and
/// client, the plant's session, `detail` = the capacity); the queued ones
/// are answered by the plant when its long Step ends. Every query gets
/// exactly one reply.
#[test]
fn zenoh_full_queue_answers_busy_at_once() {
    use spherebot_bus::bounds::ZENOH_ROBOT_QUEUE;
    use spherebot_bus::zenoh_bus::{cmd_key, ZenohController};
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    use zenoh::Wait;
    let _w = watchdog(120, "zenoh full queue");
    let served = serve(true, false);
    let Transport::Zenoh(z) = served.transport.clone() else { unreachable!() };
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    // No re-sends of the long Step (each would be one more query in the queue).
    let mut o = ConnectOptions::new(served.transport.clone(), &served.robot);
    o.resend = Duration::from_secs(30);
    let mut owner = Client::connect(&o).expect("connect");
    let solver = SolverSettings { max_steps: spherebot_bus::core::DEFAULT_STEP_BUDGET, ..sc.solver };
    owner.reset(&sc.params, &sc.initial, &solver).expect("reset");
    let session = owner.session();
    let (go, started) = std::sync::mpsc::channel::<()>();
    let (ready, flooder_ready) = std::sync::mpsc::channel::<()>();
    let stepped = Arc::new(AtomicBool::new(false));
    let done = stepped.clone();
    let key = cmd_key(&served.robot);
    let flood = std::thread::spawn(move || {
        let s = ZenohController::open(&z, Duration::from_secs(10)).expect("session");
        let get = |client: u64| {
            let cmd = Command { seq: 1, session, client, ..Default::default() };
            s.get(&key).payload(cmd.encode().to_vec()).timeout(Duration::from_secs(30)).wait().expect("get")
        };
        // Until the queryable is reached (declarations take a moment to arrive).
        while get(0x1).recv_timeout(Duration::from_secs(1)).ok().flatten().is_none() {}
        ready.send(()).expect("ready");
        started.recv().expect("go");
        std::thread::sleep(Duration::from_millis(100));
        let n = 4 * ZENOH_ROBOT_QUEUE as u64;
        let pending: Vec<_> = (0..n).map(|k| (0x100 + k, get(0x100 + k))).collect();
        assert!(!done.load(Ordering::SeqCst), "the plant was still busy with the long Step during the flood");
        let mut busy = 0;
        for (client, rx) in pending {
            let replies: Vec<_> = rx.iter().collect();
            assert_eq!(replies.len(), 1, "client {client:x}: exactly one reply");
            let bytes = replies[0].result().expect("an Ok reply").payload().to_bytes().to_vec();
            let r = spherebot_bus::StateMsg::decode(&bytes).expect("a State");
            assert_eq!((r.seq, r.client, r.session), (1, client, session));
            match r.status() {
                Some(Status::Busy) => {
                    assert_eq!((r.detail, r.time), (ZENOH_ROBOT_QUEUE as u32, 0.0));
                    busy += 1
                }
                Some(Status::NeedsReset) => {}
                other => panic!("client {client:x}: {other:?}"),
            }
        }
        (n, busy)
    });
    flooder_ready.recv().expect("the flooder reaches the plant");
    go.send(()).expect("go");
    let long = owner.step(1e6, Inputs::new(1.0, 0.0));
    stepped.store(true, Ordering::SeqCst);
    assert!(
        matches!(long, Err(ClientError::Plant { status: Some(Status::TooManySteps), .. })),
        "the long Step: {long:?}"
    );
    let (n, busy) = flood.join().expect("flooder");
    assert_eq!(busy, n - ZENOH_ROBOT_QUEUE as u64, "the queue took exactly its capacity, the rest were Busy");
}
