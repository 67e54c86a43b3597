//! The text plumbing every line-oriented reader shares: [`Lines`] (a
//! reader's lines one at a time, with 1-based numbers, a byte-order mark
//! removed), [`CsvTable`] (`#` comments, a header row, unquoted fields),
//! [`csv_number`], the [`Excerpt`] of file content a message may quote,
//! and the plausible [`TIME_RANGE`] of a field record.
//!
//! Used by the CTD and navigation readers here and by `ladcp-sadcp`'s CSV
//! reader.

use std::fmt;
use std::io::{self, BufRead};

use ladcp_units::UtcTime;

/// The times a field record of this project can carry (UTC, half-open):
/// from 1980-01-01 (before GPS and the ADCPs read here) to 2100-01-01.
/// A time outside is a damaged field, however it parsed.
pub const TIME_RANGE: (UtcTime, UtcTime) = (UtcTime(315_532_800.0), UtcTime(4_102_444_800.0));

/// Whether `t` lies in [`TIME_RANGE`].
pub fn time_plausible(t: UtcTime) -> bool {
    t.0 >= TIME_RANGE.0.0 && t.0 < TIME_RANGE.1.0
}

/// The longest excerpt of file content a diagnostic quotes, characters.
pub const EXCERPT_CHARS: usize = 48;

/// File content quoted in a message: control characters escaped (`\u{1b}`,
/// `\n`), bytes that are not UTF-8 already replaced by the lossy decoding
/// (U+FFFD), and at most [`EXCERPT_CHARS`] characters (then `...`), so
/// that no diagnostic prints raw binary or terminal control bytes.
pub struct Excerpt<'a>(pub &'a str);

impl fmt::Display for Excerpt<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, c) in self.0.chars().enumerate() {
            if i == EXCERPT_CHARS {
                return f.write_str("...");
            }
            if c.is_control() {
                write!(f, "{}", c.escape_default())?;
            } else {
                write!(f, "{c}")?;
            }
        }
        Ok(())
    }
}

/// [`Excerpt`] of bytes, decoded lossily.
pub fn excerpt(bytes: &[u8]) -> String {
    Excerpt(&String::from_utf8_lossy(bytes)).to_string()
}

/// The lines of a reader, read one at a time into one buffer, with their
/// 1-based numbers: split at `\n`, a final `\r` removed, exactly as
/// `bytes.split(|&b| b == b'\n')` splits the whole input (so an input
/// ending in `\n` has a last, empty line). Lines looked at ahead of time
/// ([`Lines::peek`]) are kept until they are read. A UTF-8 byte-order mark
/// at the start of the input is removed.
pub struct Lines<R> {
    reader: R,
    line: Vec<u8>,
    ahead: std::collections::VecDeque<Vec<u8>>,
    number: usize,
    /// Whether a line may follow (the last one read ended in `\n`).
    more: bool,
    /// Whether no line has been read yet (a UTF-8 byte-order mark before
    /// the first is removed).
    first: bool,
    /// Whether the last line read from the reader was the empty rest after
    /// a final `\n` (or of an empty input), which a text editor does not
    /// count as a line.
    empty_tail: bool,
}

impl<R: BufRead> Lines<R> {
    /// Lines of `reader`, none read yet.
    pub fn new(reader: R) -> Self {
        Lines {
            reader,
            line: Vec::new(),
            ahead: Default::default(),
            number: 0,
            more: true,
            first: true,
            empty_tail: false,
        }
    }

    /// Read the next line from the reader into `out`; `false` at the end.
    fn read_raw(&mut self, out: &mut Vec<u8>) -> io::Result<bool> {
        out.clear();
        if !self.more {
            return Ok(false);
        }
        self.empty_tail = self.reader.read_until(b'\n', out)? == 0;
        if out.last() == Some(&b'\n') {
            out.pop();
        } else {
            self.more = false;
        }
        if out.last() == Some(&b'\r') {
            out.pop();
        }
        if std::mem::take(&mut self.first) && out.starts_with(b"\xEF\xBB\xBF") {
            out.drain(..3);
        }
        Ok(true)
    }

    /// The next line and its number, `None` after the last.
    pub fn next_line(&mut self) -> io::Result<Option<(usize, &[u8])>> {
        if let Some(l) = self.ahead.pop_front() {
            self.line = l;
        } else {
            let mut line = std::mem::take(&mut self.line);
            let got = self.read_raw(&mut line);
            self.line = line;
            if !got? {
                return Ok(None);
            }
        }
        self.number += 1;
        Ok(Some((self.number, &self.line)))
    }

    /// How many lines have been read, as a text editor counts them: the
    /// empty rest after a final `\n` is not a line (lines looked at ahead
    /// are not counted).
    pub fn count(&self) -> usize {
        let tail = self.empty_tail && !self.more && self.ahead.is_empty();
        self.number - usize::from(tail && self.number > 0)
    }

    /// The first line still to be read that `skip` does not skip, without
    /// reading it (nor the skipped ones).
    pub fn peek(&mut self, skip: impl Fn(&[u8]) -> bool) -> io::Result<Option<&[u8]>> {
        let mut k = 0;
        loop {
            if k == self.ahead.len() {
                let mut line = Vec::new();
                if !self.read_raw(&mut line)? {
                    return Ok(None);
                }
                self.ahead.push_back(line);
            }
            if !skip(&self.ahead[k]) {
                break;
            }
            k += 1;
        }
        Ok(self.ahead.get(k).map(Vec::as_slice))
    }
}

