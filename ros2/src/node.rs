//! The plant as a ROS 2 node in rmw_zenoh's wire
//! format (Jazzy and later). One Zenoh session in peer mode connecting to
//! the given endpoint (a router `rmw_zenohd` at `tcp/localhost:7447`, or
//! another peer), the node's and every entity's liveliness token, topic
//! publications with the 33-byte attachment, the effort-command
//! subscription, the simulation_interfaces 2.1.0 services as queryables,
//! and its `SimulateSteps` action (three services, two topics; the goals'
//! bookkeeping in `node/goals.rs`), whose goals run in StepSimulation's chunks.
//!
//! Why not a layer-4 [`spherebot_bus::transport::PlantTransport`]: that interface
//! carries the bus protocol's `Command` → `StateMsg` (one reply per command,
//! resets with parameters in the command). A ROS 2 node has no such pairs:
//! torques arrive on a subscription and are held, steps come from
//! `StepSimulation` (N steps, topics published after each), resets carry
//! only a scope, and the node has a simulation state (paused/playing). So
//! the node drives the plant library directly, and reuses the Zenoh
//! transport's session configuration ([`spherebot_bus::zenoh_bus::config`]). Every
//! formatting rule (key expressions, tokens, GIDs, attachment, CDR, the
//! messages) is a pure function of `spherebot-ros2`.
//!
//! Zenoh's callbacks only forward the bytes and queries into one channel;
//! decoding, physics and logging happen on the node's own thread.

use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::mapping::{self, Frames, PlantSample};
use crate::msgs::{
    CancelGoalRequest, CancelGoalResponse, Clock, GetSimulationStateResponse, GetSimulatorFeaturesResponse, GoalInfo,
    GoalStatus, GoalStatusArray, Imu, JointState, Odometry, ResetSimulationRequest, ResetSimulationResponse,
    SetSimulationStateRequest, SetSimulationStateResponse, SimResult, SimulateStepsFeedback,
    SimulateStepsFeedbackMessage, SimulateStepsGetResultRequest, SimulateStepsGetResultResponse, SimulateStepsResult,
    SimulateStepsSendGoalRequest, SimulateStepsSendGoalResponse, SimulationState, SimulatorFeatures,
    StepSimulationRequest, StepSimulationResponse, StringMsg, TfMessage, Time,
};
use crate::rmw_zenoh::{self, Attachment, EntityKind, NodeInfo, Qos, TypeInfo};
use crate::{Message, Registry};
use spherebot_plant::{Inputs, Plant, Scenario};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::query::{Query, Queryable};
use zenoh::{Session, Wait};

use spherebot_bus::serve::ServeControl;
use spherebot_bus::transport::TransportError;
use spherebot_bus::zenoh_bus::{config, ZenohMode, ZenohOptions};

mod goals;
use goals::{Goals, Lookup};
pub use goals::{FEEDBACK_PERIOD, RESULT_KEEP, RESULT_RETENTION, WAITING_RESULTS};

/// The node's name (it lives in the namespace `/NAME`).
pub const NODE_NAME: &str = "spherebot_plant";

/// How often `robot_description` and `tf_static` are re-published (they
/// are volatile here: no zenoh-ext advanced publisher cache), wall clock.
pub const LATCH_PERIOD: Duration = Duration::from_secs(1);

/// What `spherebot serve --transport ros2` serves.
#[derive(Debug, Clone)]
pub struct Ros2Options {
    /// The Zenoh session: peer (connect to `endpoint`) or client (router at `endpoint`).
    pub zenoh: ZenohOptions,
    /// Robot name = the node's namespace `/NAME` and the frame prefix.
    pub robot: String,
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u32,
    /// Parameters, initial conditions and solver of every (re)set.
    pub scenario: Scenario,
    /// One simulation step, s.
    pub step: f64,
    /// Start playing at wall-clock rate (`--clock realtime`) instead of paused.
    pub realtime: bool,
}

/// Why the node failed.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    /// Zenoh failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// An interface definition or type hash could not be made (a bug).
    #[error("ROS 2 interface")]
    Idl(#[from] crate::IdlError),
    /// Bad robot name or non-finite output.
    #[error("ROS 2 message")]
    Mapping(#[from] crate::MappingError),
    /// The scenario's plant could not be built.
    #[error("building the plant")]
    Build(#[from] spherebot_plant::BuildError),
    /// `--step` not finite and > 0.
    #[error("--step must be finite and > 0 s, got {0}")]
    Step(f64),
}

fn zerr(op: impl Into<String>) -> impl FnOnce(zenoh::Error) -> TransportError {
    TransportError::bus("zenoh", op)
}

fn now_ns() -> i64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as i64).unwrap_or(0)
}

/// One rmw_zenoh publisher: its key, token, GID and sequence counter.
struct Pub {
    publisher: Publisher<'static>,
    gid: [u8; 16],
    seq: i64,
    _token: LivelinessToken,
}

impl Pub {
    fn put(&mut self, payload: Vec<u8>) -> Result<(), TransportError> {
        self.seq += 1;
        let att = Attachment { sequence_number: self.seq, source_timestamp: now_ns(), gid: self.gid };
        self.publisher.put(payload).attachment(att.to_bytes().to_vec()).wait().map_err(zerr("publish"))
    }
}

/// The five simulation_interfaces services and the action's three.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Srv {
    Features,
    Step,
    GetState,
    SetState,
    Reset,
    SendGoal,
    CancelGoal,
    GetResult,
}

/// The `SimulateSteps` action's name in the node's namespace (`/NAME/simulate_steps`),
/// named as the `step_simulation` service is.
pub const ACTION_NAME: &str = "simulate_steps";

