//! The renormalised density gradient of Antuono et al.'s delta-SPH (`[solver] diffusion =
//! "antuono"`).
//!
//! grad rho_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j with
//! L_i = [sum_j (x_j - x_i) (x) grad_i W_ij V_j]^-1 (Antuono et al. 2010, Comput. Phys. Commun.
//! 181, 532, eq. 14; Randles & Libersky 1996), over the fluid neighbours and their symmetry
//! images, V_j = m_j/rho_j: one pass over the force loop's pair lists, before it. The
//! renormalisation makes it exact for a linear density field even where the support is cut (a
//! wall or the free surface). Where the summed matrix L_i^-1 is near singular (a particle with
//! neighbours on one side only: spray, a drop) the gradient is taken as zero, so its pairs get
//! Molteni and Colagrossi's term.

use super::slabs::{run_phases, SlabLoop};
use super::{DensityMethod, Diffusion, Plane, Simulation};
use crate::sph::kernel::{Kernel, Shape};
use crate::sph::pair_lists::PairLists;
use crate::sph::particles::Kind;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// det L_i^-1 (the summed matrix) below this, the gradient is zero: it is 1 in the bulk,
/// about 1/2^(D-1) at a flat free surface (half the support), and tends to 0 for a particle
/// with a few neighbours on one side.
const MIN_DET: f64 = 0.05;

/// The sums L_i^-1 = sum_j (x_j - x_i) (x) grad_i W_ij V_j (the matrix that is inverted) and
/// sum_j (rho_j - rho_i) grad_i W_ij V_j over the listed fluid pairs, each pair
/// once and added to both particles (the slab order of the force loop, so the sums do not
/// depend on the number of threads), the symmetry images to their own particle.
struct GradientLoop<'a, S: Shape, const D: usize> {
    lists: &'a PairLists,
    pos: &'a [SVector<f64, D>],
    kind: &'a [Kind],
    mass: &'a [f64],
    rho: &'a [f64],
    inv_rho: &'a [f64],
    sym: &'a [Plane<D>],
    kernel: Kernel<D>,
    support2: f64,
    shape: std::marker::PhantomData<S>,
}

impl<S: Shape, const D: usize> GradientLoop<'_, S, D> {
    /// What the fluid pair at r_ij (r^2 = `r2` inside the support) adds to particle i's sums
    /// per unit volume of the partner: (x_j - x_i) (x) grad_i W_ij and grad_i W_ij.
    #[inline(always)]
    fn terms(&self, rij: &SVector<f64, D>, r2: f64) -> (SMatrix<f64, D, D>, SVector<f64, D>) {
        let r = r2.sqrt();
        // grad_i W_ij = F r_ij, F = (1/r) dW/dr; (x_j - x_i) (x) grad_i W_ij = -F r_ij r_ij^T
        let f_w = self.kernel.dw_dr_over_r_as::<S>(r, 1.0 / r);
        (rij * rij.transpose() * (-f_w), rij * f_w)
    }
}

