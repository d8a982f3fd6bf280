#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod bindings;
pub mod client;
pub mod core;
pub mod ipc;
pub mod msg;
pub mod serve;
pub mod zenoh_bus;

pub use client::{Client, ClientError, ConnectOptions, State};
pub use core::PlantServer;
pub use msg::{Command, Kind, StateMsg, Status, COMMAND_SIZE, FORMAT_VERSION, STATE_SIZE};
pub use serve::{serve, Clock, ServeControl, ServeOptions, Transport};
pub use zenoh_bus::{ZenohMode, ZenohOptions};
