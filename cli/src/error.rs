//! The command line's error type: it keeps the cause chain, which `main` prints.

use std::path::PathBuf;

/// A boxed cause.
pub type Cause = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad options or input, said in words.
    #[error("{0}")]
    Usage(String),
    /// A failure with its cause.
    #[error("{context}")]
    Caused {
        /// What was being done.
        context: String,
        /// Why it failed.
        #[source]
        source: Cause,
    },
    /// The FMU could not be opened.
    #[error("cannot open the FMU {} (build it with `cargo xtask fmu`)", path.display())]
    OpenFmu {
        /// The FMU given.
        path: PathBuf,
        /// Why.
        #[source]
        source: spherebot_master::Error,
    },
    /// The co-simulation failed.
    #[error("co-simulation through {} failed{note}", path.display())]
    Cosim {
        /// The FMU.
        path: PathBuf,
        /// Where the rows computed before the failure went.
        note: String,
        /// Why.
        #[source]
        source: crate::cosim::CosimError,
    },
    /// The bus client failed.
    #[error("the bus client failed")]
    Bus(#[from] spherebot_bus::ClientError),
    /// A run's CSV could not be turned into a replay page.
    #[error("the 3-D replay page could not be written")]
    View(#[from] crate::view::ViewError),
    /// The waypoints given could not be read.
    #[error("bad --waypoints")]
    Waypoints(#[from] spherebot_control::WaypointError),
    /// The plant could not be built.
    #[error("the plant could not be built")]
    Build(#[from] spherebot_plant::BuildError),
    /// The closed-loop run failed.
    #[error("the waypoint run failed")]
    Control(#[from] spherebot_control::RunError<spherebot_plant::StepError>),
}

impl CliError {
    /// `context`, caused by `source`.
    pub fn caused(context: impl Into<String>, source: impl Into<Cause>) -> CliError {
        CliError::Caused { context: context.into(), source: source.into() }
    }
}

impl From<String> for CliError {
    fn from(s: String) -> CliError {
        CliError::Usage(s)
    }
}

impl From<&str> for CliError {
    fn from(s: &str) -> CliError {
        CliError::Usage(s.into())
    }
}
