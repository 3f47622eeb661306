//! The SPH equations, one small function each (PySPH style). Vectors are `nalgebra::SVector<f64, D>`
//! so each equation serves 2D and 3D. Notation: r_ij = x_i - x_j, v_ij = v_i - v_j,
//! grad W = grad_i W(|r_ij|, h), m mass (kg), rho density (kg/m^D), p pressure (Pa). The pair
//! terms are generic over the float type ([`Real`]: f64, or f32 in the mixed-precision force
//! loop).

use crate::sph::kernel::Real;
use nalgebra::SVector;

/// Tait equation of state (Batchelor 1967; Monaghan 1994):
/// p = B ((rho/rho0)^gamma - 1), B = rho0 c0^2 / gamma, gamma = 7 for water.
#[derive(Clone, Copy, Debug)]
pub struct Tait {
    /// Rest density rho0 (kg/m^3).
    pub rho0: f64,
    /// Numerical speed of sound c0 (m/s).
    pub c0: f64,
    /// Polytropic exponent gamma (7 for water).
    pub gamma: f64,
}

impl Tait {
    /// B = rho0 c0^2 / gamma (Pa).
    #[inline(always)]
    pub fn b(&self) -> f64 {
        self.rho0 * self.c0 * self.c0 / self.gamma
    }

    /// p(rho) (Pa).
    #[inline(always)]
    pub fn pressure(&self, rho: f64) -> f64 {
        let r = rho / self.rho0;
        // gamma = 7 is the common case: powi is several times faster than powf
        let rg = if self.gamma == 7.0 {
            let r2 = r * r;
            r2 * r2 * r2 * r
        } else {
            r.powf(self.gamma)
        };
        self.b() * (rg - 1.0)
    }

    /// Inverse: rho(p) = rho0 (1 + p/B)^(1/gamma).
    #[inline]
    pub fn density(&self, p: f64) -> f64 {
        self.rho0 * (1.0 + p / self.b()).max(0.0).powf(1.0 / self.gamma)
    }

    /// Hydrostatic density at depth `depth` (m) below a free surface under gravity `g`
    /// (m/s^2): the density whose Tait pressure is rho0 g depth, so a tank at rest starts in
    /// equilibrium. (The exact weakly-compressible column differs by O(g depth / c0^2).)
    #[inline]
    pub fn hydrostatic_density(&self, g: f64, depth: f64) -> f64 {
        self.density(self.rho0 * g * depth.max(0.0))
    }
}

// The pair terms below take what the force loop computes once per pair: the kernel gradient
// written as grad W = F r_ij with F = (1/r) dW/dr, so that r_ij . grad W = F r^2 and
// v_ij . grad W = F (v_ij . r_ij); q^-1 = 1/(r^2 + 0.01 h^2); and the reciprocal densities.

/// Continuity equation term (Monaghan 1992): d rho_i/dt += m_j v_ij . grad W
/// = m_j F (v_ij . r_ij).
#[inline(always)]
pub fn continuity<T: Real>(m_j: T, f_w: T, v_dot_r: T) -> T {
    m_j * f_w * v_dot_r
}

/// Density diffusion (delta-SPH, Molteni & Colagrossi 2009, Comput. Phys. Commun. 180, 861):
/// d rho_i/dt += delta h c0 * 2 drho_ji (r_ji . grad W)/(r^2 + 0.01 h^2) * m_j/rho_j,
/// with r_ji . grad W = -F r^2, V_j = m_j/rho_j and drho_ji = rho_j - rho_i; Fourtakas et al.
/// (2019, Comput. Fluids 190, 346) subtract the hydrostatic difference,
/// drho_ji = (rho_j - rho_i) - [`hydrostatic_density_difference`].
#[inline(always)]
pub fn density_diffusion<T: Real>(delta_h_c0: T, drho_ji: T, vol_j: T, f_w_r2: T, inv_q: T) -> T {
    delta_h_c0 * T::of(2.0) * drho_ji * (-f_w_r2) * inv_q * vol_j
}

/// The hydrostatic density difference rho_j^H - rho_i^H of two particles under the felt body
/// acceleration f (m/s^2): the pressure rises along f, p_j - p_i = rho0 f . (x_j - x_i) =
/// -rho0 f . r_ij, and the Tait equation turns it into density,
/// rho0 [(1 + (p_j - p_i)/B)^(1/gamma) - 1] with B = rho0 c0^2/gamma, here to first order,
/// (p_j - p_i)/c0^2 = -(rho0/c0^2) f . r_ij (Fourtakas et al. 2019, eq. 16; the second-order
/// term is (1 - gamma)/(2 gamma) (p_j - p_i)/B of it, 0.25 % for neighbours 2h = 12 mm apart
/// under g at c0 = 11.8 m/s). `rho0_f_over_c0sq` = rho0 f / c0^2 (kg/m^4).
#[inline(always)]
pub fn hydrostatic_density_difference<T: Real, const D: usize>(
    rho0_f_over_c0sq: &[T; D],
    rij: &[T; D],
) -> T {
    -dot(rho0_f_over_c0sq, rij)
}

