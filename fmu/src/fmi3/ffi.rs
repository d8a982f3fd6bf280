//! Every FMI 3.0 `extern "C"` symbol: the 75 functions of `fmi3Functions.h`.
//!
//! A child of the crate's `ffi` module (declared there with `#[path]`): it
//! uses the same handle registry, the same `catch_unwind` wrapper and the same
//! pointer checks as the FMI 2 functions, and calls the same
//! [`Instance`] methods. A handle is accepted only by the functions of the
//! version that created it. What this file adds is the FMI 3 call sequence
//! ([`Func3::mask`]), FMI 3's signatures and out-arguments, and the answers
//! for capabilities the FMU does not have (clocks, scheduled execution,
//! configuration mode, event mode in Co-Simulation, early return, output
//! derivatives): `fmi3Error` with a logged message.

use std::ffi::c_char;
use std::mem::MaybeUninit;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use fmi_sys::fmi3::*;

use super::{
    c_text, debug_logging, handle_of, no_variables, on_component, one, out_slice, product, register, slice,
    state_calls, string, value_args, with_component, Api, CArray, Env, StateNames, ValuesBody,
};
use crate::error::FmuError;
use crate::fmi3::{instantiation_token, rename, Func3, Kind};
use crate::instance::{Category, Instance, Mode, Status, N_EVENT_INDICATORS, N_STATES};
use crate::vars;
use spherebot_plant::names::TIME_VR;

const ERROR: fmi3Status = fmi3Status_fmi3Error;

/// Call the master's FMI 3 logger with the message in FMI 3's words.
pub(super) fn emit(logger: fmi3LogMessageCallback, env: Env, status: Status, category: &str, text: &str) {
    if let Some(log) = logger {
        let cat = c_text(category);
        let msg = c_text(&rename(text));
        // SAFETY: the logger is the master's callback with the fmi3LogMessageCallback signature; both
        // strings are valid NUL-terminated C strings that outlive the call.
        unsafe { log(env.0, status as fmi3Status, cat.as_ptr(), msg.as_ptr()) };
    }
}

/// Run `f` on the FMI 3 instance behind `c` (an FMI 2 handle, a foreign or
/// freed one gets fmi3Error), inside the FMI 2 layer's `catch_unwind` and
/// locking.
fn with3(c: fmi3Instance, fname: &'static str, f: impl FnOnce(&mut Instance, Kind) -> Status) -> fmi3Status {
    let st = on_component(c, |comp| {
        let Some(comp) = comp else {
            return ERROR;
        };
        let Api::Fmi3(_, kind) = comp.api else {
            return ERROR;
        };
        with_component(comp, fname, |inst| f(inst, kind))
    });
    // fmi2Pending has no FMI 3 counterpart (and is never returned: no asynchronous steps).
    if st > fmi3Status_fmi3Fatal {
        ERROR
    } else {
        st
    }
}

/// Check the FMI 3 call sequence: `Err(status)` (logged) if `f` is illegal now.
fn guard(inst: &mut Instance, f: Func3, fname: &'static str) -> Result<(), Status> {
    inst.log(Status::Ok, Category::Calls, fname);
    if inst.poisoned && !f.allowed_when_poisoned() {
        return Err(inst.fail(FmuError::Poisoned { func: fname }));
    }
    if f.mask() & (inst.core.mode as u16) == 0 {
        return Err(inst.fail(FmuError::IllegalCall { func: fname, mode: inst.core.mode }));
    }
    Ok(())
}

/// [`with3`] after the FMI 3 call-sequence check of `f`.
fn guarded(
    c: fmi3Instance,
    fname: &'static str,
    f: Func3,
    body: impl FnOnce(&mut Instance, Kind) -> Status,
) -> fmi3Status {
    with3(c, fname, |inst, kind| guard(inst, f, fname).map_or_else(|s| s, |()| body(inst, kind)))
}

/// [`guarded`] for a Model Exchange function: a Co-Simulation instance gets fmi3Error.
fn me_guarded(
    c: fmi3Instance,
    fname: &'static str,
    f: Func3,
    body: impl FnOnce(&mut Instance, Kind) -> Status,
) -> fmi3Status {
    with3(c, fname, |inst, kind| me_guard(inst, kind, f, fname).map_or_else(|s| s, |()| body(inst, kind)))
}

/// `nValues` must equal `nValueReferences`: every variable is a scalar.
fn scalars(inst: &mut Instance, nvr: usize, n_values: usize, fname: &'static str) -> Result<(), Status> {
    if n_values == nvr {
        Ok(())
    } else {
        Err(inst.fail(FmuError::BadArgument {
            func: fname,
            name: "nValues",
            value: n_values as f64,
            bound: format!("must equal nValueReferences = {nvr} (every variable of this FMU is a scalar)"),
        }))
    }
}

