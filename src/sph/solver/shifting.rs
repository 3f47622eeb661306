//! Particle shifting (`[solver] shifting = A`): Lind et al.'s (2012, J. Comput. Phys. 231,
//! 1499) Fickian shift with Skillen et al.'s (2013) diffusivity, as DualSPHysics computes it.
//!
//! Each step a liquid particle moves, besides v dt, by delta r_i = -A h |v_i| dt grad C_i
//! ([`equations::fickian_shift`]), C_i = sum_j V_j W_ij the particle concentration over the
//! liquid and the fixed wall particles (so that a particle next to a wall of particles is not
//! pulled into it), V_j = m_j/rho_j, and their symmetry images. Particles at or next to the free
//! surface, where the support is cut and grad C points into the liquid, are not shifted: those
//! whose position divergence div r_i = -sum_j V_j r_ij . grad_i W_ij (D in the bulk) falls
//! below DualSPHysics's threshold, and the shift fades in linearly above it
//! ([`equations::shifting_surface_factor`]); no shift is longer than 0.1 dx a step. Repulsive particles and
//! reflective planes do not count (a particle next to a reflective plane has a cut support and
//! a divergence near D/2, so it is not shifted). The hydrodynamic variables are not corrected
//! for the shift (Lind's Taylor correction), as in DualSPHysics: the shift is a small fraction
//! of the step's advection.
//!
//! grad C and div r are one pass over the force loop's pair lists at the positions the forces
//! are computed at (the end of the step); the next step's drift applies the shift.

use super::slabs::{run_phases, SlabLoop};
use super::Simulation;
use crate::sph::equations;
use crate::sph::kernel::{Kernel, Shape};
use crate::sph::pair_lists::PairLists;
use crate::sph::particles::Kind;
use nalgebra::SVector;
use rayon::prelude::*;

/// Whether particle kind `k` takes part in the concentration (the liquid and fixed walls).
#[inline(always)]
fn counts(k: Kind) -> bool {
    k != Kind::Repulsive
}

/// The sums grad C_i = sum_j V_j grad_i W_ij and div r_i = -sum_j V_j r_ij . grad_i W_ij of the
/// liquid particles over the listed pairs, each pair once and added to both particles (the
/// slab order of the force loop, so the sums do not depend on the number of threads), the
/// symmetry images to their own particle.
struct ShiftLoop<'a, S: Shape, const D: usize> {
    lists: &'a PairLists,
    pos: &'a [SVector<f64, D>],
    kind: &'a [Kind],
    mass: &'a [f64],
    inv_rho: &'a [f64],
    sym: &'a [super::Plane<D>],
    kernel: Kernel<D>,
    support2: f64,
    shape: std::marker::PhantomData<S>,
}

impl<S: Shape, const D: usize> ShiftLoop<'_, S, D> {
    /// grad_i W_ij and -r_ij . grad_i W_ij of the pair at r_ij (r^2 = `r2` inside the support).
    #[inline(always)]
    fn terms(&self, rij: &SVector<f64, D>, r2: f64) -> (SVector<f64, D>, f64) {
        let r = r2.sqrt();
        let f_w = self.kernel.dw_dr_over_r_as::<S>(r, 1.0 / r);
        (rij * f_w, -f_w * r2)
    }
}

impl<S: Shape, const D: usize> SlabLoop for ShiftLoop<'_, S, D> {
    type Out<'o> = (&'o mut [SVector<f64, D>], &'o mut [f64]);

    fn lists(&self) -> &PairLists {
        self.lists
    }

    // its own symbol in a profile (one call per slab)
    #[inline(never)]
    fn slab(&self, s: usize, out: Self::Out<'_>, base: usize) {
        let (gc, div) = out;
        let list = &self.lists.slabs[s];
        for k in 0..list.len() {
            let (i, partners, imgs) = list.particle(k);
            let ki = self.kind[i];
            if !counts(ki) {
                continue;
            }
            let fluid_i = ki == Kind::Fluid;
            let xi = self.pos[i];
            let vol_i = self.mass[i] * self.inv_rho[i];
            let mut gi = SVector::<f64, D>::zeros();
            let mut di = 0.0;
            for (b, mut bits) in partners.chunks() {
                while bits != 0 {
                    let j = (b + bits.trailing_zeros()) as usize;
                    bits &= bits - 1;
                    let kj = self.kind[j];
                    let fluid_j = kj == Kind::Fluid;
                    if !counts(kj) || !(fluid_i || fluid_j) {
                        continue;
                    }
                    let rij = xi - self.pos[j];
                    let r2 = rij.norm_squared();
                    if r2 >= self.support2 || r2 == 0.0 {
                        continue;
                    }
                    let (grad, d) = self.terms(&rij, r2);
                    if fluid_i {
                        let vol_j = self.mass[j] * self.inv_rho[j];
                        gi += grad * vol_j;
                        di += d * vol_j;
                    }
                    if fluid_j {
                        // grad_j W_ji = -grad_i W_ij; r_ji . grad_j W_ji = r_ij . grad_i W_ij
                        gc[j - base] -= grad * vol_i;
                        div[j - base] += d * vol_i;
                    }
                }
            }
            if fluid_i {
                for &(j, plane) in imgs {
                    let (j, plane) = (j as usize, &self.sym[plane as usize]);
                    if !counts(self.kind[j]) {
                        continue;
                    }
                    let rij = plane.mirror_vector(&(plane.mirror_point(&xi) - self.pos[j]));
                    let r2 = rij.norm_squared();
                    if r2 >= self.support2 || r2 == 0.0 {
                        continue;
                    }
                    let (grad, d) = self.terms(&rij, r2);
                    let vol_j = self.mass[j] * self.inv_rho[j];
                    gi += grad * vol_j;
                    di += d * vol_j;
                }
                gc[i - base] += gi;
                div[i - base] += di;
            }
        }
    }
}