/// The linear part of rho_j - rho_i that Antuono et al.'s renormalised delta-SPH (2010,
/// Comput. Phys. Commun. 181, 532, eq. 15) removes from the diffusion: with the renormalised
/// density gradients g_i, g_j, (g_i + g_j)/2 . (x_j - x_i) = -(g_i + g_j)/2 . r_ij. Taken off
/// drho_ji of [`density_diffusion`], it turns 2 drho_ji (r_ji . grad W)/r^2 into Antuono's
/// psi_ij . grad W = [2 (rho_j - rho_i) r_ji/r^2 - (g_i + g_j)] . grad W, since grad W is
/// along r_ij (its gradient part then has the same 1/(r^2 + 0.01 h^2) as the rest, within
/// 1.5 % of 1/r^2 for r >= dx at h = 1.2 dx).
#[inline(always)]
pub fn antuono_linear_difference<const D: usize>(
    g_i: &[f64; D],
    g_j: &[f64; D],
    rij: &[f64; D],
) -> f64 {
    let g: [f64; D] = std::array::from_fn(|a| g_i[a] + g_j[a]);
    -0.5 * dot(&g, rij)
}

/// The free-surface factor of particle shifting on the position divergence
/// div r_i = -sum_j V_j r_ij . grad_i W_ij (D in the bulk, about D/2 at a flat surface), as
/// DualSPHysics applies it (Crespo et al. 2015, Comput. Phys. Commun. 187, 204; its
/// `ShiftTFS`): 0 below the threshold T (1.5 in 2D, 2.75 in 3D: a particle at or next to the
/// free surface, where grad C points into the liquid and a shift would push it out), and
/// (div r - T)/(D - T) above it, so that the shift fades in over the layers below the
/// surface instead of pushing them outwards at full strength.
pub fn shifting_surface_factor(div_r: f64, dim: usize) -> f64 {
    let (t, d) = if dim == 2 { (1.5, 2.0) } else { (2.75, 3.0) };
    if div_r < t {
        0.0
    } else {
        (div_r - t) / (d - t)
    }
}

/// Fickian particle shifting (Lind et al. 2012, J. Comput. Phys. 231, 1499, eq. 9, with the
/// diffusivity of Skillen et al. 2013, Comput. Methods Appl. Mech. Eng. 265, 163):
/// delta r_i = -D f_s grad C_i, D = A h |v_i| dt, where C_i = sum_j V_j W_ij is the particle
/// concentration, grad C_i = sum_j V_j grad_i W_ij and f_s the free-surface factor
/// ([`shifting_surface_factor`], taken into `grad_c` by the caller). It moves a particle from
/// where its neighbours crowd towards where they are sparse, by a distance that scales with
/// how far it travels in the step, and at most `max_len` (DualSPHysics's recommended 0.1 dx
/// a step). `a_h` is A h (m), `speed` |v_i| (m/s), `dt` (s).
#[inline(always)]
pub fn fickian_shift<const D: usize>(
    a_h: f64,
    speed: f64,
    dt: f64,
    grad_c: &nalgebra::SVector<f64, D>,
    max_len: f64,
) -> nalgebra::SVector<f64, D> {
    let s = grad_c * (-a_h * speed * dt);
    let len = s.norm();
    if len > max_len {
        s * (max_len / len)
    } else {
        s
    }
}

/// a . b summed from the first component on (the order nalgebra's `dot` takes for short
/// vectors, so that f64 results do not depend on which of the two computed them).
#[inline(always)]
pub fn dot<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> T {
    let mut s = a[0] * b[0];
    for k in 1..D {
        s = s + a[k] * b[k];
    }
    s
}

/// Symmetric pressure gradient (Monaghan 1992):
/// dv_i/dt += -m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W. Returns the scalar factor multiplying
/// grad W.
#[inline(always)]
pub fn pressure_factor<T: Real>(m_j: T, p_over_rho2_i: T, p_over_rho2_j: T) -> T {
    -m_j * (p_over_rho2_i + p_over_rho2_j)
}

