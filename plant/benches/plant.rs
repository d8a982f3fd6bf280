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

/// Fastest and median wall time of `reps` calls of `f` (the fastest is the
/// best estimate of the uncontended cost on a shared machine).
fn timed(reps: usize, mut f: impl FnMut()) -> (Duration, Duration) {
    let mut ts: Vec<Duration> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed()
        })
        .collect();
    ts.sort();
    (ts[0], ts[reps / 2])
}

fn ratios() {
    let model = Model::new(Params::default());
    let y = sample_state();
    let inp = Inputs::new(1.0, 0.3);
    let n = 200_000u32;
    let (d_min, d_med) = timed(9, || {
        for _ in 0..n {
            black_box(model.derivative(black_box(&y), black_box(inp)).unwrap());
        }
    });
    let (d_min, d_med) = (d_min / n, d_med / n);

    let plant = Plant::new(Params::default(), fig3(None).initial, SolverSettings::rk4(1e-3)).unwrap();
    let steps = 10_000u32;
    let (s_min, s_med) = timed(7, || {
        let mut p = plant.clone();
        for _ in 0..steps {
            p.step(1e-3, Inputs::new(1.0, 0.0)).unwrap();
        }
        black_box(p.state());
    });
    let (s_min, s_med) = (s_min / steps, s_med / steps);

    let sc_rk4 = fig3(Some(SolverSettings::rk4(1e-3)));
    let sc_default = fig3(None);
    let mut steps_rk4 = 0;
    let mut steps_default = 0;
    let (r_min, r_med) = timed(15, || steps_rk4 = run_fig3(&sc_rk4));
    let (a_min, a_med) = timed(15, || steps_default = run_fig3(&sc_default));

    let ns = |t: Duration| t.as_secs_f64() * 1e9;
    let ms = |t: Duration| t.as_secs_f64() * 1e3;
    let ratio = |t: Duration, sim: f64| sim / t.as_secs_f64();
    println!();
    println!("spherebot-plant timings (fastest / median of repeated runs), simulated : wall clock from the fastest:");
    println!(
        "  derivative evaluation           {:>9.1} / {:>9.1} ns                                  (target < 300 ns)",
        ns(d_min),
        ns(d_med)
    );
    println!(
        "  RK4 step of 1 ms                {:>9.1} / {:>9.1} ns   {:>6.0}x real time",
        ns(s_min),
        ns(s_med),
        ratio(s_min, 1e-3)
    );
    println!(
        "  paper-fig3 10 s, RK4 1 ms       {:>9.3} / {:>9.3} ms   {:>6.0}x real time, {steps_rk4} steps   (target < 15 ms)",
        ms(r_min),
        ms(r_med),
        ratio(r_min, 10.0)
    );
    println!(
        "  paper-fig3 10 s, default dopri5 {:>9.3} / {:>9.3} ms   {:>6.0}x real time, {steps_default} steps   (target <= 2x RK4; is {:.2}x)",
        ms(a_min),
        ms(a_med),
        ratio(a_min, 10.0),
        a_min.as_secs_f64() / r_min.as_secs_f64()
    );
    let ok = d_min.as_nanos() < 300 && r_min < Duration::from_millis(15) && a_min <= 2 * r_min;
    println!("  targets (fastest times): {}", if ok { "met" } else { "NOT met" });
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
