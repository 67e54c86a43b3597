//! The clock offset between the LADCP and the CTD, from the package's
//! vertical motion seen by both.
//!
//! # Signals and signs
//!
//! - LADCP: `ladcp_w_m_s` is the **package's** vertical velocity, m/s, up
//!   positive, on the LADCP clock. An LADCP measures the water relative to
//!   itself, so this is minus the ensemble-mean vertical velocity it reports
//!   (earth frame, up positive); the ocean's own `w` (mm/s to cm/s) is noise
//!   here.
//! - CTD: pressure, dbar, on the CTD clock; `-dp/dt` (dbar/s, taken as m/s:
//!   the 1 % difference does not affect a correlation) is the same package
//!   velocity, up positive.
//! - The result [`ClockOffset::offset_s`] is LADCP clock minus CTD clock
//!   (the interchange `clock_offset_s`): an event at CTD time `t` has LADCP
//!   time `t + offset_s`.
//!
//! # Method
//!
//! 1. Pressure spikes are removed on the native CTD scans: a scan more than
//!    [`LagConfig::spike_threshold_dbar`] from the running median over
//!    [`LagConfig::despike_window_s`] is replaced by that median (the
//!    package's real motion departs from a 5 s median by well under 1 dbar).
//! 2. Both series are interpolated linearly to uniform grids of
//!    [`LagConfig::grid_s`] on their own clocks, not across gaps longer than
//!    [`LagConfig::max_gap_s`] (dropped scans); pressure is differenced
//!    (central) to `-dp/dt`. Missing samples stay missing: every correlation
//!    below is over the pairs present in both.
//! 3. Coarse: the running means over [`LagConfig::smoothing_s`] (the profile
//!    shape: soak, descent, bottom stop, ascent) are correlated over the whole
//!    cast, decimated to [`LagConfig::coarse_step_s`], for every offset within
//!    [`LagConfig::search_center_s`] +- [`LagConfig::search_half_width_s`]
//!    whose overlap is at least [`LagConfig::min_overlap_s`]. Hours-scale
//!    offsets are resolved here.
//! 4. Full cast: the unfiltered signals are correlated at every grid step
//!    within two coarse steps of the coarse offset, with parabolic
//!    sub-sample refinement. Profile shape and heave both peak at the true
//!    offset, so this peak is unique even with a regular swell.
//! 5. Windows: the overlap is cut into [`LagConfig::n_windows`] windows; in
//!    each the high-passed signals (minus their running mean: ship heave,
//!    not the winch) are correlated within [`LagConfig::window_search_s`] of
//!    the full-cast offset, refined parabolically. A window is used if its
//!    correlation reaches [`LagConfig::min_window_correlation`] and its peak
//!    is inside the search range and its lag standard error is at most
//!    [`LagConfig::max_window_sigma_s`]. With at least [`LagConfig::min_windows`]
//!    used windows the offset is their median, accepted if their spread
//!    (maximum minus minimum) is within [`LagConfig::tolerance_s`]; this
//!    also catches a drifting LADCP clock.
//! 6. Calm seas (too few windows with heave): if
//!    [`LagConfig::allow_profile_shape`], the full-cast offset is used when
//!    its correlation reaches [`LagConfig::min_profile_correlation`]
//!    ([`LagMethod::FullCast`]); otherwise [`LagError::TooFewWindows`].

/// Settings of [`estimate_clock_offset`]; `Default` gives the documented
/// defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct LagConfig {
    /// Grid step of the resampled series, s. Default 1 (ensembles come every
    /// 1-1.5 s; heave periods are 5-15 s).
    pub grid_s: f64,
    /// Centre of the search range (a prior guess of the offset), s. Default 0.
    pub search_center_s: f64,
    /// Half-width of the search range, s. Default 3600 (LADCP clocks set by
    /// hand can be off by minutes to an hour; widen for time-zone errors).
    pub search_half_width_s: f64,
    /// Step of the coarse search, s. Default 5.
    pub coarse_step_s: f64,
    /// Running-mean length separating the profile shape (low pass) from the
    /// heave (high pass), s. Default 60.
    pub smoothing_s: f64,
    /// Running-median length for despiking pressure, s. Default 5.
    pub despike_window_s: f64,
    /// A scan further than this from the running median is a spike, dbar.
    /// Default 2.
    pub spike_threshold_dbar: f64,
    /// Longest gap between samples interpolated across, s. Default 10.
    pub max_gap_s: f64,
    /// Least overlap of the two series at an accepted offset, s, or 60 % of
    /// the shorter record when that is less (short casts). Default 600.
    pub min_overlap_s: f64,
    /// Number of windows for the fine search. Default 5.
    pub n_windows: usize,
    /// Half-width of the per-window search around the full-cast offset, s.
    /// Default 4 (half a typical heave period).
    pub window_search_s: f64,
    /// Least coarse and full-cast correlation. Default 0.5.
    pub min_correlation: f64,
    /// Least correlation of a used window (high-passed signals). Default 0.3.
    pub min_window_correlation: f64,
    /// Largest lag standard error of a used window, s, estimated as
    /// `grid_s sqrt((1 - r^2) / (r^2 n kappa))` (the time-delay
    /// Cramer-Rao form: `r` the peak correlation, `n` its pairs, `kappa` the
    /// peak's curvature per step^2 relative to `r`, i.e. the signal's
    /// squared rms bandwidth). Heave gives sharp peaks; the winch ramps that
    /// the high pass leaves in calm seas give broad, imprecise ones.
    /// Default 0.25 (a fifth of an ensemble).
    pub max_window_sigma_s: f64,
    /// Least number of used windows. Default 3.
    pub min_windows: usize,
    /// Largest accepted spread of the used windows' offsets, s. Default 1.0
    /// (under one ensemble).
    pub tolerance_s: f64,
    /// Whether calm seas may fall back to the full-cast (profile-shape)
    /// offset. Default true.
    pub allow_profile_shape: bool,
    /// Least full-cast correlation for that fallback. Default 0.9.
    pub min_profile_correlation: f64,
}

