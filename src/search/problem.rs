//! The argmin side: the cost function over the free variables, particle swarm with a warm
//! start, and Nelder-Mead inside an enumeration of the integer variables.

use super::evaluator::{candidate_design, repair, vars_of, EvalStop, Evaluator, Job};
use super::file::{Method, SearchFile};
use super::rows::Vars;
use crate::tank::design::{Design, Mount};
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use std::cell::RefCell;

/// Why the optimiser stopped calling.
#[derive(Debug, thiserror::Error)]
#[error("evaluation budget exhausted")]
struct BudgetExhausted;

/// Number of design variables (see [`ranges`]).
const N: usize = 10;
/// The integer (or categorical) variables: count, mount, holes, hole rows.
const INTEGER: [usize; 4] = [0, 4, 5, 6];
/// The hole variables, which do nothing without holes.
const HOLE_VARS: [usize; 4] = [6, 7, 8, 9];

/// Cost function wrapper for argmin: maps a point of the free variables to Vars and evaluates.
#[derive(Clone)]
struct Problem<'e, 'a> {
    ev: &'e RefCell<Evaluator<'a>>,
    /// which of the variables are free, in order
    free: Vec<usize>,
    /// the full variable vector with fixed values filled in
    template: [f64; N],
    /// (lo, hi) of each variable
    bounds: [(f64, f64); N],
    error: &'e RefCell<Option<String>>,
    /// answer a spent budget with the penalty instead of an error: argmin's Nelder-Mead
    /// unwraps the costs of its first simplex, so an error there would panic; it then ends at
    /// its iteration limit without running anything more
    soft_budget: bool,
}

impl Problem<'_, '_> {
    fn vars(&self, x: &[f64], mounts: &[Mount]) -> Vars {
        let mut v = self.template;
        for (k, &i) in self.free.iter().enumerate() {
            v[i] = x[k].clamp(self.bounds[i].0, self.bounds[i].1);
        }
        let m = (v[4].round().max(0.0) as usize).min(mounts.len().saturating_sub(1));
        Vars {
            count: v[0].round() as usize,
            height: v[1],
            thickness: v[2],
            spacing: v[3],
            mount: mounts.get(m).copied().unwrap_or_default(),
            holes: v[5].round() as usize,
            hole_rows: (v[6].round() as usize).max(1),
            hole_length: v[7],
            hole_height: v[8],
            hole_centre_height: v[9],
        }
    }
}

impl Problem<'_, '_> {
    /// The job of a proposal: a point the generator cannot build (or over the volume cap) is
    /// moved to the nearest buildable design, which is run in its place and says so in its row.
    fn job(&self, ev: &Evaluator, x: &[f64], name: String) -> Job {
        let vars = self.vars(x, &ev.search.space.mount);
        let proposal = candidate_design(ev.base, &vars, ev.search.screening, &name);
        let (design, note) = match repair(&proposal, ev.cap()) {
            Ok((d, notes)) if !notes.is_empty() => {
                (d, Some(format!("repaired: {}", notes.join("; "))))
            }
            Ok((d, _)) => (d, None),
            Err(_) => (proposal, None),
        };
        Job {
            design,
            role: "candidate".into(),
            capture: false,
            note,
        }
    }
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        self.bulk_cost(std::slice::from_ref(x))
            .map(|v| v.first().copied().unwrap_or(f64::NAN))
    }

    /// A whole population at once (argmin's particle swarm asks for one per iteration): one
    /// batch, which the ranks of an MPI job run side by side.
    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, argmin::core::Error>
    where
        P: std::borrow::Borrow<Vec<f64>> + argmin::core::SyncAlias,
        f64: argmin::core::SendAlias,
        Self: argmin::core::SyncAlias,
    {
        let mut ev = self.ev.borrow_mut();
        let penalty = ev.search.objective.penalty;
        let spent = |soft: bool| -> Result<Vec<f64>, argmin::core::Error> {
            if soft {
                Ok(vec![penalty; params.len()])
            } else {
                Err(BudgetExhausted.into())
            }
        };
        if ev.calls > 20 * ev.search.budget + 100 {
            return spent(self.soft_budget);
        }
        // a new candidate is named by its row when it is stored
        let jobs: Vec<Job> = params
            .iter()
            .map(|x| self.job(&ev, x.borrow(), "candidate".into()))
            .collect();
        match ev.eval_batch(jobs) {
            Ok(done) => Ok(done.iter().map(|&(i, _)| ev.rows[i].objective).collect()),
            Err(EvalStop::Budget) => spent(self.soft_budget),
            Err(EvalStop::Error(e)) => {
                *self.error.borrow_mut() = Some(e.clone());
                Err(argmin::core::Error::msg(e))
            }
        }
    }

    fn parallelize(&self) -> bool {
        false
    }
}

