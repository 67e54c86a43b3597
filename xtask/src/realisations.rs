//! `cargo xtask validate --realisations N`: one synthetic cruise (its casts,
//! ocean, ship and compass drawn from the scenario's seed) simulated with N
//! noise seeds, and the heading fits judged against the truth on each. One
//! realisation shows one draw of the noise; a bar missed on it may be the
//! draw or the method, and only the spread over draws tells which.
//!
//! Per realisation, model and compass group: the casts each model calls
//! well-defined and their largest (A, B) error, the errors over the
//! reported sigmas, the field model's fit, and the pooled mean
//! |LADCP - SADCP| against the true headings'. Printed, and written as the
//! section `SCENARIO-realisations` of docs/validation.md (the default seed)
//! or to `target/validate/SCENARIO-seedG-realisations.md` (another seed).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use ladcp::pipeline::{
    Applied, HeadingFit, Verbosity, comparisons, corrections, fit_headings, process_all,
    process_uncorrected, read_all, read_cruise_inputs,
};

use crate::validate::{
    BAR_AB_DEG, MODELS, Run, TruthRow, ab_error, generate, name, process_perfect, quantile,
    read_truth, rms_vs_truth, truth_by_cast, write_section,
};

/// Per model and group, over the realisations.
#[derive(Default)]
struct Tally {
    /// Realisations with at least one well-defined cast, and those whose
    /// well-defined casts are all within the 2-degree bar.
    with_defined: usize,
    met: usize,
    /// Every cast's error over its sigma (the larger of A and B).
    z: Vec<f64>,
    /// Per realisation: mean |LADCP - SADCP| over the perfect headings'.
    ratio: Vec<f64>,
    /// Per realisation: the profiles' RMS against the true ocean over the
    /// perfect headings' (pooled over the group's casts).
    profile_ratio: Vec<f64>,
    /// |(A, B) - truth| (the vector's length) of casts whose true amplitude
    /// is at least 10 degrees.
    err_large: Vec<f64>,
    /// Well-defined casts, and of those within 2 degrees in A and B.
    defined: usize,
    defined_within: usize,
    /// Casts of ordinary heading coverage (neither `LowHeadingCoverage`
    /// nor `NoComparison` nor `LowFlow`), and of those well-defined.
    ordinary: usize,
    ordinary_defined: usize,
    /// Casts fitted, and of those applied.
    fitted: usize,
    applied: usize,
    /// Per realisation: the model the group's casts carry.
    chosen: Vec<String>,
}

