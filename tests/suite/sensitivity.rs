//! Sensitivities (dx/dp = −F_x⁻¹ F_p and the observables' derivatives) against central
//! differences of full solves: each input moved by a relative 1e-6 both ways, each side
//! solved afresh from the solution.

use cellad::cell::sensitivity::{self, Input, Sensitivities};
use cellad::cell::{Method, Quantity, Solution, SolverSettings};
use cellad::model::binding::Supply;
use cellad::model::{Params, SiParams};
use cellad::numerics::newton::NewtonSettings;

/// Tight solves: a Newton tolerance far below what a difference of 1e-6 relative can see.
fn settings(method: Method) -> SolverSettings {
    SolverSettings {
        method,
        newton: NewtonSettings::builder()
            .tol(1e-13)
            .max_iters(40)
            .build()
            .unwrap(),
    }
}

fn solve_at(params: &Params, guess: &Solution, method: Method) -> Solution {
    cellad::cell::solve::solve(params, &guess.unknowns, &settings(method))
        .unwrap_or_else(|e| panic!("solve at {params}: {e}"))
}

/// The largest disagreement, in units of the elasticity (|Δ(dy/dp)| |p| / max(|y|, ...)),
/// between `sens` and central differences of solves along each input.
fn worst(
    base: &Solution,
    sens: &Sensitivities,
    at: &dyn Fn(Input, f64) -> Params,
    value_of: &dyn Fn(&Solution, Quantity, Input, f64) -> f64,
) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for (k, i) in sens.inputs.iter().enumerate() {
        let (input, p) = (i.input, i.value);
        let h = 1e-6 * p.abs();
        let (up, down) = (
            solve_at(&at(input, p + h), base, base.method),
            solve_at(&at(input, p - h), base, base.method),
        );
        for o in &sens.observables {
            let q = o.quantity;
            let fd =
                (value_of(&up, q, input, p + h) - value_of(&down, q, input, p - h)) / (2.0 * h);
            // In the units of the elasticity, with a floor: a derivative of 1e-14 is zero.
            let scale = o.value.abs() / p.abs();
            let error = (fd - o.derivatives[k]).abs()
                / (scale * o.elasticity(k).map_or(1.0, f64::abs).max(1.0));
            if error > worst.0 {
                worst = (
                    error,
                    format!(
                        "{} by {}: exact {:e}, differences {fd:e}",
                        q.name(),
                        input.name(),
                        o.derivatives[k]
                    ),
                );
            }
        }
    }
    worst
}

fn group_check(params: Params, method: Method) -> (f64, String) {
    let base = cellad::run::reach::solve_reaching(&params, &settings(method))
        .unwrap()
        .0;
    let sets = sensitivity::sides(&base, None).unwrap().0;
    assert_eq!(sets.len(), 1);
    worst(
        &base,
        &sets[0],
        &|input, v| match input {
            Input::Group(g) => params.with(g, v),
            Input::Si(_) => unreachable!(),
        },
        &|s, q, _, _| q.of(&s.observables),
    )
}

const RK4: Method = Method::Rk4 { steps: 400 };
const ADAPTIVE: Method = Method::Adaptive { tol: 1e-12 };

/// Off the kink, both sides of it, with and without a drift strong enough to move the
/// free membrane's receptors: every group's derivative of every observable agrees with the
/// differences to about 1e-6 of the elasticity (1e-6 of the observable's own scale).
#[test]
fn group_sensitivities_are_the_derivatives_of_full_solves() {
    for (method, bound) in [(RK4, 2e-6), (ADAPTIVE, 5e-6)] {
        for rho_l in [0.5, 1.5] {
            for gamma3 in [1e-5, 3e-3] {
                let p = Params {
                    rho_l,
                    gamma3,
                    ..Params::default()
                };
                let (error, what) = group_check(p, method);
                assert!(
                    error < bound,
                    "{method} at rho_l = {rho_l}, gamma3 = {gamma3}: {error:e} ({what})"
                );
            }
        }
    }
}

