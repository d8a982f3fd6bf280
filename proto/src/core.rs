//! Layer 2: the sans-IO plant server. One [`PlantServer`] per robot turns
//! each command into exactly one reply, steps at most once per command, and
//! answers duplicates from its memory; a [`Ticker`] is its realtime clock.
//! Nothing here touches a transport, a thread, the wall clock or a random
//! source: the serve loop passes every command, every instant and the session id in.

use std::time::{Duration, Instant};

use spherebot_plant::Plant;

use crate::fleet::{Entries, FleetHandler, FleetServer};
use crate::msg::{Command, FleetCommand, FleetKind, Kind, RobotInput, StateMsg, Status, STATE_FLAG_PERIODIC};
use crate::rules::{check_header, malformed_fields, step_status};
pub use crate::rules::{field, DEFAULT_STEP_BUDGET};

/// The reply of a bare ping-pong server (benchmarks): Ok, echoing seq and client.
pub fn bare_reply(cmd: &Command, session: u64) -> StateMsg {
    StateMsg { seq: cmd.seq, client: cmd.client, session, ..Default::default() }
}

/// The reply a transport gives at once, without the plant's thread, to
/// command bytes that find the robot's request queue (of `capacity`) full:
/// [`Status::Busy`] (`detail` = `capacity`) echoing `seq` and `client`,
/// under the plant's `session`. What the plant would refuse whatever its
/// state is refused as it would be (Malformed, BadVersion: the header
/// checks, which need no state), so a controller of another version learns
/// that first. `time`, `outputs` and `internal_steps` are 0: the state was
/// not read (it is unchanged).
pub fn busy_reply(bytes: &[u8], session: u64, capacity: usize) -> StateMsg {
    let reply = |status: Status, (seq, client), detail, value| StateMsg {
        status: status as u16,
        seq,
        client,
        session,
        detail,
        value,
        ..Default::default()
    };
    let Ok(cmd) = Command::decode(bytes) else {
        let (seq, client, detail, value) = malformed_fields(bytes, crate::msg::COMMAND_MAGIC);
        return reply(Status::Malformed, (seq, client), detail, value);
    };
    let kind = (cmd.kind, Kind::from_u16(cmd.kind).is_some());
    let busy = (Status::Busy, capacity as u32, 0.0);
    let header = (cmd.magic, cmd.version);
    let (status, detail, value) =
        check_header(crate::msg::COMMAND_MAGIC, header, kind, &cmd.reserved()).unwrap_or(busy);
    reply(status, (cmd.seq, cmd.client), detail, value)
}

/// One robot's plant behind the message protocol (docs/protocol.md): a
/// robot is a fleet of one. Each [`Command`] is checked against its own
/// header (magic, version, reserved fields, kind), then answered by a
/// [`FleetServer`] of one robot (the one session/sequence state machine, the
/// one reset, step and set-inputs path), and the fleet's reply and robot 0's
/// entry are the [`StateMsg`]. What only a robot has, the realtime clock,
/// is kept here.
pub struct PlantServer {
    fleet: FleetServer,
    /// The last reply of the run, by (client, seq): a duplicate gets it back
    /// unchanged, also after realtime-clock steps.
    last: Option<StateMsg>,
    /// Commands answered.
    replies: u64,
    /// Realtime-clock steps taken.
    clock_steps: u64,
    /// Realtime clock: the error that halted this run's clock (status, value).
    fault: Option<(Status, f64)>,
    /// Realtime clock: overruns so far (copied into every reply).
    pub overruns: u64,
    /// Realtime clock: a Step command only sets the held torques (the clock
    /// steps the plant), and is answered with the current state.
    pub realtime: bool,
}

impl PlantServer {
    /// A server with no run, under the session id its caller chose (a
    /// random one per plant process: the protocol takes ids from its caller).
    pub fn with_session(session: u64) -> Self {
        PlantServer {
            fleet: FleetServer::with_session(session),
            last: None,
            replies: 0,
            clock_steps: 0,
            fault: None,
            overruns: 0,
            realtime: false,
        }
    }

    /// This plant's session id.
    pub fn session(&self) -> u64 {
        self.fleet.session()
    }

    /// The most internal steps a Reset may allow one Step ([`DEFAULT_STEP_BUDGET`]).
    pub fn set_step_budget(&mut self, budget: u64) {
        self.fleet.step_budget = budget;
    }

