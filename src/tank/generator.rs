//! The parametric tank-and-baffle generator: a design in, particles on the dx lattice out.
//!
//! Lattice: the inner faces of the tank are exactly at x = 0, L; y = 0, W; z = 0, H of the design
//! at every dx. Along x and y the rows are L / round(L/dx) and W / round(W/dx) thick; along z the
//! liquid has round(h0/dx) rows of h0 / round(h0/dx) (so the liquid ends exactly at the fill
//! height h0) and the rows above it up to the lid are (H - h0) / round((H - h0)/dx) thick. Each
//! spacing is within dx / (2 n) of dx (n the rows it divides); a particle's volume is the product
//! of its rows' thicknesses and its mass rho V. Walls, floor and lid are `layers` =
//! ceil(support/dx) rows of fixed boundary particles outside the inner box (continuing the
//! neighbouring spacing), so a fluid particle at the wall sees a full kernel. Baffles replace
//! lattice columns inside the box; their dimensions are snapped to whole particle rows and the
//! realised values are reported. A design that cannot be resolved at this dx is refused with the
//! dimension and why.

use crate::io::input::DesignError;
use crate::sph::options::BoundaryMethod;
use crate::sph::particles::{group, Kind, Particles};
use crate::sph::solver::{
    BodyForce, Diffusion, Domain, Plane, Repulsion, SimParams, SolidBox, Wall,
};
use crate::tank::design::{Design, Mount};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// The geometry as realised on the lattice (all in m, volumes in m^3).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Realised {
    /// spatial dimension
    pub dim: usize,
    /// particle spacing
    pub dx: f64,
    /// inner tank length
    pub length: f64,
    /// inner tank height
    pub height: f64,
    /// inner tank width (3D: snapped; 2D: the design's width, used for volumes)
    pub width: f64,
    /// liquid depth at rest
    pub fill_height: f64,
    /// boundary layers around the tank
    pub layers: usize,
    /// x of each baffle's mid-plane
    pub baffle_x: Vec<f64>,
    /// baffle (plate) height
    pub baffle_height: f64,
    /// z of the baffles' lower edge: 0 on the floor, H - height for baffles hanging from the lid
    #[serde(default)]
    pub baffle_bottom: f64,
    /// baffle thickness
    pub baffle_thickness: f64,
    /// holes per row of holes
    pub holes: usize,
    /// rows of holes
    #[serde(default = "one")]
    pub hole_rows: usize,
    /// hole length along y (3D)
    pub hole_length: f64,
    /// hole height along z (3D) or the 2D slot height
    pub hole_height: f64,
    /// centre height of the lowest row of holes (or slot)
    pub hole_centre_height: f64,
    /// total baffle volume (m^3; 2D: per the tank width)
    pub baffle_volume_m3: f64,
}

fn one() -> usize {
    1
}

impl Realised {
    /// What turns a 2D force per unit width into a force on the tank (N): the tank width in 2D,
    /// 1 in 3D.
    pub fn force_scale(&self) -> f64 {
        if self.dim == 2 {
            self.width
        } else {
            1.0
        }
    }
}

/// Everything a run of a design needs.
pub struct Setup<const D: usize> {
    /// the particles
    pub particles: Particles<D>,
    /// realised geometry
    pub realised: Realised,
    /// solver parameters
    pub params: SimParams<D>,
}

fn refuse(key: &str, msg: String) -> DesignError {
    DesignError::key(key, msg)
}

/// Rows of a length on the lattice: round(len/dx).
fn rows(len: f64, dx: f64) -> i64 {
    (len / dx + 1e-9).round() as i64
}

/// One axis of the lattice: `n` rows between the inner faces at 0 and `n_lo` s_lo + (n - n_lo)
/// s_hi, rows below `split` of thickness `s_lo` and rows above it of thickness `s_hi` (wall
/// layers outside the faces continue the neighbouring spacing). Along x and y the spacing is
/// uniform (`split` = the far face); along z the liquid rows end exactly at the fill height and
/// the rows above it exactly at the lid.
#[derive(Clone, Copy, Debug)]
struct Axis {
    /// inner rows
    n: i64,
    /// rows below the split
    n_lo: i64,
    /// thickness of the rows below the split (m)
    s_lo: f64,
    /// thickness of the rows above the split (m)
    s_hi: f64,
    /// position of the split (m)
    split: f64,
}

impl Axis {
    /// `n` rows of equal thickness across `len`.
    fn uniform(len: f64, n: i64) -> Axis {
        let s = len / n as f64;
        Axis {
            n,
            n_lo: n,
            s_lo: s,
            s_hi: s,
            split: len,
        }
    }

    /// `n_lo` rows up to `split` and `n_hi` rows from there to `len`.
    fn split(split: f64, n_lo: i64, len: f64, n_hi: i64) -> Axis {
        Axis {
            n: n_lo + n_hi,
            n_lo,
            s_lo: split / n_lo as f64,
            s_hi: (len - split) / n_hi as f64,
            split,
        }
    }

    /// Lower face of row `k` (m).
    fn face(&self, k: i64) -> f64 {
        if k <= self.n_lo {
            k as f64 * self.s_lo
        } else {
            self.split + (k - self.n_lo) as f64 * self.s_hi
        }
    }

    /// Centre of row `k` (m).
    fn centre(&self, k: i64) -> f64 {
        0.5 * (self.face(k) + self.face(k + 1))
    }

