//! The serialized FMU state: a versioned little-endian byte format with a checksum.
//!
//! Layout: magic `SBFU`, version (u32), total length (u32), variable-table
//! fingerprint (u64), then the FMI-level state (mode, time, setup, inputs,
//! parameters, initial conditions, solver settings, step status) and, when a
//! plant exists, the plant's own versioned [`Snapshot`] bytes; last, the
//! CRC-32 (IEEE) of every byte before it. A blob whose checksum does not
//! match is refused, so a corrupted or edited state is never restored.

use spherebot_plant::{
    BuildError, InitialConditions, Inputs, Integrator, Params, Plant, Snapshot, SnapshotError, SolverSettings,
};
use thiserror::Error;

use crate::state::{Core, Mode, Setup, Status};

/// Magic number at the start of a serialized FMU state.
pub const MAGIC: [u8; 4] = *b"SBFU";
/// Version of the layout (2: with the CRC-32 trailer).
/// 3: the plant snapshot holds the singularity-free state and the Euler tracker.
pub const VERSION: u32 = 3;
/// Length of the header: magic, version, length, fingerprint.
const HEADER: usize = 4 + 4 + 4 + 8;
/// Length of the checksum trailer.
const TRAILER: usize = 4;

/// Why bytes given to fmi2DeSerializeFMUstate are not a state of this FMU.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StateError {
    /// Too short, or no magic number.
    #[error("not a serialized SphericalRobot FMU state (bad magic number or shorter than {min} bytes)", min = HEADER + TRAILER)]
    NotAState,
    /// Another layout version.
    #[error("serialized FMU state version {0} is not supported (this build reads version {VERSION})")]
    Version(u32),
    /// The length field disagrees with the number of bytes given.
    #[error("serialized FMU state says it has {declared} bytes, but {given} were given")]
    Length {
        /// The length the state declares.
        declared: usize,
        /// The number of bytes given.
        given: usize,
    },
    /// The CRC-32 does not match the contents.
    #[error(
        "serialized FMU state is corrupted: its CRC-32 {stored:#010x} does not match its contents ({computed:#010x})"
    )]
    Checksum {
        /// The checksum stored in the state.
        stored: u32,
        /// The checksum of the bytes given.
        computed: u32,
    },
    /// Written by an FMU with another variable table.
    #[error("serialized FMU state was written by an FMU with a different variable table")]
    Fingerprint,
    /// The contents end early.
    #[error("serialized FMU state is truncated at byte {0}")]
    Truncated(usize),
    /// A field holds a value outside its range.
    #[error("serialized FMU state has an invalid {0}")]
    Invalid(&'static str),
    /// A field that must be finite is not.
    #[error("serialized FMU state holds a non-finite {0}")]
    NonFinite(&'static str),
    /// Bytes left over after the contents.
    #[error("serialized FMU state has {0} trailing bytes")]
    Trailing(usize),
    /// The parameters or solver settings do not build a plant.
    #[error("serialized FMU state holds invalid settings: {0}")]
    Settings(#[source] BuildError),
    /// The plant snapshot inside is refused.
    #[error("serialized FMU state holds an invalid plant snapshot: {0}")]
    Snapshot(#[from] SnapshotError),
}

struct W(Vec<u8>);

impl W {
    fn f(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn opt(&mut self, v: Option<f64>) {
        self.u8(v.is_some() as u8);
        self.f(v.unwrap_or(0.0));
    }
}

/// Serialize a state.
pub fn to_bytes(c: &Core) -> Vec<u8> {
    let mut w = W(Vec::with_capacity(512));
    w.0.extend_from_slice(&MAGIC);
    w.u32(VERSION);
    w.u32(0); // total length, patched below
    w.u64(crate::vars::fingerprint());
    w.u8(c.mode.code());
    w.f(c.time);
    w.opt(c.setup.tolerance);
    w.f(c.setup.start);
    w.opt(c.setup.stop);
    w.f(c.inputs.tau_drive);
    w.f(c.inputs.tau_steer);
    w.u32(Params::FIELDS.len() as u32);
    for f in Params::FIELDS {
        w.f((f.get)(&c.params));
    }
    w.u32(InitialConditions::FIELDS.len() as u32);
    for f in InitialConditions::FIELDS {
        w.f((f.get)(&c.initial));
    }
    w.u32(c.solver.integrator.code() as u32);
    w.f(c.solver.rtol);
    w.f(c.solver.atol);
    w.f(c.solver.max_step);
    w.f(c.solver.min_step);
    w.u64(c.solver.max_steps);
    w.u8(c.rtol_set as u8);
    w.u8(c.last_step as u8);
    w.u8(c.terminated as u8);
    match &c.plant {
        Some(p) => {
            let b = p.snapshot().to_bytes();
            w.u32(b.len() as u32);
            w.0.extend_from_slice(&b);
        }
        None => w.u32(0),
    }
    let len = (w.0.len() + TRAILER) as u32;
    w.0[8..12].copy_from_slice(&len.to_le_bytes());
    let crc = crc32fast::hash(&w.0);
    w.u32(crc);
    w.0
}

struct R<'a> {
    b: &'a [u8],
    off: usize,
}

impl R<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], StateError> {
        if self.off.checked_add(n).is_none_or(|end| end > self.b.len()) {
            return Err(StateError::Truncated(self.off));
        }
        let s = &self.b[self.off..self.off + n];
        self.off += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, StateError> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, StateError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Result<u64, StateError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn f(&mut self) -> Result<f64, StateError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn flag(&mut self, what: &'static str) -> Result<bool, StateError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(StateError::Invalid(what)),
        }
    }
    fn opt(&mut self, what: &'static str) -> Result<Option<f64>, StateError> {
        let some = self.flag(what)?;
        let v = self.f()?;
        Ok(some.then_some(v))
    }
}

/// Read a state written by [`to_bytes`]; foreign, truncated, corrupted or
/// inconsistent buffers are refused (never a panic, whatever the bytes).
pub fn from_bytes(b: &[u8]) -> Result<Core, StateError> {
    if b.len() < HEADER + TRAILER || b[0..4] != MAGIC {
        return Err(StateError::NotAState);
    }
    let mut r = R { b, off: 4 };
    let version = r.u32()?;
    if version != VERSION {
        return Err(StateError::Version(version));
    }
    let len = r.u32()? as usize;
    if len != b.len() {
        return Err(StateError::Length { declared: len, given: b.len() });
    }
    let (body, crc) = b.split_at(b.len() - TRAILER);
    let stored = u32::from_le_bytes(crc.try_into().expect("4 bytes"));
    let computed = crc32fast::hash(body);
    if stored != computed {
        return Err(StateError::Checksum { stored, computed });
    }
    let mut r = R { b: body, off: r.off };
    if r.u64()? != crate::vars::fingerprint() {
        return Err(StateError::Fingerprint);
    }
    let mode = Mode::from_code(r.u8()?).ok_or(StateError::Invalid("mode"))?;
    let time = r.f()?;
    let tolerance = r.opt("tolerance flag")?;
    let start = r.f()?;
    let stop = r.opt("stop time flag")?;
    let inputs = Inputs::new(r.f()?, r.f()?);
    if r.u32()? as usize != Params::FIELDS.len() {
        return Err(StateError::Invalid("number of parameters"));
    }
    let mut params = Params::default();
    for f in Params::FIELDS {
        (f.set)(&mut params, r.f()?);
    }
    if r.u32()? as usize != InitialConditions::FIELDS.len() {
        return Err(StateError::Invalid("number of initial conditions"));
    }
    let mut initial = InitialConditions::default();
    for f in InitialConditions::FIELDS {
        (f.set)(&mut initial, r.f()?);
    }
    let code = i32::try_from(r.u32()?).map_err(|_| StateError::Invalid("integrator"))?;
    let integrator = Integrator::from_code(code).ok_or(StateError::Invalid("integrator"))?;
    let solver = SolverSettings {
        integrator,
        rtol: r.f()?,
        atol: r.f()?,
        max_step: r.f()?,
        min_step: r.f()?,
        max_steps: r.u64()?,
    };
    let rtol_set = r.flag("rtol flag")?;
    let last_step = Status::from_code(r.u8()? as u32).ok_or(StateError::Invalid("step status"))?;
    let terminated = r.flag("terminated flag")?;
    let plant_len = r.u32()? as usize;
    let finite = [time, start, inputs.tau_drive, inputs.tau_steer, tolerance.unwrap_or(0.0), stop.unwrap_or(0.0)];
    if !finite.iter().all(|v| v.is_finite()) {
        return Err(StateError::NonFinite("time, tolerance or input"));
    }
    // fmi2SetReal refuses non-finite values, so no real state holds one.
    let settings = [solver.rtol, solver.atol, solver.max_step, solver.min_step];
    if !(Params::FIELDS.iter().all(|f| (f.get)(&params).is_finite())
        && InitialConditions::FIELDS.iter().all(|f| (f.get)(&initial).is_finite())
        && settings.iter().all(|v| v.is_finite()))
    {
        return Err(StateError::NonFinite("parameter, initial condition or solver setting"));
    }
    let mut core = Core {
        mode,
        time,
        inputs,
        params,
        initial,
        solver,
        rtol_set,
        setup: Setup { tolerance, start, stop },
        plant: None,
        last_step,
        terminated,
    };
    if plant_len > 0 {
        let snap = Snapshot::from_bytes(r.take(plant_len)?)?;
        let mut plant = Plant::new(params, initial, core.effective_solver()).map_err(StateError::Settings)?;
        plant.restore(&snap)?;
        core.plant = Some(plant);
    }
    if r.off != body.len() {
        return Err(StateError::Trailing(body.len() - r.off));
    }
    Ok(core)
}
