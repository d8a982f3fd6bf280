//! A safe FMI master for the spherebot FMU, and for FMI 2.0 Co-Simulation FMUs in general.
//!
//! - [`Fmu`] opens an `.fmu` archive or an unpacked directory and reads its
//!   [`ModelDescription`] with an XML parser;
//! - [`Library`] loads the binary and resolves every FMI 2.0 Co-Simulation
//!   function with its `fmi-sys` type ([`Fmi2Functions`]);
//! - [`fmi2::Instance`] is one instance with a safe API returning
//!   [`Error`], which carries the `fmi2Status` and the messages the FMU logged;
//!   dropping it frees the instance.
//!
//! All foreign calls are in one module (`ffi`); the rest is safe code. The
//! logger callback is a small C trampoline that formats the FMU's variadic
//! `printf`-style message and hands the text to Rust.
//!
//! Layout for what comes next (FMI 3.0, Model Exchange): the model
//! description has an [`FmiVersion`]; the interface to instantiate is an
//! [`Interface`]; new function tables and instance kinds go beside
//! [`Fmi2Functions`] and [`fmi2::Instance`].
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
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod description;
mod error;
mod ffi;
mod ffi3;
pub mod fmi2;
pub mod fmi3;
mod fmu;
pub mod me;

pub use description::{BaseType, Causality, FmiVersion, ModelDescription, Variability, Variable};
pub use error::{DescriptionError, Error, Message, Messages, Result, Status};
pub use ffi::{
    EventInfo, Fmi2Functions, Fmi2MeFunctions, Interface, Library, State, FMI2_CS_FUNCTIONS, FMI2_ME_FUNCTIONS,
    KEPT_MESSAGES,
};
pub use ffi3::{Fmi3Functions, Interface3, Library3, FMI3_FUNCTIONS};
pub use fmu::{file_uri, platform, platform3, Fmu};
