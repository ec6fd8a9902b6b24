//! Profiles at the marks of a branch: the cell's shape at equal scale, and quantities
//! along the membrane against the height above the substrate.

use super::{
    branch_caption, caption_height, draw_caption, draw_err, draw_legend, draw_line, draw_mesh,
    linear_ticks, padded, swept_symbol, swept_value, tick, PALETTE, SIZE,
};
use crate::cell::Profile;
use crate::format::prefixed;
use crate::results::{BranchResult, MarkRecord, SceneResult};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

fn mark_label(b: &BranchResult, value: f64) -> String {
    format!(
        "{} = {}",
        swept_symbol(b.param),
        swept_value(b.param, value)
    )
}

/// SI factors of a mark's profile (none for a dimensionless scene): lengths (d = 2r₀),
/// receptor density (ρ_r0) and binding force density (γ₂ = C ρ_r0 / d⁵).
struct ProfileSi {
    length: f64,
    density: f64,
    binding: f64,
}

fn profile_si(m: &MarkRecord) -> Option<ProfileSi> {
    let si = &m.solution.si.as_ref()?.inputs;
    let d = si.diameter();
    Some(ProfileSi {
        length: d,
        density: si.rho_r0,
        binding: si.c * si.rho_r0 / (d * d * d * d * d),
    })
}

/// A profile quantity's SI unit and factor at a mark (dimensionless ones: none).
fn profile_unit(quantity: Profile, si: &ProfileSi) -> Option<(&'static str, f64)> {
    match quantity {
        Profile::Rho => Some(("m⁻²", si.density)),
        Profile::FB => Some(("N/m²", si.binding)),
        _ => None,
    }
}

/// Cell shapes h̄ against ±ū at every mark of a branch, with the substrate, at equal scale.
pub fn shape_chart(result: &SceneResult, b: &BranchResult) -> Result<String, String> {
    // In SI: lengths in m, prefixed for the largest; else in units of 2r₀.
    let metres = |m: &MarkRecord| profile_si(m).map_or(1.0, |s| s.length);
    let si = result.scene.si.is_some();
    let largest = b.marks.iter().map(metres).fold(0.0, f64::max);
    let (factor, unit) = if si {
        prefixed("m", largest)
    } else {
        (1.0, String::new())
    };
    let scale = |m: &MarkRecord| metres(m) / factor;
    let reference = if si { largest / factor } else { 1.0 };
    let umax = b
        .marks
        .iter()
        .flat_map(|m| m.profile.iter().map(move |r| r.u * scale(m)))
        .fold(0.5 * reference, f64::max)
        * 1.45;
    let hmax = b
        .marks
        .iter()
        .flat_map(|m| m.profile.iter().map(move |r| r.h * scale(m)))
        .fold(reference, f64::max)
        * 1.08;
    let hmin = -0.08 * reference;
    // Equal scaling: the plotting area's aspect ratio matches the data ranges.
    let plot_h = 460.0;
    let plot_w = plot_h * (2.0 * umax) / (hmax - hmin);
    let caption = branch_caption(&result.scene, b);
    let (label_x, label_y, margin, top) = (48.0, 60.0, 14.0, 40.0);
    let width = (plot_w + label_y + 2.0 * margin).round() as u32;
    let bottom = caption_height(&caption, 13, width) as f64;
    let height = (plot_h + label_x + 2.0 * margin + top + bottom).round() as u32;
    let (x_title, y_title) = if si {
        (format!("radius ±u [{unit}]"), format!("height h [{unit}]"))
    } else {
        ("radius ±ū".to_string(), "height h̄".to_string())
    };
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
            .x_desc(x_title)
            .y_desc(y_title)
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
            let k = scale(m);
            let mut outline: Vec<(f64, f64)> =
                m.profile.iter().map(|r| (r.u * k, r.h * k)).collect();
            outline.extend(m.profile.iter().rev().map(|r| (-r.u * k, r.h * k)));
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
    // In SI: heights in m and densities in SI, prefixed for the largest values.
    let si = result.scene.si.is_some();
    let raw_scale = |m: &MarkRecord| -> (f64, f64) {
        match profile_si(m) {
            Some(s) => (s.length, profile_unit(quantity, &s).map_or(1.0, |u| u.1)),
            None => (1.0, 1.0),
        }
    };
    let x_largest = b.marks.iter().map(|m| raw_scale(m).0).fold(0.0, f64::max);
    let y_largest = b
        .marks
        .iter()
        .flat_map(|m| {
            let k = raw_scale(m).1;
            m.profile
                .iter()
                .filter_map(move |r| quantity.of(r).map(|v| (v * k).abs()))
        })
        .fold(0.0, f64::max);
    let (x_factor, x_unit) = if si {
        prefixed("m", x_largest)
    } else {
        (1.0, String::new())
    };
    let y_si = b
        .marks
        .first()
        .and_then(profile_si)
        .and_then(|s| profile_unit(quantity, &s))
        .map(|(unit, _)| prefixed(unit, y_largest));
    let y_factor = y_si.as_ref().map_or(1.0, |u| u.0);
    let scale = |m: &MarkRecord| {
        let (x, y) = raw_scale(m);
        (
            x / x_factor,
            if y_si.is_some() { y / y_factor } else { 1.0 },
        )
    };
    let x_title = if si {
        format!("height above the substrate h [{x_unit}]")
    } else {
        "height above the substrate h̄".to_string()
    };
    let y_title = match &y_si {
        Some((_, unit)) => format!("{} [{unit}]", quantity.title()),
        None => quantity.title().to_string(),
    };
    // The free membrane and the contact front; the flat contact is the point h̄ = 0.
    let rows = |m: &MarkRecord| -> Vec<(f64, f64)> {
        let (kx, ky) = scale(m);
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
            .map(|r| (r.h * kx, quantity.of(r).map_or(f64::NAN, |v| v * ky)))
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
    let caption = branch_caption(&result.scene, b);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (upper, lower) = root.split_vertically(SIZE.1 - caption_height(&caption, 14, SIZE.0));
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
        draw_mesh(&mut chart, x_title, y_title, &x_ticks, &y_ticks)?;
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
