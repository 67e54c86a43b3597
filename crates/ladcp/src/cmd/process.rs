//! `ladcp process`, `ladcp heading` and `ladcp report`: a cruise end to end.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::atomic::{OutputDir, write_bytes_atomic};
use crate::config::{Cruise, HeadingModel};
use crate::convert::cruise_product;
use crate::layout::Layout;
use crate::pipeline::{
    CastOutcome, CastPart, CruiseInputs, HeadingFit, Verbosity, comparisons, constrained_pass,
    corrected_pass, corrections, create_dir, first_again, first_pass, first_pass_for_fit,
    fit_parts, process_for_products, progress_done, progress_println, progress_stage,
    progress_step, read_inputs, write_cast_tables, write_heading, write_inputs_log,
};
use crate::products::CruiseProduct;
use crate::{exit, exports, netcdf, plot, report};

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
    /// Embed the figures in the HTML report's pages (one file to share)
    /// instead of linking the PNG files beside it.
    #[arg(long)]
    pub self_contained: bool,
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
    /// Exit code: OK; PARTIAL when some casts failed; FAILED when all did.
    pub code: u8,
    /// Lines for the user.
    pub lines: Vec<String>,
}

/// An error raised before anything was processed: a bad command line,
/// configuration or output folder (exit code [`exit::USAGE`]).
#[derive(Debug)]
pub struct NothingProcessed;

impl std::fmt::Display for NothingProcessed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("nothing processed")
    }
}

impl std::error::Error for NothingProcessed {}

/// The cruise, checked, and its output folder, held.
fn load(args: &CruiseArgs, needs_sadcp: bool) -> Result<(Cruise, OutputDir)> {
    let checked = || -> Result<(Cruise, OutputDir)> {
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
        if needs_sadcp && cruise.sadcp.is_none() {
            anyhow::bail!(
                "{}: no [sadcp] table: the heading fit compares with the shipboard ADCP (add [sadcp] path = \"...\")",
                args.cruise.display()
            );
        }
        let out = OutputDir::prepare(&args.out, args.force)?;
        Ok((cruise, out))
    };
    let (cruise, out) = checked().context(NothingProcessed)?;
    if out.earlier_run_incomplete {
        eprintln!(
            "warning: an earlier run into {} did not finish (no {}): its products are rewritten now",
            args.out.display(),
            crate::atomic::COMPLETE_FILE
        );
    }
    Ok((cruise, out))
}

/// Marks the folder complete, with what was done.
fn finish(out: OutputDir, command: &str, outcomes: &[CastOutcome]) -> Result<()> {
    let ok = outcomes.iter().filter(|o| o.result.is_ok()).count();
    let text = format!(
        "command = \"{command}\"\nversion = \"{}\"\ncasts = {}\nprocessed = {ok}\nfailed = {}\n",
        env!("CARGO_PKG_VERSION"),
        outcomes.len(),
        outcomes.len() - ok
    );
    Ok(out.finish(&text)?)
}

