//! Output directories: each taken for one run (locked against a second), refused where it
//! holds something that is not an earlier output of the same command, and cleared only
//! of the files an earlier run wrote and recorded as its own.
//!
//! The lock is an advisory lock (`flock`) on a lock file: the kernel releases it when its
//! owner ends, however it ends, so a lock left by a killed run is taken over at once and
//! a live lock is never broken, whatever process id its file names. A refused run
//! changes nothing; the lock file is removed only by its owner.

use super::CliError;
use crate::input::{read_text, MAX_RESULT_BYTES};
use crate::output::journal::{Journal, JOURNAL};
use crate::output::TEMPORARY_PREFIX;
use std::fs::File;
use std::io::Write as _;
use std::os::fd::{AsRawFd as _, RawFd};
use std::os::unix::fs::MetadataExt as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::Once;

/// What kind of output a directory holds, or a command writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A sweep's: summary.json, its data files and charts.
    Sweep,
    /// An accuracy report: accuracy.json and accuracy.svg.
    Accuracy,
}

impl Kind {
    fn what(self) -> &'static str {
        match self {
            Kind::Sweep => "a sweep's output (summary.json)",
            Kind::Accuracy => "an accuracy report (accuracy.json)",
        }
    }
}

/// Why an output directory was not taken. The run changes nothing; every kind is bad
/// input to the command line (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum DirRefused {
    /// The file system's root.
    #[error("refusing to write into {dir}: choose a directory of its own with --out")]
    Root {
        /// The directory as given.
        dir: String,
    },
    /// A file, not a directory.
    #[error("{dir} is not a directory: choose another --out")]
    NotADirectory {
        /// The path as given.
        dir: String,
    },
    /// It could not be created.
    #[error("cannot create output directory {dir}: {source}")]
    Create {
        /// The directory as given.
        dir: String,
        /// Why.
        source: std::io::Error,
    },
    /// Its lock file could not be made or written.
    #[error("output directory {dir} is not writable: {source}")]
    NotWritable {
        /// The directory as given.
        dir: String,
        /// Why.
        source: std::io::Error,
    },
    /// Something else sits where the lock file goes.
    #[error(
        "{lock} is {what}, not a lock file of cellad-cont: remove it, or choose another --out"
    )]
    NotALock {
        /// The lock file's path.
        lock: String,
        /// What is there instead.
        what: &'static str,
    },
    /// Another run holds the lock.
    #[error("{}; wait for it or choose another --out", busy(*.owner, dir))]
    Busy {
        /// The directory as given.
        dir: String,
        /// The holder's process id, where its lock file names one.
        owner: Option<u32>,
    },
    /// The lock could not be taken for another reason.
    #[error("cannot lock output directory {dir}{}", .source.as_ref().map(|e| format!(": {e}")).unwrap_or_default())]
    Lock {
        /// The directory as given.
        dir: String,
        /// The system's reason, where it gave one.
        source: Option<std::io::Error>,
    },
    /// Its entries could not be listed.
    #[error("cannot read output directory {dir}: {source}")]
    Read {
        /// The directory as given.
        dir: String,
        /// Why.
        source: std::io::Error,
    },
    /// It holds something, but no earlier output of this program.
    #[error("output directory {dir} is not empty and holds no earlier cellad-cont output (summary.json or accuracy.json): choose another --out")]
    NotEmpty {
        /// The directory as given.
        dir: String,
    },
    /// It holds the other command's output.
    #[error("output directory {dir} holds {}, not {}: choose another --out", .found.what(), .wanted.what())]
    OtherKind {
        /// The directory as given.
        dir: String,
        /// What it holds.
        found: Kind,
        /// What this run writes.
        wanted: Kind,
    },
    /// This run would overwrite a file no run of this program recorded.
    #[error("{dir}/{name} was not written by cellad-cont, and this run would overwrite it: move it or choose another --out")]
    WouldOverwrite {
        /// The directory as given.
        dir: String,
        /// The file's name.
        name: String,
    },
}