    /// Thickness of row `k` (m).
    fn width(&self, k: i64) -> f64 {
        if k < self.n_lo {
            self.s_lo
        } else {
            self.s_hi
        }
    }

    /// The fractional row coordinate of `z`: `k + 1/2` at the centre of row k.
    fn index(&self, z: f64) -> f64 {
        if z <= self.split {
            z / self.s_lo
        } else {
            self.n_lo as f64 + (z - self.split) / self.s_hi
        }
    }

    /// Rows from the lower face whose centres lie below `len` (on a uniform axis:
    /// round(len / s)), at most `n`.
    fn rows_below(&self, len: f64) -> i64 {
        ((self.index(len) + 1e-9).round() as i64).clamp(0, self.n)
    }

    /// Row range [start, start + m) of a feature of `m` rows centred at `c`.
    fn centred(&self, c: f64, m: i64) -> (i64, i64) {
        let start = (self.index(c) - 0.5 * m as f64 + 1e-9).round() as i64;
        (start, start + m)
    }

    /// Length of rows [k0, k1) (m).
    fn span(&self, (k0, k1): (i64, i64)) -> f64 {
        self.face(k1) - self.face(k0)
    }
}

/// The expected maximum speed used for the default speed of sound (m/s), the largest of
/// - the dry-bed dam-break front speed 2 sqrt(g_eff h0) (Ritter), the fastest a layer of depth
///   h0 released under the effective gravity g_eff = |(a, g)| can move;
/// - sqrt(2 a L), the speed of liquid accelerated by the felt acceleration a across the tank
///   length L (under violent excitation the surge runs the length of the tank);
/// - when the steady tilt would lift the liquid to the lid (a L / (2 g) > H - h0), twice that:
///   the liquid slams the wall and the lid, and the jets of an impact leave at about twice the
///   impact speed (Wagner 1932). The stability matrix measured 4.5 m/s at a = 1 g and 9.3 m/s at
///   2 g in the 0.37 m tank (`sloshing-opt stability accel-1g accel-2g`), 1.7 and 2.4 times
///   sqrt(2 a L).
pub fn expected_max_speed(gravity: f64, accel: f64, depth: f64, length: f64, height: f64) -> f64 {
    let ritter = 2.0 * ((gravity * gravity + accel * accel).sqrt() * depth).sqrt();
    let surge = (2.0 * accel.abs() * length).sqrt();
    let reaches_lid = accel.abs() * length / (2.0 * gravity.max(1e-12)) > height - depth;
    ritter.max(if reaches_lid { 2.0 * surge } else { surge })
}

/// The realised geometry of a design at its own resolution and dimension (the design is
/// validated first): what a search keys its cache on and checks before it runs anything.
pub fn realised(d: &Design) -> Result<Realised, DesignError> {
    d.validate()?;
    // the lattice and the baffle layout fix the geometry; no particle is made
    let three = d.resolution.dim == 3;
    let lat = Lattice::of(d, three)?;
    let layout = BaffleLayout::of(d, &lat)?;
    Ok(layout.realise(d, &lat, d.resolution.dim))
}

/// Generate the particles and parameters of a design in `D` dimensions at its resolution.
pub fn generate<const D: usize>(design: &Design) -> Result<Setup<D>, DesignError> {
    let lat = Lattice::of(design, D == 3)?;
    let layout = BaffleLayout::of(design, &lat)?;
    let realised = layout.realise(design, &lat, D);
    let mut params = tank_params::<D>(design, &realised);
    let particles = tank_particles::<D>(design, &lat, &layout, &params);
    if design.solver.boundary == BoundaryMethod::Mdbc {
        params.ghosts = ghosts(&particles, &realised);
        // the plates' faces reflect too, as the tank's do with mDBC (`tank_params`)
        params.solids = layout.solids::<D>(&lat, design.solver.wall_damping);
    }
    Ok(Setup {
        particles,
        realised,
        params,
    })
}

/// mDBC ghost nodes by particle id: tank wall particles mirrored through the nearest point
/// of the tank's inside (a corner particle through the corner), baffle particles across the
/// nearest face of their plate (a side face, or the free edge: the top of a floor plate, the
/// bottom of a hanging one). Particles on a plate's mid-plane (the middle layer of an odd
/// count) get none and stay DBC: they are as far from both sides, with no one side to take
/// the density from.
fn ghosts<const D: usize>(p: &Particles<D>, g: &Realised) -> Vec<Option<SVector<f64, D>>> {
    let hi = [g.length, g.width, g.height];
    (0..p.len())
        .map(|i| {
            if p.kind[i] != Kind::Fixed {
                return None;
            }
            let x = p.pos[i];
            let mut out = x;
            if p.group[i] == group::BAFFLE {
                let xb = g
                    .baffle_x
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - x[0]).abs().total_cmp(&(b - x[0]).abs()))?;
                let t2 = 0.5 * g.baffle_thickness;
                let top = g.baffle_bottom + g.baffle_height;
                if (x[0] - xb).abs() < 0.25 * g.dx {
                    return None;
                }
                let dxf = t2 - (x[0] - xb).abs();
                let side = if x[0] >= xb { 1.0 } else { -1.0 };
                let (dz, zface) = if g.baffle_bottom > 0.0 {
                    (x[D - 1] - g.baffle_bottom, g.baffle_bottom)
                } else {
                    (top - x[D - 1], top)
                };
                if dxf <= dz {
                    out[0] = 2.0 * (xb + side * t2) - x[0];
                } else {
                    out[D - 1] = 2.0 * zface - x[D - 1];
                }
                return Some(out);
            }
            for a in 0..D {
                let lim = if a == D - 1 { hi[2] } else { hi[a] };
                let c = x[a].clamp(0.0, lim);
                out[a] = 2.0 * c - x[a];
            }
            Some(out)
        })
        .collect()
}

