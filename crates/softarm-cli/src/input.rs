//! Reading what the user gives: the error kind that makes the binary exit with status 2, the
//! limits on every file the CLI reads, and a reader that enforces them as the bytes arrive.
//!
//! Every file is read through a [`BoundedReader`]: a line (a CSV row: line breaks inside quotes
//! do not end it) longer than [`MAX_LINE_BYTES`], a CSV cell longer than [`MAX_CELL_BYTES`] or a
//! whole-file input (robot description, data set, tracker log) larger than its limit stops the
//! reading at once with a [`Malformed`] error naming the file, line and column, so input without
//! line breaks (`/dev/zero`) costs at most one line of memory and fails within a millisecond.
//! Error messages quote at most [`EXCERPT_CHARS`] characters of a bad value ([`excerpt`]).

use std::io::{self, Read};
use std::path::Path;

/// A problem with what the user gave (a file, a row, a cell, an argument), as opposed to a
/// computation that failed. Its message names the file, line and column where there is one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Malformed(pub String);

impl std::fmt::Display for Malformed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Malformed {}

/// `Err(Malformed)` from a format string.
macro_rules! malformed {
    ($($arg:tt)*) => {
        $crate::input::Malformed(format!($($arg)*))
    };
}
pub(crate) use malformed;

/// Longest line of any input file, and longest CSV row \[bytes\] (64 KiB: a row of a batch file
/// or data set is under 200 bytes).
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// Longest CSV cell \[bytes\] (a number or an id; quotes included).
pub const MAX_CELL_BYTES: usize = 1024;

/// Largest robot description file \[bytes\] (4 MiB; the built-in ones are about 2 KB).
pub const MAX_DESCRIPTION_BYTES: u64 = 4 << 20;

/// Largest data set file \[bytes\] (64 MiB, about 500,000 rows; read whole into memory).
pub const MAX_DATASET_BYTES: u64 = 64 << 20;

/// Largest tracker log file \[bytes\] (256 MiB, about a million samples; read whole into memory).
pub const MAX_LOG_BYTES: u64 = 256 << 20;

/// Characters of a bad value quoted in an error message.
pub const EXCERPT_CHARS: usize = 40;

/// `s` quoted (Rust string syntax), cut after [`EXCERPT_CHARS`] characters with `…` and the
/// full length in bytes: `"0.0000000000000000000000000000000000000"… (104857600 bytes)`.
pub fn excerpt(s: &str) -> String {
    excerpt_n(s, EXCERPT_CHARS)
}

/// [`excerpt`] with a chosen number of characters.
pub fn excerpt_n(s: &str, chars: usize) -> String {
    match s.char_indices().nth(chars) {
        None => format!("{s:?}"),
        Some((cut, _)) => format!("{:?}… ({} bytes)", &s[..cut], s.len()),
    }
}

/// What a [`BoundedReader`] accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest file \[bytes\]; `None` for streamed inputs (batch files), which may be any size.
    pub max_file_bytes: Option<u64>,
    /// Longest line (CSV: row) \[bytes\].
    pub max_line_bytes: usize,
    /// Longest cell \[bytes\]; `None` when cells are not checked here (TOML, or a batch CSV,
    /// whose reader checks each record's cells: cheaper than looking at every byte).
    pub max_cell_bytes: Option<usize>,
    /// CSV quoting: a line break inside `"…"` does not end the row.
    pub csv_quotes: bool,
}

