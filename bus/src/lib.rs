#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![deny(unsafe_code)]

// Layers (each module imports only from layers below it):
// 1, 2 spherebot-proto: the wire format, the sans-IO servers (re-exported here)
// 3 transport: the transport interface and its error; id: session and client ids
// 4 ipc, zenoh_bus: the transports, which only move messages
// 5 select (which transport), serve (one serve loop, one spawner), client (one client)
pub use spherebot_proto::{bindings, bounds, core, fleet, msg};

pub mod id;
pub mod transport;

pub mod ipc;
pub mod zenoh_bus;

pub mod client;
pub mod fleet_client;
pub mod select;
pub mod serve;

pub use client::{BusStepper, Client, ClientError, ConnectOptions, State};
pub use fleet_client::FleetClient;
pub use id::random_id;
pub use msg::{Command, Kind, StateMsg, Status, COMMAND_SIZE, FORMAT_VERSION, STATE_SIZE};
pub use select::Transport;
pub use serve::{serve, serve_fleet, ServeControl, ServeEvent, ServeOptions};
pub use spherebot_proto::{Clock, FleetServer, PlantServer};
pub use transport::{PeerEvent, TransportError};
pub use zenoh_bus::{ZenohMode, ZenohOptions};
