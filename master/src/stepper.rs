//! The FMU as the project's one plant-access trait,
//! [`spherebot_plant::Stepper`]: an FMI 2 or FMI 3 Co-Simulation instance
//! stepped by DoStep, or a Model Exchange instance integrated by the
//! master's [`MeDriver`]. The inputs and outputs are found by the plant's
//! public names (`tau_drive`, `tau_steer`, every output), so the scenario
//! driver, `spherebot cosim` and the closed loop of `spherebot control` run
//! an FMU as they run the library.

use spherebot_plant::{Inputs, Outputs, Stepper, N_OUTPUTS};

use crate::description::BaseType;
use crate::error::{Error, Status};
use crate::fmi2::{Instance, StatusKind};
use crate::fmi3::Instance3;
use crate::me::{MeDriver, MeError, MeInstance};

/// Why a step of an FMU failed.
#[derive(Debug, thiserror::Error)]
pub enum StepperError {
    /// The master or the FMU refused a call.
    #[error(transparent)]
    Master(#[from] Error),
    /// `fmi2DoStep` or `fmi3DoStep` returned Discard.
    #[error("DoStep from t = {t} s was discarded (last successful time {last} s, terminated = {terminated})")]
    Discarded {
        /// The communication point of the step.
        t: f64,
        /// `fmi2LastSuccessfulTime` / `lastSuccessfulTime`.
        last: f64,
        /// `fmi2Terminated` / `terminateSimulation`.
        terminated: bool,
        /// The discarded call, with the FMU's messages.
        #[source]
        source: Error,
    },
    /// `fmi3DoStep` asked to terminate or returned early.
    #[error("fmi3DoStep from t = {t} s ended the run: terminateSimulation = {terminate}, earlyReturn = {early} (at {last} s)")]
    Stopped {
        /// The communication point of the step.
        t: f64,
        /// `terminateSimulation`.
        terminate: bool,
        /// `earlyReturn`.
        early: bool,
        /// `lastSuccessfulTime`.
        last: f64,
    },
    /// The Model Exchange integration failed.
    #[error(transparent)]
    ModelExchange(#[from] MeError),
}

/// Float64/Real access by name, for FMI 2 and FMI 3 alike.
pub trait Reals {
    /// The value reference of the Real (FMI 2) or Float64 (FMI 3) named `name`.
    fn real_vr(&self, name: &str) -> Result<u32, Error>;
    /// `fmi2SetReal` / `fmi3SetFloat64`.
    fn set_reals(&self, vr: &[u32], v: &[f64]) -> Result<Status, Error>;
    /// `fmi2GetReal` / `fmi3GetFloat64`.
    fn get_reals(&self, vr: &[u32], v: &mut [f64]) -> Result<Status, Error>;
}

impl Reals for Instance {
    fn real_vr(&self, name: &str) -> Result<u32, Error> {
        self.vr(name, BaseType::Real)
    }
    fn set_reals(&self, vr: &[u32], v: &[f64]) -> Result<Status, Error> {
        self.set_real(vr, v)
    }
    fn get_reals(&self, vr: &[u32], v: &mut [f64]) -> Result<Status, Error> {
        self.get_real(vr, v)
    }
}

impl Reals for Instance3 {
    fn real_vr(&self, name: &str) -> Result<u32, Error> {
        self.vr(name, BaseType::Float64)
    }
    fn set_reals(&self, vr: &[u32], v: &[f64]) -> Result<Status, Error> {
        self.set_float64(vr, v)
    }
    fn get_reals(&self, vr: &[u32], v: &mut [f64]) -> Result<Status, Error> {
        self.get_float64(vr, v)
    }
}

/// The value references of `tau_drive` and `tau_steer`.
pub fn input_vrs(m: &impl Reals) -> Result<[u32; 2], Error> {
    Ok([m.real_vr("tau_drive")?, m.real_vr("tau_steer")?])
}

/// Every public output: the FMU's outputs plus the inputs in force.
pub fn output_vrs(m: &impl Reals) -> Result<Vec<u32>, Error> {
    Outputs::names().map(|n| m.real_vr(n)).collect()
}

/// A Co-Simulation instance (FMI 2 or FMI 3) as a stepper: communication
/// points where the caller steps.
pub struct CoSimulation<'a, I> {
    m: &'a I,
    in_vr: [u32; 2],
    out_vr: Vec<u32>,
    t: f64,
    /// Steps that ended with a warning (the FMU's one warning of a step is the contact check).
    pub warnings: u64,
    warning: Option<String>,
}

impl<'a, I: Reals> CoSimulation<'a, I> {
    /// Step the initialized instance `m`, which is at time `t`.
    pub fn new(m: &'a I, t: f64) -> Result<Self, Error> {
        Ok(CoSimulation { m, in_vr: input_vrs(m)?, out_vr: output_vrs(m)?, t, warnings: 0, warning: None })
    }
}

fn read_outputs(m: &impl Reals, out_vr: &[u32]) -> Result<Outputs, Error> {
    let mut v = [0.0; N_OUTPUTS];
    m.get_reals(out_vr, &mut v)?;
    Ok(Outputs::from_array(&v))
}

/// One communication step of a Co-Simulation instance, as each FMI version
/// does it: `Ok(Some(text))` when the step ended with a warning (the FMU's
/// one warning of a step is the contact check).
pub trait CoSimulationStep {
    /// DoStep from `t` by `dt`.
    fn co_simulation_step(&self, t: f64, dt: f64) -> Result<Option<String>, StepperError>;
}

impl CoSimulationStep for Instance {
    fn co_simulation_step(&self, t: f64, dt: f64) -> Result<Option<String>, StepperError> {
        match self.do_step(t, dt, true) {
            Ok(Status::Warning) => {
                Ok(Some(format!("fmi2DoStep returned a warning: {}", self.messages().last().map_or("", |m| &m.text))))
            }
            Ok(_) => Ok(None),
            Err(source) if source.status() == Some(Status::Discard) => {
                let last = self.real_status(StatusKind::LastSuccessfulTime)?;
                let terminated = self.boolean_status(StatusKind::Terminated)?;
                let _ = self.terminate();
                Err(StepperError::Discarded { t, last, terminated, source })
            }
            Err(e) => Err(e.into()),
        }
    }
}

impl CoSimulationStep for Instance3 {
    fn co_simulation_step(&self, t: f64, dt: f64) -> Result<Option<String>, StepperError> {
        let before = self.messages().len();
        match self.do_step(t, dt, true) {
            Ok(r) if r.terminate_simulation || r.early_return => Err(StepperError::Stopped {
                t,
                terminate: r.terminate_simulation,
                early: r.early_return,
                last: r.last_successful_time,
            }),
            Ok(_) if self.messages().len() > before => {
                Ok(Some(format!("fmi3DoStep returned a warning: {}", self.messages().last().map_or("", |m| &m.text))))
            }
            Ok(_) => Ok(None),
            Err(source) if source.status() == Some(Status::Discard) => {
                let _ = self.terminate();
                Err(StepperError::Discarded { t, last: f64::NAN, terminated: false, source })
            }
            Err(e) => Err(e.into()),
        }
    }
}

impl<I: Reals + CoSimulationStep> Stepper for CoSimulation<'_, I> {
    type Error = StepperError;

