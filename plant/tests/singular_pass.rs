//! docs/model.md: an exact trajectory may pass very close to the lean
//! singularity and must be followed. A state at a turning point of the lean
//! with |cos(lean)| = 1e-4 is integrated forward 1 s; reversing every rate
//! there and integrating 2 s (the model is time-reversible without torques
//! and damping) must pass through the turning point again and come out on
//! the other side, with energy conserved.

use std::f64::consts::FRAC_PI_2;

use spherebot_plant::{InitialConditions, Inputs, Params, Plant, SolverSettings, State};

fn reversed(s: &State) -> State {
    State {
        lean_rate: -s.lean_rate,
        spin_rate: -s.spin_rate,
        heading_rate: -s.heading_rate,
        swing_rate: -s.swing_rate,
        tilt_rate: -s.tilt_rate,
        ..*s
    }
}

#[test]
fn a_pass_within_1e_4_of_the_singularity_is_followed() {
    for heading_rate0 in [0.0, 1.0, 5.0] {
        let lean0 = FRAC_PI_2 - 1e-4;
        let init = InitialConditions { lean0, heading_rate0, spin_rate0: 2.0, ..Default::default() };
        let mut out = Plant::new(Params::default(), init, SolverSettings::default()).unwrap();
        for _ in 0..100 {
            out.step(0.01, Inputs::default()).unwrap();
        }
        assert!(out.state().lean.cos() > 0.05, "the lean moved away from the singularity");

        let start = reversed(out.state());
        let mut pass =
            Plant::new(Params::default(), InitialConditions::from_state(&start), SolverSettings::default()).unwrap();
        let e0 = pass.outputs().energy;
        let mut closest = 1.0f64;
        for k in 1..=200 {
            pass.step(0.01, Inputs::default()).unwrap_or_else(|e| panic!("heading_rate0 {heading_rate0}: {e}"));
            closest = closest.min(pass.state().lean.cos().abs());
            if k == 100 {
                // Back at the turning point.
                let s = pass.state();
                assert!((s.lean - lean0).abs() < 1e-8, "lean {} vs {lean0}", s.lean);
                assert!(s.lean_rate.abs() < 1e-8, "lean_rate {}", s.lean_rate);
                assert!((s.heading_rate + heading_rate0).abs() < 1e-5, "heading_rate {}", s.heading_rate);
            }
        }
        assert!(closest < 2e-4, "the pass came within {closest:e}");
        let drift = (pass.outputs().energy - e0).abs();
        assert!(drift < 1e-8, "energy drift {drift:e} J");
        assert!(pass.outputs().to_array().iter().all(|v| v.is_finite()));
    }
}
