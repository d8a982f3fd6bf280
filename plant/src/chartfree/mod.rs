//! The singularity-free formulation (MODEL.md, "No singularity"): a 13-number
//! state with the shell orientation as a unit quaternion, its equations of
//! motion, a generic integrator with dense output, and the tracking of the
//! Euler outputs through the pole.
//!
//! These modules stand beside today's Euler-angle [`crate::Model`] (which is
//! kept as the test oracle) and do not change the crate's public API; the
//! plant, the FMU and the bus are wired to them separately.
//!
//! | module | contents |
//! |---|---|
//! | [`model`] | [`QuatModel`]: the state layout, the derivative f(state, inputs), contact force, energy, power and every chart-free output |
//! | [`ode`] | RK4 and Dormand–Prince 5(4) with dense output, generic over the state length |
//! | [`euler`] | [`EulerTracker`]: heading, lean, spin and their rates as a continuous branch, through exact and near passes |

pub mod euler;
pub mod model;
pub mod ode;

pub use euler::{EulerTracker, TrackerBytesError};
pub use model::{ChartFreeOutputs, NonFiniteState, QuatModel, N_QSTATES};
pub use ode::{Dense, Dopri5, Dopri5Memory, OdeError, OdeSystem};
