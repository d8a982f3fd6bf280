//! The rules both servers follow (a robot is a fleet of one): the header
//! check, the session/sequence state machine, the numbering of a command's
//! fields, the step budget and how plant errors become statuses. A leaf:
//! it knows the messages and the plant, no server.

use spherebot_plant::{BuildError, InitialConditions, ParamError, Params, SolverSettings, StepError};

use crate::msg::{Command, Status, FORMAT_VERSION};

/// The numbering of a command's values used by `StateMsg::detail` for
/// [`Status::BadReset`] and [`Status::NonFinite`] (docs/protocol.md, "detail and value"):
/// the index of the value in the command, counting `initial` (0–11),
/// `params` (12–27), the solver settings (28–33), then the torques (34, 35).
pub mod field {
    use crate::msg::{N_INITIAL, N_PARAMS};

    /// `initial[i]` is `INITIAL + i`.
    pub const INITIAL: u32 = 0;
    /// `params[i]` is `PARAMS + i`.
    pub const PARAMS: u32 = N_INITIAL as u32;
    /// `solver_integrator` (an unknown integrator code).
    pub const SOLVER_INTEGRATOR: u32 = (N_INITIAL + N_PARAMS) as u32;
    /// `solver_rtol`.
    pub const SOLVER_RTOL: u32 = SOLVER_INTEGRATOR + 1;
    /// `solver_atol`.
    pub const SOLVER_ATOL: u32 = SOLVER_INTEGRATOR + 2;
    /// `solver_max_step`.
    pub const SOLVER_MAX_STEP: u32 = SOLVER_INTEGRATOR + 3;
    /// `solver_min_step`.
    pub const SOLVER_MIN_STEP: u32 = SOLVER_INTEGRATOR + 4;
    /// `solver_max_steps`.
    pub const SOLVER_MAX_STEPS: u32 = SOLVER_INTEGRATOR + 5;
    /// `tau_drive` (Step, SetInputs, and the initial torque of a Reset).
    pub const TAU_DRIVE: u32 = SOLVER_INTEGRATOR + 6;
    /// `tau_steer` (Step, SetInputs, and the initial torque of a Reset).
    pub const TAU_STEER: u32 = SOLVER_INTEGRATOR + 7;
    /// No single field (not used by this plant today; reserved).
    pub const NONE: u32 = u32::MAX;
}

/// The first thing wrong with the header of a command, robot or fleet, as
/// (status, detail, value): its magic (against `want_magic`), version,
/// reserved fields (offset, value) and kind (value, whether it is known).
/// The offsets are the same in [`Command`] and [`crate::msg::FleetCommand`].
pub(crate) fn check_header(
    want_magic: u32,
    (magic, version): (u32, u16),
    kind: (u16, bool),
    reserved: &[(usize, u64)],
) -> Option<(Status, u32, f64)> {
    if magic != want_magic {
        return Some((Status::Malformed, 0, magic as f64));
    }
    if version != FORMAT_VERSION {
        return Some((Status::BadVersion, version as u32, 0.0));
    }
    if let Some(&(at, v)) = reserved.iter().find(|(_, v)| *v != 0) {
        return Some((Status::Malformed, at as u32, v as f64));
    }
    if !kind.1 {
        return Some((Status::Malformed, KIND_OFFSET, kind.0 as f64));
    }
    None
}

/// Byte offset of `kind` (the detail of a Malformed unknown kind).
const KIND_OFFSET: u32 = core::mem::offset_of!(Command, kind) as u32;

/// What the reply to bytes that are not a command carries: (seq, client,
/// detail, value). seq and client are read where the bytes reach them (the
/// same offsets in every command), else 0; detail 0 with the magic found, or
/// 0xFFFFFFFF with the number of bytes when the magic is right but the size is not.
pub(crate) fn malformed_fields(bytes: &[u8], magic: u32) -> (u64, u64, u32, f64) {
    let word = |at: usize| bytes.get(at..at + 8).map_or(0, |b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
    let found = bytes.get(..4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")));
    let (detail, value) = match found {
        Some(m) if m != magic => (0, m as f64),
        _ => (u32::MAX, bytes.len() as f64),
    };
    (word(16), word(32), detail, value)
}

/// A run's place in its controller's sequence.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Cursor {
    pub client: u64,
    pub last_seq: u64,
}

/// What the session and sequence rules make of a command: the one state
/// machine of both servers (a robot is a fleet of one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Admission {
    /// The last command again: answer with the stored reply.
    Duplicate,
    /// A reset this plant may carry out.
    Reset,
    /// The next command of the run.
    Next,
    /// Refused, with this status and value.
    Refused(Status, f64),
}

