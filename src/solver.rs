//! The weakly-compressible SPH time integrator.
//!
//! One step (kick-drift-kick leapfrog, one force evaluation per step):
//! 1. kick: v_{n+1/2} = v_n + dt/2 a_n, rho_{n+1/2} = rho_n + dt/2 D_n (rate density);
//! 2. drift: x_{n+1} = x_n + dt v_{n+1/2}; reflective walls and symmetry planes reflect;
//! 3. sort the particles by cell and rebuild the grid;
//! 4. predict v* = v_{n+1/2} + dt/2 a_n, rho* = rho_{n+1/2} + dt/2 D_n (or the summation density);
//! 5. forces: a_{n+1}, D_{n+1} from (x_{n+1}, v*, rho*);
//! 6. kick: v_{n+1} = v_{n+1/2} + dt/2 a_{n+1}, rho_{n+1} = rho_{n+1/2} + dt/2 D_{n+1};
//!    diagnostics (non-finite values, particles outside the domain, density band) and the next
//!    time step dt = C min(h/(c0 + v_max), sqrt(h/|a|_max), h^2/nu).

use crate::equations::{self, Tait};
use crate::kernel::{Kernel, KernelKind, Shape};
use crate::neighborhood_search::CellGrid;
use crate::particles::{apply_perm, Kind, Particles};
use nalgebra::SVector;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How density is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DensityMethod {
    /// rho_i = sum_j m_j W_ij (optionally Shepard-normalised).
    Summation,
    /// Continuity equation d rho_i/dt = sum_j m_j v_ij . grad W_ij (default).
    #[default]
    Rate,
}

impl DensityMethod {
    /// Name as written in files.
    pub fn name(self) -> &'static str {
        match self {
            DensityMethod::Summation => "summation",
            DensityMethod::Rate => "rate",
        }
    }
}

/// A plane through `point` with unit `normal` pointing into the liquid.
#[derive(Clone, Copy, Debug)]
pub struct Plane<const D: usize> {
    /// a point of the plane (m)
    pub point: SVector<f64, D>,
    /// unit normal, pointing into the liquid
    pub normal: SVector<f64, D>,
}

impl<const D: usize> Plane<D> {
    /// Signed distance of x from the plane (positive on the liquid side).
    #[inline(always)]
    pub fn distance(&self, x: &SVector<f64, D>) -> f64 {
        (x - self.point).dot(&self.normal)
    }
    /// Mirror image of a point.
    #[inline(always)]
    pub fn mirror_point(&self, x: &SVector<f64, D>) -> SVector<f64, D> {
        x - self.normal * (2.0 * self.distance(x))
    }
    /// Mirror image of a direction (velocity, separation).
    #[inline(always)]
    pub fn mirror_vector(&self, v: &SVector<f64, D>) -> SVector<f64, D> {
        v - self.normal * (2.0 * v.dot(&self.normal))
    }
}

/// A reflective wall: a particle that crosses the plane is put back at its mirror position and
/// its normal velocity is reversed and reduced by the factor (1 - damping).
#[derive(Clone, Copy, Debug)]
pub struct Wall<const D: usize> {
    /// the plane (normal into the liquid)
    pub plane: Plane<D>,
    /// fraction of the normal velocity lost at each reflection (the seed used 0.1)
    pub damping: f64,
}

/// Monaghan (1994) repulsive-particle parameters.
#[derive(Clone, Copy, Debug)]
pub struct Repulsion {
    /// range r0 (m), normally the particle spacing
    pub r0: f64,
    /// strength D (m^2/s^2), of the order of the largest speed squared (Monaghan: 5 g H)
    pub d: f64,
    /// exponents p1 > p2 (Monaghan: 12 and 4)
    pub p1: i32,
    /// see p1
    pub p2: i32,
}

/// The felt body acceleration in the tank frame: gravity -g along the vertical (last) axis plus
/// the felt lateral acceleration +a along x while the tank is accelerated in -x.
#[derive(Clone, Copy, Debug)]
pub struct BodyForce {
    /// gravity g (m/s^2), acting along -z (the last axis)
    pub gravity: f64,
    /// felt lateral acceleration a (m/s^2) along +x
    pub accel: f64,
    /// the lateral acceleration acts for 0 <= t < duration (s)
    pub duration: f64,
    /// it ramps up smoothly as (1 - cos(pi t / ramp))/2 over the first `ramp` seconds (0: a step)
    pub ramp: f64,
}

impl BodyForce {
    /// Lateral acceleration felt at time t (m/s^2).
    pub fn lateral(&self, t: f64) -> f64 {
        if t < 0.0 || t >= self.duration {
            return 0.0;
        }
        if self.ramp > 0.0 && t < self.ramp {
            self.accel * 0.5 * (1.0 - (std::f64::consts::PI * t / self.ramp).cos())
        } else {
            self.accel
        }
    }
    /// Acceleration vector at time t.
    pub fn vector<const D: usize>(&self, t: f64) -> SVector<f64, D> {
        let mut g = SVector::<f64, D>::zeros();
        g[0] = self.lateral(t);
        g[D - 1] -= self.gravity;
        g
    }
}

/// The box a fluid particle must stay in, with a tolerance.
#[derive(Clone, Copy, Debug)]
pub struct Domain<const D: usize> {
    /// lower corner (m)
    pub lo: SVector<f64, D>,
    /// upper corner (m)
    pub hi: SVector<f64, D>,
    /// how far outside a particle may be before the run is stopped (m)
    pub tolerance: f64,
}

