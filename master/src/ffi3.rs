//! The foreign calls of FMI 3.0: the 75 functions of `fmi3Functions.h`
//! resolved with their `fmi-sys` types, the logger callback (FMI 3's is not
//! variadic, so it is a Rust `extern "C"` function), and one instance's
//! calls with their slice arguments checked. Like [`crate::ffi`] for FMI 2,
//! this is the only place the FMI 3 client is unsafe.
#![allow(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

use std::ffi::CStr;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::ptr;
use std::sync::Arc;

use fmi_sys::fmi3::*;

use crate::error::{Message, Result, Status};
use crate::ffi::{emit, fn_table, level, library, lossy, open, Handle, Instantiate, LogSink};

fn_table! {
    /// Every FMI 3.0 function (all 75 of `fmi3Functions.h`), resolved from the library, each
    /// with its `fmi-sys` type: the low-level escape for tests of hostile callers, as
    /// [`Fmi2Functions`](crate::Fmi2Functions) is for FMI 2. Calling these is `unsafe`; the
    /// pointers are valid while the [`Library3`] is loaded; never free an instance of an
    /// [`Instance3`](crate::fmi3::Instance3) through them.
    Fmi3Functions,
    "The names of the 75 FMI 3.0 functions, in the order of `fmi3Functions.h`.",
    FMI3_FUNCTIONS {
    fmi3GetVersion: fmi3GetVersionTYPE,
    fmi3SetDebugLogging: fmi3SetDebugLoggingTYPE,
    fmi3InstantiateModelExchange: fmi3InstantiateModelExchangeTYPE,
    fmi3InstantiateCoSimulation: fmi3InstantiateCoSimulationTYPE,
    fmi3InstantiateScheduledExecution: fmi3InstantiateScheduledExecutionTYPE,
    fmi3FreeInstance: fmi3FreeInstanceTYPE,
    fmi3EnterInitializationMode: fmi3EnterInitializationModeTYPE,
    fmi3ExitInitializationMode: fmi3ExitInitializationModeTYPE,
    fmi3EnterEventMode: fmi3EnterEventModeTYPE,
    fmi3Terminate: fmi3TerminateTYPE,
    fmi3Reset: fmi3ResetTYPE,
    fmi3GetFloat32: fmi3GetFloat32TYPE,
    fmi3GetFloat64: fmi3GetFloat64TYPE,
    fmi3GetInt8: fmi3GetInt8TYPE,
    fmi3GetUInt8: fmi3GetUInt8TYPE,
    fmi3GetInt16: fmi3GetInt16TYPE,
    fmi3GetUInt16: fmi3GetUInt16TYPE,
    fmi3GetInt32: fmi3GetInt32TYPE,
    fmi3GetUInt32: fmi3GetUInt32TYPE,
    fmi3GetInt64: fmi3GetInt64TYPE,
    fmi3GetUInt64: fmi3GetUInt64TYPE,
    fmi3GetBoolean: fmi3GetBooleanTYPE,
    fmi3GetString: fmi3GetStringTYPE,
    fmi3GetBinary: fmi3GetBinaryTYPE,
    fmi3GetClock: fmi3GetClockTYPE,
    fmi3SetFloat32: fmi3SetFloat32TYPE,
    fmi3SetFloat64: fmi3SetFloat64TYPE,
    fmi3SetInt8: fmi3SetInt8TYPE,
    fmi3SetUInt8: fmi3SetUInt8TYPE,
    fmi3SetInt16: fmi3SetInt16TYPE,
    fmi3SetUInt16: fmi3SetUInt16TYPE,
    fmi3SetInt32: fmi3SetInt32TYPE,
    fmi3SetUInt32: fmi3SetUInt32TYPE,
    fmi3SetInt64: fmi3SetInt64TYPE,
    fmi3SetUInt64: fmi3SetUInt64TYPE,
    fmi3SetBoolean: fmi3SetBooleanTYPE,
    fmi3SetString: fmi3SetStringTYPE,
    fmi3SetBinary: fmi3SetBinaryTYPE,
    fmi3SetClock: fmi3SetClockTYPE,
    fmi3GetNumberOfVariableDependencies: fmi3GetNumberOfVariableDependenciesTYPE,
    fmi3GetVariableDependencies: fmi3GetVariableDependenciesTYPE,
    fmi3GetFMUState: fmi3GetFMUStateTYPE,
    fmi3SetFMUState: fmi3SetFMUStateTYPE,
    fmi3FreeFMUState: fmi3FreeFMUStateTYPE,
    fmi3SerializedFMUStateSize: fmi3SerializedFMUStateSizeTYPE,
    fmi3SerializeFMUState: fmi3SerializeFMUStateTYPE,
    fmi3DeserializeFMUState: fmi3DeserializeFMUStateTYPE,
    fmi3GetDirectionalDerivative: fmi3GetDirectionalDerivativeTYPE,
    fmi3GetAdjointDerivative: fmi3GetAdjointDerivativeTYPE,
    fmi3EnterConfigurationMode: fmi3EnterConfigurationModeTYPE,
    fmi3ExitConfigurationMode: fmi3ExitConfigurationModeTYPE,
    fmi3GetIntervalDecimal: fmi3GetIntervalDecimalTYPE,
    fmi3GetIntervalFraction: fmi3GetIntervalFractionTYPE,
    fmi3GetShiftDecimal: fmi3GetShiftDecimalTYPE,
    fmi3GetShiftFraction: fmi3GetShiftFractionTYPE,
    fmi3SetIntervalDecimal: fmi3SetIntervalDecimalTYPE,
    fmi3SetIntervalFraction: fmi3SetIntervalFractionTYPE,
    fmi3SetShiftDecimal: fmi3SetShiftDecimalTYPE,
    fmi3SetShiftFraction: fmi3SetShiftFractionTYPE,
    fmi3EvaluateDiscreteStates: fmi3EvaluateDiscreteStatesTYPE,
    fmi3UpdateDiscreteStates: fmi3UpdateDiscreteStatesTYPE,
    fmi3EnterContinuousTimeMode: fmi3EnterContinuousTimeModeTYPE,
    fmi3CompletedIntegratorStep: fmi3CompletedIntegratorStepTYPE,
    fmi3SetTime: fmi3SetTimeTYPE,
    fmi3SetContinuousStates: fmi3SetContinuousStatesTYPE,
    fmi3GetContinuousStateDerivatives: fmi3GetContinuousStateDerivativesTYPE,
    fmi3GetEventIndicators: fmi3GetEventIndicatorsTYPE,
    fmi3GetContinuousStates: fmi3GetContinuousStatesTYPE,
    fmi3GetNominalsOfContinuousStates: fmi3GetNominalsOfContinuousStatesTYPE,
    fmi3GetNumberOfEventIndicators: fmi3GetNumberOfEventIndicatorsTYPE,
    fmi3GetNumberOfContinuousStates: fmi3GetNumberOfContinuousStatesTYPE,
    fmi3EnterStepMode: fmi3EnterStepModeTYPE,
    fmi3GetOutputDerivatives: fmi3GetOutputDerivativesTYPE,
    fmi3DoStep: fmi3DoStepTYPE,
    fmi3ActivateModelPartition: fmi3ActivateModelPartitionTYPE,
    }
}

