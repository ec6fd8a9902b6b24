//! Response curves: a quantity against the swept group, one line per branch, with the
//! branch's events marked and labelled.

use super::overlay::{Frame, LegendEntry, Overlay};
use super::{
    caption, caption_height, draw_caption, draw_err, draw_mesh, extent, few_decades, first_fitting,
    label_width, linear_ticks, log_span, log_ticks, log_y_labels, log_y_ticks, padded,
    swept_symbol, swept_value, tick, title_font, without_repeated_texts, y_label_width, ChartError,
    Reading, Svg, SweptAxis, PALETTE, SIZE,
};
use crate::cell::problem::Companion;
use crate::cell::{Curve, Quantity};
use crate::format::{number, significant};
use crate::model::Swept;
use crate::results::{
    Boundary, BranchResult, CellEvent, EventRecord, Failure, Outcome, SceneResult, SolutionRecord,
};
use crate::scene::{Printed, Reference};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

fn event_label(e: &EventRecord, reading: &Reading) -> String {
    let at = format!(
        "{}* = {}",
        swept_symbol(e.param),
        swept_value(e.param, e.value)
    );
    match e.kind {
        CellEvent::Kink { .. } if reading.curve == Curve::Of(Quantity::FAd) => format!(
            "kink: {at}, {}* = {}",
            if reading.si { "F_ad" } else { "F̄_ad" },
            reading.label(&e.solution)
        ),
        CellEvent::Kink { .. } => format!("kink: {at}"),
        CellEvent::Fold => format!("fold: {at}"),
        CellEvent::ContactVanished => format!("contact vanished: {at}"),
        CellEvent::SmallContact => format!("contact too small: {at}"),
        CellEvent::Invalid { condition } => format!("invalid ({}): {at}", condition.name()),
    }
}

/// The label of a branch that ended early with no event to show it (a runaway, the edge
/// of the model's domain, or a numerical failure), for a cross at its last point: a
/// chart alone must not pass for the whole range. The full reason is in the summary.
fn early_end(b: &BranchResult) -> Option<String> {
    let (at, what) = match &b.outcome {
        Outcome::Stopped { at, why } => match why {
            Boundary::Runaway { .. } => (at, "runs off".to_string()),
            Boundary::OutsideDomain => (at, "P0 reaches 0".to_string()),
            // Its event marks it, where the limit was located as one.
            Boundary::SmallContact { .. }
                if b.events.iter().any(|e| e.kind == CellEvent::SmallContact) =>
            {
                return None
            }
            Boundary::SmallContact { .. } => (at, "contact too small".to_string()),
            Boundary::Invalid(_) | Boundary::ContactVanished => return None,
        },
        Outcome::Failed { at: Some(at), why } => {
            let why = match why {
                Failure::StepTooSmall { .. } => "the step fell below ds_min",
                Failure::MaxPoints(_) => "max_points reached",
                Failure::Stalled { .. } => "no progress",
                Failure::ResidualFloor { .. } => "residual at its floor",
                Failure::Solve(_) | Failure::Start(_) => "a solve failed",
            };
            (at, format!("stops ({why})"))
        }
        Outcome::Failed { at: None, .. } | Outcome::Reached => return None,
    };
    Some(format!(
        "{what}: {} = {}",
        swept_symbol(at.param),
        swept_value(at.param, at.value)
    ))
}

