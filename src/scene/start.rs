//! The hydrostatic start of a scene (issue 19): liquid that rests on something starts with the
//! pressure of the liquid above it, so a scene does not begin with a pressure wave.
//!
//! - **Liquid.** Particles are grouped into vertical columns by their x (and y) to a quarter
//!   of dx. Scanning a column down from its highest particle, the free surface lies dx/2 above
//!   it (the top face of its lattice row); a gap of more than 1.5 dx starts a new surface (a
//!   drop above a pool, a shelf). A particle at depth d below its surface is compressed to the
//!   Tait density whose pressure is rho0 g d: density and mass both times rho_h(d)/rho0, so its
//!   volume m/rho stays what it was.
//! - **Fixed boundary particles** (walls, floors, gates) take the pressure of the liquid next
//!   to them, extrapolated hydrostatically as Adami et al. (2012, J. Comput. Phys. 231, 7057)
//!   do for their wall pressure: p_w = sum_f W_wf (p_f + rho0 g (z_f - z_w)) / sum_f W_wf over
//!   the started liquid within the kernel support, never below 0 (a wall with no liquid near it
//!   stays at rho0). Their density and mass are scaled in the same way.
//!
//! Only gravity counts: a lateral acceleration acting from t = 0 starts the motion from this
//! state (the liquid is still level at t = 0). Free-flying liquid (a drop) carries no
//! hydrostatic pressure; sources choose with their `hydrostatic` key.

use crate::sph::equations::Tait;
use crate::sph::kernel::Kernel;
use crate::sph::neighbours::{CellGrid, GridTooLarge};
use crate::sph::particles::{Kind, Particles};

/// Start the particles flagged in `liquid` (fluid particles of sources with a hydrostatic
/// start) hydrostatic under gravity `g` (m/s^2, along -z), and every fixed particle from the
/// liquid next to it. Returns how many liquid particles were started; a liquid too spread out
/// for a cell grid is refused.
pub(super) fn hydrostatic_start<const D: usize>(
    p: &mut Particles<D>,
    liquid: &[bool],
    dx: f64,
    g: f64,
    eos: &Tait,
    kernel: &Kernel<D>,
) -> Result<usize, GridTooLarge> {
    let started: Vec<usize> = (0..p.len())
        .filter(|&i| liquid[i] && p.kind[i] == Kind::Fluid)
        .collect();
    if started.is_empty() || g <= 0.0 {
        return Ok(0);
    }
    let surface = column_surfaces(p, &started, dx);
    let rho0 = eos.rho0;
    for (&i, &s) in started.iter().zip(&surface) {
        let f = eos.hydrostatic_density(g, s - p.pos[i][D - 1]) / rho0;
        p.rho[i] *= f;
        p.mass[i] *= f;
    }
    // the walls take the started liquid's pressure: a cell grid over the liquid alone
    let liquid_pos: Vec<_> = started.iter().map(|&i| p.pos[i]).collect();
    let mut grid = CellGrid::<D>::new(kernel.support());
    grid.build(&liquid_pos)?;
    let sorted: Vec<_> = grid
        .perm()
        .iter()
        .map(|&k| liquid_pos[k as usize])
        .collect();
    let sorted_surface: Vec<f64> = grid.perm().iter().map(|&k| surface[k as usize]).collect();
    for w in 0..p.len() {
        if p.kind[w] != Kind::Fixed {
            continue;
        }
        let (mut sw, mut swp) = (0.0, 0.0);
        grid.for_each_neighbor(&sorted, &p.pos[w], kernel.support(), |j, _, r2| {
            let wf = kernel.w(r2.sqrt());
            sw += wf;
            // rho0 g (z_s - z_f) + rho0 g (z_f - z_w)
            swp += wf * rho0 * g * (sorted_surface[j] - p.pos[w][D - 1]);
        });
        if sw > 0.0 {
            let f = eos.density((swp / sw).max(0.0)) / rho0;
            p.rho[w] *= f;
            p.mass[w] *= f;
        }
    }
    Ok(started.len())
}

