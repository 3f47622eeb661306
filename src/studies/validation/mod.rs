//! `sloshing-opt validate`: validation against experiments and exact solutions, one module per
//! case: the dam break of Martin & Moyce (1952) in 2D and 3D ([`dambreak`]), the Rajagounder
//! sloshing tank against the exact steady tilt and the seed's numbers ([`sloshing`]), the dam
//! break over a ramp ([`ramp`]), the droplet into a pool ([`droplet`]) and the wall pressure of
//! a dam break against Buchner's measurement ([`pressure`]); [`common`] holds what
//! they share and [`summary`] the combined table. Each case compares the density/kernel pairs the
//! seed compared, with accuracy and wall time side by side.

pub mod common;
pub mod dambreak;
pub mod droplet;
pub mod pressure;
pub mod ramp;
pub mod sloshing;
pub mod summary;
