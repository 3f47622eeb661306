//! Physics acceptance tests of the solver core (issue: the SPH solver core). Each asserts a
//! number against theory: momentum conservation, hydrostatics, the steady tilt under lateral
//! acceleration and the free sloshing period.

use nalgebra::SVector;
use sloshing_opt::sph::kernel::KernelKind;
use sloshing_opt::sph::options::{BoundaryMethod, SolverOptions};
use sloshing_opt::sph::particles::{group, Kind, Particles};
use sloshing_opt::sph::solver::{
    BodyForce, DensityMethod, Diffusion, Repulsion, SimParams, Simulation,
};
use sloshing_opt::tank::design::Design;
use sloshing_opt::tank::eval::{run_design, RunOptions};
use sloshing_opt::tank::generator::generate;

/// The solver's defaults for a free liquid (no gravity, no walls) but c0 = 20 m/s, more
/// artificial viscosity, Molteni-Colagrossi diffusion and a wide density band.
fn free_params(density: DensityMethod) -> SimParams<2> {
    let dx = 0.005;
    let opts = SolverOptions {
        density,
        alpha: 0.05,
        density_band: [0.5, 1.5],
        ..SolverOptions::default()
    };
    let body = BodyForce::gravity_only(0.0);
    let rep = Repulsion::monaghan(dx, 1.0);
    let mut prm = opts.params::<2>(Diffusion::MolteniColagrossi, dx, 20.0, body, rep, None);
    prm.dt_floor = 1e-9;
    prm
}

/// Test 3: pairwise forces are antisymmetric, so a free blob keeps its momentum.
#[test]
fn free_blob_conserves_momentum() {
    for density in [DensityMethod::Rate, DensityMethod::Summation] {
        let prm = free_params(density);
        let dx = prm.dx;
        let mut p = Particles::<2>::default();
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for i in -10..10 {
            for j in -10..10 {
                let x = SVector::<f64, 2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                if x.norm() < 0.045 {
                    let v = SVector::<f64, 2>::new(0.3 * rnd() + 0.1, 0.3 * rnd());
                    let rho = 1000.0 * (1.0 + 0.01 * rnd());
                    p.push(x, v, rho, 1000.0 * dx * dx, Kind::Fluid, group::FLUID);
                }
            }
        }
        let mut sim = Simulation::new(prm, p).unwrap();
        let p0 = sim.momentum();
        let scale: f64 = (0..sim.particles.len())
            .map(|k| sim.particles.mass[k] * sim.particles.vel[k].norm())
            .sum();
        for _ in 0..100 {
            sim.step().unwrap();
        }
        let drift = (sim.momentum() - p0).norm() / scale;
        assert!(
            drift < 1e-12,
            "{density:?}: momentum drift {drift:e} relative after 100 steps"
        );
    }
}

fn design(text: &str) -> Design {
    Design::from_toml(text, "test.toml").unwrap()
}

/// The Rajagounder tank half full in 2D at dx = 5 mm, held at `a` (ramped over 1 s, until 6 s)
/// with velocity relaxation until 4 s so it settles on the steady tilt, to `end_time`, with
/// `extra` tables (baffles).
fn tilt_design(name: &str, a: f64, end_time: f64, extra: &str) -> Design {
    design(&format!(
        r#"
name = "{name}"
[tank]
length = 0.370
height = 0.140
width = 0.30
fill = 0.5
[excitation]
acceleration = {a}
duration = 6.0
ramp = 1.0
end_time = {end_time}
{extra}[resolution]
dx = 0.005
dim = 2
[solver]
damping_rate = 4.0
damping_until = 4.0
"#
    ))
}

/// Test 4: a 2D tank at rest for 1 s stays at rest with hydrostatic pressure, with DBC walls
/// (the default) and with mDBC walls.
#[test]
fn hydrostatic_tank_stays_at_rest() {
    // measured (Fourtakas diffusion): DBC mid-depth +0.27 %, floor -0.39 %, v_max 2.3e-4 m/s;
    // mDBC mid-depth +0.66 %, floor -0.12 %, v_max 1.7e-3 m/s (the wall particles follow the
    // liquid's density every step, and the liquid next to them settles closer to the walls)
    hydrostatic_check(BoundaryMethod::FixedParticles, None, 0.005);
    hydrostatic_check(BoundaryMethod::Mdbc, None, 0.01);
    // Antuono's renormalised term leaves a linear density field alone (measured with its
    // pass over the pair lists, DBC: v_max 3.2e-4 m/s, mid-depth +0.68 %, floor -0.08 %, as
    // with the first, cell-grid version: the Tait density of the hydrostatic column is not
    // quite linear, and the gradient's sums stop at the free surface)
    hydrostatic_check(
        BoundaryMethod::FixedParticles,
        Some(Diffusion::Antuono),
        0.01,
    );
}

