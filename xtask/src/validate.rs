//! `cargo xtask validate`: a synthetic cruise from `ladcp-sim` through the
//! library pipeline, against the simulator's truth.
//!
//! Every cast is processed with the TRUE compass correction (the "perfect
//! headings" baseline), uncorrected, and corrected by each heading model
//! (sinusoid, exact, field) fitted against the SADCP. The comparisons: the
//! recovered (A, B) against the truth's first harmonic, the LADCP - SADCP
//! differences (per cast and pooled per compass group, the seed's Table 2),
//! the profiles against the true ocean, and the clock offsets. The tables
//! are printed and written as Markdown into a section of
//! `docs/validation.md` that the same command regenerates.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use ladcp::config::{Cruise, HeadingModel};
use ladcp::pipeline::{
    Applied, CastFiles, CastOutcome, CruiseInputs, HeadingFit, Verbosity, compare, corrections,
    fit_headings, process_all, process_uncorrected, read_all, read_cruise_inputs,
};
use ladcp_compass::{CompassModel, HeadingCorrection};
use ladcp_sadcp::{CruiseStats, Metrics};
use ladcp_shear::Profile;
use serde::Deserialize;

/// Bars from issues 6 and 8.
pub(crate) const BAR_AB_DEG: f64 = 2.0;
const BAR_MEAN_DIFF_RATIO: f64 = 0.10;
const BAR_INVERSE_RMS_M_S: f64 = 0.02;
const BAR_SHEAR_RMS_M_S: f64 = 0.03;

pub(crate) const MODELS: [HeadingModel; 4] = [
    HeadingModel::Auto,
    HeadingModel::Sinusoid,
    HeadingModel::Exact,
    HeadingModel::Field,
];

#[derive(Deserialize)]
struct TruthFile {
    cruise: TruthCruise,
    cast: Vec<toml::Table>,
}

#[derive(Deserialize)]
struct TruthCruise {
    ping_interval_s: f64,
}

#[derive(Deserialize)]
pub(crate) struct TruthRow {
    pub(crate) id: String,
    pub(crate) compass_group: String,
    horizontal_nt: f64,
    pub(crate) a_deg: f64,
    pub(crate) b_deg: f64,
    clock_offset_s: f64,
}

/// One cast's truth.
pub(crate) struct Truth {
    pub(crate) row: TruthRow,
    pub(crate) model: CompassModel,
    /// The true ocean on its 1 m grid: depth, u, v.
    pub(crate) profile: Vec<(f64, f64, f64)>,
}

pub(crate) fn read_truth(dir: &Path) -> Result<(f64, Vec<Truth>)> {
    let file = dir.join("truth/truth.toml");
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    let t: TruthFile = toml::from_str(&text).with_context(|| format!("{}", file.display()))?;
    let mut out = Vec::new();
    for table in t.cast {
        let value = toml::Value::Table(table);
        let row: TruthRow = value.clone().try_into().context("truth cast")?;
        let model: CompassModel = value
            .try_into()
            .with_context(|| format!("truth cast {}: compass model", row.id))?;
        let pfile = dir.join(format!("truth/profiles/{}.csv", row.id));
        let ptext = std::fs::read_to_string(&pfile)
            .with_context(|| format!("reading {}", pfile.display()))?;
        let mut profile = Vec::new();
        for (n, line) in ptext.lines().enumerate().skip(1) {
            let f: Vec<f64> = line
                .split(',')
                .map(str::parse)
                .collect::<Result<_, _>>()
                .with_context(|| format!("{} line {}", pfile.display(), n + 1))?;
            let [z, u, v] = f[..] else {
                bail!("{} line {}: expected 3 columns", pfile.display(), n + 1);
            };
            profile.push((z, u, v));
        }
        out.push(Truth {
            row,
            model,
            profile,
        });
    }
    Ok((t.cruise.ping_interval_s, out))
}

/// The truth of each of the cruise's casts, in its order.
pub(crate) fn truth_by_cast<'a>(cruise: &Cruise, truth: &'a [Truth]) -> Result<Vec<&'a Truth>> {
    cruise
        .casts
        .iter()
        .map(|c| {
            truth
                .iter()
                .find(|t| t.row.id == c.id)
                .with_context(|| format!("cast {} has no truth", c.id))
        })
        .collect()
}

