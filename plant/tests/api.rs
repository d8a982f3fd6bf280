//! The plant's contract: bad inputs and their errors, the lean singularity,
//! snapshots, and `step` semantics.

mod common;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

use spherebot_plant::plant::{SNAPSHOT_LEN, SNAPSHOT_VERSION};
use spherebot_plant::{
    BuildError, InitialConditions, Inputs, ParamError, Params, Plant, Snapshot, SnapshotError, SolverSettings,
    StepError,
};

type Setter = fn(&mut Params, f64);

/// Every parameter of docs/model.md, written out here (not taken from the crate's
/// table), with whether 0 is allowed.
fn all_params() -> Vec<(&'static str, Setter, bool)> {
    vec![
        ("R", |p, v| p.R = v, false),
        ("l", |p, v| p.l = v, false),
        ("m_shell", |p, v| p.m_shell = v, false),
        ("m_gimbal", |p, v| p.m_gimbal = v, false),
        ("m_pendulum", |p, v| p.m_pendulum = v, false),
        ("I_shell", |p, v| p.I_shell = v, false),
        ("I_gimbal_x", |p, v| p.I_gimbal_x = v, false),
        ("I_gimbal_y", |p, v| p.I_gimbal_y = v, false),
        ("I_gimbal_z", |p, v| p.I_gimbal_z = v, false),
        ("I_pendulum_x", |p, v| p.I_pendulum_x = v, false),
        ("I_pendulum_y", |p, v| p.I_pendulum_y = v, false),
        ("I_pendulum_z", |p, v| p.I_pendulum_z = v, false),
        ("g", |p, v| p.g = v, false),
        ("damping_drive", |p, v| p.damping_drive = v, true),
        ("damping_steer", |p, v| p.damping_steer = v, true),
        ("friction_coefficient", |p, v| p.friction_coefficient = v, true),
    ]
}

fn build(p: Params) -> Result<Plant, BuildError> {
    Plant::new(p, InitialConditions::default(), SolverSettings::default())
}

fn param_error_name(r: Result<Plant, BuildError>) -> &'static str {
    match r {
        Err(BuildError::Param(ParamError::OutOfBounds { name, .. })) => name,
        Err(e) => panic!("wrong error kind: {e:?}"),
        Ok(_) => panic!("accepted an invalid parameter"),
    }
}

// ---------------------------------------------------------------- 9. bad inputs

#[test]
fn each_invalid_parameter_is_named() {
    assert!(build(Params::default()).is_ok());
    for (name, set, zero_ok) in all_params() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, -1e-300, 0.0] {
            let mut p = Params::default();
            set(&mut p, bad);
            let r = build(p);
            if bad == 0.0 && zero_ok {
                assert!(r.is_ok(), "{name} = 0 must be allowed: {:?}", r.err());
                continue;
            }
            let msg = match &r {
                Err(e) => e.to_string(),
                Ok(_) => String::new(),
            };
            assert_eq!(param_error_name(r), name, "{name} = {bad}");
            assert!(msg.contains(name), "message names the field: {msg}");
        }
    }
}

#[test]
fn geometry_and_inertia_bounds() {
    let d = Params::default();
    for l in [d.R, 1.5 * d.R] {
        assert_eq!(param_error_name(build(Params { l, ..d })), "l");
    }
    assert!(build(Params { l: 0.999 * d.R, ..d }).is_ok());
    // Triangle inequality: each principal moment <= the sum of the other two.
    let cases: [(&str, Setter); 6] = [
        ("I_gimbal_x", |p, v| p.I_gimbal_x = v),
        ("I_gimbal_y", |p, v| p.I_gimbal_y = v),
        ("I_gimbal_z", |p, v| p.I_gimbal_z = v),
        ("I_pendulum_x", |p, v| p.I_pendulum_x = v),
        ("I_pendulum_y", |p, v| p.I_pendulum_y = v),
        ("I_pendulum_z", |p, v| p.I_pendulum_z = v),
    ];
    for (name, set) in cases {
        let mut p = d;
        set(&mut p, 0.2 * (1.0 + 1e-9));
        assert_eq!(param_error_name(build(p)), name);
        let mut ok = d;
        set(&mut ok, 0.2); // equality: a flat body, realisable
        assert!(build(ok).is_ok(), "{name} = sum of the others must be allowed");
    }
}