impl<S: Shape, const D: usize> SlabLoop for GradientLoop<'_, S, D> {
    type Out<'o> = (&'o mut [SMatrix<f64, D, D>], &'o mut [SVector<f64, D>]);

    fn lists(&self) -> &PairLists {
        self.lists
    }

    fn slab(&self, s: usize, out: Self::Out<'_>, base: usize) {
        let (l, g) = out;
        let list = &self.lists.slabs[s];
        for k in 0..list.len() {
            let (i, partners, imgs) = list.particle(k);
            if self.kind[i] != Kind::Fluid {
                continue;
            }
            let xi = self.pos[i];
            let vol_i = self.mass[i] * self.inv_rho[i];
            let mut li = SMatrix::<f64, D, D>::zeros();
            let mut gi = SVector::<f64, D>::zeros();
            for (b, mut bits) in partners.chunks() {
                while bits != 0 {
                    let j = (b + bits.trailing_zeros()) as usize;
                    bits &= bits - 1;
                    if self.kind[j] != Kind::Fluid {
                        continue;
                    }
                    let rij = xi - self.pos[j];
                    let r2 = rij.norm_squared();
                    if r2 >= self.support2 || r2 == 0.0 {
                        continue;
                    }
                    let (outer, grad) = self.terms(&rij, r2);
                    let drho_ji = self.rho[j] - self.rho[i];
                    let vol_j = self.mass[j] * self.inv_rho[j];
                    li += outer * vol_j;
                    gi += grad * (vol_j * drho_ji);
                    // for j: r_ji = -r_ij, the same outer product, and
                    // (rho_i - rho_j) grad_j W_ji = drho_ji F r_ij
                    l[j - base] += outer * vol_i;
                    g[j - base] += grad * (vol_i * drho_ji);
                }
            }
            for &(j, plane) in imgs {
                let (j, plane) = (j as usize, &self.sym[plane as usize]);
                if self.kind[j] != Kind::Fluid {
                    continue;
                }
                let rij = plane.mirror_vector(&(plane.mirror_point(&xi) - self.pos[j]));
                let r2 = rij.norm_squared();
                if r2 >= self.support2 || r2 == 0.0 {
                    continue;
                }
                let (outer, grad) = self.terms(&rij, r2);
                let vol_j = self.mass[j] * self.inv_rho[j];
                li += outer * vol_j;
                gi += grad * (vol_j * (self.rho[j] - self.rho[i]));
            }
            l[i - base] += li;
            g[i - base] += gi;
        }
    }
}

