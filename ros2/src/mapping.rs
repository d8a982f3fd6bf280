//! From the plant's chart-free outputs to the ROS 2 messages, as pure
//! functions over [`PlantSample`]. Frames (REP 103/105, see the README):
//! `odom` (world, z up) → `NAME/base_link` (the gimbal, at C, oriented
//! R_G = R_S·Ry(−drive_angle)) → `NAME/shell_link` (continuous joint
//! `drive_joint` about y, angle drive_angle) and `NAME/pendulum_link`
//! (continuous joint `steer_joint` about x, angle tilt). Every transform is
//! built from the quaternion, drive_angle and tilt, never from heading, lean,
//! spin or swing.

use crate::error::MappingError;
use crate::msgs::{
    Clock, Header, Imu, JointState, Odometry, Point, Pose, PoseWithCovariance, Quaternion, TfMessage, Time, Transform,
    TransformStamped, Twist, TwistWithCovariance, Vector3,
};

/// Name of the drive joint (shell relative to the gimbal, about the axle y).
pub const DRIVE_JOINT: &str = "drive_joint";
/// Name of the steer joint (pendulum relative to the gimbal, about its x).
pub const STEER_JOINT: &str = "steer_joint";
/// The odometry frame (REP 105), shared by every robot.
pub const ODOM_FRAME: &str = "odom";

/// The plant outputs the messages need, at one instant (docs/model.md names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSample {
    /// Simulation time, s.
    pub t: f64,
    /// `x`, m.
    pub x: f64,
    /// `y`, m.
    pub y: f64,
    /// Shell radius `R`, m (height of C).
    pub radius: f64,
    /// `q_w`, `q_x`, `q_y`, `q_z`: shell orientation (shell → world).
    pub q: [f64; 4],
    /// `drive_angle`, rad.
    pub drive_angle: f64,
    /// `drive_rate`, rad/s.
    pub drive_rate: f64,
    /// `tilt`, rad.
    pub tilt: f64,
    /// `tilt_rate`, rad/s.
    pub tilt_rate: f64,
    /// `vx`, `vy`: velocity of C, m/s (world).
    pub v: [f64; 2],
    /// `imu_wx`, `imu_wy`, `imu_wz`: the gyroscope, the gimbal's angular velocity in gimbal axes, rad/s.
    pub imu_w: [f64; 3],
    /// `imu_ax`, `imu_ay`, `imu_az`: the accelerometer at C, specific force in gimbal axes, m/s².
    pub imu_a: [f64; 3],
    /// `tau_drive`, `tau_steer` in force, N·m.
    pub tau: [f64; 2],
}

impl PlantSample {
    /// From the plant's chart-free outputs (docs/model.md): `x`, `y`, `q_*`,
    /// `drive_angle`, `drive_rate`, `tilt`, `tilt_rate`, `vx`, `vy`,
    /// `imu_w*`, `imu_a*` and the torques in force. None of
    /// heading, lean, spin or swing (nor their rates) is read.
    pub fn from_outputs(t: f64, o: &spherebot_plant::Outputs, radius: f64) -> Self {
        PlantSample {
            t,
            x: o.x,
            y: o.y,
            radius,
            q: [o.q_w, o.q_x, o.q_y, o.q_z],
            drive_angle: o.drive_angle,
            drive_rate: o.drive_rate,
            tilt: o.tilt,
            tilt_rate: o.tilt_rate,
            v: [o.vx, o.vy],
            imu_w: [o.imu_wx, o.imu_wy, o.imu_wz],
            imu_a: [o.imu_ax, o.imu_ay, o.imu_az],
            tau: [o.tau_drive, o.tau_steer],
        }
    }

