//! Every shipped scene runs, and every chart it asks for is well-formed SVG with one
//! series per branch (or per mark) and one marker per event.

use cellad::cell::observables::Violation;
use cellad::cell::{Curve, Quantity};
use cellad::output;
use cellad::results::{Boundary, CellEvent, Outcome};
use cellad::run::{run_scenes, Silent};
use std::path::Path;

fn shipped() -> Vec<cellad::scene::Scene> {
    let mut paths: Vec<_> = std::fs::read_dir("sweeps")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| cellad::scene::load(p).unwrap())
        .collect()
}

struct Counts {
    series: usize,
    kinks: usize,
    folds: usize,
    invalid: usize,
}

fn count(svg: &str) -> Counts {
    let doc = roxmltree::Document::parse(svg).expect("well-formed SVG");
    let mut c = Counts {
        series: 0,
        kinks: 0,
        folds: 0,
        invalid: 0,
    };
    for n in doc.descendants() {
        let class = n.attribute("class").unwrap_or("");
        match (n.tag_name().name(), class) {
            // Data series: polylines with more than two points.
            ("polyline", "series")
                if n.attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .count()
                    > 2 =>
            {
                c.series += 1
            }
            ("circle", "marker") if n.attribute("r") == Some("6") => c.kinks += 1,
            ("polygon", "marker") => c.folds += 1,
            ("line", "marker") if n.attribute("stroke") == Some("#FF0000") => c.invalid += 1,
            _ => {}
        }
    }
    c
}

