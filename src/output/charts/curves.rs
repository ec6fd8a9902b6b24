//! Response curves: a quantity against the swept group, one line per branch, with the
//! branch's events marked and labelled.

use super::{
    caption, draw_caption, draw_err, draw_legend, draw_line, draw_mesh, linear_ticks, padded,
    symbol, tick, Svg, PALETTE, SIZE,
};
use crate::cell::problem::Companion;
use crate::cell::{Curve, Quantity};
use crate::format::number;
use crate::model::ParamName;
use crate::results::{BranchResult, Event, EventKind, SceneResult};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::ops::Range;

fn event_label(e: &Event, curve: Curve) -> String {
    let at = format!("{}* = {}", symbol(e.param), number(e.value));
    match e.kind {
        EventKind::Kink { .. } if curve == Curve::Of(Quantity::FAd) => format!(
            "kink: {at}, F̄_ad* = {}",
            number(e.solution.observables.f_ad)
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
    let xs = branches
        .iter()
        .flat_map(|b| b.points.iter().map(|p| p.params.get(param)));
    let (xlo, xhi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let ys = branches
        .iter()
        .flat_map(|b| b.points.iter().map(|p| p.value(obs)));
    let (ylo, yhi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let mut moved = vec![param];
    let companions: Vec<(ParamName, Companion)> = branches
        .iter()
        .filter_map(|b| b.companion.map(|c| (b.param, c)))
        .collect();
    moved.extend(companions.iter().map(|(_, c)| c.param));
    moved.extend(branches.iter().filter_map(|b| b.free));
    let caption = caption(&result.scene.params, &moved, &companions);
    let title = format!("{}: {}", result.scene.name, obs.title());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let y = padded(ylo, yhi);
        if log {
            let x = (xlo..xhi).log_scale();
            curves_on(&root, x, y, branches, obs, &title, &caption, param)?;
        } else {
            curves_on(
                &root,
                padded(xlo, xhi),
                y,
                branches,
                obs,
                &title,
                &caption,
                param,
            )?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

#[allow(clippy::too_many_arguments)]
fn curves_on<X>(
    root: &Svg<'_>,
    x: X,
    y: Range<f64>,
    branches: &[&BranchResult],
    obs: Curve,
    title: &str,
    caption: &str,
    param: ParamName,
) -> Result<(), String>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let (upper, lower) = root.split_vertically(SIZE.1 - 30);
    let mut chart = ChartBuilder::on(&upper)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x, y.clone())
        .map_err(draw_err)?;
    let y_ticks = linear_ticks(&y);
    let x_title = param.description().to_string();
    let y_title = obs.title();
    draw_mesh(&mut chart, x_title, y_title, &|v| tick(*v), &y_ticks)?;
    for (k, b) in branches.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = b
            .points
            .iter()
            .map(|p| (p.params.get(param), p.value(obs)))
            .collect();
        draw_line(&mut chart, pts, colour, b.name.clone())?;
    }
    for b in branches {
        for e in &b.events {
            let at = (e.value, e.solution.value(obs));
            let label = event_label(e, obs);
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
