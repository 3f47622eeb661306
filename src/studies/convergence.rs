//! `sloshing-opt convergence`: error against run time on a ladder of resolutions, and whether
//! coarse resolutions rank a set of designs in the same order as fine ones.
//!
//! For each approach (density method x kernel) the design runs at every dx of the ladder; the
//! error of peak H/L and of the integrated sloshing is taken against the finest run of the same
//! approach (the tank under a step of lateral acceleration has no closed-form transient; the
//! steady tilt is checked by the physics tests). The ranking part runs every design of a set at
//! every dx of a second ladder and reports Spearman's rank correlation of each coarse ranking
//! with the finest one.

use crate::io::atomic::write_atomic;
use crate::io::csv::{exp, fixed};
use crate::io::input::DesignError;
use crate::io::plot::{self, Series};
use crate::sph::kernel::KernelKind;
use crate::sph::solver::DensityMethod;
use crate::tank::design::Design;
use crate::tank::eval::{run_design, EvalError, RunOptions};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The default ladders (m): a factor of about 1.4 between steps.
pub fn default_ladder(dim: usize) -> Vec<f64> {
    if dim == 2 {
        vec![0.006, 0.0042, 0.003, 0.0021, 0.0015]
    } else {
        vec![0.01, 0.007, 0.005, 0.0035]
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct ConvergenceOptions {
    /// the design file
    pub design: PathBuf,
    /// resolution ladder (m), any order
    pub dx: Vec<f64>,
    /// 2 or 3 (None: the design's)
    pub dim: Option<usize>,
    /// density approaches
    pub densities: Vec<DensityMethod>,
    /// kernels
    pub kernels: Vec<KernelKind>,
    /// relative error tolerance for the recommended resolution
    pub tol: f64,
    /// designs to rank (may be empty)
    pub rank: Vec<PathBuf>,
    /// ladder of the ranking (m)
    pub rank_dx: Vec<f64>,
    /// override of the simulated end time (s)
    pub end_time: Option<f64>,
    /// output folder
    pub out: PathBuf,
    /// reuse the rows of an earlier run in `out`
    pub resume: bool,
    /// progress bar
    pub progress: bool,
}

/// One run: a row of `convergence.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Row {
    /// "ladder" or "rank"
    pub part: String,
    /// design name
    pub design: String,
    /// density approach name
    pub density: String,
    /// kernel name
    pub kernel: String,
    /// 2 or 3
    pub dim: usize,
    /// particle spacing (m)
    #[serde(rename = "dx_m", serialize_with = "exp")]
    pub dx: f64,
    /// fluid particles
    #[serde(rename = "fluid_particles")]
    pub fluid: usize,
    /// boundary particles
    #[serde(rename = "boundary_particles")]
    pub boundary: usize,
    /// steps
    pub steps: u64,
    /// wall-clock seconds
    #[serde(rename = "wall_seconds", serialize_with = "fixed::<3, _>")]
    pub wall: f64,
    /// ok, unstable or refused
    pub status: String,
    /// peak H/L above rest
    #[serde(rename = "peak_h_over_l", serialize_with = "exp")]
    pub peak: f64,
    /// H/L at rest
    #[serde(rename = "rest_h_over_l", serialize_with = "exp")]
    pub rest: f64,
    /// integrated sloshing
    #[serde(rename = "integrated_sloshing", serialize_with = "exp")]
    pub sloshing: f64,
    /// largest |volume drift|
    #[serde(rename = "max_volume_drift", serialize_with = "exp")]
    pub drift: f64,
    /// diagnosis of an unstable or refused run
    pub note: String,
}

impl Row {
    fn key(&self) -> String {
        format!(
            "{}|{}|{}|{}|{}|{:e}",
            self.part, self.design, self.density, self.kernel, self.dim, self.dx
        )
    }

    /// peak H/L above the rest level (what a baffle reduces)
    fn rise(&self) -> f64 {
        self.peak - self.rest
    }
}

/// Errors of `convergence`.
#[derive(Debug, thiserror::Error)]
pub enum ConvergenceError {
    /// a design file or an option is wrong
    #[error("{0}")]
    Input(String),
    /// results could not be written
    #[error("writing {path}: {err}")]
    Io {
        /// the file
        path: String,
        /// the error
        err: String,
    },
}

fn load(path: &Path, dim: Option<usize>, end_time: Option<f64>) -> Result<Design, String> {
    let mut d = Design::from_file(path).map_err(|e| e.to_string())?;
    if let Some(dim) = dim {
        d.resolution.dim = dim;
    }
    if let Some(t) = end_time {
        d.excitation.end_time = t;
    }
    d.validate().map_err(|e| {
        e.in_file(&format!("{} (with command-line overrides)", path.display()))
            .to_string()
    })?;
    Ok(d)
}

pub use crate::io::stats::spearman;

/// Observed order of convergence from three values on a ladder of constant ratio r:
/// p = ln(|q1 - q2| / |q2 - q3|) / ln r.
pub fn observed_order(q: [f64; 3], r: f64) -> Option<f64> {
    let (d1, d2) = ((q[0] - q[1]).abs(), (q[1] - q[2]).abs());
    if d1 == 0.0 || d2 == 0.0 || r <= 1.0 {
        return None;
    }
    Some((d1 / d2).ln() / r.ln())
}

/// One planned run.
struct Plan {
    part: &'static str,
    path: PathBuf,
    design: Design,
    density: DensityMethod,
    kernel: KernelKind,
    dx: f64,
}

/// Refuse options that cannot make a study.
fn check_options(opts: &ConvergenceOptions) -> Result<(), ConvergenceError> {
    let input = ConvergenceError::Input;
    if opts.dx.len() < 2 || opts.dx.iter().any(|d| d.is_nan() || *d <= 0.0) {
        return Err(input(format!(
            "--dx: give at least two positive spacings (m), got {:?}",
            opts.dx
        )));
    }
    if !opts.rank.is_empty() && (opts.rank.len() < 3 || opts.rank_dx.len() < 2) {
        return Err(input(
            "--rank: give at least three designs and --rank-dx at least two spacings".into(),
        ));
    }
    if opts.tol.is_nan() || opts.tol <= 0.0 {
        return Err(input(format!(
            "--tol {}: give a positive fraction",
            opts.tol
        )));
    }
    Ok(())
}

/// The runs of the study: every density x kernel x dx of the ladder, then every ranking design
/// at every ranking dx.
fn plans(opts: &ConvergenceOptions, base: &Design) -> Result<Vec<Plan>, ConvergenceError> {
    let input = ConvergenceError::Input;
    let mut plans = Vec::new();
    for &density in &opts.densities {
        for &kernel in &opts.kernels {
            for &dx in &opts.dx {
                let mut d = base.clone();
                d.solver.density = density;
                d.solver.kernel = kernel;
                d.resolution.dx = dx;
                plans.push(Plan {
                    part: "ladder",
                    path: opts.design.clone(),
                    design: d,
                    density,
                    kernel,
                    dx,
                });
            }
        }
    }
    for path in &opts.rank {
        let d0 = load(path, Some(base.resolution.dim), opts.end_time).map_err(input)?;
        for &dx in &opts.rank_dx {
            let mut d = d0.clone();
            d.resolution.dx = dx;
            plans.push(Plan {
                part: "rank",
                path: path.clone(),
                density: d.solver.density,
                kernel: d.solver.kernel,
                design: d,
                dx,
            });
        }
    }
    Ok(plans)
}

/// The rows of an earlier run (with `--resume`), by key.
fn resumed(
    opts: &ConvergenceOptions,
    csv_path: &Path,
) -> Result<HashMap<String, Row>, ConvergenceError> {
    let mut done: HashMap<String, Row> = HashMap::new();
    if opts.resume && csv_path.exists() {
        let rows: Vec<Row> =
            crate::io::csv::read(csv_path).map_err(|err| ConvergenceError::Io {
                path: csv_path.display().to_string(),
                err,
            })?;
        for r in rows {
            done.insert(r.key(), r);
        }
    }
    Ok(done)
}

/// The row of a plan with its key and nothing measured yet.
fn key_row(plan: &Plan, dim: usize) -> Row {
    Row {
        part: plan.part.into(),
        design: plan.design.name.clone(),
        density: plan.density.name().into(),
        kernel: plan.kernel.name().into(),
        dim,
        dx: plan.dx,
        fluid: 0,
        boundary: 0,
        steps: 0,
        wall: 0.0,
        status: String::new(),
        peak: f64::NAN,
        rest: f64::NAN,
        sloshing: f64::NAN,
        drift: f64::NAN,
        note: String::new(),
    }
}

/// Run one plan (refusals and instabilities are rows too).
fn run_plan(plan: &Plan, key_row: Row) -> Result<Row, ConvergenceError> {
    let d = &plan.design;
    Ok(match run_design(d, &RunOptions::default()) {
        Ok(out) => {
            let m = out.metrics;
            Row {
                fluid: m.fluid_particles,
                boundary: m.boundary_particles,
                steps: m.steps,
                wall: m.wall_seconds,
                status: m.status.clone(),
                peak: m.peak_h_over_l,
                rest: m.rest_h_over_l,
                sloshing: m.integrated_sloshing,
                drift: m.max_volume_drift,
                note: m.failure.unwrap_or_default(),
                ..key_row
            }
        }
        Err(EvalError::Design(e)) => Row {
            status: "refused".into(),
            note: refusal(&e, &plan.path),
            ..key_row
        },
        Err(EvalError::Io(err) | EvalError::TimeLimit(err)) => {
            return Err(ConvergenceError::Io {
                path: d.name.clone(),
                err,
            })
        }
    })
}

/// Run (or resume) the study and write `convergence.csv` (ladder and ranking runs, column
/// `part`), `error_vs_time.svg` and `report.md`.
pub fn run(opts: &ConvergenceOptions) -> Result<Vec<Row>, ConvergenceError> {
    check_options(opts)?;
    let base = load(&opts.design, opts.dim, opts.end_time).map_err(ConvergenceError::Input)?;
    let plans = plans(opts, &base)?;
    std::fs::create_dir_all(&opts.out).map_err(|err| ConvergenceError::Io {
        path: opts.out.display().to_string(),
        err: err.to_string(),
    })?;
    let csv_path = opts.out.join("convergence.csv");
    let done = resumed(opts, &csv_path)?;
    // cost of a run ~ dx^-(D+1) (particles x steps): the progress bar's weights
    let dim = base.resolution.dim;
    let cost = |dx: f64| (opts.dx.iter().cloned().fold(0.0, f64::max) / dx).powi(dim as i32 + 1);
    let total: f64 = plans.iter().map(|p| cost(p.dx)).sum();
    let bar = if opts.progress {
        indicatif::ProgressBar::new((total * 100.0) as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:40} [{bar:30}] {percent:>3}% elapsed {elapsed_precise} eta {eta_precise}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows: Vec<Row> = Vec::new();
    for plan in &plans {
        bar.set_message(format!(
            "{} {} dx={} m",
            plan.design.name,
            plan.density.name(),
            plan.dx
        ));
        let key = key_row(plan, dim);
        let row = match done.get(&key.key()) {
            Some(r) => r.clone(),
            None => run_plan(plan, key)?,
        };
        rows.push(row);
        write_csv(&csv_path, &rows)?;
        bar.inc((cost(plan.dx) * 100.0) as u64);
    }
    bar.finish_and_clear();
    let report = report(opts, &base, &rows);
    let svg = error_plot(&rows);
    for (name, text) in [("report.md", report), ("error_vs_time.svg", svg)] {
        let p = opts.out.join(name);
        write_atomic(&p, text.as_bytes()).map_err(|err| ConvergenceError::Io {
            path: p.display().to_string(),
            err: err.to_string(),
        })?;
    }
    Ok(rows)
}

fn refusal(e: &DesignError, path: &Path) -> String {
    let e = if e.file == "<design>" {
        e.clone().in_file(&path.display().to_string())
    } else {
        e.clone()
    };
    e.to_string()
}

fn write_csv(path: &Path, rows: &[Row]) -> Result<(), ConvergenceError> {
    crate::io::csv::write(path, rows).map_err(|err| ConvergenceError::Io {
        path: path.display().to_string(),
        err: err.to_string(),
    })
}

/// The ladder rows of one approach, finest last, and the finest ok run's values.
fn approaches(rows: &[Row]) -> Vec<(String, Vec<&Row>)> {
    let mut out: Vec<(String, Vec<&Row>)> = Vec::new();
    for r in rows.iter().filter(|r| r.part == "ladder") {
        let name = format!("{} + {}", r.density, r.kernel);
        match out.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(r),
            None => out.push((name, vec![r])),
        }
    }
    for (_, v) in out.iter_mut() {
        v.sort_by(|a, b| b.dx.total_cmp(&a.dx));
    }
    out
}

fn finest_ok<'a>(v: &[&'a Row]) -> Option<&'a Row> {
    v.iter().rev().find(|r| r.status == "ok").copied()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-12)
}

