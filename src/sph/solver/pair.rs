//! The pair terms of the momentum and continuity equations: what one pair of particles adds
//! to each side.
//!
//! The equations are written once, in [`lanes`], generic over the number type: `f64` for one
//! pair at a time (the f64 force loop, the symmetry images and the boundary loads), and
//! `wide::f32x8` for eight pairs of one particle at once in SIMD lanes (the mixed-precision
//! loop, `[solver] precision = "mixed"`). Each lane is written without a branch: a pair that
//! does nothing (beyond the support, coincident, wall-wall, an empty lane) has its kernel
//! gradient set to zero, which zeroes every term.

use super::Repulsion;
use crate::sph::equations;
use crate::sph::kernel::{profile, Real, Shape};
use crate::sph::particles::Kind;
use nalgebra::SVector;

/// What the force loop needs of one particle of a pair (its position aside), in the number
/// type `T` (f64 or f32 for one particle; f64 or `f32x8` for the lanes of [`lanes`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Partner<T, const D: usize> {
    /// velocity (m/s)
    pub(super) v: [T; D],
    /// density minus the reference density of the precision (`PairConsts::rho_ref2` / 2): 0
    /// in f64, rho0 in f32, where the deviation keeps 1e-7 relative precision in the density
    /// difference of the diffusion term (kg/m^D)
    pub(super) rho: T,
    /// 1/rho
    pub(super) inv_rho: T,
    /// p/rho^2
    pub(super) pr2: T,
    /// mass (kg)
    pub(super) mass: T,
    /// 1 for a fluid particle, 0 for a fixed boundary particle
    pub(super) fluid: T,
}

impl<T: Copy + Default, const D: usize> Default for Partner<T, D> {
    fn default() -> Self {
        let z = T::default();
        Partner {
            v: [z; D],
            rho: z,
            inv_rho: z,
            pr2: z,
            mass: z,
            fluid: z,
        }
    }
}

/// The SIMD vector of the mixed-precision loop: eight f32 lanes (`wide` computes them as two
/// SSE vectors in the portable build). Sixteen lanes were slower
/// on the 3D tank and the dam break (`sloshing-opt bench`: more empty lanes at the end of a
/// particle's partners).
pub(super) type Lanes = wide::f32x8;

impl<const D: usize> Partner<f32, D> {
    /// This particle in every lane.
    #[inline(always)]
    pub(super) fn splat(&self) -> Partner<Lanes, D> {
        let s = Lanes::splat;
        Partner {
            v: self.v.map(s),
            rho: s(self.rho),
            inv_rho: s(self.inv_rho),
            pr2: s(self.pr2),
            mass: s(self.mass),
            fluid: s(self.fluid),
        }
    }
}

/// Turns a particle's predicted f64 state into the mixed loop's packed f32 copy.
pub(super) struct Packer<const D: usize> {
    /// positions are stored relative to this point, the grid's centre (so that their rounding,
    /// at most 2^-24 of the half extent, does not grow with where the tank sits)
    centre: [f64; D],
    /// densities are stored as deviations from rho0
    rho0: f64,
}

impl<const D: usize> Packer<D> {
    /// The packer for the particles on `grid` (just built), rest density `rho0`.
    pub(super) fn new(grid: &crate::sph::neighbours::CellGrid<D>, rho0: f64) -> Self {
        Packer {
            centre: grid.centre(),
            rho0,
        }
    }

    /// The packed state and position of one particle.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn pack(
        &self,
        v: SVector<f64, D>,
        rho: f64,
        inv_rho: f64,
        pr2: f64,
        mass: f64,
        kind: Kind,
        x: &SVector<f64, D>,
    ) -> (Partner<f32, D>, [f32; 4]) {
        let mut pos = [0f32; 4];
        for a in 0..D {
            pos[a] = (x[a] - self.centre[a]) as f32;
        }
        (
            Partner {
                v: std::array::from_fn(|a| v[a] as f32),
                rho: (rho - self.rho0) as f32,
                inv_rho: inv_rho as f32,
                pr2: pr2 as f32,
                mass: mass as f32,
                fluid: if kind == Kind::Fluid { 1.0 } else { 0.0 },
            },
            pos,
        )
    }
}