/// The tank on the lattice: the rows along each axis, liquid rows, wall layers.
struct Lattice {
    dx: f64,
    three: bool,
    x: Axis,
    /// across the width (3D; one row of the design's width in 2D)
    y: Axis,
    /// vertical: the liquid rows below the fill height, the rows above it to the lid
    z: Axis,
    /// wall layers: the kernel support in whole dx
    layers: i64,
}

impl Lattice {
    fn of(design: &Design, three: bool) -> Result<Lattice, DesignError> {
        let dx = design.resolution.dx;
        let t = &design.tank;
        let s = &design.solver;
        let nx = rows(t.length, dx);
        let nz = rows(t.height, dx);
        let ny = if three { rows(t.width, dx) } else { 1 };
        for (key, n, what) in [
            ("tank.length", nx, t.length),
            ("tank.height", nz, t.height),
            ("tank.width", ny, t.width),
        ] {
            if n < 4 && (three || key != "tank.width") {
                return Err(refuse(
                    key,
                    format!(
                        "{what} m is only {n} particle rows at dx = {dx} m: at least 4 are needed"
                    ),
                ));
            }
        }
        let h0 = t.fill * t.height;
        let nfill = rows(h0, dx);
        let n_up = rows(t.height - h0, dx);
        if nfill < 2 || n_up < 1 {
            return Err(refuse(
                "tank.fill",
                format!(
                    "{} x {} m gives {nfill} particle rows of liquid and {n_up} above it at dx = {dx} m: at least 2 of liquid and 1 above are needed",
                    t.fill, t.height
                ),
            ));
        }
        let support = s.kernel.support_factor() * s.h_ratio * dx;
        let layers = (support / dx - 1e-9).ceil().max(1.0) as i64;
        // refuse before any particle is allocated: the whole lattice with its wall layers
        let side = |n: i64| n as f64 + 2.0 * layers as f64;
        let count = side(nx) * side(nfill + n_up) * if three { side(ny) } else { 1.0 };
        crate::sph::limits::check_particles(count).map_err(|m| {
            let w = if three {
                format!(" x {}", t.width)
            } else {
                String::new()
            };
            refuse(
                "resolution.dx",
                format!(
                    "{dx} m on the tank {} x {}{w} m gives a lattice of {m}",
                    t.length, t.height
                ),
            )
        })?;
        Ok(Lattice {
            dx,
            three,
            x: Axis::uniform(t.length, nx),
            y: Axis::uniform(t.width, ny),
            z: Axis::split(h0, nfill, t.height, n_up),
            layers,
        })
    }

    /// Volume of the particle in rows (i, j, k) (m^D; 2D: per unit width).
    fn volume(&self, i: i64, j: i64, k: i64) -> f64 {
        let v = self.x.width(i) * self.z.width(k);
        if self.three {
            v * self.y.width(j)
        } else {
            v
        }
    }
}

/// The baffles on the lattice: their columns, rows and holes.
#[derive(Default)]
struct BaffleLayout {
    /// [c0, c1) lattice columns of each baffle along x
    columns: Vec<(i64, i64)>,
    /// [k0, k1) lattice rows of the baffles along z
    z_rows: (i64, i64),
    /// columns of each baffle (its thickness)
    thick: i64,
    /// [r0, r1) rows of each row of holes, lowest first
    hole_bands: Vec<(i64, i64)>,
    /// [c0, c1) columns of each hole along y (3D)
    hole_cols: Vec<(i64, i64)>,
    /// columns of a hole along y (3D)
    hole_len_rows: i64,
    /// holes per baffle
    holes: usize,
}

impl BaffleLayout {
    fn of(design: &Design, lat: &Lattice) -> Result<BaffleLayout, DesignError> {
        let b = &design.baffles;
        let mut l = BaffleLayout::default();
        if b.count == 0 {
            return Ok(l);
        }
        l.columns(design, lat)?;
        if b.holes > 0 {
            l.holes(design, lat)?;
        }
        Ok(l)
    }

