//! The singularity-free equations against today's Euler-angle equations
//! (`Model`, the test oracle) in the regular region: random chart states,
//! random anisotropic parameters with damping, random torques. The chart
//! state is mapped to the new state exactly (quaternion of Rz·Rx·Ry, ω in
//! world axes, d = v − α) and the chart accelerations to the derivative of
//! the new speeds exactly (ω̇ = R_B(ω̇_B + ω_B-frame × ω_B)).

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays read as the formulas

mod common;

use common::{norm, random_params, Rng};
use spherebot_plant::chartfree::model::{from_chart, speeds_dot_from_chart, IW};
use spherebot_plant::chartfree::QuatModel;
use spherebot_plant::dynamics::shell_quaternion;
use spherebot_plant::{Inputs, Model, Params};

fn random_chart(rng: &mut Rng, lean: (f64, f64)) -> [f64; 12] {
    let pi = std::f64::consts::PI;
    let mut c = [0.0; 12];
    c[0] = rng.range(-3.0, 3.0);
    c[1] = rng.range(-3.0, 3.0);
    c[2] = rng.range(lean.0, lean.1);
    for v in c.iter_mut().take(7).skip(3) {
        *v = rng.range(-2.0 * pi, 2.0 * pi);
    }
    for v in c.iter_mut().skip(7) {
        *v = rng.range(-5.0, 5.0);
    }
    c
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(b).max(1e-300)
}

#[test]
fn accelerations_match_the_euler_angle_oracle() {
    let mut rng = Rng::new(0xC4A2_7F00_0001);
    let pi = std::f64::consts::PI;
    let n = 3000;
    let (mut worst_acc, mut worst_xy, mut worst_e, mut worst_f, mut worst_p, mut worst_q) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for case in 0..n {
        let p = if case % 10 == 0 { Params::default() } else { random_params(&mut rng) };
        // Both branches of the chart: |u| < 1.3 and u beyond π/2.
        let lean = if case % 3 == 2 { (pi / 2.0 + 0.27, 1.5 * pi - 0.27) } else { (-1.3, 1.3) };
        let c = random_chart(&mut rng, lean);
        let inp = Inputs::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let old = Model::new(p);
        let new = QuatModel::new(p);
        let (_, acc) = old.accelerations(&c, inp).expect("regular chart state");
        let acc: [f64; 5] = acc.into();
        let expect = speeds_dot_from_chart(&c, &acc);
        let y = from_chart(&c);
        let got = new.speeds_dot(&y, inp).expect("finite");
        let e = rel(&got, &expect);
        worst_acc = worst_acc.max(e);
        assert!(e < 1e-10, "case {case}: speeds_dot {got:?} vs oracle {expect:?} ({e:e})\n chart {c:?}\n {p:?}");

        // The full derivative agrees with the chart's (vx, vy) and with the speeds.
        let yd = new.derivative(&y, inp).unwrap();
        let cd = old.derivative(&c, inp).unwrap();
        let exy = rel(&yd[0..2], &cd[0..2]);
        worst_xy = worst_xy.max(if norm(&cd[0..2]) > 1e-9 { exy } else { 0.0 });
        assert!(norm(&cd[0..2]) < 1e-9 || exy < 1e-12, "case {case}: (vx, vy) {exy:e}");
        assert_eq!(&yd[IW..], &got[..], "derivative and speeds_dot disagree");

        // Energy, contact force, pendulum position, quaternion, power.
        let (eo, en) = (old.energy(&c), new.energy(&y));
        let escale = eo.abs() + p.m_pendulum * p.g * p.l;
        worst_e = worst_e.max((eo - en).abs() / escale);
        assert!((eo - en).abs() < 1e-12 * escale, "case {case}: energy {eo} vs {en}");
        let (fo, fnew) = (old.contact_force(&c, inp).unwrap(), new.contact_force(&y, inp).unwrap());
        let ef = rel(&fnew, &fo);
        worst_f = worst_f.max(ef);
        assert!(ef < 1e-10, "case {case}: contact {fnew:?} vs {fo:?}");
        let (po, pn) = (old.pendulum_position(&c), new.pendulum_position(&y));
        let ep = rel(&pn, &po);
        worst_p = worst_p.max(ep);
        assert!(ep < 1e-13, "case {case}: pendulum position");
        let q = shell_quaternion(c[4], c[2], c[3]);
        let eq = rel(&y[2..6], &q);
        worst_q = worst_q.max(eq);
        assert!(eq == 0.0 || eq < 1e-15);
        assert!((old.power(&c, inp) - new.power(&y, inp)).abs() <= 1e-12 * (1.0 + old.power(&c, inp).abs()));
    }
    println!(
        "chart-free vs Euler-angle oracle, {n} random states: max relative difference: accelerations {worst_acc:.3e}, \
         (vx, vy) {worst_xy:.3e}, energy {worst_e:.3e}, contact force {worst_f:.3e}, pendulum position {worst_p:.3e}"
    );
}

/// The comparison can fail: a 1e-6 relative change of one inertia moves the
/// new accelerations far beyond the tolerance above.
#[test]
fn the_oracle_comparison_is_sensitive() {
    let mut rng = Rng::new(0xC4A2_7F00_0002);
    for _ in 0..50 {
        let p = random_params(&mut rng);
        let c = random_chart(&mut rng, (-1.3, 1.3));
        let inp = Inputs::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let (_, acc) = Model::new(p).accelerations(&c, inp).unwrap();
        let expect = speeds_dot_from_chart(&c, &acc.into());
        let mut pp = p;
        pp.I_pendulum_z *= 1.0 + 1e-6;
        let got = QuatModel::new(pp).speeds_dot(&from_chart(&c), inp).unwrap();
        assert!(rel(&got, &expect) > 1e-10, "perturbation not detected");
    }
}
