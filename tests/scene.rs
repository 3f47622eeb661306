//! General scenes (`sloshing-opt run`): the falling cube from an LS-PrePost file, and a scene
//! that pays only for what it uses.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sloshing-opt"))
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Acceptance 2: the cube from lspp_sph_cube_1000.k falls onto a floor, runs to its end time,
/// and every frame holds the file's 1000 particles plus the floor.
#[test]
fn cube_scene_from_lsprepost_file_runs_and_writes_frames() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cube");
    let o = bin()
        .args(["run", "designs/scenes/cube-drop.toml", "--quiet", "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "ok");
    assert_eq!(s["fluid_particles"], 1000);
    // the summary names the force loop's float type: a scene without `precision` computes
    // in f64, in 3D too
    assert_eq!(s["precision"], "f64");
    let total = 1000 + s["boundary_particles"].as_u64().unwrap() as usize;
    assert!((s["end_time"].as_f64().unwrap() - 0.6).abs() < 1e-9);
    // probes: the column falls (it starts 1.5 m high) and the front spreads past the cube's edge
    let probes = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    let header: Vec<&str> = probes.lines().next().unwrap().split(',').collect();
    assert_eq!(
        header,
        vec!["t", "front_x", "centre_height", "p_floor_centre"]
    );
    let rows: Vec<Vec<f64>> = probes
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert!(
        (rows[0][2] - 1.5).abs() < 0.05,
        "initial column height {}",
        rows[0][2]
    );
    assert!(rows.last().unwrap()[1] > 1.0, "the front did not spread");
    // frames read back (vtkio here; Kitware's VTK reader in .ci/run)
    let pvd = std::fs::read_to_string(out.join("frames/cube-drop.pvd")).unwrap();
    let n = pvd.matches("<DataSet").count();
    assert!(n >= 5, "{n} frames");
    let vtk = vtkio::Vtk::import(out.join("frames/frame_00003.vtp")).unwrap();
    let vtkio::model::DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!()
    };
    let vtkio::model::Piece::Inline(p) = &pieces[0] else {
        panic!()
    };
    assert_eq!(p.num_points(), total);
}

/// A scene with no probes and no frames writes neither, and a bad key is refused by name.
#[test]
fn scene_pays_only_for_what_it_uses_and_refuses_unknown_keys() {
    let dir = tempfile::tempdir().unwrap();
    let scene = r#"
name = "plain"
dim = 2
dx = 0.01
end_time = 0.05
[[box]]
kind = "fluid"
min = [0.0, 0.0]
max = [0.1, 0.1]
[[box]]
kind = "fixed"
min = [-0.03, -0.03]
max = [0.2, 0.0]
"#;
    let f = dir.path().join("plain.toml");
    std::fs::write(&f, scene).unwrap();
    let out = dir.path().join("o");
    let o = bin()
        .arg("run")
        .arg(&f)
        .arg("--quiet")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("summary.json").exists());
    assert!(!out.join("probes.csv").exists());
    assert!(!out.join("frames").exists());
    // unknown key
    std::fs::write(
        &f,
        scene.replace("end_time = 0.05", "end_time = 0.05\nend_tme = 1"),
    )
    .unwrap();
    let out2 = dir.path().join("o2");
    let o = bin()
        .arg("run")
        .arg(&f)
        .arg("--quiet")
        .arg("--out")
        .arg(&out2)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("end_tme"));
    assert!(!out2.exists());
    // a 3-component point in a 2D scene names the key
    std::fs::write(
        &f,
        scene.replace("min = [0.0, 0.0]", "min = [0.0, 0.0, 0.0]"),
    )
    .unwrap();
    let o = bin()
        .arg("run")
        .arg(&f)
        .arg("--quiet")
        .arg("--out")
        .arg(&out2)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("box[0].min"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out2.exists());
}

