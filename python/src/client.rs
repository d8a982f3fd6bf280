//! `Client` and `FleetClient`: the bus's Rust clients (the same lockstep
//! rules, re-sends and errors as every other controller of the project).
//!
//! The transports are not `Send` (iceoryx2 ports, for one), so each Python
//! client owns a thread that owns the Rust client; a call hands it a job and
//! waits for the answer with the GIL released, looking for Ctrl-C every
//! 100 ms. An interrupted call's exchange finishes on that thread; the next
//! call waits for it.

use std::sync::mpsc;
use std::time::Duration;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use spherebot_bus::client::ConnectOptions;
use spherebot_bus::msg::RobotStateMsg;
use spherebot_bus::{ClientError, Status, Transport, ZenohMode, ZenohOptions};
use spherebot_plant::{Inputs, Outputs, N_OUTPUTS};

use crate::{inputs, outputs_dict, param_err, raise, scenario_with, step_error_status};

type Job<C> = Box<dyn FnOnce(&mut C) + Send>;

/// A thread that owns a `C` and runs jobs on it in order.
struct Worker<C> {
    jobs: Option<mpsc::Sender<Job<C>>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl<C: 'static> Worker<C> {
    /// Start the thread and make the `C` there with `make` (its error returned here).
    fn start(
        py: Python<'_>,
        name: &str,
        make: impl FnOnce() -> Result<C, ClientError> + Send + 'static,
    ) -> PyResult<Self> {
        let (tx, rx) = mpsc::channel::<Job<C>>();
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), ClientError>>();
        let thread = std::thread::Builder::new()
            .name(format!("spherebot-{name}"))
            .spawn(move || {
                let mut c = match make() {
                    Ok(c) => {
                        let _ = ready_tx.send(Ok(()));
                        c
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                while let Ok(job) = rx.recv() {
                    job(&mut c);
                }
            })
            .map_err(|e| raise("BusError", (format!("cannot start the client's thread: {e}"), "transport")))?;
        let w = Worker { jobs: Some(tx), thread: Some(thread) };
        match wait(py, ready_rx)? {
            Ok(()) => Ok(w),
            Err(e) => Err(bus_error(&e)),
        }
    }

    /// Run `f` on the client and wait (GIL released, Ctrl-C looked at) for its answer.
    fn run<R: Send + 'static>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut C) -> Result<R, ClientError> + Send + 'static,
    ) -> PyResult<R> {
        let (tx, rx) = mpsc::channel();
        let job: Job<C> = Box::new(move |c| {
            let _ = tx.send(f(c));
        });
        self.jobs
            .as_ref()
            .and_then(|j| j.send(job).ok())
            .ok_or_else(|| raise("BusError", ("the client is closed".to_string(), "transport")))?;
        wait(py, rx)?.map_err(|e| bus_error(&e))
    }
}

impl<C> Drop for Worker<C> {
    fn drop(&mut self) {
        self.jobs.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The answer on `rx`, waited for without the GIL, 100 ms at a time, with
/// Python's signal handlers run in between (Ctrl-C raises KeyboardInterrupt).
fn wait<R: Send>(py: Python<'_>, mut rx: mpsc::Receiver<R>) -> PyResult<R> {
    loop {
        // The receiver goes to the detached closure and back (a `&Receiver` is not `Send`).
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(100)), rx));
        rx = back;
        match got {
            Ok(r) => return Ok(r),
            Err(mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(raise("BusError", ("the client's thread ended".to_string(), "transport")))
            }
        }
    }
}

/// The Python exception for a bus client error: a plant's step status is a
/// `StepError`, a refused reset a `ParameterError`, the rest `BusError`s.
fn bus_error(e: &ClientError) -> PyErr {
    let kind = match e {
        ClientError::Plant { code, value, status, .. } | ClientError::Fleet { code, value, status, .. } => {
            if *status == Some(Status::BadReset) {
                return param_err(e.to_string());
            }
            return step_error_status(*code, &e.to_string(), *value);
        }
        ClientError::Timeout { .. } => "timeout",
        ClientError::PlantGone(_) => "plant_gone",
        ClientError::PlantRestarted { .. } => "plant_restarted",
        ClientError::Busy { .. } => "busy",
        ClientError::NoRun => "no_run",
        ClientError::Transport(_) => "transport",
    };
    let mut msg = e.to_string();
    let mut src = std::error::Error::source(e);
    while let Some(s) = src {
        msg.push_str(": ");
        msg.push_str(&s.to_string());
        src = s.source();
    }
    raise("BusError", (msg, kind))
}

