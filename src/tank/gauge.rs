//! Wall-height gauges: the free-surface height on a vertical line, and at a vertical face
//! (a tank wall or a baffle face) extrapolated from two lines at fixed distances from it.
//!
//! The gauge samples the kernel-interpolated fluid fraction phi(z) = sum_j (m_j/rho_j) W(x - x_j)
//! on a vertical line every dx/4 and reports where phi crosses 0.5 (linear interpolation between
//! samples), read one of two ways ([`Reading`]): the highest crossing (scene probes), or the top
//! of the liquid column standing on the floor (the tank's gauges: spray and detached drops above
//! a dry gap of one kernel support, and clusters shorter than one support above a shorter gap,
//! do not count, as a wave probe's wetted wire or DualSPHysics's GaugeSWL, which takes the first
//! crossing above the bottom, would not count them). A single
//! isolated particle has phi <= W(0) dx^D < 0.5 (0.32 in 2D, 0.18 in 3D with the cubic spline at
//! h = 1.2 dx), so a splashing particle does not move the surface. The liquid is mirrored across
//! the nearby wall and the floor, so the wall and floor do not truncate the kernel and phi is ~1
//! in the bulk.

use crate::sph::solver::{Plane, Simulation};
use nalgebra::SVector;

/// The version of the tank's free-surface measurement (the gauges and how they read the
/// column), recorded in a search's `search.json` so that `--resume` does not continue rows
/// measured another way; results/README.md lists what each version changed.
pub const MEASUREMENT: &str = "v6";

/// Which crossing of phi = 0.5 on a gauge line is the free surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reading {
    /// the highest crossing between the bottom and the top of the line (a drop above the
    /// liquid counts when it is dense enough to reach phi = 0.5)
    Highest,
    /// the top of the liquid column that stands on the bottom of the line: scanning up, the
    /// first crossing below which the line is wet and above which it stays dry for at least
    /// one kernel support (voids shorter than that inside the column, and a dry film under it
    /// next to the floor, are bridged, but a wet stretch above such a void counts only when it
    /// is itself one support tall: a cluster falling back onto the column is not part of it);
    /// the bottom of the line when it is dry for one support there, the top of the line when it
    /// never dries
    Column,
}

/// A vertical gauge line.
#[derive(Clone, Debug)]
pub struct WallGauge<const D: usize> {
    /// a point of the line; its vertical coordinate is the bottom of the scan (m)
    pub base: SVector<f64, D>,
    /// top of the scan (m above the floor)
    pub z_top: f64,
    /// sample spacing (m)
    pub dz: f64,
    /// the wall and the floor, across which the liquid is mirrored
    pub mirrors: Vec<Plane<D>>,
    /// which crossing is the surface
    pub reading: Reading,
    /// when set, only the liquid on this plane's positive side counts (a line at a baffle's
    /// face reads the liquid on its own side)
    pub beside: Option<Plane<D>>,
}

