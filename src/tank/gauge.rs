//! Wall-height gauges: the free-surface height on a vertical line near a wall.
//!
//! The gauge samples the kernel-interpolated fluid fraction phi(z) = sum_j (m_j/rho_j) W(x - x_j)
//! on a vertical line from the lid down to the floor every dx/4 and reports the highest height where
//! phi crosses 0.5 (linear interpolation between samples). A single isolated particle has
//! phi <= W(0) dx^D < 0.5 (0.32 in 2D, 0.18 in 3D with the cubic spline at h = 1.2 dx), so a
//! splashing particle does not move the surface. The liquid is mirrored across the nearby wall
//! and the floor, so the wall and floor do not truncate the kernel and phi is ~1 in the bulk.

use crate::sph::solver::{Plane, Simulation};
use nalgebra::SVector;

/// A vertical gauge line.
#[derive(Clone, Debug)]
pub struct WallGauge<const D: usize> {
    /// a point of the line (its vertical coordinate is ignored)
    pub base: SVector<f64, D>,
    /// top of the scan (m above the floor)
    pub z_top: f64,
    /// sample spacing (m)
    pub dz: f64,
    /// the wall and the floor, across which the liquid is mirrored
    pub mirrors: Vec<Plane<D>>,
}

impl<const D: usize> WallGauge<D> {
    /// A gauge `offset` m inside the wall at x = `wall_x` (normal `into` = +1 or -1 pointing into
    /// the liquid), at `y_mid` across the width in 3D, scanning a tank of height `height`.
    pub fn near_wall(
        wall_x: f64,
        into: f64,
        offset: f64,
        y_mid: f64,
        height: f64,
        dx: f64,
    ) -> Self {
        let mut base = SVector::<f64, D>::zeros();
        base[0] = wall_x + into * offset;
        if D == 3 {
            base[1] = y_mid;
        }
        let mut wall_point = SVector::<f64, D>::zeros();
        wall_point[0] = wall_x;
        let mut wall_normal = SVector::<f64, D>::zeros();
        wall_normal[0] = into;
        let mut up = SVector::<f64, D>::zeros();
        up[D - 1] = 1.0;
        WallGauge {
            base,
            z_top: height,
            dz: 0.25 * dx,
            mirrors: vec![
                Plane {
                    point: wall_point,
                    normal: wall_normal,
                },
                Plane {
                    point: SVector::zeros(),
                    normal: up,
                },
            ],
        }
    }

    /// x of the gauge line (m).
    pub fn x(&self) -> f64 {
        self.base[0]
    }

    /// Free-surface height above the floor (m): the highest crossing of phi = 0.5; 0 when the
    /// line is dry.
    pub fn height(&self, sim: &Simulation<D>) -> f64 {
        let n = (self.z_top / self.dz).ceil() as i64;
        let mut prev_phi = 0.0;
        for s in (0..=n).rev() {
            let z = (s as f64 * self.dz).min(self.z_top);
            let mut x = self.base;
            x[D - 1] = z;
            let phi = sim.fluid_fraction(&x, &self.mirrors);
            if phi >= 0.5 {
                if s == n {
                    return self.z_top;
                }
                return z + self.dz * (phi - 0.5) / (phi - prev_phi);
            }
            prev_phi = phi;
        }
        0.0
    }
}