impl Limits {
    /// A batch CSV (poses, pressures): streamed, any length, bounded rows; the batch reader
    /// checks each record's cells against [`MAX_CELL_BYTES`] (see [`check_cells`]).
    pub const BATCH_CSV: Limits = Limits {
        max_file_bytes: None,
        max_line_bytes: MAX_LINE_BYTES,
        max_cell_bytes: None,
        csv_quotes: true,
    };
    /// A data set (tidy CSV), bounded rows and cells.
    pub const DATASET: Limits = Limits {
        max_file_bytes: Some(MAX_DATASET_BYTES),
        max_line_bytes: MAX_LINE_BYTES,
        max_cell_bytes: Some(MAX_CELL_BYTES),
        csv_quotes: true,
    };
    /// A tracker log (CSV), bounded rows and cells.
    pub const LOG: Limits = Limits {
        max_file_bytes: Some(MAX_LOG_BYTES),
        ..Limits::DATASET
    };
    /// A robot description (TOML).
    pub const DESCRIPTION: Limits = Limits {
        max_file_bytes: Some(MAX_DESCRIPTION_BYTES),
        max_line_bytes: MAX_LINE_BYTES,
        max_cell_bytes: None,
        csv_quotes: false,
    };
}

/// A byte count for messages: `65536 bytes (64 KiB)`.
fn size_text(bytes: u64) -> String {
    if bytes >= 1 << 20 {
        format!("{bytes} bytes ({} MiB)", bytes >> 20)
    } else if bytes >= 1 << 10 {
        format!("{bytes} bytes ({} KiB)", bytes >> 10)
    } else {
        format!("{bytes} bytes")
    }
}

/// A reader that passes bytes through while checking them against [`Limits`]; the first
/// violation becomes an `io::Error` of kind `InvalidData` wrapping the [`Malformed`] message
/// (also kept in [`BoundedReader::violation`]), and every later read returns it again.
///
/// CSV is followed as RFC 4180 has it: a `"` toggles quoting, and commas and line breaks inside
/// quotes belong to the cell. Line numbers count every line break, as the csv crate's do.
pub struct BoundedReader<R> {
    inner: R,
    file: String,
    limits: Limits,
    total: u64,
    /// Current line, from 1.
    line: u64,
    /// Bytes of the current row (CSV) or line (text) so far.
    row_bytes: usize,
    /// Bytes of the current cell so far.
    cell_bytes: usize,
    /// Index of the current cell in its row, from 0.
    field: usize,
    in_quotes: bool,
    /// The bytes of line 1 (the header), to name columns in messages.
    header: Vec<u8>,
    violation: Option<Malformed>,
}

impl<R: Read> BoundedReader<R> {
    /// Wraps `inner`; `file` names it in messages.
    pub fn new(inner: R, file: &str, limits: Limits) -> Self {
        BoundedReader {
            inner,
            file: file.to_string(),
            limits,
            total: 0,
            line: 1,
            row_bytes: 0,
            cell_bytes: 0,
            field: 0,
            in_quotes: false,
            header: Vec::new(),
            violation: None,
        }
    }

    /// The limit violation that stopped the reading, if one did.
    pub fn violation(&self) -> Option<&Malformed> {
        self.violation.as_ref()
    }

    /// The name of column `field` (from 0) from the header line, or its number.
    fn column_name(&self) -> String {
        let header = String::from_utf8_lossy(&self.header);
        let name = header
            .trim_end_matches(['\r', '\n'])
            .split(',')
            .nth(self.field)
            .map(|s| s.trim().trim_matches('"'))
            .filter(|s| !s.is_empty() && self.line > 1);
        match name {
            Some(n) if n.chars().count() <= EXCERPT_CHARS => format!("column {n}"),
            Some(n) => format!("column {}", excerpt(n)),
            None => format!("column {}", self.field + 1),
        }
    }

    fn fail(&mut self, message: String) -> io::Error {
        let m = Malformed(message);
        self.violation = Some(m.clone());
        io::Error::new(io::ErrorKind::InvalidData, m)
    }

