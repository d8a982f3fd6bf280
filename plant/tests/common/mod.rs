//! Helpers shared by the integration tests: a small deterministic PRNG and
//! random physical parameters. Nothing here uses the plant's dynamics.
#![allow(dead_code)]

use spherebot_plant::Params;

/// SplitMix64: tiny, deterministic, good enough for test sampling.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
}

/// A random anisotropic realisable principal inertia triple.
pub fn random_inertia(rng: &mut Rng) -> [f64; 3] {
    let a = rng.range(0.01, 0.5);
    let b = rng.range(0.01, 0.5);
    // c in [|a - b|, a + b] (strictly inside, so all three triangle inequalities hold).
    let lo = (a - b).abs();
    let hi = a + b;
    let c = rng.range(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo));
    // Shuffle which axis gets which value.
    match rng.next_u64() % 3 {
        0 => [a, b, c],
        1 => [c, a, b],
        _ => [b, c, a],
    }
}

/// Random valid parameters with anisotropic inertias and damping.
pub fn random_params(rng: &mut Rng) -> Params {
    let r = rng.range(0.1, 1.0);
    let ig = random_inertia(rng);
    let ip = random_inertia(rng);
    let p = Params {
        R: r,
        l: r * rng.range(0.05, 0.95),
        m_shell: rng.range(0.5, 20.0),
        m_gimbal: rng.range(0.5, 20.0),
        m_pendulum: rng.range(0.5, 20.0),
        I_shell: rng.range(0.01, 1.0),
        I_gimbal_x: ig[0],
        I_gimbal_y: ig[1],
        I_gimbal_z: ig[2],
        I_pendulum_x: ip[0],
        I_pendulum_y: ip[1],
        I_pendulum_z: ip[2],
        g: rng.range(1.0, 20.0),
        damping_drive: rng.range(0.0, 2.0),
        damping_steer: rng.range(0.0, 2.0),
        friction_coefficient: 1.0,
    };
    p.validate().expect("random params are valid");
    p
}

/// Valid random parameters near the defaults: every default scaled by a
/// factor in [0.5, 2) (zero defaults replaced by a small positive value),
/// redrawn until `Params::validate` accepts them.
pub fn scaled_default_params(rng: &mut Rng) -> Params {
    loop {
        let mut p = Params::default();
        for f in Params::FIELDS {
            let v = (f.get)(&p);
            let v = if v == 0.0 { rng.range(0.0, 0.05) } else { v * rng.range(0.5, 2.0) };
            p.set_by_name(f.name, v).expect("a parameter name");
        }
        if p.validate().is_ok() {
            return p;
        }
    }
}

/// Sup norm of a slice.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// "[1.234e-5, …]".
pub fn sci(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.3e}")).collect();
    format!("[{}]", parts.join(", "))
}
