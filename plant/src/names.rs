//! The one declaration of the public names.
//!
//! Every public name of the plant (inputs, outputs, physical parameters,
//! initial conditions and solver settings) is declared exactly once, in the
//! tables at the end of this file. Each entry carries its name, FMU value
//! reference, unit, paper symbol, description, default, bounds and causality;
//! each output also lists what it depends on. From these declarations the
//! macros below generate:
//!
//! - the structs [`Inputs`], [`Outputs`], [`InitialConditions`], [`Params`]
//!   and [`SolverSettings`] with their documented fields and defaults;
//! - their tables (`FIELDS`), array forms (`to_array`, `from_array`),
//!   look-ups by name (`get`, `field`, `names`) and counts (`N_*`);
//! - the index constants in [`input`], [`output`], [`param`], [`initial`] and
//!   [`solver`], so that no code indexes an array with a bare number.
//!
//! Everything else (the FMU variable table and `modelDescription.xml`, the bus
//! layout and its C and Python bindings, the CSV header) is derived from these
//! tables in turn. Adding an output is one line in [`Outputs`]'s declaration,
//! with a new value reference: a value reference, once given, never changes.
//!
//! The integrator's state and its indices ([`crate::state::ix`]) are not
//! public names; an output's [`Depends::states`] refers to them, so that the
//! dependency lists change with the state in one place.

use serde::{Deserialize, Serialize};

/// Number of states.
pub const N_STATES: usize = 12;

/// Indices into the integrator's state vector ([`crate::state::State::to_array`]). These
/// are the plant's own layout, not public names: they change with the state
/// (an output's [`Depends::states`] refers to them).
pub mod ix {
    /// `x`, m.
    pub const X: usize = 0;
    /// `y`, m.
    pub const Y: usize = 1;
    /// `lean` u, rad.
    pub const LEAN: usize = 2;
    /// `spin` v, rad.
    pub const SPIN: usize = 3;
    /// `heading` φ, rad.
    pub const HEADING: usize = 4;
    /// `swing` α, rad.
    pub const SWING: usize = 5;
    /// `tilt` β, rad.
    pub const TILT: usize = 6;
    /// `lean_rate` u̇, rad/s.
    pub const LEAN_RATE: usize = 7;
    /// `spin_rate` v̇, rad/s.
    pub const SPIN_RATE: usize = 8;
    /// `heading_rate` φ̇, rad/s.
    pub const HEADING_RATE: usize = 9;
    /// `swing_rate` α̇, rad/s.
    pub const SWING_RATE: usize = 10;
    /// `tilt_rate` β̇, rad/s.
    pub const TILT_RATE: usize = 11;
    /// Index of the first of the five independent rates (u̇, v̇, φ̇, α̇, β̇).
    pub const RATES: usize = LEAN_RATE;
}

/// Which integrator advances the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta with equal sub-steps no longer than `max_step`.
    Rk4,
    /// Dormand–Prince 5(4), adaptive, with error control by `rtol` and `atol`.
    #[default]
    Dopri5,
}

impl Integrator {
    /// Name as used in scenario files, the command line and the FMU.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::Dopri5 => "dopri5",
        }
    }

    /// Parse a name (`rk4`, `dopri5`).
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "rk4" => Some(Integrator::Rk4),
            "dopri5" => Some(Integrator::Dopri5),
            _ => None,
        }
    }

    /// The FMU encodes the integrator as an Integer: 0 = dopri5, 1 = rk4.
    pub fn code(self) -> i32 {
        match self {
            Integrator::Dopri5 => 0,
            Integrator::Rk4 => 1,
        }
    }

    /// Inverse of [`Integrator::code`].
    pub fn from_code(c: i32) -> Option<Self> {
        match c {
            0 => Some(Integrator::Dopri5),
            1 => Some(Integrator::Rk4),
            _ => None,
        }
    }
}

/// Number of singularity-free states.
pub const N_QSTATES: usize = 13;

/// FMI 3.0's independent variable `time` (s): the value reference the FMI 3
/// model description gives it (FMI 3 value references are unique over the
/// whole FMU, time included). Not an output of the plant.
pub const TIME_VR: u32 = 900;

/// Who gives a name its value (FMI causality).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the environment during a run (held constant over a step).
    Input,
    /// Computed by the plant.
    Output,
    /// Set before a run starts, fixed during it.
    Parameter,
}

/// One end of an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Limit {
    /// No limit (other than being finite).
    None,
    /// The value may equal the limit.
    Inclusive(f64),
    /// The value must not equal the limit.
    Exclusive(f64),
}

