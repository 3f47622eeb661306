//! Solver options as written in design and scene files (`[solver]`), and their resolution
//! into the integrator's [`SimParams`](crate::sph::solver::SimParams).

use crate::sph::kernel::KernelKind;
use crate::sph::solver::{
    BodyForce, DensityMethod, Diffusion, Domain, Precision, Repulsion, SimParams,
};
use serde::{Deserialize, Serialize};

/// How tank walls and baffles are modelled.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryMethod {
    /// fixed boundary particles, as many layers as the kernel support needs (dynamic boundary
    /// conditions, DBC; the default before session 27)
    FixedParticles,
    /// Monaghan (1994) repulsive particles, one layer
    Repulsive,
    /// tank walls as reflective planes with damping; baffles stay fixed particles
    Reflective,
    /// fixed boundary particles whose density is the liquid's at their ghost node, their
    /// mirror image across the wall face (modified DBC, English et al. 2022, Comput. Part.
    /// Mech. 9, 1), with the tank's faces also reflective planes and the baffle plates
    /// reflective boxes (their holes open) so that no particle creeps through a wall or into a
    /// plate; the middle layer of a baffle plate with an odd number of layers stays DBC
    /// (default: the boundary that reads the steady tilt at the wall within 1 % at 5 mm)
    #[default]
    Mdbc,
}

impl BoundaryMethod {
    /// The key's value in a `[solver]` table (`boundary = "..."`).
    pub fn key(self) -> &'static str {
        match self {
            BoundaryMethod::FixedParticles => "fixed-particles",
            BoundaryMethod::Repulsive => "repulsive",
            BoundaryMethod::Reflective => "reflective",
            BoundaryMethod::Mdbc => "mdbc",
        }
    }

    /// How a report names the walls this model makes.
    pub fn walls(self) -> &'static str {
        match self {
            BoundaryMethod::FixedParticles => "DBC walls (fixed boundary particles)",
            BoundaryMethod::Repulsive => "repulsive-particle walls",
            BoundaryMethod::Reflective => "reflective walls",
            BoundaryMethod::Mdbc => "mDBC walls",
        }
    }
}

/// Solver options. All have defaults.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    /// kernel: cubic-spline (default), wendland-c2, poly6, spiky, lucy, gaussian
    pub kernel: KernelKind,
    /// smoothing length over particle spacing h/dx; default 1.2
    pub h_ratio: f64,
    /// density approach: rate (default) or summation
    pub density: DensityMethod,
    /// Shepard normalisation of the summation density by sum (m_j/rho_j) W_ij with the previous
    /// densities; default false (with equal masses it only filters the previous densities)
    pub shepard: bool,
    /// delta-SPH density diffusion coefficient (rate density); default 0.1, 0 allowed
    pub delta: f64,
    /// the density diffusion term: `fourtakas` (hydrostatic part removed, the default of
    /// designs and scenes), `molteni-colagrossi`, or `antuono` (renormalised delta-SPH, f64
    /// only; see [`Diffusion`] and [`SolverOptions::params`])
    pub diffusion: Option<Diffusion>,
    /// Monaghan artificial viscosity alpha; default 0.01, 0 allowed
    pub alpha: f64,
    /// dynamic viscosity mu (Pa s) of the Morris laminar term; default 1.0e-3 (water), 0 allowed
    pub viscosity: f64,
    /// no-slip walls: the laminar term between the liquid and a wall particle takes the wall's
    /// velocity mirrored through the wall particle, 2 v_wall - v_liquid (Morris et al. 1997 with
    /// equal distances to the wall), which doubles the wall's shear; default false (the wall
    /// particle's own velocity)
    pub no_slip: bool,
    /// rest density rho0 (kg/m^3); default 1000
    pub rho0: f64,
    /// Tait exponent gamma; default 7
    pub gamma: f64,
    /// speed of sound c0 (m/s); default: c0_factor x the expected maximum speed
    pub c0: Option<f64>,
    /// c0 over the expected maximum speed, used when c0 is not given; default 10
    pub c0_factor: f64,
    /// Courant number C of dt = C min(h/(c0+v_max), sqrt(h/a_max), h^2/nu); default 0.2
    /// (0.3 was measured and not taken: results/bench/README.md, "The 3D default and the
    /// Courant number")
    pub cfl: f64,
    /// allowed fluid density band as fractions of rho0; default [0.7, 1.3]
    pub density_band: [f64; 2],
    /// the run stops if dt falls below this fraction of the initial C h/c0; default 1e-3
    pub dt_floor_ratio: f64,
    /// skin of the pair lists as a fraction of the kernel support: pairs within
    /// support x (1 + skin) are listed, and the particles are re-sorted and the lists rebuilt
    /// when a particle may have moved half the skin; 0 rebuilds every step; default 0.1.
    /// Changes the rounding of the results only (the same pairs are computed)
    pub neighbour_skin: f64,
    /// the float type of the force loop's pairs: `f64` or `mixed` (f32 pairs, f64 positions
    /// and sums; see [`Precision`]); default `mixed` in 3D (1.5x faster, within 0.5 % of f64)
    /// and `f64` in 2D (where the lanes are slower: too few pairs a particle). Unset, a
    /// search's fingerprint holds the default of each stage's dimension
    #[serde(skip_serializing_if = "Option::is_none")]
    pub precision: Option<Precision>,
    /// particle shifting (Lind et al. 2012, J. Comput. Phys. 231, 1499): each step every liquid
    /// particle away from the free surface also moves by -A h |v| dt grad C, C the particle
    /// concentration sum_j V_j W_ij over the liquid and the fixed wall particles (Skillen et al.
    /// 2013's diffusivity), faded in below the free surface and at most 0.1 dx a step, as
    /// DualSPHysics does. The value is A (dimensionless, in [0, 6]; 2 is DualSPHysics's);
    /// unset or 0: no shifting (the default), and left out of a search's fingerprint
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shifting: Option<f64>,
    /// walls and baffles: mdbc (default), fixed-particles, repulsive, reflective
    pub boundary: BoundaryMethod,
    /// fraction of normal velocity lost at a reflective wall; default 0.1
    pub wall_damping: f64,
    /// velocity relaxation rate (1/s) for steady-state runs; default 0 (off)
    pub damping_rate: f64,
    /// relaxation applies while t < damping_until (s); default 0
    pub damping_until: f64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            kernel: KernelKind::CubicSpline,
            h_ratio: 1.2,
            density: DensityMethod::Rate,
            shepard: false,
            delta: 0.1,
            diffusion: None,
            alpha: 0.01,
            viscosity: 1.0e-3,
            no_slip: false,
            rho0: 1000.0,
            gamma: 7.0,
            c0: None,
            c0_factor: 10.0,
            cfl: 0.2,
            density_band: [0.7, 1.3],
            dt_floor_ratio: 1e-3,
            neighbour_skin: 0.1,
            precision: None,
            shifting: None,
            boundary: BoundaryMethod::Mdbc,
            wall_damping: 0.1,
            damping_rate: 0.0,
            damping_until: 0.0,
        }
    }
}

