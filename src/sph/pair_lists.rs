//! Verlet pair lists with a skin (Verlet 1967; the "neighbour list" of molecular dynamics, as
//! in Dominguez et al. 2011, Int. J. Numer. Meth. Fluids 67, for SPH).
//!
//! Right after the particles are sorted by cell, every particle's forward partners (sorted index
//! j > i) within `support + skin` are listed once, slab by slab, with the partners across each
//! symmetry plane (its mirror images). Pairs that can do nothing are left out: two boundary
//! particles (fixed or repulsive), and boundary particles with no liquid within reach. While no
//! particle has moved more than skin/2 since the lists were built, every pair closer than the
//! support is in the lists (two particles that were farther than support + skin apart cannot have
//! closed by more than the skin), so the force loop reads the lists instead of scanning cells
//! and the particles are re-sorted only when the lists are rebuilt. A pair's terms are summed in
//! the same order as the cell scan would visit it, so the results do not depend on the number of
//! threads.

use crate::sph::neighbours::CellGrid;
use crate::sph::particles::Kind;
use nalgebra::SVector;
use rayon::prelude::*;

/// The pair lists of one slab of particles.
#[derive(Clone, Debug, Default)]
pub struct SlabList {
    /// first sorted index of the slab
    pub first: usize,
    /// `start[k]..start[k + 1]` are the entries of `partners` of particle `first + k`
    /// (one more entry than the slab has particles)
    pub start: Vec<u32>,
    /// forward partners (sorted indices)
    pub partners: Vec<u32>,
    /// `image_start[k]..image_start[k + 1]` are the entries of `images` of particle `first + k`
    pub image_start: Vec<u32>,
    /// partners across a symmetry plane: (sorted index, plane index)
    pub images: Vec<(u32, u8)>,
}

impl SlabList {
    /// Number of particles of the slab.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Whether the slab holds no particle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Particle k of the slab: its sorted index, forward partners and symmetry images.
    #[inline(always)]
    pub fn particle(&self, k: usize) -> (usize, &[u32], &[(u32, u8)]) {
        let (p0, p1) = (self.start[k] as usize, self.start[k + 1] as usize);
        let (m0, m1) = (
            self.image_start[k] as usize,
            self.image_start[k + 1] as usize,
        );
        (self.first + k, &self.partners[p0..p1], &self.images[m0..m1])
    }
}

/// Pair lists of all slabs, with the buffers kept between builds (a rebuild allocates only
/// when a slab's lists grow beyond what they have held before).
#[derive(Clone, Debug, Default)]
pub struct PairLists {
    /// one list per slab of the grid, in slab order
    pub slabs: Vec<SlabList>,
    /// the list radius: kernel support + skin (m)
    pub radius: f64,
}

impl PairLists {
    /// Rebuild the lists of sorted particles `pos` (of kinds `kind`) on `grid`, just built for
    /// these positions, with list radius `radius`; `cell_has_fluid[c]` tells whether cell c holds
    /// a fluid particle; `mirror(k, x)` is the image of x across symmetry plane k of `planes`,
    /// or None when x is at least `radius` from it.
    #[allow(clippy::too_many_arguments)]
    pub fn build<const D: usize>(
        &mut self,
        grid: &CellGrid<D>,
        pos: &[SVector<f64, D>],
        kind: &[Kind],
        cell_has_fluid: &[bool],
        planes: usize,
        mirror: impl Fn(usize, &SVector<f64, D>) -> Option<SVector<f64, D>> + Sync,
        radius: f64,
    ) {
        let n_slabs = grid.slab_count(radius);
        self.radius = radius;
        self.slabs.resize_with(n_slabs, SlabList::default);
        self.slabs.par_iter_mut().enumerate().for_each(|(s, list)| {
            let lo = grid.slab_start(s, radius);
            let hi = grid.slab_start(s + 1, radius);
            list.first = lo;
            list.start.clear();
            list.partners.clear();
            list.image_start.clear();
            list.images.clear();
            for i in lo..hi {
                list.start.push(list.partners.len() as u32);
                list.image_start.push(list.images.len() as u32);
                let fluid_i = kind[i] == Kind::Fluid;
                let xi = pos[i];
                if !fluid_i && !grid.any_cell_near(&xi, radius, |c| cell_has_fluid[c]) {
                    // no liquid within reach: a boundary particle has no pair to list
                    continue;
                }
                grid.for_each_forward_neighbor(pos, i, radius, |j, _, _| {
                    if fluid_i || kind[j] == Kind::Fluid {
                        list.partners.push(j as u32);
                    }
                });
                for k in 0..planes {
                    let Some(xm) = mirror(k, &xi) else {
                        continue;
                    };
                    grid.for_each_neighbor(pos, &xm, radius, |j, _, _| {
                        if fluid_i || kind[j] == Kind::Fluid {
                            list.images.push((j as u32, k as u8));
                        }
                    });
                }
            }
            list.start.push(list.partners.len() as u32);
            list.image_start.push(list.images.len() as u32);
        });
    }

    /// Number of listed pairs (forward partners and images).
    pub fn len(&self) -> usize {
        self.slabs
            .iter()
            .map(|s| s.partners.len() + s.images.len())
            .sum()
    }

    /// Whether no pair is listed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Heap bytes of the lists.
    pub fn heap_bytes(&self) -> usize {
        self.slabs
            .iter()
            .map(|s| {
                4 * (s.start.capacity() + s.partners.capacity() + s.image_start.capacity())
                    + 8 * s.images.capacity()
            })
            .sum::<usize>()
            + self.slabs.capacity() * std::mem::size_of::<SlabList>()
    }
}
