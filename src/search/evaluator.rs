//! The evaluator: candidate designs from variables, the cache keyed by the realised geometry,
//! the budget, one row per evaluation written at once, progress.

use super::file::{PeakAt, Res, SearchFile};
use super::rows::{write_rows, Row, Vars};
use super::runner::{Local, Measured, Runner, Task};
use crate::io::input::DesignError;
use crate::tank::design::Design;
use crate::tank::design::Mount;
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

/// The volume cap of a search: a design whose baffles, realised at the resolution `res` of the
/// most faithful stage (the verification), hold more than `limit` m^3 is over it. Judging every
/// stage by the verification's realisation keeps a plate that snaps thicker at the coarser
/// verification dx from passing the screening under the cap and exceeding it as verified.
#[derive(Clone, Copy, Debug)]
pub struct Cap {
    /// the most baffle volume allowed (m^3)
    pub limit: f64,
    /// the resolution at which the volume is judged
    pub res: Res,
}

/// The baffle volume (m^3) of `d` realised at `res`, as the verification builds it (repaired to
/// what that dx can build, without a cap); None when nothing can be built there.
pub fn volume_at(d: &Design, res: Res) -> Option<f64> {
    let mut d = d.clone();
    d.resolution.dx = res.dx;
    d.resolution.dim = res.dim;
    match realised(&d) {
        Ok(g) => Some(g.baffle_volume_m3),
        Err(_) => repair(&d, None)
            .ok()
            .and_then(|(r, _)| realised(&r).ok())
            .map(|g| g.baffle_volume_m3),
    }
}

