//! SVG charts with plotters: response curves with their events, cell shapes and profiles
//! at the marks, parameter maps, and the accuracy report. Each chart is rendered to a
//! string from results alone; the caller writes it atomically. This module holds the
//! common style; each kind of chart has its own file.

mod accuracy;
mod bending;
mod curves;
mod elasticities;
mod map;
pub mod overlay;
mod profiles;

pub use accuracy::accuracy_chart;
pub use bending::{bending_chart, RelativeCurve};
pub use curves::response_chart;
pub use elasticities::elasticity_chart;
pub use map::map_chart;
pub use profiles::{profile_chart, shape_chart};

use crate::cell::problem::Companion;
use crate::cell::Profile;
use crate::cell::{Curve, Quantity};
use crate::format::{number, significant};
use crate::format::{prefixed, with_unit};
use crate::model::{ParamName, SiName, Swept};
use crate::results::{BranchResult, SceneResult, SolutionRecord};
use crate::scene::Scene;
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
        ParamName::KappaB => "κ̄_b",
    }
}

/// Short symbol of an SI input for labels.
fn si_symbol(n: SiName) -> &'static str {
    match n {
        SiName::R => "R",
        SiName::R0 => "r₀",
        SiName::H0 => "h₀",
        SiName::KM => "K_m",
        SiName::C => "C",
        SiName::RhoR0 => "ρ_r0",
        SiName::ReceptorArea => "ζ",
        SiName::DebyeLength => "1/K",
        SiName::D => "D",
        SiName::M => "M",
        SiName::RhoL => "ρ_l",
        SiName::BendingModulus => "κ_b",
    }
}

/// Short symbol of what a branch sweeps.
fn swept_symbol(s: Swept) -> &'static str {
    match s {
        Swept::Group(p) => symbol(p),
        Swept::Si(n) => si_symbol(n),
    }
}

/// A swept value for labels: the group's number, or the SI value with its unit.
fn swept_value(s: Swept, v: f64) -> String {
    match s {
        Swept::Group(_) => number(v),
        Swept::Si(n) => with_unit(v, n.unit()),
    }
}

/// "fixed: r̄₀ = 3, ζ̄ = 0.5, …" naming every group (in an SI scene: every SI input) not
/// moved by the branches, and how a companion moves.
fn caption(scene: &Scene, moved: &[Swept], companions: &[(Swept, Companion)]) -> String {
    let fixed: Vec<String> = match &scene.si {
        Some(si) => SiName::ALL
            .iter()
            .filter(|n| !moved.contains(&Swept::Si(**n)))
            // ρ_l is ρ̄_l in SI: free where a tracked kink leaves ρ̄_l free.
            .filter(|n| !(**n == SiName::RhoL && moved.contains(&Swept::Group(ParamName::RhoL))))
            .map(|n| format!("{} = {}", si_symbol(*n), with_unit(si.get(*n), n.unit())))
            .collect(),
        None => ParamName::ALL
            .iter()
            .filter(|p| !moved.contains(&Swept::Group(**p)))
            .map(|p| format!("{} = {}", symbol(*p), number(scene.params.get(*p))))
            .collect(),
    };
    let mut text = format!("fixed: {}", fixed.join(",  "));
    for (swept, c) in companions {
        text.push_str(&format!(
            ";  moving: {} = {} {}",
            symbol(c.param),
            number(c.ratio),
            swept_symbol(*swept)
        ));
    }
    text
}

fn branch_caption(scene: &Scene, b: &BranchResult) -> String {
    let mut moved = vec![b.param];
    moved.extend(b.free.map(Swept::Group));
    let companions: Vec<(Swept, Companion)> =
        b.companion.map(|c| (b.param, c)).into_iter().collect();
    moved.extend(companions.iter().map(|(_, c)| Swept::Group(c.param)));
    caption(scene, &moved, &companions)
}

/// How a chart reads a curve: the dimensionless value, or in an SI scene the SI value
/// (for quantities that have one), with a unit prefixed for the values shown.
#[derive(Debug, Clone)]
struct Reading {
    curve: Curve,
    si: bool,
    factor: f64,
    unit: Option<String>,
}

