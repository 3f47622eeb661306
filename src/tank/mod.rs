//! The tank application: design files, the tank-and-baffle generator, wall gauges and the
//! single-design evaluation that the search calls for every candidate.

pub mod design;
pub mod eval;
pub mod gauge;
pub mod generator;
pub mod loads;
pub mod sensors;
