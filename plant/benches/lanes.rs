//! Four robots' chart-free derivatives on lanes (`chartfree::lanes`, AVX2
//! and the portable path) against four scalar `QuatModel::derivative`
//! calls, in the same run; the same for the derivative with every output.
//! After criterion's measurements a plain interleaved timing loop prints
//! the ratios (scalar ×4 / lanes), and the operation count of one scalar
//! derivative (`chartfree::opcount`).
//!
//! `cargo bench -p spherebot-plant --bench lanes`

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use spherebot_plant::chartfree::lanes::{
    available_paths, derivative_and_outputs_lanes_on, derivative_lanes_on, F64x4, LaneModel, Lanes, SimdPath,
};
use spherebot_plant::chartfree::model::{from_chart, QState};
use spherebot_plant::chartfree::opcount::{derivative_and_outputs_ops, derivative_ops};
use spherebot_plant::chartfree::QuatModel;
use spherebot_plant::{Inputs, Params};

/// Four robots: different parameters, states and torques, away from any
/// special configuration.
fn fleet() -> ([QuatModel; 4], [QState; 4], [Inputs; 4]) {
    let base = [0.1, -0.2, 0.6, 1.0, 0.3, 0.4, -0.5, 0.7, 2.0, -0.4, 1.1, -0.9];
    let models = std::array::from_fn(|i| {
        let mut p = Params::default();
        p.m_pendulum *= 1.0 + 0.1 * i as f64;
        p.I_shell *= 1.0 + 0.05 * i as f64;
        p.validate().expect("valid parameters");
        QuatModel::new(p)
    });
    let y = std::array::from_fn(|i| {
        let mut c = base;
        for (k, v) in c.iter_mut().enumerate() {
            *v += 0.03 * (i * k) as f64;
        }
        from_chart(&c)
    });
    let u = std::array::from_fn(|i| Inputs::new(1.0 - 0.2 * i as f64, 0.3 + 0.1 * i as f64));
    (models, y, u)
}

fn packed(y: &[QState; 4], u: &[Inputs; 4]) -> ([F64x4; 13], [F64x4; 2]) {
    (Lanes::pack(y), Lanes::pack(&u.map(|u| [u.tau_drive, u.tau_steer])))
}

fn name(p: SimdPath) -> &'static str {
    match p {
        SimdPath::Avx2 => "lanes_avx2",
        SimdPath::Portable => "lanes_portable",
    }
}

fn benches(c: &mut Criterion) {
    let (models, y, u) = fleet();
    let lm = LaneModel::from_models(&models);
    let (yl, ul) = packed(&y, &u);
    let mut g = c.benchmark_group("derivative_x4");
    g.bench_function("scalar_x4", |b| {
        b.iter(|| {
            let (m, y, u) = black_box((&models, &y, &u));
            [0, 1, 2, 3].map(|i| m[i].derivative(&y[i], u[i]))
        })
    });
    for p in available_paths() {
        g.bench_function(name(p), |b| {
            b.iter(|| derivative_lanes_on(p, black_box(&lm), black_box(&yl), black_box(&ul)))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("derivative_and_outputs_x4");
    g.bench_function("scalar_x4", |b| {
        b.iter(|| {
            let (m, y, u) = black_box((&models, &y, &u));
            [0, 1, 2, 3].map(|i| m[i].derivative_and_outputs(&y[i], u[i]))
        })
    });
    for p in available_paths() {
        g.bench_function(name(p), |b| {
            b.iter(|| derivative_and_outputs_lanes_on(p, black_box(&lm), black_box(&yl), black_box(&ul)))
        });
    }
    g.finish();
}

/// Time per call of `f` over `n` calls.
fn per_call(n: u32, mut f: impl FnMut()) -> Duration {
    let t0 = Instant::now();
    for _ in 0..n {
        f();
    }
    t0.elapsed() / n
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// Interleaved rounds of scalar ×4 and each lane path; median per call and
/// the ratio scalar ×4 / lanes (above 1: the lanes are faster).
fn ratios() {
    let (models, y, u) = fleet();
    let lm = LaneModel::from_models(&models);
    let (yl, ul) = packed(&y, &u);
    let paths = available_paths();
    let n = 20_000;
    for outputs in [false, true] {
        let mut scalar = Vec::new();
        let mut lanes: Vec<Vec<Duration>> = vec![Vec::new(); paths.len()];
        for _ in 0..21 {
            scalar.push(per_call(n, || {
                let (m, y, u) = black_box((&models, &y, &u));
                if outputs {
                    let _ = black_box([0, 1, 2, 3].map(|i| m[i].derivative_and_outputs(&y[i], u[i])));
                } else {
                    let _ = black_box([0, 1, 2, 3].map(|i| m[i].derivative(&y[i], u[i])));
                }
            }));
            for (k, &p) in paths.iter().enumerate() {
                lanes[k].push(per_call(n, || {
                    if outputs {
                        black_box(derivative_and_outputs_lanes_on(p, black_box(&lm), black_box(&yl), black_box(&ul)));
                    } else {
                        black_box(derivative_lanes_on(p, black_box(&lm), black_box(&yl), black_box(&ul)));
                    }
                }));
            }
        }
        let what = if outputs { "derivative and outputs" } else { "derivative" };
        let s = median(scalar);
        print!("{what}, 4 robots (median of 21 interleaved rounds of {n}): scalar x4 {:.1} ns", s.as_secs_f64() * 1e9);
        for (k, &p) in paths.iter().enumerate() {
            let l = median(lanes[k].clone());
            print!("; {} {:.1} ns (ratio {:.2})", name(p), l.as_secs_f64() * 1e9, s.as_secs_f64() / l.as_secs_f64());
        }
        println!();
    }
    let (d, o) = (derivative_ops(&models[0], &y[0], u[0]), derivative_and_outputs_ops(&models[0], &y[0], u[0]));
    println!(
        "operations of one scalar derivative: {d:?} ({} flops); with every output: {o:?} ({} flops)",
        d.flops(),
        o.flops()
    );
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