/// Admit a command (`session`, `client`, `seq`, whether it is a reset) to
/// the plant with session id `session` and run `run`.
pub(crate) fn admit(session: u64, run: Option<Cursor>, cmd: (u64, u64, u64), reset: bool) -> Admission {
    let (cmd_session, client, seq) = cmd;
    if let Some(r) = run {
        if r.client == client && r.last_seq == seq {
            return Admission::Duplicate;
        }
    }
    if reset {
        return if cmd_session != 0 && cmd_session != session {
            Admission::Refused(Status::SessionMismatch, 0.0)
        } else {
            Admission::Reset
        };
    }
    // Session 0 is "any" for a Reset only: another command with session 0
    // comes from a controller that never reset (NeedsReset); any other
    // foreign session from one of a plant that has restarted.
    if cmd_session != session {
        return Admission::Refused(if cmd_session == 0 { Status::NeedsReset } else { Status::SessionMismatch }, 0.0);
    }
    let Some(r) = run.filter(|r| r.client == client) else {
        return Admission::Refused(Status::NeedsReset, 0.0);
    };
    // The sequence counts modulo 2^64 (after u64::MAX comes 0): behind the
    // last one by at most 2^63 is stale, any other distance but 1 a gap.
    match seq.wrapping_sub(r.last_seq) {
        1 => Admission::Next,
        d if d >= 1 << 63 => Admission::Refused(Status::StaleSeq, r.last_seq as f64),
        _ => Admission::Refused(Status::SeqGap, r.last_seq as f64),
    }
}

/// The plant's default step budget: the most internal integrator steps one
/// Step may take (the default of [`SolverSettings::max_steps`]; about 1 s of
/// work, docs/protocol.md). A Reset asking for more is refused.
pub const DEFAULT_STEP_BUDGET: u64 = SolverSettings::DEFAULT.max_steps;

/// A Reset's `max_steps` over the plant's step budget: (field, value) of its BadReset.
pub(crate) fn over_budget(solver: &SolverSettings, budget: u64) -> Option<(u32, f64)> {
    (solver.max_steps > budget).then_some((field::SOLVER_MAX_STEPS, solver.max_steps as f64))
}

/// The protocol status of a failed step and the value it carries (dt, the
/// torque, the lean): what the bus plants answer, and the status the Python
/// package raises with.
pub fn step_status(e: &StepError) -> (Status, f64) {
    match *e {
        StepError::InvalidStep { dt } => (Status::InvalidDt, dt),
        StepError::NonFiniteInput { value, .. } => (Status::NonFinite, value),
        StepError::ToleranceNotMet { lean, .. } => (Status::Tolerance, lean),
        StepError::TooManySteps { lean, .. } => (Status::TooManySteps, lean),
        // An overflow is an integrator failure: like Tolerance.
        StepError::Overflow { lean, .. } => (Status::Tolerance, lean),
    }
}

/// The field (see [`field`]) and the value a plant build error names.
pub(crate) fn build_error_field(e: &BuildError) -> (u32, f64) {
    match e {
        BuildError::Initial { name, value, .. } => {
            let i = InitialConditions::FIELDS.iter().position(|f| f.name == *name);
            (i.map_or(field::NONE, |i| field::INITIAL + i as u32), *value)
        }
        BuildError::Param(ParamError::OutOfBounds { name, value, .. }) => {
            let i = Params::FIELDS.iter().position(|f| f.name == *name);
            (i.map_or(field::NONE, |i| field::PARAMS + i as u32), *value)
        }
        BuildError::Param(ParamError::Unknown { .. }) => (field::NONE, f64::NAN),
        BuildError::Solver(s) => {
            let f = match s.name {
                "integrator" => field::SOLVER_INTEGRATOR,
                "rtol" => field::SOLVER_RTOL,
                "atol" => field::SOLVER_ATOL,
                "max_step" => field::SOLVER_MAX_STEP,
                "min_step" => field::SOLVER_MIN_STEP,
                "max_steps" => field::SOLVER_MAX_STEPS,
                _ => field::NONE,
            };
            (f, s.value)
        }
    }
}
