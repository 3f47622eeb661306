//! General scenes (`sloshing-opt run SCENE.toml`): particles from LS-DYNA keyword files and/or
//! generated boxes, reflective walls, symmetry planes, gravity and tank acceleration, solver
//! options, probes and VTK output. The format is documented key by key in
//! `docs/scene-format.md`; unknown keys are errors. A scene pays only for what it uses: probes,
//! frames and physics terms run only when the scene asks for them.

mod build;
pub mod kfile;
mod probes;
mod run;
mod start;

pub use crate::tank::sensors::SensorSpec;
pub use probes::inside_polygon;
pub use run::{run_loaded, run_scene, RunSummary, SceneRun};

use crate::io::input::DesignError;
use crate::sph::options::SolverOptions;
use crate::sph::particles::Particles;
use crate::sph::solver::SimParams;
use kfile::Units;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Role of particles in a scene.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// moving liquid
    Fluid,
    /// fixed boundary particles
    Fixed,
    /// Monaghan repulsive particles
    Repulsive,
}

/// How particle masses from a keyword file are used.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MassFrom {
    /// the file's masses (default)
    #[default]
    File,
    /// rho0 x dx^D, ignoring the file's masses
    Rho0,
}

/// Particles from a keyword file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct KfileSource {
    /// the .k file, relative to the scene file
    pub path: PathBuf,
    /// unit system of the file: m-kg-s (default), mm-ms-kg, mm-s-tonne
    #[serde(default)]
    pub units: Units,
    /// extra *INCLUDE directories, relative to the scene file
    #[serde(default)]
    pub include_paths: Vec<PathBuf>,
    /// part id -> role; parts not listed are fluid
    #[serde(default)]
    pub parts: BTreeMap<String, Role>,
    /// translation applied to the file's coordinates (m)
    #[serde(default)]
    pub offset: Option<Vec<f64>>,
    /// masses: file (default) or rho0
    #[serde(default)]
    pub mass: MassFrom,
    /// use the file's symmetry planes (default true)
    #[serde(default = "yes")]
    pub use_symmetry: bool,
    /// the parts' *SECTION_SPH CSLH sets h/dx, overriding solver.h_ratio (default true; parts
    /// giving different CSLH are an error, since the solver uses one smoothing length)
    #[serde(default = "yes")]
    pub use_cslh: bool,
    /// start the file's liquid hydrostatic (see `docs/scene-format.md`, "Hydrostatic start");
    /// default true
    #[serde(default = "yes")]
    pub hydrostatic: bool,
}

fn yes() -> bool {
    true
}

/// A box of particles on the dx lattice: centres at min + (i + 1/2) dx inside [min, max].
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxSource {
    /// fluid, fixed or repulsive
    pub kind: Role,
    /// lower corner (m)
    pub min: Vec<f64>,
    /// upper corner (m)
    pub max: Vec<f64>,
    /// initial velocity (m/s), default 0
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
    /// a prescribed motion of a box of fixed particles (a gate); default: at rest
    #[serde(default)]
    pub motion: Option<MotionSpec>,
    /// fluid boxes: start hydrostatic, at the pressure of the liquid above each particle
    /// (see `docs/scene-format.md`, "Hydrostatic start"); default true
    #[serde(default = "yes")]
    pub hydrostatic: bool,
}

/// The prescribed motion of a rigid body of fixed particles: `velocity` from `start` to `stop`,
/// at rest before and after (a gate lifted at a given speed).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// velocity while moving (m/s), `dim` components
    pub velocity: Vec<f64>,
    /// start of the motion (s); default 0
    #[serde(default)]
    pub start: f64,
    /// end of the motion (s)
    pub stop: f64,
}

/// A row of particles along a polyline (x, z points; in 3D extruded along y): a ramp or any
/// slanted boundary as one layer of Monaghan repulsive particles.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LineSource {
    /// fixed or repulsive
    pub kind: Role,
    /// the polyline's vertices (m), each [x, z]
    pub points: Vec<Vec<f64>>,
    /// distance between particles along the line (m); default dx/2
    #[serde(default)]
    pub spacing: Option<f64>,
    /// 3D only: the y range [y0, y1] (m) the line is extruded over, on the dx lattice
    #[serde(default)]
    pub y: Option<Vec<f64>>,
}

