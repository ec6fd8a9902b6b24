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
