//! Instabilities are diagnosed with the time, the particle and the quantity.

use nalgebra::SVector;
use sloshing_opt::sph::particles::Kind;
use sloshing_opt::sph::solver::{Plane, Simulation};
use sloshing_opt::tank::design::Design;
use sloshing_opt::tank::generator::generate;

fn tank() -> sloshing_opt::tank::generator::Setup<2> {
    let d = Design::from_toml(
        r#"
[tank]
length = 0.2
height = 0.1
width = 0.1
fill = 0.4
[excitation]
acceleration = 0.0
duration = 0.0
end_time = 0.1
[resolution]
dx = 0.005
dim = 2
"#,
        "diag.toml",
    )
    .unwrap();
    generate::<2>(&d).unwrap()
}

fn first_fluid(s: &sloshing_opt::tank::generator::Setup<2>) -> usize {
    (0..s.particles.len())
        .find(|&k| s.particles.kind[k] == Kind::Fluid)
        .unwrap()
}

#[test]
fn nan_density_is_diagnosed() {
    let mut s = tank();
    let k = first_fluid(&s);
    s.particles.rho[k] = f64::NAN;
    let id = s.particles.id[k];
    let e = Simulation::new(s.params.clone(), s.particles)
        .err()
        .expect("NaN must stop the run");
    assert_eq!(e.particle, Some(id));
    assert_eq!(e.quantity, "non-finite value");
    assert!(e.to_string().contains("t=0.000000"), "{e}");
    assert!(
        e.detail.contains("position [") && e.detail.contains("density NaN"),
        "{e}"
    );
}

#[test]
fn particle_outside_the_wall_is_diagnosed() {
    let mut s = tank();
    let k = first_fluid(&s);
    s.particles.pos[k][0] = -0.02; // 2 cm behind the left wall, among the wall particles
    let id = s.particles.id[k];
    let e = Simulation::new(s.params.clone(), s.particles)
        .err()
        .expect("must stop");
    assert_eq!(e.particle, Some(id));
    assert_eq!(e.quantity, "position");
    assert!(e.detail.contains("outside the domain"), "{e}");
    assert!(e.detail.contains("particle at [-0.02"), "{e}");
    assert!(e.to_string().contains(&format!("of particle {id}")), "{e}");
}

#[test]
fn density_outside_the_band_is_diagnosed() {
    let mut s = tank();
    let k = first_fluid(&s);
    s.particles.rho[k] = 1500.0;
    let id = s.particles.id[k];
    let e = Simulation::new(s.params.clone(), s.particles)
        .err()
        .expect("must stop");
    assert_eq!(e.quantity, "density");
    assert_eq!(e.particle, Some(id));
    assert!(e.detail.contains("1.500 rho0"), "{e}");
    // the position is named
    assert!(
        e.detail.contains(" at [") && e.detail.contains("] m"),
        "{e}"
    );
}

#[test]
fn time_step_collapse_is_diagnosed() {
    let mut s = tank();
    s.params.dt_floor = 1.0; // any real dt is below this floor
    let e = Simulation::new(s.params.clone(), s.particles)
        .err()
        .expect("must stop");
    assert_eq!(e.quantity, "dt");
    assert!(
        e.detail.contains("a_max=") && e.detail.contains("v_max="),
        "{e}"
    );
}

