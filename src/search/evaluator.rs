//! The evaluator: candidate designs from variables, the cache keyed by the realised geometry,
//! the budget, one row per evaluation written at once, progress.

use super::file::{PeakAt, Res, SearchFile};
use super::rows::{write_rows, Row, Vars};
use crate::io::input::DesignError;
use crate::sph::run::Progress;
use crate::tank::design::Design;
use crate::tank::design::Mount;
use crate::tank::eval::{run_design, EvalError, RunOptions, RunOutput};
use crate::tank::generator::{realised, Realised};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Build the candidate design of `vars` from the base design at a resolution.
pub fn candidate_design(base: &Design, vars: &Vars, res: Res, name: &str) -> Design {
    let mut d = base.clone();
    d.name = name.into();
    d.resolution.dx = res.dx;
    d.resolution.dim = res.dim;
    let holes = if vars.count > 0 { vars.holes } else { 0 };
    d.baffles = crate::tank::design::Baffles {
        count: vars.count,
        positions: Vec::new(),
        spacing: vars.spacing,
        mount: vars.mount,
        height: vars.height * base.tank.height,
        thickness: vars.thickness,
        holes,
        hole_rows: if holes > 0 { vars.hole_rows.max(1) } else { 1 },
        hole_length: vars.hole_length,
        hole_height: vars.hole_height,
        hole_centre_height: vars.hole_centre_height,
    };
    d
}

pub(super) fn vars_of(d: &Design) -> Vars {
    let b = &d.baffles;
    Vars {
        count: b.count,
        height: b.height / d.tank.height,
        thickness: b.thickness,
        spacing: b.spacing,
        mount: b.mount,
        holes: b.holes,
        hole_rows: b.hole_rows,
        hole_length: b.hole_length,
        hole_height: b.hole_height,
        hole_centre_height: b.hole_centre_height,
    }
}

/// The nearest buildable design to `d` (the generator refused it, or it exceeds the volume cap
/// `cap`), with what was changed, step by step: a baffle thinner than two particle layers is
/// thickened to two; holes that cannot be resolved or placed lose their top row, then all holes;
/// baffles that touch a wall or each other are removed one at a time (the rest re-spaced); a
/// plate below one row is raised to one, a hanging plate that leaves no gap is shortened to
/// leave one; a design over the volume cap is lowered to the cap (then loses a baffle if it
/// still exceeds it). `Err` with the generator's message when no step applies.
pub fn repair(d: &Design, cap: Option<f64>) -> Result<(Design, Vec<String>), DesignError> {
    let mut d = d.clone();
    let mut notes = Vec::new();
    let dx = d.resolution.dx;
    for _ in 0..24 {
        let result = realised(&d);
        let tank_height = d.tank.height;
        let b = &mut d.baffles;
        match result {
            Ok(g) => {
                let Some(c) = cap.filter(|&c| g.baffle_volume_m3 > c) else {
                    return Ok((d, notes));
                };
                let lowered = b.height * c / g.baffle_volume_m3 * 0.98;
                if b.count > 0 && lowered >= 2.0 * dx {
                    notes.push(format!(
                        "height {:.4} -> {lowered:.4} m for the volume cap",
                        b.height
                    ));
                    b.height = lowered;
                } else {
                    notes.push(format!(
                        "count {} -> {} for the volume cap",
                        b.count,
                        b.count.saturating_sub(1)
                    ));
                    b.count = b.count.saturating_sub(1);
                }
            }
            Err(e) => match e.key.as_str() {
                "baffles.thickness" if b.thickness < 2.0 * dx => {
                    notes.push(format!(
                        "thickness {:.4} -> {:.4} m (two layers)",
                        b.thickness,
                        2.0 * dx
                    ));
                    b.thickness = 2.0 * dx;
                }
                "baffles.hole_height"
                | "baffles.hole_length"
                | "baffles.holes"
                | "baffles.hole_centre_height"
                | "baffles.hole_rows"
                    if b.holes > 0 =>
                {
                    if b.hole_rows > 1 {
                        notes.push(format!(
                            "hole rows {} -> {} ({})",
                            b.hole_rows,
                            b.hole_rows - 1,
                            e.key
                        ));
                        b.hole_rows -= 1;
                    } else {
                        notes.push(format!("holes removed ({})", e.key));
                        b.holes = 0;
                        b.hole_rows = 1;
                    }
                }
                "baffles.count" | "baffles.spacing" if b.count > 0 => {
                    notes.push(format!("count {} -> {} ({})", b.count, b.count - 1, e.key));
                    b.count -= 1;
                }
                "baffles.height" if b.count > 0 => {
                    let h = tank_height;
                    let nh = match b.mount {
                        Mount::Floor => b.height.max(dx),
                        Mount::Lid if b.height > h - 1.5 * dx => h - 2.0 * dx,
                        Mount::Lid => b.height.max(dx),
                    };
                    if (nh - b.height).abs() < 1e-12 {
                        return Err(e);
                    }
                    notes.push(format!(
                        "height {:.4} -> {nh:.4} m ({})",
                        b.height, e.message
                    ));
                    b.height = nh;
                }
                _ => return Err(e),
            },
        }
    }
    Err(DesignError::key(
        "baffles",
        "no buildable design found near the proposal".to_string(),
    ))
}

