//! Baffle design search (`sloshing-opt search`): argmin's derivative-free solvers over a
//! documented search space, with a cache keyed by the realised (snapped) geometry, atomic
//! append-and-resume of `evaluations.csv`, a Pareto front, verification of the top candidates at
//! a finer resolution, and a report. The search-file format is documented in
//! `docs/search-format.md`.
//!
//! Objective (the scalarisation, chosen by weights in the file):
//! J = w_peak (peak - rest)/(peak0 - rest0) + w_sloshing S/S0 + w_volume V/V1,
//! where peak, rest are H/L at the peak and at rest, S the integrated sloshing, index 0 the
//! no-baffle tank at the same resolution (so the no-baffle tank scores w_peak + w_sloshing), V the
//! baffle volume and V1 = thickness x H x W the volume of one solid full-height baffle. A
//! `volume_cap` refuses heavier candidates before they are run. Refused and failed candidates
//! score `penalty`.
//!
//! Integer variables: `particle-swarm` relaxes baffle count and holes per baffle to reals and
//! rounds them at evaluation; `nelder-mead` enumerates every (count, holes) pair in the ranges
//! and runs a Nelder-Mead search over the continuous variables inside each, with the budget split
//! evenly.

use crate::design::{Design, DesignError};
use crate::eval::{run_design, timeseries_csv, Progress, RunOptions, RunOutput, Sample};
use crate::generator::{generate, Realised};
use crate::io_util::write_atomic;
use crate::plot::{self, Series};
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A variable's range: a fixed value or `[min, max]`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Range {
    /// fixed value
    Fixed(f64),
    /// inclusive interval
    Span([f64; 2]),
}

impl Range {
    fn bounds(&self) -> (f64, f64) {
        match *self {
            Range::Fixed(v) => (v, v),
            Range::Span([a, b]) => (a, b),
        }
    }
    fn is_free(&self) -> bool {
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
    /// baffle height as a fraction of the tank height
    pub height: Range,
    /// holes per baffle (integer range; 0 allowed)
    pub holes: Range,
    /// hole length along y (m)
    pub hole_length: Range,
    /// hole height along z (m)
    pub hole_height: Range,
    /// hole centre height above the floor (m)
    pub hole_centre_height: Range,
    /// baffle thickness (m), fixed
    pub thickness: f64,
}

/// The scalarisation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Objective {
    /// weight of the peak H/L excess relative to the no-baffle tank; default 1
    pub peak_weight: f64,
    /// weight of the integrated sloshing relative to the no-baffle tank; default 1
    pub sloshing_weight: f64,
    /// weight of the baffle volume relative to one solid full-height baffle; default 0
    pub volume_weight: f64,
    /// candidates with more baffle volume (m^3) are refused before running; default none
    pub volume_cap: Option<f64>,
    /// alternatively: cap the volume at that of this design (path relative to the search file)
    /// realised at the screening resolution; default none
    pub volume_cap_design: Option<PathBuf>,
    /// objective of refused and failed candidates; default 10
    pub penalty: f64,
}

