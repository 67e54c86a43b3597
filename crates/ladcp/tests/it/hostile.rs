//! Hostile inputs and safe outputs (docs/reliability.md, "Hostile inputs"):
//! each case of the issue that found them, run through the `ladcp` binary
//! or the library, asserting what the user sees and what is on disk.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ladcp::config::Cruise;
use ladcp::pipeline::{
    CastOutcome, Verbosity, process_for_products, process_streaming, read_cruise_inputs,
};
use ladcp_compass::{HeadingCorrection, NoCorrection};

use crate::reliability::{EXAMPLE, child_figures, example_copy, records, scratch, vm_hwm_kb};

const BIN: &str = env!("CARGO_BIN_EXE_ladcp");
const AB1705: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/AB1705/");

fn ladcp(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file and folder under `dir`, relative, sorted.
fn tree(dir: &Path) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            out.push(p.strip_prefix(root).unwrap().display().to_string());
            if p.is_dir() {
                walk(root, &p, out);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// The example's first cast with its id replaced by the TOML string `id`
/// (already escaped for TOML), in a folder of its own.
fn cruise_with_id(name: &str, id_toml: &str, extra: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let cruise = example_copy(&dir, &["001", "002"], false);
    let text = std::fs::read_to_string(&cruise).unwrap();
    let text = text.replacen("id = \"001\"", &format!("id = {id_toml}"), 1) + extra;
    std::fs::write(&cruise, text).unwrap();
    (dir, cruise)
}

/// Every traversal and injection the hostile-inputs issue tried as a cast
/// id: refused when the configuration is read, exit 2 (nothing processed),
/// the message names the file, the line of the id and the key, and nothing
/// is written anywhere (the output folder is not even created).
#[test]
fn hostile_cast_ids_are_refused_before_anything_is_written() {
    let long = format!("\"{}\"", "x".repeat(300));
    let cases = [
        ("\"../../escaped\"", "contains '/'"),
        ("\"/tmp/x/ESCAPE\"", "contains '/'"),
        ("\"../summary\"", "contains '/'"),
        ("\"..\"", "is not a file name"),
        ("\".\"", "is not a file name"),
        ("\"a,b\"", "contains ','"),
        ("\"a\\nb\"", "contains '\\n'"),
        ("\"\"", "is empty"),
        (long.as_str(), "300 characters"),
        ("\"cruise\"", "reserved"),
        ("\"inputs\"", "reserved"),
        ("\"example\"", "reserved"),
        ("\"002\"", "used twice"),
    ];
    for (k, (id, why)) in cases.iter().enumerate() {
        let (dir, cruise) = cruise_with_id(&format!("id{k}"), id, "");
        let before = tree(&dir);
        let out = dir.join("sub").join("out");
        let o = ladcp(&[
            "process",
            cruise.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{id}: {err}");
        assert!(err.contains("cruise.toml:"), "{id}: {err}");
        // A duplicate is found at the second of the two casts.
        let key = if *why == "used twice" {
            "cast[1].id"
        } else {
            "cast[0].id"
        };
        assert!(err.contains(&format!("key `{key}`")), "{id}: {err}");
        assert!(err.contains(why), "{id}: wanted '{why}' in {err}");
        assert_eq!(tree(&dir), before, "{id}: something was written");
        assert!(!Path::new("/tmp/x/ESCAPE.csv").exists());
    }
}

/// Ids made of every allowed character kind, including leading and
/// repeated dots, are accepted and each lands in its own files.
#[test]
fn allowed_ids_write_their_own_files() {
    let (dir, cruise) = cruise_with_id("idok", "\"...a-B_9.x\"", "");
    let out = dir.join("out");
    let o = ladcp(&[
        "process",
        cruise.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.join("profiles/...a-B_9.x.csv").is_file());
    assert!(out.join("logs/...a-B_9.x.log").is_file());
    assert!(out.join("COMPLETE").is_file());
}

/// A minimal RFC 4180 reader, written here so that the writer is checked
/// against the format rather than against itself.
fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let (mut rows, mut row, mut field) = (Vec::new(), Vec::new(), String::new());
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut field)),
            (false, '\n') => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (false, c) => field.push(c),
        }
    }
    assert!(
        !quoted && field.is_empty() && row.is_empty(),
        "unterminated"
    );
    rows
}

