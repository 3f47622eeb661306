//! O(N) cell-list neighbour search.
//!
//! The domain's bounding box is cut into cubic cells of edge `cell_size` (the kernel support), the
//! particles are counting-sorted by cell (x fastest), and a query visits the 3^D cells around a
//! point. Cells adjacent in x are adjacent in memory, so a query reads 3^(D-1) contiguous runs of
//! particles. All buffers are kept between builds: a rebuild allocates nothing once the particle
//! count and the grid size have been seen.

use nalgebra::SVector;

/// Error raised when the particles spread over too many cells to index (a particle ran away).
#[derive(Debug, Clone, PartialEq)]
pub struct GridTooLarge {
    /// Number of cells the bounding box would need.
    pub cells: f64,
    /// Lower corner of the bounding box.
    pub min: Vec<f64>,
    /// Upper corner of the bounding box.
    pub max: Vec<f64>,
}

/// A cell grid over a particle set, with the permutation that sorts the particles by cell.
#[derive(Clone, Debug)]
pub struct CellGrid<const D: usize> {
    cell_size: f64,
    inv_cell: f64,
    origin: [f64; D],
    dims: [usize; D],
    /// `cell_start[c]..cell_start[c + 1]` are the (sorted) particles of cell c.
    cell_start: Vec<u32>,
    /// cell of each particle in the input order
    keys: Vec<u32>,
    /// `perm[k]` = input index of the k-th particle in sorted order
    perm: Vec<u32>,
}

impl<const D: usize> CellGrid<D> {
    /// An empty grid with the given cell size (m).
    pub fn new(cell_size: f64) -> Self {
        CellGrid {
            cell_size,
            inv_cell: 1.0 / cell_size,
            origin: [0.0; D],
            dims: [1; D],
            cell_start: Vec::new(),
            keys: Vec::new(),
            perm: Vec::new(),
        }
    }

    /// Cell edge (m).
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// Number of cells along each axis.
    pub fn dims(&self) -> [usize; D] {
        self.dims
    }

    /// The sorting permutation of the last build: `perm()[k]` is the input index of the particle
    /// that goes to position k.
    pub fn perm(&self) -> &[u32] {
        &self.perm
    }

    #[inline(always)]
    fn cell_coord(&self, x: &SVector<f64, D>, axis: usize) -> i64 {
        ((x[axis] - self.origin[axis]) * self.inv_cell).floor() as i64
    }

