//! A fleet laid out for the vector units (issue 19): [`LaneFleet`] holds its
//! robots' states and held inputs as structure of arrays in blocks of
//! [`LANES`] robots (one robot per lane of [`Lanes`]), steps each block by
//! one batched fixed-step RK4, and spreads the blocks over the caller's
//! thread pool ([`LaneFleet::on`]; rayon's global pool when none is given).
//!
//! **Each robot equals its scalar [`Plant`] bit for bit.** A block step does,
//! lane by lane, exactly what [`Plant::step`] followed by [`Plant::outputs`]
//! does for the RK4 integrator (`solver::advance` and `ode::rk4`): the same
//! checks in the same order (`dt`, the torques, `max_steps`), the derivative
//! at the start of the call and at the four stages of every sub-step, the
//! stage sums in the same order, the quaternion renormalisation of
//! `HeldInputs::project` with its test per lane, the cubic Hermite
//! interpolant per lane for the Euler tracker and for the contact check at
//! each sub-step's end (first violation only), the time and the integrator's
//! step count, then the outputs. Where the last sub-step's interpolant gives
//! the end state bit for bit (nearly always: `y0 + (y1 − y0)` is `y1`
//! wherever the subtraction is exact), its contact check reads the outputs
//! the step ends with, which are the outputs it would evaluate
//! ([`LaneFleet::contact_checks`] counts both kinds). The derivatives and
//! outputs run on lanes ([`crate::chartfree::lanes`], each lane
//! bit-identical to the `f64` model); the branches on values are per lane: a lane whose derivative is
//! not finite stops there with [`StepError::Overflow`] (time and lean of its
//! last good sub-step) and keeps its state, as [`Plant::step`] does, while
//! the other lanes step on; the tracker, the interpolant and the contact
//! test are scalar per lane. The last block is padded with copies of its
//! first robot (same torques); the padding lanes are computed and ignored,
//! so a remainder block gives the same results as a full one.
//!
//! The block step is one function; its derivatives and outputs (nearly all
//! of the arithmetic) call the lane functions on the fleet's path
//! ([`LaneFleet::with_path`], default [`simd_path`]): AVX2 without FMA, or
//! the portable one. Each of those is compiled once per path and called out
//! of line, which keeps the crate's build time down (inlining the derivative
//! into every call site of both instantiations of the block step made the
//! crate take almost five minutes to compile). Stepping
//! allocates nothing: the results live in the fleet.
//!
//! Only fixed-step RK4 is laned, with one step length for the whole fleet
//! (the `max_steps` limit may differ per robot): [`LaneFleet::new`] refuses
//! other plants ([`LaneFleetError`]); step those with [`super::Fleet`].

use rayon::prelude::*;

use super::{FleetError, Pool, RobotState};
use crate::chartfree::dual::Scalar;
use crate::chartfree::lanes::{simd_path, LaneDerivative, LaneModel, LaneOutputs, LanePrepared, Lanes, SimdPath};
use crate::chartfree::model::{QState, IQ, N_QSTATES};
use crate::chartfree::{ChartFreeOutputs, Dense, EulerTracker};
use crate::error::StepError;
use crate::plant::{chart_of, check_inputs, outputs_of, Plant, Snapshot, StepReport};
use crate::solver::{Integrator, SolverMemory};
use crate::state::{check_contact, ContactViolation, Inputs};

/// Robots per block (one per lane of [`Lanes`]).
pub const LANES: usize = 4;

/// One value of every robot of a block.
type V = Lanes<LANES>;

/// Fewest blocks one rayon task steps (a block step is a few µs).
const MIN_BLOCKS_PER_TASK: usize = 2;