/// Per-cast input defects, one line per cast with any (the details are in
/// the cast logs).
fn defect_lines(outcomes: &[CastOutcome]) -> Vec<String> {
    let mut lines: Vec<String> = outcomes
        .iter()
        .filter(|o| !o.defects.is_empty())
        .map(|o| {
            format!(
                "warning: cast {}: {} input defects (see logs/{}.log; first: {})",
                o.config.id,
                o.defects.len(),
                o.config.id,
                o.defects[0]
            )
        })
        .collect();
    for o in outcomes {
        for w in &o.sources.warnings {
            lines.push(format!("warning: cast {}: {w}", o.config.id));
        }
    }
    lines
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

fn write_products(
    out: &Layout,
    cruise: &Cruise,
    product: &CruiseProduct,
    verbosity: Verbosity,
) -> Result<()> {
    // The exports and NetCDF files on one thread, the figures on the others.
    let (files, figures) = rayon::join(
        || write_files(out, cruise, product),
        || {
            if cruise.output.figures {
                write_figures(out, cruise, product, verbosity)
            } else {
                Ok(())
            }
        },
    );
    files.and(figures)
}

/// The products of [`write_products`] other than the figures.
fn write_files(out: &Layout, cruise: &Cruise, product: &CruiseProduct) -> Result<()> {
    let copy = out.root().join("cruise.toml");
    let text = std::fs::read(&cruise.file)
        .with_context(|| format!("reading {}", cruise.file.display()))?;
    write_bytes_atomic(&copy, &text)?;
    write_bytes_atomic(
        &out.root().join("config.effective.toml"),
        cruise.effective_toml().as_bytes(),
    )?;
    create_dir(&out.folder(&["lad"])?)?;
    for cast in &product.casts {
        if let Some(text) = exports::lad(cast) {
            write_bytes_atomic(&out.lad(&cast.id)?, text.as_bytes())?;
        }
    }
    create_dir(&out.folder(&["odv"])?)?;
    write_bytes_atomic(&out.odv(&cruise.name)?, exports::odv(product).as_bytes())?;
    if cruise.output.netcdf {
        create_dir(&out.folder(&["nc"])?)?;
        for cast in &product.casts {
            netcdf::write_cast(&out.netcdf(&cast.id)?, cast)?;
        }
        if !product.casts.is_empty() {
            netcdf::write_cruise(&out.netcdf(&cruise.name)?, product)?;
        }
    }
    Ok(())
}

/// Every figure of the casts and the cruise, rendered in parallel, as PNG
/// (and SVG when `[output] svg`).
fn write_figures(
    out: &Layout,
    cruise: &Cruise,
    product: &CruiseProduct,
    verbosity: Verbosity,
) -> Result<()> {
    use rayon::prelude::*;
    let formats: &[plot::Format] = if cruise.output.svg {
        &[plot::Format::Png, plot::Format::Svg]
    } else {
        &[plot::Format::Png]
    };
    let mut jobs: Vec<(std::path::PathBuf, Vec<plot::Figure<'_>>)> = Vec::new();
    for cast in &product.casts {
        let dir = out.figures(&cast.id)?;
        jobs.extend(
            plot::cast_figures(cast)
                .into_iter()
                .map(|f| (dir.clone(), vec![f])),
        );
    }
    let dir = out.figures("cruise")?;
    jobs.extend(
        plot::cruise_figures(product)
            .into_iter()
            .map(|f| (dir.clone(), vec![f])),
    );
    progress_stage("figures", jobs.len(), verbosity);
    jobs.par_iter().try_for_each(|(dir, figs)| {
        plot::write_figures(dir, figs, formats)?;
        progress_step(verbosity);
        anyhow::Ok(())
    })?;
    Ok(())
}

/// How the report shows figures: linked to the PNG files when they are
/// written (`rel`: the figures folder relative to the report's), else
/// embedded.
fn report_figures<'a>(cruise: &Cruise, args: &CruiseArgs, rel: &'a str) -> report::Figures<'a> {
    if cruise.output.figures && !args.self_contained {
        report::Figures::Linked(rel)
    } else {
        report::Figures::Embedded
    }
}

/// OK when every cast was processed, PARTIAL when some were, FAILED when none.
fn summary_code(outcomes: &[CastOutcome]) -> u8 {
    let failed = outcomes.iter().filter(|o| o.result.is_err()).count();
    match failed {
        0 => exit::OK,
        n if n == outcomes.len() => exit::FAILED,
        _ => exit::PARTIAL,
    }
}

/// Stage times, said on standard error with `-v` (`stage <name>: <s> s`;
/// `cargo xtask bench-cruise` reads them).
/// The stage that starts is named in the run's progress bar.
struct Stages {
    verbosity: Verbosity,
    last: std::time::Instant,
}

impl Stages {
    fn new(verbosity: Verbosity) -> Self {
        Stages {
            verbosity,
            last: std::time::Instant::now(),
        }
    }

    /// Stage `name` is done; `next` starts.
    fn done(&mut self, name: &str, next: Option<&str>) {
        let now = std::time::Instant::now();
        if self.verbosity == Verbosity::Verbose {
            let line = format!("stage {name}: {:.3} s", (now - self.last).as_secs_f64());
            progress_println(&line, self.verbosity);
        }
        match next {
            Some(next) => progress_stage(next, 1, self.verbosity),
            None => progress_done(self.verbosity),
        }
        self.last = now;
    }
}

/// Whether a command fits the heading correction.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Fit {
    /// Never (`process`).
    No,
    /// When the SADCP can be read (`report`).
    IfSadcp,
    /// Always; an unreadable SADCP is an error (`heading`).
    Required,
}

/// A cruise read and processed without heading correction: where every
/// cruise command starts. Casts are read from disk as they are processed
/// ([`process_streaming`]), so memory holds their results, not their files.
struct Run {
    cruise: Cruise,
    inputs: CruiseInputs,
    before: Vec<CastOutcome>,
    /// Each cast's part of the heading fit, made in the first pass (empty
    /// without a fit).
    parts: Vec<CastPart>,
}

