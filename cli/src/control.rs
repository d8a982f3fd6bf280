//! `spherebot control`: the reference waypoint controller, closed around the
//! in-process plant. The loop runs over [`spherebot_control::SensedStepper`],
//! so an FMU or a bus client that implements it can be driven the same way.

use clap::Args;
use spherebot_control::{parse_waypoints, run_waypoints, ControlConfig, InProcess, RunConfig};
use spherebot_plant::{InitialConditions, Params, Plant, SolverSettings};

use crate::output;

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
    /// Give up after this simulated time, s.
    #[arg(long, default_value_t = 180.0)]
    pub timeout: f64,
    #[command(flatten)]
    pub output: output::RunOutput,
}

/// Run `spherebot control`.
pub fn run(a: ControlArgs) -> crate::CliResult {
    let wps = parse_waypoints(&a.waypoints)?;
    let plant = Plant::new(Params::default(), InitialConditions::default(), SolverSettings::default())?;
    let mut stepper = InProcess::new(plant);
    let cfg = RunConfig {
        control: ControlConfig {
            radius: a.radius,
            max_drive: a.max_drive,
            max_steer: a.max_steer,
            ..Default::default()
        },
        fix_rate: a.fix_rate,
        timeout: a.timeout,
        ..Default::default()
    };
    let rep = run_waypoints(&mut stepper, &wps, &cfg, |_, _| {})?;
    let out = &a.output;
    if let Some(p) = &out.out {
        output::write_csv(p, &rep.rows)?;
    }
    if let Some(p) = &out.plot {
        output::plot_with_waypoints(p, "spherebot control", &rep.rows, &wps)?;
    }
    if !out.quiet {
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
        if let Some(v) = rep.contact_violation {
            eprintln!("warning: {v}");
        }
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
