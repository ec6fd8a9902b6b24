//! SVG charts with plotters: response curves with their events, cell shapes and profiles
//! at the marks, parameter maps, and the accuracy report. Each chart is rendered to a
//! string from results alone; the caller writes it atomically. This module holds the
//! common style; each kind of chart has its own file.

mod accuracy;
mod curves;
mod map;
mod profiles;

pub use accuracy::accuracy_chart;
pub use curves::response_chart;
pub use map::map_chart;
pub use profiles::{profile_chart, shape_chart};

use crate::cell::problem::Companion;
use crate::cell::Profile;
use crate::format::{number, significant};
use crate::model::{ParamName, Params};
use crate::results::{BranchResult, SceneResult};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use std::ops::Range;

/// Chart size in pixels.
const SIZE: (u32, u32) = (820, 600);

/// Series colours (colour-blind-safe Okabe–Ito order).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// Short symbol of a parameter for labels.
fn symbol(p: ParamName) -> &'static str {
    match p {
        ParamName::R0 => "r̄₀",
        ParamName::Zeta => "ζ̄",
        ParamName::Kappa => "K̄",
        ParamName::Gamma => "γ̄",
        ParamName::Gamma3 => "γ₃",
        ParamName::H0 => "h̄₀",
        ParamName::RhoL => "ρ̄_l",
    }
}

/// "fixed: r̄₀ = 3, ζ̄ = 0.5, …" naming every group not moved by the branches, and how a
/// companion moves.
fn caption(params: &Params, moved: &[ParamName], companions: &[(ParamName, Companion)]) -> String {
    let fixed: Vec<String> = ParamName::ALL
        .iter()
        .filter(|p| !moved.contains(p))
        .map(|p| format!("{} = {}", symbol(*p), number(params.get(*p))))
        .collect();
    let mut text = format!("fixed: {}", fixed.join(",  "));
    for (swept, c) in companions {
        text.push_str(&format!(
            ";  moving: {} = {} {}",
            symbol(c.param),
            number(c.ratio),
            symbol(*swept)
        ));
    }
    text
}

fn branch_caption(params: &Params, b: &BranchResult) -> String {
    let mut moved = vec![b.param];
    moved.extend(b.free);
    let companions: Vec<(ParamName, Companion)> =
        b.companion.map(|c| (b.param, c)).into_iter().collect();
    moved.extend(companions.iter().map(|(_, c)| c.param));
    caption(params, &moved, &companions)
}

/// Tick labels: rounding noise at zero shows as 0.
fn tick(v: f64) -> String {
    if v.abs() < 1e-12 {
        "0".into()
    } else {
        significant(v, 3, 1e-2)
    }
}

/// Tick labels for a linear axis over [lo, hi]: enough decimals that neighbouring ticks
/// (about a tenth of the span apart) never print alike.
fn linear_ticks(range: &Range<f64>) -> impl Fn(&f64) -> String {
    let (lo, hi) = (range.start, range.end);
    let step = ((hi - lo) / 10.0).abs().max(f64::MIN_POSITIVE);
    let magnitude = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&magnitude);
    let decimals = if scientific {
        (magnitude.log10().floor() - step.log10().floor()).clamp(0.0, 8.0) as usize
    } else {
        (-step.log10().floor()).clamp(0.0, 10.0) as usize
    };
    move |v: &f64| {
        if v.abs() < 1e-9 * step {
            "0".into()
        } else if scientific {
            format!("{v:.decimals$e}")
        } else {
            format!("{v:.decimals$}")
        }
    }
}

fn padded(lo: f64, hi: f64) -> Range<f64> {
    let span = if hi > lo {
        hi - lo
    } else {
        lo.abs().max(1e-12)
    };
    (lo - 0.06 * span)..(hi + 0.06 * span)
}

type Svg<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// The legend box, top right.
fn draw_legend<'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, CT>,
    font_size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font(("sans-serif", font_size))
        .draw()
        .map_err(draw_err)
}

/// Axes, titles, tick labels and the light grid, in the common style.
fn draw_mesh<'a, X, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, Y>>,
    x_desc: impl Into<String>,
    y_desc: impl Into<String>,
    x_ticks: &dyn Fn(&f64) -> String,
    y_ticks: &dyn Fn(&f64) -> String,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(x_ticks)
        .y_label_formatter(y_ticks)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)
}

/// A data series (width 2, the test suite counts these) with its legend sample.
fn draw_line<'a, X, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, Y>>,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    label: impl Into<String>,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .draw_series(LineSeries::new(points, colour.stroke_width(2)))
        .map_err(draw_err)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2)));
    Ok(())
}

/// The caption line under a chart (the fixed parameters).
fn draw_caption(area: &Svg<'_>, text: String, left: i32, font_size: u32) -> Result<(), String> {
    area.draw(&Text::new(
        text,
        (left, 6),
        ("sans-serif", font_size)
            .into_font()
            .color(&RGBColor(60, 60, 60)),
    ))
    .map_err(draw_err)
}

fn draw_err<E: std::fmt::Display>(e: E) -> String {
    format!("drawing failed: {e}")
}

/// All charts a scene asks for, as (file name, SVG).
pub fn scene_charts(result: &SceneResult) -> Result<Vec<(String, String)>, String> {
    let mut files = Vec::new();
    let groups = branch_groups(result);
    let single = groups.len() == 1;
    for curve in &result.scene.curves {
        for ((param, _), branches) in &groups {
            let name = super::curve_file(*curve, *param, single);
            files.push((name, response_chart(result, branches, *curve)?));
        }
    }
    for b in result.branches.iter().filter(|b| !b.marks.is_empty()) {
        for profile in &result.scene.profiles {
            let svg = match profile {
                Profile::Shape => shape_chart(result, b)?,
                _ => profile_chart(result, b, *profile)?,
            };
            files.push((super::profile_chart_file(&b.name, *profile), svg));
        }
    }
    for m in &result.maps {
        files.push((super::map_chart_file(&m.map.name), map_chart(result, m)?));
    }
    Ok(files)
}

/// Branches with points, grouped by swept parameter and axis kind, in scene order: each
/// group shares one response chart.
type BranchGroup<'a> = ((ParamName, bool), Vec<&'a BranchResult>);

fn branch_groups(result: &SceneResult) -> Vec<BranchGroup<'_>> {
    let mut groups: Vec<BranchGroup<'_>> = Vec::new();
    for b in result.branches.iter().filter(|b| !b.points.is_empty()) {
        match groups.iter_mut().find(|(k, _)| *k == (b.param, b.log)) {
            Some((_, v)) => v.push(b),
            None => groups.push(((b.param, b.log), vec![b])),
        }
    }
    groups
}