    /// Thickness, height and the columns of every baffle.
    fn columns(&mut self, design: &Design, lat: &Lattice) -> Result<(), DesignError> {
        let b = &design.baffles;
        let (dx, nx) = (lat.dx, lat.x.n);
        let thick = rows(b.thickness, lat.x.s_lo);
        if thick < 2 {
            return Err(refuse(
                "baffles.thickness",
                format!(
                    "{} m snaps to {thick} particle layer(s) at dx = {dx} m: at least 2 layers are needed to hold the liquid (use a thickness >= {:.4} m or a smaller dx)",
                    b.thickness,
                    1.5 * dx
                ),
            ));
        }
        let z_rows = match b.mount {
            Mount::Floor => (0, lat.z.rows_below(b.height)),
            Mount::Lid => (lat.z.rows_below(design.tank.height - b.height), lat.z.n),
        };
        if z_rows.1 - z_rows.0 < 1 {
            return Err(refuse(
                "baffles.height",
                format!("{} m is below one particle row at dx = {dx} m", b.height),
            ));
        }
        if b.mount == Mount::Lid && z_rows.0 < 1 {
            return Err(refuse(
                "baffles.height",
                format!("{} m from the lid leaves no particle row of gap above the floor at dx = {dx} m: a baffle hanging from the lid needs a gap below it (or use mount = \"floor\")", b.height),
            ));
        }
        // equally spaced baffles are placed by their count and thickness; given ones by position
        let where_key = if !b.positions.is_empty() {
            "baffles.positions"
        } else if b.spacing != 1.0 {
            "baffles.spacing"
        } else {
            "baffles.count"
        };
        for k in 0..b.count {
            let xc = if b.positions.is_empty() {
                design.tank.length * ((k + 1) as f64 / (b.count + 1) as f64).powf(b.spacing)
            } else {
                b.positions[k]
            };
            let (c0, c1) = lat.x.centred(xc, thick);
            if c0 < 1 || c1 > nx - 1 {
                return Err(refuse(
                    where_key,
                    format!("baffle {k} at x = {xc:.4} m touches a tank wall: leave at least one particle column of liquid"),
                ));
            }
            if let Some(&(_, prev_end)) = self.columns.last() {
                if c0 <= prev_end {
                    return Err(refuse(
                        where_key,
                        format!("baffle {k} at x = {xc:.4} m overlaps or touches baffle {} at dx = {dx} m", k - 1),
                    ));
                }
            }
            self.columns.push((c0, c1));
        }
        self.thick = thick;
        self.z_rows = z_rows;
        Ok(())
    }

    /// The rows of each row of holes (in 2D one slot per row, of the same open area per width)
    /// and, in 3D, the columns of each hole across the width.
    fn holes(&mut self, design: &Design, lat: &Lattice) -> Result<(), DesignError> {
        let (b, t) = (&design.baffles, &design.tank);
        let (dx, three, (z0, z1)) = (lat.dx, lat.three, self.z_rows);
        self.holes = b.holes;
        let (open_h, what) = if three {
            (b.hole_height, "baffles.hole_height")
        } else {
            // 2D: a row of holes collapses into one horizontal slot with the same open area per
            // unit width as the 3D baffle, so 2D and 3D baffles pass the same flow area.
            (
                b.holes as f64 * b.hole_length * b.hole_height / t.width,
                "baffles.hole_height",
            )
        };
        let nh = rows(open_h, dx);
        if nh < 1 {
            return Err(refuse(
                what,
                if three {
                    format!(
                        "{} m is smaller than dx = {dx} m: the hole cannot be resolved",
                        b.hole_height
                    )
                } else {
                    format!(
                        "in 2D the {} holes of {} x {} m become a slot of the same open area per width, {open_h:.5} m high, smaller than dx = {dx} m: it cannot be resolved",
                        b.holes, b.hole_length, b.hole_height
                    )
                },
            ));
        }
        for row in 0..b.hole_rows.max(1) {
            let zc = b.hole_centre_height + 2.0 * row as f64 * b.hole_height;
            let (r0, r1) = lat.z.centred(zc, nh);
            let key = if row == 0 {
                "baffles.hole_centre_height"
            } else {
                "baffles.hole_rows"
            };
            if r0 < z0 || r1 > z1 {
                return Err(refuse(
                    key,
                    format!(
                        "the rows {r0}..{r1} of hole row {row} (z = {:.4} to {:.4} m) lie outside the baffle's rows {z0}..{z1} at dx = {dx} m",
                        lat.z.face(r0),
                        lat.z.face(r1)
                    ),
                ));
            }
            if let Some(&(_, prev)) = self.hole_bands.last() {
                if r0 <= prev {
                    return Err(refuse(
                        key,
                        format!("hole rows {} and {row} touch at dx = {dx} m: leave at least one particle row of plate between them", row - 1),
                    ));
                }
            }
            self.hole_bands.push((r0, r1));
        }
        if three {
            self.hole_len_rows = rows(b.hole_length, lat.y.s_lo);
            if self.hole_len_rows < 1 {
                return Err(refuse(
                    "baffles.hole_length",
                    format!(
                        "{} m is smaller than dx = {dx} m: the hole cannot be resolved",
                        b.hole_length
                    ),
                ));
            }
            for k in 0..b.holes {
                let yc = (k as f64 + 0.5) * t.width / b.holes as f64;
                let (c0, c1) = lat.y.centred(yc, self.hole_len_rows);
                if c0 < 0 || c1 > lat.y.n {
                    return Err(refuse(
                        "baffles.hole_length",
                        format!("hole {k} reaches outside the tank width at dx = {dx} m"),
                    ));
                }
                if let Some(&(_, e)) = self.hole_cols.last() {
                    if c0 <= e {
                        return Err(refuse(
                            "baffles.holes",
                            format!("{} holes of {} m overlap at dx = {dx} m: leave at least one particle column between holes", b.holes, b.hole_length),
                        ));
                    }
                }
                self.hole_cols.push((c0, c1));
            }
        }
        Ok(())
    }

