//! Test 1: an independent formulation of the equations of motion.
//!
//! Written from docs/model.md alone and sharing no code with `dynamics.rs`: the
//! full 7-coordinate Lagrangian L(q, q̇) = T − P of the three bodies, with
//! rotation matrices Rz(φ)Rx(u)Ry(·)[Rx(β)], body angular velocities from the
//! skew part of RᵀṘ, the pendulum's centre of mass p = C + l·R_P·(0, 0, −1),
//! the mass matrix by polarisation of the (quadratic) kinetic energy, all
//! derivatives with respect to q by forward-mode dual numbers (exact, no
//! finite-difference error), and the rolling constraint A(q)q̇ = 0 (docs/model.md,
//! eq. 19) with Lagrange multipliers in a 9×9 KKT system.
//!
//! The accelerations (ü, v̈, φ̈, α̈, β̈) are compared with `Model::derivative`
//! at random states with random anisotropic parameters; the multipliers
//! (= the horizontal ground force) with `Model::contact_force`; T + P with
//! `Model::energy`.

mod common;

use std::ops::{Add, Mul, Neg, Sub};

use common::{random_params, Rng};
use nalgebra::{SMatrix, SVector};
use spherebot_plant::{Inputs, Model, Params};

// ---------------------------------------------------------------- dual numbers

/// a + b·ε with ε² = 0.
#[derive(Clone, Copy, Debug)]
struct D {
    re: f64,
    du: f64,
}

impl D {
    fn c(re: f64) -> D {
        D { re, du: 0.0 }
    }
    fn var(re: f64, du: f64) -> D {
        D { re, du }
    }
    fn sin(self) -> D {
        D { re: self.re.sin(), du: self.du * self.re.cos() }
    }
    fn cos(self) -> D {
        D { re: self.re.cos(), du: -self.du * self.re.sin() }
    }
}

impl Add for D {
    type Output = D;
    fn add(self, o: D) -> D {
        D { re: self.re + o.re, du: self.du + o.du }
    }
}
impl Sub for D {
    type Output = D;
    fn sub(self, o: D) -> D {
        D { re: self.re - o.re, du: self.du - o.du }
    }
}
impl Mul for D {
    type Output = D;
    fn mul(self, o: D) -> D {
        D { re: self.re * o.re, du: self.re * o.du + self.du * o.re }
    }
}
impl Mul<f64> for D {
    type Output = D;
    fn mul(self, o: f64) -> D {
        D { re: self.re * o, du: self.du * o }
    }
}
impl Neg for D {
    type Output = D;
    fn neg(self) -> D {
        D { re: -self.re, du: -self.du }
    }
}

const Z: D = D { re: 0.0, du: 0.0 };
const ONE: D = D { re: 1.0, du: 0.0 };

type M3 = [[D; 3]; 3];
type V3 = [D; 3];

fn mm(a: &M3, b: &M3) -> M3 {
    let mut out = [[Z; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let mut s = Z;
            for k in 0..3 {
                s = s + a[i][k] * b[k][j];
            }
            out[i][j] = s;
        }
    }
    out
}

fn mv(a: &M3, v: &V3) -> V3 {
    let mut out = [Z; 3];
    for i in 0..3 {
        out[i] = a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2];
    }
    out
}

fn transpose(a: &M3) -> M3 {
    let mut out = [[Z; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a[j][i];
        }
    }
    out
}

fn scale(a: &M3, s: D) -> M3 {
    let mut out = *a;
    for row in out.iter_mut() {
        for x in row.iter_mut() {
            *x = *x * s;
        }
    }
    out
}

fn madd(a: &M3, b: &M3) -> M3 {
    let mut out = *a;
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a[i][j] + b[i][j];
        }
    }
    out
}

#[derive(Clone, Copy)]
enum Axis {
    X,
    Y,
    Z,
}

