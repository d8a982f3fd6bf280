//! The plant: model + state + integrator memory, advanced by `step`.

use crate::dynamics::Model;
use crate::error::{BuildError, StepError};
use crate::params::Params;
use crate::solver::{advance, SolverMemory, SolverSettings};
use crate::state::{ContactViolation, InitialConditions, Inputs, Outputs, State};

/// Everything that changes as the plant runs. Restoring a snapshot and
/// stepping again reproduces the original run bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Snapshot {
    /// Simulated time, s.
    pub time: f64,
    /// The 12 states.
    pub state: State,
    /// The inputs of the last step (the ones outputs are reported with).
    pub inputs: Inputs,
    /// Integrator memory (adaptive step-size estimate, counters).
    pub solver: SolverMemory,
}

/// Magic number at the start of a serialized snapshot: "SBPS".
pub const SNAPSHOT_MAGIC: [u8; 4] = *b"SBPS";
/// Version of the serialized snapshot layout.
pub const SNAPSHOT_VERSION: u32 = 1;
/// Length of a serialized snapshot, bytes.
pub const SNAPSHOT_LEN: usize = 4 + 4 + 4 + 8 * (1 + 12 + 2 + 2) + 8 * 2;

/// A serialized snapshot could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SnapshotError {
    /// Wrong length.
    #[error("plant snapshot has {got} bytes, expected {expected}")]
    Length {
        /// Bytes given.
        got: usize,
        /// Bytes expected.
        expected: usize,
    },
    /// Not a plant snapshot.
    #[error("not a spherebot plant snapshot (bad magic number)")]
    Magic,
    /// Written by an incompatible version.
    #[error("plant snapshot version {0} is not supported (this build reads version {SNAPSHOT_VERSION})")]
    Version(u32),
    /// Contains a non-finite value, or a state at the lean singularity.
    #[error("plant snapshot holds a non-finite value or a state at the lean singularity")]
    NonFinite,
}

impl Snapshot {
    /// Versioned little-endian bytes: magic, version, length, then the values.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(SNAPSHOT_LEN);
        b.extend_from_slice(&SNAPSHOT_MAGIC);
        b.extend_from_slice(&SNAPSHOT_VERSION.to_le_bytes());
        b.extend_from_slice(&(SNAPSHOT_LEN as u32).to_le_bytes());
        b.extend_from_slice(&self.time.to_le_bytes());
        for v in self.state.to_array() {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&self.inputs.tau_drive.to_le_bytes());
        b.extend_from_slice(&self.inputs.tau_steer.to_le_bytes());
        b.extend_from_slice(&self.solver.h_next.to_le_bytes());
        b.extend_from_slice(&self.solver.err_prev.to_le_bytes());
        b.extend_from_slice(&self.solver.accepted.to_le_bytes());
        b.extend_from_slice(&self.solver.rejected.to_le_bytes());
        debug_assert_eq!(b.len(), SNAPSHOT_LEN);
        b
    }

    /// Read bytes written by [`Snapshot::to_bytes`]; rejects foreign or truncated buffers.
    pub fn from_bytes(b: &[u8]) -> Result<Self, SnapshotError> {
        if b.len() != SNAPSHOT_LEN {
            return Err(SnapshotError::Length { got: b.len(), expected: SNAPSHOT_LEN });
        }
        if b[0..4] != SNAPSHOT_MAGIC {
            return Err(SnapshotError::Magic);
        }
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().expect("4 bytes"));
        let version = u32_at(4);
        if version != SNAPSHOT_VERSION {
            return Err(SnapshotError::Version(version));
        }
        if u32_at(8) as usize != SNAPSHOT_LEN {
            return Err(SnapshotError::Length { got: u32_at(8) as usize, expected: SNAPSHOT_LEN });
        }
        let mut off = 12;
        let mut f = || {
            let v = f64::from_le_bytes(b[off..off + 8].try_into().expect("8 bytes"));
            off += 8;
            v
        };
        let time = f();
        let mut st = [0.0; 12];
        for v in st.iter_mut() {
            *v = f();
        }
        let inputs = Inputs::new(f(), f());
        let h_next = f();
        let err_prev = f();
        let accepted = f().to_bits();
        let rejected = f().to_bits();
        let snap = Snapshot {
            time,
            state: State::from_array(&st),
            inputs,
            solver: SolverMemory { h_next, err_prev, accepted, rejected },
        };
        let finite = time.is_finite()
            && snap.state.is_finite()
            && inputs.tau_drive.is_finite()
            && inputs.tau_steer.is_finite()
            && h_next.is_finite()
            && err_prev.is_finite();
        if !finite {
            return Err(SnapshotError::NonFinite);
        }
        Ok(snap)
    }
}

