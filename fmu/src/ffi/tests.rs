//! The exported functions called directly, as a C master would, in this
//! crate's test binary. Each test names the issue-7 defect it guards.

use std::ffi::CString;
use std::mem::MaybeUninit;
use std::ptr;
use std::sync::Mutex;

use fmi_sys::fmi2::*;

use super::*;
use crate::vars::{self, Causality, Target};

const OK: fmi2Status = fmi2Status_fmi2OK;
const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
const ERR: fmi2Status = fmi2Status_fmi2Error;

/// Messages the instances logged: (instance name, text).
static LOG: Mutex<Vec<(String, String)>> = Mutex::new(Vec::new());

struct Capture;
impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, r: &log::Record) {
        LOG.lock().unwrap().push((r.target().to_string(), r.args().to_string()));
    }
    fn flush(&self) {}
}
static CAPTURE: Capture = Capture;

fn messages(name: &str) -> Vec<String> {
    LOG.lock().unwrap().iter().filter(|m| m.0 == name).map(|m| m.1.clone()).collect()
}

fn vr(name: &str) -> u32 {
    vars::variables().iter().find(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

/// An instance made through fmi2Instantiate, with the fmi-sys C logger that forwards to `log`.
struct Fmu {
    c: fmi2Component,
    name: String,
}

impl Fmu {
    fn new(name: &str) -> Fmu {
        let _ = log::set_logger(&CAPTURE).map(|()| log::set_max_level(log::LevelFilter::Trace));
        let cname = CString::new(name).unwrap();
        let guid = CString::new(crate::guid()).unwrap();
        let cb = fmi2CallbackFunctions {
            logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: ptr::null_mut(),
        };
        // SAFETY: valid strings and callback struct for the duration of the call.
        let c = unsafe {
            fmi2Instantiate(cname.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), ptr::null(), &cb, 0, 0)
        };
        assert!(!c.is_null(), "{:?}", messages(name));
        Fmu { c, name: name.into() }
    }

    /// Instantiated, `before` run, initialised with startTime `start`.
    fn initialized(name: &str, start: f64, before: impl FnOnce(&Fmu)) -> Fmu {
        let m = Fmu::new(name);
        // SAFETY: a live instance handle.
        assert_eq!(unsafe { fmi2SetupExperiment(m.c, 0, 0.0, start, 0, 0.0) }, OK);
        before(&m);
        // SAFETY: as above.
        unsafe {
            assert_eq!(fmi2EnterInitializationMode(m.c), OK, "{:?}", m.messages());
            assert_eq!(fmi2ExitInitializationMode(m.c), OK, "{:?}", m.messages());
        }
        m
    }

    fn messages(&self) -> Vec<String> {
        messages(&self.name)
    }

    fn set_real(&self, names: &[&str], vals: &[f64]) -> fmi2Status {
        let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        // SAFETY: arrays of vrs.len() elements.
        unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) }
    }

    fn get_real(&self, names: &[&str]) -> (fmi2Status, Vec<f64>) {
        let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: arrays of vrs.len() elements.
        let st = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (st, out)
    }

    fn do_step(&self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: a handle (live or not: the call checks).
        unsafe { fmi2DoStep(self.c, t, h, 0) }
    }

    fn terminated(&self) -> bool {
        let mut v = -1;
        // SAFETY: a live handle, a writable Boolean.
        assert_eq!(unsafe { fmi2GetBooleanStatus(self.c, fmi2StatusKind_fmi2Terminated, &mut v) }, OK);
        v != 0
    }

    fn last_successful_time(&self) -> f64 {
        let mut v = f64::NAN;
        // SAFETY: a live handle, a writable Real.
        assert_eq!(unsafe { fmi2GetRealStatus(self.c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut v) }, OK);
        v
    }

    fn serialize(&self, s: fmi2FMUstate) -> Vec<u8> {
        let mut n = 0usize;
        // SAFETY: live handles, a writable size, then a buffer of n bytes.
        unsafe {
            assert_eq!(fmi2SerializedFMUstateSize(self.c, s, &mut n), OK);
            let mut buf = vec![0u8; n];
            assert_eq!(fmi2SerializeFMUstate(self.c, s, buf.as_mut_ptr().cast(), n), OK);
            buf
        }
    }

    fn deserialize(&self, bytes: &[u8], s: &mut fmi2FMUstate) -> fmi2Status {
        // SAFETY: a buffer of bytes.len() bytes; a writable state variable.
        unsafe { fmi2DeSerializeFMUstate(self.c, bytes.as_ptr().cast(), bytes.len(), s) }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: freeing a handle (a second free is a no-op).
        unsafe { fmi2FreeInstance(self.c) };
    }
}

