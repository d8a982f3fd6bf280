//! The lane fleet (`fleet::lanes::LaneFleet`, issue 19): every robot of a
//! SIMD fleet equals its own scalar `Plant` (RK4) bit for bit — result,
//! time, every output, and the snapshot — on the AVX2 path and on the
//! portable one, with random parameters, initial states (some at, near and
//! through the pole) and random torques per robot; per-lane failures
//! (non-finite torques, too many sub-steps, an overflowing robot, an invalid
//! dt) are the scalar plant's and leave the robot as it was.

use spherebot_plant::chartfree::lanes::{available_paths, SimdPath};
use spherebot_plant::fleet::lanes::LaneFleetError;
use spherebot_plant::{
    pool, Fleet, InitialConditions, Inputs, LaneFleet, Plant, RobotState, SolverSettings, StepError,
};
use std::f64::consts::FRAC_PI_2;

mod common;
use common::{scaled_default_params as random_params, Rng};

/// Random initial conditions; robot `k % 4` = 0 starts exactly at the pole,
/// 1 within 1e-6 of it, 2 heading through it (lean 1.55 rad, lean rate
/// towards the pole), 3 anywhere.
fn random_initial(rng: &mut Rng, k: usize) -> InitialConditions {
    let mut r = |lo, hi| rng.range(lo, hi);
    let lean0 = match k % 4 {
        0 => FRAC_PI_2,
        1 => FRAC_PI_2 + r(-1e-6, 1e-6),
        2 => 1.55,
        _ => r(-1.2, 1.2),
    };
    InitialConditions {
        x0: r(-1.0, 1.0),
        y0: r(-1.0, 1.0),
        heading0: r(-3.0, 3.0),
        lean0,
        spin0: r(-3.0, 3.0),
        swing0: r(-0.5, 0.5),
        tilt0: r(-0.3, 0.3),
        heading_rate0: r(-1.0, 1.0),
        lean_rate0: if k % 4 == 2 { r(0.5, 2.0) } else { r(-1.0, 1.0) },
        spin_rate0: r(-2.0, 2.0),
        swing_rate0: r(-1.0, 1.0),
        tilt_rate0: r(-0.5, 0.5),
    }
}

fn plants(n: usize, seed: u64) -> Vec<Plant> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|k| {
            let p = random_params(&mut rng);
            let init = random_initial(&mut rng, k);
            Plant::new(p, init, SolverSettings::rk4(1e-3)).expect("a valid plant")
        })
        .collect()
}

fn same(a: &RobotState, b: &RobotState) -> bool {
    // (NaN != NaN: errors holding a NaN are compared by their text.)
    (a.result == b.result || format!("{:?}", a.result) == format!("{:?}", b.result))
        && a.time.to_bits() == b.time.to_bits()
        && a.outputs.to_array().map(f64::to_bits) == b.outputs.to_array().map(f64::to_bits)
}

fn lane_fleets(ps: &[Plant], threads: usize) -> Vec<LaneFleet> {
    let p = pool(threads).expect("a pool");
    available_paths()
        .into_iter()
        .map(|path| LaneFleet::new(ps.to_vec()).expect("RK4 plants").with_path(path).on(Some(p.clone())))
        .collect()
}

