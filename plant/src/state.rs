//! States, inputs, initial conditions and outputs, with MODEL.md's public names.

use serde::{Deserialize, Serialize};

use crate::compact::Compact;

/// The 12 states of MODEL.md: q = (X, Y, u, v, φ, α, β) and the five
/// independent rates q̇2 = (u̇, v̇, φ̇, α̇, β̇). SI units, angles in rad,
/// continuous in time (never wrapped).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct State {
    /// `x`: centre C on the ground plane, m (paper X_c).
    pub x: f64,
    /// `y`: centre C on the ground plane, m (paper Y_c).
    pub y: f64,
    /// `lean`, rad (paper u).
    pub lean: f64,
    /// `spin`: shell about the axle, rad (paper v).
    pub spin: f64,
    /// `heading`, rad (paper φ).
    pub heading: f64,
    /// `swing`: gimbal about the axle, measured from B, rad (paper α).
    pub swing: f64,
    /// `tilt`: pendulum about the gimbal's x axis, rad (paper β).
    pub tilt: f64,
    /// `lean_rate`, rad/s (paper u̇).
    pub lean_rate: f64,
    /// `spin_rate`, rad/s (paper v̇).
    pub spin_rate: f64,
    /// `heading_rate`, rad/s (paper φ̇).
    pub heading_rate: f64,
    /// `swing_rate`, rad/s (paper α̇).
    pub swing_rate: f64,
    /// `tilt_rate`, rad/s (paper β̇).
    pub tilt_rate: f64,
}

/// Number of states.
pub const N_STATES: usize = 12;

impl State {
    /// As a vector in the paper's order (X, Y, u, v, φ, α, β, u̇, v̇, φ̇, α̇, β̇).
    pub fn to_array(&self) -> [f64; N_STATES] {
        [
            self.x,
            self.y,
            self.lean,
            self.spin,
            self.heading,
            self.swing,
            self.tilt,
            self.lean_rate,
            self.spin_rate,
            self.heading_rate,
            self.swing_rate,
            self.tilt_rate,
        ]
    }

    /// From a vector in the order of [`State::to_array`].
    pub fn from_array(a: &[f64; N_STATES]) -> Self {
        State {
            x: a[0],
            y: a[1],
            lean: a[2],
            spin: a[3],
            heading: a[4],
            swing: a[5],
            tilt: a[6],
            lean_rate: a[7],
            spin_rate: a[8],
            heading_rate: a[9],
            swing_rate: a[10],
            tilt_rate: a[11],
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

/// Initial conditions, named with MODEL.md's `0` suffix (all 0 by default).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitialConditions {
    /// `x0`, m.
    pub x0: f64,
    /// `y0`, m.
    pub y0: f64,
    /// `heading0`, rad.
    pub heading0: f64,
    /// `lean0`, rad.
    pub lean0: f64,
    /// `spin0`, rad.
    pub spin0: f64,
    /// `swing0`, rad.
    pub swing0: f64,
    /// `tilt0`, rad.
    pub tilt0: f64,
    /// `heading_rate0`, rad/s.
    pub heading_rate0: f64,
    /// `lean_rate0`, rad/s.
    pub lean_rate0: f64,
    /// `spin_rate0`, rad/s.
    pub spin_rate0: f64,
    /// `swing_rate0`, rad/s.
    pub swing_rate0: f64,
    /// `tilt_rate0`, rad/s.
    pub tilt_rate0: f64,
}

/// One row of the initial-condition table.
#[derive(Clone, Copy)]
pub struct InitialField {
    /// Public name (`lean0`, ...).
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Description.
    pub description: &'static str,
    /// Read.
    pub get: fn(&InitialConditions) -> f64,
    /// Write.
    pub set: fn(&mut InitialConditions, f64),
}

impl std::fmt::Debug for InitialField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InitialField").field("name", &self.name).finish()
    }
}

