//! The FMI state machine and instance logic, in safe Rust: one model
//! interface for Co-Simulation and Model Exchange. Every failure is an
//! [`FmuError`], logged here and answered with its [`FmuError::status`]. Log
//! messages are queued; the `ffi` module hands them to the master's logger
//! after each call.
//!
//! **Interface.** [`Instance::new`] fixes the [`Interface`] (fmi2Instantiate's
//! fmuType). Functions of the other interface are refused
//! ([`FmuError::WrongInterface`]); the common functions follow one table of
//! legal states ([`Func::mask`]) whose CS states (stepComplete, …) and ME
//! states (eventMode, continuousTimeMode) are disjoint.
//!
//! **Model Exchange.** The continuous states are the plant's 13
//! singularity-free states (`spherebot_plant::names::STATES`), their
//! derivatives [`Plant::state_derivative`], the function the plant's own
//! integrators call. There are no event indicators: the equations are smooth
//! everywhere (the state has no singularity), the inputs change only when
//! the master sets them, and the contact-validity check is a warning, not a
//! switch of the equations.
//!
//! **Quaternion norm: a step event.** The derivatives are exactly the
//! plant's: nothing pulls the norm back, because nothing needs to: the
//! equations depend on q/|q| only (the rotation is the homogeneous formula)
//! and q̇ = ½(0, ω)⊗q is linear in q, so a scaled quaternion is an exact
//! solution and a drifted norm changes no output. Only the integrator's own
//! error moves the norm. When it has moved by more than [`NORM_EVENT`],
//! fmi2CompletedIntegratorStep asks for Event Mode and fmi2NewDiscreteStates
//! renormalises and reports valuesOfContinuousStatesChanged, so the norm
//! stays bounded over any run without touching the equations (the plant
//! renormalises after each accepted step for the same reason). A
//! norm-restoring term in the derivatives would change the equations the
//! FMU shares with the library and their Jacobian.
//!
//! **Discrete states.** The Euler outputs' branch and windings
//! ([`spherebot_plant::chartfree::EulerTracker`]) advance at each fmi2CompletedIntegratorStep (and at
//! fmi2NewDiscreteStates), over the master's step from the last completed
//! one, by the tracker's own step rule on the normalised linear
//! interpolation of the quaternion between the two points. Between completed
//! steps the Euler outputs follow the state on that branch
//! ([`spherebot_plant::chartfree::EulerTracker::follow`]).

use std::mem::MaybeUninit;

use spherebot_plant::chartfree::model::{QState, IQ};
use spherebot_plant::chartfree::N_QSTATES;
use spherebot_plant::continuous::{Known, Unknown, Unknowns, N_DIRECTIONS};
use spherebot_plant::names::STATES;
use spherebot_plant::{Compact, InitialConditions, Inputs, Integrator, Outputs, Params, Plant};

use crate::error::FmuError;
use crate::state::bits::{CANC, CONT, DONE, ERR, EVT, FAIL, INIT, INS, PROG, TERM};
pub use crate::state::{Category, Core, Interface, Mode, Setup, Status};
use crate::vars::{self, Target, Var};

const ANY: u16 = INS | INIT | DONE | PROG | FAIL | CANC | TERM | ERR | EVT | CONT;

/// Every FMI function that takes an instance, with its mask of legal states
/// (the FMI 2.0.5 state tables, sections 4.2.4 (CS) and 3.2.3 (ME) of the standard).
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
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
}

