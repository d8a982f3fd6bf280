//! Fixed-step RK4 and adaptive Dormand–Prince 5(4) with dense output, for
//! autonomous systems of any length `N` (const generics).
//!
//! After each accepted step the system may map the new state back onto its
//! manifold ([`OdeSystem::project`]); the spherical robot renormalises its
//! quaternion there. **Why that does not alter the trajectory beyond
//! rounding:** the robot's f is homogeneous in the quaternion q (q̇ is
//! linear in q, everything else depends on q/|q| only), so f(S_λ y) =
//! S_λ f(y) for the scaling S_λ of q; every Runge–Kutta stage is a linear
//! combination of such values, so one step commutes with S_λ. Renormalising
//! after a step, and scaling the FSAL derivative the same way, therefore
//! gives the same q/|q| and the same other components as never
//! renormalising, up to rounding. Only the adaptive error norm sees |q|
//! (through rtol·|y|), by a relative 1 + O(tolerance), which changes the step
//! sizes by ~1e-12 relative: far below the local error.
//!
//! The dense output of a step is Hairer's continuous extension of order 4
//! for dopri5 and the cubic Hermite interpolant (end values and
//! derivatives) for RK4, both as a [`Dense`].

/// An autonomous ODE y' = f(y).
pub trait OdeSystem<const N: usize> {
    /// Why f could not be evaluated.
    type Error: std::error::Error + 'static;
    /// f(y).
    fn rhs(&self, y: &[f64; N]) -> Result<[f64; N], Self::Error>;
    /// Map an accepted step's end state `y` and its derivative `dy` (reused
    /// as the next step's first stage) onto the manifold. Default: nothing.
    fn project(&self, _y: &mut [f64; N], _dy: &mut [f64; N]) {}
}

/// An integration failed; the state given to the integrator is untouched.
#[derive(Debug, thiserror::Error)]
pub enum OdeError<E: std::error::Error + 'static> {
    /// The right-hand side failed at an accepted point.
    #[error("the right-hand side failed at t = {time} s")]
    Rhs {
        /// Time, s.
        time: f64,
        /// The cause.
        #[source]
        source: E,
    },
    /// The adaptive step collapsed below the smallest step.
    #[error("the tolerance cannot be met at t = {time} s: the step size fell to {step} s")]
    ToleranceNotMet {
        /// Time, s.
        time: f64,
        /// Step size, s.
        step: f64,
    },
    /// More internal steps than allowed.
    #[error("more than {max} internal steps at t = {time} s")]
    TooManySteps {
        /// The limit.
        max: u64,
        /// Time, s.
        time: f64,
    },
}

/// The interpolant of one step [t0, t0 + h]: y(θ) = r0 + θ(r1 + θ'(r2 +
/// θ(r3 + θ' r4))), θ = (t − t0)/h, θ' = 1 − θ (r4 = 0: cubic Hermite).
#[derive(Debug, Clone, Copy)]
pub struct Dense<const N: usize> {
    t0: f64,
    h: f64,
    r: [[f64; N]; 5],
}

impl<const N: usize> Dense<N> {
    /// Cubic Hermite interpolant through (y0, f0) at t0 and (y1, f1) at t0 + h.
    pub fn hermite(t0: f64, h: f64, y0: &[f64; N], f0: &[f64; N], y1: &[f64; N], f1: &[f64; N]) -> Self {
        let mut r = [[0.0; N]; 5];
        for i in 0..N {
            let d = y1[i] - y0[i];
            r[0][i] = y0[i];
            r[1][i] = d;
            r[2][i] = h * f0[i] - d;
            r[3][i] = d - h * f1[i] - r[2][i];
        }
        Dense { t0, h, r }
    }

    /// Start of the step, s.
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// End of the step, s.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// Length of the step, s.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// The interpolated state at time t (within the step).
    pub fn eval(&self, t: f64) -> [f64; N] {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let mut y = [0.0; N];
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = self.poly(i, th, th1);
        }
        y
    }

    /// One component of the interpolated state at time t.
    pub fn eval_component(&self, t: f64, i: usize) -> f64 {
        let th = (t - self.t0) / self.h;
        self.poly(i, th, 1.0 - th)
    }

    /// `LEN` consecutive components from `start` at time t.
    pub fn eval_slice<const LEN: usize>(&self, t: f64, start: usize) -> [f64; LEN] {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let mut y = [0.0; LEN];
        for (k, yk) in y.iter_mut().enumerate() {
            *yk = self.poly(start + k, th, th1);
        }
        y
    }

    #[inline(always)]
    fn poly(&self, i: usize, th: f64, th1: f64) -> f64 {
        let r = &self.r;
        r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * r[4][i])))
    }
}

