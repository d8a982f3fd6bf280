//! The two bus messages: [`Command`] (controller → plant) and [`StateMsg`]
//! (plant → controller). Fixed layout (`#[repr(C)]`, explicit padding, no
//! implicit padding), little-endian on the wire. iceoryx2 sends them as they
//! are in memory; Zenoh sends [`Command::encode`] / [`StateMsg::encode`] bytes.
//! `docs/protocol.md` lists every field's offset, type and unit, generated
//! from the layout tables here (`cargo xtask docs`).

use core::mem::{offset_of, size_of};

use spherebot_plant::{InitialConditions, Inputs, Integrator, Outputs, Params, SolverSettings};

pub use spherebot_plant::{N_INITIAL, N_OUTPUTS, N_PARAMS};

/// `Command::magic`: the bytes `SBCM` read as a little-endian u32.
pub const COMMAND_MAGIC: u32 = u32::from_le_bytes(*b"SBCM");
/// `StateMsg::magic`: the bytes `SBST` read as a little-endian u32.
pub const STATE_MAGIC: u32 = u32::from_le_bytes(*b"SBST");
/// Format version of every message, robot and fleet alike. A plant answers
/// any other version with [`Status::BadVersion`]. 2: the state message
/// carries the outputs added with the singularity-free state (`drive_angle`
/// … `imu_az`, after the earlier ones), and status 14 (`singularity`) is
/// retired. 3: reserved fields (`flags`, `_pad…`) must be zero, a command
/// with one that is not is [`Status::Malformed`] (`detail` = its byte
/// offset); a seq behind the last one by less than 2^63 (mod 2^64) is
/// [`Status::StaleSeq`]; the fleet messages share this version. 4: status
/// 23 ([`Status::Busy`]): a plant whose request queue is full answers it
/// (nothing done, state unchanged, send again later).
pub const FORMAT_VERSION: u16 = 4;
/// Status codes that are retired: never sent, never reused (14 was the lean
/// singularity of format version 1).
pub const RETIRED_STATUS_CODES: [u16; 1] = [14];
/// `StateMsg::flags` bit: a realtime-clock publication (not a reply to a command).
pub const STATE_FLAG_PERIODIC: u32 = 1;
/// Size of [`Command`] in bytes.
pub const COMMAND_SIZE: usize = 336;
/// Size of [`StateMsg`] in bytes.
pub const STATE_SIZE: usize = 376;

/// The wire type of one message field (little-endian on the wire).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireType {
    /// `uint16_t`.
    U16,
    /// `uint32_t`.
    U32,
    /// `uint64_t`.
    U64,
    /// `int32_t`.
    I32,
    /// IEEE 754 `double`.
    F64,
}

impl WireType {
    /// Size in bytes.
    pub fn size(self) -> usize {
        match self {
            WireType::U16 => 2,
            WireType::U32 | WireType::I32 => 4,
            WireType::U64 | WireType::F64 => 8,
        }
    }

    /// The C type (`<stdint.h>`).
    pub fn c_type(self) -> &'static str {
        match self {
            WireType::U16 => "uint16_t",
            WireType::U32 => "uint32_t",
            WireType::U64 => "uint64_t",
            WireType::I32 => "int32_t",
            WireType::F64 => "double",
        }
    }

    /// The Python ctypes type.
    pub fn ctypes_type(self) -> &'static str {
        match self {
            WireType::U16 => "ctypes.c_uint16",
            WireType::U32 => "ctypes.c_uint32",
            WireType::U64 => "ctypes.c_uint64",
            WireType::I32 => "ctypes.c_int32",
            WireType::F64 => "ctypes.c_double",
        }
    }
}

/// One field of a message's layout, as the generated bindings and the codec see it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WireField {
    /// Rust field name (`_pad0` for padding).
    pub name: &'static str,
    /// Element type.
    pub ty: WireType,
    /// Number of elements (1 for a scalar).
    pub count: usize,
    /// For an array, the name of its length constant (`N_OUTPUTS`, ...).
    pub len: Option<&'static str>,
    /// Byte offset in the message.
    pub offset: usize,
    /// The field's documentation.
    pub doc: &'static str,
}

/// A field type that has a little-endian wire form.
trait Wire: Copy {
    const TYPE: WireType;
    const COUNT: usize;
    /// Write at the start of `b`.
    fn put(&self, b: &mut [u8]);
    /// Read from the start of `b` (long enough: the message size was checked).
    fn take(b: &[u8]) -> Self;
}

macro_rules! scalar_wire {
    ($($t:ty => $w:ident),*) => {$(
        impl Wire for $t {
            const TYPE: WireType = WireType::$w;
            const COUNT: usize = 1;
            fn put(&self, b: &mut [u8]) {
                b[..size_of::<$t>()].copy_from_slice(&self.to_le_bytes());
            }
            fn take(b: &[u8]) -> Self {
                <$t>::from_le_bytes(b[..size_of::<$t>()].try_into().expect("message size checked"))
            }
        }
    )*};
}
scalar_wire!(u16 => U16, u32 => U32, u64 => U64, i32 => I32, f64 => F64);

impl<const N: usize> Wire for [f64; N] {
    const TYPE: WireType = WireType::F64;
    const COUNT: usize = N;
    fn put(&self, b: &mut [u8]) {
        for (k, v) in self.iter().enumerate() {
            v.put(&mut b[8 * k..]);
        }
    }
    fn take(b: &[u8]) -> Self {
        core::array::from_fn(|k| f64::take(&b[8 * k..]))
    }
}

