//! The slab-parallel force loop over the pair lists, in f64 or in mixed precision.
//!
//! Each pair is evaluated once, by its lower (sorted) index, and added to both particles.
//! Particles are sorted by cell with the slab axis slowest, and a slab (cell layers one list
//! radius thick) only has partners in itself and the next slab; so the even slabs, each writing
//! to itself and the next one, run in parallel, then the odd ones. No two threads write the
//! same particle, and each particle's sum is taken in the same order whatever the number of
//! threads. Symmetry images are gathered by each particle for itself, in f64.
//!
//! Both loops compute the pairs with the same equations ([`super::pair::lanes`]): the f64 loop
//! one pair at a time, the mixed loop eight at a time in f32 lanes, reading a packed f32 copy
//! of the state (positions relative to the grid's centre, 16 bytes; velocity, density
//! deviation, 1/rho, p/rho^2, mass and kind, 32 bytes) and adding into f32 accumulators that
//! are turned into the f64 accelerations at the end.

use super::pair::Lanes;
use super::pair::{lanes, LaneIn, PairConsts, PairTerms, Partner};
use super::Plane;
use crate::sph::kernel::Shape;
use crate::sph::pair_lists::PairLists;
use nalgebra::SVector;

/// Pairs at a time in the mixed-precision loop: eight f32 lanes (`wide::f32x8`, two 4-wide
/// SSE vectors in the portable build). Fixed, not taken from the machine, so that a run gives
/// the same results on every x86-64 CPU.
pub(super) const MIXED_LANES: usize = 8;

/// What one slab task writes: the particles from some index on.
pub(super) trait SlabOut: Send + Sized {
    /// The first `at` particles and the rest.
    fn split_at(self, at: usize) -> (Self, Self);
}

impl<A: Send, B: Send> SlabOut for (&mut [A], &mut [B]) {
    fn split_at(self, at: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at_mut(at);
        let (d0, d1) = self.1.split_at_mut(at);
        ((a0, d0), (a1, d1))
    }
}

impl SlabOut for &mut [[f32; 4]] {
    fn split_at(self, at: usize) -> (Self, Self) {
        self.split_at_mut(at)
    }
}

/// A force loop over the slabs of the pair lists.
pub(super) trait SlabLoop: Sync {
    /// What a slab task writes to.
    type Out<'o>: SlabOut;
    /// The pair lists.
    fn lists(&self) -> &PairLists;
    /// The pairs of slab `s`, written to `out` (particles from index `base` on).
    fn slab(&self, s: usize, out: Self::Out<'_>, base: usize);
}

/// The two phases of the slab loop over `lists`: (phase, number of tasks, first particle of
/// the phase). Task t of a phase handles slab phase + 2t and writes to it and the next one;
/// the even slabs run in parallel, then the odd ones.
pub(super) fn phases(lists: &PairLists) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
    (0..2).filter_map(move |phase| {
        let tasks = lists.slabs.len().saturating_sub(phase).div_ceil(2);
        (tasks > 0).then(|| (phase, tasks, lists.slabs[phase].first))
    })
}

/// Both phases of a slab loop whose tasks write two per-particle arrays `a` and `b` (the
/// whole particle range; each phase gets them from its first particle on).
pub(super) fn run_phases<A: Send, B: Send, Lp>(lp: &Lp, a: &mut [A], b: &mut [B])
where
    Lp: for<'o> SlabLoop<Out<'o> = (&'o mut [A], &'o mut [B])>,
{
    for (phase, tasks, first) in phases(lp.lists()) {
        run_tasks(
            lp,
            phase,
            0,
            tasks,
            (&mut a[first..], &mut b[first..]),
            first,
        );
    }
}

