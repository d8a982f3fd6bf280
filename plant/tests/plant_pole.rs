//! Issue 8 at the level of the `Plant` (the singularity-free state wired in):
//! steering from rest runs through the pole; invariants hold through it;
//! the defaults are accurate; away from the pole the Euler outputs are the
//! old Euler-angle oracle's.

use std::f64::consts::FRAC_PI_2;

use spherebot_plant::chartfree::ode::Dopri5;
use spherebot_plant::dynamics::HeldOracle;
use spherebot_plant::{InitialConditions, Inputs, Model, Outputs, Params, Plant, Scenario, SolverSettings};

/// Run a plant `t_end` s in steps of `dt`, returning the outputs after every step (t = 0 first).
fn run(init: InitialConditions, inp: Inputs, solver: SolverSettings, t_end: f64, dt: f64) -> Vec<Outputs> {
    let mut p = Plant::new(Params::default(), init, solver).unwrap();
    p.set_inputs(inp).unwrap();
    let n = (t_end / dt).round() as usize;
    let mut out = vec![p.outputs()];
    for k in 0..n {
        p.step(dt, inp).unwrap_or_else(|e| panic!("step {k} (t = {}): {e}", p.time()));
        out.push(p.outputs());
    }
    out
}

/// The chart-free outputs (docs/model.md): smooth everywhere, compared near the pole.
fn chart_free(o: &Outputs) -> Vec<f64> {
    vec![
        o.x,
        o.y,
        o.vx,
        o.vy,
        o.q_w,
        o.q_x,
        o.q_y,
        o.q_z,
        o.pendulum_x,
        o.pendulum_y,
        o.pendulum_z,
        o.energy,
        o.contact_fx,
        o.contact_fy,
        o.contact_fz,
        o.tilt,
        o.tilt_rate,
        o.drive_angle,
        o.drive_rate,
        o.shell_wx,
        o.shell_wy,
        o.shell_wz,
        o.imu_wx,
        o.imu_wy,
        o.imu_wz,
        o.imu_ax,
        o.imu_ay,
        o.imu_az,
    ]
}

fn max_diff(a: &[Outputs], b: &[Outputs], f: impl Fn(&Outputs) -> Vec<f64>) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| f(x).into_iter().zip(f(y)).map(|(u, v)| (u - v).abs()).collect::<Vec<_>>())
        .fold(0.0, f64::max)
}

#[test]
fn steering_from_rest_runs_20_s_through_the_pole() {
    // Issue 8: these stopped with "lean singularity" at 4.08, 2.88, 2.04 and 1.69 s.
    for tau in [0.5, 1.0, 2.0, 3.0] {
        let out = run(InitialConditions::default(), Inputs::new(0.0, tau), SolverSettings::default(), 20.0, 0.01);
        assert!(out.iter().all(|o| o.to_array().iter().all(|v| v.is_finite())), "tau {tau}");
        let min_lean = out.iter().map(|o| o.lean).fold(f64::INFINITY, f64::min);
        assert!(min_lean < -FRAC_PI_2 - 0.1, "tau {tau}: the lean never passed -pi/2 (min {min_lean})");
        // An exact (mirror-symmetric) pass: heading and spin stay 0.
        let h = out.iter().map(|o| o.heading.abs().max(o.spin.abs())).fold(0.0, f64::max);
        assert!(h < 1e-6, "tau {tau}: heading/spin moved by {h}");
    }
}

#[test]
fn random_constant_torques_run_20_s() {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
    };
    for _ in 0..8 {
        let inp = Inputs::new(r(), r());
        let out = run(InitialConditions::default(), inp, SolverSettings::default(), 20.0, 0.05);
        assert!(out.iter().all(|o| o.to_array().iter().all(|v| v.is_finite())), "{inp:?}");
    }
}

