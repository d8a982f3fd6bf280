//! The two bus messages: [`Command`] (controller → plant) and [`StateMsg`]
//! (plant → controller). Fixed layout (`#[repr(C)]`, explicit padding, no
//! implicit padding), little-endian on the wire. iceoryx2 sends them as they
//! are in memory; Zenoh sends [`Command::encode`] / [`StateMsg::encode`] bytes.
//! `bus/README.md` documents every field's offset, type and unit.

use iceoryx2::prelude::ZeroCopySend;
use spherebot_plant::{InitialConditions, Inputs, Integrator, Outputs, Params, SolverSettings, N_OUTPUTS};

/// `Command::magic`: the bytes `SBCM` read as a little-endian u32.
pub const COMMAND_MAGIC: u32 = u32::from_le_bytes(*b"SBCM");
/// `StateMsg::magic`: the bytes `SBST` read as a little-endian u32.
pub const STATE_MAGIC: u32 = u32::from_le_bytes(*b"SBST");
/// Format version of both messages. A plant answers any other version with
/// [`Status::BadVersion`].
pub const FORMAT_VERSION: u16 = 1;
/// Number of parameters in a reset (MODEL.md order, [`Params::FIELDS`]).
pub const N_PARAMS: usize = 16;
/// Number of initial conditions in a reset ([`InitialConditions::FIELDS`]).
pub const N_INITIAL: usize = 12;
/// `StateMsg::flags` bit: a realtime-clock publication (not a reply to a command).
pub const STATE_FLAG_PERIODIC: u32 = 1;
/// Size of [`Command`] in bytes.
pub const COMMAND_SIZE: usize = 336;
/// Size of [`StateMsg`] in bytes.
pub const STATE_SIZE: usize = 288;

/// What a command asks for (`Command::kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum Kind {
    /// Advance `dt` seconds with the torques held (zero-order hold).
    Step = 1,
    /// Start a fresh run from the carried initial conditions, parameters and
    /// solver settings; the sequence restarts at this command's `seq`.
    Reset = 2,
    /// Set the held torques without stepping (outputs then show them).
    SetInputs = 3,
    /// Report the state, change nothing.
    Get = 4,
}

impl Kind {
    /// From the wire value.
    pub fn from_u16(v: u16) -> Option<Kind> {
        match v {
            1 => Some(Kind::Step),
            2 => Some(Kind::Reset),
            3 => Some(Kind::SetInputs),
            4 => Some(Kind::Get),
            _ => None,
        }
    }
}

/// `StateMsg::status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum Status {
    /// Done.
    Ok = 0,
    /// Done, but the contact-validity check failed during the step (lift-off
    /// or slip; `detail` = 1 lift-off, 2 slip; `value` = time of the violation).
    WarningContact = 1,
    /// Not a command: wrong size or magic, unknown kind. State unchanged.
    Malformed = 10,
    /// `version` is not [`FORMAT_VERSION`]. State unchanged.
    BadVersion = 11,
    /// A torque (or a reset value) is not finite (`detail` = its field
    /// index, `crate::core::field`; `value` = the value). State unchanged.
    NonFinite = 12,
    /// `dt` is not finite and > 0 (`value` = dt). State unchanged.
    InvalidDt = 13,
    /// The lean singularity cos(lean) = 0 (`value` = lean, rad). Last good state kept; terminal.
    Singularity = 14,
    /// The integrator could not keep its tolerance (`value` = lean, rad). State unchanged.
    Tolerance = 15,
    /// The step needs more internal steps than allowed. State unchanged.
    TooManySteps = 16,
    /// `seq` is older than the last one answered (`value` = last seq answered). Not stepped.
    StaleSeq = 17,
    /// `seq` skips ahead of last + 1 (`value` = last seq answered). Not stepped.
    SeqGap = 18,
    /// `session` is not this plant's: the plant restarted, its state is lost, reset needed.
    SessionMismatch = 19,
    /// No run (no reset yet, or the run belongs to another controller): reset needed.
    NeedsReset = 20,
    /// A reset with invalid parameters, initial conditions or solver settings
    /// (`detail` = the field index, `crate::core::field`; `value` = the
    /// rejected value). Previous run kept; no `seq` used.
    BadReset = 21,
}

