//! Reading a recorded trace from CSV text (the library does no IO: the caller passes the text).
//!
//! Format: a header row, then one row per sample. The time column is named `time` or `t`; the
//! other wanted columns are found by signal name or one of its aliases; extra columns are
//! ignored (not even parsed). Cells are separated by `,`; whitespace around a cell is ignored,
//! and a header cell may be wrapped in double quotes. A UTF-8 byte-order mark, CRLF line ends
//! and blank lines (anywhere, including trailing ones) are accepted. Every number must be
//! finite, and times must increase strictly.

use serde::Serialize;

/// Where something is in the CSV text.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct CsvLocation {
    /// 1-based line number (blank lines count).
    pub line: usize,
    /// 1-based CSV column (field) number in that line.
    pub column: usize,
    /// Byte offset of the start of the cell (or other element) in the CSV text.
    pub start: usize,
    /// Byte offset one past its end (`start == end` for a missing cell, placed at line end).
    pub end: usize,
}

/// A malformed trace. Each variant carries everything a diagnostic needs: where (line,
/// column, byte range), the offending text and what was expected.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "error", rename_all = "snake_case")]
pub enum TraceError {
    /// The text has no header row (empty, or only blank lines and a byte-order mark).
    Empty,
    /// The header has no column named `time` or `t`.
    MissingTimeColumn {
        /// The whole header line (`column` is 1).
        header: CsvLocation,
        /// The header's column names.
        columns: Vec<String>,
    },
    /// More than one header column could be the time column (`time` and `t`, or a repeat).
    AmbiguousTimeColumn {
        /// The first candidate.
        first: CsvLocation,
        /// Another candidate.
        second: CsvLocation,
    },
    /// No header column is named after a wanted signal or any of its aliases.
    MissingSignal {
        /// The signal's name.
        signal: String,
        /// The aliases that were also accepted.
        aliases: Vec<String>,
        /// The whole header line (`column` is 1).
        header: CsvLocation,
        /// The header's column names.
        columns: Vec<String>,
    },
    /// Two header columns have the name chosen for a signal.
    DuplicateColumn {
        /// The repeated name.
        name: String,
        /// The first column with it.
        first: CsvLocation,
        /// The second column with it.
        second: CsvLocation,
    },
    /// The header is followed by no data row.
    NoSamples {
        /// The header line (`column` is 1).
        header: CsvLocation,
    },
    /// A data row has a different number of cells from the header.
    WrongCellCount {
        /// For too few cells: an empty range at the end of the line, `column` the first missing
        /// column; for too many: the first extra cell.
        location: CsvLocation,
        /// The header's number of cells.
        expected: usize,
        /// The row's number of cells.
        found: usize,
    },
    /// A cell that should hold a number is empty.
    EmptyCell {
        /// The cell.
        location: CsvLocation,
        /// The column's header name.
        column_name: String,
    },
    /// A cell that should hold a number does not parse as a decimal floating-point number.
    NotANumber {
        /// The cell (trimmed).
        location: CsvLocation,
        /// The cell's text (trimmed).
        text: String,
        /// The column's header name.
        column_name: String,
    },
    /// A cell holds NaN or an infinity (written, or a literal that overflows `f64`).
    NonFinite {
        /// The cell (trimmed).
        location: CsvLocation,
        /// The cell's text (trimmed).
        text: String,
        /// The column's header name.
        column_name: String,
    },
    /// The trace is not UTF-8 text ([`parse_trace_bytes`] only).
    NotText {
        /// The byte offset of the first byte that is not part of a UTF-8 character.
        offset: usize,
    },
    /// A time is not greater than the previous row's.
    TimeNotIncreasing {
        /// The time cell (trimmed).
        location: CsvLocation,
        /// The cell's text.
        text: String,
        /// Its value.
        value: f64,
        /// The previous row's time.
        previous: f64,
        /// The previous row's line.
        previous_line: usize,
    },
}

/// The columns of a parsed trace.
///
/// Invariant: `times` is non-empty, finite and strictly increasing; `columns[i]` (the signal
/// `wanted[i]` of [`parse_trace`]) has `times.len()` finite entries.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceColumns {
    /// Sample times, in seconds.
    pub times: Vec<f64>,
    /// One column per wanted signal, in the order asked for.
    pub columns: Vec<Vec<f64>>,
    /// The header name each wanted signal was found under (its name or an alias).
    pub headers: Vec<String>,
}

impl TraceColumns {
    /// The columns as slices, for a [`super::TraceView`].
    pub fn column_slices(&self) -> Vec<&[f64]> {
        self.columns.iter().map(Vec::as_slice).collect()
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always `false` (a trace has at least one sample); here for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
}

/// One cell of a line: its trimmed text's byte range in the CSV text.
#[derive(Clone, Copy, Debug)]
struct Cell {
    start: usize,
    end: usize,
}

/// Splits the line `text[start..end]` into trimmed cells.
fn split_cells(text: &str, start: usize, end: usize, cells: &mut Vec<Cell>) {
    cells.clear();
    let mut cell_start = start;
    let line = &text[start..end];
    for (i, byte) in line.bytes().enumerate() {
        if byte == b',' {
            cells.push(trimmed(text, cell_start, start + i));
            cell_start = start + i + 1;
        }
    }
    cells.push(trimmed(text, cell_start, end));
}

fn trimmed(text: &str, start: usize, end: usize) -> Cell {
    let raw = &text[start..end];
    let leading = raw.len() - raw.trim_start().len();
    let trailing = raw.len() - raw.trim_end().len();
    if leading == raw.len() {
        return Cell { start, end: start };
    }
    Cell { start: start + leading, end: end - trailing }
}

/// The lines of `text` after `offset`: `(1-based line number, start, end)` with the `\n` and
/// a trailing `\r` excluded.
fn lines(text: &str, offset: usize) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
    let bytes = text.as_bytes();
    let mut position = offset;
    let mut number = 0;
    std::iter::from_fn(move || {
        if position >= bytes.len() {
            return None;
        }
        let start = position;
        let end = match bytes[start..].iter().position(|&b| b == b'\n') {
            Some(i) => start + i,
            None => bytes.len(),
        };
        position = end + 1;
        number += 1;
        let content_end = if end > start && bytes[end - 1] == b'\r' { end - 1 } else { end };
        Some((number, start, content_end))
    })
}

