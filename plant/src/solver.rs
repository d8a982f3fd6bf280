//! Integrators: fixed-step classical RK4 and adaptive Dormand–Prince 5(4).

use serde::{Deserialize, Serialize};

use crate::dynamics::{Model, Singular, COS_LEAN_MIN};
use crate::error::{SolverError, StepError};
pub use crate::names::SolverSettings;
use crate::state::{check_contact, ix, ContactViolation, Inputs, N_STATES};

type Y = [f64; N_STATES];

/// Which integrator advances the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta with equal sub-steps no longer than `max_step`.
    Rk4,
    /// Dormand–Prince 5(4), adaptive, with error control by `rtol` and `atol`.
    #[default]
    Dopri5,
}

impl Integrator {
    /// Name as used in scenario files, the command line and the FMU.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::Dopri5 => "dopri5",
        }
    }

    /// Parse a name (`rk4`, `dopri5`).
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "rk4" => Some(Integrator::Rk4),
            "dopri5" => Some(Integrator::Dopri5),
            _ => None,
        }
    }

    /// The FMU encodes the integrator as an Integer: 0 = dopri5, 1 = rk4.
    pub fn code(self) -> i32 {
        match self {
            Integrator::Dopri5 => 0,
            Integrator::Rk4 => 1,
        }
    }

    /// Inverse of [`Integrator::code`].
    pub fn from_code(c: i32) -> Option<Self> {
        match c {
            0 => Some(Integrator::Dopri5),
            1 => Some(Integrator::Rk4),
            _ => None,
        }
    }
}

impl SolverSettings {
    /// Fixed-step RK4 with step `h`.
    pub fn rk4(h: f64) -> Self {
        SolverSettings { integrator: Integrator::Rk4, max_step: h, ..Default::default() }
    }

    /// Adaptive Dormand–Prince with relative and absolute tolerances.
    pub fn dopri5(rtol: f64, atol: f64) -> Self {
        SolverSettings { integrator: Integrator::Dopri5, rtol, atol, ..Default::default() }
    }

    /// RK4's default step, s.
    pub const RK4_DEFAULT_STEP: f64 = 1e-3;
    /// The adaptive integrator's default largest step, s.
    pub const DOPRI5_DEFAULT_MAX_STEP: f64 = 0.05;

    /// The largest internal step in force: `max_step`, or the integrator's default when it is 0.
    pub fn step_limit(&self) -> f64 {
        if self.max_step > 0.0 {
            self.max_step
        } else {
            match self.integrator {
                Integrator::Rk4 => Self::RK4_DEFAULT_STEP,
                Integrator::Dopri5 => Self::DOPRI5_DEFAULT_MAX_STEP,
            }
        }
    }

    /// Check every bound; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        let pos = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SolverError { name, value: v, bound: "must be finite and > 0" })
            }
        };
        if !(self.max_step.is_finite() && self.max_step >= 0.0) {
            return Err(SolverError {
                name: "max_step",
                value: self.max_step,
                bound: "must be finite and >= 0 (0: the integrator's default)",
            });
        }
        if self.integrator == Integrator::Dopri5 {
            pos("rtol", self.rtol)?;
            pos("atol", self.atol)?;
            pos("min_step", self.min_step)?;
            if self.rtol < 1e-14 {
                return Err(SolverError {
                    name: "rtol",
                    value: self.rtol,
                    bound: "must be >= 1e-14 (below that rounding dominates)",
                });
            }
            if self.min_step > self.step_limit() {
                // Blame the setting that was changed: an explicit `max_step` below the
                // smallest step (the FMU has no `min_step` variable), else `min_step`.
                return Err(if self.max_step > 0.0 {
                    SolverError {
                        name: "max_step",
                        value: self.max_step,
                        bound: "must be 0 (the integrator's default) or no smaller than the smallest step \
                                dopri5 may take (1e-12 s unless changed)",
                    }
                } else {
                    SolverError { name: "min_step", value: self.min_step, bound: "must be <= max_step" }
                });
            }
        }
        if self.max_steps == 0 {
            return Err(SolverError { name: "max_steps", value: 0.0, bound: "must be >= 1" });
        }
        Ok(())
    }
}