fn error_plot(rows: &[Row]) -> String {
    let mut series = Vec::new();
    for (k, (name, v)) in approaches(rows).iter().enumerate() {
        let Some(f) = finest_ok(v) else { continue };
        let pick = |e: &dyn Fn(&Row) -> f64| -> Vec<(f64, f64)> {
            v.iter()
                .filter(|r| r.status == "ok" && r.dx > f.dx)
                .map(|r| (r.wall, e(r)))
                .collect()
        };
        series.push(Series {
            label: format!("{name}: peak H/L"),
            points: pick(&|r: &Row| rel(r.rise(), f.rise())),
            markers: false,
            colour: plot::colour(2 * k),
        });
        series.push(Series {
            label: format!("{name}: sloshing"),
            points: pick(&|r: &Row| rel(r.sloshing, f.sloshing)),
            markers: true,
            colour: plot::colour(2 * k + 1),
        });
    }
    plot::chart_loglog(
        "Error against the finest run vs wall time",
        "wall time (s)",
        "relative error (-)",
        &series,
    )
}

/// The ladder table of one approach.
fn ladder_table(s: &mut String, v: &[&Row], f: Option<&Row>) {
    let _ = writeln!(
        s,
        "| dx (mm) | particles | steps | wall time (s) | status | peak H/L - rest | error | integrated sloshing | error | volume drift |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in v {
        let (ep, es) = match (f, r.status.as_str()) {
            (Some(f), "ok") => (
                format!("{:.2} %", 100.0 * rel(r.rise(), f.rise())),
                format!("{:.2} %", 100.0 * rel(r.sloshing, f.sloshing)),
            ),
            _ => ("-".into(), "-".into()),
        };
        let status = if r.status == "ok" {
            "ok".to_string()
        } else {
            format!("{}: {}", r.status, r.note)
        };
        let _ = writeln!(
            s,
            "| {:.2} | {} | {} | {:.1} | {} | {:.4} | {} | {:.4} | {} | {:.1e} |",
            r.dx * 1e3,
            r.fluid + r.boundary,
            r.steps,
            r.wall,
            status,
            r.rise(),
            ep,
            r.sloshing,
            es,
            r.drift
        );
    }
}

