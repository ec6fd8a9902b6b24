//! The accuracy report's chart: error against run time per solve.

use super::{draw_err, draw_legend, draw_line, draw_mesh, PALETTE, SIZE};
use crate::results::{AccuracyMethod, AccuracyReport};
use plotters::prelude::*;

/// Error of F̄_ad against wall time per solve, log–log, one line per method.
pub fn accuracy_chart(r: &AccuracyReport) -> Result<String, String> {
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
