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
//! baffle volume as the verification realises it and V1 = thickness x H x W the volume of one
//! solid full-height baffle. A `volume_cap` (judged on the same realisation) lowers heavier
//! proposals to it before they run. Refused and failed candidates score `penalty`.
//!
//! Integer variables: `particle-swarm` relaxes the integer variables to reals and rounds them at
//! evaluation (an optional Nelder-Mead `polish` of the swarm's best holds them); `nelder-mead` enumerates every (count, holes) pair in the ranges
//! and runs a Nelder-Mead search over the continuous variables inside each, with the budget split
//! evenly.

mod evaluator;
#[cfg(feature = "mpi")]
pub mod farm;
pub mod file;
mod problem;
mod report;
pub mod rows;
pub mod runner;

pub use evaluator::{candidate_design, Evaluator};
pub use file::{Method, Objective, Range, Res, SearchFile, Space};
pub use rows::{pareto_front, read_rows, Row, Vars};

use crate::io::atomic::write_atomic;
use crate::io::input::DesignError;
use crate::tank::design::Design;
use crate::tank::gauge::MEASUREMENT;
use evaluator::EvalStop;
use std::cell::RefCell;
use std::path::{Path, PathBuf};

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
    /// index of the best candidate (its screening row)
    pub best: Option<usize>,
    /// its verification row, when it was verified
    pub best_verified: Option<usize>,
    /// whether the verification kept the order of the top candidates
    pub order_held: Option<bool>,
    /// simulations run in this session
    pub runs: usize,
    /// finished runs of an interrupted session taken from `pending/` instead of running them
    pub from_pending: usize,
}

/// The fingerprint of a search: an FNV-1a hash of everything that changes its results (the
/// search file as read, the base and comparison designs), written to `search.json` and checked
/// by `--resume`.
fn fingerprint(search: &SearchFile, base: &Design, compare: &[Design]) -> String {
    let text = serde_json::json!({
        "search": search,
        "base": base,
        "compare": compare,
        "precision": stage_precisions(search, base),
    })
    .to_string();
    fnv1a(&text)
}

/// The float precision the screening and the verification candidates run in: the base
/// design's `[solver] precision`, or when unset the default of the stage's dimension
/// ([`Precision::default_for`](crate::sph::solver::Precision::default_for)), which a new
/// version of the tool may change: part of what the rows mean, so part of the fingerprint.
fn stage_precisions(search: &SearchFile, base: &Design) -> [crate::sph::solver::Precision; 2] {
    let at = |dim| {
        base.solver
            .precision
            .unwrap_or(crate::sph::solver::Precision::default_for(dim))
    };
    [at(search.screening.dim), at(search.verification.dim)]
}

/// The FNV-1a hash of a text, as 16 hex digits.
fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The rows of an earlier run of this search (with `--resume`), or none. A folder holding
/// another search (or one whose fingerprint is missing) is refused before anything is written.
fn previous_rows(
    out: &Path,
    resume: bool,
    key: &str,
    quiet: bool,
) -> Result<Vec<Row>, SearchError> {
    let csv = out.join("evaluations.csv");
    if !csv.exists() {
        return Ok(Vec::new());
    }
    let input = |m: String| {
        SearchError::Input(DesignError::key("--resume", m).in_file(&out.display().to_string()))
    };
    if !resume {
        return Err(input(format!(
            "{} already exists: pass --resume to continue that search, or choose another --out",
            csv.display()
        )));
    }
    // search.json read once: its fingerprint and the measurement version of its rows
    let sj = out.join("search.json");
    let recorded = std::fs::read_to_string(&sj)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    let field = |name: &str| {
        recorded
            .as_ref()
            .and_then(|v| v[name].as_str().map(String::from))
    };
    match field("fingerprint") {
        None => {
            return Err(input(format!(
                "{} holds evaluations.csv but no readable search.json: it cannot be shown to be this search; choose another --out (nothing was changed)",
                out.display()
            )))
        }
        Some(k) if k != key => {
            return Err(input(format!(
                "{} holds a different search (fingerprint {k}; this search file and its designs give {key}): choose another --out (nothing was changed)",
                out.display()
            )))
        }
        Some(_) => {}
    }
    // rows measured by another version of the gauges would not be comparable with new ones
    let measured = field("measurement");
    if measured.as_deref() != Some(MEASUREMENT) {
        return Err(input(format!(
            "{} was measured with measurement {} and this binary measures {MEASUREMENT} (results/README.md lists what changed): its rows cannot be continued; choose another --out (nothing was changed)",
            out.display(),
            measured.unwrap_or_else(|| "v3 or earlier".into())
        )));
    }
    let r = read_rows(&csv).map_err(input)?;
    if let (Some(line), false) = (r.dropped_last, quiet) {
        eprintln!(
            "warning: {}: line {line} is a torn last row; it is dropped and evaluated again",
            csv.display()
        );
    }
    Ok(r.rows)
}

