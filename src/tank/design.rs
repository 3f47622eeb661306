//! Tank-and-baffle design files (TOML). Every key, its unit and default are documented in
//! `docs/design-format.md`; unknown keys are errors.

use crate::io::input::{parse_toml, read_text, stem_or, DesignError};
use crate::sph::options::SolverOptions;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The tank: a closed box (floor, four walls, lid). Axes: x along the length (the excitation),
/// y across the width (3D only), z up.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Tank {
    /// inner length along x (m)
    pub length: f64,
    /// inner height along z, floor to lid (m)
    pub height: f64,
    /// inner width along y (m); 3D only, also used to express 2D baffle volumes per tank width
    pub width: f64,
    /// liquid depth at rest as a fraction of the tank height (0 < fill < 1)
    pub fill: f64,
}

/// The excitation: the tank is accelerated in -x, so the liquid feels +a along x.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Excitation {
    /// felt lateral acceleration a along +x (m/s^2)
    pub acceleration: f64,
    /// how long the acceleration acts, from t = 0 (s)
    pub duration: f64,
    /// smooth (1 - cos) ramp-up time of the acceleration (s); default 0 (a step)
    #[serde(default)]
    pub ramp: f64,
    /// simulated end time (s)
    pub end_time: f64,
    /// gravity (m/s^2); default 9.81
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

fn default_gravity() -> f64 {
    9.81
}

/// Where a baffle is fixed.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mount {
    /// standing on the floor, `height` up from it (default)
    #[default]
    Floor,
    /// hanging from the lid, `height` down from it: the liquid passes through the gap of
    /// H - height below it (a common fuel-tank layout)
    Lid,
}

/// Baffles: vertical plates standing on the floor or hanging from the lid, spanning the width,
/// optionally perforated.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Baffles {
    /// number of baffles (0 = no baffle)
    pub count: usize,
    /// x of each baffle's mid-plane (m); empty = placed by `spacing`
    pub positions: Vec<f64>,
    /// spacing law when `positions` is empty: baffle k (1..=count) at x = L (k/(count + 1))^p;
    /// p = 1 (default) spaces them equally, p < 1 crowds them towards the right wall (where
    /// the liquid climbs), p > 1 towards the left
    pub spacing: f64,
    /// floor (default) or lid
    pub mount: Mount,
    /// plate height (m): from the floor, or down from the lid for `mount = "lid"`; the tank
    /// height makes a full-height baffle
    pub height: f64,
    /// thickness along x (m)
    pub thickness: f64,
    /// holes per row of holes (0 = solid), equally spaced across the width
    pub holes: usize,
    /// rows of holes (default 1), stacked up from `hole_centre_height` with one hole height of
    /// plate between rows (centres 2 x hole_height apart)
    pub hole_rows: usize,
    /// hole length along y (m)
    pub hole_length: f64,
    /// hole height along z (m)
    pub hole_height: f64,
    /// height of the centres of the lowest row of holes above the floor (m)
    pub hole_centre_height: f64,
}

impl Default for Baffles {
    fn default() -> Self {
        Baffles {
            count: 0,
            positions: Vec::new(),
            spacing: 1.0,
            mount: Mount::Floor,
            height: 0.0,
            thickness: 0.01,
            holes: 0,
            hole_rows: 1,
            hole_length: 0.0,
            hole_height: 0.0,
            hole_centre_height: 0.0,
        }
    }
}

/// Spatial resolution.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Resolution {
    /// particle spacing (m); default 0.005
    pub dx: f64,
    /// 2 or 3; default 3
    pub dim: usize,
}

impl Default for Resolution {
    fn default() -> Self {
        Resolution { dx: 0.005, dim: 3 }
    }
}

/// Output cadence and gauges.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// time between rows of timeseries.csv (s); default 0.0025
    pub interval: f64,
    /// distance of the near gauge line from each face (m); default 0.015: beyond the band of
    /// about one kernel support (12 mm at dx = 5 mm) next to a wall where fixed boundary
    /// particles disturb the surface (on the steady tilt at dx = 5 mm the slope came out 15 %
    /// low with a gauge at 1 dx, 2.6 % high at 2 dx, 0.1 % low at 3 dx)
    pub gauge_near: f64,
    /// distance of the far gauge line from each face (m); default 0.03. The face height is the
    /// line through the two heights extrapolated to the face (`tank::gauge::FaceGauge`)
    pub gauge_far: f64,
    /// wall pressure sensors (`[[output.sensor]]`, as in scenes), written to sensors.csv;
    /// default none
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensor: Vec<crate::tank::sensors::SensorSpec>,
    /// their sampling rate (Hz); default 1 / interval
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_rate: Option<f64>,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            interval: 0.0025,
            gauge_near: 0.015,
            gauge_far: 0.03,
            sensor: Vec::new(),
            sensor_rate: None,
        }
    }
}

