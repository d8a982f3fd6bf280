//! The closed loop, written once: any plant the controller can reach
//! through the project's one plant-access trait, [`Stepper`] (the library,
//! [`spherebot_plant::PlantStepper`]; an FMU through the project's master;
//! a served plant through the bus client), driven by the [`Controller`] at a
//! fixed control period.

use spherebot_plant::state::check_contact;
use spherebot_plant::{Inputs, Outputs, Stepper};

use crate::controller::{ControlConfig, Controller};
use crate::estimator::{EstimatorGains, InitialPose};
use crate::sensors::{Fix, FixClock, ImuEncoder, Sensors};

/// One reading of the plant at one instant: what the robot's sensors show,
/// where a localisation system would put it, and (apart) every output for the
/// record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// The gimbal IMU, the drive encoder and the steer encoder.
    pub sensors: ImuEncoder,
    /// The true position of the centre C; the loop samples it at the fix rate.
    pub position: Fix,
    /// Every public output, for the record only: the run judges arrivals,
    /// torques and contact on it; the controller never sees it.
    pub outputs: Outputs,
}

impl Reading {
    /// A reading from the plant's public outputs (`imu_*`, `drive_*`,
    /// `tilt`, `tilt_rate`, `x`, `y`): what a master or a bus client gets.
    pub fn from_outputs(o: &Outputs) -> Reading {
        Reading { sensors: ImuEncoder::from_outputs(o), position: Fix { x: o.x, y: o.y }, outputs: *o }
    }
}

/// Settings of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunConfig {
    /// Controller settings.
    pub control: ControlConfig,
    /// Estimator settings.
    pub estimator: EstimatorGains,
    /// The pose the robot starts from, at rest (known to the estimator).
    pub pose: InitialPose,
    /// Control period (torques held in between), s.
    pub period: f64,
    /// Position fixes per second, Hz.
    pub fix_rate: f64,
    /// Give up after this simulated time, s.
    pub timeout: f64,
    /// Friction coefficient for the contact check.
    pub friction_coefficient: f64,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            control: ControlConfig::default(),
            estimator: EstimatorGains::default(),
            pose: InitialPose::default(),
            period: 0.01,
            fix_rate: 10.0,
            timeout: 120.0,
            friction_coefficient: 1.0,
        }
    }
}

/// What a closed-loop run did.
#[derive(Debug, Clone, Default)]
pub struct ClosedLoopReport {
    /// Every control instant: time and the plant's outputs.
    pub rows: Vec<(f64, Outputs)>,
    /// Time at which the true position first came within the radius of each
    /// waypoint, in order (each counted only after the previous was reached).
    pub arrivals: Vec<f64>,
    /// Times at which the controller's estimate declared each waypoint reached.
    pub controller_arrivals: Vec<f64>,
    /// Largest |tau_drive| applied, N·m.
    pub max_tau_drive: f64,
    /// Largest |tau_steer| applied, N·m.
    pub max_tau_steer: f64,
    /// Smallest contact_fz at the control instants, N.
    pub min_fz: f64,
    /// Largest √(fx²+fy²)/fz at the control instants.
    pub max_friction_ratio: f64,
    /// Largest |lean|, rad.
    pub max_lean: f64,
    /// The first contact violation seen (at a control instant, or reported
    /// by the plant inside a step), described.
    pub contact_violation: Option<String>,
    /// True when every waypoint was reached before the timeout.
    pub completed: bool,
}

/// A closed-loop run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError<E: std::error::Error + 'static> {
    /// The plant failed.
    #[error("the plant failed at t = {time} s")]
    Plant {
        /// Time of the last good state, s.
        time: f64,
        /// The plant's error.
        #[source]
        source: E,
    },
    /// A setting out of range.
    #[error("`{field}` = {value} is invalid: it must be {bound}")]
    Invalid {
        /// Option name.
        field: &'static str,
        /// Value.
        value: f64,
        /// The bound.
        bound: &'static str,
    },
}

