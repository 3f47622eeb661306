//! End-to-end tests of `sloshing-opt eval` through the real binary (tests 7 and 8 of the solver
//! core issue).

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sloshing-opt"))
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Test 7: the shipped no-baffle design runs in 2D and its peak H/L lies above the steady tilt.
#[test]
fn eval_no_baffle_2d_writes_results_above_steady_tilt() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let st = bin()
        .args([
            "eval",
            "designs/rajagounder-no-baffle.toml",
            "--dim",
            "2",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .current_dir(root())
        .status()
        .unwrap();
    assert!(st.success(), "eval exited with {st}");
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "t",
        "tau",
        "h_over_l",
        "h_left",
        "h_right",
        "volume_drift",
        "kinetic_energy",
        "dt",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "timeseries.csv lacks column {col}: {header}"
        );
    }
    assert!(csv.lines().count() > 300, "too few samples");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    for key in [
        "design",
        "dim",
        "dx",
        "h",
        "kernel",
        "density",
        "fluid_particles",
        "boundary_particles",
        "steps",
        "end_time",
        "wall_seconds",
        "particle_steps_per_second",
        "rest_h_over_l",
        "peak_h_over_l",
        "peak_tau",
        "integrated_sloshing",
        "baffle_volume_m3",
        "max_volume_drift",
        "gauge_x_left",
        "gauge_x_right",
        "status",
        "failure",
    ] {
        assert!(m.get(key).is_some(), "metrics.json lacks {key}");
    }
    assert_eq!(m["status"], "ok");
    assert_eq!(m["measurement"], sloshing_opt::tank::gauge::MEASUREMENT);
    // the walls' model is recorded (the shipped designs name none: mDBC, the default)
    assert_eq!(m["boundary"], "mdbc");
    assert_eq!(m["dim"], 2);
    let steady = (0.035 + (1.6 / 9.81) * 0.370 / 2.0) / 0.370;
    let peak = m["peak_h_over_l"].as_f64().unwrap();
    assert!(
        peak > steady,
        "peak H/L {peak} not above the steady tilt {steady:.4}"
    );
    assert!((m["rest_h_over_l"].as_f64().unwrap() - 0.035 / 0.37).abs() < 0.005);
    assert!(m["max_volume_drift"].as_f64().unwrap() < 0.01);
}

fn refused(design_text: &str, key: &str) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, design_text).unwrap();
    let out = dir.path().join("out");
    let o = bin()
        .args(["eval", "--quiet", "--dim", "2", "--out"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "exit code for {key}: {err}");
    assert!(err.contains(key), "message does not name {key}: {err}");
    assert!(
        err.contains("bad.toml"),
        "message does not name the file: {err}"
    );
    assert!(
        !out.exists(),
        "results were written for a refused design ({key})"
    );
}

const GOOD: &str = r#"
[tank]
length = 0.37
height = 0.14
width = 0.30
fill = 0.25
[excitation]
acceleration = 1.6
duration = 1.0
end_time = 0.01
[resolution]
dx = 0.005
[baffles]
count = 1
height = 0.05
thickness = 0.01
holes = 1
hole_length = 0.1
hole_height = 0.01
hole_centre_height = 0.02
"#;

/// A design that runs but with a setting a study found unsafe (mDBC walls at CFL 0.4) runs and
/// says so on stderr, naming the file and the key; the same design at the default CFL does not.
#[test]
fn a_design_past_a_measured_limit_runs_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    for (cfl, warns) in [("0.4", true), ("0.2", false)] {
        let file = dir.path().join(format!("cfl-{cfl}.toml"));
        std::fs::write(&file, format!("{GOOD}[solver]\ncfl = {cfl}\n")).unwrap();
        let o = bin()
            .args(["eval", "--quiet", "--dim", "2", "--out"])
            .arg(dir.path().join(format!("out-{cfl}")))
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{err}");
        assert_eq!(err.contains("warning:"), warns, "cfl {cfl}: {err}");
        if warns {
            assert!(
                err.contains(&format!("cfl-{cfl}.toml")) && err.contains("solver.cfl = 0.4"),
                "{err}"
            );
        }
    }
}