library! {
    /// A loaded FMI 3.0 library with all 75 functions resolved.
    Library3(Fmi3Functions, fmi3GetVersion) {}
}

impl Library3 {
    /// Load the library at `path` and resolve all 75 FMI 3.0 functions; a missing one is an
    /// error naming it.
    pub fn load(path: impl AsRef<Path>) -> Result<Arc<Library3>> {
        let path = path.as_ref();
        let lib = open(path)?;
        let fns = Fmi3Functions::resolve(&lib, path)?;
        Ok(Arc::new(Library3 { fns, path: path.to_path_buf(), _lib: lib }))
    }
}

/// The `instanceEnvironment` of one FMI 3 instance: where its messages go.
#[derive(Debug, Default)]
pub(crate) struct Env3 {
    pub(crate) sink: LogSink,
    name: String,
}

/// The `fmi3LogMessageCallback` given to every instance. Never unwinds into C.
unsafe extern "C" fn log_message3(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    message: fmi3String,
) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let text = lossy(message).unwrap_or_else(|| "(the FMU logged a null message)".to_string());
        let m = Message { status: Status::from_raw(status), category: lossy(category).unwrap_or_default(), text };
        if env.is_null() {
            log::log!(level(m.status), "{}", m.text);
            return;
        }
        // SAFETY: a non-null environment is only ever the `Env3` of a live `Component3` (or of
        // an instantiation in progress), kept alive by its `Arc` past every call into the FMU,
        // including fmi3FreeInstance.
        let env = unsafe { &*env.cast::<Env3>() };
        emit(&m, &env.name, module_path!());
        env.sink.push(m);
    }));
}

/// Which FMI 3.0 interface an instance runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface3 {
    /// `fmi3InstantiateCoSimulation`.
    CoSimulation,
    /// `fmi3InstantiateModelExchange`.
    ModelExchange,
}