#[test]
fn every_robot_of_a_lane_fleet_of_1001_equals_its_scalar_plant_over_rk4() {
    // 1001 robots: 250 full blocks and one remainder block of one robot.
    let n = 1001;
    // 10 s simulated (10 000 steps; 26.6 s in release on the shared 2-core
    // machine: the scalar fleet and both lane paths, every output compared
    // every step).
    let steps = SECONDS * 1000.0;
    let ps = plants(n, 0x019f_1ee7_1001);
    let mut scalar = Fleet::new(ps.clone()).on(Some(pool(2).expect("a pool")));
    let mut lanes = lane_fleets(&ps, 2);
    assert!(lanes.iter().any(|f| f.path() == SimdPath::Portable));
    let mut rng = Rng::new(0x0704_29e5);
    let mut u = vec![Inputs::default(); n];
    let mut contacts = 0usize;
    for k in 0..steps as usize {
        if k % 10 == 0 {
            for v in u.iter_mut() {
                *v = Inputs::new(rng.range(-0.5, 0.5), rng.range(-0.2, 0.2));
            }
        }
        let want = scalar.step(1e-3, &u).expect("sizes");
        contacts += want.iter().filter(|s| matches!(s.result, Ok(r) if r.contact.is_some())).count();
        assert!(want.iter().all(|s| s.result.is_ok()), "step {k}: every scalar robot steps");
        for f in lanes.iter_mut() {
            let path = f.path();
            let got = f.step(1e-3, &u).expect("sizes");
            for (i, (g, w)) in got.iter().zip(want).enumerate() {
                assert!(same(g, w), "{path:?} robot {i} step {k}: {g:?} != {w:?}");
            }
        }
        if k % 1000 == 999 || k + 1 == steps as usize {
            for f in &lanes {
                for (i, p) in scalar.plants().iter().enumerate() {
                    let s = f.snapshot(i).expect("a robot");
                    assert_eq!(s.to_bytes(), p.snapshot().to_bytes(), "{:?} robot {i} step {k}", f.path());
                }
            }
        }
    }
    // The pole robots did pass it (windings or pass state differ from a
    // plain lean), and the lane fleet rebuilds scalar plants that go on alike.
    let passed = scalar.plants().iter().filter(|p| p.tracker().angles()[1].abs() > 1.0).count();
    let checks = lanes[0].contact_checks();
    println!(
        "{n} robots, {SECONDS} s of RK4 at 1 ms on paths {:?}: bit-identical; {passed} robots lean beyond 1 rad, \
         {contacts} robot-steps with a contact warning; contact checks {checks:?}",
        lanes.iter().map(LaneFleet::path).collect::<Vec<_>>()
    );
    // Every robot-step checked its contact once (until its first warning),
    // and nearly all of them on the outputs the step ended with.
    assert!(checks.from_end + checks.apart <= (n * steps as usize) as u64, "{checks:?}");
    assert!(checks.from_end > 99 * checks.apart, "{checks:?}");
    assert!(lanes.iter().all(|f| f.contact_checks() == checks));
    let mut again = lanes[0].plant(1000).expect("robot 1000");
    let mut alone = scalar.plant(1000).expect("robot 1000").clone();
    assert_eq!(again.step(1e-3, u[1000]), alone.step(1e-3, u[1000]));
    assert_eq!(again.snapshot().to_bytes(), alone.snapshot().to_bytes());
}

/// Simulated seconds of the 1001-robot test.
const SECONDS: f64 = 10.0;

