//! Reliability of the driver: faults injected into copies of the example
//! cruise's files go through the real pipeline (intact data used, the
//! defect reported with where it is), `cruise.toml` is fuzzed, and the
//! `ladcp process` / `ladcp heading` processes are killed at random points
//! (the output folder then holds only complete files, and a rerun with
//! `--force` completes it).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use ladcp::config::{Cruise, HeadingModel};
use ladcp::pipeline::{CastOutcome, Verbosity, process_all, read_all, read_cruise_inputs};
use ladcp_compass::{HeadingCorrection, NoCorrection};

pub(crate) const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/example/");

/// A scratch folder, emptied.
pub(crate) fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("rel-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Copy the example's files of `casts` (ids like "001") with nav and SADCP
/// into `dir` and write a `cruise.toml` naming them (figures and NetCDF off
/// unless `products`).
pub(crate) fn example_copy(dir: &Path, casts: &[&str], products: bool) -> PathBuf {
    for sub in ["raw", "ctd", "nav", "sadcp"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let copy = |rel: &str| std::fs::copy(format!("{EXAMPLE}{rel}"), dir.join(rel)).unwrap();
    copy("nav/nav.csv");
    copy("sadcp/sadcp.nc");
    // Two or three casts are fewer than the running-mean window, so the
    // default apply rule would record their corrections without applying
    // them; `always` keeps every output (Table 2 rows too) in the tests.
    let mut toml = String::from(
        "[cruise]\nname = \"EXAMPLE\"\n[nav]\npath = \"nav/nav.csv\"\n[sadcp]\npath = \"sadcp/sadcp.nc\"\n[heading]\napply = \"always\"\n",
    );
    if !products {
        toml.push_str("[output]\nnetcdf = false\nfigures = false\n");
    }
    for id in casts {
        let n: u32 = id.parse().unwrap();
        let ctd = if n % 2 == 1 { "cnv" } else { "csv" };
        copy(&format!("raw/{id}_dn.000"));
        copy(&format!("ctd/{id}.{ctd}"));
        toml.push_str(&format!(
            "[[cast]]\nid = \"{id}\"\ndown = \"raw/{id}_dn.000\"\nctd = \"ctd/{id}.{ctd}\"\ngroup = \"A\"\n"
        ));
    }
    let path = dir.join("cruise.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

/// Run the pipeline (no correction) on a cruise file.
fn run(cruise: &Path) -> Vec<CastOutcome> {
    let cruise = Cruise::load(cruise).unwrap();
    let inputs = read_cruise_inputs(&cruise).unwrap();
    let files = read_all(&cruise);
    process_all(
        &cruise,
        &inputs,
        &files,
        |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>,
        "process",
        Verbosity::Quiet,
    )
}

fn ok(o: &CastOutcome) -> &ladcp_shear::CastResult {
    match &o.result {
        Ok(r) => r,
        Err(e) => panic!("cast {} failed: {e}", o.config.id),
    }
}

/// The clean run of cast 001: the reference for the faulty ones.
fn clean_001() -> (usize, Vec<u8>) {
    let dir = scratch("clean");
    let out = run(&example_copy(&dir, &["001"], false));
    let n = ok(&out[0]).summary.n_ensembles;
    assert!(out[0].defects.is_empty(), "{:?}", out[0].defects);
    let bytes = std::fs::read(dir.join("raw/001_dn.000")).unwrap();
    (n, bytes)
}

/// Ensemble byte ranges of a clean PD0 file.
pub(crate) fn records(bytes: &[u8]) -> Vec<(usize, usize)> {
    let d = ladcp_rdi::decode(bytes);
    assert_eq!(d.counts.defects(), 0);
    let starts: Vec<usize> = d.ensembles.iter().map(|e| e.offset as usize).collect();
    starts
        .iter()
        .zip(starts.iter().skip(1).chain(std::iter::once(&bytes.len())))
        .map(|(&a, &b)| (a, b))
        .collect()
}

/// Damage cast 001's PD0 file with `f` and run the pipeline on it.
fn with_pd0(name: &str, f: impl Fn(&[u8], &[(usize, usize)]) -> Vec<u8>) -> CastOutcome {
    let dir = scratch(name);
    let cruise = example_copy(&dir, &["001"], false);
    let path = dir.join("raw/001_dn.000");
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, f(&bytes, &records(&bytes))).unwrap();
    run(&cruise).remove(0)
}

/// The byte offsets named by the cast's PD0 defects.
fn defect_offsets(o: &CastOutcome) -> Vec<u64> {
    o.defects
        .iter()
        .filter_map(|d| d.split("byte ").nth(1)?.split(':').next()?.parse().ok())
        .collect()
}

#[test]
fn pd0_faults_keep_every_intact_ensemble_and_say_where() {
    let (n, _) = clean_001();
    // Truncated inside the last ensemble: one ensemble fewer, reported at
    // its start.
    let o = with_pd0("trunc", |b, r| b[..r[r.len() - 1].0 + 100].to_vec());
    assert_eq!(ok(&o).summary.n_ensembles, n - 1);
    let last = with_pd0("trunc-at", |b, r| b[..r[r.len() - 1].0].to_vec());
    assert_eq!(ok(&last).summary.n_ensembles, n - 1);
    assert!(last.defects.is_empty(), "a cut at a boundary is clean");
    let start = records(&std::fs::read(format!("{EXAMPLE}raw/001_dn.000")).unwrap());
    assert_eq!(defect_offsets(&o), vec![start[start.len() - 1].0 as u64]);

    // Bit flips inside three ensembles: those three are dropped (bad
    // checksum), each reported at its offset; all others kept.
    let hit = [50usize, 300, 600];
    let o = with_pd0("flip", |b, r| {
        let mut b = b.to_vec();
        for &k in &hit {
            b[r[k].0 + 200] ^= 0x10;
        }
        b
    });
    assert_eq!(ok(&o).summary.n_ensembles, n - 3);
    let want: Vec<u64> = hit.iter().map(|&k| start[k].0 as u64).collect();
    assert_eq!(defect_offsets(&o), want, "{:?}", o.defects);

    // Junk between two ensembles: nothing lost, the junk reported where it is.
    let o = with_pd0("junk", |b, r| {
        [
            &b[..r[400].0],
            &[0x7f_u8, 0x7f, 0x55, 0x13][..],
            &vec![0xa5; 333],
            &b[r[400].0..],
        ]
        .concat()
    });
    assert_eq!(ok(&o).summary.n_ensembles, n);
    assert_eq!(
        defect_offsets(&o),
        vec![start[400].0 as u64],
        "{:?}",
        o.defects
    );
}

#[test]
fn duplicated_and_out_of_order_ensembles_do_not_change_the_profile() {
    let dir = scratch("dup-clean");
    let clean = run(&example_copy(&dir, &["001"], false)).remove(0);
    let clean_p = ok(&clean).final_profile().clone();
    for (name, swap) in [("dup", false), ("swap", true)] {
        let o = with_pd0(name, |b, r| {
            let mut out = b[..r[200].1].to_vec();
            if swap {
                // Ensembles 201 and 202 in the wrong order.
                out.extend_from_slice(&b[r[202].0..r[202].1]);
                out.extend_from_slice(&b[r[201].0..r[201].1]);
                out.extend_from_slice(&b[r[203].0..]);
            } else {
                // Ensemble 200 written twice.
                out.extend_from_slice(&b[r[200].0..]);
            }
            out
        });
        let r = ok(&o);
        let p = r.final_profile();
        assert_eq!(p.depth_m, clean_p.depth_m, "{name}");
        // A repeated or swapped ensemble among ~800 moves a cell mean by
        // a fraction of its noise: under 1 cm/s.
        let worst = p
            .u_m_s
            .iter()
            .zip(&clean_p.u_m_s)
            .chain(p.v_m_s.iter().zip(&clean_p.v_m_s))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 0.01,
            "{name}: changed by {worst} m/s; log {:?}",
            r.log
        );
    }
}

/// Damage cast 002's CTD CSV (`time,pressure_dbar,...`) with `f`.
fn with_ctd(name: &str, f: impl Fn(&str) -> String) -> CastOutcome {
    let dir = scratch(name);
    let cruise = example_copy(&dir, &["002"], false);
    let path = dir.join("ctd/002.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, f(&text)).unwrap();
    run(&cruise).remove(0)
}

#[test]
fn ctd_clock_jump_and_a_ctd_that_stops_mid_cast() {
    let dir = scratch("ctd-clean");
    let clean = run(&example_copy(&dir, &["002"], false)).remove(0);
    let clean_r = ok(&clean);
    // The CTD clock jumps back 60 s at line 1000 (1 Hz scans): the 60 scans
    // that repeat earlier times are dropped, each reported at its line.
    let o = with_ctd("jump", |t| {
        t.lines()
            .enumerate()
            .map(|(k, l)| {
                if k + 1 >= 1000 && !l.starts_with('#') {
                    let (time, rest) = l.split_once(',').unwrap();
                    let t = ladcp_units::UtcTime::parse_iso8601(time).unwrap() - 60.0;
                    format!("{},{rest}\n", t.to_iso8601())
                } else {
                    format!("{l}\n")
                }
            })
            .collect()
    });
    let r = ok(&o);
    let dropped: Vec<&String> = o
        .defects
        .iter()
        .filter(|d| d.contains("is not after"))
        .collect();
    assert_eq!(
        dropped.len(),
        60,
        "{:?}",
        &o.defects[..o.defects.len().min(3)]
    );
    assert!(dropped[0].contains("002.csv: line 1000:"), "{}", dropped[0]);
    assert!((r.summary.max_depth_m - clean_r.summary.max_depth_m).abs() < 5.0);

    // The CTD stops at 55 % of the cast, deep: it does not cover the
    // LADCP's in-water period, and the cast fails naming the file and why.
    let stops = |t: &str| {
        let n = t.lines().count();
        t.lines()
            .take(n * 55 / 100)
            .map(|l| format!("{l}\n"))
            .collect::<String>()
    };
    let o = with_ctd("stops", stops);
    let Err(e) = &o.result else {
        panic!("a CTD that stops mid-cast fails the cast")
    };
    assert!(
        matches!(e, ladcp::pipeline::CastFailure::Coverage { .. }),
        "{e:?}"
    );
    let e = e.to_string();
    assert!(
        e.contains("ctd/002.csv") && e.contains("does not cover the LADCP's in-water period"),
        "{e}"
    );
    assert!(e.contains("ends at") && e.contains("[checks] force"), "{e}");
}

/// `[checks] force = true`: the CTD that stops mid-cast is processed where
/// it covers the cast, the coverage failure a warning naming the file.
#[test]
fn a_forced_ctd_that_stops_mid_cast_is_processed_with_a_warning() {
    let dir = scratch("ctd-forced");
    let cruise = example_copy(&dir, &["002"], false);
    let clean = run(&cruise).remove(0);
    let clean_r = ok(&clean);
    let mut toml = std::fs::read_to_string(&cruise).unwrap();
    toml.push_str("[checks]\nforce = true\n");
    std::fs::write(&cruise, toml).unwrap();
    let path = dir.join("ctd/002.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let n = text.lines().count();
    let cut: String = text
        .lines()
        .take(n * 55 / 100)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&path, cut).unwrap();
    let o = run(&cruise).remove(0);
    let r = ok(&o);
    // The deepest point comes from the CTD, so it cannot exceed the clean
    // one (1 m: the clock offset estimated from a shorter record).
    assert!(r.summary.max_depth_m <= clean_r.summary.max_depth_m + 1.0);
    assert_eq!(o.sources.warnings.len(), 1, "{:?}", o.sources.warnings);
    let w = &o.sources.warnings[0];
    assert!(
        w.contains("ctd/002.csv") && w.contains("does not cover"),
        "{w}"
    );
}

/// A binned CTD profile (the real AB1705 `*_profile_*.cnv`: 1 dbar bins of
/// the down- and up-cast) in place of the time series fails its cast, and
/// only its cast: the run exits 3, naming the file.
#[test]
fn a_binned_ctd_profile_fails_its_cast() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/casts/AB1705_004");
    if !data.join("AB1705_profile_004.cnv").exists() {
        eprintln!("skipped: {} not found", data.display());
        return;
    }
    let dir = scratch("binned");
    let d = data.display();
    let toml = format!(
        "[cruise]\nname = \"AB\"\n[output]\nnetcdf = false\nfigures = false\n\
         [[cast]]\nid = \"good\"\ndown = \"{d}/AB1705_004_01m.000\"\nctd = \"{d}/AB1705_time_004.cnv\"\n\
         [[cast]]\nid = \"binned\"\ndown = \"{d}/AB1705_004_01m.000\"\nctd = \"{d}/AB1705_profile_004.cnv\"\n"
    );
    std::fs::write(dir.join("cruise.toml"), toml).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_ladcp"))
        .args(["process", "cruise.toml", "--out", out.to_str().unwrap()])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let binned = summary.lines().find(|l| l.starts_with("binned,")).unwrap();
    assert!(
        binned.contains("failed")
            && binned.contains("AB1705_profile_004.cnv")
            && binned.contains("looks binned"),
        "{binned}"
    );
    assert!(
        summary
            .lines()
            .any(|l| l.starts_with("good,") && l.contains(",ok,"))
    );
}

/// Navigation that ends before a cast does: the cast is processed (bottom
/// track) with a warning naming the file and the uncovered end.
#[test]
fn navigation_that_ends_before_the_cast_is_a_warning() {
    let dir = scratch("navshort");
    let cruise = example_copy(&dir, &["001"], false);
    let clean = run(&cruise).remove(0);
    let end = ok(&clean).summary.end_time;
    let nav = std::fs::read_to_string(dir.join("nav/nav.csv")).unwrap();
    let kept: String = nav
        .lines()
        .filter(
            |l| match ladcp_units::UtcTime::parse_iso8601(l.split(',').next().unwrap()) {
                Ok(t) => t.0 < end.0 - 300.0,
                Err(_) => true,
            },
        )
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("nav/nav.csv"), kept).unwrap();
    let o = run(&cruise).remove(0);
    ok(&o);
    let w: Vec<&String> = o
        .sources
        .warnings
        .iter()
        .filter(|w| w.contains("navigation file"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", o.sources.warnings);
    assert!(
        w[0].contains("nav/nav.csv") && w[0].contains("before the cast end"),
        "{}",
        w[0]
    );
}

#[test]
fn a_navigation_gap_over_the_cast_is_reported_and_bottom_track_used() {
    let dir = scratch("navgap");
    let cruise = example_copy(&dir, &["001"], false);
    let clean = run(&cruise).remove(0);
    let end = ok(&clean).summary.end_time;
    let nav = std::fs::read_to_string(dir.join("nav/nav.csv")).unwrap();
    let kept: String = nav
        .lines()
        .filter(
            |l| match ladcp_units::UtcTime::parse_iso8601(l.split(',').next().unwrap()) {
                // No fix from 200 s before the end of the cast to 20 min after.
                Ok(t) => t.0 < end.0 - 200.0 || t.0 > end.0 + 1200.0,
                Err(_) => true,
            },
        )
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("nav/nav.csv"), kept).unwrap();
    let o = run(&cruise).remove(0);
    let r = ok(&o);
    assert!(
        r.log
            .iter()
            .any(|e| matches!(e, ladcp_shear::LogEvent::NavigationUnusable { .. })),
        "the log names the navigation problem: {:?}",
        r.log
    );
    assert!(
        r.final_profile()
            .u_m_s
            .iter()
            .all(|u| u.is_finite() && u.abs() < 5.0)
    );
}

/// Every SADCP cell flagged: the heading fit has nothing to compare, and
/// says so per cast instead of fitting noise. (Regression: the windows came
/// back `Ok` with no cells, the search returned the grid corner (-70, -70)
/// degrees, and `fit_headings` applied it to every profile.)
#[test]
fn sadcp_with_every_cell_flagged_fits_nothing_and_says_why() {
    let dir = scratch("flagged");
    let cruise_path = example_copy(&dir, &["001", "002"], false);
    let nc = std::fs::read(dir.join("sadcp/sadcp.nc")).unwrap();
    let mut data = ladcp_sadcp::read_codas_nc(&nc, "sadcp.nc").unwrap();
    let n_cells = data.diagnostics.n_good_cells;
    for p in &mut data.profiles {
        p.cells.clear();
    }
    let flagged = ladcp_sadcp::write_codas_nc(&data, 2018, "EXAMPLE", "os150").unwrap();
    std::fs::write(dir.join("sadcp/sadcp.nc"), flagged).unwrap();
    let cruise = Cruise::load(&cruise_path).unwrap();
    let inputs = read_cruise_inputs(&cruise).unwrap();
    let s = inputs.sadcp.as_ref().unwrap();
    assert!(n_cells > 0);
    assert_eq!(s.diagnostics.n_good_cells, 0);
    assert_eq!(s.diagnostics.n_all_flagged_profiles, s.profiles.len());
    let before = run(&cruise_path);
    match ladcp::pipeline::fit_headings(&cruise, &inputs, &before) {
        Ok(fit) => {
            assert!(
                fit.applied.iter().all(Option::is_none),
                "a correction fitted to no data"
            );
            assert!(
                fit.windows.iter().all(|w| w.is_err()),
                "windows without cells"
            );
        }
        Err(e) => assert!(!format!("{e:#}").is_empty()),
    }
}

/// The example's SADCP as the CSV long form with one row damaged: the
/// driver reads every other row and names the damaged one, with its file
/// and line, in the cruise's input defects.
#[test]
fn a_damaged_sadcp_csv_row_is_skipped_and_named() {
    let dir = scratch("sadcp-csv");
    let cruise_path = example_copy(&dir, &["001"], false);
    let nc = std::fs::read(dir.join("sadcp/sadcp.nc")).unwrap();
    let clean = ladcp_sadcp::read_codas_nc(&nc, "sadcp.nc").unwrap();
    let mut csv = Vec::new();
    ladcp_sadcp::write_csv(&clean, &mut csv).unwrap();
    let mut lines: Vec<String> = String::from_utf8(csv)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    // Line 100 (a cell row): its u becomes `0.1.2`.
    let mut fields: Vec<&str> = lines[99].split(',').collect();
    fields[4] = "0.1.2";
    lines[99] = fields.join(",");
    std::fs::write(dir.join("sadcp/sadcp.csv"), lines.join("\n") + "\n").unwrap();
    let toml = std::fs::read_to_string(&cruise_path)
        .unwrap()
        .replace("sadcp/sadcp.nc", "sadcp/sadcp.csv");
    std::fs::write(&cruise_path, toml).unwrap();
    let inputs = read_cruise_inputs(&Cruise::load(&cruise_path).unwrap()).unwrap();
    let s = inputs.sadcp.as_ref().unwrap();
    assert_eq!(s.profiles.len(), clean.profiles.len());
    assert_eq!(
        s.diagnostics.n_good_cells,
        clean.diagnostics.n_good_cells - 1
    );
    let named: Vec<&String> = inputs
        .defects
        .iter()
        .filter(|d| d.contains("sadcp.csv: line 100: column `u_m_s`: bad value '0.1.2'"))
        .collect();
    assert_eq!(named.len(), 1, "{:?}", inputs.defects);
    // `ladcp process` keeps it in the cruise's input log.
    let out = dir.join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_ladcp"))
        .args(["-q", "process"])
        .arg(&cruise_path)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success(), "{status}");
    let log = std::fs::read_to_string(out.join("logs/inputs.log")).unwrap();
    assert!(
        log.lines()
            .any(|l| l.starts_with("input defect: ") && l.contains("line 100")),
        "{log}"
    );
    assert!(log.ends_with("1 input defects\n"), "{log}");
}

/// SADCP that ends 5 minutes before the cast does, inside the comparison
/// windows (the cast's first and last `window_minutes`): `ladcp heading`
/// fits with what there is and warns, naming the file and the window, in
/// the cast's log.
#[test]
fn sadcp_that_does_not_cover_a_window_is_a_warning() {
    let dir = scratch("sadcp-short");
    let cruise_path = example_copy(&dir, &["001"], false);
    let end = ok(&run(&cruise_path).remove(0)).summary.end_time;
    let nc = std::fs::read(dir.join("sadcp/sadcp.nc")).unwrap();
    let mut data = ladcp_sadcp::read_codas_nc(&nc, "sadcp.nc").unwrap();
    data.profiles.retain(|p| p.time.0 <= end.0 - 300.0);
    let mut csv = Vec::new();
    ladcp_sadcp::write_csv(&data, &mut csv).unwrap();
    std::fs::write(dir.join("sadcp/sadcp.csv"), csv).unwrap();
    let toml = std::fs::read_to_string(&cruise_path)
        .unwrap()
        .replace("sadcp/sadcp.nc", "sadcp/sadcp.csv");
    std::fs::write(&cruise_path, toml).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_ladcp"))
        .arg("heading")
        .arg(&cruise_path)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = std::fs::read_to_string(out.join("logs/001.log")).unwrap();
    let warnings = log.split_once("# warnings (").unwrap().1;
    let line = warnings
        .lines()
        .find(|l| l.contains("SADCP file") && l.contains("window at the cast end"))
        .unwrap_or_else(|| panic!("{log}"));
    assert!(
        line.contains("sadcp/sadcp.csv")
            && line.contains("window at the cast end")
            && line.contains("does not cover"),
        "{line}"
    );
    // The example's 20-minute casts are shorter than two windows, so the
    // window at the start reaches into the missing minutes as well.
    assert_eq!(
        warnings
            .lines()
            .filter(|l| l.contains("SADCP file"))
            .count(),
        2,
        "{warnings}"
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("warning: cast 001: SADCP file"), "{stderr}");
}

// ---- cruise.toml ----

#[test]
fn cruise_toml_fuzz_never_panics_and_errors_say_where() {
    let dir = scratch("toml");
    let seed_path = example_copy(&dir, &["001", "002"], false);
    let seed = std::fs::read_to_string(&seed_path).unwrap();
    let n = std::sync::atomic::AtomicUsize::new(0);
    bolero::check!()
        .with_iterations(3_000)
        .with_type::<(Vec<(u16, u8)>, u16, Option<u16>)>()
        .for_each(|(edits, at, cut)| {
            let mut b = seed.clone().into_bytes();
            for &(i, v) in edits.iter().take(4) {
                let i = usize::from(i) % b.len();
                // ASCII, so that most mutations stay UTF-8 text.
                b[i] = v & 0x7f;
            }
            if let Some(c) = cut {
                b.truncate(usize::from(*c) % (b.len() + 1));
            }
            let _ = at;
            let Ok(text) = String::from_utf8(b) else {
                return;
            };
            if let Err(e) = Cruise::parse(&seed_path, &text) {
                let shown = e.to_string();
                assert!(
                    shown.starts_with(&seed_path.display().to_string()),
                    "{shown}"
                );
                if let Some(line) = e.line {
                    assert!(
                        line >= 1 && line <= text.lines().count().max(1) + 1,
                        "{shown}"
                    );
                }
            }
            n.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        });
    let n = n.into_inner();
    eprintln!("fuzz cruise.toml: {n} executions (valid UTF-8) without a panic");
    assert!(n > 1_000);
}

// ---- killed processes ----

/// What a complete product is: a CSV with the header of its kind and at
/// least one row, each row with as many fields as the header; a log that
/// names its cast; a NetCDF that `netcdf3` reads in full; a PNG from its
/// signature to its IEND chunk; an SVG closed by `</svg>`; a TOML that
/// parses. A killed process cannot remove the temporary file it was
/// writing (`.<name>.tmp-<pid>-<n>`, never renamed to a product name): those
/// are allowed after a kill (`temporaries_allowed`) and must be gone after
/// a rerun with `--force`. Returns the number of complete products.
fn assert_complete(dir: &Path, temporaries_allowed: bool) -> usize {
    let mut n = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") {
                assert!(temporaries_allowed, "temporary file left: {}", p.display());
                continue;
            }
            n += 1;
            let bytes = std::fs::read(&p).unwrap();
            let ext = p.extension().map(|e| e.to_string_lossy().into_owned());
            match ext.as_deref() {
                Some("csv") => {
                    let text = std::str::from_utf8(&bytes).unwrap();
                    let mut lines = text.lines();
                    let header = lines.next().unwrap_or_default();
                    let want = match p.parent().unwrap().file_name().unwrap().to_str() {
                        Some("profiles") => "depth_m,u_m_s,v_m_s,u_err_m_s,v_err_m_s",
                        Some("fields") => "a_deg,b_deg,err_m_s",
                        _ => match name.as_str() {
                            "summary.csv" => "cast,start_time,end_time,lat,lon,max_depth_m",
                            "heading.csv" => "cast,a_deg,b_deg,amplitude_deg,phase_deg",
                            "table2.csv" => "group,when,n_casts,n_cells",
                            _ => panic!("unexpected table {}", p.display()),
                        },
                    };
                    assert!(header.starts_with(want), "{}: header {header}", p.display());
                    assert!(
                        text.ends_with('\n'),
                        "{} does not end its last row",
                        p.display()
                    );
                    let cols = header.split(',').count();
                    let rows: Vec<&str> = lines.collect();
                    assert!(!rows.is_empty(), "{} has no rows", p.display());
                    for r in rows {
                        // Only the summary's error text may be quoted.
                        if !r.contains('"') {
                            assert_eq!(r.split(',').count(), cols, "{}: {r}", p.display());
                        }
                    }
                }
                Some("log") if p.ends_with("logs/inputs.log") => assert!(
                    bytes.starts_with(b"cruise ") && bytes.ends_with(b" input defects\n"),
                    "{}",
                    p.display()
                ),
                // The heading fit's log: its header, then per group the
                // model chosen and per cast the decision, each a complete line.
                Some("log") if p.ends_with("logs/heading.log") => {
                    let text = std::str::from_utf8(&bytes).unwrap();
                    let mut lines = text.lines();
                    assert!(
                        text.ends_with('\n')
                            && lines
                                .next()
                                .is_some_and(|l| l.starts_with("heading fit, model "))
                            && lines.all(|l| l.starts_with("cast ") || l.starts_with("group ")),
                        "{}",
                        p.display()
                    )
                }
                Some("log") => assert!(bytes.starts_with(b"cast "), "{}", p.display()),
                Some("nc") => {
                    let mut r = netcdf3::FileReader::open(&p).unwrap();
                    let names = r.data_set().get_var_names();
                    assert!(!names.is_empty());
                    for v in names {
                        r.read_var(&v)
                            .unwrap_or_else(|e| panic!("{}: {v}: {e:?}", p.display()));
                    }
                }
                Some("png") => {
                    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{}", p.display());
                    assert!(bytes.ends_with(b"IEND\xaeB`\x82"), "{} is cut", p.display());
                }
                Some("svg") => assert!(
                    std::str::from_utf8(&bytes)
                        .unwrap()
                        .trim_end()
                        .ends_with("</svg>"),
                    "{} is cut",
                    p.display()
                ),
                Some("toml") => {
                    toml::from_str::<toml::Table>(std::str::from_utf8(&bytes).unwrap()).unwrap();
                }
                Some("html") => assert!(
                    std::str::from_utf8(&bytes).unwrap().contains("</html>"),
                    "{} is cut",
                    p.display()
                ),
                _ => {}
            }
        }
    }
    n
}

