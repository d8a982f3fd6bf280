//! Every topic's content from a real plant run, against values computed
//! here independently of `mapping.rs`: orientations from the Euler chart
//! (R_G = Rz(heading)·Rx(lean)·Ry(swing), docs/model.md section 2), the
//! pendulum's position output, and central finite differences in time of
//! the positions, velocities and orientations.

use spherebot_plant::{Inputs, Outputs, Plant, Scenario};
use spherebot_ros2::mapping::{self, Frames, PlantSample};
use spherebot_ros2::msgs::Quaternion;

type M = [[f64; 3]; 3];

fn rx(a: f64) -> M {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}
fn ry(a: f64) -> M {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}
fn rz(a: f64) -> M {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}
fn mm(a: M, b: M) -> M {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}
fn tr(a: M) -> M {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[j][i];
        }
    }
    r
}
fn mv(a: M, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}
/// The rotation matrix of a unit quaternion (textbook formula).
fn qm(q: Quaternion) -> M {
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}
fn close_m(a: M, b: M, tol: f64, what: &str) {
    for i in 0..3 {
        for j in 0..3 {
            assert!((a[i][j] - b[i][j]).abs() < tol, "{what}: [{i}][{j}] {} vs {}", a[i][j], b[i][j]);
        }
    }
}
fn close_v(a: [f64; 3], b: [f64; 3], tol: f64, what: &str) {
    for i in 0..3 {
        assert!((a[i] - b[i]).abs() < tol, "{what}: [{i}] {} vs {} (tol {tol})", a[i], b[i]);
    }
}

/// paper-fig3's plant with both torques on (so that drive, swing and tilt all move).
fn run() -> (Plant, Inputs, f64) {
    let sc = Scenario::builtin("paper-fig3").unwrap();
    (Plant::new(sc.params, sc.initial, sc.solver).unwrap(), Inputs::new(1.0, 0.4), sc.params.R)
}

#[test]
fn tf_tree_matches_the_euler_chart_and_the_pendulum_position() {
    let (mut plant, u, radius) = run();
    let sc = Scenario::builtin("paper-fig3").unwrap();
    let l = sc.params.l;
    let f = Frames::new("r1").unwrap();
    let mut max_tilt: f64 = 0.0;
    for k in 0..400 {
        if k > 0 {
            plant.step(0.005, u).unwrap();
        }
        let o = plant.outputs();
        max_tilt = max_tilt.max(o.tilt.abs());
        let s = PlantSample::from_outputs(plant.time(), &o, radius);
        let tf = mapping::tf(&s, &f).unwrap();
        let [base, shell, pend] = &tf.transforms[..] else { panic!("3 transforms") };
        assert_eq!((base.header.frame_id.as_str(), base.child_frame_id.as_str()), ("odom", "r1/base_link"));
        assert_eq!((shell.header.frame_id.as_str(), shell.child_frame_id.as_str()), ("r1/base_link", "r1/shell_link"));
        assert_eq!((pend.header.frame_id.as_str(), pend.child_frame_id.as_str()), ("r1/base_link", "r1/pendulum_link"));
        let t = base.transform.translation;
        assert_eq!((t.x, t.y, t.z), (o.x, o.y, radius));
        // base_link = gimbal: R_G = Rz(φ)Rx(u)Ry(α) from the chart outputs.
        let rg = mm(mm(rz(o.heading), rx(o.lean)), ry(o.swing));
        let g = qm(base.transform.rotation);
        close_m(g, rg, 1e-9, "R_G");
        // shell_link: a pure rotation about the axle y, and odom→shell = Rz(φ)Rx(u)Ry(v).
        let st = shell.transform;
        assert_eq!((st.translation.x, st.translation.y, st.translation.z), (0.0, 0.0, 0.0));
        assert!(st.rotation.x == 0.0 && st.rotation.z == 0.0, "drive joint is about y");
        let rs = mm(mm(rz(o.heading), rx(o.lean)), ry(o.spin));
        close_m(mm(g, qm(st.rotation)), rs, 1e-9, "R_S");
        // pendulum_link: about the gimbal's x; its centre of mass C + R_P·(0,0,−l)
        // is the plant's pendulum_* output.
        let pt = pend.transform;
        assert!(pt.rotation.y == 0.0 && pt.rotation.z == 0.0, "steer joint is about x");
        let rp = mm(g, qm(pt.rotation));
        let p = mv(rp, [0.0, 0.0, -l]);
        close_v([o.x + p[0], o.y + p[1], radius + p[2]], [o.pendulum_x, o.pendulum_y, o.pendulum_z], 1e-9, "p_P");
        // joint_states: the drive joint is spin − swing, the steer joint tilt.
        let js = mapping::joint_states(&s, &f).unwrap();
        assert_eq!(js.name, ["drive_joint", "steer_joint"]);
        assert!((js.position[0] - (o.spin - o.swing)).abs() < 1e-9);
        assert_eq!(js.position[1], o.tilt);
        assert!((js.velocity[0] - (o.spin_rate - o.swing_rate)).abs() < 1e-9);
        assert_eq!(js.velocity[1], o.tilt_rate);
        // The torques in force: none before the first step.
        let tau = if k == 0 { [0.0, 0.0] } else { [u.tau_drive, u.tau_steer] };
        assert_eq!(js.effort, tau);
    }
    assert!(max_tilt > 0.1, "the steer torque tilted the pendulum ({max_tilt})");
}

