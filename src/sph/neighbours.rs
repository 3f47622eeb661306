//! O(N) cell-list neighbour search.
//!
//! The domain's bounding box is cut into cubic cells of edge `cell_size` (the kernel support), the
//! particles are counting-sorted by cell, and a query visits the cells around a point. The cell
//! key orders the axes so that the axis with the most cells varies slowest (the "slab" axis,
//! see [`CellGrid::slab_start`]) and the first other axis fastest: cells adjacent along the
//! fastest axis are adjacent in memory, so a query reads 3^(D-1) contiguous runs of particles. All
//! buffers are kept between builds: a rebuild allocates nothing once the particle count and the
//! grid size have been seen.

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
    /// the axes in key order, fastest first: `axes[0]` runs along the rows, `axes[D - 1]` (the
    /// axis with the most cells) is the slab axis
    axes: [usize; D],
    /// key stride of each axis (1 for `axes[0]`)
    stride: [usize; D],
    /// extent (m) along each axis of what the slabs should divide best (the liquid), if known
    slab_hint: Option<[f64; D]>,
    /// `cell_start[c]..cell_start[c + 1]` are the (sorted) particles of cell c.
    cell_start: Vec<u32>,
    /// cell of each particle in the input order
    keys: Vec<u32>,
    /// `perm[k]` = input index of the k-th particle in sorted order
    perm: Vec<u32>,
    /// how far (m) any particle may have moved since the last build: queries widen the cells
    /// they visit by this much (the distance test stays exact), so the grid stays valid for
    /// positions that drifted after the sort (0 after every build)
    slack: f64,
}

impl<const D: usize> CellGrid<D> {
    /// An empty grid with the given cell size (m).
    pub fn new(cell_size: f64) -> Self {
        let mut axes = [0; D];
        let mut stride = [1; D];
        for a in 0..D {
            axes[a] = a;
            stride[a] = if a == 0 { 1 } else { stride[a - 1] };
        }
        CellGrid {
            cell_size,
            inv_cell: 1.0 / cell_size,
            origin: [0.0; D],
            dims: [1; D],
            axes,
            stride,
            slab_hint: None,
            cell_start: Vec::new(),
            keys: Vec::new(),
            perm: Vec::new(),
            slack: 0.0,
        }
    }

    /// Cell edge (m).
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// The centre of the grid's box (m).
    pub fn centre(&self) -> [f64; D] {
        std::array::from_fn(|a| self.origin[a] + 0.5 * self.dims[a] as f64 * self.cell_size)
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
        floor_i64((x[axis] - self.origin[axis]) * self.inv_cell)
    }

    /// Make the next builds choose as slab axis the one along which `extent` (m) is largest,
    /// rather than the one with most cells: the slabs are the units of parallel work of the
    /// force loop, so they should cut the liquid, not the empty tank, into many pieces.
    pub fn set_slab_hint(&mut self, extent: [f64; D]) {
        self.slab_hint = Some(extent);
    }

    /// Declare that no particle has moved more than `slack` m since the last build (see the
    /// field); the next build resets it to 0.
    pub fn set_slack(&mut self, slack: f64) {
        self.slack = slack;
    }

    /// The current slack (m).
    pub fn slack(&self) -> f64 {
        self.slack
    }

