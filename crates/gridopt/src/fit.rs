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
use crate::search::{CastProblem, CastSearch, Flag, Scratch, SearchConfig, group_order, search};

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
    /// The model's own fit (against the SADCP) before it was combined with
    /// the cast's own evidence (`None`: not combined, `a_deg` and `b_deg`
    /// are the model's).
    pub model_fit: Option<Evidence>,
    /// The correction under which the cast's own pings agree best
    /// ([`CastProblem::consistency`]), where fitted.
    pub own: Option<Evidence>,
    /// Why the cast's own fit gave nothing, where it was tried
    /// ([`CastProblem::consistency_error`]).
    pub own_missing: Option<String>,
    /// At the first cast after a detected break in its group's package
    /// field, the test that found it ([`CastSearch::break_before`]).
    pub break_before: Option<crate::BreakTest>,
}

/// One estimate of a cast's first harmonic, with its 1-sigma.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Evidence {
    /// A, degrees.
    pub a_deg: f64,
    /// B, degrees.
    pub b_deg: f64,
    /// 1-sigma of A and B, degrees.
    pub sigma_deg: Option<(f64, f64)>,
}

impl Correction {
    /// The model's own fit against the SADCP: `model_fit` where the cast's
    /// own evidence was combined in, else the correction itself.
    pub fn model_evidence(&self) -> Evidence {
        self.model_fit.unwrap_or(Evidence {
            a_deg: self.a_deg,
            b_deg: self.b_deg,
            sigma_deg: self.sigma_deg,
        })
    }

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

/// The chi-square (2 degrees of freedom) beyond which a model's correction
/// and the cast's own evidence disagree: a 0.1 % chance.
const DISAGREE_CHI2: f64 = 13.8;

/// `corr` combined with the cast's own evidence `own`: the
/// precision-weighted mean of the two first harmonics (they are independent:
/// the model's from the SADCP comparisons, the cast's own from its pings'
/// agreement), with the covariance of that mean. A model without a sigma
/// gives way to the cast's own fit. Where they are further apart than
/// their covariances allow (the chi-square of their difference above its 2
/// degrees of freedom), the combined covariance is scaled by that
/// chi-square over 2 (the Particle Data Group's scale factor for
/// inconsistent measurements). Where they disagree beyond
/// [`DISAGREE_CHI2`] (`OwnEvidenceDisagrees`), the sigma is also widened
/// per component to half their distance, so that it covers both. The 2-D models stay 2-D
/// (the model of the combined first harmonic); `FlatField` is judged again
/// on the combined sigma.
fn combine(corr: &mut Correction, own: &ladcp_shear::ConsistencyFit, cfg: &SearchConfig) {
    let model = Evidence {
        a_deg: corr.a_deg,
        b_deg: corr.b_deg,
        sigma_deg: corr.sigma_deg,
    };
    let [ia, ib, ic] = own.cov_deg2;
    let det_i = ia * ic - ib * ib;
    if !(ia > 0.0 && det_i > 0.0) {
        return;
    }
    let (mut a, mut b, mut sigma) = match corr.sigma_deg {
        Some((sa, sb)) if sa > 0.0 && sb > 0.0 && sa.is_finite() && sb.is_finite() => {
            // Precisions: the model's diagonal, the own fit's full 2 x 2.
            let (pa, pb) = (1.0 / (sa * sa), 1.0 / (sb * sb));
            let (qa, qb, qc) = (ic / det_i, -ib / det_i, ia / det_i);
            let (ta, tb, tc) = (pa + qa, qb, pb + qc);
            let det = ta * tc - tb * tb;
            let (ca, cb, cc) = (tc / det, -tb / det, ta / det);
            let (ra, rb) = (
                pa * model.a_deg + qa * own.a_deg + qb * own.b_deg,
                pb * model.b_deg + qb * own.a_deg + qc * own.b_deg,
            );
            let (a, b) = (ca * ra + cb * rb, cb * ra + cc * rb);
            // Their difference against the sum of their covariances.
            let (da, db) = (model.a_deg - own.a_deg, model.b_deg - own.b_deg);
            let (sa2, sb2, sab) = (sa * sa + ia, sb * sb + ic, ib);
            let det_s = sa2 * sb2 - sab * sab;
            let d2 = (sb2 * da * da - 2.0 * sab * da * db + sa2 * db * db) / det_s;
            // Two estimates further apart than their covariances allow
            // (chi-square above its 2 degrees of freedom): the combined
            // covariance scaled by chi-square / 2, the Particle Data
            // Group's scale factor for inconsistent measurements.
            let scale = scale_factor2(d2).sqrt();
            let mut sigma = (scale * ca.sqrt(), scale * cc.sqrt());
            if d2 > DISAGREE_CHI2 {
                corr.flags.push(Flag::OwnEvidenceDisagrees);
                sigma = (sigma.0.max(0.5 * da.abs()), sigma.1.max(0.5 * db.abs()));
            }
            (a, b, sigma)
        }
        _ => (own.a_deg, own.b_deg, own.sigma_deg()),
    };
    if !(a.is_finite() && b.is_finite()) {
        return;
    }
    corr.planar = match corr.planar {
        Some(_) => Planar::from_first_harmonic(&Sinusoid { a_deg: a, b_deg: b }).ok(),
        None => None,
    };
    if let Some(p) = corr.planar {
        // The 2-D model's own first harmonic (equal to (a, b) to the
        // inversion's tolerance).
        let s = ladcp_compass::first_harmonic(|h| p.correction_deg(h), 720).sinusoid;
        (a, b) = (s.a_deg, s.b_deg);
    }
    if !(sigma.0.is_finite() && sigma.1.is_finite()) {
        sigma = own.sigma_deg();
    }
    corr.a_deg = a;
    corr.b_deg = b;
    corr.sigma_deg = Some(sigma);
    corr.model_fit = Some(model);
    rejudge_flat(corr, cfg);
}

/// `FlatField` judged again on a correction's (new) sigma.
fn rejudge_flat(corr: &mut Correction, cfg: &SearchConfig) {
    corr.flags.retain(|f| *f != Flag::FlatField);
    if flat(corr.sigma_deg, cfg) {
        corr.flags.push(Flag::FlatField);
    }
}

/// A group, as [`apply_own_evidence`] needs it.
struct OwnContext<'a> {
    g: &'a str,
    model: Model,
    members: &'a [usize],
    /// Each cast's segment of its group (`CastSearch::segment`).
    segment: &'a [usize],
    cfg: &'a SearchConfig,
}

