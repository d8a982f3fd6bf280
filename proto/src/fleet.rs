//! Layer 2: the sans-IO fleet server. One [`FleetServer`] per served fleet
//! turns each fleet command into exactly one fleet reply, steps the fleet at
//! most once per command ([`spherebot_plant::AutoFleet::step`]: four robots
//! per SIMD block for fixed-step RK4, in parallel on the caller's pool,
//! [`FleetServer::on`], without allocating), and answers duplicates from its memory.
//! The protocol is the per-robot one (docs/protocol.md) applied to the
//! fleet as a whole: one session, one client, one sequence; each robot's
//! own result is in its entry.

use spherebot_plant::{AutoFleet, Inputs, Plant, Pool, RobotState, StepError};

use crate::msg::{
    FleetCommand, FleetKind, FleetStateMsg, RobotInput, RobotStateMsg, Status, MAX_FLEET_ROBOTS, N_INITIAL, N_PARAMS,
};
use crate::rules::{
    admit, build_error_field, check_header, field, malformed_fields, over_budget, step_status, Admission, Cursor,
    DEFAULT_STEP_BUDGET,
};

/// The entries of a fleet command as they arrived.
#[derive(Clone, Copy)]
pub enum Entries<'a> {
    /// Typed entries (iceoryx2's slice payload).
    Typed(&'a [RobotInput]),
    /// Little-endian entry bytes (Zenoh), `len / 16` entries ([`RobotInput::read_entry`]).
    Bytes(&'a [u8]),
}

impl Entries<'_> {
    /// Number of entries.
    pub fn len(&self) -> usize {
        match self {
            Entries::Typed(e) => e.len(),
            Entries::Bytes(b) => b.len() / crate::msg::ROBOT_INPUT_SIZE,
        }
    }

    /// No entries?
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Entry `i` (`i < len`).
    pub fn get(&self, i: usize) -> Inputs {
        match self {
            Entries::Typed(e) => e[i].inputs(),
            Entries::Bytes(b) => RobotInput::read_entry(b, i).inputs(),
        }
    }
}

