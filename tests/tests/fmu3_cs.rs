//! FMI 3.0 Co-Simulation and the common functions, driven directly through
//! the packaged `SphericalRobot-fmi3.fmu`'s binary (fmi-sys's FMI 3 bindings
//! over libloading): call sequence, bad value references, NaN, null
//! pointers, state rollback and serialization, two instances, and the
//! unsupported capabilities.

#[path = "fmu3_support.rs"]
mod support;

use std::ffi::{c_void, CStr, CString};
use std::ptr;

use spherebot_plant::{Inputs, Plant, Scenario};
use support::*;

const LEAN: f64 = std::f64::consts::FRAC_PI_4;

#[test]
fn version_and_the_75_functions() {
    // `lib()` resolves all 75 or fails naming the missing one.
    let lib = lib();
    // SAFETY: no arguments; a static string.
    let v = unsafe { CStr::from_ptr(lib.fmi3GetVersion()) };
    assert_eq!(v.to_str().unwrap(), "3.0");
}

#[test]
fn instantiation_refuses_a_foreign_token_a_missing_name_event_mode_and_scheduled_execution() {
    let env = match I3::try_cs("wrong", "{00000000-0000-0000-0000-000000000000}", false) {
        Ok(_) => panic!("a foreign token was accepted"),
        Err(env) => env,
    };
    let m = messages_of(env);
    assert!(m.iter().any(|t| t.starts_with("fmi3InstantiateCoSimulation: instantiationToken mismatch")), "{m:?}");
    // The FMI 2 GUID is not the FMI 3 token.
    assert!(I3::try_cs("fmi2-guid", &spherebot_fmu::guid(), false).is_err());
    let env = I3::try_cs("events", &token(), true).err().expect("eventModeUsed accepted");
    assert!(messages_of(env).iter().any(|t| t.contains("eventModeUsed must be false")));
    let env = I3::try_cs("", &token(), false).err().expect("an empty name accepted");
    assert!(messages_of(env).iter().any(|t| t.contains("instanceName")));

    let env = next_env();
    let t = CString::new(token()).unwrap();
    // SAFETY: valid strings; the callbacks are null (never called) or ours.
    let c = unsafe {
        lib().fmi3InstantiateScheduledExecution(
            c"se".as_ptr(),
            t.as_ptr(),
            ptr::null(),
            false,
            false,
            env as *mut c_void,
            Some(logger),
            None,
            None,
            None,
        )
    };
    assert!(c.is_null());
    assert!(messages_of(env).iter().any(|t| t.contains("no ScheduledExecution interface")), "{:?}", messages_of(env));
    // A null token.
    let env = next_env();
    // SAFETY: valid name, null token (checked by the FMU).
    let c = unsafe {
        lib().fmi3InstantiateCoSimulation(
            c"nulltoken".as_ptr(),
            ptr::null(),
            ptr::null(),
            false,
            false,
            false,
            false,
            ptr::null(),
            0,
            env as *mut c_void,
            Some(logger),
            None,
        )
    };
    assert!(c.is_null());
    assert!(messages_of(env).iter().any(|t| t.contains("instantiationToken is a null pointer")));
}

/// Step the FMI 3 instance and the library plant with the same (variable) steps; every output
/// bit-identical, the out-arguments of fmi3DoStep as documented.
fn lockstep(name: &str, steps: &[f64], n: usize, inputs: impl Fn(usize) -> Inputs) {
    let m = I3::initialized(&format!("lockstep3-{name}"));
    let mut p: Plant = Scenario::builtin(name).unwrap().plant().unwrap();
    let mut t = 0.0;
    for k in 0..n {
        let h = steps[k % steps.len()];
        let i = inputs(k);
        assert_eq!(m.set(&[vr("tau_drive"), vr("tau_steer")], &[i.tau_drive, i.tau_steer]), OK);
        let rep = p.step(h, i).unwrap();
        let (st, ev, term, early, last) = m.step(t, h);
        assert_eq!(st, if rep.contact.is_some() { WARNING } else { OK }, "step {k}: {:?}", m.messages());
        assert!(!ev && !term && !early);
        t += h;
        assert_eq!(last.to_bits(), t.to_bits(), "lastSuccessfulTime is the end of the step");
        assert_eq!(bits(&m.outputs()), bits(&p.outputs()), "outputs differ after step {k} at t = {t}");
    }
    assert_eq!(m.terminate(), OK);
}

