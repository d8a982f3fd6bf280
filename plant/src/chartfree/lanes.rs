//! The chart-free equations on several robots at once: a lane type
//! [`Lanes<L>`] of `L` `f64` (one robot per lane) implementing [`Scalar`],
//! a [`LaneModel`] whose parameters are packed per lane, and the derivative
//! and outputs of `L` robots with a run-time choice of the instruction set.
//!
//! **Bit-identity with the scalar model.** Every operation of [`Lanes`] is
//! the IEEE operation of each lane (`+ − × ÷` and `sqrt` are correctly
//! rounded, so a vector instruction gives the bits of the scalar one); no
//! operation is fused (Rust never contracts `a * b + c` into an FMA, and the
//! vector path does not even enable `fma`); `sin_cos` calls the scalar
//! `f64::sin_cos` lane by lane, the very libm functions of the `f64` path.
//! The equations are the generic ones of [`super::model`], in the same
//! order; the parameter-derived constants are computed in `f64` per robot
//! (`Coeffs::new`) and then packed. So each lane of [`derivative_lanes`]
//! equals [`QuatModel::derivative`] of its robot bit for bit, on either
//! path (tests/chartfree_lanes.rs), on any CPU. (Across different CPUs the
//! scalar bits themselves also depend on the platform libm's `sin`/`cos`,
//! which may pick an implementation per CPU at load time, glibc's FMA
//! variants for instance; both paths call the same one, so lane = scalar
//! still holds.)
//!
//! **Branches on values.** The equations have exactly these, each handled
//! per lane here: the positivity check of the Cholesky factorization (a
//! lane that is not positive definite comes out NaN, [`Lanes::solve_spd5`]
//! never answers `None`) and the finiteness checks of the derivative and
//! the outputs (a per-lane mask, [`LaneDerivative::ok`]). [`Scalar::re`]
//! (lane 0) and [`Scalar::is_finite`] (all lanes) are not called on the lane
//! path; `re` is read only by the AD step's renormalisation (`ad.rs`), and
//! the integrators' own branches (the quaternion renormalisation of
//! `HeldInputs::project`, Dormand–Prince step control) are outside this
//! module (a batched RK4 must mask the renormalisation per lane).
//!
//! **Run-time dispatch, and why not `pulp`.** One generic block function is
//! instantiated twice: inside `#[target_feature(enable = "avx2")]` (chosen
//! by `is_x86_feature_detected!("avx2")`) and plain (SSE2 on x86_64, NEON on
//! aarch64). The lanes are plain arrays with element-wise loops, which LLVM
//! turns into 256-bit `vaddpd/vmulpd/vdivpd/vsqrtpd` under the first and
//! 128-bit ones under the second. `pulp`'s `Arch::dispatch` does the same
//! kind of dispatch, but its x86 level (`x86-v3`, its default feature) is
//! x86-64-v3, AVX2 *with* FMA enabled, whereas here the enabled set is
//! exactly `avx2`, so no fused instruction can appear even by a later change
//! of code generation; it would also add `pulp` and `bytemuck` to a crate
//! every other crate compiles, for four element-wise operations, a square
//! root and a select. (`wide` fixes its instructions at compile time, so it
//! cannot give one binary for every x86_64.) `SPHEREBOT_SIMD=off` forces the
//! portable path ([`simd_path`] reports the path in use).

use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::OnceLock;

use super::dual::{cholesky_substitute, Mixed, Param, Scalar};
use super::model::{Coeffs, NonFiniteState, QState, QuatModel, Torqueless, N_OUTPUTS, N_QSTATES};
use crate::params::Params;

/// `L` `f64`, one robot per lane; every operation is per lane. Aligned to
/// 32 bytes (one AVX2 register) whatever `L`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes<const L: usize>(pub [f64; L]);

/// Four robots per value (one AVX2 register).
pub type F64x4 = Lanes<4>;

impl<const L: usize> Lanes<L> {
    /// Every lane `c`.
    #[inline(always)]
    pub fn splat(c: f64) -> Self {
        Lanes([c; L])
    }

    /// Lane `i` of each value of `v` (a robot's array out of the lanes).
    #[inline]
    pub fn lane<const N: usize>(v: &[Self; N], i: usize) -> [f64; N] {
        std::array::from_fn(|k| v[k].0[i])
    }

    /// The lanes of `N`-arrays, one array per robot (the inverse of [`Self::lane`]).
    #[inline]
    pub fn pack<const N: usize>(robots: &[[f64; N]; L]) -> [Self; N] {
        std::array::from_fn(|k| Lanes(std::array::from_fn(|i| robots[i][k])))
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut r = self.0;
        for v in r.iter_mut() {
            *v = f(*v);
        }
        Lanes(r)
    }

