//! Layer 5 (its base): which transport, and how to open its two sides. The
//! serve loop and the client take their transport from here; a new
//! transport is one module at layer 4 plus one variant here.

use std::time::Duration;

use crate::ipc::{IpcController, IpcFleetController, IpcPlantSide};
use crate::transport::{ControllerTransport, FleetControllerTransport, PlantSide, TransportError};
use crate::zenoh_bus::{ZenohController, ZenohFleetController, ZenohOptions, ZenohPlantSide};

/// Which bus.
#[derive(Debug, Clone, PartialEq)]
pub enum Transport {
    /// iceoryx2 shared memory (same host).
    Iceoryx2 {
        /// `global.prefix` override (tests), else the global config's.
        prefix: Option<String>,
        /// Poll instead of waiting on events.
        spin: bool,
    },
    /// Zenoh.
    Zenoh(ZenohOptions),
}

impl Transport {
    /// The plant side of this transport (opens the Zenoh session).
    pub fn plant_side(&self) -> Result<Box<dyn PlantSide>, TransportError> {
        Ok(match self {
            Transport::Iceoryx2 { prefix, spin } => Box::new(IpcPlantSide::new(prefix.as_deref(), *spin)?),
            Transport::Zenoh(z) => Box::new(ZenohPlantSide::new(z)?),
        })
    }

    /// The controller side for robot `robot`, controller id `client`; waits
    /// at most `timeout` for the plant where the transport can tell (Zenoh).
    pub fn connect(
        &self,
        robot: &str,
        client: u64,
        timeout: Duration,
    ) -> Result<Box<dyn ControllerTransport>, TransportError> {
        Ok(match self {
            Transport::Iceoryx2 { prefix, spin } => {
                Box::new(IpcController::connect(robot, prefix.as_deref(), *spin, client)?)
            }
            Transport::Zenoh(z) => Box::new(ZenohController::connect(z, robot, client, timeout)?),
        })
    }

    /// The controller side for fleet `fleet`, controller id `client` (as [`Transport::connect`]).
    pub fn connect_fleet(
        &self,
        fleet: &str,
        client: u64,
        timeout: Duration,
    ) -> Result<Box<dyn FleetControllerTransport>, TransportError> {
        Ok(match self {
            Transport::Iceoryx2 { prefix, spin } => {
                Box::new(IpcFleetController::connect(fleet, prefix.as_deref(), *spin, client)?)
            }
            Transport::Zenoh(z) => Box::new(ZenohFleetController::connect(z, fleet, client, timeout)?),
        })
    }
}
