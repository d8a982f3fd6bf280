//! `Fleet`: N robots stepped in lockstep, in parallel, over numpy arrays.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use spherebot_plant::{AutoFleet, Inputs, Integrator, Plant, StepError, N_OUTPUTS};

use crate::{param_err, raise, scenario_with, step_error, type_name};

/// ``n`` robots of one scenario, stepped together on a thread pool, each
/// robot bit-identical to its own ``Plant``.
///
/// ``Fleet(n, scenario="paper-fig3", integrator="rk4", threads=0, **overrides)``:
/// RK4 fleets of two robots or more step four robots per SIMD block (AVX2
/// where the CPU has it); one robot, and ``integrator="dopri5"``, step each
/// robot with its own solver.
/// ``threads=0`` uses one thread per core.
#[pyclass(module = "spherebot")]
pub struct Fleet {
    inner: AutoFleet,
    /// One robot's plant at the scenario's start (for `reset`).
    start: Plant,
    torques: Vec<Inputs>,
}

/// Torques from a float64 array of shape (n, 2), copied (Python may change the array meanwhile).
pub(crate) fn torques_of(a: &Bound<'_, PyAny>, n: usize, out: &mut Vec<Inputs>) -> PyResult<()> {
    let arr = a.cast::<PyArray2<f64>>().map_err(|_| {
        let (dtype, shape) = describe(a);
        raise(
            "ParameterError",
            (format!(
                "torques must be a float64 numpy array of shape ({n}, 2); got {} with dtype {dtype}, shape {shape}",
                type_name(a)
            ),),
        )
    })?;
    if arr.shape() != [n, 2] {
        return Err(param_err(format!("torques must have shape ({n}, 2) (one row per robot); got {:?}", arr.shape())));
    }
    let ro = arr.try_readonly()?;
    let view = ro.as_array();
    out.clear();
    for (i, row) in view.outer_iter().enumerate() {
        let (d, s) = (row[0], row[1]);
        for (name, value) in [("tau_drive", d), ("tau_steer", s)] {
            if !value.is_finite() {
                let e = StepError::NonFiniteInput { name, value };
                return Err(step_error_robot(&e, i));
            }
        }
        out.push(Inputs::new(d, s));
    }
    Ok(())
}

fn describe(a: &Bound<'_, PyAny>) -> (String, String) {
    let get = |k: &str| a.getattr(k).and_then(|v| v.str()).map(|s| s.to_string()).unwrap_or_else(|_| "?".into());
    (get("dtype"), get("shape"))
}

fn step_error_robot(e: &StepError, robot: usize) -> PyErr {
    let err = step_error(e);
    Python::attach(|py| {
        let _ = err.value(py).setattr("robot", robot);
    });
    err
}

#[pymethods]
impl Fleet {
    #[new]
    #[pyo3(signature = (n, scenario = "paper-fig3", integrator = "rk4", threads = 0, **overrides))]
    fn new(
        n: usize,
        scenario: Option<&str>,
        integrator: &str,
        threads: usize,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if n == 0 {
            return Err(param_err("`n` = 0 is invalid: a fleet has at least 1 robot"));
        }
        let mut sc = scenario_with(scenario, overrides, false)?;
        sc.solver.integrator = Integrator::from_name(integrator)
            .ok_or_else(|| param_err(format!("unknown integrator `{integrator}`: use rk4 or dopri5")))?;
        let mut start = sc.plant().map_err(|e| param_err(e.to_string()))?;
        start.set_inputs(sc.inputs.at(0.0)).map_err(|e| step_error(&e))?;
        let pool = spherebot_plant::pool(threads).map_err(|e| raise("SpherebotError", (e.to_string(),)))?;
        let plants = vec![start.clone(); n];
        let inner = AutoFleet::new(plants).on(Some(pool));
        Ok(Fleet { inner, start, torques: Vec::with_capacity(n) })
    }

    /// Number of robots.
    fn __len__(&self) -> usize {
        self.inner.states().len()
    }

    /// Advance every robot by ``dt`` seconds, robot ``i`` with the torques
    /// ``torques[i] = (tau_drive, tau_steer)`` (float64, shape (n, 2)). The
    /// GIL is released. Returns each robot's protocol status (uint16, 0 = ok,
    /// 1 = contact warning; a robot whose step failed keeps its state and
    /// shows the failure's status). Non-finite torques raise ``StepError``
    /// (``.robot`` names the first) before any robot moves.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        dt: f64,
        torques: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<u16>>> {
        let n = self.inner.states().len();
        let mut u = std::mem::take(&mut self.torques);
        let read = torques_of(torques, n, &mut u);
        if let Err(e) = read {
            self.torques = u;
            return Err(e);
        }
        let inner = &mut self.inner;
        let r = py.detach(|| inner.step(dt, &u).map(|_| ()));
        self.torques = u;
        r.map_err(|e| param_err(e.to_string()))?;
        Ok(self.statuses().into_pyarray(py))
    }

    /// Each robot's protocol status after the last step (as ``step`` returns it).
    fn status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u16>> {
        self.statuses().into_pyarray(py)
    }

    /// Every robot's outputs, float64 of shape (n, len(spherebot.OUTPUTS)).
    fn outputs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let st = self.inner.states();
        let mut v = Vec::with_capacity(st.len() * N_OUTPUTS);
        for s in st {
            v.extend_from_slice(&s.outputs.to_array());
        }
        Array2::from_shape_vec((st.len(), N_OUTPUTS), v).expect("n × N_OUTPUTS values").into_pyarray(py)
    }

    /// Every robot's simulated time, s (float64, shape (n,)).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.states().iter().map(|s| s.time).collect::<Vec<f64>>().into_pyarray(py)
    }

    /// Robot ``i`` back to the scenario's start (or, with ``state``, to a
    /// state from ``Plant.get_state``/``Fleet.get_state``); the others go on.
    #[pyo3(signature = (i, state = None))]
    fn reset_robot(&mut self, i: usize, state: Option<&[u8]>) -> PyResult<()> {
        let mut p = self.start.clone();
        if let Some(b) = state {
            let snap = spherebot_plant::Snapshot::from_bytes(b).map_err(|e| raise("StateError", (e.to_string(),)))?;
            p.restore(&snap).map_err(|e| raise("StateError", (e.to_string(),)))?;
        }
        self.inner.reset_robot(i, p).map(|_| ()).map_err(|e| param_err(e.to_string()))
    }

    /// Robot ``i``'s whole state, in the format of ``Plant.get_state``.
    fn get_state<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let n = self.inner.states().len();
        let snap = self
            .inner
            .snapshot(i)
            .ok_or_else(|| param_err(format!("robot index {i} is out of range: the fleet has {n} robots")))?;
        Ok(pyo3::types::PyBytes::new(py, &snap.to_bytes()))
    }

    fn __repr__(&self) -> String {
        let kind = if self.inner.is_laned() { "rk4, SIMD lanes" } else { "one robot per task" };
        format!("Fleet(n={}, {kind})", self.inner.len())
    }
}

impl Fleet {
    fn statuses(&self) -> Vec<u16> {
        self.inner
            .states()
            .iter()
            .map(|s| match &s.result {
                Ok(r) if r.contact.is_some() => spherebot_proto::Status::WarningContact as u16,
                Ok(_) => spherebot_proto::Status::Ok as u16,
                Err(e) => spherebot_proto::step_status(e).0 as u16,
            })
            .collect()
    }
}
