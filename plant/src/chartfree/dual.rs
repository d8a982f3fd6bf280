//! The scalar types the chart-free equations run on: `f64`, and forward-mode
//! dual numbers [`Dual<N>`] carrying `N` directional derivatives at once.
//!
//! The equations in [`super::model`] are written once, generic over
//! [`Scalar`]. Instantiated with `f64` they compile to exactly the code they
//! replaced (every operation in the same order, constants as plain `f64`), so
//! the plant's results are bit-identical. Instantiated with `Dual<N>`, every
//! value carries its first derivatives along `N` seeded directions, exact to
//! rounding (no step size, no truncation error).
//!
//! **Why an own dual type, not `num-dual`.** The `num-dual` crate (0.15,
//! nalgebra 0.35 / simba 0.10, the versions this workspace already builds)
//! implements nalgebra's `RealField`/`ComplexField` for its duals, which
//! makes nalgebra's own algorithms run on them. The chart-free equations use
//! none of nalgebra's algorithms (they are unrolled 3-vectors and a 5×5
//! Cholesky), and need only `+ − × ÷`, `sqrt` and `sin_cos`, where one
//! operand is very often a model parameter: here a parameter stays an `f64`
//! and `f64 × Dual<N>` costs `N + 1` multiplications, not `2N + 1`. The type
//! below is some 200 lines, adds no dependency and no build time (`num-dual`
//! would add itself, `num-traits` and its `simba`/`approx` feature set to the
//! plant crate, which every other crate compiles), and keeps the f64 path
//! free of any wrapper. If the project later wants nalgebra's decompositions
//! on duals (second derivatives, hyper-duals), `num-dual` is the crate to
//! take.
//!
//! ```
//! use spherebot_plant::chartfree::dual::{Dual, Scalar};
//! // d/dx (x·sin x) at x = 2, exactly.
//! let x = Dual::<1>::variable(2.0, 0);
//! let (s, _) = x.sin_cos();
//! let y = x * s;
//! assert_eq!(y.re, 2.0 * 2f64.sin());
//! assert!((y.eps[0] - (2f64.sin() + 2.0 * 2f64.cos())).abs() < 1e-15);
//! ```

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real scalar the chart-free equations can run on: `f64` or [`Dual<N>`].
///
/// Arithmetic with `f64` on either side is part of the contract (the model's
/// parameters stay `f64`); the `f64`-on-the-left half is the trait [`Mixed`],
/// required as `where f64: Mixed<T>` by the generic functions.
pub trait Scalar:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The constant `c` (zero derivatives).
    fn cst(c: f64) -> Self;
    /// The value (real part).
    fn re(self) -> f64;
    /// √self.
    fn sqrt(self) -> Self;
    /// (sin self, cos self).
    fn sin_cos(self) -> (Self, Self);
    /// The value and every derivative are finite.
    fn is_finite(self) -> bool;
    /// Solve M x = f for a symmetric positive definite 5×5 M (upper
    /// triangle read), by Cholesky; `None` unless M is positive definite.
    fn solve_spd5(m: &[[Self; 5]; 5], f: &[Self; 5]) -> Option<[Self; 5]>;
}

/// `f64 ∘ T` for the four operations (implemented for `T = f64` and
/// `T = Dual<N>`).
pub trait Mixed<T>: Add<T, Output = T> + Sub<T, Output = T> + Mul<T, Output = T> + Div<T, Output = T> {}

/// A model parameter as the equations see it, for state scalar `T`:
/// `P ∘ T → T` for the four operations, negation, and the parameter as a
/// constant of `T`. `f64` is the parameter of the `f64` and dual paths (a
/// blanket impl); a lane type is its own parameter (one robot per lane,
/// [`super::lanes`]). Constants derived from parameters alone are computed
/// in `f64` beforehand (`model::Coeffs`), so no `P ∘ P` is needed.
pub trait Param<T>:
    Copy + Neg<Output = Self> + Add<T, Output = T> + Sub<T, Output = T> + Mul<T, Output = T> + Div<T, Output = T>
{
    /// The parameter as a constant of `T`.
    fn lift(self) -> T;
}

