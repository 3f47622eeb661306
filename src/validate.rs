//! `sloshing-opt validate`: validation against experiments. Implemented so far: the 2D dam break
//! of Martin & Moyce (1952), n^2 = 2, against their Table 2 (surge front) and Table 6 (residual
//! column height), for the density/kernel pairs the seed compared, with accuracy and wall time
//! side by side.

use crate::design::SolverOptions;
use crate::kernel::KernelKind;
use crate::plot::{self, Series};
use crate::scene::{run_loaded, Scene};
use crate::solver::DensityMethod;
use serde::Serialize;
use std::path::Path;

/// Column width a of the Martin & Moyce column (2.25 in, m).
pub const MM_A: f64 = 0.05715;

/// One variant's result.
#[derive(Clone, Debug, Serialize)]
pub struct DamBreakResult {
    /// density approach and kernel
    pub variant: String,
    /// particle spacing (m)
    pub dx: f64,
    /// fluid particles
    pub fluid_particles: usize,
    /// all particles
    pub particles: usize,
    /// steps
    pub steps: u64,
    /// wall seconds
    pub wall_seconds: f64,
    /// ok or unstable
    pub status: String,
    /// the diagnosis of an unstable run
    pub failure: Option<String>,
    /// mean relative error of the front Z against Table 2 over the points with Z > 1.2
    pub front_mean_rel_error: f64,
    /// maximum of the same
    pub front_max_rel_error: f64,
    /// mean relative error of the back-wall height H against Table 6 (all points)
    pub height_mean_rel_error: f64,
    /// maximum of the same
    pub height_max_rel_error: f64,
    /// largest |volume drift|
    pub max_volume_drift: f64,
    /// (T, Z) of the run
    #[serde(skip)]
    pub front: Vec<(f64, f64)>,
    /// (tau, H) of the run
    #[serde(skip)]
    pub height: Vec<(f64, f64)>,
}

/// Read a reference CSV (comment lines start with #, one header row).
pub fn read_reference(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (n, l) in text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .enumerate()
        .skip(1)
    {
        let f: Vec<&str> = l.split(',').collect();
        let (Some(a), Some(b)) = (
            f.first().and_then(|x| x.trim().parse().ok()),
            f.get(1).and_then(|x| x.trim().parse().ok()),
        ) else {
            return Err(format!(
                "{}: data row {} is not two numbers: {l}",
                path.display(),
                n + 1
            ));
        };
        out.push((a, b));
    }
    Ok(out)
}

/// Linear interpolation of a curve sorted by x; None outside its range.
pub fn interpolate(curve: &[(f64, f64)], x: f64) -> Option<f64> {
    let k = curve.windows(2).position(|w| w[0].0 <= x && x <= w[1].0)?;
    let (a, b) = (curve[k], curve[k + 1]);
    Some(if b.0 > a.0 {
        a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
    } else {
        a.1
    })
}

/// Mean and max relative error of `sim` against reference points (x, y) with y > `min_y`.
pub fn rel_errors(sim: &[(f64, f64)], reference: &[(f64, f64)], min_y: f64) -> (f64, f64) {
    let errs: Vec<f64> = reference
        .iter()
        .filter(|p| p.1 > min_y)
        .filter_map(|&(x, y)| interpolate(sim, x).map(|s| (s - y).abs() / y))
        .collect();
    if errs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    (
        errs.iter().sum::<f64>() / errs.len() as f64,
        errs.iter().cloned().fold(0.0, f64::max),
    )
}

/// The variants compared: our default, and the seed's pairings.
pub fn variants() -> Vec<(String, DensityMethod, KernelKind)> {
    vec![
        (
            "rate, cubic spline (default)".into(),
            DensityMethod::Rate,
            KernelKind::CubicSpline,
        ),
        (
            "rate, Poly6 (seed)".into(),
            DensityMethod::Rate,
            KernelKind::Poly6,
        ),
        (
            "summation, Spiky (seed)".into(),
            DensityMethod::Summation,
            KernelKind::Spiky,
        ),
        (
            "summation, cubic spline".into(),
            DensityMethod::Summation,
            KernelKind::CubicSpline,
        ),
    ]
}

