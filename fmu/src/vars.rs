//! The one table of FMU variables. The model description XML, the GUID and
//! the binary's value-reference lookup are all derived from [`variables`], so
//! they cannot disagree.

use spherebot_plant::chartfree::model::{IB, IBD, ID, IDD, IQ, IW, IX, IY};
use spherebot_plant::chartfree::N_QSTATES;
use spherebot_plant::names::{input, output, param, solver, Field, Limit, Value, STATES};
use spherebot_plant::{InitialConditions, Inputs, Outputs, Params, SolverSettings};

/// The model identifier: the name of the shared library inside the FMU.
pub const MODEL_IDENTIFIER: &str = "SphericalRobot";

const fn vr_of(vr: Option<u32>) -> u32 {
    match vr {
        Some(v) => v,
        None => panic!("a name the FMU needs has no value reference"),
    }
}

/// First value reference of the inputs (`tau_drive`, `tau_steer`).
pub const VR_INPUT: u32 = vr_of(Inputs::FIELDS[input::tau_drive].vr);
/// First value reference of the outputs (declaration order).
pub const VR_OUTPUT: u32 = vr_of(Outputs::FIELDS[output::x].vr);
/// First value reference of the physical parameters (`Params::FIELDS` order).
pub const VR_PARAM: u32 = vr_of(Params::FIELDS[param::R].vr);
/// First value reference of the initial conditions (`InitialConditions::FIELDS` order).
pub const VR_INITIAL: u32 = vr_of(InitialConditions::FIELDS[spherebot_plant::names::initial::x0].vr);
/// Value reference of the solver parameter `rtol`.
pub const VR_RTOL: u32 = vr_of(SolverSettings::FIELDS[solver::rtol].vr);
/// Value reference of the solver parameter `atol`.
pub const VR_ATOL: u32 = vr_of(SolverSettings::FIELDS[solver::atol].vr);
/// Value reference of the solver parameter `max_step`.
pub const VR_MAX_STEP: u32 = vr_of(SolverSettings::FIELDS[solver::max_step].vr);
/// Value reference of the Integer solver parameter `integrator` (0 dopri5, 1 rk4).
pub const VR_INTEGRATOR: u32 = vr_of(SolverSettings::FIELDS[solver::integrator].vr);

/// Number of outputs the FMU exposes: every declared output with a value
/// reference (all but the two input echoes `tau_drive` and `tau_steer`, which
/// are the inputs themselves).
pub const N_FMU_OUTPUTS: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < Outputs::FIELDS.len() {
        if Outputs::FIELDS[i].vr.is_some() {
            n += 1;
        }
        i += 1;
    }
    n
};

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// An input (continuous, start required, no `initial`).
    Input,
    /// An output (continuous, initial calculated).
    Output,
    /// A parameter (fixed, initial exact).
    Parameter,
    /// A local: a continuous state or a state derivative (continuous, initial calculated).
    Local,
}

/// What a value reference addresses inside the instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Input k of `Inputs::FIELDS`.
    Input(usize),
    /// Output k of `Outputs::FIELDS`.
    Output(usize),
    /// Parameter k of `Params::FIELDS`.
    Param(usize),
    /// Initial condition k of `InitialConditions::FIELDS`.
    Initial(usize),
    /// `rtol`.
    Rtol,
    /// `atol`.
    Atol,
    /// `max_step`.
    MaxStep,
    /// `integrator` (Integer).
    Integrator,
    /// Continuous state k (order of `names::STATES`).
    State(usize),
    /// Derivative of continuous state k.
    Derivative(usize),
}

/// Start value of a variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// No start value (initial = calculated).
    None,
    /// A Real start value.
    Real(f64),
    /// An Integer start value.
    Integer(i32),
}

/// One FMU variable.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    /// Unique name (docs/model.md's public names).
    pub name: &'static str,
    /// Value reference.
    pub vr: u32,
    /// Causality.
    pub causality: Causality,
    /// Unit (declared in UnitDefinitions); empty for Integer.
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Start value.
    pub start: Start,
    /// What it addresses.
    pub target: Target,
    /// Indices into `Inputs::FIELDS` of the inputs this output depends on
    /// directly (direct feedthrough); empty for other causalities.
    pub input_dependencies: &'static [usize],
    /// For an Integer: its declared (min, max).
    pub integer_range: Option<(i64, i64)>,
    /// For a state: its nominal.
    pub nominal: Option<f64>,
}

