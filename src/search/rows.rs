//! `evaluations.csv` and `pareto.csv`: one row per evaluation, written and read with the `csv`
//! crate (numbers as Rust's shortest round-trip text), and the Pareto front of the rows.

use crate::io::csv::{display, display_opt};
use crate::tank::design::Mount;
use crate::tank::eval::Sample;
use crate::tank::generator::Realised;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The design variables of a candidate (integers already rounded).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Vars {
    /// baffle count
    pub count: usize,
    /// height fraction
    pub height: f64,
    /// baffle thickness (m)
    pub thickness: f64,
    /// spacing exponent p of x_k = L (k/(count + 1))^p
    pub spacing: f64,
    /// floor or lid
    pub mount: Mount,
    /// holes per row
    pub holes: usize,
    /// rows of holes
    pub hole_rows: usize,
    /// hole length (m)
    pub hole_length: f64,
    /// hole height (m)
    pub hole_height: f64,
    /// hole centre height of the lowest row (m)
    pub hole_centre_height: f64,
}

impl Default for Vars {
    /// No baffle; the design defaults for the rest.
    fn default() -> Self {
        Vars {
            count: 0,
            height: 0.0,
            thickness: 0.01,
            spacing: 1.0,
            mount: Mount::Floor,
            holes: 0,
            hole_rows: 1,
            hole_length: 0.0,
            hole_height: 0.0,
            hole_centre_height: 0.0,
        }
    }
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
    /// baffle volume at the row's own resolution (m^3)
    pub baffle_volume_m3: f64,
    /// baffle volume of the design realised at the verification resolution (m^3), the
    /// volume the verified design will have: what the volume cap and the objective's volume
    /// term judge at every stage
    pub final_volume_m3: f64,
    /// peak H/L
    pub peak_h_over_l: f64,
    /// tau of the peak
    pub peak_tau: f64,
    /// H/L at rest
    pub rest_h_over_l: f64,
    /// integrated sloshing
    pub integrated_sloshing: f64,
    /// highest free surface anywhere in the tank over L
    pub peak_surface_over_l: f64,
    /// largest horizontal sloshing force on the tank (N)
    pub peak_sloshing_force: f64,
    /// largest horizontal force on one baffle (N); None without baffles (or in rows written
    /// before baffle loads were recorded)
    pub peak_baffle_force: Option<f64>,
    /// highest pressure on a baffle (Pa); None as for the force
    pub peak_baffle_pressure: Option<f64>,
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

/// The columns of evaluations.csv, in order.
#[derive(Serialize, Deserialize, Default)]
struct CsvRow {
    index: usize,
    role: String,
    design: String,
    count: usize,
    #[serde(serialize_with = "display")]
    height_fraction: f64,
    #[serde(serialize_with = "display")]
    thickness: f64,
    #[serde(serialize_with = "display")]
    spacing: f64,
    mount: Mount,
    holes: usize,
    hole_rows: usize,
    #[serde(serialize_with = "display")]
    hole_length: f64,
    #[serde(serialize_with = "display")]
    hole_height: f64,
    #[serde(serialize_with = "display")]
    hole_centre_height: f64,
    realised_count: Option<usize>,
    #[serde(serialize_with = "display_opt")]
    realised_height: Option<f64>,
    #[serde(serialize_with = "display_opt")]
    realised_bottom: Option<f64>,
    #[serde(serialize_with = "display_opt")]
    realised_thickness: Option<f64>,
    realised_hole_rows: Option<usize>,
    #[serde(serialize_with = "display_opt")]
    realised_hole_length: Option<f64>,
    #[serde(serialize_with = "display_opt")]
    realised_hole_height: Option<f64>,
    #[serde(serialize_with = "display_opt")]
    realised_hole_centre_height: Option<f64>,
    #[serde(serialize_with = "display")]
    baffle_volume_m3: f64,
    #[serde(serialize_with = "display")]
    final_volume_m3: f64,
    #[serde(serialize_with = "display")]
    peak_h_over_l: f64,
    #[serde(serialize_with = "display")]
    peak_tau: f64,
    #[serde(serialize_with = "display")]
    rest_h_over_l: f64,
    #[serde(serialize_with = "display")]
    integrated_sloshing: f64,
    #[serde(serialize_with = "display")]
    peak_surface_over_l: f64,
    #[serde(serialize_with = "display")]
    peak_sloshing_force: f64,
    #[serde(serialize_with = "display_opt", default)]
    peak_baffle_force: Option<f64>,
    #[serde(serialize_with = "display_opt", default)]
    peak_baffle_pressure: Option<f64>,
    #[serde(serialize_with = "display")]
    objective: f64,
    status: String,
    message: String,
    #[serde(serialize_with = "display")]
    dx: f64,
    dim: usize,
    #[serde(serialize_with = "display")]
    wall_seconds: f64,
    key: String,
    /// the realised geometry as JSON (empty when refused)
    geometry: String,
}

impl CsvRow {
    /// What a whole row has: a known status, a geometry that reads back (or none), finite
    /// figures where the run was ok.
    fn check(&self) -> Result<(), String> {
        if !["ok", "refused", "failed"].contains(&self.status.as_str()) {
            return Err(format!(
                "status '{}' is not ok, refused or failed",
                self.status
            ));
        }
        if !self.geometry.is_empty() && serde_json::from_str::<Realised>(&self.geometry).is_err() {
            return Err("the geometry column does not read back (a torn row?)".into());
        }
        let figures = [
            self.peak_h_over_l,
            self.rest_h_over_l,
            self.integrated_sloshing,
            self.objective,
        ];
        if self.status == "ok" && figures.iter().any(|v| !v.is_finite()) {
            return Err("an ok row with a missing figure".into());
        }
        Ok(())
    }
}

impl Row {
    fn to_csv(&self, index: usize) -> CsvRow {
        let g = self.geometry.as_ref();
        let v = &self.vars;
        CsvRow {
            index,
            role: self.role.clone(),
            design: self.design.clone(),
            count: v.count,
            height_fraction: v.height,
            thickness: v.thickness,
            spacing: v.spacing,
            mount: v.mount,
            holes: v.holes,
            hole_rows: v.hole_rows,
            hole_length: v.hole_length,
            hole_height: v.hole_height,
            hole_centre_height: v.hole_centre_height,
            realised_count: g.map(|g| g.baffle_x.len()),
            realised_height: g.map(|g| g.baffle_height),
            realised_bottom: g.map(|g| g.baffle_bottom),
            realised_thickness: g.map(|g| g.baffle_thickness),
            realised_hole_rows: g.map(|g| g.hole_rows),
            realised_hole_length: g.map(|g| g.hole_length),
            realised_hole_height: g.map(|g| g.hole_height),
            realised_hole_centre_height: g.map(|g| g.hole_centre_height),
            baffle_volume_m3: self.baffle_volume_m3,
            final_volume_m3: self.final_volume_m3,
            peak_h_over_l: self.peak_h_over_l,
            peak_tau: self.peak_tau,
            rest_h_over_l: self.rest_h_over_l,
            integrated_sloshing: self.integrated_sloshing,
            peak_surface_over_l: self.peak_surface_over_l,
            peak_sloshing_force: self.peak_sloshing_force,
            peak_baffle_force: self.peak_baffle_force,
            peak_baffle_pressure: self.peak_baffle_pressure,
            objective: self.objective,
            status: self.status.clone(),
            message: self.message.clone(),
            dx: self.dx,
            dim: self.dim,
            wall_seconds: self.wall_seconds,
            key: self.key.clone(),
            geometry: g
                .and_then(|g| serde_json::to_string(g).ok())
                .unwrap_or_default(),
        }
    }