/// The `q` quantile of `v` (sorted in place), interpolated linearly
/// between the order statistics at `(len - 1) q` (Hyndman and Fan's type
/// 7, numpy's default): the median of an even count is the mean of the two
/// middle values. NaN for an empty slice.
pub(crate) fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let Some(last) = v.len().checked_sub(1) else {
        return f64::NAN;
    };
    let x = last as f64 * q.clamp(0.0, 1.0);
    let (i, frac) = (x.floor() as usize, x.fract());
    if i >= last {
        v[last]
    } else {
        v[i] + frac * (v[i + 1] - v[i])
    }
}

/// A correction's error against the truth's first harmonic, degrees (the
/// larger of A's and B's), and that over its sigma (the larger of the two
/// ratios) where it has one.
pub(crate) fn ab_error(a: &Applied, t: &TruthRow) -> (f64, Option<f64>) {
    let (ea, eb) = ((a.a_deg - t.a_deg).abs(), (a.b_deg - t.b_deg).abs());
    let over_sigma = a
        .sigma_deg
        .filter(|s| s.0 > 0.0 && s.1 > 0.0)
        .map(|(sa, sb)| (ea / sa).max(eb / sb));
    (ea.max(eb), over_sigma)
}

/// Every cast processed with the simulator's true compass correction.
pub(crate) fn process_perfect(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    files: &[Result<CastFiles, ladcp::pipeline::ReadError>],
    truth_of: &[&Truth],
) -> Vec<CastOutcome> {
    process_all(
        cruise,
        inputs,
        files,
        |k| Box::new(truth_of[k].model.clone()) as Box<dyn HeadingCorrection>,
        "perfect",
        Verbosity::Quiet,
    )
}

/// RMS per component of the profile minus the truth averaged over each of
/// its cells, m/s, over the water column the profile covers.
pub(crate) fn rms_vs_truth(p: &Profile, truth: &[(f64, f64, f64)]) -> Option<f64> {
    let dz = match p.depth_m[..] {
        [a, b, ..] => b - a,
        _ => return None,
    };
    let (mut ss, mut n) = (0.0, 0usize);
    for ((z, u), v) in p.depth_m.iter().zip(&p.u_m_s).zip(&p.v_m_s) {
        if !(u.is_finite() && v.is_finite()) {
            continue;
        }
        let inside: Vec<_> = truth
            .iter()
            .filter(|t| (t.0 - z).abs() < 0.5 * dz)
            .collect();
        if inside.is_empty() {
            continue;
        }
        let m = inside.len() as f64;
        let tu = inside.iter().map(|t| t.1).sum::<f64>() / m;
        let tv = inside.iter().map(|t| t.2).sum::<f64>() / m;
        ss += (u - tu).powi(2) + (v - tv).powi(2);
        n += 1;
    }
    (n > 0).then(|| (ss / (2 * n) as f64).sqrt())
}

/// One corrected run.
struct ModelRun {
    model: HeadingModel,
    fit: HeadingFit,
    after: Vec<CastOutcome>,
    fit_s: f64,
    reprocess_s: f64,
}

impl ModelRun {
    /// Flags of cast `k` from the search (`None`: not in the search).
    fn flags(&self, k: usize) -> Option<String> {
        let j = self.fit.cast_index.iter().position(|&c| c == k)?;
        let f = &self.fit.search[j].flags;
        Some(if f.is_empty() {
            String::new()
        } else {
            f.iter()
                .map(|f| format!("{f:?}"))
                .collect::<Vec<_>>()
                .join(";")
        })
    }
}

pub(crate) fn name(m: HeadingModel) -> &'static str {
    m.name()
}

fn f(x: Option<f64>, digits: usize) -> String {
    x.filter(|x| x.is_finite())
        .map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// A bar's verdict; `None` when there is nothing to judge (a bar on
/// well-defined casts where no cast is well-defined: the flags say the data
/// do not fix (A, B) to the target, which the bar does not cover).
fn ok(met: Option<bool>) -> &'static str {
    match met {
        Some(true) => "met",
        Some(false) => "**not met**",
        None => "nothing to judge",
    }
}

/// What to validate: a scenario, the simulator's seed for it, and
/// configuration keys set on the generated cruise (`--set`).
pub struct Run<'a> {
    pub scenario: &'a str,
    pub seed: u64,
    pub set: &'a [(String, toml::Value)],
}