/// What an integrator carries from one call of `step` to the next. Part of
/// the plant's state: saving and restoring it reproduces a run bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SolverMemory {
    /// Step-size proposal for the next adaptive step, s (0 = none yet).
    pub h_next: f64,
    /// Error norm of the last accepted adaptive step (for the PI controller).
    pub err_prev: f64,
    /// Accepted internal steps so far.
    pub accepted: u64,
    /// Rejected internal steps so far.
    pub rejected: u64,
}

/// The result of integrating over one interval.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Advance {
    /// Internal steps taken in this interval.
    pub steps: u64,
    /// First contact-validity violation met at an internal step's end, if any.
    pub contact: Option<ContactViolation>,
}

/// |cos(lean)| below which a collapsing adaptive step is reported as the
/// lean singularity rather than as a tolerance failure.
const NEAR_SINGULAR: f64 = 1e-3;

fn singular_err(t: f64, lean: f64) -> StepError {
    StepError::Singularity { time: t, lean, cos_lean: lean.cos() }
}

/// Is `lean` (finite) next to the coordinate singularity?
fn near_singular(lean: f64) -> bool {
    lean.is_finite() && lean.cos().abs() < NEAR_SINGULAR
}

fn finite(y: &Y) -> bool {
    y.iter().all(|v| v.is_finite())
}

/// The dynamics could not be evaluated at a state with lean `at`: the lean
/// singularity if that lean is next to it, else an overflow (a non-finite
/// derivative from too large an input, parameter or rate). `t` and `lean`
/// are the time and lean of the last good state.
fn breakdown(t: f64, lean: f64, at: f64) -> StepError {
    if near_singular(at) {
        singular_err(t, at)
    } else {
        StepError::Overflow { time: t, lean }
    }
}

/// A step from `cur` to `next` changed the sign of cos(lean): the singularity
/// when `next` is a finite state, an overflow when it is not.
fn crossing(t: f64, cur: &Y, next: &Y) -> StepError {
    if finite(next) {
        singular_err(t, next[ix::LEAN])
    } else {
        StepError::Overflow { time: t, lean: cur[ix::LEAN] }
    }
}

/// cos(lean) changed sign or became too small between two states.
fn crossed(y0: &Y, y1: &Y) -> bool {
    let (c0, c1) = (y0[ix::LEAN].cos(), y1[ix::LEAN].cos());
    c0.signum() != c1.signum() || c1.abs() < COS_LEAN_MIN
}

/// Integrate from `t0` over exactly `dt` with constant inputs. On success
/// `y`, `mem` hold the new values; on error they are untouched.
pub fn advance(
    model: &Model,
    s: &SolverSettings,
    t0: f64,
    dt: f64,
    y: &mut Y,
    mem: &mut SolverMemory,
    inp: Inputs,
) -> Result<Advance, StepError> {
    match s.integrator {
        Integrator::Rk4 => rk4(model, s, t0, dt, y, mem, inp),
        Integrator::Dopri5 => dopri5(model, s, t0, dt, y, mem, inp),
    }
}

#[inline]
fn axpy(y: &Y, h: f64, terms: &[(f64, &Y)]) -> Y {
    let mut out = *y;
    for i in 0..N_STATES {
        let mut acc = 0.0;
        for (c, k) in terms {
            acc += c * k[i];
        }
        out[i] += h * acc;
    }
    out
}

/// Number of equal sub-steps of length ≤ h covering dt (with a relative
/// slack of 1e-12 so that dt = n·h in floating point gives n, not n + 1).
pub fn rk4_substeps(dt: f64, h: f64) -> u64 {
    let n = (dt / h * (1.0 - 1e-12)).ceil();
    if n < 1.0 {
        1
    } else {
        n as u64
    }
}

