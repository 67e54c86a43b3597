//! One heading-model interface: [`fit`] fits the chosen model for a
//! cruise's cast problems, or chooses one per compass group by
//! out-of-sample misfit ([`Model::Auto`]), and decides per cast whether its
//! correction is applied ([`Apply`]).

use std::fmt;
use std::str::FromStr;

use ladcp_compass::{HeadingCorrection, Planar, Sinusoid};
use serde::{Deserialize, Serialize};

use crate::models::{FieldFit, PlanarFit, fit_exact, fit_field, planar_series};
use crate::response::{DEFAULT_MAX_HARMONIC, RotationSeries, SINUSOID_MAX_HARMONIC};
use crate::search::{CastProblem, CastSearch, Flag, Scratch, SearchConfig, search, windows};

/// A heading-error model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Per group, the most parsimonious of the three below whose
    /// leave-one-cast-out misfit is within one standard error of the
    /// lowest; the field model only where the casts are consistent with
    /// one field.
    #[default]
    Auto,
    /// The seed's first-order `A sin H + B cos H`, per running-mean window.
    Sinusoid,
    /// The exact 2-D spurious-field model, one field per running-mean
    /// window (`r = S / H_horizontal` per cast).
    Exact,
    /// One spurious field per group, `r = S / H_horizontal` per cast.
    Field,
}

impl Model {
    /// Every model, `auto` first.
    pub const ALL: [Model; 4] = [Model::Auto, Model::Sinusoid, Model::Exact, Model::Field];

    /// The name used in `cruise.toml`, on the command line and in `heading.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Model::Auto => "auto",
            Model::Sinusoid => "sinusoid",
            Model::Exact => "exact",
            Model::Field => "field",
        }
    }

    /// The heading harmonics a cast problem must keep for this model
    /// (the argument `max_harmonic` of [`crate::cast_problem`]).
    pub fn max_harmonic(self) -> usize {
        match self {
            Model::Sinusoid => SINUSOID_MAX_HARMONIC,
            _ => DEFAULT_MAX_HARMONIC,
        }
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no [`Model`] or [`Apply`] value.
#[derive(Debug, thiserror::Error)]
#[error("unknown value {given:?}: expected one of {expected}")]
pub struct UnknownName {
    given: String,
    expected: &'static str,
}

impl FromStr for Model {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Model::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownName {
                given: s.to_string(),
                expected: "auto, sinusoid, exact, field",
            })
    }
}

/// Which fitted corrections are applied (`[heading] apply`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Apply {
    /// Those the data support: from at least a running-mean window of
    /// compared casts in the group, and beating their own noise.
    #[default]
    Supported,
    /// Every fitted correction.
    Always,
    /// None: every fit is recorded only.
    Never,
}

impl Apply {
    /// The name used in `cruise.toml`.
    pub fn name(self) -> &'static str {
        match self {
            Apply::Supported => "supported",
            Apply::Always => "always",
            Apply::Never => "never",
        }
    }
}

/// Why a correction was applied or not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Why {
    /// Applied: the data support it.
    Supported,
    /// Applied: `apply = "always"`.
    Always,
    /// Not applied: `apply = "never"`.
    Never,
    /// Not applied: it improves the criterion of its window by less than
    /// the criterion's noise (`NoContrast`).
    NoContrast,
    /// Not applied: its group has fewer compared casts than the
    /// running-mean window.
    FewCasts {
        /// Compared casts in the group.
        n: usize,
        /// The running-mean window.
        window: usize,
    },
    /// Not applied: the field model was asked for, and the group's casts
    /// are inconsistent with one field (`InconsistentField`).
    InconsistentField,
}

impl Why {
    /// Whether the correction is applied.
    pub fn applied(self) -> bool {
        matches!(self, Why::Supported | Why::Always)
    }
}

impl fmt::Display for Why {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Why::Supported => f.write_str("supported by the data"),
            Why::Always => f.write_str("apply = always"),
            Why::Never => f.write_str("apply = never"),
            Why::NoContrast => f.write_str("does not beat its own noise"),
            Why::FewCasts { n, window } => write!(
                f,
                "from {n} compared casts, fewer than the running-mean window of {window}"
            ),
            Why::InconsistentField => f.write_str("the casts are inconsistent with one field"),
        }
    }
}

