//! Every `extern "C"` symbol of the FMU: the 44 FMI 2.0 functions (25
//! common, 9 Co-Simulation, 10 Model Exchange). Nothing else in the crate is
//! unsafe.
//!
//! * **Handles.** An `fmi2Component` or `fmi2FMUstate` handed to the master is
//!   not a pointer but a number issued from a counter and kept in a registry;
//!   it is never dereferenced. Each call looks its handle up first, so a
//!   foreign, freed or never-issued handle gets fmi2Error (a double
//!   fmi2FreeInstance is a no-op) instead of undefined behaviour, and a
//!   number is never issued twice, so a stale handle cannot reach a newer
//!   instance.
//! * **Buffers.** Arrays the FMU fills (`value` of fmi2GetReal, the buffer of
//!   fmi2SerializeFMUstate) are written through `MaybeUninit` or raw copies,
//!   never read or turned into `&mut [T]` over the master's uninitialised memory.
//!   Every pointer is checked for null and alignment, every length against
//!   `isize::MAX` bytes.
//! * **Panics.** Each body runs inside `catch_unwind`; a panic is logged,
//!   answered with fmi2Error and poisons its instance until fmi2Reset or
//!   fmi2FreeInstance.
//! * **Threads.** Different instances may be called from different threads.
//!   Each instance sits behind its own mutex; a second call on the same
//!   instance while one runs (illegal for a master) gets fmi2Error. The
//!   logger is called after the instance is unlocked, so it may call the FMU.

use std::cell::RefCell;
use std::cell::UnsafeCell;
use std::collections::BTreeMap;
use std::ffi::{c_char, c_void, CStr, CString};
use std::mem::{size_of, MaybeUninit};
use std::ops::{Deref, DerefMut};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use fmi_sys::fmi2::*;

use crate::error::FmuError;
use crate::instance::{Category, Core, Func, Instance, Interface, LogMessage, Product, Status};
use crate::state_bytes;

#[cfg(test)]
mod tests;

/// Checks each function's signature against fmi-sys's binding of it (`name:
/// TYPE`) at compile time.
macro_rules! check_signatures {
    ($(#[doc = $doc:literal])* [$n:literal] $($f:ident: $t:ident),* $(,)?) => { $( const _: $t = Some($f); )* };
}

/// Writes the list of FMI 2's exported functions (`EXPORTED_FUNCTIONS`) and
/// checks their signatures: one list for both.
macro_rules! exported_functions {
    ($(#[doc = $doc:literal])* [$n:literal] $($f:ident: $t:ident),* $(,)?) => {
        $(#[doc = $doc])*
        pub const EXPORTED_FUNCTIONS: [&str; $n] = [$(stringify!($f)),*];
        check_signatures! { [$n] $($f: $t),* }
    };
}

/// The FMI 3.0 functions: a child module, so that they share this module's
/// registry, handles and pointer checks.
#[path = "fmi3/ffi.rs"]
mod fmi3;

/// The FMI version an instance was created through, with its version's
/// logger (FMI 2's is variadic, FMI 3's takes the message). A handle is only
/// accepted by the functions of its own version.
#[derive(Clone, Copy)]
enum Api {
    Fmi2(fmi2CallbackLogger),
    Fmi3(fmi_sys::fmi3::fmi3LogMessageCallback, crate::fmi3::Kind),
}

/// The master's `componentEnvironment`, passed back to its logger unchanged.
#[derive(Clone, Copy)]
struct Env(fmi2ComponentEnvironment);

// SAFETY: the FMU never dereferences the pointer; it only hands it back to the master's logger,
// which is what the master gave it for. FMI lets the master call an instance from any thread.
unsafe impl Send for Env {}
// SAFETY: as above: the pointer is only copied, never dereferenced.
unsafe impl Sync for Env {}

/// An instance's cell of exclusive access. FMI forbids concurrent calls on
/// one instance, so a call that finds it busy gets an error
/// ([`FmuError::Busy`]) rather than waiting; only fmi2FreeInstance waits.
/// Entering is one atomic read-modify-write, leaving a plain release store
/// (a `Mutex` pays a second read-modify-write to leave, for waiters this
/// cell never has).
pub(crate) struct Exclusive<T> {
    busy: AtomicBool,
    value: UnsafeCell<T>,
}

// SAFETY: `value` is reached only through an `Entered`, and the `busy` flag
// (acquired with Acquire, released with Release) lets at most one exist at a
// time, so the cell hands a `T` from thread to thread but never shares one:
// `T: Send` suffices, as for `Mutex<T>`.
unsafe impl<T: Send> Sync for Exclusive<T> {}

impl<T> Exclusive<T> {
    pub(crate) fn new(value: T) -> Self {
        Exclusive { busy: AtomicBool::new(false), value: UnsafeCell::new(value) }
    }

    /// Exclusive access, or `None` while another call holds it.
    fn try_enter(&self) -> Option<Entered<'_, T>> {
        self.busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .ok()
            .map(|_| Entered { cell: self })
    }

    /// Exclusive access, waiting for a call in progress to leave.
    fn enter(&self) -> Entered<'_, T> {
        loop {
            if let Some(e) = self.try_enter() {
                return e;
            }
            std::thread::yield_now();
        }
    }
}

/// Exclusive access to an [`Exclusive`]'s value, until dropped.
struct Entered<'a, T> {
    cell: &'a Exclusive<T>,
}

impl<T> Deref for Entered<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        // SAFETY: this `Entered` holds the busy flag, so no other reference to the value exists.
        unsafe { &*self.cell.value.get() }
    }
}

impl<T> DerefMut for Entered<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        // SAFETY: as in `deref`; `&mut self` makes this the only reference through this `Entered`.
        unsafe { &mut *self.cell.value.get() }
    }
}

impl<T> Drop for Entered<'_, T> {
    fn drop(&mut self) {
        self.cell.busy.store(false, Ordering::Release);
    }
}

/// What an `fmi2Component` handle refers to.
struct Component {
    /// Its own handle (for the states it owns).
    handle: usize,
    api: Api,
    env: Env,
    cname: CString,
    inst: Exclusive<Instance>,
}