/// A ball (a disc in 2D) of particles on a lattice centred on the ball: particles at
/// centre + (i + 1/2) dx, so the ball is mirror-symmetric about its centre along every axis.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BallSource {
    /// fluid, fixed or repulsive
    pub kind: Role,
    /// centre (m)
    pub centre: Vec<f64>,
    /// radius (m)
    pub radius: f64,
    /// initial velocity (m/s), default 0
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
    /// start hydrostatic (a ball resting on something); default false: a drop in free fall
    /// carries no hydrostatic pressure
    #[serde(default)]
    pub hydrostatic: bool,
}

/// A plane given by a point and a normal (into the liquid).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// a point of the plane (m)
    pub point: Vec<f64>,
    /// normal pointing into the liquid (normalised on reading)
    pub normal: Vec<f64>,
    /// reflective walls only: fraction of the normal velocity lost at a reflection; default 0.1
    #[serde(default)]
    pub damping: Option<f64>,
}

/// Body forces.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SceneBody {
    /// gravity (m/s^2) along -z; default 9.81 (or the keyword file's *LOAD_BODY_Z when
    /// `gravity_from_kfile`)
    pub gravity: f64,
    /// take gravity from the first keyword file's *LOAD_BODY_Z; default false
    pub gravity_from_kfile: bool,
    /// felt lateral acceleration along +x (m/s^2); default 0
    pub acceleration: f64,
    /// it acts for 0 <= t < duration (s); default 0
    pub duration: f64,
    /// smooth ramp-up time (s); default 0
    pub ramp: f64,
}

impl Default for SceneBody {
    fn default() -> Self {
        SceneBody {
            gravity: 9.81,
            gravity_from_kfile: false,
            acceleration: 0.0,
            duration: 0.0,
            ramp: 0.0,
        }
    }
}

/// A probe written to probes.csv.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
pub enum ProbeSpec {
    /// free-surface height (m above `floor`) on a vertical line at x (and y in 3D): the highest
    /// crossing of the interpolated fluid fraction 0.5; mirrored across the floor and, when
    /// given, a wall at `wall_x`
    WallHeight {
        /// column name
        name: String,
        /// x of the line (m)
        x: f64,
        /// y of the line (m, 3D)
        #[serde(default)]
        y: f64,
        /// floor height (m); default 0
        #[serde(default)]
        floor: f64,
        /// top of the scan (m)
        top: f64,
        /// x of a wall to mirror across (m)
        #[serde(default)]
        wall_x: Option<f64>,
    },
    /// largest x of the fluid particles (m): the surge front
    SurgeFront {
        /// column name
        name: String,
    },
    /// the same as wall-height, under the name used for the residual column of a dam break
    ColumnHeight {
        /// column name
        name: String,
        /// x of the line (m)
        x: f64,
        /// y of the line (m, 3D)
        #[serde(default)]
        y: f64,
        /// floor height (m); default 0
        #[serde(default)]
        floor: f64,
        /// top of the scan (m)
        top: f64,
        /// x of a wall to mirror across (m)
        #[serde(default)]
        wall_x: Option<f64>,
    },
    /// number of fluid particles inside a polygon of the x-z plane (any y in 3D): a check that
    /// no liquid passes into a solid (a ramp, an obstacle)
    CountInside {
        /// column name
        name: String,
        /// the polygon's vertices (m), each [x, z]
        polygon: Vec<Vec<f64>>,
    },
    /// Shepard-interpolated fluid pressure at a point (Pa); empty where no fluid is near
    Pressure {
        /// column name
        name: String,
        /// the point (m)
        point: Vec<f64>,
    },
}

/// Output options.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SceneOutput {
    /// time between probe rows (s); default 0.01
    pub interval: f64,
    /// write a VTK frame every this many intervals (0: none); default 0
    pub vtk_every: usize,
    /// sampling rate of the pressure sensors (Hz); default 1 / interval
    pub sensor_rate: Option<f64>,
}