/// `time` is the independent variable: never written with fmi3SetFloat64.
fn no_time(inst: &mut Instance, vrs: &[u32], fname: &'static str) -> Result<(), Status> {
    if vrs.contains(&TIME_VR) {
        Err(inst.fail(FmuError::Unsupported {
            func: fname,
            why: "value reference 900 is the independent variable time: it can be read but not set (the importer \
                  gives it with fmi3DoStep and fmi3SetTime)",
        }))
    } else {
        Ok(())
    }
}

/// The answer of a function of a capability the FMU does not have.
fn unsupported(c: fmi3Instance, fname: &'static str, why: &'static str) -> fmi3Status {
    guarded(c, fname, Func3::Unsupported, |inst, _| inst.fail(FmuError::Unsupported { func: fname, why }))
}

/// Generates the functions of capabilities the FMU does not have: each
/// answers fmi3Error, logged with why.
macro_rules! unsupported_functions {
    ($($(#[doc = $doc:literal])* $name:ident($($arg:ident: $t:ty),*) => $why:expr;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        /// None: `instance` is only looked up; no other argument is read or written.
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $($arg: $t),*) -> fmi3Status {
            unsupported(instance, stringify!($name), $why)
        }
    )*};
}

/// Generates the clock functions: [`unsupported_functions!`] with the clocks'
/// value references before each function's own arguments.
macro_rules! clock_functions {
    ($($name:ident($($arg:ident: $t:ty),*);)*) => {
        unsupported_functions! {$(
            /// No clocks: fmi3Error.
            $name(_valueReferences: *const fmi3ValueReference, _nValueReferences: usize, $($arg: $t),*) => NO_CLOCKS;
        )*}
    };
}

/// Generates FMI 3 functions that run `$body` on their instance after the
/// call-sequence check (`guarded`, or `me_guarded` for a Model Exchange
/// function), with `$f` the function's name. `$instance` names the instance
/// argument, the other arguments follow it.
macro_rules! guarded_functions {
    ($($(#[doc = $doc:literal])* $name:ident($instance:ident $(, $arg:ident: $t:ty)*) => $guarded:ident($func:ident), |$inst:ident, $f:ident| $body:expr;)*) => {$(
        $(#[doc = $doc])*
        #[no_mangle]
        pub unsafe extern "C" fn $name($instance: fmi3Instance $(, $arg: $t)*) -> fmi3Status {
            let $f = stringify!($name);
            $guarded($instance, $f, Func3::$func, |$inst, _| $body)
        }
    )*};
}

/// The out-arguments `$p`, each checked for null and alignment in turn and
/// named after its variable: the first error.
macro_rules! out_args {
    ($f:expr; $($p:ident),+) => {
        Ok(())$(.and_then(|()| one($p, $f, stringify!($p))))+
    };
}

/// The answer of a Model Exchange function called on a Co-Simulation instance.
fn model_exchange_only(inst: &mut Instance, kind: Kind, fname: &'static str) -> Result<(), Status> {
    match kind {
        Kind::ModelExchange => Ok(()),
        Kind::CoSimulation => Err(inst.fail(FmuError::Unsupported {
            func: fname,
            why: "a Model Exchange function, and this instance was made by fmi3InstantiateCoSimulation \
                  (hasEventMode=false)",
        })),
    }
}

// The signatures, checked against fmi-sys's bindings of fmi3Functions.h at compile time.
fmi3_functions!(check_signatures);

// ---------------------------------------------------------------------------
// Inquire version, logging, instantiation
// ---------------------------------------------------------------------------

/// Returns `"3.0"`.
///
/// # Safety
/// None: no arguments.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

guarded_functions! {
    /// Switch log categories on or off (errors are always logged).
    ///
    /// # Safety
    /// `categories` points to `n` pointers, each null or a valid C string, when non-null and `n > 0`.
    fmi3SetDebugLogging(
        instance,
        loggingOn: fmi3Boolean,
        nCategories: usize,
        categories: *const fmi3String
    ) => guarded(SetDebugLogging), |inst, f| {
        // SAFETY: `categories` per this function's contract.
        unsafe { debug_logging(inst, loggingOn, nCategories, categories, f) }
    };
}

/// Create an FMI 3 instance of `kind`; NULL (with the reason logged) on a
/// token mismatch or a missing or empty name.
///
/// # Safety
/// String arguments are null or valid C strings.
unsafe fn instantiate(
    kind: Kind,
    fname: &'static str,
    [instanceName, instantiationToken, resourcePath]: [fmi3String; 3],
    loggingOn: fmi3Boolean,
    (env, logMessage): (fmi3InstanceEnvironment, fmi3LogMessageCallback),
) -> fmi3Instance {
    let env = Env(env);
    // SAFETY: null or valid C strings per the contract; all are copied.
    let (name, token, resources) = unsafe { (string(instanceName), string(instantiationToken), string(resourcePath)) };
    let fail = |text: String| {
        emit(logMessage, env, Status::Error, Category::Error.name(), &text);
        ptr::null_mut()
    };
    let Some(name) = name.filter(|n| !n.is_empty()) else {
        return fail(format!("{fname}: instanceName is a null pointer or empty"));
    };
    let Some(token) = token else {
        return fail(format!("{fname}: instantiationToken is a null pointer"));
    };
    let expected = instantiation_token();
    if token != expected {
        return fail(format!(
            "{fname}: instantiationToken mismatch: got \"{token}\", this binary is \"{expected}\" (the \
             modelDescription.xml does not belong to this binary)"
        ));
    }
    // The FMI 2 GUID is this binary's own: the shared instance logic is created as for FMI 2.
    match Instance::new(&name, &vars::guid(), kind, resources.as_deref(), loggingOn) {
        Ok(inst) => register(inst, Api::Fmi3(logMessage, kind), env, c_text(&name)),
        Err(e) => fail(e.to_string()),
    }
}

/// Create a Model Exchange instance.
///
/// # Safety
/// String arguments are null or valid C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    const F: &str = "fmi3InstantiateModelExchange";
    let (strings, logger) = ([instanceName, instantiationToken, resourcePath], (instanceEnvironment, logMessage));
    // SAFETY: the strings per this function's contract.
    let r =
        catch_unwind(AssertUnwindSafe(|| unsafe { instantiate(Kind::ModelExchange, F, strings, loggingOn, logger) }));
    r.unwrap_or(ptr::null_mut())
}

/// Create a Co-Simulation instance. `eventModeUsed` must be false
/// (hasEventMode=false); `earlyReturnAllowed` and the required intermediate
/// variables are accepted and unused (the FMU never returns early and
/// provides no intermediate update).
///
/// # Safety
/// String arguments are null or valid C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    _earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    _nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    const F: &str = "fmi3InstantiateCoSimulation";
    let r = catch_unwind(AssertUnwindSafe(|| {
        if eventModeUsed {
            let text = format!(
                "{F}: eventModeUsed must be false: the FMU has no event mode in Co-Simulation (hasEventMode=false)"
            );
            emit(logMessage, Env(instanceEnvironment), Status::Error, Category::Error.name(), &text);
            return ptr::null_mut();
        }
        let strings = [instanceName, instantiationToken, resourcePath];
        // SAFETY: the strings per this function's contract.
        unsafe { instantiate(Kind::CoSimulation, F, strings, loggingOn, (instanceEnvironment, logMessage)) }
    }));
    r.unwrap_or(ptr::null_mut())
}

