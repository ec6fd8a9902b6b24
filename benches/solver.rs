//! Speed of one solve, of the ligand figure job (branch 0 → 2 with the kink located), of
//! bending's solve and ligand branch at 20 k_BT, of
//! the 40 × 40 maps of issue 10, of Bratu's problem by differences, and of one shot
//! against its exact and its difference Jacobian (what an integration with
//! sensitivities costs in plain integrations).
//! `cargo bench --features bench` runs them; the README quotes the results. Each prints the work it
//! measures (points, shooting integrations) once before timing.

#[allow(dead_code)]
#[path = "../tests/suite/problems.rs"]
mod problems;

use cellad::cell::solve::sphere_guess;
use cellad::cell::{solve, SolverSettings};
use cellad::model::{ParamName, Params};
use cellad::numerics::continuation::{continuation, ContinuationSettings, Start};
use cellad::run::{run_branch, run_scenes, JobWatch, Silent};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use std::hint::black_box;
use std::path::Path;

fn single_solve(c: &mut Criterion) {
    let p = Params::default().with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4);
    c.bench_function(
        "solve from the free-sphere guess (original state, gamma = 2 pi 1e-4)",
        |b| b.iter(|| solve(black_box(&p), &sphere_guess(&p), &SolverSettings::default()).unwrap()),
    );
}

fn ligand_branch(c: &mut Criterion) {
    let scene = cellad::scene::load(Path::new("sweeps/ligand.json")).unwrap();
    let once = run_branch(&scene.params, &scene.branches[0], &JobWatch::silent());
    println!(
        "ligand branch: {} points, {} shooting integrations ({:.2} per point)",
        once.points.len(),
        once.timing.shooting_integrations,
        once.timing.shooting_integrations as f64 / once.points.len() as f64
    );
    let mut group = c.benchmark_group("ligand figure job");
    group.sample_size(20);
    group.bench_function("rho_l 0 -> 2 with the kink, marks and profiles", |b| {
        b.iter(|| {
            let r = run_branch(&scene.params, &scene.branches[0], &JobWatch::silent());
            assert_eq!(r.outcome, cellad::results::Outcome::Reached);
            r
        })
    });
    group.finish();
}

fn maps(c: &mut Criterion) {
    let mut group = c.benchmark_group("40 x 40 maps, in-process");
    group.sample_size(10);
    for name in ["map-solution-40", "map-kink-40"] {
        let path = format!("sweeps/bench/{name}.json");
        let scene = cellad::scene::load(Path::new(&path)).unwrap();
        group.bench_function(name, |b| {
            b.iter(|| run_scenes(std::slice::from_ref(&scene), &Silent))
        });
    }
    group.finish();
}

fn bratu(c: &mut Criterion) {
    let mut group = c.benchmark_group("Bratu by differences");
    group.sample_size(10);
    let problem = problems::BratuFd { n: 200, u_max: 1.5 };
    group.bench_function("N = 200, from lambda = 0 round the fold", |b| {
        b.iter(|| {
            let settings = ContinuationSettings::builder().p_max(10.0).build().unwrap();
            continuation(
                &problem,
                Start::new(DVector::zeros(200), 0.0),
                &settings,
                &mut (),
            )
            .unwrap()
        })
    });
    // N = 1000 round the fold to max u = 6 at the default settings, with the sparse LU
    // behind the linear-solver hook, in the form multiplied by h² (whose residual's
    // rounding floor lies below the default tolerance; divided by h² it is about 1e-10).
    let problem = problems::BratuFdScaled {
        n: 1000,
        u_max: 6.0,
    };
    group.bench_function("N = 1000, sparse LU, round the fold", |b| {
        b.iter(|| {
            let settings = ContinuationSettings::builder()
                .p_max(10.0)
                .linear_solver(cellad::numerics::linalg::LinearSolver::Sparse)
                .build()
                .unwrap();
            let start = Start::new(DVector::zeros(1000), 0.0);
            match continuation(&problem, start, &settings, &mut ()) {
                Ok(b) => b,
                Err(e) => panic!("{e}"),
            }
        })
    });
    group.finish();
}

