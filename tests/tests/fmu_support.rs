//! Shared helpers of the FMU tests (included with `#[path]` by each `fmu_*.rs`):
//! package the FMU once (a file lock guards against test binaries packaging
//! at the same time), unzip it, and drive it through the project's master
//! (`spherebot-master`). Statuses are returned raw, as `fmi2Status`, so the
//! tests compare them with the standard's codes; the master's low-level
//! escape (`Instance::raw`) gives hostile tests the function table and the
//! component.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, OnceLock};

pub use fmi_sys::fmi2::*;
pub use spherebot_master::fmi2::{Instance, Interface, State, StatusKind};
pub use spherebot_master::{Fmi2Functions, Library};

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

/// The packaged FMU archive (built on demand).
pub fn fmu_archive() -> PathBuf {
    fmu_dir();
    target_dir().join("fmu").join("SphericalRobot.fmu")
}

pub fn so_path() -> PathBuf {
    fmu_dir().join("binaries/linux64/SphericalRobot.so")
}

/// The unpacked FMU, opened by the master (model description read, library loaded once).
pub fn fmu() -> &'static spherebot_master::Fmu {
    static FMU: OnceLock<spherebot_master::Fmu> = OnceLock::new();
    FMU.get_or_init(|| spherebot_master::Fmu::open(fmu_dir()).expect("open the unpacked FMU"))
}

/// The loaded library (all 34 functions resolved).
pub fn lib() -> Arc<Library> {
    fmu().co_simulation_library().expect("load SphericalRobot.so")
}

/// The raw status of a master call: its own on success, the FMU's on an FMI error.
pub fn st(r: spherebot_master::Result<spherebot_master::Status>) -> fmi2Status {
    match r {
        Ok(s) => s.to_raw(),
        Err(e) => e.status().unwrap_or_else(|| panic!("not an FMI status: {e}")).to_raw(),
    }
}

/// One instance; freed on drop (by the master). `lib` and `c` are the master's low-level
/// escape, for calls the safe API does not make (null pointers, unsupported functions).
pub struct Fmu {
    pub inst: Instance,
    pub lib: Fmi2Functions,
    pub c: fmi2Component,
    pub name: String,
}

/// `$lib.$name`: one function of the resolved table (kept from the raw-binding days).
#[allow(unused_macros)] // used by fmu_master.rs, not by every test that includes this module
macro_rules! f {
    ($lib:expr, $name:ident) => {
        $lib.$name
    };
}
#[allow(unused_imports)]
pub(crate) use f;

impl Fmu {
    /// Instantiate with the FMU's configuration, except for the GUID, interface and loggingOn
    /// given (to test how the FMU refuses bad ones).
    pub fn try_new(
        name: &str,
        guid: &str,
        interface: Interface,
        logging_on: bool,
    ) -> Result<Fmu, spherebot_master::Error> {
        let mut cfg = fmu().co_simulation_config(name);
        cfg.guid = guid.into();
        cfg.interface = interface;
        cfg.logging_on = logging_on;
        let inst = fmu().instantiate(&cfg)?;
        let (lib, c) = inst.raw();
        Ok(Fmu { lib: *lib, c, inst, name: name.to_string() })
    }

    pub fn new(name: &str) -> Fmu {
        Fmu::try_new(name, &spherebot_fmu::guid(), Interface::CoSimulation, false)
            .unwrap_or_else(|e| panic!("fmi2Instantiate failed: {e}"))
    }

    pub fn setup(&self, tol: Option<f64>, stop: Option<f64>) -> fmi2Status {
        st(self.inst.setup_experiment(tol, 0.0, stop))
    }
    pub fn enter_init(&self) -> fmi2Status {
        st(self.inst.enter_initialization_mode())
    }
    pub fn exit_init(&self) -> fmi2Status {
        st(self.inst.exit_initialization_mode())
    }
    pub fn terminate(&self) -> fmi2Status {
        st(self.inst.terminate())
    }
    pub fn reset(&self) -> fmi2Status {
        st(self.inst.reset())
    }
    pub fn set_real(&self, vr: &[u32], v: &[f64]) -> fmi2Status {
        assert_eq!(vr.len(), v.len());
        st(self.inst.set_real(vr, v))
    }
    pub fn get_real(&self, vr: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut v = vec![f64::NAN; vr.len()];
        let s = st(self.inst.get_real(vr, &mut v));
        (s, v)
    }
    pub fn set_integer(&self, vr: &[u32], v: &[i32]) -> fmi2Status {
        st(self.inst.set_integer(vr, v))
    }
    pub fn get_integer(&self, vr: &[u32]) -> (fmi2Status, Vec<i32>) {
        let mut v = vec![-7; vr.len()];
        let s = st(self.inst.get_integer(vr, &mut v));
        (s, v)
    }
    pub fn do_step(&self, t: f64, h: f64) -> fmi2Status {
        st(self.inst.do_step(t, h, false))
    }
    /// `fmi2GetFMUstate` into a new state.
    pub fn get_state(&self) -> (fmi2Status, Option<State>) {
        match self.inst.get_state() {
            Ok(s) => (OK, Some(s)),
            Err(e) => (st(Err(e)), None),
        }
    }
    /// `fmi2GetFMUstate` over an existing state.
    pub fn update_state(&self, s: &mut State) -> fmi2Status {
        st(self.inst.update_state(s))
    }
    pub fn set_state(&self, s: &State) -> fmi2Status {
        st(self.inst.set_state(s))
    }
    pub fn free_state(&self, s: State) -> fmi2Status {
        st(self.inst.free_state(s))
    }
    /// `fmi2FreeFMUstate` on a raw pointer (null, or a state given up with `State::into_raw`).
    pub fn free_state_raw(&self, s: &mut fmi2FMUstate) -> fmi2Status {
        // SAFETY: live component; `s` is null or a state of this instance not freed yet.
        unsafe { (self.lib.fmi2FreeFMUstate)(self.c, s) }
    }
    pub fn serialize(&self, s: &State) -> (fmi2Status, Vec<u8>) {
        match self.inst.serialize_state(s) {
            Ok(b) => (OK, b),
            Err(e) => (st(Err(e)), Vec::new()),
        }
    }
    /// `fmi2DeSerializeFMUstate` into a new state.
    pub fn deserialize(&self, b: &[u8]) -> (fmi2Status, Option<State>) {
        match self.inst.deserialize_state(b) {
            Ok(s) => (OK, Some(s)),
            Err(e) => (st(Err(e)), None),
        }
    }
    /// `fmi2DeSerializeFMUstate` over an existing state (in place).
    pub fn deserialize_into(&self, b: &[u8], s: &mut State) -> fmi2Status {
        st(self.inst.deserialize_state_into(b, s))
    }
    pub fn real_status(&self, kind: StatusKind) -> (fmi2Status, f64) {
        match self.inst.real_status(kind) {
            Ok(v) => (OK, v),
            Err(e) => (st(Err(e)), f64::NAN),
        }
    }
    pub fn bool_status(&self, kind: StatusKind) -> (fmi2Status, bool) {
        match self.inst.boolean_status(kind) {
            Ok(v) => (OK, v),
            Err(e) => (st(Err(e)), false),
        }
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
    /// The texts of every message the FMU logged for this instance.
    pub fn messages(&self) -> Vec<String> {
        self.inst.messages().into_iter().map(|m| m.text).collect()
    }
}

/// The texts of the messages an error carries.
pub fn error_messages(e: &spherebot_master::Error) -> Vec<String> {
    e.messages().iter().map(|m| m.text.clone()).collect()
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
