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

/// Calls `$then!` with the 75 functions of `fmi3Functions.h` (FMI 3.0.2), all
/// exported by the FMU's library, in the header's order (`name: TYPE`, the
/// type of fmi-sys's binding): the one list behind [`fmi3::EXPORTED_FUNCTIONS`]
/// and the check of the exported functions' signatures.
macro_rules! fmi3_functions {
    ($then:ident) => {
        $then! {
            /// The 75 functions of `fmi3Functions.h` (FMI 3.0.2), all exported by the
            /// FMU's library, in the header's order.
            [75]
            fmi3GetVersion: fmi3GetVersionTYPE,
            fmi3SetDebugLogging: fmi3SetDebugLoggingTYPE,
            fmi3InstantiateModelExchange: fmi3InstantiateModelExchangeTYPE,
            fmi3InstantiateCoSimulation: fmi3InstantiateCoSimulationTYPE,
            fmi3InstantiateScheduledExecution: fmi3InstantiateScheduledExecutionTYPE,
            fmi3FreeInstance: fmi3FreeInstanceTYPE,
            fmi3EnterInitializationMode: fmi3EnterInitializationModeTYPE,
            fmi3ExitInitializationMode: fmi3ExitInitializationModeTYPE,
            fmi3EnterEventMode: fmi3EnterEventModeTYPE,
            fmi3Terminate: fmi3TerminateTYPE,
            fmi3Reset: fmi3ResetTYPE,
            fmi3GetFloat32: fmi3GetFloat32TYPE,
            fmi3GetFloat64: fmi3GetFloat64TYPE,
            fmi3GetInt8: fmi3GetInt8TYPE,
            fmi3GetUInt8: fmi3GetUInt8TYPE,
            fmi3GetInt16: fmi3GetInt16TYPE,
            fmi3GetUInt16: fmi3GetUInt16TYPE,
            fmi3GetInt32: fmi3GetInt32TYPE,
            fmi3GetUInt32: fmi3GetUInt32TYPE,
            fmi3GetInt64: fmi3GetInt64TYPE,
            fmi3GetUInt64: fmi3GetUInt64TYPE,
            fmi3GetBoolean: fmi3GetBooleanTYPE,
            fmi3GetString: fmi3GetStringTYPE,
            fmi3GetBinary: fmi3GetBinaryTYPE,
            fmi3GetClock: fmi3GetClockTYPE,
            fmi3SetFloat32: fmi3SetFloat32TYPE,
            fmi3SetFloat64: fmi3SetFloat64TYPE,
            fmi3SetInt8: fmi3SetInt8TYPE,
            fmi3SetUInt8: fmi3SetUInt8TYPE,
            fmi3SetInt16: fmi3SetInt16TYPE,
            fmi3SetUInt16: fmi3SetUInt16TYPE,
            fmi3SetInt32: fmi3SetInt32TYPE,
            fmi3SetUInt32: fmi3SetUInt32TYPE,
            fmi3SetInt64: fmi3SetInt64TYPE,
            fmi3SetUInt64: fmi3SetUInt64TYPE,
            fmi3SetBoolean: fmi3SetBooleanTYPE,
            fmi3SetString: fmi3SetStringTYPE,
            fmi3SetBinary: fmi3SetBinaryTYPE,
            fmi3SetClock: fmi3SetClockTYPE,
            fmi3GetNumberOfVariableDependencies: fmi3GetNumberOfVariableDependenciesTYPE,
            fmi3GetVariableDependencies: fmi3GetVariableDependenciesTYPE,
            fmi3GetFMUState: fmi3GetFMUStateTYPE,
            fmi3SetFMUState: fmi3SetFMUStateTYPE,
            fmi3FreeFMUState: fmi3FreeFMUStateTYPE,
            fmi3SerializedFMUStateSize: fmi3SerializedFMUStateSizeTYPE,
            fmi3SerializeFMUState: fmi3SerializeFMUStateTYPE,
            fmi3DeserializeFMUState: fmi3DeserializeFMUStateTYPE,
            fmi3GetDirectionalDerivative: fmi3GetDirectionalDerivativeTYPE,
            fmi3GetAdjointDerivative: fmi3GetAdjointDerivativeTYPE,
            fmi3EnterConfigurationMode: fmi3EnterConfigurationModeTYPE,
            fmi3ExitConfigurationMode: fmi3ExitConfigurationModeTYPE,
            fmi3GetIntervalDecimal: fmi3GetIntervalDecimalTYPE,
            fmi3GetIntervalFraction: fmi3GetIntervalFractionTYPE,
            fmi3GetShiftDecimal: fmi3GetShiftDecimalTYPE,
            fmi3GetShiftFraction: fmi3GetShiftFractionTYPE,
            fmi3SetIntervalDecimal: fmi3SetIntervalDecimalTYPE,
            fmi3SetIntervalFraction: fmi3SetIntervalFractionTYPE,
            fmi3SetShiftDecimal: fmi3SetShiftDecimalTYPE,
            fmi3SetShiftFraction: fmi3SetShiftFractionTYPE,
            fmi3EvaluateDiscreteStates: fmi3EvaluateDiscreteStatesTYPE,
            fmi3UpdateDiscreteStates: fmi3UpdateDiscreteStatesTYPE,
            fmi3EnterContinuousTimeMode: fmi3EnterContinuousTimeModeTYPE,
            fmi3CompletedIntegratorStep: fmi3CompletedIntegratorStepTYPE,
            fmi3SetTime: fmi3SetTimeTYPE,
            fmi3SetContinuousStates: fmi3SetContinuousStatesTYPE,
            fmi3GetContinuousStateDerivatives: fmi3GetContinuousStateDerivativesTYPE,
            fmi3GetEventIndicators: fmi3GetEventIndicatorsTYPE,
            fmi3GetContinuousStates: fmi3GetContinuousStatesTYPE,
            fmi3GetNominalsOfContinuousStates: fmi3GetNominalsOfContinuousStatesTYPE,
            fmi3GetNumberOfEventIndicators: fmi3GetNumberOfEventIndicatorsTYPE,
            fmi3GetNumberOfContinuousStates: fmi3GetNumberOfContinuousStatesTYPE,
            fmi3EnterStepMode: fmi3EnterStepModeTYPE,
            fmi3GetOutputDerivatives: fmi3GetOutputDerivativesTYPE,
            fmi3DoStep: fmi3DoStepTYPE,
            fmi3ActivateModelPartition: fmi3ActivateModelPartitionTYPE,
        }
    };
}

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