    /// Steps taken (for reports and tests).
    pub fn steps(&self) -> u64 {
        self.fleet.steps + self.clock_steps
    }

    /// Commands answered.
    pub fn replies(&self) -> u64 {
        self.replies
    }

    /// The plant of the current run.
    pub fn plant(&self) -> Option<Plant> {
        self.fleet.fleet().and_then(|f| f.plant(0))
    }

    /// Realtime clock: the error that halted the current run's clock, if any.
    pub fn clock_fault(&self) -> Option<Status> {
        self.fault.map(|f| f.0)
    }

    /// A reply with `status` to `(seq, client)`, carrying the current state.
    fn reply(&self, (seq, client): (u64, u64), status: Status) -> StateMsg {
        let mut s = StateMsg {
            status: status as u16,
            seq,
            session: self.session(),
            client,
            overruns: self.overruns,
            ..Default::default()
        };
        // The state the fleet keeps after every change (no second evaluation of the outputs).
        if let Some(f) = self.fleet.fleet() {
            s.time = f.states()[0].time;
            s.outputs = f.states()[0].outputs.to_array();
        }
        s
    }

    /// The current state as a reply to nobody (realtime publishing); it
    /// carries the clock's fault, if the clock halted.
    pub fn state_now(&self) -> StateMsg {
        let key = self.last.map_or((0, 0), |l| (l.seq, l.client));
        let mut s = self.reply(key, Status::Ok);
        s.flags = STATE_FLAG_PERIODIC;
        if let Some((status, value)) = self.fault {
            s.status = status as u16;
            s.value = value;
        }
        s
    }

    /// Realtime clock: step the current run by `dt` with the held torques.
    /// A step error halts the run's clock: no more steps until the next
    /// Reset, and every later publication ([`PlantServer::state_now`]) and
    /// reply carries the error. Returns whether it stepped.
    pub fn clock_step(&mut self, dt: f64) -> bool {
        if self.fault.is_some() {
            return false;
        }
        let Some(fleet) = self.fleet.fleet_mut() else { return false };
        let held = fleet.inputs(0).expect("a run has its robot");
        match fleet.step_with(dt, 1, |_| held).map(|s| s[0].result.clone()) {
            Ok(Ok(_)) => {
                self.clock_steps += 1;
                true
            }
            Ok(Err(e)) => {
                self.fault = Some(step_status(&e));
                false
            }
            Err(_) => false,
        }
    }

    /// Bytes that are not a command (wrong size or magic): an error reply,
    /// with seq/client taken from the bytes where they are there.
    pub fn malformed(&mut self, bytes: &[u8]) -> StateMsg {
        let (seq, client, detail, value) = malformed_fields(bytes, crate::msg::COMMAND_MAGIC);
        self.replies += 1;
        StateMsg { detail, value, ..self.reply((seq, client), Status::Malformed) }
    }

    /// Answer one command. Exactly one reply; at most one step.
    pub fn handle(&mut self, cmd: &Command) -> StateMsg {
        self.replies += 1;
        let key = (cmd.seq, cmd.client);
        let kind = Kind::from_u16(cmd.kind);
        let header = (cmd.magic, cmd.version);
        if let Some((status, detail, value)) =
            check_header(crate::msg::COMMAND_MAGIC, header, (cmd.kind, kind.is_some()), &cmd.reserved())
        {
            return StateMsg { detail, value, ..self.reply(key, status) };
        }
        let kind = kind.expect("checked with the header");
        if let Some(last) = self.last.filter(|l| (l.seq, l.client) == key) {
            return last;
        }
        let reset = kind == Kind::Reset;
        // A halted clock answers every command of the run with its fault: asked as a Get, so
        // that the sequence rules still apply and nothing changes. A realtime Step only holds
        // its torques.
        let kind = match kind {
            Kind::Reset => FleetKind::Reset,
            _ if self.fault.is_some() => FleetKind::Get,
            Kind::Step if self.realtime => FleetKind::SetInputs,
            Kind::Step => FleetKind::Step,
            Kind::SetInputs => FleetKind::SetInputs,
            Kind::Get => FleetKind::Get,
        };
        let torques = [RobotInput { tau_drive: cmd.tau_drive, tau_steer: cmd.tau_steer }];
        let entries: &[RobotInput] = if kind == FleetKind::Get { &[] } else { &torques };
        let fc = FleetCommand {
            magic: crate::msg::FLEET_COMMAND_MAGIC,
            version: cmd.version,
            kind: kind as u16,
            flags: 0,
            count: entries.len() as u32,
            seq: cmd.seq,
            session: cmd.session,
            client: cmd.client,
            dt: cmd.dt,
            robots: 1,
            first: 0,
            initial: cmd.initial,
            params: cmd.params,
            solver_integrator: cmd.solver_integrator,
            _pad0: 0,
            solver_rtol: cmd.solver_rtol,
            solver_atol: cmd.solver_atol,
            solver_max_step: cmd.solver_max_step,
            solver_min_step: cmd.solver_min_step,
            solver_max_steps: cmd.solver_max_steps,
        };
        let h = self.fleet.handle(&fc, Entries::Typed(entries));
        let mut r = self.reply(key, Status::Ok);
        if h.status != Status::Ok as u16 {
            (r.status, r.detail, r.value) = (h.status, h.detail, h.value);
        } else if reset {
            self.fault = None;
        } else if let Some((status, value)) = self.fault {
            (r.status, r.value) = (status as u16, value);
        } else if kind != FleetKind::Get {
            let e = self.fleet.entry(0);
            (r.status, r.detail, r.value, r.internal_steps) = (e.status, e.detail, e.value, e.internal_steps);
        }
        // A command of the run's sequence (not a refused one): what a duplicate gets.
        if self.fleet.last_key() == Some(key) {
            self.last = Some(r);
        }
        r
    }
}

