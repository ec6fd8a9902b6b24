//! Parameter maps: rows that maps share are computed once, rows start from their column,
//! and the values agree with cells computed on their own.

use cellad::plan::{jobs, Role};
use cellad::run::{run_scenes, Silent};
use std::path::Path;

#[test]
fn maps_with_the_same_axes_share_one_column_and_their_rows() {
    let scene = cellad::scene::load(Path::new("sweeps/kink-map.json")).unwrap();
    assert_eq!(scene.maps.len(), 2);
    let jobs = jobs(std::slice::from_ref(&scene));
    let columns = jobs
        .iter()
        .filter(|j| matches!(j.role, Role::Column { .. }))
        .count();
    let rows = jobs
        .iter()
        .filter(|j| matches!(j.role, Role::Row { .. }))
        .count();
    assert_eq!((columns, rows), (1, scene.maps[0].y.values.len()));
    for j in &jobs {
        if let Role::Row { maps, .. } | Role::Column { maps } = &j.role {
            assert_eq!(maps, &[0, 1]);
        }
    }
}

#[test]
fn warm_started_rows_give_the_values_of_cells_computed_alone() {
    let text = r#"{"name": "m", "params": {"gamma": 6.283185307179586e-4},
        "branches": [],
        "maps": [{"name": "f", "of": "solution", "quantity": "F_ad",
                  "x": {"param": "rho_l", "from": 0.2, "to": 1.6, "n": 3},
                  "y": {"param": "kappa", "from": 0.025, "to": 2.5, "n": 3, "log": true}}]}"#;
    let scene = cellad::scene::parse(text, "inline").unwrap();
    let r = run_scenes(std::slice::from_ref(&scene), &Silent).remove(0);
    let map = &r.maps[0];
    assert!(map.column.as_ref().is_some_and(|c| c.marks.len() == 3));
    // Each cell again, as a branch of its own from the free sphere to its ρ̄_l.
    for (row, &kappa) in map.map.y.values.iter().enumerate() {
        for (col, &rho_l) in map.map.x.values.iter().enumerate() {
            let cell = format!(
                r#"{{"name": "c", "params": {{"gamma": 6.283185307179586e-4, "kappa": {kappa}}},
                "branches": [{{"param": "rho_l", "from": 0.0, "to": {rho_l}, "events": {{"kink": false}}}}]}}"#
            );
            let alone = run_scenes(&[cellad::scene::parse(&cell, "cell").unwrap()], &Silent);
            let end = alone[0].branches[0].points.last().unwrap().observables.f_ad;
            let value = map.values[row][col].expect("every cell computed");
            assert!(
                (value - end).abs() < 1e-9,
                "({rho_l}, {kappa}): map {value} vs alone {end}"
            );
        }
    }
}

#[test]
fn a_map_reaching_outside_the_models_domain_stops_those_rows_and_says_so() {
    // At r0 = 2.9 the sphere is uninflated beyond zeta = 0.5244 (r0² (1 − zeta) = 4).
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("m.json");
    std::fs::write(
        &scene,
        r#"{"name": "m", "params": {"gamma": 6.283185307179586e-4}, "branches": [],
            "maps": [{"name": "f", "of": "solution", "quantity": "F_ad",
              "x": {"param": "zeta", "from": 0.0, "to": 0.55, "n": 6},
              "y": {"param": "r0", "from": 2.9, "to": 3.2, "n": 2}}]}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = crate::common::sweep(&scene, &out).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("1 of 2 rows stopped")
            && stderr.contains("r0 = 2.9: stopped at zeta = 0.524"),
        "{stderr}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let map = &v["maps"][0];
    assert_eq!(map["rows_cut_short"][0]["y"], 2.9);
    assert!(map["rows_cut_short"][0]["stop"]
        .as_str()
        .unwrap()
        .contains("model's domain"));
    // No value beyond the edge; every value there is a positive force.
    assert!(map["values"][0][5].is_null());
    for row in map["values"].as_array().unwrap() {
        for v in row.as_array().unwrap().iter().filter_map(|v| v.as_f64()) {
            assert!(v > 0.0, "{v}");
        }
    }
}
