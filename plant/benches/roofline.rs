//! The roofline of issue 19: the floating-point operations of one
//! chart-free derivative and of one RK4 robot-step, the machine's peak, and
//! the fraction of it that the scalar paths and the fleets reach, all in
//! one run.
//!
//! - Operations: `chartfree::opcount` runs the very equations on a counting
//!   scalar (one derivative; one derivative with every output). An RK4
//!   robot-step at 1 ms (`Plant::step` + `Plant::outputs`, which is what a
//!   fleet robot does) evaluates 5 derivatives (the one at the start of the
//!   call, the stages 2–4, the one at the sub-step's end for the
//!   interpolant) and 2 derivatives with outputs (the contact check at the
//!   sub-step's end, the outputs); the stage sums, the quaternion projection
//!   and the contact interpolant add `STAGE_FLOPS` (counted from the code of
//!   `fleet::lanes::rk4_block`, below); the Euler tracker (scalar, per
//!   lane) is not counted. The lane fleet takes the first of the 5
//!   derivatives from the factor of the last outputs, taken at the same
//!   state (`opcount::shared_derivative_ops`), and the contact check from
//!   the outputs the step ends with wherever the interpolant gives the end
//!   state exactly (the share it did so in the timed run is printed and
//!   counted), so its count is smaller.
//! - Peak: cores × f64 lanes (4 with AVX2, else 2) × 2 (an FMA is two
//!   operations) × the clock from /proc/cpuinfo ("cpu MHz", the first
//!   core). The physics uses no FMA (bit-identity with the scalar code), so
//!   the no-FMA peak, half of it, is printed beside it.
//! - Rates: best of interleaved rounds. The scalar derivative and the
//!   scalar `Plant` step run on one thread (against one core's peak); the
//!   fleets of 1000 robots on a pool of every core (against the machine's).
//!
//! `cargo bench -p spherebot-plant --bench roofline`; its binary with
//! `--derivatives N` only evaluates N derivatives, and with
//! `--fleet-steps N [--unshared | --apart | --scalar]` only steps a lane
//! fleet (without the shared factor, or with every contact check apart) or
//! the scalar fleet N times on one thread (for cachegrind's counts).

use std::hint::black_box;
use std::time::Instant;

use spherebot_plant::chartfree::dual::Scalar;
use spherebot_plant::chartfree::model::{from_initial, N_QSTATES};
use spherebot_plant::chartfree::opcount::{derivative_and_outputs_ops, derivative_ops, shared_derivative_ops};
use spherebot_plant::chartfree::{lanes, QuatModel};
use spherebot_plant::{pool, Fleet, Inputs, LaneFleet, Plant, Scenario, SolverSettings};

/// Flops of an RK4 sub-step outside the derivatives, per robot (from
/// `fleet::lanes::rk4_block`, `axpy`, `project`): the stage sums
/// y + h·Σcₖkₖ cost 2K + 2 per component (K products and K sums into the
/// accumulator, one product by h, one sum), K = 1 for the three stages and
/// K = 4 for the new state; the projection 4 products and 3 sums for |q|²,
/// one quotient, 8 products; the contact interpolant 14 per component
/// (3 for its coefficients, 11 for the nested polynomial), 3 for θ and 1 − θ.
const STAGE_FLOPS: u64 = (3 * 4 + 10) * N_QSTATES as u64 + (7 + 1 + 8) + 14 * N_QSTATES as u64 + 3;

const ROBOTS: usize = 1000;
const ROUNDS: usize = 7;

fn clock_hz() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("cpu MHz"))?;
    line.split(':').nth(1)?.trim().parse::<f64>().ok().map(|mhz| mhz * 1e6)
}

fn best(rounds: usize, mut f: impl FnMut() -> f64) -> f64 {
    f(); // warm-up
    (0..rounds).map(|_| f()).fold(f64::INFINITY, f64::min)
}

enum FleetMode {
    Lanes,
    Unshared,
    Apart,
    Scalar,
}

/// `--fleet-steps`: `n` steps of one fleet of ROBOTS robots on one thread.
/// Out of line, so that its fleet instantiations leave `main`'s timed
/// loops as they are.
#[inline(never)]
fn fleet_steps(plant: Plant, inp: Inputs, n: u64, mode: FleetMode) {
    let (plants, one) = (vec![plant; ROBOTS], Some(pool(1).expect("a pool")));
    let u = vec![inp; ROBOTS];
    match mode {
        FleetMode::Scalar => {
            let mut scalar = Fleet::new(plants).on(one);
            for _ in 0..n {
                black_box(scalar.step(1e-3, &u).expect("sizes"));
            }
        }
        FleetMode::Lanes | FleetMode::Unshared | FleetMode::Apart => {
            let share = !matches!(mode, FleetMode::Unshared);
            let end = !matches!(mode, FleetMode::Apart);
            let mut laned =
                LaneFleet::new(plants).expect("RK4 plants").sharing_factor(share).contact_from_end(end).on(one);
            for _ in 0..n {
                black_box(laned.step(1e-3, &u).expect("sizes"));
            }
        }
    }
}

