//! `cellad-cont solve` reaching single points: the route through admissible states, and
//! diagnoses that fit their case.

fn solve(sets: &[&str]) -> (i32, String, String) {
    let mut args = vec!["solve", "--json"];
    for s in sets {
        args.extend(["--set", s]);
    }
    crate::common::run(&args)
}

/// The target has r0^2 (1 - zeta) = 4.8 > 4: the route from the original state (r0 = 3,
/// zeta = 0.5) must move r0 before zeta (zeta first would cross P0 = 0 at zeta = 5/9).
/// (At gamma = 3e-2 the walk from the free sphere does not arrive, and the route from the
/// original state is taken; at 1e-2 that walk now arrives by itself.)
#[test]
fn the_route_to_an_inflated_target_stays_inflated() {
    let (code, stdout, stderr) = solve(&["r0=4", "zeta=0.7", "h0=0.05", "gamma=3e-2"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stderr.contains("P0 reaches 0"), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["converged"], true);
    assert_eq!(v["params"]["r0"], 4.0);
    assert_eq!(v["params"]["zeta"], 0.7);
    let route = v["route"].as_str().unwrap();
    assert!(route.contains("from the original state"), "{route}");
    let (r0, zeta) = (route.find("r0").unwrap(), route.find("zeta").unwrap());
    assert!(r0 < zeta, "{route}");
}

/// Each extreme is told its own cause, and none of them that binding is weak.
#[test]
fn extremes_are_told_their_own_cause() {
    for (set, cause) in [
        ("h0=1e-300", "the gap h0 = 1e-300 is so small"),
        ("gamma3=1e300", "receptor drift is so strong"),
        ("gamma=1e10", "binding is so strong"),
    ] {
        let (code, stdout, stderr) = solve(&[set]);
        assert_eq!(code, 1, "{set}: {stderr}");
        assert!(stdout.is_empty(), "{set}: {stdout}");
        assert!(stderr.contains(cause), "{set}: {stderr}");
        assert!(!stderr.contains("so weak"), "{set}: {stderr}");
    }
}

/// A random admissible set whose walk of rho_l from the original state crawls (the
/// solution does not move with rho_l there, and the steps sit at their minimum): it is
/// diagnosed as stalled, where, after a bounded amount of work, instead of walking 2000
/// points to "max_points reached".
#[test]
fn a_walk_that_stops_progressing_is_diagnosed_as_stalled_where_it_stalled() {
    let (code, stdout, stderr) = solve(&[
        "r0=3.089082360124074",
        "zeta=0.36159427602510896",
        "kappa=0.014475880472252458",
        "gamma=0.5768981620696942",
        "gamma3=3.0970196788918927e-9",
        "h0=0.03811942103076655",
        "rho_l=1.4773040871402605",
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    assert!(
        stderr.contains("the continuation of rho_l stalled at rho_l = 1.20"),
        "{stderr}"
    );
    assert!(stderr.contains("work budget"), "{stderr}");
    assert!(!stderr.contains("max_points"), "{stderr}");
}