#[test]
fn shipped_scenes_run_and_draw_what_they_ask_for() {
    let scenes = shipped();
    let names: Vec<&str> = scenes.iter().map(|s| s.name.as_str()).collect();
    for expected in [
        "binding",
        "debye",
        "diffusion",
        "dilation",
        "ligand",
        "ligand-printed",
    ] {
        assert!(names.contains(&expected), "missing scene {expected}");
    }
    let results = crate::common::shipped_in("sweeps");
    assert_eq!(results.len(), scenes.len());
    for r in results.iter().copied() {
        assert!(
            !r.scene.description.is_empty(),
            "{}: no description",
            r.scene.name
        );
        let files = output::files(r).unwrap();
        let svg = |name: &str| {
            files
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("{}: no {name}", r.scene.name))
                .1
                .clone()
        };
        let charts = files.iter().filter(|(n, _)| n.ends_with(".svg")).count();
        let marked: Vec<_> = r.branches.iter().filter(|b| !b.marks.is_empty()).collect();
        // Curves are drawn for the scene's branches (one parameter each here), profiles per
        // marked branch, one chart per map, and where the scene asks for sensitivities an
        // elasticity chart per branch.
        let curve_groups = usize::from(!r.branches.is_empty());
        let elasticity_charts = if r.scene.sensitivities {
            r.branches.len()
        } else {
            0
        };
        assert_eq!(
            charts,
            r.scene.curves.len() * curve_groups
                + r.scene.profiles.len() * marked.len()
                + r.maps.len()
                + elasticity_charts,
            "{}: charts nobody asked for",
            r.scene.name
        );
        for (b, spec) in r.branches.iter().zip(&r.scene.branches) {
            // A branch with bending ends at the small-contact limit (MODEL.md §11), and
            // lands the marks before it (and a κ̄_b branch's fluid mark at 0).
            let landed = match (spec.bending(&r.scene.params), &b.outcome) {
                (false, outcome) => {
                    assert_eq!(*outcome, Outcome::Reached, "{}/{}", r.scene.name, b.name);
                    spec.marks.len()
                }
                (true, Outcome::Stopped { at, why }) => {
                    assert!(
                        matches!(why, Boundary::SmallContact { .. }),
                        "{}/{}: {why}",
                        r.scene.name,
                        b.name
                    );
                    let (lo, hi) = (spec.from.min(at.value), spec.from.max(at.value));
                    spec.marks
                        .iter()
                        .filter(|m| (lo..=hi).contains(*m) || **m == 0.0)
                        .count()
                }
                (true, outcome) => panic!("{}/{}: {outcome}", r.scene.name, b.name),
            };
            assert_eq!(
                b.marks.len(),
                landed,
                "{}/{}: marks landed",
                r.scene.name,
                b.name
            );
        }
        for obs in &r.scene.curves {
            let c = count(&svg(&format!("{obs}.svg")));
            let events = |is_kind: fn(&CellEvent) -> bool| {
                r.branches
                    .iter()
                    .flat_map(|b| &b.events)
                    .filter(|e| is_kind(&e.kind))
                    .count()
            };
            assert_eq!(c.series, r.branches.len(), "{}/{obs}: series", r.scene.name);
            assert_eq!(
                c.kinks,
                events(|k| matches!(k, CellEvent::Kink { .. })),
                "{}/{obs}: kink markers",
                r.scene.name
            );
            assert_eq!(
                c.folds,
                events(|k| *k == CellEvent::Fold),
                "{}/{obs}: fold markers",
                r.scene.name
            );
            assert_eq!(
                c.invalid > 0,
                // (The small-contact limit is drawn with the same cross.)
                events(|k| matches!(k, CellEvent::Invalid { .. } | CellEvent::SmallContact)) > 0,
                "{}/{obs}: invalid markers",
                r.scene.name
            );
        }
        for b in &marked {
            for prof in &r.scene.profiles {
                let c = count(&svg(&format!("{}-{prof}.svg", b.name)));
                assert_eq!(
                    c.series,
                    b.marks.len(),
                    "{}/{}-{prof}",
                    r.scene.name,
                    b.name
                );
            }
        }
    }
    // The figure groups' marked values are marks of their scenes.
    let marks = |name: &str| -> Vec<f64> {
        results
            .iter()
            .find(|r| r.scene.name == name)
            .unwrap()
            .branches[0]
            .marks
            .iter()
            .map(|m| m.value)
            .collect()
    };
    assert_eq!(marks("ligand"), vec![0.0, 0.1, 0.5, 1.0]);
    assert_eq!(marks("dilation"), vec![0.0, 0.1, 0.25, 0.5]);
    assert_eq!(marks("debye"), vec![0.025, 0.25, 2.5, 25.0]);
    assert_eq!(marks("diffusion"), vec![1e-8, 1e-7, 1e-6, 1e-5]);
    let binding = marks("binding");
    for (m, printed) in binding.iter().zip([1e-7, 1e-6, 1e-5, 1e-4]) {
        assert!((m / (2.0 * std::f64::consts::PI * printed) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn committed_gallery_has_every_shipped_chart() {
    for s in shipped() {
        for obs in &s.curves {
            let p = Path::new("output").join(&s.name).join(format!("{obs}.svg"));
            assert!(p.exists(), "gallery lacks {}", p.display());
        }
    }
}

#[test]
fn fold_and_invalid_events_are_drawn_and_labelled() {
    let scene = cellad::scene::load(Path::new("sweeps/ligand.json")).unwrap();
    let mut r = run_scenes(std::slice::from_ref(&scene), &Silent).remove(0);
    let b = &mut r.branches[0];
    let mut fold = b.events[0].clone();
    fold.kind = CellEvent::Fold;
    fold.value = 0.5;
    let mut invalid = b.events[0].clone();
    invalid.kind = CellEvent::Invalid {
        condition: Violation::MembraneBelowSubstrate,
    };
    invalid.value = 1.5;
    b.events.push(fold);
    b.events.push(invalid);
    let svg =
        output::charts::response_chart(&r, &[&r.branches[0]], Curve::Of(Quantity::FAd)).unwrap();
    let c = count(&svg);
    assert_eq!((c.kinks, c.folds), (1, 1));
    assert!(c.invalid > 0);
    assert!(svg.contains("fold: ρ̄_l* = 0.5") && svg.contains("invalid (membrane_below_substrate)"));
    assert!(svg.contains("kink: ρ̄_l* = 0.98866"));
}

/// The README's main command writes `output/ligand/`: a fresh run must reproduce every
/// committed file there byte for byte (timing.json is not committed), so running it
/// leaves the repository as it is.
#[test]
fn the_main_command_reproduces_the_committed_gallery_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ligand");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
        .args(["sweep", "--quiet", "sweeps/ligand.json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut compared = 0;
    for entry in std::fs::read_dir("output/ligand").unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        if name == "timing.json" {
            continue;
        }
        let fresh = std::fs::read(out.join(&name)).unwrap_or_default();
        assert!(
            fresh == std::fs::read(&path).unwrap(),
            "{name} differs from the gallery"
        );
        compared += 1;
    }
    assert!(compared >= 10, "{compared} files compared");
}