fn is_blank(text: &str, start: usize, end: usize) -> bool {
    text[start..end].trim().is_empty()
}

/// The header row's names and the columns chosen from it.
struct Header<'a> {
    names: Vec<&'a str>,
    header_location: CsvLocation,
    time_column: usize,
    signal_columns: Vec<usize>,
    headers: Vec<String>,
}

/// Reads the header row `csv[header_start..header_end]` (line `header_line`) and picks the time
/// column and the wanted signals' columns.
fn read_header<'a>(
    csv: &'a str,
    header_line: usize,
    header_start: usize,
    header_end: usize,
    wanted: &[(&str, &[&str])],
) -> Result<Header<'a>, TraceError> {
    let mut cells = Vec::new();
    split_cells(csv, header_start, header_end, &mut cells);
    let names: Vec<&str> = cells.iter().map(|c| unquote(&csv[c.start..c.end])).collect();
    let header_location = CsvLocation { line: header_line, column: 1, start: header_start, end: header_end };
    let cell_location =
        |column: usize| CsvLocation { line: header_line, column: column + 1, start: cells[column].start, end: cells[column].end };

    let time_candidates: Vec<usize> = (0..names.len()).filter(|&i| names[i] == "time" || names[i] == "t").collect();
    let time_column = match time_candidates[..] {
        [] => {
            return Err(TraceError::MissingTimeColumn { header: header_location, columns: names.iter().map(|s| s.to_string()).collect() })
        }
        [only] => only,
        [first, second, ..] => return Err(TraceError::AmbiguousTimeColumn { first: cell_location(first), second: cell_location(second) }),
    };

    let mut signal_columns = Vec::with_capacity(wanted.len());
    let mut headers = Vec::with_capacity(wanted.len());
    for &(signal, aliases) in wanted {
        let chosen = std::iter::once(signal).chain(aliases.iter().copied()).find(|candidate| names.contains(candidate));
        let Some(chosen) = chosen else {
            return Err(TraceError::MissingSignal {
                signal: signal.to_string(),
                aliases: aliases.iter().map(|s| s.to_string()).collect(),
                header: header_location,
                columns: names.iter().map(|s| s.to_string()).collect(),
            });
        };
        let mut matching = (0..names.len()).filter(|&i| names[i] == chosen);
        let first = matching.next().unwrap_or(0);
        if let Some(second) = matching.next() {
            return Err(TraceError::DuplicateColumn {
                name: chosen.to_string(),
                first: cell_location(first),
                second: cell_location(second),
            });
        }
        signal_columns.push(first);
        headers.push(chosen.to_string());
    }

    Ok(Header { names, header_location, time_column, signal_columns, headers })
}

/// Parses a trace, picking the time column and one column per wanted signal.
///
/// `wanted[i] = (name, aliases)`: the column named `name`, or else the first alias (in the
/// given order) that names a column; the result's `columns[i]` is that column. An alias lets a
/// simulation trace's `y0, y1, y2` stand for `x, y, z`.
pub fn parse_trace(csv: &str, wanted: &[(&str, &[&str])]) -> Result<TraceColumns, TraceError> {
    let offset = if csv.starts_with('\u{feff}') { '\u{feff}'.len_utf8() } else { 0 };
    let mut lines = lines(csv, offset).filter(|&(_, start, end)| !is_blank(csv, start, end));
    let (header_line, header_start, header_end) = lines.next().ok_or(TraceError::Empty)?;
    let Header { names, header_location, time_column, signal_columns, headers } =
        read_header(csv, header_line, header_start, header_end, wanted)?;

    let width = names.len();
    let mut times = Vec::new();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); wanted.len()];
    let mut previous_line = header_line;
    let mut row = Vec::with_capacity(width);
    for (line, start, end) in lines {
        split_cells(csv, start, end, &mut row);
        if row.len() != width {
            let location = if row.len() < width {
                CsvLocation { line, column: row.len() + 1, start: end, end }
            } else {
                let extra = row[width];
                CsvLocation { line, column: width + 1, start: extra.start, end: extra.end }
            };
            return Err(TraceError::WrongCellCount { location, expected: width, found: row.len() });
        }
        let number = |column: usize| cell_number(csv, row[column], line, column, names[column]);
        let time = number(time_column)?;
        if let Some(&previous) = times.last() {
            if time <= previous {
                let cell = row[time_column];
                return Err(TraceError::TimeNotIncreasing {
                    location: CsvLocation { line, column: time_column + 1, start: cell.start, end: cell.end },
                    text: csv[cell.start..cell.end].to_string(),
                    value: time,
                    previous,
                    previous_line,
                });
            }
        }
        times.push(time);
        for (values, &column) in columns.iter_mut().zip(&signal_columns) {
            values.push(number(column)?);
        }
        previous_line = line;
    }
    if times.is_empty() {
        return Err(TraceError::NoSamples { header: header_location });
    }
    Ok(TraceColumns { times, columns, headers })
}

