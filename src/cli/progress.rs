//! Progress on stderr: bars, one per job, on a terminal; on anything else (a log, a
//! pipe) a plain line every few seconds. Nothing when asked for quiet.

use crate::format::number;
use crate::model::ParamName;
use crate::plan::Job;
use std::io::{IsTerminal, Write as _};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a plain progress line is written.
const EVERY: Duration = Duration::from_secs(5);

/// One spinner per job with its point count and the swept group's latest value, or plain
/// lines where stderr is not a terminal.
pub struct Bars {
    bars: Vec<indicatif::ProgressBar>,
    /// The swept group of each bar's branch.
    params: Vec<ParamName>,
    multi: indicatif::MultiProgress,
    /// For plain lines: when the last one was written (none: bars or quiet).
    plain: Option<Mutex<Instant>>,
    points: AtomicU64,
    finished: AtomicUsize,
}

impl Bars {
    /// Bars for `jobs`.
    pub fn new(jobs: &[Job], quiet: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let target = if quiet || !terminal {
            indicatif::ProgressDrawTarget::hidden()
        } else {
            indicatif::ProgressDrawTarget::stderr()
        };
        let multi = indicatif::MultiProgress::with_draw_target(target);
        let style = indicatif::ProgressStyle::with_template(
            "{spinner} {prefix:<28} {pos:>4} points  {msg}",
        )
        .expect("valid template");
        let bars = jobs
            .iter()
            .map(|job| {
                let bar = multi.add(indicatif::ProgressBar::new_spinner());
                bar.set_style(style.clone());
                bar.set_prefix(job.label.clone());
                bar
            })
            .collect();
        Bars {
            bars,
            params: jobs.iter().map(|j| j.branch.param).collect(),
            multi,
            plain: (!quiet && !terminal).then(|| Mutex::new(Instant::now())),
            points: AtomicU64::new(0),
            finished: AtomicUsize::new(0),
        }
    }

    /// A plain line, if one is due.
    fn plain_line(&self) {
        let Some(last) = &self.plain else { return };
        let Ok(mut last) = last.try_lock() else {
            return;
        };
        if last.elapsed() < EVERY {
            return;
        }
        *last = Instant::now();
        let _ = writeln!(
            std::io::stderr(),
            "progress: {} of {} jobs finished, {} points",
            self.finished.load(Ordering::Relaxed),
            self.bars.len(),
            self.points.load(Ordering::Relaxed)
        );
    }
}

impl crate::run::Progress for Bars {
    fn point(&self, index: usize, value: f64) {
        let bar = &self.bars[index];
        bar.set_message(format!("{} = {}", self.params[index], number(value)));
        bar.inc(1);
        self.points.fetch_add(1, Ordering::Relaxed);
        self.plain_line();
    }
    fn finish(&self, index: usize, _: &crate::results::BranchResult) {
        self.bars[index].finish();
        self.finished.fetch_add(1, Ordering::Relaxed);
        self.plain_line();
    }
}

impl Drop for Bars {
    /// The bars go when the run is done: the summary that follows starts on a clean line,
    /// not glued to the last frame.
    fn drop(&mut self) {
        for bar in &self.bars {
            bar.finish_and_clear();
        }
        let _ = self.multi.clear();
    }
}

/// Progress of a `solve` that continues internally: a spinner on a terminal (cleared when
/// done), else a plain line every few seconds, so that a long solve is seen to work.
pub struct Spinner {
    bar: indicatif::ProgressBar,
    /// For plain lines: when the last one was written (none: a spinner).
    plain: Option<Mutex<Instant>>,
    points: AtomicU64,
}

impl Spinner {
    /// A spinner for a solve's continuation.
    pub fn new() -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = if terminal {
            let bar = indicatif::ProgressBar::new_spinner();
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} continuing {msg}")
                    .expect("valid template"),
            );
            bar
        } else {
            indicatif::ProgressBar::hidden()
        };
        Spinner {
            bar,
            plain: (!terminal).then(|| Mutex::new(Instant::now())),
            points: AtomicU64::new(0),
        }
    }

    /// A new point of the continuation, at `param` = `value`.
    pub fn point(&self, param: ParamName, value: f64) {
        let n = self.points.fetch_add(1, Ordering::Relaxed) + 1;
        let at = format!("{param} = {} ({n} points)", number(value));
        match &self.plain {
            None => {
                self.bar.set_message(at);
                self.bar.tick();
            }
            Some(last) => {
                let mut last = last.lock().unwrap_or_else(|e| e.into_inner());
                if last.elapsed() >= EVERY {
                    *last = Instant::now();
                    let _ = writeln!(
                        std::io::stderr(),
                        "progress: solve continues internally, at {at}"
                    );
                }
            }
        }
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