impl Var {
    /// True for an Integer variable.
    pub fn is_integer(&self) -> bool {
        matches!(self.start, Start::Integer(_))
    }
    /// FMI variability string.
    pub fn variability(&self) -> &'static str {
        match self.causality {
            Causality::Parameter => "fixed",
            _ => "continuous",
        }
    }
}

fn integer_limit(l: Limit) -> Option<i64> {
    match l {
        Limit::None => None,
        Limit::Inclusive(v) => Some(v as i64),
        Limit::Exclusive(v) => Some(v as i64 + 1),
    }
}

/// The variables of one `f64` group of the declaration: every field with a
/// value reference, in declaration order.
fn group<T>(v: &mut Vec<Var>, fields: &'static [Field<T>], causality: Causality, target: fn(usize) -> Target) {
    for (k, f) in fields.iter().enumerate() {
        let Some(vr) = f.vr else { continue };
        v.push(Var {
            name: f.name,
            vr,
            causality,
            unit: f.unit,
            description: f.description,
            start: f.default.map_or(Start::None, Start::Real),
            target: target(k),
            input_dependencies: f.depends.inputs,
            integer_range: None,
            nominal: None,
        });
    }
}

/// Every variable, in ModelVariables order (index = position + 1), derived
/// from the plant's declaration of its public names
/// ([`spherebot_plant::names`]).
pub fn variables() -> Vec<Var> {
    let mut v = Vec::new();
    group(&mut v, Inputs::FIELDS, Causality::Input, Target::Input);
    group(&mut v, Outputs::FIELDS, Causality::Output, Target::Output);
    group(&mut v, Params::FIELDS, Causality::Parameter, Target::Param);
    group(&mut v, InitialConditions::FIELDS, Causality::Parameter, Target::Initial);
    for (k, f) in SolverSettings::FIELDS.iter().enumerate() {
        let Some(vr) = f.vr else { continue };
        let target = match k {
            solver::integrator => Target::Integrator,
            solver::rtol => Target::Rtol,
            solver::atol => Target::Atol,
            solver::max_step => Target::MaxStep,
            _ => unreachable!("solver setting {} has a value reference but no FMU target", f.name),
        };
        let (start, integer_range) = match f.default_value() {
            Value::Real(x) => (Start::Real(x), None),
            Value::Integer(i) => {
                let c = i32::try_from(i).expect("an Integer start fits in fmi2Integer");
                let lo = integer_limit(f.bounds.min).unwrap_or(i32::MIN as i64);
                let hi = integer_limit(f.bounds.max).unwrap_or(i32::MAX as i64);
                (Start::Integer(c), Some((lo, hi)))
            }
        };
        v.push(Var {
            name: f.name,
            vr,
            causality: Causality::Parameter,
            unit: f.unit,
            description: f.description,
            start,
            target,
            input_dependencies: &[],
            integer_range,
            nominal: None,
        });
    }
    for (k, st) in STATES.iter().enumerate() {
        v.push(Var {
            name: st.name,
            vr: st.vr,
            causality: Causality::Local,
            unit: st.unit,
            description: st.description,
            start: Start::None,
            target: Target::State(k),
            input_dependencies: &[],
            integer_range: None,
            nominal: Some(st.nominal),
        });
    }
    for (k, st) in STATES.iter().enumerate() {
        v.push(Var {
            name: st.der_name,
            vr: st.der_vr,
            causality: Causality::Local,
            unit: st.der_unit,
            description: "time derivative of the state",
            start: Start::None,
            target: Target::Derivative(k),
            input_dependencies: if k >= IW { ALL_INPUTS } else { &[] },
            integer_range: None,
            nominal: None,
        });
    }
    v
}

const ALL_INPUTS: &[usize] = &[input::tau_drive, input::tau_steer];

/// Dependencies of an unknown on the continuous states (indices of the
/// singularity-free state) and on the inputs (indices of `Inputs::FIELDS`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dependencies {
    /// States it depends on, ascending.
    pub states: Vec<usize>,
    /// Inputs it depends on (direct feedthrough), ascending.
    pub inputs: Vec<usize>,
}

const Q: [usize; 4] = [IQ, IQ + 1, IQ + 2, IQ + 3];
const W: [usize; 3] = [IW, IW + 1, IW + 2];