/// A handle value no FMU function ever issued (an unmapped address).
const FOREIGN: usize = 0x10;

#[test]
fn double_free_instance_and_calls_on_a_freed_or_foreign_instance_are_harmless() {
    // Guards a regression: a second fmi2FreeInstance aborted the host with
    // "double free detected"; a call on a freed or foreign component was undefined behaviour.
    let m = Fmu::initialized("ffi-double-free", 0.0, |_| {});
    // SAFETY: the handle was issued by fmi2Instantiate; the FMU only looks it up from here on.
    unsafe {
        fmi2FreeInstance(m.c);
        fmi2FreeInstance(m.c);
        assert_eq!(fmi2DoStep(m.c, 0.0, 0.01, 0), ERR);
        assert_eq!(fmi2Reset(m.c), ERR);
        let foreign: fmi2Component = ptr::without_provenance_mut(FOREIGN);
        assert_eq!(fmi2Terminate(foreign), ERR);
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(foreign, &0, 1, &mut x), ERR);
        fmi2FreeInstance(foreign);
        // A pointer to memory that is not an instance.
        let mut local = [0u64; 64];
        assert_eq!(fmi2Reset(local.as_mut_ptr().cast()), ERR);
        fmi2FreeInstance(local.as_mut_ptr().cast());
    }
    // A new instance gets a new handle: the stale one stays dead.
    let n = Fmu::new("ffi-double-free-2");
    assert_ne!(n.c, m.c);
    assert_eq!(m.do_step(0.0, 0.01), ERR);
}

#[test]
fn an_instance_freed_on_another_thread_is_dead_on_this_one() {
    // Each thread caches its last look-up of a handle (`on_component`); a free on another
    // thread must still make the handle dead here, and calls alternating between two instances
    // must each reach their own.
    let m = Fmu::initialized("ffi-cross-thread", 0.0, |_| {});
    let other = Fmu::initialized("ffi-cross-thread-2", 0.0, |_| {});
    let (c, o) = (m.c.addr(), other.c.addr());
    let (go, wait) = std::sync::mpsc::channel::<()>();
    let (done, freed) = std::sync::mpsc::channel::<()>();
    let worker = std::thread::spawn(move || {
        let (c, o): (fmi2Component, fmi2Component) = (ptr::without_provenance_mut(c), ptr::without_provenance_mut(o));
        // SAFETY: handles issued by fmi2Instantiate; the FMU only looks them up.
        unsafe {
            assert_eq!(fmi2DoStep(c, 0.0, 0.01, 0), OK, "cached on this thread");
            assert_eq!(fmi2DoStep(o, 0.0, 0.01, 0), OK);
            assert_eq!(fmi2DoStep(c, 0.01, 0.01, 0), OK, "the cache follows the handle asked for");
            done.send(()).unwrap();
            wait.recv().unwrap();
            assert_eq!(fmi2DoStep(c, 0.02, 0.01, 0), ERR, "freed on the main thread");
            assert_eq!(fmi2DoStep(o, 0.01, 0.01, 0), OK, "the other instance lives on");
        }
    });
    freed.recv().unwrap();
    // SAFETY: as above.
    unsafe { fmi2FreeInstance(m.c) };
    go.send(()).unwrap();
    worker.join().expect("the worker's assertions hold");
    let (_, t) = other.get_real(&["x"]);
    assert!(t[0].is_finite());
}