/// One cast's fitted correction and the decision on it.
#[derive(Clone, Debug, Serialize)]
pub struct Correction {
    /// Cast identifier.
    pub id: String,
    /// Group.
    pub group: String,
    /// The model that made it (never `auto`).
    pub model: Model,
    /// First-harmonic A of the correction, degrees.
    pub a_deg: f64,
    /// First-harmonic B, degrees.
    pub b_deg: f64,
    /// The exact 2-D correction `(r, alpha)`, for the exact and field models.
    #[serde(skip)]
    pub planar: Option<Planar>,
    /// 1-sigma uncertainty of A and B, degrees (`docs/heading.md`).
    pub sigma_deg: Option<(f64, f64)>,
    /// Why not to trust it; empty when well defined.
    pub flags: Vec<Flag>,
    /// Whether, and why (not), it is applied.
    pub why: Why,
}

impl Correction {
    /// Whether the correction is applied.
    pub fn applied(&self) -> bool {
        self.why.applied()
    }

    /// The fitted correction as the processing applies it (whether or not
    /// it is to be applied: see [`Correction::applied`]).
    pub fn heading_correction(&self) -> Box<dyn HeadingCorrection> {
        match self.planar {
            Some(p) => Box::new(p),
            None => Box::new(Sinusoid {
                a_deg: self.a_deg,
                b_deg: self.b_deg,
            }),
        }
    }

    /// The heading-correction series of the correction, without declination.
    fn series(&self, max_harmonic: usize, tol: f64) -> Option<RotationSeries> {
        match self.planar {
            Some(p) => planar_series(p.r(), p.alpha_deg(), max_harmonic, tol),
            None => Some(RotationSeries::sinusoid(self.a_deg, self.b_deg, 0.0, tol)),
        }
    }
}

/// What the fit of one group chose and why.
#[derive(Clone, Debug, Serialize)]
pub struct GroupFit {
    /// The group.
    pub group: String,
    /// The model whose corrections its casts carry.
    pub model: Model,
    /// Mean leave-one-cast-out criterion (m/s) of each model fitted, over
    /// the group's casts that every one of them could predict.
    pub held_out_m_s: Vec<(Model, f64)>,
    /// The casts those means are over.
    pub n_held_out: usize,
    /// Whether the casts are consistent with one field (`None`: not
    /// tested): the field's held-out misfit exceeds the per-window exact
    /// model's by less than twice its standard error over the casts.
    pub one_field: Option<bool>,
    /// The group's field, where the field model was fitted.
    pub field: Option<FieldFit>,
    /// What a user should read about the choice, one line each.
    pub notes: Vec<String>,
}

/// The heading fit of a cruise.
pub struct CruiseFit {
    /// The seed's search, per cast problem.
    pub search: Vec<CastSearch>,
    /// Per cast problem, its correction (`None`: nothing fitted).
    pub casts: Vec<Option<Correction>>,
    /// Per group, in cruise order.
    pub groups: Vec<GroupFit>,
}

/// Why a cruise's heading fit cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The field model needs the earth's field at every cast.
    #[error(
        "the field model needs the earth's field (IGRF-14) at every cast: cast {cast} has none at its position and date"
    )]
    NoEarthField {
        /// The cast.
        cast: String,
    },
}

/// One model's proposal for one cast.
#[derive(Clone)]
struct Candidate {
    a_deg: f64,
    b_deg: f64,
    planar: Option<Planar>,
    sigma_deg: Option<(f64, f64)>,
    flags: Vec<Flag>,
    held_out_m_s: Option<f64>,
}

impl Candidate {
    fn of_planar(f: &PlanarFit, flags: Vec<Flag>, cfg: &SearchConfig) -> Candidate {
        let mut flags = flags;
        if flat(f.sigma_deg, cfg) {
            flags.push(Flag::FlatField);
        }
        Candidate {
            a_deg: f.a_deg,
            b_deg: f.b_deg,
            planar: Planar::new(f.r, f.alpha_deg).ok(),
            sigma_deg: f.sigma_deg,
            flags,
            held_out_m_s: f.held_out_m_s,
        }
    }
}

