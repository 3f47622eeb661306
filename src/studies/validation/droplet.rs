//! The seed's droplet falling into a pool: crater depth, central jet, left/right symmetry,
//! convergence with dx.

use super::common::{run_scene_variant, variants, write};
use crate::io::csv::Table;
use crate::io::plot::{self, Series};
use crate::sph::kernel::KernelKind;
use crate::sph::solver::DensityMethod;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// The droplet case's geometry: the pool's still depth and the offsets of the symmetric gauges.
#[derive(Clone, Debug, Serialize)]
pub struct DropletGeometry {
    /// still water depth (m)
    pub depth: f64,
    /// impact time (s): the drop's lowest point reaches the still surface
    pub t_impact: f64,
}

/// One run of the droplet case.
#[derive(Clone, Debug, Serialize)]
pub struct DropletResult {
    /// 2D or 3D
    pub dim: usize,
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
    /// deepest crater below the still surface on the centre line (m)
    pub crater_depth: f64,
    /// its time (s)
    pub crater_time: f64,
    /// highest rise of the surface on the centre line above the still surface after the crater
    /// (m): the central jet, or the crown closing over the crater where it does
    pub jet_height: f64,
    /// its time (s)
    pub jet_time: f64,
    /// largest |eta(c - d) - eta(c + d)| over the gauge pairs and times (m)
    pub max_asymmetry: f64,
    /// largest |volume drift|
    pub max_volume_drift: f64,
    /// (t, centre-line surface height above the still surface)
    #[serde(skip)]
    pub centre: Vec<(f64, f64)>,
}

