//! The equations of motion in a singularity-free state.
//!
//! # The state (13 numbers)
//!
//! | index | name | meaning |
//! |---|---|---|
//! | 0, 1 | `x`, `y` | centre C on the ground plane, m |
//! | 2..=5 | `q_w`, `q_x`, `q_y`, `q_z` | shell orientation R_S, Hamilton unit quaternion rotating shell-frame vectors into the world |
//! | 6 | `drive_angle` | d = v − α, the shell relative to the gimbal about the axle, rad |
//! | 7 | `tilt` | β, rad |
//! | 8..=10 | `shell_wx`, `shell_wy`, `shell_wz` | the shell's angular velocity ω, **world** axes, rad/s |
//! | 11 | `drive_rate` | ḋ = v̇ − α̇, rad/s |
//! | 12 | `tilt_rate` | β̇, rad/s |
//!
//! Gimbal R_G = R_S·Ry(−d) (= Rz(φ)Rx(u)Ry(α)); pendulum R_P = R_G·Rx(β).
//!
//! **Why world axes for ω.** Rolling is v_C = R·ω × e_Z, so in world axes
//! ẋ = R·ω_y, ẏ = −R·ω_x and a_C = R·ω̇ × e_Z exactly: the centre has no
//! velocity-product ("bias") acceleration at all. The shell is isotropic, so
//! its angular momentum I_s·ω has no gyroscopic term either, and ω̇ is the
//! shell's angular acceleration. The output `shell_w*` is the state itself.
//! (In shell axes the rolling constraint would need R_S and bias terms.) The
//! quaternion kinematics are then q̇ = ½·(0, ω) ⊗ q, which equals
//! ½·q ⊗ (0, ω_shell-axes).
//!
//! # The equations (Kane's method, no 1/cos anywhere)
//!
//! The five generalized speeds are w = (ω, ḋ, β̇). The work is done in the
//! gimbal's basis: w̃ = (ω̃, ḋ, β̇) with ω̃ = R_Gᵀ·ω, an orthogonal change of
//! speeds (so the mass matrix of w̃ is orthogonally similar to that of w:
//! same eigenvalues). In that basis every velocity Jacobian depends only on
//! z = R_Gᵀ·e_Z (the vertical in gimbal axes) and on β:
//!
//! * centre C (shell + gimbal masses): v_C = ω̃ × (R·z); bias 0.
//! * shell: angular velocity ω̃; bias 0; no gyroscopic term (isotropic).
//! * gimbal (own axes): ω_G = ω̃ − ḋ·e_y; bias b_G = ḋ·e_y × ω_G (from
//!   d/dt R_Gᵀ = −(ω_G×) R_Gᵀ).
//! * pendulum, angular (own axes): ω_P = Rx(β)ᵀ(ω_G + β̇·e_x); bias
//!   Rx(β)ᵀ(b_G + β̇·ω_G × e_x).
//! * pendulum centre of mass (gimbal axes): with r = Rx(β)·(0, 0, −l) and
//!   ρ = R·z + r (from the contact point to the pendulum's centre of mass),
//!   v_p = ω̃ × ρ + (β̇·e_x − ḋ·e_y) × r; bias b_αP × r + ω_P × (ω_P × r).
//!
//! M = Σ m Jᵀ J + Jωᵀ I Jω and f = Q − Σ [m Jᵀ b + Jωᵀ (I b_ω + ω × I ω)],
//! with gravity folded into the pendulum's bias (b + g·z) and the motors and
//! dampers acting only on ḋ and β̇: Q = (0, 0, 0, τ_d − c_d ḋ, τ_s − c_s β̇)
//! (the power of the drive pair is τ_d·(ω_S − ω_G)·m = τ_d·ḋ, of the steer
//! pair τ_s·β̇). M·ξ = f is solved by an unrolled Cholesky factorization and
//! ω̇ = R_G·ξ₀..₂.
//!
//! **Conditioning.** The rotational kinetic energy alone is
//! I_s|ω|² + ω_Gᵀ I_G ω_G + ω_Pᵀ I_P ω_P with ω_G = ω − ḋ m and
//! ω_P = ω_G + β̇ x_G, m ⊥ x_G unit vectors: a positive definite form in w
//! whose smallest eigenvalue has a configuration-independent lower bound
//! ([`QuatModel::lambda_min_bound`]); the largest is below the trace, itself
//! bounded ([`QuatModel::trace_bound`]). So the condition number is bounded
//! everywhere, the axle vertical included.
//!
//! The rotation is built from the quaternion without trigonometry, as
//! R(q/|q|) (the homogeneous formula, exactly orthogonal for any q ≠ 0); only
//! sin/cos of the drive angle and of the tilt are evaluated.

use nalgebra::Matrix5;
use serde::{Deserialize, Serialize};

use super::dual::{Dual, Mixed, Param, Scalar, WithParam};
use crate::names::{qix, Outputs, N_OUTPUTS as N_ALL_OUTPUTS};
use crate::params::Params;
use crate::state::{InitialConditions, Inputs};

pub use crate::names::N_QSTATES;

/// A singularity-free state, in the order of the module's table.
pub type QState = [f64; N_QSTATES];

