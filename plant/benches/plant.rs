//! Benchmarks of the plant: one derivative evaluation, one RK4 step (1 ms),
//! the paper-fig3 scenario (10 s simulated) with RK4 at 1 ms and with the
//! default adaptive settings. After criterion's measurements a plain timing
//! loop prints the simulated-to-wall-clock ratios and checks them against the
//! targets (derivative < 300 ns; fig3 at 1 ms RK4 < 15 ms; adaptive ≤ 2× that).
//!
//! `cargo bench -p spherebot-plant`

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use spherebot_plant::{Inputs, Model, Params, Plant, Scenario, SolverSettings};

fn fig3(solver: Option<SolverSettings>) -> Scenario {
    let mut sc = Scenario::builtin("paper-fig3").expect("built-in scenario");
    if let Some(s) = solver {
        sc.solver = s;
    }
    sc
}

fn run_fig3(sc: &Scenario) -> u64 {
    let mut rows = 0u64;
    let summary = sc.run(|_, o| rows += black_box(o).x.is_finite() as u64, |_| {}).expect("fig3 runs");
    black_box(rows);
    summary.internal_steps
}

/// A state away from any special configuration.
fn sample_state() -> [f64; 12] {
    [0.1, -0.2, 0.6, 1.0, 0.3, 0.4, -0.5, 0.7, 2.0, -0.4, 1.1, -0.9]
}

fn benches(c: &mut Criterion) {
    let model = Model::new(Params::default());
    let y = sample_state();
    let inp = Inputs::new(1.0, 0.3);
    c.bench_function("derivative", |b| b.iter(|| model.derivative(black_box(&y), black_box(inp))));

    let mut plant = Plant::new(Params::default(), fig3(None).initial, SolverSettings::rk4(1e-3)).unwrap();
    let start = plant.snapshot();
    c.bench_function("rk4_step_1ms", |b| {
        b.iter(|| {
            plant.restore(&start).unwrap();
            plant.step(black_box(1e-3), inp).unwrap()
        })
    });

    let mut g = c.benchmark_group("paper-fig3-10s");
    g.sample_size(10).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_millis(500));
    let sc_rk4 = fig3(Some(SolverSettings::rk4(1e-3)));
    g.bench_function("rk4_1ms", |b| b.iter(|| run_fig3(&sc_rk4)));
    let sc_default = fig3(None);
    g.bench_function("default_dopri5", |b| b.iter(|| run_fig3(&sc_default)));
    g.finish();
}

/// Median wall time of `reps` calls of `f`.
fn median_time(reps: usize, mut f: impl FnMut()) -> Duration {
    let mut ts: Vec<Duration> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed()
        })
        .collect();
    ts.sort();
    ts[reps / 2]
}

fn ratios() {
    let model = Model::new(Params::default());
    let y = sample_state();
    let inp = Inputs::new(1.0, 0.3);
    let n = 200_000;
    let d = median_time(7, || {
        for _ in 0..n {
            black_box(model.derivative(black_box(&y), black_box(inp)).unwrap());
        }
    }) / n;

    let mut plant = Plant::new(Params::default(), fig3(None).initial, SolverSettings::rk4(1e-3)).unwrap();
    let steps = 10_000;
    let step = median_time(5, || {
        let mut p = plant.clone();
        for _ in 0..steps {
            p.step(1e-3, Inputs::new(1.0, 0.0)).unwrap();
        }
        black_box(p.state());
    }) / steps;
    plant.step(1e-3, inp).unwrap();

    let sc_rk4 = fig3(Some(SolverSettings::rk4(1e-3)));
    let sc_default = fig3(None);
    let mut steps_rk4 = 0;
    let mut steps_default = 0;
    let t_rk4 = median_time(9, || steps_rk4 = run_fig3(&sc_rk4));
    let t_default = median_time(9, || steps_default = run_fig3(&sc_default));

    let ratio = |t: Duration, sim: f64| sim / t.as_secs_f64();
    println!();
    println!("spherebot-plant timings (median of repeated runs):");
    println!("  derivative evaluation          {:>10.1} ns   (target < 300 ns)", d.as_secs_f64() * 1e9);
    println!("  RK4 step of 1 ms (4 derivs)    {:>10.1} ns   -> {:>8.0}x real time", step.as_secs_f64() * 1e9, ratio(step, 1e-3));
    println!(
        "  paper-fig3 10 s, RK4 1 ms      {:>10.3} ms   -> {:>8.0}x real time, {} internal steps   (target < 15 ms)",
        t_rk4.as_secs_f64() * 1e3,
        ratio(t_rk4, 10.0),
        steps_rk4
    );
    println!(
        "  paper-fig3 10 s, default dopri5 {:>9.3} ms   -> {:>8.0}x real time, {} internal steps   (target <= 2x RK4: {:.2}x)",
        t_default.as_secs_f64() * 1e3,
        ratio(t_default, 10.0),
        steps_default,
        t_default.as_secs_f64() / t_rk4.as_secs_f64()
    );
    let ok = d.as_nanos() < 300 && t_rk4 < Duration::from_millis(15) && t_default <= 2 * t_rk4;
    println!("  targets {}", if ok { "met" } else { "NOT met" });
}

fn main() {
    let test_mode = std::env::args().any(|a| a == "--test");
    let mut c = Criterion::default().configure_from_args();
    benches(&mut c);
    c.final_summary();
    if !test_mode {
        ratios();
    }
}
