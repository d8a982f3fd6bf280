//! Layer 3: the transport interface. A transport only moves messages: the
//! plant side ([`PlantTransport`]) receives commands, sends exactly one reply
//! per command, publishes realtime states and reports peer events; the
//! controller side ([`ControllerTransport`]) sends commands and receives the
//! states meant for it. The serve loop and the client (layer 5) are written
//! once against these traits; iceoryx2 and Zenoh (layer 4) implement them,
//! and another transport is one more implementation.

use std::time::Duration;

use crate::fleet::FleetHandler;
use crate::msg::{
    Command, DecodeError, FleetCommand, FleetDecodeError, FleetStateMsg, RobotInput, RobotStateMsg, StateMsg,
};

/// Any underlying error (of iceoryx2, Zenoh, the OS).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a transport failed.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// An operation of the underlying bus failed.
    #[error("{transport}: {op} failed")]
    Bus {
        /// The transport (`iceoryx2`, `zenoh`).
        transport: &'static str,
        /// What was being done (`open service spherebot/r1/command`, `send`, …).
        op: String,
        /// The bus library's error.
        #[source]
        source: BoxError,
    },
    /// A message from the other side could not be read.
    #[error("{transport}: undecodable {what}")]
    Decode {
        /// The transport.
        transport: &'static str,
        /// Which message.
        what: &'static str,
        /// Why.
        #[source]
        source: DecodeError,
    },
    /// No plant appeared on the bus in time (Zenoh waits for its liveliness token).
    #[error("no plant `{robot}` appeared within {secs} s")]
    NoPlant {
        /// Robot name.
        robot: String,
        /// How long it waited, s.
        secs: f64,
    },
    /// A robot thread could not be started.
    #[error("could not start the thread of robot `{robot}`")]
    Spawn {
        /// Robot name.
        robot: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A fleet message from the other side could not be read.
    #[error("{transport}: undecodable fleet {what}")]
    FleetDecode {
        /// The transport.
        transport: &'static str,
        /// Which message.
        what: &'static str,
        /// Why.
        #[source]
        source: FleetDecodeError,
    },
    /// A robot thread panicked (a bug).
    #[error("the thread of robot `{0}` panicked")]
    Panicked(String),
    /// The plant's request queue is full: the command was not delivered and
    /// nothing was overwritten (iceoryx2: the subscriber's buffer for this
    /// controller holds `capacity` commands, none taken yet). Nothing was
    /// done; send again later (the client does, every `resend`).
    #[error("{transport}: the plant's request queue is full ({capacity} commands); not delivered")]
    Busy {
        /// The transport.
        transport: &'static str,
        /// The queue's capacity.
        capacity: usize,
    },
}

impl TransportError {
    /// A bus library error, as a closure for `map_err`.
    pub fn bus<E>(transport: &'static str, op: impl Into<String>) -> impl FnOnce(E) -> TransportError
    where
        E: Into<BoxError>,
    {
        let op = op.into();
        move |e| TransportError::Bus { transport, op, source: e.into() }
    }
}

/// A command as it arrived.
// The typed command is kept inline: boxing it would allocate on every
// command of the lockstep hot path.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// A typed command (iceoryx2 delivers the structure itself).
    Command(Command),
    /// Raw bytes, to be decoded by the server loop ([`Command::decode`]);
    /// bytes that are no command get a `Malformed` reply.
    Bytes(Vec<u8>),
}

/// Something a plant transport noticed about its peers or its process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PeerEvent {
    /// Controllers connected (`who`: a name, where the transport knows one).
    Connected {
        /// How many.
        count: u64,
        /// Who, if known (a Zenoh liveliness key).
        who: Option<String>,
    },
    /// Controllers left cleanly.
    Left {
        /// How many.
        count: u64,
        /// Who, if known.
        who: Option<String>,
    },
    /// Controllers died; their resources were cleaned up.
    Died {
        /// How many.
        count: u64,
    },
    /// Dead nodes (crashed peer processes) were cleaned up.
    CleanedUp {
        /// How many nodes.
        nodes: u64,
    },
    /// The process was asked to terminate (SIGINT/SIGTERM seen by the bus library).
    TerminationRequested,
}

