//! The plant on a bus: `spherebot serve` and `spherebot drive`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use spherebot_bus::{
    BusStepper, Client, Clock, ConnectOptions, PeerEvent, ServeControl, ServeEvent, ServeOptions, Transport, ZenohMode,
    ZenohOptions,
};
use spherebot_plant::Outputs;

use crate::output;
use crate::simulate::{Progress, ScenarioArgs};

/// Which bus.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TransportName {
    /// iceoryx2 shared memory (same host).
    Iceoryx2,
    /// Zenoh (TCP).
    Zenoh,
    /// A ROS 2 node in rmw_zenoh's format (Jazzy+), connecting to --endpoint (a router `rmw_zenohd` or a peer).
    Ros2,
}

/// Zenoh session mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ZenohModeName {
    /// Plant listens on the endpoint; controllers connect to it.
    Peer,
    /// Both connect to a Zenoh router at the endpoint.
    Client,
}

/// The plant's clock.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ClockName {
    /// One step per command, of the command's dt.
    Lockstep,
    /// Wall-clock steps at --rate with the latest torques held.
    Realtime,
}

/// How to reach a bus, for every command that uses one (`serve`, `drive`,
/// `control`): the options of each transport.
#[derive(Args, Clone, Debug)]
pub struct ReachArgs {
    /// iceoryx2: poll instead of blocking on events (lowest latency, one core busy).
    #[arg(long)]
    pub spin: bool,
    /// iceoryx2: override the config's `global.prefix` (isolates test runs).
    #[arg(long)]
    pub iox_prefix: Option<String>,
    /// Zenoh endpoint: the plant's listen endpoint (peer) or the router (client).
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub endpoint: String,
    /// Zenoh mode.
    #[arg(long, value_enum, default_value = "peer")]
    pub zenoh_mode: ZenohModeName,
    /// A Zenoh config file (json5), used as it is instead of --endpoint/--zenoh-mode.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
}

impl ReachArgs {
    /// The transport `name` with these options (ROS 2 runs on Zenoh).
    pub fn transport(&self, name: TransportName) -> Transport {
        match name {
            TransportName::Iceoryx2 => Transport::Iceoryx2 { prefix: self.iox_prefix.clone(), spin: self.spin },
            TransportName::Zenoh | TransportName::Ros2 => Transport::Zenoh(ZenohOptions {
                endpoint: self.endpoint.clone(),
                mode: match self.zenoh_mode {
                    ZenohModeName::Peer => ZenohMode::Peer,
                    ZenohModeName::Client => ZenohMode::Client,
                },
                config_file: self.zenoh_config.clone(),
            }),
        }
    }
}

/// Options shared by `serve` and `drive`: which bus and how to reach it.
#[derive(Args, Clone, Debug)]
pub struct BusArgs {
    /// The bus.
    #[arg(long, value_enum)]
    pub transport: TransportName,
    /// Robot name (services / key expressions `spherebot/<robot>/...`).
    #[arg(long)]
    pub robot: String,
    #[command(flatten)]
    pub reach: ReachArgs,
}

impl BusArgs {
    fn transport(&self) -> Transport {
        self.reach.transport(self.transport)
    }
}

/// Options of `spherebot serve`.
#[derive(Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Serve N independent plants NAME-0 … NAME-(N-1), stepped in parallel.
    #[arg(long, default_value_t = 1)]
    pub robots: usize,
    /// Serve one fleet named --robot: one command steps all its robots (their number is
    /// set by the controller's fleet reset), in parallel over --threads. Lockstep only.
    #[arg(long, conflicts_with = "robots")]
    pub fleet: bool,
    /// --fleet: the threads the fleet steps on (0: one per core).
    #[arg(long, default_value_t = 0, requires = "fleet")]
    pub threads: usize,
    /// Lockstep (one step per command) or realtime (wall clock).
    #[arg(long, value_enum, default_value = "lockstep")]
    pub clock: ClockName,
    /// Realtime clock: steps and state publications per second.
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// No per-event log lines.
    #[arg(long, short)]
    pub quiet: bool,
    /// ros2: parameters, initial conditions and solver of every (re)set (built-in name or .toml), as `simulate` takes it.
    #[arg(long, default_value = "paper-fig3")]
    pub scenario: String,
    /// ros2: one simulation step (StepSimulation's unit, and the realtime tick), s.
    #[arg(long, default_value_t = 0.001)]
    pub step: f64,
    /// The most internal integrator steps one Step may take: a Reset asking for more
    /// (solver_max_steps) is refused. The default takes about 1 s on one core.
    #[arg(long, default_value_t = spherebot_bus::core::DEFAULT_STEP_BUDGET)]
    pub step_budget: u64,
}