/// Run `n` noise realisations of `scenario`'s cruise drawn with `seed`.
pub fn run(root: &Path, run: &Run, n: u64, doc: &Path) -> Result<()> {
    let (scenario, seed) = (run.scenario, run.seed);
    let default_seed = seed == ladcp_sim::Scenario::DEFAULT_SEED;
    let mut label = if default_seed {
        scenario.to_string()
    } else {
        format!("{scenario}-seed{seed}")
    };
    label.push_str(&run.set_label());
    let to_doc = default_seed && run.set.is_empty();
    let mut rows = String::from(
        "| noise seed | model | group | well-defined casts | max error (deg), well-defined | error / sigma, median | mean \\|LADCP - SADCP\\| / perfect | profile RMS / perfect | field model |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let mut tally: BTreeMap<(usize, String), Tally> = BTreeMap::new();
    let mut per_cast = String::from(CAST_HEADER);
    for noise_seed in 1..=n {
        let dir = root
            .join("target/validate")
            .join(format!("{label}-noise{noise_seed}"));
        generate(scenario, false, seed, noise_seed, &dir)?;
        let cruise = run.load(&dir)?;
        let (_, truth) = read_truth(&dir)?;
        let truth_of = truth_by_cast(&cruise, &truth)?;
        let quiet = Verbosity::Quiet;
        let inputs = read_cruise_inputs(&cruise)?;
        let files = read_all(&cruise);
        let perfect = process_perfect(&cruise, &inputs, &files, &truth_of);
        let before = process_uncorrected(&cruise, &inputs, &files, true, quiet);
        for (m, model) in MODELS.into_iter().enumerate() {
            let mut c = cruise.clone();
            c.heading.model = model;
            let fit = fit_headings(&c, &inputs, &before)
                .with_context(|| format!("noise seed {noise_seed}: {} fit", name(model)))?;
            let after = process_all(&c, &inputs, &files, corrections(&fit), "correct", quiet);
            let cmp = comparisons(&c, &perfect, &after, &fit);
            let mut groups: Vec<&str> = Vec::new();
            for t in &truth_of {
                if !groups.contains(&t.row.compass_group.as_str()) {
                    groups.push(&t.row.compass_group);
                }
            }
            for g in groups {
                let entry = tally.entry((m, g.to_string())).or_default();
                let (mut defined, mut worst, mut z) = (0usize, 0.0f64, Vec::new());
                let mut chosen: Vec<&str> = Vec::new();
                let (mut sp, mut sa) = (0.0, 0.0);
                for (k, t) in truth_of.iter().enumerate() {
                    if t.row.compass_group != g {
                        continue;
                    }
                    let rms = |o: &[ladcp::pipeline::CastOutcome]| {
                        o[k].result
                            .as_ref()
                            .ok()
                            .and_then(|r| rms_vs_truth(r.final_profile(), &t.profile))
                    };
                    if let (Some(p), Some(a)) = (rms(&perfect), rms(&after)) {
                        sp += p * p;
                        sa += a * a;
                    }
                    let Some(a) = fit.applied[k].as_ref() else {
                        continue;
                    };
                    if !chosen.contains(&a.model.name()) {
                        chosen.push(a.model.name());
                    }
                    let (e, over_sigma) = ab_error(a, &t.row);
                    cast_row(&mut per_cast, noise_seed, name(model), a, &t.row);
                    entry.fitted += 1;
                    entry.applied += usize::from(a.applied());
                    if t.row.a_deg.hypot(t.row.b_deg) >= 10.0 {
                        entry
                            .err_large
                            .push((a.a_deg - t.row.a_deg).hypot(a.b_deg - t.row.b_deg));
                    }
                    let ordinary = !a.flags.iter().any(|f| {
                        matches!(
                            format!("{f:?}").as_str(),
                            "LowHeadingCoverage" | "NoComparison" | "LowFlow"
                        )
                    });
                    entry.ordinary += usize::from(ordinary);
                    if a.flags.is_empty() {
                        defined += 1;
                        worst = worst.max(e);
                        entry.defined += 1;
                        entry.defined_within += usize::from(e <= BAR_AB_DEG);
                        entry.ordinary_defined += usize::from(ordinary);
                    }
                    z.extend(over_sigma);
                }
                let profile_ratio = (sp > 0.0).then(|| (sa / sp).sqrt());
                entry.profile_ratio.extend(profile_ratio);
                entry.chosen.push(chosen.join("+"));
                let ratio =
                    cmp.table2.iter().find(|r| r.group == *g).map(|r| {
                        r.after.mean_diff_magnitude_m_s / r.before.mean_diff_magnitude_m_s
                    });
                let field = field_text(&fit, g);
                if defined > 0 {
                    entry.with_defined += 1;
                    entry.met += usize::from(worst <= BAR_AB_DEG);
                }
                entry.ratio.extend(ratio);
                let median = quantile(&mut z.clone(), 0.5);
                entry.z.extend(z);
                let _ = writeln!(
                    rows,
                    "| {noise_seed} | {} | {g} | {defined} | {} | {median:.2} | {} | {} | {field} |",
                    name(model),
                    if defined > 0 {
                        format!("{worst:.2}")
                    } else {
                        "-".into()
                    },
                    ratio.map_or("-".into(), |r| format!("{r:.3}")),
                    profile_ratio.map_or("-".into(), |r| format!("{r:.3}")),
                );
            }
        }
        eprintln!("noise seed {noise_seed} of {n} done");
    }
    let summary = summary_table(&mut tally);
    let body = format!(
        "The cruise of `cargo xtask validate --scenario {scenario} --seed {seed}` (its casts, \
         ocean, ship and compass) simulated with noise seeds 1 to {n}; noise seed {seed} is that \
         run's. For calibrated sigmas, error / sigma (the larger of A and B) is about 1.05 at the \
         median and 1.95 at the 90th percentile over independent errors; the field model's casts \
         share their group's error, so its values come in blocks of one group.\n\n\
         {summary}\n{rows}\n"
    );
    print!("{body}");
    let section = format!("{label}-realisations");
    let doc = if to_doc {
        doc.to_path_buf()
    } else {
        root.join("target/validate").join(format!("{section}.md"))
    };
    write_section(&doc, &section, &command(run, n), &body)?;
    eprintln!("wrote the {section} section of {}", doc.display());
    let csv = root
        .join("target/validate")
        .join(format!("{section}-casts.csv"));
    std::fs::write(&csv, per_cast).with_context(|| format!("writing {}", csv.display()))?;
    eprintln!("wrote each fitted cast's estimates to {}", csv.display());
    Ok(())
}

/// The command that makes a realisations run.
fn command(run: &Run, n: u64) -> String {
    format!(
        "cargo xtask validate --scenario {}{} --realisations {n}{}",
        run.scenario,
        if run.seed == ladcp_sim::Scenario::DEFAULT_SEED {
            String::new()
        } else {
            format!(" --seed {}", run.seed)
        },
        run.set_args()
    )
}

/// The columns of the per-cast CSV of a realisations run: the truth, the
/// applied correction and its sigma, the model's fit before the cast's own
/// evidence, and the cast's own evidence (empty where there is none).
const CAST_HEADER: &str = "noise_seed,model,group,cast,true_a_deg,true_b_deg,a_deg,b_deg,sigma_a_deg,sigma_b_deg,model_a_deg,model_b_deg,model_sigma_a_deg,model_sigma_b_deg,own_a_deg,own_b_deg,own_sigma_a_deg,own_sigma_b_deg,flags\n";

/// One fitted cast's row of the per-cast CSV ([`CAST_HEADER`]).
fn cast_row(out: &mut String, noise_seed: u64, model: &str, a: &Applied, t: &TruthRow) {
    let num = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x:.4}"));
    let pair = |s: Option<(f64, f64)>| format!("{},{}", num(s.map(|s| s.0)), num(s.map(|s| s.1)));
    let model_fit = a.model_fit.map(|e| (e.a_deg, e.b_deg));
    let own = a.own.map(|e| (e.a_deg, e.b_deg));
    let flags: Vec<String> = a.flags.iter().map(|f| format!("{f:?}")).collect();
    let _ = writeln!(
        out,
        "{noise_seed},{model},{},{},{:.4},{:.4},{:.4},{:.4},{},{},{},{},{},{}",
        a.group,
        a.id,
        t.a_deg,
        t.b_deg,
        a.a_deg,
        a.b_deg,
        pair(a.sigma_deg),
        pair(model_fit),
        pair(a.model_fit.and_then(|e| e.sigma_deg)),
        pair(own),
        pair(a.own.and_then(|e| e.sigma_deg)),
        flags.join(";"),
    );
}