/// Kill `ladcp <command>` at `kills` times (ms, from a fixed seed) and
/// check the folder after each; then rerun with `--force` to the end.
fn kill_and_rerun(command: &str, casts: &[&str], kills: usize, span_ms: u64) {
    let dir = scratch(&format!("kill-{command}-{}", casts.len()));
    let cruise = example_copy(&dir, casts, true);
    let out = dir.join("out");
    let spawn = |force: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ladcp"));
        c.arg(command).arg(&cruise).arg("--out").arg(&out).arg("-q");
        if force {
            c.arg("--force");
        }
        c.stdout(std::process::Stdio::null());
        c.stderr(std::process::Stdio::null());
        c.spawn().unwrap()
    };
    let mut state: u64 = 0x5eed_0010;
    let mut killed_with_files = 0;
    for k in 0..kills {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // Spread over the run: the k-th of `kills` equal slices, jittered.
        let slice = span_ms / kills as u64;
        let at = Duration::from_millis(k as u64 * slice + (state >> 33) % slice.max(1));
        let mut child = spawn(true);
        let t0 = Instant::now();
        while t0.elapsed() < at {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = child.kill();
        let _ = child.wait();
        if out.is_dir() && assert_complete(&out, true) > 0 {
            killed_with_files += 1;
        }
    }
    let status = spawn(true).wait().unwrap();
    assert!(status.success(), "rerun: {status}");
    let n = assert_complete(&out, false);
    if command == "report" {
        // The index and one page per cast.
        assert!(out.join("index.html").is_file());
        let pages = std::fs::read_dir(out.join("casts")).unwrap().count();
        assert_eq!(pages, casts.len());
    } else {
        let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
        assert_eq!(summary.lines().count(), 1 + casts.len());
    }
    eprintln!(
        "kill {command}: {kills} kills ({killed_with_files} left files, all complete), rerun wrote {n} complete files"
    );
}

