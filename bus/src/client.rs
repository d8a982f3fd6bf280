//! Layer 5: the controller side, written once over [`ControllerTransport`]:
//! [`Client::connect`], [`Client::reset`], [`Client::step`] over any transport. Each call is one lockstep exchange: the command is
//! sent (and re-sent, as a harmless duplicate, until the plant answers or the
//! timeout passes), and exactly its reply is returned.

use std::time::{Duration, Instant};

use spherebot_plant::{InitialConditions, Inputs, Outputs, Params, SolverSettings, Stepper};

use crate::id::random_id;
use crate::msg::{Command, StateMsg, Status, STATE_FLAG_PERIODIC};
use crate::select::{Controller, Transport};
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
    /// The plant's request queue stayed full: every try within the timeout
    /// was answered `Busy` (Zenoh) or not delivered (iceoryx2), and no other
    /// reply came. Nothing was done; the state is unchanged, the run goes on.
    #[error("plant `{robot}` stayed busy (its request queue full) for {secs} s; nothing was done, send again later")]
    Busy {
        /// Robot (or fleet) name.
        robot: String,
        /// Timeout, s.
        secs: f64,
    },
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
    /// Re-send an unanswered command after this long, then after twice as
    /// long each time up to [`resend_ceiling`] (duplicates are answered from
    /// the plant's memory).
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

    /// A new controller id and, for it, the controller side `C` of the
    /// robot (`dyn ControllerTransport`) or fleet (`dyn FleetControllerTransport`).
    pub(crate) fn open<C: Controller + ?Sized>(&self) -> Result<(Box<C>, u64), ClientError> {
        let id = random_id();
        let ex = self.transport.connect(&self.robot, id, self.timeout).map_err(|e| match e {
            TransportError::NoPlant { robot, secs } => ClientError::Timeout { robot, secs },
            e => ClientError::Transport(e),
        })?;
        Ok((ex, id))
    }
}

/// A controller of one served robot.
pub struct Client {
    ex: Box<dyn ControllerTransport>,
    link: Lockstep,
    id: u64,
    session: u64,
    seq: u64,
}

/// The longest re-send period of the lockstep back-off ([`ConnectOptions::resend`]) from a
/// first period `resend`: 2 s, or `resend` itself if that is longer.
pub fn resend_ceiling(resend: Duration) -> Duration {
    resend.max(RESEND_CEILING)
}

/// The ceiling of the re-send back-off for the default and any shorter first period.
pub const RESEND_CEILING: Duration = Duration::from_secs(2);

/// What both clients' lockstep exchanges need: the plant's name (robot or
/// fleet), the longest wait for one reply and the re-send period.
pub(crate) struct Lockstep {
    pub(crate) name: String,
    pub(crate) timeout: Duration,
    pub(crate) resend: Duration,
}

