//! A Rust master drives every exported function of the packaged FMU
//! (`target/fmu/SphericalRobot.fmu`, built by `cargo xtask fmu` on demand).

#[path = "fmu_support.rs"]
mod support;

use spherebot_plant::{InitialConditions, Inputs, Params, Plant, Scenario, SolverSettings};
use support::*;

fn paper_plant(name: &str) -> Plant {
    Scenario::builtin(name).unwrap().plant().unwrap()
}

fn set_lean(m: &Fmu) {
    assert_eq!(m.set_real(&[vr("lean0")], &[std::f64::consts::FRAC_PI_4]), OK);
}

#[test]
fn exactly_the_44_functions_are_exported() {
    // Loading resolves every function of the table; a missing one is an error naming it.
    let lib = lib();
    let table = lib.functions();
    macro_rules! ok {
        ($($n:ident),*) => {
            $( let _ = table.$n; )*
            let mut listed = vec![$(stringify!($n)),*];
            let mut resolved = spherebot_master::FMI2_CS_FUNCTIONS.to_vec();
            listed.sort();
            resolved.sort();
            assert_eq!(listed, resolved, "the master resolves exactly the 34 FMI 2.0 CS functions");
        };
    }
    ok!(
        fmi2GetTypesPlatform,
        fmi2GetVersion,
        fmi2SetDebugLogging,
        fmi2Instantiate,
        fmi2FreeInstance,
        fmi2SetupExperiment,
        fmi2EnterInitializationMode,
        fmi2ExitInitializationMode,
        fmi2Terminate,
        fmi2Reset,
        fmi2GetReal,
        fmi2GetInteger,
        fmi2GetBoolean,
        fmi2GetString,
        fmi2SetReal,
        fmi2SetInteger,
        fmi2SetBoolean,
        fmi2SetString,
        fmi2GetFMUstate,
        fmi2SetFMUstate,
        fmi2FreeFMUstate,
        fmi2SerializedFMUstateSize,
        fmi2SerializeFMUstate,
        fmi2DeSerializeFMUstate,
        fmi2GetDirectionalDerivative,
        fmi2SetRealInputDerivatives,
        fmi2GetRealOutputDerivatives,
        fmi2DoStep,
        fmi2CancelStep,
        fmi2GetStatus,
        fmi2GetRealStatus,
        fmi2GetIntegerStatus,
        fmi2GetBooleanStatus,
        fmi2GetStringStatus
    );
    // And nothing else: the dynamic symbol table (`nm -D --defined-only`), when nm is installed.
    if let Ok(out) = std::process::Command::new("nm").args(["-D", "--defined-only"]).arg(so_path()).output() {
        let text = String::from_utf8_lossy(&out.stdout);
        let mut funcs: Vec<&str> = text
            .lines()
            .filter_map(|l| {
                let mut p = l.split_whitespace();
                let (_addr, kind, name) = (p.next()?, p.next()?, p.next()?);
                matches!(kind, "T" | "W" | "D" | "B" | "R").then_some(name)
            })
            .collect();
        funcs.sort();
        let mut want: Vec<&str> = spherebot_fmu::exported_symbols();
        want.sort();
        assert_eq!(
            funcs, want,
            "the .so must export exactly the 44 FMI 2.0 functions (common, CS, ME) and the 75 FMI 3.0 ones"
        );
    }
    assert_eq!(lib.types_platform(), "default");
    assert_eq!(lib.version(), "2.0");
}

/// Step the FMU and the library plant with the same (variable) steps; every output bit-identical.
fn lockstep(name: &str, steps: &[f64], n: usize, inputs: impl Fn(usize) -> Inputs) {
    let m = Fmu::initialized(&format!("lockstep-{name}"), set_lean);
    let mut p = paper_plant(name);
    let i0 = inputs(0);
    p.set_inputs(i0).unwrap();
    assert_eq!(m.set_real(&[vr("tau_drive"), vr("tau_steer")], &[i0.tau_drive, i0.tau_steer]), OK);
    assert_eq!(bits(&outputs(&m)), bits(&p.outputs()));
    let mut t = 0.0;
    for k in 0..n {
        let h = steps[k % steps.len()];
        let i = inputs(k);
        assert_eq!(m.set_real(&[vr("tau_drive"), vr("tau_steer")], &[i.tau_drive, i.tau_steer]), OK);
        let rep = p.step(h, i).unwrap();
        let st = m.do_step(t, h);
        assert_eq!(st, if rep.contact.is_some() { WARNING } else { OK }, "step {k}: {:?}", m.messages());
        t += h;
        assert_eq!(bits(&outputs(&m)), bits(&p.outputs()), "outputs differ after step {k} at t = {t}");
    }
    assert_eq!(m.real_status(StatusKind::LastSuccessfulTime), (OK, t));
    assert_eq!(m.terminate(), OK);
}