#[test]
fn killed_process_leaves_only_complete_files_and_a_rerun_completes() {
    // Two casts take about 2 s in the dev profile; kills fall in 0-2.4 s.
    kill_and_rerun("process", &["001", "011"], 4, 2400);
}

#[test]
fn killed_heading_leaves_only_complete_files_and_a_rerun_completes() {
    // Three casts take about 6 s; kills fall in 0-6 s.
    kill_and_rerun("heading", &["001", "002", "011"], 4, 6000);
}

#[test]
fn killed_report_leaves_only_complete_files_and_a_rerun_completes() {
    // Two casts: process, heading fit, corrected pass and the pages take
    // about 4 s; kills fall in 0-4.8 s.
    kill_and_rerun("report", &["001", "002"], 4, 4800);
}

/// The long variant (10 kills on the whole example cruise for each
/// command, about 3 minutes) runs when `LADCP_LONG_KILL_TEST=1` is set:
/// `LADCP_LONG_KILL_TEST=1 cargo test -p ladcp --test it killed_whole`.
#[test]
fn killed_whole_example_ten_times_each() {
    if std::env::var_os("LADCP_LONG_KILL_TEST").is_none() {
        return;
    }
    let all: Vec<String> = (1..=12).map(|k| format!("{k:03}")).collect();
    let ids: Vec<&str> = all.iter().map(String::as_str).collect();
    kill_and_rerun("process", &ids, 10, 12_000);
    kill_and_rerun("heading", &ids, 10, 30_000);
}