#[test]
fn a_call_while_another_thread_is_inside_one_is_refused_as_busy() {
    // FMI forbids concurrent calls on one instance; the FMU refuses the second (fmi2Error and a
    // "busy" message) instead of racing, and the instance works on once the first call is done.
    let m = Fmu::initialized("ffi-busy", 0.0, |m| {
        // A long step: rk4 at 10 µs over 4 s is 400 000 sub-steps (a few hundred ms).
        assert_eq!(m.set_real(&["max_step", "lean0"], &[1e-5, 0.3]), OK);
        // SAFETY: a live instance handle; one value.
        assert_eq!(unsafe { fmi2SetInteger(m.c, &vars::VR_INTEGRATOR, 1, &1) }, OK);
    });
    let c = m.c.addr();
    let stepping = std::sync::atomic::AtomicBool::new(true);
    let (busy, after) = std::thread::scope(|s| {
        let stepper = s.spawn(|| {
            let c: fmi2Component = ptr::without_provenance_mut(c);
            // Under load the main thread's first probe can come first: a refused (busy) step
            // changes nothing, so it is tried again.
            let mut st = ERR;
            for _ in 0..1000 {
                // SAFETY: a live instance handle.
                st = unsafe { fmi2DoStep(c, 0.0, 4.0, 0) };
                if st != ERR {
                    break;
                }
            }
            stepping.store(false, std::sync::atomic::Ordering::Release);
            st
        });
        // Let the step begin first (it takes several hundred ms; this wait, a small part of it).
        std::thread::sleep(std::time::Duration::from_millis(30));
        let mut busy = 0;
        while stepping.load(std::sync::atomic::Ordering::Acquire) {
            if m.get_real(&["x"]).0 == ERR {
                busy += 1;
            }
        }
        assert_eq!(stepper.join().unwrap(), OK, "{:?}", m.messages());
        (busy, m.get_real(&["x"]))
    });
    assert!(busy > 0, "no call was refused during a step of several hundred ms");
    assert!(
        m.messages().iter().any(|t| t.starts_with("fmi2GetReal: another call on this instance is still running")),
        "{:?}",
        m.messages()
    );
    assert_eq!(after.0, OK, "the instance works on");
    assert!(after.1[0].is_finite());
}

#[test]
fn foreign_and_freed_fmu_states_get_an_error() {
    // Guards a regression: the state's tag was read through the pointer before any check, so a
    // foreign pointer was dereferenced (a crash for an unmapped address) and a freed state
    // was read after free (and freed twice by a second fmi2FreeFMUstate).
    let m = Fmu::initialized("ffi-states", 0.0, |_| {});
    let mut s: fmi2FMUstate = ptr::null_mut();
    // SAFETY: live instance; the FMU only looks state handles up.
    unsafe {
        assert_eq!(fmi2GetFMUstate(m.c, &mut s), OK);
        assert!(!s.is_null());
        let stale = s;
        assert_eq!(fmi2FreeFMUstate(m.c, &mut s), OK);
        assert!(s.is_null(), "fmi2FreeFMUstate nulls the pointer");
        assert_eq!(fmi2SetFMUstate(m.c, stale), ERR);
        let mut again = stale;
        assert_eq!(fmi2FreeFMUstate(m.c, &mut again), ERR, "a second free of the same state");
        let mut n = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(m.c, stale, &mut n), ERR);
        let foreign: fmi2FMUstate = ptr::without_provenance_mut(FOREIGN);
        assert_eq!(fmi2SetFMUstate(m.c, foreign), ERR);
        let mut buf = [0u8; 8];
        assert_eq!(fmi2SerializeFMUstate(m.c, foreign, buf.as_mut_ptr().cast(), buf.len()), ERR);
        // An instance handle is not a state handle, and the other way round.
        assert_eq!(fmi2SetFMUstate(m.c, m.c), ERR);
        let mut t: fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(m.c, &mut t), OK);
        assert_eq!(fmi2Terminate(t), ERR);
        // Overwriting through a foreign *state is refused, and leaves it as it was.
        let mut f = foreign;
        assert_eq!(fmi2GetFMUstate(m.c, &mut f), ERR);
        assert_eq!(f, foreign);
        assert_eq!(fmi2FreeFMUstate(m.c, &mut t), OK);
    }
    assert!(m.messages().iter().any(|t| t.contains("not a live FMU state")), "{:?}", m.messages());
}

#[test]
fn states_are_freed_with_their_instance() {
    let m = Fmu::initialized("ffi-state-owner", 0.0, |_| {});
    let other = Fmu::initialized("ffi-state-other", 0.0, |_| {});
    let mut s: fmi2FMUstate = ptr::null_mut();
    // SAFETY: live instances; state handles are only looked up.
    unsafe {
        assert_eq!(fmi2GetFMUstate(m.c, &mut s), OK);
        // A state of one instance may restore another of the same FMU.
        assert_eq!(fmi2SetFMUstate(other.c, s), OK);
        fmi2FreeInstance(m.c);
        assert_eq!(fmi2SetFMUstate(other.c, s), ERR, "freed with the instance that made it");
    }
}

