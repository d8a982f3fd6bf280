//! States, inputs, initial conditions and outputs, with docs/model.md's public names.

use serde::{Deserialize, Serialize};

use crate::compact::Compact;
pub use crate::names::{InitialConditions, InitialField, Inputs, OutputField, Outputs, N_INPUTS, N_OUTPUTS};

/// The 12 states of docs/model.md: q = (X, Y, u, v, φ, α, β) and the five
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

pub use crate::names::{ix, N_STATES};

/// `State::to_array` and `State::from_array`: each field at its index of [`ix`], written once.
macro_rules! state_arrays {
    ($($f:ident: $i:ident,)*) => {
        /// As a vector in the paper's order (X, Y, u, v, φ, α, β, u̇, v̇, φ̇, α̇, β̇).
        pub fn to_array(&self) -> [f64; N_STATES] {
            let mut a = [0.0; N_STATES];
            $(a[ix::$i] = self.$f;)*
            a
        }

        /// From a vector in the order of [`State::to_array`].
        pub fn from_array(a: &[f64; N_STATES]) -> Self {
            State { $($f: a[ix::$i],)* }
        }
    };
}

impl State {
    state_arrays! {
        x: X, y: Y, lean: LEAN, spin: SPIN, heading: HEADING, swing: SWING, tilt: TILT,
        lean_rate: LEAN_RATE, spin_rate: SPIN_RATE, heading_rate: HEADING_RATE, swing_rate: SWING_RATE,
        tilt_rate: TILT_RATE,
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

impl InitialConditions {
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

impl Inputs {
    /// Both torques.
    pub fn new(tau_drive: f64, tau_steer: f64) -> Self {
        Inputs { tau_drive, tau_steer }
    }

    /// Public names of the inputs, in order.
    pub const NAMES: [&'static str; N_INPUTS] = {
        let mut n = [""; N_INPUTS];
        let mut i = 0;
        while i < N_INPUTS {
            n[i] = Self::FIELDS[i].name;
            i += 1;
        }
        n
    };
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
    // Floats through `Compact`: 1e300 prints as 1e300, not 301 digits.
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

/// Check docs/model.md's validity conditions on a contact force.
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
