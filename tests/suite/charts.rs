//! Charts at publication quality, checked on the SVG itself for every chart of every
//! shipped scene, the stress set's included (and the accuracy chart): series keep sub-pixel precision, no series
//! vertex lies inside a legend box, and no text's estimated extent overlaps a data
//! series, the colour bar or the heat cells, or leaves the canvas.

use cellad::output::charts::overlay::{text_box, Anchor, Rect};
use cellad::run::{run_scenes, Silent};
use roxmltree::{Document, Node};

/// Every chart, computed once for all the tests here.
fn shipped_charts() -> &'static [(String, String)] {
    static CHARTS: std::sync::OnceLock<Vec<(String, String)>> = std::sync::OnceLock::new();
    CHARTS.get_or_init(compute_charts)
}

/// The chart `name` among `charts`.
fn named<'a>(charts: &'a [(String, String)], name: &str) -> &'a str {
    &charts
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no {name}"))
        .1
}

/// The shipped chart `name` (scene/file).
fn shipped_chart(name: &str) -> &'static str {
    named(shipped_charts(), name)
}

fn compute_charts() -> Vec<(String, String)> {
    // The gallery and the stress set, whose branches end early in every way they can.
    let mut charts = Vec::new();
    for (_, r) in crate::common::shipped() {
        for (name, svg) in cellad::output::charts::scene_charts(r).unwrap() {
            charts.push((format!("{}/{name}", r.scene.name), svg));
        }
    }
    // And the committed accuracy chart.
    let accuracy = std::fs::read_to_string("output/accuracy/accuracy.svg").unwrap();
    charts.push(("accuracy/accuracy.svg".into(), accuracy));
    charts
}

fn class<'a>(n: &Node<'a, 'a>) -> &'a str {
    n.attribute("class").unwrap_or("")
}

