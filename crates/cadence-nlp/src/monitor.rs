//! The user's per-iteration callback as the backends see it: one place that stamps the time,
//! enforces a wall-time limit (for backends without one), remembers why a solve was asked to
//! stop, and keeps a panicking callback from unwinding into solver code.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use crate::eval::panic_message;
use crate::solution::{Iteration, Status};

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Stop {
    User,
    Time,
    CallbackPanic(String),
}

pub(crate) struct Monitor<'c> {
    callback: &'c mut dyn FnMut(&Iteration) -> bool,
    start: Instant,
    /// Stop once this many seconds have passed (checked at each iteration).
    deadline_s: Option<f64>,
    pub stop: Option<Stop>,
    /// Reports outside the restoration phase.
    pub regular_reports: usize,
    /// Highest iteration number reported in any phase.
    pub max_iter_seen: Option<usize>,
}

impl<'c> Monitor<'c> {
    pub fn new(callback: &'c mut dyn FnMut(&Iteration) -> bool, start: Instant, deadline_s: Option<f64>) -> Self {
        Monitor { callback, start, deadline_s, stop: None, regular_reports: 0, max_iter_seen: None }
    }

    /// Passes one iteration to the user; returns whether the solver should continue.
    pub fn report(&mut self, mut it: Iteration) -> bool {
        if self.stop.is_some() {
            // Backends may report again after a refusal (e.g. from a nested phase); keep refusing.
            return false;
        }
        it.elapsed_s = self.start.elapsed().as_secs_f64();
        if !it.restoration {
            self.regular_reports += 1;
        }
        self.max_iter_seen = Some(self.max_iter_seen.map_or(it.iter, |m| m.max(it.iter)));
        let callback = &mut self.callback;
        match catch_unwind(AssertUnwindSafe(|| callback(&it))) {
            Ok(true) => {}
            Ok(false) => self.stop = Some(Stop::User),
            Err(p) => self.stop = Some(Stop::CallbackPanic(panic_message(p))),
        }
        if self.stop.is_none() && self.deadline_s.is_some_and(|d| it.elapsed_s >= d) {
            self.stop = Some(Stop::Time);
        }
        self.stop.is_none()
    }

    /// The backend's status, unless we asked it to stop: then our reason is the true one
    /// (a backend stopped inside a nested phase may otherwise report e.g. a restoration failure).
    pub fn final_status(&self, backend_status: Status) -> Status {
        match &self.stop {
            None => backend_status,
            Some(Stop::User) => Status::UserStop,
            Some(Stop::Time) => Status::MaxTime,
            Some(Stop::CallbackPanic(why)) => Status::Other(format!("the iteration callback panicked: {why}")),
        }
    }
}
