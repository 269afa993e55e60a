//! Text files read line by line, each line bounded and checked to be UTF-8, and errors that name
//! the file and line: what the fit's session files and the signals' recordings are read through.

/// The longest line of a recorded-session file (a CSV row, a JSON line, a session-log record).
pub const MAX_LINE_BYTES: usize = uee_embodiment::MAX_RECORD_BYTES;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {why}", if *line == 0 { origin.clone() } else { format!("{origin}:{line}") })]
pub struct DataError {
    pub origin: String,
    /// 1-based; 0 for the file as a whole.
    pub line: usize,
    pub why: String,
}

/// One line of a file: its number (1-based), its text without the newline, and whether a
/// newline ended it (only the last may lack one).
pub(crate) struct SourceLine {
    pub number: usize,
    pub text: String,
    pub ended: bool,
}

/// The lines of a text.
pub(crate) fn text_lines(text: &str) -> impl Iterator<Item = Result<SourceLine, DataError>> + '_ {
    text.split_inclusive('\n').enumerate().map(|(i, raw)| {
        Ok(SourceLine {
            number: i + 1,
            text: raw.trim_end_matches(['\n', '\r']).to_string(),
            ended: raw.ends_with('\n'),
        })
    })
}

/// The lines a reader gives, each bounded by [`MAX_LINE_BYTES`] and checked to be UTF-8 (a
/// longer line, `/dev/zero`, is an error naming it, read no further); `progress` is told the bytes
/// read so far.
pub(crate) fn reader_lines<'a>(
    mut reader: impl std::io::BufRead + 'a,
    origin: &'a str,
    mut progress: impl FnMut(u64) + 'a,
) -> impl Iterator<Item = Result<SourceLine, DataError>> + 'a {
    use std::io::{BufRead, Read};
    let (mut number, mut read, mut done) = (0usize, 0u64, false);
    std::iter::from_fn(move || {
        if done {
            return None;
        }
        let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
        let mut bytes = Vec::new();
        let n = match (&mut reader).take(MAX_LINE_BYTES as u64 + 1).read_until(b'\n', &mut bytes) {
            Ok(n) => n,
            Err(e) => {
                done = true;
                return Some(Err(err(0, format!("cannot read: {e}"))));
            }
        };
        if n == 0 {
            return None;
        }
        number += 1;
        read += n as u64;
        progress(read);
        let ended = bytes.last() == Some(&b'\n');
        if bytes.len() > MAX_LINE_BYTES && !ended {
            done = true;
            return Some(Err(err(number, format!("a line longer than {MAX_LINE_BYTES} bytes; not a session file"))));
        }
        let Ok(text) = String::from_utf8(bytes) else {
            done = true;
            return Some(Err(err(number, "not UTF-8 text".into())));
        };
        Some(Ok(SourceLine { number, text: text.trim_end_matches(['\n', '\r']).to_string(), ended }))
    })
}

/// Lines as the bytes a CSV reader takes; the first error of the lines is kept for the caller.
pub(crate) struct LinesRead<I> {
    pub lines: I,
    pub pending: Vec<u8>,
    pub at: usize,
    pub failed: std::rc::Rc<std::cell::RefCell<Option<DataError>>>,
}

impl<I: Iterator<Item = Result<SourceLine, DataError>>> std::io::Read for LinesRead<I> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        while self.at == self.pending.len() {
            match self.lines.next() {
                None => return Ok(0),
                Some(Err(e)) => {
                    *self.failed.borrow_mut() = Some(e);
                    return Err(std::io::Error::other("the file's lines"));
                }
                Some(Ok(line)) => {
                    self.pending = line.text.into_bytes();
                    self.pending.push(b'\n');
                    self.at = 0;
                }
            }
        }
        let n = buf.len().min(self.pending.len() - self.at);
        buf[..n].copy_from_slice(&self.pending[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

/// A reader's bytes passed through as they are, refused from the first line longer than
/// [`MAX_LINE_BYTES`] (a file of one 1 GB line, `/dev/zero`): for a CSV reader over a big file,
/// without a copy per line. The error, naming the line, is kept in `failed` for the caller.
pub(crate) struct Bounded<R> {
    pub inner: R,
    pub origin: String,
    pub since_newline: usize,
    pub line: usize,
    pub failed: std::rc::Rc<std::cell::RefCell<Option<DataError>>>,
}

impl<R: std::io::Read> Bounded<R> {
    pub fn new(inner: R, origin: &str, failed: std::rc::Rc<std::cell::RefCell<Option<DataError>>>) -> Self {
        Self { inner, origin: origin.to_string(), since_newline: 0, line: 1, failed }
    }
}

impl<R: std::io::Read> std::io::Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf).map_err(|e| {
            *self.failed.borrow_mut() =
                Some(DataError { origin: self.origin.clone(), line: 0, why: format!("cannot read: {e}") });
            e
        })?;
        for &b in &buf[..n] {
            if b == b'\n' {
                self.line += 1;
                self.since_newline = 0;
            } else {
                self.since_newline += 1;
                if self.since_newline > MAX_LINE_BYTES {
                    *self.failed.borrow_mut() = Some(DataError {
                        origin: self.origin.clone(),
                        line: self.line,
                        why: format!("a line longer than {MAX_LINE_BYTES} bytes; not a recording"),
                    });
                    return Err(std::io::Error::other("a line too long"));
                }
            }
        }
        Ok(n)
    }
}
