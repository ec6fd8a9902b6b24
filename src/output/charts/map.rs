//! Parameter maps as heat maps with a colour bar.

use super::overlay::{Frame, Overlay, Rect};
use super::{
    caption, caption_height, draw_caption, draw_err, extent, linear_ticks, log10_ticks, tick,
    title_font, ChartError, Svg, SweptAxis, SIZE,
};
use crate::cell::Curve;
use crate::format::prefixed;
use crate::model::{ParamName, Swept};
use crate::results::{MapResult, SceneResult};
use plotters::prelude::*;
use std::ops::Range;

/// A perceptually uniform colour map (viridis, sampled) at t ∈ [0, 1].
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Cell edges of a grid axis in its plotting coordinate (log10 for log axes): midpoints,
/// the end cells extended by half a spacing.
fn cell_edges(values: &[f64], log: bool) -> Vec<f64> {
    let c: Vec<f64> = values
        .iter()
        .map(|v| if log { v.log10() } else { *v })
        .collect();
    let mut edges = vec![c[0] - 0.5 * (c[1] - c[0])];
    edges.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    edges.push(c[c.len() - 1] + 0.5 * (c[c.len() - 1] - c[c.len() - 2]));
    edges
}

/// How map values become colours: linear, or by their logarithm where they span more
/// than two decades.
struct ColourScale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl ColourScale {
    fn of(values: &[Vec<Option<f64>>]) -> Self {
        let known: Vec<f64> = values
            .iter()
            .flatten()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = extent(known.iter().copied());
        let log = !known.is_empty() && lo > 0.0 && hi / lo > 100.0;
        let scaled = |v: f64| if log { v.log10() } else { v };
        let (lo, hi) = if known.is_empty() {
            (0.0, 1.0)
        } else if hi > lo {
            (scaled(lo), scaled(hi))
        } else {
            (lo - 0.5, hi + 0.5)
        };
        ColourScale { lo, hi, log }
    }

    /// A value in the scale's coordinate (log10 for a log scale).
    fn scaled(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }

    /// The colour of a cell; grey where there is no value.
    fn colour(&self, v: Option<f64>) -> RGBColor {
        match v {
            Some(v) if v.is_finite() => viridis((self.scaled(v) - self.lo) / (self.hi - self.lo)),
            _ => RGBColor(200, 200, 200),
        }
    }
}

/// Tick labels of a map axis over `range` in its plotting coordinate (log10 for log axes).
fn axis_label(log: bool, range: &Range<f64>) -> impl Fn(&f64) -> String {
    let log_tick = log10_ticks(range);
    move |v: &f64| {
        if log {
            log_tick(v)
        } else {
            tick(*v)
        }
    }
}

/// A parameter map as a heat map with a colour bar; cells without a value are grey.
pub fn map_chart(result: &SceneResult, m: &MapResult) -> Result<String, ChartError> {
    let map = &m.map;
    // In an SI scene the values are SI, shown with a prefix chosen for their size.
    let unit = map.si.and(map.quantity.si_unit());
    // At the kink the ligand density is the saturating one, ρ̄_l*, and nothing else.
    let saturating = map.of_kink && matches!(map.quantity, Curve::LigandDensity);
    let name = match (saturating, unit) {
        (true, Some(_)) => "saturating ligand density ρ_l*",
        (true, None) => "saturating ligand density ρ̄_l*",
        (false, Some(_)) => super::si_title(map.quantity),
        (false, None) => map.quantity.title(),
    };
    let (factor, quantity_title) = match unit {
        Some(unit) => {
            let largest = m
                .values
                .iter()
                .flatten()
                .flatten()
                .fold(0.0f64, |a, v| a.max(v.abs()));
            let (factor, prefixed) = prefixed(unit, largest);
            (factor, format!("{name} [{prefixed}]"))
        }
        None => (1.0, name.to_string()),
    };
    let shown: Vec<Vec<Option<f64>>> = m
        .values
        .iter()
        .map(|row| row.iter().map(|v| v.map(|v| v / factor)).collect())
        .collect();
    let scale = ColourScale::of(&shown);
    let what = if map.of_kink {
        "at the saturation kink"
    } else {
        "of the solution"
    };
    let title = format!("{}: {quantity_title} {what}", result.scene.name);
    let mut moved = vec![map.x.swept(), map.y.swept()];
    if map.of_kink {
        moved.push(Swept::Group(ParamName::RhoL));
    }
    let mut caption = caption(&result.scene, &moved, &[]);
    if m.saturation.is_some() {
        let rho = if map.si.is_some() { "ρ_l" } else { "ρ̄_l" };
        caption.push_str(&format!(
            ";  dashed: the saturation line {rho} = {rho}*({}) of the tracked kink",
            super::swept_symbol(map.y.swept())
        ));
    }
    let mut svg = String::new();
    let overlay = {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (upper, lower) = root.split_vertically(SIZE.1 - caption_height(&caption, 14, SIZE.0));
        let (plot, bar) = upper.split_horizontally(SIZE.0 - 130);
        let mut overlay = Overlay::new(SIZE);
        draw_heat_cells(&plot, m, &shown, &scale, &title, &mut overlay)?;
        draw_colour_bar(&bar, &scale, &mut overlay)?;
        draw_caption(&lower, caption, 18, 14)?;
        root.present().map_err(draw_err)?;
        overlay
    };
    Ok(overlay.finish(svg))
}