/// Run a droplet scene with one variant (at `dx` when given) in `work` (removed afterwards).
pub fn droplet_run(
    scene_path: &Path,
    geo: &DropletGeometry,
    label: &str,
    density: DensityMethod,
    kernel: KernelKind,
    dx: Option<f64>,
    work: &Path,
) -> Result<DropletResult, String> {
    let run = run_scene_variant(scene_path, density, kernel, dx, work)?;
    let _ = std::fs::remove_dir_all(work);
    let ic = run.column("centre")?;
    let (s, header, rows) = (&run.summary, &run.header, &run.rows);
    // gauge pairs: columns l<name> and r<name>
    let pairs: Vec<(usize, usize)> = header
        .iter()
        .enumerate()
        .filter_map(|(i, h)| {
            let rest = h.strip_prefix('l')?;
            let j = header.iter().position(|x| x == &format!("r{rest}"))?;
            Some((i, j))
        })
        .collect();
    if pairs.is_empty() {
        return Err(format!(
            "{}: no gauge pairs (probes named lN and rN) for the symmetry check",
            scene_path.display()
        ));
    }
    let centre: Vec<(f64, f64)> = rows.iter().map(|r| (r[0], r[ic] - geo.depth)).collect();
    let after = |t: f64| t >= geo.t_impact;
    let (crater_time, crater) = centre
        .iter()
        .filter(|c| after(c.0))
        .map(|&(t, e)| (t, -e))
        .fold((f64::NAN, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let (jet_time, jet) = centre
        .iter()
        .filter(|c| crater_time.is_finite() && c.0 > crater_time)
        .copied()
        .fold((f64::NAN, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let asym = rows
        .iter()
        .flat_map(|r| pairs.iter().map(move |&(i, j)| (r[i] - r[j]).abs()))
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    Ok(DropletResult {
        dim: run.scene.dim,
        variant: label.into(),
        dx: run.scene.dx,
        particles: s.fluid_particles + s.boundary_particles,
        steps: s.steps,
        wall_seconds: s.wall_seconds,
        status: s.status.clone(),
        failure: s.failure.clone(),
        crater_depth: crater,
        crater_time,
        jet_height: jet,
        jet_time,
        max_asymmetry: asym,
        max_volume_drift: s.max_volume_drift,
        centre,
    })
}

/// The droplet's summary row (`summary.csv`).
fn summary_row(set: &str, r: &DropletResult) -> Vec<String> {
    vec![
        set.to_string(),
        r.dim.to_string(),
        r.variant.clone(),
        r.dx.to_string(),
        r.particles.to_string(),
        r.steps.to_string(),
        format!("{:.3}", r.wall_seconds),
        r.status.clone(),
        format!("{:.5e}", r.crater_depth),
        format!("{:.5}", r.crater_time),
        format!("{:.5e}", r.jet_height),
        format!("{:.5}", r.jet_time),
        format!("{:.3e}", r.max_asymmetry),
        format!("{:.3e}", r.max_volume_drift),
    ]
}

fn summary_header() -> Vec<String> {
    "set,dim,variant,dx,particles,steps,wall_seconds,status,crater_depth,crater_time,jet_height,jet_time,max_asymmetry,max_volume_drift"
        .split(',')
        .map(String::from)
        .collect()
}

/// Every variant of every scene, then the dx ladder of the default variant of the first scene
/// (reusing the run at the scene's own dx).
fn run_all(
    scenes: &[(&Path, Option<f64>)],
    geo: &DropletGeometry,
    ladder: &[f64],
    out: &Path,
    quiet: bool,
) -> Result<(Vec<DropletResult>, Vec<DropletResult>), String> {
    let mut results = Vec::new();
    let mut ladder_runs = Vec::new();
    let say = |r: &DropletResult| {
        if !quiet {
            eprintln!(
                "droplet {}D, {}, dx {:.2} mm: crater {:.2} mm, jet {:.2} mm, asymmetry {:.3} mm, {:.1} s",
                r.dim,
                r.variant,
                r.dx * 1e3,
                r.crater_depth * 1e3,
                r.jet_height * 1e3,
                r.max_asymmetry * 1e3,
                r.wall_seconds
            );
        }
    };
    for (n, (sc, dx)) in scenes.iter().enumerate() {
        for (k, (label, d, kern)) in variants().into_iter().enumerate() {
            let work = out.join(format!("run-{n}-{k}"));
            let r = droplet_run(sc, geo, &label, d, kern, *dx, &work)?;
            say(&r);
            results.push(r);
        }
    }
    if let Some((first, _)) = scenes.first() {
        let (label, d, kern) = variants().remove(0);
        for (k, &dx) in ladder.iter().enumerate() {
            // the default variant of the first scene already ran at its own dx
            if let Some(r) = results.first().filter(|r| r.dx == dx) {
                ladder_runs.push(r.clone());
                continue;
            }
            let work = out.join(format!("ladder-{k}"));
            let r = droplet_run(first, geo, &label, d, kern, Some(dx), &work)?;
            say(&r);
            ladder_runs.push(r);
        }
    }
    Ok((results, ladder_runs))
}

/// One line of the variants table.
fn variant_line(md: &mut String, r: &DropletResult) {
    let _ = writeln!(
        md,
        "| {} | {} | {:.2} | {} | {} | {:.1} | {:.2} at {:.1} | {:.2} at {:.1} | {:.3} | {:.1e} | {} |",
        r.dim,
        r.variant,
        r.dx * 1e3,
        r.particles,
        r.steps,
        r.wall_seconds,
        r.crater_depth * 1e3,
        r.crater_time * 1e3,
        r.jet_height * 1e3,
        r.jet_time * 1e3,
        r.max_asymmetry * 1e3,
        r.max_volume_drift,
        r.status
    );
}

/// The convergence table of the dx ladder (changes against the finest run).
fn ladder_section(md: &mut String, ladder_runs: &[DropletResult]) {
    if ladder_runs.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Convergence with dx (2D, {})\n",
        ladder_runs[0].variant
    );
    let _ = writeln!(md, "Changes against the finest run.\n");
    let _ = writeln!(md, "| dx (mm) | particles | wall time (s) | crater (mm) | change | jet (mm) | change | asymmetry (mm) | volume drift | status |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    let fine = ladder_runs.iter().min_by(|a, b| a.dx.total_cmp(&b.dx));
    for r in ladder_runs {
        let (dc, dj) = match fine {
            Some(f) => (
                r.crater_depth / f.crater_depth - 1.0,
                r.jet_height / f.jet_height - 1.0,
            ),
            None => (f64::NAN, f64::NAN),
        };
        let _ = writeln!(
            md,
            "| {:.2} | {} | {:.1} | {:.2} | {:+.1} % | {:.2} | {:+.1} % | {:.3} | {:.1e} | {} |",
            r.dx * 1e3,
            r.particles,
            r.wall_seconds,
            r.crater_depth * 1e3,
            100.0 * dc,
            r.jet_height * 1e3,
            100.0 * dj,
            r.max_asymmetry * 1e3,
            r.max_volume_drift,
            r.status
        );
    }
}

/// The centre-line surface of every run: the figure and `centre.csv` (t, then one column per
/// run).
fn centre_curves(out: &Path, all: &[&DropletResult]) -> Result<(), String> {
    let series: Vec<Series> = all
        .iter()
        .enumerate()
        .filter(|(_, r)| r.status == "ok")
        .map(|(k, r)| Series {
            label: format!("{}D {}, dx {:.2} mm", r.dim, r.variant, r.dx * 1e3),
            points: r.centre.iter().map(|c| (c.0 * 1e3, c.1 * 1e3)).collect(),
            markers: false,
            colour: plot::colour(k),
        })
        .collect();
    write(
        out,
        "centre.svg",
        &plot::chart(
            "Droplet into a pool: surface on the centre line",
            "t (ms)",
            "surface above the still level (mm)",
            &series,
        ),
    )?;
    let mut table = Table {
        header: vec!["t".into()],
        rows: Vec::new(),
    };
    for r in all {
        table.header.push(format!(
            "{}D {} dx {:.2} mm",
            r.dim,
            r.variant.replace(',', ""),
            r.dx * 1e3
        ));
    }
    let n = all.iter().map(|r| r.centre.len()).max().unwrap_or(0);
    for i in 0..n {
        let t = all
            .iter()
            .find_map(|r| r.centre.get(i).map(|p| p.0))
            .unwrap_or(f64::NAN);
        let mut row = vec![format!("{t:.4}")];
        for r in all {
            row.push(
                r.centre
                    .get(i)
                    .map(|p| format!("{:.4e}", p.1))
                    .unwrap_or_default(),
            );
        }
        table.rows.push(row);
    }
    let p = out.join("centre.csv");
    table.write(&p).map_err(|e| format!("{}: {e}", p.display()))
}

/// Run the droplet scenes (each with every variant) and the dx ladder, and write
/// `report.md`, `summary.csv`, `centre.csv` and `centre.svg` into `out`.
pub fn droplet_report(
    scenes: &[(&Path, Option<f64>)],
    geo: &DropletGeometry,
    ladder: &[f64],
    out: &Path,
    quiet: bool,
    command: &str,
) -> Result<Vec<DropletResult>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let (mut results, ladder_runs) = run_all(scenes, geo, ladder, out, quiet)?;
    let mut summary = Table {
        header: summary_header(),
        rows: Vec::new(),
    };
    let mut md = String::new();
    let _ = writeln!(md, "# Droplet falling into a pool (the seed's set-up)\n");
    let names: Vec<String> = scenes
        .iter()
        .map(|s| format!("`{}`", s.0.display()))
        .collect();
    let _ = writeln!(md, "Scenes {}: a glass 0.06 m wide and 0.04 m high, water {} m deep (the seed does not state the depth; 0.03 m is our choice), a drop 5 mm across centred 5 mm above the surface, falling at 2.0 m/s, 0.12 s. The 3D glass is square (0.06 m x 0.06 m) and run as its half x >= 0.03 m behind a symmetry plane through the drop's centre. Reproduce with `{command}`.\n", names.join(", "), geo.depth);
    let _ = writeln!(md, "No tabulated data exist. Crater: the deepest the surface on the centre line gets below the still surface after the impact (t >= {:.2} ms). Jet: the highest it rises above the still surface after that (the central jet, or in 2D the crown's sheets closing over the crater where they do: the curves tell which). Surface: the highest crossing of the interpolated fluid fraction 0.5 on a vertical line (splashed particles alone do not count). Asymmetry: the largest difference between the surface heights of the gauge pairs at equal distances left and right of the centre (2D: across x; 3D: across y, the direction the symmetry plane does not mirror), over all sampled times (1 ms).\n", geo.t_impact * 1e3);
    let _ = writeln!(md, "| dim | variant | dx (mm) | particles | steps | wall time (s) | crater (mm) at t (ms) | jet (mm) at t (ms) | asymmetry (mm) | volume drift | status |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &results {
        summary.rows.push(summary_row("variants", r));
        variant_line(&mut md, r);
    }
    summary
        .rows
        .extend(ladder_runs.iter().map(|r| summary_row("ladder", r)));
    ladder_section(&mut md, &ladder_runs);
    for r in results
        .iter()
        .chain(&ladder_runs)
        .filter(|r| r.failure.is_some())
    {
        let _ = writeln!(
            md,
            "\n`{}` ({}D, dx {:.2} mm) stopped: {}",
            r.variant,
            r.dim,
            r.dx * 1e3,
            r.failure.clone().unwrap_or_default()
        );
    }
    let all: Vec<&DropletResult> = results.iter().chain(&ladder_runs).collect();
    centre_curves(out, &all)?;
    let _ = writeln!(md, "\n![centre](centre.svg)\n\nCurves: `centre.csv` (t, then the centre-line surface above the still level of every run, in the order of the tables).");
    let p = out.join("summary.csv");
    summary
        .write(&p)
        .map_err(|e| format!("{}: {e}", p.display()))?;
    write(out, "report.md", &md)?;
    results.extend(ladder_runs);
    Ok(results)
}