/// Not supported (no ScheduledExecution interface): NULL, with the reason logged.
///
/// # Safety
/// None: no pointer is dereferenced; the logger is only called.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let text = "fmi3InstantiateScheduledExecution: not supported: the FMU has no ScheduledExecution \
                    interface (it declares ModelExchange and CoSimulation)";
        emit(logMessage, Env(instanceEnvironment), Status::Error, Category::Error.name(), text);
    }));
    ptr::null_mut()
}

/// Free an instance and every FMU state it made (NULL, an unknown handle, an
/// FMI 2 handle and a second free are no-ops).
///
/// # Safety
/// None: `instance` is only looked up, never dereferenced.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    super::free_instance(instance, "fmi3FreeInstance", |api| matches!(api, Api::Fmi3(..)));
}

// ---------------------------------------------------------------------------
// Initialization, termination, reset
// ---------------------------------------------------------------------------

guarded_functions! {
    /// Fix tolerance, start and stop time, and enter Initialization Mode (the
    /// plant is built from the parameters).
    ///
    /// # Safety
    /// None: `instance` is only looked up, never dereferenced.
    fmi3EnterInitializationMode(
        instance,
        toleranceDefined: fmi3Boolean,
        tolerance: fmi3Float64,
        startTime: fmi3Float64,
        stopTimeDefined: fmi3Boolean,
        stopTime: fmi3Float64
    ) => guarded(EnterInitializationMode), |inst, f| {
        let st = inst.setup_experiment(
            toleranceDefined.then_some(tolerance),
            startTime,
            stopTimeDefined.then_some(stopTime),
        );
        if st != Status::Ok {
            return st;
        }
        inst.enter_initialization_mode()
    };
    /// Leave Initialization Mode: Co-Simulation goes to Step Mode.
    ///
    /// # Safety
    /// None: `instance` is only looked up, never dereferenced.
    fmi3ExitInitializationMode(instance) => guarded(ExitInitializationMode), |inst, f| {
        // Co-Simulation goes to Step Mode, Model Exchange to Event Mode (the shared logic decides).
        inst.exit_initialization_mode()
    };
}