impl Default for LagConfig {
    fn default() -> Self {
        LagConfig {
            grid_s: 1.0,
            search_center_s: 0.0,
            search_half_width_s: 3600.0,
            coarse_step_s: 5.0,
            smoothing_s: 60.0,
            despike_window_s: 5.0,
            spike_threshold_dbar: 2.0,
            max_gap_s: 10.0,
            min_overlap_s: 600.0,
            n_windows: 5,
            window_search_s: 4.0,
            min_correlation: 0.5,
            min_window_correlation: 0.3,
            max_window_sigma_s: 0.25,
            min_windows: 3,
            tolerance_s: 1.0,
            allow_profile_shape: true,
            min_profile_correlation: 0.9,
        }
    }
}

/// The LADCP clock minus the CTD clock, estimated or configured.
#[derive(Clone, Debug, PartialEq)]
pub struct ClockOffset {
    /// LADCP clock minus CTD clock, s.
    pub offset_s: f64,
    /// How it was found; `None` when configured.
    pub estimate: Option<LagEstimate>,
}

impl ClockOffset {
    /// An offset given by the user (no estimation).
    pub fn configured(offset_s: f64) -> Self {
        ClockOffset {
            offset_s,
            estimate: None,
        }
    }
}

/// Which signal determined the offset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LagMethod {
    /// The median of the windows correlating the high-passed signals (ship
    /// heave, and in calm seas the winch's speed changes).
    Windows,
    /// The full-cast correlation alone (calm seas with too few usable
    /// windows: the winch profile).
    FullCast,
}

/// How an offset was estimated.
#[derive(Clone, Debug, PartialEq)]
pub struct LagEstimate {
    /// Which signal decided.
    pub method: LagMethod,
    /// Full-cast correlation of package w with `-dp/dt` at the full-cast peak.
    pub correlation: f64,
    /// Full-cast offset (step 4), s.
    pub full_cast_offset_s: f64,
    /// Coarse offset (step 3), s.
    pub coarse_offset_s: f64,
    /// Correlation of the profile shapes at the coarse offset.
    pub coarse_correlation: f64,
    /// The windows evaluated (those with data).
    pub windows: Vec<LagWindow>,
    /// Number of windows used.
    pub n_windows_used: usize,
    /// Maximum minus minimum offset of the used windows, s (0 if none).
    pub spread_s: f64,
    /// Overlap of the two series at the full-cast offset, s.
    pub overlap_s: f64,
    /// Pressure scans replaced as spikes.
    pub spikes_removed: usize,
}

/// One window of the fine search.
#[derive(Clone, Debug, PartialEq)]
pub struct LagWindow {
    /// Window start, s on the CTD clock.
    pub ctd_start_s: f64,
    /// Window end, s on the CTD clock.
    pub ctd_end_s: f64,
    /// The window's offset, s.
    pub offset_s: f64,
    /// Its correlation (high-passed signals).
    pub correlation: f64,
    /// Standard error of its offset, s (see
    /// [`LagConfig::max_window_sigma_s`]); infinite for a peak without
    /// curvature.
    pub sigma_s: f64,
    /// Whether it was used (correlation high enough, peak inside the range).
    pub used: bool,
}

/// Why the clock offset could not be determined.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LagError {
    /// An input series is unusable.
    #[error("{series}: {reason}")]
    BadInput {
        /// `ladcp` or `ctd`.
        series: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A setting is out of range.
    #[error("lag config: {0}")]
    BadConfig(&'static str),
    /// No offset in the search range gives enough overlap.
    #[error(
        "too little overlap: at most {overlap_s:.0} s within the search range, need {needed_s:.0} s"
    )]
    TooLittleOverlap {
        /// The largest overlap found, s.
        overlap_s: f64,
        /// [`LagConfig::min_overlap_s`].
        needed_s: f64,
    },
    /// The best correlation is too low.
    #[error("{stage} correlation {correlation:.3} is below {needed:.3}")]
    LowCorrelation {
        /// `coarse` or `full cast`.
        stage: &'static str,
        /// The best correlation found.
        correlation: f64,
        /// The threshold.
        needed: f64,
    },
    /// The signals are anti-correlated: most likely a sign error.
    #[error(
        "package w and -dp/dt are anti-correlated (r = {correlation:.3}): is w the package velocity, up positive?"
    )]
    Anticorrelated {
        /// The most negative full-cast correlation.
        correlation: f64,
    },
    /// The used windows' offsets spread too far.
    #[error(
        "windows disagree: offsets {offsets_s:?} s spread {spread_s:.2} s, more than {tolerance_s:.2} s"
    )]
    WindowsDisagree {
        /// Spread (maximum minus minimum), s.
        spread_s: f64,
        /// [`LagConfig::tolerance_s`].
        tolerance_s: f64,
        /// The used windows' offsets, s.
        offsets_s: Vec<f64>,
    },
    /// Too few windows correlate and the profile-shape fallback is off or
    /// too weak.
    #[error(
        "only {used} windows correlate above {min_window:.2} (best {best:.3}), need {needed}; full-cast correlation {full_cast:.3}{fallback}"
    )]
    TooFewWindows {
        /// Windows used.
        used: usize,
        /// [`LagConfig::min_windows`].
        needed: usize,
        /// [`LagConfig::min_window_correlation`].
        min_window: f64,
        /// Best window correlation.
        best: f64,
        /// Full-cast correlation.
        full_cast: f64,
        /// Why the profile-shape fallback was not taken.
        fallback: String,
    },
}

