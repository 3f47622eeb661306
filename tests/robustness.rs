//! Careless and hostile input (the robustness issue): every case ends with the documented exit
//! code class (0 ok / 1 unstable / 2 bad input / 3 cannot write), a message naming the key, the
//! file or the figure, and no partial or stale file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sloshing-opt"))
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A small 2D tank (dx = 1 cm, 0.1 s): runs in well under a second.
const TANK: &str = r#"
name = "small"
[tank]
length = 0.37
height = 0.14
width = 0.3
fill = 0.25
[excitation]
acceleration = 1.6
duration = 1.0
end_time = 0.1
[resolution]
dx = 0.01
dim = 2
"#;

fn run(args: &[&str], dir: &Path) -> Output {
    bin().args(args).current_dir(dir).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit code and message: `code`, and every piece of `names` in stderr.
fn expect(o: &Output, code: i32, names: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "exit code; stderr: {e}");
    for n in names {
        assert!(e.contains(n), "the message must name {n:?}: {e}");
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Every file under `dir` with its bytes, for "the folder is unchanged".
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

fn search_text(seed: u64, budget: usize) -> String {
    format!(
        r#"
base = "base.toml"
budget = {budget}
seed = {seed}
swarm_size = 2
verify_top = 1
[space]
count = [1, 2]
height = [0.3, 0.6]
holes = 0
thickness = 0.02
[screening]
dx = 0.01
dim = 2
[verification]
dx = 0.01
dim = 2
"#
    )
}

/// Item 1: `--resume` into the folder of a different search: exit 2, the folder untouched.
#[test]
fn resume_of_a_different_search_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "base.toml", TANK);
    write(d, "a.toml", &search_text(1, 2));
    write(d, "b.toml", &search_text(2, 2));
    let o = run(&["search", "a.toml", "--quiet", "--out", "out"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = snapshot(&d.join("out"));
    // the same folder without --resume: refused, nothing changed
    let o = run(&["search", "a.toml", "--quiet", "--out", "out"], d);
    expect(&o, 2, &["already exists", "--resume"]);
    assert_eq!(snapshot(&d.join("out")), before);
    let o = run(
        &["search", "b.toml", "--quiet", "--resume", "--out", "out"],
        d,
    );
    expect(&o, 2, &["different search", "--resume"]);
    assert_eq!(
        snapshot(&d.join("out")),
        before,
        "the folder must be unchanged"
    );
    // the same search resumes
    let o = run(
        &["search", "a.toml", "--quiet", "--resume", "--out", "out"],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // the same search measured by an older binary (no `measurement` in search.json): refused
    let sj = d.join("out").join("search.json");
    let mut record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&sj).unwrap()).unwrap();
    assert_eq!(
        record["measurement"],
        sloshing_opt::tank::gauge::MEASUREMENT
    );
    record.as_object_mut().unwrap().remove("measurement");
    std::fs::write(&sj, record.to_string()).unwrap();
    let before = snapshot(&d.join("out"));
    let o = run(
        &["search", "a.toml", "--quiet", "--resume", "--out", "out"],
        d,
    );
    expect(&o, 2, &["measured with measurement v3 or earlier", "--out"]);
    assert_eq!(snapshot(&d.join("out")), before);
}

/// Item 2: Size and time guards: refused before any particle is allocated or step taken, naming
/// the figure and the limit; a flag raises the ceiling of steps.
#[test]
fn oversized_runs_are_refused_before_they_start() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = write(d, "t.toml", TANK).display().to_string();
    let t0 = std::time::Instant::now();
    let o = run(&["eval", &p, "--dx", "1e-5", "--out", "o1"], d);
    expect(&o, 2, &["resolution.dx", "particles", "5e7"]);
    let long = TANK.replace("length = 0.37", "length = 1e9");
    let pl = write(d, "long.toml", &long).display().to_string();
    expect(
        &run(&["eval", &pl, "--out", "o2"], d),
        2,
        &["resolution.dx", "tank 1000000000 x"],
    );
    let o = run(&["eval", &p, "--end-time", "1e12", "--out", "o3"], d);
    expect(
        &o,
        2,
        &["excitation.end_time", "time steps", "1e7", "--max-steps"],
    );
    let hard = TANK.replace("acceleration = 1.6", "acceleration = 1e9");
    let ph = write(d, "hard.toml", &hard).display().to_string();
    expect(
        &run(&["eval", &ph, "--out", "o4"], d),
        2,
        &["time steps", "c0"],
    );
    assert!(t0.elapsed().as_secs() < 30, "the guards must act at once");
    for o in ["o1", "o2", "o3", "o4"] {
        assert!(
            !d.join(o).exists(),
            "{o}: nothing is written, not even the folder"
        );
    }
    // the ceiling is a flag: a low one refuses the small tank, the default runs it
    expect(
        &run(
            &["eval", &p, "--max-steps", "10", "--quiet", "--out", "o5"],
            d,
        ),
        2,
        &["1e1 steps"],
    );
    expect(
        &run(&["eval", &p, "--max-steps=-1", "--out", "o5"], d),
        2,
        &["--max-steps"],
    );
    // the size line is printed before the run
    let o = run(&["eval", &p, "--out", "o6"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("particles, about"), "{}", stderr(&o));
    // scenes: the same ceiling
    let scene = r#"
dim = 2
dx = 0.01
end_time = 1e12
[[box]]
kind = "fluid"
min = [0.0, 0.0]
max = [0.1, 0.1]
"#;
    let ps = write(d, "s.toml", scene).display().to_string();
    expect(
        &run(&["run", &ps, "--out", "s1"], d),
        2,
        &["end_time", "time steps"],
    );
}

const SCENE: &str = r#"
dim = 2
dx = 0.01
end_time = 0.01
[[box]]
kind = "fluid"
min = [0.0, 0.0]
max = [0.1, 0.1]
"#;

/// Item 3: Liquid behind a reflective wall, outside the domain, a reversed domain, a node at 1e300:
/// bad input (exit 2) naming the box / wall / domain / file and node, not "unstable at t=0".
#[test]
fn liquid_outside_its_walls_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let wall = format!("{SCENE}[[wall]]\npoint = [0.05, 0.0]\nnormal = [1.0, 0.0]\n");
    let p = write(d, "w.toml", &wall).display().to_string();
    expect(
        &run(&["run", &p, "--out", "w"], d),
        2,
        &["box[0]", "wall[0]", "behind"],
    );
    let dom = format!("{SCENE}[domain]\nmin = [0.0, 0.0]\nmax = [0.05, 1.0]\n");
    let p = write(d, "d.toml", &dom).display().to_string();
    expect(
        &run(&["run", &p, "--out", "d"], d),
        2,
        &["box[0]", "outside the domain"],
    );
    let rev = format!("{SCENE}[domain]\nmin = [1.0, 0.0]\nmax = [0.0, 1.0]\n");
    let p = write(d, "r.toml", &rev).display().to_string();
    expect(
        &run(&["run", &p, "--out", "r"], d),
        2,
        &["domain", "min < max"],
    );
    let node = format!("{:>8}{:>16}{:>16}{:>16}", 1, "1e300", "0.0", "0.0");
    let k = format!("*KEYWORD\n*NODE\n{node}\n*ELEMENT_SPH\n       1       1     1e-3\n*END\n");
    write(d, "far.k", &k);
    let o = run(&["kfile", "far.k"], d);
    expect(&o, 2, &["far.k", "node 1", "1e9"]);
    for f in ["w", "d", "r"] {
        assert!(
            !d.join(f).join("summary.json").exists(),
            "{f}: nothing written"
        );
    }
}

