//! `cellad-cont accuracy`: schema of accuracy.json, observed orders, the chart.

use std::process::Command;

#[test]
fn accuracy_report_has_the_schema_and_the_orders() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
        .args(["accuracy", "--out", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("observed order"));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("accuracy.json")).unwrap()).unwrap();
    assert!(v["reference"]["F_ad"].as_f64().unwrap() > 0.0);
    let methods = v["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    for m in methods {
        let order = m["observed_order"].as_f64().unwrap();
        let runs = m["runs"].as_array().unwrap();
        match m["method"].as_str().unwrap() {
            "rk4" => {
                assert!((order - 4.0).abs() < 0.2, "RK4 order {order}");
                assert_eq!(runs.len(), 8);
                assert_eq!(runs[0]["steps"], 25);
            }
            "adaptive" => {
                assert!(order > 4.5, "DP5 order {order}");
                assert_eq!(runs.len(), 10);
                assert_eq!(runs[0]["tol"], 1e-3);
            }
            other => panic!("unexpected method {other}"),
        }
        for r in runs {
            for key in ["wall_s", "error_F_ad", "error_height", "error_p_f"] {
                assert!(r[key].as_f64().unwrap().is_finite(), "{key}");
            }
        }
        // Errors fall with resolution (allowing noise at the rounding floor).
        let first = runs.first().unwrap()["error_F_ad"].as_f64().unwrap();
        let last = runs.last().unwrap()["error_F_ad"].as_f64().unwrap();
        assert!(last < 1e-6 * first, "{first} -> {last}");
    }
    let svg = std::fs::read_to_string(dir.path().join("accuracy.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let lines = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "polyline" && n.attribute("class") == Some("series"))
        .filter(|n| {
            n.attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count()
                > 2
        })
        .count();
    assert_eq!(lines, 2, "one line per method");
}

#[test]
fn accuracy_reaches_an_edge_state_by_itself_and_measures_real_errors() {
    // At h0 = 0.05 (with the stronger binding 0.006) Newton does not converge from the
    // free sphere: the reference is reached by continuation, and each setting is solved
    // from the setting before, or near the reference (not from it: that would measure
    // nothing). Every setting converges, and says where it started.
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
        .args([
            "accuracy",
            "--set",
            "h0=0.05",
            "--set",
            "gamma=0.006",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("accuracy.json")).unwrap()).unwrap();
    assert_eq!(v["reference"]["params"]["h0"], 0.05);
    // Its chart says the times are not of solves from the free sphere.
    let svg = std::fs::read_to_string(dir.path().join("accuracy.svg")).unwrap();
    assert_eq!(svg.matches("not timed from the free sphere").count(), 2);
    for m in v["methods"].as_array().unwrap() {
        assert_eq!(
            m["failed"].as_array().map_or(0, Vec::len),
            0,
            "{}",
            m["failed"]
        );
        let starts: Vec<&str> = m["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["from"].as_str().unwrap())
            .collect();
        assert!(
            starts.iter().all(|s| *s != "the free sphere"),
            "{}: {starts:?}",
            m["method"]
        );
        assert!(starts[1..].contains(&"the setting before"), "{starts:?}");
        // Each row is a solve in which Newton moved, so no row repeats the errors of the
        // row before (a start that already met the tolerance would).
        let runs = m["runs"].as_array().unwrap();
        for r in runs {
            assert!(r["newton_iterations"].as_u64().unwrap() > 0, "{r}");
        }
        for w in runs.windows(2) {
            assert_ne!(w[0]["error_height"], w[1]["error_height"], "{w:?}");
        }
        let errors: Vec<f64> = m["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["error_height"].as_f64().unwrap())
            .collect();
        assert!(
            errors[0] > 1e-9,
            "{}: no error measured: {errors:?}",
            m["method"]
        );
        assert!(
            errors.last().unwrap() < &(1e-4 * errors[0]),
            "{}: {errors:?}",
            m["method"]
        );
        assert!(
            m["observed_order"].as_f64().unwrap() > 3.5,
            "{}",
            m["method"]
        );
    }
}