fn hydrostatic_check(boundary: BoundaryMethod, diffusion: Option<Diffusion>, mid_tolerance: f64) {
    let mut d = design(
        r#"
name = "hydrostatic"
[tank]
length = 0.2
height = 0.25
width = 0.1
fill = 0.4
[excitation]
acceleration = 0.0
duration = 0.0
end_time = 1.0
[resolution]
dx = 0.005
dim = 2
"#,
    );
    d.solver.boundary = boundary;
    d.solver.diffusion = diffusion.or(d.solver.diffusion);
    let setup = generate::<2>(&d).unwrap();
    let depth = setup.realised.fill_height;
    let mut sim = Simulation::new(setup.params.clone(), setup.particles).unwrap();
    let v0 = sim.fluid_volume();
    sloshing_opt::sph::run::run_until(&mut sim, 1.0, |_| {}).unwrap();
    let g = 9.81;
    let vmax = (0..sim.particles.len())
        .filter(|&k| sim.particles.kind[k] == Kind::Fluid)
        .map(|k| sim.particles.vel[k].norm())
        .fold(0.0, f64::max);
    // measured: v_max 2.3e-4 m/s (DBC), 1.7e-3 m/s (mDBC) at t = 1 s (0.02 % and 0.2 % of the
    // shallow-water speed); the limit is 0.2 % of it
    let limit = 0.002 * (g * depth).sqrt();
    assert!(
        vmax < limit,
        "max speed {vmax:.3e} m/s at t = 1 s, limit {limit:.3e}"
    );
    // floor pressure: mean of the fluid pressure interpolated on the first particle row
    // (z = dx/2) and the pressure of the top floor layer (z = -dx/2), i.e. at z = 0,
    // over the middle third of the tank
    let dx = d.resolution.dx;
    let l = setup.realised.length;
    let mut fluid_p = Vec::new();
    let mut x = l / 3.0;
    while x < 2.0 * l / 3.0 {
        fluid_p.push(
            sim.fluid_pressure_at(&SVector::<f64, 2>::new(x, 0.5 * dx))
                .unwrap(),
        );
        x += 0.5 * dx;
    }
    let floor: Vec<f64> = (0..sim.particles.len())
        .filter(|&k| {
            let q = sim.particles.pos[k];
            sim.particles.kind[k] == Kind::Fixed
                && (q[1] + 0.5 * dx).abs() < 1e-9
                && q[0] > l / 3.0
                && q[0] < 2.0 * l / 3.0
        })
        .map(|k| sim.pressure(k))
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let p_floor = 0.5 * (mean(&fluid_p) + mean(&floor));
    // The SPH gradient of a linear field on the lattice is the true one times the kernel's
    // first moment m1 = -sum_j V_j x_ji (dW/dx)_i (0.991 for the cubic spline at h = 1.2 dx), so
    // the liquid balances gravity with a pressure gradient rho0 g / m1: 0.9 % steeper.
    let kernel = sloshing_opt::sph::kernel::Kernel::<2>::new(KernelKind::CubicSpline, 1.2 * dx);
    let mut m1 = 0.0;
    for i in -4i32..=4 {
        for j in -4i32..=4 {
            let x = SVector::<f64, 2>::new(i as f64 * dx, j as f64 * dx);
            let r = x.norm();
            if r > 0.0 {
                m1 += x[0] * x[0] / r * kernel.dw_dr(r) * dx * dx;
            }
        }
    }
    let m1 = -m1;
    let mut mid = Vec::new();
    let mut x = l / 3.0;
    while x < 2.0 * l / 3.0 {
        mid.push(
            sim.fluid_pressure_at(&SVector::<f64, 2>::new(x, 0.5 * depth))
                .unwrap(),
        );
        x += 0.5 * dx;
    }
    let p_mid = mean(&mid);
    let want_mid = 1000.0 * g * 0.5 * depth / m1;
    let expect = 1000.0 * g * depth / m1;
    let err = (p_floor - expect).abs() / expect;
    let err_mid = (p_mid - want_mid).abs() / want_mid;
    println!(
        "hydrostatic ({boundary:?}, {diffusion:?}): v_max {vmax:.2e} m/s (limit {limit:.2e}), kernel moment m1 = {m1:.4}, mid-depth pressure {p_mid:.1} Pa vs rho0 g h0/(2 m1) = {want_mid:.1} Pa ({:+.2} %), floor pressure {p_floor:.1} Pa vs rho0 g h0/m1 = {expect:.1} Pa ({:+.2} %)",
        100.0 * (p_mid - want_mid) / want_mid,
        100.0 * (p_floor - expect) / expect
    );
    // the floor value mixes the Shepard pressure of the first rows and the floor layer's;
    // Molteni-Colagrossi diffusion, which diffuses the hydrostatic density gradient, read the
    // floor 0.9 % lower (DBC)
    assert!(
        err_mid < mid_tolerance,
        "mid-depth pressure {p_mid:.1} Pa against {want_mid:.1} Pa ({:.2} %)",
        100.0 * err_mid
    );
    assert!(
        err < 0.005,
        "floor pressure {p_floor:.1} Pa against rho0 g H / m1 = {expect:.1} Pa ({:.2} %)",
        100.0 * err
    );
    let drift = (sim.fluid_volume() - v0) / v0;
    // settling into the m1 balance compresses the liquid by (1/m1 - 1) of its mean hydrostatic
    // compression g (h0/2) / c0^2
    let c0 = sim.params.eos.c0;
    let settle = (1.0 / m1 - 1.0) * g * 0.5 * depth / (c0 * c0);
    println!("hydrostatic: volume drift {drift:.2e} (settling compression {settle:.2e})");
    // measured: -1.54e-5 (DBC), -1.99e-5 (mDBC) over 1 s against -1.2e-5 expected; the limit
    // is twice the expected
    assert!(drift.abs() < 2.0 * settle, "volume drift {drift:e}");
    // no particle left the tank (the domain check would have stopped the run) and all are inside
    for k in 0..sim.particles.len() {
        if sim.particles.kind[k] == Kind::Fluid {
            let q = sim.particles.pos[k];
            assert!(q[0] > 0.0 && q[0] < l && q[1] > 0.0 && q[1] < setup.realised.height);
        }
    }
}

