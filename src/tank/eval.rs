//! Single-design evaluation: generate, run, measure H/L at the walls, and write the results.
//!
//! [`run_design`] is the one function with plain inputs and outputs (a design in, metrics and the
//! time series out) that the search calls for every candidate; [`evaluate`] adds the files of
//! `sloshing-opt eval`.

use crate::io::atomic::write_json;
use crate::io::csv::{fixed, sci, Table};
use crate::io::input::DesignError;
use crate::io::vtk::{self, FrameSeries};
use crate::sph::limits::Estimate;
use crate::sph::particles::Kind;
use crate::sph::run::{run, Progress, RunControl, SampleInfo, Sampling};
use crate::sph::solver::{DtBounds, Instability, Simulation, StepTimings};
use crate::tank::design::Design;
use crate::tank::gauge::{FaceGauge, WallGauge};
use crate::tank::generator::{generate, Realised};
use crate::tank::loads::{BaffleLoad, BaffleLoads};
use crate::tank::sensors::SensorTable;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One row of `timeseries.csv` (written with the `csv` crate; the precision of each column is
/// its `serialize_with`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct Sample {
    /// time (s)
    #[serde(serialize_with = "fixed::<6, _>")]
    pub t: f64,
    /// tau = t sqrt(a/L) (with g in place of a when a = 0)
    #[serde(serialize_with = "fixed::<6, _>")]
    pub tau: f64,
    /// h_right / L
    #[serde(serialize_with = "fixed::<6, _>")]
    pub h_over_l: f64,
    /// free-surface height at the left wall gauge (m above the floor)
    #[serde(serialize_with = "fixed::<6, _>")]
    pub h_left: f64,
    /// free-surface height at the right wall gauge (m above the floor)
    #[serde(serialize_with = "fixed::<6, _>")]
    pub h_right: f64,
    /// (sum m/rho - V0)/V0 over the fluid
    #[serde(serialize_with = "sci::<6, _>")]
    pub volume_drift: f64,
    /// fluid kinetic energy (J; J/m in 2D)
    #[serde(serialize_with = "sci::<6, _>")]
    pub kinetic_energy: f64,
    /// time step at this instant (s)
    #[serde(serialize_with = "sci::<4, _>")]
    pub dt: f64,
    /// largest fluid speed (m/s)
    #[serde(serialize_with = "fixed::<5, _>")]
    pub max_speed: f64,
    /// the highest free surface anywhere in the tank (m above the floor): the largest height of
    /// the wall gauges and of the surface lines across the tank
    #[serde(default, serialize_with = "fixed::<6, _>")]
    pub h_surface: f64,
    /// horizontal force of the liquid on the tank (N; 2D: times the tank width):
    /// M a(t) - sum m a_x of the liquid, where M a(t) is what the liquid as a rigid load exerts
    #[serde(default, serialize_with = "sci::<6, _>")]
    pub tank_force: f64,
    /// the part of `tank_force` beyond the rigid-body load M a(t) (N): -sum m a_x of the liquid
    #[serde(default, serialize_with = "sci::<6, _>")]
    pub sloshing_force: f64,
}

impl Sample {
    /// How far the liquid's force on the tank exceeds the rigid-body load (N): |F| - M a(t),
    /// or 0 while the liquid pushes less than a rigid load would (at the start of a step).
    pub fn load_beyond_rigid(&self) -> f64 {
        (self.tank_force.abs() - (self.tank_force - self.sloshing_force).abs()).max(0.0)
    }
}