impl Run {
    /// Read and process without heading correction (the first pass of
    /// [`first_pass`], for a fit when `fit` asks for one and the SADCP
    /// could be read). A command that does not need the SADCP is not
    /// stopped by it.
    fn start(cruise: Cruise, verbosity: Verbosity, fit: Fit) -> Result<Self> {
        progress_stage("cruise inputs", 1, verbosity);
        // The SADCP-constrained final inversion needs the SADCP too.
        let required = fit == Fit::Required || cruise.sadcp_constraint_sigma_m_s.is_some();
        let inputs = read_inputs(&cruise, required)?;
        let for_fit = fit != Fit::No && inputs.sadcp.is_some();
        if let (false, Some(first)) = (verbosity == Verbosity::Quiet, inputs.defects.first()) {
            eprintln!(
                "warning: {} input defects, all in logs/inputs.log (first: {first})",
                inputs.defects.len()
            );
        }
        let none =
            |_| Box::new(ladcp_compass::NoCorrection) as Box<dyn ladcp_compass::HeadingCorrection>;
        // The results serve the products alone; for a fit, each cast's
        // part of it is made first.
        let (before, parts) = if for_fit {
            first_pass_for_fit(&cruise, &inputs, verbosity)?
        } else {
            let first = first_pass(&cruise, false);
            let before = process_for_products(&first, &inputs, none, "process", verbosity);
            (before, Vec::new())
        };
        if verbosity != Verbosity::Quiet {
            for line in defect_lines(&before) {
                eprintln!("{line}");
            }
        }
        Ok(Run {
            cruise,
            inputs,
            before,
            parts,
        })
    }

    /// The SADCP coverage warnings of the fit, added to the casts of the
    /// corrected pass and said on standard error (unless quiet).
    fn sadcp_warnings(&self, fit: &HeadingFit, after: &mut [CastOutcome], verbosity: Verbosity) {
        let (Some(path), Some(data)) = (&self.cruise.sadcp, &self.inputs.sadcp) else {
            return;
        };
        let before: Vec<usize> = after.iter().map(|o| o.sources.warnings.len()).collect();
        crate::provenance::add_sadcp_warnings(path, data, &fit.windows, after);
        if verbosity != Verbosity::Quiet {
            for (o, n) in after.iter().zip(before) {
                for w in &o.sources.warnings[n..] {
                    eprintln!("warning: cast {}: {w}", o.config.id);
                }
            }
        }
    }

    /// The products' profiles when `[sadcp] constraint_sigma_m_s` is set:
    /// `outcomes` processed again, each cast with its correction and the
    /// SADCP over it as a constraint (the heading fit and its comparisons
    /// keep the unconstrained `outcomes`); `None` when it is not set.
    fn constrained(
        &self,
        outcomes: &[CastOutcome],
        fit: Option<&HeadingFit>,
        verbosity: Verbosity,
        stages: &mut Stages,
    ) -> Option<Vec<CastOutcome>> {
        // Each cast's correction as the pass before had it: the fit's, or none.
        let correction = |k: usize| match fit {
            Some(f) => corrections(f)(k),
            None => {
                Box::new(ladcp_compass::NoCorrection) as Box<dyn ladcp_compass::HeadingCorrection>
            }
        };
        let mut fin =
            constrained_pass(&self.cruise, &self.inputs, outcomes, correction, verbosity)?;
        if let Some(f) = fit {
            self.sadcp_warnings(f, &mut fin, Verbosity::Quiet);
        }
        stages.done("SADCP-constrained pass", None);
        Some(fin)
    }

    /// Fit the heading correction on the first pass's parts and process
    /// every cast again with it from its files (the first pass kept no
    /// pings: [`first_pass_for_fit`], [`corrected_pass`]).
    fn fit_and_correct(
        &mut self,
        verbosity: Verbosity,
        stages: &mut Stages,
    ) -> Result<(HeadingFit, Vec<CastOutcome>)> {
        let (cruise, inputs) = (&self.cruise, &self.inputs);
        let fit = fit_parts(cruise, inputs, &mut self.parts, |k| {
            first_again(cruise, inputs, k)
        })
        .context("heading fit")?;
        self.parts = Vec::new();
        stages.done("fit", Some("correct casts"));
        let after = corrected_pass(
            cruise,
            inputs,
            &mut self.before,
            corrections(&fit),
            verbosity,
        );
        stages.done("corrected pass", Some("tables"));
        Ok((fit, after))
    }
}