/// `sigma` (of `own`) widened per component to at least `own`'s distance
/// from a better-founded model's first harmonic (`other`), and with
/// `and_other_sigma` to at least `other`'s sigma: the model error enters
/// the sigma. `None` stays `None`.
fn with_model_error(
    sigma: Option<(f64, f64)>,
    own: &Candidate,
    other: &Candidate,
    and_other_sigma: bool,
) -> Option<(f64, f64)> {
    let (sa, sb) = sigma?;
    let (oa, ob) = match (and_other_sigma, other.sigma_deg) {
        (true, Some(s)) => s,
        _ => (0.0, 0.0),
    };
    Some((
        sa.max(oa).max((own.a_deg - other.a_deg).abs()),
        sb.max(ob).max((own.b_deg - other.b_deg).abs()),
    ))
}

/// A sigma that leaves A or B less certain than `max_sigma_deg`.
fn flat(sigma: Option<(f64, f64)>, cfg: &SearchConfig) -> bool {
    sigma.is_none_or(|s| s.0.max(s.1) > cfg.max_sigma_deg)
}

/// The search's flags on the data, without those on its field's shape and
/// contrast (each model judges those itself).
fn data_flags(r: &CastSearch) -> Vec<Flag> {
    r.flags
        .iter()
        .copied()
        .filter(|f| {
            matches!(
                f,
                Flag::NoComparison | Flag::LowHeadingCoverage | Flag::LowFlow
            )
        })
        .collect()
}

fn sinusoid_candidates(
    casts: &[CastProblem],
    results: &[CastSearch],
    cfg: &SearchConfig,
) -> Vec<Option<Candidate>> {
    let mut buf = Scratch::default();
    results
        .iter()
        .enumerate()
        .map(|(j, r)| {
            r.smoothed.as_ref()?;
            Some(Candidate {
                a_deg: r.a_deg,
                b_deg: r.b_deg,
                planar: None,
                sigma_deg: r.sigma_deg,
                flags: r
                    .flags
                    .iter()
                    .copied()
                    .filter(|f| *f != Flag::NoContrast)
                    .collect(),
                held_out_m_s: r
                    .held_out_deg
                    .and_then(|(a, b)| casts[j].cost(a, b, cfg.series_tol, &mut buf)),
            })
        })
        .collect()
}

fn exact_candidates(
    casts: &[CastProblem],
    results: &[CastSearch],
    cfg: &SearchConfig,
) -> Vec<Option<Candidate>> {
    let wins = windows(casts, cfg.window);
    let start: Vec<(f64, f64)> = results.iter().map(|r| (r.a_deg, r.b_deg)).collect();
    let rho: Vec<f64> = results.iter().map(|r| r.within_cast_correlation).collect();
    // Without the earth's field at a cast, its window holds one r.
    let horizontal: Vec<f64> = casts
        .iter()
        .map(|c| c.horizontal_nt.unwrap_or(f64::NAN))
        .collect();
    fit_exact(casts, &wins, &horizontal, &start, &rho, cfg)
        .iter()
        .zip(results)
        .map(|(f, r)| Some(Candidate::of_planar(f.as_ref()?, data_flags(r), cfg)))
        .collect()
}

/// The field model's candidates and each group's fit. The start: the median
/// sinusoid amplitude of the searched casts and the phase of the
/// best-determined one (the fit scans around it).
fn field_candidates(
    casts: &[CastProblem],
    results: &[CastSearch],
    cfg: &SearchConfig,
) -> (Vec<Option<Candidate>>, Vec<FieldFit>) {
    let horizontal: Vec<f64> = casts
        .iter()
        .map(|c| c.horizontal_nt.unwrap_or(f64::NAN))
        .collect();
    let searched = || results.iter().filter(|r| r.sigma_deg.is_some());
    let mut amps: Vec<f64> = searched()
        .map(|r| r.a_deg.hypot(r.b_deg).to_radians())
        .collect();
    amps.sort_by(f64::total_cmp);
    let size = |r: &&CastSearch| r.sigma_deg.map_or(f64::INFINITY, |s| s.0.max(s.1));
    let phase = searched()
        .min_by(|x, y| size(x).total_cmp(&size(y)))
        .map_or(0.0, |r| r.b_deg.atan2(r.a_deg).to_degrees());
    let start = (
        amps.get(amps.len() / 2).copied().unwrap_or(0.2).min(0.9),
        phase,
    );
    let fits = fit_field(casts, &horizontal, start, cfg);
    let mut out = vec![None; casts.len()];
    for g in &fits {
        for f in &g.casts {
            if let Some(j) = casts
                .iter()
                .position(|p| p.id == f.id && p.group == g.group)
            {
                let mut flags = Vec::new();
                if casts[j].compared.is_none() {
                    flags.push(Flag::NoComparison);
                }
                out[j] = Some(Candidate::of_planar(f, flags, cfg));
            }
        }
    }
    (out, fits)
}

