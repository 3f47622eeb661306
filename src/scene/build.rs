//! Turning a scene into particles and solver parameters: keyword-file parts, boxes, balls and
//! lines on the dx lattice, symmetry planes, reflective walls, the domain, the speed of sound.

use super::kfile;
use super::{
    vecd, BallSource, BoxSource, KfileSource, LineSource, MassFrom, MotionSpec, Prepared, Role,
    Scene,
};
use crate::io::input::DesignError;
use crate::sph::options::SolverOptions;
use crate::sph::particles::{group, Kind, Particles};
use crate::sph::solver::{
    BodyForce, Diffusion, Domain, MovingBody, Plane, Precision, Repulsion, SimParams, Wall,
};
use nalgebra::SVector;
use std::path::{Path, PathBuf};

fn key_err(key: &str, msg: String) -> DesignError {
    DesignError::key(key, msg)
}

/// Particle kind and output group of a role.
fn kind_of(r: Role) -> (Kind, u8) {
    match r {
        Role::Fluid => (Kind::Fluid, group::FLUID),
        Role::Fixed => (Kind::Fixed, group::WALL),
        Role::Repulsive => (Kind::Repulsive, group::OBSTACLE),
    }
}

/// A keyword file's (x, y, z) in this scene's dimension (2D: x-z).
fn pick<const D: usize>(x: [f64; 3]) -> SVector<f64, D> {
    if D == 3 {
        SVector::<f64, D>::from_fn(|i, _| x[i])
    } else {
        SVector::<f64, D>::from_fn(|i, _| if i == 0 { x[0] } else { x[2] })
    }
}

/// Lattice points origin + (i + 1/2) dx for i in [start, start + counts) along every axis,
/// first axis fastest (boxes: start 0 from their corner; balls: start -m from their centre).
fn for_each_lattice_point<const D: usize>(
    origin: SVector<f64, D>,
    start: i64,
    counts: [usize; D],
    dx: f64,
    mut f: impl FnMut(SVector<f64, D>),
) {
    if counts.contains(&0) {
        return;
    }
    let mut idx = [0usize; D];
    loop {
        f(SVector::<f64, D>::from_fn(|a, _| {
            origin[a] + ((start + idx[a] as i64) as f64 + 0.5) * dx
        }));
        let mut a = 0;
        while a < D {
            idx[a] += 1;
            if idx[a] < counts[a] {
                break;
            }
            idx[a] = 0;
            a += 1;
        }
        if a == D {
            return;
        }
    }
}

/// The particles and planes collected from a scene's sources, in the order they are given.
struct Builder<const D: usize> {
    dx: f64,
    /// dx^D (m^D)
    vol: f64,
    rho0: f64,
    particles: Particles<D>,
    warnings: Vec<String>,
    symmetry: Vec<Plane<D>>,
    gravity: f64,
    /// (h/dx, where it came from) of the keyword files' CSLH
    h_ratio_from_file: Option<(f64, String)>,
    /// (first particle, source key, hydrostatic start) of every source, in order
    sources: Vec<(usize, String, bool)>,
    /// the moving bodies (boxes with a `motion`), body k in group `MOVING + k`
    bodies: Vec<MovingBody<D>>,
}

impl<const D: usize> Builder<D> {
    /// Particles added from now on come from `key`.
    /// Particles added from now on come from `key`; `hydrostatic`: its liquid starts
    /// hydrostatic.
    fn source(&mut self, key: String, hydrostatic: bool) {
        self.sources.push((self.particles.len(), key, hydrostatic));
    }

    /// Whether each particle's source starts hydrostatic.
    fn hydrostatic_flags(&self) -> Vec<bool> {
        let mut flags = vec![false; self.particles.len()];
        for (k, s) in self.sources.iter().enumerate() {
            let end = self.sources.get(k + 1).map_or(flags.len(), |n| n.0);
            flags[s.0..end].fill(s.2);
        }
        flags
    }

    /// The source key of particle `i`.
    fn source_of(&self, i: usize) -> &str {
        let k = self.sources.partition_point(|s| s.0 <= i);
        k.checked_sub(1)
            .map(|k| self.sources[k].1.as_str())
            .unwrap_or("?")
    }

