//! Exact derivatives of the chart-free model:
//!
//! * the generic equations on f64 are bit-identical to the f64-only code
//!   they replaced (kept verbatim in `benches/base/model.rs`);
//! * forward products (dual numbers) agree with central finite differences
//!   of the f64 functions to 1e-6 relative, at random regular states and
//!   inputs and at axle-vertical ones (state derivatives and every
//!   chart-free output);
//! * the full Jacobians' columns are the forward products, and the adjoint
//!   product agrees with the forward one to rounding;
//! * the linearisation at rest: an equilibrium, whose A has the pendulum's
//!   two small-oscillation frequencies, checked against a hand calculation
//!   (below), and nothing else but zero eigenvalues (no norm mode);
//! * the sensitivity of one RK4 step along straight rolling (a steady
//!   motion) against central differences of the library's own RK4 step, in
//!   full and in minimal coordinates, and against exp(A·h) of the
//!   linearisation there (which checks the error-state convention of A).

#![allow(clippy::needless_range_loop)] // row/column loops over matrices read as the formulas

#[path = "../benches/base/model.rs"]
mod base;

use nalgebra::SMatrix;
use spherebot_plant::chartfree::ad::{boxminus, boxplus, rk4_step_sensitivity, MatA, N_MIN};
use spherebot_plant::chartfree::model::{from_chart, from_initial, QState, N_OUTPUTS, N_QSTATES};
use spherebot_plant::chartfree::{ode, HeldInputs, QuatModel};
use spherebot_plant::{InitialConditions, Inputs, Params};
use std::f64::consts::FRAC_PI_2;

/// A small deterministic generator (xorshift64*), uniform in [lo, hi).
struct Rng(u64);

