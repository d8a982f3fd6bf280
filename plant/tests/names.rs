//! The one declaration of the public names: its tables are consistent, and
//! each output's declared dependencies are exactly what the equations use.

use spherebot_plant::names::{input, output, param, solver, Causality, Limit};
use spherebot_plant::{InitialConditions, Inputs, Model, Outputs, Params, SolverSettings, State, N_STATES};

#[test]
fn value_references_are_unique_across_every_group() {
    let mut vrs: Vec<(u32, &str)> = Vec::new();
    vrs.extend(Inputs::FIELDS.iter().filter_map(|f| f.vr.map(|v| (v, f.name))));
    vrs.extend(Outputs::FIELDS.iter().filter_map(|f| f.vr.map(|v| (v, f.name))));
    vrs.extend(Params::FIELDS.iter().filter_map(|f| f.vr.map(|v| (v, f.name))));
    vrs.extend(InitialConditions::FIELDS.iter().filter_map(|f| f.vr.map(|v| (v, f.name))));
    vrs.extend(SolverSettings::FIELDS.iter().filter_map(|f| f.vr.map(|v| (v, f.name))));
    let mut sorted = vrs.clone();
    sorted.sort();
    for w in sorted.windows(2) {
        assert_ne!(w[0].0, w[1].0, "{} and {} share value reference {}", w[0].1, w[1].1, w[0].0);
    }
    // Today's FMU value references, fixed forever (modelDescription.xml).
    assert_eq!(Inputs::FIELDS[input::tau_steer].vr, Some(1));
    assert_eq!(Outputs::FIELDS[output::contact_fz].vr, Some(124));
    assert_eq!(Params::FIELDS[param::friction_coefficient].vr, Some(215));
    assert_eq!(SolverSettings::FIELDS[solver::integrator].vr, Some(403));
}

#[test]
fn index_constants_follow_the_tables() {
    assert_eq!(Outputs::FIELDS[output::lean].name, "lean");
    assert_eq!(Outputs::FIELDS[output::tau_steer].name, "tau_steer");
    assert_eq!(Params::FIELDS[param::g].name, "g");
    assert_eq!(SolverSettings::FIELDS[solver::max_steps].name, "max_steps");
    for (k, f) in Outputs::FIELDS.iter().enumerate() {
        let mut a = [0.0; spherebot_plant::N_OUTPUTS];
        a[k] = 1.0 + k as f64;
        let o = Outputs::from_array(&a);
        assert_eq!(o.to_array(), a);
        assert_eq!(o.get(f.name), Some(1.0 + k as f64));
        assert_eq!((f.get)(&o), 1.0 + k as f64);
        assert_eq!(f.causality, Causality::Output);
    }
    assert_eq!(Inputs::NAMES, ["tau_drive", "tau_steer"]);
}

#[test]
fn defaults_and_bounds_are_declared() {
    let p = Params::default();
    assert_eq!(p.R, 0.3);
    assert_eq!(p.m_shell, 0.3 / (0.4 * 0.3 * 0.3));
    assert_eq!(p.m_shell + p.m_gimbal + p.m_pendulum, 25.0);
    for f in Params::FIELDS {
        assert_eq!(f.default, Some((f.get)(&p)), "{}", f.name);
        assert!(f.bounds.contains((f.get)(&p)), "default of {} out of its bounds", f.name);
        assert!(!matches!(f.bounds.min, Limit::None), "{} has no lower bound", f.name);
    }
    p.validate().expect("defaults are valid");
    assert_eq!(InitialConditions::default(), InitialConditions::from_array(&[0.0; spherebot_plant::N_INITIAL]));
    let s = SolverSettings::default();
    assert_eq!((s.rtol, s.atol, s.max_step, s.min_step, s.max_steps), (1e-10, 1e-10, 0.0, 1e-12, 500_000));
    assert!(SolverSettings::FIELDS.iter().all(|f| match f.default_value() {
        spherebot_plant::names::Value::Real(v) => f.bounds.contains(v),
        spherebot_plant::names::Value::Integer(v) => f.bounds.contains(v as f64),
    }));
    let err = Params { damping_drive: -1.0, ..p }.validate().unwrap_err().to_string();
    assert!(err.contains("damping_drive") && err.contains("must be finite and >= 0"), "{err}");
}

