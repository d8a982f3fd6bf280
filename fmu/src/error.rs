//! The FMU's error type. Every failure of an FMI call is one [`FmuError`];
//! [`FmuError::status`] is the one place that decides which `fmi2Status` it
//! is answered with, and [`FmuError::category`] the log category it is
//! reported in. Numbers in the messages print through [`Compact`].

use spherebot_plant::{BuildError, Compact, StepError};
use thiserror::Error;

use spherebot_plant::chartfree::NonFiniteState;

use crate::state::{Category, Interface, Mode, Status};
use crate::state_bytes::StateError;

/// Why an FMI call failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FmuError {
    /// The call is not allowed in the instance's current state (FMI 2.0.5 state table).
    #[error("{func}: illegal call sequence: not allowed in state {mode:?}")]
    IllegalCall {
        /// FMI function name.
        func: &'static str,
        /// The instance's state.
        mode: Mode,
    },
    /// A panic was caught earlier; only fmi2Reset and fmi2FreeInstance help.
    #[error("{func}: the instance panicked earlier; call fmi2Reset or fmi2FreeInstance")]
    Poisoned {
        /// FMI function name.
        func: &'static str,
    },
    /// A required pointer argument is null.
    #[error("{func}: {what} is a null pointer")]
    NullPointer {
        /// FMI function name.
        func: &'static str,
        /// Which argument (FMI's name for it).
        what: &'static str,
    },
    /// A pointer argument is not aligned for its element type.
    #[error("{func}: {what} is not aligned for its element type")]
    Misaligned {
        /// FMI function name.
        func: &'static str,
        /// Which argument.
        what: &'static str,
    },
    /// An array longer than the address space allows.
    #[error("{func}: {what} of {n} elements is longer than any array can be")]
    TooLong {
        /// FMI function name.
        func: &'static str,
        /// Which argument.
        what: &'static str,
        /// The length given.
        n: usize,
    },
    /// No variable has this value reference.
    #[error("{func}: unknown value reference {vr}")]
    UnknownVr {
        /// FMI function name.
        func: &'static str,
        /// The value reference given.
        vr: u32,
    },
    /// The FMU has no variables of the function's type (Boolean, String).
    #[error("{func}: unknown value reference {vr} (the FMU has no variables of this type)")]
    NoVariablesOfType {
        /// FMI function name.
        func: &'static str,
        /// The first value reference given.
        vr: u32,
    },
    /// The value reference is of another base type than the function's.
    #[error("{func}: value reference {vr} ({name}) is {actual}")]
    WrongType {
        /// FMI function name.
        func: &'static str,
        /// The value reference.
        vr: u32,
        /// The variable's name.
        name: &'static str,
        /// Its type in words ("an Integer", "a Real").
        actual: &'static str,
    },
    /// The variable may not be set now.
    #[error("{func}: cannot set {name} (value reference {vr}): {why}")]
    NotSettable {
        /// FMI function name.
        func: &'static str,
        /// The variable's name.
        name: &'static str,
        /// Its value reference.
        vr: u32,
        /// Why not.
        why: String,
    },
    /// A Real value that is NaN or infinite (nothing of the call is applied).
    #[error("{func}: {name} = {} is not finite; not applied", Compact(*.value))]
    NonFinite {
        /// FMI function name.
        func: &'static str,
        /// The variable's name.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// An `integrator` code that names no integrator.
    #[error("{func}: integrator = {value} is invalid: use 0 (dopri5) or 1 (rk4)")]
    BadIntegrator {
        /// FMI function name.
        func: &'static str,
        /// The rejected code.
        value: i32,
    },
    /// An argument out of its bound (`tolerance`, `startTime`, `stopTime`).
    #[error("{func}: {name} = {} {bound}", Compact(*.value))]
    BadArgument {
        /// FMI function name.
        func: &'static str,
        /// FMI's name for the argument.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The bound, in words.
        bound: String,
    },
    /// fmi2SetDebugLogging with a category the FMU does not declare.
    #[error("fmi2SetDebugLogging: unknown log category {name:?}")]
    UnknownCategory {
        /// The name given.
        name: String,
    },
    /// The plant cannot be built from the parameters, initial conditions and solver settings.
    #[error("{func}: cannot build the plant: {source}")]
    Build {
        /// FMI function name.
        func: &'static str,
        /// What the plant refused.
        #[source]
        source: BuildError,
    },
    /// The plant refused the inputs.
    #[error("{func}: {source}")]
    Input {
        /// FMI function name.
        func: &'static str,
        /// What the plant refused.
        #[source]
        source: StepError,
    },
    /// fmi2DoStep's communicationStepSize is not finite or not > 0.
    #[error("fmi2DoStep: communicationStepSize = {} must be finite and > 0", Compact(*.h))]
    BadStepSize {
        /// The step size given, s.
        h: f64,
    },
    /// fmi2DoStep at another time than the FMU's.
    #[error(
        "fmi2DoStep: currentCommunicationPoint = {} s does not match the FMU's time {} s",
        Compact(*.t),
        Compact(*.time)
    )]
    CommunicationPoint {
        /// currentCommunicationPoint, s.
        t: f64,
        /// The FMU's time, s.
        time: f64,
    },
    /// fmi2DoStep would not advance time: `t + h` rounds to `t`.
    #[error(
        "fmi2DoStep: communicationStepSize = {} s is below the resolution of the time {} s, so the step \
         would not advance time (t + h == t in double precision); use a larger step or an earlier startTime",
        Compact(*.h),
        Compact(*.time)
    )]
    NoProgress {
        /// The step size given, s.
        h: f64,
        /// The FMU's time, s.
        time: f64,
    },
    /// fmi2DoStep past the stop time given to fmi2SetupExperiment.
    #[error("fmi2DoStep: the step to {} s goes past the stop time {} s", Compact(*.end), Compact(*.stop))]
    PastStopTime {
        /// Where the step would end, s.
        end: f64,
        /// The stop time, s.
        stop: f64,
    },
    /// The plant could not take the step: fmi2Discard, the state stays at `time`.
    #[error(
        "fmi2DoStep from t = {} s with h = {} s discarded: {source}; the FMU stays at t = {} s; \
         roll back with fmi2SetFMUstate and retry with other settings",
        Compact(*.t),
        Compact(*.h),
        Compact(*.time)
    )]
    StepDiscarded {
        /// currentCommunicationPoint, s.
        t: f64,
        /// communicationStepSize, s.
        h: f64,
        /// The last successful time, s.
        time: f64,
        /// Why the plant failed; never terminal (the state has no singularity).
        #[source]
        source: StepError,
    },
    /// A status kind this FMU does not provide: fmi2Discard.
    #[error("{func}: status kind {kind} is not available ({why})")]
    StatusUnavailable {
        /// FMI function name.
        func: &'static str,
        /// The fmi2StatusKind given.
        kind: u32,
        /// Which kinds are available.
        why: &'static str,
    },
    /// A function whose capability flag is false.
    #[error("{func}: not supported ({why})")]
    Unsupported {
        /// FMI function name.
        func: &'static str,
        /// The capability flag.
        why: &'static str,
    },
    /// fmi2CancelStep: there are no asynchronous steps.
    #[error("fmi2CancelStep: fmi2DoStep never returns fmi2Pending (canRunAsynchronuously=false)")]
    NoAsynchronousStep,
    /// An `fmi2FMUstate` this FMU did not issue, or freed already.
    #[error("{func}: {what} is not a live FMU state of this FMU (foreign, freed or never issued)")]
    ForeignState {
        /// FMI function name.
        func: &'static str,
        /// Which argument.
        what: &'static str,
    },
    /// The master's buffer for fmi2SerializeFMUstate is too small.
    #[error("fmi2SerializeFMUstate: buffer of {size} bytes is too small, {needed} needed")]
    BufferTooSmall {
        /// Size given.
        size: usize,
        /// Size needed (fmi2SerializedFMUstateSize).
        needed: usize,
    },
    /// fmi2DeSerializeFMUstate got bytes that are not a valid state.
    #[error("fmi2DeSerializeFMUstate: {0}")]
    Deserialize(#[from] StateError),
    /// A panic inside the FMU, caught at the boundary; the instance is poisoned.
    #[error("{func}: internal error (panic: {text}); the instance is unusable until fmi2Reset or fmi2FreeInstance")]
    Panic {
        /// FMI function name.
        func: &'static str,
        /// The panic message.
        text: String,
    },
    /// Another call on the same instance is running (a concurrent or re-entrant call).
    #[error(
        "{func}: another call on this instance is still running (the master must not call one instance \
         concurrently or from inside the logger)"
    )]
    Busy {
        /// FMI function name.
        func: &'static str,
    },
    /// fmi2Instantiate with an empty instance name.
    #[error("fmi2Instantiate: instanceName must not be empty")]
    EmptyName,
    /// fmi2Instantiate with another GUID than this binary's.
    #[error(
        "fmi2Instantiate: GUID mismatch: got \"{got}\", this binary is \"{expected}\" \
         (the modelDescription.xml does not belong to this binary)"
    )]
    GuidMismatch {
        /// The GUID given.
        got: String,
        /// This binary's GUID.
        expected: String,
    },
    /// fmi2Instantiate with an fmuType that is neither Model Exchange nor Co-Simulation.
    #[error("fmi2Instantiate: fmuType {0} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)")]
    UnknownFmuType(i64),
    /// A function of the other interface (a Co-Simulation function on a Model
    /// Exchange instance, or the reverse).
    #[error("{func}: this instance was instantiated for {interface}; {func} belongs to {other} only")]
    WrongInterface {
        /// FMI function name.
        func: &'static str,
        /// The instance's interface.
        interface: Interface,
        /// The interface the function belongs to.
        other: Interface,
    },
    /// An array whose length must be a fixed number.
    #[error("{func}: {what} has {n} elements, expected {expected}")]
    WrongLength {
        /// FMI function name.
        func: &'static str,
        /// Which argument.
        what: &'static str,
        /// The length given.
        n: usize,
        /// The length required.
        expected: usize,
    },
    /// A continuous-state vector whose quaternion is zero.
    #[error("{func}: the quaternion states (state_q_w, state_q_x, state_q_y, state_q_z) are all zero; not applied")]
    ZeroQuaternion {
        /// FMI function name.
        func: &'static str,
    },
    /// The equations overflowed at the current state.
    #[error("{func}: {source} at t = {} s", Compact(*time))]
    Equations {
        /// FMI function name.
        func: &'static str,
        /// The FMU's time, s.
        time: f64,
        /// What the equations said.
        #[source]
        source: NonFiniteState,
    },
    /// fmi2SetFMUstate with a state saved by an instance of the other interface.
    #[error("{func}: the FMU state was saved in state {mode:?}, which belongs to the other interface; this instance was instantiated for {interface}")]
    StateOfOtherInterface {
        /// FMI function name.
        func: &'static str,
        /// The instance's interface.
        interface: Interface,
        /// The saved state's mode.
        mode: Mode,
    },
    /// A value reference that cannot be a known of a directional derivative.
    #[error("{func}: value reference {vr} ({name}) is not a known of a directional derivative: knowns are the inputs and the continuous states")]
    NotAKnown {
        /// FMI function name.
        func: &'static str,
        /// The value reference.
        vr: u32,
        /// Its name.
        name: &'static str,
    },
    /// A value reference that cannot be an unknown of a directional derivative.
    #[error("{func}: value reference {vr} ({name}) is not an unknown of a directional derivative: unknowns are the outputs, the state derivatives and the states")]
    NotAnUnknown {
        /// FMI function name.
        func: &'static str,
        /// The value reference.
        vr: u32,
        /// Its name.
        name: &'static str,
    },
}

