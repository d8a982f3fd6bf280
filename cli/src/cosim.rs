//! `spherebot cosim`: the project's own FMI master. It opens the FMU with
//! `spherebot-master` (unpacking it to a temporary directory), detects FMI
//! 2.0 or 3.0 from the model description's `fmiVersion`, and runs a scenario
//! through the chosen interface:
//!
//! - `--interface cs` (default): Co-Simulation, `DoStep` from communication
//!   point to communication point (input switch times are hit by shortening
//!   the step to them);
//! - `--interface me`: Model Exchange, the FMU's states integrated by the
//!   plant's adaptive Dormand–Prince 5(4) with the scenario's tolerances
//!   (`spherebot_master::me`); inputs change in Event Mode.
//!
//! It writes the same CSV and plot as `spherebot simulate`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use spherebot_master::fmi2::{Instance, StatusKind};
use spherebot_master::fmi3::Instance3;
use spherebot_master::me::{MeDriver, MeError, MeInstance, MeStats};
use spherebot_master::{BaseType, FmiVersion, Fmu, Interface3, Status};
use spherebot_plant::chartfree::Dopri5;
use spherebot_plant::{InitialConditions, Inputs, Integrator, Outputs, Params, Scenario, Stepper, N_OUTPUTS};

use crate::output;
use crate::simulate::{Progress, ScenarioArgs};
use crate::CliError;

/// The FMI interface `spherebot cosim` drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum InterfaceArg {
    /// Co-Simulation: the FMU integrates itself (`DoStep`).
    Cs,
    /// Model Exchange: the master integrates the FMU's states (dopri5).
    Me,
}

/// Options of `spherebot cosim`.
#[derive(Args)]
pub struct CosimArgs {
    /// The FMU to run (built by `cargo xtask fmu`): an .fmu archive or an unpacked directory,
    /// FMI 2.0 or FMI 3.0 (detected from its model description).
    #[arg(long, default_value = "target/fmu/SphericalRobot.fmu")]
    pub fmu: PathBuf,
    /// The interface to drive: `cs` (Co-Simulation) or `me` (Model Exchange, integrated by the
    /// master with the scenario's dopri5 tolerances).
    #[arg(long, value_enum, default_value_t = InterfaceArg::Cs)]
    pub interface: InterfaceArg,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Communication step size, s (default: the scenario's output interval). A row is written at every
    /// communication point; input switch times are additional communication points.
    #[arg(long)]
    pub step: Option<f64>,
    #[command(flatten)]
    pub output: output::RunOutput,
    #[command(flatten)]
    pub record: crate::simulate::RecordArgs,
}

/// Why a co-simulation failed.
#[derive(Debug, thiserror::Error)]
pub enum CosimError {
    /// The master or the FMU refused a call.
    #[error(transparent)]
    Master(#[from] spherebot_master::Error),
    /// `fmi2DoStep` or `fmi3DoStep` returned Discard.
    #[error("DoStep from t = {t} s was discarded (last successful time {last} s, terminated = {terminated})")]
    Discarded {
        /// The communication point of the step.
        t: f64,
        /// `fmi2LastSuccessfulTime` / `lastSuccessfulTime`.
        last: f64,
        /// `fmi2Terminated` / `terminateSimulation`.
        terminated: bool,
        /// The discarded call, with the FMU's messages.
        #[source]
        source: spherebot_master::Error,
    },
    /// `fmi3DoStep` asked to terminate or returned early.
    #[error("fmi3DoStep from t = {t} s ended the run: terminateSimulation = {terminate}, earlyReturn = {early} (at {last} s)")]
    Stopped {
        /// The communication point of the step.
        t: f64,
        /// `terminateSimulation`.
        terminate: bool,
        /// `earlyReturn`.
        early: bool,
        /// `lastSuccessfulTime`.
        last: f64,
    },
    /// The Model Exchange integration failed.
    #[error(transparent)]
    ModelExchange(#[from] MeError),
}

struct Logger;

impl log::Log for Logger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            eprintln!("fmu {} [{}]: {}", r.target(), r.level(), r.args());
        }
    }
    fn flush(&self) {}
}