#[test]
fn paper_fig3_lockstep_bit_identical() {
    lockstep("paper-fig3", &[0.01], 300, |_| Inputs::new(1.0, 0.0));
}

#[test]
fn paper_fig4_variable_steps_and_changing_inputs_bit_identical() {
    lockstep("paper-fig4", &[0.01, 0.003, 0.037, 1e-4, 0.02], 200, |k| {
        Inputs::new(0.1 + 0.01 * (k % 7) as f64, 0.05 * ((k % 5) as f64 - 2.0))
    });
}

#[test]
fn solver_parameters_and_tolerance_override() {
    // rk4 with a 2 ms step, set through the Integer `integrator` and the Real `max_step`.
    let m = Fmu::initialized("rk4", |m| {
        set_lean(m);
        assert_eq!(m.set_integer(&[vr("integrator")], &[1]), OK);
        assert_eq!(m.set_real(&[vr("max_step")], &[2e-3]), OK);
    });
    let init = InitialConditions { lean0: std::f64::consts::FRAC_PI_4, ..Default::default() };
    let mut p = Plant::new(Params::default(), init, SolverSettings::rk4(2e-3)).unwrap();
    assert_eq!(m.get_integer(&[vr("integrator")]), (OK, vec![1]));
    for k in 0..50 {
        assert_eq!(m.set_real(&[vr("tau_drive")], &[1.0]), OK);
        p.step(0.01, Inputs::new(1.0, 0.0)).unwrap();
        assert!(m.do_step(k as f64 * 0.01, 0.01) <= WARNING);
        assert_eq!(bits(&outputs(&m)), bits(&p.outputs()));
    }
    // A tolerance given to fmi2SetupExperiment replaces the default rtol.
    let m = Fmu::new("tolerance");
    assert_eq!(m.setup(Some(1e-7), None), OK);
    set_lean(&m);
    assert_eq!(m.enter_init(), OK);
    assert_eq!(m.exit_init(), OK);
    assert_eq!(m.get_real(&[vr("rtol")]), (OK, vec![1e-7]));
    let mut p = Plant::new(Params::default(), init, SolverSettings { rtol: 1e-7, ..Default::default() }).unwrap();
    for k in 0..20 {
        assert_eq!(m.set_real(&[vr("tau_drive")], &[1.0]), OK);
        p.step(0.05, Inputs::new(1.0, 0.0)).unwrap();
        assert!(m.do_step(k as f64 * 0.05, 0.05) <= WARNING);
        assert_eq!(bits(&outputs(&m)), bits(&p.outputs()));
    }
    // ... unless rtol was set explicitly.
    let m = Fmu::new("tolerance-explicit");
    assert_eq!(m.set_real(&[vr("rtol")], &[1e-9]), OK);
    assert_eq!(m.setup(Some(1e-7), None), OK);
    assert_eq!(m.enter_init(), OK);
    assert_eq!(m.get_real(&[vr("rtol")]), (OK, vec![1e-9]));
}