fn stop(e: EvalStop) -> SearchError {
    match e {
        EvalStop::Budget => SearchError::Io("budget exhausted by references".into()),
        EvalStop::Error(s) => SearchError::Io(s),
    }
}

/// A design at a resolution, under the base design's excitation.
fn at_resolution(d: &Design, base: &Design, res: Res) -> Design {
    let mut d = d.clone();
    d.resolution.dx = res.dx;
    d.resolution.dim = res.dim;
    d.excitation = base.excitation.clone();
    d
}

/// The rows of the references at the screening resolution.
struct References {
    /// the no-baffle tank (it normalises the objective)
    no_baffle: usize,
    /// the comparison designs, in the file's order
    compare: Vec<usize>,
}

/// The no-baffle tank (its peak rise and sloshing normalise the objective) and the comparison
/// designs at the screening resolution, as one batch.
fn screening_references(
    ev: &mut Evaluator,
    nobaffle: &Design,
    compare: &[Design],
    base: &Design,
) -> Result<References, SearchError> {
    let mut jobs = vec![job(nobaffle.clone(), "reference", false)];
    for c in compare {
        let d = at_resolution(c, base, ev.search.screening);
        jobs.push(job(d, "reference", false));
    }
    let done = ev.eval_batch(jobs).map_err(stop)?;
    let i0 = done[0].0;
    let r = ev.rows[i0].clone();
    if r.status != "ok" {
        return Err(SearchError::Io(format!(
            "the no-baffle reference did not run: {}",
            r.message
        )));
    }
    ev.reference = Some(evaluator::Figures::reference(
        &r,
        ev.search.objective.peak_at,
    ));
    // the objectives of the batch (and of rows loaded on resume) against the reference
    ev.recompute_objectives(|r| r.role != "verification");
    ev.write_csv().map_err(SearchError::Io)?;
    let rows: Vec<usize> = done[1..].iter().map(|d| d.0).collect();
    for &i in std::iter::once(&i0).chain(&rows) {
        ev.report_progress(i);
    }
    Ok(References {
        no_baffle: i0,
        compare: rows,
    })
}

/// A job of a batch.
fn job(design: Design, role: &str, capture: bool) -> evaluator::Job {
    evaluator::Job {
        design,
        role: role.into(),
        capture,
        note: None,
    }
}

/// What the verification at the finer resolution found.
struct Verification {
    /// how many of `verified` are the top candidates
    top: usize,
    /// (screening row, verification row) of the top candidates, best first, then of the best
    /// candidates of other baffle counts
    verified: Vec<(usize, usize)>,
    /// the design files of `verified` as they were verified
    designs: Vec<Design>,
    /// (screening row, verification row) of the comparison designs
    compare: Vec<(usize, usize)>,
    /// the verified candidate with the lowest verification objective: (screening row,
    /// verification row), and all its particles at its peak (legacy VTK bytes)
    best: Option<(usize, usize)>,
    best_vtk: Option<Vec<u8>>,
    /// whether the verification kept the screening order of the top candidates
    order_held: Option<bool>,
}