/// `metrics.json`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Metrics {
    /// design name
    pub design: String,
    /// the version of the gauges and figures that made these numbers
    /// ([`crate::tank::gauge::MEASUREMENT`]; results/README.md lists what each changed)
    pub measurement: &'static str,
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
    /// the float type of the force loop's pairs (`f64` or `mixed`; a run with repulsive
    /// particles computes in f64 whatever it asked for)
    pub precision: crate::sph::solver::Precision,
    /// the walls' and baffles' model (`[solver] boundary`, e.g. `fixed-particles` for DBC, `mdbc`)
    pub boundary: crate::sph::options::BoundaryMethod,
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
    /// the highest free surface anywhere in the tank over L (wall gauges and the surface lines
    /// across the tank, next to every baffle face): a design cannot lower it by moving the
    /// climb away from the right wall
    pub peak_surface_over_l: f64,
    /// the largest load of the liquid on the tank beyond the rigid-body part (N): the largest
    /// |tank_force| - M a(t) ([`Sample::load_beyond_rigid`])
    pub peak_sloshing_force: f64,
    /// baffle volume of the realised geometry (m^3; 2D: per the tank width)
    pub baffle_volume_m3: f64,
    /// the largest |volume_drift|
    pub max_volume_drift: f64,
    /// x of the left face that h_left is extrapolated to (m): the wall, 0
    pub gauge_x_left: f64,
    /// x of the right face that h_right is extrapolated to (m): the wall, L
    pub gauge_x_right: f64,
    /// distances of the two gauge lines from every face (m): `[output] gauge_near`, `gauge_far`
    pub gauge_distances: [f64; 2],
    /// the highest free surface at every face (the walls and both faces of every baffle)
    pub faces: Vec<FacePeak>,
    /// `ok` or `unstable`
    pub status: String,
    /// the diagnosis of an unstable run
    pub failure: Option<String>,
    /// the same figures for the acceleration phase (0 <= t <= duration) and, when the run goes
    /// on after it, the free phase (duration <= t <= end)
    pub phases: Vec<PhaseMetrics>,
    /// the peak force and pressure of every baffle (`baffles.csv` has their time series)
    pub baffles: Vec<BaffleLoad>,
    /// every wall pressure sensor's peak and sample-to-sample noise (`sensors.csv` has their
    /// readings); absent without `[[output.sensor]]`
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub sensors: Vec<crate::tank::sensors::SensorFigures>,
    /// where the wall time went and what bounded the time step
    pub profile: Profile,
    /// the realised geometry
    pub geometry: Realised,
}

/// Where the wall time of a run went (s) and what set its time steps.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Profile {
    /// the time steps (the sum of `steps`)
    pub solver_seconds: f64,
    /// the phases of the steps: neighbour search, density, forces, integration
    pub steps: StepTimings,
    /// the gauges at every output interval (wall heights, surface lines, forces, peak snapshot)
    pub gauges_seconds: f64,
    /// writing VTK frames
    pub frames_seconds: f64,
    /// time steps per simulated second
    pub steps_per_simulated_second: f64,
    /// how many steps each limit of dt set
    pub dt_bounds: DtBounds,
}

/// The highest free surface at one face over the run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct FacePeak {
    /// `left wall`, `right wall`, `baffle K left face`, `baffle K right face`
    pub face: String,
    /// x of the face (m)
    pub x: f64,
    /// the largest height extrapolated to the face (m above the floor)
    pub peak_height: f64,
    /// that over the tank length L
    pub peak_over_l: f64,
    /// tau of that peak
    pub peak_tau: f64,
}

/// The figures of one phase of a run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct PhaseMetrics {
    /// `acceleration` or `free`
    pub phase: String,
    /// start (s)
    pub t_start: f64,
    /// end (s)
    pub t_end: f64,
    /// the largest h_right / L in the phase
    pub peak_h_over_l: f64,
    /// tau of that peak
    pub peak_tau: f64,
    /// integral of |h_over_l - rest| d tau over the phase
    pub integrated_sloshing: f64,
    /// the highest free surface anywhere over L in the phase
    pub peak_surface_over_l: f64,
    /// the largest load beyond the rigid-body part in the phase (N)
    pub peak_sloshing_force: f64,
}

