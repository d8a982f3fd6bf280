//! The project's master drives every Model Exchange entry point of both archives (FMI 2.0 in
//! `SphericalRobot.fmu`, FMI 3.0 in `SphericalRobot-fmi3.fmu`): the protocol, call-sequence
//! errors, bad value references and lengths, NaN, null pointers (raw calls), event iteration,
//! state rollback, two instances, directional (and adjoint) derivatives, and `spherebot cosim
//! --interface me` against the library on paper-fig3.

#[path = "master_support.rs"]
mod support;

use std::ptr;

use spherebot_master::fmi2::Instance;
use spherebot_master::fmi3::Instance3;
use spherebot_master::me::{MeDriver, MeInstance};
use spherebot_master::{Error, Interface3, Status};
use spherebot_plant::chartfree::model::{from_initial, IQ};
use spherebot_plant::chartfree::{Dopri5, QuatModel, N_QSTATES};
use spherebot_plant::{Inputs, Scenario};
use support::*;

fn fig3() -> Scenario {
    Scenario::builtin("paper-fig3").unwrap()
}

fn n_states() -> usize {
    let n = fmu2().description().continuous_states.len();
    assert_eq!(n, N_QSTATES, "the continuous states are the plant's 13 singularity-free states");
    n
}

/// An FMI 2 ME instance of paper-fig3 (lean0 given), after ExitInitializationMode (Event Mode).
fn me2(name: &str, lean0: f64) -> Instance {
    let m = fmu2().instantiate_model_exchange(name).unwrap();
    m.setup_experiment(None, 0.0, None).unwrap();
    m.set_real_by_name(&["lean0"], &[lean0]).unwrap();
    m.enter_initialization_mode().unwrap();
    m.set_real_by_name(&["tau_drive", "tau_steer"], &[1.0, 0.0]).unwrap();
    m.exit_initialization_mode().unwrap();
    m
}

/// An FMI 3 ME instance of paper-fig3 (lean0 given), after ExitInitializationMode (Event Mode).
fn me3(name: &str, lean0: f64) -> Instance3 {
    let m = fmu3().instantiate3(&fmu3().config3(name, Interface3::ModelExchange)).unwrap();
    m.set_float64_by_name(&["lean0"], &[lean0]).unwrap();
    m.enter_initialization_mode(None, 0.0, None).unwrap();
    m.set_float64_by_name(&["tau_drive", "tau_steer"], &[1.0, 0.0]).unwrap();
    m.exit_initialization_mode().unwrap();
    m
}

fn settings() -> Dopri5 {
    Dopri5 { rtol: 1e-10, atol: 1e-10, h_max: 0.05, ..Dopri5::default() }
}

fn lean0() -> f64 {
    fig3().initial.lean0
}

fn fmi_error<T: std::fmt::Debug>(r: Result<T, Error>, function: &str) -> Error {
    let e = r.expect_err("the FMU must refuse");
    assert_eq!(e.status(), Some(Status::Error), "{e}");
    assert!(e.to_string().contains(function), "{e}");
    e
}

/// Event Mode → event iteration → Continuous-Time Mode.
fn to_continuous_time(m: &impl MeInstance) {
    let mut k = 0;
    while m.me_update_discrete().unwrap().again {
        k += 1;
        assert!(k < 10, "the event iteration converges");
    }
    m.me_enter_continuous_time_mode().unwrap();
}

