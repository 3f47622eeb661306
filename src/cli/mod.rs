//! The command line. `main.rs` only calls [`main`], so every command is testable as a library.
//!
//! Exit codes: 0 success; 1 the simulation went unstable (results with `status: unstable` are
//! still written); 2 bad input (design file, options); 3 writing results failed.

use crate::sph::run::Progress;
use crate::tank::design::Design;
use crate::tank::eval::{self, EvalError, RunOptions};
use clap::{Parser, Subcommand};

mod scene;
mod studies;
mod tank;

use scene::{kfile_cmd, run_cmd};
use std::path::{Path, PathBuf};
use studies::{bench_cmd, convergence_cmd, stability_cmd, validate_cmd};
use tank::{eval_cmd, export_cmd, search_cmd};

/// Exit code: success.
pub const EXIT_OK: i32 = 0;
/// Exit code: the simulation went unstable.
pub const EXIT_UNSTABLE: i32 = 1;
/// Exit code: bad input.
pub const EXIT_INPUT: i32 = 2;
/// Exit code: results could not be written.
pub const EXIT_IO: i32 = 3;

/// Baffle design for partly filled tanks with a weakly-compressible SPH solver.
#[derive(Parser, Debug)]
#[command(
    name = "sloshing-opt",
    version,
    about,
    long_about = None,
    after_help = "Exit codes: 0 success; 1 a simulation went unstable (results with status unstable are still written); 2 bad input (the message names the file, the key and what is allowed); 3 results could not be written.\nFile formats: docs/design-format.md, docs/search-format.md, docs/scene-format.md."
)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Commands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one tank-and-baffle design under its lateral acceleration and measure peak H/L,
    /// integrated sloshing and baffle volume.
    Eval(EvalArgs),
    /// Search baffle designs (argmin Nelder-Mead or particle swarm) over the space of a search
    /// file; writes evaluations.csv, pareto.csv, best.toml, best.vtk and report.md.
    Search(SearchArgs),
    /// Run one design and export all particles at the instant of peak H/L as a legacy .vtk file
    /// for ParaView (walls and baffles with an `id` field, the liquid with velocity and pressure).
    Export(ExportArgs),
    /// Print what an LS-DYNA keyword file holds: particles per part, total mass, bounding box,
    /// smoothing-length settings, symmetry planes, initial velocities, warnings.
    Kfile(KfileArgs),
    /// Run a general scene: particles from LS-DYNA keyword files and/or boxes, walls, symmetry
    /// planes, gravity and tank acceleration, probes (probes.csv) and VTK frames.
    Run(RunArgs),
    /// Benchmark the solver on fixed cases: particles, neighbours, particle-steps and
    /// interactions per second, time per step by phase, memory per particle.
    Bench(BenchArgs),
    /// Error against run time: run a design on a ladder of resolutions (and density methods,
    /// kernels), and check whether coarse resolutions rank a set of designs like fine ones;
    /// writes convergence.csv, error_vs_time.svg and report.md.
    Convergence(ConvergenceArgs),
    /// Stability matrix: stiff and extreme cases (2 g, 5 % and 90 % fill, stiff and soft
    /// equations of state, thin and perforated baffles, 20 s, no dissipation, the seed's unstable
    /// kernels, CFL 0.4), each run to its end or to a diagnosed failure; writes report.md,
    /// stability.csv and stability.json.
    Stability(StabilityArgs),
    /// Validate against experiments and exact solutions (the dam break of Martin & Moyce 1952 in
    /// 2D and 3D; the Rajagounder sloshing tank against its steady tilt, linear theory and the
    /// seed's numbers; the dam break over a ramp; a droplet into a pool, 2D and 3D) for the
    /// density/kernel pairs the seed compared, and the wall pressure of a dam break against
    /// Buchner's measurement for three density diffusion terms and none, accuracy and wall
    /// time side by side.
    Validate(ValidateArgs),
}