/// The casts' own evidence brought into group `ctx.g`'s corrections: pooled
/// into `field` where one is given ([`pool_field`]), else combined cast by
/// cast ([`combine`]). Own evidence inconsistent with one field is said in
/// `notes`, and flags the field model asked for by name `InconsistentField`.
fn apply_own_evidence(
    casts: &[CastProblem],
    ctx: &OwnContext<'_>,
    field: Option<&FieldFit>,
    out: &mut [Option<Correction>],
    notes: &mut Vec<String>,
) {
    let OwnContext {
        g,
        model,
        members,
        segment,
        cfg,
    } = *ctx;
    let pooling = match field {
        Some(f) => pool_field(casts, members, f, cfg, out),
        None => Pooling::NotPossible,
    };
    if let Pooling::Inconsistent { chi2, dof } = pooling {
        notes.push(format!(
            "group {g}: the casts' own evidence is inconsistent with one field (chi-square {chi2:.1} over {dof} degrees of freedom); combined cast by cast"
        ));
        if model == Model::Field {
            for &k in members {
                if let Some(c) = out[k].as_mut() {
                    c.flags.push(Flag::InconsistentField);
                }
            }
        }
    }
    if pooling != Pooling::Pooled {
        for (pos, &k) in members.iter().enumerate() {
            let Some(own) = &casts[k].consistency else {
                continue;
            };
            // The window stays within the cast's segment, as the SADCP's does.
            let same: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&m| segment[m] == segment[k])
                .collect();
            let pos = same.iter().position(|&m| m == k).unwrap_or(pos);
            let pooled = window_own(casts, &same, pos, cfg.window);
            if let Some(corr) = out[k].as_mut() {
                combine(corr, pooled.as_ref().unwrap_or(own), cfg);
            }
        }
    }
}

/// The own evidence of the casts in the running-mean window of the cast at
/// `pos` of `members` (`window` casts of the group centred on it, as the
/// SADCP's error fields are averaged), pooled into one field and taken at
/// the cast's own horizontal intensity: the cast-by-cast models' own
/// evidence, each window as one field, as their SADCP fits are. The
/// window's evidence must fit one field (chi-square about it below the
/// 99.9 % point of its degrees of freedom) and its covariance is scaled by
/// the reduced chi-square where that is above 1, as for the group's field
/// ([`own_field`], which may leave out a neighbour whose own evidence the
/// others' field rejects, never the cast itself). `None` (the cast's own
/// evidence alone) where fewer than two casts of the window have own
/// evidence, the earth's field is not known, or they do not fit one field
/// (a battery swap within the window, just before the cast or after it).
fn window_own(
    casts: &[CastProblem],
    members: &[usize],
    pos: usize,
    window: usize,
) -> Option<ladcp_shear::ConsistencyFit> {
    let k = members[pos];
    let this = casts[k].consistency.as_ref()?;
    let h = casts[k].horizontal_nt?;
    let half = window / 2;
    let lo = pos.saturating_sub(half);
    let hi = (pos + half + 1).min(members.len());
    let a0 = this.planar.alpha_deg().to_radians();
    let s0 = this.planar.r() * h;
    let ((u, v), cov) = own_field(
        casts,
        &members[lo..hi],
        (s0 * a0.cos(), s0 * a0.sin()),
        2,
        Some(k),
    )
    .ok()?;
    let ((a, b), planar) = field_harmonic(u, v, h)?;
    let j = field_jacobian(u, v, h)?;
    Some(ladcp_shear::ConsistencyFit {
        planar,
        a_deg: a,
        b_deg: b,
        cov_deg2: harmonic_cov(j, cov),
        ..this.clone()
    })
}