impl<T: Scalar> Param<T> for f64
where
    f64: Mixed<T>,
{
    #[inline(always)]
    fn lift(self) -> T {
        T::cst(self)
    }
}

/// `T ∘ P → T` for the four operations: a [`Scalar`] combined with the
/// parameter type `P` on the right (implemented for every such pair).
pub trait WithParam<P>:
    Scalar + Add<P, Output = Self> + Sub<P, Output = Self> + Mul<P, Output = Self> + Div<P, Output = Self>
{
}

impl<T, P> WithParam<P> for T where
    T: Scalar + Add<P, Output = T> + Sub<P, Output = T> + Mul<P, Output = T> + Div<P, Output = T>
{
}

impl Mixed<f64> for f64 {}
impl<const N: usize> Mixed<Dual<N>> for f64 {}

impl Scalar for f64 {
    #[inline(always)]
    fn cst(c: f64) -> Self {
        c
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn solve_spd5(m: &[[f64; 5]; 5], f: &[f64; 5]) -> Option<[f64; 5]> {
        let (l, inv) = cholesky_factor(m)?;
        Some(cholesky_substitute(&l, &inv, f))
    }
}

/// A dual number re + Σ eps\[k\]·ε_k with ε_j ε_k = 0: a value and its
/// derivatives along `N` directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub re: f64,
    /// The derivatives along the `N` seeded directions.
    pub eps: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A value with the given derivatives.
    #[inline(always)]
    pub fn new(re: f64, eps: [f64; N]) -> Self {
        Dual { re, eps }
    }

    /// The `k`-th independent variable at value `re` (derivative 1 along
    /// direction `k`, 0 along the others). Panics if `k >= N`.
    #[inline]
    pub fn variable(re: f64, k: usize) -> Self {
        let mut eps = [0.0; N];
        eps[k] = 1.0;
        Dual { re, eps }
    }

    #[inline(always)]
    fn map_eps(self, f: impl Fn(f64) -> f64) -> [f64; N] {
        let mut e = self.eps;
        for v in e.iter_mut() {
            *v = f(*v);
        }
        e
    }
}

impl<const N: usize> Scalar for Dual<N> {
    #[inline(always)]
    fn cst(c: f64) -> Self {
        Dual { re: c, eps: [0.0; N] }
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        let d = 0.5 / s;
        Dual { re: s, eps: self.map_eps(|e| e * d) }
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (Dual { re: s, eps: self.map_eps(|e| e * c) }, Dual { re: c, eps: self.map_eps(|e| -e * s) })
    }
    #[inline]
    fn is_finite(self) -> bool {
        self.re.is_finite() && self.eps.iter().all(|e| e.is_finite())
    }
    /// Differentiating M x = f gives M ẋ = ḟ − Ṁ x: the values' factor
    /// serves every direction, so the tangents cost two substitutions and
    /// one product with Ṁ each, not a factorization on duals.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // index loops over a symmetric matrix
    fn solve_spd5(m: &[[Self; 5]; 5], f: &[Self; 5]) -> Option<[Self; 5]> {
        let m0: [[f64; 5]; 5] = std::array::from_fn(|i| std::array::from_fn(|j| m[i][j].re));
        let (l, inv) = cholesky_factor(&m0)?;
        let x0 = cholesky_substitute(&l, &inv, &f.map(|v| v.re));
        let mut x = x0.map(|v| Dual { re: v, eps: [0.0; N] });
        for k in 0..N {
            let mut r = [0.0; 5];
            for i in 0..5 {
                let mut s = f[i].eps[k];
                for j in 0..5 {
                    // The upper triangle stands for the symmetric matrix.
                    let mij = if i <= j { m[i][j].eps[k] } else { m[j][i].eps[k] };
                    s -= mij * x0[j];
                }
                r[i] = s;
            }
            let t = cholesky_substitute(&l, &inv, &r);
            for i in 0..5 {
                x[i].eps[k] = t[i];
            }
        }
        Some(x)
    }
}