/// Item 4: A search in which no candidate ran exits non-zero; a volume cap <= 0 and a thickness no
/// screening dx resolves are refused before the search.
#[test]
fn searches_that_cannot_run_exit_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "base.toml", TANK);
    // every candidate exceeds a tiny cap
    let capped = format!("{}\n[objective]\nvolume_cap = 1e-12\n", search_text(1, 2));
    write(d, "cap.toml", &capped);
    let o = run(&["search", "cap.toml", "--quiet", "--out", "cap"], d);
    expect(&o, 2, &["no candidate ran"]);
    let zero = format!("{}\n[objective]\nvolume_cap = 0.0\n", search_text(1, 2));
    write(d, "zero.toml", &zero);
    expect(
        &run(&["search", "zero.toml", "--quiet", "--out", "z"], d),
        2,
        &["objective.volume_cap"],
    );
    let thin = search_text(1, 2).replace("thickness = 0.02", "thickness = 0.004");
    write(d, "thin.toml", &thin);
    let o = run(&["search", "thin.toml", "--quiet", "--out", "t"], d);
    expect(&o, 2, &["space.thickness", "screening dx"]);
    assert!(
        !d.join("z").exists() && !d.join("t").exists(),
        "refused before any file"
    );
}

/// Item 5: `--threads 0` is refused; more threads than cores are capped with a warning.
#[test]
fn thread_counts_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = write(d, "t.toml", TANK).display().to_string();
    expect(
        &run(&["eval", &p, "--threads", "0", "--out", "o"], d),
        2,
        &["--threads 0"],
    );
    let t0 = std::time::Instant::now();
    let o = run(
        &["eval", &p, "--threads", "1000", "--quiet", "--out", "o"],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("--threads 1000") && stderr(&o).contains("using"));
    assert!(t0.elapsed().as_secs() < 20, "capped: no 1000-thread pool");
}

