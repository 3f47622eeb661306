//! `sloshing-opt --help` and each subcommand's help match the committed snapshots in
//! tests/snapshots/ (regenerate with `UPDATE_SNAPSHOTS=1 cargo test --release --test help`).

use std::process::Command;

const COMMANDS: [&str; 11] = [
    "",
    "eval",
    "search",
    "export",
    "kfile",
    "run",
    "bench",
    "validate",
    "convergence",
    "stability",
    "help",
];

#[test]
fn help_matches_snapshots() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    let update = std::env::var("UPDATE_SNAPSHOTS").is_ok();
    for c in COMMANDS {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_sloshing-opt"));
        if !c.is_empty() && c != "help" {
            cmd.arg(c);
        }
        if c == "help" {
            cmd.arg("help");
        } else {
            cmd.arg("--help");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{c} --help failed");
        let text = String::from_utf8(o.stdout).unwrap();
        let name = if c.is_empty() { "main" } else { c };
        let path = dir.join(format!("help_{name}.txt"));
        if update {
            std::fs::write(&path, &text).unwrap();
            continue;
        }
        let want = std::fs::read_to_string(&path)
            .unwrap_or_else(|_| panic!("missing snapshot {}", path.display()));
        assert_eq!(text, want, "help of `{c}` changed: review it and run UPDATE_SNAPSHOTS=1 cargo test --release --test help");
        // every option is described
        for line in text.lines().filter(|l| l.trim_start().starts_with("--")) {
            assert!(
                line.split_whitespace().count() > 1,
                "undocumented option in `{c}`: {line}"
            );
        }
    }
}