/// A complete design file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Design {
    /// name used in outputs; default: the file stem
    #[serde(default)]
    pub name: String,
    /// free text
    #[serde(default)]
    pub description: String,
    /// the tank
    pub tank: Tank,
    /// the excitation
    pub excitation: Excitation,
    /// the baffles (default: none)
    #[serde(default)]
    pub baffles: Baffles,
    /// resolution
    #[serde(default)]
    pub resolution: Resolution,
    /// solver options
    #[serde(default)]
    pub solver: SolverOptions,
    /// output options
    #[serde(default)]
    pub output: Output,
}

impl Design {
    /// Parse a design from TOML text. `file` names the source in messages.
    pub fn from_toml(text: &str, file: &str) -> Result<Design, DesignError> {
        let mut d: Design = parse_toml(text, file)?;
        if d.name.is_empty() {
            d.name = stem_or(Path::new(file), "design");
        }
        d.validate().map_err(|e| e.in_file(file))?;
        Ok(d)
    }

    /// Read and parse a design file.
    pub fn from_file(path: &Path) -> Result<Design, DesignError> {
        let text = read_text(path, "design")?;
        Design::from_toml(&text, &path.display().to_string())
    }

    /// Check every value against its allowed range (geometry that depends on dx is checked by the
    /// generator).
    pub fn validate(&self) -> Result<(), DesignError> {
        let t = &self.tank;
        positive("tank.length", t.length)?;
        positive("tank.height", t.height)?;
        positive("tank.width", t.width)?;
        if !(t.fill > 0.0 && t.fill < 1.0) {
            return Err(DesignError::key(
                "tank.fill",
                format!(
                    "{} is not allowed: the fill fraction must lie strictly between 0 and 1",
                    t.fill
                ),
            ));
        }
        let e = &self.excitation;
        if !(e.acceleration.is_finite() && e.acceleration >= 0.0) {
            return Err(DesignError::key(
                "excitation.acceleration",
                format!(
                    "{} is not allowed: a magnitude >= 0 (m/s^2); the felt acceleration acts along +x (the tank accelerates toward -x), so for the other direction mirror the design",
                    e.acceleration
                ),
            ));
        }
        finite_nonneg("excitation.duration", e.duration)?;
        finite_nonneg("excitation.ramp", e.ramp)?;
        positive("excitation.end_time", e.end_time)?;
        finite_nonneg("excitation.gravity", e.gravity)?;
        let r = &self.resolution;
        positive("resolution.dx", r.dx)?;
        if r.dim != 2 && r.dim != 3 {
            return Err(DesignError::key(
                "resolution.dim",
                format!("{} is not allowed: use 2 or 3", r.dim),
            ));
        }
        validate_solver(&self.solver)?;
        positive("output.interval", self.output.interval)?;
        if let Some(r) = self.output.sensor_rate {
            positive("output.sensor_rate", r)?;
        }
        let o = &self.output;
        positive("output.gauge_near", o.gauge_near)?;
        positive("output.gauge_far", o.gauge_far)?;
        if o.gauge_far <= o.gauge_near || o.gauge_far >= 0.5 * t.length {
            return Err(DesignError::key(
                "output.gauge_far",
                format!(
                    "{} m is not allowed: it must exceed output.gauge_near = {} m and stay below half the tank length ({} m)",
                    o.gauge_far,
                    o.gauge_near,
                    0.5 * t.length
                ),
            ));
        }
        if self.baffles.count > 0 {
            validate_baffles(&self.baffles, t)?;
        }
        Ok(())
    }
}

