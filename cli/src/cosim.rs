//! `spherebot cosim`: the project's own FMI 2.0 co-simulation master. It
//! unzips the FMU to a temporary directory, loads the shared library with
//! libloading, runs a scenario with the FMI 2.0 calling sequence (input
//! switch times are hit by shortening the step to them) and writes the same
//! CSV and plot as `spherebot simulate`.

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::ptr;

use clap::Args;
use fmi_sys::fmi2::*;
use spherebot_plant::{InitialConditions, Inputs, Outputs, Params, Scenario, Stepper, N_OUTPUTS};

use crate::output;
use crate::simulate::{Progress, ScenarioArgs};

/// Options of `spherebot cosim`.
#[derive(Args)]
pub struct CosimArgs {
    /// The FMU to run (built by `cargo xtask fmu`).
    #[arg(long, default_value = "target/fmu/SphericalRobot.fmu")]
    pub fmu: PathBuf,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Communication step size, s (default: the scenario's output interval). A row is written at every
    /// communication point; input switch times are additional communication points.
    #[arg(long)]
    pub step: Option<f64>,
    #[command(flatten)]
    pub output: output::RunOutput,
}

struct Logger;

impl log::Log for Logger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            eprintln!("fmu {} [{}]: {}", r.target(), r.level(), r.args());
        }
    }
    fn flush(&self) {}
}

static LOGGER: Logger = Logger;

/// A temporary directory removed on drop.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn unzip(fmu: &Path) -> Result<TempDir, String> {
    let f = std::fs::File::open(fmu)
        .map_err(|e| format!("cannot open {}: {e} (build it with `cargo xtask fmu`)", fmu.display()))?;
    let mut zip = zip::ZipArchive::new(f).map_err(|e| format!("{} is not a zip file: {e}", fmu.display()))?;
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
    let dir = std::env::temp_dir().join(format!("spherebot-cosim-{}-{nanos}", std::process::id()));
    let tmp = TempDir(dir);
    zip.extract(&tmp.0).map_err(|e| format!("cannot unzip {}: {e}", fmu.display()))?;
    Ok(tmp)
}

fn attr(xml: &str, name: &str) -> Option<String> {
    let key = format!("{name}=\"");
    let i = xml.find(&key)? + key.len();
    let j = xml[i..].find('"')? + i;
    Some(xml[i..j].to_string())
}

/// Value references by variable name, read from the model description.
fn value_references(xml: &str) -> std::collections::HashMap<String, u32> {
    let mut m = std::collections::HashMap::new();
    for chunk in xml.split("<ScalarVariable").skip(1) {
        if let (Some(n), Some(vr)) = (attr(chunk, "name"), attr(chunk, "valueReference")) {
            if let Ok(vr) = vr.parse() {
                m.insert(n, vr);
            }
        }
    }
    m
}

fn status_name(s: fmi2Status) -> &'static str {
    match s {
        0 => "fmi2OK",
        1 => "fmi2Warning",
        2 => "fmi2Discard",
        3 => "fmi2Error",
        4 => "fmi2Fatal",
        5 => "fmi2Pending",
        _ => "invalid status",
    }
}

/// A loaded FMU instance.
struct Slave {
    lib: Fmi2Binding,
    c: fmi2Component,
}

macro_rules! call {
    ($s:expr, $f:ident ( $($a:expr),* )) => {{
        let f = $s.lib.$f.as_ref().map_err(|e| format!("{}: {e}", stringify!($f)))?;
        // SAFETY: `f` is the FMU's function with the fmi-sys signature; the component is live and
        // every pointer argument points to data that outlives the call, with the lengths given.
        let st = unsafe { f($s.c, $($a),*) };
        if st > fmi2Status_fmi2Warning {
            Err(format!("{} returned {}", stringify!($f), status_name(st)))
        } else {
            Ok(st)
        }
    }};
}

impl Drop for Slave {
    fn drop(&mut self) {
        if let Ok(f) = self.lib.fmi2FreeInstance.as_ref() {
            // SAFETY: the component came from fmi2Instantiate and is freed exactly once.
            unsafe { f(self.c) };
        }
    }
}

