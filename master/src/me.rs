//! Model Exchange: the master integrates the FMU's continuous states with
//! the plant's adaptive Dormand–Prince 5(4) ([`spherebot_plant::chartfree::Dopri5`]),
//! for FMI 2 and FMI 3 alike ([`MeInstance`]).
//!
//! The protocol, per accepted integrator step (standard §3.2 of FMI 2, the
//! Model Exchange chapter of FMI 3):
//!
//! 1. every stage: `SetTime`, `SetContinuousStates`, `GetDerivatives`;
//! 2. after an accepted step (the FMU's last evaluated point is the step's
//!    end, dopri5's first-same-as-last stage): `GetEventIndicators` (a sign
//!    change is a state event, which this master does not locate: it stops
//!    with [`MeError::StateEvent`]), then `CompletedIntegratorStep`; if the FMU
//!    asks for Event Mode: `EnterEventMode`, `NewDiscreteStates` /
//!    `UpdateDiscreteStates` until no further update is needed, the states
//!    read again if `valuesOfContinuousStatesChanged`, `EnterContinuousTimeMode`,
//!    and the derivative recomputed there, so the integrator continues from
//!    the FMU's new states;
//! 3. time events (`nextEventTime`) end an integration interval exactly there,
//!    and so do the master's own output points and input switches (the inputs
//!    change in Event Mode).
//!
//! Mechanically, step 2 runs in [`OdeSystem::project`], the hook the plant's
//! integrator calls after each accepted step, so the integrator is the
//! plant's own, unchanged. The FMU's time is carried as one more state
//! component with derivative 1 (its embedded error estimate is exactly 0).
//!
//! **Directional derivatives are not used here, on purpose.** Dormand–Prince
//! is explicit: it never solves a linear system, so a Jacobian has no place
//! in a step. Its step-size control needs only the embedded error estimate;
//! its starting step estimates the second derivative from one extra
//! derivative evaluation, once per interval, where a J·f product would cost
//! about as much. They would pay off in an implicit (Rosenbrock or BDF)
//! integrator for stiff FMUs; the spherical robot is not stiff at the
//! scenarios' tolerances (dopri5 takes steps of milliseconds to tens of
//! milliseconds on paper-fig3), so none is built.

use std::cell::{Cell, RefCell};

use spherebot_plant::chartfree::{Dopri5, Dopri5Memory, OdeError, OdeSystem};

use crate::error::Error;
use crate::fmi2::Instance;
use crate::fmi3::Instance3;

/// What the event iteration reports, for FMI 2 and FMI 3 alike.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscreteUpdate {
    /// Another update is needed before leaving Event Mode.
    pub again: bool,
    /// The FMU asks to end the simulation.
    pub terminate: bool,
    /// The continuous states changed.
    pub states_changed: bool,
    /// The next time event, if any.
    pub next_event_time: Option<f64>,
}

/// The Model Exchange calls the integrator makes: implemented by the FMI 2 [`Instance`] and
/// the FMI 3 [`Instance3`].
pub trait MeInstance {
    /// `SetTime`.
    fn me_set_time(&self, t: f64) -> Result<(), Error>;
    /// `SetContinuousStates`.
    fn me_set_states(&self, x: &[f64]) -> Result<(), Error>;
    /// `GetDerivatives` / `GetContinuousStateDerivatives`.
    fn me_derivatives(&self, dx: &mut [f64]) -> Result<(), Error>;
    /// `GetContinuousStates`.
    fn me_states(&self, x: &mut [f64]) -> Result<(), Error>;
    /// `GetEventIndicators`.
    fn me_event_indicators(&self, z: &mut [f64]) -> Result<(), Error>;
    /// `CompletedIntegratorStep` (no rollback before this point): (enter Event Mode, terminate).
    fn me_completed_step(&self) -> Result<(bool, bool), Error>;
    /// `EnterEventMode`.
    fn me_enter_event_mode(&self) -> Result<(), Error>;
    /// `NewDiscreteStates` / `UpdateDiscreteStates`.
    fn me_update_discrete(&self) -> Result<DiscreteUpdate, Error>;
    /// `EnterContinuousTimeMode`.
    fn me_enter_continuous_time_mode(&self) -> Result<(), Error>;
}

