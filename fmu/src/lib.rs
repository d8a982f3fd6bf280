//! FMI 2.0 Co-Simulation and Model Exchange FMU of the spherical-robot plant
//! (model identifier `SphericalRobot`).
//!
//! * [`vars`]: the one table of variables; the model description XML, the
//!   GUID and the binary's value-reference lookup all come from it.
//! * [`instance`]: the FMI state machine (a mask of legal states per
//!   function) and the instance logic over [`spherebot_plant::Plant`], safe Rust.
//! * [`error`]: [`FmuError`], every failure of an FMI call, with the one
//!   mapping to `fmi2Status` ([`FmuError::status`]).
//! * [`state_bytes`]: the versioned, checksummed serialized FMU state.
//! * `ffi`: every `extern "C"` symbol (the 44 FMI 2.0 common, CS and ME
//!   functions), each inside `catch_unwind`, over a registry of issued
//!   handles. The only module allowed `unsafe`.
#![warn(missing_docs)]
#![deny(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks, clippy::missing_safety_doc)]

pub mod error;
#[allow(non_snake_case, unsafe_code)]
mod ffi;
pub mod instance;
pub mod state_bytes;
pub mod vars;

pub use error::FmuError;
pub use vars::{guid, model_description_xml, MODEL_IDENTIFIER};

/// The 44 functions this FMU exports, as a master looks them up (25 common,
/// 9 Co-Simulation, 10 Model Exchange).
pub const EXPORTED_FUNCTIONS: [&str; 44] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
];
