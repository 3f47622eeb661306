//! `sloshing-opt stability`: a shipped matrix of stiff and extreme cases, each run to its end
//! time or to a diagnosed failure, with the checks an engineer needs to trust a run: density
//! deviation, volume drift, the largest speed against the speed of sound (the CFL speed), fluid
//! particles that entered a wall or a baffle, and the energy balance (kinetic + potential energy
//! against the work of the felt acceleration).
//!
//! The matrix runs in 2D on the Rajagounder tank (the search's screening dimension); every case
//! is a design built from a shipped base design with the changes listed in its description.

use crate::io::atomic::write_atomic;
use crate::sph::kernel::KernelKind;
use crate::sph::options::BoundaryMethod;
use crate::sph::particles::Kind;
use crate::sph::solver::Simulation;
use crate::tank::design::Design;
use crate::tank::generator::{generate, Realised};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

const NO_BAFFLE: &str = include_str!("../../designs/rajagounder-no-baffle.toml");
const TALL_BAFFLE: &str = include_str!("../../designs/convergence/one-tall-baffle.toml");
const SHORT_BAFFLES: &str = include_str!("../../designs/convergence/three-short-baffles.toml");

/// The outcome a case is expected to have; the case passes only with that outcome.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Expect {
    /// stays stable, leaks no particle and drifts less than 0.5 % in volume
    Hold,
    /// runs to the end but creates energy: the matrix must diagnose it as unphysical
    Unphysical,
    /// the solver must stop with a diagnosis (time, particle, quantity)
    Unstable,
}

impl Expect {
    fn name(self) -> &'static str {
        match self {
            Expect::Hold => "hold",
            Expect::Unphysical => "unphysical (diagnosed)",
            Expect::Unstable => "unstable (diagnosed)",
        }
    }
}

/// One case of the matrix.
#[derive(Clone, Debug)]
pub struct Case {
    /// name (used on the command line)
    pub name: &'static str,
    /// what is changed from the base design
    pub what: &'static str,
    /// the expected outcome in the full matrix (dx = 3 mm)
    pub expect: Expect,
    /// the expected outcome in the quick subset (dx = 6 mm), where it differs
    pub expect_quick: Expect,
    /// in the quick subset (CI)
    pub quick: bool,
}

impl Case {
    /// The expected outcome of the full matrix or of the quick subset.
    pub fn expected(&self, quick: bool) -> Expect {
        if quick {
            self.expect_quick
        } else {
            self.expect
        }
    }
}

