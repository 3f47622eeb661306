//! Particle storage: a struct of arrays, kept sorted by neighbour-search cell.

use nalgebra::SVector;

/// How a particle takes part in the physics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// Moving liquid.
    Fluid = 0,
    /// Fixed boundary particle (dynamic boundary condition, Crespo et al. 2007): fixed in the tank
    /// frame, density from the continuity equation, pressure from the equation of state.
    Fixed = 1,
    /// Monaghan (1994) repulsive particle: fixed, exerts only a short-range repulsion on fluid.
    Repulsive = 2,
}

/// Output group of a particle (the `id` field of VTK frames).
pub mod group {
    /// liquid
    pub const FLUID: u8 = 0;
    /// tank wall, floor and lid
    pub const WALL: u8 = 1;
    /// baffle
    pub const BAFFLE: u8 = 2;
    /// repulsive obstacle particles
    pub const OBSTACLE: u8 = 3;
    /// the first moving body (a gate): body k is group MOVING + k
    pub const MOVING: u8 = 4;
}

/// All particles of a run. Every array has the same length; index k is the same particle in each.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    /// position (m)
    pub pos: Vec<SVector<f64, D>>,
    /// velocity (m/s)
    pub vel: Vec<SVector<f64, D>>,
    /// density (kg/m^D)
    pub rho: Vec<f64>,
    /// mass (kg in 3D, kg/m in 2D)
    pub mass: Vec<f64>,
    /// physics kind
    pub kind: Vec<Kind>,
    /// output group (see [`group`])
    pub group: Vec<u8>,
    /// index in the order the particles were created (stable across the cell sort; used in
    /// messages and output)
    pub id: Vec<u32>,
}

impl<const D: usize> Particles<D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// No particles at all.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// Append one particle.
    pub fn push(
        &mut self,
        pos: SVector<f64, D>,
        vel: SVector<f64, D>,
        rho: f64,
        mass: f64,
        kind: Kind,
        group: u8,
    ) {
        self.id.push(self.pos.len() as u32);
        self.pos.push(pos);
        self.vel.push(vel);
        self.rho.push(rho);
        self.mass.push(mass);
        self.kind.push(kind);
        self.group.push(group);
    }
    /// Give back the capacity that growing by `push` left beyond the particles (up to half of
    /// each array; the cell sort swaps these arrays with scratch buffers of exactly the
    /// particle count, so without this the slack would wander between them).
    pub fn shrink_to_fit(&mut self) {
        self.pos.shrink_to_fit();
        self.vel.shrink_to_fit();
        self.rho.shrink_to_fit();
        self.mass.shrink_to_fit();
        self.kind.shrink_to_fit();
        self.group.shrink_to_fit();
        self.id.shrink_to_fit();
    }
    /// Number of particles of a kind.
    pub fn count(&self, kind: Kind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }
}

/// Reorder `v` by `perm` (`v'[k] = v[perm[k]]`) through a scratch buffer, without allocating once
/// `scratch` has grown to size.
pub fn apply_perm<T: Copy>(v: &mut Vec<T>, perm: &[u32], scratch: &mut Vec<T>) {
    scratch.clear();
    scratch.extend(perm.iter().map(|&k| v[k as usize]));
    std::mem::swap(v, scratch);
}