/// `MeInstance` for an FMI instance type: the calls of the same name in both versions, and the
/// two that differ (the derivatives, and the event update with its "again" flag).
macro_rules! me_instance {
    ($ty:ty, $derivatives:ident, $update:ident, $again:ident) => {
        impl MeInstance for $ty {
            fn me_set_time(&self, t: f64) -> Result<(), Error> {
                self.set_time(t).map(drop)
            }
            fn me_set_states(&self, x: &[f64]) -> Result<(), Error> {
                self.set_continuous_states(x).map(drop)
            }
            fn me_derivatives(&self, dx: &mut [f64]) -> Result<(), Error> {
                self.$derivatives(dx).map(drop)
            }
            fn me_states(&self, x: &mut [f64]) -> Result<(), Error> {
                self.get_continuous_states(x).map(drop)
            }
            fn me_event_indicators(&self, z: &mut [f64]) -> Result<(), Error> {
                self.get_event_indicators(z).map(drop)
            }
            fn me_completed_step(&self) -> Result<(bool, bool), Error> {
                self.completed_integrator_step(true)
            }
            fn me_enter_event_mode(&self) -> Result<(), Error> {
                self.enter_event_mode().map(drop)
            }
            fn me_update_discrete(&self) -> Result<DiscreteUpdate, Error> {
                let e = self.$update()?;
                Ok(DiscreteUpdate {
                    again: e.$again,
                    terminate: e.terminate_simulation,
                    states_changed: e.values_of_continuous_states_changed,
                    next_event_time: e.next_event_time,
                })
            }
            fn me_enter_continuous_time_mode(&self) -> Result<(), Error> {
                self.enter_continuous_time_mode().map(drop)
            }
        }
    };
}

me_instance!(Instance, get_derivatives, new_discrete_states, new_discrete_states_needed);
me_instance!(Instance3, get_continuous_state_derivatives, update_discrete_states, discrete_states_need_update);

/// Why a Model Exchange run stopped.
#[derive(Debug, thiserror::Error)]
pub enum MeError {
    /// The FMU refused a call.
    #[error(transparent)]
    Fmu(#[from] Error),
    /// The FMU returned a non-finite derivative.
    #[error("the FMU returned a non-finite derivative of state {index} at t = {time} s")]
    NonFiniteDerivative {
        /// The state's position in the state vector.
        index: usize,
        /// Time, s.
        time: f64,
    },
    /// An event indicator changed sign.
    #[error("event indicator {index} changed sign between t = {from} s and t = {to} s: this master does not locate state events")]
    StateEvent {
        /// The indicator's position.
        index: usize,
        /// Start of the step, s.
        from: f64,
        /// End of the step, s.
        to: f64,
    },
    /// The FMU asked to terminate.
    #[error("the FMU asked to terminate the simulation at t = {0} s")]
    Terminated(f64),
    /// The event iteration did not converge.
    #[error("the event iteration at t = {time} s did not converge in {max} updates")]
    EventIteration {
        /// Time, s.
        time: f64,
        /// The limit.
        max: usize,
    },
    /// The integrator failed (step size collapsed, too many steps).
    #[error("the integrator failed")]
    Integrator(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The FMU has more continuous states than this master integrates.
    #[error("the FMU has {0} continuous states; this master integrates 1 to {MAX_STATES}")]
    TooManyStates(usize),
    /// The number of states differs between the model description and the FMU.
    #[error("the model description declares {declared} continuous states, the FMU has {actual}")]
    StateCount {
        /// From `<ModelStructure>`.
        declared: usize,
        /// From the FMU.
        actual: usize,
    },
}

/// The most continuous states the driver integrates (the integrator's length is a
/// compile-time constant; every length up to this one is compiled in).
pub const MAX_STATES: usize = 24;

/// Most `NewDiscreteStates` calls in one event iteration.
pub const MAX_EVENT_ITERATIONS: usize = 100;

/// Counters of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeStats {
    /// `GetDerivatives` calls.
    pub derivative_calls: u64,
    /// Accepted integrator steps (each followed by `CompletedIntegratorStep`).
    pub accepted_steps: u64,
    /// Rejected integrator steps.
    pub rejected_steps: u64,
    /// Event iterations (Event Mode entered), including those at input changes and time
    /// events.
    pub events: u64,
    /// Event iterations that changed the continuous states.
    pub state_resets: u64,
}

/// The integration of one ME instance: its states and time, the integrator's memory, counters.
pub struct MeDriver<'a, M: MeInstance> {
    m: &'a M,
    /// The integrator's settings.
    pub settings: Dopri5,
    needs_completed_step: bool,
    x: Vec<f64>,
    z: Vec<f64>,
    t: f64,
    mem: Dopri5Memory,
    next_event: Option<f64>,
    stats: MeStats,
}