/// Index of `x`.
pub const IX: usize = qix::x;
/// Index of `y`.
pub const IY: usize = qix::y;
/// Index of `q_w` (then `q_x`, `q_y`, `q_z`).
pub const IQ: usize = qix::q_w;
/// Index of `drive_angle`.
pub const ID: usize = qix::drive_angle;
/// Index of `tilt`.
pub const IB: usize = qix::tilt;
/// Index of `shell_wx` (then `shell_wy`, `shell_wz`), world axes.
pub const IW: usize = qix::shell_wx;
/// Index of `drive_rate`.
pub const IDD: usize = qix::drive_rate;
/// Index of `tilt_rate`.
pub const IBD: usize = qix::tilt_rate;
// The quaternion and the angular velocity are read as runs from IQ and IW.
const _: () = assert!(qix::q_z == IQ + 3 && qix::shell_wz == IW + 2);

/// The equations gave a non-finite value (an overflow, or a non-finite or
/// zero quaternion in the state).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the equations of motion gave a non-finite value at this state (overflow, or a zero or non-finite quaternion)")]
pub struct NonFiniteState;

/// Declares the chart-free outputs once: the struct's fields, their order
/// ([`OUTPUT_NAMES`], the rows of the output Jacobians) and the array forms.
macro_rules! chart_free_outputs {
    ($($(#[doc = $doc:literal])* $f:ident,)*) => {
        /// The chart-free outputs of docs/model.md at one instant (every public name
        /// that does not depend on the Euler chart).
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        pub struct ChartFreeOutputs {
            $($(#[doc = $doc])* pub $f: f64,)*
        }

        /// Number of chart-free outputs, in the order of [`OUTPUT_NAMES`].
        pub const N_OUTPUTS: usize = [$(stringify!($f)),*].len();

        crate::names::index_module! {
            #[doc = "Index of each chart-free output in [`OUTPUT_NAMES`] and the array form."]
            cf { $($f),* }
        }

        /// For each chart-free output, its index in [`Outputs::FIELDS`]: every
        /// field must be a public output name of `names.rs` (else this does not
        /// compile), and its name is taken from there.
        pub const OUTPUT_OF: [usize; N_OUTPUTS] = [$(crate::names::output::$f),*];

        impl ChartFreeOutputs {
            /// The outputs in the order of [`OUTPUT_NAMES`].
            pub fn to_array(&self) -> [f64; N_OUTPUTS] {
                [$(self.$f),*]
            }

            /// The outputs from an array in the order of [`OUTPUT_NAMES`].
            pub fn from_array(a: &[f64; N_OUTPUTS]) -> Self {
                let mut v = a.iter().copied();
                // Field initializers run in the order written: the order of OUTPUT_NAMES.
                ChartFreeOutputs { $($f: v.next().unwrap_or_default(),)* }
            }
        }
    };
}

chart_free_outputs! {
    /// `x`, m.
    x,
    /// `y`, m.
    y,
    /// `vx`, m/s.
    vx,
    /// `vy`, m/s.
    vy,
    /// `q_w` (normalised).
    q_w,
    /// `q_x`.
    q_x,
    /// `q_y`.
    q_y,
    /// `q_z`.
    q_z,
    /// `pendulum_x`, m.
    pendulum_x,
    /// `pendulum_y`, m.
    pendulum_y,
    /// `pendulum_z`, m.
    pendulum_z,
    /// `energy`, J.
    energy,
    /// `contact_fx`, N.
    contact_fx,
    /// `contact_fy`, N.
    contact_fy,
    /// `contact_fz`, N.
    contact_fz,
    /// `tilt`, rad.
    tilt,
    /// `tilt_rate`, rad/s.
    tilt_rate,
    /// `drive_angle`, rad.
    drive_angle,
    /// `drive_rate`, rad/s.
    drive_rate,
    /// `shell_wx`, rad/s (world axes).
    shell_wx,
    /// `shell_wy`, rad/s.
    shell_wy,
    /// `shell_wz`, rad/s.
    shell_wz,
    /// `imu_wx`: gimbal angular velocity, gimbal axes, rad/s.
    imu_wx,
    /// `imu_wy`, rad/s.
    imu_wy,
    /// `imu_wz`, rad/s.
    imu_wz,
    /// `imu_ax`: specific force R_Gᵀ(a_C + g e_Z), gimbal axes, m/s².
    imu_ax,
    /// `imu_ay`, m/s².
    imu_ay,
    /// `imu_az`, m/s².
    imu_az,
}

/// The chart-free outputs' public names, in the order of the fields of
/// [`ChartFreeOutputs`] and of [`ChartFreeOutputs::to_array`] (from
/// [`Outputs::FIELDS`] through [`OUTPUT_OF`]).
pub const OUTPUT_NAMES: [&str; N_OUTPUTS] = {
    let mut names = [""; N_OUTPUTS];
    let mut i = 0;
    while i < N_OUTPUTS {
        names[i] = Outputs::FIELDS[OUTPUT_OF[i]].name;
        i += 1;
    }
    names
};

/// For each output of [`Outputs::FIELDS`], its index among the chart-free
/// outputs, or `None` for an output of the Euler chart.
pub const CHART_FREE_OF: [Option<usize>; N_ALL_OUTPUTS] = {
    let mut of = [None; N_ALL_OUTPUTS];
    let mut i = 0;
    while i < N_OUTPUTS {
        of[OUTPUT_OF[i]] = Some(i);
        i += 1;
    }
    of
};

/// Indices into [`OUTPUT_NAMES`] of the outputs whose finiteness the
/// equations check (the others are states or their algebraic images).
pub(crate) const CHECKED_OUTPUTS: [usize; 7] =
    [cf::energy, cf::contact_fx, cf::contact_fy, cf::contact_fz, cf::imu_ax, cf::imu_ay, cf::imu_az];

/// Everything the equations need at one state, in the gimbal basis.
#[derive(Debug, Clone, Copy)]
struct Frame<T> {
    /// Gimbal axes in world components: `g[k]` is column k of R_G.
    g: [[T; 3]; 3],
    /// e_Z in gimbal axes (row 2 of R_G).
    z: [T; 3],
    /// sin β, cos β.
    sb: T,
    cb: T,
    /// ω̃ = R_Gᵀ ω, ḋ, β̇.
    a: [T; 5],
}

/// Velocity products of one state (gimbal basis unless said otherwise).
#[derive(Debug, Clone, Copy)]
struct Bias<T> {
    /// ρ = R z + r, contact point to the pendulum's centre of mass.
    rho: [T; 3],
    /// r = Rx(β)(0, 0, −l).
    r: [T; 3],
    /// Bias acceleration of the pendulum's centre of mass (no gravity).
    bv: [T; 3],
}

/// The right-hand side of one state without the torques: its first three
/// rows, and the terms of the drive and steer rows in their order of
/// summation, so that [`Torqueless::forces`] gives the bits of the
/// expression written out with the torques.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Torqueless<T> {
    /// The rows of ω̃.
    f: [T; 3],
    /// c_d ḋ, then the three terms added to τ_d − c_d ḋ.
    drive: [T; 4],
    /// c_s β̇, then the term subtracted from and the one added to τ_s − c_s β̇.
    steer: [T; 3],
}

impl<T: Scalar> Torqueless<T> {
    /// The right-hand side with torques `inp` = (τ_d, τ_s):
    /// (τ_d − c_d ḋ) + t_G,1 + t_P,1 + m_p r₃ h₀ and
    /// (τ_s − c_s β̇) − t_P,0 + m_p (r₃ h₁ − r₂ h₂), summed left to right.
    #[inline(always)]
    pub(crate) fn forces(&self, inp: [T; 2]) -> [T; 5] {
        let [cd, tg1, tp1, hd] = self.drive;
        let [cs, tp0, hs] = self.steer;
        [self.f[0], self.f[1], self.f[2], (inp[0] - cd) + tg1 + tp1 + hd, (inp[1] - cs) - tp0 + hs]
    }
}

#[inline(always)]
fn cross<T: Scalar>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline(always)]
fn dot<T: Scalar>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// R(q/|q|) by rows, from a quaternion (w, x, y, z) of any non-zero length.
#[inline(always)]
pub fn rotation(q: [f64; 4]) -> [[f64; 3]; 3] {
    rotation_t(q)
}

#[inline(always)]
pub(crate) fn rotation_t<T: Scalar>(q: [T; 4]) -> [[T; 3]; 3]
where
    f64: Mixed<T>,
{
    let [w, x, y, z] = q;
    let s = 2.0 / (w * w + x * x + y * y + z * z);
    let (xs, ys, zs) = (x * s, y * s, z * s);
    let (wx, wy, wz) = (w * xs, w * ys, w * zs);
    let (xx, xy, xz) = (x * xs, x * ys, x * zs);
    let (yy, yz, zz) = (y * ys, y * zs, z * zs);
    [[1.0 - (yy + zz), xy - wz, xz + wy], [xy + wz, 1.0 - (xx + zz), yz - wx], [xz - wy, yz + wx, 1.0 - (xx + yy)]]
}

/// Hamilton quaternion (w, x, y, z) of Rz(heading)·Rx(lean)·Ry(spin), the
/// product of the half-angle quaternions in that order (docs/model.md's `q_*`).
pub fn quaternion_of_angles(heading: f64, lean: f64, spin: f64) -> [f64; 4] {
    let (sz, cz) = (0.5 * heading).sin_cos();
    let (sx, cx) = (0.5 * lean).sin_cos();
    let (sy, cy) = (0.5 * spin).sin_cos();
    let (a0, a1, a2, a3) = (cz * cx, cz * sx, sz * sx, sz * cx);
    [a0 * cy - a2 * sy, a1 * cy - a3 * sy, a0 * sy + a2 * cy, a3 * cy + a1 * sy]
}

/// The singularity-free state of an Euler-chart state (order of
/// [`crate::State::to_array`]: X, Y, u, v, φ, α, β, u̇, v̇, φ̇, α̇, β̇). Defined
/// for every chart state, cos u = 0 included.
pub fn from_chart(c: &[f64; 12]) -> QState {
    let (su, cu) = c[2].sin_cos();
    let (sp, cp) = c[4].sin_cos();
    let (ud, vd, pd, ad, bd) = (c[7], c[8], c[9], c[10], c[11]);
    // ω in B axes (docs/model.md, paper eq. 2), then into the world by Rz(φ)Rx(u).
    let (wl, wm, wn) = (ud, pd * su + vd, pd * cu);
    let h = [wl, cu * wm - su * wn, su * wm + cu * wn];
    let w = [cp * h[0] - sp * h[1], sp * h[0] + cp * h[1], h[2]];
    let q = quaternion_of_angles(c[4], c[2], c[3]);
    [c[0], c[1], q[0], q[1], q[2], q[3], c[3] - c[5], c[6], w[0], w[1], w[2], vd - ad, bd]
}

/// The singularity-free state of docs/model.md's initial conditions (any lean0).
pub fn from_initial(ic: &InitialConditions) -> QState {
    from_chart(&ic.state().to_array())
}

/// The chart accelerations (ü, v̈, φ̈, α̈, β̈) at chart state `c` mapped to the
/// derivative of the singularity-free speeds (ω̇ world, d̈, β̈): exact, by
/// ω̇ = R_B (ω̇_B + ω_B-frame × ω_B) with the B frame's own angular velocity.
pub fn speeds_dot_from_chart(c: &[f64; 12], acc: &[f64; 5]) -> [f64; 5] {
    let (su, cu) = c[2].sin_cos();
    let (sp, cp) = c[4].sin_cos();
    let (ud, vd, pd) = (c[7], c[8], c[9]);
    let (udd, vdd, pdd, add, bdd) = (acc[0], acc[1], acc[2], acc[3], acc[4]);
    let ws = [ud, pd * su + vd, pd * cu];
    let wb = [ud, pd * su, pd * cu];
    let wsd = [udd, pdd * su + pd * ud * cu + vdd, pdd * cu - pd * ud * su];
    let x = cross(wb, ws);
    let d = [wsd[0] + x[0], wsd[1] + x[1], wsd[2] + x[2]];
    let h = [d[0], cu * d[1] - su * d[2], su * d[1] + cu * d[2]];
    [cp * h[0] - sp * h[1], sp * h[0] + cp * h[1], h[2], vdd - add, bdd]
}

/// Everything the equations need at one state, in the gimbal basis (a pure
/// function of the state: no parameter enters).
#[inline(always)]
fn frame<T: Scalar>(y: &[T; N_QSTATES]) -> Frame<T>
where
    f64: Mixed<T>,
{
    let s = rotation_t([y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]]);
    let (sd, cd) = y[ID].sin_cos();
    let (sb, cb) = y[IB].sin_cos();
    // Columns of R_G = R_S Ry(−d): (cd S0 + sd S2, S1, −sd S0 + cd S2).
    let mut g = [[T::cst(0.0); 3]; 3];
    for i in 0..3 {
        g[0][i] = cd * s[i][0] + sd * s[i][2];
        g[1][i] = s[i][1];
        g[2][i] = cd * s[i][2] - sd * s[i][0];
    }
    let w = [y[IW], y[IW + 1], y[IW + 2]];
    let z = [g[0][2], g[1][2], g[2][2]];
    Frame { g, z, sb, cb, a: [dot(g[0], w), dot(g[1], w), dot(g[2], w), y[IDD], y[IBD]] }
}

/// The generic equations: the state scalar `T` (`f64`, [`Dual`], a lane
/// type) and the parameter scalar `P` (`f64`, or the lane type for one
/// robot per lane). Every expression is the one of the `f64` path in the
/// same order; only the parameters' type is abstracted.
impl<P: Copy> Coeffs<P> {
    /// Mass matrix (upper triangle) in the gimbal basis, the right-hand
    /// side without the torques (they enter two of its rows,
    /// [`Torqueless::forces`]) and the velocity products reused by the
    /// outputs.
    #[inline(always)]
    fn system<T: WithParam<P>>(&self, fr: &Frame<T>) -> ([[T; 5]; 5], Torqueless<T>, Bias<T>)
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let p = self;
        let zero = T::cst(0.0);
        let (r_s, l) = (p.r, p.l);
        let (sb, cb) = (fr.sb, fr.cb);
        let z = fr.z;
        let [a1, a2, a3, a4, a5] = fr.a;
        let (mp, is) = (p.mp, p.is);
        let mcr2 = p.mcr2;
        let [ig1, ig2, ig3] = p.ig;
        let [ip1, ip2, ip3] = p.ip;

        // Angular velocities: gimbal (own axes), pendulum (gimbal axes, then own axes).
        let g = [a1, a2 - a4, a3];
        let pg = [a1 + a5, g[1], g[2]];
        let op = [pg[0], cb * pg[1] + sb * pg[2], cb * pg[2] - sb * pg[1]];
        // Bias angular accelerations: gimbal, pendulum in gimbal axes, pendulum own axes.
        let bg = [a4 * g[2], zero, -a4 * g[0]];
        let bpg = [bg[0], a5 * g[2], bg[2] - a5 * g[1]];
        let bp = [bpg[0], cb * bpg[1] + sb * bpg[2], cb * bpg[2] - sb * bpg[1]];
        // Inertia torques I b + ω × I ω.
        let ig_g = [ig1 * g[0], ig2 * g[1], ig3 * g[2]];
        let xg = cross(g, ig_g);
        let tg = [ig1 * bg[0] + xg[0], xg[1], ig3 * bg[2] + xg[2]];
        let ip_w = [ip1 * op[0], ip2 * op[1], ip3 * op[2]];
        let xp = cross(op, ip_w);
        let tp = [ip1 * bp[0] + xp[0], ip2 * bp[1] + xp[1], ip3 * bp[2] + xp[2]];
        // The pendulum's torque in gimbal axes, Rx(β) t_P.
        let tpg = [tp[0], cb * tp[1] - sb * tp[2], sb * tp[1] + cb * tp[2]];

        // Pendulum centre of mass.
        let r = [zero, l * sb, -l * cb];
        let rho = [r_s * z[0], r_s * z[1] + r[1], r_s * z[2] + r[2]];
        let pxr = cross(pg, r);
        let a_rot = cross(bpg, r);
        let cen = cross(pg, pxr);
        let bv = [a_rot[0] + cen[0], a_rot[1] + cen[1], a_rot[2] + cen[2]];
        let gr = p.g;
        let h = [bv[0] + gr * z[0], bv[1] + gr * z[1], bv[2] + gr * z[2]];

        // Pendulum rotational block on (ω̃₂ − ḋ, ω̃₃).
        let (c2, s2, cs) = (cb * cb, sb * sb, cb * sb);
        let k11 = ip2 * c2 + ip3 * s2;
        let k12 = p.ip23 * cs;
        let k22 = ip2 * s2 + ip3 * c2;
        let rho2 = rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2];
        let (r2, r3) = (r[1], r[2]);

        let mut m = [[zero; 5]; 5];
        m[0][0] = is + mcr2 * (1.0 - z[0] * z[0]) + ig1 + ip1 + mp * (rho2 - rho[0] * rho[0]);
        m[0][1] = -mcr2 * z[0] * z[1] - mp * rho[0] * rho[1];
        m[0][2] = -mcr2 * z[0] * z[2] - mp * rho[0] * rho[2];
        m[1][1] = is + mcr2 * (1.0 - z[1] * z[1]) + ig2 + k11 + mp * (rho2 - rho[1] * rho[1]);
        m[1][2] = -mcr2 * z[1] * z[2] + k12 - mp * rho[1] * rho[2];
        m[2][2] = is + mcr2 * (1.0 - z[2] * z[2]) + ig3 + k22 + mp * (rho2 - rho[2] * rho[2]);
        m[0][3] = zero;
        m[1][3] = -ig2 - k11 - mp * r3 * rho[2];
        m[2][3] = -k12 + mp * r3 * rho[1];
        m[3][3] = ig2 + k11 + mp * r3 * r3;
        m[0][4] = ip1 + mp * (rho[1] * r2 + rho[2] * r3);
        m[1][4] = -mp * rho[0] * r2;
        m[2][4] = -mp * rho[0] * r3;
        m[3][4] = zero;
        m[4][4] = p.m44.lift();

        let rh = cross(rho, h);
        let free = Torqueless {
            f: [-tg[0] - tpg[0] - mp * rh[0], -tg[1] - tpg[1] - mp * rh[1], -tg[2] - tpg[2] - mp * rh[2]],
            drive: [p.cd * a4, tg[1], tpg[1], mp * r3 * h[0]],
            steer: [p.cs * a5, tpg[0], mp * (r3 * h[1] - r2 * h[2])],
        };
        (m, free, Bias { rho, r, bv })
    }

    /// ξ = (R_Gᵀ ω̇, d̈, β̈) in the gimbal basis at the state of `pr`, with
    /// torques `inp` = (τ_d, τ_s).
    #[inline(always)]
    fn solve<T: WithParam<P>>(&self, pr: &Prepared<T>, inp: [T; 2]) -> Result<[T; 5], NonFiniteState>
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        // Cholesky: on duals the values' factor also solves the tangents
        // (`Scalar::solve_spd5`); on lanes a lane that is not positive
        // definite comes back NaN (never `None`).
        T::solve_spd5(&pr.m, &pr.free.forces(inp)).ok_or(NonFiniteState)
    }

    /// The state derivative without the finiteness check (`Err` only when
    /// the 5×5 solve refuses, which it never does on lanes).
    #[inline(always)]
    pub(crate) fn derivative_raw<T: WithParam<P>>(
        &self,
        y: &[T; N_QSTATES],
        u: [T; 2],
    ) -> Result<[T; N_QSTATES], NonFiniteState>
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let pr = self.prepare(y);
        let xi = self.solve(&pr, u)?;
        Ok(self.derivative_from(y, &pr.fr.g, xi))
    }

    #[inline(always)]
    fn assemble<T: WithParam<P>>(&self, y: &[T; N_QSTATES], wd: [T; 3], xi: [T; 5]) -> [T; N_QSTATES]
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let r = self.r;
        let (w0, w1, w2) = (y[IW], y[IW + 1], y[IW + 2]);
        let (qw, qx, qy, qz) = (y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]);
        // q̇ = ½ (0, ω) ⊗ q = ½ (−ω·v, qw ω + ω × v).
        [
            r * w1,
            -r * w0,
            -0.5 * (w0 * qx + w1 * qy + w2 * qz),
            0.5 * (qw * w0 + w1 * qz - w2 * qy),
            0.5 * (qw * w1 + w2 * qx - w0 * qz),
            0.5 * (qw * w2 + w0 * qy - w1 * qx),
            y[IDD],
            y[IBD],
            wd[0],
            wd[1],
            wd[2],
            xi[3],
            xi[4],
        ]
    }

    #[inline(always)]
    fn energy_t<T: WithParam<P>>(&self, fr: &Frame<T>) -> T
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let p = self;
        let (sb, cb, z) = (fr.sb, fr.cb, fr.z);
        let [a1, a2, a3, a4, a5] = fr.a;
        let om = [a1, a2, a3];
        let g = [a1, a2 - a4, a3];
        let op = [a1 + a5, cb * g[1] + sb * g[2], cb * g[2] - sb * g[1]];
        let r = [T::cst(0.0), p.l * sb, -p.l * cb];
        let rz = [p.r * z[0], p.r * z[1], p.r * z[2]];
        let rho = [rz[0], rz[1] + r[1], rz[2] + r[2]];
        let vc = cross(om, rz);
        let wr = cross(om, rho);
        let vp = [wr[0] - r[2] * a4, wr[1] - r[2] * a5, wr[2] + r[1] * a5];
        let t = 0.5
            * (p.mc * dot(vc, vc)
                + p.is * dot(om, om)
                + p.ig[0] * g[0] * g[0]
                + p.ig[1] * g[1] * g[1]
                + p.ig[2] * g[2] * g[2]
                + p.ip[0] * op[0] * op[0]
                + p.ip[1] * op[1] * op[1]
                + p.ip[2] * op[2] * op[2]
                + p.mp * dot(vp, vp));
        t + p.mpg * dot(z, r)
    }

    /// The state derivative and the outputs (order of [`OUTPUT_NAMES`])
    /// without the finiteness check.
    #[inline(always)]
    #[allow(clippy::type_complexity)] // two fixed-size arrays
    pub(crate) fn derivative_and_outputs_raw<T: WithParam<P>>(
        &self,
        y: &[T; N_QSTATES],
        inp: [T; 2],
    ) -> Result<([T; N_QSTATES], [T; N_OUTPUTS]), NonFiniteState>
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let pr = self.prepare(y);
        let xi = self.solve(&pr, inp)?;
        Ok(self.outputs_prepared(y, &pr, xi))
    }

    /// The state derivative and the outputs at the `y` of `pr` from its
    /// solution ξ (the outputs of [`Self::derivative_and_outputs_raw`];
    /// [`super::lanes`] calls it with its own factor of `pr.m`).
    #[inline(always)]
    #[allow(clippy::type_complexity)] // two fixed-size arrays
    pub(crate) fn outputs_prepared<T: WithParam<P>>(
        &self,
        y: &[T; N_QSTATES],
        pr: &Prepared<T>,
        xi: [T; 5],
    ) -> ([T; N_QSTATES], [T; N_OUTPUTS])
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let p = self;
        let (fr, b) = (&pr.fr, &pr.bias);
        let wd = to_world(&fr.g, [xi[0], xi[1], xi[2]]);
        let yd = self.assemble(y, wd, xi);
        let z = fr.z;
        let om = [xi[0], xi[1], xi[2]];
        // Accelerations in gimbal axes: a_C = R ξ × z; a_p = ξ × ρ + joints + bias.
        let rz = [p.r * z[0], p.r * z[1], p.r * z[2]];
        let ac = cross(om, rz);
        let xr = cross(om, b.rho);
        let (r2, r3) = (b.r[1], b.r[2]);
        let ap = [xr[0] - r3 * xi[3] + b.bv[0], xr[1] - r3 * xi[4] + b.bv[1], xr[2] + r2 * xi[4] + b.bv[2]];
        let mc = p.mc;
        let mg = p.mtg;
        let fg = [
            mc * ac[0] + p.mp * ap[0] + mg * z[0],
            mc * ac[1] + p.mp * ap[1] + mg * z[1],
            mc * ac[2] + p.mp * ap[2] + mg * z[2],
        ];
        let f = to_world(&fr.g, fg);
        let rw = to_world(&fr.g, b.r);
        let qn = (y[IQ] * y[IQ] + y[IQ + 1] * y[IQ + 1] + y[IQ + 2] * y[IQ + 2] + y[IQ + 3] * y[IQ + 3]).sqrt();
        // The frame is a pure function of y: the energy from it equals
        // `energy(y)` bit for bit.
        let out = [
            y[IX],
            y[IY],
            yd[IX],
            yd[IY],
            y[IQ] / qn,
            y[IQ + 1] / qn,
            y[IQ + 2] / qn,
            y[IQ + 3] / qn,
            y[IX] + rw[0],
            y[IY] + rw[1],
            p.r + rw[2],
            self.energy_t(fr),
            f[0],
            f[1],
            f[2],
            y[IB],
            y[IBD],
            y[ID],
            y[IDD],
            y[IW],
            y[IW + 1],
            y[IW + 2],
            fr.a[0],
            fr.a[1] - fr.a[3],
            fr.a[2],
            ac[0] + p.g * z[0],
            ac[1] + p.g * z[1],
            ac[2] + p.g * z[2],
        ];
        (yd, out)
    }

    /// What a derivative at `y` needs that the torques do not change: the
    /// gimbal axes, the mass matrix, the right-hand side without the
    /// torques and the velocity products. Every evaluation starts here;
    /// [`super::lanes`] factors the matrix once for two of them at one state.
    #[inline(always)]
    pub(crate) fn prepare<T: WithParam<P>>(&self, y: &[T; N_QSTATES]) -> Prepared<T>
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let fr = frame(y);
        let (m, free, bias) = self.system(&fr);
        Prepared { fr, m, free, bias }
    }

    /// The state derivative at `y` from its solution ξ, with the gimbal
    /// axes `g` (columns of R_G) of `y` (the derivative of
    /// [`Self::derivative_raw`]).
    #[inline(always)]
    pub(crate) fn derivative_from<T: WithParam<P>>(
        &self,
        y: &[T; N_QSTATES],
        g: &[[T; 3]; 3],
        xi: [T; 5],
    ) -> [T; N_QSTATES]
    where
        f64: Mixed<T>,
        P: Param<T>,
    {
        let wd = to_world(g, [xi[0], xi[1], xi[2]]);
        self.assemble(y, wd, xi)
    }
}