/// Integrate with RK4 over exactly `dt` from `t0` in the fewest equal steps no
/// longer than `h_max`; `on_step` sees each step's Hermite interpolant. Returns
/// the number of steps. On error `y` is untouched.
pub fn rk4<S: OdeSystem<N>, const N: usize>(
    sys: &S,
    h_max: f64,
    t0: f64,
    dt: f64,
    y: &mut [f64; N],
    mut on_step: impl FnMut(&Dense<N>),
) -> Result<u64, OdeError<S::Error>> {
    let n = (dt / h_max * (1.0 - 1e-12)).ceil().max(1.0) as u64;
    let h = dt / n as f64;
    let mut cur = *y;
    let mut k1 = sys.rhs(&cur).map_err(|source| OdeError::Rhs { time: t0, source })?;
    for i in 0..n {
        let t = t0 + h * i as f64;
        let err = |source: S::Error| OdeError::Rhs { time: t, source };
        let k2 = sys.rhs(&axpy(&cur, 0.5 * h, &[(1.0, &k1)])).map_err(err)?;
        let k3 = sys.rhs(&axpy(&cur, 0.5 * h, &[(1.0, &k2)])).map_err(err)?;
        let k4 = sys.rhs(&axpy(&cur, h, &[(1.0, &k3)])).map_err(err)?;
        let mut next = axpy(&cur, h / 6.0, &[(1.0, &k1), (2.0, &k2), (2.0, &k3), (1.0, &k4)]);
        let t_next = if i + 1 == n { t0 + dt } else { t0 + h * (i + 1) as f64 };
        let mut kn = sys.rhs(&next).map_err(|source| OdeError::Rhs { time: t_next, source })?;
        sys.project(&mut next, &mut kn);
        on_step(&Dense::hermite(t, t_next - t, &cur, &k1, &next, &kn));
        cur = next;
        k1 = kn;
    }
    *y = cur;
    Ok(n)
}

#[inline(always)]
fn axpy<const N: usize>(y: &[f64; N], h: f64, terms: &[(f64, &[f64; N])]) -> [f64; N] {
    let mut out = *y;
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for (c, k) in terms {
            acc += c * k[i];
        }
        *o += h * acc;
    }
    out
}

/// Settings of the adaptive integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5 {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step, s.
    pub h_max: f64,
    /// Smallest step before giving up, s.
    pub h_min: f64,
    /// Most internal steps (accepted or rejected) per call.
    pub max_steps: u64,
}

impl Default for Dopri5 {
    /// The plant's defaults: rtol = atol = 1e-10, steps ≤ 50 ms, ≥ 1e-12 s.
    fn default() -> Self {
        Dopri5 { rtol: 1e-10, atol: 1e-10, h_max: 0.05, h_min: 1e-12, max_steps: 500_000 }
    }
}

/// What the adaptive integrator carries from call to call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dopri5Memory {
    /// Step-size proposal, s (0: none yet).
    pub h_next: f64,
    /// Error norm of the last accepted step (PI controller).
    pub err_prev: f64,
    /// Accepted steps so far.
    pub accepted: u64,
    /// Rejected steps so far.
    pub rejected: u64,
}

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer, Nørsett, Wanner, "Solving ODE I", dopri5 continuous extension).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 5.0;
const BETA: f64 = 0.04;

