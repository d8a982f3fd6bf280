//! A safe FMI 2.0 instance: the common functions and Co-Simulation.
//!
//! Every call returns `Ok(status)` for `fmi2OK`/`fmi2Warning` and
//! [`Error::Call`] otherwise, carrying the status and the messages the FMU
//! logged during the call. Dropping an [`Instance`] frees it. The Model
//! Exchange functions are methods of the same [`Instance`] (the FMU refuses
//! them on a Co-Simulation instance, as the standard's state machine says).

use std::ffi::CString;
use std::sync::Arc;

use fmi_sys::fmi2::{fmi2Component, fmi2StatusKind};

use crate::description::{BaseType, ModelDescription};
use crate::error::{Error, Message, Messages, Result, Status};
use crate::ffi::{Component, Fmi2Functions, Fmi2MeFunctions, Instantiate, Library};
pub use crate::ffi::{EventInfo, Interface, State};

/// What `fmi2GetXxxStatus` is asked about (`fmi2StatusKind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatusKind {
    /// `fmi2DoStepStatus`.
    DoStepStatus,
    /// `fmi2PendingStatus`.
    PendingStatus,
    /// `fmi2LastSuccessfulTime`.
    LastSuccessfulTime,
    /// `fmi2Terminated`.
    Terminated,
}

impl StatusKind {
    fn raw(self) -> fmi2StatusKind {
        match self {
            StatusKind::DoStepStatus => fmi_sys::fmi2::fmi2StatusKind_fmi2DoStepStatus,
            StatusKind::PendingStatus => fmi_sys::fmi2::fmi2StatusKind_fmi2PendingStatus,
            StatusKind::LastSuccessfulTime => fmi_sys::fmi2::fmi2StatusKind_fmi2LastSuccessfulTime,
            StatusKind::Terminated => fmi_sys::fmi2::fmi2StatusKind_fmi2Terminated,
        }
    }
}

/// The arguments of [`Instance::instantiate`].
#[derive(Clone, Debug)]
pub struct InstanceConfig {
    /// The instance name (non-empty for a conforming FMU).
    pub name: String,
    /// The GUID from the model description (`fmuGUID`).
    pub guid: String,
    /// `fmuResourceLocation`, a `file:` URI, or `None` to pass NULL.
    pub resource_uri: Option<String>,
    /// The interface to instantiate.
    pub interface: Interface,
    /// `visible`.
    pub visible: bool,
    /// `loggingOn`.
    pub logging_on: bool,
}

/// One FMI 2.0 instance (`fmi2Component`); `fmi2FreeInstance` on drop.
pub struct Instance {
    comp: Component,
    name: String,
    interface: Interface,
    description: Option<Arc<ModelDescription>>,
    // Keeps an unpacked FMU's directory (its resources) alive as long as the instance.
    _keep: Option<Arc<dyn Send + Sync>>,
}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance").field("name", &self.name).field("interface", &self.interface).finish_non_exhaustive()
    }
}

fn cstring(what: &'static str, s: &str) -> Result<CString> {
    CString::new(s).map_err(|source| Error::Nul { what, source })
}

impl Instance {
    /// `fmi2Instantiate` from a loaded library. Without a model description, variables are
    /// addressed by value reference only.
    pub fn instantiate(lib: &Arc<Library>, cfg: &InstanceConfig) -> Result<Instance> {
        let name = cstring("the instance name", &cfg.name)?;
        let guid = cstring("the GUID", &cfg.guid)?;
        let resource = cfg.resource_uri.as_deref().map(|u| cstring("the resource URI", u)).transpose()?;
        let args = Instantiate {
            name: &name,
            interface: cfg.interface,
            guid: &guid,
            resource_uri: resource.as_deref(),
            visible: cfg.visible,
            logging_on: cfg.logging_on,
        };
        let comp = Component::instantiate(lib, &args).map_err(|m| Error::Instantiate {
            function: "fmi2Instantiate",
            instance: cfg.name.clone(),
            messages: Messages(m),
        })?;
        Ok(Instance { comp, name: cfg.name.clone(), interface: cfg.interface, description: None, _keep: None })
    }

