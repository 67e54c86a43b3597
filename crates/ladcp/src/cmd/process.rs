//! `ladcp process`, `ladcp heading` and `ladcp report`: a cruise end to end.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use crate::atomic::{prepare_output_dir, write_bytes_atomic};
use crate::config::{Cruise, HeadingModel};
use crate::convert::cruise_product;
use crate::pipeline::{
    CastFiles, CastOutcome, CruiseInputs, HeadingFit, Verbosity, comparisons, corrections,
    fit_headings, process_all, process_uncorrected, read_all, read_cruise_inputs,
    write_cast_tables, write_heading, write_inputs_log,
};
use crate::products::CruiseProduct;
use crate::{exit, netcdf, plot, report};

/// Arguments shared by the cruise commands.
#[derive(Debug, Args)]
pub struct CruiseArgs {
    /// The cruise's configuration file (`cruise.toml`).
    pub cruise: PathBuf,
    /// Output folder.
    #[arg(long, short)]
    pub out: PathBuf,
    /// Only these casts (repeatable); default all.
    #[arg(long = "cast", value_name = "ID")]
    pub casts: Vec<String>,
    /// Write into an existing, non-empty output folder.
    #[arg(long)]
    pub force: bool,
}

/// `ladcp heading`.
#[derive(Debug, Args)]
pub struct HeadingArgs {
    /// The cruise, output and cast selection.
    #[command(flatten)]
    pub cruise: CruiseArgs,
    /// The model to fit (default: `[heading] model` of the cruise file, else auto).
    #[arg(long, value_enum)]
    pub model: Option<HeadingModel>,
}

/// What a cruise command produced.
pub struct Outcome {
    /// Exit code: OK, or PARTIAL when some casts failed.
    pub code: u8,
    /// Lines for the user.
    pub lines: Vec<String>,
}

fn load(args: &CruiseArgs) -> Result<Cruise> {
    let mut cruise = Cruise::load(&args.cruise)?;
    if !args.casts.is_empty() {
        if let Some(id) = args
            .casts
            .iter()
            .find(|id| !cruise.casts.iter().any(|c| &c.id == *id))
        {
            anyhow::bail!("{}: no cast '{id}'", args.cruise.display());
        }
        cruise.casts.retain(|c| args.casts.contains(&c.id));
    }
    prepare_output_dir(&args.out, args.force)?;
    Ok(cruise)
}

fn failures(outcomes: &[CastOutcome]) -> Vec<String> {
    outcomes
        .iter()
        .filter_map(|o| {
            o.result
                .as_ref()
                .err()
                .map(|e| format!("cast {} failed: {e}", o.config.id))
        })
        .collect()
}

fn write_products(out: &Path, cruise: &Cruise, product: &CruiseProduct) -> Result<()> {
    write_bytes_atomic(&out.join("cruise.toml"), &std::fs::read(&cruise.file)?)?;
    write_bytes_atomic(
        &out.join("config.effective.toml"),
        cruise.effective_toml().as_bytes(),
    )?;
    if cruise.output.netcdf {
        std::fs::create_dir_all(out.join("nc"))?;
        for cast in &product.casts {
            netcdf::write_cast(&out.join("nc").join(format!("{}.nc", cast.id)), cast)?;
        }
        if !product.casts.is_empty() {
            netcdf::write_cruise(&out.join("nc").join(format!("{}.nc", cruise.name)), product)?;
        }
    }
    if cruise.output.figures {
        let formats = [plot::Format::Png, plot::Format::Svg];
        for cast in &product.casts {
            plot::write_figures(
                &out.join("figures").join(&cast.id),
                &plot::cast_figures(cast),
                &formats,
            )?;
        }
        plot::write_figures(
            &out.join("figures").join("cruise"),
            &plot::cruise_figures(product),
            &formats,
        )?;
    }
    Ok(())
}

fn summary_code(outcomes: &[CastOutcome]) -> u8 {
    if outcomes.iter().any(|o| o.result.is_err()) {
        exit::PARTIAL
    } else {
        exit::OK
    }
}

/// A cruise read and processed without heading correction: where every
/// cruise command starts.
struct Run {
    cruise: Cruise,
    inputs: CruiseInputs,
    files: Vec<Result<CastFiles, String>>,
    before: Vec<CastOutcome>,
}

