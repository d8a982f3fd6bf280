//! The plant: model + state + integrator memory, advanced by `step`.

use crate::chartfree::euler::TRACKER_LEN;
use crate::chartfree::model::{from_initial, QState, IB, IBD, ID, IDD, IQ, IW, IX, IY, OUTPUT_OF};
use crate::chartfree::{ChartFreeOutputs, EulerTracker, QuatModel, TrackerBytesError, N_QSTATES};
use crate::dynamics::Model;
use crate::error::{BuildError, StepError};
use crate::names::output;
use crate::params::Params;
use crate::solver::{advance, SolverMemory, SolverSettings};
use crate::state::{ContactViolation, InitialConditions, Inputs, Outputs, State, N_OUTPUTS};

/// Everything that changes as the plant runs. Restoring a snapshot and
/// stepping again reproduces the original run bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    /// Simulated time, s.
    pub time: f64,
    /// The 13 singularity-free states ([`crate::chartfree::model`]).
    pub state: QState,
    /// The Euler outputs' history: branch, pass state and windings.
    pub tracker: EulerTracker,
    /// The inputs of the last step (the ones outputs are reported with).
    pub inputs: Inputs,
    /// Integrator memory (adaptive step-size estimate, counters).
    pub solver: SolverMemory,
}

/// Magic number at the start of a serialized snapshot: "SBPS".
pub const SNAPSHOT_MAGIC: [u8; 4] = *b"SBPS";
/// Version of the serialized snapshot layout (2: the singularity-free state
/// and the Euler tracker; 1 held the 12 Euler-angle states).
pub const SNAPSHOT_VERSION: u32 = 2;
/// Length of a serialized snapshot, bytes.
pub const SNAPSHOT_LEN: usize = 4 + 4 + 4 + 8 * (1 + N_QSTATES + 2 + 2) + 8 * 2 + TRACKER_LEN;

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
    /// Contains a non-finite value or a zero quaternion.
    #[error("plant snapshot holds a non-finite value or a zero quaternion")]
    NonFinite,
    /// The Euler tracker's bytes inside are refused.
    #[error("plant snapshot holds an invalid Euler tracker state: {0}")]
    Tracker(#[from] TrackerBytesError),
}

impl Snapshot {
    /// The snapshot at t = 0 of these initial conditions (any lean0).
    pub fn initial(init: &InitialConditions) -> Self {
        Snapshot {
            time: 0.0,
            state: from_initial(init),
            tracker: EulerTracker::new(init.heading0, init.lean0, init.spin0),
            inputs: Inputs::default(),
            solver: SolverMemory::default(),
        }
    }

    /// Every value finite and the quaternion non-zero.
    fn is_valid(&self) -> bool {
        let q = &self.state[IQ..IQ + 4];
        let qn = q.iter().map(|v| v * v).sum::<f64>();
        self.time.is_finite()
            && self.state.iter().all(|v| v.is_finite())
            && qn.is_finite()
            && qn > 0.0
            && self.inputs.tau_drive.is_finite()
            && self.inputs.tau_steer.is_finite()
            && self.solver.h_next.is_finite()
            && self.solver.err_prev.is_finite()
            && self.tracker.angles().iter().all(|v| v.is_finite())
    }

