//! Search acceptance tests: kill and resume, and impossible search spaces.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sloshing-opt"))
}

const BASE: &str = r#"
name = "tiny"
[tank]
length = 0.37
height = 0.14
width = 0.30
fill = 0.25
[excitation]
acceleration = 1.6
duration = 1.0
end_time = 0.25
[resolution]
dx = 0.01
dim = 2
"#;

fn search_text(extra_space: &str) -> String {
    format!(
        r#"
name = "tiny"
base = "base.toml"
method = "particle-swarm"
budget = 4
seed = 3
swarm_size = 2
verify_top = 2
[space]
count = [1, 2]
height = [0.3, 1.0]
holes = 0
hole_length = 0.05
hole_height = 0.02
hole_centre_height = 0.02
thickness = 0.02
{extra_space}
[objective]
volume_weight = 0.5
[screening]
dx = 0.01
dim = 2
[verification]
dx = 0.008
dim = 2
"#
    )
}

fn setup(dir: &Path, search: &str) -> std::path::PathBuf {
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    let f = dir.join("search.toml");
    std::fs::write(&f, search).unwrap();
    f
}

/// `search FILE --quiet --out OUT [extra]`, to its end.
fn quiet_search(file: &Path, out: &Path, extra: &[&str]) -> std::process::ExitStatus {
    bin()
        .arg("search")
        .arg(file)
        .arg("--quiet")
        .arg("--out")
        .arg(out)
        .args(extra)
        .status()
        .unwrap()
}

fn rows(csv: &Path) -> Vec<Vec<String>> {
    sloshing_opt::io::csv::Table::read(csv).unwrap().rows
}

/// The index of column `name` of evaluations.csv.
fn col(name: &str) -> usize {
    COLUMNS.iter().position(|c| *c == name).unwrap()
}

/// The columns of evaluations.csv, in order (checked against a written file by
/// `killed_search_resumes_without_duplicates`).
const COLUMNS: [&str; 39] = [
    "index",
    "role",
    "design",
    "count",
    "height_fraction",
    "thickness",
    "spacing",
    "mount",
    "holes",
    "hole_rows",
    "hole_length",
    "hole_height",
    "hole_centre_height",
    "realised_count",
    "realised_height",
    "realised_bottom",
    "realised_thickness",
    "realised_hole_rows",
    "realised_hole_length",
    "realised_hole_height",
    "realised_hole_centre_height",
    "baffle_volume_m3",
    "final_volume_m3",
    "peak_h_over_l",
    "peak_tau",
    "rest_h_over_l",
    "integrated_sloshing",
    "peak_surface_over_l",
    "peak_sloshing_force",
    "peak_baffle_force",
    "peak_baffle_pressure",
    "objective",
    "status",
    "message",
    "dx",
    "dim",
    "wall_seconds",
    "key",
    "geometry",
];