impl Rng {
    fn next(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// A random chart state (X, Y, u, v, φ, α, β, rates) with lean `lean`
/// (None: a regular lean in (−1.2, 1.2)), mapped to the chart-free state
/// with its quaternion scaled off unit length (the model is homogeneous in
/// q), and random inputs.
fn random_point(rng: &mut Rng, lean: Option<f64>) -> (QState, Inputs) {
    let mut c = [0.0; 12];
    for v in c.iter_mut() {
        *v = rng.next(-2.0, 2.0);
    }
    c[2] = lean.unwrap_or_else(|| rng.next(-1.2, 1.2));
    c[6] = rng.next(-1.0, 1.0);
    let mut y = from_chart(&c);
    let s = rng.next(0.8, 1.25);
    for v in &mut y[2..6] {
        *v *= s;
    }
    (y, Inputs::new(rng.next(-2.0, 2.0), rng.next(-2.0, 2.0)))
}

fn random_dir<const N: usize>(rng: &mut Rng) -> [f64; N] {
    let mut d = [0.0; N];
    for v in d.iter_mut() {
        *v = rng.next(-1.0, 1.0);
    }
    d
}

/// (ẏ, outputs) of the f64 library.
fn eval(m: &QuatModel, y: &QState, u: Inputs) -> (QState, [f64; N_OUTPUTS]) {
    let (yd, o) = m.derivative_and_outputs(y, u).unwrap();
    (yd, o.to_array())
}

/// Central difference of (ẏ, outputs) along (dy, du), step t.
fn central(m: &QuatModel, y: &QState, u: Inputs, dy: &QState, du: &[f64; 2], t: f64) -> (QState, [f64; N_OUTPUTS]) {
    let at = |s: f64| {
        let mut yy = *y;
        for i in 0..N_QSTATES {
            yy[i] += s * dy[i];
        }
        eval(m, &yy, Inputs::new(u.tau_drive + s * du[0], u.tau_steer + s * du[1]))
    };
    let (p, q) = (at(t), at(-t));
    let mut a = [0.0; N_QSTATES];
    let mut b = [0.0; N_OUTPUTS];
    for i in 0..N_QSTATES {
        a[i] = (p.0[i] - q.0[i]) / (2.0 * t);
    }
    for i in 0..N_OUTPUTS {
        b[i] = (p.1[i] - q.1[i]) / (2.0 * t);
    }
    (a, b)
}

/// The largest error of `ad` against `fd` relative to max(|ad|, |fd|),
/// with a floor of 1e-3 times the group's largest |value| (only the
/// finite differences' own rounding, ~1e-11 of that, lives below it).
fn rel_err(ad: &[f64], fd: &[f64], values: &[f64]) -> f64 {
    let floor = 1e-3 * values.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    ad.iter().zip(fd).map(|(a, f)| (a - f).abs() / a.abs().max(f.abs()).max(floor)).fold(0.0, f64::max)
}

#[test]
fn generic_f64_path_is_bit_identical_to_the_f64_only_code() {
    // Guards the refactoring itself: one set of generic equations must give
    // the plant exactly today's numbers (regular, axle-vertical and the
    // rest state, off-unit quaternions included).
    let p = Params::default();
    let (new, old) = (QuatModel::new(p), base::QuatModel::new(p));
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut points = vec![(from_initial(&InitialConditions::default()), Inputs::default())];
    for k in 0..2000 {
        points.push(random_point(&mut rng, if k % 4 == 0 { Some(FRAC_PI_2) } else { None }));
    }
    for (y, u) in points {
        assert_eq!(new.derivative(&y, u).unwrap().map(f64::to_bits), old.derivative(&y, u).unwrap().map(f64::to_bits));
        let (a, b) = (new.derivative_and_outputs(&y, u).unwrap(), old.derivative_and_outputs(&y, u).unwrap());
        assert_eq!(a.0.map(f64::to_bits), b.0.map(f64::to_bits));
        let (oa, ob) = (a.1.to_array(), b.1);
        let ob = [
            ob.x,
            ob.y,
            ob.vx,
            ob.vy,
            ob.q_w,
            ob.q_x,
            ob.q_y,
            ob.q_z,
            ob.pendulum_x,
            ob.pendulum_y,
            ob.pendulum_z,
            ob.energy,
            ob.contact_fx,
            ob.contact_fy,
            ob.contact_fz,
            ob.tilt,
            ob.tilt_rate,
            ob.drive_angle,
            ob.drive_rate,
            ob.shell_wx,
            ob.shell_wy,
            ob.shell_wz,
            ob.imu_wx,
            ob.imu_wy,
            ob.imu_wz,
            ob.imu_ax,
            ob.imu_ay,
            ob.imu_az,
        ];
        assert_eq!(oa.map(f64::to_bits), ob.map(f64::to_bits));
        assert_eq!(new.energy(&y).to_bits(), old.energy(&y).to_bits());
        assert_eq!(new.speeds_dot(&y, u).unwrap().map(f64::to_bits), old.speeds_dot(&y, u).unwrap().map(f64::to_bits));
        assert_eq!(new.mass_matrix(&y), old.mass_matrix(&y));
        assert_eq!(new.pendulum_position(&y).map(f64::to_bits), old.pendulum_position(&y).map(f64::to_bits));
    }
}

fn check_against_fd(lean: Option<f64>, seed: u64, label: &str) {
    let m = QuatModel::new(Params::default());
    let mut rng = Rng(seed);
    let mut worst: (f64, f64) = (0.0, 0.0);
    for _ in 0..40 {
        let (y, u) = random_point(&mut rng, lean);
        let (yd, out) = eval(&m, &y, u);
        // A random direction in (state, input), and every unit direction.
        let mut dirs: Vec<(QState, [f64; 2])> = vec![(random_dir(&mut rng), random_dir(&mut rng))];
        for k in 0..N_QSTATES + 2 {
            let mut d = ([0.0; N_QSTATES], [0.0; 2]);
            if k < N_QSTATES {
                d.0[k] = 1.0;
            } else {
                d.1[k - N_QSTATES] = 1.0;
            }
            dirs.push(d);
        }
        for (dy, du) in dirs {
            let (ja, jb) = m.jvp(&y, u, &dy, &du).unwrap();
            let (fa, fb) = central(&m, &y, u, &dy, &du, 1e-5);
            let (ea, eb) = (rel_err(&ja, &fa, &yd), rel_err(&jb, &fb, &out));
            worst = (worst.0.max(ea), worst.1.max(eb));
            assert!(ea < 1e-6, "{label}: state derivative, error {ea:e} at {y:?}, {u:?} along {dy:?}, {du:?}");
            assert!(eb < 1e-6, "{label}: outputs, error {eb:e} at {y:?}, {u:?} along {dy:?}, {du:?}");
            // The derivative-only product is the same numbers.
            let (yd2, jd) = m.derivative_jvp(&y, u, &dy, &du).unwrap();
            assert_eq!(yd2, yd);
            assert_eq!(jd, ja);
        }
    }
    println!(
        "{label}: largest relative error of AD against central differences: state derivative {:.2e}, outputs {:.2e}",
        worst.0, worst.1
    );
}

#[test]
fn directional_derivatives_match_central_differences_in_regular_configurations() {
    check_against_fd(None, 0x9e37_79b9_7f4a_7c15, "regular");
}

#[test]
fn directional_derivatives_match_central_differences_with_the_axle_vertical() {
    check_against_fd(Some(FRAC_PI_2), 0xdead_beef_cafe_f00d, "axle vertical (lean = pi/2)");
    check_against_fd(Some(-FRAC_PI_2), 0x0bad_cafe_1234_5678, "axle vertical (lean = -pi/2)");
}

#[test]
fn jacobian_columns_are_the_forward_products_and_the_adjoint_agrees() {
    let m = QuatModel::new(Params::default());
    let mut rng = Rng(42);
    for k in 0..50 {
        let (y, u) = random_point(&mut rng, if k % 5 == 0 { Some(FRAC_PI_2) } else { None });
        let j = m.jacobians(&y, u).unwrap();
        let (yd, out) = eval(&m, &y, u);
        assert_eq!(j.state_dot, yd);
        assert_eq!(j.outputs, out);
        // Each column, bit for bit the Dual<1> product along the unit vector.
        for c in 0..N_QSTATES + 2 {
            let mut dy = [0.0; N_QSTATES];
            let mut du = [0.0; 2];
            if c < N_QSTATES {
                dy[c] = 1.0;
            } else {
                du[c - N_QSTATES] = 1.0;
            }
            let (a, b) = m.jvp(&y, u, &dy, &du).unwrap();
            for i in 0..N_QSTATES {
                let v = if c < N_QSTATES { j.fx[(i, c)] } else { j.fu[(i, c - N_QSTATES)] };
                assert_eq!(v.to_bits(), a[i].to_bits());
            }
            for i in 0..N_OUTPUTS {
                let v = if c < N_QSTATES { j.gx[(i, c)] } else { j.gu[(i, c - N_QSTATES)] };
                assert_eq!(v.to_bits(), b[i].to_bits());
            }
        }
        // wᵀ (J v) against (wᵀ J) v at random w, v.
        let (dy, du): (QState, [f64; 2]) = (random_dir(&mut rng), random_dir(&mut rng));
        let (wy, wo): (QState, [f64; N_OUTPUTS]) = (random_dir(&mut rng), random_dir(&mut rng));
        let (a, b) = m.jvp(&y, u, &dy, &du).unwrap();
        let fwd: f64 =
            wy.iter().zip(&a).map(|(w, v)| w * v).sum::<f64>() + wo.iter().zip(&b).map(|(w, v)| w * v).sum::<f64>();
        let (gy, gu) = m.vjp(&y, u, &wy, &wo).unwrap();
        let adj: f64 = gy.iter().zip(&dy).map(|(g, d)| g * d).sum::<f64>() + gu[0] * du[0] + gu[1] * du[1];
        let scale: f64 = wy.iter().zip(&a).map(|(w, v)| (w * v).abs()).sum::<f64>()
            + wo.iter().zip(&b).map(|(w, v)| (w * v).abs()).sum::<f64>();
        assert!((fwd - adj).abs() <= 1e-13 * scale, "adjoint {adj} vs forward {fwd} (scale {scale})");
    }
}

/// The hand calculation of the two small-oscillation frequencies at rest.
///
/// Drive plane (swing about the axle, world y at rest): the shell's rolling
/// angle θ (v_C = R θ̇ e_x) and the gimbal + pendulum angle α about the axle
/// (the pendulum's centre of mass at C + Ry(α)(0, 0, −l), velocity −l α̇ e_x):
/// T = ½ [((m_c + m_p) R² + I_s) θ̇² − 2 m_p R l θ̇ α̇ + (I_gy + I_py + m_p l²) α̇²],
/// V = ½ m_p g l α². θ is cyclic, so ω² = m_p g l / (M_αα − M_θα²/M_θθ).
///
/// Tilt plane (about the gimbal's x axis, world x at rest): shell and
/// gimbal roll together by u (v_C = −R u̇ e_y) and the pendulum's absolute
/// angle ψ = u + β (centre of mass velocity l ψ̇ e_y):
/// T = ½ [(m_c R² + I_s + I_gx + m_p R²) u̇² − 2 m_p R l u̇ ψ̇ + (I_px + m_p l²) ψ̇²],
/// V = ½ m_p g l ψ². Here m_c = m_shell + m_gimbal (both centred at C).
fn hand_frequencies(p: &Params) -> (f64, f64) {
    let (mc, mp, r, l) = (p.m_shell + p.m_gimbal, p.m_pendulum, p.R, p.l);
    let k = mp * p.g * l;
    let c = mp * r * l;
    let drive = k / (p.I_gimbal_y + p.I_pendulum_y + mp * l * l - c * c / ((mc + mp) * r * r + p.I_shell));
    let tilt = k / (p.I_pendulum_x + mp * l * l - c * c / ((mc + mp) * r * r + p.I_shell + p.I_gimbal_x));
    (drive.sqrt(), tilt.sqrt())
}

#[test]
fn linearisation_at_rest_has_the_pendulum_modes_and_no_norm_mode() {
    let mut odd = Params {
        I_gimbal_x: 0.07,
        I_gimbal_y: 0.13,
        I_pendulum_x: 0.05,
        I_pendulum_y: 0.11,
        l: 0.12,
        ..Params::default()
    };
    odd.I_pendulum_z = 0.09;
    odd.validate().unwrap();
    for p in [Params::default(), odd] {
        let m = QuatModel::new(p);
        let y = from_initial(&InitialConditions::default());
        let yd = m.derivative(&y, Inputs::default()).unwrap();
        assert!(yd.iter().all(|v| v.abs() < 1e-12), "not an equilibrium: {yd:?}");
        let (a, b, c, d) = m.linearize(&y, Inputs::default()).unwrap();
        // Kinematics: δθ̇ = δω, ẋ = R ω_y, ẏ = −R ω_x.
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(a[(2 + i, 7 + j)], if i == j { 1.0 } else { 0.0 });
            }
        }
        assert_eq!((a[(0, 8)], a[(1, 7)]), (p.R, -p.R));
        let (wd, wt) = hand_frequencies(&p);
        let mut ev: Vec<(f64, f64)> = a.complex_eigenvalues().iter().map(|e| (e.re, e.im)).collect();
        ev.sort_by(|x, y| y.1.abs().partial_cmp(&x.1.abs()).unwrap());
        let mut im: Vec<f64> = ev[..4].iter().map(|e| e.1.abs()).collect();
        im.sort_by(|x, y| x.partial_cmp(y).unwrap());
        let mut want = [wd, wd, wt, wt];
        want.sort_by(|x, y| x.partial_cmp(y).unwrap());
        println!(
            "at rest: pendulum modes {:.9} and {:.9} rad/s; hand calculation drive {wd:.9}, tilt {wt:.9} rad/s",
            im[0], im[2]
        );
        for (g, w) in im.iter().zip(want) {
            assert!((g - w).abs() < 1e-9 * w, "frequency {g} vs hand {w}");
        }
        for e in &ev[..4] {
            assert!(e.0.abs() < 1e-9, "undamped mode with real part {}", e.0);
        }
        // The other 8 eigenvalues are 0 (free rolling, heading, position):
        // no spurious mode of the representation.
        for e in &ev[4..] {
            assert!(e.0.hypot(e.1) < 1e-6, "unexpected eigenvalue {e:?}");
        }
        // At rest the inputs act on the accelerations only, the outputs
        // include the states themselves.
        assert!(b.rows(0, 7).iter().all(|v| *v == 0.0));
        assert!(b[(10, 0)] > 0.0 && b[(11, 1)] > 0.0);
        assert_eq!(c[(0, 0)], 1.0);
        assert!(d.rows(0, 12).iter().all(|v| *v == 0.0)); // x, y, vx, vy, q, pendulum position: no direct feedthrough
    }
}

