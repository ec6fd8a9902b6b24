//! Everything a run writes or prints, made from results alone: data files (summary.json,
//! timing.json, CSVs), charts, and the tables of `solve` and `accuracy`. Files are written
//! to a temporary name and renamed into place, so a reader never sees half a file.

pub mod charts;
mod data;
pub mod table;

pub use data::{branch_csv, map_csv, profile_csv, summary_json, timing_json};

use crate::results::SceneResult;
use std::path::{Path, PathBuf};

/// File name of the profile CSV of mark `k` of a branch.
pub fn profile_file(branch: &str, k: usize) -> String {
    format!("{branch}-mark{k}.csv")
}

/// The files of a scene result, as (name, contents), in a fixed order: data, then the
/// charts the scene asks for.
pub fn files(result: &SceneResult) -> Result<Vec<(String, String)>, String> {
    let mut files = vec![
        ("summary.json".to_string(), summary_json(result)),
        ("timing.json".to_string(), timing_json(result)),
    ];
    for b in &result.branches {
        files.push((format!("{}.csv", b.name), branch_csv(b)));
        for (k, m) in b.marks.iter().enumerate() {
            files.push((profile_file(&b.name, k), profile_csv(&m.profile)));
        }
    }
    for m in &result.maps {
        files.push((format!("{}.csv", m.map.name), map_csv(m)));
    }
    files.extend(charts::scene_charts(result)?);
    Ok(files)
}

/// Write `contents` to `dir/name` through a temporary file and a rename.
pub fn write_atomic(dir: &Path, name: &str, contents: &[u8]) -> std::io::Result<PathBuf> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, &path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })?;
    Ok(path)
}

/// Write all files of a scene result into `dir` (created if missing).
pub fn write_scene(dir: &Path, files: &[(String, String)]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (name, contents) in files {
        write_atomic(dir, name, contents.as_bytes())?;
    }
    Ok(())
}