#[test]
fn invalid_initial_conditions_and_solver_settings() {
    let p = Params::default();
    let init = InitialConditions { x0: f64::NAN, ..Default::default() };
    match Plant::new(p, init, SolverSettings::default()) {
        Err(BuildError::Initial { name, .. }) => assert_eq!(name, "x0"),
        r => panic!("{:?}", r.err()),
    }
    let init = InitialConditions { tilt_rate0: f64::INFINITY, ..Default::default() };
    match Plant::new(p, init, SolverSettings::default()) {
        Err(BuildError::Initial { name, .. }) => assert_eq!(name, "tilt_rate0"),
        r => panic!("{:?}", r.err()),
    }
    // Any lean0 is allowed, ±π/2 included (it was refused as singular).
    for lean0 in [FRAC_PI_2, -FRAC_PI_2] {
        let plant =
            Plant::new(p, InitialConditions { lean0, ..Default::default() }, SolverSettings::default()).unwrap();
        assert_eq!(plant.outputs().lean, lean0);
    }
    for (s, name) in [
        (SolverSettings::rk4(f64::NAN), "max_step"),
        (SolverSettings::rk4(-1e-3), "max_step"),
        (SolverSettings::dopri5(f64::NAN, 1e-10), "rtol"),
        (SolverSettings::dopri5(1e-10, 0.0), "atol"),
        (SolverSettings { max_steps: 0, ..SolverSettings::default() }, "max_steps"),
        (SolverSettings { min_step: 1.0, ..SolverSettings::default() }, "min_step"),
        (SolverSettings::dopri5(1e-15, 1e-15), "rtol"),
    ] {
        match Plant::new(p, InitialConditions::default(), s) {
            Err(BuildError::Solver(e)) => assert_eq!(e.name, name),
            r => panic!("{name}: {:?}", r.err()),
        }
    }
}

fn fig3_plant(solver: SolverSettings) -> Plant {
    Plant::new(Params::default(), InitialConditions { lean0: FRAC_PI_4, ..Default::default() }, solver).unwrap()
}

#[test]
fn bad_step_arguments_leave_state_unchanged() {
    let mut plant = fig3_plant(SolverSettings::default());
    plant.step(0.1, Inputs::new(1.0, 0.0)).unwrap();
    let before = plant.snapshot();
    for dt in [0.0, -0.01, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        match plant.step(dt, Inputs::new(1.0, 0.0)) {
            Err(StepError::InvalidStep { .. }) => {}
            r => panic!("dt = {dt}: {r:?}"),
        }
        assert_eq!(plant.snapshot(), before);
    }
    for (inp, name) in [
        (Inputs::new(f64::NAN, 0.0), "tau_drive"),
        (Inputs::new(f64::INFINITY, 0.0), "tau_drive"),
        (Inputs::new(0.0, f64::NAN), "tau_steer"),
        (Inputs::new(1.0, f64::NEG_INFINITY), "tau_steer"),
    ] {
        match plant.step(0.01, inp) {
            Err(StepError::NonFiniteInput { name: n, .. }) => assert_eq!(n, name),
            r => panic!("{inp:?}: {r:?}"),
        }
        assert_eq!(plant.snapshot(), before);
        assert!(plant.set_inputs(inp).is_err());
        assert_eq!(plant.snapshot(), before);
    }
}

/// Lean close to ±π/2 with a lean rate carrying it over. Before the
/// singularity-free state this step failed with `StepError::Singularity`;
/// now the axle passes through vertical and the lean runs on past
/// ±π/2 with every output finite.
#[test]
fn lean_through_the_pole_is_ordinary_motion() {
    for sign in [1.0, -1.0] {
        let init = InitialConditions { lean0: sign * (FRAC_PI_2 - 2e-3), lean_rate0: sign * 5.0, ..Default::default() };
        for solver in [SolverSettings::rk4(1e-3), SolverSettings::default()] {
            let mut plant = Plant::new(Params::default(), init, solver).unwrap();
            let r = plant.step(0.01, Inputs::new(0.5, 0.0));
            assert!(r.is_ok(), "{:?} sign {sign}: {r:?}", solver.integrator);
            // Past the pole either the lean ran through ±π/2 (exact pass) or, on a
            // near pass (the drive torque breaks the symmetry), heading swung by about π.
            let o = plant.outputs();
            assert!(
                sign * o.lean > FRAC_PI_2 + 0.01 || o.heading.abs() > 2.5,
                "{:?} sign {sign}: lean {}, heading {}",
                solver.integrator,
                o.lean,
                o.heading
            );
            assert!(plant.outputs().to_array().iter().all(|v| v.is_finite()));
        }
    }
}