/// A symmetry plane makes a half block see a full kernel: the summation density of the row next
/// to the plane equals that of the interior.
#[test]
fn symmetry_plane_mirrors_the_kernel() {
    let mut s = tank();
    s.params.density = sloshing_opt::sph::solver::DensityMethod::Summation;
    s.params.shepard = false;
    // keep only fluid particles, and put a symmetry plane at x = 0 instead of the left wall
    let p = &s.particles;
    let mut q = sloshing_opt::sph::particles::Particles::<2>::default();
    for k in 0..p.len() {
        if p.kind[k] == Kind::Fluid {
            // twice the rest mass: the summation density (about 2 rho0 inside) stays clear of
            // the rho0 floor even where the kernel is cut, so the deficit is visible
            q.push(
                p.pos[k],
                p.vel[k],
                p.rho[k],
                2.0 * p.mass[k],
                Kind::Fluid,
                0,
            );
        }
    }
    s.params.symmetry = vec![Plane {
        point: SVector::zeros(),
        normal: SVector::<f64, 2>::new(1.0, 0.0),
    }];
    s.params.domain = None;
    s.params.density_band = [0.1, 10.0];
    s.params.body.gravity = 0.0;
    let sim = Simulation::new(s.params.clone(), q).unwrap();
    let dx = 0.005;
    let rho_at = |x: f64, z: f64| {
        let k = (0..sim.particles.len())
            .find(|&k| (sim.particles.pos[k] - SVector::<f64, 2>::new(x, z)).norm() < 1e-9)
            .unwrap();
        sim.particles.rho[k]
    };
    let mid = 4.5 * dx; // middle of the 8 liquid rows: a full kernel in z
    let edge = rho_at(0.5 * dx, mid);
    let inner = rho_at(10.5 * dx, mid);
    assert!(
        ((edge - inner) / inner).abs() < 1e-9,
        "edge {edge} vs interior {inner}"
    );
    // and without the plane the edge density is clearly deficient
    let mut p2 = s.params.clone();
    p2.symmetry.clear();
    let mut q2 = sloshing_opt::sph::particles::Particles::<2>::default();
    for k in 0..sim.particles.len() {
        q2.push(
            sim.particles.pos[k],
            SVector::zeros(),
            1000.0,
            sim.particles.mass[k],
            Kind::Fluid,
            0,
        );
    }
    let sim2 = Simulation::new(p2, q2).unwrap();
    let k = (0..sim2.particles.len())
        .find(|&k| (sim2.particles.pos[k] - SVector::<f64, 2>::new(0.5 * dx, mid)).norm() < 1e-9)
        .unwrap();
    assert!(sim2.particles.rho[k] < 0.9 * inner);
}

/// Wall leakage: liquid fired at 10 m/s (above the 9.8 m/s, the highest speed of the stability
/// matrix, reached by the lid jets of `sloshing-opt stability accel-2g`) at a 2-layer baffle and,
/// over it, at the end wall. No particle may enter the baffle or the wall.
#[test]
fn liquid_fired_at_a_thin_baffle_and_a_wall_does_not_cross() {
    let dx = 0.004;
    let d = Design::from_toml(
        &format!(
            r#"
[tank]
length = 0.2
height = 0.12
width = 0.1
fill = 0.3
[excitation]
acceleration = 0.0
duration = 0.0
end_time = 0.1
[resolution]
dx = {dx}
dim = 2
[baffles]
count = 1
height = 0.06
thickness = {t}
[solver]
c0 = 100.0
"#,
            t = 2.0 * dx
        ),
        "leak.toml",
    )
    .unwrap();
    let s = generate::<2>(&d).unwrap();
    let geom = s.realised.clone();
    assert_eq!(geom.baffle_thickness, 2.0 * dx, "a 2-layer baffle");
    let mut p = s.particles;
    let v = 10.0;
    for k in 0..p.len() {
        if p.kind[k] == Kind::Fluid {
            // all the liquid moves right: the part left of the baffle hits it, the rest the wall
            p.vel[k] = SVector::<f64, 2>::new(v, 0.0);
        }
    }
    let mut sim = Simulation::new(s.params, p).unwrap();
    let mut worst = 0usize;
    let mut checked = 0u64;
    sloshing_opt::sph::run::run_until(&mut sim, 0.06, |s| {
        let p = &s.particles;
        let inside = (0..p.len())
            .filter(|&i| {
                p.kind[i] == Kind::Fluid
                    && sloshing_opt::studies::stability::in_solid(&geom, &p.pos[i], 0.5 * dx)
            })
            .count();
        worst = worst.max(inside);
        checked += 1;
    })
    .unwrap();
    assert!(checked > 100, "the run must take many steps ({checked})");
    assert_eq!(worst, 0, "fluid particles entered the baffle or the wall");
    // the liquid did hit: it moved left again or piled up (the right-moving momentum is spent)
    let px: f64 = (0..sim.particles.len())
        .filter(|&i| sim.particles.kind[i] == Kind::Fluid)
        .map(|i| sim.particles.mass[i] * sim.particles.vel[i][0])
        .sum();
    let m: f64 = (0..sim.particles.len())
        .filter(|&i| sim.particles.kind[i] == Kind::Fluid)
        .map(|i| sim.particles.mass[i])
        .sum();
    assert!(
        px / m < 0.5 * v,
        "mean x-velocity {} m/s: the liquid never hit",
        px / m
    );
}
