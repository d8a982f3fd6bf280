//! `spherebot simulate`: the CSV it writes is the library's run to the last
//! bit, the plot is a PNG, and bad input gets a clear message and exit 1.

use spherebot_tests::{scratch, spherebot_bin as bin};
use std::path::PathBuf;
use std::process::{Command, Output};

use spherebot_plant::{Outputs, Scenario};

fn run(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("spherebot runs")
}

fn tmp(name: &str) -> PathBuf {
    scratch("spherebot-cli-test", name)
}

#[test]
fn simulate_writes_the_library_run_bit_for_bit_and_a_png() {
    let csv = tmp("fig3.csv");
    let png = tmp("fig3.png");
    let out =
        run(&["simulate", "--scenario", "paper-fig3", "--out", csv.to_str().unwrap(), "--plot", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut expected = vec!["t"];
    expected.extend(Outputs::names());
    assert_eq!(header, expected);

    let mut reference = Vec::new();
    Scenario::builtin("paper-fig3").unwrap().run(|t, o| reference.push((t, *o)), |_| {}).unwrap();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 1001);
    for (row, (t, o)) in rows.iter().zip(&reference) {
        assert_eq!(row[0], *t);
        assert_eq!(&row[1..], &o.to_array()[..], "row at t = {t}");
    }

    let png_bytes = std::fs::read(&png).unwrap();
    assert!(png_bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert!(png_bytes.len() > 10_000, "suspiciously small plot");
}

fn fails_with(args: &[&str], needles: &[&str]) {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: message lacks `{n}`: {err}");
    }
}

#[test]
fn bad_arguments_get_a_clear_message_and_exit_1() {
    fails_with(&["simulate", "--scenario", "no-such-scenario"], &["unknown scenario", "paper-fig3"]);
    fails_with(&["simulate", "--rtol=-1"], &["rtol", "> 0"]);
    fails_with(&["simulate", "--duration=0"], &["duration", "> 0"]);
    fails_with(&["simulate", "--max-step=nan"], &["max_step"]);
    fails_with(&["simulate", "--out", "/nonexistent-dir/x.csv"], &["/nonexistent-dir/x.csv"]);

    let bad = tmp("bad.toml");
    std::fs::write(&bad, "duration = 1\n[params]\nl = 0.5\n").unwrap();
    fails_with(&["simulate", "--scenario", bad.to_str().unwrap()], &["`l`", "0.5", "< R"]);
    std::fs::write(&bad, "duration = 1\n[params]\nlength = 0.5\n").unwrap();
    fails_with(&["simulate", "--scenario", bad.to_str().unwrap()], &["unknown field `length`"]);
    std::fs::write(&bad, "duration = [\n").unwrap();
    fails_with(&["simulate", "--scenario", bad.to_str().unwrap()], &["not valid"]);

    let out = run(&["simulate", "--integrator", "euler"]);
    assert_eq!(out.status.code(), Some(2), "clap syntax errors exit 2");
    assert!(String::from_utf8_lossy(&out.stderr).contains("dopri5 or rk4"));
}

/// A run that fails midway (too many internal steps for a tolerance this
/// tight) reports it, names the lean, and still writes the rows computed
/// before the failure. (It once failed at the lean singularity.)
#[test]
fn a_failed_run_keeps_its_rows_and_names_the_lean() {
    let sc = tmp("singular.toml");
    std::fs::write(
        &sc,
        "duration = 2\n[initial]\nlean0 = 1.5\nlean_rate0 = 3.0\n[solver]\nrtol = 1e-14\natol = 1e-14\nmax_steps = 5\n",
    )
    .unwrap();
    let csv = tmp("singular.csv");
    let out = run(&["simulate", "--scenario", sc.to_str().unwrap(), "--out", csv.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("lean"), "{err}");
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert!(rows >= 2, "the header and the t = 0 row at least: {rows}");
}
