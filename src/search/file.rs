//! Search files (TOML): the design space, the method and budget, the objective, the screening
//! and verification resolutions. Documented key by key in `docs/search-format.md`.

use crate::io::input::DesignError;
use crate::tank::design::{Design, Mount};
use crate::tank::generator::realised;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A variable's range: a fixed value or `[min, max]`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Range {
    /// fixed value
    Fixed(f64),
    /// inclusive interval
    Span([f64; 2]),
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Range::Fixed(v) => write!(f, "{v}"),
            Range::Span([a, b]) => write!(f, "[{a}, {b}]"),
        }
    }
}

/// The hole ranges' default when the file leaves them out: no holes (allowed only when
/// `space.holes` is 0).
fn no_hole() -> Range {
    Range::Fixed(0.0)
}

/// A variable fixed at 1 (equal spacing, one row of holes).
fn one() -> Range {
    Range::Fixed(1.0)
}

/// Baffles on the floor only.
fn floor_only() -> Vec<Mount> {
    vec![Mount::Floor]
}

impl Range {
    pub(super) fn bounds(&self) -> (f64, f64) {
        match *self {
            Range::Fixed(v) => (v, v),
            Range::Span([a, b]) => (a, b),
        }
    }
    pub(super) fn is_free(&self) -> bool {
        let (a, b) = self.bounds();
        b > a
    }
}

/// Search method.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// argmin ParticleSwarm, integers rounded (default)
    #[default]
    ParticleSwarm,
    /// argmin NelderMead inside an enumeration of the integer variables
    NelderMead,
}

/// The search space.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Space {
    /// baffle count (integer range; 0 allowed)
    pub count: Range,
    /// baffle height as a fraction of the tank height (from the floor, or down from the lid)
    pub height: Range,
    /// baffle thickness (m)
    pub thickness: Range,
    /// spacing exponent p of x_k = L (k/(count + 1))^p, in [0.2, 5]; default 1 (equal)
    #[serde(default = "one")]
    pub spacing: Range,
    /// the mounts the search may choose from: "floor", "lid"; default ["floor"]
    #[serde(default = "floor_only")]
    pub mount: Vec<Mount>,
    /// holes per row of holes (integer range; 0 allowed)
    pub holes: Range,
    /// rows of holes (integer range >= 1); default 1
    #[serde(default = "one")]
    pub hole_rows: Range,
    /// hole length along y (m); required when `holes` allows holes
    #[serde(default = "no_hole")]
    pub hole_length: Range,
    /// hole height along z (m); required when `holes` allows holes
    #[serde(default = "no_hole")]
    pub hole_height: Range,
    /// centre height of the lowest row of holes above the floor (m); required when `holes`
    /// allows holes
    #[serde(default = "no_hole")]
    pub hole_centre_height: Range,
}

/// Where the peak term of the objective reads the free surface.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PeakAt {
    /// the highest free surface anywhere in the tank (any wall or baffle face, or the crest
    /// between; `peak_surface_over_l`), so a design cannot score by moving the climb away from
    /// the right wall (default)
    #[default]
    Anywhere,
    /// the right wall only (`peak_h_over_l`)
    RightWall,
}

/// The scalarisation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Objective {
    /// weight of the peak H/L excess relative to the no-baffle tank; default 1
    pub peak_weight: f64,
    /// where the peak is read: "anywhere" (default) or "right-wall"
    pub peak_at: PeakAt,
    /// weight of the peak sloshing force relative to the no-baffle tank's; default 0
    pub force_weight: f64,
    /// weight of the integrated sloshing relative to the no-baffle tank; default 1
    pub sloshing_weight: f64,
    /// weight of the baffle volume relative to one solid full-height baffle; default 0
    pub volume_weight: f64,
    /// candidates with more baffle volume (m^3), realised at the verification resolution, are
    /// lowered to it before running; default none
    pub volume_cap: Option<f64>,
    /// alternatively: cap the volume at that of this design (path relative to the search file)
    /// realised at the verification resolution; default none
    pub volume_cap_design: Option<PathBuf>,
    /// objective of refused and failed candidates; default 10
    pub penalty: f64,
    /// candidates whose largest horizontal force on one baffle (N, at their own resolution;
    /// 2D: times the tank width) exceeds this get the penalty objective; default none (left
    /// out of the fingerprint when not set)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baffle_force_cap: Option<f64>,
}