/// Straight rolling along x at 2 rad/s about the horizontal axle, the
/// pendulum hanging vertically: the centre moves, the shell spins, nothing
/// accelerates (no damping in the default parameters, no torque).
fn straight_rolling() -> QState {
    from_chart(&[0.3, -0.1, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
}

fn step(m: &QuatModel, y: &QState, u: Inputs, dt: f64, h: f64) -> QState {
    let mut yy = *y;
    ode::rk4(&HeldInputs::new(*m, u), h, 0.0, dt, &mut yy, |_| {}).unwrap();
    yy
}

fn expm(a: &MatA) -> MatA {
    // Taylor series; ‖A h‖ is small here.
    let mut term = MatA::identity();
    let mut sum = MatA::identity();
    for k in 1..30 {
        term = term * a / k as f64;
        sum += term;
    }
    sum
}

fn check_step(m: &QuatModel, y: &QState, u: Inputs, dt: f64, h: f64, label: &str) -> f64 {
    let s = rk4_step_sensitivity(m, y, u, dt, h).unwrap();
    assert_eq!(
        s.y1.map(f64::to_bits),
        step(m, y, u, dt, h).map(f64::to_bits),
        "{label}: the differentiated step is not the library's"
    );
    let t = 1e-6;
    let mut worst = 0.0f64;
    // Full coordinates.
    for j in 0..N_QSTATES + 2 {
        let at = |sg: f64| {
            let mut yy = *y;
            let mut uu = u;
            match j {
                j if j < N_QSTATES => yy[j] += sg * t,
                13 => uu.tau_drive += sg * t,
                _ => uu.tau_steer += sg * t,
            }
            step(m, &yy, uu, dt, h)
        };
        let (p, q) = (at(1.0), at(-1.0));
        let fd: Vec<f64> = (0..N_QSTATES).map(|i| (p[i] - q[i]) / (2.0 * t)).collect();
        let ad: Vec<f64> =
            (0..N_QSTATES).map(|i| if j < N_QSTATES { s.phi[(i, j)] } else { s.gamma[(i, j - N_QSTATES)] }).collect();
        let e = rel_err(&ad, &fd, &[1.0]);
        worst = worst.max(e);
        assert!(e < 1e-6, "{label}: full column {j}: error {e:e}\n{ad:?}\n{fd:?}");
    }
    // Minimal coordinates: y ⊞ ±t e_j, stepped, ⊟ the nominal end.
    for j in 0..N_MIN + 2 {
        let at = |sg: f64| {
            let mut xi = [0.0; N_MIN];
            let mut uu = u;
            match j {
                j if j < N_MIN => xi[j] = sg * t,
                12 => uu.tau_drive += sg * t,
                _ => uu.tau_steer += sg * t,
            }
            boxminus(&step(m, &boxplus(y, &xi), uu, dt, h), &s.y1)
        };
        let (p, q) = (at(1.0), at(-1.0));
        let fd: Vec<f64> = (0..N_MIN).map(|i| (p[i] - q[i]) / (2.0 * t)).collect();
        let ad: Vec<f64> =
            (0..N_MIN).map(|i| if j < N_MIN { s.phi_min[(i, j)] } else { s.gamma_min[(i, j - N_MIN)] }).collect();
        let e = rel_err(&ad, &fd, &[1.0]);
        worst = worst.max(e);
        assert!(e < 1e-6, "{label}: minimal column {j}: error {e:e}\n{ad:?}\n{fd:?}");
    }
    worst
}

#[test]
fn one_step_jacobian_along_straight_rolling_matches_central_differences_and_exp_of_a() {
    let m = QuatModel::new(Params::default());
    let y = straight_rolling();
    let u = Inputs::default();
    let sd = m.speeds_dot(&y, u).unwrap();
    assert!(sd.iter().all(|v| v.abs() < 1e-12), "not a steady motion: {sd:?}");
    let (dt, h) = (0.01, 1e-3);
    let worst = check_step(&m, &y, u, dt, h, "straight rolling");
    // Along this steady motion A (minimal, error-state) is constant, so the
    // step's minimal sensitivity is exp(A·dt) up to RK4's error.
    let (a, b, _, _) = m.linearize(&y, u).unwrap();
    let s = rk4_step_sensitivity(&m, &y, u, dt, h).unwrap();
    let e = expm(&(a * dt));
    let diff = (s.phi_min - e).abs().max();
    // ∫₀^dt exp(A s) ds · B for the inputs.
    let mut term = SMatrix::<f64, N_MIN, N_MIN>::identity() * dt;
    let mut int = term;
    for k in 2..30 {
        term = term * a * dt / k as f64;
        int += term;
    }
    let diff_b = (s.gamma_min - int * b).abs().max();
    println!("straight rolling: step Jacobian vs central differences {worst:.2e}; |Phi_min - exp(A h)| {diff:.2e}, |Gamma_min - int exp(As) B| {diff_b:.2e}");
    assert!(diff < 1e-9, "exp(A dt) differs from the step's sensitivity by {diff:e}");
    assert!(diff_b < 1e-9, "the input sensitivity differs by {diff_b:e}");
}

#[test]
fn one_step_jacobian_at_random_states_matches_central_differences() {
    let m = QuatModel::new(Params::default());
    let mut rng = Rng(7);
    for k in 0..6 {
        let (y, u) = random_point(&mut rng, if k % 3 == 0 { Some(FRAC_PI_2) } else { None });
        check_step(&m, &y, u, 0.01, 2.5e-3, "random state");
    }
}

#[test]
fn boxplus_and_boxminus_are_inverse() {
    let mut rng = Rng(99);
    for _ in 0..100 {
        let (y, _) = random_point(&mut rng, None);
        let xi: [f64; N_MIN] = random_dir(&mut rng);
        let back = boxminus(&boxplus(&y, &xi), &y);
        for i in 0..N_MIN {
            assert!((back[i] - xi[i]).abs() < 1e-12, "{i}: {} vs {}", back[i], xi[i]);
        }
    }
}
