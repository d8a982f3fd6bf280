//! The transport-agnostic plant server: one [`PlantServer`] per robot turns
//! each command into exactly one reply, steps at most once per command, and
//! answers duplicates from its memory.

use spherebot_plant::{ContactViolation, Inputs, Plant, StepError};

use crate::msg::{Command, Kind, StateMsg, Status, FORMAT_VERSION, N_INITIAL, N_PARAMS};

/// A random, non-zero id (seeded by the OS through `RandomState`, mixed with
/// the time and process id), used for plant sessions and controller ids.
pub fn random_id() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0));
    h.write_u32(std::process::id());
    h.finish().max(1)
}

/// The reply of a bare ping-pong server (benchmarks): Ok, echoing seq and client.
pub fn bare_reply(cmd: &Command, session: u64) -> StateMsg {
    StateMsg { seq: cmd.seq, client: cmd.client, session, ..Default::default() }
}

struct Run {
    plant: Plant,
    client: u64,
    last_seq: u64,
    last_reply: StateMsg,
}

/// One robot's plant behind the message protocol (README "Protocol").
pub struct PlantServer {
    session: u64,
    run: Option<Run>,
    /// Steps taken (for reports and tests).
    pub steps: u64,
    /// Commands answered.
    pub replies: u64,
    /// Realtime clock: overruns so far (copied into every reply).
    pub overruns: u64,
    /// Realtime clock: a Step command only sets the held torques (the clock
    /// steps the plant), and is answered with the current state.
    pub realtime: bool,
}

impl PlantServer {
    /// A server with a fresh random session id and no run.
    pub fn new() -> Self {
        Self::with_session(random_id())
    }

    /// A server with a given session id (tests).
    pub fn with_session(session: u64) -> Self {
        PlantServer { session, run: None, steps: 0, replies: 0, overruns: 0, realtime: false }
    }

    /// This plant's session id.
    pub fn session(&self) -> u64 {
        self.session
    }

    /// The plant of the current run.
    pub fn plant(&self) -> Option<&Plant> {
        self.run.as_ref().map(|r| &r.plant)
    }

    /// The plant of the current run, mutable (the realtime clock steps it).
    pub fn plant_mut(&mut self) -> Option<&mut Plant> {
        self.run.as_mut().map(|r| &mut r.plant)
    }

    fn reply(&self, cmd: &Command, status: Status) -> StateMsg {
        let mut s = StateMsg {
            status: status as u16,
            seq: cmd.seq,
            session: self.session,
            client: cmd.client,
            overruns: self.overruns,
            ..Default::default()
        };
        if let Some(r) = &self.run {
            s.time = r.plant.time();
            s.outputs = r.plant.outputs().to_array();
        }
        s
    }

    /// The current state as a reply to nobody (realtime publishing).
    pub fn state_now(&self) -> StateMsg {
        let mut s = self.reply(&Command::default(), Status::Ok);
        s.flags = crate::msg::STATE_FLAG_PERIODIC;
        if let Some(r) = &self.run {
            s.seq = r.last_seq;
            s.client = r.client;
        }
        s
    }