/// What a successful step reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Internal integrator steps taken.
    pub internal_steps: u64,
    /// The first contact-validity violation met during the step, if any
    /// (a warning: the exact trajectory goes on).
    pub contact: Option<ContactViolation>,
}

/// The spherical-robot plant.
#[derive(Debug, Clone)]
pub struct Plant {
    model: Model,
    solver: SolverSettings,
    snap: Snapshot,
}

impl Plant {
    /// Build a plant at t = 0. Parameters, solver settings and initial
    /// conditions are validated; the error names the offending field.
    pub fn new(params: Params, init: InitialConditions, solver: SolverSettings) -> Result<Self, BuildError> {
        params.validate()?;
        solver.validate()?;
        for f in InitialConditions::FIELDS {
            let v = (f.get)(&init);
            if !v.is_finite() {
                return Err(BuildError::Initial { name: f.name, value: v, why: "must be finite" });
            }
        }
        if init.lean0.cos().abs() < 1e-6 {
            return Err(BuildError::Initial {
                name: "lean0",
                value: init.lean0,
                why: "cos(lean0) is (nearly) zero: the axle is vertical, where the coordinates are singular",
            });
        }
        Ok(Plant { model: Model::new(params), solver, snap: Snapshot { state: init.state(), ..Default::default() } })
    }

    /// The model (parameters and equations of motion).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The physical parameters.
    pub fn params(&self) -> &Params {
        self.model.params()
    }

    /// Solver settings.
    pub fn solver(&self) -> &SolverSettings {
        &self.solver
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.snap.time
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.snap.state
    }

    /// The inputs of the last step (or of construction: zero).
    pub fn inputs(&self) -> Inputs {
        self.snap.inputs
    }

    /// Set the inputs that outputs are reported with until the next step
    /// (a co-simulation master sets inputs before reading initial outputs).
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<(), StepError> {
        check_inputs(inputs)?;
        self.snap.inputs = inputs;
        Ok(())
    }

    /// Advance exactly `dt` seconds with `inputs` held constant. On error
    /// the plant is left exactly as it was.
    pub fn step(&mut self, dt: f64, inputs: Inputs) -> Result<StepReport, StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::InvalidStep { dt });
        }
        check_inputs(inputs)?;
        let mut y = self.snap.state.to_array();
        let mut mem = self.snap.solver;
        let adv = advance(&self.model, &self.solver, self.snap.time, dt, &mut y, &mut mem, inputs)?;
        self.snap.state = State::from_array(&y);
        self.snap.solver = mem;
        self.snap.time += dt;
        self.snap.inputs = inputs;
        Ok(StepReport { internal_steps: adv.steps, contact: adv.contact })
    }

    /// Every public output now, with the inputs of the last step.
    pub fn outputs(&self) -> Outputs {
        let y = self.snap.state.to_array();
        // The state is never singular: construction and `step` guarantee |cos(lean)| >= 1e-9.
        self.model.outputs(&y, self.snap.inputs).unwrap_or_else(|_| Outputs {
            tau_drive: self.snap.inputs.tau_drive,
            tau_steer: self.snap.inputs.tau_steer,
            ..Outputs::default()
        })
    }

    /// Everything needed to resume from this instant.
    pub fn snapshot(&self) -> Snapshot {
        self.snap
    }

    /// Resume from a snapshot (of a plant with the same parameters). A
    /// snapshot with a non-finite value or at the lean singularity is refused.
    pub fn restore(&mut self, snap: &Snapshot) -> Result<(), SnapshotError> {
        let finite = snap.time.is_finite()
            && snap.state.is_finite()
            && snap.inputs.tau_drive.is_finite()
            && snap.inputs.tau_steer.is_finite()
            && snap.solver.h_next.is_finite()
            && snap.solver.err_prev.is_finite();
        if !finite || snap.state.lean.cos().abs() < crate::dynamics::COS_LEAN_MIN {
            return Err(SnapshotError::NonFinite);
        }
        self.snap = *snap;
        Ok(())
    }
}

fn check_inputs(inputs: Inputs) -> Result<(), StepError> {
    if !inputs.tau_drive.is_finite() {
        return Err(StepError::NonFiniteInput { name: "tau_drive", value: inputs.tau_drive });
    }
    if !inputs.tau_steer.is_finite() {
        return Err(StepError::NonFiniteInput { name: "tau_steer", value: inputs.tau_steer });
    }
    Ok(())
}