    /// Build the grid for `pos` and compute the permutation that sorts them by cell.
    /// After this call the caller must reorder its particle arrays with [`CellGrid::perm`] and
    /// then query with the reordered positions.
    pub fn build(&mut self, pos: &[SVector<f64, D>]) -> Result<(), GridTooLarge> {
        self.slack = 0.0;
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
        // the slab axis (slowest) is the one with most cells, or the largest hinted extent
        // (ties: the higher axis); the others follow in increasing order, the first fastest
        let weight: [f64; D] = match self.slab_hint {
            Some(e) => e,
            None => std::array::from_fn(|a| self.dims[a] as f64),
        };
        let mut slow = D - 1;
        for a in (0..D).rev() {
            if weight[a] > weight[slow] {
                slow = a;
            }
        }
        let mut k = 0;
        for a in 0..D {
            if a != slow {
                self.axes[k] = a;
                k += 1;
            }
        }
        self.axes[D - 1] = slow;
        let mut st = 1;
        for k in 0..D {
            self.stride[self.axes[k]] = st;
            st *= self.dims[self.axes[k]];
        }
        let ncell: usize = self.dims.iter().product();
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        self.keys.clear();
        self.keys.reserve(n);
        for p in pos {
            let key = self.key_of(p);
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

    /// The cell key of a point (clamped to the grid).
    #[inline(always)]
    fn key_of(&self, x: &SVector<f64, D>) -> usize {
        let mut key = 0usize;
        for a in 0..D {
            let c = (self.cell_coord(x, a).max(0) as usize).min(self.dims[a] - 1);
            key += c * self.stride[a];
        }
        key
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

    /// Cell layers per slab for a query radius: ceil(radius / cell size), so that a particle's
    /// neighbours within `radius` lie in its own slab or the two next to it.
    pub fn slab_layers(&self, radius: f64) -> usize {
        ((radius * self.inv_cell).ceil() as usize).max(1)
    }

    /// Number of slabs (groups of [`CellGrid::slab_layers`] cell layers across the slab axis).
    pub fn slab_count(&self, radius: f64) -> usize {
        self.dims[self.axes[D - 1]].div_ceil(self.slab_layers(radius))
    }

    /// First sorted particle index of slab `k` (k = slab_count gives the particle count). The
    /// particles of a slab are contiguous, slab after slab.
    pub fn slab_start(&self, k: usize, radius: f64) -> usize {
        let slow = self.axes[D - 1];
        let layer = (k * self.slab_layers(radius)).min(self.dims[slow]);
        self.cell_start[layer * self.stride[slow]] as usize
    }

    /// Whether any cell of the block of cells within `radius` of `x` satisfies `f(cell)`.
    #[inline]
    pub fn any_cell_near(
        &self,
        x: &SVector<f64, D>,
        radius: f64,
        f: impl Fn(usize) -> bool,
    ) -> bool {
        let reach = ceil_i64((radius + self.slack) * self.inv_cell);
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
            let cell: usize = idx.iter().zip(&self.stride).map(|(c, s)| c * s).sum();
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
    /// The cells within `radius` are visited as rows along the fastest axis: a row whose slab in
    /// the other axes lies farther than `radius` is skipped, and each row is trimmed to the chord
    /// of the sphere.
    #[inline(always)]
    pub fn for_each_neighbor<F: FnMut(usize, SVector<f64, D>, f64)>(
        &self,
        pos: &[SVector<f64, D>],
        x: &SVector<f64, D>,
        radius: f64,
        f: F,
    ) {
        self.rows(pos, x, radius, None, f)
    }

    /// Visit the neighbours j > i of the sorted particle i (|x_i - x_j| < `radius`): each pair
    /// once, from its lower index. Only the rows at or after i's own row are scanned, so this
    /// needs the positions of the last build (slack 0).
    #[inline(always)]
    pub fn for_each_forward_neighbor<F: FnMut(usize, SVector<f64, D>, f64)>(
        &self,
        pos: &[SVector<f64, D>],
        i: usize,
        radius: f64,
        f: F,
    ) {
        self.rows(pos, &pos[i], radius, Some(i), f)
    }

    /// The candidates of [`CellGrid::for_each_forward_neighbor`] as contiguous ranges of sorted
    /// indices, `g(start, end)`, in the order that visits them: every j > i closer than
    /// `radius` lies in one of them (the caller tests the distance).
    #[inline(always)]
    pub fn for_each_forward_range<G: FnMut(usize, usize)>(
        &self,
        pos: &[SVector<f64, D>],
        i: usize,
        radius: f64,
        g: G,
    ) {
        self.row_ranges(&pos[i], radius, Some(i), g)
    }

    #[inline(always)]
    fn rows<F: FnMut(usize, SVector<f64, D>, f64)>(
        &self,
        pos: &[SVector<f64, D>],
        x: &SVector<f64, D>,
        radius: f64,
        after: Option<usize>,
        mut f: F,
    ) {
        let r2max = radius * radius;
        self.row_ranges(x, radius, after, |start, end| {
            for (j, pj) in pos[start..end].iter().enumerate() {
                let d = x - pj;
                let r2 = d.norm_squared();
                if r2 < r2max {
                    f(start + j, d, r2);
                }
            }
        })
    }

    /// The rows of cells within `radius` of `x` (the part of each row within the sphere's
    /// chord), as ranges `g(start, end)` of sorted indices; with `after = Some(i)` only the
    /// rows at or after i's own row, and in i's row only the indices after i.
    #[inline(always)]
    fn row_ranges<G: FnMut(usize, usize)>(
        &self,
        x: &SVector<f64, D>,
        radius: f64,
        after: Option<usize>,
        mut g: G,
    ) {
        debug_assert!(after.is_none() || self.slack == 0.0);
        // the cells that can hold a particle within `radius` now
        let reach_r = radius + self.slack;
        let reach = ceil_i64(reach_r * self.inv_cell);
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
        let own_row = match after {
            Some(_) => self.key_of(x) - self.key_of(x) % self.dims[self.axes[0]],
            None => 0,
        };
        let ra = self.axes[0];
        let cs = self.cell_size;
        let mut idx = lo;
        if after.is_some() {
            // rows of lower slab-axis coordinate all come before i's row in key order
            let slow = self.axes[D - 1];
            idx[slow] = (self.cell_coord(x, slow).max(0) as usize).min(self.dims[slow] - 1);
        }
        loop {
            let mut base = 0usize;
            for k in 1..D {
                let a = self.axes[k];
                base += idx[a] * self.stride[a];
            }
            let skip_row = after.is_some() && base < own_row;
            // squared distance from x to this row's slab in the axes other than the row axis
            let mut d2 = 0.0;
            if !skip_row {
                for k in 1..D {
                    let a = self.axes[k];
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
            }
            if !skip_row && d2 < reach_r * reach_r {
                let rx = (reach_r * reach_r - d2).sqrt() * (1.0 + 1e-12);
                let x0 = floor_i64((x[ra] - rx - self.origin[ra]) * self.inv_cell);
                let x1 = floor_i64((x[ra] + rx - self.origin[ra]) * self.inv_cell);
                let x0 = x0.max(lo[ra] as i64) as usize;
                let x1 = x1.min(hi[ra] as i64);
                if x1 >= x0 as i64 {
                    let mut start = self.cell_start[base + x0] as usize;
                    let end = self.cell_start[base + x1 as usize + 1] as usize;
                    if let Some(i) = after {
                        if base == own_row {
                            start = start.max(i + 1);
                        }
                    }
                    if start < end {
                        g(start, end);
                    }
                }
            }
            // next row
            let mut k = 1;
            loop {
                if k >= D {
                    return;
                }
                let a = self.axes[k];
                idx[a] += 1;
                if idx[a] <= hi[a] {
                    break;
                }
                idx[a] = lo[a];
                k += 1;
            }
        }
    }
}

/// `v.floor() as i64` without a call: the portable x86-64 build has no rounding instruction
/// (SSE4.1), so `floor` is a libm call, 3 % of a step's time in the cell queries (perf, 3D
/// tank). Truncation towards zero, one down for a negative non-integer; the same value as
/// `v.floor() as i64` for every f64, NaN and the infinities included (saturating).
#[inline(always)]
pub fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t.saturating_sub((v < t as f64) as i64)
}

/// `v.ceil() as i64` without a call (see [`floor_i64`]).
#[inline(always)]
pub fn ceil_i64(v: f64) -> i64 {
    let t = v as i64;
    t.saturating_add((v > t as f64) as i64)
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

    #[test]
    fn floor_and_ceil_without_libm_equal_the_std_ones() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut vals = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_999,
            -2.000_000_001,
            1e18,
            -1e18,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::EPSILON,
            -f64::EPSILON,
            4503599627370495.5,
            -4503599627370495.5,
        ];
        for _ in 0..100_000 {
            let e: i32 = rng.random_range(-20..70);
            vals.push(rng.random_range(-1.0..1.0) * 2f64.powi(e));
        }
        for v in vals {
            assert_eq!(floor_i64(v), v.floor() as i64, "floor of {v:e}");
            assert_eq!(ceil_i64(v), v.ceil() as i64, "ceil of {v:e}");
        }
    }

    /// A grid built over `pos` and the positions in its sorted order.
    fn sorted_grid<const D: usize>(
        pos: &[SVector<f64, D>],
        cell: f64,
    ) -> (CellGrid<D>, Vec<SVector<f64, D>>) {
        let mut g = CellGrid::<D>::new(cell);
        g.build(pos).unwrap();
        let sorted = g.perm().iter().map(|&k| pos[k as usize]).collect();
        (g, sorted)
    }

    fn grid_pairs<const D: usize>(
        pos: &[SVector<f64, D>],
        radius: f64,
        cell: f64,
    ) -> Vec<(usize, usize)> {
        let (g, sorted) = sorted_grid(pos, cell);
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

    /// Pairs from the forward query, and a check that a forward neighbour lies in i's slab or
    /// the next.
    fn forward_pairs<const D: usize>(
        pos: &[SVector<f64, D>],
        radius: f64,
        cell: f64,
    ) -> Vec<(usize, usize)> {
        let (g, sorted) = sorted_grid(pos, cell);
        let ns = g.slab_count(radius);
        let slab_of = |k: usize| (0..ns).find(|&s| k < g.slab_start(s + 1, radius)).unwrap();
        assert_eq!(g.slab_start(0, radius), 0);
        assert_eq!(g.slab_start(ns, radius), pos.len());
        let mut out = Vec::new();
        for k in 0..sorted.len() {
            g.for_each_forward_neighbor(&sorted, k, radius, |j, d, r2| {
                assert!(j > k);
                assert!((d - (sorted[k] - sorted[j])).norm() == 0.0 && r2 < radius * radius);
                let (sk, sj) = (slab_of(k), slab_of(j));
                assert!(sj == sk || sj == sk + 1, "slabs {sk} -> {sj}");
                let (a, b) = (g.perm()[k] as usize, g.perm()[j] as usize);
                out.push((a.min(b), a.max(b)));
            });
        }
        out.sort();
        out
    }

    fn random_cloud<const D: usize>(seed: u64, n: usize, radius: f64) -> Vec<SVector<f64, D>> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut pos: Vec<SVector<f64, D>> = (0..n)
            .map(|_| {
                // stretch one axis so that the slab axis is not always the last
                SVector::<f64, D>::from_fn(|a, _| {
                    let stretch = if a as u64 == seed % D as u64 {
                        1.8
                    } else {
                        1.0
                    };
                    stretch * rng.random_range(-0.3..0.7)
                })
            })
            .collect();
        // add partners at exactly radius (1 -/+ 1e-9) in random directions
        for i in 0..n / 4 {
            let mut dir = SVector::<f64, D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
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
        for cell in [radius, 0.5 * radius] {
            let fp = forward_pairs(&pos, radius, cell);
            assert_eq!(fp, bf, "{D}D, cell {cell}: forward pair sets differ");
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