/// The constants of the pair equations in the number type `T` (every lane the same).
#[derive(Clone, Copy, Debug)]
pub(super) struct PairConsts<T, const D: usize> {
    /// the kernel's amplitude and 1/scale ((1/r) dW/dr = amp f'(r/scale) / scale / r)
    pub(super) amp: T,
    pub(super) inv_scale: T,
    /// squared support (m^2): pairs at r^2 >= this do nothing
    pub(super) support2: T,
    /// h^2, the r^2 a lane that does nothing computes with (any finite value in the support)
    pub(super) h2: T,
    /// twice the reference density of `Partner::rho`
    pub(super) rho_ref2: T,
    /// 0.01 h^2 (m^2)
    pub(super) eta2: T,
    pub(super) rate: bool,
    /// delta-SPH: delta h c0 (m^2/s), and whether it is on
    pub(super) delta_h_c0: T,
    pub(super) diffusion: bool,
    /// rho0 f / c0^2 for the Fourtakas diffusion (zero for Molteni-Colagrossi): the
    /// hydrostatic density difference is -this . r_ij (kg/m^4)
    pub(super) hydro: [T; D],
    /// alpha c0 h (m^2/s), and whether the artificial viscosity is on
    pub(super) alpha_c0_h: T,
    pub(super) artificial: bool,
    /// mu_i + mu_j (Pa s), and whether the laminar viscosity is on
    pub(super) mu_sum: T,
    pub(super) laminar: bool,
    /// factor of the laminar term between the liquid and a wall particle: 2 for no-slip walls
    /// (the wall velocity mirrored, 2 v_w - v_f, so v_f - (2 v_w - v_f) = 2 (v_f - v_w)), else 1
    pub(super) wall_shear: T,
}

impl<const D: usize> PairConsts<f64, D> {
    /// These constants in the number type `T` (rounded to nearest), with `rho_ref` the
    /// reference density of `Partner::rho` in that precision.
    pub(super) fn to<T: Real>(&self, rho_ref: f64) -> PairConsts<T, D> {
        let c = T::of;
        PairConsts {
            amp: c(self.amp),
            inv_scale: c(self.inv_scale),
            support2: c(self.support2),
            h2: c(self.h2),
            rho_ref2: c(2.0 * rho_ref),
            eta2: c(self.eta2),
            rate: self.rate,
            delta_h_c0: c(self.delta_h_c0),
            diffusion: self.diffusion,
            hydro: self.hydro.map(c),
            alpha_c0_h: c(self.alpha_c0_h),
            artificial: self.artificial,
            mu_sum: c(self.mu_sum),
            laminar: self.laminar,
            wall_shear: c(self.wall_shear),
        }
    }
}

/// The partners j of one particle i, one per lane of `T`.
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneIn<T, const D: usize> {
    /// r_ij = x_i - x_j (m)
    pub(super) r: [T; D],
    /// the partners' state (velocity v_j, not v_ij)
    pub(super) p: Partner<T, D>,
    /// a part of rho_j - rho_i the density diffusion leaves alone besides the hydrostatic
    /// one: Antuono's linear part ([`equations::antuono_linear_difference`]), else zero
    pub(super) lin: T,
}

/// What the pairs add to each side: accelerations and density rates, one pair per lane.
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneOut<T, const D: usize> {
    pub(super) a_i: [T; D],
    pub(super) d_i: T,
    pub(super) a_j: [T; D],
    pub(super) d_j: T,
}