#[test]
fn paper_fig3_and_fig4_lockstep_bit_identical_with_the_library() {
    lockstep("paper-fig3", &[0.01], 200, |_| Inputs::new(1.0, 0.0));
    lockstep("paper-fig4", &[0.01, 0.003, 0.037, 1e-4, 0.02], 150, |k| {
        Inputs::new(0.1 + 0.01 * (k % 7) as f64, 0.05 * ((k % 5) as f64 - 2.0))
    });
}

#[test]
fn call_sequence_errors_are_refused_with_a_message_and_change_nothing() {
    let m = I3::cs("sequence");
    // Instantiated: no values, no steps, no exit.
    assert_eq!(m.get(&[vr("x")]).0, ERROR);
    assert!(
        m.last().starts_with("fmi3GetFloat64: illegal call sequence: not allowed in state Instantiated"),
        "{}",
        m.last()
    );
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    assert!(m.last().starts_with("fmi3DoStep: illegal call sequence"), "{}", m.last());
    assert_eq!(m.exit_init(), ERROR);
    assert_eq!(m.terminate(), ERROR);
    assert_eq!(m.enter_init(), OK);
    // Initialization Mode: values yes, no second enter, no step.
    assert_eq!(m.get(&[vr("x")]).0, OK);
    assert_eq!(m.enter_init(), ERROR);
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    assert_eq!(m.exit_init(), OK);
    // Step Mode: parameters are fixed, inputs settable; no re-initialisation.
    assert_eq!(m.set(&[vr("lean0")], &[0.1]), ERROR);
    assert!(m.last().contains("fixed parameter"), "{}", m.last());
    assert!(m.last().contains("StepMode"), "FMI 3's state name: {}", m.last());
    assert_eq!(m.set(&[vr("tau_drive")], &[1.0]), OK);
    assert_eq!(m.enter_init(), ERROR);
    // The FMU's time is checked.
    assert_eq!(m.do_step(0.5, 0.01), ERROR);
    assert!(m.last().contains("currentCommunicationPoint"), "{}", m.last());
    assert_eq!(m.do_step(0.0, -1.0), ERROR);
    assert_eq!(m.do_step(0.0, 0.01), OK);
    assert_eq!(m.terminate(), OK);
    // Terminated: values yes, steps no.
    assert_eq!(m.get(&[vr("x")]).0, OK);
    assert_eq!(m.do_step(0.01, 0.01), ERROR);
    assert_eq!(m.terminate(), ERROR);
    // Reset: back to Instantiated with the start values.
    assert_eq!(m.reset(), OK);
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    assert_eq!(m.enter_init(), OK);
    assert_eq!(m.get(&[vr("tau_drive")]), (OK, vec![0.0]));
}