/// The matrix. Every case states its outcome, measured by `sloshing-opt stability` (full, 3 mm)
/// and `--quick` (6 mm): all hold except the inviscid run, which leaves the density band
/// [0.7, 1.3] rho0 at both dx since the exact tank at every dx (at 3 mm at t = 0.70 s; with
/// measurement v1 it created 14.5 % energy at 3 mm, diagnosed as unphysical), and the rate
/// density with the Spiky kernel,
/// which at 6 mm leaves the density band near the floor at t = 0.76 s with the Fourtakas
/// diffusion (it held with Molteni-Colagrossi, whose diffusion of the hydrostatic gradient also
/// smooths the Spiky kernel's clumping); the seed found the rate density with Lucy and Spiky
/// unstable; at 3 mm it holds. Lucy holds (delta-SPH, c0 = 10 x the expected speed).
///
/// The expectations depend on the walls' model `boundary`: the two above are DBC's (fixed
/// boundary particles; the repulsive and reflective walls take DBC's, which the matrix was
/// built on). With mDBC walls rate + Spiky holds at 6 mm too (the film limit of
/// `sph::solver::mdbc`), and CFL 0.4, twice the default, leaves the density band at 3 mm (at
/// t = 0.53 s, a particle resting on the floor at the draining left wall's foot, 0.70 rho0):
/// the particle and the wall particles under it oscillate from step to step before it leaves
/// the band. A wall particle's density is set within the step from the liquid at its ghost
/// point (a first-order fit, whose gradient term carries a change of the liquid's density to
/// the deepest wall layers amplified), a response the acoustic CFL bound on the liquid does
/// not count. It holds at CFL 0.35 and 0.3, and the default is 0.2 (DualSPHysics's too); DBC,
/// whose walls follow the continuity equation, holds 0.4 with the matrix's largest density
/// deviation (20.7 %). docs/experiments/README.md has the trace.
pub fn cases(boundary: BoundaryMethod) -> Vec<Case> {
    use Expect::*;
    let c = |name, what, expect, quick| Case {
        name,
        what,
        expect,
        expect_quick: expect,
        quick,
    };
    let mut v = vec![
        c("accel-0.5g", "no baffle, a = 0.5 g", Hold, false),
        c("accel-1g", "no baffle, a = 1 g", Hold, true),
        c("accel-2g", "no baffle, a = 2 g", Hold, true),
        c(
            "tall-baffle-0.5g",
            "one baffle 80 % of the height, a = 0.5 g",
            Hold,
            false,
        ),
        c(
            "tall-baffle-1g",
            "one baffle 80 % of the height, a = 1 g",
            Hold,
            false,
        ),
        c(
            "tall-baffle-2g",
            "one baffle 80 % of the height, a = 2 g",
            Hold,
            true,
        ),
        c(
            "fill-5",
            "no baffle, fill 5 % (the bed dries under the tilt), dx <= depth/3.5",
            Hold,
            true,
        ),
        c(
            "fill-90",
            "no baffle, fill 90 % (the liquid reaches the lid)",
            Hold,
            true,
        ),
        c(
            "stiff-eos",
            "no baffle, c0 = 40 x the expected speed",
            Hold,
            false,
        ),
        c(
            "soft-eos",
            "no baffle, c0 = 5 x the expected speed",
            Hold,
            true,
        ),
        c(
            "thin-baffles",
            "three baffles 42 mm high, 2 particle layers thick, a = 1 g",
            Hold,
            true,
        ),
        c(
            "holes-floor",
            "three baffles 42 mm high, three 60 x 15 mm holes at the floor, a = 1 g",
            Hold,
            true,
        ),
        c(
            "holes-surface",
            "three baffles 60 mm high, three 60 x 15 mm holes at the rest surface (35 mm), a = 1 g",
            Hold,
            false,
        ),
        c(
            "long-20s",
            "no baffle, a = 1.6 m/s^2 for 1 s, then free sloshing to 20 s (quick: 5 s)",
            Hold,
            true,
        ),
        c(
            "inviscid",
            "no baffle, viscosity 0, artificial viscosity 0, density diffusion 0",
            Hold,
            true,
        ),
        c(
            "rate-lucy",
            "no baffle, rate density with the Lucy kernel (the seed found it unstable)",
            Hold,
            true,
        ),
        c(
            "rate-spiky",
            "no baffle, rate density with the Spiky kernel (the seed found it unstable)",
            Hold,
            true,
        ),
        c("cfl-0.4", "no baffle, Courant number 0.4", Hold, true),
        c("cfl-0.1", "no baffle, Courant number 0.1", Hold, false),
    ];
    for case in v.iter_mut() {
        if case.name == "inviscid" {
            case.expect = Unstable;
            case.expect_quick = Unstable;
        }
        if case.name == "rate-spiky" && boundary != BoundaryMethod::Mdbc {
            case.expect_quick = Unstable;
        }
        if case.name == "cfl-0.4" && boundary == BoundaryMethod::Mdbc {
            case.expect = Unstable;
        }
    }
    v
}