fn deps(groups: &[&[usize]], inputs: bool) -> Dependencies {
    let mut states: Vec<usize> = groups.iter().flat_map(|g| g.iter().copied()).collect();
    states.sort_unstable();
    states.dedup();
    Dependencies { states, inputs: if inputs { ALL_INPUTS.to_vec() } else { Vec::new() } }
}

/// What the accelerations (ω̇, d̈, β̈) depend on, read off the equations
/// (`chartfree::model`): M(q, d, β)·ξ = f(q, d, β, ω, ḋ, β̇, τ). The mass
/// matrix and the gravity terms go through R_G = R_S(q/|q|)·Ry(−d) and
/// Rx(β), the velocity products through the speeds, the motors through the
/// torques; the position (x, y) appears nowhere.
fn acceleration_deps() -> Dependencies {
    deps(&[&Q, &[ID, IB], &W, &[IDD, IBD]], true)
}

/// The dependencies of state derivative k, from the structure of the
/// equations (`QuatModel::derivative`): ẋ = R·ω_y, ẏ = −R·ω_x; q̇ = ½(0, ω)⊗q,
/// whose component i involves the other three components and every ω; ḋ
/// and β̇ are states; the rest are the accelerations.
pub fn derivative_dependencies(k: usize) -> Dependencies {
    match k {
        IX => deps(&[&[IW + 1]], false),
        IY => deps(&[&[IW]], false),
        _ if (IQ..IQ + 4).contains(&k) => {
            let others: Vec<usize> = Q.iter().copied().filter(|&i| i != k).collect();
            deps(&[&others, &W], false)
        }
        ID => deps(&[&[IDD]], false),
        IB => deps(&[&[IBD]], false),
        _ => acceleration_deps(),
    }
}

/// The dependencies of output k of `Outputs::FIELDS`, from the structure of
/// the output equations (`QuatModel::derivative_and_outputs`, the Euler
/// tracker's chart formulas; docs/model.md §13.3).
pub fn output_dependencies(k: usize) -> Dependencies {
    use output as o;
    match k {
        o::x => deps(&[&[IX]], false),
        o::y => deps(&[&[IY]], false),
        // The chart of R_S(q/|q|) on the tracker's branch.
        o::heading | o::lean | o::spin | o::q_w | o::q_x | o::q_y | o::q_z => deps(&[&Q], false),
        o::swing => deps(&[&Q, &[ID]], false),
        o::tilt => deps(&[&[IB]], false),
        // The chart rates: ω in the reported angles' B axes; lean_rate = ω_l is
        // ω's component along the horizontal (cos h, sin h, 0), without ω_z.
        o::heading_rate | o::spin_rate => deps(&[&Q, &W], false),
        o::lean_rate => deps(&[&Q, &[IW, IW + 1]], false),
        o::swing_rate => deps(&[&Q, &W, &[IDD]], false),
        o::tilt_rate => deps(&[&[IBD]], false),
        o::vx => deps(&[&[IW + 1]], false),
        o::vy => deps(&[&[IW]], false),
        // C + R_G·r(β).
        o::pendulum_x => deps(&[&[IX], &Q, &[ID, IB]], false),
        o::pendulum_y => deps(&[&[IY], &Q, &[ID, IB]], false),
        o::pendulum_z => deps(&[&Q, &[ID, IB]], false),
        // T(q, d, β, speeds) + P(q, d, β).
        o::energy => deps(&[&Q, &[ID, IB], &W, &[IDD, IBD]], false),
        // They contain the accelerations.
        o::contact_fx | o::contact_fy | o::contact_fz | o::imu_ax | o::imu_ay | o::imu_az => acceleration_deps(),
        o::tau_drive => Dependencies { states: vec![], inputs: vec![input::tau_drive] },
        o::tau_steer => Dependencies { states: vec![], inputs: vec![input::tau_steer] },
        o::drive_angle => deps(&[&[ID]], false),
        o::drive_rate => deps(&[&[IDD]], false),
        o::shell_wx => deps(&[&[IW]], false),
        o::shell_wy => deps(&[&[IW + 1]], false),
        o::shell_wz => deps(&[&[IW + 2]], false),
        // R_Gᵀ·ω − ḋ·e_y: the y row is the axle R_S·e_y, which Ry(−d) leaves alone.
        o::imu_wx | o::imu_wz => deps(&[&Q, &[ID], &W], false),
        o::imu_wy => deps(&[&Q, &W, &[IDD]], false),
        _ => unreachable!("output {} has no dependency rule", Outputs::FIELDS[k].name),
    }
}

