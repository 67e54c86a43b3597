//! `cargo xtask`: project automation.
//!
//! - `cargo xtask fixtures`: generate the synthetic cruises with known truth.
//! - `cargo xtask reprocess [CRUISE.toml]`: a cruise end to end.
//! - `cargo xtask layering`: check the crate-layering invariants.
//! - `cargo xtask bench-cruise`: the whole-cruise benchmark.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

mod bench;
mod fixtures;
mod layering;
mod realisations;
#[cfg(test)]
mod tidy;
mod validate;

/// Project automation for ladcp.
#[derive(Debug, Parser)]
#[command(name = "cargo xtask", bin_name = "cargo xtask")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Generate synthetic cruises with known truth (the bundled example, and more).
    Fixtures {
        /// Scenario: example, north-atlantic, big, field-change, high-latitude,
        /// heading-patterns, uplooker.
        #[arg(long, default_value = "example")]
        scenario: String,
        /// Random seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder (default: `fixtures/SCENARIO`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Regenerate and compare with what is committed, writing nothing.
        #[arg(long)]
        check: bool,
    },
    /// Process, fit headings and report a cruise end to end (default: the bundled example).
    Reprocess {
        /// The cruise's cruise.toml.
        cruise: Option<PathBuf>,
        /// Output folder (default: `target/reprocess/CRUISE_NAME`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also copy the first cast's and the cruise's PNG figures here
        /// (`docs/figures` regenerates the documentation's screenshots).
        #[arg(long)]
        figures: Option<PathBuf>,
    },
    /// Check that crates depend only on the crates ARCHITECTURE.md allows.
    Layering,
    /// Time `ladcp heading` on a generated 150-cast cruise and `ladcp
    /// process` of a real cast, as whole processes (docs/benchmarks.md).
    BenchCruise {
        /// Runs of the one-cast `process` (the median is reported).
        #[arg(long, default_value_t = 11)]
        runs: usize,
        /// A reference `ladcp` binary (e.g. main's, built in a worktree)
        /// run right after on the same inputs, for the ratio.
        #[arg(long, value_name = "BINARY")]
        reference: Option<std::path::PathBuf>,
        /// Also `ladcp heading` on the big cruise's first N casts, for each
        /// N given (`--casts 50,100,150`): peak memory against the number
        /// of casts.
        #[arg(long, value_delimiter = ',', value_name = "N,...")]
        casts: Vec<usize>,
    },
    /// Run a synthetic cruise against its truth and write docs/validation.md.
    Validate {
        /// Scenario: example, north-atlantic, big, field-change, high-latitude,
        /// heading-patterns, uplooker.
        #[arg(long, default_value = "example")]
        scenario: String,
        /// Folder to generate the cruise into (default: fixtures/example for
        /// the example, `target/validate/SCENARIO` otherwise).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Simulate without measurement noise (the method's own error).
        #[arg(long)]
        noise_free: bool,
        /// Another realisation of the scenario (default: the simulator's
        /// default seed, whose results docs/validation.md holds; other
        /// seeds write target/validate/SCENARIO-seedN.md).
        #[arg(long, default_value_t = ladcp_sim::Scenario::DEFAULT_SEED)]
        seed: u64,
        /// Instead of one run: the seed's cruise with noise seeds 1 to N,
        /// the heading fits judged on each (the section
        /// SCENARIO-realisations of docs/validation.md for the default
        /// seed, target/validate/SCENARIO-seedN-realisations.md otherwise).
        #[arg(long, conflicts_with_all = ["out", "noise_free", "noise_seed"])]
        realisations: Option<u64>,
        /// One run with this noise seed instead of the cruise's seed: draw N
        /// of `--realisations`, with every cast's tables (the results go to
        /// target/validate/SCENARIO[-seedS]-noiseN.md).
        #[arg(long, conflicts_with = "noise_free")]
        noise_seed: Option<u64>,
        /// Set a configuration key of the generated cruise, `section.key=value`
        /// (TOML value; repeatable), as the Python `load` overrides do. The results then
        /// go to target/validate/, never to docs/validation.md.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_set)]
        set: Vec<(String, toml::Value)>,
    },
}