impl Slave {
    fn set_real(&self, vr: &[u32], v: &[f64]) -> Result<fmi2Status, String> {
        call!(self, fmi2SetReal(vr.as_ptr(), vr.len(), v.as_ptr()))
    }
}

fn vr(map: &std::collections::HashMap<String, u32>, name: &str) -> Result<u32, String> {
    map.get(name).copied().ok_or_else(|| format!("the FMU has no variable `{name}`"))
}

fn run_fmu(
    dir: &Path,
    sc: &Scenario,
    step: f64,
    rows: &mut Vec<(f64, Outputs)>,
    progress: &mut Progress,
) -> Result<u64, String> {
    let xml =
        std::fs::read_to_string(dir.join("modelDescription.xml")).map_err(|e| format!("modelDescription.xml: {e}"))?;
    let guid = attr(&xml, "guid").ok_or("modelDescription.xml has no guid")?;
    let id = attr(&xml, "modelIdentifier").ok_or("modelDescription.xml has no modelIdentifier")?;
    let vrs = value_references(&xml);
    let so = dir.join("binaries").join("linux64").join(format!("{id}.so"));
    // SAFETY: loading the FMU's library runs its initialisers; a Rust cdylib has none with side effects.
    let lib = unsafe { Fmi2Binding::new(&so) }.map_err(|e| format!("cannot load {}: {e}", so.display()))?;
    let callbacks = fmi2CallbackFunctions {
        logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: ptr::null_mut(),
    };
    let name = CString::new(sc.name.as_str()).unwrap_or_else(|_| c"spherebot".to_owned());
    let cguid = CString::new(guid).map_err(|e| e.to_string())?;
    let resources = url_of(&dir.join("resources"));
    let inst = lib.fmi2Instantiate.as_ref().map_err(|e| format!("fmi2Instantiate: {e}"))?;
    // SAFETY: all strings are valid C strings and the callback struct outlives the call.
    let c =
        unsafe { inst(name.as_ptr(), fmi2Type_fmi2CoSimulation, cguid.as_ptr(), resources.as_ptr(), &callbacks, 0, 0) };
    if c.is_null() {
        return Err("fmi2Instantiate failed (see the FMU's log above)".into());
    }
    let s = Slave { lib, c };
    call!(s, fmi2SetupExperiment(0, 0.0, 0.0, 1, sc.duration))?;
    // Parameters, initial conditions and solver settings of the scenario.
    let mut pv = Vec::new();
    for f in Params::FIELDS {
        pv.push((vr(&vrs, f.name)?, (f.get)(&sc.params)));
    }
    for f in InitialConditions::FIELDS {
        pv.push((vr(&vrs, f.name)?, (f.get)(&sc.initial)));
    }
    pv.push((vr(&vrs, "rtol")?, sc.solver.rtol));
    pv.push((vr(&vrs, "atol")?, sc.solver.atol));
    pv.push((vr(&vrs, "max_step")?, sc.solver.max_step));
    let (pvr, pval): (Vec<u32>, Vec<f64>) = pv.into_iter().unzip();
    s.set_real(&pvr, &pval)?;
    let ivr = [vr(&vrs, "integrator")?];
    let ival = [sc.solver.integrator.code()];
    call!(s, fmi2SetInteger(ivr.as_ptr(), 1, ival.as_ptr()))?;
    call!(s, fmi2EnterInitializationMode())?;
    let in_vr = [vr(&vrs, "tau_drive")?, vr(&vrs, "tau_steer")?];
    let i0 = sc.inputs.at(0.0);
    s.set_real(&in_vr, &[i0.tau_drive, i0.tau_steer])?;
    call!(s, fmi2ExitInitializationMode())?;
    // Every public output: the FMU's outputs plus the inputs in force.
    let mut out_vr = Vec::with_capacity(N_OUTPUTS);
    for n in Outputs::names() {
        out_vr.push(vr(&vrs, n)?);
    }
    let mut plan = sc.clone();
    plan.output_interval = step;
    let mut stepper = FmuStepper { s: &s, in_vr, out_vr, t: 0.0, warnings: 0 };
    plan.drive(&mut stepper, |t, o| rows.push((t, *o)), |t| progress.set(t)).map_err(|e| e.error)?;
    let warnings = stepper.warnings;
    call!(s, fmi2Terminate())?;
    Ok(warnings)
}

