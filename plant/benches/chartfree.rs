//! The singularity-free derivative beside today's Euler-angle
//! `Model::derivative`, in the same run, and the internal step counts of
//! dopri5 through the pole (steer-from-rest: tau_steer = 1 N·m, 10 s,
//! rtol = atol = 1e-10). After criterion's measurements a plain interleaved
//! timing loop prints the ratios (new / old), and paper-fig3 (10 s, outputs
//! every 10 ms) with both formulations, the Euler-output tracking included.
//!
//! `cargo bench -p spherebot-plant --bench chartfree`

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use spherebot_plant::chartfree::model::{from_chart, from_initial, QState, IQ, IW};
use spherebot_plant::chartfree::ode::{self, Dense, Dopri5, Dopri5Memory};
use spherebot_plant::chartfree::{EulerTracker, HeldInputs, QuatModel};
use spherebot_plant::dynamics::HeldOracle;
use spherebot_plant::{InitialConditions, Inputs, Model, Params, Scenario, SolverSettings};

/// The state of today's bench (`benches/plant.rs`), away from any special configuration.
fn sample_state() -> [f64; 12] {
    [0.1, -0.2, 0.6, 1.0, 0.3, 0.4, -0.5, 0.7, 2.0, -0.4, 1.1, -0.9]
}

fn benches(c: &mut Criterion) {
    let old = Model::new(Params::default());
    let new = QuatModel::new(Params::default());
    let y = sample_state();
    let yq = from_chart(&y);
    let inp = Inputs::new(1.0, 0.3);
    let mut g = c.benchmark_group("derivative");
    g.bench_function("euler_angles", |b| b.iter(|| old.derivative(black_box(&y), black_box(inp))));
    g.bench_function("chart_free", |b| b.iter(|| new.derivative(black_box(&yq), black_box(inp))));
    g.finish();
}

fn timed(reps: usize, mut f: impl FnMut()) -> Vec<Duration> {
    (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed()
        })
        .collect()
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// Run the chart-free model as a scenario does: steps of `dt_out`, the
/// tracker on every internal step, every output at every row.
fn run_new(ic: &InitialConditions, inp: Inputs, t_end: f64, rk4: Option<f64>) -> (u64, f64) {
    let sys = HeldInputs::new(QuatModel::new(Params::default()), inp);
    let s = Dopri5::default();
    let mut mem = Dopri5Memory::default();
    let mut y = from_initial(ic);
    let mut tr = EulerTracker::new(ic.heading0, ic.lean0, ic.spin0);
    let mut steps = 0;
    let mut acc = 0.0;
    let n = (t_end / 0.01).round() as u64;
    for k in 0..n {
        let mut on = |d: &Dense<13>| {
            tr.advance(d.t0(), d.t1(), |t| d.eval_slice::<4>(t, IQ));
        };
        steps += match rk4 {
            None => s.integrate(&sys, &mut mem, k as f64 * 0.01, 0.01, &mut y, &mut on).unwrap(),
            Some(h) => ode::rk4(&sys, h, k as f64 * 0.01, 0.01, &mut y, &mut on).unwrap(),
        };
        let o = sys.model.outputs(&y, inp).unwrap();
        let r = tr.rates([y[IW], y[IW + 1], y[IW + 2]]);
        acc += o.energy + r[0] + tr.angles()[0];
    }
    (steps, black_box(acc))
}

/// The baseline: today's Euler-angle equations (the oracle, `HeldOracle`)
/// integrated by the same generic integrators, every output at every row.
/// (The old plant also checked the contact force at every internal step, for
/// free from dopri5's FSAL stage; this baseline does not, so it is if anything
/// faster than the old plant.)
fn run_old(rk4: Option<f64>) -> u64 {
    let sc = Scenario::builtin("paper-fig3").unwrap();
    let inp = Inputs::new(1.0, 0.0);
    let sys = HeldOracle { model: Model::new(Params::default()), inputs: inp };
    let s = Dopri5::default();
    let mut mem = Dopri5Memory::default();
    let mut y = sc.initial.state().to_array();
    let mut steps = 0;
    let mut acc = 0.0;
    for k in 0..1000u64 {
        steps += match rk4 {
            None => s.integrate(&sys, &mut mem, k as f64 * 0.01, 0.01, &mut y, |_| {}).unwrap(),
            Some(h) => ode::rk4(&sys, h, k as f64 * 0.01, 0.01, &mut y, |_| {}).unwrap(),
        };
        let o = sys.model.outputs(&y, inp).unwrap();
        acc += o.energy + o.heading_rate;
    }
    black_box(acc);
    steps
}

/// The plant as wired (`Scenario::run`: the chart-free state, the tracker,
/// the contact check at every internal step, every output at every row).
fn run_plant(solver: SolverSettings) -> u64 {
    let mut sc = Scenario::builtin("paper-fig3").unwrap();
    sc.solver = solver;
    let mut acc = 0.0;
    let s = sc.run(|_, o| acc += o.energy + o.heading_rate, |_| {}).unwrap();
    black_box(acc);
    s.internal_steps
}

