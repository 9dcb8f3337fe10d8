//! Sweeps that scale out: which shard a Slurm array task runs ([`slurm_shard`]), the grid's
//! fingerprint every shard's `sweep.csv` carries ([`fingerprint`], [`shard_line`]) and the
//! merge of shard files back into the one `sweep.csv` a single run writes ([`merge`]).
//!
//! A shard `i/N` of a sweep writes `sweep.csv` as
//!
//! ```text
//! # ergc sweep shard i/N, runs LO..HI of TOTAL, grid FINGERPRINT, rows DIGEST
//! <the column header>
//! <its rows>
//! ```
//!
//! and [`merge`] checks that the shards are the `N` slices of one sweep (same fingerprint, run
//! count and columns; each index once; each holding exactly its runs, every row as the sweep
//! wrote it: the [`rows_digest`] of its rows equals the header's) before writing the column
//! header once and every shard's rows in index order: byte for byte what the sweep writes
//! without `--shard`, since each row is a pure function of its run ([`super::sweep()`]).

use super::sweep::{shard_range, ControllerSet, Grid};
use crate::diagnostics::{Code, Diagnostic};
use crate::report::sweep::Fnv;
pub use crate::report::sweep::{rows_digest, shard_line, SHARD_PREFIX};
use crate::span::{FileId, Span};

/// The fingerprint of a sweep: 64-bit FNV-1a over the mission's source text and the grid (each
/// swept name and the bits of each of its values in order, the controllers, the HOCBF gains),
/// as 16 hex digits. Two shards with equal fingerprints ran the same job list; it guards
/// against mixing sweeps by mistake, not against forgery.
pub fn fingerprint(source: &str, grid: &Grid) -> String {
    let mut h = Fnv::new();
    h.write(b"ergc-sweep-1\0");
    h.write(source.as_bytes());
    h.write(b"\0");
    for p in &grid.params {
        h.write(p.name.as_bytes());
        h.write(b"=");
        for v in &p.values {
            h.write(&v.to_bits().to_le_bytes());
        }
        h.write(b"\0");
    }
    h.write(match grid.controllers {
        ControllerSet::Erg => b"erg",
        ControllerSet::Hocbf => b"hocbf",
        ControllerSet::Both => b"both",
    });
    match &grid.alphas {
        Some(a) => {
            h.write(b"\0alphas=");
            for v in a {
                h.write(&v.to_bits().to_le_bytes());
            }
        }
        None => h.write(b"\0file-alphas"),
    }
    format!("{:016x}", h.0)
}

/// A parsed [`shard_line`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardHeader {
    /// Shard index i.
    pub index: usize,
    /// Shard count N.
    pub count: usize,
    /// Runs `lo..hi` of the whole sweep it holds.
    pub runs: (usize, usize),
    /// Runs in the whole sweep.
    pub total: usize,
    /// The sweep's [`fingerprint`].
    pub fingerprint: String,
    /// The [`rows_digest`] of its rows.
    pub rows: String,
}

/// Parses a [`shard_line`]; `None` when `line` is not one.
pub fn parse_shard_line(line: &str) -> Option<ShardHeader> {
    let rest = line.strip_prefix(SHARD_PREFIX)?;
    let (shard, rest) = rest.split_once(", runs ")?;
    let (i, n) = shard.split_once('/')?;
    let (runs, rest) = rest.split_once(" of ")?;
    let (lo, hi) = runs.split_once("..")?;
    let (total, rest) = rest.split_once(", grid ")?;
    let (fp, rows) = rest.split_once(", rows ")?;
    let num = |s: &str| -> Option<usize> {
        if s.bytes().all(|b| b.is_ascii_digit()) {
            s.parse().ok()
        } else {
            None
        }
    };
    let hex = |s: &str| s.len() == 16 && s.bytes().all(|b| b.is_ascii_hexdigit());
    if !hex(fp) || !hex(rows) {
        return None;
    }
    Some(ShardHeader {
        index: num(i)?,
        count: num(n)?,
        runs: (num(lo)?, num(hi)?),
        total: num(total)?,
        fingerprint: fp.to_string(),
        rows: rows.to_string(),
    })
}