#[test]
fn lane_failures_are_the_scalar_plants_and_the_others_step_on() {
    let n = 10;
    let mut ps = plants(n, 0x19_fa11);
    // Robot 5 may take one sub-step: a 10 ms step needs ten (TooManySteps).
    ps[5] = {
        let p = &ps[5];
        let mut s = SolverSettings::rk4(1e-3);
        s.max_steps = 1;
        let mut init = random_initial(&mut Rng::new(5), 3);
        init.lean0 = 0.2;
        Plant::new(*p.params(), init, s).expect("plant")
    };
    // Robot 2 overflows: its spin rate squares past f64's range.
    ps[2] = {
        let mut init = random_initial(&mut Rng::new(2), 3);
        init.spin_rate0 = 1e160;
        Plant::new(*ps[2].params(), init, SolverSettings::rk4(1e-3)).expect("plant")
    };
    // Robot 7 slips: almost no friction and a strong drive.
    ps[7] = {
        let mut p = *ps[7].params();
        p.friction_coefficient = 1e-3;
        Plant::new(p, random_initial(&mut Rng::new(7), 3), SolverSettings::rk4(1e-3)).expect("plant")
    };
    let mut scalar = ps.clone();
    // Each path as built, and with every contact check taking outputs of
    // its own (the same bits).
    let mut lanes = lane_fleets(&ps, 1);
    lanes.extend(lane_fleets(&ps, 1).into_iter().map(|f| f.contact_from_end(false)));
    let mut u: Vec<Inputs> = (0..n).map(|i| Inputs::new(0.1 * i as f64, -0.05)).collect();
    u[9] = Inputs::new(f64::NAN, 0.0);
    u[6] = Inputs::new(0.0, f64::INFINITY);
    u[7] = Inputs::new(5.0, 1.0);
    for (dt, k) in [(1e-2, 0), (1e-3, 1), (-1.0, 2), (2.5e-3, 3)] {
        if k == 1 {
            u[9] = Inputs::new(0.3, 0.0);
        }
        let want: Vec<RobotState> = scalar
            .iter_mut()
            .enumerate()
            .map(|(i, p)| {
                let result = p.step(dt, u[i]);
                RobotState { result, time: p.time(), outputs: p.outputs() }
            })
            .collect();
        for f in lanes.iter_mut() {
            let got = f.step(dt, &u).expect("sizes").to_vec();
            for i in 0..n {
                assert!(same(&got[i], &want[i]), "{:?} robot {i} call {k}: {:?} != {:?}", f.path(), got[i], want[i]);
                assert_eq!(f.snapshot(i).expect("robot").to_bytes(), scalar[i].snapshot().to_bytes());
            }
        }
        match k {
            0 => {
                assert!(matches!(want[5].result, Err(StepError::TooManySteps { .. })));
                assert!(matches!(want[2].result, Err(StepError::Overflow { .. })));
                assert!(matches!(want[9].result, Err(StepError::NonFiniteInput { name: "tau_drive", .. })));
                assert!(matches!(want[6].result, Err(StepError::NonFiniteInput { name: "tau_steer", .. })));
                assert!(want[0].result.is_ok());
                assert!(matches!(want[7].result, Ok(r) if r.contact.is_some()), "{:?}", want[7].result);
            }
            // One sub-step: the slip is found on the outputs the step ends with.
            1 => assert!(matches!(want[7].result, Ok(r) if r.contact.is_some()), "{:?}", want[7].result),
            2 => assert!(want.iter().all(|s| matches!(s.result, Err(StepError::InvalidStep { .. })))),
            _ => {}
        }
    }
    // Built as is, a fleet took its last sub-steps' checks from the end
    // outputs (robot 7's slip among them: `contact` is first-violation-only
    // within a step); told not to, it took none so.
    let half = lanes.len() / 2;
    assert!(lanes[..half].iter().all(|f| f.contact_checks().from_end > 0), "{:?}", lanes[0].contact_checks());
    assert!(lanes[half..].iter().all(|f| f.contact_checks().from_end == 0 && f.contact_checks().apart > 0));
}

#[test]
fn only_rk4_at_one_step_length_is_laned() {
    let mut ps = plants(6, 0x19_0bad);
    let good = LaneFleet::new(ps.clone()).expect("RK4 at 1 ms");
    assert_eq!(good.len(), 6);
    let p = *ps[3].params();
    let init = InitialConditions::default();
    ps[3] = Plant::new(p, init, SolverSettings::dopri5(1e-8, 1e-8)).expect("plant");
    assert!(matches!(LaneFleet::new(ps.clone()), Err(LaneFleetError::NotRk4 { robot: 3, .. })));
    ps[3] = Plant::new(p, init, SolverSettings::rk4(5e-4)).expect("plant");
    assert!(matches!(LaneFleet::new(ps), Err(LaneFleetError::MixedStep { robot: 3, .. })));
    let mut empty = LaneFleet::new(Vec::new()).expect("no robots");
    assert!(empty.is_empty());
    assert!(empty.step(1e-3, &[]).expect("no robots").is_empty());
}

