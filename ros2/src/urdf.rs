//! A URDF of the robot as primitive shapes (`robot_description`, and the
//! text a future `spherebot urdf` prints): `base_link` (the gimbal: a bar
//! along the axle y), `shell_link` on the continuous `drive_joint` about y
//! (a translucent sphere of radius R), `pendulum_link` on the continuous
//! `steer_joint` about x (a rod down to a bob at −l·z), and the fixed
//! `imu_link` at C. Masses and inertias are the plant's parameters.

use std::fmt::Write as _;

use spherebot_plant::Params;

use crate::error::MappingError;
use crate::mapping::{check_robot_name, DRIVE_JOINT, STEER_JOINT};

fn inertial(out: &mut String, mass: f64, z: f64, ixx: f64, iyy: f64, izz: f64) {
    let _ = write!(
        out,
        "    <inertial>\n      <origin xyz=\"0 0 {z:?}\" rpy=\"0 0 0\"/>\n      <mass value=\"{mass:?}\"/>\n      \
         <inertia ixx=\"{ixx:?}\" ixy=\"0\" ixz=\"0\" iyy=\"{iyy:?}\" iyz=\"0\" izz=\"{izz:?}\"/>\n    </inertial>\n"
    );
}

/// The URDF text for robot `name`; links are prefixed `NAME/` so that they
/// match the frames on `tf` (as robot_state_publisher's `frame_prefix` would).
pub fn urdf(name: &str, p: &Params) -> Result<String, MappingError> {
    check_robot_name(name)?;
    let r = p.R;
    let l = p.l;
    let bob = (0.25 * r).min(0.5 * l).max(1e-3);
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(s, "<robot name=\"{name}\">");
    let _ = writeln!(s, "  <material name=\"shell\"><color rgba=\"0.6 0.8 1.0 0.3\"/></material>");
    let _ = writeln!(s, "  <material name=\"gimbal\"><color rgba=\"0.3 0.3 0.3 1.0\"/></material>");
    let _ = writeln!(s, "  <material name=\"pendulum\"><color rgba=\"0.9 0.4 0.1 1.0\"/></material>");
    // base_link: the gimbal.
    let _ = writeln!(s, "  <link name=\"{name}/base_link\">");
    let _ = write!(
        s,
        "    <visual>\n      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><box size=\"{:?} {:?} {:?}\"/></geometry>\n      \
         <material name=\"gimbal\"/>\n    </visual>\n",
        0.1 * r,
        1.9 * r,
        0.1 * r
    );
    inertial(&mut s, p.m_gimbal, 0.0, p.I_gimbal_x, p.I_gimbal_y, p.I_gimbal_z);
    let _ = writeln!(s, "  </link>");
    // shell_link.
    let _ = writeln!(s, "  <link name=\"{name}/shell_link\">");
    let _ = write!(
        s,
        "    <visual>\n      <geometry><sphere radius=\"{r:?}\"/></geometry>\n      <material name=\"shell\"/>\n    </visual>\n"
    );
    let _ = write!(s, "    <collision>\n      <geometry><sphere radius=\"{r:?}\"/></geometry>\n    </collision>\n");
    inertial(&mut s, p.m_shell, 0.0, p.I_shell, p.I_shell, p.I_shell);
    let _ = writeln!(s, "  </link>");
    // pendulum_link.
    let _ = writeln!(s, "  <link name=\"{name}/pendulum_link\">");
    let _ = write!(
        s,
        "    <visual>\n      <origin xyz=\"0 0 {:?}\" rpy=\"0 0 0\"/>\n      <geometry><cylinder radius=\"{:?}\" length=\"{l:?}\"/></geometry>\n      \
         <material name=\"pendulum\"/>\n    </visual>\n",
        -0.5 * l,
        0.02 * r
    );
    let _ = write!(
        s,
        "    <visual>\n      <origin xyz=\"0 0 {:?}\" rpy=\"0 0 0\"/>\n      <geometry><sphere radius=\"{bob:?}\"/></geometry>\n      \
         <material name=\"pendulum\"/>\n    </visual>\n",
        -l
    );
    inertial(&mut s, p.m_pendulum, -l, p.I_pendulum_x, p.I_pendulum_y, p.I_pendulum_z);
    let _ = writeln!(s, "  </link>");
    let _ = writeln!(s, "  <link name=\"{name}/imu_link\"/>");
    let joint = |s: &mut String, jn: &str, kind: &str, child: &str, axis: Option<&str>| {
        let _ = writeln!(s, "  <joint name=\"{jn}\" type=\"{kind}\">");
        let _ = writeln!(s, "    <parent link=\"{name}/base_link\"/>");
        let _ = writeln!(s, "    <child link=\"{name}/{child}\"/>");
        let _ = writeln!(s, "    <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>");
        if let Some(a) = axis {
            let _ = writeln!(s, "    <axis xyz=\"{a}\"/>");
        }
        let _ = writeln!(s, "  </joint>");
    };
    joint(&mut s, DRIVE_JOINT, "continuous", "shell_link", Some("0 1 0"));
    joint(&mut s, STEER_JOINT, "continuous", "pendulum_link", Some("1 0 0"));
    joint(&mut s, "imu_joint", "fixed", "imu_link", None);
    let _ = writeln!(s, "</robot>");
    Ok(s)
}
