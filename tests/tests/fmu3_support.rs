//! Shared helpers of the FMI 3 tests (included with `#[path]` by each
//! `fmu3_*.rs`): package the archives once (under the same file lock as the
//! FMI 2 tests), unzip `SphericalRobot-fmi3.fmu`, load its binary with
//! fmi-sys's FMI 3 bindings (libloading; every one of the 75 functions is
//! resolved) and drive the entry points directly, as a C importer would.
//! Statuses are returned raw, as `fmi3Status`.
#![allow(dead_code)]
// The FMU state handles passed on here are the FMU's own opaque numbers,
// never dereferenced by this side: the FMU looks them up (and rejects
// foreign ones, which the hostile tests rely on).
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use std::ffi::{c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::ptr;
use std::sync::{Mutex, OnceLock};

pub use fmi_sys::fmi3::*;

pub const OK: fmi3Status = fmi3Status_fmi3OK;
pub const WARNING: fmi3Status = fmi3Status_fmi3Warning;
pub const DISCARD: fmi3Status = fmi3Status_fmi3Discard;
pub const ERROR: fmi3Status = fmi3Status_fmi3Error;

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is in the workspace").to_path_buf()
}

pub fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) if Path::new(&d).is_absolute() => PathBuf::from(d),
        Some(d) => workspace_root().join(d),
        None => workspace_root().join("target"),
    }
}

/// Build and package both archives with `cargo xtask fmu` (once per process, under a file
/// lock across processes) and unzip the FMI 3 one into a directory of this process.
pub fn fmu3_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let fmu_dir = target_dir().join("fmu");
        std::fs::create_dir_all(&fmu_dir).expect("create target/fmu");
        let lock = std::fs::File::create(fmu_dir.join(".package.lock")).expect("create the lock file");
        lock.lock().expect("lock target/fmu/.package.lock");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let out = Command::new(&cargo)
            .args(["xtask", "fmu"])
            .current_dir(workspace_root())
            .output()
            .expect("run cargo xtask fmu");
        assert!(out.status.success(), "cargo xtask fmu failed:\n{}", String::from_utf8_lossy(&out.stderr));
        let dir = fmu_dir.join(format!("unpacked3-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let f = std::fs::File::open(fmu3_archive_path()).expect("open the FMI 3 FMU");
        zip::ZipArchive::new(f).expect("the FMU is a zip").extract(&dir).expect("unzip the FMU");
        drop(lock);
        dir
    })
}

pub fn fmu3_archive_path() -> PathBuf {
    target_dir().join("fmu").join("SphericalRobot-fmi3.fmu")
}

pub fn so3_path() -> PathBuf {
    fmu3_dir().join("binaries/x86_64-linux/SphericalRobot.so")
}

/// The FMI 3 binary, loaded once; every one of the 75 functions resolved.
pub fn lib() -> &'static Fmi3Binding {
    static LIB: OnceLock<Fmi3Binding> = OnceLock::new();
    LIB.get_or_init(|| {
        // SAFETY: the FMU's own library; loading runs no initialisers beyond Rust's std.
        let lib = unsafe { Fmi3Binding::new(so3_path()) }.expect("load SphericalRobot.so");
        macro_rules! resolved {
            ($($f:ident),* $(,)?) => {{
                $( assert!(lib.$f.is_ok(), "{} is not exported", stringify!($f)); )*
                vec![$(stringify!($f)),*]
            }};
        }
        let names = resolved!(
            fmi3GetVersion,
            fmi3SetDebugLogging,
            fmi3InstantiateModelExchange,
            fmi3InstantiateCoSimulation,
            fmi3InstantiateScheduledExecution,
            fmi3FreeInstance,
            fmi3EnterInitializationMode,
            fmi3ExitInitializationMode,
            fmi3EnterEventMode,
            fmi3Terminate,
            fmi3Reset,
            fmi3GetFloat32,
            fmi3GetFloat64,
            fmi3GetInt8,
            fmi3GetUInt8,
            fmi3GetInt16,
            fmi3GetUInt16,
            fmi3GetInt32,
            fmi3GetUInt32,
            fmi3GetInt64,
            fmi3GetUInt64,
            fmi3GetBoolean,
            fmi3GetString,
            fmi3GetBinary,
            fmi3GetClock,
            fmi3SetFloat32,
            fmi3SetFloat64,
            fmi3SetInt8,
            fmi3SetUInt8,
            fmi3SetInt16,
            fmi3SetUInt16,
            fmi3SetInt32,
            fmi3SetUInt32,
            fmi3SetInt64,
            fmi3SetUInt64,
            fmi3SetBoolean,
            fmi3SetString,
            fmi3SetBinary,
            fmi3SetClock,
            fmi3GetNumberOfVariableDependencies,
            fmi3GetVariableDependencies,
            fmi3GetFMUState,
            fmi3SetFMUState,
            fmi3FreeFMUState,
            fmi3SerializedFMUStateSize,
            fmi3SerializeFMUState,
            fmi3DeserializeFMUState,
            fmi3GetDirectionalDerivative,
            fmi3GetAdjointDerivative,
            fmi3EnterConfigurationMode,
            fmi3ExitConfigurationMode,
            fmi3GetIntervalDecimal,
            fmi3GetIntervalFraction,
            fmi3GetShiftDecimal,
            fmi3GetShiftFraction,
            fmi3SetIntervalDecimal,
            fmi3SetIntervalFraction,
            fmi3SetShiftDecimal,
            fmi3SetShiftFraction,
            fmi3EvaluateDiscreteStates,
            fmi3UpdateDiscreteStates,
            fmi3EnterContinuousTimeMode,
            fmi3CompletedIntegratorStep,
            fmi3SetTime,
            fmi3SetContinuousStates,
            fmi3GetContinuousStateDerivatives,
            fmi3GetEventIndicators,
            fmi3GetContinuousStates,
            fmi3GetNominalsOfContinuousStates,
            fmi3GetNumberOfEventIndicators,
            fmi3GetNumberOfContinuousStates,
            fmi3EnterStepMode,
            fmi3GetOutputDerivatives,
            fmi3DoStep,
            fmi3ActivateModelPartition,
        );
        assert_eq!(names.len(), 75);
        lib
    })
}

