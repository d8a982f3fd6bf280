//! Solver settings, and the plant's step: the singularity-free state
//! integrated by [`crate::chartfree::ode`] (RK4 or Dormand–Prince 5(4)), with
//! the Euler outputs tracked on the interpolant. There is no singularity and
//! no threshold guarding one: a step fails only where the tolerance cannot be
//! met, too many steps are needed, or a value overflows.

use serde::{Deserialize, Serialize};

use crate::chartfree::model::{QState, IQ};
use crate::chartfree::ode::{self, Dense, Dopri5, Dopri5Memory, OdeError};
use crate::chartfree::{EulerTracker, HeldInputs, QuatModel, N_QSTATES};
use crate::error::{SolverError, StepError};
pub use crate::names::{Integrator, SolverSettings};
use crate::state::{check_contact, ContactViolation, Inputs};

impl SolverSettings {
    /// Fixed-step RK4 with step `h`.
    pub fn rk4(h: f64) -> Self {
        SolverSettings { integrator: Integrator::Rk4, max_step: h, ..Default::default() }
    }

    /// Adaptive Dormand–Prince with relative and absolute tolerances.
    pub fn dopri5(rtol: f64, atol: f64) -> Self {
        SolverSettings { integrator: Integrator::Dopri5, rtol, atol, ..Default::default() }
    }

    /// RK4's default step, s.
    pub const RK4_DEFAULT_STEP: f64 = 1e-3;
    /// The adaptive integrator's default largest step, s.
    pub const DOPRI5_DEFAULT_MAX_STEP: f64 = 0.05;

    /// The largest internal step in force: `max_step`, or the integrator's default when it is 0.
    pub fn step_limit(&self) -> f64 {
        if self.max_step > 0.0 {
            self.max_step
        } else {
            match self.integrator {
                Integrator::Rk4 => Self::RK4_DEFAULT_STEP,
                Integrator::Dopri5 => Self::DOPRI5_DEFAULT_MAX_STEP,
            }
        }
    }

    /// Check every bound; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        let pos = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SolverError { name, value: v, bound: "must be finite and > 0" })
            }
        };
        if !(self.max_step.is_finite() && self.max_step >= 0.0) {
            return Err(SolverError {
                name: "max_step",
                value: self.max_step,
                bound: "must be finite and >= 0 (0: the integrator's default)",
            });
        }
        if self.integrator == Integrator::Dopri5 {
            pos("rtol", self.rtol)?;
            pos("atol", self.atol)?;
            pos("min_step", self.min_step)?;
            if self.rtol < 1e-14 {
                return Err(SolverError {
                    name: "rtol",
                    value: self.rtol,
                    bound: "must be >= 1e-14 (below that rounding dominates)",
                });
            }
            if self.min_step > self.step_limit() {
                // Blame the setting that was changed: an explicit `max_step` below the
                // smallest step (the FMU has no `min_step` variable), else `min_step`.
                return Err(if self.max_step > 0.0 {
                    SolverError {
                        name: "max_step",
                        value: self.max_step,
                        bound: "must be 0 (the integrator's default) or no smaller than the smallest step \
                                dopri5 may take (1e-12 s unless changed)",
                    }
                } else {
                    SolverError { name: "min_step", value: self.min_step, bound: "must be <= max_step" }
                });
            }
        }
        if self.max_steps == 0 {
            return Err(SolverError { name: "max_steps", value: 0.0, bound: "must be >= 1" });
        }
        Ok(())
    }
}

/// What an integrator carries from one call of `step` to the next. Part of
/// the plant's state: saving and restoring it reproduces a run bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SolverMemory {
    /// Step-size proposal for the next adaptive step, s (0 = none yet).
    pub h_next: f64,
    /// Error norm of the last accepted adaptive step (for the PI controller).
    pub err_prev: f64,
    /// Accepted internal steps so far.
    pub accepted: u64,
    /// Rejected internal steps so far.
    pub rejected: u64,
}

/// The result of integrating over one interval.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Advance {
    /// Internal steps taken in this interval.
    pub steps: u64,
    /// First contact-validity violation met at an internal step's end, if any.
    pub contact: Option<ContactViolation>,
}