/// The interval a value must lie in. Every value must also be finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower end.
    pub min: Limit,
    /// Upper end.
    pub max: Limit,
}

impl Bounds {
    /// Any finite value.
    pub const FINITE: Bounds = Bounds { min: Limit::None, max: Limit::None };
    /// Finite and > 0.
    pub const POSITIVE: Bounds = Bounds { min: Limit::Exclusive(0.0), max: Limit::None };
    /// Finite and >= 0.
    pub const NON_NEGATIVE: Bounds = Bounds { min: Limit::Inclusive(0.0), max: Limit::None };

    /// Finite and >= `v`.
    pub const fn at_least(v: f64) -> Bounds {
        Bounds { min: Limit::Inclusive(v), max: Limit::None }
    }

    /// Finite and within `lo..=hi`.
    pub const fn inclusive(lo: f64, hi: f64) -> Bounds {
        Bounds { min: Limit::Inclusive(lo), max: Limit::Inclusive(hi) }
    }

    /// True when `v` is finite and within the bounds.
    pub fn contains(&self, v: f64) -> bool {
        let lo = match self.min {
            Limit::None => true,
            Limit::Inclusive(m) => v >= m,
            Limit::Exclusive(m) => v > m,
        };
        let hi = match self.max {
            Limit::None => true,
            Limit::Inclusive(m) => v <= m,
            Limit::Exclusive(m) => v < m,
        };
        v.is_finite() && lo && hi
    }

    /// The bounds in words, as error messages say them: "must be finite and > 0".
    pub fn describe(&self) -> String {
        let mut s = String::from("must be finite");
        match self.min {
            Limit::None => {}
            Limit::Inclusive(m) => s.push_str(&format!(" and >= {m}")),
            Limit::Exclusive(m) => s.push_str(&format!(" and > {m}")),
        }
        match self.max {
            Limit::None => {}
            Limit::Inclusive(m) => s.push_str(&format!(" and <= {m}")),
            Limit::Exclusive(m) => s.push_str(&format!(" and < {m}")),
        }
        s
    }
}

/// What an output depends on at the same instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Depends {
    /// Indices into [`Inputs::FIELDS`] of the inputs the output depends on
    /// directly (direct feedthrough).
    pub inputs: &'static [usize],
    /// Indices into the integrator's state ([`crate::state::ix`]) the output
    /// depends on.
    pub states: &'static [usize],
}

impl Depends {
    /// Depends on nothing (inputs, parameters, initial conditions).
    pub const NONE: Depends = Depends { inputs: &[], states: &[] };
}

/// One declared name of a group of `f64` values held in the struct `T`.
pub struct Field<T: 'static> {
    /// Public name.
    pub name: &'static str,
    /// FMU value reference: given once, never changed or reused.
    /// `None`: not an FMU variable.
    pub vr: Option<u32>,
    /// SI unit symbol as the FMU's unit definitions spell it ("1": dimensionless).
    pub unit: &'static str,
    /// The paper's symbol (ASCII), empty when the paper has none.
    pub symbol: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Causality.
    pub causality: Causality,
    /// Default value (`None` for outputs, which are computed).
    pub default: Option<f64>,
    /// Bounds the value must respect (checked by the group's `validate`).
    pub bounds: Bounds,
    /// For outputs, what it depends on; [`Depends::NONE`] otherwise.
    pub depends: Depends,
    /// Read the field.
    pub get: fn(&T) -> f64,
    /// Write the field.
    pub set: fn(&mut T, f64),
}

impl<T> Clone for Field<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Field<T> {}

impl<T> std::fmt::Debug for Field<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Field")
            .field("name", &self.name)
            .field("vr", &self.vr)
            .field("unit", &self.unit)
            .field("causality", &self.causality)
            .finish()
    }
}

/// A physical parameter's row ([`Params::FIELDS`]).
pub type ParamField = Field<Params>;
/// An initial condition's row ([`InitialConditions::FIELDS`]).
pub type InitialField = Field<InitialConditions>;
/// An output's row ([`Outputs::FIELDS`]).
pub type OutputField = Field<Outputs>;
/// An input's row ([`Inputs::FIELDS`]).
pub type InputField = Field<Inputs>;

