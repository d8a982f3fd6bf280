//! Exact derivatives of the chart-free model by forward-mode automatic
//! differentiation: the equations of [`super::model`] run once on dual
//! numbers ([`super::dual`]), no finite differences anywhere.
//!
//! | what | function | how |
//! |---|---|---|
//! | J·v of (ẏ, outputs) w.r.t. (y, u) | [`QuatModel::jvp`], [`QuatModel::derivative_jvp`] | one pass on `Dual<1>` |
//! | the full Jacobians | [`QuatModel::jacobians`] | one pass on `Dual<15>` (13 states + 2 inputs) |
//! | vᵀ·J (adjoint) | [`QuatModel::vjp`] | every column (the `Dual<15>` pass), then vᵀ·J |
//! | (A, B, C, D) in minimal coordinates | [`QuatModel::linearize`] | the Jacobians mapped by [`tangent_basis`] / [`tangent_projection`] |
//! | one RK4 step's sensitivity | [`rk4_step_sensitivity`] | the RK4 step itself on `Dual<15>` |
//!
//! The inputs are u = (`tau_drive`, `tau_steer`); the output rows are in the
//! order of [`OUTPUT_NAMES`](super::model::OUTPUT_NAMES).
//!
//! **Adjoint.** [`QuatModel::vjp`] computes all 15 columns in one vector
//! forward pass and contracts: with 15 inputs against 41 outputs (13
//! derivatives + 28 outputs), a reverse sweep would need a tape of the whole
//! evaluation and would not be cheaper than one `Dual<15>` pass; the columns
//! are the same numbers the forward products give, so vᵀ(J w) and (vᵀJ) w
//! agree to rounding.
//!
//! # Minimal coordinates
//!
//! 12 numbers ξ = (x, y, δθ (3), drive_angle, tilt, ω_S (3), drive_rate,
//! tilt_rate), the layout of [`N_MIN`] and the `M*` indices. The orientation
//! is perturbed by a rotation vector in **world** axes, on the left:
//! q = exp(δθ/2) ⊗ q₀, i.e. R_S = exp(\[δθ\]×)·R_S₀ ([`boxplus`], inverse
//! [`boxminus`]). The other components are added. So the 4-component
//! quaternion's norm never appears as a state: no norm mode.
//!
//! **Linearisation about a point that moves.** [`QuatModel::linearize`] gives
//! the variational equation of the error ξ(t) = y(t) ⊟ y_ref(t) between a
//! perturbed and the reference motion through y, to first order:
//! ξ̇ = A ξ + B δu, δoutputs = C ξ + D δu. For the orientation this reads
//! δθ̇ = δω + ω × δθ (the error rotates with the reference's ω), hence
//! A = P·J_f·E + [½ ω×] in the δθ-δθ block, where E = [`tangent_basis`] maps
//! ξ to the full state's tangent, P = [`tangent_projection`] back, and
//! ½ ω × δθ completes P·J_f·E's ½ ω × δθ (from q̇ = ½(0, ω) ⊗ q) to the
//! error's ω × δθ. At an equilibrium (ω = 0) this is the plain Jacobian; along
//! a steady motion (straight rolling) A is constant and the step's
//! sensitivity in minimal coordinates is exp(A h) (the tests check both).
//!
//! # Examples
//!
//! The linearisation at rest: an equilibrium, whose A has the two pendulum
//! modes (about the drive axle and about the tilt axis) as imaginary pairs.
//!
//! ```
//! use spherebot_plant::chartfree::model::{from_initial, QuatModel};
//! use spherebot_plant::{InitialConditions, Inputs, Params};
//!
//! let p = Params::default();
//! let m = QuatModel::new(p);
//! let y = from_initial(&InitialConditions::default()); // at rest, pendulum down
//! assert!(m.derivative(&y, Inputs::default()).unwrap().iter().all(|v| v.abs() < 1e-12));
//! let (a, b, c, d) = m.linearize(&y, Inputs::default()).unwrap();
//! assert_eq!((a.nrows(), b.ncols(), c.nrows(), d.ncols()), (12, 2, 28, 2));
//! // Swing about the drive axle: shell rolling angle θ and gimbal+pendulum
//! // angle α, v_p = Rθ̇ − lα̇, so M = [[(m_c+m_p)R² + I_s, −m_p R l],
//! // [−m_p R l, I_gy + I_py + m_p l²]], K = diag(0, m_p g l).
//! let mc = p.m_shell + p.m_gimbal;
//! let mrl = p.m_pendulum * p.R * p.l;
//! let m11 = (mc + p.m_pendulum) * p.R * p.R + p.I_shell;
//! let m22 = p.I_gimbal_y + p.I_pendulum_y + p.m_pendulum * p.l * p.l;
//! let w_drive = (p.m_pendulum * p.g * p.l / (m22 - mrl * mrl / m11)).sqrt();
//! let freqs: Vec<f64> = a.complex_eigenvalues().iter().map(|e| e.im.abs()).collect();
//! assert!(freqs.iter().any(|f| (f - w_drive).abs() < 1e-8 * w_drive));
//! ```
//!
//! One RK4 step of 10 ms along straight rolling (a steady motion, not an
//! equilibrium) and its sensitivity:
//!
//! ```
//! use spherebot_plant::chartfree::ad::rk4_step_sensitivity;
//! use spherebot_plant::chartfree::model::{from_chart, QuatModel};
//! use spherebot_plant::{Inputs, Params};
//!
//! let m = QuatModel::new(Params::default());
//! // Rolling along x at 2 rad/s about the horizontal axle, pendulum hanging.
//! let y = from_chart(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0]);
//! let s = rk4_step_sensitivity(&m, &y, Inputs::default(), 0.01, 1e-3).unwrap();
//! assert!((s.y1[0] - 0.3 * 2.0 * 0.01).abs() < 1e-12); // x advanced by R·ω·h
//! // d x(h) / d drive_rate(0) = 0 here, d x(h) / d ω_y(0) = R·h + …
//! assert!((s.phi_min[(0, 8)] - 0.3 * 0.01).abs() < 1e-3 * 0.003);
//! ```