static LOGGER: Logger = Logger;

/// What a run reports besides its rows.
#[derive(Debug, Default)]
struct RunInfo {
    /// Steps with a contact warning (Co-Simulation).
    warnings: u64,
    /// The integrator's counters (Model Exchange).
    me: Option<MeStats>,
}

/// Float64/Real access by name, for FMI 2 and FMI 3 alike.
trait Reals {
    fn real_vr(&self, name: &str) -> Result<u32, spherebot_master::Error>;
    fn set_reals(&self, vr: &[u32], v: &[f64]) -> Result<Status, spherebot_master::Error>;
    fn get_reals(&self, vr: &[u32], v: &mut [f64]) -> Result<Status, spherebot_master::Error>;
}

impl Reals for Instance {
    fn real_vr(&self, name: &str) -> Result<u32, spherebot_master::Error> {
        self.vr(name, BaseType::Real)
    }
    fn set_reals(&self, vr: &[u32], v: &[f64]) -> Result<Status, spherebot_master::Error> {
        self.set_real(vr, v)
    }
    fn get_reals(&self, vr: &[u32], v: &mut [f64]) -> Result<Status, spherebot_master::Error> {
        self.get_real(vr, v)
    }
}

impl Reals for Instance3 {
    fn real_vr(&self, name: &str) -> Result<u32, spherebot_master::Error> {
        self.vr(name, BaseType::Float64)
    }
    fn set_reals(&self, vr: &[u32], v: &[f64]) -> Result<Status, spherebot_master::Error> {
        self.set_float64(vr, v)
    }
    fn get_reals(&self, vr: &[u32], v: &mut [f64]) -> Result<Status, spherebot_master::Error> {
        self.get_float64(vr, v)
    }
}

/// Set the scenario's parameters and initial conditions (and, for Co-Simulation, the FMU's
/// solver settings) before initialization. In Model Exchange the master integrates, so the
/// FMU's own solver settings are not set.
fn set_start_values(m: &impl Reals, sc: &Scenario, co_simulation: bool) -> Result<(), spherebot_master::Error> {
    let mut vr = Vec::new();
    let mut values = Vec::new();
    for f in Params::FIELDS {
        vr.push(m.real_vr(f.name)?);
        values.push((f.get)(&sc.params));
    }
    for f in InitialConditions::FIELDS {
        vr.push(m.real_vr(f.name)?);
        values.push((f.get)(&sc.initial));
    }
    if co_simulation {
        for (name, v) in [("rtol", sc.solver.rtol), ("atol", sc.solver.atol), ("max_step", sc.solver.max_step)] {
            vr.push(m.real_vr(name)?);
            values.push(v);
        }
    }
    m.set_reals(&vr, &values)?;
    Ok(())
}

/// The integrator's settings for Model Exchange: the scenario's dopri5 tolerances and limits
/// (dopri5 also if the scenario names rk4: the master's integrator is adaptive).
fn me_settings(sc: &Scenario) -> Dopri5 {
    let solver = spherebot_plant::SolverSettings { integrator: Integrator::Dopri5, ..sc.solver };
    Dopri5 {
        rtol: sc.solver.rtol,
        atol: sc.solver.atol,
        h_max: solver.step_limit(),
        h_min: sc.solver.min_step,
        ..Dopri5::default()
    }
}

fn instance_name(sc: &Scenario) -> &str {
    if sc.name.contains('\0') {
        "spherebot"
    } else {
        sc.name.as_str()
    }
}