    /// Build the grid for `pos` and compute the permutation that sorts them by cell.
    /// After this call the caller must reorder its particle arrays with [`CellGrid::perm`] and
    /// then query with the reordered positions.
    pub fn build(&mut self, pos: &[SVector<f64, D>]) -> Result<(), GridTooLarge> {
        let n = pos.len();
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for p in pos {
            for a in 0..D {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if n == 0 {
            lo = [0.0; D];
            hi = [0.0; D];
        }
        let mut total = 1.0f64;
        for a in 0..D {
            let cells = ((hi[a] - lo[a]) * self.inv_cell).floor() + 1.0;
            total *= cells;
        }
        // a sane particle set never needs more cells than a few per particle
        let limit = (64.0 * n as f64).max(1.0e6);
        if !total.is_finite() || total > limit {
            return Err(GridTooLarge {
                cells: total,
                min: lo.to_vec(),
                max: hi.to_vec(),
            });
        }
        for a in 0..D {
            self.origin[a] = lo[a];
            self.dims[a] = (((hi[a] - lo[a]) * self.inv_cell).floor() as usize) + 1;
        }
        let ncell: usize = self.dims.iter().product();
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        self.keys.clear();
        self.keys.reserve(n);
        for p in pos {
            let mut key = 0usize;
            for a in (0..D).rev() {
                let c = (self.cell_coord(p, a).max(0) as usize).min(self.dims[a] - 1);
                key = key * self.dims[a] + c;
            }
            self.keys.push(key as u32);
            self.cell_start[key + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // counting sort (stable): reuse perm as output, cell_start shifted as write cursor
        self.perm.clear();
        self.perm.resize(n, 0);
        // write cursors: take a copy of the starts in place by walking keys
        // (cell_start[c] is advanced for each placement and restored afterwards)
        for (i, &k) in self.keys.iter().enumerate() {
            let slot = &mut self.cell_start[k as usize];
            self.perm[*slot as usize] = i as u32;
            *slot += 1;
        }
        // restore starts: after placement cell_start[c] equals the old cell_start[c + 1]
        for c in (1..=ncell).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
        Ok(())
    }

    /// Heap bytes of the grid's buffers.
    pub fn heap_bytes(&self) -> usize {
        4 * (self.cell_start.capacity() + self.keys.capacity() + self.perm.capacity())
    }

    /// Number of cells of the last build.
    pub fn cell_count(&self) -> usize {
        self.cell_start.len().saturating_sub(1)
    }

    /// Sorted particle indices of cell `c`.
    pub fn cell_range(&self, c: usize) -> std::ops::Range<usize> {
        self.cell_start[c] as usize..self.cell_start[c + 1] as usize
    }

    /// Whether any cell of the block of cells within `radius` of `x` satisfies `f(cell)`.
    #[inline]
    pub fn any_cell_near(
        &self,
        x: &SVector<f64, D>,
        radius: f64,
        f: impl Fn(usize) -> bool,
    ) -> bool {
        let reach = (radius * self.inv_cell).ceil() as i64;
        let mut lo = [0usize; D];
        let mut hi = [0usize; D];
        for a in 0..D {
            let c = self.cell_coord(x, a);
            if c + reach < 0 || c - reach >= self.dims[a] as i64 {
                return false;
            }
            lo[a] = (c - reach).max(0) as usize;
            hi[a] = ((c + reach).min(self.dims[a] as i64 - 1)) as usize;
        }
        let mut idx = lo;
        loop {
            let mut cell = 0usize;
            for a in (0..D).rev() {
                cell = cell * self.dims[a] + idx[a];
            }
            if f(cell) {
                return true;
            }
            let mut a = 0;
            loop {
                if a >= D {
                    return false;
                }
                idx[a] += 1;
                if idx[a] <= hi[a] {
                    break;
                }
                idx[a] = lo[a];
                a += 1;
            }
        }
    }

    /// Visit every particle j of the sorted set `pos` with |x - x_j| < `radius` (any radius; the
    /// grid's cell size is best between radius/2 and radius). `f(j, x - x_j, |x - x_j|^2)`.
    ///
    /// The cells within `radius` are visited as rows along x: a row whose y(-z) slab lies
    /// farther than `radius` is skipped, and each row is trimmed in x to the chord of the sphere,
    /// so with cells of half the radius about half the particles visited are neighbours.
    #[inline(always)]
    pub fn for_each_neighbor<F: FnMut(usize, SVector<f64, D>, f64)>(
        &self,
        pos: &[SVector<f64, D>],
        x: &SVector<f64, D>,
        radius: f64,
        mut f: F,
    ) {
        let r2max = radius * radius;
        let reach = (radius * self.inv_cell).ceil() as i64;
        let mut lo = [0usize; D];
        let mut hi = [0usize; D];
        for a in 0..D {
            let c = self.cell_coord(x, a);
            let l = c - reach;
            let u = c + reach;
            if u < 0 || l >= self.dims[a] as i64 {
                return;
            }
            lo[a] = l.max(0) as usize;
            hi[a] = (u.min(self.dims[a] as i64 - 1)) as usize;
        }
        let cs = self.cell_size;
        let mut idx = lo;
        loop {
            // squared distance from x to this row's slab in the axes other than x
            let mut d2 = 0.0;
            for a in 1..D {
                let c0 = self.origin[a] + idx[a] as f64 * cs;
                let d = if x[a] < c0 {
                    c0 - x[a]
                } else if x[a] > c0 + cs {
                    x[a] - c0 - cs
                } else {
                    0.0
                };
                d2 += d * d;
            }
            if d2 < r2max {
                let rx = (r2max - d2).sqrt() * (1.0 + 1e-12);
                let x0 = ((x[0] - rx - self.origin[0]) * self.inv_cell).floor() as i64;
                let x1 = ((x[0] + rx - self.origin[0]) * self.inv_cell).floor() as i64;
                let x0 = x0.max(lo[0] as i64) as usize;
                let x1 = x1.min(hi[0] as i64);
                if x1 >= x0 as i64 {
                    let mut base = 0usize;
                    for a in (1..D).rev() {
                        base = base * self.dims[a] + idx[a];
                    }
                    base *= self.dims[0];
                    let start = self.cell_start[base + x0] as usize;
                    let end = self.cell_start[base + x1 as usize + 1] as usize;
                    for (j, pj) in pos[start..end].iter().enumerate() {
                        let d = x - pj;
                        let r2 = d.norm_squared();
                        if r2 < r2max {
                            f(start + j, d, r2);
                        }
                    }
                }
            }
            // next row
            let mut a = 1;
            loop {
                if a >= D {
                    return;
                }
                idx[a] += 1;
                if idx[a] <= hi[a] {
                    break;
                }
                idx[a] = lo[a];
                a += 1;
            }
        }
    }
}

/// Reference O(N^2) search for tests: all pairs (i, j), i < j, with |x_i - x_j| < radius.
pub fn brute_force_pairs<const D: usize>(
    pos: &[SVector<f64, D>],
    radius: f64,
) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in (i + 1)..pos.len() {
            if (pos[i] - pos[j]).norm_squared() < radius * radius {
                out.push((i, j));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn grid_pairs<const D: usize>(
        pos: &[SVector<f64, D>],
        radius: f64,
        cell: f64,
    ) -> Vec<(usize, usize)> {
        let mut g = CellGrid::<D>::new(cell);
        g.build(pos).unwrap();
        let sorted: Vec<_> = g.perm().iter().map(|&k| pos[k as usize]).collect();
        let mut out = Vec::new();
        for (k, x) in sorted.iter().enumerate() {
            g.for_each_neighbor(&sorted, x, radius, |j, _, _| {
                let (a, b) = (g.perm()[k] as usize, g.perm()[j] as usize);
                if a < b {
                    out.push((a, b));
                }
            });
        }
        out.sort();
        out
    }

    fn random_cloud<const D: usize>(seed: u64, n: usize, radius: f64) -> Vec<SVector<f64, D>> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut pos: Vec<SVector<f64, D>> = (0..n)
            .map(|_| SVector::<f64, D>::from_fn(|_, _| rng.gen_range(-0.3..0.7)))
            .collect();
        // add partners at exactly radius (1 -/+ 1e-9) in random directions
        for i in 0..n / 4 {
            let mut dir = SVector::<f64, D>::from_fn(|_, _| rng.gen_range(-1.0..1.0));
            dir /= dir.norm();
            let f = if i % 2 == 0 { 1.0 - 1e-9 } else { 1.0 + 1e-9 };
            let p = pos[i] + dir * radius * f;
            pos.push(p);
        }
        pos
    }

    fn check<const D: usize>(seed: u64) {
        let radius = 0.05;
        let pos = random_cloud::<D>(seed, 1500, radius);
        let mut bf = brute_force_pairs(&pos, radius);
        bf.sort();
        // cells of the radius, of half the radius (the solver's choice) and of an odd fraction
        for cell in [radius, 0.5 * radius, 0.37 * radius] {
            let gp = grid_pairs(&pos, radius, cell);
            assert_eq!(gp.len(), bf.len(), "{D}D, cell {cell}: pair counts differ");
            assert_eq!(gp, bf, "{D}D, cell {cell}: pair sets differ");
        }
        let gp = grid_pairs(&pos, radius, 0.5 * radius);
        // the planted partners: inside at (1 - 1e-9), outside at (1 + 1e-9)
        let n0 = 1500;
        for i in 0..(pos.len() - n0) {
            let j = n0 + i;
            let found = gp.binary_search(&(i, j)).is_ok();
            assert_eq!(
                found,
                i % 2 == 0,
                "{D}D planted pair {i}-{j} at r/support - 1 = {:e}",
                (pos[i] - pos[j]).norm() / radius - 1.0
            );
        }
    }

    #[test]
    fn grid_matches_brute_force_2d() {
        for seed in 0..3 {
            check::<2>(seed);
        }
    }

    #[test]
    fn grid_matches_brute_force_3d() {
        for seed in 0..3 {
            check::<3>(seed);
        }
    }

    #[test]
    fn runaway_particle_is_reported() {
        let mut pos = vec![SVector::<f64, 3>::zeros(); 10];
        pos[3][0] = 1.0e9;
        let mut g = CellGrid::<3>::new(0.01);
        assert!(g.build(&pos).is_err());
    }
}