/// A lane fleet cannot be built from these plants.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LaneFleetError {
    /// A robot's solver is not fixed-step RK4.
    #[error("robot {robot} integrates with {integrator:?}: a lane fleet steps fixed-step RK4 only (use Fleet)")]
    NotRk4 {
        /// The robot.
        robot: usize,
        /// Its integrator.
        integrator: Integrator,
    },
    /// A robot's RK4 step differs from robot 0's.
    #[error("robot {robot} takes RK4 steps of {step} s, robot 0 of {first} s: a lane fleet has one step length")]
    MixedStep {
        /// The robot.
        robot: usize,
        /// Its step, s.
        step: f64,
        /// Robot 0's step, s.
        first: f64,
    },
}

/// Why [`LaneFleet::reset_robot`] refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LaneFleetResetError {
    /// No such robot.
    #[error(transparent)]
    Index(#[from] FleetError),
    /// The plant does not integrate as the fleet does.
    #[error(transparent)]
    Solver(#[from] LaneFleetError),
}

/// Four robots' state, held inputs and integrator memory, lane `l` for
/// robot `l` of the block.
#[derive(Debug, Clone)]
struct Block {
    model: LaneModel<LANES>,
    y: [V; N_QSTATES],
    time: [f64; LANES],
    inputs: [Inputs; LANES],
    tracker: [EulerTracker; LANES],
    solver: [SolverMemory; LANES],
    mu: [f64; LANES],
    max_steps: [u64; LANES],
    /// Real robots in the block (the other lanes copy robot 0 of the block).
    real: usize,
    /// What the last outputs, taken at `y`, share with the next step's
    /// first derivative (`None` in a new block: no outputs taken on lanes yet).
    prepared: Option<LanePrepared<LANES>>,
    /// Contact checks of real robots taken from the outputs at the end of
    /// the step, and taken with outputs of their own ([`LaneFleet::contact_checks`]).
    checks: ContactChecks,
}

/// How a lane fleet's contact checks were taken, counted per robot and sub-step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContactChecks {
    /// From the outputs the step ends with (the last sub-step's interpolated
    /// state was the end state bit for bit).
    pub from_end: u64,
    /// With an output evaluation of their own.
    pub apart: u64,
}

impl Block {
    fn of(chunk: &[Plant]) -> Self {
        let pick = |l: usize| &chunk[if l < chunk.len() { l } else { 0 }];
        let snap: [Snapshot; LANES] = std::array::from_fn(|l| pick(l).snapshot());
        Block {
            model: LaneModel::from_models(&std::array::from_fn(|l| *pick(l).quat_model())),
            y: Lanes::pack(&snap.map(|s| s.state)),
            time: snap.map(|s| s.time),
            inputs: snap.map(|s| s.inputs),
            tracker: snap.map(|s| s.tracker),
            solver: snap.map(|s| s.solver),
            mu: std::array::from_fn(|l| pick(l).params().friction_coefficient),
            max_steps: std::array::from_fn(|l| pick(l).solver().max_steps),
            real: chunk.len(),
            prepared: None,
            checks: ContactChecks::default(),
        }
    }

    fn snapshot(&self, l: usize) -> Snapshot {
        Snapshot {
            time: self.time[l],
            state: Lanes::lane(&self.y, l),
            tracker: self.tracker[l],
            inputs: self.inputs[l],
            solver: self.solver[l],
        }
    }
}

/// N robots on RK4, stepped in lockstep four to a block; each robot's
/// results equal its own [`Plant`]'s (and so [`super::Fleet`]'s) bit for bit.
#[derive(Debug, Clone)]
pub struct LaneFleet {
    blocks: Vec<Block>,
    states: Vec<RobotState>,
    /// The plants as given (parameters and settings; never stepped).
    plants: Vec<Plant>,
    h: f64,
    path: SimdPath,
    pool: Option<Pool>,
    /// Whether a step's first derivative reuses the factor of the last
    /// outputs (off only to measure what that saves).
    share: bool,
    /// Whether the last sub-step's contact check may take the outputs at
    /// the step's end (off only to measure what that saves).
    end_contact: bool,
}

