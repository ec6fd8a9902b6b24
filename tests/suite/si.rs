//! Physical units in and out (MODEL.md §10): `solve --si`, `groups`, SI scenes and their
//! data files and charts.

use crate::common;

use serde_json::Value;

/// Exit code, stdout and stderr of a finished command.
fn outcome(o: std::process::Output) -> (Option<i32>, String, String) {
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    outcome(common::bin().args(args).output().unwrap())
}

fn json(args: &[&str]) -> Value {
    let (code, out, err) = run(args);
    assert_eq!(code, Some(0), "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

/// `sweep --quiet SCENE --out OUT`.
fn sweep(scene: &std::path::Path, out: &std::path::Path) -> (Option<i32>, String, String) {
    outcome(common::sweep(scene, out).output().unwrap())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn a_solve_at_the_physical_state_agrees_with_the_same_solve_given_as_groups() {
    let si = json(&["solve", "--si", "rho_l=1e17", "--json"]);
    let g = &si["groups"];
    assert!(rel(g["r0"].as_f64().unwrap(), 3.0) < 1e-15);
    assert!(rel(g["zeta"].as_f64().unwrap(), 0.5) < 1e-15);
    assert!(rel(g["kappa"].as_f64().unwrap(), 0.025) < 1e-15);
    assert!(rel(g["h0"].as_f64().unwrap(), 0.36) < 1e-15);
    assert!(rel(g["gamma"].as_f64().unwrap(), 9.984e-5) < 1e-14);
    assert!(rel(g["gamma3"].as_f64().unwrap(), 9.984e-6) < 1e-14);
    let groups = json(&[
        "solve",
        "--set",
        "r0=3",
        "--set",
        "zeta=0.5",
        "--set",
        "kappa=0.025",
        "--set",
        "h0=0.36",
        "--set",
        "gamma=9.984e-5",
        "--set",
        "gamma3=9.984e-6",
        "--set",
        "rho_l=1",
        "--json",
    ]);
    // Every key the group solve has, the SI solve has, with the same value to rounding
    // (the SI groups differ from the printed ones in the last bits).
    for (key, v) in groups.as_object().unwrap() {
        let w = &si[key];
        assert!(!w.is_null(), "{key} missing");
        if let (Some(a), Some(b)) = (v.as_f64(), w.as_f64()) {
            let checks = [
                "residual",
                "force_balance_error",
                "volume_error",
                "receptor_error",
                "tension_spread",
                "estimated_error",
                "wall_ms",
            ];
            if !checks.contains(&key.as_str()) {
                assert!(rel(a, b) < 1e-9, "{key}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn si_values_are_the_dimensionless_ones_times_their_scales() {
    let v = json(&["solve", "--si", "rho_l=5e16", "--si", "K_m=0.2", "--json"]);
    let (scales, si) = (&v["scales"], &v["si"]);
    let f = |o: &Value, k: &str| o[k].as_f64().unwrap();
    // Scales from the SI inputs: d = 2 r0, p_f0 = K_m/R P0, force = p_f0 d².
    let (r0, big_r, k_m) = (12.5e-9, 12.5e-9 / 1.5, 0.2);
    let d = 2.0 * r0;
    let p0 = 8.0 / 3.0 * (9.0 / 8.5 - 1.0);
    assert!(rel(f(scales, "length"), d) < 1e-15);
    assert!(rel(f(scales, "pressure"), k_m / big_r * p0) < 1e-14);
    assert!(rel(f(scales, "force"), k_m / big_r * p0 * d * d) < 1e-14);
    // F_ad [N] = F̄_ad p_f0 d², and through the identity F̄_ad P0 = F_ad_km: (K_m/R) d².
    let force = f(si, "F_ad");
    assert!(rel(force, f(&v, "F_ad") * f(scales, "force")) < 1e-14);
    assert!(rel(force, f(&v, "F_ad_km") * k_m / big_r * d * d) < 1e-12);
    assert!(rel(f(si, "p_f"), f(&v, "p_f") * f(scales, "pressure")) < 1e-14);
    assert!(rel(f(si, "p_c"), f(&v, "p_c") * f(scales, "pressure")) < 1e-14);
    assert!(rel(f(si, "p_m"), f(&v, "p_m") * k_m) < 1e-14);
    assert!(rel(f(si, "height"), f(&v, "height") * d) < 1e-14);
    assert!(rel(f(si, "u_c"), f(&v, "u_c") * d) < 1e-14);
    assert!(rel(f(si, "rho_B"), f(&v, "rho_B") * 1e17) < 1e-14);
    assert!(rel(f(si, "rho_T"), f(&v, "rho_T") * 1e17) < 1e-14);
    // The table prints the SI values with prefixes beside the dimensionless ones.
    let (code, table, _) = run(&["solve", "--si", "rho_l=5e16"]);
    assert_eq!(code, Some(0));
    for unit in [" nN", " MPa", " mN/m", " nm", " µm⁻²"] {
        assert!(table.contains(unit), "no {unit} in\n{table}");
    }
}

#[test]
fn groups_prints_the_groups_and_scales_without_solving() {
    let v = json(&["groups", "--si", "debye_length=2e-6", "--json"]);
    assert!(rel(v["groups"]["kappa"].as_f64().unwrap(), 25e-9 / 2e-6) < 1e-15);
    assert!(v["scales"]["force"].as_f64().unwrap() > 0.0);
    assert!(v.get("si").is_none(), "no solution, no SI observables");
    let (code, table, _) = run(&["groups"]);
    assert_eq!(code, Some(0));
    assert!(table.contains("1.17647 nN"), "{table}");
}

#[test]
fn bad_si_input_names_the_input_its_value_and_range_and_exits_2() {
    for (args, words) in [
        (
            vec!["solve", "--si", "K_m=-1"],
            vec!["K_m", "-1", "finite and > 0"],
        ),
        (
            vec!["solve", "--si", "C=nan"],
            vec!["C", "'nan' is not a finite number"],
        ),
        (vec!["solve", "--si", "rho_l=-1"], vec!["rho_l", ">= 0"]),
        (
            vec!["solve", "--si", "Km=1"],
            vec!["unknown SI input", "K_m"],
        ),
        (vec!["groups", "--si", "D=0"], vec!["D = 0", "> 0"]),
        // A radius so large that the inflation's numbers overflow: said, not panicked on.
        (
            vec!["groups", "--si", "R=1e300"],
            vec!["not inflated", "R = 1e300 m"],
        ),
        // P0 <= 0 in terms of the SI inputs that cause it.
        (
            vec!["solve", "--si", "R=1e-8"],
            vec![
                "not inflated",
                "r0 = 1.25e-8 m",
                "R = 1e-8 m",
                "receptor_area",
            ],
        ),
        // --si and --set cannot be mixed.
        (
            vec!["solve", "--si", "rho_l=1e17", "--set", "rho_l=1"],
            vec!["cannot be used with"],
        ),
    ] {
        let (code, out, err) = run(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}");
        for w in words {
            assert!(err.contains(w), "{args:?}: no {w:?} in {err}");
        }
    }
}

#[test]
fn an_si_scene_writes_si_values_columns_and_charts() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = sweep(
        std::path::Path::new("sweeps/physical-ligand.json"),
        dir.path(),
    );
    assert_eq!(code, Some(0), "{err}");
    // The kink in ligands per µm² and its force in nN.
    assert!(out.contains("µm⁻²") && out.contains("nN"), "{out}");
    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    let b = &summary["branches"][0];
    assert_eq!(b["param"], "rho_l");
    for p in b["points"].as_array().unwrap() {
        let si = &p["si"];
        let rho_l = si["inputs"]["rho_l"].as_f64().unwrap();
        assert!(rel(rho_l, p["params"]["rho_l"].as_f64().unwrap() * 1e17) < 1e-14 || rho_l == 0.0);
        let force = si["F_ad"].as_f64().unwrap();
        let scale = 0.1 / (12.5e-9 / 1.5) * (8.0 / 3.0 * (9.0 / 8.5 - 1.0)) * 25e-9 * 25e-9;
        assert!((force - p["F_ad"].as_f64().unwrap() * scale).abs() <= 1e-14 * scale);
    }
    let kink = &b["events"][0];
    assert_eq!(kink["kind"], "kink");
    assert!(kink["si"]["F_ad"].as_f64().unwrap() > 0.0);
    for m in b["marks"].as_array().unwrap() {
        assert!(m["si"]["inputs"]["rho_l"].is_number());
    }
    let csv = std::fs::read_to_string(dir.path().join("rho_l.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in [
        "rho_l [m⁻²]",
        "F_ad [N]",
        "p_f [Pa]",
        "height [m]",
        "rho_B [m⁻²]",
    ] {
        assert!(header.contains(&col), "no {col} in {header:?}");
    }
    // The profiles at the marks in SI too: lengths in m from 2 r0 = 25 nm.
    let profile = std::fs::read_to_string(dir.path().join("rho_l-mark3.csv")).unwrap();
    let mut lines = profile.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[11..], ["u [m]", "h [m]", "rho [m⁻²]", "f_b [N/m²]"]);
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        assert!((v[11] - v[1] * 25e-9).abs() <= 1e-22);
        assert!((v[12] - v[2] * 25e-9).abs() <= 1e-22);
        assert!(rel(v[13], v[6] * 1e17) < 1e-14);
    }
    let svg = std::fs::read_to_string(dir.path().join("F_ad.svg")).unwrap();
    assert!(svg.contains("adhesion force F_ad [nN]"), "F_ad chart in nN");
    assert!(svg.contains("ligand density ρ_l [µm⁻²]"));
    let svg = std::fs::read_to_string(dir.path().join("p_f.svg")).unwrap();
    assert!(svg.contains("fluid pressure p_f [MPa]"));
    let svg = std::fs::read_to_string(dir.path().join("rho_l-shape.svg")).unwrap();
    assert!(svg.contains("height h [nm]"));
}

#[test]
fn sweeping_an_si_input_is_sweeping_the_groups_it_moves() {
    // The Debye length swept in SI finds the kink where the same sweep of kappa does.
    let dir = tempfile::tempdir().unwrap();
    let scene = |name: &str, body: &str| {
        let path = dir.path().join(format!("{name}.json"));
        std::fs::write(&path, body).unwrap();
        path
    };
    let si = scene(
        "si",
        r#"{"name": "si", "si": {"C": 7.351326809400116e-52},
            "branches": [{"name": "b", "param": "debye_length", "from": 1e-6, "to": 1e-9, "log": true}]}"#,
    );
    let groups = scene(
        "groups",
        r#"{"name": "groups", "params": {"gamma": 6.273132210688101e-4, "gamma3": 6.273132210688102e-5, "h0": 0.36},
            "branches": [{"name": "b", "param": "kappa", "from": 0.025, "to": 25, "log": true}]}"#,
    );
    let kink = |path: &std::path::Path| -> (f64, Value) {
        let out = dir.path().join(path.file_stem().unwrap());
        let (code, _, err) = sweep(path, &out);
        assert_eq!(code, Some(0), "{err}");
        let s: Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let e = s["branches"][0]["events"][0].clone();
        assert_eq!(e["kind"], "kink");
        (e["value"].as_f64().unwrap(), e)
    };
    // The SI scene's groups (C = 2 pi times the printed value): the group scene's to
    // rounding.
    let (debye, e_si) = kink(&si);
    let (kappa, e_groups) = kink(&groups);
    for g in ["r0", "zeta", "kappa", "gamma", "gamma3", "h0"] {
        let (a, b) = (&e_si["params"][g], &e_groups["params"][g]);
        if g != "kappa" {
            assert!(
                rel(a.as_f64().unwrap(), b.as_f64().unwrap()) < 1e-14,
                "{g}: {a} vs {b}"
            );
        }
    }
    // Both kinks at kappa = d / debye_length, to the location tolerance.
    assert!(
        rel(25e-9 / debye, kappa) < 1e-8,
        "{} vs {kappa}",
        25e-9 / debye
    );
    assert!(
        rel(
            e_si["F_ad"].as_f64().unwrap(),
            e_groups["F_ad"].as_f64().unwrap()
        ) < 1e-8
    );
}

#[test]
fn si_scenes_are_validated_in_si_terms() {
    for (body, words) in [
        (
            r#"{"name": "x", "params": {}, "si": {}, "branches": [{"param": "rho_l", "from": 0, "to": 1e17}]}"#,
            vec!["not both"],
        ),
        (
            r#"{"name": "x", "si": {"K_m": 0}, "branches": [{"param": "rho_l", "from": 0, "to": 1e17}]}"#,
            vec!["si:", "K_m = 0", "> 0"],
        ),
        (
            r#"{"name": "x", "si": {"Km": 1}, "branches": [{"param": "rho_l", "from": 0, "to": 1e17}]}"#,
            vec!["si", "Km"],
        ),
        (
            r#"{"name": "x", "si": {}, "branches": [{"param": "kappa", "from": 0, "to": 1}]}"#,
            vec!["branches[0].param", "debye_length"],
        ),
        (
            r#"{"name": "x", "si": {}, "branches": [{"param": "R", "from": 8e-9, "to": 1.3e-8}]}"#,
            vec!["branches[0].to = 1.3e-8", "not inflated"],
        ),
        (
            r#"{"name": "x", "si": {}, "branches": [{"param": "rho_l", "from": 0, "to": -1}]}"#,
            vec!["branches[0].to = -1", "rho_l"],
        ),
        // Values quoted as they read back, and short: 1e-52, not 0.000…0001.
        (
            r#"{"name": "x", "si": {"C": -1e-52}, "branches": [{"param": "rho_l", "from": 0, "to": 1e17}]}"#,
            vec!["C = -1e-52 [N m⁵]"],
        ),
        (
            r#"{"name": "x", "si": {}, "branches": [{"param": "C", "from": 1e-52, "to": 1e-51, "marks": [3e-50]}]}"#,
            vec!["marks[0] = 3e-50", "[1e-52, 1e-51]"],
        ),
    ] {
        // Exit 2, one line naming the file and each word, nothing written.
        for w in words {
            common::assert_rejected(body, w);
        }
    }
}

#[test]
fn an_si_map_is_the_group_map_in_si_units() {
    // rho_l (SI) x debye_length (SI, log) against rho_l x kappa = 2 r0 / debye_length.
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, body: &str| {
        let path = dir.path().join(format!("{name}.json"));
        std::fs::write(&path, body).unwrap();
        path
    };
    let si = write(
        "si",
        r#"{"name": "si", "si": {"C": 7.351326809400116e-52}, "branches": [],
            "maps": [{"name": "m", "of": "solution", "quantity": "F_ad",
              "x": {"param": "rho_l", "from": 5e15, "to": 2e17, "n": 4},
              "y": {"param": "debye_length", "from": 1e-6, "to": 1e-9, "n": 3, "log": true}}]}"#,
    );
    let groups = write(
        "groups",
        r#"{"name": "groups", "params": {"gamma": 6.273132210688101e-4, "gamma3": 6.273132210688102e-5, "h0": 0.36},
            "branches": [],
            "maps": [{"name": "m", "of": "solution", "quantity": "F_ad",
              "x": {"param": "rho_l", "from": 0.05, "to": 2, "n": 4},
              "y": {"param": "kappa", "from": 0.025, "to": 25, "n": 3, "log": true}}]}"#,
    );
    let values = |path: &std::path::Path| -> Value {
        let out = dir.path().join(path.file_stem().unwrap());
        let (code, _, err) = sweep(path, &out);
        assert_eq!(code, Some(0), "{err}");
        let s: Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        s["maps"][0].clone()
    };
    let (a, b) = (values(&si), values(&groups));
    assert_eq!(a["x"]["param"], "rho_l");
    assert_eq!(a["y"]["param"], "debye_length");
    assert_eq!(a["y"]["unit"], "m");
    let force = 0.1 / (12.5e-9 / 1.5) * (8.0 / 3.0 * (9.0 / 8.5 - 1.0)) * 25e-9 * 25e-9;
    let mut compared = 0;
    for (ra, rb) in a["values"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["values"].as_array().unwrap())
    {
        for (va, vb) in ra.as_array().unwrap().iter().zip(rb.as_array().unwrap()) {
            let (va, vb) = (va.as_f64().unwrap(), vb.as_f64().unwrap());
            // To the solver's accuracy: relative where the force is large, absolute (the
            // residual's scale, the Newton tolerance 1e-10) where screening makes it tiny:
            // at K̄ = 25, F̄_ad ≈ 5e-7 is resolved only to about 5e-11.
            assert!(
                (va / force - vb).abs() <= 1e-8 * vb.abs() + 1e-10,
                "{va} N vs {vb}"
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 12);
    // Its saturation line in SI: rho_l* [m^-2] against the Debye length [m].
    let line = a["saturation"]["points"].as_array().unwrap();
    let line_b = b["saturation"]["points"].as_array().unwrap();
    let first = (line[0][0].as_f64().unwrap(), line[0][1].as_f64().unwrap());
    assert!(rel(first.0, 1e-6) < 1e-12);
    assert!(rel(first.1 / 1e17, line_b[0][1].as_f64().unwrap()) < 1e-8);
    let svg = std::fs::read_to_string(dir.path().join("si/m.svg")).unwrap();
    assert!(svg.contains("ligand density ρ_l [µm⁻²]") && svg.contains("[nN]"));
}

#[test]
fn printed_values_of_an_si_scene_are_drawn_in_its_units() {
    // A reference at the kink, in SI, lands on the kink's marker (the chart is in nN and
    // per µm²; the reference is given in N and m⁻²).
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("ref.json");
    std::fs::write(
        &scene,
        r#"{"name": "si-ref", "si": {}, "branches": [{"name": "b", "param": "rho_l", "from": 0, "to": 2e17}],
            "curves": ["F_ad"], "references": [{"curve": "F_ad", "points": [[1.00008e17, 6.49992e-11]], "source": "a test"}]}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let (code, _, err) = sweep(&scene, &out);
    assert_eq!(code, Some(0), "{err}");
    let svg = std::fs::read_to_string(out.join("F_ad.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let kink = doc
        .descendants()
        .find(|n| n.tag_name().name() == "circle" && n.attribute("class") == Some("marker"))
        .unwrap();
    let (kx, ky): (f64, f64) = (
        kink.attribute("cx").unwrap().parse().unwrap(),
        kink.attribute("cy").unwrap().parse().unwrap(),
    );
    let diamond = doc
        .descendants()
        .find(|n| n.attribute("class") == Some("reference"))
        .unwrap();
    // The diamond's top and bottom vertices share its centre's x; their mean y is it.
    let pts: Vec<(f64, f64)> = diamond
        .attribute("points")
        .unwrap()
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect();
    let (cx, cy) = (pts[0].0, 0.5 * (pts[0].1 + pts[2].1));
    assert!(
        (cx - kx).abs() < 1.0 && (cy - ky).abs() < 1.0,
        "{cx},{cy} vs {kx},{ky}"
    );
}
