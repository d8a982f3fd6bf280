//! FMI 2.0 Co-Simulation and Model Exchange FMU of the spherical-robot plant
//! (model identifier `SphericalRobot`).
//!
//! * [`vars`]: the one table of variables; the model description XML, the
//!   GUID and the binary's value-reference lookup all come from it.
//! * [`instance`]: the FMI state machine (a mask of legal states per
//!   function) and the instance logic over [`spherebot_plant::Plant`], safe Rust.
//! * [`state`]: the FMU's state ([`state::Core`]) and the FMI status, modes,
//!   interfaces and log categories; a leaf the other modules build on.
//! * [`error`]: [`FmuError`], every failure of an FMI call, with the one
//!   mapping to `fmi2Status` ([`FmuError::status`]).
//! * [`state_bytes`]: the versioned, checksummed serialized FMU state.
//! * `ffi`: every `extern "C"` symbol (the 44 FMI 2.0 common, CS and ME
//!   functions), each inside `catch_unwind`, over a registry of issued
//!   handles. The only module allowed `unsafe`.
//! * [`fmi3`]: the FMI 3.0 layer beside it (`SphericalRobot-fmi3.fmu`): its
//!   state table, instantiation token and model description; its 75
//!   `extern "C"` functions live in `fmi3/ffi.rs`, a child of `ffi`, over the
//!   same registry and the same [`instance::Instance`]. One library exports
//!   both versions' functions and is packaged in both archives.
#![warn(missing_docs)]
#![deny(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks, clippy::missing_safety_doc)]

pub mod error;
#[allow(non_snake_case, unsafe_code)]
mod ffi;
pub mod fmi3;
pub mod instance;
pub mod state;
pub mod state_bytes;
pub mod vars;

pub use error::FmuError;
pub use vars::{guid, model_description_xml, MODEL_IDENTIFIER};

pub use ffi::EXPORTED_FUNCTIONS;

/// Every symbol the library exports: the FMI 2.0 functions
/// ([`EXPORTED_FUNCTIONS`]) and the 75 FMI 3.0 functions
/// ([`fmi3::EXPORTED_FUNCTIONS`]). The one library is packaged in both
/// archives, `SphericalRobot.fmu` and `SphericalRobot-fmi3.fmu`.
pub fn exported_symbols() -> Vec<&'static str> {
    EXPORTED_FUNCTIONS.iter().chain(fmi3::EXPORTED_FUNCTIONS.iter()).copied().collect()
}
