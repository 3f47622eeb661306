//! The combined table of a full `sloshing-opt validate`: every case's summation-against-rate
//! figures side by side.

use super::dambreak::DamBreakResult;
use super::droplet::DropletResult;
use super::ramp::RampResult;
use super::sloshing::SloshResult;
use std::path::Path;

/// The summation-against-rate table over every case: `out/report.md`.
pub fn summary_report(
    out: &Path,
    dams: &[(&str, &[DamBreakResult])],
    slosh: &[SloshResult],
    ramp: &[RampResult],
    droplet: &[DropletResult],
    command: &str,
) -> Result<(), String> {
    use std::fmt::Write;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Validation: summation against rate density, every case\n"
    );
    let links: Vec<String> = dams
        .iter()
        .map(|(case, _)| format!("[{case}]({case}/report.md)"))
        .chain(std::iter::once(
            "[sloshing](sloshing/report.md)".to_string(),
        ))
        .chain((!ramp.is_empty()).then(|| "[ramp](ramp/report.md)".to_string()))
        .chain(
            [2, 3]
                .into_iter()
                .filter(|d| droplet.iter().any(|r| r.dim == *d))
                .map(|d| format!("[droplet-{d}d](droplet-{d}d/report.md)")),
        )
        .collect();
    let _ = writeln!(
        md,
        "Reproduce with `{command}` ({} threads). Per case: {}.\n",
        rayon::current_num_threads(),
        links.join(", ")
    );
    let _ = writeln!(md, "| case | density | kernel | dx (mm) | particles | wall time (s) | accuracy | volume drift | status |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let split = |v: &str| {
        let mut it = v.splitn(2, ", ");
        (
            it.next().unwrap_or("").to_string(),
            it.next().unwrap_or("").to_string(),
        )
    };
    for (case, dam) in dams {
        for r in dam.iter() {
            let (d, k) = split(&r.variant);
            let _ = writeln!(
            md,
            "| {case} | {d} | {k} | {:.2} | {} | {:.1} | front {:.1} % mean / {:.1} % max, column {:.1} % / {:.1} % | {:.1e} | {} |",
            r.dx * 1e3,
            r.particles,
            r.wall_seconds,
            100.0 * r.front_mean_rel_error,
            100.0 * r.front_max_rel_error,
            100.0 * r.height_mean_rel_error,
            100.0 * r.height_max_rel_error,
            r.max_volume_drift,
            r.status
        );
        }
    }
    for r in slosh {
        let (d, k) = split(&r.variant);
        let _ = writeln!(
            md,
            "| sloshing, {} | {d} | {k} | {:.2} | {} | {:.1} | peak {:.4} at tau {:.3}; mean H/L {:+.1} % against the steady tilt | {:.1e} | {} |",
            r.design,
            r.dx * 1e3,
            r.particles,
            r.wall_seconds,
            r.peak_h_over_l,
            r.peak_tau,
            100.0 * (r.mean_h_over_l_accelerated / r.steady_h_over_l - 1.0),
            r.max_volume_drift,
            r.status
        );
    }
    for r in ramp {
        let (d, k) = split(&r.variant);
        let _ = writeln!(
            md,
            "| ramp | {d} | {k} | {:.0} | {} | {:.1} | HT/HT0 {:.3}, SR/SR0 {:.2} at 6 s; Ritter ratio {:.3} (< 1); {} particles inside the ramp | {:.1e} | {} |",
            r.dx * 1e3,
            r.particles,
            r.wall_seconds,
            r.final_ht,
            r.final_sr,
            r.max_ritter_ratio,
            r.max_inside_ramp,
            r.max_volume_drift,
            r.status
        );
    }
    for r in droplet {
        let (d, k) = split(&r.variant);
        let _ = writeln!(
            md,
            "| droplet {}D | {d} | {k} | {:.2} | {} | {:.1} | crater {:.2} mm, jet {:.2} mm, asymmetry {:.3} mm | {:.1e} | {} |",
            r.dim,
            r.dx * 1e3,
            r.particles,
            r.wall_seconds,
            r.crater_depth * 1e3,
            r.jet_height * 1e3,
            r.max_asymmetry * 1e3,
            r.max_volume_drift,
            r.status
        );
    }
    let _ = writeln!(
        md,
        "\nThe 3D dam break is Martin & Moyce's column between two symmetry planes (the seed's own 3D column, L = 0.5 m over 2 s, has no reference data and is not run). Accuracy columns: dam breaks against Martin & Moyce (front Z > 1.2, T <= 3; column tau <= 3); sloshing against the exact steady tilt; the ramp against Ritter's bound and its own solid; the droplet has no reference (its convergence with dx is in its report)."
    );
    crate::io::atomic::write_atomic(&out.join("report.md"), md.as_bytes())
        .map_err(|e| e.to_string())
}
