//! The sweep: continuation from the free sphere, the kink, marks, determinism, bad scenes.

use cellad::cell::{solve, SolverSettings, Unknowns};
use cellad::model::{ParamName, Params};
use cellad::results::{CellEvent, Outcome};
use cellad::run::{run_scenes, Silent};
use std::path::Path;

use crate::common;
use crate::common::{bin, sweep};

/// `sweep` of `scene` into `out`, which must succeed (its stderr shown if not).
fn swept(scene: &Path, out: &Path) -> std::process::Output {
    let o = sweep(scene, out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

#[test]
fn ligand_branch_from_the_free_sphere_saturates_at_the_kink() {
    let scene = cellad::scene::load(Path::new("sweeps/ligand.json")).unwrap();
    let result = run_scenes(std::slice::from_ref(&scene), &Silent);
    let b = &result[0].branches[0];
    assert_eq!(b.outcome, Outcome::Reached);
    let first = &b.points[0];
    assert_eq!(first.params.rho_l, 0.0);
    assert_eq!(first.observables.f_ad, 0.0);
    assert!((first.observables.height - 1.0).abs() < 1e-14);
    assert_eq!(b.points.last().unwrap().params.rho_l, 2.0);

    let kinks: Vec<_> = b.kinks().collect();
    assert_eq!(kinks.len(), 1, "one kink");
    let kink = kinks[0];
    // ρ̄_l* equals ρ̄_B of the receptor-limited solution (ρ̄_l = ∞, here 10).
    let p = scene.params.with(ParamName::RhoL, 10.0);
    let guess = Unknowns::from_slice(&b.points.last().unwrap().observables_unknowns());
    let limited = solve(&p, &guess, &SolverSettings::default()).unwrap();
    // Located on the hyperplane ρ̄_B = ρ̄_l (the monitor is affine in the unknowns), the
    // kink is that solution's ρ̄_B to rounding, and the receptor-limited one's to the
    // solves' tolerance (bracketed, it was 2.3e-11 off).
    assert!((kink.value - kink.solution.observables.rho_b).abs() < 1e-15);
    assert_eq!(kink.bracket, [kink.value, kink.value]);
    assert!(
        (kink.value - limited.observables.rho_b).abs() < 5e-12,
        "kink at {} vs rho_B = {}",
        kink.value,
        limited.observables.rho_b
    );
    let f_star = kink.solution.observables.f_ad;
    let CellEvent::Kink {
        slope_below,
        slope_above,
        ..
    } = kink.kind
    else {
        panic!("not a kink: {kink}")
    };
    assert!(slope_below > 0.1 && slope_above.abs() < 1e-6);
    // F_ad rises up to the kink and is constant after it.
    let mut last = -1.0;
    for pt in &b.points {
        let f = pt.observables.f_ad;
        if pt.params.rho_l < kink.value {
            assert!(f > last, "F_ad not rising at rho_l = {}", pt.params.rho_l);
            last = f;
        } else {
            assert!(
                (f - f_star).abs() < 1e-9,
                "F_ad = {f} after the kink, F* = {f_star}"
            );
        }
        assert!(pt.valid && pt.observables.force_balance_error < 1e-9);
    }
    // Marks are hit exactly.
    let values: Vec<f64> = b.marks.iter().map(|m| m.solution.params.rho_l).collect();
    assert_eq!(values, vec![0.0, 0.1, 0.5, 1.0]);
    assert!(b.marks.iter().all(|m| !m.profile.is_empty()));
}

/// A kink's uncertainty is honest: the kink of much tighter solves lies within it, on
/// the ligand branch (where it is tiny) and on the Debye branch, where ρ̄_B − ρ̄_l barely
/// changes with K̄ (5e-6 per unit) and the place is determined far less well than the
/// bracket's width says.
#[test]
fn a_kinks_uncertainty_contains_the_kink_of_tighter_solves() {
    use cellad::cell::Method;
    use cellad::numerics::newton::NewtonSettings;
    let tight = SolverSettings {
        method: Method::Adaptive { tol: 1e-13 },
        newton: NewtonSettings::builder().tol(1e-12).build().unwrap(),
    };
    for (path, param, bound) in [
        ("sweeps/ligand.json", ParamName::RhoL, 1e-9),
        ("sweeps/debye.json", ParamName::Kappa, 1e-4),
    ] {
        let scene = cellad::scene::load(Path::new(path)).unwrap();
        let result = run_scenes(std::slice::from_ref(&scene), &Silent);
        let kink = result[0].branches[0].kinks().next().expect("a kink");
        let CellEvent::Kink {
            uncertainty: Some(u),
            ..
        } = kink.kind
        else {
            panic!("no uncertainty at {kink}")
        };
        assert!(u > 0.0 && u < bound, "{path}: ± {u}");
        let guess = Unknowns::from_slice(&kink.solution.observables_unknowns());
        let test = |value: f64| {
            let p = kink.solution.params.with(param, value);
            let s = solve(&p, &guess, &tight).unwrap();
            s.observables.rho_b - s.params.rho_l
        };
        let (below, above) = (test(kink.value - 3.0 * u), test(kink.value + 3.0 * u));
        assert!(
            below * above < 0.0,
            "{path}: the tight kink is not within {} ± 3·{u} (test {below:e}, {above:e})",
            kink.value
        );
        if param == ParamName::Kappa {
            let width = kink.bracket[1] - kink.bracket[0];
            assert!(u > 100.0 * width, "± {u} against the bracket's {width}");
        }
    }
}

/// Unknowns from a record: the observables carry all eight.
trait RecordUnknowns {
    fn observables_unknowns(&self) -> [f64; 8];
}
impl RecordUnknowns for cellad::results::SolutionRecord {
    fn observables_unknowns(&self) -> [f64; 8] {
        let o = &self.observables;
        [
            o.lambda_b,
            o.rho_b,
            o.height,
            o.lambda_t,
            o.rho_t,
            std::f64::consts::PI - o.phi_c,
            o.p_f * self.params.p0(),
            o.phi_s,
        ]
    }
}

/// The kink is found on its hyperplane ρ̄_B = ρ̄_l wherever ρ̄_l moves linearly with the
/// branch: crossed upwards and downwards in ρ̄_l, and in γ̄ with ρ̄_l as its companion. The
/// two crossings in ρ̄_l agree within their uncertainties; in log coordinates, where ρ̄_l
/// is not affine in the coordinate, it is bracketed and agrees as well.
#[test]
fn a_kink_crossed_either_way_lies_on_its_hyperplane() {
    let text = r#"{"name": "t", "params": {"gamma": 6.283185307179586e-4},
        "branches": [{"name": "up", "param": "rho_l", "from": 0.0, "to": 2.0},
                     {"name": "down", "param": "rho_l", "from": 2.0, "to": 0.05},
                     {"name": "log", "param": "rho_l", "from": 0.05, "to": 2.0, "log": true},
                     {"name": "companion", "param": "gamma", "from": 6.283185307179586e-4,
                      "to": 2e-3, "companion": {"param": "rho_l", "ratio": 500.0}}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let result = run_scenes(&[scene], &Silent);
    let kink = |name: &str| {
        let b = result[0].branches.iter().find(|b| b.name == name).unwrap();
        assert_eq!(b.outcome, Outcome::Reached, "{name}");
        let kink = b.kinks().next().expect("a kink").clone();
        let CellEvent::Kink {
            uncertainty: Some(u),
            ..
        } = kink.kind
        else {
            panic!("{name}: no uncertainty at {kink}")
        };
        let o = &kink.solution.observables;
        (kink.clone(), o.rho_b - kink.solution.params.rho_l, u)
    };
    for name in ["up", "down", "companion"] {
        let (k, g, _) = kink(name);
        assert!(g.abs() < 1e-15, "{name}: rho_B - rho_l = {g:e}");
        assert_eq!(k.bracket[0], k.bracket[1], "{name}");
    }
    let ((up, _, u_up), (down, _, u_down)) = (kink("up"), kink("down"));
    assert!(
        (up.value - down.value).abs() <= u_up + u_down,
        "up {} down {} (± {u_up:e}, ± {u_down:e})",
        up.value,
        down.value
    );
    let (log, _, u_log) = kink("log");
    assert!(log.bracket[1] > log.bracket[0], "bracket {:?}", log.bracket);
    assert!((log.value - up.value).abs() <= u_up + u_log);
}

#[test]
fn branches_in_other_parameters_start_from_the_free_sphere_and_cross_the_kink() {
    let text = r#"{"name": "t", "params": {"gamma": 6.283185307179586e-4},
        "branches": [{"param": "zeta", "from": 0.0, "to": 0.5, "marks": [0.25]},
                     {"param": "kappa", "from": 0.025, "to": 25, "log": true}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let result = run_scenes(&[scene], &Silent);
    for b in &result[0].branches {
        assert_eq!(b.outcome, Outcome::Reached, "{}", b.name);
        let kink = b.kinks().next().expect("kink crossed");
        // At the kink ρ̄_B = ρ̄_l = 1.
        assert!((kink.solution.observables.rho_b - 1.0).abs() < 1e-8);
    }
    // The base of the zeta branch is the ρ̄_l-continued solution at zeta = 0.
    let zeta = &result[0].branches[0];
    let direct = solve(
        &Params::default()
            .with(ParamName::Gamma, 6.283185307179586e-4)
            .with(ParamName::Zeta, 0.25),
        &Unknowns::from_slice(&zeta.marks[0].solution.observables_unknowns()),
        &SolverSettings::default(),
    )
    .unwrap();
    assert!((direct.observables.f_ad - zeta.marks[0].solution.observables.f_ad).abs() < 1e-10);
}

#[test]
fn a_branch_in_fine_steps_still_starts() {
    // The walk from the free sphere to the branch's start takes the default steps: with
    // the branch's own (steps of 1e-4, 60 points at most) it would need over 60 points.
    let text = r#"{"name": "t", "params": {"gamma": 6.283185307179586e-4},
        "branches": [{"param": "zeta", "from": 0.3, "to": 0.302,
                      "solver": {"ds": 1e-4, "ds_max": 1e-4, "max_points": 60}}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let b = &run_scenes(&[scene], &Silent)[0].branches[0];
    assert_eq!(b.outcome, Outcome::Reached);
    assert!(b.points.len() > 10, "{} points", b.points.len());
}

#[test]
fn data_files_are_identical_for_one_and_two_threads() {
    let scene = r#"{"name": "det", "params": {"gamma": 6.283185307179586e-4},
        "branches": [{"param": "rho_l", "from": 0, "to": 1.5, "marks": [0.5]},
                     {"param": "h0", "from": 0.35, "to": 0.3}],
        "maps": [{"name": "m", "of": "kink", "quantity": "rho_l",
                  "x": {"param": "zeta", "from": 0.4, "to": 0.5, "n": 2},
                  "y": {"param": "kappa", "from": 0.025, "to": 0.25, "n": 2, "log": true}}]}"#;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("det.json");
    std::fs::write(&path, scene).unwrap();
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("out{threads}"));
        let status = sweep(&path, &out)
            .env("RAYON_NUM_THREADS", threads)
            .status()
            .unwrap();
        assert!(status.success());
        outputs.push(out);
    }
    let mut names: Vec<_> = std::fs::read_dir(&outputs[0])
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert!(names.len() >= 5, "{names:?}");
    for name in names.iter().filter(|n| *n != "timing.json") {
        let a = std::fs::read(outputs[0].join(name)).unwrap();
        let b = std::fs::read(outputs[1].join(name)).unwrap();
        assert!(a == b, "{name:?} differs between thread counts");
    }
}

#[test]
fn bad_scenes_are_rejected_without_output() {
    let cases = [
        ("{", "EOF"),
        // The other method's setting would do nothing.
        (
            r#"{"name": "x", "solver": {"steps": 800}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "solver.steps = 800: a setting of method rk4",
        ),
        (
            r#"{"name": "x", "solver": {"method": "rk4"}, "branches": [{"param": "rho_l", "from": 0, "to": 1, "solver": {"tol": 1e-9}}]}"#,
            "branches[0].solver.tol = 1e-9: a setting of method adaptive",
        ),
        (
            r#"{"name": "x", "solver": {"ds_max": 1e-9}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "<= ds_max = 1e-9",
        ),
        (r#"{"name": "x", "branches": [], "colour": 1}"#, "colour"),
        (
            r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": 1, "step": 2}]}"#,
            "branches[0]",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "rho", "from": 0, "to": 1}]}"#,
            "branches[0].param",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "rho_l", "from": "0", "to": 1}]}"#,
            "branches[0].from",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "rho_l", "from": 1, "to": 1}]}"#,
            "branches[0].to",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "zeta", "from": 0, "to": 0.6}]}"#,
            "branches[0].to",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "kappa", "from": 0, "to": 1, "log": true}]}"#,
            "branches[0].log",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": 1, "marks": [3]}]}"#,
            "branches[0].marks[0]",
        ),
        (
            r#"{"name": "x", "params": {"h0": -1}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "params.h0",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "rho_l", "from": 0, "to": 1, "solver": {"tol": 0}}]}"#,
            "tol",
        ),
        (
            r#"{"name": "../x", "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "name",
        ),
        (r#"{"name": "x", "branches": []}"#, "branches"),
        (
            r#"{"name": "x", "solver": {"ds_min": 0.5, "ds_max": 0.1, "ds": 0.2}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "solver.ds_min = 0.5: allowed range is <= ds_max = 0.1",
        ),
        (
            r#"{"name": "x", "branches": [{"name": "b", "param": "rho_l", "from": 0, "to": 1, "marks": [0.5]}, {"name": "b-mark0", "param": "rho_l", "from": 0, "to": 1}]}"#,
            "branch b-mark0 and mark 0 of branch b would both be written to b-mark0.csv",
        ),
        (
            r#"{"name": "x", "branches": [{"name": "m", "param": "kappa", "from": 0.1, "to": 1}],
                "maps": [{"name": "m", "of": "solution", "quantity": "F_ad", "x": {"param": "rho_l", "from": 0.1, "to": 1, "n": 2}, "y": {"param": "zeta", "from": 0, "to": 0.5, "n": 2}}]}"#,
            "map m and branch m would both be written to m.csv",
        ),
        (
            r#"{"name": "x", "branches": [{"name": "nnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnnn", "param": "rho_l", "from": 0, "to": 1}]}"#,
            "of 304 bytes, through a temporary file of up to 332 (a file name may have at most 255): shorten the name",
        ),
        (
            r#"{"name": "x", "branches": [{"param": "zeta", "from": 0.5, "to": 0.51, "solver": {"ds": 0.05}}]}"#,
            "branches[0].solver.ds = 0.05: longer than branches[0]",
        ),
        (
            r#"{"name": "x", "solver": {"tol": 1e-2}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "solver.tol = 0.01: allowed range is [1e-15, 1e-5]",
        ),
        (
            r#"{"name": "x", "solver": {"method": "rk4", "steps": 1000000}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "solver.steps = 1000000: allowed range is [100, 5000]",
        ),
        (
            r#"{"name": "x", "solver": {"theta": 1.5}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "solver.theta = 1.5: allowed range is (0, 1)",
        ),
        (
            r#"{"name": "x", "solver": {"target_iterations": 0}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "solver.target_iterations = 0",
        ),
        (
            r#"{"name": "x", "solver": {"growth": 0.5}, "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "solver.growth = 0.5",
        ),
        // A log axis for a curve the scene does not draw would do nothing.
        (
            r#"{"name": "x", "curves": ["p_f"], "log_curves": ["F_ad"], "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
            "log_curves[0] = F_ad: not one of the scene's curves",
        ),
    ];
    for (text, expect) in cases {
        common::assert_rejected(text, expect);
    }
    let o = bin()
        .args(["sweep", "--quiet", "no/such/file.json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn shipped_ligand_scene_is_the_main_job() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    assert!(readme.contains("cargo run --release -- sweep sweeps/ligand.json"));
    assert!(cellad::scene::load(Path::new("sweeps/ligand.json")).is_ok());
}

#[test]
fn summaries_record_the_program_and_each_branchs_settings_in_force() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.json");
    std::fs::write(
        &scene,
        r#"{"name": "s", "solver": {"ds_max": 0.05, "theta": 0.4},
            "branches": [{"param": "rho_l", "from": 0, "to": 0.2, "solver": {"method": "rk4", "steps": 200}}]}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    swept(&scene, &out);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        v["program"],
        concat!("cellad-cont ", env!("CARGO_PKG_VERSION"))
    );
    let s = &v["branches"][0]["settings"];
    assert_eq!(s["method"], "rk4");
    assert_eq!(s["steps"], 200);
    assert_eq!(s["ds_max"], 0.05);
    assert_eq!(s["theta"], 0.4);
    assert_eq!(s["newton_tol"], 1e-10);
    assert_eq!(s["target_iterations"], 4);
}

