//! Shared helpers of the FMU tests (included with `#[path]` by each `fmu_*.rs`):
//! package the FMU once (a file lock guards against test binaries packaging
//! at the same time), unzip it, load it, and drive it as a master.
#![allow(dead_code)]

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

pub use fmi_sys::fmi2::*;

pub const OK: fmi2Status = fmi2Status_fmi2OK;
pub const WARNING: fmi2Status = fmi2Status_fmi2Warning;
pub const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
pub const ERROR: fmi2Status = fmi2Status_fmi2Error;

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

/// Build and package the FMU with `cargo xtask fmu` (once per process, under a file lock
/// across processes) and unzip it into a directory of this process. Returns that directory.
pub fn fmu_dir() -> &'static Path {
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
        let fmu = fmu_dir.join("SphericalRobot.fmu");
        let dir = fmu_dir.join(format!("unpacked-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let f = std::fs::File::open(&fmu).expect("open the FMU");
        zip::ZipArchive::new(f).expect("the FMU is a zip").extract(&dir).expect("unzip the FMU");
        drop(lock);
        dir
    })
}

pub fn so_path() -> PathBuf {
    fmu_dir().join("binaries/linux64/SphericalRobot.so")
}

/// Messages the FMUs logged, as (instance name, level, text).
pub static LOG: Mutex<Vec<(String, log::Level, String)>> = Mutex::new(Vec::new());

struct Capture;
impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, r: &log::Record) {
        LOG.lock().unwrap().push((r.target().to_string(), r.level(), r.args().to_string()));
    }
    fn flush(&self) {}
}
static CAPTURE: Capture = Capture;

/// Messages logged for `instance` so far.
pub fn messages(instance: &str) -> Vec<String> {
    LOG.lock().unwrap().iter().filter(|m| m.0 == instance).map(|m| m.2.clone()).collect()
}

/// The loaded library (all 34 functions resolved).
pub fn lib() -> Fmi2Binding {
    let _ = log::set_logger(&CAPTURE).map(|()| log::set_max_level(log::LevelFilter::Trace));
    // SAFETY: loading the FMU library; it has no initialisers with side effects.
    unsafe { Fmi2Binding::new(so_path()) }.expect("load SphericalRobot.so")
}

pub fn callbacks() -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    }
}

pub fn resource_uri() -> CString {
    CString::new(format!("file://{}/resources", fmu_dir().display())).unwrap()
}

/// One instance and its library; freed on drop.
pub struct Fmu {
    pub lib: Fmi2Binding,
    pub c: fmi2Component,
    pub name: String,
}

macro_rules! f {
    ($lib:expr, $name:ident) => {
        $lib.$name.as_ref().expect(stringify!($name))
    };
}
#[allow(unused_imports)]
pub(crate) use f;

impl Fmu {
    pub fn try_new(name: &str, guid: &str, fmu_type: fmi2Type, logging_on: bool) -> (Fmi2Binding, fmi2Component) {
        let lib = lib();
        let cname = CString::new(name).unwrap();
        let cguid = CString::new(guid).unwrap();
        let cb = callbacks();
        let res = resource_uri();
        // SAFETY: valid strings and callback struct for the duration of the call.
        let c = unsafe {
            f!(lib, fmi2Instantiate)(cname.as_ptr(), fmu_type, cguid.as_ptr(), res.as_ptr(), &cb, 0, logging_on as i32)
        };
        (lib, c)
    }

    pub fn new(name: &str) -> Fmu {
        let (lib, c) = Fmu::try_new(name, &spherebot_fmu::guid(), fmi2Type_fmi2CoSimulation, false);
        assert!(!c.is_null(), "fmi2Instantiate failed: {:?}", messages(name));
        Fmu { lib, c, name: name.to_string() }
    }