    /// Checks `bytes` (just read); an error for the first limit they break.
    ///
    /// Lengths are checked at every cell or row boundary and at the end of each buffer, so a
    /// violation is found within one buffer of where it starts; the loop looks closer only at
    /// the bytes at or below `,` (digits, letters, `.`, `-` pass with one comparison). About
    /// 2 ns per byte: for the whole-file inputs (data sets, logs); batch files take
    /// [`BoundedReader::scan_rows`].
    fn scan(&mut self, bytes: &[u8]) -> Result<(), io::Error> {
        self.total += bytes.len() as u64;
        if let Some(max) = self.limits.max_file_bytes {
            if self.total > max {
                let msg = format!(
                    "{}: larger than {}, the limit for this kind of file",
                    self.file,
                    size_text(max)
                );
                return Err(self.fail(msg));
            }
        }
        if self.limits.max_cell_bytes.is_none() {
            return self.scan_rows(bytes);
        }
        let csv = true;
        let max_cell = self.limits.max_cell_bytes.unwrap_or(usize::MAX);
        let max_line = self.limits.max_line_bytes;
        // Starts of the current row and cell, relative to `bytes` (negative: in an earlier
        // buffer).
        let mut row_start = -(self.row_bytes as isize);
        let mut cell_start = -(self.cell_bytes as isize);
        for (i, &b) in bytes.iter().enumerate() {
            if b > b',' {
                continue;
            }
            let i = i as isize;
            let ends_cell = match b {
                b'\n' => {
                    self.line += 1;
                    !self.in_quotes
                }
                b'"' if csv => {
                    self.in_quotes = !self.in_quotes;
                    false
                }
                b',' if csv => !self.in_quotes,
                _ => false,
            };
            if !ends_cell {
                continue;
            }
            // `i - start` bytes before this separator.
            if (i - cell_start) as usize > max_cell || (i - row_start) as usize > max_line {
                self.row_bytes = (i - row_start) as usize;
                self.cell_bytes = (i - cell_start) as usize;
                if b == b'\n' {
                    // The violation is on the line just ended.
                    self.line -= 1;
                }
                return Err(self.violation_error(&bytes[..i as usize]));
            }
            if b == b'\n' {
                if self.line == 2 && csv {
                    self.header.extend_from_slice(&bytes[..i as usize]);
                }
                row_start = i + 1;
                self.field = 0;
            } else {
                self.field += 1;
            }
            cell_start = i + 1;
        }
        let n = bytes.len() as isize;
        self.row_bytes = (n - row_start) as usize;
        self.cell_bytes = (n - cell_start) as usize;
        if self.cell_bytes > max_cell || self.row_bytes > max_line {
            return Err(self.violation_error(bytes));
        }
        if self.line == 1 && csv {
            self.header.extend_from_slice(bytes);
        }
        Ok(())
    }

    /// [`BoundedReader::scan`] without cells: only the line breaks (and, for CSV, the quotes)
    /// are looked at, found by `memchr` (SIMD): 0.05–0.1 s of one core for the 137 MB of a
    /// 10⁶-pose file, on the reader thread, against 0.3 s for the byte-by-byte scan.
    fn scan_rows(&mut self, bytes: &[u8]) -> Result<(), io::Error> {
        let max_line = self.limits.max_line_bytes;
        let mut row_start = -(self.row_bytes as isize);
        let mut pos = 0;
        while pos < bytes.len() {
            let rest = &bytes[pos..];
            let hit = if self.limits.csv_quotes {
                memchr::memchr2(b'\n', b'"', rest)
            } else {
                memchr::memchr(b'\n', rest)
            };
            let Some(k) = hit else { break };
            let i = pos + k;
            pos = i + 1;
            if bytes[i] == b'"' {
                self.in_quotes = !self.in_quotes;
                continue;
            }
            self.line += 1;
            if self.in_quotes {
                continue;
            }
            if (i as isize - row_start) as usize > max_line {
                self.row_bytes = (i as isize - row_start) as usize;
                self.line -= 1;
                return Err(self.violation_error(&bytes[..i]));
            }
            row_start = i as isize + 1;
        }
        self.row_bytes = (bytes.len() as isize - row_start) as usize;
        if self.row_bytes > max_line {
            return Err(self.violation_error(bytes));
        }
        Ok(())
    }