impl Default for Objective {
    fn default() -> Self {
        Objective {
            peak_weight: 1.0,
            sloshing_weight: 1.0,
            volume_weight: 0.0,
            volume_cap: None,
            volume_cap_design: None,
            penalty: 10.0,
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
    /// how many of the best candidates are re-run at the verification resolution; default 3
    #[serde(default = "default_top")]
    pub verify_top: usize,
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
            d.resolution.dx = s.screening.dx;
            d.resolution.dim = s.screening.dim;
            let g = realised(&d).map_err(|e| {
                err(
                    "objective.volume_cap_design",
                    format!(
                        "{} cannot be realised at the screening resolution: {}",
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
        let mut s: SearchFile = crate::design::read_toml(path, "search")?;
        if s.name.is_empty() {
            s.name = crate::design::stem_or(path, "search");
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
        let sp = &self.space;
        let h = base.tank.height;
        for (key, r) in [
            ("space.count", sp.count),
            ("space.height", sp.height),
            ("space.holes", sp.holes),
            ("space.hole_length", sp.hole_length),
            ("space.hole_height", sp.hole_height),
            ("space.hole_centre_height", sp.hole_centre_height),
        ] {
            let (a, b) = r.bounds();
            if !(a.is_finite() && b.is_finite()) || a < 0.0 {
                return Err(err(
                    key,
                    format!("{r:?} is not allowed: values must be finite and >= 0"),
                ));
            }
            if a > b {
                return Err(err(key, format!("[{a}, {b}] is not allowed: min > max")));
            }
        }
        for (key, r) in [("space.count", sp.count), ("space.holes", sp.holes)] {
            let (a, b) = r.bounds();
            if a.fract() != 0.0 || b.fract() != 0.0 {
                return Err(err(
                    key,
                    format!("{r:?} is not allowed: an integer range is needed"),
                ));
            }
        }
        let (_, hmax) = sp.height.bounds();
        if hmax > 1.0 || sp.height.bounds().0 <= 0.0 {
            return Err(err(
                "space.height",
                format!(
                    "{:?} is not allowed: a fraction of the tank height in (0, 1]",
                    sp.height
                ),
            ));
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
        if !(sp.thickness.is_finite() && sp.thickness > 0.0) {
            return Err(err(
                "space.thickness",
                format!("{} is not allowed: a positive thickness (m)", sp.thickness),
            ));
        }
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
        Ok(())
    }
}

/// The design variables of a candidate (integers already rounded).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Vars {
    /// baffle count
    pub count: usize,
    /// height fraction
    pub height: f64,
    /// holes per baffle
    pub holes: usize,
    /// hole length (m)
    pub hole_length: f64,
    /// hole height (m)
    pub hole_height: f64,
    /// hole centre height (m)
    pub hole_centre_height: f64,
}

/// One row of evaluations.csv.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// reference, candidate or verification
    pub role: String,
    /// design name
    pub design: String,
    /// variables
    pub vars: Vars,
    /// realised geometry (None when refused)
    pub geometry: Option<Realised>,
    /// baffle volume (m^3)
    pub baffle_volume_m3: f64,
    /// peak H/L
    pub peak_h_over_l: f64,
    /// tau of the peak
    pub peak_tau: f64,
    /// H/L at rest
    pub rest_h_over_l: f64,
    /// integrated sloshing
    pub integrated_sloshing: f64,
    /// objective
    pub objective: f64,
    /// ok, refused or failed
    pub status: String,
    /// refusal or failure message
    pub message: String,
    /// resolution
    pub dx: f64,
    /// dimension
    pub dim: usize,
    /// wall seconds of the run
    pub wall_seconds: f64,
    /// cache key (realised geometry + resolution)
    pub key: String,
}

const HEADER: &str = "index,role,design,count,height_fraction,holes,hole_length,hole_height,hole_centre_height,realised_count,realised_height,realised_thickness,realised_hole_length,realised_hole_height,realised_hole_centre_height,baffle_volume_m3,peak_h_over_l,peak_tau,rest_h_over_l,integrated_sloshing,objective,status,message,dx,dim,wall_seconds,key,geometry";

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// Split one CSV line into fields (double-quoted fields may hold commas and doubled quotes).
pub fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut inq = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if inq && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => inq = !inq,
            ',' if !inq => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

impl Row {
    fn csv(&self, index: usize) -> String {
        let g = self.geometry.as_ref();
        let gv = |f: fn(&Realised) -> f64| g.map(f).map(|v| v.to_string()).unwrap_or_default();
        let v = &self.vars;
        [
            index.to_string(),
            self.role.clone(),
            quote(&self.design),
            v.count.to_string(),
            v.height.to_string(),
            v.holes.to_string(),
            v.hole_length.to_string(),
            v.hole_height.to_string(),
            v.hole_centre_height.to_string(),
            g.map(|g| g.baffle_x.len().to_string()).unwrap_or_default(),
            gv(|g| g.baffle_height),
            gv(|g| g.baffle_thickness),
            gv(|g| g.hole_length),
            gv(|g| g.hole_height),
            gv(|g| g.hole_centre_height),
            self.baffle_volume_m3.to_string(),
            self.peak_h_over_l.to_string(),
            self.peak_tau.to_string(),
            self.rest_h_over_l.to_string(),
            self.integrated_sloshing.to_string(),
            self.objective.to_string(),
            self.status.clone(),
            quote(&self.message),
            self.dx.to_string(),
            self.dim.to_string(),
            self.wall_seconds.to_string(),
            quote(&self.key),
            quote(
                &g.and_then(|g| serde_json::to_string(g).ok())
                    .unwrap_or_default(),
            ),
        ]
        .join(",")
    }

    fn parse(line: &str) -> Option<Row> {
        let f = split_csv(line);
        if f.len() != HEADER.split(',').count() {
            return None;
        }
        let num = |i: usize| f[i].parse::<f64>().ok();
        let vars = Vars {
            count: f[3].parse().ok()?,
            height: num(4)?,
            holes: f[5].parse().ok()?,
            hole_length: num(6)?,
            hole_height: num(7)?,
            hole_centre_height: num(8)?,
        };
        Some(Row {
            role: f[1].clone(),
            design: f[2].clone(),
            vars,
            geometry: serde_json::from_str(&f[27]).ok(),
            baffle_volume_m3: num(15)?,
            peak_h_over_l: num(16)?,
            peak_tau: num(17)?,
            rest_h_over_l: num(18)?,
            integrated_sloshing: num(19)?,
            objective: num(20)?,
            status: f[21].clone(),
            message: f[22].clone(),
            dx: num(23)?,
            dim: f[24].parse().ok()?,
            wall_seconds: num(25)?,
            key: f[26].clone(),
        })
    }
}

/// Read the rows of an evaluations.csv (for --resume). A torn last line (a kill during a write
/// cannot produce one, since the file is replaced atomically, but a hand edit could) is an error.
pub fn read_rows(path: &Path) -> Result<Vec<Row>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        rows.push(Row::parse(line).ok_or_else(|| {
            format!(
                "{}: line {}: not a row of evaluations.csv",
                path.display(),
                n + 1
            )
        })?);
    }
    Ok(rows)
}

/// Build the candidate design of `vars` from the base design at a resolution.
pub fn candidate_design(base: &Design, space: &Space, vars: &Vars, res: Res, name: &str) -> Design {
    let mut d = base.clone();
    d.name = name.into();
    d.resolution.dx = res.dx;
    d.resolution.dim = res.dim;
    d.baffles = crate::design::Baffles {
        count: vars.count,
        positions: Vec::new(),
        height: vars.height * base.tank.height,
        thickness: space.thickness,
        holes: if vars.count > 0 { vars.holes } else { 0 },
        hole_length: vars.hole_length,
        hole_height: vars.hole_height,
        hole_centre_height: vars.hole_centre_height,
    };
    d
}

fn vars_of(d: &Design) -> Vars {
    let b = &d.baffles;
    Vars {
        count: b.count,
        height: b.height / d.tank.height,
        holes: b.holes,
        hole_length: b.hole_length,
        hole_height: b.hole_height,
        hole_centre_height: b.hole_centre_height,
    }
}

fn realised(d: &Design) -> Result<Realised, DesignError> {
    d.validate()?;
    match d.resolution.dim {
        2 => generate::<2>(d).map(|s| s.realised),
        _ => generate::<3>(d).map(|s| s.realised),
    }
}

fn geometry_key(d: &Design, g: &Realised) -> String {
    // the realised geometry fixes the particles; the rest of the design is shared by a search
    format!(
        "{}d dx={} n={} x={:?} h={} t={} holes={} hl={} hh={} hc={}",
        d.resolution.dim,
        d.resolution.dx,
        g.baffle_x.len(),
        g.baffle_x,
        g.baffle_height,
        g.baffle_thickness,
        // in 2D the holes are one slot: its realised height and centre fix the particles
        if g.dim == 3 {
            g.holes
        } else {
            usize::from(g.hole_height > 0.0)
        },
        g.hole_length,
        g.hole_height,
        g.hole_centre_height
    )
}

/// Why the optimiser stopped calling.
#[derive(Debug, thiserror::Error)]
#[error("evaluation budget exhausted")]
struct BudgetExhausted;

/// The evaluator: cache, rows, files, progress.
pub struct Evaluator<'a> {
    search: &'a SearchFile,
    base: &'a Design,
    out_dir: PathBuf,
    rows: Vec<Row>,
    cache: HashMap<String, usize>,
    /// candidate simulations run or reused from a previous session, per the budget
    pub candidates_done: usize,
    reference: Option<(f64, f64)>,
    bar: Option<ProgressBar>,
    quiet: bool,
    started: Instant,
    calls: usize,
    counted: std::collections::HashSet<usize>,
    /// candidate simulations allowed so far (the Nelder-Mead enumeration gives each integer
    /// combination its share)
    limit: usize,
}

impl<'a> Evaluator<'a> {
    fn new(
        search: &'a SearchFile,
        base: &'a Design,
        out_dir: &Path,
        previous: Vec<Row>,
        quiet: bool,
    ) -> Self {
        let mut cache = HashMap::new();
        for (i, r) in previous.iter().enumerate() {
            cache.insert(format!("{}|{}", r.role_class(), r.key), i);
        }
        let bar = if !quiet && std::io::stderr().is_terminal() {
            let b = ProgressBar::new(search.budget as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} candidates, ETA {eta} {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            Some(b)
        } else {
            None
        };
        Evaluator {
            search,
            base,
            out_dir: out_dir.to_path_buf(),
            rows: previous,
            cache,
            candidates_done: 0,
            reference: None,
            bar,
            quiet,
            started: Instant::now(),
            calls: 0,
            counted: Default::default(),
            limit: search.budget,
        }
    }

    fn objective(&self, peak: f64, rest: f64, sloshing: f64, volume: f64) -> f64 {
        let o = &self.search.objective;
        let (p0, s0) = self.reference.unwrap_or((1.0, 1.0));
        let v1 = self.search.space.thickness * self.base.tank.height * self.base.tank.width;
        o.peak_weight * (peak - rest) / p0
            + o.sloshing_weight * sloshing / s0
            + o.volume_weight * volume / v1
    }

    /// Recompute the objective of the ok rows selected by `pick` with the current reference.
    fn recompute_objectives(&mut self, pick: impl Fn(&Row) -> bool) {
        for i in 0..self.rows.len() {
            let r = &self.rows[i];
            if r.status == "ok" && pick(r) {
                let o = self.objective(
                    r.peak_h_over_l,
                    r.rest_h_over_l,
                    r.integrated_sloshing,
                    r.baffle_volume_m3,
                );
                self.rows[i].objective = o;
            }
        }
    }

    fn write_csv(&self) -> Result<(), String> {
        let mut s = String::from(HEADER);
        s.push('\n');
        for (i, r) in self.rows.iter().enumerate() {
            s.push_str(&r.csv(i));
            s.push('\n');
        }
        let p = self.out_dir.join("evaluations.csv");
        write_atomic(&p, s.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))
    }

    /// Evaluate one design (role: reference, candidate or verification); returns the row index.
    /// Candidates beyond the budget return Err(BudgetExhausted).
    fn eval(
        &mut self,
        design: Design,
        role: &str,
        capture: bool,
    ) -> Result<(usize, Option<RunOutput>), EvalStop> {
        self.calls += 1;
        let vars = vars_of(&design);
        let class = if role == "verification" {
            "verification"
        } else {
            "screening"
        };
        let geom = realised(&design);
        let key = match &geom {
            Ok(g) => geometry_key(&design, g),
            Err(_) => format!(
                "refused {:?} {}d dx={}",
                vars, design.resolution.dim, design.resolution.dx
            ),
        };
        let ckey = format!("{class}|{key}");
        if let Some(&i) = self.cache.get(&ckey) {
            // a candidate found in evaluations.csv of an interrupted run counts toward the budget
            // as it did in that run, so a resumed search takes the same path
            if self.rows[i].role == "candidate"
                && self.rows[i].status != "refused"
                && self.counted.insert(i)
            {
                self.candidates_done += 1;
            }
            if !(capture && self.rows[i].status == "ok") {
                return Ok((i, None));
            }
        }
        let mut row = Row {
            role: role.into(),
            design: design.name.clone(),
            vars,
            geometry: geom.as_ref().ok().cloned(),
            baffle_volume_m3: geom.as_ref().map(|g| g.baffle_volume_m3).unwrap_or(0.0),
            peak_h_over_l: f64::NAN,
            peak_tau: f64::NAN,
            rest_h_over_l: f64::NAN,
            integrated_sloshing: f64::NAN,
            objective: self.search.objective.penalty,
            status: "refused".into(),
            message: String::new(),
            dx: design.resolution.dx,
            dim: design.resolution.dim,
            wall_seconds: 0.0,
            key: key.clone(),
        };
        let mut output = None;
        match &geom {
            Err(e) => row.message = e.message.clone(),
            Ok(g)
                if role == "candidate"
                    && self
                        .search
                        .objective
                        .volume_cap
                        .is_some_and(|c| g.baffle_volume_m3 > c) =>
            {
                row.message = format!(
                    "baffle volume {:.3e} m^3 exceeds objective.volume_cap {:.3e} m^3",
                    g.baffle_volume_m3,
                    self.search.objective.volume_cap.unwrap_or(0.0)
                );
            }
            Ok(_) => {
                if role == "candidate" && self.candidates_done >= self.limit.min(self.search.budget)
                {
                    return Err(EvalStop::Budget);
                }
                let opts = RunOptions {
                    capture_peak: capture,
                    progress: Progress::Quiet,
                    ..RunOptions::default()
                };
                let out = run_design(&design, &opts).map_err(|e| EvalStop::Error(e.to_string()))?;
                let m = &out.metrics;
                row.peak_h_over_l = m.peak_h_over_l;
                row.peak_tau = m.peak_tau;
                row.rest_h_over_l = m.rest_h_over_l;
                row.integrated_sloshing = m.integrated_sloshing;
                row.wall_seconds = m.wall_seconds;
                if let Some(f) = &m.failure {
                    row.status = "failed".into();
                    row.message = f.clone();
                } else {
                    row.status = "ok".into();
                    row.objective = self.objective(
                        m.peak_h_over_l,
                        m.rest_h_over_l,
                        m.integrated_sloshing,
                        m.baffle_volume_m3,
                    );
                }
                output = Some(out);
            }
        }
        if let Some(&i) = self.cache.get(&ckey) {
            // re-run only to capture the peak snapshot: keep the recorded row
            return Ok((i, output));
        }
        let idx = self.rows.len();
        if role == "candidate" && row.status != "refused" {
            self.candidates_done += 1;
            self.counted.insert(idx);
        }
        if let Some(out) = &output {
            let dir = self.out_dir.join("runs");
            std::fs::create_dir_all(&dir)
                .map_err(|e| EvalStop::Error(format!("{}: {e}", dir.display())))?;
            let p = dir.join(format!("{idx:04}.csv"));
            write_atomic(&p, timeseries_csv(&out.samples).as_bytes())
                .map_err(|e| EvalStop::Error(format!("{}: {e}", p.display())))?;
        }
        self.rows.push(row);
        self.cache.insert(ckey, idx);
        self.write_csv().map_err(EvalStop::Error)?;
        if self.reference.is_some() {
            self.report_progress(idx);
        }
        Ok((idx, output))
    }

    fn report_progress(&self, idx: usize) {
        let r = &self.rows[idx];
        let best = self
            .best(|r| r.role == "candidate")
            .map(|i| self.rows[i].objective);
        let msg = format!(
            "best objective {}",
            best.map(|b| format!("{b:.4}"))
                .unwrap_or_else(|| "-".into())
        );
        if let Some(b) = &self.bar {
            b.set_position(self.candidates_done as u64);
            b.set_message(msg);
        } else if !self.quiet {
            let el = self.started.elapsed().as_secs_f64();
            let done = self.candidates_done.max(1) as f64;
            let eta = el / done * (self.search.budget as f64 - done).max(0.0);
            eprintln!(
                "[{}/{}] {} {} {}: objective {:.4} ({}), {}, ETA {:.0} s",
                self.candidates_done,
                self.search.budget,
                r.role,
                idx,
                r.design,
                r.objective,
                r.status,
                msg,
                eta
            );
        }
    }

    fn best(&self, pred: impl Fn(&Row) -> bool) -> Option<usize> {
        (0..self.rows.len())
            .filter(|&i| pred(&self.rows[i]) && self.rows[i].status == "ok")
            .min_by(|&a, &b| self.rows[a].objective.total_cmp(&self.rows[b].objective))
    }
}

impl Row {
    fn role_class(&self) -> &'static str {
        if self.role == "verification" {
            "verification"
        } else {
            "screening"
        }
    }
}

enum EvalStop {
    Budget,
    Error(String),
}

/// Cost function wrapper for argmin: maps a point of the free variables to Vars and evaluates.
struct Problem<'e, 'a> {
    ev: &'e RefCell<Evaluator<'a>>,
    /// which of the six variables are free, in order
    free: Vec<usize>,
    /// the full variable vector with fixed values filled in
    template: [f64; 6],
    /// (lo, hi) of each of the six variables
    bounds: [(f64, f64); 6],
    error: &'e RefCell<Option<String>>,
}

impl Problem<'_, '_> {
    fn vars(&self, x: &[f64]) -> Vars {
        let mut v = self.template;
        for (k, &i) in self.free.iter().enumerate() {
            v[i] = x[k].clamp(self.bounds[i].0, self.bounds[i].1);
        }
        Vars {
            count: v[0].round() as usize,
            height: v[1],
            holes: v[2].round() as usize,
            hole_length: v[3],
            hole_height: v[4],
            hole_centre_height: v[5],
        }
    }
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let vars = self.vars(x);
        let mut ev = self.ev.borrow_mut();
        if ev.calls > 20 * ev.search.budget + 100 {
            return Err(BudgetExhausted.into());
        }
        let name = format!("candidate-{}", ev.rows.len());
        let d = candidate_design(ev.base, &ev.search.space, &vars, ev.search.screening, &name);
        match ev.eval(d, "candidate", false) {
            Ok((i, _)) => Ok(ev.rows[i].objective),
            Err(EvalStop::Budget) => Err(BudgetExhausted.into()),
            Err(EvalStop::Error(e)) => {
                *self.error.borrow_mut() = Some(e.clone());
                Err(argmin::core::Error::msg(e))
            }
        }
    }
}