/// What `fmi3UpdateDiscreteStates` reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscreteStatesUpdate {
    /// `discreteStatesNeedUpdate`: call again before leaving Event Mode.
    pub discrete_states_need_update: bool,
    /// `terminateSimulation`.
    pub terminate_simulation: bool,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_of_continuous_states_changed: bool,
    /// `valuesOfContinuousStatesChanged`.
    pub values_of_continuous_states_changed: bool,
    /// `nextEventTime`, if `nextEventTimeDefined`.
    pub next_event_time: Option<f64>,
}

/// What `fmi3DoStep` reports besides its status.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    /// `eventHandlingNeeded`.
    pub event_handling_needed: bool,
    /// `terminateSimulation`.
    pub terminate_simulation: bool,
    /// `earlyReturn`.
    pub early_return: bool,
    /// `lastSuccessfulTime`.
    pub last_successful_time: f64,
}

/// One live FMI 3.0 instance with its library and environment.
pub(crate) struct Component3 {
    // Declared first: freed before the environment and the library go.
    h: Handle,
    fns: Fmi3Functions,
    env: Arc<Env3>,
    _lib: Arc<Library3>,
}

impl Component3 {
    pub(crate) fn instantiate(
        lib: &Arc<Library3>,
        a: &Instantiate<'_, Interface3>,
    ) -> std::result::Result<Component3, Vec<Message>> {
        let env = Arc::new(Env3 { sink: LogSink::default(), name: a.name.to_string_lossy().into_owned() });
        let env_ptr: fmi3InstanceEnvironment = Arc::as_ptr(&env).cast_mut().cast();
        let log: fmi3LogMessageCallback = Some(log_message3);
        let (name, token, visible, on) = (a.name.as_ptr(), a.token.as_ptr(), a.visible, a.logging_on);
        let resource = a.resource.map_or(ptr::null(), CStr::as_ptr);
        let c = match a.interface {
            // SAFETY: every string is NUL-terminated and lives past the call; the callback has
            // the fmi3LogMessageCallback signature and the environment is `env`, which this
            // instance owns; no event mode, no early return, no intermediate variables (null
            // array of length 0).
            Interface3::CoSimulation => unsafe {
                let cs = lib.fns.fmi3InstantiateCoSimulation;
                cs(name, token, resource, visible, on, false, false, ptr::null(), 0, env_ptr, log, None)
            },
            // SAFETY: as above.
            Interface3::ModelExchange => unsafe {
                (lib.fns.fmi3InstantiateModelExchange)(name, token, resource, visible, on, env_ptr, log)
            },
        };
        if c.is_null() {
            return Err(env.sink.all());
        }
        Ok(Component3 { h: Handle::new(c, lib.fns.fmi3FreeInstance), fns: lib.fns, env, _lib: lib.clone() })
    }

    pub(crate) fn sink(&self) -> &LogSink {
        &self.env.sink
    }

    /// The instance, for the calls both versions share.
    pub(crate) fn h(&self) -> &Handle {
        &self.h
    }

    /// The function table (`fns` and `me` are the same table in FMI 3).
    pub(crate) fn fns(&self) -> Result<&Fmi3Functions> {
        Ok(&self.fns)
    }

    /// The function table, for the Model Exchange calls.
    pub(crate) fn me(&self) -> Result<&Fmi3Functions> {
        Ok(&self.fns)
    }

    pub(crate) fn raw(&self) -> (&Fmi3Functions, fmi3Instance) {
        (&self.fns, self.h.ptr())
    }

    pub(crate) fn do_step(&self, t: f64, h: f64, no_set_prior: bool) -> (Status, StepResult) {
        let mut r = StepResult { last_successful_time: f64::NAN, ..Default::default() };
        // SAFETY: live instance; the four outputs are writable.
        let st = Status::from_raw(unsafe {
            (self.fns.fmi3DoStep)(
                self.h.ptr(),
                t,
                h,
                no_set_prior,
                &mut r.event_handling_needed,
                &mut r.terminate_simulation,
                &mut r.early_return,
                &mut r.last_successful_time,
            )
        });
        (st, r)
    }

    pub(crate) fn update_discrete_states(&self) -> (Status, DiscreteStatesUpdate) {
        let mut u = DiscreteStatesUpdate::default();
        let (mut defined, mut next) = (false, 0.0);
        // SAFETY: live instance; all six outputs are writable.
        let st = Status::from_raw(unsafe {
            (self.fns.fmi3UpdateDiscreteStates)(
                self.h.ptr(),
                &mut u.discrete_states_need_update,
                &mut u.terminate_simulation,
                &mut u.nominals_of_continuous_states_changed,
                &mut u.values_of_continuous_states_changed,
                &mut defined,
                &mut next,
            )
        });
        u.next_event_time = defined.then_some(next);
        (st, u)
    }
}
