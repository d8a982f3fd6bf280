//! The safe API of the project's FMI master (`spherebot-master`) against the
//! packaged FMU: opening the archive and a directory, access by name, typed
//! errors that carry the status and the FMU's messages, states, and cleanup.

#[path = "fmu_support.rs"]
mod support;

use spherebot_master::fmi2::StatusKind;
use spherebot_master::{BaseType, Causality, Error, Fmu, Status};
use spherebot_plant::{Inputs, Outputs, Scenario};
use support::{bits, fmu_archive, fmu_dir};

fn init(m: &spherebot_master::fmi2::Instance) {
    m.setup_experiment(None, 0.0, None).unwrap();
    m.set_real_by_name(&["lean0"], &[std::f64::consts::FRAC_PI_4]).unwrap();
    m.enter_initialization_mode().unwrap();
    m.exit_initialization_mode().unwrap();
}

#[test]
fn opens_the_archive_and_the_directory_alike() {
    let a = Fmu::open(fmu_archive()).unwrap();
    let d = Fmu::open(fmu_dir()).unwrap();
    assert_eq!(a.description(), d.description());
    let md = a.description();
    assert_eq!(md.guid, spherebot_fmu::guid());
    assert_eq!(md.co_simulation.as_ref().unwrap().model_identifier, "SphericalRobot");
    // Model Exchange beside Co-Simulation, in the same binary, with exact derivatives.
    let me = md.model_exchange.as_ref().expect("ModelExchange");
    assert_eq!(me.model_identifier, "SphericalRobot");
    assert!(me.provides_directional_derivative);
    // Every variable of the FMU's own table, with its value reference and type.
    let table = spherebot_fmu::vars::variables();
    assert_eq!(md.variables.len(), table.len());
    for v in table {
        assert_eq!(md.variable(v.name).map(|m| m.vr), Some(v.vr), "{}", v.name);
    }
    assert_eq!(md.variable("integrator").unwrap().base_type, BaseType::Integer);
    assert_eq!(md.variable("tau_drive").unwrap().causality, Causality::Input);
    // The archive is unpacked into a temporary directory that goes with the FMU and its instances.
    let tmp = a.dir().to_path_buf();
    assert_ne!(tmp, d.dir());
    let m = a.instantiate_co_simulation("from-archive").unwrap();
    drop(a);
    assert!(tmp.exists(), "an instance keeps the unpacked FMU");
    init(&m);
    drop(m);
    assert!(!tmp.exists(), "removed with the last user");
}

#[test]
fn by_name_matches_the_library_bit_for_bit() {
    let fmu = Fmu::open(fmu_dir()).unwrap();
    let m = fmu.instantiate_co_simulation("by-name").unwrap();
    init(&m);
    let mut p = Scenario::builtin("paper-fig3").unwrap().plant().unwrap();
    let names: Vec<&str> = Outputs::names().collect();
    let mut t = 0.0;
    for _ in 0..20 {
        m.set_real_by_name(&["tau_drive"], &[1.0]).unwrap();
        p.step(0.01, Inputs::new(1.0, 0.0)).unwrap();
        assert!(m.do_step(t, 0.01, true).unwrap().is_success());
        t += 0.01;
        let v = m.get_real_by_name(&names).unwrap();
        assert_eq!(bits(&Outputs::from_array(&v.try_into().unwrap())), bits(&p.outputs()));
    }
    assert_eq!(m.real_status(StatusKind::LastSuccessfulTime).unwrap(), t);
    assert!(!m.boolean_status(StatusKind::Terminated).unwrap());
    assert_eq!(m.get_integer_by_name(&["integrator"]).unwrap(), [0]);
    assert_eq!(m.get_boolean(&[], &mut []).unwrap(), Status::Ok);
    m.terminate().unwrap();
}

