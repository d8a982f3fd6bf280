//! The operation count of one chart-free derivative (for the roofline of
//! issue 19): the generic equations run on [`Counted`], a scalar that counts
//! every `+ − × ÷`, negation, `sqrt` and `sin_cos` it performs. Constants
//! derived from parameters alone are computed once per model
//! (`model::Coeffs`) and are not counted; comparisons (the Cholesky
//! positivity and the finiteness checks) are not counted either, nor the
//! sign flips of parameters (`-l`, `-mcr2`, …: `f64` negations).
//!
//! The equations have no branch on values (besides refusing), so the count
//! is the same at every regular state.
//!
//! ```
//! use spherebot_plant::chartfree::opcount::derivative_ops;
//! use spherebot_plant::chartfree::model::from_initial;
//! use spherebot_plant::chartfree::QuatModel;
//! use spherebot_plant::{InitialConditions, Inputs, Params};
//! let c = derivative_ops(&QuatModel::new(Params::default()), &from_initial(&InitialConditions::default()), Inputs::default());
//! assert!(c.flops() > 0);
//! ```

use std::cell::Cell;
use std::ops::{Add, Div, Mul, Neg, Sub};

use super::dual::{cholesky_substitute, Mixed, Scalar};
use super::model::{QState, QuatModel, N_QSTATES};
use crate::state::Inputs;

/// Operations counted by [`Counted`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OpCount {
    /// Additions.
    pub add: u64,
    /// Subtractions.
    pub sub: u64,
    /// Multiplications.
    pub mul: u64,
    /// Divisions.
    pub div: u64,
    /// Negations (sign flips).
    pub neg: u64,
    /// Square roots.
    pub sqrt: u64,
    /// `sin_cos` calls (one per angle: two libm calls).
    pub sin_cos: u64,
}

impl OpCount {
    /// `+ − × ÷` (the floating-point operations of a roofline; negation,
    /// `sqrt` and `sin_cos` are reported apart).
    pub fn flops(&self) -> u64 {
        self.add + self.sub + self.mul + self.div
    }
}

thread_local! {
    static COUNT: Cell<OpCount> = const { Cell::new(OpCount { add: 0, sub: 0, mul: 0, div: 0, neg: 0, sqrt: 0, sin_cos: 0 }) };
}

#[inline]
fn tick(f: impl Fn(&mut OpCount)) {
    COUNT.with(|c| {
        let mut v = c.get();
        f(&mut v);
        c.set(v);
    });
}

fn bump(n: &mut u64) {
    *n += 1;
}

/// An `f64` that counts the operations done on it (this thread's counter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Counted(pub f64);

macro_rules! counted_ops {
    ($($trait:ident, $f:ident, $op:tt;)*) => {$(
        impl $trait for Counted {
            type Output = Self;
            fn $f(self, b: Self) -> Self {
                tick(|c| bump(&mut c.$f));
                Counted(self.0 $op b.0)
            }
        }
        impl $trait<f64> for Counted {
            type Output = Self;
            fn $f(self, b: f64) -> Self {
                tick(|c| bump(&mut c.$f));
                Counted(self.0 $op b)
            }
        }
        impl $trait<Counted> for f64 {
            type Output = Counted;
            fn $f(self, b: Counted) -> Counted {
                tick(|c| bump(&mut c.$f));
                Counted(self $op b.0)
            }
        }
    )*};
}
counted_ops! {
    Add, add, +;
    Sub, sub, -;
    Mul, mul, *;
    Div, div, /;
}

impl Neg for Counted {
    type Output = Self;
    fn neg(self) -> Self {
        tick(|c| c.neg += 1);
        Counted(-self.0)
    }
}

impl Mixed<Counted> for f64 {}

impl Scalar for Counted {
    fn cst(c: f64) -> Self {
        Counted(c)
    }
    fn re(self) -> f64 {
        self.0
    }
    fn sqrt(self) -> Self {
        tick(|c| c.sqrt += 1);
        Counted(self.0.sqrt())
    }
    fn sin_cos(self) -> (Self, Self) {
        tick(|c| c.sin_cos += 1);
        let (s, c) = self.0.sin_cos();
        (Counted(s), Counted(c))
    }
    fn is_finite(self) -> bool {
        self.0.is_finite()
    }
    /// The operations of `dual::cholesky_factor` and `cholesky_substitute`.
    #[allow(clippy::needless_range_loop)] // the textbook factorization
    fn solve_spd5(m: &[[Self; 5]; 5], f: &[Self; 5]) -> Option<[Self; 5]> {
        let mut l = [[Counted(0.0); 5]; 5];
        let mut inv = [Counted(0.0); 5];
        for j in 0..5 {
            let mut d = m[j][j];
            for k in 0..j {
                d = d - l[j][k] * l[j][k];
            }
            if d.0.is_nan() || d.0 <= 0.0 {
                return None;
            }
            let ij = 1.0 / d.sqrt();
            inv[j] = ij;
            for i in j + 1..5 {
                let mut s = m[j][i];
                for k in 0..j {
                    s = s - l[i][k] * l[j][k];
                }
                l[i][j] = s * ij;
            }
        }
        Some(cholesky_substitute(&l, &inv, f))
    }
}

