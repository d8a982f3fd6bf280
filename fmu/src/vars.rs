//! The one table of FMU variables. The model description XML, the GUID and
//! the binary's value-reference lookup are all derived from [`variables`], so
//! they cannot disagree.

use spherebot_plant::{InitialConditions, Outputs, Params, SolverSettings};

/// The model identifier: the name of the shared library inside the FMU.
pub const MODEL_IDENTIFIER: &str = "SphericalRobot";

/// First value reference of the inputs (`tau_drive`, `tau_steer`).
pub const VR_INPUT: u32 = 0;
/// First value reference of the outputs (MODEL.md order).
pub const VR_OUTPUT: u32 = 100;
/// First value reference of the physical parameters (`Params::FIELDS` order).
pub const VR_PARAM: u32 = 200;
/// First value reference of the initial conditions (`InitialConditions::FIELDS` order).
pub const VR_INITIAL: u32 = 300;
/// Value reference of the solver parameter `rtol`.
pub const VR_RTOL: u32 = 400;
/// Value reference of the solver parameter `atol`.
pub const VR_ATOL: u32 = 401;
/// Value reference of the solver parameter `max_step`.
pub const VR_MAX_STEP: u32 = 402;
/// Value reference of the Integer solver parameter `integrator` (0 dopri5, 1 rk4).
pub const VR_INTEGRATOR: u32 = 403;

/// Number of outputs the FMU exposes: every public output except the two
/// input echoes `tau_drive` and `tau_steer`, which are the inputs themselves.
pub const N_FMU_OUTPUTS: usize = spherebot_plant::N_OUTPUTS - 2;

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// An input (continuous, start required, no `initial`).
    Input,
    /// An output (continuous, initial calculated).
    Output,
    /// A parameter (fixed, initial exact).
    Parameter,
}

/// What a value reference addresses inside the instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Input k of `Inputs::NAMES`.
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
    /// Unique name (MODEL.md's public names).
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
    /// Indices (1-based, into the variable list) of the inputs this output
    /// depends on directly; only for outputs.
    pub depends_on_inputs: bool,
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

/// The contact force depends on the accelerations, which depend on the
/// torques at the same instant: a direct feedthrough.
fn feedthrough(name: &str) -> bool {
    name.starts_with("contact_")
}

/// Every variable, in ModelVariables order (index = position + 1).
pub fn variables() -> Vec<Var> {
    let mut v = Vec::new();
    let input_desc = [
        "drive torque, N.m (paper tau_alpha): +tau on the shell, -tau on the gimbal, about the axle",
        "steer torque, N.m (paper tau_beta): +tau on the pendulum, -tau on the gimbal, about the gimbal's x axis",
    ];
    for (k, name) in spherebot_plant::Inputs::NAMES.iter().enumerate() {
        v.push(Var {
            name,
            vr: VR_INPUT + k as u32,
            causality: Causality::Input,
            unit: "N.m",
            description: input_desc[k],
            start: Start::Real(0.0),
            target: Target::Input(k),
            depends_on_inputs: false,
        });
    }
    for (k, f) in Outputs::FIELDS.iter().enumerate().take(N_FMU_OUTPUTS) {
        v.push(Var {
            name: f.name,
            vr: VR_OUTPUT + k as u32,
            causality: Causality::Output,
            unit: f.unit,
            description: f.description,
            start: Start::None,
            target: Target::Output(k),
            depends_on_inputs: feedthrough(f.name),
        });
    }
    let p = Params::default();
    for (k, f) in Params::FIELDS.iter().enumerate() {
        v.push(Var {
            name: f.name,
            vr: VR_PARAM + k as u32,
            causality: Causality::Parameter,
            unit: f.unit,
            description: f.description,
            start: Start::Real((f.get)(&p)),
            target: Target::Param(k),
            depends_on_inputs: false,
        });
    }
    let ic = InitialConditions::default();
    for (k, f) in InitialConditions::FIELDS.iter().enumerate() {
        v.push(Var {
            name: f.name,
            vr: VR_INITIAL + k as u32,
            causality: Causality::Parameter,
            unit: f.unit,
            description: f.description,
            start: Start::Real((f.get)(&ic)),
            target: Target::Initial(k),
            depends_on_inputs: false,
        });
    }
    let s = SolverSettings::default();
    let solver: [(&str, u32, &str, &str, Start, Target); 4] = [
        (
            "integrator",
            VR_INTEGRATOR,
            "",
            "integrator: 0 = dopri5 (adaptive Dormand-Prince 5(4), default), 1 = rk4 (fixed step max_step)",
            Start::Integer(s.integrator.code()),
            Target::Integrator,
        ),
        (
            "rtol",
            VR_RTOL,
            "1",
            "relative tolerance of dopri5; a tolerance given to fmi2SetupExperiment replaces it unless rtol was set",
            Start::Real(s.rtol),
            Target::Rtol,
        ),
        ("atol", VR_ATOL, "1", "absolute tolerance of dopri5 (m, rad, rad/s alike)", Start::Real(s.atol), Target::Atol),
        (
            "max_step",
            VR_MAX_STEP,
            "s",
            "largest internal integrator step (the rk4 step), independent of the communication step; 0 = the integrator's default (rk4: 1 ms, dopri5: 50 ms)",
            Start::Real(s.max_step),
            Target::MaxStep,
        ),
    ];
    for (name, vr, unit, description, start, target) in solver {
        v.push(Var {
            name,
            vr,
            causality: Causality::Parameter,
            unit,
            description,
            start,
            target,
            depends_on_inputs: false,
        });
    }
    v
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
    ("s", [0, 0, 1, 0]),
];

