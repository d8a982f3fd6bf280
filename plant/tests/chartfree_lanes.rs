//! The chart-free equations on lanes (`chartfree::lanes`, issue 19): every
//! lane equals the scalar `QuatModel` of its robot bit for bit, on the AVX2
//! path and on the portable one, at random states (through the pole, off
//! unit quaternions, a few non-finite ones), random parameters and random
//! torques per robot; the same for the 5×5 solve; and the run-time choice
//! of the path follows `SPHEREBOT_SIMD`.

use spherebot_plant::chartfree::dual::{Mixed, Scalar};
use spherebot_plant::chartfree::lanes::{
    available_paths, derivative_and_outputs_lanes_on, derivative_lanes, derivative_lanes_on, path_for, simd_path,
    solve_spd5_lanes_on, F64x4, LaneModel, Lanes, SimdPath, SIMD_ENV,
};
use spherebot_plant::chartfree::model::{from_chart, QState, N_OUTPUTS, N_QSTATES};
use spherebot_plant::chartfree::QuatModel;
use spherebot_plant::{Inputs, Params};
use std::f64::consts::FRAC_PI_2;

#[path = "../benches/base/model.rs"]
mod base;

mod common;
use common::{scaled_default_params as random_params, Rng};

/// A random state: regular leans, exactly and nearly the pole, and leans
/// through it; the quaternion off unit length; every ~50th state
/// non-finite (a zero quaternion or an overflowing rate).
fn random_state(rng: &mut Rng, k: usize) -> QState {
    let mut c = [0.0; 12];
    for v in c.iter_mut() {
        *v = rng.range(-2.0, 2.0);
    }
    c[2] = match k % 5 {
        0 => FRAC_PI_2,
        1 => FRAC_PI_2 + rng.range(-1e-7, 1e-7),
        2 => rng.range(1.3, 1.9),
        _ => rng.range(-1.2, 1.2),
    };
    c[6] = rng.range(-1.0, 1.0);
    let mut y = from_chart(&c);
    let s = rng.range(0.8, 1.25);
    for v in &mut y[2..6] {
        *v *= s;
    }
    match k % 53 {
        17 => y[2..6].fill(0.0),
        31 => y[8] = 1e300,
        _ => {}
    }
    y
}

struct Case {
    models: [QuatModel; 4],
    lanes: LaneModel<4>,
    y: [QState; 4],
    u: [Inputs; 4],
}

fn cases(n: usize, seed: u64) -> Vec<Case> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|k| {
            let params: [Params; 4] = std::array::from_fn(|_| random_params(&mut rng));
            let models = params.map(QuatModel::new);
            let y = std::array::from_fn(|i| random_state(&mut rng, 4 * k + i));
            let u = std::array::from_fn(|_| Inputs::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)));
            Case { models, lanes: LaneModel::new(&params), y, u }
        })
        .collect()
}

fn packed_inputs(u: &[Inputs; 4]) -> [F64x4; 2] {
    Lanes::pack(&u.map(|u| [u.tau_drive, u.tau_steer]))
}

fn bits<const N: usize>(v: [f64; N]) -> [u64; N] {
    v.map(f64::to_bits)
}

#[test]
fn the_machine_reports_its_path() {
    println!("simd path in use: {:?}; available: {:?}", simd_path(), available_paths());
    assert!(available_paths().contains(&SimdPath::Portable));
}

#[test]
fn every_lane_of_the_derivative_is_the_scalar_derivative_bit_for_bit() {
    let (mut ok, mut failed) = (0, 0);
    for path in available_paths() {
        for (k, c) in cases(1000, 0x5eed_1a9e_0000_0019).iter().enumerate() {
            let d = derivative_lanes_on(path, &c.lanes, &Lanes::pack(&c.y), &packed_inputs(&c.u));
            for i in 0..4 {
                let want = c.models[i].derivative(&c.y[i], c.u[i]);
                match (d.robot(i), want) {
                    (Ok(a), Ok(b)) => {
                        assert_eq!(bits(a), bits(b), "{path:?}: case {k}, lane {i}");
                        ok += 1;
                    }
                    (Err(_), Err(_)) => failed += 1,
                    (a, b) => panic!("{path:?}: case {k}, lane {i}: lanes {a:?}, scalar {b:?}"),
                }
            }
        }
    }
    println!("lanes agree with the scalar model: {ok} finite, {failed} non-finite");
    assert!(ok > 3500 * available_paths().len() && failed > 0);
}