/// The protocol, the states (the library's from_initial), the nominals, and derivatives equal
/// to the library's own `QuatModel::derivative` at the same point.
fn protocol_and_library_derivatives(m: &impl MeInstance, nominals: &[f64]) {
    let n = n_states();
    to_continuous_time(m);
    let mut x = vec![0.0; n];
    m.me_states(&mut x).unwrap();
    let mut ic = fig3().initial;
    ic.lean0 = lean0();
    let y0 = from_initial(&ic);
    assert_eq!(x, y0.to_vec(), "the states at t = 0 are the library's initial state");
    assert!(nominals.iter().all(|v| v.is_finite() && *v > 0.0), "{nominals:?}");
    // A point off the trajectory (the quaternion, y[IQ..IQ + 4], kept a unit one): the
    // library's derivative there, bit for bit.
    let mut y = y0;
    y[IQ + 5] += 0.3;
    y[N_QSTATES - 1] -= 0.2;
    m.me_set_time(0.25).unwrap();
    m.me_set_states(&y).unwrap();
    let mut dx = vec![0.0; n];
    m.me_derivatives(&mut dx).unwrap();
    let model = QuatModel::new(fig3().params);
    let lib = model.derivative(&y, Inputs::new(1.0, 0.0)).unwrap();
    assert_eq!(dx, lib.to_vec(), "the FMU's derivatives are the library's");
    let mut z = [];
    m.me_event_indicators(&mut z).unwrap();
    let (enter, terminate) = m.me_completed_step().unwrap();
    assert!(!enter && !terminate, "a unit quaternion asks for no event");
}

#[test]
fn fmi2_me_protocol_states_nominals_and_derivatives() {
    let m = me2("protocol2", lean0());
    let mut nom = vec![0.0; n_states()];
    m.get_nominals_of_continuous_states(&mut nom).unwrap();
    protocol_and_library_derivatives(&m, &nom);
    m.terminate().unwrap();
}

#[test]
fn fmi3_me_protocol_states_nominals_and_derivatives() {
    let m = me3("protocol3", lean0());
    assert_eq!(m.number_of_continuous_states().unwrap(), N_QSTATES);
    assert_eq!(m.number_of_event_indicators().unwrap(), 0);
    let mut nom = vec![0.0; n_states()];
    m.get_nominals_of_continuous_states(&mut nom).unwrap();
    protocol_and_library_derivatives(&m, &nom);
    m.terminate().unwrap();
}

/// Quaternion drift → CompletedIntegratorStep asks for Event Mode → NewDiscreteStates
/// renormalises and says so → the states read back have |q| = 1 and the rest unchanged.
fn event_iteration_renormalises(m: &impl MeInstance) {
    let n = n_states();
    to_continuous_time(m);
    let mut x = vec![0.0; n];
    m.me_states(&mut x).unwrap();
    let mut drifted = x.clone();
    for v in &mut drifted[IQ..IQ + 4] {
        *v *= 1.1;
    }
    m.me_set_time(0.01).unwrap();
    m.me_set_states(&drifted).unwrap();
    let (enter, terminate) = m.me_completed_step().unwrap();
    assert!(enter && !terminate, "a drifted norm asks for a step event");
    m.me_enter_event_mode().unwrap();
    let u = m.me_update_discrete().unwrap();
    assert!(u.states_changed, "{u:?}");
    assert!(!u.terminate);
    let mut k = 0;
    let mut u = u;
    while u.again {
        u = m.me_update_discrete().unwrap();
        k += 1;
        assert!(k < 10);
    }
    m.me_enter_continuous_time_mode().unwrap();
    let mut back = vec![0.0; n];
    m.me_states(&mut back).unwrap();
    let norm: f64 = back[IQ..IQ + 4].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-15, "|q| = {norm}");
    for i in (0..n).filter(|i| !(IQ..IQ + 4).contains(i)) {
        assert_eq!(back[i], drifted[i], "state {i} is not touched");
    }
    for i in IQ..IQ + 4 {
        assert!((back[i] - x[i]).abs() < 1e-15, "the direction of q is kept");
    }
}

#[test]
fn fmi2_event_iteration_renormalises_a_drifted_quaternion() {
    event_iteration_renormalises(&me2("events2", lean0()));
}

#[test]
fn fmi3_event_iteration_renormalises_a_drifted_quaternion() {
    event_iteration_renormalises(&me3("events3", lean0()));
}