/// Who holds the lock of `dir`, in words.
fn busy(owner: Option<u32>, dir: &str) -> String {
    match owner {
        Some(pid) => format!("another run (process {pid}) is writing to {dir}"),
        None => format!("another run is writing to {dir}"),
    }
}

impl From<DirRefused> for CliError {
    fn from(e: DirRefused) -> Self {
        CliError::Input(e.to_string())
    }
}

/// An output directory taken for one run: created if needed, locked against a second
/// run, and released (lock removed) when dropped.
pub struct OutputDir {
    /// The directory.
    pub dir: PathBuf,
    /// Its lock file.
    pub lock: PathBuf,
    /// The lock file, held locked while this value lives.
    held: File,
    /// The directories this run created on the way to it, outermost first (none: it
    /// existed).
    created: Vec<PathBuf>,
    /// The files of an earlier run of the same kind that it recorded as its own (none
    /// where the directory held no earlier output).
    earlier: Option<Vec<String>>,
    /// Files and directories that no run of this program recorded: kept as they are.
    foreign: Vec<String>,
}

/// The lock file of an output directory.
const LOCK: &str = ".cellad-cont.lock";

impl OutputDir {
    /// Take `dir` for a run of `kind` that writes the files `planned` (by name).
    fn take(dir: &Path, kind: Kind, planned: &[String]) -> Result<OutputDir, DirRefused> {
        let shown = dir.display().to_string();
        if dir.canonicalize().is_ok_and(|c| c.parent().is_none()) {
            return Err(DirRefused::Root { dir: shown });
        }
        if dir.exists() && !dir.is_dir() {
            return Err(DirRefused::NotADirectory { dir: shown });
        }
        let created = create_dirs(dir).map_err(|source| DirRefused::Create {
            dir: shown.clone(),
            source,
        })?;
        let lock = dir.join(LOCK);
        let held = match acquire(&lock, &shown) {
            Ok(held) => held,
            Err(e) => {
                remove_made(&created);
                return Err(e);
            }
        };
        hold(held.as_raw_fd());
        let mut taken = OutputDir {
            dir: dir.to_path_buf(),
            lock,
            held,
            created: created.clone(),
            earlier: None,
            foreign: Vec::new(),
        };
        // Inspected under the lock: no other run of this program changes it meanwhile.
        match inspect(dir, kind, planned) {
            Ok((earlier, foreign)) => {
                taken.earlier = earlier;
                taken.foreign = foreign;
                Ok(taken)
            }
            Err(e) => {
                drop(taken);
                remove_made(&created);
                Err(e)
            }
        }
    }

    /// The identity of its lock file.
    pub fn lock_id(&self) -> LockId {
        self.held.metadata().map_or((0, 0), |m| (m.dev(), m.ino()))
    }

    /// Whether it held an earlier run's output (complete or interrupted).
    pub fn held_earlier(&self) -> bool {
        self.earlier.is_some()
    }

    /// The files an earlier run recorded as its own.
    pub fn earlier_files(&self) -> &[String] {
        self.earlier.as_deref().unwrap_or(&[])
    }

    /// What is in the directory that no run of this program recorded, kept as it is.
    pub fn foreign(&self) -> &[String] {
        &self.foreign
    }

    /// Remove the files the earlier run recorded as its own that this one did not write,
    /// and this program's temporary files left by an interrupted write (of any of its
    /// runs). Nothing else is touched.
    pub fn remove_stale(&self, written: &[String]) {
        remove_temporaries(&self.dir, None);
        remove_temporaries(&self.dir.join(JOURNAL), None);
        for name in self.earlier_files() {
            if !written.contains(name) {
                let _ = std::fs::remove_file(self.dir.join(name));
            }
        }
    }
}

/// The lock files this process holds, by descriptor (-1: a free slot). A child forked
/// while a run holds one (the Python package's `multiprocessing`) would otherwise share
/// its lock, and keep the directory locked after the run ended however it ended: the
/// child closes its copies as it starts ([`close_held_in_child`]), which leaves the
/// parent's lock as it is.
static HELD: [AtomicI32; 64] = [const { AtomicI32::new(-1) }; 64];