/// The design of a case at spacing `dx` (m); `quick` shortens the long run.
pub fn case_design(
    case: &Case,
    dx: f64,
    quick: bool,
    boundary: BoundaryMethod,
) -> Result<Design, String> {
    let g = 9.81;
    let base = |text: &str, file: &str| -> Result<Design, String> {
        let mut d = Design::from_toml(text, file).map_err(|e| e.to_string())?;
        d.resolution.dim = 2;
        d.resolution.dx = dx;
        d.name = case.name.to_string();
        // the accelerated second (the shipped designs go on 1 s free after it): the cases probe
        // stability under the load; `long-20s` covers long runs
        d.excitation.end_time = d.excitation.duration;
        Ok(d)
    };
    let nb = || base(NO_BAFFLE, "rajagounder-no-baffle.toml");
    let tall = || base(TALL_BAFFLE, "one-tall-baffle.toml");
    let short = || base(SHORT_BAFFLES, "three-short-baffles.toml");
    let mut d = match case.name {
        "accel-0.5g" | "accel-1g" | "accel-2g" => {
            let mut d = nb()?;
            d.excitation.acceleration = g * factor(case.name);
            d
        }
        "tall-baffle-0.5g" | "tall-baffle-1g" | "tall-baffle-2g" => {
            let mut d = tall()?;
            d.excitation.acceleration = g * factor(case.name);
            d
        }
        "fill-5" => {
            let mut d = nb()?;
            d.tank.fill = 0.05;
            d.resolution.dx = dx.min(0.05 * d.tank.height / 3.5);
            d
        }
        "fill-90" => {
            let mut d = nb()?;
            d.tank.fill = 0.9;
            d
        }
        "stiff-eos" | "soft-eos" => {
            let mut d = nb()?;
            d.solver.c0_factor = if case.name == "stiff-eos" { 40.0 } else { 5.0 };
            d
        }
        "thin-baffles" => {
            let mut d = short()?;
            d.baffles.thickness = 2.0 * dx;
            d.excitation.acceleration = g;
            d
        }
        "holes-floor" | "holes-surface" => {
            let mut d = short()?;
            d.baffles.holes = 3;
            d.baffles.hole_length = 0.06;
            d.baffles.hole_height = 0.015;
            d.baffles.hole_centre_height = if case.name == "holes-floor" {
                0.0075
            } else {
                // the holes span the rest surface, so the baffles must reach above it
                d.baffles.height = 0.06;
                d.tank.fill * d.tank.height
            };
            d.excitation.acceleration = g;
            d
        }
        "long-20s" => {
            let mut d = nb()?;
            d.excitation.end_time = if quick { 5.0 } else { 20.0 };
            d
        }
        "inviscid" => {
            let mut d = nb()?;
            d.solver.viscosity = 0.0;
            d.solver.alpha = 0.0;
            d.solver.delta = 0.0;
            d
        }
        "rate-lucy" | "rate-spiky" => {
            let mut d = nb()?;
            d.solver.density = crate::sph::solver::DensityMethod::Rate;
            d.solver.kernel = if case.name == "rate-lucy" {
                KernelKind::Lucy
            } else {
                KernelKind::Spiky
            };
            d
        }
        "cfl-0.4" | "cfl-0.1" => {
            let mut d = nb()?;
            d.solver.cfl = if case.name == "cfl-0.4" { 0.4 } else { 0.1 };
            d
        }
        other => return Err(format!("unknown stability case {other}")),
    };
    d.description = case.what.to_string();
    d.solver.boundary = boundary;
    d.validate().map_err(|e| e.to_string())?;
    Ok(d)
}

fn factor(name: &str) -> f64 {
    if name.ends_with("0.5g") {
        0.5
    } else if name.ends_with("2g") {
        2.0
    } else {
        1.0
    }
}

