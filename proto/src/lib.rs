//! The spherebot wire protocol, without any transport.
//!
//! - [`msg`]: the fixed-layout messages (`#[repr(C)]`, explicit padding,
//!   little-endian), their layout tables and their codec;
//! - [`bindings`]: the C header and the Python module, generated from those tables;
//! - [`core`]: the sans-IO plant server, one robot, and its realtime clock;
//! - [`fleet`]: the sans-IO fleet server;
//! - [`bounds`]: the request queue capacities and stream depths the transports keep;
//! - `rules` (private): what both servers check and answer (header, session and sequence, fields, budget).
//!
//! Nothing here opens a socket, reads a clock, draws a random number or
//! starts a thread: the caller passes every message, every instant and every
//! id in, and gives the thread pool a fleet steps on ([`FleetServer::on`]).
//! The transports (`spherebot-bus`) only move the bytes. The protocol is
//! described in `docs/protocol.md`.
#![warn(missing_docs)]
#![deny(unsafe_code)]

pub mod bindings;
pub mod bounds;
pub mod msg;

pub mod core;
pub mod fleet;
mod rules;

pub use crate::core::{Clock, PlantServer};
pub use fleet::FleetServer;
pub use msg::{Command, Kind, StateMsg, Status, WireMessage, COMMAND_SIZE, FORMAT_VERSION, STATE_SIZE};
pub use rules::step_status;
