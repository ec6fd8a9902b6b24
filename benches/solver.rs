//! Speed of one solve and of the ligand figure job (branch 0 → 2 with the kink located).
//! `cargo bench` runs them; the README quotes the results.

use cellad::cell::solve::sphere_guess;
use cellad::cell::{solve, SolverSettings};
use cellad::model::{ParamName, Params};
use cellad::run::run_branch;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;

fn benches(c: &mut Criterion) {
    let p = Params::default().with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4);
    c.bench_function(
        "solve from the free-sphere guess (original state, gamma = 2 pi 1e-4)",
        |b| b.iter(|| solve(black_box(&p), &sphere_guess(&p), &SolverSettings::default()).unwrap()),
    );
    let scene = cellad::scene::load(Path::new("sweeps/ligand.json")).unwrap();
    let mut group = c.benchmark_group("ligand figure job");
    group.sample_size(20);
    group.bench_function("rho_l 0 -> 2 with the kink, marks and profiles", |b| {
        b.iter(|| {
            let r = run_branch(&scene.params, &scene.branches[0], &|_| {});
            assert_eq!(r.outcome, cellad::results::Outcome::Reached);
            r
        })
    });
    group.finish();
}

criterion_group!(solver, benches);
criterion_main!(solver);