    #[inline(always)]
    fn zip(self, b: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut r = self.0;
        for (v, w) in r.iter_mut().zip(b.0) {
            *v = f(*v, w);
        }
        Lanes(r)
    }
}

macro_rules! lane_ops {
    ($($trait:ident, $f:ident, $op:tt;)*) => {$(
        impl<const L: usize> $trait for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: Self) -> Self {
                self.zip(b, |x, y| x $op y)
            }
        }
        impl<const L: usize> $trait<f64> for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: f64) -> Self {
                self.map(|x| x $op b)
            }
        }
        impl<const L: usize> $trait<Lanes<L>> for f64 {
            type Output = Lanes<L>;
            #[inline(always)]
            fn $f(self, b: Lanes<L>) -> Lanes<L> {
                b.map(|y| self $op y)
            }
        }
    )*};
}
lane_ops! {
    Add, add, +;
    Sub, sub, -;
    Mul, mul, *;
    Div, div, /;
}

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|x| -x)
    }
}

impl<const L: usize> Mixed<Lanes<L>> for f64 {}

/// A lane type is its own parameter type: lane `i` holds robot `i`'s value.
impl<const L: usize> Param<Lanes<L>> for Lanes<L> {
    #[inline(always)]
    fn lift(self) -> Lanes<L> {
        self
    }
}

impl<const L: usize> Scalar for Lanes<L> {
    #[inline(always)]
    fn cst(c: f64) -> Self {
        Lanes::splat(c)
    }
    /// Lane 0 (not called on the lane path; see the module doc).
    #[inline(always)]
    fn re(self) -> f64 {
        self.0[0]
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    /// The scalar `f64::sin_cos` of each lane (the `f64` path's libm calls).
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (mut s, mut c) = ([0.0; L], [0.0; L]);
        for i in 0..L {
            (s[i], c[i]) = self.0[i].sin_cos();
        }
        (Lanes(s), Lanes(c))
    }
    /// Every lane is finite (not called on the lane path; the lane checks
    /// use [`Lanes::finite_mask`]).
    #[inline]
    fn is_finite(self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
    /// Per-lane Cholesky in the order of the `f64` factorization; a lane
    /// that is not positive definite is NaN in every component (the answer
    /// is never `None`).
    #[inline(always)]
    fn solve_spd5(m: &[[Self; 5]; 5], f: &[Self; 5]) -> Option<[Self; 5]> {
        Some(solve_spd5_block(m, f))
    }
}

impl<const L: usize> Lanes<L> {
    /// Which lanes are finite.
    #[inline(always)]
    pub fn finite_mask(self) -> [bool; L] {
        self.0.map(f64::is_finite)
    }
}

/// The Cholesky factorization of `dual::cholesky_factor` on lanes, with the
/// positivity check per lane (a failing lane's reciprocal diagonal is NaN,
/// which makes the lane's whole solution NaN), then the substitutions.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops read as the textbook factorization
fn solve_spd5_block<const L: usize>(m: &[[Lanes<L>; 5]; 5], f: &[Lanes<L>; 5]) -> [Lanes<L>; 5] {
    let (l, inv) = factor_block(m);
    cholesky_substitute(&l, &inv, f)
}

/// The Cholesky factor of [`solve_spd5_block`] (L below the diagonal and
/// the reciprocals of its diagonal; NaN in a lane not positive definite).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops read as the textbook factorization
#[allow(clippy::type_complexity)] // the factor and its diagonal
fn factor_block<const L: usize>(m: &[[Lanes<L>; 5]; 5]) -> ([[Lanes<L>; 5]; 5], [Lanes<L>; 5]) {
    let zero = Lanes::splat(0.0);
    let mut l = [[zero; 5]; 5];
    let mut inv = [zero; 5];
    for j in 0..5 {
        let mut d = m[j][j];
        for k in 0..j {
            d = d - l[j][k] * l[j][k];
        }
        let ij = (1.0 / d.sqrt()).zip(d, |v, d| if d.is_nan() || d <= 0.0 { f64::NAN } else { v });
        inv[j] = ij;
        for i in j + 1..5 {
            let mut s = m[j][i];
            for k in 0..j {
                s = s - l[i][k] * l[j][k];
            }
            l[i][j] = s * ij;
        }
    }
    (l, inv)
}

/// `L` robots' parameters, lane `i` from robot `i` (each validated by the
/// caller, as for [`QuatModel::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneModel<const L: usize> {
    k: Coeffs<Lanes<L>>,
}

