//! The control law: speed through the drive torque, heading through lean
//! commanded with the steer torque, and the waypoint sequencer.

use crate::estimator::{Estimate, Estimator, EstimatorGains, InitialPose};
use crate::math::wrap;
use crate::sensors::Sensors;
use spherebot_plant::Inputs;

/// Settings of the controller (defaults are the tested ones).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    /// Arrival radius around each waypoint, m.
    pub radius: f64,
    /// Largest |tau_drive|, N·m.
    pub max_drive: f64,
    /// Largest |tau_steer|, N·m.
    pub max_steer: f64,
    /// Cruise speed, m/s.
    pub cruise_speed: f64,
    /// Speed while the waypoint is beside or behind, m/s.
    pub turn_speed: f64,
    /// Speed loop: commanded swing per m/s of speed error, rad·s/m.
    pub k_speed: f64,
    /// Largest commanded |swing|, rad.
    pub max_swing: f64,
    /// Swing servo: drive torque per rad of swing error, N·m.
    pub k_swing: f64,
    /// Swing servo: drive torque per rad/s of swing rate, N·m·s.
    pub kd_swing: f64,
    /// Heading loop: commanded turn rate per rad of heading error, 1/s.
    pub k_heading: f64,
    /// Smallest turn radius the controller plans with, m: a waypoint that
    /// would need a tighter arc is first left behind on a straight line.
    pub min_turn_radius: f64,
    /// Largest commanded turn rate, rad/s.
    pub max_turn_rate: f64,
    /// Turn radius × tan(lean) at steady turning, m (measured: the lean sets the curvature).
    pub k_lean_ff: f64,
    /// Lean per rad/s of turn-rate error.
    pub k_lean_rate: f64,
    /// Largest commanded |lean|, rad.
    pub max_lean: f64,
    /// Lean loop: steer torque per rad of lean error, N·m.
    pub k_lean: f64,
    /// Lean loop: steer torque per rad/s of lean rate, N·m·s.
    pub kd_lean: f64,
    /// Sign of the lean that turns left at forward speed (found by experiment).
    pub lean_sign: f64,
    /// Tilt servo: steer torque per rad of tilt error, N·m.
    pub k_tilt: f64,
    /// Tilt servo: steer torque per rad/s of tilt rate, N·m·s.
    pub kd_tilt: f64,
    /// Largest commanded |tilt|, rad.
    pub max_tilt: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            radius: 0.2,
            max_drive: 3.0,
            max_steer: 3.0,
            cruise_speed: 0.8,
            turn_speed: 0.4,
            k_speed: 1.5,
            max_swing: 0.4,
            k_swing: 10.0,
            kd_swing: 2.0,
            k_heading: 1.5,
            max_turn_rate: 1.0,
            min_turn_radius: 1.2,
            k_lean_ff: 0.5,
            k_lean_rate: 0.2,
            max_lean: 0.6,
            k_lean: 2.0,
            kd_lean: 1.0,
            lean_sign: -1.0,
            k_tilt: 15.0,
            kd_tilt: 3.0,
            max_tilt: 0.9,
        }
    }
}

/// A waypoint sequence could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaypointError {
    /// Not `x,y` pairs separated by spaces.
    #[error("waypoint `{0}` is not `x,y` (two numbers separated by a comma)")]
    Syntax(String),
    /// Not finite.
    #[error("waypoint `{0}` has a coordinate that is not finite")]
    NonFinite(String),
    /// None given.
    #[error("no waypoints given: write them as \"x1,y1 x2,y2 ...\"")]
    Empty,
}

/// Parse `"x1,y1 x2,y2 …"`.
pub fn parse_waypoints(s: &str) -> Result<Vec<[f64; 2]>, WaypointError> {
    let mut out = Vec::new();
    for tok in s.split_whitespace() {
        let mut it = tok.split(',');
        let (Some(a), Some(b), None) = (it.next(), it.next(), it.next()) else {
            return Err(WaypointError::Syntax(tok.to_string()));
        };
        let (Ok(x), Ok(y)) = (a.trim().parse::<f64>(), b.trim().parse::<f64>()) else {
            return Err(WaypointError::Syntax(tok.to_string()));
        };
        if !(x.is_finite() && y.is_finite()) {
            return Err(WaypointError::NonFinite(tok.to_string()));
        }
        out.push([x, y]);
    }
    if out.is_empty() {
        return Err(WaypointError::Empty);
    }
    Ok(out)
}

/// The waypoint controller: estimator, sequencer and control law.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControlConfig,
    est: Estimator,
    waypoints: Vec<[f64; 2]>,
    next: usize,
    arrivals: Vec<f64>,
    last_t: Option<f64>,
}