    /// Bytes that are not a command (wrong size or magic): an error reply,
    /// with seq/client taken from the bytes where they are there.
    pub fn malformed(&mut self, bytes: &[u8]) -> StateMsg {
        let mut cmd = Command::default();
        let word = |at: usize| bytes.get(at..at + 8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
        cmd.seq = word(16).unwrap_or(0);
        cmd.client = word(32).unwrap_or(0);
        self.replies += 1;
        self.reply(&cmd, Status::Malformed)
    }

    /// Answer one command. Exactly one reply; at most one step.
    pub fn handle(&mut self, cmd: &Command) -> StateMsg {
        self.replies += 1;
        if cmd.magic != crate::msg::COMMAND_MAGIC {
            return self.reply(cmd, Status::Malformed);
        }
        if cmd.version != FORMAT_VERSION {
            let mut r = self.reply(cmd, Status::BadVersion);
            r.detail = cmd.version as u32;
            return r;
        }
        let Some(kind) = Kind::from_u16(cmd.kind) else {
            let mut r = self.reply(cmd, Status::Malformed);
            r.detail = cmd.kind as u32;
            return r;
        };
        // A duplicate (same controller, same seq as the last answered) gets the stored reply.
        if let Some(r) = &self.run {
            if r.client == cmd.client && r.last_seq == cmd.seq {
                return r.last_reply;
            }
        }
        if kind == Kind::Reset {
            if cmd.session != 0 && cmd.session != self.session {
                return self.reply(cmd, Status::SessionMismatch);
            }
            return self.reset(cmd);
        }
        if cmd.session != self.session {
            return self.reply(cmd, if cmd.session == 0 { Status::NeedsReset } else { Status::SessionMismatch });
        }
        let Some(run) = &self.run else {
            return self.reply(cmd, Status::NeedsReset);
        };
        if run.client != cmd.client {
            return self.reply(cmd, Status::NeedsReset);
        }
        if cmd.seq < run.last_seq {
            let mut r = self.reply(cmd, Status::StaleSeq);
            r.value = run.last_seq as f64;
            return r;
        }
        if cmd.seq > run.last_seq + 1 {
            let mut r = self.reply(cmd, Status::SeqGap);
            r.value = run.last_seq as f64;
            return r;
        }
        let reply = match kind {
            Kind::Step if self.realtime => self.set_inputs(cmd),
            Kind::Step => self.step(cmd),
            Kind::SetInputs => self.set_inputs(cmd),
            Kind::Get | Kind::Reset => self.reply(cmd, Status::Ok),
        };
        let run = self.run.as_mut().expect("checked above");
        run.last_seq = cmd.seq;
        run.last_reply = reply;
        reply
    }

    fn reset(&mut self, cmd: &Command) -> StateMsg {
        let finite = cmd.initial.iter().chain(cmd.params.iter()).all(|v| v.is_finite());
        if !finite {
            return self.reply(cmd, Status::NonFinite);
        }
        let Some((params, init, solver)) = cmd.reset_contents() else {
            let mut r = self.reply(cmd, Status::BadReset);
            r.detail = (N_INITIAL + N_PARAMS) as u32;
            return r;
        };
        let plant = match Plant::new(params, init, solver) {
            Ok(p) => p,
            Err(e) => {
                let name = match &e {
                    spherebot_plant::BuildError::Initial { name, .. } => Some(*name),
                    _ => None,
                };
                let mut r = self.reply(cmd, Status::BadReset);
                r.detail = name
                    .and_then(|n| spherebot_plant::InitialConditions::FIELDS.iter().position(|f| f.name == n))
                    .unwrap_or(u32::MAX as usize) as u32;
                return r;
            }
        };
        self.run = Some(Run { plant, client: cmd.client, last_seq: cmd.seq, last_reply: StateMsg::default() });
        let reply = self.reply(cmd, Status::Ok);
        self.run.as_mut().expect("just set").last_reply = reply;
        reply
    }

    fn set_inputs(&mut self, cmd: &Command) -> StateMsg {
        let run = self.run.as_mut().expect("checked by handle");
        match run.plant.set_inputs(cmd.inputs()) {
            Ok(()) => self.reply(cmd, Status::Ok),
            Err(e) => self.step_error(cmd, &e),
        }
    }

    fn step(&mut self, cmd: &Command) -> StateMsg {
        let run = self.run.as_mut().expect("checked by handle");
        match run.plant.step(cmd.dt, Inputs::new(cmd.tau_drive, cmd.tau_steer)) {
            Ok(rep) => {
                self.steps += 1;
                let mut r = self.reply(cmd, Status::Ok);
                r.internal_steps = rep.internal_steps;
                if let Some(c) = rep.contact {
                    r.status = Status::WarningContact as u16;
                    let (d, t) = match c {
                        ContactViolation::LiftOff { time, .. } => (1, time),
                        ContactViolation::Slip { time, .. } => (2, time),
                    };
                    r.detail = d;
                    r.value = t;
                }
                r
            }
            Err(e) => self.step_error(cmd, &e),
        }
    }

    fn step_error(&self, cmd: &Command, e: &StepError) -> StateMsg {
        let (status, value) = match *e {
            StepError::InvalidStep { dt } => (Status::InvalidDt, dt),
            StepError::NonFiniteInput { value, .. } => (Status::NonFinite, value),
            StepError::Singularity { lean, .. } => (Status::Singularity, lean),
            StepError::ToleranceNotMet { lean, .. } => (Status::Tolerance, lean),
            StepError::TooManySteps { lean, .. } => (Status::TooManySteps, lean),
            // An overflow is an integrator failure, not the singularity: non-terminal, like Tolerance.
            StepError::Overflow { lean, .. } => (Status::Tolerance, lean),
        };
        let mut r = self.reply(cmd, status);
        r.value = value;
        r
    }
}

impl Default for PlantServer {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spherebot_plant::Scenario;

    #[test]
    fn protocol_rules() {
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        let mut s = PlantServer::with_session(77);
        let step = |seq, session| Command::step(seq, session, 5, 0.01, Inputs::new(1.0, 0.0));
        assert_eq!(s.handle(&step(1, 0)).status, Status::NeedsReset as u16);
        assert_eq!(s.handle(&step(1, 12)).status, Status::SessionMismatch as u16);
        let r = s.handle(&Command::reset(0, 5, &sc.params, &sc.initial, &sc.solver));
        assert_eq!(r.status, Status::Ok as u16);
        assert_eq!(r.session, 77);
        let a = s.handle(&step(1, 77));
        assert_eq!(a.status, Status::Ok as u16);
        assert_eq!(s.steps, 1);
        assert_eq!(s.handle(&step(1, 77)), a, "duplicate gets the stored reply");
        assert_eq!(s.steps, 1, "never stepped twice");
        assert_eq!(s.handle(&step(0, 77)).status, Status::StaleSeq as u16);
        assert_eq!(s.handle(&step(3, 77)).status, Status::SeqGap as u16);
        let mut bad = step(2, 77);
        bad.dt = -1.0;
        assert_eq!(s.handle(&bad).status, Status::InvalidDt as u16);
        let mut bad = step(3, 77);
        bad.tau_drive = f64::NAN;
        assert_eq!(s.handle(&bad).status, Status::NonFinite as u16);
        let mut bad = step(4, 77);
        bad.version = 9;
        assert_eq!(s.handle(&bad).status, Status::BadVersion as u16);
        assert_eq!(s.malformed(&[1, 2, 3]).status, Status::Malformed as u16);
        let b = s.handle(&step(4, 77));
        assert_eq!(b.status, Status::Ok as u16);
        assert_eq!(s.steps, 2);
        assert!((b.time - 0.02).abs() < 1e-15);
    }
}
