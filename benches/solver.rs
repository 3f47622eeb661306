//! Criterion benchmarks of the three hot loops on their own, on the 3D Rajagounder tank at the
//! seed's resolution (dx = 5 mm): the neighbour search (cell sort and grid), the summation
//! density pass and the interaction (force) loop. Run: `cargo bench --bench solver`.

use criterion::{criterion_group, criterion_main, Criterion};
use sloshing_opt::sph::solver::Simulation;
use sloshing_opt::tank::design::Design;
use sloshing_opt::tank::generator::generate;

fn setup() -> Simulation<3> {
    let d = Design::from_toml(
        include_str!("../designs/rajagounder-no-baffle.toml"),
        "tank.toml",
    )
    .unwrap();
    let s = generate::<3>(&d).unwrap();
    Simulation::new(s.params, s.particles).unwrap()
}

fn loops(c: &mut Criterion) {
    let mut sim = setup();
    let mut g = c.benchmark_group("tank-3d-dx5mm");
    g.sample_size(20);
    g.bench_function("neighbour_search", |b| b.iter(|| sim.sort().unwrap()));
    g.bench_function("summation_density", |b| b.iter(|| sim.summation_density()));
    g.bench_function("forces", |b| b.iter(|| sim.compute_forces()));
    g.finish();
}

criterion_group!(benches, loops);
criterion_main!(benches);