#[test]
fn bad_value_references_types_counts_and_nan_are_refused_and_not_applied() {
    let m = I3::initialized("bad-values");
    assert_eq!(m.get(&[vr("x"), 9999]).0, ERROR);
    assert!(m.last().contains("fmi3GetFloat64: unknown value reference 9999"), "{}", m.last());
    assert_eq!(m.set(&[9999], &[1.0]), ERROR);
    // time is the independent variable: read with fmi3GetFloat64 (the current time), never set.
    let time_vr = spherebot_plant::names::TIME_VR;
    assert_eq!(m.get(&[time_vr]), (OK, vec![0.0]));
    assert_eq!(m.set(&[time_vr], &[1.0]), ERROR);
    assert!(m.last().contains("independent variable time"), "{}", m.last());
    // The Int32 `integrator` is not a Float64, and vice versa.
    assert_eq!(m.get(&[vr("integrator")]).0, ERROR);
    let mut i = [-7i32];
    let ivr = [vr("integrator")];
    // SAFETY: live instance; arrays of one element.
    assert_eq!(unsafe { m.lib.fmi3GetInt32(m.c, ivr.as_ptr(), 1, i.as_mut_ptr(), 1) }, OK);
    assert_eq!(i, [0]);
    let xvr = [vr("x")];
    // SAFETY: as above.
    assert_eq!(unsafe { m.lib.fmi3GetInt32(m.c, xvr.as_ptr(), 1, i.as_mut_ptr(), 1) }, ERROR);
    // nValues must equal nValueReferences (no arrays).
    let mut out = [0.0; 2];
    // SAFETY: live instance; `out` holds 2 places, more than the 1 value reference needs.
    assert_eq!(unsafe { m.lib.fmi3GetFloat64(m.c, xvr.as_ptr(), 1, out.as_mut_ptr(), 2) }, ERROR);
    assert!(m.last().contains("nValues = 2 must equal nValueReferences = 1"), "{}", m.last());
    // NaN and infinity: refused, nothing of the call applied.
    assert_eq!(m.set(&[vr("tau_drive"), vr("tau_steer")], &[0.5, f64::NAN]), ERROR);
    assert!(m.last().contains("tau_steer = NaN is not finite"), "{}", m.last());
    assert_eq!(m.get(&[vr("tau_drive"), vr("tau_steer")]), (OK, vec![0.0, 0.0]));
    assert_eq!(m.set(&[vr("tau_drive")], &[f64::INFINITY]), ERROR);
    // Types the FMU has no variables of: nothing is fine, anything else is an unknown reference.
    let mut b = [false];
    // SAFETY: live instance; zero-length and one-element arrays.
    unsafe {
        assert_eq!(m.lib.fmi3GetBoolean(m.c, ptr::null(), 0, ptr::null_mut(), 0), OK);
        assert_eq!(m.lib.fmi3GetBoolean(m.c, xvr.as_ptr(), 1, b.as_mut_ptr(), 1), ERROR);
        assert_eq!(m.lib.fmi3SetUInt64(m.c, xvr.as_ptr(), 1, [1u64].as_ptr(), 1), ERROR);
    }
    assert!(m.last().contains("no variables of this type"), "{}", m.last());
    // The instance still steps.
    assert_eq!(m.do_step(0.0, 0.01), OK);
}

#[test]
fn null_pointers_are_refused() {
    let m = I3::initialized("nulls");
    let xvr = [vr("x")];
    let mut out = [0.0];
    let (mut a, mut b, mut c) = (false, false, false);
    let mut t = 0.0;
    // SAFETY: live instance; every non-null pointer is a valid local; nulls are checked by the FMU.
    unsafe {
        assert_eq!(m.lib.fmi3GetFloat64(m.c, ptr::null(), 1, out.as_mut_ptr(), 1), ERROR);
        assert_eq!(m.lib.fmi3GetFloat64(m.c, xvr.as_ptr(), 1, ptr::null_mut(), 1), ERROR);
        assert!(m.last().contains("values is a null pointer"), "{}", m.last());
        assert_eq!(m.lib.fmi3SetFloat64(m.c, xvr.as_ptr(), 1, ptr::null(), 1), ERROR);
        assert_eq!(m.lib.fmi3DoStep(m.c, 0.0, 0.01, false, ptr::null_mut(), &mut b, &mut c, &mut t), ERROR);
        assert!(m.last().contains("eventHandlingNeeded is a null pointer"), "{}", m.last());
        assert_eq!(m.lib.fmi3DoStep(m.c, 0.0, 0.01, false, &mut a, &mut b, &mut c, ptr::null_mut()), ERROR);
        assert_eq!(m.lib.fmi3GetFMUState(m.c, ptr::null_mut()), ERROR);
        assert_eq!(m.lib.fmi3SetFMUState(m.c, ptr::null_mut()), ERROR);
        assert_eq!(m.lib.fmi3SerializedFMUStateSize(m.c, ptr::null_mut(), ptr::null_mut()), ERROR);
        assert_eq!(m.lib.fmi3DeserializeFMUState(m.c, ptr::null(), 10, ptr::null_mut()), ERROR);
        assert_eq!(m.lib.fmi3SetDebugLogging(m.c, true, 1, ptr::null()), ERROR);
        // A null, foreign or freed instance handle: fmi3Error, no crash.
        assert_eq!(m.lib.fmi3DoStep(ptr::null_mut(), 0.0, 0.01, false, &mut a, &mut b, &mut c, &mut t), ERROR);
        assert_eq!(m.lib.fmi3Terminate(0xdead_0000usize as fmi3Instance), ERROR);
        m.lib.fmi3FreeInstance(ptr::null_mut());
    }
    // Nothing was applied: the step from 0 still works.
    assert_eq!(m.do_step(0.0, 0.01), OK);
}