/// The designs to verify: the top `verify_top` *distinct* candidates at the verification dx
/// (candidates that realise alike there, spacings a few per cent apart snapping to one 3D
/// geometry, are one verification), then the best candidate of each of `verify_other_counts`
/// further baffle counts (as built at the verification dx, at least one), each repaired to
/// what that dx builds, with its note; and how many of them are the top ones.
fn verification_set(
    ev: &Evaluator,
    ranked: &[usize],
) -> (Vec<(usize, Design, Option<String>)>, usize) {
    let (search, base) = (ev.search, ev.base);
    let at_verification = |i: usize| {
        let name = format!("verify-{}", ev.rows[i].design);
        let d = candidate_design(base, &ev.rows[i].vars, search.verification, &name);
        // the verification dx may not resolve what the screening built (a plate of two layers
        // at a finer screening dx): the nearest buildable design is verified, and says so
        match evaluator::repair(&d, ev.cap()) {
            Ok((r, notes)) if !notes.is_empty() => (
                r,
                Some(format!(
                    "repaired at the verification dx: {}",
                    notes.join("; ")
                )),
            ),
            Ok((r, _)) => (r, None),
            Err(_) => (d, None),
        }
    };
    let mut seen = std::collections::HashSet::new();
    let mut set = Vec::new();
    for &i in ranked {
        if set.len() >= search.verify_top {
            break;
        }
        let (d, note) = at_verification(i);
        if seen.insert(evaluator::verification_key(&d)) {
            set.push((i, d, note));
        }
    }
    let top = set.len();
    let mut counts: std::collections::HashSet<usize> =
        set.iter().map(|(_, d, _)| d.baffles.count).collect();
    for &i in ranked {
        if set.len() >= top + search.verify_other_counts {
            break;
        }
        let (d, note) = at_verification(i);
        // no baffle at all is the reference's design, verified already
        let other = d.baffles.count > 0 && !counts.contains(&d.baffles.count);
        if other && seen.insert(evaluator::verification_key(&d)) {
            counts.insert(d.baffles.count);
            set.push((i, d, note));
        }
    }
    (set, top)
}

/// Verify the top candidates, the no-baffle tank and the comparison designs at the
/// verification resolution, as one batch (objectives against the verification no-baffle
/// tank).
fn verify(
    ev: &mut Evaluator,
    ranked: &[usize],
    nobaffle: &Design,
    compare: &[Design],
    refs: &References,
) -> Result<Verification, SearchError> {
    let (search, base) = (ev.search, ev.base);
    let vres = search.verification;
    let mut nb_v = nobaffle.clone();
    nb_v.resolution.dx = vres.dx;
    nb_v.resolution.dim = vres.dim;
    let (set, top) = verification_set(ev, ranked);
    let screening_ref = ev.reference;
    ev.reference = None; // objectives are computed once the verification reference is known
    let mut jobs = vec![job(nb_v, "verification", false)];
    let candidate_job = |(_, d, note): &(usize, Design, Option<String>)| {
        // a fresh run keeps its peak snapshot until the best is known (a run reused from an
        // interrupted search has none: the best one is re-run below to take it)
        let fresh = !ev.is_cached(d, "verification");
        let mut j = job(d.clone(), "verification", fresh);
        j.note = note.clone();
        j
    };
    jobs.extend(set[..top].iter().map(candidate_job));
    for c in compare {
        jobs.push(job(at_resolution(c, base, vres), "verification", false));
    }
    // the other counts after the comparison designs, so that a finished search resumed with
    // more of them keeps its rows where a fresh run puts them
    jobs.extend(set[top..].iter().map(candidate_job));
    ev.stage = Some(evaluator::StageProgress::named("verification"));
    let done = ev.eval_batch(jobs);
    ev.stage = None;
    let mut done = done.map_err(stop)?;
    let nc = compare.len();
    // the candidates' results in the order of `set`
    let cand: Vec<usize> = (1..=top).chain(top + 1 + nc..done.len()).collect();
    let iv0 = done[0].0;
    ev.reference = Some(evaluator::Figures::reference(
        &ev.rows[iv0],
        search.objective.peak_at,
    ));
    ev.recompute_objectives(|r| r.role == "verification");
    for d in &done {
        ev.report_progress(d.0);
    }
    let verified: Vec<(usize, usize)> = set
        .iter()
        .zip(&cand)
        .map(|(s, &k)| (s.0, done[k].0))
        .collect();
    let mut snapshots: Vec<Option<Vec<u8>>> = cand
        .iter()
        .map(|&k| done[k].1.take().and_then(|m| m.snapshot))
        .collect();
    let compare_verified: Vec<(usize, usize)> = refs
        .compare
        .iter()
        .zip(&done[top + 1..top + 1 + nc])
        .map(|(&c, d)| (c, d.0))
        .collect();
    ev.reference = screening_ref;
    ev.write_csv().map_err(SearchError::Io)?;
    // the most faithful stage decides: the best verified candidate, not the screening's first
    let pick = (0..verified.len())
        .filter(|&k| ev.rows[verified[k].1].status == "ok")
        .min_by(|&a, &b| {
            ev.rows[verified[a].1]
                .objective
                .total_cmp(&ev.rows[verified[b].1].objective)
        });
    let best = pick.map(|k| verified[k]);
    let mut best_vtk = pick.and_then(|k| snapshots[k].take());
    if let (Some(k), None) = (pick, &best_vtk) {
        let (_, out) = ev
            .eval(set[k].1.clone(), "verification", true)
            .map_err(stop)?;
        best_vtk = out.and_then(|o| o.snapshot);
    }
    let order_held = (top >= 2).then(|| {
        let vobj: Vec<f64> = verified[..top]
            .iter()
            .map(|&(_, iv)| ev.rows[iv].objective)
            .collect();
        vobj.windows(2).all(|w| w[0] <= w[1])
    });
    Ok(Verification {
        top,
        verified,
        designs: set.into_iter().map(|(_, d, _)| d).collect(),
        compare: compare_verified,
        best,
        best_vtk,
        order_held,
    })
}