/// [`Coeffs::prepare`]: one state's torque-free part of the equations.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prepared<T> {
    fr: Frame<T>,
    /// The mass matrix in the gimbal basis (upper triangle).
    pub(crate) m: [[T; 5]; 5],
    /// The right-hand side without the torques.
    pub(crate) free: Torqueless<T>,
    bias: Bias<T>,
}

impl<T: Copy> Prepared<T> {
    /// The gimbal axes in world components (columns of R_G).
    pub(crate) fn g(&self) -> [[T; 3]; 3] {
        self.fr.g
    }
}

/// The model in the singularity-free state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuatModel {
    p: Params,
    k: Coeffs<f64>,
}

/// The parameters as the equations read them, and the constants derived
/// from them alone: `f64` for the `f64` and dual paths, a lane type (one
/// robot per lane) for [`super::lanes`]. The derived constants are computed
/// once in `f64` by [`Coeffs::new`] (the very operations, in the same order,
/// the equations did inline before) and packed per lane from there, so every
/// lane sees the bits of its own scalar model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Coeffs<P> {
    pub(crate) r: P,
    pub(crate) l: P,
    pub(crate) mp: P,
    pub(crate) is: P,
    pub(crate) ig: [P; 3],
    pub(crate) ip: [P; 3],
    pub(crate) g: P,
    pub(crate) cd: P,
    pub(crate) cs: P,
    /// (m_shell + m_gimbal)·R·R.
    pub(crate) mcr2: P,
    /// I_pendulum_y − I_pendulum_z.
    pub(crate) ip23: P,
    /// I_pendulum_x + m_pendulum·l·l.
    pub(crate) m44: P,
    /// m_shell + m_gimbal.
    pub(crate) mc: P,
    /// m_pendulum·g.
    pub(crate) mpg: P,
    /// total mass·g.
    pub(crate) mtg: P,
}