    /// Liquid must start where the run keeps it: on the liquid side of every reflective wall
    /// and symmetry plane (a wall would mirror it in silently) and inside the domain.
    fn check_liquid_inside(
        &self,
        walls: &[Wall<D>],
        domain: Option<&Domain<D>>,
    ) -> Result<(), DesignError> {
        let p = &self.particles;
        let planes = walls
            .iter()
            .map(|w| w.plane)
            .enumerate()
            .map(|(n, pl)| (format!("wall[{n}]"), pl))
            .chain(
                self.symmetry
                    .iter()
                    .enumerate()
                    .map(|(n, pl)| (format!("symmetry plane {n}"), *pl)),
            );
        let fluid: Vec<usize> = (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid).collect();
        for (name, pl) in planes {
            if let Some(&i) = fluid.iter().find(|&&i| pl.distance(&p.pos[i]) < 0.0) {
                let n = fluid
                    .iter()
                    .filter(|&&i| pl.distance(&p.pos[i]) < 0.0)
                    .count();
                return Err(key_err(
                    self.source_of(i),
                    format!(
                        "{n} fluid particle(s) start behind {name} (point {:?}, normal {:?} into the liquid), e.g. at {:?} m: move the liquid or the wall",
                        pl.point.as_slice(),
                        pl.normal.as_slice(),
                        p.pos[i].as_slice()
                    ),
                ));
            }
        }
        if let Some(d) = domain {
            let outside = |x: &SVector<f64, D>| {
                (0..D).any(|a| x[a] < d.lo[a] - d.tolerance || x[a] > d.hi[a] + d.tolerance)
            };
            if let Some(&i) = fluid.iter().find(|&&i| outside(&p.pos[i])) {
                return Err(key_err(
                    self.source_of(i),
                    format!(
                        "a fluid particle starts at {:?} m, outside the domain {:?} .. {:?} m: enlarge [domain] or move the liquid",
                        p.pos[i].as_slice(),
                        d.lo.as_slice(),
                        d.hi.as_slice()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The particles of keyword file `n`, with its symmetry planes, CSLH and gravity.
    fn add_kfile(
        &mut self,
        scene: &Scene,
        n: usize,
        k: &KfileSource,
        dir: &Path,
    ) -> Result<(), DesignError> {
        let key = format!("kfile[{n}]");
        let inc: Vec<PathBuf> = k.include_paths.iter().map(|p| dir.join(p)).collect();
        let kf = kfile::read(&dir.join(&k.path), k.units, &inc)
            .map_err(|e| key_err(&format!("{key}.path"), e.to_string()))?;
        self.warnings.extend(kf.warnings.iter().cloned());
        let off = match &k.offset {
            Some(o) if o.len() == 3 => [o[0], o[1], o[2]],
            Some(o) => {
                return Err(key_err(
                    &format!("{key}.offset"),
                    format!("{o:?}: give 3 components (x, y, z) as in the file"),
                ))
            }
            None => [0.0; 3],
        };
        for pid in k.parts.keys() {
            let id: i64 = pid.parse().map_err(|_| {
                key_err(&format!("{key}.parts"), format!("'{pid}' is not a part id"))
            })?;
            if !kf.particles.iter().any(|p| p.pid == id) {
                return Err(key_err(
                    &format!("{key}.parts"),
                    format!("part {id} has no particles in {}", k.path.display()),
                ));
            }
        }
        for p in &kf.particles {
            let role = k
                .parts
                .get(&p.pid.to_string())
                .copied()
                .unwrap_or(Role::Fluid);
            let (kind, g) = kind_of(role);
            let x = pick::<D>([p.pos[0] + off[0], p.pos[1] + off[1], p.pos[2] + off[2]]);
            let v = pick::<D>(p.vel);
            let mass = match k.mass {
                MassFrom::File => p.mass,
                MassFrom::Rho0 => self.rho0 * self.vol,
            };
            if mass.is_nan() || mass <= 0.0 {
                return Err(key_err(&format!("{key}.mass"), format!("particle {} has mass {mass}: use mass = \"rho0\" to give every particle rho0 dx^D", p.nid)));
            }
            // rest volume dx^D: the density that mass implies
            self.particles.push(x, v, mass / self.vol, mass, kind, g);
        }
        if k.use_cslh {
            let used: std::collections::BTreeSet<i64> =
                kf.particles.iter().map(|p| p.pid).collect();
            for pid in used {
                if let Some(c) = kf.parts.get(&pid).and_then(|p| p.cslh) {
                    match &self.h_ratio_from_file {
                        Some((c0, from)) if (c0 - c).abs() > 1e-12 => {
                            return Err(key_err(
                                &format!("{key}.use_cslh"),
                                format!("part {pid} has CSLH {c} but {from} has {c0}: the solver uses one smoothing length; set use_cslh = false and solver.h_ratio"),
                            ))
                        }
                        Some(_) => {}
                        None => self.h_ratio_from_file = Some((c, format!("part {pid} of {}", k.path.display()))),
                    }
                }
            }
        }
        if k.use_symmetry {
            for (pt, nrm) in &kf.symmetry_planes {
                let pt = [pt[0] + off[0], pt[1] + off[1], pt[2] + off[2]];
                self.symmetry.push(Plane {
                    point: pick::<D>(pt),
                    normal: pick::<D>(*nrm).normalize(),
                });
            }
        }
        if n == 0 && scene.body.gravity_from_kfile {
            self.gravity = kf.gravity.ok_or_else(|| {
                key_err(
                    "body.gravity_from_kfile",
                    format!("{} has no *LOAD_BODY_Z", k.path.display()),
                )
            })?;
        }
        Ok(())
    }

    /// A box of particles on the lattice from its lower corner.
    fn add_box(&mut self, n: usize, b: &BoxSource) -> Result<(), DesignError> {
        let key = format!("box[{n}]");
        let lo = vecd::<D>(&format!("{key}.min"), &b.min)?;
        let hi = vecd::<D>(&format!("{key}.max"), &b.max)?;
        let v = match &b.velocity {
            Some(v) => vecd::<D>(&format!("{key}.velocity"), v)?,
            None => SVector::zeros(),
        };
        let counts: [usize; D] =
            std::array::from_fn(|a| ((hi[a] - lo[a]) / self.dx + 1e-9).floor().max(0.0) as usize);
        if counts.contains(&0) {
            return Err(key_err(
                &key,
                format!(
                    "the box {:?}..{:?} is thinner than dx = {} m along an axis",
                    b.min, b.max, self.dx
                ),
            ));
        }
        let total: usize = counts.iter().product();
        if total > 50_000_000 {
            return Err(key_err(
                &key,
                format!("the box holds {total} particles: more than 5e7"),
            ));
        }
        let (kind, mut g) = kind_of(b.kind);
        if let Some(m) = &b.motion {
            g = self.add_body(&key, kind, m)?;
        }
        let vel = if kind == Kind::Fluid {
            v
        } else {
            SVector::zeros()
        };
        for_each_lattice_point(lo, 0, counts, self.dx, |x| {
            self.particles
                .push(x, vel, self.rho0, self.rho0 * self.vol, kind, g)
        });
        Ok(())
    }

    /// The moving body of box `key` with motion `m`; its output group.
    fn add_body(&mut self, key: &str, kind: Kind, m: &MotionSpec) -> Result<u8, DesignError> {
        let mkey = format!("{key}.motion");
        if kind != Kind::Fixed {
            return Err(key_err(
                &mkey,
                "only a box of kind \"fixed\" can move (a fluid box takes `velocity`)".into(),
            ));
        }
        let velocity = vecd::<D>(&format!("{mkey}.velocity"), &m.velocity)?;
        if !(m.start.is_finite() && m.start >= 0.0) {
            return Err(key_err(
                &format!("{mkey}.start"),
                format!("{} is not allowed: it must be a time >= 0 s", m.start),
            ));
        }
        if !(m.stop.is_finite() && m.stop > m.start) {
            return Err(key_err(
                &format!("{mkey}.stop"),
                format!(
                    "{} is not allowed: it must be a time after start = {} s",
                    m.stop, m.start
                ),
            ));
        }
        let g = group::MOVING as usize + self.bodies.len();
        let g = u8::try_from(g)
            .map_err(|_| key_err(&mkey, "more than 251 moving boxes".to_string()))?;
        self.bodies.push(MovingBody {
            velocity,
            start: m.start,
            stop: m.stop,
        });
        Ok(g)
    }

    /// A symmetry plane of the scene file.
    fn add_symmetry(&mut self, n: usize, sp: &super::PlaneSpec) -> Result<(), DesignError> {
        let p = vecd::<D>(&format!("symmetry[{n}].point"), &sp.point)?;
        let nv = vecd::<D>(&format!("symmetry[{n}].normal"), &sp.normal)?;
        if nv.norm() == 0.0 {
            return Err(key_err(
                &format!("symmetry[{n}].normal"),
                "a zero normal".into(),
            ));
        }
        self.symmetry.push(Plane {
            point: p,
            normal: nv.normalize(),
        });
        Ok(())
    }

    /// A ball (disc) on a lattice centred on it, clipped by the symmetry planes so far.
    fn add_ball(&mut self, n: usize, b: &BallSource) -> Result<(), DesignError> {
        let key = format!("ball[{n}]");
        let c = vecd::<D>(&format!("{key}.centre"), &b.centre)?;
        let v = match &b.velocity {
            Some(v) => vecd::<D>(&format!("{key}.velocity"), v)?,
            None => SVector::zeros(),
        };
        if !(b.radius >= 0.5 * self.dx && b.radius.is_finite()) {
            return Err(key_err(
                &format!("{key}.radius"),
                format!(
                    "{} is not allowed: a radius of at least dx/2 = {} m",
                    b.radius,
                    0.5 * self.dx
                ),
            ));
        }
        let m = (b.radius / self.dx).ceil() as i64;
        if (2 * m as u64).pow(D as u32) > 50_000_000 {
            return Err(key_err(
                &key,
                "the ball holds more than 5e7 particles".into(),
            ));
        }
        let (kind, g) = kind_of(b.kind);
        let vel = if kind == Kind::Fluid {
            v
        } else {
            SVector::zeros()
        };
        // a lattice centred on the ball; a ball that straddles a symmetry plane (of the
        // scene or a keyword file) keeps only its part on the liquid's side
        for_each_lattice_point(c, -m, [2 * m as usize; D], self.dx, |x| {
            if (x - c).norm() <= b.radius && self.symmetry.iter().all(|p| p.distance(&x) > 0.0) {
                self.particles
                    .push(x, vel, self.rho0, self.rho0 * self.vol, kind, g);
            }
        });
        Ok(())
    }

    /// Fixed or repulsive particles along a polyline (extruded along y in 3D).
    fn add_line(&mut self, n: usize, l: &LineSource) -> Result<(), DesignError> {
        let key = format!("line[{n}]");
        let (kind, g) = kind_of(l.kind);
        if kind == Kind::Fluid {
            return Err(key_err(
                &format!("{key}.kind"),
                "fluid is not allowed: a line holds fixed or repulsive particles".into(),
            ));
        }
        let spacing = l.spacing.unwrap_or(0.5 * self.dx);
        if !(spacing > 0.0 && spacing.is_finite()) {
            return Err(key_err(
                &format!("{key}.spacing"),
                format!("{spacing} is not allowed: a positive distance (m)"),
            ));
        }
        if l.points.len() < 2 {
            return Err(key_err(
                &format!("{key}.points"),
                "give at least two [x, z] points".into(),
            ));
        }
        let mut pts = Vec::with_capacity(l.points.len());
        for (k, p) in l.points.iter().enumerate() {
            let q = vecd::<2>(&format!("{key}.points[{k}]"), p)?;
            pts.push(q);
        }
        let ys: Vec<f64> = if D == 3 {
            let y = l.y.as_deref().ok_or_else(|| {
                key_err(
                    &format!("{key}.y"),
                    "a 3D scene needs the y range [y0, y1] of the line".into(),
                )
            })?;
            if y.len() != 2 || y[1].partial_cmp(&y[0]) != Some(std::cmp::Ordering::Greater) {
                return Err(key_err(
                    &format!("{key}.y"),
                    format!("{y:?} is not allowed: [y0, y1] with y1 > y0"),
                ));
            }
            let ny = ((y[1] - y[0]) / self.dx + 1e-9).floor().max(1.0) as usize;
            (0..ny).map(|j| y[0] + (j as f64 + 0.5) * self.dx).collect()
        } else {
            if l.y.is_some() {
                return Err(key_err(&format!("{key}.y"), "only for 3D scenes".into()));
            }
            vec![0.0]
        };
        // points every `spacing` along each segment, the vertices included once
        let mut xz = vec![pts[0]];
        for w in pts.windows(2) {
            let len = (w[1] - w[0]).norm();
            let k = (len / spacing).round().max(1.0) as usize;
            if k > 10_000_000 {
                return Err(key_err(&key, "more than 1e7 particles on a segment".into()));
            }
            for s in 1..=k {
                xz.push(w[0] + (w[1] - w[0]) * (s as f64 / k as f64));
            }
        }
        for q in &xz {
            for &y in &ys {
                let x = SVector::<f64, D>::from_fn(|a, _| match (a, D) {
                    (0, _) => q[0],
                    (1, 3) => y,
                    _ => q[1],
                });
                self.particles.push(
                    x,
                    SVector::zeros(),
                    self.rho0,
                    self.rho0 * self.vol,
                    kind,
                    g,
                );
            }
        }
        Ok(())
    }
}

/// The reflective walls of a scene.
fn walls<const D: usize>(scene: &Scene) -> Result<Vec<Wall<D>>, DesignError> {
    let mut walls = Vec::new();
    for (n, w) in scene.wall.iter().enumerate() {
        let p = vecd::<D>(&format!("wall[{n}].point"), &w.point)?;
        let nv = vecd::<D>(&format!("wall[{n}].normal"), &w.normal)?;
        if nv.norm() == 0.0 {
            return Err(key_err(
                &format!("wall[{n}].normal"),
                "a zero normal".into(),
            ));
        }
        let damping = w.damping.unwrap_or(0.1);
        if !(0.0..=1.0).contains(&damping) {
            return Err(key_err(
                &format!("wall[{n}].damping"),
                format!("{damping}: a fraction in [0, 1]"),
            ));
        }
        walls.push(Wall {
            plane: Plane {
                point: p,
                normal: nv.normalize(),
            },
            damping,
        });
    }
    Ok(walls)
}

/// The domain check of a scene.
fn domain<const D: usize>(scene: &Scene, dx: f64) -> Result<Option<Domain<D>>, DesignError> {
    let Some(d) = &scene.domain else {
        return Ok(None);
    };
    let lo = vecd::<D>("domain.min", &d.min)?;
    let hi = vecd::<D>("domain.max", &d.max)?;
    if let Some(a) = (0..D).find(|&a| lo[a] >= hi[a]) {
        return Err(key_err(
            "domain",
            format!(
                "min {:?} is not below max {:?} along axis {a}: give min < max on every axis",
                d.min, d.max
            ),
        ));
    }
    let tolerance = d.tolerance.unwrap_or(0.5 * dx);
    if !(tolerance >= 0.0 && tolerance.is_finite()) {
        return Err(key_err(
            "domain.tolerance",
            format!("{tolerance} is not allowed: a distance >= 0 (m)"),
        ));
    }
    Ok(Some(Domain { lo, hi, tolerance }))
}

impl Scene {
    /// Build particles and parameters. `dir` resolves relative paths.
    pub fn prepare<const D: usize>(&self, dir: &Path) -> Result<Prepared<D>, DesignError> {
        let dx = self.dx;
        let mut b = Builder::<D> {
            dx,
            vol: dx.powi(D as i32),
            rho0: self.solver.rho0,
            particles: Particles::default(),
            warnings: Vec::new(),
            symmetry: Vec::new(),
            gravity: self.body.gravity,
            h_ratio_from_file: None,
            sources: Vec::new(),
            bodies: Vec::new(),
        };
        for (n, k) in self.kfile.iter().enumerate() {
            b.source(format!("kfile[{n}] ({})", k.path.display()), k.hydrostatic);
            b.add_kfile(self, n, k, dir)?;
        }
        for (n, bx) in self.boxes.iter().enumerate() {
            b.source(format!("box[{n}]"), bx.hydrostatic);
            b.add_box(n, bx)?;
        }
        for (n, sp) in self.symmetry.iter().enumerate() {
            b.add_symmetry(n, sp)?;
        }
        for (n, ball) in self.balls.iter().enumerate() {
            b.source(format!("ball[{n}]"), ball.hydrostatic);
            b.add_ball(n, ball)?;
        }
        for (n, l) in self.lines.iter().enumerate() {
            b.source(format!("line[{n}]"), false);
            b.add_line(n, l)?;
        }
        if b.particles.count(Kind::Fluid) == 0 {
            return Err(key_err("box", "the scene has no fluid particles".into()));
        }
        let walls = walls::<D>(self)?;
        let domain = domain::<D>(self, dx)?;
        b.check_liquid_inside(&walls, domain.as_ref())?;
        let mut params = self.params(&b, domain);
        let flags = b.hydrostatic_flags();
        super::start::hydrostatic_start(
            &mut b.particles,
            &flags,
            dx,
            b.gravity,
            &params.eos,
            &crate::sph::kernel::Kernel::<D>::new(params.kernel, params.h),
        )
        .map_err(|e| {
            key_err(
                "box",
                format!(
                    "the liquid spreads over {:.3e} cells of the kernel support (bounding box {:?} .. {:?} m): too far apart for a cell grid",
                    e.cells, e.min, e.max
                ),
            )
        })?;
        params.walls = walls;
        params.symmetry = b.symmetry;
        params.bodies = b.bodies;
        Ok(Prepared {
            params,
            particles: b.particles,
            warnings: b.warnings,
        })
    }

    /// Solver parameters: the speed of sound from the height of the liquid and its initial
    /// speeds (unless given), h from CSLH or solver.h_ratio, Monaghan's repulsion strength.
    fn params<const D: usize>(&self, b: &Builder<D>, domain: Option<Domain<D>>) -> SimParams<D> {
        let s = &self.solver;
        let dx = self.dx;
        let gravity = b.gravity;
        let h_ratio_from_file = b.h_ratio_from_file.clone();
        let particles = &b.particles;
        // default speed of sound from the height of the liquid and its initial speeds
        let p = &particles;
        let fluid: Vec<usize> = (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid).collect();
        let zmax = fluid
            .iter()
            .map(|&i| p.pos[i][D - 1])
            .fold(f64::NEG_INFINITY, f64::max);
        let zmin = p.pos.iter().map(|x| x[D - 1]).fold(f64::INFINITY, f64::min);
        let vmax0 = fluid.iter().map(|&i| p.vel[i].norm()).fold(0.0, f64::max);
        let g_eff = (gravity * gravity + self.body.acceleration * self.body.acceleration).sqrt();
        let v_exp = self
            .expected_speed
            .unwrap_or((2.0 * g_eff * (zmax - zmin).max(dx)).sqrt() + vmax0);
        let c0 = s.c0.unwrap_or(s.c0_factor * v_exp);
        // f64 unless the file names a precision, in 3D too (designs take `mixed` there): on
        // the 3D dam break against a wall, mixed reaches the wall sensor 1.2-4.4 % later than
        // f64 in every one of three runs each (results/validation/pressure-3d/precision),
        // and a scene's impact timing is what it is run for
        let s = &SolverOptions {
            h_ratio: h_ratio_from_file.map(|h| h.0).unwrap_or(s.h_ratio),
            precision: Some(s.precision.unwrap_or(Precision::F64)),
            ..s.clone()
        };
        // Fourtakas, as for designs: on the dam break's wall pressure it gives the first impact
        // and the arrival closer to the measurement than Molteni-Colagrossi at the same noise,
        // and it leaves a liquid at rest hydrostatic (results/validation/pressure-2d)
        s.params(
            Diffusion::Fourtakas,
            dx,
            c0,
            BodyForce {
                gravity,
                accel: self.body.acceleration,
                duration: self.body.duration,
                ramp: self.body.ramp,
            },
            Repulsion::monaghan(dx, 5.0 * g_eff * (zmax - zmin).max(dx)),
            domain,
        )
    }
}
