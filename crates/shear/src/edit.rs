//! Editing: which bins and bottom-track values enter the profiles.
//!
//! Each rule is applied in the order of [`EditCounts`]' fields and a bin is
//! counted under the first rule that removes it. The defaults follow LDEO IX
//! (Thurnherr's "How to process LADCP data with the LDEO software", 2018):
//! first bin dropped, error velocity 0.5 m/s, speed 2.5 m/s, tilt 22 degrees,
//! tilt change 4 degrees per ensemble, side lobes with a margin of one cell,
//! previous-ping interference, outliers at 4 and then 3 standard deviations
//! of the inversion residual. Unlike LDEO IX, the previous-ping layer is
//! removed only where the echo shows the previous ping's boundary echo in
//! it ([`EditConfig::ppi_echo_excess_counts`]): the layer sits at a fixed
//! depth (`c dt / 2` above the bottom, or below the surface), so removing
//! it blindly leaves a band that no ensemble samples, which a 300 kHz head,
//! whose echo from a kilometre away is lost in absorption, never needed.

use serde::{Deserialize, Serialize};

use crate::cast::{Cast, HeadEnsemble, HeadSetup, Looking};

/// Editing parameters (the `[editing]` section of `cruise.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct EditConfig {
    /// Number of bins nearest the transducer removed from every ensemble
    /// (blanking, ringing). Default 1.
    pub first_bins: usize,
    /// Smallest accepted beam correlation, counts. Default 64 (RDI's
    /// Workhorse default threshold).
    pub min_correlation: u8,
    /// Smallest accepted percent good. Default 50.
    pub min_percent_good: u8,
    /// Largest accepted magnitude of the error velocity, m/s. Default 0.5.
    pub max_error_m_s: f64,
    /// Largest accepted horizontal speed relative to the instrument, m/s.
    /// Default 2.5.
    pub max_speed_m_s: f64,
    /// Largest accepted tilt from the vertical, degrees. Default 22.
    pub max_tilt_deg: f64,
    /// Largest accepted change of tilt from the head's previous ensemble,
    /// degrees. Default 4.
    pub max_tilt_change_deg: f64,
    /// Margin of the side-lobe rules, in cells: bins beyond
    /// `h cos(beam angle) - margin * cell` from the transducer are removed,
    /// with `h` the vertical distance to the bottom (downlooker) or to the
    /// surface (uplooker). Default 1.
    pub side_lobe_margin_cells: f64,
    /// Half width of the previous-ping interference layer, in cells.
    /// Default 1.
    pub ppi_margin_cells: f64,
    /// Sound speed for the previous-ping interference range, m/s.
    /// Default 1500.
    pub ppi_sound_speed_m_s: f64,
    /// The layer is removed from an ensemble only where its echo shows the
    /// interference: the cells near the predicted layer (a cell, and the
    /// sound speed's span, beyond it) whose echo exceeds that cell's
    /// running median over 201 ensembles by more than this many counts,
    /// and their neighbours. The layer crosses a cell in a few tens of
    /// ensembles as the package moves, so the median is the water's echo;
    /// a boundary's echo is tens of counts above it. Where the file has no
    /// echo intensity the predicted layer is removed. Default 10 (about 4.5
    /// dB); 0 removes the predicted layer whatever its echo.
    pub ppi_echo_excess_counts: f64,
    /// Use bottom track at all. Default true; false gives a profile
    /// referenced by navigation alone (or a relative one without it).
    pub use_bottom_track: bool,
    /// Largest accepted distance of a bottom-track hit (package depth plus
    /// range) from the cast's bottom depth (the median of all hits), metres;
    /// rejects false bottom detections. Default 20.
    pub bottom_track_max_deviation_m: f64,
    /// Outlier passes: after each inversion, bins whose residual vector is
    /// longer than this many times the RMS residual vector length of all
    /// bins are removed.
    /// Default `[4.0, 3.0]`; empty for none.
    pub outlier_sigmas: Vec<f64>,
}

impl Default for EditConfig {
    fn default() -> Self {
        EditConfig {
            first_bins: 1,
            min_correlation: 64,
            min_percent_good: 50,
            max_error_m_s: 0.5,
            max_speed_m_s: 2.5,
            max_tilt_deg: 22.0,
            max_tilt_change_deg: 4.0,
            side_lobe_margin_cells: 1.0,
            ppi_margin_cells: 1.0,
            ppi_sound_speed_m_s: 1500.0,
            ppi_echo_excess_counts: 10.0,
            use_bottom_track: true,
            bottom_track_max_deviation_m: 20.0,
            outlier_sigmas: vec![4.0, 3.0],
        }
    }
}