/// Slab tasks t0..t1 of a phase (task t is slab phase + 2t); `out` holds the particles from
/// index `base` to the end of the last task's slab pair.
pub(super) fn run_tasks<Lp: SlabLoop>(
    lp: &Lp,
    phase: usize,
    t0: usize,
    t1: usize,
    out: Lp::Out<'_>,
    base: usize,
) {
    if t1 - t0 == 1 {
        lp.slab(phase + 2 * t0, out, base);
        return;
    }
    let mid = (t0 + t1) / 2;
    let split = lp.lists().slabs[phase + 2 * mid].first - base;
    let (left, right) = out.split_at(split);
    rayon::join(
        || run_tasks(lp, phase, t0, mid, left, base),
        || run_tasks(lp, phase, mid, t1, right, base + split),
    );
}

/// The f64 force loop: one pair at a time, into the f64 accelerations and density rates.
pub(super) struct F64Loop<'a, 'b, S: Shape, const D: usize> {
    pub(super) pairs: &'a PairTerms<'b, S, D>,
    pub(super) lists: &'a PairLists,
    pub(super) pos: &'a [SVector<f64, D>],
    pub(super) sym: &'a [Plane<D>],
    /// squared kernel support (m^2)
    pub(super) support2: f64,
    /// whether repulsive particles take part (their pairs go through [`PairTerms::pair`])
    pub(super) repulsive: bool,
}

impl<S: Shape, const D: usize> SlabLoop for F64Loop<'_, '_, S, D> {
    type Out<'o> = (&'o mut [SVector<f64, D>], &'o mut [f64]);

    fn lists(&self) -> &PairLists {
        self.lists
    }

    /// The particles of slab `s`: their listed forward pairs closer than the support (added to
    /// both sides; the partners lie in slab s or s + 1, inside `out`, which starts at particle
    /// `base`) and their symmetry images (added to themselves).
    fn slab(&self, s: usize, out: Self::Out<'_>, base: usize) {
        let (acc, drho) = out;
        let pairs = self.pairs;
        let list = &self.lists.slabs[s];
        let support2 = self.support2;
        for k in 0..list.len() {
            let (i, partners, imgs) = list.particle(k);
            if partners.is_empty() && imgs.is_empty() {
                continue;
            }
            let xi = self.pos[i];
            let me = pairs.particle(i, pairs.vel[i]);
            let mut a = SVector::<f64, D>::zeros();
            let mut d = 0.0;
            for (b, mut bits) in partners.chunks() {
                while bits != 0 {
                    let j = (b + bits.trailing_zeros()) as usize;
                    bits &= bits - 1;
                    let rij = xi - self.pos[j];
                    let r2 = rij.norm_squared();
                    if r2 >= support2 {
                        continue;
                    }
                    let other = pairs.particle(j, pairs.vel[j]);
                    if self.repulsive {
                        if let Some(o) = pairs.pair(&me, &other, &rij, r2) {
                            a += o.a_i;
                            d += o.d_i;
                            acc[j - base] += o.a_j;
                            drho[j - base] += o.d_j;
                        }
                        continue;
                    }
                    // a pair that does nothing (r = 0) adds zeros
                    let inp = LaneIn {
                        r: rij.into(),
                        p: other.p,
                        lin: pairs.linear_part(&me, &other, &rij),
                    };
                    let o = lanes::<f64, S, D>(&pairs.consts, &me.p, &inp);
                    a += SVector::from(o.a_i);
                    d += o.d_i;
                    acc[j - base] += SVector::from(o.a_j);
                    drho[j - base] += o.d_j;
                }
            }
            let (a, d) = images(pairs, imgs, self.sym, self.pos, i, support2, (a, d));
            acc[i - base] += a;
            drho[i - base] += d;
        }
    }
}

