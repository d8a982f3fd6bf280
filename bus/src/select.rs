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

    /// The controller side `C` (a robot's `dyn ControllerTransport`, a
    /// fleet's `dyn FleetControllerTransport`) of robot or fleet `name`,
    /// controller id `client`; waits at most `timeout` for the plant where
    /// the transport can tell (Zenoh).
    pub fn connect<C: Controller + ?Sized>(
        &self,
        name: &str,
        client: u64,
        timeout: Duration,
    ) -> Result<Box<C>, TransportError> {
        match self {
            Transport::Iceoryx2 { prefix, spin } => C::iceoryx2(name, prefix.as_deref(), *spin, client),
            Transport::Zenoh(z) => C::zenoh(z, name, client, timeout),
        }
    }
}

/// A controller side that [`Transport::connect`] opens on either bus.
pub trait Controller {
    /// Over iceoryx2 (see [`IpcController::connect`]).
    fn iceoryx2(name: &str, prefix: Option<&str>, spin: bool, client: u64) -> Result<Box<Self>, TransportError>;
    /// Over Zenoh (see [`ZenohController::connect`]).
    fn zenoh(z: &ZenohOptions, name: &str, client: u64, timeout: Duration) -> Result<Box<Self>, TransportError>;
}

impl Controller for dyn ControllerTransport {
    fn iceoryx2(robot: &str, prefix: Option<&str>, spin: bool, client: u64) -> Result<Box<Self>, TransportError> {
        Ok(Box::new(IpcController::connect(robot, prefix, spin, client)?))
    }
    fn zenoh(z: &ZenohOptions, robot: &str, client: u64, timeout: Duration) -> Result<Box<Self>, TransportError> {
        Ok(Box::new(ZenohController::connect(z, robot, client, timeout)?))
    }
}

impl Controller for dyn FleetControllerTransport {
    fn iceoryx2(fleet: &str, prefix: Option<&str>, spin: bool, client: u64) -> Result<Box<Self>, TransportError> {
        Ok(Box::new(IpcFleetController::connect(fleet, prefix, spin, client)?))
    }
    fn zenoh(z: &ZenohOptions, fleet: &str, client: u64, timeout: Duration) -> Result<Box<Self>, TransportError> {
        Ok(Box::new(ZenohFleetController::connect(z, fleet, client, timeout)?))
    }
}