/// The error the integrator sees when an FMU call failed (the cause is kept by the driver).
#[derive(Debug, thiserror::Error)]
#[error("an FMU call failed")]
struct CallFailed;

/// The FMU as an autonomous [`OdeSystem`] of its states and time (the last component).
struct System<'s, 'a, M: MeInstance> {
    m: &'a M,
    n: usize,
    nz: usize,
    needs_completed_step: bool,
    z: RefCell<&'s mut Vec<f64>>,
    calls: Cell<u64>,
    events: Cell<u64>,
    resets: Cell<u64>,
    t_prev: Cell<f64>,
    failure: RefCell<Option<MeError>>,
    next_event: Cell<Option<f64>>,
}

impl<M: MeInstance> System<'_, '_, M> {
    fn fail(&self, e: MeError) {
        let mut f = self.failure.borrow_mut();
        if f.is_none() {
            *f = Some(e);
        }
    }

    fn eval(&self, x: &[f64], t: f64, dx: &mut [f64]) -> Result<(), MeError> {
        self.m.me_set_time(t)?;
        self.m.me_set_states(x)?;
        self.calls.set(self.calls.get() + 1);
        self.m.me_derivatives(dx)?;
        if let Some(index) = dx.iter().position(|d| !d.is_finite()) {
            return Err(MeError::NonFiniteDerivative { index, time: t });
        }
        Ok(())
    }

    /// After an accepted step ending at `t` with states `x` (the FMU's current point).
    fn completed(&self, x: &mut [f64], t: f64) -> Result<bool, MeError> {
        if self.nz > 0 {
            let mut z = self.z.borrow_mut();
            let mut z1 = vec![0.0; self.nz];
            self.m.me_event_indicators(&mut z1)?;
            if let Some(index) = z.iter().zip(&z1).position(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
                return Err(MeError::StateEvent { index, from: self.t_prev.get(), to: t });
            }
            **z = z1;
        }
        self.t_prev.set(t);
        if !self.needs_completed_step {
            return Ok(false);
        }
        let (enter, terminate) = self.m.me_completed_step()?;
        if terminate {
            return Err(MeError::Terminated(t));
        }
        if !enter {
            return Ok(false);
        }
        self.m.me_enter_event_mode()?;
        let (changed, next) = event_iteration(self.m, t)?;
        self.events.set(self.events.get() + 1);
        if changed {
            self.resets.set(self.resets.get() + 1);
            self.m.me_states(x)?;
        }
        if next.is_some() {
            self.next_event.set(next);
        }
        self.m.me_enter_continuous_time_mode()?;
        Ok(changed)
    }
}