#[test]
fn errors_carry_the_status_and_the_messages_of_the_call() {
    let fmu = Fmu::open(fmu_dir()).unwrap();
    let m = fmu.instantiate_co_simulation("typed-errors").unwrap();
    // An illegal call sequence: fmi2Error with the FMU's message, in the error's text too.
    let e = m.do_step(0.0, 0.01, true).unwrap_err();
    assert_eq!(e.status(), Some(Status::Error));
    assert!(matches!(e, Error::Call { function: "fmi2DoStep", .. }));
    assert!(e.messages().iter().any(|m| m.text.contains("illegal call sequence")), "{e}");
    assert!(e.to_string().contains("illegal call sequence"), "{e}");
    // Only the messages of that call: the next error has its own.
    let e2 = m.exit_initialization_mode().unwrap_err();
    assert_eq!(e2.messages().len(), 1, "{e2}");
    // Checked by the master before any call: names, types, lengths, NUL bytes.
    assert!(matches!(m.set_real_by_name(&["nope"], &[1.0]), Err(Error::UnknownVariable(n)) if n == "nope"));
    assert!(matches!(m.get_real_by_name(&["integrator"]), Err(Error::WrongType { .. })));
    assert!(matches!(m.set_real(&[0, 1], &[1.0]), Err(Error::LengthMismatch { references: 2, values: 1, .. })));
    assert!(matches!(m.set_string(&[0], &["a\0b"]), Err(Error::Nul { .. })));
    // A bad value reference and NaN reach the FMU and come back as fmi2Error with a message.
    init(&m);
    let e = m.get_real(&[9999], &mut [0.0]).unwrap_err();
    assert!(e.to_string().contains("9999"), "{e}");
    let e = m.set_real_by_name(&["tau_drive"], &[f64::NAN]).unwrap_err();
    assert_eq!(e.status(), Some(Status::Error));
    assert!(e.messages().iter().any(|m| m.text.contains("not finite")), "{e}");
    // A failed fmi2Instantiate is an error with the FMU's reason.
    let mut cfg = fmu.co_simulation_config("bad-guid");
    cfg.guid = "{nope}".into();
    let e = fmu.instantiate(&cfg).unwrap_err();
    assert!(e.to_string().contains("GUID mismatch"), "{e}");
    // The cause chain of an unreadable FMU reaches the OS error.
    let e = Fmu::open("/nonexistent/x.fmu").unwrap_err();
    assert!(std::error::Error::source(&e).is_some());
}

#[test]
fn states_round_trip_and_stay_with_their_instance() {
    let fmu = Fmu::open(fmu_dir()).unwrap();
    let m = fmu.instantiate_co_simulation("state-a").unwrap();
    init(&m);
    m.set_real_by_name(&["tau_drive"], &[1.0]).unwrap();
    m.do_step(0.0, 0.05, true).unwrap();
    let s = m.get_state().unwrap();
    let bytes = m.serialize_state(&s).unwrap();
    assert!(!bytes.is_empty());
    m.do_step(0.05, 0.05, false).unwrap();
    let x1 = m.get_real_by_name(&["x"]).unwrap();
    m.set_state(&s).unwrap();
    m.do_step(0.05, 0.05, false).unwrap();
    assert_eq!(m.get_real_by_name(&["x"]).unwrap(), x1);
    // In another instance, from the bytes.
    let n = fmu.instantiate_co_simulation("state-b").unwrap();
    let s2 = n.deserialize_state(&bytes).unwrap();
    n.set_state(&s2).unwrap();
    n.do_step(0.05, 0.05, false).unwrap();
    assert_eq!(n.get_real_by_name(&["x"]).unwrap(), x1);
    // A state goes only to its own instance.
    assert!(matches!(n.set_state(&s), Err(Error::ForeignState)));
    assert!(matches!(m.serialize_state(&s2), Err(Error::ForeignState)));
    // Corrupt bytes are refused with the FMU's message.
    let e = n.deserialize_state(&bytes[..bytes.len() / 2]).unwrap_err();
    assert_eq!(e.status(), Some(Status::Error));
    assert!(!e.messages().is_empty());
    m.free_state(s).unwrap();
    n.free_state(s2).unwrap();
}
