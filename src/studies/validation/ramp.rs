//! The seed's dam break over a ramp: a column released against a 45-degree ramp of Monaghan
//! repulsive particles; Ritter's bound before the toe, no liquid through the ramp.

use super::common::{run_scene_variant, stopped_lines, variants, write};
use crate::io::csv::{fixed, Table};
use crate::io::plot::{self, Series};
use crate::sph::kernel::KernelKind;
use crate::sph::solver::DensityMethod;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// Geometry of the ramp case, read from the scene's probes and first fluid box.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RampGeometry {
    /// column side L (m): HT0 = SR0 = L
    pub column: f64,
    /// x of the ramp's toe (m)
    pub toe: f64,
}

/// One variant of the ramp case.
#[derive(Clone, Debug, Serialize)]
pub struct RampResult {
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
    /// diagnosis of an unstable run
    pub failure: Option<String>,
    /// largest number of fluid particles inside the ramp at a sampled time
    pub max_inside_ramp: f64,
    /// largest |volume drift|
    pub max_volume_drift: f64,
    /// time the front reaches the toe (s)
    pub t_toe: Option<f64>,
    /// largest (Z - 1) / (2 T) before the toe (T = t sqrt(g/L), Z = SR/SR0): Ritter's
    /// frictionless shallow-water front is the upper bound 1
    pub max_ritter_ratio: f64,
    /// HT/HT0 at the end
    pub final_ht: f64,
    /// SR/SR0 at the end
    pub final_sr: f64,
    /// (t, HT/HT0, SR/SR0)
    #[serde(skip)]
    pub curve: Vec<(f64, f64, f64)>,
}

/// Run the ramp scene with one variant (at `dx` when given) in `work` (removed afterwards).
pub fn ramp_run(
    scene_path: &Path,
    dx: Option<f64>,
    geometry: RampGeometry,
    label: &str,
    d: DensityMethod,
    kern: KernelKind,
    work: &Path,
) -> Result<RampResult, String> {
    let g = 9.81;
    let l = geometry.column;
    let run = run_scene_variant(scene_path, d, kern, dx, work)?;
    let _ = std::fs::remove_dir_all(work);
    let (ifr, iht, iin) = (
        run.column("front_x")?,
        run.column("back_height")?,
        run.column("inside_ramp")?,
    );
    let (s, rows) = (&run.summary, &run.rows);
    let curve: Vec<(f64, f64, f64)> = rows
        .iter()
        .map(|r| (r[0], r[iht] / l, r[ifr] / l))
        .collect();
    let max_inside = rows.iter().map(|r| r[iin]).fold(0.0, f64::max);
    let sr: Vec<(f64, f64)> = curve.iter().map(|c| (c.0, c.2)).collect();
    let t_toe = super::common::first_reach(&sr, geometry.toe / l);
    let max_ritter = curve
        .iter()
        .filter(|c| t_toe.is_none_or(|tt| c.0 <= tt))
        .map(|c| (c.0 * (g / l).sqrt(), c.2))
        .filter(|&(tt, _)| tt > 0.3)
        .map(|(tt, z)| (z - 1.0) / (2.0 * tt))
        .fold(0.0, f64::max);
    let last = curve.last().copied().unwrap_or((0.0, f64::NAN, f64::NAN));
    let r = RampResult {
        variant: label.to_string(),
        dx: run.scene.dx,
        particles: s.fluid_particles + s.boundary_particles,
        steps: s.steps,
        wall_seconds: s.wall_seconds,
        status: s.status.clone(),
        failure: s.failure.clone(),
        max_inside_ramp: max_inside,
        max_volume_drift: s.max_volume_drift,
        t_toe,
        max_ritter_ratio: max_ritter,
        final_ht: last.1,
        final_sr: last.2,
        curve,
    };
    Ok(r)
}

/// One row of a run's `curves-K.csv`.
#[derive(Serialize, Default)]
struct CurveRow {
    #[serde(serialize_with = "fixed::<4, _>")]
    t: f64,
    #[serde(serialize_with = "fixed::<5, _>")]
    ht_over_ht0: f64,
    #[serde(serialize_with = "fixed::<5, _>")]
    sr_over_sr0: f64,
}

/// The summary row of a variant (`summary.csv`); `toe` is the formatted time at the toe.
fn summary_row(r: &RampResult, toe: &str) -> Vec<String> {
    vec![
        r.variant.clone(),
        r.dx.to_string(),
        r.particles.to_string(),
        r.steps.to_string(),
        format!("{:.3}", r.wall_seconds),
        r.status.clone(),
        r.max_inside_ramp.to_string(),
        format!("{:.3e}", r.max_volume_drift),
        toe.to_string(),
        format!("{:.4}", r.max_ritter_ratio),
        format!("{:.4}", r.final_ht),
        format!("{:.4}", r.final_sr),
    ]
}