/// Installs [`close_held_in_child`] once.
static AT_FORK: Once = Once::new();

/// Note `fd` as a held lock (beyond 64 at once, a forked child keeps the rest).
fn hold(fd: RawFd) {
    AT_FORK.call_once(|| {
        // SAFETY: registers a plain function, which only closes descriptors (safe to
        // call in a forked child).
        unsafe { libc::pthread_atfork(None, None, Some(close_held_in_child)) };
    });
    for slot in &HELD {
        if slot
            .compare_exchange(-1, fd, Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
        {
            return;
        }
    }
}

/// `fd` is no longer a held lock.
fn release(fd: RawFd) {
    for slot in &HELD {
        if slot
            .compare_exchange(fd, -1, Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
        {
            return;
        }
    }
}

/// In a forked child: close the inherited descriptors of the locks the parent holds.
extern "C" fn close_held_in_child() {
    for slot in &HELD {
        let fd = slot.swap(-1, Ordering::SeqCst);
        if fd >= 0 {
            // SAFETY: closing a descriptor is async-signal-safe; the child's copy of the
            // value that owns it is never dropped (its thread is not in the child).
            unsafe { libc::close(fd) };
        }
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        release(self.held.as_raw_fd());
        // Only the owner removes the lock file, and only while it is the file locked
        // (its inode), never one that another run made after it.
        if same_file(&self.held, &self.lock) {
            let _ = std::fs::remove_file(&self.lock);
        }
    }
}

/// Whether the open `file` is the file at `path` now (not following a link).
fn same_file(file: &File, path: &Path) -> bool {
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// The identity (device, inode) of a lock file: a run checks before it writes that its
/// lock file is still the one it locked.
pub type LockId = (u64, u64);

/// Whether the lock file at `path` is the one identified by `id`.
pub fn still_locked(path: &Path, id: LockId) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| (m.dev(), m.ino()) == id)
}

/// Lock the lock file `path` (made if missing) for this process, or say who holds it.
fn acquire(path: &Path, shown: &str) -> Result<File, DirRefused> {
    use std::os::unix::fs::OpenOptionsExt as _;
    let not_writable = |source: std::io::Error| DirRefused::NotWritable {
        dir: shown.to_string(),
        source,
    };
    let not_a_lock = |what: &'static str| DirRefused::NotALock {
        lock: path.display().to_string(),
        what,
    };
    for _ in 0..8 {
        // Never through a link (a planted link would have the run truncate its target),
        // never blocking on a pipe.
        let opened = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(path);
        let mut file = match opened {
            Ok(file) => file,
            Err(e) if e.raw_os_error() == Some(libc::ELOOP) => {
                return Err(not_a_lock("a symbolic link"))
            }
            Err(e) if e.kind() == std::io::ErrorKind::IsADirectory => {
                return Err(not_a_lock("a directory"))
            }
            Err(e) => return Err(not_writable(e)),
        };
        let meta = file.metadata().map_err(not_writable)?;
        if !meta.is_file() {
            return Err(not_a_lock("a special file (a pipe or a device)"));
        }
        if meta.nlink() != 1 {
            return Err(not_a_lock("a file with other names (hard links)"));
        }
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let owner = read_text(path, 64).unwrap_or_default();
                return Err(DirRefused::Busy {
                    dir: shown.to_string(),
                    owner: owner.trim().parse().ok(),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(DirRefused::Lock {
                    dir: shown.to_string(),
                    source: Some(e),
                })
            }
        }
        // The owner before may have removed the file between our open and our lock: a
        // lock on a file no longer in place locks nothing.
        if !same_file(&file, path) {
            continue;
        }
        file.set_len(0)
            .and_then(|_| writeln!(file, "{}", std::process::id()))
            .map_err(not_writable)?;
        return Ok(file);
    }
    Err(DirRefused::Lock {
        dir: shown.to_string(),
        source: None,
    })
}