use nalgebra::{SMatrix, SVector};

use super::dual::{f, Dual, Mixed, Scalar};
use super::model::{NonFiniteState, QState, QuatModel, IQ, IW, N_OUTPUTS, N_QSTATES};
use crate::state::Inputs;

/// Number of minimal coordinates.
pub const N_MIN: usize = 12;
/// Number of inputs (`tau_drive`, `tau_steer`).
pub const N_INPUTS: usize = 2;
/// Number of directions of a full Jacobian: states then inputs.
pub const N_DIRS: usize = N_QSTATES + N_INPUTS;

/// Minimal index of `x`.
pub const MX: usize = 0;
/// Minimal index of `y`.
pub const MY: usize = 1;
/// Minimal index of δθ_x (then δθ_y, δθ_z), world axes.
pub const MTH: usize = 2;
/// Minimal index of `drive_angle`.
pub const MD: usize = 5;
/// Minimal index of `tilt`.
pub const MB: usize = 6;
/// Minimal index of `shell_wx` (then `shell_wy`, `shell_wz`).
pub const MW: usize = 7;
/// Minimal index of `drive_rate`.
pub const MDD: usize = 10;
/// Minimal index of `tilt_rate`.
pub const MBD: usize = 11;

/// A: ξ̇ w.r.t. ξ (12 × 12).
pub type MatA = SMatrix<f64, N_MIN, N_MIN>;
/// B: ξ̇ w.r.t. u (12 × 2).
pub type MatB = SMatrix<f64, N_MIN, N_INPUTS>;
/// C: outputs w.r.t. ξ (28 × 12).
pub type MatC = SMatrix<f64, N_OUTPUTS, N_MIN>;
/// D: outputs w.r.t. u (28 × 2).
pub type MatD = SMatrix<f64, N_OUTPUTS, N_INPUTS>;

/// The Jacobians of (ẏ, outputs) w.r.t. (y, u) in the full 13-state
/// coordinates, at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobians {
    /// ẏ at the point.
    pub state_dot: QState,
    /// The outputs at the point (order of `OUTPUT_NAMES`).
    pub outputs: [f64; N_OUTPUTS],
    /// ∂ẏ/∂y (13 × 13).
    pub fx: SMatrix<f64, N_QSTATES, N_QSTATES>,
    /// ∂ẏ/∂u (13 × 2).
    pub fu: SMatrix<f64, N_QSTATES, N_INPUTS>,
    /// ∂outputs/∂y (28 × 13).
    pub gx: SMatrix<f64, N_OUTPUTS, N_QSTATES>,
    /// ∂outputs/∂u (28 × 2).
    pub gu: SMatrix<f64, N_OUTPUTS, N_INPUTS>,
}

