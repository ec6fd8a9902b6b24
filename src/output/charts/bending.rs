//! The bending answer's chart: how F̄_ad, ū_c and h̄_T move with κ̄_b, each relative to
//! the fluid model's value, on a log axis of κ̄_b.

use super::overlay::{Frame, LegendEntry, Overlay};
use super::{
    draw_err, draw_mesh, few_decades, first_fitting, linear_ticks, log_ticks,
    without_repeated_texts, ChartError, PALETTE, SIZE,
};
use plotters::prelude::*;

/// One curve of [`bending_chart`]: its legend and its points (κ̄_b, value / fluid value).
pub type RelativeCurve = (String, Vec<(f64, f64)>);

/// Curves of quantities relative to their fluid values against κ̄_b (log), with a
/// dashed vertical line at each of `marks` (κ̄_b, label).
pub fn bending_chart(
    title: &str,
    curves: &[RelativeCurve],
    marks: &[(f64, String)],
) -> Result<String, ChartError> {
    let all = || curves.iter().flat_map(|(_, p)| p.iter());
    let (xlo, xhi) = all().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (ylo, yhi) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    // Where the legend finds no free corner, the value axis grows headroom for it.
    first_fitting(
        &[0.05, 0.3, 0.6, 1.0],
        "the bending chart",
        "the legend",
        |headroom| {
            let mut svg = String::new();
            let overlay = {
                let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
                root.fill(&WHITE).map_err(draw_err)?;
                let span = (yhi - ylo).max(1e-3);
                let (x, y) = (
                    (xlo / 1.5, xhi * 1.5),
                    (ylo - 0.05 * span, yhi + headroom * span),
                );
                let mut chart = ChartBuilder::on(&root)
                    .caption(title, ("sans-serif", 20))
                    .margin(14)
                    .x_label_area_size(48)
                    .y_label_area_size(70)
                    .build_cartesian_2d((x.0..x.1).log_scale(), y.0..y.1)
                    .map_err(draw_err)?;
                draw_mesh(
                    &mut chart,
                    "bending stiffness κ̄_b",
                    "relative to the fluid model (κ̄_b = 0)",
                    &log_ticks(x.0, x.1),
                    &linear_ticks(&(y.0..y.1)),
                    (few_decades(x.0, x.1), false),
                    None,
                )?;
                for (k, (at, _)) in marks.iter().enumerate() {
                    let colour = PALETTE[(curves.len() + k) % PALETTE.len()];
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(*at, y.0), (*at, y.1)],
                            6,
                            4,
                            colour.stroke_width(1),
                        ))
                        .map_err(draw_err)?;
                }
                let frame = Frame::new(
                    chart.plotting_area().get_pixel_range(),
                    (x.0, x.1, true),
                    (y.0, y.1, false),
                );
                let mut overlay = Overlay::new(SIZE);
                let mut legend: Vec<LegendEntry> = Vec::new();
                for (k, (name, points)) in curves.iter().enumerate() {
                    let colour = PALETTE[k % PALETTE.len()];
                    let px: Vec<(f64, f64)> = points.iter().map(|p| frame.px(*p)).collect();
                    overlay.series(&px, colour);
                    legend.push((name.clone(), colour));
                }
                for (k, (_, label)) in marks.iter().enumerate() {
                    legend.push((label.clone(), PALETTE[(curves.len() + k) % PALETTE.len()]));
                }
                root.present().map_err(draw_err)?;
                overlay
                    .legend(&legend, 15.0, &frame.area)
                    .then_some(overlay)
            };
            Ok(overlay.map(|overlay| overlay.finish(without_repeated_texts(&svg))))
        },
    )
}