    /// Every plate's solid as boxes between its holes (faces on the lattice's faces, half a
    /// spacing beyond the outer particle layers): the rows between hole bands across the whole
    /// width, and within a band in 3D the pieces between the holes (in 2D a band is a slot).
    fn solids<const D: usize>(&self, lat: &Lattice, damping: f64) -> Vec<SolidBox<D>> {
        let three = D == 3;
        let (z0, z1) = self.z_rows;
        // [k0, k1) rows and whether they are a band of holes
        let mut cuts = Vec::new();
        let mut k = z0;
        if self.holes > 0 {
            for &(r0, r1) in &self.hole_bands {
                let (r0, r1) = (r0.clamp(z0, z1), r1.clamp(z0, z1));
                if r0 > k {
                    cuts.push((k, r0, false));
                }
                if r1 > r0.max(k) {
                    cuts.push((r0.max(k), r1, true));
                }
                k = k.max(r1);
            }
        }
        if z1 > k {
            cuts.push((k, z1, false));
        }
        // y pieces of a band (3D): between the holes' columns
        let mut pieces = Vec::new();
        let mut j = 0;
        for &(c0, c1) in &self.hole_cols {
            if c0 > j {
                pieces.push((j, c0));
            }
            j = j.max(c1);
        }
        if lat.y.n > j {
            pieces.push((j, lat.y.n));
        }
        let mut out = Vec::new();
        let mut push = |c: (i64, i64), y: (i64, i64), z: (i64, i64)| {
            let (mut lo, mut hi) = (SVector::<f64, D>::zeros(), SVector::<f64, D>::zeros());
            lo[0] = lat.x.face(c.0);
            hi[0] = lat.x.face(c.1);
            if three {
                lo[1] = lat.y.face(y.0);
                hi[1] = lat.y.face(y.1);
            }
            lo[D - 1] = lat.z.face(z.0);
            hi[D - 1] = lat.z.face(z.1);
            out.push(SolidBox { lo, hi, damping });
        };
        for &c in &self.columns {
            for &(k0, k1, band) in &cuts {
                if !band {
                    push(c, (0, lat.y.n), (k0, k1));
                } else if three {
                    for &y in &pieces {
                        push(c, y, (k0, k1));
                    }
                }
            }
        }
        out
    }

    fn in_hole(&self, three: bool, j: i64, k: i64) -> bool {
        if self.holes == 0 || !self.hole_bands.iter().any(|&(r0, r1)| k >= r0 && k < r1) {
            return false;
        }
        !three || self.hole_cols.iter().any(|&(c0, c1)| j >= c0 && j < c1)
    }

    fn baffle_at(&self, three: bool, i: i64, j: i64, k: i64) -> bool {
        k >= self.z_rows.0
            && k < self.z_rows.1
            && self.columns.iter().any(|&(c0, c1)| i >= c0 && i < c1)
            && !self.in_hole(three, j, k)
    }

    /// The realised geometry and the baffle volume.
    fn realise(&self, design: &Design, lat: &Lattice, dim: usize) -> Realised {
        let (b, t) = (&design.baffles, &design.tank);
        let three = lat.three;
        let hole_len_rows = self.hole_len_rows;
        let first_band = self.hole_bands.first().copied().unwrap_or((0, 0));
        let bands = self.hole_bands.len() as f64;
        let columns = &self.columns;
        let width = if three {
            lat.y.span((0, lat.y.n))
        } else {
            t.width
        };
        let hole_h = lat.z.span(first_band);
        // holes are centred rows of equal width: each spans hole_len_rows columns of y
        let hole_len = hole_len_rows as f64 * lat.y.s_lo;
        let hole_area = if b.holes == 0 {
            0.0
        } else if three {
            bands * b.holes as f64 * hole_len * hole_h
        } else {
            bands * hole_h * width
        };
        let baffle_height = lat.z.span(self.z_rows);
        let baffle_thickness = self.thick as f64 * lat.x.s_lo;
        let baffle_volume = b.count.min(columns.len()) as f64
            * baffle_thickness
            * (baffle_height * width - hole_area);
        Realised {
            dim,
            dx: lat.dx,
            length: lat.x.span((0, lat.x.n)),
            height: lat.z.span((0, lat.z.n)),
            width,
            fill_height: lat.z.face(lat.z.n_lo),
            layers: lat.layers as usize,
            baffle_x: columns
                .iter()
                .map(|&(c0, c1)| 0.5 * (lat.x.face(c0) + lat.x.face(c1)))
                .collect(),
            baffle_height,
            baffle_bottom: lat.z.face(self.z_rows.0),
            baffle_thickness,
            holes: if b.count > 0 { b.holes } else { 0 },
            hole_rows: self.hole_bands.len().max(1),
            hole_length: hole_len,
            hole_height: hole_h,
            hole_centre_height: 0.5 * (lat.z.face(first_band.0) + lat.z.face(first_band.1)),
            baffle_volume_m3: baffle_volume,
        }
    }
}

/// Solver parameters of the tank: c0 from the expected speed, reflective walls where asked,
/// the domain the liquid must stay in.
fn tank_params<const D: usize>(design: &Design, realised: &Realised) -> SimParams<D> {
    let s = &design.solver;
    let dx = realised.dx;
    let fill_height = realised.fill_height;
    let three = D == 3;
    let accel = design.excitation.acceleration;
    let g = design.excitation.gravity;
    let c0 = s.c0.unwrap_or_else(|| {
        s.c0_factor * expected_max_speed(g, accel, fill_height, realised.length, realised.height)
    });
    let mut hi = SVector::<f64, D>::zeros();
    hi[0] = realised.length;
    if three {
        hi[1] = realised.width;
    }
    hi[D - 1] = realised.height;
    let mut walls = Vec::new();
    if matches!(
        s.boundary,
        BoundaryMethod::Reflective | BoundaryMethod::Mdbc
    ) {
        for a in 0..D {
            let mut n = SVector::<f64, D>::zeros();
            n[a] = 1.0;
            walls.push(Wall {
                plane: Plane {
                    point: SVector::zeros(),
                    normal: n,
                },
                damping: s.wall_damping,
            });
            walls.push(Wall {
                plane: Plane {
                    point: hi,
                    normal: -n,
                },
                damping: s.wall_damping,
            });
        }
    }
    // tanks under a body force: diffusion without its hydrostatic part (the steady tilt)
    let mut params: SimParams<D> = s.params(
        Diffusion::Fourtakas,
        dx,
        c0,
        BodyForce {
            gravity: g,
            accel,
            duration: design.excitation.duration,
            ramp: design.excitation.ramp,
        },
        Repulsion::monaghan(dx, 5.0 * (g * g + accel * accel).sqrt() * fill_height),
        Some(Domain {
            lo: SVector::zeros(),
            hi,
            tolerance: 0.5 * dx,
        }),
    );
    params.walls = walls;
    params
}

