//! Who runs the simulations of a search: this process, one after another ([`Local`]), or the
//! worker ranks of an MPI job (`mpi` feature, [`super::farm`]). Either way the evaluator hands
//! over a batch of designs and gets back each one's [`Measured`] in any order; it stores them in
//! the batch's order, so the rows of `evaluations.csv` do not depend on who ran them or when
//! each finished.

use crate::sph::run::Progress;
use crate::tank::design::Design;
use crate::tank::eval::{run_design, EvalError, RunOptions};
use serde::{Deserialize, Deserializer, Serialize};

/// One simulation to run: a design at its resolution, whether to keep its particles at the
/// peak, and the wall-clock limit of the run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Task {
    /// the design, at the resolution to run
    pub design: Design,
    /// keep all particles at the instant of peak H/L (legacy VTK bytes in the result)
    pub capture: bool,
    /// stop the run as failed after this many wall seconds (None: no limit)
    pub time_limit: Option<f64>,
}

/// A missing figure (NaN) travels as JSON null and reads back as NaN.
fn nan_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::NAN))
}

/// What a run gives the search: the figures of its row, the time series and the optional
/// peak snapshot. Serialised (JSON, numbers round-trip exactly) between MPI ranks.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct Measured {
    /// peak H/L at the right wall
    #[serde(deserialize_with = "nan_null")]
    pub peak_h_over_l: f64,
    /// tau of the peak
    #[serde(deserialize_with = "nan_null")]
    pub peak_tau: f64,
    /// H/L at rest
    #[serde(deserialize_with = "nan_null")]
    pub rest_h_over_l: f64,
    /// integrated sloshing
    #[serde(deserialize_with = "nan_null")]
    pub integrated_sloshing: f64,
    /// highest free surface anywhere over L
    #[serde(deserialize_with = "nan_null")]
    pub peak_surface_over_l: f64,
    /// peak sloshing force (N)
    #[serde(deserialize_with = "nan_null")]
    pub peak_sloshing_force: f64,
    /// the largest horizontal force on one baffle (N); None without baffles
    #[serde(default)]
    pub peak_baffle_force: Option<f64>,
    /// the highest pressure on a baffle's particles (Pa); None without baffles
    #[serde(default)]
    pub peak_baffle_pressure: Option<f64>,
    /// wall seconds of the run
    #[serde(deserialize_with = "nan_null")]
    pub wall_seconds: f64,
    /// why the run stopped early (an instability, or the time limit); None when it finished
    pub failure: Option<String>,
    /// refused by a check that needs the particles (the ceiling of steps): nothing ran
    pub refused: Option<String>,
    /// the time series as `runs/NNNN.csv` holds it (empty when nothing ran)
    pub series_csv: String,
    /// all particles at the instant of peak H/L, as legacy binary VTK (with `capture`); not
    /// part of the JSON (MPI sends it as a second message)
    #[serde(skip)]
    pub snapshot: Option<Vec<u8>>,
}

/// Run one task in this process (what every runner does with a task, here or on a worker
/// rank). `Err` only for what stops a search: a result that cannot be written or encoded.
pub fn run_task(task: &Task) -> Result<Measured, String> {
    let opts = RunOptions {
        capture_peak: task.capture,
        progress: Progress::Quiet,
        time_limit: task.time_limit,
        ..RunOptions::default()
    };
    let nan = f64::NAN;
    let out = match run_design(&task.design, &opts) {
        Ok(out) => out,
        Err(EvalError::Design(e)) => {
            return Ok(Measured {
                refused: Some(e.message),
                ..Measured::nothing()
            })
        }
        Err(EvalError::TimeLimit(m)) => {
            return Ok(Measured {
                failure: Some(m),
                wall_seconds: task.time_limit.unwrap_or(nan),
                ..Measured::nothing()
            })
        }
        Err(e) => return Err(e.to_string()),
    };
    let m = &out.metrics;
    let series = crate::io::csv::to_bytes(&out.samples).map_err(|e| e.to_string())?;
    let snapshot = match out.peak_snapshot {
        Some(v) => Some(crate::io::vtk::legacy_bytes(v).map_err(|e| e.to_string())?),
        None => None,
    };
    Ok(Measured {
        peak_h_over_l: m.peak_h_over_l,
        peak_tau: m.peak_tau,
        rest_h_over_l: m.rest_h_over_l,
        integrated_sloshing: m.integrated_sloshing,
        peak_surface_over_l: m.peak_surface_over_l,
        peak_sloshing_force: m.peak_sloshing_force,
        peak_baffle_force: m.baffles.iter().map(|b| b.peak_force).reduce(f64::max),
        peak_baffle_pressure: m.baffles.iter().map(|b| b.peak_pressure).reduce(f64::max),
        wall_seconds: m.wall_seconds,
        failure: m.failure.clone(),
        refused: None,
        series_csv: String::from_utf8_lossy(&series).into_owned(),
        snapshot,
    })
}

