//! `report.md` of a search with its figures (H/L curves, Pareto front).

use super::evaluator::repair;
use super::file::{Res, SearchFile};
use super::rows::{load_series, Row};
use crate::io::atomic::write_atomic;
use crate::io::plot::{self, Series};
use crate::tank::design::Mount;
use crate::tank::generator::{realised, Realised};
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
    /// how many of them are the top candidates (the rest: the best of other baffle counts)
    pub verified_top: usize,
    /// (screening, verification) rows of the comparison designs
    pub compare_verified: &'a [(usize, usize)],
    /// whether verification kept the order
    pub order_held: Option<bool>,
    /// (screening, verification) rows of the best verified candidate
    pub best_verified: Option<(usize, usize)>,
    /// the Pareto rows
    pub pareto: &'a [usize],
    /// the float type of the force loop of the screening and the verification runs
    pub precisions: [crate::sph::solver::Precision; 2],
    /// the walls and baffles of every run (the base design's, which every candidate inherits)
    pub boundary: crate::sph::options::BoundaryMethod,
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

/// Figure 2: the candidates and the Pareto front (in peak, integral, volume and force) in four
/// 2D projections, `pareto.svg` (integrated sloshing against volume) and `pareto_*.svg`.
fn pareto_figure(out: &Path, x: &ReportInput) -> Result<(), String> {
    let ReportInput { rows, pareto, .. } = *x;
    let ok: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].status == "ok" && rows[i].role != "verification")
        .collect();
    type Axis = (&'static str, fn(&Row) -> f64);
    let volume: Axis = ("baffle volume (m^3)", |r| r.baffle_volume_m3);
    let sloshing: Axis = ("integrated sloshing (-)", |r| r.integrated_sloshing);
    let peak: Axis = ("peak H/L (-)", |r| r.peak_h_over_l);
    let force: Axis = ("peak sloshing force (N)", |r| r.peak_sloshing_force);
    for (file, (xl, fx), (yl, fy)) in [
        ("pareto.svg", volume, sloshing),
        ("pareto_volume_peak.svg", volume, peak),
        ("pareto_peak_sloshing.svg", peak, sloshing),
        ("pareto_volume_force.svg", volume, force),
    ] {
        let pts = |set: &[usize]| -> Vec<(f64, f64)> {
            set.iter()
                .map(|&i| (fx(&rows[i]), fy(&rows[i])))
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect()
        };
        let svg = plot::chart(
            "Candidates and the Pareto front (peak, integral, volume, force)",
            xl,
            yl,
            &[
                Series {
                    label: "evaluated".into(),
                    points: pts(&ok),
                    markers: true,
                    colour: plot::colour(0),
                },
                Series {
                    label: "Pareto front".into(),
                    points: pts(pareto),
                    markers: true,
                    colour: plot::colour(1),
                },
            ],
        );
        let p = out.join(file);
        write_atomic(&p, svg.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}

/// The candidates that ran, in evaluation order.
fn ran_in_order(rows: &[Row]) -> Vec<usize> {
    (0..rows.len())
        .filter(|&i| rows[i].role == "candidate" && rows[i].status != "refused")
        .collect()
}

/// Figure 3: the best objective so far against the candidates run (`convergence.svg`), and the
/// per-generation spread (a generation = `swarm_size` consecutive candidate runs).
fn convergence(
    out: &Path,
    s: &mut String,
    search: &SearchFile,
    rows: &[Row],
) -> Result<(), String> {
    let ran = ran_in_order(rows);
    let mut best = f64::INFINITY;
    let mut pts = Vec::new();
    let mut all = Vec::new();
    for (k, &i) in ran.iter().enumerate() {
        let j = rows[i].objective;
        best = best.min(j);
        pts.push(((k + 1) as f64, best));
        all.push(((k + 1) as f64, j));
    }
    let svg = plot::chart(
        "Search convergence",
        "candidates run",
        "objective J (-)",
        &[
            Series {
                label: "each candidate".into(),
                points: all,
                markers: true,
                colour: plot::colour(0),
            },
            Series {
                label: "best so far".into(),
                points: pts,
                markers: false,
                colour: plot::colour(1),
            },
        ],
    );
    let p = out.join("convergence.svg");
    write_atomic(&p, svg.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))?;
    let _ = writeln!(
        s,
        "## Convergence

![best objective against candidates run](convergence.svg)
"
    );
    let g = search.swarm_size.max(1);
    let _ = writeln!(
        s,
        "Per generation ({g} consecutive candidate runs; failed runs score the penalty):
"
    );
    let _ = writeln!(
        s,
        "| generation | runs | best J | median J | worst J | best so far |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    let mut so_far = f64::INFINITY;
    // the Nelder-Mead polish (its rows say so) is one line after the swarm's generations
    let is_polish = |i: &usize| rows[*i].message.starts_with("polish");
    let (polish, swarm): (Vec<usize>, Vec<usize>) = ran.iter().copied().partition(is_polish);
    let groups = swarm
        .chunks(g)
        .enumerate()
        .map(|(k, c)| ((k + 1).to_string(), c))
        .chain((!polish.is_empty()).then(|| ("polish".to_string(), &polish[..])));
    for (label, chunk) in groups {
        let mut j: Vec<f64> = chunk.iter().map(|&i| rows[i].objective).collect();
        j.sort_by(f64::total_cmp);
        so_far = so_far.min(j[0]);
        let _ = writeln!(
            s,
            "| {label} | {} | {:.4} | {:.4} | {:.4} | {:.4} |",
            j.len(),
            j[0],
            j[j.len() / 2],
            j[j.len() - 1],
            so_far
        );
    }
    let _ = writeln!(s);
    Ok(())
}

/// The sketch of row `i`'s realised geometry as `sketch_NNNN.svg`; its file name, or None for
/// a row without geometry.
fn sketch(out: &Path, rows: &[Row], i: usize, tank_width: f64) -> Result<Option<String>, String> {
    let Some(g) = rows[i].geometry.as_ref() else {
        return Ok(None);
    };
    let sk = crate::io::sketch::TankSketch {
        length: g.length,
        height: g.height,
        width: if g.dim == 3 { g.width } else { tank_width },
        fill_height: g.fill_height,
        baffle_x: g.baffle_x.clone(),
        thickness: g.baffle_thickness,
        bottom: g.baffle_bottom,
        plate_height: g.baffle_height,
        holes: g.holes,
        hole_rows: g.hole_rows,
        hole_length: g.hole_length,
        hole_height: g.hole_height,
        hole_centre: g.hole_centre_height,
        slot: g.dim == 2,
    };
    let title = format!("row {i}: {} ({}D, dx = {} m)", rows[i].design, g.dim, g.dx);
    let name = format!("sketch_{i:04}.svg");
    let p = out.join(&name);
    write_atomic(&p, crate::io::sketch::svg(&sk, &title).as_bytes())
        .map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(Some(name))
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
        "Method {:?}, budget {} candidates, seed {}, screening {}D dx = {} m ({} force loop), verification {}D dx = {} m ({} force loop); {} (`[solver] boundary = \"{}\"` of the base design, which every candidate inherits); measured with measurement {} (the versions: results/README.md). Reproduce with `sloshing-opt search <file>`.\n",
        search.method, search.budget, search.seed, search.screening.dim, search.screening.dx,
        x.precisions[0].name(), search.verification.dim, search.verification.dx,
        x.precisions[1].name(), x.boundary.walls(), x.boundary.key(),
        crate::tank::gauge::MEASUREMENT
    );
    let o = &search.objective;
    let _ = writeln!(
        s,
        "Objective J = {} (peak - rest)/(peak0 - rest0) + {} S/S0 + {} V/V1 + {} F/F0, the peak read {}, F the peak sloshing force (no-baffle tank: J = {:.3}); volume cap {}; baffle force cap {}; refused and failed candidates (and those above the baffle force cap) score {}.\n",
        o.peak_weight,
        o.sloshing_weight,
        o.volume_weight,
        o.force_weight,
        match o.peak_at {
            super::file::PeakAt::Anywhere => "anywhere in the tank (peak_surface_over_l)",
            super::file::PeakAt::RightWall => "at the right wall (peak_h_over_l)",
        },
        rows[nobaffle].objective,
        o.volume_cap.map(|c| format!("{c:.3e} m^3")).unwrap_or_else(|| "none".into()),
        o.baffle_force_cap.map(|c| format!("{c} N")).unwrap_or_else(|| "none".into()),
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
    let n_rep = rows
        .iter()
        .filter(|r| r.role == "candidate" && r.message.starts_with("repaired"))
        .count();
    let _ = writeln!(
        s,
        "{} candidates ran ({} failed); {} proposals the generator could not build or that exceeded the volume cap were repaired to the nearest buildable design (what changed is in the row's message in evaluations.csv; a repaired design already evaluated costs nothing) and {} could not be repaired.\n",
        ranked.len() + n_fail,
        n_fail,
        n_rep,
        n_ref
    );
    let _ = writeln!(
        s,
        "![H/L curves](hl_curves.svg)\n\nPareto front in (peak H/L, integrated sloshing, baffle volume, peak sloshing force), four projections:\n\n![volume-sloshing](pareto.svg) ![volume-peak](pareto_volume_peak.svg)\n![peak-sloshing](pareto_peak_sloshing.svg) ![volume-force](pareto_volume_force.svg)\n"
    );
}

/// One row of a candidate table.
fn line(s: &mut String, rows: &[Row], rank: String, i: usize) {
    let r = &rows[i];
    let g = r.geometry.as_ref();
    let plate = g
        .map(|g| {
            format!(
                "{} x {:.1} mm, z {:.1}-{:.1}",
                g.baffle_x.len(),
                1e3 * g.baffle_thickness,
                1e3 * g.baffle_bottom,
                1e3 * (g.baffle_bottom + g.baffle_height)
            )
        })
        .unwrap_or_else(|| format!("{} (refused)", r.vars.count));
    let holes = g
        .filter(|g| g.holes > 0)
        .map(|g| {
            if g.dim == 3 {
                format!(
                    "{} x {} of {:.1} x {:.1} @ {:.1}",
                    g.hole_rows,
                    g.holes,
                    1e3 * g.hole_length,
                    1e3 * g.hole_height,
                    1e3 * g.hole_centre_height
                )
            } else {
                format!(
                    "{} slot(s) {:.1} @ {:.1}",
                    g.hole_rows,
                    1e3 * g.hole_height,
                    1e3 * g.hole_centre_height
                )
            }
        })
        .unwrap_or_else(|| "-".into());
    let _ = writeln!(
        s,
        "| {rank} | {i} {} | {plate} | {:?} | {:.2} | {holes} | {:.3e} | {:.4} | {:.3} | {:.4} | {:.4} | {:.2} | {} | {} | {:.4} |",
        r.design,
        r.vars.mount,
        r.vars.spacing,
        r.baffle_volume_m3,
        r.peak_h_over_l,
        r.peak_tau,
        r.integrated_sloshing,
        r.peak_surface_over_l,
        r.peak_sloshing_force,
        loads(r).0,
        loads(r).1,
        r.objective
    );
}

const TABLE_HEAD: &str = "| rank | row | plates: count x thickness, z | mount | spacing p | holes: rows x count of l x h @ z (mm) | volume (m^3) | peak H/L | tau | integrated | peak surface / L | peak force (N) | baffle force (N) | baffle pressure (kPa) | J |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|";

/// A row's largest baffle force (N) and baffle pressure (kPa), "-" without baffles.
fn loads(r: &Row) -> (String, String) {
    (
        r.peak_baffle_force
            .map_or("-".into(), |f| format!("{f:.2}")),
        r.peak_baffle_pressure
            .map_or("-".into(), |p| format!("{:.2}", 1e-3 * p)),
    )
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
    let _ = writeln!(s, "{TABLE_HEAD}");
    for (k, &i) in ranked.iter().enumerate().take(15) {
        line(s, rows, (k + 1).to_string(), i);
    }
    let _ = writeln!(s, "\nReferences at the screening resolution:\n");
    let _ = writeln!(s, "{TABLE_HEAD}");
    line(s, rows, "ref".into(), nobaffle);
    for &c in compare {
        if rows[c].status == "ok" {
            line(s, rows, "ref".into(), c);
        } else {
            let _ = writeln!(
                s,
                "| ref | {c} {} | {} at this resolution: {} |||||||||||||",
                rows[c].design, rows[c].status, rows[c].message
            );
        }
    }
}

/// The stage table (each verified design and reference at both stages, with the parts of
/// the objective), the rank agreement between the stages, and the best verified design
/// against the comparison designs.
fn verification(s: &mut String, search: &SearchFile, x: &ReportInput, accel_gravity: (f64, f64)) {
    let ReportInput {
        rows,
        verified,
        compare_verified,
        order_held,
        best_verified,
        ..
    } = *x;
    let (sr, vr) = (search.screening, search.verification);
    let _ = writeln!(
        s,
        "\n## Verification at dx = {} m ({}D)\n\nEach design at the screening stage ({}D, dx = {} m) and the verification stage ({}D, dx = {} m); J is normalised by the no-baffle tank of the same stage.\n",
        vr.dx, vr.dim, sr.dim, sr.dx, vr.dim, vr.dx
    );
    let _ = writeln!(s, "| design | stage | status | peak H/L | integrated | peak surface / L | peak force (N) | baffle force (N) | baffle pressure (kPa) | volume (m^3) | J |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for &(i, iv) in verified.iter().chain(compare_verified) {
        for (stage, k) in [("screening", i), ("verification", iv)] {
            let r = &rows[k];
            let _ = writeln!(
                s,
                "| {} | {stage} | {} | {:.4} | {:.4} | {:.4} | {:.2} | {} | {} | {:.3e} | {:.4} |",
                rows[i].design,
                r.status,
                r.peak_h_over_l,
                r.integrated_sloshing,
                r.peak_surface_over_l,
                r.peak_sloshing_force,
                loads(r).0,
                loads(r).1,
                r.baffle_volume_m3,
                r.objective
            );
        }
    }
    if verified.len() > x.verified_top {
        let _ = writeln!(
            s,
            "\nThe verified candidates after the first {}: the best of another baffle count each ({}, `verify_other_counts`).",
            x.verified_top,
            verified.len() - x.verified_top
        );
    }
    let pairs: Vec<(f64, f64)> = verified
        .iter()
        .chain(compare_verified)
        .filter(|&&(i, iv)| rows[i].status == "ok" && rows[iv].status == "ok")
        .map(|&(i, iv)| (rows[i].objective, rows[iv].objective))
        .collect();
    let (a, b): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
    let _ = writeln!(
        s,
        "\nRank agreement between the stages (Spearman's rho of J over the {} designs run at both): {}. Order of the top candidates after verification: {}.",
        pairs.len(),
        crate::io::stats::spearman(&a, &b)
            .map(|r| format!("{r:.3}"))
            .unwrap_or_else(|| "not defined (fewer than 3 designs, or a constant J)".into()),
        match order_held {
            Some(true) => "held",
            Some(false) => "changed",
            None => "not tested (fewer than two candidates)",
        }
    );
    if let Some((b, bv)) = best_verified {
        let _ = writeln!(
            s,
            "\n**Best verified design: row {b} `{}`** (verification row {bv}, J {:.4}); `best.toml` and `best.vtk` are this design at the verification stage.",
            rows[b].design, rows[bv].objective
        );
        let (a, g) = accel_gravity;
        for &k in std::iter::once(&bv).chain(compare_verified.iter().map(|(_, cv)| cv)) {
            if let Some((floor, holds)) = tilt_floor(&rows[k], a, g) {
                let _ = writeln!(
                    s,
                    "\nSteady-tilt floor of `{}`'s last compartment: H/L = (h0 + (a/g) l_c/2)/L = {floor:.4}{} (its verified peak H/L {:.4}).",
                    rows[k].design,
                    if holds { "" } else { ", not a floor here: the liquid passes the last plate" },
                    rows[k].peak_h_over_l
                );
            }
        }
        for &(c, cv) in compare_verified {
            let _ = writeln!(
                s,
                "\nBest against `{}` at the verification stage: peak H/L {:.4} vs {:.4} ({:+.1} %), integrated sloshing {:.4} vs {:.4} ({:+.1} %), volume {:.3e} vs {:.3e} m^3, J {:.4} vs {:.4} ({}).",
                rows[c].design,
                rows[bv].peak_h_over_l,
                rows[cv].peak_h_over_l,
                100.0 * (rows[bv].peak_h_over_l / rows[cv].peak_h_over_l - 1.0),
                rows[bv].integrated_sloshing,
                rows[cv].integrated_sloshing,
                100.0 * (rows[bv].integrated_sloshing / rows[cv].integrated_sloshing - 1.0),
                rows[bv].baffle_volume_m3,
                rows[cv].baffle_volume_m3,
                rows[bv].objective,
                rows[cv].objective,
                rows[cv].status
            );
        }
    }
}

/// The steady tilt of the last compartment (between the last baffle and the right wall, of
/// length l_c) as a floor for the right wall's peak: held at the felt acceleration a, the liquid
/// of that compartment settles at slope a/g about its rest depth h0 (when the baffle is not
/// overtopped), so h_right = h0 + (a/g) l_c/2; a transient can overshoot it but baffles that only
/// shorten l_c cannot take the peak below it. None without baffles.
fn tilt_floor(r: &Row, accel: f64, gravity: f64) -> Option<(f64, bool)> {
    let g = r.geometry.as_ref()?;
    let last = g.baffle_x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !last.is_finite() {
        return None;
    }
    let lc = g.length - (last + 0.5 * g.baffle_thickness);
    let rise = tilt_rise(accel, gravity, lc);
    let h = g.fill_height + rise;
    // the compartment holds its liquid only if the plate reaches above that surface (floor
    // plates) or dips below the rest level (hanging plates)
    let holds = if g.baffle_bottom > 0.0 {
        g.baffle_bottom < g.fill_height - rise
    } else {
        g.baffle_height > h
    };
    Some((h / g.length, holds))
}

/// The steady tilt's rise at the downstream end of a closed compartment of length `l` (m) held
/// at the felt acceleration `accel`: the surface settles at slope a/g about the rest depth, so
/// its ends stand (a/g) l/2 above and below it.
fn tilt_rise(accel: f64, gravity: f64, l: f64) -> f64 {
    accel / gravity * 0.5 * l
}

/// The tallest solid floor plates of thickness `thickness` that `n` equally spaced baffles can
/// have at the resolution `res` within the volume `limit` (m^3), as the generator realises them
/// (heights in whole rows of dx from the tank height down); None when not even one row fits.
fn tallest_under_cap(
    base: &crate::tank::design::Design,
    n: usize,
    thickness: f64,
    res: Res,
    limit: f64,
) -> Option<Realised> {
    let mut d = base.clone();
    d.resolution.dx = res.dx;
    d.resolution.dim = res.dim;
    let b = &mut d.baffles;
    b.count = n;
    b.positions.clear();
    b.spacing = 1.0;
    b.mount = Mount::Floor;
    b.thickness = thickness;
    b.holes = 0;
    b.hole_rows = 1;
    let rows = (d.tank.height / res.dx + 1e-9).floor() as usize;
    (1..=rows).rev().find_map(|k| {
        d.baffles.height = k as f64 * res.dx;
        let (r, _) = repair(&d, None).ok()?;
        let g = realised(&r).ok()?;
        (g.baffle_x.len() == n && g.baffle_volume_m3 <= limit).then_some(g)
    })
}

/// The longest compartment of a realised tank (m): the spans between the walls and the
/// plates' faces.
fn longest_compartment(g: &Realised) -> f64 {
    let mut xs = g.baffle_x.clone();
    xs.sort_by(f64::total_cmp);
    let half = 0.5 * g.baffle_thickness;
    let mut left = 0.0_f64;
    let mut longest = 0.0_f64;
    for x in xs {
        longest = longest.max(x - half - left);
        left = x + half;
    }
    longest.max(g.length - left)
}

/// What the volume cap allows at the verification resolution, count by count: the tallest
/// equally spaced solid floor plates of the thinnest thickness of the space inside the cap,
/// and the steady tilt of their longest compartment. Held at the felt acceleration a, a closed
/// compartment of length l settles at slope a/g about the rest depth h0, so its downstream end
/// stands at h0 + (a/g) l/2; the longest compartment's (equal spacing makes it as short as it
/// can be) is a floor for the peak read anywhere in the tank while the plates stand above it.
/// The step's overshoot column is an estimate (an undamped linear oscillator under a step
/// reaches twice its static rise), not a bound.
fn cap_bounds(
    s: &mut String,
    search: &SearchFile,
    base: &crate::tank::design::Design,
    x: &ReportInput,
) {
    let Some(limit) = search.objective.volume_cap else {
        return;
    };
    let vres = search.verification;
    let (n_lo, n_hi) = search.space.count.bounds();
    let (t_lo, _) = search.space.thickness.bounds();
    let (a, gravity) = (base.excitation.acceleration, base.excitation.gravity);
    let _ = writeln!(
        s,
        "\n### What the volume cap allows at the verification dx\n\nThe tallest solid floor plates of the space's thinnest thickness ({:.1} mm) that n equally spaced baffles can have inside the cap ({limit:.3e} m^3) as the verification builds them ({}D, dx = {} m), and the steady tilt of their longest compartment: held at a = {a} m/s^2, a closed compartment of length l settles at slope a/g about the rest depth h0, so its downstream end stands at h0 + (a/g) l/2, a floor for the peak read anywhere in the tank while the plates stand above it (equal spacing makes the longest compartment as short as it can be). The last column is an estimate, not a bound: an undamped oscillator under a step overshoots to twice its static rise.\n",
        1e3 * t_lo,
        vres.dim,
        vres.dx
    );
    let _ = writeln!(s, "| n | plates: thickness x height (mm) | volume (m^3) | longest compartment (mm) | its tilted end (mm) | closed | floor: that end / L | twice the rise: end / L |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    let mut lowest: Option<(f64, usize)> = None;
    for n in (n_lo.round() as usize)..=(n_hi.round() as usize) {
        let Some(g) = tallest_under_cap(base, n, t_lo, vres, limit) else {
            let _ = writeln!(s, "| {n} | not one row inside the cap ||||||| ");
            continue;
        };
        let l = longest_compartment(&g);
        let rise = tilt_rise(a, gravity, l);
        let end = g.fill_height + rise;
        let closed = n == 0 || g.baffle_height > end;
        let floor = end / g.length;
        if closed && lowest.is_none_or(|(f, _)| floor < f) {
            lowest = Some((floor, n));
        }
        let _ = writeln!(
            s,
            "| {n} | {} | {:.3e} | {:.0} | {:.1} | {} | {} | {} |",
            if n == 0 {
                "-".to_string()
            } else {
                format!(
                    "{:.1} x {:.1}",
                    1e3 * g.baffle_thickness,
                    1e3 * g.baffle_height
                )
            },
            g.baffle_volume_m3,
            1e3 * l,
            1e3 * end,
            if closed { "yes" } else { "no: overtopped" },
            if closed {
                format!("{floor:.4}")
            } else {
                "-".into()
            },
            if closed {
                format!("{:.4}", (end + rise) / g.length)
            } else {
                "-".into()
            },
        );
    }
    if let Some((floor, n)) = lowest {
        let _ = write!(
            s,
            "\nThe lowest floor of a closed layout inside the cap: {floor:.4} (n = {n})"
        );
        for &(c, cv) in x.compare_verified {
            let p = x.rows[cv].peak_h_over_l;
            if x.rows[cv].status == "ok" && p > 0.0 {
                let _ = write!(
                    s,
                    "; {:+.1} % against `{}`'s verified peak H/L {p:.4}",
                    100.0 * (floor / p - 1.0),
                    x.rows[c].design
                );
            }
        }
        if let Some((_, bv)) = x.best_verified {
            let _ = write!(
                s,
                "; the best verified design reaches {:.4} (peak surface / L {:.4})",
                x.rows[bv].peak_h_over_l, x.rows[bv].peak_surface_over_l
            );
        }
        let _ = writeln!(s, ".");
    }
}

/// Sketches of the best verified design and of the comparison designs (verification stage).
fn sketches(
    out: &Path,
    s: &mut String,
    search: &SearchFile,
    x: &ReportInput,
    width: f64,
) -> Result<(), String> {
    let mut shown = Vec::new();
    if let Some((_, bv)) = x.best_verified {
        shown.push(bv);
    } else if let Some(b) = x.best {
        shown.push(b);
    }
    shown.extend(x.compare_verified.iter().map(|&(_, cv)| cv));
    let _ = writeln!(s, "\n## Designs\n\nTo scale, front view above the plan view; the liquid at rest in blue (verification stage, {}D dx = {} m).\n", search.verification.dim, search.verification.dx);
    for i in shown {
        if let Some(name) = sketch(out, x.rows, i, width)? {
            let _ = writeln!(s, "![{}]({name})\n", x.rows[i].design);
        }
    }
    Ok(())
}

/// Write `report.md` with its figures: `hl_curves.svg`, the Pareto projections, `convergence.svg`
/// and the design sketches.
pub(super) fn write_report(
    out: &Path,
    search: &SearchFile,
    x: &ReportInput,
    base: &crate::tank::design::Design,
) -> Result<(), String> {
    let tank_width = base.tank.width;
    let accel_gravity = (base.excitation.acceleration, base.excitation.gravity);
    hl_figure(out, search, x)?;
    pareto_figure(out, x)?;
    let mut s = String::new();
    header(&mut s, search, x);
    convergence(out, &mut s, search, x.rows)?;
    ranking(&mut s, x);
    verification(&mut s, search, x, accel_gravity);
    cap_bounds(&mut s, search, base, x);
    sketches(out, &mut s, search, x, tank_width)?;
    let _ = writeln!(s, "\nFiles: `evaluations.csv` (every evaluation), `pareto.csv`, `best.toml` (run it with `sloshing-opt eval best.toml`), `best.vtk` (open in ParaView, colour by `pressure` or `velocity`, threshold `id`), `runs/NNNN.csv` (time series of row NNNN).");
    let p = out.join("report.md");
    write_atomic(&p, s.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tank::design::Design;

    fn row_of(baffles: &str) -> Row {
        let d = Design::from_toml(
            &format!("[tank]\nlength = 0.37\nheight = 0.14\nwidth = 0.30\nfill = 0.25\n[excitation]\nacceleration = 1.6\nduration = 1.0\nend_time = 1.0\n[resolution]\ndx = 0.005\ndim = 2\n[baffles]\n{baffles}"),
            "t.toml",
        )
        .unwrap();
        let g = realised(&d).unwrap();
        Row {
            geometry: Some(g),
            ..Row::example()
        }
    }

    /// Inside the seed's volume at the verification dx (4.77e-4 m^3, 3D, 5 mm: plates of two
    /// layers, 10 mm, across the 0.3 m width) n plates stand at most floor(V / (n t W dx)) rows
    /// tall: 3 x 50 mm and 4 x 35 mm; a cap below one row of one plate allows none. Three
    /// equally spaced plates leave end compartments of L/4 - t/2 and inner ones of L/4 - t.
    #[test]
    fn the_cap_table_builds_the_tallest_plates_that_fit() {
        let d = Design::from_toml(
            "[tank]\nlength = 0.37\nheight = 0.14\nwidth = 0.30\nfill = 0.25\n[excitation]\nacceleration = 1.6\nduration = 1.0\nend_time = 1.0\n[resolution]\ndx = 0.005\ndim = 3\n",
            "t.toml",
        )
        .unwrap();
        let res = Res { dx: 0.005, dim: 3 };
        let h = |n| {
            tallest_under_cap(&d, n, 0.0075, res, 4.77e-4)
                .map(|g| (g.baffle_height, g.baffle_thickness, g.baffle_volume_m3))
        };
        for (n, want) in [(3, 0.050), (4, 0.035)] {
            let (height, t, v) = h(n).unwrap();
            assert!((height - want).abs() < 1e-9, "{n} plates: {height} m");
            assert!((t - 0.01).abs() < 1e-9 && v <= 4.77e-4, "{t} {v}");
            // one row more would not fit
            assert!(n as f64 * t * (height + 0.005) * 0.3 > 4.77e-4);
        }
        assert!(tallest_under_cap(&d, 2, 0.0075, res, 1e-6).is_none());
        let three = tallest_under_cap(&d, 3, 0.0075, res, 4.77e-4).unwrap();
        let l = longest_compartment(&three);
        assert!((l - (0.37 / 4.0 - 0.005)).abs() < 0.005 + 1e-9, "{l}");
        let none = tallest_under_cap(&d, 0, 0.0075, res, 4.77e-4).unwrap();
        assert!((longest_compartment(&none) - 0.37).abs() < 1e-9);
    }

    /// The floor is the steady tilt of the last compartment: three equally spaced plates leave
    /// L/4 - t/2 to the right wall; a plate lower than that surface does not hold it.
    #[test]
    fn tilt_floor_is_the_last_compartments_steady_tilt() {
        let (floor, holds) = tilt_floor(
            &row_of("count = 3\nheight = 0.07\nthickness = 0.01"),
            1.6,
            9.81,
        )
        .unwrap();
        let lc = 0.37 - (0.75 * 0.37 + 0.005);
        let want = (0.035 + 1.6 / 9.81 * 0.5 * lc) / 0.37;
        assert!(
            (floor - want).abs() < 0.5 * 0.005 / 0.37,
            "{floor} vs {want}"
        );
        assert!(holds);
        let (_, holds) = tilt_floor(
            &row_of("count = 3\nheight = 0.03\nthickness = 0.01"),
            1.6,
            9.81,
        )
        .unwrap();
        assert!(!holds, "a 30 mm plate is below the rest level of 35 mm");
        assert!(tilt_floor(&row_of("count = 0"), 1.6, 9.81).is_none());
    }
}