/// An issued `fmi2FMUstate`: the state and the instance that made it.
struct StateSlot {
    /// Handle of the instance whose fmi2GetFMUstate or fmi2DeSerializeFMUstate made it.
    owner: usize,
    core: Arc<Core>,
}

/// Every live handle. Handles of instances and states come from one counter,
/// so a state handle is never a valid instance handle and no number returns.
/// Each handle carries this loaded copy's random tag in its upper half, so
/// that a handle of another copy of the library (loaded from another path
/// into the same process) is unknown here, not another copy's instance.
struct Registry {
    /// This copy's tag, in the upper half of every handle (0 until the first handle).
    tag: usize,
    next: usize,
    instances: BTreeMap<usize, Arc<Component>>,
    states: BTreeMap<usize, StateSlot>,
}

static REGISTRY: Mutex<Registry> =
    Mutex::new(Registry { tag: 0, next: 1, instances: BTreeMap::new(), states: BTreeMap::new() });

/// The registry, locked. The lock order is instance, then registry: a body
/// running on a locked instance may lock the registry, so no code holds the
/// registry while it locks an instance.
fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Bits of a handle below the tag.
const COUNTER_BITS: u32 = usize::BITS / 2;

/// A random, non-zero tag for this loaded copy: std's per-copy random hash
/// keys (seeded from the OS), mixed with this copy's address and the time.
fn copy_tag() -> usize {
    use std::hash::{BuildHasher, Hash, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    (&REGISTRY as *const Mutex<Registry>).addr().hash(&mut h);
    std::time::SystemTime::now().hash(&mut h);
    let tag = (h.finish() as usize) & ((1 << (usize::BITS - COUNTER_BITS)) - 1);
    tag.max(1)
}

impl Registry {
    fn issue(&mut self) -> usize {
        if self.tag == 0 {
            self.tag = copy_tag();
        }
        let n = self.next;
        // 2^32 handles at one per nanosecond take 4 s of nothing but
        // instantiation; a master that does so gets a clean stop, not a reuse.
        assert!(n < 1 << COUNTER_BITS, "handle counter exhausted");
        self.next += 1;
        (self.tag << COUNTER_BITS) | n
    }
}

fn handle_of<T>(p: *mut T) -> usize {
    p.addr()
}

fn to_handle(h: usize) -> *mut c_void {
    ptr::without_provenance_mut(h)
}

/// How many instances have been freed, bumped under the registry lock at
/// each free: a thread's cached look-up ([`LAST`]) stays valid while this
/// count is what it was when the look-up was made.
static FREED: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// This thread's last look-up: (handle, [`FREED`] before the look-up, the
    /// component). A master calls one instance many times in a row from one
    /// thread; the cache spares each call the registry's lock and a
    /// reference-count round trip.
    static LAST: RefCell<Option<(usize, u64, Arc<Component>)>> = const { RefCell::new(None) };
}

/// Run `f` on the live component behind handle `c` (`None`: null, unknown
/// or freed), from this thread's cache when no instance was freed since.
fn on_component<R>(c: *mut c_void, f: impl FnOnce(Option<&Component>) -> R) -> R {
    let h = handle_of(c);
    if h == 0 {
        return f(None);
    }
    let freed = FREED.load(Ordering::Acquire);
    LAST.with(|last| {
        // A call made by the master's logger during a call (on this thread)
        // finds the cache borrowed; it then looks up without caching.
        let hit =
            last.try_borrow().ok().filter(|e| matches!(e.as_ref(), Some((lh, lf, _)) if *lh == h && *lf == freed));
        if let Some(entry) = hit {
            return f(entry.as_ref().map(|e| &*e.2));
        }
        let comp = registry().instances.get(&h).cloned();
        if let (Some(comp), Ok(mut entry)) = (&comp, last.try_borrow_mut()) {
            *entry = Some((h, freed, comp.clone()));
        }
        f(comp.as_deref())
    })
}

fn state_core(s: fmi2FMUstate) -> Option<Arc<Core>> {
    if s.is_null() {
        return None;
    }
    registry().states.get(&handle_of(s)).map(|slot| slot.core.clone())
}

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

/// Call the master's logger: FMI 2's with format "%s" and `text` as its
/// argument, FMI 3's with the message in FMI 3's words.
fn emit(api: Api, env: Env, name: &CStr, status: Status, category: &str, text: &str) {
    let logger = match api {
        Api::Fmi2(logger) => logger,
        Api::Fmi3(logger, _) => return fmi3::emit(logger, env, status, category, text),
    };
    if let Some(log) = logger {
        let cat = c_text(category);
        let msg = c_text(text);
        // SAFETY: the logger is the master's callback with the fmi2CallbackLogger signature; every
        // string passed is a valid NUL-terminated C string that outlives the call, and the format
        // "%s" consumes exactly the one string argument given.
        unsafe { log(env.0, name.as_ptr(), code(status), cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr()) };
    }
}

fn flush(comp: &Component, msgs: Vec<LogMessage>) {
    for m in msgs {
        emit(comp.api, comp.env, &comp.cname, m.status, m.category.name(), &m.text);
    }
}

/// Run `f` on the instance behind handle `c`, catching panics, then hand the
/// queued messages to the logger (with the instance unlocked). An unknown
/// handle gets fmi2Error (there is no logger to tell).
fn with(c: fmi2Component, fname: &'static str, f: impl FnOnce(&mut Instance) -> Status) -> fmi2Status {
    on_component(c, |comp| match comp {
        Some(comp) if matches!(comp.api, Api::Fmi2(_)) => with_component(comp, fname, f),
        _ => ERROR,
    })
}

/// [`with`] on a component already looked up (of either version).
fn with_component(comp: &Component, fname: &'static str, f: impl FnOnce(&mut Instance) -> Status) -> fmi2Status {
    let (status, msgs) = {
        let mut inst = match comp.inst.try_enter() {
            Some(g) => g,
            None => {
                let e = FmuError::Busy { func: fname };
                emit(comp.api, comp.env, &comp.cname, e.status(), e.category().name(), &e.to_string());
                return code(e.status());
            }
        };
        let status = match catch_unwind(AssertUnwindSafe(|| f(&mut inst))) {
            Ok(s) => s,
            Err(p) => inst.poison(fname, panic_text(p.as_ref())),
        };
        (status, inst.has_messages().then(|| inst.take_messages()))
    };
    if let Some(msgs) = msgs {
        if catch_unwind(AssertUnwindSafe(|| flush(comp, msgs))).is_err() {
            return ERROR;
        }
    }
    code(status)
}

