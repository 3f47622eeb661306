//! `report.md` of a search with its figures (H/L curves, Pareto front).

use super::file::SearchFile;
use super::rows::{load_series, Row};
use crate::io::atomic::write_atomic;
use crate::io::plot::{self, Series};
use std::fmt::Write;
use std::path::Path;

/// What the report shows: the rows and which of them play which part.
#[derive(Clone, Copy)]
pub(super) struct ReportInput<'a> {
    /// every evaluation
    pub rows: &'a [Row],
    /// the no-baffle tank at the screening resolution
    pub reference: usize,
    /// the comparison designs at the screening resolution
    pub compare_rows: &'a [usize],
    /// the best candidate
    pub best: Option<usize>,
    /// candidates that ran, best first
    pub ranked: &'a [usize],
    /// (screening, verification) rows of the verified candidates
    pub verified: &'a [(usize, usize)],
    /// (screening, verification) rows of the comparison designs
    pub compare_verified: &'a [(usize, usize)],
    /// whether verification kept the order
    pub order_held: Option<bool>,
    /// the Pareto rows
    pub pareto: &'a [usize],
}

/// Figure 1: H/L against tau of the references and the best candidate.
fn hl_figure(out: &Path, search: &SearchFile, x: &ReportInput) -> Result<(), String> {
    let ReportInput {
        rows,
        reference: nobaffle,
        compare_rows: compare,
        best,
        ..
    } = *x;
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
    Ok(())
}

/// Figure 2: the Pareto front (integrated sloshing against volume).
fn pareto_figure(out: &Path, x: &ReportInput) -> Result<(), String> {
    let ReportInput { rows, pareto, .. } = *x;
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

    Ok(())
}

/// The method, the objective and the counts.
fn header(s: &mut String, search: &SearchFile, x: &ReportInput) {
    let ReportInput {
        rows,
        reference: nobaffle,
        ranked,
        ..
    } = *x;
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
}

/// One row of a candidate table.
fn line(s: &mut String, rows: &[Row], rank: String, i: usize) {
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
}

/// The ranked candidates and the references at the screening resolution.
fn ranking(s: &mut String, x: &ReportInput) {
    let ReportInput {
        rows,
        reference: nobaffle,
        compare_rows: compare,
        ranked,
        ..
    } = *x;
    let _ = writeln!(s, "## Ranked candidates (screening)\n");
    let _ = writeln!(s, "| rank | row | count | height (m) | holes | holes: l x h @ z (mm) | volume (m^3) | peak H/L | tau | integrated | J |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for (k, &i) in ranked.iter().enumerate().take(15) {
        line(s, rows, (k + 1).to_string(), i);
    }
    let _ = writeln!(s, "\nReferences at the screening resolution:\n");
    let _ = writeln!(s, "| | row | count | height (m) | holes | hole | volume (m^3) | peak H/L | tau | integrated | J |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    line(s, rows, "ref".into(), nobaffle);
    for &c in compare {
        if rows[c].status == "ok" {
            line(s, rows, "ref".into(), c);
        } else {
            let _ = writeln!(
                s,
                "| ref | {c} {} | {} at this resolution: {} |||||||||",
                rows[c].design, rows[c].status, rows[c].message
            );
        }
    }
}

/// The verification table and the best design against the comparison designs.
fn verification(s: &mut String, search: &SearchFile, x: &ReportInput) {
    let ReportInput {
        rows,
        best,
        verified,
        compare_verified,
        order_held,
        ..
    } = *x;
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
}

/// Write `report.md`, `hl_curves.svg` and `pareto.svg`.
pub(super) fn write_report(out: &Path, search: &SearchFile, x: &ReportInput) -> Result<(), String> {
    hl_figure(out, search, x)?;
    pareto_figure(out, x)?;
    let mut s = String::new();
    header(&mut s, search, x);
    ranking(&mut s, x);
    verification(&mut s, search, x);
    let _ = writeln!(s, "\nFiles: `evaluations.csv` (every evaluation), `pareto.csv`, `best.toml` (run it with `sloshing-opt eval best.toml`), `best.vtk` (open in ParaView, colour by `pressure` or `velocity`, threshold `id`), `runs/NNNN.csv` (time series of row NNNN).");
    let p = out.join("report.md");
    write_atomic(&p, s.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))
}
