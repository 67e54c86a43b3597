//! Stable-toolchain fuzzing of the CTD (`.cnv`, CSV) and navigation (CSV,
//! NMEA) readers with bolero inside `cargo test`, seeded from excerpts of
//! the real files kept in `tests/corpus/<target>/`.
//!
//! Properties, for every input: no panic; an error names the file (and the
//! line where one is to blame); every diagnostic's line lies in the file.
//! For a seed with one data line damaged (up to four bytes replaced inside
//! that line, so line numbers stay put): every other line's record is
//! returned unchanged, or a diagnostic names that line. The number of
//! intact records lost is bounded: none for the CSV forms and NMEA (whose
//! readers sort), and for `.cnv` only the scans a bad time stamp shadows.
//!
//! Every target counts its executions; the totals go to docs/reliability.md.

use std::sync::atomic::{AtomicUsize, Ordering};

use ladcp_io::ctd::{CtdSeries, read_ctd};
use ladcp_io::nav::{NavSeries, read_nav};

const CORPUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/corpus/");
const ITERATIONS: usize = 5_000;

/// The seed files of one target, by name.
pub fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(format!("{CORPUS}{target}"))
        .expect("corpus folder")
        .map(|e| e.expect("corpus entry").path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).expect("corpus file"))
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no seeds for {target}");
    files
}

/// Byte ranges of the lines (without their `\n`).
fn line_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            spans.push((start, i));
            start = i + 1;
        }
    }
    spans.push((start, bytes.len()));
    spans
}

/// Replace up to four bytes inside line `line` (0-based among `lines`),
/// never writing a line break: line numbers stay as they were.
fn damage_line(seed: &[u8], span: (usize, usize), edits: &[(u16, u8)]) -> Vec<u8> {
    let mut out = seed.to_vec();
    let (a, b) = span;
    if b > a {
        for &(at, value) in edits.iter().take(4) {
            let value = if value == b'\n' || value == b'\r' {
                b'~'
            } else {
                value
            };
            out[a + usize::from(at) % (b - a)] = value;
        }
    }
    out
}

/// Splice faults that move lines: truncate, insert junk (with line
/// breaks), duplicate or drop a byte range.
fn splice(seed: &[u8], kind: u8, at: u16, len: u16, junk: &[u8]) -> Vec<u8> {
    let n = seed.len();
    let at = usize::from(at) % (n + 1);
    let len = usize::from(len) % 512;
    match kind % 4 {
        0 => seed[..at].to_vec(),
        1 => [&seed[..at], junk, &seed[at..]].concat(),
        2 => {
            let end = (at + len).min(n);
            [&seed[..end], &seed[at..end], &seed[end..]].concat()
        }
        _ => [&seed[..at], &seed[(at + len).min(n)..]].concat(),
    }
}