/// Whether the peak converges monotonically, and the observed order of the three finest runs.
fn monotone_note(s: &mut String, base: &Design, ok: &[&Row], f: &Row) {
    // monotone convergence: the error against the finest run shrinks at every step and
    // the values approach it from one side
    let errs: Vec<f64> = ok.iter().map(|r| (r.rise() - f.rise()).abs()).collect();
    let shrinking = errs.windows(2).all(|w| w[1] <= w[0]);
    let side: Vec<bool> = ok[..ok.len() - 1]
        .iter()
        .map(|r| r.rise() < f.rise())
        .collect();
    let one_side = side.iter().all(|&b| b == side[0]);
    let seq = ok
        .iter()
        .map(|r| format!("{:.4}", r.rise()))
        .collect::<Vec<_>>()
        .join(" -> ");
    let _ = writeln!(
        s,
        "Peak H/L - rest as dx shrinks: {seq}. {}",
        if shrinking && one_side {
            format!(
                "It converges monotonically, from {} (the error against the finest run shrinks at every step).",
                if side[0] { "below" } else { "above" }
            )
        } else {
            "It does NOT converge monotonically: see the note below.".to_string()
        }
    );
    let noise = f.dx / 4.0 / base.tank.length;
    let n = ok.len();
    let r = ok[n - 3].dx / ok[n - 2].dx;
    let q = [ok[n - 3].rise(), ok[n - 2].rise(), ok[n - 1].rise()];
    match observed_order(q, r) {
        Some(p) if (q[1] - q[2]).abs() > noise => {
            let _ = writeln!(
                s,
                "Observed order from the three finest runs: p = {p:.2} (ratio {r:.2})."
            );
        }
        _ => {
            let _ = writeln!(
                s,
                "The two finest runs differ by {:.4}, below the gauge's resolution (dx/4 in height, {noise:.4} in H/L at the finest dx): no order of convergence can be read from them.",
                (q[1] - q[2]).abs()
            );
        }
    }
    if !(shrinking && one_side) {
        let _ = writeln!(
            s,
            "\nA non-monotone ladder here means the coarse runs sit on both sides of the \
             converged value, or the change per step is below the resolution of the \
             free-surface gauge (dx/4 in height, {noise:.4} in H/L at the finest dx): the \
             errors in the table are then bounded by that resolution."
        );
    }
}