// ---- bounded memory ----

pub(crate) fn vm_hwm_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

/// Real ensembles repeated until `left` bytes have been handed out: a
/// long PD0 stream that never exists on disk or in memory.
struct Repeat<'a> {
    record: &'a [u8],
    at: usize,
    left: u64,
}

impl std::io::Read for Repeat<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = buf
            .len()
            .min(self.record.len() - self.at)
            .min(usize::try_from(self.left).unwrap_or(usize::MAX));
        buf[..n].copy_from_slice(&self.record[self.at..self.at + n]);
        self.at = (self.at + n) % self.record.len();
        self.left -= n as u64;
        Ok(n)
    }
}

/// Run the test `name` again alone in a child process (with
/// `LADCP_STREAM_CHILD` set, and `env`), so that the peak memory it reports
/// is its own, and return the numbers on the line it prints after `tag`.
pub(crate) fn child_figures(name: &str, tag: &str, env: &[(&str, String)]) -> Vec<f64> {
    let out = Command::new(std::env::current_exe().unwrap())
        .args([name, "--exact", "--nocapture"])
        .env("LADCP_STREAM_CHILD", "1")
        .envs(env.iter().map(|(k, v)| (k, v)))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix(tag))
        .unwrap_or_else(|| panic!("child said: {text}"));
    line.split(' ').map(|x| x.parse().unwrap()).collect()
}