/// Particle i's sums `(a, d)` with what its symmetry images `images` add to them (f64).
#[inline(always)]
fn images<S: Shape, const D: usize>(
    pairs: &PairTerms<'_, S, D>,
    images: &[(u32, u8)],
    sym: &[Plane<D>],
    pos: &[SVector<f64, D>],
    i: usize,
    support2: f64,
    sums: (SVector<f64, D>, f64),
) -> (SVector<f64, D>, f64) {
    let (mut a, mut d) = sums;
    if images.is_empty() {
        return (a, d);
    }
    let xi = pos[i];
    let me = pairs.particle(i, pairs.vel[i]);
    for &(j, plane) in images {
        let (j, plane) = (j as usize, &sym[plane as usize]);
        let rij = plane.mirror_vector(&(plane.mirror_point(&xi) - pos[j]));
        let r2 = rij.norm_squared();
        if r2 >= support2 {
            continue;
        }
        let mut other = pairs.particle(j, plane.mirror_vector(&pairs.vel[j]));
        other.grad = plane.mirror_vector(&other.grad);
        if let Some(o) = pairs.pair(&me, &other, &rij, r2) {
            a += o.a_i;
            d += o.d_i;
        }
    }
    (a, d)
}

/// The mixed-precision force loop: eight pairs of a particle at a time in f32 lanes, from the
/// packed f32 state, into f32 accumulators ([a_x, a_y, (a_z,) .., drho/dt] per particle, the
/// density rate in the last entry).
pub(super) struct MixedLoop<'a, 'b, S: Shape, const D: usize> {
    /// the f64 pair terms, for the symmetry images
    pub(super) pairs: &'a PairTerms<'b, S, D>,
    pub(super) consts: PairConsts<Lanes, D>,
    /// positions relative to the grid's centre
    pub(super) pos32: &'a [[f32; 4]],
    pub(super) packed: &'a [Partner<f32, D>],
    pub(super) lists: &'a PairLists,
    pub(super) pos: &'a [SVector<f64, D>],
    pub(super) sym: &'a [Plane<D>],
    /// squared kernel support (m^2)
    pub(super) support2: f64,
}

impl<S: Shape, const D: usize> SlabLoop for MixedLoop<'_, '_, S, D> {
    type Out<'o> = &'o mut [[f32; 4]];

    fn lists(&self) -> &PairLists {
        self.lists
    }

    fn slab(&self, s: usize, out: Self::Out<'_>, base: usize) {
        mixed_slab(self, s, out, base)
    }
}

/// One slab of the mixed loop, compiled for the baseline x86-64 and for AVX2 (chosen at run
/// time; no `target-cpu` setting needed; the AVX2 build gains the three-operand encoding, the
/// lanes stay 4-wide vectors as `wide` chose them at compile time). Rust does not fuse
/// multiplies and adds by itself, so both builds give the same results to the bit.
#[multiversion::multiversion(targets("x86_64+avx+avx2+fma"))]
fn mixed_slab<S: Shape, const D: usize>(
    lp: &MixedLoop<'_, '_, S, D>,
    s: usize,
    out: &mut [[f32; 4]],
    base: usize,
) {
    lp.slab_lanes(s, out, base)
}