/// Response curve `obs` against the swept parameter of `branches` (all sweeping `param`).
pub fn response_chart(
    result: &SceneResult,
    branches: &[&BranchResult],
    obs: Curve,
) -> Result<String, ChartError> {
    let param = branches[0].param;
    let log = branches[0].log;
    let records = || branches.iter().flat_map(|b| b.points.iter());
    let axis = SweptAxis::of(param, records().map(|p| p.swept_value(param)));
    let reading = Reading::of(obs, result.scene.si.is_some(), records());
    let references: Vec<&Reference> = result
        .scene
        .references
        .iter()
        .filter(|r| r.curve == obs)
        .collect();
    // Printed values are in the scene's units (SI in an SI scene), drawn as the chart
    // draws its own (with its prefixes).
    let printed = references.iter().flat_map(|r| match &r.printed {
        Printed::Points(p) => p.iter().map(|q| shown(*q, &axis, &reading)).collect(),
        Printed::Level(v) => vec![shown((f64::NAN, *v), &axis, &reading)],
        Printed::ChangePercent(_) => Vec::new(),
    });
    let (xlo, xhi) = extent(records().map(|p| axis.at(p)));
    // A log axis shows the positive values only; the others are left out, and the
    // caption says how many. Where it would have fewer than three ticks (no value > 0,
    // or all within a factor of about two), the axis stays linear and says so.
    let asked = result.scene.log_curves.contains(&obs);
    let (plo, phi) = extent(
        records()
            .map(|p| reading.value(p))
            .filter(|v| on_axis(true, *v)),
    );
    let log_y = asked && plo <= phi && {
        let (lo, hi) = log_padded(plo, phi);
        log_tick_count(lo, hi) >= 3
    };
    let (ylo, yhi) = extent(
        records()
            .map(|p| reading.value(p))
            .chain(printed.map(|p| p.1))
            .filter(|v| on_axis(log_y, *v)),
    );
    let left_out = records()
        .filter(|p| !on_axis(log_y, reading.value(p)))
        .count();
    let mut moved = vec![param];
    let companions: Vec<(Swept, Companion)> = branches
        .iter()
        .filter_map(|b| b.companion.map(|c| (b.param, c)))
        .collect();
    moved.extend(companions.iter().map(|(_, c)| Swept::Group(c.param)));
    moved.extend(branches.iter().filter_map(|b| b.free.map(Swept::Group)));
    let mut caption = caption(&result.scene, &moved, &companions);
    if asked {
        if !log_y {
            caption.push_str(&if plo <= phi {
                format!(
                    ",  y linear: its values span {} %, too little for a log axis",
                    significant(100.0 * (phi / plo - 1.0), 2, 1e-3)
                )
            } else {
                ",  y linear: no value > 0 for a log axis".to_string()
            });
        } else if left_out > 0 {
            let s = if left_out == 1 { "" } else { "s" };
            caption.push_str(&format!(
                ",  {left_out} point{s} with a value ≤ 0 left out of the log axis"
            ));
        }
    }
    let title = format!("{}: {}", result.scene.name, reading.title());
    let view = View {
        axis: &axis,
        reading: &reading,
        title: &title,
        caption: &caption,
        references: &references,
        log_y,
    };
    // Where the legend finds no free corner, the y axis grows headroom for it.
    first_fitting(&[0.0, 0.3, 0.7, 1.2], &title, "the legend", |headroom| {
        let mut svg = String::new();
        let y = if log_y {
            // Padded and given headroom by factors, as the axis draws them.
            let (lo, hi) = log_padded(ylo, yhi);
            (lo, hi * (hi / lo).powf(headroom), true)
        } else {
            let y = padded(ylo, yhi);
            (y.start, y.end + headroom * (y.end - y.start), false)
        };
        let overlay = {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(draw_err)?;
            let x = if log {
                let (lo, hi) = log_span(xlo, xhi);
                (lo, hi, true)
            } else {
                let x = padded(xlo, xhi);
                (x.start, x.end, false)
            };
            let overlay = match (x.2, y.2) {
                (true, true) => curves_on(
                    &root,
                    ((x.0..x.1).log_scale(), (y.0..y.1).log_scale()),
                    (x, y),
                    branches,
                    &view,
                )?,
                (true, false) => curves_on(
                    &root,
                    ((x.0..x.1).log_scale(), y.0..y.1),
                    (x, y),
                    branches,
                    &view,
                )?,
                (false, true) => curves_on(
                    &root,
                    (x.0..x.1, (y.0..y.1).log_scale()),
                    (x, y),
                    branches,
                    &view,
                )?,
                (false, false) => curves_on(&root, (x.0..x.1, y.0..y.1), (x, y), branches, &view)?,
            };
            root.present().map_err(draw_err)?;
            overlay
        };
        Ok(overlay.map(|overlay| overlay.finish(without_repeated_texts(&svg))))
    })
}

/// What a response chart shows: its axes' readings, title, caption and printed values.
struct View<'a> {
    axis: &'a SweptAxis,
    reading: &'a Reading,
    title: &'a str,
    caption: &'a str,
    references: &'a [&'a Reference],
    /// Whether the y axis is logarithmic (only values > 0 are drawn).
    log_y: bool,
}