/// Every text field of `summary.csv` round-trips, whatever it holds: the
/// error message of a failed cast (commas, quotes, a line break) and ids.
#[test]
fn csv_text_fields_round_trip() {
    let dir = scratch("csvrt");
    let cruise = Cruise::load(&example_copy(&dir, &["001", "002"], false)).unwrap();
    let nasty = "bad, \"quoted\"\nsecond line ,  ";
    let outcomes: Vec<CastOutcome> = cruise
        .casts
        .iter()
        .map(|c| CastOutcome {
            config: c.clone(),
            result: Err(ladcp::pipeline::ReadError::from(anyhow::anyhow!(nasty)).into()),
            defects: vec![],
            sources: Default::default(),
        })
        .collect();
    let rows = parse_csv(&ladcp::pipeline::summary_csv(&outcomes));
    assert_eq!(rows.len(), 3);
    for (row, c) in rows[1..].iter().zip(&cruise.casts) {
        assert_eq!(row.len(), rows[0].len());
        assert_eq!(row[0], c.id);
        assert_eq!(row[rows[0].len() - 1], nasty);
    }
    for text in ["", " lead", "a\r\nb", "\"", "x,y", "plain"] {
        let line = format!("{}\n", ladcp::pipeline::csv_field(text));
        assert_eq!(parse_csv(&line), vec![vec![text.to_string()]], "{text:?}");
    }
}

/// Two runs into one folder at once: exactly one writes, the other is told
/// the folder is taken (or, if it came after, not empty) and exits 2.
#[test]
fn two_writers_one_folder_one_wins() {
    let dir = scratch("twowriters");
    let cruise = example_copy(&dir, &["001", "002"], false);
    for round in 0..3 {
        let out = dir.join(format!("out{round}"));
        let spawn = || {
            Command::new(BIN)
                .args(["process", cruise.to_str().unwrap(), "--out"])
                .arg(&out)
                .arg("-q")
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn(), spawn());
        let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
        let codes: Vec<_> = outs.iter().map(|o| o.status.code()).collect();
        assert!(
            codes.contains(&Some(0)) && codes.contains(&Some(2)),
            "{codes:?}"
        );
        let loser = outs.iter().find(|o| o.status.code() == Some(2)).unwrap();
        let err = stderr(loser);
        assert!(
            err.contains("is in use by another ladcp run") || err.contains("is not empty"),
            "{err}"
        );
        assert!(out.join("COMPLETE").is_file());
        assert!(!out.join(".ladcp.lock").exists());
    }
}

