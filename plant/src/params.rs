//! Physical parameters of the robot (MODEL.md, "Default parameters").

use serde::{Deserialize, Serialize};

use crate::compact::Compact;
use crate::error::ParamError;

/// Physical parameters, named as in MODEL.md. SI units throughout.
///
/// Every field is independent: changing one changes no other. The defaults
/// are the paper's eq. (29) as MODEL.md fixes them.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// `R`: shell radius, m, default 0.3 (paper R).
    pub R: f64,
    /// `l`: distance from the centre C to the pendulum's centre of mass, m, default 0.15 (paper l).
    pub l: f64,
    /// `m_shell`: shell mass, kg, default 25/3 (from the paper's I_s = 2/5·m_s·R²).
    pub m_shell: f64,
    /// `m_gimbal`: gimbal mass, kg, default 32/3 (25 − 6 − m_shell).
    pub m_gimbal: f64,
    /// `m_pendulum`: pendulum mass, kg, default 6 (paper m_p).
    pub m_pendulum: f64,
    /// `I_shell`: shell central moment of inertia (isotropic), kg·m², default 0.3 (paper I_s).
    pub I_shell: f64,
    /// `I_gimbal_x`: gimbal central inertia about its own x axis, kg·m², default 0.1 (paper I_c).
    pub I_gimbal_x: f64,
    /// `I_gimbal_y`: gimbal central inertia about its own y axis (the axle), kg·m², default 0.1.
    pub I_gimbal_y: f64,
    /// `I_gimbal_z`: gimbal central inertia about its own z axis, kg·m², default 0.1.
    pub I_gimbal_z: f64,
    /// `I_pendulum_x`: pendulum inertia about its centre of mass, own x axis, kg·m², default 0.1 (paper I_p).
    pub I_pendulum_x: f64,
    /// `I_pendulum_y`: pendulum inertia about its centre of mass, own y axis, kg·m², default 0.1.
    pub I_pendulum_y: f64,
    /// `I_pendulum_z`: pendulum inertia about its centre of mass, own z axis, kg·m², default 0.1.
    pub I_pendulum_z: f64,
    /// `g`: gravitational acceleration, m/s², default 9.81.
    pub g: f64,
    /// `damping_drive`: viscous damping on the relative rate v̇ − α̇, N·m·s, default 0.
    pub damping_drive: f64,
    /// `damping_steer`: viscous damping on β̇, N·m·s, default 0.
    pub damping_steer: f64,
    /// `friction_coefficient`: Coulomb coefficient for the slip check only, default 1.0.
    pub friction_coefficient: f64,
}

impl Default for Params {
    fn default() -> Self {
        let m_total = 25.0;
        let m_pendulum = 6.0;
        let r: f64 = 0.3;
        let i_shell = 0.3;
        // The paper's own rule I_s = 2/5 m_s R^2 fixes m_shell = 0.3 / (0.4 * 0.09) = 25/3.
        let m_shell = i_shell / (0.4 * r * r);
        Params {
            R: r,
            l: 0.15,
            m_shell,
            m_gimbal: m_total - m_pendulum - m_shell,
            m_pendulum,
            I_shell: i_shell,
            I_gimbal_x: 0.1,
            I_gimbal_y: 0.1,
            I_gimbal_z: 0.1,
            I_pendulum_x: 0.1,
            I_pendulum_y: 0.1,
            I_pendulum_z: 0.1,
            g: 9.81,
            damping_drive: 0.0,
            damping_steer: 0.0,
            friction_coefficient: 1.0,
        }
    }
}

/// Which lower bound a parameter must respect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// finite and > 0
    Positive,
    /// finite and >= 0
    NonNegative,
}

/// One row of the parameter table: public name, unit, description and accessors.
///
/// The FMU's model description, the bus reset message and the scenario files
/// are all generated from [`Params::FIELDS`], so names cannot drift apart.
#[derive(Clone, Copy)]
pub struct ParamField {
    /// Public name (MODEL.md).
    pub name: &'static str,
    /// SI unit symbol as used in the FMU's unit definitions.
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Bound checked by [`Params::validate`].
    pub bound: Bound,
    /// Read the field.
    pub get: fn(&Params) -> f64,
    /// Write the field.
    pub set: fn(&mut Params, f64),
}

impl std::fmt::Debug for ParamField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParamField").field("name", &self.name).finish()
    }
}

macro_rules! param_fields {
    ($( $field:ident, $unit:expr, $bound:ident, $desc:expr; )*) => {
        /// Every parameter, in MODEL.md's order.
        pub const FIELDS: &'static [ParamField] = &[
            $( ParamField {
                name: stringify!($field),
                unit: $unit,
                description: $desc,
                bound: Bound::$bound,
                get: |p| p.$field,
                set: |p, v| p.$field = v,
            }, )*
        ];
    };
}

impl Params {
    param_fields! {
        R, "m", Positive, "shell radius (paper R)";
        l, "m", Positive, "distance from the shell centre to the pendulum's centre of mass (paper l)";
        m_shell, "kg", Positive, "shell mass";
        m_gimbal, "kg", Positive, "gimbal mass (centre of mass at the shell centre)";
        m_pendulum, "kg", Positive, "pendulum (counter-weight) mass";
        I_shell, "kg.m2", Positive, "shell central moment of inertia, isotropic (paper I_s)";
        I_gimbal_x, "kg.m2", Positive, "gimbal central inertia about its x axis";
        I_gimbal_y, "kg.m2", Positive, "gimbal central inertia about its y axis (the axle)";
        I_gimbal_z, "kg.m2", Positive, "gimbal central inertia about its z axis";
        I_pendulum_x, "kg.m2", Positive, "pendulum inertia about its centre of mass, x axis (the tilt axis)";
        I_pendulum_y, "kg.m2", Positive, "pendulum inertia about its centre of mass, y axis";
        I_pendulum_z, "kg.m2", Positive, "pendulum inertia about its centre of mass, z axis (along the rod)";
        g, "m/s2", Positive, "gravitational acceleration";
        damping_drive, "N.m.s", NonNegative, "viscous damping of the drive joint, on the rate spin_rate - swing_rate";
        damping_steer, "N.m.s", NonNegative, "viscous damping of the steer joint, on tilt_rate";
        friction_coefficient, "1", NonNegative, "Coulomb friction coefficient, used only for the slip check";
    }

    /// Look a field up by its public name.
    pub fn field(name: &str) -> Option<&'static ParamField> {
        Self::FIELDS.iter().find(|f| f.name == name)
    }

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

    /// Check every bound of MODEL.md. The error names the field, its value and the bound.
    pub fn validate(&self) -> Result<(), ParamError> {
        for f in Self::FIELDS {
            let v = (f.get)(self);
            let ok = match f.bound {
                Bound::Positive => v.is_finite() && v > 0.0,
                Bound::NonNegative => v.is_finite() && v >= 0.0,
            };
            if !ok {
                let bound = match f.bound {
                    Bound::Positive => "must be finite and > 0",
                    Bound::NonNegative => "must be finite and >= 0",
                };
                return Err(ParamError::OutOfBounds { name: f.name, value: v, bound: bound.to_string() });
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