impl PhaseMetrics {
    /// The figures of the samples with t0 <= t <= t1 (rest = H/L at t = 0).
    fn of(phase: &str, samples: &[Sample], rest: f64, l: f64, (t0, t1): (f64, f64)) -> Self {
        let inside: Vec<&Sample> = samples
            .iter()
            .filter(|s| s.t >= t0 - 1e-12 && s.t <= t1 + 1e-12)
            .collect();
        let peak = inside
            .iter()
            .copied()
            .fold(None::<&Sample>, |b, s| match b {
                Some(b) if b.h_over_l >= s.h_over_l => Some(b),
                _ => Some(s),
            });
        PhaseMetrics {
            phase: phase.into(),
            t_start: t0,
            t_end: t1,
            peak_h_over_l: peak.map_or(rest, |s| s.h_over_l),
            peak_tau: peak.map_or(0.0, |s| s.tau),
            integrated_sloshing: inside
                .windows(2)
                .map(|w| {
                    0.5 * ((w[0].h_over_l - rest).abs() + (w[1].h_over_l - rest).abs())
                        * (w[1].tau - w[0].tau)
                })
                .sum(),
            peak_surface_over_l: inside.iter().map(|s| s.h_surface / l).fold(0.0, f64::max),
            peak_sloshing_force: inside
                .iter()
                .map(|s| s.load_beyond_rigid())
                .fold(0.0, f64::max),
        }
    }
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
    /// refuse runs estimated to need more time steps than this (see `sph::limits`)
    pub max_steps: f64,
    /// stop the run with [`EvalError::TimeLimit`] once it has taken this many wall seconds
    /// (checked at every output interval; None: no limit)
    pub time_limit: Option<f64>,
    /// keep both gauge lines' heights of every face at every output interval
    /// ([`RunOutput::gauge_lines`], `gauges.csv` of `eval --gauge-lines`)
    pub gauge_lines: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            vtk_every: None,
            frames_dir: None,
            progress: Progress::Quiet,
            capture_peak: false,
            max_steps: crate::sph::limits::DEFAULT_MAX_STEPS,
            time_limit: None,
            gauge_lines: false,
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
    /// the loads on the baffles at every output interval (`baffles.csv`; empty without baffles)
    pub baffle_loads: Table,
    /// the wall pressure sensors' readings (`sensors.csv`; empty without sensors)
    pub sensor_readings: Table,
    /// every face's near and far gauge line and the height extrapolated from them at every
    /// output interval (`gauges.csv`; empty unless `RunOptions::gauge_lines`)
    pub gauge_lines: Table,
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
    /// the run took longer than `RunOptions::time_limit`
    #[error("{0}")]
    TimeLimit(String),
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

/// The face gauges of a tank, the surface lines across it and the tau scale of its time axis.
struct Gauges<const D: usize> {
    /// the left wall (x = 0), the right wall (x = L), then both faces of every baffle
    faces: Vec<(String, FaceGauge<D>)>,
    /// vertical lines every 4 dx across the tank between the faces' near lines (outside the
    /// baffles), for the crest between the faces
    surface: Vec<WallGauge<D>>,
    length: f64,
    /// what turns a 2D force per unit width into N: the tank width (1 in 3D)
    force_scale: f64,
    /// mass of the liquid (kg; kg/m in 2D)
    fluid_mass: f64,
    /// sqrt(a/L) (with g in place of a when a = 0), so tau = t x this (1/s)
    tau_rate: f64,
}

impl<const D: usize> Gauges<D> {
    fn new(design: &Design, geom: &Realised, fluid_mass: f64) -> Self {
        let a_ref = if design.excitation.acceleration.abs() > 0.0 {
            design.excitation.acceleration.abs()
        } else {
            design.excitation.gravity.max(1e-12)
        };
        let faces = face_gauges::<D>(design, geom);
        Gauges {
            surface: surface_lines::<D>(geom, &faces),
            faces,
            length: geom.length,
            force_scale: geom.force_scale(),
            fluid_mass,
            tau_rate: (a_ref / geom.length).sqrt(),
        }
    }

