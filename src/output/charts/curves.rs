//! Response curves: a quantity against the swept group, one line per branch, with the
//! branch's events marked and labelled.

use super::overlay::{Frame, LegendEntry, Overlay};
use super::{
    caption, caption_height, draw_caption, draw_err, draw_mesh, few_decades, linear_ticks,
    log_span, log_ticks, padded, swept_symbol, swept_value, tick, title_font,
    without_repeated_texts, y_label_width, Reading, Svg, SweptAxis, PALETTE, SIZE,
};
use crate::cell::problem::Companion;
use crate::cell::{Curve, Quantity};
use crate::format::number;
use crate::model::Swept;
use crate::results::{
    Boundary, BranchResult, Event, EventKind, Failure, Outcome, SceneResult, SolutionRecord,
};
use crate::scene::{Printed, Reference};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::ops::Range;

fn event_label(e: &Event, reading: &Reading) -> String {
    let at = format!(
        "{}* = {}",
        swept_symbol(e.param),
        swept_value(e.param, e.value)
    );
    match e.kind {
        EventKind::Kink { .. } if reading.curve == Curve::Of(Quantity::FAd) => format!(
            "kink: {at}, {}* = {}",
            if reading.si { "F_ad" } else { "F̄_ad" },
            reading.label(&e.solution)
        ),
        EventKind::Kink { .. } => format!("kink: {at}"),
        EventKind::Fold => format!("fold: {at}"),
        EventKind::ContactVanished => format!("contact vanished: {at}"),
        EventKind::Invalid { condition } => format!("invalid ({}): {at}", condition.name()),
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
) -> Result<String, String> {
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
    let (xlo, xhi) = records()
        .map(|p| axis.at(p))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (ylo, yhi) = records()
        .map(|p| reading.value(p))
        .chain(printed.map(|p| p.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let mut moved = vec![param];
    let companions: Vec<(Swept, Companion)> = branches
        .iter()
        .filter_map(|b| b.companion.map(|c| (b.param, c)))
        .collect();
    moved.extend(companions.iter().map(|(_, c)| Swept::Group(c.param)));
    moved.extend(branches.iter().filter_map(|b| b.free.map(Swept::Group)));
    let caption = caption(&result.scene, &moved, &companions);
    let title = format!("{}: {}", result.scene.name, reading.title());
    let view = View {
        axis: &axis,
        reading: &reading,
        title: &title,
        caption: &caption,
        references: &references,
    };
    // Where the legend finds no free corner, the y axis grows headroom for it.
    let mut svg = String::new();
    for headroom in [0.0, 0.3, 0.7, 1.2] {
        svg.clear();
        let y = padded(ylo, yhi);
        let y = y.start..y.end + headroom * (y.end - y.start);
        let overlay = {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(draw_err)?;
            let overlay = if log {
                let (lo, hi) = log_span(xlo, xhi);
                curves_on(
                    &root,
                    (lo..hi).log_scale(),
                    (lo, hi, true),
                    y,
                    branches,
                    &view,
                )?
            } else {
                let x = padded(xlo, xhi);
                curves_on(
                    &root,
                    x.clone(),
                    (x.start, x.end, false),
                    y,
                    branches,
                    &view,
                )?
            };
            root.present().map_err(draw_err)?;
            overlay
        };
        if let Some(overlay) = overlay {
            return Ok(overlay.finish(without_repeated_texts(&svg)));
        }
    }
    Err(format!("{title}: no room for the legend"))
}

/// What a response chart shows: its axes' readings, title, caption and printed values.
struct View<'a> {
    axis: &'a SweptAxis,
    reading: &'a Reading,
    title: &'a str,
    caption: &'a str,
    references: &'a [&'a Reference],
}

/// Draw the frame with plotters and the data on an overlay; none where the legend
/// found no free place.
fn curves_on<X>(
    root: &Svg<'_>,
    x: X,
    x_range: (f64, f64, bool),
    y: Range<f64>,
    branches: &[&BranchResult],
    view: &View<'_>,
) -> Result<Option<Overlay>, String>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let (title, caption, reading, axis) = (view.title, view.caption, view.reading, view.axis);
    let (upper, lower) = root.split_vertically(SIZE.1 - caption_height(caption, 14, SIZE.0));
    let y_ticks = linear_ticks(&y);
    let mut chart = ChartBuilder::on(&upper)
        .caption(title, ("sans-serif", title_font(title, 22, SIZE.0)))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(y_label_width(&y, &y_ticks))
        .build_cartesian_2d(x, y.clone())
        .map_err(draw_err)?;
    let log_x = log_ticks(x_range.0, x_range.1);
    let x_ticks = |v: &f64| if x_range.2 { log_x(v) } else { tick(*v) };
    draw_mesh(
        &mut chart,
        axis.title.clone(),
        reading.title(),
        &x_ticks,
        &y_ticks,
        (x_range.2 && few_decades(x_range.0, x_range.1), false),
    )?;
    draw_caption(&lower, caption.to_string(), 18, 14)?;
    let frame = Frame::new(
        chart.plotting_area().get_pixel_range(),
        x_range,
        (y.start, y.end, false),
    );
    let mut overlay = Overlay::new(SIZE);
    let mut legend: Vec<LegendEntry> = Vec::new();
    for (k, b) in branches.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = through_events(b, axis)
            .into_iter()
            .map(|p| frame.px((axis.at(p), reading.value(p))))
            .collect();
        overlay.series(&pts, colour);
        legend.push((b.name.clone(), colour));
    }
    let mut notes: Vec<(f64, f64, String)> = Vec::new();
    for r in view.references {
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
        for e in &b.events {
            let at = frame.px((e.value / axis.factor, reading.value(&e.solution)));
            match e.kind {
                EventKind::Kink { .. } => overlay.kink(at),
                EventKind::Fold => overlay.fold(at),
                EventKind::Invalid { .. } | EventKind::ContactVanished => overlay.cross(at),
            }
            labels.push((at, event_label(e, reading)));
        }
        if let (Some(text), Some(last)) = (early_end(b), b.points.last()) {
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
            let values: Vec<f64> = branches
                .iter()
                .flat_map(|b| b.points.iter().map(|p| reading.value(p)))
                .collect();
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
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