impl Func {
    /// States in which the call is legal: the FMI 2.0.5 CS table (section
    /// 4.2.4) and ME table (section 3.2.3) in one, since their states are
    /// disjoint (an instance of one interface never reaches the other's).
    pub const fn mask(self) -> u16 {
        match self {
            Func::SetDebugLogging => ANY,
            Func::FreeInstance => ANY & !PROG,
            Func::SetupExperiment | Func::EnterInitializationMode => INS,
            Func::ExitInitializationMode => INIT,
            Func::Terminate => DONE | FAIL | EVT | CONT,
            Func::Reset => ANY & !PROG,
            Func::GetValues => INIT | DONE | FAIL | CANC | TERM | ERR | EVT | CONT,
            // Per variable: see `check_set`. Inputs in Instantiated are a leniency.
            Func::SetValues => INS | INIT | DONE | EVT | CONT,
            Func::GetFMUstate => INS | INIT | DONE | FAIL | CANC | TERM | ERR | EVT | CONT,
            Func::SetFMUstate
            | Func::FreeFMUstate
            | Func::SerializedFMUstateSize
            | Func::SerializeFMUstate
            | Func::DeSerializeFMUstate => ANY & !PROG,
            Func::GetDirectionalDerivative => INIT | DONE | FAIL | CANC | TERM | ERR | EVT | CONT,
            Func::SetRealInputDerivatives => INS | INIT | DONE,
            Func::GetRealOutputDerivatives => DONE | FAIL | CANC | TERM | ERR,
            Func::DoStep => DONE,
            Func::CancelStep => PROG,
            Func::GetStatus => DONE | PROG | FAIL | TERM,
            Func::EnterEventMode => EVT | CONT,
            Func::NewDiscreteStates | Func::EnterContinuousTimeMode => EVT,
            Func::CompletedIntegratorStep | Func::SetContinuousStates => CONT,
            Func::SetTime => EVT | CONT,
            Func::GetDerivatives => EVT | CONT | TERM | ERR,
            Func::GetEventIndicators | Func::GetContinuousStates => INIT | EVT | CONT | TERM | ERR,
            Func::GetNominalsOfContinuousStates => INS | EVT | CONT | TERM | ERR,
        }
    }

    /// The interface the function belongs to, or `None` for the common functions.
    pub const fn interface(self) -> Option<Interface> {
        match self {
            Func::SetRealInputDerivatives
            | Func::GetRealOutputDerivatives
            | Func::DoStep
            | Func::CancelStep
            | Func::GetStatus => Some(Interface::CoSimulation),
            Func::EnterEventMode
            | Func::NewDiscreteStates
            | Func::EnterContinuousTimeMode
            | Func::CompletedIntegratorStep
            | Func::SetTime
            | Func::SetContinuousStates
            | Func::GetDerivatives
            | Func::GetEventIndicators
            | Func::GetContinuousStates
            | Func::GetNominalsOfContinuousStates => Some(Interface::ModelExchange),
            _ => None,
        }
    }
}

/// |‖q‖ − 1| above which fmi2CompletedIntegratorStep asks for Event Mode,
/// where fmi2NewDiscreteStates renormalises the quaternion (module docs).
pub const NORM_EVENT: f64 = 1e-6;

/// Number of continuous states (the singularity-free state).
pub const N_STATES: usize = N_QSTATES;

/// Number of event indicators (none: module docs).
pub const N_EVENT_INDICATORS: usize = 0;

/// What fmi2NewDiscreteStates reports (fmi2EventInfo's fields).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EventInfo {
    /// Another event iteration is needed (never: one iteration settles everything).
    pub new_discrete_states_needed: bool,
    /// The model asks to stop (never).
    pub terminate_simulation: bool,
    /// The nominals changed (never: they are constant).
    pub nominals_of_continuous_states_changed: bool,
    /// The continuous states changed: the quaternion was renormalised.
    pub values_of_continuous_states_changed: bool,
    /// A time event is scheduled (never).
    pub next_event_time_defined: bool,
    /// Its time (0: none).
    pub next_event_time: f64,
}

/// What fmi2CompletedIntegratorStep reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepEvent {
    /// The master must enter Event Mode now (the quaternion's norm drifted by more than [`NORM_EVENT`]).
    pub enter_event_mode: bool,
    /// The model asks to stop (never).
    pub terminate_simulation: bool,
}