/// Every resolved number the integrator needs. Files are turned into this by `design` and
/// `scene`; tests build it directly.
#[derive(Clone, Debug)]
pub struct SimParams<const D: usize> {
    /// kernel kind
    pub kernel: KernelKind,
    /// smoothing length h (m)
    pub h: f64,
    /// particle spacing dx (m)
    pub dx: f64,
    /// equation of state
    pub eos: Tait,
    /// density approach
    pub density: DensityMethod,
    /// Shepard normalisation of the summation density
    pub shepard: bool,
    /// delta-SPH coefficient (rate density only; 0 disables)
    pub delta: f64,
    /// Monaghan artificial viscosity alpha (0 disables)
    pub alpha: f64,
    /// dynamic viscosity mu (Pa s) for the Morris operator (0 disables)
    pub mu: f64,
    /// Courant number C of the time step
    pub cfl: f64,
    /// body force
    pub body: BodyForce,
    /// velocity relaxation rate (1/s) applied while t < damping_until (0 disables); a numerical
    /// device to reach a steady state, never used in a transient result
    pub damping_rate: f64,
    /// see damping_rate (s)
    pub damping_until: f64,
    /// reflective walls
    pub walls: Vec<Wall<D>>,
    /// symmetry planes
    pub symmetry: Vec<Plane<D>>,
    /// repulsive-particle parameters (used only if repulsive particles exist)
    pub repulsion: Repulsion,
    /// domain check for fluid particles
    pub domain: Option<Domain<D>>,
    /// allowed band of fluid density, as fractions of rho0
    pub density_band: [f64; 2],
    /// the run stops when dt falls below this (s)
    pub dt_floor: f64,
}

/// A diagnosed instability: what went wrong, where and when.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unstable at t={time:.6} s (step {step}): {quantity}{}: {detail}", particle.map(|p| format!(" of particle {p}")).unwrap_or_default())]
pub struct Instability {
    /// simulated time (s)
    pub time: f64,
    /// step number
    pub step: u64,
    /// the particle's creation index, when one particle is to blame
    pub particle: Option<u32>,
    /// the quantity that failed (density, position, velocity, dt, ...)
    pub quantity: String,
    /// values and limits
    pub detail: String,
}

/// Visit the neighbours of x within `radius` and, for every symmetry plane closer than `radius`,
/// the mirror images of the particles across it: `f(j, r_ij, r^2, image plane)`, where for an
/// image r_ij = x - M(x_j) (the mirror of M(x) - x_j).
#[inline(always)]
fn neighbours_and_images<const D: usize>(
    grid: &CellGrid<D>,
    pos: &[SVector<f64, D>],
    symmetry: &[Plane<D>],
    x: &SVector<f64, D>,
    radius: f64,
    mut f: impl FnMut(usize, SVector<f64, D>, f64, Option<&Plane<D>>),
) {
    // one call site of `f`, so that it is inlined into the neighbour loop
    let mut image: Option<&Plane<D>> = None;
    let mut next = 0;
    loop {
        let xq = match image {
            Some(s) => s.mirror_point(x),
            None => *x,
        };
        grid.for_each_neighbor(pos, &xq, radius, |j, d, r2| {
            let rij = match image {
                Some(s) => s.mirror_vector(&d),
                None => d,
            };
            f(j, rij, r2, image)
        });
        // the next plane closer than the radius
        loop {
            match symmetry.get(next) {
                None => return,
                Some(s) => {
                    next += 1;
                    if s.distance(x) < radius {
                        image = Some(s);
                        break;
                    }
                }
            }
        }
    }
}

/// What the force loop needs of one particle of a pair.
#[derive(Clone, Copy)]
struct PairP<const D: usize> {
    v: SVector<f64, D>,
    rho: f64,
    inv_rho: f64,
    pr2: f64,
    mass: f64,
    kind: Kind,
}

/// The pair terms of the momentum and continuity equations for the kernel kind `S`, with the
/// per-particle arrays they read.
struct PairTerms<'a, S: Shape, const D: usize> {
    kernel: Kernel<D>,
    /// 0.01 h^2 (m^2)
    eta2: f64,
    rate: bool,
    delta_h_c0: f64,
    alpha_c0_h: f64,
    mu_sum: f64,
    rep: Repulsion,
    kind: &'a [Kind],
    mass: &'a [f64],
    vel: &'a [SVector<f64, D>],
    rho: &'a [f64],
    inv_rho: &'a [f64],
    pr2: &'a [f64],
    shape: std::marker::PhantomData<S>,
}

/// What a pair adds to each side: accelerations and density rates.
struct PairOut<const D: usize> {
    a_i: SVector<f64, D>,
    d_i: f64,
    a_j: SVector<f64, D>,
    d_j: f64,
}