macro_rules! len_name {
    () => {
        None
    };
    ($n:ident) => {
        Some(stringify!($n))
    };
}

/// Declares a message struct once; its layout table (for the bindings), and
/// its little-endian writer and reader (for the codec) follow from it.
macro_rules! wire_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident, $table:ident {
            $(
                $(#[doc = $doc:literal])*
                pub $f:ident : $t:ty $(=> $n:ident)?,
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(zerocopy::IntoBytes, zerocopy::FromBytes, zerocopy::Immutable, zerocopy::KnownLayout)]
        pub struct $name {
            $( $(#[doc = $doc])* pub $f: $t, )*
        }

        #[doc = concat!("The layout of [`", stringify!($name), "`]: every field in order, with its wire type and byte offset.")]
        pub const $table: &[WireField] = &[
            $( WireField {
                name: stringify!($f),
                ty: <$t as Wire>::TYPE,
                count: <$t as Wire>::COUNT,
                len: len_name!($($n)?),
                offset: offset_of!($name, $f),
                doc: concat!($($doc),*),
            }, )*
        ];

        // One codec for every message; not every message is written (or
        // appended, or read) both ways in this crate.
        #[allow(dead_code)]
        impl $name {
            /// Write every field at its offset, little-endian: the wire
            /// form field by field (what a big-endian host runs, and what
            /// the tests hold the copy of the bytes to).
            fn write_fields(&self, b: &mut [u8]) {
                $( Wire::put(&self.$f, &mut b[offset_of!($name, $f)..]); )*
            }

            /// Read every field from its offset (`b` has the message's size).
            fn read_fields(b: &[u8]) -> Self {
                $name { $( $f: Wire::take(&b[offset_of!($name, $f)..]), )* }
            }

            /// The wire form into the start of `b`. On a little-endian host
            /// it is the value's bytes (`#[repr(C)]`, no implicit padding:
            /// `IntoBytes` checks that when it compiles), copied at once.
            fn write_le(&self, b: &mut [u8]) {
                #[cfg(target_endian = "little")]
                b[..size_of::<Self>()].copy_from_slice(zerocopy::IntoBytes::as_bytes(self));
                #[cfg(not(target_endian = "little"))]
                self.write_fields(b);
            }

            /// The wire form appended to `out`.
            fn append_le(&self, out: &mut Vec<u8>) {
                #[cfg(target_endian = "little")]
                out.extend_from_slice(zerocopy::IntoBytes::as_bytes(self));
                #[cfg(not(target_endian = "little"))]
                {
                    let at = out.len();
                    out.resize(at + size_of::<Self>(), 0);
                    self.write_fields(&mut out[at..]);
                }
            }

            /// From the wire form at the start of `b` (long enough: the
            /// message size was checked).
            fn read_le(b: &[u8]) -> Self {
                #[cfg(target_endian = "little")]
                return zerocopy::FromBytes::read_from_bytes(&b[..size_of::<Self>()]).expect("message size checked");
                #[cfg(not(target_endian = "little"))]
                return Self::read_fields(b);
            }
        }
    };
}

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
    /// Every kind, in wire-value order.
    pub const ALL: [Kind; 4] = [Kind::Step, Kind::Reset, Kind::SetInputs, Kind::Get];

    /// From the wire value.
    pub fn from_u16(v: u16) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| *k as u16 == v)
    }

    /// The name the bindings use (`step`, `reset`, `set_inputs`, `get`).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Step => "step",
            Kind::Reset => "reset",
            Kind::SetInputs => "set_inputs",
            Kind::Get => "get",
        }
    }

    /// What the kind does, one line (docs/protocol.md's table of kinds).
    pub fn describe(self) -> &'static str {
        match self {
            Kind::Step => "advance `dt` seconds with the torques held (zero-order hold)",
            Kind::Reset => "start a fresh run from the carried initial conditions, parameters and solver settings; the sequence restarts at this command's `seq`",
            Kind::SetInputs => "set the held torques without stepping (outputs then show them)",
            Kind::Get => "report the state, change nothing",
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
    /// Not a command: wrong size or magic, unknown kind, a reserved field
    /// not zero (`detail` = the byte offset of the first wrong field, `value`
    /// = what it holds; a wrong size: `detail` = 0xFFFFFFFF, `value` = the
    /// bytes received). State unchanged.
    Malformed = 10,
    /// `version` is not [`FORMAT_VERSION`]. State unchanged.
    BadVersion = 11,
    /// A torque (or a reset value) is not finite (`detail` = its field
    /// index, `crate::core::field`; `value` = the value). State unchanged.
    NonFinite = 12,
    /// `dt` is not finite and > 0 (`value` = dt). State unchanged.
    InvalidDt = 13,
    // 14 is retired: it was `Singularity` (the lean singularity of the
    // Euler-angle state, format version 1). The state is singularity-free
    // since format version 2; 14 is never sent and never reused.
    /// The integrator could not keep its tolerance (`value` = lean, rad). State unchanged.
    Tolerance = 15,
    /// The step needs more internal steps than allowed. State unchanged.
    TooManySteps = 16,
    /// `seq` is behind the last one answered, by 1 to 2^63 counted modulo
    /// 2^64 (`value` = last seq answered). Not stepped.
    StaleSeq = 17,
    /// `seq` is ahead of last + 1, by 1 to 2^63 − 1 counted modulo 2^64
    /// (`value` = last seq answered). Not stepped.
    SeqGap = 18,
    /// `session` is not this plant's: the plant restarted, its state is lost, reset needed.
    SessionMismatch = 19,
    /// No run (no reset yet, or the run belongs to another controller): reset needed.
    NeedsReset = 20,
    /// A reset with invalid parameters, initial conditions or solver settings
    /// (`detail` = the field index, `crate::core::field`; `value` = the
    /// rejected value). Previous run kept; no `seq` used.
    BadReset = 21,
    /// Fleet messages only: the command's fleet size (`robots`) or entry
    /// count does not fit (`detail` = the size or count expected, `value` = the one received).
    FleetSize = 22,
    /// The plant's request queue is full ([`crate::bounds`]): nothing was
    /// done, the state is unchanged; send again later (the same `seq` is
    /// safe: it was not used). A reply of the transport, made without the
    /// plant's thread: `time`, `outputs` and `internal_steps` are 0, `detail`
    /// = the queue's capacity.
    Busy = 23,
}