/// Is `n` elements of `T` a length a slice may have (at most `isize::MAX` bytes)?
fn fits<T>(n: usize) -> bool {
    n.checked_mul(size_of::<T>()).is_some_and(|b| b <= isize::MAX as usize)
}

/// Check a C array of `n` elements for null, alignment and length: `Ok(false)`
/// for an empty one (whatever the pointer), `Ok(true)` for one a slice may cover.
fn check_array<T>(p: *const T, n: usize, func: &'static str, what: &'static str) -> Result<bool, FmuError> {
    if n == 0 {
        Ok(false)
    } else if p.is_null() {
        Err(FmuError::NullPointer { func, what })
    } else if !p.is_aligned() {
        Err(FmuError::Misaligned { func, what })
    } else if !fits::<T>(n) {
        Err(FmuError::TooLong { func, what, n })
    } else {
        Ok(true)
    }
}

/// A slice over a C array the master filled, checked for null, alignment and length.
///
/// # Safety
/// If `p` is non-null, aligned and `n > 0`, `p` must point to `n` initialised values valid and
/// not written to for `'a`.
unsafe fn slice<'a, T>(p: *const T, n: usize, func: &'static str, what: &'static str) -> Result<&'a [T], FmuError> {
    if !check_array(p, n, func, what)? {
        return Ok(&[]);
    }
    // SAFETY: non-null, aligned, at most isize::MAX bytes, and by the contract `n` valid values.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A slice of possibly uninitialised places over a C array the FMU fills. `MaybeUninit<T>`
/// has no validity invariant, so this is sound over the master's uninitialised memory; the
/// places are only written.
///
/// # Safety
/// If `p` is non-null, aligned and `n > 0`, `p` must point to `n` writable places of `T`, not
/// aliased during `'a`.
unsafe fn out_slice<'a, T>(
    p: *mut T,
    n: usize,
    func: &'static str,
    what: &'static str,
) -> Result<&'a mut [MaybeUninit<T>], FmuError> {
    if !check_array(p, n, func, what)? {
        return Ok(&mut []);
    }
    // SAFETY: non-null, aligned, at most isize::MAX bytes; `n` writable places by the
    // contract; MaybeUninit<T> has the layout of T and accepts uninitialised bytes.
    Ok(unsafe { std::slice::from_raw_parts_mut(p.cast::<MaybeUninit<T>>(), n) })
}

/// Check a pointer to one value for null and alignment.
fn one<T>(p: *const T, func: &'static str, what: &'static str) -> Result<(), FmuError> {
    if p.is_null() {
        Err(FmuError::NullPointer { func, what })
    } else if !p.is_aligned() {
        Err(FmuError::Misaligned { func, what })
    } else {
        Ok(())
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

exported_functions! {
    /// The 44 functions this FMU exports, as a master looks them up (25 common,
    /// 9 Co-Simulation, 10 Model Exchange).
    [44]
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

/// Switch log categories on or off (errors and fatal errors are always logged).
///
/// # Safety
/// `categories` points to `n` pointers, each null or a valid C string, when non-null and `n > 0`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    // SAFETY: `categories` per this function's contract.
    with(c, F, |inst| unsafe { debug_logging(inst, on != 0, n, categories, F) })
}

/// Create an instance for Model Exchange or Co-Simulation (`fmuType`).
/// Returns NULL (and logs why) on a GUID mismatch, an unknown fmuType, a
/// missing or empty instance name.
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
    const F: &str = "fmi2Instantiate";
    let r = catch_unwind(AssertUnwindSafe(|| {
        if one(functions, F, "functions").is_err() {
            return ptr::null_mut();
        }
        // SAFETY: non-null, aligned and valid for the duration of the call per the contract; copied here.
        let cb = unsafe { *functions };
        let env = Env(cb.componentEnvironment);
        // SAFETY: null or valid C strings per the contract; all are copied.
        let (name, guid, resources) = unsafe { (string(instanceName), string(fmuGUID), string(fmuResourceLocation)) };
        let cname = c_text(name.as_deref().unwrap_or(""));
        let fail = |e: FmuError| {
            emit(Api::Fmi2(cb.logger), env, &cname, e.status(), e.category().name(), &e.to_string());
            ptr::null_mut()
        };
        let Some(name) = name else {
            return fail(FmuError::NullPointer { func: F, what: "instanceName" });
        };
        let Some(guid) = guid else {
            return fail(FmuError::NullPointer { func: F, what: "fmuGUID" });
        };
        #[allow(non_upper_case_globals)]
        let interface = match fmuType {
            fmi2Type_fmi2ModelExchange => Interface::ModelExchange,
            fmi2Type_fmi2CoSimulation => Interface::CoSimulation,
            other => return fail(FmuError::UnknownFmuType(other as i64)),
        };
        match Instance::new(&name, &guid, interface, resources.as_deref(), loggingOn != 0) {
            Ok(inst) => register(inst, Api::Fmi2(cb.logger), env, cname.clone()),
            Err(e) => fail(e),
        }
    }));
    r.unwrap_or(ptr::null_mut())
}

/// Issue a handle for a new instance of `api` and pass its first messages to the logger.
fn register(mut inst: Instance, api: Api, env: Env, cname: CString) -> *mut c_void {
    let msgs = inst.take_messages();
    let mut reg = registry();
    let handle = reg.issue();
    let comp = Arc::new(Component { handle, api, env, cname, inst: Exclusive::new(inst) });
    reg.instances.insert(handle, comp.clone());
    drop(reg);
    flush(&comp, msgs);
    to_handle(handle)
}

/// The body of fmi2SetDebugLogging and fmi3SetDebugLogging: the `n` category
/// names of `categories`, copied, switched on or off.
///
/// # Safety
/// `categories` points to `n` pointers, each null or a valid C string, when non-null and `n > 0`.
unsafe fn debug_logging(
    inst: &mut Instance,
    on: bool,
    n: usize,
    categories: *const fmi2String,
    fname: &'static str,
) -> Status {
    // SAFETY: `categories` holds `n` pointers when non-null, per the contract.
    let cats = match unsafe { slice(categories, n, fname, "categories") } {
        Ok(cats) => cats,
        Err(e) => return inst.fail(e),
    };
    let mut names = Vec::with_capacity(n);
    for p in cats {
        // SAFETY: each entry is a valid C string or null, per the contract.
        match unsafe { string(*p) } {
            Some(s) => names.push(s),
            None => return inst.fail(FmuError::NullPointer { func: fname, what: "a category name" }),
        }
    }
    inst.set_debug_logging(on, &names)
}

/// Free an instance and every FMU state it made. NULL, an unknown handle and
/// a second free of the same handle are no-ops.
///
/// # Safety
/// None: `c` is only looked up, never dereferenced.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    free_instance(c, "fmi2FreeInstance", |api| matches!(api, Api::Fmi2(_)));
}

