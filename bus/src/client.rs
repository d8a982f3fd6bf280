//! Layer 5: the controller side, written once over [`ControllerTransport`]:
//! [`Client::connect`], [`Client::reset`], [`Client::step`] over any transport. Each call is one lockstep exchange: the command is
//! sent (and re-sent, as a harmless duplicate, until the plant answers or the
//! timeout passes), and exactly its reply is returned.

use std::time::{Duration, Instant};

use spherebot_plant::{InitialConditions, Inputs, Params, SolverSettings};

use crate::id::random_id;
use crate::msg::{Command, StateMsg, Status, STATE_FLAG_PERIODIC};
use crate::select::Transport;
use crate::transport::{ControllerTransport, TransportError};

/// The plant's reply (a [`StateMsg`]).
pub type State = StateMsg;

/// Why a controller call failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The bus failed.
    #[error("transport error")]
    Transport(#[from] TransportError),
    /// No plant answered.
    #[error(
        "no reply from plant `{robot}` within {secs} s (is `spherebot serve --robot {robot}` running on this bus?)"
    )]
    Timeout {
        /// Robot name.
        robot: String,
        /// Timeout, s.
        secs: f64,
    },
    /// The plant has another session than this controller's run: it restarted.
    #[error("plant restarted: state lost, reset needed (session {old:016x}, now {new:016x})")]
    PlantRestarted {
        /// Session of this controller's run.
        old: u64,
        /// The plant's session now.
        new: u64,
    },
    /// The plant left the bus (Zenoh liveliness).
    #[error("plant `{0}` left the bus")]
    PlantGone(String),
    /// The plant answered with an error status.
    #[error("plant error at seq {seq}: {} (status {code}, value {value})", status.map(|s| s.describe()).unwrap_or("unknown status"))]
    Plant {
        /// The status.
        status: Option<Status>,
        /// Its code.
        code: u16,
        /// The command's seq.
        seq: u64,
        /// The status value (see [`Status`]).
        value: f64,
        /// The whole reply.
        reply: Box<StateMsg>,
    },
    /// The fleet plant answered with a fleet-level error status.
    #[error("fleet plant error at seq {seq}: {} (status {code}, detail {detail}, robot {robot}, value {value})", status.map(|s| s.describe()).unwrap_or("unknown status"))]
    Fleet {
        /// The status.
        status: Option<Status>,
        /// Its code.
        code: u16,
        /// The command's seq.
        seq: u64,
        /// The status detail (see [`Status`]).
        detail: u32,
        /// The robot it names (a reset's non-finite torque), else 0.
        robot: u32,
        /// The status value (see [`Status`]).
        value: f64,
    },
    /// No run yet.
    #[error("no run: call reset first")]
    NoRun,
}

/// Options of [`Client::connect`].
#[derive(Debug, Clone)]
pub struct ConnectOptions {
    /// The bus (as for `serve`).
    pub transport: Transport,
    /// Robot name.
    pub robot: String,
    /// Longest wait for one reply (and for the plant to appear).
    pub timeout: Duration,
    /// Re-send an unanswered command after this long (duplicates are answered from the plant's memory).
    pub resend: Duration,
}

impl ConnectOptions {
    /// Defaults: 30 s timeout, 200 ms re-send.
    pub fn new(transport: Transport, robot: &str) -> Self {
        ConnectOptions {
            transport,
            robot: robot.to_string(),
            timeout: Duration::from_secs(30),
            resend: Duration::from_millis(200),
        }
    }
}

/// A controller of one served robot.
pub struct Client {
    ex: Box<dyn ControllerTransport>,
    robot: String,
    id: u64,
    session: u64,
    seq: u64,
    timeout: Duration,
    resend: Duration,
}

impl Client {
    /// Connect to a robot's plant. Zenoh waits (bounded by the timeout) for
    /// the plant's liveliness token; iceoryx2 opens or creates the services.
    pub fn connect(opts: &ConnectOptions) -> Result<Client, ClientError> {
        let id = random_id();
        let ex = opts.transport.connect(&opts.robot, id, opts.timeout).map_err(|e| match e {
            TransportError::NoPlant { robot, secs } => ClientError::Timeout { robot, secs },
            e => ClientError::Transport(e),
        })?;
        Ok(Self::with_transport(ex, id, &opts.robot, opts.timeout, opts.resend))
    }

    /// Over a given controller transport, as controller `id` (the id the
    /// transport filters replies by).
    pub fn with_transport(
        ex: Box<dyn ControllerTransport>,
        id: u64,
        robot: &str,
        timeout: Duration,
        resend: Duration,
    ) -> Client {
        Client { ex, robot: robot.to_string(), id, session: 0, seq: 0, timeout, resend }
    }