fn outputs(model: &Model, y: &[f64; N_STATES], u: Inputs) -> [f64; spherebot_plant::N_OUTPUTS] {
    model.outputs(y, u).expect("regular state").to_array()
}

/// Perturb each state and each input in turn at a generic state: an output
/// changes exactly when the declaration says it depends on what was perturbed.
/// (Guards the dependency lists that Model Exchange will publish.)
#[test]
fn declared_dependencies_are_exact() {
    let model = Model::new(Params { damping_drive: 0.05, damping_steer: 0.03, ..Params::default() });
    let y0 = State {
        x: 0.3,
        y: -0.2,
        lean: 0.31,
        spin: 0.7,
        heading: 0.45,
        swing: -0.6,
        tilt: 0.27,
        lean_rate: 0.4,
        spin_rate: -1.1,
        heading_rate: 0.35,
        swing_rate: 0.8,
        tilt_rate: -0.5,
    }
    .to_array();
    let u0 = Inputs::new(0.7, -0.4);
    let base = outputs(&model, &y0, u0);
    let changed = |a: &[f64], b: &[f64], k: usize| (a[k] - b[k]).abs() > 1e-12 * (1.0 + a[k].abs());
    for i in 0..N_STATES {
        let mut y = y0;
        y[i] += 1e-3;
        let o = outputs(&model, &y, u0);
        for (k, f) in Outputs::FIELDS.iter().enumerate() {
            assert_eq!(
                changed(&base, &o, k),
                f.depends.states.contains(&i),
                "output {} and state index {i}: declared dependencies {:?}",
                f.name,
                f.depends.states
            );
        }
    }
    for (j, inp) in Inputs::FIELDS.iter().enumerate() {
        let mut u = u0;
        (inp.set)(&mut u, (inp.get)(&u0) + 1e-2);
        let o = outputs(&model, &y0, u);
        for (k, f) in Outputs::FIELDS.iter().enumerate() {
            assert_eq!(
                changed(&base, &o, k),
                f.depends.inputs.contains(&j),
                "output {} and input {}: declared {:?}",
                f.name,
                inp.name,
                f.depends.inputs
            );
        }
    }
}

/// Each solver setting's `set` writes what its `get` reads, and refuses a
/// value of the other kind (nothing written).
#[test]
fn solver_settings_set_by_name_what_get_reads() {
    use spherebot_plant::names::Value;
    let other = SolverSettings {
        integrator: spherebot_plant::Integrator::Rk4,
        rtol: 1e-6,
        atol: 1e-7,
        max_step: 2e-3,
        min_step: 1e-9,
        max_steps: 1234,
    };
    let mut s = SolverSettings::default();
    for f in SolverSettings::FIELDS {
        let want = (f.get)(&other);
        assert_ne!((f.get)(&s), want, "{}: the test needs a value other than the default", f.name);
        let wrong = match want {
            Value::Real(_) => Value::Integer(1),
            Value::Integer(_) => Value::Real(1.0),
        };
        assert!(!(f.set)(&mut s, wrong), "{}", f.name);
        assert_eq!(s, SolverSettings::default(), "{}: a refused value writes nothing", f.name);
        assert!((f.set)(&mut s, want), "{}", f.name);
        assert_eq!((f.get)(&s), want, "{}", f.name);
        s = SolverSettings::default();
    }
    let mut s = SolverSettings::default();
    let f = SolverSettings::field("max_steps").unwrap();
    assert!(!(f.set)(&mut s, Value::Integer(-1)), "a negative count");
    let f = SolverSettings::field("integrator").unwrap();
    assert!(!(f.set)(&mut s, Value::Integer(7)), "an unknown integrator code");
}