/// Run the ramp scene with every variant; write report.md, summary.csv, curves-K.csv and two SVG
/// figures into `out`.
pub fn ramp_report(
    scene_path: &Path,
    dx: Option<f64>,
    geometry: RampGeometry,
    out: &Path,
    quiet: bool,
    command: &str,
) -> Result<Vec<RampResult>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let l = geometry.column;
    let mut results = Vec::new();
    for (k, (label, d, kern)) in variants().into_iter().enumerate() {
        let work = out.join(format!("run-{k}"));
        let r = ramp_run(scene_path, dx, geometry, &label, d, kern, &work)?;
        if !quiet {
            eprintln!(
                "ramp, {label}: {} particles inside the ramp at most, drift {:.1e}, {:.1} s",
                r.max_inside_ramp, r.max_volume_drift, r.wall_seconds
            );
        }
        results.push(r);
    }
    let series = |f: fn(&(f64, f64, f64)) -> f64| -> Vec<Series> {
        results
            .iter()
            .enumerate()
            .map(|(k, r)| Series {
                label: r.variant.clone(),
                points: r.curve.iter().map(|c| (c.0, f(c))).collect(),
                markers: false,
                colour: plot::colour(k),
            })
            .collect()
    };
    write(
        out,
        "height.svg",
        &plot::chart(
            "Dam break over a ramp: water height at the back wall",
            "t (s)",
            "HT / HT0 (-)",
            &series(|c| c.1),
        ),
    )?;
    write(
        out,
        "front.svg",
        &plot::chart(
            "Dam break over a ramp: surge front",
            "t (s)",
            "SR / SR0 (-)",
            &series(|c| c.2),
        ),
    )?;
    let mut summary = Table {
        header: "variant,dx,particles,steps,wall_seconds,status,max_inside_ramp,max_volume_drift,t_toe,max_ritter_ratio,final_ht,final_sr".split(',').map(String::from).collect(),
        rows: Vec::new(),
    };
    let mut md = String::new();
    let _ = writeln!(md, "# Dam break over a ramp (the seed's set-up), 2D\n");
    let _ = writeln!(
        md,
        "Scene `{}`: a square column of side L = {l} m against the back wall, a 45-degree ramp with 2.5 m legs from x = {} m (one row of Monaghan repulsive particles), no right wall, 6 s; dx = L/{:.0}. Reproduce with `{command}`.\n",
        scene_path.display(),
        geometry.toe,
        l / results[0].dx
    );
    let _ = writeln!(md, "HT/HT0: the water height at the back wall over its initial height L; SR/SR0: the surge front (largest x of the liquid) over its initial position L. Inside the ramp: the largest number of fluid particles found inside the ramp's triangle at any sampled time (0.02 s). Ritter: before the front reaches the toe, the largest (Z - 1)/(2T) with Z = SR/SR0 and T = t sqrt(g/L); Ritter's frictionless shallow-water front Z = 1 + 2T is an upper bound, so this must stay below 1.\n");
    let _ = writeln!(md, "| variant | particles | steps | wall time (s) | front at the toe (s) | Ritter ratio | HT/HT0 at 6 s | SR/SR0 at 6 s | inside the ramp | volume drift | status |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for (k, r) in results.iter().enumerate() {
        let toe = r.t_toe.map(|t| format!("{t:.3}")).unwrap_or("-".into());
        summary.rows.push(summary_row(r, &toe));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} | {toe} | {:.3} | {:.3} | {:.2} | {} | {:.1e} | {} |",
            r.variant,
            r.particles,
            r.steps,
            r.wall_seconds,
            r.max_ritter_ratio,
            r.final_ht,
            r.final_sr,
            r.max_inside_ramp,
            r.max_volume_drift,
            r.status
        );
        let rows: Vec<CurveRow> = r
            .curve
            .iter()
            .map(|p| CurveRow {
                t: p.0,
                ht_over_ht0: p.1,
                sr_over_sr0: p.2,
            })
            .collect();
        let p = out.join(format!("curves-{k}.csv"));
        crate::io::csv::write(&p, &rows).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    stopped_lines(
        &mut md,
        results.iter().map(|r| (r.variant.as_str(), &r.failure)),
    );
    let _ = writeln!(md, "\n![height](height.svg)\n\n![front](front.svg)\n\nNot checked: the front against Martin & Moyce before the ramp. Their Table 2 here is for the column of height 2a (n^2 = 2); the square column (n^2 = 1) accelerates over a shorter time, so the two do not collapse at T < 2 even in M&M's scaling T = n t sqrt(g/a), and the n^2 = 1 table is not among the shipped data. The n^2 = 2 comparison is the `dambreak-2d` case. After the ramp the front is a jet of spray: SR/SR0 then follows its leading particles. Curves: `curves-K.csv`, K the row of the table from 0.");
    let p = out.join("summary.csv");
    summary
        .write(&p)
        .map_err(|e| format!("{}: {e}", p.display()))?;
    write(out, "report.md", &md)?;
    Ok(results)
}