    pub fn setup(&self, tol: Option<f64>, stop: Option<f64>) -> fmi2Status {
        // SAFETY: live component.
        unsafe {
            f!(self.lib, fmi2SetupExperiment)(
                self.c,
                tol.is_some() as i32,
                tol.unwrap_or(0.0),
                0.0,
                stop.is_some() as i32,
                stop.unwrap_or(0.0),
            )
        }
    }
    pub fn enter_init(&self) -> fmi2Status {
        // SAFETY: live component.
        unsafe { f!(self.lib, fmi2EnterInitializationMode)(self.c) }
    }
    pub fn exit_init(&self) -> fmi2Status {
        // SAFETY: live component.
        unsafe { f!(self.lib, fmi2ExitInitializationMode)(self.c) }
    }
    pub fn terminate(&self) -> fmi2Status {
        // SAFETY: live component.
        unsafe { f!(self.lib, fmi2Terminate)(self.c) }
    }
    pub fn reset(&self) -> fmi2Status {
        // SAFETY: live component.
        unsafe { f!(self.lib, fmi2Reset)(self.c) }
    }
    pub fn set_real(&self, vr: &[u32], v: &[f64]) -> fmi2Status {
        assert_eq!(vr.len(), v.len());
        // SAFETY: live component, arrays of vr.len() elements.
        unsafe { f!(self.lib, fmi2SetReal)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn get_real(&self, vr: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut v = vec![f64::NAN; vr.len()];
        // SAFETY: live component, arrays of vr.len() elements.
        let s = unsafe { f!(self.lib, fmi2GetReal)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn set_integer(&self, vr: &[u32], v: &[i32]) -> fmi2Status {
        // SAFETY: live component, arrays of vr.len() elements.
        unsafe { f!(self.lib, fmi2SetInteger)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn get_integer(&self, vr: &[u32]) -> (fmi2Status, Vec<i32>) {
        let mut v = vec![-7; vr.len()];
        // SAFETY: live component, arrays of vr.len() elements.
        let s = unsafe { f!(self.lib, fmi2GetInteger)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn do_step(&self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: live component.
        unsafe { f!(self.lib, fmi2DoStep)(self.c, t, h, 0) }
    }
    pub fn get_state(&self, s: &mut fmi2FMUstate) -> fmi2Status {
        // SAFETY: live component; `s` is null or a state of this FMU.
        unsafe { f!(self.lib, fmi2GetFMUstate)(self.c, s) }
    }
    pub fn set_state(&self, s: fmi2FMUstate) -> fmi2Status {
        // SAFETY: live component; `s` is a state of this FMU.
        unsafe { f!(self.lib, fmi2SetFMUstate)(self.c, s) }
    }
    pub fn free_state(&self, s: &mut fmi2FMUstate) -> fmi2Status {
        // SAFETY: live component; `s` is null or a state of this FMU.
        unsafe { f!(self.lib, fmi2FreeFMUstate)(self.c, s) }
    }
    pub fn serialize(&self, s: fmi2FMUstate) -> (fmi2Status, Vec<u8>) {
        let mut n = 0usize;
        // SAFETY: live component and state; `n` is writable.
        let st = unsafe { f!(self.lib, fmi2SerializedFMUstateSize)(self.c, s, &mut n) };
        if st != OK {
            return (st, Vec::new());
        }
        let mut buf = vec![0u8; n];
        // SAFETY: buffer of n bytes.
        let st = unsafe { f!(self.lib, fmi2SerializeFMUstate)(self.c, s, buf.as_mut_ptr().cast(), n) };
        (st, buf)
    }
    pub fn deserialize(&self, b: &[u8], s: &mut fmi2FMUstate) -> fmi2Status {
        // SAFETY: live component; buffer of b.len() bytes; `s` null or a state.
        unsafe { f!(self.lib, fmi2DeSerializeFMUstate)(self.c, b.as_ptr().cast(), b.len(), s) }
    }
    pub fn real_status(&self, kind: fmi2StatusKind) -> (fmi2Status, f64) {
        let mut v = f64::NAN;
        // SAFETY: live component; `v` writable.
        let s = unsafe { f!(self.lib, fmi2GetRealStatus)(self.c, kind, &mut v) };
        (s, v)
    }
    pub fn bool_status(&self, kind: fmi2StatusKind) -> (fmi2Status, bool) {
        let mut v = -1;
        // SAFETY: live component; `v` writable.
        let s = unsafe { f!(self.lib, fmi2GetBooleanStatus)(self.c, kind, &mut v) };
        (s, v == 1)
    }
    /// Instantiate → setup → enter init → (set) → exit init, for the common case.
    pub fn initialized(name: &str, set: impl FnOnce(&Fmu)) -> Fmu {
        let m = Fmu::new(name);
        assert_eq!(m.setup(None, None), OK);
        set(&m);
        assert_eq!(m.enter_init(), OK);
        assert_eq!(m.exit_init(), OK);
        m
    }
    pub fn messages(&self) -> Vec<String> {
        messages(&self.name)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: the component came from fmi2Instantiate and is freed once.
        unsafe { f!(self.lib, fmi2FreeInstance)(self.c) };
    }
}

/// Value references of the FMU's variables by name, from the variable table.
pub fn vr(name: &str) -> u32 {
    spherebot_fmu::vars::variables().iter().find(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

/// Value references of every public output in `Outputs::FIELDS` order (tau_* are the inputs).
pub fn output_vrs() -> Vec<u32> {
    spherebot_plant::Outputs::names().map(vr).collect()
}

pub fn outputs(m: &Fmu) -> spherebot_plant::Outputs {
    let (s, v) = m.get_real(&output_vrs());
    assert_eq!(s, OK, "{:?}", m.messages());
    spherebot_plant::Outputs::from_array(&v.try_into().unwrap())
}

pub fn bits(o: &spherebot_plant::Outputs) -> Vec<u64> {
    o.to_array().iter().map(|v| v.to_bits()).collect()
}