/// Options of `spherebot drive`.
#[derive(Args)]
pub struct DriveArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub output: output::RunOutput,
    #[command(flatten)]
    pub record: crate::simulate::RecordArgs,
    /// Longest wait for the plant (and for one reply), s.
    #[arg(long, default_value_t = 30.0)]
    pub timeout: f64,
}

/// Run `spherebot serve`.
pub fn run_serve(a: ServeArgs) -> crate::CliResult {
    if a.robots == 0 {
        return Err("--robots must be at least 1".into());
    }
    if a.bus.transport == TransportName::Ros2 {
        if a.fleet {
            return Err("--fleet serves over --transport iceoryx2 or zenoh, not ros2".into());
        }
        return run_serve_ros2(a);
    }
    let clock = match a.clock {
        ClockName::Lockstep => Clock::Lockstep,
        ClockName::Realtime if a.rate.is_finite() && a.rate > 0.0 => Clock::Realtime { rate: a.rate },
        ClockName::Realtime => return Err(format!("--rate must be finite and > 0, got {}", a.rate).into()),
    };
    if a.fleet && clock != Clock::Lockstep {
        return Err("--fleet serves in lockstep only (--clock lockstep)".into());
    }
    if a.step_budget == 0 {
        return Err("--step-budget must be at least 1".into());
    }
    let opts = ServeOptions {
        transport: a.bus.transport(),
        robot: a.bus.robot.clone(),
        robots: a.robots,
        clock,
        step_budget: a.step_budget,
    };
    let quiet = a.quiet;
    let ctl = ServeControl::with_sink(move |e| show(e, quiet));
    // SIGINT/SIGTERM stop every robot, which then reports its summary (the
    // iceoryx2 transport also sees them through its own handler).
    // A second signal while stopping ends the process at once.
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 1, ctl.stop_flag())
            .map_err(|e| crate::CliError::caused("installing the SIGINT/SIGTERM handler failed", e))?;
        signal_hook::flag::register(sig, ctl.stop_flag())
            .map_err(|e| crate::CliError::caused("installing the SIGINT/SIGTERM handler failed", e))?;
    }
    install_logger(log::LevelFilter::Info, quiet);
    if a.fleet {
        return spherebot_bus::serve_fleet(&opts, spherebot_bus::serve::Server::Plant, a.threads, &ctl)
            .map_err(|e| crate::CliError::caused("serving the fleet failed", e));
    }
    spherebot_bus::serve(&opts, &ctl).map_err(|e| crate::CliError::caused("serving the plant failed", e))
}

/// `spherebot serve --transport ros2`: one ROS 2 node (rmw_zenoh format).
fn run_serve_ros2(a: ServeArgs) -> crate::CliResult {
    if a.robots != 1 {
        return Err("--transport ros2 serves one robot per process (--robots 1); start one process per robot".into());
    }
    let Transport::Zenoh(zenoh) = a.bus.transport() else { unreachable!("ros2 runs on Zenoh") };
    let domain_id = match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.is_empty() => {
            v.parse().map_err(|_| crate::CliError::Usage(format!("ROS_DOMAIN_ID must be a number, got `{v}`")))?
        }
        _ => 0,
    };
    let scenario = crate::simulate::load_scenario(&a.scenario)?;
    scenario.validate().map_err(|e| crate::CliError::caused(format!("invalid scenario `{}`", scenario.name), e))?;
    let opts = spherebot_ros2::Ros2Options {
        zenoh,
        robot: a.bus.robot.clone(),
        domain_id,
        scenario,
        step: a.step,
        realtime: a.clock == ClockName::Realtime,
    };
    let ctl = ServeControl::silent();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 1, ctl.stop_flag())
            .map_err(|e| crate::CliError::caused("installing the SIGINT/SIGTERM handler failed", e))?;
        signal_hook::flag::register(sig, ctl.stop_flag())
            .map_err(|e| crate::CliError::caused("installing the SIGINT/SIGTERM handler failed", e))?;
    }
    install_logger(log::LevelFilter::Info, a.quiet);
    spherebot_ros2::serve_ros2(&opts, &ctl).map_err(|e| crate::CliError::caused("serving the ROS 2 node failed", e))
}