/// Mean and standard error of `d`; `None` for fewer than 3 values.
fn mean_and_error(d: &[f64]) -> Option<(f64, f64)> {
    let n = d.len() as f64;
    if d.len() < 3 {
        return None;
    }
    let m = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    Some((m, (var / n).sqrt()))
}

/// Fit the heading correction of a cruise: the seed's search, then `model`
/// (or, for [`Model::Auto`], per group the model whose corrections predict
/// each compared cast best from the others), the uncertainty and flags of
/// each cast's correction, and whether it is applied (`apply`).
///
/// The out-of-sample misfit of a cast is its criterion under the model
/// fitted without it: the sinusoid and exact models' window without it, the
/// field model's group without its block of the jackknife. The field model
/// is tested against the exact model's windows (one field per window): if
/// the casts' held-out misfits under one field exceed those under the
/// windows' fields by more than twice the standard error of the mean
/// difference, the casts are inconsistent with one field (`InconsistentField`).
/// `auto` then does not choose it; asked for by name, it is flagged and
/// its sigma widened to its distance from the windows' fields.
pub fn fit(
    casts: &[CastProblem],
    model: Model,
    apply: Apply,
    cfg: &SearchConfig,
) -> Result<CruiseFit, FitError> {
    if model == Model::Field
        && let Some(c) = casts.iter().find(|c| c.horizontal_nt.is_none())
    {
        return Err(FitError::NoEarthField { cast: c.id.clone() });
    }
    let results = search(casts, cfg);
    // The models' fits are independent given the search: in parallel (each
    // is parallel inside too; together they keep every core busy through
    // the others' serial steps).
    let ((sinusoid, exact), (field, field_fits)) = rayon::join(
        || {
            rayon::join(
                || sinusoid_candidates(casts, &results, cfg),
                || (model != Model::Sinusoid).then(|| exact_candidates(casts, &results, cfg)),
            )
        },
        || {
            if matches!(model, Model::Auto | Model::Field) {
                let (c, f) = field_candidates(casts, &results, cfg);
                (Some(c), f)
            } else {
                (None, Vec::new())
            }
        },
    );
    let mut group_names: Vec<&str> = Vec::new();
    for c in casts {
        if !group_names.contains(&c.group.as_str()) {
            group_names.push(&c.group);
        }
    }
    let wins = windows(casts, cfg.window);
    let mut out: Vec<Option<Correction>> = vec![None; casts.len()];
    let mut groups = Vec::new();
    for g in group_names {
        let members: Vec<usize> = (0..casts.len()).filter(|&k| casts[k].group == g).collect();
        let compared: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&k| casts[k].compared.is_some())
            .collect();
        let field_ok = members.iter().all(|&k| casts[k].horizontal_nt.is_some());
        let mut notes = Vec::new();
        let mut fitted: Vec<(Model, &Vec<Option<Candidate>>)> = vec![(Model::Sinusoid, &sinusoid)];
        if let Some(e) = &exact {
            fitted.push((Model::Exact, e));
        }
        if let Some(f) = &field {
            if field_ok {
                fitted.push((Model::Field, f));
            } else {
                notes.push(format!(
                    "group {g}: the field model is not fitted, the earth's field (IGRF-14) is not known at every cast"
                ));
            }
        }
        let Choice {
            chosen,
            held_out_m_s,
            n_held_out,
            one_field,
        } = choose(g, model, &fitted, &compared, &mut notes);
        let cands = fitted
            .iter()
            .find(|(m, _)| *m == chosen)
            .map_or(&sinusoid, |(_, c)| c);
        let exact_of = |k: usize| exact.as_ref().and_then(|e| e[k].as_ref());
        for &k in &members {
            let Some(c) = &cands[k] else { continue };
            let mut corr = Correction {
                id: casts[k].id.clone(),
                group: g.to_string(),
                model: chosen,
                a_deg: c.a_deg,
                b_deg: c.b_deg,
                planar: c.planar,
                sigma_deg: c.sigma_deg,
                flags: c.flags.clone(),
                why: Why::Supported,
            };
            // The first-order model's own error: as far as the exact
            // model's first harmonic is, where that was fitted.
            if chosen == Model::Sinusoid
                && let Some(e) = exact_of(k)
            {
                corr.sigma_deg = with_model_error(corr.sigma_deg, c, e, false);
                if flat(corr.sigma_deg, cfg) && !corr.flags.contains(&Flag::FlatField) {
                    corr.flags.push(Flag::FlatField);
                }
            }
            if chosen == Model::Field && one_field == Some(false) {
                corr.flags.push(Flag::InconsistentField);
                // The model error: as far as the window's own field is.
                if let Some(e) = exact_of(k) {
                    corr.sigma_deg = with_model_error(corr.sigma_deg, c, e, true);
                }
            }
            out[k] = Some(corr);
        }
        let group = GroupCasts {
            members: &members,
            compared: &compared,
        };
        decide(casts, &results, &group, &wins, apply, cfg, &mut out);
        groups.push(GroupFit {
            group: g.to_string(),
            model: chosen,
            held_out_m_s,
            n_held_out,
            one_field,
            field: field_fits.iter().find(|f| f.group == g).cloned(),
            notes,
        });
    }
    Ok(CruiseFit {
        search: results,
        casts: out,
        groups,
    })
}

