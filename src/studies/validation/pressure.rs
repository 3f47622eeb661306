//! Wall pressure of a dam break against measurement (issue 19): Buchner's (2002) MARIN dam
//! break, a column H high and 2H wide hitting the far wall, where sensors P1 and P2 measured the
//! pressure. The density diffusion terms (and particle shifting) are compared on the first impact, the pressure after
//! it, the sensors' sample-to-sample noise and the run time. Times are t sqrt(g/H), pressures
//! p / (rho0 g H).

use super::common::{interpolate, read_columns, run_scene_with, stopped_lines, write};
use crate::io::csv::{fixed, Table};
use crate::io::plot::{self, Series};
use crate::scene::Scene;
use crate::sph::solver::Diffusion;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// Column height of the case (m).
const H: f64 = 0.6;
const G: f64 = 9.81;
/// The first impact at P1 is looked for in t sqrt(g/H) in this window.
const IMPACT: (f64, f64) = (2.0, 3.5);
/// The pressure after the impact (a slowly falling plateau): mean and noise over this window.
const AFTER: (f64, f64) = (3.5, 5.0);
/// The run-up's pressure peak at P2 is looked for in this window.
const RUNUP: (f64, f64) = (4.0, 6.5);
/// The second impact at P1 (the run-up falling back) is looked for in this window.
const SECOND: (f64, f64) = (5.5, 6.5);

/// A density diffusion variant compared.
#[derive(Clone, Copy, Debug)]
pub struct Variant {
    /// label in the report
    pub label: &'static str,
    /// the diffusion term
    pub diffusion: Diffusion,
    /// its coefficient delta (0: none)
    pub delta: f64,
    /// the particle shifting coefficient A (0: none; `[solver] shifting`)
    pub shifting: f64,
}

/// The variants compared: Fourtakas's term (the default of scenes and designs), Molteni and
/// Colagrossi's, none, Antuono's renormalised term, and Fourtakas's with Lind's particle
/// shifting (each added last, so that the curves of the others keep their file numbers).
pub fn variants() -> Vec<Variant> {
    vec![
        Variant {
            label: "Fourtakas, delta 0.1 (default)",
            diffusion: Diffusion::Fourtakas,
            delta: 0.1,
            shifting: 0.0,
        },
        Variant {
            label: "Molteni-Colagrossi, delta 0.1",
            diffusion: Diffusion::MolteniColagrossi,
            delta: 0.1,
            shifting: 0.0,
        },
        Variant {
            label: "no diffusion",
            diffusion: Diffusion::Fourtakas,
            delta: 0.0,
            shifting: 0.0,
        },
        Variant {
            label: "Antuono (renormalised), delta 0.1",
            diffusion: Diffusion::Antuono,
            delta: 0.1,
            shifting: 0.0,
        },
        Variant {
            label: "Fourtakas, delta 0.1, shifting A = 2",
            diffusion: Diffusion::Fourtakas,
            delta: 0.1,
            shifting: 2.0,
        },
    ]
}

/// Figures of one sensor's curve (dimensionless).
#[derive(Clone, Copy, Debug, Serialize, Default)]
pub struct SensorFigures {
    /// first time the pressure reaches 0.1 rho g H
    pub arrival: Option<f64>,
    /// the highest pressure in the peak's window
    pub peak: f64,
    /// its time
    pub peak_time: f64,
    /// the mean pressure over the window after the impact (P1) or the run-up window (P2)
    pub mean_after: f64,
}

