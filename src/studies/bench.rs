//! `sloshing-opt bench`: fixed cases run for a fixed number of steps after a warm-up, reporting
//! particles, mean neighbours, particle-steps and interactions per second, the time per step split
//! by phase, and memory per particle.

use crate::scene::{BoxSource, Role, Scene, SceneBody, SceneOutput};
use crate::sph::particles::Kind;
use crate::sph::particles::Particles;
use crate::sph::solver::{Precision, SimParams, Simulation, StepTimings};
use crate::tank::design::Design;
use crate::tank::generator::generate;
use serde::Serialize;
use std::time::Instant;

/// The benchmark cases.
pub const CASES: [&str; 5] = [
    "tank-3d",
    "tank-3d-2x",
    "tank-3d-4x",
    "tank-2d",
    "dambreak-3d-dsph",
];

/// Extra cases for the cost-per-particle scaling, run only by name: the 3D tank at about 10,000
/// and about 1,000,000 particles.
pub const SCALING_CASES: [&str; 2] = ["tank-3d-10k", "tank-3d-1m"];

/// One result row.
#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    /// case name
    pub case: String,
    /// dimension
    pub dim: usize,
    /// all particles (fluid and boundary)
    pub particles: usize,
    /// fluid particles
    pub fluid_particles: usize,
    /// mean neighbours of a fluid particle
    pub neighbours_mean: f64,
    /// particles x steps / second
    pub particle_steps_per_second: f64,
    /// fluid particles x mean neighbours x steps / second
    pub interactions_per_second: f64,
    /// heap bytes of the solver state per particle
    pub bytes_per_particle: f64,
    /// worker threads
    pub threads: usize,
    /// timed steps
    pub steps: usize,
    /// seconds per step
    pub seconds_per_step: f64,
    /// seconds per step by phase
    pub phases_per_step: StepTimings,
    /// seconds of one re-sort with its rebuild of the grid and the pair lists (what a run pays
    /// every time a particle may have moved half the skin; the timed steps above reuse the
    /// lists), the mean of `steps / 4` (at least 3) rebuilds on the state after the timed steps
    pub rebuild_seconds: f64,
}

const TANK: &str = include_str!("../../designs/rajagounder-no-baffle.toml");

fn tank_case<const D: usize>(dx: f64) -> Result<(SimParams<D>, Particles<D>), String> {
    let mut d = Design::from_toml(TANK, "rajagounder-no-baffle.toml").map_err(|e| e.to_string())?;
    d.resolution.dx = dx;
    d.resolution.dim = D;
    // DBC walls, as every committed bench figure since session 2 (results/bench): the force
    // loop's cost, comparable across sessions; mDBC's ghost pass is measured by `eval`
    d.solver.boundary = crate::sph::options::BoundaryMethod::FixedParticles;
    let s = generate::<D>(&d).map_err(|e| e.to_string())?;
    Ok((s.params, s.particles))
}

/// The DualSPHysics 01_DamBreak case: tank 1.6 x 0.67 x 0.4 m, water column 0.4 x 0.67 x 0.3 m
/// at the left wall, obstacle 0.12 x 0.12 x 0.45 m at x = 0.9, y = 0.24 m, dx = 8.5 mm,
/// h = 1.73 dx (DualSPHysics coefh = 1: h = sqrt(3) dp), cubic spline, one boundary layer.
fn dambreak_case() -> Result<(SimParams<3>, Particles<3>), String> {
    let dx = 0.0085;
    let b = |kind, min: [f64; 3], max: [f64; 3]| BoxSource {
        kind,
        min: min.to_vec(),
        max: max.to_vec(),
        velocity: None,
        motion: None,
        // as the measured runs were made (the speed comparison does not depend on it)
        hydrostatic: false,
    };
    let (l, w, h) = (1.6, 0.67, 0.4);
    let solver = crate::sph::options::SolverOptions {
        h_ratio: 1.73,
        // as the measured runs were made: mixed, as DualSPHysics computes in f32 (a scene
        // would take f64; `--precision f64` times that)
        precision: Some(crate::sph::solver::Precision::Mixed),
        ..Default::default()
    };
    let scene = Scene {
        name: "dambreak-3d-dsph".into(),
        dim: 3,
        dx,
        end_time: 1.0,
        expected_speed: None,
        body: SceneBody::default(),
        solver,
        kfile: vec![],
        balls: vec![],
        lines: vec![],
        boxes: vec![
            b(Role::Fluid, [0.0, 0.0, 0.0], [0.4, w, 0.3]),
            b(Role::Fixed, [-dx, -dx, -dx], [l + dx, w + dx, 0.0]),
            b(Role::Fixed, [-dx, -dx, 0.0], [0.0, w + dx, h]),
            b(Role::Fixed, [l, -dx, 0.0], [l + dx, w + dx, h]),
            b(Role::Fixed, [0.0, -dx, 0.0], [l, 0.0, h]),
            b(Role::Fixed, [0.0, w, 0.0], [l, w + dx, h]),
            b(Role::Fixed, [0.9, 0.24, 0.0], [1.02, 0.36, 0.45]),
        ],
        wall: vec![],
        symmetry: vec![],
        domain: None,
        probe: vec![],
        sensor: vec![],
        output: SceneOutput::default(),
    };
    // the obstacle box overlaps nothing else: it stands inside the tank, away from the column
    let p = scene
        .prepare::<3>(std::path::Path::new("."))
        .map_err(|e| e.to_string())?;
    Ok((p.params, p.particles))
}