impl Default for SceneOutput {
    fn default() -> Self {
        SceneOutput {
            interval: 0.01,
            vtk_every: 0,
            sensor_rate: None,
        }
    }
}

/// The domain fluid particles must stay in.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// lower corner (m)
    pub min: Vec<f64>,
    /// upper corner (m)
    pub max: Vec<f64>,
    /// tolerance (m); default dx/2
    #[serde(default)]
    pub tolerance: Option<f64>,
}

/// A scene file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// name (default: file stem)
    #[serde(default)]
    pub name: String,
    /// 2 (x-z) or 3
    pub dim: usize,
    /// particle spacing (m): sets h = h_ratio dx and the lattice of generated boxes
    pub dx: f64,
    /// simulated end time (s)
    pub end_time: f64,
    /// speed used for the default c0 = c0_factor x expected_speed (m/s); default
    /// sqrt(2 g (z_max - z_min)) of the liquid plus its largest initial speed
    #[serde(default)]
    pub expected_speed: Option<f64>,
    /// body forces
    #[serde(default)]
    pub body: SceneBody,
    /// solver options (the `boundary` and `wall_damping` keys do not apply: roles are given per
    /// source and walls carry their own damping)
    #[serde(default)]
    pub solver: SolverOptions,
    /// keyword-file sources
    #[serde(default)]
    pub kfile: Vec<KfileSource>,
    /// generated boxes
    #[serde(default, rename = "box")]
    pub boxes: Vec<BoxSource>,
    /// generated balls (discs in 2D)
    #[serde(default, rename = "ball")]
    pub balls: Vec<BallSource>,
    /// particles along polylines
    #[serde(default, rename = "line")]
    pub lines: Vec<LineSource>,
    /// reflective walls
    #[serde(default)]
    pub wall: Vec<PlaneSpec>,
    /// symmetry planes
    #[serde(default)]
    pub symmetry: Vec<PlaneSpec>,
    /// domain check
    #[serde(default)]
    pub domain: Option<DomainSpec>,
    /// probes
    #[serde(default)]
    pub probe: Vec<ProbeSpec>,
    /// wall pressure sensors
    #[serde(default)]
    pub sensor: Vec<SensorSpec>,
    /// output
    #[serde(default)]
    pub output: SceneOutput,
}

fn key_err(key: &str, msg: String) -> DesignError {
    DesignError::key(key, msg)
}