impl Run {
    /// Read and process without heading correction ([`process_uncorrected`]).
    fn start(cruise: Cruise, verbosity: Verbosity, for_fit: bool) -> Result<Self> {
        let inputs = read_cruise_inputs(&cruise)?;
        if let (false, Some(first)) = (verbosity == Verbosity::Quiet, inputs.defects.first()) {
            eprintln!(
                "warning: {} input defects, all in logs/inputs.log (first: {first})",
                inputs.defects.len()
            );
        }
        let files = read_all(&cruise);
        let before = process_uncorrected(&cruise, &inputs, &files, for_fit, verbosity);
        Ok(Run {
            cruise,
            inputs,
            files,
            before,
        })
    }

    /// Fit the heading correction and reprocess every cast with it.
    fn fit_and_correct(&self, verbosity: Verbosity) -> Result<(HeadingFit, Vec<CastOutcome>)> {
        let fit = fit_headings(&self.cruise, &self.inputs, &self.before).context("heading fit")?;
        let after = process_all(
            &self.cruise,
            &self.inputs,
            &self.files,
            corrections(&fit),
            "correct",
            verbosity,
        );
        Ok((fit, after))
    }
}

/// `ladcp process`: profiles of every cast, no heading fit.
pub fn process(args: &CruiseArgs, verbosity: Verbosity) -> Result<Outcome> {
    let run = Run::start(load(args)?, verbosity, false)?;
    write_inputs_log(&args.out, &run.cruise, &run.inputs)?;
    write_cast_tables(&args.out, &run.cruise, &run.before)?;
    let product = cruise_product(&run.cruise, &run.before, None);
    write_products(&args.out, &run.cruise, &product)?;
    let ok = run.before.iter().filter(|o| o.result.is_ok()).count();
    let mut lines = vec![format!(
        "{ok} of {} casts processed; products in {}",
        run.before.len(),
        args.out.display()
    )];
    lines.extend(failures(&run.before));
    Ok(Outcome {
        code: summary_code(&run.before),
        lines,
    })
}

/// `ladcp heading`: process, fit the heading correction, reprocess with it.
pub fn heading(args: &HeadingArgs, verbosity: Verbosity) -> Result<Outcome> {
    let mut cruise = load(&args.cruise)?;
    if let Some(m) = args.model {
        cruise.heading.model = m;
    }
    let out = &args.cruise.out;
    let run = Run::start(cruise, verbosity, true)?;
    let (fit, after) = run.fit_and_correct(verbosity)?;
    write_inputs_log(out, &run.cruise, &run.inputs)?;
    write_cast_tables(out, &run.cruise, &after)?;
    let cmp = comparisons(&run.cruise, &run.before, &after, &fit);
    let table = write_heading(out, &run.before, &fit, &cmp)?;
    let product = cruise_product(&run.cruise, &run.before, Some((&after, &fit, &cmp)));
    write_products(out, &run.cruise, &product)?;
    report::write_report(&out.join("report"), &product)?;
    let fitted = fit.applied.iter().flatten().count();
    let applied = fit.applied.iter().flatten().filter(|a| a.applied()).count();
    let mut lines = vec![
        format!(
            "{} casts, {fitted} with a {} heading correction fitted, {applied} applied; products in {}",
            after.len(),
            fit.model.name(),
            out.display()
        ),
        String::new(),
        table,
    ];
    lines.extend(fit.groups.iter().flat_map(|g| g.notes.iter().cloned()));
    for g in &fit.field {
        lines.push(format!(
            "group {}: spurious field {:.0} nT at {:.1} degrees{}",
            g.group,
            g.strength_nt,
            g.alpha_deg,
            g.sigma
                .map_or(" (not determined by the data)".into(), |(s, a)| format!(
                    " (1-sigma {s:.0} nT, {a:.1} degrees)"
                ))
        ));
    }
    lines.extend(failures(&after));
    Ok(Outcome {
        code: summary_code(&after),
        lines,
    })
}

/// `ladcp report`: process and fit as `heading` does (when the cruise has
/// SADCP) and write the HTML report.
pub fn report(args: &CruiseArgs, verbosity: Verbosity) -> Result<Outcome> {
    let cruise = load(args)?;
    let for_fit = cruise.sadcp.is_some();
    let run = Run::start(cruise, verbosity, for_fit)?;
    let product = if run.inputs.sadcp.is_some() {
        let (fit, after) = run.fit_and_correct(verbosity)?;
        let cmp = comparisons(&run.cruise, &run.before, &after, &fit);
        cruise_product(&run.cruise, &run.before, Some((&after, &fit, &cmp)))
    } else {
        cruise_product(&run.cruise, &run.before, None)
    };
    let pages = report::write_report(&args.out, &product)?;
    Ok(Outcome {
        code: summary_code(&run.before),
        lines: vec![format!(
            "report: {} pages in {}",
            pages.len(),
            args.out.display()
        )],
    })
}