    /// The error for the current cell or row, over its limit; `before` is what this buffer
    /// holds of line 1 when the violation is on it (to name the column).
    fn violation_error(&mut self, before: &[u8]) -> io::Error {
        let csv = self.limits.csv_quotes;
        let max_cell = self.limits.max_cell_bytes.unwrap_or(usize::MAX);
        let msg = if self.cell_bytes > max_cell {
            if self.line == 1 {
                self.header.extend_from_slice(before);
            }
            format!(
                "{}: line {}, {}: a cell longer than {}",
                self.file,
                self.line,
                self.column_name(),
                size_text(max_cell as u64)
            )
        } else {
            format!(
                "{}: line {}: a {} longer than {} (no line break?)",
                self.file,
                self.line,
                if csv { "row" } else { "line" },
                size_text(self.limits.max_line_bytes as u64)
            )
        };
        self.fail(msg)
    }
}

impl<R: Read> Read for BoundedReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if let Some(v) = &self.violation {
            return Err(io::Error::new(io::ErrorKind::InvalidData, v.clone()));
        }
        let n = self.inner.read(buf)?;
        self.scan(&buf[..n])?;
        Ok(n)
    }
}

/// Checks the cells of one parsed CSV record against [`MAX_CELL_BYTES`]; `header` names the
/// columns.
///
/// # Errors
/// [`Malformed`] naming file, line and column.
pub fn check_cells(
    file: &str,
    line: u64,
    record: &csv::ByteRecord,
    header: &csv::ByteRecord,
) -> Result<(), Malformed> {
    match record.iter().position(|c| c.len() > MAX_CELL_BYTES) {
        None => Ok(()),
        Some(k) => {
            let name = String::from_utf8_lossy(header.get(k).unwrap_or_default()).into_owned();
            let column = if name.is_empty() {
                format!("column {}", k + 1)
            } else if name.chars().count() <= EXCERPT_CHARS {
                format!("column {name}")
            } else {
                format!("column {}", excerpt(&name))
            };
            Err(malformed!(
                "{file}: line {line}, {column}: a cell longer than {}",
                size_text(MAX_CELL_BYTES as u64)
            ))
        }
    }
}

/// The [`Malformed`] limit violation inside an I/O error made by a [`BoundedReader`], if it is one.
pub fn violation_in(e: &io::Error) -> Option<&Malformed> {
    e.get_ref()
        .and_then(|inner| inner.downcast_ref::<Malformed>())
}