    fn set_inputs(&mut self, i: Inputs) -> Result<(), StepperError> {
        self.m.set_reals(&self.in_vr, &[i.tau_drive, i.tau_steer])?;
        Ok(())
    }

    /// The inputs are already in force: they were set before the step.
    fn step(&mut self, dt: f64, _inputs: Inputs) -> Result<(), StepperError> {
        if let Some(text) = self.m.co_simulation_step(self.t, dt)? {
            self.warnings += 1;
            self.warning = Some(text);
        }
        self.t += dt;
        Ok(())
    }

    fn outputs(&mut self) -> Result<Outputs, StepperError> {
        Ok(read_outputs(self.m, &self.out_vr)?)
    }

    fn contact_warning(&mut self) -> Option<String> {
        self.warning.take()
    }
}

/// A Model Exchange instance, integrated by the master, as a stepper.
pub struct ModelExchange<'a, M: MeInstance> {
    d: MeDriver<'a, M>,
    in_vr: [u32; 2],
    out_vr: Vec<u32>,
}

impl<'a, M: MeInstance + Reals> ModelExchange<'a, M> {
    /// Step the instance `d` integrates.
    pub fn new(d: MeDriver<'a, M>) -> Result<Self, Error> {
        let m = d.instance();
        Ok(ModelExchange { in_vr: input_vrs(m)?, out_vr: output_vrs(m)?, d })
    }

    /// The driver (its counters: [`MeDriver::stats`]).
    pub fn driver(&self) -> &MeDriver<'a, M> {
        &self.d
    }
}

impl<M: MeInstance + Reals> Stepper for ModelExchange<'_, M> {
    type Error = StepperError;

    /// An input switch is a discontinuity: the inputs change in Event Mode.
    fn set_inputs(&mut self, i: Inputs) -> Result<(), StepperError> {
        let vr = self.in_vr;
        self.d.in_event_mode(|m| m.set_reals(&vr, &[i.tau_drive, i.tau_steer]).map(drop))?;
        Ok(())
    }

    fn step(&mut self, dt: f64, _inputs: Inputs) -> Result<(), StepperError> {
        let t_end = self.d.time() + dt;
        self.d.advance_to(t_end)?;
        Ok(())
    }

    fn outputs(&mut self) -> Result<Outputs, StepperError> {
        Ok(read_outputs(self.d.instance(), &self.out_vr)?)
    }
}
