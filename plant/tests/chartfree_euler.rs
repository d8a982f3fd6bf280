//! The Euler-output tracking of docs/model.md's "No singularity" section:
//! away from the pole the outputs are the direct angles and today's
//! Euler-coordinate solution; an exact pass runs the lean through ±π/2 with
//! heading and spin held; a near pass follows the Euler-coordinate solution,
//! heading swinging by about π; the history is serializable; the dense
//! output and the Hermite interpolant have their orders.

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays read as the formulas

mod chartfree_common;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

use chartfree_common::{held, omega, quat, run, start, Method};
use spherebot_plant::chartfree::euler::{TrackerBytesError, TRACKER_LEN};
use spherebot_plant::chartfree::model::{from_chart, quaternion_of_angles, rotation};
use spherebot_plant::chartfree::ode::{self, Dense, Dopri5, Dopri5Memory, OdeSystem};
use spherebot_plant::chartfree::{EulerTracker, QuatModel};
use spherebot_plant::{InitialConditions, Inputs, Params, Plant, SolverSettings, State};

fn dopri() -> Method {
    Method::Dopri5(Dopri5::default())
}

/// Principal-branch angles straight from a quaternion.
fn direct(q: [f64; 4]) -> [f64; 3] {
    let r = rotation(q);
    let (mx, my, mz) = (r[0][1], r[1][1], r[2][1]);
    [(-mx).atan2(my), mz.atan2(mx.hypot(my)), (-r[2][0]).atan2(r[2][2])]
}

fn wrap(a: f64) -> f64 {
    a - TAU * (a / TAU).round()
}