/// `NewDiscreteStates` until no more are needed: (states changed, next time event).
fn event_iteration<M: MeInstance>(m: &M, t: f64) -> Result<(bool, Option<f64>), MeError> {
    let mut changed = false;
    for _ in 0..MAX_EVENT_ITERATIONS {
        let u = m.me_update_discrete()?;
        if u.terminate {
            return Err(MeError::Terminated(t));
        }
        changed |= u.states_changed;
        if !u.again {
            return Ok((changed, u.next_event_time));
        }
    }
    Err(MeError::EventIteration { time: t, max: MAX_EVENT_ITERATIONS })
}

impl<M: MeInstance, const N: usize> OdeSystem<N> for System<'_, '_, M> {
    type Error = CallFailed;

    fn rhs(&self, y: &[f64; N]) -> Result<[f64; N], CallFailed> {
        if self.failure.borrow().as_ref().is_some_and(|e| !matches!(e, MeError::NonFiniteDerivative { .. })) {
            return Err(CallFailed);
        }
        let n = self.n;
        let mut dy = [0.0; N];
        match self.eval(&y[..n], y[n], &mut dy[..n]) {
            Ok(()) => {
                dy[n] = 1.0;
                Ok(dy)
            }
            Err(e) => {
                // A non-finite derivative is a rejected trial: a smaller step may succeed; the
                // last such cause is kept for the report.
                if matches!(e, MeError::NonFiniteDerivative { .. }) {
                    *self.failure.borrow_mut() = Some(e);
                } else {
                    self.fail(e);
                }
                Err(CallFailed)
            }
        }
    }

    fn project(&self, y: &mut [f64; N], dy: &mut [f64; N]) {
        if self.failure.borrow().as_ref().is_some_and(|e| !matches!(e, MeError::NonFiniteDerivative { .. })) {
            return;
        }
        *self.failure.borrow_mut() = None;
        let n = self.n;
        let t = y[n];
        let r = self.completed(&mut y[..n], t).and_then(|changed| {
            if changed {
                // Continue from the FMU's new states with their derivative.
                self.eval(&y[..n], t, &mut dy[..n])?;
            }
            Ok(())
        });
        if let Err(e) = r {
            self.fail(e);
        }
    }
}

macro_rules! dispatch {
    ($n:expr, $f:ident, $($k:literal)*) => {
        match $n {
            $( $k => $f::<M, $k>, )*
            _ => unreachable!("checked against MAX_STATES"),
        }
    };
}

