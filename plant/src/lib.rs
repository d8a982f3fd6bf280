#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// `unsafe` only where `chartfree::lanes` and `fleet::lanes` call their AVX2
// functions after detecting AVX2 (each such block carries a SAFETY comment).
#![deny(unsafe_code)]

pub mod chartfree;
pub mod compact;
pub mod continuous;
pub mod dynamics;
pub mod error;
pub mod fleet;
pub mod names;
pub mod params;
pub mod plant;
pub mod scenario;
pub mod solver;
pub mod state;

pub use compact::Compact;
pub use dynamics::Model;
pub use error::{BuildError, ParamError, SolverError, StepError};
pub use fleet::auto::AutoFleet;
pub use fleet::lanes::{ContactChecks, LaneFleet, LaneFleetError, LaneFleetResetError};
pub use fleet::{pool, Fleet, FleetError, Pool, PoolError, RobotState};
pub use names::{Bounds, Causality, Depends, Field, Limit, N_INITIAL, N_INPUTS, N_PARAMS, N_SOLVER};
pub use params::Params;
pub use plant::{Plant, Snapshot, SnapshotError, StepReport, SNAPSHOT_MAGIC, SNAPSHOT_VERSION};
pub use scenario::{
    DriveError, InputRow, InputSchedule, PlantStepper, RunError, RunSummary, Scenario, ScenarioError, Stepper,
};
pub use solver::{Integrator, SolverMemory, SolverSettings};
pub use state::{ContactViolation, InitialConditions, Inputs, Outputs, State, N_OUTPUTS, N_STATES};
