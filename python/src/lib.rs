//! `spherebot._native`: the Rust plant, fleet and bus clients for Python
//! (PyO3, abi3). The Python package `spherebot` (python/python/spherebot)
//! re-exports it; its docs are docs/python.md.
//!
//! Nothing here computes physics or speaks the protocol itself: every call
//! goes to `spherebot-plant` or `spherebot-bus`. This crate converts values,
//! names and errors, and releases the GIL around long work.

#![deny(unsafe_code)]

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use pyo3::BoundObject;
use spherebot_plant::names::Value;
use spherebot_plant::{InitialConditions, Inputs, Integrator, Outputs, Params, Scenario, SolverSettings, StepError};

mod client;
mod fleet;
mod plant;

/// Raise the exception class `name` of `spherebot._errors` (defined in
/// Python, so that `ParameterError` is also a `ValueError`) with `args`.
pub(crate) fn raise(name: &str, args: impl for<'py> IntoPyObject<'py, Target = PyTuple>) -> PyErr {
    Python::attach(|py| {
        let made = py
            .import("spherebot._errors")
            .and_then(|m| m.getattr(name))
            .and_then(|cls| cls.call1(args.into_pyobject(py).map_err(Into::into)?.into_bound()))
            .map(PyErr::from_value);
        made.unwrap_or_else(|e| e)
    })
}

/// A `ParameterError` with this message.
pub(crate) fn param_err(msg: impl Into<String>) -> PyErr {
    raise("ParameterError", (msg.into(),))
}

/// The names a keyword override may use with `Plant`, `Fleet`, `simulate` and the clients' `reset`.
pub(crate) fn override_names(run: bool) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = Params::names().chain(InitialConditions::names()).collect();
    v.extend(SolverSettings::FIELDS.iter().map(|f| f.name));
    v.extend(Inputs::names());
    if run {
        v.extend(["duration", "output_interval"]);
    }
    v
}

/// A built-in scenario, a scenario .toml file, or (None) the model's
/// declared defaults at rest with no torque (10 s, rows every 0.01 s).
pub(crate) fn load_scenario(name: Option<&str>) -> PyResult<Scenario> {
    let Some(name) = name else {
        return Ok(Scenario {
            name: "defaults".into(),
            params: Params::default(),
            initial: InitialConditions::default(),
            duration: 10.0,
            output_interval: 0.01,
            inputs: spherebot_plant::InputSchedule::Constant(Inputs::new(0.0, 0.0)),
            solver: SolverSettings::default(),
        });
    };
    if let Some(sc) = Scenario::builtin(name) {
        return Ok(sc);
    }
    let path = std::path::Path::new(name);
    if !path.exists() {
        return Err(param_err(format!(
            "unknown scenario `{name}`: give a built-in name ({}) or the path of a scenario .toml file",
            spherebot_plant::scenario::BUILTIN.join(", ")
        )));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| param_err(format!("cannot read scenario {}: {e}", path.display())))?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scenario");
    Scenario::from_toml(&text, stem).map_err(|e| param_err(format!("invalid scenario file {}: {e}", path.display())))
}

fn real(name: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    v.extract::<f64>().map_err(|_| param_err(format!("`{name}` must be a real number, got {}", type_name(v))))
}

pub(crate) fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "an object".into())
}

/// The scenario `name` with the keyword overrides applied and validated.
/// `run`: `duration` and `output_interval` are allowed (a whole run).
pub(crate) fn scenario_with(
    name: Option<&str>,
    overrides: Option<&Bound<'_, PyDict>>,
    run: bool,
) -> PyResult<Scenario> {
    let mut sc = load_scenario(name)?;
    let Some(kw) = overrides else {
        return validated(sc);
    };
    let mut torques = sc.inputs.at(0.0);
    let mut torques_set = false;
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        let key = key.as_str();
        if let Some(f) = Params::field(key) {
            (f.set)(&mut sc.params, real(key, &v)?);
        } else if let Some(f) = InitialConditions::field(key) {
            (f.set)(&mut sc.initial, real(key, &v)?);
        } else if let Some(f) = Inputs::field(key) {
            (f.set)(&mut torques, real(key, &v)?);
            torques_set = true;
        } else if let Some(f) = SolverSettings::field(key) {
            // The integrator by its name; the other settings by the table's kind.
            let value = if key == "integrator" {
                let s: String = v.extract().map_err(|_| {
                    param_err(format!("`integrator` must be a string (dopri5 or rk4), got {}", type_name(&v)))
                })?;
                let i = Integrator::from_name(&s)
                    .ok_or_else(|| param_err(format!("unknown integrator `{s}`: use dopri5 or rk4")))?;
                Value::Integer(i.code().into())
            } else if f.integer {
                Value::Integer(
                    v.extract().map_err(|_| param_err(format!("`{key}` must be an integer, got {}", type_name(&v))))?,
                )
            } else {
                Value::Real(real(key, &v)?)
            };
            if !(f.set)(&mut sc.solver, value) {
                let shown = match value {
                    Value::Real(x) => x.to_string(),
                    Value::Integer(n) => n.to_string(),
                };
                return Err(param_err(format!("`{key}` = {shown} is invalid: it {}", f.bounds.describe())));
            }
        } else if let Some(slot) = match key {
            "duration" if run => Some(&mut sc.duration),
            "output_interval" if run => Some(&mut sc.output_interval),
            _ => None,
        } {
            *slot = real(key, &v)?;
        } else {
            return Err(param_err(format!(
                "unknown name `{key}`; the valid names are: {}",
                override_names(run).join(", ")
            )));
        }
    }
    if torques_set {
        sc.inputs = spherebot_plant::InputSchedule::Constant(torques);
    }
    validated(sc)
}