impl<const D: usize> Simulation<D> {
    /// The renormalised gradients of the predicted densities into `grad_rho`, when the run
    /// uses Antuono's diffusion with the rate density (otherwise `grad_rho` stays empty).
    pub(super) fn density_gradients<S: Shape>(&mut self) {
        let prm = &self.params;
        if prm.diffusion != Diffusion::Antuono
            || prm.density != DensityMethod::Rate
            || prm.delta <= 0.0
        {
            self.grad_rho.clear();
            self.grad_l.clear();
            return;
        }
        let n = self.particles.len();
        self.grad_rho.clear();
        self.grad_rho.resize(n, SVector::zeros());
        self.grad_l.clear();
        self.grad_l.resize(n, SMatrix::zeros());
        let support = self.kernel.support();
        let p = &self.particles;
        let lp = GradientLoop::<S, D> {
            lists: &self.lists,
            pos: &p.pos,
            kind: &p.kind,
            mass: &p.mass,
            rho: &self.rho_pred,
            inv_rho: &self.inv_rho,
            sym: &self.params.symmetry,
            kernel: self.kernel,
            support2: support * support,
            shape: std::marker::PhantomData,
        };
        let (l, g) = (&mut self.grad_l, &mut self.grad_rho);
        run_phases(&lp, l, g);
        let kind = &p.kind;
        g.par_iter_mut()
            .zip(l.par_iter())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, (g, l))| {
                if kind[i] != Kind::Fluid {
                    *g = SVector::zeros();
                    return;
                }
                // L padded to 3 x 3 with the identity (D = 2): the same determinant and inverse
                let m3 = nalgebra::Matrix3::from_fn(|r, c| {
                    if r < D && c < D {
                        l[(r, c)]
                    } else if r == c {
                        1.0
                    } else {
                        0.0
                    }
                });
                let sum = *g;
                *g = SVector::zeros();
                if m3.determinant() >= MIN_DET {
                    if let Some(inv) = m3.try_inverse() {
                        *g = SVector::from_fn(|r, _| (0..D).map(|c| inv[(r, c)] * sum[c]).sum());
                    }
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::options::SolverOptions;
    use crate::sph::particles::{group, Particles};
    use crate::sph::solver::{BodyForce, Repulsion};

    /// A 2D lattice block of liquid, 20 x 10 particles at dx = 1 cm, with the density
    /// rho0 + a . x (a linear field), Antuono's diffusion.
    fn block(a: [f64; 2]) -> Simulation<2> {
        let dx = 0.01;
        let mut p = Particles::<2>::default();
        for k in 0..10 {
            for i in 0..20 {
                let x = SVector::<f64, 2>::new((i as f64 + 0.5) * dx, (k as f64 + 0.5) * dx);
                let rho = 1000.0 + a[0] * x[0] + a[1] * x[1];
                p.push(
                    x,
                    SVector::zeros(),
                    rho,
                    rho * dx * dx,
                    Kind::Fluid,
                    group::FLUID,
                );
            }
        }
        let opts = SolverOptions::default();
        let body = BodyForce::gravity_only(9.81);
        let rep = Repulsion::monaghan(dx, 1.0);
        let prm = opts.params(Diffusion::Antuono, dx, 10.0, body, rep, None);
        Simulation::new(prm, p).unwrap()
    }

    /// The renormalised gradient is exact for a linear density, in the bulk and where the
    /// support is cut by the edges of the block (corners included); a uniform density gives
    /// zero everywhere.
    #[test]
    fn renormalised_gradient_is_exact_for_a_linear_density() {
        let a = [30.0, -120.0];
        let sim = block(a);
        assert_eq!(sim.grad_rho.len(), sim.particles.len());
        for (i, g) in sim.grad_rho.iter().enumerate() {
            for c in 0..2 {
                assert!(
                    (g[c] - a[c]).abs() < 1e-6 * 120.0,
                    "particle {i} at {:?}: gradient {g:?}, exact {a:?}",
                    sim.particles.pos[i]
                );
            }
        }
        let flat = block([0.0, 0.0]);
        assert!(flat.grad_rho.iter().all(|g| g.norm() < 1e-9));
    }

    /// Next to a symmetry plane the images complete the support: a density varying along the
    /// plane (the only linear field a mirror keeps) has its exact gradient there, and with
    /// the images left out (no plane) the renormalisation still gives it.
    #[test]
    fn symmetry_images_take_part_in_the_gradient() {
        let a = [0.0, -120.0];
        let mut sim = block(a);
        sim.params.symmetry.push(Plane {
            point: SVector::<f64, 2>::zeros(),
            normal: SVector::<f64, 2>::new(1.0, 0.0),
        });
        sim.sort().unwrap();
        sim.predict(0.0);
        sim.compute_forces();
        for (i, g) in sim.grad_rho.iter().enumerate() {
            assert!(
                (g[0] - a[0]).abs() < 1e-6 * 120.0 && (g[1] - a[1]).abs() < 1e-6 * 120.0,
                "particle {i} at {:?}: gradient {g:?}, exact {a:?}",
                sim.particles.pos[i]
            );
        }
        // the images fill the support of a particle on the plane: L_xx as in the bulk (1),
        // not the half (0.5) of a cut support
        let on_plane = (0..sim.particles.len())
            .find(|&i| (sim.particles.pos[i] - SVector::<f64, 2>::new(0.005, 0.055)).norm() < 1e-9)
            .unwrap();
        let lxx = sim.grad_l[on_plane][(0, 0)];
        assert!((lxx - 1.0).abs() < 0.05, "L_xx on the plane {lxx}");
    }

    /// A lone particle (no neighbours) has a singular L and gets no gradient.
    #[test]
    fn a_particle_without_neighbours_gets_no_gradient() {
        let mut p = Particles::<2>::default();
        for x in [0.0, 1.0] {
            let x = SVector::<f64, 2>::new(x, 0.0);
            p.push(x, SVector::zeros(), 1000.0, 0.1, Kind::Fluid, group::FLUID);
        }
        let body = BodyForce::gravity_only(9.81);
        let prm = SolverOptions::default().params(
            Diffusion::Antuono,
            0.01,
            10.0,
            body,
            Repulsion::monaghan(0.01, 1.0),
            None,
        );
        let sim = Simulation::new(prm, p).unwrap();
        assert!(sim
            .grad_rho
            .iter()
            .all(|g| *g == SVector::<f64, 2>::zeros()));
    }
}
