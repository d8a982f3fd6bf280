//! One fmi2DoStep and one fmi3DoStep of 1 ms through the loaded .so (the one
//! cdylib exports both function sets) versus `Plant::step(1e-3)` in the same
//! run. Build the .so first: `cargo build --release -p spherebot-fmu`
//! (`cargo bench -p spherebot-fmu` does, as the crate's own cdylib). The .so is
//! driven through the project's master, `spherebot-master`.
#![deny(unsafe_code)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use spherebot_master::fmi2::{Instance, InstanceConfig, Interface};
use spherebot_master::fmi3::{Instance3, InstanceConfig3};
use spherebot_master::{Interface3, Library, Library3};
use spherebot_plant::{Inputs, Scenario};

fn so() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let target = if target.is_absolute() { target } else { root.join(target) };
    target.join("release").join("libspherebot_fmu.so")
}

/// Setup, lean0 = pi/4, initialization, tau_drive = 1: the same start every time.
fn initialise(m: &Instance, vr_lean: &[u32], vr_in: &[u32]) {
    m.setup_experiment(None, 0.0, None).unwrap();
    m.set_real(vr_lean, &[std::f64::consts::FRAC_PI_4]).unwrap();
    m.enter_initialization_mode().unwrap();
    m.exit_initialization_mode().unwrap();
    m.set_real(vr_in, &[1.0]).unwrap();
}

/// The same start through FMI 3: lean0 = pi/4, initialization, tau_drive = 1.
fn initialise3(m: &Instance3, vr_lean: &[u32], vr_in: &[u32]) {
    m.set_float64(vr_lean, &[std::f64::consts::FRAC_PI_4]).unwrap();
    m.enter_initialization_mode(None, 0.0, None).unwrap();
    m.exit_initialization_mode().unwrap();
    m.set_float64(vr_in, &[1.0]).unwrap();
}

fn bench(c: &mut Criterion) {
    // The crate's own cdylib, driven through the project's master (`spherebot-master`).
    let lib = Library::load(so()).expect("build the cdylib first: cargo build --release -p spherebot-fmu");
    let cfg = InstanceConfig {
        name: "bench".into(),
        guid: spherebot_fmu::guid(),
        resource_uri: None,
        interface: Interface::CoSimulation,
        visible: false,
        logging_on: false,
    };
    let m = Instance::instantiate(&lib, &cfg).unwrap();
    let (vr_lean, vr_in) = ([300 + 3u32], [0u32]);
    initialise(&m, &vr_lean, &vr_in);
    let lib3 = Library3::load(so()).expect("the cdylib exports the FMI 3 functions");
    let cfg3 = InstanceConfig3 {
        name: "bench3".into(),
        token: spherebot_fmu::fmi3::instantiation_token(),
        resource_path: None,
        interface: Interface3::CoSimulation,
        visible: false,
        logging_on: false,
    };
    let m3 = Instance3::instantiate(&lib3, &cfg3).unwrap();
    initialise3(&m3, &vr_lean, &vr_in);
    let mut t3 = 0.0;
    let mut plant = Scenario::builtin("paper-fig3").unwrap().plant().unwrap();
    let inputs = Inputs::new(1.0, 0.0);
    let mut t = 0.0;
    let mut g = c.benchmark_group("one 1 ms step");
    g.bench_function("fmi2DoStep via .so", |b| {
        b.iter(|| {
            m.do_step(t, 1e-3, true).unwrap();
            t += 1e-3;
        })
    });
    g.bench_function("fmi3DoStep via .so", |b| {
        b.iter(|| {
            m3.do_step(t3, 1e-3, true).unwrap();
            t3 += 1e-3;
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
    let mut best3 = Duration::MAX;
    for _ in 0..5 {
        let mut p = Scenario::builtin("paper-fig3").unwrap().plant().unwrap();
        let tp = measure(&mut || {
            p.step(1e-3, inputs).unwrap();
        });
        // Reset and re-initialise to the same start.
        m.reset().unwrap();
        initialise(&m, &vr_lean, &vr_in);
        let mut tf = 0.0;
        let tfmu = measure(&mut || {
            let _ = m.do_step(tf, 1e-3, true);
            tf += 1e-3;
        });
        best = (best.0.min(tfmu), best.1.min(tp));
        m3.reset().unwrap();
        initialise3(&m3, &vr_lean, &vr_in);
        let mut tf3 = 0.0;
        let t3 = measure(&mut || {
            let _ = m3.do_step(tf3, 1e-3, true);
            tf3 += 1e-3;
        });
        best3 = best3.min(t3);
    }
    println!(
        "same 2000 steps of 1 ms from rest (best of 5): fmi2DoStep {:.3} us/step, Plant::step {:.3} us/step, ratio {:.3} (boundary overhead {:+.1} %)",
        best.0.as_secs_f64() / 2000.0 * 1e6,
        best.1.as_secs_f64() / 2000.0 * 1e6,
        best.0.as_secs_f64() / best.1.as_secs_f64(),
        (best.0.as_secs_f64() / best.1.as_secs_f64() - 1.0) * 100.0
    );
    println!(
        "same 2000 steps of 1 ms from rest (best of 5): fmi3DoStep {:.3} us/step, Plant::step {:.3} us/step, ratio {:.3} (boundary overhead {:+.1} %)",
        best3.as_secs_f64() / 2000.0 * 1e6,
        best.1.as_secs_f64() / 2000.0 * 1e6,
        best3.as_secs_f64() / best.1.as_secs_f64(),
        (best3.as_secs_f64() / best.1.as_secs_f64() - 1.0) * 100.0
    );
    // The instances are freed when `m` and `m3` drop.
}

criterion_group!(benches, bench);
criterion_main!(benches);
