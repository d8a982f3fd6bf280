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
pub use run::{run_waypoints, ClosedLoopReport, Reading, RunConfig, RunError};
pub use sensors::{Fix, FixClock, ImuEncoder, Sensors};
