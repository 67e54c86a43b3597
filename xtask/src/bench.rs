//! `cargo xtask bench-cruise`: the whole-cruise benchmark of
//! `docs/benchmarks.md`. It generates the `big` scenario (150 casts of
//! 800-2500 m) with `ladcp-sim` once, builds the release `ladcp` binary,
//! and runs it as a user would, as whole processes:
//!
//! - `ladcp heading` on the big cruise with every default product, `-v` so
//!   that it says its stage times;
//! - `ladcp process` of the real cast AB1705_004 (`fixtures/AB1705`), the
//!   median of several runs.
//!
//! Peak resident memory is the child's `VmHWM`, polled from `/proc` until
//! it exits (Linux only; "n/a" elsewhere). With `--reference BINARY`, that
//! binary runs the same two benchmarks right after, for the ratio; the
//! load average is read before each. With `--casts 50,100,150`, this
//! binary's `heading` also runs on the big cruise's first 50, 100 and 150
//! casts, for the peak memory against the number of casts. Results go to
//! standard output as Markdown tables.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

/// One whole-process run: wall time, peak memory, standard error.
struct Measured {
    wall_s: f64,
    vm_hwm_kb: Option<u64>,
    stderr: String,
}

fn vm_hwm_kb(pid: u32) -> Option<u64> {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()?
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

fn measure(bin: &Path, args: &[&str]) -> Result<Measured> {
    let t0 = Instant::now();
    let mut child = Command::new(bin)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("running {}", bin.display()))?;
    let mut stderr_pipe = child.stderr.take().context("stderr")?;
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr_pipe, &mut s);
        s
    });
    let pid = child.id();
    let mut peak = None;
    let status = loop {
        if let Some(kb) = vm_hwm_kb(pid) {
            peak = Some(kb);
        }
        if let Some(status) = child.try_wait()? {
            break status;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let wall_s = t0.elapsed().as_secs_f64();
    let stderr = reader.join().unwrap_or_default();
    if !status.success() {
        bail!("{} {}: {status}\n{stderr}", bin.display(), args.join(" "));
    }
    Ok(Measured {
        wall_s,
        vm_hwm_kb: peak,
        stderr,
    })
}

fn mb(kb: Option<u64>) -> String {
    kb.map_or("n/a".into(), |k| format!("{:.0} MB", k as f64 / 1024.0))
}

/// One binary's results.
struct Results {
    heading: Measured,
    process_median_s: f64,
    process_runs: usize,
    process_peak_kb: Option<u64>,
    load: String,
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "n/a".into())
}

/// `heading` on the big cruise, then `runs` runs of the one-cast `process`.
fn bench_binary(bin: &Path, root: &Path, cruise: &Path, runs: usize) -> Result<Results> {
    let dir = root.join("target/bench-cruise");
    let load = load_average();
    let out = dir.join("heading");
    let heading = measure(
        bin,
        &[
            "heading",
            cruise.to_str().context("path")?,
            "--out",
            out.to_str().context("path")?,
            "--force",
            "-v",
        ],
    )?;
    let ab = root.join("fixtures/AB1705/cruise.toml");
    let mut walls = Vec::new();
    let mut ab_peak = None;
    for k in 0..runs.max(1) {
        let out = dir.join(format!("ab1705-{k}"));
        let m = measure(
            bin,
            &[
                "process",
                ab.to_str().context("path")?,
                "--out",
                out.to_str().context("path")?,
                "--force",
                "-q",
            ],
        )?;
        walls.push(m.wall_s);
        ab_peak = ab_peak.max(m.vm_hwm_kb);
    }
    Ok(Results {
        heading,
        process_median_s: crate::validate::quantile(&mut walls, 0.5),
        process_runs: walls.len(),
        process_peak_kb: ab_peak,
        load,
    })
}

fn stages(stderr: &str) -> Vec<(String, String)> {
    stderr
        .lines()
        .filter_map(|l| l.strip_prefix("stage ")?.split_once(": "))
        .map(|(n, s)| (n.to_string(), s.trim_end_matches(" s").to_string()))
        .collect()
}