#[test]
fn state_rollback_and_serialization_are_bit_identical_across_instances() {
    let a = I3::initialized("roll-a");
    let b = I3::initialized("roll-b");
    let torques = |k: usize| [1.0 + 0.1 * (0.3 * k as f64).sin(), 0.05 * (0.7 * k as f64).cos()];
    let mut t = 0.0;
    for k in 0..40 {
        assert_eq!(a.set(&[vr("tau_drive"), vr("tau_steer")], &torques(k)), OK);
        assert!(a.do_step(t, 0.01) <= WARNING);
        t += 0.01;
    }
    let (st, mut s) = a.get_state();
    assert_eq!(st, OK);
    let run = |m: &I3, t0: f64| -> Vec<Vec<u64>> {
        let mut tt = t0;
        (0..25)
            .map(|k| {
                assert_eq!(m.set(&[vr("tau_drive"), vr("tau_steer")], &torques(100 + k)), OK);
                assert!(m.do_step(tt, 0.007) <= WARNING, "{:?}", m.messages());
                tt += 0.007;
                bits(&m.outputs())
            })
            .collect()
    };
    let first = run(&a, t);
    assert_eq!(a.set_state(s), OK);
    assert_eq!(run(&a, t), first, "restore + step again must be bit-identical");
    // The same versioned bytes as FMI 2 (magic SBFU), restored in another instance.
    let (st, blob) = a.serialize(s);
    assert_eq!(st, OK);
    assert_eq!(&blob[..4], b"SBFU");
    let (st, mut sb) = b.deserialize(&blob);
    assert_eq!(st, OK, "{:?}", b.messages());
    assert_eq!(b.set_state(sb), OK);
    assert_eq!(run(&b, t), first);
    // A state belongs to its instance's registry entry but any instance may restore it; a
    // corrupted blob is refused.
    let mut bad = blob.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 1;
    assert_eq!(b.deserialize(&bad).0, ERROR);
    assert!(b.last().contains("corrupted"), "{}", b.last());
    assert_eq!(b.deserialize(&blob[..10]).0, ERROR);
    // A buffer too small.
    let mut small = vec![0u8; 8];
    // SAFETY: live instance; `small` holds 8 bytes.
    assert_eq!(unsafe { a.lib.fmi3SerializeFMUState(a.c, s, small.as_mut_ptr(), small.len()) }, ERROR);
    // Free: the pointer is nulled; freeing null is a no-op; a freed state is foreign.
    let stale = s;
    assert_eq!(a.free_state(&mut s), OK);
    assert!(s.is_null());
    assert_eq!(a.free_state(&mut s), OK);
    assert_eq!(a.set_state(stale), ERROR);
    assert!(a.last().contains("not a live FMU state"), "{}", a.last());
    assert_eq!(b.free_state(&mut sb), OK);
}