/// An optional row entry: `-` for none.
/// `pub mod $m` with one `usize` constant per name: its position in the list
/// (the index of a field in its table and array form).
macro_rules! index_module {
    ($(#[doc = $doc:expr])* $m:ident { $($f:ident),* }) => {
        $(#[doc = $doc])*
        #[allow(non_upper_case_globals)]
        pub mod $m {
            #[allow(non_camel_case_types, dead_code, clippy::upper_case_acronyms)]
            enum Position { $($f),* }
            $(
                #[doc = concat!("Index of `", stringify!($f), "`.")]
                pub const $f: usize = Position::$f as usize;
            )*
        }
    };
}
pub(crate) use index_module;

macro_rules! opt {
    (-) => {
        None
    };
    ($x:tt) => {
        Some($x)
    };
}

/// The paper symbol of a row: `-` for none.
macro_rules! symbol {
    (-) => {
        ""
    };
    ($s:literal) => {
        $s
    };
}

/// Part of a field's rustdoc: the paper symbol.
macro_rules! symbol_doc {
    (-) => {
        ""
    };
    ($s:literal) => {
        concat!(", paper ", $s)
    };
}

/// Part of a field's rustdoc: the default.
macro_rules! default_doc {
    (-) => {
        ""
    };
    ($d:tt) => {
        concat!(", default ", stringify!($d))
    };
}

/// The rustdoc of a row's struct field.
macro_rules! field_doc {
    ($f:ident, $unit:literal, $sym:tt, $desc:literal, $def:tt) => {
        concat!("`", stringify!($f), "`: ", $desc, "; unit ", $unit, symbol_doc!($sym), default_doc!($def), ".")
    };
}

/// Generates one group of `f64` names: the struct, its `FIELDS` table, the
/// array forms and the index module. Rows are
/// `name: vr, unit, symbol, description, default, bounds, [inputs], [states];`
/// (`vr` and `default` as `Option`s).
macro_rules! f64_group {
    (
        $(#[$meta:meta])*
        struct $ty:ident, count $n:ident, index $idx:ident, causality $caus:ident, default $dflt:ident {
            $(
                $f:ident : $vr:tt, $unit:literal, $sym:tt, $desc:literal, $def:tt, $bounds:expr,
                [$($din:ident),*], [$($dst:ident),*];
            )*
        }
    ) => {
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        $(#[$meta])*
        pub struct $ty {
            $(
                #[doc = field_doc!($f, $unit, $sym, $desc, $def)]
                pub $f: f64,
            )*
        }

        #[doc = concat!("Number of fields of [`", stringify!($ty), "`].")]
        pub const $n: usize = [$(stringify!($f)),*].len();

        index_module! {
            #[doc = concat!("Index of each field of [`", stringify!($ty), "`] in its `FIELDS` table and array form.")]
            $idx { $($f),* }
        }

        impl $ty {
            #[doc = concat!("Every field of [`", stringify!($ty), "`], in declaration order (the order of the array form).")]
            pub const FIELDS: &'static [Field<$ty>; $n] = &[
                $( Field {
                    name: stringify!($f),
                    vr: opt!($vr),
                    unit: $unit,
                    symbol: symbol!($sym),
                    description: $desc,
                    causality: Causality::$caus,
                    default: opt!($def),
                    bounds: $bounds,
                    depends: Depends { inputs: &[$(input::$din),*], states: &[$(ix::$dst),*] },
                    get: |s| s.$f,
                    set: |s, v| s.$f = v,
                }, )*
            ];

            /// The public names, in order.
            pub fn names() -> impl Iterator<Item = &'static str> {
                Self::FIELDS.iter().map(|f| f.name)
            }

            /// Look a field up by its public name.
            pub fn field(name: &str) -> Option<&'static Field<$ty>> {
                Self::FIELDS.iter().find(|f| f.name == name)
            }

            /// The values in the order of `FIELDS`.
            pub fn to_array(&self) -> [f64; $n] {
                [$(self.$f),*]
            }

            /// The inverse of `to_array`.
            pub fn from_array(a: &[f64; $n]) -> Self {
                $ty { $($f: a[$idx::$f]),* }
            }

            /// Value of one field by public name.
            pub fn get(&self, name: &str) -> Option<f64> {
                Self::field(name).map(|f| (f.get)(self))
            }
        }

        f64_group!(@default $dflt $ty { $($f: opt!($def)),* });
    };
    (@default declared $ty:ident { $($f:ident : $def:expr),* }) => {
        impl Default for $ty {
            /// The declared defaults.
            fn default() -> Self {
                $ty { $($f: match $def { Some(v) => v, None => 0.0 }),* }
            }
        }
    };
    (@default zero $ty:ident { $($f:ident : $def:expr),* }) => {
        impl Default for $ty {
            /// All zero.
            fn default() -> Self {
                $ty { $($f: 0.0),* }
            }
        }
    };
}

/// A solver setting's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A real number.
    Real(f64),
    /// An integer (an enumeration's code, a count).
    Integer(i64),
}

