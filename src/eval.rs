//! Single-design evaluation: generate, run, measure H/L at the walls, and write the results.
//!
//! [`run_design`] is the one function with plain inputs and outputs (a design in, metrics and the
//! time series out) that the search calls for every candidate; [`evaluate`] adds the files of
//! `sloshing-opt eval`.

use crate::design::{Design, DesignError};
use crate::gauge::WallGauge;
use crate::generator::{generate, Realised};
use crate::io_util::write_atomic;
use crate::particles::Kind;
use crate::solver::{Instability, Simulation};
use crate::vtk_output;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One row of `timeseries.csv`.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Sample {
    /// time (s)
    pub t: f64,
    /// tau = t sqrt(a/L) (with g in place of a when a = 0)
    pub tau: f64,
    /// h_right / L
    pub h_over_l: f64,
    /// free-surface height at the left wall gauge (m above the floor)
    pub h_left: f64,
    /// free-surface height at the right wall gauge (m above the floor)
    pub h_right: f64,
    /// (sum m/rho - V0)/V0 over the fluid
    pub volume_drift: f64,
    /// fluid kinetic energy (J; J/m in 2D)
    pub kinetic_energy: f64,
    /// time step at this instant (s)
    pub dt: f64,
    /// largest fluid speed (m/s)
    pub max_speed: f64,
}

/// `metrics.json`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Metrics {
    /// design name
    pub design: String,
    /// 2 or 3
    pub dim: usize,
    /// particle spacing (m)
    pub dx: f64,
    /// smoothing length (m)
    pub h: f64,
    /// kernel name
    pub kernel: String,
    /// density approach
    pub density: String,
    /// speed of sound used (m/s)
    pub c0: f64,
    /// fluid particles
    pub fluid_particles: usize,
    /// wall and baffle particles
    pub boundary_particles: usize,
    /// time steps taken
    pub steps: u64,
    /// simulated end time (s); for an unstable run, the time reached
    pub end_time: f64,
    /// wall-clock seconds of the simulation
    pub wall_seconds: f64,
    /// (fluid + boundary particles) x steps / wall seconds
    pub particle_steps_per_second: f64,
    /// H/L at rest, measured by the right gauge at t = 0
    pub rest_h_over_l: f64,
    /// the largest h_right / L
    pub peak_h_over_l: f64,
    /// tau of the peak
    pub peak_tau: f64,
    /// integral of |h_over_l - rest_h_over_l| d tau over the run
    pub integrated_sloshing: f64,
    /// baffle volume of the realised geometry (m^3; 2D: per the tank width)
    pub baffle_volume_m3: f64,
    /// the largest |volume_drift|
    pub max_volume_drift: f64,
    /// x of the left gauge line (m)
    pub gauge_x_left: f64,
    /// x of the right gauge line (m)
    pub gauge_x_right: f64,
    /// `ok` or `unstable`
    pub status: String,
    /// the diagnosis of an unstable run
    pub failure: Option<String>,
    /// the realised geometry
    pub geometry: Realised,
}

/// How to report progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// no output
    Quiet,
    /// an indicatif bar on a terminal, plain lines every 10 % otherwise
    Auto,
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// write a VTK frame every this many output intervals (None: no frames)
    pub vtk_every: Option<usize>,
    /// where frames go (required with vtk_every)
    pub frames_dir: Option<PathBuf>,
    /// progress reporting
    pub progress: Progress,
    /// keep a VTK snapshot of all particles at the instant of peak H/L
    pub capture_peak: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            vtk_every: None,
            frames_dir: None,
            progress: Progress::Quiet,
            capture_peak: false,
        }
    }
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// the metrics
    pub metrics: Metrics,
    /// the gauge time series
    pub samples: Vec<Sample>,
    /// the instability, if the run stopped early
    pub failure: Option<Instability>,
    /// all particles at the instant of peak H/L (with `capture_peak`)
    pub peak_snapshot: Option<vtkio::Vtk>,
}

/// Errors of an evaluation: bad input or failed output.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// the design is invalid or cannot be generated
    #[error(transparent)]
    Design(#[from] DesignError),
    /// writing results failed
    #[error("{0}")]
    Io(String),
}

fn io_err(path: &Path, e: std::io::Error) -> EvalError {
    EvalError::Io(format!("{}: {e}", path.display()))
}

/// Run a design and measure it (no files except optional VTK frames).
pub fn run_design(design: &Design, opts: &RunOptions) -> Result<RunOutput, EvalError> {
    match design.resolution.dim {
        2 => run_dim::<2>(design, opts),
        3 => run_dim::<3>(design, opts),
        d => Err(
            DesignError::key("resolution.dim", format!("{d} is not allowed: use 2 or 3")).into(),
        ),
    }
}