/// The variables in order: count, height, thickness, spacing, mount (an index into
/// `space.mount`), holes, hole rows, hole length, hole height, hole centre height.
fn ranges(search: &SearchFile) -> [super::file::Range; N] {
    let sp = &search.space;
    let mount = if sp.mount.len() > 1 {
        super::file::Range::Span([0.0, (sp.mount.len() - 1) as f64])
    } else {
        super::file::Range::Fixed(0.0)
    };
    [
        sp.count,
        sp.height,
        sp.thickness,
        sp.spacing,
        mount,
        sp.holes,
        sp.hole_rows,
        sp.hole_length,
        sp.hole_height,
        sp.hole_centre_height,
    ]
}

/// Run the search's optimiser over the candidates; the first evaluation error stops it.
pub(super) fn optimise(ev: &RefCell<Evaluator>, compare: &[Design]) -> Result<(), String> {
    let error = RefCell::new(None);
    let search = ev.borrow().search;
    let ranges = ranges(search);
    let bounds: [(f64, f64); N] = std::array::from_fn(|i| ranges[i].bounds());
    let template: [f64; N] = std::array::from_fn(|i| 0.5 * (bounds[i].0 + bounds[i].1));
    let prob = |free: Vec<usize>, template: [f64; N], bounds: [(f64, f64); N]| Problem {
        ev,
        free,
        template,
        bounds,
        error: &error,
        soft_budget: false,
    };
    match search.method {
        Method::ParticleSwarm => {
            let free: Vec<usize> = (0..N).filter(|&i| ranges[i].is_free()).collect();
            if free.is_empty() {
                let _ = prob(free, template, bounds).cost(&Vec::new());
            } else {
                // integers are relaxed to [min - 0.5, max + 0.5] so rounding gives each value an
                // equal share of the box
                let mut b = bounds;
                for i in INTEGER {
                    b[i] = (b[i].0 - 0.49, b[i].1 + 0.49);
                }
                ev.borrow_mut().limit = search.budget - search.polish;
                swarm(&prob(free, template, b), search, compare);
                ev.borrow_mut().limit = search.budget;
                if search.polish > 0 {
                    polish(ev, search, &ranges, bounds, &prob);
                }
            }
        }
        Method::NelderMead => nelder_mead(ev, search, &ranges, template, bounds, &prob),
    }
    match error.into_inner() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The full variable vector of `v` (mount as its index in `mounts`; None when its mount is not
/// one of them).
fn point_of(v: &Vars, mounts: &[Mount]) -> Option<[f64; N]> {
    let mount = mounts.iter().position(|&m| m == v.mount)?;
    Some([
        v.count as f64,
        v.height,
        v.thickness,
        v.spacing,
        mount as f64,
        v.holes as f64,
        v.hole_rows as f64,
        v.hole_length,
        v.hole_height,
        v.hole_centre_height,
    ])
}

/// The free continuous variables of an integer combination (`count` baffles, `holes` holes):
/// height, thickness and spacing when there are baffles, the hole variables when there are
/// holes.
fn continuous_free(ranges: &[super::file::Range; N], count: usize, holes: usize) -> Vec<usize> {
    [1usize, 2, 3, 7, 8, 9]
        .into_iter()
        .filter(|&i| ranges[i].is_free() && count > 0 && (!HOLE_VARS.contains(&i) || holes > 0))
        .collect()
}

/// A first Nelder-Mead simplex: the point `t` (its free variables) and one vertex per free
/// variable, `fraction` of its range away (towards the inside at the upper bound).
fn first_simplex(
    t: &[f64; N],
    free: &[usize],
    bounds: &[(f64, f64); N],
    fraction: f64,
) -> Vec<Vec<f64>> {
    let centre: Vec<f64> = free.iter().map(|&i| t[i]).collect();
    let mut simplex = vec![centre.clone()];
    for (k, &i) in free.iter().enumerate() {
        let mut p = centre.clone();
        let step = fraction * (bounds[i].1 - bounds[i].0);
        p[k] += if p[k] + step <= bounds[i].1 {
            step
        } else {
            -step
        };
        simplex.push(p);
    }
    simplex
}

/// Nelder-Mead from the best candidate so far over its continuous variables, its integer
/// variables held: the local polish of the swarm's answer. The first simplex steps a tenth of
/// each range from the best point (inwards at a bound).
fn polish<'e, 'a>(
    ev: &'e RefCell<Evaluator<'a>>,
    search: &SearchFile,
    ranges: &[super::file::Range; N],
    bounds: [(f64, f64); N],
    prob: &impl Fn(Vec<usize>, [f64; N], [(f64, f64); N]) -> Problem<'e, 'a>,
) {
    // the best of the candidates this search's swarm has run or reused (`counted`): a resumed
    // search holds the rows of its earlier polish too, which must not move the start
    let best = {
        let e = ev.borrow();
        (0..e.rows.len())
            .filter(|i| e.counted.contains(i) && e.rows[*i].role == "candidate")
            .filter(|&i| e.rows[i].status == "ok")
            .min_by(|&a, &b| e.rows[a].objective.total_cmp(&e.rows[b].objective))
            .map(|i| e.rows[i].vars)
    };
    let Some(t) = best.and_then(|v| point_of(&v, &search.space.mount)) else {
        return;
    };
    let (c, h) = (t[0] as usize, t[5] as usize);
    let free = continuous_free(ranges, c, h);
    if free.is_empty() {
        return;
    }
    let simplex = first_simplex(&t, &free, &bounds, 0.1);
    ev.borrow_mut().note_prefix = Some("polish");
    let iters = (search.polish * 4) as u64;
    let mut p = prob(free, t, bounds);
    p.soft_budget = true;
    let _ = Executor::new(p, NelderMead::new(simplex))
        .configure(|s| s.max_iters(iters))
        .run();
    ev.borrow_mut().note_prefix = None;
}

/// The comparison designs that lie in the space, as points of the free variables: the incumbent
/// designs an engineer starts from.
fn warm_starts(prob: &Problem, search: &SearchFile, compare: &[Design]) -> Vec<Vec<f64>> {
    let b = prob.bounds;
    compare
        .iter()
        .filter_map(|c| {
            let v = vars_of(c);
            if !c.baffles.positions.is_empty() {
                return None; // given positions are not a point of the spacing law
            }
            let full = point_of(&v, &search.space.mount)?;
            let x: Vec<f64> = prob.free.iter().map(|&i| full[i]).collect();
            let inside = prob
                .free
                .iter()
                .zip(&x)
                .all(|(&i, &xi)| xi >= b[i].0 && xi <= b[i].1)
                && (0..N).all(|i| {
                    prob.free.contains(&i)
                        || (full[i] - prob.template[i]).abs() < 1e-12
                        || HOLE_VARS.contains(&i) && v.holes == 0
                });
            inside.then_some(x)
        })
        .take(search.swarm_size)
        .collect()
}

/// Particle swarm over the free variables. With `warm_start` the comparison designs in the
/// space join the first swarm and the rest is drawn at random as argmin does (positions
/// uniform in the box, velocities in +-(max - min)).
fn swarm(prob: &Problem, search: &SearchFile, compare: &[Design]) {
    use rand::Rng;
    let lo: Vec<f64> = prob.free.iter().map(|&i| prob.bounds[i].0).collect();
    let hi: Vec<f64> = prob.free.iter().map(|&i| prob.bounds[i].1).collect();
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(search.seed);
    // iterations until the budget is spent: a swarm that has collapsed onto evaluated
    // geometries is stopped by the call limit in `Problem::cost`
    let iters = (search.budget * 2) as u64;
    let population = if search.warm_start {
        let mut starts = warm_starts(prob, search, compare);
        while starts.len() < search.swarm_size {
            starts.push(
                lo.iter()
                    .zip(&hi)
                    .map(|(a, z)| rng.random_range(*a..*z))
                    .collect(),
            );
        }
        let vels: Vec<Vec<f64>> = starts
            .iter()
            .map(|_| {
                lo.iter()
                    .zip(&hi)
                    .map(|(a, z)| rng.random_range(-(z - a)..(z - a)))
                    .collect()
            })
            .collect();
        // the first swarm is one batch, like every generation after it
        prob.bulk_cost(&starts).ok().map(|costs| {
            starts
                .into_iter()
                .zip(costs)
                .zip(vels)
                .map(|((x, c), v)| argmin::solver::particleswarm::Particle::new(x, c, v))
                .collect()
        })
    } else {
        None
    };
    let solver = ParticleSwarm::new((lo, hi), search.swarm_size).with_rng_generator(rng);
    let _ = Executor::new(prob.clone(), solver)
        .configure(|s| match population {
            Some(p) => s.population(p).max_iters(iters),
            None => s.max_iters(iters),
        })
        .run();
}

/// Every combination of the integer variables (count, mount, holes, hole rows) in the ranges,
/// with a Nelder-Mead search over the continuous variables inside each; each combination may
/// spend up to its share of the budget, the last one what is left.
fn nelder_mead<'e, 'a>(
    ev: &'e RefCell<Evaluator<'a>>,
    search: &SearchFile,
    ranges: &[super::file::Range; N],
    template: [f64; N],
    bounds: [(f64, f64); N],
    prob: &impl Fn(Vec<usize>, [f64; N], [(f64, f64); N]) -> Problem<'e, 'a>,
) {
    let span = |i: usize| bounds[i].0 as usize..=bounds[i].1 as usize;
    let mut combos = Vec::new();
    for c in span(0) {
        if c == 0 {
            combos.push([0, 0, 0, 1]);
            continue;
        }
        for m in span(4) {
            for h in span(5) {
                if h == 0 {
                    combos.push([c, m, 0, 1]);
                    continue;
                }
                for r in span(6) {
                    combos.push([c, m, h, r]);
                }
            }
        }
    }
    let share = (search.budget / combos.len().max(1)).max(1);
    let n_combos = combos.len();
    for (k, combo) in combos.into_iter().enumerate() {
        ev.borrow_mut().limit = if k + 1 == n_combos {
            search.budget
        } else {
            share * (k + 1)
        };
        let mut t = template;
        for (slot, &i) in INTEGER.iter().enumerate() {
            t[i] = combo[slot] as f64;
        }
        let (c, h) = (combo[0], combo[2]);
        let free = continuous_free(ranges, c, h);
        if free.is_empty() {
            let _ = prob(free, t, bounds).cost(&Vec::new());
            continue;
        }
        let simplex = first_simplex(&t, &free, &bounds, 0.25);
        let iters = (share * 2) as u64;
        let mut p = prob(free, t, bounds);
        p.soft_budget = true;
        let _ = Executor::new(p, NelderMead::new(simplex))
            .configure(|s| s.max_iters(iters))
            .run();
        if ev.borrow().candidates_done >= search.budget {
            break;
        }
    }
}