#[test]
fn time_reads_the_time_of_the_last_step() {
    let m = I3::initialized("time-read");
    let time_vr = spherebot_plant::names::TIME_VR;
    assert_eq!(m.do_step(0.0, 0.5), OK);
    let (s, v) = m.get(&[vr("x"), time_vr]);
    assert_eq!((s, v[1]), (OK, 0.5), "{:?}", m.messages());
    assert_eq!(v[0], m.outputs().x);
    assert_eq!(m.do_step(0.5, 0.25), OK);
    assert_eq!(m.get(&[time_vr]), (OK, vec![0.75]));
}

#[test]
fn two_instances_are_independent() {
    let a = I3::initialized("two-a");
    let b = I3::initialized("two-b");
    assert_eq!(a.set(&[vr("tau_drive")], &[1.0]), OK);
    assert_eq!(b.set(&[vr("tau_drive")], &[-1.0]), OK);
    let mut t = 0.0;
    for _ in 0..50 {
        assert!(a.do_step(t, 0.01) <= WARNING);
        assert!(b.do_step(t, 0.01) <= WARNING);
        t += 0.01;
    }
    let (xa, xb) = (a.outputs(), b.outputs());
    assert!(xa.spin_rate > 0.1 && xb.spin_rate < -0.1, "{} {}", xa.spin_rate, xb.spin_rate);
    // An error in one leaves the other untouched.
    assert_eq!(a.do_step(99.0, 0.01), ERROR);
    assert_eq!(b.do_step(t, 0.01), OK);
    assert!(b.messages().iter().all(|m| !m.contains("99")));
}

#[test]
fn an_fmi2_handle_is_not_an_fmi3_instance() {
    // The one library exports both versions; each version refuses the other's handles.
    // SAFETY: the FMU's own library.
    let lib2 = unsafe { fmi_sys::fmi2::Fmi2Binding::new(so3_path()) }.expect("the FMI 3 binary exports FMI 2 too");
    let cb = fmi_sys::fmi2::fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: ptr::null_mut(),
    };
    let guid = CString::new(spherebot_fmu::guid()).unwrap();
    // SAFETY: valid strings and callbacks for the call.
    let c2 = unsafe {
        lib2.fmi2Instantiate(
            c"two".as_ptr(),
            fmi_sys::fmi2::fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            ptr::null(),
            &cb,
            0,
            0,
        )
    };
    assert!(!c2.is_null());
    let (mut a, mut b, mut c, mut t) = (false, false, false, 0.0);
    // SAFETY: a live FMI 2 handle given to FMI 3 functions (only looked up); then freed once.
    unsafe {
        assert_eq!(lib().fmi3EnterInitializationMode(c2, false, 0.0, 0.0, false, 0.0), ERROR);
        assert_eq!(lib().fmi3DoStep(c2, 0.0, 0.01, false, &mut a, &mut b, &mut c, &mut t), ERROR);
        lib().fmi3FreeInstance(c2);
        // Still alive for FMI 2.
        assert_eq!(lib2.fmi2SetupExperiment(c2, 0, 0.0, 0.0, 0, 0.0), fmi_sys::fmi2::fmi2Status_fmi2OK);
        lib2.fmi2FreeInstance(c2);
    }
    let m = I3::cs("three");
    // SAFETY: an FMI 3 handle given to an FMI 2 function (only looked up).
    assert_eq!(unsafe { lib2.fmi2EnterInitializationMode(m.c) }, fmi_sys::fmi2::fmi2Status_fmi2Error);
    assert_eq!(m.enter_init(), OK, "the FMI 2 call changed nothing");
}

