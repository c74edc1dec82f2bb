//! The records of a batch CSV, split exactly as the csv crate splits them, but faster on the
//! plain files that batches are.
//!
//! The csv crate runs every byte through csv-core's state machine (about 14 instructions per
//! byte). A batch file written by a program has no quotes and no carriage returns: its records
//! are its lines and its fields are separated by commas, which `memchr` finds many bytes at a
//! time. [`Records`] splits such input itself and hands everything else to csv-core — from the
//! first record at or after a `"` or `\r` seen in the input (or from the start, for a file that
//! begins with the byte 0xEF, a possible UTF-8 byte-order mark), to the end of the file. Both
//! paths give the records, fields and line numbers of `csv::Reader` with its default settings:
//! empty lines are skipped, and a record's line is the csv crate's [`csv::Position::line`]
//! (1 + the line breaks before the record's read started, so the first of any empty lines
//! before it). The tests compare the two on random input.

use std::io::{self, Read};

/// Bytes asked of the source at a time.
const READ_BYTES: usize = 64 * 1024;

/// A reader of CSV records (see the [module docs](self)).
pub struct Records<R> {
    src: R,
    /// Bytes asked of the source at a time.
    read_bytes: usize,
    buf: Vec<u8>,
    /// Unread bytes are `buf[start..end]`.
    start: usize,
    end: usize,
    eof: bool,
    /// 1 + the line breaks consumed on the fast path (csv-core counts its own from there).
    next_line: u64,
    /// Set once the input holds a byte the fast path does not handle.
    special_seen: bool,
    /// csv-core, once it has taken over, and the line it started at.
    core: Option<(csv_core::Reader, u64)>,
    /// The current record from csv-core: its fields one after another, and where each ends.
    fields: Vec<u8>,
    /// Where each field of the current record ends: in `fields`, or, for a line split on the
    /// fast path, in the line (then the next field starts one byte later, after the comma).
    ends: Vec<usize>,
    /// The current record is the line at `buf[line_at..]`, split on the fast path (its fields
    /// are read where they are, not copied).
    line_at: Option<usize>,
    record_line: u64,
}

impl<R: Read> Records<R> {
    /// Reads from `src`.
    pub fn new(src: R) -> Self {
        Self::with_read_bytes(src, READ_BYTES)
    }

    /// Reads from `src`, asking it for `read_bytes` at a time (tests make it small to put
    /// buffer boundaries everywhere).
    fn with_read_bytes(src: R, read_bytes: usize) -> Self {
        Records {
            src,
            read_bytes,
            buf: Vec::new(),
            start: 0,
            end: 0,
            eof: false,
            next_line: 1,
            special_seen: false,
            core: None,
            fields: Vec::with_capacity(256),
            ends: Vec::with_capacity(32),
            line_at: None,
            record_line: 1,
        }
    }

    /// Field `i` of the current record.
    pub fn get(&self, i: usize) -> Option<&[u8]> {
        let end = *self.ends.get(i)?;
        match self.line_at {
            Some(at) => {
                let start = if i == 0 { 0 } else { self.ends[i - 1] + 1 };
                Some(&self.buf[at + start..at + end])
            }
            None => {
                let start = if i == 0 { 0 } else { self.ends[i - 1] };
                Some(&self.fields[start..end])
            }
        }
    }

    /// Number of fields of the current record.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Whether the current record has no fields (only before the first record).
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// The fields of the current record.
    pub fn iter(&self) -> impl Iterator<Item = &[u8]> {
        (0..self.len()).filter_map(|i| self.get(i))
    }

    /// The line of the current record, as `csv::Position::line` has it.
    pub fn line(&self) -> u64 {
        self.record_line
    }

    /// Moves the unread bytes to the front and reads more; sets `eof` when the source has
    /// nothing more.
    fn fill(&mut self) -> io::Result<()> {
        self.buf.copy_within(self.start..self.end, 0);
        self.end -= self.start;
        self.start = 0;
        let want = self.end + self.read_bytes;
        if self.buf.len() < want {
            self.buf.resize(want, 0);
        }
        let n = loop {
            match self.src.read(&mut self.buf[self.end..want]) {
                Ok(n) => break n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            }
        };
        let new = &self.buf[self.end..self.end + n];
        if memchr::memchr2(b'"', b'\r', new).is_some() {
            self.special_seen = true;
        }
        self.end += n;
        self.eof = n == 0;
        Ok(())
    }