/// The pairs (i, j) of particle `pi` with the partners in the lanes of `inp`, for both sides
/// at once. The equations are evaluated with unit mass of the other particle and scaled by m_j
/// for i and m_i for j; grad_j W_ji = -grad_i W_ij, so the momentum terms are antisymmetric
/// and the continuity terms symmetric. Per pair one square root and one division:
/// 1/(r q (rho_i + rho_j)) gives 1/r, 1/q and 1/(rho_i + rho_j), q = r^2 + 0.01 h^2.
/// A lane does nothing (all terms zero) beyond the support, at r = 0, and between two wall
/// particles. Written without branches on values (only on the constants), so that with
/// `T = f32x8` every line is one SIMD operation on eight pairs.
#[inline(always)]
pub(super) fn lanes<T: Real, S: Shape, const D: usize>(
    c: &PairConsts<T, D>,
    pi: &Partner<T, D>,
    inp: &LaneIn<T, D>,
) -> LaneOut<T, D> {
    let zero = T::zero();
    let one = T::one();
    let pj = &inp.p;
    let rij = &inp.r;
    let vij: [T; D] = std::array::from_fn(|a| pi.v[a] - pj.v[a]);
    let d2 = equations::dot(rij, rij);
    let active = d2.lt(c.support2) & d2.gt(zero) & (pi.fluid + pj.fluid).gt(zero);
    let r2 = T::select(active, d2, c.h2);
    let v_dot_r = equations::dot(&vij, rij);
    let r = r2.sqrt();
    let q = r2 + c.eta2;
    let rho_sum = pi.rho + pj.rho + c.rho_ref2;
    let inv = one / (r * q * rho_sum);
    let inv_r = inv * q * rho_sum;
    let inv_q = inv * r * rho_sum;
    let inv_rho_mean = T::of(2.0) * inv * r * q;
    let f_w = c.amp * profile::<T>(S::KIND, r * c.inv_scale).1 * c.inv_scale * inv_r;
    let f_w = T::select(active, f_w, zero);
    let f_w_r2 = f_w * r2;
    let both = pi.fluid * pj.fluid;
    let (mut d_i, mut d_j) = (zero, zero);
    if c.rate {
        let cont = equations::continuity(one, f_w, v_dot_r);
        d_i = pj.mass * cont;
        d_j = pi.mass * cont;
        if c.diffusion {
            let drho_ji = pj.rho
                - pi.rho
                - equations::hydrostatic_density_difference(&c.hydro, rij)
                - inp.lin;
            let vol_j = pj.mass * pj.inv_rho;
            let vol_i = pi.mass * pi.inv_rho;
            d_i = d_i
                + both * equations::density_diffusion(c.delta_h_c0, drho_ji, vol_j, f_w_r2, inv_q);
            d_j = d_j
                + both * equations::density_diffusion(c.delta_h_c0, -drho_ji, vol_i, f_w_r2, inv_q);
        }
    }
    let mut f = equations::pressure_factor(one, pi.pr2, pj.pr2);
    if c.artificial {
        f = f + equations::artificial_viscosity_factor(
            one,
            c.alpha_c0_h,
            inv_rho_mean,
            v_dot_r,
            inv_q,
        );
    }
    let f_wf = f_w * f;
    let mut g: [T; D] = std::array::from_fn(|a| rij[a] * f_wf);
    if c.laminar {
        let shear = T::select(both.gt(zero), one, c.wall_shear);
        let visc = equations::morris_viscosity_factor(
            one, c.mu_sum, pi.inv_rho, pj.inv_rho, f_w_r2, inv_q,
        );
        for a in 0..D {
            g[a] = g[a] + vij[a] * shear * visc;
        }
    }
    let (s_i, s_j) = (pj.mass * pi.fluid, -pi.mass * pj.fluid);
    LaneOut {
        a_i: std::array::from_fn(|a| g[a] * s_i),
        d_i,
        a_j: std::array::from_fn(|a| g[a] * s_j),
        d_j,
    }
}

/// The pair terms in f64 with the per-particle arrays they read: the force loop's default
/// precision, the symmetry images and the boundary loads.
pub(super) struct PairTerms<'a, S: Shape, const D: usize> {
    pub(super) consts: PairConsts<f64, D>,
    pub(super) rep: Repulsion,
    pub(super) kind: &'a [Kind],
    pub(super) mass: &'a [f64],
    pub(super) vel: &'a [SVector<f64, D>],
    pub(super) rho: &'a [f64],
    pub(super) inv_rho: &'a [f64],
    pub(super) pr2: &'a [f64],
    /// the renormalised density gradients of Antuono's diffusion (kg/m^(D+1)); empty with
    /// the other terms
    pub(super) grad: &'a [SVector<f64, D>],
    pub(super) shape: std::marker::PhantomData<S>,
}