/// Remove this program's temporary files in `dir` (see
/// [`crate::output::temporary_name`]): those of
/// process `pid`, or all.
pub fn remove_temporaries(dir: &Path, pid: Option<u32>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let of_pid = |p: u32| name.starts_with(&format!("{TEMPORARY_PREFIX}{p}."));
        if is_temporary(&name) && pid.is_none_or(of_pid) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Whether `name` is a temporary file of this program's atomic writes
/// (`.cellad-cont-PID.NAME.tmp`).
fn is_temporary(name: &str) -> bool {
    name.strip_prefix(TEMPORARY_PREFIX)
        .and_then(|rest| rest.strip_suffix(".tmp"))
        .and_then(|rest| rest.split_once('.'))
        .is_some_and(|(pid, file)| {
            !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && !file.is_empty()
        })
}

/// A file name an earlier output may record as its own: a plain name in the directory.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && !name.contains('/')
        && !name.contains('\0')
        && name != ".."
}

/// What `dir` holds: the files an earlier output of `kind` recorded as its own (none
/// where it holds no earlier output), and everything else in it. Refused: a directory
/// with something in it but no earlier output, an earlier output of the other kind (the
/// runs would mix their files), and one whose unrecorded files this run would overwrite.
fn inspect(
    dir: &Path,
    kind: Kind,
    planned: &[String],
) -> Result<(Option<Vec<String>>, Vec<String>), DirRefused> {
    let shown = dir.display().to_string();
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map_err(|source| DirRefused::Read {
            dir: shown.clone(),
            source,
        })?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        // The lock, the journal, what a killed run left of a journal or of a write.
        .filter(|n| n != LOCK && n != JOURNAL && !Journal::is_leftover(n) && !is_temporary(n))
        .collect();
    names.sort();
    let json = |name: &str| {
        read_text(&dir.join(name), MAX_RESULT_BYTES)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    };
    // A summary of this program's says so (`program`): a summary.json of someone else's
    // with a "scene" key is not taken for one, and none of its names removed.
    let summary = json("summary.json").filter(|v| {
        v.get("scene").is_some()
            && v["program"]
                .as_str()
                .is_some_and(|p| p.starts_with("cellad-cont "))
    });
    let report = json("accuracy.json").filter(|v| v.get("methods").is_some());
    let journal = dir.join(JOURNAL).is_dir();
    let found = match (summary.is_some() || journal, report.is_some()) {
        (true, _) => Some(Kind::Sweep),
        (false, true) => Some(Kind::Accuracy),
        (false, false) => None,
    };
    let Some(found) = found else {
        if names.is_empty() {
            return Ok((None, names));
        }
        return Err(DirRefused::NotEmpty { dir: shown });
    };
    if found != kind {
        return Err(DirRefused::OtherKind {
            dir: shown,
            found,
            wanted: kind,
        });
    }
    let mut own: Vec<String> = match found {
        // A summary lists every file its run wrote; the journal what an interrupted run
        // was about to write (it records names before it writes the files).
        Kind::Sweep => summary
            .iter()
            .flat_map(|v| match v["files"].as_array() {
                Some(files) => files
                    .iter()
                    .filter_map(|f| f.as_str().map(str::to_string))
                    .collect(),
                None => named_by_older_summary(v, &names),
            })
            .chain(Journal::recorded_files(dir))
            .collect(),
        Kind::Accuracy => vec!["accuracy.json".into(), "accuracy.svg".into()],
    };
    own.retain(|n| plain_name(n));
    // The summary itself is the run's even where an older version did not list it.
    if found == Kind::Sweep && summary.is_some() {
        own.extend(["summary.json".to_string(), "timing.json".to_string()]);
    }
    own.sort();
    own.dedup();
    let foreign: Vec<String> = names.into_iter().filter(|n| !own.contains(n)).collect();
    if let Some(name) = planned.iter().find(|p| foreign.contains(p)) {
        return Err(DirRefused::WouldOverwrite {
            dir: shown,
            name: name.clone(),
        });
    }
    Ok((Some(own), foreign))
}

