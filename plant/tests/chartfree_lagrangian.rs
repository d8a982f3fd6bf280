//! The independent Lagrangian test (`independent.rs`) adapted to the
//! singularity-free state, and extended to the pole.
//!
//! Shares no code with `chartfree::model`: the full 7-coordinate Lagrangian
//! of the three bodies in a *different* chart of the shell's orientation,
//! R_S = Rx(a)·Ry(b)·Rz(c) (regular where the Euler chart of docs/model.md is
//! singular: the axle vertical is b = 0, a = ±π/2), with q = (X, Y, a, b, c, d, β),
//! gimbal R_G = R_S·Ry(−d), pendulum R_G·Rx(β); body angular velocities from
//! the skew part of RᵀṘ, the mass matrix by polarisation of T, derivatives
//! by forward-mode dual numbers, and the rolling constraint
//! Ẋ = R ω_y, Ẏ = −R ω_x (ω = vee(Ṙ_S R_Sᵀ)) with Lagrange multipliers in a
//! 9×9 KKT system. Its accelerations are mapped to (ω̇, d̈, β̈) exactly and
//! compared with `QuatModel::speeds_dot` at random states, half of them
//! with the axle vertical; the multipliers with the horizontal contact
//! force; T + P with `QuatModel::energy`.

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays read as the formulas

mod common;

use std::ops::{Add, Mul, Neg, Sub};

use common::{random_params, Rng};
use nalgebra::{SMatrix, SVector};
use spherebot_plant::chartfree::model::QState;
use spherebot_plant::chartfree::QuatModel;
use spherebot_plant::{Inputs, Params};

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

fn dot(a: &V3, b: &V3) -> D {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

// ------------------------------------------------------------- the Lagrangian

// q = (X, Y, a, b, c, d, β)
const IX: usize = 0;
const IY: usize = 1;
const IA: usize = 2;
const IBB: usize = 3;
const IC: usize = 4;
const ID: usize = 5;
const IBETA: usize = 6;

type Q = [D; 7];

fn rotations(q: &Q, qd: &Q) -> ((M3, M3), (M3, M3), (M3, M3)) {
    let s = [(Axis::X, q[IA], qd[IA]), (Axis::Y, q[IBB], qd[IBB]), (Axis::Z, q[IC], qd[IC])];
    let shell = chain(&s);
    let gimbal = chain(&[s[0], s[1], s[2], (Axis::Y, -q[ID], -qd[ID])]);
    let pend = chain(&[s[0], s[1], s[2], (Axis::Y, -q[ID], -qd[ID]), (Axis::X, q[IBETA], qd[IBETA])]);
    (shell, gimbal, pend)
}

/// The shell's angular velocity in world axes, vee(Ṙ Rᵀ).
fn omega_world(q: &Q, qd: &Q) -> V3 {
    let (shell, _, _) = rotations(q, qd);
    let w = mm(&shell.1, &transpose(&shell.0));
    [w[2][1], w[0][2], w[1][0]]
}

fn kinetic(p: &Params, q: &Q, qd: &Q) -> D {
    let (shell, gimbal, pend) = rotations(q, qd);
    let vc = [qd[IX], qd[IY], Z];
    let half = 0.5;
    let ws = omega_body(&shell.0, &shell.1);
    let t_s = dot(&vc, &vc) * (half * p.m_shell) + dot(&ws, &ws) * (half * p.I_shell);
    let wg = omega_body(&gimbal.0, &gimbal.1);
    let t_g = dot(&vc, &vc) * (half * p.m_gimbal)
        + (wg[0] * wg[0] * p.I_gimbal_x + wg[1] * wg[1] * p.I_gimbal_y + wg[2] * wg[2] * p.I_gimbal_z) * half;
    let wp = omega_body(&pend.0, &pend.1);
    let rel = mv(&pend.1, &[Z, Z, D::c(-p.l)]);
    let vp = [vc[0] + rel[0], vc[1] + rel[1], vc[2] + rel[2]];
    let t_p = dot(&vp, &vp) * (half * p.m_pendulum)
        + (wp[0] * wp[0] * p.I_pendulum_x + wp[1] * wp[1] * p.I_pendulum_y + wp[2] * wp[2] * p.I_pendulum_z) * half;
    t_s + t_g + t_p
}

fn potential(p: &Params, q: &Q) -> D {
    let (_, _, pend) = rotations(q, &[Z; 7]);
    let rel = mv(&pend.0, &[Z, Z, D::c(-p.l)]);
    rel[2] * (p.m_pendulum * p.g)
}

/// A(q): rows Ẋ − R ω_y = 0 and Ẏ + R ω_x = 0, ω linear in (ȧ, ḃ, ċ).
fn constraint(p: &Params, q: &Q) -> [[D; 7]; 2] {
    let mut a = [[Z; 7]; 2];
    a[0][IX] = ONE;
    a[1][IY] = ONE;
    for j in [IA, IBB, IC] {
        let mut e = [Z; 7];
        e[j] = ONE;
        let w = omega_world(q, &e);
        a[0][j] = -w[1] * p.R;
        a[1][j] = w[0] * p.R;
    }
    a
}

fn real(q: &[f64; 7]) -> Q {
    q.map(D::c)
}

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
    qdd: [f64; 7],
    lambda: [f64; 2],
    energy: f64,
}

