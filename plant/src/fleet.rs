//! Many independent plants stepped together: [`Fleet::step`] advances every
//! robot by the same `dt`, each with its own torques, in parallel on the
//! caller's thread pool ([`Fleet::on`]; rayon's global pool when none is
//! given), and returns every robot's result and
//! outputs. Each robot's step is exactly [`Plant::step`] followed by
//! [`Plant::outputs`], so a fleet is bit-identical to N separate plants. A
//! robot whose step fails reports its own error and keeps its state (as
//! [`Plant::step`] does); the others step on. Stepping allocates nothing:
//! the results live in the fleet and are overwritten by each step.

pub mod auto;
pub mod lanes;

use rayon::prelude::*;

use crate::error::StepError;
use crate::plant::{Plant, StepReport};
use crate::state::{Inputs, Outputs};

/// Fewest robots one rayon task steps (a step is about 1 µs: smaller tasks
/// would cost more in scheduling than they save).
const MIN_ROBOTS_PER_TASK: usize = 8;

/// One robot after a fleet step (or a reset).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// The step's report, or why it failed (then the state is unchanged).
    /// After a reset: an empty report.
    pub result: Result<StepReport, StepError>,
    /// The robot's simulated time, s.
    pub time: f64,
    /// Every public output now ([`Plant::outputs`]).
    pub outputs: Outputs,
}

impl RobotState {
    fn of(plant: &Plant) -> Self {
        RobotState { result: Ok(StepReport::default()), time: plant.time(), outputs: plant.outputs() }
    }
}

/// A fleet step was given the wrong number of torques.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FleetError {
    /// `torques.len()` is not the fleet's size.
    #[error("fleet of {robots} robots given {got} torque pairs")]
    InputCount {
        /// Torque pairs given.
        got: usize,
        /// Robots in the fleet.
        robots: usize,
    },
    /// A robot index past the end.
    #[error("robot index {index} is out of range: the fleet has {robots} robots")]
    Index {
        /// The index.
        index: usize,
        /// Robots in the fleet.
        robots: usize,
    },
}

/// The threads a fleet steps on, chosen by its caller ([`pool`]).
pub type Pool = std::sync::Arc<rayon::ThreadPool>;

/// The fleet's thread pool could not be started.
#[derive(Debug, thiserror::Error)]
#[error("cannot start the fleet's threads: {0}")]
pub struct PoolError(String);

/// A pool of `threads` threads (0: one per core) to step fleets on.
pub fn pool(threads: usize) -> Result<Pool, PoolError> {
    let p = rayon::ThreadPoolBuilder::new().num_threads(threads).thread_name(|i| format!("fleet-{i}")).build();
    p.map(std::sync::Arc::new).map_err(|e| PoolError(e.to_string()))
}

/// N plants stepped in lockstep.
#[derive(Debug, Clone)]
pub struct Fleet {
    plants: Vec<Plant>,
    states: Vec<RobotState>,
    pool: Option<Pool>,
}

impl Fleet {
    /// A fleet of these plants (robot `i` is `plants[i]`).
    pub fn new(plants: Vec<Plant>) -> Self {
        let states = plants.iter().map(RobotState::of).collect();
        Fleet { plants, states, pool: None }
    }

    /// The fleet stepping on `pool` (else on rayon's global pool).
    pub fn on(mut self, pool: Option<Pool>) -> Self {
        self.pool = pool;
        self
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.plants.len()
    }

    /// No robots?
    pub fn is_empty(&self) -> bool {
        self.plants.is_empty()
    }

    /// Robot `i`'s plant.
    pub fn plant(&self, i: usize) -> Option<&Plant> {
        self.plants.get(i)
    }

    /// Every plant, in robot order.
    pub fn plants(&self) -> &[Plant] {
        &self.plants
    }

    /// Every robot's state after the last step or reset.
    pub fn states(&self) -> &[RobotState] {
        &self.states
    }