/// A keyword file's *SECTION_SPH CSLH sets the smoothing length (h = CSLH dx), unless the scene
/// turns it off.
#[test]
fn kfile_cslh_sets_the_smoothing_length() {
    let dir = tempfile::tempdir().unwrap();
    let k = root().join("tests/data/kfiles/edge/long_format.k");
    let text = format!(
        "dim = 3\ndx = 0.05\nend_time = 0.01\n[[kfile]]\npath = {:?}\nmass = \"rho0\"\n",
        k.display().to_string()
    );
    let f = dir.path().join("k.toml");
    std::fs::write(&f, &text).unwrap();
    let scene = sloshing_opt::scene::Scene::from_file(&f).unwrap();
    let p = scene.prepare::<3>(dir.path()).unwrap();
    assert!(
        (p.params.h - 1.3 * 0.05).abs() < 1e-12,
        "h = {}",
        p.params.h
    );
    assert_eq!(p.particles.len(), 6);
    std::fs::write(&f, text + "use_cslh = false\n").unwrap();
    let scene = sloshing_opt::scene::Scene::from_file(&f).unwrap();
    let p = scene.prepare::<3>(dir.path()).unwrap();
    assert!((p.params.h - 1.2 * 0.05).abs() < 1e-12);
}

/// A moving body: a gate of fixed particles lifted at 1 m/s from t = 0.02 s to 0.1 s moves exactly
/// 0.08 m (every gate particle, and no other wall), the column behind it stays behind it while it
/// is closed and runs out under it once it is lifted; a gate on a fluid box is refused by key.
#[test]
fn a_lifted_gate_moves_exactly_and_releases_the_column() {
    use sloshing_opt::sph::particles::{group, Kind};
    use sloshing_opt::sph::solver::Simulation;
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
name = "gate"
dim = 2
dx = 0.005
end_time = 0.25
[[box]]
kind = "fluid"
min = [0.0, 0.0]
max = [0.05, 0.1]
# the gate: 2 columns of fixed particles right of the column, lifted at 1 m/s
[[box]]
kind = "fixed"
min = [0.055, 0.0]
max = [0.065, 0.12]
motion = { velocity = [0.0, 1.0], start = 0.02, stop = 0.1 }
# floor and back wall
[[box]]
kind = "fixed"
min = [-0.015, -0.015]
max = [0.3, 0.0]
[[box]]
kind = "fixed"
min = [-0.015, 0.0]
max = [0.0, 0.15]
"#;
    let f = dir.path().join("gate.toml");
    std::fs::write(&f, text).unwrap();
    let scene = sloshing_opt::scene::Scene::from_file(&f).unwrap();
    let prep = scene.prepare::<2>(dir.path()).unwrap();
    let start: Vec<_> = prep.particles.pos.clone();
    let mut sim = Simulation::new(prep.params, prep.particles).unwrap();
    let front = |sim: &Simulation<2>| {
        let p = &sim.particles;
        (0..p.len())
            .filter(|&k| p.kind[k] == Kind::Fluid)
            .map(|k| p.pos[k][0])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    sloshing_opt::sph::run::run_until(&mut sim, 0.02, |_| {}).unwrap();
    assert!(
        front(&sim) < 0.055,
        "liquid passed the closed gate: {}",
        front(&sim)
    );
    sloshing_opt::sph::run::run_until(&mut sim, 0.25, |_| {}).unwrap();
    let p = &sim.particles;
    let mut gate = 0;
    for k in 0..p.len() {
        let moved = p.pos[k] - start[p.id[k] as usize];
        if p.group[k] == group::MOVING {
            gate += 1;
            assert!(
                moved[0].abs() < 1e-12 && (moved[1] - 0.08).abs() < 1e-12,
                "gate particle moved {moved:?}"
            );
        } else if p.kind[k] == Kind::Fixed {
            assert_eq!(moved.norm(), 0.0, "a wall particle moved");
        }
    }
    assert_eq!(gate, 2 * 24);
    assert!(
        front(&sim) > 0.1,
        "the column did not run out: front {}",
        front(&sim)
    );
    // only fixed boxes move
    std::fs::write(
        &f,
        text.replace("kind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.05, 0.1]", "kind = \"fluid\"\nmin = [0.0, 0.0]\nmax = [0.05, 0.1]\nmotion = { velocity = [0.0, 1.0], stop = 1.0 }"),
    )
    .unwrap();
    let e = sloshing_opt::scene::Scene::from_file(&f)
        .and_then(|s| s.prepare::<2>(dir.path()).map(|_| ()))
        .unwrap_err();
    assert!(e.to_string().contains("box[0].motion"), "{e}");
}