/// The Rajagounder tank (25 % fill) in 2D at `dx`, held at a = 1 m/s^2 (ramped over 1 s, until
/// 6 s) with velocity relaxation until 4 s so it settles on the steady tilt.
fn wall_tilt_design(dx: f64) -> Design {
    design(&format!(
        r#"
name = "wall-tilt"
[tank]
length = 0.370
height = 0.140
width = 0.30
fill = 0.25
[excitation]
acceleration = 1.0
duration = 6.0
ramp = 1.0
end_time = 6.0
[resolution]
dx = {dx}
dim = 2
[solver]
damping_rate = 4.0
damping_until = 4.0
"#
    ))
}

/// The wall heights of the settled tilt (mean h_right and h_left over 4..6 s) against the exact
/// h0 +- (a/g) L/2, as relative errors (right, left), with the design's diffusion or `diffusion`.
fn wall_height_errors(
    dx: f64,
    diffusion: Option<Diffusion>,
    boundary: BoundaryMethod,
) -> (f64, f64) {
    let mut d = wall_tilt_design(dx);
    if diffusion.is_some() {
        d.solver.diffusion = diffusion;
    }
    d.solver.boundary = boundary;
    let out = run_design(&d, &RunOptions::default()).unwrap();
    assert!(out.failure.is_none(), "{:?}", out.failure);
    let g = &out.metrics.geometry;
    let held: Vec<&sloshing_opt::tank::eval::Sample> =
        out.samples.iter().filter(|s| s.t >= 4.0).collect();
    let n = held.len() as f64;
    let right = held.iter().map(|s| s.h_right).sum::<f64>() / n;
    let left = held.iter().map(|s| s.h_left).sum::<f64>() / n;
    let rise = 1.0 / 9.81 * 0.5 * g.length;
    let (er, el) = (
        right / (g.fill_height + rise) - 1.0,
        left / (g.fill_height - rise) - 1.0,
    );
    println!(
        "steady tilt at dx = {dx} ({}, {boundary:?}): right wall {right:.5} m against h0 + (a/g) L/2 = {:.5} m ({:+.2} %), left wall {left:.5} m against {:.5} m ({:+.2} %)",
        diffusion.map_or("design default", |d| d.name()),
        g.fill_height + rise,
        100.0 * er,
        g.fill_height - rise,
        100.0 * el
    );
    (er, el)
}

