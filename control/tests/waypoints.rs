//! The three waypoint sets of the control tests, in-process, default parameters,
//! default solver (dopri5), starting at rest at the origin, heading 0, lean0 = 0.

use spherebot_control::{run_waypoints, ClosedLoopReport, RunConfig};
use spherebot_plant::PlantStepper;
use spherebot_plant::{InitialConditions, Params, Plant, SolverSettings};

fn run(wps: &[[f64; 2]], timeout: f64) -> ClosedLoopReport {
    let plant = Plant::new(Params::default(), InitialConditions::default(), SolverSettings::default()).unwrap();
    let mut sp = PlantStepper::new(plant);
    let cfg = RunConfig { timeout, ..Default::default() };
    let rep = run_waypoints(&mut sp, wps, &cfg, |_, _| {}).unwrap();
    eprintln!(
        "arrivals {:?}; max|tau_drive| {:.3}, max|tau_steer| {:.3}, min fz {:.2} N, max friction ratio {:.4}, max|lean| {:.3}",
        rep.arrivals, rep.max_tau_drive, rep.max_tau_steer, rep.min_fz, rep.max_friction_ratio, rep.max_lean
    );
    rep
}

fn check(wps: &[[f64; 2]], timeout: f64) {
    let cfg = RunConfig::default();
    let rep = run(wps, timeout);
    assert!(rep.completed, "not every waypoint reached within {timeout} s: arrivals {:?}", rep.arrivals);
    assert_eq!(rep.arrivals.len(), wps.len());
    // In order and within the radius: check the recorded true positions independently.
    let mut k = 0;
    for (t, o) in &rep.rows {
        if k < wps.len() && (o.x - wps[k][0]).hypot(o.y - wps[k][1]) <= cfg.control.radius {
            assert!((t - rep.arrivals[k]).abs() < 1e-9, "arrival {k} at {t}, reported {}", rep.arrivals[k]);
            k += 1;
        }
        assert!(o.tau_drive.abs() <= cfg.control.max_drive + 1e-12, "tau_drive {} at t = {t}", o.tau_drive);
        assert!(o.tau_steer.abs() <= cfg.control.max_steer + 1e-12, "tau_steer {} at t = {t}", o.tau_steer);
        assert!(o.contact_fz > 0.0, "lift-off at t = {t}");
        assert!(o.contact_fx.hypot(o.contact_fy) <= o.contact_fz, "slip at t = {t}");
    }
    assert_eq!(k, wps.len());
    assert!(rep.rows.last().unwrap().0 <= timeout);
    // Every internal step of the plant checked too.
    assert!(rep.contact_violation.is_none(), "{:?}", rep.contact_violation);
}

#[test]
fn square_within_90_s() {
    check(&[[3.0, 0.0], [3.0, 3.0], [0.0, 3.0], [0.0, 0.0]], 90.0);
}

#[test]
fn figure_eight_within_180_s() {
    check(
        &[[2.0, 2.0], [4.0, 0.0], [2.0, -2.0], [0.0, 0.0], [-2.0, 2.0], [-4.0, 0.0], [-2.0, -2.0], [0.0, 0.0]],
        180.0,
    );
}

#[test]
fn waypoint_behind_the_start_within_60_s() {
    check(&[[-3.0, 0.0]], 60.0);
}

#[test]
fn bad_settings_are_refused_with_the_field_named() {
    let plant = Plant::new(Params::default(), InitialConditions::default(), SolverSettings::default()).unwrap();
    let mut sp = PlantStepper::new(plant);
    let cfg = RunConfig { fix_rate: 0.0, ..Default::default() };
    let e = run_waypoints(&mut sp, &[[1.0, 0.0]], &cfg, |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("fix_rate"), "{e}");
}
