//! Scenarios: parameters, initial conditions, duration, output interval,
//! inputs (constant or a piecewise-constant time table) and solver settings.
//! Built in: the paper's `paper-fig3` and `paper-fig4`, and `steer-from-rest`
//! (a steer torque alone from rest: the axle passes through vertical); others
//! come from TOML.

use serde::{Deserialize, Serialize};

use crate::error::{BuildError, StepError};
use crate::params::Params;
use crate::plant::Plant;
use crate::solver::SolverSettings;
use crate::state::{ContactViolation, InitialConditions, Inputs, Outputs};

/// One row of an input table: from time `t` on, these torques.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputRow {
    /// Switch time, s.
    pub t: f64,
    /// Drive torque from `t` on, N·m.
    #[serde(default)]
    pub tau_drive: f64,
    /// Steer torque from `t` on, N·m.
    #[serde(default)]
    pub tau_steer: f64,
}

/// The inputs of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum InputSchedule {
    /// The same torques throughout.
    Constant(Inputs),
    /// Piecewise constant: row k applies on [t_k, t_{k+1}). The first row is at t = 0.
    Table(Vec<InputRow>),
}

impl InputSchedule {
    /// The inputs in force at time `t` (the row switched on at or before `t`).
    pub fn at(&self, t: f64) -> Inputs {
        match self {
            InputSchedule::Constant(i) => *i,
            InputSchedule::Table(rows) => {
                let mut cur = Inputs::default();
                for r in rows {
                    if r.t <= t {
                        cur = Inputs::new(r.tau_drive, r.tau_steer);
                    } else {
                        break;
                    }
                }
                cur
            }
        }
    }

    /// Switch times after 0, in order.
    pub fn switch_times(&self) -> Vec<f64> {
        match self {
            InputSchedule::Constant(_) => Vec::new(),
            InputSchedule::Table(rows) => rows.iter().map(|r| r.t).filter(|&t| t > 0.0).collect(),
        }
    }
}

/// A complete run description.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name (for logs and plots).
    pub name: String,
    /// Physical parameters.
    pub params: Params,
    /// Initial conditions.
    pub initial: InitialConditions,
    /// Duration, s.
    pub duration: f64,
    /// Output interval, s.
    pub output_interval: f64,
    /// Inputs.
    pub inputs: InputSchedule,
    /// Solver settings.
    pub solver: SolverSettings,
}

