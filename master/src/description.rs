//! The model description (`modelDescription.xml`), read with a real XML parser.
//!
//! Only what a master needs is kept: the identity, the interfaces with their
//! capability flags, the default experiment and the variables. FMI 2.0 is read
//! today; [`FmiVersion`] leaves room for FMI 3.0, whose variables are typed
//! elements with value references unique over the whole FMU.

use std::collections::HashMap;

use crate::error::DescriptionError;

/// The FMI version of a model description.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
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
    /// `Enumeration` (FMI 2), accessed as an Integer.
    Enumeration,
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
    /// `guid` (FMI 2), compared by the FMU in `fmi2Instantiate`.
    pub guid: String,
    /// `<CoSimulation>`, if declared.
    pub co_simulation: Option<Interface>,
    /// `<ModelExchange>`, if declared.
    pub model_exchange: Option<Interface>,
    /// `<DefaultExperiment>`.
    pub default_experiment: DefaultExperiment,
    /// The variables, in declaration order.
    pub variables: Vec<Variable>,
    by_name: HashMap<String, usize>,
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

fn interface(n: roxmltree::Node<'_, '_>) -> Result<Interface, DescriptionError> {
    Ok(Interface {
        model_identifier: req(n, "modelIdentifier")?.to_string(),
        can_handle_variable_communication_step_size: flag(n, "canHandleVariableCommunicationStepSize")?,
        can_get_and_set_fmu_state: flag(n, "canGetAndSetFMUstate")?,
        can_serialize_fmu_state: flag(n, "canSerializeFMUstate")?,
        provides_directional_derivative: flag(n, "providesDirectionalDerivative")?,
        can_be_instantiated_only_once_per_process: flag(n, "canBeInstantiatedOnlyOncePerProcess")?,
    })
}

fn variable(n: roxmltree::Node<'_, '_>) -> Result<Variable, DescriptionError> {
    let name = req(n, "name")?.to_string();
    let vr_text = req(n, "valueReference")?;
    let vr = vr_text.trim().parse().map_err(|_| bad(n, "valueReference", vr_text))?;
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
    let (base_type, ty) = n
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
        .ok_or_else(|| DescriptionError::NoType(name.clone()))?;
    Ok(Variable {
        name,
        vr,
        base_type,
        causality,
        variability,
        start: ty.attribute("start").map(str::to_string),
        unit: ty.attribute("unit").map(str::to_string),
        description: n.attribute("description").map(str::to_string),
    })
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
            v => return Err(DescriptionError::UnsupportedVersion(v.into())),
        };
        let mut md = ModelDescription {
            fmi_version,
            model_name: req(root, "modelName")?.to_string(),
            guid: req(root, "guid")?.to_string(),
            co_simulation: None,
            model_exchange: None,
            default_experiment: DefaultExperiment::default(),
            variables: Vec::new(),
            by_name: HashMap::new(),
        };
        for c in root.children().filter(|c| c.is_element()) {
            match c.tag_name().name() {
                "CoSimulation" => md.co_simulation = Some(interface(c)?),
                "ModelExchange" => md.model_exchange = Some(interface(c)?),
                "DefaultExperiment" => {
                    md.default_experiment = DefaultExperiment {
                        start_time: real(c, "startTime")?,
                        stop_time: real(c, "stopTime")?,
                        tolerance: real(c, "tolerance")?,
                        step_size: real(c, "stepSize")?,
                    }
                }
                "ModelVariables" => {
                    for v in c.children().filter(|v| v.has_tag_name("ScalarVariable")) {
                        let v = variable(v)?;
                        if md.by_name.insert(v.name.clone(), md.variables.len()).is_some() {
                            return Err(DescriptionError::DuplicateName(v.name));
                        }
                        md.variables.push(v);
                    }
                }
                _ => {}
            }
        }
        if md.co_simulation.is_none() && md.model_exchange.is_none() {
            return Err(DescriptionError::NoInterface);
        }
        Ok(md)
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
            e(r#"<fmiModelDescription fmiVersion="3.0" modelName="M" instantiationToken="t"/>"#).contains("\"3.0\"")
        );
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
}
