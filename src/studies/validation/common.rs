//! What the validation cases share: reading reference data, interpolating and comparing
//! curves, the density/kernel variants compared, and running a validation scene.

use crate::io::csv::Table;
use crate::scene::{run_loaded, Scene};
use crate::sph::kernel::KernelKind;
use crate::sph::options::SolverOptions;
use crate::sph::solver::DensityMethod;
use std::path::Path;

/// Read a reference CSV (comment lines start with #, one header row): the first two columns.
pub fn read_reference(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    let t = Table::read_commented(path)?;
    if t.header.len() < 2 {
        return Err(format!("{}: two columns are needed", path.display()));
    }
    let (x, y) = (t.numbers(0, path)?, t.numbers(1, path)?);
    if let Some(n) = x.iter().zip(&y).position(|(a, b)| a.is_nan() || b.is_nan()) {
        return Err(format!(
            "{}: data row {} is not two numbers",
            path.display(),
            n + 1
        ));
    }
    Ok(x.into_iter().zip(y).collect())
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

/// Mean and max relative error of `sim` against reference points (x, y) with y > `min_y` and
/// x <= `max_x`.
pub fn rel_errors(
    sim: &[(f64, f64)],
    reference: &[(f64, f64)],
    min_y: f64,
    max_x: f64,
) -> (f64, f64) {
    let errs: Vec<f64> = reference
        .iter()
        .filter(|p| p.1 > min_y && p.0 <= max_x)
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

/// The first x at which a rising curve reaches y (linear interpolation); None if it never does.
pub fn first_reach(curve: &[(f64, f64)], y: f64) -> Option<f64> {
    let k = curve.windows(2).position(|w| w[0].1 < y && y <= w[1].1)?;
    let (a, b) = (curve[k], curve[k + 1]);
    Some(a.0 + (b.0 - a.0) * (y - a.1) / (b.1 - a.1))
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

/// A scene run for the validation: the scene as run, its summary, and probes.csv (the column
/// names and the rows; an empty cell reads as NaN).
pub struct ScenarioRun {
    /// the scene with the variant (and dx) applied
    pub scene: Scene,
    /// the run's summary
    pub summary: crate::scene::RunSummary,
    /// probes.csv column names (t first)
    pub header: Vec<String>,
    /// probes.csv rows
    pub rows: Vec<Vec<f64>>,
    scene_path: std::path::PathBuf,
}

impl ScenarioRun {
    /// Index of the probe column `name`.
    pub fn column(&self, name: &str) -> Result<usize, String> {
        self.header.iter().position(|h| h == name).ok_or_else(|| {
            format!(
                "{}: the scene has no probe named {name} (the validation needs it)",
                self.scene_path.display()
            )
        })
    }
}

/// Load a scene, change its solver options with `solver` (and dx when given) and run it
/// quietly into `work`: the scene as run and its summary.
pub fn run_scene_with(
    scene_path: &Path,
    dx: Option<f64>,
    work: &Path,
    solver: impl FnOnce(&mut SolverOptions),
) -> Result<(Scene, crate::scene::RunSummary), String> {
    let mut scene = Scene::from_file(scene_path).map_err(|e| e.to_string())?;
    solver(&mut scene.solver);
    if let Some(dx) = dx {
        scene.dx = dx;
    }
    let dir = scene_path.parent().unwrap_or(Path::new("."));
    let summary = run_loaded(
        &scene,
        &scene_path.display().to_string(),
        dir,
        work,
        crate::scene::SceneRun::quiet(),
    )
    .map_err(|e| e.to_string())?;
    Ok((scene, summary))
}

/// The lines of a report naming every run that stopped early and why.
pub fn stopped_lines<'a>(
    md: &mut String,
    runs: impl IntoIterator<Item = (&'a str, &'a Option<String>)>,
) {
    for (variant, failure) in runs {
        if let Some(f) = failure {
            md.push_str(&format!("\n`{variant}` stopped: {f}\n"));
        }
    }
}

/// Load a scene, set the density approach and kernel (and dx when given), run it into `work`
/// and read its probes.
pub fn run_scene_variant(
    scene_path: &Path,
    density: DensityMethod,
    kernel: KernelKind,
    dx: Option<f64>,
    work: &Path,
) -> Result<ScenarioRun, String> {
    let (scene, summary) = run_scene_with(scene_path, dx, work, |s| {
        s.density = density;
        s.kernel = kernel;
    })?;
    let p = work.join("probes.csv");
    let t = Table::read(&p)?;
    let cols: Vec<Vec<f64>> = (0..t.header.len())
        .map(|c| t.numbers(c, &p))
        .collect::<Result<_, _>>()?;
    let rows = (0..t.rows.len())
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect();
    let header = t.header;
    Ok(ScenarioRun {
        scene,
        summary,
        header,
        rows,
        scene_path: scene_path.to_path_buf(),
    })
}

/// Two named columns of a CSV with a header row (comment lines start with #).
pub fn read_columns(path: &Path, x: &str, y: &str) -> Result<Vec<(f64, f64)>, String> {
    let t = Table::read_commented(path)?;
    let (ix, iy) = (t.column(x, path)?, t.column(y, path)?);
    let (xs, ys) = (t.numbers(ix, path)?, t.numbers(iy, path)?);
    if let Some(n) = xs
        .iter()
        .zip(&ys)
        .position(|(a, b)| a.is_nan() || b.is_nan())
    {
        return Err(format!(
            "{}: data row {} is not numbers",
            path.display(),
            n + 1
        ));
    }
    Ok(xs.into_iter().zip(ys).collect())
}

/// Write `text` into `out/name` atomically; an error names the file.
pub fn write(out: &Path, name: &str, text: &str) -> Result<(), String> {
    crate::io::atomic::write_atomic(&out.join(name), text.as_bytes())
        .map_err(|e| format!("{}: {e}", out.join(name).display()))
}
