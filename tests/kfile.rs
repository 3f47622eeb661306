//! The LS-DYNA keyword reader against the real files and hand-made edge cases (expected values
//! from tests/data/kfiles/SOURCES.md and the EXPECT headers of the edge files).

use proptest::prelude::*;
use sloshing_opt::scene::kfile::{read, KFile, Units};
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/kfiles")
}

fn load(rel: &str) -> KFile {
    read(&dir().join(rel), Units::MKgS, &[]).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn particle(k: &KFile, nid: i64) -> &sloshing_opt::scene::kfile::KParticle {
    k.particles
        .iter()
        .find(|p| p.nid == nid)
        .unwrap_or_else(|| panic!("no particle {nid}"))
}

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9 * (1.0 + b[i].abs()))
}

#[test]
fn lsprepost_cube() {
    let k = load("lspp_sph_cube_1000.k");
    assert_eq!(k.particles.len(), 1000);
    assert!(k
        .particles
        .iter()
        .all(|p| p.pid == 1 && (p.mass - 0.001).abs() < 1e-15));
    let total: f64 = k.particles.iter().map(|p| p.mass).sum();
    assert!((total - 1.0).abs() < 1e-12);
    assert!(close(particle(&k, 1).pos, [0.05, 0.05, 0.05]));
    assert!(close(particle(&k, 501).pos, [0.55, 0.05, 0.05]));
    assert!(close(
        particle(&k, 1000).pos,
        [0.9500001, 0.9500001, 0.9500001]
    ));
}

#[test]
fn workbench_bird_with_shell_mesh_and_volumes() {
    // mm-s-tonne: RO = 1e-9 t/mm^3 = 1000 kg/m^3, MASS = -15625 mm^3 is a volume
    let k = read(
        &dir().join("bird_strike_wb_sph_shell.k"),
        Units::MmSTonne,
        &[],
    )
    .unwrap();
    assert_eq!(k.particles.len(), 701);
    assert_eq!(k.mesh_nodes, 2256);
    assert!(k.particles.iter().all(|p| p.pid == 6));
    let m = 15625.0e-9 * 1000.0; // m^3 x kg/m^3
    assert!(
        k.particles.iter().all(|p| (p.mass - m).abs() < 1e-12 * m),
        "mass {}",
        k.particles[0].mass
    );
    assert!(close(particle(&k, 1).pos, [-0.218, -0.100, 0.700]));
    assert!(close(particle(&k, 351).pos, [-0.218, 0.0, 0.750]));
    assert!(close(particle(&k, 701).pos, [-0.218, 0.100, 0.800]));
    let part = &k.parts[&6];
    assert_eq!(part.cslh, None, "CSLH = 0 is the default");
    assert_eq!(part.hmin_hmax, (0.2, 2.0));
    assert!((part.rho.unwrap() - 1000.0).abs() < 1e-9);
}

#[test]
fn comma_file_without_parts_or_masses_warns() {
    let k = load("comma_sph_8633.k");
    assert_eq!(k.particles.len(), 8633);
    assert!(k.particles.iter().all(|p| p.pid == p.nid && p.mass == 0.0));
    assert!(close(particle(&k, 1).pos, [-63.3397, 132.899, 62.2682]));
    assert!(close(particle(&k, 4317).pos, [-46.8397, 182.399, 66.7682]));
    assert!(close(particle(&k, 8633).pos, [-0.3397, 212.399, 66.7682]));
    assert!(k.warnings.iter().any(|w| w.contains("no *PART")));
    assert!(k.warnings.iter().any(|w| w.contains("zero mass")));
}