#[test]
fn get_set_serialize_deserialize_rollback() {
    let m = Fmu::initialized("rollback", set_lean);
    let dv = [vr("tau_drive")];
    let mut t = 0.0;
    for _ in 0..50 {
        assert_eq!(m.set_real(&dv, &[1.0]), OK);
        assert!(m.do_step(t, 0.02) <= WARNING);
        t += 0.02;
    }
    let (st, s) = m.get_state();
    assert_eq!(st, OK);
    let mut s = s.expect("a non-null state");
    let (st, bytes) = m.serialize(&s);
    assert_eq!(st, OK);
    // The reference continuation, with changing torques.
    let cont = |m: &Fmu, t0: f64| -> Vec<Vec<u64>> {
        let mut t = t0;
        (0..30)
            .map(|k| {
                assert_eq!(m.set_real(&dv, &[0.5 + 0.1 * k as f64]), OK);
                assert!(m.do_step(t, 0.013) <= WARNING, "{:?}", m.messages());
                t += 0.013;
                bits(&outputs(m))
            })
            .collect()
    };
    let a = cont(&m, t);
    // Restore and step again: bit-identical.
    assert_eq!(m.set_state(&s), OK);
    assert_eq!(m.real_status(StatusKind::LastSuccessfulTime), (OK, t));
    assert_eq!(cont(&m, t), a);
    // GetFMUstate with *state non-null overwrites in place.
    let before = s.as_raw();
    assert_eq!(m.update_state(&mut s), OK);
    assert_eq!(s.as_raw(), before);
    // Deserialize into a new state of another instance and continue there.
    let m2 = Fmu::new("rollback-2");
    let (st, s2) = m2.deserialize(&bytes);
    assert_eq!(st, OK);
    let mut s2 = s2.expect("a non-null state");
    assert_eq!(m2.set_state(&s2), OK);
    assert_eq!(cont(&m2, t), a);
    // Deserialize in place over an existing state.
    let before = s2.as_raw();
    assert_eq!(m2.deserialize_into(&bytes, &mut s2), OK);
    assert_eq!(s2.as_raw(), before);
    // Foreign and truncated buffers are refused.
    assert_eq!(m2.deserialize_into(&bytes[..bytes.len() - 1], &mut s2), ERROR);
    let mut foreign = bytes.clone();
    foreign[0] ^= 0xff;
    assert_eq!(m2.deserialize_into(&foreign, &mut s2), ERROR);
    let mut version = bytes.clone();
    version[4] = 99;
    assert_eq!(m2.deserialize_into(&version, &mut s2), ERROR);
    assert_eq!(m2.deserialize_into(&[], &mut s2), ERROR);
    assert!(m2.messages().iter().any(|t| t.contains("version 99")), "{:?}", m2.messages());
    // The same refusals into a new state: an error and no state.
    assert_eq!(m2.deserialize(&bytes[..bytes.len() - 1]).0, ERROR);
    assert!(m2.deserialize(&[]).1.is_none());
    // The refused buffers left the state intact.
    assert_eq!(m2.set_state(&s2), OK);
    assert_eq!(cont(&m2, t), a);
    // The master refuses a state of another instance before the FMU sees it.
    assert!(matches!(m.inst.set_state(&s2), Err(spherebot_master::Error::ForeignState)));
    // A state saved before initialization restores the instantiated state machine.
    let m3 = Fmu::new("rollback-3");
    let (st, s3) = m3.get_state();
    assert_eq!(st, OK);
    let s3 = s3.expect("a non-null state");
    assert_eq!(m3.setup(None, None), OK);
    assert_eq!(m3.enter_init(), OK);
    assert_eq!(m3.exit_init(), OK);
    assert_eq!(m3.set_state(&s3), OK);
    assert_eq!(m3.do_step(0.0, 0.01), ERROR, "instantiated again: no doStep");
    assert_eq!(m3.enter_init(), OK);
    // FreeFMUstate nulls the pointer; a null state is a no-op.
    let mut p = s.into_raw();
    assert_eq!(m.free_state_raw(&mut p), OK);
    assert!(p.is_null());
    assert_eq!(m.free_state_raw(&mut p), OK);
    assert_eq!(m2.free_state(s2), OK);
    assert_eq!(m3.free_state(s3), OK);
}

