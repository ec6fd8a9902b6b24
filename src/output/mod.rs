//! Everything a run writes or prints, made from results alone: data files (summary.json,
//! timing.json, CSVs), charts, and the tables of `solve` and `accuracy`. Files are written
//! to a temporary name and renamed into place, so a reader never sees half a file.

pub mod charts;
mod data;
pub mod journal;
pub mod table;

pub use data::{
    bending_profile_csv, branch_csv, cut_rows, map_csv, profile_csv, sensitivity_csv,
    sensitivity_points, summary_json, timing_json,
};

use crate::cell::{Curve, Profile};
use crate::model::Swept;
use crate::results::SceneResult;
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// File name of the profile CSV of mark `k` of a branch.
pub fn profile_file(branch: &str, k: usize) -> String {
    format!("{branch}-mark{k}.csv")
}

/// File name of a branch's or a map's CSV.
pub fn csv_file(name: &str) -> String {
    format!("{name}.csv")
}

/// File name of a map's chart.
pub fn map_chart_file(map: &str) -> String {
    format!("{map}.svg")
}

/// File name of a response curve's chart: `<curve>.svg`, or `<curve>-<param>.svg` where
/// the scene's branches sweep several groups (or kinds of axis).
pub fn curve_file(curve: Curve, param: Swept, single: bool) -> String {
    if single {
        format!("{curve}.svg")
    } else {
        format!("{curve}-{param}.svg")
    }
}

/// File name of a branch's sensitivities CSV.
pub fn sensitivity_file(branch: &str) -> String {
    format!("{branch}-sensitivities.csv")
}

/// File name of a branch's elasticity chart.
pub fn elasticity_chart_file(branch: &str) -> String {
    format!("{branch}-elasticities.svg")
}

/// File name of a profile chart of a branch.
pub fn profile_chart_file(branch: &str, profile: Profile) -> String {
    format!("{branch}-{profile}.svg")
}

/// The longest file name written (most file systems allow 255 bytes).
pub const MAX_FILE_NAME: usize = 255;

/// The prefix of a temporary file of an atomic write: `.cellad-cont-PID.NAME.tmp`. It
/// names the program, so that no file of anyone else's is taken for one.
pub const TEMPORARY_PREFIX: &str = ".cellad-cont-";

/// The temporary name of `name` for process `pid`.
pub fn temporary_name(name: &str, pid: u32) -> String {
    format!("{TEMPORARY_PREFIX}{pid}.{name}.tmp")
}

/// What the temporary name of an atomic write adds to a file's name, with a process id
/// of up to ten digits.
const TEMPORARY_EXTRA: usize = TEMPORARY_PREFIX.len() + 10 + ".".len() + ".tmp".len();

/// Why a scene's files cannot be written as named: found from the scene alone, before
/// anything is computed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FileNameError {
    /// The scene's name, which names its output directory, is too long for a file name.
    #[error("name: {bytes} bytes, but the scene's output directory is named after it, and a file name may have at most {MAX_FILE_NAME}: shorten it")]
    SceneNameTooLong {
        /// Its length in bytes.
        bytes: usize,
    },
    /// A file's name, with the temporary name it is written under first, is too long.
    #[error("{what} would be written to {name:.40}… of {} bytes, through a temporary file of up to {} (a file name may have at most {MAX_FILE_NAME}): shorten the name by {}", .name.len(), .name.len() + TEMPORARY_EXTRA, .name.len() + TEMPORARY_EXTRA - MAX_FILE_NAME)]
    TooLong {
        /// What the file holds, in words.
        what: String,
        /// Its name.
        name: String,
    },
    /// Two files would have one name.
    #[error("{second} and {first} would both be written to {name}: rename one")]
    Clash {
        /// What the file planned first holds.
        first: String,
        /// What the file planned second holds.
        second: String,
        /// The name both would have.
        name: String,
    },
}

