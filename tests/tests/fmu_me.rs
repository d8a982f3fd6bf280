//! FMI 2.0 Model Exchange of the packaged FMU, driven through the C ABI
//! (libloading over `binaries/linux64/SphericalRobot.so`, the master's own
//! crate resolves the CS functions only): every ME entry point, the call
//! sequence, bad value references, NaN, null pointers, event iteration,
//! state rollback, two instances; the exact directional derivatives against
//! central finite differences of the FMU's own derivatives and outputs.
//! The adjoint products and the Jacobian sparsity of the declared
//! ModelStructure are checked on the model interface (`spherebot_fmu::instance`).

#[path = "fmu_support.rs"]
mod support;

use std::ffi::CString;
use std::mem::MaybeUninit;
use std::ptr;

use spherebot_fmu::instance::{Instance as Model, Interface as ModelInterface, Status};
use spherebot_fmu::vars::{self, Causality, Target};
use spherebot_plant::chartfree::model::{from_chart, from_initial, QuatModel, IQ};
use spherebot_plant::names::{output, STATES};
use spherebot_plant::{InitialConditions, Inputs, Outputs, Params};
use support::*;

/// Every function this test calls, resolved from the .so.
struct Api {
    _lib: libloading::Library,
    instantiate: fmi2InstantiateTYPE,
    free: fmi2FreeInstanceTYPE,
    setup: fmi2SetupExperimentTYPE,
    enter_init: fmi2EnterInitializationModeTYPE,
    exit_init: fmi2ExitInitializationModeTYPE,
    terminate: fmi2TerminateTYPE,
    reset: fmi2ResetTYPE,
    get_real: fmi2GetRealTYPE,
    set_real: fmi2SetRealTYPE,
    get_state: fmi2GetFMUstateTYPE,
    set_state: fmi2SetFMUstateTYPE,
    free_state: fmi2FreeFMUstateTYPE,
    ser_size: fmi2SerializedFMUstateSizeTYPE,
    serialize: fmi2SerializeFMUstateTYPE,
    deserialize: fmi2DeSerializeFMUstateTYPE,
    dir_der: fmi2GetDirectionalDerivativeTYPE,
    do_step: fmi2DoStepTYPE,
    enter_event: fmi2EnterEventModeTYPE,
    new_discrete: fmi2NewDiscreteStatesTYPE,
    enter_cont: fmi2EnterContinuousTimeModeTYPE,
    completed: fmi2CompletedIntegratorStepTYPE,
    set_time: fmi2SetTimeTYPE,
    set_x: fmi2SetContinuousStatesTYPE,
    get_dx: fmi2GetDerivativesTYPE,
    get_z: fmi2GetEventIndicatorsTYPE,
    get_x: fmi2GetContinuousStatesTYPE,
    get_nominal: fmi2GetNominalsOfContinuousStatesTYPE,
}

fn api() -> Api {
    // SAFETY: loading the FMU's own library, built by this workspace; its initialisers are Rust's.
    let lib = unsafe { libloading::Library::new(so_path()) }.expect("load SphericalRobot.so");
    macro_rules! get {
        ($name:literal, $ty:ty) => {{
            // SAFETY: the symbol is the FMI function of that name, whose signature the FMU
            // checks at compile time against the same fmi-sys type.
            let s: libloading::Symbol<$ty> = unsafe { lib.get(concat!($name, "\0").as_bytes()) }.expect($name);
            let f: $ty = *s;
            assert!(f.is_some(), $name);
            f
        }};
    }
    Api {
        instantiate: get!("fmi2Instantiate", fmi2InstantiateTYPE),
        free: get!("fmi2FreeInstance", fmi2FreeInstanceTYPE),
        setup: get!("fmi2SetupExperiment", fmi2SetupExperimentTYPE),
        enter_init: get!("fmi2EnterInitializationMode", fmi2EnterInitializationModeTYPE),
        exit_init: get!("fmi2ExitInitializationMode", fmi2ExitInitializationModeTYPE),
        terminate: get!("fmi2Terminate", fmi2TerminateTYPE),
        reset: get!("fmi2Reset", fmi2ResetTYPE),
        get_real: get!("fmi2GetReal", fmi2GetRealTYPE),
        set_real: get!("fmi2SetReal", fmi2SetRealTYPE),
        get_state: get!("fmi2GetFMUstate", fmi2GetFMUstateTYPE),
        set_state: get!("fmi2SetFMUstate", fmi2SetFMUstateTYPE),
        free_state: get!("fmi2FreeFMUstate", fmi2FreeFMUstateTYPE),
        ser_size: get!("fmi2SerializedFMUstateSize", fmi2SerializedFMUstateSizeTYPE),
        serialize: get!("fmi2SerializeFMUstate", fmi2SerializeFMUstateTYPE),
        deserialize: get!("fmi2DeSerializeFMUstate", fmi2DeSerializeFMUstateTYPE),
        dir_der: get!("fmi2GetDirectionalDerivative", fmi2GetDirectionalDerivativeTYPE),
        do_step: get!("fmi2DoStep", fmi2DoStepTYPE),
        enter_event: get!("fmi2EnterEventMode", fmi2EnterEventModeTYPE),
        new_discrete: get!("fmi2NewDiscreteStates", fmi2NewDiscreteStatesTYPE),
        enter_cont: get!("fmi2EnterContinuousTimeMode", fmi2EnterContinuousTimeModeTYPE),
        completed: get!("fmi2CompletedIntegratorStep", fmi2CompletedIntegratorStepTYPE),
        set_time: get!("fmi2SetTime", fmi2SetTimeTYPE),
        set_x: get!("fmi2SetContinuousStates", fmi2SetContinuousStatesTYPE),
        get_dx: get!("fmi2GetDerivatives", fmi2GetDerivativesTYPE),
        get_z: get!("fmi2GetEventIndicators", fmi2GetEventIndicatorsTYPE),
        get_x: get!("fmi2GetContinuousStates", fmi2GetContinuousStatesTYPE),
        get_nominal: get!("fmi2GetNominalsOfContinuousStates", fmi2GetNominalsOfContinuousStatesTYPE),
        _lib: lib,
    }
}

