//! The controller's own state estimate, from the IMU, the drive encoder and
//! the position fixes only.

use crate::math::{cross, dot, mul, mul_t, norm, q_zxy, qexp, qmat, qmul, qnormalize, wrap, Quat, M3};
use crate::sensors::Sensors;

/// The known initial pose the estimate starts from (at rest).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InitialPose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
    /// Lean, rad.
    pub lean: f64,
    /// Swing (gimbal about the axle), rad.
    pub swing: f64,
}

/// Gains of the estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorGains {
    /// Shell radius R, m (the odometry's wheel radius).
    pub radius: f64,
    /// g, m/s².
    pub g: f64,
    /// Accelerometer tilt correction, rad/s per unit of direction error.
    pub k_accel: f64,
    /// Fraction of the heading error seen by course over ground removed per fix.
    pub k_course: f64,
    /// Fraction of the position error seen by a fix removed per fix.
    pub k_position: f64,
    /// Smallest speed over a fix interval at which its course is trusted, m/s.
    pub course_min_speed: f64,
}

impl Default for EstimatorGains {
    fn default() -> Self {
        EstimatorGains { radius: 0.3, g: 9.81, k_accel: 0.5, k_course: 0.1, k_position: 0.5, course_min_speed: 0.2 }
    }
}

/// What the estimator knows at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Position of C, m.
    pub x: f64,
    /// Position of C, m.
    pub y: f64,
    /// Velocity of C (odometry), m/s.
    pub vx: f64,
    /// Velocity of C (odometry), m/s.
    pub vy: f64,
    /// Heading of the axle (docs/model.md's heading, wrapped), rad.
    pub heading: f64,
    /// Lean of the axle, rad.
    pub lean: f64,
    /// Lean rate, rad/s.
    pub lean_rate: f64,
    /// Heading rate, rad/s.
    pub heading_rate: f64,
    /// Forward speed along the heading, m/s.
    pub speed: f64,
    /// Gimbal swing about the axle (from the attitude), rad.
    pub swing: f64,
    /// Swing rate, rad/s.
    pub swing_rate: f64,
    /// Pendulum tilt (steer encoder), rad.
    pub tilt: f64,
    /// Tilt rate (steer encoder), rad/s.
    pub tilt_rate: f64,
}

/// Gimbal attitude by integrating the gyro from the known initial pose,
/// corrected by the accelerometer (tilt) and by course over ground from the
/// fixes (heading); position by odometry corrected by the fixes.
#[derive(Debug, Clone)]
pub struct Estimator {
    gains: EstimatorGains,
    q: Quat,
    p: [f64; 2],
    v: [f64; 2],
    a: [f64; 2],
    t: Option<f64>,
    last_fix: Option<(f64, [f64; 2], [f64; 2])>,
    est: Estimate,
}

impl Estimator {
    /// Start at rest at `pose`.
    pub fn new(pose: InitialPose, gains: EstimatorGains) -> Self {
        let q = q_zxy(pose.heading, pose.lean, pose.swing);
        let est = Estimate {
            x: pose.x,
            y: pose.y,
            vx: 0.0,
            vy: 0.0,
            heading: wrap(pose.heading),
            lean: pose.lean,
            lean_rate: 0.0,
            heading_rate: 0.0,
            speed: 0.0,
            swing: pose.swing,
            swing_rate: 0.0,
            tilt: 0.0,
            tilt_rate: 0.0,
        };
        Estimator { gains, q, p: [pose.x, pose.y], v: [0.0; 2], a: [0.0; 2], t: None, last_fix: None, est }
    }

    /// The latest estimate.
    pub fn estimate(&self) -> &Estimate {
        &self.est
    }

    /// The gimbal attitude estimate (gimbal axes to world).
    pub fn attitude(&self) -> M3 {
        qmat(self.q)
    }