/// The solver options' ranges.
pub(crate) fn validate_solver(s: &crate::sph::options::SolverOptions) -> Result<(), DesignError> {
    positive("solver.h_ratio", s.h_ratio)?;
    finite_nonneg("solver.delta", s.delta)?;
    finite_nonneg("solver.alpha", s.alpha)?;
    finite_nonneg("solver.viscosity", s.viscosity)?;
    positive("solver.rho0", s.rho0)?;
    positive("solver.gamma", s.gamma)?;
    if let Some(c0) = s.c0 {
        positive("solver.c0", c0)?;
    }
    positive("solver.c0_factor", s.c0_factor)?;
    if !(s.cfl > 0.0 && s.cfl <= 1.0) {
        return Err(DesignError::key(
            "solver.cfl",
            format!(
                "{} is not allowed: the Courant number must lie in (0, 1]",
                s.cfl
            ),
        ));
    }
    if !(s.density_band[0] > 0.0 && s.density_band[0] < 1.0 && s.density_band[1] > 1.0) {
        return Err(DesignError::key(
            "solver.density_band",
            format!(
                "{:?} is not allowed: use [low, high] with 0 < low < 1 < high",
                s.density_band
            ),
        ));
    }
    positive("solver.dt_floor_ratio", s.dt_floor_ratio)?;
    if !(0.0..=1.0).contains(&s.neighbour_skin) {
        return Err(DesignError::key(
            "solver.neighbour_skin",
            format!(
                "{} is not allowed: use a fraction of the kernel support in [0, 1]",
                s.neighbour_skin
            ),
        ));
    }
    if !(0.0..=1.0).contains(&s.wall_damping) {
        return Err(DesignError::key(
            "solver.wall_damping",
            format!(
                "{} is not allowed: use a fraction in [0, 1]",
                s.wall_damping
            ),
        ));
    }
    finite_nonneg("solver.damping_rate", s.damping_rate)?;
    finite_nonneg("solver.damping_until", s.damping_until)?;
    if let Some(a) = s.shifting {
        if !(a.is_finite() && (0.0..=6.0).contains(&a)) {
            return Err(DesignError::key(
                "solver.shifting",
                format!("{a} is not allowed: the shifting coefficient A must lie in [0, 6] (2 is DualSPHysics's; 0 or unset: no shifting)"),
            ));
        }
    }
    use crate::sph::solver::{Diffusion, Precision};
    if s.diffusion == Some(Diffusion::Antuono) && s.precision == Some(Precision::Mixed) {
        return Err(DesignError::key(
            "solver.diffusion",
            "\"antuono\" is computed in f64 only: use precision = \"f64\" with it, or the \"fourtakas\" or \"molteni-colagrossi\" term with precision = \"mixed\"".to_string(),
        ));
    }
    Ok(())
}

/// The baffles' ranges against the tank (what depends on dx is the generator's).
fn validate_baffles(b: &Baffles, t: &Tank) -> Result<(), DesignError> {
    positive("baffles.height", b.height)?;
    if !(b.spacing.is_finite() && b.spacing >= 0.2 && b.spacing <= 5.0) {
        return Err(DesignError::key(
            "baffles.spacing",
            format!(
                "{} is not allowed: the exponent p of x = L (k/(count + 1))^p must lie in [0.2, 5]",
                b.spacing
            ),
        ));
    }
    if b.holes > 0 && b.hole_rows == 0 {
        return Err(DesignError::key(
            "baffles.hole_rows",
            "0 is not allowed with holes: give 1 or more rows".to_string(),
        ));
    }
    positive("baffles.thickness", b.thickness)?;
    if b.thickness >= t.length {
        return Err(DesignError::key(
            "baffles.thickness",
            format!(
                "{} m is not thinner than the tank ({} m long)",
                b.thickness, t.length
            ),
        ));
    }
    if b.count as f64 * b.thickness >= t.length {
        return Err(DesignError::key(
            "baffles.count",
            format!(
                "{} baffles of {} m do not fit in the tank length {} m",
                b.count, b.thickness, t.length
            ),
        ));
    }
    if b.height > t.height * (1.0 + 1e-9) {
        return Err(DesignError::key(
            "baffles.height",
            format!("{} m is taller than the tank ({} m)", b.height, t.height),
        ));
    }
    if !b.positions.is_empty() && b.positions.len() != b.count {
        return Err(DesignError::key(
            "baffles.positions",
            format!(
                "{} positions given for {} baffles: give one per baffle or none",
                b.positions.len(),
                b.count
            ),
        ));
    }
    for (k, &x) in b.positions.iter().enumerate() {
        if !(x > 0.0 && x < t.length) {
            return Err(DesignError::key(
                "baffles.positions",
                format!(
                    "baffle {k} at x = {x} m lies outside the tank (0, {}) m",
                    t.length
                ),
            ));
        }
    }
    if b.holes > 0 {
        for (key, v) in [
            ("baffles.hole_length", b.hole_length),
            ("baffles.hole_height", b.hole_height),
        ] {
            if v == 0.0 {
                return Err(DesignError::key(
                    key,
                    format!(
                        "missing (or 0): baffles.holes = {} needs the hole size (m)",
                        b.holes
                    ),
                ));
            }
        }
        positive("baffles.hole_length", b.hole_length)?;
        positive("baffles.hole_height", b.hole_height)?;
        finite_nonneg("baffles.hole_centre_height", b.hole_centre_height)?;
        if b.hole_height > b.height {
            return Err(DesignError::key(
                "baffles.hole_height",
                format!(
                    "{} m is larger than the baffle height {} m",
                    b.hole_height, b.height
                ),
            ));
        }
        let lo = b.hole_centre_height - 0.5 * b.hole_height;
        let hi = b.hole_centre_height + 0.5 * b.hole_height;
        if lo < -1e-12 || hi > b.height + 1e-12 {
            return Err(DesignError::key(
                "baffles.hole_centre_height",
                format!(
                    "holes from z = {lo:.4} to {hi:.4} m lie outside the baffle (0 to {} m)",
                    b.height
                ),
            ));
        }
        if b.holes as f64 * b.hole_length > t.width {
            return Err(DesignError::key(
                "baffles.hole_length",
                format!(
                    "{} holes of {} m do not fit in the tank width {} m (they would overlap)",
                    b.holes, b.hole_length, t.width
                ),
            ));
        }
    }
    Ok(())
}

