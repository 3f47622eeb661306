//! Running a scene: the probes and frames at every output interval through the one run loop,
//! then `probes.csv`, the `.pvd` series and `summary.json`.

use super::probes::{self, ProbeTable};
use super::{Scene, SceneError};
use crate::io::atomic::write_json;
use crate::io::vtk::FrameSeries;
use crate::sph::limits::Estimate;
use crate::sph::particles::Kind;
use crate::sph::run::{run, Progress, RunControl, Sampling};
use crate::sph::solver::Simulation;
use crate::tank::sensors::{SensorFigures, SensorTable};
use nalgebra::SVector;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// What `run` produced.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// scene name
    pub scene: String,
    /// dimension
    pub dim: usize,
    /// fluid particles
    pub fluid_particles: usize,
    /// other particles
    pub boundary_particles: usize,
    /// steps
    pub steps: u64,
    /// time reached (s)
    pub end_time: f64,
    /// wall seconds
    pub wall_seconds: f64,
    /// largest |volume drift|
    pub max_volume_drift: f64,
    /// speed of sound (m/s)
    pub c0: f64,
    /// the float type the force loop computed its pairs in (`f64` or `mixed`, the scene's
    /// `[solver] precision` or its dimension's default; f64 with repulsive particles); absent
    /// when the run could not start
    #[serde(skip_serializing_if = "Option::is_none")]
    pub precision: Option<crate::sph::solver::Precision>,
    /// ok or unstable
    pub status: String,
    /// diagnosis
    pub failure: Option<String>,
    /// reader warnings
    pub warnings: Vec<String>,
    /// every wall pressure sensor's peak and sample-to-sample noise (Pa); empty without
    /// sensors
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<SensorFigures>,
}

/// How a scene is run.
#[derive(Clone, Copy, Debug)]
pub struct SceneRun {
    /// no progress output, no warnings printed
    pub quiet: bool,
    /// refuse runs estimated to need more time steps than this (see `sph::limits`)
    pub max_steps: f64,
}

impl SceneRun {
    /// Quiet, with the default ceiling of steps.
    pub fn quiet() -> SceneRun {
        SceneRun {
            quiet: true,
            max_steps: crate::sph::limits::DEFAULT_MAX_STEPS,
        }
    }
}