/// The models `auto` chooses among, the most parsimonious first: one field
/// for the group (two parameters), then one field per running-mean window
/// (two per window, physical), then the seed's sinusoid per window (two per
/// window, first order).
const PARSIMONY: [Model; 3] = [Model::Field, Model::Exact, Model::Sinusoid];

/// A group's model: the one asked for, or for `auto` the most parsimonious
/// whose leave-one-cast-out misfit is within one standard error of the
/// least, never a field the casts reject.
struct Choice {
    chosen: Model,
    held_out_m_s: Vec<(Model, f64)>,
    n_held_out: usize,
    one_field: Option<bool>,
}

/// Choose group `g`'s model among the `fitted` ones from their held-out
/// misfits over the group's `compared` casts, with the one-field test;
/// what was decided goes to `notes`.
fn choose(
    g: &str,
    model: Model,
    fitted: &[(Model, &Vec<Option<Candidate>>)],
    compared: &[usize],
    notes: &mut Vec<String>,
) -> Choice {
    let oos = |c: &Vec<Option<Candidate>>, k: usize| c[k].as_ref()?.held_out_m_s;
    let common: Vec<usize> = compared
        .iter()
        .copied()
        .filter(|&k| fitted.iter().all(|(_, c)| oos(c, k).is_some()))
        .collect();
    let held_out_m_s: Vec<(Model, f64)> = if common.is_empty() {
        Vec::new()
    } else {
        fitted
            .iter()
            .map(|(m, c)| {
                let s: f64 = common.iter().filter_map(|&k| oos(c, k)).sum();
                (*m, s / common.len() as f64)
            })
            .collect()
    };
    // One field against the windows' fields, on the casts both predict.
    let one_field = match (
        fitted.iter().find(|(m, _)| *m == Model::Field),
        fitted.iter().find(|(m, _)| *m == Model::Exact),
    ) {
        (Some((_, f)), Some((_, e))) => {
            let d: Vec<f64> = compared
                .iter()
                .filter_map(|&k| Some(oos(f, k)? - oos(e, k)?))
                .collect();
            mean_and_error(&d).map(|(m, se)| {
                let ok = m <= 2.0 * se;
                if !ok {
                    notes.push(format!(
                        "group {g}: the casts are inconsistent with one field (held-out misfit {:.2} mm/s above one field per window, standard error {:.2} mm/s, over {} casts); the field model is rejected",
                        1e3 * m,
                        1e3 * se,
                        d.len()
                    ));
                }
                ok
            })
        }
        _ => None,
    };
    let chosen = match model {
        Model::Auto => {
            let admissible = |m: Model| m != Model::Field || one_field != Some(false);
            let best = held_out_m_s
                .iter()
                .filter(|(m, _)| admissible(*m))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(m, _)| *m);
            // The one-standard-error rule: the most parsimonious model
            // whose held-out misfit is within one standard error (paired,
            // over the same casts) of the best's.
            let within = |m: Model| {
                let (Some(b), Some((_, cm)), Some((_, cb))) = (
                    best,
                    fitted.iter().find(|(x, _)| *x == m),
                    fitted.iter().find(|(x, _)| Some(*x) == best),
                ) else {
                    return false;
                };
                if m == b {
                    return true;
                }
                let d: Vec<f64> = common
                    .iter()
                    .filter_map(|&k| Some(oos(cm, k)? - oos(cb, k)?))
                    .collect();
                mean_and_error(&d).is_some_and(|(mean, se)| mean <= se)
            };
            PARSIMONY
                .into_iter()
                .find(|&m| admissible(m) && within(m))
                .or(best)
                .unwrap_or(Model::Sinusoid)
        }
        m => m,
    };
    if model == Model::Auto {
        let table: Vec<String> = held_out_m_s
            .iter()
            .map(|(m, v)| format!("{m} {:.2}", 1e3 * v))
            .collect();
        notes.push(if table.is_empty() {
            format!("group {g}: model sinusoid (no cast predicted out of sample by every model)")
        } else {
            format!(
                "group {g}: model {chosen}, the most parsimonious within one standard error of the least leave-one-cast-out misfit over {} casts (mm/s: {})",
                common.len(),
                table.join(", ")
            )
        });
    }
    Choice {
        chosen,
        held_out_m_s,
        n_held_out: common.len(),
        one_field,
    }
}