#[test]
fn outputs_are_written_into_uninitialised_buffers() {
    // Guards a regression: `value` was turned into `&mut [f64]` over the master's possibly
    // uninitialised array. Now it is only written; check the values arrive.
    let m = Fmu::initialized("ffi-uninit", 0.0, |m| {
        assert_eq!(m.set_real(&["lean0"], &[0.25]), OK);
    });
    let vrs = [vr("lean"), vr("lean0")];
    let mut out = [MaybeUninit::<f64>::uninit(); 2];
    // SAFETY: two value references, two writable places.
    let st = unsafe { fmi2GetReal(m.c, vrs.as_ptr(), 2, out.as_mut_ptr().cast()) };
    assert_eq!(st, OK);
    // SAFETY: fmi2GetReal returned OK, so it wrote both.
    let got = unsafe { [out[0].assume_init(), out[1].assume_init()] };
    assert_eq!(got, [0.25, 0.25]);
    let mut i = MaybeUninit::<i32>::uninit();
    // SAFETY: one value reference, one writable place.
    assert_eq!(unsafe { fmi2GetInteger(m.c, &vr("integrator"), 1, i.as_mut_ptr()) }, OK);
    // SAFETY: written by the OK call.
    assert_eq!(unsafe { i.assume_init() }, 0);
    // Serialize into an uninitialised buffer.
    let mut s: fmi2FMUstate = ptr::null_mut();
    let mut n = 0usize;
    // SAFETY: live handles; a buffer of n places.
    unsafe {
        assert_eq!(fmi2GetFMUstate(m.c, &mut s), OK);
        assert_eq!(fmi2SerializedFMUstateSize(m.c, s, &mut n), OK);
        let mut buf: Vec<MaybeUninit<u8>> = vec![MaybeUninit::uninit(); n];
        assert_eq!(fmi2SerializeFMUstate(m.c, s, buf.as_mut_ptr().cast(), n), OK);
        let bytes: Vec<u8> = buf.iter().map(|b| b.assume_init()).collect();
        let mut t: fmi2FMUstate = ptr::null_mut();
        assert_eq!(m.deserialize(&bytes, &mut t), OK, "{:?}", m.messages());
        assert_eq!(fmi2FreeFMUstate(m.c, &mut t), OK);
        assert_eq!(fmi2FreeFMUstate(m.c, &mut s), OK);
    }
}

#[test]
fn bad_lengths_and_misaligned_arrays_are_errors() {
    let m = Fmu::initialized("ffi-lengths", 0.0, |_| {});
    let vrs = [0u32; 2];
    let mut out = [0.0f64; 3];
    // SAFETY: the FMU refuses both before it reads or writes anything.
    unsafe {
        assert_eq!(fmi2GetReal(m.c, vrs.as_ptr(), usize::MAX, out.as_mut_ptr()), ERR);
        let misaligned = out.as_mut_ptr().cast::<u8>().add(1).cast::<f64>();
        assert_eq!(fmi2GetReal(m.c, vrs.as_ptr(), 1, misaligned), ERR);
    }
    let msgs = m.messages();
    assert!(msgs.iter().any(|t| t.contains("longer than any array")), "{msgs:?}");
    assert!(msgs.iter().any(|t| t.contains("not aligned")), "{msgs:?}");
}

#[test]
fn errors_reach_the_logger_after_debug_logging_is_switched_off() {
    // Guards a regression: after fmi2SetDebugLogging(fmi2False) error messages were dropped.
    let m = Fmu::new("ffi-logging-off");
    // SAFETY: live instance; no categories with n = 0, then one valid category string.
    unsafe {
        assert_eq!(fmi2SetDebugLogging(m.c, 0, 0, ptr::null()), OK);
        assert_eq!(m.do_step(0.0, 0.01), ERR);
        let cats = [c"logStatusError".as_ptr(), c"logStatusFatal".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(m.c, 0, 2, cats.as_ptr()), OK);
        assert_eq!(fmi2Terminate(m.c), ERR);
    }
    let msgs = m.messages();
    assert_eq!(msgs.len(), 2, "{msgs:?}");
    assert!(msgs[0].starts_with("fmi2DoStep: illegal call sequence"), "{msgs:?}");
    assert!(msgs[1].starts_with("fmi2Terminate: illegal call sequence"), "{msgs:?}");
}