#[test]
fn a_branch_starts_from_a_point_of_an_earlier_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let earlier = dir.path().join("h0");
    swept(Path::new("sweeps/extreme/h0.json"), &earlier);
    let summary = earlier.join("summary.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let points = v["branches"][0]["points"].as_array().unwrap();
    let (last, saved) = (points.len() - 1, points.last().unwrap());
    let scene = |h0: f64| {
        format!(
            r#"{{"name": "s", "params": {{"gamma": 6.283185307179586e-4, "h0": {h0}}},
                "branches": [{{"param": "rho_l", "from": 1.0, "to": 1.1,
                  "start": {{"from": {:?}, "branch": "h0", "point": {last}}}}}]}}"#,
            summary.to_str().unwrap()
        )
    };
    let r = run_scenes(&[cellad::scene::parse(&scene(0.05), "s").unwrap()], &Silent).remove(0);
    let b = &r.branches[0];
    assert_eq!(b.outcome, Outcome::Reached);
    // Its first point is the saved solution, solved again.
    let first = &b.points[0];
    assert_eq!(first.params.h0, 0.05);
    let f = saved["F_ad"].as_f64().unwrap();
    assert!(
        (first.observables.f_ad - f).abs() <= 1e-9 * f.abs(),
        "{} vs {f}",
        first.observables.f_ad
    );
    // A saved point at other groups than the branch's start is an error naming both.
    let err = cellad::scene::parse(&scene(0.06), "s")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("has h0 = 0.05, but the branch starts at h0 = 0.06"),
        "{err}"
    );
}

