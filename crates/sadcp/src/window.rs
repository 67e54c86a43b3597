//! The SADCP averages that go with a cast: start and end windows, position check.

use std::collections::BTreeMap;

use ladcp_units::geo::great_circle_distance_km as distance_km;

use crate::{SadcpData, SadcpProfile, UtcTime};

/// How [`select_cast`] picks and checks SADCP profiles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowOptions {
    /// Length of the start and the end window, minutes (default 20).
    pub window_minutes: f64,
    /// Distance between cast and ship positions past which a
    /// [`PositionWarning`] is given, km (default 5).
    pub max_distance_km: f64,
}

impl Default for WindowOptions {
    fn default() -> Self {
        Self {
            window_minutes: 20.0,
            max_distance_km: 5.0,
        }
    }
}

/// One depth cell of a window average.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowCell {
    /// Depth, m, positive down.
    pub depth_m: f64,
    /// Mean eastward velocity over the window's profiles, m/s.
    pub u_m_s: f64,
    /// Mean northward velocity, m/s.
    pub v_m_s: f64,
    /// Sample standard deviation (n - 1) of `u` across profiles, m/s; NaN when `n < 2`.
    pub u_std_m_s: f64,
    /// Sample standard deviation of `v`, m/s; NaN when `n < 2`.
    pub v_std_m_s: f64,
    /// Number of profiles with a good value in this cell.
    pub n: usize,
}

/// SADCP profiles of one window averaged per depth cell.
///
/// Also the plain reference profile for an optional SADCP constraint in the
/// inversion (`depth_m`, `u_m_s`, `v_m_s`, spread and count per cell).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SadcpWindow {
    /// Start of the window.
    pub from: UtcTime,
    /// End of the window.
    pub to: UtcTime,
    /// Profiles whose averaging interval overlaps the window.
    pub n_profiles: usize,
    /// Of those, profiles without any good cell.
    pub n_empty_profiles: usize,
    /// The averaged cells, in increasing depth.
    pub cells: Vec<WindowCell>,
}

/// The ship was farther from the cast than [`WindowOptions::max_distance_km`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionWarning {
    /// Largest distance of a selected SADCP profile from the cast, km.
    pub distance_km: f64,
    /// The limit it exceeds, km.
    pub limit_km: f64,
    /// Time of that profile.
    pub time: UtcTime,
}

/// The SADCP of one cast: start and end windows and the position check.
#[derive(Clone, Debug, PartialEq)]
pub struct CastSadcp {
    /// Average of the first `window_minutes` of the cast (for the down cast).
    pub start: SadcpWindow,
    /// Average of the last `window_minutes` of the cast (for the up cast).
    pub end: SadcpWindow,
    /// Largest distance of a selected profile from the cast, km; NaN when
    /// no selected profile has a position.
    pub max_distance_km: f64,
    /// Selected profiles without a position (left out of the check).
    pub n_unpositioned: usize,
    /// Set when `max_distance_km` exceeds the limit.
    pub position_warning: Option<PositionWarning>,
}

/// Why no SADCP could be selected for a cast.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SelectError {
    /// The cast's end is before its start, or a time is not finite.
    #[error("cast from {start} to {end} is not a time interval")]
    BadCast {
        /// Cast start.
        start: UtcTime,
        /// Cast end.
        end: UtcTime,
    },
    /// The window length is not a positive number of minutes.
    #[error("window of {0} minutes is not positive")]
    BadWindow(f64),
    /// The SADCP data hold no profile.
    #[error("the SADCP data hold no profile")]
    NoData,
    /// The cast does not overlap the SADCP record at all.
    #[error(
        "cast from {cast_start} to {cast_end} lies outside the SADCP time span \
         {sadcp_start} to {sadcp_end}"
    )]
    OutsideTimeSpan {
        /// Cast start.
        cast_start: UtcTime,
        /// Cast end.
        cast_end: UtcTime,
        /// Start of the first SADCP averaging interval.
        sadcp_start: UtcTime,
        /// End of the last SADCP averaging interval.
        sadcp_end: UtcTime,
    },
    /// Inside the SADCP record, but neither window holds a profile (a gap).
    #[error(
        "no SADCP profile in the first or last {minutes} minutes of the cast from \
         {cast_start} to {cast_end}"
    )]
    NoProfilesInWindows {
        /// Cast start.
        cast_start: UtcTime,
        /// Cast end.
        cast_end: UtcTime,
        /// Window length, minutes.
        minutes: f64,
    },
}