#[test]
fn every_lane_of_the_outputs_is_the_scalar_outputs_bit_for_bit() {
    for path in available_paths() {
        for (k, c) in cases(1000, 0x0017_5eed_0019_0002).iter().enumerate() {
            let y = Lanes::pack(&c.y);
            let o = derivative_and_outputs_lanes_on(path, &c.lanes, &y, &packed_inputs(&c.u));
            for i in 0..4 {
                match (o.robot(i), c.models[i].derivative_and_outputs(&c.y[i], c.u[i])) {
                    (Ok((yd, out)), Ok((yd0, out0))) => {
                        assert_eq!(bits(yd), bits(yd0), "{path:?}: case {k}, lane {i}");
                        let out0: [f64; N_OUTPUTS] = out0.to_array();
                        assert_eq!(bits(out), bits(out0), "{path:?}: case {k}, lane {i}");
                        // The energy output is the model's energy (the f64 energy tests apply).
                        assert_eq!(out0[11].to_bits(), c.models[i].energy(&c.y[i]).to_bits());
                    }
                    (Err(_), Err(_)) => {}
                    (a, b) => panic!("{path:?}: case {k}, lane {i}: lanes {a:?}, scalar {b:?}"),
                }
            }
        }
    }
}

#[test]
fn the_scalar_path_is_still_the_f64_only_code_at_random_parameters() {
    // Today's bits do not change: the generic model (parameters now read
    // from precomputed coefficients) against the verbatim pre-generic copy.
    for c in cases(500, 0xb175_0000_0019_0003) {
        for i in 0..4 {
            let old = base::QuatModel::new(*c.models[i].params());
            match (c.models[i].derivative(&c.y[i], c.u[i]), old.derivative(&c.y[i], c.u[i])) {
                (Ok(a), Ok(b)) => assert_eq!(bits(a), bits(b)),
                (Err(_), Err(_)) => {}
                (a, b) => panic!("{a:?} vs {b:?}"),
            }
            if let (Ok(a), Ok(b)) =
                (c.models[i].derivative_and_outputs(&c.y[i], c.u[i]), old.derivative_and_outputs(&c.y[i], c.u[i]))
            {
                assert_eq!(bits(a.0), bits(b.0));
                assert_eq!(a.1.energy.to_bits(), b.1.energy.to_bits());
                assert_eq!(bits(a.1.contact()), bits([b.1.contact_fx, b.1.contact_fy, b.1.contact_fz]));
                assert_eq!(bits([a.1.imu_ax, a.1.imu_ay, a.1.imu_az]), bits([b.1.imu_ax, b.1.imu_ay, b.1.imu_az]));
            }
        }
    }
}

/// The upper triangle of a model's mass matrix (SPD), or with probability
/// about 1/8 a matrix with a negative pivot (not positive definite).
fn random_system(rng: &mut Rng, c: &Case, i: usize) -> ([[f64; 5]; 5], [f64; 5]) {
    let mm = c.models[i].mass_matrix(&c.y[i]);
    let mut m: [[f64; 5]; 5] = std::array::from_fn(|r| std::array::from_fn(|s| mm[(r, s)]));
    if rng.range(0.0, 1.0) < 0.125 {
        let j = (rng.range(0.0, 5.0) as usize).min(4);
        m[j][j] = -m[j][j];
    }
    (m, std::array::from_fn(|_| rng.range(-3.0, 3.0)))
}

#[test]
fn every_lane_of_the_5x5_solve_is_the_scalar_solve_bit_for_bit() {
    let mut rng = Rng::new(0x5017_e5d5_0000_0019);
    let (mut solved, mut refused) = (0, 0);
    for path in available_paths() {
        for c in cases(1000, 0x5017_e5d5_0019_0004) {
            if (0..4).any(|i| !c.y[i].iter().all(|v| v.is_finite()) || c.y[i][2..6].iter().all(|&q| q == 0.0)) {
                continue;
            }
            let sys: [([[f64; 5]; 5], [f64; 5]); 4] = std::array::from_fn(|i| random_system(&mut rng, &c, i));
            let m: [[F64x4; 5]; 5] =
                std::array::from_fn(|r| std::array::from_fn(|s| Lanes(std::array::from_fn(|i| sys[i].0[r][s]))));
            let f: [F64x4; 5] = Lanes::pack(&sys.map(|s| s.1));
            let x = solve_spd5_lanes_on(path, &m, &f);
            for (i, (mi, fi)) in sys.iter().enumerate() {
                let xi = Lanes::lane(&x, i);
                match f64::solve_spd5(mi, fi) {
                    Some(want) => {
                        assert_eq!(bits(xi), bits(want), "{path:?}, lane {i}");
                        solved += 1;
                    }
                    None => {
                        assert!(xi.iter().all(|v| v.is_nan()), "{path:?}, lane {i}: {xi:?}");
                        refused += 1;
                    }
                }
            }
        }
    }
    assert!(solved > 1000 && refused > 100, "{solved} solved, {refused} refused");
}

#[test]
fn two_lanes_agree_as_well() {
    for c in cases(200, 0x2222_0000_0019_0005) {
        let lanes = LaneModel::<2>::from_models(&[c.models[0], c.models[1]]);
        let y: [Lanes<2>; N_QSTATES] = Lanes::pack(&[c.y[0], c.y[1]]);
        let u = Lanes::pack(&[[c.u[0].tau_drive, c.u[0].tau_steer], [c.u[1].tau_drive, c.u[1].tau_steer]]);
        for path in available_paths() {
            let d = derivative_lanes_on(path, &lanes, &y, &u);
            for i in 0..2 {
                let (a, b) = (d.robot(i).map(bits), c.models[i].derivative(&c.y[i], c.u[i]).map(bits));
                assert_eq!(a, b);
            }
        }
    }
}

