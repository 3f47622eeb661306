//! Scene probes: wall and column heights, the surge front, fluid particles inside a polygon,
//! the pressure at a point. Each is read at every output interval into one column of
//! `probes.csv`.

use super::{vecd, ProbeSpec, Scene, SceneError};
use crate::io::csv::Table;
use crate::sph::particles::Kind;
use crate::sph::solver::{Plane, Simulation};
use crate::tank::gauge::{Reading, WallGauge};
use nalgebra::SVector;

/// A probe made ready to read.
pub(super) enum Probe<const D: usize> {
    /// free-surface height on a vertical line, measured from the floor height
    Height(WallGauge<D>, f64),
    /// the largest x of the fluid
    Front,
    /// fluid particles inside an x-z polygon
    Inside(Vec<[f64; 2]>),
    /// Shepard-interpolated fluid pressure at a point
    Pressure(SVector<f64, D>),
}

/// Whether (x, z) lies inside the polygon (even-odd rule; points on an edge may go either way).
pub fn inside_polygon(poly: &[[f64; 2]], x: f64, z: f64) -> bool {
    let mut inside = false;
    let n = poly.len();
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a[1] > z) != (b[1] > z) {
            let xc = a[0] + (z - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if x < xc {
                inside = !inside;
            }
        }
    }
    inside
}

/// A gauge on the vertical line at (x, y), scanning from `top` down to `floor` in dx/4 steps,
/// with the liquid mirrored across the floor and, when given, the wall at `wall_x`.
fn height_probe<const D: usize>(
    (x, y, floor, top): (f64, f64, f64, f64),
    wall_x: Option<f64>,
    dx: f64,
) -> Probe<D> {
    let mut up = SVector::<f64, D>::zeros();
    up[D - 1] = 1.0;
    let mut fp = SVector::<f64, D>::zeros();
    fp[D - 1] = floor;
    let mut mirrors = vec![Plane {
        point: fp,
        normal: up,
    }];
    if let Some(wx) = wall_x {
        let mut wp = SVector::<f64, D>::zeros();
        wp[0] = wx;
        let mut wn = SVector::<f64, D>::zeros();
        wn[0] = if wx <= x { 1.0 } else { -1.0 };
        mirrors.insert(
            0,
            Plane {
                point: wp,
                normal: wn,
            },
        );
    }
    let mut base = SVector::<f64, D>::zeros();
    base[0] = x;
    if D == 3 {
        base[1] = y;
    }
    base[D - 1] = floor;
    let g = WallGauge {
        base,
        z_top: top,
        dz: 0.25 * dx,
        mirrors,
        reading: Reading::Highest,
        beside: None,
    };
    Probe::Height(g, floor)
}