const _: () = assert!(STATES.len() == N_QSTATES);

/// The knowns of [`Dependencies`] as variable targets.
pub fn known_targets(d: &Dependencies) -> Vec<Target> {
    let mut t: Vec<Target> = d.states.iter().map(|&k| Target::State(k)).collect();
    t.extend(d.inputs.iter().map(|&k| Target::Input(k)));
    t
}

/// The knowns of [`InitialDependencies`] as variable targets.
pub fn initial_known_targets(d: &InitialDependencies) -> Vec<Target> {
    let mut t: Vec<Target> = d.inputs.iter().map(|&k| Target::Input(k)).collect();
    t.extend(d.params.iter().map(|&k| Target::Param(k)));
    t.extend(d.initial.iter().map(|&k| Target::Initial(k)));
    t
}

/// Numbers, ascending, space-separated.
pub fn join_sorted<T: Ord + std::fmt::Display>(it: impl IntoIterator<Item = T>) -> String {
    let mut v: Vec<T> = it.into_iter().collect();
    v.sort_unstable();
    v.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
}

/// What an initial unknown depends on in Initialization Mode, where the
/// knowns are the inputs and the parameters (every parameter is
/// initial="exact"; the continuous states are calculated from the initial
/// conditions). Indices into `Inputs::FIELDS`, `Params::FIELDS` and
/// `InitialConditions::FIELDS`, ascending. The solver settings change no
/// initial value, so nothing depends on them.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct InitialDependencies {
    /// Inputs (direct feedthrough).
    pub inputs: Vec<usize>,
    /// Physical parameters.
    pub params: Vec<usize>,
    /// Initial conditions.
    pub initial: Vec<usize>,
}

/// The initial condition that sets each coordinate of the Euler-chart state
/// ([`spherebot_plant::state::ix`] order: X, Y, u, v, φ, α, β and their
/// rates): `InitialConditions::state` is this identity, so an output's
/// declared dependencies on the chart state (`names::Outputs`, the
/// `Depends` column) are its dependencies on the initial conditions.
const INITIAL_OF_CHART: [usize; 12] = {
    use spherebot_plant::names::initial as i;
    [
        i::x0,
        i::y0,
        i::lean0,
        i::spin0,
        i::heading0,
        i::swing0,
        i::tilt0,
        i::lean_rate0,
        i::spin_rate0,
        i::heading_rate0,
        i::swing_rate0,
        i::tilt_rate0,
    ]
};

/// Every physical parameter but the friction coefficient, which only the
/// slip check reads: what the accelerations depend on (masses, inertias, R,
/// l, g and the joint damping).
fn dynamic_params() -> Vec<usize> {
    (0..Params::FIELDS.len()).filter(|&k| k != param::friction_coefficient).collect()
}

/// The physical parameters output k's equation reads, besides the state
/// (docs/model.md §13): ẋ = R·ω_y; the pendulum's centre C + R_G·(0, l sin β,
/// −l cos β) lifted by R for its height; the energy's masses, inertias, R,
/// l and g (no damping: it dissipates, it stores nothing); and the
/// accelerations behind the contact force and the accelerometer.
fn output_params(k: usize) -> Vec<usize> {
    use output as o;
    use param as p;
    match k {
        o::vx | o::vy => vec![p::R],
        o::pendulum_x | o::pendulum_y => vec![p::l],
        o::pendulum_z => vec![p::R, p::l],
        o::energy => dynamic_params().into_iter().filter(|&k| k != p::damping_drive && k != p::damping_steer).collect(),
        o::contact_fx | o::contact_fy | o::contact_fz | o::imu_ax | o::imu_ay | o::imu_az => dynamic_params(),
        _ => Vec::new(),
    }
}