/// Calls out of sequence are refused with fmiError and a message; each on a fresh instance
/// (an error ends the instance's usefulness).
#[test]
fn fmi2_call_sequence_errors() {
    let n = n_states();
    // Event Mode (after ExitInitializationMode): no states set, no completed step.
    fmi_error(me2("seq-a", lean0()).set_continuous_states(&vec![0.0; n]), "fmi2SetContinuousStates");
    fmi_error(me2("seq-b", lean0()).completed_integrator_step(true), "fmi2CompletedIntegratorStep");
    // Continuous-Time Mode: no event iteration, no second EnterContinuousTimeMode, no DoStep.
    let ct = || {
        let m = me2("seq-ct", lean0());
        to_continuous_time(&m);
        m
    };
    fmi_error(ct().new_discrete_states(), "fmi2NewDiscreteStates");
    fmi_error(ct().enter_continuous_time_mode(), "fmi2EnterContinuousTimeMode");
    fmi_error(ct().do_step(0.0, 0.01, true), "fmi2DoStep");
    // Instantiated: no ME call before initialization.
    let fresh = fmu2().instantiate_model_exchange("seq-fresh").unwrap();
    fmi_error(fresh.enter_continuous_time_mode(), "fmi2EnterContinuousTimeMode");
    // A Co-Simulation instance refuses the ME functions.
    let cs = fmu2().instantiate_co_simulation("seq-cs").unwrap();
    cs.setup_experiment(None, 0.0, None).unwrap();
    cs.enter_initialization_mode().unwrap();
    cs.exit_initialization_mode().unwrap();
    fmi_error(cs.set_time(0.5), "fmi2SetTime");
}

#[test]
fn fmi3_call_sequence_errors() {
    let n = n_states();
    fmi_error(me3("seq3-a", lean0()).set_continuous_states(&vec![0.0; n]), "fmi3SetContinuousStates");
    fmi_error(me3("seq3-b", lean0()).completed_integrator_step(true), "fmi3CompletedIntegratorStep");
    let ct = || {
        let m = me3("seq3-ct", lean0());
        to_continuous_time(&m);
        m
    };
    fmi_error(ct().update_discrete_states(), "fmi3UpdateDiscreteStates");
    fmi_error(ct().enter_continuous_time_mode(), "fmi3EnterContinuousTimeMode");
    fmi_error(ct().do_step(0.0, 0.01, true), "fmi3DoStep");
    let fresh = fmu3().instantiate3(&fmu3().config3("seq3-fresh", Interface3::ModelExchange)).unwrap();
    fmi_error(fresh.enter_continuous_time_mode(), "fmi3EnterContinuousTimeMode");
    let cs = fmu3().instantiate3(&fmu3().config3("seq3-cs", Interface3::CoSimulation)).unwrap();
    cs.enter_initialization_mode(None, 0.0, None).unwrap();
    cs.exit_initialization_mode().unwrap();
    fmi_error(cs.set_time(0.5), "fmi3SetTime");
}

/// Wrong lengths, NaN states and unknown value references are refused with a message naming
/// what is wrong.
fn bad_values(m: &impl MeInstance, unknown_vr: impl Fn(u32) -> Result<Status, Error>) {
    let n = n_states();
    to_continuous_time(m);
    let mut x = vec![0.0; n];
    m.me_states(&mut x).unwrap();
    let e = m.me_set_states(&x[..n - 1]).expect_err("12 states");
    assert!(e.to_string().contains("13") || e.messages().iter().any(|m| m.text.contains("13")), "{e}");
    let mut nan = x.clone();
    nan[4] = f64::NAN;
    let e = m.me_set_states(&nan).expect_err("NaN");
    assert!(e.messages().iter().any(|m| m.text.to_lowercase().contains("nan") || m.text.contains("finite")), "{e}");
    let e = unknown_vr(987_654).expect_err("an unknown value reference");
    assert!(e.messages().iter().any(|m| m.text.contains("987654")), "{e}");
}

#[test]
fn fmi2_bad_lengths_nan_and_value_references() {
    let m = me2("bad2", lean0());
    let d = fmu2().description().continuous_states[0].derivative;
    bad_values(&m, |vr| m.get_directional_derivative(&[d], &[vr], &[1.0], &mut [0.0]));
    let m = me2("bad2-b", lean0());
    to_continuous_time(&m);
    fmi_error(m.get_derivatives(&mut vec![0.0; n_states() + 1]), "fmi2GetDerivatives");
}

