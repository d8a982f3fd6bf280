//! A safe FMI 3.0 instance: Co-Simulation and Model Exchange.
//!
//! As for FMI 2 ([`crate::fmi2`]), every call returns `Ok(status)` for
//! `fmi3OK`/`fmi3Warning` and [`Error::Call`] otherwise, with the messages
//! the FMU logged during the call; dropping an [`Instance3`] frees it.
//! Variables are scalars (one value per value reference).

use std::ffi::CString;
use std::sync::Arc;

use fmi_sys::fmi3::{fmi3Instance, fmi3Status};

use crate::description::{BaseType, ModelDescription};
use crate::error::{Error, Message, Messages, Result, Status};
use crate::ffi::State;
use crate::ffi3::{Component3, Fmi3Functions, Instantiate3, Library3};
pub use crate::ffi3::{DiscreteStatesUpdate, Interface3, StepResult};

/// The arguments of [`Instance3::instantiate`].
#[derive(Clone, Debug)]
pub struct InstanceConfig3 {
    /// The instance name.
    pub name: String,
    /// The `instantiationToken` of the model description.
    pub token: String,
    /// `resourcePath`: the absolute path of the `resources` directory with a trailing
    /// separator, or `None` to pass NULL.
    pub resource_path: Option<String>,
    /// The interface to instantiate.
    pub interface: Interface3,
    /// `visible`.
    pub visible: bool,
    /// `loggingOn`.
    pub logging_on: bool,
}

/// One FMI 3.0 instance (`fmi3Instance`); `fmi3FreeInstance` on drop.
pub struct Instance3 {
    comp: Component3,
    name: String,
    interface: Interface3,
    description: Option<Arc<ModelDescription>>,
    // Keeps an unpacked FMU's directory (its resources) alive as long as the instance.
    _keep: Option<Arc<dyn Send + Sync>>,
}

impl std::fmt::Debug for Instance3 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance3")
            .field("name", &self.name)
            .field("interface", &self.interface)
            .finish_non_exhaustive()
    }
}

fn cstring(what: &'static str, s: &str) -> Result<CString> {
    CString::new(s).map_err(|source| Error::Nul { what, source })
}

impl Instance3 {
    /// `fmi3InstantiateCoSimulation` (no event mode, no early return, no intermediate
    /// variables) or `fmi3InstantiateModelExchange`, from a loaded library.
    pub fn instantiate(lib: &Arc<Library3>, cfg: &InstanceConfig3) -> Result<Instance3> {
        let name = cstring("the instance name", &cfg.name)?;
        let token = cstring("the instantiation token", &cfg.token)?;
        let resource = cfg.resource_path.as_deref().map(|u| cstring("the resource path", u)).transpose()?;
        let args = Instantiate3 {
            name: &name,
            interface: cfg.interface,
            token: &token,
            resource_path: resource.as_deref(),
            visible: cfg.visible,
            logging_on: cfg.logging_on,
        };
        let function = match cfg.interface {
            Interface3::CoSimulation => "fmi3InstantiateCoSimulation",
            Interface3::ModelExchange => "fmi3InstantiateModelExchange",
        };
        let comp = Component3::instantiate(lib, &args).map_err(|m| Error::Instantiate {
            function,
            instance: cfg.name.clone(),
            messages: Messages(m),
        })?;
        Ok(Instance3 { comp, name: cfg.name.clone(), interface: cfg.interface, description: None, _keep: None })
    }

    /// Attach the model description, for access by name.
    pub fn with_description(mut self, md: Arc<ModelDescription>) -> Instance3 {
        self.description = Some(md);
        self
    }