    /// The sample of the current state (`v0` is the fluid volume at t = 0) and the height at
    /// every face.
    /// `lines` gets every face's (near line, far line).
    fn sample(
        &self,
        sim: &Simulation<D>,
        v0: f64,
        faces: &mut Vec<f64>,
        lines: &mut Vec<(f64, f64, f64)>,
    ) -> Sample {
        faces.clear();
        lines.clear();
        for (_, g) in &self.faces {
            let r = g.readings(sim);
            faces.push(r.face);
            lines.push((r.near, r.far, r.mid));
        }
        let (hl, hr) = (faces[0], faces[1]);
        let h_surface = self
            .surface
            .iter()
            .map(|g| g.height(sim))
            .chain(faces.iter().copied())
            .fold(0.0, f64::max);
        let fluid_fx = sim.fluid_force()[0];
        Sample {
            t: sim.time,
            tau: sim.time * self.tau_rate,
            h_over_l: hr / self.length,
            h_left: hl,
            h_right: hr,
            volume_drift: (sim.fluid_volume() - v0) / v0,
            kinetic_energy: sim.kinetic_energy(),
            dt: sim.dt,
            max_speed: sim.v_max,
            h_surface,
            tank_force: (self.fluid_mass * sim.params.body.lateral(sim.time) - fluid_fx)
                * self.force_scale,
            sloshing_force: -fluid_fx * self.force_scale,
        }
    }
}

/// The face gauges: both tank walls (mirroring the liquid across the wall), then both faces of
/// every baffle whose compartment holds both gauge lines (mirroring across the floor only).
fn face_gauges<const D: usize>(design: &Design, geom: &Realised) -> Vec<(String, FaceGauge<D>)> {
    let d = (design.output.gauge_near, design.output.gauge_far);
    let at = (0.5 * geom.width, geom.height, geom.dx);
    let mut faces = vec![
        (
            "left wall".to_string(),
            FaceGauge::new(0.0, 1.0, d, true, at),
        ),
        (
            "right wall".to_string(),
            FaceGauge::new(geom.length, -1.0, d, true, at),
        ),
    ];
    let half = 0.5 * geom.baffle_thickness;
    // the liquid's extent along x: inside the tank and outside every baffle
    let in_liquid = |x: f64| {
        x > 0.0 && x < geom.length && geom.baffle_x.iter().all(|&xb| (x - xb).abs() > half)
    };
    for (k, &xb) in geom.baffle_x.iter().enumerate() {
        for (side, face, into) in [("left", xb - half, -1.0), ("right", xb + half, 1.0)] {
            if in_liquid(face + into * d.0) && in_liquid(face + into * d.1) {
                let g = FaceGauge::new(face, into, d, false, at);
                faces.push((format!("baffle {k} {side} face"), g));
            }
        }
    }
    faces
}

/// Vertical lines for the crest between the faces: every 4 dx across the tank between the wall
/// gauges' near lines, leaving out lines inside a baffle or within a dx of one. Each mirrors
/// the liquid across the floor only.
fn surface_lines<const D: usize>(
    geom: &Realised,
    faces: &[(String, FaceGauge<D>)],
) -> Vec<WallGauge<D>> {
    let dx = geom.dx;
    let half = 0.5 * geom.baffle_thickness;
    let (x0, x1) = (faces[0].1.near.x(), faces[1].1.near.x());
    let step = 4.0 * dx;
    let inside_baffle = |x: f64| geom.baffle_x.iter().any(|&xb| (x - xb).abs() < half + dx);
    let mut lines = Vec::new();
    let mut x = x0 + step;
    while x < x1 - 0.5 * step {
        if !inside_baffle(x) {
            let mut g = WallGauge::<D>::near_wall(0.0, 1.0, x, 0.5 * geom.width, geom.height, dx);
            g.mirrors.retain(|m| m.normal[D - 1] != 0.0); // the floor only
            lines.push(g);
        }
        x += step;
    }
    lines
}

/// What a run of a design has found so far: the observer the run loop calls at every sample.
struct Record<'a, const D: usize> {
    design: &'a Design,
    opts: &'a RunOptions,
    gauges: Gauges<D>,
    sensors: SensorTable<D>,
    loads: BaffleLoads,
    frames: Option<FrameSeries>,
    started: Instant,
    /// the liquid's volume at t = 0 (m^3; 2D: m^2)
    v0: f64,
    samples: Vec<Sample>,
    /// (H/L, all particles) at the highest H/L so far (with `capture_peak`)
    peak: Option<(f64, vtkio::Vtk)>,
    /// every face's height at the last row (scratch)
    face_h: Vec<f64>,
    /// every face's (near line, far line, mid line) at the last row (scratch)
    face_lines: Vec<(f64, f64, f64)>,
    /// t, then every face's near line, far line, mid line and face height (with
    /// `gauge_lines`)
    lines: Vec<Vec<f64>>,
    /// every face's (highest height, its tau)
    face_peak: Vec<(f64, f64)>,
    /// wall time in the gauges and sensors, and in the frames (s)
    t_gauges: f64,
    t_frames: f64,
}