pub(crate) fn vecd<const D: usize>(key: &str, v: &[f64]) -> Result<SVector<f64, D>, DesignError> {
    if v.len() != D {
        return Err(key_err(
            key,
            format!(
                "{v:?} has {} components; this {D}D scene needs {D} (x, {}z)",
                v.len(),
                if D == 3 { "y, " } else { "" }
            ),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(key_err(
            key,
            format!("{v:?} is not allowed: finite numbers only"),
        ));
    }
    Ok(SVector::<f64, D>::from_column_slice(v))
}

/// Errors of `run`.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// the scene or one of its inputs is invalid (nothing was written)
    #[error("{0}")]
    Input(String),
    /// writing results failed
    #[error("{0}")]
    Io(String),
}

/// A scene made ready to run.
pub struct Prepared<const D: usize> {
    /// solver parameters
    pub params: SimParams<D>,
    /// particles
    pub particles: Particles<D>,
    /// reader warnings
    pub warnings: Vec<String>,
}

impl Scene {
    /// Read and check a scene file.
    pub fn from_file(path: &Path) -> Result<Scene, DesignError> {
        let file = path.display().to_string();
        let mut s: Scene = crate::io::input::read_toml(path, "scene")?;
        if s.name.is_empty() {
            s.name = crate::io::input::stem_or(path, "scene");
        }
        s.validate().map_err(|e| e.in_file(&file))?;
        Ok(s)
    }

    fn validate(&self) -> Result<(), DesignError> {
        if self.dim != 2 && self.dim != 3 {
            return Err(key_err(
                "dim",
                format!("{} is not allowed: 2 or 3", self.dim),
            ));
        }
        if !(self.dx > 0.0 && self.dx.is_finite()) {
            return Err(key_err(
                "dx",
                format!("{} is not allowed: a positive spacing (m)", self.dx),
            ));
        }
        if !(self.end_time > 0.0 && self.end_time.is_finite()) {
            return Err(key_err(
                "end_time",
                format!("{} is not allowed: a positive time (s)", self.end_time),
            ));
        }
        if self.output.interval.is_nan() || self.output.interval <= 0.0 {
            return Err(key_err(
                "output.interval",
                format!(
                    "{} is not allowed: a positive time (s)",
                    self.output.interval
                ),
            ));
        }
        if let Some(r) = self.output.sensor_rate {
            if !(r > 0.0 && r.is_finite()) {
                return Err(key_err(
                    "output.sensor_rate",
                    format!("{r} is not allowed: a positive sampling rate (Hz)"),
                ));
            }
        }
        if self.kfile.is_empty() && self.boxes.is_empty() && self.balls.is_empty() {
            return Err(key_err(
                "kfile",
                "the scene has no particles: give [[kfile]], [[box]] or [[ball]] sources".into(),
            ));
        }
        // the same ranges as in design files
        crate::tank::design::validate_solver(&self.solver)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::particles::Kind;

    fn scene(extra: &str) -> Result<Scene, String> {
        let text = format!("dim = 2\ndx = 0.01\nend_time = 0.1\n{extra}");
        toml::from_str::<Scene>(&text).map_err(|e| e.to_string())
    }

    /// A scene computes in f64 unless its file names a precision, in 3D too (designs take
    /// mixed in 3D); `precision = "mixed"` is honoured.
    #[test]
    fn scenes_default_to_f64_in_every_dimension() {
        use crate::sph::solver::Precision;
        let fluid3 = "[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.05, 0.05, 0.05]\n";
        let three = |extra: &str| {
            let text = format!("dim = 3\ndx = 0.01\nend_time = 0.1\n{fluid3}{extra}");
            let s: Scene = toml::from_str(&text).unwrap();
            s.prepare::<3>(Path::new(".")).unwrap().params.precision
        };
        assert_eq!(three(""), Precision::F64);
        assert_eq!(three("[solver]\nprecision = \"mixed\"\n"), Precision::Mixed);
        let s = scene("[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.05, 0.05]\n").unwrap();
        assert_eq!(
            s.prepare::<2>(Path::new(".")).unwrap().params.precision,
            Precision::F64
        );
    }

    /// `[solver]` keys of a scene have the ranges of design files.
    #[test]
    fn scene_solver_options_are_checked() {
        let s = scene("[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.1, 0.1]\n[solver]\nneighbour_skin = 2.0\n").unwrap();
        let e = s.validate().unwrap_err();
        assert_eq!(e.key, "solver.neighbour_skin", "{e:?}");
        let s = scene(
            "[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.1, 0.1]\n[solver]\ncfl = 3.0\n",
        )
        .unwrap();
        assert_eq!(s.validate().unwrap_err().key, "solver.cfl");
    }

    /// A column 0.2 m wide and 0.1 m deep at rest in a box of fixed boundary particles (3
    /// layers), 0.2 s: the largest displacement of a fluid particle and the median, over dx.
    fn column_at_rest_moves(hydrostatic: bool, diffusion: &str) -> (f64, f64) {
        let s = scene(&format!(
            "[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.2, 0.1]\nhydrostatic = {hydrostatic}\n\
             [[box]]\nkind = \"fixed\"\nmin = [-0.03, -0.03]\nmax = [0.23, 0.0]\n\
             [[box]]\nkind = \"fixed\"\nmin = [-0.03, 0.0]\nmax = [0.0, 0.15]\n\
             [[box]]\nkind = \"fixed\"\nmin = [0.2, 0.0]\nmax = [0.23, 0.15]\n\
             [solver]\ndiffusion = \"{diffusion}\"\n"
        ))
        .unwrap();
        let prep = s.prepare::<2>(Path::new(".")).unwrap();
        let start = prep.particles.pos.clone();
        let mut sim = crate::sph::solver::Simulation::new(prep.params, prep.particles).unwrap();
        crate::sph::run::run_until(&mut sim, 0.2, |_| {}).unwrap();
        let p = &sim.particles;
        let mut d: Vec<f64> = (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| (p.pos[i] - start[p.id[i] as usize]).norm() / s.dx)
            .collect();
        d.sort_by(f64::total_cmp);
        (d[d.len() - 1], d[d.len() / 2])
    }

    /// Scenes start hydrostatic: a column at rest barely moves (measured: largest 0.034 dx at
    /// the free-surface corners by the walls, median 0.0016 dx), where the uniform start's
    /// pressure wave moves it by 0.45 dx (median 0.037 dx). The 1e-3 dx for every
    /// particle is not met: what moves is the free surface next to the walls (see
    /// docs/scene-format.md, "Hydrostatic start").
    #[test]
    fn scenes_start_hydrostatic_and_a_column_at_rest_stays_put() {
        let (max_h, med_h) = column_at_rest_moves(true, "fourtakas");
        let (max_u, med_u) = column_at_rest_moves(false, "fourtakas");
        assert!(
            max_h < 0.05 && med_h < 0.003,
            "hydrostatic start: max {max_h}, median {med_h} dx"
        );
        assert!(
            max_u > 8.0 * max_h && med_u > 8.0 * med_h,
            "uniform start: max {max_u}, median {med_u} dx"
        );
        // Antuono's renormalised diffusion does no better (measured with its pass over the
        // pair lists, as with the first, cell-grid version: max 0.036 dx, median 0.0016 dx):
        // what moves is the free surface at the walls, not the diffusion's doing
        let (max_a, med_a) = column_at_rest_moves(true, "antuono");
        println!("column at rest, antuono: max {max_a} dx, median {med_a} dx");
        assert!(
            max_a < 0.05 && med_a < 0.003,
            "hydrostatic start, Antuono: max {max_a}, median {med_a} dx"
        );
    }

    /// A wall pressure sensor on a column at rest reads the hydrostatic pressure at its
    /// height (mean over its face), a sensor on the floor the column's weight, within 3 %
    /// (measured: t = 0 exact, then between +0 and +1.9 %: a vertical acoustic mode of the
    /// column, period 4 H/c0 = 0.03 s, about the kernel-moment balance the column settles to,
    /// rho0 g d / m1 with m1 = 0.991 at h = 1.2 dx); a dry sensor reads 0; sensors.csv holds
    /// the readings at the sensor rate and summary.json their figures.
    #[test]
    fn wall_sensors_read_the_hydrostatic_pressure_at_rest() {
        let s = scene(
            "[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.2, 0.1]\n\
             [[box]]\nkind = \"fixed\"\nmin = [-0.03, -0.03]\nmax = [0.23, 0.0]\n\
             [[box]]\nkind = \"fixed\"\nmin = [-0.03, 0.0]\nmax = [0.0, 0.15]\n\
             [[box]]\nkind = \"fixed\"\nmin = [0.2, 0.0]\nmax = [0.23, 0.15]\n\
             [[sensor]]\nname = \"left\"\npoint = [0.0, 0.04]\nnormal = [1.0, 0.0]\ndiameter = 0.02\n\
             [[sensor]]\nname = \"floor\"\npoint = [0.1, 0.0]\nnormal = [0.0, 1.0]\n\
             [[sensor]]\nname = \"dry\"\npoint = [0.2, 0.14]\nnormal = [-1.0, 0.0]\n\
             [output]\ninterval = 0.05\nsensor_rate = 100.0\n",
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let sum = run_loaded(
            &s,
            "col.toml",
            Path::new("."),
            dir.path(),
            SceneRun::quiet(),
        )
        .unwrap();
        let t = crate::io::csv::Table::read(&dir.path().join("sensors.csv")).unwrap();
        let p = dir.path().join("sensors.csv");
        let ts = t.numbers(0, &p).unwrap();
        // t = 0, then every 0.01 s to 0.1
        assert_eq!(ts.len(), 11, "{ts:?}");
        let (left, floor, dry) = (
            t.numbers(1, &p).unwrap(),
            t.numbers(2, &p).unwrap(),
            t.numbers(3, &p).unwrap(),
        );
        let rg = 1000.0 * 9.81;
        for k in 0..ts.len() {
            assert!(
                (left[k] / (rg * 0.06) - 1.0).abs() < 0.03,
                "left at {}: {}",
                ts[k],
                left[k]
            );
            assert!(
                (floor[k] / (rg * 0.1) - 1.0).abs() < 0.03,
                "floor at {}: {}",
                ts[k],
                floor[k]
            );
            assert_eq!(dry[k], 0.0);
        }
        assert_eq!(sum.sensors.len(), 3);
        assert!(
            sum.sensors[0].noise < 0.03 * rg * 0.06,
            "{:?}",
            sum.sensors[0]
        );
        // a repeated name and a zero normal are refused by key
        let bad = scene("[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.1, 0.1]\n[[sensor]]\nname = \"a\"\npoint = [0.0, 0.0]\nnormal = [0.0, 0.0]\n").unwrap();
        let e = run_loaded(
            &bad,
            "bad.toml",
            Path::new("."),
            dir.path(),
            SceneRun::quiet(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("bad.toml") && e.contains("sensor[0].normal"),
            "{e}"
        );
    }

    #[test]
    fn polygon_test_counts_inside_only() {
        let tri = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0]];
        assert!(inside_polygon(&tri, 0.9, 0.1));
        assert!(!inside_polygon(&tri, 0.1, 0.9));
        assert!(!inside_polygon(&tri, 1.1, 0.1));
        assert!(!inside_polygon(&tri, 0.5, -0.01));
    }

    #[test]
    fn ball_is_mirror_symmetric_and_clipped_by_symmetry_planes() {
        let s = scene(
            "[[ball]]\nkind = \"fluid\"\ncentre = [0.5, 0.5]\nradius = 0.05\nvelocity = [0.0, -1.0]\n",
        )
        .unwrap();
        let p = s.prepare::<2>(Path::new(".")).unwrap().particles;
        let n = p.len();
        // pi r^2 / dx^2 = 78.5
        assert!((70..=90).contains(&n), "{n} particles");
        for i in 0..n {
            let m = SVector::<f64, 2>::new(1.0 - p.pos[i][0], p.pos[i][1]);
            assert!(
                (0..n).any(|j| (p.pos[j] - m).norm() < 1e-12),
                "no mirror of {:?}",
                p.pos[i]
            );
            assert_eq!(p.vel[i][1], -1.0);
        }
        let s = scene(
            "[[ball]]\nkind = \"fluid\"\ncentre = [0.5, 0.5]\nradius = 0.05\n[[symmetry]]\npoint = [0.5, 0.0]\nnormal = [1.0, 0.0]\n",
        )
        .unwrap();
        let q = s.prepare::<2>(Path::new(".")).unwrap().particles;
        assert_eq!(2 * q.len(), n);
        assert!(q.pos.iter().all(|x| x[0] > 0.5));
    }

    #[test]
    fn line_spaces_particles_and_refuses_bad_input() {
        let base = "[[box]]\nkind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.1, 0.1]\n";
        let s = scene(&format!(
            "{base}[[line]]\nkind = \"repulsive\"\npoints = [[1.0, 0.0], [1.1, 0.1], [1.1, 0.0]]\n"
        ))
        .unwrap();
        let p = s.prepare::<2>(Path::new(".")).unwrap().particles;
        let walls: Vec<_> = (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Repulsive)
            .collect();
        // hypotenuse 0.1414 at dx/2: 28 steps, leg 0.1: 20 steps, the first vertex once
        assert_eq!(walls.len(), 1 + 28 + 20);
        let e = scene(&format!(
            "{base}[[line]]\nkind = \"fluid\"\npoints = [[1.0, 0.0], [1.1, 0.1]]\n"
        ))
        .unwrap()
        .prepare::<2>(Path::new("."))
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains("line[0].kind"), "{e}");
        let e = scene(&format!(
            "{base}[[line]]\nkind = \"fixed\"\npoints = [[1.0, 0.0]]\n"
        ))
        .unwrap()
        .prepare::<2>(Path::new("."))
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains("line[0].points"), "{e}");
        assert!(scene("[[line]]\nkind = \"fixed\"\npoints = []\nwidth = 1\n").is_err());
    }
}