/// Item 6: A negative acceleration is refused, with what the sign means.
#[test]
fn negative_acceleration_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let neg = TANK.replace("acceleration = 1.6", "acceleration = -1.6");
    let p = write(d, "n.toml", &neg).display().to_string();
    expect(
        &run(&["eval", &p, "--out", "o"], d),
        2,
        &["excitation.acceleration", "+x"],
    );
}

/// Item 7: An unwritable `--out` is found before the run; `export` creates parent folders and
/// refuses an existing folder without leaving a temporary file.
#[test]
fn output_paths_are_checked_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = write(d, "t.toml", TANK).display().to_string();
    write(d, "a-file", "x");
    let t0 = std::time::Instant::now();
    let o = run(&["eval", &p, "--end-time", "5", "--out", "a-file/sub"], d);
    expect(&o, 3, &["a-file/sub", "cannot write"]);
    assert!(t0.elapsed().as_secs() < 5, "found before the 5 s run");
    let o = run(&["export", &p, "--out", "new/dir/best.vtk"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("new/dir/best.vtk").is_file());
    std::fs::create_dir(d.join("folder")).unwrap();
    let o = run(&["export", &p, "--out", "folder"], d);
    expect(&o, 2, &["folder", "is a folder"]);
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// Item 8: A corrupt evaluations.csv is bad input naming the file and line; a torn last row is
/// dropped and run again; an unknown role is refused; a deleted runs/NNNN.csv is run again.
#[test]
fn damaged_evaluations_are_handled_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "base.toml", TANK);
    write(d, "a.toml", &search_text(1, 2));
    let o = run(&["search", "a.toml", "--quiet", "--out", "out"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = d.join("out/evaluations.csv");
    let good = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let resume = || {
        run(
            &["search", "a.toml", "--quiet", "--resume", "--out", "out"],
            d,
        )
    };
    // garbage in the middle
    let mut bad = lines.clone();
    bad[2] = "this is not a row";
    std::fs::write(&csv, bad.join("\n") + "\n").unwrap();
    expect(&resume(), 2, &["evaluations.csv", "line 3"]);
    // an unknown role
    let role = good.replacen("\n0,reference,", "\n0,referee,", 1);
    std::fs::write(&csv, &role).unwrap();
    expect(&resume(), 2, &["evaluations.csv", "referee"]);
    // a torn last row: dropped and evaluated again, the file ends as the uninterrupted one
    let last = lines.last().unwrap();
    let torn = format!(
        "{}\n{}\n",
        lines[..lines.len() - 1].join("\n"),
        &last[..last.len() / 2]
    );
    std::fs::write(&csv, torn).unwrap();
    let o = resume();
    assert!(o.status.success(), "{}", stderr(&o));
    let wall = lines[0]
        .split(',')
        .position(|c| c == "wall_seconds")
        .unwrap();
    let strip = |t: &str| -> Vec<String> {
        // wall seconds differ between runs
        t.lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                f.iter()
                    .enumerate()
                    .filter(|(i, _)| *i != wall)
                    .map(|(_, x)| *x)
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect()
    };
    assert_eq!(
        strip(&std::fs::read_to_string(&csv).unwrap()),
        strip(&good),
        "the torn row is run again"
    );
    // a deleted time series is run again
    let series = d.join("out/runs/0001.csv");
    let before = std::fs::read(&series).unwrap();
    std::fs::remove_file(&series).unwrap();
    let o = resume();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&series).unwrap(),
        before,
        "runs/0001.csv restored"
    );
}

