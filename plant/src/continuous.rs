//! The plant as a continuous-time model for an outside integrator (FMI Model
//! Exchange, or any solver that owns the time stepping): the state
//! derivative, exact tangents of states, derivatives and outputs, the Euler
//! tracker's discrete update, the quaternion-norm event and the contact
//! check at the current state. It knows no FMI; the FMU's Model Exchange
//! functions are thin calls into it.
//!
//! The knowns of a tangent are the 13 singularity-free states (directions
//! 0..13) and the two inputs (13, 14): [`Known::direction`].

use crate::chartfree::dual::Dual;
use crate::chartfree::model::{cf, quaternion_of_angles, NonFiniteState, QState, CHART_FREE_OF, IQ, IW, N_OUTPUTS};
use crate::chartfree::N_QSTATES;
use crate::names::output;
use crate::plant::SnapshotError;
use crate::state::{check_contact, ContactViolation};
use crate::{Inputs, Outputs, Plant};

/// Number of directions of a tangent: the states, then the inputs.
pub const N_DIRECTIONS: usize = N_QSTATES + 2;

/// A variable a tangent is taken with respect to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Known {
    /// Continuous state k (0..13).
    State(usize),
    /// Input k of [`Inputs::FIELDS`].
    Input(usize),
}

impl Known {
    /// The direction index: states 0..13, inputs 13, 14.
    pub fn direction(self) -> usize {
        match self {
            Known::State(k) => k,
            Known::Input(k) => N_QSTATES + k,
        }
    }
}

/// A variable whose tangent is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unknown {
    /// Continuous state k.
    State(usize),
    /// Derivative of continuous state k.
    Derivative(usize),
    /// Output k of [`Outputs::FIELDS`].
    Output(usize),
}

/// An unknown resolved to where its tangent comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    State(usize),
    Derivative(usize),
    /// Chart-free output i (the order of `OUTPUT_NAMES`).
    ChartFree(usize),
    /// Output k of `Outputs::FIELDS` of the tracker's Euler chart.
    Euler(usize),
}

/// The unknowns of a set of tangents, resolved once (a master asks for the
/// same unknowns column after column).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknowns {
    sources: Vec<Source>,
    needs_outputs: bool,
    needs_euler: bool,
}

impl Unknowns {
    /// Resolve the unknowns, in order.
    pub fn new(unknowns: impl IntoIterator<Item = Unknown>) -> Self {
        let sources: Vec<Source> = unknowns
            .into_iter()
            .map(|u| match u {
                Unknown::State(k) => Source::State(k),
                Unknown::Derivative(k) => Source::Derivative(k),
                Unknown::Output(k) => CHART_FREE_OF[k].map_or(Source::Euler(k), Source::ChartFree),
            })
            .collect();
        let needs_outputs = sources.iter().any(|s| matches!(s, Source::ChartFree(_) | Source::Euler(_)));
        let needs_euler = sources.iter().any(|s| matches!(s, Source::Euler(_)));
        Unknowns { sources, needs_outputs, needs_euler }
    }

    /// Number of unknowns.
    pub fn len(&self) -> usize {
        self.sources.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.sources.is_empty()
    }
}