/// Select and average the SADCP of a cast.
///
/// The start window is `[start, min(start + N, end)]`, the end window
/// `[max(end - N, start), end]`, `N` = `window_minutes`; a profile belongs
/// to a window when its averaging interval `(time - duration/2, time +
/// duration/2)` overlaps it by more than zero length. One empty window is
/// returned as such (the comparison then uses the other); both empty is
/// [`SelectError::NoProfilesInWindows`], and a cast that does not overlap
/// the SADCP record at all is [`SelectError::OutsideTimeSpan`].
///
/// Positions: the largest great-circle distance between (`cast_lat_deg`,
/// `cast_lon_deg`) and a selected profile's position.
pub fn select_cast(
    data: &SadcpData,
    start: UtcTime,
    end: UtcTime,
    cast_lat_deg: f64,
    cast_lon_deg: f64,
    options: &WindowOptions,
) -> Result<CastSadcp, SelectError> {
    if !(start.0.is_finite() && end.0.is_finite() && end >= start) {
        return Err(SelectError::BadCast { start, end });
    }
    let minutes = options.window_minutes;
    if !(minutes.is_finite() && minutes > 0.0) {
        return Err(SelectError::BadWindow(minutes));
    }
    let (Some(first), Some(last)) = (data.profiles.first(), data.profiles.last()) else {
        return Err(SelectError::NoData);
    };
    let (sadcp_start, sadcp_end) = (interval(first).0, interval(last).1);
    if end < sadcp_start || start > sadcp_end {
        return Err(SelectError::OutsideTimeSpan {
            cast_start: start,
            cast_end: end,
            sadcp_start,
            sadcp_end,
        });
    }
    let n_s = 60.0 * minutes;
    let start_window = (start, UtcTime(end.0.min(start.0 + n_s)));
    let end_window = (UtcTime(start.0.max(end.0 - n_s)), end);
    let in_window = |p: &&SadcpProfile, (from, to): (UtcTime, UtcTime)| {
        let (lo, hi) = interval(p);
        lo < to && hi > from
    };
    let pick =
        |w| -> Vec<&SadcpProfile> { data.profiles.iter().filter(|p| in_window(p, w)).collect() };
    let (first_profiles, last_profiles) = (pick(start_window), pick(end_window));
    if first_profiles.is_empty() && last_profiles.is_empty() {
        return Err(SelectError::NoProfilesInWindows {
            cast_start: start,
            cast_end: end,
            minutes,
        });
    }

    let mut farthest: Option<(f64, UtcTime)> = None;
    let mut n_unpositioned = 0;
    for p in first_profiles.iter().chain(&last_profiles) {
        let d = distance_km(cast_lat_deg, cast_lon_deg, p.lat_deg, p.lon_deg);
        if !d.is_finite() {
            n_unpositioned += 1;
        } else if farthest.is_none_or(|(f, _)| d > f) {
            farthest = Some((d, p.time));
        }
    }
    let position_warning =
        farthest
            .filter(|(d, _)| *d > options.max_distance_km)
            .map(|(distance_km, time)| PositionWarning {
                distance_km,
                limit_km: options.max_distance_km,
                time,
            });
    Ok(CastSadcp {
        start: average(&first_profiles, start_window),
        end: average(&last_profiles, end_window),
        max_distance_km: farthest.map_or(f64::NAN, |(d, _)| d),
        n_unpositioned,
        position_warning,
    })
}

/// The averaging interval `(start, end)` of a profile.
fn interval(p: &SadcpProfile) -> (UtcTime, UtcTime) {
    (p.time - 0.5 * p.duration_s, p.time + 0.5 * p.duration_s)
}

/// Running mean and sum of squared deviations (Welford) of `u` and `v`.
#[derive(Default)]
struct Accumulator {
    depth_m: f64,
    n: usize,
    mean: [f64; 2],
    m2: [f64; 2],
}

fn average(profiles: &[&SadcpProfile], (from, to): (UtcTime, UtcTime)) -> SadcpWindow {
    let mut cells: BTreeMap<i64, Accumulator> = BTreeMap::new();
    for c in profiles.iter().flat_map(|p| &p.cells) {
        let acc = cells
            .entry((c.depth_m * 100.0).round() as i64)
            .or_insert_with(|| Accumulator {
                depth_m: c.depth_m,
                ..Accumulator::default()
            });
        acc.n += 1;
        for (i, x) in [c.u_m_s, c.v_m_s].into_iter().enumerate() {
            let delta = x - acc.mean[i];
            acc.mean[i] += delta / acc.n as f64;
            acc.m2[i] += delta * (x - acc.mean[i]);
        }
    }
    let std = |m2: f64, n: usize| {
        if n < 2 {
            f64::NAN
        } else {
            (m2 / (n - 1) as f64).sqrt()
        }
    };
    SadcpWindow {
        from,
        to,
        n_profiles: profiles.len(),
        n_empty_profiles: profiles.iter().filter(|p| p.cells.is_empty()).count(),
        cells: cells
            .into_values()
            .map(|a| WindowCell {
                depth_m: a.depth_m,
                u_m_s: a.mean[0],
                v_m_s: a.mean[1],
                u_std_m_s: std(a.m2[0], a.n),
                v_std_m_s: std(a.m2[1], a.n),
                n: a.n,
            })
            .collect(),
    }
}