macro_rules! initial_fields {
    ($( $field:ident, $unit:expr, $desc:expr; )*) => {
        /// Every initial condition, in MODEL.md's order.
        pub const FIELDS: &'static [InitialField] = &[
            $( InitialField {
                name: stringify!($field),
                unit: $unit,
                description: $desc,
                get: |p| p.$field,
                set: |p, v| p.$field = v,
            }, )*
        ];
    };
}

impl InitialConditions {
    initial_fields! {
        x0, "m", "initial x of the shell centre";
        y0, "m", "initial y of the shell centre";
        heading0, "rad", "initial heading";
        lean0, "rad", "initial lean";
        spin0, "rad", "initial spin of the shell about the axle";
        swing0, "rad", "initial swing of the gimbal about the axle";
        tilt0, "rad", "initial tilt of the pendulum relative to the gimbal";
        heading_rate0, "rad/s", "initial heading rate";
        lean_rate0, "rad/s", "initial lean rate";
        spin_rate0, "rad/s", "initial spin rate";
        swing_rate0, "rad/s", "initial swing rate";
        tilt_rate0, "rad/s", "initial tilt rate";
    }

    /// Look a field up by its public name.
    pub fn field(name: &str) -> Option<&'static InitialField> {
        Self::FIELDS.iter().find(|f| f.name == name)
    }

    /// The state these conditions describe.
    pub fn state(&self) -> State {
        State {
            x: self.x0,
            y: self.y0,
            lean: self.lean0,
            spin: self.spin0,
            heading: self.heading0,
            swing: self.swing0,
            tilt: self.tilt0,
            lean_rate: self.lean_rate0,
            spin_rate: self.spin_rate0,
            heading_rate: self.heading_rate0,
            swing_rate: self.swing_rate0,
            tilt_rate: self.tilt_rate0,
        }
    }

    /// The conditions that describe this state.
    pub fn from_state(s: &State) -> Self {
        InitialConditions {
            x0: s.x,
            y0: s.y,
            heading0: s.heading,
            lean0: s.lean,
            spin0: s.spin,
            swing0: s.swing,
            tilt0: s.tilt,
            heading_rate0: s.heading_rate,
            lean_rate0: s.lean_rate,
            spin_rate0: s.spin_rate,
            swing_rate0: s.swing_rate,
            tilt_rate0: s.tilt_rate,
        }
    }
}

/// The two motor torques, held constant over a step (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Inputs {
    /// `tau_drive`: drive torque, N·m (paper τ_α): +τ on the shell, −τ on the gimbal, about the axle.
    pub tau_drive: f64,
    /// `tau_steer`: steer torque, N·m (paper τ_β): +τ on the pendulum, −τ on the gimbal, about the gimbal's x axis.
    pub tau_steer: f64,
}

impl Inputs {
    /// Both torques.
    pub fn new(tau_drive: f64, tau_steer: f64) -> Self {
        Inputs { tau_drive, tau_steer }
    }

    /// Public names of the inputs, in order.
    pub const NAMES: [&'static str; 2] = ["tau_drive", "tau_steer"];
}

/// Every public output of MODEL.md, at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Outputs {
    /// `x`, m.
    pub x: f64,
    /// `y`, m.
    pub y: f64,
    /// `heading`, rad.
    pub heading: f64,
    /// `lean`, rad.
    pub lean: f64,
    /// `spin`, rad.
    pub spin: f64,
    /// `swing`, rad.
    pub swing: f64,
    /// `tilt`, rad.
    pub tilt: f64,
    /// `heading_rate`, rad/s.
    pub heading_rate: f64,
    /// `lean_rate`, rad/s.
    pub lean_rate: f64,
    /// `spin_rate`, rad/s.
    pub spin_rate: f64,
    /// `swing_rate`, rad/s.
    pub swing_rate: f64,
    /// `tilt_rate`, rad/s.
    pub tilt_rate: f64,
    /// `vx`: velocity of C, m/s.
    pub vx: f64,
    /// `vy`: velocity of C, m/s.
    pub vy: f64,
    /// `q_w`: shell orientation quaternion, scalar part.
    pub q_w: f64,
    /// `q_x`.
    pub q_x: f64,
    /// `q_y`.
    pub q_y: f64,
    /// `q_z`.
    pub q_z: f64,
    /// `pendulum_x`: pendulum centre of mass, m.
    pub pendulum_x: f64,
    /// `pendulum_y`, m.
    pub pendulum_y: f64,
    /// `pendulum_z`, m.
    pub pendulum_z: f64,
    /// `energy`: T + P, J (zero at rest with the pendulum's centre of mass at the height of C).
    pub energy: f64,
    /// `contact_fx`: ground force on the shell, N.
    pub contact_fx: f64,
    /// `contact_fy`, N.
    pub contact_fy: f64,
    /// `contact_fz`, N.
    pub contact_fz: f64,
    /// `tau_drive`: the input in force, N·m.
    pub tau_drive: f64,
    /// `tau_steer`: the input in force, N·m.
    pub tau_steer: f64,
}