/// The free-surface height above each particle of `idx` (same order): columns by x (and y)
/// to a quarter of dx, scanned from the top; a gap over 1.5 dx starts a new surface.
fn column_surfaces<const D: usize>(p: &Particles<D>, idx: &[usize], dx: f64) -> Vec<f64> {
    let q = 0.25 * dx;
    let column = |i: usize| -> (i64, i64) {
        let x = p.pos[i];
        let y = if D == 3 { (x[1] / q).round() as i64 } else { 0 };
        ((x[0] / q).round() as i64, y)
    };
    let mut order: Vec<usize> = (0..idx.len()).collect();
    // by column, then from the top down
    order.sort_by(|&a, &b| {
        let (ia, ib) = (idx[a], idx[b]);
        column(ia)
            .cmp(&column(ib))
            .then(p.pos[ib][D - 1].total_cmp(&p.pos[ia][D - 1]))
    });
    let mut surface = vec![0.0; idx.len()];
    let mut prev: Option<((i64, i64), f64, f64)> = None; // column, z, surface
    for &a in &order {
        let i = idx[a];
        let (c, z) = (column(i), p.pos[i][D - 1]);
        let s = match prev {
            Some((pc, pz, ps)) if pc == c && pz - z <= 1.5 * dx => ps,
            _ => z + 0.5 * dx,
        };
        surface[a] = s;
        prev = Some((c, z, s));
    }
    surface
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernel::KernelKind;
    use crate::sph::particles::group;
    use nalgebra::SVector;

    /// A 2D column with a floor of fixed particles and a drop above it: pressures follow the
    /// depth below each surface, the floor holds the column's weight, the drop's own column is
    /// separate, and volumes m/rho are kept.
    #[test]
    fn columns_start_at_the_pressure_of_the_liquid_above() {
        let dx = 0.01;
        let mut p = Particles::<2>::default();
        let eos = Tait {
            rho0: 1000.0,
            c0: 20.0,
            gamma: 7.0,
        };
        let vol = dx * dx;
        let mut add = |x: f64, z: f64, kind: Kind| {
            p.push(
                SVector::<f64, 2>::new(x, z),
                SVector::zeros(),
                1000.0,
                1000.0 * vol,
                kind,
                group::FLUID,
            )
        };
        for i in 0..5 {
            for k in 0..10 {
                add((i as f64 + 0.5) * dx, (k as f64 + 0.5) * dx, Kind::Fluid);
            }
            for k in 0..3 {
                add((i as f64 + 0.5) * dx, -(k as f64 + 0.5) * dx, Kind::Fixed);
            }
        }
        // a two-row drop 5 dx above the column
        for k in 0..2 {
            add(0.025, 0.155 + k as f64 * dx, Kind::Fluid);
        }
        let liquid = vec![true; p.len()];
        let kernel = Kernel::<2>::new(KernelKind::CubicSpline, 1.3 * dx);
        let n = hydrostatic_start(&mut p, &liquid, dx, 9.81, &eos, &kernel).unwrap();
        assert_eq!(n, 52);
        for i in 0..p.len() {
            let z = p.pos[i][1];
            let pr = eos.pressure(p.rho[i]);
            assert!((p.mass[i] / p.rho[i] - vol).abs() < 1e-15, "volume of {i}");
            if p.kind[i] == Kind::Fluid {
                let depth = if z > 0.12 { 0.17 - z } else { 0.1 - z };
                let want = 1000.0 * 9.81 * depth;
                assert!(
                    (pr - want).abs() < 1e-6 * want.max(1.0),
                    "z {z}: {pr} vs {want}"
                );
            } else if z > -kernel.support() + 0.5 * dx {
                // the floor under 0.1 m of water: at least the column's weight at the floor
                // (the extrapolation adds the depth below the floor's face)
                assert!(
                    pr > 1000.0 * 9.81 * 0.1 && pr < 1000.0 * 9.81 * 0.13,
                    "floor at {z}: {pr}"
                );
            } else {
                // no liquid within the support: left at rest density
                assert_eq!(pr, 0.0, "deep floor layer at {z}");
            }
        }
    }

    /// No gravity or no flagged liquid: nothing changes.
    #[test]
    fn without_gravity_or_flags_nothing_changes() {
        let mut p = Particles::<2>::default();
        p.push(
            SVector::zeros(),
            SVector::zeros(),
            1000.0,
            0.1,
            Kind::Fluid,
            0,
        );
        let eos = Tait {
            rho0: 1000.0,
            c0: 20.0,
            gamma: 7.0,
        };
        let k = Kernel::<2>::new(KernelKind::CubicSpline, 0.013);
        assert_eq!(
            hydrostatic_start(&mut p, &[false], 0.01, 9.81, &eos, &k).unwrap(),
            0
        );
        assert_eq!(
            hydrostatic_start(&mut p, &[true], 0.01, 0.0, &eos, &k).unwrap(),
            0
        );
        assert_eq!(p.rho[0], 1000.0);
    }
}