impl Status {
    /// From the wire value.
    pub fn from_u16(v: u16) -> Option<Status> {
        use Status::*;
        [
            Ok,
            WarningContact,
            Malformed,
            BadVersion,
            NonFinite,
            InvalidDt,
            Singularity,
            Tolerance,
            TooManySteps,
            StaleSeq,
            SeqGap,
            SessionMismatch,
            NeedsReset,
            BadReset,
        ]
        .into_iter()
        .find(|s| *s as u16 == v)
    }

    /// Ok or a warning: the command was carried out.
    pub fn is_success(self) -> bool {
        matches!(self, Status::Ok | Status::WarningContact)
    }

    /// A short explanation for users.
    pub fn describe(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::WarningContact => "ok, but the contact-validity check failed (lift-off or slip)",
            Status::Malformed => "malformed message (size, magic or kind)",
            Status::BadVersion => "message format version not supported",
            Status::NonFinite => "a value is not finite",
            Status::InvalidDt => "step size dt must be finite and > 0",
            Status::Singularity => "lean singularity (cos(lean) = 0): the model cannot go on",
            Status::Tolerance => "the integrator could not meet its tolerance",
            Status::TooManySteps => "the step needs too many internal steps",
            Status::StaleSeq => "stale sequence number (older than the last one answered)",
            Status::SeqGap => "out-of-order sequence number (skips ahead)",
            Status::SessionMismatch => "plant restarted: state lost, reset needed",
            Status::NeedsReset => "no run for this controller: reset needed",
            Status::BadReset => "reset rejected: invalid parameters, initial conditions or solver settings",
        }
    }
}

/// Controller → plant. 336 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("spherebot::Command")]
#[repr(C)]
pub struct Command {
    /// [`COMMAND_MAGIC`].
    pub magic: u32,
    /// [`FORMAT_VERSION`].
    pub version: u16,
    /// [`Kind`] as u16.
    pub kind: u16,
    /// Flags, none defined yet: send 0.
    pub flags: u32,
    /// Explicit padding, 0.
    pub _pad0: u32,
    /// Sequence number; a reset starts a run at its own seq, each later command is seq + 1.
    pub seq: u64,
    /// The plant session this command is meant for (from an earlier reply); 0 = any (resets only).
    pub session: u64,
    /// The controller's id (random per connection), non-zero.
    pub client: u64,
    /// Step size, s (Step).
    pub dt: f64,
    /// Drive torque, N·m (Step, SetInputs; Reset: held from t = 0).
    pub tau_drive: f64,
    /// Steer torque, N·m (Step, SetInputs; Reset: held from t = 0).
    pub tau_steer: f64,
    /// Initial conditions in [`InitialConditions::FIELDS`] order (Reset).
    pub initial: [f64; N_INITIAL],
    /// Parameters in [`Params::FIELDS`] order (Reset).
    pub params: [f64; N_PARAMS],
    /// Integrator code (`Integrator::code`: see README) (Reset).
    pub solver_integrator: i32,
    /// Explicit padding, 0.
    pub _pad1: u32,
    /// Relative tolerance (Reset).
    pub solver_rtol: f64,
    /// Absolute tolerance (Reset).
    pub solver_atol: f64,
    /// Largest internal step, s (Reset).
    pub solver_max_step: f64,
    /// Smallest internal step, s (Reset).
    pub solver_min_step: f64,
    /// Most internal steps per step (Reset).
    pub solver_max_steps: u64,
}

/// Plant → controller: the reply to one command. 288 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("spherebot::State")]
#[repr(C)]
pub struct StateMsg {
    /// [`STATE_MAGIC`].
    pub magic: u32,
    /// [`FORMAT_VERSION`].
    pub version: u16,
    /// [`Status`] as u16.
    pub status: u16,
    /// Status detail (see [`Status`]), else 0.
    pub detail: u32,
    /// Flags: bit 0 ([`STATE_FLAG_PERIODIC`]) = a realtime-clock publication, not a reply.
    pub flags: u32,
    /// The command's seq this answers (0 when it could not be read).
    pub seq: u64,
    /// This plant process's session id (random per start, non-zero).
    pub session: u64,
    /// The command's client id this answers.
    pub client: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Internal integrator steps of the step just done.
    pub internal_steps: u64,
    /// Realtime clock: steps that overran their period so far; lockstep 0.
    pub overruns: u64,
    /// Every public output of MODEL.md, in [`Outputs::FIELDS`] order.
    pub outputs: [f64; N_OUTPUTS],
    /// Status value (see [`Status`]), else 0.
    pub value: f64,
}

