//! What a real robot senses: the gimbal IMU, the drive encoder and a
//! position fix, and (for now) the adapter that computes the IMU and encoder
//! readings from today's plant.

use spherebot_plant::dynamics::Singular;
use spherebot_plant::{Inputs, Model, State};

use crate::math::{matmul, mul, mul_t, rx, ry, rz, V3};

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

// ---------------------------------------------------------------------------
// ADAPTER (to be replaced): today's plant has no IMU or encoder outputs. Until
// the plant's outputs `drive_angle`, `drive_rate`, `imu_w*`, `imu_a*` land,
// this ONE function computes them from the plant's state with docs/model.md's
// formulas. The integration replaces every call to it by reading those
// outputs (see `imu_encoder_from_outputs` in the README).
// ---------------------------------------------------------------------------

/// **Adapter**: the IMU and encoder readings of docs/model.md computed from the
/// plant's state and the inputs in force (the accelerometer depends on the
/// inputs at the same instant, like the contact force).
///
/// - drive_angle = spin − swing, drive_rate = spin_rate − swing_rate;
/// - gyro = Ry(drive_angle)·ω_S(shell axes) − drive_rate·e_y, with
///   ω_S(B axes) = (u̇, φ̇ sin u + v̇, φ̇ cos u) and ω_S(shell axes) = Ry(v)ᵀ·ω_S(B);
/// - accelerometer = R_Gᵀ(a_C + g e_Z), R_G = R_S·Ry(−drive_angle),
///   R_S = Rz(φ)Rx(u)Ry(v), a_C from the model's accelerations.
pub fn imu_encoder_from_plant(model: &Model, state: &State, inputs: Inputs) -> Result<ImuEncoder, Singular> {
    let s = state;
    let y = s.to_array();
    let (k, wd) = model.accelerations(&y, inputs)?;
    let a_h = k.jc * wd + k.bc;
    let a_c = mul(&rz(s.heading), [a_h.x, a_h.y, a_h.z]);
    let d = s.spin - s.swing;
    let dr = s.spin_rate - s.swing_rate;
    let (su, cu) = s.lean.sin_cos();
    let w_b = [s.lean_rate, s.heading_rate * su + s.spin_rate, s.heading_rate * cu];
    let w_shell = mul_t(&ry(s.spin), w_b);
    let mut gyro = mul(&ry(d), w_shell);
    gyro[1] -= dr;
    let r_s = matmul(&matmul(&rz(s.heading), &rx(s.lean)), &ry(s.spin));
    let r_g = matmul(&r_s, &ry(-d));
    let g = model.params().g;
    let f = mul_t(&r_g, [a_c[0], a_c[1], a_c[2] + g]);
    Ok(ImuEncoder {
        imu_wx: gyro[0],
        imu_wy: gyro[1],
        imu_wz: gyro[2],
        imu_ax: f[0],
        imu_ay: f[1],
        imu_az: f[2],
        drive_angle: d,
        drive_rate: dr,
        tilt: s.tilt,
        tilt_rate: s.tilt_rate,
    })
}
