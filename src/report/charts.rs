//! SVG charts with plotters: response curves with their events, cell shapes and profiles
//! at the marks. Each chart is rendered to a string; the runner writes it atomically.

use crate::cell::problem::Companion;
use crate::cell::ProfileRow;
use crate::model::{ParamName, Params};
use crate::run::{BranchResult, EventRecord, SceneResult};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;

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

/// What an observable is, for axis titles.
pub fn observable_title(name: &str) -> &'static str {
    match name {
        "F_ad" => "adhesion force F̄_ad [p_f0 (2r₀)²]",
        "F_ad_km" => "adhesion force F̄_ad·P0 [(K_m/R)(2r₀)²]",
        "p_f" => "fluid pressure p̄_f [p_f0]",
        "p_m" => "membrane tension p̄_m = σ̄",
        "height" => "cell height h̄_T",
        "rho_l" => "ligand density ρ̄_l (at a tracked kink: ρ̄_l*)",
        "rho" => "receptor density ρ̄",
        "f_b" => "binding force f̄_b",
        "J" => "areal dilation J",
        "J_sp" => "spontaneous dilation J_sp",
        _ => "?",
    }
}

fn observable(r: &crate::report::solution::SolutionRecord, name: &str) -> f64 {
    r.value(name).unwrap_or(f64::NAN)
}

fn profile_value(r: &ProfileRow, name: &str) -> f64 {
    match name {
        "rho" => r.rho,
        "f_b" => r.f_b,
        "J" => r.j,
        "J_sp" => r.j_sp,
        _ => f64::NAN,
    }
}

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

/// Compact number formatting for labels.
pub fn number(v: f64) -> String {
    significant(v, 6, 1e-3)
}