impl<'a, M: MeInstance> MeDriver<'a, M> {
    /// Take over an instance right after `ExitInitializationMode` (in Event Mode): run the
    /// event iteration, enter Continuous-Time Mode and read the `n` states and `nz` event
    /// indicators. `needs_completed_step` comes from the model description.
    pub fn start(
        m: &'a M,
        n: usize,
        nz: usize,
        needs_completed_step: bool,
        settings: Dopri5,
        t0: f64,
    ) -> Result<MeDriver<'a, M>, MeError> {
        if n == 0 || n > MAX_STATES {
            return Err(MeError::TooManyStates(n));
        }
        let mut d = MeDriver {
            m,
            settings,
            needs_completed_step,
            x: vec![0.0; n],
            z: vec![0.0; nz],
            t: t0,
            mem: Dopri5Memory::default(),
            next_event: None,
            stats: MeStats::default(),
        };
        d.event(false)?;
        Ok(d)
    }

    /// The event iteration (Event Mode entered first if `enter`), then Continuous-Time Mode
    /// with the states and event indicators read again.
    fn event(&mut self, enter: bool) -> Result<(), MeError> {
        if enter {
            self.m.me_enter_event_mode()?;
        }
        let (changed, next) = event_iteration(self.m, self.t)?;
        self.stats.events += 1;
        self.stats.state_resets += changed as u64;
        self.next_event = next;
        self.m.me_enter_continuous_time_mode()?;
        self.m.me_states(&mut self.x)?;
        if !self.z.is_empty() {
            self.m.me_event_indicators(&mut self.z)?;
        }
        Ok(())
    }

    /// Change inputs (or anything else `change` does) in Event Mode at the current time, as a
    /// discontinuity: `EnterEventMode`, `change`, the event iteration, `EnterContinuousTimeMode`.
    pub fn in_event_mode(&mut self, change: impl FnOnce(&M) -> Result<(), Error>) -> Result<(), MeError> {
        self.m.me_enter_event_mode()?;
        change(self.m)?;
        self.event(false)
    }

    /// Integrate to `t_end`, stopping at time events on the way. Afterwards the FMU holds the
    /// states at `t_end` (for reading outputs).
    pub fn advance_to(&mut self, t_end: f64) -> Result<(), MeError> {
        while self.t < t_end {
            let stop = match self.next_event {
                Some(te) if te > self.t && te < t_end => te,
                _ => t_end,
            };
            self.integrate(stop)?;
            if stop < t_end || self.next_event.is_some_and(|te| te <= stop) {
                // A time event at `stop`.
                self.m.me_set_time(stop)?;
                self.m.me_set_states(&self.x)?;
                self.event(true)?;
            }
        }
        Ok(())
    }

    fn integrate(&mut self, t_end: f64) -> Result<(), MeError> {
        let n = self.x.len();
        let f = dispatch!(n + 1, integrate_n, 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25);
        f(self, t_end)
    }

    /// The instance driven.
    pub fn instance(&self) -> &'a M {
        self.m
    }

    /// The states now.
    pub fn states(&self) -> &[f64] {
        &self.x
    }

    /// The time now, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The counters so far.
    pub fn stats(&self) -> MeStats {
        self.stats
    }
}