fn initial_of_chart(chart: &[usize]) -> Vec<usize> {
    let mut v: Vec<usize> = chart.iter().map(|&c| INITIAL_OF_CHART[c]).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The Initialization-Mode dependencies of an output, a continuous state or
/// a state derivative (`InitialUnknowns`): exact, from the declarations.
///
/// * An output depends on the initial conditions its declared chart-state
///   dependencies name (`names::Outputs`), on its inputs and on the
///   parameters its equation reads (`output_params`).
/// * Each continuous state equals the output of the same chart-free name at
///   the initial instant (`state_q_w` is `q_w`, the quaternion being unit).
/// * The derivatives, in the chart's terms (docs/model.md §4, §13.2): ẋ, ẏ
///   are R·ω; q̇ moves with all three angles and their rates; ḋ and β̇ are
///   the drive and tilt rates. The chart accelerations depend on lean,
///   swing, tilt, the five rates, the torques and the dynamic parameters —
///   not on x, y, heading or spin (the ground is level and uniform, the
///   shell balanced and isotropic) — and ω̇'s horizontal components turn
///   with the heading.
///
/// Returns `None` for a target that is not an initial unknown.
pub fn initial_dependencies(t: Target) -> Option<InitialDependencies> {
    use spherebot_plant::names::initial as i;
    use spherebot_plant::state::ix;
    let output_deps = |k: usize| InitialDependencies {
        inputs: output_dependencies(k).inputs,
        params: output_params(k),
        initial: initial_of_chart(Outputs::FIELDS[k].depends.states),
    };
    let same_named_output = |k: usize| {
        let name = STATES[k].name.strip_prefix("state_").expect("states are named state_<output>");
        Outputs::FIELDS.iter().position(|f| f.name == name).expect("each state has an output of its name")
    };
    Some(match t {
        Target::Output(k) => output_deps(k),
        Target::State(k) => output_deps(same_named_output(k)),
        Target::Derivative(k) => {
            let rates = [ix::LEAN_RATE, ix::SPIN_RATE, ix::HEADING_RATE, ix::SWING_RATE, ix::TILT_RATE];
            let accel = |heading: bool| {
                let mut c = vec![ix::LEAN, ix::SWING, ix::TILT];
                c.extend(rates);
                if heading {
                    c.push(ix::HEADING);
                }
                InitialDependencies {
                    inputs: ALL_INPUTS.to_vec(),
                    params: dynamic_params(),
                    initial: initial_of_chart(&c),
                }
            };
            match k {
                IX | IY => {
                    let mut d = output_deps(same_named_output(if k == IX { IW + 1 } else { IW }));
                    d.params = vec![param::R];
                    d
                }
                _ if (IQ..IQ + 4).contains(&k) => InitialDependencies {
                    initial: initial_of_chart(&[
                        ix::HEADING,
                        ix::LEAN,
                        ix::SPIN,
                        ix::HEADING_RATE,
                        ix::LEAN_RATE,
                        ix::SPIN_RATE,
                    ]),
                    ..Default::default()
                },
                ID => InitialDependencies { initial: vec![i::spin_rate0, i::swing_rate0], ..Default::default() },
                IB => InitialDependencies { initial: vec![i::tilt_rate0], ..Default::default() },
                _ if k == IW || k == IW + 1 => accel(true),
                _ => accel(false),
            }
        }
        _ => return None,
    })
}

/// Find a variable's target by value reference (a linear scan of the table
/// built once per instance).
pub fn lookup(table: &[Var], vr: u32) -> Option<&Var> {
    table.iter().find(|v| v.vr == vr)
}

/// Every unit used, with its SI base-unit exponents (kg, m, s, rad).
pub const UNITS: &[(&str, [i32; 4])] = &[
    ("1", [0, 0, 0, 0]),
    ("J", [1, 2, -2, 0]),
    ("N", [1, 1, -2, 0]),
    ("N.m", [1, 2, -2, 0]),
    ("N.m.s", [1, 2, -1, 0]),
    ("kg", [1, 0, 0, 0]),
    ("kg.m2", [1, 2, 0, 0]),
    ("m", [0, 1, 0, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("rad", [0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 1]),
    ("rad/s2", [0, 0, -2, 1]),
    ("1/s", [0, 0, -1, 0]),
    ("s", [0, 0, 1, 0]),
];

/// Log categories: (name, description).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logStatusWarning", "warnings: the contact force says the model's assumptions are violated"),
    ("logStatusDiscard", "a step was discarded: integrator failure"),
    ("logStatusError", "errors: illegal calls, bad arguments, invalid parameters"),
    ("logStatusFatal", "fatal errors (never raised: a panic is confined to its instance and reported as an error)"),
    ("logCalls", "a trace of every FMI call (debug)"),
    ("logAll", "all of the above"),
];

fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = seed;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A canonical text of everything the binary and the XML must agree on.
fn canonical() -> String {
    let mut s = format!("fmi2;{MODEL_IDENTIFIER};");
    for v in variables() {
        s.push_str(&format!("{}|{}|{:?}|{}|{}|{:?};", v.name, v.vr, v.causality, v.variability(), v.unit, v.start));
    }
    s
}

/// The GUID, a 128-bit FNV-1a hash of the variable table, in GUID form.
pub fn guid() -> String {
    guid_of(&canonical())
}

/// A 128-bit FNV-1a hash of `c` in GUID form (the FMI 2 GUID, the FMI 3 instantiation token).
pub(crate) fn guid_of(c: &str) -> String {
    let a = fnv1a(0xcbf2_9ce4_8422_2325, c.as_bytes());
    let b = fnv1a(a ^ 0x9e37_79b9_7f4a_7c15, c.as_bytes());
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// Eight bytes that identify the variable table, stored in serialized FMU states.
pub fn fingerprint() -> u64 {
    fnv1a(0xcbf2_9ce4_8422_2325, canonical().as_bytes())
}

pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

pub(crate) fn real(v: f64) -> String {
    // Rust's shortest round-trip form; XML needs an exponent as `e`.
    format!("{v:?}")
}

/// The opening both model descriptions share: the XML declaration, the root
/// element (the standard's `version`, the binary's `id` attribute and the
/// standard's own `root` attributes) and the ModelExchange and CoSimulation
/// elements with their attributes after modelIdentifier and needsExecutionTool
/// (`me`, `cs`: separated by spaces).
pub(crate) fn description_head(version: &str, id: (&str, &str), root: &str, me: &str, cs: &str) -> String {
    let element = |name: &str, attrs: &str| {
        let attrs: String = attrs.split(' ').map(|a| format!("\n    {a}")).collect();
        format!("  <{name}\n    modelIdentifier=\"{MODEL_IDENTIFIER}\"\n    needsExecutionTool=\"false\"{attrs}/>\n")
    };
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription\n  fmiVersion=\"{version}\"\n  \
         modelName=\"{MODEL_IDENTIFIER}\"\n  {}=\"{}\"\n  \
         description=\"Pendulum-driven spherical robot: exact nonholonomic dynamics (spherebot plant)\"\n  \
         generationTool=\"spherebot xtask {}\"\n  variableNamingConvention=\"flat\"{root}>\n{}{}",
        id.0,
        id.1,
        env!("CARGO_PKG_VERSION"),
        element("ModelExchange", me),
        element("CoSimulation", cs)
    )
}

/// The part both model descriptions share, from UnitDefinitions to the
/// opening of ModelVariables; `describe` words a log category's description.
pub(crate) fn units_to_variables(x: &mut String, describe: fn(&str) -> String) {
    x.push_str("  <UnitDefinitions>\n");
    for (name, [kg, m, s, rad]) in UNITS {
        let mut attrs = String::new();
        for (k, e) in [("kg", kg), ("m", m), ("s", s), ("rad", rad)] {
            if *e != 0 {
                attrs.push_str(&format!(" {k}=\"{e}\""));
            }
        }
        x.push_str(&format!("    <Unit name=\"{}\">\n      <BaseUnit{attrs}/>\n    </Unit>\n", esc(name)));
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str("  <LogCategories>\n");
    for (name, desc) in LOG_CATEGORIES {
        x.push_str(&format!("    <Category name=\"{name}\" description=\"{}\"/>\n", esc(&describe(desc))));
    }
    x.push_str("  </LogCategories>\n");
    x.push_str(&format!(
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"10.0\" tolerance=\"{}\" stepSize=\"0.01\"/>\n",
        real(SolverSettings::default().rtol)
    ));
    x.push_str("  <ModelVariables>\n");
}

/// The entries of the ModelStructure's three lists, in variable order: the
/// outputs, the state derivatives and the initial unknowns, each as the
/// variable's position in `vars` and its dependencies, the targets' `id`s
/// ascending.
pub(crate) fn structure<T: Ord + std::fmt::Display>(
    vars: &[Var],
    id: impl Fn(Target) -> T,
) -> [Vec<(usize, String)>; 3] {
    let dep_list = |d: &Dependencies| join_sorted(known_targets(d).into_iter().map(&id));
    let mut lists: [Vec<(usize, String)>; 3] = Default::default();
    for (i, v) in vars.iter().enumerate() {
        if let (Causality::Output, Target::Output(k)) = (v.causality, v.target) {
            lists[0].push((i, dep_list(&output_dependencies(k))));
        }
        if let Target::Derivative(k) = v.target {
            lists[1].push((i, dep_list(&derivative_dependencies(k))));
        }
        if let Some(d) = initial_dependencies(v.target) {
            lists[2].push((i, join_sorted(initial_known_targets(&d).into_iter().map(&id))));
        }
    }
    lists
}

/// The complete modelDescription.xml.
pub fn model_description_xml() -> String {
    let vars = variables();
    let mut x = description_head(
        "2.0",
        ("guid", &guid()),
        "\n  numberOfEventIndicators=\"0\"",
        "completedIntegratorStepNotNeeded=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" \
         canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" \
         providesDirectionalDerivative=\"true\"",
        "canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" \
         maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" \
         canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" \
         canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"true\"",
    );
    units_to_variables(&mut x, str::to_string);
    // The 1-based variable index of a target.
    let index_of =
        |t: Target| -> usize { vars.iter().position(|v| v.target == t).expect("every target is a variable") + 1 };
    for (i, v) in vars.iter().enumerate() {
        let (causality, initial) = match v.causality {
            Causality::Input => ("input", ""),
            Causality::Output => ("output", ""),
            Causality::Parameter => ("parameter", " initial=\"exact\""),
            Causality::Local => ("local", ""),
        };
        x.push_str(&format!(
            "    <!-- index {} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{}\" causality=\"{causality}\" \
             variability=\"{}\"{initial} description=\"{}\">\n",
            i + 1,
            esc(v.name),
            v.vr,
            v.variability(),
            esc(v.description)
        ));
        let mut extra = String::new();
        if let Some(n) = v.nominal {
            extra.push_str(&format!(" nominal=\"{}\"", real(n)));
        }
        if let Target::Derivative(k) = v.target {
            extra.push_str(&format!(" derivative=\"{}\"", index_of(Target::State(k))));
        }
        match v.start {
            Start::Integer(s) => {
                let (lo, hi) = v.integer_range.unwrap_or((i32::MIN as i64, i32::MAX as i64));
                x.push_str(&format!("      <Integer start=\"{s}\" min=\"{lo}\" max=\"{hi}\"/>\n"))
            }
            Start::Real(s) => x.push_str(&format!("      <Real unit=\"{}\" start=\"{}\"/>\n", esc(v.unit), real(s))),
            Start::None => x.push_str(&format!("      <Real unit=\"{}\"{extra}/>\n", esc(v.unit))),
        }
        x.push_str("    </ScalarVariable>\n");
    }
    x.push_str("  </ModelVariables>\n");
    // Dependencies as 1-based variable indices, ascending; the initial unknowns are the outputs,
    // states and derivatives (all initial = calculated), each with its exact dependencies on the
    // inputs and parameters ([`initial_dependencies`]).
    x.push_str("  <ModelStructure>\n");
    for (list, entries) in ["Outputs", "Derivatives", "InitialUnknowns"].into_iter().zip(structure(&vars, index_of)) {
        x.push_str(&format!("    <{list}>\n"));
        for (i, deps) in entries {
            x.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"{deps}\"/>\n", i + 1));
        }
        x.push_str(&format!("    </{list}>\n"));
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// documentation/index.html for the FMI 2.0 archive.
pub fn documentation_html() -> String {
    documentation_html_of("2.0")
}

/// documentation/index.html for the archive of FMI `version` ("2.0", "3.0"),
/// in FMI 2's function names.
pub fn documentation_html_of(version: &str) -> String {
    let mut h = String::new();
    h.push_str(&format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>SphericalRobot FMI {version} FMU</title></head><body>\n"
    ));
    h.push_str(&format!(
        "<h1>SphericalRobot: FMI {version} Co-Simulation and Model Exchange FMU of the spherebot plant</h1>\n"
    ));
    h.push_str(
        "<p>A pendulum-driven spherical robot (shell, gimbal on the axle, counter-weight pendulum, drive and steer \
         motors) rolling without slipping on the plane Z = 0. Exact constrained Lagrangian dynamics with 5 degrees \
         of freedom, integrated in a singularity-free state of 13 numbers (position, shell quaternion, drive angle, tilt, five speeds); see the project's docs/model.md for the equations.</p>\n",
    );
    h.push_str(&format!(
        "<p>GUID <code>{}</code>; model identifier <code>{MODEL_IDENTIFIER}</code>; platform linux64.</p>\n",
        guid()
    ));
    h.push_str("<h2>Conventions</h2>\n<ul>\n");
    for li in [
        "SI units, angles in radians, continuous in time (never wrapped). Right-handed frames, Z up, gravity -g Z.",
        "Inputs are held constant over a communication step (zero-order hold); canInterpolateInputs is false.",
        "Outputs at a communication point are computed with the inputs in force: the contact force is a direct \
         feedthrough of the torques, so after setting new inputs it shows their effect at once.",
        "The integrator (default dopri5 with rtol = atol = 1e-10, max_step = 1 ms) is independent of the \
         communication step: any step size gives the plant library's accurate result.",
        "A tolerance given to fmi2SetupExperiment replaces rtol unless rtol was set explicitly.",
        "Parameters and initial conditions are fixed: set them before fmi2ExitInitializationMode.",
        "Inputs may also be set in the instantiated state (lenient, as fmusim does).",
    ] {
        h.push_str(&format!("<li>{}</li>\n", esc(li)));
    }
    h.push_str("</ul>\n<h2>Limits</h2>\n<ul>\n");
    for li in [
        "The state is singularity-free (shell quaternion): any orientation, the axle vertical included, is \
         ordinary motion. Near the axle vertical the Euler outputs (heading, lean, spin, swing and their rates) \
         follow docs/model.md's branch rule; compare runs there on the chart-free outputs.",
        "If the integrator cannot meet its tolerance, fmi2DoStep returns fmi2Discard (terminated false): roll back \
         with fmi2SetFMUstate and try other settings.",
        "When the contact force says the shell would lift off or slip, fmi2DoStep logs it and returns fmi2Warning; \
         the exact trajectory goes on.",
        "Model Exchange: the 13 continuous states state_* (singularity-free: position, integrated shell quaternion, \
         drive angle, tilt, five speeds) with their derivatives der(state_*); no event indicators. When the \
         quaternion's norm has drifted by more than 1e-6, fmi2CompletedIntegratorStep asks for Event Mode and \
         fmi2NewDiscreteStates renormalises it (valuesOfContinuousStatesChanged).",
        "fmi2GetDirectionalDerivative is exact (forward-mode automatic differentiation of the equations) for \
         outputs, state derivatives and states with respect to states and inputs, in both interfaces.",
        "No input or output derivatives, no asynchronous steps: those functions return \
         fmi2Error with a message.",
        "Stepping past a defined stop time returns fmi2Error.",
    ] {
        h.push_str(&format!("<li>{}</li>\n", esc(li)));
    }
    h.push_str("</ul>\n<h2>Variables</h2>\n<table border=\"1\">\n<tr><th>name</th><th>value reference</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>\n");
    for v in variables() {
        let (ty, start) = match v.start {
            Start::Integer(s) => ("Integer", s.to_string()),
            Start::Real(s) => ("Real", real(s)),
            Start::None => ("Real", String::new()),
        };
        let causality = match v.causality {
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Parameter => "parameter (fixed)",
            Causality::Local => "local (continuous state or derivative)",
        };
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{causality}</td><td>{ty}</td><td>{}</td><td>{start}</td><td>{}</td></tr>\n",
            esc(v.name),
            v.vr,
            esc(v.unit),
            esc(v.description)
        ));
    }
    h.push_str("</table>\n</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_vrs_are_unique() {
        let v = variables();
        for (i, a) in v.iter().enumerate() {
            for b in &v[i + 1..] {
                assert_ne!(a.name, b.name);
                assert_ne!(a.vr, b.vr);
            }
        }
    }

    #[test]
    fn every_unit_is_declared() {
        for v in variables() {
            if !v.is_integer() {
                assert!(UNITS.iter().any(|u| u.0 == v.unit), "unit {} of {} not declared", v.unit, v.name);
            }
        }
    }
}