    /// Replace robot `i`'s plant (a per-robot reset); the others are untouched.
    pub fn reset_robot(&mut self, i: usize, plant: Plant) -> Result<&RobotState, FleetError> {
        let robots = self.len();
        let slot = self.plants.get_mut(i).ok_or(FleetError::Index { index: i, robots })?;
        *slot = plant;
        self.states[i] = RobotState::of(&self.plants[i]);
        Ok(&self.states[i])
    }

    /// Replace every plant (a fleet reset; the size may change).
    pub fn reset(&mut self, plants: Vec<Plant>) -> &[RobotState] {
        *self = Fleet::new(plants);
        &self.states
    }

    /// Set robot `i`'s held torques without stepping ([`Plant::set_inputs`]).
    pub fn set_inputs(&mut self, i: usize, inputs: Inputs) -> Result<&RobotState, FleetError> {
        let robots = self.len();
        let plant = self.plants.get_mut(i).ok_or(FleetError::Index { index: i, robots })?;
        let result = plant.set_inputs(inputs).map(|()| StepReport::default());
        self.states[i] = RobotState { result, time: plant.time(), outputs: plant.outputs() };
        Ok(&self.states[i])
    }

    /// Advance every robot by `dt` with its torques (`torques[i]` for robot
    /// `i`), in parallel. Each robot's result is its own: a failed step
    /// (invalid `dt`, a non-finite torque, a tolerance failure) leaves that
    /// robot as it was and is reported in its [`RobotState::result`].
    pub fn step(&mut self, dt: f64, torques: &[Inputs]) -> Result<&[RobotState], FleetError> {
        self.step_with(dt, torques.len(), |i| torques[i])
    }

    /// [`Fleet::step`] with the torques read through `torque(i)` (e.g. straight
    /// from a message, without copying them into a slice first). `n` must be
    /// the fleet's size.
    pub fn step_with(
        &mut self,
        dt: f64,
        n: usize,
        torque: impl Fn(usize) -> Inputs + Sync,
    ) -> Result<&[RobotState], FleetError> {
        if n != self.len() {
            return Err(FleetError::InputCount { got: n, robots: self.len() });
        }
        let Fleet { plants, states, pool } = self;
        let one = |i: usize, plant: &mut Plant, state: &mut RobotState| {
            state.result = plant.step(dt, torque(i));
            state.time = plant.time();
            state.outputs = plant.outputs();
        };
        if plants.len() < MIN_ROBOTS_PER_TASK {
            // Too few robots to split: stepped on the calling thread (no hand-off to a pool).
            for (i, (plant, state)) in plants.iter_mut().zip(states.iter_mut()).enumerate() {
                one(i, plant, state);
            }
            return Ok(&self.states);
        }
        let mut work = || {
            plants
                .par_iter_mut()
                .zip(states.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_ROBOTS_PER_TASK)
                .for_each(|(i, (plant, state))| one(i, plant, state))
        };
        match pool {
            Some(p) => p.install(work),
            None => work(),
        }
        Ok(&self.states)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Scenario, SolverSettings};

    fn plants(n: usize) -> Vec<Plant> {
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        (0..n)
            .map(|i| {
                let mut init = sc.initial;
                init.lean0 += 0.01 * i as f64;
                Plant::new(sc.params, init, SolverSettings::rk4(1e-3)).expect("plant")
            })
            .collect()
    }

    fn torque(i: usize, k: usize) -> Inputs {
        Inputs::new(1.0 + 0.1 * ((i * 7 + k) as f64 * 0.01).sin(), 0.2 * ((i + 3 * k) as f64 * 0.02).cos())
    }