impl Run<'_> {
    /// The generated cruise's configuration with `set` applied.
    pub fn load(&self, dir: &Path) -> Result<Cruise> {
        Ok(ladcp::api::load(&dir.join("cruise.toml"), &[], self.set)?)
    }

    /// What the keys add to a section's label: `-set-KEY-VALUE...`.
    pub fn set_label(&self) -> String {
        self.set
            .iter()
            .map(|(k, v)| format!("-{k}-{v}").replace(['"', ' '], ""))
            .collect()
    }

    /// The keys as command-line arguments.
    pub fn set_args(&self) -> String {
        self.set
            .iter()
            .map(|(k, v)| format!(" --set {k}={v}"))
            .collect()
    }
}

/// Run the validation of `scenario`: generate it into `out` (the example
/// uses `fixtures/example` unless `out` is given), process, fit, compare,
/// print, and write its section of `doc`.
/// With `noise_free`, the simulator adds no measurement noise (instrument,
/// GPS, SADCP): what remains of a misfit is the method's, not the noise's;
/// its section is `<scenario>-noise-free`. With a `seed` other than the
/// simulator's default the cruise is another realisation of the scenario;
/// its section (`<label>-seed<N>`) goes to `target/validate/<label>.md`,
/// not to `doc`, as a check on the committed one. A `noise_seed` other
/// than `seed` draws the noise of that draw of `--realisations` (label
/// `-noise<N>`, also to `target/validate/`).
pub fn run(
    root: &Path,
    run: &Run,
    out: Option<PathBuf>,
    noise_free: bool,
    noise_seed: Option<u64>,
    doc: &Path,
) -> Result<()> {
    let (scenario, seed) = (run.scenario, run.seed);
    let noise = noise_seed.filter(|&n| n != seed);
    let mut label = if noise_free {
        format!("{scenario}-noise-free")
    } else {
        scenario.to_string()
    };
    let default_seed = seed == ladcp_sim::Scenario::DEFAULT_SEED;
    if !default_seed {
        label = format!("{label}-seed{seed}");
    }
    if let Some(n) = noise {
        label = format!("{label}-noise{n}");
    }
    label.push_str(&run.set_label());
    let to_doc = default_seed && run.set.is_empty() && noise.is_none();
    let dir = match (scenario, out, noise_free, to_doc) {
        ("example", None, false, true) => root.join("fixtures/example"),
        (_, out, _, _) => {
            let dir = out.unwrap_or_else(|| root.join("target/validate").join(&label));
            generate(scenario, noise_free, seed, noise.unwrap_or(seed), &dir)?;
            dir
        }
    };
    let cruise = run.load(&dir)?;
    let (ping_s, truth) = read_truth(&dir)?;
    let truth_of = truth_by_cast(&cruise, &truth)?;
    let quiet = Verbosity::Quiet;
    let t = Instant::now();
    let inputs = read_cruise_inputs(&cruise)?;
    let files = read_all(&cruise);
    let read_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let perfect = process_perfect(&cruise, &inputs, &files, &truth_of);
    let perfect_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    // As `ladcp heading` does.
    let before = process_uncorrected(&cruise, &inputs, &files, true, quiet);
    let process_s = t.elapsed().as_secs_f64();
    let mut runs = Vec::new();
    for model in MODELS {
        let mut c = cruise.clone();
        c.heading.model = model;
        let t = Instant::now();
        let fit =
            fit_headings(&c, &inputs, &before).with_context(|| format!("{} fit", name(model)))?;
        let fit_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let after = process_all(&c, &inputs, &files, corrections(&fit), "correct", quiet);
        runs.push(ModelRun {
            model,
            fit,
            after,
            fit_s,
            reprocess_s: t.elapsed().as_secs_f64(),
        });
    }
    let n = cruise.casts.len();
    let report = Report {
        cruise: &cruise,
        truth: &truth,
        truth_of: &truth_of,
        perfect: &perfect,
        before: &before,
        runs: &runs,
        ping_s,
    };
    let mut bars: Vec<Bar> = Vec::new();
    let md = report.header(scenario);
    let prof = report.profiles(&mut bars);
    let (ab, ab_summary) = report.ab(&mut bars);
    let diff = report.diff();
    let groups = report.groups();
    let table2 = report.table2(&groups, &mut bars);
    let (truth_field, field) = report.fields(&groups);
    let timing = timing_table(read_s, perfect_s, process_s, &runs);

    let mut bar_table = String::from("| bar | result | |\n| --- | --- | --- |\n");
    for (what, value, met) in &bars {
        let _ = writeln!(bar_table, "| {what} | {value} | {} |", ok(*met));
    }

    let per_cast = n <= 40;
    let mut section = md;
    let _ = writeln!(section, "### Bars\n\n{bar_table}");
    let _ = writeln!(
        section,
        "### Table 2: SADCP - LADCP per compass group (m/s)\n\n\
         Pooled over the compared cells of the casts compared in every run; \
         `perfect` is the processing with the simulator's true compass correction.\n\n{table2}"
    );
    let _ = writeln!(
        section,
        "### Recovered (A, B), degrees\n\n\
         Truth: the first harmonic of the true correction (truth.toml `a_deg`, `b_deg`). \
         Each model's casts are well-defined when it flags nothing. The sinusoid carries the search's flags (`search flags`). The exact model carries the search's flags on the data (coverage, flow, contrast, comparison) and its own `FlatField` when its window's field leaves A or B less certain than `max_sigma_deg`. The field model has its own (`FlatField` when the group's field leaves A or B less certain than `max_sigma_deg`, `NoComparison` when the cast inherits its group's field). Sigmas are 1-sigma, degrees: the search's for the sinusoid, the window's field for the exact model, the group's field for the field model. The exact and field models report the first harmonic of their fitted correction. `error / sigma` is the larger of `|A error| / sigma_A` and `|B error| / sigma_B` per cast: for calibrated sigmas about 1.0 at the median and 2.0 at the 90th percentile.\n\n{ab_summary}\n{truth_field}{field}"
    );
    if per_cast {
        let _ = writeln!(section, "{ab}");
        let _ = writeln!(section, "### Mean |LADCP - SADCP| per cast (m/s)\n\n{diff}");
        let _ = writeln!(
            section,
            "### Profiles against the true ocean: RMS per component (m/s), clock offsets\n\n{prof}"
        );
    }
    let _ = writeln!(section, "### Wall time\n\n{timing}");
    println!("{section}");
    let doc = if to_doc {
        doc.to_path_buf()
    } else {
        root.join("target/validate").join(format!("{label}.md"))
    };
    let command = format!(
        "cargo xtask validate --scenario {scenario}{}{}{}{}",
        if noise_free { " --noise-free" } else { "" },
        if default_seed {
            String::new()
        } else {
            format!(" --seed {seed}")
        },
        noise.map_or(String::new(), |n| format!(" --noise-seed {n}")),
        run.set_args()
    );
    write_section(&doc, &label, &command, &section)?;
    println!("wrote the {label} section of {}", doc.display());
    Ok(())
}