impl Controller {
    /// A controller for `waypoints`, starting at rest at `pose`.
    pub fn new(cfg: ControlConfig, pose: InitialPose, gains: EstimatorGains, waypoints: Vec<[f64; 2]>) -> Self {
        Controller { cfg, est: Estimator::new(pose, gains), waypoints, next: 0, arrivals: Vec::new(), last_t: None }
    }

    /// The estimate the last torques were computed from.
    pub fn estimate(&self) -> &Estimate {
        self.est.estimate()
    }

    /// Index of the waypoint being steered to (= number reached).
    pub fn next_index(&self) -> usize {
        self.next
    }

    /// Times at which each waypoint was reached (by the estimate), s.
    pub fn arrivals(&self) -> &[f64] {
        &self.arrivals
    }

    /// Replace the waypoints (the sequencer starts again at the first).
    pub fn set_waypoints(&mut self, waypoints: Vec<[f64; 2]>) {
        self.waypoints = waypoints;
        self.next = 0;
    }

    /// Track a speed `v_ref` (m/s) and a turn rate `r_ref` (rad/s) directly,
    /// bypassing the sequencer (to measure the controller's limits).
    pub fn track(&mut self, s: &Sensors, v_ref: f64, r_ref: f64) -> Inputs {
        self.est.update(s);
        let e = *self.est.estimate();
        self.last_t = Some(s.t);
        self.law(&e, v_ref, r_ref, 0.0)
    }

    /// True once every waypoint has been reached.
    pub fn done(&self) -> bool {
        self.next >= self.waypoints.len()
    }

    /// The torques for this sensor sample, within the limits.
    pub fn update(&mut self, s: &Sensors) -> Inputs {
        let c = self.cfg;
        self.est.update(s);
        let e = *self.est.estimate();
        let dt = self.last_t.map(|t| (s.t - t).max(0.0)).unwrap_or(0.0);
        self.last_t = Some(s.t);
        // Sequencer: arrive within the radius (a margin for the estimate's error).
        while let Some(w) = self.waypoints.get(self.next) {
            if (w[0] - e.x).hypot(w[1] - e.y) < c.radius {
                self.arrivals.push(s.t);
                self.next += 1;
            } else {
                break;
            }
        }
        let Some(w) = self.waypoints.get(self.next).copied() else {
            // Done: brake to rest, upright.
            return self.law(&e, 0.0, 0.0, dt);
        };
        let (dx, dy) = (w[0] - e.x, w[1] - e.y);
        let bearing_err = wrap(dy.atan2(dx) - e.heading);
        let ahead = bearing_err.cos().max(0.0);
        let v_ref = c.turn_speed + (c.cruise_speed - c.turn_speed) * ahead * ahead;
        // The arc through the waypoint tangent to the heading has radius d / (2 sin|e|).
        let dist = dx.hypot(dy);
        let reachable = dist >= 2.0 * c.min_turn_radius * bearing_err.sin().abs() || bearing_err.cos() < -0.9;
        let r_ref = if reachable { (c.k_heading * bearing_err).clamp(-c.max_turn_rate, c.max_turn_rate) } else { 0.0 };
        self.law(&e, v_ref, r_ref, dt)
    }

    fn law(&mut self, e: &Estimate, v_ref: f64, r_ref: f64, dt: f64) -> Inputs {
        let c = self.cfg;
        let ev = v_ref - e.speed;
        let _ = dt;
        // Speed: the pendulum pitched forward (swing < 0) accelerates; servo the swing.
        let swing_ref = (-c.k_speed * ev).clamp(-c.max_swing, c.max_swing);
        let tau_d = (c.k_swing * (e.swing - swing_ref) + c.kd_swing * e.swing_rate).clamp(-c.max_drive, c.max_drive);
        let lean_ref = (c.lean_sign
            * ((c.k_lean_ff * r_ref / e.speed.abs().max(0.2)).atan() + c.k_lean_rate * (r_ref - e.heading_rate)))
            .clamp(-c.max_lean, c.max_lean);
        // The lean the pendulum's weight holds at rest is −tilt; lead it by the lean error.
        let tilt_ref =
            (-lean_ref - c.k_lean * (lean_ref - e.lean) + c.kd_lean * e.lean_rate).clamp(-c.max_tilt, c.max_tilt);
        let tau_s = (c.k_tilt * (tilt_ref - e.tilt) - c.kd_tilt * e.tilt_rate).clamp(-c.max_steer, c.max_steer);
        Inputs::new(tau_d, tau_s)
    }
}