/// Energy drift (coast) or energy balance against ∫ power (Simpson, 1 ms
/// steps), the quaternion norm and the rolling constraint along a run.
fn invariants(init: InitialConditions, inp: Inputs, t_end: f64) -> (f64, f64, f64, f64) {
    let dt = 1e-3;
    let mut p = Plant::new(Params::default(), init, SolverSettings::default()).unwrap();
    p.set_inputs(inp).unwrap();
    let m = *p.quat_model();
    let r = p.params().R;
    let e0 = m.energy(p.quat_state());
    let mut pw = vec![m.power(p.quat_state(), inp)];
    let mut es = vec![e0];
    let (mut qn, mut roll, mut min_mh) = (0.0f64, 0.0f64, f64::INFINITY);
    let n = (t_end / dt).round() as usize;
    for _ in 0..n {
        p.step(dt, inp).unwrap();
        let y = p.quat_state();
        es.push(m.energy(y));
        pw.push(m.power(y, inp));
        qn = qn.max(((y[2] * y[2] + y[3] * y[3] + y[4] * y[4] + y[5] * y[5]).sqrt() - 1.0).abs());
        let o = p.outputs();
        // Rolling: v_C = R ω × e_Z, i.e. (vx, vy) = R (ω_y, −ω_x).
        roll = roll.max((o.vx - r * o.shell_wy).abs()).max((o.vy + r * o.shell_wx).abs());
        // |m_h| = |cos lean| from the quaternion: the axle's horizontal length.
        let (w, x, yq, z) = (o.q_w, o.q_x, o.q_y, o.q_z);
        let mx = 2.0 * (x * yq - w * z);
        let my = 1.0 - 2.0 * (x * x + z * z);
        min_mh = min_mh.min(mx.hypot(my));
    }
    // Energy balance at every even step: E(t) − E(0) − ∫ P (composite Simpson).
    let scale = es.iter().map(|e| e.abs()).fold(1e-300, f64::max);
    let (mut integral, mut worst) = (0.0, 0.0f64);
    for k in (2..=n).step_by(2) {
        integral += dt / 3.0 * (pw[k - 2] + 4.0 * pw[k - 1] + pw[k]);
        worst = worst.max((es[k] - e0 - integral).abs() / scale);
    }
    (worst, qn, roll, min_mh)
}

#[test]
fn invariants_through_the_pole_exactly() {
    // lean0 = π/2: the axle starts vertical.
    for (inp, what) in [(Inputs::default(), "coast"), (Inputs::new(0.7, -0.4), "torques")] {
        let init = InitialConditions { lean0: FRAC_PI_2, lean_rate0: 1.0, spin_rate0: 2.0, ..Default::default() };
        let (e, qn, roll, min_mh) = invariants(init, inp, 3.0);
        println!("exact pass, {what}: energy {e:e}, |q| - 1 {qn:e}, rolling {roll:e}, min |m_h| {min_mh:e}");
        let tol = if inp.tau_drive == 0.0 { 1e-9 } else { 1e-8 };
        assert!(e < tol, "{what}: energy balance {e:e}");
        assert!(qn < 1e-14, "{what}: quaternion norm {qn:e}");
        assert!(roll < 1e-14, "{what}: rolling {roll:e}");
    }
    // Steering from rest passes exactly through (heading and spin stay 0).
    let (e, qn, roll, _) = invariants(InitialConditions::default(), Inputs::new(0.0, 1.0), 6.0);
    assert!(e < 1e-8 && qn < 1e-14 && roll < 1e-14, "steer from rest: {e:e} {qn:e} {roll:e}");
}

#[test]
fn invariants_through_a_pass_within_1e_6() {
    // A turning point of the lean 1e-6 rad from the pole (lean_rate 0 there),
    // run forward and, with every rate reversed, backward: together a pass
    // within 1e-6 of the axle vertical. The heading swings by about π there.
    for sign in [1.0, -1.0] {
        let init = InitialConditions {
            lean0: FRAC_PI_2 - 1e-6,
            heading_rate0: sign * 1.0,
            spin_rate0: sign * 2.0,
            ..Default::default()
        };
        for (inp, what) in [(Inputs::default(), "coast"), (Inputs::new(0.5, 0.3), "torques")] {
            let (e, qn, roll, min_mh) = invariants(init, inp, 3.0);
            println!(
                "near pass ({sign}), {what}: energy {e:e}, |q| - 1 {qn:e}, rolling {roll:e}, min |m_h| {min_mh:e}"
            );
            let tol = if inp.tau_drive == 0.0 { 1e-9 } else { 1e-8 };
            assert!(e < tol, "{what}: energy balance {e:e}");
            assert!(qn < 1e-14 && roll < 1e-14, "{what}: {qn:e} {roll:e}");
        }
    }
}

