//! Elasticity charts: at each point of a branch that carries sensitivities (its marks,
//! each side of a kink), the elasticities ∂ln y/∂ln p of F̄_ad and of the scene's other
//! drawn observables as horizontal bars, the inputs sorted by the size of F̄_ad's, so that
//! a reader sees at once which parameter dominates.

use super::{branch_caption, caption_height, draw_caption, draw_err, si_symbol, symbol};
use super::{swept_value, tick, title_font, ChartError, PALETTE, SIZE};
use crate::cell::sensitivity::{Input, Sensitivities};
use crate::cell::{Curve, Quantity};
use crate::format::significant;
use crate::output::sensitivity_points;
use crate::results::{BranchResult, SceneResult};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Height of one bar (its value label's line), and of a panel's title and axis.
const BAR: u32 = 13;
const PANEL_FRAME: u32 = 84;

/// Width of a character of a value label (11 px sans-serif), an upper estimate.
const LABEL_CHAR: f64 = 6.6;

/// Width of a character of a legend title (14 px sans-serif), an upper estimate; where
/// the legend starts.
const LEGEND_CHAR: f64 = 8.4;
const LEGEND_LEFT: i32 = 60;

/// Height of one input's row: a bar per observable in 80 % of it.
fn row_height(bars: usize) -> u32 {
    (BAR * bars as u32 * 5).div_ceil(4)
}

/// The symbol of an input for labels.
fn input_symbol(input: Input) -> &'static str {
    match input {
        Input::Group(g) => symbol(g),
        Input::Si(s) => si_symbol(s),
    }
}

/// The observables a panel draws: F̄_ad, then the scene's other curves that are observables.
fn drawn_quantities(result: &SceneResult) -> Vec<Quantity> {
    let mut drawn = vec![Quantity::FAd];
    for curve in &result.scene.curves {
        if let Curve::Of(q) = curve {
            if Quantity::OBSERVABLES.contains(q) && !drawn.contains(q) {
                drawn.push(*q);
            }
        }
    }
    drawn
}