/// Free the instance behind `c` if `ours` accepts its version (a handle of the
/// other version is left alone), with every FMU state it made.
fn free_instance(c: *mut c_void, fname: &'static str, ours: fn(&Api) -> bool) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let comp = {
            let mut reg = registry();
            if !reg.instances.get(&handle_of(c)).is_some_and(|comp| ours(&comp.api)) {
                return;
            }
            let Some(comp) = reg.instances.remove(&handle_of(c)) else {
                return;
            };
            reg.states.retain(|_, slot| slot.owner != comp.handle);
            FREED.fetch_add(1, Ordering::Release);
            comp
        };
        // Drop this thread's cached reference now (other threads' go stale with FREED).
        LAST.with(|last| {
            if let Ok(mut entry) = last.try_borrow_mut() {
                if entry.as_ref().is_some_and(|e| e.0 == comp.handle) {
                    *entry = None;
                }
            }
        });
        let msgs = {
            let mut inst = comp.inst.enter();
            inst.log(Status::Ok, Category::Calls, fname);
            inst.take_messages()
        };
        flush(&comp, msgs);
    }));
}

/// Fix tolerance, start and stop time.
///
/// # Safety
/// None: `c` is only looked up, never dereferenced.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetupExperiment", |inst| {
        inst.setup_experiment(
            (toleranceDefined != 0).then_some(tolerance),
            startTime,
            (stopTimeDefined != 0).then_some(stopTime),
        )
    })
}

/// Generates the functions that take only the instance: each runs `$body` on it, with `$f` its
/// own name.
macro_rules! instance_functions {
    ($($(#[doc = $doc:literal])* $name:ident => |$inst:ident, $f:ident| $body:expr;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        /// None: `c` is only looked up, never dereferenced.
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi2Component) -> fmi2Status {
            let $f = stringify!($name);
            with(c, $f, |$inst| $body)
        }
    )*};
}

instance_functions! {
    /// Enter initialization mode (the plant is built from the parameters).
    fmi2EnterInitializationMode => |inst, _f| inst.enter_initialization_mode();
    /// Leave initialization mode.
    fmi2ExitInitializationMode => |inst, _f| inst.exit_initialization_mode();
    /// Terminate.
    fmi2Terminate => |inst, _f| inst.terminate();
    /// Reset to the instantiated state with all start values (clears a poisoned instance).
    fmi2Reset => |inst, _f| inst.reset();
    /// No asynchronous steps: fmi2Error.
    fmi2CancelStep => |inst, _f| inst.cancel_step();
    /// Enter Event Mode (Model Exchange).
    fmi2EnterEventMode => |inst, f| inst.enter_event_mode(f);
    /// Enter Continuous-Time Mode (Model Exchange).
    fmi2EnterContinuousTimeMode => |inst, f| inst.enter_continuous_time_mode(f);
}

/// A C array of the master's: values the FMU reads (`*const T`) or places
/// it fills (`*mut T`, a getter's).
trait CArray<'a> {
    /// A getter's array.
    const GET: bool;
    /// The checked slice.
    type Slice;
    /// The slice over `n` elements, checked for null, alignment and length.
    ///
    /// # Safety
    /// As for [`slice`] (`*const T`) or [`out_slice`] (`*mut T`).
    unsafe fn checked(self, n: usize, func: &'static str, what: &'static str) -> Result<Self::Slice, FmuError>;
    /// The pointer checked for null and alignment only (it is never read or written).
    fn check_one(self, func: &'static str, what: &'static str) -> Result<(), FmuError>;
}

impl<'a, T: 'a> CArray<'a> for *const T {
    const GET: bool = false;
    type Slice = &'a [T];
    unsafe fn checked(self, n: usize, func: &'static str, what: &'static str) -> Result<&'a [T], FmuError> {
        // SAFETY: per the trait method's contract.
        unsafe { slice(self, n, func, what) }
    }
    fn check_one(self, func: &'static str, what: &'static str) -> Result<(), FmuError> {
        one(self, func, what)
    }
}

impl<'a, T: 'a> CArray<'a> for *mut T {
    const GET: bool = true;
    type Slice = &'a mut [MaybeUninit<T>];
    unsafe fn checked(self, n: usize, func: &'static str, what: &'static str) -> Result<Self::Slice, FmuError> {
        // SAFETY: per the trait method's contract.
        unsafe { out_slice(self, n, func, what) }
    }
    fn check_one(self, func: &'static str, what: &'static str) -> Result<(), FmuError> {
        one(self, func, what)
    }
}

/// A getter's reading of the variables or a setter's applying of the values.
type ValuesBody<'a, P> = fn(&mut Instance, &[u32], <P as CArray<'a>>::Slice) -> Status;

/// `vr` and the values of a getter or setter, checked in this order (`names`:
/// the two arguments' names).
///
/// # Safety
/// `vr` points to `nvr` values and `values` to `n_values` values (writable places for a
/// getter) when non-null.
unsafe fn value_args<'a, P: CArray<'a>>(
    vr: *const fmi2ValueReference,
    nvr: usize,
    values: P,
    n_values: usize,
    fname: &'static str,
    names: (&'static str, &'static str),
) -> Result<(&'a [u32], P::Slice), FmuError> {
    // SAFETY: per this function's contract.
    unsafe { Ok((slice(vr, nvr, fname, names.0)?, values.checked(n_values, fname, names.1)?)) }
}