/// Options of `search`.
#[derive(Clone, Debug, Default)]
pub struct SearchOptions {
    /// output folder
    pub out_dir: PathBuf,
    /// continue from evaluations.csv
    pub resume: bool,
    /// no progress output
    pub quiet: bool,
}

/// What a search produced.
#[derive(Clone, Debug)]
pub struct SearchResult {
    /// every row of evaluations.csv
    pub rows: Vec<Row>,
    /// index of the best candidate (screening)
    pub best: Option<usize>,
    /// whether the verification kept the order of the top candidates
    pub order_held: Option<bool>,
}

/// Run a search. Writes evaluations.csv (after every evaluation), pareto.csv, best.toml,
/// best.vtk, report.md and its SVG figures into `opts.out_dir`.
pub fn run_search(path: &Path, opts: &SearchOptions) -> Result<SearchResult, SearchError> {
    let (search, base, compare) = SearchFile::load(path)?;
    let out = &opts.out_dir;
    let csv = out.join("evaluations.csv");
    let previous = if opts.resume && csv.exists() {
        read_rows(&csv).map_err(SearchError::Io)?
    } else {
        if csv.exists() {
            return Err(SearchError::Io(format!(
                "{} already exists: pass --resume to continue that search, or choose another --out",
                csv.display()
            )));
        }
        Vec::new()
    };
    std::fs::create_dir_all(out).map_err(|e| SearchError::Io(format!("{}: {e}", out.display())))?;
    let ev = RefCell::new(Evaluator::new(&search, &base, out, previous, opts.quiet));
    let error = RefCell::new(None);
    let stop = |e: EvalStop| match e {
        EvalStop::Budget => SearchError::Io("budget exhausted by references".into()),
        EvalStop::Error(s) => SearchError::Io(s),
    };

    // references at the screening resolution: the no-baffle tank first (it normalises the
    // objective), then the comparison designs
    let sres = search.screening;
    let mut nobaffle = base.clone();
    nobaffle.baffles = Default::default();
    nobaffle.name = format!("{}-no-baffle", base.name);
    nobaffle.resolution.dx = sres.dx;
    nobaffle.resolution.dim = sres.dim;
    let (i0, _) = ev
        .borrow_mut()
        .eval(nobaffle.clone(), "reference", false)
        .map_err(stop)?;
    {
        let mut e = ev.borrow_mut();
        let r = e.rows[i0].clone();
        if r.status != "ok" {
            return Err(SearchError::Io(format!(
                "the no-baffle reference did not run: {}",
                r.message
            )));
        }
        let p0 = (r.peak_h_over_l - r.rest_h_over_l).max(1e-12);
        let s0 = r.integrated_sloshing.max(1e-12);
        e.reference = Some((p0, s0));
        let obj = e.objective(r.peak_h_over_l, r.rest_h_over_l, r.integrated_sloshing, 0.0);
        e.rows[i0].objective = obj;
    }
    let mut compare_rows = Vec::new();
    for c in &compare {
        let mut d = c.clone();
        d.resolution.dx = sres.dx;
        d.resolution.dim = sres.dim;
        d.excitation = base.excitation.clone();
        let (i, _) = ev.borrow_mut().eval(d, "reference", false).map_err(stop)?;
        compare_rows.push(i);
    }
    // objectives of rows loaded on resume are recomputed consistently (same numbers)
    ev.borrow_mut()
        .recompute_objectives(|r| r.role != "verification");

    // the optimiser
    let sp = &search.space;
    let ranges = [
        sp.count,
        sp.height,
        sp.holes,
        sp.hole_length,
        sp.hole_height,
        sp.hole_centre_height,
    ];
    let bounds: [(f64, f64); 6] = std::array::from_fn(|i| ranges[i].bounds());
    let template: [f64; 6] = std::array::from_fn(|i| 0.5 * (bounds[i].0 + bounds[i].1));
    match search.method {
        Method::ParticleSwarm => {
            let free: Vec<usize> = (0..6).filter(|&i| ranges[i].is_free()).collect();
            if free.is_empty() {
                let prob = Problem {
                    ev: &ev,
                    free,
                    template,
                    bounds,
                    error: &error,
                };
                let _ = prob.cost(&Vec::new());
            } else {
                // integers are relaxed to [min - 0.5, max + 0.5] so rounding gives each value an
                // equal share of the box
                let mut b = bounds;
                b[0] = (b[0].0 - 0.49, b[0].1 + 0.49);
                b[2] = (b[2].0 - 0.49, b[2].1 + 0.49);
                let lo: Vec<f64> = free.iter().map(|&i| b[i].0).collect();
                let hi: Vec<f64> = free.iter().map(|&i| b[i].1).collect();
                let prob = Problem {
                    ev: &ev,
                    free,
                    template,
                    bounds: b,
                    error: &error,
                };
                let mut rng =
                    <rand09::rngs::StdRng as rand09::SeedableRng>::seed_from_u64(search.seed);
                let iters = (search.budget / search.swarm_size + 2) as u64 * 4;
                // warm start: the comparison designs that lie in the space join the first swarm
                // (the incumbent designs an engineer starts from); the rest is drawn at random as
                // argmin does (positions uniform in the box, velocities in +-(max - min))
                let population = if search.warm_start {
                    use rand09::Rng;
                    let mut starts: Vec<Vec<f64>> = compare
                        .iter()
                        .filter_map(|c| {
                            let v = vars_of(c);
                            let full = [
                                v.count as f64,
                                v.height,
                                v.holes as f64,
                                v.hole_length,
                                v.hole_height,
                                v.hole_centre_height,
                            ];
                            let x: Vec<f64> = prob.free.iter().map(|&i| full[i]).collect();
                            let inside = prob
                                .free
                                .iter()
                                .zip(&x)
                                .all(|(&i, &xi)| xi >= b[i].0 && xi <= b[i].1)
                                && (0..6).all(|i| {
                                    prob.free.contains(&i)
                                        || (full[i] - template[i]).abs() < 1e-12
                                        || i >= 3 && v.holes == 0
                                });
                            (inside && (c.baffles.thickness - sp.thickness).abs() < 1e-12)
                                .then_some(x)
                        })
                        .take(search.swarm_size)
                        .collect();
                    while starts.len() < search.swarm_size {
                        starts.push(
                            lo.iter()
                                .zip(&hi)
                                .map(|(a, z)| rng.random_range(*a..*z))
                                .collect(),
                        );
                    }
                    let mut pop = Vec::new();
                    for x in starts {
                        let vel: Vec<f64> = lo
                            .iter()
                            .zip(&hi)
                            .map(|(a, z)| rng.random_range(-(z - a)..(z - a)))
                            .collect();
                        match prob.cost(&x) {
                            Ok(c) => {
                                pop.push(argmin::solver::particleswarm::Particle::new(x, c, vel))
                            }
                            Err(_) => break,
                        }
                    }
                    (pop.len() == search.swarm_size).then_some(pop)
                } else {
                    None
                };
                let solver =
                    ParticleSwarm::new((lo, hi), search.swarm_size).with_rng_generator(rng);
                let _ = Executor::new(prob, solver)
                    .configure(|s| match population {
                        Some(p) => s.population(p).max_iters(iters),
                        None => s.max_iters(iters),
                    })
                    .run();
            }
        }
        Method::NelderMead => {
            let (c0, c1) = (bounds[0].0 as usize, bounds[0].1 as usize);
            let (h0, h1) = (bounds[2].0 as usize, bounds[2].1 as usize);
            let mut combos = Vec::new();
            for c in c0..=c1 {
                if c == 0 {
                    combos.push((0, 0));
                    continue;
                }
                for h in h0..=h1 {
                    combos.push((c, h));
                }
            }
            let share = (search.budget / combos.len().max(1)).max(1);
            let n_combos = combos.len();
            for (k, (c, h)) in combos.into_iter().enumerate() {
                // each combination may spend up to its share; the last one takes what is left
                ev.borrow_mut().limit = if k + 1 == n_combos {
                    search.budget
                } else {
                    share * (k + 1)
                };
                let mut t = template;
                t[0] = c as f64;
                t[2] = h as f64;
                let free: Vec<usize> = [1usize, 3, 4, 5]
                    .into_iter()
                    .filter(|&i| ranges[i].is_free() && c > 0 && (i == 1 || h > 0))
                    .collect();
                if free.is_empty() {
                    let prob = Problem {
                        ev: &ev,
                        free,
                        template: t,
                        bounds,
                        error: &error,
                    };
                    let _ = prob.cost(&Vec::new());
                    continue;
                }
                let centre: Vec<f64> = free.iter().map(|&i| t[i]).collect();
                let mut simplex = vec![centre.clone()];
                for (k, &i) in free.iter().enumerate() {
                    let mut p = centre.clone();
                    p[k] += 0.25 * (bounds[i].1 - bounds[i].0);
                    simplex.push(p);
                }
                let prob = Problem {
                    ev: &ev,
                    free,
                    template: t,
                    bounds,
                    error: &error,
                };
                let solver = NelderMead::new(simplex);
                let iters = (share * 2) as u64;
                let _ = Executor::new(prob, solver)
                    .configure(|s| s.max_iters(iters))
                    .run();
                if ev.borrow().candidates_done >= search.budget {
                    break;
                }
            }
        }
    }
    if let Some(e) = error.borrow().clone() {
        return Err(SearchError::Io(e));
    }
    let mut ev = ev.into_inner();
    if let Some(b) = &ev.bar {
        b.finish_and_clear();
    }

    // verification at the finer resolution: the top candidates, the no-baffle tank and the
    // comparison designs
    let mut ranked: Vec<usize> = (0..ev.rows.len())
        .filter(|&i| ev.rows[i].role == "candidate" && ev.rows[i].status == "ok")
        .collect();
    ranked.sort_by(|&a, &b| ev.rows[a].objective.total_cmp(&ev.rows[b].objective));
    let best = ranked.first().copied();
    let vres = search.verification;
    let mut nb_v = nobaffle.clone();
    nb_v.resolution.dx = vres.dx;
    nb_v.resolution.dim = vres.dim;
    let screening_ref = ev.reference;
    ev.reference = None; // its objective is computed once the verification reference is known
    let (iv0, _) = ev.eval(nb_v, "verification", false).map_err(stop)?;
    let (p0v, s0v) = {
        let r = &ev.rows[iv0];
        (
            (r.peak_h_over_l - r.rest_h_over_l).max(1e-12),
            r.integrated_sloshing.max(1e-12),
        )
    };
    ev.reference = Some((p0v, s0v));
    let mut verified = Vec::new();
    let mut best_vtk = None;
    for (rank, &i) in ranked.iter().take(search.verify_top).enumerate() {
        let vars = ev.rows[i].vars;
        let d = candidate_design(
            &base,
            sp,
            &vars,
            vres,
            &format!("verify-{}", ev.rows[i].design),
        );
        let (iv, out) = ev.eval(d, "verification", rank == 0).map_err(stop)?;
        if rank == 0 {
            best_vtk = out.and_then(|o| o.peak_snapshot);
        }
        verified.push((i, iv));
    }
    let mut compare_verified = Vec::new();
    for (k, c) in compare.iter().enumerate() {
        let mut d = c.clone();
        d.resolution.dx = vres.dx;
        d.resolution.dim = vres.dim;
        d.excitation = base.excitation.clone();
        let (iv, _) = ev.eval(d, "verification", false).map_err(stop)?;
        compare_verified.push((compare_rows[k], iv));
    }
    ev.recompute_objectives(|r| r.role == "verification");
    ev.reference = screening_ref;
    ev.write_csv().map_err(SearchError::Io)?;
    let order_held = if verified.len() >= 2 {
        let vobj: Vec<f64> = verified
            .iter()
            .map(|&(_, iv)| ev.rows[iv].objective)
            .collect();
        Some(vobj.windows(2).all(|w| w[0] <= w[1]))
    } else {
        None
    };

    // Pareto front, best design, export, report
    let pareto = pareto_front(&ev.rows);
    write_pareto(out, &ev.rows, &pareto).map_err(SearchError::Io)?;
    if let Some(b) = best {
        let vars = ev.rows[b].vars;
        let mut d = candidate_design(&base, sp, &vars, vres, &format!("{}-best", search.name));
        d.description = format!(
            "best design of search {} (screening objective {:.4} at dx = {} m, {}D); resolution set to the verification dx",
            search.name, ev.rows[b].objective, sres.dx, sres.dim
        );
        let text = toml::to_string(&d).map_err(|e| SearchError::Io(e.to_string()))?;
        let p = out.join("best.toml");
        write_atomic(&p, text.as_bytes())
            .map_err(|e| SearchError::Io(format!("{}: {e}", p.display())))?;
        if let Some(v) = best_vtk {
            crate::vtk_output::write_legacy(v, &out.join("best.vtk"), false)
                .map_err(|e| SearchError::Io(e.to_string()))?;
        }
    }
    write_report(
        out,
        &search,
        &ev.rows,
        i0,
        &compare_rows,
        best,
        &ranked,
        &verified,
        &compare_verified,
        order_held,
        &pareto,
    )
    .map_err(SearchError::Io)?;
    Ok(SearchResult {
        rows: ev.rows,
        best,
        order_held,
    })
}

