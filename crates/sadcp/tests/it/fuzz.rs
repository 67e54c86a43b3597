//! Stable-toolchain fuzzing of the three SADCP readers with bolero inside
//! `cargo test`: no panic, errors that name the file and where (line and
//! column, variable, byte offset), and no allocation beyond what the input
//! holds. Seeds: an excerpt of the real WS1501 CSV (`tests/corpus/csv/`),
//! a CODAS NetCDF written from it, and the real WS1501 MATLAB file.
//!
//! The CSV reader skips a damaged row with a diagnostic naming its line;
//! the property checked is that every other row is returned unchanged and
//! the damaged one named or, when the damage leaves a valid row, returned
//! as it reads.

use std::sync::atomic::{AtomicUsize, Ordering};

use ladcp_sadcp::{
    ReadError, SadcpData, UtcTime, read_codas_nc, read_csv, read_mat, write_codas_nc,
};

const ITERATIONS: usize = 4_000;

fn seed_csv() -> Vec<u8> {
    std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/corpus/csv/ws1501_sadcp.csv"
    ))
    .unwrap()
}

fn seed_nc() -> Vec<u8> {
    let data = read_csv(&seed_csv()[..], "seed.csv").unwrap();
    write_codas_nc(&data, 2015, "WS1501", "os75nb").unwrap()
}

fn count(name: &str, n: &AtomicUsize, ok: &AtomicUsize, at_least: usize) {
    let (n, ok) = (n.load(Ordering::Relaxed), ok.load(Ordering::Relaxed));
    eprintln!(
        "fuzz {name}: {n} executions without a panic or a broken property ({ok} read, {} refused with an error)",
        n - ok
    );
    assert!(n >= at_least);
}

/// Properties of any read.
fn check(result: Result<SadcpData, ReadError>, name: &str) -> Option<SadcpData> {
    match result {
        Ok(d) => {
            assert!(d.profiles.windows(2).all(|w| w[0].time < w[1].time));
            for p in &d.profiles {
                assert!(p.cells.windows(2).all(|w| w[0].depth_m < w[1].depth_m));
                assert!(p.duration_s > 0.0 && p.duration_s.is_finite());
                for c in &p.cells {
                    assert!(c.depth_m.is_finite() && c.u_m_s.is_finite() && c.v_m_s.is_finite());
                }
            }
            assert_eq!(d.diagnostics.n_profiles, d.profiles.len());
            Some(d)
        }
        Err(e) => {
            let text = e.to_string();
            assert!(text.starts_with(name), "{text}");
            match e {
                ReadError::CsvLine { line, .. } | ReadError::CsvField { line, .. } => {
                    assert!(line >= 1)
                }
                ReadError::Variable { variable, .. } => assert!(!variable.is_empty()),
                _ => {}
            }
            None
        }
    }
}

/// A row of the long form read by the test's own reading of the format
/// (fields split at commas and trimmed, a missing number empty or `NaN`):
/// time, [lat, lon, duration], and the cell (depth, u, v) unless a fill.
type TestRow = (UtcTime, [f64; 3], Option<[f64; 3]>);