/// How many bins each rule removed, in the order the rules apply.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EditCounts {
    /// Bins nearest the transducer.
    pub first_bins: usize,
    /// Low correlation.
    pub correlation: usize,
    /// Low percent good.
    pub percent_good: usize,
    /// Bins without a velocity (fewer than three beams passed the beam
    /// screening, or the instrument delivered none).
    pub missing: usize,
    /// Large error velocity.
    pub error_velocity: usize,
    /// Large horizontal speed.
    pub max_speed: usize,
    /// Large tilt.
    pub tilt: usize,
    /// Large tilt change between ensembles.
    pub tilt_change: usize,
    /// Side lobes of the bottom (downlooker).
    pub side_lobe_bottom: usize,
    /// Side lobes of the surface (uplooker).
    pub side_lobe_surface: usize,
    /// Previous-ping interference.
    pub previous_ping: usize,
    /// Ensembles whose previous-ping layer was within range but whose echo
    /// did not show the interference (the layer kept).
    pub previous_ping_clear: usize,
    /// Outliers of the inversion residual.
    pub outlier: usize,
    /// Bins kept.
    pub kept: usize,
    /// Bottom-track values kept.
    pub bottom_track_kept: usize,
    /// Bottom-track values rejected (missing, tilt, speed, far from the
    /// bottom).
    pub bottom_track_rejected: usize,
}

/// The editing outcome: which bins and bottom-track values are used.
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    /// `down[i][j]`: bin `j` of ensemble `i`'s downlooker is used (empty
    /// when the ensemble has no downlooker).
    pub down: Vec<Vec<bool>>,
    /// The same for the uplooker.
    pub up: Vec<Vec<bool>>,
    /// `bottom_track[i]`: ensemble `i`'s bottom track is used.
    pub bottom_track: Vec<bool>,
    /// What each rule removed.
    pub counts: EditCounts,
}

impl Mask {
    /// The bins of ensemble `i`'s head `looking` (empty when absent).
    pub fn bins(&self, i: usize, looking: Looking) -> &[bool] {
        let v = match looking {
            Looking::Down => &self.down,
            Looking::Up => &self.up,
        };
        v.get(i).map_or(&[], |b| b.as_slice())
    }

    pub(crate) fn bins_mut(&mut self, i: usize, looking: Looking) -> Option<&mut Vec<bool>> {
        match looking {
            Looking::Down => self.down.get_mut(i),
            Looking::Up => self.up.get_mut(i),
        }
    }
}

#[derive(Clone, Copy)]
enum Rule {
    Missing,
    FirstBins,
    Correlation,
    PercentGood,
    ErrorVelocity,
    MaxSpeed,
    Tilt,
    TiltChange,
    SideLobeBottom,
    SideLobeSurface,
    PreviousPing,
}

fn count(c: &mut EditCounts, r: Rule) {
    let f = match r {
        Rule::Missing => &mut c.missing,
        Rule::FirstBins => &mut c.first_bins,
        Rule::Correlation => &mut c.correlation,
        Rule::PercentGood => &mut c.percent_good,
        Rule::ErrorVelocity => &mut c.error_velocity,
        Rule::MaxSpeed => &mut c.max_speed,
        Rule::Tilt => &mut c.tilt,
        Rule::TiltChange => &mut c.tilt_change,
        Rule::SideLobeBottom => &mut c.side_lobe_bottom,
        Rule::SideLobeSurface => &mut c.side_lobe_surface,
        Rule::PreviousPing => &mut c.previous_ping,
    };
    *f += 1;
}

