//! One fmi2DoStep of 1 ms through the loaded .so versus `Plant::step(1e-3)`
//! in the same run. Build the .so first: `cargo build --release -p spherebot-fmu`
//! (`cargo bench -p spherebot-fmu` does, as the crate's own cdylib).

use std::ffi::CString;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use fmi_sys::fmi2::*;
use spherebot_plant::{Inputs, Scenario};

fn so() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let target = if target.is_absolute() { target } else { root.join(target) };
    target.join("release").join("libspherebot_fmu.so")
}

fn bench(c: &mut Criterion) {
    // SAFETY: loading the FMU's own library.
    let lib =
        unsafe { Fmi2Binding::new(so()) }.expect("build the cdylib first: cargo build --release -p spherebot-fmu");
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let name = CString::new("bench").unwrap();
    let guid = CString::new(spherebot_fmu::guid()).unwrap();
    let lean = [std::f64::consts::FRAC_PI_4];
    let (vr_lean, vr_in) = ([300 + 3u32], [0u32]);
    let comp;
    // SAFETY: valid strings and callbacks; the component is used only in this function.
    unsafe {
        comp = lib.fmi2Instantiate.as_ref().unwrap()(
            name.as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(!comp.is_null());
        lib.fmi2SetupExperiment.as_ref().unwrap()(comp, 0, 0.0, 0.0, 0, 0.0);
        assert_eq!(lib.fmi2SetReal.as_ref().unwrap()(comp, vr_lean.as_ptr(), 1, lean.as_ptr()), 0);
        lib.fmi2EnterInitializationMode.as_ref().unwrap()(comp);
        lib.fmi2ExitInitializationMode.as_ref().unwrap()(comp);
        assert_eq!(lib.fmi2SetReal.as_ref().unwrap()(comp, vr_in.as_ptr(), 1, [1.0].as_ptr()), 0);
    }
    let do_step = *lib.fmi2DoStep.as_ref().unwrap();
    let mut plant = Scenario::builtin("paper-fig3").unwrap().plant().unwrap();
    let inputs = Inputs::new(1.0, 0.0);
    let mut t = 0.0;
    let mut g = c.benchmark_group("one 1 ms step");
    g.bench_function("fmi2DoStep via .so", |b| {
        b.iter(|| {
            // SAFETY: live component.
            let st = unsafe { do_step(comp, t, 1e-3, 1) };
            assert!(st <= 1);
            t += 1e-3;
        })
    });
    g.bench_function("Plant::step", |b| b.iter(|| plant.step(1e-3, inputs).unwrap()));
    g.finish();

    // The ratio, measured over the same trajectory segment (fresh instances, 2000 steps each).
    let measure = |f: &mut dyn FnMut()| {
        let s = Instant::now();
        for _ in 0..2000 {
            f();
        }
        s.elapsed()
    };
    let mut best = (Duration::MAX, Duration::MAX);
    for _ in 0..5 {
        let mut p = Scenario::builtin("paper-fig3").unwrap().plant().unwrap();
        let tp = measure(&mut || {
            p.step(1e-3, inputs).unwrap();
        });
        // SAFETY: live component; Reset and re-initialise it to the same start.
        unsafe {
            lib.fmi2Reset.as_ref().unwrap()(comp);
            lib.fmi2SetupExperiment.as_ref().unwrap()(comp, 0, 0.0, 0.0, 0, 0.0);
            lib.fmi2SetReal.as_ref().unwrap()(comp, vr_lean.as_ptr(), 1, lean.as_ptr());
            lib.fmi2EnterInitializationMode.as_ref().unwrap()(comp);
            lib.fmi2ExitInitializationMode.as_ref().unwrap()(comp);
            lib.fmi2SetReal.as_ref().unwrap()(comp, vr_in.as_ptr(), 1, [1.0].as_ptr());
        }
        let mut tf = 0.0;
        let tfmu = measure(&mut || {
            // SAFETY: live component.
            unsafe { do_step(comp, tf, 1e-3, 1) };
            tf += 1e-3;
        });
        best = (best.0.min(tfmu), best.1.min(tp));
    }
    println!(
        "same 2000 steps of 1 ms from rest (best of 5): fmi2DoStep {:.3} us/step, Plant::step {:.3} us/step, ratio {:.3} (boundary overhead {:+.1} %)",
        best.0.as_secs_f64() / 2000.0 * 1e6,
        best.1.as_secs_f64() / 2000.0 * 1e6,
        best.0.as_secs_f64() / best.1.as_secs_f64(),
        (best.0.as_secs_f64() / best.1.as_secs_f64() - 1.0) * 100.0
    );
    // SAFETY: freed once.
    unsafe { lib.fmi2FreeInstance.as_ref().unwrap()(comp) };
}

criterion_group!(benches, bench);
criterion_main!(benches);
