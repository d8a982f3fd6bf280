//! A master this project did not write, the registry's `fmi` crate (0.8, FMI 2.0 importer),
//! loads the packaged FMU (`target/fmu/SphericalRobot.fmu`, built by `cargo xtask fmu` on
//! demand), runs paper-fig3 through it and is compared with the plant library stepped the
//! same way. Variable references come from the crate's own parse of the model description.

#[path = "fmu_support.rs"]
mod support;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::Fmi2Res;
use fmi::schema::fmi2::Causality;
use fmi::traits::{FmiImport, FmiInstance, FmiStatus};
use spherebot_plant::{Inputs, Outputs, Plant, Scenario};

const H: f64 = 0.01;
const N: usize = 1000; // 10 s

/// The packaged FMU (the zip), built once per process.
fn fmu_zip() -> std::path::PathBuf {
    support::fmu_dir(); // runs `cargo xtask fmu` under the package lock
    support::target_dir().join("fmu").join("SphericalRobot.fmu")
}

fn import() -> Fmi2Import {
    fmi::import::from_path(fmu_zip()).expect("the fmi crate imports SphericalRobot.fmu")
}

fn vr(imp: &Fmi2Import, name: &str) -> u32 {
    imp.model_description().model_variable_by_name(name).unwrap_or_else(|e| panic!("{name}: {e}")).value_reference
}

/// The outputs' names and value references in the crate's parse (document order).
fn output_vrs(imp: &Fmi2Import) -> Vec<(String, u32)> {
    imp.model_description()
        .get_model_variables()
        .filter(|v| matches!(v.causality, Causality::Output))
        .map(|v| (v.name.clone(), v.value_reference))
        .collect()
}

fn read(inst: &mut InstanceCS, vrs: &[(String, u32)]) -> Vec<f64> {
    let refs: Vec<u32> = vrs.iter().map(|v| v.1).collect();
    let mut v = vec![f64::NAN; refs.len()];
    inst.get_real(&refs, &mut v).expect("fmi2GetReal");
    v
}

fn lib_values(o: &Outputs, vrs: &[(String, u32)]) -> Vec<f64> {
    let names: Vec<&str> = Outputs::names().collect();
    let a = o.to_array();
    vrs.iter()
        .map(|(n, _)| a[names.iter().position(|m| m == n).unwrap_or_else(|| panic!("{n} not an output"))])
        .collect()
}

fn paper_fig3() -> Plant {
    Scenario::builtin("paper-fig3").unwrap().plant().unwrap()
}

/// Instantiate, set lean0 = π/4 and tau_drive = 1, initialise (no tolerance, start 0, stop 10 s).
fn initialized(imp: &Fmi2Import, name: &str) -> InstanceCS {
    let mut inst = imp.instantiate_cs(name, false, false).expect("fmi2Instantiate");
    assert_eq!(Common::get_version(&inst), "2.0");
    assert_eq!(inst.get_types_platform(), "default");
    inst.set_real(&[vr(imp, "lean0")], &[std::f64::consts::FRAC_PI_4]).unwrap();
    inst.set_real(&[vr(imp, "tau_drive")], &[1.0]).unwrap();
    // FmiInstance::enter_initialization_mode calls fmi2SetupExperiment, then fmi2EnterInitializationMode.
    FmiInstance::enter_initialization_mode(&mut inst, None, 0.0, Some(N as f64 * H)).unwrap();
    FmiInstance::exit_initialization_mode(&mut inst).unwrap();
    inst
}

#[derive(Default)]
struct Diff {
    max_abs: f64,
    not_bit_identical: usize,
    first: Option<(usize, String, f64, f64)>,
}

fn compare(step: usize, vrs: &[(String, u32)], fmu: &[f64], lib: &[f64], d: &mut Diff) {
    for ((a, b), (name, _)) in fmu.iter().zip(lib).zip(vrs) {
        d.max_abs = d.max_abs.max((a - b).abs());
        if a.to_bits() != b.to_bits() {
            d.not_bit_identical += 1;
            d.first.get_or_insert((step, name.clone(), *a, *b));
        }
    }
}

#[test]
fn model_description_as_the_crate_parses_it() {
    let imp = import();
    let md = imp.model_description();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "SphericalRobot");
    assert_eq!(md.guid, spherebot_fmu::guid());
    let cs = md.co_simulation.as_ref().expect("CoSimulation");
    assert_eq!(cs.model_identifier, "SphericalRobot");
    assert_eq!(cs.can_get_and_set_fmu_state, Some(true));
    assert_eq!(cs.can_serialize_fmu_state, Some(true));
    let me = md.model_exchange.as_ref().expect("ModelExchange");
    assert_eq!(me.model_identifier, "SphericalRobot");
    assert_eq!(md.num_variables(), spherebot_fmu::vars::variables().len());
    for v in spherebot_fmu::vars::variables() {
        assert_eq!(vr(&imp, v.name), v.vr, "{}", v.name);
    }
    let outs = output_vrs(&imp);
    // 100..=124 the original outputs, 125..=135 the ones added with the singularity-free state.
    assert_eq!(outs.len(), 36);
    assert_eq!(outs.iter().map(|v| v.1).collect::<Vec<_>>(), (100..136).collect::<Vec<u32>>());
    assert_eq!((vr(&imp, "tau_drive"), vr(&imp, "tau_steer")), (0, 1));
    let de = md.default_experiment.as_ref().expect("DefaultExperiment");
    assert_eq!((de.start_time(), de.stop_time(), de.step_size()), (0.0, 10.0, Some(0.01)));
    eprintln!(
        "the fmi crate parsed {} variables, {} outputs; unpacked in {:?}",
        md.num_variables(),
        outs.len(),
        imp.archive_path()
    );
}