/// Item 9: UTF-16 and binary keyword files are refused; a duplicate *ELEMENT_SPH node is an error.
#[test]
fn keyword_files_that_are_not_text_or_repeat_a_particle_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let node = format!("{:>8}{:>16}{:>16}{:>16}", 1, "0.0", "0.0", "0.0");
    let text = format!("*KEYWORD\n*NODE\n{node}\n*ELEMENT_SPH\n       1       1     1e-3\n*END\n");
    let mut utf16 = vec![0xFF, 0xFE];
    for u in text.encode_utf16() {
        utf16.extend_from_slice(&u.to_le_bytes());
    }
    std::fs::write(d.join("u16.k"), utf16).unwrap();
    expect(&run(&["kfile", "u16.k"], d), 2, &["u16.k", "UTF-16"]);
    std::fs::write(d.join("bin.k"), [0u8, 1, 2, 3, 255, 0, 7]).unwrap();
    expect(&run(&["kfile", "bin.k"], d), 2, &["bin.k", "binary"]);
    let dup = format!("*KEYWORD\n*NODE\n{node}\n*ELEMENT_SPH\n       1       1     1e-3\n       1       1     1e-3\n*END\n");
    write(d, "dup.k", &dup);
    expect(&run(&["kfile", "dup.k"], d), 2, &["dup.k", "NID 1"]);
}

/// Item 10: Messages name the right key; ranges print as written; an include cycle names its line;
/// hole ranges are not needed without holes.
#[test]
fn messages_name_the_right_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let baffles = |b: &str| TANK.to_string() + "[baffles]\n" + b;
    let cases = [
        (
            "count = 1\nheight = 0.05\nthickness = 0.5\n",
            "baffles.thickness",
        ),
        (
            "count = 1000\nheight = 0.05\nthickness = 0.01\n",
            "baffles.count",
        ),
        (
            "count = 2\nheight = 0.05\nthickness = 0.01\nholes = 2\nhole_height = 0.01\n",
            "baffles.hole_length: missing",
        ),
    ];
    for (k, (b, key)) in cases.iter().enumerate() {
        let p = write(d, &format!("b{k}.toml"), &baffles(b))
            .display()
            .to_string();
        expect(&run(&["eval", &p, "--out", "o"], d), 2, &[key]);
    }
    write(d, "base.toml", TANK);
    let bad_range = search_text(1, 2).replace("height = [0.3, 0.6]", "height = [0.5, 2.5]");
    write(d, "r.toml", &bad_range);
    let o = run(&["search", "r.toml", "--quiet", "--out", "r"], d);
    expect(&o, 2, &["space.height", "[0.5, 2.5]"]);
    assert!(!stderr(&o).contains("Span"), "{}", stderr(&o));
    // no hole ranges with holes = 0: accepted (search_text has none); with holes, required
    let holes = search_text(1, 2).replace("holes = 0", "holes = [0, 2]");
    write(d, "h.toml", &holes);
    expect(
        &run(&["search", "h.toml", "--quiet", "--out", "h"], d),
        2,
        &["space.hole_length: missing"],
    );
    // an include cycle: a.k includes b.k, b.k includes a.k on its line 2
    write(d, "a.k", "*KEYWORD\n*INCLUDE\nb.k\n*END\n");
    write(d, "b.k", "*INCLUDE\na.k\n*END\n");
    let o = run(&["kfile", "a.k"], d);
    expect(&o, 2, &["b.k:2", "include cycle"]);
}