/// A scenario file could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// Not valid TOML or not the schema.
    #[error("scenario file is not valid: {0}")]
    Parse(String),
    /// A value out of range.
    #[error("scenario field `{field}` = {value} is invalid: it {bound}")]
    Invalid {
        /// Field path, e.g. `inputs.table[2].t`.
        field: String,
        /// The value.
        value: f64,
        /// The bound.
        bound: String,
    },
    /// Constant torques and a table given together.
    #[error("scenario `[inputs]` gives both constant torques and a `table`; give one or the other")]
    AmbiguousInputs,
    /// Parameters, solver settings or initial conditions invalid.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// Unknown built-in name.
    #[error("unknown scenario `{0}`: give a built-in name (paper-fig3, paper-fig4, steer-from-rest) or the path of a .toml file")]
    Unknown(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: Option<String>,
    duration: f64,
    #[serde(default = "default_output_interval")]
    output_interval: f64,
    #[serde(default)]
    params: Params,
    #[serde(default)]
    initial: InitialConditions,
    #[serde(default)]
    solver: SolverSettings,
    #[serde(default)]
    inputs: InputsFile,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct InputsFile {
    tau_drive: Option<f64>,
    tau_steer: Option<f64>,
    table: Option<Vec<InputRow>>,
}

fn default_output_interval() -> f64 {
    0.01
}

/// Names of the built-in scenarios.
pub const BUILTIN: [&str; 3] = ["paper-fig3", "paper-fig4", "steer-from-rest"];

impl Scenario {
    /// A built-in scenario by name.
    pub fn builtin(name: &str) -> Option<Scenario> {
        let fig = InitialConditions { lean0: std::f64::consts::FRAC_PI_4, ..Default::default() };
        let (initial, inputs, duration) = match name {
            "paper-fig3" => (fig, Inputs::new(1.0, 0.0), 10.0),
            "paper-fig4" => (fig, Inputs::new(0.1, 0.0), 30.0),
            // From rest, upright: the steer torque alone rolls the sphere sideways and
            // brings the axle through vertical (lean −π/2) after about 3 s.
            "steer-from-rest" => (InitialConditions::default(), Inputs::new(0.0, 1.0), 10.0),
            _ => return None,
        };
        Some(Scenario {
            name: name.to_string(),
            params: Params::default(),
            initial,
            duration,
            output_interval: 0.01,
            inputs: InputSchedule::Constant(inputs),
            solver: SolverSettings::default(),
        })
    }

    /// Parse a scenario file (TOML; schema in the README) and validate it.
    pub fn from_toml(text: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
        let f: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        let inputs = match (f.inputs.table, f.inputs.tau_drive, f.inputs.tau_steer) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => return Err(ScenarioError::AmbiguousInputs),
            (Some(rows), None, None) => InputSchedule::Table(rows),
            (None, d, s) => InputSchedule::Constant(Inputs::new(d.unwrap_or(0.0), s.unwrap_or(0.0))),
        };
        let sc = Scenario {
            name: f.name.unwrap_or_else(|| default_name.to_string()),
            params: f.params,
            initial: f.initial,
            duration: f.duration,
            output_interval: f.output_interval,
            inputs,
            solver: f.solver,
        };
        sc.validate()?;
        Ok(sc)
    }

    /// Check every field; the error names it and its bound.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let invalid = |field: &str, value: f64, bound: &str| ScenarioError::Invalid {
            field: field.to_string(),
            value,
            bound: bound.to_string(),
        };
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(invalid("duration", self.duration, "must be finite and > 0"));
        }
        if !(self.output_interval.is_finite() && self.output_interval > 0.0) {
            return Err(invalid("output_interval", self.output_interval, "must be finite and > 0"));
        }
        if self.duration / self.output_interval > 1e8 {
            return Err(invalid(
                "output_interval",
                self.output_interval,
                "gives more than 1e8 output rows; make it larger",
            ));
        }
        match &self.inputs {
            InputSchedule::Constant(i) => {
                for (n, v) in [("inputs.tau_drive", i.tau_drive), ("inputs.tau_steer", i.tau_steer)] {
                    if !v.is_finite() {
                        return Err(invalid(n, v, "must be finite"));
                    }
                }
            }
            InputSchedule::Table(rows) => {
                if rows.is_empty() {
                    return Err(ScenarioError::Parse("`inputs.table` is empty; give at least one row at t = 0".into()));
                }
                for (k, r) in rows.iter().enumerate() {
                    for (n, v) in [("t", r.t), ("tau_drive", r.tau_drive), ("tau_steer", r.tau_steer)] {
                        if !v.is_finite() {
                            return Err(invalid(&format!("inputs.table[{k}].{n}"), v, "must be finite"));
                        }
                    }
                    if k == 0 && r.t != 0.0 {
                        return Err(invalid("inputs.table[0].t", r.t, "must be 0 (the table starts at t = 0)"));
                    }
                    if k > 0 && r.t <= rows[k - 1].t {
                        return Err(invalid(
                            &format!("inputs.table[{k}].t"),
                            r.t,
                            "must be greater than the previous row's t",
                        ));
                    }
                }
            }
        }
        // Builds the plant once, which validates params, solver and initial conditions.
        Plant::new(self.params, self.initial, self.solver)?;
        Ok(())
    }

    /// A plant at this scenario's initial state.
    pub fn plant(&self) -> Result<Plant, BuildError> {
        Plant::new(self.params, self.initial, self.solver)
    }

    /// Every time an integration step must end at: the output times and the
    /// input switch times, merged in order, ending at `duration`. Each entry
    /// says whether a row is written there. Lazy: a run of 10^8 rows does not
    /// hold 10^8 times in memory before its first step.
    pub fn event_times(&self) -> impl Iterator<Item = (f64, bool)> + '_ {
        let n = (self.duration / self.output_interval * (1.0 - 1e-12)).ceil() as u64;
        // With an interval of 1/N s (0.01, 0.001, ...), k/N is the double
        // nearest to the exact time, so a CSV shows 0.35 rather than 0.35000000000000003.
        let per_second = (1.0 / self.output_interval).round();
        let exact_rate =
            per_second >= 1.0 && (1.0 / per_second - self.output_interval).abs() <= 1e-15 * self.output_interval;
        let (interval, duration) = (self.output_interval, self.duration);
        let output_time = move |k: u64| {
            let t = if exact_rate { k as f64 / per_second } else { k as f64 * interval };
            (t.min(duration), true)
        };
        let mut switches: Vec<f64> = self.inputs.switch_times().into_iter().filter(|&t| t < duration).collect();
        switches.sort_by(f64::total_cmp);
        // The two ordered streams merged (an output first on a tie), then
        // coincident times (a switch that falls on an output time) merged
        // into the first of them.
        let mut outputs = (1..=n).map(output_time).peekable();
        let mut switches = switches.into_iter().map(|t| (t, false)).peekable();
        let mut merged = std::iter::from_fn(move || match (outputs.peek(), switches.peek()) {
            (Some(o), Some(s)) if s.0 < o.0 => switches.next(),
            (Some(_), _) => outputs.next(),
            (None, _) => switches.next(),
        });
        let mut pending = merged.next();
        std::iter::from_fn(move || {
            let mut cur = pending.take()?;
            loop {
                match merged.next() {
                    Some((t, row)) if (t - cur.0).abs() <= 1e-12 * t.abs().max(1.0) => cur.1 |= row,
                    next => {
                        pending = next;
                        return Some(cur);
                    }
                }
            }
        })
    }

    /// Step anything that can be stepped (the plant here, the FMU, a plant
    /// on a bus) through this scenario: outputs at t = 0 with the first
    /// inputs, then a step to every event time with the inputs held, so that
    /// steps end exactly at output and switch times; at a switch time the
    /// new inputs are put in force before the row is taken, so the row
    /// shows the state there and the input applied from then on. `progress`
    /// gets the time after each step. Returns the time reached.
    pub fn drive<S: Stepper>(
        &self,
        stepper: &mut S,
        mut row: impl FnMut(f64, &Outputs),
        mut progress: impl FnMut(f64),
    ) -> Result<f64, DriveError<S::Error>> {
        let at = |time: f64| move |error| DriveError { time, error };
        stepper.set_inputs(self.inputs.at(0.0)).map_err(at(0.0))?;
        row(0.0, &stepper.outputs().map_err(at(0.0))?);
        let mut t = 0.0;
        for (target, write) in self.event_times() {
            let inputs = self.inputs.at(t);
            stepper.step(target - t, inputs).map_err(at(t))?;
            t = target;
            let next = self.inputs.at(t);
            if next != inputs {
                stepper.set_inputs(next).map_err(at(t))?;
            }
            if write {
                row(t, &stepper.outputs().map_err(at(t))?);
            }
            progress(t);
        }
        Ok(t)
    }

    /// Run the scenario with the plant library. `row` gets (t, outputs) at
    /// t = 0 and every output time (see [`Scenario::drive`]).
    pub fn run(&self, mut row: impl FnMut(f64, &Outputs), progress: impl FnMut(f64)) -> Result<RunSummary, RunError> {
        let plant = self.plant().map_err(|e| RunError::Build(e.into()))?;
        let mut stepper = PlantStepper::new(plant);
        let mut rows = 0;
        let end = self
            .drive(
                &mut stepper,
                |t, o| {
                    rows += 1;
                    row(t, o)
                },
                progress,
            )
            .map_err(|e| RunError::Step { time: e.time, error: e.error })?;
        Ok(RunSummary { rows, final_time: end, ..stepper.summary })
    }
}