/// Reads a whole text file through a [`BoundedReader`]; `what` names the kind of file in
/// messages (`robot description`, `data set`, …).
///
/// # Errors
/// [`Malformed`]: the file cannot be opened or read, breaks a limit, or is not UTF-8.
pub fn read_text(path: &Path, what: &str, limits: Limits) -> Result<String, Malformed> {
    let name = path.display().to_string();
    let file =
        std::fs::File::open(path).map_err(|e| malformed!("cannot read {what} {name}: {e}"))?;
    let mut reader = BoundedReader::new(file, &name, limits);
    let mut bytes = Vec::new();
    if let Err(e) = reader.read_to_end(&mut bytes) {
        return Err(match violation_in(&e) {
            Some(v) => v.clone(),
            None => malformed!("cannot read {what} {name}: {e}"),
        });
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        malformed!("{name}: line {line}: not UTF-8 text")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &[u8], limits: Limits) -> Result<Vec<u8>, Malformed> {
        let mut r = BoundedReader::new(text, "t.csv", limits);
        let mut out = Vec::new();
        // Small reads: the state must carry across buffer boundaries.
        let mut buf = [0u8; 3];
        loop {
            match r.read(&mut buf) {
                Ok(0) => return Ok(out),
                Ok(n) => out.extend_from_slice(&buf[..n]),
                Err(e) => return Err(violation_in(&e).cloned().expect("a limit violation")),
            }
        }
    }

    const SMALL: Limits = Limits {
        max_file_bytes: Some(100),
        max_line_bytes: 20,
        max_cell_bytes: Some(5),
        csv_quotes: true,
    };
    const ROWS_ONLY: Limits = Limits {
        max_cell_bytes: None,
        ..SMALL
    };

    #[test]
    fn within_the_limits_bytes_pass_unchanged() {
        let text = b"a,bb,ccc\n1,\"2,3\",4\n\"x\ny\",5,6\n";
        assert_eq!(read_all(text, SMALL).unwrap(), text);
    }

    #[test]
    fn a_long_cell_names_line_and_column() {
        let e = read_all(b"pose,mod\n1,123456\n", SMALL).unwrap_err();
        assert_eq!(e.0, "t.csv: line 2, column mod: a cell longer than 5 bytes");
        let e = read_all(b"a,bbbbbb\n", SMALL).unwrap_err();
        assert_eq!(e.0, "t.csv: line 1, column 2: a cell longer than 5 bytes");
        // Commas inside quotes do not end a cell.
        let e = read_all(b"a\n\"1,2,3\"\n", SMALL).unwrap_err();
        assert!(
            e.0.starts_with("t.csv: line 2, column a: a cell longer"),
            "{e}"
        );
    }

    #[test]
    fn a_long_row_or_file_stops_the_reading() {
        let e = read_all(b"a,b\n1,2,3,4,5,6,7,8,9,0,1\n", SMALL).unwrap_err();
        assert_eq!(
            e.0,
            "t.csv: line 2: a row longer than 20 bytes (no line break?)"
        );
        // A line break inside quotes continues the row (and counts a line).
        let e = read_all(b"a,b,c,d\n\"1\n2\",3,4,5,6,7,8,9,0,1,2\n", SMALL).unwrap_err();
        assert!(e.0.starts_with("t.csv: line 3: a row longer"), "{e}");
        let e = read_all(&[b'0'; 200], Limits::DESCRIPTION).unwrap();
        assert_eq!(e.len(), 200);
        let long = vec![b'0'; MAX_LINE_BYTES + 1];
        let e = read_all(&long, Limits::DESCRIPTION).unwrap_err();
        assert!(
            e.0.contains("line 1: a line longer than 65536 bytes (64 KiB)"),
            "{e}"
        );
        // Rows only (the batch reader's mode): the same row limits, quotes followed.
        let text = b"a,bbbbbb\n1,\"2\n3\"\n";
        assert_eq!(read_all(text, ROWS_ONLY).unwrap(), text);
        let e = read_all(b"a,b\n1,2,3,4,5,6,7,8,9,0,1\n", ROWS_ONLY).unwrap_err();
        assert_eq!(
            e.0,
            "t.csv: line 2: a row longer than 20 bytes (no line break?)"
        );
        let e = read_all(b"a,b,c,d\n\"1\n2\",3,4,5,6,7,8,9,0,1,2\n", ROWS_ONLY).unwrap_err();
        assert!(e.0.starts_with("t.csv: line 3: a row longer"), "{e}");
        let many = b"1,2\n".repeat(30);
        let e = read_all(&many, SMALL).unwrap_err();
        assert_eq!(
            e.0,
            "t.csv: larger than 100 bytes, the limit for this kind of file"
        );
    }

    #[test]
    fn excerpts_are_short_and_say_the_length() {
        assert_eq!(excerpt("1.5x"), "\"1.5x\"");
        let long = "9".repeat(1000);
        let e = excerpt(&long);
        assert_eq!(e, format!("\"{}\"… (1000 bytes)", "9".repeat(40)));
        assert_eq!(excerpt_n("αβγδ", 2), "\"αβ\"… (8 bytes)");
    }
}