impl FmuError {
    /// The `fmi2Status` this error is answered with: fmi2Discard for a step the
    /// plant could not take and for status kinds the FMU does not provide,
    /// fmi2Error for everything else. fmi2Fatal is never returned: a panic is
    /// confined to its instance.
    pub fn status(&self) -> Status {
        match self {
            FmuError::StepDiscarded { .. } | FmuError::StatusUnavailable { .. } => Status::Discard,
            _ => Status::Error,
        }
    }

    /// The log category the error is reported in, from its status.
    pub fn category(&self) -> Category {
        Category::of(self.status())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discard_only_for_failed_steps_and_missing_status_kinds() {
        let step = FmuError::StepDiscarded {
            t: 0.0,
            h: 0.01,
            time: 0.0,
            source: StepError::Overflow { time: 0.0, lean: 0.0 },
        };
        assert_eq!(step.status(), Status::Discard);
        assert_eq!(step.category(), Category::Discard);
        let kind = FmuError::StatusUnavailable { func: "fmi2GetStatus", kind: 9, why: "x" };
        assert_eq!(kind.status(), Status::Discard);
        let e = FmuError::NullPointer { func: "fmi2GetReal", what: "value" };
        assert_eq!(e.status(), Status::Error);
        assert_eq!(e.category(), Category::Error);
        assert_eq!(e.to_string(), "fmi2GetReal: value is a null pointer");
    }

    #[test]
    fn numbers_print_compactly() {
        // Guards a regression: 1e300 was printed as a 301-digit string.
        let e = FmuError::NonFinite { func: "fmi2SetReal", name: "tau_drive", value: f64::INFINITY };
        assert_eq!(e.to_string(), "fmi2SetReal: tau_drive = inf is not finite; not applied");
        let e = FmuError::CommunicationPoint { t: 1e300, time: 1e17 };
        assert_eq!(
            e.to_string(),
            "fmi2DoStep: currentCommunicationPoint = 1e300 s does not match the FMU's time 1e17 s"
        );
    }
}
