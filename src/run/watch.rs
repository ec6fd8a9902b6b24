//! What a running job reports and is asked: the swept group's value at each new point
//! (for a progress display), and whether its run was interrupted (then every walk of the
//! job ends before its next step, and the run drops the job's result).

use crate::numerics::continuation::{BranchPoint, Observer};
use std::cell::Cell;

/// A job's watcher: told of each point's value, asked whether to stop.
#[derive(Clone, Copy)]
pub struct JobWatch<'a> {
    on_value: &'a dyn Fn(f64),
    stop: &'a dyn Fn() -> bool,
}

/// Why a job its run stopped has no result of its own (never reported: the run drops it).
const STOPPED: &str = "the run was stopped while this job ran";

fn no_value(_: f64) {}
fn never() -> bool {
    false
}

impl<'a> JobWatch<'a> {
    /// Told of each point's value by `on_value`, stopped once `stop` says so.
    pub fn new(on_value: &'a dyn Fn(f64), stop: &'a dyn Fn() -> bool) -> Self {
        JobWatch { on_value, stop }
    }

    /// Told of each point's value by `on_value`, never stopped.
    pub fn values(on_value: &'a dyn Fn(f64)) -> Self {
        JobWatch {
            on_value,
            stop: &never,
        }
    }

    /// Told nothing, never stopped.
    pub fn silent() -> JobWatch<'static> {
        JobWatch {
            on_value: &no_value,
            stop: &never,
        }
    }

    /// A new point at `value` of the swept group.
    pub fn value(&self, value: f64) {
        (self.on_value)(value)
    }

    /// Whether the run was interrupted.
    pub fn stopped(&self) -> bool {
        (self.stop)()
    }

    /// `Err` once the run was interrupted: a job then skips what it would do with its
    /// walk (drawing refinement, records, error estimates), since its result is dropped.
    pub fn go_on(&self) -> Result<(), crate::results::Failure> {
        match self.stopped() {
            true => Err(crate::results::Failure::Solve(STOPPED.into())),
            false => Ok(()),
        }
    }

    /// The observer of a walk whose coordinate `p` is the swept value `value_of(p)`.
    pub fn observer<F: Fn(f64) -> f64>(&self, value_of: F) -> WalkJobWatch<'a, F> {
        WalkJobWatch {
            watch: *self,
            value_of,
        }
    }
}

/// A [`JobWatch`] as a walk's [`Observer`].
pub struct WalkJobWatch<'a, F> {
    watch: JobWatch<'a>,
    value_of: F,
}

impl<F: Fn(f64) -> f64> Observer for WalkJobWatch<'_, F> {
    fn point(&mut self, point: &BranchPoint) {
        self.watch.value((self.value_of)(point.p))
    }
    fn cancelled(&mut self) -> bool {
        self.watch.stopped()
    }
}

/// Whether a stop was ever asked for, and said yes: a job whose watch said so was cut
/// short, and its result is not its own.
#[derive(Default)]
pub(crate) struct Asked(Cell<bool>);

impl Asked {
    /// `stop`, remembering whether it ever said yes.
    pub(crate) fn ask(&self, stop: bool) -> bool {
        if stop {
            self.0.set(true);
        }
        stop
    }
    /// Whether it did.
    pub(crate) fn said_yes(&self) -> bool {
        self.0.get()
    }
}