/// `verified/<name>.toml`: every verified candidate as the design file it was verified as
/// (the verification dx and dimension, repaired as that dx builds it), so that any of them can
/// be run again with `sloshing-opt eval` (to repeat its row, or with another dx).
fn write_verified(
    out: &Path,
    search: &SearchFile,
    rows: &[Row],
    v: &Verification,
) -> Result<(), SearchError> {
    if v.designs.is_empty() {
        return Ok(());
    }
    let dir = out.join("verified");
    std::fs::create_dir_all(&dir)
        .map_err(|e| SearchError::Io(format!("{}: {e}", dir.display())))?;
    let vres = search.verification;
    for (d, &(is, iv)) in v.designs.iter().zip(&v.verified) {
        let mut d = d.clone();
        d.description = format!(
            "{} of search {} as verified (row {iv}: {}, objective {:.4} at dx = {} m, {}D; screening row {is}: objective {:.4})",
            rows[is].design, search.name, rows[iv].status, rows[iv].objective, vres.dx, vres.dim, rows[is].objective
        );
        write_design(&dir.join(format!("{}.toml", d.name)), &d)?;
    }
    Ok(())
}

/// A design as a TOML file that `eval` runs, written atomically.
fn write_design(p: &Path, d: &Design) -> Result<(), SearchError> {
    let text = toml::to_string(d).map_err(|e| SearchError::Io(e.to_string()))?;
    write_atomic(p, text.as_bytes()).map_err(|e| SearchError::Io(format!("{}: {e}", p.display())))
}

/// `best.toml` (the best verified candidate at the verification resolution, as verified) and
/// `best.vtk` (its particles at its peak H/L in the verification run).
fn write_best(
    out: &Path,
    search: &SearchFile,
    base: &Design,
    row: &Row,
    verified: Option<&Row>,
    best_vtk: Option<Vec<u8>>,
) -> Result<(), SearchError> {
    let (sres, vres) = (search.screening, search.verification);
    let name = format!("{}-best", search.name);
    let mut d = candidate_design(base, &row.vars, vres, &name);
    let cap = search
        .objective
        .volume_cap
        .map(|limit| evaluator::Cap { limit, res: vres });
    if let Ok((r, _)) = evaluator::repair(&d, cap) {
        d = r;
    }
    d.description = match verified {
        Some(v) => format!(
            "best verified design of search {} (verification objective {:.4} at dx = {} m, {}D; screening objective {:.4} at dx = {} m, {}D)",
            search.name, v.objective, vres.dx, vres.dim, row.objective, sres.dx, sres.dim
        ),
        None => format!(
            "best design of search {} (screening objective {:.4} at dx = {} m, {}D; not verified); resolution set to the verification dx",
            search.name, row.objective, sres.dx, sres.dim
        ),
    };
    write_design(&out.join("best.toml"), &d)?;
    if let Some(bytes) = best_vtk {
        let p = out.join("best.vtk");
        write_atomic(&p, &bytes).map_err(|e| SearchError::Io(format!("{}: {e}", p.display())))?;
    }
    Ok(())
}

/// Run a search. Writes evaluations.csv (after every evaluation), pareto.csv, best.toml,
/// best.vtk, report.md and its SVG figures into `opts.out_dir`.
pub fn run_search(path: &Path, opts: &SearchOptions) -> Result<SearchResult, SearchError> {
    run_search_with(path, opts, None)
}

