//! Dam break in a box, 2D, against Martin & Moyce (1952) Tables 2 and 6 at the coarse resolution
//! a/20 (the full validation at a/40 is `sloshing-opt validate`, reported in
//! results/validation/dambreak-2d/).
//!
//! Limits: the SPH front of an instantly released column runs ahead of the experiment (whose
//! front lags from T ~ 0.4 on; Koshizuka & Oka's MPS simulation of the same idealised release
//! runs ahead too); the transcriptions scatter 1-3 %. In the acceptance windows (front: Z > 1.2,
//! T <= 3; column: tau <= 3) we measured 8.2 % (front) and 2.8 % (column, gauge 3 dx off the
//! wall) with the defaults at a/20 (hydrostatic start, Fourtakas diffusion) and a volume drift
//! of 6.3e-4 (c0 = 20 x the expected speed, see the scene); we assert 10 %, 5 % (the
//! acceptance's bound) and 1e-3 (the acceptance's bound). The run is bit-identical on any thread count, so the drift bound is not flaky.

use sloshing_opt::sph::kernel::KernelKind;
use sloshing_opt::sph::solver::DensityMethod;
use sloshing_opt::studies::validation::dambreak::dambreak_variant;
use std::path::Path;

#[test]
fn dambreak_2d_matches_martin_moyce() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let r = dambreak_variant(
        &root.join("designs/validation/dambreak-2d-coarse.toml"),
        &root.join("designs/validation/data"),
        "default",
        DensityMethod::Rate,
        KernelKind::CubicSpline,
        dir.path(),
    )
    .unwrap();
    println!(
        "front error mean {:.2} % max {:.2} %, height error mean {:.2} % max {:.2} %, volume drift {:.1e}",
        100.0 * r.front_mean_rel_error,
        100.0 * r.front_max_rel_error,
        100.0 * r.height_mean_rel_error,
        100.0 * r.height_max_rel_error,
        r.max_volume_drift
    );
    println!(
        "front vs MPS {:.2} %, front speed over T in [1.5, 3] {:+.2} % against Martin & Moyce",
        100.0 * r.front_mps_mean_rel_diff,
        100.0 * r.front_speed_rel_error
    );
    assert_eq!(r.status, "ok");
    // the front speed at this coarse dx already meets issue 14's 5 % (measured -0.6 %); the
    // front against MPS (5.0 % here) is checked at the full dx by the ignored test below
    assert!(
        r.front_speed_rel_error.abs() < 0.05,
        "front speed {:+.3}",
        r.front_speed_rel_error
    );
    assert!(
        r.front_mean_rel_error < 0.10,
        "front mean error {:.3}",
        r.front_mean_rel_error
    );
    assert!(
        r.height_mean_rel_error < 0.05,
        "height mean error {:.3}",
        r.height_mean_rel_error
    );
    assert!(
        r.max_volume_drift < 1e-3,
        "volume drift {}",
        r.max_volume_drift
    );
}

/// Issue 14's dam-break acceptance at the validation's dx = a/40 (the default variant of
/// `sloshing-opt validate dambreak-2d`, about 2 minutes; run by CI with `--ignored`): the front
/// within 3 % of Koshizuka & Oka's MPS run of the same instantaneous release, and the front speed
/// dZ/dT over T in [1.5, 3] within 5 % of Martin & Moyce's.
#[test]
#[ignore]
fn dambreak_2d_front_meets_the_mps_run_and_the_experiments_speed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let r = dambreak_variant(
        &root.join("designs/validation/dambreak-2d.toml"),
        &root.join("designs/validation/data"),
        "default",
        DensityMethod::Rate,
        KernelKind::CubicSpline,
        dir.path(),
    )
    .unwrap();
    println!(
        "front vs MPS {:.2} %, front speed {:+.2} %",
        100.0 * r.front_mps_mean_rel_diff,
        100.0 * r.front_speed_rel_error
    );
    assert_eq!(r.status, "ok");
    assert!(
        r.front_mps_mean_rel_diff < 0.03,
        "{:.4}",
        r.front_mps_mean_rel_diff
    );
    assert!(
        r.front_speed_rel_error.abs() < 0.05,
        "{:+.4}",
        r.front_speed_rel_error
    );
}