fn positive(key: &str, v: f64) -> Result<(), DesignError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DesignError::key(
            key,
            format!("{v} is not allowed: it must be a positive number"),
        ))
    }
}

fn finite_nonneg(key: &str, v: f64) -> Result<(), DesignError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(DesignError::key(
            key,
            format!("{v} is not allowed: it must be a number >= 0"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
[tank]
length = 0.37
height = 0.14
width = 0.3
fill = 0.25
[excitation]
acceleration = 1.6
duration = 1.0
end_time = 1.0
"#;

    #[test]
    fn parses_minimal_design_with_defaults() {
        let d = Design::from_toml(BASE, "x.toml").unwrap();
        assert_eq!(d.name, "x");
        assert_eq!(d.solver.h_ratio, 1.2);
        assert_eq!(d.baffles.count, 0);
    }

    #[test]
    fn unknown_key_is_named() {
        let text = BASE.replace("fill = 0.25", "fill = 0.25\nfil = 3");
        let e = Design::from_toml(&text, "x.toml").unwrap_err();
        assert!(e.message.contains("fil"), "{e}");
        assert_eq!(e.key, "tank.fil");
    }

    #[test]
    fn fill_above_one_is_refused() {
        let text = BASE.replace("fill = 0.25", "fill = 1.2");
        let e = Design::from_toml(&text, "x.toml").unwrap_err();
        assert_eq!(e.key, "tank.fill");
    }

    /// Antuono's diffusion needs the f64 loop (the mixed lanes do not carry the gradients).
    #[test]
    fn antuono_with_mixed_precision_is_refused() {
        let ok = format!("{BASE}[solver]\ndiffusion = \"antuono\"\n");
        assert!(Design::from_toml(&ok, "x.toml").is_ok());
        let text = format!("{ok}precision = \"mixed\"\n");
        let e = Design::from_toml(&text, "x.toml").unwrap_err();
        assert_eq!(e.key, "solver.diffusion");
        assert!(e.message.contains("f64"), "{e}");
    }

    /// The shifting coefficient is checked against its range, with the key named.
    #[test]
    fn shifting_out_of_range_is_refused() {
        let ok = format!("{BASE}[solver]\nshifting = 2.0\n");
        assert_eq!(
            Design::from_toml(&ok, "x.toml").unwrap().solver.shifting,
            Some(2.0)
        );
        for bad in ["-1.0", "7.0", "nan"] {
            let text = format!("{BASE}[solver]\nshifting = {bad}\n");
            let e = Design::from_toml(&text, "x.toml").unwrap_err();
            assert_eq!(e.key, "solver.shifting", "{bad}");
            assert!(e.message.contains("[0, 6]"), "{e}");
        }
    }
}