impl Reading {
    /// The reading of `curve` over `records` (SI where `si` and the curve has a unit).
    fn of<'a>(curve: Curve, si: bool, records: impl Iterator<Item = &'a SolutionRecord>) -> Self {
        let unit = si.then(|| curve.si_unit()).flatten();
        let mut reading = Reading {
            curve,
            si: unit.is_some(),
            factor: 1.0,
            unit: None,
        };
        if let Some(unit) = unit {
            let magnitude = records
                .map(|r| reading.raw(r).abs())
                .filter(|v| v.is_finite())
                .fold(0.0, f64::max);
            let (factor, label) = prefixed(unit, magnitude);
            reading.factor = factor;
            reading.unit = Some(label);
        }
        reading
    }

    /// The value in SI (or dimensionless) before the prefix.
    fn raw(&self, r: &SolutionRecord) -> f64 {
        if !self.si {
            return r.value(self.curve);
        }
        r.si_value(self.curve).unwrap_or(f64::NAN)
    }

    /// The value as plotted.
    fn value(&self, r: &SolutionRecord) -> f64 {
        self.raw(r) / self.factor
    }

    /// The axis title.
    fn title(&self) -> String {
        match &self.unit {
            Some(unit) => format!("{} [{unit}]", si_title(self.curve)),
            None => self.curve.title().to_string(),
        }
    }

    /// A value with its unit, for labels.
    fn label(&self, r: &SolutionRecord) -> String {
        match &self.unit {
            Some(unit) => format!("{} {unit}", number(self.value(r))),
            None => number(self.value(r)),
        }
    }
}

/// What a curve is in SI, without its unit.
fn si_title(curve: Curve) -> &'static str {
    match curve {
        Curve::Of(Quantity::FAd) => "adhesion force F_ad",
        Curve::Of(Quantity::PF) => "fluid pressure p_f",
        Curve::Of(Quantity::PC) => "contact pressure p_c",
        Curve::Of(Quantity::PM) => "membrane tension p_m",
        Curve::Of(Quantity::Height) => "cell height h_T",
        Curve::Of(Quantity::UC) => "contact radius u_c",
        Curve::Of(Quantity::RhoB) => "receptor density on the contact ρ_B",
        Curve::Of(Quantity::RhoT) => "receptor density at the top ρ_T",
        Curve::LigandDensity => "ligand density ρ_l",
        Curve::Of(_) => "",
    }
}

/// The swept axis of a chart: its values (SI ones prefixed) and title.
struct SweptAxis {
    swept: Swept,
    factor: f64,
    title: String,
}

impl SweptAxis {
    fn of(swept: Swept, values: impl Iterator<Item = f64>) -> Self {
        match swept {
            Swept::Group(p) => SweptAxis {
                swept,
                factor: 1.0,
                title: p.description().to_string(),
            },
            Swept::Si(n) => {
                let magnitude = values
                    .map(f64::abs)
                    .filter(|v| v.is_finite())
                    .fold(0.0, f64::max);
                let (factor, unit) = prefixed(n.unit(), magnitude);
                SweptAxis {
                    swept,
                    factor,
                    title: format!("{} [{unit}]", n.description()),
                }
            }
        }
    }

    /// A record's position on the axis.
    fn at(&self, r: &SolutionRecord) -> f64 {
        r.swept_value(self.swept) / self.factor
    }
}

/// The font size for a title of `text` over `width` pixels: `nominal`, or smaller where
/// the title would not fit (estimated at 0.6 em per character; plotters draws a font
/// of size n at 0.806 n pixels).
fn title_font(text: &str, nominal: u32, width: u32) -> u32 {
    let chars = text.chars().count().max(1) as f64;
    let fits = (width as f64 - 20.0) / (0.6 * chars * 0.806);
    (nominal as f64).min(fits).floor().max(8.0) as u32
}

/// The width of a y label area whose ticks `ticks` labels over `range`: room for the
/// longest of them (judged at the ends, the middle and ten steps between) and the axis
/// title, never less than the usual 78 pixels.
fn y_label_width(range: &Range<f64>, ticks: &dyn Fn(&f64) -> String) -> u32 {
    let at = (0..=10).map(|k| range.start + (range.end - range.start) * k as f64 / 10.0);
    label_width(at.map(|v| ticks(&v)))
}

/// The width of a y label area with the longest of `labels` and the axis title, never
/// less than the usual 78 pixels.
fn label_width(labels: impl Iterator<Item = String>) -> u32 {
    let longest = labels.map(|l| l.chars().count()).max().unwrap_or(0);
    // Tick labels at 15 px (drawn at 0.806 of that), the title's line and the gaps.
    let needed = (0.6 * 15.0 * 0.806 * longest as f64 + 40.0).ceil() as u32;
    needed.max(78)
}

/// The height of the caption area under a chart: one line, and a line more for each
/// that a long caption wraps onto.
fn caption_height(text: &str, font_size: u32, width: u32) -> u32 {
    let lines = caption_lines(text, font_size, width).len() as u32;
    30 + (lines.max(1) - 1) * (font_size + 4)
}

