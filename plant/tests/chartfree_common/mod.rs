//! Helpers of the chart-free tests: a run of the 13-state model with dopri5
//! (or RK4), tracking the Euler outputs on the dense output at every
//! accepted step.
#![allow(dead_code)]

use spherebot_plant::chartfree::model::{QState, IQ, IW};
use spherebot_plant::chartfree::ode::{self, Dense, Dopri5, Dopri5Memory};
use spherebot_plant::chartfree::{EulerTracker, HeldInputs, QuatModel};
use spherebot_plant::{InitialConditions, Inputs};

/// One recorded output point.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub t: f64,
    pub y: QState,
    pub angles: [f64; 3],
    pub rates: [f64; 3],
    pub tracker: EulerTracker,
}

#[derive(Debug, Clone, Default)]
pub struct Run {
    pub rows: Vec<Row>,
    /// Internal steps (accepted and rejected).
    pub steps: u64,
    pub accepted: u64,
    pub rejected: u64,
    /// Smallest |m_h| met on any step, and when.
    pub min_mh: f64,
    pub t_min_mh: f64,
    /// Steps with an exact pass.
    pub exact_passes: u32,
    /// Orientations the tracker evaluated.
    pub evaluations: u64,
}

pub enum Method {
    Dopri5(Dopri5),
    Rk4(f64),
}

pub fn quat(y: &QState) -> [f64; 4] {
    [y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]]
}

pub fn omega(y: &QState) -> [f64; 3] {
    [y[IW], y[IW + 1], y[IW + 2]]
}

/// Run from (y0, tracker) for `t_end` seconds, recording every `dt_out`.
pub fn run(sys: &HeldInputs, method: &Method, y0: QState, tracker: EulerTracker, t_end: f64, dt_out: f64) -> Run {
    let mut y = y0;
    let mut tr = tracker;
    let mut mem = Dopri5Memory::default();
    let mut out = Run { min_mh: f64::INFINITY, ..Default::default() };
    let first = Row { t: 0.0, y, angles: tr.angles(), rates: tr.rates(omega(&y)), tracker: tr };
    out.rows.push(first);
    let n = (t_end / dt_out).round() as u64;
    for k in 0..n {
        let t0 = k as f64 * dt_out;
        let mut on_step = |d: &Dense<13>| {
            let s = tr.advance(d.t0(), d.t1(), |t| d.eval_slice::<4>(t, IQ));
            if s.min_mh < out.min_mh {
                out.min_mh = s.min_mh;
                out.t_min_mh = s.t_min;
            }
            out.exact_passes += s.exact_pass as u32;
            out.evaluations += s.evaluations as u64;
        };
        match method {
            Method::Dopri5(s) => {
                out.steps += s.integrate(sys, &mut mem, t0, dt_out, &mut y, &mut on_step).expect("integrates");
            }
            Method::Rk4(h) => {
                out.steps += ode::rk4(sys, *h, t0, dt_out, &mut y, &mut on_step).expect("integrates");
            }
        }
        let t = (k + 1) as f64 * dt_out;
        out.rows.push(Row { t, y, angles: tr.angles(), rates: tr.rates(omega(&y)), tracker: tr });
    }
    out.accepted = mem.accepted;
    out.rejected = mem.rejected;
    out
}

/// Initial state and tracker from docs/model.md's initial conditions.
pub fn start(ic: &InitialConditions) -> (QState, EulerTracker) {
    (spherebot_plant::chartfree::model::from_initial(ic), EulerTracker::new(ic.heading0, ic.lean0, ic.spin0))
}

pub fn held(model: QuatModel, inputs: Inputs) -> HeldInputs {
    HeldInputs::new(model, inputs)
}

pub fn qnorm(y: &QState) -> f64 {
    let q = quat(y);
    (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt()
}

/// Every speed reversed (time reversal without damping).
pub fn reversed(y: &QState) -> QState {
    let mut r = *y;
    for v in r.iter_mut().skip(IW) {
        *v = -*v;
    }
    r
}