impl Default for Objective {
    fn default() -> Self {
        Objective {
            peak_weight: 1.0,
            peak_at: PeakAt::Anywhere,
            force_weight: 0.0,
            sloshing_weight: 1.0,
            volume_weight: 0.0,
            volume_cap: None,
            volume_cap_design: None,
            penalty: 10.0,
            baffle_force_cap: None,
        }
    }
}

/// A resolution.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Res {
    /// particle spacing (m)
    pub dx: f64,
    /// 2 or 3
    pub dim: usize,
}

/// A search file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SearchFile {
    /// name (default: file stem); results go to results/search-<name>/
    #[serde(default)]
    pub name: String,
    /// the base design (tank, fill, excitation, solver), relative to this file
    pub base: PathBuf,
    /// designs shown beside the best in the report and verified with it, relative to this file
    #[serde(default)]
    pub compare: Vec<PathBuf>,
    /// particle-swarm (default) or nelder-mead
    #[serde(default)]
    pub method: Method,
    /// number of candidate simulations (refused candidates and cache hits do not count)
    pub budget: usize,
    /// random seed of the swarm
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// swarm size; default 6
    #[serde(default = "default_swarm")]
    pub swarm_size: usize,
    /// particle swarm: candidates of the budget kept for a Nelder-Mead polish of the swarm's
    /// best design over its continuous variables (its integer variables held); default 0
    #[serde(default)]
    pub polish: usize,
    /// wall seconds after which a run is stopped and recorded as failed (the search goes on);
    /// default none (left out of the fingerprint when not set, so searches written before the
    /// key existed keep theirs)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_limit: Option<f64>,
    /// how many of the best candidates are re-run at the verification resolution; default 3
    #[serde(default = "default_top")]
    pub verify_top: usize,
    /// also verify the best candidate of this many other baffle counts (counts, as the
    /// verification builds them, not among the `verify_top` ones), in screening order, so the
    /// verification compares layouts and not only spacings of one; default 0. Left out of the
    /// fingerprint: it changes only which designs are verified, and the rows of a resumed
    /// search are keyed by design, so a finished search can be resumed to verify more
    #[serde(default, skip_serializing)]
    pub verify_other_counts: usize,
    /// particle swarm: start the first swarm from the comparison designs that lie in the space
    /// (the rest random); default false
    #[serde(default)]
    pub warm_start: bool,
    /// the search space
    pub space: Space,
    /// the objective
    #[serde(default)]
    pub objective: Objective,
    /// resolution of the screening runs
    pub screening: Res,
    /// resolution of the verification runs
    pub verification: Res,
}

fn default_seed() -> u64 {
    1
}
fn default_swarm() -> usize {
    6
}
fn default_top() -> usize {
    3
}

fn err(key: &str, msg: String) -> DesignError {
    DesignError::key(key, msg)
}

impl SearchFile {
    /// Read, parse and check a search file, and load its base and comparison designs.
    pub fn load(path: &Path) -> Result<(SearchFile, Design, Vec<Design>), DesignError> {
        let (mut s, base, compare) = Self::load_files(path)?;
        if let Some(p) = s.objective.volume_cap_design.clone() {
            let file = path.display().to_string();
            if s.objective.volume_cap.is_some() {
                return Err(err(
                    "objective.volume_cap_design",
                    "give volume_cap or volume_cap_design, not both".into(),
                )
                .in_file(&file));
            }
            let dir = path.parent().unwrap_or(Path::new("."));
            let mut d = Design::from_file(&dir.join(&p))?;
            // judged where the search judges every candidate's volume: at the verification
            // resolution, the geometry the verified design will have
            d.resolution.dx = s.verification.dx;
            d.resolution.dim = s.verification.dim;
            let g = realised(&d).map_err(|e| {
                err(
                    "objective.volume_cap_design",
                    format!(
                        "{} cannot be realised at the verification resolution: {}",
                        p.display(),
                        e.message
                    ),
                )
                .in_file(&file)
            })?;
            s.objective.volume_cap = Some(g.baffle_volume_m3 * (1.0 + 1e-9));
        }
        Ok((s, base, compare))
    }

