//! Every `extern "C"` symbol of the FMU: the 34 FMI 2.0 Co-Simulation and
//! common functions. Each body runs inside `catch_unwind`; a panic is logged,
//! answered with fmi2Error and poisons its instance until fmi2Reset or
//! fmi2FreeInstance. Nothing else in the crate is unsafe.

use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use fmi_sys::fmi2::*;

use crate::instance::{Core, Func, Instance, Status};
use crate::state_bytes;

/// What `fmi2Component` points to.
struct Component {
    inst: Instance,
    logger: fmi2CallbackLogger,
    env: fmi2ComponentEnvironment,
    cname: CString,
}

/// What `fmi2FMUstate` points to. The tag catches foreign pointers (best effort).
struct StateBox {
    tag: u64,
    core: Core,
}

const STATE_TAG: u64 = 0x5342_4655_5354_4154; // "SBFUSTAT"

const ERROR: fmi2Status = fmi2Status_fmi2Error;

fn code(s: Status) -> fmi2Status {
    s as fmi2Status
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".into()
    }
}

fn c_text(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

/// Call the master's logger with format "%s" and `text` as its argument.
fn emit(
    logger: fmi2CallbackLogger,
    env: fmi2ComponentEnvironment,
    name: &CStr,
    status: Status,
    category: &str,
    text: &str,
) {
    if let Some(log) = logger {
        let cat = c_text(category);
        let msg = c_text(text);
        // SAFETY: the logger is the master's callback with the fmi2CallbackLogger signature; every
        // string passed is a valid NUL-terminated C string that outlives the call, and the format
        // "%s" consumes exactly the one string argument given.
        unsafe { log(env, name.as_ptr(), code(status), cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr()) };
    }
}

fn flush(comp: &mut Component) {
    for m in comp.inst.take_messages() {
        emit(comp.logger, comp.env, &comp.cname, m.status, m.category.name(), &m.text);
    }
}

/// Run `f` on the instance behind `c`, catching panics and flushing the log.
///
/// # Safety
/// `c` must be null or a pointer returned by [`fmi2Instantiate`] and not yet freed, with no other
/// call on the same instance running concurrently.
unsafe fn with(c: fmi2Component, fname: &str, f: impl FnOnce(&mut Component) -> Status) -> fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    let comp = c.cast::<Component>();
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: by the contract of this function, `comp` points to a live Component that no
        // other reference aliases during this call.
        f(unsafe { &mut *comp })
    }));
    // SAFETY: as above; the reference created inside the closure has ended.
    let comp = unsafe { &mut *comp };
    let status = match result {
        Ok(s) => s,
        Err(p) => {
            comp.inst.poison(&format!("{fname}: internal error (panic: {})", panic_text(p.as_ref())));
            Status::Error
        }
    };
    if catch_unwind(AssertUnwindSafe(|| flush(comp))).is_err() {
        return ERROR;
    }
    code(status)
}

/// A slice from a C array; `None` for a null pointer with `n > 0`.
///
/// # Safety
/// If `p` is non-null and `n > 0`, `p` must point to `n` initialised values valid for `'a`.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: non-null, and by the contract `n` valid values.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A mutable slice from a C array; `None` for a null pointer with `n > 0`.
///
/// # Safety
/// If `p` is non-null and `n > 0`, `p` must point to `n` writable values valid for `'a`, not aliased.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: non-null, and by the contract `n` writable, unaliased values.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// A copied C string; `None` for null.
///
/// # Safety
/// `p` must be null or a valid NUL-terminated string.
unsafe fn string(p: fmi2String) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-null and NUL-terminated by the contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

macro_rules! check_type {
    ($($f:ident: $t:ident),* $(,)?) => { $( const _: $t = Some($f); )* };
}