/// The shard of a Slurm array task: `i = SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN`, `N =
/// SLURM_ARRAY_TASK_COUNT` (or `MAX − MIN + 1` without it), so a 0-based (`--array=0-9`) and a
/// 1-based (`--array=1-10`) array both give shards 0..N. `var` looks a variable up (the
/// environment, in `ergc sweep --shard auto`).
///
/// Errs with E0705 when the variables are missing or not whole numbers, or the array is not one
/// contiguous range with step 1 (`COUNT ≠ MAX − MIN + 1`, e.g. `--array=0-9:2` or a list):
/// such an array would leave runs out or run them twice.
pub fn slurm_shard(var: &dyn Fn(&str) -> Option<String>) -> Result<(usize, usize), Diagnostic> {
    let bad = |what: String| {
        Diagnostic::error(Code::E0705, format!("`--shard auto`: {what}"))
            .note("a Slurm array job sets SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_MAX and SLURM_ARRAY_TASK_COUNT")
            .help("submit with `sbatch --array=0-N …` (or 1-N), or give the shard as `--shard i/N`")
    };
    let get = |name: &str| -> Result<Option<usize>, Diagnostic> {
        match var(name) {
            None => Ok(None),
            Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| bad(format!("{name}=`{v}` is not a whole number"))),
        }
    };
    let Some(id) = get("SLURM_ARRAY_TASK_ID")? else {
        return Err(bad("SLURM_ARRAY_TASK_ID is not set (not a Slurm array task)".into()));
    };
    let (Some(min), Some(max)) = (get("SLURM_ARRAY_TASK_MIN")?, get("SLURM_ARRAY_TASK_MAX")?) else {
        return Err(bad("SLURM_ARRAY_TASK_MIN or SLURM_ARRAY_TASK_MAX is not set".into()));
    };
    if max < min || id < min || id > max {
        return Err(bad(format!("task {id} is outside the array {min}-{max}")));
    }
    let span = max - min + 1;
    let count = get("SLURM_ARRAY_TASK_COUNT")?.unwrap_or(span);
    if count != span {
        return Err(bad(format!(
            "the array {min}-{max} has {count} tasks, not {span}: only a contiguous array with step 1 splits the sweep into shards"
        )));
    }
    Ok((id - min, count))
}

/// One shard file given to [`merge`]: the file id its diagnostics point into, and its text.
#[derive(Clone, Copy, Debug)]
pub struct ShardFile<'a> {
    /// The file id (labels of the diagnostics).
    pub file: FileId,
    /// The text of its `sweep.csv`.
    pub text: &'a str,
}

struct Parsed<'a> {
    header: ShardHeader,
    first_line: Span,
    columns: &'a str,
    columns_span: Span,
    body: &'a str,
}

/// The end of the line starting at `start` (exclusive of `\n`), and the start of the next.
fn line_at(text: &str, start: usize) -> (usize, usize) {
    match text[start..].find('\n') {
        Some(i) => (start + i, start + i + 1),
        None => (text.len(), text.len()),
    }
}

fn parse<'a>(f: &ShardFile<'a>) -> Result<Parsed<'a>, Diagnostic> {
    let text = f.text;
    let (end1, next1) = line_at(text, 0);
    let first_line = Span::new(f.file, 0, end1);
    let Some(header) = parse_shard_line(&text[..end1]) else {
        return Err(Diagnostic::error(Code::E0701, "this file is not a shard of a sweep")
            .primary(first_line, format!("expected `{SHARD_PREFIX}i/N, runs LO..HI of TOTAL, grid FINGERPRINT, rows DIGEST`"))
            .note("`ergc sweep --shard i/N` (or `--shard auto`) writes this line first; a sweep run without `--shard` is already whole"));
    };
    let (end2, next2) = line_at(text, next1);
    let columns_span = Span::new(f.file, next1, end2);
    let expected = shard_range(header.total, Some((header.index, header.count)));
    if header.count == 0 || header.index >= header.count || (header.runs.0, header.runs.1) != (expected.start, expected.end) {
        return Err(Diagnostic::error(Code::E0701, "this shard's header does not describe a shard").primary(
            first_line,
            format!("shard {}/{} of {} runs holds runs {}..{}", header.index, header.count, header.total, expected.start, expected.end),
        ));
    }
    let body = &text[next2..];
    if next1 >= text.len() || !(body.is_empty() || body.ends_with('\n')) {
        return Err(Diagnostic::error(Code::E0701, "this shard is cut: its last row has no line end")
            .primary(first_line, format!("runs {}..{}", expected.start, expected.end))
            .note("a shard that stopped early, or was cut when copied, cannot be merged"));
    }
    let rows = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(body.as_bytes()).records().count();
    let want = expected.end - expected.start;
    if rows != want {
        return Err(Diagnostic::error(Code::E0701, format!("this shard holds {rows} rows, its header says {want}"))
            .primary(first_line, format!("runs {}..{}", expected.start, expected.end))
            .note("a shard that stopped early, or was cut when copied, cannot be merged"));
    }
    if rows_digest(body) != header.rows {
        return Err(Diagnostic::error(Code::E0701, "this shard's rows are not the rows its sweep wrote")
            .primary(first_line, "the digest of the rows written here")
            .note("a row was edited after the sweep (a value that is no grid point, a changed result) or rows were reordered")
            .help("run the shard again with `ergc sweep --shard i/N`"));
    }
    Ok(Parsed { header, first_line, columns: &text[next1..next2], columns_span, body })
}

