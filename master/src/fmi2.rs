//! A safe FMI 2.0 instance: the common functions and Co-Simulation.
//!
//! Every call returns `Ok(status)` for `fmi2OK`/`fmi2Warning` and
//! [`Error::Call`] otherwise, carrying the status and the messages the FMU
//! logged during the call. Dropping an [`Instance`] frees it. The Model
//! Exchange functions are methods of the same [`Instance`] (the FMU refuses
//! them on a Co-Simulation instance, as the standard's state machine says).

use std::sync::Arc;

use fmi_sys::fmi2::{fmi2Component, fmi2StatusKind};

use crate::description::{BaseType, ModelDescription};
use crate::error::{Error, Message, Messages, Result, Status};
use crate::ffi::{Component, Fmi2Functions, Fmi2MeFunctions, Library};
pub use crate::ffi::{EventInfo, Interface, State};
use crate::instance::{by_name, calls, common, config, cstring, instance_type, instantiate, typed};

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

config! {
    /// The arguments of [`Instance::instantiate`].
    InstanceConfig(Interface), "The instance name (non-empty for a conforming FMU)." {
        /// The GUID from the model description (`fmuGUID`).
        guid: String,
        /// `fmuResourceLocation`, a `file:` URI, or `None` to pass NULL.
        resource_uri: Option<String>,
    }
}

instance_type! {
    /// One FMI 2.0 instance (`fmi2Component`); `fmi2FreeInstance` on drop.
    Instance(Component, Interface)
}

impl Instance {
    instantiate! {
        /// `fmi2Instantiate` from a loaded library. Without a model description, variables are
        /// addressed by value reference only.
        Library, InstanceConfig, Component,
        token: guid "the GUID", resource: resource_uri "the resource URI", function: |_| "fmi2Instantiate",
    }

    common!(
        Component, Interface, (Fmi2Functions, fmi2Component), enum_as_integer: true,
        fmi2SetDebugLogging, fmi2GetString, fmi2GetFMUstate, fmi2SetFMUstate, fmi2FreeFMUstate,
        fmi2SerializedFMUstateSize, fmi2SerializeFMUstate, fmi2DeSerializeFMUstate,
    );

    calls! {
        enter_initialization_mode: plain fns.fmi2EnterInitializationMode;
        exit_initialization_mode: plain fns.fmi2ExitInitializationMode;
        terminate: plain fns.fmi2Terminate;
        reset: plain fns.fmi2Reset;
        cancel_step: plain fns.fmi2CancelStep;
        enter_event_mode: plain me.fmi2EnterEventMode;
        enter_continuous_time_mode: plain me.fmi2EnterContinuousTimeMode;
        setup_experiment: experiment fns.fmi2SetupExperiment;
        completed_integrator_step: completed me.fmi2CompletedIntegratorStep;
        get_directional_derivative: forward fns.fmi2GetDirectionalDerivative;
        set_time: time me.fmi2SetTime;
        set_continuous_states: put me.fmi2SetContinuousStates;
        get_derivatives: take me.fmi2GetDerivatives;
        get_event_indicators: take me.fmi2GetEventIndicators;
        get_continuous_states: take me.fmi2GetContinuousStates;
        get_nominals_of_continuous_states: take me.fmi2GetNominalsOfContinuousStates;
    }

    typed! {
        get_real / set_real: [f64] fmi2GetReal / fmi2SetReal;
        get_integer / set_integer: [i32] fmi2GetInteger / fmi2SetInteger;
    }

    by_name! {
        get_real_by_name / set_real_by_name: get_real / set_real [f64] Real = 0.0;
        get_integer_by_name / set_integer_by_name: get_integer / set_integer [i32] Integer = 0;
        get_boolean_by_name / set_boolean_by_name: get_boolean / set_boolean [bool] Boolean = false;
    }

    /// The library it runs in.
    pub fn library(&self) -> &Arc<Library> {
        self.comp.library()
    }