/// The state after one RK4 step with held inputs and its sensitivity
/// ([`rk4_step_sensitivity`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StepSensitivity {
    /// The state after the step (bit-identical to [`super::ode::rk4`] on
    /// [`super::HeldInputs`]).
    pub y1: QState,
    /// ∂y₁/∂y₀, full coordinates (13 × 13).
    pub phi: SMatrix<f64, N_QSTATES, N_QSTATES>,
    /// ∂y₁/∂u, full coordinates (13 × 2).
    pub gamma: SMatrix<f64, N_QSTATES, N_INPUTS>,
    /// ∂ξ₁/∂ξ₀ in minimal coordinates (ξ₀ about y₀, ξ₁ about y₁; 12 × 12).
    pub phi_min: MatA,
    /// ∂ξ₁/∂u in minimal coordinates (12 × 2).
    pub gamma_min: MatB,
}

#[inline(always)]
fn dual_state<const N: usize>(y: &QState, eps: impl Fn(usize) -> [f64; N]) -> [Dual<N>; N_QSTATES] {
    let mut out = [Dual::<N>::new(0.0, [0.0; N]); N_QSTATES];
    for (i, o) in out.iter_mut().enumerate() {
        *o = Dual::new(y[i], eps(i));
    }
    out
}

#[inline(always)]
fn dual_inputs<const N: usize>(inp: Inputs, eps: impl Fn(usize) -> [f64; N]) -> [Dual<N>; 2] {
    [Dual::new(inp.tau_drive, eps(0)), Dual::new(inp.tau_steer, eps(1))]
}

/// The seeds of a full Jacobian: unit vector `k` of the 15 directions.
#[inline(always)]
fn unit(k: usize) -> [f64; N_DIRS] {
    let mut e = [0.0; N_DIRS];
    e[k] = 1.0;
    e
}

impl QuatModel {
    /// The directional derivative of the state derivative: J_y·dy + J_u·du
    /// with ẏ = f(y, u), exact (one evaluation on `Dual<1>`). Returns (ẏ,
    /// its directional derivative).
    ///
    /// ```
    /// use spherebot_plant::chartfree::model::{from_initial, QuatModel};
    /// use spherebot_plant::{InitialConditions, Inputs, Params};
    /// let m = QuatModel::new(Params::default());
    /// let y = from_initial(&InitialConditions::default());
    /// // At rest, one more N·m of drive torque: only the accelerations change.
    /// let (yd, dyd) = m.derivative_jvp(&y, Inputs::default(), &[0.0; 13], &[1.0, 0.0]).unwrap();
    /// assert!(yd.iter().all(|v| v.abs() < 1e-12));
    /// assert!(dyd[..8].iter().all(|v| *v == 0.0) && dyd[11] > 0.0);
    /// ```
    pub fn derivative_jvp(
        &self,
        y: &QState,
        inp: Inputs,
        dy: &QState,
        du: &[f64; 2],
    ) -> Result<(QState, QState), NonFiniteState> {
        let yd = self.derivative_t(&dual_state::<1>(y, |i| [dy[i]]), dual_inputs::<1>(inp, |k| [du[k]]))?;
        Ok((yd.map(|v| v.re), yd.map(|v| v.eps[0])))
    }

    /// The directional derivative of (ẏ, outputs) along (dy, du), exact (one
    /// evaluation on `Dual<1>`): returns (∂ẏ·(dy, du), ∂outputs·(dy, du)),
    /// the outputs in the order of `OUTPUT_NAMES`.
    pub fn jvp(
        &self,
        y: &QState,
        inp: Inputs,
        dy: &QState,
        du: &[f64; 2],
    ) -> Result<(QState, [f64; N_OUTPUTS]), NonFiniteState> {
        let (yd, out) =
            self.derivative_and_outputs_t(&dual_state::<1>(y, |i| [dy[i]]), dual_inputs::<1>(inp, |k| [du[k]]))?;
        Ok((yd.map(|v| v.eps[0]), out.map(|v| v.eps[0])))
    }

