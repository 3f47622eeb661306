//! `stability`, `convergence`, `bench` and `validate`: the studies of the solver.

use super::*;

pub(super) fn stability_cmd(args: &StabilityArgs) -> i32 {
    let out = args.out.clone().unwrap_or_else(|| {
        if args.quick {
            PathBuf::from("results/stability/quick")
        } else {
            PathBuf::from("results/stability")
        }
    });
    let boundary = args.boundary.unwrap_or_default();
    match crate::studies::stability::run_matrix(
        &args.cases,
        args.quick,
        boundary,
        &out,
        !args.quiet,
    ) {
        Ok(rs) => {
            let failed: Vec<&str> = rs
                .iter()
                .filter(|r| !r.pass)
                .map(|r| r.case.as_str())
                .collect();
            if !args.quiet {
                for r in &rs {
                    println!(
                        "{:18} {:9} leaked {:3}  drift {:.3} %  rho dev {:.2} %  {:.1} s{}",
                        r.case,
                        r.outcome,
                        r.leaked_particles,
                        100.0 * r.max_volume_drift,
                        100.0 * r.max_density_deviation,
                        r.wall_seconds,
                        if r.pass {
                            ""
                        } else {
                            "  FAILS ITS EXPECTATION"
                        }
                    );
                }
                println!("report: {}", out.join("report.md").display());
            }
            if failed.is_empty() {
                EXIT_OK
            } else {
                eprintln!(
                    "error: cases that did not meet their expectation: {}",
                    failed.join(", ")
                );
                EXIT_UNSTABLE
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_INPUT
        }
    }
}

pub(super) fn convergence_cmd(args: &ConvergenceArgs) -> i32 {
    let design = match load_design(&args.design, None, args.dim, args.end_time) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let dim = design.resolution.dim;
    let dx = args
        .dx
        .clone()
        .unwrap_or_else(|| crate::studies::convergence::default_ladder(dim));
    let densities = match &args.density {
        None => vec![design.solver.density],
        Some(v) => match parse_names("--density", v, "rate, summation") {
            Ok(v) => v,
            Err(e) => {
                eprintln!("error: {e}");
                return EXIT_INPUT;
            }
        },
    };
    let kernels = match &args.kernel {
        None => vec![design.solver.kernel],
        Some(v) => match parse_names(
            "--kernel",
            v,
            "cubic-spline, wendland-c2, poly6, spiky, lucy, gaussian",
        ) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("error: {e}");
                return EXIT_INPUT;
            }
        },
    };
    let rank_dx = args.rank_dx.clone().unwrap_or_else(|| {
        let mut v = dx.clone();
        v.sort_by(|a, b| b.total_cmp(a));
        v.pop();
        v
    });
    let opts = crate::studies::convergence::ConvergenceOptions {
        design: args.design.clone(),
        dx,
        dim: args.dim,
        densities,
        kernels,
        tol: args.tol,
        rank: args.rank.clone(),
        rank_dx,
        end_time: args.end_time,
        out: args.out.clone().unwrap_or_else(|| {
            PathBuf::from("results/convergence").join(format!("{}-{dim}d", design.name))
        }),
        resume: args.resume,
        progress: !args.quiet,
    };
    match crate::studies::convergence::run(&opts) {
        Ok(rows) => {
            if !args.quiet {
                let failed = rows.iter().filter(|r| r.status != "ok").count();
                println!(
                    "{} runs ({failed} unstable or refused); report: {}",
                    rows.len(),
                    opts.out.join("report.md").display()
                );
            }
            EXIT_OK
        }
        Err(crate::studies::convergence::ConvergenceError::Input(e)) => {
            eprintln!("error: {e}");
            EXIT_INPUT
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_IO
        }
    }
}