/// Acceptance 3: kill -9 after the first finished candidate, resume, and compare with an
/// uninterrupted run: no duplicate, the budget respected, the same rows.
#[test]
fn killed_search_resumes_without_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let file = setup(dir.path(), &search_text(""));
    let out = dir.path().join("interrupted");
    let mut child = bin()
        .arg("search")
        .arg(&file)
        .arg("--quiet")
        .arg("--out")
        .arg(&out)
        .spawn()
        .unwrap();
    let csv = out.join("evaluations.csv");
    let t0 = Instant::now();
    loop {
        if csv.exists()
            && std::fs::read_to_string(&csv)
                .unwrap()
                .contains(",candidate,")
        {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "no candidate finished"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "search ended before it could be interrupted"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = rows(&csv);
    // a second run without --resume refuses to overwrite
    let o = bin()
        .arg("search")
        .arg(&file)
        .arg("--quiet")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    let st = bin()
        .arg("search")
        .arg(&file)
        .arg("--quiet")
        .arg("--resume")
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let after = rows(&csv);
    // every row written before the kill is still there, unchanged
    for (a, b) in before.iter().zip(&after) {
        let status = col("status");
        assert_eq!(
            a[..=status],
            b[..=status],
            "a finished row changed on resume"
        );
    }
    // no duplicate evaluation (same role class and geometry key)
    let header = sloshing_opt::io::csv::Table::read(&csv).unwrap().header;
    assert_eq!(header, COLUMNS.map(String::from).to_vec());
    assert!(
        after.iter().all(|r| r.len() == COLUMNS.len()),
        "every row has the {} columns",
        COLUMNS.len()
    );
    let key = |r: &Vec<String>| (r[1] == "verification", r[col("key")].clone());
    let mut keys: Vec<_> = after.iter().map(key).collect();
    keys.sort();
    let n = keys.len();
    keys.dedup();
    assert_eq!(keys.len(), n, "duplicate evaluations after resume");
    let ran = after
        .iter()
        .filter(|r| r[1] == "candidate" && r[col("status")] != "refused")
        .count();
    assert!(ran <= 4, "budget 4 exceeded: {ran} candidate runs");
    // the same final result as an uninterrupted run
    let full = dir.path().join("full");
    let st = bin()
        .arg("search")
        .arg(&file)
        .arg("--quiet")
        .arg("--out")
        .arg(&full)
        .status()
        .unwrap();
    assert!(st.success());
    let fresh = rows(&full.join("evaluations.csv"));
    assert_eq!(fresh.len(), after.len());
    for (a, b) in fresh.iter().zip(&after) {
        // all but wall_seconds
        let w = col("wall_seconds");
        assert_eq!(a[..w], b[..w]);
        assert_eq!(a[w + 1..], b[w + 1..]);
    }
    for f in [
        "pareto.csv",
        "best.toml",
        "best.vtk",
        "report.md",
        "hl_curves.svg",
        "pareto.svg",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // best.toml runs with eval
    let o = bin()
        .args(["eval", "--quiet", "--end-time", "0.02", "--out"])
        .arg(dir.path().join("b"))
        .arg(out.join("best.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // every verified candidate is written as the design it was verified as, and `eval` of
    // that file repeats its verification row
    let verified: Vec<&Vec<String>> = after
        .iter()
        .filter(|r| r[1] == "verification" && r[2].starts_with("verify-"))
        .collect();
    assert!(!verified.is_empty());
    for r in verified {
        let file = out.join("verified").join(format!("{}.toml", r[2]));
        assert!(file.exists(), "{} missing", file.display());
        let o = bin()
            .args(["eval", "--quiet", "--json", "--out"])
            .arg(dir.path().join(&r[2]))
            .arg(&file)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for key in [
            "peak_h_over_l",
            "integrated_sloshing",
            "peak_surface_over_l",
        ] {
            let row: f64 = r[col(key)].parse().unwrap();
            let got = m[key].as_f64().unwrap();
            assert_eq!(got, row, "{}: {key} against its verification row", r[2]);
        }
    }
}

/// Acceptance 4: impossible ranges are refused before any evaluation, naming the key.
#[test]
fn impossible_search_space_is_refused_by_key() {
    for (space, key) in [
        ("height = [0.9, 0.3]", "space.height"),
        (
            "hole_height = [0.5, 0.6]\nholes = [1, 2]",
            "space.hole_height",
        ),
        ("count = [2.5, 3]", "space.count"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let mut text = search_text("");
        for line in space.lines() {
            let k = line.split('=').next().unwrap().trim();
            let start = text.find(&format!("\n{k} =")).unwrap() + 1;
            let end = start + text[start..].find('\n').unwrap();
            text.replace_range(start..end, line);
        }
        let file = setup(dir.path(), &text);
        let out = dir.path().join("out");
        let o = bin()
            .arg("search")
            .arg(&file)
            .arg("--quiet")
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains(key), "{key} not named: {err}");
        assert!(!out.exists(), "{key}: results written for a refused search");
    }
}

/// Nelder-Mead inside the enumeration of the integer variables runs and spends its budget.
#[test]
fn nelder_mead_search_spends_its_budget() {
    let dir = tempfile::tempdir().unwrap();
    let text = search_text("").replace("method = \"particle-swarm\"", "method = \"nelder-mead\"");
    let file = setup(dir.path(), &text);
    let out = dir.path().join("nm");
    assert!(quiet_search(&file, &out, &[]).success());
    let rows = rows(&out.join("evaluations.csv"));
    let ran: Vec<_> = rows
        .iter()
        .filter(|r| r[1] == "candidate" && r[col("status")] == "ok")
        .collect();
    assert_eq!(ran.len(), 4, "budget 4");
    // both integer values of the count range were explored
    assert!(ran.iter().any(|r| r[3] == "1") && ran.iter().any(|r| r[3] == "2"));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Ranked candidates") && report.contains("Verification"));
    // the header names the measurement and each stage's float type (2D: f64 by default)
    let m = format!(
        "measured with measurement {}",
        sloshing_opt::tank::gauge::MEASUREMENT
    );
    assert!(report.contains(&m), "{m} not in the report");
    assert_eq!(report.matches("(f64 force loop)").count(), 2);
    // and the walls every candidate ran with (the base design's: the default here)
    let b = sloshing_opt::sph::options::BoundaryMethod::default();
    let w = format!("; {} (`[solver] boundary = \"{}\"`", b.walls(), b.key());
    assert!(report.contains(&w), "{w} not in the report");
}

/// Every ran candidate carries its baffle loads; a baffle force cap below every candidate's
/// load gives each the penalty objective, says why, and leaves the no-baffle tank alone.
#[test]
fn baffle_loads_are_recorded_and_capped() {
    let dir = tempfile::tempdir().unwrap();
    let text = search_text("").replace(
        "[objective]\nvolume_weight = 0.5",
        "[objective]\nvolume_weight = 0.5\nbaffle_force_cap = 1e-6\npenalty = 7",
    );
    let file = setup(dir.path(), &text);
    let out = dir.path().join("cap");
    assert!(quiet_search(&file, &out, &[]).success());
    let rows = rows(&out.join("evaluations.csv"));
    let mut capped = 0;
    for r in rows.iter().filter(|r| r[col("status")] == "ok") {
        let force = &r[col("peak_baffle_force")];
        if r[col("realised_count")] == "0" {
            assert!(force.is_empty(), "no baffles, no load: {r:?}");
            assert_ne!(r[col("objective")], "7");
        } else {
            let f: f64 = force.parse().unwrap();
            let p: f64 = r[col("peak_baffle_pressure")].parse().unwrap();
            assert!(f > 1e-6 && p > 0.0, "{r:?}");
            assert_eq!(r[col("objective")], "7", "{r:?}");
            assert!(r[col("message")].contains("baffle_force_cap"), "{r:?}");
            capped += 1;
        }
    }
    assert!(capped >= 4, "{capped} capped rows");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("baffle force cap 0.000001 N"), "{report}");
}

/// The swarm spends its share of the budget, the Nelder-Mead polish the rest with the swarm's
/// best integer variables held, and the verification runs distinct designs.
#[test]
fn swarm_then_polish_spend_the_budget_and_verification_is_distinct() {
    let dir = tempfile::tempdir().unwrap();
    let text = search_text("spacing = [0.6, 1.4]")
        .replace("budget = 4", "budget = 7\npolish = 3")
        .replace("verify_top = 2", "verify_top = 3");
    let file = setup(dir.path(), &text);
    let out = dir.path().join("polish");
    assert!(quiet_search(&file, &out, &[]).success());
    let rows = rows(&out.join("evaluations.csv"));
    let cands: Vec<_> = rows
        .iter()
        .filter(|r| r[1] == "candidate" && r[col("status")] == "ok")
        .collect();
    assert_eq!(cands.len(), 7, "budget 7 spent");
    let is_polish = |r: &&Vec<String>| r[col("message")].starts_with("polish");
    let first_polish = cands.iter().position(is_polish).expect("polish rows");
    assert!(
        cands[first_polish..].iter().all(is_polish),
        "polish rows come last"
    );
    assert!(
        first_polish <= 4,
        "the swarm spends at most budget - polish = 4"
    );
    let obj = |r: &Vec<String>| r[col("objective")].parse::<f64>().unwrap();
    let best = cands[..first_polish]
        .iter()
        .min_by(|a, b| obj(a).total_cmp(&obj(b)))
        .unwrap();
    for r in &cands[first_polish..] {
        assert_eq!(
            r[col("count")],
            best[col("count")],
            "the polish holds the count"
        );
    }
    let verified: Vec<_> = rows
        .iter()
        .filter(|r| r[1] == "verification" && r[2].starts_with("verify-"))
        .map(|r| r[col("key")].clone())
        .collect();
    let distinct: std::collections::HashSet<_> = verified.iter().collect();
    assert!(
        !verified.is_empty() && distinct.len() == verified.len(),
        "{verified:?}"
    );
    // resumed when finished, the search replays its path from the file and adds nothing (the
    // polish starts from the swarm's best, not from the best row of the earlier polish)
    let before = std::fs::read(out.join("evaluations.csv")).unwrap();
    assert!(quiet_search(&file, &out, &["--resume"]).success());
    assert_eq!(std::fs::read(out.join("evaluations.csv")).unwrap(), before);
}

/// A Nelder-Mead whose first simplex (three points: height and spacing free) outgrows its
/// integer combination's share of the budget (2 of 4) ends the combination instead of
/// panicking inside argmin, and the search spends its budget.
#[test]
fn nelder_mead_first_simplex_beyond_its_share_does_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let text = search_text("spacing = [0.6, 1.4]")
        .replace("method = \"particle-swarm\"", "method = \"nelder-mead\"");
    let file = setup(dir.path(), &text);
    let out = dir.path().join("nm-share");
    assert!(quiet_search(&file, &out, &[]).success());
    let ran = rows(&out.join("evaluations.csv"))
        .iter()
        .filter(|r| r[1] == "candidate" && r[col("status")] == "ok")
        .count();
    assert_eq!(ran, 4, "budget 4");
}

/// `verify_other_counts` verifies the best candidate of another baffle count besides the top
/// one, after the comparison designs; a finished search resumed with it runs only that
/// verification and ends with the rows a fresh run writes (wall times aside).
#[test]
fn other_counts_are_verified_and_a_resume_adds_only_them() {
    let dir = tempfile::tempdir().unwrap();
    let text = search_text("")
        .replace("verify_top = 2", "verify_top = 1")
        // a seed whose four candidates hold both counts of the space
        .replace("seed = 3", "seed = 2")
        .replace(
            "name = \"tiny\"\nbase",
            "name = \"tiny\"\ncompare = [\"cmp.toml\"]\nbase",
        );
    let file = setup(dir.path(), &text);
    let cmp = format!("{BASE}[baffles]\ncount = 1\nheight = 0.07\nthickness = 0.02\n")
        .replace("name = \"tiny\"", "name = \"one-baffle\"");
    std::fs::write(dir.path().join("cmp.toml"), cmp).unwrap();
    let out = dir.path().join("one");
    assert!(quiet_search(&file, &out, &[]).success());
    let before = rows(&out.join("evaluations.csv"));
    let more = text.replace("verify_top = 1", "verify_top = 1\nverify_other_counts = 1");
    std::fs::write(&file, &more).unwrap();
    assert!(quiet_search(&file, &out, &["--resume"]).success());
    let resumed = rows(&out.join("evaluations.csv"));
    let fresh_out = dir.path().join("fresh");
    assert!(quiet_search(&file, &fresh_out, &[]).success());
    let fresh = rows(&fresh_out.join("evaluations.csv"));
    let wall = col("wall_seconds");
    let strip = |rs: &[Vec<String>]| -> Vec<Vec<String>> {
        rs.iter()
            .map(|r| {
                let mut r = r.clone();
                r[wall].clear();
                r
            })
            .collect()
    };
    assert_eq!(resumed.len(), before.len() + 1, "one more verification");
    assert_eq!(strip(&resumed[..before.len()]), strip(&before));
    assert_eq!(strip(&resumed), strip(&fresh));
    // the new row is the last, a verified candidate of the other count
    let verified: Vec<&Vec<String>> = resumed
        .iter()
        .filter(|r| r[1] == "verification" && r[2].starts_with("verify-"))
        .collect();
    assert_eq!(verified.len(), 2, "{verified:?}");
    assert_eq!(verified[1], resumed.last().unwrap());
    assert_ne!(
        verified[0][col("realised_count")],
        verified[1][col("realised_count")]
    );
    let report = std::fs::read_to_string(fresh_out.join("report.md")).unwrap();
    assert!(report.contains("best of another baffle count"), "{report}");
}