/// One shot of the shooting map at a solution with a contact (ρ̄_l = 0.5), its exact
/// Jacobian (one integration with sensitivities along five unknowns and one parameter
/// path), its forward-difference Jacobian (six integrations, in parallel), and a user's
/// sensitivities there (seven paths, two per integration).
fn jacobians(c: &mut Criterion) {
    use cellad::cell::shooting::{Discretisation, ParamPath, Shooting};
    use cellad::cell::Method;
    let p = Params::default()
        .with(ParamName::Gamma, 2.0 * std::f64::consts::PI * 1e-4)
        .with(ParamName::RhoL, 0.5);
    let solution = solve(&p, &sphere_guess(&p), &SolverSettings::default()).unwrap();
    let x = solution.unknowns;
    let shooting = Shooting::new(p, Method::default());
    let path = |v: f64| p.with(ParamName::RhoL, v);
    let paths: [ParamPath<'_>; 1] = [(p.rho_l, &path)];
    let mut group = c.benchmark_group("shooting at rho_l = 0.5");
    group.bench_function("one shot", |b| {
        b.iter(|| shooting.shoot_with(black_box(&x), Discretisation::Integrated, false))
    });
    group.bench_function("exact Jacobian (one integration with sensitivities)", |b| {
        b.iter(|| shooting.exact_jacobian_on(black_box(&x), &paths, None))
    });
    group.bench_function("forward-difference Jacobian (six integrations)", |b| {
        b.iter(|| shooting.jacobian_on(black_box(&x), &paths, None))
    });
    group.bench_function(
        "every observable's sensitivity to the seven groups (four passes)",
        |b| b.iter(|| cellad::cell::sensitivity::sensitivities(black_box(&solution), None, None)),
    );
    group.finish();
}

/// Bending (MODEL.md §11) at 20 k_BT: one solve from the fluid solution (the homotopy
/// in the edge curvature), and the ligand branch from ρ̄_l = 1.2 down to where the
/// contact can no longer be resolved (the kink located on the way), against the fluid
/// ligand branch above.
fn bending(c: &mut Criterion) {
    use cellad::cell::bending::solve_from_fluid;
    use cellad::cell::problem::BendingFamily;
    let kappa_b = 1.3696e-3;
    let fluid = cellad::run::reach::solve_reaching(
        &Params::default().with(ParamName::RhoL, 1.2),
        &SolverSettings::default(),
    )
    .unwrap()
    .0;
    let start = solve_from_fluid(&fluid, kappa_b, 1e-10).unwrap();
    let family = BendingFamily {
        sweep: cellad::cell::problem::Sweep::new(start.params, ParamName::RhoL, false),
        layout: start.layout,
        layer: start.terms().boundary_layer,
        tol: 1e-10,
        on_kink: false,
    };
    let settings = ContinuationSettings::builder()
        .ending_at(1.2, 0.02)
        .build()
        .unwrap();
    let branch = || {
        let begin = Start::new(family.point(&start.unknowns), 1.2).towards(0.02);
        continuation(&family, begin, &settings, &mut ())
            .or_else(|e| e.into_branch())
            .unwrap()
    };
    let once = branch();
    println!(
        "bending ligand branch: {} points, {} pieces, stop: {}",
        once.points.len(),
        start.layout.pieces(),
        once.stop
    );
    let mut group = c.benchmark_group("bending at 20 kBT");
    group.sample_size(10);
    group.bench_function("solve at rho_l = 1.2 from the fluid solution", |b| {
        b.iter(|| solve_from_fluid(black_box(&fluid), kappa_b, 1e-10).unwrap())
    });
    group.bench_function(
        "ligand branch 1.2 -> small-contact limit, the kink located",
        |b| b.iter(branch),
    );
    group.finish();
}

criterion_group!(
    solver,
    single_solve,
    ligand_branch,
    maps,
    bratu,
    jacobians,
    bending
);
criterion_main!(solver);
