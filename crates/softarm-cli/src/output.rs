//! Every output of every command: standard output, or a file written whole or not at all.
//!
//! [`Output::create`] with a path refuses a path that is one of the command's inputs (same
//! device and inode, or the same canonical path: hard links, symbolic links and `./x` against
//! `x` are caught), then writes into a new temporary file in the target's directory
//! (`.NAME.PID-N.softarm-tmp`); [`Output::commit`] renames it over the target, so the target is
//! replaced in one step (with the previous file's permissions) and only on success. An output
//! dropped without `commit` — a malformed row, a failed computation, a write error, a panic —
//! removes its temporary file and leaves any previous file untouched (a process killed by a
//! signal runs no destructor: its temporary file stays, the target is untouched). A target that exists but
//! is not a regular file (`/dev/null`, `/dev/full`, a named pipe) is written directly: it cannot
//! be replaced.
//!
//! Without a path the output is standard output, buffered. Write errors carry the destination
//! in their message and keep their [`std::io::ErrorKind`]: the binary exits quietly on a closed
//! pipe (`BrokenPipe`) and with status 1 and the message on any other write error. Nothing in
//! the CLI prints with `print!`/`println!`, which panic on those errors; diagnostics on stderr
//! go through [`diag!`](crate::output::diag), which ignores them.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::Context;

use crate::input::malformed;

/// A line on standard error that never panics (a closed or full stderr loses the line).
macro_rules! diag {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}
pub(crate) use diag;

/// Buffer between the command and its destination.
const BUFFER_BYTES: usize = 1 << 20;

enum Sink {
    Stdout(io::StdoutLock<'static>),
    File(File),
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Sink::Stdout(s) => s.write(buf),
            Sink::File(f) => f.write(buf),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        match self {
            Sink::Stdout(s) => s.flush(),
            Sink::File(f) => f.flush(),
        }
    }
}

/// Where the bytes end up.
enum Target {
    Stdout,
    /// A device or pipe, written directly.
    Stream,
    /// A regular file, replaced on commit by the temporary file.
    Replace {
        temporary: PathBuf,
        target: PathBuf,
    },
}

/// A command's output: standard output, or a file replaced on [`Output::commit`] (see the
/// [module docs](self)).
pub struct Output {
    writer: BufWriter<Sink>,
    target: Target,
    /// The destination as given, for messages.
    name: String,
    committed: bool,
}