/// What a fleet transport calls for each command: the reply's header, then
/// its `count` entries. Implemented by [`FleetServer`] and by the bare echo
/// of the benchmarks.
pub trait FleetHandler {
    /// Answer a command; the reply's `count` entries follow from [`FleetHandler::entry`].
    fn handle(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg;
    /// Answer bytes that are not a fleet command (`Malformed`, no entries).
    fn malformed(&mut self, bytes: &[u8]) -> FleetStateMsg;
    /// Entry `i` of the reply just made.
    fn entry(&self, i: usize) -> RobotStateMsg;
    /// The session id replies carry (a transport's [`busy_reply`] uses it too).
    fn session(&self) -> u64;
}

/// The reply a transport gives at once, without the plant's thread, to
/// fleet command bytes that find the fleet's request queue (of `capacity`)
/// full: [`Status::Busy`] (`detail` = `capacity`, no entries, `robots` 0)
/// echoing `seq` and `client` under the plant's `session`; bytes that are
/// not a fleet command, or a header the plant refuses whatever its state
/// (Malformed, BadVersion), get that status, as [`crate::core::busy_reply`].
pub fn busy_reply(bytes: &[u8], session: u64, capacity: usize) -> FleetStateMsg {
    let reply = |status: Status, (seq, client), detail, value| FleetStateMsg {
        status: status as u16,
        seq,
        client,
        session,
        detail,
        value,
        ..Default::default()
    };
    let Ok((cmd, _)) = FleetCommand::decode(bytes) else {
        let (seq, client, detail, value) = malformed_fields(bytes, crate::msg::FLEET_COMMAND_MAGIC);
        return reply(Status::Malformed, (seq, client), detail, value);
    };
    let kind = (cmd.kind, FleetKind::from_u16(cmd.kind).is_some());
    let busy = (Status::Busy, capacity as u32, 0.0);
    let header = (cmd.magic, cmd.version);
    let (status, detail, value) =
        check_header(crate::msg::FLEET_COMMAND_MAGIC, header, kind, &cmd.reserved()).unwrap_or(busy);
    reply(status, (cmd.seq, cmd.client), detail, value)
}

struct FleetRun {
    fleet: AutoFleet,
    client: u64,
    last_seq: u64,
    last_reply: FleetStateMsg,
}

/// A fleet of plants behind the fleet protocol (docs/protocol.md, "Fleets").
pub struct FleetServer {
    session: u64,
    run: Option<FleetRun>,
    pool: Option<Pool>,
    /// Robot-steps taken (one per robot per stepped command).
    pub steps: u64,
    /// Commands answered.
    pub replies: u64,
    /// The most internal steps a Reset may allow one robot's step ([`DEFAULT_STEP_BUDGET`]).
    pub step_budget: u64,
}

/// Robot `i`'s entry from its library state.
pub fn robot_entry(s: &RobotState) -> RobotStateMsg {
    let mut e = RobotStateMsg { time: s.time, outputs: s.outputs.to_array(), ..Default::default() };
    match &s.result {
        Ok(rep) => {
            e.internal_steps = rep.internal_steps;
            if let Some(c) = rep.contact {
                e.status = Status::WarningContact as u16;
                (e.detail, e.value) = match c {
                    spherebot_plant::ContactViolation::LiftOff { time, .. } => (1, time),
                    spherebot_plant::ContactViolation::Slip { time, .. } => (2, time),
                };
            }
        }
        Err(err) => {
            let (status, value) = step_status(err);
            e.status = status as u16;
            e.value = value;
            if let StepError::NonFiniteInput { name, .. } = err {
                e.detail = if *name == "tau_steer" { field::TAU_STEER } else { field::TAU_DRIVE };
            }
        }
    }
    e
}

impl FleetServer {
    /// A server with no run, under the session id its caller chose.
    pub fn with_session(session: u64) -> Self {
        FleetServer { session, run: None, pool: None, steps: 0, replies: 0, step_budget: DEFAULT_STEP_BUDGET }
    }

    /// The server stepping its fleets on the caller's `pool` (else on rayon's global pool).
    pub fn on(mut self, pool: Pool) -> Self {
        self.pool = Some(pool);
        self
    }

    /// This plant's session id.
    pub fn session(&self) -> u64 {
        self.session
    }

    /// The fleet of the current run.
    pub fn fleet(&self) -> Option<&AutoFleet> {
        self.run.as_ref().map(|r| &r.fleet)
    }

    /// The fleet of the current run, to step outside the protocol (a robot's realtime clock).
    pub(crate) fn fleet_mut(&mut self) -> Option<&mut AutoFleet> {
        self.run.as_mut().map(|r| &mut r.fleet)
    }

    /// (seq, client) of the last command of the run's sequence.
    pub(crate) fn last_key(&self) -> Option<(u64, u64)> {
        self.run.as_ref().map(|r| (r.last_seq, r.client))
    }

    fn reply(&self, cmd: &FleetCommand, status: Status) -> FleetStateMsg {
        FleetStateMsg {
            status: status as u16,
            seq: cmd.seq,
            session: self.session,
            client: cmd.client,
            robots: self.run.as_ref().map_or(0, |r| r.fleet.len() as u32),
            ..Default::default()
        }
    }

    fn error(&self, cmd: &FleetCommand, status: Status, detail: u32, value: f64) -> FleetStateMsg {
        FleetStateMsg { detail, value, ..self.reply(cmd, status) }
    }

    /// An Ok reply carrying every robot's entry.
    fn ok(&self, cmd: &FleetCommand) -> FleetStateMsg {
        let mut r = self.reply(cmd, Status::Ok);
        r.count = r.robots;
        r
    }