/// The action's endpoints under `/NAME/simulate_steps/`: (name, what, type),
/// "service" or "topic".
pub const ACTION_ENDPOINTS: [(&str, &str, &str); 5] = [
    ("_action/send_goal", "service", "simulation_interfaces/action/SimulateSteps_SendGoal"),
    ("_action/cancel_goal", "service", "action_msgs/srv/CancelGoal"),
    ("_action/get_result", "service", "simulation_interfaces/action/SimulateSteps_GetResult"),
    ("_action/feedback", "topic", "simulation_interfaces/action/SimulateSteps_FeedbackMessage"),
    ("_action/status", "topic", "action_msgs/msg/GoalStatusArray"),
];

enum Event {
    /// Effort commands are waiting in the [`Inbox`].
    Commands,
    Service(Srv, Query),
}

/// The depth the effort-command subscription announces (KEEP_LAST): at most
/// this many commands wait; a newer one drops the oldest.
pub const COMMAND_DEPTH: usize = 10;

/// An effort command longer than this is dropped unread (a `Float64MultiArray`
/// of two values is under 100 bytes), so that a flood of large samples holds
/// at most [`COMMAND_DEPTH`] × this many bytes.
pub const MAX_COMMAND_BYTES: usize = 64 * 1024;

/// At most this many service requests wait; one more is answered at once
/// with `RESULT_OPERATION_FAILED` ("busy"), never dropped.
pub const SERVICE_QUEUE: usize = 64;

/// A `StepSimulation` runs in chunks of at most this much wall time (or one
/// step, if a step takes longer); between chunks the node answers every
/// waiting request and checks for a stop.
pub const STEP_CHUNK: Duration = Duration::from_millis(2);

/// The longest the idle node waits before it checks for a stop (SIGTERM).
const STOP_POLL: Duration = Duration::from_millis(20);

/// The effort commands waiting, oldest first, at most [`COMMAND_DEPTH`].
#[derive(Default)]
struct Inbox {
    commands: std::collections::VecDeque<Vec<u8>>,
    /// Dropped for the depth (oldest first) and for their size.
    dropped_old: u64,
    dropped_large: u64,
}

type SharedInbox = std::sync::Arc<std::sync::Mutex<Inbox>>;

fn lock(inbox: &SharedInbox) -> std::sync::MutexGuard<'_, Inbox> {
    inbox.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A `StepSimulation` or a `SimulateSteps` goal being carried out, in chunks
/// between other requests.
struct Stepping {
    origin: Origin,
    total: u64,
    done: u64,
}

/// Who asked for the steps.
enum Origin {
    /// A `StepSimulation` request, answered when the steps end.
    Service(Query),
    /// The action's running goal (in [`Action::goals`]).
    Goal,
}

impl Stepping {
    fn what(&self) -> &'static str {
        match self.origin {
            Origin::Service(_) => "StepSimulation",
            Origin::Goal => "SimulateSteps goal",
        }
    }
}

/// The action server: its two topics and its goals.
struct Action {
    feedback: Pub,
    status: Pub,
    goals: Goals<Query>,
}

/// The graph part: node info and the entity counter.
struct Graph<'a> {
    session: &'a Session,
    reg: Registry,
    node: NodeInfo,
    next_id: u64,
}

impl Graph<'_> {
    fn token(&mut self, kind: EntityKind, name: &str, ty: &TypeInfo, qos: &Qos) -> Result<String, TransportError> {
        self.next_id += 1;
        Ok(self.node.entity_token(self.next_id, kind, name, ty, qos))
    }

    fn declare_token(&self, key: &str) -> Result<LivelinessToken, TransportError> {
        self.session.liveliness().declare_token(key.to_string()).wait().map_err(zerr(format!("declare token {key}")))
    }

    fn publisher(&mut self, name: &str, type_name: &str, qos: Qos) -> Result<Pub, Ros2Error> {
        let ty = TypeInfo::of(&self.reg, type_name)?;
        let key = rmw_zenoh::data_key_expr(self.node.domain_id, name, &ty);
        let token = self.token(EntityKind::Publisher, name, &ty, &qos)?;
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            // Not express: the step's five publications and the service reply
            // leave in one batch (one write, one wake-up of the receiver);
            // express sent each alone, 3.7–5.8× the Zenoh transport's round trip
            // (tests/python/bench_ros2_rtt.py). rmw_zenoh does not set express either.
            .express(false)
            .wait()
            .map_err(zerr(format!("declare publisher {key}")))?;
        let gid = rmw_zenoh::gid(&token);
        Ok(Pub { publisher, gid, seq: 0, _token: self.declare_token(&token)? })
    }
}

/// All topics of one robot.
struct Topics {
    frames: Frames,
    radius: f64,
    tf: Pub,
    tf_static: Pub,
    odom: Pub,
    joint_states: Pub,
    imu: Pub,
    clock: Pub,
    robot_description: Pub,
    urdf: String,
}

impl Topics {
    fn publish(&mut self, plant: &Plant) -> Result<(), Ros2Error> {
        let s = PlantSample::from_outputs(plant.time(), &plant.outputs(), self.radius);
        // Build every message first: a non-finite output publishes nothing.
        let clock = mapping::clock(s.t)?.to_cdr();
        let tf = mapping::tf(&s, &self.frames)?.to_cdr();
        let odom = mapping::odom(&s, &self.frames)?.to_cdr();
        let js = mapping::joint_states(&s, &self.frames)?.to_cdr();
        let imu = mapping::imu(&s, &self.frames)?.to_cdr();
        self.clock.put(clock)?;
        self.tf.put(tf)?;
        self.joint_states.put(js)?;
        self.imu.put(imu)?;
        // odom last: a client that waits for odom has every topic of the step.
        self.odom.put(odom)?;
        Ok(())
    }

