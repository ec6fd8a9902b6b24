//! Response curves: a quantity against the swept group, one line per branch, with the
//! branch's events marked and labelled.

use super::{
    caption, caption_height, draw_caption, draw_err, draw_legend, draw_line, draw_mesh,
    linear_ticks, padded, swept_symbol, swept_value, tick, Reading, Svg, SweptAxis, PALETTE, SIZE,
};
use crate::cell::problem::Companion;
use crate::cell::{Curve, Quantity};
use crate::model::Swept;
use crate::results::{BranchResult, Event, EventKind, SceneResult};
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
    let (xlo, xhi) = records()
        .map(|p| axis.at(p))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (ylo, yhi) = records()
        .map(|p| reading.value(p))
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
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let y = padded(ylo, yhi);
        if log {
            let x = (xlo..xhi).log_scale();
            curves_on(&root, x, y, branches, &view)?;
        } else {
            curves_on(&root, padded(xlo, xhi), y, branches, &view)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// What a response chart shows: its axes' readings, title and caption.
struct View<'a> {
    axis: &'a SweptAxis,
    reading: &'a Reading,
    title: &'a str,
    caption: &'a str,
}

fn curves_on<X>(
    root: &Svg<'_>,
    x: X,
    y: Range<f64>,
    branches: &[&BranchResult],
    view: &View<'_>,
) -> Result<(), String>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let (title, caption, reading, axis) = (view.title, view.caption, view.reading, view.axis);
    let (upper, lower) = root.split_vertically(SIZE.1 - caption_height(caption, 14, SIZE.0));
    let mut chart = ChartBuilder::on(&upper)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x, y.clone())
        .map_err(draw_err)?;
    let y_ticks = linear_ticks(&y);
    draw_mesh(
        &mut chart,
        axis.title.clone(),
        reading.title(),
        &|v| tick(*v),
        &y_ticks,
    )?;
    for (k, b) in branches.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = b
            .points
            .iter()
            .map(|p| (axis.at(p), reading.value(p)))
            .collect();
        draw_line(&mut chart, pts, colour, b.name.clone())?;
    }
    for b in branches {
        for e in &b.events {
            let at = (e.value / axis.factor, reading.value(&e.solution));
            let label = event_label(e, reading);
            let font = ("sans-serif", 14).into_font().color(&BLACK);
            // Keep the label inside the plot: left of markers in the right part, above
            // markers in the lower part.
            let (px, py) = chart.backend_coord(&at);
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            let (right, top, bottom) = (xr.end, yr.start, yr.end);
            let width = 8 * label.chars().count() as i32;
            let dx = if px + 12 + width > right {
                -(width + 12)
            } else {
                10
            };
            let dy = if py + 30 > bottom || py - top > 3 * (bottom - top) / 4 {
                -24
            } else {
                8
            };
            let marker: Vec<DynElement<_, _>> = match e.kind {
                EventKind::Kink { .. } => vec![Circle::new(at, 6, BLACK.filled()).into_dyn()],
                EventKind::Fold => {
                    vec![TriangleMarker::new(at, 7, RGBColor(120, 0, 0).filled()).into_dyn()]
                }
                EventKind::Invalid { .. } | EventKind::ContactVanished => {
                    vec![Cross::new(at, 7, RED.stroke_width(3)).into_dyn()]
                }
            };
            chart.draw_series(marker).map_err(draw_err)?;
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(at) + Text::new(label, (dx, dy), font),
                ))
                .map_err(draw_err)?;
        }
    }
    if branches.len() > 1 {
        draw_legend(&mut chart, 15)?;
    }
    draw_caption(&lower, caption.to_string(), 18, 14)?;
    Ok(())
}