fn sample_at(plant: &mut Plant, u: Inputs, dt: f64, radius: f64) -> (Outputs, PlantSample) {
    plant.step(dt, u).unwrap();
    let o = plant.outputs();
    (o, PlantSample::from_outputs(plant.time(), &o, radius))
}

#[test]
fn odom_twist_and_imu_match_finite_differences() {
    let (mut plant, u, radius) = run();
    let f = Frames::new("r1").unwrap();
    let h = 1e-4;
    let g = Scenario::builtin("paper-fig3").unwrap().params.g;
    plant.step(0.3, u).unwrap();
    for _ in 0..20 {
        plant.step(0.05, u).unwrap();
        let (om, sm) = sample_at(&mut plant, u, h, radius);
        let (o0, s0) = sample_at(&mut plant, u, h, radius);
        let (op, sp) = sample_at(&mut plant, u, h, radius);
        let gq = |s: &PlantSample| qm(mapping::odom(s, &f).unwrap().pose.pose.orientation);
        let (gm, g0, gp) = (gq(&sm), gq(&s0), gq(&sp));
        let od = mapping::odom(&s0, &f).unwrap();
        assert_eq!(od.child_frame_id, "r1/base_link");
        assert_eq!(od.header.frame_id, "odom");
        let p = od.pose.pose.position;
        assert_eq!((p.x, p.y, p.z), (o0.x, o0.y, radius));
        // Linear twist in base_link axes: R_Gᵀ · d/dt(x, y, R).
        let v = [(op.x - om.x) / (2.0 * h), (op.y - om.y) / (2.0 * h), 0.0];
        let l = od.twist.twist.linear;
        close_v([l.x, l.y, l.z], mv(tr(g0), v), 1e-7, "odom linear twist");
        // Angular twist in base_link axes: vee(R_Gᵀ·dR_G/dt).
        let mut d = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = (gp[i][j] - gm[i][j]) / (2.0 * h);
            }
        }
        let wm = mm(tr(g0), d);
        let w_fd = [(wm[2][1] - wm[1][2]) / 2.0, (wm[0][2] - wm[2][0]) / 2.0, (wm[1][0] - wm[0][1]) / 2.0];
        let w = od.twist.twist.angular;
        close_v([w.x, w.y, w.z], w_fd, 1e-6, "odom angular twist");
        // IMU: same orientation and rate; specific force R_Gᵀ·(a_C + g·e_z) with a_C
        // from the velocity outputs.
        let imu = mapping::imu(&s0, &f).unwrap();
        assert_eq!(imu.header.frame_id, "r1/imu_link");
        close_m(qm(imu.orientation), g0, 1e-15, "imu orientation");
        let gy = imu.angular_velocity;
        close_v([gy.x, gy.y, gy.z], w_fd, 1e-6, "gyroscope");
        let a = [(op.vx - om.vx) / (2.0 * h), (op.vy - om.vy) / (2.0 * h), g];
        let la = imu.linear_acceleration;
        close_v([la.x, la.y, la.z], mv(tr(g0), a), 1e-5, "accelerometer");
        // The accelerometer is not the no-estimate placeholder.
        assert_eq!(imu.linear_acceleration_covariance[0], 0.0);
        let clock = mapping::clock(s0.t).unwrap();
        assert_eq!(clock.clock, od.header.stamp);
    }
}
