//! Writing a file atomically: into a temporary file beside it, then renamed into place.

use std::ffi::OsString;
use std::fs::File;
use std::path::Path;

use super::error::IoError;

/// Creates `path`'s parent folders, writes the file with `write` into a temporary file in the
/// same folder, flushes it to disk and renames it to `path`. If anything fails the temporary
/// file is removed and `path` is left as it was (absent, or the old file).
pub(crate) fn write_atomically<F>(path: &Path, write: F) -> Result<(), IoError>
where
    F: FnOnce(&mut File) -> Result<(), IoError>,
{
    let write_error = |source| IoError::Write { path: path.to_path_buf(), source };
    let Some(name) = path.file_name() else {
        return Err(write_error(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path names no file",
        )));
    };
    let folder = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(folder).map_err(|e| {
        write_error(std::io::Error::new(e.kind(), format!("cannot create folder {}: {e}", folder.display())))
    })?;

    let mut prefix = OsString::from(".");
    prefix.push(name);
    prefix.push(".");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        // Like `File::create`: read/write for all, less the umask (tempfile's default is 0600).
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut temporary = builder.tempfile_in(folder).map_err(write_error)?;
    write(temporary.as_file_mut())?;
    temporary.as_file().sync_all().map_err(write_error)?;
    temporary.persist(path).map_err(|error| write_error(error.error))?;
    Ok(())
}