    pub(crate) fn keep_alive(mut self, what: Arc<dyn Send + Sync>) -> Instance3 {
        self._keep = Some(what);
        self
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The interface it was instantiated as.
    pub fn interface(&self) -> Interface3 {
        self.interface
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

    /// The low-level escape for tests of hostile call sequences: the 75 resolved functions and
    /// the raw instance. Calling through them is `unsafe`; never free the instance (the
    /// [`Instance3`] does, on drop).
    pub fn raw(&self) -> (&Fmi3Functions, fmi3Instance) {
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

    fn call(&self, function: &'static str, f: impl FnOnce(&Component3) -> Result<Status>) -> Result<Status> {
        let before = self.comp.sink().count();
        let status = f(&self.comp)?;
        self.check(function, before, status)
    }

    fn plain(
        &self,
        function: &'static str,
        f: impl FnOnce(&Fmi3Functions) -> unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    ) -> Result<Status> {
        let g = f(self.comp.raw().0);
        self.call(function, |c| Ok(c.plain(g)))
    }

    /// The value reference of the variable `name`, checked to be of base type `ty`.
    pub fn vr(&self, name: &str, ty: BaseType) -> Result<u32> {
        let md = self.description.as_deref().ok_or_else(|| Error::UnknownVariable(name.into()))?;
        let v = md.variable(name).ok_or_else(|| Error::UnknownVariable(name.into()))?;
        if v.base_type != ty {
            return Err(Error::WrongType { name: name.into(), actual: v.base_type, expected: ty });
        }
        Ok(v.vr)
    }

    /// The value references of `names`, each checked to be of base type `ty`.
    pub fn vrs(&self, names: &[&str], ty: BaseType) -> Result<Vec<u32>> {
        names.iter().map(|n| self.vr(n, ty)).collect()
    }

    /// `fmi3SetDebugLogging` (no categories: all of them).
    pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> Result<Status> {
        let cats = categories.iter().map(|c| cstring("a log category", c)).collect::<Result<Vec<_>>>()?;
        self.call("fmi3SetDebugLogging", |c| Ok(c.set_debug_logging(on, &cats)))
    }

    /// `fmi3EnterInitializationMode`.
    pub fn enter_initialization_mode(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<Status> {
        self.call("fmi3EnterInitializationMode", |c| Ok(c.enter_initialization_mode(tolerance, start, stop)))
    }

    /// `fmi3ExitInitializationMode`.
    pub fn exit_initialization_mode(&self) -> Result<Status> {
        self.plain("fmi3ExitInitializationMode", |f| f.fmi3ExitInitializationMode)
    }

    /// `fmi3EnterEventMode`.
    pub fn enter_event_mode(&self) -> Result<Status> {
        self.plain("fmi3EnterEventMode", |f| f.fmi3EnterEventMode)
    }

    /// `fmi3EnterContinuousTimeMode` (Model Exchange).
    pub fn enter_continuous_time_mode(&self) -> Result<Status> {
        self.plain("fmi3EnterContinuousTimeMode", |f| f.fmi3EnterContinuousTimeMode)
    }

    /// `fmi3EnterStepMode` (Co-Simulation with event mode).
    pub fn enter_step_mode(&self) -> Result<Status> {
        self.plain("fmi3EnterStepMode", |f| f.fmi3EnterStepMode)
    }

    /// `fmi3Terminate`.
    pub fn terminate(&self) -> Result<Status> {
        self.plain("fmi3Terminate", |f| f.fmi3Terminate)
    }

    /// `fmi3Reset`.
    pub fn reset(&self) -> Result<Status> {
        self.plain("fmi3Reset", |f| f.fmi3Reset)
    }

    /// `fmi3GetFloat64` into `out`.
    pub fn get_float64(&self, vr: &[u32], out: &mut [f64]) -> Result<Status> {
        self.call("fmi3GetFloat64", |c| c.get_float64(vr, out))
    }

    /// `fmi3SetFloat64`.
    pub fn set_float64(&self, vr: &[u32], v: &[f64]) -> Result<Status> {
        self.call("fmi3SetFloat64", |c| c.set_float64(vr, v))
    }

    /// `fmi3GetInt32` into `out`.
    pub fn get_int32(&self, vr: &[u32], out: &mut [i32]) -> Result<Status> {
        self.call("fmi3GetInt32", |c| c.get_int32(vr, out))
    }

    /// `fmi3SetInt32`.
    pub fn set_int32(&self, vr: &[u32], v: &[i32]) -> Result<Status> {
        self.call("fmi3SetInt32", |c| c.set_int32(vr, v))
    }

    /// `fmi3GetInt64` into `out` (also for Enumeration variables).
    pub fn get_int64(&self, vr: &[u32], out: &mut [i64]) -> Result<Status> {
        self.call("fmi3GetInt64", |c| c.get_int64(vr, out))
    }

    /// `fmi3SetInt64` (also for Enumeration variables).
    pub fn set_int64(&self, vr: &[u32], v: &[i64]) -> Result<Status> {
        self.call("fmi3SetInt64", |c| c.set_int64(vr, v))
    }

    /// `fmi3GetBoolean` into `out`.
    pub fn get_boolean(&self, vr: &[u32], out: &mut [bool]) -> Result<Status> {
        self.call("fmi3GetBoolean", |c| c.get_boolean(vr, out))
    }

    /// `fmi3SetBoolean`.
    pub fn set_boolean(&self, vr: &[u32], v: &[bool]) -> Result<Status> {
        self.call("fmi3SetBoolean", |c| c.set_boolean(vr, v))
    }

    /// `fmi3GetString`, the strings copied.
    pub fn get_string(&self, vr: &[u32]) -> Result<Vec<String>> {
        let before = self.comp.sink().count();
        let (st, v) = self.comp.get_string(vr);
        self.check("fmi3GetString", before, st)?;
        v.into_iter().zip(vr).map(|(s, &vr)| s.ok_or(Error::BadString { function: "fmi3GetString", vr })).collect()
    }

    /// `fmi3GetFloat64` of the Float64 variables `names`.
    pub fn get_float64_by_name(&self, names: &[&str]) -> Result<Vec<f64>> {
        let vr = self.vrs(names, BaseType::Float64)?;
        let mut v = vec![0.0; vr.len()];
        self.get_float64(&vr, &mut v)?;
        Ok(v)
    }

    /// `fmi3SetFloat64` of the Float64 variables `names`.
    pub fn set_float64_by_name(&self, names: &[&str], v: &[f64]) -> Result<Status> {
        let vr = self.vrs(names, BaseType::Float64)?;
        self.set_float64(&vr, v)
    }

    /// `fmi3DoStep` from `t` over `h`.
    pub fn do_step(&self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<StepResult> {
        let before = self.comp.sink().count();
        let (st, r) = self.comp.do_step(t, h, no_set_fmu_state_prior);
        self.check("fmi3DoStep", before, st).map(|_| r)
    }

    /// `fmi3UpdateDiscreteStates`.
    pub fn update_discrete_states(&self) -> Result<DiscreteStatesUpdate> {
        let before = self.comp.sink().count();
        let (st, u) = self.comp.update_discrete_states();
        self.check("fmi3UpdateDiscreteStates", before, st).map(|_| u)
    }

    /// `fmi3CompletedIntegratorStep`: (`enterEventMode`, `terminateSimulation`).
    pub fn completed_integrator_step(&self, no_set_fmu_state_prior: bool) -> Result<(bool, bool)> {
        let before = self.comp.sink().count();
        let (st, enter, term) = self.comp.completed_integrator_step(no_set_fmu_state_prior);
        self.check("fmi3CompletedIntegratorStep", before, st).map(|_| (enter, term))
    }

    /// `fmi3SetTime`.
    pub fn set_time(&self, t: f64) -> Result<Status> {
        self.call("fmi3SetTime", |c| Ok(c.set_time(t)))
    }

    /// `fmi3SetContinuousStates`.
    pub fn set_continuous_states(&self, x: &[f64]) -> Result<Status> {
        self.call("fmi3SetContinuousStates", |c| Ok(c.set_continuous_states(x)))
    }

    /// `fmi3GetContinuousStateDerivatives` into `dx`.
    pub fn get_continuous_state_derivatives(&self, dx: &mut [f64]) -> Result<Status> {
        self.call("fmi3GetContinuousStateDerivatives", |c| Ok(c.get_continuous_state_derivatives(dx)))
    }

    /// `fmi3GetEventIndicators` into `z`.
    pub fn get_event_indicators(&self, z: &mut [f64]) -> Result<Status> {
        self.call("fmi3GetEventIndicators", |c| Ok(c.get_event_indicators(z)))
    }

    /// `fmi3GetContinuousStates` into `x`.
    pub fn get_continuous_states(&self, x: &mut [f64]) -> Result<Status> {
        self.call("fmi3GetContinuousStates", |c| Ok(c.get_continuous_states(x)))
    }

    /// `fmi3GetNominalsOfContinuousStates` into `x`.
    pub fn get_nominals_of_continuous_states(&self, x: &mut [f64]) -> Result<Status> {
        self.call("fmi3GetNominalsOfContinuousStates", |c| Ok(c.get_nominals(x)))
    }

    /// `fmi3GetNumberOfEventIndicators`.
    pub fn number_of_event_indicators(&self) -> Result<usize> {
        let before = self.comp.sink().count();
        let (st, n) = self.comp.get_number_of_event_indicators();
        self.check("fmi3GetNumberOfEventIndicators", before, st).map(|_| n)
    }

    /// `fmi3GetNumberOfContinuousStates`.
    pub fn number_of_continuous_states(&self) -> Result<usize> {
        let before = self.comp.sink().count();
        let (st, n) = self.comp.get_number_of_continuous_states();
        self.check("fmi3GetNumberOfContinuousStates", before, st).map(|_| n)
    }

    /// `fmi3GetDirectionalDerivative`: `out` (one per unknown) = ∂unknowns/∂knowns · `seed`
    /// (one per known).
    pub fn get_directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<Status> {
        self.call("fmi3GetDirectionalDerivative", |c| c.derivative(false, unknowns, knowns, seed, out))
    }

    /// `fmi3GetAdjointDerivative`: `out` (one per known) = `seed`ᵀ (one per unknown) ·
    /// ∂unknowns/∂knowns.
    pub fn get_adjoint_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<Status> {
        self.call("fmi3GetAdjointDerivative", |c| c.derivative(true, unknowns, knowns, seed, out))
    }

    /// `fmi3GetFMUState` into a new state.
    pub fn get_state(&self) -> Result<State> {
        let before = self.comp.sink().count();
        let (st, s) = self.comp.get_state();
        self.check("fmi3GetFMUState", before, st)?;
        s.ok_or(Error::EmptyState)
    }

    /// `fmi3GetFMUState` over `state` (in place).
    pub fn update_state(&self, state: &mut State) -> Result<Status> {
        self.call("fmi3GetFMUState", |c| c.update_state(state))
    }

    /// `fmi3SetFMUState`.
    pub fn set_state(&self, state: &State) -> Result<Status> {
        self.call("fmi3SetFMUState", |c| c.set_state(state))
    }

    /// `fmi3FreeFMUState`.
    pub fn free_state(&self, state: State) -> Result<Status> {
        self.call("fmi3FreeFMUState", |c| c.free_state(state))
    }

    /// `fmi3SerializedFMUStateSize` and `fmi3SerializeFMUState`: the state's bytes.
    pub fn serialize_state(&self, state: &State) -> Result<Vec<u8>> {
        let before = self.comp.sink().count();
        let (st, bytes) = self.comp.serialize(state)?;
        self.check("fmi3SerializeFMUState", before, st)?;
        Ok(bytes)
    }

    /// `fmi3DeserializeFMUState` into a new state.
    pub fn deserialize_state(&self, bytes: &[u8]) -> Result<State> {
        let before = self.comp.sink().count();
        let (st, s) = self.comp.deserialize(bytes);
        self.check("fmi3DeserializeFMUState", before, st)?;
        s.ok_or(Error::EmptyState)
    }
}