impl<const D: usize> Record<'_, D> {
    fn keep_peak(&mut self, sim: &Simulation<D>, hl: f64) {
        if self.peak.as_ref().is_none_or(|(p, _)| hl > *p) {
            let title = format!(
                "{} at peak H/L = {:.4}, t = {:.4} s",
                self.design.name, hl, sim.time
            );
            self.peak = Some((hl, vtk::particles_vtk(sim, &title, |_| true)));
        }
    }

    /// Stops the run once it has taken longer than the options' time limit.
    fn check_time_limit(&self, sim: &Simulation<D>, now: Instant) -> Result<(), EvalError> {
        let Some(limit) = self.opts.time_limit else {
            return Ok(());
        };
        let el = (now - self.started).as_secs_f64();
        if el > limit {
            return Err(EvalError::TimeLimit(format!(
                "stopped at the time limit of {limit} s per candidate (search key time_limit): {el:.1} s of wall time reached t = {:.4} of {} s simulated",
                sim.time, self.design.excitation.end_time
            )));
        }
        Ok(())
    }

    /// One sample of the run loop: the time limit, the sensors when due, and when a row is due
    /// the gauges, the faces' peaks, the peak snapshot, the baffle loads and the frame.
    fn observe(&mut self, sim: &Simulation<D>, info: SampleInfo) -> Result<(), EvalError> {
        let t0 = Instant::now();
        self.check_time_limit(sim, t0)?;
        if info.sensor {
            self.sensors.sample(sim);
        }
        if !info.row {
            self.t_gauges += t0.elapsed().as_secs_f64();
            return Ok(());
        }
        let s = self
            .gauges
            .sample(sim, self.v0, &mut self.face_h, &mut self.face_lines);
        if self.opts.gauge_lines {
            let mut row = vec![s.t];
            for (&(n, f, m), &h) in self.face_lines.iter().zip(&self.face_h) {
                row.extend([n, f, m, h]);
            }
            self.lines.push(row);
        }
        for (p, &h) in self.face_peak.iter_mut().zip(&self.face_h) {
            if h > p.0 {
                *p = (h, s.tau);
            }
        }
        if self.opts.capture_peak {
            self.keep_peak(sim, s.h_over_l);
        }
        self.samples.push(s);
        self.loads.sample(sim);
        let t1 = Instant::now();
        self.t_gauges += (t1 - t0).as_secs_f64();
        let r = match (&mut self.frames, info.frame) {
            (Some(f), true) => f.write(sim).map_err(EvalError::Io),
            _ => Ok(()),
        };
        self.t_frames += t1.elapsed().as_secs_f64();
        r
    }

    /// `gauges.csv`: t, then `<face>_near`, `<face>_far`, `<face>_mid`, `<face>` (m above the floor) for
    /// every face, the face named as in `metrics.faces` with `_` for spaces (`left_wall`,
    /// `right_wall`, `baffle_0_left_face`, ...); empty without `gauge_lines`.
    fn lines_table(&self) -> Table {
        if !self.opts.gauge_lines {
            return Table::default();
        }
        let mut header = vec!["t".to_string()];
        for (name, _) in &self.gauges.faces {
            let n = name.replace(' ', "_");
            header.extend([
                format!("{n}_near"),
                format!("{n}_far"),
                format!("{n}_mid"),
                n,
            ]);
        }
        Table {
            header,
            rows: self
                .lines
                .iter()
                .map(|r| {
                    let mut cells = vec![format!("{:.6}", r[0])];
                    cells.extend(r[1..].iter().map(|v| format!("{v:.6}")));
                    cells
                })
                .collect(),
        }
    }

    /// Where the run's time went.
    fn profile(&self, sim: &Simulation<D>) -> Profile {
        let tm = sim.timings;
        Profile {
            solver_seconds: tm.neighbour_search + tm.density + tm.forces + tm.integration,
            steps: tm,
            gauges_seconds: self.t_gauges,
            frames_seconds: self.t_frames,
            steps_per_simulated_second: sim.steps as f64 / sim.time.max(1e-300),
            dt_bounds: sim.dt_bounds,
        }
    }
}

