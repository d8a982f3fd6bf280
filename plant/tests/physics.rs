//! Physics checks of the integrated plant: energy conservation, power
//! balance, the rolling constraint, mirror symmetry, RK4 convergence order,
//! sign conventions and the contact force. Every expected value here comes
//! from docs/model.md (formulas written out in the test), never from the plant's
//! own output.

mod common;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use common::{max_abs, sci};
use spherebot_plant::{InitialConditions, Inputs, Model, Params, Plant, SolverSettings, State};

/// Run a plant for `n` steps of `dt`, returning the state array at t = 0, dt, …, n·dt.
fn trajectory(
    params: Params,
    init: InitialConditions,
    solver: SolverSettings,
    inp: Inputs,
    dt: f64,
    n: usize,
) -> Vec<[f64; 12]> {
    let mut plant = Plant::new(params, init, solver).expect("valid plant");
    let mut out = Vec::with_capacity(n + 1);
    out.push(plant.state().to_array());
    for k in 0..n {
        plant.step(dt, inp).unwrap_or_else(|e| panic!("step {k} (t = {}) failed: {e}", plant.time()));
        out.push(plant.state().to_array());
    }
    out
}

fn kinetic(model: &Model, y: &[f64; 12]) -> f64 {
    // E − P, P written from docs/model.md: m_p·g·(z_p − R) with
    // z_p = R + l·(sin u·sin β − cos u·cos α·cos β).
    let p = model.params();
    let zp_minus_r = p.l * (y[2].sin() * y[6].sin() - y[2].cos() * y[5].cos() * y[6].cos());
    model.energy(y) - p.m_pendulum * p.g * zp_minus_r
}

fn energetic_states() -> Vec<(&'static str, InitialConditions)> {
    vec![
        (
            "moderate",
            InitialConditions {
                lean0: 0.4,
                swing0: 0.3,
                tilt0: -0.2,
                lean_rate0: 0.5,
                spin_rate0: 2.0,
                heading_rate0: -0.7,
                swing_rate0: 1.0,
                tilt_rate0: 1.5,
                ..Default::default()
            },
        ),
        (
            "fast tilt and swing",
            InitialConditions {
                lean0: -0.3,
                swing0: 2.0,
                tilt0: 1.0,
                lean_rate0: 0.0,
                spin_rate0: -1.0,
                heading_rate0: 0.5,
                swing_rate0: 8.0,
                tilt_rate0: -10.0,
                ..Default::default()
            },
        ),
        (
            "lean near pi/2",
            InitialConditions {
                lean0: FRAC_PI_2 - 0.08,
                heading0: 0.3,
                spin_rate0: 3.0,
                heading_rate0: 4.0,
                swing_rate0: 0.5,
                ..Default::default()
            },
        ),
        (
            "lean near -pi/2",
            InitialConditions {
                lean0: -(FRAC_PI_2 - 0.02),
                heading0: -1.0,
                spin_rate0: -2.0,
                heading_rate0: 1.0,
                tilt_rate0: 2.0,
                ..Default::default()
            },
        ),
        ("paper-fig3 start, spinning", InitialConditions { lean0: FRAC_PI_4, spin_rate0: 5.0, ..Default::default() }),
    ]
}

// ------------------------------------------------------------------ 2. energy

#[test]
fn energy_is_conserved_with_dopri5() {
    let params = Params::default();
    let model = Model::new(params);
    for (name, init) in energetic_states() {
        let traj = trajectory(params, init, SolverSettings::dopri5(1e-12, 1e-12), Inputs::default(), 0.01, 1000);
        let e0 = model.energy(&traj[0]);
        let t0 = kinetic(&model, &traj[0]);
        let scale = e0.abs().max(t0);
        let drift = traj.iter().map(|y| (model.energy(y) - e0).abs()).fold(0.0, f64::max);
        let min_cos = traj.iter().map(|y| y[2].cos().abs()).fold(1.0, f64::min);
        println!("energy [{name}]: E0 = {e0:.6} J, T0 = {t0:.6} J, max |E - E0| over 10 s = {drift:.3e} ({:.3e} relative), min |cos lean| = {min_cos:.3e}", drift / scale);
        assert!(drift < 1e-9 * scale, "[{name}] energy drift {drift:e} J vs scale {scale}");
        assert!(traj.iter().all(|y| y.iter().all(|v| v.is_finite())));
    }
}

