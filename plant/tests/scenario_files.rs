//! Scenario files and the scenario runner: schema errors, input tables,
//! steps ending at switch times, rows at switch times.

use spherebot_plant::{InputSchedule, Inputs, Plant, Scenario, ScenarioError, SolverSettings};

const TABLE: &str = r#"
name = "t"
duration = 0.05
output_interval = 0.01
[initial]
lean0 = 0.3
[solver]
integrator = "rk4"
max_step = 0.001
[[inputs.table]]
t = 0.0
tau_drive = 1.0
[[inputs.table]]
t = 0.015
tau_drive = -2.0
tau_steer = 0.5
[[inputs.table]]
t = 0.03
tau_drive = 0.25
"#;

#[test]
fn the_shipped_example_file_parses() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/steer-table.toml")).unwrap();
    let sc = Scenario::from_toml(&text, "x").unwrap();
    assert_eq!(sc.name, "steer-table");
    assert!(matches!(sc.inputs, InputSchedule::Table(ref rows) if rows.len() == 3));
    assert_eq!(sc.params.damping_drive, 0.05);
    assert_eq!(sc.initial.lean0, 0.2);
}

#[test]
fn table_lookup_is_piecewise_constant_and_right_continuous() {
    let sc = Scenario::from_toml(TABLE, "x").unwrap();
    assert_eq!(sc.inputs.at(0.0), Inputs::new(1.0, 0.0));
    assert_eq!(sc.inputs.at(0.0149999), Inputs::new(1.0, 0.0));
    assert_eq!(sc.inputs.at(0.015), Inputs::new(-2.0, 0.5));
    assert_eq!(sc.inputs.at(0.03), Inputs::new(0.25, 0.0));
    assert_eq!(sc.inputs.at(1e9), Inputs::new(0.25, 0.0));
}

#[test]
fn event_times_merge_outputs_and_switches() {
    let sc = Scenario::from_toml(TABLE, "x").unwrap();
    let ev: Vec<(f64, bool)> = sc.event_times().collect();
    let times: Vec<f64> = ev.iter().map(|e| e.0).collect();
    assert_eq!(times.len(), 6, "{ev:?}"); // 0.01 0.015 0.02 0.03 0.04 0.05 (0.03 merged)
    assert_eq!(ev[1], (0.015, false));
    assert!(ev[3].1 && (ev[3].0 - 0.03).abs() < 1e-15);
}

/// The runner must end integration steps exactly at switch times: its
/// result equals a plant stepped by hand to each switch time, and differs
/// from one that steps over the switch.
#[test]
fn steps_end_exactly_at_switch_times() {
    let sc = Scenario::from_toml(TABLE, "x").unwrap();
    let mut rows = Vec::new();
    sc.run(|t, o| rows.push((t, *o)), |_| {}).unwrap();
    assert_eq!(rows.len(), 6);

    let mut p = Plant::new(sc.params, sc.initial, sc.solver).unwrap();
    p.step(0.01, Inputs::new(1.0, 0.0)).unwrap();
    p.step(0.015 - 0.01, Inputs::new(1.0, 0.0)).unwrap();
    p.step(0.02 - 0.015, Inputs::new(-2.0, 0.5)).unwrap();
    assert_eq!(rows[2].0, 0.02);
    assert_eq!(rows[2].1.to_array(), p.outputs().to_array());

    let mut q = Plant::new(sc.params, sc.initial, sc.solver).unwrap();
    q.step(0.01, Inputs::new(1.0, 0.0)).unwrap();
    q.step(0.01, Inputs::new(1.0, 0.0)).unwrap();
    assert!((q.outputs().spin_rate - rows[2].1.spin_rate).abs() > 1e-6, "the switch must matter");
}

/// A row at a switch time shows the state there and the input applied from
/// then on (and the contact force that goes with that input).
#[test]
fn a_row_at_a_switch_time_shows_the_new_input() {
    let sc = Scenario::from_toml(TABLE, "x").unwrap();
    let mut rows = Vec::new();
    sc.run(|t, o| rows.push((t, *o)), |_| {}).unwrap();
    let at = rows.iter().find(|r| (r.0 - 0.03).abs() < 1e-15).unwrap().1;
    assert_eq!((at.tau_drive, at.tau_steer), (0.25, 0.0));
    let mut p = sc.plant().unwrap();
    // The same step sizes the runner takes (differences of the event times).
    p.step(0.01, Inputs::new(1.0, 0.0)).unwrap();
    p.step(0.015 - 0.01, Inputs::new(1.0, 0.0)).unwrap();
    p.step(0.02 - 0.015, Inputs::new(-2.0, 0.5)).unwrap();
    p.step(0.03 - 0.02, Inputs::new(-2.0, 0.5)).unwrap();
    let before = p.outputs();
    assert_eq!(before.tau_drive, -2.0);
    p.set_inputs(Inputs::new(0.25, 0.0)).unwrap();
    let after = p.outputs();
    assert_eq!(at.x, after.x);
    assert_eq!(at.contact_fx, after.contact_fx);
    assert_ne!(before.contact_fx, after.contact_fx, "the contact force depends on the input in force");
}

#[test]
fn the_paper_scenarios_run() {
    for name in ["paper-fig3", "paper-fig4", "steer-from-rest"] {
        let sc = Scenario::builtin(name).unwrap();
        let mut n = 0;
        let mut last = 0.0;
        let s = sc
            .run(
                |t, o| {
                    n += 1;
                    last = t;
                    assert!(o.to_array().iter().all(|v| v.is_finite()));
                },
                |_| {},
            )
            .unwrap();
        assert_eq!(last, sc.duration);
        assert_eq!(n as u64, s.rows);
        assert_eq!(s.rows, (sc.duration / sc.output_interval).round() as u64 + 1);
        assert!(s.first_contact_warning.is_none(), "{name}: {:?}", s.first_contact_warning);
    }
}