/// A bar: what it asks, the result, whether it is met (`None`: nothing to
/// judge).
type Bar = (String, String, Option<bool>);

/// What the sections of one validation run read: the cruise, its truth,
/// and every processing of it.
#[derive(Clone, Copy)]
struct Report<'a> {
    cruise: &'a Cruise,
    truth: &'a [Truth],
    truth_of: &'a [&'a Truth],
    perfect: &'a [CastOutcome],
    before: &'a [CastOutcome],
    runs: &'a [ModelRun],
    ping_s: f64,
}

impl<'a> Report<'a> {
    /// The LADCP - SADCP metrics of cast `k` of a processing, in the first
    /// run's SADCP windows.
    fn metrics(&self, o: &[CastOutcome], k: usize) -> Option<Metrics> {
        let r = o[k].result.as_ref().ok()?;
        compare(r, self.runs[0].fit.windows[k].as_ref().ok()?, self.cruise)
    }

    /// The opening paragraph and the casts that failed to process.
    fn header(&self, scenario: &str) -> String {
        let Report {
            cruise,
            perfect,
            before,
            ping_s,
            ..
        } = *self;
        let n = cruise.casts.len();
        let mut md = String::new();
        let _ = writeln!(
            md,
            "Cruise {} ({} casts, ping interval {ping_s} s), generated by `ladcp-sim` scenario `{scenario}`; \
             {} machine threads.\n",
            cruise.name,
            n,
            std::thread::available_parallelism().map_or(1, |p| p.get())
        );
        let failed: Vec<String> = before
            .iter()
            .chain(perfect)
            .filter_map(|o| {
                o.result
                    .as_ref()
                    .err()
                    .map(|e| format!("cast {}: {e}", o.config.id))
            })
            .collect();
        if !failed.is_empty() {
            let _ = writeln!(md, "Casts that failed to process:\n");
            for l in &failed {
                let _ = writeln!(md, "- {l}");
            }
            let _ = writeln!(md);
        }
        md
    }