/// `digits` significant digits, trailing zeros trimmed; scientific outside [small, 1e4).
fn significant(v: f64, digits: usize, small: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() >= small && v.abs() < 1e4 {
        let decimals = (digits as i32 - 1 - v.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{:.*e}", digits - 1, v);
        let (mantissa, exponent) = s.split_once('e').expect("scientific format");
        let mantissa = if mantissa.contains('.') {
            mantissa.trim_end_matches('0').trim_end_matches('.')
        } else {
            mantissa
        };
        format!("{mantissa}e{exponent}")
    }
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

fn event_label(e: &EventRecord, obs: &str) -> String {
    let at = format!("{}* = {}", symbol(e.param), number(e.value));
    match e.kind {
        "kink" if obs == "F_ad" => format!(
            "kink: {at}, F̄_ad* = {}",
            number(e.solution.observables.f_ad)
        ),
        "kink" => format!("kink: {at}"),
        "fold" => format!("fold: {at}"),
        "contact_vanished" => format!("contact vanished: {at}"),
        _ => format!("invalid ({}): {at}", e.condition.unwrap_or("?")),
    }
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

fn draw_err<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

/// Response curve `obs` against the swept parameter of `branches` (all sweeping `param`).
pub fn response_chart(
    result: &SceneResult,
    branches: &[&BranchResult],
    obs: &str,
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
        .flat_map(|b| b.points.iter().map(|p| observable(p, obs)));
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
    let title = format!("{}: {}", result.scene.name, observable_title(obs));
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
    obs: &str,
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
    let y_title = observable_title(obs);
    draw_mesh(&mut chart, x_title, y_title, &|v| tick(*v), &y_ticks)?;
    for (k, b) in branches.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = b
            .points
            .iter()
            .map(|p| (p.params.get(param), observable(p, obs)))
            .collect();
        draw_line(&mut chart, pts, colour, b.name.clone())?;
    }
    for b in branches {
        for e in &b.events {
            let at = (e.value, observable(&e.solution, obs));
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
                "kink" => vec![Circle::new(at, 6, BLACK.filled()).into_dyn()],
                "fold" => vec![TriangleMarker::new(at, 7, RGBColor(120, 0, 0).filled()).into_dyn()],
                _ => vec![Cross::new(at, 7, RED.stroke_width(3)).into_dyn()],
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

fn mark_label(b: &BranchResult, value: f64) -> String {
    format!("{} = {}", symbol(b.param), number(value))
}

/// Cell shapes h̄ against ±ū at every mark of a branch, with the substrate, at equal scale.
pub fn shape_chart(result: &SceneResult, b: &BranchResult) -> Result<String, String> {
    let umax = b
        .marks
        .iter()
        .flat_map(|m| m.profile.iter().map(|r| r.u))
        .fold(0.5f64, f64::max)
        * 1.45;
    let hmax = b
        .marks
        .iter()
        .flat_map(|m| m.profile.iter().map(|r| r.h))
        .fold(1.0f64, f64::max)
        * 1.08;
    let hmin = -0.08;
    // Equal scaling: the plotting area's aspect ratio matches the data ranges.
    let plot_h = 460.0;
    let plot_w = plot_h * (2.0 * umax) / (hmax - hmin);
    let (label_x, label_y, margin, top, bottom) = (48.0, 60.0, 14.0, 40.0, 30.0);
    let width = (plot_w + label_y + 2.0 * margin).round() as u32;
    let height = (plot_h + label_x + 2.0 * margin + top + bottom).round() as u32;
    let caption = branch_caption(&result.scene.params, b);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (upper, lower) = root.split_vertically(height - bottom as u32);
        let mut chart = ChartBuilder::on(&upper)
            .caption(
                format!(
                    "{}: cell shapes at the marks of {}",
                    result.scene.name, b.name
                ),
                ("sans-serif", 20),
            )
            .margin(margin as u32)
            .x_label_area_size(label_x as u32)
            .y_label_area_size(label_y as u32)
            .build_cartesian_2d(-umax..umax, hmin..hmax)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("radius ±ū")
            .y_desc("height h̄")
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(-umax, hmin), (umax, 0.0)],
                RGBColor(200, 200, 200).filled(),
            )))
            .map_err(draw_err)?;
        for (k, m) in b.marks.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            // The meridian from the top pole down to the bottom pole, then mirrored.
            let mut outline: Vec<(f64, f64)> = m.profile.iter().map(|r| (r.u, r.h)).collect();
            outline.extend(m.profile.iter().rev().map(|r| (-r.u, r.h)));
            draw_line(&mut chart, outline, colour, mark_label(b, m.value))?;
        }
        draw_legend(&mut chart, 14)?;
        draw_caption(&lower, caption, 14, 13)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// Profile `quantity` (rho, f_b, J, J_sp) against h̄ at every mark of a branch.
pub fn profile_chart(
    result: &SceneResult,
    b: &BranchResult,
    quantity: &str,
) -> Result<String, String> {
    // The free membrane and the contact front; the flat contact is the point h̄ = 0.
    let rows = |m: &crate::run::MarkRecord| -> Vec<(f64, f64)> {
        let mut seen_contact = false;
        m.profile
            .iter()
            .filter(|r| {
                if r.h == 0.0 {
                    let first = !seen_contact;
                    seen_contact = true;
                    first
                } else {
                    true
                }
            })
            .map(|r| (r.h, profile_value(r, quantity)))
            .collect()
    };
    let all: Vec<(f64, f64)> = b.marks.iter().flat_map(rows).collect();
    let (xlo, xhi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), p| {
            (a.min(p.0), c.max(p.0))
        });
    let (ylo, yhi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), p| {
            (a.min(p.1), c.max(p.1))
        });
    let caption = branch_caption(&result.scene.params, b);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (upper, lower) = root.split_vertically(SIZE.1 - 30);
        let mut chart = ChartBuilder::on(&upper)
            .caption(
                format!(
                    "{}: {} along the membrane at the marks of {}",
                    result.scene.name,
                    observable_title(quantity),
                    b.name
                ),
                ("sans-serif", 19),
            )
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d::<RangedCoordf64, RangedCoordf64>(
                padded(xlo, xhi).into(),
                padded(ylo, yhi).into(),
            )
            .map_err(draw_err)?;
        let (x_ticks, y_ticks) = (
            linear_ticks(&padded(xlo, xhi)),
            linear_ticks(&padded(ylo, yhi)),
        );
        draw_mesh(
            &mut chart,
            "height above the substrate h̄",
            observable_title(quantity),
            &x_ticks,
            &y_ticks,
        )?;
        for (k, m) in b.marks.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            draw_line(&mut chart, rows(m), colour, mark_label(b, m.value))?;
        }
        draw_legend(&mut chart, 15)?;
        draw_caption(&lower, caption, 18, 14)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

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