/// Estimate the LADCP clock minus the CTD clock (see the module docs).
///
/// Times are seconds on each instrument's own clock (e.g. `UtcTime.0`),
/// strictly increasing; non-finite `w` or pressure values are missing
/// samples.
pub fn estimate_clock_offset(
    ladcp_time_s: &[f64],
    ladcp_w_m_s: &[f64],
    ctd_time_s: &[f64],
    ctd_pressure_dbar: &[f64],
    cfg: &LagConfig,
) -> Result<ClockOffset, LagError> {
    check_config(cfg)?;
    let (lt, lw) = valid_samples("ladcp", ladcp_time_s, ladcp_w_m_s)?;
    let (ct, mut cp) = valid_samples("ctd", ctd_time_s, ctd_pressure_dbar)?;
    let dt = cfg.grid_s;
    let spikes_removed = despike(&ct, &mut cp, cfg);

    // Uniform grids; the pair (ctd index i, ladcp index i + k) has offset
    // base + k dt.
    let (c0, l0) = (ct[0], lt[0]);
    let base = l0 - c0;
    let p = resample(&ct, &cp, dt, cfg.max_gap_s);
    let mut c_raw = vec![f64::NAN; p.len()];
    for i in 1..p.len().saturating_sub(1) {
        c_raw[i] = -(p[i + 1] - p[i - 1]) / (2.0 * dt);
    }
    let l_raw = resample(&lt, &lw, dt, cfg.max_gap_s);
    let half = (0.5 * cfg.smoothing_s / dt).round().max(1.0) as usize;
    let (c_low, l_low) = (running_mean(&c_raw, half), running_mean(&l_raw, half));
    let c_high: Vec<f64> = c_raw.iter().zip(&c_low).map(|(a, b)| a - b).collect();
    let l_high: Vec<f64> = l_raw.iter().zip(&l_low).map(|(a, b)| a - b).collect();

    let k_of = |offset_s: f64| (offset_s - base) / dt;
    let k_min = k_of(cfg.search_center_s - cfg.search_half_width_s).ceil() as i64;
    let k_max = k_of(cfg.search_center_s + cfg.search_half_width_s).floor() as i64;
    // Short casts: a 300 m cast lasts about 10 minutes, so the least overlap
    // is also capped at 60 % of the shorter record.
    let shorter_s = (ct[ct.len() - 1] - ct[0]).min(lt[lt.len() - 1] - lt[0]);
    let min_overlap_s = cfg.min_overlap_s.min(0.6 * shorter_s);
    let min_pairs = (min_overlap_s / dt).ceil() as usize;

    // Coarse: decimated profile shapes over the whole search range.
    let q = (cfg.coarse_step_s / dt).round().max(1.0) as usize;
    let dec = |x: &[f64]| x.iter().step_by(q).copied().collect::<Vec<f64>>();
    let (c_dec, l_dec) = (dec(&c_low), dec(&l_low));
    let (best, worst, most_overlap) = coarse_search(&c_dec, &l_dec, q, k_min, k_max, min_pairs);
    let Some((k_coarse, coarse_correlation)) = best else {
        return Err(LagError::TooLittleOverlap {
            overlap_s: most_overlap as f64 * dt,
            needed_s: min_overlap_s,
        });
    };
    // A sign error mirrors the profile (descent <-> ascent), which also
    // correlates positively at a wrong offset. So the unfiltered signals
    // are compared near both the best and the most negative coarse lag;
    // the stronger decides.
    let near = |k: i64| ((k - 2 * q as i64).max(k_min), (k + 2 * q as i64).min(k_max));
    let (lo, hi) = near(worst.0);
    let anti = (lo..=hi)
        .filter_map(|k| pearson(&c_raw, &l_raw, k, 0, c_raw.len()))
        .filter(|&(_, n)| n >= min_pairs)
        .fold(0.0_f64, |m, (r, _)| m.min(r));
    let (lo, hi) = near(k_coarse);
    let full = peak(&c_raw, &l_raw, lo, hi, 0, c_raw.len(), min_pairs);
    let full_r = full.as_ref().map_or(-1.0, |f| f.correlation);
    if -anti >= cfg.min_correlation && -anti > full_r {
        return Err(LagError::Anticorrelated { correlation: anti });
    }
    if coarse_correlation < cfg.min_correlation {
        return Err(LagError::LowCorrelation {
            stage: "coarse",
            correlation: coarse_correlation,
            needed: cfg.min_correlation,
        });
    }
    // Full cast: unfiltered signals at every step near the coarse peak.
    let full = full.ok_or(LagError::TooLittleOverlap {
        overlap_s: most_overlap as f64 * dt,
        needed_s: min_overlap_s,
    })?;
    if full.correlation < cfg.min_correlation {
        return Err(LagError::LowCorrelation {
            stage: "full cast",
            correlation: full.correlation,
            needed: cfg.min_correlation,
        });
    }
    let full_cast_offset_s = base + full.k * dt;

    // Windows over the overlap at the full-cast offset.
    let windows = offset_windows(&c_high, &l_high, full.k, c0, base, cfg);
    let mut used: Vec<f64> = windows
        .iter()
        .filter(|w| w.used)
        .map(|w| w.offset_s)
        .collect();
    used.sort_by(f64::total_cmp);
    let spread_s = match (used.first(), used.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let estimate = |method| LagEstimate {
        method,
        correlation: full.correlation,
        full_cast_offset_s,
        coarse_offset_s: base + k_coarse as f64 * dt,
        coarse_correlation,
        n_windows_used: used.len(),
        spread_s,
        overlap_s: full.pairs as f64 * dt,
        spikes_removed,
        windows: windows.clone(),
    };
    if used.len() >= cfg.min_windows {
        if spread_s > cfg.tolerance_s {
            return Err(LagError::WindowsDisagree {
                spread_s,
                tolerance_s: cfg.tolerance_s,
                offsets_s: used,
            });
        }
        let m = used.len();
        let offset_s = if m % 2 == 1 {
            used[m / 2]
        } else {
            0.5 * (used[m / 2 - 1] + used[m / 2])
        };
        return Ok(ClockOffset {
            offset_s,
            estimate: Some(estimate(LagMethod::Windows)),
        });
    }
    if cfg.allow_profile_shape && full.correlation >= cfg.min_profile_correlation {
        return Ok(ClockOffset {
            offset_s: full_cast_offset_s,
            estimate: Some(estimate(LagMethod::FullCast)),
        });
    }
    let fallback = if cfg.allow_profile_shape {
        format!(
            ", below {:.3} for the profile-shape fallback",
            cfg.min_profile_correlation
        )
    } else {
        ", profile-shape fallback disabled".to_string()
    };
    Err(LagError::TooFewWindows {
        used: used.len(),
        needed: cfg.min_windows,
        min_window: cfg.min_window_correlation,
        best: windows
            .iter()
            .map(|w| w.correlation)
            .fold(f64::NEG_INFINITY, f64::max)
            .max(-1.0),
        full_cast: full.correlation,
        fallback,
    })
}

/// The coarse search over decimated profile shapes (every `q`-th grid
/// step): the best lag (grid steps) and its correlation, the most negative
/// one, and the largest overlap seen (grid steps).
fn coarse_search(
    c_dec: &[f64],
    l_dec: &[f64],
    q: usize,
    k_min: i64,
    k_max: i64,
    min_pairs: usize,
) -> (Option<(i64, f64)>, (i64, f64), usize) {
    let (mut best, mut worst, mut most_overlap) = (None::<(i64, f64)>, (0, 0.0_f64), 0usize);
    for kd in k_min.div_euclid(q as i64)..=k_max.div_euclid(q as i64) {
        let Some((r, n)) = pearson(c_dec, l_dec, kd, 0, c_dec.len()) else {
            continue;
        };
        most_overlap = most_overlap.max(n * q);
        if n * q < min_pairs || !(k_min..=k_max).contains(&(kd * q as i64)) {
            continue;
        }
        if r < worst.1 {
            worst = (kd * q as i64, r);
        }
        if best.is_none_or(|(_, b)| r > b) {
            best = Some((kd * q as i64, r));
        }
    }
    (best, worst, most_overlap)
}

/// The windows over the overlap at the full-cast offset `full_k` (grid
/// steps from `base`): each window's correlation peak near it, and whether
/// it is used.
fn offset_windows(
    c_high: &[f64],
    l_high: &[f64],
    full_k: f64,
    c0: f64,
    base: f64,
    cfg: &LagConfig,
) -> Vec<LagWindow> {
    let dt = cfg.grid_s;
    let k_full = full_k.round() as i64;
    let i_start = (-k_full).max(0) as usize;
    let i_end = (c_high.len() as i64)
        .min(l_high.len() as i64 - k_full)
        .max(0) as usize;
    let ws = (cfg.window_search_s / dt).round().max(1.0) as i64;
    let n_win = cfg.n_windows;
    let mut windows = Vec::with_capacity(n_win);
    for w in 0..n_win {
        let a = i_start + (i_end - i_start) * w / n_win;
        let b = i_start + (i_end - i_start) * (w + 1) / n_win;
        let need = (b - a) / 2;
        let Some(pk) = peak(c_high, l_high, k_full - ws, k_full + ws, a, b, need.max(3)) else {
            continue;
        };
        windows.push(LagWindow {
            ctd_start_s: c0 + a as f64 * dt,
            ctd_end_s: c0 + b as f64 * dt,
            offset_s: base + pk.k * dt,
            correlation: pk.correlation,
            sigma_s: pk.sigma_steps * dt,
            used: pk.interior
                && pk.correlation >= cfg.min_window_correlation
                && pk.sigma_steps * dt <= cfg.max_window_sigma_s,
        });
    }
    windows
}

fn check_config(cfg: &LagConfig) -> Result<(), LagError> {
    let positive = [
        (cfg.grid_s, "grid_s must be positive"),
        (cfg.coarse_step_s, "coarse_step_s must be positive"),
        (cfg.smoothing_s, "smoothing_s must be positive"),
        (cfg.despike_window_s, "despike_window_s must be positive"),
        (
            cfg.spike_threshold_dbar,
            "spike_threshold_dbar must be positive",
        ),
        (cfg.max_gap_s, "max_gap_s must be positive"),
        (cfg.min_overlap_s, "min_overlap_s must be positive"),
        (cfg.window_search_s, "window_search_s must be positive"),
        (cfg.tolerance_s, "tolerance_s must be positive"),
        (
            cfg.max_window_sigma_s,
            "max_window_sigma_s must be positive",
        ),
    ];
    for (v, why) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(LagError::BadConfig(why));
        }
    }
    let range_ok = cfg.search_half_width_s.is_finite()
        && cfg.search_half_width_s >= 0.0
        && cfg.search_center_s.is_finite();
    if !range_ok {
        return Err(LagError::BadConfig("search range must be finite"));
    }
    if cfg.n_windows == 0 {
        return Err(LagError::BadConfig("n_windows must be at least 1"));
    }
    Ok(())
}

