//! `eval`, `search` and `export`: the tank commands.

use super::*;

pub(super) fn eval_cmd(args: &EvalArgs) -> i32 {
    let design = match load_design(&args.design, args.dx, args.dim, args.end_time) {
        Ok(mut d) => {
            if let Some(p) = args.precision {
                d.solver.precision = Some(p);
            }
            d
        }
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let out_dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("results/runs").join(format!("{}-{}d", design.name, design.resolution.dim))
    });
    let max_steps = match max_steps(args.max_steps) {
        Ok(n) => n,
        Err(code) => return code,
    };
    if args.vtk_every == Some(0) {
        eprintln!("error: --vtk-every 0 is not allowed: give N >= 1 (a frame every N output intervals), or leave it out for no frames");
        return EXIT_INPUT;
    }
    // a folder that cannot be written is found before the run, not after it
    if let Err(e) = crate::io::atomic::check_writable_dir(&out_dir) {
        eprintln!(
            "error: --out {}: cannot write there: {e}",
            out_dir.display()
        );
        return EXIT_IO;
    }
    let opts = RunOptions {
        max_steps,
        vtk_every: args.vtk_every,
        frames_dir: None,
        capture_peak: false,
        gauge_lines: args.gauge_lines,
        progress: if args.quiet {
            Progress::Quiet
        } else {
            Progress::Auto
        },
        time_limit: None,
    };
    match eval::evaluate(&design, &out_dir, &opts) {
        Ok(out) => {
            let m = &out.metrics;
            if args.json {
                println!("{}", serde_json::to_string_pretty(m).unwrap_or_default());
            } else if !args.quiet {
                println!(
                    "{}: {}D dx={} m, {} fluid + {} boundary particles, {} steps in {:.1} s ({:.0} particle-steps/s)",
                    m.design, m.dim, m.dx, m.fluid_particles, m.boundary_particles, m.steps, m.wall_seconds, m.particle_steps_per_second
                );
                println!(
                    "peak H/L = {:.4} at tau = {:.3} (rest {:.4}), integrated sloshing = {:.4}, baffle volume = {:.3e} m^3, max volume drift = {:.2e}",
                    m.peak_h_over_l, m.peak_tau, m.rest_h_over_l, m.integrated_sloshing, m.baffle_volume_m3, m.max_volume_drift
                );
                println!("results in {}", out_dir.display());
            }
            if let Some(f) = &m.failure {
                eprintln!("error: {f}");
                EXIT_UNSTABLE
            } else {
                EXIT_OK
            }
        }
        Err(e) => eval_error(e, &args.design),
    }
}

/// `search`: in a feature build under `mpirun` with more than one rank, rank 0 runs the
/// search and the other ranks run its simulations (`search::farm`); otherwise this process
/// runs everything.
pub(super) fn search_cmd(args: &SearchArgs) -> i32 {
    #[cfg(feature = "mpi")]
    {
        use mpi::topology::Communicator;
        let Some((universe, _)) = mpi::initialize_with_threading(mpi::Threading::Funneled) else {
            eprintln!("error: MPI could not be initialised");
            return EXIT_IO;
        };
        let world = universe.world();
        if world.size() > 1 {
            if world.rank() != 0 {
                crate::search::farm::worker(&world);
                return EXIT_OK;
            }
            let farm = crate::search::farm::Farm::new(&world);
            let code = search_with(args, Some(Box::new(farm)));
            if code == EXIT_IO {
                // workers may be in the middle of a run: end the whole job
                mpi::topology::Communicator::abort(&world, code);
            }
            crate::search::farm::stop_workers(&world);
            return code;
        }
        search_with(args, None)
    }
    #[cfg(not(feature = "mpi"))]
    search_with(args, None)
}

