//! Every file the program reads (scenes, saved summaries, journals, lock files) goes
//! through [`read_text`]: a regular file only, bounded in size, UTF-8, refused at once
//! otherwise. A device (`/dev/zero`, `/dev/urandom`) would otherwise be read until the
//! machine runs out of memory, and a named pipe would block forever.

use std::io::Read as _;
use std::path::Path;

/// The largest scene file read (1 MiB: scenes are a few hundred bytes).
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// The largest saved result read: a summary.json or a journal entry (64 MiB; the
/// gallery's largest summary is about 0.1 MiB, a 100 × 100 map's a few MiB).
pub const MAX_RESULT_BYTES: u64 = 64 << 20;

/// Why a file was not read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReadError {
    /// It could not be opened or read.
    #[error("cannot read: {0}")]
    Io(String),
    /// It is not a regular file.
    #[error("not a regular file ({0})")]
    NotAFile(&'static str),
    /// It is larger than allowed.
    #[error("larger than the {limit} bytes such a file may have")]
    TooLarge {
        /// The limit in bytes.
        limit: u64,
    },
    /// It is not UTF-8 text.
    #[error("not UTF-8 text (at byte {0})")]
    NotText(usize),
}

/// The text of the regular file at `path`, at most `limit` bytes, without a leading
/// UTF-8 byte-order mark.
pub fn read_text(path: &Path, limit: u64) -> Result<String, ReadError> {
    use std::os::unix::fs::{FileTypeExt as _, OpenOptionsExt as _};
    // Opening a named pipe for reading blocks until a writer comes; without blocking it
    // returns at once, and the type check below refuses it.
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| ReadError::Io(e.to_string()))?;
    let meta = file.metadata().map_err(|e| ReadError::Io(e.to_string()))?;
    let kind = meta.file_type();
    if !kind.is_file() {
        return Err(ReadError::NotAFile(if kind.is_dir() {
            "a directory"
        } else if kind.is_fifo() {
            "a named pipe"
        } else if kind.is_char_device() || kind.is_block_device() {
            "a device"
        } else if kind.is_socket() {
            "a socket"
        } else {
            "a special file"
        }));
    }
    if meta.len() > limit {
        return Err(ReadError::TooLarge { limit });
    }
    // The file may grow while it is read: never read more than the limit.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ReadError::Io(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge { limit });
    }
    let text =
        String::from_utf8(bytes).map_err(|e| ReadError::NotText(e.utf8_error().valid_up_to()))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_pipes_and_directories_are_refused_at_once() {
        for (path, kind) in [
            ("/dev/zero", "a device"),
            ("/dev/urandom", "a device"),
            ("/tmp", "a directory"),
        ] {
            assert_eq!(
                read_text(Path::new(path), MAX_SCENE_BYTES),
                Err(ReadError::NotAFile(kind))
            );
        }
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            assert_eq!(
                read_text(&fifo, MAX_SCENE_BYTES),
                Err(ReadError::NotAFile("a named pipe"))
            );
        }
    }

    #[test]
    fn size_text_and_byte_order_mark() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, "\u{feff}{}").unwrap();
        assert_eq!(read_text(&file, 10).unwrap(), "{}");
        std::fs::write(&file, vec![b'x'; 11]).unwrap();
        assert_eq!(read_text(&file, 10), Err(ReadError::TooLarge { limit: 10 }));
        std::fs::write(&file, [b'{', 0xff, b'}']).unwrap();
        assert_eq!(read_text(&file, 10), Err(ReadError::NotText(1)));
        assert!(matches!(
            read_text(&dir.path().join("missing"), 10),
            Err(ReadError::Io(_))
        ));
    }
}