fn run_fmu(
    fmu: &Fmu,
    interface: InterfaceArg,
    sc: &Scenario,
    step: f64,
    rows: &mut Vec<(f64, Outputs)>,
    progress: &mut Progress,
) -> Result<RunInfo, CosimError> {
    let name = instance_name(sc);
    let mut plan = sc.clone();
    plan.output_interval = step;
    let i0 = sc.inputs.at(0.0);
    let mut row = |t: f64, o: &Outputs| rows.push((t, *o));
    let mut prog = |t: f64| progress.set(t);
    let md = fmu.description();
    match (fmu.version(), interface) {
        (FmiVersion::V2, InterfaceArg::Cs) => {
            let m = fmu.instantiate_co_simulation(name)?;
            m.setup_experiment(None, 0.0, Some(sc.duration))?;
            set_start_values(&m, sc, true)?;
            m.set_integer_by_name(&["integrator"], &[sc.solver.integrator.code()])?;
            m.enter_initialization_mode()?;
            let in_vr = input_vrs(&m)?;
            m.set_real(&in_vr, &[i0.tau_drive, i0.tau_steer])?;
            m.exit_initialization_mode()?;
            let out_vr = output_vrs(&m)?;
            let mut s = Cs2 { m: &m, in_vr, out_vr, t: 0.0, warnings: 0 };
            plan.drive(&mut s, &mut row, &mut prog).map_err(|e| e.error)?;
            let warnings = s.warnings;
            m.terminate()?;
            Ok(RunInfo { warnings, me: None })
        }
        (FmiVersion::V3, InterfaceArg::Cs) => {
            let m = fmu.instantiate3(&fmu.config3(name, Interface3::CoSimulation))?;
            set_start_values(&m, sc, true)?;
            set_integrator3(&m, sc)?;
            m.enter_initialization_mode(None, 0.0, Some(sc.duration))?;
            let in_vr = input_vrs(&m)?;
            m.set_float64(&in_vr, &[i0.tau_drive, i0.tau_steer])?;
            m.exit_initialization_mode()?;
            let out_vr = output_vrs(&m)?;
            let mut s = Cs3 { m: &m, in_vr, out_vr, t: 0.0, warnings: 0 };
            plan.drive(&mut s, &mut row, &mut prog).map_err(|e| e.error)?;
            let warnings = s.warnings;
            m.terminate()?;
            Ok(RunInfo { warnings, me: None })
        }
        (FmiVersion::V2, InterfaceArg::Me) => {
            let m = fmu.instantiate_model_exchange(name)?;
            m.setup_experiment(None, 0.0, Some(sc.duration))?;
            set_start_values(&m, sc, false)?;
            m.enter_initialization_mode()?;
            let in_vr = input_vrs(&m)?;
            m.set_real(&in_vr, &[i0.tau_drive, i0.tau_steer])?;
            m.exit_initialization_mode()?;
            let stats = run_me(&m, md, sc, &plan, in_vr, &mut row, &mut prog)?;
            m.terminate()?;
            Ok(RunInfo { warnings: 0, me: Some(stats) })
        }
        (FmiVersion::V3, InterfaceArg::Me) => {
            let m = fmu.instantiate3(&fmu.config3(name, Interface3::ModelExchange))?;
            set_start_values(&m, sc, false)?;
            m.enter_initialization_mode(None, 0.0, Some(sc.duration))?;
            let in_vr = input_vrs(&m)?;
            m.set_float64(&in_vr, &[i0.tau_drive, i0.tau_steer])?;
            m.exit_initialization_mode()?;
            let declared = md.continuous_states.len();
            let actual = m.number_of_continuous_states()?;
            if actual != declared {
                return Err(MeError::StateCount { declared, actual }.into());
            }
            let stats = run_me(&m, md, sc, &plan, in_vr, &mut row, &mut prog)?;
            m.terminate()?;
            Ok(RunInfo { warnings: 0, me: Some(stats) })
        }
    }
}

fn input_vrs(m: &impl Reals) -> Result<[u32; 2], spherebot_master::Error> {
    Ok([m.real_vr("tau_drive")?, m.real_vr("tau_steer")?])
}

/// Every public output: the FMU's outputs plus the inputs in force.
fn output_vrs(m: &impl Reals) -> Result<Vec<u32>, spherebot_master::Error> {
    Outputs::names().map(|n| m.real_vr(n)).collect()
}