check_type! {
    fmi2GetTypesPlatform: fmi2GetTypesPlatformTYPE,
    fmi2GetVersion: fmi2GetVersionTYPE,
    fmi2SetDebugLogging: fmi2SetDebugLoggingTYPE,
    fmi2Instantiate: fmi2InstantiateTYPE,
    fmi2FreeInstance: fmi2FreeInstanceTYPE,
    fmi2SetupExperiment: fmi2SetupExperimentTYPE,
    fmi2EnterInitializationMode: fmi2EnterInitializationModeTYPE,
    fmi2ExitInitializationMode: fmi2ExitInitializationModeTYPE,
    fmi2Terminate: fmi2TerminateTYPE,
    fmi2Reset: fmi2ResetTYPE,
    fmi2GetReal: fmi2GetRealTYPE,
    fmi2GetInteger: fmi2GetIntegerTYPE,
    fmi2GetBoolean: fmi2GetBooleanTYPE,
    fmi2GetString: fmi2GetStringTYPE,
    fmi2SetReal: fmi2SetRealTYPE,
    fmi2SetInteger: fmi2SetIntegerTYPE,
    fmi2SetBoolean: fmi2SetBooleanTYPE,
    fmi2SetString: fmi2SetStringTYPE,
    fmi2GetFMUstate: fmi2GetFMUstateTYPE,
    fmi2SetFMUstate: fmi2SetFMUstateTYPE,
    fmi2FreeFMUstate: fmi2FreeFMUstateTYPE,
    fmi2SerializedFMUstateSize: fmi2SerializedFMUstateSizeTYPE,
    fmi2SerializeFMUstate: fmi2SerializeFMUstateTYPE,
    fmi2DeSerializeFMUstate: fmi2DeSerializeFMUstateTYPE,
    fmi2GetDirectionalDerivative: fmi2GetDirectionalDerivativeTYPE,
    fmi2SetRealInputDerivatives: fmi2SetRealInputDerivativesTYPE,
    fmi2GetRealOutputDerivatives: fmi2GetRealOutputDerivativesTYPE,
    fmi2DoStep: fmi2DoStepTYPE,
    fmi2CancelStep: fmi2CancelStepTYPE,
    fmi2GetStatus: fmi2GetStatusTYPE,
    fmi2GetRealStatus: fmi2GetRealStatusTYPE,
    fmi2GetIntegerStatus: fmi2GetIntegerStatusTYPE,
    fmi2GetBooleanStatus: fmi2GetBooleanStatusTYPE,
    fmi2GetStringStatus: fmi2GetStringStatusTYPE,
}

/// Returns `"default"`.
///
/// # Safety
/// None: no arguments.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// Returns `"2.0"`.
///
/// # Safety
/// None: no arguments.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// Switch log categories on or off.
///
/// # Safety
/// `c` is null or a live instance; `categories` points to `n` valid C strings when `n > 0`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: `categories` holds `n` pointers when non-null, per the contract.
        let Some(cats) = (unsafe { slice(categories, n) }) else {
            return comp.inst.fail("fmi2SetDebugLogging: categories is a null pointer with nCategories > 0");
        };
        let mut names = Vec::with_capacity(n);
        for p in cats {
            // SAFETY: each entry is a valid C string or null, per the contract.
            match unsafe { string(*p) } {
                Some(s) => names.push(s),
                None => return comp.inst.fail("fmi2SetDebugLogging: a category name is a null pointer"),
            }
        }
        comp.inst.set_debug_logging(on != 0, &names)
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetDebugLogging", body) }
}

/// Create an instance. Returns NULL (and logs why) on a GUID mismatch, a
/// Model Exchange request, a missing or empty instance name.
///
/// # Safety
/// String arguments are null or valid C strings; `functions` is null or points to a valid
/// callback struct (copied: it need not outlive the call).
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return ptr::null_mut();
        }
        // SAFETY: non-null and valid for the duration of the call per the contract; copied here.
        let cb = unsafe { *functions };
        // SAFETY: null or valid C strings per the contract; all are copied.
        let (name, guid, resources) = unsafe { (string(instanceName), string(fmuGUID), string(fmuResourceLocation)) };
        let cname = c_text(name.as_deref().unwrap_or(""));
        let fail = |msg: &str| {
            emit(cb.logger, cb.componentEnvironment, &cname, Status::Error, "logStatusError", msg);
            ptr::null_mut()
        };
        let Some(name) = name else {
            return fail("fmi2Instantiate: instanceName is a null pointer");
        };
        let Some(guid) = guid else {
            return fail("fmi2Instantiate: fmuGUID is a null pointer");
        };
        match Instance::new(&name, &guid, fmuType == fmi2Type_fmi2CoSimulation, resources.as_deref(), loggingOn != 0) {
            Ok(inst) => {
                let mut comp = Box::new(Component { inst, logger: cb.logger, env: cb.componentEnvironment, cname });
                flush(&mut comp);
                Box::into_raw(comp).cast()
            }
            Err(m) => fail(&m),
        }
    }));
    r.unwrap_or(ptr::null_mut())
}

/// Free an instance; NULL is a no-op.
///
/// # Safety
/// `c` is null or a live instance, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `c` came from Box::into_raw in fmi2Instantiate and is freed once, per the contract.
        let mut comp = unsafe { Box::from_raw(c.cast::<Component>()) };
        comp.inst.log(Status::Ok, crate::instance::Category::Calls, "fmi2FreeInstance");
        flush(&mut comp);
    }));
}