    /// Attach the model description, for access by name.
    pub fn with_description(mut self, md: Arc<ModelDescription>) -> Instance {
        self.description = Some(md);
        self
    }

    pub(crate) fn keep_alive(mut self, what: Arc<dyn Send + Sync>) -> Instance {
        self._keep = Some(what);
        self
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The interface it was instantiated as.
    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// The library it runs in.
    pub fn library(&self) -> &Arc<Library> {
        self.comp.library()
    }

    /// The model description, if attached.
    pub fn description(&self) -> Option<&ModelDescription> {
        self.description.as_deref()
    }

    /// Every message the FMU logged for this instance (the last
    /// [`KEPT_MESSAGES`](crate::KEPT_MESSAGES)).
    pub fn messages(&self) -> Vec<Message> {
        self.comp.sink().all()
    }

    /// The low-level escape for tests of hostile call sequences: the resolved function table
    /// and the raw component. Calling through them is `unsafe`: the caller must pass arguments
    /// the FMI standard allows or that the test means to be refused, and must never free the
    /// component (the instance does, on drop).
    pub fn raw(&self) -> (&Fmi2Functions, fmi2Component) {
        self.comp.raw()
    }

    fn check(&self, function: &'static str, before: usize, status: Status) -> Result<Status> {
        if status.is_success() {
            Ok(status)
        } else {
            Err(Error::Call {
                function,
                instance: self.name.clone(),
                status,
                messages: Messages(self.comp.sink().since(before)),
            })
        }
    }

    fn call(&self, function: &'static str, f: impl FnOnce(&Component) -> Result<Status>) -> Result<Status> {
        let before = self.comp.sink().count();
        let status = f(&self.comp)?;
        self.check(function, before, status)
    }

    /// The value reference of the variable `name`, checked to be of base type `ty`.
    pub fn vr(&self, name: &str, ty: BaseType) -> Result<u32> {
        let md = self.description.as_deref().ok_or_else(|| Error::UnknownVariable(name.into()))?;
        let v = md.variable(name).ok_or_else(|| Error::UnknownVariable(name.into()))?;
        let same = v.base_type == ty || (ty == BaseType::Integer && v.base_type == BaseType::Enumeration);
        if !same {
            return Err(Error::WrongType { name: name.into(), actual: v.base_type, expected: ty });
        }
        Ok(v.vr)
    }

    /// The value references of `names`, each checked to be of base type `ty`.
    pub fn vrs(&self, names: &[&str], ty: BaseType) -> Result<Vec<u32>> {
        names.iter().map(|n| self.vr(n, ty)).collect()
    }

    /// `fmi2SetDebugLogging` (no categories: all of them).
    pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> Result<Status> {
        let cats = categories.iter().map(|c| cstring("a log category", c)).collect::<Result<Vec<_>>>()?;
        self.call("fmi2SetDebugLogging", |c| Ok(c.set_debug_logging(on, &cats)))
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<Status> {
        self.call("fmi2SetupExperiment", |c| Ok(c.setup_experiment(tolerance, start, stop)))
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&self) -> Result<Status> {
        self.call("fmi2EnterInitializationMode", |c| Ok(c.enter_initialization_mode()))
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&self) -> Result<Status> {
        self.call("fmi2ExitInitializationMode", |c| Ok(c.exit_initialization_mode()))
    }

    /// `fmi2Terminate`.
    pub fn terminate(&self) -> Result<Status> {
        self.call("fmi2Terminate", |c| Ok(c.terminate()))
    }

    /// `fmi2Reset`.
    pub fn reset(&self) -> Result<Status> {
        self.call("fmi2Reset", |c| Ok(c.reset()))
    }

    /// `fmi2GetReal` into `out` (one value per reference).
    pub fn get_real(&self, vr: &[u32], out: &mut [f64]) -> Result<Status> {
        self.call("fmi2GetReal", |c| c.get_real(vr, out))
    }

    /// `fmi2SetReal`.
    pub fn set_real(&self, vr: &[u32], v: &[f64]) -> Result<Status> {
        self.call("fmi2SetReal", |c| c.set_real(vr, v))
    }

    /// `fmi2GetInteger` into `out`.
    pub fn get_integer(&self, vr: &[u32], out: &mut [i32]) -> Result<Status> {
        self.call("fmi2GetInteger", |c| c.get_integer(vr, out))
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&self, vr: &[u32], v: &[i32]) -> Result<Status> {
        self.call("fmi2SetInteger", |c| c.set_integer(vr, v))
    }

    /// `fmi2GetBoolean` into `out`.
    pub fn get_boolean(&self, vr: &[u32], out: &mut [bool]) -> Result<Status> {
        let mut raw = vec![0; out.len()];
        let st = self.call("fmi2GetBoolean", |c| c.get_boolean(vr, &mut raw))?;
        for (o, r) in out.iter_mut().zip(raw) {
            *o = r != 0;
        }
        Ok(st)
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&self, vr: &[u32], v: &[bool]) -> Result<Status> {
        let raw: Vec<_> = v.iter().map(|&b| b as fmi_sys::fmi2::fmi2Boolean).collect();
        self.call("fmi2SetBoolean", |c| c.set_boolean(vr, &raw))
    }

    /// `fmi2GetString`, the strings copied.
    pub fn get_string(&self, vr: &[u32]) -> Result<Vec<String>> {
        let before = self.comp.sink().count();
        let (st, v) = self.comp.get_string(vr);
        self.check("fmi2GetString", before, st)?;
        v.into_iter().zip(vr).map(|(s, &vr)| s.ok_or(Error::BadString { function: "fmi2GetString", vr })).collect()
    }

    /// `fmi2SetString`.
    pub fn set_string(&self, vr: &[u32], v: &[&str]) -> Result<Status> {
        let v = v.iter().map(|s| cstring("a string value", s)).collect::<Result<Vec<_>>>()?;
        self.call("fmi2SetString", |c| c.set_string(vr, &v))
    }

    /// `fmi2GetReal` of the Real variables `names`.
    pub fn get_real_by_name(&self, names: &[&str]) -> Result<Vec<f64>> {
        let vr = self.vrs(names, BaseType::Real)?;
        let mut v = vec![0.0; vr.len()];
        self.get_real(&vr, &mut v)?;
        Ok(v)
    }

    /// `fmi2SetReal` of the Real variables `names`.
    pub fn set_real_by_name(&self, names: &[&str], v: &[f64]) -> Result<Status> {
        let vr = self.vrs(names, BaseType::Real)?;
        self.set_real(&vr, v)
    }

    /// `fmi2GetInteger` of the Integer (or Enumeration) variables `names`.
    pub fn get_integer_by_name(&self, names: &[&str]) -> Result<Vec<i32>> {
        let vr = self.vrs(names, BaseType::Integer)?;
        let mut v = vec![0; vr.len()];
        self.get_integer(&vr, &mut v)?;
        Ok(v)
    }

    /// `fmi2SetInteger` of the Integer (or Enumeration) variables `names`.
    pub fn set_integer_by_name(&self, names: &[&str], v: &[i32]) -> Result<Status> {
        let vr = self.vrs(names, BaseType::Integer)?;
        self.set_integer(&vr, v)
    }

    /// `fmi2GetBoolean` of the Boolean variables `names`.
    pub fn get_boolean_by_name(&self, names: &[&str]) -> Result<Vec<bool>> {
        let vr = self.vrs(names, BaseType::Boolean)?;
        let mut v = vec![false; vr.len()];
        self.get_boolean(&vr, &mut v)?;
        Ok(v)
    }

    /// `fmi2SetBoolean` of the Boolean variables `names`.
    pub fn set_boolean_by_name(&self, names: &[&str], v: &[bool]) -> Result<Status> {
        let vr = self.vrs(names, BaseType::Boolean)?;
        self.set_boolean(&vr, v)
    }

    /// `fmi2GetString` of the String variables `names`.
    pub fn get_string_by_name(&self, names: &[&str]) -> Result<Vec<String>> {
        let vr = self.vrs(names, BaseType::String)?;
        self.get_string(&vr)
    }

    /// `fmi2SetString` of the String variables `names`.
    pub fn set_string_by_name(&self, names: &[&str], v: &[&str]) -> Result<Status> {
        let vr = self.vrs(names, BaseType::String)?;
        self.set_string(&vr, v)
    }

    /// `fmi2DoStep` from `t` over `h`.
    pub fn do_step(&self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<Status> {
        let before = self.comp.sink().count();
        let st = self.comp.do_step(t, h, no_set_fmu_state_prior);
        self.check("fmi2DoStep", before, st)
    }

    /// `fmi2CancelStep`.
    pub fn cancel_step(&self) -> Result<Status> {
        self.call("fmi2CancelStep", |c| Ok(c.cancel_step()))
    }

    /// `fmi2GetStatus`.
    pub fn status(&self, kind: StatusKind) -> Result<Status> {
        let before = self.comp.sink().count();
        let (st, v) = self.comp.get_status(kind.raw());
        self.check("fmi2GetStatus", before, st).map(|_| v)
    }

    /// `fmi2GetRealStatus`.
    pub fn real_status(&self, kind: StatusKind) -> Result<f64> {
        let before = self.comp.sink().count();
        let (st, v) = self.comp.get_real_status(kind.raw());
        self.check("fmi2GetRealStatus", before, st).map(|_| v)
    }

    /// `fmi2GetIntegerStatus`.
    pub fn integer_status(&self, kind: StatusKind) -> Result<i32> {
        let before = self.comp.sink().count();
        let (st, v) = self.comp.get_integer_status(kind.raw());
        self.check("fmi2GetIntegerStatus", before, st).map(|_| v)
    }

    /// `fmi2GetBooleanStatus`.
    pub fn boolean_status(&self, kind: StatusKind) -> Result<bool> {
        let before = self.comp.sink().count();
        let (st, v) = self.comp.get_boolean_status(kind.raw());
        self.check("fmi2GetBooleanStatus", before, st).map(|_| v != 0)
    }

    /// `fmi2GetStringStatus`, the string copied.
    pub fn string_status(&self, kind: StatusKind) -> Result<String> {
        let before = self.comp.sink().count();
        let (st, v) = self.comp.get_string_status(kind.raw());
        self.check("fmi2GetStringStatus", before, st)?;
        v.ok_or(Error::BadString { function: "fmi2GetStringStatus", vr: 0 })
    }

    /// `fmi2GetFMUstate` into a new state.
    pub fn get_state(&self) -> Result<State> {
        let before = self.comp.sink().count();
        let (st, s) = self.comp.get_state();
        self.check("fmi2GetFMUstate", before, st)?;
        s.ok_or(Error::Call {
            function: "fmi2GetFMUstate",
            instance: self.name.clone(),
            status: st,
            messages: Messages(vec![Message {
                status: st,
                category: String::new(),
                text: "the FMU returned success but no state".into(),
            }]),
        })
    }

    /// `fmi2GetFMUstate` over `state` (in place).
    pub fn update_state(&self, state: &mut State) -> Result<Status> {
        self.call("fmi2GetFMUstate", |c| c.update_state(state))
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&self, state: &State) -> Result<Status> {
        self.call("fmi2SetFMUstate", |c| c.set_state(state))
    }

    /// `fmi2FreeFMUstate`.
    pub fn free_state(&self, state: State) -> Result<Status> {
        self.call("fmi2FreeFMUstate", |c| c.free_state(state))
    }

    /// `fmi2SerializedFMUstateSize` and `fmi2SerializeFMUstate`: the state's bytes.
    pub fn serialize_state(&self, state: &State) -> Result<Vec<u8>> {
        let before = self.comp.sink().count();
        let (st, bytes) = self.comp.serialize(state)?;
        self.check("fmi2SerializeFMUstate", before, st)?;
        Ok(bytes)
    }

    /// `fmi2DeSerializeFMUstate` into a new state.
    pub fn deserialize_state(&self, bytes: &[u8]) -> Result<State> {
        let before = self.comp.sink().count();
        let (st, s) = self.comp.deserialize(bytes, None)?;
        self.check("fmi2DeSerializeFMUstate", before, st)?;
        s.ok_or(Error::EmptyState)
    }

    /// `fmi2DeSerializeFMUstate` over `state` (in place).
    pub fn deserialize_state_into(&self, bytes: &[u8], state: &mut State) -> Result<Status> {
        self.call("fmi2DeSerializeFMUstate", |c| c.deserialize(bytes, Some(state)).map(|r| r.0))
    }

    /// The low-level escape for Model Exchange: the 10 ME functions and the raw component
    /// (same rules as [`Instance::raw`]); an error if the library lacks them.
    pub fn raw_model_exchange(&self) -> Result<(&Fmi2MeFunctions, fmi2Component)> {
        self.comp.raw_me()
    }

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&self) -> Result<Status> {
        self.call("fmi2EnterEventMode", |c| c.enter_event_mode())
    }

    /// `fmi2NewDiscreteStates`: the event info.
    pub fn new_discrete_states(&self) -> Result<EventInfo> {
        let before = self.comp.sink().count();
        let (st, e) = self.comp.new_discrete_states()?;
        self.check("fmi2NewDiscreteStates", before, st).map(|_| e)
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&self) -> Result<Status> {
        self.call("fmi2EnterContinuousTimeMode", |c| c.enter_continuous_time_mode())
    }

    /// `fmi2CompletedIntegratorStep`: (`enterEventMode`, `terminateSimulation`).
    pub fn completed_integrator_step(&self, no_set_fmu_state_prior: bool) -> Result<(bool, bool)> {
        let before = self.comp.sink().count();
        let (st, enter, term) = self.comp.completed_integrator_step(no_set_fmu_state_prior)?;
        self.check("fmi2CompletedIntegratorStep", before, st).map(|_| (enter, term))
    }

    /// `fmi2SetTime`.
    pub fn set_time(&self, t: f64) -> Result<Status> {
        self.call("fmi2SetTime", |c| c.set_time(t))
    }

    /// `fmi2SetContinuousStates` (all of them, in the order of the model structure).
    pub fn set_continuous_states(&self, x: &[f64]) -> Result<Status> {
        self.call("fmi2SetContinuousStates", |c| c.set_continuous_states(x))
    }

    /// `fmi2GetDerivatives` into `dx`.
    pub fn get_derivatives(&self, dx: &mut [f64]) -> Result<Status> {
        self.call("fmi2GetDerivatives", |c| c.get_derivatives(dx))
    }

    /// `fmi2GetEventIndicators` into `z`.
    pub fn get_event_indicators(&self, z: &mut [f64]) -> Result<Status> {
        self.call("fmi2GetEventIndicators", |c| c.get_event_indicators(z))
    }

    /// `fmi2GetContinuousStates` into `x`.
    pub fn get_continuous_states(&self, x: &mut [f64]) -> Result<Status> {
        self.call("fmi2GetContinuousStates", |c| c.get_continuous_states(x))
    }

    /// `fmi2GetNominalsOfContinuousStates` into `x`.
    pub fn get_nominals_of_continuous_states(&self, x: &mut [f64]) -> Result<Status> {
        self.call("fmi2GetNominalsOfContinuousStates", |c| c.get_nominals(x))
    }

    /// `fmi2GetDirectionalDerivative`: `out` = ∂unknowns/∂knowns · `seed`.
    pub fn get_directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<Status> {
        self.call("fmi2GetDirectionalDerivative", |c| c.get_directional_derivative(unknowns, knowns, seed, out))
    }
}