/// The FMI 3 integrator setting, whatever integer type the model description gives it.
fn set_integrator3(m: &Instance3, sc: &Scenario) -> Result<(), spherebot_master::Error> {
    let code = sc.solver.integrator.code();
    let v = m.description().and_then(|d| d.variable("integrator")).map(|v| (v.vr, v.base_type));
    match v {
        Some((vr, BaseType::Int("Int32"))) => m.set_int32(&[vr], &[code]).map(drop),
        Some((vr, BaseType::Int("Int64") | BaseType::Enumeration)) => m.set_int64(&[vr], &[code as i64]).map(drop),
        Some((_, actual)) => Err(spherebot_master::Error::WrongType {
            name: "integrator".into(),
            actual,
            expected: BaseType::Int("Int32"),
        }),
        None => Err(spherebot_master::Error::UnknownVariable("integrator".into())),
    }
}

/// The Model Exchange run after `ExitInitializationMode`: the driver, and the scenario driven
/// through it. Returns the integrator's counters.
fn run_me<M: MeInstance + Reals>(
    m: &M,
    md: &spherebot_master::ModelDescription,
    sc: &Scenario,
    plan: &Scenario,
    in_vr: [u32; 2],
    row: &mut impl FnMut(f64, &Outputs),
    prog: &mut impl FnMut(f64),
) -> Result<MeStats, CosimError> {
    let me = md.model_exchange.as_ref().ok_or(spherebot_master::Error::NoInterface("Model Exchange"))?;
    let driver = MeDriver::start(
        m,
        md.continuous_states.len(),
        md.number_of_event_indicators,
        me.needs_completed_integrator_step,
        me_settings(sc),
        0.0,
    )?;
    let out_vr = output_vrs(m)?;
    let mut s = Me { d: driver, in_vr, out_vr };
    plan.drive(&mut s, row, prog).map_err(|e| e.error)?;
    Ok(s.d.stats())
}

/// An FMI 2 Co-Simulation instance as a scenario stepper (communication points at the
/// scenario's event times).
struct Cs2<'a> {
    m: &'a Instance,
    in_vr: [u32; 2],
    out_vr: Vec<u32>,
    t: f64,
    warnings: u64,
}

impl Stepper for Cs2<'_> {
    type Error = CosimError;

    fn set_inputs(&mut self, i: Inputs) -> Result<(), CosimError> {
        self.m.set_real(&self.in_vr, &[i.tau_drive, i.tau_steer])?;
        Ok(())
    }

    /// The inputs are already in force: `drive` sets them at t = 0 and at every switch.
    fn step(&mut self, dt: f64, _inputs: Inputs) -> Result<(), CosimError> {
        let (m, t) = (self.m, self.t);
        match m.do_step(t, dt, true) {
            Ok(Status::Warning) => self.warnings += 1,
            Ok(_) => {}
            Err(source) if source.status() == Some(Status::Discard) => {
                let last = m.real_status(StatusKind::LastSuccessfulTime)?;
                let terminated = m.boolean_status(StatusKind::Terminated)?;
                let _ = m.terminate();
                return Err(CosimError::Discarded { t, last, terminated, source });
            }
            Err(e) => return Err(e.into()),
        }
        self.t = t + dt;
        Ok(())
    }

    fn outputs(&mut self) -> Result<Outputs, CosimError> {
        let mut v = [0.0; N_OUTPUTS];
        self.m.get_real(&self.out_vr, &mut v)?;
        Ok(Outputs::from_array(&v))
    }
}

/// An FMI 3 Co-Simulation instance as a scenario stepper.
struct Cs3<'a> {
    m: &'a Instance3,
    in_vr: [u32; 2],
    out_vr: Vec<u32>,
    t: f64,
    warnings: u64,
}

