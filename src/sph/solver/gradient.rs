//! The renormalised density gradient of Antuono et al.'s delta-SPH (`[solver] diffusion =
//! "antuono"`).
//!
//! grad rho_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j with
//! L_i = [sum_j (x_j - x_i) (x) grad_i W_ij V_j]^-1 (Antuono et al. 2010, Comput. Phys. Commun.
//! 181, 532, eq. 14; Randles & Libersky 1996), over the fluid neighbours and their symmetry
//! images, V_j = m_j/rho_j. The renormalisation makes it exact for a linear density field
//! even where the support is cut (a wall or the free surface). Where L is near singular (a
//! particle with neighbours on one side only: spray, a drop) the gradient is taken as zero, so
//! its pairs get Molteni and Colagrossi's term.

use super::forces::neighbours_and_images;
use super::{DensityMethod, Diffusion, Simulation};
use crate::sph::kernel::Shape;
use crate::sph::particles::Kind;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// det L below this, the gradient is zero: L is the identity in the bulk, about 1/2^(D-1) at a
/// flat free surface (half the support), and tends to 0 for a particle with a few neighbours
/// on one side.
const MIN_DET: f64 = 0.05;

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
            return;
        }
        let n = self.particles.len();
        self.grad_rho.resize(n, SVector::zeros());
        let kernel = self.kernel;
        let support = kernel.support();
        let p = &self.particles;
        let (grid, sym) = (&self.grid, &self.params.symmetry);
        let (rho, inv_rho) = (&self.rho_pred, &self.inv_rho);
        self.grad_rho
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, g)| {
                *g = SVector::zeros();
                if p.kind[i] != Kind::Fluid {
                    return;
                }
                let mut l = SMatrix::<f64, D, D>::zeros();
                let mut sum = SVector::<f64, D>::zeros();
                neighbours_and_images(grid, &p.pos, sym, &p.pos[i], support, |j, rij, r2, _| {
                    if p.kind[j] != Kind::Fluid || r2 == 0.0 || r2 >= support * support {
                        return;
                    }
                    let r = r2.sqrt();
                    // grad_i W_ij = F r_ij, F = (1/r) dW/dr
                    let f_w = kernel.dw_dr_over_r_as::<S>(r, 1.0 / r);
                    let vol = p.mass[j] * inv_rho[j];
                    // (x_j - x_i) (x) grad_i W_ij = -F r_ij r_ij^T
                    l -= rij * rij.transpose() * (f_w * vol);
                    sum += rij * (f_w * vol * (rho[j] - rho[i]));
                });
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