/// The probes of a scene with their column names; `file` names the scene in errors. Column
/// names must be unique; a height probe outside the particles' extent (`lo`, `hi`) gets a
/// warning (it would read 0).
pub(super) fn build<const D: usize>(
    scene: &Scene,
    file: &str,
    (lo, hi): (SVector<f64, D>, SVector<f64, D>),
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, Probe<D>)>, SceneError> {
    let input = |e: crate::io::input::DesignError| SceneError::Input(e.in_file(file).to_string());
    let mut probes = Vec::new();
    for (n, p) in scene.probe.iter().enumerate() {
        if let Some(k) = scene.probe[..n].iter().position(|q| q.name() == p.name()) {
            return Err(SceneError::Input(format!(
                "{file}: probe[{n}].name '{}' is already the name of probe[{k}]: every column of probes.csv needs its own name",
                p.name()
            )));
        }
        if let ProbeSpec::WallHeight { x, y, .. } | ProbeSpec::ColumnHeight { x, y, .. } = p {
            let out_y = D == 3 && (*y < lo[1] || *y > hi[1]);
            if *x < lo[0] || *x > hi[0] || out_y {
                warnings.push(format!(
                    "{file}: probe[{n}] '{}' at x = {x}{} m lies outside every particle (x from {:.4} to {:.4} m{}): it reads 0 until liquid gets there",
                    p.name(),
                    if D == 3 { format!(", y = {y}") } else { String::new() },
                    lo[0],
                    hi[0],
                    if D == 3 { format!(", y from {:.4} to {:.4} m", lo[1], hi[1]) } else { String::new() }
                ));
            }
        }
        let probe = match p {
            ProbeSpec::WallHeight {
                x,
                y,
                floor,
                top,
                wall_x,
                ..
            }
            | ProbeSpec::ColumnHeight {
                x,
                y,
                floor,
                top,
                wall_x,
                ..
            } => {
                if top.is_nan() || *top <= *floor {
                    return Err(SceneError::Input(format!(
                        "{file}: probe[{n}].top must lie above probe[{n}].floor"
                    )));
                }
                height_probe((*x, *y, *floor, *top), *wall_x, scene.dx)
            }
            ProbeSpec::SurgeFront { .. } => Probe::Front,
            ProbeSpec::CountInside { polygon, .. } => {
                let mut poly = Vec::new();
                for (k, v) in polygon.iter().enumerate() {
                    let q = vecd::<2>(&format!("probe[{n}].polygon[{k}]"), v).map_err(input)?;
                    poly.push([q[0], q[1]]);
                }
                if poly.len() < 3 {
                    return Err(SceneError::Input(format!(
                        "{file}: probe[{n}].polygon needs at least three [x, z] vertices"
                    )));
                }
                Probe::Inside(poly)
            }
            ProbeSpec::Pressure { point, .. } => {
                Probe::Pressure(vecd::<D>(&format!("probe[{n}].point"), point).map_err(input)?)
            }
        };
        probes.push((p.name().to_string(), probe));
    }
    Ok(probes)
}

impl ProbeSpec {
    /// The probe's column name.
    pub fn name(&self) -> &str {
        match self {
            ProbeSpec::WallHeight { name, .. }
            | ProbeSpec::ColumnHeight { name, .. }
            | ProbeSpec::SurgeFront { name }
            | ProbeSpec::CountInside { name, .. }
            | ProbeSpec::Pressure { name, .. } => name,
        }
    }
}

impl<const D: usize> Probe<D> {
    /// The probe's value in the current state (None: nothing to read, e.g. no fluid near a
    /// pressure point).
    pub(super) fn read(&self, sim: &Simulation<D>) -> Option<f64> {
        let pp = &sim.particles;
        let fluid = || (0..pp.len()).filter(|&i| pp.kind[i] == Kind::Fluid);
        match self {
            Probe::Height(g, floor) => Some(g.height(sim) - floor),
            Probe::Front => fluid().map(|i| pp.pos[i][0]).reduce(f64::max),
            Probe::Inside(poly) => Some(
                fluid()
                    .filter(|&i| inside_polygon(poly, pp.pos[i][0], pp.pos[i][D - 1]))
                    .count() as f64,
            ),
            Probe::Pressure(x) => sim.fluid_pressure_at(x),
        }
    }
}

/// `probes.csv`: a time column and one column per probe.
pub(super) struct ProbeTable<const D: usize> {
    probes: Vec<Probe<D>>,
    table: Table,
}

impl<const D: usize> ProbeTable<D> {
    pub(super) fn new(probes: Vec<(String, Probe<D>)>) -> Self {
        let mut header = vec!["t".to_string()];
        header.extend(probes.iter().map(|p| p.0.clone()));
        ProbeTable {
            probes: probes.into_iter().map(|p| p.1).collect(),
            table: Table {
                header,
                rows: Vec::new(),
            },
        }
    }

    /// Whether the scene has probes (no probes: no file).
    pub(super) fn is_empty(&self) -> bool {
        self.probes.is_empty()
    }

    /// Read every probe into a new row (t with 6 decimals, values as `{:.6e}`).
    pub(super) fn sample(&mut self, sim: &Simulation<D>) {
        if self.probes.is_empty() {
            return;
        }
        let mut row = vec![format!("{:.6}", sim.time)];
        row.extend(
            self.probes
                .iter()
                .map(|p| p.read(sim).map(|v| format!("{v:.6e}")).unwrap_or_default()),
        );
        self.table.rows.push(row);
    }

    /// The table written so far.
    pub(super) fn table(&self) -> &Table {
        &self.table
    }
}