/// How the plant's time advances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// One step per Step command, of the command's dt.
    Lockstep,
    /// Steps of 1/rate s at wall-clock rate with the latest command's torques
    /// held; the state is published after every step.
    Realtime {
        /// Steps (and publications) per second.
        rate: f64,
    },
}

/// The realtime clock of one robot (does nothing in lockstep). Sans-IO: the
/// caller passes the instants in.
pub struct Ticker {
    period: Option<Duration>,
    next: Instant,
}

impl Ticker {
    /// For a clock, starting at `now`.
    pub fn new(clock: Clock, now: Instant) -> Self {
        let period = match clock {
            Clock::Lockstep => None,
            Clock::Realtime { rate } => Some(Duration::from_secs_f64(1.0 / rate)),
        };
        Ticker { period, next: now + period.unwrap_or_default() }
    }

    /// Time from `now` to the next tick (None in lockstep).
    pub fn until_next(&self, now: Instant) -> Option<Duration> {
        self.period.map(|_| self.next.saturating_duration_since(now))
    }

    /// If a tick is due at `clock()`: step the plant one period with the held
    /// torques ([`PlantServer::clock_step`]: a step error halts the run's
    /// clock and is published, never swallowed), count an overrun when late by more than a
    /// period or when the step took longer than one, and return the state to
    /// publish.
    pub fn tick(&mut self, clock: &mut dyn FnMut() -> Instant, server: &mut PlantServer) -> Option<StateMsg> {
        let period = self.period?;
        let now = clock();
        if now < self.next {
            return None;
        }
        let late = now - self.next;
        server.clock_step(period.as_secs_f64());
        let after = clock();
        let took = after.saturating_duration_since(now);
        self.next += period;
        if late > period || took > period {
            server.overruns += 1;
            // Do not try to catch up a backlog: resume the rate from now.
            if self.next < after {
                self.next = after + period;
            }
        }
        Some(server.state_now())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spherebot_plant::{Inputs, Scenario, SolverSettings};

    fn fig3() -> Scenario {
        Scenario::builtin("paper-fig3").expect("builtin")
    }

    fn reset_cmd(seq: u64, client: u64) -> Command {
        let sc = fig3();
        Command::reset(seq, client, &sc.params, &sc.initial, &sc.solver)
    }

    #[test]
    fn busy_reply_echoes_the_header_and_keeps_the_header_checks() {
        let step = Command::step(7, 77, 5, 0.01, Inputs::new(1.0, 0.0));
        let r = busy_reply(&step.encode(), 77, 64);
        assert_eq!((r.status, r.seq, r.client, r.session, r.detail), (Status::Busy as u16, 7, 5, 77, 64));
        assert_eq!((r.time, r.internal_steps, r.flags), (0.0, 0, 0));
        assert!(!Status::Busy.is_success());
        let r = busy_reply(&Command { version: 3, ..step }.encode(), 77, 64);
        assert_eq!((r.status, r.detail, r.seq), (Status::BadVersion as u16, 3, 7), "an old client learns its version");
        let r = busy_reply(&Command { kind: 42, ..step }.encode(), 77, 64);
        assert_eq!((r.status, r.detail, r.value), (Status::Malformed as u16, 6, 42.0));
        let r = busy_reply(&step.encode()[..100], 77, 64);
        assert_eq!((r.status, r.detail, r.value, r.seq, r.client), (Status::Malformed as u16, u32::MAX, 100.0, 7, 5));
        // The code is new in version 4, and no retired code is reused.
        assert_eq!(Status::Busy as u16, 23);
        assert!(!crate::msg::RETIRED_STATUS_CODES.contains(&(Status::Busy as u16)));
        assert_eq!(crate::msg::FORMAT_VERSION, 4);
    }

    #[test]
    fn protocol_rules() {
        let mut s = PlantServer::with_session(77);
        let step = |seq, session| Command::step(seq, session, 5, 0.01, Inputs::new(1.0, 0.0));
        // A Step with session 0 (a controller that never reset) gets NeedsReset,
        // a foreign non-zero session SessionMismatch (docs/protocol.md).
        assert_eq!(s.handle(&step(1, 0)).status, Status::NeedsReset as u16);
        assert_eq!(s.handle(&step(1, 12)).status, Status::SessionMismatch as u16);
        let r = s.handle(&reset_cmd(0, 5));
        assert_eq!(r.status, Status::Ok as u16);
        assert_eq!(r.session, 77);
        assert_eq!(s.handle(&step(1, 0)).status, Status::NeedsReset as u16, "session 0 after a reset too");
        let a = s.handle(&step(1, 77));
        assert_eq!(a.status, Status::Ok as u16);
        assert_eq!(s.steps(), 1);
        assert_eq!(s.handle(&step(1, 77)), a, "duplicate gets the stored reply");
        assert_eq!(s.steps(), 1, "never stepped twice");
        assert_eq!(s.handle(&step(0, 77)).status, Status::StaleSeq as u16);
        assert_eq!(s.handle(&step(3, 77)).status, Status::SeqGap as u16);
        let mut bad = step(2, 77);
        bad.dt = -1.0;
        assert_eq!(s.handle(&bad).status, Status::InvalidDt as u16);
        let mut bad = step(3, 77);
        bad.tau_steer = f64::NAN;
        let r = s.handle(&bad);
        assert_eq!(r.status, Status::NonFinite as u16);
        assert_eq!(r.detail, field::TAU_STEER, "NonFinite names the torque");
        let mut bad = step(4, 77);
        bad.version = 9;
        let r = s.handle(&bad);
        assert_eq!(r.status, Status::BadVersion as u16);
        assert_eq!(r.detail, 9, "BadVersion detail = the version received");
        let mut bad = step(4, 77);
        bad.kind = 42;
        let r = s.handle(&bad);
        assert_eq!(
            (r.status, r.detail, r.value),
            (Status::Malformed as u16, 6, 42.0),
            "Malformed: offset of kind, the kind"
        );
        for (at, set) in
            [(8, (|c: &mut Command| c.flags = 5) as fn(&mut Command)), (12, |c| c._pad0 = 5), (292, |c| c._pad1 = 5)]
        {
            let mut bad = step(4, 77);
            set(&mut bad);
            let r = s.handle(&bad);
            assert_eq!((r.status, r.detail, r.value), (Status::Malformed as u16, at, 5.0), "reserved field at {at}");
        }
        let r = s.malformed(&[1, 2, 3]);
        assert_eq!((r.status, r.detail, r.value), (Status::Malformed as u16, u32::MAX, 3.0), "too short for a magic");
        let r = s.malformed(&[7; 336]);
        let magic = u32::from_le_bytes([7; 4]) as f64;
        assert_eq!(
            (r.status, r.detail, r.value),
            (Status::Malformed as u16, 0, magic),
            "wrong magic: offset 0, what it held"
        );
        let mut short = crate::msg::COMMAND_MAGIC.to_le_bytes().to_vec();
        short.resize(100, 0);
        let r = s.malformed(&short);
        assert_eq!(
            (r.status, r.detail, r.value),
            (Status::Malformed as u16, u32::MAX, 100.0),
            "wrong size: the length"
        );
        assert_eq!(s.steps(), 1, "no malformed command stepped");
        let b = s.handle(&step(4, 77));
        assert_eq!(b.status, Status::Ok as u16);
        assert_eq!(s.steps(), 2);
        assert!((b.time - 0.02).abs() < 1e-15);
    }

    /// Regression: a Reset with seq = u64::MAX followed by a Step overflowed
    /// `last_seq + 1` (a panic in debug builds, which ended the server
    /// thread; in release the Step got StaleSeq). The sequence counts modulo 2^64.
    #[test]
    fn reset_at_u64_max_then_step_wraps_to_zero() {
        let mut s = PlantServer::with_session(3);
        assert_eq!(s.handle(&reset_cmd(u64::MAX, 9)).status, Status::Ok as u16);
        let r = s.handle(&Command::step(0, 3, 9, 0.01, Inputs::new(1.0, 0.0)));
        assert_eq!(r.status, Status::Ok as u16, "{r:?}");
        assert_eq!(s.steps(), 1);
        // u64::MAX after 0 is one behind modulo 2^64: stale, not stepped.
        let r = s.handle(&Command::step(u64::MAX, 3, 9, 0.01, Inputs::new(1.0, 0.0)));
        assert_eq!((r.status, r.value), (Status::StaleSeq as u16, 0.0));
        // 2^63 ahead is as far behind as ahead: counted as stale; 2^63 − 1 ahead is a gap.
        let r = s.handle(&Command::step(1 << 63, 3, 9, 0.01, Inputs::new(1.0, 0.0)));
        assert_eq!(r.status, Status::StaleSeq as u16);
        let r = s.handle(&Command::step((1 << 63) - 1, 3, 9, 0.01, Inputs::new(1.0, 0.0)));
        assert_eq!(r.status, Status::SeqGap as u16);
        assert_eq!(s.steps(), 1);
        assert_eq!(s.handle(&Command::step(1, 3, 9, 0.01, Inputs::new(1.0, 0.0))).status, Status::Ok as u16);
        assert_eq!(s.handle(&Command::step(3, 3, 9, 0.01, Inputs::new(1.0, 0.0))).status, Status::SeqGap as u16);
    }

    /// Regression: BadReset's `detail` was u32::MAX for every
    /// parameter and solver error; it is the field's index (docs/protocol.md, "detail and value").
    #[test]
    fn bad_reset_detail_is_the_field_index() {
        type Case = (&'static str, fn(&mut Command), u32, f64);
        let cases: [Case; 8] = [
            ("R < 0", |c| c.params[0] = -1.0, field::PARAMS, -1.0),
            ("l >= R", |c| c.params[1] = 0.5, field::PARAMS + 1, 0.5),
            ("friction < 0", |c| c.params[15] = -0.5, field::PARAMS + 15, -0.5),
            ("integrator code", |c| c.solver_integrator = 7, field::SOLVER_INTEGRATOR, 7.0),
            ("rtol 0", |c| c.solver_rtol = 0.0, field::SOLVER_RTOL, 0.0),
            ("atol < 0", |c| c.solver_atol = -1.0, field::SOLVER_ATOL, -1.0),
            ("min_step 0", |c| c.solver_min_step = 0.0, field::SOLVER_MIN_STEP, 0.0),
            ("max_steps 0", |c| c.solver_max_steps = 0, field::SOLVER_MAX_STEPS, 0.0),
        ];
        for (what, edit, detail, value) in cases {
            let mut s = PlantServer::with_session(1);
            let mut c = reset_cmd(0, 2);
            edit(&mut c);
            let r = s.handle(&c);
            assert_eq!(r.status, Status::BadReset as u16, "{what}");
            assert_eq!(r.detail, detail, "{what}");
            assert_eq!(r.value, value, "{what}");
        }
        let mut s = PlantServer::with_session(1);
        let mut c = reset_cmd(0, 2);
        c.solver_max_step = -1.0;
        assert_eq!(s.handle(&c).detail, field::SOLVER_MAX_STEP);
        assert_eq!(field::SOLVER_MAX_STEPS, 33);
        assert_eq!(field::TAU_STEER, 35);
    }

    /// Regression: NaN in a Reset value gave NonFinite with no
    /// field named; `detail` is now the field's index, `value` the value.
    #[test]
    fn non_finite_reset_names_the_field() {
        for (i, at) in [(2usize, "initial"), (17, "params"), (34, "tau_drive"), (35, "tau_steer")] {
            let mut s = PlantServer::with_session(1);
            let mut c = reset_cmd(0, 2);
            match i {
                0..=11 => c.initial[i] = f64::INFINITY,
                12..=27 => c.params[i - 12] = f64::NAN,
                34 => c.tau_drive = f64::NAN,
                _ => c.tau_steer = f64::NEG_INFINITY,
            }
            let r = s.handle(&c);
            assert_eq!(r.status, Status::NonFinite as u16, "{at}");
            assert_eq!(r.detail, i as u32, "{at}");
            assert!(!r.value.is_finite(), "{at}");
            assert!(s.plant().is_none(), "no run started");
        }
    }

    /// Regression: the Reset reply's contact force used zero
    /// torque. The Reset's torque fields are the initial torques, so the
    /// reply is `simulate`'s t = 0 row.
    #[test]
    fn reset_reply_uses_the_initial_torques() {
        let sc = fig3();
        let u0 = sc.inputs.at(0.0);
        assert!(u0.tau_drive != 0.0, "paper-fig3 drives from t = 0");
        let mut s = PlantServer::with_session(1);
        let mut c = reset_cmd(0, 2);
        (c.tau_drive, c.tau_steer) = (u0.tau_drive, u0.tau_steer);
        let r = s.handle(&c);
        let mut first = None;
        sc.run(
            |t, o| {
                if t == 0.0 && first.is_none() {
                    first = Some(o.to_array())
                }
            },
            |_| {},
        )
        .expect("simulate");
        assert_eq!(r.outputs, first.expect("t = 0 row"), "Reset reply = simulate's t = 0 row");
        // Zero torques in the Reset (what older controllers send) keep the old meaning.
        let mut plain = PlantServer::with_session(1);
        let r0 = plain.handle(&reset_cmd(0, 2));
        let direct = sc.plant().expect("plant");
        assert_eq!(r0.outputs, direct.outputs().to_array());
        assert_ne!(r0.outputs, r.outputs);
    }

    /// Regression: in `--clock realtime`, `Ticker::tick` ignored
    /// step errors and went on publishing Ok. The error is now published,
    /// the clock halts (no further steps) and replies carry it until a Reset.
    #[test]
    fn realtime_step_error_is_published_and_halts_the_clock() {
        let sc = fig3();
        let mut s = PlantServer::with_session(1);
        s.realtime = true;
        // One internal step allowed; a 1 s period needs at least 20 (max_step 50 ms).
        let solver = SolverSettings { max_steps: 1, ..sc.solver };
        let r = s.handle(&Command::reset(0, 2, &sc.params, &sc.initial, &solver));
        assert_eq!(r.status, Status::Ok as u16);
        let t0 = Instant::now();
        let mut at = t0;
        let mut clock = || at;
        let mut ticker = Ticker::new(Clock::Realtime { rate: 1.0 }, t0);
        assert!(ticker.tick(&mut clock, &mut s).is_none(), "not due yet");
        at = t0 + Duration::from_secs(1);
        let mut clock = || at;
        let p = ticker.tick(&mut clock, &mut s).expect("due");
        assert_eq!(p.status, Status::TooManySteps as u16, "{p:?}");
        assert_ne!(p.flags & STATE_FLAG_PERIODIC, 0);
        assert_eq!(p.time, 0.0, "state kept");
        assert_eq!(s.clock_fault(), Some(Status::TooManySteps));
        at = t0 + Duration::from_secs(2);
        let mut clock = || at;
        let p = ticker.tick(&mut clock, &mut s).expect("due");
        assert_eq!(p.status, Status::TooManySteps as u16);
        assert_eq!(s.steps(), 0, "a halted clock does not step");
        let r = s.handle(&Command::step(1, 1, 2, 0.01, Inputs::new(1.0, 0.0)));
        assert_eq!(r.status, Status::TooManySteps as u16, "replies carry the fault");
        let r = s.handle(&Command::reset(0, 2, &sc.params, &sc.initial, &sc.solver));
        assert_eq!(r.status, Status::Ok as u16);
        assert_eq!(s.clock_fault(), None, "a Reset clears it");
        at = t0 + Duration::from_secs(3);
        let mut clock = || at;
        let p = ticker.tick(&mut clock, &mut s).expect("due");
        assert_eq!(p.status, Status::Ok as u16);
        assert_eq!(s.steps(), 1);
    }
}
