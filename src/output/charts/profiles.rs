//! Profiles at the marks of a branch: the cell's shape at equal scale, and quantities
//! along the membrane against the height above the substrate.

use super::{
    branch_caption, draw_caption, draw_err, draw_legend, draw_line, draw_mesh, linear_ticks,
    padded, symbol, tick, PALETTE, SIZE,
};
use crate::cell::Profile;
use crate::format::number;
use crate::results::{BranchResult, MarkRecord, SceneResult};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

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
    quantity: Profile,
) -> Result<String, String> {
    // The free membrane and the contact front; the flat contact is the point h̄ = 0.
    let rows = |m: &MarkRecord| -> Vec<(f64, f64)> {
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
            .map(|r| (r.h, quantity.of(r).unwrap_or(f64::NAN)))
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
                    quantity.title(),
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
            quantity.title(),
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
