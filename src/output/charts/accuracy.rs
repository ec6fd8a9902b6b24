//! The accuracy report's chart: error against run time per solve.

use super::overlay::{Frame, LegendEntry, Overlay};
use super::{
    draw_err, draw_mesh, few_decades, first_fitting, log_ticks, without_repeated_texts, ChartError,
    PALETTE, SIZE,
};
use crate::results::{AccuracyMethod, AccuracyReport};
use plotters::prelude::*;

/// Error of F̄_ad against wall time per solve, log–log, one line per method.
pub fn accuracy_chart(r: &AccuracyReport) -> Result<String, ChartError> {
    let floor = 1e-16;
    let pts = |m: &AccuracyMethod| -> Vec<(f64, f64)> {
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
    // Where the legend finds no free corner, the error axis grows headroom for it.
    first_fitting(
        &[3.0, 30.0, 300.0, 3000.0],
        "the accuracy chart",
        "the legend",
        |headroom| {
            let mut svg = String::new();
            let overlay = {
                let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
                root.fill(&WHITE).map_err(draw_err)?;
                let (x, y) = ((tlo * 0.8, thi * 1.25), (elo * 0.3, ehi * headroom));
                let mut chart = ChartBuilder::on(&root)
                    .caption(
                        "error of F̄_ad against run time per solve",
                        ("sans-serif", 22),
                    )
                    .margin(14)
                    .x_label_area_size(48)
                    .y_label_area_size(78)
                    .build_cartesian_2d((x.0..x.1).log_scale(), (y.0..y.1).log_scale())
                    .map_err(draw_err)?;
                draw_mesh(
                    &mut chart,
                    "wall time per solve [s]",
                    "|F̄_ad − F̄_ad(reference)|",
                    &log_ticks(x.0, x.1),
                    &log_ticks(y.0, y.1),
                    (few_decades(x.0, x.1), few_decades(y.0, y.1)),
                    None,
                )?;
                let frame = Frame::new(
                    chart.plotting_area().get_pixel_range(),
                    (x.0, x.1, true),
                    (y.0, y.1, true),
                );
                let mut overlay = Overlay::new(SIZE);
                let mut legend: Vec<LegendEntry> = Vec::new();
                for (k, m) in r.methods.iter().enumerate() {
                    let colour = PALETTE[k % PALETTE.len()];
                    let points: Vec<(f64, f64)> = pts(m).into_iter().map(|p| frame.px(p)).collect();
                    overlay.series(&points, colour);
                    for p in points {
                        overlay.dot(p, colour);
                    }
                    legend.push((
                        // Times of solves that started elsewhere than the free sphere (where
                        // Newton does not converge from there) are of warm starts: say so.
                        if m.runs.iter().all(|r| r.from == "the free sphere") {
                            format!("{} (order {:.2})", m.method, m.observed_order)
                        } else {
                            format!(
                                "{} (order {:.2}; not timed from the free sphere)",
                                m.method, m.observed_order
                            )
                        },
                        colour,
                    ));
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