/// A caption broken at its separators into lines that fit `width` (estimated at 0.55
/// of the font size per character).
fn caption_lines(text: &str, font_size: u32, width: u32) -> Vec<String> {
    let fits =
        |s: &str| (s.chars().count() as f64) * 0.55 * font_size as f64 <= width as f64 - 30.0;
    if fits(text) {
        return vec![text.to_string()];
    }
    let parts: Vec<&str> = text.split(",  ").collect();
    let mut lines: Vec<String> = vec![String::new()];
    for part in parts {
        let line = lines.last_mut().expect("one line");
        let candidate = if line.is_empty() {
            part.to_string()
        } else {
            format!("{line},  {part}")
        };
        if fits(&candidate) || line.is_empty() {
            *line = candidate;
        } else {
            line.push(',');
            lines.push(part.to_string());
        }
    }
    lines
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

/// Tick labels for an axis over [lo, hi] in log10 of the values (map axes and colour
/// bars). plotters spaces its ticks evenly in log10, at half decades say, so a label must
/// name the value at its tick: 10^-4.5 = 3.16e-5 is 3.2e-5, where 3e-5 would sit 5 % (a
/// few pixels) off. Enough digits that neighbouring ticks (about a tenth of the span
/// apart) never print alike, and at least two.
fn log10_ticks(range: &Range<f64>) -> impl Fn(&f64) -> String {
    let step = ((range.end - range.start) / 10.0).abs();
    let relative = 10f64.powf(step) - 1.0;
    let digits = (1.0 - relative.max(1e-12).log10().floor()).clamp(2.0, 8.0) as usize;
    // A tick whose rounded label would sit more than 0.4 px (of an axis of about 400 px)
    // off it stays an unlabelled mark: over one decade 10^-2.9 would read 0.0013 where
    // it is 0.00126, and longer labels crowd the axis title; decades and the like stay.
    let slack = 0.4 / 400.0 * (range.end - range.start).abs();
    move |v: &f64| {
        let label = significant(10f64.powf(*v), digits, 1e-2);
        let close = label
            .parse::<f64>()
            .is_ok_and(|shown| (shown.log10() - v).abs() <= slack);
        if close {
            label
        } else {
            String::new()
        }
    }
}

/// Tick labels for a log axis over [lo, hi] (values, not their logarithms). plotters
/// puts a tick at every 1..9 × 10^k where the axis spans few decades, and near each decade's
/// end those crowd (9e-3 and 0.01 are 29 px apart on 1.2 decades): only the mantissas of
/// the finest of {1..9}, {1, 2, 3, 5}, {1, 2, 5}, {1} whose closest labels stay 60 px apart
/// are labelled; the other ticks stay as unlabelled marks.
fn log_ticks(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    // The plot area is about 85 % of the chart's width. (On a y axis, whose labels need
    // a line's height rather than 60 px, the rule is stricter than it has to be: see
    // [`log_y_ticks`].)
    log_ticks_apart(lo, hi, 0.85 * SIZE.0 as f64, 60.0)
}

/// [`log_ticks`] for the y axis of a response curve: its plot area is about 70 % of the
/// chart's height, and labels a line apart (24 px) do not crowd.
fn log_y_ticks(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    log_ticks_apart(lo, hi, 0.7 * SIZE.1 as f64, 24.0)
}

/// The ticks plotters should put on a log y axis over [lo, hi] ([`draw_mesh`]'s
/// `y_labels`): over up to four decades every m·10^k (plotters puts them there when asked
/// for ten a decade), for [`log_y_ticks`] to label those that fit; beyond, the decades.
fn log_y_labels(lo: f64, hi: f64) -> Option<usize> {
    let decades = (hi / lo).log10().abs().floor().max(1.0) as usize;
    (decades <= 4).then_some(10 * decades)
}

/// The labels of a log axis `pixels` long over [lo, hi]: on the finest mantissa set
/// whose closest labels stay `apart` pixels apart (see [`log_ticks`]).
fn log_ticks_apart(lo: f64, hi: f64, pixels: f64, apart: f64) -> impl Fn(&f64) -> String {
    const SETS: [&[u32]; 4] = [
        &[1, 2, 3, 4, 5, 6, 7, 8, 9],
        &[1, 2, 3, 5],
        &[1, 2, 5],
        &[1],
    ];
    let px_per_decade = pixels / (hi / lo).log10().abs().max(1e-3);
    let closest = |set: &[u32]| {
        let mut m: Vec<f64> = set.iter().map(|&d| f64::from(d)).collect();
        m.push(10.0);
        m.windows(2)
            .map(|w| (w[1] / w[0]).log10())
            .fold(f64::INFINITY, f64::min)
    };
    let labelled: &'static [u32] = SETS
        .into_iter()
        .find(|set| closest(set) * px_per_decade >= apart)
        .unwrap_or(&[1]);
    move |v: &f64| {
        // (A decade whose log10 rounds below the integer gives 10.)
        let mantissa = match (v / 10f64.powf(v.log10().floor())).round() as u32 {
            10 => 1,
            m => m,
        };
        // Not `tick`: nothing on a log axis is rounding noise at zero.
        if labelled.contains(&mantissa) {
            significant(*v, 3, 1e-2)
        } else {
            String::new()
        }
    }
}

/// `svg` without repeats of a text element already written (the same tag and text):
/// plotters 0.3.7 writes the decade that ends a run of light log ticks twice (its light
/// ticks of a decade run up to 10×), and the two copies would print over each other.
fn without_repeated_texts(svg: &str) -> String {
    let mut seen = std::collections::HashSet::new();
    let mut out = String::with_capacity(svg.len());
    let mut rest = svg;
    while let Some(start) = rest.find("<text ") {
        out.push_str(&rest[..start]);
        let Some(len) = rest[start..].find("</text>").map(|e| e + "</text>".len()) else {
            break;
        };
        let element = &rest[start..start + len];
        rest = &rest[start + len..];
        if seen.insert(element) {
            out.push_str(element);
        } else {
            // The repeat's line break goes with it.
            rest = rest.strip_prefix('\n').unwrap_or(rest);
        }
    }
    out.push_str(rest);
    out
}

/// Whether a log axis over [lo, hi] spans less than two decades (see [`draw_mesh`]).
fn few_decades(lo: f64, hi: f64) -> bool {
    (hi / lo).log10().abs() < 2.0
}

/// A log axis over [lo, hi], widened by a relative 1e-12 at both ends. plotters labels
/// the decades from 10^ceil(ln lo / ln 10) up to hi, and in floating point ln 0.001 / ln 10
/// is −2.9999999999999996: an axis starting on a decade would lose that decade's label.
fn log_span(lo: f64, hi: f64) -> (f64, f64) {
    (lo * (1.0 - 1e-12), hi * (1.0 + 1e-12))
}

/// The smallest and the largest of `values` ((∞, −∞) where there are none).
fn extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    })
}