    fn check(&self) -> Result<(), MappingError> {
        let vals: [(&'static str, f64); 22] = [
            ("t", self.t),
            ("x", self.x),
            ("y", self.y),
            ("R", self.radius),
            ("q_w", self.q[0]),
            ("q_x", self.q[1]),
            ("q_y", self.q[2]),
            ("q_z", self.q[3]),
            ("drive_angle", self.drive_angle),
            ("drive_rate", self.drive_rate),
            ("tilt", self.tilt),
            ("tilt_rate", self.tilt_rate),
            ("vx", self.v[0]),
            ("vy", self.v[1]),
            ("imu_wx", self.imu_w[0]),
            ("imu_wy", self.imu_w[1]),
            ("imu_wz", self.imu_w[2]),
            ("imu_ax", self.imu_a[0]),
            ("imu_ay", self.imu_a[1]),
            ("imu_az", self.imu_a[2]),
            ("tau_drive", self.tau[0]),
            ("tau_steer", self.tau[1]),
        ];
        for (field, value) in vals {
            if !value.is_finite() {
                return Err(MappingError::NotFinite { field, value });
            }
        }
        let n = self.q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-6 {
            return Err(MappingError::NotUnit(n));
        }
        Ok(())
    }
}

/// A Hamilton quaternion (w, x, y, z).
type Q = [f64; 4];

fn qmul(a: Q, b: Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn q_axis(axis: usize, angle: f64) -> Q {
    let (s, c) = (angle / 2.0).sin_cos();
    let mut q = [c, 0.0, 0.0, 0.0];
    q[axis + 1] = s;
    q
}

/// Rotate v by the unit quaternion q (or by its inverse).
fn rotate(q: Q, v: [f64; 3], inverse: bool) -> [f64; 3] {
    let qc = [q[0], -q[1], -q[2], -q[3]];
    let (a, b) = if inverse { (qc, q) } else { (q, qc) };
    let r = qmul(qmul(a, [0.0, v[0], v[1], v[2]]), b);
    [r[1], r[2], r[3]]
}

fn ros_q(q: Q) -> Quaternion {
    Quaternion { w: q[0], x: q[1], y: q[2], z: q[3] }
}

fn v3(v: [f64; 3]) -> Vector3 {
    Vector3 { x: v[0], y: v[1], z: v[2] }
}

/// The gimbal's orientation R_G = R_S·Ry(−drive_angle), as a quaternion (w, x, y, z).
pub fn gimbal_quaternion(s: &PlantSample) -> [f64; 4] {
    qmul(s.q, q_axis(1, -s.drive_angle))
}

/// Simulation time as `builtin_interfaces/Time` (nanoseconds rounded to nearest).
pub fn ros_time(t: f64) -> Result<Time, MappingError> {
    if !t.is_finite() || !(0.0..=i32::MAX as f64).contains(&t) {
        return Err(MappingError::BadTime(t));
    }
    let ns = (t * 1e9).round() as u64;
    Ok(Time { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 })
}

/// Simulation time in ns (the MCAP log time).
pub fn time_ns(t: f64) -> Result<u64, MappingError> {
    let tt = ros_time(t)?;
    Ok(tt.sec as u64 * 1_000_000_000 + tt.nanosec as u64)
}

/// Check that a robot name is a ROS name token.
pub fn check_robot_name(name: &str) -> Result<(), MappingError> {
    let ok = !name.is_empty()
        && !name.starts_with(|c: char| c.is_ascii_digit())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(MappingError::BadName(name.to_string()))
    }
}

/// The frame names of one robot (`NAME/base_link`, …).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frames {
    /// `NAME/base_link`: the gimbal.
    pub base_link: String,
    /// `NAME/shell_link`.
    pub shell_link: String,
    /// `NAME/pendulum_link`.
    pub pendulum_link: String,
    /// `NAME/imu_link` (at C, fixed to base_link with no offset).
    pub imu_link: String,
}

impl Frames {
    /// The frames of robot `name` (checked with [`check_robot_name`]).
    pub fn new(name: &str) -> Result<Self, MappingError> {
        check_robot_name(name)?;
        Ok(Frames {
            base_link: format!("{name}/base_link"),
            shell_link: format!("{name}/shell_link"),
            pendulum_link: format!("{name}/pendulum_link"),
            imu_link: format!("{name}/imu_link"),
        })
    }
}

fn header(s: &PlantSample, frame: &str) -> Result<Header, MappingError> {
    Ok(Header { stamp: ros_time(s.t)?, frame_id: frame.to_string() })
}

/// `tf`: odom → base_link, base_link → shell_link (drive joint), base_link →
/// pendulum_link (steer joint). (`imu_link` is fixed: it belongs on
/// `tf_static`, see [`tf_static`].)
pub fn tf(s: &PlantSample, f: &Frames) -> Result<TfMessage, MappingError> {
    s.check()?;
    let h_odom = header(s, ODOM_FRAME)?;
    let h_base = header(s, &f.base_link)?;
    Ok(TfMessage {
        transforms: vec![
            TransformStamped {
                header: h_odom,
                child_frame_id: f.base_link.clone(),
                transform: Transform {
                    translation: Vector3 { x: s.x, y: s.y, z: s.radius },
                    rotation: ros_q(gimbal_quaternion(s)),
                },
            },
            TransformStamped {
                header: h_base.clone(),
                child_frame_id: f.shell_link.clone(),
                transform: Transform { translation: Vector3::default(), rotation: ros_q(q_axis(1, s.drive_angle)) },
            },
            TransformStamped {
                header: h_base,
                child_frame_id: f.pendulum_link.clone(),
                transform: Transform { translation: Vector3::default(), rotation: ros_q(q_axis(0, s.tilt)) },
            },
        ],
    })
}