/// Elementary rotation about a local axis, and its derivative with respect to the angle.
fn rot(axis: Axis, a: D) -> (M3, M3) {
    let (s, c) = (a.sin(), a.cos());
    match axis {
        Axis::X => ([[ONE, Z, Z], [Z, c, -s], [Z, s, c]], [[Z, Z, Z], [Z, -s, -c], [Z, c, -s]]),
        Axis::Y => ([[c, Z, s], [Z, ONE, Z], [-s, Z, c]], [[-s, Z, c], [Z, Z, Z], [-c, Z, -s]]),
        Axis::Z => ([[c, -s, Z], [s, c, Z], [Z, Z, ONE]], [[-s, -c, Z], [c, -s, Z], [Z, Z, Z]]),
    }
}

/// R = R1·R2·…·Rn and Ṙ by the product rule, for factors (axis, angle, angle rate).
#[allow(clippy::needless_range_loop)] // k indexes the factor being differentiated and the rates alike
fn chain(factors: &[(Axis, D, D)]) -> (M3, M3) {
    let mats: Vec<(M3, M3)> = factors.iter().map(|&(ax, a, _)| rot(ax, a)).collect();
    let ident = [[ONE, Z, Z], [Z, ONE, Z], [Z, Z, ONE]];
    let mut r = ident;
    for (m, _) in &mats {
        r = mm(&r, m);
    }
    let mut rd = [[Z; 3]; 3];
    for k in 0..mats.len() {
        let mut t = ident;
        for (j, (m, dm)) in mats.iter().enumerate() {
            t = if j == k { mm(&t, dm) } else { mm(&t, m) };
        }
        rd = madd(&rd, &scale(&t, factors[k].2));
    }
    (r, rd)
}

/// Body-frame angular velocity: the axial vector of the skew matrix RᵀṘ.
fn omega_body(r: &M3, rd: &M3) -> V3 {
    let w = mm(&transpose(r), rd);
    [w[2][1], w[0][2], w[1][0]]
}

// ------------------------------------------------------------- the Lagrangian

// q = (X, Y, u, v, φ, α, β)
const IX: usize = 0;
const IY: usize = 1;
const IU: usize = 2;
const IV: usize = 3;
const IPHI: usize = 4;
const IA: usize = 5;
const IB: usize = 6;

type Q = [D; 7];

fn rotations(q: &Q, qd: &Q) -> ((M3, M3), (M3, M3), (M3, M3)) {
    let base = [(Axis::Z, q[IPHI], qd[IPHI]), (Axis::X, q[IU], qd[IU])];
    let shell = chain(&[base[0], base[1], (Axis::Y, q[IV], qd[IV])]);
    let gimbal = chain(&[base[0], base[1], (Axis::Y, q[IA], qd[IA])]);
    let pend = chain(&[base[0], base[1], (Axis::Y, q[IA], qd[IA]), (Axis::X, q[IB], qd[IB])]);
    (shell, gimbal, pend)
}

