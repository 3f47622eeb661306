//! Studies of the solver itself: benchmarks, convergence ladders, the stability matrix and the
//! validation against experiments.

pub mod bench;
pub mod convergence;
pub mod stability;
pub mod validation;
