//! The quick stability matrix (`sloshing-opt stability --quick`): every case ends with the
//! outcome it states (`studies::stability::cases`): a case expected to hold stays stable, leaks
//! no particle into a wall or a baffle, drifts less in volume than its limit (0.5 %, more for a
//! softer equation of state: `studies::stability::drift_limit`) and creates no energy;
//! a case expected to fail does so with a diagnosis naming the time and the quantity.

#[test]
fn quick_stability_matrix_meets_its_expectations() {
    let out = std::env::temp_dir().join(format!("so-stability-{}", std::process::id()));
    let rs =
        sloshing_opt::studies::stability::run_matrix(&[], true, Default::default(), &out, false)
            .unwrap();
    assert!(rs.len() >= 10, "the quick subset has {} cases", rs.len());
    for r in &rs {
        println!(
            "{:18} {:9} leaked {} drift {:.3} % rho dev {:.2} % v_max {:.2} / c0 {:.2} dE {:.3} W {:.3} {:.1} s",
            r.case,
            r.outcome,
            r.leaked_particles,
            100.0 * r.max_volume_drift,
            100.0 * r.max_density_deviation,
            r.max_speed,
            r.c0,
            r.energy_change,
            r.work,
            r.wall_seconds
        );
        if r.outcome != "stable" {
            let d = r.diagnosis.as_deref().unwrap_or("");
            assert!(
                d.contains("t=") || r.outcome == "refused",
                "{}: a failure must name its time and quantity, got {d:?}",
                r.case
            );
        }
    }
    let failed: Vec<_> = rs.iter().filter(|r| !r.pass).map(|r| &r.case).collect();
    assert!(
        failed.is_empty(),
        "cases that missed their expectation: {failed:?}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| accel-2g |") && report.contains("sloshing-opt stability --quick"));
    let _ = std::fs::remove_dir_all(&out);
}