/// Draw the frame with plotters and the data on an overlay; none where the legend
/// found no free place. `coords` are plotters' axes over `ranges` (lo, hi, logarithmic).
fn curves_on<X, Y>(
    root: &Svg<'_>,
    coords: (X, Y),
    ranges: ((f64, f64, bool), (f64, f64, bool)),
    branches: &[&BranchResult],
    view: &View<'_>,
) -> Result<Option<Overlay>, ChartError>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let (title, caption, reading, axis) = (view.title, view.caption, view.reading, view.axis);
    let (x_range, y_range) = ranges;
    let (upper, lower) = root.split_vertically(SIZE.1 - caption_height(caption, 14, SIZE.0));
    let y_ticks: Box<dyn Fn(&f64) -> String> = match y_range {
        (lo, hi, true) => Box::new(log_y_ticks(lo, hi)),
        (lo, hi, false) => Box::new(linear_ticks(&(lo..hi))),
    };
    let y_width = match y_range.2 {
        // Its labels are the decades' and their multiples': judge the width at those.
        true => decade_label_width(y_range.0, y_range.1, &y_ticks),
        false => y_label_width(&(y_range.0..y_range.1), &y_ticks),
    };
    let mut chart = ChartBuilder::on(&upper)
        .caption(title, ("sans-serif", title_font(title, 22, SIZE.0)))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(y_width)
        .build_cartesian_2d(coords.0, coords.1)
        .map_err(draw_err)?;
    let x_ticks: Box<dyn Fn(&f64) -> String> = match x_range {
        (lo, hi, true) => Box::new(log_ticks(lo, hi)),
        (_, _, false) => Box::new(|v: &f64| tick(*v)),
    };
    let few = |(lo, hi, log): (f64, f64, bool)| log && few_decades(lo, hi);
    let y_labels = match y_range {
        (lo, hi, true) => log_y_labels(lo, hi),
        (_, _, false) => None,
    };
    // With a tick at every m·10^k the light grid between them would only crowd.
    let few_y = few(y_range) || y_labels.is_some();
    draw_mesh(
        &mut chart,
        axis.title.clone(),
        reading.title(),
        &x_ticks,
        &y_ticks,
        (few(x_range), few_y),
        y_labels,
    )?;
    draw_caption(&lower, caption.to_string(), 18, 14)?;
    let frame = Frame::new(chart.plotting_area().get_pixel_range(), x_range, y_range);
    // What a log axis cannot show (≤ 0) is not drawn: a line breaks there.
    let shown = |v: f64| on_axis(view.log_y, v);
    let mut overlay = Overlay::new(SIZE);
    let mut legend: Vec<LegendEntry> = Vec::new();
    for (k, b) in branches.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let points = through_events(b, axis);
        for run in points.split(|p| !shown(reading.value(p))) {
            let pts: Vec<(f64, f64)> = run
                .iter()
                .map(|p| frame.px((axis.at(p), reading.value(p))))
                .collect();
            overlay.series(&pts, colour);
        }
        legend.push((b.name.clone(), colour));
    }
    let mut notes: Vec<(f64, f64, String)> = Vec::new();
    for r in view
        .references
        .iter()
        .filter(|r| !view.log_y || positive_printed(r))
    {
        notes.extend(draw_reference(
            &mut overlay,
            &frame,
            r,
            branches,
            reading,
            axis,
        ));
    }
    let mut labels: Vec<((f64, f64), String)> = Vec::new();
    for b in branches {
        for e in b
            .events
            .iter()
            .filter(|e| shown(reading.value(&e.solution)))
        {
            let at = frame.px((e.value / axis.factor, reading.value(&e.solution)));
            match e.kind {
                CellEvent::Kink { .. } => overlay.kink(at),
                CellEvent::Fold => overlay.fold(at),
                CellEvent::Invalid { .. }
                | CellEvent::ContactVanished
                | CellEvent::SmallContact => overlay.cross(at),
            }
            labels.push((at, event_label(e, reading)));
        }
        let last = b.points.last().filter(|p| shown(reading.value(p)));
        if let (Some(text), Some(last)) = (early_end(b), last) {
            let at = frame.px((axis.at(last), reading.value(last)));
            overlay.cross(at);
            labels.push((at, text));
        }
    }
    if branches.len() > 1 && !overlay.legend(&legend, 14.0, &frame.area) {
        return Ok(None);
    }
    for (at, text) in labels {
        overlay.label(at, &text, 14.0, &frame.area);
    }
    for (x, y, text) in notes {
        overlay.note((x, y), &text, 13.0, &frame.area);
    }
    Ok(Some(overlay))
}

/// A branch's points with its located events put in place, so that the line passes
/// through a kink instead of cutting its corner between the points either side.
fn through_events<'a>(b: &'a BranchResult, axis: &SweptAxis) -> Vec<&'a SolutionRecord> {
    let mut out: Vec<&SolutionRecord> = b.points.iter().collect();
    for e in &b.events {
        let v = e.value / axis.factor;
        let at = out.windows(2).position(|w| {
            let (a, c) = (axis.at(w[0]), axis.at(w[1]));
            a.min(c) < v && v < a.max(c)
        });
        if let Some(i) = at {
            out.insert(i + 1, &e.solution);
        }
    }
    out
}