/// Sum and difference: value and tangents component by component.
macro_rules! componentwise {
    ($($trait:ident, $f:ident, $op:tt, $op_assign:tt;)*) => {$(
        impl<const N: usize> $trait for Dual<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: Self) -> Self {
                let mut eps = self.eps;
                for (e, be) in eps.iter_mut().zip(b.eps) {
                    *e $op_assign be;
                }
                Dual { re: self.re $op b.re, eps }
            }
        }
    )*};
}
componentwise! {
    Add, add, +, +=;
    Sub, sub, -, -=;
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // two arrays indexed alike
    fn mul(self, b: Self) -> Self {
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = self.eps[k] * b.re + self.re * b.eps[k];
        }
        Dual { re: self.re * b.re, eps }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // two arrays indexed alike
    fn div(self, b: Self) -> Self {
        let inv = 1.0 / b.re;
        let re = self.re / b.re;
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = (self.eps[k] - re * b.eps[k]) * inv;
        }
        Dual { re, eps }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Dual { re: -self.re, eps: self.map_eps(|e| -e) }
    }
}

impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, b: f64) -> Self {
        Dual { re: self.re + b, eps: self.eps }
    }
}

impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: f64) -> Self {
        Dual { re: self.re - b, eps: self.eps }
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: f64) -> Self {
        Dual { re: self.re * b, eps: self.map_eps(|e| e * b) }
    }
}

impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, b: f64) -> Self {
        let inv = 1.0 / b;
        Dual { re: self.re / b, eps: self.map_eps(|e| e * inv) }
    }
}

impl<const N: usize> Add<Dual<N>> for f64 {
    type Output = Dual<N>;
    #[inline(always)]
    fn add(self, b: Dual<N>) -> Dual<N> {
        Dual { re: self + b.re, eps: b.eps }
    }
}

impl<const N: usize> Sub<Dual<N>> for f64 {
    type Output = Dual<N>;
    #[inline(always)]
    fn sub(self, b: Dual<N>) -> Dual<N> {
        Dual { re: self - b.re, eps: b.map_eps(|e| -e) }
    }
}

impl<const N: usize> Mul<Dual<N>> for f64 {
    type Output = Dual<N>;
    #[inline(always)]
    fn mul(self, b: Dual<N>) -> Dual<N> {
        Dual { re: self * b.re, eps: b.map_eps(|e| self * e) }
    }
}

impl<const N: usize> Div<Dual<N>> for f64 {
    type Output = Dual<N>;
    #[inline(always)]
    fn div(self, b: Dual<N>) -> Dual<N> {
        let inv = 1.0 / b.re;
        let re = self * inv;
        let d = -re * inv;
        Dual { re: self / b.re, eps: b.map_eps(|e| e * d) }
    }
}

/// Plain `f64` arithmetic for generic bodies: inside a function bounded by
/// `where f64: Mixed<T>`, rustc resolves `f64 ∘ f64` against that bound
/// (and fails) before it looks at the impls, so f64-only subexpressions are
/// written with these.
pub(crate) mod f {
    #[inline(always)]
    pub(crate) fn mul(a: f64, b: f64) -> f64 {
        a * b
    }
    #[inline(always)]
    pub(crate) fn div(a: f64, b: f64) -> f64 {
        a / b
    }
}