fn steps_through_the_pole() {
    let inp = Inputs::new(0.0, 1.0);
    let sys = HeldInputs::new(QuatModel::new(Params::default()), inp);
    let s = Dopri5::with_tolerances(1e-10, 1e-10);
    let mut mem = Dopri5Memory::default();
    let ic = InitialConditions::default();
    let mut y: QState = from_initial(&ic);
    let mut tr = EulerTracker::new(0.0, 0.0, 0.0);
    let mut log: Vec<(f64, f64, bool)> = Vec::new();
    for k in 0..1000 {
        s.integrate(&sys, &mut mem, k as f64 * 0.01, 0.01, &mut y, |d| {
            let st = tr.advance(d.t0(), d.t1(), |t| d.eval_slice::<4>(t, IQ));
            log.push((d.t0(), d.h(), st.exact_pass));
        })
        .unwrap();
    }
    let passes: Vec<f64> = log.iter().filter(|l| l.2).map(|l| l.0).collect();
    println!();
    println!(
        "dopri5 through the pole, steer-from-rest (tau_steer = 1 N.m, 10 s, rtol = atol = 1e-10, outputs every 10 ms): \
         {} accepted, {} rejected internal steps; {} steps with an exact pass",
        mem.accepted,
        mem.rejected,
        passes.len()
    );
    for tp in passes {
        let near: Vec<&(f64, f64, bool)> = log.iter().filter(|l| (l.0 - tp).abs() <= 0.05).collect();
        let hmin = near.iter().map(|l| l.1).fold(f64::INFINITY, f64::min);
        println!("  pass at t = {tp:.4} s: {} steps within +-50 ms, smallest step {hmin:.2e} s", near.len());
    }
}

fn ratios() {
    let old = Model::new(Params::default());
    let new = QuatModel::new(Params::default());
    let y = sample_state();
    let yq = from_chart(&y);
    let inp = Inputs::new(1.0, 0.3);
    let n = 200_000u32;
    let mut t_old = Vec::new();
    let mut t_new = Vec::new();
    for _ in 0..15 {
        t_old.extend(timed(1, || {
            for _ in 0..n {
                black_box(old.derivative(black_box(&y), black_box(inp)).unwrap());
            }
        }));
        t_new.extend(timed(1, || {
            for _ in 0..n {
                black_box(new.derivative(black_box(&yq), black_box(inp)).unwrap());
            }
        }));
    }
    let (mo, mn) = (median(t_old.clone()) / n, median(t_new.clone()) / n);
    let (fo, fnn) = (*t_old.iter().min().unwrap() / n, *t_new.iter().min().unwrap() / n);
    println!(
        "derivative (median / fastest of 15 interleaved batches of {n}): Euler angles {:.1} / {:.1} ns, \
         chart-free {:.1} / {:.1} ns; ratio chart-free / Euler angles {:.3} (median), {:.3} (fastest)",
        mo.as_secs_f64() * 1e9,
        fo.as_secs_f64() * 1e9,
        mn.as_secs_f64() * 1e9,
        fnn.as_secs_f64() * 1e9,
        mn.as_secs_f64() / mo.as_secs_f64(),
        fnn.as_secs_f64() / fo.as_secs_f64()
    );

    let ic = InitialConditions { lean0: std::f64::consts::FRAC_PI_4, ..Default::default() };
    let fig3 = Inputs::new(1.0, 0.0);
    for (label, rk4) in [("default dopri5", None), ("RK4 1 ms", Some(1e-3))] {
        let mut so = 0;
        let mut sn = 0;
        let mut sp = 0;
        let mut a = Vec::new();
        let mut b = Vec::new();
        let mut c = Vec::new();
        for _ in 0..15 {
            a.extend(timed(1, || so = run_old(rk4)));
            b.extend(timed(1, || sn = run_new(&ic, fig3, 10.0, rk4).0));
            c.extend(timed(1, || sp = run_plant(rk4.map(SolverSettings::rk4).unwrap_or_default())));
        }
        let mc = median(c);
        println!(
            "paper-fig3 10 s, {label}: the Plant as wired (tracker + contact check at every internal step) {:.2} ms \
             median ({sp} steps); ratio to the Euler-angle baseline {:.3}",
            mc.as_secs_f64() * 1e3,
            mc.as_secs_f64() / median(a.clone()).as_secs_f64()
        );
        let (fa, fb) = (*a.iter().min().unwrap(), *b.iter().min().unwrap());
        let (ma, mb) = (median(a), median(b));
        println!(
            "paper-fig3 10 s, {label} (median / fastest of 15 interleaved runs): Euler angles {:.2} / {:.2} ms ({so} steps), \
             chart-free with Euler tracking {:.2} / {:.2} ms ({sn} steps); ratio {:.3} (median), {:.3} (fastest)",
            ma.as_secs_f64() * 1e3,
            fa.as_secs_f64() * 1e3,
            mb.as_secs_f64() * 1e3,
            fb.as_secs_f64() * 1e3,
            mb.as_secs_f64() / ma.as_secs_f64(),
            fb.as_secs_f64() / fa.as_secs_f64()
        );
    }
    steps_through_the_pole();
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
