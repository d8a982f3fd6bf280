//! The FMI 2.0 Co-Simulation state machine and instance logic, in safe Rust.
//! Every failure is an [`FmuError`], logged here and answered with its
//! [`FmuError::status`]. Log messages are queued; the `ffi` module hands them
//! to the master's logger after each call.

use std::mem::MaybeUninit;

use spherebot_plant::{Compact, InitialConditions, Inputs, Integrator, Outputs, Params, Plant, SolverSettings};

use crate::error::FmuError;
use crate::vars::{self, Target, Var};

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
    /// From the C enum value.
    pub fn from_code(c: u32) -> Option<Status> {
        Some(match c {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            _ => return None,
        })
    }
}

/// The instance states of the FMI 2.0 CS state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated = 1,
    /// Between Enter- and ExitInitializationMode.
    InitializationMode = 2,
    /// slaveInitialized, step complete.
    StepComplete = 4,
    /// DoStep returned Pending (never happens: no asynchronous steps).
    StepInProgress = 8,
    /// DoStep returned Discard.
    StepFailed = 16,
    /// CancelStep (never reached).
    StepCanceled = 32,
    /// After fmi2Terminate.
    Terminated = 64,
    /// After an fmi2Error from which only Reset/Free lead back (a panic).
    Error = 128,
}

impl Mode {
    /// From the code stored in a serialized state.
    pub fn from_code(c: u8) -> Option<Mode> {
        Some(match c {
            1 => Mode::Instantiated,
            2 => Mode::InitializationMode,
            4 => Mode::StepComplete,
            8 => Mode::StepInProgress,
            16 => Mode::StepFailed,
            32 => Mode::StepCanceled,
            64 => Mode::Terminated,
            128 => Mode::Error,
            _ => return None,
        })
    }
}

const INS: u16 = Mode::Instantiated as u16;
const INIT: u16 = Mode::InitializationMode as u16;
const DONE: u16 = Mode::StepComplete as u16;
const PROG: u16 = Mode::StepInProgress as u16;
const FAIL: u16 = Mode::StepFailed as u16;
const CANC: u16 = Mode::StepCanceled as u16;
const TERM: u16 = Mode::Terminated as u16;
const ERR: u16 = Mode::Error as u16;
const ANY: u16 = INS | INIT | DONE | PROG | FAIL | CANC | TERM | ERR;

/// Every FMI function that takes an instance, with its mask of legal states
/// (FMI 2.0.5 table, see FMI2.md §1.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Func {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetValues,
    SetValues,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
}

impl Func {
    /// States in which the call is legal.
    pub const fn mask(self) -> u16 {
        match self {
            Func::SetDebugLogging => ANY,
            Func::FreeInstance => ANY & !PROG,
            Func::SetupExperiment | Func::EnterInitializationMode => INS,
            Func::ExitInitializationMode => INIT,
            Func::Terminate => DONE | FAIL,
            Func::Reset => ANY & !PROG,
            Func::GetValues => INIT | DONE | FAIL | CANC | TERM | ERR,
            // Per variable: see `check_set`. Inputs in Instantiated are a leniency.
            Func::SetValues => INS | INIT | DONE,
            Func::GetFMUstate => INS | INIT | DONE | FAIL | CANC | TERM | ERR,
            Func::SetFMUstate
            | Func::FreeFMUstate
            | Func::SerializedFMUstateSize
            | Func::SerializeFMUstate
            | Func::DeSerializeFMUstate => ANY & !PROG,
            Func::GetDirectionalDerivative => INIT | DONE | FAIL | CANC | TERM | ERR,
            Func::SetRealInputDerivatives => INS | INIT | DONE,
            Func::GetRealOutputDerivatives => DONE | FAIL | CANC | TERM | ERR,
            Func::DoStep => DONE,
            Func::CancelStep => PROG,
            Func::GetStatus => DONE | PROG | FAIL | TERM,
        }
    }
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
    const ALL: [Category; 5] =
        [Category::Warning, Category::Discard, Category::Error, Category::Fatal, Category::Calls];
    fn bit(self) -> u8 {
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
    fn always(self) -> bool {
        matches!(self, Category::Error | Category::Fatal)
    }
}

/// A message waiting for the logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    /// Status it accompanies.
    pub status: Status,
    /// Category.
    pub category: Category,
    /// Text (`#` already escaped as `##`).
    pub text: String,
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

/// The result of a call's body: the status of success, or the error.
type Outcome = Result<Status, FmuError>;

/// One FMU instance (everything but the C callbacks).
#[derive(Debug)]
pub struct Instance {
    /// The instance name given to fmi2Instantiate.
    pub name: String,
    /// Resource location URI given to fmi2Instantiate (unused: the FMU ships no resources).
    pub resource_location: Option<String>,
    /// The variable table.
    table: Vec<Var>,
    /// The FMU state.
    pub core: Core,
    /// Outputs computed since the last change, cached.
    outputs: Option<Outputs>,
    /// Enabled log categories (bit set).
    enabled: u8,
    /// Messages for the logger.
    pending: Vec<LogMessage>,
    /// A panic happened: only Reset and FreeInstance are accepted until then.
    pub poisoned: bool,
}

/// Escape `#` as `##` (the FMI logger syntax reserves `#`).
pub fn escape_hash(s: &str) -> String {
    s.replace('#', "##")
}

/// Relative tolerance for comparing communication points.
const TIME_RTOL: f64 = 1e-9;

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= TIME_RTOL * scale.max(a.abs()).max(b.abs()).max(f64::MIN_POSITIVE)
}