/// The number in `cell` (column `column`, 0-based, named `name`, on line `line`) of `csv`.
fn cell_number(csv: &str, cell: Cell, line: usize, column: usize, name: &str) -> Result<f64, TraceError> {
    let location = CsvLocation { line, column: column + 1, start: cell.start, end: cell.end };
    let text = &csv[cell.start..cell.end];
    if text.is_empty() {
        return Err(TraceError::EmptyCell { location, column_name: name.to_string() });
    }
    match text.parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        Ok(_) => Err(TraceError::NonFinite { location, text: text.to_string(), column_name: name.to_string() }),
        Err(_) => Err(TraceError::NotANumber { location, text: text.to_string(), column_name: name.to_string() }),
    }
}

/// A trace read one line at a time, as the lines arrive (`ergc monitor --follow`): the same
/// format, rules and errors as [`parse_trace`], except that each error's byte range is relative
/// to the start of the line it is on (a stream has no whole text to point into).
#[derive(Clone, Debug)]
pub struct RowReader {
    names: Vec<String>,
    time_column: usize,
    signal_columns: Vec<usize>,
    /// The header name each wanted signal was found under.
    pub headers: Vec<String>,
    previous: Option<(f64, usize)>,
    cells: Vec<Cell>,
    values: Vec<f64>,
}

impl RowReader {
    /// The reader of a trace whose header row is `header` (line number `line`, a byte-order
    /// mark and a trailing `\r` allowed), picking columns as [`parse_trace`] does.
    pub fn new(header: &str, line: usize, wanted: &[(&str, &[&str])]) -> Result<RowReader, TraceError> {
        let header = header.strip_prefix('\u{feff}').unwrap_or(header);
        let header = header.strip_suffix('\r').unwrap_or(header);
        if header.trim().is_empty() {
            return Err(TraceError::Empty);
        }
        let h = read_header(header, line, 0, header.len(), wanted)?;
        Ok(RowReader {
            names: h.names.iter().map(|n| n.to_string()).collect(),
            time_column: h.time_column,
            signal_columns: h.signal_columns,
            headers: h.headers,
            previous: None,
            cells: Vec::new(),
            values: vec![0.0; wanted.len()],
        })
    }

    /// The header's column names.
    pub fn columns(&self) -> &[String] {
        &self.names
    }

    /// Reads data line `text` (line number `line`, a trailing `\r` allowed): `None` for a
    /// blank line, else the sample's time and the wanted signals' values in order. A refused
    /// line leaves the reader as it was.
    pub fn row(&mut self, text: &str, line: usize) -> Result<Option<(f64, &[f64])>, TraceError> {
        let text = text.strip_suffix('\r').unwrap_or(text);
        if text.trim().is_empty() {
            return Ok(None);
        }
        split_cells(text, 0, text.len(), &mut self.cells);
        let width = self.names.len();
        if self.cells.len() != width {
            let location = if self.cells.len() < width {
                CsvLocation { line, column: self.cells.len() + 1, start: text.len(), end: text.len() }
            } else {
                let extra = self.cells[width];
                CsvLocation { line, column: width + 1, start: extra.start, end: extra.end }
            };
            return Err(TraceError::WrongCellCount { location, expected: width, found: self.cells.len() });
        }
        let c = self.time_column;
        let time = cell_number(text, self.cells[c], line, c, &self.names[c])?;
        if let Some((previous, previous_line)) = self.previous {
            if time <= previous {
                let cell = self.cells[c];
                return Err(TraceError::TimeNotIncreasing {
                    location: CsvLocation { line, column: c + 1, start: cell.start, end: cell.end },
                    text: text[cell.start..cell.end].to_string(),
                    value: time,
                    previous,
                    previous_line,
                });
            }
        }
        for (i, &c) in self.signal_columns.iter().enumerate() {
            self.values[i] = cell_number(text, self.cells[c], line, c, &self.names[c])?;
        }
        self.previous = Some((time, line));
        Ok(Some((time, &self.values)))
    }
}

/// Parses a trace from the bytes of a file, with [`parse_trace`]'s result and errors.
///
/// Valid traces take a fast path: rows are split with `memchr`, only the wanted cells are read,
/// each with one call of the `fast-float2` parser, and nothing is allocated per row or cell.
/// The fast path accepts a row only when it is sure [`parse_trace`] reads it the same way (ASCII
/// text, finite numbers, increasing times, the header's cell count); at anything else it stops,
/// and the text is parsed again by [`parse_trace`], whose diagnostics give the line, column and
/// byte range. Bytes that are not UTF-8 text then give [`TraceError::NotText`].
pub fn parse_trace_bytes(csv: &[u8], wanted: &[(&str, &[&str])]) -> Result<TraceColumns, TraceError> {
    if let Some(trace) = fast::parse(csv, wanted) {
        return Ok(trace);
    }
    match std::str::from_utf8(csv) {
        Ok(text) => parse_trace(text, wanted),
        Err(e) => Err(TraceError::NotText { offset: e.valid_up_to() }),
    }
}

/// Like [`parse_trace_bytes`] on the bytes `reader` yields, read in chunks of 1 MiB into one
/// reused buffer (a 50 MB trace is never held whole, so it costs no page faults beyond its
/// columns): `Ok(Some(trace))` when the fast path reads the whole trace, equal to
/// [`parse_trace_bytes`]'s result on the same bytes; `Ok(None)` when the fast path cannot
/// decide (the trace may be invalid) — then parse the whole bytes with [`parse_trace_bytes`],
/// which gives the result or its diagnostic with line, column and byte range. `size_hint` (the
/// file's length, or 0) only sizes the columns.
///
/// A trace of at least 8 MiB (by `size_hint`) is parsed on up to
/// four threads (at most the available parallelism), one chunk of whole lines each, while this thread reads on; the
/// chunks' columns are appended in order, so the result is the same bytes' sequential result.
pub fn parse_trace_reader(reader: impl std::io::Read, size_hint: u64, wanted: &[(&str, &[&str])]) -> std::io::Result<Option<TraceColumns>> {
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(fast::MAX_WORKERS);
    if size_hint >= fast::PARALLEL_FROM && workers >= 2 {
        fast::parse_reader_parallel(reader, size_hint, wanted, fast::PARALLEL_CHUNK, workers)
    } else {
        fast::parse_reader(reader, size_hint, wanted, fast::CHUNK)
    }
}