#[test]
fn a_handle_of_another_loaded_copy_is_refused() {
    // A second copy of the binary, loaded from another path: its own statics, its own handles.
    let copy = so3_path().with_file_name(format!("SphericalRobot-copy-{}.so", std::process::id()));
    std::fs::copy(so3_path(), &copy).expect("copy the binary");
    // SAFETY: the FMU's own library, under another name.
    let other = unsafe { Fmi3Binding::new(&copy) }.expect("load the copy");
    let a = I3::initialized("copy-a");
    let t = CString::new(token()).unwrap();
    let instantiate = || {
        // SAFETY: valid strings for the call; no logger.
        let c = unsafe {
            other.fmi3InstantiateCoSimulation(
                c"copy-b".as_ptr(),
                t.as_ptr(),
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
            )
        };
        assert!(!c.is_null());
        // SAFETY: the copy's live instance.
        assert_eq!(unsafe { other.fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0) }, OK);
        c
    };
    // As many instances in the copy as the counter part of a's handle, so that with per-copy
    // counters alone one of them would carry a's number; each in a state where a get is legal.
    let low = (a.c as usize) & ((1usize << (usize::BITS / 2)) - 1);
    assert!(low < 100_000, "a's handle counter {low}");
    let mine: Vec<fmi3Instance> = (0..low.max(1)).map(|_| instantiate()).collect();
    let vr_x = [vr("x")];
    let mut x = [f64::NAN];
    // SAFETY: a's live handle given to the other copy's function (only looked up); then each
    // of the copy's own instances used and freed once.
    unsafe {
        assert_eq!(other.fmi3GetFloat64(a.c, vr_x.as_ptr(), 1, x.as_mut_ptr(), 1), ERROR, "a's handle in the copy");
        assert_eq!(lib().fmi3GetFloat64(mine[0], vr_x.as_ptr(), 1, x.as_mut_ptr(), 1), ERROR, "the copy's in a's");
        assert_eq!(other.fmi3GetFloat64(mine[0], vr_x.as_ptr(), 1, x.as_mut_ptr(), 1), OK, "the copy's own");
        for c in mine {
            other.fmi3FreeInstance(c);
        }
    }
    assert_eq!(a.get(&vr_x).0, OK, "a is untouched");
    drop(other);
    let _ = std::fs::remove_file(copy);
}