guarded_functions! {
    /// Terminate.
    ///
    /// # Safety
    /// None: `instance` is only looked up, never dereferenced.
    fmi3Terminate(instance) => guarded(Terminate), |inst, f| inst.terminate();
    /// Back to Instantiated with every start value (clears a poisoned instance).
    ///
    /// # Safety
    /// None: `instance` is only looked up, never dereferenced.
    fmi3Reset(instance) => guarded(Reset), |inst, f| inst.reset();
}

// ---------------------------------------------------------------------------
// Getting and setting variable values
// ---------------------------------------------------------------------------

/// The body of every getter and setter: the call sequence, one value per
/// reference, then `body` reads the variables into `values` or applies them;
/// for a type without variables (`None`) `values` is never read or written,
/// only checked for null: fmi3OK for no value references, otherwise fmi3Error
/// naming the first.
///
/// # Safety
/// `vr` points to `nvr` values and `values` to `n_values` values (writable places for a getter)
/// when non-null.
unsafe fn get_or_set<'a, P: CArray<'a>>(
    instance: fmi3Instance,
    fname: &'static str,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: P,
    n_values: usize,
    body: Option<ValuesBody<'a, P>>,
) -> fmi3Status {
    const NAMES: (&str, &str) = ("valueReferences", "values");
    guarded(instance, fname, if P::GET { Func3::GetValues } else { Func3::SetValues }, |inst, _| {
        if let Err(s) = scalars(inst, nvr, n_values, fname) {
            return s;
        }
        let Some(body) = body else {
            // SAFETY: `vr` holds `nvr` elements when non-null, per the contract.
            return unsafe { no_variables(inst, (vr, nvr), values, fname, NAMES) };
        };
        // SAFETY: arrays of `nvr` elements when non-null, per the contract (`n_values` is equal).
        match unsafe { value_args(vr, nvr, values, n_values, fname, NAMES) } {
            Ok((v, x)) => body(inst, v, x),
            Err(e) => inst.fail(e),
        }
    })
}

/// fmi3GetFloat64's reading. `time` reads the instance's current time
/// (CS: after the last fmi3DoStep; ME: the last fmi3SetTime), wherever a
/// get is legal; only setting it is forbidden.
fn get_float64(inst: &mut Instance, vrs: &[u32], out: &mut [MaybeUninit<f64>]) -> Status {
    if !vrs.contains(&TIME_VR) {
        return inst.get_real(vrs, out);
    }
    let others: Vec<u32> = vrs.iter().copied().filter(|vr| *vr != TIME_VR).collect();
    let mut values = vec![MaybeUninit::uninit(); others.len()];
    let mut time = MaybeUninit::uninit();
    for st in [inst.get_real(&others, &mut values), inst.get_time("fmi3GetFloat64", &mut time)] {
        if st != Status::Ok {
            return st;
        }
    }
    // SAFETY: get_time returned OK, so it wrote `time`.
    let time = unsafe { time.assume_init() };
    let mut values = values.into_iter();
    for (vr, o) in vrs.iter().zip(out) {
        let v = match *vr {
            TIME_VR => time,
            // SAFETY: get_real returned OK, so it wrote every one of `values`.
            _ => unsafe { values.next().expect("one value per other reference").assume_init() },
        };
        o.write(v);
    }
    Status::Ok
}

/// fmi3SetFloat64's applying: never of `time`.
fn set_float64(inst: &mut Instance, vrs: &[u32], vals: &[f64]) -> Status {
    no_time(inst, vrs, "fmi3SetFloat64").map_or_else(|s| s, |()| inst.set_real(vrs, vals))
}

/// Generates the getters and setters: each hands its arguments to its body
/// (with the instance's reading or applying, for the types with variables).
macro_rules! value_functions {
    ($($(#[doc = $doc:literal])* $name:ident($values:ty) => $body:expr;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        /// `valueReferences` points to `nValueReferences` values and `values` to `nValues` values
        /// (writable places for a getter) when non-null.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: $values,
            nValues: usize,
        ) -> fmi3Status {
            // SAFETY: the arrays per this function's contract.
            unsafe { get_or_set(instance, stringify!($name), valueReferences, nValueReferences, values, nValues, $body) }
        }
    )*};
}

value_functions! {
    /// Read Float64 variables into `values` (only written, so it may be uninitialised).
    fmi3GetFloat64(*mut fmi3Float64) => Some(get_float64);
    /// Set Float64 variables; non-finite values are refused (nothing is applied).
    fmi3SetFloat64(*const fmi3Float64) => Some(set_float64);
    /// Read Int32 variables (`integrator`) into `values` (only written).
    fmi3GetInt32(*mut fmi3Int32) => Some(Instance::get_integer);
    /// Set Int32 variables (`integrator`).
    fmi3SetInt32(*const fmi3Int32) => Some(Instance::set_integer);
}

/// Generates the getters and setters of the types the FMU has no variables of.
macro_rules! no_variables_of_type {
    ($($get:ident, $set:ident, $t:ty;)*) => {$(
        value_functions! {
            /// No variables of this type: fmi3OK for none, fmi3Error otherwise (`values` is never written).
            $get(*mut $t) => None;
            /// No variables of this type: fmi3OK for none, fmi3Error otherwise (`values` is never read).
            $set(*const $t) => None;
        }
    )*};
}