/// The particles: walls (as deep as the kernel support), baffles and the hydrostatic liquid.
fn tank_particles<const D: usize>(
    design: &Design,
    lat: &Lattice,
    layout: &BaffleLayout,
    params: &SimParams<D>,
) -> Particles<D> {
    let s = &design.solver;
    let g = design.excitation.gravity;
    let eos = params.eos;
    let (three, layers) = (lat.three, lat.layers);
    // the liquid rows are the z rows below the split at the fill height
    let (nx, ny, nz, nfill) = (lat.x.n, lat.y.n, lat.z.n, lat.z.n_lo);
    let fill_height = lat.z.face(nfill);
    let mut particles = Particles::<D>::default();
    let (jlo, jhi) = if three {
        (-layers, ny + layers)
    } else {
        (0, 1)
    };
    let wall_kind = match s.boundary {
        BoundaryMethod::FixedParticles | BoundaryMethod::Mdbc => Some(Kind::Fixed),
        BoundaryMethod::Repulsive => Some(Kind::Repulsive),
        BoundaryMethod::Reflective => None,
    };
    let baffle_kind = if s.boundary == BoundaryMethod::Repulsive {
        Kind::Repulsive
    } else {
        Kind::Fixed
    };
    for k in -layers..nz + layers {
        for j in jlo..jhi {
            for i in -layers..nx + layers {
                let mut x = SVector::<f64, D>::zeros();
                x[0] = lat.x.centre(i);
                if three {
                    x[1] = lat.y.centre(j);
                }
                x[D - 1] = lat.z.centre(k);
                let depth = fill_height - x[D - 1];
                let rho = eos.hydrostatic_density(g, depth);
                let mass = rho * lat.volume(i, j, k);
                let outside = [
                    (-i).max(i - (nx - 1)),
                    if three { (-j).max(j - (ny - 1)) } else { 0 },
                    (-k).max(k - (nz - 1)),
                ];
                let out_max = outside.iter().copied().max().unwrap_or(0);
                if out_max > 0 {
                    let Some(kind) = wall_kind else { continue };
                    if kind == Kind::Repulsive && out_max > 1 {
                        continue; // one layer of repulsive particles
                    }
                    particles.push(x, SVector::zeros(), rho, mass, kind, group::WALL);
                } else if layout.baffle_at(three, i, j, k) {
                    particles.push(x, SVector::zeros(), rho, mass, baffle_kind, group::BAFFLE);
                } else if k < nfill {
                    particles.push(x, SVector::zeros(), rho, mass, Kind::Fluid, group::FLUID);
                }
            }
        }
    }
    particles
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(extra: &str) -> Design {
        let text = format!(
            r#"
[tank]
length = 0.37
height = 0.14
width = 0.30
fill = 0.25
[excitation]
acceleration = 1.6
duration = 1.0
end_time = 1.0
[resolution]
dx = 0.005
dim = 3
{extra}
"#
        );
        Design::from_toml(&text, "t.toml").unwrap()
    }

    /// With mDBC the plates' solid is reflective boxes that hold every baffle particle and no
    /// liquid, their volume the realised baffle volume (holes cut out: in 3D pieces between the
    /// holes, in 2D the slot open); DBC plates have none. (Both rows of holes lie below the fill
    /// height: `realise` takes every band as tall as the first, which a band across the fill
    /// height's change of row spacing is not.)
    #[test]
    fn mdbc_plates_are_reflective_boxes() {
        let holes = "[baffles]\ncount = 2\nheight = 0.06\nthickness = 0.01\nholes = 3\nhole_rows = 2\nhole_length = 0.04\nhole_height = 0.008\nhole_centre_height = 0.01";
        let dbc = format!("{holes}\n[solver]\nboundary = \"fixed-particles\"");
        assert!(generate::<3>(&design(&dbc))
            .unwrap()
            .params
            .solids
            .is_empty());
        let mdbc = format!("{holes}\n[solver]\nboundary = \"mdbc\"");
        fn check<const D: usize>(d: &Design, expect: usize) {
            let s = generate::<D>(d).unwrap();
            let boxes = &s.params.solids;
            assert_eq!(boxes.len(), expect, "{D}D boxes");
            let inside = |x: &SVector<f64, D>| {
                boxes
                    .iter()
                    .filter(|b| (0..D).all(|a| x[a] > b.lo[a] && x[a] < b.hi[a]))
                    .count()
            };
            let p = &s.particles;
            for i in 0..p.len() {
                let n = inside(&p.pos[i]);
                match (p.kind[i], p.group[i]) {
                    (Kind::Fixed, group::BAFFLE) => assert_eq!(n, 1, "{:?}", p.pos[i]),
                    _ => assert_eq!(n, 0, "{:?} {:?}", p.kind[i], p.pos[i]),
                }
            }
            let width = if D == 3 { 1.0 } else { s.realised.width };
            let volume: f64 = boxes
                .iter()
                .map(|b| (0..D).map(|a| b.hi[a] - b.lo[a]).product::<f64>() * width)
                .sum();
            let want = s.realised.baffle_volume_m3;
            assert!(
                (volume / want - 1.0).abs() < 1e-9,
                "{D}D: {volume} against {want}"
            );
        }
        let mut d = design(&mdbc);
        // 3D: per plate, three solid bands (below, between and above the two rows of holes)
        // and four pieces in each of the two bands of three holes
        check::<3>(&d, 2 * (3 + 2 * 4));
        // 2D: the two slots are open, three solid bands per plate
        d.resolution.dim = 2;
        d.resolution.dx = 0.003;
        check::<2>(&d, 2 * 3);
    }

    /// A baffle hanging from the lid leaves the gap below it to the liquid: no baffle particle
    /// below its lower edge, whole rows above it up to the lid.
    #[test]
    fn hanging_baffle_leaves_a_gap_below() {
        let d = design("[baffles]\ncount = 1\nheight = 0.11\nthickness = 0.01\nmount = \"lid\"");
        let s = generate::<2>(&d).unwrap();
        let r = &s.realised;
        assert!(
            (r.baffle_bottom + r.baffle_height - 0.14).abs() < 1e-12,
            "{r:?}"
        );
        assert!(
            (r.baffle_bottom - 0.03).abs() < 0.5 * 0.005,
            "gap {}",
            r.baffle_bottom
        );
        let z: Vec<f64> = (0..s.particles.len())
            .filter(|&k| s.particles.group[k] == group::BAFFLE)
            .map(|k| s.particles.pos[k][1])
            .collect();
        assert!(!z.is_empty());
        assert!(z.iter().all(|&z| z > r.baffle_bottom && z < 0.14), "{z:?}");
        // a hanging plate as tall as the tank leaves no gap: refused by its height
        let full = design("[baffles]\ncount = 1\nheight = 0.14\nthickness = 0.01\nmount = \"lid\"");
        assert_eq!(generate::<2>(&full).err().unwrap().key, "baffles.height");
    }

    /// The spacing law places baffle k at L (k/(n + 1))^p (snapped to the lattice).
    #[test]
    fn spacing_law_places_the_baffles() {
        let d = design("[baffles]\ncount = 2\nheight = 0.05\nthickness = 0.01\nspacing = 0.5");
        let r = generate::<2>(&d).unwrap().realised;
        for (k, x) in r.baffle_x.iter().enumerate() {
            let want = 0.37 * ((k + 1) as f64 / 3.0).powf(0.5);
            assert!(
                (x - want).abs() <= 0.5 * 0.005 + 1e-12,
                "baffle {k} at {x}, law {want}"
            );
        }
        let crowded =
            design("[baffles]\ncount = 4\nheight = 0.05\nthickness = 0.02\nspacing = 0.2");
        assert_eq!(
            generate::<2>(&crowded).err().unwrap().key,
            "baffles.spacing"
        );
    }

    /// Rows of holes stack up with one hole height of plate between them; each row opens the
    /// same area, and a row that leaves the plate is refused by `hole_rows`.
    #[test]
    fn hole_rows_stack_up_the_plate() {
        let holes = |rows: usize| {
            design(&format!("[baffles]\ncount = 1\nheight = 0.08\nthickness = 0.01\nholes = 2\nhole_length = 0.05\nhole_height = 0.01\nhole_centre_height = 0.015\nhole_rows = {rows}"))
        };
        let one = generate::<3>(&holes(1)).unwrap().realised;
        let three = generate::<3>(&holes(3)).unwrap().realised;
        assert_eq!(three.hole_rows, 3);
        let open =
            |r: &Realised| r.baffle_thickness * r.baffle_height * r.width - r.baffle_volume_m3;
        assert!(
            (open(&three) - 3.0 * open(&one)).abs() < 1e-12,
            "{} vs {}",
            open(&three),
            open(&one)
        );
        let s = generate::<3>(&holes(3)).unwrap();
        // the plate between rows: baffle particles at z = 0.025 (between rows 0 and 1) across a hole
        let y_hole = 0.075; // centre of hole 0 of two across 0.30 m
        let at = |z: f64| {
            (0..s.particles.len()).any(|k| {
                let p = s.particles.pos[k];
                s.particles.group[k] == group::BAFFLE
                    && (p[2] - z).abs() < 0.003
                    && (p[1] - y_hole).abs() < 0.003
            })
        };
        assert!(!at(0.015) && at(0.025) && !at(0.035) && !at(0.055) && at(0.07));
        assert_eq!(
            generate::<3>(&holes(5)).err().unwrap().key,
            "baffles.hole_rows"
        );
    }

    #[test]
    fn no_baffle_tank_counts_match_the_lattice() {
        let s = generate::<3>(&design("")).unwrap();
        let (f, w) = (
            s.particles.count(Kind::Fluid),
            s.particles.count(Kind::Fixed),
        );
        assert_eq!(f, 74 * 60 * 7);
        assert_eq!(w, 80 * 66 * 34 - 74 * 60 * 28);
        assert_eq!(s.realised.baffle_volume_m3, 0.0);
        let s2 = generate::<2>(&design("")).unwrap();
        assert_eq!(s2.particles.count(Kind::Fluid), 74 * 7);
    }

    /// mDBC ghosts: a tank wall particle's ghost is its mirror image through the nearest
    /// point of the tank (inside the tank, the midpoint on the tank's surface); a baffle
    /// particle's lies outside its plate; the middle layer of a three-layer plate stays DBC (no
    /// ghost); no ghost with DBC walls (`boundary = "fixed-particles"`).
    #[test]
    fn mdbc_ghosts_mirror_through_the_faces() {
        let dbc = generate::<2>(&design(
            "[baffles]\ncount = 2\nheight = 0.05\nthickness = 0.01\n[solver]\nboundary = \"fixed-particles\"",
        ));
        assert!(dbc.unwrap().params.ghosts.is_empty());
        for (t, layers) in [(0.01, 2), (0.015, 3)] {
            let d = design(&format!(
                "[baffles]\ncount = 2\nheight = 0.05\nthickness = {t}\n[solver]\nboundary = \"mdbc\""
            ));
            let s = generate::<2>(&d).unwrap();
            let (p, r) = (&s.particles, &s.realised);
            let g = &s.params.ghosts;
            assert_eq!(g.len(), p.len());
            assert_eq!(
                s.params.walls.len(),
                4,
                "the tank faces are reflective planes too"
            );
            let (mut walls, mut baffles) = (0, 0);
            for i in 0..p.len() {
                let x = p.pos[i];
                match (p.kind[i], p.group[i], g[p.id[i] as usize]) {
                    (Kind::Fluid, _, None) => {}
                    (Kind::Fixed, group::WALL, Some(xg)) => {
                        let mid = (x + xg) * 0.5;
                        assert!(xg[0] > 0.0 && xg[0] < r.length && xg[1] > 0.0 && xg[1] < r.height);
                        let on_face = [mid[0], r.length - mid[0], mid[1], r.height - mid[1]]
                            .iter()
                            .any(|d| d.abs() < 1e-12);
                        assert!(on_face, "wall particle {x:?}: ghost {xg:?}");
                        walls += 1;
                    }
                    (Kind::Fixed, group::BAFFLE, ghost) => {
                        let xb = r
                            .baffle_x
                            .iter()
                            .copied()
                            .min_by(|a, b| (a - x[0]).abs().total_cmp(&(b - x[0]).abs()));
                        let xb = xb.unwrap();
                        let Some(xg) = ghost else {
                            assert_eq!(layers, 3, "baffle particle {x:?} without a ghost");
                            assert!((x[0] - xb).abs() < 1e-12);
                            continue;
                        };
                        let outside = (xg[0] - xb).abs() > 0.5 * r.baffle_thickness
                            || xg[1] > r.baffle_height;
                        assert!(
                            outside,
                            "baffle particle {x:?}: ghost {xg:?} inside the plate"
                        );
                        baffles += 1;
                    }
                    other => panic!("particle {x:?}: {other:?}"),
                }
            }
            assert!(walls > 0);
            assert!(baffles > 0);
        }
    }

    #[test]
    fn seed_design_is_snapped_and_its_volume_counted() {
        let d = design(
            "[baffles]\ncount = 3\nheight = 0.0555\nthickness = 0.00925\nholes = 3\nhole_length = 0.0185\nhole_height = 0.00925\nhole_centre_height = 0.03",
        );
        let s = generate::<3>(&d).unwrap();
        let r = &s.realised;
        assert_eq!(r.baffle_thickness, 0.01);
        assert!((r.baffle_height - 0.055).abs() < 1e-12);
        assert!((r.hole_length - 0.02).abs() < 1e-12);
        assert!((r.hole_height - 0.01).abs() < 1e-12);
        let expect = 3.0 * 0.01 * (0.055 * 0.30 - 3.0 * 0.02 * 0.01);
        assert!((r.baffle_volume_m3 - expect).abs() < 1e-12);
        // the baffle particles are exactly that volume over dx^3
        let nb = s
            .particles
            .group
            .iter()
            .filter(|&&g| g == group::BAFFLE)
            .count();
        assert!((nb as f64 * 0.005f64.powi(3) - expect).abs() < 1e-9);
        // 2D: the slot of equal open area per width (3*0.0185*0.00925/0.3 = 1.7 mm) is below dx
        let e = generate::<2>(&d).err().unwrap();
        assert_eq!(e.key, "baffles.hole_height");
    }

    #[test]
    fn impossible_geometry_is_refused_with_the_dimension() {
        let thin = design("[baffles]\ncount = 1\nheight = 0.05\nthickness = 0.004");
        assert_eq!(generate::<2>(&thin).err().unwrap().key, "baffles.thickness");
        // 30 baffles of 1 cm fit in 0.37 m, but not with a column of liquid between them
        let crowded = design("[baffles]\ncount = 30\nheight = 0.05\nthickness = 0.01");
        assert_eq!(generate::<2>(&crowded).err().unwrap().key, "baffles.count");
        let tiny_hole = design(
            "[baffles]\ncount = 1\nheight = 0.05\nthickness = 0.01\nholes = 1\nhole_length = 0.002\nhole_height = 0.01\nhole_centre_height = 0.02",
        );
        assert_eq!(
            generate::<3>(&tiny_hole).err().unwrap().key,
            "baffles.hole_length"
        );
    }
}
