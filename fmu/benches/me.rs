//! Model Exchange and the exact directional derivatives through the loaded
//! .so (libloading over `libspherebot_fmu.so`), each against its baseline in
//! the same run:
//!
//! * `fmi2GetDerivatives` vs the library's `QuatModel::derivative` at the same state;
//! * one `fmi2GetDirectionalDerivative` column (13 state derivatives w.r.t.
//!   one state) vs one `fmi2GetDerivatives`;
//! * the full Jacobian of the 13 state derivatives w.r.t. the 13 states and
//!   2 inputs: 15 AD columns vs central differences (30 × set states +
//!   get derivatives), through the .so; and the library's one-pass
//!   `QuatModel::jacobians` vs 30 derivative evaluations.
//!
//! Build the .so first: `cargo build --release -p spherebot-fmu`. Run:
//! `cargo bench -p spherebot-fmu --bench me`.
#![allow(unsafe_code)]

use std::ffi::CString;
use std::hint::black_box;
use std::path::PathBuf;
use std::ptr;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use fmi_sys::fmi2::*;
use spherebot_plant::chartfree::model::{from_initial, QState, QuatModel};
use spherebot_plant::names::STATES;
use spherebot_plant::{InitialConditions, Inputs, Params};

fn so() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let target = if target.is_absolute() { target } else { root.join(target) };
    target.join("release").join("libspherebot_fmu.so")
}

const N: usize = 13;

struct Me {
    _lib: libloading::Library,
    c: fmi2Component,
    set_x: fmi2SetContinuousStatesTYPE,
    get_dx: fmi2GetDerivativesTYPE,
    dd: fmi2GetDirectionalDerivativeTYPE,
    set_real: fmi2SetRealTYPE,
    nominals: fmi2GetNominalsOfContinuousStatesTYPE,
}

fn open() -> Me {
    // SAFETY: the crate's own cdylib.
    let lib = unsafe { libloading::Library::new(so()) }
        .expect("build the cdylib first: cargo build --release -p spherebot-fmu");
    macro_rules! get {
        ($n:literal, $t:ty) => {{
            // SAFETY: the FMI function of that name, signature checked in the FMU against this type.
            let s: libloading::Symbol<$t> = unsafe { lib.get(concat!($n, "\0").as_bytes()) }.expect($n);
            *s
        }};
    }
    let inst = get!("fmi2Instantiate", fmi2InstantiateTYPE).unwrap();
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: ptr::null_mut(),
    };
    let (n, g) = (CString::new("bench-me").unwrap(), CString::new(spherebot_fmu::guid()).unwrap());
    let set_real = get!("fmi2SetReal", fmi2SetRealTYPE).unwrap();
    let enter_init = get!("fmi2EnterInitializationMode", fmi2EnterInitializationModeTYPE).unwrap();
    let exit_init = get!("fmi2ExitInitializationMode", fmi2ExitInitializationModeTYPE).unwrap();
    let enter_cont = get!("fmi2EnterContinuousTimeMode", fmi2EnterContinuousTimeModeTYPE).unwrap();
    // SAFETY: valid strings and callbacks; the calls follow the ME state machine.
    let c = unsafe {
        let c = inst(n.as_ptr(), fmi2Type_fmi2ModelExchange, g.as_ptr(), ptr::null(), &cb, 0, 0);
        assert!(!c.is_null());
        let vr = [303u32];
        set_real(c, vr.as_ptr(), 1, [std::f64::consts::FRAC_PI_4].as_ptr());
        assert_eq!(enter_init(c), 0);
        assert_eq!(exit_init(c), 0);
        assert_eq!(enter_cont(c), 0);
        c
    };
    Me {
        c,
        set_x: get!("fmi2SetContinuousStates", fmi2SetContinuousStatesTYPE),
        get_dx: get!("fmi2GetDerivatives", fmi2GetDerivativesTYPE),
        dd: get!("fmi2GetDirectionalDerivative", fmi2GetDirectionalDerivativeTYPE),
        set_real: get!("fmi2SetReal", fmi2SetRealTYPE),
        nominals: get!("fmi2GetNominalsOfContinuousStates", fmi2GetNominalsOfContinuousStatesTYPE),
        _lib: lib,
    }
}