/// The result of one case.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct CaseResult {
    /// case name
    pub case: String,
    /// what was changed
    pub what: String,
    /// expectation
    pub expect: Expect,
    /// particle spacing (m)
    pub dx: f64,
    /// particles (fluid + boundary)
    pub particles: usize,
    /// steps taken
    pub steps: u64,
    /// simulated time reached (s)
    pub time: f64,
    /// "stable", "unstable" (the solver stopped with a diagnosis), "unphysical" (it ran to the
    /// end but created energy) or "refused" (the design cannot be generated)
    pub outcome: String,
    /// the diagnosis of a failure
    pub diagnosis: Option<String>,
    /// largest |rho/rho0 - 1| of the liquid
    pub max_density_deviation: f64,
    /// largest |V/V0 - 1| of the liquid volume sum m/rho
    pub max_volume_drift: f64,
    /// the drift a case expected to hold must stay under ([`drift_limit`]; rows written
    /// before session 27 have none: 0.5 %)
    #[serde(default = "default_drift_limit")]
    pub drift_limit: f64,
    /// largest fluid speed (m/s)
    pub max_speed: f64,
    /// the speed of sound (m/s): the CFL speed
    pub c0: f64,
    /// fluid particles that entered a wall or a baffle by more than dx/2
    pub leaked_particles: usize,
    /// the walls' and baffles' model (rows written before session 25 have none: DBC's)
    #[serde(default = "dbc")]
    pub boundary: BoundaryMethod,
    /// work done by the felt lateral acceleration on the liquid (J/m in 2D)
    pub work: f64,
    /// change of kinetic + potential energy (J/m)
    pub energy_change: f64,
    /// wall-clock seconds
    pub wall_seconds: f64,
    /// whether the outcome meets the expectation
    pub pass: bool,
}

/// Whether x lies inside the tank's solid (beyond the inner faces, or in a baffle outside its
/// holes) by more than `depth`.
pub fn in_solid<const D: usize>(g: &Realised, x: &nalgebra::SVector<f64, D>, depth: f64) -> bool {
    let z = x[D - 1];
    if x[0] < -depth || x[0] > g.length + depth || z < -depth || z > g.height + depth {
        return true;
    }
    if D == 3 && (x[1] < -depth || x[1] > g.width + depth) {
        return true;
    }
    let half = 0.5 * g.baffle_thickness - depth;
    if half <= 0.0 || z >= g.baffle_height - depth {
        return false;
    }
    let in_hole = g.holes > 0 && (z - g.hole_centre_height).abs() < 0.5 * g.hole_height + depth;
    !in_hole && g.baffle_x.iter().any(|&xb| (x[0] - xb).abs() < half)
}

/// The largest volume drift |V/V0 - 1| a case expected to hold may reach with the equation of
/// state's c0 = `c0_factor` x the expected speed: 0.5 % at the default factor 10 or stiffer
/// (a leak or a loss of liquid shows well above it), and (10 / c0_factor)^2 times that for a
/// softer one. The volume sum m/rho includes the liquid's elastic compression under the
/// slosh's pressures, Delta rho / rho0 ~ p / (rho0 c0^2), which grows as 1 / c0^2: at c0 = 5 x
/// the expected speed (soft-eos) the drift swings with the slosh (2D, dx = 6 mm, mDBC walls:
/// -0.45, -0.07, -0.44, 0.01, -0.26 % at t = 0.4, 0.5, 0.7, 0.8, 1.0 s; DBC within -0.28 %)
/// and comes back: compression, not lost liquid.
pub fn drift_limit(c0_factor: f64) -> f64 {
    DRIFT_LIMIT * (10.0 / c0_factor).powi(2).max(1.0)
}

/// The volume drift limit at the default equation of state (c0 = 10 x the expected speed).
const DRIFT_LIMIT: f64 = 0.005;

fn default_drift_limit() -> f64 {
    DRIFT_LIMIT
}

/// The boundary of a row written before rows recorded theirs: DBC, the only one the matrix ran.
fn dbc() -> BoundaryMethod {
    BoundaryMethod::FixedParticles
}

