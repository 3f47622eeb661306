//! The weakly-compressible SPH time integrator.
//!
//! One step (kick-drift-kick leapfrog, one force evaluation per step):
//! 1. kick: v_{n+1/2} = v_n + dt/2 a_n, rho_{n+1/2} = rho_n + dt/2 D_n (rate density);
//! 2. drift: x_{n+1} = x_n + dt v_{n+1/2} (plus the particle shift, where a run shifts);
//!    reflective walls and symmetry planes reflect;
//! 3. sort the particles by cell and rebuild the grid;
//! 4. predict v* = v_{n+1/2} + dt/2 a_n, rho* = rho_{n+1/2} + dt/2 D_n (or the summation density);
//! 5. forces: a_{n+1}, D_{n+1} from (x_{n+1}, v*, rho*);
//! 6. kick: v_{n+1} = v_{n+1/2} + dt/2 a_{n+1}, rho_{n+1} = rho_{n+1/2} + dt/2 D_{n+1};
//!    diagnostics (non-finite values, particles outside the domain, density band) and the next
//!    time step dt = C min(h/(c0 + v_max), sqrt(h/|a|_max), h^2/nu).

mod diagnostics;
mod forces;
mod gradient;
mod integration;
mod mdbc;
mod pair;
mod params;
mod shifting;
mod slabs;

pub use params::{
    BodyForce, DensityMethod, Diffusion, Domain, Instability, MovingBody, Plane, Precision,
    Repulsion, SimParams, SolidBox, Wall,
};

use crate::sph::kernel::Kernel;
use crate::sph::neighbours::CellGrid;
use crate::sph::pair_lists::PairLists;
use crate::sph::particles::{apply_perm, Kind, Particles};
use nalgebra::SVector;
use serde::Serialize;

/// Wall time spent in each phase of the steps (s): neighbour search (cell sort and grid),
/// density (prediction, and the summation pass where used), forces (the interaction loop with the
/// continuity equation), integration (kicks, drift, walls, diagnostics).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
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

/// How many time steps each limit of dt = C min(h/(c0 + v_max), sqrt(h/a_max), h^2 rho0/mu)
/// has set (the first, computed at t = 0, included; the step that lands on the end time is
/// shortened and still counted by its limit).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq, Eq)]
pub struct DtBounds {
    /// the acoustic CFL limit h/(c0 + v_max)
    pub cfl: u64,
    /// the force limit sqrt(h/a_max)
    pub force: u64,
    /// the viscous limit h^2 rho0/mu
    pub viscous: u64,
}

impl DtBounds {
    fn count(&mut self, bound: u8) {
        match bound {
            0 => self.cfl += 1,
            1 => self.force += 1,
            _ => self.viscous += 1,
        }
    }
}

/// A running simulation.
pub struct Simulation<const D: usize> {
    /// resolved parameters
    pub params: SimParams<D>,
    /// the kernel
    pub kernel: Kernel<D>,
    /// the particles (sorted by cell after every step)
    pub particles: Particles<D>,
    /// the neighbour grid of the last sort, valid for the current positions (its slack is how
    /// far a particle may have moved since)
    pub grid: CellGrid<D>,
    /// the pair lists of the last sort
    pub lists: PairLists,
    /// how far (m) any particle may have moved since the last sort
    moved: f64,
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
    /// how many time steps each limit of dt has set
    pub dt_bounds: DtBounds,
    acc: Vec<SVector<f64, D>>,
    drho: Vec<f64>,
    vel_pred: Vec<SVector<f64, D>>,
    rho_pred: Vec<f64>,
    p_over_rho2: Vec<f64>,
    /// 1/rho of the predicted density
    inv_rho: Vec<f64>,
    /// the renormalised gradient of the predicted density, for Antuono's diffusion (empty with
    /// the other terms)
    grad_rho: Vec<SVector<f64, D>>,
    /// the matrices L^-1 of those gradients' renormalisation (scratch; empty with the other
    /// terms)
    grad_l: Vec<nalgebra::SMatrix<f64, D, D>>,
    /// the concentration gradients grad C of particle shifting at the last force evaluation
    /// (zero at the free surface and for walls; empty without shifting)
    shift_grad: Vec<SVector<f64, D>>,
    /// the position divergences of those gradients' free-surface test (scratch; empty without
    /// shifting)
    shift_div: Vec<f64>,
    /// the predicted state packed in f32 for the mixed-precision force loop (empty in f64)
    packed: Vec<pair::Partner<f32, D>>,
    /// the positions relative to the grid's centre in f32, for the mixed loop (empty in f64)
    pos32: Vec<[f32; 4]>,
    /// the mixed loop's f32 accumulators of acceleration and density rate (empty in f64)
    acc32: Vec<[f32; 4]>,
    /// whether any particle is a repulsive one (their pairs are computed in f64)
    has_repulsive: bool,
    /// per grid cell: does it hold a fluid particle (lets wall particles far from the liquid
    /// skip their neighbour loop)
    cell_has_fluid: Vec<bool>,
    /// mDBC: the wet wall particles and the fluid near their ghost nodes (empty with DBC)
    ghost_lists: mdbc::GhostLists<D>,
    scratch_k: Vec<Kind>,
    scratch_u8: Vec<u8>,
    scratch_u32: Vec<u32>,
}