/// How a solver setting's type shows as a [`Value`], and back.
pub trait AsValue: Sized {
    /// The value.
    fn as_value(&self) -> Value;
    /// The setting of a value: `None` for a value of the wrong kind (a real
    /// for an integer setting or the reverse), a negative count or an
    /// unknown enumeration code. Bounds are [`SolverSettings::validate`]'s.
    fn from_value(v: Value) -> Option<Self>;
}

impl AsValue for f64 {
    fn as_value(&self) -> Value {
        Value::Real(*self)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Real(x) => Some(x),
            Value::Integer(_) => None,
        }
    }
}

impl AsValue for u64 {
    fn as_value(&self) -> Value {
        Value::Integer(i64::try_from(*self).unwrap_or(i64::MAX))
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Integer(n) => u64::try_from(n).ok(),
            Value::Real(_) => None,
        }
    }
}

impl AsValue for Integrator {
    fn as_value(&self) -> Value {
        Value::Integer(self.code() as i64)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Integer(n) => i32::try_from(n).ok().and_then(Integrator::from_code),
            Value::Real(_) => None,
        }
    }
}

/// A solver setting's row ([`SolverSettings::FIELDS`]).
#[derive(Clone, Copy)]
pub struct SolverField {
    /// Public name.
    pub name: &'static str,
    /// FMU value reference (`None`: not an FMU variable).
    pub vr: Option<u32>,
    /// Unit ("1" dimensionless, "" for an enumeration).
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Bounds (of the value, or of the enumeration's code).
    pub bounds: Bounds,
    /// True for an integer-valued setting.
    pub integer: bool,
    /// Read the setting.
    pub get: fn(&SolverSettings) -> Value,
    /// Write the setting; `false` (nothing written) for a value
    /// [`AsValue::from_value`] refuses.
    pub set: fn(&mut SolverSettings, Value) -> bool,
}

impl SolverField {
    /// The default, from [`SolverSettings::default`].
    pub fn default_value(&self) -> Value {
        (self.get)(&SolverSettings::default())
    }
}

impl std::fmt::Debug for SolverField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolverField").field("name", &self.name).field("vr", &self.vr).finish()
    }
}