/// Errors of a search.
#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    /// bad search file or design
    #[error(transparent)]
    Input(#[from] DesignError),
    /// a run or a file failed
    #[error("{0}")]
    Io(String),
}

/// Indices of the non-dominated screening rows (candidates and references, status ok) in
/// (integrated sloshing, peak H/L, baffle volume), all minimised.
pub fn pareto_front(rows: &[Row]) -> Vec<usize> {
    let pts: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].status == "ok" && rows[i].role != "verification")
        .collect();
    let f = |i: usize| {
        [
            rows[i].integrated_sloshing,
            rows[i].peak_h_over_l,
            rows[i].baffle_volume_m3,
        ]
    };
    pts.iter()
        .copied()
        .filter(|&i| {
            !pts.iter().any(|&j| {
                let (a, b) = (f(j), f(i));
                j != i
                    && a.iter().zip(&b).all(|(x, y)| x <= y)
                    && a.iter().zip(&b).any(|(x, y)| x < y)
            })
        })
        .collect()
}

fn write_pareto(out: &Path, rows: &[Row], pareto: &[usize]) -> Result<(), String> {
    let mut s = String::from(HEADER);
    s.push('\n');
    for &i in pareto {
        s.push_str(&rows[i].csv(i));
        s.push('\n');
    }
    let p = out.join("pareto.csv");
    write_atomic(&p, s.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))
}