/// One variant's run.
#[derive(Clone, Debug, Serialize)]
pub struct PressureResult {
    /// the diffusion variant
    pub variant: String,
    /// particle spacing (m)
    pub dx: f64,
    /// all particles
    pub particles: usize,
    /// steps
    pub steps: u64,
    /// wall seconds
    pub wall_seconds: f64,
    /// ok or unstable
    pub status: String,
    /// diagnosis of an unstable run
    pub failure: Option<String>,
    /// largest |volume drift|
    pub max_volume_drift: f64,
    /// P1's figures
    pub p1: SensorFigures,
    /// P2's figures
    pub p2: SensorFigures,
    /// P1's second impact (the run-up falling back): the highest P1 for t* in [5.5, 6.5]
    pub p1_second: SensorFigures,
    /// RMS of P1's difference between successive samples over the window after the impact
    /// (rho g H)
    pub p1_noise: f64,
    /// RMS difference of P1 from the measurement over t sqrt(g/H) in [2, 7.3], the simulated
    /// curve averaged over 0.05 either side of each measured point (rho g H)
    pub p1_rms_error: f64,
    /// (t*, P1*, P2*)
    #[serde(skip)]
    pub curve: Vec<(f64, f64, f64)>,
}

/// The measured curves, dimensionless: (P1, P2).
pub type Measured = (Vec<(f64, f64)>, Vec<(f64, f64)>);

/// Read the measured curves from `data`.
pub fn measured(data: &Path) -> Result<Measured, String> {
    let p1 = read_columns(
        &data.join("buchner_2002_dambreak_wall_pressure_p1_trixiparticles_digitized.csv"),
        "time",
        "P1",
    )?;
    let p2 = read_columns(
        &data.join("buchner_2002_dambreak_wall_pressure_p2_trixiparticles_digitized.csv"),
        "time",
        "P2",
    )?;
    Ok((p1, p2))
}

/// Figures of a curve of (t*, p*): arrival at 0.1, the peak in `peak_window`, the mean over
/// `mean_window` (the average of the linear interpolation, so measured points that crowd a
/// part of the window do not weigh more).
pub fn figures(
    curve: &[(f64, f64)],
    peak_window: (f64, f64),
    mean_window: (f64, f64),
) -> SensorFigures {
    let arrival = curve
        .windows(2)
        .find(|w| w[0].1 < 0.1 && w[1].1 >= 0.1)
        .map(|w| w[0].0 + (w[1].0 - w[0].0) * (0.1 - w[0].1) / (w[1].1 - w[0].1));
    let (peak_time, peak) = curve
        .iter()
        .filter(|p| p.0 >= peak_window.0 && p.0 <= peak_window.1)
        .fold(
            (f64::NAN, f64::NEG_INFINITY),
            |a, &p| if p.1 > a.1 { p } else { a },
        );
    let n = 200;
    let vals: Vec<f64> = (0..=n)
        .filter_map(|k| {
            let t = mean_window.0 + (mean_window.1 - mean_window.0) * k as f64 / n as f64;
            interpolate(curve, t)
        })
        .collect();
    let mean_after = if vals.is_empty() {
        f64::NAN
    } else {
        vals.iter().sum::<f64>() / vals.len() as f64
    };
    SensorFigures {
        arrival,
        peak,
        peak_time,
        mean_after,
    }
}

/// RMS of the difference between successive values of a curve over a window.
pub fn successive_noise(curve: &[(f64, f64)], window: (f64, f64)) -> f64 {
    let v: Vec<f64> = curve
        .iter()
        .filter(|p| p.0 >= window.0 && p.0 <= window.1)
        .map(|p| p.1)
        .collect();
    if v.len() < 2 {
        return f64::NAN;
    }
    let s: f64 = v.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
    (s / (v.len() - 1) as f64).sqrt()
}