/// Generates [`SolverSettings`], its `FIELDS` table and the [`solver`] index module.
macro_rules! solver_group {
    (
        $(#[$meta:meta])*
        struct $ty:ident {
            $(
                $(#[doc = $doc:literal])*
                $f:ident : $fty:ty = $def:expr, $vr:expr, $unit:literal, $integer:literal, $bounds:expr, $desc:literal;
            )*
        }
    ) => {
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        $(#[$meta])*
        pub struct $ty {
            $( $(#[doc = $doc])* pub $f: $fty, )*
        }

        impl $ty {
            /// The declared defaults, as a constant.
            pub const DEFAULT: $ty = $ty { $($f: $def),* };
        }

        impl Default for $ty {
            fn default() -> Self {
                Self::DEFAULT
            }
        }

        index_module! {
            #[doc = "Index of each solver setting in [`SolverSettings::FIELDS`]."]
            solver { $($f),* }
        }

        /// Number of solver settings.
        pub const N_SOLVER: usize = [$(stringify!($f)),*].len();

        impl $ty {
            /// Every solver setting, in declaration order (the bus layout's order).
            pub const FIELDS: &'static [SolverField; N_SOLVER] = &[
                $( SolverField {
                    name: stringify!($f),
                    vr: $vr,
                    unit: $unit,
                    description: $desc,
                    bounds: $bounds,
                    integer: $integer,
                    get: |s| AsValue::as_value(&s.$f),
                    set: |s, v| match AsValue::from_value(v) {
                        Some(x) => {
                            s.$f = x;
                            true
                        }
                        None => false,
                    },
                }, )*
            ];

            /// Look a setting up by its public name.
            pub fn field(name: &str) -> Option<&'static SolverField> {
                Self::FIELDS.iter().find(|f| f.name == name)
            }
        }
    };
}

// The shell's mass follows from the paper's own rule I_s = 2/5 m_s R²:
// m_shell = 0.3 / (0.4 · 0.3²) = 25/3; the gimbal takes the rest of 25 kg.
const M_SHELL: f64 = 0.3 / (0.4 * 0.3 * 0.3);
const M_GIMBAL: f64 = 25.0 - 6.0 - M_SHELL;

// ---------------------------------------------------------------------------
// The declarations. A value reference, once given, is never changed or reused.
// ---------------------------------------------------------------------------

f64_group! {
    /// The two motor torques, held constant over a step (zero-order hold).
    #[serde(default, deny_unknown_fields)]
    struct Inputs, count N_INPUTS, index input, causality Input, default declared {
        tau_drive: 0, "N.m", "tau_alpha", "drive torque, N.m (paper tau_alpha): +tau on the shell, -tau on the gimbal, about the axle", 0.0, Bounds::FINITE, [], [];
        tau_steer: 1, "N.m", "tau_beta", "steer torque, N.m (paper tau_beta): +tau on the pendulum, -tau on the gimbal, about the gimbal's x axis", 0.0, Bounds::FINITE, [], [];
    }
}

f64_group! {
    /// Every public output, at one instant. The FMU exposes all but the two
    /// input echoes `tau_drive` and `tau_steer` (which have no value reference).
    struct Outputs, count N_OUTPUTS, index output, causality Output, default zero {
        x: 100, "m", "X_c", "x of the shell centre C (paper X_c)", -, Bounds::FINITE, [], [X];
        y: 101, "m", "Y_c", "y of the shell centre C (paper Y_c)", -, Bounds::FINITE, [], [Y];
        heading: 102, "rad", "phi", "heading (paper phi)", -, Bounds::FINITE, [], [HEADING];
        lean: 103, "rad", "u", "lean (paper u)", -, Bounds::FINITE, [], [LEAN];
        spin: 104, "rad", "v", "shell spin about the axle (paper v)", -, Bounds::FINITE, [], [SPIN];
        swing: 105, "rad", "alpha", "gimbal swing about the axle, from B (paper alpha)", -, Bounds::FINITE, [], [SWING];
        tilt: 106, "rad", "beta", "pendulum tilt relative to the gimbal (paper beta)", -, Bounds::FINITE, [], [TILT];
        heading_rate: 107, "rad/s", "phi_dot", "heading rate", -, Bounds::FINITE, [], [HEADING_RATE];
        lean_rate: 108, "rad/s", "u_dot", "lean rate", -, Bounds::FINITE, [], [LEAN_RATE];
        spin_rate: 109, "rad/s", "v_dot", "spin rate", -, Bounds::FINITE, [], [SPIN_RATE];
        swing_rate: 110, "rad/s", "alpha_dot", "swing rate", -, Bounds::FINITE, [], [SWING_RATE];
        tilt_rate: 111, "rad/s", "beta_dot", "tilt rate", -, Bounds::FINITE, [], [TILT_RATE];
        vx: 112, "m/s", "X_c_dot", "x velocity of the shell centre", -, Bounds::FINITE, [], [HEADING, LEAN, LEAN_RATE, SPIN_RATE];
        vy: 113, "m/s", "Y_c_dot", "y velocity of the shell centre", -, Bounds::FINITE, [], [HEADING, LEAN, LEAN_RATE, SPIN_RATE];
        q_w: 114, "1", -, "shell orientation quaternion Rz(heading)Rx(lean)Ry(spin), w", -, Bounds::FINITE, [], [HEADING, LEAN, SPIN];
        q_x: 115, "1", -, "shell orientation quaternion, x", -, Bounds::FINITE, [], [HEADING, LEAN, SPIN];
        q_y: 116, "1", -, "shell orientation quaternion, y", -, Bounds::FINITE, [], [HEADING, LEAN, SPIN];
        q_z: 117, "1", -, "shell orientation quaternion, z", -, Bounds::FINITE, [], [HEADING, LEAN, SPIN];
        pendulum_x: 118, "m", -, "x of the pendulum's centre of mass", -, Bounds::FINITE, [], [X, HEADING, LEAN, SWING, TILT];
        pendulum_y: 119, "m", -, "y of the pendulum's centre of mass", -, Bounds::FINITE, [], [Y, HEADING, LEAN, SWING, TILT];
        pendulum_z: 120, "m", -, "height of the pendulum's centre of mass", -, Bounds::FINITE, [], [LEAN, SWING, TILT];
        energy: 121, "J", "T + P", "total energy T + P (zero at rest with the pendulum at the height of C)", -, Bounds::FINITE, [], [LEAN, SWING, TILT, LEAN_RATE, SPIN_RATE, HEADING_RATE, SWING_RATE, TILT_RATE];
        contact_fx: 122, "N", -, "ground force on the shell, x", -, Bounds::FINITE, [tau_drive, tau_steer], [HEADING, LEAN, SWING, TILT, LEAN_RATE, SPIN_RATE, HEADING_RATE, SWING_RATE, TILT_RATE];
        contact_fy: 123, "N", -, "ground force on the shell, y", -, Bounds::FINITE, [tau_drive, tau_steer], [HEADING, LEAN, SWING, TILT, LEAN_RATE, SPIN_RATE, HEADING_RATE, SWING_RATE, TILT_RATE];
        contact_fz: 124, "N", -, "ground force on the shell, z (normal force)", -, Bounds::FINITE, [tau_drive, tau_steer], [LEAN, SWING, TILT, LEAN_RATE, SPIN_RATE, HEADING_RATE, SWING_RATE, TILT_RATE];
        tau_drive: -, "N.m", "tau_alpha", "drive torque in force", -, Bounds::FINITE, [tau_drive], [];
        tau_steer: -, "N.m", "tau_beta", "steer torque in force", -, Bounds::FINITE, [tau_steer], [];
        drive_angle: 125, "rad", "v - alpha", "drive encoder: the shell relative to the gimbal about the axle", -, Bounds::FINITE, [], [SPIN, SWING];
        drive_rate: 126, "rad/s", "v_dot - alpha_dot", "drive encoder rate", -, Bounds::FINITE, [], [SPIN_RATE, SWING_RATE];
        shell_wx: 127, "rad/s", "omega_S", "shell angular velocity, world x", -, Bounds::FINITE, [], [HEADING, LEAN, LEAN_RATE, SPIN_RATE];
        shell_wy: 128, "rad/s", "omega_S", "shell angular velocity, world y", -, Bounds::FINITE, [], [HEADING, LEAN, LEAN_RATE, SPIN_RATE];
        shell_wz: 129, "rad/s", "omega_S", "shell angular velocity, world z", -, Bounds::FINITE, [], [LEAN, SPIN_RATE, HEADING_RATE];
        imu_wx: 130, "rad/s", -, "gyroscope on the gimbal: gimbal angular velocity, gimbal x", -, Bounds::FINITE, [], [LEAN, SWING, LEAN_RATE, HEADING_RATE];
        imu_wy: 131, "rad/s", -, "gyroscope on the gimbal: gimbal angular velocity, gimbal y (the axle)", -, Bounds::FINITE, [], [LEAN, HEADING_RATE, SWING_RATE];
        imu_wz: 132, "rad/s", -, "gyroscope on the gimbal: gimbal angular velocity, gimbal z", -, Bounds::FINITE, [], [LEAN, SWING, LEAN_RATE, HEADING_RATE];
        imu_ax: 133, "m/s2", -, "accelerometer on the gimbal at C: specific force, gimbal x", -, Bounds::FINITE, [tau_drive, tau_steer], [LEAN, SWING, TILT, LEAN_RATE, SPIN_RATE, HEADING_RATE, SWING_RATE, TILT_RATE];
        imu_ay: 134, "m/s2", -, "accelerometer on the gimbal at C: specific force, gimbal y", -, Bounds::FINITE, [tau_drive, tau_steer], [LEAN, SWING, TILT, LEAN_RATE, SPIN_RATE, HEADING_RATE, SWING_RATE, TILT_RATE];
        imu_az: 135, "m/s2", -, "accelerometer on the gimbal at C: specific force, gimbal z", -, Bounds::FINITE, [tau_drive, tau_steer], [LEAN, SWING, TILT, LEAN_RATE, SPIN_RATE, HEADING_RATE, SWING_RATE, TILT_RATE];
    }
}

f64_group! {
    /// Physical parameters. SI units throughout.
    ///
    /// Every field is independent: changing one changes no other. The defaults
    /// are the paper's eq. (29).
    #[allow(non_snake_case)]
    #[serde(default, deny_unknown_fields)]
    struct Params, count N_PARAMS, index param, causality Parameter, default declared {
        R: 200, "m", "R", "shell radius (paper R)", 0.3, Bounds::POSITIVE, [], [];
        l: 201, "m", "l", "distance from the shell centre to the pendulum's centre of mass (paper l)", 0.15, Bounds::POSITIVE, [], [];
        m_shell: 202, "kg", "m_s", "shell mass", M_SHELL, Bounds::POSITIVE, [], [];
        m_gimbal: 203, "kg", -, "gimbal mass (centre of mass at the shell centre)", M_GIMBAL, Bounds::POSITIVE, [], [];
        m_pendulum: 204, "kg", "m_p", "pendulum (counter-weight) mass", 6.0, Bounds::POSITIVE, [], [];
        I_shell: 205, "kg.m2", "I_s", "shell central moment of inertia, isotropic (paper I_s)", 0.3, Bounds::POSITIVE, [], [];
        I_gimbal_x: 206, "kg.m2", "I_c", "gimbal central inertia about its x axis", 0.1, Bounds::POSITIVE, [], [];
        I_gimbal_y: 207, "kg.m2", -, "gimbal central inertia about its y axis (the axle)", 0.1, Bounds::POSITIVE, [], [];
        I_gimbal_z: 208, "kg.m2", -, "gimbal central inertia about its z axis", 0.1, Bounds::POSITIVE, [], [];
        I_pendulum_x: 209, "kg.m2", "I_p", "pendulum inertia about its centre of mass, x axis (the tilt axis)", 0.1, Bounds::POSITIVE, [], [];
        I_pendulum_y: 210, "kg.m2", -, "pendulum inertia about its centre of mass, y axis", 0.1, Bounds::POSITIVE, [], [];
        I_pendulum_z: 211, "kg.m2", -, "pendulum inertia about its centre of mass, z axis (along the rod)", 0.1, Bounds::POSITIVE, [], [];
        g: 212, "m/s2", "g", "gravitational acceleration", 9.81, Bounds::POSITIVE, [], [];
        damping_drive: 213, "N.m.s", -, "viscous damping of the drive joint, on the rate spin_rate - swing_rate", 0.0, Bounds::NON_NEGATIVE, [], [];
        damping_steer: 214, "N.m.s", -, "viscous damping of the steer joint, on tilt_rate", 0.0, Bounds::NON_NEGATIVE, [], [];
        friction_coefficient: 215, "1", "mu", "Coulomb friction coefficient, used only for the slip check", 1.0, Bounds::NON_NEGATIVE, [], [];
    }
}

f64_group! {
    /// Initial conditions, named with a `0` suffix (all 0 by default).
    #[serde(default, deny_unknown_fields)]
    struct InitialConditions, count N_INITIAL, index initial, causality Parameter, default declared {
        x0: 300, "m", "X_c(0)", "initial x of the shell centre", 0.0, Bounds::FINITE, [], [];
        y0: 301, "m", "Y_c(0)", "initial y of the shell centre", 0.0, Bounds::FINITE, [], [];
        heading0: 302, "rad", "phi(0)", "initial heading", 0.0, Bounds::FINITE, [], [];
        lean0: 303, "rad", "u(0)", "initial lean", 0.0, Bounds::FINITE, [], [];
        spin0: 304, "rad", "v(0)", "initial spin of the shell about the axle", 0.0, Bounds::FINITE, [], [];
        swing0: 305, "rad", "alpha(0)", "initial swing of the gimbal about the axle", 0.0, Bounds::FINITE, [], [];
        tilt0: 306, "rad", "beta(0)", "initial tilt of the pendulum relative to the gimbal", 0.0, Bounds::FINITE, [], [];
        heading_rate0: 307, "rad/s", "phi_dot(0)", "initial heading rate", 0.0, Bounds::FINITE, [], [];
        lean_rate0: 308, "rad/s", "u_dot(0)", "initial lean rate", 0.0, Bounds::FINITE, [], [];
        spin_rate0: 309, "rad/s", "v_dot(0)", "initial spin rate", 0.0, Bounds::FINITE, [], [];
        swing_rate0: 310, "rad/s", "alpha_dot(0)", "initial swing rate", 0.0, Bounds::FINITE, [], [];
        tilt_rate0: 311, "rad/s", "beta_dot(0)", "initial tilt rate", 0.0, Bounds::FINITE, [], [];
    }
}

solver_group! {
    /// Solver settings. The defaults are accurate (`paper-fig3` to better
    /// than 1e-6 over 10 s) without tuning.
    struct SolverSettings {
        /// Integrator, default `dopri5`.
        integrator: Integrator = Integrator::Dopri5, Some(403), "", true, Bounds::inclusive(0.0, 1.0),
            "integrator: 0 = dopri5 (adaptive Dormand-Prince 5(4), default), 1 = rk4 (fixed step max_step)";
        /// Relative tolerance of the adaptive integrator, default 1e-10.
        rtol: f64 = 1e-10, Some(400), "1", false, Bounds::POSITIVE,
            "relative tolerance of dopri5; a tolerance given to fmi2SetupExperiment replaces it unless rtol was set";
        /// Absolute tolerance of the adaptive integrator (m, rad, rad/s alike), default 1e-10.
        atol: f64 = 1e-10, Some(401), "1", false, Bounds::POSITIVE,
            "absolute tolerance of dopri5 (m, rad, rad/s alike)";
        /// Largest internal step, s; 0 (the default) means the integrator's own
        /// default: 1 ms for RK4, 50 ms for dopri5 (see [`SolverSettings::step_limit`]).
        /// RK4 takes the smallest number of equal sub-steps no longer than this;
        /// the adaptive integrator never steps further.
        max_step: f64 = 0.0, Some(402), "s", false, Bounds::NON_NEGATIVE,
            "largest internal integrator step (the rk4 step), independent of the communication step; 0 = the integrator's default (rk4: 1 ms, dopri5: 50 ms)";
        /// Smallest step the adaptive integrator may take before it gives up, s, default 1e-12.
        min_step: f64 = 1e-12, None, "s", false, Bounds::POSITIVE,
            "smallest step dopri5 may take before it gives up";
        /// Most internal steps (accepted or rejected) in one call of `step`,
        /// default 500 000: about 1 s of work for one step on one core
        /// (docs/benchmarks.md), the bus plant's step budget.
        max_steps: u64 = 500_000, None, "1", true, Bounds::at_least(1.0),
            "most internal steps (accepted or rejected) in one step";
    }
}

// ---------------------------------------------------------------------------
// The continuous states of the FMU's Model Exchange interface.
// ---------------------------------------------------------------------------

/// One continuous state of the singularity-free formulation
/// ([`crate::chartfree::model`], the same order), as a Model Exchange FMU
/// exposes it: the state and its derivative, each a variable with its own
/// value reference. The states are named `state_<name>` after the
/// chart-free name of the quantity (`x`, `q_w`, `shell_wx`, …) because an
/// output of that name already exists and names are unique; the quaternion
/// state is the integrated (not normalised) quaternion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateName {
    /// Variable name of the state.
    pub name: &'static str,
    /// Variable name of its derivative, `der(<name>)`.
    pub der_name: &'static str,
    /// Value reference of the state.
    pub vr: u32,
    /// Value reference of the derivative.
    pub der_vr: u32,
    /// Unit of the state.
    pub unit: &'static str,
    /// Unit of the derivative.
    pub der_unit: &'static str,
    /// Nominal value (the scale an integrator's absolute tolerance is taken
    /// relative to).
    pub nominal: f64,
    /// One-line description.
    pub description: &'static str,
}

macro_rules! state_names {
    ($($name:ident, $vr:literal, $dvr:literal, $unit:literal, $dunit:literal, $nom:expr, $desc:literal;)*) => {
        index_module! {
            #[doc = "Index of each continuous state (`state_<name>`) in [`STATES`] and the singularity-free state array (the `IX`, `IQ`, … of the chart-free model are these)."]
            qix { $($name),* }
        }

        /// The 13 continuous states, in the order of the singularity-free
        /// state ([`qix`]).
        pub const STATES: [StateName; N_QSTATES] = [
            $( StateName {
                name: concat!("state_", stringify!($name)),
                der_name: concat!("der(state_", stringify!($name), ")"),
                vr: $vr,
                der_vr: $dvr,
                unit: $unit,
                der_unit: $dunit,
                nominal: $nom,
                description: $desc,
            }, )*
        ];
    };
}

// All nominals are 1: in SI units every state of this robot is of order one
// (R = 0.3 m, rates of a few rad/s, a unit quaternion), the plant's own
// absolute tolerance is applied to them alike, and x, y grow with the
// distance rolled, which an integrator's relative tolerance then covers.
state_names! {
    x, 500, 600, "m", "m/s", 1.0, "x of the shell centre C";
    y, 501, 601, "m", "m/s", 1.0, "y of the shell centre C";
    q_w, 502, 602, "1", "1/s", 1.0, "shell orientation quaternion as integrated (not normalised), w";
    q_x, 503, 603, "1", "1/s", 1.0, "shell orientation quaternion as integrated, x";
    q_y, 504, 604, "1", "1/s", 1.0, "shell orientation quaternion as integrated, y";
    q_z, 505, 605, "1", "1/s", 1.0, "shell orientation quaternion as integrated, z";
    drive_angle, 506, 606, "rad", "rad/s", 1.0, "the shell relative to the gimbal about the axle";
    tilt, 507, 607, "rad", "rad/s", 1.0, "pendulum tilt relative to the gimbal";
    shell_wx, 508, 608, "rad/s", "rad/s2", 1.0, "shell angular velocity, world x";
    shell_wy, 509, 609, "rad/s", "rad/s2", 1.0, "shell angular velocity, world y";
    shell_wz, 510, 610, "rad/s", "rad/s2", 1.0, "shell angular velocity, world z";
    drive_rate, 511, 611, "rad/s", "rad/s2", 1.0, "drive encoder rate";
    tilt_rate, 512, 612, "rad/s", "rad/s2", 1.0, "pendulum tilt rate";
}
