//! Loads on baffles: the horizontal force of the liquid on every baffle (N) and the highest
//! pressure of the liquid on its faces (Pa), at every output interval (`baffles.csv`) and at
//! their peak (`metrics.json`).

use crate::io::csv::Table;
use crate::sph::particles::group;
use crate::sph::solver::Simulation;
use crate::tank::generator::Realised;
use serde::Serialize;

/// The peak loads of one baffle.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct BaffleLoad {
    /// x of the baffle's centre (m)
    pub x: f64,
    /// the largest |horizontal force| of the liquid on it (N; 2D: times the tank width)
    pub peak_force: f64,
    /// the highest pressure of the liquid on its two faces (Pa): the liquid's pressure
    /// extrapolated to points dx apart over each face, as wall sensors read it
    /// ([`Simulation::face_pressure`])
    pub peak_pressure: f64,
}

/// The baffles of a tank and their loads over a run.
pub struct BaffleLoads {
    /// (centre x, half thickness + dx/2) of every baffle (m)
    baffles: Vec<(f64, f64)>,
    /// the points of a baffle's faces, relative to its centre x (m): both faces, dx apart
    /// over the plate's height (and the tank's width in 3D)
    face: Vec<[f64; 3]>,
    /// 2D: the tank width (force per width -> N); 3D: 1
    scale: f64,
    /// t, then the force and the highest pressure of every baffle
    rows: Vec<Vec<f64>>,
}

impl BaffleLoads {
    /// The baffles of a realised tank.
    pub fn new(geom: &Realised) -> Self {
        let reach = 0.5 * geom.baffle_thickness + 0.5 * geom.dx;
        let dx = geom.dx;
        let rows = |len: f64| ((len / dx).round() as usize).max(1);
        let (nz, ny) = (
            rows(geom.baffle_height),
            if geom.dim == 3 { rows(geom.width) } else { 1 },
        );
        let mut face = Vec::new();
        for side in [-1.0, 1.0] {
            for k in 0..nz {
                for j in 0..ny {
                    let z = geom.baffle_bottom + (k as f64 + 0.5) * geom.baffle_height / nz as f64;
                    let y = (j as f64 + 0.5) * geom.width / ny as f64;
                    face.push([side * 0.5 * geom.baffle_thickness, y, z]);
                }
            }
        }
        BaffleLoads {
            baffles: geom.baffle_x.iter().map(|&x| (x, reach)).collect(),
            face,
            scale: geom.force_scale(),
            rows: Vec::new(),
        }
    }

    /// Whether the tank has baffles (without, nothing is computed or written).
    pub fn is_empty(&self) -> bool {
        self.baffles.is_empty()
    }

    /// The force on and the highest face pressure of every baffle now.
    pub fn sample<const D: usize>(&mut self, sim: &Simulation<D>) {
        if self.baffles.is_empty() {
            return;
        }
        let p = &sim.particles;
        let baffle_of = |j: usize| {
            (p.group[j] == group::BAFFLE)
                .then(|| {
                    self.baffles
                        .iter()
                        .position(|&(xb, reach)| (p.pos[j][0] - xb).abs() < reach)
                })
                .flatten()
        };
        let n = self.baffles.len();
        let forces = sim.boundary_forces(baffle_of, n);
        let pmax: Vec<f64> = self
            .baffles
            .iter()
            .map(|&(xb, _)| {
                self.face
                    .iter()
                    .map(|f| {
                        let mut x = nalgebra::SVector::<f64, D>::zeros();
                        x[0] = xb + f[0];
                        if D == 3 {
                            x[1] = f[1];
                        }
                        x[D - 1] = f[2];
                        let mut n = nalgebra::SVector::<f64, D>::zeros();
                        n[0] = f[0].signum();
                        sim.face_pressure(&x, &n)
                    })
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        let mut row = vec![sim.time];
        row.extend(forces.iter().map(|f| f[0] * self.scale));
        row.extend(pmax);
        self.rows.push(row);
    }

    /// `baffles.csv`: t and, per baffle k, `baffle_k_force` (N) and `baffle_k_pmax` (Pa).
    pub fn table(&self) -> Table {
        let n = self.baffles.len();
        let mut header = vec!["t".to_string()];
        header.extend((0..n).map(|k| format!("baffle_{k}_force")));
        header.extend((0..n).map(|k| format!("baffle_{k}_pmax")));
        Table {
            header,
            rows: self
                .rows
                .iter()
                .map(|r| {
                    let mut cells = vec![format!("{:.6}", r[0])];
                    cells.extend(r[1..].iter().map(|v| format!("{v:.6e}")));
                    cells
                })
                .collect(),
        }
    }

    /// The peak loads of every baffle.
    pub fn peaks(&self) -> Vec<BaffleLoad> {
        let n = self.baffles.len();
        (0..n)
            .map(|k| BaffleLoad {
                x: self.baffles[k].0,
                peak_force: self.rows.iter().map(|r| r[1 + k].abs()).fold(0.0, f64::max),
                peak_pressure: self
                    .rows
                    .iter()
                    .map(|r| r[1 + n + k])
                    .fold(f64::NEG_INFINITY, f64::max),
            })
            .collect()
    }
}
