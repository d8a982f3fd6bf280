//! The reduced mass matrix of the singularity-free speeds (ω, ḋ, β̇) is well
//! conditioned in every configuration, the axle vertical included.
//!
//! The bound asserted is physical: the rotational kinetic energy alone,
//! I_s|ω|² + ω_Gᵀ I_G ω_G + ω_Pᵀ I_P ω_P with ω_G = ω − ḋ m and
//! ω_P = ω_G + β̇ x_G (m ⊥ x_G, unit vectors), bounds the smallest eigenvalue
//! from below independently of the configuration
//! (`QuatModel::lambda_min_bound`, 0.0764 kg·m² at the defaults), and the
//! largest eigenvalue is below the trace, itself below
//! `QuatModel::trace_bound` (|ρ| ≤ R + l; 7.92 kg·m² at the defaults). So
//! cond(M) ≤ 7.92 / 0.0764 ≈ 104 at the defaults, everywhere. Today's chart
//! (u̇, v̇, φ̇, α̇, β̇) is printed beside it: its condition number grows like
//! 1/cos²(lean).

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays read as the formulas

mod common;

use std::f64::consts::FRAC_PI_2;

use common::{random_params, Rng};
use nalgebra::Matrix5;
use spherebot_plant::chartfree::model::{quaternion_of_angles, QState};
use spherebot_plant::chartfree::QuatModel;
use spherebot_plant::{Inputs, Model, Params};

fn cond(m: &Matrix5<f64>) -> f64 {
    let e = m.symmetric_eigen().eigenvalues;
    let (lo, hi) = e.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    assert!(lo > 0.0, "not positive definite: {e:?}");
    hi / lo
}

/// A configuration: orientation by (heading, lean, spin) (only to build a
/// quaternion), drive angle and tilt; the speeds do not enter M.
fn config(rng: &mut Rng, vertical: bool) -> QState {
    let pi = std::f64::consts::PI;
    let q = if vertical {
        let lean = if rng.unit() < 0.5 { FRAC_PI_2 } else { -FRAC_PI_2 };
        quaternion_of_angles(rng.range(-pi, pi), lean, rng.range(-pi, pi))
    } else {
        // Uniform random rotation (normalised Gaussian-ish quaternion from 4 uniforms).
        let mut q = [0.0; 4];
        for v in q.iter_mut() {
            *v = rng.range(-1.0, 1.0);
        }
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        q.map(|v| v / n)
    };
    let mut y = [0.0; 13];
    y[2..6].copy_from_slice(&q);
    y[6] = rng.range(-pi, pi);
    y[7] = rng.range(-pi, pi);
    y
}

#[test]
fn the_reduced_mass_matrix_is_well_conditioned_everywhere() {
    let mut rng = Rng::new(0xC4A2_7F00_0201);
    let p = Params::default();
    let model = QuatModel::new(p);
    let bound = model.trace_bound() / model.lambda_min_bound();
    let mut worst: f64 = 0.0;
    let mut worst_vertical: f64 = 0.0;
    for k in 0..200_000 {
        let vertical = k % 4 == 0;
        let y = config(&mut rng, vertical);
        let m = model.mass_matrix(&y);
        assert!((m - m.transpose()).norm() <= 1e-14 * m.norm());
        let c = cond(&m);
        assert!(m.trace() <= model.trace_bound() * (1.0 + 1e-12));
        assert!(m.symmetric_eigen().eigenvalues.min() >= model.lambda_min_bound() * (1.0 - 1e-12));
        worst = worst.max(c);
        if vertical {
            worst_vertical = worst_vertical.max(c);
        }
    }
    println!(
        "default parameters, 200000 random configurations (1 in 4 with the axle vertical): largest condition number \
         {worst:.3} (axle vertical: {worst_vertical:.3}); bound trace_bound / lambda_min_bound = {:.3} / {:.4} = {bound:.1}",
        model.trace_bound(),
        model.lambda_min_bound()
    );
    assert!(worst <= bound && bound < 1e3);

    // Today's chart near the pole, for comparison.
    let old = Model::new(p);
    for c in [1e-1f64, 1e-2, 1e-3, 1e-4] {
        let lean = c.acos();
        let y = [0.0, 0.0, lean, 0.3, 0.2, 0.4, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0];
        let (m, _) = old.mass_and_forces(&old.kinematics(&y), Inputs::default());
        let k = cond(&m);
        println!(
            "  Euler-angle chart at cos(lean) = {c:.0e}: condition number {k:.3e} (cos^2 * cond = {:.3})",
            k * c * c
        );
    }
}

#[test]
fn the_bounds_hold_for_random_parameters() {
    let mut rng = Rng::new(0xC4A2_7F00_0202);
    let mut worst_ratio: f64 = 0.0;
    for k in 0..20_000 {
        let p = random_params(&mut rng);
        let model = QuatModel::new(p);
        let y = config(&mut rng, k % 3 == 0);
        let m = model.mass_matrix(&y);
        let e = m.symmetric_eigen().eigenvalues;
        assert!(
            e.min() >= model.lambda_min_bound() * (1.0 - 1e-12),
            "lambda_min {} < bound {}",
            e.min(),
            model.lambda_min_bound()
        );
        assert!(m.trace() <= model.trace_bound() * (1.0 + 1e-12));
        worst_ratio = worst_ratio.max(cond(&m) / (model.trace_bound() / model.lambda_min_bound()));
    }
    println!("random parameters: largest cond / bound = {worst_ratio:.3}");
}