#[test]
fn fmi3_bad_lengths_nan_and_value_references() {
    let m = me3("bad3", lean0());
    let d = fmu3().description().continuous_states[0].derivative;
    bad_values(&m, |vr| m.get_directional_derivative(&[d], &[vr], &[1.0], &mut [0.0]));
    let m = me3("bad3-b", lean0());
    to_continuous_time(&m);
    fmi_error(m.get_continuous_state_derivatives(&mut vec![0.0; n_states() + 1]), "fmi3GetContinuousStateDerivatives");
}

#[test]
fn fmi2_null_pointers_are_refused() {
    let n = n_states();
    let m = me2("null2", lean0());
    let (me, c) = m.raw_model_exchange().unwrap();
    // SAFETY: hostile but memory-safe calls: null pointers a conforming FMU must check, on a
    // live component of this test; no pointer the FMU could write through is invalid.
    unsafe {
        assert_eq!((me.fmi2NewDiscreteStates)(c, ptr::null_mut()), 3, "null event info");
    }
    let m = me2("null2-b", lean0());
    to_continuous_time(&m);
    let (me, c) = m.raw_model_exchange().unwrap();
    let (cs, _) = m.raw();
    let d = fmu2().description().continuous_states[0];
    // SAFETY: as above.
    unsafe {
        assert_eq!((me.fmi2SetContinuousStates)(c, ptr::null(), n), 3, "null states");
        assert_eq!((me.fmi2GetDerivatives)(c, ptr::null_mut(), n), 3, "null derivatives");
        assert_eq!((me.fmi2GetContinuousStates)(c, ptr::null_mut(), n), 3);
        assert_eq!((me.fmi2GetNominalsOfContinuousStates)(c, ptr::null_mut(), n), 3);
        assert_eq!((me.fmi2CompletedIntegratorStep)(c, 1, ptr::null_mut(), ptr::null_mut()), 3);
        let one = 1.0;
        assert_eq!(
            (cs.fmi2GetDirectionalDerivative)(c, &d.derivative, 1, ptr::null(), 1, &one, ptr::null_mut()),
            3,
            "null known references and sensitivity"
        );
        // A null component.
        assert_eq!((me.fmi2SetTime)(ptr::null_mut(), 0.0), 3);
        assert_eq!((me.fmi2EnterEventMode)(ptr::null_mut()), 3);
    }
}

#[test]
fn fmi3_null_pointers_are_refused() {
    let n = n_states();
    let m = me3("null3", lean0());
    let (f, c) = m.raw();
    // SAFETY: hostile but memory-safe calls: null pointers a conforming FMU must check, on a
    // live instance of this test.
    unsafe {
        let s = (f.fmi3UpdateDiscreteStates)(
            c,
            ptr::null_mut(),
            ptr::null_mut(),
            ptr::null_mut(),
            ptr::null_mut(),
            ptr::null_mut(),
            ptr::null_mut(),
        );
        assert_eq!(s, 3, "null outputs of fmi3UpdateDiscreteStates");
    }
    let m = me3("null3-b", lean0());
    to_continuous_time(&m);
    let (f, c) = m.raw();
    let d = fmu3().description().continuous_states[0];
    // SAFETY: as above.
    unsafe {
        assert_eq!((f.fmi3SetContinuousStates)(c, ptr::null(), n), 3);
        assert_eq!((f.fmi3GetContinuousStateDerivatives)(c, ptr::null_mut(), n), 3);
        assert_eq!((f.fmi3GetContinuousStates)(c, ptr::null_mut(), n), 3);
        assert_eq!((f.fmi3GetNominalsOfContinuousStates)(c, ptr::null_mut(), n), 3);
        assert_eq!((f.fmi3CompletedIntegratorStep)(c, true, ptr::null_mut(), ptr::null_mut()), 3);
        assert_eq!((f.fmi3GetNumberOfContinuousStates)(c, ptr::null_mut()), 3);
        let one = 1.0;
        let mut out = 0.0;
        assert_eq!(
            (f.fmi3GetDirectionalDerivative)(c, &d.derivative, 1, ptr::null(), 1, &one, 1, &mut out, 1),
            3,
            "null known references"
        );
        assert_eq!(
            (f.fmi3GetAdjointDerivative)(c, &d.derivative, 1, &d.state, 1, ptr::null(), 1, &mut out, 1),
            3,
            "null seed"
        );
        assert_eq!((f.fmi3SetTime)(ptr::null_mut(), 0.0), 3);
    }
}