/// A parameter map as a heat map with a colour bar; cells without a value are grey.
pub fn map_chart(result: &SceneResult, m: &crate::run::MapResult) -> Result<String, String> {
    let map = &m.map;
    let known: Vec<f64> = m
        .values
        .iter()
        .flatten()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi) = known
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    // Values spanning more than two decades are coloured by their logarithm.
    let log_colour = !known.is_empty() && lo > 0.0 && hi / lo > 100.0;
    let scale_of = |v: f64| if log_colour { v.log10() } else { v };
    let (lo, hi) = if known.is_empty() {
        (0.0, 1.0)
    } else if hi > lo {
        (scale_of(lo), scale_of(hi))
    } else {
        (lo - 0.5, hi + 0.5)
    };
    let xe = cell_edges(&map.x.values, map.x.log);
    let ye = cell_edges(&map.y.values, map.y.log);
    let axis_label = |log: bool| {
        move |v: &f64| {
            if log {
                format!("{:.0e}", 10f64.powf(*v))
            } else {
                tick(*v)
            }
        }
    };
    let what = if map.of_kink {
        "at the saturation kink"
    } else {
        "of the solution"
    };
    let title = format!(
        "{}: {} {what}",
        result.scene.name,
        observable_title(&map.quantity)
    );
    let mut moved = vec![map.x.param, map.y.param];
    if map.of_kink {
        moved.push(ParamName::RhoL);
    }
    let caption = caption(&result.scene.params, &moved, &[]);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (upper, lower) = root.split_vertically(SIZE.1 - 30);
        let (plot, bar) = upper.split_horizontally(SIZE.0 - 130);
        let mut chart = ChartBuilder::on(&plot)
            .caption(&title, ("sans-serif", 19))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0]..ye[ye.len() - 1])
            .map_err(draw_err)?;
        let (xl, yl) = (axis_label(map.x.log), axis_label(map.y.log));
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(map.x.param.description())
            .y_desc(map.y.param.description())
            .x_label_formatter(&xl)
            .y_label_formatter(&yl)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(draw_err)?;
        let mut cells = Vec::new();
        for (r, row) in m.values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                let colour = match v {
                    Some(v) if v.is_finite() => viridis((scale_of(*v) - lo) / (hi - lo)),
                    _ => RGBColor(200, 200, 200),
                };
                cells.push(Rectangle::new(
                    [(xe[c], ye[r]), (xe[c + 1], ye[r + 1])],
                    colour.filled(),
                ));
            }
        }
        chart.draw_series(cells).map_err(draw_err)?;
        // Colour bar: a vertical gradient with the value axis.
        let mut scale = ChartBuilder::on(&bar)
            .margin_top(54)
            .margin_bottom(62)
            .margin_right(14)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(draw_err)?;
        let linear = linear_ticks(&(lo..hi));
        let bar_ticks = |v: &f64| {
            if log_colour {
                format!("{:.0e}", 10f64.powf(*v))
            } else {
                linear(v)
            }
        };
        scale
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(if log_colour { "log scale" } else { "" })
            .y_label_formatter(&bar_ticks)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(draw_err)?;
        let steps = 64;
        scale
            .draw_series((0..steps).map(|k| {
                let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
                Rectangle::new(
                    [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
                    viridis(0.5 * (a + b)).filled(),
                )
            }))
            .map_err(draw_err)?;
        draw_caption(&lower, caption, 18, 14)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// All charts a scene asks for, as (file name, SVG).
pub fn scene_charts(result: &SceneResult) -> Result<Vec<(String, String)>, String> {
    let mut files = Vec::new();
    // Branches grouped by swept parameter and axis kind, in scene order.
    let mut groups: Vec<((ParamName, bool), Vec<&BranchResult>)> = Vec::new();
    for b in &result.branches {
        if b.points.is_empty() {
            continue;
        }
        match groups.iter_mut().find(|(k, _)| *k == (b.param, b.log)) {
            Some((_, v)) => v.push(b),
            None => groups.push(((b.param, b.log), vec![b])),
        }
    }
    let single = groups.len() == 1;
    for obs in &result.scene.curves {
        for ((param, _), branches) in &groups {
            let name = if single {
                format!("{obs}.svg")
            } else {
                format!("{obs}-{param}.svg")
            };
            files.push((name, response_chart(result, branches, obs)?));
        }
    }
    for b in &result.branches {
        if b.marks.is_empty() {
            continue;
        }
        for prof in &result.scene.profiles {
            let svg = if prof == "shape" {
                shape_chart(result, b)?
            } else {
                profile_chart(result, b, prof)?
            };
            files.push((format!("{}-{prof}.svg", b.name), svg));
        }
    }
    for m in &result.maps {
        files.push((format!("{}.svg", m.map.name), map_chart(result, m)?));
    }
    Ok(files)
}

/// Error of F̄_ad against wall time per solve, log–log, one line per method.
pub fn accuracy_chart(r: &crate::run::accuracy::AccuracyReport) -> Result<String, String> {
    let floor = 1e-16;
    let pts = |m: &crate::run::accuracy::AccuracyMethod| -> Vec<(f64, f64)> {
        m.runs
            .iter()
            .map(|run| (run.wall_s, run.error_f_ad.max(floor)))
            .collect()
    };
    let all: Vec<(f64, f64)> = r.methods.iter().flat_map(pts).collect();
    let (tlo, thi) = all.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (elo, ehi) = all.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "error of F̄_ad against run time per solve",
                ("sans-serif", 22),
            )
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(
                (tlo * 0.8..thi * 1.25).log_scale(),
                (elo * 0.3..ehi * 3.0).log_scale(),
            )
            .map_err(draw_err)?;
        draw_mesh(
            &mut chart,
            "wall time per solve [s]",
            "|F̄_ad − F̄_ad(reference)|",
            &|v| format!("{v:.0e}"),
            &|v| format!("{v:.0e}"),
        )?;
        for (k, m) in r.methods.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let label = format!("{} (order {:.2})", m.method, m.observed_order);
            draw_line(&mut chart, pts(m), colour, label)?;
            chart
                .draw_series(
                    pts(m)
                        .into_iter()
                        .map(|p| Circle::new(p, 4, colour.filled())),
                )
                .map_err(draw_err)?;
        }
        draw_legend(&mut chart, 15)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}
