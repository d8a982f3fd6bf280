#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod cdr;
pub mod error;
pub mod idl;
pub mod mapping;
pub mod msgs;
pub mod node;
pub mod record;
pub mod rmw_zenoh;
pub mod urdf;

pub use cdr::Message;
pub use error::{CdrError, CommandError, IdlError, MappingError, RecordError};
pub use idl::{Registry, TypeHash};
pub use mapping::{Frames, PlantSample};
pub use node::{serve_ros2, Ros2Error, Ros2Options};
pub use record::Recorder;