/// Run the dam break scene `scene_path` with one variant; `data` holds the Martin & Moyce CSVs.
pub fn dambreak_variant(
    scene_path: &Path,
    data: &Path,
    label: &str,
    density: DensityMethod,
    kernel: KernelKind,
    work: &Path,
) -> Result<DamBreakResult, String> {
    let mut scene = Scene::from_file(scene_path).map_err(|e| e.to_string())?;
    scene.solver = SolverOptions {
        density,
        kernel,
        ..scene.solver.clone()
    };
    let dir = scene_path.parent().unwrap_or(Path::new("."));
    let s = run_loaded(&scene, &scene_path.display().to_string(), dir, work, true)
        .map_err(|e| e.to_string())?;
    let probes = std::fs::read_to_string(work.join("probes.csv")).map_err(|e| e.to_string())?;
    let g = 9.81;
    let a = MM_A;
    let mut front = Vec::new();
    let mut height = Vec::new();
    for l in probes.lines().skip(1) {
        let f: Vec<f64> = l
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        if f.len() < 3 {
            continue;
        }
        // T = t sqrt(2 g/a), Z = x_front/a (particle front: dx/2 beyond the continuum front,
        // hence the comparison for Z > 1.2 only); tau = t sqrt(g/a), H = eta/(2a)
        front.push((f[0] * (2.0 * g / a).sqrt(), f[1] / a));
        height.push((f[0] * (g / a).sqrt(), f[2] / (2.0 * a)));
    }
    let t2 = read_reference(&data.join("martin_moyce_1952_table2_surge_front_n2_2_a2.25in.csv"))?;
    let t6 =
        read_reference(&data.join("martin_moyce_1952_table6_residual_height_n2_2_a2.25in.csv"))?;
    let (fm, fx) = rel_errors(&front, &t2, 1.2);
    let (hm, hx) = rel_errors(&height, &t6, 0.0);
    Ok(DamBreakResult {
        variant: label.into(),
        dx: scene.dx,
        fluid_particles: s.fluid_particles,
        particles: s.fluid_particles + s.boundary_particles,
        steps: s.steps,
        wall_seconds: s.wall_seconds,
        status: s.status,
        failure: s.failure,
        front_mean_rel_error: fm,
        front_max_rel_error: fx,
        height_mean_rel_error: hm,
        height_max_rel_error: hx,
        max_volume_drift: s.max_volume_drift,
        front,
        height,
    })
}