impl<S: Shape, const D: usize> PairTerms<'_, S, D> {
    /// Particle k's state, with velocity `v` (the mirrored one for a symmetry image).
    #[inline(always)]
    fn particle(&self, k: usize, v: SVector<f64, D>) -> PairP<D> {
        PairP {
            v,
            rho: self.rho[k],
            inv_rho: self.inv_rho[k],
            pr2: self.pr2[k],
            mass: self.mass[k],
            kind: self.kind[k],
        }
    }

    /// The pair (i, j) at r_ij = x_i - x_j, for both sides at once (None when the pair does
    /// nothing: wall-wall, coincident points, beyond a repulsive range). The equations are
    /// evaluated with unit mass of the other particle and scaled by m_j for i and m_i for j;
    /// grad_j W_ji = -grad_i W_ij, so the momentum terms are antisymmetric and the continuity
    /// terms symmetric. Per pair one square root and one division: 1/(r q (rho_i + rho_j))
    /// gives 1/r, 1/q and 1/(rho_i + rho_j), q = r^2 + 0.01 h^2.
    #[inline(always)]
    fn pair(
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
        if !(fluid_i || fluid_j) || r2 == 0.0 {
            return None; // wall-wall pairs do nothing
        }
        let r = r2.sqrt();
        let vij = pi.v - pj.v;
        let v_dot_r = vij.dot(rij);
        let q = r2 + self.eta2;
        let rho_sum = pi.rho + pj.rho;
        let inv = 1.0 / (r * q * rho_sum);
        let inv_r = inv * q * rho_sum;
        let inv_q = inv * r * rho_sum;
        let inv_rho_mean = 2.0 * inv * r * q;
        let f_w = self.kernel.dw_dr_over_r_as::<S>(r, inv_r);
        let f_w_r2 = f_w * r2;
        let (mut d_i, mut d_j) = (0.0, 0.0);
        if self.rate {
            let c = equations::continuity(1.0, f_w, v_dot_r);
            d_i = pj.mass * c;
            d_j = pi.mass * c;
            if self.delta_h_c0 > 0.0 && fluid_i && fluid_j {
                d_i += equations::density_diffusion(
                    self.delta_h_c0,
                    pi.rho,
                    pj.rho,
                    pj.mass * pj.inv_rho,
                    f_w_r2,
                    inv_q,
                );
                d_j += equations::density_diffusion(
                    self.delta_h_c0,
                    pj.rho,
                    pi.rho,
                    pi.mass * pi.inv_rho,
                    f_w_r2,
                    inv_q,
                );
            }
        }
        let mut f = equations::pressure_factor(1.0, pi.pr2, pj.pr2);
        if self.alpha_c0_h > 0.0 {
            f += equations::artificial_viscosity_factor(
                1.0,
                self.alpha_c0_h,
                inv_rho_mean,
                v_dot_r,
                inv_q,
            );
        }
        let mut g = rij * (f_w * f);
        if self.mu_sum > 0.0 {
            g += vij
                * equations::morris_viscosity_factor(
                    1.0,
                    self.mu_sum,
                    pi.inv_rho,
                    pj.inv_rho,
                    f_w_r2,
                    inv_q,
                );
        }
        let z = SVector::zeros();
        Some(PairOut {
            a_i: if fluid_i { g * pj.mass } else { z },
            d_i,
            a_j: if fluid_j { g * (-pi.mass) } else { z },
            d_j,
        })
    }
}

/// What the slab tasks of the force loop share.
struct SlabContext<'a, 'b, S: Shape, const D: usize> {
    pairs: &'a PairTerms<'b, S, D>,
    grid: &'a CellGrid<D>,
    pos: &'a [SVector<f64, D>],
    sym: &'a [Plane<D>],
    cell_has_fluid: &'a [bool],
    support: f64,
}

impl<S: Shape, const D: usize> SlabContext<'_, '_, S, D> {
    /// Slab tasks t0..t1 of a phase (task t is slab phase + 2t); `acc` and `drho` hold the
    /// particles from index `base` to the end of the last task's slab pair.
    fn run_tasks(
        &self,
        phase: usize,
        t0: usize,
        t1: usize,
        acc: &mut [SVector<f64, D>],
        drho: &mut [f64],
        base: usize,
    ) {
        if t1 - t0 == 1 {
            self.slab(phase + 2 * t0, acc, drho, base);
            return;
        }
        let mid = (t0 + t1) / 2;
        let split = self.grid.slab_start(phase + 2 * mid, self.support) - base;
        let (acc_l, acc_r) = acc.split_at_mut(split);
        let (drho_l, drho_r) = drho.split_at_mut(split);
        rayon::join(
            || self.run_tasks(phase, t0, mid, acc_l, drho_l, base),
            || self.run_tasks(phase, mid, t1, acc_r, drho_r, base + split),
        );
    }

    /// The particles of slab `s`: their forward pairs (added to both sides; the partners lie in
    /// slab s or s + 1, inside `acc`/`drho`, which start at particle `base`) and their symmetry
    /// images (added to themselves).
    fn slab(&self, s: usize, acc: &mut [SVector<f64, D>], drho: &mut [f64], base: usize) {
        let pairs = self.pairs;
        let grid = self.grid;
        let support = self.support;
        let lo = grid.slab_start(s, support);
        let hi = grid.slab_start(s + 1, support);
        for i in lo..hi {
            let kind_i = pairs.kind[i];
            let xi = self.pos[i];
            if kind_i != Kind::Fluid
                && !grid.any_cell_near(&xi, support, |c| self.cell_has_fluid[c])
            {
                // no fluid within the support (images of fluid are fluid near the plane, so
                // they are near too): a wall or repulsive particle does nothing
                continue;
            }
            let me = pairs.particle(i, pairs.vel[i]);
            let mut a = SVector::<f64, D>::zeros();
            let mut d = 0.0;
            grid.for_each_forward_neighbor(self.pos, i, support, |j, rij, r2| {
                let other = pairs.particle(j, pairs.vel[j]);
                if let Some(o) = pairs.pair(&me, &other, &rij, r2) {
                    a += o.a_i;
                    d += o.d_i;
                    acc[j - base] += o.a_j;
                    drho[j - base] += o.d_j;
                }
            });
            for plane in self.sym {
                if plane.distance(&xi) >= support {
                    continue;
                }
                let xm = plane.mirror_point(&xi);
                grid.for_each_neighbor(self.pos, &xm, support, |j, dm, r2| {
                    let rij = plane.mirror_vector(&dm);
                    let other = pairs.particle(j, plane.mirror_vector(&pairs.vel[j]));
                    if let Some(o) = pairs.pair(&me, &other, &rij, r2) {
                        a += o.a_i;
                        d += o.d_i;
                    }
                });
            }
            acc[i - base] += a;
            drho[i - base] += d;
        }
    }
}

