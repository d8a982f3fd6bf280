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
use spherebot_master::fmi3::Instance3;
use spherebot_master::me::{MeDriver, MeError, MeInstance, MeStats};
pub use spherebot_master::stepper::StepperError as CosimError;
use spherebot_master::stepper::{input_vrs, CoSimulation, ModelExchange, Reals};
use spherebot_master::{BaseType, FmiVersion, Fmu, Interface3};
use spherebot_plant::chartfree::Dopri5;
use spherebot_plant::{InitialConditions, Integrator, Outputs, Params, Scenario};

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
            let mut s = CoSimulation::new(&m, 0.0)?;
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
            let mut s = CoSimulation::new(&m, 0.0)?;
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
            let stats = run_me(&m, md, sc, &plan, &mut row, &mut prog)?;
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
            let stats = run_me(&m, md, sc, &plan, &mut row, &mut prog)?;
            m.terminate()?;
            Ok(RunInfo { warnings: 0, me: Some(stats) })
        }
    }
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
    let mut s = ModelExchange::new(driver)?;
    plan.drive(&mut s, row, prog).map_err(|e| e.error)?;
    Ok(s.driver().stats())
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