/// The largest Courant number measured to hold with mDBC walls: the stability matrix's no-baffle
/// tank at dx = 3 mm leaves the density band at CFL 0.4 and holds at 0.35 and 0.3
/// (results/stability-mdbc/report.md, case cfl-0.4; README, "Convergence and stability").
pub const MDBC_CFL_LIMIT: f64 = 0.35;

impl SolverOptions {
    /// Settings that run but that a measured study found unsafe, one line each naming the key,
    /// its value and the study (the commands that load a design print them as warnings; empty
    /// when there are none). Today: `cfl` above [`MDBC_CFL_LIMIT`] with `boundary = "mdbc"`.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.boundary == BoundaryMethod::Mdbc && self.cfl > MDBC_CFL_LIMIT {
            w.push(format!(
                "solver.cfl = {} with boundary = \"mdbc\": the stability matrix's no-baffle tank at dx = 3 mm leaves the density band at CFL 0.4 with mDBC walls and holds at {MDBC_CFL_LIMIT} (results/stability-mdbc/report.md); keep cfl <= {MDBC_CFL_LIMIT}",
                self.cfl
            ));
        }
        w
    }

    /// The solver parameters these options give at spacing `dx` with speed of sound `c0` (no
    /// walls or symmetry planes: the caller adds them). `diffusion` is the default term of the
    /// caller's kind of input when the file does not name one.
    pub fn params<const D: usize>(
        &self,
        diffusion: Diffusion,
        dx: f64,
        c0: f64,
        body: BodyForce,
        repulsion: Repulsion,
        domain: Option<Domain<D>>,
    ) -> SimParams<D> {
        let h = self.h_ratio * dx;
        SimParams {
            kernel: self.kernel,
            h,
            dx,
            eos: crate::sph::equations::Tait {
                rho0: self.rho0,
                c0,
                gamma: self.gamma,
            },
            density: self.density,
            shepard: self.shepard,
            delta: self.delta,
            diffusion: self.diffusion.unwrap_or(diffusion),
            alpha: self.alpha,
            mu: self.viscosity,
            no_slip: self.no_slip,
            cfl: self.cfl,
            body,
            damping_rate: self.damping_rate,
            damping_until: self.damping_until,
            walls: Vec::new(),
            symmetry: Vec::new(),
            bodies: Vec::new(),
            repulsion,
            domain,
            density_band: self.density_band,
            dt_floor: self.dt_floor_ratio * self.cfl * h / c0,
            skin: self.neighbour_skin,
            precision: self.precision.unwrap_or(Precision::default_for(D)),
            shifting: self.shifting.unwrap_or(0.0),
            ghosts: Vec::new(),
            solids: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::BoundaryMethod;

    /// `key()` is the value a `[solver]` table takes (the serde name), for every model.
    #[test]
    fn boundary_keys_are_the_file_values() {
        for b in [
            BoundaryMethod::FixedParticles,
            BoundaryMethod::Repulsive,
            BoundaryMethod::Reflective,
            BoundaryMethod::Mdbc,
        ] {
            assert_eq!(serde_json::to_value(b).unwrap(), b.key());
            let back: BoundaryMethod = serde_json::from_value(b.key().into()).unwrap();
            assert_eq!(back, b);
        }
    }

    /// A Courant number above the limit measured for mDBC warns with mDBC walls only, and the
    /// line names the key, the value and the limit.
    #[test]
    fn a_courant_number_past_mdbc_limit_warns() {
        use super::{SolverOptions, MDBC_CFL_LIMIT};
        let at = |boundary, cfl| SolverOptions {
            boundary,
            cfl,
            ..SolverOptions::default()
        };
        assert!(SolverOptions::default().warnings().is_empty());
        assert!(at(BoundaryMethod::Mdbc, MDBC_CFL_LIMIT)
            .warnings()
            .is_empty());
        let w = at(BoundaryMethod::Mdbc, 0.4).warnings();
        assert_eq!(w.len(), 1);
        assert!(
            w[0].contains("solver.cfl = 0.4") && w[0].contains("keep cfl <= 0.35"),
            "{w:?}"
        );
        assert!(at(BoundaryMethod::FixedParticles, 0.4)
            .warnings()
            .is_empty());
    }
}