/// `tf_static`: base_link → imu_link (identity: the IMU is at C in gimbal axes).
pub fn tf_static(f: &Frames, stamp: Time) -> TfMessage {
    TfMessage {
        transforms: vec![TransformStamped {
            header: Header { stamp, frame_id: f.base_link.clone() },
            child_frame_id: f.imu_link.clone(),
            transform: Transform::default(),
        }],
    }
}

/// `odom`: the pose of base_link in `odom`, the twist in base_link's axes
/// (REP 105: the twist of `child_frame_id`): linear = R_Gᵀ·(vx, vy, 0),
/// angular = the gyroscope `imu_w*` (the gimbal's rate in gimbal axes).
/// Covariances are zero (the plant's state is exact).
pub fn odom(s: &PlantSample, f: &Frames) -> Result<Odometry, MappingError> {
    s.check()?;
    let qg = gimbal_quaternion(s);
    let lin = rotate(qg, [s.v[0], s.v[1], 0.0], true);
    Ok(Odometry {
        header: header(s, ODOM_FRAME)?,
        child_frame_id: f.base_link.clone(),
        pose: PoseWithCovariance {
            pose: Pose { position: Point { x: s.x, y: s.y, z: s.radius }, orientation: ros_q(qg) },
            covariance: [0.0; 36],
        },
        twist: TwistWithCovariance { twist: Twist { linear: v3(lin), angular: v3(s.imu_w) }, covariance: [0.0; 36] },
    })
}

/// `joint_states`: drive_joint (drive_angle, drive_rate, tau_drive) and
/// steer_joint (tilt, tilt_rate, tau_steer).
pub fn joint_states(s: &PlantSample, f: &Frames) -> Result<JointState, MappingError> {
    s.check()?;
    Ok(JointState {
        header: header(s, &f.base_link)?,
        name: vec![DRIVE_JOINT.into(), STEER_JOINT.into()],
        position: vec![s.drive_angle, s.tilt],
        velocity: vec![s.drive_rate, s.tilt_rate],
        effort: vec![s.tau[0], s.tau[1]],
    })
}

/// `imu`: the gimbal IMU in `imu_link` (= gimbal axes, at C): the
/// orientation R_G in `odom`, the gyroscope `imu_w*` and the accelerometer
/// `imu_a*` (specific force, so `+g` up at rest), as the plant outputs them.
/// Covariances are zero (exact values).
pub fn imu(s: &PlantSample, f: &Frames) -> Result<Imu, MappingError> {
    s.check()?;
    Ok(Imu {
        header: header(s, &f.imu_link)?,
        orientation: ros_q(gimbal_quaternion(s)),
        orientation_covariance: [0.0; 9],
        angular_velocity: v3(s.imu_w),
        angular_velocity_covariance: [0.0; 9],
        linear_acceleration: v3(s.imu_a),
        linear_acceleration_covariance: [0.0; 9],
    })
}

/// `clock`: the simulation time.
pub fn clock(t: f64) -> Result<Clock, MappingError> {
    Ok(Clock { clock: ros_time(t)? })
}

/// Read an effort command in ros2_control's forward command controller
/// convention: a CDR `std_msgs/Float64MultiArray` with `data = [tau_drive,
/// tau_steer]` (N·m; the layout is ignored, as that controller ignores it).
pub fn effort_command(payload: &[u8]) -> Result<[f64; 2], crate::error::CommandError> {
    use crate::cdr::Message;
    use crate::error::CommandError;
    let m = crate::msgs::Float64MultiArray::from_cdr(payload)?;
    let [d, s] = m.data[..] else { return Err(CommandError::Length(m.data.len())) };
    for (field, value) in [("tau_drive", d), ("tau_steer", s)] {
        if !value.is_finite() {
            return Err(CommandError::NotFinite { field, value });
        }
    }
    Ok([d, s])
}