    /// Profiles and clock offsets against the truth, with their bars.
    fn profiles(&self, bars: &mut Vec<Bar>) -> String {
        let Report {
            cruise,
            truth_of,
            perfect,
            before,
            runs,
            ping_s,
            ..
        } = *self;
        let n = cruise.casts.len();
        // Profiles and clock offsets.
        let mut prof = table_head(
            "| cast | group | clock offset error (s) | inverse RMS perfect | shear RMS perfect | inverse RMS uncorrected | shear RMS uncorrected",
            &["inverse RMS {}"],
        );
        let (mut max_clock, mut max_inv, mut max_shear) = (0.0f64, 0.0f64, 0.0f64);
        // Per compass group with a compass error: sums of squared RMS,
        // perfect and uncorrected, the number of casts and of those worse.
        let mut by_group: std::collections::BTreeMap<&str, (f64, f64, usize, usize)> =
            Default::default();
        let mut n_prof = 0usize;
        for k in 0..n {
            let t = truth_of[k];
            let rms = |o: &[CastOutcome], shear: bool| {
                o[k].result.as_ref().ok().and_then(|r| {
                    rms_vs_truth(
                        if shear {
                            &r.profiles.shear
                        } else {
                            r.final_profile()
                        },
                        &t.profile,
                    )
                })
            };
            let clock = perfect[k]
                .result
                .as_ref()
                .ok()
                .map(|r| r.summary.clock_offset_s - t.row.clock_offset_s);
            let (pi, ps, ui) = (rms(perfect, false), rms(perfect, true), rms(before, false));
            if let (Some(c), Some(pi), Some(ps)) = (clock, pi, ps) {
                max_clock = max_clock.max(c.abs());
                max_inv = max_inv.max(pi);
                max_shear = max_shear.max(ps);
                n_prof += 1;
                if let (true, Some(ui)) = (t.model != CompassModel::None, ui) {
                    let g = by_group.entry(t.row.compass_group.as_str()).or_default();
                    g.0 += pi * pi;
                    g.1 += ui * ui;
                    g.2 += 1;
                    g.3 += usize::from(ui > pi);
                }
            }
            let _ = writeln!(
                prof,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                cruise.casts[k].id,
                t.row.compass_group,
                f(clock, 2),
                f(pi, 4),
                f(ps, 4),
                f(ui, 4),
                f(rms(before, true), 4),
                runs.iter()
                    .map(|r| f(rms(&r.after, false), 4))
                    .collect::<Vec<_>>()
                    .join(" | "),
            );
        }
        let all_processed = n_prof == n;
        bars.push((
            format!("inverse profile within {BAR_INVERSE_RMS_M_S} m/s RMS of the truth, true headings, every cast"),
            format!("max {max_inv:.4} m/s over {n_prof}/{n} casts"),
            Some(all_processed && max_inv <= BAR_INVERSE_RMS_M_S),
        ));
        bars.push((
            format!(
                "shear-method profile within {BAR_SHEAR_RMS_M_S} m/s RMS, true headings, every cast"
            ),
            format!("max {max_shear:.4} m/s"),
            Some(all_processed && max_shear <= BAR_SHEAR_RMS_M_S),
        ));
        bars.push((
            format!("clock offset within one ensemble ({ping_s} s)"),
            format!("max error {max_clock:.2} s"),
            Some(all_processed && max_clock <= ping_s),
        ));
        // "The same casts with the compass error left uncorrected visibly
        // worse": pooled over each compass group's casts. Single casts need not
        // be: where the package spins fast a heading-dependent error averages
        // out, and its effect on one profile can be below the noise.
        for (g, &(sp, su, nc, nw)) in &by_group {
            let (rp, ru) = ((sp / nc as f64).sqrt(), (su / nc as f64).sqrt());
            bars.push((
                format!("uncorrected compass worse, group {g} (inverse RMS pooled over its casts)"),
                format!(
                    "{ru:.4} vs {rp:.4} m/s, {:.2} times (worse on {nw} of its {nc} casts)",
                    ru / rp
                ),
                Some(ru > rp),
            ));
        }
        prof
    }