impl LaneFleet {
    /// A lane fleet of these plants (robot `i` is `plants[i]`, in its
    /// current state). Every plant must integrate with fixed-step RK4 at one
    /// common step length.
    pub fn new(plants: Vec<Plant>) -> Result<Self, LaneFleetError> {
        Self::check(&plants)?;
        let first = plants.first().map_or(0.0, |p| p.solver().step_limit());
        Ok(LaneFleet {
            blocks: plants.chunks(LANES).map(Block::of).collect(),
            states: plants.iter().map(RobotState::of).collect(),
            plants,
            h: first,
            path: simd_path(),
            share: true,
            end_contact: true,
            pool: None,
        })
    }

    /// Can these plants make a lane fleet ([`LaneFleet::new`]'s refusal, without building it)?
    pub fn check(plants: &[Plant]) -> Result<(), LaneFleetError> {
        let first = plants.first().map_or(0.0, |p| p.solver().step_limit());
        plants.iter().enumerate().try_for_each(|(robot, p)| lane_compatible(robot, p, first))
    }

    /// Would [`LaneFleet::reset_robot`] take this plant (RK4 at the fleet's step)?
    pub fn carries(&self, plant: &Plant) -> bool {
        lane_compatible(0, plant, self.h).is_ok()
    }

    /// The fleet stepping on `pool` (else on rayon's global pool).
    pub fn on(mut self, pool: Option<Pool>) -> Self {
        self.pool = pool;
        self
    }

    /// The fleet stepping on instruction set `path` (the portable one where
    /// the CPU lacks AVX2). Both give the same bits.
    pub fn with_path(mut self, path: SimdPath) -> Self {
        self.path = path;
        self
    }

    /// With `false`, every step evaluates its first derivative afresh
    /// instead of from the factor of the last outputs at the same state
    /// (the same bits; for the benchmark that measures the saving).
    #[doc(hidden)]
    pub fn sharing_factor(mut self, on: bool) -> Self {
        self.share = on;
        self
    }

    /// With `false`, every contact check evaluates outputs of its own, even
    /// where the last sub-step's interpolated state is the step's end state
    /// (the same bits; for the benchmark that measures the saving).
    #[doc(hidden)]
    pub fn contact_from_end(mut self, on: bool) -> Self {
        self.end_contact = on;
        self
    }

    /// How the contact checks since the fleet was built were taken (robots
    /// of a block rebuilt by [`LaneFleet::reset_robot`] start again from 0).
    pub fn contact_checks(&self) -> ContactChecks {
        self.blocks.iter().fold(ContactChecks::default(), |a, b| ContactChecks {
            from_end: a.from_end + b.checks.from_end,
            apart: a.apart + b.checks.apart,
        })
    }

    /// The pool it steps on ([`LaneFleet::on`]).
    pub fn pool(&self) -> Option<&Pool> {
        self.pool.as_ref()
    }