/// Arguments of `validate`.
#[derive(clap::Args, Debug)]
pub struct ValidateArgs {
    /// Cases: dambreak-2d, dambreak-3d, sloshing, ramp, droplet-2d, droplet-3d, pressure-2d,
    /// pressure-3d [default: all; with --quick dambreak-3d, droplet-3d and pressure-3d only when
    /// named].
    pub cases: Vec<String>,
    /// Coarse versions (dam break at a/20, sloshing at dx = 4 mm, ramp at L/50, droplet in 2D at
    /// dx = 1 mm, pressure at H/40) in a few minutes: what CI runs.
    #[arg(long)]
    pub quick: bool,
    /// The dam-break scene [default: designs/validation/dambreak-2d.toml, with --quick
    /// designs/validation/dambreak-2d-coarse.toml].
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Folder of the reference CSVs.
    #[arg(long, default_value = "designs/validation/data")]
    pub data: PathBuf,
    /// Output folder, one subfolder per case [default: results/validation, with --quick
    /// results/validation/quick].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `convergence`.
#[derive(clap::Args, Debug)]
pub struct ConvergenceArgs {
    /// The design file (TOML).
    pub design: PathBuf,
    /// Resolution ladder, comma-separated (m) [default 2D: 0.006,0.0042,0.003,0.0021,0.0015;
    /// 3D: 0.01,0.007,0.005,0.0035].
    #[arg(long, value_delimiter = ',')]
    pub dx: Option<Vec<f64>>,
    /// Override the dimension resolution.dim (2 or 3).
    #[arg(long)]
    pub dim: Option<usize>,
    /// Density approaches, comma-separated: rate, summation [default: the design's].
    #[arg(long, value_delimiter = ',')]
    pub density: Option<Vec<String>>,
    /// Kernels, comma-separated: cubic-spline, wendland-c2, poly6, spiky, lucy, gaussian
    /// [default: the design's].
    #[arg(long, value_delimiter = ',')]
    pub kernel: Option<Vec<String>>,
    /// Relative error tolerance that picks the recommended (cheapest) resolution.
    #[arg(long, default_value_t = 0.05)]
    pub tol: f64,
    /// Designs to rank across resolutions, comma-separated (at least three).
    #[arg(long, value_delimiter = ',')]
    pub rank: Vec<PathBuf>,
    /// Resolution ladder of the ranking, comma-separated (m) [default: the --dx ladder without
    /// its finest step].
    #[arg(long, value_delimiter = ',')]
    pub rank_dx: Option<Vec<f64>>,
    /// Override the simulated end time excitation.end_time (s).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Output folder [default: results/convergence/<design name>-<dim>d].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Reuse the runs already in the output folder's convergence.csv.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `stability`.
#[derive(clap::Args, Debug)]
pub struct StabilityArgs {
    /// Cases to run [default: all, or the quick subset with --quick].
    pub cases: Vec<String>,
    /// The quick subset at dx = 6 mm (what CI runs) instead of the full matrix at dx = 3 mm.
    #[arg(long)]
    pub quick: bool,
    /// Output folder [default: results/stability, with --quick results/stability/quick].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Walls and baffles of every case: fixed-particles, mdbc, repulsive or reflective
    /// [default: the designs' default, `[solver] boundary`].
    #[arg(long, value_parser = parse_boundary)]
    pub boundary: Option<crate::sph::options::BoundaryMethod>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_boundary(s: &str) -> Result<crate::sph::options::BoundaryMethod, String> {
    parse_names(
        "--boundary",
        &[s.to_string()],
        "fixed-particles, mdbc, repulsive or reflective",
    )
    .map(|mut v| v.remove(0))
}

/// Arguments of `bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Case: tank-3d, tank-3d-2x, tank-3d-4x, tank-2d, dambreak-3d-dsph [default: these five];
    /// for the scaling ends also tank-3d-10k and tank-3d-1m.
    pub case: Option<String>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Timed steps per case (after 5 warm-up steps).
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    /// The force loop's float type: f64 or mixed [default: the solver's default,
    /// `[solver] precision`].
    #[arg(long, value_parser = parse_precision)]
    pub precision: Option<crate::sph::solver::Precision>,
    /// Print a JSON array instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn parse_precision(s: &str) -> Result<crate::sph::solver::Precision, String> {
    match s {
        "f64" => Ok(crate::sph::solver::Precision::F64),
        "mixed" => Ok(crate::sph::solver::Precision::Mixed),
        _ => Err(format!("unknown precision {s:?}: use f64 or mixed")),
    }
}

/// Arguments of `run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The scene file (TOML).
    pub scene: PathBuf,
    /// Output folder [default: results/runs/<scene name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Refuse runs estimated to need more time steps than this [default: 1e7].
    #[arg(long)]
    pub max_steps: Option<f64>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `kfile`.
#[derive(clap::Args, Debug)]
pub struct KfileArgs {
    /// The keyword file (.k).
    pub file: PathBuf,
    /// Unit system of the file: m-kg-s, mm-ms-kg or mm-s-tonne.
    #[arg(long, default_value = "m-kg-s")]
    pub units: String,
    /// Extra directories to search for *INCLUDE files (repeatable).
    #[arg(long = "include-path")]
    pub include_path: Vec<PathBuf>,
}

/// Arguments of `search`.
#[derive(clap::Args, Debug)]
pub struct SearchArgs {
    /// The search file (TOML), e.g. designs/designs.toml.
    pub file: PathBuf,
    /// Output folder [default: results/search-<name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue an interrupted search from its evaluations.csv (no finished candidate is run again).
    #[arg(long)]
    pub resume: bool,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The design file (TOML).
    pub design: PathBuf,
    /// The .vtk file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Override resolution.dx (m).
    #[arg(long)]
    pub dx: Option<f64>,
    /// Override resolution.dim (2 or 3).
    #[arg(long)]
    pub dim: Option<usize>,
    /// Write ASCII instead of binary legacy VTK.
    #[arg(long)]
    pub ascii: bool,
    /// Refuse runs estimated to need more time steps than this [default: 1e7].
    #[arg(long)]
    pub max_steps: Option<f64>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Arguments of `eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// The design file (TOML).
    pub design: PathBuf,
    /// Output folder [default: results/runs/<design name>-<dim>d].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the particle spacing resolution.dx (m).
    #[arg(long)]
    pub dx: Option<f64>,
    /// Override the dimension resolution.dim (2 or 3).
    #[arg(long)]
    pub dim: Option<usize>,
    /// Override the simulated end time excitation.end_time (s).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Override the force loop's float type solver.precision: f64 or mixed.
    #[arg(long, value_parser = parse_precision)]
    pub precision: Option<crate::sph::solver::Precision>,
    /// Write a VTK frame (.vtp, with a .pvd series) every N output intervals.
    #[arg(long)]
    pub vtk_every: Option<usize>,
    /// Also write gauges.csv: every face's near and far gauge line and the height extrapolated from them to the face, at every output interval.
    #[arg(long)]
    pub gauge_lines: bool,
    /// Refuse runs estimated to need more time steps than this [default: 1e7].
    #[arg(long)]
    pub max_steps: Option<f64>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Print metrics.json to stdout.
    #[arg(long)]
    pub json: bool,
}

/// Parse the command line and run; returns the exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_INPUT } else { EXIT_OK };
            let _ = e.print();
            return code;
        }
    };
    run(cli)
}

/// Run a parsed command line; returns the exit code.
pub fn run(cli: Cli) -> i32 {
    match cli.command {
        Command::Eval(args) => with_threads(args.threads, || eval_cmd(&args)),
        Command::Search(args) => with_threads(args.threads, || search_cmd(&args)),
        Command::Export(args) => with_threads(args.threads, || export_cmd(&args)),
        Command::Kfile(args) => kfile_cmd(&args),
        Command::Run(args) => with_threads(args.threads, || run_cmd(&args)),
        Command::Bench(args) => with_threads(args.threads, || bench_cmd(&args)),
        Command::Validate(args) => with_threads(args.threads, || validate_cmd(&args)),
        Command::Convergence(args) => with_threads(args.threads, || convergence_cmd(&args)),
        Command::Stability(args) => with_threads(args.threads, || stability_cmd(&args)),
    }
}

fn parse_names<T: serde::de::DeserializeOwned>(
    option: &str,
    names: &[String],
    allowed: &str,
) -> Result<Vec<T>, String> {
    names
        .iter()
        .map(|n| {
            serde_json::from_value(serde_json::Value::String(n.trim().to_string()))
                .map_err(|_| format!("{option}: unknown value {n:?}: use {allowed}"))
        })
        .collect()
}

/// Run `f` in a pool of `threads` workers: 0 is refused, more than the machine's cores are
/// capped at that number with a warning (oversubscribed workers only contend for the cores).
fn with_threads(threads: Option<usize>, f: impl FnOnce() -> i32 + Send) -> i32 {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match threads {
        None => f(),
        Some(0) => {
            eprintln!(
                "error: --threads 0 is not allowed: give at least 1 (default: all {cores} cores)"
            );
            EXIT_INPUT
        }
        Some(n) => {
            let n = if n > cores {
                eprintln!("warning: --threads {n} is more than the {cores} cores of this machine: using {cores}");
                cores
            } else {
                n
            };
            match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
                Ok(pool) => pool.install(f),
                Err(e) => {
                    eprintln!("error: --threads {n}: cannot start the thread pool: {e}");
                    EXIT_INPUT
                }
            }
        }
    }
}

/// The ceiling of estimated time steps from `--max-steps` (positive), or the default.
fn max_steps(flag: Option<f64>) -> Result<f64, i32> {
    match flag {
        None => Ok(crate::sph::limits::DEFAULT_MAX_STEPS),
        Some(n) if n > 0.0 => Ok(n),
        Some(n) => {
            eprintln!("error: --max-steps {n} is not allowed: give a positive number of steps");
            Err(EXIT_INPUT)
        }
    }
}

/// Load a design and apply the command-line overrides (validated again).
pub fn load_design(
    path: &Path,
    dx: Option<f64>,
    dim: Option<usize>,
    end_time: Option<f64>,
) -> Result<Design, crate::io::input::DesignError> {
    let mut d = Design::from_file(path)?;
    if let Some(dx) = dx {
        d.resolution.dx = dx;
    }
    if let Some(dim) = dim {
        d.resolution.dim = dim;
    }
    if let Some(t) = end_time {
        d.excitation.end_time = t;
    }
    d.validate()
        .map_err(|e| e.in_file(&format!("{} (with command-line overrides)", path.display())))?;
    for w in d.solver.warnings() {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(d)
}

/// Parse a unit-system name.
pub fn parse_units(s: &str) -> Result<crate::scene::kfile::Units, String> {
    use crate::scene::kfile::Units;
    match s {
        "m-kg-s" => Ok(Units::MKgS),
        "mm-ms-kg" => Ok(Units::MmMsKg),
        "mm-s-tonne" => Ok(Units::MmSTonne),
        _ => Err(format!("--units {s}: use m-kg-s, mm-ms-kg or mm-s-tonne")),
    }
}

/// Print an evaluation error (naming the design file where the error does not) and return its
/// exit code.
fn eval_error(e: EvalError, design: &Path) -> i32 {
    match e {
        EvalError::Design(e) => {
            let e = if e.file == "<design>" {
                e.in_file(&design.display().to_string())
            } else {
                e
            };
            eprintln!("error: {e}");
            EXIT_INPUT
        }
        EvalError::Io(e) => {
            eprintln!("error: writing results: {e}");
            EXIT_IO
        }
        EvalError::TimeLimit(e) => {
            eprintln!("error: {e}");
            EXIT_UNSTABLE
        }
    }
}
