//! Every admissible `solve` finishes or is diagnosed, within a bounded amount of work: a
//! property over random admissible parameter sets, seeded and replayable.
//!
//! CELLAD_SEED sets the seed (printed with every failure), CELLAD_CASES the number of
//! cases (default 200: about 20 s on two idle cores, 67 s on loaded ones). The bound
//! tested is on work (the integration steps a solve takes stay within its budget), not
//! on time; the time each case took is measured and the slowest printed (`--nocapture`),
//! never asserted.

use cellad::cell::SolverSettings;
use cellad::model::Params;
use cellad::run::reach::{solve_reaching, MOST_STEPS};
use rayon::prelude::*;
use std::time::Instant;

use crate::common::{env_number, SplitMix};

/// Case `i` of `seed`: r0 log-uniform in [2.05, 10], zeta uniform below its P0 bound
/// 1 - 4/r0^2, and the others log-uniform over wide ranges around the original state
/// (kappa 1e-3..1e2, gamma 1e-8..1, gamma3 1e-10..1e-1, h0 1e-2..2, rho_l 1e-3..10).
fn case(seed: u64, i: u64) -> Params {
    let mut r = SplitMix::case(seed, i);
    let r0 = r.log(2.05, 10.0);
    let zeta = (1.0 - 4.0 / (r0 * r0)) * r.unit();
    Params {
        r0,
        zeta,
        kappa: r.log(1e-3, 1e2),
        gamma: r.log(1e-8, 1.0),
        gamma3: r.log(1e-10, 1e-1),
        h0: r.log(1e-2, 2.0),
        rho_l: r.log(1e-3, 10.0),
        kappa_b: 0.0,
    }
}

/// A failure names what happened and where: one of the walks' or solves' own words.
fn names_a_cause(message: &str) -> bool {
    [
        "stalled at",
        "spent its work budget",
        "runs off",
        "the step fell below",
        "no progress",
        "no convergence",
        "leave the model's domain",
        "max_points",
        "cannot be lowered",
        "is not valid",
        "stopped at",
        "failed after",
    ]
    .iter()
    .any(|c| message.contains(c))
}

/// A case: its index, groups, seconds taken, and whether its solution converged or its
/// failure's message and the walks' integration steps.
type Outcome = (u64, Params, f64, Result<bool, (String, u64)>);

#[test]
fn every_admissible_solve_finishes_or_is_diagnosed_within_its_budget() {
    let seed = env_number("CELLAD_SEED", 20_261_217);
    let cases = env_number("CELLAD_CASES", 200);
    let outcomes: Vec<Outcome> = (0..cases)
        .into_par_iter()
        .map(|i| {
            let p = case(seed, i);
            p.validate().expect("the generator draws admissible sets");
            let start = Instant::now();
            let r = solve_reaching(&p, &SolverSettings::default());
            let took = start.elapsed().as_secs_f64();
            let r = r
                .map(|(s, _)| {
                    s.observables.residual <= 1e-10 && s.residual.iter().all(|v| v.is_finite())
                })
                .map_err(|e| (e.message, e.steps));
            (i, p, took, r)
        })
        .collect();
    let mut worst = (0.0, 0, Params::default());
    let (mut solved, mut diagnosed) = (0, 0);
    for (i, p, took, r) in &outcomes {
        let replay = format!("case {i} of CELLAD_SEED={seed} ({p})");
        if *took > worst.0 {
            worst = (*took, *i, *p);
        }
        match r {
            Ok(converged) => {
                assert!(
                    converged,
                    "{replay}: returned a solution that did not converge"
                );
                solved += 1;
            }
            Err((message, steps)) => {
                assert!(names_a_cause(message), "{replay}: no cause in {message:?}");
                // Each stage stops once its budget is spent, after at most the step it
                // was taking (a corrector's or a Newton iteration's few integrations).
                assert!(
                    *steps <= MOST_STEPS + MOST_STEPS / 10,
                    "{replay}: {steps} integration steps, over the bound {MOST_STEPS}"
                );
                diagnosed += 1;
            }
        }
    }
    println!(
        "{cases} cases (seed {seed}): {solved} solved, {diagnosed} diagnosed; slowest {:.2} s (case {}: {})",
        worst.0, worst.1, worst.2
    );
}