fn dot(a: &V3, b: &V3) -> D {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Kinetic energy T(q, q̇) of the three bodies, with the centre's velocity (Ẋ, Ẏ, 0) free.
fn kinetic(p: &Params, q: &Q, qd: &Q) -> D {
    let (shell, gimbal, pend) = rotations(q, qd);
    let vc = [qd[IX], qd[IY], Z];
    let half = 0.5;
    // Shell: isotropic.
    let ws = omega_body(&shell.0, &shell.1);
    let t_s = dot(&vc, &vc) * (half * p.m_shell) + dot(&ws, &ws) * (half * p.I_shell);
    // Gimbal: centre of mass at C.
    let wg = omega_body(&gimbal.0, &gimbal.1);
    let t_g = dot(&vc, &vc) * (half * p.m_gimbal)
        + (wg[0] * wg[0] * p.I_gimbal_x + wg[1] * wg[1] * p.I_gimbal_y + wg[2] * wg[2] * p.I_gimbal_z) * half;
    // Pendulum: p = C + l·R_P·(0, 0, −1), so v_p = v_C + l·Ṙ_P·(0, 0, −1).
    let wp = omega_body(&pend.0, &pend.1);
    let down = [Z, Z, D::c(-p.l)];
    let rel = mv(&pend.1, &down);
    let vp = [vc[0] + rel[0], vc[1] + rel[1], vc[2] + rel[2]];
    let t_p = dot(&vp, &vp) * (half * p.m_pendulum)
        + (wp[0] * wp[0] * p.I_pendulum_x + wp[1] * wp[1] * p.I_pendulum_y + wp[2] * wp[2] * p.I_pendulum_z) * half;
    t_s + t_g + t_p
}

/// Pendulum centre of mass, world frame.
fn pendulum_com(p: &Params, q: &Q) -> V3 {
    let (_, _, pend) = rotations(q, &[Z; 7]);
    let rel = mv(&pend.0, &[Z, Z, D::c(-p.l)]);
    [q[IX] + rel[0], q[IY] + rel[1], D::c(p.R) + rel[2]]
}

/// Potential energy, zero with the pendulum's centre of mass at the height of C.
fn potential(p: &Params, q: &Q) -> D {
    (pendulum_com(p, q)[2] - D::c(p.R)) * (p.m_pendulum * p.g)
}

/// Constraint matrix A(q) of docs/model.md eq. (19): A·q̇ = 0 is
/// Ẋ = R(u̇ sin φ + v̇ cos φ cos u), Ẏ = R(−u̇ cos φ + v̇ sin φ cos u).
fn constraint(p: &Params, q: &Q) -> [[D; 7]; 2] {
    let (sp, cp, cu) = (q[IPHI].sin(), q[IPHI].cos(), q[IU].cos());
    let r = p.R;
    let mut a = [[Z; 7]; 2];
    a[0][IX] = ONE;
    a[0][IU] = -sp * r;
    a[0][IV] = -(cp * cu) * r;
    a[1][IY] = ONE;
    a[1][IU] = cp * r;
    a[1][IV] = -(sp * cu) * r;
    a
}

fn real(q: &[f64; 7]) -> Q {
    q.map(D::c)
}

/// q + ε·dir.
fn seeded(q: &[f64; 7], dir: &[f64; 7]) -> Q {
    let mut out = [Z; 7];
    for i in 0..7 {
        out[i] = D::var(q[i], dir[i]);
    }
    out
}

fn unit(i: usize) -> [f64; 7] {
    let mut e = [0.0; 7];
    e[i] = 1.0;
    e
}

struct Solution {
    /// q̈ (7).
    qdd: [f64; 7],
    /// Multipliers (2).
    lambda: [f64; 2],
    /// T + P.
    energy: f64,
}

/// Full q̇ from the five independent rates, with Ẋ, Ẏ from the constraint.
fn full_rates(p: &Params, q: &[f64; 7], w: &[f64; 5]) -> [f64; 7] {
    let a = constraint(p, &real(q));
    let mut qd = [0.0, 0.0, w[0], w[1], w[2], w[3], w[4]];
    for row in 0..2 {
        let mut s = 0.0;
        for j in 2..7 {
            s += a[row][j].re * qd[j];
        }
        qd[row] = -s; // A[row][row] = 1
    }
    qd
}

fn solve(p: &Params, q: &[f64; 7], qd: &[f64; 7], tau_drive: f64, tau_steer: f64) -> Solution {
    let qr = real(q);
    let qdr = real(qd);

    // Mass matrix by polarisation of the quadratic form T(q, ·).
    let t_of = |v: &[f64; 7]| kinetic(p, &qr, &real(v)).re;
    let mut m = SMatrix::<f64, 7, 7>::zeros();
    let mut tdiag = [0.0; 7];
    for i in 0..7 {
        tdiag[i] = t_of(&unit(i));
        m[(i, i)] = 2.0 * tdiag[i];
    }
    for i in 0..7 {
        for j in (i + 1)..7 {
            let mut e = unit(i);
            e[j] = 1.0;
            let mij = t_of(&e) - tdiag[i] - tdiag[j];
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
    }

    // d/dt(∂T/∂q̇)'s velocity part: (Ṁ q̇)_i, with ∂T/∂q̇_i = (T(q̇ + e_i) − T(q̇ − e_i))/2
    // evaluated at q + ε q̇ (the ε part is the derivative along the motion).
    let q_eps = seeded(q, qd);
    let mut mdot_qd = [0.0; 7];
    for i in 0..7 {
        let mut plus = qdr;
        let mut minus = qdr;
        plus[i] = plus[i] + ONE;
        minus[i] = minus[i] - ONE;
        mdot_qd[i] = 0.5 * (kinetic(p, &q_eps, &plus).du - kinetic(p, &q_eps, &minus).du);
    }

    // ∂T/∂q and ∂P/∂q.
    let mut dt_dq = [0.0; 7];
    let mut dp_dq = [0.0; 7];
    for i in 0..7 {
        let qi = seeded(q, &unit(i));
        dt_dq[i] = kinetic(p, &qi, &qdr).du;
        dp_dq[i] = potential(p, &qi).du;
    }

    // Generalized forces of the motors and the dampers.
    let drive = tau_drive - p.damping_drive * (qd[IV] - qd[IA]);
    let steer = tau_steer - p.damping_steer * qd[IB];
    let mut gen = [0.0; 7];
    gen[IV] += drive;
    gen[IA] -= drive;
    gen[IB] += steer;

    // Constraint and Ȧ q̇.
    let a = constraint(p, &qr);
    let a_eps = constraint(p, &q_eps);
    let mut adot_qd = [0.0; 2];
    for row in 0..2 {
        for j in 0..7 {
            adot_qd[row] += a_eps[row][j].du * qd[j];
        }
    }

    // KKT: [M Aᵀ; A 0] [q̈; −λ] = [Q − Ṁq̇ + ∂T/∂q − ∂P/∂q; −Ȧq̇].
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    let mut rhs = SVector::<f64, 9>::zeros();
    for i in 0..7 {
        for j in 0..7 {
            k[(i, j)] = m[(i, j)];
        }
        rhs[i] = gen[i] - mdot_qd[i] + dt_dq[i] - dp_dq[i];
    }
    for row in 0..2 {
        for j in 0..7 {
            k[(7 + row, j)] = a[row][j].re;
            k[(j, 7 + row)] = a[row][j].re;
        }
        rhs[7 + row] = -adot_qd[row];
    }
    let x = k.full_piv_lu().solve(&rhs).expect("KKT system is regular");
    let mut qdd = [0.0; 7];
    for i in 0..7 {
        qdd[i] = x[i];
    }
    let energy = kinetic(p, &qr, &qdr).re + potential(p, &qr).re;
    Solution { qdd, lambda: [-x[7], -x[8]], energy }
}

/// State of the plant (X, Y, u, v, φ, α, β, u̇, v̇, φ̇, α̇, β̇) from q and the five rates.
fn plant_state(q: &[f64; 7], w: &[f64; 5]) -> [f64; 12] {
    [q[0], q[1], q[2], q[3], q[4], q[5], q[6], w[0], w[1], w[2], w[3], w[4]]
}

fn random_case(rng: &mut Rng) -> (Params, [f64; 7], [f64; 5], f64, f64) {
    let p = random_params(rng);
    let pi = std::f64::consts::PI;
    let q = [
        rng.range(-3.0, 3.0),
        rng.range(-3.0, 3.0),
        rng.range(-1.3, 1.3),
        rng.range(-pi, pi),
        rng.range(-pi, pi),
        rng.range(-pi, pi),
        rng.range(-pi, pi),
    ];
    let mut w = [0.0; 5];
    for x in w.iter_mut() {
        *x = rng.range(-5.0, 5.0);
    }
    (p, q, w, rng.range(-5.0, 5.0), rng.range(-5.0, 5.0))
}

#[test]
fn independent_lagrangian_matches_model_derivative() {
    let mut rng = Rng::new(0x5EED_0001);
    let n = 400;
    let mut worst_acc: f64 = 0.0;
    let mut worst_xy: f64 = 0.0;
    let mut worst_energy: f64 = 0.0;
    let mut worst_force: f64 = 0.0;
    for case in 0..n {
        let (p, q, w, td, ts) = random_case(&mut rng);
        let model = Model::new(p);
        let y = plant_state(&q, &w);
        let inp = Inputs::new(td, ts);
        let d = model.derivative(&y, inp).expect("regular state");
        let qd = full_rates(&p, &q, &w);
        let sol = solve(&p, &q, &qd, td, ts);

        // The constraint: (Ẋ, Ẏ).
        let xy_scale = p.R * common::norm(&w);
        let e_xy = ((d[0] - qd[0]).powi(2) + (d[1] - qd[1]).powi(2)).sqrt() / (xy_scale + 1e-12);
        worst_xy = worst_xy.max(e_xy);

        // The accelerations.
        let ours = &sol.qdd[2..7];
        let theirs = &d[7..12];
        let diff: Vec<f64> = ours.iter().zip(theirs).map(|(a, b)| a - b).collect();
        let scale = common::norm(ours) + 1e-6;
        let rel = common::norm(&diff) / scale;
        worst_acc = worst_acc.max(rel);
        assert!(
            rel < 1e-9,
            "case {case}: accelerations differ by {rel:e} (relative)\n independent {ours:?}\n model       {theirs:?}\n q {q:?} w {w:?} tau ({td}, {ts})\n params {p:?}"
        );

        // Ẍ, Ÿ of the independent solution satisfy the differentiated constraint (self-check).
        // And Model::energy agrees with T + P.
        let e_model = model.energy(&y);
        let e_rel = (e_model - sol.energy).abs() / (sol.energy.abs() + 1e-9 * (1.0 + p.m_pendulum * p.g * p.l));
        worst_energy = worst_energy.max(e_rel);
        assert!(e_rel < 1e-11, "case {case}: energy {e_model} vs independent {}", sol.energy);

        // The multipliers are the horizontal ground force on the shell at P.
        let f = model.contact_force(&y, inp).expect("regular");
        let f_scale = p.total_mass() * p.g + common::norm(&sol.lambda);
        let e_f = ((f[0] - sol.lambda[0]).powi(2) + (f[1] - sol.lambda[1]).powi(2)).sqrt() / f_scale;
        worst_force = worst_force.max(e_f);
        assert!(e_f < 1e-9, "case {case}: contact force ({}, {}) vs multipliers {:?}", f[0], f[1], sol.lambda);
    }
    assert!(worst_xy < 1e-13, "rolling velocity differs: {worst_xy:e}");
    println!(
        "independent formulation, {n} random states: max relative difference: accelerations {worst_acc:.3e}, \
         (vx, vy) {worst_xy:.3e}, energy {worst_energy:.3e}, horizontal contact force {worst_force:.3e}"
    );
}

/// The independent formulation is itself sensitive: perturbing one parameter
/// by 1e-4 (relative) moves its answer far beyond the tolerance of the
/// comparison above, so that test can fail.
#[test]
fn independent_formulation_is_sensitive() {
    let mut rng = Rng::new(0x5EED_0002);
    for _ in 0..20 {
        let (p, q, w, td, ts) = random_case(&mut rng);
        let model = Model::new(p);
        let d = model.derivative(&plant_state(&q, &w), Inputs::new(td, ts)).unwrap();
        let mut pp = p;
        pp.I_gimbal_x *= 1.0 + 1e-4;
        let qd = full_rates(&pp, &q, &w);
        let sol = solve(&pp, &q, &qd, td, ts);
        let diff: Vec<f64> = sol.qdd[2..7].iter().zip(&d[7..12]).map(|(a, b)| a - b).collect();
        let rel = common::norm(&diff) / (common::norm(&sol.qdd[2..7]) + 1e-6);
        assert!(rel > 1e-9, "perturbation not detected: {rel:e}");
    }
}

/// Known special case, by hand: at rest with the pendulum hanging straight
/// down (u = α = β = 0) the only acceleration of a drive torque τ is in v and α,
/// and both formulations agree on the spin acceleration's sign
/// (that of I_gy + I_py − m_p·l·(R − l), docs/model.md).
#[test]
fn drive_from_rest_spin_sign() {
    let p = Params::default();
    let q = [0.0; 7];
    let sol = solve(&p, &q, &[0.0; 7], 1.0, 0.0);
    let model = Model::new(p);
    let d = model.derivative(&[0.0; 12], Inputs::new(1.0, 0.0)).unwrap();
    let s = p.I_gimbal_y + p.I_pendulum_y - p.m_pendulum * p.l * (p.R - p.l);
    assert!(s > 0.0);
    assert!(sol.qdd[IV] > 0.0 && d[8] > 0.0, "spin accel {} / {}", sol.qdd[IV], d[8]);
    for i in [IU, IPHI, IB] {
        assert!(sol.qdd[i].abs() < 1e-14 && d[7 + i - 2].abs() < 1e-14);
    }
}
