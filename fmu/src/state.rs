//! The FMU's state and the words around it: the FMI status ([`Status`]),
//! the interface an instance was created for ([`Interface`]), the states of
//! the FMI state machines ([`Mode`]), the log categories ([`Category`]) and
//! [`Core`], everything fmi2GetFMUstate saves. The error type, the instance
//! logic and the state bytes all build on this module, which uses none of
//! them.

use spherebot_plant::{InitialConditions, Inputs, Params, Plant, SolverSettings};

/// FMI status, the safe mirror of `fmi2Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// fmi2OK
    Ok = 0,
    /// fmi2Warning
    Warning = 1,
    /// fmi2Discard
    Discard = 2,
    /// fmi2Error
    Error = 3,
    /// fmi2Fatal
    Fatal = 4,
    /// fmi2Pending
    Pending = 5,
}

impl Status {
    const ALL: [Status; 6] =
        [Status::Ok, Status::Warning, Status::Discard, Status::Error, Status::Fatal, Status::Pending];

    /// From the C enum value.
    pub fn from_code(c: u32) -> Option<Status> {
        Status::ALL.into_iter().find(|s| *s as u32 == c)
    }
}

/// The interface an instance was created for (fmi2Instantiate's fmuType).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// Model Exchange: the master integrates the continuous states.
    ModelExchange,
    /// Co-Simulation: the FMU integrates (fmi2DoStep).
    CoSimulation,
}

impl std::fmt::Display for Interface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Interface::ModelExchange => "Model Exchange",
            Interface::CoSimulation => "Co-Simulation",
        })
    }
}

/// The instance states of the FMI 2.0 state machines (CS and ME; the
/// discriminant is the state's bit in [`crate::instance::Func::mask`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum Mode {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated = 1 << 0,
    /// Between Enter- and ExitInitializationMode.
    InitializationMode = 1 << 1,
    /// slaveInitialized, step complete.
    StepComplete = 1 << 2,
    /// DoStep returned Pending (never happens: no asynchronous steps).
    StepInProgress = 1 << 3,
    /// DoStep returned Discard.
    StepFailed = 1 << 4,
    /// CancelStep (never reached).
    StepCanceled = 1 << 5,
    /// After fmi2Terminate.
    Terminated = 1 << 6,
    /// After an fmi2Error from which only Reset/Free lead back (a panic).
    Error = 1 << 7,
    /// Model Exchange: Event Mode (after fmi2ExitInitializationMode or fmi2EnterEventMode).
    EventMode = 1 << 8,
    /// Model Exchange: Continuous-Time Mode (after fmi2EnterContinuousTimeMode).
    ContinuousTimeMode = 1 << 9,
}

impl Mode {
    const ALL: [Mode; 10] = [
        Mode::Instantiated,
        Mode::InitializationMode,
        Mode::StepComplete,
        Mode::StepInProgress,
        Mode::StepFailed,
        Mode::StepCanceled,
        Mode::Terminated,
        Mode::Error,
        Mode::EventMode,
        Mode::ContinuousTimeMode,
    ];

    /// From the code stored in a serialized state (the inverse of [`Mode::code`]).
    pub fn from_code(c: u8) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.code() == c)
    }

    /// The code stored in a serialized state (one byte: the CS states' bit,
    /// 3 for Event Mode and 5 for Continuous-Time Mode).
    pub fn code(self) -> u8 {
        match self {
            Mode::EventMode => 3,
            Mode::ContinuousTimeMode => 5,
            m => m as u16 as u8,
        }
    }
}

/// Each mode's bit, for the masks of legal states of the FMI 2 and FMI 3
/// state machines.
pub(crate) mod bits {
    use super::Mode;