/// [`run_search`] with the simulations run by `runner` (the worker ranks of an MPI job, say;
/// None: this process, one after another). The results do not depend on the runner.
pub fn run_search_with(
    path: &Path,
    opts: &SearchOptions,
    runner: Option<Box<dyn runner::Runner + '_>>,
) -> Result<SearchResult, SearchError> {
    let (search, base, compare) = SearchFile::load(path)?;
    let out = &opts.out_dir;
    let key = fingerprint(&search, &base, &compare);
    let previous = previous_rows(out, opts.resume, &key, opts.quiet)?;
    std::fs::create_dir_all(out).map_err(|e| SearchError::Io(format!("{}: {e}", out.display())))?;
    let sj = out.join("search.json");
    let record = serde_json::json!({ "fingerprint": key, "measurement": MEASUREMENT, "precision": stage_precisions(&search, &base), "file": path.display().to_string(), "search": &search, "verify_other_counts": search.verify_other_counts });
    crate::io::atomic::write_json(&sj, &record)
        .map_err(|e| SearchError::Io(format!("{}: {e}", sj.display())))?;
    let mut ev = Evaluator::new(&search, &base, out, previous, opts.quiet);
    ev.runner = runner;
    let mut nobaffle = base.clone();
    nobaffle.baffles = Default::default();
    nobaffle.name = format!("{}-no-baffle", base.name);
    nobaffle.resolution.dx = search.screening.dx;
    nobaffle.resolution.dim = search.screening.dim;
    let refs = screening_references(&mut ev, &nobaffle, &compare, &base)?;
    let ev = RefCell::new(ev);
    problem::optimise(&ev, &compare).map_err(SearchError::Io)?;
    let mut ev = ev.into_inner();
    if let Some(b) = &ev.bar {
        b.finish_and_clear();
    }
    let ran = ev
        .rows
        .iter()
        .filter(|r| r.role == "candidate" && r.status != "refused")
        .count();
    if ran == 0 {
        let refused = ev.rows.iter().filter(|r| r.role == "candidate").count();
        return Err(SearchError::Input(
            DesignError::key(
                "space",
                format!("no candidate ran: all {refused} proposals were refused by the generator or the volume cap (their reasons are in evaluations.csv): widen the space or refine the screening dx"),
            )
            .in_file(&path.display().to_string()),
        ));
    }
    let mut ranked: Vec<usize> = (0..ev.rows.len())
        .filter(|&i| ev.rows[i].role == "candidate" && ev.rows[i].status == "ok")
        .collect();
    ranked.sort_by(|&a, &b| ev.rows[a].objective.total_cmp(&ev.rows[b].objective));
    let best = ranked.first().copied();
    let v = verify(&mut ev, &ranked, &nobaffle, &compare, &refs)?;
    let pareto = pareto_front(&ev.rows, search.objective.baffle_force_cap);
    rows::write_pareto(out, &ev.rows, &pareto).map_err(SearchError::Io)?;
    write_verified(out, &search, &ev.rows, &v)?;
    // best.toml and best.vtk: the best verified candidate (the screening's best when nothing
    // could be verified)
    let best = v.best.map(|(i, _)| i).or(best);
    if let Some(b) = best {
        let verified_row = v.best.map(|(_, iv)| &ev.rows[iv]);
        write_best(out, &search, &base, &ev.rows[b], verified_row, v.best_vtk)?;
    }
    let ctx = report::ReportInput {
        rows: &ev.rows,
        reference: refs.no_baffle,
        compare_rows: &refs.compare,
        best,
        ranked: &ranked,
        verified: &v.verified,
        verified_top: v.top,
        compare_verified: &v.compare,
        order_held: v.order_held,
        best_verified: v.best,
        pareto: &pareto,
        precisions: stage_precisions(&search, &base),
        boundary: base.solver.boundary,
    };
    report::write_report(out, &search, &ctx, &base).map_err(SearchError::Io)?;
    Ok(SearchResult {
        rows: ev.rows,
        best,
        best_verified: v.best.map(|(_, iv)| iv),
        order_held: v.order_held,
        runs: ev.runs.0,
        from_pending: ev.runs.1,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::solver::Precision;

    /// The shipped search screens in 2D and verifies in 3D: f64, then mixed, unless its base
    /// design names a precision; the fingerprint follows.
    #[test]
    fn stage_precisions_follow_the_stage_dimension_unless_named() {
        let (search, mut base, compare) =
            SearchFile::load(Path::new("designs/designs.toml")).unwrap();
        assert_eq!((search.screening.dim, search.verification.dim), (2, 3));
        assert_eq!(
            stage_precisions(&search, &base),
            [Precision::F64, Precision::Mixed]
        );
        let unset = fingerprint(&search, &base, &compare);
        base.solver.precision = Some(Precision::F64);
        assert_eq!(
            stage_precisions(&search, &base),
            [Precision::F64, Precision::F64]
        );
        assert_ne!(fingerprint(&search, &base, &compare), unset);
    }
}