impl<const D: usize> WallGauge<D> {
    /// A gauge `offset` m inside the wall at x = `wall_x` (normal `into` = +1 or -1 pointing into
    /// the liquid), at `y_mid` across the width in 3D, scanning a tank of height `height` from
    /// its floor (z = 0) for the liquid column standing on the floor ([`Reading::Column`]).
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
            reading: Reading::Column,
            beside: None,
        }
    }

    /// x of the gauge line (m).
    pub fn x(&self) -> f64 {
        self.base[0]
    }

    /// The fluid fraction at height `z` on the line.
    fn phi(&self, sim: &Simulation<D>, z: f64) -> f64 {
        let mut x = self.base;
        x[D - 1] = z;
        sim.fluid_fraction(&x, &self.mirrors, self.beside.as_ref())
    }

    /// The index of the line's last sample (at `z_top`); sample s lies at [`Self::z_of`]`(s)`.
    fn last_sample(&self) -> i64 {
        ((self.z_top - self.base[D - 1]) / self.dz).ceil().max(0.0) as i64
    }

    /// The height of sample `s` (m).
    fn z_of(&self, s: i64) -> f64 {
        (self.base[D - 1] + s as f64 * self.dz).min(self.z_top)
    }

    /// Free-surface height (m, in the frame's vertical coordinate) by the line's [`Reading`];
    /// the bottom of the line when it is dry there.
    pub fn height(&self, sim: &Simulation<D>) -> f64 {
        match self.reading {
            Reading::Highest => {
                let n = self.last_sample();
                let mut prev_phi = 0.0;
                for s in (0..=n).rev() {
                    let z = self.z_of(s);
                    let phi = self.phi(sim, z);
                    if phi >= 0.5 {
                        if s == n {
                            return self.z_top;
                        }
                        return z + self.dz * (phi - 0.5) / (phi - prev_phi);
                    }
                    prev_phi = phi;
                }
                self.base[D - 1]
            }
            Reading::Column => self.column_span(sim).0,
        }
    }

    /// The column's top ([`Reading::Column`], whatever the line's `reading`) and the highest
    /// end of a wet stretch above a void shorter than one support that did not count because
    /// it is shorter than a support itself (liquid falling onto the column, or a sheet over an
    /// air pocket: it may or may not be the surface there); both the top when there is none
    /// (m above the floor).
    pub fn column_span(&self, sim: &Simulation<D>) -> (f64, f64) {
        self.column_top(
            &|z| self.phi(sim, z),
            self.last_sample(),
            &|s| self.z_of(s),
            sim.kernel.support(),
        )
    }

    /// The top of the liquid column standing on the bottom of the line ([`Reading::Column`]),
    /// and the highest end of a wet stretch that did not count (see
    /// [`WallGauge::column_span`]): `phi_at(z)` the fluid fraction, samples `z_of(0..=n)`,
    /// `gap` one kernel support (m).
    fn column_top(
        &self,
        phi_at: &dyn Fn(f64) -> f64,
        n: i64,
        z_of: &dyn Fn(i64) -> f64,
        gap: f64,
    ) -> (f64, f64) {
        let z0 = z_of(0);
        let crossing = |za: f64, zb: f64, pa: f64, pb: f64| za + (zb - za) * (pa - 0.5) / (pa - pb);
        // the floor counts as wet, so a dry film under the liquid thinner than the gap (fixed
        // boundary particles hold re-wetting liquid about a dx off the floor) does not end the
        // column; when the line is dry at the floor the first wet stretch is the column
        let mut prev_phi = phi_at(z0);
        // the column's top so far: the end of the last wet stretch that counted
        let mut top = z0;
        // whether a wet stretch has counted (the first one, from the floor or above a dry
        // film next to it, always does)
        let mut counted = false;
        // where the current wet stretch began; None while the line is dry
        let mut wet_from: Option<f64> = (prev_phi >= 0.5).then_some(z0);
        // the highest end of a wet stretch that did not count
        let mut uncounted = f64::NEG_INFINITY;
        for s in 1..=n {
            let (z_prev, z) = (z_of(s - 1), z_of(s));
            let phi = phi_at(z);
            if prev_phi < 0.5 && phi >= 0.5 {
                wet_from = Some(crossing(z_prev, z, prev_phi, phi));
            } else if prev_phi >= 0.5 && phi < 0.5 {
                let end = crossing(z_prev, z, prev_phi, phi);
                // a wet stretch above a void shorter than the gap continues the column only
                // when it is itself one support tall: a drop or a small cluster falling back
                // next to the column (phi >= 0.5 over a few mm) is not liquid standing on it
                if let Some(from) = wet_from.take() {
                    if !counted || end - from >= gap {
                        top = end;
                        counted = true;
                    } else {
                        uncounted = uncounted.max(end);
                    }
                }
            }
            if wet_from.is_none() && z - top >= gap {
                return (top, uncounted.max(top));
            }
            prev_phi = phi;
        }
        match wet_from {
            // wet at the top of the line: the column reaches it when that stretch counts
            Some(from) if !counted || self.z_top - from >= gap => (self.z_top, self.z_top),
            Some(_) => (top, self.z_top),
            None => (top, uncounted.max(top)),
        }
    }
}

