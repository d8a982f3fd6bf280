//! `spherebot cosim`: the project's own FMI 2.0 co-simulation master. It
//! opens the FMU with `spherebot-master` (unpacking it to a temporary
//! directory), runs a scenario with the FMI 2.0 calling sequence (input
//! switch times are hit by shortening the step to them) and writes the same
//! CSV and plot as `spherebot simulate`.

use std::path::PathBuf;

use clap::Args;
use spherebot_master::fmi2::{Instance, StatusKind};
use spherebot_master::{BaseType, Fmu, Status};
use spherebot_plant::{InitialConditions, Inputs, Outputs, Params, Scenario, Stepper, N_OUTPUTS};

use crate::output;
use crate::simulate::{Progress, ScenarioArgs};
use crate::CliError;

/// Options of `spherebot cosim`.
#[derive(Args)]
pub struct CosimArgs {
    /// The FMU to run (built by `cargo xtask fmu`): an .fmu archive or an unpacked directory.
    #[arg(long, default_value = "target/fmu/SphericalRobot.fmu")]
    pub fmu: PathBuf,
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
    /// `fmi2DoStep` returned `fmi2Discard`.
    #[error("fmi2DoStep from t = {t} s was discarded (last successful time {last} s, terminated = {terminated})")]
    Discarded {
        /// The communication point of the step.
        t: f64,
        /// `fmi2LastSuccessfulTime`.
        last: f64,
        /// `fmi2Terminated`.
        terminated: bool,
        /// The discarded call, with the FMU's messages.
        #[source]
        source: spherebot_master::Error,
    },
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

fn run_fmu(
    fmu: &Fmu,
    sc: &Scenario,
    step: f64,
    rows: &mut Vec<(f64, Outputs)>,
    progress: &mut Progress,
) -> Result<u64, CosimError> {
    let name = if sc.name.contains('\0') { "spherebot" } else { sc.name.as_str() };
    let m = fmu.instantiate_co_simulation(name)?;
    m.setup_experiment(None, 0.0, Some(sc.duration))?;
    // Parameters, initial conditions and solver settings of the scenario.
    let mut names = Vec::new();
    let mut values = Vec::new();
    for f in Params::FIELDS {
        names.push(f.name);
        values.push((f.get)(&sc.params));
    }
    for f in InitialConditions::FIELDS {
        names.push(f.name);
        values.push((f.get)(&sc.initial));
    }
    names.extend(["rtol", "atol", "max_step"]);
    values.extend([sc.solver.rtol, sc.solver.atol, sc.solver.max_step]);
    m.set_real_by_name(&names, &values)?;
    m.set_integer_by_name(&["integrator"], &[sc.solver.integrator.code()])?;
    m.enter_initialization_mode()?;
    let in_vr: [u32; 2] = [m.vr("tau_drive", BaseType::Real)?, m.vr("tau_steer", BaseType::Real)?];
    let i0 = sc.inputs.at(0.0);
    m.set_real(&in_vr, &[i0.tau_drive, i0.tau_steer])?;
    m.exit_initialization_mode()?;
    // Every public output: the FMU's outputs plus the inputs in force.
    let out_vr = m.vrs(&Outputs::names().collect::<Vec<_>>(), BaseType::Real)?;
    let mut plan = sc.clone();
    plan.output_interval = step;
    let mut stepper = FmuStepper { m: &m, in_vr, out_vr, t: 0.0, warnings: 0 };
    plan.drive(&mut stepper, |t, o| rows.push((t, *o)), |t| progress.set(t)).map_err(|e| e.error)?;
    let warnings = stepper.warnings;
    m.terminate()?;
    Ok(warnings)
}

/// The FMU instance as a scenario stepper (communication points at the
/// scenario's event times).
struct FmuStepper<'a> {
    m: &'a Instance,
    in_vr: [u32; 2],
    out_vr: Vec<u32>,
    t: f64,
    warnings: u64,
}

impl Stepper for FmuStepper<'_> {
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
    let result = run_fmu(&fmu, &sc, step, &mut rows, &mut progress);
    progress.finish();
    out.write(&format!("spherebot cosim: {}", sc.name), &rows)?;
    a.record.write(&sc, &rows)?;
    let warnings = result.map_err(|source| CliError::Cosim { path: a.fmu.clone(), note: out.saved_note(), source })?;
    if !out.quiet {
        eprintln!(
            "{}: {} s co-simulated through {} in {:.3} s, {} rows, communication step {step} s{}",
            sc.name,
            rows.last().map(|r| r.0).unwrap_or(0.0),
            a.fmu.display(),
            wall.elapsed().as_secs_f64(),
            rows.len(),
            if warnings > 0 { format!(", {warnings} steps with a contact warning") } else { String::new() }
        );
    }
    out.report();
    Ok(())
}