fn geometry_key(d: &Design, g: &Realised) -> String {
    // the realised geometry fixes the particles; the rest of the design is shared by a search
    format!(
        "{}d dx={} n={} x={:?} h={} z0={} t={} holes={} rows={} hl={} hh={} hc={}",
        d.resolution.dim,
        d.resolution.dx,
        g.baffle_x.len(),
        g.baffle_x,
        g.baffle_height,
        g.baffle_bottom,
        g.baffle_thickness,
        // in 2D the holes are one slot: its realised height and centre fix the particles
        if g.dim == 3 {
            g.holes
        } else {
            usize::from(g.hole_height > 0.0)
        },
        g.hole_rows,
        g.hole_length,
        g.hole_height,
        g.hole_centre_height
    )
}

/// The figures of a run that enter the objective: the peak rise above rest (at the right wall
/// or anywhere, as `objective.peak_at` says), the integrated sloshing and the peak sloshing
/// force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    /// peak H/L above rest (-)
    pub peak: f64,
    /// integrated sloshing (-)
    pub sloshing: f64,
    /// peak sloshing force (N)
    pub force: f64,
}

impl Figures {
    /// The figures of a row.
    pub fn of(r: &Row, peak_at: PeakAt) -> Figures {
        let peak = match peak_at {
            PeakAt::RightWall => r.peak_h_over_l,
            PeakAt::Anywhere => r.peak_surface_over_l.max(r.peak_h_over_l),
        };
        Figures {
            peak: peak - r.rest_h_over_l,
            sloshing: r.integrated_sloshing,
            force: r.peak_sloshing_force,
        }
    }

    /// As a reference: every figure kept away from zero.
    pub fn reference(r: &Row, peak_at: PeakAt) -> Figures {
        let f = Figures::of(r, peak_at);
        Figures {
            peak: f.peak.max(1e-12),
            sloshing: f.sloshing.max(1e-12),
            force: f.force.max(1e-12),
        }
    }
}

/// The evaluator: cache, rows, files, progress.
pub struct Evaluator<'a> {
    pub(super) search: &'a SearchFile,
    pub(super) base: &'a Design,
    pub(super) out_dir: PathBuf,
    pub(super) rows: Vec<Row>,
    pub(super) cache: HashMap<String, usize>,
    /// candidate simulations run or reused from a previous session, per the budget
    pub candidates_done: usize,
    /// the figures of the no-baffle tank of the current stage, which normalise the objective
    pub(super) reference: Option<Figures>,
    pub(super) bar: Option<ProgressBar>,
    pub(super) quiet: bool,
    pub(super) started: Instant,
    pub(super) calls: usize,
    /// candidates run in this session (not from a resumed evaluations.csv): the ETA's rate
    pub(super) ran_session: usize,
    pub(super) counted: std::collections::HashSet<usize>,
    /// candidate simulations allowed so far (the Nelder-Mead enumeration gives each integer
    /// combination its share)
    pub(super) limit: usize,
    /// a note for the row of the next evaluation (what the repair of a proposal changed)
    pub(super) note: Option<String>,
}