#[test]
fn mesh_box_deck_reports_zero_explicit_particles() {
    let k = load("isph_meshbox_no_element_sph.k");
    assert_eq!(k.particles.len(), 0);
    assert!(k
        .warnings
        .iter()
        .any(|w| w.contains("0 explicit SPH particles") && w.contains("DEFINE_SPH_MESH")));
    assert!(k
        .warnings
        .iter()
        .any(|w| w.contains("*DEFINE_SPH_MESH_BOX")));
    // *LOAD_BODY_Z with a blank SF (1.0) and curve 4 = 9810 mm/s^2
    let k = read(
        &dir().join("isph_meshbox_no_element_sph.k"),
        Units::MmSTonne,
        &[],
    )
    .unwrap();
    assert!((k.gravity.unwrap() - 9.81).abs() < 1e-9);
}

#[test]
fn nested_includes_through_a_search_path() {
    let top = dir().join("include_path_bird/bird_B.k");
    let e = read(&top, Units::MKgS, &[]).unwrap_err();
    assert!(
        e.file.ends_with("control_cards.k") && e.line == 38 && e.message.contains("mesh.k"),
        "{e}"
    );
    let k = read(&top, Units::MKgS, &[dir().join("include_path_bird/fol")]).unwrap();
    assert_eq!(k.particles.len(), 0);
    assert_eq!(k.mesh_nodes, 1781);
    assert_eq!(k.files.len(), 3);
    let k = load("param_include_nested/top.k");
    assert_eq!(k.files.len(), 3);
}

#[test]
fn edge_free_format() {
    let k = load("edge/free_format.k");
    assert_eq!(
        k.particles.len(),
        6,
        "the *ELEMENT_SPH after *END must be ignored"
    );
    assert_eq!(k.mesh_nodes, 1);
    assert!(k
        .particles
        .iter()
        .all(|p| p.pid == 1 && (p.mass - 1.25e-4).abs() < 1e-15));
    assert!(close(particle(&k, 101).pos, [0.0, 0.0, 0.0]));
    assert!(close(particle(&k, 102).pos, [0.05, 0.0, 0.0]));
    assert!(close(particle(&k, 105).pos, [0.05, 0.0, 0.05]));
    assert!(close(particle(&k, 106).pos, [0.0, 0.05, 0.05]));
    assert_eq!(particle(&k, 101).vel, [0.0, 0.0, -1.5]);
    assert!(k
        .particles
        .iter()
        .filter(|p| p.nid != 101)
        .all(|p| p.vel == [0.0; 3]));
    assert_eq!(k.symmetry_planes, vec![([0.0; 3], [0.0, 0.0, 1.0])]);
    assert_eq!(k.gravity, Some(9.81));
    let p = &k.parts[&1];
    assert_eq!(
        (p.cslh, p.hmin_hmax, p.rho),
        (Some(1.2), (0.2, 2.0), Some(1000.0))
    );
}

#[test]
fn edge_long_format() {
    let k = load("edge/long_format.k");
    assert_eq!(k.particles.len(), 6);
    assert_eq!(k.mesh_nodes, 1);
    assert!(k
        .particles
        .iter()
        .all(|p| p.pid == 2 && (p.mass - 2.0e-3).abs() < 1e-15));
    assert!(close(particle(&k, 10000000001).pos, [-1.0, 0.0, 0.0]));
    assert!(close(particle(&k, 10000000004).pos, [-0.9, 0.1, -0.25]));
    assert!(close(particle(&k, 51).pos, [3.0, -2.0, 1.0e-3]));
    assert!(close(particle(&k, 52).pos, [3.1, -2.0, 1.0e-3]));
    let p = &k.parts[&2];
    assert_eq!(
        (p.cslh, p.hmin_hmax, p.rho),
        (Some(1.3), (0.2, 2.0), Some(998.2))
    );
}