impl Status {
    /// Every status, in wire-value order.
    pub const ALL: [Status; 15] = {
        use Status::*;
        [
            Ok,
            WarningContact,
            Malformed,
            BadVersion,
            NonFinite,
            InvalidDt,
            Tolerance,
            TooManySteps,
            StaleSeq,
            SeqGap,
            SessionMismatch,
            NeedsReset,
            BadReset,
            FleetSize,
            Busy,
        ]
    };

    /// From the wire value.
    pub fn from_u16(v: u16) -> Option<Status> {
        Status::ALL.into_iter().find(|s| *s as u16 == v)
    }

    /// The name the bindings use (`ok`, `warning_contact`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::WarningContact => "warning_contact",
            Status::Malformed => "malformed",
            Status::BadVersion => "bad_version",
            Status::NonFinite => "non_finite",
            Status::InvalidDt => "invalid_dt",
            Status::Tolerance => "tolerance",
            Status::TooManySteps => "too_many_steps",
            Status::StaleSeq => "stale_seq",
            Status::SeqGap => "seq_gap",
            Status::SessionMismatch => "session_mismatch",
            Status::NeedsReset => "needs_reset",
            Status::BadReset => "bad_reset",
            Status::FleetSize => "fleet_size",
            Status::Busy => "busy",
        }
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
            Status::Malformed => "malformed message (size, magic, kind or a reserved field not zero)",
            Status::BadVersion => "message format version not supported",
            Status::NonFinite => "a value is not finite",
            Status::InvalidDt => "step size dt must be finite and > 0",
            Status::Tolerance => "the integrator could not meet its tolerance",
            Status::TooManySteps => "the step needs too many internal steps",
            Status::StaleSeq => "stale sequence number (older than the last one answered)",
            Status::SeqGap => "out-of-order sequence number (skips ahead)",
            Status::SessionMismatch => "plant restarted: state lost, reset needed",
            Status::NeedsReset => "no run for this controller: reset needed",
            Status::BadReset => "reset rejected: invalid parameters, initial conditions or solver settings",
            Status::FleetSize => "fleet size or entry count does not fit the fleet",
            Status::Busy => {
                "the plant's request queue is full; nothing was done; the state is unchanged; send again later"
            }
        }
    }
}

wire_struct! {
/// Controller → plant. [`COMMAND_SIZE`] bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Command, COMMAND_FIELDS {
    /// [`COMMAND_MAGIC`].
    pub magic: u32,
    /// [`FORMAT_VERSION`].
    pub version: u16,
    /// [`Kind`] as u16.
    pub kind: u16,
    /// Flags, none defined yet: reserved, 0.
    pub flags: u32,
    /// Explicit padding: reserved, 0.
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
    pub initial: [f64; N_INITIAL] => N_INITIAL,
    /// Parameters in [`Params::FIELDS`] order (Reset).
    pub params: [f64; N_PARAMS] => N_PARAMS,
    /// Integrator code (`Integrator::code`: 0 dopri5, 1 rk4) (Reset).
    pub solver_integrator: i32,
    /// Explicit padding: reserved, 0.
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
}

wire_struct! {
/// Plant → controller: the reply to one command. [`STATE_SIZE`] bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct StateMsg, STATE_FIELDS {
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
    /// Every public output of docs/model.md, in [`Outputs::FIELDS`] order.
    pub outputs: [f64; N_OUTPUTS] => N_OUTPUTS,
    /// Status value (see [`Status`]), else 0.
    pub value: f64,
}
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
    /// The reserved fields, which must be zero: (byte offset, value).
    pub fn reserved(&self) -> [(usize, u64); 3] {
        [
            (offset_of!(Command, flags), self.flags.into()),
            (offset_of!(Command, _pad0), self._pad0.into()),
            (offset_of!(Command, _pad1), self._pad1.into()),
        ]
    }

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
        c.initial = init.to_array();
        c.params = params.to_array();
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
        let init = InitialConditions::from_array(&self.initial);
        let params = Params::from_array(&self.params);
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
        self.write_le(&mut b);
        b
    }

    /// From little-endian bytes. Only size and magic are checked here;
    /// version and kind are the plant's business (it answers them).
    pub fn decode(b: &[u8]) -> Result<Self, DecodeError> {
        if b.len() != COMMAND_SIZE {
            return Err(DecodeError::Size { got: b.len(), want: COMMAND_SIZE });
        }
        let c = Command::read_le(b);
        if c.magic != COMMAND_MAGIC {
            return Err(DecodeError::Magic(c.magic));
        }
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
        self.write_le(&mut b);
        b
    }

    /// From little-endian bytes (size and magic checked).
    pub fn decode(b: &[u8]) -> Result<Self, DecodeError> {
        if b.len() != STATE_SIZE {
            return Err(DecodeError::Size { got: b.len(), want: STATE_SIZE });
        }
        let s = StateMsg::read_le(b);
        if s.magic != STATE_MAGIC {
            return Err(DecodeError::Magic(s.magic));
        }
        Ok(s)
    }
}