no_variables_of_type! {
    fmi3GetFloat32, fmi3SetFloat32, fmi3Float32;
    fmi3GetInt8, fmi3SetInt8, fmi3Int8;
    fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8;
    fmi3GetInt16, fmi3SetInt16, fmi3Int16;
    fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16;
    fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32;
    fmi3GetInt64, fmi3SetInt64, fmi3Int64;
    fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64;
    fmi3GetBoolean, fmi3SetBoolean, fmi3Boolean;
    fmi3GetString, fmi3SetString, fmi3String;
}

/// No Binary variables: fmi3OK for none, fmi3Error otherwise (nothing is written).
///
/// # Safety
/// `valueReferences` points to `nValueReferences` values when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *mut usize,
    values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: per this function's contract.
    unsafe { get_or_set(instance, "fmi3GetBinary", valueReferences, nValueReferences, values, nValues, None) }
}

/// No Binary variables: fmi3OK for none, fmi3Error otherwise (nothing is read).
///
/// # Safety
/// `valueReferences` points to `nValueReferences` values when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *const usize,
    values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: per this function's contract.
    unsafe { get_or_set(instance, "fmi3SetBinary", valueReferences, nValueReferences, values, nValues, None) }
}

const NO_CLOCKS: &str = "the FMU has no clocks";

clock_functions! {
    fmi3GetClock(_values: *mut fmi3Clock);
    fmi3SetClock(_values: *const fmi3Clock);
}

// ---------------------------------------------------------------------------
// Variable dependencies
// ---------------------------------------------------------------------------

const NO_PER_ELEMENT: &str =
    "providesPerElementDependencies=false: the dependencies are those of modelDescription.xml's ModelStructure";

unsupported_functions! {
    /// Not provided (providesPerElementDependencies=false): fmi3Error.
    fmi3GetNumberOfVariableDependencies(
        _valueReference: fmi3ValueReference, _nDependencies: *mut usize
    ) => NO_PER_ELEMENT;
    /// Not provided (providesPerElementDependencies=false): fmi3Error.
    fmi3GetVariableDependencies(
        _dependent: fmi3ValueReference, _elementIndicesOfDependent: *mut usize, _independents: *mut fmi3ValueReference,
        _elementIndicesOfIndependents: *mut usize, _dependencyKinds: *mut fmi3DependencyKind, _nDependencies: usize
    ) => NO_PER_ELEMENT;
}

// ---------------------------------------------------------------------------
// FMU state: the same handles and the same versioned bytes as FMI 2
// ---------------------------------------------------------------------------

const NAMES: StateNames = StateNames { arg: "FMUState", deref: "*FMUState" };

guarded_functions! {
    /// Save the FMU state (overwrites `*FMUState` in place when it is a live state).
    ///
    /// # Safety
    /// `FMUState` is null or points to a readable and writable `fmi3FMUState` variable.
    fmi3GetFMUState(instance, FMUState: *mut fmi3FMUState) => guarded(FmuState), |inst, f| {
        // SAFETY: `FMUState` per this function's contract.
        unsafe { state_calls::save(inst, handle_of(instance), FMUState, (f, NAMES), Instance::get_state) }
    };
    /// Restore a saved FMU state.
    ///
    /// # Safety
    /// None: `instance` and `FMUState` are only looked up, never dereferenced.
    fmi3SetFMUState(
        instance,
        FMUState: fmi3FMUState
    ) => guarded(FmuState), |inst, f| state_calls::set(inst, FMUState, f, NAMES);
    /// Free a saved FMU state and null the pointer (a null state is a no-op).
    ///
    /// # Safety
    /// `FMUState` is null or points to a readable and writable `fmi3FMUState` variable.
    fmi3FreeFMUState(instance, FMUState: *mut fmi3FMUState) => guarded(FmuState), |inst, f| {
        // SAFETY: `FMUState` per this function's contract.
        unsafe { state_calls::free(inst, FMUState, f, NAMES) }
    };
    /// Bytes needed to serialize `FMUState`.
    ///
    /// # Safety
    /// `size` is null or points to a writable `size_t`.
    fmi3SerializedFMUStateSize(instance, FMUState: fmi3FMUState, size: *mut usize) => guarded(FmuState), |inst, f| {
        // SAFETY: `size` per this function's contract.
        unsafe { state_calls::size(inst, FMUState, size, f, NAMES) }
    };
    /// Serialize `FMUState` into the buffer of `size` bytes (only written).
    ///
    /// # Safety
    /// `serializedState` is null or points to `size` writable bytes.
    fmi3SerializeFMUState(
        instance,
        FMUState: fmi3FMUState,
        serializedState: *mut fmi3Byte,
        size: usize
    ) => guarded(FmuState), |inst, f| {
        // SAFETY: `serializedState` per this function's contract.
        unsafe { state_calls::serialize(inst, FMUState, serializedState, size, f, NAMES) }
    };
    /// Rebuild a state from bytes (versioned and checksummed: foreign, truncated
    /// or corrupted buffers are refused). FMI 2 and FMI 3 instances read each
    /// other's bytes.
    ///
    /// # Safety
    /// `serializedState` is null or points to `size` readable bytes; `FMUState` is null or points
    /// to a readable and writable `fmi3FMUState` variable.
    fmi3DeserializeFMUState(
        instance,
        serializedState: *const fmi3Byte,
        size: usize,
        FMUState: *mut fmi3FMUState
    ) => guarded(FmuState), |inst, f| {
        // SAFETY: `serializedState` and `FMUState` per this function's contract.
        unsafe {
            state_calls::save(inst, handle_of(instance), FMUState, (f, NAMES), |inst| {
                state_calls::deserialize(inst, (serializedState, size), f)
            })
        }
    };
}

