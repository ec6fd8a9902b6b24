//! Helpers shared by the integration tests.

use std::path::Path;
use std::process::Command;

/// The binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
}

/// Run the binary with `args`: its exit code (-1 for a signal), stdout and stderr.
pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `cellad-cont sweep --quiet SCENE --out OUT`, ready to run.
pub fn sweep(scene: &Path, out: &Path) -> Command {
    let mut c = bin();
    c.args([
        "sweep",
        "--quiet",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    c
}

/// Run `sweep` on a scene text written to a fresh file; assert it is rejected with exit
/// code 2, one line on stderr naming the file and containing `expect`, and no output.
pub fn assert_rejected(text: &str, expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene-under-test.json");
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out");
    let o = sweep(&path, &out).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{text}: {stderr}");
    assert!(
        stderr.contains(expect),
        "{text}: message {stderr:?} lacks {expect:?}"
    );
    assert!(stderr.contains("scene-under-test.json"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(!out.exists(), "{text}: output written");
}