/// Generates the public derivative products over their bodies on a
/// [`Product`]: the same arguments for both.
macro_rules! products {
    ($($(#[doc = $doc:literal])* $name:ident => $body:ident;)*) => {$(
        $(#[doc = $doc])*
        pub fn $name(
            &mut self,
            fname: &'static str,
            unknowns: &[u32],
            knowns: &[u32],
            seed: &[f64],
            out: &mut [MaybeUninit<f64>],
        ) -> Status {
            self.$body(fname, Product { unknowns, knowns, seed, out })
        }
    )*};
}

/// The arrays of a derivative product (directional or adjoint): the unknowns'
/// and knowns' value references, the seed and the places of the result.
#[derive(Debug)]
pub(crate) struct Product<'a> {
    /// Value references of the unknowns.
    pub(crate) unknowns: &'a [u32],
    /// Value references of the knowns.
    pub(crate) knowns: &'a [u32],
    /// The seed: one value per known (directional) or per unknown (adjoint).
    pub(crate) seed: &'a [f64],
    /// The result, only written: one place per unknown (directional) or per known (adjoint).
    pub(crate) out: &'a mut [MaybeUninit<f64>],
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
    /// Index into `table` of each value reference ([`NO_VAR`] for none):
    /// the value references are small (below 1000), so the look-up is one load.
    by_vr: Box<[u16]>,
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
    /// The interface chosen at instantiation.
    pub interface: Interface,
    /// ME: a contact-validity warning was logged and the contact has not been valid since
    /// (one warning per episode, not one per integrator step).
    contact_warned: bool,
    /// The value references of the last directional or adjoint derivative,
    /// resolved: a master asks for the same sets call after call.
    derivative_refs: Option<DerivativeRefs>,
}

/// No variable has this value reference (in `Instance::by_vr`).
const NO_VAR: u16 = u16::MAX;

/// The resolved unknowns of a derivative call, with the value references
/// they were resolved from.
#[derive(Debug)]
struct DerivativeRefs {
    unknowns: Vec<u32>,
    us: Unknowns,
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
    /// fmi2Instantiate: check the GUID; the interface is fixed for the instance's life.
    pub fn new(
        name: &str,
        guid: &str,
        interface: Interface,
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
        let mut enabled = 0;
        for c in [Category::Warning, Category::Discard, Category::Error, Category::Fatal] {
            enabled |= c.bit();
        }
        if logging_on {
            enabled |= Category::Calls.bit();
        }
        let table = vars::variables();
        let top = table.iter().map(|v| v.vr as usize).max().unwrap_or(0);
        let mut by_vr = vec![NO_VAR; top + 1].into_boxed_slice();
        for (i, v) in table.iter().enumerate() {
            by_vr[v.vr as usize] = u16::try_from(i).expect("fewer than 65535 variables");
        }
        let mut inst = Instance {
            name: name.to_string(),
            resource_location: resource_location.map(str::to_string),
            table,
            by_vr,
            core: Core::default(),
            outputs: None,
            enabled,
            pending: Vec::new(),
            poisoned: false,
            interface,
            contact_warned: false,
            derivative_refs: None,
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

    /// Are messages queued?
    pub fn has_messages(&self) -> bool {
        !self.pending.is_empty()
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
        if let Some(other) = f.interface() {
            if other != self.interface {
                return Err(FmuError::WrongInterface { func: fname, interface: self.interface, other });
            }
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
            s.core.mode = match s.interface {
                Interface::CoSimulation => Mode::StepComplete,
                Interface::ModelExchange => Mode::EventMode,
            };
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
            s.contact_warned = false;
            Ok(Status::Ok)
        })
    }

    /// The variable of value reference `vr`: one indexed load.
    fn var_ref(&self, vr: u32, func: &'static str) -> Result<&Var, FmuError> {
        match self.by_vr.get(vr as usize) {
            Some(&k) if k != NO_VAR => Ok(&self.table[k as usize]),
            _ => Err(FmuError::UnknownVr { func, vr }),
        }
    }

    fn var(&self, vr: u32, func: &'static str) -> Result<Var, FmuError> {
        self.var_ref(vr, func).copied()
    }

    fn current_outputs(&mut self, func: &'static str) -> Result<Outputs, FmuError> {
        if let Some(o) = self.outputs {
            return Ok(o);
        }
        if self.core.plant.is_none() {
            self.build_plant(func)?;
        }
        let o = match self.interface {
            Interface::CoSimulation => self.core.plant.as_ref().map(Plant::outputs),
            Interface::ModelExchange => self.core.plant.as_ref().map(Plant::outputs_following),
        }
        .unwrap_or_default();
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
            Target::State(k) => self.plant_mut(func)?.quat_state()[k],
            Target::Derivative(k) => self.state_derivative(func)?[k],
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

    /// The independent variable's current value (FMI 3 reads it with
    /// fmi3GetFloat64): legal wherever a get is.
    pub fn get_time(&mut self, fname: &'static str, out: &mut MaybeUninit<f64>) -> Status {
        self.call(Func::GetValues, fname, |s| {
            out.write(s.core.time);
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

    /// May `v` be set in the current state? (The standard's variability and causality conditions 1, 3 and 6, plus inputs in Instantiated.)
    fn check_set(&self, v: &Var, func: &'static str) -> Result<(), FmuError> {
        use vars::Causality::*;
        let ok = match (self.core.mode, v.causality) {
            (_, Output | Local) => false,
            (Mode::Instantiated | Mode::InitializationMode, _) => true,
            (Mode::StepComplete | Mode::EventMode | Mode::ContinuousTimeMode, Input) => true,
            _ => false,
        };
        if ok {
            Ok(())
        } else {
            let why = match v.causality {
                Output => "it is an output".to_string(),
                Local => "it is a continuous state or its derivative (set the states with fmi2SetContinuousStates)"
                    .to_string(),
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
                    Target::Output(_) | Target::State(_) | Target::Derivative(_) | Target::Integrator => {
                        unreachable!("checked above")
                    }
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
            // the same communication point (startTime 1e17, h = 1).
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

    /// fmi2SetFMUstate. A state saved by an instance of the other interface
    /// (its mode is a state of the other state machine) is refused.
    pub fn set_state(&mut self, core: &Core) -> Status {
        self.call(Func::SetFMUstate, "fmi2SetFMUstate", |s| {
            let me_mode = matches!(core.mode, Mode::EventMode | Mode::ContinuousTimeMode);
            let cs_mode =
                matches!(core.mode, Mode::StepComplete | Mode::StepInProgress | Mode::StepFailed | Mode::StepCanceled);
            let foreign = match s.interface {
                Interface::CoSimulation => me_mode,
                Interface::ModelExchange => cs_mode,
            };
            if foreign {
                return Err(FmuError::StateOfOtherInterface {
                    func: "fmi2SetFMUstate",
                    interface: s.interface,
                    mode: core.mode,
                });
            }
            s.core = core.clone();
            s.outputs = None;
            Ok(Status::Ok)
        })
    }
}

/// Model Exchange and the directional derivatives: the version-agnostic
/// model interface. Each method takes the calling function's name
/// (`fname`, e.g. "fmi2GetDerivatives" or "fmi3GetContinuousStateDerivatives")
/// for the state check and the messages, so that an FMI 2 and an FMI 3 layer
/// are thin wrappers over the same logic.
impl Instance {
    /// The plant, built from the parameters if needed.
    fn plant_mut(&mut self, func: &'static str) -> Result<&mut Plant, FmuError> {
        if self.core.plant.is_none() {
            self.build_plant(func)?;
        }
        Ok(self.core.plant.as_mut().expect("built above"))
    }

    /// ẏ at the current state and inputs: [`Plant::state_derivative`].
    fn state_derivative(&mut self, func: &'static str) -> Result<QState, FmuError> {
        let (inputs, time) = (self.core.inputs, self.core.time);
        self.plant_mut(func)?.state_derivative(inputs).map_err(|source| FmuError::Equations { func, time, source })
    }

    fn check_len(func: &'static str, what: &'static str, n: usize, expected: usize) -> Result<(), FmuError> {
        if n == expected {
            Ok(())
        } else {
            Err(FmuError::WrongLength { func, what, n, expected })
        }
    }

    /// Set the independent variable time (fmi2SetTime). The model is
    /// autonomous: time only labels the state (messages, the tracker).
    pub fn set_time(&mut self, fname: &'static str, time: f64) -> Status {
        self.call(Func::SetTime, fname, |s| {
            if !time.is_finite() {
                return Err(FmuError::BadArgument {
                    func: fname,
                    name: "time",
                    value: time,
                    bound: "must be finite".into(),
                });
            }
            s.core.time = time;
            Ok(Status::Ok)
        })
    }

    /// Set the 13 continuous states (fmi2SetContinuousStates), in the order
    /// of `spherebot_plant::names::STATES`. Every value must be finite and
    /// the quaternion non-zero; otherwise nothing is applied.
    pub fn set_continuous_states(&mut self, fname: &'static str, x: &[f64]) -> Status {
        self.call(Func::SetContinuousStates, fname, |s| {
            Self::check_len(fname, "x", x.len(), N_STATES)?;
            for (k, v) in x.iter().enumerate() {
                if !v.is_finite() {
                    return Err(FmuError::NonFinite { func: fname, name: STATES[k].name, value: *v });
                }
            }
            if x[IQ..IQ + 4].iter().all(|v| *v == 0.0) {
                return Err(FmuError::ZeroQuaternion { func: fname });
            }
            let p = s.plant_mut(fname)?;
            let mut snap = p.snapshot();
            snap.state.copy_from_slice(x);
            p.restore(&snap).map_err(|_| FmuError::ZeroQuaternion { func: fname })?;
            s.outputs = None;
            Ok(Status::Ok)
        })
    }

    /// Read the 13 continuous states (fmi2GetContinuousStates).
    pub fn get_continuous_states(&mut self, fname: &'static str, out: &mut [MaybeUninit<f64>]) -> Status {
        self.call(Func::GetContinuousStates, fname, |s| {
            Self::check_len(fname, "x", out.len(), N_STATES)?;
            let y = *s.plant_mut(fname)?.quat_state();
            for (o, v) in out.iter_mut().zip(y) {
                o.write(v);
            }
            Ok(Status::Ok)
        })
    }

    /// The state derivatives at the current state and inputs
    /// (fmi2GetDerivatives): [`Plant::state_derivative`], what the plant's
    /// integrators call.
    pub fn get_derivatives(&mut self, fname: &'static str, out: &mut [MaybeUninit<f64>]) -> Status {
        self.call(Func::GetDerivatives, fname, |s| {
            Self::check_len(fname, "derivatives", out.len(), N_STATES)?;
            let (inputs, time) = (s.core.inputs, s.core.time);
            let p = s.plant_mut(fname)?;
            // Written straight from the model's result (the hot path of a master's integrator).
            match p.state_derivative(inputs) {
                Ok(d) => {
                    for (o, v) in out.iter_mut().zip(d) {
                        o.write(v);
                    }
                    Ok(Status::Ok)
                }
                Err(source) => Err(FmuError::Equations { func: fname, time, source }),
            }
        })
    }

    /// The nominals of the continuous states (all 1; see `names::STATES`).
    pub fn get_nominals_of_continuous_states(&mut self, fname: &'static str, out: &mut [MaybeUninit<f64>]) -> Status {
        self.call(Func::GetNominalsOfContinuousStates, fname, |_| {
            Self::check_len(fname, "x_nominal", out.len(), N_STATES)?;
            for (o, st) in out.iter_mut().zip(STATES.iter()) {
                o.write(st.nominal);
            }
            Ok(Status::Ok)
        })
    }

    /// The event indicators: there are none ([`N_EVENT_INDICATORS`]; module
    /// docs), so only an empty array is accepted.
    pub fn get_event_indicators(&mut self, fname: &'static str, out: &mut [MaybeUninit<f64>]) -> Status {
        self.call(Func::GetEventIndicators, fname, |_| {
            Self::check_len(fname, "eventIndicators", out.len(), N_EVENT_INDICATORS)?;
            Ok(Status::Ok)
        })
    }

    /// Enter Event Mode (fmi2EnterEventMode).
    pub fn enter_event_mode(&mut self, fname: &'static str) -> Status {
        self.call(Func::EnterEventMode, fname, |s| {
            s.core.mode = Mode::EventMode;
            Ok(Status::Ok)
        })
    }

    /// Enter Continuous-Time Mode (fmi2EnterContinuousTimeMode).
    pub fn enter_continuous_time_mode(&mut self, fname: &'static str) -> Status {
        self.call(Func::EnterContinuousTimeMode, fname, |s| {
            s.core.mode = Mode::ContinuousTimeMode;
            Ok(Status::Ok)
        })
    }

    /// Advance the Euler tracker (the discrete states) to the current state:
    /// [`Plant::track_to_state`].
    fn track(&mut self, func: &'static str) -> Result<(), FmuError> {
        self.plant_mut(func)?.track_to_state().map_err(|_| FmuError::ZeroQuaternion { func })?;
        self.outputs = None;
        Ok(())
    }

    /// Renormalise the quaternion if its norm drifted by more than
    /// [`NORM_EVENT`]; true if the states changed.
    fn renormalise(&mut self, func: &'static str) -> Result<bool, FmuError> {
        let changed =
            self.plant_mut(func)?.renormalise_beyond(NORM_EVENT).map_err(|_| FmuError::ZeroQuaternion { func })?;
        if changed {
            self.outputs = None;
        }
        Ok(changed)
    }

    /// Event iteration (fmi2NewDiscreteStates): the tracker advances to the
    /// current state and the quaternion is renormalised if its norm drifted
    /// by more than [`NORM_EVENT`] (then valuesOfContinuousStatesChanged).
    /// One iteration always settles the event. The [`EventInfo`] is valid
    /// when the status is OK.
    pub fn new_discrete_states(&mut self, fname: &'static str) -> (Status, EventInfo) {
        let mut info = EventInfo::default();
        let st = self.call(Func::NewDiscreteStates, fname, |s| {
            s.track(fname)?;
            info.values_of_continuous_states_changed = s.renormalise(fname)?;
            Ok(Status::Ok)
        });
        (st, info)
    }

    /// A completed integrator step (fmi2CompletedIntegratorStep): the Euler
    /// tracker advances over the step (the discrete states), the contact is
    /// checked (a violation is a warning, logged once until the contact is
    /// valid again), and Event Mode is asked for when the quaternion's norm
    /// drifted by more than [`NORM_EVENT`]. The [`StepEvent`] is valid when
    /// the status is OK or Warning.
    pub fn completed_integrator_step(&mut self, fname: &'static str, _no_set_prior: bool) -> (Status, StepEvent) {
        let mut ev = StepEvent::default();
        let st = self.call(Func::CompletedIntegratorStep, fname, |s| {
            s.track(fname)?;
            let (inputs, time) = (s.core.inputs, s.core.time);
            let p = s.plant_mut(fname)?;
            let contact =
                p.contact_at(time, inputs).map_err(|source| FmuError::Equations { func: fname, time, source })?;
            ev.enter_event_mode = p.quaternion_drift() > NORM_EVENT;
            match contact {
                None => {
                    s.contact_warned = false;
                    Ok(Status::Ok)
                }
                Some(_) if s.contact_warned => Ok(Status::Ok),
                Some(c) => {
                    s.contact_warned = true;
                    s.log(Status::Warning, Category::Warning, format!("{fname}: {c}"));
                    Ok(Status::Warning)
                }
            }
        });
        (st, ev)
    }

    /// The resolved unknowns of a directional or adjoint derivative, reusing
    /// the last call's when the value references are the same (a master asks
    /// for the same unknowns column after column; put them back with
    /// `self.derivative_refs = Some(..)`).
    fn resolved_refs(&mut self, fname: &'static str, unknowns: &[u32]) -> Result<DerivativeRefs, FmuError> {
        if let Some(r) = self.derivative_refs.take() {
            if r.unknowns == unknowns {
                return Ok(r);
            }
        }
        let mut us = Vec::with_capacity(unknowns.len());
        for vr in unknowns {
            let v = self.var_ref(*vr, fname)?;
            us.push(match v.target {
                Target::Output(k) => Unknown::Output(k),
                Target::State(k) => Unknown::State(k),
                Target::Derivative(k) => Unknown::Derivative(k),
                _ => return Err(FmuError::NotAnUnknown { func: fname, vr: *vr, name: v.name }),
            });
        }
        Ok(DerivativeRefs { unknowns: unknowns.to_vec(), us: Unknowns::new(us) })
    }

    /// The direction index of known `vr` (states 0..13, inputs 13, 14).
    fn known(&self, fname: &'static str, vr: u32) -> Result<usize, FmuError> {
        let v = self.var_ref(vr, fname)?;
        match v.target {
            Target::State(k) => Ok(Known::State(k).direction()),
            Target::Input(k) => Ok(Known::Input(k).direction()),
            _ => Err(FmuError::NotAKnown { func: fname, vr, name: v.name }),
        }
    }

    products! {
        /// The directional derivative Σⱼ ∂unknownᵢ/∂knownⱼ · seedⱼ of outputs,
        /// state derivatives or states (`unknowns`) with respect to continuous
        /// states and inputs (`knowns`), at the current state, inputs and Euler
        /// branch: exact, by forward-mode AD of the plant's own equations (one
        /// pass on `Dual<1>`). `seed` has one value per known, `out` one place
        /// per unknown. Legal wherever fmi2GetDirectionalDerivative is, in both
        /// interfaces.
        directional_derivative => directional;
        /// The adjoint derivative Σᵢ seedᵢ · ∂unknownᵢ/∂knownⱼ (for
        /// fmi3GetAdjointDerivative): `seed` has one value per unknown, `out`
        /// one place per known. Exact, from every column of the Jacobian in one
        /// forward pass on `Dual<15>` (13 states, 2 inputs), so adjoint and
        /// forward products agree to rounding.
        adjoint_derivative => adjoint;
    }

    /// [`Instance::directional_derivative`] on checked arrays.
    pub(crate) fn directional(&mut self, fname: &'static str, product: Product<'_>) -> Status {
        let Product { unknowns, knowns, seed, out } = product;
        self.call(Func::GetDirectionalDerivative, fname, |s| {
            Self::check_len(fname, "dvKnown", seed.len(), knowns.len())?;
            Self::check_len(fname, "dvUnknown", out.len(), unknowns.len())?;
            // The knowns and the seed first: the unknowns, once resolved, are
            // held out of `s` until the tangents are written.
            let mut dir = [0.0; N_DIRECTIONS];
            for (vr, v) in knowns.iter().zip(seed) {
                let d = s.known(fname, *vr)?;
                if !v.is_finite() {
                    return Err(FmuError::NonFinite { func: fname, name: s.var(*vr, fname)?.name, value: *v });
                }
                dir[d] += v;
            }
            let refs = s.resolved_refs(fname, unknowns)?;
            let (inputs, time) = (s.core.inputs, s.core.time);
            let p = s.plant_mut(fname)?;
            let r = p.tangents::<1>(
                inputs,
                &refs.us,
                |i| [dir[i]],
                |i, t| {
                    out[i].write(t[0]);
                },
            );
            s.derivative_refs = Some(refs);
            r.map_err(|source| FmuError::Equations { func: fname, time, source })?;
            Ok(Status::Ok)
        })
    }

    /// [`Instance::adjoint_derivative`] on checked arrays.
    pub(crate) fn adjoint(&mut self, fname: &'static str, product: Product<'_>) -> Status {
        let Product { unknowns, knowns, seed, out } = product;
        const ND: usize = N_DIRECTIONS;
        self.call(Func::GetDirectionalDerivative, fname, |s| {
            Self::check_len(fname, "seed", seed.len(), unknowns.len())?;
            Self::check_len(fname, "sensitivity", out.len(), knowns.len())?;
            for vr in knowns {
                s.known(fname, *vr)?;
            }
            for (vr, v) in unknowns.iter().zip(seed) {
                if !v.is_finite() {
                    return Err(FmuError::NonFinite { func: fname, name: s.var(*vr, fname)?.name, value: *v });
                }
            }
            let refs = s.resolved_refs(fname, unknowns)?;
            let (inputs, time) = (s.core.inputs, s.core.time);
            // Σᵢ seedᵢ · (row i of the Jacobian), over all 15 directions.
            let mut g = [0.0; ND];
            let p = s.plant_mut(fname)?;
            let unit = |i: usize| std::array::from_fn(|j| if j == i { 1.0 } else { 0.0 });
            let r = p.tangents::<ND>(inputs, &refs.us, unit, |i, row| {
                for (gd, rd) in g.iter_mut().zip(row) {
                    *gd += seed[i] * rd;
                }
            });
            s.derivative_refs = Some(refs);
            r.map_err(|source| FmuError::Equations { func: fname, time, source })?;
            for (o, vr) in out.iter_mut().zip(knowns) {
                o.write(g[s.known(fname, *vr)?]);
            }
            Ok(Status::Ok)
        })
    }
}