/// The answer of a getter or setter of a type without variables: `vr`
/// checked, `values` only checked for null and alignment when there is a
/// reference (it is never read or written), then fmi2OK for none and an error
/// naming the first.
///
/// # Safety
/// `vr` points to `nvr` values when non-null.
unsafe fn no_variables<'a, P: CArray<'a>>(
    inst: &mut Instance,
    (vr, nvr): (*const fmi2ValueReference, usize),
    values: P,
    fname: &'static str,
    names: (&'static str, &'static str),
) -> Status {
    // SAFETY: per this function's contract.
    let checked = unsafe { slice(vr, nvr, fname, names.0) }.and_then(|v| {
        if nvr > 0 {
            values.check_one(fname, names.1).map(|()| v)
        } else {
            Ok(v)
        }
    });
    match checked {
        Ok(v) if P::GET => inst.get_none(v, fname),
        Ok(v) => inst.set_none(v, fname),
        Err(e) => inst.fail(e),
    }
}

/// The body of fmi2GetReal, fmi2GetInteger, fmi2SetReal and fmi2SetInteger:
/// `body` reads the variables into `value` or applies it.
///
/// # Safety
/// `vr` and `value` point to `nvr` values (writable places for a getter) when non-null.
unsafe fn typed_values<'a, P: CArray<'a>>(
    c: fmi2Component,
    fname: &'static str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: P,
    body: ValuesBody<'a, P>,
) -> fmi2Status {
    with(c, fname, |inst| {
        // SAFETY: arrays of `nvr` elements when non-null, per the contract.
        match unsafe { value_args(vr, nvr, value, nvr, fname, ("vr", "value")) } {
            Ok((v, x)) => body(inst, v, x),
            Err(e) => inst.fail(e),
        }
    })
}

/// The body of the getters and setters of the types without variables:
/// `value` is never read or written.
///
/// # Safety
/// `vr` points to `nvr` values when non-null.
unsafe fn no_values<'a, P: CArray<'a>>(
    c: fmi2Component,
    fname: &'static str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: P,
) -> fmi2Status {
    // SAFETY: `vr` holds `nvr` elements when non-null, per the contract; `value` is only checked.
    with(c, fname, |inst| unsafe { no_variables(inst, (vr, nvr), value, fname, ("vr", "value")) })
}

