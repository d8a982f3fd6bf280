//! The goals of the node's `SimulateSteps` action server, without the
//! transport: at most one running goal (its steps are the node's running
//! job), the finished goals kept for their results, the cancel rule of
//! action_msgs/srv/CancelGoal and the feedback rate limit. `W` is a waiting
//! `get_result` request (a Zenoh query in the node).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::msgs::{
    CancelGoalResponse, GoalInfo, GoalStatus, GoalStatusArray, SimResult, SimulateStepsGetResultResponse,
    SimulateStepsResult, Time, Uuid,
};

/// A finished goal's result is kept this long (wall clock) for `get_result`
/// and listed this long on the status topic.
pub const RESULT_RETENTION: Duration = Duration::from_secs(60);

/// At most this many finished goals are kept (the oldest goes first).
pub const RESULT_KEEP: usize = 32;

/// At most this many `get_result` requests wait for the running goal; one
/// more is answered at once (status EXECUTING, RESULT_OPERATION_FAILED "busy").
pub const WAITING_RESULTS: usize = 64;

/// Feedback is published at most once per this period while a goal runs
/// (plus once when it ends).
pub const FEEDBACK_PERIOD: Duration = Duration::from_millis(100);

struct Running<W> {
    info: GoalInfo,
    status: i8,
    next_feedback: Instant,
    waiting: Vec<W>,
}

struct Finished {
    info: GoalInfo,
    status: i8,
    result: SimResult,
    at: Instant,
}

/// What `get_result` finds for a goal id.
pub enum Lookup {
    /// The goal runs: the request waits for its end.
    Running,
    /// The goal's final status and result.
    Done(SimulateStepsGetResultResponse),
    /// Not a goal of this server (or its result expired).
    Unknown,
}

/// The goal table.
pub struct Goals<W> {
    running: Option<Running<W>>,
    finished: VecDeque<Finished>,
}

impl<W> Default for Goals<W> {
    fn default() -> Self {
        Goals { running: None, finished: VecDeque::new() }
    }
}

fn is_zero(t: Time) -> bool {
    t.sec == 0 && t.nanosec == 0
}

fn not_after(a: Time, b: Time) -> bool {
    (a.sec, a.nanosec) <= (b.sec, b.nanosec)
}

impl<W> Goals<W> {
    /// A goal with this id is running or kept.
    pub fn known(&self, id: &Uuid) -> bool {
        self.running.as_ref().is_some_and(|r| r.info.goal_id == *id)
            || self.finished.iter().any(|f| f.info.goal_id == *id)
    }

    /// The running goal's id.
    pub fn running(&self) -> Option<Uuid> {
        self.running.as_ref().map(|r| r.info.goal_id)
    }

    /// Start an accepted goal (status EXECUTING); its first feedback is due one
    /// [`FEEDBACK_PERIOD`] from `now`.
    pub fn start(&mut self, info: GoalInfo, now: Instant) {
        self.running = Some(Running {
            info,
            status: GoalStatus::EXECUTING,
            next_feedback: now + FEEDBACK_PERIOD,
            waiting: vec![],
        });
    }

    /// Record an accepted goal that ends at once (it never runs).
    pub fn finished_at_once(&mut self, info: GoalInfo, status: i8, result: SimResult, now: Instant) {
        self.keep(Finished { info, status, result, at: now });
    }

    fn keep(&mut self, f: Finished) {
        if self.finished.len() == RESULT_KEEP {
            self.finished.pop_front();
        }
        self.finished.push_back(f);
    }

    /// Mark the running goal CANCELING.
    pub fn canceling(&mut self) {
        if let Some(r) = self.running.as_mut() {
            r.status = GoalStatus::CANCELING;
        }
    }

    /// End the running goal with `status` and `result`: it is kept, and the
    /// `get_result` requests that waited for it are returned with its answer.
    pub fn end(&mut self, status: i8, result: SimResult, now: Instant) -> (Vec<W>, SimulateStepsGetResultResponse) {
        let Some(r) = self.running.take() else {
            return (vec![], SimulateStepsGetResultResponse::default());
        };
        let answer = SimulateStepsGetResultResponse { status, result: SimulateStepsResult { result: result.clone() } };
        self.keep(Finished { info: r.info, status, result, at: now });
        (r.waiting, answer)
    }

