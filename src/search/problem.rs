//! The argmin side: the cost function over the free variables, particle swarm with a warm
//! start, and Nelder-Mead inside an enumeration of the integer variables.

use super::evaluator::{candidate_design, vars_of, EvalStop, Evaluator};
use super::file::{Method, SearchFile};
use super::rows::Vars;
use crate::tank::design::Design;
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use std::cell::RefCell;

/// Why the optimiser stopped calling.
#[derive(Debug, thiserror::Error)]
#[error("evaluation budget exhausted")]
struct BudgetExhausted;

/// Cost function wrapper for argmin: maps a point of the free variables to Vars and evaluates.
#[derive(Clone)]
struct Problem<'e, 'a> {
    ev: &'e RefCell<Evaluator<'a>>,
    /// which of the six variables are free, in order
    free: Vec<usize>,
    /// the full variable vector with fixed values filled in
    template: [f64; 6],
    /// (lo, hi) of each of the six variables
    bounds: [(f64, f64); 6],
    error: &'e RefCell<Option<String>>,
}

impl Problem<'_, '_> {
    fn vars(&self, x: &[f64]) -> Vars {
        let mut v = self.template;
        for (k, &i) in self.free.iter().enumerate() {
            v[i] = x[k].clamp(self.bounds[i].0, self.bounds[i].1);
        }
        Vars {
            count: v[0].round() as usize,
            height: v[1],
            holes: v[2].round() as usize,
            hole_length: v[3],
            hole_height: v[4],
            hole_centre_height: v[5],
        }
    }
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let vars = self.vars(x);
        let mut ev = self.ev.borrow_mut();
        if ev.calls > 20 * ev.search.budget + 100 {
            return Err(BudgetExhausted.into());
        }
        let name = format!("candidate-{}", ev.rows.len());
        let d = candidate_design(ev.base, &ev.search.space, &vars, ev.search.screening, &name);
        match ev.eval(d, "candidate", false) {
            Ok((i, _)) => Ok(ev.rows[i].objective),
            Err(EvalStop::Budget) => Err(BudgetExhausted.into()),
            Err(EvalStop::Error(e)) => {
                *self.error.borrow_mut() = Some(e.clone());
                Err(argmin::core::Error::msg(e))
            }
        }
    }
}

/// The six variables in order: count, height, holes, hole length, hole height, hole centre.
fn ranges(search: &SearchFile) -> [super::file::Range; 6] {
    let sp = &search.space;
    [
        sp.count,
        sp.height,
        sp.holes,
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
    let bounds: [(f64, f64); 6] = std::array::from_fn(|i| ranges[i].bounds());
    let template: [f64; 6] = std::array::from_fn(|i| 0.5 * (bounds[i].0 + bounds[i].1));
    let prob = |free: Vec<usize>, template: [f64; 6], bounds: [(f64, f64); 6]| Problem {
        ev,
        free,
        template,
        bounds,
        error: &error,
    };
    match search.method {
        Method::ParticleSwarm => {
            let free: Vec<usize> = (0..6).filter(|&i| ranges[i].is_free()).collect();
            if free.is_empty() {
                let _ = prob(free, template, bounds).cost(&Vec::new());
            } else {
                // integers are relaxed to [min - 0.5, max + 0.5] so rounding gives each value an
                // equal share of the box
                let mut b = bounds;
                b[0] = (b[0].0 - 0.49, b[0].1 + 0.49);
                b[2] = (b[2].0 - 0.49, b[2].1 + 0.49);
                swarm(&prob(free, template, b), search, compare);
            }
        }
        Method::NelderMead => nelder_mead(ev, search, &ranges, template, bounds, &prob),
    }
    match error.into_inner() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The comparison designs that lie in the space, as points of the free variables: the incumbent
/// designs an engineer starts from.
fn warm_starts(prob: &Problem, search: &SearchFile, compare: &[Design]) -> Vec<Vec<f64>> {
    let b = prob.bounds;
    compare
        .iter()
        .filter_map(|c| {
            let v = vars_of(c);
            let full = [
                v.count as f64,
                v.height,
                v.holes as f64,
                v.hole_length,
                v.hole_height,
                v.hole_centre_height,
            ];
            let x: Vec<f64> = prob.free.iter().map(|&i| full[i]).collect();
            let inside = prob
                .free
                .iter()
                .zip(&x)
                .all(|(&i, &xi)| xi >= b[i].0 && xi <= b[i].1)
                && (0..6).all(|i| {
                    prob.free.contains(&i)
                        || (full[i] - prob.template[i]).abs() < 1e-12
                        || i >= 3 && v.holes == 0
                });
            (inside && (c.baffles.thickness - search.space.thickness).abs() < 1e-12).then_some(x)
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
    let iters = (search.budget / search.swarm_size + 2) as u64 * 4;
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
        let mut pop = Vec::new();
        for x in starts {
            let vel: Vec<f64> = lo
                .iter()
                .zip(&hi)
                .map(|(a, z)| rng.random_range(-(z - a)..(z - a)))
                .collect();
            match prob.cost(&x) {
                Ok(c) => pop.push(argmin::solver::particleswarm::Particle::new(x, c, vel)),
                Err(_) => break,
            }
        }
        (pop.len() == search.swarm_size).then_some(pop)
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

/// Every (count, holes) pair of the ranges, with a Nelder-Mead search over the continuous
/// variables inside each; each pair may spend up to its share of the budget, the last one
/// what is left.
fn nelder_mead<'e, 'a>(
    ev: &'e RefCell<Evaluator<'a>>,
    search: &SearchFile,
    ranges: &[super::file::Range; 6],
    template: [f64; 6],
    bounds: [(f64, f64); 6],
    prob: &impl Fn(Vec<usize>, [f64; 6], [(f64, f64); 6]) -> Problem<'e, 'a>,
) {
    let (c0, c1) = (bounds[0].0 as usize, bounds[0].1 as usize);
    let (h0, h1) = (bounds[2].0 as usize, bounds[2].1 as usize);
    let mut combos = Vec::new();
    for c in c0..=c1 {
        if c == 0 {
            combos.push((0, 0));
            continue;
        }
        for h in h0..=h1 {
            combos.push((c, h));
        }
    }
    let share = (search.budget / combos.len().max(1)).max(1);
    let n_combos = combos.len();
    for (k, (c, h)) in combos.into_iter().enumerate() {
        ev.borrow_mut().limit = if k + 1 == n_combos {
            search.budget
        } else {
            share * (k + 1)
        };
        let mut t = template;
        t[0] = c as f64;
        t[2] = h as f64;
        let free: Vec<usize> = [1usize, 3, 4, 5]
            .into_iter()
            .filter(|&i| ranges[i].is_free() && c > 0 && (i == 1 || h > 0))
            .collect();
        if free.is_empty() {
            let _ = prob(free, t, bounds).cost(&Vec::new());
            continue;
        }
        let centre: Vec<f64> = free.iter().map(|&i| t[i]).collect();
        let mut simplex = vec![centre.clone()];
        for (k, &i) in free.iter().enumerate() {
            let mut p = centre.clone();
            p[k] += 0.25 * (bounds[i].1 - bounds[i].0);
            simplex.push(p);
        }
        let iters = (share * 2) as u64;
        let _ = Executor::new(prob(free, t, bounds), NelderMead::new(simplex))
            .configure(|s| s.max_iters(iters))
            .run();
        if ev.borrow().candidates_done >= search.budget {
            break;
        }
    }
}