/// A run killed with SIGKILL leaves no COMPLETE marker; the re-run says
/// the earlier run did not finish, and writes the marker at its end.
#[test]
fn a_killed_run_is_marked_incomplete_and_the_rerun_says_so() {
    let dir = scratch("killmark");
    let cruise = example_copy(&dir, &["001", "002", "003"], true);
    let out = dir.join("out");
    let mut child = Command::new(BIN)
        .args(["process", cruise.to_str().unwrap(), "--out"])
        .arg(&out)
        .arg("-q")
        .spawn()
        .unwrap();
    // Wait until the run has written something, then kill it.
    let t0 = std::time::Instant::now();
    while tree(&out).iter().all(|p| p == ".ladcp.lock") && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    if out.join("COMPLETE").exists() {
        // The run finished before the kill landed: nothing to check here.
        return;
    }
    let o = ladcp(&[
        "process",
        cruise.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("did not finish"), "{}", stderr(&o));
    assert!(out.join("COMPLETE").is_file());
}

/// `process` does not need the SADCP: a damaged file is a warning and the
/// casts are processed. `heading` needs it: exit 1, the file named. Without
/// a `[sadcp]` table `heading` stops before processing (exit 2).
#[test]
fn an_optional_input_does_not_stop_a_command_that_does_not_need_it() {
    let dir = scratch("badsadcp");
    let cruise = example_copy(&dir, &["001"], false);
    std::fs::write(dir.join("sadcp/sadcp.nc"), b"CDF\x01 truncated").unwrap();
    let c = cruise.to_str().unwrap();
    let out = dir.join("p");
    let o = ladcp(&["process", c, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: SADCP not used"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("sadcp.nc"), "{}", stderr(&o));
    assert!(out.join("profiles/001.csv").is_file());
    let o = ladcp(&["heading", c, "--out", dir.join("h").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("sadcp.nc"), "{}", stderr(&o));

    let text = std::fs::read_to_string(&cruise).unwrap();
    std::fs::write(
        &cruise,
        text.replace("[sadcp]\npath = \"sadcp/sadcp.nc\"\n", ""),
    )
    .unwrap();
    let h = dir.join("nosadcp");
    let o = ladcp(&["heading", c, "--out", h.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no [sadcp] table"), "{}", stderr(&o));
    assert!(!h.exists(), "nothing is written before the check");
}

/// Inputs that are not regular files are named for what they are, not
/// "file not found"; an output folder that cannot be made is named, before
/// anything is processed.
#[test]
fn folders_devices_and_pipes_as_inputs_and_an_impossible_output() {
    let dir = scratch("notfiles");
    let cruise = example_copy(&dir, &["001"], false);
    let text = std::fs::read_to_string(&cruise).unwrap();
    std::fs::create_dir_all(dir.join("afolder")).unwrap();
    let fifo = dir.join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status();
    let mut cases = vec![
        ("afolder", "is a folder, not a file"),
        ("/dev/zero", "is not a regular file"),
        ("missing.000", "file not found"),
    ];
    if made.is_ok_and(|s| s.success()) {
        cases.push(("fifo", "is not a regular file"));
    }
    for (path, why) in cases {
        std::fs::write(
            &cruise,
            text.replace("down = \"raw/001_dn.000\"", &format!("down = \"{path}\"")),
        )
        .unwrap();
        let o = ladcp(&[
            "process",
            cruise.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{path}: {}", stderr(&o));
        assert!(stderr(&o).contains(why), "{path}: {}", stderr(&o));
        assert!(stderr(&o).contains("key `cast[0].down`"), "{}", stderr(&o));
    }
    std::fs::write(&cruise, &text).unwrap();
    let o = ladcp(&[
        "process",
        cruise.to_str().unwrap(),
        "--out",
        "/proc/ladcp-cannot-be-here",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("/proc/ladcp-cannot-be-here"),
        "{}",
        stderr(&o)
    );
}

/// `pd0 inspect` of an empty or non-PD0 file prints what it found and
/// exits 1; of a real file, 0.
#[test]
fn pd0_inspect_without_an_ensemble_fails() {
    let dir = scratch("inspect");
    let empty = dir.join("empty.000");
    let text = dir.join("text.000");
    std::fs::write(&empty, b"").unwrap();
    std::fs::write(&text, "not a PD0 file\n".repeat(100)).unwrap();
    for f in [&empty, &text] {
        let o = ladcp(&["pd0", "inspect", f.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("no ensembles"));
        assert!(
            stderr(&o).contains("no PD0 ensemble found"),
            "{}",
            stderr(&o)
        );
        assert!(stderr(&o).contains(f.to_str().unwrap()));
    }
    let real = format!("{EXAMPLE}raw/001_dn.000");
    assert_eq!(ladcp(&["pd0", "inspect", &real]).status.code(), Some(0));
}

/// Up- and downlooker files swapped: every cast fails, so exit 1 (not 3),
/// and the message names the file and suggests the swap.
#[test]
fn swapped_heads_fail_naming_the_file_and_the_swap() {
    let dir = scratch("swap");
    for f in [
        "AB1705_004_01m.000",
        "AB1705_004_01s.000",
        "AB1705_time_004.cnv",
    ] {
        std::fs::copy(format!("{AB1705}{f}"), dir.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(format!("{AB1705}cruise.toml"))
        .unwrap()
        .replace("_01m.000", "_TMP")
        .replace("_01s.000", "_01m.000")
        .replace("_TMP", "_01s.000")
        + "[output]\nnetcdf = false\nfigures = false\n";
    let cruise = dir.join("cruise.toml");
    std::fs::write(&cruise, text).unwrap();
    let o = ladcp(&[
        "process",
        cruise.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert_eq!(o.status.code(), Some(1), "{all}");
    assert!(all.contains("AB1705_004_01s.000"), "{all}");
    assert!(all.contains("swapped"), "{all}");
}

/// Exit codes: 3 when some casts failed and others were processed; the
/// per-cast input defects (a truncated PD0 file) are summarised on
/// standard error with their count.
#[test]
fn partial_failure_and_defects_are_said_on_standard_error() {
    let dir = scratch("partial");
    let cruise = example_copy(&dir, &["001", "002"], false);
    // Cast 001 truncated inside its last ensemble: one defect, kept.
    let p = dir.join("raw/001_dn.000");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 100]).unwrap();
    // Cast 002's PD0 replaced by text: it fails.
    std::fs::write(dir.join("raw/002_dn.000"), "junk\n".repeat(50)).unwrap();
    let o = ladcp(&[
        "process",
        cruise.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("warning: cast 001: 1 input defects"), "{err}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("cast 002 failed"), "{out}");
    assert!(out.contains("002_dn.000"), "{out}");
}

/// The driver's memory does not grow with the number of casts beyond
/// their results: 400 casts of one file against 40, each run alone in a
/// child process. Measured for this 195-ensemble cast: the results weigh
/// about 70 kB a cast (a pass for the products keeps no bins of its cast;
/// 200 kB when it kept them for a heading fit); reading every cast's files
/// before processing, as the driver did (`LADCP_CASTS_PRELOAD=1`), costs
/// about 410 kB a cast. The bound,
/// 320 kB per extra cast, passes the first with room for allocator slack
/// and fails the second.
#[test]
fn driver_memory_does_not_grow_with_the_number_of_casts() {
    if let Some(n) = std::env::var_os("LADCP_CASTS") {
        let n: usize = n.to_str().unwrap().parse().unwrap();
        let dir = scratch(&format!("manycasts{n}"));
        example_copy(&dir, &["001"], false);
        let bytes = std::fs::read(dir.join("raw/001_dn.000")).unwrap();
        let recs = records(&bytes);
        std::fs::write(dir.join("raw/short.000"), &bytes[..recs[199].1]).unwrap();
        let mut toml = String::from(
            "[cruise]\nname = \"MANY\"\n[processing]\nclock_offset_s = 0.0\n[output]\nnetcdf = false\nfigures = false\n",
        );
        for k in 0..n {
            toml.push_str(&format!(
                "[[cast]]\nid = \"c{k}\"\ndown = \"raw/short.000\"\nctd = \"ctd/001.cnv\"\n"
            ));
        }
        let path = dir.join("cruise.toml");
        std::fs::write(&path, toml).unwrap();
        let cruise = Cruise::load(&path).unwrap();
        let inputs = read_cruise_inputs(&cruise).unwrap();
        let none = |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>;
        let out = if std::env::var_os("LADCP_CASTS_PRELOAD").is_some() {
            let files = ladcp::pipeline::read_all(&cruise);
            ladcp::pipeline::process_all(&cruise, &inputs, &files, none, "p", Verbosity::Quiet)
        } else {
            // As `ladcp process`: for the products alone.
            process_for_products(&cruise, &inputs, none, "process", Verbosity::Quiet)
        };
        let ok = out.iter().filter(|o| o.result.is_ok()).count();
        println!("MANYCASTS {} {ok}", vm_hwm_kb());
        return;
    }
    let few = child_figures(
        "hostile::driver_memory_does_not_grow_with_the_number_of_casts",
        "MANYCASTS ",
        &[("LADCP_CASTS", "40".into())],
    );
    let many = child_figures(
        "hostile::driver_memory_does_not_grow_with_the_number_of_casts",
        "MANYCASTS ",
        &[("LADCP_CASTS", "400".into())],
    );
    assert_eq!(few[1], 40.0, "every cast processed");
    assert_eq!(many[1], 400.0, "every cast processed");
    let growth_kb = many[0] - few[0];
    eprintln!("VmHWM 40 casts {} kB, 400 casts {} kB", few[0], many[0]);
    assert!(growth_kb < 360.0 * 320.0, "grew by {growth_kb} kB");
}

/// `pd0 inspect` streams: its peak memory after a 200 MB file is within
/// 16 MB of that after a 20 MB one (keeping the file or its ensembles
/// would add hundreds of MB). Measured in a child process.
#[test]
fn pd0_inspect_memory_does_not_grow_with_the_file() {
    if let Some(mb) = std::env::var_os("LADCP_INSPECT_MB") {
        let mb: u64 = mb.to_str().unwrap().parse().unwrap();
        let dir = scratch(&format!("inspect{mb}"));
        let bytes = std::fs::read(format!("{EXAMPLE}raw/001_dn.000")).unwrap();
        let path = dir.join("big.000");
        {
            use std::io::Write;
            let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
            let mut written = 0u64;
            while written < mb << 20 {
                f.write_all(&bytes).unwrap();
                written += bytes.len() as u64;
            }
        }
        let before = vm_hwm_kb();
        let args = ladcp::cmd::pd0::Pd0Args {
            action: ladcp::cmd::pd0::Pd0Action::Inspect {
                files: vec![path.clone()],
            },
        };
        ladcp::cmd::pd0::run(&args).unwrap();
        std::fs::remove_file(&path).unwrap();
        println!("INSPECT {before} {}", vm_hwm_kb());
        return;
    }
    let name = "hostile::pd0_inspect_memory_does_not_grow_with_the_file";
    let small = child_figures(name, "INSPECT ", &[("LADCP_INSPECT_MB", "20".into())]);
    let big = child_figures(name, "INSPECT ", &[("LADCP_INSPECT_MB", "200".into())]);
    eprintln!("pd0 inspect VmHWM: 20 MB {small:?} kB, 200 MB {big:?} kB");
    assert!(big[1] - small[1] < 16_384.0, "{small:?} {big:?}");
}

/// A cast whose SADCP windows hold too few good cells in the compared
/// depths gets no correction, and the reason names the count: the
/// example's SADCP with all but the two shallowest cells of each profile
/// flagged leaves two cells per window: four in all.
#[test]
fn too_few_sadcp_cells_give_no_correction_and_say_so() {
    let dir = scratch("fewcells");
    let cruise_path = example_copy(&dir, &["001", "002", "003"], false);
    let nc = std::fs::read(dir.join("sadcp/sadcp.nc")).unwrap();
    let mut data = ladcp_sadcp::read_codas_nc(&nc, "sadcp.nc").unwrap();
    for p in &mut data.profiles {
        p.cells.truncate(2);
    }
    let few = ladcp_sadcp::write_codas_nc(&data, 2018, "EXAMPLE", "os150").unwrap();
    std::fs::write(dir.join("sadcp/sadcp.nc"), few).unwrap();
    let cruise = Cruise::load(&cruise_path).unwrap();
    assert_eq!(cruise.heading.max_depth_m, 400.0, "the test's premise");
    let inputs = read_cruise_inputs(&cruise).unwrap();
    let none = |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>;
    let before = process_streaming(&cruise, &inputs, none, "p", Verbosity::Quiet);
    let fit = ladcp::pipeline::fit_headings(&cruise, &inputs, &before).unwrap();
    assert!(
        fit.applied.iter().flatten().all(|a| !a.applied()),
        "a correction applied on too few SADCP cells"
    );
    for w in &fit.windows {
        let Err(e) = w else {
            panic!("no comparison set up")
        };
        assert!(
            matches!(e, ladcp::pipeline::NoComparison::TooFewCells { needed: 6, max_depth_m, .. } if *max_depth_m == 400.0),
            "{e:?}"
        );
        let e = e.to_string();
        assert!(
            e.contains("good cells above 400 m") && e.contains("at least 6"),
            "{e}"
        );
    }
}

/// SADCP of 50 m/s in every cell: every value is an input defect (named in
/// `logs/inputs.log`, counted on standard error), none is used, and no
/// correction is applied (before: a 37-degree correction, exit 0, no word).
#[test]
fn absurd_sadcp_speeds_are_dropped_and_named_not_fitted() {
    let dir = scratch("absurd");
    let cruise = example_copy(&dir, &["001", "002"], false);
    let nc = std::fs::read(dir.join("sadcp/sadcp.nc")).unwrap();
    let mut data = ladcp_sadcp::read_codas_nc(&nc, "sadcp.nc").unwrap();
    for p in &mut data.profiles {
        for c in &mut p.cells {
            c.u_m_s = 50.0;
        }
    }
    let bad = ladcp_sadcp::write_codas_nc(&data, 2018, "EXAMPLE", "os150").unwrap();
    std::fs::write(dir.join("sadcp/sadcp.nc"), bad).unwrap();
    let out = dir.join("out");
    let o = ladcp(&[
        "heading",
        cruise.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("input defects"), "{}", stderr(&o));
    let log = std::fs::read_to_string(out.join("logs/inputs.log")).unwrap();
    assert!(
        log.contains("input defect: ") && log.contains("50"),
        "{log}"
    );
    let heading = std::fs::read_to_string(out.join("heading.csv")).unwrap();
    let rows: Vec<&str> = heading.lines().skip(1).collect();
    assert!(
        rows.iter().all(|r| r.contains(",false,")),
        "a correction applied: {heading}"
    );
}