impl Instance {
    /// fmi2Instantiate: check the GUID and the interface type.
    pub fn new(
        name: &str,
        guid: &str,
        cosim: bool,
        resource_location: Option<&str>,
        logging_on: bool,
    ) -> Result<Instance, FmuError> {
        if name.is_empty() {
            return Err(FmuError::EmptyName);
        }
        let expected = vars::guid();
        if guid != expected {
            return Err(FmuError::GuidMismatch { got: guid.to_string(), expected });
        }
        if !cosim {
            return Err(FmuError::NotCoSimulation);
        }
        let mut enabled = 0;
        for c in [Category::Warning, Category::Discard, Category::Error, Category::Fatal] {
            enabled |= c.bit();
        }
        if logging_on {
            enabled |= Category::Calls.bit();
        }
        let mut inst = Instance {
            name: name.to_string(),
            resource_location: resource_location.map(str::to_string),
            table: vars::variables(),
            core: Core::default(),
            outputs: None,
            enabled,
            pending: Vec::new(),
            poisoned: false,
        };
        inst.trace(format!("fmi2Instantiate: instance {name:?} created"));
        Ok(inst)
    }

    /// Queue a message if its category is enabled (errors and fatal errors always are).
    pub fn log(&mut self, status: Status, category: Category, text: impl AsRef<str>) {
        if category.always() || self.enabled & category.bit() != 0 {
            self.pending.push(LogMessage { status, category, text: escape_hash(text.as_ref()) });
        }
    }

    fn trace(&mut self, text: impl AsRef<str>) {
        self.log(Status::Ok, Category::Calls, text);
    }

    /// Log an error in its category and return its status.
    pub fn report(&mut self, e: FmuError) -> Status {
        let status = e.status();
        self.log(status, e.category(), e.to_string());
        status
    }

    /// Messages queued since the last call.
    pub fn take_messages(&mut self) -> Vec<LogMessage> {
        std::mem::take(&mut self.pending)
    }

    /// A panic was caught in `func`: poison the instance and log why.
    pub fn poison(&mut self, func: &'static str, text: String) -> Status {
        self.poisoned = true;
        self.core.mode = Mode::Error;
        self.report(FmuError::Panic { func, text })
    }

    /// Log an error (e.g. a null pointer argument) and return its status.
    pub fn fail(&mut self, e: FmuError) -> Status {
        self.report(e)
    }

    /// Check that `f` is legal now; on failure the error is logged and returned.
    pub fn guard(&mut self, f: Func, fname: &'static str) -> Result<(), Status> {
        self.check(f, fname).map_err(|e| self.report(e))
    }