/// Integrate 0.5 s, save the FMU state, integrate on, restore: the states and every output are
/// back bit for bit, also through serialize/deserialize.
fn rollback<M: MeInstance>(
    m: &M,
    get: impl Fn() -> spherebot_master::State,
    set: impl Fn(&spherebot_master::State),
    serialize: impl Fn(&spherebot_master::State) -> Vec<u8>,
    deserialize: impl Fn(&[u8]) -> spherebot_master::State,
    outputs: impl Fn() -> Vec<f64>,
) {
    let n = n_states();
    let mut d = MeDriver::start(m, n, 0, true, settings(), 0.0).unwrap();
    d.advance_to(0.5).unwrap();
    let saved_x = d.states().to_vec();
    let saved_out = outputs();
    let s = get();
    let bytes = serialize(&s);
    d.advance_to(1.0).unwrap();
    assert_ne!(d.states(), &saved_x[..], "the run moved on");
    set(&s);
    let mut x = vec![0.0; n];
    m.me_states(&mut x).unwrap();
    assert_eq!(x, saved_x, "the states are restored");
    assert_eq!(outputs(), saved_out, "the outputs are restored");
    // The same through the serialized bytes, after moving on again.
    m.me_set_time(0.7).unwrap();
    m.me_set_states(&vec![0.5; n]).unwrap();
    set(&deserialize(&bytes));
    m.me_states(&mut x).unwrap();
    assert_eq!(x, saved_x, "the deserialized state is the saved one");
    assert_eq!(outputs(), saved_out);
}

#[test]
fn fmi2_state_rollback() {
    let m = me2("rollback2", lean0());
    let out_vr = fmu2().description().outputs.clone();
    rollback(
        &m,
        || m.get_state().unwrap(),
        |s| {
            m.set_state(s).unwrap();
        },
        |s| m.serialize_state(s).unwrap(),
        |b| m.deserialize_state(b).unwrap(),
        || {
            let mut v = vec![0.0; out_vr.len()];
            m.get_real(&out_vr, &mut v).unwrap();
            v
        },
    );
}

#[test]
fn fmi3_state_rollback() {
    let m = me3("rollback3", lean0());
    let out_vr = fmu3().description().outputs.clone();
    rollback(
        &m,
        || m.get_state().unwrap(),
        |s| {
            m.set_state(s).unwrap();
        },
        |s| m.serialize_state(s).unwrap(),
        |b| m.deserialize_state(b).unwrap(),
        || {
            let mut v = vec![0.0; out_vr.len()];
            m.get_float64(&out_vr, &mut v).unwrap();
            v
        },
    );
}

/// Two instances with different initial leans, advanced interleaved, each equal to a run alone.
fn two_instances<M: MeInstance>(make: impl Fn(&str, f64) -> M) {
    let n = n_states();
    let solo = |lean| {
        let m = make("solo", lean);
        let mut d = MeDriver::start(&m, n, 0, true, settings(), 0.0).unwrap();
        // The same output grid as below (the integrator's steps end at each point).
        for k in 1..=10 {
            d.advance_to(k as f64 * 0.1).unwrap();
        }
        d.states().to_vec()
    };
    let (ref_a, ref_b) = (solo(0.2), solo(-0.4));
    let (a, b) = (make("a", 0.2), make("b", -0.4));
    let mut da = MeDriver::start(&a, n, 0, true, settings(), 0.0).unwrap();
    let mut db = MeDriver::start(&b, n, 0, true, settings(), 0.0).unwrap();
    for k in 1..=10 {
        da.advance_to(k as f64 * 0.1).unwrap();
        db.advance_to(k as f64 * 0.1).unwrap();
    }
    assert_ne!(ref_a, ref_b);
    assert_eq!(da.states(), &ref_a[..], "instance a as alone");
    assert_eq!(db.states(), &ref_b[..], "instance b as alone");
}