/// What [`pool_field`] made of a group.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Pooling {
    /// The casts carry the combined field.
    Pooled,
    /// The casts' own evidence does not fit one field.
    Inconsistent {
        /// Its chi-square about the best field.
        chi2: f64,
        /// Its degrees of freedom.
        dof: usize,
    },
    /// Nothing to pool (no own evidence, no sigma, no curvature).
    NotPossible,
}

/// The 99.9 % point of the chi-square distribution of `k` degrees of
/// freedom (Wilson-Hilferty: within 1 % for `k >= 2`).
fn chi2_quantile_999(k: usize) -> f64 {
    let k = k as f64;
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + 3.090_232 * c.sqrt()).powi(3)
}

/// The first harmonic `(A, B)` of the 2-D model a field `(u, v)` nT
/// (strength times the cosine and sine of its angle) makes at a cast of
/// horizontal intensity `h_nt`, and that model; `None` where `r >= 0.999`.
fn field_harmonic(u: f64, v: f64, h_nt: f64) -> Option<((f64, f64), Planar)> {
    let p = Planar::new(u.hypot(v) / h_nt, v.atan2(u).to_degrees().rem_euclid(360.0)).ok()?;
    let s = ladcp_compass::first_harmonic(|h| p.correction_deg(h), 720).sinusoid;
    Some(((s.a_deg, s.b_deg), p))
}

/// The Jacobian of [`field_harmonic`]'s `(A, B)` in `(u, v)` at a cast,
/// by central differences of 1e-4 of the strength.
fn field_jacobian(u: f64, v: f64, h_nt: f64) -> Option<[[f64; 2]; 2]> {
    let e = 1e-4 * u.hypot(v).max(1.0);
    let d = |du: f64, dv: f64| -> Option<(f64, f64)> {
        let (p, _) = field_harmonic(u + du, v + dv, h_nt)?;
        let (m, _) = field_harmonic(u - du, v - dv, h_nt)?;
        Some(((p.0 - m.0) / (2.0 * e), (p.1 - m.1) / (2.0 * e)))
    };
    let (au, bu) = d(e, 0.0)?;
    let (av, bv) = d(0.0, e)?;
    Some([[au, av], [bu, bv]])
}

/// A 2 x 2 symmetric matrix (xx, xy, yy) inverted, `None` unless positive
/// definite.
fn inv2(m: [f64; 3]) -> Option<[f64; 3]> {
    let det = m[0] * m[2] - m[1] * m[1];
    (m[0] > 0.0 && det > 0.0).then(|| [m[2] / det, -m[1] / det, m[0] / det])
}

/// The field `(u, v)` nT that best explains the casts' own first harmonics
/// `own` (horizontal intensity, `(A, B)`, inverse covariance): Gauss-Newton
/// on `sum_c d_c^T W_c d_c`, `d_c` the field's first harmonic at cast `c`
/// minus its own, from `start`; with the normal matrix at the solution.
fn field_of_own(own: &[Own], start: (f64, f64)) -> Option<((f64, f64), [f64; 3])> {
    let (mut u, mut v) = start;
    let mut normal = None;
    for _ in 0..20 {
        let (mut h, mut g) = ([0.0; 3], [0.0; 2]);
        for &(hn, (oa, ob), w) in own {
            let ((ma, mb), _) = field_harmonic(u, v, hn)?;
            let j = field_jacobian(u, v, hn)?;
            let (da, db) = (ma - oa, mb - ob);
            // W d and W J.
            let wd = [w[0] * da + w[1] * db, w[1] * da + w[2] * db];
            let wj = [
                [
                    w[0] * j[0][0] + w[1] * j[1][0],
                    w[0] * j[0][1] + w[1] * j[1][1],
                ],
                [
                    w[1] * j[0][0] + w[2] * j[1][0],
                    w[1] * j[0][1] + w[2] * j[1][1],
                ],
            ];
            h[0] += j[0][0] * wj[0][0] + j[1][0] * wj[1][0];
            h[1] += j[0][0] * wj[0][1] + j[1][0] * wj[1][1];
            h[2] += j[0][1] * wj[0][1] + j[1][1] * wj[1][1];
            g[0] += j[0][0] * wd[0] + j[1][0] * wd[1];
            g[1] += j[0][1] * wd[0] + j[1][1] * wd[1];
        }
        let hi = inv2(h)?;
        let (du, dv) = (
            -(hi[0] * g[0] + hi[1] * g[1]),
            -(hi[1] * g[0] + hi[2] * g[1]),
        );
        u += du;
        v += dv;
        normal = Some(h);
        if du.hypot(dv) < 1e-6 * u.hypot(v).max(1.0) {
            break;
        }
    }
    Some(((u, v), normal?))
}

/// The squared scale factor of two estimates whose difference has
/// chi-square `d2` (2 degrees of freedom): `d2 / 2` where that is above 1
/// (the Particle Data Group's), else 1.
fn scale_factor2(d2: f64) -> f64 {
    (0.5 * d2).max(1.0)
}