/// The cheapest resolution within the tolerance of the finest run on both measures.
fn cheapest_note(s: &mut String, opts: &ConvergenceOptions, v: &[&Row], f: &Row) {
    let pick = v.iter().find(|r| {
        r.status == "ok"
            && r.dx > f.dx
            && rel(r.rise(), f.rise()) <= opts.tol
            && rel(r.sloshing, f.sloshing) <= opts.tol
    });
    let _ = match pick {
        Some(r) => writeln!(
            s,
            "\n**Cheapest resolution within {:.0} % of the finest run on both measures: dx = {} mm** ({:.1} s against {:.1} s for dx = {} mm).\n",
            100.0 * opts.tol,
            r.dx * 1e3,
            r.wall,
            f.wall,
            f.dx * 1e3
        ),
        None => writeln!(
            s,
            "\nNo resolution coarser than the finest ({} mm) is within {:.0} % on both measures.\n",
            f.dx * 1e3,
            100.0 * opts.tol
        ),
    };
}

fn report(opts: &ConvergenceOptions, base: &Design, rows: &[Row]) -> String {
    let mut s = String::new();
    let cmd = command_line(opts);
    let _ = writeln!(s, "# Convergence: {}\n", base.name);
    let _ = writeln!(
        s,
        "Reproduce with `{cmd}` (machine: {} threads; wall times are of this machine). Made with \
         measurement {} (results/README.md lists the versions; rows resumed from an earlier \
         convergence.csv keep the version of the binary that ran them).\n",
        rayon::current_num_threads(),
        crate::tank::gauge::MEASUREMENT
    );
    let _ = writeln!(
        s,
        "Errors are relative to the finest successful run of the same approach: peak H/L is taken \
         above the rest level (the part a baffle reduces), integrated sloshing is the integral of \
         |H/L - rest| over tau. The transient under a step of lateral acceleration has no \
         closed-form reference; the steady tilt is checked by the physics tests \
         (`cargo test --release --test physics`).\n"
    );
    let _ = writeln!(s, "![error against wall time](error_vs_time.svg)\n");
    for (name, v) in approaches(rows) {
        let _ = writeln!(s, "## {name}\n");
        let f = finest_ok(&v);
        ladder_table(&mut s, &v, f);
        let ok: Vec<&Row> = v.iter().copied().filter(|r| r.status == "ok").collect();
        let _ = writeln!(s);
        if let (Some(f), true) = (f, ok.len() >= 3) {
            monotone_note(&mut s, base, &ok, f);
        }
        if let Some(f) = f {
            cheapest_note(&mut s, opts, &v, f);
        }
    }
    ranking_section(&mut s, opts, rows);
    s
}