    /// What `get_result` for `id` comes to.
    pub fn lookup(&self, id: &Uuid) -> Lookup {
        if self.running.as_ref().is_some_and(|r| r.info.goal_id == *id) {
            return Lookup::Running;
        }
        match self.finished.iter().rev().find(|f| f.info.goal_id == *id) {
            Some(f) => Lookup::Done(SimulateStepsGetResultResponse {
                status: f.status,
                result: SimulateStepsResult { result: f.result.clone() },
            }),
            None => Lookup::Unknown,
        }
    }

    /// Let `w` wait for the running goal's end; `Err(w)` when
    /// [`WAITING_RESULTS`] wait already (or nothing runs).
    pub fn wait(&mut self, w: W) -> Result<(), W> {
        match self.running.as_mut() {
            Some(r) if r.waiting.len() < WAITING_RESULTS => {
                r.waiting.push(w);
                Ok(())
            }
            _ => Err(w),
        }
    }

    /// The answer to a cancel request by action_msgs/srv/CancelGoal's rule
    /// (zero id and zero stamp: every goal; zero id, a stamp: every goal
    /// accepted at or before it; an id: that goal, and with a stamp also
    /// every goal accepted at or before it). Only a running goal can be
    /// cancelled; the response lists it if it is.
    pub fn cancel(&self, req: &GoalInfo) -> CancelGoalResponse {
        let zero_id = req.goal_id == Uuid::default();
        let hit = self.running.as_ref().filter(|r| {
            let by_id = !zero_id && r.info.goal_id == req.goal_id;
            let by_stamp = !is_zero(req.stamp) && not_after(r.info.stamp, req.stamp);
            let all = zero_id && is_zero(req.stamp);
            by_id || by_stamp || all
        });
        if let Some(r) = hit {
            return CancelGoalResponse { return_code: CancelGoalResponse::ERROR_NONE, goals_canceling: vec![r.info] };
        }
        let return_code = if zero_id {
            CancelGoalResponse::ERROR_REJECTED
        } else if self.known(&req.goal_id) {
            CancelGoalResponse::ERROR_GOAL_TERMINATED
        } else {
            CancelGoalResponse::ERROR_UNKNOWN_GOAL_ID
        };
        CancelGoalResponse { return_code, goals_canceling: vec![] }
    }

    /// Forget finished goals older than [`RESULT_RETENTION`]; whether any went.
    pub fn expire(&mut self, now: Instant) -> bool {
        let before = self.finished.len();
        self.finished.retain(|f| now.saturating_duration_since(f.at) < RESULT_RETENTION);
        self.finished.len() != before
    }

    /// Whether a feedback of the running goal is due at `now` (then the next
    /// is due one [`FEEDBACK_PERIOD`] later).
    pub fn feedback_due(&mut self, now: Instant) -> bool {
        match self.running.as_mut() {
            Some(r) if now >= r.next_feedback => {
                r.next_feedback = now + FEEDBACK_PERIOD;
                true
            }
            _ => false,
        }
    }