pub(super) fn bench_cmd(args: &BenchArgs) -> i32 {
    let cases: Vec<String> = match &args.case {
        Some(c) => vec![c.clone()],
        None => crate::studies::bench::CASES
            .iter()
            .map(|s| s.to_string())
            .collect(),
    };
    let mut out = Vec::new();
    for c in &cases {
        match crate::studies::bench::bench_case(c, args.steps, args.precision) {
            Ok(r) => {
                if !args.json {
                    let ph = &r.phases_per_step;
                    println!(
                        "{:<18} {}D {:>9} particles ({:>8} fluid), {:>6.1} neighbours, {:>10.0} particle-steps/s, {:>6.1} M interactions/s, {:>5.0} B/particle, {} threads; per step {:.2} ms = search {:.2} + density {:.2} + forces {:.2} + integration {:.2} ms; a list rebuild {:.2} ms",
                        r.case, r.dim, r.particles, r.fluid_particles, r.neighbours_mean, r.particle_steps_per_second, r.interactions_per_second / 1e6, r.bytes_per_particle, r.threads,
                        1e3 * r.seconds_per_step, 1e3 * ph.neighbour_search, 1e3 * ph.density, 1e3 * ph.forces, 1e3 * ph.integration, 1e3 * r.rebuild_seconds
                    );
                }
                out.push(r);
            }
            Err(e) => {
                eprintln!("error: {e}");
                return EXIT_INPUT;
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    }
    EXIT_OK
}

/// Print a case's error and give the exit code to return.
fn case<T>(r: Result<T, String>, code: i32) -> Result<T, i32> {
    r.map_err(|e| {
        eprintln!("error: {e}");
        code
    })
}

const VALIDATION_CASES: [&str; 8] = [
    "dambreak-2d",
    "dambreak-3d",
    "sloshing",
    "ramp",
    "droplet-2d",
    "droplet-3d",
    "pressure-2d",
    "pressure-3d",
];

pub(super) fn validate_cmd(args: &ValidateArgs) -> i32 {
    for c in &args.cases {
        if !VALIDATION_CASES.contains(&c.as_str()) {
            eprintln!(
                "error: unknown validation case {c}: use {}",
                VALIDATION_CASES.join(", ")
            );
            return EXIT_INPUT;
        }
    }
    match validate_cases(args) {
        Ok(()) => EXIT_OK,
        Err(code) => code,
    }
}

/// What a `validate` run asks for.
struct Plan<'a> {
    args: &'a ValidateArgs,
    out: PathBuf,
    /// " --quick" or ""
    quick: &'static str,
}

impl Plan<'_> {
    fn want(&self, c: &str) -> bool {
        let a = self.args;
        a.cases.iter().any(|x| x == c) || (a.cases.is_empty() && !(a.quick && c == "dambreak-3d"))
    }
}

fn validate_cases(args: &ValidateArgs) -> Result<(), i32> {
    use crate::studies::validation::{dambreak, sloshing, summary};
    let plan = Plan {
        args,
        out: args.out.clone().unwrap_or_else(|| {
            PathBuf::from(if args.quick {
                "results/validation/quick"
            } else {
                "results/validation"
            })
        }),
        quick: if args.quick { " --quick" } else { "" },
    };
    let out = &plan.out;
    let (dam, dam3) = validate_dambreaks(&plan)?;
    let mut slosh = None;
    if plan.want("sloshing") {
        let dx = if args.quick { 0.004 } else { 0.002 };
        let r = sloshing::sloshing_report(&args.data, &out.join("sloshing"), dx, args.quiet);
        slosh = Some(case(r, EXIT_INPUT)?);
    }
    let ramp = validate_ramp(&plan)?;
    let droplet = validate_droplets(&plan)?;
    validate_pressure(&plan)?;
    if let (Some(d), Some(s)) = (&dam, &slosh) {
        let cmd = if args.quick {
            "sloshing-opt validate --quick"
        } else {
            "sloshing-opt validate"
        };
        let mut dams: Vec<(&str, &[dambreak::DamBreakResult])> =
            vec![("dambreak-2d", d.as_slice())];
        if let Some(d3) = &dam3 {
            dams.push(("dambreak-3d", d3.as_slice()));
        }
        let r = ramp.unwrap_or_default();
        case(
            summary::summary_report(out, &dams, s, &r, &droplet, cmd),
            EXIT_IO,
        )?;
    }
    if !args.quiet {
        println!("reports under {}", out.display());
    }
    Ok(())
}

type DamBreaks = Vec<crate::studies::validation::dambreak::DamBreakResult>;