/// Generates the typed getters and setters: each hands its arguments to its
/// body with the instance method (or, for no variables, the direction).
macro_rules! value_functions {
    ($($(#[doc = $doc:literal])* $name:ident($value:ty) => $body:ident$(($arg:expr))?;)*) => {$(
        $(#[doc = $doc])*
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi2Component, vr: *const u32, nvr: usize, value: $value) -> fmi2Status {
            // SAFETY: the arrays per this function's contract.
            unsafe { $body(c, stringify!($name), vr, nvr, value $(, $arg)?) }
        }
    )*};
}

value_functions! {
    /// Read Real variables into `value` (only written, so it may be uninitialised).
    ///
    /// # Safety
    /// `vr` points to `nvr` values and `value` to `nvr` writable places when non-null.
    fmi2GetReal(*mut fmi2Real) => typed_values(Instance::get_real);
    /// Read Integer variables (`integrator`) into `value` (only written).
    ///
    /// # Safety
    /// `vr` points to `nvr` values and `value` to `nvr` writable places when non-null.
    fmi2GetInteger(*mut fmi2Integer) => typed_values(Instance::get_integer);
    /// Read Boolean variables (there are none; `value` is never written).
    ///
    /// # Safety
    /// `vr` points to `nvr` values when non-null.
    fmi2GetBoolean(*mut fmi2Boolean) => no_values;
    /// Read String variables (there are none; `value` is never written).
    ///
    /// # Safety
    /// `vr` points to `nvr` values when non-null.
    fmi2GetString(*mut fmi2String) => no_values;
    /// Set Real variables; non-finite values are refused (nothing is applied).
    ///
    /// # Safety
    /// `vr` and `value` point to `nvr` values when non-null.
    fmi2SetReal(*const fmi2Real) => typed_values(Instance::set_real);
    /// Set Integer variables (`integrator`).
    ///
    /// # Safety
    /// `vr` and `value` point to `nvr` values when non-null.
    fmi2SetInteger(*const fmi2Integer) => typed_values(Instance::set_integer);
    /// Set Boolean variables (there are none; `value` is never read).
    ///
    /// # Safety
    /// `vr` points to `nvr` values when non-null.
    fmi2SetBoolean(*const fmi2Boolean) => no_values;
    /// Set String variables (there are none; `value` is never read).
    ///
    /// # Safety
    /// `vr` points to `nvr` values when non-null.
    fmi2SetString(*const fmi2String) => no_values;
}

/// Store `core` through the master's `state` variable: replace the state in place when
/// `*state` is a live handle, issue a new handle owned by instance `owner` when it is null.
///
/// # Safety
/// `state` is null or points to a readable and writable `fmi2FMUstate` variable.
unsafe fn store(owner: usize, state: *mut fmi2FMUstate, core: Core, func: &'static str) -> Result<(), FmuError> {
    one(state, func, "FMUstate")?;
    // SAFETY: non-null and aligned (checked), readable per the contract.
    let cur = unsafe { state.read() };
    let mut reg = registry();
    if cur.is_null() {
        let h = reg.issue();
        reg.states.insert(h, StateSlot { owner, core: Arc::new(core) });
        drop(reg);
        // SAFETY: non-null and aligned (checked), writable per the contract.
        unsafe { state.write(to_handle(h)) };
        Ok(())
    } else {
        match reg.states.get_mut(&handle_of(cur)) {
            Some(slot) => {
                slot.core = Arc::new(core);
                Ok(())
            }
            None => Err(FmuError::ForeignState { func, what: "*FMUstate" }),
        }
    }
}

/// The names a standard gives the FMU-state argument (FMI 2's `FMUstate`,
/// FMI 3's `FMUState`) and the state it points to.
#[derive(Clone, Copy)]
struct StateNames {
    arg: &'static str,
    deref: &'static str,
}

const FMI2_STATE: StateNames = StateNames { arg: "FMUstate", deref: "*FMUstate" };

/// The FMU-state functions' bodies, shared by FMI 2 and FMI 3 (after each
/// standard's call-sequence check). `owner` is the calling instance's handle.
mod state_calls {
    use super::*;

    /// fmi2OK, or the error answered.
    fn done(inst: &mut Instance, r: Result<(), FmuError>) -> Status {
        match r {
            Ok(()) => Status::Ok,
            Err(e) => inst.fail(e),
        }
    }

    /// Store the state `make` gives through `state` (checked first): in place when `*state` is
    /// a live state, under a new handle owned by `owner` when it is null.
    ///
    /// # Safety
    /// `state` is null or points to a readable and writable state variable.
    pub(super) unsafe fn save(
        inst: &mut Instance,
        owner: usize,
        state: *mut fmi2FMUstate,
        (fname, names): (&'static str, StateNames),
        make: impl FnOnce(&mut Instance) -> Result<Core, Status>,
    ) -> Status {
        if let Err(e) = one(state, fname, names.arg) {
            return inst.fail(e);
        }
        match make(inst) {
            // SAFETY: `state` per this function's contract.
            Ok(core) => done(inst, unsafe { store(owner, state, core, fname) }),
            Err(s) => s,
        }
    }

    /// Restore a saved FMU state (only looked up, never dereferenced).
    pub(super) fn set(inst: &mut Instance, state: fmi2FMUstate, fname: &'static str, names: StateNames) -> Status {
        if state.is_null() {
            return inst.fail(FmuError::NullPointer { func: fname, what: names.arg });
        }
        match state_core(state) {
            Some(core) => inst.set_state(&core),
            None => inst.fail(FmuError::ForeignState { func: fname, what: names.arg }),
        }
    }

    /// Free a saved FMU state and null the pointer (a null state is a no-op).
    ///
    /// # Safety
    /// `state` is null or points to a readable and writable state variable.
    pub(super) unsafe fn free(
        inst: &mut Instance,
        state: *mut fmi2FMUstate,
        fname: &'static str,
        names: StateNames,
    ) -> Status {
        if let Err(e) = one(state, fname, names.arg) {
            return inst.fail(e);
        }
        // SAFETY: non-null and aligned (checked), readable per the contract.
        let cur = unsafe { state.read() };
        if cur.is_null() {
            return Status::Ok;
        }
        if registry().states.remove(&handle_of(cur)).is_none() {
            return inst.fail(FmuError::ForeignState { func: fname, what: names.deref });
        }
        // SAFETY: non-null and aligned (checked), writable per the contract.
        unsafe { state.write(ptr::null_mut()) };
        Status::Ok
    }

    /// Bytes needed to serialize `state`, written through `size`.
    ///
    /// # Safety
    /// `size` is null or points to a writable `size_t`.
    pub(super) unsafe fn size(
        inst: &mut Instance,
        state: fmi2FMUstate,
        size: *mut usize,
        fname: &'static str,
        names: StateNames,
    ) -> Status {
        if state.is_null() {
            return inst.fail(FmuError::NullPointer { func: fname, what: names.arg });
        }
        if let Err(e) = one(size, fname, "size") {
            return inst.fail(e);
        }
        match state_core(state) {
            Some(core) => {
                // SAFETY: non-null and aligned (checked), writable per the contract.
                unsafe { size.write(state_bytes::to_bytes(&core).len()) };
                Status::Ok
            }
            None => inst.fail(FmuError::ForeignState { func: fname, what: names.arg }),
        }
    }

    /// Serialize `state` into the buffer of `size` bytes (only written, so it may be uninitialised).
    ///
    /// # Safety
    /// `buf` is null or points to `size` writable bytes.
    pub(super) unsafe fn serialize(
        inst: &mut Instance,
        state: fmi2FMUstate,
        buf: *mut u8,
        size: usize,
        fname: &'static str,
        names: StateNames,
    ) -> Status {
        if state.is_null() {
            return inst.fail(FmuError::NullPointer { func: fname, what: names.arg });
        }
        if buf.is_null() {
            return inst.fail(FmuError::NullPointer { func: fname, what: "serializedState" });
        }
        let Some(core) = state_core(state) else {
            return inst.fail(FmuError::ForeignState { func: fname, what: names.arg });
        };
        let bytes = state_bytes::to_bytes(&core);
        if size < bytes.len() {
            return inst.fail(FmuError::BufferTooSmall { size, needed: bytes.len() });
        }
        // SAFETY: `buf` is non-null and holds `size` >= bytes.len() writable bytes per the
        // contract; a fresh Vec cannot overlap the master's buffer. A raw copy: the buffer's
        // old contents are never read, so uninitialised memory is fine.
        unsafe { ptr::copy_nonoverlapping(bytes.as_ptr(), buf, bytes.len()) };
        Status::Ok
    }

    /// Rebuild a state from the bytes `buf` holds (versioned and checksummed: foreign,
    /// truncated or corrupted buffers are refused).
    ///
    /// # Safety
    /// `buf` is null or points to `size` readable bytes.
    pub(super) unsafe fn deserialize(
        inst: &mut Instance,
        (buf, size): (*const u8, usize),
        fname: &'static str,
    ) -> Result<Core, Status> {
        if buf.is_null() {
            return Err(inst.fail(FmuError::NullPointer { func: fname, what: "serializedState" }));
        }
        // SAFETY: `size` readable bytes per the contract.
        let bytes = unsafe { slice(buf, size, fname, "serializedState") }.map_err(|e| inst.fail(e))?;
        state_bytes::from_bytes(bytes).map_err(|e| inst.fail(FmuError::from(e)))
    }
}

/// Save the FMU state (overwrites `*state` in place when it is a live state).
///
/// # Safety
/// `state` is null or points to a readable and writable `fmi2FMUstate` variable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    // SAFETY: `state` per this function's contract.
    with(c, F, |inst| unsafe { state_calls::save(inst, handle_of(c), state, (F, FMI2_STATE), Instance::get_state) })
}

/// Restore a saved FMU state.
///
/// # Safety
/// None: `c` and `state` are only looked up, never dereferenced.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    with(c, F, |inst| state_calls::set(inst, state, F, FMI2_STATE))
}