    fn load_files(path: &Path) -> Result<(SearchFile, Design, Vec<Design>), DesignError> {
        let file = path.display().to_string();
        let mut s: SearchFile = crate::io::input::read_toml(path, "search")?;
        if s.name.is_empty() {
            s.name = crate::io::input::stem_or(path, "search");
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let base = Design::from_file(&dir.join(&s.base))?;
        let mut compare = Vec::new();
        for c in &s.compare {
            compare.push(Design::from_file(&dir.join(c))?);
        }
        s.validate(&base).map_err(|e| e.in_file(&file))?;
        Ok((s, base, compare))
    }

    /// Check the ranges before any evaluation.
    pub fn validate(&self, base: &Design) -> Result<(), DesignError> {
        self.validate_space(base)?;
        self.validate_settings()
    }

    /// The plate variables: a positive thickness, the spacing law's exponent, rows of holes, the
    /// mounts.
    fn validate_plates(&self) -> Result<(), DesignError> {
        let sp = &self.space;
        let t_min = sp.thickness.bounds().0;
        if t_min <= 0.0 {
            return Err(err(
                "space.thickness",
                format!("{} is not allowed: a positive thickness (m)", sp.thickness),
            ));
        }
        let (p_min, p_max) = sp.spacing.bounds();
        if p_min < 0.2 || p_max > 5.0 {
            return Err(err(
                "space.spacing",
                format!(
                    "{} is not allowed: the spacing exponent must lie in [0.2, 5]",
                    sp.spacing
                ),
            ));
        }
        if sp.hole_rows.bounds().0 < 1.0 {
            return Err(err(
                "space.hole_rows",
                format!("{} is not allowed: at least 1 row", sp.hole_rows),
            ));
        }
        if sp.mount.is_empty()
            || sp.mount.len() > 2
            || (sp.mount.len() == 2 && sp.mount[0] == sp.mount[1])
        {
            return Err(err(
                "space.mount",
                format!(
                    "{:?} is not allowed: give [\"floor\"], [\"lid\"] or [\"floor\", \"lid\"]",
                    sp.mount
                ),
            ));
        }
        Ok(())
    }

    /// The design space: ranges, integers, holes that fit, a thickness the resolutions resolve.
    fn validate_space(&self, base: &Design) -> Result<(), DesignError> {
        let sp = &self.space;
        let h = base.tank.height;
        for (key, r) in [
            ("space.count", sp.count),
            ("space.height", sp.height),
            ("space.thickness", sp.thickness),
            ("space.spacing", sp.spacing),
            ("space.holes", sp.holes),
            ("space.hole_rows", sp.hole_rows),
            ("space.hole_length", sp.hole_length),
            ("space.hole_height", sp.hole_height),
            ("space.hole_centre_height", sp.hole_centre_height),
        ] {
            let (a, b) = r.bounds();
            if !(a.is_finite() && b.is_finite()) || a < 0.0 {
                return Err(err(
                    key,
                    format!("{r} is not allowed: values must be finite and >= 0"),
                ));
            }
            if a > b {
                return Err(err(key, format!("[{a}, {b}] is not allowed: min > max")));
            }
        }
        for (key, r) in [
            ("space.count", sp.count),
            ("space.holes", sp.holes),
            ("space.hole_rows", sp.hole_rows),
        ] {
            let (a, b) = r.bounds();
            if a.fract() != 0.0 || b.fract() != 0.0 {
                return Err(err(
                    key,
                    format!("{r} is not allowed: an integer range is needed"),
                ));
            }
        }
        let (_, hmax) = sp.height.bounds();
        if hmax > 1.0 || sp.height.bounds().0 <= 0.0 {
            return Err(err(
                "space.height",
                format!(
                    "{} is not allowed: a fraction of the tank height in (0, 1]",
                    sp.height
                ),
            ));
        }
        if sp.holes.bounds().1 > 0.0 {
            for (key, r) in [
                ("space.hole_length", sp.hole_length),
                ("space.hole_height", sp.hole_height),
            ] {
                if r.bounds().1 <= 0.0 {
                    return Err(err(
                        key,
                        format!("missing (or 0): space.holes allows up to {} holes per baffle, so give the range (m)", sp.holes.bounds().1),
                    ));
                }
            }
        }
        let (hh_min, _) = sp.hole_height.bounds();
        if sp.holes.bounds().1 > 0.0 && hh_min > hmax * h {
            return Err(err(
                "space.hole_height",
                format!("the smallest hole ({hh_min} m) is taller than the tallest baffle ({} m): no candidate with holes is possible", hmax * h),
            ));
        }
        let (hl_min, _) = sp.hole_length.bounds();
        if sp.holes.bounds().1 > 0.0 && sp.holes.bounds().0.max(1.0) * hl_min > base.tank.width {
            return Err(err(
                "space.hole_length",
                format!(
                    "{} holes of at least {hl_min} m do not fit the tank width {} m",
                    sp.holes.bounds().0.max(1.0),
                    base.tank.width
                ),
            ));
        }
        self.validate_plates()?;
        let t_max = sp.thickness.bounds().1;
        if sp.count.bounds().1 > 0.0 {
            for (key, r) in [
                ("screening", self.screening),
                ("verification", self.verification),
            ] {
                // thinner candidates are repaired up to two layers; the thickest must resolve
                let layers = (t_max / r.dx + 1e-9).round();
                if r.dx > 0.0 && layers < 2.0 {
                    return Err(err(
                        "space.thickness",
                        format!(
                            "{} m snaps to {layers} particle layer(s) at the {key} dx = {} m: at least 2 are needed, so no baffle could be built (use a thickness >= {:.4} m or a smaller {key}.dx)",
                            t_max,
                            r.dx,
                            1.5 * r.dx
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Budget, resolutions, swarm and objective.
    fn validate_settings(&self) -> Result<(), DesignError> {
        if self.budget == 0 {
            return Err(err(
                "budget",
                "0 is not allowed: at least one candidate".into(),
            ));
        }
        for (key, r) in [
            ("screening", self.screening),
            ("verification", self.verification),
        ] {
            if !(r.dx > 0.0 && r.dx.is_finite()) {
                return Err(err(
                    &format!("{key}.dx"),
                    format!("{} is not allowed: a positive spacing (m)", r.dx),
                ));
            }
            if r.dim != 2 && r.dim != 3 {
                return Err(err(
                    &format!("{key}.dim"),
                    format!("{} is not allowed: 2 or 3", r.dim),
                ));
            }
        }
        if self.polish >= self.budget {
            return Err(err(
                "polish",
                format!(
                    "{} is not allowed: fewer than the budget ({}), which the swarm shares",
                    self.polish, self.budget
                ),
            ));
        }
        if let Some(t) = self.time_limit {
            if !(t.is_finite() && t > 0.0) {
                return Err(err(
                    "time_limit",
                    format!("{t} is not allowed: a positive number of seconds, or leave it out"),
                ));
            }
        }
        if self.swarm_size < 2 {
            return Err(err(
                "swarm_size",
                format!("{} is not allowed: at least 2", self.swarm_size),
            ));
        }
        let o = &self.objective;
        for (key, v) in [
            ("objective.peak_weight", o.peak_weight),
            ("objective.sloshing_weight", o.sloshing_weight),
            ("objective.volume_weight", o.volume_weight),
            ("objective.penalty", o.penalty),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(err(key, format!("{v} is not allowed: a number >= 0")));
            }
        }
        if let Some(c) = o.baffle_force_cap {
            if !(c.is_finite() && c > 0.0) {
                return Err(err(
                    "objective.baffle_force_cap",
                    format!("{c} is not allowed: a positive force (N), or leave it out for no cap"),
                ));
            }
        }
        if let Some(c) = o.volume_cap {
            if !(c.is_finite() && c > 0.0) {
                return Err(err(
                    "objective.volume_cap",
                    format!(
                        "{c} is not allowed: a positive volume (m^3), or leave it out for no cap"
                    ),
                ));
            }
        }
        Ok(())
    }
}