fn padded(lo: f64, hi: f64) -> Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        // No finite value to show (an extreme input's observables overflowed): an
        // empty axis over [0, 1], not a range the plotting library refuses.
        return 0.0..1.0;
    }
    let span = if hi > lo {
        hi - lo
    } else {
        lo.abs().max(1e-12)
    };
    let (start, end) = (lo - 0.06 * span, hi + 0.06 * span);
    if !(start.is_finite() && end.is_finite()) {
        // Values near the largest double: the padding itself would overflow.
        return lo..hi.max(lo.next_up());
    }
    start..end
}

type Svg<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// Axes, titles, tick labels and the light grid, in the common style.
fn draw_mesh<'a, X, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, Y>>,
    x_desc: impl Into<String>,
    y_desc: impl Into<String>,
    x_ticks: &dyn Fn(&f64) -> String,
    y_ticks: &dyn Fn(&f64) -> String,
    few_decades: (bool, bool),
    y_labels: Option<usize>,
) -> Result<(), ChartError>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut mesh = chart.configure_mesh();
    if let Some(n) = y_labels {
        mesh.y_labels(n);
    }
    // On a log axis spanning less than two decades ([`few_decades`]) plotters puts its
    // ticks at 1..9 × 10^k and would draw 99 light lines a decade besides, crowded at the
    // decade's top; with at most 8 per tick it draws none between the ticks.
    if few_decades.0 {
        mesh.x_max_light_lines(8);
    }
    if few_decades.1 {
        mesh.y_max_light_lines(8);
    }
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(x_ticks)
        .y_label_formatter(y_ticks)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)
}