/// The field model's fit of group `g` in one line (empty without one).
fn field_text(fit: &HeadingFit, g: &str) -> String {
    fit.field
        .iter()
        .find(|f| f.group == g)
        .map_or(String::new(), |f| match f.sigma {
            Some((ss, sa)) => format!(
                "{:.0} +- {:.0} nT at {:.1} +- {:.1} deg",
                f.strength_nt, ss, f.alpha_deg, sa
            ),
            None => format!(
                "{:.0} nT at {:.1} deg, undetermined",
                f.strength_nt, f.alpha_deg
            ),
        })
}

/// Issue 16's bars over the draws, one row per model and group.
fn summary_table(tally: &mut BTreeMap<(usize, String), Tally>) -> String {
    let mut summary = String::from(
        "| model | group | chosen | median \\|(A, B) - truth\\| (deg), amplitude >= 10 (casts) | error / sigma: median, 90th percentile (casts) | well-defined casts within 2 deg | well-defined of ordinary coverage | applied of fitted | mean \\|LADCP - SADCP\\| / perfect: min, median, max | profile RMS / perfect: median, max |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for ((m, g), t) in tally.iter_mut() {
        let (z50, z90) = (quantile(&mut t.z, 0.5), quantile(&mut t.z, 0.9));
        let (r0, r50, r1) = (
            quantile(&mut t.ratio, 0.0),
            quantile(&mut t.ratio, 0.5),
            quantile(&mut t.ratio, 1.0),
        );
        let (p50, p1) = (
            quantile(&mut t.profile_ratio, 0.5),
            quantile(&mut t.profile_ratio, 1.0),
        );
        let mut chosen: BTreeMap<&str, usize> = BTreeMap::new();
        for c in &t.chosen {
            *chosen.entry(c).or_default() += 1;
        }
        let chosen: Vec<String> = chosen.iter().map(|(c, k)| format!("{c} {k}")).collect();
        let pct = |a: usize, b: usize| {
            if b == 0 {
                "-".to_string()
            } else {
                format!("{a} of {b} ({:.0} %)", 100.0 * a as f64 / b as f64)
            }
        };
        let _ = writeln!(
            summary,
            "| {} | {g} | {} | {:.2} ({}) | {z50:.2}, {z90:.2} ({}) | {} | {} | {} | {r0:.3}, {r50:.3}, {r1:.3} | {p50:.3}, {p1:.3} |",
            name(MODELS[*m]),
            chosen.join(", "),
            quantile(&mut t.err_large, 0.5),
            t.err_large.len(),
            t.z.len(),
            pct(t.defined_within, t.defined),
            pct(t.ordinary_defined, t.ordinary),
            pct(t.applied, t.fitted),
        );
    }
    summary
}