mod fast {
    use super::{read_header, TraceColumns};

    /// The reader's buffer (it grows only for a line longer than this).
    pub(super) const CHUNK: usize = 1 << 20;
    /// The size from which [`super::parse_trace_reader`] parses on several threads.
    pub(super) const PARALLEL_FROM: u64 = 8 << 20;
    /// The chunk a parsing thread takes at a time (whole lines; longer for a longer line).
    pub(super) const PARALLEL_CHUNK: usize = 2 << 20;
    /// At most this many parsing threads (reading and appending stay on the caller's thread).
    pub(super) const MAX_WORKERS: usize = 4;

    /// ASCII whitespace as `char::is_whitespace` sees it (`\t \n \v \f \r` and space).
    #[inline(always)]
    fn is_space(b: u8) -> bool {
        matches!(b, b' ' | b'\t' | b'\n' | 0x0b | 0x0c | b'\r')
    }

    /// The line starting at `at`: `(content_end, next_line_start)`, `content_end` before a
    /// trailing `\r`; `next_line_start = csv.len() + 1` when the line has no `\n`.
    #[inline(always)]
    fn line(csv: &[u8], at: usize) -> (usize, usize) {
        let end = memchr::memchr(b'\n', &csv[at..]).map_or(csv.len(), |i| at + i);
        let content = if end > at && csv[end - 1] == b'\r' { end - 1 } else { end };
        (content, end + 1)
    }

    fn blank(bytes: &[u8]) -> bool {
        bytes.iter().all(|&b| is_space(b))
    }

    /// The header line of `csv` (after a BOM and blank lines) as `(start, content_end, next)`,
    /// or `None` when there is none or it is not ASCII (so that blankness is the same for the
    /// precise parser).
    fn header(csv: &[u8]) -> Option<(usize, usize, usize)> {
        let mut at = if csv.starts_with("\u{feff}".as_bytes()) { 3 } else { 0 };
        loop {
            if at >= csv.len() {
                return None;
            }
            let (end, next) = line(csv, at);
            let content = &csv[at..end];
            if !content.is_ascii() {
                return None;
            }
            if !blank(content) {
                return Some((at, end, next));
            }
            at = next;
        }
    }

    /// The fast path after the header: the columns read so far.
    struct Rows {
        /// `targets[cell]` = the output columns (0: time, 1 + i: signal i) read from that cell.
        targets: Vec<Vec<usize>>,
        columns: Vec<Vec<f64>>,
        previous: f64,
        headers: Vec<String>,
    }

    impl Rows {
        /// From `csv[..header_end]`, the header line being `csv[header_start..header_end]`;
        /// `estimate` rows are reserved.
        fn new(csv: &[u8], header_start: usize, header_end: usize, wanted: &[(&str, &[&str])], estimate: usize) -> Option<Rows> {
            let header_text = std::str::from_utf8(&csv[..header_end]).ok()?;
            let header = read_header(header_text, 0, header_start, header_end, wanted).ok()?;
            let mut targets: Vec<Vec<usize>> = vec![Vec::new(); header.names.len()];
            targets[header.time_column].push(0);
            for (i, &c) in header.signal_columns.iter().enumerate() {
                targets[c].push(1 + i);
            }
            let columns = (0..=wanted.len()).map(|_| Vec::with_capacity(estimate)).collect();
            Some(Rows { targets, columns, previous: f64::NEG_INFINITY, headers: header.headers })
        }

        /// One line without its `\n` (a trailing `\r` is dropped); `None` when the precise
        /// parser must decide.
        #[inline(always)]
        fn row(&mut self, row: &[u8]) -> Option<()> {
            let row = match row.last() {
                Some(b'\r') => &row[..row.len() - 1],
                _ => row,
            };
            let width = self.targets.len();
            let mut pos = 0;
            let mut cell = 0;
            // Blank lines (rare) are skipped as the precise parser does.
            if row.first().is_none_or(|&b| is_space(b)) && blank(row) {
                return Some(());
            }
            loop {
                if cell >= width {
                    return None;
                }
                if self.targets[cell].is_empty() {
                    // A cell nobody reads: skip to its comma (its text is checked only for ASCII).
                    match memchr::memchr(b',', &row[pos..]) {
                        Some(i) => {
                            if !row[pos..pos + i].is_ascii() {
                                return None;
                            }
                            pos += i + 1;
                            cell += 1;
                            continue;
                        }
                        None => {
                            if !row[pos..].is_ascii() {
                                return None;
                            }
                            cell += 1;
                            break;
                        }
                    }
                }
                while pos < row.len() && is_space(row[pos]) {
                    pos += 1;
                }
                let (value, used) = fast_float2::parse_partial::<f64, _>(&row[pos..]).ok()?;
                if used == 0 || !value.is_finite() {
                    return None;
                }
                pos += used;
                while pos < row.len() && is_space(row[pos]) {
                    pos += 1;
                }
                for &t in &self.targets[cell] {
                    self.columns[t].push(value);
                }
                cell += 1;
                if pos == row.len() {
                    break;
                }
                if row[pos] != b',' {
                    return None;
                }
                pos += 1;
            }
            if cell != width {
                return None;
            }
            let t = *self.columns[0].last()?;
            if t <= self.previous {
                return None;
            }
            self.previous = t;
            Some(())
        }

