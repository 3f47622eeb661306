//! The MPI farm (`--features mpi`, run under OpenMPI's `mpirun`): the same search gives the same
//! evaluations.csv with 1, 2 and 4 processes, and a worker killed with SIGKILL loses only the
//! runs in flight: `--resume` then ends with the rows of an uninterrupted run.
#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sloshing-opt");

/// A base design and a search of 3 swarm generations of 3, a polish of 2, 2 verifications.
fn setup(dir: &Path, dx: f64, end_time: f64) -> PathBuf {
    let base = format!(
        "name = \"tiny\"\n[tank]\nlength = 0.37\nheight = 0.14\nwidth = 0.30\nfill = 0.25\n[excitation]\nacceleration = 1.6\nduration = 1.0\nend_time = {end_time}\n[resolution]\ndx = {dx}\ndim = 2\n"
    );
    std::fs::write(dir.join("base.toml"), base).unwrap();
    let search = format!(
        r#"name = "tiny"
base = "base.toml"
method = "particle-swarm"
budget = 9
seed = 3
swarm_size = 3
polish = 2
verify_top = 2
[space]
count = [1, 3]
height = [0.3, 1.0]
spacing = [0.6, 1.4]
holes = 0
hole_length = 0.05
hole_height = 0.02
hole_centre_height = 0.02
thickness = 0.02
[objective]
volume_weight = 0.5
[screening]
dx = {dx}
dim = 2
[verification]
dx = {v}
dim = 2
"#,
        v = 0.8 * dx
    );
    let f = dir.join("search.toml");
    std::fs::write(&f, search).unwrap();
    f
}

fn mpirun(n: usize) -> Command {
    let mut c = Command::new("mpirun");
    c.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .args(["--oversubscribe", "-n", &n.to_string(), BIN]);
    c
}

fn search(c: &mut Command, file: &Path, out: &Path) -> std::process::Output {
    search_with(c, file, out, &[])
}

fn search_with(c: &mut Command, file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    c.arg("search")
        .arg(file)
        .args(extra)
        .arg("--out")
        .arg(out)
        .args(["--threads", "1"])
        .output()
        .unwrap()
}

fn ok(o: &std::process::Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {:?}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The rows of evaluations.csv without the wall times.
fn rows(out: &Path) -> Vec<Vec<String>> {
    let t = sloshing_opt::io::csv::Table::read(&out.join("evaluations.csv")).unwrap();
    let wall = t.header.iter().position(|h| h == "wall_seconds").unwrap();
    t.rows
        .into_iter()
        .map(|mut r| {
            r.remove(wall);
            r
        })
        .collect()
}

fn runs_line(stdout: &[u8]) -> (usize, usize) {
    let text = String::from_utf8_lossy(stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("simulations run: "))
        .unwrap_or_else(|| panic!("no simulations line in {text}"));
    let nums: Vec<usize> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    (nums[0], nums[1])
}

/// Acceptance 3: the rows (and every run's time series) are the same with one process and
/// with 2 and 4 ranks (1 and 3 workers).
#[test]
fn evaluations_do_not_depend_on_the_number_of_ranks() {
    let dir = tempfile::tempdir().unwrap();
    let file = setup(dir.path(), 0.01, 0.25);
    let serial = dir.path().join("serial");
    let o = search(&mut Command::new(BIN), &file, &serial);
    ok(&o, "serial");
    let want = rows(&serial);
    assert!(want.len() >= 12, "{} rows", want.len());
    for n in [2, 4] {
        let out = dir.path().join(format!("n{n}"));
        let o = search(&mut mpirun(n), &file, &out);
        ok(&o, &format!("mpirun -n {n}"));
        assert_eq!(rows(&out), want, "mpirun -n {n}");
        for entry in std::fs::read_dir(serial.join("runs")).unwrap() {
            let p = entry.unwrap().path();
            let name = p.file_name().unwrap();
            assert_eq!(
                std::fs::read(&p).unwrap(),
                std::fs::read(out.join("runs").join(name)).unwrap(),
                "runs/{name:?} with {n} ranks"
            );
        }
        assert_eq!(
            std::fs::read(serial.join("best.toml")).unwrap(),
            std::fs::read(out.join("best.toml")).unwrap()
        );
    }
}

/// The rank of an MPI process (from its environment), if it is one of ours.
fn rank_of(pid: u32) -> Option<u32> {
    let env = std::fs::read(format!("/proc/{pid}/environ")).ok()?;
    env.split(|&b| b == 0)
        .filter_map(|kv| std::str::from_utf8(kv).ok())
        .find_map(|kv| kv.strip_prefix("OMPI_COMM_WORLD_RANK="))
        .and_then(|r| r.parse().ok())
}

/// Acceptance 4: SIGKILL of worker rank 1 while candidates run ends the job; `--resume` then
/// finishes with the rows of an uninterrupted run, and runs again at most the two runs that
/// were in flight.
#[test]
fn killed_worker_then_resume_equals_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    // runs of about 2 s, so the kill lands while both workers are busy
    let file = setup(dir.path(), 0.005, 1.0);
    let whole = dir.path().join("whole");
    let o = search(&mut Command::new(BIN), &file, &whole);
    ok(&o, "uninterrupted");
    let want = rows(&whole);
    let out = dir.path().join("killed");
    let mut job = mpirun(3)
        .arg("search")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "1", "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // wait for the references and the first candidates
    let csv = out.join("evaluations.csv");
    let started = Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 5 {
        assert!(started.elapsed() < Duration::from_secs(120), "no rows");
        std::thread::sleep(Duration::from_millis(50));
    }
    let mine: Vec<u32> = std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
        .filter(|pid: &u32| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains(&*out.to_string_lossy()))
        })
        .collect();
    let worker = mine
        .iter()
        .copied()
        .find(|&p| rank_of(p) == Some(1))
        .expect("worker rank 1");
    let st = Command::new("kill")
        .args(["-9", &worker.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let end = job.wait().unwrap();
    assert!(!end.success(), "the job ends when a rank dies");
    let before = rows(&out).len();
    assert!(before < want.len(), "killed too late: {before} rows");
    let o = search_with(&mut mpirun(3), &file, &out, &["--resume"]);
    ok(&o, "resumed");
    assert_eq!(rows(&out), want);
    // every run the killed session finished was on disk (a row, or pending/ when it waited
    // for an earlier run of its batch): the resumed session runs only what had no result,
    // the runs that were in flight (one per worker) and those not yet started, plus at most
    // one re-run of the best design for its peak snapshot
    let status = status_column(&out);
    let added = want[before..]
        .iter()
        .filter(|r| r[status] != "refused")
        .count();
    let (ran, from_pending) = runs_line(&o.stdout);
    assert!(
        ran + from_pending >= added && ran <= added - from_pending + 1,
        "resumed: ran {ran}, from pending/ {from_pending}, rows added {added}"
    );
}

fn status_column(out: &Path) -> usize {
    let t = sloshing_opt::io::csv::Table::read(&out.join("evaluations.csv")).unwrap();
    t.header.iter().position(|h| h == "status").unwrap()
}