/// The plant side of one robot on one transport.
///
/// Contract: every request that [`PlantTransport::recv`] returns gets exactly
/// one [`PlantTransport::reply`] before the next `recv`.
pub trait PlantTransport {
    /// The next command, waiting at most `timeout`; peer events seen while
    /// waiting go to `events`. `None` when nothing came.
    fn recv(&mut self, timeout: Duration, events: &mut dyn FnMut(PeerEvent))
        -> Result<Option<Request>, TransportError>;
    /// Answer the request last received.
    fn reply(&mut self, state: &StateMsg) -> Result<(), TransportError>;
    /// Publish a state that answers no command (realtime clock).
    fn publish(&mut self, state: &StateMsg) -> Result<(), TransportError>;
    /// The session id of the plant this transport serves (called once, before
    /// the first `recv`): a transport that answers a full queue by itself
    /// ([`crate::core::busy_reply`], Zenoh) puts it in those replies.
    fn serving(&mut self, _session: u64) {}
}

/// The body a [`PlantSide`] runs with a robot's open plant transport.
pub type PlantBody<'a> = &'a mut dyn FnMut(&mut dyn PlantTransport) -> Result<(), TransportError>;

/// Opens the plant side of robots on one transport (shared by the robot
/// threads of one serve call).
pub trait PlantSide: Send + Sync {
    /// Open robot `robot`'s plant side on the calling thread, run `body`
    /// with it, and close it (the transport's ports may borrow each other,
    /// so they live on this call's stack).
    fn run(&self, robot: &str, body: PlantBody<'_>) -> Result<(), TransportError>;
    /// Open fleet `fleet`'s plant side on the calling thread, run `body` with it, and close it.
    fn run_fleet(&self, fleet: &str, body: FleetBody<'_>) -> Result<(), TransportError>;
}

/// The plant side of one fleet on one transport: one command in, one reply out.
pub trait FleetPlantTransport {
    /// Wait at most `timeout` for the next fleet command and answer it
    /// through `handler` (the header, then its entries written straight into
    /// the outgoing message). `Ok(true)` when a command was answered; peer
    /// events seen while waiting go to `events`.
    fn serve_one(
        &mut self,
        timeout: Duration,
        events: &mut dyn FnMut(PeerEvent),
        handler: &mut dyn FleetHandler,
    ) -> Result<bool, TransportError>;
}

/// The body a [`PlantSide`] runs with a fleet's open plant transport.
pub type FleetBody<'a> = &'a mut dyn FnMut(&mut dyn FleetPlantTransport) -> Result<(), TransportError>;

/// The controller side of one fleet on one transport.
pub trait FleetControllerTransport {
    /// Send one fleet command with its entries (`cmd.count` is set to `entries.len()`).
    fn send(&mut self, cmd: &FleetCommand, entries: &[RobotInput]) -> Result<(), TransportError>;
    /// The next fleet reply for this controller, waiting at most `timeout`;
    /// its entries replace the contents of `entries`. Other controllers'
    /// replies are never returned.
    fn recv(
        &mut self,
        timeout: Duration,
        entries: &mut Vec<RobotStateMsg>,
    ) -> Result<Option<FleetStateMsg>, TransportError>;
    /// Has the plant left (where the transport can tell: Zenoh liveliness)?
    fn plant_gone(&self) -> bool {
        false
    }
}

/// The controller side of one robot on one transport.
pub trait ControllerTransport {
    /// Send one command.
    fn send(&mut self, cmd: &Command) -> Result<(), TransportError>;
    /// The next state for this controller, waiting at most `timeout`: a
    /// reply whose `client` is this controller's id, or a realtime
    /// publication. Other controllers' replies are never returned.
    fn recv(&mut self, timeout: Duration) -> Result<Option<StateMsg>, TransportError>;
    /// Has the plant left (where the transport can tell: Zenoh liveliness)?
    fn plant_gone(&self) -> bool {
        false
    }
}