/// Dam break over a ramp at the coarse dx = L/50 (the full case is `sloshing-opt validate ramp`):
/// no particle gets into the ramp, the front stays behind Ritter's frictionless bound, the
/// column drains, and the volume holds within the acceptance's 0.1 % (measured 6.2e-4).
#[test]
fn ramp_holds_its_liquid_and_bounds() {
    use sloshing_opt::studies::validation::ramp::{ramp_run, RampGeometry};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let r = ramp_run(
        &root.join("designs/validation/ramp-2d.toml"),
        Some(0.5),
        RampGeometry {
            column: 25.0,
            toe: 50.0,
        },
        "default",
        DensityMethod::Rate,
        KernelKind::CubicSpline,
        &dir.path().join("ramp"),
    )
    .unwrap();
    println!(
        "inside {}, Ritter ratio {:.3}, HT/HT0 {:.3}, SR/SR0 {:.2}, drift {:.1e}",
        r.max_inside_ramp, r.max_ritter_ratio, r.final_ht, r.final_sr, r.max_volume_drift
    );
    assert_eq!(r.status, "ok", "{:?}", r.failure);
    assert_eq!(r.max_inside_ramp, 0.0);
    assert!(r.t_toe.is_some(), "the front never reached the ramp");
    assert!(
        r.max_ritter_ratio > 0.2 && r.max_ritter_ratio < 1.0,
        "{}",
        r.max_ritter_ratio
    );
    assert!(
        r.final_ht < 0.5,
        "the column did not drain: HT/HT0 = {}",
        r.final_ht
    );
    assert!(
        r.final_sr > 52.5 / 25.0,
        "the front did not pass the ramp: {}",
        r.final_sr
    );
    assert!(
        r.max_volume_drift < 1e-3,
        "volume drift {}",
        r.max_volume_drift
    );
}

/// Droplet into a pool, 2D at dx = 1 mm (the full case is `sloshing-opt validate droplet-2d`): the
/// lattice and the set-up are mirror-symmetric about the centre, so the surface must stay
/// symmetric (measured: equal to the printed 1e-6 m); the drop digs a crater shallower than
/// the pool; the volume holds within 0.1 % (measured 5.8e-4).
#[test]
fn droplet_crater_is_symmetric() {
    use sloshing_opt::studies::validation::droplet::{droplet_run, DropletGeometry};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let r = droplet_run(
        &root.join("designs/validation/droplet-2d.toml"),
        &DropletGeometry {
            depth: 0.03,
            t_impact: 0.00125,
        },
        "default",
        DensityMethod::Rate,
        KernelKind::CubicSpline,
        Some(0.001),
        &dir.path().join("drop"),
    )
    .unwrap();
    println!(
        "crater {:.2} mm at {:.1} ms, jet {:.2} mm, asymmetry {:.2e} m, drift {:.1e}",
        r.crater_depth * 1e3,
        r.crater_time * 1e3,
        r.jet_height * 1e3,
        r.max_asymmetry,
        r.max_volume_drift
    );
    assert_eq!(r.status, "ok", "{:?}", r.failure);
    // measured at dx = 1 mm: 8.02 mm (results/validation/droplet-2d, ladder row 1.00 mm; 9.26 mm
    // at 0.5 mm; uniform start, Molteni-Colagrossi), 7.84 mm with the hydrostatic pool and
    // Fourtakas diffusion; the band is 8 mm +-25 %
    assert!(
        r.crater_depth > 0.006 && r.crater_depth < 0.010,
        "crater {} m, measured 8.02 mm",
        r.crater_depth
    );
    assert!(r.crater_time > 0.005, "{}", r.crater_time);
    assert!(r.max_asymmetry < 1e-5, "asymmetry {} m", r.max_asymmetry);
    assert!(
        r.max_volume_drift < 1e-3,
        "volume drift {}",
        r.max_volume_drift
    );
}