    fn publish_latched(&mut self, t: f64) -> Result<(), Ros2Error> {
        let stamp = mapping::ros_time(t)?;
        self.tf_static.put(mapping::tf_static(&self.frames, stamp).to_cdr())?;
        self.robot_description.put(StringMsg { data: self.urdf.clone() }.to_cdr())?;
        Ok(())
    }
}

/// The simulation: the plant, the held torques, the state.
struct Sim<'a> {
    scenario: &'a Scenario,
    step: f64,
    plant: Plant,
    torques: Inputs,
    state: u8,
    steps: u64,
}

impl Sim<'_> {
    fn reset(&mut self) -> Result<(), spherebot_plant::BuildError> {
        let s = self.scenario;
        self.plant = Plant::new(s.params, s.initial, s.solver)?;
        self.torques = Inputs::new(0.0, 0.0);
        Ok(())
    }

    fn one_step(&mut self) -> Result<(), String> {
        self.plant.step(self.step, self.torques).map(|_| ()).map_err(|e| {
            let mut m = e.to_string();
            let mut src = std::error::Error::source(&e);
            while let Some(c) = src {
                m.push_str(": ");
                m.push_str(&c.to_string());
                src = c.source();
            }
            m
        })?;
        self.steps += 1;
        Ok(())
    }
}

fn ok() -> SimResult {
    SimResult { result: SimResult::OK, error_message: String::new() }
}

fn fail(code: u8, msg: impl Into<String>) -> SimResult {
    SimResult { result: code, error_message: msg.into() }
}