/// The FMU instance as a scenario stepper (communication points at the
/// scenario's event times).
struct FmuStepper<'a> {
    s: &'a Slave,
    in_vr: [u32; 2],
    out_vr: Vec<u32>,
    t: f64,
    warnings: u64,
}

impl Stepper for FmuStepper<'_> {
    type Error = String;

    fn set_inputs(&mut self, i: Inputs) -> Result<(), String> {
        self.s.set_real(&self.in_vr, &[i.tau_drive, i.tau_steer]).map(|_| ())
    }

    /// The inputs are already in force: `drive` sets them at t = 0 and at every switch.
    fn step(&mut self, dt: f64, _inputs: Inputs) -> Result<(), String> {
        let (s, t) = (self.s, self.t);
        let f = s.lib.fmi2DoStep.as_ref().map_err(|e| format!("fmi2DoStep: {e}"))?;
        // SAFETY: live component; scalar arguments only.
        let st = unsafe { f(s.c, t, dt, 1) };
        match st {
            0 => {}
            1 => self.warnings += 1,
            2 => {
                let mut last = f64::NAN;
                let mut term: fmi2Boolean = 0;
                call!(s, fmi2GetRealStatus(fmi2StatusKind_fmi2LastSuccessfulTime, &mut last))?;
                call!(s, fmi2GetBooleanStatus(fmi2StatusKind_fmi2Terminated, &mut term))?;
                let _ = call!(s, fmi2Terminate());
                return Err(format!(
                    "fmi2DoStep from t = {t} s was discarded (last successful time {last} s, terminated = {})",
                    term != 0
                ));
            }
            _ => return Err(format!("fmi2DoStep from t = {t} s returned {}", status_name(st))),
        }
        self.t = t + dt;
        Ok(())
    }

    fn outputs(&mut self) -> Result<Outputs, String> {
        let mut v = [0.0; N_OUTPUTS];
        let s = self.s;
        call!(s, fmi2GetReal(self.out_vr.as_ptr(), self.out_vr.len(), v.as_mut_ptr()))?;
        Ok(Outputs::from_array(&v))
    }
}

/// `file:///abs/path` for a directory, percent-encoding what a URI needs.
fn url_of(p: &Path) -> CString {
    let mut u = String::from("file://");
    for b in p.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            u.push(b as char);
        } else {
            u.push_str(&format!("%{b:02X}"));
        }
    }
    CString::new(u).unwrap_or_default()
}

/// Run `spherebot cosim`.
pub fn run(a: CosimArgs) -> crate::CliResult {
    let _ = log::set_logger(&LOGGER).map(|()| log::set_max_level(log::LevelFilter::Warn));
    let sc = a.scenario.load()?;
    let step = a.step.unwrap_or(sc.output_interval);
    if !(step.is_finite() && step > 0.0) {
        return Err(format!("--step {step} must be finite and > 0").into());
    }
    let dir = unzip(&a.fmu)?;
    let mut rows = Vec::new();
    let out = &a.output;
    let mut progress = Progress::new(sc.duration, out.quiet);
    let wall = std::time::Instant::now();
    let result = run_fmu(&dir.0, &sc, step, &mut rows, &mut progress);
    progress.finish();
    out.write(&format!("spherebot cosim: {}", sc.name), &rows)?;
    let warnings = result.map_err(|e| format!("{e}{}", out.saved_note()))?;
    if !out.quiet {
        eprintln!(
            "{}: {} s co-simulated through {} in {:.3} s, {} rows, communication step {step} s{}",
            sc.name,
            rows.last().map(|r| r.0).unwrap_or(0.0),
            a.fmu.display(),
            wall.elapsed().as_secs_f64(),
            rows.len(),
            if warnings > 0 { format!(", {warnings} steps with a contact warning") } else { String::new() }
        );
    }
    out.report();
    Ok(())
}
