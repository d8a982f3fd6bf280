//! FMI 3.0 Model Exchange and the exact directional and adjoint
//! derivatives, driven directly through the packaged
//! `SphericalRobot-fmi3.fmu`'s binary: call sequence, the plant's own
//! derivatives, event iteration (the quaternion's renormalisation), bad
//! arguments, state rollback, and J·v and vᵀ·J against central differences
//! of the FMU's own derivatives.

#[path = "fmu3_support.rs"]
mod support;

use std::ptr;

use spherebot_fmu::vars::{variables, Target};
use spherebot_plant::chartfree::model::{from_initial, QuatModel};
use spherebot_plant::{InitialConditions, Inputs, Params};
use support::*;

const N: usize = 13;

fn state_vrs() -> Vec<u32> {
    (0..N).map(|k| variables().iter().find(|v| v.target == Target::State(k)).unwrap().vr).collect()
}

fn derivative_vrs() -> Vec<u32> {
    (0..N).map(|k| variables().iter().find(|v| v.target == Target::Derivative(k)).unwrap().vr).collect()
}

impl I3 {
    fn x(&self) -> (fmi3Status, Vec<f64>) {
        let mut x = vec![f64::NAN; N];
        // SAFETY: live instance; `x` holds N places.
        let s = unsafe { self.lib.fmi3GetContinuousStates(self.c, x.as_mut_ptr(), N) };
        (s, x)
    }
    fn set_x(&self, x: &[f64]) -> fmi3Status {
        // SAFETY: live instance; `x` holds its length.
        unsafe { self.lib.fmi3SetContinuousStates(self.c, x.as_ptr(), x.len()) }
    }
    fn dx(&self) -> (fmi3Status, Vec<f64>) {
        let mut d = vec![f64::NAN; N];
        // SAFETY: live instance; `d` holds N places.
        let s = unsafe { self.lib.fmi3GetContinuousStateDerivatives(self.c, d.as_mut_ptr(), N) };
        (s, d)
    }
    fn completed(&self) -> (fmi3Status, bool, bool) {
        let (mut ev, mut term) = (true, true);
        // SAFETY: live instance; valid locals.
        let s = unsafe { self.lib.fmi3CompletedIntegratorStep(self.c, false, &mut ev, &mut term) };
        (s, ev, term)
    }
    /// fmi3UpdateDiscreteStates: (status, discreteStatesNeedUpdate, valuesOfContinuousStatesChanged).
    fn update(&self) -> (fmi3Status, bool, bool) {
        let (mut a, mut b, mut c, mut d, mut e, mut t) = (true, true, true, true, true, f64::NAN);
        // SAFETY: live instance; valid locals.
        let s = unsafe { self.lib.fmi3UpdateDiscreteStates(self.c, &mut a, &mut b, &mut c, &mut d, &mut e, &mut t) };
        assert!(s != OK || (!b && !c && !e), "never terminate, nominals constant, no time events");
        (s, a, d)
    }
    fn ddx(&self, unknowns: &[u32], knowns: &[u32], seed: &[f64]) -> (fmi3Status, Vec<f64>) {
        let mut out = vec![f64::NAN; unknowns.len()];
        // SAFETY: live instance; every array holds its stated length.
        let s = unsafe {
            self.lib.fmi3GetDirectionalDerivative(
                self.c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                seed.len(),
                out.as_mut_ptr(),
                out.len(),
            )
        };
        (s, out)
    }
    fn adjoint(&self, unknowns: &[u32], knowns: &[u32], seed: &[f64]) -> (fmi3Status, Vec<f64>) {
        let mut out = vec![f64::NAN; knowns.len()];
        // SAFETY: live instance; every array holds its stated length.
        let s = unsafe {
            self.lib.fmi3GetAdjointDerivative(
                self.c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                seed.len(),
                out.as_mut_ptr(),
                out.len(),
            )
        };
        (s, out)
    }
    /// ME instance: lean0 = π/4, a drive torque, through initialization and the event
    /// iteration into Continuous-Time Mode.
    fn me_running(name: &str) -> I3 {
        let m = I3::me(name);
        assert_eq!(m.set(&[vr("lean0")], &[std::f64::consts::FRAC_PI_4]), OK);
        assert_eq!(m.set(&[vr("tau_drive")], &[1.0]), OK);
        assert_eq!(m.enter_init(), OK, "{:?}", m.messages());
        assert_eq!(m.exit_init(), OK, "{:?}", m.messages());
        assert_eq!(m.update(), (OK, false, false));
        // SAFETY: live instance.
        assert_eq!(unsafe { m.lib.fmi3EnterContinuousTimeMode(m.c) }, OK);
        m
    }
}

