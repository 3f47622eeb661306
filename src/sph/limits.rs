//! The size of a run before it starts: particles, time steps and memory, and the ceilings a run
//! must stay under. A run beyond them is refused as bad input (exit 2) with the figure and the
//! limit, before any particle is allocated or any step taken.
//!
//! | ceiling | value | override |
//! |---|---|---|
//! | particles | 5e7 ([`MAX_PARTICLES`]) | none: about 12 GB of particle data |
//! | estimated time steps | 1e7 ([`DEFAULT_MAX_STEPS`]) | `--max-steps N` of `eval`, `run`, `export` |
//!
//! The steps are estimated from the first time step, dt0 = C h / c0 (the CFL limit with the
//! liquid at rest): steps = end_time / dt0. Moving liquid shortens the step, so the estimate is
//! a lower bound. Memory: 250 bytes per particle (`sloshing-opt bench` measured 171-250).

use crate::sph::solver::SimParams;

/// The most particles a run may have.
pub const MAX_PARTICLES: usize = 50_000_000;

/// The default ceiling of estimated time steps.
pub const DEFAULT_MAX_STEPS: f64 = 1.0e7;

/// Bytes per particle of a run (particle arrays, scratch buffers, grid), an upper bound of
/// the bench figures.
pub const BYTES_PER_PARTICLE: f64 = 250.0;

/// What a run will cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// all particles (fluid and boundary)
    pub particles: usize,
    /// the first time step C h / c0 (s)
    pub dt0: f64,
    /// end_time / dt0
    pub steps: f64,
    /// particles x BYTES_PER_PARTICLE (bytes)
    pub bytes: f64,
}

impl Estimate {
    /// The estimate of a run of `particles` to `end_time` with these parameters.
    pub fn of<const D: usize>(particles: usize, params: &SimParams<D>, end_time: f64) -> Self {
        let dt0 = params.cfl * params.h / params.eos.c0;
        Estimate {
            particles,
            dt0,
            steps: end_time / dt0,
            bytes: particles as f64 * BYTES_PER_PARTICLE,
        }
    }

    /// One line for the user: particles, steps, memory.
    pub fn line(&self) -> String {
        format!(
            "{} particles, about {:.3e} time steps (dt0 = {:.2e} s), about {:.0} MB",
            self.particles,
            self.steps,
            self.dt0,
            self.bytes / 1e6
        )
    }

    /// Refuse a run above the ceiling of steps; the message names the figures and the limit.
    pub fn check_steps(&self, max_steps: f64, end_time: f64, c0: f64) -> Result<(), String> {
        if self.steps.is_finite() && self.steps <= max_steps {
            return Ok(());
        }
        Err(format!(
            "the run needs about {:.3e} time steps (end time {end_time} s / first step {:.3e} s, from c0 = {c0:.4e} m/s), above the ceiling of {max_steps:.0e} steps: shorten the end time, lower the acceleration or coarsen dx, or raise the ceiling with --max-steps",
            self.steps, self.dt0
        ))
    }
}

/// Refuse more than [`MAX_PARTICLES`] particles; the message names the count and the limit.
pub fn check_particles(count: f64) -> Result<(), String> {
    if count <= MAX_PARTICLES as f64 {
        return Ok(());
    }
    Err(format!(
        "{count:.3e} particles (about {:.0} GB) is more than the limit of {MAX_PARTICLES:.0e}: coarsen dx or shrink the geometry",
        count * BYTES_PER_PARTICLE / 1e9
    ))
}