fn num(n: &Node, key: &str) -> f64 {
    n.attribute(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{key} of {n:?}"))
}

fn points(n: &Node) -> Vec<(f64, f64)> {
    n.attribute("points")
        .unwrap_or("")
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

fn rect(n: &Node) -> Rect {
    let (x, y) = (num(n, "x"), num(n, "y"));
    Rect {
        x0: x,
        y0: y,
        x1: x + num(n, "width"),
        y1: y + num(n, "height"),
    }
}

/// The estimated extent of a text element as plotters or the overlay wrote it: its
/// anchor, its baseline shift (`dy`) and a rotation by ±90° about its anchor point.
fn text_extent(n: &Node) -> Option<Rect> {
    let text: String = n
        .descendants()
        .filter(|d| d.is_text())
        .filter_map(|d| d.text())
        .collect();
    let chars = text.trim().chars().count();
    if chars == 0 {
        return None;
    }
    let (x, y, size) = (num(n, "x"), num(n, "y"), num(n, "font-size"));
    let shift = match n.attribute("dy") {
        Some("0.5ex") => 0.25 * size,
        Some("-0.5ex") => -0.25 * size,
        Some("0.76em") => 0.76 * size,
        Some("1em") => size,
        None => 0.0,
        Some(other) => panic!("unknown dy {other}"),
    };
    let anchor = match n.attribute("text-anchor") {
        Some("middle") => Anchor::Middle,
        Some("end") => Anchor::End,
        _ => Anchor::Start,
    };
    let b = text_box(x, y + shift, size, chars, anchor);
    if let Some(t) = n.attribute("transform").filter(|t| t.starts_with("rotate")) {
        // rotate(angle, cx, cy) about the anchor: turn the box's corners with it.
        let angle: f64 = t
            .trim_start_matches("rotate(")
            .split([',', ' ', ')'])
            .next()
            .and_then(|a| a.trim().parse().ok())
            .unwrap();
        let (sin, cos) = angle.to_radians().sin_cos();
        let turn = |px: f64, py: f64| {
            let (dx, dy) = (px - x, py - y);
            (x + dx * cos - dy * sin, y + dx * sin + dy * cos)
        };
        let corners = [
            turn(b.x0, b.y0),
            turn(b.x1, b.y0),
            turn(b.x0, b.y1),
            turn(b.x1, b.y1),
        ];
        let xs = corners.iter().map(|c| c.0);
        let ys = corners.iter().map(|c| c.1);
        return Some(Rect {
            x0: xs.clone().fold(f64::INFINITY, f64::min),
            y0: ys.clone().fold(f64::INFINITY, f64::min),
            x1: xs.fold(f64::NEG_INFINITY, f64::max),
            y1: ys.fold(f64::NEG_INFINITY, f64::max),
        });
    }
    Some(b)
}

struct Parsed {
    size: (f64, f64),
    series: Vec<Vec<(f64, f64)>>,
    legends: Vec<Rect>,
    texts: Vec<(String, Rect)>,
    cells: Vec<Rect>,
    bars: Vec<Rect>,
}

fn parse(svg: &str) -> Parsed {
    let doc = Document::parse(svg).expect("well-formed SVG");
    let root = doc.root_element();
    let mut p = Parsed {
        size: (num(&root, "width"), num(&root, "height")),
        series: Vec::new(),
        legends: Vec::new(),
        texts: Vec::new(),
        cells: Vec::new(),
        bars: Vec::new(),
    };
    for n in doc.descendants() {
        match (n.tag_name().name(), class(&n)) {
            ("polyline", "series") => p.series.push(points(&n)),
            ("rect", "legend") => p.legends.push(rect(&n)),
            ("rect", "heat") => p.cells.push(rect(&n)),
            ("rect", "colorbar") => p.bars.push(rect(&n)),
            ("text", _) => {
                if let Some(b) = text_extent(&n) {
                    let text: String = n
                        .descendants()
                        .filter(|d| d.is_text())
                        .filter_map(|d| d.text())
                        .collect();
                    p.texts.push((text, b));
                }
            }
            _ => {}
        }
    }
    p
}

#[test]
fn series_keep_sub_pixel_precision() {
    let mut checked = 0;
    for (name, svg) in shipped_charts() {
        let p = parse(svg);
        // plotters' own series would be whole pixels: none may be left.
        let doc = Document::parse(svg).unwrap();
        let plotters_series = doc
            .descendants()
            .filter(|n| {
                n.tag_name().name() == "polyline"
                    && class(n).is_empty()
                    && n.attribute("stroke-width") == Some("2")
            })
            .count();
        assert_eq!(plotters_series, 0, "{name}: a series drawn at whole pixels");
        for s in p.series.iter().filter(|s| s.len() > 10) {
            let coords: Vec<f64> = s.iter().flat_map(|q| [q.0, q.1]).collect();
            let fractional = coords.iter().filter(|v| v.fract() != 0.0).count();
            assert!(
                fractional * 2 > coords.len(),
                "{name}: only {fractional} of {} coordinates below a pixel",
                coords.len()
            );
            checked += 1;
        }
    }
    assert!(checked > 50, "only {checked} series checked");
}

#[test]
fn no_series_vertex_lies_inside_a_legend_box() {
    let mut legends = 0;
    for (name, svg) in shipped_charts() {
        let p = parse(svg);
        for l in &p.legends {
            legends += 1;
            for s in &p.series {
                for w in s.windows(2) {
                    assert!(
                        !l.contains(w[0]) && !l.hits_segment(w[0], w[1]),
                        "{name}: the legend {l:?} covers the series at {:?}",
                        w[0]
                    );
                }
            }
        }
    }
    assert!(legends > 10, "only {legends} legends");
}

#[test]
fn no_text_covers_data_the_colour_bar_or_the_heat_cells_or_leaves_the_canvas() {
    let mut texts = 0;
    for (name, svg) in shipped_charts() {
        let p = parse(svg);
        let canvas = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: p.size.0,
            y1: p.size.1,
        };
        for (text, b) in &p.texts {
            texts += 1;
            assert!(
                canvas.encloses(b),
                "{name}: {text:?} {b:?} leaves the canvas"
            );
            for s in &p.series {
                for w in s.windows(2) {
                    assert!(
                        !b.hits_segment(w[0], w[1]),
                        "{name}: {text:?} {b:?} lies on a series at {:?}",
                        w[0]
                    );
                }
            }
            for c in p.cells.iter().chain(&p.bars) {
                // The cells overlap their neighbours by half a pixel: judge the cell.
                let c = c.grown(-0.5);
                assert!(!b.intersects(&c), "{name}: {text:?} covers {c:?}");
            }
        }
    }
    assert!(texts > 500, "only {texts} texts");
}

#[test]
fn maps_are_smooth_and_solution_maps_over_rho_l_show_the_saturation_line() {
    let charts = shipped_charts();
    let mut saturation = 0;
    for (name, svg) in charts {
        let p = parse(svg);
        if p.cells.is_empty() {
            continue;
        }
        assert!(p.cells.len() >= 41 * 41, "{name}: {} cells", p.cells.len());
        assert!(p.bars.len() >= 64, "{name}: a coarse colour bar");
        if svg.contains("class=\"saturation\"") {
            saturation += 1;
            assert!(
                svg.contains("saturation line"),
                "{name}: the line is not named"
            );
        }
    }
    assert!(saturation >= 1, "no solution map shows its saturation line");
}

#[test]
fn printed_values_are_drawn_with_their_source() {
    let height = shipped_chart("ligand/height.svg");
    assert_eq!(height.matches("class=\"reference\"").count(), 4);
    assert!(height.contains("heights printed in the thesis: 1, 0.97, 0.91, 0.87"));
    let force = shipped_chart("ligand/F_ad.svg");
    assert!(force.contains("saturated F̄_ad printed in the thesis: 0.72"));
    for (scene, printed) in [
        ("dilation", "11.6%"),
        ("debye", "13%"),
        ("binding", "12.9%"),
    ] {
        let svg = shipped_chart(&format!("{scene}/height.svg"));
        assert!(
            svg.contains(&format!("here, {printed} in the thesis")),
            "{scene}: no printed change"
        );
    }
}

#[test]
fn no_two_texts_overlap() {
    for (name, svg) in shipped_charts() {
        let p = parse(svg);
        for (i, (a, ba)) in p.texts.iter().enumerate() {
            for (b, bb) in &p.texts[i + 1..] {
                assert!(
                    !ba.intersects(bb),
                    "{name}: {a:?} {ba:?} overlaps {b:?} {bb:?}"
                );
            }
        }
    }
}

/// The numeric tick labels of each axis, as (pixel position along the axis, value):
/// plotters writes a y axis's labels end-anchored at one x (dy 0.5ex), an x axis's
/// centred at one y (dy 0.76em).
fn axis_ticks(svg: &str) -> Vec<Vec<(f64, f64)>> {
    let doc = Document::parse(svg).expect("well-formed SVG");
    let mut axes: std::collections::BTreeMap<(bool, i64), Vec<(f64, f64)>> = Default::default();
    for n in doc.descendants().filter(|n| n.tag_name().name() == "text") {
        let text: String = n
            .descendants()
            .filter(|d| d.is_text())
            .filter_map(|d| d.text())
            .collect();
        let Ok(value) = text.trim().parse::<f64>() else {
            continue;
        };
        let (x, y) = (num(&n, "x"), num(&n, "y"));
        match (n.attribute("text-anchor"), n.attribute("dy")) {
            (Some("end"), Some("0.5ex")) => {
                axes.entry((true, x as i64)).or_default().push((y, value))
            }
            (Some("middle"), Some("0.76em")) => {
                axes.entry((false, y as i64)).or_default().push((x, value))
            }
            _ => {}
        }
    }
    axes.into_values().filter(|t| t.len() >= 3).collect()
}

/// The largest distance in pixels of a tick from the straight line through all of them,
/// with the values mapped by `f` (the identity, or log10).
fn worst_tick_offset(ticks: &[(f64, f64)], f: impl Fn(f64) -> f64) -> f64 {
    let pts: Vec<(f64, f64)> = ticks.iter().map(|&(px, v)| (f(v), px)).collect();
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    pts.iter()
        .map(|p| (my + slope * (p.0 - mx) - p.1).abs())
        .fold(0.0, f64::max)
}

#[test]
fn every_tick_label_names_the_value_at_its_tick() {
    // On a linear axis the labels' values are linear in their positions, on a log axis
    // their logarithms are: within a pixel (plotters rounds positions to whole pixels).
    let mut log_axes = 0;
    for (name, svg) in shipped_charts() {
        for ticks in axis_ticks(svg) {
            let linear = worst_tick_offset(&ticks, |v| v);
            let log = if ticks.iter().all(|t| t.1 > 0.0) {
                worst_tick_offset(&ticks, f64::log10)
            } else {
                f64::INFINITY
            };
            if log < linear {
                log_axes += 1;
            }
            assert!(
                linear.min(log) <= 1.0,
                "{name}: tick labels {:?} stray {:.1} px from their places",
                ticks.iter().map(|t| t.1).collect::<Vec<_>>(),
                linear.min(log)
            );
        }
    }
    assert!(log_axes >= 4, "only {log_axes} log axes checked");
}

/// The charts of the scene `text`, run in-process.
fn charts_of(text: &str) -> Vec<(String, String)> {
    let scene = cellad::scene::parse(text, "scene").unwrap();
    let result = run_scenes(&[scene], &Silent).remove(0);
    cellad::output::charts::scene_charts(&result).unwrap()
}

#[test]
fn a_log_axis_that_starts_on_a_decade_labels_it() {
    // ln 0.001 / ln 10 rounds to −2.9999999999999996 in floating point, and plotters
    // starts its decades at the ceiling of that.
    let charts = charts_of(
        r#"{"name": "debye", "si": {"rho_l": 5e16}, "curves": ["F_ad"], "profiles": [],
            "branches": [{"name": "d", "param": "debye_length", "from": 1e-6, "to": 1e-9, "log": true}]}"#,
    );
    let svg = named(&charts, "F_ad.svg");
    let x_axis: Vec<f64> = axis_ticks(svg)
        .into_iter()
        .find(|t| t.iter().any(|v| v.1 == 0.01))
        .expect("the Debye length axis in µm")
        .into_iter()
        .map(|t| t.1)
        .collect();
    assert_eq!(x_axis, [0.001, 0.01, 0.1, 1.0]);
}