        /// A reader of the same columns with none read yet (for a chunk read elsewhere).
        fn empty_like(&self, estimate: usize) -> Rows {
            Rows {
                targets: self.targets.clone(),
                columns: (0..self.columns.len()).map(|_| Vec::with_capacity(estimate)).collect(),
                previous: f64::NEG_INFINITY,
                headers: Vec::new(),
            }
        }

        /// Every line of `chunk` (whole lines; the last may lack its `\n`); `None` when the
        /// precise parser must decide.
        fn lines(&mut self, chunk: &[u8]) -> Option<()> {
            let mut at = 0;
            while at < chunk.len() {
                let end = memchr::memchr(b'\n', &chunk[at..]).map_or(chunk.len(), |i| at + i);
                self.row(&chunk[at..end])?;
                at = end + 1;
            }
            Some(())
        }

        /// Appends the rows of a chunk read after every row here; `None` unless its first time
        /// is later than the last one here (the order [`Rows::row`] checks within a chunk).
        /// `chunk` is left empty (its columns keep their capacity, for the next chunk).
        fn append(&mut self, chunk: &mut Rows) -> Option<()> {
            let Some(&first) = chunk.columns[0].first() else { return Some(()) };
            if first <= self.previous {
                return None;
            }
            for (mine, theirs) in self.columns.iter_mut().zip(&mut chunk.columns) {
                mine.append(theirs);
            }
            self.previous = chunk.previous;
            chunk.previous = f64::NEG_INFINITY;
            Some(())
        }

        fn finish(mut self) -> Option<TraceColumns> {
            if self.columns[0].is_empty() {
                return None;
            }
            let times = self.columns.remove(0);
            Some(TraceColumns { times, columns: self.columns, headers: self.headers })
        }
    }

    /// The rows a file of `bytes` bytes with a header of `header` bytes may hold (at least 1).
    fn estimate(bytes: usize, header: usize) -> usize {
        bytes / (header + 1).max(8) + 1
    }

    /// The trace, or `None` whenever the precise parser must decide.
    pub(super) fn parse(csv: &[u8], wanted: &[(&str, &[&str])]) -> Option<TraceColumns> {
        let (header_start, header_end, mut at) = header(csv)?;
        let mut rows = Rows::new(csv, header_start, header_end, wanted, estimate(csv.len().saturating_sub(at), header_end - header_start))?;
        while at < csv.len() {
            let (end, next) = line(csv, at);
            rows.row(&csv[at..end])?;
            at = next;
        }
        rows.finish()
    }