    /// Check that `f` (named `fname`) is legal now.
    pub fn check(&mut self, f: Func, fname: &'static str) -> Result<(), FmuError> {
        self.trace(fname);
        if self.poisoned && !matches!(f, Func::Reset | Func::FreeInstance | Func::SetDebugLogging) {
            return Err(FmuError::Poisoned { func: fname });
        }
        if f.mask() & (self.core.mode as u16) == 0 {
            return Err(FmuError::IllegalCall { func: fname, mode: self.core.mode });
        }
        Ok(())
    }

    /// Run `body` after the state check; log and return its failure.
    pub fn call(&mut self, f: Func, fname: &'static str, body: impl FnOnce(&mut Self) -> Outcome) -> Status {
        match self.check(f, fname).and_then(|()| body(self)) {
            Ok(s) => s,
            Err(e) => self.report(e),
        }
    }

    /// fmi2SetDebugLogging. Switching off logStatusError or logStatusFatal
    /// (or everything) leaves errors on: they are always logged.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        self.call(Func::SetDebugLogging, "fmi2SetDebugLogging", |s| {
            let all = Category::ALL.iter().map(|c| c.bit()).fold(0, |a, b| a | b);
            let mut bits = 0u8;
            if categories.is_empty() {
                bits = all;
            }
            for name in categories {
                if name == "logAll" {
                    bits |= all;
                } else if let Some(c) = Category::ALL.iter().find(|c| c.name() == name) {
                    bits |= c.bit();
                } else {
                    return Err(FmuError::UnknownCategory { name: name.clone() });
                }
            }
            if on {
                s.enabled |= bits;
            } else {
                s.enabled &= !bits;
            }
            Ok(Status::Ok)
        })
    }

    /// fmi2SetupExperiment.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        const F: &str = "fmi2SetupExperiment";
        self.call(Func::SetupExperiment, F, |s| {
            let bad = |name, value, bound: String| FmuError::BadArgument { func: F, name, value, bound };
            if let Some(t) = tolerance {
                if !(t.is_finite() && t > 0.0) {
                    return Err(bad("tolerance", t, "must be finite and > 0".into()));
                }
            }
            if !start.is_finite() {
                return Err(bad("startTime", start, "must be finite".into()));
            }
            if let Some(e) = stop {
                if !(e.is_finite() && e >= start) {
                    return Err(bad("stopTime", e, format!("must be finite and >= startTime {}", Compact(start))));
                }
            }
            s.core.setup = Setup { tolerance, start, stop };
            s.core.time = start;
            Ok(Status::Ok)
        })
    }

    fn build_plant(&mut self, func: &'static str) -> Result<(), FmuError> {
        let mut plant = Plant::new(self.core.params, self.core.initial, self.core.effective_solver())
            .map_err(|source| FmuError::Build { func, source })?;
        plant.set_inputs(self.core.inputs).map_err(|source| FmuError::Input { func, source })?;
        self.core.plant = Some(plant);
        self.outputs = None;
        Ok(())
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> Status {
        const F: &str = "fmi2EnterInitializationMode";
        self.call(Func::EnterInitializationMode, F, |s| {
            s.build_plant(F)?;
            s.core.mode = Mode::InitializationMode;
            s.core.time = s.core.setup.start;
            Ok(Status::Ok)
        })
    }

    /// fmi2ExitInitializationMode.
    pub fn exit_initialization_mode(&mut self) -> Status {
        const F: &str = "fmi2ExitInitializationMode";
        self.call(Func::ExitInitializationMode, F, |s| {
            if s.core.plant.is_none() {
                s.build_plant(F)?;
            }
            s.core.mode = Mode::StepComplete;
            Ok(Status::Ok)
        })
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> Status {
        self.call(Func::Terminate, "fmi2Terminate", |s| {
            s.core.mode = Mode::Terminated;
            Ok(Status::Ok)
        })
    }

    /// fmi2Reset: back to Instantiated with the start values.
    pub fn reset(&mut self) -> Status {
        self.call(Func::Reset, "fmi2Reset", |s| {
            s.core = Core::default();
            s.outputs = None;
            s.poisoned = false;
            Ok(Status::Ok)
        })
    }

    fn var(&self, vr: u32, func: &'static str) -> Result<Var, FmuError> {
        vars::lookup(&self.table, vr).copied().ok_or(FmuError::UnknownVr { func, vr })
    }

    fn current_outputs(&mut self, func: &'static str) -> Result<Outputs, FmuError> {
        if let Some(o) = self.outputs {
            return Ok(o);
        }
        if self.core.plant.is_none() {
            self.build_plant(func)?;
        }
        let o = self.core.plant.as_ref().map(Plant::outputs).unwrap_or_default();
        self.outputs = Some(o);
        Ok(o)
    }

    fn real_value(&mut self, v: &Var, func: &'static str) -> Result<f64, FmuError> {
        Ok(match v.target {
            Target::Input(k) => (Inputs::FIELDS[k].get)(&self.core.inputs),
            Target::Output(k) => self.current_outputs(func)?.to_array()[k],
            Target::Param(k) => (Params::FIELDS[k].get)(&self.core.params),
            Target::Initial(k) => (InitialConditions::FIELDS[k].get)(&self.core.initial),
            Target::Rtol => self.core.effective_solver().rtol,
            Target::Atol => self.core.solver.atol,
            Target::MaxStep => self.core.solver.max_step,
            Target::Integrator => {
                return Err(FmuError::WrongType { func, vr: v.vr, name: v.name, actual: "an Integer" })
            }
        })
    }

    /// fmi2GetReal. `out` may be uninitialised memory of the master's: it is
    /// only written, element by element.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [MaybeUninit<f64>]) -> Status {
        const F: &str = "fmi2GetReal";
        self.call(Func::GetValues, F, |s| {
            for (vr, o) in vrs.iter().zip(out.iter_mut()) {
                let v = s.var(*vr, F)?;
                if v.is_integer() {
                    return Err(FmuError::WrongType { func: F, vr: *vr, name: v.name, actual: "an Integer" });
                }
                o.write(s.real_value(&v, F)?);
            }
            Ok(Status::Ok)
        })
    }

    /// fmi2GetInteger. `out` may be uninitialised memory of the master's.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [MaybeUninit<i32>]) -> Status {
        const F: &str = "fmi2GetInteger";
        self.call(Func::GetValues, F, |s| {
            for (vr, o) in vrs.iter().zip(out.iter_mut()) {
                let v = s.var(*vr, F)?;
                if v.target != Target::Integrator {
                    return Err(FmuError::WrongType { func: F, vr: *vr, name: v.name, actual: "a Real" });
                }
                o.write(s.core.solver.integrator.code());
            }
            Ok(Status::Ok)
        })
    }

    /// fmi2GetBoolean / fmi2GetString: the FMU has no such variables.
    pub fn get_none(&mut self, vrs: &[u32], fname: &'static str) -> Status {
        self.call(Func::GetValues, fname, |_| match vrs.first() {
            None => Ok(Status::Ok),
            Some(vr) => Err(FmuError::NoVariablesOfType { func: fname, vr: *vr }),
        })
    }

    /// fmi2SetBoolean / fmi2SetString: the FMU has no such variables.
    pub fn set_none(&mut self, vrs: &[u32], fname: &'static str) -> Status {
        self.call(Func::SetValues, fname, |_| match vrs.first() {
            None => Ok(Status::Ok),
            Some(vr) => Err(FmuError::NoVariablesOfType { func: fname, vr: *vr }),
        })
    }

    /// May `v` be set in the current state? (FMI2.md §1.2 conditions 1, 3, 6, plus inputs in Instantiated.)
    fn check_set(&self, v: &Var, func: &'static str) -> Result<(), FmuError> {
        use vars::Causality::*;
        let ok = match (self.core.mode, v.causality) {
            (_, Output) => false,
            (Mode::Instantiated | Mode::InitializationMode, _) => true,
            (Mode::StepComplete, Input) => true,
            _ => false,
        };
        if ok {
            Ok(())
        } else {
            let why = match v.causality {
                Output => "it is an output".to_string(),
                Parameter => format!("it is a fixed parameter and cannot be changed in state {:?}", self.core.mode),
                Input => format!("inputs cannot be set in state {:?}", self.core.mode),
            };
            Err(FmuError::NotSettable { func, name: v.name, vr: v.vr, why })
        }
    }

    /// fmi2SetReal. Values are checked first; on any error nothing is applied.
    pub fn set_real(&mut self, vrs: &[u32], vals: &[f64]) -> Status {
        const F: &str = "fmi2SetReal";
        self.call(Func::SetValues, F, |s| {
            let mut found = Vec::with_capacity(vrs.len());
            for (vr, val) in vrs.iter().zip(vals) {
                let v = s.var(*vr, F)?;
                if v.is_integer() {
                    return Err(FmuError::WrongType { func: F, vr: *vr, name: v.name, actual: "an Integer" });
                }
                s.check_set(&v, F)?;
                if !val.is_finite() {
                    return Err(FmuError::NonFinite { func: F, name: v.name, value: *val });
                }
                found.push((v, *val));
            }
            let mut plant_dirty = false;
            for (v, val) in found {
                match v.target {
                    Target::Input(k) => {
                        (Inputs::FIELDS[k].set)(&mut s.core.inputs, val);
                        if let Some(p) = s.core.plant.as_mut() {
                            p.set_inputs(s.core.inputs).map_err(|source| FmuError::Input { func: F, source })?;
                        }
                        s.outputs = None;
                    }
                    Target::Param(k) => {
                        (Params::FIELDS[k].set)(&mut s.core.params, val);
                        plant_dirty = true;
                    }
                    Target::Initial(k) => {
                        (InitialConditions::FIELDS[k].set)(&mut s.core.initial, val);
                        plant_dirty = true;
                    }
                    Target::Rtol => {
                        s.core.solver.rtol = val;
                        s.core.rtol_set = true;
                        plant_dirty = true;
                    }
                    Target::Atol => {
                        s.core.solver.atol = val;
                        plant_dirty = true;
                    }
                    Target::MaxStep => {
                        s.core.solver.max_step = val;
                        plant_dirty = true;
                    }
                    Target::Output(_) | Target::Integrator => unreachable!("checked above"),
                }
            }
            if plant_dirty {
                s.invalidate_plant();
            }
            Ok(Status::Ok)
        })
    }

    /// A parameter changed: the plant is rebuilt when next needed (validation errors show then).
    fn invalidate_plant(&mut self) {
        self.core.plant = None;
        self.outputs = None;
    }

    /// fmi2SetInteger.
    pub fn set_integer(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        const F: &str = "fmi2SetInteger";
        self.call(Func::SetValues, F, |s| {
            let mut found = Vec::new();
            for (vr, val) in vrs.iter().zip(vals) {
                let v = s.var(*vr, F)?;
                if v.target != Target::Integrator {
                    return Err(FmuError::WrongType { func: F, vr: *vr, name: v.name, actual: "a Real" });
                }
                s.check_set(&v, F)?;
                let i = Integrator::from_code(*val).ok_or(FmuError::BadIntegrator { func: F, value: *val })?;
                found.push(i);
            }
            if let Some(i) = found.last() {
                s.core.solver.integrator = *i;
                s.invalidate_plant();
            }
            Ok(Status::Ok)
        })
    }

    /// fmi2DoStep.
    pub fn do_step(&mut self, t: f64, h: f64, _no_set_prior: bool) -> Status {
        const F: &str = "fmi2DoStep";
        self.call(Func::DoStep, F, |s| {
            if !(h.is_finite() && h > 0.0) {
                return Err(FmuError::BadStepSize { h });
            }
            let time = s.core.time;
            if !t.is_finite() || !close(t, time, h) {
                return Err(FmuError::CommunicationPoint { t, time });
            }
            let end = time + h;
            // A step that does not move the time would be accepted again and again at
            // the same communication point (issue 7: startTime 1e17, h = 1).
            if end <= time {
                return Err(FmuError::NoProgress { h, time });
            }
            if let Some(stop) = s.core.setup.stop {
                if end > stop && !close(end, stop, h) {
                    return Err(FmuError::PastStopTime { end, stop });
                }
            }
            if s.core.plant.is_none() {
                s.build_plant(F)?;
            }
            let inputs = s.core.inputs;
            let plant = s.core.plant.as_mut().expect("built above");
            let result = plant.step(h, inputs);
            s.outputs = None;
            match result {
                Ok(rep) => {
                    s.core.time += h;
                    s.core.mode = Mode::StepComplete;
                    match rep.contact {
                        None => {
                            s.core.last_step = Status::Ok;
                            Ok(Status::Ok)
                        }
                        Some(c) => {
                            s.core.last_step = Status::Warning;
                            s.log(
                                Status::Warning,
                                Category::Warning,
                                format!("fmi2DoStep from t = {} s: {c}", Compact(t)),
                            );
                            Ok(Status::Warning)
                        }
                    }
                }
                Err(source) => {
                    let e = FmuError::StepDiscarded { t, h, time: s.core.time, source };
                    s.core.mode = Mode::StepFailed;
                    s.core.last_step = e.status();
                    Err(e)
                }
            }
        })
    }

    /// fmi2CancelStep: there are no asynchronous steps.
    pub fn cancel_step(&mut self) -> Status {
        self.call(Func::CancelStep, "fmi2CancelStep", |_| Err(FmuError::NoAsynchronousStep))
    }

    /// Run a status query: `Ok(value)` or the status of its failure.
    fn query<T>(
        &mut self,
        fname: &'static str,
        body: impl FnOnce(&mut Self) -> Result<T, FmuError>,
    ) -> Result<T, Status> {
        let mut out = None;
        let st = self.call(Func::GetStatus, fname, |s| {
            out = Some(body(s)?);
            Ok(Status::Ok)
        });
        match out {
            Some(v) if st == Status::Ok => Ok(v),
            _ => Err(st),
        }
    }

    /// fmi2GetStatus.
    pub fn get_status(&mut self, kind: u32) -> Result<Status, Status> {
        const F: &str = "fmi2GetStatus";
        self.query(F, |s| match kind {
            0 => Ok(s.core.last_step),
            _ => Err(FmuError::StatusUnavailable { func: F, kind, why: "no asynchronous steps" }),
        })
    }

    /// fmi2GetRealStatus.
    pub fn get_real_status(&mut self, kind: u32) -> Result<f64, Status> {
        const F: &str = "fmi2GetRealStatus";
        self.query(F, |s| match kind {
            2 => Ok(s.core.time),
            _ => Err(FmuError::StatusUnavailable { func: F, kind, why: "only fmi2LastSuccessfulTime" }),
        })
    }

    /// fmi2GetBooleanStatus.
    pub fn get_boolean_status(&mut self, kind: u32) -> Result<bool, Status> {
        const F: &str = "fmi2GetBooleanStatus";
        self.query(F, |s| match kind {
            3 => Ok(s.core.terminated),
            _ => Err(FmuError::StatusUnavailable { func: F, kind, why: "only fmi2Terminated" }),
        })
    }

    /// fmi2GetIntegerStatus / fmi2GetStringStatus: nothing to report.
    pub fn status_unavailable(&mut self, fname: &'static str, kind: u32) -> Status {
        self.call(Func::GetStatus, fname, |_| {
            Err(FmuError::StatusUnavailable { func: fname, kind, why: "none of this type from this FMU" })
        })
    }

    /// A function whose capability is false.
    pub fn unsupported(&mut self, f: Func, fname: &'static str, why: &'static str) -> Status {
        self.call(f, fname, |_| Err(FmuError::Unsupported { func: fname, why }))
    }

    /// fmi2GetFMUstate: a copy of the state.
    pub fn get_state(&mut self) -> Result<Core, Status> {
        let st = self.call(Func::GetFMUstate, "fmi2GetFMUstate", |_| Ok(Status::Ok));
        if st == Status::Ok {
            Ok(self.core.clone())
        } else {
            Err(st)
        }
    }

    /// fmi2SetFMUstate.
    pub fn set_state(&mut self, core: &Core) -> Status {
        self.call(Func::SetFMUstate, "fmi2SetFMUstate", |s| {
            s.core = core.clone();
            s.outputs = None;
            Ok(Status::Ok)
        })
    }
}