/// `ladcp process`: profiles of every cast, no heading fit.
pub fn process(args: &CruiseArgs, verbosity: Verbosity) -> Result<Outcome> {
    let (cruise, dir) = load(args, false)?;
    let out = Layout::new(dir.path());
    let mut stages = Stages::new(verbosity);
    let run = Run::start(cruise, verbosity, Fit::No)?;
    stages.done("read and process", Some("tables"));
    let fin = run.constrained(&run.before, None, verbosity, &mut stages);
    let shown = fin.as_deref().unwrap_or(&run.before);
    write_inputs_log(&out, &run.cruise, &run.inputs)?;
    write_cast_tables(&out, &run.cruise, shown, None)?;
    let product = cruise_product(&run.cruise, shown, None);
    stages.done("tables", Some("products"));
    write_products(&out, &run.cruise, &product, verbosity)?;
    stages.done("netcdf and figures", None);
    finish(dir, "process", &run.before)?;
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
    let (mut cruise, dir) = load(&args.cruise, true)?;
    if let Some(m) = args.model {
        cruise.heading.model = m;
    }
    let out = Layout::new(dir.path());
    let mut stages = Stages::new(verbosity);
    let mut run = Run::start(cruise, verbosity, Fit::Required)?;
    stages.done("read and process", Some("fit"));
    let (mut fit, mut after) = run.fit_and_correct(verbosity, &mut stages)?;
    run.sadcp_warnings(&fit, &mut after, verbosity);
    let fin = run.constrained(&after, Some(&fit), verbosity, &mut stages);
    let shown = fin.as_deref().unwrap_or(&after);
    write_inputs_log(&out, &run.cruise, &run.inputs)?;
    let cmp = comparisons(&run.cruise, &run.before, &after, &fit);
    // The heading table and the error fields' NetCDF first: its buffer
    // (every cast's fields) is gone before the figures' pixels come.
    let table = write_heading(&out, &run.cruise, &run.before, &fit, &cmp)?;
    let product = cruise_product(&run.cruise, &run.before, Some((shown, &fit, &cmp)));
    // Every cast's error fields are in `fields/` and the product now: the
    // fit's copies go before the figures' pixels come.
    for s in &mut fit.search {
        (s.raw, s.smoothed) = (None, None);
    }
    stages.done("heading tables", Some("products"));
    // The cast tables (CSV, logs: one thread) are written while the
    // figures render on the others.
    let (tables, products) = rayon::join(
        || write_cast_tables(&out, &run.cruise, shown, Some(&fit)),
        || write_products(&out, &run.cruise, &product, verbosity),
    );
    tables.and(products)?;
    stages.done("cast tables, netcdf and figures", Some("report"));
    report::write_report(
        &out.report(),
        &product,
        report_figures(&run.cruise, &args.cruise, "../figures"),
    )?;
    stages.done("report", None);
    finish(dir, "heading", &after)?;
    let fitted = fit.applied.iter().flatten().count();
    let applied = fit.applied.iter().flatten().filter(|a| a.applied()).count();
    let mut lines = vec![
        format!(
            "{} cast{}, {fitted} with a heading correction fitted (model {}), {applied} applied; products in {}",
            after.len(),
            if after.len() == 1 { "" } else { "s" },
            fit.model.name(),
            args.cruise.out.display()
        ),
        String::new(),
        table,
    ];
    lines.extend(fit.groups.iter().flat_map(|g| g.notes.iter().cloned()));
    lines.extend(fit.field.iter().map(field_line));
    lines.extend(failures(&after));
    Ok(Outcome {
        code: summary_code(&after),
        lines,
    })
}

/// The terminal's line of a group's field: its strength and angle with
/// their 1-sigma; an angle whose sigma passes a quarter circle is said to
/// be undetermined, and a strength within two sigmas of zero not told
/// from no field.
fn field_line(g: &ladcp_gridopt::FieldFit) -> String {
    let sigma = match g.sigma {
        None => " (not determined by the data)".to_string(),
        Some((s, a)) if a > 90.0 => format!(" (1-sigma {s:.0} nT; the direction not determined)"),
        Some((s, a)) => format!(" (1-sigma {s:.0} nT, {a:.1} degrees)"),
    };
    let zero = match g.sigma {
        Some((s, _)) if g.strength_nt < 2.0 * s => ": not told from no field",
        _ => "",
    };
    format!(
        "group {}: spurious field {:.0} nT at {:.1} degrees{sigma}{zero}",
        g.group, g.strength_nt, g.alpha_deg
    )
}