/// Serve robot `o.robot` as a ROS 2 node until `ctl` says stop or a client
/// sets the simulation state to QUITTING.
pub fn serve_ros2(o: &Ros2Options, ctl: &ServeControl) -> Result<(), Ros2Error> {
    if !(o.step.is_finite() && o.step > 0.0) {
        return Err(Ros2Error::Step(o.step));
    }
    let frames = Frames::new(&o.robot)?;
    let mut cfg = config(&o.zenoh, false)?;
    if o.zenoh.config_file.is_none() && o.zenoh.mode == ZenohMode::Peer {
        // Like rmw_zenoh's default peer config (`tcp/localhost:0`): listen on a
        // loopback port so that other peers learn of it (gossip) and connect
        // directly; peers do not route for each other.
        cfg.insert_json5("listen/endpoints", "[\"tcp/127.0.0.1:0\"]").map_err(zerr("config listen/endpoints"))?;
    }
    let session = zenoh::open(cfg).wait().map_err(zerr("open session"))?;
    let reg = Registry::builtin()?;
    let node = NodeInfo {
        domain_id: o.domain_id,
        session_id: session.zid().to_string(),
        node_id: 0,
        enclave: String::new(),
        namespace: format!("/{}", o.robot),
        name: NODE_NAME.into(),
    };
    let mut g = Graph { session: &session, reg, node, next_id: 0 };
    let _node_token = g.declare_token(&g.node.node_token())?;
    let ns = |s: &str| format!("/{}/{s}", o.robot);
    let q10 = Qos::default_depth(10);
    let q1 = Qos::default_depth(1);
    let topics = Topics {
        radius: o.scenario.params.R,
        tf: g.publisher(&ns("tf"), TfMessage::TYPE_NAME, Qos::default_depth(100))?,
        tf_static: g.publisher(&ns("tf_static"), TfMessage::TYPE_NAME, q1)?,
        odom: g.publisher(&ns("odom"), Odometry::TYPE_NAME, q10)?,
        joint_states: g.publisher(&ns("joint_states"), JointState::TYPE_NAME, q10)?,
        imu: g.publisher(&ns("imu"), Imu::TYPE_NAME, q10)?,
        clock: g.publisher("/clock", Clock::TYPE_NAME, q10)?,
        robot_description: g.publisher(&ns("robot_description"), StringMsg::TYPE_NAME, q1)?,
        urdf: crate::urdf::urdf(&o.robot, &o.scenario.params)?,
        frames,
    };

    // The action's topics: feedback as rclcpp's default, status volatile
    // KEEP_LAST 1 (rcl_action's is TRANSIENT_LOCAL; see tf_static).
    let action = Action {
        feedback: g.publisher(&ns(&format!("{ACTION_NAME}/{}", ACTION_ENDPOINTS[3].0)), ACTION_ENDPOINTS[3].2, q10)?,
        status: g.publisher(&ns(&format!("{ACTION_NAME}/{}", ACTION_ENDPOINTS[4].0)), ACTION_ENDPOINTS[4].2, q1)?,
        goals: Goals::default(),
    };

    let (tx, rx) = mpsc::sync_channel::<Event>(SERVICE_QUEUE);
    // The effort-command subscription: a KEEP_LAST ring of COMMAND_DEPTH, then a wake-up.
    let cmd_name = ns("effort_controller/commands");
    let cmd_ty = TypeInfo::of(&g.reg, "std_msgs/msg/Float64MultiArray")?;
    let cmd_key = rmw_zenoh::data_key_expr(o.domain_id, &cmd_name, &cmd_ty);
    let inbox = SharedInbox::default();
    let (txc, sub_inbox) = (tx.clone(), inbox.clone());
    let _sub: Subscriber<()> = session
        .declare_subscriber(cmd_key.clone())
        .callback(move |s| {
            let payload = s.payload();
            let mut b = lock(&sub_inbox);
            if payload.len() > MAX_COMMAND_BYTES {
                b.dropped_large += 1;
                return;
            }
            if b.commands.len() == COMMAND_DEPTH {
                b.commands.pop_front();
                b.dropped_old += 1;
            }
            b.commands.push_back(payload.to_bytes().to_vec());
            drop(b);
            // A full queue already wakes the node; the commands wait in the inbox.
            let _ = txc.try_send(Event::Commands);
        })
        .wait()
        .map_err(zerr(format!("declare subscriber {cmd_key}")))?;
    let tok = g.token(EntityKind::Subscription, &cmd_name, &cmd_ty, &q10)?;
    let _sub_token = g.declare_token(&tok)?;

    // The services.
    let services = [
        (Srv::Features, "get_simulator_features", "simulation_interfaces/srv/GetSimulatorFeatures"),
        (Srv::Step, "step_simulation", "simulation_interfaces/srv/StepSimulation"),
        (Srv::GetState, "get_simulation_state", "simulation_interfaces/srv/GetSimulationState"),
        (Srv::SetState, "set_simulation_state", "simulation_interfaces/srv/SetSimulationState"),
        (Srv::Reset, "reset_simulation", "simulation_interfaces/srv/ResetSimulation"),
    ];
    let action_srv = |k: usize| (format!("{ACTION_NAME}/{}", ACTION_ENDPOINTS[k].0), ACTION_ENDPOINTS[k].2);
    let (send_goal, cancel_goal, get_result) = (action_srv(0), action_srv(1), action_srv(2));
    let services = services.iter().map(|(k, n, t)| (*k, n.to_string(), *t)).chain([
        (Srv::SendGoal, send_goal.0, send_goal.1),
        (Srv::CancelGoal, cancel_goal.0, cancel_goal.1),
        (Srv::GetResult, get_result.0, get_result.1),
    ]);
    let mut queryables: Vec<Queryable<()>> = Vec::new();
    let mut srv_tokens = Vec::new();
    for (kind, short, ty) in services {
        let name = ns(&short);
        let ty = TypeInfo::of(&g.reg, ty)?;
        let key = rmw_zenoh::data_key_expr(o.domain_id, &name, &ty);
        let txs = tx.clone();
        let q = session
            .declare_queryable(key.clone())
            .complete(true)
            .callback(move |q| {
                if let Err(mpsc::TrySendError::Full(Event::Service(kind, q))) = txs.try_send(Event::Service(kind, q)) {
                    // Never dropped: a full queue is answered at once.
                    let msg = format!("busy: {SERVICE_QUEUE} requests are waiting; try again");
                    if let Err(e) = answer(&q, respond(kind, fail(SimResult::OPERATION_FAILED, msg))) {
                        log::error!("answering a request while busy failed: {e}");
                    }
                }
            })
            .wait()
            .map_err(zerr(format!("declare queryable {key}")))?;
        queryables.push(q);
        let tok = g.token(EntityKind::ServiceServer, &name, &ty, &q10)?;
        srv_tokens.push(g.declare_token(&tok)?);
    }
    drop(tx);
    log::info!(
        "ros2 node /{}/{NODE_NAME} on zenoh session {} (domain {}, {:?} to {}); {}",
        o.robot,
        session.zid(),
        o.domain_id,
        o.zenoh.mode,
        o.zenoh.endpoint,
        if o.realtime { "playing at wall-clock rate" } else { "paused: step it with StepSimulation" }
    );

    let s = &o.scenario;
    let mut sim = Sim {
        scenario: s,
        step: o.step,
        plant: Plant::new(s.params, s.initial, s.solver)?,
        torques: Inputs::new(0.0, 0.0),
        state: if o.realtime { SimulationState::PLAYING } else { SimulationState::PAUSED },
        steps: 0,
    };
    let start = Instant::now();
    let mut next_latch = start;
    let mut next_tick = start + Duration::from_secs_f64(o.step);
    let mut overruns = 0u64;
    // Realtime: how late each tick started (wall clock), for the stop summary.
    let (mut late_sum, mut late_max, mut ticks) = (Duration::ZERO, Duration::ZERO, 0u64);
    let mut stepping: Option<Stepping> = None;
    let mut node = Node { robot: &o.robot, topics, inbox, reported: (0, 0), action };
    node.publish(&sim.plant);
    while !ctl.stopping() && sim.state != SimulationState::QUITTING {
        let now = Instant::now();
        if now >= next_latch {
            if let Err(e) = node.topics.publish_latched(sim.plant.time()) {
                log::error!("[{}] publishing robot_description failed: {e}", o.robot);
            }
            next_latch = now + LATCH_PERIOD;
        }
        if node.action.goals.expire(now) {
            node.publish_status();
        }
        if let Some(job) = stepping.as_mut() {
            // One chunk of the running StepSimulation or goal, then every waiting request.
            if let Some(result) = node.chunk(&mut sim, job) {
                let job = stepping.take().expect("running");
                let status = if result.result == SimResult::OK { GoalStatus::SUCCEEDED } else { GoalStatus::ABORTED };
                node.end(job, result, status)?;
            } else if matches!(job.origin, Origin::Goal) && node.action.goals.feedback_due(Instant::now()) {
                node.feedback(job);
            }
            while let Ok(ev) = rx.try_recv() {
                node.on_event(ev, &mut sim, &mut stepping)?;
            }
            continue;
        }
        let playing = sim.state == SimulationState::PLAYING;
        if playing && now >= next_tick {
            let late = now - next_tick;
            late_sum += late;
            late_max = late_max.max(late);
            ticks += 1;
            match sim.one_step() {
                Ok(()) => node.publish(&sim.plant),
                Err(e) => {
                    log::error!("[{}] step at t = {} s failed: {e}; paused", o.robot, sim.plant.time());
                    sim.state = SimulationState::PAUSED;
                }
            }
            next_tick += Duration::from_secs_f64(o.step);
            if Instant::now() > next_tick + Duration::from_secs_f64(o.step) {
                overruns += 1;
                next_tick = Instant::now() + Duration::from_secs_f64(o.step);
            }
            continue;
        }
        let wait_until = if playing { next_tick.min(next_latch) } else { next_latch };
        let wait = wait_until.saturating_duration_since(now).min(STOP_POLL);
        match rx.recv_timeout(wait) {
            Ok(ev) => node.on_event(ev, &mut sim, &mut stepping)?,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    if let Some(job) = stepping.take() {
        let why = if ctl.stopping() { "the node is stopping" } else { "the simulation was set to QUITTING" };
        let msg = format!("{why}: {} of {} steps done", job.done, job.total);
        node.end(job, fail(SimResult::OPERATION_FAILED, msg), GoalStatus::ABORTED)?;
    }
    log::info!("[{}] ros2 node stopped after {} steps, {overruns} overruns", o.robot, sim.steps);
    if ticks > 0 {
        log::info!(
            "[{}] realtime: {ticks} ticks of {} s, start lateness mean {:.1} us, max {:.1} us",
            o.robot,
            o.step,
            late_sum.as_secs_f64() / ticks as f64 * 1e6,
            late_max.as_secs_f64() * 1e6
        );
    }
    drop(queryables);
    Ok(())
}

/// Reply to a service request with `reply` (its CDR response), with the
/// request's attachment as rmw_zenoh does: the request's sequence number and
/// the client's GID.
fn answer(q: &Query, reply: Vec<u8>) -> Result<(), TransportError> {
    let att = q.attachment().and_then(|a| Attachment::from_bytes(&a.to_bytes()).ok());
    let mut r = q.reply(q.key_expr().clone(), reply);
    if let Some(a) = att {
        let a = Attachment { source_timestamp: now_ns(), ..a };
        r = r.attachment(a.to_bytes().to_vec());
    } else {
        log::error!("service request on {} without an rmw_zenoh attachment", q.key_expr());
    }
    r.wait().map_err(zerr("reply"))
}

/// The response of service `kind` that carries only `result` (a refusal).
fn respond(kind: Srv, result: SimResult) -> Vec<u8> {
    match kind {
        Srv::Features => GetSimulatorFeaturesResponse {
            features: SimulatorFeatures { features: vec![], spawn_formats: vec![], custom_info: result.error_message },
        }
        .to_cdr(),
        Srv::Step => StepSimulationResponse { result }.to_cdr(),
        Srv::GetState => GetSimulationStateResponse { state: SimulationState { state: 0 }, result }.to_cdr(),
        Srv::SetState => SetSimulationStateResponse { result }.to_cdr(),
        Srv::Reset => ResetSimulationResponse { result }.to_cdr(),
        Srv::SendGoal => SimulateStepsSendGoalResponse { accepted: false, stamp: Time::default() }.to_cdr(),
        Srv::CancelGoal => {
            CancelGoalResponse { return_code: CancelGoalResponse::ERROR_REJECTED, goals_canceling: vec![] }.to_cdr()
        }
        Srv::GetResult => {
            SimulateStepsGetResultResponse { status: GoalStatus::UNKNOWN, result: SimulateStepsResult { result } }
                .to_cdr()
        }
    }
}

/// Wall-clock time as a ROS time (goal stamps, as rclcpp's action server
/// stamps them with a node clock without `use_sim_time`).
fn wall_time() -> Time {
    let ns = now_ns().max(0);
    Time { sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX), nanosec: (ns % 1_000_000_000) as u32 }
}

/// The node's side of the loop: its topics and its inbox of effort commands.
struct Node<'a> {
    robot: &'a str,
    topics: Topics,
    inbox: SharedInbox,
    /// The inbox's drop counts last logged.
    reported: (u64, u64),
    action: Action,
}

