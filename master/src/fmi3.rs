//! A safe FMI 3.0 instance: Co-Simulation and Model Exchange.
//!
//! As for FMI 2 ([`crate::fmi2`]), every call returns `Ok(status)` for
//! `fmi3OK`/`fmi3Warning` and [`Error::Call`] otherwise, with the messages
//! the FMU logged during the call; dropping an [`Instance3`] frees it.
//! Variables are scalars (one value per value reference).

use fmi_sys::fmi3::fmi3Instance;

use crate::description::{BaseType, ModelDescription};
use crate::error::{Error, Message, Messages, Result, Status};
use crate::ffi::State;
use crate::ffi3::{Component3, Fmi3Functions, Library3};
pub use crate::ffi3::{DiscreteStatesUpdate, Interface3, StepResult};
use crate::instance::{by_name, calls, common, config, cstring, instance_type, instantiate, typed};

config! {
    /// The arguments of [`Instance3::instantiate`].
    InstanceConfig3(Interface3), "The instance name." {
        /// The `instantiationToken` of the model description.
        token: String,
        /// `resourcePath`: the absolute path of the `resources` directory with a trailing
        /// separator, or `None` to pass NULL.
        resource_path: Option<String>,
    }
}

instance_type! {
    /// One FMI 3.0 instance (`fmi3Instance`); `fmi3FreeInstance` on drop.
    Instance3(Component3, Interface3)
}

impl Instance3 {
    instantiate! {
        /// `fmi3InstantiateCoSimulation` (no event mode, no early return, no intermediate
        /// variables) or `fmi3InstantiateModelExchange`, from a loaded library.
        Library3, InstanceConfig3, Component3,
        token: token "the instantiation token", resource: resource_path "the resource path",
        function: |i| match i {
            Interface3::CoSimulation => "fmi3InstantiateCoSimulation",
            Interface3::ModelExchange => "fmi3InstantiateModelExchange",
        },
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
        enter_initialization_mode: experiment fns.fmi3EnterInitializationMode;
        completed_integrator_step: completed me.fmi3CompletedIntegratorStep;
        number_of_event_indicators: count fns.fmi3GetNumberOfEventIndicators;
        number_of_continuous_states: count fns.fmi3GetNumberOfContinuousStates;
        get_directional_derivative: forward fns.fmi3GetDirectionalDerivative;
        get_adjoint_derivative: adjoint fns.fmi3GetAdjointDerivative;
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

    /// `fmi3DoStep` from `t` over `h`.
    pub fn do_step(&self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<StepResult> {
        self.call_with("fmi3DoStep", |c| Ok(c.do_step(t, h, no_set_fmu_state_prior)))
    }

    /// `fmi3UpdateDiscreteStates`.
    pub fn update_discrete_states(&self) -> Result<DiscreteStatesUpdate> {
        self.call_with("fmi3UpdateDiscreteStates", |c| Ok(c.update_discrete_states()))
    }

    /// `fmi3GetFMUState` into a new state.
    pub fn get_state(&self) -> Result<State> {
        let s = self.call_with("fmi3GetFMUState", |c| Ok(c.h().get_state(c.fns()?.fmi3GetFMUState)))?;
        s.ok_or(Error::EmptyState)
    }
}