/// RMS difference of a simulated curve (averaged over `half` either side of each point) from
/// measured points with t in `window`.
fn rms_error(sim: &[(f64, f64)], meas: &[(f64, f64)], window: (f64, f64), half: f64) -> f64 {
    let d: Vec<f64> = meas
        .iter()
        .filter(|m| m.0 >= window.0 && m.0 <= window.1)
        .filter_map(|m| {
            let near: Vec<f64> = sim
                .iter()
                .filter(|s| (s.0 - m.0).abs() <= half)
                .map(|s| s.1)
                .collect();
            (!near.is_empty()).then(|| near.iter().sum::<f64>() / near.len() as f64 - m.1)
        })
        .collect();
    if d.is_empty() {
        return f64::NAN;
    }
    (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
}

/// Run the scene with one diffusion variant (at `dx` when given) in `work` (removed
/// afterwards) and measure its sensors against `meas`.
pub fn pressure_run(
    scene_path: &Path,
    dx: Option<f64>,
    v: Variant,
    meas: &Measured,
    work: &Path,
) -> Result<PressureResult, String> {
    let (scene, s) = run_scene_with(scene_path, dx, work, |o| {
        o.diffusion = Some(v.diffusion);
        o.delta = v.delta;
        o.shifting = (v.shifting > 0.0).then_some(v.shifting);
    })?;
    let p = work.join("sensors.csv");
    let t = Table::read(&p)?;
    let (i1, i2) = (t.column("P1", &p)?, t.column("P2", &p)?);
    let (ts, p1, p2) = (t.numbers(0, &p)?, t.numbers(i1, &p)?, t.numbers(i2, &p)?);
    let _ = std::fs::remove_dir_all(work);
    let (tn, pn) = ((G / H).sqrt(), scene.solver.rho0 * G * H);
    let curve: Vec<(f64, f64, f64)> = (0..ts.len())
        .map(|k| (ts[k] * tn, p1[k] / pn, p2[k] / pn))
        .collect();
    let c1: Vec<(f64, f64)> = curve.iter().map(|c| (c.0, c.1)).collect();
    let c2: Vec<(f64, f64)> = curve.iter().map(|c| (c.0, c.2)).collect();
    Ok(PressureResult {
        variant: v.label.to_string(),
        dx: scene.dx,
        particles: s.fluid_particles + s.boundary_particles,
        steps: s.steps,
        wall_seconds: s.wall_seconds,
        status: s.status.clone(),
        failure: s.failure.clone(),
        max_volume_drift: s.max_volume_drift,
        p1: figures(&c1, IMPACT, AFTER),
        p2: figures(&c2, RUNUP, RUNUP),
        p1_second: figures(&c1, SECOND, SECOND),
        p1_noise: successive_noise(&c1, AFTER),
        p1_rms_error: rms_error(&c1, &meas.0, (2.0, 7.3), 0.05),
        curve,
    })
}

/// One row of a run's `sensors-K.csv`.
#[derive(Serialize, Default)]
struct CurveRow {
    #[serde(serialize_with = "fixed::<4, _>")]
    t_star: f64,
    #[serde(serialize_with = "fixed::<5, _>")]
    p1_star: f64,
    #[serde(serialize_with = "fixed::<5, _>")]
    p2_star: f64,
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.3}")).unwrap_or("-".into())
}

/// The P1 and P2 charts of every variant against the measured curves (`p1.svg`, `p2.svg`).
fn write_charts(out: &Path, results: &[PressureResult], meas: &Measured) -> Result<(), String> {
    for (name, pick, m) in [("p1", 1usize, &meas.0), ("p2", 2usize, &meas.1)] {
        let mut series: Vec<Series> = results
            .iter()
            .enumerate()
            .map(|(k, r)| Series {
                label: r.variant.clone(),
                points: r
                    .curve
                    .iter()
                    .filter(|c| c.0 >= 1.5)
                    .map(|c| (c.0, if pick == 1 { c.1 } else { c.2 }))
                    .collect(),
                markers: false,
                colour: plot::colour(k + 1),
            })
            .collect();
        series.push(Series {
            label: "Buchner 2002 (measured)".into(),
            points: m.clone(),
            markers: true,
            colour: plot::colour(0),
        });
        write(
            out,
            &format!("{name}.svg"),
            &plot::chart(
                &format!("Dam break: pressure at sensor {}", name.to_uppercase()),
                "t sqrt(g/H) (-)",
                "p / (rho g H) (-)",
                &series,
            ),
        )?;
    }
    Ok(())
}