/// Number of public outputs.
pub const N_OUTPUTS: usize = 27;

/// One row of the output table.
#[derive(Debug, Clone, Copy)]
pub struct OutputField {
    /// Public name.
    pub name: &'static str,
    /// Unit ("1" for dimensionless).
    pub unit: &'static str,
    /// Description.
    pub description: &'static str,
}

impl Outputs {
    /// Every public output in MODEL.md's order (the CSV column order after `t`).
    pub const FIELDS: [OutputField; N_OUTPUTS] = [
        OutputField { name: "x", unit: "m", description: "x of the shell centre C (paper X_c)" },
        OutputField { name: "y", unit: "m", description: "y of the shell centre C (paper Y_c)" },
        OutputField { name: "heading", unit: "rad", description: "heading (paper phi)" },
        OutputField { name: "lean", unit: "rad", description: "lean (paper u)" },
        OutputField { name: "spin", unit: "rad", description: "shell spin about the axle (paper v)" },
        OutputField { name: "swing", unit: "rad", description: "gimbal swing about the axle, from B (paper alpha)" },
        OutputField { name: "tilt", unit: "rad", description: "pendulum tilt relative to the gimbal (paper beta)" },
        OutputField { name: "heading_rate", unit: "rad/s", description: "heading rate" },
        OutputField { name: "lean_rate", unit: "rad/s", description: "lean rate" },
        OutputField { name: "spin_rate", unit: "rad/s", description: "spin rate" },
        OutputField { name: "swing_rate", unit: "rad/s", description: "swing rate" },
        OutputField { name: "tilt_rate", unit: "rad/s", description: "tilt rate" },
        OutputField { name: "vx", unit: "m/s", description: "x velocity of the shell centre" },
        OutputField { name: "vy", unit: "m/s", description: "y velocity of the shell centre" },
        OutputField {
            name: "q_w",
            unit: "1",
            description: "shell orientation quaternion Rz(heading)Rx(lean)Ry(spin), w",
        },
        OutputField { name: "q_x", unit: "1", description: "shell orientation quaternion, x" },
        OutputField { name: "q_y", unit: "1", description: "shell orientation quaternion, y" },
        OutputField { name: "q_z", unit: "1", description: "shell orientation quaternion, z" },
        OutputField { name: "pendulum_x", unit: "m", description: "x of the pendulum's centre of mass" },
        OutputField { name: "pendulum_y", unit: "m", description: "y of the pendulum's centre of mass" },
        OutputField { name: "pendulum_z", unit: "m", description: "height of the pendulum's centre of mass" },
        OutputField {
            name: "energy",
            unit: "J",
            description: "total energy T + P (zero at rest with the pendulum at the height of C)",
        },
        OutputField { name: "contact_fx", unit: "N", description: "ground force on the shell, x" },
        OutputField { name: "contact_fy", unit: "N", description: "ground force on the shell, y" },
        OutputField { name: "contact_fz", unit: "N", description: "ground force on the shell, z (normal force)" },
        OutputField { name: "tau_drive", unit: "N.m", description: "drive torque in force" },
        OutputField { name: "tau_steer", unit: "N.m", description: "steer torque in force" },
    ];