/// With a weak drift (γ₃ = 1e-8) the free membrane's density stays within about 1e-8 of
/// ρ̄_B, and on the ligand-limited side just below the kink the supply switch along the
/// segment is grazed: moved with the state, it blew the derivatives up (F̄_ad's
/// elasticity to ρ̄_l came out −25.8 instead of 0.93 with RK4 at 400 steps, −0.03 at
/// another point, 0.893 with the adaptive default). Checked against differences of
/// full solves at tol 1e-13 over a quarter of the distance to the kink (RK4's fixed grid
/// makes F̄_ad rough there at 5e-8 relative as the grazed switch sweeps across its grid
/// points), and on the receptor-limited side just past it.
#[test]
fn a_grazed_supply_switch_leaves_the_sensitivities_finite_and_right() {
    let reference = Method::Adaptive { tol: 1e-13 };
    let weak = Params {
        gamma: 2.0 * std::f64::consts::PI * 1e-7,
        gamma3: 1e-8,
        ..Params::default()
    };
    let rho_l = cellad::model::ParamName::RhoL;
    // The kink lies at ρ̄_l* = ρ̄_B of the saturated solution.
    let saturated =
        cellad::run::reach::solve_reaching(&weak.with(rho_l, 2.0), &settings(reference))
            .unwrap()
            .0;
    let kink = saturated.unknowns.density_bottom;
    for distance in [-1e-6, 7.8e-7] {
        let p = weak.with(rho_l, kink - distance);
        let truth = cellad::run::reach::solve_reaching(&p, &settings(reference))
            .unwrap()
            .0;
        let h = 0.25 * distance.abs();
        let at = |v: f64| solve_at(&p.with(rho_l, v), &truth, reference);
        let (up, down) = (at(p.rho_l + h), at(p.rho_l - h));
        let difference = (up.observables.f_ad - down.observables.f_ad) / (2.0 * h);
        let scale = truth.observables.f_ad / p.rho_l;
        for method in [RK4, Method::default(), reference] {
            let base = solve_at(&p, &truth, method);
            let (sets, _) = sensitivity::sides(&base, None).unwrap();
            let k = sets[0].input_index(Input::Group(rho_l)).unwrap();
            let exact = sets[0].observables[0].derivatives[k];
            assert!(
                (difference - exact).abs() < 3e-2 * scale,
                "{method}, {distance:e} from the kink: exact {exact:e}, differences {difference:e}"
            );
            // Ligand-limited (below the kink) F̄_ad grows about as fast as ρ̄_l; saturated,
            // not at all.
            if distance > 0.0 {
                assert!(exact > 0.5 * scale, "{exact:e}");
            } else {
                assert!(exact.abs() < 1e-6 * scale, "{exact:e}");
            }
        }
    }
}

/// The SI inputs, observables in SI units included (whose scales move with the inputs too).
#[test]
fn si_sensitivities_are_the_derivatives_of_full_solves() {
    for rho_l in [5e16, 1.5e17] {
        let si = SiParams {
            rho_l,
            ..SiParams::default()
        };
        let base = cellad::run::reach::solve_reaching(&si.groups(), &settings(RK4))
            .unwrap()
            .0;
        let sets = sensitivity::sides(&base, Some(&si)).unwrap().0;
        let moved = |input: Input, v: f64| match input {
            Input::Si(name) => si.with(name, v),
            Input::Group(_) => unreachable!(),
        };
        let (error, what) = worst(
            &base,
            &sets[0],
            &|input, v| moved(input, v).groups(),
            &|s, q, input, v| {
                let at = moved(input, v);
                q.of(&s.observables) * q.si_scale(&at, &at.scales()).unwrap_or(1.0)
            },
        );
        assert!(error < 2e-6, "SI at rho_l = {rho_l:e}: {error:e} ({what})");
        // The observables with units are given in them.
        let f_ad = sets[0].of(Quantity::FAd).unwrap();
        let scale = Quantity::FAd.si_scale(&si, &si.scales()).unwrap();
        assert_eq!(f_ad.value, base.observables.f_ad * scale);
    }
}