    /// This controller's id.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The plant session of the current run (0 before a reset).
    pub fn session(&self) -> u64 {
        self.session
    }

    /// The last seq sent.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Start a fresh run, with zero torques held.
    pub fn reset(
        &mut self,
        params: &Params,
        init: &InitialConditions,
        solver: &SolverSettings,
    ) -> Result<State, ClientError> {
        self.reset_with_inputs(params, init, solver, Inputs::new(0.0, 0.0))
    }

    /// Start a fresh run with `inputs` held from t = 0 (carried in the
    /// Reset's torque fields): the reply's outputs (torques, contact force)
    /// are those of t = 0 under them, as the first row of `simulate`.
    pub fn reset_with_inputs(
        &mut self,
        params: &Params,
        init: &InitialConditions,
        solver: &SolverSettings,
        inputs: Inputs,
    ) -> Result<State, ClientError> {
        self.seq = 0;
        let cmd = Command {
            tau_drive: inputs.tau_drive,
            tau_steer: inputs.tau_steer,
            ..Command::reset(0, self.id, params, init, solver)
        };
        let r = self.exchange(&cmd)?;
        self.session = r.session;
        Ok(r)
    }

    /// One step of `dt` seconds with the torques held.
    pub fn step(&mut self, dt: f64, inputs: Inputs) -> Result<State, ClientError> {
        let cmd = Command::step(self.next_seq()?, self.session, self.id, dt, inputs);
        self.exchange(&cmd)
    }

    /// Set the held torques without stepping.
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<State, ClientError> {
        let cmd = Command::set_inputs(self.next_seq()?, self.session, self.id, inputs);
        self.exchange(&cmd)
    }

    /// The state now.
    pub fn get(&mut self) -> Result<State, ClientError> {
        let cmd = Command { seq: self.next_seq()?, session: self.session, client: self.id, ..Default::default() };
        self.exchange(&cmd)
    }

    fn next_seq(&mut self) -> Result<u64, ClientError> {
        if self.session == 0 {
            return Err(ClientError::NoRun);
        }
        self.seq += 1;
        Ok(self.seq)
    }

    /// Send any command (tests: malformed, duplicate, stale) and return the
    /// raw reply with its seq and client, whatever its status.
    pub fn exchange_raw(&mut self, cmd: &Command) -> Result<State, ClientError> {
        let deadline = Instant::now() + self.timeout;
        self.ex.send(cmd)?;
        let mut last_send = Instant::now();
        let mut was_gone = false;
        loop {
            // A plant that left (Zenoh liveliness) may come back within the timeout
            // (a restart): then the command is sent again and the reply says so.
            let gone = self.ex.plant_gone();
            let now = Instant::now();
            if now >= deadline {
                if gone {
                    return Err(ClientError::PlantGone(self.robot.clone()));
                }
                return Err(ClientError::Timeout { robot: self.robot.clone(), secs: self.timeout.as_secs_f64() });
            }
            if gone {
                was_gone = true;
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
            if was_gone {
                was_gone = false;
                self.ex.send(cmd)?;
                last_send = Instant::now();
            }
            let wait = (last_send + self.resend).saturating_duration_since(now).min(deadline - now);
            match self.ex.recv(wait)? {
                Some(s) if s.flags & STATE_FLAG_PERIODIC == 0 && s.client == cmd.client && s.seq == cmd.seq => {
                    return Ok(s)
                }
                Some(_) => {}
                None => {
                    if Instant::now() >= last_send + self.resend {
                        self.ex.send(cmd)?;
                        last_send = Instant::now();
                    }
                }
            }
        }
    }

    /// The latest realtime-clock publication waiting (realtime plants), if any.
    pub fn poll_periodic(&mut self, timeout: Duration) -> Result<Option<State>, ClientError> {
        let deadline = Instant::now() + timeout;
        let mut latest = None;
        while let Some(s) = self.ex.recv(deadline.saturating_duration_since(Instant::now()))? {
            if s.flags & STATE_FLAG_PERIODIC != 0 {
                latest = Some(s);
                break;
            }
        }
        Ok(latest)
    }

    fn exchange(&mut self, cmd: &Command) -> Result<State, ClientError> {
        let r = self.exchange_raw(cmd)?;
        match r.status() {
            Some(s) if s.is_success() => Ok(r),
            Some(Status::SessionMismatch) => Err(ClientError::PlantRestarted { old: self.session, new: r.session }),
            Some(Status::NeedsReset) if self.session != 0 && r.session != self.session => {
                Err(ClientError::PlantRestarted { old: self.session, new: r.session })
            }
            status => {
                Err(ClientError::Plant { status, code: r.status, seq: r.seq, value: r.value, reply: Box::new(r) })
            }
        }
    }
}
