//! `kfile` and `run`: keyword files and general scenes.

use super::*;

pub(super) fn kfile_cmd(args: &KfileArgs) -> i32 {
    let units = match parse_units(&args.units) {
        Ok(u) => u,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    match crate::scene::kfile::read(&args.file, units, &args.include_path) {
        Ok(k) => {
            print!("{}", k.summary());
            EXIT_OK
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_INPUT
        }
    }
}

pub(super) fn run_cmd(args: &RunArgs) -> i32 {
    // parse first so a bad scene writes nothing and exits 2
    let scene = match crate::scene::Scene::from_file(&args.scene) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results/runs").join(&scene.name));
    let max_steps = match max_steps(args.max_steps) {
        Ok(n) => n,
        Err(code) => return code,
    };
    // a folder that cannot be written is found before the run, not after it
    if let Err(e) = crate::io::atomic::check_writable_dir(&out) {
        eprintln!("error: --out {}: cannot write there: {e}", out.display());
        return EXIT_IO;
    }
    let how = crate::scene::SceneRun {
        quiet: args.quiet,
        max_steps,
    };
    match crate::scene::run_scene(&args.scene, &out, how) {
        Ok(s) => {
            if !args.quiet {
                println!(
                    "{}: {}D, {} fluid + {} other particles, {} steps to t = {:.4} s in {:.1} s, max volume drift {:.2e}; results in {}",
                    s.scene, s.dim, s.fluid_particles, s.boundary_particles, s.steps, s.end_time, s.wall_seconds, s.max_volume_drift, out.display()
                );
            }
            match s.failure {
                Some(f) => {
                    eprintln!("error: {f}");
                    EXIT_UNSTABLE
                }
                None => EXIT_OK,
            }
        }
        Err(crate::scene::SceneError::Input(e)) => {
            eprintln!("error: {e}");
            EXIT_INPUT
        }
        Err(crate::scene::SceneError::Io(e)) => {
            eprintln!("error: writing results: {e}");
            EXIT_IO
        }
    }
}