    /// `fmi2GetBoolean` into `out`.
    pub fn get_boolean(&self, vr: &[u32], out: &mut [bool]) -> Result<Status> {
        let mut raw = vec![0; out.len()];
        let st = self.call("fmi2GetBoolean", |c| c.h().get("fmi2GetBoolean", c.fns()?.fmi2GetBoolean, vr, &mut raw))?;
        for (o, r) in out.iter_mut().zip(raw) {
            *o = r != 0;
        }
        Ok(st)
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&self, vr: &[u32], v: &[bool]) -> Result<Status> {
        let raw: Vec<_> = v.iter().map(|&b| b as fmi_sys::fmi2::fmi2Boolean).collect();
        self.call("fmi2SetBoolean", |c| c.h().set("fmi2SetBoolean", c.fns()?.fmi2SetBoolean, vr, &raw))
    }

    /// `fmi2SetString`.
    pub fn set_string(&self, vr: &[u32], v: &[&str]) -> Result<Status> {
        let v = v.iter().map(|s| cstring("a string value", s)).collect::<Result<Vec<_>>>()?;
        self.call("fmi2SetString", |c| c.h().set_string("fmi2SetString", c.fns()?.fmi2SetString, vr, &v))
    }

    /// `fmi2GetString` of the String variables `names`.
    pub fn get_string_by_name(&self, names: &[&str]) -> Result<Vec<String>> {
        self.get_string(&self.vrs(names, BaseType::String)?)
    }

    /// `fmi2SetString` of the String variables `names`.
    pub fn set_string_by_name(&self, names: &[&str], v: &[&str]) -> Result<Status> {
        self.set_string(&self.vrs(names, BaseType::String)?, v)
    }

    /// `fmi2DoStep` from `t` over `h`.
    pub fn do_step(&self, t: f64, h: f64, no_set_fmu_state_prior: bool) -> Result<Status> {
        self.call("fmi2DoStep", |c| Ok(c.do_step(t, h, no_set_fmu_state_prior)))
    }

    /// `fmi2GetStatus`.
    pub fn status(&self, kind: StatusKind) -> Result<Status> {
        self.call_with("fmi2GetStatus", |c| Ok(c.get_status(kind.raw())))
    }

    /// `fmi2GetRealStatus`.
    pub fn real_status(&self, kind: StatusKind) -> Result<f64> {
        self.call_with("fmi2GetRealStatus", |c| Ok(c.get_real_status(kind.raw())))
    }

    /// `fmi2GetIntegerStatus`.
    pub fn integer_status(&self, kind: StatusKind) -> Result<i32> {
        self.call_with("fmi2GetIntegerStatus", |c| Ok(c.get_integer_status(kind.raw())))
    }

    /// `fmi2GetBooleanStatus`.
    pub fn boolean_status(&self, kind: StatusKind) -> Result<bool> {
        self.call_with("fmi2GetBooleanStatus", |c| Ok(c.get_boolean_status(kind.raw()))).map(|v| v != 0)
    }

    /// `fmi2GetStringStatus`, the string copied.
    pub fn string_status(&self, kind: StatusKind) -> Result<String> {
        let v = self.call_with("fmi2GetStringStatus", |c| Ok(c.get_string_status(kind.raw())))?;
        v.ok_or(Error::BadString { function: "fmi2GetStringStatus", vr: 0 })
    }

    /// `fmi2GetFMUstate` into a new state.
    pub fn get_state(&self) -> Result<State> {
        let (st, s) = self.call_with("fmi2GetFMUstate", |c| {
            let (st, s) = c.h().get_state(c.fns()?.fmi2GetFMUstate);
            Ok((st, (st, s)))
        })?;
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

    /// `fmi2DeSerializeFMUstate` over `state` (in place).
    pub fn deserialize_state_into(&self, bytes: &[u8], state: &mut State) -> Result<Status> {
        self.call("fmi2DeSerializeFMUstate", |c| {
            c.h().deserialize(c.fns()?.fmi2DeSerializeFMUstate, bytes, Some(state)).map(|r| r.0)
        })
    }

    /// The low-level escape for Model Exchange: the 10 ME functions and the raw component
    /// (same rules as [`Instance::raw`]); an error if the library lacks them.
    pub fn raw_model_exchange(&self) -> Result<(&Fmi2MeFunctions, fmi2Component)> {
        self.comp.raw_me()
    }

    /// `fmi2NewDiscreteStates`: the event info.
    pub fn new_discrete_states(&self) -> Result<EventInfo> {
        self.call_with("fmi2NewDiscreteStates", |c| c.new_discrete_states())
    }
}