/// Run a scene file into `out_dir`.
pub fn run_scene(path: &Path, out_dir: &Path, how: SceneRun) -> Result<RunSummary, SceneError> {
    let scene = Scene::from_file(path).map_err(|e| SceneError::Input(e.to_string()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    run_loaded(&scene, &path.display().to_string(), dir, out_dir, how)
}

/// Run a scene already read (and possibly modified, e.g. its solver options) from `file`, whose
/// relative paths resolve against `dir`.
pub fn run_loaded(
    scene: &Scene,
    file: &str,
    dir: &Path,
    out_dir: &Path,
    how: SceneRun,
) -> Result<RunSummary, SceneError> {
    match scene.dim {
        2 => run_dim::<2>(scene, file, dir, out_dir, how),
        _ => run_dim::<3>(scene, file, dir, out_dir, how),
    }
}

/// The run of a prepared scene: the time reached, the largest volume drift and the failure.
struct Outcome {
    steps: u64,
    time: f64,
    max_drift: f64,
    failure: Option<String>,
}

fn simulate<const D: usize>(
    scene: &Scene,
    sim: &mut Simulation<D>,
    table: &mut ProbeTable<D>,
    sensors: &mut SensorTable<D>,
    frames: &mut FrameSeries,
    quiet: bool,
) -> Result<Outcome, SceneError> {
    let v0 = sim.fluid_volume();
    let mut max_drift: f64 = 0.0;
    let ctl = RunControl {
        label: &scene.name,
        end_time: scene.end_time,
        sampling: Sampling::Interval(scene.output.interval),
        frame_every: (scene.output.vtk_every > 0).then_some(scene.output.vtk_every),
        sensor_interval: sensors.schedule(scene.output.sensor_rate, scene.output.interval),
        progress: if quiet {
            Progress::Quiet
        } else {
            Progress::Auto
        },
    };
    let failure = run(sim, &ctl, |sim, info| {
        if info.sensor {
            sensors.sample(sim);
        }
        if !info.row {
            return Ok(());
        }
        max_drift = max_drift.max(((sim.fluid_volume() - v0) / v0).abs());
        table.sample(sim);
        if info.frame {
            frames.write(sim).map_err(SceneError::Io)?;
        }
        Ok(())
    })?;
    Ok(Outcome {
        steps: sim.steps,
        time: sim.time,
        max_drift,
        failure: failure.map(|e| e.to_string()),
    })
}

fn run_dim<const D: usize>(
    scene: &Scene,
    file: &str,
    dir: &Path,
    out_dir: &Path,
    how: SceneRun,
) -> Result<RunSummary, SceneError> {
    let quiet = how.quiet;
    let prep = scene
        .prepare::<D>(dir)
        .map_err(|e| SceneError::Input(e.in_file(file).to_string()))?;
    let est = Estimate::of(prep.particles.len(), &prep.params, scene.end_time);
    est.check_steps(how.max_steps, scene.end_time, prep.params.eos.c0)
        .map_err(|m| SceneError::Input(format!("{file}: end_time: {m}")))?;
    if !quiet {
        eprintln!("{}: {}", scene.name, est.line());
    }
    let mut warnings = prep.warnings.clone();
    let bounds = prep.particles.pos.iter().fold(
        (
            SVector::<f64, D>::repeat(f64::INFINITY),
            SVector::<f64, D>::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), x| (lo.inf(x), hi.sup(x)),
    );
    let mut table = ProbeTable::new(probes::build::<D>(scene, file, bounds, &mut warnings)?);
    let mut sensors = SensorTable::new(
        crate::tank::sensors::build::<D>(&scene.sensor, "sensor", scene.dx)
            .map_err(|e| SceneError::Input(e.in_file(file).to_string()))?,
    );
    if !quiet {
        for w in &warnings {
            eprintln!("warning: {w}");
        }
    }
    let n_fluid = prep.particles.count(Kind::Fluid);
    let n_other = prep.particles.len() - n_fluid;
    let c0 = prep.params.eos.c0;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| SceneError::Io(format!("{}: {e}", out_dir.display())))?;
    let started = Instant::now();
    // frames of an earlier run into this folder would be mixed with this run's
    crate::io::vtk::clear_frames(&out_dir.join("frames"))
        .map_err(|e| SceneError::Io(format!("{}: {e}", out_dir.join("frames").display())))?;
    let mut frames = FrameSeries::new(out_dir.join("frames"));
    let (outcome, precision) = match Simulation::new(prep.params, prep.particles) {
        Err(e) => (
            Outcome {
                steps: 0,
                time: 0.0,
                max_drift: 0.0,
                failure: Some(e.to_string()),
            },
            None,
        ),
        Ok(mut sim) => {
            let precision = sim.params.precision;
            let outcome = simulate(
                scene,
                &mut sim,
                &mut table,
                &mut sensors,
                &mut frames,
                quiet,
            )?;
            (outcome, Some(precision))
        }
    };
    if !table.is_empty() {
        let p = out_dir.join("probes.csv");
        table
            .table()
            .write(&p)
            .map_err(|e| SceneError::Io(format!("{}: {e}", p.display())))?;
    }
    if !sensors.is_empty() {
        let p = out_dir.join("sensors.csv");
        sensors
            .table()
            .write(&p)
            .map_err(|e| SceneError::Io(format!("{}: {e}", p.display())))?;
    }
    frames.finish(&scene.name).map_err(SceneError::Io)?;
    let summary = RunSummary {
        scene: scene.name.clone(),
        dim: D,
        fluid_particles: n_fluid,
        boundary_particles: n_other,
        steps: outcome.steps,
        end_time: outcome.time,
        wall_seconds: started.elapsed().as_secs_f64(),
        max_volume_drift: outcome.max_drift,
        c0,
        precision,
        status: if outcome.failure.is_some() {
            "unstable".into()
        } else {
            "ok".into()
        },
        failure: outcome.failure,
        warnings,
        sensors: sensors.figures(),
    };
    let p = out_dir.join("summary.json");
    write_json(&p, &summary).map_err(|e| SceneError::Io(format!("{}: {e}", p.display())))?;
    Ok(summary)
}
