//! The model description (`modelDescription.xml`), read with a real XML parser.
//!
//! Only what a master needs is kept: the identity, the interfaces with their
//! capability flags, the default experiment, the variables and the model
//! structure's continuous states (with their derivatives) and outputs. Both
//! FMI 2.0 (`<ScalarVariable><Real/>`, ModelStructure by 1-based index) and
//! FMI 3.0 (typed elements such as `<Float64>`, value references unique over
//! the whole FMU, ModelStructure by value reference) are read into the same
//! [`ModelDescription`].

use std::collections::HashMap;

use crate::error::DescriptionError;

/// The FMI version of a model description.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

/// The base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseType {
    /// `Real` (FMI 2), a double.
    Real,
    /// `Integer` (FMI 2), a C `int`.
    Integer,
    /// `Boolean` (FMI 2), a C `int` 0 or 1.
    Boolean,
    /// `String`.
    String,
    /// `Enumeration` (FMI 2 and 3), accessed as an Integer (FMI 2) or an Int64 (FMI 3).
    Enumeration,
    /// `Float64` (FMI 3).
    Float64,
    /// `Float32` (FMI 3).
    Float32,
    /// `Int8`, `UInt8`, `Int16`, `UInt16`, `Int32`, `UInt32`, `Int64` or `UInt64` (FMI 3): the
    /// element name.
    Int(&'static str),
    /// `Binary` (FMI 3).
    Binary,
    /// `Clock` (FMI 3).
    Clock,
}

/// A variable's causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// `parameter`.
    Parameter,
    /// `calculatedParameter`.
    CalculatedParameter,
    /// `input`.
    Input,
    /// `output`.
    Output,
    /// `local` (the default).
    Local,
    /// `independent`.
    Independent,
}

/// A variable's variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// `constant`.
    Constant,
    /// `fixed`.
    Fixed,
    /// `tunable`.
    Tunable,
    /// `discrete`.
    Discrete,
    /// `continuous` (the default).
    Continuous,
}

/// One model variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// The name.
    pub name: String,
    /// The value reference.
    pub vr: u32,
    /// The base type.
    pub base_type: BaseType,
    /// The causality.
    pub causality: Causality,
    /// The variability.
    pub variability: Variability,
    /// The `start` attribute, as written.
    pub start: Option<String>,
    /// The `unit` attribute (Real only).
    pub unit: Option<String>,
    /// The description.
    pub description: Option<String>,
    /// The state this variable is the derivative of (`derivative`), as the state's value
    /// reference (FMI 2 writes a 1-based variable index; it is resolved here).
    pub derivative_of: Option<u32>,
}