/// The transport named `transport` ("iceoryx2" or "zenoh").
fn transport_of(
    transport: &str,
    endpoint: &str,
    zenoh_mode: &str,
    prefix: Option<String>,
    zenoh_config: Option<String>,
) -> PyResult<Transport> {
    match transport {
        "iceoryx2" => Ok(Transport::Iceoryx2 { prefix, spin: false }),
        "zenoh" => {
            let mode = match zenoh_mode {
                "peer" => ZenohMode::Peer,
                "client" => ZenohMode::Client,
                m => return Err(param_err(format!("unknown zenoh_mode `{m}`: use peer or client"))),
            };
            Ok(Transport::Zenoh(ZenohOptions {
                endpoint: endpoint.to_string(),
                mode,
                config_file: zenoh_config.map(Into::into),
            }))
        }
        t => Err(param_err(format!("unknown transport `{t}`: use iceoryx2 or zenoh"))),
    }
}

fn options(transport: Transport, robot: &str, timeout: f64) -> PyResult<ConnectOptions> {
    if !(timeout.is_finite() && timeout > 0.0) {
        return Err(param_err(format!("`timeout` = {timeout} is invalid: it must be finite and > 0 (seconds)")));
    }
    Ok(ConnectOptions { timeout: Duration::from_secs_f64(timeout), ..ConnectOptions::new(transport, robot) })
}

/// A reply's time and outputs as a dict (``t`` and every output), with its status.
fn reply_dict<'py>(py: Python<'py>, time: f64, o: &Outputs, status: u16) -> PyResult<Bound<'py, PyDict>> {
    let d = outputs_dict(py, o)?;
    d.set_item("t", time)?;
    d.set_item("status", status)?;
    Ok(d)
}

/// A controller of one served robot (``spherebot serve``), in lockstep.
///
/// ``Client("zenoh", robot="r1", endpoint="tcp/127.0.0.1:7447", zenoh_mode="peer")``
/// or ``Client("iceoryx2", robot="r1")``. Connecting waits (at most
/// ``timeout`` s) for the plant on Zenoh.
#[pyclass(module = "spherebot")]
pub struct Client {
    worker: Worker<spherebot_bus::Client>,
    held: Inputs,
}

#[pymethods]
impl Client {
    #[new]
    #[allow(clippy::too_many_arguments)] // one per Python keyword
    #[pyo3(signature = (transport, robot = "spherebot", endpoint = "tcp/127.0.0.1:7447", zenoh_mode = "peer", timeout = 30.0, prefix = None, zenoh_config = None))]
    fn new(
        py: Python<'_>,
        transport: &str,
        robot: &str,
        endpoint: &str,
        zenoh_mode: &str,
        timeout: f64,
        prefix: Option<String>,
        zenoh_config: Option<String>,
    ) -> PyResult<Self> {
        let opts = options(transport_of(transport, endpoint, zenoh_mode, prefix, zenoh_config)?, robot, timeout)?;
        let worker = Worker::start(py, robot, move || spherebot_bus::Client::connect(&opts))?;
        Ok(Client { worker, held: Inputs::new(0.0, 0.0) })
    }

    /// Start a fresh run of ``scenario`` with the keyword overrides (names as
    /// for ``Plant``); the scenario's first torques are held from t = 0.
    /// Returns the outputs at t = 0.
    #[pyo3(signature = (scenario = "paper-fig3", **overrides))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        scenario: Option<&str>,
        overrides: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sc = scenario_with(scenario, overrides, false)?;
        let u = sc.inputs.at(0.0);
        let r = self.worker.run(py, move |c| c.reset_with_inputs(&sc.params, &sc.initial, &sc.solver, u))?;
        self.held = u;
        reply_dict(py, r.time, &r.outputs(), r.status)
    }

    /// One step of ``dt`` s with the torques held (a torque not given keeps
    /// the value last sent); returns ``t``, ``status`` (0, or 1 for a
    /// contact warning) and every output.
    #[pyo3(signature = (dt, tau_drive = None, tau_steer = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        dt: f64,
        tau_drive: Option<f64>,
        tau_steer: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let u = inputs(tau_drive.unwrap_or(self.held.tau_drive), tau_steer.unwrap_or(self.held.tau_steer))?;
        let r = self.worker.run(py, move |c| c.step(dt, u))?;
        self.held = u;
        reply_dict(py, r.time, &r.outputs(), r.status)
    }

    /// Set the held torques without stepping.
    fn set_inputs<'py>(&mut self, py: Python<'py>, tau_drive: f64, tau_steer: f64) -> PyResult<Bound<'py, PyDict>> {
        let u = inputs(tau_drive, tau_steer)?;
        let r = self.worker.run(py, move |c| c.set_inputs(u))?;
        self.held = u;
        reply_dict(py, r.time, &r.outputs(), r.status)
    }

    /// The state now (changes nothing).
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.worker.run(py, |c| c.get())?;
        reply_dict(py, r.time, &r.outputs(), r.status)
    }
}

