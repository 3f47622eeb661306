//! Wall pressure sensors as experiments have them: a sensing face of a given diameter on a
//! wall, read as the mean of the liquid's pressure extrapolated to points spread over the face
//! ([`Simulation::face_pressure`]), at a sampling rate set by the caller's schedule.

use crate::sph::solver::Simulation;
use nalgebra::SVector;

/// A pressure sensor on a wall face.
#[derive(Clone, Debug)]
pub struct WallSensor<const D: usize> {
    /// the points of the sensing face read (m), dx/2 apart
    points: Vec<SVector<f64, D>>,
    /// the face's unit normal, into the liquid
    normal: SVector<f64, D>,
}

impl<const D: usize> WallSensor<D> {
    /// A sensor centred at `centre` on a face with unit `normal` (into the liquid), sensing a
    /// disc (3D) or a segment of the x-z plane (2D) of `diameter` (m; 0: the centre point),
    /// read at points dx/2 apart on a grid centred on it.
    pub fn new(centre: SVector<f64, D>, normal: SVector<f64, D>, diameter: f64, dx: f64) -> Self {
        let n = normal.normalize();
        // a unit vector along the face, and in 3D a second one
        let mut t1 = SVector::<f64, D>::zeros();
        if D == 2 {
            t1[0] = n[1];
            t1[1] = -n[0];
        } else {
            let a = if n[0].abs() < 0.9 { 0 } else { 1 };
            let mut e = SVector::<f64, D>::zeros();
            e[a] = 1.0;
            t1 = (e - n * n.dot(&e)).normalize();
        }
        let t2 = if D == 3 {
            let v = nalgebra::Vector3::new(n[0], n[1], n[2])
                .cross(&nalgebra::Vector3::new(t1[0], t1[1], t1[2]));
            SVector::<f64, D>::from_fn(|i, _| v[i])
        } else {
            SVector::<f64, D>::zeros()
        };
        let r = 0.5 * diameter.max(0.0);
        let ds = 0.5 * dx;
        let k = (r / ds).floor() as i64;
        let kb = if D == 3 { k } else { 0 };
        let mut points = Vec::new();
        for a in -k..=k {
            for b in -kb..=kb {
                let (u, v) = (a as f64 * ds, b as f64 * ds);
                if u * u + v * v <= r * r + 1e-12 * dx * dx {
                    points.push(centre + t1 * u + t2 * v);
                }
            }
        }
        WallSensor { points, normal: n }
    }

    /// How many points of the face are read.
    pub fn points(&self) -> usize {
        self.points.len()
    }

    /// The sensor's reading now (Pa): the mean face pressure over its points.
    pub fn read(&self, sim: &Simulation<D>) -> f64 {
        let sum: f64 = self
            .points
            .iter()
            .map(|x| sim.face_pressure(x, &self.normal))
            .sum();
        sum / self.points.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The read points lie on the face, within the sensing disc, dx/2 apart, centred.
    #[test]
    fn sensing_face_points_lie_on_the_face_within_the_diameter() {
        let dx = 0.0075;
        let n2 = SVector::<f64, 2>::new(-1.0, 0.0);
        let c2 = SVector::<f64, 2>::new(3.22, 0.16);
        let s2 = WallSensor::new(c2, n2, 0.009, dx);
        assert_eq!(s2.points(), 3);
        let s0 = WallSensor::new(c2, n2, 0.0, dx);
        assert_eq!(s0.points, vec![c2]);
        let n3 = SVector::<f64, 3>::new(0.0, 0.6, 0.8);
        let c3 = SVector::<f64, 3>::new(0.1, 0.2, 0.3);
        let s3 = WallSensor::new(c3, n3, 0.02, dx);
        // a 5 x 5 grid of spacing dx/2 = 3.75 mm cut to the disc of radius 10 mm
        assert_eq!(s3.points(), 21);
        for x in &s3.points {
            let d = x - c3;
            assert!(d.dot(&n3).abs() < 1e-15, "{x:?} off the face");
            assert!(d.norm() <= 0.01 + 1e-12);
        }
        assert!(s3.points.contains(&c3));
    }
}