/// `summary.csv`: one row per variant.
fn summary_table(results: &[PressureResult]) -> Table {
    let mut summary = Table {
        header: "variant,dx,particles,steps,wall_seconds,status,p1_arrival,p1_peak,p1_peak_time,p1_mean_after,p1_noise,p1_rms_error,p1_second_peak,p1_second_time,p2_peak,p2_peak_time,max_volume_drift"
            .split(',')
            .map(String::from)
            .collect(),
        rows: Vec::new(),
    };
    for r in results {
        summary.rows.push(vec![
            r.variant.clone(),
            r.dx.to_string(),
            r.particles.to_string(),
            r.steps.to_string(),
            format!("{:.3}", r.wall_seconds),
            r.status.clone(),
            opt(r.p1.arrival),
            format!("{:.4}", r.p1.peak),
            format!("{:.4}", r.p1.peak_time),
            format!("{:.4}", r.p1.mean_after),
            format!("{:.4}", r.p1_noise),
            format!("{:.4}", r.p1_rms_error),
            format!("{:.4}", r.p1_second.peak),
            format!("{:.4}", r.p1_second.peak_time),
            format!("{:.4}", r.p2.peak),
            format!("{:.4}", r.p2.peak_time),
            format!("{:.3e}", r.max_volume_drift),
        ]);
    }
    summary
}