impl Coeffs<f64> {
    pub(crate) fn new(p: &Params) -> Self {
        Coeffs {
            r: p.R,
            l: p.l,
            mp: p.m_pendulum,
            is: p.I_shell,
            ig: [p.I_gimbal_x, p.I_gimbal_y, p.I_gimbal_z],
            ip: [p.I_pendulum_x, p.I_pendulum_y, p.I_pendulum_z],
            g: p.g,
            cd: p.damping_drive,
            cs: p.damping_steer,
            mcr2: (p.m_shell + p.m_gimbal) * p.R * p.R,
            ip23: p.I_pendulum_y - p.I_pendulum_z,
            m44: p.I_pendulum_x + p.m_pendulum * p.l * p.l,
            mc: p.m_shell + p.m_gimbal,
            mpg: p.m_pendulum * p.g,
            mtg: p.total_mass() * p.g,
        }
    }
}

impl QuatModel {
    /// A model with these parameters (validate them first).
    pub fn new(p: Params) -> Self {
        QuatModel { p, k: Coeffs::new(&p) }
    }

    /// The parameters in the form the equations read them.
    pub(crate) fn coeffs(&self) -> &Coeffs<f64> {
        &self.k
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.p
    }

    /// The derivative of the speeds, (ω̇ world, d̈, β̈).
    pub fn speeds_dot(&self, y: &QState, inp: Inputs) -> Result<[f64; 5], NonFiniteState> {
        let pr = self.k.prepare(y);
        let xi = self.k.solve(&pr, [inp.tau_drive, inp.tau_steer])?;
        let wd = to_world(&pr.fr.g, [xi[0], xi[1], xi[2]]);
        let out = [wd[0], wd[1], wd[2], xi[3], xi[4]];
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(NonFiniteState)
        }
    }

    /// The state derivative ẏ = f(y, inputs).
    #[inline]
    pub fn derivative(&self, y: &QState, inp: Inputs) -> Result<QState, NonFiniteState> {
        self.derivative_t(y, [inp.tau_drive, inp.tau_steer])
    }

    /// The state derivative on dual numbers: `y` and `u` = (τ_d, τ_s) carry
    /// `N` seeded directions, the result their images under the Jacobian of
    /// f (see [`super::ad`] for the ready-made products).
    #[inline]
    pub fn derivative_dual<const N: usize>(
        &self,
        y: &[Dual<N>; N_QSTATES],
        u: &[Dual<N>; 2],
    ) -> Result<[Dual<N>; N_QSTATES], NonFiniteState> {
        self.derivative_t(y, *u)
    }

    /// The one generic derivative behind [`Self::derivative`] and
    /// [`Self::derivative_dual`].
    #[inline(always)]
    pub(crate) fn derivative_t<T: Scalar>(
        &self,
        y: &[T; N_QSTATES],
        u: [T; 2],
    ) -> Result<[T; N_QSTATES], NonFiniteState>
    where
        f64: Mixed<T>,
    {
        let out = self.k.derivative_raw(y, u)?;
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(NonFiniteState)
        }
    }

    /// The reduced mass matrix M(q) of the state's own speeds (ω world, ḋ,
    /// β̇), so that the kinetic energy is ½ wᵀ M w.
    pub fn mass_matrix(&self, y: &QState) -> Matrix5<f64> {
        let fr = frame(y);
        let (m, _, _) = self.k.system(&fr);
        let mut mg = Matrix5::zeros();
        for i in 0..5 {
            for j in i..5 {
                mg[(i, j)] = m[i][j];
                mg[(j, i)] = m[i][j];
            }
        }
        // w̃ = T w with T = blockdiag(R_Gᵀ, 1, 1): M = Tᵀ M̃ T.
        let mut t = Matrix5::identity();
        for i in 0..3 {
            for j in 0..3 {
                t[(i, j)] = fr.g[i][j];
            }
        }
        t.transpose() * mg * t
    }

    /// A lower bound of the smallest eigenvalue of the reduced mass matrix,
    /// valid in every configuration: the rotational kinetic energy alone,
    /// with each body inertia replaced by its smallest principal moment,
    /// splits in the gimbal basis into e_z: (I_s + I_g + I_p) ω₃²;
    /// e_y: I_s ω₂² + (I_g + I_p)(ω₂ − ḋ)²; e_x: (I_s + I_g) ω₁² + I_p (ω₁ + β̇)².
    pub fn lambda_min_bound(&self) -> f64 {
        let p = &self.p;
        let ig = p.I_gimbal_x.min(p.I_gimbal_y).min(p.I_gimbal_z);
        let ip = p.I_pendulum_x.min(p.I_pendulum_y).min(p.I_pendulum_z);
        let is = p.I_shell;
        // λ_min of a x² + b (x ± y)²: ((a + 2b) − √(a² + 4b²)) / 2.
        let two = |a: f64, b: f64| 0.5 * ((a + 2.0 * b) - (a * a + 4.0 * b * b).sqrt());
        (is + ig + ip).min(two(is, ig + ip)).min(two(is + ig, ip))
    }

    /// An upper bound of the trace (so of the largest eigenvalue) of the
    /// reduced mass matrix, valid in every configuration (|ρ| ≤ R + l).
    pub fn trace_bound(&self) -> f64 {
        let p = &self.p;
        let mc = p.m_shell + p.m_gimbal;
        let ig = p.I_gimbal_x + 2.0 * p.I_gimbal_y + p.I_gimbal_z;
        let ipr = 2.0 * p.I_pendulum_x + p.I_pendulum_y + p.I_pendulum_z + p.I_pendulum_y.max(p.I_pendulum_z);
        2.0 * mc * p.R * p.R + 3.0 * p.I_shell + ig + ipr + p.m_pendulum * (2.0 * (p.R + p.l).powi(2) + 2.0 * p.l * p.l)
    }

    /// Total energy T + P (docs/model.md), J.
    pub fn energy(&self, y: &QState) -> f64 {
        self.k.energy_t(&frame(y))
    }

    /// Power into the system by the motors less the damping losses, W (docs/model.md's dE/dt).
    pub fn power(&self, y: &QState, inp: Inputs) -> f64 {
        let (rel, bd) = (y[IDD], y[IBD]);
        inp.tau_drive * rel + inp.tau_steer * bd - self.p.damping_drive * rel * rel - self.p.damping_steer * bd * bd
    }

    /// Pendulum centre of mass, world frame, m.
    pub fn pendulum_position(&self, y: &QState) -> [f64; 3] {
        let fr = frame(y);
        let rw = to_world(&fr.g, [0.0, self.p.l * fr.sb, -self.p.l * fr.cb]);
        [y[IX] + rw[0], y[IY] + rw[1], self.p.R + rw[2]]
    }

    /// Ground force on the shell at the contact point, world frame, N.
    pub fn contact_force(&self, y: &QState, inp: Inputs) -> Result<[f64; 3], NonFiniteState> {
        Ok(self.derivative_and_outputs(y, inp)?.1.contact())
    }

    /// The state derivative and every chart-free output together (the
    /// contact force and the accelerometer depend on the inputs).
    pub fn derivative_and_outputs(
        &self,
        y: &QState,
        inp: Inputs,
    ) -> Result<(QState, ChartFreeOutputs), NonFiniteState> {
        let (yd, out) = self.derivative_and_outputs_t(y, [inp.tau_drive, inp.tau_steer])?;
        Ok((yd, ChartFreeOutputs::from_array(&out)))
    }

    /// The state derivative and the outputs (order of [`OUTPUT_NAMES`]) on
    /// dual numbers; see [`Self::derivative_dual`].
    #[allow(clippy::type_complexity)] // two fixed-size arrays of duals
    pub fn derivative_and_outputs_dual<const N: usize>(
        &self,
        y: &[Dual<N>; N_QSTATES],
        u: &[Dual<N>; 2],
    ) -> Result<([Dual<N>; N_QSTATES], [Dual<N>; N_OUTPUTS]), NonFiniteState> {
        self.derivative_and_outputs_t(y, *u)
    }

    /// The one generic body behind [`Self::derivative_and_outputs`] and
    /// [`Self::derivative_and_outputs_dual`].
    #[inline(always)]
    #[allow(clippy::type_complexity)] // two fixed-size arrays
    pub(crate) fn derivative_and_outputs_t<T: Scalar>(
        &self,
        y: &[T; N_QSTATES],
        inp: [T; 2],
    ) -> Result<([T; N_QSTATES], [T; N_OUTPUTS]), NonFiniteState>
    where
        f64: Mixed<T>,
    {
        let (yd, out) = self.k.derivative_and_outputs_raw(y, inp)?;
        let finite = yd.iter().all(|v| v.is_finite()) && CHECKED_OUTPUTS.iter().all(|&i| out[i].is_finite());
        if finite {
            Ok((yd, out))
        } else {
            Err(NonFiniteState)
        }
    }

    /// Every chart-free output at state `y` with inputs `inp` in force.
    pub fn outputs(&self, y: &QState, inp: Inputs) -> Result<ChartFreeOutputs, NonFiniteState> {
        Ok(self.derivative_and_outputs(y, inp)?.1)
    }
}

impl ChartFreeOutputs {
    /// (`contact_fx`, `contact_fy`, `contact_fz`).
    pub fn contact(&self) -> [f64; 3] {
        [self.contact_fx, self.contact_fy, self.contact_fz]
    }
}

/// Σ_k v_k·g_k: gimbal-axes components to world components.
#[inline(always)]
fn to_world<T: Scalar>(g: &[[T; 3]; 3], v: [T; 3]) -> [T; 3] {
    [
        v[0] * g[0][0] + v[1] * g[1][0] + v[2] * g[2][0],
        v[0] * g[0][1] + v[1] * g[1][1] + v[2] * g[2][1],
        v[0] * g[0][2] + v[1] * g[1][2] + v[2] * g[2][2],
    ]
}
