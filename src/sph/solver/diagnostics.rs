//! Diagnostics and measurements of the state: the stability checks and the next time step,
//! volumes, energies, interpolated fields, memory.

use super::{Instability, Plane, Simulation};
use crate::sph::particles::Kind;
use nalgebra::SVector;

/// Per-step diagnostics reduced over particles.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct StepStats {
    pub(super) vmax: f64,
    pub(super) amax: f64,
    /// (particle id, code, value) of the first failure, smallest id wins
    pub(super) fail: Option<(u32, u8, f64)>,
}

pub(super) const FAIL_NONFINITE: u8 = 1;
pub(super) const FAIL_DOMAIN: u8 = 2;
pub(super) const FAIL_DENSITY: u8 = 3;

impl StepStats {
    pub(super) fn merge(a: StepStats, b: StepStats) -> StepStats {
        let fail = match (a.fail, b.fail) {
            (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
            (x, None) => x,
            (None, y) => y,
        };
        StepStats {
            vmax: a.vmax.max(b.vmax),
            amax: a.amax.max(b.amax),
            fail,
        }
    }
}

impl<const D: usize> Simulation<D> {
    pub(super) fn apply_stats(&mut self, st: StepStats) -> Result<(), Instability> {
        self.v_max = st.vmax;
        self.a_max = st.amax;
        if let Some((id, code, value)) = st.fail {
            let k = self.particles.id.iter().position(|&x| x == id).unwrap_or(0);
            let x = self.particles.pos[k];
            let v = self.particles.vel[k];
            let rho = self.particles.rho[k];
            let (quantity, detail) = match code {
                FAIL_NONFINITE => (
                    "non-finite value",
                    format!("position {:?} m, velocity {:?} m/s, density {rho} kg/m^3", x.as_slice(), v.as_slice()),
                ),
                FAIL_DOMAIN => (
                    "position",
                    format!(
                        "particle at {:?} m is {value:.3e} m outside the domain (allowed {:.3e} m): it went through a wall or left the domain",
                        x.as_slice(),
                        self.params.domain.map(|d| d.tolerance).unwrap_or(0.0)
                    ),
                ),
                _ => (
                    "density",
                    format!(
                        "rho={value:.2} kg/m^3 = {:.3} rho0 at {:?} m, outside the band [{}, {}] rho0",
                        value / self.params.eos.rho0,
                        x.as_slice(),
                        self.params.density_band[0],
                        self.params.density_band[1]
                    ),
                ),
            };
            return Err(Instability {
                time: self.time,
                step: self.steps,
                particle: Some(id),
                quantity: quantity.into(),
                detail,
            });
        }
        let h = self.kernel.h();
        let c0 = self.params.eos.c0;
        // the three limits of dt = C min(...), and which one sets this step
        let mut lim = h / (c0 + self.v_max);
        let mut bound = 0;
        if self.a_max > 0.0 {
            let force = (h / self.a_max).sqrt();
            if force < lim {
                (lim, bound) = (force, 1);
            }
        }
        if self.params.mu > 0.0 {
            let viscous = h * h * self.params.eos.rho0 / self.params.mu;
            if viscous < lim {
                (lim, bound) = (viscous, 2);
            }
        }
        self.dt_bounds.count(bound);
        self.dt = self.params.cfl * lim;
        // written so that a NaN dt also stops the run
        if self.dt.is_nan() || self.dt < self.params.dt_floor {
            return Err(Instability {
                time: self.time,
                step: self.steps,
                particle: None,
                quantity: "dt".into(),
                detail: format!(
                    "time step collapsed: dt={:.3e} s below the floor {:.3e} s, from a_max={:.3e} m/s^2, v_max={:.3e} m/s (c0={c0} m/s, h={h:.4e} m, C={})",
                    self.dt, self.params.dt_floor, self.a_max, self.v_max, self.params.cfl
                ),
            });
        }
        Ok(())
    }

    /// Heap bytes held by the particle arrays, scratch buffers, the grid and the pair lists (for
    /// the benchmark's memory-per-particle figure).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let v = size_of::<SVector<f64, D>>();
        let p = &self.particles;
        (p.pos.capacity() + p.vel.capacity() + self.acc.capacity() + self.vel_pred.capacity()) * v
            + (p.rho.capacity()
                + p.mass.capacity()
                + self.drho.capacity()
                + self.rho_pred.capacity()
                + self.p_over_rho2.capacity()
                + self.inv_rho.capacity())
                * 8
            + (p.kind.capacity()
                + self.scratch_k.capacity()
                + p.group.capacity()
                + self.scratch_u8.capacity()
                + self.cell_has_fluid.capacity())
            + (p.id.capacity() + self.scratch_u32.capacity()) * 4
            + self.packed.capacity() * size_of::<super::pair::Partner<f32, D>>()
            + (self.pos32.capacity() + self.acc32.capacity()) * 16
            + self.grid.heap_bytes()
            + self.lists.heap_bytes()
            + self.ghost_lists.bytes()
            + self.params.ghosts.capacity() * size_of::<Option<SVector<f64, D>>>()
    }