/// Apply every rule except the outlier passes (which need the inversion;
/// see [`crate::process_profiles`]).
pub fn edit(cast: &Cast, cfg: &EditConfig) -> Mask {
    let bottom = cast.bottom_depth_m();
    let mut counts = EditCounts::default();
    let mut mask = Mask {
        down: Vec::with_capacity(cast.ensembles.len()),
        up: Vec::with_capacity(cast.ensembles.len()),
        bottom_track: Vec::with_capacity(cast.ensembles.len()),
        counts,
    };
    for looking in [Looking::Down, Looking::Up] {
        let setup = cast.setup(looking);
        let mut prev_tilt: Option<f64> = None;
        let mut prev_time: Option<f64> = None;
        let echo = EchoTable::new(cast, looking);
        for (i, e) in cast.ensembles.iter().enumerate() {
            let keep = match (e.head(looking), setup) {
                (Some(h), Some(s)) => {
                    let tilt = h.tilt_deg();
                    let dtilt = prev_tilt.map_or(0.0, |p| (tilt - p).abs());
                    prev_tilt = Some(tilt);
                    // The previous ping's time, where the interval is the
                    // usual one within half (staggered pings); else, after
                    // a gap, the median interval.
                    let median = s.ping_interval_s;
                    let dt = prev_time
                        .map(|p| e.time.0 - p)
                        .filter(|&d| median.is_some_and(|m| (d / m - 1.0).abs() <= 0.5))
                        .or(median);
                    prev_time = Some(e.time.0);
                    let ctx = Ctx {
                        cfg,
                        setup: s,
                        looking,
                        tilt,
                        dtilt,
                        ping_interval_s: dt,
                        echo: (&echo, i),
                        package_depth_m: e.depth_m,
                        bottom_depth_m: bottom,
                    };
                    edit_head(h, &ctx, &mut counts)
                }
                _ => Vec::new(),
            };
            match looking {
                Looking::Down => mask.down.push(keep),
                Looking::Up => mask.up.push(keep),
            }
        }
    }
    for e in &cast.ensembles {
        let ok = cfg.use_bottom_track
            && e.down.as_ref().is_some_and(|h| {
                h.bottom_track.is_some_and(|bt| {
                    bt.u_m_s.is_finite()
                        && bt.v_m_s.is_finite()
                        && bt.range_m.is_finite()
                        && bt.range_m > 0.0
                        && bt.u_m_s.hypot(bt.v_m_s) <= cfg.max_speed_m_s
                        && h.tilt_deg() <= cfg.max_tilt_deg
                        && bottom.is_some_and(|b| {
                            (e.depth_m + bt.range_m - b).abs() <= cfg.bottom_track_max_deviation_m
                        })
                })
            });
        let had = e.down.as_ref().is_some_and(|h| h.bottom_track.is_some());
        if ok {
            counts.bottom_track_kept += 1;
        } else if had {
            counts.bottom_track_rejected += 1;
        }
        mask.bottom_track.push(ok);
    }
    mask.counts = counts;
    mask
}

struct Ctx<'a> {
    cfg: &'a EditConfig,
    setup: &'a HeadSetup,
    looking: Looking,
    tilt: f64,
    dtilt: f64,
    /// Seconds since this head's previous ping.
    ping_interval_s: Option<f64>,
    /// The head's echo and this ensemble's index in it.
    echo: (&'a EchoTable, usize),
    package_depth_m: f64,
    bottom_depth_m: Option<f64>,
}

/// Half width, in ensembles, of the running median that is each cell's
/// echo baseline: the previous-ping layer crosses a cell in a few tens of
/// ensembles while the package moves, so the median over 201 is the water's
/// echo at that range and depth (a bottle stop of up to a minute and a half
/// at a depth where the layer is in range leaves it contaminated).
const ECHO_BASELINE_HALF_WIDTH: usize = 100;

/// One head's echo intensity, per ensemble and cell (`NaN` without echo),
/// from which a cell's baseline is made where it is needed.
struct EchoTable(Vec<Vec<f64>>);

impl EchoTable {
    fn new(cast: &Cast, looking: Looking) -> Self {
        EchoTable(
            cast.ensembles
                .iter()
                .map(|e| {
                    e.head(looking).map_or_else(Vec::new, |h| {
                        h.bins
                            .iter()
                            .map(|b| b.echo_counts.unwrap_or(f64::NAN))
                            .collect()
                    })
                })
                .collect(),
        )
    }

    /// The echo baseline of cell `j` of ensemble `i`: the median echo of
    /// that cell over [`ECHO_BASELINE_HALF_WIDTH`] ensembles each side
    /// (`NaN` without echo).
    fn baseline(&self, i: usize, j: usize) -> f64 {
        let n = self.0.len();
        let from = i.saturating_sub(ECHO_BASELINE_HALF_WIDTH);
        let to = (i + ECHO_BASELINE_HALF_WIDTH + 1).min(n);
        let mut window: Vec<f64> = self.0[from..to]
            .iter()
            .filter_map(|e| e.get(j).copied().filter(|x| x.is_finite()))
            .collect();
        if window.is_empty() {
            return f64::NAN;
        }
        let mid = window.len() / 2;
        *window.select_nth_unstable_by(mid, f64::total_cmp).1
    }
}

/// Uncertainty of the sound speed between the head and the boundary that
/// the layer's predicted range carries, m/s (sea water's sound speed spans
/// 1450-1550 m/s about the default 1500).
const PPI_SOUND_SPEED_SPAN_M_S: f64 = 50.0;

