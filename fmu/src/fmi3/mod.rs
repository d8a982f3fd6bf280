//! The FMI 3.0 layer, safe part: the FMI 3 state table, the instantiation
//! token, the names FMI 3 gives the functions, and `modelDescription.xml`
//! for `SphericalRobot-fmi3.fmu`.
//!
//! The layer is thin, like the Reference FMUs' `fmi3Functions.c`: the
//! `extern "C"` functions (`fmi3/ffi.rs`, a child of the crate's `ffi`
//! module so that it shares its handle registry and pointer checks) check
//! the FMI 3 call sequence with [`Func3::mask`], then call the same
//! [`crate::instance::Instance`] methods the FMI 2 functions call. The model
//! description comes from the same variable table ([`crate::vars`]) as the
//! FMI 2 one, itself derived from the plant's one declaration of names
//! ([`spherebot_plant::names`]).
//!
//! FMI 3 states map onto the instance's [`Mode`](crate::state::Mode): Instantiated and
//! Initialization Mode are the same; Step Mode is [`Mode::StepComplete`](crate::state::Mode::StepComplete);
//! Terminated is the same. FMI 3 has no Step Failed state: after `fmi3DoStep`
//! returns `fmi3Discard` the instance stays in Step Mode at its last good
//! state (`lastSuccessfulTime`), and a retry from there is accepted.

use spherebot_plant::names::TIME_VR;

use crate::state::bits::{CONT, DONE as STEP, ERR, EVT, INIT, INS, TERM};
use crate::vars::{self, esc, real, Causality, Start, Target, MODEL_IDENTIFIER};