fn rk4(
    model: &Model,
    s: &SolverSettings,
    t0: f64,
    dt: f64,
    y: &mut Y,
    mem: &mut SolverMemory,
    inp: Inputs,
) -> Result<Advance, StepError> {
    let n = rk4_substeps(dt, s.step_limit());
    if n > s.max_steps {
        return Err(StepError::TooManySteps { max: s.max_steps, time: t0, lean: y[ix::LEAN] });
    }
    let h = dt / n as f64;
    let mut cur = *y;
    let mut contact = None;
    let (mut k1, _) =
        model.derivative_and_contact(&cur, inp).map_err(|Singular { lean }| breakdown(t0, cur[ix::LEAN], lean))?;
    for i in 0..n {
        let t = t0 + h * i as f64;
        let f = |yy: &Y| model.derivative(yy, inp).map_err(|Singular { lean }| breakdown(t, cur[ix::LEAN], lean));
        let k2 = f(&axpy(&cur, 0.5 * h, &[(1.0, &k1)]))?;
        let k3 = f(&axpy(&cur, 0.5 * h, &[(1.0, &k2)]))?;
        let k4 = f(&axpy(&cur, h, &[(1.0, &k3)]))?;
        let next = axpy(&cur, h / 6.0, &[(1.0, &k1), (2.0, &k2), (2.0, &k3), (1.0, &k4)]);
        if !finite(&next) || crossed(&cur, &next) {
            return Err(crossing(t, &cur, &next));
        }
        let t_next = if i + 1 == n { t0 + dt } else { t0 + h * (i + 1) as f64 };
        let (kn, fc) =
            model.derivative_and_contact(&next, inp).map_err(|Singular { lean }| breakdown(t, cur[ix::LEAN], lean))?;
        if contact.is_none() {
            contact = check_contact(t_next, fc, model.params().friction_coefficient);
        }
        k1 = kn;
        cur = next;
    }
    *y = cur;
    mem.accepted += n;
    Ok(Advance { steps: n, contact })
}

// Dormand–Prince 5(4) coefficients (nodes c = 1/5, 3/10, 4/5, 8/9, 1, 1
// enter only through the rows of A, since the system is autonomous).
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

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 5.0;
const BETA: f64 = 0.04;

fn weighted_rms(s: &SolverSettings, y0: &Y, y1: &Y, v: &Y) -> f64 {
    let mut acc = 0.0;
    for i in 0..N_STATES {
        let sc = s.atol + s.rtol * y0[i].abs().max(y1[i].abs());
        let e = v[i] / sc;
        acc += e * e;
    }
    (acc / N_STATES as f64).sqrt()
}

/// Hairer–Nørsett–Wanner's starting step.
fn initial_step(model: &Model, s: &SolverSettings, y: &Y, k1: &Y, inp: Inputs) -> f64 {
    let d0 = weighted_rms(s, y, y, y);
    let d1 = weighted_rms(s, y, y, k1);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
    let h0 = h0.min(s.step_limit());
    let y1 = axpy(y, h0, &[(1.0, k1)]);
    let h1 = match model.derivative(&y1, inp) {
        Ok(k2) => {
            let mut diff = [0.0; N_STATES];
            for i in 0..N_STATES {
                diff[i] = k2[i] - k1[i];
            }
            let d2 = weighted_rms(s, y, y, &diff) / h0;
            let m = d1.max(d2);
            if m <= 1e-15 {
                (h0 * 1e-3).max(1e-6)
            } else {
                (0.01 / m).powf(0.2)
            }
        }
        Err(_) => h0,
    };
    (100.0 * h0).min(h1).min(s.step_limit()).max(s.min_step)
}

