//! Open-loop probe on the true state (not the controller): the swing servo holds a speed, then at
//! t = 5 s a tilt step through the tilt servo; prints lean, tilt and heading rate. Arguments:
//! tilt_step k_tilt kd_tilt v_ref k_speed k_swing kd_swing, e.g. `0.1 15 3 0.8 1.5 10 2`.
use spherebot_plant::{InitialConditions, Inputs, Params, Plant, SolverSettings};
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let (beta_step, kt, kdt, vref) = (a[0], a[1], a[2], a[3]);
    let mut p = Plant::new(Params::default(), InitialConditions::default(), SolverSettings::default()).unwrap();
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        let s = *p.state();
        let o = p.outputs();
        let v = o.vx * s.heading.cos() + o.vy * s.heading.sin();
        let ev = vref - v;
        let (kv, ka, kda) = (a[4], a[5], a[6]);
        let aref = (-kv * ev).clamp(-0.4, 0.4);
        let td = (ka * (s.swing - aref) + kda * s.swing_rate).clamp(-3.0, 3.0);
        let bref = if t > 5.0 { beta_step } else { 0.0 };
        let ts = (kt * (bref - s.tilt) - kdt * s.tilt_rate).clamp(-3.0, 3.0);
        if k % 25 == 0 {
            println!("t {t:5.2} v {v:5.2} lean {:6.3} tilt {:6.3} lean+tilt {:6.3} swing {:6.3} hr {:6.3} td {td:5.2} ts {ts:5.2} fz {:6.1}", s.lean, s.tilt, s.lean+s.tilt, s.swing, s.heading_rate, o.contact_fz);
        }
        p.step(0.01, Inputs::new(td, ts)).unwrap();
    }
}
