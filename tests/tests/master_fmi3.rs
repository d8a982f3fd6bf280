//! The project's master drives the FMI 3.0 archive (`SphericalRobot-fmi3.fmu`) through
//! Co-Simulation and the common functions: all 75 functions resolved, the library's run step
//! for step, call-sequence errors, bad value references, NaN, null pointers (raw calls), an
//! unsupported capability, state rollback, two instances, and `spherebot cosim --interface cs`
//! against the library on paper-fig3.

#[path = "master_support.rs"]
mod support;

use std::ptr;

use spherebot_master::fmi3::Instance3;
use spherebot_master::{Error, FmiVersion, Interface3, Library3, Status, FMI3_FUNCTIONS};
use spherebot_plant::{Inputs, Outputs, Scenario, N_OUTPUTS};
use support::*;

fn cs(name: &str) -> Instance3 {
    fmu3().instantiate3(&fmu3().config3(name, Interface3::CoSimulation)).unwrap()
}

/// A CS instance of paper-fig3 (lean0 = pi/4) after initialization, tau_drive = 1.
fn initialized(name: &str) -> Instance3 {
    let m = cs(name);
    m.set_float64_by_name(&["lean0"], &[Scenario::builtin("paper-fig3").unwrap().initial.lean0]).unwrap();
    m.enter_initialization_mode(None, 0.0, None).unwrap();
    m.set_float64_by_name(&["tau_drive"], &[1.0]).unwrap();
    m.exit_initialization_mode().unwrap();
    m
}

fn outputs(m: &Instance3) -> Vec<f64> {
    let names: Vec<&str> = Outputs::names().collect();
    m.get_float64_by_name(&names).unwrap()
}

fn refused<T: std::fmt::Debug>(r: Result<T, Error>, function: &str) -> Error {
    let e = r.expect_err("the FMU must refuse");
    assert_eq!(e.status(), Some(Status::Error), "{e}");
    assert!(e.to_string().contains(function) && e.to_string().contains("fmi3Error"), "{e}");
    assert!(!e.messages().is_empty(), "the FMU says why: {e}");
    e
}

#[test]
fn the_archive_is_fmi3_and_all_75_functions_resolve() {
    let fmu = fmu3();
    assert_eq!(fmu.version(), FmiVersion::V3);
    let md = fmu.description();
    assert!(md.co_simulation.is_some());
    assert!(fmu.binary("SphericalRobot").ends_with("binaries/x86_64-linux/SphericalRobot.so"));
    let mut names = FMI3_FUNCTIONS.to_vec();
    assert_eq!(names.len(), 75);
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 75, "75 distinct functions");
    // Loading resolves every one; a missing one would be an error naming it.
    let lib = Library3::load(fmu.binary(&md.co_simulation.as_ref().unwrap().model_identifier)).unwrap();
    assert_eq!(lib.version(), "3.0");
    // FMI 2 calls on an FMI 3 FMU are a typed error, not a crash.
    assert!(matches!(fmu.co_simulation_library(), Err(Error::WrongVersion { .. })));
    // A wrong instantiation token is refused (NULL) with the FMU's message.
    let mut cfg = fmu.config3("bad-token", Interface3::CoSimulation);
    cfg.token = "{not-the-token}".into();
    let e = fmu.instantiate3(&cfg).unwrap_err();
    assert!(matches!(e, Error::Instantiate { function: "fmi3InstantiateCoSimulation", .. }), "{e}");
}

#[test]
fn do_step_follows_the_library_step_for_step() {
    let m = initialized("steps");
    let mut plant = Scenario::builtin("paper-fig3").unwrap().plant().unwrap();
    plant.set_inputs(Inputs::new(1.0, 0.0)).unwrap();
    let mut t = 0.0;
    for k in 0..500 {
        let r = m.do_step(t, 1e-3, true).unwrap();
        assert!(!r.terminate_simulation && !r.early_return && !r.event_handling_needed, "{r:?}");
        plant.step(1e-3, Inputs::new(1.0, 0.0)).unwrap();
        t = (k + 1) as f64 * 1e-3;
        if k % 50 == 49 {
            let lib = plant.outputs().to_array();
            let fmu = outputs(&m);
            assert_eq!(fmu.len(), N_OUTPUTS);
            assert_eq!(&fmu[..], &lib[..], "t = {t}: the FMU is the library, bit for bit");
        }
    }
}

#[test]
fn call_sequence_errors_bad_references_and_nan() {
    // DoStep before initialization.
    refused(cs("seq-a").do_step(0.0, 0.01, true), "fmi3DoStep");
    // ExitInitializationMode without entering it.
    refused(cs("seq-b").exit_initialization_mode(), "fmi3ExitInitializationMode");
    // Model Exchange calls on a Co-Simulation instance.
    refused(initialized("seq-c").set_time(0.1), "fmi3SetTime");
    refused(initialized("seq-d").enter_continuous_time_mode(), "fmi3EnterContinuousTimeMode");
    // An output cannot be set.
    let m = initialized("seq-e");
    let x = m.vr("x", spherebot_master::BaseType::Float64).unwrap();
    refused(m.set_float64(&[x], &[1.0]), "fmi3SetFloat64");
    // An unknown value reference is named.
    let e = refused(initialized("seq-f").get_float64(&[987_654], &mut [0.0]), "fmi3GetFloat64");
    assert!(e.messages().iter().any(|m| m.text.contains("987654")), "{e}");
    // NaN input.
    let m = initialized("seq-g");
    let tau = m.vr("tau_drive", spherebot_master::BaseType::Float64).unwrap();
    let e = refused(m.set_float64(&[tau], &[f64::NAN]), "fmi3SetFloat64");
    assert!(e.messages().iter().any(|m| m.text.contains("tau_drive")), "{e}");
    // A non-positive step.
    refused(initialized("seq-h").do_step(0.0, 0.0, true), "fmi3DoStep");
    // Clocks are not supported: an error with a message, not a crash.
    let m = initialized("seq-i");
    let (f, c) = m.raw();
    let mut clock = false;
    let vr = 0u32;
    // SAFETY: a live instance; one value reference and one writable clock value.
    let s = unsafe { (f.fmi3GetClock)(c, &vr, 1, &mut clock) };
    assert_eq!(s, 3, "fmi3GetClock is unsupported");
    assert!(!m.messages().is_empty());
}