/// Number of equal sub-steps of length ≤ h covering dt (with a relative
/// slack of 1e-12 so that dt = n·h in floating point gives n, not n + 1).
pub fn rk4_substeps(dt: f64, h: f64) -> u64 {
    let n = (dt / h * (1.0 - 1e-12)).ceil();
    if n < 1.0 {
        1
    } else {
        n as u64
    }
}

/// The chart-free integrator settings of these solver settings.
pub fn dopri5_of(s: &SolverSettings) -> Dopri5 {
    Dopri5 { rtol: s.rtol, atol: s.atol, h_max: s.step_limit(), h_min: s.min_step, max_steps: s.max_steps }
}

impl From<SolverMemory> for Dopri5Memory {
    fn from(m: SolverMemory) -> Self {
        Dopri5Memory { h_next: m.h_next, err_prev: m.err_prev, accepted: m.accepted, rejected: m.rejected }
    }
}

impl From<Dopri5Memory> for SolverMemory {
    fn from(m: Dopri5Memory) -> Self {
        SolverMemory { h_next: m.h_next, err_prev: m.err_prev, accepted: m.accepted, rejected: m.rejected }
    }
}

/// Integrate the singularity-free state from `t0` over exactly `dt` with
/// constant inputs, tracking the Euler outputs on each internal step's
/// interpolant (dopri5's dense output, RK4's cubic Hermite interpolant) and
/// checking the contact force at each internal step's end. On success `y`,
/// `tracker` and `mem` hold the new values; on error they are untouched and
/// the error names the time and lean of the last good internal step.
#[allow(clippy::too_many_arguments)] // the plant's pieces of state, each updated together or not at all
pub fn advance(
    model: &QuatModel,
    s: &SolverSettings,
    t0: f64,
    dt: f64,
    y: &mut QState,
    tracker: &mut EulerTracker,
    mem: &mut SolverMemory,
    inp: Inputs,
) -> Result<Advance, StepError> {
    let sys = HeldInputs::new(*model, inp);
    let mu = model.params().friction_coefficient;
    let mut tr = *tracker;
    // Time of the last accepted internal step (for the errors).
    let mut t_good = t0;
    let mut contact = None;
    let mut on_step = |d: &Dense<N_QSTATES>| {
        tr.advance(d.t0(), d.t1(), |t| d.eval_slice::<4>(t, IQ));
        t_good = d.t1();
        if contact.is_none() {
            if let Ok(f) = model.contact_force(&d.eval(d.t1()), inp) {
                contact = check_contact(d.t1(), f, mu);
            }
        }
    };
    let mut yy = *y;
    let result = match s.integrator {
        Integrator::Rk4 => {
            let n = rk4_substeps(dt, s.step_limit());
            if n > s.max_steps {
                return Err(StepError::TooManySteps { max: s.max_steps, time: t0, lean: tracker.angles()[1] });
            }
            ode::rk4(&sys, s.step_limit(), t0, dt, &mut yy, &mut on_step).map(|n| (n, Dopri5Memory::from(*mem)))
        }
        Integrator::Dopri5 => {
            let mut m = Dopri5Memory::from(*mem);
            dopri5_of(s).integrate(&sys, &mut m, t0, dt, &mut yy, &mut on_step).map(|n| (n, m))
        }
    };
    let lean = tr.angles()[1];
    match result {
        Ok((steps, mut m)) => {
            if s.integrator == Integrator::Rk4 {
                m.accepted += steps;
            }
            *y = yy;
            *tracker = tr;
            *mem = m.into();
            Ok(Advance { steps, contact })
        }
        Err(OdeError::Rhs { .. }) => Err(StepError::Overflow { time: t_good, lean }),
        Err(OdeError::ToleranceNotMet { step, .. }) => Err(StepError::ToleranceNotMet { time: t_good, step, lean }),
        Err(OdeError::TooManySteps { max, .. }) => Err(StepError::TooManySteps { max, time: t_good, lean }),
    }
}