/// The free-surface height at a vertical face (a tank wall or a baffle face), whose position
/// does not depend on dx: two gauge lines at fixed distances d_near < d_far from the face
/// (default 15 and 30 mm, `[output] gauge_near`/`gauge_far`), outside the band of about one
/// kernel support next to the face where fixed boundary particles disturb the surface, and the
/// line through their heights extrapolated to the face,
/// h_lin = h_near + (h_near - h_far) d_near / (d_far - d_near),
/// checked by a third line midway between the near line and the face (d_near / 2), whose own
/// extrapolation h_mid' = h_near + 2 (h_mid - h_near) bounds the change past the near line
/// (measurement v6):
/// h_face = h_near + min(h_lin - h_near, max(h_mid' - h_near, 0)) where the far pair rises to
/// the face, and the mirror image (max, min) where it falls, clamped to [0, z_top].
/// On a plane surface (the steady tilt) the two extrapolations agree and h_face = h_lin. Where
/// the surface turns down between the near line and the face (a crest standing off the face,
/// a climb that flattens at the face: at a wall the standing waves' surface meets the face
/// level, d eta/dx = 0 where u = 0, so a slosh's crest at the wall is rounded and the plane
/// through the far pair overshoots it, by 1.6 % of the first mode's amplitude in the 0.37 m
/// tank, 0.4 % through the nearer pair), the nearer pair's lower figure is taken, and never a
/// height past the near line against the far pair's trend: v5 took h_lin, which ran past a
/// crest standing 15 mm off the wall and read the wall 30 mm above the liquid there
/// (docs/experiments/README.md, "The no-baffle tank's free-phase jump"). Where the surface
/// curves up at the face (run-up) it gives the height of the bulk's tangent at the face, not
/// of a thin film above it.
#[derive(Clone, Debug)]
pub struct FaceGauge<const D: usize> {
    /// x of the face (m)
    pub face_x: f64,
    /// the line at d_near
    pub near: WallGauge<D>,
    /// the line at d_far
    pub far: WallGauge<D>,
    /// the line at d_near / 2, reading only the liquid on the face's side
    pub mid: WallGauge<D>,
    /// d_near / (d_far - d_near)
    lever: f64,
}

/// A face gauge's lines and the face height they give (m above the floor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceReading {
    /// the near line's height
    pub near: f64,
    /// the far line's height (within its column's span, the nearest to the near line's)
    pub far: f64,
    /// the mid line's height
    pub mid: f64,
    /// the height at the face
    pub face: f64,
}

impl<const D: usize> FaceGauge<D> {
    /// A face gauge on the face at x = `face_x`, `into` (+1 or -1) pointing into the liquid,
    /// with lines at `d_near` and `d_far` from it (and the check line at `d_near` / 2).
    /// `mirror_face`: mirror the liquid across the face (a tank wall, which spans the whole
    /// height) or only across the floor (a baffle, which the liquid can overtop and which has
    /// liquid behind it).
    pub fn new(
        face_x: f64,
        into: f64,
        (d_near, d_far): (f64, f64),
        mirror_face: bool,
        (y_mid, height, dx): (f64, f64, f64),
    ) -> Self {
        let line = |d: f64| {
            let mut g = WallGauge::<D>::near_wall(face_x, into, d, y_mid, height, dx);
            let face = g.mirrors[0];
            if !mirror_face {
                g.mirrors.retain(|m| m.normal[D - 1] != 0.0); // the floor only
            }
            (g, face)
        };
        let (mut mid, face) = line(0.5 * d_near);
        // the kernel of a line 7.5 mm off a thin baffle reaches the liquid behind it at dx = 6 mm
        mid.beside = Some(face);
        FaceGauge {
            face_x,
            near: line(d_near).0,
            far: line(d_far).0,
            mid,
            lever: d_near / (d_far - d_near),
        }
    }

    /// The height at the face (m above the floor).
    pub fn height(&self, sim: &Simulation<D>) -> f64 {
        self.readings(sim).face
    }