/// The streaming decoder on 200 MB of repeated real ensembles: its peak
/// resident memory after 200 MB exceeds that after 20 MB by less than
/// 4 MB (allocator slack; keeping the 180 MB of ensembles, or any buffer
/// growing with the input, would add far more). Measured in a child
/// process running only this test, so that other tests' memory does not
/// count; the figures for 100 MB to 4 GB come from `examples/big_stream.rs`.
#[test]
fn streaming_decoder_memory_does_not_grow_with_length() {
    if std::env::var_os("LADCP_STREAM_CHILD").is_some() {
        let file = std::fs::read(format!("{EXAMPLE}raw/001_dn.000")).unwrap();
        let recs = records(&file);
        let record = &file[..recs[recs.len() - 1].1];
        let mut decoder = ladcp_rdi::Decoder::new(Repeat {
            record,
            at: 0,
            left: 200_000_000,
        });
        let (mut bytes, mut defects, mut at_20) = (0u64, 0, 0);
        let per = record.len() as u64 / recs.len() as u64;
        for item in decoder.by_ref() {
            match item {
                Ok(_) => bytes += per,
                Err(_) => defects += 1,
            }
            if at_20 == 0 && bytes >= 20_000_000 {
                at_20 = vm_hwm_kb();
            }
        }
        println!("STREAM {at_20} {} {bytes} {defects}", vm_hwm_kb());
        return;
    }
    let v = child_figures(
        "reliability::streaming_decoder_memory_does_not_grow_with_length",
        "STREAM ",
        &[],
    );
    let (at_20, at_200, bytes, defects) = (v[0] as u64, v[1] as u64, v[2] as u64, v[3] as u64);
    eprintln!("stream: VmHWM {at_20} kB at 20 MB, {at_200} kB at {bytes} B, {defects} defects");
    assert!(bytes > 190_000_000, "{bytes}");
    // The stream ends inside a record: at most that one truncation.
    assert!(defects <= 1);
    assert!(
        at_200 < at_20 + 4096,
        "peak grew from {at_20} kB to {at_200} kB"
    );
}

