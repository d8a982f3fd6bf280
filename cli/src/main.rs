//! `spherebot`: simulate the plant, run it through its FMU, serve it on a bus, drive it, view a run in 3-D.
#![deny(unsafe_code)]
// A command fails at most once per process, so the size of its error (which
// carries typed causes) is of no consequence.
#![allow(clippy::result_large_err)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod control;
mod cosim;
mod error;
mod output;
mod router;
mod serve;
mod simulate;
mod view;

/// Pendulum-driven spherical robot: exact plant, FMU and bus.
#[derive(Parser)]
#[command(name = "spherebot", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario with the plant library; write CSV and a PNG plot.
    Simulate(simulate::SimulateArgs),
    /// Run a scenario through an FMU (FMI 2.0 or 3.0, Co-Simulation or Model Exchange) with the project's own master.
    Cosim(cosim::CosimArgs),
    /// Serve the plant on a bus (iceoryx2 or Zenoh), stepped in lockstep by a controller.
    Serve(serve::ServeArgs),
    /// Drive a served plant through a scenario; write the same CSV as `simulate`.
    Drive(serve::DriveArgs),
    /// Write a run's CSV as one self-contained 3-D replay page (HTML, no server, no network).
    View(view::ViewArgs),
    /// Steer the robot through waypoints with the reference controller (IMU, encoders, position fixes).
    Control(control::ControlArgs),
    /// Print the robot's URDF (the `robot_description` of `serve --transport ros2`).
    Urdf(serve::UrdfArgs),
    /// Run a Zenoh router (the zenoh crate in router mode) between plant hosts and controller hosts.
    Router(router::RouterArgs),
    /// List the robots alive on the Zenoh bus (their plants' liveliness tokens), across hosts.
    List(router::ListArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Cosim(a) => cosim::run(a),
        Command::Serve(a) => serve::run_serve(a),
        Command::Drive(a) => serve::run_drive(a),
        Command::View(a) => view::run(a),
        Command::Control(a) => control::run(a),
        Command::Urdf(a) => serve::run_urdf(a),
        Command::Router(a) => router::run_router(a),
        Command::List(a) => router::run_list(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            let mut src = std::error::Error::source(&e);
            while let Some(s) = src {
                eprintln!("  caused by: {s}");
                src = s.source();
            }
            ExitCode::FAILURE
        }
    }
}

pub use error::CliError;

/// The result of a command: its error keeps the cause chain.
pub type CliResult = Result<(), CliError>;