impl<const L: usize> LaneModel<L> {
    /// The lane model of these robots' parameters.
    pub fn new(params: &[Params; L]) -> Self {
        let c: [Coeffs<f64>; L] = std::array::from_fn(|i| Coeffs::new(&params[i]));
        Self::from_coeffs(&c)
    }

    /// The lane model of these robots' models.
    pub fn from_models(models: &[QuatModel; L]) -> Self {
        let c: [Coeffs<f64>; L] = std::array::from_fn(|i| *models[i].coeffs());
        Self::from_coeffs(&c)
    }

    fn from_coeffs(c: &[Coeffs<f64>; L]) -> Self {
        let s = |f: &dyn Fn(&Coeffs<f64>) -> f64| Lanes(std::array::from_fn(|i| f(&c[i])));
        LaneModel {
            k: Coeffs {
                r: s(&|c| c.r),
                l: s(&|c| c.l),
                mp: s(&|c| c.mp),
                is: s(&|c| c.is),
                ig: std::array::from_fn(|k| s(&|c| c.ig[k])),
                ip: std::array::from_fn(|k| s(&|c| c.ip[k])),
                g: s(&|c| c.g),
                cd: s(&|c| c.cd),
                cs: s(&|c| c.cs),
                mcr2: s(&|c| c.mcr2),
                ip23: s(&|c| c.ip23),
                m44: s(&|c| c.m44),
                mc: s(&|c| c.mc),
                mpg: s(&|c| c.mpg),
                mtg: s(&|c| c.mtg),
            },
        }
    }
}

/// The derivative of `L` robots: the values by lane and which lanes are
/// valid (lane `i` is `Err(NonFiniteState)` in the scalar model exactly
/// when `ok[i]` is false).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneDerivative<const L: usize> {
    /// ẏ, lane `i` for robot `i` (meaningless where `ok[i]` is false).
    pub yd: [Lanes<L>; N_QSTATES],
    /// The robots whose derivative is finite.
    pub ok: [bool; L],
}

impl<const L: usize> LaneDerivative<L> {
    /// Robot `i`'s result, as [`QuatModel::derivative`] gives it.
    pub fn robot(&self, i: usize) -> Result<QState, NonFiniteState> {
        if self.ok[i] {
            Ok(Lanes::lane(&self.yd, i))
        } else {
            Err(NonFiniteState)
        }
    }
}

/// The derivative and the outputs of `L` robots (outputs in the order of
/// [`super::model::OUTPUT_NAMES`]), and which lanes are valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneOutputs<const L: usize> {
    /// ẏ by lane.
    pub yd: [Lanes<L>; N_QSTATES],
    /// The chart-free outputs by lane.
    pub out: [Lanes<L>; N_OUTPUTS],
    /// The robots whose derivative and checked outputs are finite (as
    /// [`QuatModel::derivative_and_outputs`] checks them).
    pub ok: [bool; L],
}

impl<const L: usize> LaneOutputs<L> {
    /// Robot `i`'s (ẏ, outputs as an array), as
    /// [`QuatModel::derivative_and_outputs`] gives them.
    #[allow(clippy::type_complexity)] // two fixed-size arrays
    pub fn robot(&self, i: usize) -> Result<(QState, [f64; N_OUTPUTS]), NonFiniteState> {
        if self.ok[i] {
            Ok((Lanes::lane(&self.yd, i), Lanes::lane(&self.out, i)))
        } else {
            Err(NonFiniteState)
        }
    }
}

#[inline(always)]
fn all_finite<const L: usize>(v: &[Lanes<L>], mut ok: [bool; L]) -> [bool; L] {
    for x in v {
        let m = x.finite_mask();
        for i in 0..L {
            ok[i] &= m[i];
        }
    }
    ok
}

/// The generic block behind both paths.
#[inline(always)]
fn derivative_block<const L: usize>(
    m: &LaneModel<L>,
    y: &[Lanes<L>; N_QSTATES],
    u: &[Lanes<L>; 2],
) -> LaneDerivative<L> {
    match m.k.derivative_raw(y, *u) {
        Ok(yd) => LaneDerivative { yd, ok: all_finite(&yd, [true; L]) },
        // Unreachable: the lane solve never refuses.
        Err(NonFiniteState) => LaneDerivative { yd: [Lanes::splat(f64::NAN); N_QSTATES], ok: [false; L] },
    }
}