/// A group's casts (indices into the cruise's), and those with a
/// comparison.
struct GroupCasts<'a> {
    members: &'a [usize],
    compared: &'a [usize],
}

/// Each corrected cast of a group: flagged `NoContrast` when its window's
/// criterion with the corrections does not beat the criterion without them
/// by the criterion's noise, and whether it is applied ([`Why`]).
fn decide(
    casts: &[CastProblem],
    results: &[CastSearch],
    group: &GroupCasts<'_>,
    wins: &[Vec<usize>],
    apply: Apply,
    cfg: &SearchConfig,
    out: &mut [Option<Correction>],
) {
    let GroupCasts { members, compared } = *group;
    // Contrast: the window's criterion with its casts' corrections
    // against without, over the criterion's noise.
    let mut costs: Vec<Option<(f64, f64)>> = vec![None; casts.len()];
    let mut buf = (Vec::new(), Vec::new());
    for &k in compared {
        let Some(corr) = &out[k] else { continue };
        let zero = RotationSeries::sinusoid(0.0, 0.0, 0.0, cfg.series_tol);
        let mh = casts[k]
            .compared
            .as_ref()
            .map_or(0, |(r, _)| r.max_harmonic());
        costs[k] = corr
            .series(mh, cfg.series_tol)
            .and_then(|s| casts[k].cost_series(&s, &mut buf))
            .zip(casts[k].cost_series(&zero, &mut buf));
    }
    for &k in members {
        let Some(corr) = out[k].as_mut() else {
            continue;
        };
        let win: Vec<(f64, f64)> = wins[k].iter().filter_map(|&i| costs[i]).collect();
        if !win.is_empty() {
            let n = win.len() as f64;
            let after = win.iter().map(|c| c.0).sum::<f64>() / n;
            let before = win.iter().map(|c| c.1).sum::<f64>() / n;
            let n_eff = results[k].effective_cells.max(1.0);
            if before - after < after / n_eff.sqrt() {
                corr.flags.push(Flag::NoContrast);
            }
        }
        corr.why = match apply {
            Apply::Never => Why::Never,
            Apply::Always => Why::Always,
            Apply::Supported if compared.len() < cfg.window => Why::FewCasts {
                n: compared.len(),
                window: cfg.window,
            },
            Apply::Supported if corr.flags.contains(&Flag::InconsistentField) => {
                Why::InconsistentField
            }
            Apply::Supported if corr.flags.contains(&Flag::NoContrast) => Why::NoContrast,
            Apply::Supported => Why::Supported,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Candidates whose held-out misfits are `base[k] + offset + wiggle[k]`.
    fn cands(base: &[f64], offset: f64, wiggle: &[f64]) -> Vec<Option<Candidate>> {
        base.iter()
            .zip(wiggle)
            .map(|(b, w)| {
                Some(Candidate {
                    a_deg: 0.0,
                    b_deg: 0.0,
                    planar: None,
                    sigma_deg: None,
                    flags: Vec::new(),
                    held_out_m_s: Some(b + offset + w),
                })
            })
            .collect()
    }

    /// Twelve casts' held-out misfits (m/s) and a zero-mean wiggle whose
    /// standard error of the mean is `0.001 / sqrt(12) * sqrt(12 / 11)`,
    /// about 0.3 mm/s.
    fn setup() -> (Vec<f64>, Vec<f64>, Vec<usize>) {
        let base: Vec<f64> = (0..12).map(|k| 0.02 + 0.002 * (k % 5) as f64).collect();
        let wiggle: Vec<f64> = (0..12)
            .map(|k| if k % 2 == 0 { 0.001 } else { -0.001 })
            .collect();
        (base, wiggle, (0..12).collect())
    }

    fn chosen(sin: f64, exact: f64, field: f64, field_wiggle: bool) -> Model {
        let (base, wiggle, compared) = setup();
        let none = vec![0.0; 12];
        let s = cands(&base, sin, &none);
        let e = cands(&base, exact, &none);
        let f = cands(&base, field, if field_wiggle { &wiggle } else { &none });
        let fitted = [
            (Model::Sinusoid, &s),
            (Model::Exact, &e),
            (Model::Field, &f),
        ];
        choose("A", Model::Auto, &fitted, &compared, &mut Vec::new()).chosen
    }

    /// The sigma covers the distance from the better-founded model, per
    /// component, and (if asked) that model's own sigma; a small distance
    /// leaves it alone.
    #[test]
    fn model_error_enters_the_sigma() {
        let cand = |a_deg, b_deg, sigma_deg| Candidate {
            a_deg,
            b_deg,
            planar: None,
            sigma_deg,
            flags: Vec::new(),
            held_out_m_s: None,
        };
        let own = cand(10.0, -5.0, Some((0.5, 0.6)));
        let other = cand(12.5, -5.2, Some((0.9, 0.4)));
        let w = with_model_error(own.sigma_deg, &own, &other, false).unwrap();
        assert!(
            (w.0 - 2.5).abs() < 1e-12 && (w.1 - 0.6).abs() < 1e-12,
            "{w:?}"
        );
        let w = with_model_error(own.sigma_deg, &own, &other, true).unwrap();
        assert!(
            (w.0 - 2.5).abs() < 1e-12 && (w.1 - 0.6).abs() < 1e-12,
            "{w:?}"
        );
        let near = cand(10.1, -5.0, Some((0.9, 0.7)));
        let w = with_model_error(own.sigma_deg, &own, &near, true).unwrap();
        assert!(
            (w.0 - 0.9).abs() < 1e-12 && (w.1 - 0.7).abs() < 1e-12,
            "{w:?}"
        );
        assert_eq!(with_model_error(None, &own, &other, true), None);
    }

    /// The standard error of the paired differences is about 0.3 mm/s:
    /// one field 0.1 mm/s worse than the best per-window model on average
    /// is within it and chosen (parsimony); 1 mm/s worse (3 standard
    /// errors) is not, and loses both to the best model and, failing the
    /// one-field test against the exact model, for good; between the two
    /// per-window models, the exact one within one standard error wins.
    #[test]
    fn auto_takes_the_most_parsimonious_model_within_one_standard_error() {
        assert_eq!(chosen(0.0, 0.0, 0.0001, true), Model::Field);
        assert_eq!(chosen(0.0, 0.0005, 0.001, true), Model::Sinusoid);
        assert_eq!(chosen(0.0, 0.0, 0.001, true), Model::Exact);
        // Without scatter in the differences, any systematic excess is
        // beyond its (zero) standard error: one field 0.1 mm/s worse fails
        // the one-field test too, and of the two tied per-window models the
        // exact one is taken.
        assert_eq!(chosen(0.0, 0.0, 0.0001, false), Model::Exact);
        assert_eq!(chosen(0.0, 0.0001, 0.0001, false), Model::Sinusoid);
        // The best model is chosen when it is also the most parsimonious.
        assert_eq!(chosen(0.001, 0.001, 0.0, true), Model::Field);
    }
}