#[test]
fn fmi2_two_instances_are_independent() {
    two_instances(me2);
}

#[test]
fn fmi3_two_instances_are_independent() {
    two_instances(me3);
}

/// ∂der/∂x by directional derivatives (one column per state) against central differences of
/// the FMU's own derivatives, at a point off the trajectory.
fn jacobian_vs_differences(m: &impl MeInstance, dd: impl Fn(&[u32], &[u32], &[f64], &mut [f64])) -> Vec<Vec<f64>> {
    let n = n_states();
    let cs = fmu2().description().continuous_states.clone();
    to_continuous_time(m);
    let mut x = vec![0.0; n];
    m.me_states(&mut x).unwrap();
    x[5] += 0.4;
    x[8] -= 0.3;
    x[12] += 0.2;
    let f = |y: &[f64]| {
        m.me_set_states(y).unwrap();
        let mut dx = vec![0.0; n];
        m.me_derivatives(&mut dx).unwrap();
        dx
    };
    let unknowns: Vec<u32> = cs.iter().map(|c| c.derivative).collect();
    let knowns: Vec<u32> = cs.iter().map(|c| c.state).collect();
    let mut cols = Vec::new();
    for k in 0..n {
        let mut seed = vec![0.0; n];
        seed[k] = 1.0;
        f(&x);
        let mut col = vec![0.0; n];
        dd(&unknowns, &knowns, &seed, &mut col);
        let h = 1e-6 * x[k].abs().max(1.0);
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += h;
        xm[k] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!((col[i] - fd).abs() <= 1e-6 * fd.abs().max(1.0), "d der{i} / d x{k}: AD {} vs FD {fd}", col[i]);
        }
        cols.push(col);
    }
    f(&x);
    cols
}

#[test]
fn fmi2_directional_derivatives_match_central_differences() {
    let m = me2("jac2", lean0());
    jacobian_vs_differences(&m, |u, k, s, o| {
        m.get_directional_derivative(u, k, s, o).unwrap();
    });
}

#[test]
fn fmi3_directional_and_adjoint_derivatives_agree() {
    let m = me3("jac3", lean0());
    let cols = jacobian_vs_differences(&m, |u, k, s, o| {
        m.get_directional_derivative(u, k, s, o).unwrap();
    });
    // wᵀJ by the adjoint against wᵀ(columns): equal to rounding.
    let n = n_states();
    let cs = fmu3().description().continuous_states.clone();
    let unknowns: Vec<u32> = cs.iter().map(|c| c.derivative).collect();
    let knowns: Vec<u32> = cs.iter().map(|c| c.state).collect();
    let w: Vec<f64> = (0..n).map(|i| ((i * 7 + 3) % 11) as f64 / 11.0 - 0.5).collect();
    let mut wj = vec![0.0; n];
    m.get_adjoint_derivative(&unknowns, &knowns, &w, &mut wj).unwrap();
    for k in 0..n {
        let fwd: f64 = (0..n).map(|i| w[i] * cols[k][i]).sum();
        let scale = (0..n).map(|i| (w[i] * cols[k][i]).abs()).sum::<f64>().max(1.0);
        assert!((wj[k] - fwd).abs() <= 1e-13 * scale, "column {k}: adjoint {} vs forward {fwd}", wj[k]);
    }
}

#[test]
fn cosim_me_fmi2_matches_the_library_on_paper_fig3() {
    let (log, worst) = cosim_matches_simulate(&fmi2_archive(), "me", "me2", 1e-6);
    assert!(log.contains("FMI 2.0 Model Exchange") && log.contains("derivative calls"), "{log}");
    eprintln!("FMI 2 ME vs library: largest scaled difference {worst:e}; {log}");
}

#[test]
fn cosim_me_fmi3_matches_the_library_on_paper_fig3() {
    let (log, worst) = cosim_matches_simulate(&fmi3_archive(), "me", "me3", 1e-6);
    assert!(log.contains("FMI 3.0 Model Exchange") && log.contains("derivative calls"), "{log}");
    eprintln!("FMI 3 ME vs library: largest scaled difference {worst:e}; {log}");
}
