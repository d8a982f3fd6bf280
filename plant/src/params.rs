//! Physical parameters of the robot (docs/model.md, "Default parameters").

use crate::compact::Compact;
use crate::error::ParamError;
pub use crate::names::{ParamField, Params, N_PARAMS};

/// Which lower bound a parameter must respect (the two kinds of
/// [`crate::names::Bounds`] the parameters use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// finite and > 0
    Positive,
    /// finite and >= 0
    NonNegative,
}

impl From<Bound> for crate::names::Bounds {
    fn from(b: Bound) -> Self {
        match b {
            Bound::Positive => crate::names::Bounds::POSITIVE,
            Bound::NonNegative => crate::names::Bounds::NON_NEGATIVE,
        }
    }
}

impl Params {
    /// Set a parameter by its public name (no validation; call [`Params::validate`]).
    pub fn set_by_name(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        match Self::field(name) {
            Some(f) => {
                (f.set)(self, value);
                Ok(())
            }
            None => Err(ParamError::Unknown { name: name.to_string() }),
        }
    }

    /// Check every bound of docs/model.md. The error names the field, its value and the bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        for f in Self::FIELDS {
            let v = (f.get)(self);
            if !f.bounds.contains(v) {
                return Err(ParamError::OutOfBounds { name: f.name, value: v, bound: f.bounds.describe() });
            }
        }
        if self.l >= self.R {
            return Err(ParamError::OutOfBounds {
                name: "l",
                value: self.l,
                bound: format!("must be < R = {} (the pendulum fits inside the shell)", Compact(self.R)),
            });
        }
        triangle(
            "gimbal",
            [("I_gimbal_x", self.I_gimbal_x), ("I_gimbal_y", self.I_gimbal_y), ("I_gimbal_z", self.I_gimbal_z)],
        )?;
        triangle(
            "pendulum",
            [
                ("I_pendulum_x", self.I_pendulum_x),
                ("I_pendulum_y", self.I_pendulum_y),
                ("I_pendulum_z", self.I_pendulum_z),
            ],
        )?;
        Ok(())
    }

    /// Total mass m_shell + m_gimbal + m_pendulum, kg.
    pub fn total_mass(&self) -> f64 {
        self.m_shell + self.m_gimbal + self.m_pendulum
    }
}

/// Physical realisability of a central inertia: each principal moment is no
/// larger than the sum of the other two (the triangle inequality).
fn triangle(body: &str, moments: [(&'static str, f64); 3]) -> Result<(), ParamError> {
    for i in 0..3 {
        let (name, v) = moments[i];
        let (n1, a) = moments[(i + 1) % 3];
        let (n2, b) = moments[(i + 2) % 3];
        if v > a + b {
            return Err(ParamError::OutOfBounds {
                name,
                value: v,
                bound: format!("must be <= {n1} + {n2} = {} (a physically realisable {body} inertia)", Compact(a + b)),
            });
        }
    }
    Ok(())
}