#[test]
fn a_branch_may_change_the_scenes_method_and_leave_its_setting_behind() {
    // The scene's RK4 steps stay the scene's; the branch's adaptive method has its own tol.
    let text = r#"{"name": "x", "solver": {"method": "rk4", "steps": 800},
        "branches": [{"param": "rho_l", "from": 0, "to": 1, "solver": {"method": "adaptive"}}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    assert!(scene.branches[0].solver.method.replays());
}

#[test]
fn data_files_hold_numbers_exactly_and_briefly() {
    // Each number reads back to the value recorded in summary.json, and none runs to
    // decimals of zeros (1e-5, not 0.00001; 4.4e-16, not 0.00000000000000044).
    let dir = tempfile::tempdir().unwrap();
    swept(Path::new("sweeps/ligand.json"), dir.path());
    let csv = std::fs::read_to_string(dir.path().join("rho_l.csv")).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let points = summary["branches"][0]["points"].as_array().unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut compared = 0;
    for (line, point) in lines.zip(points) {
        for (name, cell) in header.iter().zip(line.split(',')) {
            if *name == "valid" {
                continue;
            }
            assert!(
                cell.len() <= 24 && !cell.contains("0000000"),
                "{name} = {cell}"
            );
            let v: f64 = cell.parse().unwrap();
            if let Some(recorded) = point[*name].as_f64().or(point["params"][*name].as_f64()) {
                assert_eq!(v, recorded, "{name}");
                compared += 1;
            }
        }
    }
    assert!(compared >= 20 * points.len(), "{compared} values compared");
}

#[test]
fn a_kink_is_printed_to_the_digits_its_uncertainty_leaves_known() {
    // γ̄* ≈ 9.5e-6 ± 1e-10: the last digit printed sits at the uncertainty's order.
    let dir = tempfile::tempdir().unwrap();
    let o = swept(Path::new("sweeps/binding.json"), dir.path());
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.contains("kink at gamma = "))
        .unwrap();
    let rest = line.split("kink at gamma = ").nth(1).unwrap();
    let (value, _) = rest.split_once(" ± ").unwrap();
    // The uncertainty itself, not as printed (9.6e-11 prints as 1e-10).
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let kink = summary["branches"][0]["events"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["kind"] == "kink")
        .unwrap();
    let uncertainty = kink["uncertainty"].as_f64().unwrap();
    let v: f64 = value.parse().unwrap();
    let mantissa = value.split('e').next().unwrap().replace(['.', '-'], "");
    let digits = mantissa.trim_start_matches('0').len() as f64;
    let expected = v.abs().log10().floor() - uncertainty.log10().floor() + 1.0;
    // (One fewer where the last digit is a trimmed zero.)
    assert!(digits == expected || digits == expected - 1.0, "{line}");
}