#[inline(always)]
fn outputs_block<const L: usize>(m: &LaneModel<L>, y: &[Lanes<L>; N_QSTATES], u: &[Lanes<L>; 2]) -> LaneOutputs<L> {
    match m.k.derivative_and_outputs_raw(y, *u) {
        Ok((yd, out)) => {
            let checked = super::model::CHECKED_OUTPUTS.map(|i| out[i]);
            LaneOutputs { yd, out, ok: all_finite(&checked, all_finite(&yd, [true; L])) }
        }
        Err(NonFiniteState) => LaneOutputs {
            yd: [Lanes::splat(f64::NAN); N_QSTATES],
            out: [Lanes::splat(f64::NAN); N_OUTPUTS],
            ok: [false; L],
        },
    }
}

/// The instruction set a lane function runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdPath {
    /// x86_64 with AVX2 (no FMA): 256-bit registers.
    Avx2,
    /// The baseline of the target (SSE2 on x86_64, NEON on aarch64).
    Portable,
}

/// The environment variable that forces [`SimdPath::Portable`] when set to `off`.
pub const SIMD_ENV: &str = "SPHEREBOT_SIMD";

/// The path chosen for a value of [`SIMD_ENV`] on this CPU: `off` forces
/// the portable path, anything else (or nothing) takes AVX2 where the CPU
/// has it.
pub fn path_for(env: Option<&str>) -> SimdPath {
    if env.map(str::trim) == Some("off") {
        SimdPath::Portable
    } else if avx2_available() {
        SimdPath::Avx2
    } else {
        SimdPath::Portable
    }
}

/// The path the lane functions use in this process ([`path_for`] of
/// [`SIMD_ENV`], read once).
pub fn simd_path() -> SimdPath {
    static PATH: OnceLock<SimdPath> = OnceLock::new();
    *PATH.get_or_init(|| path_for(std::env::var(SIMD_ENV).ok().as_deref()))
}

/// Every path this CPU can run (the portable one always).
pub fn available_paths() -> Vec<SimdPath> {
    let mut v = vec![SimdPath::Portable];
    if avx2_available() {
        v.push(SimdPath::Avx2);
    }
    v
}

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// What a second evaluation at the same state needs, whatever its torques:
/// the gimbal axes, the Cholesky factor of the mass matrix and the
/// right-hand side without the torques. The outputs at the end of a fleet
/// step and the first derivative of the next step are taken at one state
/// with different torques; this is what they share (the two `sin_cos`, the
/// mass matrix and its factor), the bits of each unchanged.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LanePrepared<const L: usize> {
    g: [[Lanes<L>; 3]; 3],
    l: [[Lanes<L>; 5]; 5],
    inv: [Lanes<L>; 5],
    free: Torqueless<Lanes<L>>,
}

/// [`outputs_block`], and what it shares with a derivative at `y`.
#[inline(always)]
fn outputs_prepare_block<const L: usize>(
    m: &LaneModel<L>,
    y: &[Lanes<L>; N_QSTATES],
    u: &[Lanes<L>; 2],
) -> (LaneOutputs<L>, LanePrepared<L>) {
    // The operations of `derivative_and_outputs_raw` on lanes: the frame and
    // the torque-free system, the torques, the factor, the substitutions.
    let pr = m.k.prepare(y);
    let (l, inv) = factor_block(&pr.m);
    let xi = cholesky_substitute(&l, &inv, &pr.free.forces(*u));
    let (yd, out) = m.k.outputs_prepared(y, &pr, xi);
    let checked = super::model::CHECKED_OUTPUTS.map(|i| out[i]);
    let ok = all_finite(&checked, all_finite(&yd, [true; L]));
    (LaneOutputs { yd, out, ok }, LanePrepared { g: pr.g(), l, inv, free: pr.free })
}

/// [`derivative_block`] at the state `p` was prepared at, with torques `u`.
#[inline(always)]
fn derivative_prepared_block<const L: usize>(
    m: &LaneModel<L>,
    y: &[Lanes<L>; N_QSTATES],
    p: &LanePrepared<L>,
    u: &[Lanes<L>; 2],
) -> LaneDerivative<L> {
    let xi = cholesky_substitute(&p.l, &p.inv, &p.free.forces(*u));
    let yd = m.k.derivative_from(y, &p.g, xi);
    LaneDerivative { yd, ok: all_finite(&yd, [true; L]) }
}