/// Log categories: (name, description).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logStatusWarning", "warnings: the contact force says the model's assumptions are violated"),
    ("logStatusDiscard", "a step was discarded: integrator failure or the lean singularity"),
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
    let c = canonical();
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

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn real(v: f64) -> String {
    // Rust's shortest round-trip form; XML needs an exponent as `e`.
    format!("{v:?}")
}

/// The complete modelDescription.xml.
pub fn model_description_xml() -> String {
    let vars = variables();
    let d = SolverSettings::default();
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<fmiModelDescription\n  fmiVersion=\"2.0\"\n  modelName=\"{MODEL_IDENTIFIER}\"\n  guid=\"{}\"\n  \
         description=\"Pendulum-driven spherical robot: exact nonholonomic dynamics (spherebot plant)\"\n  \
         generationTool=\"spherebot xtask {}\"\n  variableNamingConvention=\"flat\"\n  numberOfEventIndicators=\"0\">\n",
        guid(),
        env!("CARGO_PKG_VERSION")
    ));
    x.push_str(&format!(
        "  <CoSimulation\n    modelIdentifier=\"{MODEL_IDENTIFIER}\"\n    needsExecutionTool=\"false\"\n    \
         canHandleVariableCommunicationStepSize=\"true\"\n    canInterpolateInputs=\"false\"\n    \
         maxOutputDerivativeOrder=\"0\"\n    canRunAsynchronuously=\"false\"\n    \
         canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canNotUseMemoryManagementFunctions=\"true\"\n    \
         canGetAndSetFMUstate=\"true\"\n    canSerializeFMUstate=\"true\"\n    \
         providesDirectionalDerivative=\"false\"/>\n"
    ));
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
        x.push_str(&format!("    <Category name=\"{name}\" description=\"{}\"/>\n", esc(desc)));
    }
    x.push_str("  </LogCategories>\n");
    x.push_str(&format!(
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"10.0\" tolerance=\"{}\" stepSize=\"0.01\"/>\n",
        real(d.rtol)
    ));
    x.push_str("  <ModelVariables>\n");
    for (i, v) in vars.iter().enumerate() {
        let (causality, initial) = match v.causality {
            Causality::Input => ("input", ""),
            Causality::Output => ("output", ""),
            Causality::Parameter => ("parameter", " initial=\"exact\""),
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
        match v.start {
            Start::Integer(s) => x.push_str(&format!("      <Integer start=\"{s}\" min=\"0\" max=\"1\"/>\n")),
            Start::Real(s) => x.push_str(&format!("      <Real unit=\"{}\" start=\"{}\"/>\n", esc(v.unit), real(s))),
            Start::None => x.push_str(&format!("      <Real unit=\"{}\"/>\n", esc(v.unit))),
        }
        x.push_str("    </ScalarVariable>\n");
    }
    x.push_str("  </ModelVariables>\n");
    x.push_str("  <ModelStructure>\n    <Outputs>\n");
    let inputs: Vec<String> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Input)
        .map(|(i, _)| (i + 1).to_string())
        .collect();
    let inputs = inputs.join(" ");
    for (i, v) in vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output) {
        let deps = if v.depends_on_inputs { inputs.as_str() } else { "" };
        x.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"{deps}\"/>\n", i + 1));
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    // Outputs with initial = calculated (all of them); no calculated parameters,
    // no Derivatives element. Dependencies omitted: may depend on every parameter.
    for (i, _) in vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output) {
        x.push_str(&format!("      <Unknown index=\"{}\"/>\n", i + 1));
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// documentation/index.html for the FMU archive.
pub fn documentation_html() -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>SphericalRobot FMU</title></head><body>\n");
    h.push_str("<h1>SphericalRobot: FMI 2.0 Co-Simulation FMU of the spherebot plant</h1>\n");
    h.push_str(
        "<p>A pendulum-driven spherical robot (shell, gimbal on the axle, counter-weight pendulum, drive and steer \
         motors) rolling without slipping on the plane Z = 0. Exact constrained Lagrangian dynamics with 5 degrees \
         of freedom and 12 states; see the project's MODEL.md for the equations.</p>\n",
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
        "The coordinates are singular with the axle vertical (cos(lean) = 0). A step that reaches it returns \
         fmi2Discard, fmi2GetBooleanStatus(fmi2Terminated) is then true; the state stays at the last good time \
         (fmi2GetRealStatus(fmi2LastSuccessfulTime)).",
        "If the integrator cannot meet its tolerance, fmi2DoStep returns fmi2Discard (terminated false): roll back \
         with fmi2SetFMUstate and try other settings.",
        "When the contact force says the shell would lift off or slip, fmi2DoStep logs it and returns fmi2Warning; \
         the exact trajectory goes on.",
        "No directional derivatives, no input or output derivatives, no asynchronous steps: those functions return \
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
