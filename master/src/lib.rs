//! A safe FMI master for the spherebot FMU, and for FMI 2.0 and FMI 3.0 FMUs in general:
//! Co-Simulation and Model Exchange.
//!
//! - [`Fmu`] opens an `.fmu` archive or an unpacked directory and reads its
//!   [`ModelDescription`] with an XML parser (FMI 2.0 and 3.0: the version
//!   decides the platform folder, `binaries/linux64` or `binaries/x86_64-linux`);
//! - FMI 2.0: [`Library`] loads the binary and resolves the 34 Co-Simulation
//!   functions ([`Fmi2Functions`]) and, when present, the 10 Model Exchange
//!   ones ([`Fmi2MeFunctions`]); [`fmi2::Instance`] is one instance of either
//!   interface with a safe API;
//! - FMI 3.0: [`Library3`] resolves all 75 functions ([`Fmi3Functions`]);
//!   [`fmi3::Instance3`] is one Co-Simulation or Model Exchange instance;
//! - [`me`] integrates a Model Exchange instance (FMI 2 or 3) with the plant's
//!   adaptive Dormand–Prince 5(4), with step events, time events and the
//!   event iteration.
//!
//! Every call returns [`Error`] for a status other than OK or Warning,
//! carrying the status and the messages the FMU logged during the call;
//! dropping an instance frees it. All foreign calls are in two modules
//! (`ffi` for FMI 2 and the calls whose C signature both versions share,
//! `ffi3` for the rest of FMI 3); the rest is safe code, and what the two
//! instance types share is written once (`instance`). FMI 2's logger
//! callback is variadic, so it is a small C trampoline that formats the
//! `printf`-style message and hands the text to Rust; FMI 3's is a plain Rust
//! `extern "C"` function.
//!
//! ```no_run
//! let fmu = spherebot_master::Fmu::open("target/fmu/SphericalRobot.fmu")?;
//! let m = fmu.instantiate_co_simulation("demo")?;
//! m.setup_experiment(None, 0.0, None)?;
//! m.enter_initialization_mode()?;
//! m.exit_initialization_mode()?;
//! m.set_real_by_name(&["tau_drive"], &[1.0])?;
//! m.do_step(0.0, 0.01, true)?;
//! println!("x = {}", m.get_real_by_name(&["x"])?[0]);
//! # Ok::<(), spherebot_master::Error>(())
//! ```
//!
//! Model Exchange, FMI 3.0:
//!
//! ```no_run
//! use spherebot_master::{me::MeDriver, Fmu, Interface3};
//! use spherebot_plant::chartfree::Dopri5;
//! let fmu = Fmu::open("target/fmu/SphericalRobot-fmi3.fmu")?;
//! let m = fmu.instantiate3(&fmu.config3("demo", Interface3::ModelExchange))?;
//! m.enter_initialization_mode(None, 0.0, None)?;
//! m.exit_initialization_mode()?;
//! let md = fmu.description();
//! let mut d = MeDriver::start(&m, md.continuous_states.len(), 0, true, Dopri5::default(), 0.0)?;
//! d.advance_to(1.0)?;
//! println!("{} derivative calls", d.stats().derivative_calls);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod description;
mod error;
mod ffi;
mod ffi3;
pub mod fmi2;
pub mod fmi3;
mod fmu;
mod instance;
pub mod me;
pub mod stepper;

pub use description::{BaseType, Causality, FmiVersion, ModelDescription, Variability, Variable};
pub use error::{DescriptionError, Error, Message, Messages, Result, Status};
pub use ffi::{
    EventInfo, Fmi2Functions, Fmi2MeFunctions, Interface, Library, State, FMI2_CS_FUNCTIONS, FMI2_ME_FUNCTIONS,
    KEPT_MESSAGES,
};
pub use ffi3::{Fmi3Functions, Interface3, Library3, FMI3_FUNCTIONS};
pub use fmu::{file_uri, platform, platform3, Fmu};