    fn answer(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg {
        let kind = FleetKind::from_u16(cmd.kind);
        let header = (cmd.magic, cmd.version);
        if let Some((status, detail, value)) =
            check_header(crate::msg::FLEET_COMMAND_MAGIC, header, (cmd.kind, kind.is_some()), &cmd.reserved())
        {
            return self.error(cmd, status, detail, value);
        }
        let kind = kind.expect("checked with the header");
        if entries.len() != cmd.count as usize {
            // The transport delivered another number of entries than the header says.
            return self.error(cmd, Status::FleetSize, cmd.count, entries.len() as f64);
        }
        let cursor = self.run.as_ref().map(|r| Cursor { client: r.client, last_seq: r.last_seq });
        let run = match admit(self.session, cursor, (cmd.session, cmd.client, cmd.seq), kind == FleetKind::Reset) {
            Admission::Duplicate => return self.run.as_ref().expect("a duplicate has a run").last_reply,
            Admission::Reset => return self.reset(cmd, entries),
            Admission::Refused(status, value) => return self.error(cmd, status, 0, value),
            Admission::Next => self.run.as_ref().expect("admitted to a run"),
        };
        let robots = run.fleet.len();
        let reply = if cmd.robots as usize != robots {
            self.error(cmd, Status::FleetSize, robots as u32, cmd.robots as f64)
        } else {
            match kind {
                FleetKind::Step => self.step(cmd, entries),
                FleetKind::SetInputs => self.set_inputs(cmd, entries),
                FleetKind::Get if entries.is_empty() => self.ok(cmd),
                FleetKind::Get => self.error(cmd, Status::FleetSize, 0, entries.len() as f64),
                FleetKind::ResetRobots => self.reset_robots(cmd, entries),
                FleetKind::Reset => unreachable!("handled above"),
            }
        };
        let run = self.run.as_mut().expect("checked above");
        run.last_seq = cmd.seq;
        run.last_reply = reply;
        reply
    }

    /// The plant every reset robot starts from (validated), or the error reply.
    fn reset_plant(&self, cmd: &FleetCommand, entries: Entries<'_>) -> Result<Plant, FleetStateMsg> {
        let values = cmd.initial.iter().chain(cmd.params.iter());
        if let Some((i, v)) = values.enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(self.error(cmd, Status::NonFinite, i as u32, *v));
        }
        for r in 0..entries.len() {
            let u = entries.get(r);
            for (f, v) in [(field::TAU_DRIVE, u.tau_drive), (field::TAU_STEER, u.tau_steer)] {
                if !v.is_finite() {
                    return Err(FleetStateMsg { robot: r as u32, ..self.error(cmd, Status::NonFinite, f, v) });
                }
            }
        }
        let Some((params, init, solver)) = cmd.reset_contents() else {
            return Err(self.error(cmd, Status::BadReset, field::SOLVER_INTEGRATOR, cmd.solver_integrator as f64));
        };
        let plant = Plant::new(params, init, solver).map_err(|e| {
            let (detail, value) = build_error_field(&e);
            self.error(cmd, Status::BadReset, detail, value)
        })?;
        match over_budget(&solver, self.step_budget) {
            Some((detail, value)) => Err(self.error(cmd, Status::BadReset, detail, value)),
            None => Ok(plant),
        }
    }