    /// The status topic's message: the running goal and every kept one.
    pub fn status_array(&self) -> GoalStatusArray {
        let mut status_list: Vec<GoalStatus> =
            self.finished.iter().map(|f| GoalStatus { goal_info: f.info, status: f.status }).collect();
        if let Some(r) = &self.running {
            status_list.push(GoalStatus { goal_info: r.info, status: r.status });
        }
        GoalStatusArray { status_list }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(id: u8, sec: i32) -> GoalInfo {
        GoalInfo { goal_id: Uuid { uuid: [id; 16] }, stamp: Time { sec, nanosec: 0 } }
    }

    fn ok() -> SimResult {
        SimResult { result: SimResult::OK, error_message: String::new() }
    }

    #[test]
    fn cancel_follows_the_cancel_goal_rule() {
        let mut g: Goals<()> = Goals::default();
        let t0 = Instant::now();
        // Nothing runs: a zero id is rejected, an unknown id is unknown.
        assert_eq!(g.cancel(&GoalInfo::default()).return_code, CancelGoalResponse::ERROR_REJECTED);
        assert_eq!(g.cancel(&info(7, 0)).return_code, CancelGoalResponse::ERROR_UNKNOWN_GOAL_ID);
        g.start(info(1, 100), t0);
        // By id, by "all", by a stamp at or after its acceptance.
        for req in [info(1, 0), GoalInfo::default(), info(0, 100), info(0, 200), info(9, 100)] {
            let r = g.cancel(&req);
            assert_eq!(
                (r.return_code, r.goals_canceling),
                (CancelGoalResponse::ERROR_NONE, vec![info(1, 100)]),
                "{req:?}"
            );
        }
        // A stamp before it, or another id: not this goal.
        assert_eq!(g.cancel(&info(0, 99)).return_code, CancelGoalResponse::ERROR_REJECTED);
        assert_eq!(g.cancel(&info(2, 0)).return_code, CancelGoalResponse::ERROR_UNKNOWN_GOAL_ID);
        g.end(GoalStatus::SUCCEEDED, ok(), t0);
        assert_eq!(g.cancel(&info(1, 0)).return_code, CancelGoalResponse::ERROR_GOAL_TERMINATED);
    }

    #[test]
    fn waiting_results_are_returned_at_the_end_and_bounded() {
        let mut g: Goals<u32> = Goals::default();
        let t0 = Instant::now();
        assert_eq!(g.wait(0), Err(0), "nothing runs");
        g.start(info(1, 1), t0);
        for k in 0..WAITING_RESULTS as u32 {
            assert_eq!(g.wait(k), Ok(()));
        }
        assert_eq!(g.wait(99), Err(99));
        assert!(matches!(g.lookup(&Uuid { uuid: [1; 16] }), Lookup::Running));
        let fail = SimResult { result: SimResult::OPERATION_FAILED, error_message: "x".into() };
        let (w, answer) = g.end(GoalStatus::CANCELED, fail.clone(), t0);
        assert_eq!(w, (0..WAITING_RESULTS as u32).collect::<Vec<_>>());
        assert_eq!((answer.status, &answer.result.result), (GoalStatus::CANCELED, &fail));
        match g.lookup(&Uuid { uuid: [1; 16] }) {
            Lookup::Done(r) => assert_eq!(r, answer),
            _ => panic!("kept"),
        }
        assert!(matches!(g.lookup(&Uuid { uuid: [2; 16] }), Lookup::Unknown));
    }

    #[test]
    fn results_are_kept_for_a_bounded_time_and_count() {
        let mut g: Goals<()> = Goals::default();
        let t0 = Instant::now();
        for k in 0..(RESULT_KEEP + 3) {
            g.finished_at_once(info(k as u8, k as i32), GoalStatus::ABORTED, ok(), t0);
        }
        let list = g.status_array().status_list;
        assert_eq!(list.len(), RESULT_KEEP);
        assert_eq!(list[0].goal_info, info(3, 3), "the oldest three went first");
        assert!(!g.known(&Uuid { uuid: [0; 16] }) && g.known(&Uuid { uuid: [3; 16] }));
        assert!(!g.expire(t0 + RESULT_RETENTION - Duration::from_millis(1)));
        assert!(g.expire(t0 + RESULT_RETENTION));
        assert!(g.status_array().status_list.is_empty());
    }

    #[test]
    fn feedback_is_rate_limited() {
        let mut g: Goals<()> = Goals::default();
        let t0 = Instant::now();
        assert!(!g.feedback_due(t0));
        g.start(info(1, 1), t0);
        assert!(!g.feedback_due(t0 + FEEDBACK_PERIOD / 2));
        assert!(g.feedback_due(t0 + FEEDBACK_PERIOD));
        assert!(!g.feedback_due(t0 + FEEDBACK_PERIOD + FEEDBACK_PERIOD / 2));
        assert!(g.feedback_due(t0 + FEEDBACK_PERIOD * 2));
        let s = g.status_array().status_list;
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].status, GoalStatus::EXECUTING);
        g.canceling();
        assert_eq!(g.status_array().status_list[0].status, GoalStatus::CANCELING);
    }
}