fn err(text: &str) -> ScenarioError {
    Scenario::from_toml(text, "x").unwrap_err()
}

#[test]
fn bad_scenario_files_get_clear_errors() {
    let e = err("duration = 1\n[inputs]\ntau_drive = 1.0\n[[inputs.table]]\nt = 0.0\n");
    assert_eq!(e, ScenarioError::AmbiguousInputs);

    let e = err("duration = 1\n[[inputs.table]]\nt = 0.5\n").to_string();
    assert!(e.contains("inputs.table[0].t") && e.contains("must be 0"), "{e}");

    let e = err("duration = 1\n[[inputs.table]]\nt = 0.0\n[[inputs.table]]\nt = 0.0\n").to_string();
    assert!(e.contains("inputs.table[1].t") && e.contains("greater"), "{e}");

    let e = err("duration = -1\n").to_string();
    assert!(e.contains("duration") && e.contains("> 0"), "{e}");

    let e = err("duration = 1\noutput_interval = 0\n").to_string();
    assert!(e.contains("output_interval"), "{e}");

    let e = err("duration = 1\n[params]\nm_shell = -3\n").to_string();
    assert!(e.contains("m_shell") && e.contains("-3"), "{e}");

    let e = err("duration = 1\n[params]\nI_gimbal_x = 1.0\n").to_string();
    assert!(e.contains("I_gimbal_x") && e.contains("realisable"), "{e}");

    // Any lean0 is allowed, the axle vertical included (it was refused).
    let sc = Scenario::from_toml("duration = 1\n[initial]\nlean0 = 1.5707963267948966\n", "x").unwrap();
    assert_eq!(sc.initial.lean0, std::f64::consts::FRAC_PI_2);
    let e = err("duration = 1\n[initial]\nlean0 = nan\n").to_string();
    assert!(e.contains("lean0"), "{e}");

    let e = err("duration = 1\n[solver]\nintegrator = \"euler\"\n").to_string();
    assert!(e.contains("euler"), "{e}");

    let e = err("duration = 1\nbogus = 2\n").to_string();
    assert!(e.contains("bogus"), "{e}");

    let e = err("output_interval = 0.1\n").to_string();
    assert!(e.contains("duration"), "{e}");

    let e = err("duration = nan\n").to_string();
    assert!(e.contains("duration"), "{e}");
}

#[test]
fn default_settings_are_the_documented_ones() {
    let s = SolverSettings::default();
    assert_eq!(s.integrator, spherebot_plant::Integrator::Dopri5);
    assert_eq!((s.rtol, s.atol), (1e-10, 1e-10));
    assert_eq!(s.step_limit(), SolverSettings::DOPRI5_DEFAULT_MAX_STEP);
    assert_eq!(SolverSettings::rk4(0.002).step_limit(), 0.002);
}

/// The defaults are accurate: `paper-fig3` with the default solver settings
/// stays within 1e-6 (m and rad) of a run at a far tighter tolerance, in x, y
/// and the five angles, over the whole 10 s.
#[test]
fn default_settings_reproduce_a_far_tighter_run_of_fig3_to_1e_6() {
    let base = Scenario::builtin("paper-fig3").unwrap();
    let pose = |o: &spherebot_plant::Outputs| [o.x, o.y, o.heading, o.lean, o.spin, o.swing, o.tilt];
    let mut default_rows = Vec::new();
    base.run(|_, o| default_rows.push(pose(o)), |_| {}).unwrap();
    let mut tight = base.clone();
    tight.solver = SolverSettings { rtol: 1e-13, atol: 1e-13, max_step: 1e-3, ..SolverSettings::default() };
    let mut tight_rows = Vec::new();
    tight.run(|_, o| tight_rows.push(pose(o)), |_| {}).unwrap();
    // The tight run itself is converged: RK4 at 0.25 ms (an independent integrator) agrees with it.
    let mut rk = base.clone();
    rk.solver = SolverSettings::rk4(2.5e-4);
    let mut rk_rows = Vec::new();
    rk.run(|_, o| rk_rows.push(pose(o)), |_| {}).unwrap();
    let max_diff = |a: &[[f64; 7]], b: &[[f64; 7]]| {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).flat_map(|(p, q)| p.iter().zip(q).map(|(u, v)| (u - v).abs())).fold(0.0, f64::max)
    };
    let reference_check = max_diff(&tight_rows, &rk_rows);
    assert!(reference_check < 1e-9, "reference not converged: {reference_check:e}");
    let err = max_diff(&default_rows, &tight_rows);
    println!("paper-fig3 defaults vs tight: {err:e} (tight vs rk4 0.25 ms: {reference_check:e})");
    assert!(err < 1e-6, "default settings off by {err:e}");
}

/// The event times are produced as the run goes: a run of 10^9 rows starts
/// at once (an eager list would need 16 GB before the first step).
#[test]
fn event_times_are_lazy() {
    let mut sc = Scenario::builtin("paper-fig3").unwrap();
    sc.duration = 1e7;
    let t0 = std::time::Instant::now();
    let first: Vec<(f64, bool)> = sc.event_times().take(3).collect();
    assert_eq!(first, vec![(0.01, true), (0.02, true), (0.03, true)]);
    assert!(t0.elapsed().as_secs_f64() < 1.0, "{:?}", t0.elapsed());
}