#[test]
fn two_instances_are_independent() {
    let a = Fmu::initialized("twin-a", set_lean);
    let b = Fmu::initialized("twin-b", |m| {
        set_lean(m);
        assert_eq!(m.set_real(&[vr("m_pendulum"), vr("R")], &[7.0, 0.35]), OK);
    });
    let mut pa = paper_plant("paper-fig3");
    let params = Params { m_pendulum: 7.0, R: 0.35, ..Default::default() };
    let init = InitialConditions { lean0: std::f64::consts::FRAC_PI_4, ..Default::default() };
    let mut pb = Plant::new(params, init, SolverSettings::default()).unwrap();
    let mut t = 0.0;
    for k in 0..100 {
        let (ia, ib) = (Inputs::new(1.0, 0.0), Inputs::new(-0.5, 0.1 * (k % 3) as f64));
        assert_eq!(a.set_real(&[vr("tau_drive"), vr("tau_steer")], &[ia.tau_drive, ia.tau_steer]), OK);
        assert_eq!(b.set_real(&[vr("tau_drive"), vr("tau_steer")], &[ib.tau_drive, ib.tau_steer]), OK);
        pa.step(0.01, ia).unwrap();
        pb.step(0.01, ib).unwrap();
        assert!(b.do_step(t, 0.01) <= WARNING);
        assert!(a.do_step(t, 0.01) <= WARNING);
        t += 0.01;
        assert_eq!(bits(&outputs(&a)), bits(&pa.outputs()));
        assert_eq!(bits(&outputs(&b)), bits(&pb.outputs()));
    }
}

#[test]
fn free_and_reinstantiate_and_reset() {
    for round in 0..3 {
        let m = Fmu::initialized(&format!("again-{round}"), set_lean);
        assert_eq!(m.set_real(&[vr("tau_drive")], &[1.0]), OK);
        assert!(m.do_step(0.0, 0.1) <= WARNING);
        let first = bits(&outputs(&m));
        // Reset: back to the start values, then the same run again.
        assert_eq!(m.reset(), OK);
        assert_eq!(m.get_real(&[vr("lean0")]).0, ERROR, "no get in instantiated");
        assert_eq!(m.setup(None, None), OK);
        set_lean(&m);
        assert_eq!(m.enter_init(), OK);
        assert_eq!(m.exit_init(), OK);
        assert_eq!(m.set_real(&[vr("tau_drive")], &[1.0]), OK);
        assert!(m.do_step(0.0, 0.1) <= WARNING);
        assert_eq!(bits(&outputs(&m)), first);
    }
}