impl Me {
    fn set_x(&self, y: &[f64; N]) {
        // SAFETY: live ME instance in Continuous-Time Mode; N values.
        assert_eq!(unsafe { self.set_x.unwrap()(self.c, y.as_ptr(), N) }, 0);
    }
    fn get_dx(&self, out: &mut [f64; N]) {
        // SAFETY: as above; N places.
        unsafe { self.get_dx.unwrap()(self.c, out.as_mut_ptr(), N) };
    }
    fn nominals(&self, out: &mut [f64; N]) {
        // SAFETY: as above; N places.
        unsafe { self.nominals.unwrap()(self.c, out.as_mut_ptr(), N) };
    }
    fn column(&self, known: u32, out: &mut [f64; N]) {
        let unknown: [u32; N] = std::array::from_fn(|i| STATES[i].der_vr);
        // SAFETY: as above; arrays of the lengths passed.
        unsafe { self.dd.unwrap()(self.c, unknown.as_ptr(), N, [known].as_ptr(), 1, [1.0].as_ptr(), out.as_mut_ptr()) };
    }
}

/// The 13 × 15 Jacobian of the state derivatives, column by column through the `.so`.
fn ad_jacobian(me: &Me, knowns: &[u32], out: &mut [f64; N]) {
    for k in knowns {
        me.column(*k, black_box(out));
    }
}

/// The library's baseline for one `Dual<15>` pass: 30 evaluations of the derivative and the
/// outputs (two per state and input, as central differences take).
fn thirty_evaluations(model: &QuatModel, y: &QState, inp: Inputs) {
    for k in 0..30 {
        let mut yy = *y;
        yy[k % N] += 1e-6;
        black_box(model.derivative_and_outputs(black_box(&yy), black_box(inp)).unwrap());
    }
}

/// A figure of the interleaved rounds: its name, the calls per timing, the call.
type Figure<'a> = (&'static str, usize, Box<dyn FnMut() + 'a>);

/// Seconds per call of `f`, over `n` calls.
fn time_per_call(n: usize, f: &mut dyn FnMut()) -> f64 {
    let s = Instant::now();
    for _ in 0..n {
        f();
    }
    s.elapsed().as_secs_f64() / n as f64
}