/// The grid of coloured cells with the map's axes.
fn draw_heat_cells(
    plot: &Svg<'_>,
    m: &MapResult,
    values: &[Vec<Option<f64>>],
    scale: &ColourScale,
    title: &str,
    overlay: &mut Overlay,
) -> Result<(), ChartError> {
    let map = &m.map;
    let axis = |a: &crate::scene::Axis| SweptAxis::of(a.swept(), a.values.iter().copied());
    let (xa, ya) = (axis(&map.x), axis(&map.y));
    let scaled =
        |a: &crate::scene::Axis, k: f64| -> Vec<f64> { a.values.iter().map(|v| v / k).collect() };
    let xe = cell_edges(&scaled(&map.x, xa.factor), map.x.log);
    let ye = cell_edges(&scaled(&map.y, ya.factor), map.y.log);
    let mut chart = ChartBuilder::on(plot)
        .caption(title, ("sans-serif", title_font(title, 19, SIZE.0 - 130)))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0]..ye[ye.len() - 1])
        .map_err(draw_err)?;
    let (xl, yl) = (
        axis_label(map.x.log, &(xe[0]..xe[xe.len() - 1])),
        axis_label(map.y.log, &(ye[0]..ye[ye.len() - 1])),
    );
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(xa.title.clone())
        .y_desc(ya.title.clone())
        .x_label_formatter(&xl)
        .y_label_formatter(&yl)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(draw_err)?;
    let (x_range, y_range) = (
        (xe[0], xe[xe.len() - 1], false),
        (ye[0], ye[ye.len() - 1], false),
    );
    let frame = Frame::new(chart.plotting_area().get_pixel_range(), x_range, y_range);
    for (r, row) in values.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            let (a, b) = (frame.px((xe[c], ye[r])), frame.px((xe[c + 1], ye[r + 1])));
            overlay.cell(seamless(a, b), scale.colour(*v), "heat");
        }
    }
    if let Some(line) = &m.saturation {
        draw_saturation(overlay, &frame, m, line, (x_range, y_range), (&xa, &ya));
    }
    Ok(())
}

/// Whether `v` lies on an axis over (lo, hi) given in either order.
fn within(v: f64, (a, b, _): (f64, f64, bool)) -> bool {
    v >= a.min(b) && v <= a.max(b)
}

/// A cell between two corners (pixels), grown by half a pixel on each side: neighbours
/// overlap instead of leaving a seam of background where the renderer antialiases
/// their shared edge.
fn seamless(a: (f64, f64), b: (f64, f64)) -> Rect {
    Rect {
        x0: a.0.min(b.0),
        y0: a.1.min(b.1),
        x1: a.0.max(b.0),
        y1: a.1.max(b.1),
    }
    .grown(0.5)
}

/// The saturation line ρ̄_l*(y) of a solution map over ρ̄_l, where it lies on the map.
fn draw_saturation(
    overlay: &mut Overlay,
    frame: &Frame,
    m: &MapResult,
    line: &crate::results::BranchResult,
    (x, y): ((f64, f64, bool), (f64, f64, bool)),
    (xa, ya): (&SweptAxis, &SweptAxis),
) {
    let map = &m.map;
    let on = |v: f64, log: bool| if log { v.log10() } else { v };
    let points: Vec<(f64, f64)> = line
        .points
        .iter()
        .map(|p| {
            // ρ̄_l*, or in an SI scene ρ_l* (ρ̄_l* ρ_r0).
            let rho_l = map
                .si
                .and(p.si_value(Curve::LigandDensity))
                .unwrap_or(p.params.rho_l);
            (
                on(rho_l / xa.factor, map.x.log),
                on(p.swept_value(map.y.swept()) / ya.factor, map.y.log),
            )
        })
        .filter(|(a, b)| within(*a, x) && within(*b, y))
        .map(|p| frame.px(p))
        .collect();
    if points.len() < 2 {
        return;
    }
    // Named in the caption: no text may cover the heat cells.
    overlay.guide(&points, RGBColor(255, 255, 255), "saturation");
}

/// The colour bar: a vertical gradient with the value axis.
fn draw_colour_bar(
    bar: &Svg<'_>,
    scale: &ColourScale,
    overlay: &mut Overlay,
) -> Result<(), ChartError> {
    let (lo, hi) = (scale.lo, scale.hi);
    let mut chart = ChartBuilder::on(bar)
        .margin_top(54)
        .margin_bottom(62)
        .margin_right(14)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(draw_err)?;
    let linear = linear_ticks(&(lo..hi));
    let log = log10_ticks(&(lo..hi));
    let bar_ticks = |v: &f64| {
        if scale.log {
            log(v)
        } else {
            linear(v)
        }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(if scale.log { "log scale" } else { "" })
        .y_label_formatter(&bar_ticks)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(draw_err)?;
    let frame = Frame::new(
        chart.plotting_area().get_pixel_range(),
        (0.0, 1.0, false),
        (lo, hi, false),
    );
    let steps = 128;
    for k in 0..steps {
        let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        let (p, q) = (
            frame.px((0.0, lo + a * (hi - lo))),
            frame.px((1.0, lo + b * (hi - lo))),
        );
        overlay.cell(seamless(p, q), viridis(0.5 * (a + b)), "colorbar");
    }
    Ok(())
}
