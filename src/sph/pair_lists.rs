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
//!
//! A particle's candidates are contiguous runs of sorted indices (a row of cells), so its
//! partners are stored as chunks of a first index and a 64-bit mask of which of the next 64
//! indices are partners: about 12 bytes per row of candidates instead of 4 bytes per partner
//! (a fluid particle in 3D lists about 38 partners from about 5 rows).

use crate::sph::neighbours::CellGrid;
use crate::sph::particles::Kind;
use nalgebra::SVector;
use rayon::prelude::*;

/// The pair lists of one slab of particles.
#[derive(Clone, Debug, Default)]
pub struct SlabList {
    /// first sorted index of the slab
    pub first: usize,
    /// `start[k]..start[k + 1]` are the chunks (entries of `base` and `mask`) of particle
    /// `first + k` (one more entry than the slab has particles)
    pub start: Vec<u32>,
    /// forward partners in chunks of up to 64 consecutive sorted indices: chunk c holds
    /// `base[c] + b` for every bit b set in `mask[c]` (a row of cells is one run of candidates,
    /// of which about one in six is a partner: 12 bytes a chunk instead of 4 a partner)
    pub base: Vec<u32>,
    /// see `base`
    pub mask: Vec<u64>,
    /// `image_start[k]..image_start[k + 1]` are the entries of `images` of particle `first + k`
    /// (empty when the run has no symmetry plane)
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
    pub fn particle(&self, k: usize) -> (usize, Partners<'_>, &[(u32, u8)]) {
        let (p0, p1) = (self.start[k] as usize, self.start[k + 1] as usize);
        let images: &[(u32, u8)] = if self.image_start.is_empty() {
            &[]
        } else {
            &self.images[self.image_start[k] as usize..self.image_start[k + 1] as usize]
        };
        let partners = Partners {
            base: &self.base[p0..p1],
            mask: &self.mask[p0..p1],
        };
        (self.first + k, partners, images)
    }
}

/// The forward partners of one particle, in increasing sorted index (chunks of a base index
/// and a 64-bit mask, see [`SlabList::base`]).
#[derive(Clone, Copy, Debug)]
pub struct Partners<'a> {
    base: &'a [u32],
    mask: &'a [u64],
}

impl<'a> Partners<'a> {
    /// Whether the particle has no partner.
    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.base.is_empty()
    }

    /// The chunks: (first index, mask of the partners among the 64 from it).
    #[inline(always)]
    pub fn chunks(&self) -> impl Iterator<Item = (u32, u64)> + 'a {
        self.base.iter().copied().zip(self.mask.iter().copied())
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
        let r2max = radius * radius;
        self.radius = radius;
        self.slabs.resize_with(n_slabs, SlabList::default);
        self.slabs.par_iter_mut().enumerate().for_each(|(s, list)| {
            let lo = grid.slab_start(s, radius);
            let hi = grid.slab_start(s + 1, radius);
            list.first = lo;
            list.start.clear();
            list.base.clear();
            list.mask.clear();
            list.image_start.clear();
            list.images.clear();
            list.start.reserve_exact(hi - lo + 1);
            if planes > 0 {
                list.image_start.reserve_exact(hi - lo + 1);
            }
            for i in lo..hi {
                list.start.push(list.base.len() as u32);
                if planes > 0 {
                    list.image_start.push(list.images.len() as u32);
                }
                grow_gently(&mut list.base);
                grow_gently(&mut list.mask);
                let fluid_i = kind[i] == Kind::Fluid;
                let xi = pos[i];
                if !fluid_i && !grid.any_cell_near(&xi, radius, |c| cell_has_fluid[c]) {
                    // no liquid within reach: a boundary particle has no pair to list
                    continue;
                }
                grid.for_each_forward_range(pos, i, radius, |start, end| {
                    push_near(list, pos, kind, &xi, fluid_i, r2max, start, end)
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
            list.start.push(list.base.len() as u32);
            if planes > 0 {
                list.image_start.push(list.images.len() as u32);
            }
            trim(&mut list.start);
            trim(&mut list.image_start);
            trim(&mut list.base);
            trim(&mut list.mask);
            trim(&mut list.images);
        });
    }

    /// Number of listed pairs (forward partners and images).
    pub fn len(&self) -> usize {
        self.slabs
            .iter()
            .map(|s| {
                s.mask
                    .iter()
                    .map(|m| m.count_ones() as usize)
                    .sum::<usize>()
                    + s.images.len()
            })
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
                4 * (s.start.capacity() + s.base.capacity() + s.image_start.capacity())
                    + 8 * (s.mask.capacity() + s.images.capacity())
            })
            .sum::<usize>()
            + self.slabs.capacity() * std::mem::size_of::<SlabList>()
    }
}

/// Append to `list` the candidates j in `start..end` closer to `xi` than sqrt(r2max) (and, for
/// a boundary particle i, only the fluid ones), in chunks of 64: the tests go into the chunk's
/// bit mask without a branch (a kept candidate is one in five or six, so a branch per
/// candidate mispredicts often; perf, 3D tank), and a chunk with no partner is not stored.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn push_near<const D: usize>(
    list: &mut SlabList,
    pos: &[SVector<f64, D>],
    kind: &[Kind],
    xi: &SVector<f64, D>,
    fluid_i: bool,
    r2max: f64,
    start: usize,
    end: usize,
) {
    let mut j0 = start;
    while j0 < end {
        let j1 = (j0 + 64).min(end);
        let mut mask = 0u64;
        // a fluid particle keeps every kind of partner: its loop skips the kind loads
        if fluid_i {
            for (b, xj) in pos[j0..j1].iter().enumerate() {
                mask |= (((xi - xj).norm_squared() < r2max) as u64) << b;
            }
        } else {
            for (b, (xj, kj)) in pos[j0..j1].iter().zip(&kind[j0..j1]).enumerate() {
                let keep = ((xi - xj).norm_squared() < r2max) & (*kj == Kind::Fluid);
                mask |= (keep as u64) << b;
            }
        }
        if mask != 0 {
            list.base.push(j0 as u32);
            list.mask.push(mask);
        }
        j0 = j1;
    }
}

/// Room (chunks) kept free before a particle's partners are listed: more than any particle
/// needs in the shipped cases (about 5 rows of candidates, 3 chunks a row at h = 1.73 dx in
/// 3D); a particle with more still gets them all (`push` grows the list as usual).
const ROOM: usize = 64;

/// Make room for one more particle's partners, growing by an eighth instead of doubling: the
/// lists are a large part of the memory of a run and `push`'s doubling left them up to half
/// empty (21.5 entries of capacity per particle for 14.8 listed on the 3D tank).
fn grow_gently<T>(v: &mut Vec<T>) {
    if v.capacity() - v.len() < ROOM {
        v.reserve_exact(v.len() / 8 + ROOM);
    }
}

/// After a build: give back capacity beyond a quarter more than the lists hold (a slab the
/// liquid has left), keeping a sixteenth of room so that the next builds rarely reallocate.
fn trim<T>(v: &mut Vec<T>) {
    let keep = v.len() + v.len() / 16 + ROOM;
    if v.capacity() > keep + v.len() / 4 {
        v.shrink_to(keep);
    }
}