#[test]
fn the_path_follows_the_environment_variable() {
    assert_eq!(path_for(Some("off")), SimdPath::Portable);
    let detected = available_paths().contains(&SimdPath::Avx2);
    let best = if detected { SimdPath::Avx2 } else { SimdPath::Portable };
    assert_eq!(path_for(None), best);
    assert_eq!(path_for(Some("on")), best);
    // In this process: the variable as it is set, read once.
    let env = std::env::var(SIMD_ENV).ok();
    assert_eq!(simd_path(), path_for(env.as_deref()));
    // The default entry point takes that path and gives the same bits.
    let c = &cases(1, 0xe0e0_0000_0019_0006)[0];
    let (y, u) = (Lanes::pack(&c.y), packed_inputs(&c.u));
    assert_eq!(derivative_lanes(&c.lanes, &y, &u), derivative_lanes_on(simd_path(), &c.lanes, &y, &u));
}

#[test]
fn a_child_process_with_the_variable_off_takes_the_portable_path() {
    if std::env::var(SIMD_ENV).ok().as_deref() == Some("off") {
        // The child itself: the forced fallback is the path in use.
        assert_eq!(simd_path(), SimdPath::Portable);
        return;
    }
    let status = std::process::Command::new(std::env::current_exe().expect("the test binary"))
        .args(["--exact", "a_child_process_with_the_variable_off_takes_the_portable_path", "--quiet"])
        .env(SIMD_ENV, "off")
        .status()
        .expect("run the test binary");
    assert!(status.success());
}

/// One classical RK4 step, generic so that the lanes and the scalar model
/// run the very same arithmetic (`h2` = h/2, `h6` = h/6 given, as `f64 ∘ f64`
/// does not resolve in a body bounded by `f64: Mixed<T>`).
fn rk4_step<T: Scalar>(
    y: &[T; N_QSTATES],
    h: f64,
    h2: f64,
    h6: f64,
    f: impl Fn(&[T; N_QSTATES]) -> [T; N_QSTATES],
) -> [T; N_QSTATES]
where
    f64: Mixed<T>,
{
    let k1 = f(y);
    let k2 = f(&std::array::from_fn(|i| y[i] + h2 * k1[i]));
    let k3 = f(&std::array::from_fn(|i| y[i] + h2 * k2[i]));
    let k4 = f(&std::array::from_fn(|i| y[i] + h * k3[i]));
    std::array::from_fn(|i| y[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

#[test]
fn four_robots_coasting_through_the_pole_on_lanes_conserve_energy_and_match_the_scalar_runs() {
    // The f64 coast test on lanes: random parameters (no damping), no
    // torque, leans at and near the pole; 2000 RK4 steps of 1 ms. Every
    // lane's trajectory equals its scalar run bit for bit, and its energy
    // is conserved to the RK4 error.
    let mut rng = Rng::new(0xc0a5_7000_0019_0007);
    let params: [Params; 4] = std::array::from_fn(|_| {
        let mut p = random_params(&mut rng);
        p.damping_drive = 0.0;
        p.damping_steer = 0.0;
        p
    });
    let models = params.map(QuatModel::new);
    let lanes = LaneModel::new(&params);
    let y0: [QState; 4] = std::array::from_fn(|i| {
        let mut c: [f64; 12] = std::array::from_fn(|_| rng.range(-1.0, 1.0));
        c[2] = FRAC_PI_2 + [0.0, 1e-9, -1e-4, 0.3][i];
        c[6] = rng.range(-0.5, 0.5);
        from_chart(&c)
    });
    let (h, h2, h6) = (1e-3, 0.5e-3, 1e-3 / 6.0);
    let zero_u = [F64x4::splat(0.0); 2];
    for path in available_paths() {
        let mut yl: [F64x4; N_QSTATES] = Lanes::pack(&y0);
        let mut ys = y0;
        let e0: [f64; 4] = std::array::from_fn(|i| models[i].energy(&y0[i]));
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            yl = rk4_step(&yl, h, h2, h6, |y| {
                let d = derivative_lanes_on(path, &lanes, y, &zero_u);
                assert_eq!(d.ok, [true; 4]);
                d.yd
            });
            for i in 0..4 {
                ys[i] = rk4_step(&ys[i], h, h2, h6, |y| models[i].derivative(y, Inputs::default()).expect("finite"));
            }
            let o = derivative_and_outputs_lanes_on(path, &lanes, &yl, &zero_u);
            for i in 0..4 {
                assert_eq!(bits(Lanes::lane(&yl, i)), bits(ys[i]), "{path:?}, robot {i}");
                let scale = e0[i].abs() + params[i].m_pendulum * params[i].g * params[i].l;
                worst = worst.max((o.out[11].0[i] - e0[i]).abs() / scale);
            }
        }
        println!("{path:?}: 4 robots coasting 2 s through the pole, relative energy error {worst:.3e}");
        assert!(worst < 1e-9, "{path:?}: energy error {worst:e}");
    }
}