impl<'a> Evaluator<'a> {
    pub(super) fn new(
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
            ran_session: 0,
            counted: Default::default(),
            limit: search.budget,
            note: None,
        }
    }

    /// The objective of a row's figures against the current reference (the no-baffle tank of
    /// the same stage).
    pub(super) fn objective(&self, r: &Row) -> f64 {
        let o = &self.search.objective;
        let f0 = self.reference.unwrap_or(Figures {
            peak: 1.0,
            sloshing: 1.0,
            force: 1.0,
        });
        let f = Figures::of(r, o.peak_at);
        // one solid full-height baffle of the thickest allowed plate
        let v1 =
            self.search.space.thickness.bounds().1 * self.base.tank.height * self.base.tank.width;
        let mut j = o.peak_weight * f.peak / f0.peak
            + o.sloshing_weight * f.sloshing / f0.sloshing
            + o.volume_weight * r.baffle_volume_m3 / v1;
        if o.force_weight > 0.0 {
            j += o.force_weight * f.force / f0.force;
        }
        j
    }

    /// Recompute the objective of the ok rows selected by `pick` with the current reference.
    pub(super) fn recompute_objectives(&mut self, pick: impl Fn(&Row) -> bool) {
        for i in 0..self.rows.len() {
            let r = &self.rows[i];
            if r.status == "ok" && pick(r) {
                let o = self.objective(r);
                self.rows[i].objective = o;
            }
        }
    }

    pub(super) fn write_csv(&self) -> Result<(), String> {
        let p = self.out_dir.join("evaluations.csv");
        write_rows(&p, &self.rows, 0..self.rows.len())
    }

    /// Whether `design` in `role`'s class already has a row (a run that would be reused).
    pub(super) fn is_cached(&self, design: &Design, role: &str) -> bool {
        let class = if role == "verification" {
            "verification"
        } else {
            "screening"
        };
        realised(design).is_ok_and(|g| {
            self.cache
                .contains_key(&format!("{class}|{}", geometry_key(design, &g)))
        })
    }

    /// Evaluate one design (role: reference, candidate or verification); returns the row index.
    /// Candidates beyond the budget return Err(BudgetExhausted).
    pub(super) fn eval(
        &mut self,
        design: Design,
        role: &str,
        capture: bool,
    ) -> Result<(usize, Option<RunOutput>), EvalStop> {
        self.calls += 1;
        let note = self.note.take();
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
        let cached = self.cache.get(&ckey).copied();
        if let Some(i) = cached {
            // a candidate found in evaluations.csv of an interrupted run counts toward the budget
            // as it did in that run, so a resumed search takes the same path
            if self.rows[i].role == "candidate"
                && self.rows[i].status != "refused"
                && self.counted.insert(i)
            {
                self.candidates_done += 1;
                if let Some(b) = &self.bar {
                    // resumed work took no time: keep it out of the bar's rate
                    b.set_position(self.candidates_done as u64);
                    b.reset_eta();
                }
            }
            let ok = self.rows[i].status == "ok";
            // a deleted runs/NNNN.csv is run again (the run is deterministic)
            let series_lost = ok && !self.series_path(i).exists();
            let recapture = capture && ok;
            if !recapture && !series_lost {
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
            peak_surface_over_l: f64::NAN,
            peak_sloshing_force: f64::NAN,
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
                if role == "candidate"
                    && cached.is_none()
                    && self.candidates_done >= self.limit.min(self.search.budget)
                {
                    return Err(EvalStop::Budget);
                }
                output = self.measure(&design, capture, &mut row)?;
            }
        }
        if let Some(n) = note {
            row.message = if row.message.is_empty() {
                n
            } else {
                format!("{n}; {}", row.message)
            };
        }
        if let Some(i) = cached {
            // re-run to capture the peak snapshot or to restore a deleted time series: the
            // recorded row is kept
            if let Some(out) = &output {
                if !self.series_path(i).exists() {
                    self.write_series(i, out)?;
                }
            }
            return Ok((i, output));
        }
        let idx = self.store(row, role, ckey, output.as_ref())?;
        Ok((idx, output))
    }

    /// Run a design that passed the checks and fill its row with the metrics and objective.
    fn measure(
        &self,
        design: &Design,
        capture: bool,
        row: &mut Row,
    ) -> Result<Option<RunOutput>, EvalStop> {
        let opts = RunOptions {
            capture_peak: capture,
            progress: Progress::Quiet,
            ..RunOptions::default()
        };
        let out = match run_design(design, &opts) {
            Ok(out) => out,
            // refused by a check that needs the particles (the ceiling of steps): a refused row
            Err(EvalError::Design(e)) => {
                row.message = e.message;
                return Ok(None);
            }
            Err(e) => return Err(EvalStop::Error(e.to_string())),
        };
        let m = &out.metrics;
        row.peak_h_over_l = m.peak_h_over_l;
        row.peak_tau = m.peak_tau;
        row.rest_h_over_l = m.rest_h_over_l;
        row.integrated_sloshing = m.integrated_sloshing;
        row.peak_surface_over_l = m.peak_surface_over_l;
        row.peak_sloshing_force = m.peak_sloshing_force;
        row.wall_seconds = m.wall_seconds;
        if let Some(f) = &m.failure {
            row.status = "failed".into();
            row.message = f.clone();
        } else {
            row.status = "ok".into();
            row.objective = self.objective(row);
        }
        Ok(Some(out))
    }

    /// `runs/NNNN.csv` of row `idx`.
    fn series_path(&self, idx: usize) -> PathBuf {
        self.out_dir.join("runs").join(format!("{idx:04}.csv"))
    }

    /// Write the time series of row `idx`.
    fn write_series(&self, idx: usize, out: &RunOutput) -> Result<(), EvalStop> {
        let dir = self.out_dir.join("runs");
        std::fs::create_dir_all(&dir)
            .map_err(|e| EvalStop::Error(format!("{}: {e}", dir.display())))?;
        let p = self.series_path(idx);
        crate::io::csv::write(&p, &out.samples)
            .map_err(|e| EvalStop::Error(format!("{}: {e}", p.display())))
    }

    /// Append a new row (its time series to `runs/NNNN.csv`) and rewrite evaluations.csv.
    fn store(
        &mut self,
        row: Row,
        role: &str,
        ckey: String,
        output: Option<&RunOutput>,
    ) -> Result<usize, EvalStop> {
        let idx = self.rows.len();
        if role == "candidate" && row.status != "refused" {
            self.candidates_done += 1;
            self.ran_session += 1;
            self.counted.insert(idx);
        }
        if let Some(out) = output {
            self.write_series(idx, out)?;
        }
        self.rows.push(row);
        self.cache.insert(ckey, idx);
        self.write_csv().map_err(EvalStop::Error)?;
        if self.reference.is_some() {
            self.report_progress(idx);
        }
        Ok(idx)
    }

    pub(super) fn report_progress(&self, idx: usize) {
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
            // the rate of this session's runs (candidates resumed from a file took no time)
            let el = self.started.elapsed().as_secs_f64();
            let left = self.search.budget.saturating_sub(self.candidates_done) as f64;
            let eta = el / self.ran_session.max(1) as f64 * left;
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

    pub(super) fn best(&self, pred: impl Fn(&Row) -> bool) -> Option<usize> {
        (0..self.rows.len())
            .filter(|&i| pred(&self.rows[i]) && self.rows[i].status == "ok")
            .min_by(|&a, &b| self.rows[a].objective.total_cmp(&self.rows[b].objective))
    }
}