/// NMEA `$GPRMC` sentences at 1 Hz from 2018-08-01T00:00:00Z, made on the
/// fly until `left` bytes have been handed out (never stored): a ship on
/// station at 26 N, 79 W. Records the peak resident memory when 20 MB
/// have gone out.
struct NmeaStream {
    second: u64,
    line: Vec<u8>,
    at: usize,
    left: u64,
    out: u64,
    hwm_at_20_mb: u64,
}

const NMEA_START_S: f64 = 1_533_081_600.0; // 2018-08-01T00:00:00Z

impl NmeaStream {
    fn next_line(&mut self) {
        let c = ladcp_units::UtcTime(NMEA_START_S + self.second as f64).to_civil();
        let body = format!(
            "GPRMC,{:02}{:02}{:02}.00,A,2600.0000,N,07900.0000,W,0.0,0.0,{:02}{:02}{:02},,",
            c.hour,
            c.minute,
            c.second as u32,
            c.day,
            c.month,
            c.year % 100
        );
        let sum = body.bytes().fold(0u8, |a, b| a ^ b);
        self.line.clear();
        self.line
            .extend_from_slice(format!("${body}*{sum:02X}\r\n").as_bytes());
        self.at = 0;
        self.second += 1;
    }
}

impl std::io::Read for NmeaStream {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.at == self.line.len() {
            self.next_line();
        }
        let n = buf
            .len()
            .min(self.line.len() - self.at)
            .min(usize::try_from(self.left).unwrap_or(usize::MAX));
        buf[..n].copy_from_slice(&self.line[self.at..self.at + n]);
        self.at += n;
        self.left -= n as u64;
        self.out += n as u64;
        if self.hwm_at_20_mb == 0 && self.out >= 20_000_000 {
            self.hwm_at_20_mb = vm_hwm_kb();
        }
        Ok(n)
    }
}

