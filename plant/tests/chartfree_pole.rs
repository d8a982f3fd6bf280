//! Invariants through the pole: a coast through the
//! pole conserves energy to 1e-9 relative; with torques the power balance
//! holds to 1e-8; the rolling constraint and the quaternion norm hold to
//! rounding. Runs pass exactly through the axle vertical (lean0 = π/2) and
//! within 1e-6 of it; steering from rest runs 20 s through the pole.

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays read as the formulas

mod chartfree_common;
mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use chartfree_common::{held, omega, qnorm, reversed, run, start, Method, Run};
use common::{random_params, Rng};
use spherebot_plant::chartfree::model::{from_chart, QState, IB, ID, IQ, IW};
use spherebot_plant::chartfree::ode::{Dopri5, Dopri5Memory, OdeSystem};
use spherebot_plant::chartfree::{EulerTracker, HeldInputs, NonFiniteState, QuatModel};
use spherebot_plant::{InitialConditions, Inputs, Params};

fn dopri(tol: f64) -> Method {
    Method::Dopri5(Dopri5::with_tolerances(tol, tol))
}

/// Work of constant torques without damping: τ_d Δd + τ_s Δβ (exact).
fn work(inp: Inputs, y0: &QState, y: &QState) -> f64 {
    inp.tau_drive * (y[ID] - y0[ID]) + inp.tau_steer * (y[IB] - y0[IB])
}

struct Invariants {
    energy: f64,
    norm: f64,
    rolling: f64,
}

/// Largest energy-balance error (relative to |E0| + |W| + m_p g l), quaternion
/// norm error and rolling-constraint residual over a run.
fn invariants(model: &QuatModel, inp: Inputs, r: &Run, work_of: impl Fn(usize) -> f64) -> Invariants {
    let p = model.params();
    let y0 = r.rows[0].y;
    let e0 = model.energy(&y0);
    let mut out = Invariants { energy: 0.0, norm: 0.0, rolling: 0.0 };
    for (k, row) in r.rows.iter().enumerate() {
        let w = work_of(k);
        let e = model.energy(&row.y);
        let scale = e0.abs() + w.abs() + p.m_pendulum * p.g * p.l;
        out.energy = out.energy.max((e - e0 - w).abs() / scale);
        out.norm = out.norm.max((qnorm(&row.y) - 1.0).abs());
        // Rolling: the contact point's velocity v_C + ω × (−R e_Z), from the outputs.
        let o = model.outputs(&row.y, inp).unwrap();
        let w3 = omega(&row.y);
        let vp = [o.vx - p.R * w3[1], o.vy + p.R * w3[0]];
        let vs = (o.vx.hypot(o.vy)).max(p.R * w3[0].hypot(w3[1])).max(1e-300);
        out.rolling = out.rolling.max(vp[0].hypot(vp[1]) / vs);
    }
    out
}

#[test]
fn coast_exactly_through_the_pole_conserves_energy() {
    let model = QuatModel::new(Params::default());
    let inp = Inputs::default();
    for (k, (lr, hr, sr, wr, tr)) in
        [(0.8, 0.0, 1.5, -0.5, 0.3), (-1.2, 2.0, -0.7, 0.4, -1.0), (0.0, 0.0, 0.0, 0.0, 0.0)].into_iter().enumerate()
    {
        let ic = InitialConditions {
            lean0: FRAC_PI_2,
            lean_rate0: lr,
            heading_rate0: hr,
            spin_rate0: sr,
            swing_rate0: wr,
            tilt_rate0: tr,
            tilt0: 0.2,
            ..Default::default()
        };
        let (y0, tr0) = start(&ic);
        let r = run(&held(model, inp), &dopri(1e-10), y0, tr0, 10.0, 0.01);
        let inv = invariants(&model, inp, &r, |_| 0.0);
        println!(
            "coast from lean0 = pi/2 (case {k}): min |m_h| {:.3e} at t = {:.4} s, {} exact-pass steps, {} steps; \
             energy {:.3e} (relative), |q| - 1 {:.3e}, rolling {:.3e}",
            r.min_mh, r.t_min_mh, r.exact_passes, r.steps, inv.energy, inv.norm, inv.rolling
        );
        assert!(r.min_mh < 1e-15, "the run starts on the pole");
        assert!(inv.energy < 1e-9, "energy drift {:e}", inv.energy);
        assert!(inv.norm < 1e-15, "quaternion norm {:e}", inv.norm);
        assert!(inv.rolling < 1e-15, "rolling {:e}", inv.rolling);
        // The first row shows the given angles; the rates follow the rule at the pole.
        assert_eq!(r.rows[0].angles, [0.0, FRAC_PI_2, 0.0]);
        assert_eq!(r.rows[0].rates[0], 0.0, "heading_rate 0 on the pole");
        assert!((r.rows[0].rates[1] - lr).abs() < 1e-15);
        assert!(r.rows.iter().all(|row| row.angles.iter().chain(&row.rates).all(|v| v.is_finite())));
    }
}