    /// Reads into `buf[*filled..]` (growing a full buffer), retrying on `Interrupted`; `false`
    /// at the end of the input.
    fn fill(reader: &mut impl std::io::Read, buf: &mut Vec<u8>, filled: &mut usize) -> std::io::Result<bool> {
        if *filled == buf.len() {
            buf.resize(buf.len() * 2, 0);
        }
        loop {
            match reader.read(&mut buf[*filled..]) {
                Ok(0) => return Ok(false),
                Ok(n) => {
                    *filled += n;
                    return Ok(true);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// Reads until the header line is complete (or the input ends) and builds its [`Rows`]:
    /// `Some((rows, start of the first data line))`, or `None` when the fast path cannot decide
    /// (no header, or one the precise parser must judge). `buf[..*filled]` holds what was read.
    fn first_rows(
        reader: &mut impl std::io::Read,
        buf: &mut Vec<u8>,
        filled: &mut usize,
        more: &mut bool,
        size_hint: u64,
        wanted: &[(&str, &[&str])],
    ) -> std::io::Result<Option<(Rows, usize)>> {
        loop {
            if *more {
                *more = fill(reader, buf, filled)?;
            }
            let data = &buf[..*filled];
            match header(data) {
                Some((start, end, next)) if next <= *filled || !*more => {
                    let size = usize::try_from(size_hint).unwrap_or(usize::MAX).saturating_sub(next);
                    return Ok(Rows::new(data, start, end, wanted, estimate(size, end - start)).map(|rows| (rows, next)));
                }
                None if !*more => return Ok(None),
                _ => {}
            }
        }
    }

    /// [`parse_reader`] with the lines parsed on `workers` threads: this thread reads `chunk`
    /// bytes at a time, cuts each read after its last `\n`, hands the whole lines to a worker
    /// and appends the workers' columns in the order of the chunks. Same result as
    /// [`parse_reader`] on the same bytes (each line is read by the same [`Rows::row`]; the time
    /// order across chunks is checked by [`Rows::append`]).
    pub(super) fn parse_reader_parallel(
        mut reader: impl std::io::Read,
        size_hint: u64,
        wanted: &[(&str, &[&str])],
        chunk: usize,
        workers: usize,
    ) -> std::io::Result<Option<TraceColumns>> {
        use std::sync::mpsc;
        let chunk = chunk.max(1);
        let mut buf = vec![0u8; chunk];
        let mut filled = 0;
        let mut more = true;
        let Some((mut rows, at)) = first_rows(&mut reader, &mut buf, &mut filled, &mut more, size_hint, wanted)? else {
            return Ok(None);
        };
        let at = at.min(filled);
        buf.copy_within(at..filled, 0);
        filled -= at;
        let per_chunk = estimate(chunk, rows.targets.len() * 2);
        std::thread::scope(|scope| {
            // A job: the chunk's index, its buffer and length, and emptied columns to reuse.
            let (jobs, queue) = mpsc::sync_channel::<(usize, Vec<u8>, usize, Option<Rows>)>(workers * 2);
            let queue = std::sync::Arc::new(std::sync::Mutex::new(queue));
            let (done, results) = mpsc::channel::<(usize, Option<Rows>, Vec<u8>)>();
            for _ in 0..workers {
                let queue = std::sync::Arc::clone(&queue);
                let done = done.clone();
                let template = rows.empty_like(0);
                scope.spawn(move || loop {
                    let job = queue.lock().map(|q| q.recv());
                    let Ok(Ok((index, bytes, len, reuse))) = job else { return };
                    let mut part = reuse.unwrap_or_else(|| template.empty_like(per_chunk));
                    let parsed = part.lines(&bytes[..len]).map(|_| part);
                    if done.send((index, parsed, bytes)).is_err() {
                        return;
                    }
                });
            }
            drop(done);
            // Chunks parsed out of order wait here until their predecessors are appended.
            let mut waiting: std::collections::BTreeMap<usize, Option<Rows>> = std::collections::BTreeMap::new();
            let mut next_to_append = 0;
            let mut ok = true;
            let mut spare: Vec<Vec<u8>> = Vec::new();
            let mut spare_rows: Vec<Rows> = Vec::new();
            let mut absorb = |index: usize,
                              parsed: Option<Rows>,
                              bytes: Vec<u8>,
                              spare: &mut Vec<Vec<u8>>,
                              spare_rows: &mut Vec<Rows>,
                              ok: &mut bool| {
                spare.push(bytes);
                waiting.insert(index, parsed);
                while let Some(parsed) = waiting.remove(&next_to_append) {
                    match parsed {
                        Some(mut p) => {
                            *ok = *ok && rows.append(&mut p).is_some();
                            spare_rows.push(p);
                        }
                        None => *ok = false,
                    }
                    next_to_append += 1;
                }
            };
            let mut sent = 0;
            let result = (|| -> std::io::Result<()> {
                loop {
                    if more {
                        more = fill(&mut reader, &mut buf, &mut filled)?;
                    }
                    // Whole lines only (everything at the end of the input).
                    let cut = if more { memchr::memrchr(b'\n', &buf[..filled]).map(|i| i + 1) } else { Some(filled) };
                    let Some(cut) = cut else { continue };
                    if more && cut < filled / 2 && filled < buf.len() {
                        // Mostly an incomplete line: read on before handing it out.
                        continue;
                    }
                    let mut next = spare.pop().unwrap_or_default();
                    next.resize(buf.len().max(chunk), 0);
                    next[..filled - cut].copy_from_slice(&buf[cut..filled]);
                    let job = std::mem::replace(&mut buf, next);
                    let len = cut;
                    filled -= cut;
                    if len > 0 {
                        if jobs.send((sent, job, len, spare_rows.pop())).is_err() {
                            return Ok(());
                        }
                        sent += 1;
                    }
                    while let Ok((index, parsed, bytes)) = results.try_recv() {
                        absorb(index, parsed, bytes, &mut spare, &mut spare_rows, &mut ok);
                    }
                    if !more || !ok {
                        return Ok(());
                    }
                }
            })();
            drop(jobs);
            for (index, parsed, bytes) in results.iter() {
                absorb(index, parsed, bytes, &mut spare, &mut spare_rows, &mut ok);
            }
            result?;
            Ok(if ok && next_to_append == sent { rows.finish() } else { None })
        })
    }

    /// [`parse`] over the bytes of `reader`, `chunk` bytes at a time (the same result on the
    /// same bytes, whatever the chunk size).
    pub(super) fn parse_reader(
        mut reader: impl std::io::Read,
        size_hint: u64,
        wanted: &[(&str, &[&str])],
        chunk: usize,
    ) -> std::io::Result<Option<TraceColumns>> {
        let mut buf = vec![0u8; chunk.max(1)];
        let mut filled = 0;
        let mut more = true;
        let Some((mut rows, mut at)) = first_rows(&mut reader, &mut buf, &mut filled, &mut more, size_hint, wanted)? else {
            return Ok(None);
        };
        loop {
            while let Some(i) = memchr::memchr(b'\n', &buf[at.min(filled)..filled]) {
                if rows.row(&buf[at..at + i]).is_none() {
                    return Ok(None);
                }
                at += i + 1;
            }
            if !more {
                if at < filled && rows.row(&buf[at..filled]).is_none() {
                    return Ok(None);
                }
                return Ok(rows.finish());
            }
            // Keep the incomplete last line, then read on.
            let at_now = at.min(filled);
            buf.copy_within(at_now..filled, 0);
            filled -= at_now;
            at = 0;
            more = fill(&mut reader, &mut buf, &mut filled)?;
        }
    }
}

/// A header name without one pair of surrounding double quotes.
fn unquote(name: &str) -> &str {
    if name.len() >= 2 && name.starts_with('"') && name.ends_with('"') {
        name[1..name.len() - 1].trim()
    } else {
        name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XY: &[(&str, &[&str])] = &[("x", &["y0"]), ("y", &["y1"])];

    /// The error of `csv`, the same from text and from bytes.
    fn err(csv: &str) -> TraceError {
        let e = parse_trace(csv, XY).unwrap_err();
        assert_eq!(parse_trace_bytes(csv.as_bytes(), XY).unwrap_err(), e, "{csv:?}");
        e
    }

    #[test]
    fn the_row_reader_reads_lines_as_parse_trace_reads_the_text() {
        let mut r = RowReader::new("\u{feff}y1, time ,x\r", 1, XY).unwrap();
        assert_eq!(r.row("2, 0, 1\r", 2).unwrap(), Some((0.0, &[1.0, 2.0][..])));
        assert_eq!(r.row("  ", 3).unwrap(), None);
        assert_eq!(r.row("4,0.5,3", 4).unwrap(), Some((0.5, &[3.0, 4.0][..])));
        let e = r.row("4,0.5,3", 5).unwrap_err();
        assert!(
            matches!(
                e,
                TraceError::TimeNotIncreasing { previous_line: 4, location: CsvLocation { line: 5, column: 2, start: 2, end: 5 }, .. }
            ),
            "{e:?}"
        );
        let e = r.row("4,1,x", 6).unwrap_err();
        assert!(matches!(&e, TraceError::NotANumber { location: CsvLocation { line: 6, column: 3, start: 4, end: 5 }, .. }), "{e:?}");
        assert!(matches!(r.row("4,1", 7).unwrap_err(), TraceError::WrongCellCount { expected: 3, found: 2, .. }));
        assert!(matches!(RowReader::new("x,y", 1, XY).unwrap_err(), TraceError::MissingTimeColumn { .. }));
        assert_eq!(RowReader::new(" \r", 1, XY).unwrap_err(), TraceError::Empty);
    }

    #[test]
    fn bytes_that_are_not_text() {
        assert_eq!(parse_trace_bytes(b"time,x,y\n0,1,\xff\n", XY), Err(TraceError::NotText { offset: 13 }));
        // Valid text after a fast-path miss is parsed by the precise parser.
        let trace = parse_trace_bytes("time,x,y\n0,1,2\n\u{a0}\n1,\u{a0}2,3\n".as_bytes(), XY).unwrap();
        assert_eq!(trace.columns, [vec![1.0, 2.0], vec![2.0, 3.0]]);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 4000, ..Default::default() })]

        /// The fast byte parser reads every text exactly as the precise one: the same columns or
        /// the same error.
        #[test]
        fn bytes_and_text_parse_alike(rows in proptest::collection::vec(proptest::collection::vec(cell(), 0..5), 0..6), header in 0usize..4, crlf in proptest::bool::ANY, lead in 0usize..4) {
            let csv = csv_of(&rows, header, crlf, lead);
            let text = parse_trace(&csv, XY);
            let bytes = parse_trace_bytes(csv.as_bytes(), XY);
            proptest::prop_assert_eq!(&bytes, &text, "{:?}", csv);
            // The chunked reader decides exactly as the fast path on the whole bytes, whatever
            // the chunk boundaries (inside a BOM, a CRLF, a number, the header).
            let whole = fast::parse(csv.as_bytes(), XY);
            for chunk in [1, 2, 3, 5, 8, 64, fast::CHUNK] {
                let read = fast::parse_reader(csv.as_bytes(), csv.len() as u64, XY, chunk).unwrap();
                proptest::prop_assert_eq!(&read, &whole, "chunk {} of {:?}", chunk, csv);
            }
            if let Some(trace) = parse_trace_reader(csv.as_bytes(), 0, XY).unwrap() {
                proptest::prop_assert_eq!(Ok(trace), text);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 300, ..Default::default() })]

        /// The parallel reader decides exactly as the fast path on the whole bytes, whatever the
        /// chunks (one line each at the smallest, so that the time order is checked across
        /// chunks) and the number of threads.
        #[test]
        fn the_parallel_reader_reads_as_the_fast_path(rows in proptest::collection::vec(proptest::collection::vec(cell(), 0..5), 0..12), header in 0usize..4, crlf in proptest::bool::ANY, lead in 0usize..4) {
            let csv = csv_of(&rows, header, crlf, lead);
            let whole = fast::parse(csv.as_bytes(), XY);
            for chunk in [1, 4, 16, fast::CHUNK] {
                for workers in [1, 2, 3] {
                    let read = fast::parse_reader_parallel(csv.as_bytes(), csv.len() as u64, XY, chunk, workers).unwrap();
                    proptest::prop_assert_eq!(&read, &whole, "chunk {} on {} threads of {:?}", chunk, workers, csv);
                }
            }
        }
    }

    #[test]
    fn a_large_trace_is_read_in_parallel_as_sequentially() {
        // Past PARALLEL_FROM, parse_trace_reader takes the parallel path; ragged numbers so that
        // chunk cuts fall everywhere in a line.
        let mut csv = String::from("time,x,y\n");
        let mut k = 0u64;
        while (csv.len() as u64) < fast::PARALLEL_FROM + (1 << 20) {
            csv.push_str(&format!("{},{},{}\n", k as f64 * 0.001, (k * 7919 % 1013) as f64 / 7.0, -(k as f64).sqrt()));
            k += 1;
        }
        let sequential = fast::parse_reader(csv.as_bytes(), csv.len() as u64, XY, fast::CHUNK).unwrap().expect("a valid trace");
        let parallel = parse_trace_reader(csv.as_bytes(), csv.len() as u64, XY).unwrap().expect("a valid trace");
        assert_eq!(parallel.times.len() as u64, k);
        assert_eq!(parallel, sequential);
        // A time out of order in a late chunk is still found (the precise parser then decides).
        let bad = csv.replacen(&format!("\n{},", (k - 10) as f64 * 0.001), "\n0.5,", 1);
        assert!(fast::parse_reader_parallel(bad.as_bytes(), bad.len() as u64, XY, fast::PARALLEL_CHUNK, 2).unwrap().is_none());
    }

    /// A CSV for the properties: one of four headers, `rows` of cells, LF or CRLF, and before
    /// the header nothing, a BOM, a blank line, or both.
    fn csv_of(rows: &[Vec<String>], header: usize, crlf: bool, lead: usize) -> String {
        let heads = ["time,x,y", "t, y ,x,extra", "x,time,y0,y1", "time,x,y,x"][header];
        let end = if crlf { "\r\n" } else { "\n" };
        let lead = ["", "\u{feff}", " \n", "\u{feff}\n"][lead];
        let mut csv = format!("{lead}{heads}{end}");
        for row in rows {
            csv.push_str(&row.join(","));
            csv.push_str(end);
        }
        csv
    }

    fn cell() -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::strategy::Strategy;
        proptest::sample::select(vec![
            "0",
            "1",
            "2.5",
            " 3 ",
            "-1",
            "+4",
            "1e3",
            "1e",
            ".5",
            "5.",
            ".",
            "-",
            "",
            "  ",
            "nan",
            "inf",
            "1e400",
            "0x10",
            "1_0",
            "abc",
            "\u{a0}7",
            "7\u{a0}",
            "1.5 2",
            "00012",
            "-0",
            "1E-2",
            "\t6\t",
            "9\r",
            "1.7976931348623157e308",
            "4.9e-324",
            "0.1000000000000000055511151231257827",
            "123456789012345678901234567890",
        ])
        .prop_map(str::to_string)
    }