#[test]
fn unreachable_tolerance_errors_and_keeps_state() {
    // Too many steps.
    let s = SolverSettings { max_steps: 3, ..SolverSettings::dopri5(1e-14, 1e-14) };
    let mut plant = fig3_plant(s);
    let before = plant.snapshot();
    match plant.step(1.0, Inputs::new(1.0, 0.0)) {
        Err(e @ StepError::TooManySteps { .. }) => assert!(e.to_string().contains("lean"), "{e}"),
        r => panic!("{r:?}"),
    }
    assert_eq!(plant.snapshot(), before);
    // RK4 needing more sub-steps than allowed.
    let mut plant = fig3_plant(SolverSettings { max_steps: 5, ..SolverSettings::rk4(1e-3) });
    let before = plant.snapshot();
    assert!(matches!(plant.step(0.01, Inputs::default()), Err(StepError::TooManySteps { .. })));
    assert_eq!(plant.snapshot(), before);
    assert!(plant.step(0.005, Inputs::default()).is_ok());
    // A minimum step too large for the tolerance.
    let s = SolverSettings { min_step: 1e-3, max_step: 1e-3, ..SolverSettings::dopri5(1e-14, 1e-14) };
    let init = InitialConditions { lean0: 0.3, swing_rate0: 8.0, tilt_rate0: -10.0, ..Default::default() };
    let mut plant = Plant::new(Params::default(), init, s).unwrap();
    let before = plant.snapshot();
    match plant.step(0.1, Inputs::new(1.0, 0.0)) {
        Err(e @ StepError::ToleranceNotMet { .. }) => assert!(e.to_string().contains("lean"), "{e}"),
        r => panic!("{r:?}"),
    }
    assert_eq!(plant.snapshot(), before);
}

// ----------------------------------------------------------------- 10. snapshot

fn bits(p: &Plant) -> Vec<u64> {
    let s = p.snapshot();
    let mut v: Vec<u64> = s.state.iter().map(|x| x.to_bits()).collect();
    v.extend(s.tracker.to_bytes().iter().map(|b| *b as u64));
    v.extend([
        s.time.to_bits(),
        s.solver.h_next.to_bits(),
        s.solver.err_prev.to_bits(),
        s.solver.accepted,
        s.solver.rejected,
    ]);
    v
}

#[test]
fn snapshot_restore_is_bit_identical() {
    for solver in [SolverSettings::default(), SolverSettings::rk4(1e-3), SolverSettings::dopri5(1e-8, 1e-8)] {
        let mut plant = fig3_plant(solver);
        for _ in 0..37 {
            plant.step(0.01, Inputs::new(1.0, 0.2)).unwrap();
        }
        let snap = plant.snapshot();
        let bytes = snap.to_bytes();
        let run = |p: &mut Plant| {
            for k in 0..50 {
                p.step(0.01 + 1e-4 * k as f64, Inputs::new(1.0, -0.1 * k as f64)).unwrap();
            }
            bits(p)
        };
        let first = run(&mut plant);
        plant.restore(&snap).unwrap();
        assert_eq!(plant.snapshot(), snap);
        let second = run(&mut plant);
        assert_eq!(first, second, "{:?}: restore + step differs", solver.integrator);
        // Through bytes, into another plant.
        let mut other = fig3_plant(solver);
        other.restore(&Snapshot::from_bytes(&bytes).unwrap()).unwrap();
        assert_eq!(run(&mut other), first);
    }
}

