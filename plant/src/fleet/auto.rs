//! [`AutoFleet`]: the fleet that picks its own layout, for the servers (the
//! bus's `serve --fleet`) and the Python package. Robots that all integrate
//! with fixed-step RK4 at one step length, at least [`MIN_LANED`] of them,
//! step on [`LaneFleet`] (four robots per SIMD block); any other fleet on the
//! scalar [`Fleet`]. Both are bit-identical to separate [`Plant`]s, so the
//! choice changes the speed and nothing else.
//!
//! A per-robot reset with a plant the lanes cannot carry (another
//! integrator or step length) turns a laned fleet into a scalar one, with
//! every other robot in its current state: a reset is never refused for
//! the layout's sake.

use super::lanes::{LaneFleet, LANES};
use super::{Fleet, FleetError, Pool, RobotState};
use crate::plant::{Plant, Snapshot};
use crate::state::Inputs;

/// Fewest robots stepped on lanes. One robot alone steps faster on its
/// scalar plant than in a block of four lanes of which three are padding.
pub const MIN_LANED: usize = 2;

/// A fleet on lanes where its plants allow it, else scalar.
#[derive(Debug, Clone)]
pub enum AutoFleet {
    /// Fixed-step RK4 at one step length: four robots per block.
    Lanes(LaneFleet),
    /// Anything else (dopri5, mixed steps, a single robot).
    Scalar(Fleet),
}

impl AutoFleet {
    /// A fleet of these plants (robot `i` is `plants[i]`), on lanes if it can be.
    pub fn new(plants: Vec<Plant>) -> Self {
        if plants.len() >= MIN_LANED && LaneFleet::check(&plants).is_ok() {
            AutoFleet::Lanes(LaneFleet::new(plants).expect("checked"))
        } else {
            AutoFleet::Scalar(Fleet::new(plants))
        }
    }

    /// The fleet stepping on `pool` (else on rayon's global pool).
    pub fn on(self, pool: Option<Pool>) -> Self {
        match self {
            AutoFleet::Lanes(f) => AutoFleet::Lanes(f.on(pool)),
            AutoFleet::Scalar(f) => AutoFleet::Scalar(f.on(pool)),
        }
    }

    /// Does the fleet step on lanes?
    pub fn is_laned(&self) -> bool {
        matches!(self, AutoFleet::Lanes(_))
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.states().len()
    }

    /// No robots?
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every robot's state after the last step or change.
    pub fn states(&self) -> &[RobotState] {
        match self {
            AutoFleet::Lanes(f) => f.states(),
            AutoFleet::Scalar(f) => f.states(),
        }
    }

    /// Robot `i`'s snapshot.
    pub fn snapshot(&self, i: usize) -> Option<Snapshot> {
        match self {
            AutoFleet::Lanes(f) => f.snapshot(i),
            AutoFleet::Scalar(f) => f.plant(i).map(Plant::snapshot),
        }
    }

    /// Robot `i` as a plant in its current state.
    pub fn plant(&self, i: usize) -> Option<Plant> {
        match self {
            AutoFleet::Lanes(f) => f.plant(i),
            AutoFleet::Scalar(f) => f.plant(i).cloned(),
        }
    }

    /// Robot `i`'s held torques.
    pub fn inputs(&self, i: usize) -> Option<Inputs> {
        self.snapshot(i).map(|s| s.inputs)
    }

    /// Replace robot `i`'s plant; the others go on from their states. A
    /// plant that the lanes cannot carry makes the fleet scalar.
    pub fn reset_robot(&mut self, i: usize, plant: Plant) -> Result<&RobotState, FleetError> {
        let robots = self.len();
        if i >= robots {
            return Err(FleetError::Index { index: i, robots });
        }
        if let AutoFleet::Lanes(f) = self {
            if f.carries(&plant) {
                f.reset_robot(i, plant).expect("index and plant checked");
                return Ok(&self.states()[i]);
            }
            let plants = (0..robots).map(|j| f.plant(j).expect("a robot of the fleet")).collect();
            let pool = f.pool().cloned();
            *self = AutoFleet::Scalar(Fleet::new(plants).on(pool));
        }
        match self {
            AutoFleet::Scalar(f) => f.reset_robot(i, plant),
            AutoFleet::Lanes(_) => unreachable!("made scalar above"),
        }
    }

    /// Set robot `i`'s held torques without stepping ([`Fleet::set_inputs`]).
    pub fn set_inputs(&mut self, i: usize, inputs: Inputs) -> Result<&RobotState, FleetError> {
        match self {
            AutoFleet::Lanes(f) => f.set_inputs(i, inputs),
            AutoFleet::Scalar(f) => f.set_inputs(i, inputs),
        }
    }

    /// Advance every robot by `dt` with its torques ([`Fleet::step`]).
    pub fn step(&mut self, dt: f64, torques: &[Inputs]) -> Result<&[RobotState], FleetError> {
        self.step_with(dt, torques.len(), |i| torques[i])
    }

    /// [`AutoFleet::step`] with the torques read through `torque(i)`; `n`
    /// must be the fleet's size.
    pub fn step_with(
        &mut self,
        dt: f64,
        n: usize,
        torque: impl Fn(usize) -> Inputs + Sync,
    ) -> Result<&[RobotState], FleetError> {
        match self {
            AutoFleet::Lanes(f) => f.step_with(dt, n, torque),
            AutoFleet::Scalar(f) => f.step_with(dt, n, torque),
        }
    }
}

// A block is four robots; the threshold must not exceed it for a fleet of
// one full block to be laned.
const _: () = assert!(MIN_LANED <= LANES);
