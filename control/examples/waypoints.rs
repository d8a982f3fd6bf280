//! Run the controller in-process through a waypoint set and print the report.
//!
//! `cargo build --release --workspace --examples && target/release/examples/waypoints "3,0 3,3 0,3 0,0" [timeout]`

use spherebot_control::{parse_waypoints, run_waypoints, RunConfig};
use spherebot_plant::PlantStepper;
use spherebot_plant::{InitialConditions, Params, Plant, SolverSettings};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let wps = parse_waypoints(args.get(1).map(String::as_str).unwrap_or("3,0 3,3 0,3 0,0"))?;
    let timeout: f64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(90.0);
    // RK4=1: fixed-step RK4 at 1 ms instead of the default dopri5.
    let solver = if std::env::var("RK4").is_ok() { SolverSettings::rk4(1e-3) } else { SolverSettings::default() };
    let plant = Plant::new(Params::default(), InitialConditions::default(), solver)?;
    let mut sp = PlantStepper::new(plant);
    let cfg = RunConfig { timeout, ..Default::default() };
    let rep = run_waypoints(&mut sp, &wps, &cfg, |_, _| {})?;
    println!("completed {} arrivals {:?}", rep.completed, rep.arrivals);
    println!("controller arrivals {:?}", rep.controller_arrivals);
    println!(
        "max|tau_drive| {:.3} max|tau_steer| {:.3} min fz {:.2} max friction ratio {:.3} max|lean| {:.3}",
        rep.max_tau_drive, rep.max_tau_steer, rep.min_fz, rep.max_friction_ratio, rep.max_lean
    );
    println!("contact violation {:?}", rep.contact_violation);
    if let Ok(p) = std::env::var("TRACE") {
        let step: usize = p.parse().unwrap_or(100);
        for (t, o) in rep.rows.iter().step_by(step) {
            println!(
                "t {t:6.2} x {:6.2} y {:6.2} hd {:6.2} lean {:6.3} tilt {:6.3} v {:5.2} hr {:6.2} td {:5.2} ts {:5.2}",
                o.x,
                o.y,
                o.heading,
                o.lean,
                o.tilt,
                o.vx.hypot(o.vy),
                o.heading_rate,
                o.tau_drive,
                o.tau_steer
            );
        }
    }
    Ok(())
}