    fn from_csv(c: CsvRow) -> Row {
        Row {
            role: c.role,
            design: c.design,
            vars: Vars {
                count: c.count,
                height: c.height_fraction,
                thickness: c.thickness,
                spacing: c.spacing,
                mount: c.mount,
                holes: c.holes,
                hole_rows: c.hole_rows,
                hole_length: c.hole_length,
                hole_height: c.hole_height,
                hole_centre_height: c.hole_centre_height,
            },
            geometry: serde_json::from_str(&c.geometry).ok(),
            baffle_volume_m3: c.baffle_volume_m3,
            final_volume_m3: c.final_volume_m3,
            peak_h_over_l: c.peak_h_over_l,
            peak_tau: c.peak_tau,
            rest_h_over_l: c.rest_h_over_l,
            integrated_sloshing: c.integrated_sloshing,
            peak_surface_over_l: c.peak_surface_over_l,
            peak_sloshing_force: c.peak_sloshing_force,
            peak_baffle_force: c.peak_baffle_force,
            peak_baffle_pressure: c.peak_baffle_pressure,
            objective: c.objective,
            status: c.status,
            message: c.message,
            dx: c.dx,
            dim: c.dim,
            wall_seconds: c.wall_seconds,
            key: c.key,
        }
    }
}

#[cfg(test)]
impl Row {
    /// An ok 2D row at dx = 5 mm with every figure 0, for tests to fill in.
    pub(crate) fn example() -> Row {
        Row {
            role: "verification".into(),
            design: "x".into(),
            vars: Vars::default(),
            geometry: None,
            baffle_volume_m3: 0.0,
            final_volume_m3: 0.0,
            peak_h_over_l: 0.0,
            peak_tau: 0.0,
            rest_h_over_l: 0.0,
            integrated_sloshing: 0.0,
            peak_surface_over_l: 0.0,
            peak_sloshing_force: 0.0,
            peak_baffle_force: None,
            peak_baffle_pressure: None,
            objective: 0.0,
            status: "ok".into(),
            message: String::new(),
            dx: 0.005,
            dim: 2,
            wall_seconds: 0.0,
            key: String::new(),
        }
    }
}

/// Write the rows `pick` (indices into `rows`) to `path` atomically.
pub fn write_rows(
    path: &Path,
    rows: &[Row],
    pick: impl Iterator<Item = usize>,
) -> Result<(), String> {
    let csv: Vec<CsvRow> = pick.map(|i| rows[i].to_csv(i)).collect();
    crate::io::csv::write(path, &csv).map_err(|e| format!("{}: {e}", path.display()))
}

/// The roles a row of evaluations.csv can have.
pub const ROLES: [&str; 3] = ["reference", "candidate", "verification"];

/// What `--resume` found in an evaluations.csv.
#[derive(Debug, Default)]
pub struct Resumed {
    /// the rows, in order
    pub rows: Vec<Row>,
    /// the line of a torn last row that was dropped (it is evaluated again)
    pub dropped_last: Option<u64>,
}

/// Read the rows of an evaluations.csv (for --resume). A last row that does not parse (a torn
/// write) is dropped and evaluated again; any other bad row, or an unknown role, is an error
/// naming the file and the line.
pub fn read_rows(path: &Path) -> Result<Resumed, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let headers = r
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let mut records = Vec::new();
    for rec in r.records() {
        records.push(rec);
    }
    let mut out = Resumed::default();
    let n = records.len();
    for (k, rec) in records.into_iter().enumerate() {
        let parsed = rec
            .map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                format!("line {line}: {e}")
            })
            .and_then(|rec| {
                let line = rec.position().map_or(0, |p| p.line());
                let c = rec
                    .deserialize::<CsvRow>(Some(&headers))
                    .map_err(|e| format!("line {line}: {e}"))?;
                c.check().map_err(|e| format!("line {line}: {e}"))?;
                Ok((line, c))
            });
        match parsed {
            Ok((line, c)) => {
                if !ROLES.contains(&c.role.as_str()) {
                    return Err(format!(
                        "{}: line {line}: role '{}' is not one of {}",
                        path.display(),
                        c.role,
                        ROLES.join(", ")
                    ));
                }
                out.rows.push(Row::from_csv(c));
            }
            Err(e) if k + 1 == n => {
                // the last row only: torn by a kill during a write
                out.dropped_last = Some(k as u64 + 2);
                let _ = e;
            }
            Err(e) => {
                return Err(format!(
                "{}: {e}: not a row of evaluations.csv (delete the file or choose another --out)",
                path.display()
            ))
            }
        }
    }
    Ok(out)
}