#[test]
fn the_defaults_are_within_1e_6_of_a_far_tighter_run() {
    let tight = SolverSettings::dopri5(1e-13, 1e-13);
    // paper-fig3: every output (far from the pole).
    let sc = Scenario::builtin("paper-fig3").unwrap();
    let inp = Inputs::new(1.0, 0.0);
    let a = run(sc.initial, inp, SolverSettings::default(), 10.0, 0.01);
    let b = run(sc.initial, inp, tight, 10.0, 0.01);
    let d = max_diff(&a, &b, |o| o.to_array().to_vec());
    println!("paper-fig3, defaults vs rtol = atol = 1e-13: {d:e}");
    assert!(d < 1e-6, "{d:e}");
    // steer-from-rest: the chart-free outputs, through the pole.
    let sc = Scenario::builtin("steer-from-rest").unwrap();
    let a = run(sc.initial, Inputs::new(0.0, 1.0), SolverSettings::default(), 10.0, 0.01);
    let b = run(sc.initial, Inputs::new(0.0, 1.0), tight, 10.0, 0.01);
    let d = max_diff(&a, &b, chart_free);
    println!("steer-from-rest chart-free outputs, defaults vs 1e-13: {d:e}");
    assert!(d < 1e-6, "{d:e}");
}

/// The old Euler-angle equations (the oracle) integrated tightly by the
/// generic dopri5, sampled every `dt`.
fn oracle(init: InitialConditions, inp: Inputs, t_end: f64, dt: f64, tol: f64) -> Vec<[f64; 12]> {
    let sys = HeldOracle { model: Model::new(Params::default()), inputs: inp };
    let ode = Dopri5::with_tolerances(tol, tol);
    let mut mem = Default::default();
    let mut y = init.state().to_array();
    let mut out = vec![y];
    let n = (t_end / dt).round() as usize;
    for k in 0..n {
        ode.integrate(&sys, &mut mem, k as f64 * dt, dt, &mut y, |_| {}).unwrap();
        out.push(y);
    }
    out
}

#[test]
fn away_from_the_pole_the_euler_outputs_are_the_old_ones() {
    // paper-fig3 (10 s) and paper-fig4 (its first 20 s: it is chaotic, two
    // exact solutions 1e-9 apart separate to 1e-4 after about 23 s).
    // At the defaults the comparison is with what the old formulation itself
    // gave at the defaults (its own distance from the tight oracle): the new
    // plant may differ by tolerance effects of the same size, no more.
    for (name, t_end) in [("paper-fig3", 10.0), ("paper-fig4", 20.0)] {
        let sc = Scenario::builtin(name).unwrap();
        let inp = match sc.inputs {
            spherebot_plant::InputSchedule::Constant(i) => i,
            _ => unreachable!(),
        };
        let old = oracle(sc.initial, inp, t_end, 0.01, 1e-13);
        let old_default = oracle(sc.initial, inp, t_end, 0.01, 1e-10);
        let old_err = old
            .iter()
            .zip(&old_default)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(u, v)| (u - v).abs()).collect::<Vec<_>>())
            .fold(0.0, f64::max);
        println!("{name}: the old formulation at the defaults vs tight: {old_err:e}");
        for (solver, tol) in
            [(SolverSettings::dopri5(1e-13, 1e-13), 1e-8), (SolverSettings::default(), (3.0 * old_err).max(1e-6))]
        {
            let new = run(sc.initial, inp, solver, t_end, 0.01);
            let mut worst = 0.0f64;
            for (o, y) in new.iter().zip(&old) {
                // Chart order: X, Y, u, v, φ, α, β, u̇, v̇, φ̇, α̇, β̇.
                let chart = [
                    o.x,
                    o.y,
                    o.lean,
                    o.spin,
                    o.heading,
                    o.swing,
                    o.tilt,
                    o.lean_rate,
                    o.spin_rate,
                    o.heading_rate,
                    o.swing_rate,
                    o.tilt_rate,
                ];
                for (a, b) in chart.iter().zip(y) {
                    worst = worst.max((a - b).abs());
                }
            }
            println!("{name}: Euler outputs vs the oracle (dopri5 1e-13), plant rtol {}: {worst:e}", solver.rtol);
            assert!(worst < tol, "{name}, rtol {}: {worst:e}", solver.rtol);
        }
    }
}