/// A state whose axle is `dist` from vertical and turning (no lean rate),
/// moving tangentially at ω_n and spinning at ω_m.
fn turning_point(dist: f64, wn: f64, wm: f64, tilt: f64) -> QState {
    let lean: f64 = FRAC_PI_2 - dist;
    let mut y = from_chart(&[0.0, 0.0, lean, 0.3, 0.0, 0.1, tilt, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let (su, cu) = lean.sin_cos();
    // heading 0: m = (0, cos u, sin u), n = (0, −sin u, cos u).
    y[IW] = 0.0;
    y[IW + 1] = wm * cu - wn * su;
    y[IW + 2] = wm * su + wn * cu;
    y
}

/// Reversal trick: from a turning point run 1 s, reverse the speeds and run
/// 2 s: the second run passes the turning point again at t = 1 s (the model
/// is time-reversible with constant torques and no damping).
fn near_pass(model: QuatModel, inp: Inputs, dist: f64) -> (QState, Run) {
    let y_tp = turning_point(dist, 1.0, 2.0, 0.4);
    let tr = EulerTracker::from_quaternion([y_tp[IQ], y_tp[IQ + 1], y_tp[IQ + 2], y_tp[IQ + 3]]);
    let out = run(&held(model, inp), &dopri(1e-10), y_tp, tr, 1.0, 0.01);
    let back = reversed(&out.rows.last().unwrap().y);
    let tr = EulerTracker::from_quaternion([back[IQ], back[IQ + 1], back[IQ + 2], back[IQ + 3]]);
    let r = run(&held(model, inp), &dopri(1e-10), back, tr, 2.0, 1e-3);
    (y_tp, r)
}

#[test]
fn a_pass_within_1e_6_of_vertical_keeps_every_invariant_and_swings_heading() {
    let model = QuatModel::new(Params::default());
    for inp in [Inputs::default(), Inputs::new(0.7, -0.4)] {
        let (y_tp, r) = near_pass(model, inp, 0.9e-6);
        let y0 = r.rows[0].y;
        let inv = invariants(&model, inp, &r, |k| work(inp, &y0, &r.rows[k].y));
        // Back at the turning point at t = 1 s.
        let mid = &r.rows[1000];
        let back = reversed(&mid.y);
        let dev = (0..13).map(|i| (back[i] - y_tp[i]).abs()).fold(0.0, f64::max);
        let swing = r.rows[1001].angles[0] - r.rows[999].angles[0];
        println!(
            "near pass, torques {inp:?}: min |m_h| {:.3e} at t = {:.6} s (deviation from the turning point at t = 1: {:.1e}); \
             heading over t = 1 -+ 1 ms moves {:.6} rad; energy balance {:.3e}, |q| - 1 {:.3e}, rolling {:.3e}; {} steps",
            r.min_mh, r.t_min_mh, dev, swing, inv.energy, inv.norm, inv.rolling, r.steps
        );
        assert!(r.min_mh > 1e-8 && r.min_mh <= 1e-6, "min |m_h| {:e}", r.min_mh);
        assert_eq!(r.exact_passes, 0);
        assert!((r.t_min_mh - 1.0).abs() < 1e-4);
        assert!((swing.abs() - PI).abs() < 0.01, "heading swing {swing}");
        let bound = if inp == Inputs::default() { 1e-9 } else { 1e-8 };
        assert!(inv.energy < bound, "energy balance {:e}", inv.energy);
        assert!(inv.norm < 1e-15 && inv.rolling < 1e-15);
        // Spin swings with heading (spin + heading·sin(lean) is smooth) and lean turns back short of π/2.
        assert!(r.rows.iter().all(|row| row.angles[1] < FRAC_PI_2));
    }
}

/// The robot and the work of its torques and dampers as a 14-state system
/// (the dissipated work integrated with the motion).
struct WithWork(HeldInputs);

impl OdeSystem<14> for WithWork {
    type Error = NonFiniteState;
    fn rhs(&self, y: &[f64; 14]) -> Result<[f64; 14], NonFiniteState> {
        let s: QState = y[..13].try_into().unwrap();
        let d = self.0.model.derivative(&s, self.0.inputs)?;
        let mut out = [0.0; 14];
        out[..13].copy_from_slice(&d);
        out[13] = self.0.model.power(&s, self.0.inputs);
        Ok(out)
    }
    fn project(&self, y: &mut [f64; 14], dy: &mut [f64; 14]) {
        let mut s: QState = y[..13].try_into().unwrap();
        let mut ds: QState = dy[..13].try_into().unwrap();
        self.0.project(&mut s, &mut ds);
        y[..13].copy_from_slice(&s);
        dy[..13].copy_from_slice(&ds);
    }
}

#[test]
fn power_balance_through_the_pole_with_torques_and_damping() {
    let mut rng = Rng::new(0xC4A2_7F00_0101);
    for case in 0..6 {
        let p = if case == 0 { Params::default() } else { random_params(&mut rng) };
        let model = QuatModel::new(p);
        let inp = Inputs::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let ic = InitialConditions {
            lean0: if case % 2 == 0 { FRAC_PI_2 } else { -FRAC_PI_2 },
            lean_rate0: rng.range(-1.0, 1.0),
            spin_rate0: rng.range(-2.0, 2.0),
            heading_rate0: rng.range(-2.0, 2.0),
            ..Default::default()
        };
        let (y0, _) = start(&ic);
        let mut y = [0.0; 14];
        y[..13].copy_from_slice(&y0);
        let sys = WithWork(HeldInputs::new(model, inp));
        let s = Dopri5::with_tolerances(1e-10, 1e-10);
        let mut mem = Dopri5Memory::default();
        let e0 = model.energy(&y0);
        let mut worst: f64 = 0.0;
        let mut worst_norm: f64 = 0.0;
        for k in 0..500 {
            s.integrate(&sys, &mut mem, k as f64 * 0.01, 0.01, &mut y, |_| {}).expect("integrates");
            let st: QState = y[..13].try_into().unwrap();
            let scale = e0.abs() + y[13].abs() + p.m_pendulum * p.g * p.l;
            worst = worst.max((model.energy(&st) - e0 - y[13]).abs() / scale);
            worst_norm = worst_norm.max((qnorm(&st) - 1.0).abs());
        }
        println!(
            "from lean0 = {:+.4}, torques ({:+.3}, {:+.3}), damping ({:.3}, {:.3}): power balance {worst:.3e}, |q| - 1 {worst_norm:.3e}",
            ic.lean0, inp.tau_drive, inp.tau_steer, p.damping_drive, p.damping_steer
        );
        assert!(worst < 1e-8, "case {case}: power balance {worst:e}");
        assert!(worst_norm < 1e-15);
    }
}

#[test]
fn steering_from_rest_runs_20_s_through_the_pole() {
    let model = QuatModel::new(Params::default());
    for tau in [0.5, 1.0, 2.0, 3.0] {
        let inp = Inputs::new(0.0, tau);
        let (y0, tr) = start(&InitialConditions::default());
        let r = run(&held(model, inp), &dopri(1e-10), y0, tr, 20.0, 0.01);
        let inv = invariants(&model, inp, &r, |k| work(inp, &y0, &r.rows[k].y));
        let first_pole = r.rows.iter().find(|row| row.angles[1] <= -FRAC_PI_2).map(|row| row.t);
        let lean_min = r.rows.iter().map(|row| row.angles[1]).fold(f64::INFINITY, f64::min);
        let max_hs = r.rows.iter().map(|row| row.angles[0].abs().max(row.angles[2].abs())).fold(0.0, f64::max);
        println!(
            "steer from rest, tau_steer = {tau}: 20 s in {} steps ({} accepted, {} rejected), {} exact passes, \
             lean reaches -pi/2 at t = {:?} s and {:.4} rad at its lowest; max |heading|, |spin| {:.1e}; \
             energy balance {:.3e}, |q| - 1 {:.3e}, rolling {:.3e}",
            r.steps,
            r.accepted,
            r.rejected,
            r.exact_passes,
            first_pole,
            lean_min,
            max_hs,
            inv.energy,
            inv.norm,
            inv.rolling
        );
        assert!(first_pole.is_some(), "the axle reaches vertical");
        assert!(r.exact_passes >= 1);
        assert!(max_hs == 0.0, "heading and spin stay 0 in the mirror-symmetric motion: {max_hs:e}");
        assert!(inv.energy < 1e-8, "energy balance {:e}", inv.energy);
        assert!(inv.norm < 1e-15 && inv.rolling < 1e-15);
        // The lean is continuous: no output step jumps.
        for w in r.rows.windows(2) {
            assert!((w[1].angles[1] - w[0].angles[1]).abs() < 0.5, "lean jumps at t = {}", w[1].t);
        }
    }
}

/// Renormalising the quaternion after each step leaves every physical
/// quantity as without it, to rounding (see `chartfree::ode`). Rounding
/// differences grow with the motion's own sensitivity, so the yardstick is
/// the difference a one-ulp change of the initial state makes.
#[test]
fn renormalising_does_not_alter_the_trajectory() {
    let model = QuatModel::new(Params::default());
    let diff = |a: &Run, b: &Run| {
        let mut worst: f64 = 0.0;
        for (ra, rb) in a.rows.iter().zip(&b.rows) {
            let (na, nb) = (qnorm(&ra.y), qnorm(&rb.y));
            for i in 0..13 {
                let (va, vb) =
                    if (IQ..IQ + 4).contains(&i) { (ra.y[i] / na, rb.y[i] / nb) } else { (ra.y[i], rb.y[i]) };
                worst = worst.max((va - vb).abs() / (1.0 + va.abs()));
            }
        }
        worst
    };
    for inp in [Inputs::new(0.0, 1.0), Inputs::new(0.8, -1.3)] {
        let ic = InitialConditions { lean0: 0.7, spin_rate0: 1.0, heading_rate0: 0.5, ..Default::default() };
        let (y0, tr) = start(&ic);
        let a = run(&held(model, inp), &dopri(1e-10), y0, tr, 10.0, 0.1);
        let mut raw = held(model, inp);
        raw.renormalise = false;
        let b = run(&raw, &dopri(1e-10), y0, tr, 10.0, 0.1);
        let mut y1 = y0;
        y1[IW + 1] *= 1.0 + f64::EPSILON;
        let c = run(&held(model, inp), &dopri(1e-10), y1, tr, 10.0, 0.1);
        let drift = b.rows.iter().map(|r| (qnorm(&r.y) - 1.0).abs()).fold(0.0, f64::max);
        let (d_norm, d_ulp) = (diff(&a, &b), diff(&a, &c));
        println!(
            "inputs {inp:?}: renormalised vs not, largest difference {d_norm:.3e} (one ulp of shell_wy at t = 0 makes {d_ulp:.3e}); \
             |q| - 1 without renormalising reaches {drift:.3e}; steps {} vs {}",
            a.steps, b.steps
        );
        assert!(d_norm < 1e-12 || d_norm < 10.0 * d_ulp, "renormalising changed the trajectory by {d_norm:e}");
        assert!(drift > 1e-13, "without renormalising the norm drifts (so the comparison means something)");
    }
}

/// Bad states give clear errors and leave the state untouched: a zero
/// quaternion, a NaN, an overflowing speed.
#[test]
fn failures_are_errors_and_keep_the_state() {
    use spherebot_plant::chartfree::OdeError;
    let model = QuatModel::new(Params::default());
    let sys = HeldInputs::new(model, Inputs::new(1.0, 0.0));
    let (good, _) = start(&InitialConditions::default());
    let mut zero_q = good;
    zero_q[IQ] = 0.0;
    let mut nan = good;
    nan[IB] = f64::NAN;
    let mut huge = good;
    huge[IW] = 1e200;
    for bad in [zero_q, nan, huge] {
        assert_eq!(model.derivative(&bad, Inputs::default()), Err(NonFiniteState));
        let mut y = bad;
        let mut mem = Dopri5Memory::default();
        let e = Dopri5::default().integrate(&sys, &mut mem, 0.0, 0.01, &mut y, |_| {}).unwrap_err();
        assert!(matches!(e, OdeError::Rhs { time, .. } if time == 0.0), "{e}");
        assert!(e.to_string().contains("t = 0 s"), "{e}");
        assert!(std::error::Error::source(&e).is_some());
        assert_eq!(y.map(f64::to_bits), bad.map(f64::to_bits), "the state is kept");
        assert_eq!(mem, Dopri5Memory::default());
        let e = spherebot_plant::chartfree::ode::rk4(&sys, 1e-3, 0.0, 0.01, &mut y, |_| {}).unwrap_err();
        assert!(matches!(e, OdeError::Rhs { .. }));
    }
    // A tolerance that cannot be met within the smallest step.
    let mut y = good;
    let mut mem = Dopri5Memory::default();
    let s = Dopri5 { rtol: 1e-14, atol: 1e-300, h_max: 0.05, h_min: 1e-3, max_steps: 1000 };
    let e = s.integrate(&sys, &mut mem, 0.0, 1.0, &mut y, |_| {}).unwrap_err();
    assert!(matches!(e, OdeError::ToleranceNotMet { .. }), "{e}");
    assert_eq!(y, good);
}

/// The defaults (dopri5, rtol = atol = 1e-10) keep paper-fig3 and
/// steer-from-rest within 1e-6 of a far tighter run (rtol = atol = 1e-13),
/// compared on the chart-free state (and on the Euler angles for fig3,
/// which stays far from the pole).
#[test]
fn the_defaults_are_accurate_against_a_far_tighter_run() {
    let model = QuatModel::new(Params::default());
    for (name, ic, inp) in [
        (
            "paper-fig3",
            InitialConditions { lean0: std::f64::consts::FRAC_PI_4, ..Default::default() },
            Inputs::new(1.0, 0.0),
        ),
        ("steer-from-rest", InitialConditions::default(), Inputs::new(0.0, 1.0)),
    ] {
        let (y0, tr) = start(&ic);
        let a = run(&held(model, inp), &dopri(1e-10), y0, tr, 10.0, 0.01);
        let b = run(
            &held(model, inp),
            &Method::Dopri5(Dopri5 { h_max: 0.01, ..Dopri5::with_tolerances(1e-13, 1e-13) }),
            y0,
            tr,
            10.0,
            0.01,
        );
        let mut worst: f64 = 0.0;
        let mut worst_angles: f64 = 0.0;
        for (ra, rb) in a.rows.iter().zip(&b.rows) {
            for i in 0..13 {
                worst = worst.max((ra.y[i] - rb.y[i]).abs());
            }
            for i in 0..3 {
                worst_angles = worst_angles.max((ra.angles[i] - rb.angles[i]).abs());
            }
        }
        println!(
            "{name} 10 s: defaults ({} steps) vs rtol = atol = 1e-13 ({} steps): chart-free state {worst:.2e}, Euler angles {worst_angles:.2e}",
            a.steps, b.steps
        );
        assert!(worst < 1e-6, "{name}: {worst:e}");
        if name == "paper-fig3" {
            assert!(worst_angles < 1e-6);
        }
    }
}