/// Drive `plant` through `waypoints` until all are reached (by the true
/// position, within the radius) or the timeout. `row` sees every control instant.
pub fn run_waypoints<S: Stepper>(
    plant: &mut S,
    waypoints: &[[f64; 2]],
    cfg: &RunConfig,
    mut row: impl FnMut(f64, &Outputs),
) -> Result<ClosedLoopReport, RunError<S::Error>>
where
    S::Error: std::error::Error + 'static,
{
    let checks: [(&'static str, f64, bool, &'static str); 6] = [
        ("period", cfg.period, cfg.period > 0.0 && cfg.period.is_finite(), "finite and > 0"),
        ("fix_rate", cfg.fix_rate, cfg.fix_rate > 0.0 && cfg.fix_rate.is_finite(), "finite and > 0"),
        ("timeout", cfg.timeout, cfg.timeout > 0.0 && cfg.timeout.is_finite(), "finite and > 0"),
        ("radius", cfg.control.radius, cfg.control.radius > 0.0 && cfg.control.radius.is_finite(), "finite and > 0"),
        (
            "max_drive",
            cfg.control.max_drive,
            cfg.control.max_drive >= 0.0 && cfg.control.max_drive.is_finite(),
            "finite and >= 0",
        ),
        (
            "max_steer",
            cfg.control.max_steer,
            cfg.control.max_steer >= 0.0 && cfg.control.max_steer.is_finite(),
            "finite and >= 0",
        ),
    ];
    for (field, value, ok, bound) in checks {
        if !ok {
            return Err(RunError::Invalid { field, value, bound });
        }
    }
    let mut ctl = Controller::new(cfg.control, cfg.pose, cfg.estimator, waypoints.to_vec());
    let mut fixes = FixClock::new(cfg.fix_rate);
    let mut rep = ClosedLoopReport { min_fz: f64::INFINITY, ..Default::default() };
    let n_steps = (cfg.timeout / cfg.period).ceil() as u64;
    let fail = |time: f64| move |source| RunError::Plant { time, source };
    let mut t = 0.0;
    let mut applied = Inputs::new(0.0, 0.0);
    plant.set_inputs(applied).map_err(fail(t))?;
    for k in 0..=n_steps {
        let now = Reading::from_outputs(&plant.outputs().map_err(fail(t))?);
        // True arrival (for the report; the controller sees only its estimate).
        while let Some(w) = waypoints.get(rep.arrivals.len()) {
            if (w[0] - now.position.x).hypot(w[1] - now.position.y) <= cfg.control.radius {
                rep.arrivals.push(t);
            } else {
                break;
            }
        }
        // What the controller reads: the sensors, and a fix when one is due.
        let fix = fixes.poll(t, now.position.x, now.position.y);
        let inputs = ctl.update(&Sensors { t, imu: now.sensors, fix });
        // The record with the new inputs in force (the contact force depends on them).
        plant.set_inputs(inputs).map_err(fail(t))?;
        applied = inputs;
        let out = plant.outputs().map_err(fail(t))?;
        record(&mut rep, t, &out, cfg.friction_coefficient);
        row(t, &out);
        rep.rows.push((t, out));
        if rep.arrivals.len() == waypoints.len() {
            rep.completed = true;
            break;
        }
        if k == n_steps {
            break;
        }
        plant.step(cfg.period, applied).map_err(fail(t))?;
        if let Some(v) = plant.contact_warning() {
            rep.contact_violation.get_or_insert(format!("inside the step from t = {t} s: {v}"));
        }
        t = (k + 1) as f64 * cfg.period;
    }
    rep.controller_arrivals = ctl.arrivals().to_vec();
    Ok(rep)
}

fn record(rep: &mut ClosedLoopReport, t: f64, o: &Outputs, mu: f64) {
    rep.max_tau_drive = rep.max_tau_drive.max(o.tau_drive.abs());
    rep.max_tau_steer = rep.max_tau_steer.max(o.tau_steer.abs());
    rep.min_fz = rep.min_fz.min(o.contact_fz);
    rep.max_friction_ratio = rep.max_friction_ratio.max(o.contact_fx.hypot(o.contact_fy) / o.contact_fz);
    rep.max_lean = rep.max_lean.max(o.lean.abs());
    if let Some(v) = check_contact(t, [o.contact_fx, o.contact_fy, o.contact_fz], mu) {
        rep.contact_violation.get_or_insert(v.to_string());
    }
}