#[test]
fn illegal_call_sequences_are_errors_with_a_message() {
    let m = Fmu::new("illegal");
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    assert_eq!(m.exit_init(), ERROR);
    assert_eq!(m.terminate(), ERROR);
    assert_eq!(m.get_real(&[vr("x")]).0, ERROR, "no get in instantiated");
    assert!(m.messages().iter().any(|t| t.contains("illegal call sequence")), "{:?}", m.messages());
    // Lenient: inputs may be set in the instantiated state.
    assert_eq!(m.set_real(&[vr("tau_drive")], &[1.0]), OK);
    assert_eq!(m.setup(None, Some(1.0)), OK);
    set_lean(&m);
    assert_eq!(m.enter_init(), OK);
    assert_eq!(m.setup(None, None), ERROR, "setupExperiment only in instantiated");
    assert_eq!(m.enter_init(), ERROR);
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    assert_eq!(m.get_real(&[vr("tau_drive")]), (OK, vec![1.0]));
    assert_eq!(m.exit_init(), OK);
    // Fixed parameters cannot change after initialization; outputs never.
    assert_eq!(m.set_real(&[vr("R")], &[0.4]), ERROR);
    assert_eq!(m.set_real(&[vr("x")], &[1.0]), ERROR);
    assert_eq!(m.set_integer(&[vr("integrator")], &[1]), ERROR);
    assert_eq!(m.get_real(&[vr("R")]), (OK, vec![0.3]));
    // The communication point must match; steps must be > 0; the stop time holds.
    assert_eq!(m.do_step(0.5, 0.01), ERROR);
    assert_eq!(m.do_step(0.0, 0.0), ERROR);
    assert_eq!(m.do_step(0.0, -0.1), ERROR);
    assert_eq!(m.do_step(0.0, f64::NAN), ERROR);
    assert_eq!(m.do_step(0.0, 1.5), ERROR, "past the stop time");
    assert!(m.messages().iter().any(|t| t.contains("stop time")));
    // t = 0 with a tiny step works (tolerance scaled by max(|t|, h)), and rounding drift is accepted.
    assert!(m.do_step(0.0, 1e-6) <= WARNING);
    assert!(m.do_step(1e-6 * (1.0 + 1e-12), 0.1) <= WARNING);
    let mut t = 0.1 + 1e-6;
    for _ in 0..8 {
        assert!(m.do_step(t, 0.1) <= WARNING, "{:?}", m.messages());
        t += 0.1;
    }
    // Stepping to the stop time up to rounding is fine, beyond is not.
    assert!(t < 1.0 && 1.0 - t < 0.1);
    assert!(m.do_step(t, 1.0 - t + 1e-13) <= WARNING);
    assert_eq!(m.do_step(1.0, 0.01), ERROR);
    // Unsupported capabilities.
    // SAFETY: live component; the FMU reads no array for unsupported functions.
    unsafe {
        assert_eq!(f!(m.lib, fmi2CancelStep)(m.c), ERROR);
        let (vr0, o, v) = ([vr("x")], [1], [0.0]);
        assert_eq!(f!(m.lib, fmi2SetRealInputDerivatives)(m.c, vr0.as_ptr(), 1, o.as_ptr(), v.as_ptr()), ERROR);
        let mut out = [0.0];
        assert_eq!(f!(m.lib, fmi2GetRealOutputDerivatives)(m.c, vr0.as_ptr(), 1, o.as_ptr(), out.as_mut_ptr()), ERROR);
        // `x` is an output, not a known (states and inputs are): refused with a message.
        assert_eq!(
            f!(m.lib, fmi2GetDirectionalDerivative)(
                m.c,
                vr0.as_ptr(),
                1,
                vr0.as_ptr(),
                1,
                v.as_ptr(),
                out.as_mut_ptr()
            ),
            ERROR
        );
        let mut st = 0;
        assert_eq!(f!(m.lib, fmi2GetStatus)(m.c, fmi2StatusKind_fmi2DoStepStatus, &mut st), OK);
        assert_eq!(f!(m.lib, fmi2GetStatus)(m.c, fmi2StatusKind_fmi2PendingStatus, &mut st), DISCARD);
        let mut i = 0;
        assert_eq!(f!(m.lib, fmi2GetIntegerStatus)(m.c, fmi2StatusKind_fmi2DoStepStatus, &mut i), DISCARD);
        let mut s: fmi2String = std::ptr::null();
        assert_eq!(f!(m.lib, fmi2GetStringStatus)(m.c, fmi2StatusKind_fmi2PendingStatus, &mut s), DISCARD);
    }
    assert!(m.messages().iter().any(|t| t.contains("not supported")));
    assert_eq!(m.bool_status(StatusKind::Terminated), (OK, false));
    assert_eq!(m.terminate(), OK);
    assert_eq!(m.do_step(1.0, 0.01), ERROR);
    assert_eq!(m.get_real(&[vr("x")]).0, OK, "final values may be read");
    assert_eq!(m.reset(), OK);
    assert_eq!(m.setup(None, None), OK);
}