/// True when `input` names the same file as `output` (same device and inode, or the same
/// canonical path). `-` as an input is standard input.
fn same_file(input: &Path, output_meta: &std::fs::Metadata, output: &Path) -> bool {
    let input_meta = if input == Path::new("-") {
        stdin_metadata()
    } else {
        std::fs::metadata(input).ok()
    };
    #[cfg(unix)]
    if let Some(m) = &input_meta {
        use std::os::unix::fs::MetadataExt;
        if m.dev() == output_meta.dev() && m.ino() == output_meta.ino() {
            return true;
        }
    }
    let _ = output_meta;
    match (std::fs::canonicalize(input), std::fs::canonicalize(output)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The metadata of what standard input reads, when it is a file.
fn stdin_metadata() -> Option<std::fs::Metadata> {
    #[cfg(unix)]
    {
        use std::os::fd::AsFd;
        let fd = io::stdin().as_fd().try_clone_to_owned().ok()?;
        File::from(fd).metadata().ok()
    }
    #[cfg(not(unix))]
    None
}

/// A name for the temporary file next to `target`, unique within the process.
fn temporary_path(target: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = target
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let file = format!(".{name}.{}-{n}.softarm-tmp", std::process::id());
    match target.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(file),
        _ => PathBuf::from(file),
    }
}

impl Output {
    /// Standard output, buffered.
    pub fn stdout() -> Output {
        Output {
            writer: BufWriter::with_capacity(BUFFER_BYTES, Sink::Stdout(io::stdout().lock())),
            target: Target::Stdout,
            name: "standard output".into(),
            committed: false,
        }
    }

    /// The file `path` (written whole on [`Output::commit`]), or standard output when `None`.
    /// `inputs` are the files the command reads (`-` = standard input); `path` must not be one
    /// of them.
    ///
    /// # Errors
    /// [`Malformed`](crate::input::Malformed) (exit status 2) when `path` is one of the inputs
    /// or a directory; an I/O error when the temporary file cannot be created.
    pub fn create(path: Option<&Path>, inputs: &[&Path]) -> anyhow::Result<Output> {
        let Some(path) = path else {
            return Ok(Output::stdout());
        };
        let name = path.display().to_string();
        let existing = std::fs::metadata(path).ok();
        if let Some(meta) = &existing {
            if meta.is_dir() {
                return Err(malformed!("--out {name}: is a directory, not a file").into());
            }
            if meta.is_file() {
                if let Some(input) = inputs.iter().find(|i| same_file(i, meta, path)) {
                    return Err(malformed!(
                        "--out {name} is the input {}: refusing to overwrite an input (choose another output file)",
                        if *input == Path::new("-") {
                            "on standard input".to_string()
                        } else {
                            input.display().to_string()
                        }
                    )
                    .into());
                }
            } else {
                let file = OpenOptions::new()
                    .write(true)
                    .open(path)
                    .with_context(|| format!("cannot write {name}"))?;
                return Ok(Output {
                    writer: BufWriter::with_capacity(BUFFER_BYTES, Sink::File(file)),
                    target: Target::Stream,
                    name,
                    committed: false,
                });
            }
        }
        // Through a symbolic link, replace the file it points to, not the link.
        let target = match &existing {
            Some(_) => {
                std::fs::canonicalize(path).with_context(|| format!("cannot write {name}"))?
            }
            None => path.to_path_buf(),
        };
        let temporary = temporary_path(&target);
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temporary)
            .with_context(|| {
                format!(
                    "cannot write {name}: cannot create a temporary file in its directory ({})",
                    temporary.display()
                )
            })?;
        let out = Output {
            writer: BufWriter::with_capacity(BUFFER_BYTES, Sink::File(file)),
            target: Target::Replace { temporary, target },
            name,
            committed: false,
        };
        if let (Some(meta), Target::Replace { temporary, .. }) = (&existing, &out.target) {
            // The replacement keeps the previous file's permissions; failing that, the default.
            let _ = std::fs::set_permissions(temporary, meta.permissions());
        }
        Ok(out)
    }

    /// [`Output::create`] for a command that reads the robot `robot` (a built-in name or a
    /// file, which then counts as an input) and the files `inputs`.
    ///
    /// # Errors
    /// As [`Output::create`].
    pub fn for_command(out: Option<&Path>, robot: &str, inputs: &[&str]) -> anyhow::Result<Output> {
        let inputs: Vec<&Path> = crate::robot_cmd::robot_file(robot)
            .into_iter()
            .chain(inputs.iter().map(Path::new))
            .collect();
        Output::create(out, &inputs)
    }

    /// The destination as given (`standard output` or the path).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// True when the output is standard output.
    pub fn is_stdout(&self) -> bool {
        matches!(self.target, Target::Stdout)
    }

    fn error(&self, e: io::Error) -> io::Error {
        io::Error::new(e.kind(), format!("writing {}: {e}", self.name))
    }

    /// Flushes everything and, for a file, renames the temporary file over the target.
    ///
    /// # Errors
    /// The write or rename error, naming the destination (the previous file is then untouched
    /// and the temporary file removed).
    pub fn commit(mut self) -> anyhow::Result<()> {
        self.writer.flush().map_err(|e| self.error(e))?;
        if let Target::Replace { temporary, target } = &self.target {
            std::fs::rename(temporary, target).with_context(|| {
                format!(
                    "cannot write {}: renaming {} into place",
                    self.name,
                    temporary.display()
                )
            })?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf).map_err(|e| self.error(e))
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.writer.write_all(buf).map_err(|e| self.error(e))
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush().map_err(|e| self.error(e))
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if let (false, Target::Replace { temporary, .. }) = (self.committed, &self.target) {
            let _ = std::fs::remove_file(temporary);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("softarm-output-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_file_appears_only_on_commit_and_a_dropped_output_leaves_nothing() {
        let d = dir("commit");
        let target = d.join("out.csv");
        std::fs::write(&target, "old\n").unwrap();
        let mut o = Output::create(Some(&target), &[]).unwrap();
        o.write_all(b"new\n").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"old\n");
        assert_eq!(
            entries(&d).len(),
            2,
            "the temporary file sits next to the target"
        );
        drop(o);
        assert_eq!(std::fs::read(&target).unwrap(), b"old\n");
        assert_eq!(entries(&d), ["out.csv"]);
        let mut o = Output::create(Some(&target), &[]).unwrap();
        o.write_all(b"new\n").unwrap();
        o.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new\n");
        assert_eq!(entries(&d), ["out.csv"]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_input_is_refused_by_inode_and_by_path() {
        let d = dir("inputs");
        let input = d.join("in.csv");
        std::fs::write(&input, "data\n").unwrap();
        let link = d.join("hard.csv");
        std::fs::hard_link(&input, &link).unwrap();
        let dotted = d.join(".").join("in.csv");
        for out in [&input, &link, &dotted] {
            let e = Output::create(Some(out), &[Path::new("robot.toml"), &input])
                .err()
                .expect("refused");
            assert!(
                e.to_string().contains("refusing to overwrite an input"),
                "{e}"
            );
            assert!(e.is::<crate::input::Malformed>());
        }
        assert_eq!(entries(&d), ["hard.csv", "in.csv"]);
        assert!(Output::create(Some(&d.join("other.csv")), &[&input]).is_ok());
        let _ = std::fs::remove_dir_all(&d);
    }
}