    #[test]
    fn parses_with_bom_crlf_whitespace_aliases_and_extra_columns() {
        let csv = "\u{feff}time, y0 ,extra, y\r\n0, 1.5, junk ,2\r\n 0.1 ,2.5,,3e0\r\n\r\n\n";
        let trace = parse_trace(csv, XY).unwrap();
        assert_eq!(trace.times, [0.0, 0.1]);
        assert_eq!(trace.columns, [vec![1.5, 2.5], vec![2.0, 3.0]]);
        assert_eq!(trace.headers, ["y0", "y"]);
        // The name wins over an alias; `t` is a time column; quoted headers.
        let csv = "\"t\",y0,x,y\n0,9,1,2\n";
        let trace = parse_trace(csv, XY).unwrap();
        assert_eq!(trace.columns, [vec![1.0], vec![2.0]]);
        assert_eq!(trace.headers, ["x", "y"]);
    }

    #[test]
    fn empty_inputs() {
        assert_eq!(err(""), TraceError::Empty);
        assert_eq!(err("\u{feff}\r\n  \n"), TraceError::Empty);
        let header = CsvLocation { line: 1, column: 1, start: 0, end: 10 };
        assert_eq!(err("time,x,y\r\n\r\n"), TraceError::NoSamples { header: CsvLocation { end: 8, ..header } });
    }

