//! Profiles at the marks of a branch: the cell's shape at equal scale, and quantities
//! along the membrane against the height above the substrate.

use super::overlay::{Frame, LegendEntry, Overlay};
use super::{
    branch_caption, caption_height, draw_caption, draw_err, draw_mesh, extent, first_fitting,
    linear_ticks, padded, swept_symbol, swept_value, tick, title_font, y_label_width, ChartError,
    PALETTE, SIZE,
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
    let scales = si.scales();
    Some(ProfileSi {
        length: scales.length,
        density: si.rho_r0,
        binding: scales.binding,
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
pub fn shape_chart(result: &SceneResult, b: &BranchResult) -> Result<String, ChartError> {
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
    let widest = b
        .marks
        .iter()
        .flat_map(|m| m.profile.iter().map(move |r| r.u * scale(m)))
        .fold(0.5 * reference, f64::max);
    let hmax = b
        .marks
        .iter()
        .flat_map(|m| m.profile.iter().map(move |r| r.h * scale(m)))
        .fold(reference, f64::max)
        * 1.08;
    let hmin = -0.08 * reference;
    // Wider, where the legend finds no free corner.
    first_fitting(
        &[1.45, 1.8, 2.3, 3.0],
        &b.name,
        "the legend of the shapes",
        |widen| shape_at(result, b, widest * widen, hmin, hmax, &scale, (si, &unit)),
    )
}

/// The shape chart at half-width `umax`; none where the legend finds no free place.
fn shape_at(
    result: &SceneResult,
    b: &BranchResult,
    umax: f64,
    hmin: f64,
    hmax: f64,
    scale: &dyn Fn(&MarkRecord) -> f64,
    (si, unit): (bool, &str),
) -> Result<Option<String>, ChartError> {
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
    let overlay = {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (upper, lower) = root.split_vertically(height - bottom as u32);
        let title = format!(
            "{}: cell shapes at the marks of {}",
            result.scene.name, b.name
        );
        let font = title_font(&title, 20, width);
        let mut chart = ChartBuilder::on(&upper)
            .caption(title, ("sans-serif", font))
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
        draw_caption(&lower, caption, 14, 13)?;
        let frame = Frame::new(
            chart.plotting_area().get_pixel_range(),
            (-umax, umax, false),
            (hmin, hmax, false),
        );
        let mut overlay = Overlay::new((width, height));
        let mut legend: Vec<LegendEntry> = Vec::new();
        for (k, m) in b.marks.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            // The meridian from the top pole down to the bottom pole, then mirrored.
            let k = scale(m);
            let mut outline: Vec<(f64, f64)> = m
                .profile
                .iter()
                .map(|r| frame.px((r.u * k, r.h * k)))
                .collect();
            outline.extend(
                m.profile
                    .iter()
                    .rev()
                    .map(|r| frame.px((-r.u * k, r.h * k))),
            );
            overlay.series(&outline, colour);
            legend.push((mark_label(b, m.value), colour));
        }
        root.present().map_err(draw_err)?;
        overlay
            .legend(&legend, 14.0, &frame.area)
            .then_some(overlay)
    };
    Ok(overlay.map(|o| o.finish(svg)))
}

/// Profile `quantity` (rho, f_b, J, J_sp) against h̄ at every mark of a branch.
pub fn profile_chart(
    result: &SceneResult,
    b: &BranchResult,
    quantity: Profile,
) -> Result<String, ChartError> {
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
    let lines: Vec<(String, Vec<(f64, f64)>)> = b
        .marks
        .iter()
        .map(|m| (mark_label(b, m.value), rows(m)))
        .collect();
    let all: Vec<(f64, f64)> = lines.iter().flat_map(|(_, l)| l.iter().copied()).collect();
    let (xlo, xhi) = extent(all.iter().map(|p| p.0));
    let (ylo, yhi) = extent(all.iter().map(|p| p.1));
    let caption = branch_caption(&result.scene, b);
    let title = format!(
        "{}: {} along the membrane at the marks of {}",
        result.scene.name,
        quantity.title(),
        b.name
    );
    let text = ProfileText {
        title: &title,
        caption: &caption,
        x_title: &x_title,
        y_title: &y_title,
    };
    // Where the legend finds no free corner, the y axis grows headroom for it.
    first_fitting(&[0.0, 0.3, 0.7, 1.2], &title, "the legend", |headroom| {
        let y = padded(ylo, yhi);
        let y = y.start..y.end + headroom * (y.end - y.start);
        profile_at(padded(xlo, xhi), y, &lines, &text)
    })
}

/// The texts of a profile chart.
struct ProfileText<'a> {
    title: &'a str,
    caption: &'a str,
    x_title: &'a str,
    y_title: &'a str,
}

/// A profile chart over `x` × `y` with one line per mark; none where the legend finds no
/// free place.
fn profile_at(
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    lines: &[(String, Vec<(f64, f64)>)],
    text: &ProfileText<'_>,
) -> Result<Option<String>, ChartError> {
    let mut svg = String::new();
    let overlay = {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (upper, lower) =
            root.split_vertically(SIZE.1 - caption_height(text.caption, 14, SIZE.0));
        let mut chart = ChartBuilder::on(&upper)
            .caption(
                text.title,
                ("sans-serif", title_font(text.title, 19, SIZE.0)),
            )
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(y_label_width(&y, &linear_ticks(&y)))
            .build_cartesian_2d::<RangedCoordf64, RangedCoordf64>(
                x.clone().into(),
                y.clone().into(),
            )
            .map_err(draw_err)?;
        let (x_ticks, y_ticks) = (linear_ticks(&x), linear_ticks(&y));
        draw_mesh(
            &mut chart,
            text.x_title,
            text.y_title,
            &x_ticks,
            &y_ticks,
            (false, false),
            None,
        )?;
        draw_caption(&lower, text.caption.to_string(), 18, 14)?;
        let frame = Frame::new(
            chart.plotting_area().get_pixel_range(),
            (x.start, x.end, false),
            (y.start, y.end, false),
        );
        let mut overlay = Overlay::new(SIZE);
        let mut legend: Vec<LegendEntry> = Vec::new();
        for (k, (label, points)) in lines.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let pts: Vec<(f64, f64)> = points.iter().map(|p| frame.px(*p)).collect();
            overlay.series(&pts, colour);
            legend.push((label.clone(), colour));
        }
        root.present().map_err(draw_err)?;
        overlay
            .legend(&legend, 15.0, &frame.area)
            .then_some(overlay)
    };
    Ok(overlay.map(|o| o.finish(svg)))
}
