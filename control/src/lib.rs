#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod controller;
pub mod estimator;
pub mod math;
pub mod run;
pub mod sensors;

pub use controller::{parse_waypoints, ControlConfig, Controller, WaypointError};
pub use estimator::{Estimate, Estimator, EstimatorGains, InitialPose};
pub use run::{run_waypoints, ClosedLoopReport, InProcess, RunConfig, RunError, SensedStepper};
pub use sensors::{imu_encoder_from_plant, Fix, FixClock, ImuEncoder, Sensors};