/// The free-surface height at the wall face on the steady tilt (issue 14: within 1 %).
/// Measured at dx = 5 mm with DBC walls (the default), measurement v6: right wall +1.32 %,
/// left wall +0.86 % (3 mm: +0.78 % and -0.28 %, 2 mm: +0.55 % and -0.12 %, the ignored test). The gauge reads the exact level on the
/// lattice at rest (`tank_is_exact_at_every_dx`); the excess is the settled SPH surface's,
/// which stands above the plane and shrinks with dx. The DBC bound at 5 mm is 1.5 % for that
/// reason. With mDBC walls (`boundary = "mdbc"`, the wall particles at the liquid's density
/// extrapolated through their ghost nodes): right +0.23 %, left -0.85 %, within 1 %. The same
/// tilt with the Molteni-Colagrossi diffusion, which diffuses the hydrostatic density gradient:
/// right +1.20 %, left -3.94 % (DBC; the surface too steep; -6.29 % under v5, whose far pair
/// alone set the face): the reason tanks use Fourtakas's.
#[test]
fn steady_tilt_height_at_the_wall() {
    let (right, left) = wall_height_errors(0.005, None, BoundaryMethod::FixedParticles);
    assert!(
        right.abs() < 0.015,
        "right wall {:+.2} % at dx = 5 mm",
        100.0 * right
    );
    assert!(
        left.abs() < 0.01,
        "left wall {:+.2} % at dx = 5 mm",
        100.0 * left
    );
    let (_, mc_left) = wall_height_errors(
        0.005,
        Some(Diffusion::MolteniColagrossi),
        BoundaryMethod::FixedParticles,
    );
    assert!(
        left.abs() < mc_left.abs(),
        "Fourtakas left wall {left:+.4} against Molteni-Colagrossi {mc_left:+.4}"
    );
    let (right, left) = wall_height_errors(0.005, None, BoundaryMethod::Mdbc);
    for (wall, e) in [("right", right), ("left", left)] {
        assert!(
            e.abs() < 0.01,
            "mDBC: {wall} wall {:+.2} % at dx = 5 mm",
            100.0 * e
        );
    }
}

/// The same at dx = 3 and 2 mm, within 1 %, with DBC and with mDBC walls (8 minutes on 2
/// cores; run by CI: `cargo test --release --test physics -- --ignored`).
#[test]
#[ignore]
fn steady_tilt_height_at_the_wall_fine() {
    for boundary in [BoundaryMethod::FixedParticles, BoundaryMethod::Mdbc] {
        for dx in [0.003, 0.002] {
            let (right, left) = wall_height_errors(dx, None, boundary);
            for (wall, e) in [("right", right), ("left", left)] {
                assert!(
                    e.abs() < 0.01,
                    "{boundary:?}: {wall} wall {:+.2} % at dx = {dx}",
                    100.0 * e
                );
            }
        }
    }
}

/// The tank is the design's at every dx: length, height, width and fill height of the realised
/// geometry within 0.5 % of the nominal ones (the lattice spacing is adjusted per axis), and the
/// gauge reads the rest level H/L = 0.035/0.370 = 0.0946 at t = 0 within 0.5 %, in 2D and 3D.
#[test]
fn tank_is_exact_at_every_dx() {
    let text = include_str!("../designs/rajagounder-no-baffle.toml");
    for dim in [2, 3] {
        for dx in [0.005, 0.004, 0.003, 0.0025, 0.002] {
            if dim == 3 && dx < 0.004 {
                continue; // 3D at 2 mm is 10^6 particles: the lattice is the same code
            }
            let mut d = Design::from_toml(text, "rajagounder-no-baffle.toml").unwrap();
            d.resolution.dim = dim;
            d.resolution.dx = dx;
            d.excitation.end_time = d.output.interval;
            let out = run_design(&d, &RunOptions::default()).unwrap();
            let g = &out.metrics.geometry;
            let t = &d.tank;
            for (what, got, want) in [
                ("length", g.length, t.length),
                ("height", g.height, t.height),
                ("width", g.width, t.width),
                ("fill height", g.fill_height, t.fill * t.height),
            ] {
                assert!(
                    (got / want - 1.0).abs() < 0.005,
                    "{dim}D dx = {dx}: {what} {got} against {want}"
                );
            }
            let rest = out.metrics.rest_h_over_l;
            let want = 0.035 / 0.370;
            assert!(
                (rest / want - 1.0).abs() < 0.005,
                "{dim}D dx = {dx}: rest H/L {rest:.5} against {want:.5}"
            );
        }
    }
}