/// The elasticity chart of branch `b`: a panel per point and side.
pub fn elasticity_chart(result: &SceneResult, b: &BranchResult) -> Result<String, ChartError> {
    let quantities = drawn_quantities(result);
    let mut panels: Vec<(String, &Sensitivities)> = Vec::new();
    let mut missing: Vec<String> = Vec::new();
    for (at, value, record) in sensitivity_points(b) {
        let place = format!("{at}, {} = {}", b.param, swept_value(b.param, value));
        if let crate::results::SensitivityRecord::Missing { error } = record {
            missing.push(format!("{place}: {error}"));
        }
        for set in record.sets() {
            let side = set.side.map_or(String::new(), |s| {
                format!(", {} side", s.name().replace('_', "-"))
            });
            panels.push((format!("{place}{side}"), set));
        }
    }
    let title = format!(
        "{}: elasticities ∂ln y/∂ln p along {}",
        result.scene.name, b.name
    );
    // Points without sensitivities are named under the chart, with the reason.
    let mut caption = branch_caption(&result.scene, b);
    if !missing.is_empty() {
        caption = format!("none at {}. {caption}", missing.join("; "));
    } else if panels.is_empty() {
        caption = format!("no marks and no kink on this branch. {caption}");
    }
    let row = row_height(quantities.len());
    let rows_of = |set: &Sensitivities| set.inputs.len() as u32;
    let caption_h = caption_height(&caption, 14, SIZE.0);
    // The legend: a swatch and a title per observable, wrapped into rows.
    let mut legend: Vec<(i32, i32)> = Vec::new();
    let (mut x, mut y) = (LEGEND_LEFT, 0);
    // In an SI scene the observables with units are SI ones, and their elasticities too.
    let legend_title = |q: &Quantity| match result.scene.si {
        Some(_) => super::si_title(Curve::Of(*q)),
        None => q.title(),
    };
    for q in &quantities {
        let width = 34 + (LEGEND_CHAR * legend_title(q).chars().count() as f64).ceil() as i32;
        if x > LEGEND_LEFT && x + width > SIZE.0 as i32 - 10 {
            (x, y) = (LEGEND_LEFT, y + 22);
        }
        legend.push((x, y));
        x += width;
    }
    let legend_h = 36 + legend.last().map_or(0, |l| l.1) as u32;
    let height = 50
        + legend_h
        + panels
            .iter()
            .map(|(_, s)| PANEL_FRAME + row * rows_of(s))
            .sum::<u32>()
        + caption_h;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        root.draw(&Text::new(
            title.clone(),
            (SIZE.0 as i32 / 2, 12),
            ("sans-serif", title_font(&title, 19, SIZE.0))
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw_err)?;
        for (k, (q, &(x, y))) in quantities.iter().zip(&legend).enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            root.draw(&Rectangle::new(
                [(x, 56 + y), (x + 18, 68 + y)],
                colour.filled(),
            ))
            .map_err(draw_err)?;
            root.draw(&Text::new(
                legend_title(q),
                (x + 24, 55 + y),
                ("sans-serif", 14),
            ))
            .map_err(draw_err)?;
        }
        let mut top = 50 + legend_h;
        for (panel_title, set) in &panels {
            let h = PANEL_FRAME + row * rows_of(set);
            let area = root.clone().shrink((0, top), (SIZE.0, h));
            draw_panel(&root, &area, panel_title, set, &quantities)?;
            top += h;
        }
        let lower = root.clone().shrink((0, top), (SIZE.0, caption_h));
        draw_caption(&lower, caption, 18, 14)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// One panel: the inputs as rows, sorted by |elasticity of F̄_ad| (largest on top), a bar
/// per observable, each labelled with its value.
fn draw_panel(
    root: &super::Svg<'_>,
    area: &super::Svg<'_>,
    title: &str,
    set: &Sensitivities,
    quantities: &[Quantity],
) -> Result<(), ChartError> {
    let of = |q: Quantity, k: usize| set.of(q).and_then(|o| o.elasticity(k));
    let mut order: Vec<usize> = (0..set.inputs.len()).collect();
    let size = |k: usize| of(Quantity::FAd, k).map_or(-1.0, f64::abs);
    order.sort_by(|a, b| size(*b).total_cmp(&size(*a)));
    let values: Vec<f64> = quantities
        .iter()
        .flat_map(|q| (0..set.inputs.len()).filter_map(move |k| of(*q, k)))
        .collect();
    let lo = values.iter().copied().fold(0.0f64, f64::min);
    let hi = values.iter().copied().fold(0.0f64, f64::max);
    let span = (hi - lo).max(1e-300);
    // Room for the value labels at the bars' ends.
    let x = (lo - 0.22 * span * (lo < 0.0) as u8 as f64)..(hi + 0.22 * span);
    let n = set.inputs.len() as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin_left(14)
        .margin_right(24)
        .margin_top(6)
        .x_label_area_size(34)
        .y_label_area_size(70)
        .build_cartesian_2d(x, 0.0..n)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .x_labels(7)
        .x_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)?;
    let bars = quantities.len() as f64;
    for (row, &k) in order.iter().enumerate() {
        // Top row first.
        let base = n - 1.0 - row as f64;
        let name = input_symbol(set.inputs[k].input);
        let (px, py) = chart.backend_coord(&(chart.x_range().start, base + 0.5));
        root.draw(&Text::new(
            name,
            (px - 10, py),
            ("sans-serif", 15)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(draw_err)?;
        for (j, q) in quantities.iter().enumerate() {
            let Some(e) = of(*q, k) else { continue };
            // A bar too short to see is left out; its value is still written.
            let colour = PALETTE[j % PALETTE.len()];
            // F̄_ad's bar on top of its row.
            let y1 = base + 0.9 - 0.8 * j as f64 / bars;
            let y0 = base + 0.9 - 0.8 * (j + 1) as f64 / bars;
            let (zero, _) = chart.backend_coord(&(0.0, y0));
            if chart.backend_coord(&(e, y0)).0 != zero {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(0.0, y0), (e, y1)],
                        colour.filled(),
                    )))
                    .map_err(draw_err)?;
            }
            // The value beside the bar's end, outside it; start-anchored either side (a
            // label left of a negative bar starts its estimated width before the end).
            let (ex, ey) = chart.backend_coord(&(e, 0.5 * (y0 + y1)));
            let label = significant(e, 3, 1e-2);
            let x = if e >= 0.0 {
                ex + 4
            } else {
                ex - 4 - (LABEL_CHAR * label.chars().count() as f64).ceil() as i32
            };
            root.draw(&Text::new(
                label,
                (x, ey),
                ("sans-serif", 11)
                    .into_font()
                    .color(&RGBColor(60, 60, 60))
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(draw_err)?;
        }
    }
    // The zero line.
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (0.0, n)],
            BLACK.stroke_width(1),
        )))
        .map_err(draw_err)?;
    Ok(())
}
