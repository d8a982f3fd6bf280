//! The gimbal IMU against central finite differences along a trajectory:
//! the gyroscope (`imu_w*`) against the gimbal's orientation R_G = R_S·Ry(−d)
//! (built here independently, by rotating the basis vectors with q ⊗ v ⊗ q*),
//! the accelerometer (`imu_a*`) against the shell centre's velocity (vx, vy, 0).

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays read as the formulas

mod chartfree_common;

use chartfree_common::quat;
use spherebot_plant::chartfree::model::{from_initial, QState, ID};
use spherebot_plant::chartfree::ode::{Dopri5, Dopri5Memory};
use spherebot_plant::chartfree::{HeldInputs, QuatModel};
use spherebot_plant::{InitialConditions, Inputs, Params};

type M3 = [[f64; 3]; 3];

fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// R_G by columns rotated with the normalised quaternion, times Ry(−d).
fn gimbal(y: &QState) -> M3 {
    let q = quat(y);
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let q = q.map(|v| v / n);
    let qc = [q[0], -q[1], -q[2], -q[3]];
    let mut rs = [[0.0; 3]; 3];
    for j in 0..3 {
        let mut e = [0.0; 4];
        e[j + 1] = 1.0;
        let v = qmul(qmul(q, e), qc);
        for i in 0..3 {
            rs[i][j] = v[i + 1];
        }
    }
    let (s, c) = (-y[ID]).sin_cos();
    let ry = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]];
    let mut g = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            g[i][j] = (0..3).map(|k| rs[i][k] * ry[k][j]).sum();
        }
    }
    g
}

#[test]
fn imu_matches_finite_differences() {
    let p = Params::default();
    let model = QuatModel::new(p);
    let inp = Inputs::new(0.8, -0.6);
    let ic = InitialConditions {
        lean0: 0.6,
        heading0: 0.4,
        spin_rate0: 1.5,
        heading_rate0: 0.7,
        lean_rate0: -0.3,
        swing_rate0: 0.4,
        tilt_rate0: 0.9,
        ..Default::default()
    };
    let sys = HeldInputs::new(model, inp);
    let s = Dopri5::with_tolerances(1e-13, 1e-13);
    let mut mem = Dopri5Memory::default();
    let mut y = from_initial(&ic);
    let h = 1e-4;
    let (mut worst_w, mut worst_a) = (0.0f64, 0.0f64);
    let mut t = 0.0;
    for _ in 0..40 {
        s.integrate(&sys, &mut mem, t, 0.1 - h, &mut y, |_| {}).unwrap();
        let ym = y;
        s.integrate(&sys, &mut mem, t + 0.1 - h, h, &mut y, |_| {}).unwrap();
        let y0 = y;
        s.integrate(&sys, &mut mem, t + 0.1, h, &mut y, |_| {}).unwrap();
        let yp = y;
        t += 0.1 + h;
        let o = model.outputs(&y0, inp).unwrap();
        // Gyroscope: Ω = R_Gᵀ Ṙ_G.
        let (gm, g0, gp) = (gimbal(&ym), gimbal(&y0), gimbal(&yp));
        let mut om = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                om[i][j] = (0..3).map(|k| g0[k][i] * (gp[k][j] - gm[k][j]) / (2.0 * h)).sum();
            }
        }
        let w_fd = [0.5 * (om[2][1] - om[1][2]), 0.5 * (om[0][2] - om[2][0]), 0.5 * (om[1][0] - om[0][1])];
        let w = [o.imu_wx, o.imu_wy, o.imu_wz];
        let scale = 1.0 + w.iter().map(|v| v * v).sum::<f64>().sqrt();
        let ew = (0..3).map(|i| (w[i] - w_fd[i]).abs()).fold(0.0, f64::max) / scale;
        worst_w = worst_w.max(ew);
        // Accelerometer: R_Gᵀ (a_C + g e_Z), a_C from the velocity (vx, vy, 0).
        let (om_, op_) = (model.outputs(&ym, inp).unwrap(), model.outputs(&yp, inp).unwrap());
        let ac = [(op_.vx - om_.vx) / (2.0 * h), (op_.vy - om_.vy) / (2.0 * h), 0.0];
        let f = [ac[0], ac[1], ac[2] + p.g];
        let a_fd: Vec<f64> = (0..3).map(|j| (0..3).map(|k| g0[k][j] * f[k]).sum()).collect();
        let a = [o.imu_ax, o.imu_ay, o.imu_az];
        let ea = (0..3).map(|i| (a[i] - a_fd[i]).abs()).fold(0.0, f64::max) / p.g;
        worst_a = worst_a.max(ea);
        assert!(ew < 1e-6, "gyro {w:?} vs finite differences {w_fd:?}");
        assert!(ea < 1e-6, "accelerometer {a:?} vs finite differences {a_fd:?}");
    }
    println!("IMU vs central differences (h = 1e-4 s), 40 points over 4 s: gyro {worst_w:.2e}, accelerometer {worst_a:.2e} (relative)");
}

#[test]
fn imu_at_rest_reads_gravity_and_no_rotation() {
    let model = QuatModel::new(Params::default());
    // Upright at rest with the pendulum hanging: the gimbal is level.
    let o = model.outputs(&from_initial(&InitialConditions::default()), Inputs::default()).unwrap();
    assert_eq!([o.imu_wx, o.imu_wy, o.imu_wz], [0.0; 3]);
    assert!((o.imu_ax).abs() < 1e-15 && (o.imu_ay).abs() < 1e-15 && (o.imu_az - 9.81).abs() < 1e-14, "{o:?}");
    // The gyro formula of docs/model.md: Ry(drive_angle)·ω_S(shell axes) − drive_rate·e_y.
    let ic = InitialConditions {
        lean0: 0.5,
        spin0: 1.1,
        swing0: -0.4,
        spin_rate0: 2.0,
        swing_rate0: 0.5,
        heading_rate0: 0.3,
        ..Default::default()
    };
    let y = from_initial(&ic);
    let o = model.outputs(&y, Inputs::default()).unwrap();
    let g = gimbal(&y);
    // ω_G in gimbal axes = R_Gᵀ ω − ḋ e_y.
    let w = [o.shell_wx, o.shell_wy, o.shell_wz];
    let mut wg: Vec<f64> = (0..3).map(|j| (0..3).map(|k| g[k][j] * w[k]).sum()).collect();
    wg[1] -= o.drive_rate;
    assert!((wg[0] - o.imu_wx).abs() < 1e-14 && (wg[1] - o.imu_wy).abs() < 1e-14 && (wg[2] - o.imu_wz).abs() < 1e-14);
    // Its angular velocity in B terms: the gimbal's (u̇, φ̇ sin u + α̇, φ̇ cos u) rotated by Ry(α)ᵀ.
    let (su, cu) = ic.lean0.sin_cos();
    let (sa, ca) = ic.swing0.sin_cos();
    let b = [ic.lean_rate0, ic.heading_rate0 * su + ic.swing_rate0, ic.heading_rate0 * cu];
    let expect = [ca * b[0] - sa * b[2], b[1], sa * b[0] + ca * b[2]];
    assert!(
        (expect[0] - o.imu_wx).abs() < 1e-14
            && (expect[1] - o.imu_wy).abs() < 1e-14
            && (expect[2] - o.imu_wz).abs() < 1e-14
    );
}