/// Free a saved FMU state and null the pointer (a null state is a no-op).
///
/// # Safety
/// `state` is null or points to a readable and writable `fmi2FMUstate` variable.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    with(c, F, |inst| match inst.guard(Func::FreeFMUstate, F) {
        // SAFETY: `state` per this function's contract.
        Ok(()) => unsafe { state_calls::free(inst, state, F, FMI2_STATE) },
        Err(s) => s,
    })
}

/// Bytes needed to serialize `state`.
///
/// # Safety
/// `size` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    with(c, F, |inst| match inst.guard(Func::SerializedFMUstateSize, F) {
        // SAFETY: `size` per this function's contract.
        Ok(()) => unsafe { state_calls::size(inst, state, size, F, FMI2_STATE) },
        Err(s) => s,
    })
}

/// Serialize `state` into the buffer of `size` bytes (only written, so it may be uninitialised).
///
/// # Safety
/// `buf` is null or points to `size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    buf: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    with(c, F, |inst| match inst.guard(Func::SerializeFMUstate, F) {
        // SAFETY: `buf` per this function's contract.
        Ok(()) => unsafe { state_calls::serialize(inst, state, buf.cast::<u8>(), size, F, FMI2_STATE) },
        Err(s) => s,
    })
}

/// Rebuild a state from bytes (versioned and checksummed: foreign, truncated or corrupted
/// buffers are refused).
///
/// # Safety
/// `buf` is null or points to `size` readable bytes; `state` is null or points to a readable
/// and writable `fmi2FMUstate` variable.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    buf: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    with(c, F, |inst| match inst.guard(Func::DeSerializeFMUstate, F) {
        // SAFETY: `buf` and `state` per this function's contract.
        Ok(()) => unsafe {
            state_calls::save(inst, handle_of(c), state, (F, FMI2_STATE), |inst| {
                state_calls::deserialize(inst, (buf.cast::<u8>(), size), F)
            })
        },
        Err(s) => s,
    })
}

/// The arrays of a derivative product, checked in this order (`names`: the
/// standard's names of the unknowns, knowns, seed and result arrays).
///
/// # Safety
/// Each array is null or holds its stated number of elements (`out` writable).
unsafe fn product<'a>(
    fname: &'static str,
    names: [&'static str; 4],
    unknowns: (*const u32, usize),
    knowns: (*const u32, usize),
    seed: (*const f64, usize),
    out: (*mut f64, usize),
) -> Result<Product<'a>, FmuError> {
    // SAFETY: per this function's contract.
    unsafe {
        Ok(Product {
            unknowns: slice(unknowns.0, unknowns.1, fname, names[0])?,
            knowns: slice(knowns.0, knowns.1, fname, names[1])?,
            seed: slice(seed.0, seed.1, fname, names[2])?,
            out: out_slice(out.0, out.1, fname, names[3])?,
        })
    }
}

/// The exact directional derivative of outputs, state derivatives or states
/// (`vUnknown_ref`) with respect to states and inputs (`vKnown_ref`) along
/// `dvKnown`, by forward-mode automatic differentiation (ME and CS).
///
/// # Safety
/// `vUnknown_ref` and `dvUnknown` point to `nUnknown` values (`dvUnknown` writable), `vKnown_ref`
/// and `dvKnown` to `nKnown` values, when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetDirectionalDerivative";
    const NAMES: [&str; 4] = ["vUnknown_ref", "vKnown_ref", "dvKnown", "dvUnknown"];
    with(c, F, |inst| {
        // SAFETY: arrays of `nUnknown` and `nKnown` elements when non-null, per the contract.
        let args = unsafe {
            product(F, NAMES, (vUnknown_ref, nUnknown), (vKnown_ref, nKnown), (dvKnown, nKnown), (dvUnknown, nUnknown))
        };
        match args {
            Ok(p) => inst.directional(F, p),
            Err(e) => inst.fail(e),
        }
    })
}

/// Generates the functions of capabilities the FMU does not have: fmi2Error, logged.
macro_rules! unsupported_functions {
    ($($(#[doc = $doc:literal])* $name:ident($value:ty) => $func:ident, $why:literal;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        /// None: no array is read.
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi2Component, _vr: *const u32, _nvr: usize, _order: *const i32, _value: $value) -> fmi2Status {
            with(c, stringify!($name), |inst| inst.unsupported(Func::$func, stringify!($name), $why))
        }
    )*};
}

unsupported_functions! {
    /// Not supported (canInterpolateInputs=false): fmi2Error.
    fmi2SetRealInputDerivatives(*const fmi2Real) => SetRealInputDerivatives, "canInterpolateInputs=false";
    /// Not supported (maxOutputDerivativeOrder=0): fmi2Error.
    fmi2GetRealOutputDerivatives(*mut fmi2Real) => GetRealOutputDerivatives, "maxOutputDerivativeOrder=0";
}

/// Advance one communication step with the inputs held.
///
/// # Safety
/// None: `c` is only looked up, never dereferenced.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2DoStep", |inst| {
        inst.do_step(currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint != 0)
    })
}