/// Writes `EXPORTED_FUNCTIONS` from a function list.
macro_rules! function_names {
    ($(#[doc = $doc:literal])* [$n:literal] $($f:ident: $t:ident),* $(,)?) => {
        $(#[doc = $doc])*
        pub const EXPORTED_FUNCTIONS: [&str; $n] = [$(stringify!($f)),*];
    };
}

fmi3_functions!(function_names);

/// The FMI 3 interface an instance was created for: the shared instance
/// logic's own [`crate::instance::Interface`].
pub use crate::instance::Interface as Kind;

/// Every state an FMI 3 instance can be in (Step Failed, Step in Progress and
/// Step Canceled are FMI 2 states an FMI 3 instance never enters).
const ANY: u16 = INS | INIT | STEP | TERM | ERR | EVT | CONT;

/// Every FMI 3 function that takes an instance, as far as its legal states
/// differ by function (FMI 3.0.2, the state machines of §3.2 and §4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Func3 {
    SetDebugLogging,
    Reset,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    GetValues,
    SetValues,
    FmuState,
    DirectionalDerivative,
    DoStep,
    EnterEventMode,
    UpdateDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetContinuousStateDerivatives,
    /// fmi3GetContinuousStates and fmi3GetEventIndicators.
    GetContinuousStates,
    GetNominalsOfContinuousStates,
    /// fmi3GetNumberOfContinuousStates and fmi3GetNumberOfEventIndicators.
    GetNumbers,
    /// A function of a capability the FMU does not have: legal to call in any
    /// state, always answered with fmi3Error and a message.
    Unsupported,
}

impl Func3 {
    /// States in which the call is legal.
    pub const fn mask(self) -> u16 {
        match self {
            Func3::SetDebugLogging | Func3::Reset | Func3::Unsupported | Func3::FmuState => ANY,
            Func3::EnterInitializationMode => INS,
            Func3::ExitInitializationMode => INIT,
            Func3::Terminate => STEP | EVT | CONT,
            // Inputs may be set in Instantiated (as for FMI 2); per variable, `Instance::set_real` decides.
            Func3::SetValues => INS | INIT | STEP | EVT | CONT,
            Func3::GetValues => INIT | STEP | TERM | ERR | EVT | CONT,
            Func3::DirectionalDerivative => INIT | STEP | TERM | EVT | CONT,
            Func3::DoStep => STEP,
            Func3::EnterEventMode => CONT,
            Func3::UpdateDiscreteStates | Func3::EnterContinuousTimeMode => EVT,
            Func3::CompletedIntegratorStep | Func3::SetContinuousStates => CONT,
            Func3::SetTime => EVT | CONT,
            Func3::GetContinuousStateDerivatives => EVT | CONT | TERM,
            Func3::GetContinuousStates => INIT | EVT | CONT | TERM,
            Func3::GetNominalsOfContinuousStates => INS | EVT | CONT | TERM,
            Func3::GetNumbers => ANY,
        }
    }

    /// May the function run on a poisoned instance (one that panicked)?
    pub const fn allowed_when_poisoned(self) -> bool {
        matches!(self, Func3::Reset | Func3::SetDebugLogging)
    }
}

/// The FMI 3 name of an FMI 2 function or status named in a message of the
/// shared instance logic (`fmi2GetReal` → `fmi3GetFloat64`, `fmi2DoStep` →
/// `fmi3DoStep`, `fmi2FMUstate` → `fmi3FMUState`, …).
fn fmi3_name(word: &str) -> String {
    let rest = &word["fmi2".len()..];
    let mapped = match rest {
        "GetReal" => "GetFloat64",
        "SetReal" => "SetFloat64",
        "GetInteger" => "GetInt32",
        "SetInteger" => "SetInt32",
        "SetupExperiment" => "EnterInitializationMode",
        "DeSerializeFMUstate" => "DeserializeFMUState",
        "Instantiate" => "InstantiateCoSimulation",
        "GetDerivatives" => "GetContinuousStateDerivatives",
        "NewDiscreteStates" => "UpdateDiscreteStates",
        "Real" => "Float64",
        "Integer" => "Int32",
        other => return format!("fmi3{}", other.replace("FMUstate", "FMUState")),
    };
    format!("fmi3{mapped}")
}

/// A message of the shared instance logic in FMI 3's words: every FMI 2
/// function name becomes its FMI 3 counterpart, and the FMI 2 Co-Simulation
/// state names become FMI 3's (`StepComplete` → `StepMode`).
pub fn rename(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    let mut rest = text;
    while let Some(i) = rest.find("fmi2") {
        out.push_str(&rest[..i]);
        let word = &rest[i..];
        let end = word.find(|c: char| !c.is_ascii_alphanumeric() && c != '_').unwrap_or(word.len());
        out.push_str(&fmi3_name(&word[..end]));
        rest = &word[end..];
    }
    out.push_str(rest);
    out.replace("state StepComplete", "state StepMode")
        .replace("state StepFailed", "state StepMode")
        .replace("FMI 2.0.5", "FMI 3.0")
}

/// The instantiation token: a 128-bit FNV-1a hash, in GUID form, of the FMI 2
/// GUID (itself a hash of the variable table) and everything FMI 3 adds (the
/// time variable's value reference).
pub fn instantiation_token() -> String {
    vars::guid_of(&format!("fmi3;{};{};time={TIME_VR}", MODEL_IDENTIFIER, vars::guid()))
}

/// The complete FMI 3.0 `modelDescription.xml` of `SphericalRobot-fmi3.fmu`.
pub fn model_description_xml() -> String {
    let vars = vars::variables();
    let mut x = vars::description_head(
        "3.0",
        ("instantiationToken", &instantiation_token()),
        "",
        "canBeInstantiatedOnlyOncePerProcess=\"false\" canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\" \
         providesDirectionalDerivatives=\"true\" providesAdjointDerivatives=\"true\" \
         providesPerElementDependencies=\"false\" needsCompletedIntegratorStep=\"true\" \
         providesEvaluateDiscreteStates=\"false\"",
        "canBeInstantiatedOnlyOncePerProcess=\"false\" canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\" \
         providesDirectionalDerivatives=\"true\" providesAdjointDerivatives=\"true\" \
         providesPerElementDependencies=\"false\" canHandleVariableCommunicationStepSize=\"true\" \
         maxOutputDerivativeOrder=\"0\" providesIntermediateUpdate=\"false\" mightReturnEarlyFromDoStep=\"false\" \
         canReturnEarlyAfterIntermediateUpdate=\"false\" hasEventMode=\"false\" \
         providesEvaluateDiscreteStates=\"false\"",
    );
    vars::units_to_variables(&mut x, rename);
    x.push_str(&format!(
        "    <Float64 name=\"time\" valueReference=\"{TIME_VR}\" causality=\"independent\" \
         variability=\"continuous\" unit=\"s\" description=\"simulation time\"/>\n"
    ));
    let vr_of =
        |t: Target| -> u32 { vars.iter().find(|v| v.target == t).map(|v| v.vr).expect("every target is a variable") };
    for v in &vars {
        let (causality, variability, initial) = match v.causality {
            Causality::Input => ("input", "continuous", ""),
            Causality::Output => ("output", "continuous", ""),
            Causality::Parameter => ("parameter", "fixed", " initial=\"exact\""),
            Causality::Local => ("local", "continuous", ""),
        };
        let mut extra = String::new();
        if let Some(n) = v.nominal {
            extra.push_str(&format!(" nominal=\"{}\"", real(n)));
        }
        if let Target::Derivative(k) = v.target {
            extra.push_str(&format!(" derivative=\"{}\"", vr_of(Target::State(k))));
        }
        let common = format!(
            "name=\"{}\" valueReference=\"{}\" causality=\"{causality}\" variability=\"{variability}\"{initial} \
             description=\"{}\"",
            esc(v.name),
            v.vr,
            esc(&rename(v.description))
        );
        match v.start {
            Start::Integer(s) => {
                let (lo, hi) = v.integer_range.unwrap_or((i32::MIN as i64, i32::MAX as i64));
                x.push_str(&format!("    <Int32 {common} min=\"{lo}\" max=\"{hi}\" start=\"{s}\"/>\n"));
            }
            Start::Real(s) => {
                x.push_str(&format!("    <Float64 {common} unit=\"{}\" start=\"{}\"/>\n", esc(v.unit), real(s)))
            }
            Start::None => x.push_str(&format!("    <Float64 {common} unit=\"{}\"{extra}/>\n", esc(v.unit))),
        }
    }
    x.push_str("  </ModelVariables>\n");
    // Dependencies as value references of continuous states and inputs, ascending: the same
    // exact structure as the FMI 2 description's (`vars::structure`). Outputs, continuous states
    // and their derivatives are calculated from the parameters, initial conditions and inputs.
    x.push_str("  <ModelStructure>\n");
    let tags = ["Output", "ContinuousStateDerivative", "InitialUnknown"];
    for (tag, entries) in tags.into_iter().zip(vars::structure(&vars, vr_of)) {
        for (i, deps) in entries {
            x.push_str(&format!("    <{tag} valueReference=\"{}\" dependencies=\"{deps}\"/>\n", vars[i].vr));
        }
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// `documentation/index.html` of the FMI 3 archive: the FMI 2 page in FMI 3's
/// words, with the instantiation token and platform of this archive.
pub fn documentation_html() -> String {
    rename(&vars::documentation_html_of("3.0"))
        .replace(
            &format!("GUID <code>{}</code>", vars::guid()),
            &format!("instantiationToken <code>{}</code>", instantiation_token()),
        )
        .replace("platform linux64", "platform x86_64-linux")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fmi2_names_become_fmi3_names() {
        assert_eq!(rename("fmi2GetReal: unknown value reference 7"), "fmi3GetFloat64: unknown value reference 7");
        assert_eq!(
            rename("fmi2DoStep: illegal call sequence: not allowed in state StepComplete"),
            "fmi3DoStep: illegal call sequence: not allowed in state StepMode"
        );
        assert_eq!(rename("call fmi2Reset or fmi2FreeInstance."), "call fmi3Reset or fmi3FreeInstance.");
        assert_eq!(rename("roll back with fmi2SetFMUstate"), "roll back with fmi3SetFMUState");
        assert_eq!(rename("fmi2DeSerializeFMUstate: x"), "fmi3DeserializeFMUState: x");
        assert_eq!(rename("no FMI names here"), "no FMI names here");
    }

    #[test]
    fn the_function_list_has_75_distinct_names() {
        let mut v = EXPORTED_FUNCTIONS.to_vec();
        v.sort();
        v.dedup();
        assert_eq!(v.len(), 75);
        assert!(v.iter().all(|f| f.starts_with("fmi3")));
    }

    #[test]
    fn value_references_are_unique_over_the_whole_fmu() {
        let mut vrs: Vec<u32> = vars::variables().iter().map(|v| v.vr).collect();
        vrs.push(TIME_VR);
        let n = vrs.len();
        vrs.sort();
        vrs.dedup();
        assert_eq!(vrs.len(), n);
    }

    #[test]
    fn the_token_differs_from_the_fmi2_guid() {
        assert_ne!(instantiation_token(), vars::guid());
        assert_eq!(instantiation_token().len(), vars::guid().len());
    }
}