/// Per-step diagnostics reduced over particles.
#[derive(Clone, Copy, Debug, Default)]
struct StepStats {
    vmax: f64,
    amax: f64,
    /// (particle id, code, value) of the first failure, smallest id wins
    fail: Option<(u32, u8, f64)>,
}

const FAIL_NONFINITE: u8 = 1;
const FAIL_DOMAIN: u8 = 2;
const FAIL_DENSITY: u8 = 3;

impl StepStats {
    fn merge(a: StepStats, b: StepStats) -> StepStats {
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

/// Wall time spent in each phase of the steps (s): neighbour search (cell sort and grid),
/// density (prediction, and the summation pass where used), forces (the interaction loop with the
/// continuity equation), integration (kicks, drift, walls, diagnostics).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StepTimings {
    /// cell sort and grid build
    pub neighbour_search: f64,
    /// density prediction / summation
    pub density: f64,
    /// interaction loop
    pub forces: f64,
    /// kicks, drift, walls, diagnostics
    pub integration: f64,
}

/// A running simulation.
pub struct Simulation<const D: usize> {
    /// resolved parameters
    pub params: SimParams<D>,
    /// the kernel
    pub kernel: Kernel<D>,
    /// the particles (sorted by cell after every step)
    pub particles: Particles<D>,
    /// the neighbour grid, valid for the current positions
    pub grid: CellGrid<D>,
    /// simulated time (s)
    pub time: f64,
    /// steps taken
    pub steps: u64,
    /// the time step the next step will take (s)
    pub dt: f64,
    /// largest fluid speed after the last step (m/s)
    pub v_max: f64,
    /// largest fluid acceleration after the last step (m/s^2)
    pub a_max: f64,
    /// accumulated wall time of each phase of the steps taken (s)
    pub timings: StepTimings,
    acc: Vec<SVector<f64, D>>,
    drho: Vec<f64>,
    vel_pred: Vec<SVector<f64, D>>,
    rho_pred: Vec<f64>,
    p_over_rho2: Vec<f64>,
    /// 1/rho of the predicted density
    inv_rho: Vec<f64>,
    /// per grid cell: does it hold a fluid particle (lets wall particles far from the liquid
    /// skip their neighbour loop)
    cell_has_fluid: Vec<bool>,
    scratch_v: Vec<SVector<f64, D>>,
    scratch_f: Vec<f64>,
    scratch_k: Vec<Kind>,
    scratch_u8: Vec<u8>,
    scratch_u32: Vec<u32>,
}

impl<const D: usize> Simulation<D> {
    /// Set up a simulation and evaluate the forces at t = 0.
    pub fn new(params: SimParams<D>, particles: Particles<D>) -> Result<Self, Instability> {
        let kernel = Kernel::<D>::new(params.kernel, params.h);
        let n = particles.len();
        let mut sim = Simulation {
            // cells of one support: with half-size cells the row-trimmed query scans fewer
            // candidates, but on the 3D tank it was not faster (bench tank-3d, 2 cores)
            grid: CellGrid::new(kernel.support()),
            kernel,
            particles,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            v_max: 0.0,
            a_max: 0.0,
            timings: StepTimings::default(),
            acc: vec![SVector::zeros(); n],
            drho: vec![0.0; n],
            vel_pred: vec![SVector::zeros(); n],
            rho_pred: vec![0.0; n],
            p_over_rho2: vec![0.0; n],
            inv_rho: vec![0.0; n],
            cell_has_fluid: Vec::new(),
            scratch_v: Vec::with_capacity(n),
            scratch_f: Vec::with_capacity(n),
            scratch_k: Vec::with_capacity(n),
            scratch_u8: Vec::with_capacity(n),
            scratch_u32: Vec::with_capacity(n),
            params,
        };
        sim.sort()?;
        sim.predict(0.0);
        if sim.params.density == DensityMethod::Summation {
            sim.summation_density();
        }
        sim.compute_forces();
        let stats = sim.finish_kick(0.0);
        sim.apply_stats(stats)?;
        Ok(sim)
    }

    /// Number of particles of each kind: (fluid, fixed, repulsive).
    pub fn counts(&self) -> (usize, usize, usize) {
        let p = &self.particles;
        (
            p.count(Kind::Fluid),
            p.count(Kind::Fixed),
            p.count(Kind::Repulsive),
        )
    }