    /// Versioned little-endian bytes: magic, version, length, then the
    /// values, the integrator memory and the tracker's own versioned bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(SNAPSHOT_LEN);
        b.extend_from_slice(&SNAPSHOT_MAGIC);
        b.extend_from_slice(&SNAPSHOT_VERSION.to_le_bytes());
        b.extend_from_slice(&(SNAPSHOT_LEN as u32).to_le_bytes());
        b.extend_from_slice(&self.time.to_le_bytes());
        for v in self.state {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&self.inputs.tau_drive.to_le_bytes());
        b.extend_from_slice(&self.inputs.tau_steer.to_le_bytes());
        b.extend_from_slice(&self.solver.h_next.to_le_bytes());
        b.extend_from_slice(&self.solver.err_prev.to_le_bytes());
        b.extend_from_slice(&self.solver.accepted.to_le_bytes());
        b.extend_from_slice(&self.solver.rejected.to_le_bytes());
        b.extend_from_slice(&self.tracker.to_bytes());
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
        let mut st = [0.0; N_QSTATES];
        for v in st.iter_mut() {
            *v = f();
        }
        let inputs = Inputs::new(f(), f());
        let h_next = f();
        let err_prev = f();
        let accepted = f().to_bits();
        let rejected = f().to_bits();
        let tracker = EulerTracker::from_bytes(&b[SNAPSHOT_LEN - TRACKER_LEN..])?;
        let snap = Snapshot {
            time,
            state: st,
            tracker,
            inputs,
            solver: SolverMemory { h_next, err_prev, accepted, rejected },
        };
        if !snap.is_valid() {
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

/// The spherical-robot plant: the singularity-free state of
/// [`crate::chartfree`], integrated with its interpolant, and the Euler
/// outputs tracked through the pole (docs/model.md, "No singularity").
#[derive(Debug, Clone)]
pub struct Plant {
    model: QuatModel,
    oracle: Model,
    solver: SolverSettings,
    snap: Snapshot,
    /// The Euler-chart view of `snap` (kept in step with it).
    chart: State,
}

impl Plant {
    /// Build a plant at t = 0. Parameters, solver settings and initial
    /// conditions are validated; the error names the offending field. Any
    /// lean0 is allowed, ±π/2 included.
    pub fn new(params: Params, init: InitialConditions, solver: SolverSettings) -> Result<Self, BuildError> {
        params.validate()?;
        solver.validate()?;
        for f in InitialConditions::FIELDS {
            let v = (f.get)(&init);
            if !v.is_finite() {
                return Err(BuildError::Initial { name: f.name, value: v, why: "must be finite" });
            }
        }
        let snap = Snapshot::initial(&init);
        let model = QuatModel::new(params);
        let mut p = Plant { model, oracle: Model::new(params), solver, snap, chart: State::default() };
        p.chart = p.chart_state();
        Ok(p)
    }

    /// Today's Euler-angle equations ([`Model`]), kept as the test oracle:
    /// the plant does not integrate them.
    pub fn model(&self) -> &Model {
        &self.oracle
    }

    /// The singularity-free equations the plant integrates.
    pub fn quat_model(&self) -> &QuatModel {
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

    /// The state as Euler-chart coordinates (the reported branch: heading,
    /// lean, spin and the chart rates; swing = spin − drive_angle). Near the
    /// pole these are ill-conditioned; see [`Plant::quat_state`].
    pub fn state(&self) -> &State {
        &self.chart
    }

    /// The 13 singularity-free states the plant integrates.
    pub fn quat_state(&self) -> &QState {
        &self.snap.state
    }

    /// The Euler tracker (branch, pass state, windings).
    pub fn tracker(&self) -> &EulerTracker {
        &self.snap.tracker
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
        let mut y = self.snap.state;
        let mut tr = self.snap.tracker;
        let mut mem = self.snap.solver;
        let adv = advance(&self.model, &self.solver, self.snap.time, dt, &mut y, &mut tr, &mut mem, inputs)?;
        self.snap.state = y;
        self.snap.tracker = tr;
        self.snap.solver = mem;
        self.snap.time += dt;
        self.snap.inputs = inputs;
        self.chart = self.chart_state();
        Ok(StepReport { internal_steps: adv.steps, contact: adv.contact })
    }

    /// The Euler-chart view of the current state.
    fn chart_state(&self) -> State {
        self.chart_state_with(&self.snap.tracker)
    }

    /// The Euler-chart view of the current state with the angles of `tracker`.
    fn chart_state_with(&self, tracker: &EulerTracker) -> State {
        chart_of(&self.snap.state, tracker)
    }

    /// Every public output now, with the inputs of the last step.
    pub fn outputs(&self) -> Outputs {
        self.outputs_of(&self.chart)
    }

    /// Every public output with the Euler angles following the current
    /// quaternion on the tracker's branch ([`EulerTracker::follow`]), for a
    /// state set from outside (Model Exchange) after the last tracked step.
    /// Equals [`Plant::outputs`] right after a step or a restore.
    pub fn outputs_following(&self) -> Outputs {
        let y = &self.snap.state;
        let tr = self.snap.tracker.follow([y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]]);
        self.outputs_of(&self.chart_state_with(&tr))
    }

    fn outputs_of(&self, s: &State) -> Outputs {
        // The state is always finite (construction, `step` and `restore` guarantee it),
        // so the chart-free outputs are too unless a value overflowed; then they are zero.
        let c = self.model.outputs(&self.snap.state, self.snap.inputs).unwrap_or_default();
        outputs_of(s, self.snap.inputs, &c)
    }

    /// Everything needed to resume from this instant.
    pub fn snapshot(&self) -> Snapshot {
        self.snap
    }

    /// Resume from a snapshot (of a plant with the same parameters). A
    /// snapshot with a non-finite value or a zero quaternion is refused.
    pub fn restore(&mut self, snap: &Snapshot) -> Result<(), SnapshotError> {
        if !snap.is_valid() {
            return Err(SnapshotError::NonFinite);
        }
        self.snap = *snap;
        self.chart = self.chart_state();
        Ok(())
    }
}

pub(crate) fn check_inputs(inputs: Inputs) -> Result<(), StepError> {
    if !inputs.tau_drive.is_finite() {
        return Err(StepError::NonFiniteInput { name: "tau_drive", value: inputs.tau_drive });
    }
    if !inputs.tau_steer.is_finite() {
        return Err(StepError::NonFiniteInput { name: "tau_steer", value: inputs.tau_steer });
    }
    Ok(())
}

/// The Euler-chart view of the singularity-free state `y` with the angles of `tracker`.
pub(crate) fn chart_of(y: &QState, tracker: &EulerTracker) -> State {
    let [heading, lean, spin] = tracker.angles();
    let [heading_rate, lean_rate, spin_rate] = tracker.rates([y[IW], y[IW + 1], y[IW + 2]]);
    State {
        x: y[IX],
        y: y[IY],
        lean,
        spin,
        heading,
        swing: spin - y[ID],
        tilt: y[IB],
        lean_rate,
        spin_rate,
        heading_rate,
        swing_rate: spin_rate - y[IDD],
        tilt_rate: y[IBD],
    }
}

/// Every public output: the chart-free ones `c`, the chart's `s` and the inputs `inp`.
pub(crate) fn outputs_of(s: &State, inp: Inputs, c: &ChartFreeOutputs) -> Outputs {
    // The chart-free outputs where names.rs puts them, then the chart's and the inputs.
    let mut a = [0.0; N_OUTPUTS];
    for (&k, v) in OUTPUT_OF.iter().zip(c.to_array()) {
        a[k] = v;
    }
    for (k, v) in [
        (output::heading, s.heading),
        (output::lean, s.lean),
        (output::spin, s.spin),
        (output::swing, s.swing),
        (output::heading_rate, s.heading_rate),
        (output::lean_rate, s.lean_rate),
        (output::spin_rate, s.spin_rate),
        (output::swing_rate, s.swing_rate),
        (output::tau_drive, inp.tau_drive),
        (output::tau_steer, inp.tau_steer),
    ] {
        a[k] = v;
    }
    Outputs::from_array(&a)
}