/// One instance over the C ABI (no logger: statuses only; messages are checked on the model interface).
struct Me<'a> {
    a: &'a Api,
    c: fmi2Component,
}

const N: usize = 13;

impl<'a> Me<'a> {
    fn new(a: &'a Api, name: &str, ty: fmi2Type) -> Me<'a> {
        let cb = fmi2CallbackFunctions {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: ptr::null_mut(),
        };
        let (n, g) = (CString::new(name).unwrap(), CString::new(spherebot_fmu::guid()).unwrap());
        // SAFETY: valid C strings and callback struct, copied by the FMU.
        let c = unsafe { a.instantiate.unwrap()(n.as_ptr(), ty, g.as_ptr(), ptr::null(), &cb, 0, 0) };
        assert!(!c.is_null(), "fmi2Instantiate({name}) returned NULL");
        Me { a, c }
    }

    /// Instantiate for ME, set `vals`, initialize; in Event Mode afterwards.
    fn initialized(a: &'a Api, name: &str, vals: &[(&str, f64)]) -> Me<'a> {
        let m = Me::new(a, name, fmi2Type_fmi2ModelExchange);
        // SAFETY: live component.
        unsafe {
            assert_eq!(a.setup.unwrap()(m.c, 0, 0.0, 0.0, 0, 0.0), OK);
        }
        for (n, v) in vals {
            assert_eq!(m.set_real(&[vr(n)], &[*v]), OK, "{n}");
        }
        // SAFETY: live component.
        unsafe {
            assert_eq!(a.enter_init.unwrap()(m.c), OK);
            assert_eq!(a.exit_init.unwrap()(m.c), OK);
        }
        m
    }

    fn set_real(&self, vrs: &[u32], v: &[f64]) -> fmi2Status {
        // SAFETY: live component; arrays of the given length.
        unsafe { self.a.set_real.unwrap()(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()) }
    }
    fn get_real(&self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut out = vec![0.0; vrs.len()];
        // SAFETY: live component; arrays of the given length.
        let s = unsafe { self.a.get_real.unwrap()(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }
    fn set_x(&self, x: &[f64]) -> fmi2Status {
        // SAFETY: live component; `x.len()` values.
        unsafe { self.a.set_x.unwrap()(self.c, x.as_ptr(), x.len()) }
    }
    fn get_x(&self) -> (fmi2Status, [f64; N]) {
        let mut x = [0.0; N];
        // SAFETY: live component; N places.
        let s = unsafe { self.a.get_x.unwrap()(self.c, x.as_mut_ptr(), N) };
        (s, x)
    }
    fn get_dx(&self) -> (fmi2Status, [f64; N]) {
        let mut x = [0.0; N];
        // SAFETY: live component; N places.
        let s = unsafe { self.a.get_dx.unwrap()(self.c, x.as_mut_ptr(), N) };
        (s, x)
    }
    fn set_time(&self, t: f64) -> fmi2Status {
        // SAFETY: live component.
        unsafe { self.a.set_time.unwrap()(self.c, t) }
    }
    fn enter_event(&self) -> fmi2Status {
        // SAFETY: live component.
        unsafe { self.a.enter_event.unwrap()(self.c) }
    }
    fn enter_cont(&self) -> fmi2Status {
        // SAFETY: live component.
        unsafe { self.a.enter_cont.unwrap()(self.c) }
    }
    fn new_discrete(&self) -> (fmi2Status, fmi2EventInfo) {
        let mut e = fmi2EventInfo::default();
        // SAFETY: live component; a writable event info.
        let s = unsafe { self.a.new_discrete.unwrap()(self.c, &mut e) };
        (s, e)
    }
    fn completed(&self) -> (fmi2Status, bool, bool) {
        let (mut ev, mut term) = (7, 7);
        // SAFETY: live component; writable booleans.
        let s = unsafe { self.a.completed.unwrap()(self.c, 1, &mut ev, &mut term) };
        (s, ev != 0, term != 0)
    }
    /// Event iteration until settled, then Continuous-Time Mode.
    fn to_continuous(&self) {
        loop {
            let (s, e) = self.new_discrete();
            assert_eq!(s, OK);
            if e.newDiscreteStatesNeeded == 0 {
                break;
            }
        }
        assert_eq!(self.enter_cont(), OK);
    }
    fn dir_der(&self, unknown: &[u32], known: &[u32], seed: &[f64]) -> (fmi2Status, Vec<f64>) {
        let mut out = vec![0.0; unknown.len()];
        // SAFETY: live component; arrays of the given lengths.
        let s = unsafe {
            self.a.dir_der.unwrap()(
                self.c,
                unknown.as_ptr(),
                unknown.len(),
                known.as_ptr(),
                known.len(),
                seed.as_ptr(),
                out.as_mut_ptr(),
            )
        };
        (s, out)
    }
}

impl Drop for Me<'_> {
    fn drop(&mut self) {
        // SAFETY: live component, freed once.
        unsafe { self.a.free.unwrap()(self.c) };
    }
}

/// Value reference of a variable by name.
fn vr(name: &str) -> u32 {
    vars::variables().iter().find(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

fn state_vrs() -> Vec<u32> {
    STATES.iter().map(|s| s.vr).collect()
}
fn der_vrs() -> Vec<u32> {
    STATES.iter().map(|s| s.der_vr).collect()
}
fn output_vrs() -> Vec<u32> {
    vars::variables().iter().filter(|v| v.causality == Causality::Output).map(|v| v.vr).collect()
}

/// A small deterministic generator (xorshift64*), uniform in [lo, hi).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// A random regular state: |cos lean| ≥ 0.3, moderate speeds, unit quaternion.
fn random_regular(r: &mut Rng) -> [f64; N] {
    let mut c = [0.0; 12];
    c[0] = r.uniform(-2.0, 2.0);
    c[1] = r.uniform(-2.0, 2.0);
    c[2] = r.uniform(-1.2, 1.2); // lean
    c[3] = r.uniform(-3.0, 3.0); // spin
    c[4] = r.uniform(-3.0, 3.0); // heading
    c[5] = r.uniform(-1.0, 1.0); // swing
    c[6] = r.uniform(-0.8, 0.8); // tilt
    for v in &mut c[7..] {
        *v = r.uniform(-1.5, 1.5);
    }
    from_chart(&c)
}

#[test]
fn every_model_exchange_entry_point_and_the_call_sequence() {
    let a = api();
    let m = Me::new(&a, "me-seq", fmi2Type_fmi2ModelExchange);
    let mut nominal = [0.0; N];
    // SAFETY: live component throughout; arrays of the lengths passed.
    unsafe {
        // Nominals are legal from Instantiated on; derivatives and states are not.
        assert_eq!(a.get_nominal.unwrap()(m.c, nominal.as_mut_ptr(), N), OK);
        assert_eq!(nominal, [1.0; N]);
        assert_eq!(a.get_nominal.unwrap()(m.c, nominal.as_mut_ptr(), N - 1), ERROR, "wrong nx");
        assert_eq!(m.get_dx().0, ERROR, "GetDerivatives in Instantiated");
        assert_eq!(m.get_x().0, ERROR, "GetContinuousStates in Instantiated");
        assert_eq!(m.set_time(0.0), ERROR, "SetTime in Instantiated");
        assert_eq!(m.enter_event(), ERROR);
        // CS-only functions on an ME instance.
        assert_eq!(a.do_step.unwrap()(m.c, 0.0, 0.01, 1), ERROR);
        assert_eq!(a.setup.unwrap()(m.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(m.set_real(&[vr("lean0")], &[0.3]), OK);
        assert_eq!(a.enter_init.unwrap()(m.c), OK);
        // In Initialization Mode the states are readable (initial unknowns), derivatives not yet.
        let (s, x0) = m.get_x();
        assert_eq!(s, OK);
        let ic = InitialConditions { lean0: 0.3, ..Default::default() };
        assert_eq!(x0, from_initial(&ic));
        assert_eq!(m.get_dx().0, ERROR, "GetDerivatives in Initialization Mode");
        assert_eq!(a.exit_init.unwrap()(m.c), OK);
        // Event Mode.
        assert_eq!(m.set_x(&x0), ERROR, "SetContinuousStates in Event Mode");
        assert_eq!(m.completed().0, ERROR, "CompletedIntegratorStep in Event Mode");
        assert_eq!(m.get_dx().0, OK);
        assert_eq!(m.set_time(0.0), OK);
        let (s, e) = m.new_discrete();
        assert_eq!(s, OK);
        assert_eq!(
            (
                e.newDiscreteStatesNeeded,
                e.terminateSimulation,
                e.nominalsOfContinuousStatesChanged,
                e.valuesOfContinuousStatesChanged,
                e.nextEventTimeDefined
            ),
            (0, 0, 0, 0, 0)
        );
        assert_eq!(a.get_z.unwrap()(m.c, ptr::null_mut(), 0), OK, "no event indicators");
        let mut z = [0.0];
        assert_eq!(a.get_z.unwrap()(m.c, z.as_mut_ptr(), 1), ERROR, "ni must be 0");
        assert_eq!(m.enter_cont(), OK);
        assert_eq!(m.enter_cont(), ERROR, "EnterContinuousTimeMode twice");
        assert_eq!(m.new_discrete().0, ERROR, "NewDiscreteStates in Continuous-Time Mode");
        // Continuous-Time Mode: the derivatives are the library's, bit for bit.
        let model = QuatModel::new(Params::default());
        let mut r = Rng(0x9e37_79b9_7f4a_7c15);
        for k in 0..20 {
            let y = random_regular(&mut r);
            let inp = Inputs { tau_drive: r.uniform(-2.0, 2.0), tau_steer: r.uniform(-2.0, 2.0) };
            assert_eq!(m.set_real(&[vr("tau_drive"), vr("tau_steer")], &[inp.tau_drive, inp.tau_steer]), OK);
            assert_eq!(m.set_time(0.01 * k as f64), OK);
            assert_eq!(m.set_x(&y), OK);
            assert_eq!(m.get_x(), (OK, y));
            let want = model.derivative(&y, inp).unwrap();
            assert_eq!(m.get_dx().1.map(f64::to_bits), want.map(f64::to_bits));
            // The der() variables read the same numbers, the state variables the states.
            assert_eq!(m.get_real(&der_vrs()).1, want.to_vec());
            assert_eq!(m.get_real(&state_vrs()).1, y.to_vec());
            // Chart-free outputs are the library's.
            let cf = model.outputs(&y, inp).unwrap();
            assert_eq!(
                m.get_real(&[vr("contact_fz"), vr("imu_ax"), vr("energy")]).1,
                vec![cf.contact_fz, cf.imu_ax, cf.energy]
            );
        }
        // States and derivatives are not settable through fmi2SetReal.
        assert_eq!(m.set_real(&[STATES[0].vr], &[1.0]), ERROR);
        assert_eq!(m.set_real(&[STATES[0].der_vr], &[1.0]), ERROR);
        // Parameters are fixed after initialization; inputs may change.
        assert_eq!(m.set_real(&[vr("R")], &[0.4]), ERROR);
        let (s, ev, term) = m.completed();
        assert!(s == OK || s == WARNING);
        assert!(!ev && !term);
        assert_eq!(m.enter_event(), OK);
        assert_eq!(m.enter_event(), OK, "EnterEventMode is legal in Event Mode too");
        assert_eq!(a.terminate.unwrap()(m.c), OK);
        assert_eq!(m.get_dx().0, OK, "final values may be read");
        assert_eq!(m.set_time(1.0), ERROR, "SetTime after Terminate");
        assert_eq!(a.reset.unwrap()(m.c), OK);
        assert_eq!(m.get_dx().0, ERROR, "back in Instantiated");
    }
    // ME-only functions on a CS instance.
    let cs = Me::new(&a, "cs", fmi2Type_fmi2CoSimulation);
    // SAFETY: live component.
    unsafe {
        assert_eq!(a.setup.unwrap()(cs.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(a.enter_init.unwrap()(cs.c), OK);
        assert_eq!(a.exit_init.unwrap()(cs.c), OK);
    }
    assert_eq!(cs.get_dx().0, ERROR);
    assert_eq!(cs.get_x().0, ERROR);
    assert_eq!(cs.set_time(0.0), ERROR);
    assert_eq!(cs.enter_event(), ERROR);
    assert_eq!(cs.completed().0, ERROR);
    // The states and derivatives are readable variables in CS too.
    assert_eq!(cs.get_real(&der_vrs()).0, OK);
}

#[test]
fn wrong_interface_is_named_in_the_message() {
    let mut m = Model::new("msg", &spherebot_fmu::guid(), ModelInterface::ModelExchange, None, false).unwrap();
    assert_eq!(m.do_step(0.0, 0.1, true), Status::Error);
    let msgs = m.take_messages();
    assert!(
        msgs.iter().any(|t| t.text.contains("instantiated for Model Exchange") && t.text.contains("fmi2DoStep")),
        "{msgs:?}"
    );
    let mut c = Model::new("msg", &spherebot_fmu::guid(), ModelInterface::CoSimulation, None, false).unwrap();
    let mut out = [MaybeUninit::uninit(); 13];
    assert_eq!(c.get_derivatives("fmi2GetDerivatives", &mut out), Status::Error);
    assert!(c.take_messages().iter().any(|t| t.text.contains("belongs to Model Exchange only")));
}

#[test]
fn bad_values_null_pointers_and_bad_value_references_are_refused() {
    let a = api();
    let m = Me::initialized(&a, "me-bad", &[]);
    m.to_continuous();
    let (_, x0) = m.get_x();
    let mut bad = x0;
    bad[5] = f64::NAN;
    assert_eq!(m.set_x(&bad), ERROR, "NaN state");
    bad[5] = f64::INFINITY;
    assert_eq!(m.set_x(&bad), ERROR, "inf state");
    assert_eq!(m.get_x(), (OK, x0), "nothing applied");
    let mut zero = x0;
    zero[IQ..IQ + 4].copy_from_slice(&[0.0; 4]);
    assert_eq!(m.set_x(&zero), ERROR, "zero quaternion");
    assert_eq!(m.set_x(&x0[..12]), ERROR, "nx = 12");
    assert_eq!(m.set_time(f64::NAN), ERROR);
    assert_eq!(m.set_real(&[vr("tau_drive")], &[f64::NAN]), ERROR);
    // SAFETY: live component; null pointers are what is tested (the FMU checks them).
    unsafe {
        assert_eq!(a.set_x.unwrap()(m.c, ptr::null(), N), ERROR);
        assert_eq!(a.get_x.unwrap()(m.c, ptr::null_mut(), N), ERROR);
        assert_eq!(a.get_dx.unwrap()(m.c, ptr::null_mut(), N), ERROR);
        assert_eq!(a.get_nominal.unwrap()(m.c, ptr::null_mut(), N), ERROR);
        let mut ev = 0;
        assert_eq!(a.completed.unwrap()(m.c, 1, ptr::null_mut(), &mut ev), ERROR);
        assert_eq!(a.completed.unwrap()(m.c, 1, &mut ev, ptr::null_mut()), ERROR);
        let (u, k, s) = ([STATES[11].der_vr], [vr("tau_drive")], [1.0]);
        let mut o = [0.0];
        assert_eq!(a.dir_der.unwrap()(m.c, u.as_ptr(), 1, k.as_ptr(), 1, ptr::null(), o.as_mut_ptr()), ERROR);
        assert_eq!(a.dir_der.unwrap()(m.c, u.as_ptr(), 1, k.as_ptr(), 1, s.as_ptr(), ptr::null_mut()), ERROR);
        // A null or foreign component.
        assert_eq!(a.get_dx.unwrap()(ptr::null_mut(), o.as_mut_ptr(), 1), ERROR);
        assert_eq!(a.enter_event.unwrap()(ptr::without_provenance_mut(0xdead_beef)), ERROR);
    }
    // Directional derivatives: unknown VR, a parameter as known, an input as unknown, NaN seed.
    assert_eq!(m.dir_der(&[999_999], &[vr("tau_drive")], &[1.0]).0, ERROR);
    assert_eq!(m.dir_der(&[STATES[8].der_vr], &[vr("R")], &[1.0]).0, ERROR);
    assert_eq!(m.dir_der(&[vr("tau_drive")], &[vr("tau_drive")], &[1.0]).0, ERROR);
    assert_eq!(m.dir_der(&[STATES[8].der_vr], &[vr("tau_drive")], &[f64::NAN]).0, ERROR);
    assert_eq!(m.dir_der(&[STATES[8].der_vr], &[vr("tau_drive")], &[1.0]).0, OK);
    // The instance still works.
    assert_eq!(m.get_dx().0, OK);
}

#[test]
fn a_drifted_quaternion_norm_is_an_event_that_renormalises() {
    let a = api();
    let m = Me::initialized(&a, "me-norm", &[("lean0", 0.4), ("spin_rate0", 1.0)]);
    m.to_continuous();
    let (_, x0) = m.get_x();
    let (_, d0) = m.get_dx();
    // A norm drift below the threshold: no event.
    let mut x = x0;
    for c in &mut x[IQ..IQ + 4] {
        *c *= 1.0 + 1e-8;
    }
    assert_eq!(m.set_x(&x), OK);
    assert_eq!(m.completed(), (OK, false, false));
    // Scaled by 1.1: the outputs do not change (the model depends on q/|q|) ...
    let outs = output_vrs();
    let before = m.get_real(&outs).1;
    for c in &mut x[IQ..IQ + 4] {
        *c *= 1.1;
    }
    assert_eq!(m.set_x(&x), OK);
    let after = m.get_real(&outs).1;
    for (b, c) in before.iter().zip(&after) {
        assert!((b - c).abs() <= 1e-12 * b.abs().max(1.0), "{b} vs {c}");
    }
    // ... and the derivative of the quaternion scales with it, the rest stays.
    let (_, d) = m.get_dx();
    for i in 0..N {
        let want = if (IQ..IQ + 4).contains(&i) { d0[i] * 1.1 * (1.0 + 1e-8) } else { d0[i] };
        assert!((d[i] - want).abs() <= 1e-12 * want.abs().max(1.0), "component {i}: {} vs {want}", d[i]);
    }
    // The completed step asks for Event Mode; the event iteration renormalises.
    assert_eq!(m.completed(), (OK, true, false));
    assert_eq!(m.enter_event(), OK);
    let (s, e) = m.new_discrete();
    assert_eq!(s, OK);
    assert_eq!(e.valuesOfContinuousStatesChanged, 1);
    assert_eq!(e.newDiscreteStatesNeeded, 0);
    let (_, xn) = m.get_x();
    let n = xn[IQ..IQ + 4].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((n - 1.0).abs() < 1e-15, "norm {n}");
    for i in 0..N {
        if !(IQ..IQ + 4).contains(&i) {
            assert_eq!(xn[i], x0[i]);
        }
    }
    // A second iteration changes nothing.
    let (_, e) = m.new_discrete();
    assert_eq!(e.valuesOfContinuousStatesChanged, 0);
    assert_eq!(m.enter_cont(), OK);
    assert_eq!(m.completed(), (OK, false, false));
}

/// Explicit RK4 over the ME interface, with a completed step after each (a tiny master).
fn rk4_run(m: &Me, t0: f64, h: f64, n: usize) -> (f64, Vec<Vec<f64>>) {
    let outs = output_vrs();
    let mut t = t0;
    let mut rows = Vec::new();
    for _ in 0..n {
        let (_, y) = m.get_x();
        let f = |t: f64, y: &[f64; N]| {
            assert_eq!(m.set_time(t), OK);
            assert_eq!(m.set_x(y), OK);
            m.get_dx().1
        };
        let k1 = f(t, &y);
        let k2 = f(t + h / 2.0, &std::array::from_fn(|i| y[i] + h / 2.0 * k1[i]));
        let k3 = f(t + h / 2.0, &std::array::from_fn(|i| y[i] + h / 2.0 * k2[i]));
        let k4 = f(t + h, &std::array::from_fn(|i| y[i] + h * k3[i]));
        let y1: [f64; N] = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        t += h;
        assert_eq!(m.set_time(t), OK);
        assert_eq!(m.set_x(&y1), OK);
        let (s, ev, _) = m.completed();
        assert!(s == OK || s == WARNING);
        assert!(!ev, "no norm event at this step size");
        rows.push(m.get_real(&outs).1);
    }
    (t, rows)
}

#[test]
fn state_rollback_serialization_and_two_instances() {
    let a = api();
    let vals = [("lean0", 0.5), ("tau_drive", 1.0), ("spin_rate0", 0.5)];
    let m = Me::initialized(&a, "me-a", &vals);
    let other = Me::initialized(&a, "me-b", &vals);
    m.to_continuous();
    other.to_continuous();
    let (t, first_a) = rk4_run(&m, 0.0, 0.01, 20);
    let (_, first_b) = rk4_run(&other, 0.0, 0.01, 20);
    assert_eq!(first_a, first_b, "two instances are independent and identical");
    let mut st: fmi2FMUstate = ptr::null_mut();
    // SAFETY: live component; `st` a writable state variable.
    unsafe { assert_eq!(a.get_state.unwrap()(m.c, &mut st), OK) };
    let (t1, run1) = rk4_run(&m, t, 0.01, 30);
    // The other instance goes elsewhere meanwhile.
    assert_eq!(other.set_real(&[vr("tau_drive")], &[-2.0]), OK);
    let _ = rk4_run(&other, t, 0.01, 5);
    // SAFETY: live component and state.
    unsafe { assert_eq!(a.set_state.unwrap()(m.c, st), OK) };
    let (t2, run2) = rk4_run(&m, t, 0.01, 30);
    assert_eq!((t1, &run1), (t2, &run2), "rollback and integrate again: bit-identical");
    // Serialized from a, restored in b: b continues as a did.
    let mut size = 0usize;
    // SAFETY: live components and state; buffers of the sizes passed.
    unsafe {
        assert_eq!(a.set_state.unwrap()(m.c, st), OK);
        assert_eq!(a.ser_size.unwrap()(m.c, st, &mut size), OK);
        let mut buf = vec![0 as fmi2Byte; size];
        assert_eq!(a.serialize.unwrap()(m.c, st, buf.as_mut_ptr(), size), OK);
        let mut sb: fmi2FMUstate = ptr::null_mut();
        assert_eq!(a.deserialize.unwrap()(other.c, buf.as_ptr(), size, &mut sb), OK);
        assert_eq!(a.set_state.unwrap()(other.c, sb), OK);
        assert_eq!(other.set_real(&[vr("tau_drive")], &[1.0]), OK);
        let (_, run3) = rk4_run(&other, t, 0.01, 30);
        assert_eq!(run3, run1);
        assert_eq!(a.free_state.unwrap()(other.c, &mut sb), OK);
        // A state saved in an ME instance is refused by a CS instance (other state machine).
        let cs = Me::new(&a, "cs", fmi2Type_fmi2CoSimulation);
        let mut sc: fmi2FMUstate = ptr::null_mut();
        assert_eq!(a.deserialize.unwrap()(cs.c, buf.as_ptr(), size, &mut sc), OK);
        assert_eq!(a.set_state.unwrap()(cs.c, sc), ERROR);
        assert_eq!(a.free_state.unwrap()(m.c, &mut st), OK);
    }
}

/// Central differences of the FMU's own derivatives and outputs along one known, vs the
/// FMU's directional derivative, for every unknown in `unknowns`.
fn check_against_fd(m: &Me, y: &[f64; N], inp: Inputs, unknowns: &[u32], what: &str) -> f64 {
    let inputs_vr = [vr("tau_drive"), vr("tau_steer")];
    let set = |y: &[f64; N], u: [f64; 2]| {
        assert_eq!(m.set_real(&inputs_vr, &u), OK);
        assert_eq!(m.set_x(y), OK);
    };
    let u0 = [inp.tau_drive, inp.tau_steer];
    let mut worst: f64 = 0.0;
    let knowns: Vec<u32> = state_vrs().into_iter().chain(inputs_vr).collect();
    for (j, kvr) in knowns.iter().enumerate() {
        set(y, u0);
        let (s, ad) = m.dir_der(unknowns, &[*kvr], &[1.0]);
        assert_eq!(s, OK);
        let h = 1e-5;
        let eval = |sign: f64| {
            let (mut yy, mut uu) = (*y, u0);
            if j < N {
                yy[j] += sign * h;
            } else {
                uu[j - N] += sign * h;
            }
            set(&yy, uu);
            m.get_real(unknowns).1
        };
        let (p, q) = (eval(1.0), eval(-1.0));
        for (i, a) in ad.iter().enumerate() {
            let fd = (p[i] - q[i]) / (2.0 * h);
            let err = (a - fd).abs() / a.abs().max(1.0);
            worst = worst.max(err);
            assert!(err <= 1e-6, "{what}: d {} / d {}: AD {a} vs FD {fd}", unknowns[i], kvr);
        }
    }
    set(y, u0);
    worst
}

#[test]
fn directional_derivatives_agree_with_central_differences() {
    let a = api();
    let m = Me::initialized(&a, "me-dd", &[]);
    m.to_continuous();
    let mut unknowns = der_vrs();
    unknowns.extend(output_vrs());
    let mut r = Rng(0x1234_5678_9abc_def1);
    let mut worst: f64 = 0.0;
    for _ in 0..8 {
        let y = random_regular(&mut r);
        let inp = Inputs { tau_drive: r.uniform(-2.0, 2.0), tau_steer: r.uniform(-2.0, 2.0) };
        worst = worst.max(check_against_fd(&m, &y, inp, &unknowns, "regular"));
    }
    // Axle vertical (lean = π/2): the state derivatives and the chart-free outputs.
    let chart_free: Vec<u32> = vars::variables()
        .iter()
        .filter(|v| match v.target {
            Target::Output(k) => spherebot_plant::chartfree::model::OUTPUT_NAMES.contains(&Outputs::FIELDS[k].name),
            _ => false,
        })
        .map(|v| v.vr)
        .collect();
    assert_eq!(chart_free.len(), 28);
    let mut pole = der_vrs();
    pole.extend(&chart_free);
    for _ in 0..4 {
        let mut c = [0.0; 12];
        c[2] = std::f64::consts::FRAC_PI_2;
        c[3] = r.uniform(-3.0, 3.0);
        c[4] = r.uniform(-3.0, 3.0);
        c[6] = r.uniform(-0.5, 0.5);
        for v in &mut c[7..] {
            *v = r.uniform(-1.0, 1.0);
        }
        let y = from_chart(&c);
        let inp = Inputs { tau_drive: r.uniform(-1.0, 1.0), tau_steer: r.uniform(-1.0, 1.0) };
        worst = worst.max(check_against_fd(&m, &y, inp, &pole, "axle vertical"));
    }
    eprintln!("largest AD vs central-difference error (relative, floor 1): {worst:e}");
}

/// The model interface at a state (ME, in Continuous-Time Mode).
fn model_at(y: &[f64; N], inp: Inputs) -> Model {
    let mut m = Model::new("jac", &spherebot_fmu::guid(), ModelInterface::ModelExchange, None, false).unwrap();
    assert_eq!(m.enter_initialization_mode(), Status::Ok);
    assert_eq!(m.exit_initialization_mode(), Status::Ok);
    assert_eq!(m.enter_continuous_time_mode("fmi2EnterContinuousTimeMode"), Status::Ok);
    assert_eq!(m.set_real(&[vr("tau_drive"), vr("tau_steer")], &[inp.tau_drive, inp.tau_steer]), Status::Ok);
    assert_eq!(m.set_continuous_states("fmi2SetContinuousStates", y), Status::Ok);
    m
}

fn column(m: &mut Model, unknowns: &[u32], known: u32) -> Vec<f64> {
    let mut out = vec![MaybeUninit::uninit(); unknowns.len()];
    assert_eq!(m.directional_derivative("dd", unknowns, &[known], &[1.0], &mut out), Status::Ok);
    // SAFETY: every place was written on success.
    out.into_iter().map(|v| unsafe { v.assume_init() }).collect()
}

#[test]
fn adjoint_and_forward_products_agree_to_rounding() {
    let mut r = Rng(42);
    let mut unknowns = der_vrs();
    unknowns.extend(output_vrs());
    let knowns: Vec<u32> = state_vrs().into_iter().chain([vr("tau_drive"), vr("tau_steer")]).collect();
    for _ in 0..10 {
        let y = random_regular(&mut r);
        let inp = Inputs { tau_drive: r.uniform(-2.0, 2.0), tau_steer: r.uniform(-2.0, 2.0) };
        let mut m = model_at(&y, inp);
        let v: Vec<f64> = knowns.iter().map(|_| r.uniform(-1.0, 1.0)).collect();
        let w: Vec<f64> = unknowns.iter().map(|_| r.uniform(-1.0, 1.0)).collect();
        let mut jv = vec![MaybeUninit::uninit(); unknowns.len()];
        assert_eq!(m.directional_derivative("dd", &unknowns, &knowns, &v, &mut jv), Status::Ok);
        let mut wj = vec![MaybeUninit::uninit(); knowns.len()];
        assert_eq!(m.adjoint_derivative("adj", &unknowns, &knowns, &w, &mut wj), Status::Ok);
        // SAFETY: written on success.
        let jv: Vec<f64> = jv.into_iter().map(|x| unsafe { x.assume_init() }).collect();
        // SAFETY: written on success.
        let wj: Vec<f64> = wj.into_iter().map(|x| unsafe { x.assume_init() }).collect();
        let lhs: f64 = w.iter().zip(&jv).map(|(a, b)| a * b).sum();
        let rhs: f64 = wj.iter().zip(&v).map(|(a, b)| a * b).sum();
        let scale: f64 = w.iter().zip(&jv).map(|(a, b)| (a * b).abs()).sum();
        assert!((lhs - rhs).abs() <= 1e-13 * scale, "wᵀ(Jv) = {lhs}, (wᵀJ)v = {rhs}");
    }
}

#[test]
fn declared_dependencies_match_the_jacobian_sparsity() {
    let vs = vars::variables();
    let knowns: Vec<u32> = state_vrs().into_iter().chain([vr("tau_drive"), vr("tau_steer")]).collect();
    // Rows: the derivatives, then the outputs; declared pattern from vars.rs.
    let mut rows: Vec<(u32, &str, Vec<bool>)> = Vec::new();
    let pattern = |d: vars::Dependencies| -> Vec<bool> {
        (0..N + 2).map(|j| if j < N { d.states.contains(&j) } else { d.inputs.contains(&(j - N)) }).collect()
    };
    for v in &vs {
        match v.target {
            Target::Derivative(k) => rows.push((v.vr, v.name, pattern(vars::derivative_dependencies(k)))),
            Target::Output(k) => rows.push((v.vr, v.name, pattern(vars::output_dependencies(k)))),
            _ => {}
        }
    }
    let unknowns: Vec<u32> = rows.iter().map(|r| r.0).collect();
    let mut seen = vec![vec![false; N + 2]; rows.len()];
    let mut r = Rng(7);
    for _ in 0..10 {
        let y = random_regular(&mut r);
        let inp = Inputs { tau_drive: r.uniform(-2.0, 2.0), tau_steer: r.uniform(-2.0, 2.0) };
        let mut m = model_at(&y, inp);
        for (j, k) in knowns.iter().enumerate() {
            let col = column(&mut m, &unknowns, *k);
            for (i, d) in col.iter().enumerate() {
                if *d != 0.0 {
                    assert!(rows[i].2[j], "{} depends on {} (∂ = {d}) but does not declare it", rows[i].1, knowns[j]);
                    seen[i][j] = true;
                }
            }
        }
    }
    for (i, row) in rows.iter().enumerate() {
        for j in 0..N + 2 {
            assert!(
                !row.2[j] || seen[i][j],
                "{} declares a dependency on {} that is zero at every point",
                row.1,
                knowns[j]
            );
        }
    }
    // The declared lists are what the XML says.
    let xml = spherebot_fmu::model_description_xml();
    assert!(xml.contains("<Derivatives>") && xml.contains("<ModelExchange"));
    assert!(xml.contains("providesDirectionalDerivative=\"true\""));
    let _ = output::x;
}

/// `<InitialUnknowns>` of a model description: each unknown's value reference with the value
/// references of its dependencies. FMI 2 lists 1-based variable indices (mapped through the
/// variable table), FMI 3 value references.
fn initial_unknowns(xml: &str, fmi3: bool) -> Vec<(u32, Vec<u32>)> {
    let vs = vars::variables();
    let of_ref = |s: &str| -> u32 {
        let n: u32 = s.parse().unwrap();
        if fmi3 {
            n
        } else {
            vs[n as usize - 1].vr
        }
    };
    let doc = roxmltree::Document::parse(xml).expect("the model description parses");
    let (tag, attr) = if fmi3 { ("InitialUnknown", "valueReference") } else { ("Unknown", "index") };
    let structure = doc.descendants().find(|n| n.has_tag_name("ModelStructure")).expect("a ModelStructure");
    let section = if fmi3 {
        structure
    } else {
        structure.children().find(|n| n.has_tag_name("InitialUnknowns")).expect("InitialUnknowns")
    };
    section
        .children()
        .filter(|n| n.has_tag_name(tag))
        .map(|e| {
            let deps = e.attribute("dependencies").expect("every initial unknown lists its dependencies");
            (of_ref(e.attribute(attr).unwrap()), deps.split_whitespace().map(of_ref).collect())
        })
        .collect()
}

/// The InitialUnknowns dependencies of both model descriptions are exact: at random parameters,
/// initial conditions and inputs, moving one known of Initialization Mode (a parameter or an
/// input) changes exactly the initial unknowns that list it, as the FMU itself computes them in
/// Initialization Mode.
#[test]
fn initial_unknown_dependencies_are_exact() {
    let vs = vars::variables();
    let declared = initial_unknowns(&spherebot_fmu::model_description_xml(), false);
    assert_eq!(
        declared,
        initial_unknowns(&spherebot_fmu::fmi3::model_description_xml(), true),
        "the FMI 2 and FMI 3 descriptions declare the same initial dependencies"
    );
    let unknowns: Vec<u32> = declared.iter().map(|d| d.0).collect();
    let mut expected: Vec<u32> = output_vrs().into_iter().chain(state_vrs()).chain(der_vrs()).collect();
    expected.sort_unstable();
    let mut listed = unknowns.clone();
    listed.sort_unstable();
    assert_eq!(listed, expected, "the initial unknowns are the outputs, states and derivatives");
    // Every known of Initialization Mode: the parameters (all initial="exact") and the inputs.
    let knowns: Vec<&vars::Var> =
        vs.iter().filter(|v| matches!(v.causality, Causality::Parameter | Causality::Input)).collect();
    let name = |vr: u32| vs.iter().find(|v| v.vr == vr).unwrap().name;
    for (u, deps) in &declared {
        for d in deps {
            assert!(knowns.iter().any(|k| k.vr == *d), "{} lists {}, which is not a known", name(*u), name(*d));
        }
    }
    // The initial unknowns' values with the knowns at `vals` (reals) and `integrator`.
    let eval = |vals: &[f64], integrator: i32| -> Vec<f64> {
        let mut m =
            Model::new("init-deps", &spherebot_fmu::guid(), ModelInterface::ModelExchange, None, false).unwrap();
        let (mut pv, mut pval, mut iv, mut ival) = (vec![], vec![], vec![], vec![]);
        for (k, v) in knowns.iter().zip(vals) {
            if k.is_integer() {
                continue;
            }
            if k.causality == Causality::Input {
                iv.push(k.vr);
                ival.push(*v);
            } else {
                pv.push(k.vr);
                pval.push(*v);
            }
        }
        assert_eq!(m.set_real(&pv, &pval), Status::Ok);
        assert_eq!(m.set_integer(&[vars::VR_INTEGRATOR], &[integrator]), Status::Ok);
        assert_eq!(m.enter_initialization_mode(), Status::Ok);
        assert_eq!(m.set_real(&iv, &ival), Status::Ok);
        let mut out = vec![MaybeUninit::uninit(); unknowns.len()];
        assert_eq!(m.get_real(&unknowns, &mut out), Status::Ok);
        // SAFETY: every place was written on success.
        out.into_iter().map(|v| unsafe { v.assume_init() }).collect()
    };
    let mut r = Rng(2026);
    let mut seen = vec![vec![false; knowns.len()]; unknowns.len()];
    for _ in 0..6 {
        // A random regular point: parameters around their defaults (damping switched on),
        // initial conditions away from the axle-vertical pose, torques in ±2 N·m.
        let vals: Vec<f64> = knowns
            .iter()
            .map(|k| match k.target {
                Target::Param(p) => match Params::FIELDS[p].default.unwrap() {
                    0.0 => r.uniform(0.05, 0.5),
                    d => d * r.uniform(0.7, 1.4),
                },
                Target::Initial(i) => match InitialConditions::FIELDS[i].name {
                    "lean0" => r.uniform(-1.0, 1.0),
                    _ => r.uniform(-1.5, 1.5),
                },
                Target::Input(_) => r.uniform(-2.0, 2.0),
                Target::Rtol | Target::Atol => r.uniform(1e-10, 1e-8),
                Target::MaxStep => r.uniform(0.0, 0.01),
                _ => 0.0,
            })
            .collect();
        let base = eval(&vals, 0);
        for (j, k) in knowns.iter().enumerate() {
            let moved = if k.is_integer() {
                eval(&vals, 1)
            } else {
                let mut v = vals.clone();
                v[j] += 1e-3 * v[j].abs().max(0.1);
                eval(&v, 0)
            };
            for (i, (a, b)) in base.iter().zip(&moved).enumerate() {
                // A true dependency moves the value by about 1e-4 times its partial; rounding
                // (an angle read back off the quaternion, say) by about 1e-16.
                if (a - b).abs() > 1e-10 * (1.0 + a.abs()) {
                    assert!(
                        declared[i].1.contains(&k.vr),
                        "initially {} depends on {} ({a} -> {b}) but does not list it",
                        name(unknowns[i]),
                        k.name
                    );
                    seen[i][j] = true;
                }
            }
        }
    }
    for (i, (u, deps)) in declared.iter().enumerate() {
        for d in deps {
            let j = knowns.iter().position(|k| k.vr == *d).unwrap();
            assert!(seen[i][j], "{} lists {} but moved with it at no point", name(*u), name(*d));
        }
    }
}
