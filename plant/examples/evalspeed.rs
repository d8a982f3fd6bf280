//! Rough timing of one derivative evaluation (the criterion bench is the real measure).
use spherebot_plant::{Inputs, Model, Params};
use std::time::Instant;
fn main() {
    let m = Model::new(Params::default());
    let mut y = [0.1, 0.2, 0.7, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1];
    let n = 2_000_000;
    let t0 = Instant::now();
    let mut acc = 0.0;
    for i in 0..n {
        y[2] = 0.7 + 1e-9 * i as f64;
        let d = m.derivative(std::hint::black_box(&y), Inputs::new(1.0, 0.1)).unwrap();
        acc += d[8];
    }
    let dt = t0.elapsed().as_secs_f64() / n as f64;
    println!("derivative: {:.1} ns ({acc})", dt * 1e9);
    let t0 = Instant::now();
    for i in 0..n {
        y[2] = 0.7 + 1e-9 * i as f64;
        let d = m.derivative_and_contact(std::hint::black_box(&y), Inputs::new(1.0, 0.1)).unwrap();
        acc += d.1[2];
    }
    let dt = t0.elapsed().as_secs_f64() / n as f64;
    println!("derivative+contact: {:.1} ns ({acc})", dt * 1e9);
}