    /// The public names, in order.
    pub fn names() -> impl Iterator<Item = &'static str> {
        Self::FIELDS.iter().map(|f| f.name)
    }

    /// The values in the order of [`Outputs::FIELDS`].
    pub fn to_array(&self) -> [f64; N_OUTPUTS] {
        [
            self.x,
            self.y,
            self.heading,
            self.lean,
            self.spin,
            self.swing,
            self.tilt,
            self.heading_rate,
            self.lean_rate,
            self.spin_rate,
            self.swing_rate,
            self.tilt_rate,
            self.vx,
            self.vy,
            self.q_w,
            self.q_x,
            self.q_y,
            self.q_z,
            self.pendulum_x,
            self.pendulum_y,
            self.pendulum_z,
            self.energy,
            self.contact_fx,
            self.contact_fy,
            self.contact_fz,
            self.tau_drive,
            self.tau_steer,
        ]
    }

    /// The inverse of [`Outputs::to_array`].
    pub fn from_array(a: &[f64; N_OUTPUTS]) -> Self {
        Outputs {
            x: a[0],
            y: a[1],
            heading: a[2],
            lean: a[3],
            spin: a[4],
            swing: a[5],
            tilt: a[6],
            heading_rate: a[7],
            lean_rate: a[8],
            spin_rate: a[9],
            swing_rate: a[10],
            tilt_rate: a[11],
            vx: a[12],
            vy: a[13],
            q_w: a[14],
            q_x: a[15],
            q_y: a[16],
            q_z: a[17],
            pendulum_x: a[18],
            pendulum_y: a[19],
            pendulum_z: a[20],
            energy: a[21],
            contact_fx: a[22],
            contact_fy: a[23],
            contact_fz: a[24],
            tau_drive: a[25],
            tau_steer: a[26],
        }
    }

    /// Value of one output by public name.
    pub fn get(&self, name: &str) -> Option<f64> {
        let i = Self::FIELDS.iter().position(|f| f.name == name)?;
        Some(self.to_array()[i])
    }
}

/// How the contact force says the model's assumptions are violated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ContactViolation {
    /// `contact_fz` ≤ 0: the shell would leave the ground.
    LiftOff {
        /// Time, s.
        time: f64,
        /// Normal force, N.
        fz: f64,
    },
    /// √(fx² + fy²) > μ·fz: the shell would slip.
    Slip {
        /// Time, s.
        time: f64,
        /// Tangential force, N.
        tangential: f64,
        /// Normal force, N.
        fz: f64,
        /// The friction coefficient checked against.
        mu: f64,
    },
}

impl std::fmt::Display for ContactViolation {
    // Floats through `Compact`: 1e300 prints as 1e300, not 301 digits (issue 7 §7).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ContactViolation::LiftOff { time, fz } => write!(
                f,
                "contact lost at t = {} s: normal force contact_fz = {} N <= 0, the shell would lift off \
                 (the model assumes it stays on the ground; results past this point are not physical)",
                Compact(*time),
                Compact(*fz)
            ),
            ContactViolation::Slip { time, tangential, fz, mu } => write!(
                f,
                "slip at t = {} s: tangential contact force {} N exceeds \
                 friction_coefficient * contact_fz = {} * {} N (the model assumes rolling without slipping)",
                Compact(*time),
                Compact(*tangential),
                Compact(*mu),
                Compact(*fz)
            ),
        }
    }
}

/// Check MODEL.md's validity conditions on a contact force.
pub fn check_contact(time: f64, f: [f64; 3], mu: f64) -> Option<ContactViolation> {
    let tangential = f[0].hypot(f[1]);
    if f[2] <= 0.0 {
        Some(ContactViolation::LiftOff { time, fz: f[2] })
    } else if tangential > mu * f[2] {
        Some(ContactViolation::Slip { time, tangential, fz: f[2], mu })
    } else {
        None
    }
}
