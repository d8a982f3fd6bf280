//! A master this project did not write, the registry's `fmi` crate (0.8, features `fmi2` and
//! `fmi3`), drives the packaged archives through its own safe API:
//!
//! - `SphericalRobot-fmi3.fmu`: FMI 3.0 Co-Simulation (paper-fig3 step for step against the
//!   library, bit-identical) and FMI 3.0 Model Exchange (paper-fig3 integrated by a classical RK4
//!   written here over the crate's calls, the crate having no solver); call-sequence errors, bad
//!   value references, NaN, event iteration (the quaternion's renormalisation), rollback of a
//!   rejected integrator step, Reset, two instances at once;
//! - `SphericalRobot.fmu`: FMI 2.0 Model Exchange: paper-fig3 by the same RK4, directional
//!   derivatives against central differences of the crate's own `fmi2GetDerivatives`, event
//!   iteration, FMU state get/set/serialize, errors.
//!
//! Value references come from the crate's own parse of each model description.
//!
//! Null pointers cannot be produced through the crate's safe API (every pointer it passes is a
//! slice's, a local's or a `CString`'s). They are covered by the raw tests:
//! `fmu3_cs.rs` (`null_pointers_are_refused`), `fmu3_me.rs` (`bad_arguments_are_refused_and_not_applied`),
//! `master_me.rs` and `master_fmi3.rs` (the project's master's raw escapes), `fmu_master.rs`
//! and `fmu_me.rs` (FMI 2).
//!
//! What the crate (fmi-0.8.0) does not drive, with its source lines:
//! - It cannot import `SphericalRobot-fmi3.fmu` as it is: fmi-schema-0.8.0 parses `<Float64>`
//!   strictly (src/fmi3/variable/mod.rs:250-251) and lacks the standard's `unit`, `nominal`,
//!   `quantity`, `displayUnit`, `relativeQuantity` and `unbounded` attributes (mod.rs:252-291),
//!   so `fmi::import::from_path` fails with `unknown field "unit" in element "FmiFloat64"`. Our
//!   description is valid FMI 3.0 (fmpy and fmutool validate it); [`import3`] hands the same
//!   archive, minus those two metadata attributes, to the crate's own `fmi::import::new`.
//! - FMI 3 FMU state: `get_fmu_state`/`set_fmu_state` are compiled out (`#[cfg(false)]`,
//!   src/fmi3/traits.rs:100-109 and src/fmi3/instance/common.rs:421-427); `Fmu3State`
//!   (src/fmi3/instance/mod.rs:130) has no constructor; there is no wrapper of
//!   fmi3SerializedFMUStateSize / fmi3SerializeFMUState / fmi3DeserializeFMUState /
//!   fmi3FreeFMUState, and the instance pointer is private (src/fmi3/instance/mod.rs:28). So
//!   FMI 3 rollback is driven here as an integrator's rejected step (fmi3SetTime and
//!   fmi3SetContinuousStates back to the last completed point) and as fmi3Reset; the FMU
//!   state of both interfaces is driven raw in fmu3_cs.rs / fmu3_me.rs and by the project's
//!   master in master_fmi3.rs / master_me.rs.
//! - fmi3GetDirectionalDerivative and fmi3GetAdjointDerivative: no wrapper anywhere in
//!   src/fmi3 (the bindings exist in fmi-sys only); driven raw in fmu3_me.rs.
//! - fmi2GetDirectionalDerivative (src/fmi2/instance/common.rs:222-223) asserts
//!   `known_vrs.len() == dv_unknown_values.len()` where it means `dv_known_values.len()`:
//!   only square seeds (as many knowns as unknowns) can be asked for, anything else panics,
//!   and a seed shorter than the knowns is passed on unchecked (the FMU then reads past the
//!   slice). The test pads every request to 13 × 13 with zero-seeded knowns.

#[path = "fmu_support.rs"]
mod support;

use std::sync::{Mutex, Once};

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::InstanceME as InstanceME2;
use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::instance::{InstanceCS, InstanceME};
use fmi::fmi3::{CoSimulation, Common, Fmi3Error, Fmi3Model, Fmi3Res, GetSet, ModelExchange};
use fmi::schema::fmi3::{AbstractVariableTrait, Causality};
use fmi::traits::{FmiImport, FmiModelExchange, FmiStatus};
use fmi::EventFlags;
use spherebot_fmu::vars::{variables, Target};
use spherebot_plant::chartfree::model::IQ;
use spherebot_plant::{Inputs, Integrator, Outputs, Plant, Scenario, SolverSettings};

/// The CS communication step and number of steps (10 s), as the other fig3 tests.
const H: f64 = 0.01;
const STEPS: usize = 1000;
/// The RK4 step of the Model Exchange runs.
const H_ME: f64 = 0.001;
const N_STATES: usize = 13;

// --- messages: the crate's FMI 3 logger forwards the FMU's messages to the `log` crate ---

static LOGGED: Mutex<Vec<String>> = Mutex::new(Vec::new());

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            LOGGED.lock().unwrap().push(r.args().to_string());
        }
    }
    fn flush(&self) {}
}

static CAPTURE: Capture = Capture;

fn capture_log() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        log::set_logger(&CAPTURE).expect("no other logger in this test binary");
        log::set_max_level(log::LevelFilter::Warn);
    });
}

/// Whether some warning or error message logged so far contains every one of `parts`.
fn logged(parts: &[&str]) -> bool {
    LOGGED.lock().unwrap().iter().any(|m| parts.iter().all(|p| m.contains(p)))
}

// --- imports ---