#[test]
fn a_reset_robot_starts_over_and_its_block_steps_on_bit_for_bit() {
    // 7 robots: blocks {0..3} and {4, 5, 6} (one padding lane).
    let ps = plants(7, 0x19_7e5e7);
    let fresh = plants(7, 0x19_f7e5);
    let torque = |k: usize, i: usize| Inputs::new(0.4 * ((k + i) as f64).sin(), 0.3 * ((k * i) as f64).cos());
    for mut fleet in lane_fleets(&ps, 2) {
        let mut scalar = ps.clone();
        let step_all = |fleet: &mut LaneFleet, scalar: &mut [Plant], k: usize| {
            let u: Vec<Inputs> = (0..7).map(|i| torque(k, i)).collect();
            fleet.step(2e-3, &u).expect("7 torques");
            for (i, p) in scalar.iter_mut().enumerate() {
                let _ = p.step(2e-3, u[i]);
            }
        };
        for k in 0..50 {
            step_all(&mut fleet, &mut scalar, k);
        }
        // Robots 2 (a full block) and 5 (the remainder block) start over, from other plants.
        for i in [2, 5] {
            let st = fleet.reset_robot(i, fresh[i].clone()).expect("an RK4 plant at 1 ms").clone();
            scalar[i] = fresh[i].clone();
            let want = RobotState { result: Ok(Default::default()), time: 0.0, outputs: fresh[i].outputs() };
            assert!(same(&st, &want), "robot {i} after its reset: {st:?}");
        }
        for k in 50..120 {
            step_all(&mut fleet, &mut scalar, k);
            for (i, p) in scalar.iter().enumerate() {
                let want = RobotState { result: Ok(Default::default()), time: p.time(), outputs: p.outputs() };
                let got = &fleet.states()[i];
                assert_eq!(got.time.to_bits(), want.time.to_bits(), "robot {i}, step {k}, path {:?}", fleet.path());
                assert_eq!(
                    got.outputs.to_array().map(f64::to_bits),
                    want.outputs.to_array().map(f64::to_bits),
                    "robot {i}, step {k}, path {:?}",
                    fleet.path()
                );
                assert_eq!(fleet.snapshot(i).expect("robot").to_bytes(), p.snapshot().to_bytes(), "robot {i}");
            }
        }
        // Refused: a robot past the end, a plant of another integrator or step.
        let p = *ps[0].params();
        let init = InitialConditions::default();
        assert!(fleet.reset_robot(7, fresh[0].clone()).is_err());
        let dopri = Plant::new(p, init, SolverSettings::dopri5(1e-8, 1e-8)).expect("plant");
        assert!(matches!(
            fleet.reset_robot(1, dopri),
            Err(spherebot_plant::LaneFleetResetError::Solver(LaneFleetError::NotRk4 { robot: 1, .. }))
        ));
        let half = Plant::new(p, init, SolverSettings::rk4(5e-4)).expect("plant");
        assert!(fleet.reset_robot(1, half).is_err());
    }
}

