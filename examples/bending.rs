//! The thesis' open question (its chapter 5) in numbers: how bending stiffness changes
//! the adhesion of the original state (γ̄ = 2π·1e-4), at ρ̄_l = 1 and at saturation
//! (ρ̄_l = 2, past the kink: there ρ̄_B < ρ̄_l, and ρ̄_l* = ρ̄_B, F̄_ad* = F̄_ad). A lipid
//! membrane's 20 k_BT is κ̄_b = 1.37e-3 for the cells of MODEL.md §10.
//!
//! `cargo run --release --example bending` prints the README's table and writes its
//! chart, output/examples/bending.svg (F̄_ad, ū_c and h̄_T against κ̄_b at ρ̄_l = 1,
//! relative to the fluid model's).

use cellad::cell::bending::BendingSolution;
use cellad::cell::{Solution, SolverSettings};
use cellad::model::{ParamName, Params};
use cellad::run::bending::{solve_bending, BendingOutcome};
use cellad::run::reach::solve_reaching;

/// 20 k_BT at 310 K over K_m (2r₀)² with K_m = 0.1 N/m and r₀ = 12.5 nm (MODEL.md §10).
const TWENTY_KT: f64 = 20.0 * 4.28e-21 / (0.1 * 25e-9 * 25e-9);

fn bending_at(p: &Params) -> BendingSolution {
    match solve_bending(p, &SolverSettings::default()) {
        Ok(BendingOutcome::Solved { bending, .. }) => *bending,
        Ok(BendingOutcome::FreeSphere(_)) => panic!("no binding at {p}"),
        Err(e) => panic!("{p}: {e}"),
    }
}

fn fluid_at(p: &Params) -> Solution {
    solve_reaching(p, &SolverSettings::default())
        .unwrap_or_else(|e| panic!("{p}: {e}"))
        .0
}

fn main() {
    let at = |rho_l: f64, kappa_b: f64| Params {
        kappa_b,
        ..Params::default().with(ParamName::RhoL, rho_l)
    };
    println!("| κ̄_b | F̄_ad (ρ̄_l = 1) | h̄_T | ū_c | q̄ | ρ̄_l* | F̄_ad* |");
    println!("|---|---|---|---|---|---|---|");
    let (f, s) = (fluid_at(&at(1.0, 0.0)), fluid_at(&at(2.0, 0.0)));
    let (o, so) = (&f.observables, &s.observables);
    println!(
        "| 0 (fluid) | {:.4} | {:.4} | {:.4} | 0 | {:.5} | {:.4} |",
        o.f_ad, o.height, o.u_c, so.rho_b, so.f_ad
    );
    for kappa_b in [1e-5, 1e-4, 1e-3, TWENTY_KT, 3e-3, 1e-2] {
        let (b, sat) = (bending_at(&at(1.0, kappa_b)), bending_at(&at(2.0, kappa_b)));
        let (o, so) = (&b.observables, &sat.observables);
        assert!(so.rho_b < 2.0, "saturated: receptor-limited");
        let label = if kappa_b == TWENTY_KT {
            format!("{kappa_b:.3e} (20 k_BT)")
        } else {
            format!("{kappa_b:e}")
        };
        println!(
            "| {label} | {:.4} | {:.4} | {:.4} | {:.4} | {:.5} | {:.4} |",
            o.f_ad,
            o.height,
            o.u_c,
            b.terms().edge_reaction,
            so.rho_b,
            so.f_ad
        );
    }
    chart(&f);
    // Down in ρ̄_l at 20 k_BT: the contact shrinks until it can no longer be resolved.
    let start = bending_at(&at(1.0, TWENTY_KT));
    let mut last = start;
    for rho_l in [0.5, 0.2, 0.1, 0.05, 0.03, 0.02, 0.01] {
        match last.continue_to(&at(rho_l, TWENTY_KT), 1e-10) {
            Ok(s) => {
                println!(
                    "rho_l = {rho_l}: F_ad = {:.4e}, u_c = {:.4e}, edge reaction {:.4}",
                    s.observables.f_ad,
                    s.observables.u_c,
                    s.terms().edge_reaction
                );
                last = s;
            }
            Err(e) => {
                println!("rho_l = {rho_l}: {e}");
                break;
            }
        }
    }
}

/// F̄_ad, ū_c and h̄_T against κ̄_b from 1e-5 to 1.6e-2 at ρ̄_l = 1 (continued from one
/// κ̄_b to the next), each over its fluid value, with 20 k_BT and the kink marked.
fn chart(fluid: &Solution) {
    let f = &fluid.observables;
    let values: Vec<f64> = (0..=32)
        .map(|k| 1e-5 * 10f64.powf(k as f64 * 3.2 / 32.0))
        .collect();
    let mut s = bending_at(&Params {
        kappa_b: values[0],
        ..fluid.params
    });
    let mut rows = Vec::new();
    for &kappa_b in &values {
        s = s
            .continue_to(
                &Params {
                    kappa_b,
                    ..s.params
                },
                1e-10,
            )
            .unwrap_or_else(|e| panic!("{e}"));
        let o = &s.observables;
        rows.push((kappa_b, o.f_ad / f.f_ad, o.u_c / f.u_c, o.height / f.height));
    }
    let curve = |name: &str, pick: fn(&(f64, f64, f64, f64)) -> f64| {
        (
            name.to_string(),
            rows.iter().map(|r| (r.0, pick(r))).collect(),
        )
    };
    let svg = cellad::output::charts::bending_chart(
        "bending at the original state, ρ̄_l = 1",
        &[
            curve("F̄_ad / F̄_ad(fluid)", |r| r.1),
            curve("ū_c / ū_c(fluid)", |r| r.2),
            curve("h̄_T / h̄_T(fluid)", |r| r.3),
        ],
        &[
            (TWENTY_KT, "20 k_BT (κ̄_b = 1.37e-3)".to_string()),
            (9.8162e-3, "kink: ρ̄_B = ρ̄_l (κ̄_b* = 9.82e-3)".to_string()),
        ],
    )
    .unwrap();
    let dir = std::path::Path::new("output/examples");
    std::fs::create_dir_all(dir).unwrap();
    cellad::output::write_atomic(dir, "bending.svg", svg.as_bytes()).unwrap();
    println!("wrote output/examples/bending.svg");
}
