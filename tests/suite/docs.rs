//! Every command the docs show runs, in the order shown, and succeeds: each line of a
//! `sh` block in README.md and docs/*.md that starts with `cargo run --release --`,
//! `cellad-cont` or `cargo run --release --example`. They run in a scratch directory that
//! holds the shipped scenes and a copy of the gallery, so that what a command writes does
//! not touch the repository. (`cargo test` itself is not run here.)

use std::path::{Path, PathBuf};
use std::process::Command;

/// The documents: README.md and every docs/*.md.
fn documents() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut docs = vec![root.join("README.md")];
    if let Ok(entries) = std::fs::read_dir(root.join("docs")) {
        let mut more: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "md"))
            .collect();
        more.sort();
        docs.extend(more);
    }
    docs
}

/// What a command line of the docs runs.
#[derive(Debug)]
enum Program {
    /// The binary.
    Cli,
    /// An example, by name.
    Example(String),
}

/// The command lines of the `sh` blocks of `text`: (line number, program, arguments).
fn commands(text: &str) -> Vec<(usize, Program, Vec<String>)> {
    let mut found = Vec::new();
    let mut in_sh = false;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim();
        if let Some(fence) = trimmed.strip_prefix("```") {
            in_sh = !in_sh && (fence == "sh" || fence == "bash" || fence == "console");
            continue;
        }
        if !in_sh {
            continue;
        }
        let command = trimmed.split(" #").next().unwrap_or("").trim();
        let words = |args: &str| args.split_whitespace().map(str::to_string).collect();
        if let Some(rest) = command.strip_prefix("cargo run --release --example ") {
            let mut rest: Vec<String> = words(rest);
            let name = rest.remove(0);
            // (Arguments after `--` go to the example.)
            rest.retain(|a| a != "--");
            found.push((i + 1, Program::Example(name), rest));
            continue;
        }
        let args = command
            .strip_prefix("cargo run --release -- ")
            .or_else(|| command.strip_prefix("cellad-cont "));
        if let Some(args) = args {
            found.push((i + 1, Program::Cli, words(args)));
        }
    }
    found
}

/// Copy directory `from` to `to`, recursively.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap().flatten() {
        let path = entry.path();
        let target = to.join(entry.file_name());
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// The command that runs example `name`: its binary where `cargo test` built it beside
/// this test's, otherwise `cargo run --release --example`.
fn example(name: &str) -> Command {
    let built = std::env::current_exe()
        .ok()
        .and_then(|exe| Some(exe.parent()?.parent()?.join("examples").join(name)))
        .filter(|path| path.is_file());
    match built {
        Some(path) => Command::new(path),
        None => {
            let mut cargo = Command::new(env!("CARGO"));
            cargo
                .args([
                    "run",
                    "--quiet",
                    "--release",
                    "--example",
                    name,
                    "--manifest-path",
                ])
                .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
                .arg("--");
            cargo
        }
    }
}

#[test]
fn every_command_in_the_docs_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scratch = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(root.join("sweeps"), scratch.path().join("sweeps")).unwrap();
    copy_dir(&root.join("output"), &scratch.path().join("output"));
    let mut ran = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        for (line, program, args) in commands(&text) {
            let o = match &program {
                Program::Cli => Command::new(env!("CARGO_BIN_EXE_cellad-cont")),
                Program::Example(name) => example(name),
            }
            .args(&args)
            .current_dir(scratch.path())
            .output()
            .unwrap();
            assert!(
                o.status.success(),
                "{}:{line}: {program:?} {} exited {:?}: {}",
                doc.display(),
                args.join(" "),
                o.status.code(),
                String::from_utf8_lossy(&o.stderr)
            );
            assert!(
                !o.stdout.is_empty(),
                "{}:{line}: printed nothing",
                doc.display()
            );
            ran += 1;
        }
    }
    // The README shows the main job, solves, SI and accuracy at least, and the library's
    // page both examples.
    assert!(ran >= 10, "only {ran} commands found in the docs");
}

/// The library page's example is the shipped example, whole: what it shows is what
/// `cargo run --release --example bratu` runs.
#[test]
fn the_library_pages_example_is_the_shipped_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("docs/library.md")).unwrap();
    let example = std::fs::read_to_string(root.join("examples/bratu.rs")).unwrap();
    assert!(
        page.contains(&format!("```rust\n{example}```")),
        "docs/library.md does not show examples/bratu.rs as it is"
    );
}