/// Run every variant; write report.md, summary.csv, sensors-K.csv and p1.svg / p2.svg into
/// `out`.
pub fn pressure_report(
    scene_path: &Path,
    dx: Option<f64>,
    data: &Path,
    out: &Path,
    quiet: bool,
    command: &str,
) -> Result<Vec<PressureResult>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let meas = measured(data)?;
    let dim = Scene::from_file(scene_path).map_err(|e| e.to_string())?.dim;
    let mut results = Vec::new();
    for (k, v) in variants().into_iter().enumerate() {
        let r = pressure_run(scene_path, dx, v, &meas, &out.join(format!("run-{k}")))?;
        if !quiet {
            eprintln!(
                "pressure-{dim}d, {}: P1 peak {:.3} at {:.3}, after {:.3}, noise {:.3}, {:.1} s",
                r.variant, r.p1.peak, r.p1.peak_time, r.p1.mean_after, r.p1_noise, r.wall_seconds
            );
        }
        let rows: Vec<CurveRow> = r
            .curve
            .iter()
            .map(|c| CurveRow {
                t_star: c.0,
                p1_star: c.1,
                p2_star: c.2,
            })
            .collect();
        let p = out.join(format!("sensors-{k}.csv"));
        crate::io::csv::write(&p, &rows).map_err(|e| format!("{}: {e}", p.display()))?;
        results.push(r);
    }
    let m1 = figures(&meas.0, IMPACT, AFTER);
    let m2 = figures(&meas.1, RUNUP, RUNUP);
    let ms = figures(&meas.0, SECOND, SECOND);
    write_charts(out, &results, &meas)?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Dam-break wall pressure against measurement (Buchner 2002), {dim}D\n"
    );
    let _ = writeln!(
        md,
        "Scene `{}`: a column H = {H} m high and 2H wide at the left wall of a tank 3.22 m long, released at t = 0 (no gate){}; sensors on the right wall's face, P1 centred 0.16 m and P2 0.584 m above the floor, each read as the mean of the liquid's pressure extrapolated to points dx/2 apart over a 9 mm face (`[[sensor]]`, docs/scene-format.md), at 2 kHz. dx = H/{:.0}, c0 = 15 sqrt(2 g H) = 21 sqrt(g H), rate density, cubic spline. Reproduce with `{command}`.\n",
        scene_path.display(),
        if dim == 3 {
            ", a slice between two symmetry planes"
        } else {
            ""
        },
        H / results[0].dx
    );
    let _ = writeln!(md, "Measured: Buchner's MARIN experiment as digitised by the TrixiParticles developers (provenance in the data files' headers); the sensor positions are TrixiParticles' model of it, the experiment's own sensor size and sampling rate were not checked against the thesis. Times t* = t sqrt(g/H), pressures p* = p/(rho g H). Arrival: first t* with p* >= 0.1. First impact: the highest P1 for t* in [{}, {}]. After the impact: the mean of P1 over t* in [{}, {}] (a slowly falling plateau); noise: the RMS of the difference between successive 2 kHz samples of P1 over the same window, in rho g H. RMS error: P1 against the measured points for t* in [2, 7.3], the simulated curve averaged over 0.05 either side of each point. Second impact: the highest P1 for t* in [{}, {}] (the run-up falling back). P2: the highest pressure of the run-up for t* in [{}, {}]. The peaks are single 2 kHz readings.\n", IMPACT.0, IMPACT.1, AFTER.0, AFTER.1, SECOND.0, SECOND.1, RUNUP.0, RUNUP.1);
    let _ = writeln!(md, "| variant | P1 arrival | P1 first impact (t*) | P1 after the impact | P1 noise | P1 RMS error | P1 second impact (t*) | P2 peak (t*) | volume drift | steps | wall time (s) | status |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let _ = writeln!(
        md,
        "| measured | {} | {:.3} ({:.2}) | {:.3} | - | - | {:.3} ({:.2}) | {:.3} ({:.2}) | - | - | - | - |",
        opt(m1.arrival),
        m1.peak,
        m1.peak_time,
        m1.mean_after,
        ms.peak,
        ms.peak_time,
        m2.peak,
        m2.peak_time
    );
    for r in &results {
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} ({:.2}) | {:.3} ({:+.1} %) | {:.3} | {:.3} | {:.3} ({:.2}) | {:.3} ({:.2}) | {:.1e} | {} | {:.1} | {} |",
            r.variant,
            opt(r.p1.arrival),
            r.p1.peak,
            r.p1.peak_time,
            r.p1.mean_after,
            100.0 * (r.p1.mean_after / m1.mean_after - 1.0),
            r.p1_noise,
            r.p1_rms_error,
            r.p1_second.peak,
            r.p1_second.peak_time,
            r.p2.peak,
            r.p2.peak_time,
            r.max_volume_drift,
            r.steps,
            r.wall_seconds,
            r.status
        );
    }
    stopped_lines(
        &mut md,
        results.iter().map(|r| (r.variant.as_str(), &r.failure)),
    );
    let _ = writeln!(md, "\n![P1](p1.svg)\n\n![P2](p2.svg)\n\nCurves: `sensors-K.csv` (t*, P1*, P2*), K the row of the table from 0 (the measured row not counted).");
    let p = out.join("summary.csv");
    summary_table(&results)
        .write(&p)
        .map_err(|e| format!("{}: {e}", p.display()))?;
    write(out, "report.md", &md)?;
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_find_arrival_peak_mean_and_noise() {
        // a ramp from 0 to 1 over t in [1, 2], then 1 with +-0.1 alternating
        let mut c = vec![(0.0, 0.0), (1.0, 0.0), (2.0, 1.0)];
        for k in 1..=20 {
            c.push((
                2.0 + 0.1 * k as f64,
                1.0 + if k % 2 == 0 { 0.1 } else { -0.1 },
            ));
        }
        let f = figures(&c, (1.5, 5.0), (2.05, 3.95));
        assert!((f.arrival.unwrap() - 1.1).abs() < 1e-12);
        assert!((f.peak - 1.1).abs() < 1e-12 && (f.peak_time - 2.2).abs() < 1e-12);
        assert!((f.mean_after - 1.0).abs() < 0.02, "{}", f.mean_after);
        assert!((successive_noise(&c, (2.05, 4.0)) - 0.2).abs() < 1e-12);
    }
}