/// The FMI 3 archive as the crate imports it. fmi-schema 0.8.0 parses `<Float64>` strictly
/// (`strict(unknown_attribute, unknown_element)`, fmi-schema-0.8.0/src/fmi3/variable/mod.rs:250-251)
/// and its struct (mod.rs:252-291) lacks the standard's real-variable attributes `quantity`,
/// `unit`, `displayUnit`, `relativeQuantity`, `unbounded` and `nominal` (FMI 3.0 fmi3Variable.xsd,
/// fmi3RealBaseAttributes and fmi3Float64Attributes), so `fmi::import::from_path` refuses our
/// valid model description with `unknown field "unit" in element "FmiFloat64"`. Then the same
/// archive is handed to the crate's own `fmi::import::new` with `unit` and `nominal` removed
/// from the `<Float64>` elements (metadata only: the binary, the token, the value references
/// and the structure are untouched). When the crate parses the archive as it is, it is used as
/// it is.
fn import3() -> Fmi3Import {
    capture_log();
    support::fmu_dir(); // runs `cargo xtask fmu` (both archives) under the package lock
    let path = support::target_dir().join("fmu").join("SphericalRobot-fmi3.fmu");
    match fmi::import::from_path::<Fmi3Import>(&path) {
        Ok(imp) => imp,
        Err(e) => {
            assert!(e.to_string().contains(r#"unknown field "unit" in element "FmiFloat64""#), "a new refusal: {e}");
            fmi::import::new(std::io::Cursor::new(without_real_attributes(&path)))
                .unwrap_or_else(|e| panic!("the fmi crate imports {path:?} without unit and nominal: {e}"))
        }
    }
}

/// The archive at `path`, re-zipped in memory with ` unit="…"` and ` nominal="…"` removed from
/// every `<Float64 …>` line of modelDescription.xml (one element per line, as xtask writes it).
fn without_real_attributes(path: &std::path::Path) -> Vec<u8> {
    use std::io::{Read, Write};
    fn strip(line: &str, attr: &str) -> String {
        let key = format!(" {attr}=\"");
        match line.find(&key) {
            Some(i) => {
                let end = i + key.len() + line[i + key.len()..].find('"').expect("a closing quote") + 1;
                format!("{}{}", &line[..i], &line[end..])
            }
            None => line.to_owned(),
        }
    }
    let mut zin = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut zout = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let (mut stripped, opts) = (0, zip::write::SimpleFileOptions::default());
    for i in 0..zin.len() {
        let mut f = zin.by_index(i).unwrap();
        let name = f.name().expect("a UTF-8 name").to_string();
        if f.is_dir() {
            zout.add_directory(name, opts).unwrap();
            continue;
        }
        let mut bytes = Vec::new();
        f.read_to_end(&mut bytes).unwrap();
        if name == "modelDescription.xml" {
            let xml = String::from_utf8(bytes).unwrap();
            let lines: Vec<String> = xml
                .lines()
                .map(|l| {
                    if l.trim_start().starts_with("<Float64 ") {
                        stripped += 1;
                        strip(&strip(l, "unit"), "nominal")
                    } else {
                        l.to_owned()
                    }
                })
                .collect();
            bytes = (lines.join("\n") + "\n").into_bytes();
        }
        zout.start_file(name, opts).unwrap();
        zout.write_all(&bytes).unwrap();
    }
    assert_eq!(stripped, 96, "every Float64 variable, one per line");
    zout.finish().unwrap().into_inner()
}

fn import2() -> Fmi2Import {
    capture_log();
    fmi::import::from_path(support::fmu_archive()).expect("the fmi crate imports SphericalRobot.fmu")
}

fn vr3(imp: &Fmi3Import, name: &str) -> u32 {
    imp.model_description()
        .model_variables
        .find_by_name(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .value_reference()
}

fn vr2(imp: &Fmi2Import, name: &str) -> u32 {
    imp.model_description().model_variable_by_name(name).unwrap_or_else(|e| panic!("{name}: {e}")).value_reference
}

/// The outputs' names and value references in the crate's parse (document order).
fn outputs3(imp: &Fmi3Import) -> Vec<(String, u32)> {
    imp.model_description()
        .model_variables
        .iter_abstract()
        .filter(|v| v.causality() == Causality::Output)
        .map(|v| (v.name().to_owned(), v.value_reference()))
        .collect()
}

fn outputs2(imp: &Fmi2Import) -> Vec<(String, u32)> {
    imp.model_description()
        .get_model_variables()
        .filter(|v| matches!(v.causality, fmi::schema::fmi2::Causality::Output))
        .map(|v| (v.name.clone(), v.value_reference))
        .collect()
}

/// (state, derivative) value references in the order of the crate's parse of
/// ModelStructure/ContinuousStateDerivative and each derivative's `derivative` attribute.
fn states3(imp: &Fmi3Import) -> (Vec<u32>, Vec<u32>) {
    let md = imp.model_description();
    let floats = md.model_variables.float64();
    md.model_structure
        .continuous_state_derivatives()
        .map(|u| {
            let der = floats.iter().find(|v| v.value_reference() == u.value_reference).expect("a Float64 derivative");
            (der.derivative().expect("the derivative names its state"), u.value_reference)
        })
        .unzip()
}

/// The same from the FMI 2 parse: ModelStructure/Derivatives indices and Real/@derivative.
fn states2(imp: &Fmi2Import) -> (Vec<u32>, Vec<u32>) {
    let md = imp.model_description();
    let vars = &md.model_variables.variables;
    md.model_structure
        .derivatives
        .unknowns
        .iter()
        .map(|u| {
            let der = &vars[u.index as usize - 1];
            let fmi::schema::fmi2::ScalarVariableElement::Real(r) = &der.elem else {
                panic!("{} is not Real", der.name)
            };
            let state = &vars[r.derivative.expect("the derivative names its state") as usize - 1];
            (state.value_reference, der.value_reference)
        })
        .unzip()
}

/// The project's own declaration of the state and derivative value references.
fn declared_states() -> (Vec<u32>, Vec<u32>) {
    let find = |t: Target| variables().iter().find(|v| v.target == t).unwrap().vr;
    (
        (0..N_STATES).map(|k| find(Target::State(k))).collect(),
        (0..N_STATES).map(|k| find(Target::Derivative(k))).collect(),
    )
}

fn fig3() -> Scenario {
    Scenario::builtin("paper-fig3").unwrap()
}

/// The library's outputs in the order of `vrs` (looked up by name).
fn lib_values(o: &Outputs, vrs: &[(String, u32)]) -> Vec<f64> {
    let names: Vec<&str> = Outputs::names().collect();
    let a = o.to_array();
    vrs.iter()
        .map(|(n, _)| a[names.iter().position(|m| m == n).unwrap_or_else(|| panic!("{n} not an output"))])
        .collect()
}

fn read3<T: GetSet>(inst: &mut T, vrs: &[(String, u32)]) -> Vec<f64> {
    let refs: Vec<u32> = vrs.iter().map(|v| v.1).collect();
    let mut v = vec![f64::NAN; refs.len()];
    inst.get_float64(&refs, &mut v).expect("fmi3GetFloat64");
    v
}

fn read2(inst: &mut InstanceME2, vrs: &[(String, u32)]) -> Vec<f64> {
    let refs: Vec<u32> = vrs.iter().map(|v| v.1).collect();
    let mut v = vec![f64::NAN; refs.len()];
    fmi::fmi2::instance::Common::get_real(inst, &refs, &mut v).expect("fmi2GetReal");
    v
}

/// Largest |a − b| / max(1, |b|) over two runs' samples, with where it is.
fn max_rel(a: &[Vec<f64>], b: &[Vec<f64>], vrs: &[(String, u32)]) -> (f64, usize, String) {
    let mut worst = (0.0, 0, String::new());
    assert_eq!(a.len(), b.len());
    for (k, (ra, rb)) in a.iter().zip(b).enumerate() {
        for ((x, y), (name, _)) in ra.iter().zip(rb).zip(vrs) {
            let d = (x - y).abs() / y.abs().max(1.0);
            assert!(d.is_finite(), "sample {k}, {name}: {x} vs {y}");
            if d > worst.0 {
                worst = (d, k, name.clone());
            }
        }
    }
    worst
}

// --- FMI 3 instances ---

/// A CS instance (logging on, no event mode, no early return), lean0 of paper-fig3 and
/// tau_drive = 1 set, initialised from 0 to 10 s: Step Mode.
fn cs3(imp: &Fmi3Import, name: &str) -> InstanceCS {
    let mut inst = imp.instantiate_cs(name, false, true, false, false, &[]).expect("fmi3InstantiateCoSimulation");
    assert_eq!(Common::get_version(&inst), "3.0");
    inst.set_float64(&[vr3(imp, "lean0")], &[fig3().initial.lean0]).unwrap();
    inst.set_float64(&[vr3(imp, "tau_drive")], &[1.0]).unwrap();
    Common::enter_initialization_mode(&mut inst, None, 0.0, Some(STEPS as f64 * H)).unwrap();
    Common::exit_initialization_mode(&mut inst).unwrap();
    inst
}

/// fmi3DoStep through the crate, the out-arguments checked: no event handling, no
/// termination, no early return, lastSuccessfulTime the step's end (`t` is the FMU's own
/// time, accumulated step by step as a master does).
fn do_step3(inst: &mut InstanceCS, t: f64, h: f64) -> Result<Fmi3Res, Fmi3Error> {
    let (mut ev, mut term, mut early, mut last) = (true, true, true, f64::NAN);
    let r = inst.do_step(t, h, false, &mut ev, &mut term, &mut early, &mut last);
    if r.is_ok() {
        assert!(!ev && !term && !early, "flags of the step at {t}");
        assert_eq!(last.to_bits(), (t + h).to_bits(), "lastSuccessfulTime");
    }
    r
}

/// Event iteration: fmi3UpdateDiscreteStates (fmi2NewDiscreteStates) until no more is asked
/// for. Returns (iterations, whether a continuous state changed).
fn event_iteration<M: FmiModelExchange>(m: &mut M) -> (usize, bool) {
    let (mut n, mut changed) = (0, false);
    loop {
        let mut f = EventFlags::default();
        m.update_discrete_states(&mut f).expect("update discrete states");
        n += 1;
        assert!(
            !f.terminate_simulation && !f.nominals_of_continuous_states_changed && f.next_event_time.is_none(),
            "{f:?}"
        );
        changed |= f.values_of_continuous_states_changed;
        if !f.discrete_states_need_update {
            return (n, changed);
        }
        assert!(n < 10, "the event iteration converges");
    }
}

/// An FMI 3 ME instance of paper-fig3 (lean0, tau_drive = 1) in Continuous-Time Mode.
fn me3(imp: &Fmi3Import, name: &str) -> InstanceME {
    let mut m = imp.instantiate_me(name, false, true).expect("fmi3InstantiateModelExchange");
    m.set_float64(&[vr3(imp, "lean0")], &[fig3().initial.lean0]).unwrap();
    Common::enter_initialization_mode(&mut m, None, 0.0, Some(10.0)).unwrap();
    m.set_float64(&[vr3(imp, "tau_drive"), vr3(imp, "tau_steer")], &[1.0, 0.0]).unwrap();
    Common::exit_initialization_mode(&mut m).unwrap();
    assert_eq!(event_iteration(&mut m), (1, false));
    ModelExchange::enter_continuous_time_mode(&mut m).unwrap();
    assert_eq!(m.get_number_of_continuous_states().unwrap(), N_STATES);
    assert_eq!(m.get_number_of_event_indicators().unwrap(), 0);
    m
}

/// An FMI 2 ME instance of paper-fig3 in Continuous-Time Mode.
fn me2(imp: &Fmi2Import, name: &str) -> InstanceME2 {
    use fmi::fmi2::instance::Common as C2;
    let mut m = imp.instantiate_me(name, false, true).expect("fmi2Instantiate(ModelExchange)");
    m.set_real(&[vr2(imp, "lean0")], &[fig3().initial.lean0]).unwrap();
    // FmiInstance::enter_initialization_mode is fmi2SetupExperiment + fmi2EnterInitializationMode.
    fmi::traits::FmiInstance::enter_initialization_mode(&mut m, None, 0.0, Some(10.0)).unwrap();
    m.set_real(&[vr2(imp, "tau_drive"), vr2(imp, "tau_steer")], &[1.0, 0.0]).unwrap();
    fmi::traits::FmiInstance::exit_initialization_mode(&mut m).unwrap();
    assert_eq!(event_iteration(&mut m), (1, false));
    FmiModelExchange::enter_continuous_time_mode(&mut m).unwrap();
    m
}

// --- the RK4 master, over the crate's generic Model Exchange trait ---

struct MeRun<R> {
    /// `read` at t = 0 and after every `every` steps.
    samples: Vec<R>,
    derivative_calls: usize,
    step_events: usize,
    renormalisations: usize,
}

fn derivative<M: FmiModelExchange>(m: &mut M, t: f64, x: &[f64], calls: &mut usize) -> Vec<f64> {
    m.set_time(t).expect("set time");
    m.set_continuous_states(x).expect("set continuous states");
    let mut d = vec![f64::NAN; x.len()];
    m.get_continuous_state_derivatives(&mut d).expect("get derivatives");
    *calls += 1;
    d
}

fn axpy(x: &[f64], h: f64, k: &[f64]) -> Vec<f64> {
    x.iter().zip(k).map(|(a, b)| a + h * b).collect()
}

/// Classical RK4 from the instance's current time `t0` and states, `steps` steps of `h`, each
/// completed with CompletedIntegratorStep (and a step event handled by the event iteration).
/// `hook(m, k)` runs before step k (a test may disturb and restore the instance there).
fn rk4_run<M: FmiModelExchange, R>(
    m: &mut M,
    t0: f64,
    h: f64,
    steps: usize,
    every: usize,
    mut read: impl FnMut(&mut M) -> R,
    mut hook: impl FnMut(&mut M, usize),
) -> MeRun<R> {
    let mut x = vec![f64::NAN; N_STATES];
    m.get_continuous_states(&mut x).expect("get continuous states");
    let mut run = MeRun { samples: vec![read(m)], derivative_calls: 0, step_events: 0, renormalisations: 0 };
    for k in 0..steps {
        hook(m, k);
        let t = t0 + k as f64 * h;
        let c = &mut run.derivative_calls;
        let k1 = derivative(m, t, &x, c);
        let k2 = derivative(m, t + 0.5 * h, &axpy(&x, 0.5 * h, &k1), c);
        let k3 = derivative(m, t + 0.5 * h, &axpy(&x, 0.5 * h, &k2), c);
        let k4 = derivative(m, t + h, &axpy(&x, h, &k3), c);
        let mut next: Vec<f64> =
            (0..N_STATES).map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).collect();
        m.set_time(t0 + (k + 1) as f64 * h).unwrap();
        m.set_continuous_states(&next).unwrap();
        let (mut enter, mut terminate) = (true, true);
        m.completed_integrator_step(true, &mut enter, &mut terminate).expect("completed integrator step");
        assert!(!terminate);
        if enter {
            run.step_events += 1;
            m.enter_event_mode().unwrap();
            let (_, changed) = event_iteration(m);
            run.renormalisations += changed as usize;
            m.enter_continuous_time_mode().unwrap();
            m.get_continuous_states(&mut next).unwrap();
        }
        x = next;
        if (k + 1) % every == 0 {
            run.samples.push(read(m));
        }
    }
    run
}

/// The library's paper-fig3 outputs every `H` for 10 s with these solver settings.
fn library_run(solver: SolverSettings, vrs: &[(String, u32)]) -> Vec<Vec<f64>> {
    let sc = fig3();
    let mut p = Plant::new(sc.params, sc.initial, solver).unwrap();
    p.set_inputs(Inputs::new(1.0, 0.0)).unwrap();
    let mut out = vec![lib_values(&p.outputs(), vrs)];
    for k in 0..STEPS {
        assert_eq!(sc.inputs.at(k as f64 * H), Inputs::new(1.0, 0.0), "paper-fig3 holds tau_drive = 1");
        p.step(H, Inputs::new(1.0, 0.0)).unwrap();
        out.push(lib_values(&p.outputs(), vrs));
    }
    out
}

/// The library with the same RK4 step as the ME runs.
fn library_rk4() -> SolverSettings {
    SolverSettings { integrator: Integrator::Rk4, max_step: H_ME, ..fig3().solver }
}

// === FMI 3 ===

#[test]
fn fmi3_model_description_as_the_crate_parses_it() {
    let imp = import3();
    let md = imp.model_description();
    assert_eq!(md.fmi_version, "3.0");
    assert_eq!(md.model_name, "SphericalRobot");
    assert_eq!(md.instantiation_token, spherebot_fmu::fmi3::instantiation_token());
    let me = md.model_exchange.as_ref().expect("ModelExchange");
    let cs = md.co_simulation.as_ref().expect("CoSimulation");
    assert!(md.scheduled_execution.is_none());
    assert_eq!((me.model_identifier.as_str(), cs.model_identifier.as_str()), ("SphericalRobot", "SphericalRobot"));
    assert_eq!(me.needs_completed_integrator_step, Some(true));
    assert_eq!((me.can_get_and_set_fmu_state, me.provides_directional_derivatives), (Some(true), Some(true)));
    assert_eq!((cs.can_serialize_fmu_state, cs.provides_adjoint_derivatives), (Some(true), Some(true)));
    // Every variable the project declares, by name and value reference, plus the independent time.
    for v in variables() {
        assert_eq!(vr3(&imp, v.name), v.vr, "{}", v.name);
    }
    let time = md.model_variables.find_by_name("time").expect("time");
    assert_eq!(time.causality(), Causality::Independent);
    assert_eq!(md.model_variables.len(), variables().len() + 1);
    let outs = outputs3(&imp);
    assert_eq!(outs.iter().map(|v| v.1).collect::<Vec<_>>(), (100..136).collect::<Vec<u32>>());
    assert_eq!(md.model_structure.outputs().count(), 36);
    assert_eq!(states3(&imp), declared_states(), "states and derivatives as the project declares them");
    assert_eq!(md.model_structure.event_indicators().count(), 0);
    let de = md.default_experiment.as_ref().expect("DefaultExperiment");
    assert_eq!((de.start_time, de.stop_time, de.step_size), (Some(0.0), Some(10.0), Some(0.01)));
}

#[test]
fn fmi3_co_simulation_paper_fig3_bit_identical_with_the_library() {
    let imp = import3();
    let outs = outputs3(&imp);
    let drive = vr3(&imp, "tau_drive");
    let mut inst = cs3(&imp, "crate3-cs-fig3");
    let sc = fig3();
    let mut p = sc.plant().unwrap();
    p.set_inputs(Inputs::new(1.0, 0.0)).unwrap();
    let (mut max_abs, mut not_identical, mut warnings, mut contacts) = (0.0f64, 0usize, 0usize, 0usize);
    let mut cmp = |fmu: &[f64], lib: &[f64]| {
        for (a, b) in fmu.iter().zip(lib) {
            max_abs = max_abs.max((a - b).abs());
            not_identical += (a.to_bits() != b.to_bits()) as usize;
        }
    };
    cmp(&read3(&mut inst, &outs), &lib_values(&p.outputs(), &outs));
    let mut t = 0.0;
    for k in 0..STEPS {
        let u = sc.inputs.at(t);
        inst.set_float64(&[drive], &[u.tau_drive]).unwrap();
        let rep = p.step(H, u).unwrap();
        let r = do_step3(&mut inst, t, H).unwrap_or_else(|e| panic!("fmi3DoStep {k}: {e}"));
        t += H;
        warnings += (r == Fmi3Res::Warning) as usize;
        contacts += rep.contact.is_some() as usize;
        cmp(&read3(&mut inst, &outs), &lib_values(&p.outputs(), &outs));
    }
    eprintln!(
        "fmi crate, FMI 3 CS, paper-fig3 {STEPS} steps x {} outputs: max |fmu - lib| = {max_abs:e}, \
         not bit-identical: {not_identical}, warnings {warnings}",
        outs.len()
    );
    assert_eq!(warnings, contacts, "fmi3Warning steps vs the library's contact reports");
    // fmu3_cs.rs holds the raw FMI 3 CS lockstep to bit identity; the crate adds nothing.
    assert_eq!(not_identical, 0, "max |fmu - lib| = {max_abs:e}");
    Common::terminate(&mut inst).unwrap();
}

#[test]
fn fmi3_model_exchange_paper_fig3_by_rk4_matches_the_library() {
    let imp = import3();
    let outs = outputs3(&imp);
    let every = (H / H_ME).round() as usize;
    let mut m = me3(&imp, "crate3-me-fig3");
    let run = rk4_run(&mut m, 0.0, H_ME, STEPS * every, every, |m| read3(m, &outs), |_, _| {});
    // (1) Against the library integrating the same equations by the same RK4 with the same
    // step. The FMU's derivatives are the library's (bit-identical, fmu3_me.rs); the library
    // renormalises q after every step and the FMU only when |q| drifted by 1e-6, but f is
    // homogeneous in q, so an RK4 step commutes with scaling q (plant/src/chartfree/ode.rs):
    // the two trajectories differ by rounding only. Rounding of ~1e-16 relative per operation,
    // over 10^4 steps of a few hundred operations, with the error growth of 10 s of this
    // motion (the two trajectories' difference stays below 1e-12 unless amplified ~1000x):
    // bound 1e-9 relative.
    let lib_rk4 = library_run(library_rk4(), &outs);
    let (d_rk4, at, name) = max_rel(&run.samples, &lib_rk4, &outs);
    // (2) Against the library as it runs by default (dopri5, rtol = atol = 1e-10). RK4's global
    // error at h = 1 ms is ~ T·h⁴·|y⁽⁵⁾|, below 1e-9 for rates of a few rad/s; dopri5's at
    // 1e-10 is ~1e-9 over 10 s. The issue asks every ME master to match to 1e-6.
    let lib = library_run(fig3().solver, &outs);
    let (d_lib, at2, name2) = max_rel(&run.samples, &lib, &outs);
    eprintln!(
        "fmi crate, FMI 3 ME, paper-fig3 by RK4 h = {H_ME} s: {} derivative calls, {} step events \
         ({} renormalisations); max |fmu - lib| / max(1, |lib|): vs library RK4 {d_rk4:e} ({name} at sample {at}), \
         vs library dopri5 {d_lib:e} ({name2} at sample {at2})",
        run.derivative_calls, run.step_events, run.renormalisations
    );
    assert!(d_rk4 <= 1e-9, "vs library RK4: {d_rk4:e} ({name} at sample {at})");
    assert!(d_lib <= 1e-6, "vs library dopri5: {d_lib:e} ({name2} at sample {at2})");
    assert_eq!(run.derivative_calls, 4 * STEPS * every);
    assert_eq!(run.step_events, run.renormalisations, "a step event is a renormalisation");
    Common::enter_event_mode(&mut m).unwrap();
    Common::terminate(&mut m).unwrap();
}

#[test]
fn fmi3_call_sequence_errors_are_error_statuses_not_crashes() {
    let imp = import3();
    let (x, drive) = (vr3(&imp, "x"), vr3(&imp, "tau_drive"));
    // Co-Simulation, Instantiated: no step, no exit, no terminate, no outputs yet.
    let mut c = imp.instantiate_cs("crate3-seq-cs", false, true, false, false, &[]).unwrap();
    assert_eq!(do_step3(&mut c, 0.0, H), Err(Fmi3Error::Error));
    assert!(logged(&["fmi3DoStep", "illegal call sequence"]));
    assert_eq!(Common::exit_initialization_mode(&mut c), Err(Fmi3Error::Error));
    assert_eq!(Common::terminate(&mut c), Err(Fmi3Error::Error));
    assert_eq!(c.get_float64(&[x], &mut [0.0]), Err(Fmi3Error::Error));
    // Capabilities the FMU does not have, in any state: configuration mode, clocks, output
    // derivatives, event mode in CS (hasEventMode = false), per-element dependencies.
    assert_eq!(Common::enter_configuration_mode(&mut c), Err(Fmi3Error::Error));
    assert_eq!(c.get_clock(&[x], &mut [false]), Err(Fmi3Error::Error));
    assert_eq!(c.get_number_of_variable_dependencies(x), Err(Fmi3Error::Error));
    Common::enter_initialization_mode(&mut c, None, 0.0, None).unwrap();
    assert_eq!(Common::enter_initialization_mode(&mut c, None, 0.0, None), Err(Fmi3Error::Error));
    assert_eq!(do_step3(&mut c, 0.0, H), Err(Fmi3Error::Error));
    Common::exit_initialization_mode(&mut c).unwrap();
    assert_eq!(Common::enter_event_mode(&mut c), Err(Fmi3Error::Error));
    assert_eq!(Common::update_discrete_states(&mut c, &mut EventFlags::default()), Err(Fmi3Error::Error));
    assert_eq!(c.get_output_derivatives(&[x], &[1], &mut [0.0]), Err(Fmi3Error::Error));
    // Step Mode: a fixed parameter is not settable, the communication point must follow on.
    assert_eq!(c.set_float64(&[vr3(&imp, "lean0")], &[0.1]), Err(Fmi3Error::Error));
    assert!(logged(&["fixed parameter"]));
    assert_eq!(do_step3(&mut c, 0.5, H), Err(Fmi3Error::Error));
    assert_eq!(do_step3(&mut c, 0.0, -1.0), Err(Fmi3Error::Error));
    c.set_float64(&[drive], &[1.0]).unwrap();
    assert!(do_step3(&mut c, 0.0, H).is_ok(), "the refusals changed nothing");
    Common::terminate(&mut c).unwrap();
    assert_eq!(do_step3(&mut c, H, H), Err(Fmi3Error::Error));
    assert_eq!(Common::terminate(&mut c), Err(Fmi3Error::Error));
    Common::reset(&mut c).unwrap();
    assert_eq!(do_step3(&mut c, 0.0, H), Err(Fmi3Error::Error), "Reset is Instantiated again");
    // Model Exchange: the ME functions in the wrong modes.
    let mut m = imp.instantiate_me("crate3-seq-me", false, true).unwrap();
    assert_eq!(ModelExchange::set_continuous_states(&mut m, &[0.0; N_STATES]), Err(Fmi3Error::Error));
    assert!(logged(&["fmi3SetContinuousStates", "illegal call sequence"]));
    assert_eq!(ModelExchange::enter_continuous_time_mode(&mut m), Err(Fmi3Error::Error));
    Common::enter_initialization_mode(&mut m, None, 0.0, None).unwrap();
    assert_eq!(Common::enter_event_mode(&mut m), Err(Fmi3Error::Error), "not from Initialization Mode");
    Common::exit_initialization_mode(&mut m).unwrap();
    // Event Mode: derivatives yes; states not settable; no integrator step.
    let mut d = [0.0; N_STATES];
    assert!(ModelExchange::get_continuous_state_derivatives(&mut m, &mut d).is_ok());
    assert_eq!(ModelExchange::set_continuous_states(&mut m, &[0.0; N_STATES]), Err(Fmi3Error::Error));
    let (mut enter, mut term) = (false, false);
    assert_eq!(ModelExchange::completed_integrator_step(&mut m, true, &mut enter, &mut term), Err(Fmi3Error::Error));
    event_iteration(&mut m);
    ModelExchange::enter_continuous_time_mode(&mut m).unwrap();
    assert_eq!(ModelExchange::enter_continuous_time_mode(&mut m), Err(Fmi3Error::Error), "already there");
    assert_eq!(Common::update_discrete_states(&mut m, &mut EventFlags::default()), Err(Fmi3Error::Error));
    assert!(ModelExchange::completed_integrator_step(&mut m, true, &mut enter, &mut term).is_ok());
    assert!(!enter && !term);
    // Scheduled Execution: the crate refuses it from the model description already.
    assert!(imp.instantiate_se("crate3-se", false, true).is_err());
}

#[test]
fn fmi3_bad_value_references_and_nan_are_refused_and_change_nothing() {
    let imp = import3();
    let outs = outputs3(&imp);
    let (x, drive, steer) = (vr3(&imp, "x"), vr3(&imp, "tau_drive"), vr3(&imp, "tau_steer"));
    let mut a = cs3(&imp, "crate3-bad-a");
    let mut b = cs3(&imp, "crate3-bad-b"); // the untouched twin
    assert_eq!(a.get_float64(&[x, 9999], &mut [0.0; 2]), Err(Fmi3Error::Error));
    assert!(logged(&["fmi3GetFloat64", "9999"]));
    assert_eq!(a.set_float64(&[9999], &[1.0]), Err(Fmi3Error::Error));
    assert_eq!(a.set_float64(&[spherebot_plant::names::TIME_VR], &[1.0]), Err(Fmi3Error::Error), "time is not set");
    assert_eq!(a.get_int32(&[x], &mut [0]), Err(Fmi3Error::Error), "x is no Int32");
    assert_eq!(a.get_float64(&[x], &mut [0.0; 2]), Err(Fmi3Error::Error), "two values for one reference");
    // NaN and infinity: refused, nothing applied (neither value of the call).
    assert_eq!(a.set_float64(&[drive, steer], &[0.5, f64::NAN]), Err(Fmi3Error::Error));
    assert!(logged(&["tau_steer", "NaN"]));
    assert_eq!(a.set_float64(&[drive], &[f64::INFINITY]), Err(Fmi3Error::Error));
    let mut u = [f64::NAN; 2];
    a.get_float64(&[drive, steer], &mut u).unwrap();
    assert_eq!(u, [1.0, 0.0]);
    let mut t = 0.0;
    for _ in 0..50 {
        assert!(do_step3(&mut a, t, H).is_ok());
        assert!(do_step3(&mut b, t, H).is_ok());
        t += H;
    }
    let (ra, rb) = (read3(&mut a, &outs), read3(&mut b, &outs));
    assert_eq!(ra.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), rb.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    // Model Exchange: NaN states and time refused, the states kept.
    let mut m = me3(&imp, "crate3-bad-me");
    let mut x0 = [f64::NAN; N_STATES];
    ModelExchange::get_continuous_states(&mut m, &mut x0).unwrap();
    let mut bad = x0;
    bad[0] = f64::NAN;
    assert_eq!(ModelExchange::set_continuous_states(&mut m, &bad), Err(Fmi3Error::Error));
    assert!(logged(&["fmi3SetContinuousStates", "not finite"]));
    assert_eq!(ModelExchange::set_continuous_states(&mut m, &x0[..12]), Err(Fmi3Error::Error), "12 of 13");
    assert_eq!(ModelExchange::set_time(&mut m, f64::NAN), Err(Fmi3Error::Error));
    assert_eq!(m.set_float64(&[drive], &[f64::NAN]), Err(Fmi3Error::Error));
    let mut x1 = [f64::NAN; N_STATES];
    ModelExchange::get_continuous_states(&mut m, &mut x1).unwrap();
    assert_eq!(x1, x0);
    assert_eq!(ModelExchange::get_continuous_state_derivatives(&mut m, &mut [0.0; 12]), Err(Fmi3Error::Error));
}

#[test]
fn fmi3_event_iteration_renormalises_a_drifted_quaternion() {
    let imp = import3();
    let outs = outputs3(&imp);
    let mut m = me3(&imp, "crate3-event");
    // Move on a little first, so the state is a moving one.
    rk4_run(&mut m, 0.0, H_ME, 100, 100, |_| (), |_, _| {});
    let mut x = [f64::NAN; N_STATES];
    ModelExchange::get_continuous_states(&mut m, &mut x).unwrap();
    let before = read3(&mut m, &outs);
    let mut drifted = x;
    for c in &mut drifted[IQ..IQ + 4] {
        *c *= 1.01;
    }
    ModelExchange::set_continuous_states(&mut m, &drifted).unwrap();
    let at_drift = read3(&mut m, &outs);
    let (mut enter, mut term) = (false, true);
    ModelExchange::completed_integrator_step(&mut m, true, &mut enter, &mut term).unwrap();
    assert!(enter && !term, "a norm off by 1 % asks for Event Mode");
    Common::enter_event_mode(&mut m).unwrap();
    let mut f = EventFlags::default();
    Common::update_discrete_states(&mut m, &mut f).unwrap();
    assert!(f.values_of_continuous_states_changed && !f.discrete_states_need_update, "{f:?}");
    let mut f2 = EventFlags::default();
    Common::update_discrete_states(&mut m, &mut f2).unwrap();
    assert!(!f2.values_of_continuous_states_changed, "a second iteration changes nothing: {f2:?}");
    ModelExchange::enter_continuous_time_mode(&mut m).unwrap();
    let mut y = [f64::NAN; N_STATES];
    ModelExchange::get_continuous_states(&mut m, &mut y).unwrap();
    let n = y[IQ..IQ + 4].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((n - 1.0).abs() <= 4.0 * f64::EPSILON, "|q| = {n}");
    for i in 0..N_STATES {
        if (IQ..IQ + 4).contains(&i) {
            // The direction of q is kept (x itself had |q| within 1e-6 of one).
            assert!((y[i] - x[i]).abs() <= 2e-6, "q[{}]: {} vs {}", i - IQ, y[i], x[i]);
        } else {
            assert_eq!(y[i], drifted[i], "state {i} is not touched");
        }
    }
    // The outputs depend on q/|q| only: the same before the drift, with it and after it, to
    // rounding (relative 1e-13 allows a few hundred roundings).
    let after = read3(&mut m, &outs);
    for (i, (name, _)) in outs.iter().enumerate() {
        for (w, v) in [("drifted", at_drift[i]), ("renormalised", after[i])] {
            assert!((v - before[i]).abs() <= 1e-13 * before[i].abs().max(1.0), "{name} {w}: {v} vs {}", before[i]);
        }
    }
}

#[test]
fn fmi3_rollback_of_a_rejected_step_and_reset_reproduce_a_run_exactly() {
    let imp = import3();
    let outs = outputs3(&imp);
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    // Two ME instances of one import at once: `plain` runs 2 s straight; `rolled` at every
    // 50th step first tries a wild step (a time 0.3 s on, states moved, inputs changed, the
    // derivatives and outputs read there) and rejects it: fmi3SetTime and
    // fmi3SetContinuousStates back to the last completed point, the inputs back, as an
    // adaptive integrator does. The two runs must agree to the last bit, Euler outputs (the
    // discrete branch and windings) included.
    let (drive, steer) = (vr3(&imp, "tau_drive"), vr3(&imp, "tau_steer"));
    let mut plain = me3(&imp, "crate3-plain");
    let mut rolled = me3(&imp, "crate3-rolled");
    let ref_run = rk4_run(&mut plain, 0.0, H_ME, 2000, 10, |m| bits(read3(m, &outs)), |_, _| {});
    let mut rejected = 0;
    let roll_run = rk4_run(
        &mut rolled,
        0.0,
        H_ME,
        2000,
        10,
        |m| bits(read3(m, &outs)),
        |m, k| {
            if k % 50 != 25 {
                return;
            }
            let t = k as f64 * H_ME;
            let mut x = [f64::NAN; N_STATES];
            ModelExchange::get_continuous_states(m, &mut x).unwrap();
            let mut wild = x;
            wild[0] += 3.0;
            wild[IQ + 1] += 0.5;
            wild[N_STATES - 1] += 4.0;
            ModelExchange::set_time(m, t + 0.3).unwrap();
            ModelExchange::set_continuous_states(m, &wild).unwrap();
            m.set_float64(&[drive, steer], &[-2.0, 0.7]).unwrap();
            let mut d = [f64::NAN; N_STATES];
            ModelExchange::get_continuous_state_derivatives(m, &mut d).unwrap();
            read3(m, &outs);
            ModelExchange::set_time(m, t).unwrap();
            ModelExchange::set_continuous_states(m, &x).unwrap();
            m.set_float64(&[drive, steer], &[1.0, 0.0]).unwrap();
            rejected += 1;
        },
    );
    assert_eq!(rejected, 40);
    assert_eq!(roll_run.samples.len(), ref_run.samples.len());
    for (k, (a, b)) in roll_run.samples.iter().zip(&ref_run.samples).enumerate() {
        assert_eq!(a, b, "sample {k}: a rejected step left a trace");
    }
    // fmi3Reset is the rollback to the start: the same CS run again, bit for bit.
    let mut c = cs3(&imp, "crate3-reset");
    let run = |c: &mut InstanceCS| -> Vec<Vec<u64>> {
        let mut t = 0.0;
        (0..200)
            .map(|_| {
                c.set_float64(&[drive], &[1.0]).unwrap();
                assert!(do_step3(c, t, H).is_ok());
                t += H;
                bits(read3(c, &outs))
            })
            .collect()
    };
    let first = run(&mut c);
    Common::reset(&mut c).unwrap();
    c.set_float64(&[vr3(&imp, "lean0")], &[fig3().initial.lean0]).unwrap();
    Common::enter_initialization_mode(&mut c, None, 0.0, None).unwrap();
    Common::exit_initialization_mode(&mut c).unwrap();
    assert_eq!(run(&mut c), first);
}

#[test]
fn fmi3_two_instances_at_once_stay_independent() {
    let imp = import3();
    let outs = outputs3(&imp);
    let drive = vr3(&imp, "tau_drive");
    // Two CS instances and one ME instance of the same import, stepped interleaved.
    let mut a = cs3(&imp, "crate3-two-a");
    let mut b = cs3(&imp, "crate3-two-b");
    let mut m = me3(&imp, "crate3-two-me");
    b.set_float64(&[drive], &[-1.0]).unwrap();
    let mut pa = fig3().plant().unwrap();
    let mut pb = fig3().plant().unwrap();
    let me_alone = {
        let mut lone = me3(&imp, "crate3-two-me-alone");
        rk4_run(&mut lone, 0.0, H_ME, 300, 10, |m| read3(m, &outs), |_, _| {}).samples
    };
    let mut me_samples = vec![read3(&mut m, &outs)];
    let mut t = 0.0;
    for k in 0..30 {
        assert!(do_step3(&mut a, t, H).is_ok());
        me_samples.extend(rk4_run(&mut m, t, H_ME, 10, 10, |m| read3(m, &outs), |_, _| {}).samples.into_iter().skip(1));
        assert!(do_step3(&mut b, t, H).is_ok());
        pa.step(H, Inputs::new(1.0, 0.0)).unwrap();
        pb.step(H, Inputs::new(-1.0, 0.0)).unwrap();
        assert_eq!(read3(&mut a, &outs), lib_values(&pa.outputs(), &outs), "a at step {k}");
        assert_eq!(read3(&mut b, &outs), lib_values(&pb.outputs(), &outs), "b at step {k}");
        t += H;
    }
    assert_eq!(me_samples, me_alone, "the ME instance as if alone");
    // An error in one instance is its own: b steps on.
    assert_eq!(do_step3(&mut a, 99.0, H), Err(Fmi3Error::Error));
    assert!(do_step3(&mut b, t, H).is_ok());
    assert!(do_step3(&mut a, t, H).is_ok(), "and a too, the refused call changed nothing");
}

// === FMI 2 Model Exchange ===

#[test]
fn fmi2_model_exchange_paper_fig3_by_rk4_matches_the_library() {
    let imp = import2();
    assert_eq!(states2(&imp), declared_states(), "states and derivatives as the project declares them");
    assert_eq!(imp.model_description().num_states(), N_STATES);
    let outs = outputs2(&imp);
    assert_eq!(outs.len(), 36);
    let every = (H / H_ME).round() as usize;
    let mut m = me2(&imp, "crate2-me-fig3");
    let mut nominals = [f64::NAN; N_STATES];
    FmiModelExchange::get_nominals_of_continuous_states(&mut m, &mut nominals).unwrap();
    assert!(nominals.iter().all(|v| v.is_finite() && *v > 0.0), "{nominals:?}");
    let run = rk4_run(&mut m, 0.0, H_ME, STEPS * every, every, |m| read2(m, &outs), |_, _| {});
    // The bounds of the FMI 3 ME test: the same equations, the same RK4.
    let (d_rk4, at, name) = max_rel(&run.samples, &library_run(library_rk4(), &outs), &outs);
    let (d_lib, at2, name2) = max_rel(&run.samples, &library_run(fig3().solver, &outs), &outs);
    eprintln!(
        "fmi crate, FMI 2 ME, paper-fig3 by RK4 h = {H_ME} s: {} derivative calls, {} step events; \
         max |fmu - lib| / max(1, |lib|): vs library RK4 {d_rk4:e} ({name} at sample {at}), \
         vs library dopri5 {d_lib:e} ({name2} at sample {at2})",
        run.derivative_calls, run.step_events
    );
    assert!(d_rk4 <= 1e-9, "vs library RK4: {d_rk4:e} ({name} at sample {at})");
    assert!(d_lib <= 1e-6, "vs library dopri5: {d_lib:e} ({name2} at sample {at2})");
}

/// A deterministic pseudo-random number in [-1, 1).
fn rnd(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn fmi2_directional_derivatives_match_central_differences_of_the_crates_get_derivatives() {
    use fmi::fmi2::instance::{Common as C2, ModelExchange as Me2};
    let imp = import2();
    let (svr, dvr) = states2(&imp);
    let (drive, steer) = (vr2(&imp, "tau_drive"), vr2(&imp, "tau_steer"));
    // 13 outputs (a square request, see the module docs): chart-free ones and regular Euler ones.
    let out_names = [
        "x",
        "y",
        "heading",
        "lean",
        "spin",
        "energy",
        "contact_fz",
        "imu_ax",
        "imu_wz",
        "shell_wz",
        "q_w",
        "q_x",
        "q_z",
    ];
    let ovr: Vec<u32> = out_names.iter().map(|n| vr2(&imp, n)).collect();
    let mut m = me2(&imp, "crate2-jac");
    // Points along paper-fig3 (every 0.5 s of the RK4 run) and random regular states and inputs.
    let mut points: Vec<([f64; N_STATES], [f64; 2])> = Vec::new();
    let fig3_states = rk4_run(
        &mut m,
        0.0,
        H_ME,
        2000,
        500,
        |m| {
            let mut x = [0.0; N_STATES];
            Me2::get_continuous_states(m, &mut x).unwrap();
            x.to_vec()
        },
        |_, _| {},
    );
    points.extend(fig3_states.samples.iter().map(|x| (<[f64; N_STATES]>::try_from(&x[..]).unwrap(), [1.0, 0.0])));
    let mut seed = 11u64;
    for _ in 0..3 {
        let init = spherebot_plant::InitialConditions {
            heading0: rnd(&mut seed),
            lean0: 0.6 * rnd(&mut seed),
            spin0: rnd(&mut seed),
            swing0: 0.5 * rnd(&mut seed),
            tilt0: 0.3 * rnd(&mut seed),
            ..Default::default()
        };
        let mut y = spherebot_plant::chartfree::model::from_initial(&init);
        for v in &mut y[8..] {
            *v = rnd(&mut seed);
        }
        points.push((y, [rnd(&mut seed), rnd(&mut seed)]));
    }
    let set = |m: &mut InstanceME2, x: &[f64], u: [f64; 2]| {
        Me2::set_continuous_states(m, x).unwrap();
        m.set_real(&[drive, steer], &u).unwrap();
    };
    let eval = |m: &mut InstanceME2, x: &[f64], u: [f64; 2]| -> Vec<f64> {
        set(m, x, u);
        let mut d = vec![f64::NAN; N_STATES];
        Me2::get_derivatives(m, &mut d).unwrap();
        let mut o = vec![f64::NAN; ovr.len()];
        m.get_real(&ovr, &mut o).unwrap();
        d.extend(o);
        d
    };
    let h = 1e-6;
    let (mut columns, mut worst) = (0, 0.0f64);
    for (p, (x, u)) in points.iter().enumerate() {
        // The 15 knowns: the 13 states and the 2 inputs; each as the one seeded known of a
        // 13-known request (the other knowns padded in with zero seeds).
        for j in 0..N_STATES + 2 {
            let mut knowns = svr.clone();
            let mut seedv = vec![0.0; N_STATES];
            if j < N_STATES {
                seedv[j] = 1.0;
            } else {
                knowns[0] = [drive, steer][j - N_STATES];
                seedv[0] = 1.0;
            }
            set(&mut m, x, *u);
            let mut ad = vec![f64::NAN; 2 * N_STATES];
            m.get_directional_derivative(&dvr, &knowns, &seedv, &mut ad[..N_STATES])
                .expect("fmi2GetDirectionalDerivative");
            m.get_directional_derivative(&ovr, &knowns, &seedv, &mut ad[N_STATES..]).expect("of the outputs");
            let (mut xp, mut xm, mut up, mut um) = (*x, *x, *u, *u);
            if j < N_STATES {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - N_STATES] += h;
                um[j - N_STATES] -= h;
            }
            let (fp, fm) = (eval(&mut m, &xp, up), eval(&mut m, &xm, um));
            for i in 0..ad.len() {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                // Central differences: truncation h²/6·|f'''| plus rounding ~1e-16·|f|/h, both
                // ~1e-10 here; the issue's 1e-6 relative leaves room for curvature.
                let scale = ad[i].abs().max(fd.abs()).max(1.0);
                worst = worst.max((ad[i] - fd).abs() / scale);
                let name = if i < N_STATES { format!("der{i}") } else { out_names[i - N_STATES].to_owned() };
                assert!(
                    (ad[i] - fd).abs() <= 1e-6 * scale,
                    "point {p}: d {name} / d known {j}: AD {} vs FD {fd}",
                    ad[i]
                );
            }
            columns += 1;
        }
    }
    eprintln!(
        "fmi crate, FMI 2 ME: {columns} directional-derivative columns at {} points; \
         max |AD - FD| / max(1, |AD|, |FD|) = {worst:e}",
        points.len()
    );
    // A non-finite seed is refused.
    let mut out = vec![0.0; N_STATES];
    let mut nan_seed = vec![0.0; N_STATES];
    nan_seed[3] = f64::NAN;
    assert!(m.get_directional_derivative(&dvr, &svr, &nan_seed, &mut out).is_err());
    let mut bad = svr.clone();
    bad[0] = 987_654;
    assert!(m.get_directional_derivative(&dvr, &bad, &[1.0; N_STATES], &mut out).is_err(), "unknown known");
}

#[test]
fn fmi2_model_exchange_errors_event_iteration_and_fmu_state() {
    use fmi::fmi2::instance::{Common as C2, ModelExchange as Me2};
    let imp = import2();
    let outs = outputs2(&imp);
    // Call sequence: no states before initialisation, no integrator step in Event Mode.
    let mut e = imp.instantiate_me("crate2-seq", false, true).unwrap();
    assert!(Me2::set_continuous_states(&mut e, &[0.0; N_STATES]).is_err());
    assert!(Me2::enter_continuous_time_mode(&mut e).is_err());
    let mut d = [0.0; N_STATES];
    fmi::traits::FmiInstance::enter_initialization_mode(&mut e, None, 0.0, None).unwrap();
    fmi::traits::FmiInstance::exit_initialization_mode(&mut e).unwrap();
    assert!(Me2::get_derivatives(&mut e, &mut d).is_ok(), "derivatives in Event Mode");
    let (mut enter, mut term) = (false, false);
    assert!(Me2::completed_integrator_step(&mut e, true, &mut enter, &mut term).is_err());
    assert!(Me2::set_continuous_states(&mut e, &[0.0; N_STATES]).is_err());
    // Bad value references and NaN in Continuous-Time Mode: refused, nothing applied.
    let mut m = me2(&imp, "crate2-errors");
    let mut x0 = [f64::NAN; N_STATES];
    Me2::get_continuous_states(&mut m, &mut x0).unwrap();
    assert!(m.get_real(&[987_654], &mut [0.0]).is_err());
    assert!(m.set_real(&[987_654], &[1.0]).is_err());
    let (drive, steer) = (vr2(&imp, "tau_drive"), vr2(&imp, "tau_steer"));
    assert!(m.set_real(&[drive, steer], &[0.5, f64::NAN]).is_err());
    let mut u = [f64::NAN; 2];
    m.get_real(&[drive, steer], &mut u).unwrap();
    assert_eq!(u, [1.0, 0.0]);
    let mut bad = x0;
    bad[5] = f64::INFINITY;
    assert!(Me2::set_continuous_states(&mut m, &bad).is_err());
    assert!(Me2::set_continuous_states(&mut m, &x0[..12]).is_err());
    let mut x1 = [f64::NAN; N_STATES];
    Me2::get_continuous_states(&mut m, &mut x1).unwrap();
    assert_eq!(x1, x0);
    // Event iteration: a drifted norm is a step event, fmi2NewDiscreteStates renormalises.
    let mut drifted = x0;
    for c in &mut drifted[IQ..IQ + 4] {
        *c *= 0.99;
    }
    Me2::set_continuous_states(&mut m, &drifted).unwrap();
    Me2::completed_integrator_step(&mut m, true, &mut enter, &mut term).unwrap();
    assert!(enter && !term);
    Me2::enter_event_mode(&mut m).unwrap();
    assert_eq!(event_iteration(&mut m), (1, true));
    Me2::enter_continuous_time_mode(&mut m).unwrap();
    Me2::get_continuous_states(&mut m, &mut x1).unwrap();
    let n = x1[IQ..IQ + 4].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((n - 1.0).abs() <= 4.0 * f64::EPSILON, "|q| = {n}");
    // FMU state: saved at 0.5 s into a run, the next 0.5 s redone after a restore and in a
    // second instance from the serialized bytes: the same bits.
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    let mut a = me2(&imp, "crate2-state-a");
    rk4_run(&mut a, 0.0, H_ME, 500, 500, |_| (), |_, _| {});
    let s = a.get_fmu_state().expect("fmi2GetFMUstate");
    let first = rk4_run(&mut a, 0.5, H_ME, 500, 10, |m| bits(read2(m, &outs)), |_, _| {}).samples;
    a.set_fmu_state(&s).ok().expect("fmi2SetFMUstate");
    let again = rk4_run(&mut a, 0.5, H_ME, 500, 10, |m| bits(read2(m, &outs)), |_, _| {}).samples;
    assert_eq!(again, first, "rollback and redo");
    let bytes = a.serialize_fmu_state(&s).expect("fmi2SerializeFMUstate");
    let mut b = me2(&imp, "crate2-state-b");
    let sb = b.deserialize_fmu_state(&bytes).expect("fmi2DeSerializeFMUstate");
    b.set_fmu_state(&sb).ok().expect("fmi2SetFMUstate (deserialized)");
    let in_b = rk4_run(&mut b, 0.5, H_ME, 500, 10, |m| bits(read2(m, &outs)), |_, _| {}).samples;
    assert_eq!(in_b, first, "the second instance continues the first's run");
    assert!(bytes.len() > 100, "{} bytes", bytes.len());
}