/// The big cruise's first `n` casts: its `cruise.toml` cut after the
/// `n`-th `[[cast]]` table, written beside it (its paths stay relative to
/// the same folder).
fn first_casts(cruise: &Path, n: usize) -> Result<std::path::PathBuf> {
    let text =
        std::fs::read_to_string(cruise).with_context(|| format!("reading {}", cruise.display()))?;
    let mut parts = text.split("\n[[cast]]");
    let head = parts.next().unwrap_or_default();
    let casts: Vec<&str> = parts.take(n).collect();
    if casts.len() < n {
        bail!(
            "{} has only {} casts, not {n}",
            cruise.display(),
            casts.len()
        );
    }
    let mut out = head.to_string();
    for c in casts {
        out.push_str("\n[[cast]]");
        out.push_str(c);
    }
    let path = cruise.with_file_name(format!("cruise-first-{n}.toml"));
    std::fs::write(&path, out).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// `ladcp heading` (default products, quiet) on the big cruise's first
/// `n` casts for each `n` of `counts`: wall time and peak memory, as a
/// Markdown table with the peak's growth per cast between rows.
fn memory_vs_casts(bin: &Path, root: &Path, cruise: &Path, counts: &[usize]) -> Result<()> {
    if counts.is_empty() {
        return Ok(());
    }
    println!(
        "\nPeak memory of `ladcp heading` against the number of casts (the big cruise's first N):\n"
    );
    println!(
        "| casts | wall | peak memory (VmHWM) | growth per cast from the row above | load average at start |"
    );
    println!("| --- | --- | --- | --- | --- |");
    let mut last: Option<(usize, u64)> = None;
    for &n in counts {
        let load = load_average();
        let toml = first_casts(cruise, n)?;
        let out = root.join(format!("target/bench-cruise/heading-{n}"));
        let m = measure(
            bin,
            &[
                "heading",
                toml.to_str().context("path")?,
                "--out",
                out.to_str().context("path")?,
                "--force",
                "-q",
            ],
        )?;
        let growth = match (last, m.vm_hwm_kb) {
            (Some((n0, k0)), Some(k)) if n > n0 => {
                format!(
                    "{:.2} MB",
                    (k as f64 - k0 as f64) / 1024.0 / (n - n0) as f64
                )
            }
            _ => String::new(),
        };
        println!(
            "| {n} | {:.2} s | {} | {growth} | {load} |",
            m.wall_s,
            mb(m.vm_hwm_kb)
        );
        last = m.vm_hwm_kb.map(|k| (n, k));
    }
    Ok(())
}

/// Run the benchmark; `runs` repetitions of the one-cast `process`, and
/// the same with `reference` when given; then, for each of `subsets`, this
/// binary's `heading` on that many of the big cruise's casts.
pub fn run(root: &Path, runs: usize, reference: Option<&Path>, subsets: &[usize]) -> Result<()> {
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args([
            "build",
            "--release",
            "--quiet",
            "-p",
            "ladcp",
            "--bin",
            "ladcp",
        ])
        .current_dir(root)
        .status()?;
    if !status.success() {
        bail!("cargo build --release -p ladcp failed");
    }
    let bin = root.join("target/release/ladcp");
    let dir = root.join("target/bench-cruise");
    let cruise = dir.join("big/cruise.toml");
    if !cruise.is_file() {
        println!(
            "generating the big cruise into {}",
            dir.join("big").display()
        );
        let seed = ladcp_sim::Scenario::DEFAULT_SEED;
        crate::validate::generate("big", false, seed, seed, &dir.join("big"))?;
    }
    let casts = ladcp::config::Cruise::load(&cruise)?.casts.len();
    let ours = bench_binary(&bin, root, &cruise, runs)?;
    let theirs = reference
        .map(|r| bench_binary(r, root, &cruise, runs))
        .transpose()?;
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    println!("\n## Whole-cruise benchmark ({cores} cores)\n");
    println!("| run | binary | wall | peak memory (VmHWM) | load average at start |");
    println!("| --- | --- | --- | --- | --- |");
    for (name, r) in std::iter::once(("this", &ours)).chain(theirs.iter().map(|t| ("reference", t)))
    {
        println!(
            "| `ladcp heading`, big cruise ({casts} casts), default products | {name} | {:.2} s | {} | {} |",
            r.heading.wall_s,
            mb(r.heading.vm_hwm_kb),
            r.load
        );
        println!(
            "| `ladcp process` AB1705_004, median of {} | {name} | {:.3} s | {} | |",
            r.process_runs,
            r.process_median_s,
            mb(r.process_peak_kb)
        );
    }
    if let Some(t) = &theirs {
        println!(
            "\nRatio (reference / this): heading {:.2}x, process {:.2}x",
            t.heading.wall_s / ours.heading.wall_s,
            t.process_median_s / ours.process_median_s
        );
    }
    println!("\nStages of `ladcp heading` (its `-v` output), s:\n");
    let ref_stages = theirs.as_ref().map(|t| stages(&t.heading.stderr));
    println!("| stage | this | reference |");
    println!("| --- | --- | --- |");
    for (name, secs) in stages(&ours.heading.stderr) {
        let r = ref_stages
            .as_ref()
            .and_then(|rs| rs.iter().find(|(n, _)| *n == name))
            .map_or("", |(_, s)| s.as_str());
        println!("| {name} | {secs} | {r} |");
    }
    memory_vs_casts(&bin, root, &cruise, subsets)
}