impl Default for Command {
    fn default() -> Self {
        Command {
            magic: COMMAND_MAGIC,
            version: FORMAT_VERSION,
            kind: Kind::Get as u16,
            flags: 0,
            _pad0: 0,
            seq: 0,
            session: 0,
            client: 0,
            dt: 0.0,
            tau_drive: 0.0,
            tau_steer: 0.0,
            initial: [0.0; N_INITIAL],
            params: [0.0; N_PARAMS],
            solver_integrator: 0,
            _pad1: 0,
            solver_rtol: 0.0,
            solver_atol: 0.0,
            solver_max_step: 0.0,
            solver_min_step: 0.0,
            solver_max_steps: 0,
        }
    }
}

impl Default for StateMsg {
    fn default() -> Self {
        StateMsg {
            magic: STATE_MAGIC,
            version: FORMAT_VERSION,
            status: Status::Ok as u16,
            detail: 0,
            flags: 0,
            seq: 0,
            session: 0,
            client: 0,
            time: 0.0,
            internal_steps: 0,
            overruns: 0,
            outputs: [0.0; N_OUTPUTS],
            value: 0.0,
        }
    }
}

/// A fixed-layout reader/writer of little-endian fields.
struct Le<'a> {
    b: &'a [u8],
    at: usize,
}

impl Le<'_> {
    fn u16(&mut self) -> u16 {
        let v = u16::from_le_bytes(self.b[self.at..self.at + 2].try_into().expect("2 bytes"));
        self.at += 2;
        v
    }
    fn u32(&mut self) -> u32 {
        let v = u32::from_le_bytes(self.b[self.at..self.at + 4].try_into().expect("4 bytes"));
        self.at += 4;
        v
    }
    fn u64(&mut self) -> u64 {
        let v = u64::from_le_bytes(self.b[self.at..self.at + 8].try_into().expect("8 bytes"));
        self.at += 8;
        v
    }
    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
}

/// Why bytes are not a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Wrong length.
    #[error("message is {got} bytes, expected {want}")]
    Size {
        /// Received.
        got: usize,
        /// Expected.
        want: usize,
    },
    /// Wrong magic.
    #[error("bad magic {0:#010x}")]
    Magic(u32),
}

impl Command {
    /// A step command.
    pub fn step(seq: u64, session: u64, client: u64, dt: f64, inputs: Inputs) -> Self {
        Command {
            kind: Kind::Step as u16,
            seq,
            session,
            client,
            dt,
            tau_drive: inputs.tau_drive,
            tau_steer: inputs.tau_steer,
            ..Default::default()
        }
    }

    /// A set-inputs command.
    pub fn set_inputs(seq: u64, session: u64, client: u64, inputs: Inputs) -> Self {
        Command { kind: Kind::SetInputs as u16, ..Command::step(seq, session, client, 0.0, inputs) }
    }

    /// A reset command carrying everything a fresh run needs.
    pub fn reset(seq: u64, client: u64, params: &Params, init: &InitialConditions, solver: &SolverSettings) -> Self {
        let mut c = Command { kind: Kind::Reset as u16, seq, session: 0, client, ..Default::default() };
        for (i, f) in InitialConditions::FIELDS.iter().enumerate() {
            c.initial[i] = (f.get)(init);
        }
        for (i, f) in Params::FIELDS.iter().enumerate() {
            c.params[i] = (f.get)(params);
        }
        c.solver_integrator = solver.integrator.code();
        c.solver_rtol = solver.rtol;
        c.solver_atol = solver.atol;
        c.solver_max_step = solver.max_step;
        c.solver_min_step = solver.min_step;
        c.solver_max_steps = solver.max_steps;
        c
    }