/// Run steps of 10 ms until one is not OK or Warning; its status.
fn step_until_failure(m: &Fmu, n: usize) -> fmi2Status {
    let mut t = m.last_successful_time();
    for _ in 0..n {
        let st = m.do_step(t, 0.01);
        if st > fmi2Status_fmi2Warning {
            return st;
        }
        t += 0.01;
    }
    OK
}

fn assert_overflow_not_singularity(m: &Fmu, what: &str) {
    let msgs = m.messages();
    let last = msgs.last().unwrap_or_else(|| panic!("{what}: no message"));
    assert!(last.contains("overflowed"), "{what}: {last}");
    assert!(!last.contains("singularity at"), "{what}: {last}");
    assert!(!m.terminated(), "{what}: an overflow must not set fmi2Terminated");
}

#[test]
fn huge_torque_is_an_overflow_not_the_lean_singularity() {
    // Guards a regression: a torque of 1e100 was reported as the lean singularity with
    // lean = 0 and cos = 1, and set fmi2Terminated.
    for integrator in [0, 1] {
        let m = Fmu::initialized(&format!("ffi-torque-1e100-{integrator}"), 0.0, |m| {
            // SAFETY: a live instance, one value.
            assert_eq!(unsafe { fmi2SetInteger(m.c, &vr("integrator"), 1, &integrator) }, OK);
        });
        assert_eq!(m.set_real(&["tau_drive"], &[1e100]), OK);
        assert_eq!(m.do_step(0.0, 0.01), DISCARD, "{:?}", m.messages());
        assert_overflow_not_singularity(&m, &format!("tau_drive = 1e100, integrator {integrator}"));
        // The state stayed at the last good time and is usable after a rollback-free reset of inputs.
        assert_eq!(m.last_successful_time(), 0.0);
    }
}

#[test]
fn huge_parameters_and_rates_are_overflows_not_the_lean_singularity() {
    // Guards a regression: any parameter or rate of 1e300 was reported as the lean singularity.
    let mut discarded = 0;
    for v in vars::variables() {
        let rate = matches!(v.target, Target::Initial(_)) && v.name.ends_with("_rate0");
        if !(v.causality == Causality::Parameter && (matches!(v.target, Target::Param(_)) || rate)) {
            continue;
        }
        let name = format!("ffi-1e300-{}", v.name);
        let m = Fmu::new(&name);
        // SAFETY: a live handle.
        assert_eq!(unsafe { fmi2SetupExperiment(m.c, 0, 0.0, 0.0, 0, 0.0) }, OK);
        assert_eq!(m.set_real(&["lean0", "tau_drive"], &[0.3, 1.0]), OK);
        assert_eq!(m.set_real(&[v.name], &[1e300]), OK);
        // SAFETY: a live handle.
        if unsafe { fmi2EnterInitializationMode(m.c) } != OK {
            // Refused by a bound: the message names the variable.
            let msgs = m.messages();
            assert!(msgs.last().is_some_and(|t| t.contains(v.name)), "{}: {msgs:?}", v.name);
            continue;
        }
        // SAFETY: a live handle.
        assert_eq!(unsafe { fmi2ExitInitializationMode(m.c) }, OK);
        let st = step_until_failure(&m, 10);
        if st == DISCARD {
            discarded += 1;
            assert_overflow_not_singularity(&m, &format!("{} = 1e300", v.name));
        } else {
            assert_eq!(st, OK, "{}: {:?}", v.name, m.messages());
        }
    }
    // 11 of them (g, m_pendulum, R, the dampings, the five rates) overflowed when written.
    assert!(discarded >= 8, "only {discarded} variables of 1e300 overflowed; the test lost its teeth");
}

#[test]
fn a_step_that_cannot_advance_time_is_an_error() {
    // Guards a regression: with startTime 1e17 and h = 1, fmi2DoStep returned OK, changed the
    // state and left the time at 1e17, so the same communication point was accepted again.
    let m = Fmu::initialized("ffi-no-progress", 1e17, |m| {
        assert_eq!(m.set_real(&["lean0"], &[0.3]), OK);
    });
    assert_eq!(m.set_real(&["tau_drive"], &[1.0]), OK);
    let (_, before) = m.get_real(&["lean", "spin_rate", "x"]);
    assert_eq!(m.do_step(1e17, 1.0), ERR);
    let msgs = m.messages();
    assert!(msgs.last().is_some_and(|t| t.contains("would not advance time")), "{msgs:?}");
    assert!(msgs.last().is_some_and(|t| t.contains("1e17")), "{msgs:?}");
    let (_, after) = m.get_real(&["lean", "spin_rate", "x"]);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&before), bits(&after), "the state is unchanged");
    assert_eq!(m.last_successful_time(), 1e17);
}