/// The finite samples, checking that the times are finite and increasing.
fn valid_samples(
    series: &'static str,
    t: &[f64],
    x: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), LagError> {
    let bad = |reason: String| LagError::BadInput { series, reason };
    if t.len() != x.len() {
        return Err(bad(format!("{} times but {} values", t.len(), x.len())));
    }
    let mut out = (Vec::with_capacity(t.len()), Vec::with_capacity(t.len()));
    for (i, (&ti, &xi)) in t.iter().zip(x).enumerate() {
        if !ti.is_finite() {
            return Err(bad(format!("time {i} is not finite")));
        }
        if i > 0 && ti <= t[i - 1] {
            return Err(bad(format!(
                "time {i} ({ti} s) is not after time {} ({} s)",
                i - 1,
                t[i - 1]
            )));
        }
        if xi.is_finite() {
            out.0.push(ti);
            out.1.push(xi);
        }
    }
    if out.0.len() < 3 {
        return Err(bad(format!("{} usable samples", out.0.len())));
    }
    Ok(out)
}

/// Replace scans further than the threshold from their local robust line:
/// within the window, the median of the scan-to-scan slopes detrends the
/// scans and the median of the detrended scans is the reference. (A plain
/// running median of a 1 m/s descent is pulled by a sample spacing per
/// spike in the window; the detrended median is not.)
fn despike(t: &[f64], p: &mut [f64], cfg: &LagConfig) -> usize {
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = steps.len() / 2;
    let step = *steps.select_nth_unstable_by(mid, f64::total_cmp).1;
    let half = ((0.5 * cfg.despike_window_s / step).floor() as usize).max(1);
    let orig = p.to_vec();
    let mut buf = Vec::with_capacity(2 * half + 1);
    let median = |buf: &mut Vec<f64>| {
        let m = buf.len() / 2;
        *buf.select_nth_unstable_by(m, f64::total_cmp).1
    };
    let mut n = 0;
    for i in 0..p.len() {
        let (a, b) = (i.saturating_sub(half), (i + half + 1).min(orig.len()));
        buf.clear();
        buf.extend((a..b - 1).map(|j| (orig[j + 1] - orig[j]) / (t[j + 1] - t[j])));
        let slope = median(&mut buf);
        buf.clear();
        buf.extend((a..b).map(|j| orig[j] - slope * (t[j] - t[i])));
        let reference = median(&mut buf);
        if (orig[i] - reference).abs() > cfg.spike_threshold_dbar {
            p[i] = reference;
            n += 1;
        }
    }
    n
}