#[test]
fn a_branch_that_ends_early_says_so_on_its_charts() {
    // The README example runs off before its end value, with no event there.
    let svg = shipped_chart("readme-example/F_ad.svg");
    assert!(svg.contains("runs off: ρ̄_l = 0.3"), "no label at the end");
    assert!(svg.contains(r#"class="marker""#), "no marker at the end");
    // A branch that reaches its end value has no such label.
    let svg = shipped_chart("ligand/F_ad.svg");
    assert!(!svg.contains("runs off") && !svg.contains("stops ("));
}

#[test]
fn a_log_curve_is_drawn_in_decades_and_says_what_it_leaves_out() {
    // The ligand branch from the free sphere, F̄_ad on a log axis: F̄_ad = 0 at the free
    // sphere has no place there. p̄_m moves by 22 % only: no log axis could label that.
    let charts = charts_of(
        r#"{"name": "log", "params": {"gamma": 6.283185307179586e-4}, "curves": ["F_ad", "p_m"],
            "log_curves": ["F_ad", "p_m"],
            "branches": [{"name": "b", "param": "rho_l", "from": 0, "to": 2}]}"#,
    );
    // The y axis's labels, which the x axis (ρ̄_l from 0 to 2, in steps of 0.2) does
    // not share: log when their logarithms, not they, are linear in their places.
    let y_axis = |svg: &str| {
        axis_ticks(svg)
            .into_iter()
            .find(|t| !t.iter().any(|v| v.1 == 1.4))
            .unwrap()
    };
    let f_ad = named(&charts, "F_ad.svg");
    let ticks = y_axis(f_ad);
    let labels: Vec<f64> = ticks.iter().map(|t| t.1).collect();
    // Two decades: the multiples that fit are labelled, not the decades alone.
    assert_eq!(labels, [0.01, 0.02, 0.03, 0.05, 0.1, 0.2, 0.3, 0.5]);
    assert!(worst_tick_offset(&ticks, f64::log10) <= 1.0);
    assert!(worst_tick_offset(&ticks, |v| v) > 20.0);
    assert!(f_ad.contains("1 point with a value ≤ 0 left out of the log axis"));
    // No series vertex at F̄_ad = 0, which would map to −∞.
    assert!(!f_ad.contains("inf") && !f_ad.contains("NaN"));
    let p_m = named(&charts, "p_m.svg");
    assert!(
        p_m.contains("y linear: its values span 22 %, too little for a log axis"),
        "p_m: no note that its axis stayed linear"
    );
    assert!(worst_tick_offset(&y_axis(p_m), |v| v) <= 1.0);
}

#[test]
fn a_log_y_axis_is_labelled_down_to_its_data() {
    // F̄_ad from 1.4e-9 to 1.4e-7: plotters puts ticks only from the first decade inside
    // the axis, and an axis from 1.05e-9 had none below 1e-8.
    let svg = shipped_chart("extreme-kappa-28/F_ad.svg");
    let labels: Vec<f64> = axis_ticks(svg)
        .into_iter()
        .find(|t| t.iter().any(|v| v.1 == 1e-8))
        .expect("the F_ad axis")
        .into_iter()
        .map(|t| t.1)
        .collect();
    assert!(
        labels.contains(&1e-9) && labels.contains(&2e-9),
        "{labels:?}"
    );
}

#[test]
fn a_curve_that_barely_moves_is_not_refined_on_its_noise() {
    // At K̄ = 28, p̄_f moves by 1.4e-9 over the branch, about ten times its solves' noise:
    // drawing it to 2e-3 of that range would chase the noise (it added 77 points).
    let scene = |curves: &str| {
        let text = std::fs::read_to_string("sweeps/extreme/kappa-28.json").unwrap();
        let mut s: serde_json::Value = serde_json::from_str(&text).unwrap();
        s["curves"] = serde_json::from_str(curves).unwrap();
        s["log_curves"] = serde_json::json!([]);
        cellad::scene::parse(&s.to_string(), "kappa-28").unwrap()
    };
    let results = run_scenes(&[scene(r#"["p_f"]"#), scene("[]")], &Silent);
    let points = |k: usize| results[k].branches[0].points.len();
    let p_f = results[0].branches[0]
        .points
        .iter()
        .map(|p| p.observables.p_f);
    let (lo, hi) = p_f.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    assert!(hi - lo < 1e-8, "p_f moves by {:e}", hi - lo);
    assert_eq!(points(0), points(1), "p_f drawn: points added");
}

/// The distance from `v` to the polyline through `line`.
fn distance_to_polyline(v: (f64, f64), line: &[(f64, f64)]) -> f64 {
    line.windows(2)
        .map(|w| {
            let (u, t) = (w[0], w[1]);
            let (dx, dy) = (t.0 - u.0, t.1 - u.1);
            let l2 = dx * dx + dy * dy;
            let s = if l2 > 0.0 {
                (((v.0 - u.0) * dx + (v.1 - u.1) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            ((v.0 - u.0 - s * dx).powi(2) + (v.1 - u.1 - s * dy).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn drawn_branches_follow_their_curves_within_a_pixel() {
    // The polyline a chart draws through a branch's points and events, against a branch
    // of the same scene computed with short steps: every point of that one lies
    // within 2e-3 of the range (about a pixel) of the drawn polyline, on every curve. The
    // ligand density branch at the printed γ̄ left the free sphere in one straight segment
    // to ρ̄_l = 0.107, and the receptor dilation branch jumped from F̄_ad = 30 to 1000.
    // On a log axis (F̄_ad of the ligand branch, here) in the logarithms of the values.
    use cellad::cell::Curve;
    for (file, ds, log_curves) in [
        ("sweeps/ligand-printed.json", 0.002, serde_json::json!([])),
        ("sweeps/extreme/zeta.json", 1e-4, serde_json::json!([])),
        ("sweeps/ligand.json", 0.002, serde_json::json!(["F_ad"])),
    ] {
        let text = std::fs::read_to_string(file).unwrap();
        let mut drawn: serde_json::Value = serde_json::from_str(&text).unwrap();
        drawn["log_curves"] = log_curves;
        let mut dense = drawn.clone();
        dense["name"] = "dense".into();
        dense["solver"] = serde_json::json!({"ds": ds, "ds_max": ds});
        let dir = tempfile::tempdir().unwrap();
        let scenes = [("drawn", drawn), ("dense", dense)].map(|(name, scene)| {
            let path = dir.path().join(format!("{name}.json"));
            std::fs::write(&path, scene.to_string()).unwrap();
            cellad::scene::load(&path).unwrap()
        });
        let results = run_scenes(&scenes, &Silent);
        let (drawn, reference) = (&results[0].branches[0], &results[1].branches[0]);
        assert!(
            reference.points.len() > 3 * drawn.points.len(),
            "{file}: not dense"
        );
        let swept = drawn.param;
        for &curve in &scenes[0].curves {
            let log = scenes[0].log_curves.contains(&curve);
            // (x, y) as drawn; none where a log axis has no place for the value.
            let at = |p: &cellad::results::SolutionRecord| {
                let (x, y) = (p.swept_value(swept), p.value(curve));
                match log {
                    true => (y > 0.0).then(|| (x, y.ln())),
                    false => Some((x, y)),
                }
            };
            let mut line: Vec<(f64, f64)> = drawn
                .points
                .iter()
                .chain(drawn.events.iter().map(|e| &e.solution))
                .filter_map(at)
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let all = line.iter().chain(&line);
            let (x0, x1) = all
                .clone()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |m, p| {
                    (m.0.min(p.0), m.1.max(p.0))
                });
            let (y0, y1) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |m, p| {
                (m.0.min(p.1), m.1.max(p.1))
            });
            let scaled = |p: (f64, f64)| ((p.0 - x0) / (x1 - x0), (p.1 - y0) / (y1 - y0));
            let line: Vec<(f64, f64)> = line.into_iter().map(scaled).collect();
            // (A log axis's line starts at the first value > 0: nothing is drawn before.)
            let worst = reference
                .points
                .iter()
                .filter_map(at)
                .filter(|p| (x0..=x1).contains(&p.0))
                .map(|p| distance_to_polyline(scaled(p), &line))
                .fold(0.0, f64::max);
            assert!(
                worst <= 2e-3,
                "{file}: {} is drawn {worst:.1e} of its range off the curve",
                Curve::name(curve)
            );
        }
    }
}