// ---------------------------------------------------------------------------
// Fleet messages: one command steps N robots, one reply carries all their states.
// ---------------------------------------------------------------------------

/// `FleetCommand::magic`: the bytes `SBFC` read as a little-endian u32.
pub const FLEET_COMMAND_MAGIC: u32 = u32::from_le_bytes(*b"SBFC");
/// `FleetStateMsg::magic`: the bytes `SBFS` read as a little-endian u32.
pub const FLEET_STATE_MAGIC: u32 = u32::from_le_bytes(*b"SBFS");
/// Format version of the four fleet messages ([`FleetCommand`], [`RobotInput`],
/// [`FleetStateMsg`], [`RobotStateMsg`]): the protocol's one [`FORMAT_VERSION`]
/// (the fleet messages had their own, 1, before version 3).
pub const FLEET_FORMAT_VERSION: u16 = FORMAT_VERSION;
/// The largest fleet a plant accepts (`FleetCommand::robots`).
pub const MAX_FLEET_ROBOTS: u32 = 65_536;
/// Size of the [`FleetCommand`] header in bytes.
pub const FLEET_COMMAND_SIZE: usize = 328;
/// Size of one [`RobotInput`] entry in bytes.
pub const ROBOT_INPUT_SIZE: usize = 16;
/// Size of the [`FleetStateMsg`] header in bytes.
pub const FLEET_STATE_SIZE: usize = 56;
/// Size of one [`RobotStateMsg`] entry in bytes.
pub const ROBOT_STATE_SIZE: usize = 336;

/// What a fleet command asks for (`FleetCommand::kind`). 1–4 mean what
/// [`Kind`] means, for every robot of the fleet at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum FleetKind {
    /// Advance every robot `dt` seconds, robot `i` with entry `i`'s torques.
    Step = 1,
    /// Start a fresh run of `robots` robots, all from the carried initial
    /// conditions, parameters and solver settings; entry `i` (if any) holds
    /// robot `i`'s initial torques. The sequence restarts at this command's `seq`.
    Reset = 2,
    /// Set every robot's held torques without stepping.
    SetInputs = 3,
    /// Report every robot's state, change nothing (no entries).
    Get = 4,
    /// In the running fleet, reset robots `first … first + count − 1` from the
    /// carried contents (entries: their initial torques); the others keep
    /// their run. A command of the sequence (seq = last + 1).
    ResetRobots = 5,
}

impl FleetKind {
    /// Every kind, in wire-value order.
    pub const ALL: [FleetKind; 5] =
        [FleetKind::Step, FleetKind::Reset, FleetKind::SetInputs, FleetKind::Get, FleetKind::ResetRobots];

    /// From the wire value.
    pub fn from_u16(v: u16) -> Option<FleetKind> {
        FleetKind::ALL.into_iter().find(|k| *k as u16 == v)
    }

    /// The name the bindings use.
    pub fn name(self) -> &'static str {
        match self {
            FleetKind::Step => "step",
            FleetKind::Reset => "reset",
            FleetKind::SetInputs => "set_inputs",
            FleetKind::Get => "get",
            FleetKind::ResetRobots => "reset_robots",
        }
    }

    /// What the kind does, one line (docs/protocol.md's table of fleet kinds).
    pub fn describe(self) -> &'static str {
        match self {
            FleetKind::Step => "step every robot by `dt` with its entry's torques (N entries)",
            FleetKind::Reset => "start a fresh run of `robots` robots, all from the carried contents (0 or N entries: the initial torques)",
            FleetKind::SetInputs => "set every robot's held torques without stepping (N entries)",
            FleetKind::Get => "report every robot's state, change nothing (0 entries)",
            FleetKind::ResetRobots => "restart robots `first` … `first + count − 1` from the carried contents (entries = their initial torques); a command of the sequence",
        }
    }
}