impl Measured {
    /// No figures: a run that did not produce any.
    fn nothing() -> Measured {
        let nan = f64::NAN;
        Measured {
            peak_h_over_l: nan,
            peak_tau: nan,
            rest_h_over_l: nan,
            integrated_sloshing: nan,
            peak_surface_over_l: nan,
            peak_sloshing_force: nan,
            wall_seconds: 0.0,
            ..Measured::default()
        }
    }
}

/// Called by a runner as each task of a batch finishes: (its position in the batch, its
/// result). An `Err` from it stops the batch.
pub type Done<'a> = dyn FnMut(usize, Result<Measured, String>) -> Result<(), String> + 'a;

/// Runs the tasks of a batch.
pub trait Runner {
    /// Run every task, calling `done` once for each as it finishes (in any order).
    fn run(&mut self, tasks: &[Task], done: &mut Done) -> Result<(), String>;
}

/// This process, one task after another (each task uses the whole rayon pool).
#[derive(Clone, Copy, Debug, Default)]
pub struct Local;

impl Runner for Local {
    fn run(&mut self, tasks: &[Task], done: &mut Done) -> Result<(), String> {
        for (k, t) in tasks.iter().enumerate() {
            done(k, run_task(t))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run past its time limit is a failed run that says so, not an error of the search.
    #[test]
    fn a_run_past_its_time_limit_fails_with_a_message() {
        let text = "[tank]\nlength = 0.37\nheight = 0.14\nwidth = 0.30\nfill = 0.25\n[excitation]\nacceleration = 1.6\nduration = 1.0\nend_time = 0.5\n[resolution]\ndx = 0.01\ndim = 2\n";
        let design = Design::from_toml(text, "t.toml").unwrap();
        let mut task = Task {
            design,
            capture: false,
            time_limit: Some(1e-9),
        };
        let m = run_task(&task).unwrap();
        let f = m.failure.expect("stopped");
        assert!(f.contains("time limit") && f.contains("time_limit"), "{f}");
        assert!(m.peak_h_over_l.is_nan() && m.series_csv.is_empty());
        task.time_limit = None;
        let m = run_task(&task).unwrap();
        assert!(m.failure.is_none() && m.peak_h_over_l > 0.0 && !m.series_csv.is_empty());
    }

    /// A result crosses the JSON wire unchanged, a missing figure included.
    #[test]
    fn measured_round_trips_through_json() {
        let m = Measured {
            peak_h_over_l: 0.1234567890123,
            peak_tau: 1.0 / 3.0,
            rest_h_over_l: 0.0946,
            integrated_sloshing: f64::NAN,
            peak_surface_over_l: 1e-300,
            peak_sloshing_force: 12.5,
            peak_baffle_force: Some(0.1 + 0.2),
            peak_baffle_pressure: None,
            wall_seconds: 3.25,
            failure: Some("density at t = 0.1".into()),
            refused: None,
            series_csv: "t,tau\n0.000000,0.000000\n".into(),
            snapshot: None,
        };
        let back: Measured = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert!(back.integrated_sloshing.is_nan());
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        assert!(same(back.peak_h_over_l, m.peak_h_over_l) && same(back.peak_tau, m.peak_tau));
        assert!(same(back.peak_surface_over_l, m.peak_surface_over_l));
        assert_eq!(back.failure, m.failure);
        assert_eq!(back.series_csv, m.series_csv);
        assert_eq!(back.peak_baffle_force, m.peak_baffle_force);
        assert_eq!(back.peak_baffle_pressure, None);
    }
}