fn test_row(line: &str) -> Option<TestRow> {
    let f: Vec<&str> = line.split(',').map(str::trim).collect();
    if f.len() != 7 {
        return None;
    }
    let num = |t: &str| -> Option<f64> {
        if t.is_empty() || t.eq_ignore_ascii_case("nan") {
            Some(f64::NAN)
        } else {
            t.parse::<f64>().ok().filter(|x| x.is_finite())
        }
    };
    let time = UtcTime::parse_iso8601(f[0]).ok()?;
    let v: Vec<f64> = f[1..].iter().map(|t| num(t)).collect::<Option<_>>()?;
    let duration = if v[5].is_nan() { 300.0 } else { v[5] };
    let ok = (v[0].is_nan() || v[0].abs() <= 90.0)
        && (v[1].is_nan() || (-180.0..=360.0).contains(&v[1]))
        && duration > 0.0;
    let cell = [v[2], v[3], v[4]];
    ok.then_some((
        time,
        [v[0], v[1], duration],
        cell.iter().all(|x| x.is_finite()).then_some(cell),
    ))
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

/// Whether the read returned this row: a profile at its time with its
/// position and duration, holding its cell.
fn returned(d: &SadcpData, row: &TestRow) -> bool {
    let (time, key, cell) = row;
    d.profiles.iter().any(|p| {
        p.time == *time
            && same(p.lat_deg, key[0])
            && same(p.lon_deg, key[1])
            && p.duration_s == key[2]
            && cell.is_none_or(|c| {
                p.cells
                    .iter()
                    .any(|x| x.depth_m == c[0] && x.u_m_s == c[1] && x.v_m_s == c[2])
            })
    })
}

/// One data row of the real excerpt damaged (up to four bytes replaced,
/// never by a line break): the file still reads; every other row is
/// returned unchanged, or named by a diagnostic (a damaged row can make
/// one intact row suspect: the same depth twice in a profile names both,
/// a profile of two rows that disagree names the second), at most one
/// such; the damaged row is named, or it is a valid row by the format and
/// returned as it now reads.
#[test]
fn csv_one_damaged_row_is_named_or_harmless() {
    let seed = seed_csv();
    let clean = read_csv(&seed[..], "s.csv").unwrap();
    assert!(clean.diagnostics.damaged_rows.is_empty());
    let text = std::str::from_utf8(&seed).unwrap();
    let starts: Vec<usize> = std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let header = text.lines().position(|l| l.starts_with("time,")).unwrap();
    let rows: Vec<(usize, TestRow)> = text
        .lines()
        .enumerate()
        .skip(header + 1)
        .map(|(k, l)| (k + 1, test_row(l).expect("seed row")))
        .collect();
    assert!(rows.iter().all(|(_, r)| returned(&clean, r)));
    let (n, named) = (AtomicUsize::new(0), AtomicUsize::new(0));
    bolero::check!()
        .with_iterations(ITERATIONS)
        .with_type::<(u16, Vec<(u8, u8)>)>()
        .for_each(|(pick, edits)| {
            let k = usize::from(*pick) % rows.len();
            let line = rows[k].0;
            let (a, b) = (starts[line - 1], starts[line] - 1);
            let mut bytes = seed.clone();
            for &(at, v) in edits.iter().take(4) {
                let v = if v == b'\n' || v == b'\r' { b'~' } else { v };
                bytes[a + usize::from(at) % (b - a)] = v;
            }
            let d = check(read_csv(&bytes[..], "s.csv"), "s.csv")
                .unwrap_or_else(|| panic!("one damaged row (line {line}) rejected the file"));
            let is_named = |l: usize| {
                d.diagnostics
                    .damaged_rows
                    .iter()
                    .any(|r| r.line == l as u64)
            };
            let mut suspect = 0;
            for (j, (l, row)) in rows.iter().enumerate() {
                if j != k && !returned(&d, row) {
                    assert!(
                        is_named(*l),
                        "line {l} lost without a diagnostic (damage on {line})"
                    );
                    suspect += 1;
                }
            }
            assert!(
                suspect <= 1,
                "{suspect} intact rows named (damage on {line})"
            );
            let damaged = String::from_utf8_lossy(&bytes[a..b]).into_owned();
            if !is_named(line) {
                let row = test_row(&damaged)
                    .unwrap_or_else(|| panic!("invalid row {line} not named: {damaged}"));
                assert!(
                    returned(&d, &row),
                    "row {line} neither named nor returned: {damaged}"
                );
            } else {
                named.fetch_add(1, Ordering::Relaxed);
            }
            n.fetch_add(1, Ordering::Relaxed);
        });
    eprintln!(
        "sadcp csv one damaged row: {} damaged rows named, the others valid and returned",
        named.load(Ordering::Relaxed)
    );
    count("sadcp csv one damaged row", &n, &n, ITERATIONS);
}

/// Byte edits anywhere in a NetCDF or MATLAB file (header, lengths, data)
/// and truncation.
fn binary_target(
    name: &'static str,
    seed: &[u8],
    read: fn(&[u8], &str) -> Result<SadcpData, ReadError>,
) {
    let (n, ok) = (AtomicUsize::new(0), AtomicUsize::new(0));
    bolero::check!()
        .with_iterations(ITERATIONS)
        .with_type::<(Vec<(u32, u8)>, Option<u32>)>()
        .for_each(|(edits, cut)| {
            let mut bytes = seed.to_vec();
            for &(at, v) in edits.iter().take(8) {
                // Half of the edits in the first 512 bytes (the header).
                let at = at as usize;
                let at = if at.is_multiple_of(2) {
                    (at / 2) % 512
                } else {
                    at / 2
                };
                let at = at % bytes.len();
                bytes[at] = v;
            }
            if let Some(c) = cut {
                bytes.truncate(*c as usize % (bytes.len() + 1));
            }
            if check(read(&bytes, name), name).is_some() {
                ok.fetch_add(1, Ordering::Relaxed);
            }
            n.fetch_add(1, Ordering::Relaxed);
        });
    count(name, &n, &ok, ITERATIONS);
}

#[test]
fn codas_netcdf_damaged_anywhere_never_panics() {
    binary_target("codas.nc", &seed_nc(), read_codas_nc);
}

#[test]
fn matlab_damaged_anywhere_never_panics() {
    let seed = std::fs::read(crate::ws1501("WS1501_codas3_sadcp.mat")).unwrap();
    binary_target("ws1501.mat", &seed, read_mat);
}

#[test]
fn arbitrary_bytes_never_panic() {
    let (n, ok) = (AtomicUsize::new(0), AtomicUsize::new(0));
    bolero::check!()
        .with_iterations(ITERATIONS)
        .with_max_len(2048)
        .for_each(|bytes: &[u8]| {
            let mut read = 0;
            read += usize::from(check(read_csv(bytes, "a.csv"), "a.csv").is_some());
            read += usize::from(check(read_codas_nc(bytes, "a.nc"), "a.nc").is_some());
            read += usize::from(check(read_mat(bytes, "a.mat"), "a.mat").is_some());
            ok.fetch_add(read, Ordering::Relaxed);
            n.fetch_add(3, Ordering::Relaxed);
        });
    count("sadcp arbitrary bytes (3 readers)", &n, &ok, 3 * ITERATIONS);
}

/// Set the length of the NetCDF dimension `name` in a classic header.
fn set_dim(bytes: &mut [u8], name: &[u8], len: u32) {
    let mut key = (name.len() as u32).to_be_bytes().to_vec();
    key.extend_from_slice(name);
    while !key.len().is_multiple_of(4) {
        key.push(0);
    }
    let at = bytes
        .windows(key.len())
        .position(|w| w == key.as_slice())
        .expect("dimension in header")
        + key.len();
    bytes[at..at + 4].copy_from_slice(&len.to_be_bytes());
}

/// A header declaring 2^31 - 1 profiles (a corrupt length field, with the
/// file a few KB long) must be an error naming the file, not an attempt to
/// allocate gigabytes.
#[test]
fn netcdf_header_declaring_huge_dimensions_is_an_error() {
    for dim in [&b"time"[..], b"depth_cell"] {
        let mut bytes = seed_nc();
        set_dim(&mut bytes, dim, i32::MAX as u32);
        let e = read_codas_nc(&bytes, "huge.nc").unwrap_err();
        assert!(e.to_string().starts_with("huge.nc"), "{e}");
    }
}

/// A MATLAB element whose length field says 4 GB in a small file is an
/// error at its byte offset.
#[test]
fn matlab_huge_element_length_is_an_error_at_its_offset() {
    let mut bytes = std::fs::read(crate::ws1501("WS1501_codas3_sadcp.mat")).unwrap();
    bytes[132..136].copy_from_slice(&u32::MAX.to_le_bytes());
    match read_mat(&bytes, "huge.mat") {
        Err(ReadError::Mat { offset, .. }) => assert_eq!(offset, 128),
        other => panic!("{:?}", other.map(|d| d.profiles.len())),
    }
}

/// Found by `codas_netcdf_damaged_anywhere_never_panics`: a damaged
/// attribute count made the `netcdf3` crate reserve 19-76 GB for the
/// header's attribute list and abort the process. The reader now walks the
/// header first and refuses counts larger than the file, at their offset.
#[test]
fn regression_huge_attribute_count_is_refused_at_its_offset() {
    let mut bytes = seed_nc();
    // Classic header: magic, numrecs, dimension tag and count, the
    // dimensions; then the global attribute tag and its count.
    let at = bytes
        .windows(4)
        .position(|w| w == [0, 0, 0, 0x0c])
        .expect("attribute tag")
        + 4;
    bytes[at..at + 4].copy_from_slice(&0x4000_0000u32.to_be_bytes());
    let e = read_codas_nc(&bytes, "attrs.nc").unwrap_err();
    assert!(
        e.to_string()
            .contains(&format!("byte {at}: count larger than the file")),
        "{e}"
    );
}