/// `ladcp report`: the HTML report. In a folder where `ladcp heading`
/// left current products, their pages and figures
/// (`cmd/report_reuse.rs`: no cast read or processed);
/// else process and fit as `heading` does (when the cruise has SADCP), and
/// say why.
pub fn report(args: &CruiseArgs, verbosity: Verbosity) -> Result<Outcome> {
    let earlier = super::report_reuse::Earlier::read(&args.out);
    let (cruise, dir) = load(args, false)?;
    let embed = matches!(
        report_figures(&cruise, args, "figures"),
        report::Figures::Embedded
    );
    let say = |line: String| {
        if verbosity != Verbosity::Quiet {
            progress_println(&line, verbosity);
        }
    };
    match super::report_reuse::reuse(&cruise, &Layout::new(dir.path()), &earlier, embed) {
        Ok(r) => {
            say(format!(
                "report: reused the products of the earlier heading run ({} casts, inputs' sha256 and configuration as recorded in their NetCDF files): no cast read or processed",
                r.casts
            ));
            dir.finish(&format!(
                "command = \"report\"\nversion = \"{}\"\ncasts = {n}\nprocessed = 0\nreused = {n}\nfailed = 0\n",
                env!("CARGO_PKG_VERSION"),
                n = r.casts
            ))?;
            return Ok(Outcome {
                code: exit::OK,
                lines: vec![format!(
                    "report: {} pages in {} (the heading run's products, reused)",
                    r.pages.len(),
                    args.out.display()
                )],
            });
        }
        Err(why) => say(format!("report: processing every cast: {why}")),
    }
    let mut run = Run::start(cruise, verbosity, Fit::IfSadcp)?;
    let mut stages = Stages::new(verbosity);
    let product = if run.inputs.sadcp.is_some() {
        let (fit, mut after) = run.fit_and_correct(verbosity, &mut stages)?;
        run.sadcp_warnings(&fit, &mut after, verbosity);
        let cmp = comparisons(&run.cruise, &run.before, &after, &fit);
        let fin = run.constrained(&after, Some(&fit), verbosity, &mut stages);
        let shown = fin.as_deref().unwrap_or(&after);
        cruise_product(&run.cruise, &run.before, Some((shown, &fit, &cmp)))
    } else {
        let fin = run.constrained(&run.before, None, verbosity, &mut stages);
        cruise_product(&run.cruise, fin.as_deref().unwrap_or(&run.before), None)
    };
    let out = Layout::new(dir.path());
    if run.cruise.output.figures && !args.self_contained {
        write_figures(&out, &run.cruise, &product, verbosity)?;
    }
    progress_stage("report", 1, verbosity);
    let pages = report::write_report(
        dir.path(),
        &product,
        report_figures(&run.cruise, args, "figures"),
    )?;
    stages.done("report", None);
    finish(dir, "report", &run.before)?;
    Ok(Outcome {
        code: summary_code(&run.before),
        lines: vec![format!(
            "report: {} pages in {}",
            pages.len(),
            args.out.display()
        )],
    })
}

#[cfg(test)]
mod tests {
    use super::field_line;

    fn field(strength_nt: f64, sigma: Option<(f64, f64)>) -> ladcp_gridopt::FieldFit {
        ladcp_gridopt::FieldFit {
            group: "A".into(),
            strength_nt,
            alpha_deg: 36.2,
            n_casts: 10,
            sigma,
            within_cast_correlation: 0.5,
            casts: Vec::new(),
        }
    }

    // A determined field is given with its sigmas; an angle sigma past a
    // quarter circle (the example's group without a compass error: 437
    // degrees) is not a number to print, and a strength within two sigmas
    // of zero is said to be one.
    #[test]
    fn the_field_line_says_what_the_data_determine() {
        assert_eq!(
            field_line(&field(5112.0, Some((453.0, 6.4)))),
            "group A: spurious field 5112 nT at 36.2 degrees (1-sigma 453 nT, 6.4 degrees)"
        );
        let weak = field_line(&field(68.0, Some((415.0, 437.4))));
        assert!(
            weak.ends_with(
                "(1-sigma 415 nT; the direction not determined): not told from no field"
            ),
            "{weak}"
        );
        assert!(field_line(&field(0.0, None)).ends_with("(not determined by the data)"));
    }
}