wire_struct! {
/// Controller → plant, fleet command header. 328 bytes, alignment 8;
/// followed by `count` [`RobotInput`] entries (iceoryx2: this is the
/// sample's user header and the entries its slice payload; Zenoh: the
/// header's bytes, then the entries').
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct FleetCommand, FLEET_COMMAND_FIELDS {
    /// [`FLEET_COMMAND_MAGIC`].
    pub magic: u32,
    /// [`FLEET_FORMAT_VERSION`].
    pub version: u16,
    /// [`FleetKind`] as u16.
    pub kind: u16,
    /// Flags, none defined yet: reserved, 0.
    pub flags: u32,
    /// Number of RobotInput entries that follow.
    pub count: u32,
    /// Sequence number of the fleet; a Reset starts a run at its own seq, each later command is seq + 1.
    pub seq: u64,
    /// The plant session this command is meant for (from an earlier reply); 0 = any (Reset only).
    pub session: u64,
    /// The controller's id (random per connection), non-zero.
    pub client: u64,
    /// Step size, s, for every robot (Step).
    pub dt: f64,
    /// Fleet size: robots in the run (Reset: of the new run), 1 … MAX_FLEET_ROBOTS.
    pub robots: u32,
    /// First robot reset (ResetRobots), else 0.
    pub first: u32,
    /// Initial conditions in [`InitialConditions::FIELDS`] order (Reset, ResetRobots).
    pub initial: [f64; N_INITIAL] => N_INITIAL,
    /// Parameters in [`Params::FIELDS`] order (Reset, ResetRobots).
    pub params: [f64; N_PARAMS] => N_PARAMS,
    /// Integrator code (`Integrator::code`: 0 dopri5, 1 rk4) (Reset, ResetRobots).
    pub solver_integrator: i32,
    /// Explicit padding: reserved, 0.
    pub _pad0: u32,
    /// Relative tolerance (Reset, ResetRobots).
    pub solver_rtol: f64,
    /// Absolute tolerance (Reset, ResetRobots).
    pub solver_atol: f64,
    /// Largest internal step, s (Reset, ResetRobots).
    pub solver_max_step: f64,
    /// Smallest internal step, s (Reset, ResetRobots).
    pub solver_min_step: f64,
    /// Most internal steps per step (Reset, ResetRobots).
    pub solver_max_steps: u64,
}
}

wire_struct! {
/// One robot's torques in a fleet command. 16 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct RobotInput, ROBOT_INPUT_FIELDS {
    /// Drive torque, N·m (Step, SetInputs; Reset, ResetRobots: held from t = 0).
    pub tau_drive: f64,
    /// Steer torque, N·m (Step, SetInputs; Reset, ResetRobots: held from t = 0).
    pub tau_steer: f64,
}
}

wire_struct! {
/// Plant → controller, fleet reply header. 56 bytes, alignment 8; followed
/// by `count` [`RobotStateMsg`] entries, robot 0 first (iceoryx2: the
/// sample's user header and slice payload; Zenoh: header bytes, then entries).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct FleetStateMsg, FLEET_STATE_FIELDS {
    /// [`FLEET_STATE_MAGIC`].
    pub magic: u32,
    /// [`FLEET_FORMAT_VERSION`].
    pub version: u16,
    /// Fleet-level [`Status`] as u16: Ok = carried out (each robot's own status is in its entry).
    pub status: u16,
    /// Status detail (see [`Status`]), else 0.
    pub detail: u32,
    /// Number of RobotState entries that follow: the fleet size when Ok, 0 after a fleet-level error.
    pub count: u32,
    /// The command's seq this answers (0 when it could not be read).
    pub seq: u64,
    /// This plant process's session id (random per start, non-zero).
    pub session: u64,
    /// The command's client id this answers.
    pub client: u64,
    /// Robots in the run (0: no run).
    pub robots: u32,
    /// The robot a fleet-level status names (NonFinite initial torque of a reset), else 0.
    pub robot: u32,
    /// Status value (see [`Status`]), else 0.
    pub value: f64,
}
}

wire_struct! {
/// One robot's state in a fleet reply. 336 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct RobotStateMsg, ROBOT_STATE_FIELDS {
    /// This robot's [`Status`] as u16 (Ok, WarningContact, NonFinite, Tolerance, TooManySteps).
    pub status: u16,
    /// Explicit padding: reserved, 0.
    pub _pad0: u16,
    /// Status detail (as in `State.detail`), else 0.
    pub detail: u32,
    /// Internal integrator steps of this robot's step just done.
    pub internal_steps: u64,
    /// This robot's simulated time, s.
    pub time: f64,
    /// Status value (as in `State.value`), else 0.
    pub value: f64,
    /// Every public output of docs/model.md, in [`Outputs::FIELDS`] order.
    pub outputs: [f64; N_OUTPUTS] => N_OUTPUTS,
}
}

impl Default for FleetCommand {
    fn default() -> Self {
        FleetCommand {
            magic: FLEET_COMMAND_MAGIC,
            version: FLEET_FORMAT_VERSION,
            kind: FleetKind::Get as u16,
            flags: 0,
            count: 0,
            seq: 0,
            session: 0,
            client: 0,
            dt: 0.0,
            robots: 0,
            first: 0,
            initial: [0.0; N_INITIAL],
            params: [0.0; N_PARAMS],
            solver_integrator: 0,
            _pad0: 0,
            solver_rtol: 0.0,
            solver_atol: 0.0,
            solver_max_step: 0.0,
            solver_min_step: 0.0,
            solver_max_steps: 0,
        }
    }
}

impl Default for FleetStateMsg {
    fn default() -> Self {
        FleetStateMsg {
            magic: FLEET_STATE_MAGIC,
            version: FLEET_FORMAT_VERSION,
            status: Status::Ok as u16,
            detail: 0,
            count: 0,
            seq: 0,
            session: 0,
            client: 0,
            robots: 0,
            robot: 0,
            value: 0.0,
        }
    }
}

impl Default for RobotStateMsg {
    fn default() -> Self {
        RobotStateMsg {
            status: Status::Ok as u16,
            _pad0: 0,
            detail: 0,
            internal_steps: 0,
            time: 0.0,
            value: 0.0,
            outputs: [0.0; N_OUTPUTS],
        }
    }
}

impl RobotInput {
    /// From the plant library's inputs.
    pub fn new(inputs: Inputs) -> Self {
        RobotInput { tau_drive: inputs.tau_drive, tau_steer: inputs.tau_steer }
    }