/// Counts executions of a target and prints the total.
struct Counter(&'static str, AtomicUsize, AtomicUsize);

impl Counter {
    fn new(name: &'static str) -> Self {
        Counter(name, AtomicUsize::new(0), AtomicUsize::new(0))
    }
    fn hit(&self, ok: bool) {
        self.1.fetch_add(1, Ordering::Relaxed);
        if ok {
            self.2.fetch_add(1, Ordering::Relaxed);
        }
    }
    fn report(&self, at_least: usize) {
        let n = self.1.load(Ordering::Relaxed);
        let ok = self.2.load(Ordering::Relaxed);
        eprintln!(
            "fuzz {}: {n} executions without a panic or a broken property ({ok} read, {} refused with an error)",
            self.0,
            n - ok
        );
        assert!(n >= at_least, "{}: only {n} executions", self.0);
    }
}

// ---- CTD ----

/// Properties of any CTD read; `Some(series)` when it read.
fn check_ctd(bytes: &[u8], name: &str) -> Option<CtdSeries> {
    let n_lines = line_spans(bytes).len();
    match read_ctd(bytes, name) {
        Ok(s) => {
            assert!(s.time.windows(2).all(|w| w[0].0 < w[1].0), "times increase");
            assert!(s.pressure_dbar.iter().all(|p| p.is_finite()));
            assert!(s.time.iter().all(|t| t.0.is_finite()));
            for col in [
                &s.temperature_deg_c,
                &s.salinity_psu,
                &s.lat_deg,
                &s.lon_deg,
            ]
            .into_iter()
            .flatten()
            {
                assert_eq!(col.len(), s.time.len());
            }
            for d in &s.diagnostics {
                assert!(d.line >= 1 && d.line <= n_lines, "{d} of {n_lines} lines");
            }
            Some(s)
        }
        Err(e) => {
            let text = e.to_string();
            assert!(
                text.starts_with(name),
                "error does not name the file: {text}"
            );
            None
        }
    }
}

/// The 1-based line numbers of the data lines of a clean seed, with the
/// scan each gave (the clean read drops nothing).
fn ctd_lines(seed: &[u8], name: &str) -> Vec<(usize, f64, f64)> {
    let clean = read_ctd(seed, name).expect("seed reads");
    assert_eq!(clean.dropped_scans(), 0, "{:?}", clean.diagnostics);
    let cnv = name.ends_with(".cnv");
    let mut in_data = false;
    let mut lines = Vec::new();
    for (k, (a, b)) in line_spans(seed).into_iter().enumerate() {
        let l = seed[a..b].trim_ascii();
        if !in_data {
            in_data = if cnv {
                l.starts_with(b"*END*")
            } else {
                l.starts_with(b"time")
            };
            continue;
        }
        if !l.is_empty() {
            lines.push(k + 1);
        }
    }
    assert_eq!(lines.len(), clean.time.len());
    lines
        .into_iter()
        .zip(clean.time.iter().zip(&clean.pressure_dbar))
        .map(|(l, (t, p))| (l, t.0, *p))
        .collect()
}

/// With data line `damaged` changed: every other data line's scan is kept
/// or named by a diagnostic; returns how many were not kept.
fn ctd_intact_kept(s: &CtdSeries, lines: &[(usize, f64, f64)], damaged: usize) -> usize {
    let mut lost = 0;
    for &(line, t, p) in lines.iter().filter(|l| l.0 != damaged) {
        let kept = s
            .time
            .binary_search_by(|x| x.0.total_cmp(&t))
            .is_ok_and(|i| s.pressure_dbar[i] == p);
        if !kept {
            lost += 1;
            assert!(
                s.diagnostics
                    .iter()
                    .any(|d| d.line == line && d.scan_dropped),
                "line {line} lost without a diagnostic (damaged line {damaged})"
            );
        }
    }
    lost
}

fn ctd_one_line_target(target: &'static str, counter: &Counter) {
    for (name, seed) in corpus(target) {
        let lines = ctd_lines(&seed, &name);
        let spans = line_spans(&seed);
        bolero::check!()
            .with_iterations(ITERATIONS / 2)
            .with_type::<(u16, Vec<(u16, u8)>)>()
            .for_each(|(pick, edits)| {
                let (line, _, _) = lines[usize::from(*pick) % lines.len()];
                let bytes = damage_line(&seed, spans[line - 1], edits);
                let s = check_ctd(&bytes, &name);
                if let Some(s) = &s {
                    let lost = ctd_intact_kept(s, &lines, line);
                    // A damaged time later than the following scans' shadows
                    // them (each reported as not increasing); at most the
                    // rest of the excerpt. Otherwise nothing is lost.
                    let shadowed = s
                        .diagnostics
                        .iter()
                        .filter(|d| {
                            matches!(d.defect, ladcp_io::ctd::CtdDefect::TimeNotIncreasing { .. })
                        })
                        .count();
                    assert!(lost <= shadowed, "{lost} lost, {shadowed} shadowed");
                }
                counter.hit(s.is_some());
            });
    }
}

#[test]
fn cnv_one_damaged_line_loses_only_that_scan() {
    let c = Counter::new("cnv one damaged line");
    ctd_one_line_target("cnv", &c);
    c.report(ITERATIONS);
}

#[test]
fn ctd_csv_one_damaged_row_loses_only_that_row() {
    let c = Counter::new("ctd csv one damaged row");
    ctd_one_line_target("ctd_csv", &c);
    c.report(ITERATIONS / 2);
}

#[test]
fn ctd_spliced_and_arbitrary_inputs_never_panic() {
    let c = Counter::new("ctd spliced/arbitrary");
    let seeds: Vec<(String, Vec<u8>)> =
        corpus("cnv").into_iter().chain(corpus("ctd_csv")).collect();
    bolero::check!()
        .with_iterations(ITERATIONS)
        .with_type::<(u8, u16, u16, Vec<u8>)>()
        .for_each(|(kind, at, len, junk)| {
            let (name, seed) = &seeds[usize::from(*kind / 4) % seeds.len()];
            let bytes = if *kind >= 240 {
                junk.clone()
            } else {
                splice(seed, *kind, *at, *len, junk)
            };
            c.hit(check_ctd(&bytes, name).is_some());
        });
    c.report(ITERATIONS);
}

// ---- navigation ----

fn check_nav(bytes: &[u8], name: &str) -> Option<NavSeries> {
    let n_lines = line_spans(bytes).len();
    match read_nav(bytes, name) {
        Ok(s) => {
            assert!(s.time.windows(2).all(|w| w[0].0 < w[1].0), "times increase");
            assert_eq!(s.lat_deg.len(), s.time.len());
            assert_eq!(s.lon_deg.len(), s.time.len());
            assert!(s.lat_deg.iter().all(|x| x.abs() <= 90.0));
            assert!(s.lon_deg.iter().all(|x| (-180.0..180.0).contains(x)));
            for d in &s.diagnostics {
                assert!(d.line >= 1 && d.line <= n_lines, "{d} of {n_lines} lines");
            }
            Some(s)
        }
        Err(e) => {
            let text = e.to_string();
            assert!(
                text.starts_with(name),
                "error does not name the file: {text}"
            );
            None
        }
    }
}

/// Per record line of a clean navigation seed (1-based line, time of day
/// of the record read from its own text, and whether it is an RMC).
fn nav_lines(seed: &[u8]) -> Vec<(usize, f64, bool)> {
    let mut out = Vec::new();
    for (k, (a, b)) in line_spans(seed).into_iter().enumerate() {
        let l = std::str::from_utf8(&seed[a..b]).unwrap().trim();
        let f: Vec<&str> = l.split(',').collect();
        // CSV: `2015-01-12T12:27:05Z`; NMEA: `$GPGGA,060000.00,...`.
        let tod = if l.starts_with('$') {
            f[1]
        } else if l.len() > 20 && l.as_bytes()[10] == b'T' {
            &l[11..19]
        } else {
            continue;
        };
        let digits: String = tod.chars().filter(char::is_ascii_digit).collect();
        let (h, m, s): (f64, f64, f64) = (
            digits[0..2].parse().unwrap(),
            digits[2..4].parse().unwrap(),
            digits[4..6].parse().unwrap(),
        );
        out.push((k + 1, h * 3600.0 + m * 60.0 + s, l.starts_with("$GPRMC")));
    }
    out
}

fn nav_one_line_target(target: &'static str, counter: &Counter) {
    for (name, seed) in corpus(target) {
        let clean = read_nav(&seed, &name).expect("seed reads");
        assert!(clean.diagnostics.is_empty(), "{:?}", clean.diagnostics);
        let lines = nav_lines(&seed);
        let spans = line_spans(&seed);
        bolero::check!()
            .with_iterations(ITERATIONS)
            .with_type::<(u16, Vec<(u16, u8)>)>()
            .for_each(|(pick, edits)| {
                let k = usize::from(*pick) % lines.len();
                let damaged = lines[k].0;
                let bytes = damage_line(&seed, spans[damaged - 1], edits);
                let s = check_nav(&bytes, &name);
                if let Some(s) = &s {
                    for (j, &(line, tod, _)) in lines.iter().enumerate() {
                        // A GGA takes its date from the RMC before it: if that
                        // RMC is the damaged line, the GGA depends on it.
                        let depends = j == k + 1 && lines[k].2;
                        if j == k || depends {
                            continue;
                        }
                        let i = clean
                            .time
                            .iter()
                            .position(|t| (t.0.rem_euclid(86_400.0) - tod).abs() < 1e-3)
                            .expect("seed fix");
                        let t = clean.time[i];
                        let kept = s.time.iter().position(|x| *x == t).is_some_and(|at| {
                            s.lat_deg[at] == clean.lat_deg[i] && s.lon_deg[at] == clean.lon_deg[i]
                        });
                        assert!(
                            kept || s.diagnostics.iter().any(|d| d.line == line),
                            "line {line} lost or changed without a diagnostic (damaged line {damaged})"
                        );
                    }
                }
                counter.hit(s.is_some());
            });
    }
}

#[test]
fn nmea_one_damaged_sentence_loses_at_most_that_fix() {
    let c = Counter::new("nmea one damaged sentence");
    nav_one_line_target("nmea", &c);
    c.report(ITERATIONS);
}

#[test]
fn nav_csv_one_damaged_row_loses_only_that_row() {
    let c = Counter::new("nav csv one damaged row");
    nav_one_line_target("nav_csv", &c);
    c.report(ITERATIONS);
}

#[test]
fn nav_spliced_and_arbitrary_inputs_never_panic() {
    let c = Counter::new("nav spliced/arbitrary");
    let seeds: Vec<(String, Vec<u8>)> = corpus("nmea")
        .into_iter()
        .chain(corpus("nav_csv"))
        .collect();
    bolero::check!()
        .with_iterations(ITERATIONS)
        .with_type::<(u8, u16, u16, Vec<u8>)>()
        .for_each(|(kind, at, len, junk)| {
            let (name, seed) = &seeds[usize::from(*kind / 4) % seeds.len()];
            let bytes = if *kind >= 240 {
                junk.clone()
            } else {
                splice(seed, *kind, *at, *len, junk)
            };
            c.hit(check_nav(&bytes, name).is_some());
        });
    c.report(ITERATIONS);
}

// ---- regressions found by the targets above ----

/// Found by `ctd_csv_one_damaged_row_loses_only_that_row`: a `"` written
/// into row 19 opened a quoted field that swallowed row 20 without a
/// diagnostic for it. Now the row with the quote alone is reported.
#[test]
fn regression_stray_quote_loses_only_its_row() {
    for (target, read) in [("ctd_csv", true), ("nav_csv", false)] {
        for (name, seed) in corpus(target) {
            let spans = line_spans(&seed);
            let (a, _) = spans[18];
            let mut bytes = seed.clone();
            bytes[a + 3] = b'"';
            let text = std::str::from_utf8(&seed).unwrap();
            let n_rows = text
                .lines()
                .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
                .count()
                - 1;
            let (kept, lines): (usize, Vec<usize>) = if read {
                let s = read_ctd(&bytes, &name).unwrap();
                (s.time.len(), s.diagnostics.iter().map(|d| d.line).collect())
            } else {
                let s = read_nav(&bytes, &name).unwrap();
                (s.time.len(), s.diagnostics.iter().map(|d| d.line).collect())
            };
            assert_eq!(kept, n_rows - 1, "{name}");
            assert_eq!(lines, vec![19], "{name}");
        }
    }
}

/// A `.cnv` header naming column 4 x 10^12 (a bit flip in a digit) must be
/// refused at its line, not size a vector of that many names.
#[test]
fn regression_huge_column_index_is_a_header_error() {
    let (name, seed) = &corpus("cnv")[0];
    let text = String::from_utf8_lossy(seed).replacen("# name 1 =", "# name 4000000000001 =", 1);
    let e = read_ctd(text.as_bytes(), name).unwrap_err();
    assert!(
        matches!(e, ladcp_io::ctd::CtdError::BadHeader { .. }),
        "{e}"
    );
    let line = text
        .lines()
        .position(|l| l.contains("4000000000001"))
        .unwrap()
        + 1;
    assert!(e.to_string().contains(&format!("line {line}:")), "{e}");
}

/// Found by `ctd_spliced_and_arbitrary_inputs_never_panic`: a time whose
/// offset is four bytes but not four ASCII characters (`-1\u{e9}1`, from a
/// damaged byte read lossily) made `UtcTime::parse_iso8601` slice inside a
/// character and panic. Now the row is reported as a bad time.
#[test]
fn regression_non_ascii_time_offset_is_a_bad_row() {
    assert!(ladcp_units::UtcTime::parse_iso8601("2018-08-20T07:33:00-1\u{e9}1").is_err());
    let csv = "time,pressure_dbar\n2018-08-20T07:33:00Z,3\n2018-08-20T07:33:01-1\u{e9}1,4\n2018-08-20T07:33:02Z,5\n";
    let s = read_ctd(csv.as_bytes(), "offset.csv").unwrap();
    assert_eq!(s.pressure_dbar, vec![3.0, 5.0]);
    assert_eq!(s.diagnostics.len(), 1);
    assert_eq!(s.diagnostics[0].line, 3);
}