fn bench(c: &mut Criterion) {
    let me = open();
    let model = QuatModel::new(Params::default());
    let ic = InitialConditions { lean0: 0.6, spin_rate0: 1.0, heading_rate0: 0.3, tilt0: 0.2, ..Default::default() };
    let y = from_initial(&ic);
    let inp = Inputs::new(1.0, 0.2);
    let vr_in = [0u32, 1];
    // SAFETY: live instance; two inputs.
    unsafe { me.set_real.unwrap()(me.c, vr_in.as_ptr(), 2, [inp.tau_drive, inp.tau_steer].as_ptr()) };
    me.set_x(&y);
    let mut out = [0.0; N];
    let knowns: Vec<u32> = STATES.iter().map(|s| s.vr).chain(vr_in).collect();

    let mut g = c.benchmark_group("model exchange");
    g.bench_function("fmi2GetDerivatives via .so", |b| b.iter(|| me.get_dx(black_box(&mut out))));
    g.bench_function("QuatModel::derivative", |b| b.iter(|| model.derivative(black_box(&y), black_box(inp)).unwrap()));
    g.bench_function("fmi2GetDirectionalDerivative, one column", |b| {
        b.iter(|| me.column(knowns[9], black_box(&mut out)))
    });
    g.bench_function("full Jacobian (15 columns) by AD via .so", |b| b.iter(|| ad_jacobian(&me, &knowns, &mut out)));
    g.bench_function("full Jacobian by central differences via .so", |b| {
        b.iter(|| fd_jacobian(&me, &y, &inp, &vr_in, &mut out));
    });
    g.bench_function("QuatModel::jacobians (one Dual<15> pass)", |b| {
        b.iter(|| model.jacobians(black_box(&y), inp).unwrap())
    });
    g.bench_function("30 x QuatModel::derivative_and_outputs", |b| b.iter(|| thirty_evaluations(&model, &y, inp)));
    g.finish();

    // The ratios: seven rounds, each timing every figure once in turn (so drifts in the
    // machine's load reach all of them alike); the best round of each.
    me.set_x(&y);
    let (me, model, knowns, vr_in) = (&me, &model, &knowns, &vr_in);
    let mut figures: [Figure<'_>; 9] = [
        ("fmi2GetDerivatives", 20_000, Box::new(move || me.get_dx(black_box(&mut [0.0; N])))),
        ("fmi2GetNominalsOfContinuousStates", 20_000, Box::new(move || me.nominals(black_box(&mut [0.0; N])))),
        (
            "QuatModel::derivative, inlined in the loop",
            20_000,
            Box::new(move || {
                black_box(model.derivative(black_box(&y), black_box(inp)).unwrap());
            }),
        ),
        (
            "QuatModel::derivative, called",
            20_000,
            Box::new(move || {
                black_box(derivative_call(model, black_box(&y), black_box(inp)).unwrap());
            }),
        ),
        ("one column", 20_000, Box::new(move || me.column(knowns[9], black_box(&mut [0.0; N])))),
        ("15 columns", 2_000, Box::new(move || ad_jacobian(me, knowns, &mut [0.0; N]))),
        ("central differences", 2_000, Box::new(move || fd_jacobian(me, &y, &inp, vr_in, &mut [0.0; N]))),
        (
            "jacobians",
            2_000,
            Box::new(move || {
                black_box(model.jacobians(black_box(&y), black_box(inp)).unwrap());
            }),
        ),
        ("30 evaluations", 2_000, Box::new(move || thirty_evaluations(model, &y, inp))),
    ];
    let mut best = [f64::INFINITY; 9];
    for _ in 0..7 {
        for (b, (_, n, f)) in best.iter_mut().zip(figures.iter_mut()) {
            *b = b.min(time_per_call(*n, f));
        }
    }
    let [t_dx, t_nominal, t_lib_inlined, t_lib, t_col, t_ad, t_fd, t_jac, t_30] = best;
    drop(figures);
    println!("best of 7 interleaved rounds, same run:");
    println!(
        "  fmi2GetDerivatives {:.1} ns vs QuatModel::derivative called {:.1} ns: ratio {:.3} \
         (vs the derivative inlined in the timing loop, {:.1} ns: ratio {:.3})",
        t_dx * 1e9,
        t_lib * 1e9,
        t_dx / t_lib,
        t_lib_inlined * 1e9,
        t_dx / t_lib_inlined
    );
    println!("  the boundary alone: fmi2GetNominalsOfContinuousStates (13 constants) {:.1} ns", t_nominal * 1e9);
    println!(
        "  one directional-derivative column {:.1} ns vs fmi2GetDerivatives {:.1} ns: ratio {:.3} \
         (vs QuatModel::derivative called: ratio {:.3})",
        t_col * 1e9,
        t_dx * 1e9,
        t_col / t_dx,
        t_col / t_lib
    );
    println!(
        "  full Jacobian via .so: AD (15 columns) {:.2} us vs central differences (30 x set states + \
         get derivatives) {:.2} us: ratio {:.3}",
        t_ad * 1e6,
        t_fd * 1e6,
        t_ad / t_fd
    );
    println!(
        "  library: jacobians (one Dual<15> pass) {:.2} us vs 30 derivative_and_outputs {:.2} us: ratio {:.3}",
        t_jac * 1e6,
        t_30 * 1e6,
        t_jac / t_30
    );
}

/// One derivative evaluation as a caller that is not the timing loop gets
/// it: a call the compiler may not inline into the loop (where it could keep
/// the model's parameters in registers from one iteration to the next, which
/// neither an integrator nor a master's call into the FMU can).
#[inline(never)]
fn derivative_call(
    model: &QuatModel,
    y: &[f64; N],
    inp: Inputs,
) -> Result<[f64; N], spherebot_plant::chartfree::NonFiniteState> {
    model.derivative(y, inp)
}

/// Central differences of the state derivatives w.r.t. the 13 states and 2 inputs (30 evaluations).
fn fd_jacobian(me: &Me, y: &[f64; N], inp: &Inputs, vr_in: &[u32; 2], out: &mut [f64; N]) {
    let h = 1e-6;
    for j in 0..N + 2 {
        for s in [h, -h] {
            if j < N {
                let mut yy = *y;
                yy[j] += s;
                me.set_x(&yy);
            } else {
                let mut u = [inp.tau_drive, inp.tau_steer];
                u[j - N] += s;
                // SAFETY: live instance; two inputs.
                unsafe { me.set_real.unwrap()(me.c, vr_in.as_ptr(), 2, u.as_ptr()) };
            }
            me.get_dx(out);
            black_box(&out);
        }
    }
    me.set_x(y);
    // SAFETY: live instance; two inputs.
    unsafe { me.set_real.unwrap()(me.c, vr_in.as_ptr(), 2, [inp.tau_drive, inp.tau_steer].as_ptr()) };
}

criterion_group!(benches, bench);
criterion_main!(benches);