/// Test 8: malformed designs exit non-zero, name the key, and write nothing.
#[test]
fn malformed_designs_are_refused_by_key() {
    refused(&GOOD.replace("fill = 0.25", "fill = 0.25 ]"), "tank.fill");
    refused(
        &GOOD.replace("duration = 1.0", "duration = 1.0\ndurration = 2.0"),
        "durration",
    );
    refused(
        &GOOD.replace("hole_height = 0.01", "hole_height = 0.08"),
        "baffles.hole_height",
    );
    refused(&GOOD.replace("fill = 0.25", "fill = 1.5"), "tank.fill");
    refused(
        &GOOD.replace("height = 0.05", "height = 0.5"),
        "baffles.height",
    );
}

/// The good design runs (so the refusals above are about the changed key), and its VTK frames
/// read back with vtkio with the right particle count and arrays.
#[test]
fn good_design_runs_and_writes_readable_frames() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("good.toml");
    std::fs::write(
        &file,
        GOOD.replace("hole_length = 0.1", "hole_length = 0.15"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = bin()
        .args(["eval", "--quiet", "--dim", "2", "--vtk-every", "2", "--out"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let total = (m["fluid_particles"].as_u64().unwrap() + m["boundary_particles"].as_u64().unwrap())
        as usize;
    let pvd = std::fs::read_to_string(out.join("frames/good.pvd")).unwrap();
    assert!(pvd.matches("<DataSet").count() >= 2, "{pvd}");
    let vtk = vtkio::Vtk::import(out.join("frames/frame_00001.vtp")).unwrap();
    let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("not PolyData")
    };
    let vtkio::model::Piece::Inline(piece) = &pieces[0] else {
        panic!("not inline")
    };
    assert_eq!(piece.num_points(), total);
    let names: Vec<String> = piece
        .data
        .point
        .iter()
        .map(|a| match a {
            vtkio::model::Attribute::DataArray(d) => d.name.clone(),
            vtkio::model::Attribute::Field { name, .. } => name.clone(),
        })
        .collect();
    for n in ["velocity", "density", "pressure", "id"] {
        assert!(names.iter().any(|x| x == n), "frame lacks {n}: {names:?}");
    }
}

/// An unstable run stops, still writes metrics.json with status `unstable` and the diagnosis
/// (time, particle, quantity), and exits with code 1.
#[test]
fn unstable_run_is_recorded_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("stiff.toml");
    // a density band of +-0.01 % is left within a few steps of the step excitation
    let text = GOOD.replace("end_time = 0.01", "end_time = 0.2")
        + "[solver]\ndensity_band = [0.9999, 1.0001]\n";
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out");
    let o = bin()
        .args(["eval", "--quiet", "--dim", "2", "--threads", "1", "--out"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "unstable");
    let f = m["failure"].as_str().unwrap();
    assert!(
        f.contains("density") && f.contains("particle") && f.contains("t="),
        "{f}"
    );
    assert!(m["end_time"].as_f64().unwrap() < 0.2);
}

/// The 3D path end to end: the seed's perforated design (holes cut through the baffles across
/// the width) runs briefly in 3D, and its baffle volume is the realised 3D one.
#[test]
fn seed_design_runs_in_3d() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("seed3d");
    let o = bin()
        .args([
            "eval",
            "designs/seed-three-perforated.toml",
            "--dim",
            "3",
            "--end-time",
            "0.01",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["dim"], 3);
    assert_eq!(m["status"], "ok");
    // 3 baffles x 10 mm x (55 mm x 300 mm - 3 holes x 20 mm x 10 mm), snapped at dx = 5 mm
    let expect = 3.0 * 0.01 * (0.055 * 0.30 - 3.0 * 0.02 * 0.01);
    assert!((m["baffle_volume_m3"].as_f64().unwrap() - expect).abs() < 1e-9);
    assert_eq!(m["geometry"]["holes"], 3);
    // the liquid starts at rest at h0 = 35 mm on the gauge
    assert!((m["rest_h_over_l"].as_f64().unwrap() - 0.035 / 0.37).abs() < 0.005);
    assert!(m["fluid_particles"].as_u64().unwrap() > 25_000);
}

/// `convergence` on a short run: a three-step ladder and a ranking of three designs write the
/// CSV, the log-log plot and a report that names the recommended dx and the rank correlation;
/// a second call with --resume runs nothing again; bad options exit with code 2.
#[test]
fn convergence_writes_ladder_ranking_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("conv");
    let args = |extra: &[&str]| {
        let mut c = bin();
        c.args([
            "convergence",
            "designs/rajagounder-no-baffle.toml",
            "--dim",
            "2",
            "--dx",
            "0.008,0.006,0.0042",
            "--end-time",
            "0.15",
            "--rank",
            "designs/rajagounder-no-baffle.toml,designs/convergence/one-tall-baffle.toml,designs/convergence/three-short-baffles.toml",
            "--rank-dx",
            "0.008,0.006",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .args(extra)
        .current_dir(root());
        c
    };
    assert!(args(&[]).status().unwrap().success());
    let csv = std::fs::read_to_string(out.join("convergence.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 + 3 * 2, "{csv}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## rate + cubic-spline") && report.contains("Spearman"));
    assert!(
        report.contains("| 6 |") || report.contains("| 8 |"),
        "{report}"
    );
    let svg = std::fs::read_to_string(out.join("error_vs_time.svg")).unwrap();
    assert!(svg.contains("relative error (-)") && svg.contains("wall time (s)"));
    // resume: every row is reused, so the CSV is unchanged (a re-run would rewrite its
    // wall-time column)
    assert!(args(&["--resume"]).status().unwrap().success());
    assert_eq!(
        std::fs::read_to_string(out.join("convergence.csv")).unwrap(),
        csv
    );
    // bad input
    let st = args(&["--density", "sum"]).status().unwrap();
    assert_eq!(st.code(), Some(2));
}

/// The copies of the shipped designs with DBC walls, `designs/dbc/`, are their originals
/// (`designs/` or `designs/convergence/`, same file name) with those walls and nothing else
/// changed, so a study run on them compares the boundary alone (DBC was the default until
/// session 27; the committed DBC results are made from these copies). The folder's search file
/// (`designs.toml`) is the shipped search `designs/designs.toml` with only its name changed
/// (`designs`, so results/search-designs resumes), so its base, comparison and volume-cap
/// designs are the copies. (The mDBC copies of `designs/convergence/mdbc/` went in session 29:
/// the shipped designs are mDBC, and every mDBC record is made from them.)
#[test]
fn design_copies_are_their_originals_with_other_walls() {
    use sloshing_opt::search::SearchFile;
    use sloshing_opt::sph::options::BoundaryMethod;
    use sloshing_opt::tank::design::Design;
    assert_eq!(BoundaryMethod::default(), BoundaryMethod::Mdbc);
    let (folder, walls, search_name) = ("designs/dbc", BoundaryMethod::FixedParticles, "designs");
    let mut n = 0;
    let mut searches = 0;
    for entry in std::fs::read_dir(root().join(folder)).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        if p.file_name().unwrap() == "designs.toml" {
            let (mut mine, base, compare) = SearchFile::load(&p).unwrap();
            let (shipped, _, _) = SearchFile::load(&root().join("designs/designs.toml")).unwrap();
            assert_eq!(
                mine.name,
                search_name,
                "{}: its results folder",
                p.display()
            );
            assert_eq!(base.solver.boundary, walls);
            assert!(compare.iter().all(|d| d.solver.boundary == walls));
            mine.name = shipped.name.clone();
            assert_eq!(mine, shipped, "{}", p.display());
            searches += 1;
            continue;
        }
        let name = p.file_name().unwrap();
        let original = [root().join("designs"), root().join("designs/convergence")]
            .into_iter()
            .map(|d| d.join(name))
            .find(|o| o.exists())
            .unwrap_or_else(|| panic!("{}: no original of that name", p.display()));
        let mut copy = Design::from_file(&p).unwrap();
        let original = Design::from_file(&original).unwrap();
        assert_eq!(copy.solver.boundary, walls, "{}", p.display());
        assert_eq!(original.solver.boundary, BoundaryMethod::default());
        copy.solver.boundary = original.solver.boundary;
        assert_eq!(copy, original, "{}", p.display());
        n += 1;
    }
    assert_eq!(n, 6, "{folder}: the six designs of the convergence study");
    assert_eq!(searches, 1, "{folder}: the search");
    // and metrics.json says which walls made the figures
    for (design, walls) in [
        ("designs/dbc/rajagounder-no-baffle.toml", "fixed-particles"),
        ("designs/rajagounder-no-baffle.toml", "mdbc"),
    ] {
        let out = tempfile::tempdir().unwrap();
        let st = bin()
            .args([
                "eval",
                design,
                "--dim",
                "2",
                "--dx",
                "0.01",
                "--end-time",
                "0.02",
                "--quiet",
                "--out",
            ])
            .arg(out.path())
            .current_dir(root())
            .status()
            .unwrap();
        assert!(st.success());
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.path().join("metrics.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(m["boundary"], walls, "{design}");
    }
}

/// `eval --precision mixed` runs the mixed-precision force loop and says so in metrics.json;
/// an unknown precision on the command line or in the design file is refused (exit 2) with
/// what is allowed.
#[test]
fn eval_precision_is_chosen_reported_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let st = bin()
        .args([
            "eval",
            "designs/rajagounder-no-baffle.toml",
            "--dim",
            "2",
            "--end-time",
            "0.1",
            "--precision",
            "mixed",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .current_dir(root())
        .status()
        .unwrap();
    assert!(st.success(), "eval exited with {st}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["precision"], "mixed");
    let o = bin()
        .args([
            "eval",
            "designs/rajagounder-no-baffle.toml",
            "--precision",
            "f32",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("f64") && err.contains("mixed"), "{err}");
    let design = dir.path().join("d.toml");
    let text = std::fs::read_to_string(root().join("designs/rajagounder-no-baffle.toml")).unwrap();
    std::fs::write(
        &design,
        format!("{text}\n[solver]\nprecision = \"single\"\n"),
    )
    .unwrap();
    let o = bin()
        .arg("eval")
        .arg(&design)
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("precision") && err.contains("mixed"), "{err}");
}

/// `[[output.sensor]]` of a design: `sensors.csv` at the sensor rate, the right wall's sensor
/// starting at the hydrostatic pressure of its depth (the tank starts hydrostatic), the
/// figures in metrics.json; a bad sensor is refused by key before anything runs; a design
/// without sensors run into the same folder leaves no sensors.csv.
#[test]
fn design_sensors_write_readings_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let with = GOOD.replace(
        "[resolution]",
        "[output]\nsensor_rate = 1000.0\n[[output.sensor]]\nname = \"right\"\npoint = [0.37, 0.02]\nnormal = [-1.0, 0.0]\ndiameter = 0.01\n[resolution]",
    );
    let file = dir.path().join("s.toml");
    std::fs::write(&file, &with).unwrap();
    let out = dir.path().join("out");
    let st = bin()
        .args(["eval", "--quiet", "--dim", "2", "--out"])
        .arg(&out)
        .arg(&file)
        .status()
        .unwrap();
    assert!(st.success());
    let t = sloshing_opt::io::csv::Table::read(&out.join("sensors.csv")).unwrap();
    assert_eq!(t.header, vec!["t", "right"]);
    // t = 0 and every ms to 10 ms
    assert_eq!(t.rows.len(), 11, "{:?}", t.rows);
    let p0: f64 = t.rows[0][1].parse().unwrap();
    // fill 0.25 x 0.14 = 0.035 m, the sensor 0.02 m above the floor; the extrapolation to
    // the face also carries the felt lateral a = 1.6 m/s^2 over the few mm from the liquid
    // next to the wall (measured +3.3 %)
    let want = 1000.0 * 9.81 * 0.015;
    assert!(p0 > want && p0 < 1.05 * want, "{p0} vs {want}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["sensors"][0]["name"], "right");
    assert!(m["sensors"][0]["peak"].as_f64().unwrap() >= p0);
    // the same folder again without sensors: the earlier run's sensors.csv is removed
    std::fs::write(&file, GOOD).unwrap();
    assert!(bin()
        .args(["eval", "--quiet", "--dim", "2", "--out"])
        .arg(&out)
        .arg(&file)
        .status()
        .unwrap()
        .success());
    assert!(!out.join("sensors.csv").exists());
    assert!(out.join("baffles.csv").exists());
    refused(
        &with.replace("diameter = 0.01", "diameter = -1.0"),
        "output.sensor[0].diameter",
    );
}

/// `eval --gauge-lines` writes `gauges.csv`: every face's near, far and mid gauge lines (15,
/// 30 and 7.5 mm from the face) and the face height from them (measurement v6): the far pair's
/// extrapolation h_near + (h_near - h_far) x 15 / (30 - 15), its change past the near line
/// bounded by the mid pair's, 2 (h_mid - h_near); the right wall's column is timeseries.csv's
/// h_right. A rerun into the same folder without the flag removes the file (no stale output).
#[test]
fn gauge_lines_show_how_the_face_height_is_extrapolated() {
    use sloshing_opt::tank::gauge::face_height;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("g.toml");
    std::fs::write(&file, GOOD.replace("end_time = 0.01", "end_time = 0.3")).unwrap();
    let out = dir.path().join("out");
    let eval = |extra: &[&str]| {
        bin()
            .args(["eval", "--quiet", "--dim", "2", "--out"])
            .arg(&out)
            .args(extra)
            .arg(&file)
            .status()
            .unwrap()
    };
    assert!(eval(&["--gauge-lines"]).success());
    let p = out.join("gauges.csv");
    let g = sloshing_opt::io::csv::Table::read(&p).unwrap();
    assert_eq!(
        g.header[..9],
        [
            "t",
            "left_wall_near",
            "left_wall_far",
            "left_wall_mid",
            "left_wall",
            "right_wall_near",
            "right_wall_far",
            "right_wall_mid",
            "right_wall"
        ]
    );
    // the baffle's two faces follow
    assert_eq!(g.header.len(), 17, "{:?}", g.header);
    let ts = out.join("timeseries.csv");
    let t = sloshing_opt::io::csv::Table::read(&ts).unwrap();
    let h_right = t.numbers(t.column("h_right", &ts).unwrap(), &ts).unwrap();
    let col = |k: usize| g.numbers(k, &p).unwrap();
    let (near, far, mid, face) = (col(5), col(6), col(7), col(8));
    assert_eq!(face.len(), h_right.len());
    let mut tilted = 0;
    for k in 0..face.len() {
        assert!((face[k] - h_right[k]).abs() < 1.5e-6, "row {k}");
        // the lines at 15 and 30 mm: lever 15 / (30 - 15); written to 6 decimals each
        let expected = face_height((near[k], far[k], mid[k]), 1.0, f64::INFINITY);
        assert!(
            (face[k] - expected).abs() < 3.5e-6,
            "row {k}: {} {} {} {}",
            near[k],
            far[k],
            mid[k],
            face[k]
        );
        if near[k] - far[k] > 1e-4 {
            tilted += 1;
        }
    }
    // the liquid piles up at the right wall: the near line reads higher than the far one
    assert!(tilted > face.len() / 2, "{tilted} of {}", face.len());
    assert!(eval(&[]).success());
    assert!(!p.exists(), "stale gauges.csv");
}

/// `stability --boundary` runs the cases with those walls and says so: the report names the
/// walls and the command, every row of stability.json records its boundary, and a named case
/// rerun into the folder with other walls keeps no row of the first walls; an unknown
/// boundary is refused (exit 2) with what is allowed.
#[test]
fn stability_runs_the_boundary_it_is_given() {
    let out = tempfile::tempdir().unwrap();
    let run = |case: &str, boundary: Option<&str>| {
        let mut c = bin();
        c.args(["stability", case, "--quick", "--quiet", "--out"])
            .arg(out.path());
        if let Some(b) = boundary {
            c.args(["--boundary", b]);
        }
        c.status().unwrap()
    };
    let rows = || -> Vec<serde_json::Value> {
        serde_json::from_str(&std::fs::read_to_string(out.path().join("stability.json")).unwrap())
            .unwrap()
    };
    assert!(run("rate-lucy", Some("fixed-particles")).success());
    let report = std::fs::read_to_string(out.path().join("report.md")).unwrap();
    assert!(report.contains("`sloshing-opt stability --quick --boundary fixed-particles`"));
    assert!(report.contains("`[solver] boundary = \"fixed-particles\"`"));
    let r = rows();
    assert_eq!(r.len(), 1);
    assert_eq!(r[0]["boundary"], "fixed-particles");
    // the default walls (mDBC): the DBC row does not stay beside it
    assert!(run("fill-90", None).success());
    let r = rows();
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0]["case"], "fill-90");
    assert_eq!(r[0]["boundary"], "mdbc");
    let report = std::fs::read_to_string(out.path().join("report.md")).unwrap();
    assert!(report.contains("`sloshing-opt stability --quick`"));
    assert!(report.contains("mDBC walls, `[solver] boundary = \"mdbc\"`"));
    let o = bin()
        .args(["stability", "fill-90", "--quick", "--boundary", "dbc"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("fixed-particles, mdbc"), "{err}");
}
