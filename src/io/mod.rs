//! File formats and output helpers: input errors and TOML reading, atomic writes, CSV, SVG
//! charts, VTK.

pub mod atomic;
pub mod csv;
pub mod input;
pub mod plot;
pub mod vtk;
