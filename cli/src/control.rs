//! `spherebot control`: the reference waypoint controller. The loop
//! ([`spherebot_control::run_waypoints`]) is written once over the plant-access
//! trait [`spherebot_plant::Stepper`]; its plant is the library in-process (the default), an
//! FMU through the project's master (`--fmu`, FMI 2.0 Co-Simulation) or a
//! served plant through the bus client (`--transport iceoryx2|zenoh`, as
//! `spherebot drive` connects).

use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, ValueEnum};
use spherebot_bus::{BusStepper, Client, ConnectOptions};
use spherebot_control::{parse_waypoints, run_waypoints, ClosedLoopReport, ControlConfig, RunConfig, RunError};
use spherebot_master::fmi2::Instance;
use spherebot_master::stepper::CoSimulation;
use spherebot_master::Fmu;
use spherebot_plant::{InitialConditions, Params, Plant, PlantStepper, SolverSettings};

use crate::output;
use crate::serve::{ReachArgs, TransportName};
use crate::CliError;

/// The buses `control` can reach a served plant on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ControlTransport {
    /// iceoryx2 shared memory (same host).
    Iceoryx2,
    /// Zenoh (TCP).
    Zenoh,
}

/// Options of `spherebot control`.
#[derive(Args)]
pub struct ControlArgs {
    /// Waypoints to reach in order, "x1,y1 x2,y2 ..." (m).
    #[arg(long, allow_hyphen_values = true)]
    pub waypoints: String,
    /// Arrival radius around each waypoint, m.
    #[arg(long, default_value_t = 0.2)]
    pub radius: f64,
    /// Largest |tau_drive|, N·m.
    #[arg(long, default_value_t = 3.0)]
    pub max_drive: f64,
    /// Largest |tau_steer|, N·m.
    #[arg(long, default_value_t = 3.0)]
    pub max_steer: f64,
    /// Position fixes per second, Hz.
    #[arg(long, default_value_t = 10.0)]
    pub fix_rate: f64,
    /// Control period (torques held in between), s.
    #[arg(long, default_value_t = 0.01)]
    pub period: f64,
    /// Give up after this simulated time, s.
    #[arg(long, default_value_t = 180.0)]
    pub timeout: f64,
    /// Control an FMU (FMI 2.0 Co-Simulation, e.g. target/fmu/SphericalRobot.fmu) through the project's master.
    #[arg(long, conflicts_with = "transport")]
    pub fmu: Option<PathBuf>,
    /// Control a served plant (`spherebot serve`) on this bus.
    #[arg(long, value_enum, requires = "robot")]
    pub transport: Option<ControlTransport>,
    /// --transport: the robot's name.
    #[arg(long)]
    pub robot: Option<String>,
    #[command(flatten)]
    pub reach: ReachArgs,
    /// --transport: longest wait for the plant (and for one reply), wall-clock s.
    #[arg(long, default_value_t = 30.0)]
    pub wait: f64,
    #[command(flatten)]
    pub output: output::RunOutput,
}