#[test]
fn a_step_of_one_ulp_of_time_still_advances() {
    // The bound of the check above: 16 s is one ulp at 1e17, so time moves.
    let m = Fmu::initialized("ffi-one-ulp", 1e17, |_| {});
    assert!(m.do_step(1e17, 16.0) <= fmi2Status_fmi2Warning, "{:?}", m.messages());
    assert_eq!(m.last_successful_time(), 1e17 + 16.0);
}

#[test]
fn every_single_byte_corruption_of_a_serialized_state_is_refused() {
    // Guards a regression: serialized state had no checksum; of 518 single-byte flips about
    // 440 were accepted.
    let m = Fmu::initialized("ffi-corrupt", 0.0, |m| {
        assert_eq!(m.set_real(&["lean0"], &[0.4]), OK);
    });
    assert_eq!(m.set_real(&["tau_drive", "tau_steer"], &[1.0, 0.2]), OK);
    assert!(m.do_step(0.0, 0.01) <= fmi2Status_fmi2Warning);
    let mut s: fmi2FMUstate = ptr::null_mut();
    // SAFETY: a live instance and a writable state variable.
    assert_eq!(unsafe { fmi2GetFMUstate(m.c, &mut s) }, OK);
    let good = m.serialize(s);
    assert!(good.len() > 400, "a state with a plant: {} bytes", good.len());
    let mut t: fmi2FMUstate = ptr::null_mut();
    assert_eq!(m.deserialize(&good, &mut t), OK, "{:?}", m.messages());
    let mut accepted = Vec::new();
    for i in 0..good.len() {
        for flip in [0x01u8, 0x80, 0xff] {
            let mut bad = good.clone();
            bad[i] ^= flip;
            let mut u: fmi2FMUstate = ptr::null_mut();
            if m.deserialize(&bad, &mut u) != ERR || !u.is_null() {
                accepted.push((i, flip));
            }
        }
    }
    assert!(accepted.is_empty(), "{} of {} corrupted states accepted: {accepted:?}", accepted.len(), 3 * good.len());
    assert!(m.messages().iter().any(|t| t.contains("CRC-32")), "the refusal says why");
    // SAFETY: live handles.
    unsafe {
        assert_eq!(fmi2FreeFMUstate(m.c, &mut s), OK);
        assert_eq!(fmi2FreeFMUstate(m.c, &mut t), OK);
    }
}

#[test]
fn messages_print_floats_compactly() {
    // Guards a regression: messages printed floats in full decimal (1e300: 301 digits).
    let m = Fmu::new("ffi-compact");
    // SAFETY: a live handle.
    assert_eq!(unsafe { fmi2SetupExperiment(m.c, 0, 0.0, 1e300, 1, -1e300) }, ERR);
    assert_eq!(m.set_real(&["tau_drive"], &[f64::INFINITY]), ERR);
    let msgs = m.messages();
    assert_eq!(msgs[0], "fmi2SetupExperiment: stopTime = -1e300 must be finite and >= startTime 1e300");
    assert_eq!(msgs[1], "fmi2SetReal: tau_drive = inf is not finite; not applied");
    // And through the plant's own errors: a parameter refused at initialisation.
    assert_eq!(m.set_real(&["R"], &[1e300]), OK);
    assert_eq!(m.set_real(&["l"], &[2e300]), OK);
    // SAFETY: a live handle.
    assert_eq!(unsafe { fmi2EnterInitializationMode(m.c) }, ERR);
    let last = m.messages().pop().unwrap();
    assert!(last.contains("= 2e300") && last.contains("R = 1e300"), "{last}");
    assert!(last.len() < 200, "{last}");
}

#[test]
fn max_step_below_the_smallest_step_names_max_step() {
    // Guards a regression: the dopri5 error for max_step < 1e-12 named `min_step`, which is
    // not an FMU variable.
    let m = Fmu::new("ffi-max-step");
    assert_eq!(m.set_real(&["max_step"], &[1e-13]), OK);
    // SAFETY: a live handle.
    unsafe {
        assert_eq!(fmi2SetupExperiment(m.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(m.c), ERR);
    }
    let last = m.messages().pop().unwrap();
    assert!(last.contains("`max_step` = 1e-13"), "{last}");
    assert!(!last.contains("min_step"), "{last}");
}
