//! The `ladcp` command line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use ladcp::cmd::process::{CruiseArgs, HeadingArgs};
use ladcp::cmd::{config, magnetic, pd0, process};
use ladcp::exit;
use ladcp::pipeline::Verbosity;

/// Process lowered-ADCP casts into ocean velocity profiles and fix their compass errors.
///
/// Exit codes: 0 done; 1 failed (bad input data, I/O, or every cast
/// failed); 2 bad command line, configuration or output folder (nothing
/// processed); 3 some casts failed, the others were processed (see
/// summary.csv). A finished run writes `COMPLETE` in its output folder
/// last; one run at a time holds a folder (`.ladcp.lock`).
#[derive(Debug, Parser)]
#[command(name = "ladcp", version, about, long_about)]
struct Cli {
    /// Print only errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Print more detail: with process, heading and report, each cast's
    /// processing steps and the time of each stage (other commands have
    /// nothing more to say).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Worker threads (default: one per core).
    #[arg(short, long, global = true, value_name = "N")]
    jobs: Option<std::num::NonZeroUsize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Absolute velocity profiles of every cast (summary.csv, profiles/, lad/, odv/, logs/, nc/, figures/).
    #[command(
        after_help = "Examples:\n  ladcp process cruise.toml --out out/AB1705\n  ladcp process cruise.toml --out out/one --cast 004"
    )]
    Process(CruiseArgs),
    /// Fit and remove the heading-dependent compass error against the shipboard ADCP.
    #[command(
        after_help = "Examples:\n  ladcp heading cruise.toml --out out/fit\n  ladcp heading cruise.toml --out out/field --model field"
    )]
    Heading(HeadingArgs),
    /// Process (and fit, with SADCP) and write the HTML report.
    #[command(after_help = "Example:\n  ladcp report cruise.toml --out out/report")]
    Report(CruiseArgs),
    /// Look inside PD0 files.
    #[command(
        after_help = "Examples:\n  ladcp pd0 inspect raw/004_01m.000 raw/004_01s.000\n  ladcp pd0 dump raw/004_01m.000 > 004.jsonl"
    )]
    Pd0(pd0::Pd0Args),
    /// The geomagnetic field (IGRF-14) at a place and date.
    #[command(
        after_help = "Example:\n  ladcp magnetic --lat 62.5 --lon -38 --date 1997-11-15 --json"
    )]
    Magnetic(magnetic::MagneticArgs),
    /// Print the complete cruise configuration with every default, documented.
    #[command(after_help = "Example:\n  ladcp config > cruise.toml")]
    Config,
}

fn print_lines(lines: &[String]) {
    for l in lines {
        println!("{l}");
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(Err(e)) = cli.jobs.map(|n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.get())
            .build_global()
    }) {
        eprintln!("error: --jobs: {e}");
        return ExitCode::from(exit::USAGE);
    }
    let verbosity = match (cli.quiet, cli.verbose) {
        (true, _) => Verbosity::Quiet,
        (false, 0) => Verbosity::Normal,
        _ => Verbosity::Verbose,
    };
    let result = match &cli.command {
        Command::Process(args) => process::process(args, verbosity),
        Command::Heading(args) => process::heading(args, verbosity),
        Command::Report(args) => process::report(args, verbosity),
        Command::Pd0(args) => pd0::run(args).map(|()| process::Outcome {
            code: exit::OK,
            lines: vec![],
        }),
        Command::Magnetic(args) => magnetic::run(args).map(|()| process::Outcome {
            code: exit::OK,
            lines: vec![],
        }),
        Command::Config => {
            config::run();
            Ok(process::Outcome {
                code: exit::OK,
                lines: vec![],
            })
        }
    };
    match result {
        Ok(outcome) => {
            if verbosity != Verbosity::Quiet || outcome.code != exit::OK {
                print_lines(&outcome.lines);
            }
            ExitCode::from(outcome.code)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            let usage = e.downcast_ref::<process::NothingProcessed>().is_some()
                || e.downcast_ref::<magnetic::BadArguments>().is_some();
            ExitCode::from(if usage { exit::USAGE } else { exit::FAILED })
        }
    }
}