fn search_with(
    args: &SearchArgs,
    runner: Option<Box<dyn crate::search::runner::Runner + '_>>,
) -> i32 {
    use crate::search::{run_search_with, SearchError, SearchOptions};
    // loaded once here for the default folder's name and the base design's warnings (every
    // candidate inherits its solver options)
    let (search, base) = match crate::search::SearchFile::load(&args.file) {
        Ok((s, base, _)) => (s, base),
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    for w in base.solver.warnings() {
        eprintln!("warning: {}: the base design's {w}", args.file.display());
    }
    let out_dir = match &args.out {
        Some(o) => o.clone(),
        None => PathBuf::from("results").join(format!("search-{}", search.name)),
    };
    let opts = SearchOptions {
        out_dir: out_dir.clone(),
        resume: args.resume,
        quiet: args.quiet,
    };
    match run_search_with(&args.file, &opts, runner) {
        Ok(r) => {
            if !args.quiet {
                match r.best {
                    Some(b) => {
                        // the figures of the most faithful stage that ran the best design
                        let (row, stage) = match r.best_verified {
                            Some(v) => (&r.rows[v], "verified"),
                            None => (&r.rows[b], "screening, not verified"),
                        };
                        let v = &r.rows[b].vars;
                        println!(
                            "best: {} (count {}, height {:.3} H, {:?}, holes {}), {stage} at dx = {} m, {}D: objective {:.4}, peak H/L {:.4}, integrated sloshing {:.4}, baffle volume {:.3e} m^3",
                            r.rows[b].design, v.count, v.height, v.mount, v.holes, row.dx, row.dim, row.objective, row.peak_h_over_l, row.integrated_sloshing, row.baffle_volume_m3
                        );
                    }
                    None => println!("no candidate ran successfully"),
                }
                println!(
                    "simulations run: {} (and {} finished runs of an interrupted session taken from pending/)",
                    r.runs, r.from_pending
                );
                println!("report: {}", out_dir.join("report.md").display());
            }
            EXIT_OK
        }
        Err(SearchError::Input(e)) => {
            eprintln!("error: {e}");
            EXIT_INPUT
        }
        Err(SearchError::Io(e)) => {
            eprintln!("error: {e}");
            EXIT_IO
        }
    }
}

pub(super) fn export_cmd(args: &ExportArgs) -> i32 {
    let design = match load_design(&args.design, args.dx, args.dim, None) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let max_steps = match max_steps(args.max_steps) {
        Ok(n) => n,
        Err(code) => return code,
    };
    use crate::io::atomic::{check_writable_file, Unwritable};
    match check_writable_file(&args.out) {
        Ok(()) => {}
        Err(Unwritable::IsDir) => {
            eprintln!(
                "error: --out {} is a folder: give the .vtk file to write",
                args.out.display()
            );
            return EXIT_INPUT;
        }
        Err(Unwritable::Io(e)) => {
            eprintln!(
                "error: --out {}: cannot write there: {e}",
                args.out.display()
            );
            return EXIT_IO;
        }
    }
    let opts = RunOptions {
        capture_peak: true,
        max_steps,
        ..RunOptions::default()
    };
    match eval::run_design(&design, &opts) {
        Ok(out) => {
            let Some(vtk) = out.peak_snapshot else {
                eprintln!(
                    "error: the run stopped before its first sample: {}",
                    out.metrics.failure.unwrap_or_default()
                );
                return EXIT_UNSTABLE;
            };
            if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
                if let Err(e) = std::fs::create_dir_all(dir) {
                    eprintln!("error: {}: {e}", dir.display());
                    return EXIT_IO;
                }
            }
            if let Err(e) = crate::io::vtk::write_legacy(vtk, &args.out, args.ascii) {
                eprintln!("error: {}: {e}", args.out.display());
                return EXIT_IO;
            }
            println!(
                "{}: particles at peak H/L = {:.4} (tau = {:.3}) written to {}",
                design.name,
                out.metrics.peak_h_over_l,
                out.metrics.peak_tau,
                args.out.display()
            );
            if let Some(f) = out.metrics.failure {
                eprintln!("error: {f}");
                return EXIT_UNSTABLE;
            }
            EXIT_OK
        }
        Err(e) => eval_error(e, &args.design),
    }
}