fn full_rates(p: &Params, q: &[f64; 7], w: &[f64; 5]) -> [f64; 7] {
    let a = constraint(p, &real(q));
    let mut qd = [0.0, 0.0, w[0], w[1], w[2], w[3], w[4]];
    for row in 0..2 {
        let mut s = 0.0;
        for j in 2..7 {
            s += a[row][j].re * qd[j];
        }
        qd[row] = -s;
    }
    qd
}

fn solve(p: &Params, q: &[f64; 7], qd: &[f64; 7], tau_drive: f64, tau_steer: f64) -> Solution {
    let qr = real(q);
    let qdr = real(qd);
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
    let q_eps = seeded(q, qd);
    let mut mdot_qd = [0.0; 7];
    for i in 0..7 {
        let mut plus = qdr;
        let mut minus = qdr;
        plus[i] = plus[i] + ONE;
        minus[i] = minus[i] - ONE;
        mdot_qd[i] = 0.5 * (kinetic(p, &q_eps, &plus).du - kinetic(p, &q_eps, &minus).du);
    }
    let mut dt_dq = [0.0; 7];
    let mut dp_dq = [0.0; 7];
    for i in 0..7 {
        let qi = seeded(q, &unit(i));
        dt_dq[i] = kinetic(p, &qi, &qdr).du;
        dp_dq[i] = potential(p, &qi).du;
    }
    let drive = tau_drive - p.damping_drive * qd[ID];
    let steer = tau_steer - p.damping_steer * qd[IBETA];
    let mut gen = [0.0; 7];
    gen[ID] += drive;
    gen[IBETA] += steer;
    let a = constraint(p, &qr);
    let a_eps = constraint(p, &q_eps);
    let mut adot_qd = [0.0; 2];
    for row in 0..2 {
        for j in 0..7 {
            adot_qd[row] += a_eps[row][j].du * qd[j];
        }
    }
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

/// Half-angle quaternion of Rx(a)Ry(b)Rz(c).
fn quat_xyz(a: f64, b: f64, c: f64) -> [f64; 4] {
    let mul = |p: [f64; 4], q: [f64; 4]| {
        [
            p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
            p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
            p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
            p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
        ]
    };
    let (sa, ca) = (0.5 * a).sin_cos();
    let (sb, cb) = (0.5 * b).sin_cos();
    let (sc, cc) = (0.5 * c).sin_cos();
    mul(mul([ca, sa, 0.0, 0.0], [cb, 0.0, sb, 0.0]), [cc, 0.0, 0.0, sc])
}

#[test]
fn independent_lagrangian_in_another_chart_matches_the_chart_free_model() {
    let mut rng = Rng::new(0xC4A2_7F00_0301);
    let pi = std::f64::consts::PI;
    let n = 400;
    let (mut worst_acc, mut worst_e, mut worst_f, mut worst_v) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut vertical = 0;
    for case in 0..n {
        let p = if case % 8 == 0 { Params::default() } else { random_params(&mut rng) };
        // Half the cases with the axle vertical: a = ±π/2 and c ∈ {0, π} give
        // m = R_S e_y = Rx(a) Ry(b) (±e_y) = ±e_Z for any b.
        let b = rng.range(-1.3, 1.3);
        let (a, c) = if case % 2 == 0 {
            vertical += 1;
            (if rng.unit() < 0.5 { pi / 2.0 } else { -pi / 2.0 }, if rng.unit() < 0.5 { 0.0 } else { pi })
        } else {
            (rng.range(-pi, pi), rng.range(-pi, pi))
        };
        let q = [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), a, b, c, rng.range(-pi, pi), rng.range(-pi, pi)];
        let mut w = [0.0; 5];
        for x in w.iter_mut() {
            *x = rng.range(-5.0, 5.0);
        }
        let (td, ts) = (rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let qd = full_rates(&p, &q, &w);
        let sol = solve(&p, &q, &qd, td, ts);

        // The same state, singularity-free.
        let om = omega_world(&real(&q), &real(&qd)).map(|v| v.re);
        let qt = quat_xyz(q[IA], q[IBB], q[IC]);
        let y: QState =
            [q[IX], q[IY], qt[0], qt[1], qt[2], qt[3], q[ID], q[IBETA], om[0], om[1], om[2], qd[ID], qd[IBETA]];
        if case % 2 == 0 {
            let r = spherebot_plant::chartfree::model::rotation(qt);
            assert!(r[0][1].hypot(r[1][1]) < 1e-15, "the axle is vertical");
        }
        let model = QuatModel::new(p);
        let got = model.speeds_dot(&y, Inputs::new(td, ts)).expect("finite");
        // ω̇ = ω(q, q̈) + (∂ω/∂q)·q̇ (the second part by a dual number along q̇).
        let w_qdd = omega_world(&real(&q), &real(&sol.qdd)).map(|v| v.re);
        let w_q = omega_world(&seeded(&q, &qd), &real(&qd)).map(|v| v.du);
        let expect = [w_qdd[0] + w_q[0], w_qdd[1] + w_q[1], w_qdd[2] + w_q[2], sol.qdd[ID], sol.qdd[IBETA]];
        let diff: Vec<f64> = got.iter().zip(&expect).map(|(x, e)| x - e).collect();
        let rel = common::norm(&diff) / (common::norm(&expect) + 1e-6);
        worst_acc = worst_acc.max(rel);
        assert!(rel < 1e-9, "case {case}: {got:?} vs independent {expect:?} ({rel:e})");

        // (Ẋ, Ẏ) of the state's kinematics agree with the constraint.
        let yd = model.derivative(&y, Inputs::new(td, ts)).unwrap();
        worst_v = worst_v.max(((yd[0] - qd[IX]).abs() + (yd[1] - qd[IY]).abs()) / (p.R * common::norm(&om) + 1e-12));

        let e = model.energy(&y);
        let e_rel = (e - sol.energy).abs() / (sol.energy.abs() + p.m_pendulum * p.g * p.l);
        worst_e = worst_e.max(e_rel);
        assert!(e_rel < 1e-11, "case {case}: energy {e} vs {}", sol.energy);

        let f = model.contact_force(&y, Inputs::new(td, ts)).unwrap();
        let f_scale = p.total_mass() * p.g + common::norm(&sol.lambda);
        let e_f = ((f[0] - sol.lambda[0]).powi(2) + (f[1] - sol.lambda[1]).powi(2)).sqrt() / f_scale;
        worst_f = worst_f.max(e_f);
        assert!(e_f < 1e-9, "case {case}: contact ({}, {}) vs multipliers {:?}", f[0], f[1], sol.lambda);
    }
    assert!(worst_v < 1e-13);
    println!(
        "independent Lagrangian in the Rx·Ry·Rz chart, {n} random states ({vertical} with the axle vertical): max relative \
         difference: accelerations {worst_acc:.3e}, (vx, vy) {worst_v:.3e}, energy {worst_e:.3e}, horizontal contact force {worst_f:.3e}"
    );
}

/// The comparison can fail: a 1e-4 relative change of one inertia in the
/// independent formulation is detected, with the axle vertical too.
#[test]
fn the_independent_comparison_is_sensitive() {
    let mut rng = Rng::new(0xC4A2_7F00_0302);
    let pi = std::f64::consts::PI;
    for case in 0..20 {
        let p = random_params(&mut rng);
        let (a, c) = if case % 2 == 0 { (pi / 2.0, 0.0) } else { (rng.range(-pi, pi), rng.range(-pi, pi)) };
        let q = [0.0, 0.0, a, rng.range(-1.0, 1.0), c, rng.range(-pi, pi), rng.range(-pi, pi)];
        let w = [1.0, -2.0, 0.5, 1.5, -1.0];
        let mut pp = p;
        pp.I_gimbal_z *= 1.0 + 1e-4;
        let qd = full_rates(&pp, &q, &w);
        let sol = solve(&pp, &q, &qd, 0.5, -0.5);
        let om = omega_world(&real(&q), &real(&qd)).map(|v| v.re);
        let qt = quat_xyz(q[IA], q[IBB], q[IC]);
        let y: QState = [0.0, 0.0, qt[0], qt[1], qt[2], qt[3], q[ID], q[IBETA], om[0], om[1], om[2], qd[ID], qd[IBETA]];
        let got = QuatModel::new(p).speeds_dot(&y, Inputs::new(0.5, -0.5)).unwrap();
        let w_qdd = omega_world(&real(&q), &real(&sol.qdd)).map(|v| v.re);
        let w_q = omega_world(&seeded(&q, &qd), &real(&qd)).map(|v| v.du);
        let expect = [w_qdd[0] + w_q[0], w_qdd[1] + w_q[1], w_qdd[2] + w_q[2], sol.qdd[ID], sol.qdd[IBETA]];
        let diff: Vec<f64> = got.iter().zip(&expect).map(|(x, e)| x - e).collect();
        assert!(common::norm(&diff) / common::norm(&expect) > 1e-9, "case {case}: perturbation not detected");
    }
}