/// Fix tolerance, start and stop time.
///
/// # Safety
/// `c` is null or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.inst.setup_experiment(
            (toleranceDefined != 0).then_some(tolerance),
            startTime,
            (stopTimeDefined != 0).then_some(stopTime),
        )
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetupExperiment", body) }
}

/// Enter initialization mode (the plant is built from the parameters).
///
/// # Safety
/// `c` is null or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2EnterInitializationMode", |comp| comp.inst.enter_initialization_mode()) }
}

/// Leave initialization mode.
///
/// # Safety
/// `c` is null or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2ExitInitializationMode", |comp| comp.inst.exit_initialization_mode()) }
}

/// Terminate.
///
/// # Safety
/// `c` is null or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2Terminate", |comp| comp.inst.terminate()) }
}

/// Reset to the instantiated state with all start values (clears a poisoned instance).
///
/// # Safety
/// `c` is null or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2Reset", |comp| comp.inst.reset()) }
}

/// Read Real variables.
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(v), Some(out)) => comp.inst.get_real(v, out),
            _ => comp.inst.fail("fmi2GetReal: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetReal", body) }
}

/// Read Integer variables (`integrator`).
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(v), Some(out)) => comp.inst.get_integer(v, out),
            _ => comp.inst.fail("fmi2GetInteger: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetInteger", body) }
}

/// Read Boolean variables (there are none).
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(v), Some(_)) => comp.inst.get_none(v, "fmi2GetBoolean"),
            _ => comp.inst.fail("fmi2GetBoolean: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetBoolean", body) }
}

/// Read String variables (there are none).
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice_mut(value, nvr)) } {
            (Some(v), Some(_)) => comp.inst.get_none(v, "fmi2GetString"),
            _ => comp.inst.fail("fmi2GetString: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetString", body) }
}

/// Set Real variables; non-finite values are refused (nothing is applied).
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(v), Some(x)) => comp.inst.set_real(v, x),
            _ => comp.inst.fail("fmi2SetReal: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetReal", body) }
}

/// Set Integer variables (`integrator`).
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(v), Some(x)) => comp.inst.set_integer(v, x),
            _ => comp.inst.fail("fmi2SetInteger: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetInteger", body) }
}

/// Set Boolean variables (there are none).
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(v), Some(_)) => comp.inst.set_none(v, "fmi2SetBoolean"),
            _ => comp.inst.fail("fmi2SetBoolean: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetBoolean", body) }
}

/// Set String variables (there are none).
///
/// # Safety
/// `c` is null or a live instance; `vr` and `value` point to `nvr` elements when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { (slice(vr, nvr), slice(value, nvr)) } {
            (Some(v), Some(_)) => comp.inst.set_none(v, "fmi2SetString"),
            _ => comp.inst.fail("fmi2SetString: vr or value is a null pointer"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetString", body) }
}

/// Borrow a state box, checking its tag.
///
/// # Safety
/// `s` is non-null and was returned by fmi2GetFMUstate / fmi2DeSerializeFMUstate and not freed.
unsafe fn state_box<'a>(s: fmi2FMUstate) -> Option<&'a mut StateBox> {
    // SAFETY: per the contract `s` points to a live StateBox.
    let b = unsafe { &mut *s.cast::<StateBox>() };
    (b.tag == STATE_TAG).then_some(b)
}

/// Store `core` into `*state`: overwrite in place when non-null, else allocate.
///
/// # Safety
/// `state` is non-null; `*state` is null or a live state of this FMU.
unsafe fn store(comp: &mut Component, state: *mut fmi2FMUstate, core: Core, fname: &str) -> Status {
    // SAFETY: `state` is non-null per the contract.
    let cur = unsafe { *state };
    if cur.is_null() {
        let b = Box::new(StateBox { tag: STATE_TAG, core });
        // SAFETY: `state` is non-null and writable per the contract.
        unsafe { *state = Box::into_raw(b).cast() };
        Status::Ok
    } else {
        // SAFETY: `*state` is a live state per the contract.
        match unsafe { state_box(cur) } {
            Some(b) => {
                b.core = core;
                Status::Ok
            }
            None => comp.inst.fail(format!("{fname}: *FMUstate is not a state of this FMU")),
        }
    }
}