#[test]
fn paper_fig3_10s_matches_the_library() {
    let imp = import();
    let outs = output_vrs(&imp);
    let mut inst = initialized(&imp, "registry-fig3");
    let mut p = paper_fig3();
    // Plant::new starts with zero inputs; the FMU was given tau_drive = 1 before initialisation,
    // and the outputs at t = 0 (the contact force) depend on the input in force.
    p.set_inputs(Inputs::new(1.0, 0.0)).unwrap();
    let mut d = Diff::default();
    compare(0, &outs, &read(&mut inst, &outs), &lib_values(&p.outputs(), &outs), &mut d);
    let (mut warnings, mut lib_contacts) = (0, 0);
    for k in 0..N {
        inst.set_real(&[vr(&imp, "tau_drive")], &[1.0]).unwrap();
        let rep = p.step(H, Inputs::new(1.0, 0.0)).unwrap();
        let res = inst.do_step(k as f64 * H, H, true).unwrap_or_else(|e| panic!("fmi2DoStep {k}: {e}"));
        warnings += matches!(res, Fmi2Res::Warning) as usize;
        lib_contacts += rep.contact.is_some() as usize;
        compare(k + 1, &outs, &read(&mut inst, &outs), &lib_values(&p.outputs(), &outs), &mut d);
    }
    assert_eq!(warnings, lib_contacts, "fmi2Warning steps vs the library's contact reports");
    let fin = read(&mut inst, &outs);
    let lib = lib_values(&p.outputs(), &outs);
    for name in ["x", "y", "heading", "lean"] {
        let i = outs.iter().position(|v| v.0 == name).unwrap();
        eprintln!("t = 10 s  {name:>8}: fmu {:+.17e}  lib {:+.17e}", fin[i], lib[i]);
    }
    eprintln!(
        "{} steps x {} outputs: max |fmu - lib| = {:e}, values not bit-identical: {}, warnings: {warnings}",
        N,
        outs.len(),
        d.max_abs,
        d.not_bit_identical
    );
    assert!(d.max_abs <= 1e-9, "max |fmu - lib| = {:e}; first (step, output, fmu, lib): {:?}", d.max_abs, d.first);
    assert_eq!(d.not_bit_identical, 0);
    assert!(inst.last_successful_time().unwrap() > 9.999);
    assert!(!inst.terminated().unwrap());
    FmiInstance::terminate(&mut inst).unwrap();
}

#[test]
fn fmu_state_get_set_serialize_through_the_crate() {
    let imp = import();
    let outs = output_vrs(&imp);
    let drive = vr(&imp, "tau_drive");
    let mut inst = initialized(&imp, "registry-state");
    let run = |inst: &mut InstanceCS, from: usize, to: usize| -> Vec<Vec<f64>> {
        (from..to)
            .map(|k| {
                inst.set_real(&[drive], &[1.0]).unwrap();
                inst.do_step(k as f64 * H, H, true).unwrap();
                read(inst, &outs)
            })
            .collect()
    };
    run(&mut inst, 0, 500);
    let at5 = read(&mut inst, &outs);
    let s = inst.get_fmu_state().expect("fmi2GetFMUstate");
    let first = run(&mut inst, 500, N);
    // Roll back to t = 5 s and redo the second half: the same bits.
    inst.set_fmu_state(&s).ok().expect("fmi2SetFMUstate");
    assert_eq!(read(&mut inst, &outs), at5);
    let again = run(&mut inst, 500, N);
    assert_eq!(first, again);
    // Serialize, deserialize into a second instance of the same import, continue there.
    let bytes = inst.serialize_fmu_state(&s).expect("fmi2SerializeFMUstate");
    let mut other = initialized(&imp, "registry-state-2");
    let s2 = other.deserialize_fmu_state(&bytes).expect("fmi2DeSerializeFMUstate");
    other.set_fmu_state(&s2).ok().expect("fmi2SetFMUstate (deserialized)");
    assert_eq!(read(&mut other, &outs), at5);
    assert_eq!(run(&mut other, 500, N), first);
    // update_fmu_state overwrites a saved state in place (fmi2GetFMUstate with a non-null state).
    inst.update_fmu_state(&s).ok().expect("fmi2GetFMUstate in place");
    let at10 = read(&mut inst, &outs);
    other.set_fmu_state(&s2).ok().unwrap(); // back to 5 s ...
    let s2b = other.deserialize_fmu_state(&inst.serialize_fmu_state(&s).unwrap()).unwrap();
    other.set_fmu_state(&s2b).ok().unwrap(); // ... and on to 10 s
    assert_eq!(read(&mut other, &outs), at10);
    // Against the library: the second half equals a straight 10 s run.
    let mut p = paper_fig3();
    for _ in 0..N {
        p.step(H, Inputs::new(1.0, 0.0)).unwrap();
    }
    assert_eq!(at10, lib_values(&p.outputs(), &outs));
    eprintln!("serialized FMU state: {} bytes; rollback, deserialize and update reproduce every bit", bytes.len());
    // The saved states are freed by the crate when the instances drop.
}