impl Node<'_> {
    fn publish(&mut self, plant: &Plant) {
        if let Err(e) = self.topics.publish(plant) {
            log::error!("[{}] publishing the topics at t = {} s failed: {e}", self.robot, plant.time());
        }
    }

    /// Carry out up to [`STEP_CHUNK`] of the running StepSimulation; its
    /// result when it is over.
    fn chunk(&mut self, sim: &mut Sim<'_>, job: &mut Stepping) -> Option<SimResult> {
        let until = Instant::now() + STEP_CHUNK;
        loop {
            self.take_commands(sim);
            if let Err(e) = sim.one_step() {
                log::error!("[{}] step at t = {} s failed: {e}", self.robot, sim.plant.time());
                return Some(fail(
                    SimResult::OPERATION_FAILED,
                    format!("step {} of {} failed: {e}", job.done + 1, job.total),
                ));
            }
            job.done += 1;
            self.publish(&sim.plant);
            if job.done == job.total {
                return Some(ok());
            }
            if Instant::now() >= until {
                return None;
            }
        }
    }

    /// Apply the waiting effort commands, oldest first (the last one holds).
    fn take_commands(&mut self, sim: &mut Sim<'_>) {
        let (commands, dropped) = {
            let mut b = lock(&self.inbox);
            (std::mem::take(&mut b.commands), (b.dropped_old, b.dropped_large))
        };
        if dropped != self.reported {
            log::warn!(
                "[{}] effort commands dropped: {} for the depth {COMMAND_DEPTH} (oldest first), {} over {MAX_COMMAND_BYTES} bytes",
                self.robot,
                dropped.0,
                dropped.1
            );
            self.reported = dropped;
        }
        for bytes in commands {
            match mapping::effort_command(&bytes) {
                Ok([d, st]) => sim.torques = Inputs::new(d, st),
                Err(e @ crate::CommandError::Cdr(_)) => {
                    log::error!("[{}] malformed effort command ignored ({} bytes): {e}", self.robot, bytes.len())
                }
                Err(e) => log::error!("[{}] effort command refused: {e}", self.robot),
            }
        }
    }

    fn on_event(
        &mut self,
        ev: Event,
        sim: &mut Sim<'_>,
        stepping: &mut Option<Stepping>,
    ) -> Result<(), TransportError> {
        match ev {
            Event::Commands => self.take_commands(sim),
            Event::Service(kind, q) => {
                self.take_commands(sim);
                let payload = q.payload().map(|p| p.to_bytes().to_vec()).unwrap_or_default();
                match kind {
                    Srv::SendGoal => self.send_goal(&q, &payload, sim, stepping)?,
                    Srv::CancelGoal => self.cancel_goal(&q, &payload, stepping)?,
                    Srv::GetResult => self.get_result(q, &payload)?,
                    _ => match self.handle(kind, &payload, sim, stepping)? {
                        Outcome::Reply(reply) => answer(&q, reply)?,
                        Outcome::Step(total) => {
                            *stepping = Some(Stepping { origin: Origin::Service(q), total, done: 0 })
                        }
                    },
                }
            }
        }
        Ok(())
    }

    /// End the running StepSimulation or goal (if any) with
    /// RESULT_OPERATION_FAILED, saying why (a goal ends ABORTED).
    fn cancel(&mut self, stepping: &mut Option<Stepping>, why: &str) -> Result<(), TransportError> {
        if let Some(job) = stepping.take() {
            let msg = format!("{why} after {} of {} steps", job.done, job.total);
            log::info!("[{}] {} ended: {msg}", self.robot, job.what());
            self.end(job, fail(SimResult::OPERATION_FAILED, msg), GoalStatus::ABORTED)?;
        }
        Ok(())
    }

    /// The steps of `job` are over with `result`: a StepSimulation is
    /// answered; a goal ends with `status` (its last feedback, the status
    /// topic, every `get_result` that waited for it).
    fn end(&mut self, job: Stepping, result: SimResult, status: i8) -> Result<(), TransportError> {
        match job.origin {
            Origin::Service(ref q) => answer(q, StepSimulationResponse { result }.to_cdr()),
            Origin::Goal => {
                self.feedback(&job);
                let (waiting, reply) = self.action.goals.end(status, result, Instant::now());
                self.publish_status();
                let reply = reply.to_cdr();
                // One failed reply (its client gone) neither ends the node nor skips the others.
                for q in waiting {
                    if let Err(e) = answer(&q, reply.clone()) {
                        log::error!("[{}] answering a waiting get_result failed: {e}", self.robot);
                    }
                }
                Ok(())
            }
        }
    }

    /// Publish the running goal's feedback.
    fn feedback(&mut self, job: &Stepping) {
        let Some(goal_id) = self.action.goals.running() else { return };
        let feedback = SimulateStepsFeedback { completed_steps: job.done, remaining_steps: job.total - job.done };
        if let Err(e) = self.action.feedback.put(SimulateStepsFeedbackMessage { goal_id, feedback }.to_cdr()) {
            log::error!("[{}] publishing the action feedback failed: {e}", self.robot);
        }
    }

    /// Publish the goals' statuses (on every change).
    fn publish_status(&mut self) {
        let msg: GoalStatusArray = self.action.goals.status_array();
        if let Err(e) = self.action.status.put(msg.to_cdr()) {
            log::error!("[{}] publishing the action status failed: {e}", self.robot);
        }
    }

    /// `send_goal`: one goal at a time, none while a StepSimulation runs
    /// (rejected). An accepted goal that cannot run (the simulation is not
    /// paused, or 0 steps) ends ABORTED at once with RESULT_OPERATION_FAILED
    /// saying why; otherwise it runs in the StepSimulation's chunks.
    fn send_goal(
        &mut self,
        q: &Query,
        payload: &[u8],
        sim: &Sim<'_>,
        stepping: &mut Option<Stepping>,
    ) -> Result<(), TransportError> {
        let reject = || SimulateStepsSendGoalResponse { accepted: false, stamp: Time::default() }.to_cdr();
        let req = match SimulateStepsSendGoalRequest::from_cdr(payload) {
            Ok(r) => r,
            Err(e) => {
                log::error!("[{}] malformed SimulateSteps goal rejected: {e}", self.robot);
                return answer(q, reject());
            }
        };
        if let Some(job) = stepping.as_ref() {
            log::info!(
                "[{}] SimulateSteps goal rejected: a {} is running ({} of {} steps done)",
                self.robot,
                job.what(),
                job.done,
                job.total
            );
            return answer(q, reject());
        }
        if self.action.goals.known(&req.goal_id) {
            log::warn!("[{}] SimulateSteps goal rejected: its goal id is in use", self.robot);
            return answer(q, reject());
        }
        let info = GoalInfo { goal_id: req.goal_id, stamp: wall_time() };
        answer(q, SimulateStepsSendGoalResponse { accepted: true, stamp: info.stamp }.to_cdr())?;
        let now = Instant::now();
        let refusal = if sim.state != SimulationState::PAUSED {
            Some("SimulateSteps needs the simulation paused")
        } else if req.goal.steps == 0 {
            Some("steps must be at least 1")
        } else {
            None
        };
        // Every status change is published: ACCEPTED, then EXECUTING or ABORTED.
        let accepted = GoalStatusArray {
            status_list: self
                .action
                .goals
                .status_array()
                .status_list
                .into_iter()
                .chain([GoalStatus { goal_info: info, status: GoalStatus::ACCEPTED }])
                .collect(),
        };
        if let Err(e) = self.action.status.put(accepted.to_cdr()) {
            log::error!("[{}] publishing the action status failed: {e}", self.robot);
        }
        match refusal {
            Some(why) => {
                let result = fail(SimResult::OPERATION_FAILED, why);
                self.action.goals.finished_at_once(info, GoalStatus::ABORTED, result, now);
            }
            None => {
                self.action.goals.start(info, now);
                *stepping = Some(Stepping { origin: Origin::Goal, total: req.goal.steps, done: 0 });
            }
        }
        self.publish_status();
        Ok(())
    }

    /// `cancel_goal`: the running goal, if the request names it, goes
    /// CANCELING and ends CANCELED with RESULT_OPERATION_FAILED saying how
    /// many steps were done.
    fn cancel_goal(
        &mut self,
        q: &Query,
        payload: &[u8],
        stepping: &mut Option<Stepping>,
    ) -> Result<(), TransportError> {
        let req = match CancelGoalRequest::from_cdr(payload) {
            Ok(r) => r,
            Err(e) => {
                log::error!("[{}] malformed cancel_goal request: {e}", self.robot);
                return answer(q, respond(Srv::CancelGoal, ok()));
            }
        };
        let reply = self.action.goals.cancel(&req.goal_info);
        answer(q, reply.to_cdr())?;
        if reply.goals_canceling.is_empty() {
            return Ok(());
        }
        self.action.goals.canceling();
        self.publish_status();
        if let Some(job) = stepping.take() {
            let msg = format!("canceled after {} of {} steps", job.done, job.total);
            log::info!("[{}] SimulateSteps goal {msg}", self.robot);
            self.end(job, fail(SimResult::OPERATION_FAILED, msg), GoalStatus::CANCELED)?;
        }
        Ok(())
    }

    /// `get_result`: a finished goal's status and result at once; for the
    /// running goal, when it ends; an unknown goal id: STATUS_UNKNOWN.
    fn get_result(&mut self, q: Query, payload: &[u8]) -> Result<(), TransportError> {
        let req = match SimulateStepsGetResultRequest::from_cdr(payload) {
            Ok(r) => r,
            Err(e) => {
                log::error!("[{}] malformed get_result request: {e}", self.robot);
                let msg = format!("malformed request: {e}");
                return answer(&q, respond(Srv::GetResult, fail(SimResult::OPERATION_FAILED, msg)));
            }
        };
        match self.action.goals.lookup(&req.goal_id) {
            Lookup::Done(r) => answer(&q, r.to_cdr()),
            Lookup::Unknown => {
                let msg = format!(
                    "unknown goal id (results are kept {} s, at most {RESULT_KEEP} goals)",
                    RESULT_RETENTION.as_secs()
                );
                answer(&q, respond(Srv::GetResult, fail(SimResult::NOT_FOUND, msg)))
            }
            Lookup::Running => match self.action.goals.wait(q) {
                Ok(()) => Ok(()),
                Err(q) => {
                    let msg = format!("busy: {WAITING_RESULTS} get_result requests wait for this goal; try again");
                    let r = SimulateStepsGetResultResponse {
                        status: GoalStatus::EXECUTING,
                        result: SimulateStepsResult { result: fail(SimResult::OPERATION_FAILED, msg) },
                    };
                    answer(&q, r.to_cdr())
                }
            },
        }
    }

    /// One service request: its CDR response, or the steps of a
    /// StepSimulation to carry out in chunks (answered when they are done).
    fn handle(
        &mut self,
        kind: Srv,
        payload: &[u8],
        sim: &mut Sim<'_>,
        stepping: &mut Option<Stepping>,
    ) -> Result<Outcome, TransportError> {
        let robot = self.robot;
        let bad = |e: &dyn std::fmt::Display| {
            log::error!("[{robot}] malformed {kind:?} request: {e}");
            fail(SimResult::OPERATION_FAILED, format!("malformed request: {e}"))
        };
        let running = stepping.as_ref().map(|j| (j.what(), j.done, j.total));
        Ok(Outcome::Reply(match kind {
            Srv::Features => GetSimulatorFeaturesResponse {
                features: SimulatorFeatures {
                    features: vec![
                        SimulatorFeatures::SIMULATION_RESET,
                        SimulatorFeatures::SIMULATION_RESET_TIME,
                        SimulatorFeatures::SIMULATION_RESET_STATE,
                        SimulatorFeatures::SIMULATION_STATE_GETTING,
                        SimulatorFeatures::SIMULATION_STATE_SETTING,
                        SimulatorFeatures::SIMULATION_STATE_PAUSE,
                        SimulatorFeatures::STEP_SIMULATION_SINGLE,
                        SimulatorFeatures::STEP_SIMULATION_MULTIPLE,
                        SimulatorFeatures::STEP_SIMULATION_ACTION,
                    ],
                    spawn_formats: vec![],
                    custom_info: format!("spherebot plant, fixed step {} s", sim.step),
                },
            }
            .to_cdr(),
            // PAUSED while a StepSimulation runs: the standard's state for stepping.
            Srv::GetState => {
                GetSimulationStateResponse { state: SimulationState { state: sim.state }, result: ok() }.to_cdr()
            }
            Srv::Step => {
                let result = match StepSimulationRequest::from_cdr(payload) {
                    Err(e) => bad(&e),
                    Ok(_) if running.is_some() => {
                        let (what, done, total) = running.expect("running");
                        fail(SimResult::INCORRECT_STATE, format!("a {what} is running ({done} of {total} steps done)"))
                    }
                    Ok(_) if sim.state != SimulationState::PAUSED => {
                        fail(SimResult::INCORRECT_STATE, "StepSimulation needs the simulation paused")
                    }
                    Ok(StepSimulationRequest { steps: 0 }) => {
                        fail(SimResult::OPERATION_FAILED, "steps must be at least 1")
                    }
                    Ok(StepSimulationRequest { steps }) => return Ok(Outcome::Step(steps)),
                };
                StepSimulationResponse { result }.to_cdr()
            }
            Srv::SetState => {
                let result = match SetSimulationStateRequest::from_cdr(payload) {
                    Err(e) => bad(&e),
                    // PAUSED while stepping is the state already: the steps go on.
                    Ok(r) if r.state.state == sim.state => fail(101, "already in the target state"),
                    Ok(r) if r.state.state == SimulationState::PLAYING && running.is_some() => {
                        let (what, done, total) = running.expect("running");
                        fail(
                            SimResult::INCORRECT_STATE,
                            format!("a {what} is running ({done} of {total} steps done): stop it first"),
                        )
                    }
                    Ok(r) => match r.state.state {
                        SimulationState::PLAYING | SimulationState::PAUSED => {
                            sim.state = r.state.state;
                            ok()
                        }
                        SimulationState::QUITTING => {
                            self.cancel(stepping, "the simulation was set to QUITTING")?;
                            sim.state = SimulationState::QUITTING;
                            ok()
                        }
                        SimulationState::STOPPED => {
                            self.cancel(stepping, "the simulation was set to STOPPED")?;
                            match sim.reset() {
                                Ok(()) => {
                                    sim.state = SimulationState::STOPPED;
                                    self.publish(&sim.plant);
                                    ok()
                                }
                                Err(e) => fail(102, e.to_string()),
                            }
                        }
                        s => fail(103, format!("unknown simulation state {s}")),
                    },
                };
                SetSimulationStateResponse { result }.to_cdr()
            }
            Srv::Reset => {
                let result = match ResetSimulationRequest::from_cdr(payload) {
                    Err(e) => bad(&e),
                    // Nothing is spawned: SCOPE_SPAWNED alone is a no-op.
                    Ok(ResetSimulationRequest { scope: 4 }) => ok(),
                    Ok(_) => {
                        self.cancel(stepping, "the simulation was reset")?;
                        match sim.reset() {
                            Ok(()) => {
                                self.publish(&sim.plant);
                                ok()
                            }
                            Err(e) => fail(SimResult::OPERATION_FAILED, e.to_string()),
                        }
                    }
                };
                ResetSimulationResponse { result }.to_cdr()
            }
            // The action's services are handled by send_goal, cancel_goal and get_result.
            Srv::SendGoal | Srv::CancelGoal | Srv::GetResult => {
                respond(kind, fail(SimResult::OPERATION_FAILED, "not a simulation_interfaces service"))
            }
        }))
    }
}