/// A controller of a served fleet (``spherebot serve --fleet``): one message
/// per step for every robot (the batched protocol).
#[pyclass(module = "spherebot")]
pub struct FleetClient {
    worker: Worker<spherebot_bus::FleetClient>,
    robots: usize,
}

/// The entries' statuses, times and outputs as arrays.
type Replies = (Vec<u16>, Vec<f64>, Vec<f64>);

fn replies(states: &[RobotStateMsg]) -> Replies {
    let mut out = Vec::with_capacity(states.len() * N_OUTPUTS);
    for s in states {
        out.extend_from_slice(&s.outputs);
    }
    (states.iter().map(|s| s.status).collect(), states.iter().map(|s| s.time).collect(), out)
}

fn replies_dict<'py>(py: Python<'py>, r: Replies) -> PyResult<Bound<'py, PyDict>> {
    let n = r.0.len();
    let d = PyDict::new(py);
    d.set_item("status", r.0.into_pyarray(py))?;
    d.set_item("t", r.1.into_pyarray(py))?;
    let o: Bound<'py, PyArray2<f64>> =
        Array2::from_shape_vec((n, N_OUTPUTS), r.2).expect("n × N_OUTPUTS values").into_pyarray(py);
    d.set_item("outputs", o)?;
    Ok(d)
}

#[pymethods]
impl FleetClient {
    #[new]
    #[allow(clippy::too_many_arguments)] // one per Python keyword
    #[pyo3(signature = (transport, fleet = "fleet", endpoint = "tcp/127.0.0.1:7447", zenoh_mode = "peer", timeout = 30.0, prefix = None, zenoh_config = None))]
    fn new(
        py: Python<'_>,
        transport: &str,
        fleet: &str,
        endpoint: &str,
        zenoh_mode: &str,
        timeout: f64,
        prefix: Option<String>,
        zenoh_config: Option<String>,
    ) -> PyResult<Self> {
        let opts = options(transport_of(transport, endpoint, zenoh_mode, prefix, zenoh_config)?, fleet, timeout)?;
        let worker = Worker::start(py, fleet, move || spherebot_bus::FleetClient::connect(&opts))?;
        Ok(FleetClient { worker, robots: 0 })
    }

    /// Start a fresh run of ``n`` robots, all of ``scenario`` with the
    /// overrides. Returns ``status`` (n,), ``t`` (n,) and ``outputs`` (n, 38).
    #[pyo3(signature = (n, scenario = "paper-fig3", **overrides))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        n: usize,
        scenario: Option<&str>,
        overrides: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sc = scenario_with(scenario, overrides, false)?;
        let u = vec![sc.inputs.at(0.0); n];
        let r = self.worker.run(py, move |c| c.reset(n, &sc.params, &sc.initial, &sc.solver, &u).map(replies))?;
        self.robots = n;
        replies_dict(py, r)
    }

    /// Restart robots ``first`` … ``first + count − 1`` of the run from
    /// ``scenario`` with the overrides (the others go on). Returns every
    /// robot's ``status``, ``t`` and ``outputs``.
    #[pyo3(signature = (first, count = 1, scenario = "paper-fig3", **overrides))]
    fn reset_robots<'py>(
        &self,
        py: Python<'py>,
        first: usize,
        count: usize,
        scenario: Option<&str>,
        overrides: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sc = scenario_with(scenario, overrides, false)?;
        let u = vec![sc.inputs.at(0.0); count];
        let r = self
            .worker
            .run(py, move |c| c.reset_robots(first, &sc.params, &sc.initial, &sc.solver, &u).map(replies))?;
        replies_dict(py, r)
    }

    /// One step of ``dt`` s for every robot, robot ``i`` with
    /// ``torques[i] = (tau_drive, tau_steer)`` (float64, shape (n, 2)).
    fn step<'py>(&self, py: Python<'py>, dt: f64, torques: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let mut u = Vec::new();
        crate::fleet::torques_of(torques, self.robots, &mut u)?;
        let r = self.worker.run(py, move |c| c.step(dt, &u).map(replies))?;
        replies_dict(py, r)
    }

    /// Every robot's state now.
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.worker.run(py, |c| c.get().map(replies))?;
        replies_dict(py, r)
    }

    /// Robots in the current run.
    #[getter]
    fn robots(&self) -> usize {
        self.robots
    }
}