/// Tests 5 and 6 share one run (6 s of held acceleration, then 3 s of free oscillation) to keep
/// the suite fast:
/// 5. steady tilt: a = 0.5 m/s^2 ramped over 1 s, velocity relaxation until t = 4 s, slope
///    (h_right - h_left)/(x_right - x_left) averaged over 4..6 s within 3 % of a/g;
/// 6. free sloshing period: the acceleration is removed at t = 6 s, releasing the tank from the
///    steady (linear) tilt; the period of h_right - h_left is within 5 % of linear theory
///    omega^2 = g k tanh(k h), k = pi/L (../shared/validation/analytic_sloshing_linear_natural_frequencies.csv
///    lists the same formula for the Rajagounder tank).
#[test]
fn steady_tilt_and_free_sloshing_period() {
    let a = 0.5;
    let mut d = tilt_design("tilt", a, 9.0, "");
    // 3.5 mm: at 5 mm the period is 5.6 % short of linear theory with the Fourtakas diffusion
    // (4.4 % without diffusion, 3.1 % with Molteni-Colagrossi); at 3.5 mm 4.3 %. The release
    // amplitude (a/g) L/2 = 9.4 mm shortens it by about 0.4 % (Tadjbakhsh & Keller 1960).
    d.resolution.dx = 0.0035;
    let out = run_design(&d, &RunOptions::default()).unwrap();
    assert!(out.failure.is_none(), "{:?}", out.failure);
    let m = &out.metrics;
    let g = 9.81;
    let span = m.gauge_x_right - m.gauge_x_left;
    let tilt: Vec<f64> = out
        .samples
        .iter()
        .filter(|s| s.t >= 4.0 && s.t <= 6.0)
        .map(|s| (s.h_right - s.h_left) / span)
        .collect();
    let slope = tilt.iter().sum::<f64>() / tilt.len() as f64;
    let err = (slope - a / g).abs() / (a / g);
    println!(
        "steady tilt: slope {slope:.5} against a/g = {:.5} ({:+.2} %)",
        a / g,
        100.0 * (slope - a / g) / (a / g)
    );
    assert!(
        err < 0.03,
        "steady slope {slope:.5} against a/g = {:.5} ({:.2} %)",
        a / g,
        100.0 * err
    );

    // the force on the tank: while the tilt holds, the liquid is a rigid load, M a, with no
    // sloshing part (M from the realised tank: rho0 L h0 W)
    let geo = &m.geometry;
    let ma = 1000.0 * geo.length * geo.fill_height * geo.width * a;
    let held: Vec<&sloshing_opt::tank::eval::Sample> = out
        .samples
        .iter()
        .filter(|s| s.t >= 4.0 && s.t <= 6.0)
        .collect();
    let mean_f = held.iter().map(|s| s.tank_force).sum::<f64>() / held.len() as f64;
    let mean_s = held.iter().map(|s| s.sloshing_force.abs()).sum::<f64>() / held.len() as f64;
    println!(
        "steady tilt: tank force {mean_f:.4} N against M a = {ma:.4} N ({:+.2} %), mean |sloshing force| {mean_s:.2e} N",
        100.0 * (mean_f / ma - 1.0)
    );
    // measured: +0.14 % and 3.1e-3 N (0.08 % of M a); the limits are a few times that
    assert!(
        (mean_f / ma - 1.0).abs() < 0.005,
        "tank force {mean_f} N against M a = {ma} N"
    );
    assert!(
        mean_s < 0.005 * ma,
        "sloshing force {mean_s} N at rest in the tank frame"
    );
    // the phases: held (0..6 s) and free (6..9 s), where the released liquid loads the walls
    assert_eq!(m.phases.len(), 2);
    assert_eq!(
        (m.phases[0].phase.as_str(), m.phases[1].phase.as_str()),
        ("acceleration", "free")
    );
    assert!(
        m.phases[1].peak_sloshing_force > 0.05 * ma,
        "{:?}",
        m.phases[1]
    );
    assert!(m.peak_surface_over_l >= m.peak_h_over_l);

    // free oscillation after release
    let sig: Vec<(f64, f64)> = out
        .samples
        .iter()
        .filter(|s| s.t > 6.0)
        .map(|s| (s.t, s.h_right - s.h_left))
        .collect();
    let mean = sig.iter().map(|s| s.1).sum::<f64>() / sig.len() as f64;
    let mut crossings = Vec::new();
    for w in sig.windows(2) {
        let (a0, a1) = (w[0].1 - mean, w[1].1 - mean);
        if a0 == 0.0 || a0.signum() != a1.signum() {
            crossings.push(w[0].0 + (w[1].0 - w[0].0) * a0 / (a0 - a1));
        }
    }
    assert!(
        crossings.len() >= 4,
        "only {} zero crossings after release",
        crossings.len()
    );
    let period =
        2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let h = m.geometry.fill_height;
    let k = std::f64::consts::PI / m.geometry.length;
    let omega = (g * k * (k * h).tanh()).sqrt();
    let theory = 2.0 * std::f64::consts::PI / omega;
    let perr = (period - theory).abs() / theory;
    println!(
        "free sloshing: period {period:.4} s against linear theory {theory:.4} s ({:+.2} %)",
        100.0 * (period - theory) / theory
    );
    assert!(
        perr < 0.05,
        "period {period:.4} s against linear theory {theory:.4} s ({:.2} %)",
        100.0 * perr
    );
}