/// On the saturation kink each side's set is the one-sided derivative on that side, tested
/// by second-order one-sided differences from solves on the side the solution moves to.
///
/// The receptor-limited side is smooth: the differences agree to rounding. On the
/// ligand-limited side a band of the free membrane next to the contact front, where
/// ρ̄ > ρ̄_l still, grows as √(ρ̄_B − ρ̄_l) (ρ̄ has its maximum at the front, MODEL.md §7),
/// so an observable moves as a + bΔ + cΔ^{3/2} and a difference over a step Δ misses the
/// limit b by O(√Δ): the test checks that order (a hundredth of the step, a tenth of the
/// error) and the limit to 2e-3 at a relative step of 1e-8.
#[test]
fn on_the_kink_each_side_is_its_one_sided_derivative() {
    let method = RK4;
    let at = |rho_l: f64, guess: Option<&Solution>| {
        let p = Params {
            rho_l,
            ..Params::default()
        };
        match guess {
            Some(g) => solve_at(&p, g, method),
            None => {
                cellad::run::reach::solve_reaching(&p, &settings(method))
                    .unwrap()
                    .0
            }
        }
    };
    // The kink by the secant method on g = ρ̄_B − ρ̄_l.
    let g = |s: &Solution| s.unknowns.density_bottom - s.params.rho_l;
    let (mut a, mut b) = (at(1.0, None), at(1.1, None));
    for _ in 0..30 {
        if g(&b).abs() < 1e-13 {
            break;
        }
        let next = b.params.rho_l - g(&b) * (b.params.rho_l - a.params.rho_l) / (g(&b) - g(&a));
        a = std::mem::replace(&mut b, at(next, Some(&a)));
    }
    let kink = b;
    assert!(sensitivity::at_kink(&kink), "g = {:e}", g(&kink));
    let sets = sensitivity::sides(&kink, None).unwrap().0;
    assert_eq!(
        sets.iter().map(|s| s.side).collect::<Vec<_>>(),
        [Some(Supply::ReceptorLimited), Some(Supply::LigandLimited)]
    );
    let params = kink.params;
    // One-sided differences of every observable along input k, moved by `rel` of its
    // value in `direction`: the side the solves land on, and each observable's error in
    // the units of its elasticity.
    let one_sided = |k: usize, direction: f64, rel: f64| {
        let (input, p) = (sets[0].inputs[k].input, sets[0].inputs[k].value);
        let Input::Group(name) = input else {
            unreachable!()
        };
        let h = direction * rel * p.abs();
        let near = solve_at(&params.with(name, p + h), &kink, method);
        let far = solve_at(&params.with(name, p + 2.0 * h), &near, method);
        assert_eq!(g(&far) > 0.0, g(&near) > 0.0, "{name:?} {direction}");
        let side = if g(&near) > 0.0 {
            Supply::LigandLimited
        } else {
            Supply::ReceptorLimited
        };
        let set = sets.iter().find(|s| s.side == Some(side)).unwrap();
        let errors: Vec<(f64, f64)> = set
            .observables
            .iter()
            .map(|o| {
                let q = o.quantity;
                let difference = (-3.0 * q.of(&kink.observables) + 4.0 * q.of(&near.observables)
                    - q.of(&far.observables))
                    / (2.0 * h);
                let scale =
                    o.value.abs() / p.abs() * o.elasticity(k).map_or(1.0, f64::abs).max(1.0);
                ((difference - o.derivatives[k]) / scale, o.derivatives[k])
            })
            .collect();
        (side, errors)
    };
    let mut ligand_side_layers = 0;
    for k in 0..sets[0].inputs.len() {
        let name = sets[0].inputs[k].input.name();
        for direction in [1.0, -1.0] {
            let (side, coarse) = one_sided(k, direction, 1e-6);
            match side {
                Supply::ReceptorLimited => {
                    for (q, (error, exact)) in Quantity::OBSERVABLES.iter().zip(&coarse) {
                        assert!(
                            error.abs() < 2e-6,
                            "{} by {name} on the receptor-limited side: {error:e} (exact {exact:e})",
                            q.name()
                        );
                    }
                }
                Supply::LigandLimited => {
                    let (_, fine) = one_sided(k, direction, 1e-8);
                    for (q, ((c, exact), (f, _))) in
                        Quantity::OBSERVABLES.iter().zip(coarse.iter().zip(&fine))
                    {
                        let what = format!(
                            "{} by {name} on the ligand-limited side (exact {exact:e}): \
                             errors {c:e} at 1e-6, {f:e} at 1e-8",
                            q.name()
                        );
                        assert!(f.abs() < 2e-3, "{what}");
                        // Where the layer is above the solves' noise, it is O(√Δ).
                        if c.abs() > 1e-4 {
                            ligand_side_layers += 1;
                            assert!(f.abs() < 0.2 * c.abs() && f * c > 0.0, "{what}");
                        }
                    }
                }
            }
        }
    }
    // The layer is there to be seen (it is not noise that the order test passes over).
    assert!(ligand_side_layers > 0);
    // The kink is a kink: F̄_ad's slopes along ρ̄_l differ on its two sides (saturated,
    // it no longer depends on ρ̄_l).
    let k = sets[0]
        .input_index(Input::Group(cellad::model::ParamName::RhoL))
        .unwrap();
    let [receptor, ligand] =
        [&sets[0], &sets[1]].map(|s| s.of(Quantity::FAd).unwrap().derivatives[k]);
    assert!(
        receptor.abs() < 1e-10 && ligand > 0.1,
        "{receptor:e} {ligand:e}"
    );
}