fn dopri5(
    model: &Model,
    s: &SolverSettings,
    t0: f64,
    dt: f64,
    y: &mut Y,
    mem: &mut SolverMemory,
    inp: Inputs,
) -> Result<Advance, StepError> {
    let t_end = t0 + dt;
    let max_step = s.step_limit();
    let mut t = t0;
    let mut cur = *y;
    let mut m = *mem;
    let mut contact = None;
    let mut steps = 0u64;
    let mut k1 = model.derivative(&cur, inp).map_err(|Singular { lean }| breakdown(t0, cur[ix::LEAN], lean))?;
    let mut h = if m.h_next > 0.0 { m.h_next } else { initial_step(model, s, &cur, &k1, inp) };
    let mut last_rejected = false;
    loop {
        let remaining = t_end - t;
        if remaining <= 0.0 {
            break;
        }
        if steps >= s.max_steps {
            return Err(StepError::TooManySteps { max: s.max_steps, time: t, lean: cur[ix::LEAN] });
        }
        h = h.min(max_step);
        // Land exactly on t_end; stretch by up to 1 % rather than leave a sliver.
        let truncated = h * 1.01 >= remaining;
        let hs = if truncated { remaining } else { h };
        steps += 1;
        let trial = dopri_stages(model, &cur, &k1, hs, inp);
        // The lean of the stage that could not be evaluated, if one failed.
        let mut failed_at = None;
        let (next, k7, fc, err) = match trial {
            Ok((next, k7, fc, errv)) => {
                let e = weighted_rms(s, &cur, &next, &errv);
                (next, k7, fc, if e.is_finite() && finite(&next) { e } else { f64::INFINITY })
            }
            // A stage at the singularity (or beyond), or overflowed: treat as a failed trial.
            Err(Singular { lean }) => {
                failed_at = Some(lean);
                (cur, k1, [0.0; 3], f64::INFINITY)
            }
        };
        if err <= 1.0 {
            if crossed(&cur, &next) {
                return Err(crossing(t, &cur, &next));
            }
            let t_next = if truncated { t_end } else { t + hs };
            // Contact check at the step's end, from the FSAL stage (same point, same inputs).
            if contact.is_none() {
                contact = check_contact(t_next, fc, model.params().friction_coefficient);
            }
            let err_c = err.max(1e-4);
            let mut fac = SAFETY * err_c.powf(-0.2 + 0.75 * BETA) * m.err_prev.max(1e-4).powf(BETA);
            if m.err_prev == 0.0 {
                fac = SAFETY * err_c.powf(-0.2);
            }
            fac = fac.clamp(FAC_MIN, FAC_MAX);
            if last_rejected {
                fac = fac.min(1.0);
            }
            let proposal = hs * fac;
            // A step shortened to hit t_end says little about the next one:
            // keep the controller's earlier proposal if it was larger.
            h = if truncated { proposal.max(h) } else { proposal };
            m.err_prev = err_c;
            m.accepted += 1;
            t = t_next;
            cur = next;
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
            if h < s.min_step {
                // The step size collapsed. Next to the singularity (the heading
                // and spin rates grow like 1/cos(lean)) that is the singularity's
                // doing, not a tolerance the user could loosen.
                // Away from it, a stage or a trial state that is not finite is an overflow.
                let crossed_finite = finite(&next) && crossed(&cur, &next);
                if near_singular(cur[ix::LEAN]) || crossed_finite || failed_at.is_some_and(near_singular) {
                    return Err(singular_err(t, cur[ix::LEAN]));
                }
                if failed_at.is_some() || !finite(&next) {
                    return Err(StepError::Overflow { time: t, lean: cur[ix::LEAN] });
                }
                return Err(StepError::ToleranceNotMet { time: t, step: h, lean: cur[ix::LEAN] });
            }
        }
    }
    m.h_next = h.min(max_step);
    *y = cur;
    *mem = m;
    Ok(Advance { steps, contact })
}

/// New state, its derivative (FSAL), its contact force, and the error estimate.
type Stages = (Y, Y, [f64; 3], Y);

fn dopri_stages(model: &Model, y: &Y, k1: &Y, h: f64, inp: Inputs) -> Result<Stages, Singular> {
    let k2 = model.derivative(&axpy(y, h, &[(A21, k1)]), inp)?;
    let k3 = model.derivative(&axpy(y, h, &[(A31, k1), (A32, &k2)]), inp)?;
    let k4 = model.derivative(&axpy(y, h, &[(A41, k1), (A42, &k2), (A43, &k3)]), inp)?;
    let k5 = model.derivative(&axpy(y, h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]), inp)?;
    let k6 = model.derivative(&axpy(y, h, &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)]), inp)?;
    let next = axpy(y, h, &[(A71, k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)]);
    let (k7, fc) = model.derivative_and_contact(&next, inp)?;
    let mut err = [0.0; N_STATES];
    for i in 0..N_STATES {
        err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
    }
    Ok((next, k7, fc, err))
}