    /// Every Jacobian of (ẏ, outputs) w.r.t. (y, u), exact, in one
    /// evaluation on `Dual<15>`.
    pub fn jacobians(&self, y: &QState, inp: Inputs) -> Result<Jacobians, NonFiniteState> {
        let ys = dual_state::<N_DIRS>(y, unit);
        let us = dual_inputs::<N_DIRS>(inp, |k| unit(N_QSTATES + k));
        let (yd, out) = self.derivative_and_outputs_t(&ys, us)?;
        let fx = SMatrix::from_fn(|i, j| yd[i].eps[j]);
        let fu = SMatrix::from_fn(|i, j| yd[i].eps[N_QSTATES + j]);
        let gx = SMatrix::from_fn(|i, j| out[i].eps[j]);
        let gu = SMatrix::from_fn(|i, j| out[i].eps[N_QSTATES + j]);
        Ok(Jacobians { state_dot: yd.map(|v| v.re), outputs: out.map(|v| v.re), fx, fu, gx, gu })
    }

    /// The adjoint product: (wyᵀ·∂ẏ/∂y + woᵀ·∂outputs/∂y, wyᵀ·∂ẏ/∂u +
    /// woᵀ·∂outputs/∂u), from every column at once (one `Dual<15>` pass; see
    /// the module's notes on why not a reverse sweep).
    pub fn vjp(
        &self,
        y: &QState,
        inp: Inputs,
        wy: &QState,
        wo: &[f64; N_OUTPUTS],
    ) -> Result<(QState, [f64; 2]), NonFiniteState> {
        let j = self.jacobians(y, inp)?;
        let wy = SVector::<f64, N_QSTATES>::from_column_slice(wy);
        let wo = SVector::<f64, N_OUTPUTS>::from_column_slice(wo);
        let gy = j.fx.tr_mul(&wy) + j.gx.tr_mul(&wo);
        let gu = j.fu.tr_mul(&wy) + j.gu.tr_mul(&wo);
        let mut ry = [0.0; N_QSTATES];
        ry.copy_from_slice(gy.as_slice());
        Ok((ry, [gu[0], gu[1]]))
    }

    /// The linearisation (A, B, C, D) at state `y` with inputs `inp`, in the
    /// 12 minimal coordinates (module docs): ξ̇ = A ξ + B δu, δoutputs =
    /// C ξ + D δu. At any point, equilibrium or not; the quaternion's norm
    /// does not matter (the model depends on q/|q|), and q is normalised
    /// first.
    pub fn linearize(&self, y: &QState, inp: Inputs) -> Result<(MatA, MatB, MatC, MatD), NonFiniteState> {
        let y = normalised(y);
        let j = self.jacobians(&y, inp)?;
        let q = [y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]];
        let (e, p) = (tangent_basis(q), tangent_projection(q));
        let mut a = p * j.fx * e;
        // The error's ω × δθ (module docs): P·J_f·E holds ½ ω × δθ.
        let w = [y[IW], y[IW + 1], y[IW + 2]];
        let half = [0.5 * w[0], 0.5 * w[1], 0.5 * w[2]];
        a[(MTH, MTH + 1)] -= half[2];
        a[(MTH, MTH + 2)] += half[1];
        a[(MTH + 1, MTH)] += half[2];
        a[(MTH + 1, MTH + 2)] -= half[0];
        a[(MTH + 2, MTH)] -= half[1];
        a[(MTH + 2, MTH + 1)] += half[0];
        Ok((a, p * j.fu, j.gx * e, j.gu))
    }
}

fn normalised(y: &QState) -> QState {
    let mut y = *y;
    let n = (y[IQ] * y[IQ] + y[IQ + 1] * y[IQ + 1] + y[IQ + 2] * y[IQ + 2] + y[IQ + 3] * y[IQ + 3]).sqrt();
    for v in &mut y[IQ..IQ + 4] {
        *v /= n;
    }
    y
}

/// Full index of minimal coordinate `k` other than δθ.
#[inline]
fn full_index(k: usize) -> usize {
    if k < MTH {
        k
    } else {
        debug_assert!(k >= MD);
        k + 1
    }
}

/// E(q): the tangent vector of the full state for a minimal perturbation ξ
/// at a state with unit quaternion q, d/dε (y ⊞ εξ) at ε = 0 (13 × 12):
/// δq = ½ (0, δθ) ⊗ q, the other components unchanged.
pub fn tangent_basis(q: [f64; 4]) -> SMatrix<f64, N_QSTATES, N_MIN> {
    let [w, u0, u1, u2] = q;
    let mut e = SMatrix::<f64, N_QSTATES, N_MIN>::zeros();
    for k in (0..N_MIN).filter(|k| !(MTH..MTH + 3).contains(k)) {
        e[(full_index(k), k)] = 1.0;
    }
    // δq_w = −½ u·δθ; δq_v = ½ (w δθ − u × δθ) = ½ (w I − [u]×) δθ.
    let u = [u0, u1, u2];
    let ux = [[0.0, -u2, u1], [u2, 0.0, -u0], [-u1, u0, 0.0]];
    for c in 0..3 {
        e[(IQ, MTH + c)] = -0.5 * u[c];
        for r in 0..3 {
            e[(IQ + 1 + r, MTH + c)] = 0.5 * (if r == c { w } else { 0.0 } - ux[r][c]);
        }
    }
    e
}