    /// The three lines' heights and the face height from them (m above the floor). The far
    /// line only sets the slope: where its column is ambiguous (a wet stretch shorter than a
    /// support above a short void, [`WallGauge::column_span`]: the surface there lies between
    /// the column's top and that stretch's end), it reads the height within that span closest
    /// to the near line's, the one that extrapolates least (since v5; v4 took the column's
    /// top, and a sheet falling over an air pocket at the far line then read as a steep rise
    /// at the face).
    pub fn readings(&self, sim: &Simulation<D>) -> FaceReading {
        let near = self.near.height(sim);
        let (lo, hi) = self.far.column_span(sim);
        let far = near.max(lo).min(hi);
        let mid = self.mid.height(sim);
        FaceReading {
            near,
            far,
            mid,
            face: self.face_from(near, far, mid),
        }
    }

    /// The face height from the near, far and mid lines' heights (v6, see [`face_height`]).
    fn face_from(&self, near: f64, far: f64, mid: f64) -> f64 {
        face_height((near, far, mid), self.lever, self.near.z_top)
    }
}

/// The height at a face from its gauge lines' heights (m; measurement v6, [`FaceGauge`]): the
/// far pair's extrapolation h_near + (h_near - h_far) `lever` (`lever` = d_near / (d_far -
/// d_near)), its change past the near line bounded by the mid pair's, 2 (h_mid - h_near) (the
/// mid line stands at d_near / 2), and the result within [0, `z_top`]. The bound keeps the face
/// from being read past a crest that stands off it (docs/design-format.md, "Gauges and
/// metrics").
pub fn face_height((near, far, mid): (f64, f64, f64), lever: f64, z_top: f64) -> f64 {
    let past = (near - far) * lever;
    // d_near / (d_near - d_near / 2)
    let past_mid = 2.0 * (mid - near);
    let change = if past >= 0.0 {
        past.min(past_mid.max(0.0))
    } else {
        past.max(past_mid.min(0.0))
    };
    (near + change).clamp(0.0, z_top)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::options::SolverOptions;
    use crate::sph::particles::{group, Kind, Particles};
    use crate::sph::solver::{BodyForce, Diffusion, Repulsion};

    const DX: f64 = 0.005;

    /// A 2D lattice column x in [0, 0.1], z from `z0` to `z1` m without the rows in `holes`
    /// (row indices), and a cluster of `rows` x `cols` particles over x = 0.05 with its lowest
    /// row's centres at z = `blob_z` (spray, or a cluster falling back).
    fn column_with(
        (z0, z1): (f64, f64),
        holes: &[usize],
        (blob_z, rows, cols): (f64, usize, usize),
    ) -> Simulation<2> {
        let mut p = Particles::<2>::default();
        let m = 1000.0 * DX * DX;
        let n_rows = ((z1 - z0) / DX).round() as usize;
        for k in (0..n_rows).filter(|k| !holes.contains(k)) {
            for i in 0..20 {
                let x = SVector::<f64, 2>::new((i as f64 + 0.5) * DX, z0 + (k as f64 + 0.5) * DX);
                p.push(x, SVector::zeros(), 1000.0, m, Kind::Fluid, group::FLUID);
            }
        }
        let x_blob = 0.05 - 0.5 * (cols as f64 - 1.0) * DX;
        for k in 0..rows {
            for i in 0..cols {
                let x = SVector::<f64, 2>::new(x_blob + i as f64 * DX, blob_z + k as f64 * DX);
                p.push(x, SVector::zeros(), 1000.0, m, Kind::Fluid, group::FLUID);
            }
        }
        at_rest(p)
    }

    /// A simulation of `p` under gravity with the default solver at DX.
    fn at_rest(p: Particles<2>) -> Simulation<2> {
        let body = BodyForce::gravity_only(9.81);
        let rep = Repulsion::monaghan(DX, 1.0);
        let prm = SolverOptions::default().params(Diffusion::Fourtakas, DX, 10.0, body, rep, None);
        Simulation::new(prm, p).unwrap()
    }

    /// [`column_with`] up to 0.05 m and a 3 x 3 blob at z = 0.08..0.09 m.
    fn column(z0: f64, holes: &[usize]) -> Simulation<2> {
        column_with((z0, 0.05), holes, (0.08, 3, 3))
    }

    fn line(reading: Reading) -> WallGauge<2> {
        let mut g = WallGauge::<2>::near_wall(0.0, 1.0, 0.05, 0.0, 0.14, DX);
        g.mirrors.retain(|m| m.normal[1] != 0.0); // the floor only
        g.reading = reading;
        g
    }

    /// Liquid over x in [0, 0.1] against a face at x = 0: 0.05 m deep for x < 0.045 and 0.04
    /// m beyond, with (if `sheet`) a layer two rows thick over a one-row void above the lower
    /// part around x = 0.06 (z = 0.045 to 0.055: shorter than a support, so not counted in the
    /// column), as liquid falling over an air pocket.
    fn step_with_sheet(sheet: bool) -> Simulation<2> {
        let mut p = Particles::<2>::default();
        let m = 1000.0 * DX * DX;
        for i in 0..20 {
            let x = (i as f64 + 0.5) * DX;
            let column = 0..if x < 0.045 { 10 } else { 8 };
            let above = if sheet && (0.05..0.07).contains(&x) {
                9..11
            } else {
                0..0
            };
            for k in column.chain(above) {
                let z = (k as f64 + 0.5) * DX;
                let at = SVector::<f64, 2>::new(x, z);
                p.push(at, SVector::zeros(), 1000.0, m, Kind::Fluid, group::FLUID);
            }
        }
        at_rest(p)
    }

    /// The far line only sets the face's slope: where its column is ambiguous (a sheet shorter
    /// than a support over a short void), it reads the height within the span nearest the near
    /// line's, so the face is not extrapolated from the air pocket's floor (v4 read 0.06 m
    /// here); an unambiguous step between the far and near lines is flat at the face.
    #[test]
    fn an_ambiguous_far_line_does_not_steepen_the_face() {
        let face = FaceGauge::<2>::new(0.0, 1.0, (0.03, 0.06), true, (0.0, 0.14, DX));
        let plain = step_with_sheet(false);
        let (lo, hi) = face.far.column_span(&plain);
        assert!(
            (lo - 0.04).abs() < 0.1 * DX && hi == lo,
            "no sheet: {lo} {hi}"
        );
        let FaceReading {
            near: n,
            far: f,
            face: h,
            ..
        } = face.readings(&plain);
        assert!((n - 0.05).abs() < 0.1 * DX, "near {n}");
        assert!((f - 0.04).abs() < 0.1 * DX, "far {f}");
        // v5 extrapolated the step to 0.06 m; the mid line reads the flat 0.05 m between the
        // step and the face, so v6 does not run past it
        assert!(
            (h - 0.05).abs() < 0.1 * DX,
            "a step is flat at the face: {h}"
        );
        let sheet = step_with_sheet(true);
        let (lo, hi) = face.far.column_span(&sheet);
        // the sheet's kernel tail reaches into the void: the crossing lies 0.15 dx higher
        assert!(
            (lo - 0.04).abs() < 0.2 * DX,
            "the column under the sheet: {lo}"
        );
        assert!(hi > 0.052 && hi < 0.057, "the sheet's top: {hi}");
        assert_eq!(face.far.height(&sheet), lo);
        let FaceReading {
            near: n,
            far: f,
            face: h,
            ..
        } = face.readings(&sheet);
        assert!((n - 0.05).abs() < 0.1 * DX, "near {n}");
        assert_eq!(f, n, "far within the span, nearest the near line");
        assert_eq!(h, n, "no slope from an ambiguous far line: {h}");
    }

    /// Liquid over x in [0, 0.1] against a face at x = 0 whose surface stands at `h(x)`: a
    /// column of particles every DX across, its top particle DX/2 under h(x).
    fn profile(h: &dyn Fn(f64) -> f64) -> Simulation<2> {
        let mut p = Particles::<2>::default();
        let m = 1000.0 * DX * DX;
        for i in 0..20 {
            let x = (i as f64 + 0.5) * DX;
            let mut z = h(x) - 0.5 * DX;
            while z > 0.0 {
                let at = SVector::<f64, 2>::new(x, z);
                p.push(at, SVector::zeros(), 1000.0, m, Kind::Fluid, group::FLUID);
                z -= DX;
            }
        }
        at_rest(p)
    }

    /// On a plane surface rising to the face the three lines agree and the face reads the
    /// plane's height there; a crest standing over the near line, with the surface flat between
    /// it and the face, reads the near line's height, where v5's extrapolation from the far
    /// line read the crest's rise twice over (0.08 m here).
    #[test]
    fn the_face_is_extrapolated_on_a_plane_and_not_past_a_crest() {
        let face = FaceGauge::<2>::new(0.0, 1.0, (0.03, 0.06), true, (0.0, 0.14, DX));
        let plane = profile(&|x| 0.06 - 0.2 * x);
        let r = face.readings(&plane);
        for (got, x) in [(r.near, 0.03), (r.far, 0.06), (r.mid, 0.015)] {
            assert!((got - (0.06 - 0.2 * x)).abs() < 0.1 * DX, "{r:?}");
        }
        assert!(
            (r.face - 0.06).abs() < 0.15 * DX,
            "the plane at the face: {r:?}"
        );
        // the surface at h_over over the near line (x in [25, 40) mm), h_else elsewhere
        let step = |h_over: f64, h_else: f64| {
            profile(&move |x| {
                if (0.025..0.04).contains(&x) {
                    h_over
                } else {
                    h_else
                }
            })
        };
        let r = face.readings(&step(0.06, 0.04));
        assert!(
            (r.far - 0.04).abs() < 0.1 * DX && (r.mid - 0.04).abs() < 0.1 * DX,
            "{r:?}"
        );
        assert!(r.near > 0.055, "the near line reads the crest: {r:?}");
        let v5 = r.near + (r.near - r.far);
        assert!(v5 > 0.07, "v5 ran past it: {v5}");
        assert_eq!(r.face, r.near, "not past the crest: {r:?}");
        // the mirror image: a trough over the near line, flat at the face, does not read
        // lower than the trough
        let r = face.readings(&step(0.03, 0.05));
        assert!(r.near < 0.035 && r.face == r.near, "{r:?}");
    }

    /// The column reading is the top of the liquid standing on the floor: spray above a dry
    /// gap does not count (the highest crossing reads it), a void one dx thick inside the
    /// column and a dry film one dx thick under it are bridged.
    #[test]
    fn column_reading_ignores_spray_and_bridges_short_voids() {
        let sim = column(0.0, &[]);
        let top = line(Reading::Column).height(&sim);
        assert!((top - 0.05).abs() < 0.1 * DX, "column top {top}");
        let spray = line(Reading::Highest).height(&sim);
        assert!(spray > 0.09, "the highest crossing reads the blob: {spray}");
        let void = line(Reading::Column).height(&column(0.0, &[4]));
        assert!((void - 0.05).abs() < 0.1 * DX, "column with a void {void}");
        let lifted = line(Reading::Column).height(&column(DX, &[]));
        assert!(
            (lifted - 0.05).abs() < 0.1 * DX,
            "column over a dry film {lifted}"
        );
        // a dry stretch of more than one support at the floor: the line is dry
        let high = line(Reading::Column).height(&column(0.035, &[]));
        assert_eq!(high, 0.0);
    }

    /// A wet stretch above a void shorter than the gap continues the column only when it is
    /// one support tall (12 mm here): a cluster two rows thick 5 mm above the column (phi >= 0.5
    /// over about 8 mm) does not count, one three rows thick (15 mm) does; the first stretch
    /// counts however thin it is (a 10 mm layer over a dry film next to the floor).
    #[test]
    fn column_reading_skips_clusters_shorter_than_a_support() {
        let thin_cluster = column_with((0.0, 0.05), &[], (0.06, 2, 4));
        let top = line(Reading::Column).height(&thin_cluster);
        assert!(
            (top - 0.05).abs() < 0.1 * DX,
            "column under a cluster {top}"
        );
        let spray = line(Reading::Highest).height(&thin_cluster);
        assert!(
            spray > 0.065,
            "the highest crossing reads the cluster: {spray}"
        );
        let tall = line(Reading::Column).height(&column_with((0.0, 0.05), &[], (0.06, 3, 3)));
        assert!(
            (tall - 0.0725).abs() < 0.1 * DX,
            "a tall stretch continues it: {tall}"
        );
        let film = line(Reading::Column).height(&column_with((DX, 0.015), &[], (0.12, 1, 1)));
        assert!(
            (film - 0.015).abs() < 0.1 * DX,
            "thin layer over a dry film {film}"
        );
    }
}