/// The bins of `h` that the previous ping's boundary echo contaminates,
/// for the layer `(lo, hi)` (vertical range, m; `in_layer` its bins) predicted for the ping
/// interval `dt` (s), `h` being ensemble `i` of the head's `echo`
/// ([`EchoTable::baseline`]): see [`EditConfig::ppi_echo_excess_counts`]. Where
/// the echo can tell, the cells near the predicted layer brighter than
/// their baseline by more than the excess, and their neighbours (a cell
/// the layer only grazes is less bright); else the predicted layer.
fn previous_ping_bins(
    h: &HeadEnsemble,
    (echo, i): (&EchoTable, usize),
    ((lo, hi), in_layer): ((f64, f64), Vec<bool>),
    (cell, dt): (f64, f64),
    excess: f64,
) -> Vec<bool> {
    // Where the layer may lie: the sound speed's span moves it by up to
    // `span dt / 2`.
    let reach = cell + 0.5 * PPI_SOUND_SPEED_SPAN_M_S * dt;
    if excess <= 0.0 {
        return in_layer;
    }
    let anomaly: Vec<f64> = h
        .bins
        .iter()
        .enumerate()
        .map(|(j, b)| match b.echo_counts {
            Some(x) if b.range_m >= lo - reach && b.range_m <= hi + reach => {
                x - echo.baseline(i, j)
            }
            _ => f64::NAN,
        })
        .collect();
    if anomaly.iter().all(|a| !a.is_finite()) {
        return in_layer;
    }
    let bright = |j: usize| anomaly.get(j).is_some_and(|&a| a > excess);
    (0..h.bins.len())
        .map(|j| {
            anomaly[j].is_finite()
                && (bright(j) || bright(j + 1) || j.checked_sub(1).is_some_and(bright))
        })
        .collect()
}

fn edit_head(h: &HeadEnsemble, ctx: &Ctx, counts: &mut EditCounts) -> Vec<bool> {
    let cfg = ctx.cfg;
    let cos_b = ctx.setup.beam_angle_deg.to_radians().cos();
    let cell = ctx.setup.cell_m;
    // Vertical distance from the transducer to the boundary the head faces.
    let boundary_m = match ctx.looking {
        Looking::Down => ctx.bottom_depth_m.map(|b| b - ctx.package_depth_m),
        Looking::Up => Some(ctx.package_depth_m),
    };
    let side_lobe_limit = boundary_m.map(|hb| hb * cos_b - cfg.side_lobe_margin_cells * cell);
    // The previous ping's echo from the boundary reaches the current ping
    // between vertical ranges (h - c dt / 2) cos(b) (side lobe straight
    // below/above) and h - (c dt / 2) cos(b) (along the beams).
    let ppi = match (boundary_m, ctx.ping_interval_s) {
        (Some(hb), Some(dt)) if dt > 0.0 => {
            let half = 0.5 * cfg.ppi_sound_speed_m_s * dt;
            let a = (hb - half) * cos_b;
            let b = hb - half * cos_b;
            let m = cfg.ppi_margin_cells * cell;
            Some(((a.min(b) - m, a.max(b) + m), dt))
        }
        _ => None,
    };
    let ppi: Option<Vec<bool>> = ppi.map(|((lo, hi), dt)| {
        let in_layer: Vec<bool> = h
            .bins
            .iter()
            .map(|b| b.range_m >= lo && b.range_m <= hi)
            .collect();
        let within = in_layer.contains(&true);
        let bins = previous_ping_bins(
            h,
            ctx.echo,
            ((lo, hi), in_layer),
            (cell, dt),
            cfg.ppi_echo_excess_counts,
        );
        if within && !bins.contains(&true) {
            counts.previous_ping_clear += 1;
        }
        bins
    });
    h.bins
        .iter()
        .enumerate()
        .map(|(j, b)| {
            let missing = !(b.u_m_s.is_finite() && b.v_m_s.is_finite() && b.depth_m.is_finite());
            let rule = if j < cfg.first_bins {
                Some(Rule::FirstBins)
            } else if b.correlation < cfg.min_correlation {
                Some(Rule::Correlation)
            } else if b.percent_good < cfg.min_percent_good {
                Some(Rule::PercentGood)
            } else if missing {
                Some(Rule::Missing)
            } else if b.err_m_s.abs() > cfg.max_error_m_s {
                Some(Rule::ErrorVelocity)
            } else if b.u_m_s.hypot(b.v_m_s) > cfg.max_speed_m_s {
                Some(Rule::MaxSpeed)
            } else if ctx.tilt > cfg.max_tilt_deg {
                Some(Rule::Tilt)
            } else if ctx.dtilt > cfg.max_tilt_change_deg {
                Some(Rule::TiltChange)
            } else if side_lobe_limit.is_some_and(|l| b.range_m > l) {
                Some(match ctx.looking {
                    Looking::Down => Rule::SideLobeBottom,
                    Looking::Up => Rule::SideLobeSurface,
                })
            } else if ppi.as_ref().is_some_and(|m| m[j]) {
                Some(Rule::PreviousPing)
            } else {
                None
            };
            match rule {
                Some(r) => {
                    count(counts, r);
                    false
                }
                None => {
                    counts.kept += 1;
                    true
                }
            }
        })
        .collect()
}