/// Navigation read within a cast's time span (one hour, 01:00 to 02:00 on
/// the first day) from 200 MB of 1 Hz NMEA made on the fly (about 33
/// days): exactly the 3601 fixes of that hour are kept and every other
/// complete sentence is counted outside; the peak resident memory after
/// 200 MB exceeds that after 20 MB by less than 4 MB (keeping the fixes,
/// 32 bytes each, or the text would add 90 MB or 180 MB). In a child
/// process, as the PD0 test; `LADCP_NAV_STREAM_BYTES` sets another length
/// (the figures in docs/reliability.md come from a release run of this
/// test with 4 GB).
#[test]
fn streaming_navigation_memory_does_not_grow_with_length() {
    let bytes: u64 = std::env::var("LADCP_NAV_STREAM_BYTES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000_000);
    if std::env::var_os("LADCP_STREAM_CHILD").is_some() {
        let mut stream = NmeaStream {
            second: 0,
            line: Vec::new(),
            at: 0,
            left: bytes,
            out: 0,
            hwm_at_20_mb: 0,
        };
        let t0 = Instant::now();
        let span = (
            ladcp_units::UtcTime(NMEA_START_S + 3600.0),
            ladcp_units::UtcTime(NMEA_START_S + 7200.0),
        );
        let nav = ladcp_io::nav::read_nav_within(&mut stream, "big.nmea", &[span]).unwrap();
        println!(
            "NAVSTREAM {} {} {} {} {} {} {:.1}",
            stream.hwm_at_20_mb,
            vm_hwm_kb(),
            stream.out,
            stream.second,
            nav.time.len(),
            nav.outside_window,
            t0.elapsed().as_secs_f64()
        );
        return;
    }
    let v = child_figures(
        "reliability::streaming_navigation_memory_does_not_grow_with_length",
        "NAVSTREAM ",
        &[("LADCP_NAV_STREAM_BYTES", bytes.to_string())],
    );
    let (at_20, at_end, out_bytes, sentences, kept, outside) = (
        v[0] as u64,
        v[1] as u64,
        v[2] as u64,
        v[3] as u64,
        v[4] as u64,
        v[5] as u64,
    );
    eprintln!(
        "nav stream: VmHWM {at_20} kB at 20 MB, {at_end} kB at {out_bytes} B ({sentences} sentences, {kept} kept, {outside} outside, {} s)",
        v[6]
    );
    assert_eq!(out_bytes, bytes);
    // 01:00:00 to 02:00:00 inclusive.
    assert_eq!(kept, 3601);
    // Every sentence made was complete but perhaps the last, cut by the
    // length limit (then a bad checksum or too few fields: not a fix).
    assert!(
        outside == sentences - kept || outside == sentences - kept - 1,
        "{outside} outside of {sentences}"
    );
    assert!(
        at_end < at_20 + 4096,
        "peak grew from {at_20} kB to {at_end} kB"
    );
}

/// A cast dated where IGRF-14 gives no field (here 2058): the field model,
/// which needs the earth's horizontal field at every cast, stops and names
/// the cast; the exact model holds one r over that cast's window instead,
/// and the sinusoid needs no field. (Regression: the cast made the group's
/// criterion infinite everywhere and was itself given r = MAX_R.)
#[test]
fn the_field_model_names_a_cast_without_an_earth_field() {
    let dir = scratch("igrf");
    let cruise_path = example_copy(&dir, &["001", "002", "003"], false);
    let mut cruise = Cruise::load(&cruise_path).unwrap();
    let inputs = read_cruise_inputs(&cruise).unwrap();
    let mut before = run(&cruise_path);
    let s = &mut before[1].result.as_mut().unwrap().summary;
    s.start_time = ladcp_units::UtcTime(s.start_time.0 + 40.0 * 365.25 * 86400.0);
    for model in [HeadingModel::Sinusoid, HeadingModel::Exact] {
        cruise.heading.model = model;
        let fit = ladcp::pipeline::fit_headings(&cruise, &inputs, &before).unwrap();
        assert!(
            fit.applied
                .iter()
                .flatten()
                .all(|a| a.a_deg.is_finite() && a.b_deg.is_finite()),
            "{model:?}"
        );
    }
    cruise.heading.model = HeadingModel::Field;
    let Err(e) = ladcp::pipeline::fit_headings(&cruise, &inputs, &before) else {
        panic!("the field model fitted without the earth's field at cast 002");
    };
    let msg = format!("{e:#}");
    assert!(msg.contains("cast 002") && msg.contains("IGRF"), "{msg}");
}