fn norm4(q: [f64; 4]) -> f64 {
    (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt()
}

impl Plant {
    /// ẏ at the current state with `inputs` in force: the function the
    /// plant's own integrators call.
    pub fn state_derivative(&self, inputs: Inputs) -> Result<QState, NonFiniteState> {
        self.quat_model().derivative(self.quat_state(), inputs)
    }

    /// The tangents (along N seeded directions) of `unknowns` at the current
    /// state, `inputs` and Euler branch, exact by forward-mode AD of the
    /// plant's own equations, handed to `put` as (position among the
    /// unknowns, tangent). `seed(d)` is the seed of direction d
    /// ([`Known::direction`]).
    pub fn tangents<const N: usize>(
        &self,
        inputs: Inputs,
        unknowns: &Unknowns,
        seed: impl Fn(usize) -> [f64; N],
        mut put: impl FnMut(usize, [f64; N]),
    ) -> Result<(), NonFiniteState> {
        let y = self.quat_state();
        let ys: [Dual<N>; N_QSTATES] = std::array::from_fn(|i| Dual::new(y[i], seed(i)));
        let us = [Dual::new(inputs.tau_drive, seed(N_QSTATES)), Dual::new(inputs.tau_steer, seed(N_QSTATES + 1))];
        let model = self.quat_model();
        let (yd, c) = if unknowns.needs_outputs {
            model.derivative_and_outputs_dual(&ys, &us)?
        } else {
            // State derivatives and states only: the derivative alone (no output equations).
            (model.derivative_dual(&ys, &us)?, [Dual::new(0.0, [0.0; N]); N_OUTPUTS])
        };
        let euler = unknowns.needs_euler.then(|| {
            self.tracker().follow_dual([ys[IQ], ys[IQ + 1], ys[IQ + 2], ys[IQ + 3]], [ys[IW], ys[IW + 1], ys[IW + 2]])
        });
        let sub = |a: [f64; N], b: [f64; N]| std::array::from_fn(|j| a[j] - b[j]);
        for (i, s) in unknowns.sources.iter().enumerate() {
            let t = match *s {
                Source::State(k) => ys[k].eps,
                Source::Derivative(k) => yd[k].eps,
                Source::ChartFree(i) => c[i].eps,
                Source::Euler(k) => {
                    let e = euler.as_ref().expect("computed when an Euler output is asked for");
                    match k {
                        output::heading => e[0].eps,
                        output::lean => e[1].eps,
                        output::spin => e[2].eps,
                        output::heading_rate => e[3].eps,
                        output::lean_rate => e[4].eps,
                        output::spin_rate => e[5].eps,
                        output::swing => sub(e[2].eps, c[cf::drive_angle].eps),
                        output::swing_rate => sub(e[5].eps, c[cf::drive_rate].eps),
                        output::tau_drive => seed(N_QSTATES),
                        output::tau_steer => seed(N_QSTATES + 1),
                        _ => {
                            unreachable!("output {} is neither chart-free nor an Euler output", Outputs::FIELDS[k].name)
                        }
                    }
                }
            };
            put(i, t);
        }
        Ok(())
    }

    /// Advance the Euler tracker (the discrete states) from the last tracked
    /// orientation to the current quaternion, on the normalised linear
    /// interpolation between them (the state set from outside after the
    /// last tracked point).
    pub fn track_to_state(&mut self) -> Result<(), SnapshotError> {
        let mut snap = self.snapshot();
        let [h, u, v] = snap.tracker.angles();
        let mut qa = quaternion_of_angles(h, u, v);
        let y = snap.state;
        let qb = [y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]];
        let nb = norm4(qb);
        let qb = qb.map(|c| c / nb);
        if qa.iter().zip(&qb).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
            qa = qa.map(|c| -c);
        }
        snap.tracker.advance(0.0, 1.0, |t| {
            let q = [0, 1, 2, 3].map(|i| (1.0 - t) * qa[i] + t * qb[i]);
            let n = norm4(q);
            q.map(|c| c / n)
        });
        self.restore(&snap)
    }

    /// How far the quaternion's norm is from 1.
    pub fn quaternion_drift(&self) -> f64 {
        let y = self.quat_state();
        (norm4([y[IQ], y[IQ + 1], y[IQ + 2], y[IQ + 3]]) - 1.0).abs()
    }

    /// Renormalise the quaternion if its norm drifted by more than `tol`;
    /// true if the states changed. The outputs do not change: the equations
    /// depend on q/|q| only.
    pub fn renormalise_beyond(&mut self, tol: f64) -> Result<bool, SnapshotError> {
        let mut snap = self.snapshot();
        let n = norm4([snap.state[IQ], snap.state[IQ + 1], snap.state[IQ + 2], snap.state[IQ + 3]]);
        if (n - 1.0).abs() <= tol {
            return Ok(false);
        }
        for c in &mut snap.state[IQ..IQ + 4] {
            *c /= n;
        }
        self.restore(&snap)?;
        Ok(true)
    }

    /// The contact-validity check (lift-off, slip) at the current state with
    /// `inputs` in force, reported at `time`.
    pub fn contact_at(&self, time: f64, inputs: Inputs) -> Result<Option<ContactViolation>, NonFiniteState> {
        let f = self.quat_model().contact_force(self.quat_state(), inputs)?;
        Ok(check_contact(time, f, self.params().friction_coefficient))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chartfree::model::{OUTPUT_NAMES, OUTPUT_OF};

    #[test]
    fn every_output_is_chart_free_or_of_the_chart_and_inputs() {
        let of_chart = [
            output::heading,
            output::lean,
            output::spin,
            output::swing,
            output::heading_rate,
            output::lean_rate,
            output::spin_rate,
            output::swing_rate,
            output::tau_drive,
            output::tau_steer,
        ];
        for (k, f) in Outputs::FIELDS.iter().enumerate() {
            let chart_free = CHART_FREE_OF[k];
            assert_eq!(chart_free.is_some(), !of_chart.contains(&k), "{}", f.name);
            if let Some(i) = chart_free {
                assert_eq!((OUTPUT_OF[i], OUTPUT_NAMES[i]), (k, f.name));
            }
        }
    }

    #[test]
    fn tangents_of_outputs_match_central_differences() {
        let s = crate::Scenario::builtin("paper-fig3").unwrap();
        let mut p = s.plant().unwrap();
        let u = Inputs::new(1.0, 0.2);
        p.step(0.3, u).unwrap();
        let all = Unknowns::new((0..Outputs::FIELDS.len()).map(Unknown::Output));
        // Direction: state 9 (a rate) and the steer torque.
        let dir = |d: usize| {
            [if d == 9 {
                1.0
            } else if d == N_QSTATES + 1 {
                0.5
            } else {
                0.0
            }]
        };
        let mut t = vec![0.0; all.len()];
        p.tangents::<1>(u, &all, dir, |i, v| t[i] = v[0]).unwrap();
        let at = |e: f64| {
            let mut q = p.clone();
            let mut snap = q.snapshot();
            snap.state[9] += e;
            snap.inputs = Inputs::new(1.0, 0.2 + 0.5 * e);
            q.restore(&snap).unwrap();
            q.outputs_following().to_array()
        };
        let (hi, lo, e) = (at(1e-6), at(-1e-6), 1e-6);
        for (k, f) in Outputs::FIELDS.iter().enumerate() {
            let fd = (hi[k] - lo[k]) / (2.0 * e);
            assert!((fd - t[k]).abs() <= 1e-5 * (1.0 + fd.abs()), "{}: AD {} FD {fd}", f.name, t[k]);
        }
    }
}