    /// As the plant library's inputs.
    pub fn inputs(&self) -> Inputs {
        Inputs::new(self.tau_drive, self.tau_steer)
    }

    /// Entry `i` of the little-endian entries `b` (`b` holds at least `i + 1`).
    pub fn read_entry(b: &[u8], i: usize) -> Self {
        RobotInput::read_le(&b[i * ROBOT_INPUT_SIZE..])
    }
}

impl RobotStateMsg {
    /// The status (`None` for a value this version does not know).
    pub fn status(&self) -> Option<Status> {
        Status::from_u16(self.status)
    }

    /// The outputs as the plant library's type.
    pub fn outputs(&self) -> Outputs {
        Outputs::from_array(&self.outputs)
    }
}

/// Why bytes are not a fleet message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FleetDecodeError {
    /// Shorter than the header.
    #[error("fleet message is {got} bytes, shorter than its {header}-byte header")]
    Short {
        /// Received.
        got: usize,
        /// Header size.
        header: usize,
    },
    /// Wrong magic.
    #[error("bad magic {0:#010x}")]
    Magic(u32),
    /// The length is not the header's plus `count` entries.
    #[error("fleet message is {got} bytes, but its header announces {count} entries ({want} bytes)")]
    Count {
        /// Received.
        got: usize,
        /// Entries announced.
        count: u32,
        /// Bytes that would be.
        want: usize,
    },
}

impl FleetCommand {
    /// The reserved fields, which must be zero: (byte offset, value).
    pub fn reserved(&self) -> [(usize, u64); 2] {
        [(offset_of!(FleetCommand, flags), self.flags.into()), (offset_of!(FleetCommand, _pad0), self._pad0.into())]
    }

    /// The reset contents, as [`Command::reset`] carries them.
    pub fn with_reset_contents(mut self, params: &Params, init: &InitialConditions, solver: &SolverSettings) -> Self {
        self.initial = init.to_array();
        self.params = params.to_array();
        self.solver_integrator = solver.integrator.code();
        self.solver_rtol = solver.rtol;
        self.solver_atol = solver.atol;
        self.solver_max_step = solver.max_step;
        self.solver_min_step = solver.min_step;
        self.solver_max_steps = solver.max_steps;
        self
    }

    /// The reset's parameters, initial conditions and solver settings
    /// (`None` for an unknown integrator code).
    pub fn reset_contents(&self) -> Option<(Params, InitialConditions, SolverSettings)> {
        let c = Command {
            initial: self.initial,
            params: self.params,
            solver_integrator: self.solver_integrator,
            solver_rtol: self.solver_rtol,
            solver_atol: self.solver_atol,
            solver_max_step: self.solver_max_step,
            solver_min_step: self.solver_min_step,
            solver_max_steps: self.solver_max_steps,
            ..Default::default()
        };
        c.reset_contents()
    }

    /// Little-endian bytes of the header followed by the entries (the Zenoh
    /// payload), written into `out` (cleared first; its capacity is reused).
    pub fn encode_into(&self, entries: &[RobotInput], out: &mut Vec<u8>) {
        out.clear();
        out.reserve(FLEET_COMMAND_SIZE + entries.len() * ROBOT_INPUT_SIZE);
        FleetCommand { count: entries.len() as u32, ..*self }.append_le(out);
        for e in entries {
            e.append_le(out);
        }
    }

    /// The header and the entries' bytes (read them with
    /// [`RobotInput::read_entry`]); size, magic and count checked. Version
    /// and kind are the plant's business (it answers them).
    pub fn decode(b: &[u8]) -> Result<(Self, &[u8]), FleetDecodeError> {
        if b.len() < FLEET_COMMAND_SIZE {
            return Err(FleetDecodeError::Short { got: b.len(), header: FLEET_COMMAND_SIZE });
        }
        let h = FleetCommand::read_le(b);
        if h.magic != FLEET_COMMAND_MAGIC {
            return Err(FleetDecodeError::Magic(h.magic));
        }
        let want = FLEET_COMMAND_SIZE + h.count as usize * ROBOT_INPUT_SIZE;
        if b.len() != want {
            return Err(FleetDecodeError::Count { got: b.len(), count: h.count, want });
        }
        Ok((h, &b[FLEET_COMMAND_SIZE..]))
    }
}

impl FleetStateMsg {
    /// The fleet-level status (`None` for a value this version does not know).
    pub fn status(&self) -> Option<Status> {
        Status::from_u16(self.status)
    }

    /// Little-endian bytes of the header and `self.count` entries, entry `i`
    /// = `entry(i)` (the Zenoh payload), written into `out` (cleared first).
    pub fn encode_into(&self, entry: &dyn Fn(usize) -> RobotStateMsg, out: &mut Vec<u8>) {
        out.clear();
        out.reserve(FLEET_STATE_SIZE + self.count as usize * ROBOT_STATE_SIZE);
        self.append_le(out);
        for i in 0..self.count as usize {
            entry(i).append_le(out);
        }
    }

