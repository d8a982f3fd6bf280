//! The singularity-free formulation (docs/model.md, "No singularity"): a 13-number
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
//! | [`dual`] | the scalar types of the equations: `f64` and forward-mode dual numbers [`dual::Dual`] |
//! | [`lanes`] | [`lanes::Lanes`]: several robots per value (one per lane), bit-identical per lane to the `f64` path, AVX2 chosen at run time |
//! | [`opcount`] | the operation count of one derivative (a counting scalar), for the roofline |
//! | [`ad`] | exact derivatives by AD: directional and adjoint products, Jacobians, `linearize` in minimal coordinates, the sensitivity of an RK4 step |
//! | [`euler`] | [`EulerTracker`]: heading, lean, spin and their rates as a continuous branch, through exact and near passes |

//!
//! **Wiring notes (for the plant, the FMU and the bus).** Initial state:
//! [`model::from_initial`] (any lean0) and [`EulerTracker::new`] with the
//! given angles. Step: [`Dopri5::integrate`] or [`ode::rk4`] on
//! [`HeldInputs`], calling [`EulerTracker::advance`] from the `on_step`
//! callback with `dense.eval_slice::<4>(t, model::IQ)`. Outputs:
//! [`QuatModel::outputs`] (chart-free), [`EulerTracker::angles`] and
//! [`EulerTracker::rates`] (with `shell_w*`), swing = spin − drive_angle,
//! swing_rate = spin_rate − drive_rate. History for snapshots and the FMU
//! state: [`Dopri5Memory`] and [`EulerTracker::to_bytes`] (36 bytes,
//! versioned).

pub mod ad;
pub mod dual;
pub mod euler;
pub mod lanes;
pub mod model;
pub mod ode;
pub mod opcount;

pub use euler::StepTrack;
pub use euler::{EulerTracker, TrackerBytesError};
pub use model::{ChartFreeOutputs, NonFiniteState, QuatModel, N_QSTATES};
pub use ode::{Dense, Dopri5, Dopri5Memory, OdeError, OdeSystem};

use crate::state::Inputs;
use model::{QState, IQ};

/// The robot with its inputs held (zero-order hold) as an [`OdeSystem`] of
/// the 13 states. After each accepted step the quaternion is renormalised
/// (and the FSAL derivative's quaternion part scaled alike), unless
/// `renormalise` is false; see [`ode`] for why this leaves the trajectory
/// unchanged beyond rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldInputs {
    /// The model.
    pub model: QuatModel,
    /// The inputs in force.
    pub inputs: Inputs,
    /// Renormalise the quaternion after each accepted step (default use: true).
    pub renormalise: bool,
}

impl HeldInputs {
    /// The model with these inputs held, renormalising.
    pub fn new(model: QuatModel, inputs: Inputs) -> Self {
        HeldInputs { model, inputs, renormalise: true }
    }
}

impl OdeSystem<N_QSTATES> for HeldInputs {
    type Error = NonFiniteState;

    #[inline]
    fn rhs(&self, y: &QState) -> Result<QState, NonFiniteState> {
        self.model.derivative(y, self.inputs)
    }

    fn project(&self, y: &mut QState, dy: &mut QState) {
        if !self.renormalise {
            return;
        }
        let n = (y[IQ] * y[IQ] + y[IQ + 1] * y[IQ + 1] + y[IQ + 2] * y[IQ + 2] + y[IQ + 3] * y[IQ + 3]).sqrt();
        if n.is_finite() && n > 0.0 {
            let s = 1.0 / n;
            for i in IQ..IQ + 4 {
                y[i] *= s;
                dy[i] *= s;
            }
        }
    }
}
