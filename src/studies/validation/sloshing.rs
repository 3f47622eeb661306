//! The Rajagounder sloshing tank (no baffle, two baffles) against the exact steady tilt, the
//! linear transient (area discrepancy) and the seed's numbers.

use super::common::{interpolate, read_columns, variants};
use crate::io::csv::{fixed, Table};
use crate::io::plot::{self, Series};
use crate::sph::kernel::KernelKind;
use crate::sph::solver::DensityMethod;
use serde::Serialize;
use std::path::Path;

// ---------------------------------------------------------------------------------------------

const SLOSH_DESIGNS: [(&str, &str); 2] = [
    (
        "rajagounder-no-baffle",
        include_str!("../../../designs/rajagounder-no-baffle.toml"),
    ),
    (
        "rajagounder-two-baffles",
        include_str!("../../../designs/rajagounder-two-baffles.toml"),
    ),
];

/// The seed thesis's numbers for the two-baffle design: peak H/L, its tau, and the area it
/// reports under its sloshing curve.
pub const SEED_TWO_BAFFLES: (f64, f64, f64) = (0.1464, 0.37, 0.054);

/// One design and variant of the sloshing case.
#[derive(Clone, Debug, Serialize)]
pub struct SloshResult {
    /// design name
    pub design: String,
    /// density approach and kernel
    pub variant: String,
    /// particle spacing (m)
    pub dx: f64,
    /// all particles
    pub particles: usize,
    /// steps
    pub steps: u64,
    /// wall seconds
    pub wall_seconds: f64,
    /// ok or unstable
    pub status: String,
    /// diagnosis
    pub failure: Option<String>,
    /// peak H/L at the right wall
    pub peak_h_over_l: f64,
    /// its tau
    pub peak_tau: f64,
    /// integral of |H/L - rest| d tau
    pub integrated_sloshing: f64,
    /// mean H/L while the acceleration acts (about one period of the first mode)
    pub mean_h_over_l_accelerated: f64,
    /// the exact steady tilt's H/L at the right wall (rigid-body equilibrium of the compartment)
    pub steady_h_over_l: f64,
    /// area between the run's H/L(tau) and the linear analytic curve (no-baffle tank only)
    pub area_discrepancy: Option<f64>,
    /// number of intervals between crossings of the two curves
    pub area_intervals: usize,
    /// largest |volume drift|
    pub max_volume_drift: f64,
    /// the walls' model that made the figures (the design's `[solver] boundary`)
    pub walls: crate::sph::options::BoundaryMethod,
    /// the measurement version of the heights ([`crate::tank::gauge::MEASUREMENT`])
    pub measurement: &'static str,
    /// (tau, H/L)
    #[serde(skip)]
    pub curve: Vec<(f64, f64)>,
}

/// Graphical accuracy (the seed's equations 4-1 and 4-2): split the tau range of the reference
/// where the two curves cross and add up the area between them interval by interval
/// (trapezoids on the reference's points, the run interpolated there). Returns the total area
/// and the intervals (tau_start, tau_end, area).
pub fn area_discrepancy(
    sim: &[(f64, f64)],
    reference: &[(f64, f64)],
) -> (f64, Vec<(f64, f64, f64)>) {
    let pts: Vec<(f64, f64)> = reference
        .iter()
        .filter_map(|&(x, y)| interpolate(sim, x).map(|s| (x, s - y)))
        .collect();
    let mut intervals = Vec::new();
    if pts.len() < 2 {
        return (0.0, intervals);
    }
    let (mut start, mut area) = (pts[0].0, 0.0);
    // sign of the last non-zero difference: a crossing can also sit exactly on a point
    let mut last = pts[0].1.signum() * (pts[0].1 != 0.0) as i32 as f64;
    for w in pts.windows(2) {
        let ((x0, d0), (x1, d1)) = (w[0], w[1]);
        if d0 == 0.0 && d1 != 0.0 && last != 0.0 && d1.signum() != last && x0 > start {
            intervals.push((start, x0, area));
            start = x0;
            area = 0.0;
        }
        if d1 != 0.0 {
            last = d1.signum();
        }
        if d0 * d1 < 0.0 {
            // the curves cross inside this step: split it at the crossing
            let xc = x0 + (x1 - x0) * d0.abs() / (d0.abs() + d1.abs());
            area += 0.5 * d0.abs() * (xc - x0);
            intervals.push((start, xc, area));
            start = xc;
            area = 0.5 * d1.abs() * (x1 - xc);
        } else {
            area += 0.5 * (d0.abs() + d1.abs()) * (x1 - x0);
        }
    }
    intervals.push((start, pts[pts.len() - 1].0, area));
    (intervals.iter().map(|i| i.2).sum(), intervals)
}