/// At a point contact (the free sphere) there are none, and the reason says why.
#[test]
fn at_the_free_sphere_there_are_no_sensitivities() {
    let p = Params {
        rho_l: 0.0,
        ..Params::default()
    };
    let free = cellad::run::reach::solve_reaching(&p, &settings(RK4))
        .unwrap()
        .0;
    let e = sensitivity::sides(&free, None).unwrap_err();
    assert!(e.to_string().contains("point contact"), "{e}");
}

/// `solve --sensitivities`: the JSON carries one set per side (one off the kink), every
/// observable by every group, and the table prints both tables; at the free sphere the
/// solution is printed and the reason given, with exit code 1.
#[test]
fn solve_prints_sensitivities_as_json_and_as_a_table() {
    let (code, out, err) =
        crate::common::run(&["solve", "--set", "rho_l=0.5", "--sensitivities", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let sets = v["sensitivities"].as_array().unwrap();
    assert_eq!(sets.len(), 1);
    assert!(sets[0]["side"].is_null());
    let inputs: Vec<&str> = sets[0]["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["group"].as_str().unwrap())
        .collect();
    assert_eq!(
        inputs,
        ["r0", "zeta", "kappa", "gamma", "gamma3", "h0", "rho_l"]
    );
    let observables = sets[0]["observables"].as_array().unwrap();
    assert_eq!(observables.len(), Quantity::OBSERVABLES.len());
    let f_ad = &observables[0];
    assert_eq!(f_ad["quantity"], "F_ad");
    assert_eq!(f_ad["value"], v["F_ad"]);
    // Ligand-limited: F̄_ad is a function of γ̄ ρ̄_l, so its elasticities to the two agree.
    let e = f_ad["elasticities"].as_array().unwrap();
    let (gamma, rho_l) = (e[3].as_f64().unwrap(), e[6].as_f64().unwrap());
    assert!(
        (gamma - rho_l).abs() < 1e-9 * gamma.abs(),
        "{gamma} {rho_l}"
    );

    let (code, table, _) = crate::common::run(&["solve", "--set", "rho_l=0.5", "--sensitivities"]);
    assert_eq!(code, 0);
    assert!(table.contains("elasticities d ln y / d ln p") && table.contains("derivatives dy/dp"));

    let (code, out, err) = crate::common::run(&["solve", "--set", "rho_l=0", "--sensitivities"]);
    assert_eq!(code, 1);
    assert!(
        out.contains("solution"),
        "the solution is printed all the same"
    );
    assert!(err.contains("point contact"), "{err}");
}

/// With `--si`, the inputs are the SI inputs.
#[test]
fn solve_in_si_differentiates_by_the_si_inputs() {
    let (code, out, err) =
        crate::common::run(&["solve", "--si", "rho_l=5e16", "--sensitivities", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let set = &v["sensitivities"][0];
    assert_eq!(set["inputs"].as_array().unwrap().len(), 11);
    assert_eq!(set["inputs"][0]["si"], "R");
    // F̄_ad in newtons, as the solution's SI value.
    assert_eq!(set["observables"][0]["value"], v["si"]["F_ad"]);
    // γ₃ = M R C / (D (2r₀)⁵): D and M move only γ₃, oppositely.
    let e = set["observables"][9]["elasticities"].as_array().unwrap();
    let names: Vec<&str> = set["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["si"].as_str().unwrap())
        .collect();
    let at = |n: &str| {
        e[names.iter().position(|m| *m == n).unwrap()]
            .as_f64()
            .unwrap()
    };
    assert_eq!(set["observables"][9]["quantity"], "rho_B");
    assert!(
        (at("D") + at("M")).abs() < 1e-6 * at("M").abs(),
        "{} {}",
        at("D"),
        at("M")
    );
}

/// A scene with `"sensitivities": true`: its marks carry one set, its kink both sides; the
/// kink's slopes are F̄_ad's derivatives on the two sides; the CSV holds every number.
#[test]
fn a_scene_gives_sensitivities_at_its_marks_and_both_sides_of_its_kink() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.json");
    std::fs::write(
        &scene,
        r#"{"name": "s", "sensitivities": true, "curves": ["F_ad"],
            "branches": [{"name": "b", "param": "rho_l", "from": 0, "to": 1.5, "marks": [0.5]}]}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let status = crate::common::sweep(&scene, &out).status().unwrap();
    assert!(status.success());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let b = &summary["branches"][0];
    assert_eq!(b["marks"][0]["sensitivities"].as_array().unwrap().len(), 1);
    let kink = b["events"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["kind"] == "kink")
        .unwrap();
    let sides = kink["sensitivities"].as_array().unwrap();
    assert_eq!(sides[0]["side"], "receptor_limited");
    assert_eq!(sides[1]["side"], "ligand_limited");
    // Along ρ̄_l the ligand-limited side lies below the kink: the event's slopes are the
    // sets' dF̄_ad/dρ̄_l (one along the branch's path, one per group, the same derivative).
    let slope = |side: usize| {
        sides[side]["observables"][0]["derivatives"][6]
            .as_f64()
            .unwrap()
    };
    let below = kink["slope_below"].as_f64().unwrap();
    let above = kink["slope_above"].as_f64().unwrap();
    assert!(
        (below - slope(1)).abs() < 1e-9 * below.abs(),
        "{below} {}",
        slope(1)
    );
    assert!((above - slope(0)).abs() < 1e-9, "{above} {}", slope(0));
    let csv = std::fs::read_to_string(out.join("b-sensitivities.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "at,value,side,quantity,input,input_value,observable_value,derivative,elasticity"
    );
    // A mark and two sides, 13 observables by 7 groups each.
    assert_eq!(rows.len(), 1 + 3 * 13 * 7);
    assert!(rows
        .iter()
        .any(|r| r.starts_with("kink,") && r.contains(",ligand_limited,F_ad,rho_l,")));
    assert!(out.join("b-elasticities.svg").exists());
}

/// The scene key is checked like any other.
#[test]
fn a_scene_with_a_wrong_sensitivities_value_is_refused_with_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.json");
    std::fs::write(
        &scene,
        r#"{"name": "s", "sensitivities": "yes", "branches": [{"param": "rho_l", "from": 0, "to": 1}]}"#,
    )
    .unwrap();
    let o = crate::common::sweep(&scene, &dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("sensitivities"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