/// `section.key=value`, the value parsed as TOML (a bare word that is not
/// TOML is taken as a string).
fn parse_set(s: &str) -> Result<(String, toml::Value), String> {
    let (key, value) = s
        .split_once('=')
        .ok_or_else(|| format!("expected KEY=VALUE, got `{s}`"))?;
    let value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    Ok((key.trim().to_string(), value))
}

fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Fixtures {
            scenario,
            seed,
            out,
            check,
        } => fixtures::run(&project_root(), &scenario, seed, out, check),
        Command::Reprocess {
            cruise,
            out,
            figures,
        } => reprocess(cruise, out, figures),
        Command::Validate {
            scenario,
            out,
            noise_free,
            seed,
            realisations,
            noise_seed,
            set,
        } => {
            let root = project_root();
            let doc = root.join("docs/validation.md");
            let run = validate::Run {
                scenario: &scenario,
                seed,
                set: &set,
            };
            match realisations {
                Some(n) => realisations::run(&root, &run, n, &doc),
                None => validate::run(&root, &run, out, noise_free, noise_seed, &doc),
            }
        }
        Command::BenchCruise {
            runs,
            reference,
            casts,
        } => bench::run(&project_root(), runs, reference.as_deref(), &casts),
        Command::Layering => {
            let v = layering::violations(&layering::workspace_metadata()?)?;
            if v.is_empty() {
                println!("layering: ok");
                Ok(())
            } else {
                bail!("layering violations:\n{}", v.join("\n"))
            }
        }
    }
}

fn reprocess(
    cruise: Option<PathBuf>,
    out: Option<PathBuf>,
    figures: Option<PathBuf>,
) -> Result<()> {
    use ladcp::cmd::process::{CruiseArgs, HeadingArgs, heading, process};
    use ladcp::pipeline::Verbosity;
    let root = project_root();
    let file = cruise.unwrap_or_else(|| root.join("fixtures/example/cruise.toml"));
    let config = ladcp::config::Cruise::load(&file)?;
    let out = out.unwrap_or_else(|| root.join("target/reprocess").join(&config.name));
    println!(
        "cruise {} ({}): {} casts -> {}",
        config.name,
        file.display(),
        config.casts.len(),
        out.display()
    );
    let args = CruiseArgs {
        cruise: file,
        out: out.clone(),
        casts: Vec::new(),
        force: true,
        self_contained: false,
    };
    let outcome = if config.sadcp.is_some() {
        heading(
            &HeadingArgs {
                cruise: args,
                model: None,
            },
            Verbosity::Normal,
        )
    } else {
        println!("no [sadcp] section: profiles only, no heading fit");
        process(&args, Verbosity::Normal)
    }
    .context("reprocess")?;
    for line in &outcome.lines {
        println!("{line}");
    }
    println!(
        "tables: {0}/summary.csv {0}/heading.csv {0}/table2.csv; report: {0}/report/index.html",
        out.display()
    );
    if let Some(dir) = figures {
        std::fs::create_dir_all(&dir)?;
        let first = &config.casts[0].id;
        for (from, prefix) in [
            (out.join("figures").join(first), "cast_"),
            (out.join("figures/cruise"), ""),
        ] {
            for entry in std::fs::read_dir(&from).with_context(|| format!("{}", from.display()))? {
                let path = entry?.path();
                if path.extension().is_some_and(|e| e == "png") {
                    let name = format!(
                        "{prefix}{}",
                        path.file_name().unwrap_or_default().to_string_lossy()
                    );
                    std::fs::copy(&path, dir.join(name))?;
                }
            }
        }
        println!(
            "figures of cast {first} and the cruise copied to {}",
            dir.display()
        );
    }
    if outcome.code != ladcp::exit::OK {
        bail!("some casts failed (exit code {})", outcome.code);
    }
    Ok(())
}