fn validate_dambreaks(plan: &Plan) -> Result<(Option<DamBreaks>, Option<DamBreaks>), i32> {
    use crate::studies::validation::dambreak::dambreak_report;
    let args = plan.args;
    let mut dam = None;
    let mut dam3 = None;
    if plan.want("dambreak-2d") {
        let scene = args.scene.clone().unwrap_or_else(|| {
            PathBuf::from(if args.quick {
                "designs/validation/dambreak-2d-coarse.toml"
            } else {
                "designs/validation/dambreak-2d.toml"
            })
        });
        // the gated releases and the no-slip floor go with the shipped full case only
        let gates: Vec<&Path> = if args.scene.is_none() && !args.quick {
            vec![
                Path::new("designs/validation/dambreak-2d-gate.toml"),
                Path::new("designs/validation/dambreak-2d-gate-slow.toml"),
                Path::new("designs/validation/dambreak-2d-noslip.toml"),
            ]
        } else {
            Vec::new()
        };
        let r = dambreak_report(
            &scene,
            &gates,
            &args.data,
            &plan.out.join("dambreak-2d"),
            args.quiet,
            &format!("sloshing-opt validate dambreak-2d{}", plan.quick),
        );
        dam = Some(case(r, EXIT_INPUT)?);
    }
    if plan.want("dambreak-3d") {
        let r = dambreak_report(
            Path::new("designs/validation/dambreak-3d.toml"),
            &[],
            &args.data,
            &plan.out.join("dambreak-3d"),
            args.quiet,
            "sloshing-opt validate dambreak-3d",
        );
        dam3 = Some(case(r, EXIT_INPUT)?);
    }
    Ok((dam, dam3))
}

fn validate_ramp(
    plan: &Plan,
) -> Result<Option<Vec<crate::studies::validation::ramp::RampResult>>, i32> {
    use crate::studies::validation::ramp::{ramp_report, RampGeometry};
    if !plan.want("ramp") {
        return Ok(None);
    }
    let r = ramp_report(
        Path::new("designs/validation/ramp-2d.toml"),
        plan.args.quick.then_some(0.5),
        RampGeometry {
            column: 25.0,
            toe: 50.0,
        },
        &plan.out.join("ramp"),
        plan.args.quiet,
        &format!("sloshing-opt validate ramp{}", plan.quick),
    );
    Ok(Some(case(r, EXIT_INPUT)?))
}

fn validate_pressure(plan: &Plan) -> Result<(), i32> {
    use crate::studies::validation::pressure::pressure_report;
    // --quick: 2D at H/40; 3D (at its own H/40) only when named
    for (name, quick_dx) in [("pressure-2d", Some(0.015)), ("pressure-3d", None)] {
        let args = plan.args;
        if !plan.want(name) || (args.quick && name == "pressure-3d" && args.cases.is_empty()) {
            continue;
        }
        let r = pressure_report(
            Path::new(&format!("designs/validation/{name}.toml")),
            quick_dx.filter(|_| args.quick),
            &args.data,
            &plan.out.join(name),
            args.quiet,
            &format!("sloshing-opt validate {name}{}", plan.quick),
        );
        case(r, EXIT_INPUT)?;
    }
    Ok(())
}

fn validate_droplets(
    plan: &Plan,
) -> Result<Vec<crate::studies::validation::droplet::DropletResult>, i32> {
    use crate::studies::validation::droplet::{droplet_report, DropletGeometry};
    let args = plan.args;
    let mut droplet = Vec::new();
    for (name, scene) in [
        ("droplet-2d", "designs/validation/droplet-2d.toml"),
        ("droplet-3d", "designs/validation/droplet-3d.toml"),
    ] {
        // --quick: the 2D glass at dx = 1 mm and a two-rung ladder, no 3D unless named
        if !plan.want(name) || (args.quick && name == "droplet-3d" && args.cases.is_empty()) {
            continue;
        }
        let two = name == "droplet-2d";
        let dx = (args.quick && two).then_some(0.001);
        let ladder = match (two, args.quick) {
            (true, true) => vec![0.001, 0.00075],
            (true, false) => vec![0.001, 0.00075, 0.0005],
            _ => vec![],
        };
        let r = droplet_report(
            &[(Path::new(scene), dx)],
            &DropletGeometry {
                depth: 0.03,
                t_impact: 0.00125,
            },
            &ladder,
            &plan.out.join(name),
            args.quiet,
            &format!("sloshing-opt validate {name}{}", plan.quick),
        );
        droplet.extend(case(r, EXIT_INPUT)?);
    }
    Ok(droplet)
}