/// Run `spherebot control`.
pub fn run(mut a: ControlArgs) -> crate::CliResult {
    let wps = parse_waypoints(&a.waypoints)?;
    a.output.waypoints = wps.iter().map(|w| (w[0], w[1])).collect();
    let cfg = RunConfig {
        control: ControlConfig {
            radius: a.radius,
            max_drive: a.max_drive,
            max_steer: a.max_steer,
            ..Default::default()
        },
        fix_rate: a.fix_rate,
        period: a.period,
        timeout: a.timeout,
        ..Default::default()
    };
    // The robot: default parameters, at rest at the origin, heading 0.
    let (params, initial, solver) = (Params::default(), InitialConditions::default(), SolverSettings::default());
    let (rep, via) = if let Some(path) = &a.fmu {
        let fmu = Fmu::open(path).map_err(|source| CliError::OpenFmu { path: path.clone(), source })?;
        let what = format!("the FMU {}", path.display());
        let m = instantiate(&fmu, &params, &initial, &solver)
            .map_err(|e| CliError::caused(format!("setting up {what} failed"), e))?;
        let mut plant =
            CoSimulation::new(&m, 0.0).map_err(|e| CliError::caused(format!("setting up {what} failed"), e))?;
        let rep = run_waypoints(&mut plant, &wps, &cfg, |_, _| {}).map_err(|e| failed(&what, e))?;
        let _ = m.terminate();
        (rep, what)
    } else if let Some(tr) = a.transport {
        let robot = a.robot.clone().ok_or("--transport needs --robot")?;
        if !(a.wait.is_finite() && a.wait > 0.0) {
            return Err(format!("--wait must be finite and > 0, got {}", a.wait).into());
        }
        let transport = a.reach.transport(match tr {
            ControlTransport::Iceoryx2 => TransportName::Iceoryx2,
            ControlTransport::Zenoh => TransportName::Zenoh,
        });
        let what = format!("robot {robot} over {tr:?}");
        let mut opts = ConnectOptions::new(transport, &robot);
        opts.timeout = Duration::from_secs_f64(a.wait);
        let mut client = Client::connect(&opts)?;
        client.reset(&params, &initial, &solver)?;
        let mut plant = BusStepper::new(&mut client);
        let rep = run_waypoints(&mut plant, &wps, &cfg, |_, _| {}).map_err(|e| failed(&what, e))?;
        (rep, what)
    } else {
        let mut plant = PlantStepper::new(Plant::new(params, initial, solver)?);
        (run_waypoints(&mut plant, &wps, &cfg, |_, _| {})?, "the library (in-process)".to_string())
    };
    let out = &a.output;
    let title = format!("spherebot control through {via}");
    if let Some(p) = &out.out {
        output::write_csv(p, &rep.rows)?;
    }
    if let Some(p) = &out.plot {
        output::plot_with_waypoints(p, &title, &rep.rows, &wps)?;
    }
    if let Some(p) = &out.view {
        crate::view::write_run(p, &title, &rep.rows, &out.waypoints)?;
    }
    if !out.quiet {
        summary(&rep, &wps);
    }
    out.report();
    if !rep.completed {
        return Err(format!(
            "only {} of {} waypoints reached within --timeout {} s{}",
            rep.arrivals.len(),
            wps.len(),
            a.timeout,
            out.saved_note()
        )
        .into());
    }
    Ok(())
}

fn failed<E: std::error::Error + Send + Sync + 'static>(what: &str, e: RunError<E>) -> CliError {
    CliError::caused(format!("the waypoint run through {what} failed"), e)
}

fn summary(rep: &ClosedLoopReport, wps: &[[f64; 2]]) {
    for (k, w) in wps.iter().enumerate() {
        match rep.arrivals.get(k) {
            Some(t) => eprintln!("waypoint {} ({}, {}) reached at t = {t:.2} s", k + 1, w[0], w[1]),
            None => eprintln!("waypoint {} ({}, {}) not reached", k + 1, w[0], w[1]),
        }
    }
    eprintln!(
        "max |tau_drive| {:.3} N·m, max |tau_steer| {:.3} N·m, min contact_fz {:.2} N, max friction ratio {:.4}",
        rep.max_tau_drive, rep.max_tau_steer, rep.min_fz, rep.max_friction_ratio
    );
    if let Some(v) = &rep.contact_violation {
        eprintln!("warning: {v}");
    }
}

/// An FMU instance set up for the run: the parameters, initial conditions
/// and solver settings given, zero torques, initialised.
fn instantiate(
    fmu: &Fmu,
    params: &Params,
    initial: &InitialConditions,
    solver: &SolverSettings,
) -> Result<Instance, spherebot_master::Error> {
    let m = fmu.instantiate_co_simulation("spherebot-control")?;
    // No stop time: the loop ends the run (its last step may pass --timeout by a rounding).
    m.setup_experiment(None, 0.0, None)?;
    let mut names = Vec::new();
    let mut values = Vec::new();
    for f in Params::FIELDS {
        names.push(f.name);
        values.push((f.get)(params));
    }
    for f in InitialConditions::FIELDS {
        names.push(f.name);
        values.push((f.get)(initial));
    }
    names.extend(["rtol", "atol", "max_step"]);
    values.extend([solver.rtol, solver.atol, solver.max_step]);
    m.set_real_by_name(&names, &values)?;
    m.set_integer_by_name(&["integrator"], &[solver.integrator.code()])?;
    m.enter_initialization_mode()?;
    m.set_real_by_name(&["tau_drive", "tau_steer"], &[0.0, 0.0])?;
    m.exit_initialization_mode()?;
    Ok(m)
}