#[test]
fn snapshot_bytes_round_trip_and_rejections() {
    let mut plant = fig3_plant(SolverSettings::default());
    plant.step(0.25, Inputs::new(1.0, 0.3)).unwrap();
    let snap = plant.snapshot();
    let b = snap.to_bytes();
    assert_eq!(b.len(), SNAPSHOT_LEN);
    assert_eq!(&b[0..4], b"SBPS");
    let back = Snapshot::from_bytes(&b).unwrap();
    assert_eq!(back, snap);
    assert_eq!(back.to_bytes(), b);
    assert!(snap.solver.accepted > 0 && snap.solver.h_next > 0.0);

    for n in [0, 1, 4, 11, 12, b.len() - 1] {
        assert!(matches!(Snapshot::from_bytes(&b[..n]), Err(SnapshotError::Length { .. })), "truncated to {n}");
    }
    let mut long = b.clone();
    long.push(0);
    assert!(matches!(Snapshot::from_bytes(&long), Err(SnapshotError::Length { .. })));
    let mut foreign = b.clone();
    foreign[0..4].copy_from_slice(b"PNG\x89");
    assert_eq!(Snapshot::from_bytes(&foreign), Err(SnapshotError::Magic));
    let mut wrong = b.clone();
    wrong[4..8].copy_from_slice(&(SNAPSHOT_VERSION + 1).to_le_bytes());
    assert_eq!(Snapshot::from_bytes(&wrong), Err(SnapshotError::Version(SNAPSHOT_VERSION + 1)));
    let mut nan = b.clone();
    nan[12..20].copy_from_slice(&f64::NAN.to_le_bytes());
    assert_eq!(Snapshot::from_bytes(&nan), Err(SnapshotError::NonFinite));
    // A snapshot with a zero quaternion is refused by restore and leaves the plant alone.
    let mut bad = snap;
    bad.state[2..6].copy_from_slice(&[0.0; 4]);
    let before = plant.snapshot();
    assert!(plant.restore(&bad).is_err());
    assert_eq!(plant.snapshot(), before);
    let mut nan = snap;
    nan.state[12] = f64::NAN;
    assert!(plant.restore(&nan).is_err());
    assert_eq!(plant.snapshot(), before);
}

// ------------------------------------------------------------ 11. step semantics

#[test]
fn rk4_takes_fewest_equal_substeps() {
    let mut plant = fig3_plant(SolverSettings::rk4(1e-3));
    for (dt, n) in [
        (0.01, 10),
        (0.0105, 11),
        (0.0005, 1),
        (0.003, 3),
        (1e-3, 1),
        (0.1, 100),
        (0.0010001, 2),
        (0.7, 700),
        (0.03, 30),
    ] {
        let rep = plant.step(dt, Inputs::new(1.0, 0.0)).unwrap();
        assert_eq!(rep.internal_steps, n, "dt = {dt}");
    }
    // max_step = 0 means RK4's default step, 1 ms.
    let mut plant = fig3_plant(SolverSettings::rk4(0.0));
    assert_eq!(plant.step(0.01, Inputs::default()).unwrap().internal_steps, 10);
    assert_eq!(plant.step(0.0105, Inputs::default()).unwrap().internal_steps, 11);
    // Equal sub-steps: one step of 0.0105 (11 sub-steps) is 11 steps of 0.0105/11.
    let h = 0.0105 / 11.0;
    let mut a = fig3_plant(SolverSettings::rk4(1e-3));
    let mut b = fig3_plant(SolverSettings::rk4(h));
    a.step(0.0105, Inputs::new(1.0, 0.5)).unwrap();
    for _ in 0..11 {
        assert_eq!(b.step(h, Inputs::new(1.0, 0.5)).unwrap().internal_steps, 1);
    }
    let (ya, yb) = (a.state().to_array(), b.state().to_array());
    for i in 0..12 {
        assert!((ya[i] - yb[i]).abs() <= 1e-14 * (1.0 + ya[i].abs()), "state {i}: {} vs {}", ya[i], yb[i]);
    }
}

#[test]
fn chunked_rk4_runs_agree() {
    let mut a = fig3_plant(SolverSettings::rk4(1e-3));
    let mut b = fig3_plant(SolverSettings::rk4(1e-3));
    let inp = Inputs::new(1.0, 0.3);
    for _ in 0..300 {
        a.step(0.01, inp).unwrap();
    }
    for _ in 0..3000 {
        b.step(1e-3, inp).unwrap();
    }
    let (ya, yb) = (a.state().to_array(), b.state().to_array());
    let mut worst: f64 = 0.0;
    for i in 0..12 {
        worst = worst.max((ya[i] - yb[i]).abs() / (1.0 + ya[i].abs()));
    }
    println!(
        "rk4 3 s in 0.01 s chunks vs 1 ms chunks: max relative difference {worst:.3e}; times {} / {}",
        a.time(),
        b.time()
    );
    assert!(worst < 1e-12, "{worst:e}");
    assert!((a.time() - 3.0).abs() < 1e-12 && (b.time() - 3.0).abs() < 1e-12);
}

#[test]
fn dopri5_lands_on_the_requested_time() {
    let mut plant = fig3_plant(SolverSettings::default());
    let mut t = 0.0;
    for k in 0..40 {
        let dt = 0.001 + 0.013 * ((k * 7) % 5) as f64;
        let rep = plant.step(dt, Inputs::new(1.0, 0.0)).unwrap();
        assert!(rep.internal_steps >= 1);
        t += dt;
        assert_eq!(plant.time(), t);
    }
}