/// One row of a run's curve CSV.
#[derive(Serialize, Default)]
struct CurveRow {
    #[serde(serialize_with = "fixed::<5, _>")]
    tau: f64,
    #[serde(serialize_with = "fixed::<6, _>")]
    h_over_l: f64,
}

/// Run one design with one variant at `dx`; its curve goes to `out/<name>-<density>-<kernel>.csv`.
fn slosh_run(
    (name, text): (&str, &str),
    (label, density, kernel): (&str, DensityMethod, KernelKind),
    dx: f64,
    analytic: &[(f64, f64)],
    out: &Path,
) -> Result<SloshResult, String> {
    use crate::tank::design::Design;
    use crate::tank::eval::{run_design, RunOptions};
    let mut d = Design::from_toml(text, &format!("{name}.toml")).map_err(|e| e.to_string())?;
    d.resolution.dim = 2;
    d.resolution.dx = dx;
    d.solver.density = density;
    d.solver.kernel = kernel;
    // the seed's figures and the linear theory cover the accelerated second only
    d.excitation.end_time = d.excitation.duration;
    let run = run_design(&d, &RunOptions::default()).map_err(|e| e.to_string())?;
    let m = &run.metrics;
    let g = &m.geometry;
    let a = d.excitation.acceleration;
    let grav = d.excitation.gravity;
    // the compartment at the right wall: from the last baffle's face to the wall
    let lc = match g.baffle_x.last() {
        Some(&xb) if g.baffle_height >= g.height => g.length - xb - 0.5 * g.baffle_thickness,
        _ => g.length,
    };
    let steady = (g.fill_height + a / grav * 0.5 * lc) / g.length;
    let t_acc = d.excitation.duration.min(d.excitation.end_time);
    let acc: Vec<f64> = run
        .samples
        .iter()
        .filter(|s| s.t > 0.0 && s.t <= t_acc)
        .map(|s| s.h_over_l)
        .collect();
    let mean = acc.iter().sum::<f64>() / acc.len().max(1) as f64;
    let curve: Vec<(f64, f64)> = run.samples.iter().map(|s| (s.tau, s.h_over_l)).collect();
    let (area, intervals) = if g.baffle_x.is_empty() {
        let (a, i) = area_discrepancy(&curve, analytic);
        (Some(a), i.len())
    } else {
        (None, 0)
    };
    let curve_rows: Vec<CurveRow> = curve
        .iter()
        .map(|&(tau, h_over_l)| CurveRow { tau, h_over_l })
        .collect();
    let slug = format!("{name}-{}-{}.csv", density.name(), kernel.name());
    crate::io::csv::write(&out.join(&slug), &curve_rows).map_err(|e| format!("{slug}: {e}"))?;
    Ok(SloshResult {
        design: name.into(),
        variant: label.to_string(),
        dx: g.dx,
        particles: m.fluid_particles + m.boundary_particles,
        steps: m.steps,
        wall_seconds: m.wall_seconds,
        status: m.status.clone(),
        failure: m.failure.clone(),
        peak_h_over_l: m.peak_h_over_l,
        peak_tau: m.peak_tau,
        integrated_sloshing: m.integrated_sloshing,
        mean_h_over_l_accelerated: mean,
        steady_h_over_l: steady,
        area_discrepancy: area,
        area_intervals: intervals,
        max_volume_drift: m.max_volume_drift,
        walls: m.boundary,
        measurement: m.measurement,
        curve,
    })
}

/// The report's line on what made the figures: the walls' model and the measurement version of
/// every run (one each for the shipped designs; several are listed if the runs differ).
fn walls_and_measurement(results: &[SloshResult]) -> String {
    let (mut walls, mut versions) = (Vec::new(), Vec::new());
    for r in results {
        if !walls.contains(&r.walls) {
            walls.push(r.walls);
        }
        if !versions.contains(&r.measurement) {
            versions.push(r.measurement);
        }
    }
    let walls: Vec<String> = walls
        .iter()
        .map(|w| format!("{} (`[solver] boundary = \"{}\"`)", w.walls(), w.key()))
        .collect();
    format!(
        "{} of the shipped designs; measured with measurement {} (the versions: results/README.md)",
        walls.join(", "),
        versions.join(", ")
    )
}