#[test]
fn edge_parameters_comments_include() {
    let k = load("edge/param_comments_include.k");
    assert_eq!(k.particles.len(), 6);
    assert_eq!(k.mesh_nodes, 4);
    let ids: Vec<i64> = k.particles.iter().map(|p| p.nid).collect();
    assert_eq!(ids, vec![1, 2, 3, 4, 5, 6]);
    assert!(k
        .particles
        .iter()
        .all(|p| p.pid == 7 && (p.mass - 1.5625e-5).abs() < 1e-18));
    for (id, x) in [
        (1, [0.0, 0.0, 0.0]),
        (2, [0.025, 0.0, 0.0]),
        (3, [-0.025, 0.0, 0.0]),
        (4, [0.0, 0.025, 0.0]),
        (5, [0.0, -0.025, 0.0]),
        (6, [0.0, 0.0, 0.025]),
    ] {
        assert!(close(particle(&k, id).pos, x), "particle {id}");
    }
    assert!(k.particles.iter().all(|p| p.vel == [0.0, 0.0, -2.0]));
    let p = &k.parts[&7];
    assert_eq!(
        (p.cslh, p.hmin_hmax, p.rho),
        (None, (0.2, 2.0), Some(1000.0))
    );
    assert_eq!(k.symmetry_planes, vec![([0.0; 3], [1.0, 0.0, 0.0])]);
    assert!((k.gravity.unwrap() - 9.81).abs() < 1e-12);
}

#[test]
fn units_convert_to_si() {
    let m = read(&dir().join("edge/free_format.k"), Units::MKgS, &[]).unwrap();
    let mm = read(&dir().join("edge/free_format.k"), Units::MmMsKg, &[]).unwrap();
    let p = particle(&m, 102);
    let q = particle(&mm, 102);
    assert!((q.pos[0] - 1e-3 * p.pos[0]).abs() < 1e-15);
    // velocity mm/ms = m/s; gravity mm/ms^2 = 1e3 m/s^2
    assert_eq!(particle(&mm, 101).vel, [0.0, 0.0, -1.5]);
    assert!((mm.gravity.unwrap() - 9.81e3).abs() < 1e-9);
}

/// A *PARAMETER name starting with a multi-byte character (found by the mutation property test:
/// the type letter was split off at byte 1) is an error naming the parameter, not a panic.
#[test]
fn parameter_with_a_non_ascii_type_letter_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("p.k");
    std::fs::write(&f, "*KEYWORD\n*PARAMETER\n\u{fffd} pid      1.0\n*END\n").unwrap();
    let e = read(&f, Units::MKgS, &[])
        .expect_err("an error")
        .to_string();
    assert!(e.contains("must start with its type R, I or C"), "{e}");
    assert!(e.contains("p.k:3"), "{e}");
}

fn mutate(text: &[u8], ops: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut v = text.to_vec();
    for &(pos, op, byte) in ops {
        if v.is_empty() {
            v.push(byte);
            continue;
        }
        let i = pos % v.len();
        match op % 4 {
            0 => v[i] = byte,
            1 => {
                v.insert(i, byte);
            }
            2 => {
                v.remove(i);
            }
            _ => {
                let j = (i + byte as usize * 7) % v.len();
                let (a, b) = (i.min(j), i.max(j));
                v.drain(a..b.min(a + 40));
            }
        }
    }
    v
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]

    /// The reader never panics on arbitrary bytes.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("x.k");
        std::fs::write(&f, &bytes).unwrap();
        let _ = read(&f, Units::MKgS, &[]);
    }

    /// The reader never panics on mutated copies of the real and edge files.
    #[test]
    fn mutated_real_files_never_panic(
        which in 0usize..5,
        ops in proptest::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..12),
    ) {
        let names = ["lspp_sph_cube_1000.k", "edge/free_format.k", "edge/long_format.k", "edge/param_comments_include.k", "isph_meshbox_no_element_sph.k"];
        let text = std::fs::read(dir().join(names[which])).unwrap();
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("m.k");
        std::fs::write(&f, mutate(&text, &ops)).unwrap();
        // the include of the edge file is copied beside it
        std::fs::copy(dir().join("edge/param_comments_include_nodes.k"), d.path().join("param_comments_include_nodes.k")).unwrap();
        let _ = read(&f, Units::MKgS, &[]);
    }
}