/// The caption under a chart (the fixed parameters), on two lines where it is long.
fn draw_caption(area: &Svg<'_>, text: String, left: i32, font_size: u32) -> Result<(), ChartError> {
    let width = area.dim_in_pixel().0;
    for (k, line) in caption_lines(&text, font_size, width)
        .into_iter()
        .enumerate()
    {
        area.draw(&Text::new(
            line,
            (left, 6 + k as i32 * (font_size as i32 + 4)),
            ("sans-serif", font_size)
                .into_font()
                .color(&RGBColor(60, 60, 60)),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

/// The first drawing that finds room for its `part`: `draw` at each of `settings` in
/// turn (more headroom on an axis, a wider one), `Some` once it fits; else
/// [`ChartError::NoRoom`].
fn first_fitting(
    settings: &[f64],
    chart: &str,
    part: &'static str,
    mut draw: impl FnMut(f64) -> Result<Option<String>, ChartError>,
) -> Result<String, ChartError> {
    for &setting in settings {
        if let Some(svg) = draw(setting)? {
            return Ok(svg);
        }
    }
    Err(ChartError::NoRoom {
        chart: chart.to_string(),
        part,
    })
}

/// A chart that could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChartError {
    /// The drawing backend failed: its error, in words (plotters' error types are generic
    /// over their backend).
    #[error("drawing failed: {0}")]
    Drawing(String),
    /// The layout found no room for a part of the chart.
    #[error("{chart}: no room for {part}")]
    NoRoom {
        /// The chart.
        chart: String,
        /// What found no room.
        part: &'static str,
    },
}

fn draw_err<E: std::fmt::Display>(e: E) -> ChartError {
    ChartError::Drawing(e.to_string())
}

/// All charts a scene asks for, as (file name, SVG).
pub fn scene_charts(result: &SceneResult) -> Result<Vec<(String, String)>, ChartError> {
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
    if result.scene.sensitivities {
        for b in &result.branches {
            files.push((
                super::elasticity_chart_file(&b.name),
                elasticity_chart(result, b)?,
            ));
        }
    }
    for m in &result.maps {
        files.push((super::map_chart_file(&m.map.name), map_chart(result, m)?));
    }
    Ok(files)
}

/// Branches with points, grouped by swept parameter and axis kind, in scene order: each
/// group shares one response chart.
type BranchGroup<'a> = ((Swept, bool), Vec<&'a BranchResult>);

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

#[cfg(test)]
mod tests {
    use super::*;

    /// The vertical light grid lines of a log axis over [lo, hi].
    fn light_verticals(lo: f64, hi: f64, few: bool) -> usize {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            let mut chart = ChartBuilder::on(&root)
                .x_label_area_size(48)
                .y_label_area_size(78)
                .build_cartesian_2d((lo..hi).log_scale(), 0.0..1.0)
                .unwrap();
            draw_mesh(
                &mut chart,
                "x",
                "y",
                &log_ticks(lo, hi),
                &tick_of,
                (few, false),
                None,
            )
            .unwrap();
            root.present().unwrap();
        }
        svg.lines()
            .filter(|l| l.contains(r##"stroke="#EBEBEB""##))
            .filter(|l| {
                let at = |k: &str| l.split(k).nth(1).and_then(|r| r.split('"').nth(1));
                at(" x1=") == at(" x2=")
            })
            .count()
    }

    fn tick_of(v: &f64) -> String {
        tick(*v)
    }

    #[test]
    fn a_log_axis_of_few_decades_draws_no_crowded_grid() {
        // 1.6 decades: plotters alone draws 99 light lines a decade.
        let (lo, hi) = (2.8e-4, 1.2e-2);
        assert!(few_decades(lo, hi));
        assert!(light_verticals(lo, hi, false) > 100);
        assert!(light_verticals(lo, hi, true) <= 20);
    }

    #[test]
    fn log_axes_label_the_mantissas_that_fit() {
        let labels = |lo: f64, hi: f64, values: &[f64]| -> Vec<String> {
            let f = log_ticks(lo, hi);
            values.iter().map(f).collect()
        };
        // 2.1 decades: 1, 2 and 5 (3 would come within 60 px of 2 and 5).
        assert_eq!(
            labels(2.8e-4, 3.8e-2, &[1e-3, 2e-3, 3e-3, 5e-3, 9e-3, 1e-2, 2e-2]),
            ["1e-3", "2e-3", "", "5e-3", "", "0.01", "0.02"]
        );
        // 1.2 decades: 1, 2, 3 and 5.
        assert_eq!(
            labels(6.3e-4, 1e-2, &[1e-3, 3e-3, 4e-3, 9e-3, 1e-2]),
            ["1e-3", "3e-3", "", "", "0.01"]
        );
        // Six decades: the decades alone, and nothing snapped to zero.
        assert_eq!(
            labels(1e-13, 1e-7, &[1e-13, 2e-13, 1e-12]),
            ["1e-13", "", "1e-12"]
        );
    }
}