    /// (A, B) recovery: the per-cast table and the per-model summary, with
    /// the summary's bars.
    fn ab(&self, bars: &mut Vec<Bar>) -> (String, String) {
        let Report {
            cruise,
            truth_of,
            runs,
            ..
        } = *self;
        // (A, B) recovery.
        let mut ab = table_head(
            "| cast | group | truth A | truth B",
            &["{} A", "{} B", "{} sigma A, B", "{} flags, applied"],
        );
        // Per model: max |error| over well-defined and over flagged casts, and
        // counts; the errors over their sigmas (max over A and B).
        let mut worst = [[(0.0f64, 0usize); 2]; MODELS.len()];
        let mut z: [Vec<f64>; MODELS.len()] = Default::default();
        for (k, t) in truth_of.iter().enumerate() {
            let t = &t.row;
            let mut cells = String::new();
            for (m, run) in runs.iter().enumerate() {
                match &run.fit.applied[k] {
                    Some(a) => {
                        let (e, over_sigma) = ab_error(a, t);
                        let w = usize::from(!a.flags.is_empty());
                        worst[m][w].0 = worst[m][w].0.max(e);
                        worst[m][w].1 += 1;
                        z[m].extend(over_sigma);
                        let flags: Vec<String> = a.flags.iter().map(|f| format!("{f:?}")).collect();
                        let _ = write!(
                            cells,
                            " {:.2} | {:.2} | {} | {}{}{} |",
                            a.a_deg,
                            a.b_deg,
                            a.sigma_deg
                                .map_or("-".into(), |s| format!("{:.2}, {:.2}", s.0, s.1)),
                            if run.model == HeadingModel::Auto {
                                format!("{} ", a.model)
                            } else {
                                String::new()
                            },
                            flags.join(";"),
                            if a.applied() { "" } else { " (not applied)" },
                        );
                    }
                    None => {
                        let why = run.flags(k);
                        let _ = write!(
                            cells,
                            " - | - | - | {} |",
                            why.as_deref().unwrap_or("not fitted")
                        );
                    }
                }
            }
            let _ = writeln!(
                ab,
                "| {} | {} | {:.2} | {:.2} |{cells}",
                cruise.casts[k].id, t.compass_group, t.a_deg, t.b_deg,
            );
        }
        let mut ab_summary = String::from(
            "| model | well-defined casts | max error (deg), well-defined | flagged casts | max error (deg), flagged | error / sigma: median, 90th percentile, max (casts) |\n\
             | --- | --- | --- | --- | --- | --- |\n",
        );
        for (m, run) in runs.iter().enumerate() {
            let [(wd, nwd), (fl, nfl)] = worst[m];
            let zs = &mut z[m];
            let calibration = match zs.len() {
                0 => "-".to_string(),
                len => format!(
                    "{:.2}, {:.2}, {:.2} ({len})",
                    quantile(zs, 0.5),
                    quantile(zs, 0.9),
                    quantile(zs, 1.0)
                ),
            };
            let _ = writeln!(
                ab_summary,
                "| {} | {nwd} | {} | {nfl} | {} | {calibration} |",
                name(run.model),
                if nwd > 0 {
                    format!("{wd:.2}")
                } else {
                    "-".into()
                },
                if nfl > 0 {
                    format!("{fl:.2}")
                } else {
                    "-".into()
                },
            );
            bars.push((
                format!(
                    "{}: (A, B) within {BAR_AB_DEG} deg of the first-harmonic truth on well-defined casts",
                    name(run.model)
                ),
                if nwd > 0 {
                    format!("max error {wd:.2} deg over {nwd} casts (flagged: {fl:.2} over {nfl})")
                } else {
                    format!("no cast well-defined (flagged: {fl:.2} over {nfl})")
                },
                (nwd > 0).then_some(wd <= BAR_AB_DEG),
            ));
        }
        (ab, ab_summary)
    }

    /// Per-cast LADCP - SADCP mean |difference|.
    fn diff(&self) -> String {
        let Report {
            cruise,
            truth_of,
            perfect,
            before,
            runs,
            ..
        } = *self;
        // Per-cast LADCP - SADCP mean |difference|.
        let mut diff = table_head("| cast | group | cells | perfect | uncorrected", &["{}"]);
        for (k, t) in truth_of.iter().enumerate() {
            let m = |o: &[CastOutcome]| self.metrics(o, k).map(|m| m.mean_diff_magnitude_m_s);
            let _ = writeln!(
                diff,
                "| {} | {} | {} | {} | {} | {} |",
                cruise.casts[k].id,
                t.row.compass_group,
                self.metrics(perfect, k).map_or(0, |m| m.n_compared),
                f(m(perfect), 4),
                f(m(before), 4),
                runs.iter()
                    .map(|r| f(m(&r.after), 4))
                    .collect::<Vec<_>>()
                    .join(" | "),
            );
        }
        diff
    }