/// Bytes decoded as UTF-8, bad bytes replaced by U+FFFD.
pub fn lossy(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A CSV table with `#` comment lines before its header row, read row by
/// row. Fields are not quoted (the tables are numbers and times: a stray
/// `"` must not join rows); a pair of quotes around a whole field is
/// removed, and fields are trimmed.
pub struct CsvTable<R> {
    lines: Lines<R>,
    /// 1-based line number of the header row (0 when there is none).
    pub header_line: usize,
    /// Column names.
    pub columns: Vec<String>,
}

/// Why the header row of a CSV table cannot be read.
#[derive(Debug)]
pub enum CsvHeaderError {
    /// The reader failed.
    Io(io::Error),
    /// The header row (this 1-based line) is not UTF-8.
    NotUtf8(usize),
}

/// One field: trimmed, a pair of quotes around it removed, decoded.
fn csv_field(f: &[u8]) -> Result<String, String> {
    let f = f.trim_ascii();
    let f = f
        .strip_prefix(b"\"")
        .and_then(|f| f.strip_suffix(b"\""))
        .unwrap_or(f);
    match std::str::from_utf8(f) {
        Ok(f) => Ok(f.trim().to_string()),
        Err(_) => Err(lossy(f)),
    }
}

impl<R: BufRead> CsvTable<R> {
    /// Skip blank and `#` lines and read the header row.
    pub fn new(mut lines: Lines<R>) -> Result<Self, CsvHeaderError> {
        let (mut header_line, mut columns) = (0, Vec::new());
        while let Some((no, line)) = lines.next_line().map_err(CsvHeaderError::Io)? {
            let t = line.trim_ascii();
            if t.is_empty() || t.starts_with(b"#") {
                continue;
            }
            header_line = no;
            columns = line
                .split(|&b| b == b',')
                .map(csv_field)
                .collect::<Result<_, _>>()
                .map_err(|_| CsvHeaderError::NotUtf8(no))?;
            break;
        }
        Ok(CsvTable {
            lines,
            header_line,
            columns,
        })
    }

    /// The next data row into `fields` (a bad byte spoils its field only:
    /// decoded lossily, it no longer parses and the row is reported);
    /// returns its 1-based line number, `None` after the last row.
    pub fn next_row(&mut self, fields: &mut Vec<String>) -> io::Result<Option<usize>> {
        let Some((no, line)) = self.lines.next_line()? else {
            return Ok(None);
        };
        fields.clear();
        fields.extend(
            line.split(|&b| b == b',')
                .map(|f| csv_field(f).unwrap_or_else(|lossy| lossy)),
        );
        Ok(Some(no))
    }

    /// How many lines have been read so far ([`Lines::count`]).
    pub fn lines_read(&self) -> usize {
        self.lines.count()
    }

    /// Index of a column by exact name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

/// A CSV number: `None` when missing (empty or `NaN`), `Some(Err)` when bad.
pub fn csv_number(text: &str) -> Option<Result<f64, ()>> {
    if text.is_empty() || text.eq_ignore_ascii_case("nan") {
        return None;
    }
    Some(text.parse::<f64>().map_err(|_| ()).and_then(
        |v| {
            if v.is_finite() { Ok(v) } else { Err(()) }
        },
    ))
}

#[cfg(test)]
pub(crate) mod tests {
    use std::io::{BufReader, Read};

    use super::*;

    /// A reader handing out at most `n` bytes per call: line breaks fall
    /// across reads.
    pub(crate) struct Trickle<'a>(pub &'a [u8], pub usize);

    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            let n = self.1.min(buf.len()).min(self.0.len());
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    /// The line reader splits exactly as `split(b'\n')` with a final `\r`
    /// removed, and a look ahead loses nothing.
    #[test]
    fn lines_split_like_the_whole_buffer() {
        for text in [
            &b""[..],
            b"\n",
            b"a",
            b"a\r\nb\n",
            b"a\r\n\r\n\n  \nb\rc\r",
            b"\xff\xfe\n#x\n",
        ] {
            let want: Vec<&[u8]> = text
                .split(|&b| b == b'\n')
                .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
                .collect();
            let mut lines = Lines::new(BufReader::with_capacity(2, Trickle(text, 1)));
            let peeked = lines.peek(|l| l.trim_ascii().is_empty()).unwrap();
            let first_full = want.iter().find(|l| !l.trim_ascii().is_empty());
            assert_eq!(peeked, first_full.copied());
            let mut got = Vec::new();
            while let Some((no, l)) = lines.next_line().unwrap() {
                assert_eq!(no, got.len() + 1);
                got.push(l.to_vec());
            }
            assert_eq!(got, want, "{:?}", String::from_utf8_lossy(text));
        }
    }

    /// A text editor's line count: the empty rest after a final line break
    /// is no line, an unterminated last line is one.
    #[test]
    fn count_is_the_editors_line_count() {
        for (text, want) in [
            (&b""[..], 0),
            (&b"\n"[..], 1),
            (&b"a"[..], 1),
            (&b"a\n"[..], 1),
            (&b"# only\n\n"[..], 2),
            (&b"a\r\nb"[..], 2),
        ] {
            let mut lines = Lines::new(text);
            while lines.next_line().unwrap().is_some() {}
            assert_eq!(lines.count(), want, "{:?}", String::from_utf8_lossy(text));
        }
    }
}
