//! Progress bars, one per job, on stderr (hidden when asked or when not a terminal).

use cellad::format::number;
use cellad::model::ParamName;
use cellad::plan::Job;

/// One spinner per job with its point count and the swept group's latest value.
pub struct Bars {
    bars: Vec<indicatif::ProgressBar>,
    /// The swept group of each bar's branch.
    params: Vec<ParamName>,
    _multi: indicatif::MultiProgress,
}

impl Bars {
    /// Bars for `jobs`.
    pub fn new(jobs: &[Job], quiet: bool) -> Self {
        let target = if quiet {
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
            _multi: multi,
        }
    }
}

impl cellad::run::Progress for Bars {
    fn point(&self, index: usize, value: f64) {
        let bar = &self.bars[index];
        bar.set_message(format!("{} = {}", self.params[index], number(value)));
        bar.inc(1);
    }
    fn finish(&self, index: usize) {
        self.bars[index].finish();
    }
}