    fn reset(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg {
        if cmd.robots == 0 || cmd.robots > MAX_FLEET_ROBOTS {
            return self.error(cmd, Status::FleetSize, MAX_FLEET_ROBOTS, cmd.robots as f64);
        }
        if !(entries.is_empty() || entries.len() == cmd.robots as usize) {
            return self.error(cmd, Status::FleetSize, cmd.robots, entries.len() as f64);
        }
        let plant = match self.reset_plant(cmd, entries) {
            Ok(p) => p,
            Err(r) => return r,
        };
        let mut fleet = AutoFleet::new(vec![plant; cmd.robots as usize]).on(self.pool.clone());
        for i in 0..entries.len() {
            fleet.set_inputs(i, entries.get(i)).expect("index in range, torques finite (checked)");
        }
        self.run =
            Some(FleetRun { fleet, client: cmd.client, last_seq: cmd.seq, last_reply: FleetStateMsg::default() });
        let reply = self.ok(cmd);
        self.run.as_mut().expect("just set").last_reply = reply;
        reply
    }

    fn reset_robots(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg {
        let robots = self.run.as_ref().expect("checked by handle").fleet.len();
        let (first, count) = (cmd.first as usize, entries.len());
        if count == 0 || first + count > robots {
            return self.error(cmd, Status::FleetSize, robots as u32, (first + count) as f64);
        }
        let plant = match self.reset_plant(cmd, entries) {
            Ok(p) => p,
            Err(mut r) => {
                r.robot += cmd.first;
                return r;
            }
        };
        let fleet = &mut self.run.as_mut().expect("checked by handle").fleet;
        for k in 0..count {
            fleet.reset_robot(first + k, plant.clone()).expect("index in range (checked)");
            fleet.set_inputs(first + k, entries.get(k)).expect("index in range, torques finite (checked)");
        }
        self.ok(cmd)
    }

    fn step(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg {
        if !(cmd.dt.is_finite() && cmd.dt > 0.0) {
            return self.error(cmd, Status::InvalidDt, 0, cmd.dt);
        }
        let robots = self.run.as_ref().expect("checked by handle").fleet.len();
        if entries.len() != robots {
            return self.error(cmd, Status::FleetSize, robots as u32, entries.len() as f64);
        }
        let fleet = &mut self.run.as_mut().expect("checked by handle").fleet;
        fleet.step_with(cmd.dt, entries.len(), |i| entries.get(i)).expect("size checked");
        self.steps += fleet.states().iter().filter(|s| s.result.is_ok()).count() as u64;
        self.ok(cmd)
    }

    fn set_inputs(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg {
        let robots = self.run.as_ref().expect("checked by handle").fleet.len();
        if entries.len() != robots {
            return self.error(cmd, Status::FleetSize, robots as u32, entries.len() as f64);
        }
        let fleet = &mut self.run.as_mut().expect("checked by handle").fleet;
        for i in 0..entries.len() {
            fleet.set_inputs(i, entries.get(i)).expect("index in range");
        }
        self.ok(cmd)
    }
}

impl FleetHandler for FleetServer {
    fn handle(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg {
        self.replies += 1;
        self.answer(cmd, entries)
    }

    fn malformed(&mut self, bytes: &[u8]) -> FleetStateMsg {
        let (seq, client, detail, value) = malformed_fields(bytes, crate::msg::FLEET_COMMAND_MAGIC);
        self.replies += 1;
        let cmd = FleetCommand { seq, client, ..Default::default() };
        self.error(&cmd, Status::Malformed, detail, value)
    }

    fn entry(&self, i: usize) -> RobotStateMsg {
        self.run.as_ref().map(|r| robot_entry(&r.fleet.states()[i])).unwrap_or_default()
    }

    fn session(&self) -> u64 {
        self.session
    }
}

/// A bare fleet echo (benchmarks): every command answered Ok with `count`
/// default entries, no plant.
pub struct BareFleet {
    /// The session id it answers with.
    pub session: u64,
}

impl FleetHandler for BareFleet {
    fn handle(&mut self, cmd: &FleetCommand, entries: Entries<'_>) -> FleetStateMsg {
        let n = entries.len() as u32;
        FleetStateMsg {
            seq: cmd.seq,
            client: cmd.client,
            session: self.session,
            count: n,
            robots: n,
            ..Default::default()
        }
    }
    fn malformed(&mut self, _bytes: &[u8]) -> FleetStateMsg {
        FleetStateMsg { status: Status::Malformed as u16, session: self.session, ..Default::default() }
    }
    fn entry(&self, _i: usize) -> RobotStateMsg {
        RobotStateMsg::default()
    }
    fn session(&self) -> u64 {
        self.session
    }
}

// The numbering of `detail` for a reset value is the per-robot one.
const _: () = assert!(field::TAU_DRIVE as usize == N_INITIAL + N_PARAMS + 6);

#[cfg(test)]
mod tests {
    use super::*;
    use spherebot_plant::{Scenario, SolverSettings};

    fn reset_cmd(seq: u64, client: u64, robots: u32) -> FleetCommand {
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        FleetCommand { kind: FleetKind::Reset as u16, seq, client, robots, ..Default::default() }.with_reset_contents(
            &sc.params,
            &sc.initial,
            &SolverSettings::rk4(1e-3),
        )
    }

    fn step_cmd(seq: u64, session: u64, robots: u32, n: usize) -> FleetCommand {
        FleetCommand {
            kind: FleetKind::Step as u16,
            seq,
            session,
            client: 5,
            robots,
            count: n as u32,
            dt: 1e-3,
            ..Default::default()
        }
    }

    #[test]
    fn fleet_protocol_rules() {
        let mut s = FleetServer::with_session(77);
        let u = vec![RobotInput { tau_drive: 1.0, tau_steer: 0.0 }; 3];
        let e = Entries::Typed(&u);
        assert_eq!(s.handle(&step_cmd(1, 0, 3, 3), e).status, Status::NeedsReset as u16);
        assert_eq!(s.handle(&step_cmd(1, 12, 3, 3), e).status, Status::SessionMismatch as u16);
        let r = s.handle(&reset_cmd(0, 5, 3), Entries::Typed(&[]));
        assert_eq!((r.status, r.count, r.robots, r.session), (Status::Ok as u16, 3, 3, 77));
        assert!(s.fleet().is_some_and(AutoFleet::is_laned), "an RK4 fleet is served on lanes");
        let a = s.handle(&step_cmd(1, 77, 3, 3), e);
        assert_eq!((a.status, a.count), (Status::Ok as u16, 3));
        assert_eq!(s.steps, 3);
        let e0 = s.entry(0);
        assert_eq!(s.handle(&step_cmd(1, 77, 3, 3), e), a, "duplicate gets the stored reply");
        assert_eq!(s.entry(0), e0, "and the same entries");
        assert_eq!(s.steps, 3, "never stepped twice");
        assert_eq!(s.handle(&step_cmd(0, 77, 3, 3), e).status, Status::StaleSeq as u16);
        assert_eq!(s.handle(&step_cmd(3, 77, 3, 3), e).status, Status::SeqGap as u16);
        let r = s.handle(&step_cmd(2, 77, 4, 3), e);
        assert_eq!((r.status, r.detail, r.value, r.count), (Status::FleetSize as u16, 3, 4.0, 0));
        let r = s.handle(&step_cmd(3, 77, 3, 2), Entries::Typed(&u[..2]));
        assert_eq!((r.status, r.detail), (Status::FleetSize as u16, 3));
        let r = s.handle(&step_cmd(4, 77, 3, 3), Entries::Typed(&u[..2]));
        assert_eq!((r.status, r.detail, r.value), (Status::FleetSize as u16, 3, 2.0), "header count != entries");
        let mut bad = step_cmd(4, 77, 3, 3);
        bad.dt = f64::NAN;
        assert_eq!(s.handle(&bad, e).status, Status::InvalidDt as u16);
        let mut bad = step_cmd(5, 77, 3, 3);
        bad.version = 9;
        assert_eq!((s.handle(&bad, e).status, s.handle(&bad, e).detail), (Status::BadVersion as u16, 9));
        bad.version = crate::msg::FLEET_FORMAT_VERSION;
        bad.kind = 42;
        assert_eq!(s.handle(&bad, e).status, Status::Malformed as u16);
        assert_eq!(s.malformed(&[1, 2, 3]).status, Status::Malformed as u16);
        // One robot's non-finite torque is its own status; the others step on.
        let mut v = u.clone();
        v[1].tau_steer = f64::INFINITY;
        let t1 = s.entry(1).time;
        let r = s.handle(&step_cmd(5, 77, 3, 3), Entries::Typed(&v));
        assert_eq!(r.status, Status::Ok as u16);
        let (a, b, c) = (s.entry(0), s.entry(1), s.entry(2));
        assert_eq!((b.status, b.detail, b.time), (Status::NonFinite as u16, field::TAU_STEER, t1));
        assert_eq!((a.status, c.status), (Status::Ok as u16, Status::Ok as u16));
        assert!((a.time - 0.002).abs() < 1e-15);
        // Get: no entries; every robot reported.
        let g = FleetCommand { kind: FleetKind::Get as u16, count: 0, ..step_cmd(6, 77, 3, 0) };
        assert_eq!(s.handle(&g, Entries::Typed(&[])).count, 3);
        // ResetRobots: robot 2 alone restarts.
        let rr = FleetCommand {
            kind: FleetKind::ResetRobots as u16,
            seq: 7,
            session: 77,
            first: 2,
            count: 1,
            ..reset_cmd(0, 5, 3)
        };
        let r = s.handle(&rr, Entries::Typed(&u[..1]));
        assert_eq!(r.status, Status::Ok as u16, "{r:?}");
        assert_eq!((s.entry(0).time, s.entry(2).time), (a.time, 0.0));
        let rr = FleetCommand { seq: 8, first: 3, ..rr };
        assert_eq!(s.handle(&rr, Entries::Typed(&u[..1])).status, Status::FleetSize as u16, "past the end");
    }

    #[test]
    fn fleet_busy_reply_echoes_the_header() {
        let u = [RobotInput { tau_drive: 1.0, tau_steer: 0.0 }; 3];
        let mut b = Vec::new();
        step_cmd(9, 77, 3, 3).encode_into(&u, &mut b);
        let r = busy_reply(&b, 77, 8);
        assert_eq!((r.status, r.seq, r.client, r.session, r.detail, r.count), (Status::Busy as u16, 9, 5, 77, 8, 0));
        FleetCommand { version: 3, ..step_cmd(9, 77, 3, 3) }.encode_into(&u, &mut b);
        assert_eq!(busy_reply(&b, 77, 8).status, Status::BadVersion as u16);
        let r = busy_reply(&b[..b.len() - 1], 77, 8);
        assert_eq!((r.status, r.seq, r.client), (Status::Malformed as u16, 9, 5));
    }

    #[test]
    fn fleet_reset_errors_name_the_field_and_robot() {
        let mut s = FleetServer::with_session(1);
        let mut c = reset_cmd(0, 2, 4);
        c.params[1] = 0.5; // l >= R
        let r = s.handle(&c, Entries::Typed(&[]));
        assert_eq!((r.status, r.detail, r.value), (Status::BadReset as u16, field::PARAMS + 1, 0.5));
        let mut u = vec![RobotInput::default(); 4];
        u[3].tau_drive = f64::NAN;
        let c = FleetCommand { count: 4, ..reset_cmd(0, 2, 4) };
        let r = s.handle(&c, Entries::Typed(&u));
        assert_eq!((r.status, r.detail, r.robot), (Status::NonFinite as u16, field::TAU_DRIVE, 3));
        for robots in [0, MAX_FLEET_ROBOTS + 1] {
            let r = s.handle(&reset_cmd(0, 2, robots), Entries::Typed(&[]));
            assert_eq!((r.status, r.detail), (Status::FleetSize as u16, MAX_FLEET_ROBOTS));
        }
        assert!(s.fleet().is_none(), "no run started");
    }
}