fn run_dim<const D: usize>(design: &Design, opts: &RunOptions) -> Result<RunOutput, EvalError> {
    let setup = generate::<D>(design)?;
    let end_time = design.excitation.end_time;
    let est = Estimate::of(setup.particles.len(), &setup.params, end_time);
    est.check_steps(opts.max_steps, end_time, setup.params.eos.c0)
        .map_err(|m| DesignError::key("excitation.end_time", m))?;
    if opts.progress == Progress::Auto {
        eprintln!("{}: {}", design.name, est.line());
    }
    let geom = setup.realised.clone();
    let n_fluid = setup.particles.count(Kind::Fluid);
    let counts = (n_fluid, setup.particles.len() - n_fluid);
    let p = &setup.particles;
    let fluid_mass = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Fluid)
        .map(|i| p.mass[i])
        .sum();
    let gauges = Gauges::<D>::new(design, &geom, fluid_mass);
    let gauge_x = (gauges.faces[0].1.face_x, gauges.faces[1].1.face_x);
    let sensors = SensorTable::new(crate::tank::sensors::build::<D>(
        &design.output.sensor,
        "output.sensor",
        geom.dx,
    )?);
    let started = Instant::now();
    let params0 = setup.params.clone();
    let summary =
        |samples: &[Sample], sim: Option<&Simulation<D>>, failure: Option<&Instability>| {
            let (steps, time, params) = match sim {
                Some(s) => (s.steps, s.time, &s.params),
                None => (0, 0.0, &params0),
            };
            let run = RunFacts {
                counts,
                steps,
                time,
                status: inst_to_status(failure),
                gauge_x,
                started,
            };
            summarise(design, &geom, samples, params, &run)
        };
    let mut sim = match Simulation::new(setup.params, setup.particles) {
        Ok(s) => s,
        Err(inst) => {
            return Ok(RunOutput {
                metrics: summary(&[], None, Some(&inst)),
                samples: Vec::new(),
                failure: Some(inst),
                peak_snapshot: None,
                baffle_loads: Table::default(),
                sensor_readings: Table::default(),
                gauge_lines: Table::default(),
            });
        }
    };
    let ctl = RunControl {
        label: &design.name,
        end_time: design.excitation.end_time,
        sampling: Sampling::Interval(design.output.interval),
        frame_every: opts.vtk_every,
        sensor_interval: sensors.schedule(design.output.sensor_rate, design.output.interval),
        progress: opts.progress,
    };
    let mut rec = Record {
        design,
        opts,
        face_peak: vec![(0.0f64, 0.0f64); gauges.faces.len()],
        gauges,
        sensors,
        loads: BaffleLoads::new(&geom),
        frames: opts.frames_dir.clone().map(FrameSeries::new),
        started,
        v0: sim.fluid_volume(),
        samples: Vec::new(),
        peak: None,
        face_h: Vec::new(),
        face_lines: Vec::new(),
        lines: Vec::new(),
        t_gauges: 0.0,
        t_frames: 0.0,
    };
    let failure = run(&mut sim, &ctl, |sim, info| rec.observe(sim, info))?;
    if let Some(f) = &rec.frames {
        f.finish(&design.name).map_err(EvalError::Io)?;
    }
    let mut metrics = summary(&rec.samples, Some(&sim), failure.as_ref());
    metrics.profile = rec.profile(&sim);
    metrics.baffles = rec.loads.peaks();
    metrics.sensors = rec.sensors.figures();
    metrics.faces = face_peaks(&rec.gauges, &rec.face_peak, geom.length);
    let gauge_lines = rec.lines_table();
    Ok(RunOutput {
        metrics,
        gauge_lines,
        samples: rec.samples,
        failure,
        peak_snapshot: rec.peak.map(|p| p.1),
        baffle_loads: if rec.loads.is_empty() {
            Table::default()
        } else {
            rec.loads.table()
        },
        sensor_readings: if rec.sensors.is_empty() {
            Table::default()
        } else {
            rec.sensors.table()
        },
    })
}