/// The Cholesky factor M = L Lᵀ of a symmetric positive definite 5×5 `m`
/// (upper triangle read): L below the diagonal and the reciprocals of its
/// diagonal; `None` unless M is positive definite.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops read as the textbook factorization
pub(crate) fn cholesky_factor(m: &[[f64; 5]; 5]) -> Option<([[f64; 5]; 5], [f64; 5])> {
    let mut l = [[0.0; 5]; 5];
    let mut inv = [0.0; 5];
    for j in 0..5 {
        let mut d = m[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let ij = 1.0 / d.sqrt();
        inv[j] = ij;
        for i in j + 1..5 {
            let mut s = m[j][i];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s * ij;
        }
    }
    Some((l, inv))
}

/// x = (L Lᵀ)⁻¹ f, with the factor of [`cholesky_factor`] (generic so that
/// the lanes of `super::lanes` run the very same substitutions).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops read as the textbook substitutions
pub(crate) fn cholesky_substitute<T: Scalar>(l: &[[T; 5]; 5], inv: &[T; 5], f: &[T; 5]) -> [T; 5] {
    let mut z = [T::cst(0.0); 5];
    for i in 0..5 {
        let mut s = f[i];
        for k in 0..i {
            s = s - l[i][k] * z[k];
        }
        z[i] = s * inv[i];
    }
    let mut x = [T::cst(0.0); 5];
    for i in (0..5).rev() {
        let mut s = z[i];
        for k in i + 1..5 {
            s = s - l[k][i] * x[k];
        }
        x[i] = s * inv[i];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// M(t) = A(t) A(t)ᵀ + I and f(t), with t seeded along each of two
    /// directions; the lower triangle of the dual matrix is garbage, since
    /// only the upper triangle may be read.
    fn system(t: [Dual<2>; 2]) -> ([[Dual<2>; 5]; 5], [Dual<2>; 5]) {
        let a: [[Dual<2>; 5]; 5] = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let c = ((i * 5 + j) as f64 * 0.37).sin();
                t[0] * (0.3 * c) + t[1] * (0.2 * (c * 3.0).cos()) + c
            })
        });
        let mut m = [[Dual::cst(0.0); 5]; 5];
        for i in 0..5 {
            for j in 0..5 {
                let mut s = Dual::cst(if i == j { 1.0 } else { 0.0 });
                for (aik, ajk) in a[i].iter().zip(&a[j]) {
                    s = s + *aik * *ajk;
                }
                m[i][j] = if i <= j { s } else { Dual::cst(f64::NAN) };
            }
        }
        let f = std::array::from_fn(|i| t[0] * (i as f64 + 1.0) - t[1] * t[1] * 0.5 + (i as f64).cos());
        (m, f)
    }

    fn value_solve(t: [f64; 2]) -> [f64; 5] {
        let (m, f) = system([Dual::cst(t[0]), Dual::cst(t[1])]);
        let m0 = std::array::from_fn(|i| std::array::from_fn(|j| m[i][j].re));
        f64::solve_spd5(&m0, &f.map(|v| v.re)).expect("positive definite")
    }

    #[test]
    fn the_dual_solve_gives_the_solution_and_its_derivatives() {
        let t0 = [0.4, -0.7];
        let (m, f) = system([Dual::variable(t0[0], 0), Dual::variable(t0[1], 1)]);
        let x = Dual::solve_spd5(&m, &f).expect("positive definite");
        // The values: exactly the f64 solve.
        assert_eq!(x.map(|v| v.re), value_solve(t0));
        // The derivatives: central differences (error O(h²) ≈ 1e-10 here).
        let h = 1e-5;
        for k in 0..2 {
            let (mut tp, mut tm) = (t0, t0);
            tp[k] += h;
            tm[k] -= h;
            let (xp, xm) = (value_solve(tp), value_solve(tm));
            for i in 0..5 {
                let cd = (xp[i] - xm[i]) / (2.0 * h);
                assert!((x[i].eps[k] - cd).abs() < 1e-8 * (1.0 + cd.abs()), "x{i} along t{k}: {} vs {cd}", x[i].eps[k]);
            }
        }
        // Residual of the differentiated system M ẋ + Ṁ x = ḟ, to rounding.
        for k in 0..2 {
            for i in 0..5 {
                let mut r = -f[i].eps[k];
                for j in 0..5 {
                    let mij = if i <= j { m[i][j] } else { m[j][i] };
                    r += mij.re * x[j].eps[k] + mij.eps[k] * x[j].re;
                }
                assert!(r.abs() < 1e-12, "row {i} along t{k}: residual {r}");
            }
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_is_refused() {
        let mut m = [[Dual::<1>::cst(0.0); 5]; 5];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = Dual::cst(if i == 3 { -1.0 } else { 2.0 });
        }
        assert!(Dual::solve_spd5(&m, &[Dual::cst(1.0); 5]).is_none());
        let m0 = std::array::from_fn(|i| std::array::from_fn(|j| m[i][j].re));
        assert!(f64::solve_spd5(&m0, &[1.0; 5]).is_none());
    }
}