/// The operations of one [`QuatModel::derivative`] at `y` with `inp`
/// (the finiteness checks not counted).
pub fn derivative_ops(model: &QuatModel, y: &QState, inp: Inputs) -> OpCount {
    let yc: [Counted; N_QSTATES] = y.map(Counted);
    COUNT.with(|c| c.set(OpCount::default()));
    let _ = model.derivative_t(&yc, [Counted(inp.tau_drive), Counted(inp.tau_steer)]);
    COUNT.with(|c| c.get())
}

/// The operations of one [`QuatModel::derivative_and_outputs`].
pub fn derivative_and_outputs_ops(model: &QuatModel, y: &QState, inp: Inputs) -> OpCount {
    let yc: [Counted; N_QSTATES] = y.map(Counted);
    COUNT.with(|c| c.set(OpCount::default()));
    let _ = model.derivative_and_outputs_t(&yc, [Counted(inp.tau_drive), Counted(inp.tau_steer)]);
    COUNT.with(|c| c.get())
}

/// The operations of a derivative at a state whose torque-free part and
/// mass-matrix factor are already known (the lane fleet's first
/// derivative of a step, which shares them with the last outputs at that
/// state): the torques' two rows, the two substitutions, ω̇ to the world
/// and the assembly of ẏ.
pub fn shared_derivative_ops(model: &QuatModel, y: &QState, inp: Inputs) -> OpCount {
    let yc: [Counted; N_QSTATES] = y.map(Counted);
    let k = model.coeffs();
    let pr = k.prepare(&yc);
    // The factor's values do not change the count.
    let (l, inv) = ([[Counted(0.5); 5]; 5], [Counted(1.0); 5]);
    COUNT.with(|c| c.set(OpCount::default()));
    let xi = cholesky_substitute(&l, &inv, &pr.free.forces([Counted(inp.tau_drive), Counted(inp.tau_steer)]));
    let _ = k.derivative_from(&yc, &pr.g(), xi);
    COUNT.with(|c| c.get())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chartfree::model::from_chart;
    use crate::params::Params;

    #[test]
    fn the_count_is_positive_and_the_same_at_every_regular_state() {
        let m = QuatModel::new(Params::default());
        let a = from_chart(&[0.1, -0.2, 0.6, 1.0, 0.3, 0.4, -0.5, 0.7, 2.0, -0.4, 1.1, -0.9]);
        let b = from_chart(&[1.0, 2.0, std::f64::consts::FRAC_PI_2, -1.0, 2.3, -0.4, 0.5, -0.7, 0.2, 0.4, -1.1, 0.9]);
        let (ca, cb) = (derivative_ops(&m, &a, Inputs::new(1.0, 0.3)), derivative_ops(&m, &b, Inputs::new(-0.5, 2.0)));
        println!("one chart-free derivative: {ca:?}, {} flops", ca.flops());
        let co = derivative_and_outputs_ops(&m, &a, Inputs::new(1.0, 0.3));
        println!("with every output: {co:?}, {} flops", co.flops());
        assert_eq!(ca, cb);
        assert_eq!(ca, derivative_ops(&m, &a, Inputs::new(1.0, 0.3)));
        assert!(ca.flops() > 100 && ca.sqrt == 5 && ca.sin_cos == 2 && ca.div >= 6);
        assert!(co.flops() > ca.flops());
        let cs = shared_derivative_ops(&m, &a, Inputs::new(1.0, 0.3));
        println!("sharing the factor: {cs:?}, {} flops", cs.flops());
        // No square root or sin_cos is left, and at most a quarter of the work.
        assert!(cs.sqrt == 0 && cs.sin_cos == 0 && cs.div == 0 && 4 * cs.flops() < ca.flops());
        // The counting scalar runs the very equations: same values.
        let yc = a.map(Counted);
        let d = m.derivative_t(&yc, [Counted(1.0), Counted(0.3)]).expect("regular");
        assert_eq!(d.map(|v| v.0.to_bits()), m.derivative(&a, Inputs::new(1.0, 0.3)).unwrap().map(f64::to_bits));
    }
}
