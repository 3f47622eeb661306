//! Wall pressure sensors over a run (`sensors.csv`, `metrics.sensors`): the readings of
//! [`WallSensor`]s at their sampling rate, and each sensor's peak and sample-to-sample noise.

use crate::io::csv::Table;
use crate::io::input::DesignError;
use crate::sph::sensor::WallSensor;
use crate::sph::solver::Simulation;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// A wall pressure sensor: the liquid's pressure on a sensing face of a wall, written to
/// `sensors.csv` at `output.sensor_rate`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// column name
    pub name: String,
    /// centre of the sensing face, on the wall's face (m)
    pub point: Vec<f64>,
    /// the wall's normal, into the liquid
    pub normal: Vec<f64>,
    /// diameter of the sensing face (m); default 0 (a point)
    #[serde(default)]
    pub diameter: f64,
}

/// The sensors of `specs` (the `key` array of a scene or design file, e.g. `sensor` or
/// `output.sensor`) with their column names, checked: unique names, `dim`-component point and
/// normal, a nonzero normal, a diameter >= 0.
pub fn build<const D: usize>(
    specs: &[SensorSpec],
    key: &str,
    dx: f64,
) -> Result<Vec<(String, WallSensor<D>)>, DesignError> {
    let vec = |k: String, v: &[f64]| -> Result<SVector<f64, D>, DesignError> {
        if v.len() != D || v.iter().any(|x| !x.is_finite()) {
            return Err(DesignError::key(
                &k,
                format!(
                    "{v:?} is not allowed: {D} finite numbers (x, {}z)",
                    if D == 3 { "y, " } else { "" }
                ),
            ));
        }
        Ok(SVector::<f64, D>::from_column_slice(v))
    };
    let mut out = Vec::new();
    for (n, s) in specs.iter().enumerate() {
        if let Some(k) = specs[..n].iter().position(|q| q.name == s.name) {
            return Err(DesignError::key(
                &format!("{key}[{n}].name"),
                format!("'{}' is already the name of {key}[{k}]: every column of sensors.csv needs its own name", s.name),
            ));
        }
        let point = vec(format!("{key}[{n}].point"), &s.point)?;
        let normal = vec(format!("{key}[{n}].normal"), &s.normal)?;
        if normal.norm() == 0.0 {
            return Err(DesignError::key(
                &format!("{key}[{n}].normal"),
                "is zero: give the wall's normal into the liquid",
            ));
        }
        if !(s.diameter >= 0.0 && s.diameter.is_finite()) {
            return Err(DesignError::key(
                &format!("{key}[{n}].diameter"),
                format!("{} is not allowed: a diameter >= 0 (m)", s.diameter),
            ));
        }
        out.push((
            s.name.clone(),
            WallSensor::new(point, normal, s.diameter, dx),
        ));
    }
    Ok(out)
}

/// A sensor's figures over a run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SensorFigures {
    /// the sensor's name
    pub name: String,
    /// the highest reading (Pa)
    pub peak: f64,
    /// its time (s)
    pub peak_time: f64,
    /// the RMS of the difference between successive readings (Pa): the sample-to-sample noise
    pub noise: f64,
}

/// `sensors.csv`: a time column and one column per sensor, at the sensors' sampling rate.
pub struct SensorTable<const D: usize> {
    sensors: Vec<WallSensor<D>>,
    /// the sensors' names
    names: Vec<String>,
    /// (t, readings) of every row
    values: Vec<(f64, Vec<f64>)>,
}

impl<const D: usize> SensorTable<D> {
    /// A table of these sensors, empty so far.
    pub fn new(sensors: Vec<(String, WallSensor<D>)>) -> Self {
        let (names, sensors) = sensors.into_iter().unzip();
        SensorTable {
            sensors,
            names,
            values: Vec::new(),
        }
    }

    /// The run loop's sensor schedule (s): 1 / `rate` when given, else the output `interval`;
    /// None without sensors.
    pub fn schedule(&self, rate: Option<f64>, interval: f64) -> Option<f64> {
        (!self.sensors.is_empty()).then(|| rate.map_or(interval, |r| 1.0 / r))
    }

    /// Whether the scene has sensors (none: no file, nothing read).
    pub fn is_empty(&self) -> bool {
        self.sensors.is_empty()
    }

    /// Read every sensor into a new row.
    pub fn sample(&mut self, sim: &Simulation<D>) {
        if self.sensors.is_empty() {
            return;
        }
        let v: Vec<f64> = self.sensors.iter().map(|s| s.read(sim)).collect();
        self.values.push((sim.time, v));
    }

    /// The readings so far as `sensors.csv` (t with 7 decimals, values in Pa as `{:.6e}`).
    pub fn table(&self) -> Table {
        let mut header = vec!["t".to_string()];
        header.extend(self.names.iter().cloned());
        let rows = self
            .values
            .iter()
            .map(|(t, v)| {
                let mut row = vec![format!("{t:.7}")];
                row.extend(v.iter().map(|x| format!("{x:.6e}")));
                row
            })
            .collect();
        Table { header, rows }
    }
}

impl<const D: usize> SensorTable<D> {
    /// Every sensor's peak and noise over the readings so far.
    pub fn figures(&self) -> Vec<SensorFigures> {
        (0..self.sensors.len())
            .map(|k| {
                let (peak_time, peak) = self.values.iter().map(|(t, v)| (*t, v[k])).fold(
                    (0.0, f64::NEG_INFINITY),
                    |a, b| if b.1 > a.1 { b } else { a },
                );
                let d: Vec<f64> = self
                    .values
                    .windows(2)
                    .map(|w| w[1].1[k] - w[0].1[k])
                    .collect();
                let noise = if d.is_empty() {
                    0.0
                } else {
                    (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
                };
                SensorFigures {
                    name: self.names[k].clone(),
                    peak,
                    peak_time,
                    noise,
                }
            })
            .collect()
    }
}