    /// Advance one time step.
    pub fn step(&mut self) -> Result<(), Instability> {
        let t0 = std::time::Instant::now();
        let dt = self.dt;
        let rate = self.params.density == DensityMethod::Rate;
        {
            let p = &mut self.particles;
            let acc = &self.acc;
            let drho = &self.drho;
            let walls = &self.params.walls;
            let sym = &self.params.symmetry;
            p.pos
                .par_iter_mut()
                .zip(p.vel.par_iter_mut())
                .zip(p.rho.par_iter_mut())
                .zip(p.kind.par_iter())
                .enumerate()
                .with_min_len(512)
                .for_each(|(i, (((x, v), rho), kind))| match kind {
                    Kind::Fluid => {
                        *v += acc[i] * (0.5 * dt);
                        *x += *v * dt;
                        if rate {
                            *rho += 0.5 * dt * drho[i];
                        }
                        for w in walls {
                            let d = w.plane.distance(x);
                            if d < 0.0 {
                                *x -= w.plane.normal * (2.0 * d);
                                let vn = v.dot(&w.plane.normal);
                                if vn < 0.0 {
                                    *v -= w.plane.normal * ((2.0 - w.damping) * vn);
                                }
                            }
                        }
                        for s in sym {
                            let d = s.distance(x);
                            if d < 0.0 {
                                *x -= s.normal * (2.0 * d);
                                let vn = v.dot(&s.normal);
                                if vn < 0.0 {
                                    *v -= s.normal * (2.0 * vn);
                                }
                            }
                        }
                    }
                    Kind::Fixed => {
                        if rate {
                            *rho += 0.5 * dt * drho[i];
                        }
                    }
                    Kind::Repulsive => {}
                });
        }
        self.time += dt;
        self.steps += 1;
        let t1 = std::time::Instant::now();
        self.sort()?;
        let t2 = std::time::Instant::now();
        self.predict(dt);
        if !rate {
            self.summation_density();
        }
        let t3 = std::time::Instant::now();
        self.compute_forces();
        let t4 = std::time::Instant::now();
        let stats = self.finish_kick(dt);
        let t5 = std::time::Instant::now();
        let tm = &mut self.timings;
        tm.integration += (t1 - t0).as_secs_f64() + (t5 - t4).as_secs_f64();
        tm.neighbour_search += (t2 - t1).as_secs_f64();
        tm.density += (t3 - t2).as_secs_f64();
        tm.forces += (t4 - t3).as_secs_f64();
        self.apply_stats(stats)
    }

    /// Run until `t_end`, calling `observe` after every step. Stops at the first instability.
    pub fn run_until(
        &mut self,
        t_end: f64,
        mut observe: impl FnMut(&Simulation<D>),
    ) -> Result<(), Instability> {
        while self.time < t_end - 1e-12 {
            // land exactly on t_end
            if self.time + self.dt > t_end {
                self.dt = (t_end - self.time).max(1e-15);
            }
            self.step()?;
            observe(self);
        }
        Ok(())
    }

    /// Sort the particles by cell and rebuild the grid (public for the benchmarks).
    pub fn sort(&mut self) -> Result<(), Instability> {
        // slabs (the parallel work units of the force loop) across the liquid's longest extent
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for (x, k) in self.particles.pos.iter().zip(&self.particles.kind) {
            if *k == Kind::Fluid {
                for a in 0..D {
                    lo[a] = lo[a].min(x[a]);
                    hi[a] = hi[a].max(x[a]);
                }
            }
        }
        if lo[0].is_finite() && hi[0].is_finite() {
            self.grid
                .set_slab_hint(std::array::from_fn(|a| hi[a] - lo[a]));
        }
        if let Err(e) = self.grid.build(&self.particles.pos) {
            return Err(Instability {
                time: self.time,
                step: self.steps,
                particle: None,
                quantity: "position".into(),
                detail: format!(
                    "particles spread over {:.3e} neighbour cells (bounding box {:?} .. {:?} m): a particle ran away",
                    e.cells, e.min, e.max
                ),
            });
        }
        let perm = self.grid.perm();
        let p = &mut self.particles;
        apply_perm(&mut p.pos, perm, &mut self.scratch_v);
        apply_perm(&mut p.vel, perm, &mut self.scratch_v);
        apply_perm(&mut self.acc, perm, &mut self.scratch_v);
        apply_perm(&mut p.rho, perm, &mut self.scratch_f);
        apply_perm(&mut p.mass, perm, &mut self.scratch_f);
        apply_perm(&mut self.drho, perm, &mut self.scratch_f);
        apply_perm(&mut p.kind, perm, &mut self.scratch_k);
        apply_perm(&mut p.group, perm, &mut self.scratch_u8);
        apply_perm(&mut p.id, perm, &mut self.scratch_u32);
        let ncell = self.grid.cell_count();
        self.cell_has_fluid.clear();
        self.cell_has_fluid.resize(ncell, false);
        for c in 0..ncell {
            self.cell_has_fluid[c] = p.kind[self.grid.cell_range(c)].contains(&Kind::Fluid);
        }
        Ok(())
    }

    /// Predicted velocity and density at the end of the step, and p/rho^2.
    fn predict(&mut self, dt: f64) {
        let rate = self.params.density == DensityMethod::Rate;
        let eos = self.params.eos;
        let p = &self.particles;
        let acc = &self.acc;
        let drho = &self.drho;
        self.vel_pred
            .par_iter_mut()
            .zip(self.rho_pred.par_iter_mut())
            .zip(self.p_over_rho2.par_iter_mut())
            .zip(self.inv_rho.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, (((vp, rp), pr), ir))| {
                let kind = p.kind[i];
                *vp = if kind == Kind::Fluid {
                    p.vel[i] + acc[i] * (0.5 * dt)
                } else {
                    SVector::zeros()
                };
                let mut r = if rate {
                    p.rho[i] + 0.5 * dt * drho[i]
                } else {
                    p.rho[i]
                };
                if kind == Kind::Fixed {
                    r = r.max(eos.rho0);
                }
                *rp = r;
                *ir = 1.0 / r;
                *pr = eos.pressure(r) * (*ir * *ir);
            });
    }