fn run<const D: usize>(
    case: &str,
    params: SimParams<D>,
    particles: Particles<D>,
    steps: usize,
    threads: usize,
) -> Result<BenchResult, String> {
    let n = particles.len();
    let nf = particles.count(Kind::Fluid);
    let mut sim = Simulation::new(params, particles).map_err(|e| e.to_string())?;
    for _ in 0..5 {
        sim.step().map_err(|e| e.to_string())?;
    }
    sim.timings = StepTimings::default();
    let t0 = Instant::now();
    for _ in 0..steps {
        sim.step().map_err(|e| e.to_string())?;
    }
    let el = t0.elapsed().as_secs_f64();
    let rebuilds = (steps / 4).max(3);
    let t1 = Instant::now();
    for _ in 0..rebuilds {
        sim.sort().map_err(|e| e.to_string())?;
    }
    let rebuild_seconds = t1.elapsed().as_secs_f64() / rebuilds as f64;
    let nb = sim.mean_neighbours();
    let k = steps as f64;
    let tm = sim.timings;
    Ok(BenchResult {
        case: case.into(),
        dim: D,
        particles: n,
        fluid_particles: nf,
        neighbours_mean: nb,
        particle_steps_per_second: n as f64 * k / el,
        interactions_per_second: nf as f64 * nb * k / el,
        bytes_per_particle: sim.heap_bytes() as f64 / n as f64,
        threads,
        steps,
        seconds_per_step: el / k,
        phases_per_step: StepTimings {
            neighbour_search: tm.neighbour_search / k,
            density: tm.density / k,
            forces: tm.forces / k,
            integration: tm.integration / k,
        },
        rebuild_seconds,
    })
}

/// Run one case for `steps` timed steps.
pub fn bench_case(
    case: &str,
    steps: usize,
    precision: Option<Precision>,
) -> Result<BenchResult, String> {
    let threads = rayon::current_num_threads();
    let go = |mut p: SimParams<3>, q| {
        if let Some(pr) = precision {
            p.precision = pr;
        }
        run(case, p, q, steps, threads)
    };
    // the seed's resolution dx = 5 mm; 2x and 4x the particle count shrink dx by 2^(1/3), 4^(1/3)
    match case {
        "tank-3d" => tank_case::<3>(0.005).and_then(|(p, q)| go(p, q)),
        "tank-3d-2x" => tank_case::<3>(0.005 / 2f64.cbrt()).and_then(|(p, q)| go(p, q)),
        "tank-3d-4x" => tank_case::<3>(0.005 / 4f64.cbrt()).and_then(|(p, q)| go(p, q)),
        // particle counts scale about as dx^-3 (86,280 at 5 mm, walls included)
        "tank-3d-10k" => tank_case::<3>(0.0125).and_then(|(p, q)| go(p, q)),
        "tank-3d-1m" => tank_case::<3>(0.0019).and_then(|(p, q)| go(p, q)),
        "tank-2d" => tank_case::<2>(0.0025).and_then(|(mut p, q)| {
            if let Some(pr) = precision {
                p.precision = pr;
            }
            run(case, p, q, steps, threads)
        }),
        "dambreak-3d-dsph" => dambreak_case().and_then(|(p, q)| go(p, q)),
        _ => Err(format!(
            "unknown case {case}: use one of {}, {}",
            CASES.join(", "),
            SCALING_CASES.join(", ")
        )),
    }
}