/// The body of the status queries: `get` answers status kind `s`, written
/// through `value` (only on success).
///
/// # Safety
/// `value` is null or points to a writable `T`.
unsafe fn status_query<T>(
    c: fmi2Component,
    fname: &'static str,
    s: fmi2StatusKind,
    value: *mut T,
    get: fn(&mut Instance, &'static str, fmi2StatusKind) -> Result<T, Status>,
) -> fmi2Status {
    with(c, fname, |inst| {
        if let Err(e) = one(value, fname, "value") {
            return inst.fail(e);
        }
        match get(inst, fname, s) {
            Ok(v) => {
                // SAFETY: non-null and aligned (checked), writable per the contract.
                unsafe { value.write(v) };
                Status::Ok
            }
            Err(st) => st,
        }
    })
}

/// Generates the status queries: each answers with its `get`.
macro_rules! status_functions {
    ($($(#[doc = $doc:literal])* $name:ident($value:ty) => $get:expr;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        #[doc = concat!("`value` is null or points to a writable `", stringify!($value), "`.")]
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi2Component, s: fmi2StatusKind, value: *mut $value) -> fmi2Status {
            // SAFETY: `value` per this function's contract.
            unsafe { status_query(c, stringify!($name), s, value, $get) }
        }
    )*};
}

status_functions! {
    /// fmi2DoStepStatus: the status of the last fmi2DoStep.
    fmi2GetStatus(fmi2Status) => |inst, _, s| inst.get_status(s).map(code);
    /// fmi2LastSuccessfulTime.
    fmi2GetRealStatus(fmi2Real) => |inst, _, s| inst.get_real_status(s);
    /// No Integer status: fmi2Discard (`value` is never written).
    fmi2GetIntegerStatus(fmi2Integer) => |inst, f, s| Err(inst.status_unavailable(f, s));
    /// fmi2Terminated: always false (no step error is terminal since the state is singularity-free).
    fmi2GetBooleanStatus(fmi2Boolean) => |inst, _, s| inst.get_boolean_status(s).map(fmi2Boolean::from);
    /// No String status (no asynchronous steps): fmi2Discard (`value` is never written).
    fmi2GetStringStatus(fmi2String) => |inst, f, s| Err(inst.status_unavailable(f, s));
}

/// Event iteration: advance the discrete states (the Euler tracker), renormalise a drifted
/// quaternion, and fill `fmi2eventInfo` (only written, on success).
///
/// # Safety
/// `fmi2eventInfo` is null or points to a writable `fmi2EventInfo`.
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: fmi2Component, fmi2eventInfo: *mut fmi2EventInfo) -> fmi2Status {
    const F: &str = "fmi2NewDiscreteStates";
    with(c, F, |inst| {
        if let Err(e) = one(fmi2eventInfo, F, "fmi2eventInfo") {
            return inst.fail(e);
        }
        let (st, info) = inst.new_discrete_states(F);
        if st <= Status::Warning {
            let b = |v: bool| fmi2Boolean::from(v);
            let e = fmi2EventInfo {
                newDiscreteStatesNeeded: b(info.new_discrete_states_needed),
                terminateSimulation: b(info.terminate_simulation),
                nominalsOfContinuousStatesChanged: b(info.nominals_of_continuous_states_changed),
                valuesOfContinuousStatesChanged: b(info.values_of_continuous_states_changed),
                nextEventTimeDefined: b(info.next_event_time_defined),
                nextEventTime: info.next_event_time,
            };
            // SAFETY: non-null and aligned (checked), writable per the contract.
            unsafe { fmi2eventInfo.write(e) };
        }
        st
    })
}

/// A completed integrator step: advance the Euler tracker, check the contact (a warning), and
/// ask for Event Mode when the quaternion's norm drifted.
///
/// # Safety
/// `enterEventMode` and `terminateSimulation` are null or point to writable `fmi2Boolean`s.
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    const F: &str = "fmi2CompletedIntegratorStep";
    with(c, F, |inst| {
        if let Err(e) =
            one(enterEventMode, F, "enterEventMode").and_then(|()| one(terminateSimulation, F, "terminateSimulation"))
        {
            return inst.fail(e);
        }
        let (st, ev) = inst.completed_integrator_step(F, noSetFMUStatePriorToCurrentPoint != 0);
        if st <= Status::Warning {
            // SAFETY: both non-null and aligned (checked), writable per the contract.
            unsafe {
                enterEventMode.write(fmi2Boolean::from(ev.enter_event_mode));
                terminateSimulation.write(fmi2Boolean::from(ev.terminate_simulation));
            }
        }
        st
    })
}

/// Set the independent variable (Model Exchange).
///
/// # Safety
/// None: `c` is only looked up, never dereferenced.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    const F: &str = "fmi2SetTime";
    with(c, F, |inst| inst.set_time(F, time))
}

/// Set the 13 continuous states (non-finite values and a zero quaternion are refused).
///
/// # Safety
/// `x` points to `nx` values when non-null.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(c: fmi2Component, x: *const fmi2Real, nx: usize) -> fmi2Status {
    const F: &str = "fmi2SetContinuousStates";
    with(c, F, |inst| {
        // SAFETY: `nx` elements when non-null, per the contract.
        match unsafe { slice(x, nx, F, "x") } {
            Ok(x) => inst.set_continuous_states(F, x),
            Err(e) => inst.fail(e),
        }
    })
}

/// Check the array `p` of `n` places the FMU fills (only written) and `fill` it.
///
/// # Safety
/// `p` points to `n` writable places when non-null.
unsafe fn fill_array(
    inst: &mut Instance,
    p: *mut f64,
    n: usize,
    fname: &'static str,
    what: &'static str,
    fill: fn(&mut Instance, &'static str, &mut [MaybeUninit<f64>]) -> Status,
) -> Status {
    // SAFETY: per this function's contract.
    match unsafe { out_slice(p, n, fname, what) } {
        Ok(out) => fill(inst, fname, out),
        Err(e) => inst.fail(e),
    }
}

/// Generates the Model Exchange getters of an array of `n` values.
macro_rules! array_getters {
    ($($(#[doc = $doc:literal])* $name:ident($arg:ident, $n:ident) => $method:ident;)*) => {$(
        $(#[doc = $doc])*
        ///
        /// # Safety
        #[doc = concat!("`", stringify!($arg), "` points to `", stringify!($n), "` writable places when non-null.")]
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi2Component, $arg: *mut fmi2Real, $n: usize) -> fmi2Status {
            // SAFETY: per this function's contract.
            with(c, stringify!($name), |inst| unsafe {
                fill_array(inst, $arg, $n, stringify!($name), stringify!($arg), Instance::$method)
            })
        }
    )*};
}

array_getters! {
    /// The 13 state derivatives (only written).
    fmi2GetDerivatives(derivatives, nx) => get_derivatives;
    /// The event indicators: there are none (`ni` must be 0).
    fmi2GetEventIndicators(eventIndicators, ni) => get_event_indicators;
    /// The 13 continuous states (only written).
    fmi2GetContinuousStates(x, nx) => get_continuous_states;
    /// The nominals of the 13 continuous states (only written).
    fmi2GetNominalsOfContinuousStates(x_nominal, nx) => get_nominals_of_continuous_states;
}