/// How `serve` shows what its robots report: the `serving` line on stdout,
/// peer events on stderr (not with `-q`), the summary on stderr.
fn show(e: &ServeEvent<'_>, quiet: bool) {
    match e {
        ServeEvent::Started { robot, session } => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "serving {robot} session {session:016x}");
            let _ = out.flush();
        }
        ServeEvent::Stopped { robot, replies, steps, overruns } => {
            eprintln!("[{robot}] stopped after {replies} replies, {steps} steps, {overruns} overruns")
        }
        ServeEvent::ClockHalted { robot, status, value } => {
            eprintln!("[{robot}] realtime clock halted: {} (value {value}); reset needed", status.describe())
        }
        ServeEvent::Peer { .. } if quiet => {}
        ServeEvent::Peer { robot, event } => {
            let what = match event {
                PeerEvent::Connected { who: Some(w), .. } => format!("controller {w} connected"),
                PeerEvent::Connected { .. } => "a controller connected".to_string(),
                PeerEvent::Left { who: Some(w), .. } => format!("controller {w} left"),
                PeerEvent::Left { .. } => "a controller disconnected".to_string(),
                PeerEvent::Died { .. } => "a controller died; its resources were cleaned up".to_string(),
                PeerEvent::CleanedUp { nodes } => format!("cleaned up {nodes} dead node(s) (a peer process died)"),
                PeerEvent::TerminationRequested => "termination requested".to_string(),
            };
            eprintln!("[{robot}] {what}");
        }
    }
}

/// The bus library reports through `log` (e.g. a controller waiting for its
/// plant): shown on stderr at `level` and above, unless quiet.
fn install_logger(level: log::LevelFilter, quiet: bool) {
    struct Stderr;
    impl log::Log for Stderr {
        fn enabled(&self, m: &log::Metadata) -> bool {
            m.target().starts_with("spherebot")
        }
        fn log(&self, r: &log::Record) {
            if self.enabled(r.metadata()) {
                eprintln!("{}", r.args());
            }
        }
        fn flush(&self) {}
    }
    static LOGGER: Stderr = Stderr;
    if !quiet {
        let _ = log::set_logger(&LOGGER).map(|()| log::set_max_level(level));
    }
}

/// Run `spherebot drive`: the scenario's steps over the bus, as `simulate` runs them.
pub fn run_drive(a: DriveArgs) -> crate::CliResult {
    let sc = a.scenario.load()?;
    if !(a.timeout.is_finite() && a.timeout > 0.0) {
        return Err("--timeout must be finite and > 0".into());
    }
    let mut opts = ConnectOptions::new(a.bus.transport(), &a.bus.robot);
    opts.timeout = Duration::from_secs_f64(a.timeout);
    install_logger(log::LevelFilter::Info, a.output.quiet);
    let mut client = Client::connect(&opts)?;
    client.reset(&sc.params, &sc.initial, &sc.solver)?;
    let wall = Instant::now();
    let mut rows: Vec<(f64, Outputs)> = Vec::new();
    let out = &a.output;
    let mut progress = Progress::new(sc.duration, out.quiet);
    let mut stepper = BusStepper::new(&mut client);
    let result = sc.drive(&mut stepper, |t, o| rows.push((t, *o)), |t| progress.set(t));
    let warnings = stepper.warnings;
    progress.finish();
    out.write(&format!("{} over {:?}", sc.name, a.bus.transport), &rows)?;
    a.record.write(&sc, &rows)?;
    let note = out.saved_note();
    result.map_err(|e| crate::CliError::caused(format!("step from t = {} s failed{note}", e.time), e.error))?;
    if !out.quiet {
        eprintln!(
            "{}: {} rows over {:?} (robot {}, session {:016x}) in {:.3} s wall, {} contact warnings",
            sc.name,
            rows.len(),
            a.bus.transport,
            a.bus.robot,
            client.session(),
            wall.elapsed().as_secs_f64(),
            warnings
        );
    }
    out.report();
    Ok(())
}

/// Options of `spherebot urdf`.
#[derive(Args)]
pub struct UrdfArgs {
    /// Robot name (the link-name prefix `NAME/base_link`, …).
    #[arg(long, default_value = "spherebot")]
    pub robot: String,
    /// Scenario whose parameters give the dimensions (built-in name or .toml).
    #[arg(long, default_value = "paper-fig3")]
    pub scenario: String,
}

/// Run `spherebot urdf`: the URDF on stdout.
pub fn run_urdf(a: UrdfArgs) -> crate::CliResult {
    let sc = crate::simulate::load_scenario(&a.scenario)?;
    let u = spherebot_ros2::urdf::urdf(&a.robot, &sc.params)
        .map_err(|e| crate::CliError::caused(format!("robot name `{}`", a.robot), e))?;
    print!("{u}");
    Ok(())
}
