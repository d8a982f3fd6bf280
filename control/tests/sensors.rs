//! What the controller reads ([`Reading::from_outputs`]: the plant's `imu_*`,
//! `drive_*`, `tilt` outputs) against finite differences of the plant's
//! pose outputs: the gyro against the derivative of the gimbal orientation
//! R_G = R_S(q)·Ry(−(spin − swing)) built from the shell quaternion and the
//! Euler-angle outputs; the accelerometer against R_Gᵀ(a_C + g e_Z) with a_C
//! from differencing vx, vy; the drive encoder against spin − swing.

use spherebot_control::math::{matmul, mul_t, qmat, ry, transpose, wrap, M3};
use spherebot_control::Reading;
use spherebot_plant::{InitialConditions, Inputs, Outputs, Params, Plant, SolverSettings};

fn r_g(o: &Outputs) -> M3 {
    matmul(&qmat([o.q_w, o.q_x, o.q_y, o.q_z]), &ry(-(o.spin - o.swing)))
}

#[test]
fn sensors_match_finite_differences_of_the_pose() {
    let init = InitialConditions {
        lean0: 0.4,
        heading0: 0.3,
        spin_rate0: 2.0,
        swing0: -0.3,
        tilt0: 0.2,
        lean_rate0: 0.5,
        heading_rate0: -0.4,
        tilt_rate0: 0.7,
        ..Default::default()
    };
    let mut plant = Plant::new(Params::default(), init, SolverSettings::default()).unwrap();
    let inp = Inputs::new(0.8, -0.5);
    let h = 1e-4;
    plant.step(0.3, inp).unwrap();
    for _ in 0..5 {
        let o0 = plant.outputs();
        plant.step(h, inp).unwrap();
        let o1 = plant.outputs();
        let s1 = Reading::from_outputs(&o1).sensors;
        plant.step(h, inp).unwrap();
        let o2 = plant.outputs();
        // Gyro: skew(ω) = R_Gᵀ·dR_G/dt.
        let (a, b, c) = (r_g(&o0), r_g(&o1), r_g(&o2));
        let mut d = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = (c[i][j] - a[i][j]) / (2.0 * h);
            }
        }
        let w = matmul(&transpose(&b), &d);
        let gyro = [0.5 * (w[2][1] - w[1][2]), 0.5 * (w[0][2] - w[2][0]), 0.5 * (w[1][0] - w[0][1])];
        for (k, (fd, s)) in gyro.iter().zip(s1.gyro()).enumerate() {
            assert!((fd - s).abs() < 1e-6, "gyro {k}: finite difference {fd}, imu_w* {s}");
        }
        // Accelerometer.
        let ac = [(o2.vx - o0.vx) / (2.0 * h), (o2.vy - o0.vy) / (2.0 * h), 0.0];
        let f = mul_t(&b, [ac[0], ac[1], ac[2] + 9.81]);
        for (k, (fd, s)) in f.iter().zip(s1.accel()).enumerate() {
            assert!((fd - s).abs() < 1e-5, "accel {k}: finite difference {fd}, imu_a* {s}");
        }
        // Encoders.
        assert!(wrap(s1.drive_angle - (o1.spin - o1.swing)).abs() < 1e-9, "drive_angle {}", s1.drive_angle);
        assert!((s1.drive_rate - (o1.spin_rate - o1.swing_rate)).abs() < 1e-9, "drive_rate {}", s1.drive_rate);
        assert_eq!((s1.tilt, s1.tilt_rate), (o1.tilt, o1.tilt_rate));
        let dd = ((o2.spin - o2.swing) - (o0.spin - o0.swing)) / (2.0 * h);
        assert!((dd - s1.drive_rate).abs() < 1e-6);
        plant.step(0.1, inp).unwrap();
    }
}