// ---------------------------------------------------------------------------
// Partial derivatives
// ---------------------------------------------------------------------------

/// Generates the two derivative products of FMI 3: each checks its arrays
/// and hands them to its instance method.
macro_rules! derivative_functions {
    ($($(#[doc = $doc:literal])* $name:ident => $method:ident;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        /// Each array is null or holds its stated number of elements (`sensitivity` writable).
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            unknowns: *const fmi3ValueReference,
            nUnknowns: usize,
            knowns: *const fmi3ValueReference,
            nKnowns: usize,
            seed: *const fmi3Float64,
            nSeed: usize,
            sensitivity: *mut fmi3Float64,
            nSensitivity: usize,
        ) -> fmi3Status {
            const F: &str = stringify!($name);
            guarded(instance, F, Func3::DirectionalDerivative, |inst, _| {
                let names = ["unknowns", "knowns", "seed", "sensitivity"];
                // SAFETY: each array holds its stated number of elements when non-null, per the contract.
                match unsafe { product(F, names, (unknowns, nUnknowns), (knowns, nKnowns), (seed, nSeed), (sensitivity, nSensitivity)) } {
                    Ok(p) => inst.$method(F, p),
                    Err(e) => inst.fail(e),
                }
            })
        }
    )*};
}

derivative_functions! {
    /// J·seed: the directional derivative of the unknowns (outputs, state
    /// derivatives, states) with respect to the knowns (continuous states,
    /// inputs), exact (forward-mode automatic differentiation of the plant's
    /// equations; `Instance::directional_derivative`). `nSeed` = `nKnowns`,
    /// `nSensitivity` = `nUnknowns`.
    fmi3GetDirectionalDerivative => directional;
    /// seedᵀ·J: the adjoint derivative of the unknowns with respect to the
    /// knowns, exact (`Instance::adjoint_derivative`). `nSeed` = `nUnknowns`,
    /// `nSensitivity` = `nKnowns`.
    fmi3GetAdjointDerivative => adjoint;
}

// ---------------------------------------------------------------------------
// Configuration mode and clocks: not supported
// ---------------------------------------------------------------------------

const NO_STRUCTURAL: &str = "the FMU has no structural parameters";

unsupported_functions! {
    /// No structural parameters: fmi3Error.
    fmi3EnterConfigurationMode() => NO_STRUCTURAL;
    /// No structural parameters: fmi3Error.
    fmi3ExitConfigurationMode() => NO_STRUCTURAL;
}

clock_functions! {
    fmi3GetIntervalDecimal(_intervals: *mut fmi3Float64, _qualifiers: *mut fmi3IntervalQualifier);
    fmi3GetIntervalFraction(
        _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64, _qualifiers: *mut fmi3IntervalQualifier
    );
    fmi3GetShiftDecimal(_shifts: *mut fmi3Float64);
    fmi3GetShiftFraction(_counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64);
    fmi3SetIntervalDecimal(_intervals: *const fmi3Float64);
    fmi3SetIntervalFraction(_counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64);
    fmi3SetShiftDecimal(_shifts: *const fmi3Float64);
    fmi3SetShiftFraction(_counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64);
}

unsupported_functions! {
    /// Not provided (providesEvaluateDiscreteStates=false): fmi3Error.
    fmi3EvaluateDiscreteStates() => "providesEvaluateDiscreteStates=false";
    /// No clocks, no scheduled execution: fmi3Error.
    fmi3ActivateModelPartition(
        _clockReference: fmi3ValueReference, _activationTime: fmi3Float64
    ) => "the FMU has no ScheduledExecution interface and no clocks";
}

// ---------------------------------------------------------------------------
// Model Exchange
// ---------------------------------------------------------------------------

