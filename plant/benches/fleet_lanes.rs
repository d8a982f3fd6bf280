//! A fleet of 1000 robots on RK4 at 1 ms: the scalar `Fleet` (one
//! `Plant::step` + `Plant::outputs` per robot, the baseline) against the
//! `LaneFleet` (blocks of four robots on lanes) on the AVX2 path and on the
//! portable one, and on the AVX2 path without the factor shared between a
//! step's outputs and the next step's first derivative ("unshared") and
//! with every contact check evaluating outputs of its own ("apart"), in
//! the same run, on a pool of 2 threads and of 1. The
//! variants are timed in interleaved rounds (so a load change on a shared
//! machine hits them alike); each round steps every variant `STEPS` times
//! and the best round of each counts. Prints robot-steps per second and the
//! ratios to the scalar fleet on the same pool.
//!
//! `cargo bench -p spherebot-plant --bench fleet_lanes`

use std::time::Instant;

use spherebot_plant::chartfree::lanes::{available_paths, SimdPath};
use spherebot_plant::{pool, Fleet, Inputs, LaneFleet, Plant, Scenario, SolverSettings};

const ROBOTS: usize = 1000;
const STEPS: usize = 200;
const ROUNDS: usize = 7;

fn plants() -> Vec<Plant> {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    (0..ROBOTS)
        .map(|i| {
            let mut p = sc.params;
            p.m_pendulum *= 1.0 + 0.2 * ((i * 7 % 13) as f64 / 13.0);
            p.I_shell *= 1.0 + 0.1 * ((i * 5 % 11) as f64 / 11.0);
            let mut init = sc.initial;
            init.lean0 += 0.001 * i as f64;
            init.heading0 = 0.01 * i as f64;
            Plant::new(p, init, SolverSettings::rk4(1e-3)).expect("plant")
        })
        .collect()
}

fn torque(i: usize, k: usize) -> Inputs {
    Inputs::new(0.5 + 0.1 * ((i * 7 + k) as f64 * 0.01).sin(), 0.1 * ((i + 3 * k) as f64 * 0.02).cos())
}

enum Variant {
    Scalar(Fleet),
    Lanes(LaneFleet),
}

impl Variant {
    fn run(&mut self, k0: usize) -> f64 {
        let start = Instant::now();
        for k in k0..k0 + STEPS {
            let states = match self {
                Variant::Scalar(f) => f.step_with(1e-3, ROBOTS, |i| torque(i, k)),
                Variant::Lanes(f) => f.step_with(1e-3, ROBOTS, |i| torque(i, k)),
            }
            .expect("sizes");
            assert!(states[ROBOTS - 1].result.is_ok());
        }
        (ROBOTS * STEPS) as f64 / start.elapsed().as_secs_f64()
    }
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is read.
    let ps = plants();
    println!("fleet of {ROBOTS} robots, RK4 at 1 ms, best of {ROUNDS} interleaved rounds of {STEPS} steps");
    println!("{:>8} {:>24} {:>16} {:>10}", "threads", "variant", "robot-steps/s", "vs scalar");
    for threads in [2, 1] {
        let p = pool(threads).expect("a pool");
        let mut variants: Vec<(String, Variant)> =
            vec![("scalar Fleet".into(), Variant::Scalar(Fleet::new(ps.clone()).on(Some(p.clone()))))];
        for path in [SimdPath::Avx2, SimdPath::Portable] {
            if !available_paths().contains(&path) {
                continue;
            }
            let f = LaneFleet::new(ps.clone()).expect("RK4 plants").with_path(path).on(Some(p.clone()));
            variants.push((format!("LaneFleet {path:?}"), Variant::Lanes(f)));
        }
        // The same AVX2 fleet with each step's first derivative evaluated
        // afresh, not from the factor of the last outputs at that state
        // ("unshared"), and with every contact check evaluating outputs of
        // its own, not reading the outputs the step ends with ("apart").
        if available_paths().contains(&SimdPath::Avx2) {
            for (name, share, end) in [("unshared", false, true), ("apart", true, false)] {
                let f = LaneFleet::new(ps.clone())
                    .expect("RK4 plants")
                    .with_path(SimdPath::Avx2)
                    .sharing_factor(share)
                    .contact_from_end(end)
                    .on(Some(p.clone()));
                variants.push((format!("LaneFleet Avx2 {name}"), Variant::Lanes(f)));
            }
        }
        let mut best = vec![0.0f64; variants.len()];
        let mut k = 0;
        for round in 0..=ROUNDS {
            for (b, (_, v)) in best.iter_mut().zip(variants.iter_mut()) {
                let r = v.run(k);
                // Round 0 warms up (threads, caches) and does not count.
                if round > 0 {
                    *b = b.max(r);
                }
            }
            k += STEPS;
        }
        for ((name, _), b) in variants.iter().zip(&best) {
            println!("{threads:>8} {name:>24} {b:>16.0} {:>10.2}", b / best[0]);
        }
    }
}