#[test]
fn energy_drift_of_rk4_is_fourth_order() {
    let params = Params::default();
    let model = Model::new(params);
    for (name, init) in energetic_states().into_iter().take(2) {
        let mut drifts = Vec::new();
        for h in [4e-3, 2e-3, 1e-3] {
            let traj = trajectory(params, init, SolverSettings::rk4(h), Inputs::default(), 0.02, 100);
            let e0 = model.energy(&traj[0]);
            drifts.push(traj.iter().map(|y| (model.energy(y) - e0).abs()).fold(0.0, f64::max));
        }
        let r1 = drifts[0] / drifts[1];
        let r2 = drifts[1] / drifts[2];
        println!("rk4 energy drift [{name}] over 2 s at h = 4, 2, 1 ms: {}, ratios {r1:.2}, {r2:.2}", sci(&drifts));
        for r in [r1, r2] {
            assert!((12.0..21.0).contains(&r), "[{name}] drift ratio {r} not ~16: {drifts:?}");
        }
    }
}

// ----------------------------------------------------------- 3. power balance

#[test]
#[allow(clippy::needless_range_loop)] // index loops over the state components read as the formula
fn energy_change_equals_integrated_power() {
    let params = Params { damping_drive: 0.3, damping_steer: 0.2, ..Default::default() };
    let model = Model::new(params);
    let cases = [
        (energetic_states()[0].1, Inputs::new(1.0, 0.5)),
        (energetic_states()[1].1, Inputs::new(-2.0, 1.5)),
        (InitialConditions { lean0: FRAC_PI_4, ..Default::default() }, Inputs::new(1.0, -0.3)),
    ];
    for (k, (init, inp)) in cases.into_iter().enumerate() {
        let h = 5e-4;
        let n = 6000; // 3 s, even number of intervals for Simpson
        let traj = trajectory(params, init, SolverSettings::dopri5(1e-12, 1e-12), inp, h, n);
        let pw: Vec<f64> = traj.iter().map(|y| model.power(y, inp)).collect();
        // Power written from docs/model.md, against the model's.
        for y in &traj {
            let rel = y[8] - y[10];
            let ours = inp.tau_drive * rel + inp.tau_steer * y[11]
                - params.damping_drive * rel * rel
                - params.damping_steer * y[11] * y[11];
            assert!((ours - model.power(y, inp)).abs() <= 1e-12 * (1.0 + ours.abs()));
        }
        let e0 = model.energy(&traj[0]);
        let mut worst: f64 = 0.0;
        let mut integral = 0.0;
        let mut abs_integral = 0.0;
        for j in (0..n).step_by(2) {
            integral += h / 3.0 * (pw[j] + 4.0 * pw[j + 1] + pw[j + 2]);
            abs_integral += h / 3.0 * (pw[j].abs() + 4.0 * pw[j + 1].abs() + pw[j + 2].abs());
            let de = model.energy(&traj[j + 2]) - e0;
            worst = worst.max((de - integral).abs());
        }
        let de = model.energy(&traj[n]) - e0;
        println!("power balance case {k}: E(3) - E(0) = {de:.9} J, integral of power = {integral:.9} J, max mismatch {worst:.3e} J (of {abs_integral:.3} J moved)");
        assert!(worst < 1e-8 * abs_integral.max(1.0), "case {k}: mismatch {worst:e}");
        assert!(abs_integral > 0.1, "case {k}: the test needs real power flow");
    }
}

// ------------------------------------------------------- 4. rolling constraint