/// The files among `names` that a summary of a version before 0.3 (which did not list its
/// files) wrote, by the names it gives them: its branches' and maps' CSVs and charts, its
/// marks' profiles, and its response curves' charts.
fn named_by_older_summary(summary: &serde_json::Value, names: &[String]) -> Vec<String> {
    let listed = |key: &str| -> Vec<String> {
        summary[key]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|b| b["name"].as_str().map(str::to_string))
            .collect()
    };
    let (branches, maps) = (listed("branches"), listed("maps"));
    let curves: Vec<&str> = crate::cell::Curve::ALL.iter().map(|c| c.name()).collect();
    names
        .iter()
        .filter(|n| {
            let csv = n.strip_suffix(".csv");
            let svg = n.strip_suffix(".svg");
            let of = |stem: Option<&str>, named: &[String]| {
                stem.is_some_and(|s| {
                    named
                        .iter()
                        .any(|b| s == b || s.starts_with(&format!("{b}-")))
                })
            };
            of(csv, &branches)
                || of(svg, &branches)
                || csv.is_some_and(|s| maps.iter().any(|m| m == s))
                || svg.is_some_and(|s| maps.iter().any(|m| m == s))
                || svg.is_some_and(|s| {
                    curves
                        .iter()
                        .any(|c| s == *c || s.starts_with(&format!("{c}-")))
                })
        })
        .cloned()
        .collect()
}

/// Create `dir` and its missing ancestors, one at a time: the directories this call
/// made, outermost first (exactly those its `mkdir` made, whatever `..` or links the
/// path holds). An ancestor that vanishes meanwhile (another run, refused, removing what
/// it made) is made again.
fn create_dirs(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut along: Vec<&Path> = dir
        .ancestors()
        .filter(|a| !a.as_os_str().is_empty())
        .collect();
    along.reverse();
    let mut made = Vec::new();
    let mut tries = 0;
    let mut k = 0;
    while let Some(a) = along.get(k) {
        match std::fs::create_dir(a) {
            Ok(()) if !made.iter().any(|m| m == a) => made.push(a.to_path_buf()),
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && a.is_dir() => {}
            // A parent gone, or this one gone as it was found: made again from the top.
            Err(e)
                if tries < 8
                    && (e.kind() == std::io::ErrorKind::NotFound
                        || (e.kind() == std::io::ErrorKind::AlreadyExists && !a.exists())) =>
            {
                tries += 1;
                k = 0;
                continue;
            }
            Err(e) => {
                remove_made(&made);
                return Err(e);
            }
        }
        k += 1;
    }
    Ok(made)
}

/// Remove the directories a refused run made (`made`, outermost first), innermost first,
/// each only while empty.
fn remove_made(made: &[PathBuf]) {
    for d in made.iter().rev() {
        if std::fs::remove_dir(d).is_err() {
            return;
        }
    }
}

/// Take every output directory (for runs of `kind`, each writing the files `planned` of
/// its index); on a failure release the ones taken and remove the ones this call
/// created, so that bad input leaves nothing behind.
pub fn prepare_dirs(
    dirs: &[PathBuf],
    kind: Kind,
    planned: &[Vec<String>],
) -> Result<Vec<OutputDir>, CliError> {
    let mut taken: Vec<OutputDir> = Vec::new();
    for (i, d) in dirs.iter().enumerate() {
        let files = planned.get(i).map_or(&[][..], |p| p.as_slice());
        match OutputDir::take(d, kind, files) {
            Ok(t) => taken.push(t),
            Err(refused) => {
                for t in taken.into_iter().rev() {
                    let created = t.created.clone();
                    drop(t);
                    remove_made(&created);
                }
                return Err(refused.into());
            }
        }
    }
    Ok(taken)
}