/// How a run reaches a plant, wherever it is: the one plant-access trait of
/// the scenario driver ([`Scenario::drive`]), `spherebot cosim`, `spherebot
/// drive` and the closed loop of `spherebot-control`. Each backend has its
/// adapter beside it: [`PlantStepper`] (the library), the FMU instances of
/// `spherebot-master`, the bus client of `spherebot-bus`.
pub trait Stepper {
    /// Why a call failed.
    type Error;
    /// Put these inputs in force without stepping (the outputs show them).
    fn set_inputs(&mut self, inputs: Inputs) -> Result<(), Self::Error>;
    /// Advance exactly `dt` with `inputs` held (the inputs last set).
    fn step(&mut self, dt: f64, inputs: Inputs) -> Result<(), Self::Error>;
    /// Every public output now.
    fn outputs(&mut self) -> Result<Outputs, Self::Error>;
    /// A contact-validity violation (lift-off or slip) reported inside the
    /// last step, described, if the backend reports them; taken once.
    fn contact_warning(&mut self) -> Option<String> {
        None
    }
}

/// A [`Scenario::drive`] call failed at `time`.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveError<E> {
    /// Time of the last good state (the start of the failed step), s.
    pub time: f64,
    /// The stepper's error.
    pub error: E,
}

/// The library's plant as a [`Stepper`], with a run's counters.
#[derive(Debug, Clone)]
pub struct PlantStepper {
    /// The plant.
    pub plant: Plant,
    /// Internal steps and contact warnings so far.
    pub summary: RunSummary,
    warning: Option<ContactViolation>,
}

impl PlantStepper {
    /// Step `plant`.
    pub fn new(plant: Plant) -> Self {
        PlantStepper { plant, summary: RunSummary::default(), warning: None }
    }
}

impl Stepper for PlantStepper {
    type Error = StepError;

    fn set_inputs(&mut self, inputs: Inputs) -> Result<(), StepError> {
        self.plant.set_inputs(inputs)
    }

    fn step(&mut self, dt: f64, inputs: Inputs) -> Result<(), StepError> {
        let rep = self.plant.step(dt, inputs)?;
        self.summary.internal_steps += rep.internal_steps;
        if let Some(c) = rep.contact {
            self.summary.contact_warnings += 1;
            self.summary.first_contact_warning.get_or_insert(c);
        }
        self.warning = rep.contact;
        Ok(())
    }

    fn contact_warning(&mut self) -> Option<String> {
        self.warning.take().map(|v| v.to_string())
    }

    fn outputs(&mut self) -> Result<Outputs, StepError> {
        Ok(self.plant.outputs())
    }
}

/// What a run reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunSummary {
    /// Rows written.
    pub rows: u64,
    /// Internal integrator steps.
    pub internal_steps: u64,
    /// Number of output intervals in which the contact check failed.
    pub contact_warnings: u64,
    /// The first contact violation.
    pub first_contact_warning: Option<ContactViolation>,
    /// Time reached, s.
    pub final_time: f64,
}

/// A run failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The scenario is invalid.
    #[error(transparent)]
    Build(#[from] ScenarioError),
    /// A step failed.
    #[error("step from t = {time} s failed: {error}")]
    Step {
        /// Start time of the failed step, s.
        time: f64,
        /// Why.
        error: StepError,
    },
}