/// The H/L figure of one design: every variant, the exact steady tilt, the linear theory (no
/// baffle) or the seed's peak (two baffles).
fn slosh_figure(
    out: &Path,
    name: &str,
    results: &[SloshResult],
    analytic: &[(f64, f64)],
) -> Result<(), String> {
    let mut series: Vec<Series> = Vec::new();
    if name == "rajagounder-no-baffle" {
        series.push(Series {
            label: "linear analytic (qualitative)".into(),
            points: analytic.to_vec(),
            markers: false,
            colour: "#888888".into(),
        });
    }
    let mut steady = f64::NAN;
    for (k, r) in results.iter().filter(|r| r.design == name).enumerate() {
        steady = r.steady_h_over_l;
        series.push(Series {
            label: r.variant.clone(),
            points: r.curve.clone(),
            markers: false,
            colour: plot::colour(k),
        });
    }
    let tmax = results
        .iter()
        .filter(|r| r.design == name)
        .flat_map(|r| r.curve.last().map(|p| p.0))
        .fold(0.0, f64::max);
    series.push(Series {
        label: "exact steady tilt".into(),
        points: vec![(0.0, steady), (tmax, steady)],
        markers: false,
        colour: "black".into(),
    });
    if name == "rajagounder-two-baffles" {
        series.push(Series {
            label: "seed: peak 0.1464 at tau 0.37".into(),
            points: vec![(SEED_TWO_BAFFLES.1, SEED_TWO_BAFFLES.0)],
            markers: true,
            colour: "black".into(),
        });
    }
    let svg = plot::chart(
        &format!("Sloshing 2D, {name}: H/L at the right wall"),
        "tau = t sqrt(a/L) (-)",
        "H/L (-)",
        &series,
    );
    crate::io::atomic::write_atomic(&out.join(format!("{name}.svg")), svg.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The summary row of a run (`summary.csv`).
fn summary_row(r: &SloshResult) -> Vec<String> {
    vec![
        r.design.clone(),
        r.variant.clone(),
        r.dx.to_string(),
        r.particles.to_string(),
        r.steps.to_string(),
        format!("{:.3}", r.wall_seconds),
        r.status.clone(),
        format!("{:.5}", r.peak_h_over_l),
        format!("{:.4}", r.peak_tau),
        format!("{:.5}", r.integrated_sloshing),
        format!("{:.5}", r.mean_h_over_l_accelerated),
        format!("{:.5}", r.steady_h_over_l),
        r.area_discrepancy
            .map(|a| format!("{a:.5}"))
            .unwrap_or_default(),
        format!("{:.3e}", r.max_volume_drift),
    ]
}

/// The report's line of a run.
fn md_line(md: &mut String, r: &SloshResult) {
    use std::fmt::Write;
    let status = match &r.failure {
        Some(f) => format!("unstable: {f}"),
        None => r.status.clone(),
    };
    let _ = writeln!(
        md,
        "| {} | {} | {} | {:.1} | {} | {:.4} | {:.3} | {:.4} | {:.4} | {:.4} | {:+.1} % | {} | {:.1e} |",
        r.design,
        r.variant,
        r.particles,
        r.wall_seconds,
        status,
        r.peak_h_over_l,
        r.peak_tau,
        r.integrated_sloshing,
        r.mean_h_over_l_accelerated,
        r.steady_h_over_l,
        100.0 * (r.mean_h_over_l_accelerated / r.steady_h_over_l - 1.0),
        r.area_discrepancy
            .map(|a| format!("{a:.4} ({} intervals)", r.area_intervals))
            .unwrap_or("-".into()),
        r.max_volume_drift
    );
}

/// Run the no-baffle and two-baffle Rajagounder designs in 2D at `dx` with every variant and
/// write report.md, summary.csv, one curve CSV per run and two SVG figures into `out`.
pub fn sloshing_report(
    data: &Path,
    out: &Path,
    dx: f64,
    quiet: bool,
) -> Result<Vec<SloshResult>, String> {
    use std::fmt::Write;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let analytic = read_columns(
        &data.join("analytic_uniform_acceleration_tank_rajagounder_config.csv"),
        "T",
        "h_rear_over_L",
    )?;
    let mut results = Vec::new();
    for design in SLOSH_DESIGNS {
        for (label, density, kernel) in variants() {
            let r = slosh_run(design, (&label, density, kernel), dx, &analytic, out)?;
            if !quiet {
                eprintln!(
                    "{} {label}: peak H/L {:.4} at tau {:.3}, mean {:.4} against the steady {:.4}, {:.1} s",
                    design.0, r.peak_h_over_l, r.peak_tau, r.mean_h_over_l_accelerated, r.steady_h_over_l, r.wall_seconds
                );
            }
            results.push(r);
        }
    }
    for (name, _) in SLOSH_DESIGNS {
        slosh_figure(out, name, &results, &analytic)?;
    }
    let summary = Table {
        header: "design,variant,dx,particles,steps,wall_seconds,status,peak_h_over_l,peak_tau,integrated_sloshing,mean_h_over_l_accelerated,steady_h_over_l,area_discrepancy,max_volume_drift".split(',').map(String::from).collect(),
        rows: results.iter().map(summary_row).collect(),
    };
    let mut md = String::new();
    let _ = writeln!(md, "# Sloshing tank, 2D: the Rajagounder designs\n");
    let _ = writeln!(md, "Tank 0.370 x 0.140 m, 25 % fill (h0 = 35 mm), a = 1.6 m/s^2 for 1 s, dx = {} mm; {}; reproduce with `sloshing-opt validate sloshing`{}.\n", dx * 1e3, walls_and_measurement(&results), if dx > 0.003 { " --quick" } else { "" });
    let _ = writeln!(md, "References: the exact steady tilt (rigid-body equilibrium of the liquid in the compartment at the right wall, h = h0 + (a/g) Lc/2; the time mean of H/L while the acceleration acts, about one period of the first mode, should match it); the linear analytic transient of the no-baffle tank (`designs/validation/data/analytic_uniform_acceleration_tank_rajagounder_config.csv`; undamped and linear at a tilt of 86 % of the depth, so qualitative only: its area discrepancy is reported, not judged); and the seed's two numbers for the two-baffle design (peak H/L 0.1464 at tau = 0.37; an area of 0.054 under its curve, whose definition the seed does not give).\n");
    let _ = writeln!(md, "| design | variant | particles | wall time (s) | status | peak H/L | tau of peak | integrated sloshing | mean H/L (accelerated) | steady tilt | error | area vs linear theory | volume drift |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &results {
        md_line(&mut md, r);
    }
    let _ = writeln!(md, "\nSeed, two baffles: peak 0.1464 at tau = 0.37, area 0.054 (our integrated sloshing is the integral of |H/L - rest| d tau over 0 <= t <= 1 s, rest = H/L at t = 0).\n\n![no baffle](rajagounder-no-baffle.svg)\n\n![two baffles](rajagounder-two-baffles.svg)");
    let p = out.join("summary.csv");
    summary
        .write(&p)
        .map_err(|e| format!("{}: {e}", p.display()))?;
    crate::io::atomic::write_atomic(&out.join("report.md"), md.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_discrepancy_splits_at_crossings() {
        // sim = x, reference = 1 - x on [0, 1]: they cross at 0.5, each triangle has area 1/4
        let sim: Vec<(f64, f64)> = (0..=10)
            .map(|i| (i as f64 / 10.0, i as f64 / 10.0))
            .collect();
        let reference: Vec<(f64, f64)> = sim.iter().map(|&(x, _)| (x, 1.0 - x)).collect();
        let (total, parts) = area_discrepancy(&sim, &reference);
        assert_eq!(parts.len(), 2);
        assert!((parts[0].1 - 0.5).abs() < 1e-12);
        assert!((total - 0.5).abs() < 1e-12 && (parts[0].2 - 0.25).abs() < 1e-12);
        // identical curves: no area
        assert!(area_discrepancy(&sim, &sim).0.abs() < 1e-15);
    }

    /// The report names the walls and the measurement of its runs, each once, and every one
    /// when the runs differ.
    #[test]
    fn the_report_names_its_walls_and_measurement() {
        use crate::sph::options::BoundaryMethod;
        let run = |walls| SloshResult {
            design: "d".into(),
            variant: "v".into(),
            dx: 0.002,
            particles: 1,
            steps: 1,
            wall_seconds: 0.0,
            status: "ok".into(),
            failure: None,
            peak_h_over_l: 0.1,
            peak_tau: 0.1,
            integrated_sloshing: 0.0,
            mean_h_over_l_accelerated: 0.1,
            steady_h_over_l: 0.1,
            area_discrepancy: None,
            area_intervals: 0,
            max_volume_drift: 0.0,
            walls,
            measurement: crate::tank::gauge::MEASUREMENT,
            curve: Vec::new(),
        };
        let one = walls_and_measurement(&[run(BoundaryMethod::Mdbc), run(BoundaryMethod::Mdbc)]);
        assert_eq!(one.matches("mDBC walls").count(), 1, "{one}");
        assert!(one.contains(&format!(
            "measurement {} (",
            crate::tank::gauge::MEASUREMENT
        )));
        let both = walls_and_measurement(&[
            run(BoundaryMethod::Mdbc),
            run(BoundaryMethod::FixedParticles),
            run(BoundaryMethod::Mdbc),
        ]);
        assert!(
            both.contains("mDBC walls (`[solver] boundary = \"mdbc\"`), DBC walls"),
            "{both}"
        );
    }
}