/// Laminar viscosity (Morris, Fox & Zhu 1997, J. Comput. Phys. 136, 214):
/// dv_i/dt += m_j (mu_i + mu_j) (r_ij . grad W) / (rho_i rho_j (r^2 + 0.01 h^2)) v_ij,
/// with r_ij . grad W = F r^2. Returns the scalar factor multiplying v_ij.
#[inline(always)]
pub fn morris_viscosity_factor<T: Real>(
    m_j: T,
    mu_sum: T,
    inv_rho_i: T,
    inv_rho_j: T,
    f_w_r2: T,
    inv_q: T,
) -> T {
    m_j * mu_sum * f_w_r2 * inv_rho_i * inv_rho_j * inv_q
}

/// Monaghan artificial viscosity (Monaghan 1992, Annu. Rev. Astron. Astrophys. 30, 543):
/// Pi_ij = -alpha c0 mu_ij / rho_mean for v_ij . r_ij < 0, with mu_ij = h v_ij.r_ij/(r^2 + 0.01h^2);
/// dv_i/dt += -m_j Pi_ij grad W. Returns the factor multiplying grad W (zero for receding pairs;
/// written without a branch: approaching and receding pairs are mixed at random).
#[inline(always)]
pub fn artificial_viscosity_factor<T: Real>(
    m_j: T,
    alpha_c0_h: T,
    inv_rho_mean: T,
    v_dot_r: T,
    inv_q: T,
) -> T {
    let mu = v_dot_r.min(T::zero()) * inv_q; // times h, folded into alpha_c0_h
    m_j * alpha_c0_h * mu * inv_rho_mean
}

/// Monaghan (1994, J. Comput. Phys. 110, 399) repulsive boundary force per unit mass on a fluid
/// particle at r_ij from a repulsive particle: f = D_rep [(r0/r)^p1 - (r0/r)^p2] r_ij / r^2 for
/// r < r0, zero beyond. D_rep (m^2/s^2) is of the order of the largest speed squared (5 g H).
#[inline(always)]
pub fn repulsive_force<const D: usize>(
    d_rep: f64,
    r0: f64,
    p1: i32,
    p2: i32,
    rij: &SVector<f64, D>,
    r2: f64,
) -> SVector<f64, D> {
    if r2 >= r0 * r0 || r2 <= 0.0 {
        return SVector::zeros();
    }
    let r = r2.sqrt();
    let q = r0 / r;
    rij * (d_rep * (q.powi(p1) - q.powi(p2)) / r2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tait_inverts() {
        let eos = Tait {
            rho0: 1000.0,
            c0: 12.0,
            gamma: 7.0,
        };
        for p in [-100.0, 0.0, 10.0, 1.0e4] {
            let rho = eos.density(p);
            assert!((eos.pressure(rho) - p).abs() < 1e-9 * (1.0 + p.abs()));
        }
        assert!((eos.pressure(1000.0)).abs() < 1e-12);
        let rho = eos.hydrostatic_density(9.81, 0.1);
        assert!((eos.pressure(rho) - 1000.0 * 9.81 * 0.1).abs() < 1e-6);
    }

    /// Monaghan's repulsion at a few distances, against values worked by hand:
    /// |f| = D [(r0/r)^12 - (r0/r)^4] / r with D = 2 m^2/s^2, r0 = 1 m.
    #[test]
    fn repulsion_magnitude_and_direction() {
        let d = 2.0;
        // r = 0.5: (2^12 - 2^4)/0.5 = 8160, times D: 16320
        // r = 0.8: (1.25^12 - 1.25^4)/0.8 = (14.551915 - 2.441406)/0.8 = 15.138136, times D: 30.276272
        // r = 1.0: (1 - 1)/1 = 0 (the force vanishes at r0)
        for (r, want) in [(0.5, 16320.0), (0.8, 30.276_272_446), (1.0 - 1e-12, 0.0)] {
            // along a diagonal, so both components are checked
            let dir = SVector::<f64, 2>::new(0.6, 0.8);
            let rij = dir * r;
            let f = repulsive_force(d, 1.0, 12, 4, &rij, r * r);
            assert!(
                (f.norm() - want).abs() <= 1e-6 * want.max(1.0),
                "r = {r}: |f| = {} against {want}",
                f.norm()
            );
            if want > 0.0 {
                assert!((f.normalize() - dir).norm() < 1e-12, "f points along r_ij");
            }
        }
        let far = SVector::<f64, 2>::new(1.5, 0.0);
        assert_eq!(repulsive_force(d, 1.0, 12, 4, &far, 2.25)[0], 0.0);
    }
}