impl<S: Shape, const D: usize> MixedLoop<'_, '_, S, D> {
    /// The particles of slab `s`: their listed partners within the support, eight at a time
    /// in the lanes, and their images in f64. The partners are first sifted by distance
    /// (without a branch: about a quarter of the listed partners lie in the skin, in no
    /// predictable order), then gathered eight at a time straight into SIMD registers. A
    /// particle's own sum is kept per lane and the lanes are added in order at its end, so the
    /// result depends neither on the thread count nor on the instruction set.
    #[inline(always)]
    fn slab_lanes(&self, s: usize, out: &mut [[f32; 4]], base: usize) {
        const L: usize = MIXED_LANES;
        const BLOCK: usize = 64;
        let list = &self.lists.slabs[s];
        let support2 = self.support2 as f32;
        let mut buf = [0u32; BLOCK + L];
        for k in 0..list.len() {
            let (i, partners, imgs) = list.particle(k);
            if partners.is_empty() && imgs.is_empty() {
                continue;
            }
            let xi = self.pos32[i];
            let me = self.packed[i].splat();
            let mut own = ([Lanes::ZERO; D], Lanes::ZERO);
            // buf[..m]: partners within the support not yet computed (fewer than L between
            // blocks)
            let mut m = 0;
            for (b, mut bits) in partners.chunks() {
                while bits != 0 {
                    let j = b + bits.trailing_zeros();
                    bits &= bits - 1;
                    let xj = &self.pos32[j as usize];
                    let mut r2 = 0f32;
                    for a in 0..D {
                        let d = xi[a] - xj[a];
                        r2 = if a == 0 { d * d } else { r2 + d * d };
                    }
                    buf[m] = j;
                    m += (r2 < support2) as usize;
                }
                let full = m - m % L;
                for c in (0..full).step_by(L) {
                    let js: [u32; L] = std::array::from_fn(|l| buf[c + l]);
                    self.flush(&me, &xi, &js, L, &mut own, out, base);
                }
                buf.copy_within(full..m, 0);
                m -= full;
            }
            if m > 0 {
                // the empty lanes hold particle i itself: r = 0, which computes to nothing
                let js: [u32; L] = std::array::from_fn(|l| if l < m { buf[l] } else { i as u32 });
                self.flush(&me, &xi, &js, m, &mut own, out, base);
            }
            let (ai, di) = images(
                self.pairs,
                imgs,
                self.sym,
                self.pos,
                i,
                self.support2,
                (SVector::zeros(), 0.0),
            );
            let o = &mut out[i - base];
            for c in 0..D {
                o[c] += lane_sum(own.0[c]) + ai[c] as f32;
            }
            o[3] += lane_sum(own.1) + di as f32;
        }
    }

    /// The partners `js` of particle i (at `xi`), one per lane.
    #[inline(always)]
    fn gather(&self, xi: &[f32; 4], js: &[u32; MIXED_LANES]) -> LaneIn<Lanes, D> {
        let x: [&[f32; 4]; MIXED_LANES] = std::array::from_fn(|l| &self.pos32[js[l] as usize]);
        let p: [&Partner<f32, D>; MIXED_LANES] =
            std::array::from_fn(|l| &self.packed[js[l] as usize]);
        // one field of the eight partners as a vector
        macro_rules! lanes {
            ($l:ident => $e:expr) => {
                Lanes::from(std::array::from_fn::<f32, MIXED_LANES, _>(|$l| $e))
            };
        }
        LaneIn {
            r: std::array::from_fn(|a| Lanes::splat(xi[a]) - lanes!(l => x[l][a])),
            p: Partner {
                v: std::array::from_fn(|a| lanes!(l => p[l].v[a])),
                rho: lanes!(l => p[l].rho),
                inv_rho: lanes!(l => p[l].inv_rho),
                pr2: lanes!(l => p[l].pr2),
                mass: lanes!(l => p[l].mass),
                fluid: lanes!(l => p[l].fluid),
            },
            lin: Lanes::ZERO,
        }
    }

    /// The pairs of particle `me` (at `xi`) with partners `js`, of which the first `n` are
    /// real: added to the particle's lane sums `own` and to the partners' accumulators in
    /// `out` (particles from index `base` on).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn flush(
        &self,
        me: &Partner<Lanes, D>,
        xi: &[f32; 4],
        js: &[u32; MIXED_LANES],
        n: usize,
        own: &mut ([Lanes; D], Lanes),
        out: &mut [[f32; 4]],
        base: usize,
    ) {
        let o = lanes::<Lanes, S, D>(&self.consts, me, &self.gather(xi, js));
        for a in 0..D {
            own.0[a] += o.a_i[a];
        }
        own.1 += o.d_i;
        let a_j = o.a_j.map(Lanes::to_array);
        let d_j = o.d_j.to_array();
        for (l, &j) in js[..n].iter().enumerate() {
            let t = &mut out[j as usize - base];
            for a in 0..D {
                t[a] += a_j[a][l];
            }
            t[3] += d_j[l];
        }
    }
}

/// The lanes of `x` added in lane order.
#[inline(always)]
fn lane_sum(x: Lanes) -> f32 {
    let a = x.to_array();
    let mut s = a[0];
    for v in &a[1..] {
        s += v;
    }
    s
}