/// A deterministic pseudo-random number in [-1, 1).
fn rnd(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn model_exchange_call_sequence_and_the_plants_own_derivatives() {
    let m = I3::me("me-sequence");
    let mut n = 0usize;
    // SAFETY: live instance; valid local.
    assert_eq!(unsafe { m.lib.fmi3GetNumberOfContinuousStates(m.c, &mut n) }, OK);
    assert_eq!(n, N);
    // SAFETY: as above.
    assert_eq!(unsafe { m.lib.fmi3GetNumberOfEventIndicators(m.c, &mut n) }, OK);
    assert_eq!(n, 0);
    // Not before Continuous-Time Mode / Event Mode.
    assert_eq!(m.set_x(&[0.0; N]), ERROR);
    assert!(m.last().contains("fmi3SetContinuousStates: illegal call sequence"), "{}", m.last());
    assert_eq!(m.set(&[vr("lean0")], &[std::f64::consts::FRAC_PI_4]), OK);
    assert_eq!(m.enter_init(), OK);
    assert_eq!(m.exit_init(), OK);
    // Event Mode: derivatives yes, states not settable, no step.
    assert_eq!(m.dx().0, OK);
    assert_eq!(m.set_x(&[0.0; N]), ERROR);
    assert_eq!(m.do_step(0.0, 0.01), ERROR);
    assert!(m.last().contains("fmi3DoStep"), "{}", m.last());
    let (s, _ev, _term) = m.completed();
    assert_eq!(s, ERROR, "CompletedIntegratorStep only in Continuous-Time Mode");
    assert_eq!(m.update(), (OK, false, false));
    // SAFETY: live instance.
    assert_eq!(unsafe { m.lib.fmi3EnterContinuousTimeMode(m.c) }, OK);
    // The states are the plant's singularity-free initial state, the derivatives its equations.
    let init = InitialConditions { lean0: std::f64::consts::FRAC_PI_4, ..Default::default() };
    let y0 = from_initial(&init);
    let (s, x) = m.x();
    assert_eq!(s, OK);
    assert_eq!(x, y0.to_vec());
    let model = QuatModel::new(Params::default());
    let mut y = y0;
    y[N - 1] = 0.3; // a tilt rate
    assert_eq!(m.set_x(&y), OK);
    assert_eq!(m.set(&[vr("tau_drive"), vr("tau_steer")], &[0.7, -0.2]), OK);
    // SAFETY: live instance.
    assert_eq!(unsafe { m.lib.fmi3SetTime(m.c, 0.25) }, OK);
    // time reads what fmi3SetTime set, beside other variables.
    let time_vr = spherebot_plant::names::TIME_VR;
    assert_eq!(m.get(&[vr("tau_steer"), time_vr, vr("tau_drive")]), (OK, vec![-0.2, 0.25, 0.7]));
    let (s, d) = m.dx();
    assert_eq!(s, OK);
    let want = model.derivative(&y, Inputs::new(0.7, -0.2)).unwrap();
    assert_eq!(d, want.to_vec(), "bit-identical with the library's derivative");
    // The derivative variables read the same values.
    assert_eq!(m.get(&derivative_vrs()), (OK, want.to_vec()));
    let (s, ev, term) = m.completed();
    assert!(s == OK || s == WARNING, "{:?}", m.messages());
    assert!(!ev && !term);
    // SAFETY: live instance.
    assert_eq!(unsafe { m.lib.fmi3EnterEventMode(m.c) }, OK);
    assert_eq!(m.terminate(), OK);
}

#[test]
fn a_drifted_quaternion_norm_is_a_step_event_renormalised_in_event_iteration() {
    let m = I3::me_running("me-event");
    let (_, mut x) = m.x();
    for c in &mut x[2..6] {
        *c *= 1.01;
    }
    assert_eq!(m.set_x(&x), OK);
    let (s, ev, _) = m.completed();
    assert_eq!(s, OK);
    assert!(ev, "a norm off by 1 % asks for Event Mode");
    // SAFETY: live instance.
    assert_eq!(unsafe { m.lib.fmi3EnterEventMode(m.c) }, OK);
    assert_eq!(m.update(), (OK, false, true), "renormalised: valuesOfContinuousStatesChanged");
    let (_, y) = m.x();
    let n = y[2..6].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((n - 1.0).abs() < 1e-15, "{n}");
    // A second iteration changes nothing.
    assert_eq!(m.update(), (OK, false, false));
}

#[test]
fn bad_arguments_are_refused_and_not_applied() {
    let m = I3::me_running("me-bad");
    let (_, x0) = m.x();
    let mut bad = x0.clone();
    bad[0] = f64::NAN;
    assert_eq!(m.set_x(&bad), ERROR);
    assert!(m.last().contains("not finite"), "{}", m.last());
    assert_eq!(m.set_x(&x0[..12]), ERROR, "13 states, not 12");
    let mut zero = x0.clone();
    zero[2..6].copy_from_slice(&[0.0; 4]);
    assert_eq!(m.set_x(&zero), ERROR);
    assert_eq!(m.x(), (OK, x0.clone()), "nothing applied");
    let mut d = [0.0; 12];
    // SAFETY: live instance; `d` holds 12 places; null pointers are checked by the FMU.
    unsafe {
        assert_eq!(m.lib.fmi3GetContinuousStateDerivatives(m.c, d.as_mut_ptr(), 12), ERROR);
        assert_eq!(m.lib.fmi3GetContinuousStates(m.c, ptr::null_mut(), N), ERROR);
        assert_eq!(m.lib.fmi3SetContinuousStates(m.c, ptr::null(), N), ERROR);
        assert_eq!(m.lib.fmi3CompletedIntegratorStep(m.c, false, ptr::null_mut(), ptr::null_mut()), ERROR);
        assert_eq!(m.lib.fmi3GetNumberOfContinuousStates(m.c, ptr::null_mut()), ERROR);
        assert_eq!(m.lib.fmi3SetTime(m.c, f64::INFINITY), ERROR);
    }
    // Bad value references and NaN seeds in the derivatives.
    let (dvr, svr) = (derivative_vrs(), state_vrs());
    assert_eq!(m.ddx(&[dvr[0]], &[9999], &[1.0]).0, ERROR);
    assert_eq!(m.ddx(&[vr("lean0")], &[svr[0]], &[1.0]).0, ERROR, "a parameter is not an unknown");
    assert_eq!(m.ddx(&[dvr[0]], &[svr[0]], &[f64::NAN]).0, ERROR);
    assert_eq!(m.ddx(&[dvr[0]], &[svr[0], svr[1]], &[1.0]).0, ERROR, "one seed per known");
    assert_eq!(m.adjoint(&[dvr[0]], &[svr[0]], &[1.0, 2.0]).0, ERROR, "one seed per unknown");
    assert_eq!(m.x(), (OK, x0));
}

#[test]
fn state_rollback_in_model_exchange_and_two_instances() {
    let a = I3::me_running("me-roll-a");
    let b = I3::me_running("me-roll-b");
    let (_, x0) = a.x();
    let (st, mut s) = a.get_state();
    assert_eq!(st, OK);
    let mut x1 = x0.clone();
    x1[0] += 1.0;
    x1[N - 1] = 2.0;
    assert_eq!(a.set_x(&x1), OK);
    assert_eq!(b.x(), (OK, x0.clone()), "b is untouched by a");
    let (_, d1) = a.dx();
    assert_eq!(a.set_state(s), OK);
    assert_eq!(a.x(), (OK, x0.clone()));
    // Serialized in a, restored in b (both Model Exchange instances).
    let (st, blob) = a.serialize(s);
    assert_eq!(st, OK);
    assert_eq!(b.set_x(&x1), OK);
    assert_eq!(b.dx(), (OK, d1));
    let (st, mut sb) = b.deserialize(&blob);
    assert_eq!(st, OK);
    assert_eq!(b.set_state(sb), OK);
    assert_eq!(b.x(), (OK, x0));
    // A Co-Simulation instance refuses a Model Exchange state.
    let c = I3::initialized("cs-refuses-me-state");
    assert_eq!(c.set_state(s), ERROR, "{:?}", c.messages());
    assert_eq!(a.free_state(&mut s), OK);
    assert_eq!(b.free_state(&mut sb), OK);
}

#[test]
fn directional_and_adjoint_derivatives_are_exact() {
    let m = I3::me_running("me-jac");
    let (svr, dvr) = (state_vrs(), derivative_vrs());
    let (tau_d, tau_s) = (vr("tau_drive"), vr("tau_steer"));
    let outs: Vec<u32> = ["x", "heading", "lean", "energy", "contact_fz", "imu_ax", "shell_wz", "q_w"].map(vr).to_vec();
    let mut knowns = svr.clone();
    knowns.extend([tau_d, tau_s]);
    let mut unknowns = dvr.clone();
    unknowns.extend(&outs);
    let mut seed = 7u64;
    for trial in 0..5 {
        // A random regular state (lean well away from ±π/2) and random inputs.
        let init = InitialConditions {
            heading0: rnd(&mut seed),
            lean0: 0.6 * rnd(&mut seed),
            spin0: rnd(&mut seed),
            swing0: 0.5 * rnd(&mut seed),
            tilt0: 0.3 * rnd(&mut seed),
            ..Default::default()
        };
        let mut y = from_initial(&init);
        for v in &mut y[8..] {
            *v = rnd(&mut seed);
        }
        y[0] = rnd(&mut seed);
        let u = [rnd(&mut seed), rnd(&mut seed)];
        assert_eq!(m.set_x(&y), OK);
        assert_eq!(m.set(&[tau_d, tau_s], &u), OK);
        let base = m.get(&unknowns);
        assert_eq!(base.0, OK);
        // Central differences of the FMU's own derivatives and outputs, one known at a time.
        for (j, kvr) in knowns.iter().enumerate() {
            let mut e = vec![0.0; knowns.len()];
            e[j] = 1.0;
            let (s, jv) = m.ddx(&unknowns, &knowns, &e);
            assert_eq!(s, OK, "{:?}", m.messages());
            let h = 1e-6;
            let eval = |delta: f64| -> Vec<f64> {
                if j < N {
                    let mut yy = y;
                    yy[j] += delta;
                    assert_eq!(m.set_x(&yy), OK);
                } else {
                    let mut uu = u;
                    uu[j - N] += delta;
                    assert_eq!(m.set(&[tau_d, tau_s], &uu), OK);
                }
                let v = m.get(&unknowns).1;
                assert_eq!(m.set_x(&y), OK);
                assert_eq!(m.set(&[tau_d, tau_s], &u), OK);
                v
            };
            let (p, q) = (eval(h), eval(-h));
            for (i, uvr) in unknowns.iter().enumerate() {
                let fd = (p[i] - q[i]) / (2.0 * h);
                let scale = jv[i].abs().max(fd.abs()).max(1.0);
                assert!(
                    (jv[i] - fd).abs() <= 1e-6 * scale,
                    "trial {trial}: d({uvr})/d({kvr}) = {} by AD, {fd} by central differences",
                    jv[i]
                );
            }
        }
        // Adjoint and forward products agree to rounding: w·(J v) = (wᵀ J)·v.
        let v: Vec<f64> = (0..knowns.len()).map(|_| rnd(&mut seed)).collect();
        let w: Vec<f64> = (0..unknowns.len()).map(|_| rnd(&mut seed)).collect();
        let (s, jv) = m.ddx(&unknowns, &knowns, &v);
        assert_eq!(s, OK);
        let (s, wj) = m.adjoint(&unknowns, &knowns, &w);
        assert_eq!(s, OK, "{:?}", m.messages());
        let lhs: f64 = w.iter().zip(&jv).map(|(a, b)| a * b).sum();
        let rhs: f64 = wj.iter().zip(&v).map(|(a, b)| a * b).sum();
        let mag: f64 = w.iter().zip(&jv).map(|(a, b)| (a * b).abs()).sum::<f64>().max(1.0);
        assert!((lhs - rhs).abs() <= 1e-12 * mag, "trial {trial}: {lhs} vs {rhs}");
    }
}

#[test]
fn directional_derivatives_in_co_simulation_give_the_outputs_sensitivity_to_the_inputs() {
    let m = I3::initialized("cs-jac");
    assert_eq!(m.set(&[vr("tau_drive")], &[0.5]), OK);
    assert!(m.do_step(0.0, 0.05) <= WARNING);
    let unknowns = [vr("contact_fz"), vr("imu_ax"), vr("x")];
    let knowns = [vr("tau_drive")];
    let (s, jv) = m.ddx(&unknowns, &knowns, &[1.0]);
    assert_eq!(s, OK, "{:?}", m.messages());
    let h = 1e-5;
    let at = |tau: f64| {
        assert_eq!(m.set(&[vr("tau_drive")], &[tau]), OK);
        m.get(&unknowns).1
    };
    let (p, q) = (at(0.5 + h), at(0.5 - h));
    for i in 0..3 {
        let fd = (p[i] - q[i]) / (2.0 * h);
        assert!((jv[i] - fd).abs() <= 1e-6 * fd.abs().max(1.0), "{i}: {} vs {fd}", jv[i]);
    }
    assert_eq!(jv[2], 0.0, "the position does not feel the torque at once");
}
