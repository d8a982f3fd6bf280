//! Error types. Every error says what was wrong and, where it helps, what to do.

use thiserror::Error;

use crate::compact::Compact;

/// An invalid parameter or initial condition.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// A value outside its bound.
    #[error("parameter `{name}` = {} is invalid: it {bound}", Compact(*.value))]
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
#[error("solver setting `{name}` = {} is invalid: it {bound}", Compact(*.value))]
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
    #[error("initial condition `{name}` = {} is invalid: {why}", Compact(*.value))]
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
    #[error("step size dt = {} is invalid: it must be finite and > 0", Compact(*.dt))]
    InvalidStep {
        /// The rejected step.
        dt: f64,
    },
    /// An input was not finite.
    #[error("input `{name}` = {} is not finite; inputs must be finite numbers", Compact(*.value))]
    NonFiniteInput {
        /// Public name of the input.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The adaptive integrator could not meet its tolerance.
    #[error(
        "the integrator could not meet its tolerance at t = {} s (step {step:e} s, lean = {} rad); \
         loosen the tolerance or lower the minimum step",
        Compact(*.time),
        Compact(*.lean)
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
    #[error(
        "the step needs more than {max} internal steps at t = {} s (lean = {} rad)",
        Compact(*.time),
        Compact(*.lean)
    )]
    TooManySteps {
        /// The limit.
        max: u64,
        /// Time of the last good state, s.
        time: f64,
        /// Lean angle there, rad.
        lean: f64,
    },
    /// The dynamics overflowed: a state derivative or a new state is not a
    /// finite number, because an input, a
    /// parameter or a rate is too large for `f64` arithmetic. An integrator
    /// failure, not the end of the model: other inputs or settings may succeed.
    #[error(
        "the integrator failed at t = {} s (lean = {} rad): the dynamics overflowed to a non-finite value, \
         an input, parameter or rate is too large",
        Compact(*.time),
        Compact(*.lean)
    )]
    Overflow {
        /// Time of the last good state, s.
        time: f64,
        /// Lean angle of the last good state, rad.
        lean: f64,
    },
}
