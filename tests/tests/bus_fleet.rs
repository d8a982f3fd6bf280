//! Batched lockstep over both transports, the fleet plant
//! served in-process on a thread: bit-identical to N independent `Plant`s,
//! a failing robot reports its own status while the others step on, the
//! fleet protocol's answers to duplicate, stale, foreign-session, wrong-size
//! and malformed commands, and per-robot resets. Every test runs under a
//! watchdog; unique iceoryx2 prefixes, Zenoh on a free loopback port.

use std::sync::atomic::{AtomicU32, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use spherebot_bus::msg::{FleetCommand, FleetKind, FleetStateMsg, RobotInput, FLEET_FORMAT_VERSION};
use spherebot_bus::serve::{serve_fleet, Server};
use spherebot_bus::zenoh_bus::{self, ZenohMode, ZenohOptions};
use spherebot_bus::{ClientError, ConnectOptions, FleetClient, ServeControl, ServeOptions, Status, Transport};
use spherebot_plant::{InitialConditions, Inputs, Plant, Scenario, SolverSettings};
use spherebot_tests::{free_port, watchdog};

static N: AtomicU32 = AtomicU32::new(0);

struct Served {
    ctl: ServeControl,
    handle: Option<JoinHandle<()>>,
    transport: Transport,
    fleet: String,
}

impl Drop for Served {
    fn drop(&mut self) {
        self.ctl.stop();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn transport(zenoh: bool, spin: bool) -> Transport {
    let n = N.fetch_add(1, Ordering::SeqCst);
    if zenoh {
        Transport::Zenoh(ZenohOptions {
            endpoint: format!("tcp/127.0.0.1:{}", free_port()),
            mode: ZenohMode::Peer,
            config_file: None,
        })
    } else {
        Transport::Iceoryx2 { prefix: Some(format!("sbf{}x{n}_", std::process::id())), spin }
    }
}

fn serve(zenoh: bool, spin: bool) -> Served {
    let t = transport(zenoh, spin);
    let fleet = format!("fleet-{}-{}", std::process::id(), N.fetch_add(1, Ordering::SeqCst));
    let ctl = ServeControl::silent();
    let (c2, o) = (ctl.clone(), ServeOptions::new(t.clone(), &fleet));
    let handle = std::thread::spawn(move || serve_fleet(&o, Server::Plant, 0, &c2).expect("serve fleet"));
    Served { ctl, handle: Some(handle), transport: t, fleet }
}

fn connect(s: &Served) -> FleetClient {
    let mut o = ConnectOptions::new(s.transport.clone(), &s.fleet);
    o.timeout = Duration::from_secs(20);
    o.resend = Duration::from_millis(100);
    FleetClient::connect(&o).expect("connect")
}

fn inputs(i: usize, k: usize) -> Inputs {
    let t = k as f64;
    Inputs::new(1.0 + 0.5 * (0.1 * t + i as f64).sin(), 0.2 * (0.07 * t + 0.3 * i as f64).cos())
}

fn init(i: usize) -> InitialConditions {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    InitialConditions { lean0: sc.initial.lean0 + 0.02 * i as f64, heading0: 0.1 * i as f64, ..sc.initial }
}

/// N robots, each reset with its own initial conditions (ResetRobots), stepped
/// 300 times with varying dt: every entry bit-identical to its own `Plant`.
fn bit_identical(zenoh: bool, spin: bool, robots: usize) {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let solver = SolverSettings::rk4(1e-3);
    let served = serve(zenoh, spin);
    let mut c = connect(&served);
    let s = c.reset(robots, &sc.params, &sc.initial, &solver, &[]).expect("reset");
    assert_eq!(s.len(), robots);
    let mut plants: Vec<Plant> = Vec::new();
    for i in 0..robots {
        let s = c.reset_robots(i, &sc.params, &init(i), &solver, &[Inputs::default()]).expect("reset robot");
        assert_eq!(s[i].time, 0.0);
        plants.push(Plant::new(sc.params, init(i), solver).expect("plant"));
    }
    let st = c.states();
    for (i, p) in plants.iter().enumerate() {
        assert_eq!(st[i].outputs, p.outputs().to_array(), "initial outputs of robot {i}");
    }
    let dts = [0.001, 0.0025, 0.004];
    for k in 0..300 {
        let u: Vec<Inputs> = (0..robots).map(|i| inputs(i, k)).collect();
        let dt = dts[k % 3];
        c.step(dt, &u).expect("step");
        assert_eq!(c.header().seq, robots as u64 + k as u64 + 1);
        let s = c.states();
        for (i, p) in plants.iter_mut().enumerate() {
            let rep = p.step(dt, u[i]).expect("direct step");
            assert_eq!(s[i].status, Status::Ok as u16, "robot {i} step {k}");
            assert_eq!(s[i].internal_steps, rep.internal_steps);
            assert_eq!(s[i].time.to_bits(), p.time().to_bits(), "time, robot {i} step {k}");
            for (j, (a, b)) in s[i].outputs.iter().zip(p.outputs().to_array().iter()).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "output {j} of robot {i} at step {k}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn iceoryx2_fleet_is_bit_identical_to_separate_plants() {
    let _w = watchdog(180, "iceoryx2 fleet bit-identical");
    bit_identical(false, false, 24);
}

#[test]
fn iceoryx2_spin_fleet_is_bit_identical_to_separate_plants() {
    let _w = watchdog(180, "iceoryx2 spin fleet bit-identical");
    bit_identical(false, true, 200);
}

#[test]
fn zenoh_fleet_is_bit_identical_to_separate_plants() {
    let _w = watchdog(180, "zenoh fleet bit-identical");
    bit_identical(true, false, 24);
}

/// A robot with a non-finite torque and one whose integrator gives up each
/// report their own status and keep their state; the others step on, and
/// match their own plants.
fn failing_robot(zenoh: bool) {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let solver = SolverSettings::rk4(1e-3);
    let served = serve(zenoh, false);
    let mut c = connect(&served);
    let robots = 8;
    c.reset(robots, &sc.params, &sc.initial, &solver, &[]).expect("reset");
    // Robot 3 may take one internal step: a 10 ms step needs ten.
    let tight = SolverSettings { max_steps: 1, ..solver };
    c.reset_robots(3, &sc.params, &sc.initial, &tight, &[Inputs::default()]).expect("reset robot 3");
    let mut plants = vec![Plant::new(sc.params, sc.initial, solver).expect("plant"); robots];
    let mut u: Vec<Inputs> = (0..robots).map(|i| inputs(i, 0)).collect();
    u[5] = Inputs::new(1.0, f64::NAN);
    let s = c.step(0.01, &u).expect("the fleet step is carried out").to_vec();
    assert_eq!(s[3].status, Status::TooManySteps as u16);
    assert_eq!(s[3].time, 0.0, "robot 3 kept its state");
    assert_eq!((s[5].status, s[5].detail, s[5].time), (Status::NonFinite as u16, 35, 0.0), "tau_steer is field 35");
    for i in (0..robots).filter(|i| *i != 3 && *i != 5) {
        plants[i].step(0.01, u[i]).expect("direct");
        assert_eq!(s[i].status, Status::Ok as u16, "robot {i}");
        assert_eq!(s[i].outputs, plants[i].outputs().to_array(), "robot {i} stepped as if alone");
    }
    // Next step robot 5 is valid again, robot 3 still fails; the others go on.
    u[5] = inputs(5, 1);
    let s = c.step(0.01, &u).expect("step");
    assert_eq!(s[5].status, Status::Ok as u16);
    assert_eq!(s[3].status, Status::TooManySteps as u16);
    assert!((s[0].time - 0.02).abs() < 1e-12 && (s[5].time - 0.01).abs() < 1e-12);
}

#[test]
fn iceoryx2_failing_robot_does_not_disturb_the_others() {
    let _w = watchdog(120, "iceoryx2 fleet failing robot");
    failing_robot(false);
}

#[test]
fn zenoh_failing_robot_does_not_disturb_the_others() {
    let _w = watchdog(120, "zenoh fleet failing robot");
    failing_robot(true);
}

/// Duplicates, stale and skipping seqs, foreign sessions, wrong fleet sizes,
/// a bad version, an invalid dt and a bad reset: each gets its defined answer.
fn fleet_faults(zenoh: bool) {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let solver = SolverSettings::rk4(1e-3);
    let served = serve(zenoh, false);
    let mut c = connect(&served);
    let e = |r: Result<&[spherebot_bus::msg::RobotStateMsg], ClientError>| match r {
        Err(ClientError::Fleet { status, detail, value, .. }) => (status, detail, value),
        other => panic!("expected a fleet error, got {other:?}"),
    };
    assert!(matches!(c.step(0.01, &[]), Err(ClientError::NoRun)));
    let mut bad = sc.params;
    bad.l = 10.0; // l >= R
    let (status, _, value) = e(c.reset(4, &bad, &sc.initial, &solver, &[]));
    assert_eq!((status, value), (Some(Status::BadReset), 10.0));
    let (status, detail, _) = e(c.reset(0, &sc.params, &sc.initial, &solver, &[]));
    assert_eq!((status, detail), (Some(Status::FleetSize), spherebot_bus::msg::MAX_FLEET_ROBOTS));
    c.reset(4, &sc.params, &sc.initial, &solver, &[]).expect("reset");
    let (session, id) = (c.session(), c.id());
    let u = vec![RobotInput::new(Inputs::new(1.0, 0.0)); 4];
    let step = |seq: u64| FleetCommand {
        kind: FleetKind::Step as u16,
        seq,
        session,
        client: id,
        robots: 4,
        dt: 0.01,
        ..Default::default()
    };
    let a = *c.exchange_raw(&step(1), &u).expect("step 1");
    assert_eq!((a.status, a.count, a.robots), (Status::Ok as u16, 4, 4));
    let first = c.states().to_vec();
    let d = *c.exchange_raw(&step(1), &u).expect("duplicate");
    assert_eq!(d, a, "a duplicate gets the stored reply");
    assert_eq!(c.states(), &first[..], "and the same entries: not stepped twice");
    let st: FleetStateMsg = *c.exchange_raw(&step(0), &u).expect("stale");
    assert_eq!((st.status, st.value, st.count), (Status::StaleSeq as u16, 1.0, 0));
    assert_eq!(c.exchange_raw(&step(3), &u).expect("gap").status, Status::SeqGap as u16);
    let r = *c.exchange_raw(&step(2), &u[..3]).expect("short");
    assert_eq!((r.status, r.detail, r.value), (Status::FleetSize as u16, 4, 3.0), "three entries for four robots");
    let r = *c.exchange_raw(&FleetCommand { robots: 5, ..step(3) }, &u).expect("size");
    assert_eq!((r.status, r.detail, r.value), (Status::FleetSize as u16, 4, 5.0));
    let r = *c.exchange_raw(&FleetCommand { dt: -1.0, ..step(4) }, &u).expect("dt");
    assert_eq!((r.status, r.value), (Status::InvalidDt as u16, -1.0));
    let r = *c.exchange_raw(&FleetCommand { version: FLEET_FORMAT_VERSION + 1, ..step(5) }, &u).expect("version");
    assert_eq!((r.status, r.detail), (Status::BadVersion as u16, FLEET_FORMAT_VERSION as u32 + 1));
    let r = *c.exchange_raw(&FleetCommand { kind: 99, ..step(5) }, &u).expect("kind");
    assert_eq!((r.status, r.detail, r.value), (Status::Malformed as u16, 6, 99.0), "offset of kind, the kind");
    let r = *c.exchange_raw(&FleetCommand { flags: 3, ..step(5) }, &u).expect("flags");
    assert_eq!((r.status, r.detail, r.value), (Status::Malformed as u16, 8, 3.0), "a reserved field must be 0");
    let r = *c.exchange_raw(&FleetCommand { session: session ^ 1, ..step(5) }, &u).expect("session");
    assert_eq!(r.status, Status::SessionMismatch as u16);
    // The run goes on after all of that, at the next seq.
    let r = *c.exchange_raw(&step(5), &u).expect("step 5");
    assert_eq!(r.status, Status::Ok as u16);
    assert!((c.states()[0].time - 0.02).abs() < 1e-12);
}

#[test]
fn iceoryx2_fleet_protocol_faults() {
    let _w = watchdog(120, "iceoryx2 fleet faults");
    fleet_faults(false);
}

#[test]
fn zenoh_fleet_protocol_faults() {
    let _w = watchdog(120, "zenoh fleet faults");
    fleet_faults(true);
}

#[test]
fn zenoh_malformed_fleet_bytes_get_an_error_reply() {
    use zenoh::Wait;
    let _w = watchdog(60, "zenoh fleet malformed");
    let served = serve(true, false);
    let mut c = connect(&served);
    let Transport::Zenoh(z) = &served.transport else { unreachable!() };
    let session = zenoh::open(zenoh_bus::config(z, false).expect("config")).wait().expect("open");
    let mut long = Vec::new();
    FleetCommand::default().encode_into(&[RobotInput::default(); 2], &mut long);
    long.push(0); // one byte more than the header's count announces
    for payload in [vec![1u8, 2, 3], vec![0u8; spherebot_bus::msg::FLEET_COMMAND_SIZE], long] {
        let replies = session
            .get(zenoh_bus::fleet_key(&served.fleet))
            .payload(payload)
            .timeout(Duration::from_secs(10))
            .wait()
            .expect("get");
        let reply = replies.recv_timeout(Duration::from_secs(10)).expect("recv").expect("a reply");
        let bytes = reply.result().expect("ok reply").payload().to_bytes().to_vec();
        let s = FleetStateMsg::decode_into(&bytes, &mut Vec::new()).expect("fleet state");
        assert_eq!((s.status, s.count), (Status::Malformed as u16, 0));
    }
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    c.reset(2, &sc.params, &sc.initial, &sc.solver, &[]).expect("the plant keeps serving");
    c.step(0.01, &[Inputs::new(1.0, 0.0); 2]).expect("step");
}

/// A fleet plant that restarts: the controller's next step says so.
#[test]
fn iceoryx2_restarted_fleet_plant_is_reported() {
    let _w = watchdog(120, "iceoryx2 fleet restart");
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let t = transport(false, false);
    let fleet = format!("fleet-restart-{}", std::process::id());
    let start = || {
        let ctl = ServeControl::silent();
        let (c2, o) = (ctl.clone(), ServeOptions::new(t.clone(), &fleet));
        let h = std::thread::spawn(move || serve_fleet(&o, Server::Plant, 0, &c2).expect("serve fleet"));
        Served { ctl, handle: Some(h), transport: t.clone(), fleet: fleet.clone() }
    };
    let served = start();
    let mut c = connect(&served);
    c.reset(3, &sc.params, &sc.initial, &sc.solver, &[]).expect("reset");
    c.step(0.01, &[Inputs::new(1.0, 0.0); 3]).expect("step");
    drop(served);
    let _again = start();
    match c.step(0.01, &[Inputs::new(1.0, 0.0); 3]) {
        Err(ClientError::PlantRestarted { .. }) => {}
        other => panic!("expected PlantRestarted, got {other:?}"),
    }
    c.reset(3, &sc.params, &sc.initial, &sc.solver, &[]).expect("a reset starts a new run");
    c.step(0.01, &[Inputs::new(1.0, 0.0); 3]).expect("step");
}