    /// The truth's compass groups in cast order, and `all` when there are
    /// several.
    fn groups(&self) -> Vec<&'a str> {
        let truth_of = self.truth_of;
        // Table 2: pooled per compass group (truth's), over the casts compared in every run.
        let mut groups: Vec<&str> = Vec::new();
        for t in truth_of {
            if !groups.contains(&t.row.compass_group.as_str()) {
                groups.push(&t.row.compass_group);
            }
        }
        if groups.len() > 1 {
            groups.push("all");
        }
        groups
    }

    /// Table 2: pooled per compass group (truth's), over the casts compared
    /// in every run, with its bars.
    fn table2(&self, groups: &[&str], bars: &mut Vec<Bar>) -> String {
        let Report {
            cruise,
            truth_of,
            perfect,
            before,
            runs,
            ..
        } = *self;
        let n = cruise.casts.len();
        let mut table2 = String::from(
            "| group | headings | casts | cells | mean du | mean dv | mean \\|d\\| | rms du | rms dv | mean \\|d\\| / perfect |\n\
             | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        );
        let runs_named: Vec<(&str, &[CastOutcome])> =
            [("perfect", perfect), ("uncorrected", before)]
                .into_iter()
                .chain(runs.iter().map(|r| (name(r.model), &r.after[..])))
                .collect();
        for g in groups {
            let sel: Vec<usize> = (0..n)
                .filter(|&k| *g == "all" || truth_of[k].row.compass_group == *g)
                .filter(|&k| runs_named.iter().all(|(_, o)| self.metrics(o, k).is_some()))
                .collect();
            let stats = |o: &[CastOutcome]| {
                let ms: Vec<Metrics> = sel.iter().filter_map(|&k| self.metrics(o, k)).collect();
                CruiseStats::pool(&ms)
            };
            let base = stats(perfect).mean_diff_magnitude_m_s;
            for (when, o) in &runs_named {
                let s = stats(o);
                let ratio = s.mean_diff_magnitude_m_s / base;
                let _ = writeln!(
                    table2,
                    "| {g} | {when} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {ratio:.3} |",
                    s.n_casts,
                    s.n_cells,
                    s.mean_du_m_s,
                    s.mean_dv_m_s,
                    s.mean_diff_magnitude_m_s,
                    s.rms_du_m_s,
                    s.rms_dv_m_s,
                );
                if !matches!(*when, "perfect" | "uncorrected") {
                    bars.push((
                        format!(
                            "{when}: group {g} pooled mean |LADCP - SADCP| within {:.0} % of perfect headings",
                            100.0 * BAR_MEAN_DIFF_RATIO
                        ),
                        format!(
                            "{:.4} vs {base:.4} m/s ({:+.1} %; uncorrected {:+.1} %)",
                            s.mean_diff_magnitude_m_s,
                            100.0 * (ratio - 1.0),
                            100.0 * (stats(before).mean_diff_magnitude_m_s / base - 1.0)
                        ),
                        Some((ratio - 1.0).abs() <= BAR_MEAN_DIFF_RATIO),
                    ));
                }
            }
        }
        table2
    }

    /// The field models' fitted fields and the truth's, one line each.
    fn fields(&self, groups: &[&str]) -> (String, String) {
        let Report { truth, runs, .. } = *self;
        let mut field = String::new();
        for r in runs {
            for g in &r.fit.field {
                let _ = writeln!(
                    field,
                    "- field model ({} run), group {}: spurious horizontal field {:.0} nT at {:.1} deg, 1-sigma {} (within-cast correlation {:.2})",
                    r.model.name(),
                    g.group,
                    g.strength_nt,
                    g.alpha_deg,
                    g.sigma.map_or("not determined".into(), |(s, a)| format!(
                        "{s:.0} nT, {a:.1} deg"
                    )),
                    g.within_cast_correlation
                );
            }
        }
        let mut truth_field = String::new();
        for g in groups.iter().filter(|g| **g != "all") {
            if let Some(t) = truth.iter().find(|t| t.row.compass_group == *g) {
                // The simulator's field: r = S / H at every cast of the group.
                let strength = match &t.model {
                    CompassModel::Exact(p) => format!(
                        ": spurious horizontal field {:.0} nT at {:.1} deg",
                        p.r() * t.row.horizontal_nt,
                        p.alpha_deg()
                    ),
                    _ => String::new(),
                };
                let _ = writeln!(
                    truth_field,
                    "- truth, group {g}, first cast: {:?}{strength}",
                    t.model
                );
            }
        }
        (truth_field, field)
    }
}