/// Indices of the non-dominated screening rows (candidates and references, status ok, their
/// baffle force within `force_cap` when there is one) in (integrated sloshing, peak H/L, baffle
/// volume, peak sloshing force), all minimised.
pub fn pareto_front(rows: &[Row], force_cap: Option<f64>) -> Vec<usize> {
    let within = |r: &Row| match (force_cap, r.peak_baffle_force) {
        (Some(cap), Some(f)) => f <= cap,
        _ => true,
    };
    let pts: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].status == "ok" && rows[i].role != "verification" && within(&rows[i]))
        .collect();
    let f = |i: usize| {
        [
            rows[i].integrated_sloshing,
            rows[i].peak_h_over_l,
            rows[i].baffle_volume_m3,
            rows[i].peak_sloshing_force,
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

/// Write the Pareto rows to `out/pareto.csv`.
pub fn write_pareto(out: &Path, rows: &[Row], pareto: &[usize]) -> Result<(), String> {
    write_rows(&out.join("pareto.csv"), rows, pareto.iter().copied())
}

/// The time series of evaluation `idx` (`runs/NNNN.csv`); empty when it is missing.
pub fn load_series(out: &Path, idx: usize) -> Vec<Sample> {
    let p = out.join("runs").join(format!("{idx:04}.csv"));
    crate::io::csv::read(&p).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_keeps_non_dominated_rows() {
        let mk = |s: f64, p: f64, v: f64| Row {
            role: "candidate".into(),
            vars: Vars {
                count: 1,
                height: 0.5,
                ..Vars::default()
            },
            baffle_volume_m3: v,
            peak_h_over_l: p,
            rest_h_over_l: 0.1,
            integrated_sloshing: s,
            peak_surface_over_l: p,
            ..Row::example()
        };
        let mut rows = vec![
            mk(1.0, 0.2, 0.0),
            mk(0.5, 0.15, 1.0),
            mk(0.6, 0.16, 1.5),
            mk(0.4, 0.3, 2.0),
        ];
        assert_eq!(pareto_front(&rows, None), vec![0, 1, 3]);
        // a candidate over the baffle force cap is not a design one can pick: row 2 is no
        // longer dominated once row 1 is out
        rows[1].peak_baffle_force = Some(5.0);
        rows[2].peak_baffle_force = Some(1.0);
        assert_eq!(pareto_front(&rows, Some(2.0)), vec![0, 2, 3]);
        assert_eq!(pareto_front(&rows, None), vec![0, 1, 3]);
    }

    /// A folder written before baffle loads were recorded still resumes: its rows read back
    /// with no baffle loads (five rows of the shipped search's evaluations.csv of session 7,
    /// commit 9f69a87, which had no baffle-load columns).
    #[test]
    fn rows_without_baffle_load_columns_read_back() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/search/evaluations-before-baffle-loads.csv");
        let head = std::fs::read_to_string(&p).unwrap();
        assert!(!head.lines().next().unwrap().contains("peak_baffle_force"));
        let r = read_rows(&p).unwrap();
        assert!(r.rows.len() == 5 && r.dropped_last.is_none());
        assert_eq!(r.rows[3].role, "verification");
        assert!(r
            .rows
            .iter()
            .all(|x| x.peak_baffle_force.is_none() && x.peak_baffle_pressure.is_none()));
    }
}