    /// Reads the next record; `false` at the end of the input.
    ///
    /// # Errors
    /// The source's I/O errors.
    pub fn next_record(&mut self) -> io::Result<bool> {
        self.fields.clear();
        self.ends.clear();
        self.line_at = None;
        if self.core.is_none() {
            self.record_line = self.next_line;
            loop {
                let at_file_start = self.next_line == 1;
                if self.special_seen
                    || (at_file_start && self.buf[self.start..self.end].first() == Some(&0xEF))
                {
                    // csv-core strips a byte-order mark only when its first input holds the
                    // three bytes and at least one more (three alone would read as the end).
                    while at_file_start && !self.eof && self.end - self.start < 4 {
                        self.fill()?;
                    }
                    break;
                }
                let at = self.start;
                let unread = &self.buf[self.start..self.end];
                let line = match memchr::memchr(b'\n', unread) {
                    Some(k) => {
                        self.start += k + 1;
                        self.next_line += 1;
                        &unread[..k]
                    }
                    None if self.eof => {
                        self.start = self.end;
                        unread
                    }
                    None => {
                        self.fill()?;
                        continue;
                    }
                };
                if line.is_empty() {
                    if self.eof && self.start == self.end {
                        return Ok(false);
                    }
                    continue;
                }
                // The line stays in `buf` until the next call (only `fill` moves bytes).
                self.ends.extend(memchr::memchr_iter(b',', line));
                self.ends.push(line.len());
                self.line_at = Some(at);
                return Ok(true);
            }
            let mut core = csv_core::Reader::new();
            if self.next_line > 1 {
                // Past the start of the file: no byte-order mark to strip any more.
                let _ = core.read_record(b"\n", &mut [], &mut []);
            }
            core.set_line(1);
            self.core = Some((core, self.next_line));
        } else if let Some((core, base)) = &self.core {
            self.record_line = base + core.line() - 1;
        }
        self.next_record_by_core()
    }

    /// [`Records::next_record`] through csv-core, as the csv crate drives it.
    fn next_record_by_core(&mut self) -> io::Result<bool> {
        use csv_core::ReadRecordResult::*;
        let (mut out, mut nend) = (0, 0);
        self.fields.resize(self.fields.capacity().max(256), 0);
        self.ends.resize(self.ends.capacity().max(32), 0);
        loop {
            if self.start == self.end && !self.eof {
                self.fill()?;
            }
            let Some((core, _)) = self.core.as_mut() else {
                return Ok(false);
            };
            let input = &self.buf[self.start..self.end];
            let (res, nin, nout, ne) =
                core.read_record(input, &mut self.fields[out..], &mut self.ends[nend..]);
            self.start += nin;
            out += nout;
            nend += ne;
            match res {
                InputEmpty => {}
                OutputFull => {
                    let n = self.fields.len() * 2;
                    self.fields.resize(n, 0);
                }
                OutputEndsFull => {
                    let n = self.ends.len() * 2;
                    self.ends.resize(n, 0);
                }
                Record => {
                    self.fields.truncate(out);
                    self.ends.truncate(nend);
                    return Ok(true);
                }
                End => {
                    self.fields.clear();
                    self.ends.clear();
                    return Ok(false);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every record of `text` as (line, fields), read by the csv crate.
    fn by_csv(text: &[u8]) -> Vec<(u64, Vec<Vec<u8>>)> {
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(text);
        let mut out = Vec::new();
        let mut rec = csv::ByteRecord::new();
        while rdr.read_byte_record(&mut rec).unwrap() {
            let line = rec.position().map_or(0, |p| p.line());
            out.push((line, rec.iter().map(<[u8]>::to_vec).collect()));
        }
        out
    }

    fn by_records(text: &[u8], read_bytes: usize) -> Vec<(u64, Vec<Vec<u8>>)> {
        let mut r = Records::with_read_bytes(text, read_bytes);
        let mut out = Vec::new();
        while r.next_record().unwrap() {
            out.push((r.line(), r.iter().map(<[u8]>::to_vec).collect()));
        }
        out
    }

    #[test]
    fn plain_quoted_and_crlf_files_split_as_the_csv_crate_splits_them() {
        for text in [
            &b""[..],
            b"\n",
            b"a",
            b"a,b\n1,2\n",
            b"a,b\n\n\n1,2\n\n3,\n,\n",
            b"a,b\r\n1,2\r\n",
            b"a,b\n1,2\n\"x,\ny\",3\n4,5",
            b"\xef\xbb\xbfa,b\n1,2\n",
            b"a,b\n\xef\xbb\xbf1,2\n\"q\"\n",
            b"a,b\n1,2\n3,4\r5,6\n",
            b" a , b \n 1 , 2 ",
        ] {
            for read_bytes in [1, 2, 3, 5, 64 * 1024] {
                assert_eq!(
                    by_records(text, read_bytes),
                    by_csv(text),
                    "{:?} in reads of {read_bytes}",
                    String::from_utf8_lossy(text)
                );
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1500))]

        #[test]
        fn random_input_splits_as_the_csv_crate_splits_it(
            text in proptest::collection::vec(
                prop_oneof![
                    8 => Just(b'1'), 2 => Just(b'a'), 6 => Just(b','), 4 => Just(b'\n'),
                    1 => Just(b'"'), 1 => Just(b'\r'), 1 => Just(b' '), 1 => Just(0xEF),
                    1 => Just(0xBB), 1 => Just(0xBF),
                ],
                0..80,
            ),
            read_bytes in 1usize..9,
        ) {
            prop_assert_eq!(by_records(&text, read_bytes), by_csv(&text));
        }
    }
}