#[test]
fn centre_moves_by_rolling_constraint() {
    let params = Params::default();
    let init = energetic_states()[0].1;
    let h = 1e-3;
    let traj = trajectory(params, init, SolverSettings::dopri5(1e-12, 1e-12), Inputs::new(1.0, 0.7), h, 4000);
    let r = params.R;
    let rolling = |y: &[f64; 12]| {
        let (u, phi, ud, vd) = (y[2], y[4], y[7], y[8]);
        [r * (ud * phi.sin() + vd * phi.cos() * u.cos()), r * (-ud * phi.cos() + vd * phi.sin() * u.cos())]
    };
    let mut worst: f64 = 0.0;
    let mut speed: f64 = 0.0;
    for j in 2..traj.len() - 2 {
        for c in 0..2 {
            // Richardson-extrapolated central difference, O(h^4).
            let d1 = (traj[j + 1][c] - traj[j - 1][c]) / (2.0 * h);
            let d2 = (traj[j + 2][c] - traj[j - 2][c]) / (4.0 * h);
            let fd = (4.0 * d1 - d2) / 3.0;
            let v = rolling(&traj[j])[c];
            worst = worst.max((fd - v).abs());
            speed = speed.max(v.abs());
        }
    }
    println!("rolling constraint: max |finite difference - formula| = {worst:.3e} m/s (max speed {speed:.3} m/s)");
    assert!(speed > 0.1);
    assert!(worst < 1e-8 * speed, "rolling velocity mismatch {worst:e}");
}

// ----------------------------------------------------------------- 5. symmetry

#[test]
fn no_lean_no_steer_runs_straight() {
    let params = Params::default();
    for heading0 in [0.0, 0.7, -2.0, PI] {
        let init = InitialConditions { heading0, x0: 1.0, y0: -2.0, spin_rate0: 0.5, ..Default::default() };
        let traj = trajectory(params, init, SolverSettings::default(), Inputs::new(1.5, 0.0), 0.01, 500);
        let (s, c) = heading0.sin_cos();
        let mut worst: f64 = 0.0;
        let mut along: f64 = 0.0;
        for y in &traj {
            let (dx, dy) = (y[0] - 1.0, y[1] + 2.0);
            worst = worst.max((-s * dx + c * dy).abs());
            along = along.max((c * dx + s * dy).abs());
            // Lean, tilt and their rates, and the heading rate stay zero.
            for i in [2, 6, 7, 9, 11] {
                assert!(y[i].abs() < 1e-12, "state {i} = {} at heading0 {heading0}", y[i]);
            }
            assert!((y[4] - heading0).abs() < 1e-12);
        }
        println!("straight run at heading0 = {heading0}: {along:.3} m along, max lateral deviation {worst:.3e} m");
        assert!(along > 0.5);
        assert!(worst < 1e-11, "lateral deviation {worst:e}");
    }
}

