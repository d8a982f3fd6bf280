//! `Plant` (one robot in-process) and `simulate` (a whole scenario, as `spherebot simulate`).

use std::time::{Duration, Instant};

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use spherebot_plant::scenario::{PlantStepper, Stepper};
use spherebot_plant::{Outputs, Snapshot, StepError};

use crate::{inputs, outputs_dict, param_err, raise, scenario_with, step_error};

/// A step longer than this many seconds releases the GIL (shorter ones cost less than releasing it).
const DETACH_DT: f64 = 0.05;

/// One robot, in-process: the Rust plant.
///
/// ``Plant(scenario="paper-fig3", **overrides)``: a built-in scenario or a
/// scenario .toml file, with any public parameter, initial condition, solver
/// setting (``integrator="rk4"``, ``max_step``, ``rtol``, ...) or held torque
/// (``tau_drive``, ``tau_steer``) overridden by name.
#[pyclass(module = "spherebot")]
pub struct Plant {
    plant: spherebot_plant::Plant,
    last: Option<spherebot_plant::StepReport>,
}

#[pymethods]
impl Plant {
    #[new]
    #[pyo3(signature = (scenario = "paper-fig3", **overrides))]
    fn new(scenario: Option<&str>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let sc = scenario_with(scenario, overrides, false)?;
        let mut plant = sc.plant().map_err(|e| param_err(e.to_string()))?;
        plant.set_inputs(sc.inputs.at(0.0)).map_err(|e| step_error(&e))?;
        Ok(Plant { plant, last: None })
    }

    /// Advance ``dt`` seconds with the torques (N·m) held; a torque not
    /// given keeps its value (the scenario's at first). Returns the number of
    /// internal steps; raises ``StepError`` (state unchanged) if refused.
    /// ``contact`` tells whether the step met lift-off or slip.
    #[pyo3(signature = (dt, tau_drive = None, tau_steer = None))]
    fn step(&mut self, py: Python<'_>, dt: f64, tau_drive: Option<f64>, tau_steer: Option<f64>) -> PyResult<u64> {
        let held = self.plant.inputs();
        let u = inputs(tau_drive.unwrap_or(held.tau_drive), tau_steer.unwrap_or(held.tau_steer))?;
        let plant = &mut self.plant;
        let r = if dt > DETACH_DT { py.detach(|| plant.step(dt, u)) } else { plant.step(dt, u) };
        match r {
            Ok(rep) => {
                let n = rep.internal_steps;
                self.last = Some(rep);
                Ok(n)
            }
            Err(e) => Err(step_error(&e)),
        }
    }

    /// The contact violation the last step met: None, "lift-off" or "slip".
    #[getter]
    fn contact(&self) -> Option<&'static str> {
        match self.last.as_ref()?.contact? {
            spherebot_plant::ContactViolation::LiftOff { .. } => Some("lift-off"),
            spherebot_plant::ContactViolation::Slip { .. } => Some("slip"),
        }
    }

    /// The torques held now: (tau_drive, tau_steer), N·m.
    #[getter]
    fn inputs(&self) -> (f64, f64) {
        let u = self.plant.inputs();
        (u.tau_drive, u.tau_steer)
    }

    /// Simulated time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.plant.time()
    }

    /// Every public output, by name (``spherebot.OUTPUTS``).
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        outputs_dict(py, &self.plant.outputs())
    }

    /// Every public output as a float64 array, in the order of ``spherebot.OUTPUTS``.
    fn output_array<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.plant.outputs().to_array().to_vec().into_pyarray(py)
    }

    /// The whole state (time, state, tracker, held torques, solver memory,
    /// parameters) in the versioned state format of the FMUs.
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.plant.snapshot().to_bytes())
    }

    /// Restore a state from ``get_state``; raises ``StateError`` (state unchanged) if it is not one.
    fn set_state(&mut self, state: &[u8]) -> PyResult<()> {
        let snap = Snapshot::from_bytes(state).map_err(|e| raise("StateError", (e.to_string(),)))?;
        self.plant.restore(&snap).map_err(|e| raise("StateError", (e.to_string(),)))
    }

    fn __repr__(&self) -> String {
        format!("Plant(t={}, integrator={})", self.plant.time(), self.plant.solver().integrator.name())
    }
}

/// `PlantStepper` that gives up when Python has a signal pending (Ctrl-C),
/// looked at every 50 ms of wall time.
struct Interruptible {
    inner: PlantStepper,
    checked: Instant,
}

enum Stop {
    Step(StepError),
    Signal(PyErr),
}

impl Interruptible {
    fn poll(&mut self) -> Result<(), Stop> {
        if self.checked.elapsed() >= Duration::from_millis(50) {
            self.checked = Instant::now();
            Python::attach(|py| py.check_signals()).map_err(Stop::Signal)?;
        }
        Ok(())
    }
}

impl Stepper for Interruptible {
    type Error = Stop;

    fn set_inputs(&mut self, u: spherebot_plant::Inputs) -> Result<(), Stop> {
        self.inner.set_inputs(u).map_err(Stop::Step)
    }

    fn step(&mut self, dt: f64, u: spherebot_plant::Inputs) -> Result<(), Stop> {
        self.poll()?;
        self.inner.step(dt, u).map_err(Stop::Step)
    }

    fn outputs(&mut self) -> Result<Outputs, Stop> {
        self.inner.outputs().map_err(Stop::Step)
    }
}

/// Run a scenario as ``spherebot simulate`` does (the same steps, so the
/// same numbers as its CSV) and return the CSV's columns: ``t`` and every
/// output, each a float64 array. The GIL is released; Ctrl-C stops the run.
/// A run that fails raises ``StepError`` with the rows so far in
/// ``.columns`` (nothing computed is lost).
#[pyfunction]
#[pyo3(signature = (scenario = "paper-fig3", **overrides))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: Option<&str>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = scenario_with(scenario, overrides, true)?;
    let plant = sc.plant().map_err(|e| param_err(e.to_string()))?;
    let mut stepper = Interruptible { inner: PlantStepper::new(plant), checked: Instant::now() };
    let mut rows: Vec<(f64, Outputs)> = Vec::new();
    let r = py.detach(|| sc.drive(&mut stepper, |t, o| rows.push((t, *o)), |_| {}));
    let cols = columns(py, &rows)?;
    match r {
        Ok(_) => Ok(cols),
        Err(e) => {
            let err = match e.error {
                Stop::Signal(err) => err,
                Stop::Step(s) => step_error(&s),
            };
            let _ = err.value(py).setattr("columns", &cols);
            Err(err)
        }
    }
}

fn columns<'py>(py: Python<'py>, rows: &[(f64, Outputs)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", rows.iter().map(|r| r.0).collect::<Vec<f64>>().into_pyarray(py))?;
    for (k, name) in Outputs::names().enumerate() {
        let col: Vec<f64> = rows.iter().map(|r| r.1.to_array()[k]).collect();
        d.set_item(name, col.into_pyarray(py))?;
    }
    Ok(d)
}