/// Every face's peak height (m) and its tau, as the metrics report them.
fn face_peaks<const D: usize>(
    gauges: &Gauges<D>,
    peaks: &[(f64, f64)],
    length: f64,
) -> Vec<FacePeak> {
    gauges
        .faces
        .iter()
        .zip(peaks)
        .map(|((name, g), &(h, tau))| FacePeak {
            face: name.clone(),
            x: g.face_x,
            peak_height: h,
            peak_over_l: h / length,
            peak_tau: tau,
        })
        .collect()
}

/// Counts, times and status of a run, for its metrics.
struct RunFacts {
    /// (fluid, boundary) particles
    counts: (usize, usize),
    steps: u64,
    time: f64,
    status: (String, Option<String>),
    /// x of the (left, right) gauge lines (m)
    gauge_x: (f64, f64),
    started: Instant,
}

fn inst_to_status(inst: Option<&Instability>) -> (String, Option<String>) {
    match inst {
        None => ("ok".into(), None),
        Some(i) => ("unstable".into(), Some(i.to_string())),
    }
}

fn summarise<const D: usize>(
    design: &Design,
    geom: &Realised,
    samples: &[Sample],
    params: &crate::sph::solver::SimParams<D>,
    run: &RunFacts,
) -> Metrics {
    let (n_fluid, n_boundary) = run.counts;
    let (steps, time, status) = (run.steps, run.time, &run.status);
    let (gauge_x_left, gauge_x_right) = run.gauge_x;
    let wall = run.started.elapsed().as_secs_f64();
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
    let l = geom.length;
    let whole = PhaseMetrics::of("whole", samples, rest, l, (0.0, time));
    let t_acc = design.excitation.duration.min(time);
    let mut phases = vec![PhaseMetrics::of(
        "acceleration",
        samples,
        rest,
        l,
        (0.0, t_acc),
    )];
    if time > t_acc + 1e-12 {
        phases.push(PhaseMetrics::of("free", samples, rest, l, (t_acc, time)));
    }
    Metrics {
        design: design.name.clone(),
        measurement: crate::tank::gauge::MEASUREMENT,
        dim: D,
        dx: geom.dx,
        h: params.h,
        kernel: params.kernel.name().into(),
        density: params.density.name().into(),
        precision: params.precision,
        boundary: design.solver.boundary,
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
        peak_surface_over_l: whole.peak_surface_over_l,
        peak_sloshing_force: whole.peak_sloshing_force,
        baffle_volume_m3: geom.baffle_volume_m3,
        max_volume_drift: max_drift,
        gauge_x_left,
        gauge_x_right,
        gauge_distances: [design.output.gauge_near, design.output.gauge_far],
        faces: Vec::new(),
        status: status.0.clone(),
        failure: status.1.clone(),
        phases,
        baffles: Vec::new(),
        sensors: Vec::new(),
        profile: Profile::default(),
        geometry: geom.clone(),
    }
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
    // frames of an earlier run into this folder would be mixed with (or outlive) this run's
    let frames = out_dir.join("frames");
    vtk::clear_frames(&frames).map_err(|e| io_err(&frames, e))?;
    // run_design refuses an invalid design before any frame is written
    let out = run_design(design, &opts)?;
    std::fs::create_dir_all(out_dir).map_err(|e| io_err(out_dir, e))?;
    let ts = out_dir.join("timeseries.csv");
    crate::io::csv::write(&ts, &out.samples).map_err(|e| io_err(&ts, e))?;
    // the optional tables; one this run does not make is removed, so that an earlier run's
    // file into this folder does not pass for this run's
    for (name, table) in [
        ("baffles.csv", &out.baffle_loads),
        ("sensors.csv", &out.sensor_readings),
        ("gauges.csv", &out.gauge_lines),
    ] {
        let b = out_dir.join(name);
        if table.header.is_empty() {
            match std::fs::remove_file(&b) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(&b, e)),
            }
        } else {
            table.write(&b).map_err(|e| io_err(&b, e))?;
        }
    }
    let mj = out_dir.join("metrics.json");
    write_json(&mj, &out.metrics).map_err(|e| io_err(&mj, e))?;
    Ok(out)
}