    /// The torques.
    pub fn inputs(&self) -> Inputs {
        Inputs::new(self.tau_drive, self.tau_steer)
    }

    /// The reset's parameters, initial conditions and solver settings
    /// (`None` for an unknown integrator code).
    pub fn reset_contents(&self) -> Option<(Params, InitialConditions, SolverSettings)> {
        let mut init = InitialConditions::default();
        for (i, f) in InitialConditions::FIELDS.iter().enumerate() {
            (f.set)(&mut init, self.initial[i]);
        }
        let mut params = Params::default();
        for (i, f) in Params::FIELDS.iter().enumerate() {
            (f.set)(&mut params, self.params[i]);
        }
        let solver = SolverSettings {
            integrator: Integrator::from_code(self.solver_integrator)?,
            rtol: self.solver_rtol,
            atol: self.solver_atol,
            max_step: self.solver_max_step,
            min_step: self.solver_min_step,
            max_steps: self.solver_max_steps,
        };
        Some((params, init, solver))
    }

    /// Little-endian bytes (the Zenoh payload).
    pub fn encode(&self) -> [u8; COMMAND_SIZE] {
        let mut b = [0u8; COMMAND_SIZE];
        let mut at = 0;
        let mut put = |x: &[u8]| {
            b[at..at + x.len()].copy_from_slice(x);
            at += x.len();
        };
        put(&self.magic.to_le_bytes());
        put(&self.version.to_le_bytes());
        put(&self.kind.to_le_bytes());
        put(&self.flags.to_le_bytes());
        put(&self._pad0.to_le_bytes());
        put(&self.seq.to_le_bytes());
        put(&self.session.to_le_bytes());
        put(&self.client.to_le_bytes());
        put(&self.dt.to_le_bytes());
        put(&self.tau_drive.to_le_bytes());
        put(&self.tau_steer.to_le_bytes());
        for v in self.initial.iter().chain(self.params.iter()) {
            put(&v.to_le_bytes());
        }
        put(&self.solver_integrator.to_le_bytes());
        put(&self._pad1.to_le_bytes());
        for v in [self.solver_rtol, self.solver_atol, self.solver_max_step, self.solver_min_step] {
            put(&v.to_le_bytes());
        }
        put(&self.solver_max_steps.to_le_bytes());
        debug_assert_eq!(at, COMMAND_SIZE);
        b
    }

    /// From little-endian bytes. Only size and magic are checked here;
    /// version and kind are the plant's business (it answers them).
    pub fn decode(b: &[u8]) -> Result<Self, DecodeError> {
        if b.len() != COMMAND_SIZE {
            return Err(DecodeError::Size { got: b.len(), want: COMMAND_SIZE });
        }
        let mut r = Le { b, at: 0 };
        let magic = r.u32();
        if magic != COMMAND_MAGIC {
            return Err(DecodeError::Magic(magic));
        }
        let mut c = Command {
            magic,
            version: r.u16(),
            kind: r.u16(),
            flags: r.u32(),
            _pad0: r.u32(),
            seq: r.u64(),
            session: r.u64(),
            client: r.u64(),
            dt: r.f64(),
            tau_drive: r.f64(),
            tau_steer: r.f64(),
            ..Default::default()
        };
        for v in c.initial.iter_mut() {
            *v = r.f64();
        }
        for v in c.params.iter_mut() {
            *v = r.f64();
        }
        c.solver_integrator = r.u32() as i32;
        c._pad1 = r.u32();
        c.solver_rtol = r.f64();
        c.solver_atol = r.f64();
        c.solver_max_step = r.f64();
        c.solver_min_step = r.f64();
        c.solver_max_steps = r.u64();
        Ok(c)
    }
}

impl StateMsg {
    /// The status (`None` for a value this version does not know).
    pub fn status(&self) -> Option<Status> {
        Status::from_u16(self.status)
    }

    /// The outputs as the plant library's type.
    pub fn outputs(&self) -> Outputs {
        Outputs::from_array(&self.outputs)
    }