#[test]
fn null_pointers_are_refused() {
    let m = initialized("null");
    let (f, c) = m.raw();
    let vr = [m.vr("x", spherebot_master::BaseType::Float64).unwrap()];
    let mut v = [0.0];
    let (mut a, mut b, mut d) = (false, false, false);
    let mut last = 0.0;
    // SAFETY: hostile but memory-safe calls on a live instance: null pointers a conforming FMU
    // must check before use.
    unsafe {
        assert_eq!((f.fmi3GetFloat64)(c, ptr::null(), 1, v.as_mut_ptr(), 1), 3, "null value references");
        assert_eq!((f.fmi3GetFloat64)(c, vr.as_ptr(), 1, ptr::null_mut(), 1), 3, "null values");
        assert_eq!((f.fmi3SetFloat64)(c, vr.as_ptr(), 1, ptr::null(), 1), 3);
        assert_eq!(
            (f.fmi3DoStep)(c, 0.0, 0.01, true, ptr::null_mut(), &mut b, &mut d, &mut last),
            3,
            "null eventHandlingNeeded"
        );
        assert_eq!((f.fmi3GetFMUState)(c, ptr::null_mut()), 3, "null state pointer");
        assert_eq!((f.fmi3DoStep)(ptr::null_mut(), 0.0, 0.01, true, &mut a, &mut b, &mut d, &mut last), 3);
        // fmi3FreeInstance(NULL) is a no-op.
        (f.fmi3FreeInstance)(ptr::null_mut());
        // A null instance name: no instance.
        let token = std::ffi::CString::new(fmu3().description().guid.clone()).unwrap();
        let i = (f.fmi3InstantiateCoSimulation)(
            ptr::null(),
            token.as_ptr(),
            ptr::null(),
            false,
            false,
            false,
            false,
            ptr::null(),
            0,
            ptr::null_mut(),
            None,
            None,
        );
        assert!(i.is_null(), "a null instance name is refused");
    }
}

#[test]
fn state_rollback_and_serialization() {
    let m = initialized("rollback");
    let mut t = 0.0;
    for _ in 0..100 {
        m.do_step(t, 1e-3, true).unwrap();
        t += 1e-3;
    }
    let s = m.get_state().unwrap();
    let bytes = m.serialize_state(&s).unwrap();
    let t_saved = t;
    let saved = outputs(&m);
    let mut next = Vec::new();
    for _ in 0..100 {
        m.do_step(t, 1e-3, false).unwrap();
        t += 1e-3;
        next.push(outputs(&m));
    }
    m.set_state(&s).unwrap();
    assert_eq!(outputs(&m), saved, "restored");
    // Replaying from the restored state gives the same trajectory, bit for bit.
    let mut t = t_saved;
    for (k, want) in next.iter().enumerate() {
        m.do_step(t, 1e-3, false).unwrap();
        t += 1e-3;
        assert_eq!(&outputs(&m), want, "replayed step {k}");
    }
    // Through the bytes, in a second instance.
    let other = initialized("rollback-other");
    let s2 = other.deserialize_state(&bytes).unwrap();
    other.set_state(&s2).unwrap();
    assert_eq!(outputs(&other), saved, "deserialized into another instance");
    // A state of one instance is not accepted by another (the master refuses it).
    assert!(matches!(other.set_state(&s), Err(Error::ForeignState)));
    m.free_state(s).unwrap();
    other.free_state(s2).unwrap();
}

#[test]
fn two_instances_are_independent() {
    let a = initialized("a");
    let b = cs("b");
    b.set_float64_by_name(&["lean0"], &[0.3]).unwrap();
    b.enter_initialization_mode(None, 0.0, None).unwrap();
    b.set_float64_by_name(&["tau_drive"], &[-0.5]).unwrap();
    b.exit_initialization_mode().unwrap();
    let solo = initialized("solo");
    let mut t = 0.0;
    for _ in 0..200 {
        a.do_step(t, 1e-3, true).unwrap();
        b.do_step(t, 1e-3, true).unwrap();
        solo.do_step(t, 1e-3, true).unwrap();
        t += 1e-3;
    }
    assert_eq!(outputs(&a), outputs(&solo), "a as if alone");
    assert_ne!(outputs(&a), outputs(&b));
}

#[test]
fn cosim_cs_fmi3_matches_the_library_on_paper_fig3() {
    let (log, worst) = cosim_matches_simulate(&fmi3_archive(), "cs", "cs3", 1e-6);
    assert!(log.contains("FMI 3.0 Co-Simulation"), "{log}");
    assert_eq!(worst, 0.0, "FMI 3 Co-Simulation is the library, bit for bit");
}

#[test]
fn cosim_cs_fmi2_still_matches_the_library_bit_for_bit() {
    let (log, worst) = cosim_matches_simulate(&fmi2_archive(), "cs", "cs2", 0.0);
    assert!(log.contains("FMI 2.0 Co-Simulation"), "{log}");
    assert_eq!(worst, 0.0);
}