/// ±q agree (the sign is part of the check where `signed`).
fn qdiff(a: [f64; 4], b: [f64; 4]) -> f64 {
    (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

#[test]
fn away_from_the_pole_the_outputs_are_the_direct_angles_and_todays_solution() {
    // paper-fig3 with the default settings, beside today's Euler-angle plant.
    let p = Params::default();
    let ic = InitialConditions { lean0: FRAC_PI_4, ..Default::default() };
    let inp = Inputs::new(1.0, 0.0);
    let (y0, tr) = start(&ic);
    let r = run(&held(QuatModel::new(p), inp), &dopri(), y0, tr, 10.0, 0.01);
    let mut old = Plant::new(p, ic, SolverSettings::default()).unwrap();
    let (mut e_direct, mut e_old, mut e_rate, mut e_q) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (k, row) in r.rows.iter().enumerate() {
        if k > 0 {
            old.step(0.01, inp).unwrap();
        }
        let q = quat(&row.y);
        let d = direct(q);
        for i in 0..3 {
            e_direct = e_direct.max(wrap(row.angles[i] - d[i]).abs());
        }
        let o = old.outputs();
        let oa = [o.heading, o.lean, o.spin];
        let orates = [o.heading_rate, o.lean_rate, o.spin_rate];
        for i in 0..3 {
            e_old = e_old.max((row.angles[i] - oa[i]).abs());
            e_rate = e_rate.max((row.rates[i] - orates[i]).abs() / (1.0 + orates[i].abs()));
        }
        let qa = quaternion_of_angles(row.angles[0], row.angles[1], row.angles[2]);
        e_q = e_q.max(qdiff(qa, q));
    }
    assert!(r.min_mh > 0.1, "fig3 stays away from the pole");
    println!(
        "paper-fig3, 10 s: tracked angles vs direct angles {e_direct:.2e} (mod 2pi), vs today's plant {e_old:.2e}, \
         rates {e_rate:.2e}; quaternion of the angles vs the state {e_q:.2e}; {} steps, {} tracker evaluations",
        r.steps, r.evaluations
    );
    assert!(e_direct < 1e-13);
    assert!(e_old < 1e-6 && e_rate < 1e-6);
    assert!(e_q < 1e-14);
}

#[test]
fn exact_pass_runs_the_lean_through_the_pole_with_heading_and_spin_held() {
    // Steering from rest, with dopri5's dense output and with RK4's Hermite interpolant.
    let model = QuatModel::new(Params::default());
    let inp = Inputs::new(0.0, 1.0);
    let (y0, tr) = start(&InitialConditions::default());
    let a = run(&held(model, inp), &dopri(), y0, tr, 10.0, 0.01);
    let b = run(&held(model, inp), &Method::Rk4(1e-3), y0, tr, 10.0, 0.01);
    for r in [&a, &b] {
        let mut crossings = Vec::new();
        for w in r.rows.windows(2) {
            assert_eq!(w[1].angles[0], 0.0);
            assert_eq!(w[1].angles[2], 0.0);
            let (l0, l1) = (w[0].angles[1], w[1].angles[1]);
            assert!((l1 - l0).abs() < 0.5);
            for k in 1..8 {
                let pole = -(k as f64) * FRAC_PI_2;
                if l0 > pole && l1 <= pole {
                    crossings.push((k, w[1].t));
                }
            }
            // Through the branch changes the quaternion of the angles is the state's, sign included.
            let qa = quaternion_of_angles(w[1].angles[0], w[1].angles[1], w[1].angles[2]);
            assert!(qdiff(qa, quat(&w[1].y)) < 1e-12, "q at t = {}", w[1].t);
        }
        println!("steer from rest 10 s: lean passes -k pi/2 at {crossings:?}; {} exact-pass steps", r.exact_passes);
        let ks: Vec<i32> = crossings.iter().map(|c| c.0).collect();
        assert!(
            ks.len() >= 4 && ks.windows(2).all(|w| w[1] == w[0] + 1),
            "the lean turns -pi/2, -pi, -3pi/2, -2pi in turn: {ks:?}"
        );
    }
    // The two integrators agree on the lean (RK4 1 ms vs dopri5 1e-10).
    let e = a.rows.iter().zip(&b.rows).map(|(x, y)| (x.angles[1] - y.angles[1]).abs()).fold(0.0, f64::max);
    println!("lean, RK4 1 ms vs dopri5: {e:.2e}");
    assert!(e < 1e-6);
}

#[test]
fn near_pass_follows_the_euler_coordinate_solution() {
    // A turning point 1e-3 from vertical, moving past the pole at ω_n = 1 rad/s;
    // run today's plant 1 s from there, reverse it, and run both formulations
    // 2 s from the reversed state: the pass is at t = 1 s.
    let p = Params::default();
    let lean0 = FRAC_PI_2 - 1e-3;
    let tp = InitialConditions {
        lean0,
        spin0: 0.3,
        swing0: 0.2,
        tilt0: 0.4,
        heading_rate0: 1.0 / lean0.cos(),
        spin_rate0: 2.0 - lean0.tan(),
        swing_rate0: 0.5 - lean0.tan(),
        ..Default::default()
    };
    let mut old = Plant::new(p, tp, SolverSettings::dopri5(1e-12, 1e-12)).unwrap();
    for _ in 0..100 {
        old.step(0.01, Inputs::default()).unwrap();
    }
    let s = *old.state();
    let rev = State {
        lean_rate: -s.lean_rate,
        spin_rate: -s.spin_rate,
        heading_rate: -s.heading_rate,
        swing_rate: -s.swing_rate,
        tilt_rate: -s.tilt_rate,
        ..s
    };
    let mut old = Plant::new(p, InitialConditions::from_state(&rev), SolverSettings::dopri5(1e-12, 1e-12)).unwrap();
    let y0 = from_chart(&rev.to_array());
    let tr = EulerTracker::new(rev.heading, rev.lean, rev.spin);
    let r = run(
        &held(QuatModel::new(p), Inputs::default()),
        &Method::Dopri5(Dopri5::with_tolerances(1e-12, 1e-12)),
        y0,
        tr,
        2.0,
        0.01,
    );
    let mut worst: f64 = 0.0;
    let mut worst_free: f64 = 0.0;
    for (k, row) in r.rows.iter().enumerate() {
        if k > 0 {
            old.step(0.01, Inputs::default()).unwrap();
        }
        let o = old.outputs();
        for (i, v) in [o.heading, o.lean, o.spin].iter().enumerate() {
            worst = worst.max((row.angles[i] - v).abs());
        }
        let q = quat(&row.y);
        worst_free = worst_free.max(qdiff(q, [o.q_w, o.q_x, o.q_y, o.q_z]));
    }
    let swing = r.rows[101].angles[0] - r.rows[99].angles[0];
    println!(
        "near pass (min |m_h| {:.3e} at t = {:.5} s): heading moves {swing:.4} rad over t = 1 -+ 0.01 s; \
         tracked angles vs today's Euler-coordinate solution {worst:.2e}, quaternions {worst_free:.2e}",
        r.min_mh, r.t_min_mh
    );
    assert!((r.min_mh - 1e-3).abs() < 1e-5 && r.exact_passes == 0);
    // Passing at 1e-3 from the pole at 1 rad/s, ±10 ms sees π − 2·atan(0.1) = 2.94 rad.
    assert!((swing.abs() - PI).abs() < 0.25, "heading swings by about pi");
    assert!(worst < 1e-6, "tracked vs Euler coordinates {worst:e}");
    assert!(worst_free < 1e-9);
}

#[test]
fn a_start_on_the_pole_picks_the_branch_the_motion_goes_to() {
    let model = QuatModel::new(Params::default());
    for (lean0, lean_rate0) in [(FRAC_PI_2, 1.0), (FRAC_PI_2, -1.0), (-FRAC_PI_2, 1.0), (-FRAC_PI_2, -1.0)] {
        let ic = InitialConditions { lean0, lean_rate0, heading0: 0.7, spin0: -0.2, ..Default::default() };
        let (y0, tr) = start(&ic);
        let r = run(&held(model, Inputs::default()), &dopri(), y0, tr, 0.05, 0.01);
        let row = &r.rows[1];
        println!("lean0 {lean0:+.4}, lean_rate0 {lean_rate0:+}: after 10 ms (heading, lean, spin) = {:?}", row.angles);
        // Lean moves on continuously from lean0 in the direction of lean_rate0; heading stays.
        assert!(((row.angles[1] - lean0) - 0.01 * lean_rate0).abs() < 1e-3, "{:?}", row.angles);
        assert!((row.angles[0] - 0.7).abs() < 1e-3 && (row.angles[2] + 0.2).abs() < 1e-3);
        let qa = quaternion_of_angles(row.angles[0], row.angles[1], row.angles[2]);
        assert!(qdiff(qa, quat(&row.y)) < 1e-12);
        assert_eq!(r.rows[0].rates[0], 0.0);
    }
}

#[test]
fn random_torque_sweeps_keep_the_quaternion_of_the_angles() {
    // From rest, random constant torques within ±3 N·m, 20 s.
    let model = QuatModel::new(Params::default());
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut unit = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..8 {
        let inp = Inputs::new(6.0 * unit() - 3.0, 6.0 * unit() - 3.0);
        let (y0, tr) = start(&InitialConditions::default());
        let r = run(&held(model, inp), &dopri(), y0, tr, 20.0, 0.01);
        let e0 = model.energy(&y0);
        let mut worst_q: f64 = 0.0;
        let mut worst_e: f64 = 0.0;
        for row in &r.rows {
            let qa = quaternion_of_angles(row.angles[0], row.angles[1], row.angles[2]);
            let rr = rotation(quat(&row.y));
            let mh = rr[0][1].hypot(rr[1][1]);
            let e = qdiff(qa, quat(&row.y));
            // To rounding, amplified only next to the pole (angles there are ill-conditioned).
            assert!(e < 1e-12 + 1e-15 / mh, "t = {}: {e:e} at |m_h| {mh:e}", row.t);
            worst_q = worst_q.max(e);
            let w = inp.tau_drive * (row.y[6] - y0[6]) + inp.tau_steer * (row.y[7] - y0[7]);
            worst_e = worst_e.max((model.energy(&row.y) - e0 - w).abs() / (e0.abs() + w.abs()));
            assert!(row.rates.iter().all(|v| v.is_finite()));
        }
        println!(
            "torques ({:+.3}, {:+.3}) 20 s: {} steps, min |m_h| {:.2e}, {} exact passes, {} tracker evaluations; \
             quaternion of the angles vs the state {worst_q:.2e}; energy balance {worst_e:.2e}",
            inp.tau_drive, inp.tau_steer, r.steps, r.min_mh, r.exact_passes, r.evaluations
        );
        assert!(worst_e < 1e-8);
        let _ = omega;
    }
}

#[test]
fn the_tracker_history_is_serializable() {
    let t = EulerTracker::new(1.0e3, -7.5, 3.25);
    let b = t.to_bytes();
    assert_eq!(b.len(), TRACKER_LEN);
    assert_eq!(EulerTracker::from_bytes(&b).unwrap(), t);
    let on_pole = EulerTracker::new(0.7, FRAC_PI_2, 0.1);
    assert!(on_pole.pending());
    assert_eq!(EulerTracker::from_bytes(&on_pole.to_bytes()).unwrap(), on_pole);
    let inv = EulerTracker::new(0.0, 2.0, 0.0);
    assert!(inv.inverted() && EulerTracker::from_bytes(&inv.to_bytes()).unwrap().inverted());
    assert_eq!(EulerTracker::from_bytes(&b[..10]), Err(TrackerBytesError::Length { got: 10 }));
    let mut bad = b;
    bad[0] = b'X';
    assert_eq!(EulerTracker::from_bytes(&bad), Err(TrackerBytesError::Magic));
    let mut bad = b;
    bad[4] = 9;
    assert_eq!(EulerTracker::from_bytes(&bad), Err(TrackerBytesError::Version(9)));
    let mut bad = b;
    bad[8] = 4;
    assert_eq!(EulerTracker::from_bytes(&bad), Err(TrackerBytesError::Flags(4)));
    let mut bad = b;
    bad[12..20].copy_from_slice(&f64::NAN.to_le_bytes());
    assert_eq!(EulerTracker::from_bytes(&bad), Err(TrackerBytesError::NonFinite));
    // Through serde too (TOML text).
    let text = toml::to_string(&t).unwrap();
    assert_eq!(toml::from_str::<EulerTracker>(&text).unwrap(), t);

    // A run through the pole restored from the bytes mid-way continues bit for bit.
    let model = QuatModel::new(Params::default());
    let inp = Inputs::new(0.0, 1.0);
    let (y0, tr) = start(&InitialConditions::default());
    let whole = run(&held(model, inp), &Method::Rk4(1e-3), y0, tr, 6.0, 0.5);
    let half = run(&held(model, inp), &Method::Rk4(1e-3), y0, tr, 3.0, 0.5);
    let last = half.rows.last().unwrap();
    let restored = EulerTracker::from_bytes(&last.tracker.to_bytes()).unwrap();
    let rest = run(&held(model, inp), &Method::Rk4(1e-3), last.y, restored, 3.0, 0.5);
    assert_eq!(whole.rows.last().unwrap().angles, rest.rows.last().unwrap().angles);
}

/// y' = A y: a rotation at rate 3 with decay 0.5, in 3 components.
struct Linear;
#[derive(Debug, thiserror::Error)]
#[error("never")]
struct Never;
impl OdeSystem<3> for Linear {
    type Error = Never;
    fn rhs(&self, y: &[f64; 3]) -> Result<[f64; 3], Never> {
        Ok([-0.5 * y[0] - 3.0 * y[1], 3.0 * y[0] - 0.5 * y[1], -0.2 * y[2]])
    }
}
fn exact(t: f64) -> [f64; 3] {
    let e = (-0.5 * t).exp();
    [e * (3.0 * t).cos(), e * (3.0 * t).sin(), (-0.2 * t).exp()]
}

#[test]
fn dense_outputs_have_their_orders() {
    // Largest interpolation error at interior points of one step from the exact
    // solution, for h and h/2: the local error of a p-th order interpolant is O(h^(p+1)).
    let err = |dopri: bool, h: f64| {
        let y0 = exact(0.2);
        let mut y = y0;
        let mut dense: Option<Dense<3>> = None;
        if dopri {
            let s = Dopri5 { rtol: 1.0, atol: 1.0, h_max: h, h_min: 1e-12, max_steps: 10 };
            let mut mem = Dopri5Memory { h_next: h, ..Default::default() };
            s.integrate(&Linear, &mut mem, 0.2, h, &mut y, |d| dense = Some(*d)).unwrap();
        } else {
            ode::rk4(&Linear, h, 0.2, h, &mut y, |d| dense = Some(*d)).unwrap();
        }
        let d = dense.unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..10 {
            let t = 0.2 + h * k as f64 / 10.0;
            let (a, b) = (d.eval(t), exact(t));
            worst = worst.max((0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max));
        }
        // The ends are the step's own values and derivatives.
        assert_eq!(d.eval(0.2), y0);
        worst
    };
    let (d1, d2) = (err(true, 0.04), err(true, 0.02));
    let (h1, h2) = (err(false, 0.04), err(false, 0.02));
    println!(
        "dense output error ratio for h -> h/2: dopri5 {:.1} (order 4: 32), Hermite after RK4 {:.1} (order 3: 16)",
        d1 / d2,
        h1 / h2
    );
    assert!(d1 / d2 > 26.0 && d1 / d2 < 40.0);
    assert!(h1 / h2 > 13.0 && h1 / h2 < 20.0);
    let _ = Dopri5::default();
}
