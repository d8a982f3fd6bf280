//! `SphericalRobot-fmi3.fmu` as a file: its layout, size, stripped binary,
//! exported symbol set, and the committed FMI 3 model description
//! (`modelDescription/fmi3/modelDescription.xml`) against the generator.
//! Needs binutils' `nm`: without it the test fails, it does not skip.

#[path = "fmu3_support.rs"]
mod support;

use std::io::Read;
use std::process::Command;

use support::*;

const REGENERATE: &str = "run `cargo xtask model-description` to regenerate it, and commit the result";

/// Every entry of the FMI 3 archive: (name, uncompressed bytes).
fn entries() -> Vec<(String, Vec<u8>)> {
    fmu3_dir();
    let f = std::fs::File::open(fmu3_archive_path()).expect("open the FMU");
    let mut z = zip::ZipArchive::new(f).expect("the FMU is a zip");
    (0..z.len())
        .map(|i| {
            let mut e = z.by_index(i).expect("a zip entry");
            let mut b = Vec::new();
            e.read_to_end(&mut b).expect("read a zip entry");
            (e.name().expect("a UTF-8 entry name").to_string(), b)
        })
        .collect()
}

#[test]
fn committed_fmi3_model_description_is_up_to_date() {
    let path = workspace_root().join("modelDescription/fmi3/modelDescription.xml");
    let committed =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}; {REGENERATE}", path.display()));
    assert!(
        committed == spherebot_fmu::fmi3::model_description_xml(),
        "{} is out of date with the variable table: {REGENERATE}",
        path.display()
    );
}

#[test]
fn the_archive_has_the_fmi3_layout_and_stays_small() {
    let e = entries();
    let names: Vec<&str> = e.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["modelDescription.xml", "binaries/x86_64-linux/SphericalRobot.so", "documentation/index.html"]);
    let xml = String::from_utf8(e[0].1.clone()).unwrap();
    assert_eq!(xml, spherebot_fmu::fmi3::model_description_xml());
    assert!(xml.contains("fmiVersion=\"3.0\""));
    assert!(xml.contains(&format!("instantiationToken=\"{}\"", token())));
    let total: usize = e.iter().map(|(_, b)| b.len()).sum();
    assert!(total < 1_500_000, "the FMU unzips to {total} bytes; it must stay under 1.5 MB");
    // The same stripped library as the FMI 2 archive.
    let so = &e[1].1;
    assert_eq!(&so[..4], b"\x7fELF");
    let doc = String::from_utf8(e[2].1.clone()).unwrap();
    assert!(doc.contains(&token()) && !doc.contains("fmi2"), "the documentation speaks FMI 3");
    assert!(!doc.contains("FMI 2.0"), "no FMI 2.0 in the FMI 3 page");
    assert!(doc.contains("<title>SphericalRobot FMI 3.0 FMU</title>"), "the title names FMI 3.0");
    assert!(doc.contains("<h1>SphericalRobot: FMI 3.0 Co-Simulation and Model Exchange FMU"), "the heading too");
}

#[test]
fn nm_lists_the_75_fmi3_functions_and_the_fmi2_ones() {
    let out = Command::new("nm")
        .args(["-D", "--defined-only"])
        .arg(so3_path())
        .output()
        .expect("`nm` (binutils) is required to check the FMU's exported symbols; install binutils");
    assert!(out.status.success(), "nm failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let mut funcs: Vec<&str> = text
        .lines()
        .filter_map(|l| {
            let mut p = l.split_whitespace();
            let (_addr, kind, name) = (p.next()?, p.next()?, p.next()?);
            matches!(kind, "T" | "W" | "D" | "B" | "R" | "V" | "i").then_some(name)
        })
        .collect();
    funcs.sort();
    let fmi3: Vec<&str> = funcs.iter().copied().filter(|f| f.starts_with("fmi3")).collect();
    assert_eq!(fmi3.len(), 75, "{fmi3:?}");
    let mut want3 = spherebot_fmu::fmi3::EXPORTED_FUNCTIONS.to_vec();
    want3.sort();
    assert_eq!(fmi3, want3);
    let mut want = spherebot_fmu::exported_symbols();
    want.sort();
    assert_eq!(funcs, want, "exactly the FMI 2 and FMI 3 functions, nothing else");
}

#[test]
fn model_structure_uses_value_references_and_time_is_the_one_independent_variable() {
    let xml = spherebot_fmu::fmi3::model_description_xml();
    assert_eq!(xml.matches("causality=\"independent\"").count(), 1);
    assert!(xml.contains(&format!("name=\"time\" valueReference=\"{}\"", spherebot_plant::names::TIME_VR)));
    let vars = spherebot_fmu::vars::variables();
    for v in vars.iter().filter(|v| v.causality == spherebot_fmu::vars::Causality::Output) {
        assert!(xml.contains(&format!("<Output valueReference=\"{}\"", v.vr)), "{} not in ModelStructure", v.name);
        assert!(xml.contains(&format!("<InitialUnknown valueReference=\"{}\"", v.vr)), "{}", v.name);
    }
    assert!(!xml.contains(" index=\""), "FMI 3's ModelStructure has no indices");
    assert!(!xml.contains("<ScalarVariable"));
}