#[test]
fn bad_value_references_null_pointers_and_non_finite_values() {
    let m = Fmu::initialized("bad-args", set_lean);
    assert_eq!(m.get_real(&[9999]).0, ERROR);
    assert_eq!(m.set_real(&[9999], &[1.0]), ERROR);
    assert_eq!(m.get_integer(&[9999]).0, ERROR);
    assert_eq!(m.get_integer(&[vr("x")]).0, ERROR, "a Real is not an Integer");
    assert_eq!(m.get_real(&[vr("integrator")]).0, ERROR, "an Integer is not a Real");
    assert!(m.messages().iter().any(|t| t.contains("unknown value reference 9999")), "{:?}", m.messages());
    // Non-finite values are not applied; nothing of a failing call is applied.
    assert_eq!(m.set_real(&[vr("tau_drive")], &[0.25]), OK);
    assert_eq!(m.set_real(&[vr("tau_drive")], &[f64::NAN]), ERROR);
    assert_eq!(m.set_real(&[vr("tau_steer"), vr("tau_drive")], &[0.5, f64::INFINITY]), ERROR);
    assert_eq!(m.get_real(&[vr("tau_drive"), vr("tau_steer")]), (OK, vec![0.25, 0.0]));
    assert!(m.messages().iter().any(|t| t.contains("not finite")));
    // Null pointers.
    // SAFETY: live component; the FMU must check the pointers before use.
    unsafe {
        let v = [vr("x")];
        let mut out = [0.0];
        assert_eq!(f!(m.lib, fmi2GetReal)(m.c, std::ptr::null(), 1, out.as_mut_ptr()), ERROR);
        assert_eq!(f!(m.lib, fmi2GetReal)(m.c, v.as_ptr(), 1, std::ptr::null_mut()), ERROR);
        assert_eq!(f!(m.lib, fmi2SetReal)(m.c, v.as_ptr(), 1, std::ptr::null()), ERROR);
        assert_eq!(
            f!(m.lib, fmi2GetReal)(m.c, std::ptr::null(), 0, std::ptr::null_mut()),
            OK,
            "nvr == 0 with null arrays"
        );
        assert_eq!(f!(m.lib, fmi2SetReal)(m.c, std::ptr::null(), 0, std::ptr::null()), OK);
        assert_eq!(f!(m.lib, fmi2GetBoolean)(m.c, std::ptr::null(), 0, std::ptr::null_mut()), OK);
        assert_eq!(f!(m.lib, fmi2GetString)(m.c, v.as_ptr(), 1, [std::ptr::null(); 1].as_mut_ptr()), ERROR);
        assert_eq!(
            f!(m.lib, fmi2GetRealStatus)(m.c, fmi2StatusKind_fmi2LastSuccessfulTime, std::ptr::null_mut()),
            ERROR
        );
        assert_eq!(f!(m.lib, fmi2GetFMUstate)(m.c, std::ptr::null_mut()), ERROR);
        assert_eq!(f!(m.lib, fmi2SetFMUstate)(m.c, std::ptr::null_mut()), ERROR);
        assert_eq!(f!(m.lib, fmi2FreeFMUstate)(m.c, std::ptr::null_mut()), ERROR);
        assert_eq!(f!(m.lib, fmi2SetDebugLogging)(m.c, 1, 2, std::ptr::null()), ERROR);
        // A null component.
        assert_eq!(f!(m.lib, fmi2DoStep)(std::ptr::null_mut(), 0.0, 0.01, 0), ERROR);
        assert_eq!(f!(m.lib, fmi2GetReal)(std::ptr::null_mut(), v.as_ptr(), 1, out.as_mut_ptr()), ERROR);
        f!(m.lib, fmi2FreeInstance)(std::ptr::null_mut());
    }
    // The instance is still usable after all of that.
    assert!(m.do_step(0.0, 0.01) <= WARNING);
}

#[test]
fn invalid_parameters_are_refused_at_initialization() {
    let m = Fmu::new("bad-params");
    assert_eq!(m.setup(None, None), OK);
    assert_eq!(m.set_real(&[vr("l")], &[0.5]), OK);
    assert_eq!(m.enter_init(), ERROR);
    assert!(m.messages().iter().any(|t| t.contains("`l`")), "{:?}", m.messages());
    assert_eq!(m.set_real(&[vr("l")], &[0.15]), OK);
    assert_eq!(m.set_integer(&[vr("integrator")], &[7]), ERROR);
    assert_eq!(m.enter_init(), OK);
}

#[test]
fn instantiate_checks_guid_type_and_name() {
    // fmi2Instantiate returns NULL: the master's error carries what the FMU logged in the call.
    let e = Fmu::try_new("wrong-guid", "{00000000-0000-0000-0000-000000000000}", Interface::CoSimulation, false)
        .err()
        .expect("NULL for a wrong GUID");
    assert!(matches!(e, spherebot_master::Error::Instantiate { .. }));
    assert!(error_messages(&e).iter().any(|t| t.contains("GUID mismatch")), "{e}");
    // Model Exchange is an interface of this FMU too (driven in fmu_me.rs).
    assert!(Fmu::try_new("model-exchange", &spherebot_fmu::guid(), Interface::ModelExchange, false).is_ok());
    assert!(Fmu::try_new("", &spherebot_fmu::guid(), Interface::CoSimulation, false).is_err());
}