/// Wall time per stage.
fn timing_table(read_s: f64, perfect_s: f64, process_s: f64, runs: &[ModelRun]) -> String {
    let mut timing = String::from("| stage | wall time (s) |\n| --- | --- |\n");
    let _ = writeln!(
        timing,
        "| read every file (PD0, CTD, nav, SADCP) | {read_s:.2} |"
    );
    let _ = writeln!(timing, "| process_all, true headings | {perfect_s:.2} |");
    let _ = writeln!(timing, "| process_all, uncorrected | {process_s:.2} |");
    for r in runs {
        let _ = writeln!(
            timing,
            "| fit_headings, {} (SADCP windows, cast problems, search, model fit) | {:.2} |",
            name(r.model),
            r.fit_s
        );
        let _ = writeln!(
            timing,
            "| process_all, {} correction | {:.2} |",
            name(r.model),
            r.reprocess_s
        );
    }
    timing
}

/// A Markdown table's head: `fixed` columns, then per model of [`MODELS`]
/// each of `per_model` with `{}` replaced by the model's name.
fn table_head(fixed: &str, per_model: &[&str]) -> String {
    let mut head = fixed.to_string();
    for m in MODELS {
        for c in per_model {
            let _ = write!(head, " | {}", c.replace("{}", name(m)));
        }
    }
    let n = head.matches('|').count();
    format!("{head} |\n{}|\n", "| --- ".repeat(n))
}

/// Write the cruise of `scenario` drawn with `seed`, its noise with
/// `noise_seed`, into `dir`.
pub(crate) fn generate(
    scenario: &str,
    noise_free: bool,
    seed: u64,
    noise_seed: u64,
    dir: &Path,
) -> Result<()> {
    let sc = ladcp_sim::Scenario::from_name(scenario)?;
    let mut cruise = ladcp_sim::Cruise::build(sc, seed)?;
    cruise.noise = !noise_free;
    cruise.noise_seed = noise_seed;
    cruise
        .write_files(&mut |name: &str, data: &[u8]| {
            let path = dir.join(name);
            if let Some(d) = path.parent() {
                std::fs::create_dir_all(d)?;
            }
            std::fs::write(&path, data)
        })
        .with_context(|| format!("generating {scenario} into {}", dir.display()))
}

/// Replace (or append) the section of `scenario` in `doc`, between markers.
pub(crate) fn write_section(doc: &Path, scenario: &str, command: &str, body: &str) -> Result<()> {
    let begin = format!("<!-- validate {scenario} begin -->");
    let end = format!("<!-- validate {scenario} end -->");
    let block =
        format!("{begin}\n## Scenario `{scenario}`\n\nRegenerate with `{command}`.\n\n{body}{end}");
    let old = std::fs::read_to_string(doc).unwrap_or_else(|_| "# Validation\n".into());
    let new = match (old.find(&begin), old.find(&end)) {
        (Some(b), Some(e)) if e > b => format!("{}{block}{}", &old[..b], &old[e + end.len()..]),
        _ => format!("{}\n{block}\n", old.trim_end()),
    };
    std::fs::write(doc, new).with_context(|| format!("writing {}", doc.display()))
}

#[cfg(test)]
mod tests {
    use super::quantile;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        // Worked by hand: (len - 1) q = 1.5 for the median of four values,
        // 0.9 for the 90th percentile of two.
        assert_eq!(quantile(&mut [4.0, 1.0, 3.0, 2.0], 0.5), 2.5);
        assert_eq!(quantile(&mut [3.0, 1.0, 2.0], 0.5), 2.0);
        assert!((quantile(&mut [0.0, 10.0], 0.9) - 9.0).abs() < 1e-12);
        assert_eq!(quantile(&mut [5.0, 7.0], 0.0), 5.0);
        assert_eq!(quantile(&mut [5.0, 7.0], 1.0), 7.0);
        assert_eq!(quantile(&mut [5.0], 0.9), 5.0);
        assert!(quantile(&mut [], 0.5).is_nan());
    }
}
