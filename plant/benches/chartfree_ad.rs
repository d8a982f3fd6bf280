//! Exact derivatives of the chart-free model against their baselines, in
//! the same run:
//!
//! * the generic f64 derivative against the f64-only code it replaced
//!   (`base/model.rs`, a verbatim copy of the old module): before / after;
//! * one directional-derivative column (`Dual<1>`) against one derivative
//!   evaluation (target ≤ 3×), for ẏ alone and for (ẏ, outputs);
//! * the full Jacobian by AD (one `Dual<15>` pass) against central
//!   differences (2 evaluations per state and input: 30), for ẏ alone and
//!   for (ẏ, outputs).
//!
//! After criterion's measurements a plain interleaved loop prints the ratios.
//!
//! `cargo bench -p spherebot-plant --bench chartfree_ad`

#![allow(clippy::needless_range_loop)] // row/column loops over matrices read as the formulas

#[path = "base/model.rs"]
mod base;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use spherebot_plant::chartfree::dual::Dual;
use spherebot_plant::chartfree::model::{from_chart, QState, N_OUTPUTS, N_QSTATES};
use spherebot_plant::chartfree::QuatModel;
use spherebot_plant::{Inputs, Params};

/// The state of `benches/plant.rs` and `benches/chartfree.rs`.
fn sample() -> (QState, Inputs) {
    (from_chart(&[0.1, -0.2, 0.6, 1.0, 0.3, 0.4, -0.5, 0.7, 2.0, -0.4, 1.1, -0.9]), Inputs::new(1.0, 0.3))
}

const DIRS: usize = N_QSTATES + 2;

/// ∂ẏ/∂(y, u) by one Dual<15> pass.
fn ad_jacobian_derivative(m: &QuatModel, y: &QState, u: Inputs) -> [[f64; DIRS]; N_QSTATES] {
    let mut ys = [Dual::<DIRS>::new(0.0, [0.0; DIRS]); N_QSTATES];
    for i in 0..N_QSTATES {
        ys[i] = Dual::variable(y[i], i);
    }
    let us = [Dual::variable(u.tau_drive, N_QSTATES), Dual::variable(u.tau_steer, N_QSTATES + 1)];
    m.derivative_dual(&ys, &us).unwrap().map(|v| v.eps)
}

/// ∂ẏ/∂(y, u) by central differences: 30 derivative evaluations.
fn fd_jacobian_derivative(m: &QuatModel, y: &QState, u: Inputs) -> [[f64; DIRS]; N_QSTATES] {
    let mut j = [[0.0; DIRS]; N_QSTATES];
    for c in 0..DIRS {
        let at = |s: f64| {
            let (mut yy, mut uu) = (*y, u);
            match c {
                c if c < N_QSTATES => yy[c] += s,
                13 => uu.tau_drive += s,
                _ => uu.tau_steer += s,
            }
            m.derivative(&yy, uu).unwrap()
        };
        let t = 1e-6;
        let (p, q) = (at(t), at(-t));
        for i in 0..N_QSTATES {
            j[i][c] = (p[i] - q[i]) / (2.0 * t);
        }
    }
    j
}

/// ∂(ẏ, outputs)/∂(y, u) by central differences: 30 evaluations of both.
fn fd_jacobian_all(m: &QuatModel, y: &QState, u: Inputs) -> [[f64; DIRS]; N_QSTATES + N_OUTPUTS] {
    let mut j = [[0.0; DIRS]; N_QSTATES + N_OUTPUTS];
    for c in 0..DIRS {
        let at = |s: f64| {
            let (mut yy, mut uu) = (*y, u);
            match c {
                c if c < N_QSTATES => yy[c] += s,
                13 => uu.tau_drive += s,
                _ => uu.tau_steer += s,
            }
            let (a, b) = m.derivative_and_outputs(&yy, uu).unwrap();
            (a, b.to_array())
        };
        let t = 1e-6;
        let (p, q) = (at(t), at(-t));
        for i in 0..N_QSTATES {
            j[i][c] = (p.0[i] - q.0[i]) / (2.0 * t);
        }
        for i in 0..N_OUTPUTS {
            j[N_QSTATES + i][c] = (p.1[i] - q.1[i]) / (2.0 * t);
        }
    }
    j
}