impl<const D: usize> Simulation<D> {
    /// The concentration gradients grad C of the liquid particles times their free-surface
    /// factor into `shift_grad` when the run shifts particles (zero at the free surface and for
    /// walls; otherwise `shift_grad` stays empty), from the current positions and predicted
    /// densities.
    pub(super) fn shifting_gradients<S: Shape>(&mut self) {
        if self.params.shifting <= 0.0 {
            self.shift_grad.clear();
            self.shift_div.clear();
            return;
        }
        let n = self.particles.len();
        self.shift_grad.clear();
        self.shift_grad.resize(n, SVector::zeros());
        self.shift_div.clear();
        self.shift_div.resize(n, 0.0);
        let support = self.kernel.support();
        let p = &self.particles;
        let lp = ShiftLoop::<S, D> {
            lists: &self.lists,
            pos: &p.pos,
            kind: &p.kind,
            mass: &p.mass,
            inv_rho: &self.inv_rho,
            sym: &self.params.symmetry,
            kernel: self.kernel,
            support2: support * support,
            shape: std::marker::PhantomData,
        };
        let (g, d) = (&mut self.shift_grad, &mut self.shift_div);
        run_phases(&lp, g, d);
        let kind = &p.kind;
        g.par_iter_mut()
            .zip(d.par_iter())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, (g, d))| {
                *g *= if kind[i] == Kind::Fluid {
                    equations::shifting_surface_factor(*d, D)
                } else {
                    0.0
                };
            });
    }

    /// The longest shift of one step (m): DualSPHysics's recommended 0.1 dx.
    pub(super) fn max_shift(&self) -> f64 {
        0.1 * self.params.dx
    }

    /// The shift of particle `i` in a step of `dt` moving at `speed`, at most `max_len` long
    /// (zero without shifting).
    #[inline(always)]
    pub(super) fn shift_of(
        shift_grad: &[SVector<f64, D>],
        a_h: f64,
        max_len: f64,
        i: usize,
        speed: f64,
        dt: f64,
    ) -> SVector<f64, D> {
        match shift_grad.get(i) {
            Some(g) => equations::fickian_shift(a_h, speed, dt, g, max_len),
            None => SVector::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::options::SolverOptions;
    use crate::sph::particles::{group, Particles};
    use crate::sph::solver::{BodyForce, Diffusion, Repulsion};

    const DX: f64 = 0.01;

    /// A 2D lattice block of liquid, 20 x 12 particles at dx = 1 cm, on three layers of fixed
    /// floor particles, with shifting A = 2; `moved` displaces the particle nearest to `at` by
    /// `by` before the run starts.
    fn block(moved: Option<([f64; 2], [f64; 2])>) -> Simulation<2> {
        let mut p = Particles::<2>::default();
        for k in -3..12 {
            for i in 0..20 {
                let mut x = SVector::<f64, 2>::new((i as f64 + 0.5) * DX, (k as f64 + 0.5) * DX);
                if let Some((at, by)) = moved {
                    if (x - SVector::<f64, 2>::from(at)).norm() < 0.5 * DX {
                        x += SVector::<f64, 2>::from(by);
                    }
                }
                let (kind, grp) = if k < 0 {
                    (Kind::Fixed, group::WALL)
                } else {
                    (Kind::Fluid, group::FLUID)
                };
                p.push(x, SVector::zeros(), 1000.0, 1000.0 * DX * DX, kind, grp);
            }
        }
        let opts = SolverOptions {
            shifting: Some(2.0),
            ..SolverOptions::default()
        };
        let body = BodyForce::gravity_only(9.81);
        let rep = Repulsion::monaghan(DX, 1.0);
        let prm = opts.params(Diffusion::Fourtakas, DX, 10.0, body, rep, None);
        Simulation::new(prm, p).unwrap()
    }

    /// On a regular lattice the concentration is uniform in the bulk and over the floor of
    /// wall particles: no shift there; the divergence is D in the bulk and the particles of the
    /// free surface and the block's open sides (a cut support) are below the threshold and not
    /// shifted.
    #[test]
    fn a_regular_lattice_is_not_shifted() {
        let sim = block(None);
        let p = &sim.particles;
        let support = sim.kernel.support();
        let (mut bulk, mut surface) = (0, 0);
        for i in 0..p.len() {
            let x = p.pos[i];
            if p.kind[i] != Kind::Fluid {
                assert_eq!(
                    sim.shift_grad[i],
                    SVector::<f64, 2>::zeros(),
                    "wall particle {i}"
                );
                continue;
            }
            let to_open = x[0].min(0.2 - x[0]).min(0.12 - x[1]);
            if to_open > support {
                bulk += 1;
                assert!(
                    (sim.shift_div[i] - 2.0).abs() < 0.02,
                    "bulk particle at {x:?}: div r {}",
                    sim.shift_div[i]
                );
                assert!(
                    sim.shift_grad[i].norm() < 1e-9 / DX,
                    "bulk particle at {x:?}: grad C {:?}",
                    sim.shift_grad[i]
                );
            }
            if to_open < 0.5 * DX + 1e-9 {
                surface += 1;
                assert!(sim.shift_div[i] < 1.5, "edge particle at {x:?}");
                assert_eq!(
                    sim.shift_grad[i],
                    SVector::<f64, 2>::zeros(),
                    "edge particle {x:?}"
                );
            }
        }
        assert!(bulk > 40 && surface > 40, "{bulk} {surface}");
    }

    /// The shift fades in linearly from the free-surface threshold of the position divergence
    /// to its bulk value D, and no shift is longer than its cap.
    #[test]
    fn the_shift_fades_in_below_the_surface_and_is_capped() {
        let f = equations::shifting_surface_factor;
        assert_eq!(f(1.49, 2), 0.0);
        assert!((f(1.75, 2) - 0.5).abs() < 1e-12 && (f(2.0, 2) - 1.0).abs() < 1e-12);
        assert_eq!(f(2.7, 3), 0.0);
        assert!((f(2.875, 3) - 0.5).abs() < 1e-12 && (f(3.0, 3) - 1.0).abs() < 1e-12);
        let g = SVector::<f64, 2>::new(3.0e4, -4.0e4);
        let s = equations::fickian_shift(0.024, 1.0, 1e-4, &g, 1e-3);
        assert!((s.norm() - 1e-3).abs() < 1e-15, "{s:?}");
        assert!((s.normalize() + g.normalize()).norm() < 1e-12, "{s:?}");
        let small = equations::fickian_shift(0.024, 1.0, 1e-4, &g, 1.0);
        assert!((small - g * (-0.024e-4)).norm() < 1e-15, "{small:?}");
    }

    /// A particle pushed towards a neighbour (0.3 dx) is shifted back, against the push, and
    /// its neighbours away from it; a step moves it by -A h |v| dt grad C besides v dt.
    #[test]
    fn a_crowded_particle_is_shifted_back() {
        let at = [0.105, 0.055];
        let by = [0.3 * DX, 0.1 * DX];
        let sim = block(Some((at, by)));
        let p = &sim.particles;
        let i = (0..p.len())
            .find(|&i| (p.pos[i] - SVector::<f64, 2>::new(0.108, 0.056)).norm() < 1e-9)
            .unwrap();
        let push = SVector::<f64, 2>::from(by);
        let g = sim.shift_grad[i];
        let shift =
            Simulation::<2>::shift_of(&sim.shift_grad, 2.0 * sim.kernel.h(), 1.0, i, 1.0, 1e-4);
        assert!(
            shift.dot(&push) < -0.9 * shift.norm() * push.norm(),
            "{shift:?} {g:?}"
        );
        // the neighbour it crowds (x + dx) is pushed on, away from it
        let j = (0..p.len())
            .find(|&j| (p.pos[j] - SVector::<f64, 2>::new(0.115, 0.055)).norm() < 1e-9)
            .unwrap();
        let sj = Simulation::<2>::shift_of(&sim.shift_grad, 1.0, 1.0, j, 1.0, 1.0);
        assert!(sj[0] > 0.0, "{sj:?}");
        // the step applies it: a particle at rest in a block at rest is moved by gravity's
        // first kick and by the shift only
        let mut moved = sim;
        let (x0, dt) = (moved.particles.pos.clone(), moved.dt);
        let ids = moved.particles.id.clone();
        let a_h = moved.params.shifting * moved.kernel.h();
        let grads = moved.shift_grad.clone();
        let acc = moved.acc.clone();
        moved.step().unwrap();
        let id = ids[i];
        let k = (0..moved.particles.len())
            .find(|&k| moved.particles.id[k] == id)
            .unwrap();
        let v = acc[i] * (0.5 * dt);
        let max_len = moved.max_shift();
        let want = x0[i] + v * dt + equations::fickian_shift(a_h, v.norm(), dt, &grads[i], max_len);
        assert!(
            (moved.particles.pos[k] - want).norm() < 1e-15,
            "{:?} against {want:?}",
            moved.particles.pos[k]
        );
    }
}