fn ranking_section(s: &mut String, opts: &ConvergenceOptions, rows: &[Row]) {
    let rank: Vec<&Row> = rows.iter().filter(|r| r.part == "rank").collect();
    if rank.is_empty() {
        return;
    }
    let mut designs: Vec<String> = Vec::new();
    for r in &rank {
        if !designs.contains(&r.design) {
            designs.push(r.design.clone());
        }
    }
    let mut dxs = opts.rank_dx.clone();
    dxs.sort_by(|a, b| b.total_cmp(a));
    let get = |d: &str, dx: f64| rank.iter().find(|r| r.design == d && r.dx == dx).copied();
    let _ = writeln!(
        s,
        "## Ranking of {} designs across resolutions\n",
        designs.len()
    );
    let _ = writeln!(
        s,
        "J = (peak H/L - rest) / that of the baffle-less tank + integrated sloshing / that of the baffle-less tank \
         at the same dx (the search's objective without its baffle-volume term, which is geometry). \
         Spearman's rank correlation of each ranking with the one at the finest dx.\n"
    );
    let _ = write!(s, "| design |");
    for dx in &dxs {
        let _ = write!(s, " J at {} mm |", dx * 1e3);
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|{}", "---|".repeat(dxs.len()));
    // reference: the design without baffles, if in the set
    let reference = |dx: f64| {
        rank.iter()
            .find(|r| r.dx == dx && r.status == "ok" && r.design.contains("no-baffle"))
            .map(|r| (r.rise(), r.sloshing))
    };
    let j = |r: &Row| -> Option<f64> {
        if r.status != "ok" {
            return None;
        }
        let (p0, s0) = reference(r.dx).unwrap_or((1.0, 1.0));
        Some(r.rise() / p0 + r.sloshing / s0)
    };
    for d in &designs {
        let _ = write!(s, "| {d} |");
        for &dx in &dxs {
            let cell = match get(d, dx) {
                Some(r) if r.status == "ok" => format!("{:.3}", j(r).unwrap_or(f64::NAN)),
                Some(r) => r.status.clone(),
                None => "-".into(),
            };
            let _ = write!(s, " {cell} |");
        }
        let _ = writeln!(s);
    }
    let finest = *dxs.last().unwrap_or(&0.0);
    let _ = writeln!(
        s,
        "\n| dx (mm) | designs resolved | rho (J) | rho (peak H/L) | rho (integrated sloshing) | wall time of the set (s) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    let mut stable: Option<f64> = None;
    for &dx in &dxs {
        let both: Vec<(&Row, &Row)> = designs
            .iter()
            .filter_map(|d| match (get(d, dx), get(d, finest)) {
                (Some(a), Some(b)) if a.status == "ok" && b.status == "ok" => Some((a, b)),
                _ => None,
            })
            .collect();
        let corr = |f: &dyn Fn(&Row) -> f64| {
            let a: Vec<f64> = both.iter().map(|(a, _)| f(a)).collect();
            let b: Vec<f64> = both.iter().map(|(_, b)| f(b)).collect();
            spearman(&a, &b)
        };
        let rj = corr(&|r: &Row| j(r).unwrap_or(f64::NAN));
        let rp = corr(&|r: &Row| r.rise());
        let rs = corr(&|r: &Row| r.sloshing);
        let wall: f64 = rank.iter().filter(|r| r.dx == dx).map(|r| r.wall).sum();
        let f = |x: Option<f64>| x.map(|v| format!("{v:.3}")).unwrap_or("-".into());
        let _ = writeln!(
            s,
            "| {} | {} of {} | {} | {} | {} | {:.0} |",
            dx * 1e3,
            both.len(),
            designs.len(),
            f(rj),
            f(rp),
            f(rs),
            wall
        );
        if stable.is_none()
            && dx > finest
            && both.len() == designs.len()
            && rj.unwrap_or(0.0) >= 0.8
        {
            stable = Some(dx);
        }
    }
    let _ = match stable {
        Some(dx) => writeln!(
            s,
            "\n**Coarsest dx at which every design is resolved and the ranking by J keeps rho >= 0.8 against dx = {} mm: {} mm.**",
            finest * 1e3,
            dx * 1e3
        ),
        None => writeln!(
            s,
            "\nNo dx coarser than {} mm resolves every design with rho >= 0.8.",
            finest * 1e3
        ),
    };
}

fn command_line(opts: &ConvergenceOptions) -> String {
    let list = |v: &[f64]| {
        v.iter()
            .map(|d| format!("{d}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut c = format!(
        "sloshing-opt convergence {} --dx {} --density {} --kernel {} --tol {}",
        opts.design.display(),
        list(&opts.dx),
        opts.densities
            .iter()
            .map(|d| d.name())
            .collect::<Vec<_>>()
            .join(","),
        opts.kernels
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(","),
        opts.tol
    );
    if let Some(d) = opts.dim {
        let _ = write!(c, " --dim {d}");
    }
    if let Some(t) = opts.end_time {
        let _ = write!(c, " --end-time {t}");
    }
    if !opts.rank.is_empty() {
        let _ = write!(
            c,
            " --rank {} --rank-dx {}",
            opts.rank
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(","),
            list(&opts.rank_dx)
        );
    }
    let _ = write!(c, " --out {}", opts.out.display());
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_of_orders() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!((spearman(&a, &[10.0, 20.0, 30.0, 40.0, 50.0]).unwrap() - 1.0).abs() < 1e-12);
        assert!((spearman(&a, &[5.0, 4.0, 3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        // one swap of neighbours in 5: 1 - 6*2/(5*24) = 0.9
        assert!((spearman(&a, &[1.0, 3.0, 2.0, 4.0, 5.0]).unwrap() - 0.9).abs() < 1e-12);
        assert_eq!(spearman(&a[..2], &a[..2]), None);
        assert_eq!(spearman(&a, &[1.0; 5]), None);
    }

    #[test]
    fn observed_order_of_a_second_order_sequence() {
        // q(dx) = 1 + dx^2 at dx = 4, 2, 1
        let p = observed_order([17.0, 5.0, 2.0], 2.0).unwrap();
        assert!((p - 2.0).abs() < 1e-12);
    }

    #[test]
    fn csv_rows_round_trip() {
        let r = Row {
            part: "ladder".into(),
            design: "d".into(),
            density: "rate".into(),
            kernel: "cubic-spline".into(),
            dim: 2,
            dx: 0.0042,
            fluid: 10,
            boundary: 20,
            steps: 30,
            wall: 1.5,
            status: "unstable".into(),
            peak: 0.25,
            rest: 0.1,
            sloshing: 0.05,
            drift: 1e-4,
            note: "unstable at t=0.1, density \"x\"".into(),
        };
        let text = crate::io::csv::to_bytes(std::slice::from_ref(&r)).unwrap();
        let text = String::from_utf8(text).unwrap();
        assert!(
            text.starts_with("part,design,density,kernel,dim,dx_m,"),
            "{text}"
        );
        let back: Vec<Row> = crate::io::csv::read_str(&text, "convergence.csv").unwrap();
        assert_eq!(back[0].key(), r.key());
        assert_eq!(back[0].note, r.note);
        assert_eq!(back[0].peak, r.peak);
    }
}