    #[test]
    fn header_errors() {
        match err("x,y\n1,2\n") {
            TraceError::MissingTimeColumn { header, columns } => {
                assert_eq!((header.line, header.start, header.end), (1, 0, 3));
                assert_eq!(columns, ["x", "y"]);
            }
            other => panic!("{other:?}"),
        }
        match err("time,x,t\n") {
            TraceError::AmbiguousTimeColumn { first, second } => {
                assert_eq!((first.column, second.column), (1, 3));
                assert_eq!((second.start, second.end), (7, 8));
            }
            other => panic!("{other:?}"),
        }
        match err("\ntime,x,z\n0,1,2\n") {
            TraceError::MissingSignal { signal, aliases, header, .. } => {
                assert_eq!(signal, "y");
                assert_eq!(aliases, ["y1"]);
                assert_eq!(header.line, 2);
            }
            other => panic!("{other:?}"),
        }
        match err("time,x,y,x\n") {
            TraceError::DuplicateColumn { name, first, second } => {
                assert_eq!(name, "x");
                assert_eq!((first.column, second.column), (2, 4));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn cell_errors_point_at_the_cell() {
        let csv = "time,x,y\n0,1,2\n0.1,abc,2\n";
        assert_eq!(
            err(csv),
            TraceError::NotANumber {
                location: CsvLocation { line: 3, column: 2, start: 19, end: 22 },
                text: "abc".into(),
                column_name: "x".into(),
            }
        );
        let csv = "time,x,y\n0,1,  \n";
        assert_eq!(
            err(csv),
            TraceError::EmptyCell { location: CsvLocation { line: 2, column: 3, start: 13, end: 13 }, column_name: "y".into() }
        );
        for bad in ["NaN", "inf", "-infinity", "1e400"] {
            let csv = format!("time,x,y\n0,1,{bad}\n");
            match err(&csv) {
                TraceError::NonFinite { location, text, .. } => {
                    assert_eq!((location.line, location.column), (2, 3));
                    assert_eq!(text, bad);
                    assert_eq!(&csv[location.start..location.end], bad);
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn row_shape_and_time_order_errors() {
        let csv = "time,x,y\n0,1,2\n0.1,1\r\n";
        assert_eq!(
            err(csv),
            TraceError::WrongCellCount { location: CsvLocation { line: 3, column: 3, start: 20, end: 20 }, expected: 3, found: 2 }
        );
        let csv = "time,x,y\n0,1,2,  9 \n";
        assert_eq!(
            err(csv),
            TraceError::WrongCellCount { location: CsvLocation { line: 2, column: 4, start: 17, end: 18 }, expected: 3, found: 4 }
        );
        let csv = "time,x,y\n0,1,2\n\n0.5,1,2\n0.5,1,2\n";
        assert_eq!(
            err(csv),
            TraceError::TimeNotIncreasing {
                location: CsvLocation { line: 5, column: 1, start: 24, end: 27 },
                text: "0.5".into(),
                value: 0.5,
                previous: 0.5,
                previous_line: 4,
            }
        );
        match err("time,x,y\n1,0,0\n0.5,0,0\n") {
            TraceError::TimeNotIncreasing { location, previous, .. } => {
                assert_eq!((location.line, previous), (3, 1.0));
            }
            other => panic!("{other:?}"),
        }
        // The time column is checked before the signals, even when it comes last.
        match err("x,y,time\n1,2,abc\n") {
            TraceError::NotANumber { location, column_name, .. } => {
                assert_eq!((location.column, column_name.as_str()), (3, "time"));
            }
            other => panic!("{other:?}"),
        }
    }
}