fn run_dim<const D: usize>(design: &Design, opts: &RunOptions) -> Result<RunOutput, EvalError> {
    let setup = generate::<D>(design)?;
    let geom = setup.realised.clone();
    let dx = geom.dx;
    let params = setup.params.clone();
    let n_fluid = setup.particles.count(Kind::Fluid);
    let n_boundary = setup.particles.len() - n_fluid;
    let offset = design.output.gauge_offset.unwrap_or(geom.layers as f64) * dx;
    let y_mid = 0.5 * geom.width;
    let left = WallGauge::<D>::near_wall(0.0, 1.0, offset, y_mid, geom.height, dx);
    let right = WallGauge::<D>::near_wall(geom.length, -1.0, offset, y_mid, geom.height, dx);
    let l = geom.length;
    let a_ref = if design.excitation.acceleration.abs() > 0.0 {
        design.excitation.acceleration.abs()
    } else {
        design.excitation.gravity.max(1e-12)
    };
    let tau_of = |t: f64| t * (a_ref / l).sqrt();
    let end_time = design.excitation.end_time;
    let interval = design.output.interval;

    let started = Instant::now();
    let mut samples = Vec::new();
    let mut frames: Vec<(f64, String)> = Vec::new();
    let bar = progress_bar(opts.progress, end_time);
    let mut next_line = 0.1;

    let mut sim = match Simulation::new(params, setup.particles) {
        Ok(s) => s,
        Err(inst) => {
            let metrics = summarise(
                design,
                &geom,
                &[],
                n_fluid,
                n_boundary,
                0,
                0.0,
                &inst_to_status(Some(&inst)),
                &setup.params,
                left.x(),
                right.x(),
                started,
            );
            return Ok(RunOutput {
                metrics,
                samples,
                failure: Some(inst),
                peak_snapshot: None,
            });
        }
    };
    let v0 = sim.fluid_volume();
    let mut peak_snapshot: Option<(f64, vtkio::Vtk)> = None;
    let mut record = |sim: &Simulation<D>, samples: &mut Vec<Sample>| {
        let hl = left.height(sim);
        let hr = right.height(sim);
        if opts.capture_peak && peak_snapshot.as_ref().is_none_or(|(p, _)| hr / l > *p) {
            let title = format!(
                "{} at peak H/L = {:.4}, t = {:.4} s",
                design.name,
                hr / l,
                sim.time
            );
            peak_snapshot = Some((hr / l, vtk_output::particles_vtk(sim, &title, |_| true)));
        }
        samples.push(Sample {
            t: sim.time,
            tau: tau_of(sim.time),
            h_over_l: hr / l,
            h_left: hl,
            h_right: hr,
            volume_drift: (sim.fluid_volume() - v0) / v0,
            kinetic_energy: sim.kinetic_energy(),
            dt: sim.dt,
            max_speed: sim.v_max,
        });
    };
    let write_frame =
        |sim: &Simulation<D>, frames: &mut Vec<(f64, String)>| -> Result<(), EvalError> {
            if let Some(dir) = &opts.frames_dir {
                std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
                let name = format!("frame_{:05}.vtp", frames.len());
                let path = dir.join(&name);
                vtk_output::write_frame(sim, &path).map_err(|e| io_err(&path, e))?;
                frames.push((sim.time, name));
            }
            Ok(())
        };
    record(&sim, &mut samples);
    let mut sample_count = 0usize;
    if opts.vtk_every.is_some() {
        write_frame(&sim, &mut frames)?;
    }
    let mut failure = None;
    while sim.time < end_time - 1e-12 {
        if sim.time + sim.dt > end_time {
            sim.dt = (end_time - sim.time).max(1e-15);
        }
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
        let next_sample = (samples.len() as f64) * interval;
        if sim.time >= next_sample - 1e-12 || sim.time >= end_time - 1e-12 {
            record(&sim, &mut samples);
            sample_count += 1;
            if let Some(every) = opts.vtk_every {
                if every > 0 && sample_count.is_multiple_of(every) {
                    write_frame(&sim, &mut frames)?;
                }
            }
        }
        if let Some(b) = &bar {
            b.set_position((sim.time / end_time * 1000.0) as u64);
            if sim.steps % 50 == 0 {
                let rate = sim.steps as f64 / started.elapsed().as_secs_f64().max(1e-9);
                b.set_message(format!(
                    "t={:.3} s, {} steps, {:.0} steps/s",
                    sim.time, sim.steps, rate
                ));
            }
        } else if opts.progress == Progress::Auto && sim.time / end_time >= next_line {
            let el = started.elapsed().as_secs_f64();
            let frac = sim.time / end_time;
            eprintln!(
                "{}: t={:.3}/{end_time} s ({:.0} %), {} steps, {:.0} s elapsed, ETA {:.0} s",
                design.name,
                sim.time,
                100.0 * frac,
                sim.steps,
                el,
                el * (1.0 - frac) / frac.max(1e-9)
            );
            next_line += 0.1;
        }
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if opts.vtk_every.is_some() {
        if let Some(dir) = &opts.frames_dir {
            let path = dir.join(format!("{}.pvd", design.name));
            vtk_output::write_pvd(&path, &frames).map_err(|e| io_err(&path, e))?;
        }
    }
    let status = inst_to_status(failure.as_ref());
    let metrics = summarise(
        design,
        &geom,
        &samples,
        n_fluid,
        n_boundary,
        sim.steps,
        sim.time,
        &status,
        &sim.params,
        left.x(),
        right.x(),
        started,
    );
    Ok(RunOutput {
        metrics,
        samples,
        failure,
        peak_snapshot: peak_snapshot.map(|p| p.1),
    })
}

fn inst_to_status(inst: Option<&Instability>) -> (String, Option<String>) {
    match inst {
        None => ("ok".into(), None),
        Some(i) => ("unstable".into(), Some(i.to_string())),
    }
}

#[allow(clippy::too_many_arguments)]
fn summarise<const D: usize>(
    design: &Design,
    geom: &Realised,
    samples: &[Sample],
    n_fluid: usize,
    n_boundary: usize,
    steps: u64,
    time: f64,
    status: &(String, Option<String>),
    params: &crate::solver::SimParams<D>,
    gauge_x_left: f64,
    gauge_x_right: f64,
    started: Instant,
) -> Metrics {
    let wall = started.elapsed().as_secs_f64();
    let rest = samples
        .first()
        .map(|s| s.h_over_l)
        .unwrap_or(geom.fill_height / geom.length);
    let (mut peak, mut peak_tau) = (f64::NEG_INFINITY, 0.0);
    for s in samples {
        if s.h_over_l > peak {
            peak = s.h_over_l;
            peak_tau = s.tau;
        }
    }
    if samples.is_empty() {
        peak = rest;
    }
    let integrated = samples
        .windows(2)
        .map(|w| {
            0.5 * ((w[0].h_over_l - rest).abs() + (w[1].h_over_l - rest).abs())
                * (w[1].tau - w[0].tau)
        })
        .sum();
    let max_drift = samples
        .iter()
        .map(|s| s.volume_drift.abs())
        .fold(0.0, f64::max);
    Metrics {
        design: design.name.clone(),
        dim: D,
        dx: geom.dx,
        h: params.h,
        kernel: params.kernel.name().into(),
        density: params.density.name().into(),
        c0: params.eos.c0,
        fluid_particles: n_fluid,
        boundary_particles: n_boundary,
        steps,
        end_time: time,
        wall_seconds: wall,
        particle_steps_per_second: (n_fluid + n_boundary) as f64 * steps as f64 / wall.max(1e-9),
        rest_h_over_l: rest,
        peak_h_over_l: peak,
        peak_tau,
        integrated_sloshing: integrated,
        baffle_volume_m3: geom.baffle_volume_m3,
        max_volume_drift: max_drift,
        gauge_x_left,
        gauge_x_right,
        status: status.0.clone(),
        failure: status.1.clone(),
        geometry: geom.clone(),
    }
}

fn progress_bar(progress: Progress, _end_time: f64) -> Option<ProgressBar> {
    if progress != Progress::Auto || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent:>3}% ETA {eta} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    Some(bar)
}