/// The covariance `J cov J^T` (aa, ab, bb) of a first harmonic whose
/// Jacobian in the field `(u, v)` is `j` ([`field_jacobian`]).
fn harmonic_cov(j: [[f64; 2]; 2], cov: [f64; 3]) -> [f64; 3] {
    let q = |r: [f64; 2], s: [f64; 2]| {
        r[0] * s[0] * cov[0] + (r[0] * s[1] + r[1] * s[0]) * cov[1] + r[1] * s[1] * cov[2]
    };
    [q(j[0], j[0]), q(j[0], j[1]), q(j[1], j[1])]
}

/// The one field `(u, v)` nT that best explains the own evidence of casts
/// `idx` (Gauss-Newton from `start`, [`field_of_own`]), with its
/// covariance, scaled by the reduced chi-square (Birge ratio) where that is
/// above 1: the sigmas are then too small as a whole. Their chi-square
/// about it must be below the 99.9 % point of its degrees of freedom
/// (`Pooling::Inconsistent`). `Pooling::NotPossible` where fewer than
/// `min_casts` have own evidence and the earth's field, or the fit fails.
///
/// A cast whose own evidence the field of the others leaves beyond what
/// the largest of the casts' chi-squares (2 degrees of freedom each)
/// reaches once in a thousand groups by chance ([`outlier_chi2`]) is left
/// out first, the worst first and at most a quarter of the casts: one
/// cast whose chi-square is far from the
/// quadratic its covariance describes (a cast of few headings at large
/// `r`, off by several of its sigmas the same way on every noise draw)
/// would otherwise make one true field look inconsistent, or pull it.
/// It takes the field the others fix, as it takes the SADCP's.
fn own_field(
    casts: &[CastProblem],
    idx: &[usize],
    start: (f64, f64),
    min_casts: usize,
    keep: Option<usize>,
) -> Result<((f64, f64), [f64; 3]), Pooling> {
    // The casts' own evidence: (h, (A, B), inverse covariance).
    let mut own: Vec<(usize, Own)> = idx
        .iter()
        .filter_map(|&k| {
            let f = casts[k].consistency.as_ref()?;
            let h = casts[k].horizontal_nt?;
            Some((k, (h, (f.a_deg, f.b_deg), inv2(f.cov_deg2)?)))
        })
        .collect();
    if own.is_empty() || own.len() < min_casts {
        return Err(Pooling::NotPossible);
    }
    let evidence = |own: &[(usize, Own)]| own.iter().map(|o| o.1).collect::<Vec<Own>>();
    let mut fit = field_of_own(&evidence(&own), start).ok_or(Pooling::NotPossible)?;
    for _ in 0..own.len() / 4 {
        // The cast the field fits worst, against the field of the others.
        let Some((i, _)) = own
            .iter()
            .enumerate()
            .filter_map(|(i, o)| Some((i, own_term(&o.1, fit.0)?)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
        else {
            break;
        };
        if Some(own[i].0) == keep {
            break;
        }
        let mut rest = own.clone();
        let (_, out) = rest.remove(i);
        let Some(f) = field_of_own(&evidence(&rest), fit.0) else {
            break;
        };
        if !own_term(&out, f.0).is_some_and(|d2| d2 > outlier_chi2(idx.len())) {
            break;
        }
        own = rest;
        fit = f;
    }
    let own = evidence(&own);
    let ((u, v), normal) = fit;
    let mut cov = inv2(normal).ok_or(Pooling::NotPossible)?;
    // The casts' scatter about their field against their sigmas: the
    // goodness of fit of one field to the casts' own evidence.
    let chi2 = own_chi2(&own, (u, v));
    let dof = (2 * own.len()).saturating_sub(2);
    if dof > 0 {
        if chi2 > chi2_quantile_999(dof) {
            return Err(Pooling::Inconsistent { chi2, dof });
        }
        let birge = chi2 / dof as f64;
        if birge > 1.0 {
            cov = cov.map(|c| c * birge);
        }
    }
    Ok(((u, v), cov))
}

/// The chi-square (2 degrees of freedom) that the largest of `n` casts'
/// exceeds by chance with a probability of 0.1 %: `P(chi2 > t) =
/// exp(-t / 2)` per cast, at `0.001 / n` (Bonferroni). 18.8 for 12 casts,
/// 17.0 for a window of 5; one cast alone would be [`DISAGREE_CHI2`].
fn outlier_chi2(n: usize) -> f64 {
    -2.0 * (0.001 / n.max(1) as f64).ln()
}

/// The chi-square of the casts' own first harmonics `own` (horizontal
/// intensity, `(A, B)`, inverse covariance) about the field `(u, v)` nT.
fn own_chi2(own: &[Own], field: (f64, f64)) -> f64 {
    own.iter().filter_map(|o| own_term(o, field)).sum()
}

/// A cast's own evidence as the one-field fits take it: horizontal
/// intensity (nT), first harmonic `(A, B)` (degrees), inverse covariance.
type Own = (f64, (f64, f64), [f64; 3]);

/// One cast's term of [`own_chi2`].
fn own_term(&(hn, (oa, ob), w): &Own, (u, v): (f64, f64)) -> Option<f64> {
    let ((ma, mb), _) = field_harmonic(u, v, hn)?;
    let (da, db) = (ma - oa, mb - ob);
    Some(w[0] * da * da + 2.0 * w[1] * da * db + w[2] * db * db)
}

/// The field model's group `field` with its casts' own evidence pooled in:
/// the field that best explains the casts' own first harmonics (weighted by
/// their covariances; Gauss-Newton from the SADCP's field) is combined with
/// the SADCP's field by their precisions, and every cast's correction is
/// the combined field's 2-D model at its own horizontal intensity. So a
/// cast whose own evidence is weak (a vane) takes the field its spinning
/// neighbours fix, as it takes the SADCP's. Two fields further apart than
/// their covariances allow have the combined covariance scaled as in
/// [`combine`]; where they disagree beyond [`DISAGREE_CHI2`], every
/// cast of the group is flagged `OwnEvidenceDisagrees` and the combined
/// covariance widened by a quarter of the difference's outer product (half
/// the distance, as [`combine`]). The casts' own evidence must fit one
/// field: its chi-square about the field is above the 99.9 % point of its
/// degrees of freedom, the pooling is not made (`Pooling::Inconsistent`);
/// below it and above one per degree of freedom (the reduced chi-square, or
/// Birge ratio), the field's covariance from them is scaled up by it.
fn pool_field(
    casts: &[CastProblem],
    members: &[usize],
    field: &FieldFit,
    cfg: &SearchConfig,
    out: &mut [Option<Correction>],
) -> Pooling {
    let Some((ss, sa)) = field.sigma else {
        return Pooling::NotPossible;
    };
    let a0 = field.alpha_deg.to_radians();
    let (us, vs) = (field.strength_nt * a0.cos(), field.strength_nt * a0.sin());
    // The SADCP field's covariance in (u, v): strength along, angle across.
    let (c, s) = (a0.cos(), a0.sin());
    let (sl, st) = (ss * ss, (field.strength_nt * sa.to_radians()).powi(2));
    let cov_s = [
        c * c * sl + s * s * st,
        c * s * (sl - st),
        s * s * sl + c * c * st,
    ];
    let ((u, v), cov_o) = match own_field(casts, members, (us, vs), 1, None) {
        Ok(f) => f,
        Err(p) => return p,
    };
    let (Some(ps), Some(po)) = (inv2(cov_s), inv2(cov_o)) else {
        return Pooling::NotPossible;
    };
    let p = [ps[0] + po[0], ps[1] + po[1], ps[2] + po[2]];
    let Some(mut cov) = inv2(p) else {
        return Pooling::NotPossible;
    };
    let r = [
        ps[0] * us + ps[1] * vs + po[0] * u + po[1] * v,
        ps[1] * us + ps[2] * vs + po[1] * u + po[2] * v,
    ];
    let (uc, vc) = (cov[0] * r[0] + cov[1] * r[1], cov[1] * r[0] + cov[2] * r[1]);
    // The two fields against the sum of their covariances.
    let (du, dv) = (us - u, vs - v);
    let d2 = inv2([
        cov_s[0] + cov_o[0],
        cov_s[1] + cov_o[1],
        cov_s[2] + cov_o[2],
    ])
    .map_or(0.0, |q| {
        q[0] * du * du + 2.0 * q[1] * du * dv + q[2] * dv * dv
    });
    // Further apart than their covariances allow: the scale factor of
    // [`combine`].
    cov = cov.map(|c| c * scale_factor2(d2));
    let disagree = d2 > DISAGREE_CHI2;
    if disagree {
        cov = [
            cov[0] + 0.25 * du * du,
            cov[1] + 0.25 * du * dv,
            cov[2] + 0.25 * dv * dv,
        ];
    }
    for &k in members {
        let Some(corr) = out[k].as_mut() else {
            continue;
        };
        let Some(hn) = casts[k].horizontal_nt else {
            continue;
        };
        let (Some(((a, b), planar)), Some(j)) =
            (field_harmonic(uc, vc, hn), field_jacobian(uc, vc, hn))
        else {
            continue;
        };
        let var = harmonic_cov(j, cov);
        corr.model_fit = Some(Evidence {
            a_deg: corr.a_deg,
            b_deg: corr.b_deg,
            sigma_deg: corr.sigma_deg,
        });
        corr.a_deg = a;
        corr.b_deg = b;
        corr.planar = Some(planar);
        corr.sigma_deg = Some((var[0].sqrt(), var[2].sqrt()));
        if disagree {
            corr.flags.push(Flag::OwnEvidenceDisagrees);
        }
        rejudge_flat(corr, cfg);
    }
    Pooling::Pooled
}

/// Whether a correction combined with the cast's own evidence is told from
/// no correction by its own sigma: `(A / sigma_A)^2 + (B / sigma_B)^2`
/// above [`DISAGREE_CHI2`] (a 0.1 % chance for a zero correction). A
/// correction the SADCP alone cannot tell from its noise is then still
/// supported, by the cast's pings.
fn tells_from_zero(corr: &Correction) -> bool {
    match (corr.model_fit, corr.sigma_deg) {
        (Some(_), Some((sa, sb))) if sa > 0.0 && sb > 0.0 => {
            (corr.a_deg / sa).powi(2) + (corr.b_deg / sb).powi(2) > DISAGREE_CHI2
        }
        _ => false,
    }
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
    wins: &[Vec<usize>],
    cfg: &SearchConfig,
) -> Vec<Option<Candidate>> {
    let start: Vec<(f64, f64)> = results.iter().map(|r| (r.a_deg, r.b_deg)).collect();
    let rho: Vec<f64> = results.iter().map(|r| r.within_cast_correlation).collect();
    // Without the earth's field at a cast, its window holds one r.
    let horizontal: Vec<f64> = casts
        .iter()
        .map(|c| c.horizontal_nt.unwrap_or(f64::NAN))
        .collect();
    fit_exact(casts, wins, &horizontal, &start, &rho, cfg)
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
    // The running-mean windows the search used, within each segment.
    let wins: Vec<Vec<usize>> = results.iter().map(|r| r.window.clone()).collect();
    let segment: Vec<usize> = results.iter().map(|r| r.segment).collect();
    // The models' fits are independent given the search: in parallel (each
    // is parallel inside too; together they keep every core busy through
    // the others' serial steps).
    let ((sinusoid, exact), (field, field_fits)) = rayon::join(
        || {
            rayon::join(
                || sinusoid_candidates(casts, &results, cfg),
                || {
                    (model != Model::Sinusoid)
                        .then(|| exact_candidates(casts, &results, &wins, cfg))
                },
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
    let group_names = group_order(casts);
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
        let mut notes = break_notes(g, &members, casts, &results);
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
                model_fit: None,
                own: casts[k].consistency.as_ref().map(|f| Evidence {
                    a_deg: f.a_deg,
                    b_deg: f.b_deg,
                    sigma_deg: Some(f.sigma_deg()),
                }),
                own_missing: casts[k].consistency_error.clone(),
                break_before: results[k].break_before,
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
        if cfg.consistency {
            let field = field_fits.iter().find(|f| f.group == g);
            let pooled = chosen == Model::Field && one_field != Some(false);
            let ctx = OwnContext {
                g,
                model,
                members: &members,
                segment: &segment,
                cfg,
            };
            apply_own_evidence(casts, &ctx, field.filter(|_| pooled), &mut out, &mut notes);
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

/// The group's breaks in its package field, as notes for the log.
fn break_notes(
    g: &str,
    members: &[usize],
    casts: &[CastProblem],
    results: &[CastSearch],
) -> Vec<String> {
    members
        .iter()
        .filter_map(|&k| {
            let t = results[k].break_before.as_ref()?;
            Some(format!(
                "group {g}: before cast {}, {}",
                casts[k].id,
                t.describe()
            ))
        })
        .collect()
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
            if before - after < after / n_eff.sqrt() && !tells_from_zero(corr) {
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

    /// A sinusoid correction of `(a, b)` with sigma `(sa, sb)`.
    fn correction(a: f64, b: f64, sigma: Option<(f64, f64)>) -> Correction {
        Correction {
            id: "1".into(),
            group: "g".into(),
            model: Model::Sinusoid,
            a_deg: a,
            b_deg: b,
            planar: None,
            sigma_deg: sigma,
            flags: Vec::new(),
            why: Why::Supported,
            model_fit: None,
            own: None,
            own_missing: None,
            break_before: None,
        }
    }

    fn own(a: f64, b: f64, cov: [f64; 3]) -> ladcp_shear::ConsistencyFit {
        ladcp_shear::ConsistencyFit {
            planar: Planar::new(0.0, 0.0).unwrap(),
            a_deg: a,
            b_deg: b,
            cov_deg2: cov,
            up_rotation_deg: None,
            chi2_per_dof: 1.0,
            iterations: 1,
            converged: true,
        }
    }

    /// The own evidence a field of `strength_nt` at `alpha_deg` makes
    /// exactly at a cast of horizontal intensity `h_nt`, with sigmas of 0.5
    /// degree.
    fn own_of_field(strength_nt: f64, alpha_deg: f64, h_nt: f64) -> ladcp_shear::ConsistencyFit {
        let a = alpha_deg.to_radians();
        let ((ha, hb), p) =
            field_harmonic(strength_nt * a.cos(), strength_nt * a.sin(), h_nt).unwrap();
        let mut o = own(ha, hb, [0.25, 0.0, 0.25]);
        o.planar = p;
        o
    }

    /// Casts of one group at the intensities `hs`, their own evidence that
    /// of a field of 6000 nT at 40 degrees ([`own_of_field`]).
    fn field_casts(hs: &[f64]) -> Vec<CastProblem> {
        hs.iter()
            .enumerate()
            .map(|(k, &h)| CastProblem {
                id: k.to_string(),
                group: "g".into(),
                declination_deg: 0.0,
                flow_m_s: 0.3,
                heading_coverage: 1.0,
                horizontal_nt: Some(h),
                compared: None,
                consistency: Some(own_of_field(6000.0, 40.0, h)),
                consistency_error: None,
            })
            .collect()
    }

    // Two independent estimates combine by their precisions, worked on
    // paper: (10, 0) with sigma 2 and (12, 2) with sigma 1 give
    // ((10 / 4 + 12) / 1.25, (0 / 4 + 2) / 1.25) = (11.6, 1.6) and sigma
    // sqrt(1 / 1.25) = 0.894; their difference is chi-square (4 + 4) / 5 =
    // 1.6, below its 2 degrees of freedom: no scaling. (14, 2) is (16 + 4)
    // / 5 = 4 apart: the sigma scaled by sqrt(4 / 2), to sqrt(1.6), not
    // flagged. (30, 0) is 80: the sigma scaled by sqrt(40), to sqrt(32) =
    // 5.66, then flagged and widened to half the distance (10) in A.
    #[test]
    fn two_estimates_combine_by_their_precisions() {
        let cfg = SearchConfig::default();
        let mut c = correction(10.0, 0.0, Some((2.0, 2.0)));
        combine(&mut c, &own(12.0, 2.0, [1.0, 0.0, 1.0]), &cfg);
        assert!((c.a_deg - 11.6).abs() < 1e-12 && (c.b_deg - 1.6).abs() < 1e-12);
        let (sa, sb) = c.sigma_deg.unwrap();
        assert!((sa - 1.25f64.recip().sqrt()).abs() < 1e-12 && (sb - sa).abs() < 1e-12);
        assert!(!c.flags.contains(&Flag::OwnEvidenceDisagrees));
        assert_eq!(c.model_fit.unwrap().a_deg, 10.0);
        // Flat at 0.894 > 0.7.
        assert!(c.flags.contains(&Flag::FlatField));

        let mut m = correction(10.0, 0.0, Some((2.0, 2.0)));
        combine(&mut m, &own(14.0, 2.0, [1.0, 0.0, 1.0]), &cfg);
        assert!(!m.flags.contains(&Flag::OwnEvidenceDisagrees));
        let (sa, sb) = m.sigma_deg.unwrap();
        assert!((sa - 1.6f64.sqrt()).abs() < 1e-12 && (sb - sa).abs() < 1e-12);

        let mut d = correction(10.0, 0.0, Some((2.0, 2.0)));
        combine(&mut d, &own(30.0, 0.0, [1.0, 0.0, 1.0]), &cfg);
        assert!(d.flags.contains(&Flag::OwnEvidenceDisagrees));
        let (sa, sb) = d.sigma_deg.unwrap();
        assert!((sa - 10.0).abs() < 1e-12 && (sb - 32f64.sqrt()).abs() < 1e-12);

        // Without a sigma the model gives way to the cast's own fit.
        let mut e = correction(10.0, 0.0, None);
        combine(&mut e, &own(12.0, 2.0, [0.25, 0.0, 0.36]), &cfg);
        assert_eq!((e.a_deg, e.b_deg), (12.0, 2.0));
        assert_eq!(e.sigma_deg, Some((0.5, 0.6)));
        assert!(!e.flags.contains(&Flag::FlatField));
    }

    // The casts' own evidence pooled into one field: own first harmonics
    // made exactly by a field of 6000 nT at 40 degrees at three casts of
    // different horizontal intensity, each with a sigma of 0.5 degree,
    // against a SADCP field of 9000 nT at 80 degrees known only to 3000 nT
    // and 20 degrees. Their combination lies within a few percent of the
    // own evidence's field (the SADCP's precision is a few percent of the
    // own evidence's), and every cast's correction is that field's 2-D model
    // at its own intensity. The two fields are 5850 nT apart against about
    // 3100 nT of the SADCP's sigma: a chi-square near 3.6, no disagreement.
    // With the SADCP's field known to 300 nT and 2 degrees they disagree
    // (a chi-square in the hundreds): flagged, and the sigma widened beyond
    // half the fields' distance as a cast sees it.
    // A window's own evidence as one field: four casts whose own first
    // harmonics a field of 6000 nT at 40 degrees makes exactly (sigma 0.5
    // degree each, no correlation) give, for the second cast (window 5:
    // all four), that field's harmonic at its own intensity to Gauss-
    // Newton's tolerance, with a variance near a quarter of one cast's (the
    // casts' intensities differ, so not exactly). With the fourth cast's
    // evidence from another field (a battery swap), no one field fits the
    // window: None, and the cast keeps its own. A window of one: None.
    #[test]
    fn a_window_own_evidence_is_one_field() {
        let (u0, v0) = (
            6000.0 * 40f64.to_radians().cos(),
            6000.0 * 40f64.to_radians().sin(),
        );
        let hs = [20000.0, 22000.0, 24000.0, 26000.0];
        let mut casts = field_casts(&hs);
        let members = [0, 1, 2, 3];
        let w = window_own(&casts, &members, 1, 5).expect("one field");
        let ((a, b), _) = field_harmonic(u0, v0, hs[1]).unwrap();
        assert!((w.a_deg - a).abs() < 1e-6 && (w.b_deg - b).abs() < 1e-6);
        assert!(
            w.cov_deg2[0] > 0.25 / 6.0 && w.cov_deg2[0] < 0.25 / 3.0,
            "{:?}",
            w.cov_deg2
        );
        assert!(
            w.cov_deg2[2] > 0.25 / 6.0 && w.cov_deg2[2] < 0.25 / 3.0,
            "{:?}",
            w.cov_deg2
        );
        assert!(window_own(&casts, &members, 1, 1).is_none());
        // The fourth cast's evidence from another field (3000 nT at 200
        // degrees: tens of its sigmas away): left out, and the second cast
        // takes the field of the other three.
        casts[3].consistency = Some(own_of_field(3000.0, 200.0, hs[3]));
        let w = window_own(&casts, &members, 1, 5).expect("one field without the fourth");
        assert!((w.a_deg - a).abs() < 1e-6 && (w.b_deg - b).abs() < 1e-6);
        // The second cast's own from it instead: the cast whose window it
        // is is never left out (a battery swap just before it), so no one
        // field fits, and it keeps its own.
        casts[3].consistency = Some(own_of_field(6000.0, 40.0, hs[3]));
        casts[1].consistency = Some(own_of_field(3000.0, 200.0, hs[1]));
        assert!(window_own(&casts, &members, 1, 5).is_none());
    }

    #[test]
    fn own_evidence_pools_into_one_field() {
        let cfg = SearchConfig::default();
        let (u0, v0) = (
            6000.0 * 40f64.to_radians().cos(),
            6000.0 * 40f64.to_radians().sin(),
        );
        let hs = [20000.0, 25000.0, 30000.0];
        let casts = field_casts(&hs);
        let field = FieldFit {
            group: "g".into(),
            strength_nt: 9000.0,
            alpha_deg: 80.0,
            n_casts: 3,
            sigma: Some((3000.0, 20.0)),
            within_cast_correlation: 0.0,
            casts: Vec::new(),
        };
        let mut out: Vec<Option<Correction>> = (0..3)
            .map(|_| Some(correction(1.0, 2.0, Some((5.0, 5.0)))))
            .collect();
        pool_field(&casts, &[0, 1, 2], &field, &cfg, &mut out);
        for (k, &h) in hs.iter().enumerate() {
            let c = out[k].as_ref().unwrap();
            let ((a, b), _) = field_harmonic(u0, v0, h).unwrap();
            let p = c.planar.unwrap();
            assert!((p.r() * h / 6000.0 - 1.0).abs() < 0.05, "{}", p.r() * h);
            assert!((p.alpha_deg() - 40.0).abs() < 2.0, "{}", p.alpha_deg());
            assert!((c.a_deg - a).abs() < 1.0 && (c.b_deg - b).abs() < 1.0);
            assert_eq!(c.model_fit.unwrap().a_deg, 1.0);
            assert!(!c.flags.contains(&Flag::OwnEvidenceDisagrees));
        }
        let tight = FieldFit {
            sigma: Some((300.0, 2.0)),
            ..field.clone()
        };
        let mut out: Vec<Option<Correction>> = (0..3)
            .map(|_| Some(correction(1.0, 2.0, Some((5.0, 5.0)))))
            .collect();
        pool_field(&casts, &[0, 1, 2], &tight, &cfg, &mut out);
        for c in out.iter().flatten() {
            assert!(c.flags.contains(&Flag::OwnEvidenceDisagrees));
            // Half the distance is about 2900 nT: several degrees at r ~ 0.3.
            assert!(c.sigma_deg.unwrap().0.max(c.sigma_deg.unwrap().1) > 2.0);
        }
        // Casts whose own evidence comes from two fields (the third cast's
        // from 3000 nT at 200 degrees, 0.5 degree sigmas): no one field
        // fits them, and nothing is pooled.
        let mut two = casts;
        two[2].consistency = Some(own_of_field(3000.0, 200.0, hs[2]));
        let mut out: Vec<Option<Correction>> = (0..3)
            .map(|_| Some(correction(1.0, 2.0, Some((5.0, 5.0)))))
            .collect();
        let p = pool_field(&two, &[0, 1, 2], &field, &cfg, &mut out);
        assert!(matches!(p, Pooling::Inconsistent { dof: 4, .. }), "{p:?}");
        assert_eq!(out[0].as_ref().unwrap().a_deg, 1.0);
        // Of four casts, one may be left out: the same odd cast among
        // three of the field, which every cast then takes, the odd one too.
        let hs4 = [20000.0, 25000.0, 30000.0, 27000.0];
        let mut four = field_casts(&hs4);
        four[2].consistency = Some(own_of_field(3000.0, 200.0, hs4[2]));
        let mut out: Vec<Option<Correction>> = (0..4)
            .map(|_| Some(correction(1.0, 2.0, Some((5.0, 5.0)))))
            .collect();
        let p = pool_field(&four, &[0, 1, 2, 3], &field, &cfg, &mut out);
        assert_eq!(p, Pooling::Pooled);
        for (k, &h) in hs4.iter().enumerate() {
            let c = out[k].as_ref().unwrap();
            let ((a, b), _) = field_harmonic(u0, v0, h).unwrap();
            assert!((c.a_deg - a).abs() < 1.0 && (c.b_deg - b).abs() < 1.0);
        }
    }
}
