//! How far the default solver settings are from a far tighter run.
//!
//! `cargo run --release -p spherebot-plant --example accuracy [scenario]`
//! prints the largest difference over the whole run in x, y and the five
//! angles, and the wall-clock time of each run.

use std::time::Instant;

use spherebot_plant::{Scenario, SolverSettings};

fn run(sc: &Scenario) -> (Vec<[f64; 7]>, f64, u64) {
    let mut rows = Vec::new();
    let t0 = Instant::now();
    let s = sc
        .run(|_, o| rows.push([o.x, o.y, o.heading, o.lean, o.spin, o.swing, o.tilt]), |_| {})
        .expect("scenario runs");
    (rows, t0.elapsed().as_secs_f64(), s.internal_steps)
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "paper-fig3".into());
    let base = Scenario::builtin(&name).expect("built-in scenario");
    let mut tight = base.clone();
    tight.solver = SolverSettings { rtol: 1e-13, atol: 1e-13, max_step: 1e-3, ..SolverSettings::default() };
    let (reference, t_ref, n_ref) = run(&tight);
    println!("reference dopri5 rtol=atol=1e-13: {t_ref:.3} s wall, {n_ref} steps");
    let mut cases: Vec<(String, SolverSettings)> = vec![("default".into(), SolverSettings::default())];
    for tol in [1e-8, 1e-9, 1e-10, 1e-11] {
        cases.push((
            format!("dopri5 tol={tol:e} "),
            SolverSettings { rtol: tol, atol: tol, ..SolverSettings::default() },
        ));
    }
    for h in [1e-3, 5e-4] {
        cases.push((format!("rk4 h={h}"), SolverSettings::rk4(h)));
    }
    for (label, s) in cases {
        let mut sc = base.clone();
        sc.solver = s;
        let (rows, t, n) = run(&sc);
        let mut worst = 0.0f64;
        let mut first_over = None;
        for (i, (a, b)) in rows.iter().zip(&reference).enumerate() {
            for k in 0..7 {
                worst = worst.max((a[k] - b[k]).abs());
            }
            if worst > 1e-6 && first_over.is_none() {
                first_over = Some(i as f64 * base.output_interval);
            }
        }
        let over = first_over.map(|t| format!(", above 1e-6 from t = {t:.2} s")).unwrap_or_default();
        println!("{label:40}: max error {worst:.3e}{over}, {t:.4} s wall, {n} internal steps");
    }
}