/// Run every variant and write report.md, summary.csv and two SVG figures into `out`.
pub fn dambreak_report(
    scene_path: &Path,
    data: &Path,
    out: &Path,
    quiet: bool,
) -> Result<Vec<DamBreakResult>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut results = Vec::new();
    for (k, (label, d, kern)) in variants().into_iter().enumerate() {
        let work = out.join(format!("run-{k}"));
        let r = dambreak_variant(scene_path, data, &label, d, kern, &work)?;
        if !quiet {
            eprintln!(
                "{label}: front error mean {:.1} % max {:.1} %, height error mean {:.1} % max {:.1} %, {:.1} s",
                100.0 * r.front_mean_rel_error, 100.0 * r.front_max_rel_error, 100.0 * r.height_mean_rel_error, 100.0 * r.height_max_rel_error, r.wall_seconds
            );
        }
        let _ = std::fs::remove_dir_all(&work);
        results.push(r);
    }
    let t2 = read_reference(&data.join("martin_moyce_1952_table2_surge_front_n2_2_a2.25in.csv"))?;
    let t6 =
        read_reference(&data.join("martin_moyce_1952_table6_residual_height_n2_2_a2.25in.csv"))?;
    let mut fs = vec![Series {
        label: "Martin & Moyce Table 2".into(),
        points: t2,
        markers: true,
        colour: "black".into(),
    }];
    let mut hs = vec![Series {
        label: "Martin & Moyce Table 6".into(),
        points: t6,
        markers: true,
        colour: "black".into(),
    }];
    for (k, r) in results.iter().enumerate() {
        fs.push(Series {
            label: r.variant.clone(),
            points: r.front.iter().copied().filter(|p| p.0 <= 3.6).collect(),
            markers: false,
            colour: plot::colour(k),
        });
        hs.push(Series {
            label: r.variant.clone(),
            points: r.height.iter().copied().filter(|p| p.0 <= 7.6).collect(),
            markers: false,
            colour: plot::colour(k),
        });
    }
    let w = |name: &str, svg: String| {
        crate::io_util::write_atomic(&out.join(name), svg.as_bytes()).map_err(|e| e.to_string())
    };
    w(
        "front.svg",
        plot::chart(
            "Dam break 2D: surge front",
            "T = t sqrt(2g/a) (-)",
            "Z = x_front / a (-)",
            &fs,
        ),
    )?;
    w(
        "height.svg",
        plot::chart(
            "Dam break 2D: residual column at the back wall",
            "tau = t sqrt(g/a) (-)",
            "H = eta / (2a) (-)",
            &hs,
        ),
    )?;
    let mut csv = String::from("variant,dx,particles,fluid_particles,steps,wall_seconds,status,front_mean_rel_error,front_max_rel_error,height_mean_rel_error,height_max_rel_error,max_volume_drift\n");
    let mut md = String::new();
    use std::fmt::Write;
    let _ = writeln!(
        md,
        "# Dam break in a box, 2D, against Martin & Moyce (1952)\n"
    );
    let _ = writeln!(md, "Scene `{}` (column a = 2.25 in, height 2a, dx = a/{:.0}); reproduce with `sloshing-opt validate --out {}`.\n", scene_path.display(), MM_A / results[0].dx, out.display());
    let _ = writeln!(md, "Front: Z = x_front/a (largest x of the fluid particles) against T = t sqrt(2g/a), Table 2, for Z > 1.2 (a particle front is meaningful there). Height: H = eta/(2a) on a gauge one dx off the back wall against tau = t sqrt(g/a), Table 6, all points. Errors are relative, at the table's times (linear interpolation of the run).\n");
    let _ = writeln!(md, "| variant | particles | steps | wall time (s) | front error mean / max | height error mean / max | volume drift | status |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for r in &results {
        let _ = writeln!(
            csv,
            "\"{}\",{},{},{},{},{:.3},{},{:.5},{:.5},{:.5},{:.5},{:.3e}",
            r.variant,
            r.dx,
            r.particles,
            r.fluid_particles,
            r.steps,
            r.wall_seconds,
            r.status,
            r.front_mean_rel_error,
            r.front_max_rel_error,
            r.height_mean_rel_error,
            r.height_max_rel_error,
            r.max_volume_drift
        );
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} | {:.1} % / {:.1} % | {:.1} % / {:.1} % | {:.1e} | {} |",
            r.variant,
            r.particles,
            r.steps,
            r.wall_seconds,
            100.0 * r.front_mean_rel_error,
            100.0 * r.front_max_rel_error,
            100.0 * r.height_mean_rel_error,
            100.0 * r.height_max_rel_error,
            r.max_volume_drift,
            r.status
        );
    }
    for r in results.iter().filter(|r| r.failure.is_some()) {
        let _ = writeln!(
            md,
            "\n`{}` stopped: {} (its errors are over the times it reached).",
            r.variant,
            r.failure.clone().unwrap_or_default()
        );
    }
    let _ = writeln!(md, "\n![front](front.svg)\n\n![height](height.svg)\n\nReference scatter between transcriptions of Martin & Moyce is 1-3 % (designs/validation/data, shared README); the other validation cases (3D column, ramp, droplet, sloshing tank) are not implemented yet.");
    crate::io_util::write_atomic(&out.join("summary.csv"), csv.as_bytes())
        .map_err(|e| e.to_string())?;
    crate::io_util::write_atomic(&out.join("report.md"), md.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok(results)
}