    pub(crate) const INS: u16 = Mode::Instantiated as u16;
    pub(crate) const INIT: u16 = Mode::InitializationMode as u16;
    pub(crate) const DONE: u16 = Mode::StepComplete as u16;
    pub(crate) const PROG: u16 = Mode::StepInProgress as u16;
    pub(crate) const FAIL: u16 = Mode::StepFailed as u16;
    pub(crate) const CANC: u16 = Mode::StepCanceled as u16;
    pub(crate) const TERM: u16 = Mode::Terminated as u16;
    pub(crate) const ERR: u16 = Mode::Error as u16;
    pub(crate) const EVT: u16 = Mode::EventMode as u16;
    pub(crate) const CONT: u16 = Mode::ContinuousTimeMode as u16;
}

/// Log category of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// logStatusWarning
    Warning,
    /// logStatusDiscard
    Discard,
    /// logStatusError
    Error,
    /// logStatusFatal
    Fatal,
    /// logCalls (debug trace)
    Calls,
}

impl Category {
    /// The declared category name.
    pub fn name(self) -> &'static str {
        match self {
            Category::Warning => "logStatusWarning",
            Category::Discard => "logStatusDiscard",
            Category::Error => "logStatusError",
            Category::Fatal => "logStatusFatal",
            Category::Calls => "logCalls",
        }
    }
    /// Every category, in declaration order.
    pub(crate) const ALL: [Category; 5] =
        [Category::Warning, Category::Discard, Category::Error, Category::Fatal, Category::Calls];
    /// The category's bit in an instance's set of enabled categories.
    pub(crate) fn bit(self) -> u8 {
        1 << (self as u8)
    }

    /// The category a message accompanying `status` is logged in.
    pub fn of(status: Status) -> Category {
        match status {
            Status::Warning => Category::Warning,
            Status::Discard => Category::Discard,
            Status::Fatal => Category::Fatal,
            _ => Category::Error,
        }
    }

    /// Errors and fatal errors reach the logger whatever fmi2SetDebugLogging
    /// switched off, as other FMU SDKs do: a master must learn why a call failed.
    pub(crate) fn always(self) -> bool {
        matches!(self, Category::Error | Category::Fatal)
    }
}

/// Fixed experiment setup (fmi2SetupExperiment).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setup {
    /// A tolerance was given.
    pub tolerance: Option<f64>,
    /// Start time, s.
    pub start: f64,
    /// Stop time, if defined, s.
    pub stop: Option<f64>,
}

/// Everything that makes up the FMU's state (what fmi2GetFMUstate saves).
#[derive(Debug, Clone)]
pub struct Core {
    /// State-machine state.
    pub mode: Mode,
    /// Communication time, s.
    pub time: f64,
    /// Inputs as last set.
    pub inputs: Inputs,
    /// Physical parameters.
    pub params: Params,
    /// Initial conditions.
    pub initial: InitialConditions,
    /// Solver settings (as set, before the tolerance override).
    pub solver: SolverSettings,
    /// `rtol` was set explicitly (then fmi2SetupExperiment's tolerance does not replace it).
    pub rtol_set: bool,
    /// Experiment setup.
    pub setup: Setup,
    /// The plant, from fmi2EnterInitializationMode on.
    pub plant: Option<Plant>,
    /// Status of the last fmi2DoStep.
    pub last_step: Status,
    /// fmi2Terminated. Always false since the state became singularity-free
    /// (no step error is terminal); kept in the FMU state's layout.
    pub terminated: bool,
}

impl Default for Core {
    fn default() -> Self {
        Core {
            mode: Mode::Instantiated,
            time: 0.0,
            inputs: Inputs::default(),
            params: Params::default(),
            initial: InitialConditions::default(),
            solver: SolverSettings::default(),
            rtol_set: false,
            setup: Setup::default(),
            plant: None,
            last_step: Status::Ok,
            terminated: false,
        }
    }
}

impl Core {
    /// Solver settings in effect: the tolerance of fmi2SetupExperiment replaces rtol unless rtol was set.
    pub fn effective_solver(&self) -> SolverSettings {
        let mut s = self.solver;
        if let (Some(t), false) = (self.setup.tolerance, self.rtol_set) {
            s.rtol = t;
        }
        s
    }
}
