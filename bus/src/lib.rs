#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![deny(unsafe_code)]

// Layers (each module imports only from layers below it; see README "Layers"):
// 1 msg: the wire format (bindings: its C and Python views, generated)
// 2 core: the sans-IO plant server and its clock; fleet: the sans-IO fleet server
// 3 transport: the transport interface and its error
// 4 ipc, zenoh_bus: the transports, which only move messages
// 5 select (which transport), serve (one serve loop, one spawner), client (one client)
pub mod bindings;
pub mod msg;

pub mod core;
pub mod fleet;

pub mod transport;

pub mod ipc;
pub mod zenoh_bus;

pub mod client;
pub mod fleet_client;
pub mod ros2_node;
pub mod select;
pub mod serve;

pub use client::{Client, ClientError, ConnectOptions, State};
pub use core::{Clock, PlantServer};
pub use fleet::FleetServer;
pub use fleet_client::FleetClient;
pub use msg::{Command, Kind, StateMsg, Status, COMMAND_SIZE, FORMAT_VERSION, STATE_SIZE};
pub use ros2_node::{serve_ros2, Ros2Error, Ros2Options};
pub use select::Transport;
pub use serve::{serve, serve_fleet, ServeControl, ServeEvent, ServeOptions};
pub use transport::{PeerEvent, TransportError};
pub use zenoh_bus::{ZenohMode, ZenohOptions};
