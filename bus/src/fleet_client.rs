//! Layer 5: the controller of one fleet, written once over
//! [`FleetControllerTransport`]: [`FleetClient::connect`], [`FleetClient::reset`],
//! [`FleetClient::step`]. Each call is one lockstep exchange (one message each
//! way): the command is sent (and re-sent, as a harmless duplicate, until the
//! plant answers or the timeout passes), and exactly its reply is returned.
//! After the first steps nothing is allocated: the entries' buffers are reused.

use spherebot_plant::{InitialConditions, Inputs, Params, SolverSettings};

use crate::client::{ClientError, ConnectOptions, Lockstep};
use crate::msg::{FleetCommand, FleetKind, FleetStateMsg, RobotInput, RobotStateMsg, Status};
use crate::transport::FleetControllerTransport;

/// A controller of one served fleet.
pub struct FleetClient {
    ex: Box<dyn FleetControllerTransport>,
    link: Lockstep,
    id: u64,
    session: u64,
    seq: u64,
    robots: u32,
    header: FleetStateMsg,
    states: Vec<RobotStateMsg>,
    inputs: Vec<RobotInput>,
}

impl FleetClient {
    /// Connect to a fleet plant (`opts.robot` is the fleet's name). Zenoh
    /// waits (bounded by the timeout) for the plant's liveliness token.
    pub fn connect(opts: &ConnectOptions) -> Result<FleetClient, ClientError> {
        let (ex, id) = opts.open()?;
        Ok(FleetClient {
            ex,
            link: Lockstep { name: opts.robot.clone(), timeout: opts.timeout, resend: opts.resend },
            id,
            session: 0,
            seq: 0,
            robots: 0,
            header: FleetStateMsg::default(),
            states: Vec::new(),
            inputs: Vec::new(),
        })
    }

    /// This controller's id.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The plant session of the current run (0 before a reset).
    pub fn session(&self) -> u64 {
        self.session
    }

    /// Robots in the current run.
    pub fn robots(&self) -> usize {
        self.robots as usize
    }

    /// The last reply's header.
    pub fn header(&self) -> &FleetStateMsg {
        &self.header
    }

    /// The last reply's entries (robot `i`'s state is entry `i`).
    pub fn states(&self) -> &[RobotStateMsg] {
        &self.states
    }

    /// Start a fresh run of `robots` robots, all from the same contents, with
    /// `inputs` (one pair per robot, or empty: zero torques) held from t = 0.
    pub fn reset(
        &mut self,
        robots: usize,
        params: &Params,
        init: &InitialConditions,
        solver: &SolverSettings,
        inputs: &[Inputs],
    ) -> Result<&[RobotStateMsg], ClientError> {
        self.seq = 0;
        let cmd = FleetCommand {
            kind: FleetKind::Reset as u16,
            client: self.id,
            robots: robots as u32,
            ..Default::default()
        }
        .with_reset_contents(params, init, solver);
        self.exchange(&cmd, inputs)?;
        self.session = self.header.session;
        self.robots = self.header.robots;
        Ok(&self.states)
    }

    /// Reset robots `first … first + inputs.len() − 1` of the run (their own
    /// initial conditions, e.g. a Monte Carlo draw), with `inputs` held from t = 0.
    pub fn reset_robots(
        &mut self,
        first: usize,
        params: &Params,
        init: &InitialConditions,
        solver: &SolverSettings,
        inputs: &[Inputs],
    ) -> Result<&[RobotStateMsg], ClientError> {
        let cmd = FleetCommand { kind: FleetKind::ResetRobots as u16, first: first as u32, ..self.command()? }
            .with_reset_contents(params, init, solver);
        self.exchange(&cmd, inputs)?;
        Ok(&self.states)
    }

    /// One step of `dt` seconds for every robot, robot `i` with `inputs[i]`.
    /// Each robot's own status is in its entry.
    pub fn step(&mut self, dt: f64, inputs: &[Inputs]) -> Result<&[RobotStateMsg], ClientError> {
        let cmd = FleetCommand { kind: FleetKind::Step as u16, dt, ..self.command()? };
        self.exchange(&cmd, inputs)?;
        Ok(&self.states)
    }

    /// Set every robot's held torques without stepping.
    pub fn set_inputs(&mut self, inputs: &[Inputs]) -> Result<&[RobotStateMsg], ClientError> {
        let cmd = FleetCommand { kind: FleetKind::SetInputs as u16, ..self.command()? };
        self.exchange(&cmd, inputs)?;
        Ok(&self.states)
    }

    /// Every robot's state now.
    pub fn get(&mut self) -> Result<&[RobotStateMsg], ClientError> {
        let cmd = FleetCommand { kind: FleetKind::Get as u16, ..self.command()? };
        self.exchange(&cmd, &[])?;
        Ok(&self.states)
    }

    /// The next command of the run (seq + 1).
    fn command(&mut self) -> Result<FleetCommand, ClientError> {
        if self.session == 0 {
            return Err(ClientError::NoRun);
        }
        self.seq += 1;
        Ok(FleetCommand {
            seq: self.seq,
            session: self.session,
            client: self.id,
            robots: self.robots,
            ..Default::default()
        })
    }

    /// Send any command with its entries (tests: malformed, duplicate,
    /// stale) and keep the raw reply, whatever its status, except
    /// [`Status::Busy`]: that is retried ([`ClientError::Busy`] once the timeout passes).
    pub fn exchange_raw(&mut self, cmd: &FleetCommand, entries: &[RobotInput]) -> Result<&FleetStateMsg, ClientError> {
        let states = &mut self.states;
        self.header = self.link.exchange(
            &mut *self.ex,
            |ex| ex.send(cmd, entries),
            |ex, wait| ex.recv(wait, states),
            |ex| ex.plant_gone(),
            (
                |h: &FleetStateMsg| h.client == cmd.client && h.seq == cmd.seq,
                |h: &FleetStateMsg| h.status == Status::Busy as u16,
            ),
        )?;
        Ok(&self.header)
    }

    fn exchange(&mut self, cmd: &FleetCommand, inputs: &[Inputs]) -> Result<(), ClientError> {
        let mut entries = std::mem::take(&mut self.inputs);
        entries.clear();
        entries.extend(inputs.iter().map(|u| RobotInput::new(*u)));
        let r = self.exchange_raw(cmd, &entries).copied();
        self.inputs = entries;
        let r = r?;
        match r.status() {
            Some(Status::Ok) => Ok(()),
            Some(Status::SessionMismatch) => Err(ClientError::PlantRestarted { old: self.session, new: r.session }),
            Some(Status::NeedsReset) if self.session != 0 && r.session != self.session => {
                Err(ClientError::PlantRestarted { old: self.session, new: r.session })
            }
            status => Err(ClientError::Fleet {
                status,
                code: r.status,
                seq: r.seq,
                detail: r.detail,
                robot: r.robot,
                value: r.value,
            }),
        }
    }
}
