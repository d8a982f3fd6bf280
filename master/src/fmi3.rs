//! A safe FMI 3.0 instance: Co-Simulation and Model Exchange.
//!
//! As for FMI 2 ([`crate::fmi2`]), every call returns `Ok(status)` for
//! `fmi3OK`/`fmi3Warning` and [`Error::Call`] otherwise, with the messages
//! the FMU logged during the call; dropping an [`Instance3`] frees it.
//! Variables are scalars (one value per value reference).

use std::sync::Arc;

use fmi_sys::fmi3::fmi3Instance;

use crate::description::{BaseType, ModelDescription};
use crate::error::{Error, Message, Messages, Result, Status};
use crate::ffi::State;
use crate::ffi3::{Component3, Fmi3Functions, Instantiate3, Library3};
pub use crate::ffi3::{DiscreteStatesUpdate, Interface3, StepResult};
use crate::instance::{by_name, calls, common, cstring, typed};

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

    common!(
        Component3, Interface3, (Fmi3Functions, fmi3Instance), enum_as_integer: false,
        fmi3SetDebugLogging, fmi3GetString, fmi3GetFMUState, fmi3SetFMUState, fmi3FreeFMUState,
        fmi3SerializedFMUStateSize, fmi3SerializeFMUState, fmi3DeserializeFMUState,
    );

    calls! {
        exit_initialization_mode: plain fns.fmi3ExitInitializationMode;
        enter_event_mode: plain fns.fmi3EnterEventMode;
        enter_continuous_time_mode: plain me.fmi3EnterContinuousTimeMode;
        enter_step_mode: plain fns.fmi3EnterStepMode;
        terminate: plain fns.fmi3Terminate;
        reset: plain fns.fmi3Reset;
        set_time: time me.fmi3SetTime;
        set_continuous_states: put me.fmi3SetContinuousStates;
        get_continuous_state_derivatives: take me.fmi3GetContinuousStateDerivatives;
        get_event_indicators: take me.fmi3GetEventIndicators;
        get_continuous_states: take me.fmi3GetContinuousStates;
        get_nominals_of_continuous_states: take me.fmi3GetNominalsOfContinuousStates;
    }

    typed! {
        get_float64 / set_float64: [f64] fmi3GetFloat64 / fmi3SetFloat64;
        get_int32 / set_int32: [i32] fmi3GetInt32 / fmi3SetInt32;
        get_int64 / set_int64: [i64] fmi3GetInt64 / fmi3SetInt64;
        get_boolean / set_boolean: [bool] fmi3GetBoolean / fmi3SetBoolean;
    }

    by_name! {
        get_float64_by_name / set_float64_by_name: get_float64 / set_float64 [f64] Float64 = 0.0;
    }

    /// `fmi3EnterInitializationMode`.
    pub fn enter_initialization_mode(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<Status> {
        self.call("fmi3EnterInitializationMode", |c| {
            Ok(c.h().experiment(c.fns()?.fmi3EnterInitializationMode, tolerance, start, stop))
        })
    }

    /// `fmi3DoStep` from `t` over `h`.
    pub fn do_step(&self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<StepResult> {
        self.call_with("fmi3DoStep", |c| Ok(c.do_step(t, h, no_set_fmu_state_prior)))
    }

    /// `fmi3UpdateDiscreteStates`.
    pub fn update_discrete_states(&self) -> Result<DiscreteStatesUpdate> {
        self.call_with("fmi3UpdateDiscreteStates", |c| Ok(c.update_discrete_states()))
    }

    /// `fmi3CompletedIntegratorStep`: (`enterEventMode`, `terminateSimulation`).
    pub fn completed_integrator_step(&self, no_set_fmu_state_prior: bool) -> Result<(bool, bool)> {
        self.call_with("fmi3CompletedIntegratorStep", |c| {
            let (st, enter, term) =
                c.h().completed_integrator_step(c.me()?.fmi3CompletedIntegratorStep, no_set_fmu_state_prior);
            Ok((st, (enter, term)))
        })
    }

    /// `fmi3GetNumberOfEventIndicators`.
    pub fn number_of_event_indicators(&self) -> Result<usize> {
        self.call_with("fmi3GetNumberOfEventIndicators", |c| Ok(c.h().count(c.fns()?.fmi3GetNumberOfEventIndicators)))
    }

    /// `fmi3GetNumberOfContinuousStates`.
    pub fn number_of_continuous_states(&self) -> Result<usize> {
        self.call_with("fmi3GetNumberOfContinuousStates", |c| Ok(c.h().count(c.fns()?.fmi3GetNumberOfContinuousStates)))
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
        let s = self.call_with("fmi3GetFMUState", |c| Ok(c.h().get_state(c.fns()?.fmi3GetFMUState)))?;
        s.ok_or(Error::EmptyState)
    }
}