/// Run one case at spacing `dx` with walls and baffles of the model `boundary`.
pub fn run_case(case: &Case, dx: f64, quick: bool, boundary: BoundaryMethod) -> CaseResult {
    let mut res = CaseResult {
        case: case.name.into(),
        what: case.what.into(),
        expect: case.expected(quick),
        dx,
        particles: 0,
        steps: 0,
        time: 0.0,
        outcome: "refused".into(),
        diagnosis: None,
        max_density_deviation: 0.0,
        max_volume_drift: 0.0,
        drift_limit: DRIFT_LIMIT,
        max_speed: 0.0,
        c0: 0.0,
        leaked_particles: 0,
        boundary,
        work: 0.0,
        energy_change: 0.0,
        wall_seconds: 0.0,
        pass: false,
    };
    let design = match case_design(case, dx, quick, boundary) {
        Ok(d) => d,
        Err(e) => {
            res.diagnosis = Some(e);
            return res;
        }
    };
    res.drift_limit = drift_limit(design.solver.c0_factor);
    let setup = match generate::<2>(&design) {
        Ok(s) => s,
        Err(e) => {
            res.diagnosis = Some(e.to_string());
            return res;
        }
    };
    res.dx = setup.realised.dx;
    let geom = setup.realised.clone();
    let t0 = Instant::now();
    let g = setup.params.body.gravity;
    let rho0 = setup.params.eos.rho0;
    res.c0 = setup.params.eos.c0;
    res.particles = setup.particles.len();
    let mut sim = match Simulation::new(setup.params, setup.particles) {
        Ok(s) => s,
        Err(e) => {
            res.outcome = "unstable".into();
            res.diagnosis = Some(e.to_string());
            return finish(res, t0);
        }
    };
    let energy = |s: &Simulation<2>| -> f64 {
        let p = &s.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| p.mass[i] * (0.5 * p.vel[i].norm_squared() + g * p.pos[i][1]))
            .sum()
    };
    let lateral_power = |s: &Simulation<2>| -> f64 {
        let a = s.params.body.lateral(s.time);
        let p = &s.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| p.mass[i] * a * p.vel[i][0])
            .sum()
    };
    let e0 = energy(&sim);
    let v0 = sim.fluid_volume();
    let mut leaked = vec![false; sim.particles.len()];
    let mut work = 0.0;
    let mut power_prev = lateral_power(&sim);
    let mut t_prev = sim.time;
    let depth = 0.5 * geom.dx;
    let end = design.excitation.end_time;
    let outcome = crate::sph::run::run_until(&mut sim, end, |s| {
        // work of the felt acceleration, trapezoidal in time
        let pw = lateral_power(s);
        work += 0.5 * (pw + power_prev) * (s.time - t_prev);
        power_prev = pw;
        t_prev = s.time;
        let p = &s.particles;
        for i in 0..p.len() {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let dev = (p.rho[i] / rho0 - 1.0).abs();
            if dev > res.max_density_deviation {
                res.max_density_deviation = dev;
            }
            if in_solid(&geom, &p.pos[i], depth) {
                leaked[p.id[i] as usize] = true;
            }
        }
        res.max_speed = res.max_speed.max(s.v_max);
        let dv = (s.fluid_volume() / v0 - 1.0).abs();
        res.max_volume_drift = res.max_volume_drift.max(dv);
    });
    res.steps = sim.steps;
    res.time = sim.time;
    res.work = work;
    res.energy_change = energy(&sim) - e0;
    res.leaked_particles = leaked.iter().filter(|&&l| l).count();
    match outcome {
        Ok(()) => res.outcome = "stable".into(),
        Err(e) => {
            res.outcome = "unstable".into();
            res.diagnosis = Some(e.to_string());
        }
    }
    finish(res, t0)
}