impl Lockstep {
    /// One lockstep exchange over `ex`: `send` the command, then `recv` until
    /// what comes `is_reply`; an unanswered command is re-sent (a harmless
    /// duplicate) after `resend`, then after twice as long each time, up to
    /// [`resend_ceiling`]`(resend)`, and at once when a plant that left is
    /// back (the period starts again from `resend`). The back-off keeps
    /// re-sends to a silent host from piling up in a router that has not yet
    /// dropped it (TCP loses nothing, so each one waits there).
    /// A full request queue (a reply that `is_busy`, or a send refused with
    /// [`TransportError::Busy`]) did nothing: the command is re-sent on the
    /// same schedule, and only when the timeout passes with no other
    /// reply is it [`ClientError::Busy`].
    pub(crate) fn exchange<X: ?Sized, M>(
        &self,
        ex: &mut X,
        send: impl Fn(&mut X) -> Result<(), TransportError>,
        mut recv: impl FnMut(&mut X, Duration) -> Result<Option<M>, TransportError>,
        plant_gone: impl Fn(&X) -> bool,
        (is_reply, is_busy): (impl Fn(&M) -> bool, impl Fn(&M) -> bool),
    ) -> Result<M, ClientError> {
        let deadline = Instant::now() + self.timeout;
        let mut busy = false;
        let send = |ex: &mut X, busy: &mut bool| match send(ex) {
            Err(TransportError::Busy { .. }) => {
                *busy = true;
                Ok(())
            }
            r => r,
        };
        send(ex, &mut busy)?;
        let mut last_send = Instant::now();
        let mut period = self.resend;
        let ceiling = resend_ceiling(self.resend);
        let mut was_gone = false;
        loop {
            // A plant that left (Zenoh liveliness) may come back within the timeout
            // (a restart): then the command is sent again and the reply says so.
            let gone = plant_gone(ex);
            let now = Instant::now();
            if now >= deadline {
                if gone {
                    return Err(ClientError::PlantGone(self.name.clone()));
                }
                if busy {
                    return Err(ClientError::Busy { robot: self.name.clone(), secs: self.timeout.as_secs_f64() });
                }
                return Err(ClientError::Timeout { robot: self.name.clone(), secs: self.timeout.as_secs_f64() });
            }
            if gone {
                if !was_gone {
                    // Reported at once; the wait goes on for a plant that comes back (a restart, a link outage).
                    log::warn!(
                        "plant `{}` left the bus (its liveliness token went); waiting up to {:.1} s for it to come back",
                        self.name,
                        (deadline - now).as_secs_f64()
                    );
                }
                was_gone = true;
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
            if was_gone {
                log::info!("plant `{}` is back on the bus; the command is sent again", self.name);
                was_gone = false;
                send(ex, &mut busy)?;
                last_send = Instant::now();
                period = self.resend;
            }
            let wait = (last_send + period).saturating_duration_since(now).min(deadline - now);
            match recv(ex, wait)? {
                // Nothing was done: wait out the period, then send the same command again.
                Some(m) if is_reply(&m) && is_busy(&m) => busy = true,
                Some(m) if is_reply(&m) => return Ok(m),
                Some(_) => {}
                None => {
                    if Instant::now() >= last_send + period {
                        send(ex, &mut busy)?;
                        last_send = Instant::now();
                        period = (period * 2).min(ceiling);
                    }
                }
            }
        }
    }
}

impl Client {
    /// Connect to a robot's plant. Zenoh waits (bounded by the timeout) for
    /// the plant's liveliness token; iceoryx2 opens or creates the services.
    pub fn connect(opts: &ConnectOptions) -> Result<Client, ClientError> {
        let (ex, id) = opts.open()?;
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
        Client { ex, link: Lockstep { name: robot.to_string(), timeout, resend }, id, session: 0, seq: 0 }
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
    /// raw reply with its seq and client, whatever its status, except
    /// [`Status::Busy`]: that is retried ([`ClientError::Busy`] once the timeout passes).
    pub fn exchange_raw(&mut self, cmd: &Command) -> Result<State, ClientError> {
        self.link.exchange(
            &mut *self.ex,
            |ex| ex.send(cmd),
            |ex, wait| ex.recv(wait),
            |ex| ex.plant_gone(),
            (
                |s: &State| s.flags & STATE_FLAG_PERIODIC == 0 && s.client == cmd.client && s.seq == cmd.seq,
                |s: &State| s.status == Status::Busy as u16,
            ),
        )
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

/// A served plant as the project's plant-access trait ([`Stepper`]): the
/// scenario driver (`spherebot drive`) and the closed loop (`spherebot
/// control --transport`) step it as they step the library. Every reply
/// carries the outputs, so reading them costs no message.
pub struct BusStepper<'a> {
    /// The client (connected; reset before the run).
    pub client: &'a mut Client,
    last: Outputs,
    /// Steps the plant answered with `WarningContact`.
    pub warnings: u64,
    warning: Option<String>,
}

impl<'a> BusStepper<'a> {
    /// Step the plant `client` reaches.
    pub fn new(client: &'a mut Client) -> Self {
        BusStepper { client, last: Outputs::default(), warnings: 0, warning: None }
    }
}

impl Stepper for BusStepper<'_> {
    type Error = ClientError;

    fn set_inputs(&mut self, inputs: Inputs) -> Result<(), ClientError> {
        self.last = self.client.set_inputs(inputs)?.outputs();
        Ok(())
    }

    fn step(&mut self, dt: f64, inputs: Inputs) -> Result<(), ClientError> {
        let s = self.client.step(dt, inputs)?;
        if s.status == Status::WarningContact as u16 {
            self.warnings += 1;
            let what = if s.detail == 1 { "lift-off" } else { "slip" };
            self.warning = Some(format!("the plant reported {what} at t = {} s", s.value));
        }
        self.last = s.outputs();
        Ok(())
    }

    fn outputs(&mut self) -> Result<Outputs, ClientError> {
        Ok(self.last)
    }

    fn contact_warning(&mut self) -> Option<String> {
        self.warning.take()
    }
}
