//! The evaluator: candidate designs from variables, the cache keyed by the realised geometry,
//! the budget, one row per evaluation written at once, progress.

use super::file::{Res, SearchFile, Space};
use super::rows::{write_rows, Row, Vars};
use crate::sph::run::Progress;
use crate::tank::design::Design;
use crate::tank::eval::{run_design, EvalError, RunOptions, RunOutput};
use crate::tank::generator::{realised, Realised};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Build the candidate design of `vars` from the base design at a resolution.
pub fn candidate_design(base: &Design, space: &Space, vars: &Vars, res: Res, name: &str) -> Design {
    let mut d = base.clone();
    d.name = name.into();
    d.resolution.dx = res.dx;
    d.resolution.dim = res.dim;
    d.baffles = crate::tank::design::Baffles {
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

pub(super) fn vars_of(d: &Design) -> Vars {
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

/// The evaluator: cache, rows, files, progress.
pub struct Evaluator<'a> {
    pub(super) search: &'a SearchFile,
    pub(super) base: &'a Design,
    pub(super) out_dir: PathBuf,
    pub(super) rows: Vec<Row>,
    pub(super) cache: HashMap<String, usize>,
    /// candidate simulations run or reused from a previous session, per the budget
    pub candidates_done: usize,
    pub(super) reference: Option<(f64, f64)>,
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
        }
    }

    pub(super) fn objective(&self, peak: f64, rest: f64, sloshing: f64, volume: f64) -> f64 {
        let o = &self.search.objective;
        let (p0, s0) = self.reference.unwrap_or((1.0, 1.0));
        let v1 = self.search.space.thickness * self.base.tank.height * self.base.tank.width;
        o.peak_weight * (peak - rest) / p0
            + o.sloshing_weight * sloshing / s0
            + o.volume_weight * volume / v1
    }

    /// Recompute the objective of the ok rows selected by `pick` with the current reference.
    pub(super) fn recompute_objectives(&mut self, pick: impl Fn(&Row) -> bool) {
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

    pub(super) fn write_csv(&self) -> Result<(), String> {
        let p = self.out_dir.join("evaluations.csv");
        write_rows(&p, &self.rows, 0..self.rows.len())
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