fn finish(mut res: CaseResult, t0: Instant) -> CaseResult {
    res.wall_seconds = t0.elapsed().as_secs_f64();
    // a run that ends but gained more energy than the felt acceleration supplied is not
    // physical (viscosity only dissipates): the matrix diagnoses it
    let created = res.energy_change - res.work.abs();
    if res.outcome == "stable" && created > 0.01 * res.work.abs() + 1e-12 {
        res.outcome = "unphysical".into();
        res.diagnosis = Some(format!(
            "energy created at t={:.3} s: kinetic + potential energy rose by dE={:.4} J/m, more than the work W={:.4} J/m of the felt acceleration (by {:.1} %)",
            res.time,
            res.energy_change,
            res.work,
            100.0 * created / res.work.abs().max(1e-12)
        ));
    }
    let held = res.outcome == "stable"
        && res.leaked_particles == 0
        && res.max_volume_drift < res.drift_limit;
    res.pass = match res.expect {
        Expect::Hold => held,
        Expect::Unphysical => res.outcome == "unphysical" && res.diagnosis.is_some(),
        Expect::Unstable => res.outcome == "unstable" && res.diagnosis.is_some(),
    };
    res
}

/// Run the matrix (or the named cases, or the quick subset) with walls and baffles of the
/// model `boundary` and write `stability.csv`, `stability.json` and `report.md` into `out`.
/// Named cases replace their rows in an existing `stability.json` of `out` (the others of the
/// same boundary are kept, in matrix order), so one case can be rerun without the whole
/// matrix. Returns the results of the cases run.
pub fn run_matrix(
    names: &[String],
    quick: bool,
    boundary: BoundaryMethod,
    out: &Path,
    progress: bool,
) -> Result<Vec<CaseResult>, String> {
    let all = cases(boundary);
    for n in names {
        if !all.iter().any(|c| c.name == n) {
            return Err(format!(
                "unknown case {n}: use one of {}",
                all.iter().map(|c| c.name).collect::<Vec<_>>().join(", ")
            ));
        }
    }
    let pick: Vec<Case> = all
        .into_iter()
        .filter(|c| {
            if names.is_empty() {
                !quick || c.quick
            } else {
                names.iter().any(|n| n == c.name)
            }
        })
        .collect();
    let dx = if quick { 0.006 } else { 0.003 };
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let bar = if progress {
        indicatif::ProgressBar::new(pick.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:24} [{bar:30}] {pos}/{len} elapsed {elapsed_precise} eta {eta_precise}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    // rows kept from an earlier run of the same matrix when only some cases are named
    let mut kept: Vec<CaseResult> = Vec::new();
    let mut kept_wall = 0.0;
    if !names.is_empty() {
        if let Ok(text) = std::fs::read_to_string(out.join("stability.json")) {
            kept = serde_json::from_str(&text).unwrap_or_default();
            kept.retain(|r| !names.contains(&r.case) && r.boundary == boundary);
            kept_wall = kept.iter().map(|r| r.wall_seconds).sum();
        }
    }
    let order = |name: &str| {
        cases(boundary)
            .iter()
            .position(|c| c.name == name)
            .unwrap_or(usize::MAX)
    };
    let mut results = Vec::new();
    for c in &pick {
        bar.set_message(c.name);
        results.push(run_case(c, dx, quick, boundary));
        bar.inc(1);
        let mut all: Vec<CaseResult> = kept
            .iter()
            .cloned()
            .chain(results.iter().cloned())
            .collect();
        all.sort_by_key(|r| order(&r.case));
        write_outputs(
            out,
            &all,
            quick,
            boundary,
            kept_wall + t0.elapsed().as_secs_f64(),
        )?;
    }
    bar.finish_and_clear();
    Ok(results)
}

fn write_outputs(
    out: &Path,
    rs: &[CaseResult],
    quick: bool,
    boundary: BoundaryMethod,
    wall: f64,
) -> Result<(), String> {
    let rows: Vec<Vec<String>> = rs
        .iter()
        .map(|r| {
            vec![
                r.case.clone(),
                r.expect.name().to_string(),
                format!("{:e}", r.dx),
                r.particles.to_string(),
                r.steps.to_string(),
                format!("{:.4}", r.time),
                r.outcome.clone(),
                format!("{:e}", r.max_density_deviation),
                format!("{:e}", r.max_volume_drift),
                format!("{:e}", r.drift_limit),
                format!("{:.4}", r.max_speed),
                format!("{:.3}", r.c0),
                r.leaked_particles.to_string(),
                format!("{:e}", r.work),
                format!("{:e}", r.energy_change),
                format!("{:.2}", r.wall_seconds),
                r.pass.to_string(),
                r.diagnosis.clone().unwrap_or_default(),
            ]
        })
        .collect();
    let table = crate::io::csv::Table {
        header: "case,expect,dx_m,particles,steps,time_s,outcome,max_density_deviation,max_volume_drift,drift_limit,max_speed_m_s,c0_m_s,leaked_particles,work_j,energy_change_j,wall_seconds,pass,diagnosis".split(',').map(String::from).collect(),
        rows,
    };
    let csv = String::from_utf8(table.to_bytes().map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    let json = serde_json::to_string_pretty(rs).map_err(|e| e.to_string())?;
    let mut md = String::new();
    let mut cmd = String::from("sloshing-opt stability");
    if quick {
        cmd.push_str(" --quick");
    }
    if boundary != BoundaryMethod::default() {
        cmd.push_str(" --boundary ");
        cmd.push_str(boundary.key());
    }
    let _ = writeln!(md, "# Stability matrix\n");
    let _ = writeln!(
        md,
        "Reproduce with `{cmd}` ({} threads, {:.0} s in all). 2D Rajagounder tank (0.37 x 0.14 m, \
         25 % fill, a = 1.6 m/s^2 for 1 s unless the case says otherwise, run for that second), dx = {} mm unless the \
         case says otherwise, default solver (rate density, cubic spline, delta-SPH 0.1 with \
         Fourtakas diffusion, Morris viscosity, artificial viscosity 0.01, c0 = 10 x the expected speed, CFL 0.2); \
         {}, `[solver] boundary = \"{}\"`.\n",
        rayon::current_num_threads(),
        wall,
        if quick { 6 } else { 3 },
        boundary.walls(),
        boundary.key()
    );
    let _ = writeln!(
        md,
        "Checks: max |rho/rho0 - 1| of the liquid; max |V/V0 - 1| of its volume sum m/rho; the \
         largest speed against c0 (weak compressibility needs v/c0 well below 1); fluid particles \
         that entered a wall or a baffle by more than dx/2 (a leak); the energy balance dE = \
         d(kinetic + potential) against the work W of the felt acceleration (dE <= W: viscosity \
         only dissipates). A case passes only with its stated outcome: one expected to hold must \
         be stable, leak nothing, drift less than its limit and create no energy; one expected to be \
         unphysical or unstable must end that way with a diagnosis. The drift limit is 0.5 % at \
         c0 = 10 x the expected speed or stiffer and (10 / factor)^2 times that for a softer \
         equation of state (2 % for soft-eos): the volume sum m/rho includes the liquid's elastic \
         compression, p / (rho0 c0^2), which grows as 1 / c0^2 and swings with the slosh.\n"
    );
    let _ = writeln!(
        md,
        "| case | change | expected | dx (mm) | outcome | max density dev. | volume drift / limit | v_max / c0 | leaked | W (J/m) | dE (J/m) | wall (s) | pass |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rs {
        let outcome = match &r.diagnosis {
            Some(d) => format!("{}: {}", r.outcome, d.replace('|', "/")),
            None => r.outcome.clone(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {} | {:.2} % | {:.3} / {:.1} % | {:.3} / {:.2} | {} | {:.3} | {:.3} | {:.1} | {} |",
            r.case,
            r.what,
            r.expect.name(),
            r.dx * 1e3,
            outcome,
            100.0 * r.max_density_deviation,
            100.0 * r.max_volume_drift,
            100.0 * r.drift_limit,
            r.max_speed,
            r.c0,
            r.leaked_particles,
            r.work,
            r.energy_change,
            r.wall_seconds,
            if r.pass { "yes" } else { "**NO**" }
        );
    }
    for (name, text) in [
        ("stability.csv", csv),
        ("stability.json", json),
        ("report.md", md),
    ] {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}