    /// The instruction set asked for ([`LaneFleet::with_path`]).
    pub fn path(&self) -> SimdPath {
        self.path
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// No robots?
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// Every robot's state after the last step.
    pub fn states(&self) -> &[RobotState] {
        &self.states
    }

    /// Robot `i`'s snapshot (what [`Plant::snapshot`] of its scalar run gives).
    pub fn snapshot(&self, i: usize) -> Option<Snapshot> {
        (i < self.len()).then(|| self.blocks[i / LANES].snapshot(i % LANES))
    }

    /// Robot `i` as a scalar [`Plant`] in its current state.
    pub fn plant(&self, i: usize) -> Option<Plant> {
        let snap = self.snapshot(i)?;
        let mut p = self.plants[i].clone();
        p.restore(&snap).expect("a lane fleet's state is always valid");
        Some(p)
    }

    /// Replace robot `i`'s plant (a per-robot reset, e.g. a learning
    /// environment's autoreset); the other robots go on from their states.
    /// The plant must integrate as the fleet does (RK4, the same step).
    pub fn reset_robot(&mut self, i: usize, plant: Plant) -> Result<&RobotState, LaneFleetResetError> {
        let robots = self.len();
        if i >= robots {
            return Err(FleetError::Index { index: i, robots }.into());
        }
        lane_compatible(i, &plant, self.h)?;
        let b = i / LANES;
        let range = b * LANES..(b * LANES + LANES).min(robots);
        // The block's robots as plants in their current states, robot i replaced.
        let chunk: Vec<Plant> = range
            .clone()
            .map(|j| if j == i { plant.clone() } else { self.plant(j).expect("a robot of the fleet") })
            .collect();
        self.blocks[b] = Block::of(&chunk);
        self.states[i] = RobotState::of(&plant);
        self.plants[i] = plant;
        Ok(&self.states[i])
    }

    /// Set robot `i`'s held torques without stepping: what
    /// [`super::Fleet::set_inputs`] does (non-finite torques are refused in
    /// the robot's state and change nothing; the outputs are those of the
    /// new torques).
    pub fn set_inputs(&mut self, i: usize, inputs: Inputs) -> Result<&RobotState, FleetError> {
        let robots = self.len();
        let mut p = self.plant(i).ok_or(FleetError::Index { index: i, robots })?;
        let result = p.set_inputs(inputs).map(|()| StepReport::default());
        if result.is_ok() {
            let b = &mut self.blocks[i / LANES];
            b.inputs[i % LANES] = inputs;
            if i.is_multiple_of(LANES) {
                // The padding lanes copy robot 0 of the block.
                for l in b.real..LANES {
                    b.inputs[l] = inputs;
                }
            }
        }
        self.states[i] = RobotState { result, time: p.time(), outputs: p.outputs() };
        Ok(&self.states[i])
    }

    /// Advance every robot by `dt` with its torques (`torques[i]` for robot
    /// `i`), the blocks in parallel. Each robot's result is its own, as in
    /// [`super::Fleet::step`].
    pub fn step(&mut self, dt: f64, torques: &[Inputs]) -> Result<&[RobotState], FleetError> {
        self.step_with(dt, torques.len(), |i| torques[i])
    }

    /// [`LaneFleet::step`] with the torques read through `torque(i)`; `n`
    /// must be the fleet's size.
    pub fn step_with(
        &mut self,
        dt: f64,
        n: usize,
        torque: impl Fn(usize) -> Inputs + Sync,
    ) -> Result<&[RobotState], FleetError> {
        if n != self.len() {
            return Err(FleetError::InputCount { got: n, robots: self.len() });
        }
        let LaneFleet { blocks, states, h, path, pool, share, end_contact, .. } = self;
        let (h, path, share, end_contact) = (*h, *path, *share, *end_contact);
        let one = |b: usize, block: &mut Block, out: &mut [RobotState]| {
            if !share {
                block.prepared = None;
            }
            let u = std::array::from_fn(|l| torque(b * LANES + if l < block.real { l } else { 0 }));
            step_block(path, block, &BlockCall { dt, h_max: h, u: &u, end_contact }, out);
        };
        if blocks.len() < 2 * MIN_BLOCKS_PER_TASK {
            for (b, (block, out)) in blocks.iter_mut().zip(states.chunks_mut(LANES)).enumerate() {
                one(b, block, out);
            }
            return Ok(&self.states);
        }
        let mut work = || {
            blocks
                .par_iter_mut()
                .zip(states.par_chunks_mut(LANES))
                .enumerate()
                .with_min_len(MIN_BLOCKS_PER_TASK)
                .for_each(|(b, (block, out))| one(b, block, out))
        };
        match pool {
            Some(p) => p.install(work),
            None => work(),
        }
        Ok(&self.states)
    }
}

/// Robot `robot`'s plant integrates as a lane fleet stepping RK4 at `h` does.
fn lane_compatible(robot: usize, p: &Plant, h: f64) -> Result<(), LaneFleetError> {
    let s = p.solver();
    if s.integrator != Integrator::Rk4 {
        return Err(LaneFleetError::NotRk4 { robot, integrator: s.integrator });
    }
    if s.step_limit().to_bits() != h.to_bits() {
        return Err(LaneFleetError::MixedStep { robot, step: s.step_limit(), first: h });
    }
    Ok(())
}

/// `Plant::step` then `Plant::outputs` for the four robots of a block;
/// `out` holds the block's real robots. The derivatives and outputs run on
/// `path` (each an out-of-line call into its instantiation).
#[allow(unsafe_code)] // the AVX2 instantiation's call, after detection
fn step_block(path: SimdPath, b: &mut Block, call: &BlockCall, out: &mut [RobotState]) {
    #[cfg(target_arch = "x86_64")]
    {
        if path == SimdPath::Avx2 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the `avx2` target feature of the callee is present on
            // this CPU (detected on the line above).
            return unsafe { avx2::step_block(b, call, out) };
        }
    }
    portable::step_block(b, call, out)
}