/// Linear interpolation to the grid `t[0] + i dt`, not across gaps longer
/// than `max_gap_s` (NaN there).
fn resample(t: &[f64], x: &[f64], dt: f64, max_gap_s: f64) -> Vec<f64> {
    let (t0, t_end) = (t[0], t[t.len() - 1]);
    let n = ((t_end - t0) / dt).floor() as usize + 1;
    let mut out = vec![f64::NAN; n];
    let mut j = 0;
    for (i, o) in out.iter_mut().enumerate() {
        let g = t0 + i as f64 * dt;
        while j + 2 < t.len() && t[j + 1] <= g {
            j += 1;
        }
        let (ta, tb) = (t[j], t[j + 1]);
        if g < ta || g > tb {
            continue;
        }
        if g == ta {
            *o = x[j];
        } else if g == tb {
            *o = x[j + 1];
        } else if tb - ta <= max_gap_s {
            *o = x[j] + (g - ta) / (tb - ta) * (x[j + 1] - x[j]);
        }
    }
    out
}

/// Mean over `i - half ..= i + half` of the present samples; NaN where under
/// half of them are present or the sample itself is missing.
fn running_mean(x: &[f64], half: usize) -> Vec<f64> {
    let mut sum = vec![0.0; x.len() + 1];
    let mut count = vec![0usize; x.len() + 1];
    for (i, &v) in x.iter().enumerate() {
        sum[i + 1] = sum[i] + if v.is_nan() { 0.0 } else { v };
        count[i + 1] = count[i] + usize::from(!v.is_nan());
    }
    (0..x.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(x.len()));
            let n = count[b] - count[a];
            if x[i].is_nan() || 2 * n < b - a {
                f64::NAN
            } else {
                (sum[b] - sum[a]) / n as f64
            }
        })
        .collect()
}

