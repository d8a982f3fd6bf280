//! The serialized FMU state: a versioned little-endian byte format.
//!
//! Layout: magic `SBFU`, version (u32), total length (u32), variable-table
//! fingerprint (u64), then the FMI-level state (mode, time, setup, inputs,
//! parameters, initial conditions, solver settings, step status) and, when a
//! plant exists, the plant's own versioned [`Snapshot`] bytes.

use spherebot_plant::{InitialConditions, Inputs, Integrator, Params, Plant, Snapshot, SolverSettings};

use crate::instance::{Core, Mode, Setup, Status};

/// Magic number at the start of a serialized FMU state.
pub const MAGIC: [u8; 4] = *b"SBFU";
/// Version of the layout.
pub const VERSION: u32 = 1;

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
    w.u8(c.mode as u8);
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
    let len = w.0.len() as u32;
    w.0[8..12].copy_from_slice(&len.to_le_bytes());
    w.0
}

struct R<'a> {
    b: &'a [u8],
    off: usize,
}

impl R<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        if self.off + n > self.b.len() {
            return Err(format!("serialized FMU state is truncated at byte {}", self.off));
        }
        let s = &self.b[self.off..self.off + n];
        self.off += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn f(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn opt(&mut self) -> Result<Option<f64>, String> {
        let some = self.u8()? != 0;
        let v = self.f()?;
        Ok(some.then_some(v))
    }
}

/// Read a state written by [`to_bytes`]; foreign, truncated or inconsistent buffers are refused.
pub fn from_bytes(b: &[u8]) -> Result<Core, String> {
    if b.len() < 20 || b[0..4] != MAGIC {
        return Err("not a serialized SphericalRobot FMU state (bad magic number or too short)".into());
    }
    let mut r = R { b, off: 4 };
    let version = r.u32()?;
    if version != VERSION {
        return Err(format!(
            "serialized FMU state version {version} is not supported (this build reads version {VERSION})"
        ));
    }
    let len = r.u32()? as usize;
    if len != b.len() {
        return Err(format!("serialized FMU state says it has {len} bytes, but {} were given", b.len()));
    }
    if r.u64()? != crate::vars::fingerprint() {
        return Err("serialized FMU state was written by an FMU with a different variable table".into());
    }
    let mode = Mode::from_code(r.u8()?).ok_or("serialized FMU state has an invalid mode")?;
    let time = r.f()?;
    let tolerance = r.opt()?;
    let start = r.f()?;
    let stop = r.opt()?;
    let inputs = Inputs::new(r.f()?, r.f()?);
    if r.u32()? as usize != Params::FIELDS.len() {
        return Err("serialized FMU state has a different number of parameters".into());
    }
    let mut params = Params::default();
    for f in Params::FIELDS {
        (f.set)(&mut params, r.f()?);
    }
    if r.u32()? as usize != InitialConditions::FIELDS.len() {
        return Err("serialized FMU state has a different number of initial conditions".into());
    }
    let mut initial = InitialConditions::default();
    for f in InitialConditions::FIELDS {
        (f.set)(&mut initial, r.f()?);
    }
    let integrator = Integrator::from_code(r.u32()? as i32).ok_or("serialized FMU state has an invalid integrator")?;
    let solver = SolverSettings {
        integrator,
        rtol: r.f()?,
        atol: r.f()?,
        max_step: r.f()?,
        min_step: r.f()?,
        max_steps: r.u64()?,
    };
    let rtol_set = r.u8()? != 0;
    let last_step = Status::from_code(r.u8()? as u32).ok_or("serialized FMU state has an invalid step status")?;
    let terminated = r.u8()? != 0;
    let plant_len = r.u32()? as usize;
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
    if !(time.is_finite() && inputs.tau_drive.is_finite() && inputs.tau_steer.is_finite()) {
        return Err("serialized FMU state holds a non-finite time or input".into());
    }
    if plant_len > 0 {
        let snap = Snapshot::from_bytes(r.take(plant_len)?).map_err(|e| e.to_string())?;
        let mut plant = Plant::new(params, initial, core.effective_solver())
            .map_err(|e| format!("serialized FMU state holds invalid settings: {e}"))?;
        plant.restore(&snap).map_err(|e| e.to_string())?;
        core.plant = Some(plant);
    }
    if r.off != b.len() {
        return Err(format!("serialized FMU state has {} trailing bytes", b.len() - r.off));
    }
    Ok(core)
}
