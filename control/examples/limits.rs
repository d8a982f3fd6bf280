//! The controller's limits, measured in-process with the default settings:
//!
//! 1. tightest turn: track speed V with the largest turn-rate command (the
//!    lean then sits at its limit); after 30 s the steady radius is
//!    speed / |heading rate|, averaged over the last 10 s;
//! 2. heading step: roll straight along +x at cruise for 15 s, then steer to
//!    a far waypoint at +90°; the settling time is the time after the step
//!    until the heading stays within 0.05 rad of the new bearing.
//!
//! `cargo build --release --workspace --examples && target/release/examples/limits`

use spherebot_control::{ControlConfig, Controller, EstimatorGains, FixClock, InitialPose, Reading, Sensors};
use spherebot_plant::{InitialConditions, Params, Plant, SolverSettings};

/// What the controller reads (the plant's IMU and encoder outputs, a fix when due).
fn sense(p: &Plant, fixes: &mut FixClock) -> Sensors {
    let r = Reading::from_outputs(&p.outputs());
    Sensors { t: p.time(), imu: r.sensors, fix: fixes.poll(p.time(), r.position.x, r.position.y) }
}

fn main() {
    let dt = 0.01;
    println!("tightest turn (max lean {} rad):", ControlConfig::default().max_lean);
    for v in [0.3, 0.5, 0.8, 1.0] {
        let mut p = Plant::new(Params::default(), InitialConditions::default(), SolverSettings::default()).unwrap();
        let mut c =
            Controller::new(ControlConfig::default(), InitialPose::default(), EstimatorGains::default(), vec![]);
        let mut fixes = FixClock::new(10.0);
        let (mut sum_r, mut n, mut max_ratio, mut min_fz) = (0.0, 0, 0.0f64, f64::INFINITY);
        for k in 0..4000 {
            let s = sense(&p, &mut fixes);
            let inp = c.track(&s, v, 10.0);
            p.set_inputs(inp).unwrap();
            let o = p.outputs();
            max_ratio = max_ratio.max(o.contact_fx.hypot(o.contact_fy) / o.contact_fz);
            min_fz = min_fz.min(o.contact_fz);
            if k >= 3000 {
                sum_r += o.vx.hypot(o.vy) / o.heading_rate.abs();
                n += 1;
            }
            p.step(dt, inp).unwrap();
        }
        let o = p.outputs();
        println!(
            "  speed {v:.1} m/s: radius {:.3} m (lean {:.3} rad, speed {:.3} m/s), min fz {min_fz:.1} N, max friction ratio {max_ratio:.3}",
            sum_r / n as f64,
            o.lean,
            o.vx.hypot(o.vy)
        );
    }
    let mut p = Plant::new(Params::default(), InitialConditions::default(), SolverSettings::default()).unwrap();
    let cfg = ControlConfig::default();
    let mut c = Controller::new(cfg, InitialPose::default(), EstimatorGains::default(), vec![[1e4, 0.0]]);
    let mut fixes = FixClock::new(10.0);
    let t_step = 15.0;
    let mut target = 0.0;
    let mut last_out = 0.0;
    for k in 0..6000 {
        let t = k as f64 * dt;
        if (t - t_step).abs() < dt / 2.0 {
            let o = p.outputs();
            c.set_waypoints(vec![[o.x, o.y + 1e4]]);
            target = std::f64::consts::FRAC_PI_2;
        }
        let s = sense(&p, &mut fixes);
        let inp = c.update(&s);
        let o = p.outputs();
        if std::env::var("TRACE").is_ok() && k % 100 == 0 {
            println!("t {t:.1} heading {:.3} lean {:.3} x {:.2} y {:.2}", o.heading, o.lean, o.x, o.y);
        }
        if t >= t_step && (o.heading - target).abs() > 0.05 {
            last_out = t;
        }
        p.step(dt, inp).unwrap();
    }
    println!(
        "heading step of 90° at cruise {} m/s: settles within 0.05 rad {:.2} s after the step",
        cfg.cruise_speed,
        last_out + dt - t_step
    );
}