/// Pearson correlation of `c[i]` with `l[i + k]` for `i` in `a..b` where
/// both are present, and the number of pairs; `None` without variance.
fn pearson(c: &[f64], l: &[f64], k: i64, a: usize, b: usize) -> Option<(f64, usize)> {
    let lo = (a as i64).max(-k).max(0) as usize;
    let hi = (b as i64)
        .min(l.len() as i64 - k)
        .min(c.len() as i64)
        .max(0) as usize;
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in lo..hi {
        let (x, y) = (c[i], l[(i as i64 + k) as usize]);
        if x.is_nan() || y.is_nan() {
            continue;
        }
        n += 1;
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let vx = sxx - sx * sx / nf;
    let vy = syy - sy * sy / nf;
    if vx <= 0.0 || vy <= 0.0 {
        return None;
    }
    Some(((sxy - sx * sy / nf) / (vx * vy).sqrt(), n))
}

/// A correlation peak: lag in grid steps (refined), value, pairs, and
/// whether it is inside the lag range.
struct Peak {
    k: f64,
    correlation: f64,
    /// Lag standard error in steps (infinite without curvature).
    sigma_steps: f64,
    pairs: usize,
    interior: bool,
}

/// The best lag in `lo..=hi` over `a..b` with at least `min_pairs` pairs,
/// refined by a parabola through it and its neighbours.
fn peak(
    c: &[f64],
    l: &[f64],
    lo: i64,
    hi: i64,
    a: usize,
    b: usize,
    min_pairs: usize,
) -> Option<Peak> {
    let r: Vec<Option<(f64, usize)>> = (lo..=hi)
        .map(|k| pearson(c, l, k, a, b).filter(|&(_, n)| n >= min_pairs))
        .collect();
    let (j, &(r0, pairs)) = r
        .iter()
        .enumerate()
        .filter_map(|(j, v)| v.as_ref().map(|v| (j, v)))
        .max_by(|x, y| x.1.0.total_cmp(&y.1.0))?;
    let side = |d: i64| {
        let idx = j as i64 + d;
        (idx >= 0)
            .then(|| r.get(idx as usize).copied().flatten())
            .flatten()
    };
    let (mut k, mut correlation, mut interior) = (lo as f64 + j as f64, r0, false);
    let mut sigma_steps = f64::INFINITY;
    if let (Some((rm, _)), Some((rp, _))) = (side(-1), side(1)) {
        interior = true;
        let denom = rm - 2.0 * r0 + rp;
        if denom < 0.0 && r0 > 0.0 {
            let kappa = -denom / r0;
            sigma_steps = ((1.0 - r0 * r0).max(0.0) / (r0 * r0 * pairs as f64 * kappa)).sqrt();
        }
        if denom < 0.0 {
            let delta = (0.5 * (rm - rp) / denom).clamp(-0.5, 0.5);
            k += delta;
            correlation = r0 - 0.25 * (rm - rp) * delta;
        }
    }
    Some(Peak {
        k,
        correlation,
        sigma_steps,
        pairs,
        interior,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// SplitMix64 with Box-Muller normals: a seeded, dependency-free source
    /// of test noise.
    pub(crate) struct TestRng(pub u64);

    impl TestRng {
        pub fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }

        pub fn normal(&mut self) -> f64 {
            let u = self.uniform().max(1e-300);
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * self.uniform()).cos()
        }
    }

    /// A synthetic cast from kinematics: the package depth `z(t)` (m, down)
    /// is the integral of a winch speed (soak at 10 m for 120 s, 30 s ramps
    /// to 1 m/s, down to 500 m, 60 s at the bottom, up at 1 m/s to 10 m)
    /// plus ship heave `A(t) cos(2 pi t / 8 s + phi(t))` with slowly varying
    /// amplitude and phase (wave groups: a narrow-band process, as real
    /// heave is, rather than one sinusoid).
    struct Cast {
        ctd_t: Vec<f64>,
        ctd_p: Vec<f64>,
        ladcp_t: Vec<f64>,
        ladcp_w: Vec<f64>,
        spikes: usize,
    }

    struct Sea {
        heave_m_s: f64,
        offset_s: f64,
        drift_s_per_s: f64,
        ctd_hz: f64,
        seed: u64,
    }

    fn winch_m_s(t: f64) -> f64 {
        let ramp = |t0: f64| ((t - t0) / 30.0).clamp(0.0, 1.0);
        // Down: ramps 120-150 s and 610-640 s (10 + 15 + 460 + 15 = 500 m).
        // Up: ramps 700-730 s and 1190-1220 s.
        ramp(120.0) - ramp(610.0) - ramp(700.0) + ramp(1190.0)
    }

    fn synthetic(sea: &Sea) -> Cast {
        let mut rng = TestRng(sea.seed);
        let ph: Vec<f64> = (0..4)
            .map(|_| std::f64::consts::TAU * rng.uniform())
            .collect();
        let tau = std::f64::consts::TAU;
        let heave = |t: f64| {
            let amp = sea.heave_m_s * (1.0 + 0.3 * (tau * t / 97.0 + ph[3]).sin());
            let phi = 1.5 * (tau * t / 157.0 + ph[0]).sin()
                + 1.0 * (tau * t / 61.0 + ph[1]).sin()
                + 0.7 * (tau * t / 293.0 + ph[2]).sin();
            amp * (tau * t / 8.0 + phi).cos()
        };
        // Depth on a 0.01 s grid from -300 s to 1700 s (midpoint rule).
        let (t_first, h) = (-300.0, 0.01);
        let n = (2000.0 / h) as usize + 1;
        let mut z = vec![10.0; n];
        for i in 1..n {
            let tm = t_first + (i as f64 - 0.5) * h;
            z[i] = z[i - 1] + h * (winch_m_s(tm) + heave(tm));
        }
        let depth = |t: f64| {
            let x = (t - t_first) / h;
            let i = (x.floor() as usize).min(n - 2);
            z[i] + (x - i as f64) * (z[i + 1] - z[i])
        };
        // CTD (its clock is true time) at `ctd_hz`, 0-1400 s: 0.005 dbar
        // noise, 3 % of scans and 800-820 s lost, 15 spikes of 10-60 dbar.
        let (mut ctd_t, mut ctd_p) = (Vec::new(), Vec::new());
        let mut spikes = 0;
        let n_scans = (1400.0 * sea.ctd_hz) as usize;
        for i in 0..n_scans {
            let t = i as f64 / sea.ctd_hz;
            if rng.uniform() < 0.03 || (800.0..820.0).contains(&t) {
                continue;
            }
            let mut p = depth(t) + 0.005 * rng.normal();
            if rng.uniform() < 15.0 / n_scans as f64 {
                p += (10.0 + 50.0 * rng.uniform()) * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                spikes += 1;
            }
            ctd_t.push(t);
            ctd_p.push(p);
        }
        // LADCP: ensembles every 1.3 +- 0.05 s from -200 s to 1500 s; w is
        // the package velocity (up) over the ensemble plus 2 cm/s noise;
        // stamped on its clock = true time + offset + drift * true time.
        let (mut ladcp_t, mut ladcp_w) = (Vec::new(), Vec::new());
        let mut t = -200.0;
        while t < 1500.0 {
            let w = -(depth(t + 0.65) - depth(t - 0.65)) / 1.3 + 0.02 * rng.normal();
            ladcp_t.push(t + sea.offset_s + sea.drift_s_per_s * t);
            ladcp_w.push(w);
            t += 1.3 + 0.1 * (rng.uniform() - 0.5);
        }
        Cast {
            ctd_t,
            ctd_p,
            ladcp_t,
            ladcp_w,
            spikes,
        }
    }

    fn run(sea: &Sea, cfg: &LagConfig) -> Result<ClockOffset, LagError> {
        let c = synthetic(sea);
        estimate_clock_offset(&c.ladcp_t, &c.ladcp_w, &c.ctd_t, &c.ctd_p, cfg)
    }

    const ROUGH: Sea = Sea {
        heave_m_s: 0.3,
        offset_s: 37.4,
        drift_s_per_s: 0.0,
        ctd_hz: 1.0,
        seed: 7,
    };

    #[test]
    fn heave_recovers_known_offset_despite_spikes_and_gaps() {
        for seed in [7, 8, 9] {
            let sea = Sea { seed, ..ROUGH };
            let cast = synthetic(&sea);
            let got = estimate_clock_offset(
                &cast.ladcp_t,
                &cast.ladcp_w,
                &cast.ctd_t,
                &cast.ctd_p,
                &LagConfig::default(),
            )
            .unwrap();
            let e = got.estimate.as_ref().unwrap();
            // 0.5 s: well within one 1.3 s ensemble (the brief's bound).
            assert!((got.offset_s - 37.4).abs() < 0.5, "seed {seed}: {got:?}");
            assert_eq!(e.method, LagMethod::Windows);
            assert!(e.n_windows_used >= 3 && e.spread_s <= 1.0, "{e:?}");
            assert!(e.correlation > 0.9, "{e:?}");
            // Every injected spike (10-60 dbar) is replaced, nothing else.
            assert_eq!(e.spikes_removed, cast.spikes);
            assert!(cast.spikes > 5);
        }
    }

    #[test]
    fn hours_scale_offset_is_found_by_the_coarse_search() {
        let sea = Sea {
            offset_s: -2735.2,
            ..ROUGH
        };
        let got = run(&sea, &LagConfig::default()).unwrap();
        assert!((got.offset_s + 2735.2).abs() < 0.5, "{got:?}");
    }

    /// No heave: only the three windows holding the winch's speed changes
    /// (start, bottom stop, end) correlate; the two in steady descent and
    /// ascent hold noise alone and are not used.
    #[test]
    fn calm_sea_uses_the_winch_profile() {
        let sea = Sea {
            heave_m_s: 0.0,
            ..ROUGH
        };
        let got = run(&sea, &LagConfig::default()).unwrap();
        let e = got.estimate.as_ref().unwrap();
        assert_eq!(e.method, LagMethod::Windows, "{e:?}");
        assert_eq!(e.n_windows_used, 3, "{e:?}");
        // 0.5 s, as with heave: the 30 s ramps are sharp enough at 2 cm/s noise.
        assert!((got.offset_s - 37.4).abs() < 0.5, "{got:?}");
        // Asking for four windows: the full-cast fallback, or a clear error.
        let four = LagConfig {
            min_windows: 4,
            ..LagConfig::default()
        };
        let got = run(&sea, &four).unwrap();
        assert_eq!(got.estimate.as_ref().unwrap().method, LagMethod::FullCast);
        assert!((got.offset_s - 37.4).abs() < 0.5, "{got:?}");
        let strict = LagConfig {
            allow_profile_shape: false,
            ..four
        };
        let e = run(&sea, &strict).unwrap_err();
        assert!(
            matches!(
                e,
                LagError::TooFewWindows {
                    used: 3,
                    needed: 4,
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string().contains("profile-shape fallback disabled"),
            "{e}"
        );
    }

    #[test]
    fn ctd_at_24_hz_gives_the_same_offset() {
        let sea = Sea {
            ctd_hz: 24.0,
            ..ROUGH
        };
        let got = run(&sea, &LagConfig::default()).unwrap();
        assert!((got.offset_s - 37.4).abs() < 0.5, "{got:?}");
    }

    /// A clock running 4 s fast over the 1400 s cast: windows whose centres
    /// are about 1100 s apart see offsets about 3 s apart.
    #[test]
    fn drifting_clock_makes_windows_disagree() {
        let sea = Sea {
            drift_s_per_s: 4.0 / 1400.0,
            ..ROUGH
        };
        match run(&sea, &LagConfig::default()) {
            Err(LagError::WindowsDisagree { spread_s, .. }) => {
                assert!((2.0..4.5).contains(&spread_s), "{spread_s}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn failures_say_why() {
        let cast = synthetic(&ROUGH);
        let cfg = LagConfig::default();
        // The LADCP recorded another cast: 20000 s away, outside +-3600 s.
        let far: Vec<f64> = cast.ladcp_t.iter().map(|t| t + 20_000.0).collect();
        let e =
            estimate_clock_offset(&far, &cast.ladcp_w, &cast.ctd_t, &cast.ctd_p, &cfg).unwrap_err();
        assert!(
            matches!(e, LagError::TooLittleOverlap { overlap_s, .. } if overlap_s == 0.0),
            "{e}"
        );
        // w given as the water velocity relative to the package (sign flipped).
        let flipped: Vec<f64> = cast.ladcp_w.iter().map(|w| -w).collect();
        let e = estimate_clock_offset(&cast.ladcp_t, &flipped, &cast.ctd_t, &cast.ctd_p, &cfg)
            .unwrap_err();
        assert!(
            matches!(e, LagError::Anticorrelated { correlation } if correlation < -0.9),
            "{e}"
        );
        // w unrelated to the package: noise. Its 60 s running mean can match
        // the profile shape by chance (r = 0.64 here), the raw signals not.
        let mut rng = TestRng(3);
        let noise: Vec<f64> = cast.ladcp_w.iter().map(|_| rng.normal()).collect();
        let e = estimate_clock_offset(&cast.ladcp_t, &noise, &cast.ctd_t, &cast.ctd_p, &cfg)
            .unwrap_err();
        assert!(
            matches!(e, LagError::LowCorrelation { correlation, .. } if correlation < 0.2),
            "{e}"
        );
        // Times out of order are named.
        let mut t = cast.ctd_t.clone();
        t.swap(10, 11);
        let e =
            estimate_clock_offset(&cast.ladcp_t, &cast.ladcp_w, &t, &cast.ctd_p, &cfg).unwrap_err();
        assert!(e.to_string().starts_with("ctd: time 11 "), "{e}");
        let bad = LagConfig {
            grid_s: 0.0,
            ..LagConfig::default()
        };
        let e = estimate_clock_offset(&cast.ladcp_t, &cast.ladcp_w, &cast.ctd_t, &cast.ctd_p, &bad);
        assert_eq!(e, Err(LagError::BadConfig("grid_s must be positive")));
        let fixed = ClockOffset::configured(12.5);
        assert!(fixed.offset_s == 12.5 && fixed.estimate.is_none());
    }
}

#[cfg(test)]
mod real_cast {
    use super::*;

    fn data(path: &str) -> Vec<u8> {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/casts/");
        std::fs::read(format!("{dir}{path}")).unwrap()
    }

    /// Per ensemble of a down-looking beam-coordinate head: time, package w
    /// (up) and the LADCP's own pressure. RDI beam velocities are positive
    /// towards the transducer, so the water relative to a level
    /// down-looking head moves up at `(b1 + b2 + b3 + b4) / (4 cos(beam
    /// angle))`; the package moves at minus that. Mean over bins 2-6 with
    /// all four beams good.
    fn ladcp_series(bytes: &[u8]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let decoded = ladcp_rdi::decode(bytes);
        let (mut t, mut w, mut p) = (Vec::new(), Vec::new(), Vec::new());
        for e in &decoded.ensembles {
            let (Some(ts), Some(angle)) = (e.unix_seconds(), e.fixed.beam_angle_deg()) else {
                continue;
            };
            let (mut sum, mut n) = (0.0, 0);
            for cell in 1..6.min(usize::from(e.fixed.n_cells)) {
                let beams: Option<Vec<f64>> = (0..4).map(|b| e.velocity_m_s(cell, b)).collect();
                if let Some(b) = beams {
                    sum += b.iter().sum::<f64>() / (4.0 * angle.to_radians().cos());
                    n += 1;
                }
            }
            t.push(ts);
            w.push(if n > 0 { -sum / f64::from(n) } else { f64::NAN });
            p.push(e.pressure_dbar().unwrap_or(f64::NAN));
        }
        (t, w, p)
    }

    /// An independent clock offset from the LADCP's own pressure sensor:
    /// the offset (0.05 s steps) minimising the RMS of LADCP pressure minus
    /// CTD pressure (interpolated) after removing the mean difference (the
    /// sensors' zero offsets and vertical separation), over samples deeper
    /// than 20 dbar. At 1 m/s a 1 s error is a 1 dbar misfit, so the
    /// minimum is sharp.
    fn offset_from_pressure(lt: &[f64], lp: &[f64], ct: &[f64], cp: &[f64]) -> f64 {
        let interp = |x: f64| {
            let k = ct.partition_point(|&v| v < x);
            (k > 0 && k < ct.len())
                .then(|| cp[k - 1] + (x - ct[k - 1]) / (ct[k] - ct[k - 1]) * (cp[k] - cp[k - 1]))
        };
        let misfit = |tau: f64| {
            let d: Vec<f64> = lt
                .iter()
                .zip(lp)
                .filter(|(_, p)| **p > 20.0)
                .filter_map(|(t, p)| interp(t - tau).map(|c| p - c))
                .collect();
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64
        };
        (-1200..=1200)
            .map(|i| f64::from(i) * 0.05)
            .min_by(|a, b| misfit(*a).total_cmp(&misfit(*b)))
            .unwrap()
    }

    /// The estimate, the pressure-sensor reference (if the LADCP has a
    /// working pressure sensor) and the median ensemble interval.
    fn check(down: &str, ctd_file: &str) -> (f64, Option<f64>, LagEstimate, f64) {
        let (lt, lw, lp) = ladcp_series(&data(down));
        let ctd = ladcp_io::ctd::read_ctd(&data(ctd_file), ctd_file).unwrap();
        let ct: Vec<f64> = ctd.time.iter().map(|t| t.0).collect();
        let got = estimate_clock_offset(&lt, &lw, &ct, &ctd.pressure_dbar, &LagConfig::default())
            .unwrap();
        let has_sensor = lp.iter().any(|p| *p > 20.0);
        let reference = has_sensor.then(|| offset_from_pressure(&lt, &lp, &ct, &ctd.pressure_dbar));
        let mut steps: Vec<f64> = lt.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        (
            got.offset_s,
            reference,
            got.estimate.unwrap(),
            steps[steps.len() / 2],
        )
    }

    /// AB1705 004: the offset from w against -dp/dt agrees with the one
    /// from the LADCP's own (noisy, +-5 dbar) pressure sensor within one
    /// (median) ensemble interval (1.27 s). They differ by 0.87 s, more than the
    /// pressure fit's scatter (about 0.1 s): the sensor's reading lags the
    /// velocity pings (its response or its sampling within the ensemble),
    /// which the velocity method does not see. TEST_CAST 004's LADCP has no
    /// pressure sensor (zeros); there the five windows' agreement is the
    /// check.
    #[test]
    fn real_casts_offset_agrees_with_the_ladcp_pressure_sensor() {
        let (offset_s, reference_s, e, ensemble_s) = check(
            "AB1705_004/AB1705_004_01m.000",
            "AB1705_004/AB1705_time_004.cnv",
        );
        let reference_s = reference_s.unwrap();
        assert!(
            (offset_s - reference_s).abs() < ensemble_s,
            "{offset_s} vs {reference_s}"
        );
        assert!(
            e.correlation > 0.99 && e.n_windows_used == 5 && e.spread_s < 0.3,
            "{e:?}"
        );
        let (offset_s, reference_s, e, _) = check(
            "TEST_CAST_004/TEST_CAST_004_01m.000",
            "TEST_CAST_004/TEST_CAST_time_004.cnv",
        );
        assert!(reference_s.is_none());
        assert!(offset_s.abs() < 5.0, "{offset_s}");
        assert!(
            e.correlation > 0.98 && e.n_windows_used == 5 && e.spread_s < 0.3,
            "{e:?}"
        );
    }
}
