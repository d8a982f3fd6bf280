//! `spherebot simulate`: run a scenario with the plant library.

use std::path::Path;
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use spherebot_plant::{Integrator, Outputs, Scenario};

use crate::output;
use crate::CliError;

/// Options shared by every command that runs a scenario.
#[derive(Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// A built-in scenario (paper-fig3, paper-fig4, steer-from-rest) or the path of a scenario .toml file.
    #[arg(long, short, default_value = "paper-fig3")]
    pub scenario: String,
    /// Override the scenario's duration, s.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override the scenario's output interval, s.
    #[arg(long)]
    pub output_interval: Option<f64>,
    /// Integrator: dopri5 (adaptive, default) or rk4 (fixed step = --max-step).
    #[arg(long, value_parser = parse_integrator)]
    pub integrator: Option<Integrator>,
    /// Relative tolerance of the adaptive integrator.
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the adaptive integrator.
    #[arg(long)]
    pub atol: Option<f64>,
    /// Largest internal step, s (the RK4 step).
    #[arg(long)]
    pub max_step: Option<f64>,
}

fn parse_integrator(s: &str) -> Result<Integrator, String> {
    Integrator::from_name(s).ok_or_else(|| format!("unknown integrator `{s}`: use dopri5 or rk4"))
}

impl ScenarioArgs {
    /// The scenario with the command-line overrides applied and validated.
    pub fn load(&self) -> Result<Scenario, CliError> {
        let mut sc = load_scenario(&self.scenario)?;
        if let Some(d) = self.duration {
            sc.duration = d;
        }
        if let Some(d) = self.output_interval {
            sc.output_interval = d;
        }
        if let Some(i) = self.integrator {
            sc.solver.integrator = i;
        }
        if let Some(v) = self.rtol {
            sc.solver.rtol = v;
        }
        if let Some(v) = self.atol {
            sc.solver.atol = v;
        }
        if let Some(v) = self.max_step {
            sc.solver.max_step = v;
        }
        sc.validate().map_err(|e| CliError::caused(format!("invalid scenario `{}`", sc.name), e))?;
        Ok(sc)
    }
}

/// A built-in scenario or a TOML file.
pub fn load_scenario(name: &str) -> Result<Scenario, CliError> {
    if let Some(sc) = Scenario::builtin(name) {
        return Ok(sc);
    }
    let path = Path::new(name);
    if !path.exists() {
        return Err(CliError::Usage(format!(
            "unknown scenario `{name}`: give a built-in name ({}) or the path of a scenario .toml file",
            spherebot_plant::scenario::BUILTIN.join(", ")
        )));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::caused(format!("cannot read scenario {}", path.display()), e))?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scenario");
    Scenario::from_toml(&text, stem)
        .map_err(|e| CliError::caused(format!("invalid scenario file {}", path.display()), e))
}

/// Options of `spherebot simulate`.
#[derive(Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub output: output::RunOutput,
    #[command(flatten)]
    pub record: RecordArgs,
}

/// `--record run.mcap` of `simulate`, `drive` and `cosim`: the run as a ROS 2
/// recording (MCAP, ros2 profile, CDR, `ros2msg` schemas) with the topics
/// and messages of `serve --transport ros2`, stamped with simulation time.
#[derive(Args, Clone, Debug)]
pub struct RecordArgs {
    /// Also write the run as a ROS 2 recording (MCAP, ros2 profile, CDR; the topics of `serve --transport ros2`).
    #[arg(long)]
    pub record: Option<std::path::PathBuf>,
    /// Robot name in the recording (topic namespace and frame prefix).
    #[arg(long, default_value = "spherebot")]
    pub record_robot: String,
}

impl RecordArgs {
    /// Write `rows` (the rows of the CSV) if `--record` was given.
    pub fn write(&self, sc: &Scenario, rows: &[(f64, Outputs)]) -> crate::CliResult {
        match &self.record {
            Some(p) => record(p, &self.record_robot, sc, rows),
            None => Ok(()),
        }
    }
}

/// Write `rows` as a ROS 2 recording of robot `robot` to `path`.
pub fn record(path: &Path, robot: &str, sc: &Scenario, rows: &[(f64, Outputs)]) -> crate::CliResult {
    let what = || format!("recording {}", path.display());
    let mut rec = spherebot_ros2::Recorder::create(path, robot, &sc.params).map_err(|e| CliError::caused(what(), e))?;
    for (t, o) in rows {
        let s = spherebot_ros2::PlantSample::from_outputs(*t, o, sc.params.R);
        rec.record(&s).map_err(|e| CliError::caused(format!("{} at t = {t} s", what()), e))?;
    }
    rec.finish().map_err(|e| CliError::caused(what(), e))
}

/// A progress bar that shows itself only once a run has taken over a second.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
    quiet: bool,
}

impl Progress {
    /// For a run to simulated time `end`, s.
    pub fn new(end: f64, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some((end * 1000.0).ceil() as u64), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} simulated {msg} [{bar:40}] {percent:>3}%  elapsed {elapsed}, eta {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        Progress { bar, start: Instant::now(), shown: false, quiet }
    }

    /// Simulated time reached, s.
    pub fn set(&mut self, t: f64) {
        if !self.shown && !self.quiet && self.start.elapsed() > Duration::from_secs(1) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        self.bar.set_position((t * 1000.0) as u64);
        if self.shown {
            self.bar.set_message(format!("{t:.2} s"));
        }
    }

    /// Done.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Run `spherebot simulate`.
pub fn run(a: SimulateArgs) -> crate::CliResult {
    let sc = a.scenario.load()?;
    let out = &a.output;
    let mut rows: Vec<(f64, Outputs)> = Vec::new();
    let mut progress = Progress::new(sc.duration, out.quiet);
    let wall = Instant::now();
    let result = sc.run(|t, o| rows.push((t, *o)), |t| progress.set(t));
    progress.finish();
    let elapsed = wall.elapsed();
    // Write what was computed even when the run stopped early, so nothing is lost.
    out.write(&format!("spherebot: {}", sc.name), &rows)?;
    a.record.write(&sc, &rows)?;
    let summary = result.map_err(|e| CliError::caused(format!("the simulation failed{}", out.saved_note()), e))?;
    if !out.quiet {
        eprintln!(
            "{}: {} s simulated in {:.3} s ({:.0}x real time), {} rows, {} internal steps ({})",
            sc.name,
            summary.final_time,
            elapsed.as_secs_f64(),
            summary.final_time / elapsed.as_secs_f64().max(1e-9),
            summary.rows,
            summary.internal_steps,
            sc.solver.integrator.name(),
        );
        if let Some(c) = summary.first_contact_warning {
            eprintln!("warning: {c} ({} output intervals affected)", summary.contact_warnings);
        }
    }
    out.report();
    Ok(())
}