/// Save the FMU state (overwrites `*state` in place when it is non-null).
///
/// # Safety
/// `c` is null or a live instance; `state` is null or points to null or to a live state.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    let body = |comp: &mut Component| {
        if state.is_null() {
            return comp.inst.fail("fmi2GetFMUstate: FMUstate is a null pointer");
        }
        match comp.inst.get_state() {
            // SAFETY: `state` is non-null; `*state` null or live per the contract.
            Ok(core) => unsafe { store(comp, state, core, "fmi2GetFMUstate") },
            Err(s) => s,
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetFMUstate", body) }
}

/// Restore a saved FMU state.
///
/// # Safety
/// `c` is null or a live instance; `state` is null or a live state.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    let body = |comp: &mut Component| {
        if state.is_null() {
            return comp.inst.fail("fmi2SetFMUstate: FMUstate is a null pointer");
        }
        // SAFETY: non-null and live per the contract.
        match unsafe { state_box(state) } {
            Some(b) => comp.inst.set_state(&b.core),
            None => comp.inst.fail("fmi2SetFMUstate: FMUstate is not a state of this FMU"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetFMUstate", body) }
}

/// Free a saved FMU state and null the pointer (a null state is a no-op).
///
/// # Safety
/// `c` is null or a live instance; `state` is null or points to null or to a live state.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    let body = |comp: &mut Component| {
        if let Err(s) = comp.inst.guard(Func::FreeFMUstate, "fmi2FreeFMUstate") {
            return s;
        }
        if state.is_null() {
            return comp.inst.fail("fmi2FreeFMUstate: FMUstate is a null pointer");
        }
        // SAFETY: non-null per the check above.
        let cur = unsafe { *state };
        if cur.is_null() {
            return Status::Ok;
        }
        // SAFETY: `cur` is a live state per the contract.
        if unsafe { state_box(cur) }.is_none() {
            return comp.inst.fail("fmi2FreeFMUstate: *FMUstate is not a state of this FMU");
        }
        // SAFETY: `cur` came from Box::into_raw and is freed once; the caller's pointer is nulled.
        unsafe {
            drop(Box::from_raw(cur.cast::<StateBox>()));
            *state = ptr::null_mut();
        }
        Status::Ok
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2FreeFMUstate", body) }
}

/// Bytes needed to serialize `state`.
///
/// # Safety
/// `c` is null or a live instance; `state` is null or a live state; `size` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        if let Err(s) = comp.inst.guard(Func::SerializedFMUstateSize, "fmi2SerializedFMUstateSize") {
            return s;
        }
        if state.is_null() || size.is_null() {
            return comp.inst.fail("fmi2SerializedFMUstateSize: FMUstate or size is a null pointer");
        }
        // SAFETY: non-null and live per the contract.
        match unsafe { state_box(state) } {
            Some(b) => {
                // SAFETY: `size` is non-null and writable per the contract.
                unsafe { *size = state_bytes::to_bytes(&b.core).len() };
                Status::Ok
            }
            None => comp.inst.fail("fmi2SerializedFMUstateSize: FMUstate is not a state of this FMU"),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SerializedFMUstateSize", body) }
}

/// Serialize `state` into the buffer of `size` bytes.
///
/// # Safety
/// `c` is null or a live instance; `state` is null or a live state; `buf` is null or `size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    buf: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        if let Err(s) = comp.inst.guard(Func::SerializeFMUstate, "fmi2SerializeFMUstate") {
            return s;
        }
        if state.is_null() || buf.is_null() {
            return comp.inst.fail("fmi2SerializeFMUstate: FMUstate or serializedState is a null pointer");
        }
        // SAFETY: non-null and live per the contract.
        let Some(b) = (unsafe { state_box(state) }) else {
            return comp.inst.fail("fmi2SerializeFMUstate: FMUstate is not a state of this FMU");
        };
        let bytes = state_bytes::to_bytes(&b.core);
        if size < bytes.len() {
            return comp
                .inst
                .fail(format!("fmi2SerializeFMUstate: buffer of {size} bytes is too small, {} needed", bytes.len()));
        }
        // SAFETY: `buf` holds `size` >= bytes.len() writable bytes per the contract.
        let out = unsafe { std::slice::from_raw_parts_mut(buf.cast::<u8>(), bytes.len()) };
        out.copy_from_slice(&bytes);
        Status::Ok
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SerializeFMUstate", body) }
}