/// The load on a baffle: a full-height baffle in the middle of a tank held at a = 0.5 m/s^2
/// until the liquid settles (relaxation to 4 s) carries the felt force of the compartment it
/// holds back, M_c a = rho0 W h0 L_c a (the hydrostatic difference rho0 g W (hL^2 - hR^2)/2 of
/// its two tilted faces). Measured: 1.857 N against 1.890 N (-1.75 %). Its highest face
/// pressure is the hydrostatic one at the foot of the deeper face (measured: 704.7 Pa against
/// 707.2 Pa, -0.35 %).
#[test]
fn baffle_holds_its_compartment_on_the_steady_tilt() {
    let a = 0.5;
    let d = tilt_design(
        "tilt-baffle",
        a,
        5.0,
        "[baffles]\ncount = 1\nheight = 0.14\nthickness = 0.01\n",
    );
    let out = run_design(&d, &RunOptions::default()).unwrap();
    assert!(out.failure.is_none(), "{:?}", out.failure);
    let g = &out.metrics.geometry;
    let t = &out.baffle_loads;
    assert_eq!(t.header[1..], ["baffle_0_force", "baffle_0_pmax"]);
    // the mean of column `c` of baffles.csv while held (t >= 4 s)
    let held = |c: usize| {
        let v: Vec<f64> = t
            .rows
            .iter()
            .filter(|r| r[0].parse::<f64>().unwrap() >= 4.0)
            .map(|r| r[c].parse().unwrap())
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let force = held(1);
    let lc = g.baffle_x[0] - 0.5 * g.baffle_thickness;
    let want = 1000.0 * g.width * g.fill_height * lc * a;
    println!(
        "baffle on the steady tilt: {force:.4} N against M_c a = {want:.4} N ({:+.2} %)",
        100.0 * (force / want - 1.0)
    );
    assert!(
        (force / want - 1.0).abs() < 0.03,
        "{force} N against {want} N"
    );
    let peak = &out.metrics.baffles[0];
    assert!(
        peak.peak_force >= force && peak.peak_pressure > 0.0,
        "{peak:?}"
    );
    // the highest face pressure while held: the foot of the baffle's left face, under the
    // left compartment's tilted surface, h0 + (a/g) Lc/2 at the face, read at the lowest face
    // point (half a row above the floor)
    let pmax = held(2);
    let z0 = 0.5 * g.baffle_height / (g.baffle_height / g.dx).round();
    let want_p = 1000.0 * 9.81 * (g.fill_height + a / 9.81 * lc / 2.0 - z0);
    println!(
        "baffle face pressure on the steady tilt: {pmax:.2} Pa against {want_p:.2} Pa ({:+.2} %)",
        100.0 * (pmax / want_p - 1.0)
    );
    assert!(
        (pmax / want_p - 1.0).abs() < 0.03,
        "{pmax} Pa against {want_p} Pa"
    );
}