fn main() {
    let sc = Scenario::builtin("paper-fig3").expect("builtin");
    let model = QuatModel::new(sc.params);
    let y = from_initial(&sc.initial);
    let inp = Inputs::new(1.0, 0.3);
    // `roofline --derivatives N`: N derivatives and nothing else, for an
    // instruction and load count (valgrind --tool=cachegrind, run with N and
    // with 0; the difference ÷ N is one derivative's).
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--derivatives") {
        let n: u64 = args.get(i + 1).and_then(|v| v.parse().ok()).expect("--derivatives N");
        for _ in 0..n {
            black_box(model.derivative(black_box(&y), black_box(inp))).ok();
        }
        return;
    }
    // `roofline --fleet-steps N [--unshared | --scalar]`: N steps of a lane
    // fleet (or of the scalar fleet) of ROBOTS robots on one thread and
    // nothing else (cachegrind: the instructions per robot-step, with and
    // without the shared factor, and of the scalar fleet).
    if let Some(i) = args.iter().position(|a| a == "--fleet-steps") {
        let n: u64 = args.get(i + 1).and_then(|v| v.parse().ok()).expect("--fleet-steps N");
        let plant = Plant::new(sc.params, sc.initial, SolverSettings::rk4(1e-3)).expect("plant");
        let mode = if args.iter().any(|a| a == "--scalar") {
            FleetMode::Scalar
        } else if args.iter().any(|a| a == "--unshared") {
            FleetMode::Unshared
        } else if args.iter().any(|a| a == "--apart") {
            FleetMode::Apart
        } else {
            FleetMode::Lanes
        };
        fleet_steps(plant, inp, n, mode);
        return;
    }
    let d = derivative_ops(&model, &y, inp);
    let o = derivative_and_outputs_ops(&model, &y, inp);
    let step_flops = 5 * d.flops() + 2 * o.flops() + STAGE_FLOPS;
    // The lane fleet takes a step's first derivative from the factor of the
    // last outputs at the same state: one derivative is the shared one.
    let sh = shared_derivative_ops(&model, &y, inp);
    println!("one derivative: {} flops ({d:?})", d.flops());
    println!("one derivative with outputs: {} flops", o.flops());
    println!(
        "one RK4 robot-step at 1 ms: 5 × {} + 2 × {} + {STAGE_FLOPS} = {step_flops} flops (and {} sqrt, {} sin_cos)",
        d.flops(),
        o.flops(),
        5 * d.sqrt + 2 * o.sqrt + 1,
        5 * d.sin_cos + 2 * o.sin_cos
    );

    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let width = if lanes::available_paths().contains(&lanes::SimdPath::Avx2) { 4 } else { 2 };
    let Some(hz) = clock_hz() else {
        println!("no clock in /proc/cpuinfo: the peak is not known here");
        return;
    };
    let core_peak = width as f64 * 2.0 * hz;
    let peak = cores as f64 * core_peak;
    println!(
        "peak: {cores} cores × {width} f64 lanes × 2 (FMA) × {:.4} GHz = {:.2} GFLOP/s ({:.2} per core); without FMA half of it",
        hz / 1e9,
        peak / 1e9,
        core_peak / 1e9
    );

    // One thread: the scalar derivative and the scalar plant step.
    let calls = 20_000;
    let t_deriv = best(ROUNDS * 3, || {
        let t0 = Instant::now();
        for _ in 0..calls {
            black_box(model.derivative(black_box(&y), black_box(inp))).ok();
        }
        t0.elapsed().as_secs_f64() / calls as f64
    });
    // Where the derivative's time goes: its two sin_cos calls (the drive
    // angle and the tilt, at this state's values), and its 5×5 Cholesky
    // solve (a serial chain of 5 square roots and 5 quotients) on an SPD
    // matrix of the mass matrix's size.
    let angles = [y[spherebot_plant::chartfree::model::ID], y[spherebot_plant::chartfree::model::IB]];
    let t_sincos = best(ROUNDS * 3, || {
        let t0 = Instant::now();
        for _ in 0..calls {
            for a in angles {
                black_box(black_box(a).sin_cos());
            }
        }
        t0.elapsed().as_secs_f64() / calls as f64
    });
    let spd: [[f64; 5]; 5] =
        std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 3.0 + i as f64 } else { 0.1 * (i + j) as f64 }));
    let rhs = [1.0, -0.5, 0.25, 2.0, -1.0];
    let t_solve = best(ROUNDS * 3, || {
        let t0 = Instant::now();
        for _ in 0..calls {
            black_box(f64::solve_spd5(black_box(&spd), black_box(&rhs)));
        }
        t0.elapsed().as_secs_f64() / calls as f64
    });
    let mut plant = Plant::new(sc.params, sc.initial, SolverSettings::rk4(1e-3)).expect("plant");
    let steps = 5_000;
    let t_step = best(ROUNDS, || {
        let t0 = Instant::now();
        for _ in 0..steps {
            black_box(plant.step(1e-3, inp)).ok();
            black_box(plant.outputs());
        }
        t0.elapsed().as_secs_f64() / steps as f64
    });

    // Every core: the scalar fleet (the baseline) and the lane fleet.
    let p = pool(0).expect("a pool");
    let plants = vec![plant.clone(); ROBOTS];
    let mut scalar = Fleet::new(plants.clone()).on(Some(p.clone()));
    let mut laned = LaneFleet::new(plants).expect("RK4 plants").on(Some(p));
    let u = vec![inp; ROBOTS];
    let fleet_steps = 100;
    let (mut t_scalar, mut t_lanes) = (f64::INFINITY, f64::INFINITY);
    for round in 0..=ROUNDS {
        let t0 = Instant::now();
        for _ in 0..fleet_steps {
            scalar.step(1e-3, &u).expect("sizes");
        }
        let a = t0.elapsed().as_secs_f64() / (fleet_steps * ROBOTS) as f64;
        let t0 = Instant::now();
        for _ in 0..fleet_steps {
            laned.step(1e-3, &u).expect("sizes");
        }
        let b = t0.elapsed().as_secs_f64() / (fleet_steps * ROBOTS) as f64;
        if round > 0 {
            (t_scalar, t_lanes) = (t_scalar.min(a), t_lanes.min(b));
        }
    }
    // Its contact checks: from the end outputs (no evaluation of their own)
    // or apart (one more derivative with outputs).
    let checks = laned.contact_checks();
    let apart = checks.apart as f64 / (checks.apart + checks.from_end).max(1) as f64;
    let lane_flops = 4 * d.flops() + sh.flops() + o.flops() + STAGE_FLOPS + (apart * o.flops() as f64).round() as u64;
    println!(
        "on the lane fleet: 4 × {} + {} (the first derivative, from the last outputs' factor) + {} + {STAGE_FLOPS} \
         + {:.3} × {} (contact checks apart: {} of {}) = {lane_flops} flops (and {} sqrt, {} sin_cos, \
         when no check is apart)",
        d.flops(),
        sh.flops(),
        o.flops(),
        apart,
        o.flops(),
        checks.apart,
        checks.apart + checks.from_end,
        4 * d.sqrt + o.sqrt + 1,
        4 * d.sin_cos + o.sin_cos
    );

    println!("\n| path | time | GFLOP/s | of its peak (FMA) | of its peak without FMA |");
    println!("|---|---|---|---|---|");
    let row = |name: &str, t: f64, flops: u64, peak: f64, unit: &str| {
        let rate = flops as f64 / t;
        println!(
            "| {name} | {:.1} ns{unit} | {:.2} | {:.1} % | {:.1} % |",
            t * 1e9,
            rate / 1e9,
            100.0 * rate / peak,
            200.0 * rate / peak
        );
    };
    row("scalar derivative, 1 thread", t_deriv, d.flops(), core_peak, "");
    row("scalar `Plant` RK4 step + outputs, 1 thread", t_step, step_flops, core_peak, "");
    row(&format!("scalar `Fleet`, {ROBOTS} robots, {cores} threads"), t_scalar, step_flops, peak, " per robot-step");
    row(&format!("`LaneFleet`, {ROBOTS} robots, {cores} threads"), t_lanes, lane_flops, peak, " per robot-step");
    println!(
        "\nthe scalar derivative, {:.1} ns: its 2 sin_cos calls alone {:.1} ns ({:.0} %), a 5×5 SPD solve alone {:.1} ns ({:.0} %)",
        t_deriv * 1e9,
        t_sincos * 1e9,
        100.0 * t_sincos / t_deriv,
        t_solve * 1e9,
        100.0 * t_solve / t_deriv
    );
    println!(
        "robot-steps/s: scalar Fleet {:.0}, LaneFleet {:.0} ({:.2}× the scalar fleet)",
        1.0 / t_scalar,
        1.0 / t_lanes,
        t_scalar / t_lanes
    );
}
