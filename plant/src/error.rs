//! Error types. Every error says what was wrong and, where it helps, what to do.

use thiserror::Error;

/// An invalid parameter or initial condition.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// A value outside its bound.
    #[error("parameter `{name}` = {value} is invalid: it {bound}")]
    OutOfBounds {
        /// Public name of the field.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The bound it violates, in words.
        bound: String,
    },
    /// A name that is not a parameter.
    #[error("unknown parameter `{name}`")]
    Unknown {
        /// The name given.
        name: String,
    },
}

/// An invalid solver setting.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("solver setting `{name}` = {value} is invalid: it {bound}")]
pub struct SolverError {
    /// Name of the setting.
    pub name: &'static str,
    /// The rejected value.
    pub value: f64,
    /// The bound it violates.
    pub bound: &'static str,
}

/// Why the plant could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BuildError {
    /// Bad physical parameter.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Bad solver setting.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// Bad initial state.
    #[error("initial condition `{name}` = {value} is invalid: {why}")]
    Initial {
        /// Public name (`lean0`, ...).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Why.
        why: &'static str,
    },
}

/// Why a step failed. After any of these the plant's state is exactly what it
/// was before the call, so the caller may change something and retry.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StepError {
    /// `dt` was not finite or not > 0.
    #[error("step size dt = {dt} is invalid: it must be finite and > 0")]
    InvalidStep {
        /// The rejected step.
        dt: f64,
    },
    /// An input was not finite.
    #[error("input `{name}` = {value} is not finite; inputs must be finite numbers")]
    NonFiniteInput {
        /// Public name of the input.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The lean angle reached the coordinate singularity cos(lean) = 0.
    #[error(
        "lean singularity at t = {time} s: lean = {lean} rad (cos(lean) = {cos_lean:e}); \
         the coordinates break down with the axle vertical and the model cannot go on"
    )]
    Singularity {
        /// Time of the last good state, s.
        time: f64,
        /// Lean angle where the singularity was met, rad.
        lean: f64,
        /// cos(lean) there.
        cos_lean: f64,
    },
    /// The adaptive integrator could not meet its tolerance.
    #[error(
        "the integrator could not meet its tolerance at t = {time} s (step {step:e} s, lean = {lean} rad); \
         loosen the tolerance or lower the minimum step"
    )]
    ToleranceNotMet {
        /// Time of the last good state, s.
        time: f64,
        /// Step size tried, s.
        step: f64,
        /// Lean angle there, rad.
        lean: f64,
    },
    /// The step would need more internal steps than allowed.
    #[error("the step needs more than {max} internal steps at t = {time} s (lean = {lean} rad)")]
    TooManySteps {
        /// The limit.
        max: u64,
        /// Time of the last good state, s.
        time: f64,
        /// Lean angle there, rad.
        lean: f64,
    },
}

impl StepError {
    /// True when the model itself cannot go on (the lean singularity), false
    /// when a retry with other settings or inputs may succeed.
    pub fn is_terminal(&self) -> bool {
        matches!(self, StepError::Singularity { .. })
    }
}