/// P(q): the minimal perturbation of a full tangent vector at a state with
/// unit quaternion q (12 × 13), δθ = 2 vec(δq ⊗ q*), the left inverse of
/// [`tangent_basis`] (P·E = I; the quaternion's norm direction is dropped).
pub fn tangent_projection(q: [f64; 4]) -> SMatrix<f64, N_MIN, N_QSTATES> {
    let [w, u0, u1, u2] = q;
    let mut p = SMatrix::<f64, N_MIN, N_QSTATES>::zeros();
    for k in (0..N_MIN).filter(|k| !(MTH..MTH + 3).contains(k)) {
        p[(k, full_index(k))] = 1.0;
    }
    // δθ = 2 (−u δq_w + (w I + [u]×) δq_v).
    let u = [u0, u1, u2];
    let ux = [[0.0, -u2, u1], [u2, 0.0, -u0], [-u1, u0, 0.0]];
    for r in 0..3 {
        p[(MTH + r, IQ)] = -2.0 * u[r];
        for c in 0..3 {
            p[(MTH + r, IQ + 1 + c)] = 2.0 * (if r == c { w } else { 0.0 } + ux[r][c]);
        }
    }
    p
}

fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// y ⊞ ξ: the state perturbed in minimal coordinates, exactly (q =
/// exp(δθ/2) ⊗ q_y, normalised; the other components added).
pub fn boxplus(y: &QState, xi: &[f64; N_MIN]) -> QState {
    let mut out = *y;
    for k in (0..N_MIN).filter(|k| !(MTH..MTH + 3).contains(k)) {
        out[full_index(k)] += xi[k];
    }
    let th = [xi[MTH], xi[MTH + 1], xi[MTH + 2]];
    let a = (th[0] * th[0] + th[1] * th[1] + th[2] * th[2]).sqrt();
    let (s, c) = (0.5 * a).sin_cos();
    // sin(a/2)/a → 1/2 as a → 0.
    let k = if a > 1e-8 { s / a } else { 0.5 - a * a / 48.0 };
    let dq = [c, k * th[0], k * th[1], k * th[2]];
    let q = normalised(y);
    let q = qmul(dq, [q[IQ], q[IQ + 1], q[IQ + 2], q[IQ + 3]]);
    out[IQ..IQ + 4].copy_from_slice(&q);
    out
}

/// y ⊟ y_ref: the minimal coordinates of y about y_ref (inverse of
/// [`boxplus`]; δθ = log(q ⊗ q_ref*), of length ≤ π).
pub fn boxminus(y: &QState, y_ref: &QState) -> [f64; N_MIN] {
    let mut xi = [0.0; N_MIN];
    for k in (0..N_MIN).filter(|k| !(MTH..MTH + 3).contains(k)) {
        xi[k] = y[full_index(k)] - y_ref[full_index(k)];
    }
    let (a, b) = (normalised(y), normalised(y_ref));
    let mut d = qmul([a[IQ], a[IQ + 1], a[IQ + 2], a[IQ + 3]], [b[IQ], -b[IQ + 1], -b[IQ + 2], -b[IQ + 3]]);
    if d[0] < 0.0 {
        d = d.map(|v| -v);
    }
    let s = (d[1] * d[1] + d[2] * d[2] + d[3] * d[3]).sqrt();
    let ang = 2.0 * s.atan2(d[0]);
    let k = if s > 1e-12 { ang / s } else { 2.0 / d[0] };
    for i in 0..3 {
        xi[MTH + i] = k * d[1 + i];
    }
    xi
}