    /// From little-endian bytes: the header, and the entries appended to
    /// `entries` (cleared first; its capacity is reused).
    pub fn decode_into(b: &[u8], entries: &mut Vec<RobotStateMsg>) -> Result<Self, FleetDecodeError> {
        if b.len() < FLEET_STATE_SIZE {
            return Err(FleetDecodeError::Short { got: b.len(), header: FLEET_STATE_SIZE });
        }
        let h = FleetStateMsg::read_le(b);
        if h.magic != FLEET_STATE_MAGIC {
            return Err(FleetDecodeError::Magic(h.magic));
        }
        let want = FLEET_STATE_SIZE + h.count as usize * ROBOT_STATE_SIZE;
        if b.len() != want {
            return Err(FleetDecodeError::Count { got: b.len(), count: h.count, want });
        }
        entries.clear();
        let b = &b[FLEET_STATE_SIZE..];
        #[cfg(target_endian = "little")]
        {
            // The entries' bytes are their values: one copy into place.
            entries.resize(h.count as usize, zerocopy::FromZeros::new_zeroed());
            zerocopy::IntoBytes::as_mut_bytes(&mut entries[..]).copy_from_slice(b);
        }
        #[cfg(not(target_endian = "little"))]
        entries.extend(b.chunks_exact(ROBOT_STATE_SIZE).map(RobotStateMsg::read_le));
        Ok(h)
    }
}

const _: () = assert!(
    size_of::<FleetCommand>() == FLEET_COMMAND_SIZE
        && size_of::<RobotInput>() == ROBOT_INPUT_SIZE
        && size_of::<FleetStateMsg>() == FLEET_STATE_SIZE
        && size_of::<RobotStateMsg>() == ROBOT_STATE_SIZE
);

// The sizes docs/protocol.md and the bindings state are the Rust layout's.
const _: () = assert!(size_of::<Command>() == COMMAND_SIZE && size_of::<StateMsg>() == STATE_SIZE);

/// A message type as it crosses a transport: a plain `#[repr(C)]` value
/// (integers and floats, explicit padding, no pointers), known to iceoryx2
/// and to the C and Python bindings by one type name.
pub trait WireMessage: Copy + core::fmt::Debug + Send + Sync + 'static {
    /// The name the bindings and iceoryx2's service type check use.
    const TYPE_NAME: &'static str;
}