impl Dopri5 {
    /// These tolerances, the other settings default.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Dopri5 { rtol, atol, ..Default::default() }
    }

    fn rms<const N: usize>(&self, y0: &[f64; N], y1: &[f64; N], v: &[f64; N]) -> f64 {
        let mut acc = 0.0;
        for i in 0..N {
            let e = v[i] / (self.atol + self.rtol * y0[i].abs().max(y1[i].abs()));
            acc += e * e;
        }
        (acc / N as f64).sqrt()
    }

    fn initial_step<S: OdeSystem<N>, const N: usize>(&self, sys: &S, y: &[f64; N], k1: &[f64; N]) -> f64 {
        let d0 = self.rms(y, y, y);
        let d1 = self.rms(y, y, k1);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 }.min(self.h_max);
        let h1 = match sys.rhs(&axpy(y, h0, &[(1.0, k1)])) {
            Ok(k2) => {
                let mut diff = [0.0; N];
                for i in 0..N {
                    diff[i] = k2[i] - k1[i];
                }
                let m = d1.max(self.rms(y, y, &diff) / h0);
                if m <= 1e-15 {
                    (h0 * 1e-3).max(1e-6)
                } else {
                    (0.01 / m).powf(0.2)
                }
            }
            Err(_) => h0,
        };
        (100.0 * h0).min(h1).min(self.h_max).max(self.h_min)
    }

    /// Integrate over exactly `dt` from `t0`; `on_step` sees the dense output
    /// of each accepted step. Returns the number of internal steps (accepted
    /// and rejected). On error `y` and `mem` are untouched.
    pub fn integrate<S: OdeSystem<N>, const N: usize>(
        &self,
        sys: &S,
        mem: &mut Dopri5Memory,
        t0: f64,
        dt: f64,
        y: &mut [f64; N],
        mut on_step: impl FnMut(&Dense<N>),
    ) -> Result<u64, OdeError<S::Error>> {
        let t_end = t0 + dt;
        let mut t = t0;
        let mut cur = *y;
        let mut m = *mem;
        let mut steps = 0u64;
        let mut k1 = sys.rhs(&cur).map_err(|source| OdeError::Rhs { time: t0, source })?;
        let mut h = if m.h_next > 0.0 { m.h_next } else { self.initial_step(sys, &cur, &k1) };
        let mut last_rejected = false;
        while t_end - t > 0.0 {
            if steps >= self.max_steps {
                return Err(OdeError::TooManySteps { max: self.max_steps, time: t });
            }
            h = h.min(self.h_max);
            let remaining = t_end - t;
            let truncated = h * 1.01 >= remaining;
            let hs = if truncated { remaining } else { h };
            steps += 1;
            let trial = self.stages(sys, &cur, &k1, hs);
            let err = match &trial {
                Ok(s) => {
                    let e = self.rms(&cur, &s.y1, &s.err);
                    if e.is_finite() {
                        e
                    } else {
                        f64::INFINITY
                    }
                }
                Err(_) => f64::INFINITY,
            };
            if err <= 1.0 {
                let s = trial.expect("accepted trial");
                let t_next = if truncated { t_end } else { t + hs };
                let mut y1 = s.y1;
                let mut k7 = s.k7;
                sys.project(&mut y1, &mut k7);
                let mut dense = Dense { t0: t, h: t_next - t, r: [[0.0; N]; 5] };
                for i in 0..N {
                    let d = y1[i] - cur[i];
                    let r2 = hs * k1[i] - d;
                    dense.r[0][i] = cur[i];
                    dense.r[1][i] = d;
                    dense.r[2][i] = r2;
                    dense.r[3][i] = d - hs * k7[i] - r2;
                    dense.r[4][i] = s.r5[i];
                }
                on_step(&dense);
                let err_c = err.max(1e-4);
                let mut fac = if m.err_prev == 0.0 {
                    SAFETY * err_c.powf(-0.2)
                } else {
                    SAFETY * err_c.powf(-0.2 + 0.75 * BETA) * m.err_prev.max(1e-4).powf(BETA)
                };
                fac = fac.clamp(FAC_MIN, FAC_MAX);
                if last_rejected {
                    fac = fac.min(1.0);
                }
                let proposal = hs * fac;
                h = if truncated { proposal.max(h) } else { proposal };
                m.err_prev = err_c;
                m.accepted += 1;
                t = t_next;
                cur = y1;
                k1 = k7;
                last_rejected = false;
                if truncated {
                    break;
                }
            } else {
                m.rejected += 1;
                let fac = if err.is_finite() { (SAFETY * err.powf(-0.2)).clamp(FAC_MIN, 1.0) } else { FAC_MIN };
                h = hs * fac;
                last_rejected = true;
                if h < self.h_min {
                    if let Err(source) = trial {
                        return Err(OdeError::Rhs { time: t, source });
                    }
                    return Err(OdeError::ToleranceNotMet { time: t, step: h });
                }
            }
        }
        m.h_next = h.min(self.h_max);
        *y = cur;
        *mem = m;
        Ok(steps)
    }

    fn stages<S: OdeSystem<N>, const N: usize>(
        &self,
        sys: &S,
        y: &[f64; N],
        k1: &[f64; N],
        h: f64,
    ) -> Result<Stages<N>, S::Error> {
        let k2 = sys.rhs(&axpy(y, h, &[(A21, k1)]))?;
        let k3 = sys.rhs(&axpy(y, h, &[(A31, k1), (A32, &k2)]))?;
        let k4 = sys.rhs(&axpy(y, h, &[(A41, k1), (A42, &k2), (A43, &k3)]))?;
        let k5 = sys.rhs(&axpy(y, h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]))?;
        let k6 = sys.rhs(&axpy(y, h, &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)]))?;
        let y1 = axpy(y, h, &[(A71, k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)]);
        let k7 = sys.rhs(&y1)?;
        let mut err = [0.0; N];
        let mut r5 = [0.0; N];
        for i in 0..N {
            err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            r5[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
        Ok(Stages { y1, k7, err, r5 })
    }
}

struct Stages<const N: usize> {
    y1: [f64; N],
    k7: [f64; N],
    err: [f64; N],
    r5: [f64; N],
}
