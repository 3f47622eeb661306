//! sloshing-opt: baffle design for partly filled tanks with a weakly-compressible SPH solver.
//!
//! The binary is a thin layer over this library ([`cli`]); every command is callable from tests.
//! Data flows one way through the layers (no module imports one above it):
//!
//! ```text
//! io (input errors, atomic files, csv, plots, vtk)   sph (kernels, equations, particles,
//!        ^                                              neighbours, solver, the run loop)
//!        |                                                  ^
//!  tank: design file -> generator (particles + SimParams) -> run loop -> gauges -> metrics (eval)
//!  scene: scene file / LS-DYNA keyword file -> particles + SimParams -> run loop -> probes
//!  search: search file -> candidate designs -> tank::eval -> objective, cache, Pareto, report
//!  studies: bench, convergence, stability, validation (use tank, scene and sph)
//!  cli: clap commands over all of the above
//! ```
//!
//! `docs/architecture.md` has the picture with every file.

#![warn(missing_docs)]

pub mod cli;
pub mod io;
pub mod scene;
pub mod search;
pub mod sph;
pub mod studies;
pub mod tank;