    /// Mean number of neighbours (within the kernel support, self excluded, all kinds) of the
    /// fluid particles.
    pub fn mean_neighbours(&self) -> f64 {
        let p = &self.particles;
        let s = self.kernel.support();
        let (mut n, mut f) = (0usize, 0usize);
        for i in 0..p.len() {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            f += 1;
            self.grid
                .for_each_neighbor(&p.pos, &p.pos[i], s, |j, _, _| {
                    if j != i {
                        n += 1;
                    }
                });
        }
        n as f64 / f.max(1) as f64
    }

    /// Total fluid volume sum m/rho (m^D).
    pub fn fluid_volume(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| p.mass[i] / p.rho[i])
            .sum()
    }

    /// Fluid kinetic energy sum m v^2 / 2 (J, or J/m in 2D).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| 0.5 * p.mass[i] * p.vel[i].norm_squared())
            .sum()
    }

    /// Fluid momentum sum m v.
    pub fn momentum(&self) -> SVector<f64, D> {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| p.vel[i] * p.mass[i])
            .sum()
    }

    /// Sum of m a over the fluid (N in 3D, N/m in 2D): the body force on the liquid plus the
    /// force the boundary particles exert on it (fluid-fluid pairs cancel). With the felt body
    /// force M a(t) taken away it is the wall force on the liquid, so the liquid pushes the tank
    /// with M a(t) - this; at rest in the tank frame this is zero.
    pub fn fluid_force(&self) -> SVector<f64, D> {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| self.acc[i] * p.mass[i])
            .sum()
    }

    /// Pressure of particle k (Pa) from its current density.
    pub fn pressure(&self, k: usize) -> f64 {
        self.params.eos.pressure(self.particles.rho[k])
    }

    /// Kernel interpolation of the fluid volume fraction sum_j (m_j/rho_j) W(x - x_j) over fluid
    /// particles, including the images across the given mirror planes (at most two, taken
    /// perpendicular, so their composition is also an image). With `beside`, only the fluid
    /// on the plane's positive side counts (the liquid on one side of a thin baffle).
    pub fn fluid_fraction(
        &self,
        x: &SVector<f64, D>,
        mirrors: &[Plane<D>],
        beside: Option<&Plane<D>>,
    ) -> f64 {
        let p = &self.particles;
        let support = self.kernel.support();
        let mut phi = 0.0;
        let mut add_at = |q: &SVector<f64, D>| {
            self.grid.for_each_neighbor(&p.pos, q, support, |j, _, r2| {
                if p.kind[j] == Kind::Fluid && beside.is_none_or(|b| b.distance(&p.pos[j]) > 0.0) {
                    phi += p.mass[j] / p.rho[j] * self.kernel.w(r2.sqrt());
                }
            });
        };
        add_at(x);
        // images across nearby planes, and across both when two are near (a corner)
        let mut near = [None; 2];
        let mut n_near = 0;
        for m in mirrors.iter().take(2) {
            if m.distance(x).abs() < support {
                near[n_near] = Some(*m);
                n_near += 1;
            }
        }
        for m in near.iter().flatten() {
            add_at(&m.mirror_point(x));
        }
        if let [Some(a), Some(b)] = near {
            add_at(&b.mirror_point(&a.mirror_point(x)));
        }
        phi
    }

    /// Shepard-interpolated pressure of the fluid at x (Pa), or None where no fluid is near.
    pub fn fluid_pressure_at(&self, x: &SVector<f64, D>) -> Option<f64> {
        let p = &self.particles;
        let support = self.kernel.support();
        let (mut num, mut den) = (0.0, 0.0);
        self.grid.for_each_neighbor(&p.pos, x, support, |j, _, r2| {
            if p.kind[j] == Kind::Fluid {
                let w = p.mass[j] / p.rho[j] * self.kernel.w(r2.sqrt());
                num += w * self.params.eos.pressure(p.rho[j]);
                den += w;
            }
        });
        (den > 0.0).then(|| num / den)
    }
}

impl<const D: usize> Simulation<D> {
    /// The liquid's pressure at a point `x` of a wall face (Pa), as Adami, Hu & Adams (2012,
    /// J. Comput. Phys. 231, 7057, eq. 27) give a wall its pressure: every fluid particle
    /// within the kernel support carries its pressure hydrostatically to x under the felt body
    /// force f(t), p_f + rho_f f . (x - x_f), and these are averaged with the weights V_f W;
    /// 0 (dry) where no fluid particle is within the support. Only the liquid in front of the
    /// face counts ((x_f - x) . n >= 0, `n` the face's normal into the liquid), so a plate
    /// thinner than the support reads the side it faces.
    pub fn face_pressure(&self, x: &SVector<f64, D>, n: &SVector<f64, D>) -> f64 {
        let p = &self.particles;
        let f = self.params.body.vector::<D>(self.time);
        let (mut num, mut den) = (0.0, 0.0);
        self.grid
            .for_each_neighbor(&p.pos, x, self.kernel.support(), |j, _, r2| {
                if p.kind[j] == Kind::Fluid && (p.pos[j] - x).dot(n) >= 0.0 {
                    let w = p.mass[j] / p.rho[j] * self.kernel.w(r2.sqrt());
                    let pj = self.params.eos.pressure(p.rho[j]) + p.rho[j] * f.dot(&(x - p.pos[j]));
                    num += w * pj;
                    den += w;
                }
            });
        if den > 0.0 {
            num / den
        } else {
            0.0
        }
    }
}