fn load_series(out: &Path, idx: usize) -> Vec<Sample> {
    let p = out.join("runs").join(format!("{idx:04}.csv"));
    let Ok(text) = std::fs::read_to_string(p) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            (f.len() >= 9).then(|| Sample {
                t: f[0],
                tau: f[1],
                h_over_l: f[2],
                h_left: f[3],
                h_right: f[4],
                volume_drift: f[5],
                kinetic_energy: f[6],
                dt: f[7],
                max_speed: f[8],
            })
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn write_report(
    out: &Path,
    search: &SearchFile,
    rows: &[Row],
    nobaffle: usize,
    compare: &[usize],
    best: Option<usize>,
    ranked: &[usize],
    verified: &[(usize, usize)],
    compare_verified: &[(usize, usize)],
    order_held: Option<bool>,
    pareto: &[usize],
) -> Result<(), String> {
    // figure 1: H/L against tau
    let mut series = Vec::new();
    let mut shown: Vec<(String, usize)> = vec![("no baffle".into(), nobaffle)];
    for &c in compare {
        shown.push((rows[c].design.clone(), c));
    }
    if let Some(b) = best {
        shown.push((format!("best ({})", rows[b].design), b));
    }
    for (k, (label, i)) in shown.iter().enumerate() {
        let s = load_series(out, *i);
        series.push(Series {
            label: label.clone(),
            points: s.iter().map(|x| (x.tau, x.h_over_l)).collect(),
            markers: false,
            colour: plot::colour(k),
        });
    }
    let svg = plot::chart(
        &format!(
            "H/L at the wall, {}D dx = {} m",
            search.screening.dim, search.screening.dx
        ),
        "tau = t sqrt(a/L) (-)",
        "H/L = h_right / L (-)",
        &series,
    );
    let p = out.join("hl_curves.svg");
    write_atomic(&p, svg.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    // figure 2: the Pareto front (integrated sloshing against volume)
    let ok: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].status == "ok" && rows[i].role != "verification")
        .collect();
    let svg = plot::chart(
        "Candidates and Pareto front",
        "baffle volume (m^3)",
        "integrated sloshing (-)",
        &[
            Series {
                label: "evaluated".into(),
                points: ok
                    .iter()
                    .map(|&i| (rows[i].baffle_volume_m3, rows[i].integrated_sloshing))
                    .collect(),
                markers: true,
                colour: plot::colour(0),
            },
            Series {
                label: "Pareto front".into(),
                points: pareto
                    .iter()
                    .map(|&i| (rows[i].baffle_volume_m3, rows[i].integrated_sloshing))
                    .collect(),
                markers: true,
                colour: plot::colour(1),
            },
        ],
    );
    let p = out.join("pareto.svg");
    write_atomic(&p, svg.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;

    let mut s = String::new();
    use std::fmt::Write;
    let _ = writeln!(s, "# Search `{}`\n", search.name);
    let _ = writeln!(
        s,
        "Method {:?}, budget {} candidates, seed {}, screening {}D dx = {} m, verification {}D dx = {} m. Reproduce with `sloshing-opt search <file>`.\n",
        search.method, search.budget, search.seed, search.screening.dim, search.screening.dx, search.verification.dim, search.verification.dx
    );
    let o = &search.objective;
    let _ = writeln!(
        s,
        "Objective J = {} (peak - rest)/(peak0 - rest0) + {} S/S0 + {} V/V1 (no-baffle tank: J = {:.3}); volume cap {}; refused and failed candidates score {}.\n",
        o.peak_weight,
        o.sloshing_weight,
        o.volume_weight,
        rows[nobaffle].objective,
        o.volume_cap.map(|c| format!("{c:.3e} m^3")).unwrap_or_else(|| "none".into()),
        o.penalty
    );
    let n_ref = rows
        .iter()
        .filter(|r| r.role == "candidate" && r.status == "refused")
        .count();
    let n_fail = rows
        .iter()
        .filter(|r| r.role == "candidate" && r.status == "failed")
        .count();
    let _ = writeln!(
        s,
        "{} candidates ran ({} failed), {} were refused by the generator or the volume cap.\n",
        ranked.len() + n_fail,
        n_fail,
        n_ref
    );
    let _ = writeln!(
        s,
        "![H/L curves](hl_curves.svg)\n\n![Pareto front](pareto.svg)\n"
    );
    let _ = writeln!(s, "## Ranked candidates (screening)\n");
    let _ = writeln!(s, "| rank | row | count | height (m) | holes | holes: l x h @ z (mm) | volume (m^3) | peak H/L | tau | integrated | J |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    let line = |s: &mut String, rank: String, i: usize| {
        let r = &rows[i];
        let g = r.geometry.as_ref();
        let _ = writeln!(
            s,
            "| {rank} | {i} {} | {} | {} | {} | {} | {:.3e} | {:.4} | {:.3} | {:.4} | {:.4} |",
            r.design,
            r.vars.count,
            g.map(|g| format!("{:.4}", g.baffle_height))
                .unwrap_or_else(|| format!("{:.4}", r.vars.height)),
            r.vars.holes,
            g.filter(|g| g.holes > 0)
                .map(|g| {
                    if g.dim == 3 {
                        format!(
                            "{:.1} x {:.1} @ {:.1}",
                            1e3 * g.hole_length,
                            1e3 * g.hole_height,
                            1e3 * g.hole_centre_height
                        )
                    } else {
                        format!(
                            "2D slot {:.1} @ {:.1}",
                            1e3 * g.hole_height,
                            1e3 * g.hole_centre_height
                        )
                    }
                })
                .unwrap_or_else(|| "-".into()),
            r.baffle_volume_m3,
            r.peak_h_over_l,
            r.peak_tau,
            r.integrated_sloshing,
            r.objective
        );
    };
    for (k, &i) in ranked.iter().enumerate().take(15) {
        line(&mut s, (k + 1).to_string(), i);
    }
    let _ = writeln!(s, "\nReferences at the screening resolution:\n");
    let _ = writeln!(s, "| | row | count | height (m) | holes | hole | volume (m^3) | peak H/L | tau | integrated | J |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    line(&mut s, "ref".into(), nobaffle);
    for &c in compare {
        if rows[c].status == "ok" {
            line(&mut s, "ref".into(), c);
        } else {
            let _ = writeln!(
                s,
                "| ref | {c} {} | {} at this resolution: {} |||||||||",
                rows[c].design, rows[c].status, rows[c].message
            );
        }
    }
    let _ = writeln!(
        s,
        "\n## Verification at dx = {} m ({}D)\n",
        search.verification.dx, search.verification.dim
    );
    let _ = writeln!(s, "| design | screening J | verification J | verification peak H/L | verification integrated |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for &(i, iv) in verified.iter().chain(compare_verified) {
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} ({}) | {:.4} | {:.4} |",
            rows[i].design,
            rows[i].objective,
            rows[iv].objective,
            rows[iv].status,
            rows[iv].peak_h_over_l,
            rows[iv].integrated_sloshing
        );
    }
    let _ = writeln!(
        s,
        "\nOrder of the top candidates after verification: {}.",
        match order_held {
            Some(true) => "held",
            Some(false) => "changed",
            None => "not tested (fewer than two candidates)",
        }
    );
    if let (Some(b), Some(&(_, bv))) = (best, verified.first()) {
        for &(c, cv) in compare_verified {
            let _ = writeln!(
                s,
                "\nBest against `{}`: screening J {:.4} vs {:.4} ({}), verification J {:.4} vs {:.4}, volume {:.3e} vs {:.3e} m^3.",
                rows[c].design,
                rows[b].objective,
                rows[c].objective,
                rows[c].status,
                rows[bv].objective,
                rows[cv].objective,
                rows[b].baffle_volume_m3,
                rows[c].baffle_volume_m3
            );
        }
    }
    let _ = writeln!(s, "\nFiles: `evaluations.csv` (every evaluation), `pareto.csv`, `best.toml` (run it with `sloshing-opt eval best.toml`), `best.vtk` (open in ParaView, colour by `pressure` or `velocity`, threshold `id`), `runs/NNNN.csv` (time series of row NNNN).");
    let p = out.join("report.md");
    write_atomic(&p, s.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quoting_round_trips() {
        let f = split_csv(r#"1,"a, ""b""",c"#);
        assert_eq!(f, vec!["1", "a, \"b\"", "c"]);
    }

    #[test]
    fn pareto_keeps_non_dominated_rows() {
        let mk = |s: f64, p: f64, v: f64| Row {
            role: "candidate".into(),
            design: "x".into(),
            vars: Vars {
                count: 1,
                height: 0.5,
                holes: 0,
                hole_length: 0.0,
                hole_height: 0.0,
                hole_centre_height: 0.0,
            },
            geometry: None,
            baffle_volume_m3: v,
            peak_h_over_l: p,
            peak_tau: 0.0,
            rest_h_over_l: 0.1,
            integrated_sloshing: s,
            objective: 0.0,
            status: "ok".into(),
            message: String::new(),
            dx: 0.005,
            dim: 2,
            wall_seconds: 0.0,
            key: String::new(),
        };
        let rows = vec![
            mk(1.0, 0.2, 0.0),
            mk(0.5, 0.15, 1.0),
            mk(0.6, 0.16, 1.5),
            mk(0.4, 0.3, 2.0),
        ];
        assert_eq!(pareto_front(&rows), vec![0, 1, 3]);
    }
}