/// Check the FMI 3 call sequence and that the instance is Model Exchange.
fn me_guard(inst: &mut Instance, kind: Kind, f: Func3, fname: &'static str) -> Result<(), Status> {
    model_exchange_only(inst, kind, fname)?;
    guard(inst, f, fname)
}

guarded_functions! {
    /// Enter Event Mode (Model Exchange).
    ///
    /// # Safety
    /// None: `instance` is only looked up, never dereferenced.
    fmi3EnterEventMode(instance) => me_guarded(EnterEventMode), |inst, f| inst.enter_event_mode(f);
    /// Enter Continuous-Time Mode (Model Exchange).
    ///
    /// # Safety
    /// None: `instance` is only looked up, never dereferenced.
    fmi3EnterContinuousTimeMode(instance) => me_guarded(EnterContinuousTimeMode), |inst, f| inst.enter_continuous_time_mode(f);
}

guarded_functions! {
    /// Event iteration in Event Mode (Model Exchange): the Euler outputs' branch
    /// and windings advance and the quaternion is renormalised when its norm
    /// drifted (then `valuesOfContinuousStatesChanged`); one iteration settles
    /// it. The out-arguments are written when the status is OK or Warning.
    ///
    /// # Safety
    /// Each pointer is null or points to a writable value of its type.
    fmi3UpdateDiscreteStates(
        instance, discreteStatesNeedUpdate: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean,
        nominalsOfContinuousStatesChanged: *mut fmi3Boolean, valuesOfContinuousStatesChanged: *mut fmi3Boolean,
        nextEventTimeDefined: *mut fmi3Boolean, nextEventTime: *mut fmi3Float64
    ) => me_guarded(UpdateDiscreteStates), |inst, f| {
        let checked = out_args!(
            f;
            discreteStatesNeedUpdate,
            terminateSimulation,
            nominalsOfContinuousStatesChanged,
            valuesOfContinuousStatesChanged,
            nextEventTimeDefined,
            nextEventTime
        );
        if let Err(e) = checked {
            return inst.fail(e);
        }
        let (st, info) = inst.new_discrete_states(f);
        if st <= Status::Warning {
            // SAFETY: each pointer is non-null and aligned (checked) and writable per the contract.
            unsafe {
                discreteStatesNeedUpdate.write(info.new_discrete_states_needed);
                terminateSimulation.write(info.terminate_simulation);
                nominalsOfContinuousStatesChanged.write(info.nominals_of_continuous_states_changed);
                valuesOfContinuousStatesChanged.write(info.values_of_continuous_states_changed);
                nextEventTimeDefined.write(info.next_event_time_defined);
                nextEventTime.write(info.next_event_time);
            }
        }
        st
    };
}

guarded_functions! {
    /// An integrator step was completed (Model Exchange): the discrete states
    /// advance, the contact is checked (a violation is a warning), and Event
    /// Mode is asked for when the quaternion's norm drifted. The out-arguments
    /// are written when the status is OK or Warning.
    ///
    /// # Safety
    /// Each pointer is null or points to a writable `fmi3Boolean`.
    fmi3CompletedIntegratorStep(
        instance, noSetFMUStatePriorToCurrentPoint: fmi3Boolean, enterEventMode: *mut fmi3Boolean,
        terminateSimulation: *mut fmi3Boolean
    ) => me_guarded(CompletedIntegratorStep), |inst, f| {
        let checked = out_args!(f; enterEventMode, terminateSimulation);
        if let Err(e) = checked {
            return inst.fail(e);
        }
        let (st, ev) = inst.completed_integrator_step(f, noSetFMUStatePriorToCurrentPoint);
        if st <= Status::Warning {
            // SAFETY: both pointers are non-null and aligned (checked) and writable per the contract.
            unsafe {
                enterEventMode.write(ev.enter_event_mode);
                terminateSimulation.write(ev.terminate_simulation);
            }
        }
        st
    };
}

guarded_functions! {
    /// Set the independent variable (Model Exchange).
    ///
    /// # Safety
    /// None: `instance` is only looked up, never dereferenced.
    fmi3SetTime(instance, time: fmi3Float64) => me_guarded(SetTime), |inst, f| inst.set_time(f, time);
    /// Set the 13 continuous states (Model Exchange); non-finite values or a
    /// zero quaternion are refused (nothing is applied).
    ///
    /// # Safety
    /// `continuousStates` is null or holds `nContinuousStates` values.
    fmi3SetContinuousStates(
        instance,
        continuousStates: *const fmi3Float64,
        nContinuousStates: usize
    ) => me_guarded(SetContinuousStates), |inst, f| {
        // SAFETY: `nContinuousStates` values when non-null, per the contract.
        match unsafe { slice(continuousStates, nContinuousStates, f, "continuousStates") } {
            Ok(x) => inst.set_continuous_states(f, x),
            Err(e) => inst.fail(e),
        }
    };
}

