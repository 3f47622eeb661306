//! Dam break in a box, 2D, against Martin & Moyce (1952) Tables 2 and 6 at the coarse resolution
//! a/20 (the full validation at a/40 is `sloshing-opt validate`, reported in
//! results/validation/dambreak-2d/).
//!
//! Limits: an inviscid SPH front runs ahead of the experiment (no floor friction, no gate-opening
//! time), which the literature puts at 5-10 %; the transcriptions scatter 1-3 %. We measured
//! 8.5 % (front, mean over Z > 1.2) and 9.7 % (back-wall height, mean) with the defaults at a/20,
//! and assert 12 % and 15 %, so a regression of a few per cent fails.

use sloshing_opt::kernel::KernelKind;
use sloshing_opt::solver::DensityMethod;
use sloshing_opt::validate::dambreak_variant;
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
    assert_eq!(r.status, "ok");
    assert!(
        r.front_mean_rel_error < 0.12,
        "front mean error {:.3}",
        r.front_mean_rel_error
    );
    assert!(
        r.height_mean_rel_error < 0.15,
        "height mean error {:.3}",
        r.height_mean_rel_error
    );
    assert!(
        r.max_volume_drift < 0.01,
        "volume drift {}",
        r.max_volume_drift
    );
}