    /// Little-endian bytes (the Zenoh payload).
    pub fn encode(&self) -> [u8; STATE_SIZE] {
        let mut b = [0u8; STATE_SIZE];
        let mut at = 0;
        let mut put = |x: &[u8]| {
            b[at..at + x.len()].copy_from_slice(x);
            at += x.len();
        };
        put(&self.magic.to_le_bytes());
        put(&self.version.to_le_bytes());
        put(&self.status.to_le_bytes());
        put(&self.detail.to_le_bytes());
        put(&self.flags.to_le_bytes());
        put(&self.seq.to_le_bytes());
        put(&self.session.to_le_bytes());
        put(&self.client.to_le_bytes());
        put(&self.time.to_le_bytes());
        put(&self.internal_steps.to_le_bytes());
        put(&self.overruns.to_le_bytes());
        for v in self.outputs {
            put(&v.to_le_bytes());
        }
        put(&self.value.to_le_bytes());
        debug_assert_eq!(at, STATE_SIZE);
        b
    }

    /// From little-endian bytes (size and magic checked).
    pub fn decode(b: &[u8]) -> Result<Self, DecodeError> {
        if b.len() != STATE_SIZE {
            return Err(DecodeError::Size { got: b.len(), want: STATE_SIZE });
        }
        let mut r = Le { b, at: 0 };
        let magic = r.u32();
        if magic != STATE_MAGIC {
            return Err(DecodeError::Magic(magic));
        }
        let mut s = StateMsg {
            magic,
            version: r.u16(),
            status: r.u16(),
            detail: r.u32(),
            flags: r.u32(),
            seq: r.u64(),
            session: r.u64(),
            client: r.u64(),
            time: r.f64(),
            internal_steps: r.u64(),
            overruns: r.u64(),
            ..Default::default()
        };
        for v in s.outputs.iter_mut() {
            *v = r.f64();
        }
        s.value = r.f64();
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn layout_has_no_implicit_padding() {
        assert_eq!(size_of::<Command>(), COMMAND_SIZE);
        assert_eq!(align_of::<Command>(), 8);
        assert_eq!(size_of::<StateMsg>(), STATE_SIZE);
        assert_eq!(align_of::<StateMsg>(), 8);
        assert_eq!(offset_of!(Command, kind), 6);
        assert_eq!(offset_of!(Command, seq), 16);
        assert_eq!(offset_of!(Command, dt), 40);
        assert_eq!(offset_of!(Command, initial), 64);
        assert_eq!(offset_of!(Command, params), 160);
        assert_eq!(offset_of!(Command, solver_integrator), 288);
        assert_eq!(offset_of!(Command, solver_rtol), 296);
        assert_eq!(offset_of!(Command, solver_max_steps), 328);
        assert_eq!(offset_of!(StateMsg, seq), 16);
        assert_eq!(offset_of!(StateMsg, time), 40);
        assert_eq!(offset_of!(StateMsg, outputs), 64);
        assert_eq!(offset_of!(StateMsg, value), 280);
        assert_eq!(N_PARAMS, Params::FIELDS.len());
        assert_eq!(N_INITIAL, InitialConditions::FIELDS.len());
    }

    #[test]
    #[allow(unsafe_code)] // the crate's only unsafe: reading a message's bytes in a test (SAFETY below)
    fn encode_equals_memory_layout_and_round_trips() {
        let sc = spherebot_plant::Scenario::builtin("paper-fig3").expect("builtin");
        let c = Command::reset(7, 99, &sc.params, &sc.initial, &sc.solver);
        let bytes = c.encode();
        // SAFETY: Command is repr(C), 336 bytes, without implicit padding
        // (checked above), so all its bytes are initialised.
        let mem: &[u8] = unsafe { core::slice::from_raw_parts((&c as *const Command).cast::<u8>(), COMMAND_SIZE) };
        if cfg!(target_endian = "little") {
            assert_eq!(&bytes[..], mem);
        }
        assert_eq!(Command::decode(&bytes), Ok(c));
        let mut s = StateMsg { seq: 3, session: 5, client: 9, time: 0.25, value: -1.5, ..Default::default() };
        s.outputs[26] = 42.0;
        assert_eq!(StateMsg::decode(&s.encode()), Ok(s));
        assert!(matches!(Command::decode(&bytes[..10]), Err(DecodeError::Size { .. })));
    }
}