#[test]
fn set_inputs_on_lanes_is_the_scalar_fleets() {
    // 6 robots: a full block and a remainder block of two.
    let ps = plants(6, 0x19_5e71);
    for mut lanes in lane_fleets(&ps, 2) {
        let mut scalar = Fleet::new(ps.clone());
        let torque = |k: usize, i: usize| Inputs::new(0.3 * ((k + 2 * i) as f64).cos(), 0.2 * ((k + i) as f64).sin());
        for k in 0..40 {
            // Every fourth round sets some robots' held torques between steps,
            // robot 4 (lane 0 of the remainder block) among them, and tries a
            // non-finite torque on robot 1, which must change nothing.
            if k % 4 == 0 {
                for i in [0, 3, 4, 5] {
                    let u = Inputs::new(0.1 * k as f64 / 40.0, -0.05 * i as f64);
                    let (g, w) =
                        (lanes.set_inputs(i, u).expect("robot").clone(), scalar.set_inputs(i, u).expect("robot"));
                    assert!(same(&g, w), "{:?} robot {i} round {k}: {g:?} != {w:?}", lanes.path());
                }
                let bad = Inputs::new(f64::NAN, 0.0);
                let (g, w) =
                    (lanes.set_inputs(1, bad).expect("robot").clone(), scalar.set_inputs(1, bad).expect("robot"));
                assert!(g.result.is_err() && same(&g, w), "{g:?} != {w:?}");
                assert!(lanes.set_inputs(6, bad).is_err() && scalar.set_inputs(6, bad).is_err());
                for i in 0..6 {
                    let s = lanes.snapshot(i).expect("robot").to_bytes();
                    assert_eq!(s, scalar.plants()[i].snapshot().to_bytes(), "robot {i} round {k}");
                }
            }
            let u: Vec<Inputs> = (0..6).map(|i| torque(k, i)).collect();
            let (g, w) = (lanes.step(1e-3, &u).expect("6").to_vec(), scalar.step(1e-3, &u).expect("6"));
            for (i, (g, w)) in g.iter().zip(w).enumerate() {
                assert!(same(g, w), "{:?} robot {i} step {k}", lanes.path());
            }
        }
    }
}

#[test]
fn an_auto_fleet_lanes_what_it_can_and_turns_scalar_for_a_plant_the_lanes_cannot_carry() {
    use spherebot_plant::AutoFleet;
    let ps = plants(9, 0x19_a070);
    assert!(AutoFleet::new(ps.clone()).is_laned(), "9 RK4 robots at 1 ms");
    assert!(!AutoFleet::new(ps[..1].to_vec()).is_laned(), "one robot steps scalar");
    let init = InitialConditions::default();
    let dopri = |p: &Plant| Plant::new(*p.params(), init, SolverSettings::dopri5(1e-8, 1e-8)).expect("plant");
    let mut mixed = ps.clone();
    mixed[4] = dopri(&ps[4]);
    assert!(!AutoFleet::new(mixed).is_laned(), "one dopri5 robot");

    let mut auto = AutoFleet::new(ps.clone()).on(Some(pool(2).expect("a pool")));
    let mut scalar = Fleet::new(ps.clone());
    let torque = |k: usize, i: usize| Inputs::new(0.4 * ((k * i) as f64).sin(), 0.1 * ((k + i) as f64).cos());
    let check = |auto: &mut AutoFleet, scalar: &mut Fleet, k: usize| {
        let u: Vec<Inputs> = (0..9).map(|i| torque(k, i)).collect();
        let g = auto.step(1e-3, &u).expect("9").to_vec();
        let w = scalar.step(1e-3, &u).expect("9").to_vec();
        for (i, (g, w)) in g.iter().zip(&w).enumerate() {
            assert!(same(g, w), "robot {i} step {k} (laned: {})", auto.is_laned());
            assert_eq!(auto.snapshot(i).expect("robot").to_bytes(), scalar.plants()[i].snapshot().to_bytes());
        }
    };
    for k in 0..30 {
        check(&mut auto, &mut scalar, k);
    }
    // A compatible reset keeps the lanes; a dopri5 plant makes the fleet
    // scalar, every other robot going on from where it was.
    auto.reset_robot(2, ps[7].clone()).expect("robot 2");
    scalar.reset_robot(2, ps[7].clone()).expect("robot 2");
    assert!(auto.is_laned());
    auto.reset_robot(6, dopri(&ps[6])).expect("robot 6");
    scalar.reset_robot(6, dopri(&ps[6])).expect("robot 6");
    assert!(!auto.is_laned());
    for k in 30..60 {
        check(&mut auto, &mut scalar, k);
    }
    assert!(auto.reset_robot(9, ps[0].clone()).is_err());
    assert_eq!(auto.inputs(3), Some(scalar.plants()[3].inputs()));
}