/// Dam-break wall pressure (Buchner 2002) at the quick H/40 (the full case is `sloshing-opt
/// validate pressure-2d`), the default diffusion (Fourtakas): the wall's sensor P1 is dry until
/// the wave arrives and then within 10 % of the measured arrival time, P2 higher up the wall is
/// reached later, and the 2 kHz readings after the impact are not noise-dominated:
/// sample-to-sample noise below 0.05 rho g H (measured: arrival 2.66 against 2.48, noise
/// 0.015). The
/// pressure after the impact is half the measured one at this dx and at H/80 (see
/// results/validation/pressure-2d/report.md): reported, not asserted.
#[test]
fn dambreak_wall_pressure_arrives_with_the_measured_wave() {
    use sloshing_opt::studies::validation::pressure::{measured, pressure_run, variants};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let meas = measured(&root.join("designs/validation/data")).unwrap();
    let r = pressure_run(
        &root.join("designs/validation/pressure-2d.toml"),
        Some(0.015),
        variants()[0],
        &meas,
        &dir.path().join("p"),
    )
    .unwrap();
    println!(
        "P1 arrival {:?}, peak {:.3} at {:.3}, after {:.3}, noise {:.4}; P2 arrival {:?}",
        r.p1.arrival, r.p1.peak, r.p1.peak_time, r.p1.mean_after, r.p1_noise, r.p2.arrival
    );
    assert_eq!(r.status, "ok", "{:?}", r.failure);
    let before: Vec<_> = r.curve.iter().filter(|c| c.0 < 2.0).collect();
    assert!(!before.is_empty() && before.iter().all(|c| c.1 == 0.0 && c.2 == 0.0));
    let a = r.p1.arrival.expect("P1 never wetted");
    assert!((a / 2.478 - 1.0).abs() < 0.1, "P1 arrival {a}");
    assert!(r.p2.arrival.is_some_and(|a2| a2 > a), "{:?}", r.p2.arrival);
    assert!(r.p1_noise < 0.05, "noise {}", r.p1_noise);
}

/// The 3D pressure case's scene (`sloshing-opt validate pressure-3d`, the 2D set-up as a slice
/// between two symmetry planes) builds the column it describes, starts it hydrostatic (a sensor
/// on the back wall at P1's height reads rho0 g (H - 0.16 m) at t = 0, within 2 %), and its
/// sensors on the far wall are dry until the wave comes.
#[test]
fn pressure_3d_scene_starts_the_column_hydrostatic() {
    use sloshing_opt::sph::particles::Kind;
    use sloshing_opt::sph::sensor::WallSensor;
    use sloshing_opt::sph::solver::Simulation;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene =
        sloshing_opt::scene::Scene::from_file(&root.join("designs/validation/pressure-3d.toml"))
            .unwrap();
    let prep = scene
        .prepare::<3>(&root.join("designs/validation"))
        .unwrap();
    // 1.2 m x 0.09 m x 0.6 m at dx = 15 mm
    assert_eq!(prep.particles.count(Kind::Fluid), 80 * 6 * 40);
    let sim = Simulation::new(prep.params, prep.particles).unwrap();
    let v = |x: f64, n: f64| {
        WallSensor::new(
            nalgebra::SVector::<f64, 3>::new(x, 0.045, 0.16),
            nalgebra::SVector::<f64, 3>::new(n, 0.0, 0.0),
            0.009,
            0.015,
        )
        .read(&sim)
    };
    let want = 1000.0 * 9.81 * (0.6 - 0.16);
    assert!(
        (v(0.0, 1.0) / want - 1.0).abs() < 0.02,
        "{} vs {want}",
        v(0.0, 1.0)
    );
    assert_eq!(v(3.22, -1.0), 0.0);
}