fn integrate_n<M: MeInstance, const N: usize>(d: &mut MeDriver<'_, M>, t_end: f64) -> Result<(), MeError> {
    let n = N - 1;
    let mut y = [0.0; N];
    y[..n].copy_from_slice(&d.x);
    y[n] = d.t;
    let t0 = d.t;
    let mut z = std::mem::take(&mut d.z);
    let sys = System {
        m: d.m,
        n,
        nz: z.len(),
        needs_completed_step: d.needs_completed_step,
        z: RefCell::new(&mut z),
        calls: Cell::new(0),
        events: Cell::new(0),
        resets: Cell::new(0),
        t_prev: Cell::new(t0),
        failure: RefCell::new(None),
        next_event: Cell::new(None),
    };
    let mut mem = d.mem;
    let before = (mem.accepted, mem.rejected);
    let r = d.settings.integrate(&sys, &mut mem, t0, t_end - t0, &mut y, |_| {});
    d.stats.derivative_calls += sys.calls.get();
    d.stats.events += sys.events.get();
    d.stats.state_resets += sys.resets.get();
    let failure = sys.failure.into_inner();
    let next = sys.next_event.get();
    d.z = z;
    if let Some(e) = failure {
        return Err(e);
    }
    r.map_err(|e| match e {
        OdeError::Rhs { .. } => MeError::Integrator(Box::new(CallFailed)),
        OdeError::ToleranceNotMet { time, step } => MeError::Integrator(
            format!("the tolerance cannot be met at t = {time} s: the step size fell to {step} s").into(),
        ),
        OdeError::TooManySteps { max, time } => {
            MeError::Integrator(format!("more than {max} internal steps at t = {time} s").into())
        }
    })?;
    d.stats.accepted_steps += mem.accepted - before.0;
    d.stats.rejected_steps += mem.rejected - before.1;
    d.mem = mem;
    d.x.copy_from_slice(&y[..n]);
    d.t = t_end;
    if next.is_some() {
        d.next_event = next;
    }
    // The FMU's last point may be a rejected trial's stage only if the integrator failed; after
    // success it is the last accepted step's end (or its event update), i.e. (t_end, x). Set it
    // explicitly all the same, so outputs read now belong to exactly this point.
    d.m.me_set_time(t_end)?;
    d.m.me_set_states(&d.x)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    /// A model-exchange model in Rust: the oscillator x' = v, v' = −x on the unit circle,
    /// which asks for a step event whenever its radius drifts by more than `tol` and
    /// projects back in `NewDiscreteStates` (the quaternion case in miniature), and has a time
    /// event at `t_kick` where v jumps by `kick`. It records the call sequence.
    struct Osc {
        t: Cell<f64>,
        x: RefCell<[f64; 2]>,
        mode: Cell<&'static str>,
        tol: f64,
        t_kick: f64,
        kick: f64,
        kicked: Cell<bool>,
        pending_projection: Cell<bool>,
        radius: Cell<f64>,
        log: RefCell<Vec<&'static str>>,
        indicator: Option<f64>,
    }

    fn call_err(function: &'static str) -> Error {
        Error::Call { function, instance: "osc".into(), status: crate::Status::Error, messages: Default::default() }
    }

    impl Osc {
        fn new(tol: f64, t_kick: f64, kick: f64) -> Osc {
            Osc {
                t: Cell::new(0.0),
                x: RefCell::new([1.0, 0.0]),
                mode: Cell::new("event"),
                tol,
                t_kick,
                kick,
                kicked: Cell::new(false),
                pending_projection: Cell::new(false),
                radius: Cell::new(1.0),
                log: RefCell::new(Vec::new()),
                indicator: None,
            }
        }
        fn need(&self, mode: &'static str, f: &'static str) -> Result<(), Error> {
            self.log.borrow_mut().push(f);
            if self.mode.get() == mode {
                Ok(())
            } else {
                Err(call_err(f))
            }
        }
    }

    impl MeInstance for Osc {
        fn me_set_time(&self, t: f64) -> Result<(), Error> {
            self.t.set(t);
            Ok(())
        }
        fn me_set_states(&self, x: &[f64]) -> Result<(), Error> {
            self.need("ct", "set_states")?;
            self.x.borrow_mut().copy_from_slice(x);
            Ok(())
        }
        fn me_derivatives(&self, dx: &mut [f64]) -> Result<(), Error> {
            let x = *self.x.borrow();
            dx.copy_from_slice(&[x[1], -x[0]]);
            Ok(())
        }
        fn me_states(&self, x: &mut [f64]) -> Result<(), Error> {
            x.copy_from_slice(&*self.x.borrow());
            Ok(())
        }
        fn me_event_indicators(&self, z: &mut [f64]) -> Result<(), Error> {
            // x − c: crosses zero when x passes c.
            z[0] = self.x.borrow()[0] - self.indicator.unwrap_or(0.0);
            Ok(())
        }
        fn me_completed_step(&self) -> Result<(bool, bool), Error> {
            self.need("ct", "completed")?;
            let x = *self.x.borrow();
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            self.pending_projection.set((r - self.radius.get()).abs() > self.tol);
            Ok((self.pending_projection.get(), false))
        }
        fn me_enter_event_mode(&self) -> Result<(), Error> {
            self.need("ct", "enter_event")?;
            self.mode.set("event");
            Ok(())
        }
        fn me_update_discrete(&self) -> Result<DiscreteUpdate, Error> {
            self.need("event", "update")?;
            let mut u = DiscreteUpdate::default();
            if self.pending_projection.replace(false) {
                let mut x = self.x.borrow_mut();
                let r = (x[0] * x[0] + x[1] * x[1]).sqrt() / self.radius.get();
                x[0] /= r;
                x[1] /= r;
                u.states_changed = true;
                // A second pass is asked for, to exercise the iteration.
                u.again = true;
            }
            if !self.kicked.get() && self.t.get() >= self.t_kick {
                self.kicked.set(true);
                let mut x = self.x.borrow_mut();
                x[1] += self.kick;
                self.radius.set((x[0] * x[0] + x[1] * x[1]).sqrt());
                u.states_changed = true;
            }
            if !self.kicked.get() {
                u.next_event_time = Some(self.t_kick);
            }
            Ok(u)
        }
        fn me_enter_continuous_time_mode(&self) -> Result<(), Error> {
            self.need("event", "enter_ct")?;
            self.mode.set("ct");
            Ok(())
        }
    }

    fn settings() -> Dopri5 {
        Dopri5 { rtol: 1e-10, atol: 1e-10, h_max: 0.05, ..Dopri5::default() }
    }

    #[test]
    fn integrates_to_the_exact_solution_through_step_and_time_events() {
        // Projection when the radius drifts by 1e-15 (so: often), a kick of v by 0.5 at t = 1.3.
        let osc = Osc::new(1e-15, 1.3, 0.5);
        let mut d = MeDriver::start(&osc, 2, 0, true, settings(), 0.0).unwrap();
        let mut t = 0.0;
        for k in 1..=300 {
            let target = k as f64 * 0.01;
            d.advance_to(target).unwrap();
            t = target;
            let x = d.states();
            // Exact: cos t before the kick; after it the circle of the kicked state.
            let (e0, e1) = if t < 1.3 {
                (t.cos(), -t.sin())
            } else {
                let (a, b) = (1.3f64.cos(), -1.3f64.sin() + 0.5);
                let s = t - 1.3;
                (a * s.cos() + b * s.sin(), -a * s.sin() + b * s.cos())
            };
            assert!((x[0] - e0).abs() < 1e-8 && (x[1] - e1).abs() < 1e-8, "t = {t}: {x:?} vs ({e0}, {e1})");
        }
        assert_eq!(d.time(), t);
        let s = d.stats();
        assert!(s.accepted_steps > 50, "{s:?}");
        assert!(s.state_resets >= 10 && s.events > s.state_resets, "the kick and projections: {s:?}");
        assert!(s.derivative_calls >= 6 * s.accepted_steps, "{s:?}");
        // The time event ended an integration interval exactly at 1.3 and was handled there.
        assert!(osc.kicked.get());
        // Every ME call came in its mode (the mock errs otherwise) and projection events happened.
        let log = osc.log.borrow();
        assert!(log.windows(2).any(|w| w == ["enter_event", "update"]));
        assert!(log.iter().filter(|&&f| f == "completed").count() as u64 == s.accepted_steps);
    }

    #[test]
    fn a_state_event_is_reported_not_stepped_over() {
        let mut osc = Osc::new(1.0, 1e9, 0.0);
        osc.indicator = Some(0.0);
        let mut d = MeDriver::start(&osc, 2, 1, true, settings(), 0.0).unwrap();
        // x = cos t crosses 0 at pi/2.
        let e = d.advance_to(2.0).unwrap_err();
        match e {
            MeError::StateEvent { index: 0, from, to } => {
                assert!(from <= std::f64::consts::FRAC_PI_2 && std::f64::consts::FRAC_PI_2 <= to, "{from} {to}")
            }
            e => panic!("{e}"),
        }
    }

    #[test]
    fn a_refused_call_stops_the_run_with_the_fmu_error() {
        let osc = Osc::new(1.0, 1e9, 0.0);
        let mut d = MeDriver::start(&osc, 2, 0, true, settings(), 0.0).unwrap();
        d.advance_to(0.1).unwrap();
        // Break the mode: the next SetContinuousStates is refused.
        osc.mode.set("event");
        let e = d.advance_to(0.2).unwrap_err();
        assert!(matches!(e, MeError::Fmu(Error::Call { function: "set_states", .. })), "{e}");
        assert!(matches!(MeDriver::start(&osc, 0, 0, true, settings(), 0.0), Err(MeError::TooManyStates(0))));
        assert!(matches!(
            MeDriver::start(&osc, MAX_STATES + 1, 0, true, settings(), 0.0),
            Err(MeError::TooManyStates(_))
        ));
    }
}