/// One generic RK4 integration over `dt` in the fewest equal steps no
/// longer than `h_max`, with the quaternion renormalised after each step:
/// operation for operation [`super::ode::rk4`] on [`super::HeldInputs`].
fn rk4_t<T: Scalar>(
    m: &QuatModel,
    y: &[T; N_QSTATES],
    u: [T; 2],
    h_max: f64,
    dt: f64,
) -> Result<[T; N_QSTATES], NonFiniteState>
where
    f64: Mixed<T>,
{
    let (n, h) = rk4_substeps(dt, h_max);
    let (h2, h6) = (f::mul(0.5, h), f::div(h, 6.0));
    let mut cur = *y;
    let mut k1 = m.derivative_t(&cur, u)?;
    for _ in 0..n {
        let k2 = m.derivative_t(&axpy(&cur, h2, &[(1.0, &k1)]), u)?;
        let k3 = m.derivative_t(&axpy(&cur, h2, &[(1.0, &k2)]), u)?;
        let k4 = m.derivative_t(&axpy(&cur, h, &[(1.0, &k3)]), u)?;
        let mut next = axpy(&cur, h6, &[(1.0, &k1), (2.0, &k2), (2.0, &k3), (1.0, &k4)]);
        let mut kn = m.derivative_t(&next, u)?;
        let nq = (next[IQ] * next[IQ]
            + next[IQ + 1] * next[IQ + 1]
            + next[IQ + 2] * next[IQ + 2]
            + next[IQ + 3] * next[IQ + 3])
            .sqrt();
        if nq.re().is_finite() && nq.re() > 0.0 {
            let s = 1.0 / nq;
            for i in IQ..IQ + 4 {
                next[i] = next[i] * s;
                kn[i] = kn[i] * s;
            }
        }
        cur = next;
        k1 = kn;
    }
    Ok(cur)
}

/// The sub-steps of [`super::ode::rk4`]: their number and length.
fn rk4_substeps(dt: f64, h_max: f64) -> (u64, f64) {
    let n = (dt / h_max * (1.0 - 1e-12)).ceil().max(1.0) as u64;
    (n, dt / n as f64)
}

#[inline(always)]
fn axpy<T: Scalar>(y: &[T; N_QSTATES], h: f64, terms: &[(f64, &[T; N_QSTATES])]) -> [T; N_QSTATES]
where
    f64: Mixed<T>,
{
    let mut out = *y;
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = T::cst(0.0);
        for (c, k) in terms {
            acc = acc + *c * k[i];
        }
        *o = *o + h * acc;
    }
    out
}

/// The sensitivity of one integration step with held inputs: RK4 over `dt`
/// in equal sub-steps no longer than `h_max` (as [`super::ode::rk4`] on
/// [`super::HeldInputs`] with renormalisation), differentiated exactly by
/// running the step itself on `Dual<15>`. Returns the end state and
/// ∂y₁/∂(y₀, u) in full and in minimal coordinates (Φ_min = P(q₁)·Φ·E(q₀)).
///
/// **Adaptive steps (dopri5).** Not differentiated: dopri5's step sizes
/// depend on its error estimate, a non-smooth function of the state (step
/// rejections, the max/min in the step-size rule), so "the derivative of the
/// adaptive integrator" is not the derivative of the flow and can jump.
/// What dopri5 approximates, the flow map's Jacobian, is what this function
/// approximates with RK4's 4th-order error; for a tight match take
/// `h_max` small (the tests use 1 ms sub-steps against 10 ms).
pub fn rk4_step_sensitivity(
    m: &QuatModel,
    y: &QState,
    inp: Inputs,
    dt: f64,
    h_max: f64,
) -> Result<StepSensitivity, NonFiniteState> {
    let ys = dual_state::<N_DIRS>(y, unit);
    let us = dual_inputs::<N_DIRS>(inp, |k| unit(N_QSTATES + k));
    let y1 = rk4_t(m, &ys, us, h_max, dt)?;
    let phi = SMatrix::from_fn(|i, j| y1[i].eps[j]);
    let gamma = SMatrix::from_fn(|i, j| y1[i].eps[N_QSTATES + j]);
    let y1 = y1.map(|v| v.re);
    // E at the given q₀ (of any norm): δq = ½(0, δθ) ⊗ q₀ keeps |q₀|. After
    // the step q₁ is unit (renormalised), where P is the inverse of E.
    let e = tangent_basis([y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]]);
    let p = tangent_projection([y1[IQ], y1[IQ + 1], y1[IQ + 2], y1[IQ + 3]]);
    Ok(StepSensitivity { y1, phi, gamma, phi_min: p * phi * e, gamma_min: p * gamma })
}