/// What a service request comes to.
enum Outcome {
    /// This response, now.
    Reply(Vec<u8>),
    /// A StepSimulation of this many steps, carried out in chunks.
    Step(u64),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/ros2.md's table of limits states these constants.
    #[test]
    fn the_limits_table_of_the_docs_is_the_code() {
        let page =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/ros2.md")).expect("docs/ros2.md");
        let block = page
            .split("<!-- checked: ros2-limits -->\n")
            .nth(1)
            .and_then(|rest| rest.split("<!-- end: ros2-limits -->").next())
            .expect("the ros2-limits block");
        let values: Vec<&str> =
            block.lines().skip(2).map(|l| l.trim_end_matches(" |").rsplit("| ").next().unwrap_or("")).collect();
        let want = [
            COMMAND_DEPTH.to_string(),
            format!("{MAX_COMMAND_BYTES} bytes"),
            SERVICE_QUEUE.to_string(),
            format!("{} ms", STEP_CHUNK.as_millis()),
            format!("{} ms", STOP_POLL.as_millis()),
            format!("{} ms", FEEDBACK_PERIOD.as_millis()),
            format!("{} s", RESULT_RETENTION.as_secs()),
            RESULT_KEEP.to_string(),
            WAITING_RESULTS.to_string(),
        ];
        assert_eq!(values, want, "docs/ros2.md's ros2-limits table differs from ros2/src/node.rs");
    }

    /// docs/ros2.md's table of the action's endpoints is the node's, with
    /// the names it declares and the type names it hashes.
    #[test]
    fn the_action_table_of_the_docs_is_the_code() {
        let page =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/ros2.md")).expect("docs/ros2.md");
        let block = page
            .split("<!-- checked: ros2-action -->\n")
            .nth(1)
            .and_then(|rest| rest.split("<!-- end: ros2-action -->").next())
            .expect("the ros2-action block");
        let rows: Vec<Vec<String>> = block
            .lines()
            .skip(2)
            .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().trim_matches('`').to_string()).collect())
            .collect();
        let want: Vec<Vec<String>> = ACTION_ENDPOINTS
            .iter()
            .map(|(n, what, ty)| vec![format!("/NAME/{ACTION_NAME}/{n}"), what.to_string(), ty.to_string()])
            .collect();
        assert_eq!(rows, want, "docs/ros2.md's ros2-action table differs from ros2/src/node.rs");
        let reg = Registry::builtin().expect("definitions");
        for (_, _, ty) in ACTION_ENDPOINTS {
            assert!(TypeInfo::of(&reg, ty).is_ok(), "{ty}");
        }
    }
}
