//! The SPH solver: kernels, the equations, particle storage, the neighbour search, the time
//! integrator and the run loop. Nothing here reads or writes files.

pub mod equations;
pub mod kernel;
pub mod limits;
pub mod neighbours;
pub mod options;
pub mod pair_lists;
pub mod particles;
pub mod run;
pub mod sensor;
pub mod solver;
