//! The committed modelDescription/modelDescription.xml is what the variable
//! table generates, and the packaged FMU carries the same XML and GUID.

#[path = "fmu_support.rs"]
mod support;

use support::*;

const REGENERATE: &str = "run `cargo xtask model-description` to regenerate it, and commit the result";

#[test]
fn committed_model_description_is_up_to_date() {
    let path = workspace_root().join("modelDescription/modelDescription.xml");
    let committed =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}; {REGENERATE}", path.display()));
    let generated = spherebot_fmu::model_description_xml();
    assert!(
        committed == generated,
        "{} is out of date with the variable table in fmu/src/vars.rs: {REGENERATE}",
        path.display()
    );
}

#[test]
fn packaged_fmu_has_the_generated_xml_and_guid() {
    let xml = std::fs::read_to_string(fmu_dir().join("modelDescription.xml")).unwrap();
    assert_eq!(xml, spherebot_fmu::model_description_xml());
    assert!(xml.contains(&format!("guid=\"{}\"", spherebot_fmu::guid())));
    assert!(fmu_dir().join("documentation/index.html").exists());
    assert!(so_path().exists());
}

#[test]
fn initial_unknowns_and_outputs_follow_the_rules() {
    let vars = spherebot_fmu::vars::variables();
    let xml = spherebot_fmu::model_description_xml();
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == spherebot_fmu::vars::Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    let section = |tag: &str| -> Vec<usize> {
        let a = xml.find(&format!("<{tag}>")).unwrap();
        let b = xml.find(&format!("</{tag}>")).unwrap();
        xml[a..b].split("index=\"").skip(1).map(|s| s[..s.find('"').unwrap()].parse().unwrap()).collect()
    };
    let of = |t: fn(&spherebot_fmu::vars::Target) -> bool| -> Vec<usize> {
        vars.iter().enumerate().filter(|(_, v)| t(&v.target)).map(|(i, _)| i + 1).collect()
    };
    use spherebot_fmu::vars::Target;
    let states = of(|t| matches!(t, Target::State(_)));
    let derivatives = of(|t| matches!(t, Target::Derivative(_)));
    assert_eq!((states.len(), derivatives.len()), (13, 13));
    // Every output once in <Outputs>; every state derivative once in <Derivatives>, in state order;
    // InitialUnknowns = outputs, states and derivatives (all initial calculated), by index; no
    // calculated parameters.
    assert_eq!(section("Outputs"), outputs);
    assert_eq!(section("Derivatives"), derivatives);
    let mut initial: Vec<usize> = outputs.iter().chain(&states).chain(&derivatives).copied().collect();
    initial.sort_unstable();
    assert_eq!(section("InitialUnknowns"), initial);
    // Each derivative points at its state.
    for (d, s) in derivatives.iter().zip(&states) {
        let at = xml.find(&format!("<!-- index {d} -->")).unwrap();
        let tail = &xml[at..];
        let real = &tail[..tail.find("</ScalarVariable>").unwrap()];
        assert!(real.contains(&format!("derivative=\"{s}\"")), "{real}");
    }
    // Every unit used is declared.
    for v in &vars {
        if !v.is_integer() {
            assert!(xml.contains(&format!("<Unit name=\"{}\">", v.unit)), "unit {} undeclared", v.unit);
        }
    }
}