/// Whether a y axis, log or not, has a place for `v`: a finite one, and on a log axis
/// v > 0. (A quantity a solution lacks is NaN: validation keeps those off the charts.)
fn on_axis(log: bool, v: f64) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

/// Whether a printed value can be drawn on a log axis (all its values > 0).
fn positive_printed(r: &Reference) -> bool {
    match &r.printed {
        Printed::Points(p) => p.iter().all(|q| on_axis(true, q.1)),
        Printed::Level(v) => on_axis(true, *v),
        Printed::ChangePercent(_) => true,
    }
}

/// The ticks a log axis over [lo, hi] can have: the values m·10^k (m = 1 … 9) inside.
fn log_tick_count(lo: f64, hi: f64) -> usize {
    log_tick_values(lo, hi).count()
}

/// The values m·10^k (m = 1 … 9) in [lo, hi], where a log axis can put its ticks.
fn log_tick_values(lo: f64, hi: f64) -> impl Iterator<Item = f64> {
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (first..=last)
        .flat_map(|k| (1..10).map(move |m| f64::from(m) * 10f64.powi(k)))
        .filter(move |v| (lo..=hi).contains(v))
}

/// A log axis over the values [lo, hi], padded by the factor that pads a linear axis by
/// 6 % of its span (and by 1.5 where the values are all one). plotters puts ticks only
/// from the first decade inside the axis upwards, so an axis from 1.2e-9 would have none
/// below 1e-8: it starts at the decade below where that widens it by half a decade at
/// most.
fn log_padded(lo: f64, hi: f64) -> (f64, f64) {
    let factor = if hi > lo { (hi / lo).powf(0.06) } else { 1.5 };
    let (lo, hi) = (lo / factor, hi * factor);
    let decade = 10f64.powf(lo.log10().floor());
    let lo = if (lo / decade).log10() <= 0.5 {
        // (Widened by 1e-12 as `log_span` does, so that rounding keeps the decade.)
        decade * (1.0 - 1e-12)
    } else {
        lo
    };
    (lo, hi)
}

/// The width of a log y axis's label area: room for the longest label at the decades in
/// [lo, hi] and their multiples (as [`y_label_width`] judges a linear one).
fn decade_label_width(lo: f64, hi: f64, ticks: &dyn Fn(&f64) -> String) -> u32 {
    label_width(log_tick_values(lo, hi).map(|v| ticks(&v)))
}

/// Draw a printed value of the source; returns the note that names it, with the point it
/// belongs to (pixels).
/// A printed point (swept value, curve value) in the scene's units, as the chart plots it.
fn shown(p: (f64, f64), axis: &SweptAxis, reading: &Reading) -> (f64, f64) {
    (p.0 / axis.factor, p.1 / reading.factor)
}

fn draw_reference(
    overlay: &mut Overlay,
    frame: &Frame,
    r: &Reference,
    branches: &[&BranchResult],
    reading: &Reading,
    axis: &SweptAxis,
) -> Option<(f64, f64, String)> {
    let corner = (frame.area.x0 + 4.0, frame.area.y0 + 4.0);
    match &r.printed {
        Printed::Points(points) => {
            for p in points {
                overlay.reference(frame.px(shown(*p, axis, reading)));
            }
            let values: Vec<String> = points.iter().map(|p| number(p.1)).collect();
            Some((
                corner.0,
                corner.1,
                format!("◇ {}: {}", r.source, values.join(", ")),
            ))
        }
        Printed::Level(v) => {
            let (x0, x1) = (frame.area.x0, frame.area.x1);
            let y = frame.px(shown((f64::NAN, *v), axis, reading)).1;
            overlay.guide(&[(x0, y), (x1, y)], PALETTE[1], "reference");
            Some((x0 + 4.0, y, format!("– – {}: {}", r.source, number(*v))))
        }
        Printed::ChangePercent(printed) => {
            // The curve's own change over the branch, beside the printed one.
            let (lo, hi) = extent(
                branches
                    .iter()
                    .flat_map(|b| b.points.iter().map(|p| reading.value(p))),
            );
            let computed = (hi - lo) / hi.abs() * 100.0;
            Some((
                corner.0,
                corner.1,
                format!(
                    "change over the range: {computed:.2}% here, {printed}% in {}",
                    r.source
                ),
            ))
        }
    }
}
