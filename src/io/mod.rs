//! File formats and output helpers: input errors and TOML reading, atomic writes, CSV, SVG
//! charts and sketches, report statistics, VTK.

pub mod atomic;
pub mod csv;
pub mod input;
pub mod plot;
pub mod sketch;
pub mod stats;
pub mod vtk;