#[test]
fn unsupported_capabilities_return_fmi3_error_with_a_message() {
    let m = I3::initialized("unsupported");
    let l = m.lib;
    let c = m.c;
    let vr0 = [vr("x")];
    let mut f = [0.0f64];
    let mut u = [0u64];
    let mut q = [0 as fmi3IntervalQualifier];
    let mut clk = [false];
    let mut n = 0usize;
    let mut dep = [0u32];
    let mut kinds = [0 as fmi3DependencyKind];
    let (mut b1, mut b2, mut b3, mut b4, mut b5) = (false, false, false, false, false);
    // SAFETY: live instance; every pointer is a valid local of the right size (never written
    // by an unsupported function).
    let calls: Vec<(&str, fmi3Status)> = unsafe {
        vec![
            ("fmi3GetClock", l.fmi3GetClock(c, vr0.as_ptr(), 1, clk.as_mut_ptr())),
            ("fmi3SetClock", l.fmi3SetClock(c, vr0.as_ptr(), 1, clk.as_ptr())),
            ("fmi3GetIntervalDecimal", l.fmi3GetIntervalDecimal(c, vr0.as_ptr(), 1, f.as_mut_ptr(), q.as_mut_ptr())),
            (
                "fmi3GetIntervalFraction",
                l.fmi3GetIntervalFraction(c, vr0.as_ptr(), 1, u.as_mut_ptr(), u.as_mut_ptr(), q.as_mut_ptr()),
            ),
            ("fmi3GetShiftDecimal", l.fmi3GetShiftDecimal(c, vr0.as_ptr(), 1, f.as_mut_ptr())),
            ("fmi3GetShiftFraction", l.fmi3GetShiftFraction(c, vr0.as_ptr(), 1, u.as_mut_ptr(), u.as_mut_ptr())),
            ("fmi3SetIntervalDecimal", l.fmi3SetIntervalDecimal(c, vr0.as_ptr(), 1, f.as_ptr())),
            ("fmi3SetIntervalFraction", l.fmi3SetIntervalFraction(c, vr0.as_ptr(), 1, u.as_ptr(), u.as_ptr())),
            ("fmi3SetShiftDecimal", l.fmi3SetShiftDecimal(c, vr0.as_ptr(), 1, f.as_ptr())),
            ("fmi3SetShiftFraction", l.fmi3SetShiftFraction(c, vr0.as_ptr(), 1, u.as_ptr(), u.as_ptr())),
            ("fmi3ActivateModelPartition", l.fmi3ActivateModelPartition(c, 0, 0.0)),
            ("fmi3EnterConfigurationMode", l.fmi3EnterConfigurationMode(c)),
            ("fmi3ExitConfigurationMode", l.fmi3ExitConfigurationMode(c)),
            ("fmi3EvaluateDiscreteStates", l.fmi3EvaluateDiscreteStates(c)),
            ("fmi3EnterStepMode", l.fmi3EnterStepMode(c)),
            (
                "fmi3GetOutputDerivatives",
                l.fmi3GetOutputDerivatives(c, vr0.as_ptr(), 1, [1i32].as_ptr(), f.as_mut_ptr(), 1),
            ),
            ("fmi3GetNumberOfVariableDependencies", l.fmi3GetNumberOfVariableDependencies(c, vr0[0], &mut n)),
            (
                "fmi3GetVariableDependencies",
                l.fmi3GetVariableDependencies(c, vr0[0], &mut n, dep.as_mut_ptr(), &mut n, kinds.as_mut_ptr(), 1),
            ),
            // Model Exchange functions on a Co-Simulation instance.
            ("fmi3EnterEventMode", l.fmi3EnterEventMode(c)),
            ("fmi3EnterContinuousTimeMode", l.fmi3EnterContinuousTimeMode(c)),
            ("fmi3SetTime", l.fmi3SetTime(c, 0.0)),
            ("fmi3CompletedIntegratorStep", l.fmi3CompletedIntegratorStep(c, false, &mut b1, &mut b2)),
            (
                "fmi3UpdateDiscreteStates",
                l.fmi3UpdateDiscreteStates(c, &mut b1, &mut b2, &mut b3, &mut b4, &mut b5, f.as_mut_ptr()),
            ),
            ("fmi3GetContinuousStates", l.fmi3GetContinuousStates(c, f.as_mut_ptr(), 1)),
            ("fmi3SetContinuousStates", l.fmi3SetContinuousStates(c, f.as_ptr(), 1)),
            ("fmi3GetContinuousStateDerivatives", l.fmi3GetContinuousStateDerivatives(c, f.as_mut_ptr(), 1)),
            ("fmi3GetNominalsOfContinuousStates", l.fmi3GetNominalsOfContinuousStates(c, f.as_mut_ptr(), 1)),
            ("fmi3GetEventIndicators", l.fmi3GetEventIndicators(c, f.as_mut_ptr(), 1)),
            ("fmi3GetNumberOfContinuousStates", l.fmi3GetNumberOfContinuousStates(c, &mut n)),
            ("fmi3GetNumberOfEventIndicators", l.fmi3GetNumberOfEventIndicators(c, &mut n)),
        ]
    };
    let msgs = m.messages();
    for (name, st) in &calls {
        assert_eq!(*st, ERROR, "{name} must return fmi3Error");
        assert!(
            msgs.iter().any(|t| t.starts_with(&format!("{name}: not supported ("))),
            "{name} logged no reason: {msgs:?}"
        );
    }
    // Errors are logged in logStatusError with status fmi3Error.
    assert!(records_of(m.env).iter().any(|(s, cat, _)| *s == ERROR && cat == "logStatusError"));
    // None of it disturbed the instance.
    assert_eq!(m.do_step(0.0, 0.01), OK);
    assert!((m.outputs().lean - LEAN).abs() < 1e-3);
}