/// Item 11: No stale output: a second eval into the same folder leaves only its own frames;
/// `--vtk-every 0` is refused; a probe outside the particles is warned about; duplicate probe
/// names are refused.
#[test]
fn reruns_leave_no_stale_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = write(d, "t.toml", TANK).display().to_string();
    let frames = |n: &str| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d.join("o/frames"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| f.ends_with(n))
            .collect();
        v.sort();
        v
    };
    let o = run(
        &["eval", &p, "--vtk-every", "2", "--quiet", "--out", "o"],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let many = frames(".vtp").len();
    let o = run(
        &["eval", &p, "--vtk-every", "20", "--quiet", "--out", "o"],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let few = frames(".vtp");
    assert!(few.len() < many, "{} frames left of {many}", few.len());
    let pvd = std::fs::read_to_string(d.join("o/frames/small.pvd")).unwrap();
    assert_eq!(
        pvd.matches("<DataSet").count(),
        few.len(),
        "the .pvd lists every frame"
    );
    expect(
        &run(&["eval", &p, "--vtk-every", "0", "--out", "o"], d),
        2,
        &["--vtk-every 0"],
    );
    let probe = |x: f64, name2: &str| {
        format!("{SCENE}[[probe]]\nkind = \"wall-height\"\nname = \"h\"\nx = {x}\ntop = 0.2\n[[probe]]\nkind = \"surge-front\"\nname = \"{name2}\"\n")
    };
    let ps = write(d, "p.toml", &probe(5.0, "front"))
        .display()
        .to_string();
    let o = run(&["run", &ps, "--quiet", "--out", "p"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = std::fs::read_to_string(d.join("p/summary.json")).unwrap();
    assert!(
        s.contains("probe[0]") && s.contains("outside every particle"),
        "{s}"
    );
    let pd = write(d, "pd.toml", &probe(0.05, "h")).display().to_string();
    expect(
        &run(&["run", &pd, "--out", "pd"], d),
        2,
        &["probe[1].name", "probe[0]"],
    );
}

/// The resumed search's progress lines give a finite ETA from this session's rate.
#[test]
fn resumed_progress_has_a_finite_eta() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "base.toml", TANK);
    write(d, "a.toml", &search_text(1, 3));
    let o = run(&["search", "a.toml", "--quiet", "--out", "out"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    // drop the last rows so some candidates run again
    let csv = d.join("out/evaluations.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let keep: Vec<&str> = text.lines().take(5).collect();
    std::fs::write(&csv, keep.join("\n") + "\n").unwrap();
    let o = run(&["search", "a.toml", "--resume", "--out", "out"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let etas: Vec<f64> = stderr(&o)
        .lines()
        .filter_map(|l| l.split("ETA ").nth(1))
        .filter_map(|t| t.trim_end_matches(" s").parse().ok())
        .collect();
    assert!(!etas.is_empty(), "progress lines with ETA: {}", stderr(&o));
    assert!(
        etas.iter().all(|e: &f64| e.is_finite() && *e >= 0.0),
        "{etas:?}"
    );
}

/// The verification stage reports each of its runs as it is stored, counted against the
/// stage's own runs with an ETA from their rate (not the candidates' budget, which says nothing
/// about it), and the verified rows' objective lines carry no candidates' ETA.
#[test]
fn verification_progress_counts_its_own_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write(d, "base.toml", TANK);
    write(d, "a.toml", &search_text(1, 3));
    let o = run(&["search", "a.toml", "--out", "out"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let stage: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("[verification "))
        .collect();
    // the no-baffle tank and the top candidate (verify_top = 1, no comparison designs)
    assert_eq!(stage.len(), 2, "{err}");
    for (k, l) in stage.iter().enumerate() {
        assert!(l.starts_with(&format!("[verification {}/2]", k + 1)), "{l}");
        let eta: f64 = l
            .split("ETA ")
            .nth(1)
            .and_then(|t| t.trim_end_matches(" s").parse().ok())
            .unwrap_or(f64::NAN);
        assert!(eta.is_finite() && eta >= 0.0, "{l}");
    }
    assert!(stage[1].ends_with("ETA 0 s"), "{}", stage[1]);
    let verified: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("] verification "))
        .collect();
    assert!(!verified.is_empty(), "{err}");
    assert!(verified.iter().all(|l| !l.contains("ETA")), "{verified:?}");
}

/// Every shipped scene prepares (none starts liquid behind its own walls or planes).
#[test]
fn shipped_scenes_prepare() {
    for entry in std::fs::read_dir(root().join("designs/validation"))
        .unwrap()
        .chain(std::fs::read_dir(root().join("designs/scenes")).unwrap())
    {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let s = sloshing_opt::scene::Scene::from_file(&p).unwrap();
        let dir = p.parent().unwrap();
        let r = if s.dim == 2 {
            s.prepare::<2>(dir).err()
        } else {
            s.prepare::<3>(dir).err()
        };
        assert!(r.is_none(), "{}: {r:?}", p.display());
    }
}