/// Rebuild a state from bytes (versioned; foreign or truncated buffers are refused).
///
/// # Safety
/// `c` is null or a live instance; `buf` is null or `size` readable bytes; `state` is null or
/// points to null or to a live state.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    buf: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        if let Err(s) = comp.inst.guard(Func::DeSerializeFMUstate, "fmi2DeSerializeFMUstate") {
            return s;
        }
        if state.is_null() {
            return comp.inst.fail("fmi2DeSerializeFMUstate: FMUstate is a null pointer");
        }
        // SAFETY: `size` readable bytes when non-null per the contract.
        let Some(bytes) = (unsafe { slice(buf.cast::<u8>(), size) }) else {
            return comp.inst.fail("fmi2DeSerializeFMUstate: serializedState is a null pointer");
        };
        match state_bytes::from_bytes(bytes) {
            // SAFETY: `state` non-null; `*state` null or live per the contract.
            Ok(core) => unsafe { store(comp, state, core, "fmi2DeSerializeFMUstate") },
            Err(m) => comp.inst.fail(format!("fmi2DeSerializeFMUstate: {m}")),
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2DeSerializeFMUstate", body) }
}

/// Not supported (providesDirectionalDerivative=false): fmi2Error.
///
/// # Safety
/// `c` is null or a live instance. No array is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.inst.unsupported(
            Func::GetDirectionalDerivative,
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative=false",
        )
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetDirectionalDerivative", body) }
}

/// Not supported (canInterpolateInputs=false): fmi2Error.
///
/// # Safety
/// `c` is null or a live instance. No array is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.inst.unsupported(
            Func::SetRealInputDerivatives,
            "fmi2SetRealInputDerivatives",
            "canInterpolateInputs=false",
        )
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2SetRealInputDerivatives", body) }
}

/// Not supported (maxOutputDerivativeOrder=0): fmi2Error.
///
/// # Safety
/// `c` is null or a live instance. No array is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.inst.unsupported(
            Func::GetRealOutputDerivatives,
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder=0",
        )
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetRealOutputDerivatives", body) }
}

/// Advance one communication step with the inputs held.
///
/// # Safety
/// `c` is null or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.inst.do_step(currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint != 0)
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2DoStep", body) }
}

/// No asynchronous steps: fmi2Error.
///
/// # Safety
/// `c` is null or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2CancelStep", |comp| comp.inst.cancel_step()) }
}

/// fmi2DoStepStatus: the status of the last fmi2DoStep.
///
/// # Safety
/// `c` is null or a live instance; `value` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status {
    let body = |comp: &mut Component| {
        if value.is_null() {
            return comp.inst.fail("fmi2GetStatus: value is a null pointer");
        }
        match comp.inst.get_status(s) {
            Ok(v) => {
                // SAFETY: non-null and writable per the contract.
                unsafe { *value = code(v) };
                Status::Ok
            }
            Err(st) => st,
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetStatus", body) }
}

/// fmi2LastSuccessfulTime.
///
/// # Safety
/// `c` is null or a live instance; `value` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    let body = |comp: &mut Component| {
        if value.is_null() {
            return comp.inst.fail("fmi2GetRealStatus: value is a null pointer");
        }
        match comp.inst.get_real_status(s) {
            Ok(v) => {
                // SAFETY: non-null and writable per the contract.
                unsafe { *value = v };
                Status::Ok
            }
            Err(st) => st,
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetRealStatus", body) }
}

/// No Integer status: fmi2Discard.
///
/// # Safety
/// `c` is null or a live instance; `value` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        if value.is_null() {
            return comp.inst.fail("fmi2GetIntegerStatus: value is a null pointer");
        }
        comp.inst.status_unavailable("fmi2GetIntegerStatus", s)
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetIntegerStatus", body) }
}

/// fmi2Terminated: true after the lean singularity.
///
/// # Safety
/// `c` is null or a live instance; `value` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        if value.is_null() {
            return comp.inst.fail("fmi2GetBooleanStatus: value is a null pointer");
        }
        match comp.inst.get_boolean_status(s) {
            Ok(v) => {
                // SAFETY: non-null and writable per the contract.
                unsafe { *value = v as fmi2Boolean };
                Status::Ok
            }
            Err(st) => st,
        }
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetBooleanStatus", body) }
}

/// No String status (no asynchronous steps): fmi2Discard.
///
/// # Safety
/// `c` is null or a live instance; `value` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    let body = |comp: &mut Component| {
        if value.is_null() {
            return comp.inst.fail("fmi2GetStringStatus: value is a null pointer");
        }
        comp.inst.status_unavailable("fmi2GetStringStatus", s)
    };
    // SAFETY: `c` per this function's contract.
    unsafe { with(c, "fmi2GetStringStatus", body) }
}
