//! The lines a sweep prints for people: one per branch, notes, and warnings.

use crate::cell::Quantity;
use crate::format::{prefixed, significant, with_unit, Exact};
use crate::model::Swept;
use crate::output;
use crate::results::{BranchResult, CellEvent, SceneResult};
use std::io::Write as _;

/// `v` to the digits its uncertainty `u` leaves known (the last one at u's order), or to
/// ten significant digits where it has none.
pub(super) fn known_digits(v: f64, u: Option<f64>) -> String {
    let digits = match u.filter(|u| *u > 0.0 && v != 0.0) {
        Some(u) => (v.abs().log10().floor() - u.log10().floor() + 1.0).clamp(3.0, 15.0) as usize,
        None => 10,
    };
    significant(v, digits, 1e-3)
}

/// The summary line of a branch (in SI where the branch is).
pub(super) fn branch_line(scene: &SceneResult, b: &BranchResult) -> String {
    let kinks: Vec<String> = b
        .kinks()
        .map(|e| {
            let uncertainty = match e.kind {
                CellEvent::Kink { uncertainty, .. } => uncertainty,
                _ => None,
            };
            match (&e.solution.si, b.param) {
                (Some(si), Swept::Si(n)) => {
                    // The value and its uncertainty in the value's prefixed unit.
                    let (factor, unit) = prefixed(n.unit(), e.value);
                    let u = uncertainty.map(|u| u / factor);
                    format!(
                        "; kink at {} = {} {unit}{} (F_ad = {})",
                        b.param,
                        known_digits(e.value / factor, u),
                        u.map_or(String::new(), |u| {
                            format!(" ± {} {unit}", significant(u, 1, 1e-3))
                        }),
                        si.values
                            .get(Quantity::FAd)
                            .map_or("?".into(), |f| with_unit(f, "N"))
                    )
                }
                _ => format!(
                    "; kink at {} = {}{} (F_ad = {})",
                    b.param,
                    known_digits(e.value, uncertainty),
                    uncertainty.map_or(String::new(), |u| format!(" ± {u:.0e}")),
                    significant(e.solution.observables.f_ad, 8, 1e-3)
                ),
            }
        })
        .collect();
    format!(
        "{}/{}: {} points, {}{} [{:.2} s]",
        scene.scene.name,
        b.name,
        b.points.len(),
        b.outcome,
        kinks.concat(),
        b.timing.wall_s
    )
}

/// Say `line` (a note or a warning, with its word) on stderr.
pub(super) fn note(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Tell `note` which map rows stopped before the end of their axis.
pub(super) fn warn_cut_rows(result: &SceneResult, note: &dyn Fn(&str)) {
    for m in &result.maps {
        let cut: Vec<String> = output::cut_rows(m)
            .map(|(y, outcome)| format!("{} = {}: {outcome}", m.map.y.swept(), Exact(y)))
            .collect();
        if !cut.is_empty() {
            note(&format!(
                "warning: {}/{}: {} of {} rows stopped before the end of {} (summary.json, rows_cut_short): {}",
                result.scene.name,
                m.map.name,
                cut.len(),
                m.rows.len(),
                m.map.x.swept(),
                cut.join("; ")
            ));
        }
    }
}