/// One instantiation of the lane functions, each out of line (so its body
/// is compiled once per instantiation, not at every caller), under the
/// attributes given (a target feature).
macro_rules! instantiation {
    ($(#[$cfg:meta])* mod $name:ident $(, #[$feature:meta])?) => {
        $(#[$cfg])*
        pub(crate) mod $name {
            use super::*;

            #[inline(never)]
            $(#[$feature])?
            pub(crate) fn derivative<const L: usize>(
                m: &LaneModel<L>,
                y: &[Lanes<L>; N_QSTATES],
                u: &[Lanes<L>; 2],
            ) -> LaneDerivative<L> {
                derivative_block(m, y, u)
            }

            #[inline(never)]
            $(#[$feature])?
            pub(crate) fn outputs<const L: usize>(
                m: &LaneModel<L>,
                y: &[Lanes<L>; N_QSTATES],
                u: &[Lanes<L>; 2],
            ) -> LaneOutputs<L> {
                outputs_block(m, y, u)
            }

            #[inline(never)]
            $(#[$feature])?
            #[allow(clippy::type_complexity)] // the outputs and the shared part
            pub(crate) fn outputs_prepare<const L: usize>(
                m: &LaneModel<L>,
                y: &[Lanes<L>; N_QSTATES],
                u: &[Lanes<L>; 2],
            ) -> (LaneOutputs<L>, LanePrepared<L>) {
                outputs_prepare_block(m, y, u)
            }

            #[inline(never)]
            $(#[$feature])?
            pub(crate) fn derivative_prepared<const L: usize>(
                m: &LaneModel<L>,
                y: &[Lanes<L>; N_QSTATES],
                p: &LanePrepared<L>,
                u: &[Lanes<L>; 2],
            ) -> LaneDerivative<L> {
                derivative_prepared_block(m, y, p, u)
            }

            $(#[$feature])?
            pub(super) fn solve<const L: usize>(m: &[[Lanes<L>; 5]; 5], f: &[Lanes<L>; 5]) -> [Lanes<L>; 5] {
                solve_spd5_block(m, f)
            }
        }
    };
}

// Only `avx2` is enabled (never `fma`): the arithmetic stays unfused.
instantiation!(#[cfg(target_arch = "x86_64")] mod avx2, #[target_feature(enable = "avx2")]);
// The target's baseline (SSE2 on x86_64, NEON on aarch64).
instantiation!(mod portable);

/// Runs `avx` if `path` is [`SimdPath::Avx2`] and the CPU has AVX2, else `portable`.
macro_rules! dispatch {
    ($path:expr, $avx:expr, $portable:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if $path == SimdPath::Avx2 && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the `avx2` target feature of the callee is present
                // on this CPU (detected on the line above).
                return unsafe { $avx };
            }
        }
        $portable
    }};
}

/// The derivative of `L` robots on the path of [`simd_path`].
pub fn derivative_lanes<const L: usize>(
    m: &LaneModel<L>,
    y: &[Lanes<L>; N_QSTATES],
    u: &[Lanes<L>; 2],
) -> LaneDerivative<L> {
    derivative_lanes_on(simd_path(), m, y, u)
}

/// The derivative of `L` robots on `path` (the portable one if the CPU
/// lacks AVX2).
#[allow(unsafe_code)] // the AVX2 call of `dispatch!`, after detection
pub fn derivative_lanes_on<const L: usize>(
    path: SimdPath,
    m: &LaneModel<L>,
    y: &[Lanes<L>; N_QSTATES],
    u: &[Lanes<L>; 2],
) -> LaneDerivative<L> {
    dispatch!(path, avx2::derivative(m, y, u), portable::derivative(m, y, u))
}

/// The derivative and outputs of `L` robots on the path of [`simd_path`].
pub fn derivative_and_outputs_lanes<const L: usize>(
    m: &LaneModel<L>,
    y: &[Lanes<L>; N_QSTATES],
    u: &[Lanes<L>; 2],
) -> LaneOutputs<L> {
    derivative_and_outputs_lanes_on(simd_path(), m, y, u)
}

/// The derivative and outputs of `L` robots on `path`.
#[allow(unsafe_code)] // the AVX2 call of `dispatch!`, after detection
pub fn derivative_and_outputs_lanes_on<const L: usize>(
    path: SimdPath,
    m: &LaneModel<L>,
    y: &[Lanes<L>; N_QSTATES],
    u: &[Lanes<L>; 2],
) -> LaneOutputs<L> {
    dispatch!(path, avx2::outputs(m, y, u), portable::outputs(m, y, u))
}

/// M x = f for `L` symmetric 5×5 systems (upper triangles read) on `path`;
/// a lane whose M is not positive definite is NaN.
#[allow(unsafe_code)] // the AVX2 call of `dispatch!`, after detection
pub fn solve_spd5_lanes_on<const L: usize>(path: SimdPath, m: &[[Lanes<L>; 5]; 5], f: &[Lanes<L>; 5]) -> [Lanes<L>; 5] {
    dispatch!(path, avx2::solve(m, f), portable::solve(m, f))
}
