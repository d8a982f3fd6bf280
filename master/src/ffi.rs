//! The foreign calls of FMI 2.0, and those both versions share: it loads the
//! shared library, resolves the FMI 2.0 functions with their `fmi-sys`
//! types, receives the logger callback, and wraps each call in a safe
//! method that checks its slice arguments and owns the component.
//!
//! [`Handle`] is one live instance of either version: the calls whose C
//! signature is the same in FMI 2 and FMI 3 (the instance and an FMU state
//! are `void*`, a status an unsigned enumeration) are written there once, and
//! [`crate::ffi3`] adds the FMI 3 rest. Everything unsafe in the crate is in
//! these two modules; the rest (typed errors, names, the FMU archive) is safe
//! code over [`Component`] and [`Handle`].
#![allow(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

use std::collections::VecDeque;
use std::ffi::{c_char, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::ptr;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use fmi_sys::fmi2::*;

use crate::error::{Error, Message, Result, Status};

/// The function-pointer type inside one of `fmi-sys`'s `Option<fn>` aliases.
pub trait FnPointer {
    /// The bare `unsafe extern "C" fn` type.
    type Fn: Copy;
}

impl<F: Copy> FnPointer for Option<F> {
    type Fn = F;
}

/// Declares a table of resolved functions: the struct (`$table`), the list of names (`$names`)
/// and `resolve`, which fails naming the first missing function.
macro_rules! fn_table {
    ($(#[$doc:meta])* $table:ident, $names_doc:literal, $names:ident { $($name:ident : $ty:ty),* $(,)? }) => {
        $(#[$doc])*
        #[allow(non_snake_case)]
        #[derive(Clone, Copy)]
        pub struct $table {
            $(
                #[doc = concat!("`", stringify!($name), "`.")]
                pub $name: <$ty as $crate::ffi::FnPointer>::Fn,
            )*
        }

        #[doc = $names_doc]
        pub const $names: &[&str] = &[$(stringify!($name)),*];

        impl $table {
            pub(crate) fn resolve(
                lib: &libloading::Library,
                path: &std::path::Path,
            ) -> $crate::error::Result<$table> {
                Ok($table {
                    $(
                        $name: {
                            // SAFETY: the symbol is looked up with its type from the FMI header
                            // (fmi-sys); the pointer is stored with the library it came from and
                            // used only while that library is loaded.
                            let sym = unsafe { lib.get::<$ty>(concat!(stringify!($name), "\0").as_bytes()) };
                            let sym = sym.map_err(|source| $crate::error::Error::MissingFunction {
                                path: path.to_path_buf(),
                                function: stringify!($name),
                                source,
                            })?;
                            match *sym {
                                Some(f) => f,
                                None => {
                                    return Err($crate::error::Error::MissingFunction {
                                        path: path.to_path_buf(),
                                        function: stringify!($name),
                                        source: libloading::Error::DlSymUnknown,
                                    })
                                }
                            }
                        },
                    )*
                })
            }
        }
    };
}
pub(crate) use fn_table;

fn_table! {
    /// Every function of the FMI 2.0 Co-Simulation interface, resolved from the library,
    /// each with its `fmi-sys` type.
    ///
    /// This is the documented low-level escape for tests of hostile callers (null
    /// pointers, illegal sequences): calling these is `unsafe`, and the pointers are
    /// valid only while the [`Library`] they came from is loaded (an [`Instance`] keeps
    /// it loaded). Never free a component of an [`Instance`] through them.
    ///
    /// [`Instance`]: crate::fmi2::Instance
    Fmi2Functions,
    "The names of the FMI 2.0 Co-Simulation functions (25 common and 9 Co-Simulation), in the order of the standard's header.",
    FMI2_CS_FUNCTIONS {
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
}

fn_table! {
    /// The 10 FMI 2.0 Model Exchange functions, resolved from the library (the same
    /// low-level escape as [`Fmi2Functions`], with the same rules).
    Fmi2MeFunctions,
    "The names of the 10 FMI 2.0 Model Exchange functions, in the order of the standard's header.",
    FMI2_ME_FUNCTIONS {
    fmi2EnterEventMode: fmi2EnterEventModeTYPE,
    fmi2NewDiscreteStates: fmi2NewDiscreteStatesTYPE,
    fmi2EnterContinuousTimeMode: fmi2EnterContinuousTimeModeTYPE,
    fmi2CompletedIntegratorStep: fmi2CompletedIntegratorStepTYPE,
    fmi2SetTime: fmi2SetTimeTYPE,
    fmi2SetContinuousStates: fmi2SetContinuousStatesTYPE,
    fmi2GetDerivatives: fmi2GetDerivativesTYPE,
    fmi2GetEventIndicators: fmi2GetEventIndicatorsTYPE,
    fmi2GetContinuousStates: fmi2GetContinuousStatesTYPE,
    fmi2GetNominalsOfContinuousStates: fmi2GetNominalsOfContinuousStatesTYPE,
    }
}

/// Declares a loaded library type: its resolved table `fns`, the version's own fields, the path
/// and the library itself; its `Debug`; and the accessors both versions have (`version` calls
/// `$version`).
macro_rules! library {
    ($(#[$doc:meta])* $lib:ident($fns:ident, $version:ident) { $($(#[$fdoc:meta])* $field:ident: $ty:ty,)* }) => {
        $(#[$doc])*
        pub struct $lib {
            fns: $fns,
            $($(#[$fdoc])* $field: $ty,)*
            path: std::path::PathBuf,
            // Declared last: unloaded after everything that might still use a function pointer.
            _lib: libloading::Library,
        }

        impl std::fmt::Debug for $lib {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.debug_struct(stringify!($lib)).field("path", &self.path).finish_non_exhaustive()
            }
        }

        impl $lib {
            #[doc = concat!("The resolved functions (the low-level escape; see [`", stringify!($fns), "`]).")]
            pub fn functions(&self) -> &$fns {
                &self.fns
            }

            /// The file the library was loaded from.
            pub fn path(&self) -> &std::path::Path {
                &self.path
            }

            #[doc = concat!("`", stringify!($version), "()`, copied.")]
            pub fn version(&self) -> String {
                // SAFETY: no arguments; the FMU returns a static C string or null, checked below.
                let p = unsafe { (self.fns.$version)() };
                $crate::ffi::copy_c_string(p).unwrap_or_default()
            }
        }
    };
}
pub(crate) use library;

library! {
    /// A loaded FMU shared library with its FMI 2.0 Co-Simulation functions resolved.
    Library(Fmi2Functions, fmi2GetVersion) {
        /// The Model Exchange functions, or the name of the first one missing.
        me: std::result::Result<Fmi2MeFunctions, &'static str>,
    }
}

impl Library {
    /// Load the library at `path` and resolve all 34 FMI 2.0 Co-Simulation functions (a missing
    /// one is an error naming it) and, if present, the 10 Model Exchange functions.
    pub fn load(path: impl AsRef<Path>) -> Result<Arc<Library>> {
        let path = path.as_ref();
        let lib = open(path)?;
        let fns = Fmi2Functions::resolve(&lib, path)?;
        let me = Fmi2MeFunctions::resolve(&lib, path).map_err(|e| match e {
            Error::MissingFunction { function, .. } => function,
            _ => "fmi2EnterEventMode",
        });
        Ok(Arc::new(Library { fns, me, path: path.to_path_buf(), _lib: lib }))
    }

    /// The 10 Model Exchange functions; an error naming the first one the library lacks.
    pub fn model_exchange_functions(&self) -> Result<&Fmi2MeFunctions> {
        self.me.as_ref().map_err(|&function| Error::MissingFunction {
            path: self.path.clone(),
            function,
            source: libloading::Error::DlSymUnknown,
        })
    }

    /// `fmi2GetTypesPlatform()`, copied.
    pub fn types_platform(&self) -> String {
        // SAFETY: no arguments; the FMU returns a static C string or null, checked below.
        let p = unsafe { (self.fns.fmi2GetTypesPlatform)() };
        copy_c_string(p).unwrap_or_default()
    }
}

/// Load the shared library at `path` (either FMI version).
pub(crate) fn open(path: &Path) -> Result<libloading::Library> {
    // SAFETY: loading a shared library runs its initialisers. An FMU is loaded to run its
    // code, so the caller trusts it as much as any FMI master must; nothing else is assumed.
    unsafe { libloading::Library::new(path) }.map_err(|source| Error::Load { path: path.to_path_buf(), source })
}

/// Copy a C string the FMU returned; `None` for null or non-UTF-8.
pub(crate) fn copy_c_string(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: non-null, and the FMI standard requires a NUL-terminated string that stays valid
    // until the next call into the FMU; it is copied before returning.
    unsafe { CStr::from_ptr(p) }.to_str().ok().map(str::to_string)
}

/// How many messages an instance keeps (the oldest go first).
pub const KEPT_MESSAGES: usize = 10_000;

/// The logger's destination for one instance: its `componentEnvironment`.
#[derive(Debug, Default)]
pub(crate) struct LogSink {
    /// Messages logged so far (every one counted, the last [`KEPT_MESSAGES`] kept).
    total: AtomicUsize,
    kept: Mutex<VecDeque<Message>>,
}

impl LogSink {
    /// Messages logged so far.
    pub(crate) fn count(&self) -> usize {
        self.total.load(Ordering::Acquire)
    }

    /// The kept messages numbered `from..` (as counted by [`LogSink::count`]).
    pub(crate) fn since(&self, from: usize) -> Vec<Message> {
        let kept = self.kept.lock().unwrap_or_else(|e| e.into_inner());
        let total = self.total.load(Ordering::Acquire);
        let first = total - kept.len();
        kept.iter().skip(from.saturating_sub(first)).cloned().collect()
    }

    /// Every kept message.
    pub(crate) fn all(&self) -> Vec<Message> {
        self.kept.lock().unwrap_or_else(|e| e.into_inner()).iter().cloned().collect()
    }

    pub(crate) fn push(&self, m: Message) {
        let mut kept = self.kept.lock().unwrap_or_else(|e| e.into_inner());
        if kept.len() == KEPT_MESSAGES {
            kept.pop_front();
        }
        kept.push_back(m);
        self.total.fetch_add(1, Ordering::Release);
    }
}

unsafe extern "C" {
    /// The C trampoline (`src/logger.c`) given to the FMU as its `fmi2CallbackLogger`: it
    /// formats the printf-style message and calls [`spherebot_master_log_message`].
    fn spherebot_master_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

/// Copy a C string the FMU passed to a logger, invalid UTF-8 replaced; `None` for null.
pub(crate) fn lossy(p: *const c_char) -> Option<String> {
    // SAFETY: non-null; the FMU passes NUL-terminated strings valid for the duration of the
    // logger call, and this copies them within it.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// The log level of a message's status.
pub(crate) fn level(status: Status) -> log::Level {
    match status {
        Status::Ok => log::Level::Info,
        Status::Warning | Status::Discard | Status::Pending | Status::Invalid(_) => log::Level::Warn,
        Status::Error | Status::Fatal => log::Level::Error,
    }
}

/// Hand a message to the `log` facade, with the instance name as its target.
pub(crate) fn emit(m: &Message, target: &str, module: &'static str) {
    log::logger().log(
        &log::Record::builder()
            .args(format_args!("{}", m.text))
            .level(level(m.status))
            .target(target)
            .module_path_static(Some(module))
            .build(),
    );
}

/// Called by the C trampoline with the formatted text (`text[..len]`, or null if the format
/// was null or could not be formatted). Never unwinds into C.
#[unsafe(no_mangle)]
extern "C" fn spherebot_master_log_message(
    env: *mut c_void,
    instance: *const c_char,
    status: c_uint,
    category: *const c_char,
    text: *const c_char,
    len: usize,
) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let text = if text.is_null() {
            "(the FMU logged a null or unformattable message)".to_string()
        } else {
            // SAFETY: the trampoline passes `len` initialised bytes at `text`, valid for this call.
            String::from_utf8_lossy(unsafe { std::slice::from_raw_parts(text.cast::<u8>(), len) }).into_owned()
        };
        let m = Message { status: Status::from_raw(status), category: lossy(category).unwrap_or_default(), text };
        emit(&m, &lossy(instance).unwrap_or_default(), module_path!());
        if !env.is_null() {
            // SAFETY: a non-null environment is only ever the `LogSink` of a live `Component`
            // (or of an instantiation in progress), kept alive by its `Arc` past every call into
            // the FMU, including fmi2FreeInstance.
            let sink = unsafe { &*env.cast::<LogSink>() };
            sink.push(m);
        }
    }));
}

static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// A fresh instance id (FMU states remember the instance that issued them).
pub(crate) fn next_id() -> u64 {
    NEXT_ID.fetch_add(1, Ordering::Relaxed)
}

/// Which FMI 2.0 interface to instantiate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    /// `fmi2CoSimulation`.
    CoSimulation,
    /// `fmi2ModelExchange`.
    ModelExchange,
}

/// A saved FMU state (`fmi2FMUstate`, or `fmi3FMUState`: both are `void*`) of one instance. Give it back to that instance's
/// `free_state`; a state not freed lives until the FMU frees its instance.
#[derive(Debug)]
pub struct State {
    pub(crate) ptr: fmi2FMUstate,
    pub(crate) owner: u64,
}

impl State {
    /// The raw `fmi2FMUstate` pointer (for comparisons in tests; not to be freed).
    pub fn as_raw(&self) -> fmi2FMUstate {
        self.ptr
    }

    /// Give up the state as a raw pointer: the caller frees it with `fmi2FreeFMUstate` of the
    /// same instance (through [`Fmi2Functions`]) or lets the FMU free it with the instance.
    pub fn into_raw(self) -> fmi2FMUstate {
        self.ptr
    }
}

/// What `fmi2NewDiscreteStates` reports (`fmi2EventInfo`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    /// `newDiscreteStatesNeeded`: call again before leaving Event Mode.
    pub new_discrete_states_needed: bool,
    /// `terminateSimulation`.
    pub terminate_simulation: bool,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_of_continuous_states_changed: bool,
    /// `valuesOfContinuousStatesChanged`: the master must read the states again.
    pub values_of_continuous_states_changed: bool,
    /// `nextEventTime`, if `nextEventTimeDefined`.
    pub next_event_time: Option<f64>,
}

/// A raw instance (`fmi2Component`, `fmi3Instance`) or FMU state: `void*` in both versions.
pub(crate) type Ptr = *mut c_void;
/// A raw status (`fmi2Status`, `fmi3Status`): an unsigned enumeration in both versions.
type Raw = c_uint;
/// A function taking the instance only (`fmi2Terminate`, `fmi3Reset`, ...).
pub(crate) type Plain = unsafe extern "C" fn(Ptr) -> Raw;
/// `GetFMUstate` and `FreeFMUstate`: the instance and a state to write.
type StateFn = unsafe extern "C" fn(Ptr, *mut Ptr) -> Raw;

/// A call with one value per value reference: FMI 2's `(instance, vr, nvr, values)` or FMI 3's
/// `(instance, vr, nvr, values, nValues)`; `P` is the pointer to the values.
pub(crate) trait ArrayFn<P>: Copy {
    /// Call with `vr` and `v`.
    ///
    /// # Safety
    /// `c` is a live instance of the library `self` came from, and `v` points to `vr.len()`
    /// values (readable for a setter, writable for a getter).
    unsafe fn call(self, c: Ptr, vr: &[u32], v: P) -> Raw;
}

impl<P> ArrayFn<P> for unsafe extern "C" fn(Ptr, *const u32, usize, P) -> Raw {
    unsafe fn call(self, c: Ptr, vr: &[u32], v: P) -> Raw {
        // SAFETY: the caller's contract; `vr` holds `vr.len()` references.
        unsafe { self(c, vr.as_ptr(), vr.len(), v) }
    }
}

impl<P> ArrayFn<P> for unsafe extern "C" fn(Ptr, *const u32, usize, P, usize) -> Raw {
    unsafe fn call(self, c: Ptr, vr: &[u32], v: P) -> Raw {
        // SAFETY: the caller's contract; one value per reference (this master reads scalar
        // variables only).
        unsafe { self(c, vr.as_ptr(), vr.len(), v, vr.len()) }
    }
}

/// `GetDirectionalDerivative` (FMI 2 passes no length beside the seed and the result, FMI 3
/// does) and FMI 3's `GetAdjointDerivative`: `(instance, unknowns, knowns, seed, out)`.
pub(crate) trait DerivativeFn: Copy {
    /// Call with the unknowns `u`, the knowns `k`, the seed `s` and the result `o`.
    ///
    /// # Safety
    /// `c` is a live instance of the library `self` came from, and `s` and `o` hold as many
    /// values as the call reads and writes.
    unsafe fn call(self, c: Ptr, u: &[u32], k: &[u32], s: &[f64], o: &mut [f64]) -> Raw;
}

impl DerivativeFn for unsafe extern "C" fn(Ptr, *const u32, usize, *const u32, usize, *const f64, *mut f64) -> Raw {
    unsafe fn call(self, c: Ptr, u: &[u32], k: &[u32], s: &[f64], o: &mut [f64]) -> Raw {
        // SAFETY: the caller's contract; each array of references is passed with its length.
        unsafe { self(c, u.as_ptr(), u.len(), k.as_ptr(), k.len(), s.as_ptr(), o.as_mut_ptr()) }
    }
}

type Fmi3Derivative =
    unsafe extern "C" fn(Ptr, *const u32, usize, *const u32, usize, *const f64, usize, *mut f64, usize) -> Raw;

impl DerivativeFn for Fmi3Derivative {
    unsafe fn call(self, c: Ptr, u: &[u32], k: &[u32], s: &[f64], o: &mut [f64]) -> Raw {
        // SAFETY: the caller's contract; every array is passed with its length.
        unsafe { self(c, u.as_ptr(), u.len(), k.as_ptr(), k.len(), s.as_ptr(), s.len(), o.as_mut_ptr(), o.len()) }
    }
}

/// One live instance of either FMI version: its pointer, the id its states carry, and the
/// version's `FreeInstance`, called on drop. The calls both versions make with the same C
/// signature are written here once.
///
/// Every method takes the function to call as an argument: the callers pass a function of
/// the table of this instance's own library (kept loaded by the component that holds the
/// handle), never another library's.
pub(crate) struct Handle {
    c: Ptr,
    id: u64,
    free: unsafe extern "C" fn(Ptr),
}

impl Handle {
    /// Wraps the non-null result of an `Instantiate` call; it is freed with `free` on drop.
    pub(crate) fn new(c: Ptr, free: unsafe extern "C" fn(Ptr)) -> Handle {
        Handle { c, id: next_id(), free }
    }

    /// The raw instance.
    pub(crate) fn ptr(&self) -> Ptr {
        self.c
    }

    /// A call without arguments besides the instance.
    pub(crate) fn plain(&self, f: Plain) -> Status {
        // SAFETY: live instance; `f` is one of its library's functions taking only the instance.
        Status::from_raw(unsafe { f(self.c) })
    }

    /// `SetTime`.
    pub(crate) fn set_time(&self, f: unsafe extern "C" fn(Ptr, f64) -> Raw, t: f64) -> Status {
        // SAFETY: live instance; a scalar argument.
        Status::from_raw(unsafe { f(self.c, t) })
    }

    /// A call that reads `x.len()` reals (`SetContinuousStates`).
    pub(crate) fn put(&self, f: unsafe extern "C" fn(Ptr, *const f64, usize) -> Raw, x: &[f64]) -> Status {
        // SAFETY: live instance; `x.len()` readable values.
        Status::from_raw(unsafe { f(self.c, x.as_ptr(), x.len()) })
    }

    /// A call that writes `x.len()` reals (derivatives, event indicators, states, nominals).
    pub(crate) fn take(&self, f: unsafe extern "C" fn(Ptr, *mut f64, usize) -> Raw, x: &mut [f64]) -> Status {
        // SAFETY: live instance; `x.len()` writable values.
        Status::from_raw(unsafe { f(self.c, x.as_mut_ptr(), x.len()) })
    }

    /// A count (`fmi3GetNumberOfEventIndicators`, `fmi3GetNumberOfContinuousStates`).
    pub(crate) fn count(&self, f: unsafe extern "C" fn(Ptr, *mut usize) -> Raw) -> (Status, usize) {
        let mut n = 0;
        // SAFETY: live instance; `n` is writable.
        let st = Status::from_raw(unsafe { f(self.c, &mut n) });
        (st, n)
    }

    /// A typed getter (`function` names it in a length error) into `out`.
    pub(crate) fn get<T>(
        &self,
        function: &'static str,
        f: impl ArrayFn<*mut T>,
        vr: &[u32],
        out: &mut [T],
    ) -> Result<Status> {
        check_len(function, vr.len(), out.len())?;
        // SAFETY: live instance; `out` holds `vr.len()` writable values.
        Ok(Status::from_raw(unsafe { f.call(self.c, vr, out.as_mut_ptr()) }))
    }

    /// A typed setter (`function` names it in a length error).
    pub(crate) fn set<T>(
        &self,
        function: &'static str,
        f: impl ArrayFn<*const T>,
        vr: &[u32],
        v: &[T],
    ) -> Result<Status> {
        check_len(function, vr.len(), v.len())?;
        // SAFETY: live instance; `v` holds `vr.len()` readable values.
        Ok(Status::from_raw(unsafe { f.call(self.c, vr, v.as_ptr()) }))
    }

    /// `GetString`, each string copied at once; `None` for a null or non-UTF-8 string.
    pub(crate) fn get_string(&self, f: impl ArrayFn<*mut *const c_char>, vr: &[u32]) -> (Status, Vec<Option<String>>) {
        let mut out: Vec<*const c_char> = vec![ptr::null(); vr.len()];
        // SAFETY: live instance; `out` holds `vr.len()` writable pointers.
        let st = Status::from_raw(unsafe { f.call(self.c, vr, out.as_mut_ptr()) });
        if !st.is_success() {
            return (st, vec![None; vr.len()]);
        }
        // The strings stay valid until the next call into the FMU: copy them now.
        (st, out.into_iter().map(copy_c_string).collect())
    }

    /// `SetString`.
    pub(crate) fn set_string(
        &self,
        function: &'static str,
        f: impl ArrayFn<*const *const c_char>,
        vr: &[u32],
        v: &[CString],
    ) -> Result<Status> {
        check_len(function, vr.len(), v.len())?;
        let ptrs: Vec<*const c_char> = v.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: live instance; `ptrs` holds `vr.len()` strings that outlive the call (the FMU
        // must copy them).
        Ok(Status::from_raw(unsafe { f.call(self.c, vr, ptrs.as_ptr()) }))
    }

    /// `SetDebugLogging` (no categories: all of them); `B` is the version's Boolean.
    pub(crate) fn set_debug_logging<B: From<bool>>(
        &self,
        f: unsafe extern "C" fn(Ptr, B, usize, *const *const c_char) -> Raw,
        on: bool,
        categories: &[CString],
    ) -> Status {
        let cats: Vec<*const c_char> = categories.iter().map(|c| c.as_ptr()).collect();
        let p = if cats.is_empty() { ptr::null() } else { cats.as_ptr() };
        // SAFETY: live instance; `cats.len()` valid C strings that outlive the call.
        Status::from_raw(unsafe { f(self.c, on.into(), cats.len(), p) })
    }

    /// `fmi2SetupExperiment` or `fmi3EnterInitializationMode`: the same six arguments.
    pub(crate) fn experiment<B: From<bool>>(
        &self,
        f: unsafe extern "C" fn(Ptr, B, f64, f64, B, f64) -> Raw,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        // SAFETY: live instance; scalar arguments only.
        Status::from_raw(unsafe {
            f(
                self.c,
                tolerance.is_some().into(),
                tolerance.unwrap_or(0.0),
                start,
                stop.is_some().into(),
                stop.unwrap_or(0.0),
            )
        })
    }

    /// `CompletedIntegratorStep`: the status, `enterEventMode` and `terminateSimulation`.
    pub(crate) fn completed_integrator_step<B: From<bool> + Default + PartialEq>(
        &self,
        f: unsafe extern "C" fn(Ptr, B, *mut B, *mut B) -> Raw,
        no_set_prior: bool,
    ) -> (Status, (bool, bool)) {
        let (mut enter, mut term) = (B::default(), B::default());
        // SAFETY: live instance; both flags are writable.
        let st = Status::from_raw(unsafe { f(self.c, no_set_prior.into(), &mut enter, &mut term) });
        (st, (enter != B::default(), term != B::default()))
    }

    /// `GetDirectionalDerivative`, or FMI 3's `GetAdjointDerivative` (`adjoint`): `seed` holds
    /// one value per known and `out` one per unknown, the other way round for the adjoint
    /// (`function` names the call in a length error).
    pub(crate) fn derivative(
        &self,
        function: &'static str,
        f: impl DerivativeFn,
        adjoint: bool,
        (unknowns, knowns): (&[u32], &[u32]),
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<Status> {
        // Forward: seed per known, sensitivity per unknown; adjoint: the other way round.
        let (ns, no) = if adjoint { (unknowns.len(), knowns.len()) } else { (knowns.len(), unknowns.len()) };
        check_len(function, ns, seed.len())?;
        check_len(function, no, out.len())?;
        // SAFETY: live instance; `seed` and `out` hold as many values as the call reads and
        // writes (checked above).
        Ok(Status::from_raw(unsafe { f.call(self.c, unknowns, knowns, seed, out) }))
    }

    fn own(&self, s: &State) -> Result<()> {
        if s.owner == self.id && !s.ptr.is_null() {
            Ok(())
        } else {
            Err(Error::ForeignState)
        }
    }

    /// `GetFMUstate` into a new state.
    pub(crate) fn get_state(&self, f: StateFn) -> (Status, Option<State>) {
        let mut p: Ptr = ptr::null_mut();
        // SAFETY: live instance; `*p` is null, so the FMU allocates a new state.
        let st = Status::from_raw(unsafe { f(self.c, &mut p) });
        (st, (!p.is_null()).then_some(State { ptr: p, owner: self.id }))
    }

    /// `GetFMUstate` over an existing state of this instance (in place).
    pub(crate) fn update_state(&self, f: StateFn, s: &mut State) -> Result<Status> {
        self.own(s)?;
        let mut p = s.ptr;
        // SAFETY: live instance; `p` is a state this instance issued and has not freed.
        let st = Status::from_raw(unsafe { f(self.c, &mut p) });
        if !p.is_null() {
            s.ptr = p;
        }
        Ok(st)
    }

    /// `SetFMUstate`.
    pub(crate) fn set_state(&self, f: unsafe extern "C" fn(Ptr, Ptr) -> Raw, s: &State) -> Result<Status> {
        self.own(s)?;
        // SAFETY: live instance; `s` is a state this instance issued and has not freed.
        Ok(Status::from_raw(unsafe { f(self.c, s.ptr) }))
    }

    /// `FreeFMUstate`.
    pub(crate) fn free_state(&self, f: StateFn, mut s: State) -> Result<Status> {
        self.own(&s)?;
        // SAFETY: live instance; `s` is a state this instance issued, freed once here (it is
        // consumed).
        Ok(Status::from_raw(unsafe { f(self.c, &mut s.ptr) }))
    }

    /// `SerializedFMUstateSize`, then `SerializeFMUstate` (`B` is the version's byte).
    pub(crate) fn serialize<B>(
        &self,
        size: unsafe extern "C" fn(Ptr, Ptr, *mut usize) -> Raw,
        f: unsafe extern "C" fn(Ptr, Ptr, *mut B, usize) -> Raw,
        s: &State,
    ) -> Result<(Status, Vec<u8>)> {
        self.own(s)?;
        let mut n = 0usize;
        // SAFETY: live instance; a state of this instance; `n` is writable.
        let st = Status::from_raw(unsafe { size(self.c, s.ptr, &mut n) });
        if !st.is_success() {
            return Ok((st, Vec::new()));
        }
        let mut buf = vec![0u8; n];
        // SAFETY: live instance; a state of this instance; a buffer of `n` initialised bytes
        // (`B` is a byte).
        let st = Status::from_raw(unsafe { f(self.c, s.ptr, buf.as_mut_ptr().cast(), n) });
        Ok((st, buf))
    }

    /// `DeSerializeFMUstate` into a new state, or over `into` (in place).
    pub(crate) fn deserialize<B>(
        &self,
        f: unsafe extern "C" fn(Ptr, *const B, usize, *mut Ptr) -> Raw,
        bytes: &[u8],
        into: Option<&mut State>,
    ) -> Result<(Status, Option<State>)> {
        let mut p = match &into {
            Some(s) => {
                self.own(s)?;
                s.ptr
            }
            None => ptr::null_mut(),
        };
        // SAFETY: live instance; `bytes.len()` readable bytes; `p` is null or a state of this
        // instance.
        let st = Status::from_raw(unsafe { f(self.c, bytes.as_ptr().cast(), bytes.len(), &mut p) });
        match into {
            Some(s) => {
                if !p.is_null() {
                    s.ptr = p;
                }
                Ok((st, None))
            }
            None => Ok((st, (!p.is_null()).then_some(State { ptr: p, owner: self.id }))),
        }
    }
}

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: the instance came from an `Instantiate` call of the library `free` belongs to
        // and is freed exactly once, here; the component holding the handle drops its log sink
        // and its library after it.
        unsafe { (self.free)(self.c) };
    }
}

/// One live FMI 2.0 component with its library and log sink.
pub(crate) struct Component {
    // Declared first: freed before the log sink and the library go.
    h: Handle,
    fns: Fmi2Functions,
    sink: Arc<LogSink>,
    lib: Arc<Library>,
}

/// The arguments of an `Instantiate` call of either version (`I` is its interface).
pub(crate) struct Instantiate<'a, I> {
    pub name: &'a CStr,
    pub interface: I,
    /// FMI 2's GUID, FMI 3's instantiation token.
    pub token: &'a CStr,
    /// FMI 2's resource URI, FMI 3's resource path.
    pub resource: Option<&'a CStr>,
    pub visible: bool,
    pub logging_on: bool,
}

pub(crate) fn check_len(function: &'static str, references: usize, values: usize) -> Result<()> {
    if references == values {
        Ok(())
    } else {
        Err(Error::LengthMismatch { function, references, values })
    }
}

impl Component {
    /// `fmi2Instantiate`; on NULL, the messages logged during the call.
    pub(crate) fn instantiate(
        lib: &Arc<Library>,
        a: &Instantiate<'_, Interface>,
    ) -> std::result::Result<Component, Vec<Message>> {
        let sink = Arc::new(LogSink::default());
        let callbacks = fmi2CallbackFunctions {
            logger: Some(spherebot_master_logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: Arc::as_ptr(&sink).cast_mut().cast(),
        };
        let ty = match a.interface {
            Interface::CoSimulation => fmi2Type_fmi2CoSimulation,
            Interface::ModelExchange => fmi2Type_fmi2ModelExchange,
        };
        let resource = a.resource.map_or(ptr::null(), CStr::as_ptr);
        // SAFETY: every string is NUL-terminated and lives past the call; the callback struct
        // lives past the call (the FMU must copy it); the logger is the trampoline with the
        // fmi2CallbackLogger signature and the environment is `sink`, which this component owns.
        let c = unsafe {
            (lib.fns.fmi2Instantiate)(
                a.name.as_ptr(),
                ty,
                a.token.as_ptr(),
                resource,
                &callbacks,
                a.visible as fmi2Boolean,
                a.logging_on as fmi2Boolean,
            )
        };
        if c.is_null() {
            return Err(sink.all());
        }
        Ok(Component { h: Handle::new(c, lib.fns.fmi2FreeInstance), fns: lib.fns, sink, lib: lib.clone() })
    }

    pub(crate) fn sink(&self) -> &LogSink {
        &self.sink
    }

    pub(crate) fn library(&self) -> &Arc<Library> {
        &self.lib
    }

    /// The instance, for the calls both versions share.
    pub(crate) fn h(&self) -> &Handle {
        &self.h
    }

    /// The Co-Simulation table (always present).
    pub(crate) fn fns(&self) -> Result<&Fmi2Functions> {
        Ok(&self.fns)
    }

    /// The Model Exchange table; an error naming the first function the library lacks.
    pub(crate) fn me(&self) -> Result<&Fmi2MeFunctions> {
        self.lib.model_exchange_functions()
    }

    /// The raw component and the function table: the low-level escape.
    pub(crate) fn raw(&self) -> (&Fmi2Functions, fmi2Component) {
        (&self.fns, self.h.c)
    }

    /// The Model Exchange table, for the low-level escape.
    pub(crate) fn raw_me(&self) -> Result<(&Fmi2MeFunctions, fmi2Component)> {
        Ok((self.me()?, self.h.c))
    }

    pub(crate) fn do_step(&self, t: f64, h: f64, no_set_prior: bool) -> Status {
        // SAFETY: live component; scalar arguments only.
        Status::from_raw(unsafe { (self.fns.fmi2DoStep)(self.h.c, t, h, no_set_prior as fmi2Boolean) })
    }

    pub(crate) fn get_status(&self, kind: fmi2StatusKind) -> (Status, Status) {
        let mut v: fmi2Status = fmi2Status_fmi2Error;
        // SAFETY: live component; `v` is writable.
        let st = Status::from_raw(unsafe { (self.fns.fmi2GetStatus)(self.h.c, kind, &mut v) });
        (st, Status::from_raw(v))
    }

    pub(crate) fn get_real_status(&self, kind: fmi2StatusKind) -> (Status, f64) {
        let mut v = f64::NAN;
        // SAFETY: live component; `v` is writable.
        let st = Status::from_raw(unsafe { (self.fns.fmi2GetRealStatus)(self.h.c, kind, &mut v) });
        (st, v)
    }

    pub(crate) fn get_integer_status(&self, kind: fmi2StatusKind) -> (Status, i32) {
        let mut v = 0;
        // SAFETY: live component; `v` is writable.
        let st = Status::from_raw(unsafe { (self.fns.fmi2GetIntegerStatus)(self.h.c, kind, &mut v) });
        (st, v)
    }

    pub(crate) fn get_boolean_status(&self, kind: fmi2StatusKind) -> (Status, fmi2Boolean) {
        let mut v = 0;
        // SAFETY: live component; `v` is writable.
        let st = Status::from_raw(unsafe { (self.fns.fmi2GetBooleanStatus)(self.h.c, kind, &mut v) });
        (st, v)
    }

    pub(crate) fn get_string_status(&self, kind: fmi2StatusKind) -> (Status, Option<String>) {
        let mut v: fmi2String = ptr::null();
        // SAFETY: live component; `v` is writable.
        let st = Status::from_raw(unsafe { (self.fns.fmi2GetStringStatus)(self.h.c, kind, &mut v) });
        (st, if st.is_success() { copy_c_string(v) } else { None })
    }

    pub(crate) fn new_discrete_states(&self) -> Result<(Status, EventInfo)> {
        let f = self.me()?.fmi2NewDiscreteStates;
        let mut e = fmi2EventInfo::default();
        // SAFETY: live component; `e` is a writable fmi2EventInfo.
        let st = Status::from_raw(unsafe { f(self.h.c, &mut e) });
        Ok((
            st,
            EventInfo {
                new_discrete_states_needed: e.newDiscreteStatesNeeded != 0,
                terminate_simulation: e.terminateSimulation != 0,
                nominals_of_continuous_states_changed: e.nominalsOfContinuousStatesChanged != 0,
                values_of_continuous_states_changed: e.valuesOfContinuousStatesChanged != 0,
                next_event_time: (e.nextEventTimeDefined != 0).then_some(e.nextEventTime),
            },
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trampoline_formats_varargs_and_survives_null_pointers() {
        let sink = LogSink::default();
        let env: *mut c_void = (&sink as *const LogSink).cast_mut().cast();
        let long = "y".repeat(2000);
        let long_c = CString::new(long.clone()).unwrap();
        // SAFETY: calls the trampoline as an FMU would: NUL-terminated strings (or null where an
        // FMU might pass null), varargs matching the format, `env` a live sink.
        unsafe {
            spherebot_master_logger(
                env,
                c"inst".as_ptr(),
                1,
                c"cat".as_ptr(),
                c"%s=%d (100%%)".as_ptr(),
                c"x".as_ptr(),
                5i32,
            );
            spherebot_master_logger(env, ptr::null(), 3, ptr::null(), c"no category".as_ptr());
            spherebot_master_logger(env, c"inst".as_ptr(), 99, c"cat".as_ptr(), ptr::null());
            spherebot_master_logger(env, c"inst".as_ptr(), 0, c"cat".as_ptr(), c"%s".as_ptr(), long_c.as_ptr());
            spherebot_master_logger(ptr::null_mut(), c"inst".as_ptr(), 0, c"cat".as_ptr(), c"no sink".as_ptr());
        }
        let m = sink.all();
        assert_eq!(m.len(), 4);
        assert_eq!((m[0].status, m[0].category.as_str(), m[0].text.as_str()), (Status::Warning, "cat", "x=5 (100%)"));
        assert_eq!((m[1].status, m[1].category.as_str(), m[1].text.as_str()), (Status::Error, "", "no category"));
        assert_eq!(m[2].status, Status::Invalid(99));
        assert!(m[2].text.contains("null"));
        assert_eq!(m[3].text, long, "longer than the trampoline's stack buffer");
        assert_eq!(sink.count(), 4);
        assert_eq!(sink.since(3).len(), 1);
    }

    #[test]
    fn the_sink_keeps_the_last_messages_and_counts_all() {
        let sink = LogSink::default();
        for k in 0..KEPT_MESSAGES + 5 {
            sink.push(Message { status: Status::Ok, category: String::new(), text: k.to_string() });
        }
        assert_eq!(sink.count(), KEPT_MESSAGES + 5);
        assert_eq!(sink.all().len(), KEPT_MESSAGES);
        assert_eq!(sink.all()[0].text, "5");
        let last = sink.since(KEPT_MESSAGES + 3);
        assert_eq!(
            last.iter().map(|m| m.text.as_str()).collect::<Vec<_>>(),
            [(KEPT_MESSAGES + 3).to_string(), (KEPT_MESSAGES + 4).to_string()]
        );
        assert_eq!(sink.since(0).len(), KEPT_MESSAGES, "older messages are gone");
    }

    #[test]
    fn a_missing_library_is_an_error_naming_it() {
        let e = Library::load("/nonexistent/x.so").unwrap_err();
        assert!(matches!(e, Error::Load { .. }));
        assert!(e.to_string().contains("/nonexistent/x.so"));
        assert!(std::error::Error::source(&e).is_some(), "the cause is kept");
    }
}