fn validated(sc: Scenario) -> PyResult<Scenario> {
    sc.validate().map_err(|e| param_err(format!("invalid scenario `{}`: {e}", sc.name)))?;
    Ok(sc)
}

/// The Python `StepError` for a step the plant refused or failed.
pub(crate) fn step_error(e: &StepError) -> PyErr {
    let (status, value) = spherebot_proto::step_status(e);
    step_error_status(status as u16, &e.to_string(), value)
}

/// A `StepError` of protocol status `code` (its name from the protocol).
pub(crate) fn step_error_status(code: u16, detail: &str, value: f64) -> PyErr {
    let name = spherebot_proto::Status::from_u16(code).map(|s| format!("{s:?}")).unwrap_or_else(|| "Unknown".into());
    raise("StepError", (detail.to_string(), code, name, value))
}

/// Torques from Python, refused unless finite (named).
pub(crate) fn inputs(tau_drive: f64, tau_steer: f64) -> PyResult<Inputs> {
    for (name, value) in [("tau_drive", tau_drive), ("tau_steer", tau_steer)] {
        if !value.is_finite() {
            return Err(step_error(&StepError::NonFiniteInput { name, value }));
        }
    }
    Ok(Inputs::new(tau_drive, tau_steer))
}

/// The outputs as a dict of public name to value, in CSV order.
pub(crate) fn outputs_dict<'py>(py: Python<'py>, o: &Outputs) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in Outputs::names().zip(o.to_array()) {
        d.set_item(name, v)?;
    }
    Ok(d)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("OUTPUTS", PyTuple::new(py, Outputs::names().collect::<Vec<_>>())?)?;
    m.add("INPUTS", PyTuple::new(py, Inputs::names().collect::<Vec<_>>())?)?;
    m.add("PARAMETERS", PyTuple::new(py, Params::names().collect::<Vec<_>>())?)?;
    m.add("INITIAL", PyTuple::new(py, InitialConditions::names().collect::<Vec<_>>())?)?;
    m.add("SOLVER", PyTuple::new(py, SolverSettings::FIELDS.iter().map(|f| f.name).collect::<Vec<_>>())?)?;
    m.add("SCENARIOS", PyTuple::new(py, spherebot_plant::scenario::BUILTIN)?)?;
    m.add("STATE_VERSION", spherebot_plant::SNAPSHOT_VERSION)?;
    m.add_class::<plant::Plant>()?;
    m.add_function(wrap_pyfunction!(plant::simulate, m)?)?;
    m.add_class::<fleet::Fleet>()?;
    m.add_class::<client::Client>()?;
    m.add_class::<client::FleetClient>()?;
    m.add_function(wrap_pyfunction!(simd_path, m)?)?;
    m.add_function(wrap_pyfunction!(_bench_plant_steps, m)?)?;
    m.add_function(wrap_pyfunction!(_bench_fleet_steps, m)?)?;
    Ok(())
}

/// The instruction set the lane fleet uses in this process: "avx2" or "portable" (SPHEREBOT_SIMD=off forces the latter).
#[pyfunction]
fn simd_path() -> &'static str {
    match spherebot_plant::chartfree::lanes::simd_path() {
        spherebot_plant::chartfree::lanes::SimdPath::Avx2 => "avx2",
        spherebot_plant::chartfree::lanes::SimdPath::Portable => "portable",
    }
}

/// The benchmarks' Rust baseline (tests/python/bench_python.py): seconds for
/// `n` steps of `dt` of paper-fig3 on `integrator`, stepped in Rust.
#[pyfunction]
fn _bench_plant_steps(py: Python<'_>, n: u64, dt: f64, integrator: &str) -> PyResult<f64> {
    let mut sc = load_scenario(Some("paper-fig3"))?;
    sc.solver.integrator = Integrator::from_name(integrator).ok_or_else(|| param_err("rk4 or dopri5"))?;
    let mut p = sc.plant().map_err(|e| param_err(e.to_string()))?;
    let u = Inputs::new(1.0, 0.0);
    Ok(py.detach(|| {
        let t0 = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(p.step(dt, u)).ok();
        }
        t0.elapsed().as_secs_f64()
    }))
}

/// The benchmarks' Rust baseline: seconds for `steps` steps of a fleet of
/// `robots` paper-fig3 robots (the fleet `Fleet` steps), torques 1 N·m.
#[pyfunction]
fn _bench_fleet_steps(
    py: Python<'_>,
    robots: usize,
    steps: u64,
    dt: f64,
    integrator: &str,
    threads: usize,
) -> PyResult<f64> {
    let mut sc = load_scenario(Some("paper-fig3"))?;
    sc.solver.integrator = Integrator::from_name(integrator).ok_or_else(|| param_err("rk4 or dopri5"))?;
    let p = sc.plant().map_err(|e| param_err(e.to_string()))?;
    let pool = spherebot_plant::pool(threads).map_err(|e| param_err(e.to_string()))?;
    let u = vec![Inputs::new(1.0, 0.0); robots];
    let mut fleet = spherebot_plant::AutoFleet::new(vec![p; robots]).on(Some(pool));
    Ok(py.detach(|| {
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            std::hint::black_box(fleet.step(dt, &u)).ok();
        }
        t0.elapsed().as_secs_f64()
    }))
}