/// One particle of a pair in f64, with its kind (for the repulsive branch).
#[derive(Clone, Copy)]
pub(super) struct PairP<const D: usize> {
    pub(super) p: Partner<f64, D>,
    pub(super) kind: Kind,
    /// its renormalised density gradient (Antuono's diffusion; zero otherwise)
    pub(super) grad: SVector<f64, D>,
}

/// What a pair adds to each side: accelerations and density rates.
pub(super) struct PairOut<const D: usize> {
    pub(super) a_i: SVector<f64, D>,
    pub(super) d_i: f64,
    pub(super) a_j: SVector<f64, D>,
    pub(super) d_j: f64,
}

impl<S: Shape, const D: usize> PairTerms<'_, S, D> {
    /// Particle k's state, with velocity `v` (the mirrored one for a symmetry image).
    #[inline(always)]
    pub(super) fn particle(&self, k: usize, v: SVector<f64, D>) -> PairP<D> {
        let kind = self.kind[k];
        PairP {
            p: Partner {
                v: v.into(),
                rho: self.rho[k],
                inv_rho: self.inv_rho[k],
                pr2: self.pr2[k],
                mass: self.mass[k],
                fluid: if kind == Kind::Fluid { 1.0 } else { 0.0 },
            },
            kind,
            grad: if self.grad.is_empty() {
                SVector::zeros()
            } else {
                self.grad[k]
            },
        }
    }

    /// The linear part of rho_j - rho_i the diffusion leaves alone for the pair at r_ij
    /// (Antuono's; zero with the other terms).
    #[inline(always)]
    pub(super) fn linear_part(&self, pi: &PairP<D>, pj: &PairP<D>, rij: &SVector<f64, D>) -> f64 {
        if self.grad.is_empty() {
            0.0
        } else {
            equations::antuono_linear_difference(&pi.grad.into(), &pj.grad.into(), &(*rij).into())
        }
    }

    /// The pair (i, j) at r_ij = x_i - x_j, for both sides at once ([`lanes`] with one lane,
    /// or Monaghan's repulsion where a repulsive particle takes part); None when the pair does
    /// nothing: wall-wall, coincident points, beyond the support or a repulsive range.
    #[inline(always)]
    pub(super) fn pair(
        &self,
        pi: &PairP<D>,
        pj: &PairP<D>,
        rij: &SVector<f64, D>,
        r2: f64,
    ) -> Option<PairOut<D>> {
        let fluid_i = pi.kind == Kind::Fluid;
        let fluid_j = pj.kind == Kind::Fluid;
        if pi.kind == Kind::Repulsive || pj.kind == Kind::Repulsive {
            // Monaghan's repulsive force acts on the fluid side only; it is odd in r_ij
            if fluid_i == fluid_j {
                return None;
            }
            let rep = &self.rep;
            let f = equations::repulsive_force(rep.d, rep.r0, rep.p1, rep.p2, rij, r2);
            let z = SVector::zeros();
            return Some(if fluid_i {
                PairOut {
                    a_i: f,
                    d_i: 0.0,
                    a_j: z,
                    d_j: 0.0,
                }
            } else {
                PairOut {
                    a_i: z,
                    d_i: 0.0,
                    a_j: -f,
                    d_j: 0.0,
                }
            });
        }
        if !(fluid_i || fluid_j) || r2 == 0.0 || r2 >= self.consts.support2 {
            return None;
        }
        let inp = LaneIn {
            r: (*rij).into(),
            p: pj.p,
            lin: self.linear_part(pi, pj, rij),
        };
        let o = lanes::<f64, S, D>(&self.consts, &pi.p, &inp);
        Some(PairOut {
            a_i: o.a_i.into(),
            d_i: o.d_i,
            a_j: o.a_j.into(),
            d_j: o.d_j,
        })
    }
}