/// The nearest buildable design to `d` (the generator refused it, or it exceeds the volume cap
/// `cap`), with what was changed, step by step: a baffle thinner than two particle layers is
/// thickened to two; holes that cannot be resolved or placed lose their top row, then all holes;
/// baffles that touch a wall or each other are removed one at a time (the rest re-spaced); a
/// plate below one row is raised to one, a hanging plate that leaves no gap is shortened to
/// leave one; a design over the volume cap is lowered to the cap (then loses a baffle if it
/// still exceeds it; hanging baffles lose baffles first, down to one, then are shortened). `Err` with the generator's message when no step applies.
pub fn repair(d: &Design, cap: Option<Cap>) -> Result<(Design, Vec<String>), DesignError> {
    let mut d = d.clone();
    let mut notes = Vec::new();
    let dx = d.resolution.dx;
    for _ in 0..24 {
        let result = realised(&d);
        let tank_height = d.tank.height;
        match result {
            Ok(g) => {
                let judged = |c: &Cap| volume_at(&d, c.res).unwrap_or(g.baffle_volume_m3);
                let Some((c, v)) = cap.map(|c| (c, judged(&c))).filter(|(c, v)| *v > c.limit)
                else {
                    return Ok((d, notes));
                };
                let b = &mut d.baffles;
                // in proportion, and by at least half a row of the judging dx, so a height that
                // realises alike at that dx does not stall the repair
                let lowered = (b.height * c.limit / v * 0.98).min(b.height - 0.5 * c.res.dx);
                // a hanging plate shortened lifts its lower edge out of the liquid: hanging
                // baffles lose one plate first, down to one
                let shorten = b.mount == Mount::Floor || b.count == 1;
                if shorten && b.count > 0 && lowered >= 2.0 * dx.max(c.res.dx) {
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
            Err(e) => {
                let b = &mut d.baffles;
                match e.key.as_str() {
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
                }
            }
        }
    }
    Err(DesignError::key(
        "baffles",
        "no buildable design found near the proposal".to_string(),
    ))
}

/// The cache key of a design at its own resolution (its realised geometry), or its variables
/// when it cannot be built.
pub(super) fn verification_key(d: &Design) -> String {
    match realised(d) {
        Ok(g) => geometry_key(d, &g),
        Err(_) => format!("refused {:?}", vars_of(d)),
    }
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
    /// the phase that proposes the candidates, written first in their rows' messages
    /// ("polish" for the Nelder-Mead polish); none for the swarm
    pub(super) note_prefix: Option<&'static str>,
    /// who runs the simulations (None: this process, one after another)
    pub(super) runner: Option<Box<dyn Runner + 'a>>,
    /// simulations handed to the runner in this session, and finished runs taken from
    /// `pending/` (kept by an interrupted session)
    pub(super) runs: (usize, usize),
    /// the verification stage's own progress while it runs (its objectives wait for its
    /// no-baffle reference, and the candidates' budget says nothing about its runs)
    pub(super) stage: Option<StageProgress>,
}

/// Progress of a stage that is not counted in candidates (the verification batch): the runs
/// it hands out, how many of them are stored, and when it began (the ETA's rate).
#[derive(Clone, Debug)]
pub(super) struct StageProgress {
    name: &'static str,
    total: usize,
    stored: usize,
    started: Instant,
}

impl StageProgress {
    /// A stage about to hand out its batch ([`Evaluator::eval_batch`] counts the batch's runs
    /// and restarts the clock).
    pub(super) fn named(name: &'static str) -> Self {
        StageProgress {
            name,
            total: 0,
            stored: 0,
            started: Instant::now(),
        }
    }
}

/// Seconds left for `left` more runs at the rate of the `ran` runs that took `elapsed` seconds
/// (runs read back from a file took no time and must not be counted in `ran`); 0 when none is
/// left, and with none ran yet the elapsed time per run is taken as that of one run.
pub(super) fn eta_seconds(elapsed: f64, ran: usize, left: usize) -> f64 {
    elapsed / ran.max(1) as f64 * left as f64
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
            note_prefix: None,
            runner: None,
            runs: (0, 0),
            stage: None,
        }
    }

    /// The volume cap, judged at the verification resolution.
    pub(super) fn cap(&self) -> Option<Cap> {
        self.search.objective.volume_cap.map(|limit| Cap {
            limit,
            res: self.search.verification,
        })
    }

    /// The objective of a row's figures against the current reference (the no-baffle tank of
    /// the same stage).
    pub(super) fn objective(&self, r: &Row) -> f64 {
        let o = &self.search.objective;
        if self.over_force_cap(r).is_some() {
            return o.penalty;
        }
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
            + o.volume_weight * r.final_volume_m3 / v1;
        if o.force_weight > 0.0 {
            j += o.force_weight * f.force / f0.force;
        }
        j
    }

    /// Why a row's baffle load breaks the objective's `baffle_force_cap` (None: within it, no
    /// cap, or no baffles).
    pub(super) fn over_force_cap(&self, r: &Row) -> Option<String> {
        let cap = self.search.objective.baffle_force_cap?;
        let f = r.peak_baffle_force?;
        (f > cap).then(|| {
            format!("peak baffle force {f:.3} N above the cap objective.baffle_force_cap = {cap} N: penalty objective")
        })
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

    /// Evaluate one design (role: reference, candidate or verification); returns the row index
    /// and, when it ran, what the run measured. A candidate beyond the budget returns
    /// `Err(EvalStop::Budget)`.
    pub(super) fn eval(
        &mut self,
        design: Design,
        role: &str,
        capture: bool,
    ) -> Result<(usize, Option<Measured>), EvalStop> {
        let note = self.note.take();
        let job = Job {
            design,
            role: role.into(),
            capture,
            note,
        };
        let mut out = self.eval_batch(vec![job])?;
        out.pop()
            .ok_or_else(|| EvalStop::Error("an empty batch result".into()))
    }

    /// Evaluate a batch of designs (a swarm generation, the references, the verification set):
    /// every design that needs a run goes to the runner at once (the ranks of an MPI job run
    /// them side by side), and the rows are stored in the batch's order whatever the order in
    /// which the runs finish, so `evaluations.csv` is the same with any number of ranks. A
    /// finished run waiting for an earlier one is kept in `pending/` until its row is written,
    /// so an interrupted search loses only the runs in flight. Candidates beyond the budget
    /// are not run: the rows before them are stored, then `Err(EvalStop::Budget)`.
    pub(super) fn eval_batch(
        &mut self,
        jobs: Vec<Job>,
    ) -> Result<Vec<(usize, Option<Measured>)>, EvalStop> {
        let (plans, over_budget) = self.plan(jobs);
        let mut tasks = Vec::new();
        let mut batch_of = Vec::new();
        let mut results: Vec<Option<Result<Measured, String>>> = vec![None; plans.len()];
        for (k, p) in plans.iter().enumerate() {
            let Some(task) = &p.task else { continue };
            match self.pending(&p.ckey) {
                Some(m) if p.cached.is_none() => {
                    self.runs.1 += 1;
                    results[k] = Some(Ok(m));
                }
                _ => {
                    self.runs.0 += 1;
                    batch_of.push(k);
                    tasks.push(task.clone());
                }
            }
        }
        if let Some(st) = &mut self.stage {
            // the rows this batch adds (each is stored once, as it finishes)
            st.total = plans
                .iter()
                .filter(|p| p.cached.is_none() && p.same_as.is_none())
                .count();
            st.started = Instant::now();
        }
        let mut stored = Vec::with_capacity(plans.len());
        let mut runner = self.runner.take();
        let mut next = 0;
        let outcome = {
            let mut done = |t: usize, r: Result<Measured, String>| -> Result<(), String> {
                let k = batch_of[t];
                // a run that is next in order is stored at once below; one that waits for an
                // earlier run of the batch is kept on disk until then
                if let Ok(m) = &r {
                    if plans[k].cached.is_none() && k != next {
                        self.keep_pending(&plans[k].ckey, m)?;
                    }
                }
                results[k] = Some(r);
                self.store_ready(&plans, &mut results, &mut next, &mut stored)
                    .map_err(EvalStop::into_message)
            };
            match runner.as_mut() {
                Some(run) => run.run(&tasks, &mut done),
                None => Local.run(&tasks, &mut done),
            }
        };
        self.runner = runner;
        // an empty pending/ goes (remove_dir leaves one that still holds a run)
        let _ = std::fs::remove_dir(self.out_dir.join("pending"));
        outcome.map_err(EvalStop::Error)?;
        self.store_ready(&plans, &mut results, &mut next, &mut stored)?;
        if over_budget {
            return Err(EvalStop::Budget);
        }
        Ok(stored)
    }

    /// What each job of a batch needs, in order: a row already there (`cached`, re-run when a
    /// snapshot is asked for or its time series was deleted), a repeat of an earlier job, a
    /// refusal, or a run. Stops at the first candidate beyond the budget (`true`).
    fn plan(&mut self, jobs: Vec<Job>) -> (Vec<Plan>, bool) {
        let mut plans: Vec<Plan> = Vec::new();
        let mut new_runs = 0;
        for job in jobs {
            self.calls += 1;
            let class = if job.role == "verification" {
                "verification"
            } else {
                "screening"
            };
            let geom = realised(&job.design);
            let key = match &geom {
                Ok(g) => geometry_key(&job.design, g),
                Err(_) => format!(
                    "refused {:?} {}d dx={}",
                    vars_of(&job.design),
                    job.design.resolution.dim,
                    job.design.resolution.dx
                ),
            };
            let ckey = format!("{class}|{key}");
            let plan = |cached, same_as, row, task| Plan {
                ckey: ckey.clone(),
                cached,
                same_as,
                row,
                task,
            };
            // a repeat inside the batch is the earlier job's row
            if let Some(k) = plans
                .iter()
                .position(|p| p.ckey == ckey && p.cached.is_none() && p.same_as.is_none())
            {
                plans.push(plan(None, Some(k), None, None));
                continue;
            }
            if let Some(i) = self.cache.get(&ckey).copied() {
                self.count_resumed(i);
                let ok = self.rows[i].status == "ok";
                // a deleted runs/NNNN.csv is run again (the run is deterministic)
                let rerun = ok && (job.capture || !self.series_path(i).exists());
                let task = rerun.then(|| self.task(&job.design, job.capture));
                plans.push(plan(Some(i), None, None, task));
                continue;
            }
            let mut row = self.new_row(&job.design, &job.role, &geom, key);
            let refused = match &geom {
                Err(e) => Some(e.message.clone()),
                Ok(_)
                    if job.role == "candidate"
                        && self.cap().is_some_and(|c| row.final_volume_m3 > c.limit) =>
                {
                    Some(format!(
                        "baffle volume {:.3e} m^3 (realised at the verification dx) exceeds objective.volume_cap {:.3e} m^3",
                        row.final_volume_m3,
                        self.search.objective.volume_cap.unwrap_or(0.0)
                    ))
                }
                Ok(_) => None,
            };
            let prefix = self.note_prefix.filter(|_| job.role == "candidate");
            row.message = join(prefix.unwrap_or(""), job.note.as_deref().unwrap_or(""));
            let task = match refused {
                Some(m) => {
                    row.message = join(&row.message, &m);
                    None
                }
                None => {
                    if job.role == "candidate" {
                        if self.candidates_done + new_runs >= self.limit.min(self.search.budget) {
                            return (plans, true);
                        }
                        new_runs += 1;
                    }
                    Some(self.task(&job.design, job.capture))
                }
            };
            plans.push(plan(None, None, Some(row), task));
        }
        (plans, false)
    }

    /// A candidate found in evaluations.csv of an interrupted run counts toward the budget as
    /// it did in that run, so a resumed search takes the same path.
    fn count_resumed(&mut self, i: usize) {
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
    }

    fn task(&self, design: &Design, capture: bool) -> Task {
        Task {
            design: design.clone(),
            capture,
            time_limit: self.search.time_limit,
        }
    }

    /// A row of a design before it runs (status refused until a run fills it).
    fn new_row(
        &self,
        design: &Design,
        role: &str,
        geom: &Result<Realised, DesignError>,
        key: String,
    ) -> Row {
        let v = &self.search.verification;
        Row {
            role: role.into(),
            design: design.name.clone(),
            vars: vars_of(design),
            geometry: geom.as_ref().ok().cloned(),
            baffle_volume_m3: geom.as_ref().map(|g| g.baffle_volume_m3).unwrap_or(0.0),
            final_volume_m3: match geom {
                Ok(g) if design.resolution.dx == v.dx && design.resolution.dim == v.dim => {
                    g.baffle_volume_m3
                }
                Ok(g) => volume_at(design, *v).unwrap_or(g.baffle_volume_m3),
                Err(_) => 0.0,
            },
            peak_h_over_l: f64::NAN,
            peak_tau: f64::NAN,
            rest_h_over_l: f64::NAN,
            integrated_sloshing: f64::NAN,
            peak_surface_over_l: f64::NAN,
            peak_sloshing_force: f64::NAN,
            peak_baffle_force: None,
            peak_baffle_pressure: None,
            objective: self.search.objective.penalty,
            status: "refused".into(),
            message: String::new(),
            dx: design.resolution.dx,
            dim: design.resolution.dim,
            wall_seconds: 0.0,
            key,
        }
    }

    /// Store the plans from `next` on whose results are in, in the batch's order.
    fn store_ready(
        &mut self,
        plans: &[Plan],
        results: &mut [Option<Result<Measured, String>>],
        next: &mut usize,
        stored: &mut Vec<(usize, Option<Measured>)>,
    ) -> Result<(), EvalStop> {
        while *next < plans.len() {
            let k = *next;
            let p = &plans[k];
            let result = match (&p.task, results[k].take()) {
                (Some(_), None) => return Ok(()), // still running
                (_, Some(Err(e))) => return Err(EvalStop::Error(e)),
                (_, Some(Ok(m))) => Some(m),
                (None, None) => None,
            };
            let entry = if let Some(j) = p.same_as {
                (stored[j].0, None)
            } else if let Some(i) = p.cached {
                // re-run to capture the peak snapshot or to restore a deleted time series:
                // the recorded row is kept
                if let Some(m) = &result {
                    if m.refused.is_none() && !self.series_path(i).exists() {
                        self.write_series(i, m)?;
                    }
                }
                (i, result)
            } else {
                let mut row = p
                    .row
                    .clone()
                    .ok_or_else(|| EvalStop::Error("a new row without a plan".into()))?;
                if let Some(m) = &result {
                    self.fill(&mut row, m);
                }
                let idx = self.store(row, p.ckey.clone(), result.as_ref())?;
                self.drop_pending(&p.ckey);
                (idx, result)
            };
            stored.push(entry);
            *next += 1;
        }
        Ok(())
    }

    /// Fill a row with what its run measured: the figures, the status and the objective.
    fn fill(&self, row: &mut Row, m: &Measured) {
        if let Some(r) = &m.refused {
            // refused by a check that needs the particles (the ceiling of steps)
            row.message = join(&row.message, r);
            return;
        }
        row.peak_h_over_l = m.peak_h_over_l;
        row.peak_tau = m.peak_tau;
        row.rest_h_over_l = m.rest_h_over_l;
        row.integrated_sloshing = m.integrated_sloshing;
        row.peak_surface_over_l = m.peak_surface_over_l;
        row.peak_sloshing_force = m.peak_sloshing_force;
        row.peak_baffle_force = m.peak_baffle_force;
        row.peak_baffle_pressure = m.peak_baffle_pressure;
        row.wall_seconds = m.wall_seconds;
        if let Some(f) = &m.failure {
            row.status = "failed".into();
            row.message = join(&row.message, f);
        } else {
            row.status = "ok".into();
            row.objective = self.objective(row);
            if let Some(m) = self.over_force_cap(row) {
                row.message = join(&row.message, &m);
            }
        }
    }

    /// `pending/<hash>.json`: a finished run whose row waits for an earlier run of its batch.
    fn pending_path(&self, ckey: &str) -> PathBuf {
        self.out_dir
            .join("pending")
            .join(format!("{}.json", super::fnv1a(ckey)))
    }

    /// The finished run of `ckey` kept by an interrupted search, if any.
    fn pending(&self, ckey: &str) -> Option<Measured> {
        let text = std::fs::read_to_string(self.pending_path(ckey)).ok()?;
        let (key, m): (String, Measured) = serde_json::from_str(&text).ok()?;
        (key == ckey).then_some(m)
    }

    fn keep_pending(&self, ckey: &str, m: &Measured) -> Result<(), String> {
        let p = self.pending_path(ckey);
        if let Some(dir) = p.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let text = serde_json::to_string(&(ckey, m)).map_err(|e| e.to_string())?;
        crate::io::atomic::write_atomic(&p, text.as_bytes())
            .map_err(|e| format!("{}: {e}", p.display()))
    }

    fn drop_pending(&self, ckey: &str) {
        let _ = std::fs::remove_file(self.pending_path(ckey));
    }

    /// `runs/NNNN.csv` of row `idx`.
    fn series_path(&self, idx: usize) -> PathBuf {
        self.out_dir.join("runs").join(format!("{idx:04}.csv"))
    }

    /// Write the time series of row `idx`.
    fn write_series(&self, idx: usize, m: &Measured) -> Result<(), EvalStop> {
        let dir = self.out_dir.join("runs");
        std::fs::create_dir_all(&dir)
            .map_err(|e| EvalStop::Error(format!("{}: {e}", dir.display())))?;
        let p = self.series_path(idx);
        crate::io::atomic::write_atomic(&p, m.series_csv.as_bytes())
            .map_err(|e| EvalStop::Error(format!("{}: {e}", p.display())))
    }

    /// Append a new row (its time series to `runs/NNNN.csv`) and rewrite evaluations.csv.
    fn store(
        &mut self,
        row: Row,
        ckey: String,
        output: Option<&Measured>,
    ) -> Result<usize, EvalStop> {
        let idx = self.rows.len();
        let mut row = row;
        if row.role == "candidate" {
            // a candidate is named by its row
            row.design = format!("candidate-{idx}");
        }
        if row.role == "candidate" && row.status != "refused" {
            self.candidates_done += 1;
            self.ran_session += 1;
            self.counted.insert(idx);
        }
        if let Some(m) = output.filter(|m| m.refused.is_none() && !m.series_csv.is_empty()) {
            self.write_series(idx, m)?;
        }
        self.rows.push(row);
        self.cache.insert(ckey, idx);
        self.write_csv().map_err(EvalStop::Error)?;
        if self.reference.is_some() {
            self.report_progress(idx);
        } else if self.stage.is_some() {
            self.report_stage(idx);
        }
        Ok(idx)
    }

    /// One line for a run of a stage outside the candidates' count (objective not yet known):
    /// `[verification k/m] row design: peak H/L, integrated sloshing (status), ETA`, the ETA
    /// from this stage's runs so far.
    fn report_stage(&mut self, idx: usize) {
        let Some(st) = &mut self.stage else { return };
        st.stored += 1;
        let r = &self.rows[idx];
        let eta = eta_seconds(
            st.started.elapsed().as_secs_f64(),
            st.stored,
            st.total.saturating_sub(st.stored),
        );
        let line = format!(
            "[{} {}/{}] row {} {}: peak H/L {:.4}, integrated sloshing {:.4} ({}), ETA {:.0} s",
            st.name,
            st.stored,
            st.total,
            idx,
            r.design,
            r.peak_h_over_l,
            r.integrated_sloshing,
            r.status,
            eta
        );
        if let Some(b) = &self.bar {
            b.println(line);
        } else if !self.quiet {
            eprintln!("{line}");
        }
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
            // the rate of this session's runs (candidates resumed from a file took no time);
            // a verified row is reported once its stage is done, with no candidates' ETA
            let eta = if r.role == "verification" {
                String::new()
            } else {
                let eta = eta_seconds(
                    self.started.elapsed().as_secs_f64(),
                    self.ran_session,
                    self.search.budget.saturating_sub(self.candidates_done),
                );
                format!(", ETA {eta:.0} s")
            };
            eprintln!(
                "[{}/{}] {} {} {}: objective {:.4} ({}), {}{eta}",
                self.candidates_done,
                self.search.budget,
                r.role,
                idx,
                r.design,
                r.objective,
                r.status,
                msg,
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

/// One design to evaluate in a batch.
pub(super) struct Job {
    pub design: Design,
    /// reference, candidate or verification
    pub role: String,
    /// keep the particles at the peak
    pub capture: bool,
    /// what the repair of the proposal changed, for its row
    pub note: Option<String>,
}

/// What a job of a batch needs.
struct Plan {
    /// its cache key (class | realised geometry)
    ckey: String,
    /// the row it already has
    cached: Option<usize>,
    /// a repeat of an earlier job of the batch (its position)
    same_as: Option<usize>,
    /// its new row, before the run
    row: Option<Row>,
    /// the run it needs
    task: Option<Task>,
}

/// `a; b`, or whichever is not empty.
fn join(a: &str, b: &str) -> String {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b.to_string(),
        (_, true) => a.to_string(),
        _ => format!("{a}; {b}"),
    }
}

pub(super) enum EvalStop {
    Budget,
    Error(String),
}

impl EvalStop {
    fn into_message(self) -> String {
        match self {
            EvalStop::Budget => "evaluation budget exhausted".into(),
            EvalStop::Error(s) => s,
        }
    }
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

    /// The ETA is the rate of the runs of this session times the runs left: a resumed search
    /// that read 40 rows from its file and ran 2 in 10 s has 25 s left for 5 more (counting the
    /// read rows would give 1.2 s), none left is 0, and the first line (none ran yet) is finite.
    #[test]
    fn eta_is_this_sessions_rate_times_the_runs_left() {
        assert_eq!(eta_seconds(10.0, 2, 5), 25.0);
        assert_eq!(eta_seconds(10.0, 2, 0), 0.0);
        assert_eq!(eta_seconds(3.0, 0, 4), 12.0);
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
        let own = Res { dx: 0.005, dim: 2 };
        let cap = Cap {
            limit: 0.5 * v,
            res: own,
        };
        let (d, notes) = repair(&tall, Some(cap)).unwrap();
        let r = realised(&d).unwrap();
        assert!(
            r.baffle_volume_m3 <= 0.5 * v && r.baffle_volume_m3 > 0.3 * v,
            "{notes:?}"
        );
    }

    /// The cap is judged where the verification builds the design: a 7.5 mm plate is three
    /// layers at 2.5 mm and two (10 mm) at 5 mm, so a screening design at the cap as screened
    /// would be a third over it as verified; the repair lowers it until its 5 mm 3D
    /// realisation fits.
    #[test]
    fn volume_cap_is_judged_at_the_verification_resolution() {
        let mut d = design(
            "count = 3
height = 0.06
thickness = 0.0075",
        );
        d.resolution.dx = 0.0025;
        let screened = realised(&d).unwrap();
        assert!((screened.baffle_thickness - 0.0075).abs() < 1e-12);
        let verification = Res { dx: 0.005, dim: 3 };
        let as_verified = volume_at(&d, verification).unwrap();
        assert!(
            as_verified > 1.25 * screened.baffle_volume_m3,
            "{as_verified} vs {screened:?}"
        );
        let limit = screened.baffle_volume_m3 * 1.001;
        // judged at the screening dx the design passes untouched ...
        let (same, notes) = repair(
            &d,
            Some(Cap {
                limit,
                res: Res { dx: 0.0025, dim: 2 },
            }),
        )
        .unwrap();
        assert!(notes.is_empty() && same == d, "{notes:?}");
        // ... judged at the verification dx it is lowered until it fits there
        let (r, notes) = repair(
            &d,
            Some(Cap {
                limit,
                res: verification,
            }),
        )
        .unwrap();
        assert!(notes.iter().any(|n| n.contains("volume cap")), "{notes:?}");
        assert!(
            r.baffles.height < d.baffles.height && r.baffles.count == 3,
            "{r:?}"
        );
        let v = volume_at(&r, verification).unwrap();
        assert!(v <= limit && v > 0.6 * limit, "{v} vs cap {limit}");
        assert!(realised(&r).is_ok());
    }

    /// `realised` (no particles) gives the geometry that generating the particles gives.
    #[test]
    fn realised_geometry_equals_the_generated_one() {
        let mut d = design(
            "count = 3
height = 0.0555
thickness = 0.00925
holes = 3
hole_length = 0.0185
hole_height = 0.00925
hole_centre_height = 0.0175",
        );
        d.resolution.dim = 3;
        let g3 = crate::tank::generator::generate::<3>(&d).unwrap().realised;
        assert_eq!(realised(&d).unwrap(), g3);
        d.resolution.dim = 2;
        d.resolution.dx = 0.003;
        let g2 = crate::tank::generator::generate::<2>(&d).unwrap().realised;
        assert_eq!(realised(&d).unwrap(), g2);
    }
}