fn benches(c: &mut Criterion) {
    let p = Params::default();
    let (m, old) = (QuatModel::new(p), base::QuatModel::new(p));
    let (y, u) = sample();
    let dy: QState = std::array::from_fn(|i| 0.1 * i as f64 - 0.6);
    let du = [0.5, -0.25];
    let mut g = c.benchmark_group("chartfree_ad");
    g.bench_function("derivative_f64_only_base", |b| b.iter(|| old.derivative(black_box(&y), black_box(u))));
    g.bench_function("derivative_generic_f64", |b| b.iter(|| m.derivative(black_box(&y), black_box(u))));
    g.bench_function("derivative_jvp_dual1", |b| {
        b.iter(|| m.derivative_jvp(black_box(&y), black_box(u), black_box(&dy), black_box(&du)))
    });
    g.bench_function("derivative_and_outputs", |b| b.iter(|| m.derivative_and_outputs(black_box(&y), black_box(u))));
    g.bench_function("jvp_with_outputs_dual1", |b| {
        b.iter(|| m.jvp(black_box(&y), black_box(u), black_box(&dy), black_box(&du)))
    });
    g.bench_function("jacobian_derivative_ad_dual15", |b| {
        b.iter(|| ad_jacobian_derivative(&m, black_box(&y), black_box(u)))
    });
    g.bench_function("jacobian_derivative_central_differences", |b| {
        b.iter(|| fd_jacobian_derivative(&m, black_box(&y), black_box(u)))
    });
    g.bench_function("jacobians_all_ad_dual15", |b| b.iter(|| m.jacobians(black_box(&y), black_box(u))));
    g.bench_function("jacobians_all_central_differences", |b| {
        b.iter(|| fd_jacobian_all(&m, black_box(&y), black_box(u)))
    });
    g.bench_function("linearize", |b| b.iter(|| m.linearize(black_box(&y), black_box(u))));
    g.finish();
}

/// Per-call time of `f`: the median and the fastest of `reps` batches of
/// `n`, interleaved with the others by the caller.
fn batch(n: u32, mut f: impl FnMut()) -> Duration {
    let t0 = Instant::now();
    for _ in 0..n {
        f();
    }
    t0.elapsed() / n
}

fn stats(mut v: Vec<Duration>) -> (f64, f64) {
    v.sort();
    (v[v.len() / 2].as_secs_f64() * 1e9, v[0].as_secs_f64() * 1e9)
}

fn ratios() {
    let p = Params::default();
    let (m, old) = (QuatModel::new(p), base::QuatModel::new(p));
    let (y, u) = sample();
    let dy: QState = std::array::from_fn(|i| 0.1 * i as f64 - 0.6);
    let du = [0.5, -0.25];
    // The comparison is only meaningful if both give the same numbers.
    assert_eq!(m.derivative(&y, u).unwrap(), old.derivative(&y, u).unwrap());
    let names = [
        "derivative, f64-only base (before)",
        "derivative, generic f64 (after)",
        "derivative_jvp (Dual<1>)",
        "derivative_and_outputs",
        "jvp with outputs (Dual<1>)",
        "Jacobian of the derivative, AD (Dual<15>)",
        "Jacobian of the derivative, central differences (30 evaluations)",
        "all Jacobians, AD (Dual<15>)",
        "all Jacobians, central differences (30 evaluations)",
    ];
    let mut t: Vec<Vec<Duration>> = vec![Vec::new(); names.len()];
    for _ in 0..15 {
        t[0].push(batch(100_000, || {
            black_box(old.derivative(black_box(&y), black_box(u)).unwrap());
        }));
        t[1].push(batch(100_000, || {
            black_box(m.derivative(black_box(&y), black_box(u)).unwrap());
        }));
        t[2].push(batch(50_000, || {
            black_box(m.derivative_jvp(black_box(&y), black_box(u), black_box(&dy), black_box(&du)).unwrap());
        }));
        t[3].push(batch(50_000, || {
            black_box(m.derivative_and_outputs(black_box(&y), black_box(u)).unwrap());
        }));
        t[4].push(batch(50_000, || {
            black_box(m.jvp(black_box(&y), black_box(u), black_box(&dy), black_box(&du)).unwrap());
        }));
        t[5].push(batch(10_000, || {
            black_box(ad_jacobian_derivative(&m, black_box(&y), black_box(u)));
        }));
        t[6].push(batch(5_000, || {
            black_box(fd_jacobian_derivative(&m, black_box(&y), black_box(u)));
        }));
        t[7].push(batch(10_000, || {
            black_box(m.jacobians(black_box(&y), black_box(u)).unwrap());
        }));
        t[8].push(batch(5_000, || {
            black_box(fd_jacobian_all(&m, black_box(&y), black_box(u)));
        }));
    }
    let s: Vec<(f64, f64)> = t.into_iter().map(stats).collect();
    println!();
    println!("per call, median / fastest of 15 interleaved batches:");
    for (n, (md, fa)) in names.iter().zip(&s) {
        println!("  {n:<68} {md:>9.1} / {fa:>9.1} ns");
    }
    let r = |a: usize, b: usize| (s[a].0 / s[b].0, s[a].1 / s[b].1);
    let show = |label: &str, (x, y): (f64, f64)| println!("  {label:<68} {x:>9.3} / {y:>9.3}");
    println!("ratios (median / fastest):");
    show("generic f64 derivative / f64-only base (after / before)", r(1, 0));
    show("one column, derivative_jvp / derivative (target <= 3)", r(2, 1));
    show("one column with outputs, jvp / derivative_and_outputs (target <= 3)", r(4, 3));
    show("Jacobian of the derivative, AD / central differences (target < 1)", r(5, 6));
    show("all Jacobians, AD / central differences (target < 1)", r(7, 8));
    show("Jacobian of the derivative by AD, in derivative evaluations", r(5, 1));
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