/// Merges the `sweep.csv` files of a sweep's shards into the one file the sweep writes without
/// `--shard`: the column header, then every shard's rows in index order.
///
/// Refuses, with every problem found: a file that is not a shard or holds the wrong number of
/// rows (E0701), shards of different sweeps — fingerprint, shard count, run count or columns
/// differ from the first file's (E0702), a missing shard (E0703) and a shard given twice
/// (E0704). The order of `shards` does not matter.
pub fn merge(shards: &[ShardFile<'_>]) -> Result<String, Vec<Diagnostic>> {
    let mut errors = Vec::new();
    let mut parsed = Vec::new();
    for f in shards {
        match parse(f) {
            Ok(p) => parsed.push(p),
            Err(d) => errors.push(d),
        }
    }
    let Some(reference) = parsed.first() else {
        if errors.is_empty() {
            errors.push(Diagnostic::error(Code::E0703, "no shard to merge").help("give the output directories of every shard"));
        }
        return Err(errors);
    };
    let r = &reference.header;
    let mut by_index: Vec<Option<&Parsed<'_>>> = vec![None; r.count];
    for p in &parsed {
        let h = &p.header;
        let differs = if h.fingerprint != r.fingerprint {
            Some(format!("grid {} (the first shard's is {})", h.fingerprint, r.fingerprint))
        } else if (h.count, h.total) != (r.count, r.total) {
            Some(format!("{} shards of {} runs (the first shard: {} of {})", h.count, h.total, r.count, r.total))
        } else if p.columns != reference.columns {
            Some("other columns".to_string())
        } else {
            None
        };
        if let Some(what) = differs {
            let span = if p.columns != reference.columns && h.fingerprint == r.fingerprint { p.columns_span } else { p.first_line };
            errors.push(
                Diagnostic::error(Code::E0702, "this shard is from a different sweep")
                    .primary(span, what)
                    .secondary(if span == p.columns_span { reference.columns_span } else { reference.first_line }, "the first shard")
                    .note("shards merge only when they ran the same mission text over the same grid, split the same way"),
            );
            continue;
        }
        match by_index[h.index] {
            Some(first) => errors.push(
                Diagnostic::error(Code::E0704, format!("shard {}/{} is given twice", h.index, h.count))
                    .primary(p.first_line, "given again here")
                    .secondary(first.first_line, "first given here"),
            ),
            None => by_index[h.index] = Some(p),
        }
    }
    let missing: Vec<String> = by_index.iter().enumerate().filter(|(_, p)| p.is_none()).map(|(i, _)| i.to_string()).collect();
    // A file refused as E0701/E0702 may be the missing shard: say that first.
    if !missing.is_empty() && errors.iter().all(|d| d.code != Code::E0701 && d.code != Code::E0702) {
        let which = if missing.len() == 1 { format!("shard {} is", missing[0]) } else { format!("shards {} are", missing.join(", ")) };
        errors.push(
            Diagnostic::error(Code::E0703, format!("{which} missing"))
                .primary(reference.first_line, format!("this sweep has {} shards", r.count))
                .help("give the output directory of every shard `ergc sweep --shard i/N` ran"),
        );
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let mut out = String::with_capacity(shards.iter().map(|s| s.text.len()).sum());
    out.push_str(reference.columns);
    for p in by_index.into_iter().flatten() {
        out.push_str(p.body);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::sweep::ParamGrid;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| vars.iter().find(|(k, _)| *k == name).map(|(_, v)| v.to_string())
    }

    #[test]
    fn slurm_arrays_zero_and_one_based() {
        let zero =
            [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "4"), ("SLURM_ARRAY_TASK_COUNT", "5")];
        assert_eq!(slurm_shard(&env(&zero)).unwrap(), (3, 5));
        let one = [("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_MAX", "5")];
        assert_eq!(slurm_shard(&env(&one)).unwrap(), (0, 5));
        let step =
            [("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "8"), ("SLURM_ARRAY_TASK_COUNT", "5")];
        assert_eq!(slurm_shard(&env(&step)).unwrap_err().code, Code::E0705);
        assert_eq!(slurm_shard(&env(&[])).unwrap_err().code, Code::E0705);
        let junk = [("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "8")];
        assert_eq!(slurm_shard(&env(&junk)).unwrap_err().code, Code::E0705);
    }

    #[test]
    fn fingerprints_and_lines() {
        let grid =
            |v: f64| Grid { params: vec![ParamGrid::list("a", vec![1.0, v]).unwrap()], controllers: ControllerSet::Both, alphas: None };
        let f = fingerprint("spec", &grid(2.0));
        assert_eq!(f.len(), 16);
        assert_ne!(f, fingerprint("spec", &grid(2.000000001)));
        assert_ne!(f, fingerprint("spec ", &grid(2.0)));
        let line = shard_line((1, 3), 10, &f, "1,2\n");
        let d = rows_digest("1,2\n");
        assert_eq!(line, format!("# ergc sweep shard 1/3, runs 3..6 of 10, grid {f}, rows {d}"));
        assert_ne!(d, rows_digest("1,2.5\n"));
        assert_eq!(parse_shard_line(&line), Some(ShardHeader { index: 1, count: 3, runs: (3, 6), total: 10, fingerprint: f, rows: d }));
        assert_eq!(parse_shard_line("a,b"), None);
    }

    fn shard(i: usize, n: usize, total: usize, fp: &str) -> String {
        let r = shard_range(total, Some((i, n)));
        let rows: String = r.map(|k| format!("{k},\"r,{k}\"\n")).collect();
        format!("{}\nx,y\n{rows}", shard_line((i, n), total, fp, &rows))
    }

    #[test]
    fn merge_checks_the_shards() {
        let fp = "0123456789abcdef";
        let texts: Vec<String> = (0..3).map(|i| shard(i, 3, 7, fp)).collect();
        let files: Vec<ShardFile> = texts.iter().enumerate().map(|(i, t)| ShardFile { file: i as FileId, text: t }).collect();
        let whole: String = std::iter::once("x,y\n".to_string()).chain((0..7).map(|k| format!("{k},\"r,{k}\"\n"))).collect();
        assert_eq!(merge(&files).unwrap(), whole);
        let reversed: Vec<ShardFile> = files.iter().rev().copied().collect();
        assert_eq!(merge(&reversed).unwrap(), whole);
        let codes = |r: Result<String, Vec<Diagnostic>>| r.unwrap_err().iter().map(|d| d.code).collect::<Vec<_>>();
        assert_eq!(codes(merge(&files[..2])), vec![Code::E0703]);
        assert_eq!(codes(merge(&[files[0], files[1], files[1], files[2]])), vec![Code::E0704]);
        let other = shard(2, 3, 7, "fedcba9876543210");
        assert_eq!(codes(merge(&[files[0], files[1], ShardFile { file: 9, text: &other }])), vec![Code::E0702]);
        let cut = &texts[2][..texts[2].len() - 3];
        assert_eq!(codes(merge(&[files[0], files[1], ShardFile { file: 9, text: cut }])), vec![Code::E0701]);
        // A row edited after the sweep (run 5's first value): refused, whatever else matches.
        let edited = texts[2].replacen("\n5,", "\n9,", 1);
        assert_ne!(edited, texts[2]);
        let e = merge(&[files[0], files[1], ShardFile { file: 9, text: &edited }]).unwrap_err();
        assert_eq!(e.iter().map(|d| d.code).collect::<Vec<_>>(), vec![Code::E0701]);
        assert!(e[0].message.contains("not the rows its sweep wrote"), "{}", e[0].message);
        assert_eq!(codes(merge(&[ShardFile { file: 0, text: "x,y\n1,2\n" }])), vec![Code::E0701]);
        assert_eq!(codes(merge(&[])), vec![Code::E0703]);
    }
}