impl<const D: usize> Simulation<D> {
    /// Set up a simulation and evaluate the forces at t = 0.
    pub fn new(mut params: SimParams<D>, mut particles: Particles<D>) -> Result<Self, Instability> {
        particles.shrink_to_fit();
        let kernel = Kernel::<D>::new(params.kernel, params.h);
        let n = particles.len();
        let has_repulsive = particles.kind.contains(&Kind::Repulsive);
        // the lanes compute neither the repulsive force nor Antuono's gradients: such a run
        // computes in f64, and its parameters say so (metrics report what ran)
        if has_repulsive || params.diffusion == Diffusion::Antuono {
            params.precision = Precision::F64;
        }
        let mut sim = Simulation {
            // cells of one list radius (support + skin): with half-size cells the row-trimmed
            // query scans fewer candidates, but on the 3D tank it was not faster (bench tank-3d,
            // 2 cores)
            grid: CellGrid::new(kernel.support() * (1.0 + params.skin)),
            lists: PairLists::default(),
            moved: 0.0,
            kernel,
            particles,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            v_max: 0.0,
            a_max: 0.0,
            timings: StepTimings::default(),
            dt_bounds: DtBounds::default(),
            acc: vec![SVector::zeros(); n],
            drho: vec![0.0; n],
            vel_pred: vec![SVector::zeros(); n],
            rho_pred: vec![0.0; n],
            p_over_rho2: vec![0.0; n],
            inv_rho: vec![0.0; n],
            grad_rho: Vec::new(),
            grad_l: Vec::new(),
            shift_grad: Vec::new(),
            shift_div: Vec::new(),
            packed: Vec::new(),
            pos32: Vec::new(),
            acc32: Vec::new(),
            has_repulsive,
            cell_has_fluid: Vec::new(),
            ghost_lists: mdbc::GhostLists::default(),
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
        if !sim.params.ghosts.is_empty() {
            sim.mdbc();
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

    /// Sort the particles by cell and rebuild the grid and the pair lists (public for the
    /// benchmarks). The predicted state is left stale: `predict` follows every sort.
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
        let radius = self.list_radius();
        let perm = self.grid.perm();
        let p = &mut self.particles;
        // the predicted state is recomputed after every sort (`predict`), so its arrays serve
        // as the scratch of the permutation: no extra 4 D + 8 bytes per particle
        apply_perm(&mut p.pos, perm, &mut self.vel_pred);
        apply_perm(&mut p.vel, perm, &mut self.vel_pred);
        apply_perm(&mut self.acc, perm, &mut self.vel_pred);
        apply_perm(&mut p.rho, perm, &mut self.rho_pred);
        apply_perm(&mut p.mass, perm, &mut self.rho_pred);
        apply_perm(&mut self.drho, perm, &mut self.rho_pred);
        apply_perm(&mut p.kind, perm, &mut self.scratch_k);
        apply_perm(&mut p.group, perm, &mut self.scratch_u8);
        apply_perm(&mut p.id, perm, &mut self.scratch_u32);
        let ncell = self.grid.cell_count();
        self.cell_has_fluid.clear();
        self.cell_has_fluid.resize(ncell, false);
        for c in 0..ncell {
            self.cell_has_fluid[c] = p.kind[self.grid.cell_range(c)].contains(&Kind::Fluid);
        }
        let sym = &self.params.symmetry;
        self.lists.build(
            &self.grid,
            &p.pos,
            &p.kind,
            &self.cell_has_fluid,
            sym.len(),
            |k, x| (sym[k].distance(x) < radius).then(|| sym[k].mirror_point(x)),
            radius,
        );
        if !self.params.ghosts.is_empty() {
            self.build_ghost_lists();
        }
        self.moved = 0.0;
        Ok(())
    }

    /// The skin of the pair lists (m).
    pub fn skin(&self) -> f64 {
        self.params.skin * self.kernel.support()
    }

    /// The radius of the pair lists: kernel support + skin (m).
    pub fn list_radius(&self) -> f64 {
        self.kernel.support() + self.skin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::options::SolverOptions;
    use crate::sph::particles::group;

    /// A jittered 3D block of fluid above a fixed floor, with a few repulsive particles and a
    /// symmetry plane at x = 0, in random motion.
    fn cloud() -> Simulation<3> {
        cloud_with(true)
    }

    /// The cloud computed in mixed precision: its repulsive particles made fixed boundary
    /// particles (the mixed loop computes fixed boundaries only; with repulsive particles a
    /// run keeps the f64 loop, tested below).
    fn mixed_cloud() -> Simulation<3> {
        let sim = cloud_with(true);
        let mut prm = sim.params.clone();
        prm.precision = Precision::Mixed;
        let mut p = sim.particles.clone();
        for k in p.kind.iter_mut() {
            if *k == Kind::Repulsive {
                *k = Kind::Fixed;
            }
        }
        Simulation::new(prm, p).unwrap()
    }

    /// The cloud, with or without its symmetry plane.
    fn cloud_with(symmetry: bool) -> Simulation<3> {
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
        // the solver's defaults but h = 1.3 dx, c0 = 20 m/s, more artificial viscosity,
        // no-slip walls (every term of the pair equations is on), Fourtakas diffusion, a wide
        // density band and no dt floor to speak of
        let opts = SolverOptions {
            h_ratio: 1.3,
            alpha: 0.05,
            no_slip: true,
            density_band: [0.5, 1.5],
            ..SolverOptions::default()
        };
        let body = BodyForce {
            gravity: 9.81,
            accel: 2.0,
            duration: 1.0,
            ramp: 0.0,
        };
        let rep = Repulsion::monaghan(dx, 1.0);
        let mut prm = opts.params::<3>(Diffusion::Fourtakas, dx, 20.0, body, rep, None);
        prm.dt_floor = 1e-12;
        if symmetry {
            prm.symmetry = vec![Plane {
                point: SVector::zeros(),
                normal: SVector::<f64, 3>::new(1.0, 0.0, 0.0),
            }];
        }
        Simulation::new(prm, p).unwrap()
    }

    /// The textbook sums of one particle: acceleration and density rate of particle i from
    /// every particle j and every mirror image, from the equations as the papers write them
    /// (Monaghan 1992 momentum, continuity and artificial viscosity, Morris et al. 1997
    /// viscosity, Molteni & Colagrossi 2009 density diffusion, Monaghan 1994 repulsion), with
    /// the predicted state the force loop reads, written without the pair terms' algebra.
    #[allow(clippy::needless_range_loop)] // j indexes several arrays and the images
    fn textbook_sums(sim: &Simulation<3>, i: usize) -> (SVector<f64, 3>, f64) {
        let p = &sim.particles;
        let prm = &sim.params;
        let k = &sim.kernel;
        let h = k.h();
        let c0 = prm.eos.c0;
        let (vel, rho) = (&sim.vel_pred, &sim.rho_pred);
        let press = |m: usize| prm.eos.pressure(rho[m]);
        let (mut a, mut d) = (SVector::<f64, 3>::zeros(), 0.0);
        let fluid_i = p.kind[i] == Kind::Fluid;
        let mut add = |j: usize, xj: SVector<f64, 3>, vj: SVector<f64, 3>| {
            let rij = p.pos[i] - xj;
            let r = rij.norm();
            if r == 0.0 || r >= k.support() {
                return;
            }
            let fluid_j = p.kind[j] == Kind::Fluid;
            if p.kind[i] == Kind::Repulsive || p.kind[j] == Kind::Repulsive {
                let rep = &prm.repulsion;
                if fluid_i && p.kind[j] == Kind::Repulsive && r < rep.r0 {
                    let q = rep.r0 / r;
                    a += rij / (r * r) * rep.d * (q.powi(rep.p1) - q.powi(rep.p2));
                }
                return;
            }
            if !fluid_i && !fluid_j {
                return;
            }
            let grad = rij / r * k.dw_dr(r);
            let vij = vel[i] - vj;
            let mj = p.mass[j];
            d += mj * vij.dot(&grad);
            if fluid_i && fluid_j {
                // Fourtakas et al. 2019: the density difference less its hydrostatic part
                // under the felt body force f, rho0 f . (x_j - x_i) / c0^2
                let f = prm.body.vector::<3>(sim.time);
                let hydro = prm.eos.rho0 * f.dot(&(-rij)) / (c0 * c0);
                let psi =
                    2.0 * (rho[j] - rho[i] - hydro) * (-rij).dot(&grad) / (r * r + 0.01 * h * h);
                d += prm.delta * h * c0 * psi * mj / rho[j];
            }
            if fluid_i {
                a -= grad * mj * (press(i) / (rho[i] * rho[i]) + press(j) / (rho[j] * rho[j]));
                let vr = vij.dot(&rij);
                if vr < 0.0 {
                    let mu = h * vr / (r * r + 0.01 * h * h);
                    let pi_ij = -prm.alpha * c0 * mu / (0.5 * (rho[i] + rho[j]));
                    a -= grad * mj * pi_ij;
                }
                // no-slip walls: the wall velocity mirrored, 2 v_w - v_i, doubles the shear
                let shear = if !fluid_j && prm.no_slip { 2.0 } else { 1.0 };
                a += vij
                    * (shear * mj * 2.0 * prm.mu * rij.dot(&grad)
                        / (rho[i] * rho[j] * (r * r + 0.01 * h * h)));
            }
        };
        for j in 0..p.len() {
            if j != i {
                add(j, p.pos[j], vel[j]);
            }
            for s in &prm.symmetry {
                add(j, s.mirror_point(&p.pos[j]), s.mirror_vector(&vel[j]));
            }
        }
        if fluid_i {
            a += prm.body.vector::<3>(sim.time);
        } else {
            a = SVector::zeros();
        }
        (a, d)
    }

    /// The pairwise loop (each pair once, added to both sides, slabs in two phases, symmetry
    /// images) equals the O(N^2) textbook sums of every particle.
    #[test]
    fn pair_loop_matches_the_textbook_equations() {
        let sim = cloud();
        let p = &sim.particles;
        let reference: Vec<_> = (0..p.len()).map(|i| textbook_sums(&sim, i)).collect();
        let scale_a = reference.iter().map(|r| r.0.norm()).fold(0.0, f64::max);
        let scale_d = reference.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        assert!(scale_a > 1.0 && scale_d > 1.0, "the cloud must move");
        for (i, (a, d)) in reference.iter().enumerate() {
            assert!(
                (sim.acc[i] - a).norm() <= 1e-10 * scale_a,
                "particle {i} ({:?}): acceleration {:?} vs textbook {:?}",
                p.kind[i],
                sim.acc[i],
                a
            );
            assert!(
                (sim.drho[i] - d).abs() <= 1e-10 * scale_d,
                "particle {i}: density rate {} vs textbook {d}",
                sim.drho[i]
            );
        }
    }

    /// Between two sorts the pair lists hold every pair closer than the support: with every
    /// fluid particle moved by up to just under half the skin (a wide skin, so across cells)
    /// after the lists were built, the loop over the lists and the slack-widened grid still
    /// equal the textbook sums, and the step's rebuild test keeps the lists.
    #[test]
    fn pair_lists_hold_every_pair_until_the_next_sort() {
        let mut sim = cloud();
        sim.params.skin = 0.8;
        sim.sort().unwrap();
        let half_skin = 0.5 * sim.skin();
        let mut state = 12345u64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut moved = 0.0f64;
        for i in 0..sim.particles.len() {
            if sim.particles.kind[i] == Kind::Fluid {
                let d = SVector::<f64, 3>::new(rnd(), rnd(), rnd()).normalize()
                    * (0.99 * half_skin * rnd().abs());
                sim.particles.pos[i] += d;
                sim.particles.pos[i][0] = sim.particles.pos[i][0].abs();
                moved = moved.max(d.norm());
            }
        }
        assert!(moved > 0.9 * half_skin && moved > sim.params.dx, "{moved}");
        sim.moved = moved;
        sim.grid.set_slack(moved);
        sim.predict(0.0);
        sim.compute_forces();
        let p = &sim.particles;
        let reference: Vec<_> = (0..p.len()).map(|i| textbook_sums(&sim, i)).collect();
        let scale_a = reference.iter().map(|r| r.0.norm()).fold(0.0, f64::max);
        let scale_d = reference.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        for (i, (a, d)) in reference.iter().enumerate() {
            assert!((sim.acc[i] - a).norm() <= 1e-10 * scale_a, "particle {i}");
            assert!((sim.drho[i] - d).abs() <= 1e-10 * scale_d, "particle {i}");
        }
        // the summation density through the slack-widened grid sees the same neighbours
        let n_grid: usize = (0..p.len())
            .map(|i| {
                let mut n = 0;
                sim.grid
                    .for_each_neighbor(&p.pos, &p.pos[i], sim.kernel.support(), |_, _, _| n += 1);
                n
            })
            .sum();
        let n_brute = crate::sph::neighbours::brute_force_pairs(&p.pos, sim.kernel.support()).len();
        assert_eq!(n_grid, 2 * n_brute + p.len());
    }

    /// `fluid_force` is the rate of change of the liquid's momentum: over leapfrog steps the
    /// momentum changes by exactly the trapezoidal impulse sum dt (F_n + F_n+1)/2 (no wall or
    /// plane reflects a particle here).
    #[test]
    fn fluid_force_is_the_momentum_rate() {
        let mut sim = cloud_with(false);
        let p0 = sim.momentum();
        let mut impulse = SVector::<f64, 3>::zeros();
        for _ in 0..20 {
            let (dt, f0) = (sim.dt, sim.fluid_force());
            sim.step().unwrap();
            impulse += (f0 + sim.fluid_force()) * (0.5 * dt);
        }
        let dp = sim.momentum() - p0;
        assert!(dp.norm() > 1e-6, "the liquid must be pushed: {dp:?}");
        assert!(
            (dp - impulse).norm() <= 1e-9 * dp.norm(),
            "momentum change {dp:?} against the impulse {impulse:?}"
        );
    }

    /// Every time step is set by one of the three limits, and the one counted is the smallest.
    #[test]
    fn each_step_counts_the_limit_that_set_it() {
        let mut sim = cloud();
        for _ in 0..10 {
            sim.step().unwrap();
        }
        let b = sim.dt_bounds;
        assert_eq!(b.cfl + b.force + b.viscous, sim.steps + 1, "{b:?}");
        // the cloud moves slowly against c0 = 20 m/s: the acoustic limit sets every step
        // unless the force limit is smaller; check the last one against the formulas
        let h = sim.kernel.h();
        let cfl = h / (sim.params.eos.c0 + sim.v_max);
        let force = (h / sim.a_max).sqrt();
        let viscous = h * h * sim.params.eos.rho0 / sim.params.mu;
        let want = cfl.min(force).min(viscous);
        assert_eq!(sim.dt, sim.params.cfl * want);
    }

    /// The mixed-precision loop (f32 pairs, eight lanes, f32 accumulators; images in f64)
    /// equals the textbook sums to f32 rounding: within 5e-6 of the largest acceleration and
    /// density rate (3.6e-7 and 1.9e-7 measured; a missing or doubled term, or the pairs of a
    /// particle's last, partly filled lanes left out, is off by 1e-2 or more), with the
    /// symmetry plane, the walls and the Fourtakas diffusion on.
    #[test]
    fn mixed_pair_loop_matches_the_textbook_equations() {
        let sim = mixed_cloud();
        assert!(sim.mixed());
        let p = &sim.particles;
        let reference: Vec<_> = (0..p.len()).map(|i| textbook_sums(&sim, i)).collect();
        let scale_a = reference.iter().map(|r| r.0.norm()).fold(0.0, f64::max);
        let scale_d = reference.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        assert!(scale_a > 1.0 && scale_d > 1.0, "the cloud must move");
        let (mut worst_a, mut worst_d) = (0.0f64, 0.0f64);
        for (i, (a, d)) in reference.iter().enumerate() {
            let ea = (sim.acc[i] - a).norm() / scale_a;
            let ed = (sim.drho[i] - d).abs() / scale_d;
            assert!(
                ea <= 5e-6 && ed <= 5e-6,
                "particle {i} ({:?}): acceleration {:?} vs textbook {a:?}, density rate {} vs {d}",
                p.kind[i],
                sim.acc[i],
                sim.drho[i]
            );
            worst_a = worst_a.max(ea);
            worst_d = worst_d.max(ed);
        }
        // and it is f32, not f64: the errors are of f32 rounding, not zero
        assert!(worst_a > 1e-9 && worst_d > 1e-9, "{worst_a:e} {worst_d:e}");
    }

    /// A run with repulsive particles keeps the f64 loop whatever `precision` says, and gives
    /// the f64 run's results bit for bit.
    #[test]
    fn repulsive_particles_keep_the_f64_loop() {
        let f64_run = cloud();
        let mut prm = f64_run.params.clone();
        prm.precision = Precision::Mixed;
        let mixed = Simulation::new(prm, cloud_with(true).particles.clone()).unwrap();
        assert!(!mixed.mixed());
        // and its parameters (what eval's metrics.json reports) say what ran
        assert_eq!(mixed.params.precision, Precision::F64);
        assert_eq!(f64_run.acc, mixed.acc);
        assert_eq!(f64_run.drho, mixed.drho);
    }

    /// A file that names no precision runs its pairs in mixed precision in 3D and in f64 in
    /// 2D (the faster of the two in each); one that names it gets it.
    #[test]
    fn precision_defaults_to_mixed_in_3d_and_f64_in_2d() {
        let body = BodyForce {
            gravity: 9.81,
            accel: 1.0,
            duration: 1.0,
            ramp: 0.0,
        };
        let rep = Repulsion::monaghan(0.005, 1.0);
        let fourtakas = Diffusion::Fourtakas;
        let unset = SolverOptions::default();
        assert_eq!(unset.precision, None);
        let p3 = unset.params::<3>(fourtakas, 0.005, 10.0, body, rep, None);
        let p2 = unset.params::<2>(fourtakas, 0.005, 10.0, body, rep, None);
        assert_eq!(
            (p3.precision, p2.precision),
            (Precision::Mixed, Precision::F64)
        );
        for named in [Precision::F64, Precision::Mixed] {
            let o = SolverOptions {
                precision: Some(named),
                ..SolverOptions::default()
            };
            assert_eq!(
                o.params::<3>(fourtakas, 0.005, 10.0, body, rep, None)
                    .precision,
                named
            );
            assert_eq!(
                o.params::<2>(fourtakas, 0.005, 10.0, body, rep, None)
                    .precision,
                named
            );
        }
    }

    /// Five steps of the simulation `make` builds, on `threads` threads: accelerations,
    /// density rates and positions.
    #[allow(clippy::type_complexity)]
    fn five_steps_on(
        threads: usize,
        make: fn() -> Simulation<3>,
    ) -> (Vec<SVector<f64, 3>>, Vec<f64>, Vec<SVector<f64, 3>>) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = make();
            for _ in 0..5 {
                sim.step().unwrap();
            }
            (sim.acc.clone(), sim.drho.clone(), sim.particles.pos.clone())
        })
    }

    /// The mixed loop gives bit-identical results on 1 and 3 threads.
    #[test]
    fn mixed_forces_do_not_depend_on_the_thread_count() {
        assert_eq!(five_steps_on(1, mixed_cloud), five_steps_on(3, mixed_cloud));
    }

    /// The cloud with particle shifting (A = 2).
    fn shifting_cloud() -> Simulation<3> {
        let sim = cloud();
        let mut prm = sim.params.clone();
        prm.shifting = 2.0;
        Simulation::new(prm, cloud().particles.clone()).unwrap()
    }

    /// Shifting gives bit-identical results on 1 and 3 threads, and it moves the particles
    /// (the positions differ from the unshifted run's).
    #[test]
    fn shifting_does_not_depend_on_the_thread_count() {
        let one = five_steps_on(1, shifting_cloud);
        assert_eq!(one, five_steps_on(3, shifting_cloud));
        assert_ne!(one.2, five_steps_on(1, cloud).2);
    }

    /// The force loop gives bit-identical results on 1 and 3 threads.
    #[test]
    fn forces_do_not_depend_on_the_thread_count() {
        assert_eq!(five_steps_on(1, cloud), five_steps_on(3, cloud));
    }
}