/// The files a scene will write, by name, from the scene alone: every branch is assumed
/// to reach its marks. Two files with one name, or a name too long for the file system
/// (with the temporary name it is written under first), are reported before anything
/// is computed.
pub fn check_file_names(scene: &Scene) -> Result<Vec<String>, FileNameError> {
    if scene.name.len() > MAX_FILE_NAME {
        return Err(FileNameError::SceneNameTooLong {
            bytes: scene.name.len(),
        });
    }
    let mut planned: Vec<(String, String)> = vec![
        ("summary.json".into(), "the summary".into()),
        ("timing.json".into(), "the timings".into()),
    ];
    for b in &scene.branches {
        planned.push((csv_file(&b.name), format!("branch {}", b.name)));
        for k in 0..b.marks.len() {
            planned.push((
                profile_file(&b.name, k),
                format!("mark {k} of branch {}", b.name),
            ));
        }
        if b.sensitivities {
            planned.push((
                sensitivity_file(&b.name),
                format!("the sensitivities of branch {}", b.name),
            ));
            planned.push((
                elasticity_chart_file(&b.name),
                format!("the elasticity chart of branch {}", b.name),
            ));
        }
        if !b.marks.is_empty() {
            for p in &scene.profiles {
                planned.push((
                    profile_chart_file(&b.name, *p),
                    format!("the {p} chart of branch {}", b.name),
                ));
            }
        }
    }
    let mut groups: Vec<(Swept, bool)> = Vec::new();
    for b in &scene.branches {
        if !groups.contains(&(b.swept(), b.log)) {
            groups.push((b.swept(), b.log));
        }
    }
    for c in &scene.curves {
        for (param, _) in &groups {
            planned.push((
                curve_file(*c, *param, groups.len() == 1),
                format!("the {c} chart"),
            ));
        }
    }
    for m in &scene.maps {
        planned.push((csv_file(&m.name), format!("map {}", m.name)));
        planned.push((
            map_chart_file(&m.name),
            format!("the chart of map {}", m.name),
        ));
    }
    for (i, (name, what)) in planned.iter().enumerate() {
        if name.len() + TEMPORARY_EXTRA > MAX_FILE_NAME {
            return Err(FileNameError::TooLong {
                what: what.clone(),
                name: name.clone(),
            });
        }
        if let Some((_, first)) = planned[..i].iter().find(|(other, _)| other == name) {
            return Err(FileNameError::Clash {
                first: first.clone(),
                second: what.clone(),
                name: name.clone(),
            });
        }
    }
    Ok(planned.into_iter().map(|(name, _)| name).collect())
}

/// Write `contents` to `dir/name` through a temporary file and a rename.
pub fn write_atomic(dir: &Path, name: &str, contents: &[u8]) -> std::io::Result<PathBuf> {
    let path = dir.join(name);
    let tmp = dir.join(temporary_name(name, std::process::id()));
    std::fs::write(&tmp, contents)
        .and_then(|_| std::fs::rename(&tmp, &path))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })?;
    Ok(path)
}

/// The data files of a scene result (no charts): what an interrupted run keeps on disk.
/// summary.json comes last and lists them all.
pub fn data_files(result: &SceneResult) -> Vec<(String, String)> {
    with_summary(result, data_files_but_summary(result))
}

/// The data files but summary.json.
fn data_files_but_summary(result: &SceneResult) -> Vec<(String, String)> {
    let mut files = vec![("timing.json".to_string(), timing_json(result))];
    for b in &result.branches {
        files.push((csv_file(&b.name), branch_csv(b)));
        if result.scene.sensitivities {
            files.push((sensitivity_file(&b.name), sensitivity_csv(b)));
        }
        for (k, m) in b.marks.iter().enumerate() {
            let si = m.solution.si.as_ref().map(|s| &s.inputs);
            let csv = match m.bending_profile.is_empty() {
                true => profile_csv(&m.profile, si),
                false => bending_profile_csv(&m.bending_profile, si),
            };
            files.push((profile_file(&b.name, k), csv));
        }
    }
    for m in &result.maps {
        files.push((csv_file(&m.map.name), map_csv(m)));
    }
    files
}

/// `files` and, last, the summary that lists them (and itself).
fn with_summary(result: &SceneResult, mut files: Vec<(String, String)>) -> Vec<(String, String)> {
    let mut names: Vec<String> = files.iter().map(|(name, _)| name.clone()).collect();
    names.push(SUMMARY.to_string());
    names.sort();
    files.push((SUMMARY.to_string(), summary_json(result, &names)));
    files
}

/// The summary's file name.
pub const SUMMARY: &str = "summary.json";

/// The files of a scene result, as (name, contents), in a fixed order: data, then the
/// charts the scene asks for, then summary.json listing them all.
pub fn files(result: &SceneResult) -> Result<Vec<(String, String)>, charts::ChartError> {
    let mut files = data_files_but_summary(result);
    files.extend(charts::scene_charts(result)?);
    Ok(with_summary(result, files))
}

/// Write files of a scene result into `dir` (created if missing), summary.json last, so
/// that every file the summary names is in place before it.
pub fn write_scene(dir: &Path, files: &[(String, String)]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let (summary, others): (Vec<_>, Vec<_>) =
        files.iter().partition(|(name, _)| name == "summary.json");
    for (name, contents) in others.into_iter().chain(summary) {
        write_atomic(dir, name, contents.as_bytes())?;
    }
    Ok(())
}