    /// Take in one sensor sample.
    pub fn update(&mut self, s: &Sensors) {
        let gk = self.gains;
        let dt = self.t.map(|t0| (s.t - t0).max(0.0)).unwrap_or(0.0);
        self.t = Some(s.t);
        let gyro = s.imu.gyro();
        let rot = qmat(self.q);
        // Accelerometer: the specific force predicted from the attitude and the
        // odometry's acceleration, against the one measured; rotate the
        // estimate to close the angle between them (tilt only: about a
        // horizontal axis).
        let f_meas = s.imu.accel();
        let f_pred = mul_t(&rot, [self.a[0], self.a[1], gk.g]);
        let (nm, np) = (norm(f_meas), norm(f_pred));
        let mut corr = [0.0; 3];
        if nm > 0.5 * gk.g && np > 0.5 * gk.g {
            let c = cross(f_meas, f_pred);
            corr = [gk.k_accel * c[0] / (nm * np), gk.k_accel * c[1] / (nm * np), gk.k_accel * c[2] / (nm * np)];
        }
        if dt > 0.0 {
            let w = [gyro[0] + corr[0], gyro[1] + corr[1], gyro[2] + corr[2]];
            self.q = qnormalize(qmul(self.q, qexp([w[0] * dt, w[1] * dt, w[2] * dt])));
        }
        let rot = qmat(self.q);
        // Odometry: the shell's angular velocity in gimbal axes is the gyro
        // plus the drive rate about the axle; rolling gives v_C = R ω_S × e_Z.
        let w_shell = mul(&rot, [gyro[0], gyro[1] + s.imu.drive_rate, gyro[2]]);
        let v = [gk.radius * w_shell[1], -gk.radius * w_shell[0]];
        if dt > 0.0 {
            let tau = 0.05;
            let k = dt / (tau + dt);
            for (i, (vi, v_prev)) in v.iter().zip(self.v).enumerate() {
                self.a[i] += k * ((vi - v_prev) / dt - self.a[i]);
                self.p[i] += 0.5 * (vi + v_prev) * dt;
            }
        }
        self.v = v;
        if let Some(fix) = s.fix {
            let fp = [fix.x, fix.y];
            // Course over ground: the fixes' direction of travel against the
            // odometry's over the same interval; the difference is heading error.
            if let Some((t0, f0, p0)) = self.last_fix {
                let span = s.t - t0;
                let df = [fp[0] - f0[0], fp[1] - f0[1]];
                let dp = [self.p[0] - p0[0], self.p[1] - p0[1]];
                let (nf, np) = (df[0].hypot(df[1]), dp[0].hypot(dp[1]));
                if span > 0.0 && nf / span > gk.course_min_speed && np / span > gk.course_min_speed {
                    let err = wrap(df[1].atan2(df[0]) - dp[1].atan2(dp[0]));
                    let yaw = qexp([0.0, 0.0, gk.k_course * err]);
                    self.q = qnormalize(qmul(yaw, self.q));
                }
            }
            for (p, f) in self.p.iter_mut().zip(fp) {
                *p += gk.k_position * (f - *p);
            }
            self.last_fix = Some((s.t, fp, self.p));
        }
        // Posture of the axle m = R_G e_y (R_G and R_S share it).
        let rot = qmat(self.q);
        let m = [rot[0][1], rot[1][1], rot[2][1]];
        let heading = (-m[0]).atan2(m[1]);
        let lean = m[2].clamp(-1.0, 1.0).asin();
        let w_world = mul(&rot, gyro);
        let (sh, ch) = heading.sin_cos();
        let l_axis = [ch, sh, 0.0];
        let n_axis = cross(l_axis, m);
        let cl = lean.cos();
        let heading_rate = if cl.abs() > 1e-6 { dot(w_world, n_axis) / cl } else { 0.0 };
        let x_g = [rot[0][0], rot[1][0], rot[2][0]];
        self.est = Estimate {
            swing: (-dot(x_g, n_axis)).atan2(dot(x_g, l_axis)),
            swing_rate: gyro[1] - heading_rate * lean.sin(),
            x: self.p[0],
            y: self.p[1],
            vx: v[0],
            vy: v[1],
            heading,
            lean,
            lean_rate: dot(w_world, l_axis),
            heading_rate,
            speed: v[0] * ch + v[1] * sh,
            tilt: s.imu.tilt,
            tilt_rate: s.imu.tilt_rate,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lean_and_heading_from_the_attitude() {
        let mut e = Estimator::new(
            InitialPose { heading: 0.7, lean: 0.2, swing: -0.4, ..Default::default() },
            EstimatorGains::default(),
        );
        e.update(&Sensors { t: 0.0, imu: Default::default(), fix: None });
        assert!((e.estimate().heading - 0.7).abs() < 1e-12);
        assert!((e.estimate().lean - 0.2).abs() < 1e-12);
    }
}