#[test]
fn logging_honours_logging_on_and_set_debug_logging() {
    let m = Fmu::try_new("trace", &spherebot_fmu::guid(), Interface::CoSimulation, true).unwrap();
    assert_eq!(m.setup(None, None), OK);
    assert!(m.messages().iter().any(|t| t == "fmi2SetupExperiment"), "{:?}", m.messages());
    // Everything off: the trace stops, errors still reach the logger.
    // SAFETY: live component; no categories array with n = 0.
    assert_eq!(unsafe { f!(m.lib, fmi2SetDebugLogging)(m.c, 0, 0, std::ptr::null()) }, OK);
    let n = m.messages().len();
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    assert_eq!(m.messages().len(), n + 1);
    // Only errors back on.
    let cats = [c"logStatusError".as_ptr()];
    // SAFETY: live component; one valid category string.
    assert_eq!(unsafe { f!(m.lib, fmi2SetDebugLogging)(m.c, 1, 1, cats.as_ptr()) }, OK);
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    let msgs = m.messages();
    assert_eq!(msgs.len(), n + 2, "{msgs:?}");
    assert!(msgs.last().unwrap().contains("illegal call sequence"));
    let bad = [c"noSuchCategory".as_ptr()];
    // SAFETY: as above.
    assert_eq!(unsafe { f!(m.lib, fmi2SetDebugLogging)(m.c, 1, 1, bad.as_ptr()) }, ERROR);
}

/// Issue 8: the lean crossing pi/2 was discarded as the lean singularity and
/// terminated the FMU; with the singularity-free state the axle passes through
/// vertical and every step succeeds.
#[test]
fn lean_through_the_pole_steps_on() {
    // Started close to the vertical axle with a fast lean rate, the lean crosses pi/2.
    let m = Fmu::initialized("through-the-pole", |m| {
        assert_eq!(m.set_real(&[vr("lean0"), vr("lean_rate0")], &[1.5, 20.0]), OK);
    });
    let mut t = 0.0;
    for _ in 0..100 {
        let st = m.do_step(t, 0.01);
        assert!(st == OK || st == WARNING, "t = {t}: {st:?} {:?}", m.messages());
        t += 0.01;
    }
    assert_eq!(m.bool_status(StatusKind::Terminated), (OK, false));
    let (st, v) = m.get_real(&[vr("lean"), vr("q_w"), vr("imu_az")]);
    assert_eq!(st, OK);
    assert!(v.iter().all(|x| x.is_finite()), "{v:?}");
    assert_eq!(m.terminate(), OK);
}

#[test]
fn integrator_failure_discards_without_terminating() {
    // rk4 with a 1 ns step: a 0.1 s step needs 1e8 sub-steps, over the default limit of 500 000.
    let m = Fmu::initialized("too-many-steps", |m| {
        set_lean(m);
        assert_eq!(m.set_integer(&[vr("integrator")], &[1]), OK);
        assert_eq!(m.set_real(&[vr("max_step")], &[1e-9]), OK);
    });
    assert_eq!(m.set_real(&[vr("tau_drive")], &[1.0]), OK);
    let (st, s) = m.get_state();
    assert_eq!(st, OK);
    let s = s.expect("a non-null state");
    let before = bits(&outputs(&m));
    assert_eq!(m.do_step(0.0, 0.1), DISCARD);
    assert!(m.messages().iter().any(|t| t.contains("internal steps")), "{:?}", m.messages());
    assert_eq!(m.bool_status(StatusKind::Terminated), (OK, false));
    assert_eq!(m.real_status(StatusKind::LastSuccessfulTime), (OK, 0.0));
    assert_eq!(bits(&outputs(&m)), before, "the state stays at the last successful time");
    // Roll back and carry on with a step the integrator can do.
    assert_eq!(m.set_state(&s), OK);
    assert!(m.do_step(0.0, 1e-5) <= WARNING, "{:?}", m.messages());
    assert_eq!(m.real_status(StatusKind::LastSuccessfulTime), (OK, 1e-5));
    assert_eq!(m.free_state(s), OK);
}
