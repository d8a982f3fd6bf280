//! What a real robot senses: the gimbal IMU, the drive and steer encoders
//! and a position fix.

use crate::math::V3;

/// The gimbal IMU, the drive encoder and the steer encoder at one instant (docs/model.md's names).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuEncoder {
    /// Gyroscope: the gimbal's angular velocity in gimbal axes, x, rad/s.
    pub imu_wx: f64,
    /// Gyroscope, y (the axle), rad/s.
    pub imu_wy: f64,
    /// Gyroscope, z, rad/s.
    pub imu_wz: f64,
    /// Accelerometer: specific force R_Gᵀ(a_C + g e_Z) in gimbal axes, x, m/s².
    pub imu_ax: f64,
    /// Accelerometer, y, m/s².
    pub imu_ay: f64,
    /// Accelerometer, z, m/s².
    pub imu_az: f64,
    /// Drive encoder: the shell relative to the gimbal about the axle (spin − swing), rad.
    pub drive_angle: f64,
    /// Drive encoder rate (spin_rate − swing_rate), rad/s.
    pub drive_rate: f64,
    /// Steer encoder: the pendulum's tilt relative to the gimbal (docs/model.md's
    /// chart-free `tilt`), rad.
    pub tilt: f64,
    /// Steer encoder rate (`tilt_rate`), rad/s.
    pub tilt_rate: f64,
}

impl ImuEncoder {
    /// The readings from the plant's outputs (`imu_*`, `drive_*`, `tilt`,
    /// `tilt_rate`): what a co-simulation master or a bus client reads.
    pub fn from_outputs(o: &spherebot_plant::Outputs) -> Self {
        ImuEncoder {
            imu_wx: o.imu_wx,
            imu_wy: o.imu_wy,
            imu_wz: o.imu_wz,
            imu_ax: o.imu_ax,
            imu_ay: o.imu_ay,
            imu_az: o.imu_az,
            drive_angle: o.drive_angle,
            drive_rate: o.drive_rate,
            tilt: o.tilt,
            tilt_rate: o.tilt_rate,
        }
    }

    /// The gyroscope reading as a vector (gimbal axes).
    pub fn gyro(&self) -> V3 {
        [self.imu_wx, self.imu_wy, self.imu_wz]
    }

    /// The accelerometer reading as a vector (gimbal axes).
    pub fn accel(&self) -> V3 {
        [self.imu_ax, self.imu_ay, self.imu_az]
    }
}

/// A position fix from a localisation system: the centre C on the ground, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
}

/// Everything the controller reads at one control instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    /// Time, s.
    pub t: f64,
    /// IMU and drive encoder.
    pub imu: ImuEncoder,
    /// A new position fix, when one arrived since the last control instant.
    pub fix: Option<Fix>,
}

/// Samples position fixes at a fixed rate from the plant's `x`, `y`.
#[derive(Debug, Clone, Copy)]
pub struct FixClock {
    period: f64,
    next: f64,
}

impl FixClock {
    /// Fixes at `rate` Hz, the first at t = 0.
    pub fn new(rate: f64) -> Self {
        FixClock { period: 1.0 / rate, next: 0.0 }
    }

    /// A fix if one is due at time `t` (with a half-millisecond tolerance for rounding).
    pub fn poll(&mut self, t: f64, x: f64, y: f64) -> Option<Fix> {
        if t + 5e-4 >= self.next {
            while self.next <= t + 5e-4 {
                self.next += self.period;
            }
            Some(Fix { x, y })
        } else {
            None
        }
    }
}