/// The time series as CSV text.
pub fn timeseries_csv(samples: &[Sample]) -> String {
    let mut s =
        String::from("t,tau,h_over_l,h_left,h_right,volume_drift,kinetic_energy,dt,max_speed\n");
    for r in samples {
        s.push_str(&format!(
            "{:.6},{:.6},{:.6},{:.6},{:.6},{:.6e},{:.6e},{:.4e},{:.5}\n",
            r.t,
            r.tau,
            r.h_over_l,
            r.h_left,
            r.h_right,
            r.volume_drift,
            r.kinetic_energy,
            r.dt,
            r.max_speed
        ));
    }
    s
}

/// Run a design and write `timeseries.csv`, `metrics.json` (and frames) into `out_dir`.
/// A design that is refused writes nothing: generation happens before any file is created.
pub fn evaluate(
    design: &Design,
    out_dir: &Path,
    opts: &RunOptions,
) -> Result<RunOutput, EvalError> {
    let mut opts = opts.clone();
    if opts.vtk_every.is_some() && opts.frames_dir.is_none() {
        opts.frames_dir = Some(out_dir.join("frames"));
    }
    // run_design refuses an invalid design before any frame is written
    let out = run_design(design, &opts)?;
    std::fs::create_dir_all(out_dir).map_err(|e| io_err(out_dir, e))?;
    let ts = out_dir.join("timeseries.csv");
    write_atomic(&ts, timeseries_csv(&out.samples).as_bytes()).map_err(|e| io_err(&ts, e))?;
    let mj = out_dir.join("metrics.json");
    let json =
        serde_json::to_string_pretty(&out.metrics).map_err(|e| EvalError::Io(e.to_string()))?;
    write_atomic(&mj, json.as_bytes()).map_err(|e| io_err(&mj, e))?;
    Ok(out)
}