/// An interface the FMU declares (`<CoSimulation>` or `<ModelExchange>`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Interface {
    /// The model identifier: the binary's file name without extension.
    pub model_identifier: String,
    /// `canHandleVariableCommunicationStepSize` (Co-Simulation).
    pub can_handle_variable_communication_step_size: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative`.
    pub provides_directional_derivative: bool,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `providesAdjointDerivatives` (FMI 3).
    pub provides_adjoint_derivatives: bool,
    /// Whether the master must call `CompletedIntegratorStep` (Model Exchange): FMI 2's
    /// `completedIntegratorStepNotNeeded` negated, FMI 3's `needsCompletedIntegratorStep`.
    pub needs_completed_integrator_step: bool,
}

/// `<DefaultExperiment>`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DefaultExperiment {
    /// `startTime`.
    pub start_time: Option<f64>,
    /// `stopTime`.
    pub stop_time: Option<f64>,
    /// `tolerance`.
    pub tolerance: Option<f64>,
    /// `stepSize`.
    pub step_size: Option<f64>,
}

/// A parsed model description.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    /// The FMI version.
    pub fmi_version: FmiVersion,
    /// `modelName`.
    pub model_name: String,
    /// `guid` (FMI 2) or `instantiationToken` (FMI 3), compared by the FMU when it is
    /// instantiated.
    pub guid: String,
    /// `numberOfEventIndicators` (FMI 2 root attribute; FMI 3: the `<EventIndicator>` count).
    pub number_of_event_indicators: usize,
    /// `<CoSimulation>`, if declared.
    pub co_simulation: Option<Interface>,
    /// `<ModelExchange>`, if declared.
    pub model_exchange: Option<Interface>,
    /// `<DefaultExperiment>`.
    pub default_experiment: DefaultExperiment,
    /// The variables, in declaration order.
    pub variables: Vec<Variable>,
    /// The continuous states, in the order of the state vector (the order of
    /// `<Derivatives>` / `<ContinuousStateDerivative>`): each state's value reference and its
    /// derivative's.
    pub continuous_states: Vec<ContinuousState>,
    /// The outputs of `<ModelStructure>`, as value references, in their order.
    pub outputs: Vec<u32>,
    by_name: HashMap<String, usize>,
}

/// One continuous state and its derivative.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ContinuousState {
    /// The state's value reference.
    pub state: u32,
    /// The derivative's value reference.
    pub derivative: u32,
}

fn req<'a>(n: roxmltree::Node<'a, '_>, attribute: &'static str) -> Result<&'a str, DescriptionError> {
    n.attribute(attribute)
        .ok_or_else(|| DescriptionError::MissingAttribute { element: n.tag_name().name().into(), attribute })
}

fn bad(n: roxmltree::Node<'_, '_>, attribute: &'static str, value: &str) -> DescriptionError {
    DescriptionError::BadAttribute { element: n.tag_name().name().into(), attribute, value: value.into() }
}

fn flag(n: roxmltree::Node<'_, '_>, attribute: &'static str) -> Result<bool, DescriptionError> {
    match n.attribute(attribute) {
        None | Some("false") => Ok(false),
        Some("true") => Ok(true),
        Some(v) => Err(bad(n, attribute, v)),
    }
}

fn real(n: roxmltree::Node<'_, '_>, attribute: &'static str) -> Result<Option<f64>, DescriptionError> {
    match n.attribute(attribute) {
        None => Ok(None),
        Some(v) => v.trim().parse().map(Some).map_err(|_| bad(n, attribute, v)),
    }
}

fn interface(n: roxmltree::Node<'_, '_>, v: FmiVersion) -> Result<Interface, DescriptionError> {
    let me = n.has_tag_name("ModelExchange");
    Ok(match v {
        FmiVersion::V2 => Interface {
            model_identifier: req(n, "modelIdentifier")?.to_string(),
            can_handle_variable_communication_step_size: flag(n, "canHandleVariableCommunicationStepSize")?,
            can_get_and_set_fmu_state: flag(n, "canGetAndSetFMUstate")?,
            can_serialize_fmu_state: flag(n, "canSerializeFMUstate")?,
            provides_directional_derivative: flag(n, "providesDirectionalDerivative")?,
            can_be_instantiated_only_once_per_process: flag(n, "canBeInstantiatedOnlyOncePerProcess")?,
            provides_adjoint_derivatives: false,
            needs_completed_integrator_step: me && !flag(n, "completedIntegratorStepNotNeeded")?,
        },
        FmiVersion::V3 => Interface {
            model_identifier: req(n, "modelIdentifier")?.to_string(),
            can_handle_variable_communication_step_size: flag(n, "canHandleVariableCommunicationStepSize")?,
            can_get_and_set_fmu_state: flag(n, "canGetAndSetFMUState")?,
            can_serialize_fmu_state: flag(n, "canSerializeFMUState")?,
            provides_directional_derivative: flag(n, "providesDirectionalDerivatives")?,
            can_be_instantiated_only_once_per_process: flag(n, "canBeInstantiatedOnlyOncePerProcess")?,
            provides_adjoint_derivatives: flag(n, "providesAdjointDerivatives")?,
            needs_completed_integrator_step: me && flag(n, "needsCompletedIntegratorStep")?,
        },
    })
}

fn vr_attr(n: roxmltree::Node<'_, '_>, attribute: &'static str) -> Result<u32, DescriptionError> {
    let t = req(n, attribute)?;
    t.trim().parse().map_err(|_| bad(n, attribute, t))
}

/// The FMI 3 base type of a variable element, `None` for elements that are not variables.
fn base_type3(tag: &str) -> Option<BaseType> {
    Some(match tag {
        "Float64" => BaseType::Float64,
        "Float32" => BaseType::Float32,
        "Int8" => BaseType::Int("Int8"),
        "UInt8" => BaseType::Int("UInt8"),
        "Int16" => BaseType::Int("Int16"),
        "UInt16" => BaseType::Int("UInt16"),
        "Int32" => BaseType::Int("Int32"),
        "UInt32" => BaseType::Int("UInt32"),
        "Int64" => BaseType::Int("Int64"),
        "UInt64" => BaseType::Int("UInt64"),
        "Boolean" => BaseType::Boolean,
        "String" => BaseType::String,
        "Binary" => BaseType::Binary,
        "Enumeration" => BaseType::Enumeration,
        "Clock" => BaseType::Clock,
        _ => return None,
    })
}

/// A variable and the raw `derivative` attribute (FMI 2: a 1-based index, FMI 3: a value
/// reference), resolved by the caller.
fn variable(n: roxmltree::Node<'_, '_>, v: FmiVersion) -> Result<(Variable, Option<u32>), DescriptionError> {
    let name = req(n, "name")?.to_string();
    let vr = vr_attr(n, "valueReference")?;
    let causality = match n.attribute("causality").unwrap_or("local") {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        v => return Err(bad(n, "causality", v)),
    };
    let variability = match n.attribute("variability").unwrap_or("continuous") {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "discrete" => Variability::Discrete,
        "continuous" => Variability::Continuous,
        v => return Err(bad(n, "variability", v)),
    };
    let (base_type, ty) = match v {
        FmiVersion::V2 => n
            .children()
            .filter(|c| c.is_element())
            .find_map(|c| {
                let t = match c.tag_name().name() {
                    "Real" => BaseType::Real,
                    "Integer" => BaseType::Integer,
                    "Boolean" => BaseType::Boolean,
                    "String" => BaseType::String,
                    "Enumeration" => BaseType::Enumeration,
                    _ => return None,
                };
                Some((t, c))
            })
            .ok_or_else(|| DescriptionError::NoType(name.clone()))?,
        FmiVersion::V3 => (base_type3(n.tag_name().name()).ok_or_else(|| DescriptionError::NoType(name.clone()))?, n),
    };
    let derivative = match ty.attribute("derivative") {
        None => None,
        Some(t) => Some(t.trim().parse().map_err(|_| bad(ty, "derivative", t))?),
    };
    // FMI 3 strings carry their start as `<Start value=".."/>` children.
    let start = ty.attribute("start").map(str::to_string).or_else(|| {
        (v == FmiVersion::V3 && base_type == BaseType::String)
            .then(|| ty.children().find(|c| c.has_tag_name("Start")).and_then(|c| c.attribute("value")))
            .flatten()
            .map(str::to_string)
    });
    let var = Variable {
        name,
        vr,
        base_type,
        causality,
        variability,
        start,
        unit: ty.attribute("unit").map(str::to_string),
        description: n.attribute("description").map(str::to_string),
        derivative_of: None,
    };
    Ok((var, derivative))
}

impl ModelDescription {
    /// Parse the text of a `modelDescription.xml`.
    pub fn parse(xml: &str) -> Result<ModelDescription, DescriptionError> {
        let doc = roxmltree::Document::parse(xml)?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(DescriptionError::Root(root.tag_name().name().into()));
        }
        let version = req(root, "fmiVersion")?;
        let fmi_version = match version.trim() {
            "2.0" => FmiVersion::V2,
            v if v.starts_with("3.") => FmiVersion::V3,
            v => return Err(DescriptionError::UnsupportedVersion(v.into())),
        };
        let guid = match fmi_version {
            FmiVersion::V2 => req(root, "guid")?,
            FmiVersion::V3 => req(root, "instantiationToken")?,
        };
        let number_of_event_indicators = match root.attribute("numberOfEventIndicators") {
            Some(t) if fmi_version == FmiVersion::V2 => {
                t.trim().parse().map_err(|_| bad(root, "numberOfEventIndicators", t))?
            }
            _ => 0,
        };
        let mut md = ModelDescription {
            fmi_version,
            model_name: req(root, "modelName")?.to_string(),
            guid: guid.to_string(),
            number_of_event_indicators,
            co_simulation: None,
            model_exchange: None,
            default_experiment: DefaultExperiment::default(),
            variables: Vec::new(),
            continuous_states: Vec::new(),
            outputs: Vec::new(),
            by_name: HashMap::new(),
        };
        let mut raw_derivative = Vec::new();
        let mut structure = None;
        for c in root.children().filter(|c| c.is_element()) {
            match c.tag_name().name() {
                "CoSimulation" => md.co_simulation = Some(interface(c, fmi_version)?),
                "ModelExchange" => md.model_exchange = Some(interface(c, fmi_version)?),
                "DefaultExperiment" => {
                    md.default_experiment = DefaultExperiment {
                        start_time: real(c, "startTime")?,
                        stop_time: real(c, "stopTime")?,
                        tolerance: real(c, "tolerance")?,
                        step_size: real(c, "stepSize")?,
                    }
                }
                "ModelVariables" => {
                    let vars = c.children().filter(|v| match fmi_version {
                        FmiVersion::V2 => v.has_tag_name("ScalarVariable"),
                        FmiVersion::V3 => v.is_element() && base_type3(v.tag_name().name()).is_some(),
                    });
                    for v in vars {
                        let (v, d) = variable(v, fmi_version)?;
                        if md.by_name.insert(v.name.clone(), md.variables.len()).is_some() {
                            return Err(DescriptionError::DuplicateName(v.name));
                        }
                        md.variables.push(v);
                        raw_derivative.push(d);
                    }
                }
                "ModelStructure" => structure = Some(c),
                _ => {}
            }
        }
        if md.co_simulation.is_none() && md.model_exchange.is_none() {
            return Err(DescriptionError::NoInterface);
        }
        // Resolve `derivative` to the state's value reference.
        for (k, d) in raw_derivative.into_iter().enumerate() {
            let Some(d) = d else { continue };
            let state = match fmi_version {
                FmiVersion::V2 => (d as usize).checked_sub(1).and_then(|i| md.variables.get(i)).map(|v| v.vr),
                FmiVersion::V3 => md.variables.iter().any(|v| v.vr == d).then_some(d),
            };
            let state = state.ok_or_else(|| DescriptionError::BadReference {
                element: md.variables[k].name.clone(),
                attribute: "derivative",
                value: d,
            })?;
            md.variables[k].derivative_of = Some(state);
        }
        if let Some(s) = structure {
            md.read_structure(s)?;
        }
        Ok(md)
    }

    /// `<ModelStructure>`: outputs, and the continuous states through their derivatives.
    fn read_structure(&mut self, s: roxmltree::Node<'_, '_>) -> Result<(), DescriptionError> {
        let unknowns = |parent: &str, tag: &str| -> Result<Vec<(roxmltree::Node<'_, '_>, usize)>, DescriptionError> {
            let mut out = Vec::new();
            let nodes: Vec<_> = match self.fmi_version {
                FmiVersion::V2 => s
                    .children()
                    .filter(|c| c.has_tag_name(parent))
                    .flat_map(|c| c.children().filter(|u| u.has_tag_name("Unknown")))
                    .collect(),
                FmiVersion::V3 => s.children().filter(|c| c.has_tag_name(tag)).collect(),
            };
            for u in nodes {
                let k = match self.fmi_version {
                    FmiVersion::V2 => {
                        let i = vr_attr(u, "index")? as usize;
                        i.checked_sub(1).filter(|&i| i < self.variables.len())
                    }
                    FmiVersion::V3 => {
                        let vr = vr_attr(u, "valueReference")?;
                        self.variables.iter().position(|v| v.vr == vr)
                    }
                };
                let key = if self.fmi_version == FmiVersion::V2 { "index" } else { "valueReference" };
                let k = k.ok_or_else(|| bad(u, key, u.attribute(key).unwrap_or_default()))?;
                out.push((u, k));
            }
            Ok(out)
        };
        let outputs = unknowns("Outputs", "Output")?;
        let derivatives = unknowns("Derivatives", "ContinuousStateDerivative")?;
        if self.fmi_version == FmiVersion::V3 {
            self.number_of_event_indicators = unknowns("", "EventIndicator")?.len();
        }
        self.outputs = outputs.iter().map(|&(_, k)| self.variables[k].vr).collect();
        self.continuous_states = Vec::with_capacity(derivatives.len());
        for (u, k) in derivatives {
            let v = &self.variables[k];
            let state = v.derivative_of.ok_or_else(|| DescriptionError::NotADerivative {
                element: u.tag_name().name().into(),
                variable: v.name.clone(),
            })?;
            self.continuous_states.push(ContinuousState { state, derivative: v.vr });
        }
        Ok(())
    }

    /// The variable with value reference `vr` (FMI 3: unique; FMI 2: the first of any base type).
    pub fn variable_by_vr(&self, vr: u32) -> Option<&Variable> {
        self.variables.iter().find(|v| v.vr == vr)
    }

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.by_name.get(name).map(|&i| &self.variables[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{g}">
  <CoSimulation modelIdentifier="Mid" canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>
  <ModelVariables>
    <!-- a comment, and an attribute order other than the usual one -->
    <ScalarVariable valueReference="7" name="x" causality="output"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed">
      <Integer start="3"/>
    </ScalarVariable>
    <ScalarVariable name="a&amp;b" valueReference="2"><Boolean/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    #[test]
    fn reads_identity_interface_and_variables() {
        let md = ModelDescription::parse(XML).unwrap();
        assert_eq!((md.model_name.as_str(), md.guid.as_str()), ("M", "{g}"));
        let cs = md.co_simulation.as_ref().unwrap();
        assert_eq!(cs.model_identifier, "Mid");
        assert!(cs.can_get_and_set_fmu_state && cs.can_serialize_fmu_state && !cs.provides_directional_derivative);
        assert!(md.model_exchange.is_none());
        assert_eq!(md.default_experiment.stop_time, Some(3.0));
        assert_eq!(md.default_experiment.tolerance, None);
        let x = md.variable("x").unwrap();
        assert_eq!(
            (x.vr, x.base_type, x.causality, x.variability),
            (7, BaseType::Real, Causality::Output, Variability::Continuous)
        );
        assert_eq!(x.unit.as_deref(), Some("m"));
        let k = md.variable("k").unwrap();
        assert_eq!((k.vr, k.base_type, k.start.as_deref()), (1, BaseType::Integer, Some("3")));
        // Entities are decoded: a string search would see `a&amp;b`.
        assert_eq!(md.variable("a&b").unwrap().causality, Causality::Local);
        assert!(md.variable("a&amp;b").is_none());
    }

    #[test]
    fn malformed_descriptions_are_errors_naming_the_field() {
        let e = |xml: &str| ModelDescription::parse(xml).unwrap_err().to_string();
        assert!(e("<fmiModelDescription").contains("XML"));
        assert!(e("<other/>").contains("`other`"));
        assert!(
            e(r#"<fmiModelDescription fmiVersion="4.0" modelName="M" instantiationToken="t"/>"#).contains("\"4.0\"")
        );
        assert!(e(r#"<fmiModelDescription fmiVersion="3.0" modelName="M" guid="t"><CoSimulation modelIdentifier="a"/></fmiModelDescription>"#)
            .contains("`instantiationToken`"));
        assert!(e(r#"<fmiModelDescription fmiVersion="2.0" modelName="M"><CoSimulation modelIdentifier="a"/></fmiModelDescription>"#)
            .contains("`guid`"));
        assert!(e(r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"/>"#).contains("neither"));
        let with = |vars: &str| {
            format!(
                r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><CoSimulation modelIdentifier="a"/><ModelVariables>{vars}</ModelVariables></fmiModelDescription>"#
            )
        };
        assert!(e(&with(r#"<ScalarVariable name="x" valueReference="-1"><Real/></ScalarVariable>"#))
            .contains("valueReference"));
        assert!(e(&with(r#"<ScalarVariable name="x"><Real/></ScalarVariable>"#)).contains("`valueReference`"));
        assert!(e(&with(r#"<ScalarVariable name="x" valueReference="1"/>"#)).contains("`x`"));
        assert!(e(&with(
            r#"<ScalarVariable name="x" valueReference="1" causality="sideways"><Real/></ScalarVariable>"#
        ))
        .contains("sideways"));
        let dup = r#"<ScalarVariable name="x" valueReference="1"><Real/></ScalarVariable><ScalarVariable name="x" valueReference="2"><Real/></ScalarVariable>"#;
        assert!(e(&with(dup)).contains("twice"));
        assert!(e(r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g"><CoSimulation modelIdentifier="a" canGetAndSetFMUstate="yes"/></fmiModelDescription>"#)
            .contains("\"yes\""));
    }

    #[test]
    fn reads_fmi2_model_exchange_states_and_derivatives() {
        let xml = r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g" numberOfEventIndicators="2">
  <ModelExchange modelIdentifier="m" completedIntegratorStepNotNeeded="false" providesDirectionalDerivative="true"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="10"><Real/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="11"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="12"><Real/></ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="13"><Real derivative="3"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="14" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="5"/></Outputs>
    <Derivatives><Unknown index="4" dependencies="1"/><Unknown index="2"/></Derivatives>
  </ModelStructure>
</fmiModelDescription>"#;
        let md = ModelDescription::parse(xml).unwrap();
        let me = md.model_exchange.as_ref().unwrap();
        assert!(me.needs_completed_integrator_step && me.provides_directional_derivative);
        assert_eq!(md.number_of_event_indicators, 2);
        // The state vector follows the order of <Derivatives>, not of the variables.
        assert_eq!(
            md.continuous_states,
            [ContinuousState { state: 12, derivative: 13 }, ContinuousState { state: 10, derivative: 11 }]
        );
        assert_eq!(md.outputs, [14]);
        assert_eq!(md.variable("der(x)").unwrap().derivative_of, Some(10));
        let bad = xml.replace(r#"<Real derivative="3"/>"#, r#"<Real derivative="9"/>"#);
        assert!(ModelDescription::parse(&bad).unwrap_err().to_string().contains("`derivative` = 9"));
        let not_der = xml.replace(r#"<Unknown index="2"/>"#, r#"<Unknown index="5"/>"#);
        assert!(ModelDescription::parse(&not_der).unwrap_err().to_string().contains("`y`"));
    }

    #[test]
    fn reads_fmi3_typed_variables_and_structure_by_value_reference() {
        let xml = r#"<fmiModelDescription fmiVersion="3.0" modelName="M" instantiationToken="{t}">
  <ModelExchange modelIdentifier="m" needsCompletedIntegratorStep="true" providesDirectionalDerivatives="true"
    providesAdjointDerivatives="true" canGetAndSetFMUState="true"/>
  <CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true" canSerializeFMUState="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="5" start="1" unit="m"/>
    <Float64 name="der(x)" valueReference="6" derivative="5"/>
    <Int32 name="n" valueReference="7" causality="parameter" variability="fixed" start="3"/>
    <String name="s" valueReference="8" causality="parameter" variability="fixed"><Start value="hi"/></String>
    <Float64 name="y" valueReference="9" causality="output"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="9"/>
    <ContinuousStateDerivative valueReference="6"/>
    <InitialUnknown valueReference="6"/>
    <EventIndicator valueReference="9"/>
  </ModelStructure>
</fmiModelDescription>"#;
        let md = ModelDescription::parse(xml).unwrap();
        assert_eq!((md.fmi_version, md.guid.as_str()), (FmiVersion::V3, "{t}"));
        let me = md.model_exchange.as_ref().unwrap();
        assert!(me.needs_completed_integrator_step && me.provides_adjoint_derivatives && me.can_get_and_set_fmu_state);
        let cs = md.co_simulation.as_ref().unwrap();
        assert!(cs.can_handle_variable_communication_step_size && cs.can_serialize_fmu_state);
        assert!(!cs.needs_completed_integrator_step, "a Co-Simulation flag never");
        assert_eq!(md.variable("time").unwrap().causality, Causality::Independent);
        assert_eq!(md.variable("x").unwrap().base_type, BaseType::Float64);
        assert_eq!(md.variable("n").unwrap().base_type, BaseType::Int("Int32"));
        assert_eq!(md.variable("s").unwrap().start.as_deref(), Some("hi"));
        assert_eq!(md.continuous_states, [ContinuousState { state: 5, derivative: 6 }]);
        assert_eq!((md.outputs.as_slice(), md.number_of_event_indicators), (&[9][..], 1));
        let bad = xml.replace(r#"<Output valueReference="9"/>"#, r#"<Output valueReference="99"/>"#);
        assert!(ModelDescription::parse(&bad).unwrap_err().to_string().contains("\"99\""));
    }
}