/// The reflection Y → −Y maps Rz(φ) → Rz(−φ), Rx(a) → Rx(−a), Ry(a) → Ry(a)
/// (S·R·S with S = diag(1, −1, 1)), so a solution (X, Y, u, v, φ, α, β) maps
/// to (X, −Y, −u, v, −φ, α, −β), with the same for the rates; the diagonal
/// body inertias are mirror symmetric, the drive torque (about the axle, on
/// v and α) is unchanged and the steer torque (on β) changes sign.
#[test]
fn mirror_lean_mirrors_path() {
    let params = Params {
        I_gimbal_x: 0.12,
        I_gimbal_y: 0.08,
        I_gimbal_z: 0.15,
        I_pendulum_x: 0.05,
        I_pendulum_y: 0.09,
        I_pendulum_z: 0.07,
        ..Params::default()
    };
    let flip = [1.0, -1.0, -1.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
    let base = InitialConditions {
        lean0: 0.5,
        swing0: 0.2,
        tilt0: 0.3,
        heading_rate0: 0.4,
        lean_rate0: -0.3,
        spin_rate0: 1.0,
        swing_rate0: 0.2,
        tilt_rate0: 0.6,
        ..Default::default()
    };
    let a0 = base.state().to_array();
    let mut b0 = a0;
    for i in 0..12 {
        b0[i] *= flip[i];
    }
    let mirrored = InitialConditions::from_state(&State::from_array(&b0));
    assert_eq!(mirrored.lean0, -0.5);
    let ta = trajectory(params, base, SolverSettings::default(), Inputs::new(1.0, 0.4), 0.01, 500);
    let tb = trajectory(params, mirrored, SolverSettings::default(), Inputs::new(1.0, -0.4), 0.01, 500);
    let mut worst: f64 = 0.0;
    let mut ymax: f64 = 0.0;
    for (ya, yb) in ta.iter().zip(&tb) {
        for i in 0..12 {
            worst = worst.max((yb[i] - flip[i] * ya[i]).abs() / (1.0 + ya[i].abs()));
        }
        ymax = ymax.max(ya[1].abs());
    }
    println!("mirror symmetry: max |mirrored - reflected| = {worst:.3e} (|y| reaches {ymax:.3} m)");
    assert!(ymax > 0.05, "the path must actually turn");
    assert!(worst < 1e-9, "mirror mismatch {worst:e}");
}

// -------------------------------------------------------------- 6. convergence

#[test]
fn rk4_converges_at_fourth_order() {
    let params = Params::default();
    let init = energetic_states()[0].1;
    let inp = Inputs::new(1.0, 0.5);
    let duration = 2.0;
    let n_chunks = 20;
    let chunk = duration / n_chunks as f64;
    let tight = |max_step| SolverSettings { max_step, ..SolverSettings::dopri5(1e-13, 1e-13) };
    let reference = trajectory(params, init, tight(1e-3), inp, chunk, n_chunks);
    let hs = [4e-3, 2e-3, 1e-3, 5e-4];
    let mut errs = Vec::new();
    for h in hs {
        let traj = trajectory(params, init, SolverSettings::rk4(h), inp, chunk, n_chunks);
        let mut e: f64 = 0.0;
        for (a, b) in traj.iter().zip(&reference) {
            let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
            e = e.max(max_abs(&d));
        }
        errs.push(e);
    }
    // Least-squares slope of log(err) against log(h).
    let xs: Vec<f64> = hs.iter().map(|h| h.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
    let slope = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    println!("rk4 convergence: max state errors at h = 4, 2, 1, 0.5 ms: {}; fitted slope {slope:.3}", sci(&errs));
    // The reference is far more accurate than the smallest RK4 error.
    let looser = trajectory(params, init, tight(5e-4), inp, chunk, n_chunks);
    let mut ref_err: f64 = 0.0;
    for (a, b) in looser.iter().zip(&reference) {
        let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
        ref_err = ref_err.max(max_abs(&d));
    }
    println!(
        "rk4 convergence: reference (dopri5 1e-13, max step 1 ms) vs the same with max step 0.5 ms: {ref_err:.3e}"
    );
    assert!(ref_err < 0.1 * errs[3], "reference not accurate enough: {ref_err:e} vs {errs:?}");
    assert!((3.8..=4.2).contains(&slope), "slope {slope}");
}

// ----------------------------------------------------------- 7. sign conventions

#[test]
fn positive_drive_rolls_forward() {
    let params = Params::default();
    let mut plant = Plant::new(params, InitialConditions::default(), SolverSettings::default()).unwrap();
    plant.step(0.05, Inputs::new(1.0, 0.0)).unwrap();
    let s = *plant.state();
    assert!(s.spin_rate > 0.0, "spin_rate {}", s.spin_rate);
    assert!(s.swing_rate < 0.0, "reaction: swing decreases, swing_rate {}", s.swing_rate);
    assert!(s.x > 0.0, "x {}", s.x);
    plant.step(1.0, Inputs::new(1.0, 0.0)).unwrap();
    let s2 = *plant.state();
    assert!(s2.x > s.x && s2.x > 1e-3, "x {} after 1.05 s", s2.x);
    assert!(s2.y.abs() < 1e-12);
    println!(
        "drive sign: after 0.05 s spin_rate = {:.4} rad/s, x = {:.3e} m; after 1.05 s x = {:.4} m",
        s.spin_rate, s.x, s2.x
    );
}

#[test]
fn positive_steer_tilts_towards_plus_m() {
    let params = Params::default();
    let mut plant = Plant::new(params, InitialConditions::default(), SolverSettings::default()).unwrap();
    let p0 = plant.model().pendulum_position(&plant.state().to_array());
    assert!(p0[1].abs() < 1e-15 && (p0[2] - (params.R - params.l)).abs() < 1e-15);
    plant.step(0.05, Inputs::new(0.0, 1.0)).unwrap();
    let s = *plant.state();
    let p1 = plant.model().pendulum_position(&s.to_array());
    assert!(s.tilt > 0.0 && s.tilt_rate > 0.0, "tilt {} rate {}", s.tilt, s.tilt_rate);
    // Heading 0, lean ~0: B's lateral axis m is +Y.
    assert!(p1[1] > 0.0, "pendulum y {}", p1[1]);
    // Directly from docs/model.md's p = C + l·R_P·(0,0,−1): its m-component is l·(cos u sin β + sin u cos α cos β).
    let m_comp = params.l * (s.lean.cos() * s.tilt.sin() + s.lean.sin() * s.swing.cos() * s.tilt.cos());
    let h_y = p1[1] - s.y;
    let h_x = p1[0] - s.x;
    let along_m = -s.heading.sin() * h_x + s.heading.cos() * h_y;
    assert!((along_m - m_comp).abs() < 1e-12, "{along_m} vs {m_comp}");
    println!(
        "steer sign: after 0.05 s tilt = {:.4e} rad, lean = {:.4e} rad, pendulum y = {:.4e} m",
        s.tilt, s.lean, p1[1]
    );
}

// ------------------------------------------------------------ 8. contact force

#[test]
fn contact_force_at_rest_is_the_weight() {
    for params in
        [Params::default(), Params { m_pendulum: 2.0, m_shell: 3.0, m_gimbal: 1.5, g: 3.7, ..Params::default() }]
    {
        let model = Model::new(params);
        let w = (params.m_shell + params.m_gimbal + params.m_pendulum) * params.g;
        for (heading, swing) in [(0.0, 0.0), (1.2, 0.0), (-0.4, PI)] {
            let y = [0.3, -0.2, 0.0, 0.7, heading, swing, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            let f = model.contact_force(&y, Inputs::default()).unwrap();
            let d = model.derivative(&y, Inputs::default()).unwrap();
            assert!(max_abs(&d) < 1e-12, "rest is an equilibrium: {d:?}");
            assert!(f[0].abs() < 1e-12 && f[1].abs() < 1e-12 && (f[2] - w).abs() < 1e-12 * w, "{f:?} vs weight {w}");
        }
    }
}

#[test]
fn contact_force_is_total_momentum_rate_plus_weight() {
    let params = Params { I_gimbal_x: 0.12, I_gimbal_y: 0.08, I_gimbal_z: 0.15, ..Params::default() };
    let model = Model::new(params);
    let init = energetic_states()[0].1;
    let inp = Inputs::new(1.0, 0.6);
    let h = 2e-3;
    let traj = trajectory(params, init, SolverSettings::dopri5(1e-12, 1e-12), inp, h, 1500);
    let mc = params.m_shell + params.m_gimbal;
    let w = params.total_mass() * params.g;
    // Centres of mass: C = (X, Y, R) for shell and gimbal, p for the pendulum.
    let pos = |y: &[f64; 12]| -> [[f64; 3]; 2] { [[y[0], y[1], params.R], model.pendulum_position(y)] };
    let ps: Vec<[[f64; 3]; 2]> = traj.iter().map(pos).collect();
    let mut worst: f64 = 0.0;
    let mut fz_range = (f64::INFINITY, f64::NEG_INFINITY);
    for j in 2..traj.len() - 2 {
        let f = model.contact_force(&traj[j], inp).unwrap();
        for c in 0..3 {
            let acc = |b: usize| {
                let d1 = (ps[j + 1][b][c] - 2.0 * ps[j][b][c] + ps[j - 1][b][c]) / (h * h);
                let d2 = (ps[j + 2][b][c] - 2.0 * ps[j][b][c] + ps[j - 2][b][c]) / (4.0 * h * h);
                (4.0 * d1 - d2) / 3.0
            };
            let expected = mc * acc(0) + params.m_pendulum * acc(1) + if c == 2 { w } else { 0.0 };
            worst = worst.max((f[c] - expected).abs());
        }
        fz_range = (fz_range.0.min(f[2]), fz_range.1.max(f[2]));
    }
    println!(
        "contact force vs sum m a + W e_z: max |difference| = {worst:.3e} N (weight {w:.2} N, fz in [{:.2}, {:.2}] N)",
        fz_range.0, fz_range.1
    );
    assert!(fz_range.1 - fz_range.0 > 1.0, "the force must vary");
    assert!(worst < 1e-5 * w, "contact force mismatch {worst:e} N");
}

// --------------------------------------------------------- outputs, by docs/model.md

fn rot_x(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}
fn rot_y(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}
fn rot_z(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}
fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    o
}
/// Rotation matrix of a unit Hamilton quaternion (w, x, y, z).
fn quat_matrix(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

#[test]
fn outputs_follow_model_md() {
    let mut rng = common::Rng::new(77);
    for _ in 0..200 {
        let params = common::random_params(&mut rng);
        let model = Model::new(params);
        let mut y = [0.0; 12];
        for (i, v) in y.iter_mut().enumerate() {
            *v = if i == 2 { rng.range(-1.3, 1.3) } else { rng.range(-7.0, 7.0) };
        }
        let inp = Inputs::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let o = model.outputs(&y, inp).unwrap();
        let (u, v, phi, a, b) = (y[2], y[3], y[4], y[5], y[6]);
        let r = params.R;
        // Names map to the right states.
        let named = [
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
        assert_eq!(named, y);
        // Rolling velocity.
        assert!((o.vx - r * (y[7] * phi.sin() + y[8] * phi.cos() * u.cos())).abs() < 1e-12 * (1.0 + o.vx.abs()));
        assert!((o.vy - r * (-y[7] * phi.cos() + y[8] * phi.sin() * u.cos())).abs() < 1e-12 * (1.0 + o.vy.abs()));
        // Pendulum centre of mass p = C + l·R_P·(0, 0, −1).
        let rp = mat_mul(&mat_mul(&mat_mul(&rot_z(phi), &rot_x(u)), &rot_y(a)), &rot_x(b));
        let pp = [y[0] - params.l * rp[0][2], y[1] - params.l * rp[1][2], r - params.l * rp[2][2]];
        for (got, want) in [o.pendulum_x, o.pendulum_y, o.pendulum_z].iter().zip(pp) {
            assert!((got - want).abs() < 1e-12 * (1.0 + want.abs()), "{got} vs {want}");
        }
        let zp = r + params.l * (u.sin() * b.sin() - u.cos() * a.cos() * b.cos());
        assert!((o.pendulum_z - zp).abs() < 1e-13);
        // Shell quaternion: unit, rotates like Rz(φ)Rx(u)Ry(v), and is the
        // product of the half-angle quaternions (checked at the identity pose).
        let q = [o.q_w, o.q_x, o.q_y, o.q_z];
        assert!((common::norm(&q) - 1.0).abs() < 1e-14);
        let rs = mat_mul(&mat_mul(&rot_z(phi), &rot_x(u)), &rot_y(v));
        let rq = quat_matrix(q);
        for i in 0..3 {
            for j in 0..3 {
                assert!((rs[i][j] - rq[i][j]).abs() < 1e-13, "quaternion rotation differs");
            }
        }
        assert_eq!(o.energy, model.energy(&y));
        assert_eq!((o.tau_drive, o.tau_steer), (inp.tau_drive, inp.tau_steer));
        let f = model.contact_force(&y, inp).unwrap();
        assert_eq!([o.contact_fx, o.contact_fy, o.contact_fz], f);
    }
    // Continuity of the quaternion: a full turn of spin gives −q, not q.
    let model = Model::new(Params::default());
    let mut y = [0.0; 12];
    let q0 = model.outputs(&y, Inputs::default()).unwrap();
    y[3] = 2.0 * PI;
    let q1 = model.outputs(&y, Inputs::default()).unwrap();
    assert!((q0.q_w - 1.0).abs() < 1e-15 && (q1.q_w + 1.0).abs() < 1e-15);
}