/// Generates the Model Exchange getters of an array of `n` values.
macro_rules! me_array_getter {
    ($($(#[doc = $doc:literal])* $name:ident, $arg:ident, $n:ident, $f:expr, $method:ident;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        #[doc = concat!("`", stringify!($arg), "` is null or holds `", stringify!($n), "` writable places.")]
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $arg: *mut fmi3Float64, $n: usize) -> fmi3Status {
            const F: &str = stringify!($name);
            me_guarded(instance, F, $f, |inst, _| {
                // SAFETY: writable places per the contract; only written.
                match unsafe { out_slice($arg, $n, F, stringify!($arg)) } {
                    Ok(out) => inst.$method(F, out),
                    Err(e) => inst.fail(e),
                }
            })
        }
    )*};
}

me_array_getter! {
    /// The state derivatives at the current state and inputs (Model Exchange): the plant's own equations.
    fmi3GetContinuousStateDerivatives, derivatives, nContinuousStates, Func3::GetContinuousStateDerivatives, get_derivatives;
    /// The event indicators (Model Exchange): there are none, so only an empty array is accepted.
    fmi3GetEventIndicators, eventIndicators, nEventIndicators, Func3::GetContinuousStates, get_event_indicators;
    /// The 13 continuous states (Model Exchange).
    fmi3GetContinuousStates, continuousStates, nContinuousStates, Func3::GetContinuousStates, get_continuous_states;
    /// The nominals of the continuous states (Model Exchange).
    fmi3GetNominalsOfContinuousStates, nominals, nContinuousStates, Func3::GetNominalsOfContinuousStates, get_nominals_of_continuous_states;
}

/// Write a count through the importer's pointer (Model Exchange).
///
/// # Safety
/// `p` is null or points to a writable `size_t`.
unsafe fn count(instance: fmi3Instance, fname: &'static str, p: *mut usize, n: usize) -> fmi3Status {
    me_guarded(instance, fname, Func3::GetNumbers, |inst, _| {
        if let Err(e) = one(p, fname, "the count") {
            return inst.fail(e);
        }
        // SAFETY: non-null and aligned (checked), writable per the contract.
        unsafe { p.write(n) };
        Status::Ok
    })
}

/// The number of event indicators: 0 (Model Exchange).
///
/// # Safety
/// `nEventIndicators` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    nEventIndicators: *mut usize,
) -> fmi3Status {
    // SAFETY: per this function's contract.
    unsafe { count(instance, "fmi3GetNumberOfEventIndicators", nEventIndicators, N_EVENT_INDICATORS) }
}

/// The number of continuous states: 13 (Model Exchange).
///
/// # Safety
/// `nContinuousStates` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    nContinuousStates: *mut usize,
) -> fmi3Status {
    // SAFETY: per this function's contract.
    unsafe { count(instance, "fmi3GetNumberOfContinuousStates", nContinuousStates, N_STATES) }
}

// ---------------------------------------------------------------------------
// Co-Simulation
// ---------------------------------------------------------------------------

unsupported_functions! {
    /// No event mode in Co-Simulation (hasEventMode=false): fmi3Error.
    fmi3EnterStepMode() =>
        "hasEventMode=false: a Co-Simulation instance is in Step Mode from fmi3ExitInitializationMode on";
    /// Not provided (maxOutputDerivativeOrder=0): fmi3Error.
    fmi3GetOutputDerivatives(
        _valueReferences: *const fmi3ValueReference, _nValueReferences: usize, _orders: *const fmi3Int32,
        _values: *mut fmi3Float64, _nValues: usize
    ) => "maxOutputDerivativeOrder=0";
}

/// Advance one communication step with the inputs held. The out-arguments
/// are always written: no event handling, never terminate, never early
/// return, and `lastSuccessfulTime` is the time the FMU is at (the end of the
/// step, or its start when the step was discarded).
///
/// # Safety
/// Each out-argument is null or points to a writable value of its type.
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    const F: &str = "fmi3DoStep";
    guarded(instance, F, Func3::DoStep, |inst, kind| {
        if kind != Kind::CoSimulation {
            return inst.fail(FmuError::Unsupported {
                func: F,
                why: "a Co-Simulation function, and this instance was made by fmi3InstantiateModelExchange",
            });
        }
        let checked = out_args!(F; eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime);
        if let Err(e) = checked {
            return inst.fail(e);
        }
        let st = inst.do_step(currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint);
        // FMI 3 has no Step Failed state: a discarded step leaves the instance in Step Mode at its
        // last good state, from which the importer may retry.
        if inst.core.mode == Mode::StepFailed {
            inst.core.mode = Mode::StepComplete;
        }
        // SAFETY: each pointer is non-null and aligned (checked) and writable per the contract.
        unsafe {
            eventHandlingNeeded.write(false);
            terminateSimulation.write(false);
            earlyReturn.write(false);
            lastSuccessfulTime.write(inst.core.time);
        }
        st
    })
}
