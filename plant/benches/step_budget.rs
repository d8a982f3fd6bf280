//! How long one Step may occupy a plant at the default step budget
//! (`SolverSettings::DEFAULT.max_steps` internal steps): a dopri5 Step of
//! 1e6 s (stopped by the budget, `TooManySteps`) and an RK4 Step just under
//! the budget, each beside the same integrator's 100-internal-step Step
//! measured in the same run (the baseline: the ratio is the budget's cost in
//! baseline steps).
//!
//!     cargo bench -p spherebot-plant --bench step_budget

use std::time::Instant;

use spherebot_plant::{Inputs, Integrator, Plant, Scenario, SolverSettings};

fn plant(integrator: Integrator) -> Plant {
    let mut s = Scenario::builtin("paper-fig3").expect("built in");
    s.solver.integrator = integrator;
    s.plant().expect("valid")
}

/// Median wall time of `runs` fresh Steps of `dt`, and the internal steps of the last.
fn time(integrator: Integrator, dt: f64, runs: usize) -> (f64, String) {
    let mut times = Vec::with_capacity(runs);
    let mut what = String::new();
    for _ in 0..runs {
        let mut p = plant(integrator);
        let t = Instant::now();
        let r = p.step(dt, Inputs::new(1.0, 0.0));
        times.push(t.elapsed().as_secs_f64());
        what = match r {
            Ok(rep) => format!("{} internal steps", rep.internal_steps),
            Err(e) => format!("refused: {e}"),
        };
    }
    times.sort_by(f64::total_cmp);
    (times[runs / 2], what)
}

fn main() {
    let budget = SolverSettings::DEFAULT.max_steps;
    println!("step budget: {budget} internal steps");
    let rk4_dt = 1e-3 * (budget as f64 - 1.0);
    for (name, integrator, long, short) in
        [("dopri5", Integrator::Dopri5, 1e6, 2.0), ("rk4", Integrator::Rk4, rk4_dt, 0.1)]
    {
        let (base, base_what) = time(integrator, short, 21);
        let (t, what) = time(integrator, long, 5);
        println!(
            "{name}: a Step of {long:e} s: {t:.3} s ({what}); baseline Step of {short} s: {:.1} us ({base_what}); ratio {:.0}",
            base * 1e6,
            t / base
        );
    }
}