    /// Summation density rho_i = max(rho0, sum_j m_j W_ij) over fluid and fixed boundary
    /// particles, with optional Shepard normalisation by sum_j (m_j/rho_j) W_ij (with the previous
    /// densities: a filter that keeps uniform-mass densities where they were, so it is off by
    /// default). Writes rho_pred and p/rho^2.
    /// The summation-density pass on the current state (public for the benchmarks).
    pub fn summation_density(&mut self) {
        let eos = self.params.eos;
        let shepard = self.params.shepard;
        let kernel = self.kernel;
        let support = kernel.support();
        let p = &self.particles;
        let grid = &self.grid;
        let sym = &self.params.symmetry;
        self.rho_pred
            .par_iter_mut()
            .zip(self.p_over_rho2.par_iter_mut())
            .zip(self.inv_rho.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, ((rp, pr), ir))| {
                if p.kind[i] == Kind::Repulsive {
                    *rp = eos.rho0;
                    *ir = 1.0 / eos.rho0;
                    *pr = 0.0;
                    return;
                }
                let xi = p.pos[i];
                let mut sum = 0.0;
                let mut norm = 0.0;
                let mut add = |j: usize, r2: f64| {
                    if p.kind[j] == Kind::Repulsive {
                        return;
                    }
                    let w = kernel.w(r2.sqrt());
                    sum += p.mass[j] * w;
                    norm += p.mass[j] / p.rho[j] * w;
                };
                neighbours_and_images(grid, &p.pos, sym, &xi, support, |j, _, r2, _| add(j, r2));
                let r = if shepard && norm > 0.0 {
                    sum / norm
                } else {
                    sum
                };
                // a particle whose kernel is cut by the free surface (or a wall particle away
                // from the liquid) reads a density deficit; the liquid there is at ambient
                // pressure and cannot pull, so the density is not taken below rho0
                let r = r.max(eos.rho0);
                *rp = r;
                *ir = 1.0 / r;
                *pr = eos.pressure(r) * (*ir * *ir);
            });
    }

    /// Accelerations and density rates from the predicted state.
    /// The interaction loop on the current state (public for the benchmarks).
    pub fn compute_forces(&mut self) {
        use crate::kernel::shape;
        // one compiled loop per kernel, so the kernel profile is inlined without a branch
        match self.kernel.kind() {
            KernelKind::CubicSpline => self.forces_as::<shape::Cubic>(),
            KernelKind::WendlandC2 => self.forces_as::<shape::Wendland>(),
            KernelKind::Poly6 => self.forces_as::<shape::Poly6>(),
            KernelKind::Spiky => self.forces_as::<shape::Spiky>(),
            KernelKind::Lucy => self.forces_as::<shape::Lucy>(),
            KernelKind::Gaussian => self.forces_as::<shape::Gaussian>(),
        }
    }

    /// The pair equations with their constants and the arrays of the predicted state.
    fn pair_terms<S: Shape>(&self) -> PairTerms<'_, S, D> {
        let prm = &self.params;
        let h = self.kernel.h();
        let rate = prm.density == DensityMethod::Rate;
        let p = &self.particles;
        PairTerms {
            kernel: self.kernel,
            eta2: 0.01 * h * h,
            rate,
            delta_h_c0: if rate {
                prm.delta * h * prm.eos.c0
            } else {
                0.0
            },
            alpha_c0_h: prm.alpha * prm.eos.c0 * h,
            mu_sum: 2.0 * prm.mu,
            rep: prm.repulsion,
            kind: &p.kind,
            mass: &p.mass,
            vel: &self.vel_pred,
            rho: &self.rho_pred,
            inv_rho: &self.inv_rho,
            pr2: &self.p_over_rho2,
            shape: std::marker::PhantomData,
        }
    }

    /// The interaction loop for the kernel kind `S`. Each pair is evaluated once, by its lower
    /// (sorted) index, and added to both particles. Particles are sorted by cell with the slab
    /// axis slowest, and a slab (cell layers one support thick) only has neighbours in itself
    /// and the slabs next to it; so the even slabs, each writing to itself and the next slab, run
    /// in parallel, then the odd ones. No two threads write the same particle, and each
    /// particle's sum is taken in the same order whatever the number of threads. Symmetry images
    /// are gathered by each particle for itself.
    fn forces_as<S: Shape>(&mut self) {
        let prm = &self.params;
        let kernel = self.kernel;
        let support = kernel.support();
        let body = prm.body.vector::<D>(self.time);
        let relax = if self.time < prm.damping_until {
            prm.damping_rate
        } else {
            0.0
        };
        // moved out for the loop (no copy) so that the pair terms can borrow the rest of self
        let mut acc_v = std::mem::take(&mut self.acc);
        let mut drho_v = std::mem::take(&mut self.drho);
        let p = &self.particles;
        let pairs = self.pair_terms::<S>();
        let ctx = SlabContext {
            pairs: &pairs,
            grid: &self.grid,
            pos: &p.pos,
            sym: &prm.symmetry,
            cell_has_fluid: &self.cell_has_fluid,
            support,
        };
        let acc = &mut acc_v;
        let drho = &mut drho_v;
        acc.par_iter_mut()
            .zip(drho.par_iter_mut())
            .with_min_len(4096)
            .for_each(|(a, d)| {
                *a = SVector::zeros();
                *d = 0.0;
            });
        let n_slabs = ctx.grid.slab_count(support);
        for phase in 0..2 {
            // task t handles slab phase + 2t and writes to it and the next one
            let tasks = n_slabs.saturating_sub(phase).div_ceil(2);
            if tasks == 0 {
                continue;
            }
            let first = ctx.grid.slab_start(phase, support);
            ctx.run_tasks(
                phase,
                0,
                tasks,
                &mut acc[first..],
                &mut drho[first..],
                first,
            );
        }
        let kind = &p.kind;
        let vel = &self.vel_pred;
        acc.par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, a)| {
                if kind[i] == Kind::Fluid {
                    *a += body;
                    if relax > 0.0 {
                        *a -= vel[i] * relax;
                    }
                } else {
                    *a = SVector::zeros();
                }
            });
        self.acc = acc_v;
        self.drho = drho_v;
    }

    /// Second half kick and diagnostics.
    fn finish_kick(&mut self, dt: f64) -> StepStats {
        let rate = self.params.density == DensityMethod::Rate;
        let rho0 = self.params.eos.rho0;
        let band = [
            self.params.density_band[0] * rho0,
            self.params.density_band[1] * rho0,
        ];
        let domain = self.params.domain;
        let acc = &self.acc;
        let drho = &self.drho;
        let rho_pred = &self.rho_pred;
        let p = &mut self.particles;
        let kinds = &p.kind;
        let ids = &p.id;
        let pos = &p.pos;
        p.vel
            .par_iter_mut()
            .zip(p.rho.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .fold(StepStats::default, |mut st, (i, (v, rho))| {
                let kind = kinds[i];
                if rate {
                    *rho += 0.5 * dt * drho[i];
                    if kind == Kind::Fixed {
                        *rho = rho.max(rho0);
                    }
                } else {
                    *rho = rho_pred[i];
                }
                if kind != Kind::Fluid {
                    if !rho.is_finite() && st.fail.is_none() {
                        st.fail = Some((ids[i], FAIL_NONFINITE, *rho));
                    }
                    return st;
                }
                *v += acc[i] * (0.5 * dt);
                let vn = v.norm();
                let an = acc[i].norm();
                let x = &pos[i];
                let fail = if !(vn.is_finite()
                    && an.is_finite()
                    && rho.is_finite()
                    && x.iter().all(|c| c.is_finite()))
                {
                    Some((ids[i], FAIL_NONFINITE, f64::NAN))
                } else if let Some(dom) = domain {
                    let mut out = None;
                    for a in 0..D {
                        let excess = (dom.lo[a] - x[a]).max(x[a] - dom.hi[a]);
                        if excess > dom.tolerance {
                            out = Some((ids[i], FAIL_DOMAIN, excess));
                            break;
                        }
                    }
                    out
                } else {
                    None
                };
                let fail = fail.or_else(|| {
                    if *rho < band[0] || *rho > band[1] {
                        Some((ids[i], FAIL_DENSITY, *rho))
                    } else {
                        None
                    }
                });
                if let Some(f) = fail {
                    if st.fail.is_none_or(|g| f.0 < g.0) {
                        st.fail = Some(f);
                    }
                }
                st.vmax = st.vmax.max(vn);
                st.amax = st.amax.max(an);
                st
            })
            .reduce(StepStats::default, StepStats::merge)
    }

    fn apply_stats(&mut self, st: StepStats) -> Result<(), Instability> {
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
        let mut lim = h / (c0 + self.v_max);
        if self.a_max > 0.0 {
            lim = lim.min((h / self.a_max).sqrt());
        }
        if self.params.mu > 0.0 {
            lim = lim.min(h * h * self.params.eos.rho0 / self.params.mu);
        }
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

    /// Heap bytes held by the particle arrays, scratch buffers and the grid (for the benchmark's
    /// memory-per-particle figure).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let v = size_of::<SVector<f64, D>>();
        let p = &self.particles;
        (p.pos.capacity()
            + p.vel.capacity()
            + self.acc.capacity()
            + self.vel_pred.capacity()
            + self.scratch_v.capacity())
            * v
            + (p.rho.capacity()
                + p.mass.capacity()
                + self.drho.capacity()
                + self.rho_pred.capacity()
                + self.p_over_rho2.capacity()
                + self.inv_rho.capacity()
                + self.scratch_f.capacity())
                * 8
            + (p.kind.capacity()
                + self.scratch_k.capacity()
                + p.group.capacity()
                + self.scratch_u8.capacity()
                + self.cell_has_fluid.capacity())
            + (p.id.capacity() + self.scratch_u32.capacity()) * 4
            + self.grid.heap_bytes()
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

    /// Pressure of particle k (Pa) from its current density.
    pub fn pressure(&self, k: usize) -> f64 {
        self.params.eos.pressure(self.particles.rho[k])
    }

    /// Kernel interpolation of the fluid volume fraction sum_j (m_j/rho_j) W(x - x_j) over fluid
    /// particles, including the images across the given mirror planes (at most two, taken
    /// perpendicular, so their composition is also an image).
    pub fn fluid_fraction(&self, x: &SVector<f64, D>, mirrors: &[Plane<D>]) -> f64 {
        let p = &self.particles;
        let support = self.kernel.support();
        let mut phi = 0.0;
        let mut add_at = |q: &SVector<f64, D>| {
            self.grid.for_each_neighbor(&p.pos, q, support, |j, _, r2| {
                if p.kind[j] == Kind::Fluid {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::shape;
    use crate::particles::group;

    /// A jittered 3D block of fluid above a fixed floor, with a few repulsive particles and a
    /// symmetry plane at x = 0, in random motion.
    fn cloud() -> Simulation<3> {
        let dx = 0.01;
        let mut state = 987654321u64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut p = Particles::<3>::default();
        for i in 0..9 {
            for j in 0..6 {
                for k in -2..7 {
                    let mut x = SVector::<f64, 3>::new(
                        (i as f64 + 0.5) * dx,
                        (j as f64 + 0.5) * dx,
                        (k as f64 + 0.5) * dx,
                    );
                    let (kind, grp) = if k < 0 {
                        (Kind::Fixed, group::WALL)
                    } else if k == 6 && i % 3 == 0 {
                        (Kind::Repulsive, group::OBSTACLE)
                    } else {
                        (Kind::Fluid, group::FLUID)
                    };
                    let mut v = SVector::zeros();
                    if kind == Kind::Fluid {
                        x += SVector::<f64, 3>::new(rnd(), rnd(), rnd()) * (0.3 * dx);
                        x[0] = x[0].abs().max(0.05 * dx);
                        v = SVector::<f64, 3>::new(rnd(), rnd(), rnd()) * 0.5;
                    }
                    let rho = 1000.0 * (1.0 + 0.01 * rnd());
                    p.push(x, v, rho, 1000.0 * dx.powi(3), kind, grp);
                }
            }
        }
        let prm = SimParams::<3> {
            kernel: KernelKind::CubicSpline,
            h: 1.3 * dx,
            dx,
            eos: Tait {
                rho0: 1000.0,
                c0: 20.0,
                gamma: 7.0,
            },
            density: DensityMethod::Rate,
            shepard: false,
            delta: 0.1,
            alpha: 0.05,
            mu: 1.0e-3,
            cfl: 0.2,
            body: BodyForce {
                gravity: 9.81,
                accel: 2.0,
                duration: 1.0,
                ramp: 0.0,
            },
            damping_rate: 0.0,
            damping_until: 0.0,
            walls: vec![],
            symmetry: vec![Plane {
                point: SVector::zeros(),
                normal: SVector::<f64, 3>::new(1.0, 0.0, 0.0),
            }],
            repulsion: Repulsion {
                r0: dx,
                d: 1.0,
                p1: 12,
                p2: 4,
            },
            domain: None,
            density_band: [0.5, 1.5],
            dt_floor: 1e-12,
        };
        Simulation::new(prm, p).unwrap()
    }

    /// The pairwise loop (each pair once, added to both sides, slabs in two phases) equals a
    /// brute-force O(N^2) gather of the same pair equations, images included.
    #[test]
    fn pair_loop_matches_brute_force_gather() {
        let sim = cloud();
        let pairs = sim.pair_terms::<shape::Cubic>();
        let p = &sim.particles;
        let support = sim.kernel.support();
        let body = sim.params.body.vector::<3>(sim.time);
        let mut scale_a: f64 = 0.0;
        let mut scale_d: f64 = 0.0;
        let mut reference = Vec::new();
        for i in 0..p.len() {
            let me = pairs.particle(i, pairs.vel[i]);
            let (mut a, mut d) = (SVector::<f64, 3>::zeros(), 0.0);
            for j in 0..p.len() {
                let mut add = |rij: SVector<f64, 3>, v: SVector<f64, 3>| {
                    let r2 = rij.norm_squared();
                    if r2 < support * support {
                        if let Some(o) = pairs.pair(&me, &pairs.particle(j, v), &rij, r2) {
                            a += o.a_i;
                            d += o.d_i;
                        }
                    }
                };
                if j != i {
                    add(p.pos[i] - p.pos[j], pairs.vel[j]);
                }
                for s in &sim.params.symmetry {
                    add(
                        p.pos[i] - s.mirror_point(&p.pos[j]),
                        s.mirror_vector(&pairs.vel[j]),
                    );
                }
            }
            if p.kind[i] == Kind::Fluid {
                a += body;
            } else {
                a = SVector::zeros();
            }
            scale_a = scale_a.max(a.norm());
            scale_d = scale_d.max(d.abs());
            reference.push((a, d));
        }
        assert!(scale_a > 1.0 && scale_d > 1.0, "the cloud must move");
        for (i, (a, d)) in reference.iter().enumerate() {
            assert!(
                (sim.acc[i] - a).norm() <= 1e-10 * scale_a,
                "particle {i} ({:?}): acceleration {:?} vs brute force {:?}",
                p.kind[i],
                sim.acc[i],
                a
            );
            assert!(
                (sim.drho[i] - d).abs() <= 1e-10 * scale_d,
                "particle {i}: density rate {} vs brute force {d}",
                sim.drho[i]
            );
        }
    }

    /// The force loop gives bit-identical results on 1 and 3 threads.
    #[test]
    fn forces_do_not_depend_on_the_thread_count() {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut sim = cloud();
                for _ in 0..5 {
                    sim.step().unwrap();
                }
                (sim.acc.clone(), sim.drho.clone(), sim.particles.pos.clone())
            })
        };
        assert_eq!(run(1), run(3));
    }
}