impl Row {
    pub(super) fn role_class(&self) -> &'static str {
        if self.role == "verification" {
            "verification"
        } else {
            "screening"
        }
    }
}

pub(super) enum EvalStop {
    Budget,
    Error(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(baffles: &str) -> Design {
        let text = format!(
            "[tank]\nlength = 0.37\nheight = 0.14\nwidth = 0.30\nfill = 0.25\n[excitation]\nacceleration = 1.6\nduration = 1.0\nend_time = 1.0\n[resolution]\ndx = 0.005\ndim = 2\n[baffles]\n{baffles}"
        );
        Design::from_toml(&text, "t.toml").unwrap()
    }

    /// Each kind of refusal is moved to a buildable design, saying what changed; a buildable
    /// design is left alone.
    #[test]
    fn repair_moves_a_proposal_to_the_nearest_buildable_design() {
        let ok = design("count = 2\nheight = 0.05\nthickness = 0.01");
        let (d, notes) = repair(&ok, None).unwrap();
        assert!(notes.is_empty() && d == ok);
        let thin = design("count = 2\nheight = 0.05\nthickness = 0.004");
        assert_eq!(realised(&thin).unwrap_err().key, "baffles.thickness");
        let (d, notes) = repair(&thin, None).unwrap();
        assert_eq!(d.baffles.thickness, 0.01);
        assert!(notes[0].contains("thickness"), "{notes:?}");
        // in 2D one small hole becomes a slot thinner than dx
        let slot = design("count = 1\nheight = 0.05\nthickness = 0.01\nholes = 1\nhole_length = 0.01\nhole_height = 0.005\nhole_centre_height = 0.02");
        let (d, notes) = repair(&slot, None).unwrap();
        assert_eq!(d.baffles.holes, 0);
        assert!(notes[0].contains("holes removed"), "{notes:?}");
        let crowded = design("count = 30\nheight = 0.05\nthickness = 0.01");
        let (d, _) = repair(&crowded, None).unwrap();
        assert!(d.baffles.count < 30 && realised(&d).is_ok());
        // over the volume cap: lowered to it
        let tall = design("count = 1\nheight = 0.14\nthickness = 0.01");
        let v = realised(&tall).unwrap().baffle_volume_m3;
        let (d, notes) = repair(&tall, Some(0.5 * v)).unwrap();
        let r = realised(&d).unwrap();
        assert!(
            r.baffle_volume_m3 <= 0.5 * v && r.baffle_volume_m3 > 0.3 * v,
            "{notes:?}"
        );
    }
}