impl WireMessage for Command {
    const TYPE_NAME: &'static str = "spherebot::Command";
}
impl WireMessage for StateMsg {
    const TYPE_NAME: &'static str = "spherebot::State";
}
impl WireMessage for FleetCommand {
    const TYPE_NAME: &'static str = "spherebot::FleetCommand";
}
impl WireMessage for RobotInput {
    const TYPE_NAME: &'static str = "spherebot::RobotInput";
}
impl WireMessage for FleetStateMsg {
    const TYPE_NAME: &'static str = "spherebot::FleetState";
}
impl WireMessage for RobotStateMsg {
    const TYPE_NAME: &'static str = "spherebot::RobotState";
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
        assert_eq!(offset_of!(StateMsg, value), 368);
        assert_eq!(N_PARAMS, Params::FIELDS.len());
        assert_eq!(N_INITIAL, InitialConditions::FIELDS.len());
    }

    #[test]
    fn layout_tables_are_the_rust_layout() {
        for (table, size) in [
            (COMMAND_FIELDS, COMMAND_SIZE),
            (STATE_FIELDS, STATE_SIZE),
            (FLEET_COMMAND_FIELDS, FLEET_COMMAND_SIZE),
            (ROBOT_INPUT_FIELDS, ROBOT_INPUT_SIZE),
            (FLEET_STATE_FIELDS, FLEET_STATE_SIZE),
            (ROBOT_STATE_FIELDS, ROBOT_STATE_SIZE),
        ] {
            // Contiguous: each field starts where the previous one ends, the last ends at the size.
            let mut at = 0;
            for f in table {
                assert_eq!(f.offset, at, "{} is not where the previous field ends", f.name);
                at += f.ty.size() * f.count;
            }
            assert_eq!(at, size);
        }
        let find = |t: &[WireField], n: &str| *t.iter().find(|f| f.name == n).expect(n);
        assert_eq!(find(COMMAND_FIELDS, "initial").offset, offset_of!(Command, initial));
        assert_eq!(find(STATE_FIELDS, "outputs").count, N_OUTPUTS);
        assert_eq!(find(STATE_FIELDS, "outputs").len, Some("N_OUTPUTS"));
        assert_eq!(find(COMMAND_FIELDS, "solver_integrator").ty, WireType::I32);
    }

    #[test]
    fn command_carries_the_declared_inputs_and_solver_settings_in_order() {
        // The inputs are the fields after `dt`, in the declaration's order.
        let names: Vec<&str> = COMMAND_FIELDS.iter().map(|f| f.name).collect();
        let dt = names.iter().position(|n| *n == "dt").expect("dt");
        assert_eq!(&names[dt + 1..dt + 1 + Inputs::NAMES.len()], &Inputs::NAMES[..]);
        // Every declared solver setting, in order, as `solver_<name>`.
        let solver: Vec<String> = names.iter().filter_map(|n| n.strip_prefix("solver_")).map(String::from).collect();
        let declared: Vec<String> = SolverSettings::FIELDS.iter().map(|f| f.name.to_string()).collect();
        assert_eq!(solver, declared);
    }

    #[test]
    fn encode_equals_memory_layout_and_round_trips() {
        let sc = spherebot_plant::Scenario::builtin("paper-fig3").expect("builtin");
        let c = Command::reset(7, 99, &sc.params, &sc.initial, &sc.solver);
        let bytes = c.encode();
        let mem = zerocopy::IntoBytes::as_bytes(&c);
        // On a little-endian host `encode` copies these very bytes, so what
        // this holds to the memory layout is the wire form written field by
        // field at the layout tables' offsets.
        let mut fields = vec![0u8; COMMAND_SIZE];
        c.write_fields(&mut fields);
        if cfg!(target_endian = "little") {
            assert_eq!(&bytes[..], mem);
            assert_eq!(&fields[..], mem, "the field-by-field wire form is the memory layout");
        }
        assert_eq!(Command::decode(&bytes), Ok(c));
        let mut s = StateMsg { seq: 3, session: 5, client: 9, time: 0.25, value: -1.5, ..Default::default() };
        s.outputs[spherebot_plant::names::output::tau_steer] = 42.0;
        assert_eq!(StateMsg::decode(&s.encode()), Ok(s));
        assert!(matches!(Command::decode(&bytes[..10]), Err(DecodeError::Size { .. })));
    }

    /// The codec every message goes through (on a little-endian host, the
    /// value's bytes copied at once) is the wire form written and read field
    /// by field at the offsets of the layout tables, for any bytes (every
    /// bit pattern of these fields is a value; NaN payloads and signed zeros
    /// included).
    #[test]
    fn codec_is_the_field_by_field_wire_form() {
        use proptest::prelude::*;
        use proptest::test_runner::{Config, TestRunner};
        macro_rules! check {
            ($($t:ty),*) => {$({
                let mut runner = TestRunner::new(Config { cases: 256, ..Config::default() });
                runner
                    .run(&proptest::collection::vec(any::<u8>(), size_of::<$t>()), |wire| {
                        let v = <$t>::read_le(&wire);
                        let mut fields = vec![0u8; wire.len()];
                        v.write_fields(&mut fields);
                        prop_assert_eq!(&fields, &wire, "{}: read_le then the fields", stringify!($t));
                        let f = <$t>::read_fields(&wire);
                        let mut back = vec![0u8; wire.len()];
                        f.write_le(&mut back);
                        prop_assert_eq!(&back, &wire, "{}: the fields then write_le", stringify!($t));
                        let mut appended = vec![7u8];
                        f.append_le(&mut appended);
                        prop_assert_eq!(&appended[1..], &wire[..], "{}: append_le", stringify!($t));
                        Ok(())
                    })
                    .expect(stringify!($t));
            })*};
        }
        check!(Command, StateMsg, FleetCommand, RobotInput, FleetStateMsg, RobotStateMsg);
    }

    #[test]
    fn fleet_layout_and_codec() {
        assert_eq!(align_of::<FleetCommand>(), 8);
        assert_eq!(align_of::<RobotInput>(), 8);
        assert_eq!(align_of::<FleetStateMsg>(), 8);
        assert_eq!(align_of::<RobotStateMsg>(), 8);
        assert_eq!(offset_of!(FleetCommand, seq), 16);
        assert_eq!(offset_of!(FleetCommand, robots), 48);
        assert_eq!(offset_of!(FleetCommand, initial), 56);
        assert_eq!(offset_of!(FleetCommand, solver_max_steps), 320);
        assert_eq!(offset_of!(FleetStateMsg, robots), 40);
        assert_eq!(offset_of!(FleetStateMsg, value), 48);
        assert_eq!(offset_of!(RobotStateMsg, outputs), 32);
        // The per-robot messages' seq/session/client sit where the fleet's do.
        assert_eq!(offset_of!(FleetCommand, client), offset_of!(Command, client));
        assert_eq!(offset_of!(FleetStateMsg, client), offset_of!(StateMsg, client));
        let sc = spherebot_plant::Scenario::builtin("paper-fig3").expect("builtin");
        let h = FleetCommand {
            kind: FleetKind::Step as u16,
            seq: 4,
            session: 8,
            client: 3,
            dt: 1e-3,
            robots: 3,
            ..Default::default()
        }
        .with_reset_contents(&sc.params, &sc.initial, &sc.solver);
        let e = [
            RobotInput { tau_drive: 1.0, tau_steer: -2.0 },
            RobotInput::default(),
            RobotInput { tau_drive: 0.5, tau_steer: 7.0 },
        ];
        let mut b = Vec::new();
        h.encode_into(&e, &mut b);
        assert_eq!(b.len(), FLEET_COMMAND_SIZE + 3 * ROBOT_INPUT_SIZE);
        let (d, entries) = FleetCommand::decode(&b).expect("decode");
        assert_eq!(d, FleetCommand { count: 3, ..h });
        assert_eq!((0..3).map(|i| RobotInput::read_entry(entries, i)).collect::<Vec<_>>(), e);
        assert_eq!(d.reset_contents(), Some((sc.params, sc.initial, sc.solver)));
        assert_eq!(
            FleetCommand::decode(&b[..b.len() - 1]),
            Err(FleetDecodeError::Count { got: b.len() - 1, count: 3, want: b.len() })
        );
        assert!(matches!(FleetCommand::decode(&b[..100]), Err(FleetDecodeError::Short { .. })));
        let mut bad = b.clone();
        bad[0] ^= 1;
        assert!(matches!(FleetCommand::decode(&bad), Err(FleetDecodeError::Magic(_))));
        let s = FleetStateMsg { count: 2, seq: 9, session: 1, client: 3, robots: 2, ..Default::default() };
        let entry = |i: usize| RobotStateMsg {
            time: i as f64,
            status: Status::Tolerance as u16,
            value: -1.0,
            ..Default::default()
        };
        s.encode_into(&entry, &mut b);
        let mut back = Vec::new();
        assert_eq!(FleetStateMsg::decode_into(&b, &mut back), Ok(s));
        assert_eq!(back, vec![entry(0), entry(1)]);
    }
}