/// Every message logged, with the id of the instance that logged it (its instanceEnvironment).
static LOG: Mutex<Vec<(usize, fmi3Status, String, String)>> = Mutex::new(Vec::new());

/// The FMI 3 logger: records (environment id, status, category, message).
///
/// # Safety
///
/// Called by the FMU only: `category` and `message` are null or valid
/// NUL-terminated strings for the duration of the call.
pub unsafe extern "C" fn logger(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    msg: fmi3String,
) {
    // SAFETY: the FMU passes valid NUL-terminated strings (or null, checked).
    let text = |p: fmi3String| {
        if p.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    LOG.lock().unwrap().push((env as usize, status, text(category), text(msg)));
}

/// Messages logged for environment id `env`.
pub fn messages_of(env: usize) -> Vec<String> {
    LOG.lock().unwrap().iter().filter(|m| m.0 == env).map(|m| m.3.clone()).collect()
}

/// (status, category, message) of every message logged for environment id `env`.
pub fn records_of(env: usize) -> Vec<(fmi3Status, String, String)> {
    LOG.lock().unwrap().iter().filter(|m| m.0 == env).map(|m| (m.1, m.2.clone(), m.3.clone())).collect()
}

/// A fresh environment id per instance (never 0, never a pointer the FMU dereferences).
pub fn next_env() -> usize {
    static NEXT: Mutex<usize> = Mutex::new(1000);
    let mut n = NEXT.lock().unwrap();
    *n += 1;
    *n
}

pub fn token() -> String {
    spherebot_fmu::fmi3::instantiation_token()
}

pub fn vr(name: &str) -> u32 {
    spherebot_fmu::vars::variables().iter().find(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

/// Value references of every public output in `Outputs::FIELDS` order (tau_* are the inputs).
pub fn output_vrs() -> Vec<u32> {
    spherebot_plant::Outputs::names().map(vr).collect()
}

/// One FMI 3 instance, freed on drop.
pub struct I3 {
    pub lib: &'static Fmi3Binding,
    pub c: fmi3Instance,
    pub env: usize,
}

impl I3 {
    /// fmi3InstantiateCoSimulation with the FMU's token.
    pub fn cs(name: &str) -> I3 {
        I3::try_cs(name, &token(), false).unwrap_or_else(|env| panic!("instantiation failed: {:?}", messages_of(env)))
    }

    /// fmi3InstantiateCoSimulation; `Err(env)` when it returns NULL.
    pub fn try_cs(name: &str, token: &str, event_mode_used: bool) -> Result<I3, usize> {
        let lib = lib();
        let env = next_env();
        let (n, t) = (CString::new(name).unwrap(), CString::new(token).unwrap());
        // SAFETY: valid C strings for the call; the environment is an id the FMU only hands back.
        let c = unsafe {
            lib.fmi3InstantiateCoSimulation(
                n.as_ptr(),
                t.as_ptr(),
                ptr::null(),
                false,
                false,
                event_mode_used,
                false,
                ptr::null(),
                0,
                env as *mut c_void,
                Some(logger),
                None,
            )
        };
        if c.is_null() {
            Err(env)
        } else {
            Ok(I3 { lib, c, env })
        }
    }

    /// fmi3InstantiateModelExchange with the FMU's token.
    pub fn me(name: &str) -> I3 {
        let lib = lib();
        let env = next_env();
        let (n, t) = (CString::new(name).unwrap(), CString::new(token()).unwrap());
        // SAFETY: valid C strings for the call; the environment is an id the FMU only hands back.
        let c = unsafe {
            lib.fmi3InstantiateModelExchange(
                n.as_ptr(),
                t.as_ptr(),
                ptr::null(),
                false,
                false,
                env as *mut c_void,
                Some(logger),
            )
        };
        assert!(!c.is_null(), "{:?}", messages_of(env));
        I3 { lib, c, env }
    }

    pub fn messages(&self) -> Vec<String> {
        messages_of(self.env)
    }

    /// The last message logged, or "".
    pub fn last(&self) -> String {
        self.messages().pop().unwrap_or_default()
    }

    pub fn enter_init(&self) -> fmi3Status {
        // SAFETY: live instance.
        unsafe { self.lib.fmi3EnterInitializationMode(self.c, false, 0.0, 0.0, false, 0.0) }
    }
    pub fn exit_init(&self) -> fmi3Status {
        // SAFETY: live instance.
        unsafe { self.lib.fmi3ExitInitializationMode(self.c) }
    }
    pub fn terminate(&self) -> fmi3Status {
        // SAFETY: live instance.
        unsafe { self.lib.fmi3Terminate(self.c) }
    }
    pub fn reset(&self) -> fmi3Status {
        // SAFETY: live instance.
        unsafe { self.lib.fmi3Reset(self.c) }
    }
    pub fn set(&self, vr: &[u32], v: &[f64]) -> fmi3Status {
        // SAFETY: live instance; arrays of the lengths given.
        unsafe { self.lib.fmi3SetFloat64(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    pub fn get(&self, vr: &[u32]) -> (fmi3Status, Vec<f64>) {
        let mut v = vec![f64::NAN; vr.len()];
        // SAFETY: live instance; arrays of the lengths given.
        let s = unsafe { self.lib.fmi3GetFloat64(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len()) };
        (s, v)
    }
    /// Every output, as the plant's `Outputs`.
    pub fn outputs(&self) -> spherebot_plant::Outputs {
        let (s, v) = self.get(&output_vrs());
        assert_eq!(s, OK, "{:?}", self.messages());
        spherebot_plant::Outputs::from_array(&v.try_into().unwrap())
    }
    /// fmi3DoStep: (status, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime).
    pub fn step(&self, t: f64, h: f64) -> (fmi3Status, bool, bool, bool, f64) {
        let (mut ev, mut term, mut early, mut last) = (true, true, true, f64::NAN);
        // SAFETY: live instance; the out-arguments are valid locals.
        let s = unsafe { self.lib.fmi3DoStep(self.c, t, h, false, &mut ev, &mut term, &mut early, &mut last) };
        (s, ev, term, early, last)
    }
    pub fn do_step(&self, t: f64, h: f64) -> fmi3Status {
        self.step(t, h).0
    }
    pub fn get_state(&self) -> (fmi3Status, fmi3FMUState) {
        let mut s: fmi3FMUState = ptr::null_mut();
        // SAFETY: live instance; `s` is a valid local.
        let st = unsafe { self.lib.fmi3GetFMUState(self.c, &mut s) };
        (st, s)
    }
    pub fn set_state(&self, s: fmi3FMUState) -> fmi3Status {
        // SAFETY: live instance; the state is only looked up by the FMU.
        unsafe { self.lib.fmi3SetFMUState(self.c, s) }
    }
    pub fn free_state(&self, s: &mut fmi3FMUState) -> fmi3Status {
        // SAFETY: live instance; `s` is a valid local.
        unsafe { self.lib.fmi3FreeFMUState(self.c, s) }
    }
    pub fn serialize(&self, s: fmi3FMUState) -> (fmi3Status, Vec<u8>) {
        let mut n = 0usize;
        // SAFETY: live instance; `n` is a valid local.
        let st = unsafe { self.lib.fmi3SerializedFMUStateSize(self.c, s, &mut n) };
        if st != OK {
            return (st, Vec::new());
        }
        let mut b = vec![0u8; n];
        // SAFETY: live instance; `b` holds `n` bytes.
        let st = unsafe { self.lib.fmi3SerializeFMUState(self.c, s, b.as_mut_ptr(), n) };
        (st, b)
    }
    pub fn deserialize(&self, b: &[u8]) -> (fmi3Status, fmi3FMUState) {
        let mut s: fmi3FMUState = ptr::null_mut();
        // SAFETY: live instance; `b` holds its length; `s` is a valid local.
        let st = unsafe { self.lib.fmi3DeserializeFMUState(self.c, b.as_ptr(), b.len(), &mut s) };
        (st, s)
    }
    /// Instantiate → enter init (lean0 = π/4 first) → exit init.
    pub fn initialized(name: &str) -> I3 {
        let m = I3::cs(name);
        assert_eq!(m.set(&[vr("lean0")], &[std::f64::consts::FRAC_PI_4]), OK);
        assert_eq!(m.enter_init(), OK, "{:?}", m.messages());
        assert_eq!(m.exit_init(), OK, "{:?}", m.messages());
        m
    }
}

impl Drop for I3 {
    fn drop(&mut self) {
        // SAFETY: live instance, freed once.
        unsafe { self.lib.fmi3FreeInstance(self.c) };
    }
}

pub fn bits(o: &spherebot_plant::Outputs) -> Vec<u64> {
    o.to_array().iter().map(|v| v.to_bits()).collect()
}