impl Stepper for Cs3<'_> {
    type Error = CosimError;

    fn set_inputs(&mut self, i: Inputs) -> Result<(), CosimError> {
        self.m.set_float64(&self.in_vr, &[i.tau_drive, i.tau_steer])?;
        Ok(())
    }

    fn step(&mut self, dt: f64, _inputs: Inputs) -> Result<(), CosimError> {
        let (m, t) = (self.m, self.t);
        let before = m.messages().len();
        match m.do_step(t, dt, true) {
            Ok(r) if r.terminate_simulation || r.early_return => {
                return Err(CosimError::Stopped {
                    t,
                    terminate: r.terminate_simulation,
                    early: r.early_return,
                    last: r.last_successful_time,
                })
            }
            Ok(_) => {
                if m.messages().len() > before {
                    self.warnings += 1;
                }
            }
            Err(source) if source.status() == Some(Status::Discard) => {
                let _ = m.terminate();
                return Err(CosimError::Discarded { t, last: f64::NAN, terminated: false, source });
            }
            Err(e) => return Err(e.into()),
        }
        self.t = t + dt;
        Ok(())
    }

    fn outputs(&mut self) -> Result<Outputs, CosimError> {
        let mut v = [0.0; N_OUTPUTS];
        self.m.get_float64(&self.out_vr, &mut v)?;
        Ok(Outputs::from_array(&v))
    }
}

/// A Model Exchange instance, integrated by the master, as a scenario stepper.
struct Me<'a, M: MeInstance> {
    d: MeDriver<'a, M>,
    in_vr: [u32; 2],
    out_vr: Vec<u32>,
}

impl<M: MeInstance + Reals> Stepper for Me<'_, M> {
    type Error = CosimError;

    /// An input switch is a discontinuity: the inputs change in Event Mode.
    fn set_inputs(&mut self, i: Inputs) -> Result<(), CosimError> {
        let vr = self.in_vr;
        self.d.in_event_mode(|m| m.set_reals(&vr, &[i.tau_drive, i.tau_steer]).map(drop))?;
        Ok(())
    }

    fn step(&mut self, dt: f64, _inputs: Inputs) -> Result<(), CosimError> {
        let t_end = self.d.time() + dt;
        self.d.advance_to(t_end)?;
        Ok(())
    }

    fn outputs(&mut self) -> Result<Outputs, CosimError> {
        let mut v = [0.0; N_OUTPUTS];
        self.d.instance().get_reals(&self.out_vr, &mut v)?;
        Ok(Outputs::from_array(&v))
    }
}

/// Run `spherebot cosim`.
pub fn run(a: CosimArgs) -> crate::CliResult {
    let _ = log::set_logger(&LOGGER).map(|()| log::set_max_level(log::LevelFilter::Warn));
    let sc = a.scenario.load()?;
    let step = a.step.unwrap_or(sc.output_interval);
    if !(step.is_finite() && step > 0.0) {
        return Err(format!("--step {step} must be finite and > 0").into());
    }
    let fmu = Fmu::open(&a.fmu).map_err(|source| CliError::OpenFmu { path: a.fmu.clone(), source })?;
    let mut rows = Vec::new();
    let out = &a.output;
    let mut progress = Progress::new(sc.duration, out.quiet);
    let wall = std::time::Instant::now();
    let result = run_fmu(&fmu, a.interface, &sc, step, &mut rows, &mut progress);
    let elapsed = wall.elapsed().as_secs_f64();
    progress.finish();
    out.write(&format!("spherebot cosim: {}", sc.name), &rows)?;
    a.record.write(&sc, &rows)?;
    let info = result.map_err(|source| CliError::Cosim { path: a.fmu.clone(), note: out.saved_note(), source })?;
    if !out.quiet {
        let version = match fmu.version() {
            FmiVersion::V2 => "FMI 2.0",
            FmiVersion::V3 => "FMI 3.0",
        };
        let how = match info.me {
            None => format!("{version} Co-Simulation, communication step {step} s"),
            Some(s) => format!(
                "{version} Model Exchange, dopri5 rtol {:e} atol {:e}: {} derivative calls, {} accepted and {} rejected steps, {} event iterations ({} with new states)",
                sc.solver.rtol, sc.solver.atol, s.derivative_calls, s.accepted_steps, s.rejected_steps, s.events, s.state_resets
            ),
        };
        eprintln!(
            "{}: {} s co-simulated through {} in {elapsed:.3} s, {} rows, {how}{}",
            sc.name,
            rows.last().map(|r| r.0).unwrap_or(0.0),
            a.fmu.display(),
            rows.len(),
            if info.warnings > 0 { format!(", {} steps with a contact warning", info.warnings) } else { String::new() }
        );
    }
    out.report();
    Ok(())
}