/// What a fleet step asks of one block.
struct BlockCall<'a> {
    /// The step, s.
    dt: f64,
    /// The fleet's RK4 step length, s.
    h_max: f64,
    /// The torques of the block's lanes (padding lanes: robot 0's).
    u: &'a [Inputs; LANES],
    /// Whether the last sub-step's contact check may read the end outputs.
    end_contact: bool,
}

/// One instantiation of the block step under the attributes given (a
/// target feature), calling the derivative and outputs of the same
/// instantiation of `chartfree::lanes` (each out of line).
macro_rules! block_instantiation {
    ($(#[$cfg:meta])* mod $name:ident $(, #[$feature:meta])?) => {
        $(#[$cfg])*
        mod $name {
            use super::*;
            use crate::chartfree::lanes::$name as k;

            /// The functions of `k`, for the block step of this module only.
            struct K;

            // SAFETY (every call below): `K` is used only inside this module's
            // `step_block`, which has the target feature of `k`'s functions
            // and is called only where the CPU has it (plain functions, with
            // no feature, otherwise).
            #[allow(unsafe_code, unused_unsafe)]
            impl Kern for K {
                #[inline(always)]
                fn derivative(&self, m: &LaneModel<LANES>, y: &[V; N_QSTATES], u: &[V; 2]) -> LaneDerivative<LANES> {
                    unsafe { k::derivative(m, y, u) }
                }
                #[inline(always)]
                fn outputs(&self, m: &LaneModel<LANES>, y: &[V; N_QSTATES], u: &[V; 2]) -> LaneOutputs<LANES> {
                    unsafe { k::outputs(m, y, u) }
                }
                #[inline(always)]
                fn outputs_prepare(
                    &self,
                    m: &LaneModel<LANES>,
                    y: &[V; N_QSTATES],
                    u: &[V; 2],
                ) -> (LaneOutputs<LANES>, LanePrepared<LANES>) {
                    unsafe { k::outputs_prepare(m, y, u) }
                }
                #[inline(always)]
                fn derivative_prepared(
                    &self,
                    m: &LaneModel<LANES>,
                    y: &[V; N_QSTATES],
                    p: &LanePrepared<LANES>,
                    u: &[V; 2],
                ) -> LaneDerivative<LANES> {
                    unsafe { k::derivative_prepared(m, y, p, u) }
                }
            }

            #[inline(never)]
            $(#[$feature])?
            pub(super) fn step_block(b: &mut Block, call: &BlockCall, out: &mut [RobotState]) {
                step_block_with(&K, b, call, out)
            }
        }
    };
}

// Only `avx2` is enabled (never `fma`): the arithmetic stays unfused.
block_instantiation!(#[cfg(target_arch = "x86_64")] mod avx2, #[target_feature(enable = "avx2")]);
block_instantiation!(mod portable);

/// The lane functions a block step calls (each out of line, in the
/// instantiation of `chartfree::lanes` that matches the block step's).
trait Kern {
    /// `derivative_lanes`.
    fn derivative(&self, m: &LaneModel<LANES>, y: &[V; N_QSTATES], u: &[V; 2]) -> LaneDerivative<LANES>;
    /// `derivative_and_outputs_lanes`.
    fn outputs(&self, m: &LaneModel<LANES>, y: &[V; N_QSTATES], u: &[V; 2]) -> LaneOutputs<LANES>;
    /// The same outputs, and what they share with a derivative at `y`.
    fn outputs_prepare(
        &self,
        m: &LaneModel<LANES>,
        y: &[V; N_QSTATES],
        u: &[V; 2],
    ) -> (LaneOutputs<LANES>, LanePrepared<LANES>);
    /// The derivative at the state `p` was prepared at (the bits of `derivative`).
    fn derivative_prepared(
        &self,
        m: &LaneModel<LANES>,
        y: &[V; N_QSTATES],
        p: &LanePrepared<LANES>,
        u: &[V; 2],
    ) -> LaneDerivative<LANES>;
}

#[inline(always)]
fn step_block_with(k: &impl Kern, b: &mut Block, call: &BlockCall, out: &mut [RobotState]) {
    let BlockCall { dt, h_max, u, .. } = *call;
    // The checks of `Plant::step` and `solver::advance`, in their order.
    let dt_ok = dt.is_finite() && dt > 0.0;
    // The sub-step count of `ode::rk4` (= `solver::rk4_substeps`).
    let n = if dt_ok { (dt / h_max * (1.0 - 1e-12)).ceil().max(1.0) as u64 } else { 0 };
    let mut err: [Option<StepError>; LANES] = std::array::from_fn(|l| {
        if !dt_ok {
            Some(StepError::InvalidStep { dt })
        } else if let Err(e) = check_inputs(u[l]) {
            Some(e)
        } else if n > b.max_steps[l] {
            Some(StepError::TooManySteps { max: b.max_steps[l], time: b.time[l], lean: b.tracker[l].angles()[1] })
        } else {
            None
        }
    });
    let (mut contact, mut at_end) = ([None; LANES], [None; LANES]);
    if err.iter().any(Option::is_none) {
        (contact, at_end) = rk4_block(k, b, call, n, &mut err);
    }
    // `Plant::outputs`: the chart-free outputs of the held inputs, zero where not finite.
    let ul = [Lanes(b.inputs.map(|i| i.tau_drive)), Lanes(b.inputs.map(|i| i.tau_steer))];
    let (o, prepared) = k.outputs_prepare(&b.model, &b.y, &ul);
    b.prepared = Some(prepared);
    // The last sub-step's contact check, where its interpolated state is the
    // step's end state bit for bit: these outputs are the ones it would take.
    for l in 0..LANES {
        if let Some(t1) = at_end[l] {
            if o.ok[l] {
                let f = ChartFreeOutputs::from_array(&Lanes::lane(&o.out, l)).contact();
                contact[l] = check_contact(t1, f, b.mu[l]);
            }
        }
    }
    for (l, s) in out.iter_mut().enumerate() {
        let y: QState = Lanes::lane(&b.y, l);
        let c =
            if o.ok[l] { ChartFreeOutputs::from_array(&Lanes::lane(&o.out, l)) } else { ChartFreeOutputs::default() };
        s.result = match err[l].take() {
            Some(e) => Err(e),
            None => Ok(StepReport { internal_steps: n, contact: contact[l] }),
        };
        s.time = b.time[l];
        s.outputs = outputs_of(&chart_of(&y, &b.tracker[l]), b.inputs[l], &c);
    }
}

/// Lanes whose derivative is not finite stop with `Overflow` at their last
/// good sub-step (as `solver::advance` maps `OdeError::Rhs`).
#[inline(always)]
fn stop_failed(
    ok: [bool; LANES],
    active: &mut [bool; LANES],
    err: &mut [Option<StepError>; LANES],
    t_good: &[f64; LANES],
    tr: &[EulerTracker; LANES],
) {
    for l in 0..LANES {
        if active[l] && !ok[l] {
            active[l] = false;
            err[l] = Some(StepError::Overflow { time: t_good[l], lean: tr[l].angles()[1] });
        }
    }
}

/// `ode::rk4` with `solver::advance`'s step callback on the lanes without
/// an error yet; the lanes that end without one are written back. Returns
/// each lane's first contact violation, and the lanes whose last check is
/// left to the outputs at the step's end (with its time, [`Pending`]).
#[inline(always)]
fn rk4_block(
    k: &impl Kern,
    b: &mut Block,
    call: &BlockCall,
    n: u64,
    err: &mut [Option<StepError>; LANES],
) -> ([Option<ContactViolation>; LANES], Pending) {
    let BlockCall { dt, u, end_contact, .. } = *call;
    let h = dt / n as f64;
    let ul = [Lanes(u.map(|i| i.tau_drive)), Lanes(u.map(|i| i.tau_steer))];
    let m = &b.model;
    let t0 = b.time;
    let mut tr = b.tracker;
    let mut t_good = t0;
    let mut contact = [None; LANES];
    let mut at_end = [None; LANES];
    let mut active: [bool; LANES] = std::array::from_fn(|l| err[l].is_none());
    let mut cur = b.y;
    // The last outputs were taken at this state: their factor serves here.
    let d = match &b.prepared {
        Some(p) => k.derivative_prepared(m, &cur, p, &ul),
        None => k.derivative(m, &cur, &ul),
    };
    stop_failed(d.ok, &mut active, err, &t_good, &tr);
    let mut k1 = d.yd;
    for i in 0..n {
        if !active.contains(&true) {
            break;
        }
        let t: [f64; LANES] = std::array::from_fn(|l| t0[l] + h * i as f64);
        let d = k.derivative(m, &axpy(&cur, 0.5 * h, &[(1.0, &k1)]), &ul);
        stop_failed(d.ok, &mut active, err, &t_good, &tr);
        let k2 = d.yd;
        let d = k.derivative(m, &axpy(&cur, 0.5 * h, &[(1.0, &k2)]), &ul);
        stop_failed(d.ok, &mut active, err, &t_good, &tr);
        let k3 = d.yd;
        let d = k.derivative(m, &axpy(&cur, h, &[(1.0, &k3)]), &ul);
        stop_failed(d.ok, &mut active, err, &t_good, &tr);
        let k4 = d.yd;
        let mut next = axpy(&cur, h / 6.0, &[(1.0, &k1), (2.0, &k2), (2.0, &k3), (1.0, &k4)]);
        let t_next: [f64; LANES] =
            std::array::from_fn(|l| if i + 1 == n { t0[l] + dt } else { t0[l] + h * (i + 1) as f64 });
        let d = k.derivative(m, &next, &ul);
        stop_failed(d.ok, &mut active, err, &t_good, &tr);
        let mut kn = d.yd;
        project(&mut next, &mut kn);
        // The step callback: the tracker per lane on the interpolant of the
        // quaternion (`Dense::hermite` of its four components: each
        // component's interpolant is its own), and the state at the
        // sub-step's end for the contact check, on lanes.
        let hl: [f64; LANES] = std::array::from_fn(|l| t_next[l] - t[l]);
        let mut t1 = [0.0; LANES];
        for l in 0..LANES {
            if !active[l] {
                continue;
            }
            let q = |v: &[V; N_QSTATES]| -> [f64; 4] { std::array::from_fn(|k| v[IQ + k].0[l]) };
            let dense = Dense::hermite(t[l], hl[l], &q(&cur), &q(&k1), &q(&next), &q(&kn));
            tr[l].advance(dense.t0(), dense.t1(), |s| dense.eval_slice::<4>(s, 0));
            t_good[l] = dense.t1();
            t1[l] = dense.t1();
        }
        let want = (0..LANES).any(|l| active[l] && contact[l].is_none());
        if want {
            // `Dense::eval(t1)` of the whole state on lanes: `Dense::hermite`'s
            // coefficients and `Dense::poly`, the same operations per lane.
            let th = Lanes(std::array::from_fn(|l| (t1[l] - t[l]) / hl[l]));
            let th1 = 1.0 - th;
            let (hv, zero) = (Lanes(hl), V::splat(0.0));
            let yc: [V; N_QSTATES] = std::array::from_fn(|i| {
                let d = next[i] - cur[i];
                let r2 = hv * k1[i] - d;
                let r3 = d - hv * kn[i] - r2;
                cur[i] + th * (d + th1 * (r2 + th * (r3 + th1 * zero)))
            });
            let checked: [bool; LANES] = std::array::from_fn(|l| active[l] && contact[l].is_none());
            let real = checked[..b.real].iter().filter(|&&c| c).count() as u64;
            let at_end_state = |l: usize| yc.iter().zip(&next).all(|(a, e)| a.0[l].to_bits() == e.0[l].to_bits());
            if end_contact && i + 1 == n && (0..LANES).all(|l| !checked[l] || at_end_state(l)) {
                // The last sub-step interpolates to its end state exactly
                // (as it nearly always does): the outputs the step ends
                // with are taken there with these torques, so they check it.
                for l in (0..LANES).filter(|&l| checked[l]) {
                    at_end[l] = Some(t1[l]);
                }
                b.checks.from_end += real;
            } else {
                b.checks.apart += real;
                // `QuatModel::contact_force` (skipped where not finite), then `check_contact`.
                let o = k.outputs(m, &yc, &ul);
                for l in 0..LANES {
                    if checked[l] && o.ok[l] {
                        let f = ChartFreeOutputs::from_array(&Lanes::lane(&o.out, l)).contact();
                        contact[l] = check_contact(t1[l], f, b.mu[l]);
                    }
                }
            }
        }
        cur = next;
        k1 = kn;
    }
    for l in 0..LANES {
        if active[l] {
            for (v, c) in b.y.iter_mut().zip(&cur) {
                v.0[l] = c.0[l];
            }
            b.tracker[l] = tr[l];
            b.solver[l].accepted += n;
            b.time[l] += dt;
            b.inputs[l] = u[l];
        }
    }
    (contact, at_end)
}

/// Per lane, the time at which the contact check is taken from the outputs
/// at the end of the step ([`rk4_block`]).
type Pending = [Option<f64>; LANES];

/// `ode::axpy` on lanes: y + h·Σ c·k, the sum from 0 in the terms' order.
#[inline(always)]
fn axpy<const K: usize>(y: &[V; N_QSTATES], h: f64, terms: &[(f64, &[V; N_QSTATES]); K]) -> [V; N_QSTATES] {
    let mut out = *y;
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = V::splat(0.0);
        for (c, k) in terms {
            acc = acc + *c * k[i];
        }
        *o = *o + h * acc;
    }
    out
}

/// `HeldInputs::project` per lane: the quaternion and its derivative scaled
/// by 1/|q| where |q| is finite and > 0, left alone elsewhere.
#[inline(always)]
fn project(y: &mut [V; N_QSTATES], dy: &mut [V; N_QSTATES]) {
    let n = (y[IQ] * y[IQ] + y[IQ + 1] * y[IQ + 1] + y[IQ + 2] * y[IQ + 2] + y[IQ + 3] * y[IQ + 3]).sqrt();
    let s = 1.0 / n;
    let ok = n.0.map(|v| v.is_finite() && v > 0.0);
    let sel = |a: V, b: V| Lanes(std::array::from_fn(|l| if ok[l] { a.0[l] } else { b.0[l] }));
    for i in IQ..IQ + 4 {
        y[i] = sel(y[i] * s, y[i]);
        dy[i] = sel(dy[i] * s, dy[i]);
    }
}