    fn bits(o: &Outputs) -> Vec<u64> {
        o.to_array().iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn fleet_is_bit_identical_to_separate_plants() {
        let n = 37;
        let mut fleet = Fleet::new(plants(n));
        let mut alone = plants(n);
        for k in 0..200 {
            let u: Vec<Inputs> = (0..n).map(|i| torque(i, k)).collect();
            let states = fleet.step(1e-3, &u).expect("step");
            for (i, p) in alone.iter_mut().enumerate() {
                let rep = p.step(1e-3, u[i]);
                assert_eq!(states[i].result, rep, "robot {i} step {k}");
                assert_eq!(states[i].time.to_bits(), p.time().to_bits());
                assert_eq!(bits(&states[i].outputs), bits(&p.outputs()), "robot {i} step {k}");
            }
        }
        for (a, b) in fleet.plants().iter().zip(&alone) {
            assert_eq!(a.snapshot(), b.snapshot());
        }
    }

    #[test]
    fn a_failing_robot_reports_its_error_and_the_others_step_on() {
        let n = 20;
        let sc = Scenario::builtin("paper-fig3").expect("builtin");
        let mut ps = plants(n);
        // Robot 5 may take one internal step: a 10 ms step needs ten (TooManySteps).
        ps[5] = Plant::new(sc.params, sc.initial, SolverSettings { max_steps: 1, ..SolverSettings::rk4(1e-3) })
            .expect("plant");
        let mut fleet = Fleet::new(ps.clone());
        let mut alone = ps;
        let before5 = fleet.plant(5).expect("robot 5").snapshot();
        let before9 = fleet.plant(9).expect("robot 9").snapshot();
        let mut u: Vec<Inputs> = (0..n).map(|i| torque(i, 0)).collect();
        u[9] = Inputs::new(f64::NAN, 0.0);
        let states = fleet.step(1e-2, &u).expect("step").to_vec();
        assert!(matches!(states[5].result, Err(StepError::TooManySteps { .. })), "{:?}", states[5].result);
        assert!(matches!(states[9].result, Err(StepError::NonFiniteInput { name: "tau_drive", .. })));
        assert_eq!(fleet.plant(5).expect("5").snapshot(), before5, "a failed robot keeps its state");
        assert_eq!(fleet.plant(9).expect("9").snapshot(), before9);
        assert_eq!(states[5].time, 0.0);
        for (i, p) in alone.iter_mut().enumerate() {
            let rep = p.step(1e-2, u[i]);
            // (NaN != NaN: the failed robots' errors are compared by their text.)
            assert_eq!(format!("{:?}", states[i].result), format!("{rep:?}"), "robot {i}");
            if i != 5 && i != 9 {
                assert!(rep.is_ok());
                assert_eq!(bits(&states[i].outputs), bits(&p.outputs()), "robot {i} stepped as if alone");
            }
        }
        // The failed robots step again once given a valid step.
        u[9] = torque(9, 1);
        let states = fleet.step(1e-3, &u).expect("step");
        assert!(states.iter().all(|s| s.result.is_ok()));
    }

    #[test]
    fn sizes_indices_and_resets() {
        let mut fleet = Fleet::new(plants(4));
        assert_eq!(
            fleet.step(1e-3, &[Inputs::default(); 3]).unwrap_err(),
            FleetError::InputCount { got: 3, robots: 4 }
        );
        assert!(matches!(fleet.reset_robot(4, plants(1).remove(0)), Err(FleetError::Index { index: 4, robots: 4 })));
        fleet.step(1e-3, &[Inputs::new(1.0, 0.0); 4]).expect("step");
        let fresh = plants(4);
        let s = fleet.reset_robot(2, fresh[2].clone()).expect("reset");
        assert_eq!(s.time, 0.0);
        assert_eq!(fleet.states()[1].time, 1e-3, "the others keep their run");
        assert_eq!(fleet.plant(2).expect("2").snapshot(), fresh[2].snapshot());
        fleet.reset(plants(6));
        assert_eq!(fleet.len(), 6);
        assert!(fleet.states().iter().all(|s| s.time == 0.0));
        let s = fleet.set_inputs(0, Inputs::new(0.0, f64::INFINITY)).expect("robot 0");
        assert!(matches!(s.result, Err(StepError::NonFiniteInput { name: "tau_steer", .. })));
    }
}
