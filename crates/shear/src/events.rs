//! The cast log: what [`crate::process_cast`] did, as typed events
//! ([`LogEvent`]), and their rendering to text. This module is the one place
//! a log line is worded: the driver writes `event.to_string()`, one line
//! each.

use std::fmt;

use ladcp_units::UtcTime;

use crate::cast::Looking;
use crate::edit::EditCounts;
use crate::invert::{InversionDiagnostics, Referencing};
use crate::lag::{LagError, LagMethod};
use crate::process::BarotropicReferences;

/// One step of a cast's processing and its diagnostics, in the order
/// [`crate::process_cast`] takes them.
#[derive(Debug, Clone, PartialEq)]
pub enum LogEvent {
    /// A head's ensembles converted (step 1).
    Head {
        /// The head.
        looking: Looking,
        /// Ensembles with a valid time and velocities.
        n_ensembles: usize,
        /// Beam angle from the vertical, degrees.
        beam_angle_deg: f64,
        /// Depth cell length, metres.
        cell_m: f64,
        /// Median ensemble interval, seconds.
        ensemble_interval_s: Option<f64>,
    },
    /// A head's instrument added a heading bias (RDI's `EB`) to its stored
    /// headings; it was removed (step 1), so the declination is applied
    /// once ([`crate::ProcessingConfig::remove_heading_bias`]).
    HeadingBiasRemoved {
        /// The head.
        looking: Looking,
        /// The bias removed, degrees clockwise.
        bias_deg: f64,
    },
    /// The configured clock offset, LADCP minus CTD, was used (step 2).
    ClockConfigured {
        /// Seconds.
        offset_s: f64,
    },
    /// The clock offset was estimated from the package's `w` against the
    /// CTD pressure (step 2).
    ClockEstimated {
        /// LADCP minus CTD, seconds.
        offset_s: f64,
        /// Which signal decided.
        method: LagMethod,
        /// Full-cast correlation at the peak.
        correlation: f64,
        /// Windows used.
        n_windows_used: usize,
        /// Maximum minus minimum offset of the used windows, seconds.
        spread_s: f64,
    },
    /// Without a CTD the LADCP clock is taken as true (step 2).
    NoCtdClock,
    /// The uplooker's own clock offset, estimated (step 2).
    UpClockEstimated {
        /// LADCP minus CTD, seconds.
        offset_s: f64,
    },
    /// The uplooker's clock offset could not be estimated: the
    /// downlooker's is used (step 2).
    UpClockNotEstimated {
        /// Why.
        error: LagError,
    },
    /// The CTD's per-scan positions serve as navigation.
    NavigationFromCtd,
    /// Without a CTD: depth from the integrated package `w` (step 3).
    DepthFromW {
        /// The end drift removed, metres.
        end_drift_m: f64,
    },
    /// The cast's ensembles (step 5).
    Span {
        /// First ensemble (CTD clock).
        start: UtcTime,
        /// Last ensemble.
        end: UtcTime,
        /// Ensembles in the cast.
        n_ensembles: usize,
        /// Those with a matched uplooker ensemble.
        n_with_up: usize,
    },
    /// The ship displacement over the cast from navigation (step 6).
    ShipDisplacement {
        /// Metres east.
        east_m: f64,
        /// Metres north.
        north_m: f64,
        /// Fixes used.
        n_fixes: usize,
    },
    /// Navigation was present but not usable over the cast (step 6).
    NavigationUnusable {
        /// The navigation error, in words (the reader's error type is
        /// neither `Clone` nor `PartialEq`).
        reason: String,
    },
    /// The declination applied (step 7).
    Declination {
        /// Degrees east.
        declination_deg: f64,
    },
    /// The uplooker was put on the downlooker's compass (step 5).
    UpOnDownCompass {
        /// Circular mean of the uplooker's minus the downlooker's heading
        /// (the mounting), degrees.
        mean_deg: f64,
        /// RMS of the ping-by-ping difference about it, degrees.
        rms_deg: f64,
        /// Uplooker pings used.
        n_pings: usize,
        /// Whether the uplooker was put on the downlooker's compass (false:
        /// mounted alike, each head kept its own compass).
        applied: bool,
    },
    /// The compass offset between the heads, estimated, and removed from
    /// the uplooker's velocities where it stands out of its noise (step 5).
    UpDownOffset(crate::UpDownOffset),
    /// The editing outcome (step 7).
    Editing(EditCounts),
    /// The inversion's diagnostics (step 7).
    Inversion(Box<InversionDiagnostics>),
    /// The residual of each constraint and the barotropic velocity from
    /// each reference (step 7).
    Constraints {
        /// The final inversion's diagnostics.
        diagnostics: Box<InversionDiagnostics>,
        /// The barotropic velocity from each reference.
        barotropic: BarotropicReferences,
    },
    /// Something the user should know about the cast.
    Warning(CastWarning),
}

/// A processing warning of a cast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CastWarning {
    /// Neither navigation nor bottom track referenced the profile.
    RelativeOnly,
}

impl LogEvent {
    /// The warning this event is, if any.
    pub fn warning(&self) -> Option<CastWarning> {
        match self {
            LogEvent::Warning(w) => Some(*w),
            _ => None,
        }
    }
}

impl fmt::Display for CastWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CastWarning::RelativeOnly => {
                f.write_str("neither navigation nor bottom track: relative profile only")
            }
        }
    }
}

impl fmt::Display for LogEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LogEvent::Head {
                looking: Looking::Down,
                n_ensembles,
                beam_angle_deg,
                cell_m,
                ensemble_interval_s,
            } => write!(
                f,
                "downlooker: {n_ensembles} ensembles, beam angle {beam_angle_deg} deg, cell {cell_m} m, ensemble interval {:.2} s",
                ensemble_interval_s.unwrap_or(f64::NAN)
            ),
            LogEvent::Head {
                looking: Looking::Up,
                n_ensembles,
                cell_m,
                ..
            } => write!(f, "uplooker: {n_ensembles} ensembles, cell {cell_m} m"),
            LogEvent::HeadingBiasRemoved { looking, bias_deg } => write!(
                f,
                "{}: the instrument's heading bias (EB) of {bias_deg} deg removed from its headings and earth velocities; the declination is applied instead",
                match looking {
                    Looking::Down => "downlooker",
                    Looking::Up => "uplooker",
                }
            ),
            LogEvent::ClockConfigured { offset_s } => {
                write!(f, "clock offset configured: {offset_s} s")
            }
            LogEvent::ClockEstimated {
                offset_s,
                method,
                correlation,
                n_windows_used,
                spread_s,
            } => {
                let how = match method {
                    LagMethod::Windows => "the median of the windows",
                    LagMethod::FullCast => "the full-cast correlation",
                };
                write!(
                    f,
                    "clock offset {offset_s:.2} s (from {how}, correlation {correlation:.3}, {n_windows_used} windows used, spread {spread_s:.2} s)"
                )
            }
            LogEvent::NoCtdClock => f.write_str("no CTD: LADCP clock taken as true"),
            LogEvent::UpClockEstimated { offset_s } => {
                write!(f, "uplooker clock offset {offset_s:.2} s")
            }
            LogEvent::UpClockNotEstimated { error } => write!(
                f,
                "uplooker clock offset not estimated ({error}): the downlooker's used"
            ),
            LogEvent::NavigationFromCtd => f.write_str("navigation: the CTD's per-scan positions"),
            LogEvent::DepthFromW { end_drift_m } => write!(
                f,
                "no CTD: depth from integrated w, end drift {end_drift_m:.1} m removed"
            ),
            LogEvent::Span {
                start,
                end,
                n_ensembles,
                n_with_up,
            } => write!(
                f,
                "cast {start} to {end}: {n_ensembles} ensembles, {n_with_up} with an uplooker ensemble"
            ),
            LogEvent::ShipDisplacement {
                east_m,
                north_m,
                n_fixes,
            } => write!(
                f,
                "ship displacement {east_m:.0} m east, {north_m:.0} m north ({n_fixes} fixes)"
            ),
            LogEvent::NavigationUnusable { reason } => write!(
                f,
                "navigation not usable ({reason}): referencing without it"
            ),
            LogEvent::Declination { declination_deg } => {
                write!(f, "declination {declination_deg:.2} deg")
            }
            LogEvent::UpOnDownCompass {
                mean_deg,
                rms_deg,
                n_pings,
                applied: true,
            } => write!(
                f,
                "uplooker on the downlooker's compass: mean heading difference up - down {mean_deg:.2} deg (mounting), ping-by-ping deviation from it rms {rms_deg:.2} deg, {n_pings} pings"
            ),
            LogEvent::UpOnDownCompass {
                mean_deg,
                rms_deg,
                n_pings,
                applied: false,
            } => write!(
                f,
                "heads mounted alike (mean heading difference up - down {mean_deg:.2} deg, rms {rms_deg:.2} deg, {n_pings} pings): each on its own compass"
            ),
            LogEvent::UpDownOffset(o) if o.removed => write!(
                f,
                "uplooker compass offset {:.2} +- {:.2} deg removed",
                o.offset_deg, o.sigma_deg
            ),
            LogEvent::UpDownOffset(o) => write!(
                f,
                "uplooker compass offset {:.2} +- {:.2} deg kept: within its noise (up_down_offset_min_sigmas)",
                o.offset_deg, o.sigma_deg
            ),
            LogEvent::Editing(c) => write!(f, "editing: {c}"),
            LogEvent::Inversion(d) => write!(f, "inversion: {d}"),
            LogEvent::Constraints {
                diagnostics,
                barotropic,
            } => constraints(f, diagnostics, barotropic),
            LogEvent::Warning(w) => write!(f, "WARNING: {w}"),
        }
    }
}

/// The residual of each constraint and the barotropic velocity of each
/// reference, as one line (m/s and m).
fn constraints(
    f: &mut fmt::Formatter<'_>,
    d: &InversionDiagnostics,
    b: &BarotropicReferences,
) -> fmt::Result {
    let pair = |p: Option<(f64, f64)>, unit: &str| {
        p.map_or("none".to_string(), |(x, y)| {
            format!("({x:+.4}, {y:+.4}) {unit}")
        })
    };
    let one =
        |x: Option<f64>, unit: &str| x.map_or("none".to_string(), |x| format!("{x:.4} {unit}"));
    write!(
        f,
        "constraints: navigation displacement residual (east, north) {}; bottom-track residual mean (u, v) {}, rms {}; smoothness residual rms {}; down - up cast mean (u, v) {}, rms {}; barotropic velocity (u, v): final {}, navigation only {}, bottom track only {}",
        pair(d.barotropic_residual_m, "m"),
        pair(d.bottom_track_residual_mean_m_s, "m/s"),
        one(d.bottom_track_residual_rms_m_s, "m/s"),
        one(d.smoothness_residual_rms_m_s, "m/s"),
        pair(d.down_up_mean_m_s, "m/s"),
        one(d.down_up_rms_m_s, "m/s"),
        pair(Some(b.final_m_s), "m/s"),
        pair(b.navigation_only_m_s, "m/s"),
        pair(b.bottom_track_only_m_s, "m/s"),
    )
}

/// The editing outcome in words: bins kept, those each rule removed, and
/// the bottom-track values kept and rejected.
impl fmt::Display for EditCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = self;
        let removed = [
            ("first bins", c.first_bins),
            ("low correlation", c.correlation),
            ("low percent good", c.percent_good),
            ("missing", c.missing),
            ("error velocity", c.error_velocity),
            ("speed", c.max_speed),
            ("tilt", c.tilt),
            ("tilt change", c.tilt_change),
            ("side lobes near the bottom", c.side_lobe_bottom),
            ("side lobes near the surface", c.side_lobe_surface),
            ("previous-ping interference", c.previous_ping),
            ("outliers", c.outlier),
        ];
        let listed: Vec<String> = removed
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(what, n)| format!("{n} {what}"))
            .collect();
        write!(
            f,
            "{} bins kept; removed: {}; bottom track {} kept, {} rejected",
            c.kept,
            if listed.is_empty() {
                "none".to_string()
            } else {
                listed.join(", ")
            },
            c.bottom_track_kept,
            c.bottom_track_rejected
        )?;
        if c.previous_ping_clear > 0 {
            write!(
                f,
                "; previous-ping layer in range but clear in the echo in {} ensembles (kept)",
                c.previous_ping_clear
            )?;
        }
        Ok(())
    }
}

/// What referenced a profile, in words.
impl fmt::Display for Referencing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Referencing::Navigation { bottom_track: true } => "navigation and bottom track",
            Referencing::Navigation {
                bottom_track: false,
            } => "navigation",
            Referencing::BottomTrack => "bottom track alone",
            Referencing::Reference => "reference velocities alone",
            Referencing::Relative => "nothing (relative profile)",
        })
    }
}

/// The inversion's diagnostics in words.
impl fmt::Display for InversionDiagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = self;
        write!(
            f,
            "{} cells, {} ensembles, {} bin rows, {} bottom-track rows, referenced by {}, reciprocal condition {:.2e}, bin residual rms {:.3} m/s, chi2 per degree of freedom {:.2}",
            d.n_cells,
            d.n_ensembles,
            d.n_bin_rows,
            d.n_bottom_track_rows,
            d.referencing,
            d.rcond,
            d.bin_residual_rms_m_s,
            d.chi2_per_dof
        )?;
        if let Some(bt) = d.bottom_track_residual_rms_m_s {
            write!(f, ", bottom-track residual rms {bt:.4} m/s")?;
        }
        if let Some((e, n)) = d.barotropic_residual_m {
            write!(f, ", navigation residual {e:+.1} m east, {n:+.1} m north")?;
        }
        if d.n_reference_rows > 0 {
            write!(f, ", {} reference-velocity rows", d.n_reference_rows)?;
            if let Some(r) = d.reference_residual_rms_m_s {
                write!(f, " (residual rms {r:.4} m/s)")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Every event renders as one line in words: no debug dump (`{`,
    // `Some(`, `None`), no line break.
    #[test]
    fn events_render_as_one_line_in_words() {
        let d = InversionDiagnostics {
            n_cells: 3,
            n_ensembles: 10,
            n_bin_rows: 40,
            n_bottom_track_rows: 0,
            n_reference_rows: 0,
            referencing: Referencing::Relative,
            rcond: 1e-3,
            min_pivot: 1.0,
            bin_residual_rms_m_s: 0.01,
            bottom_track_residual_rms_m_s: None,
            bottom_track_residual_mean_m_s: None,
            barotropic_residual_m: Some((1.0, -2.0)),
            reference_residual_rms_m_s: None,
            smoothness_residual_rms_m_s: None,
            down_up_mean_m_s: None,
            down_up_rms_m_s: None,
            chi2_per_dof: 1.0,
        };
        let events = [
            LogEvent::Head {
                looking: Looking::Down,
                n_ensembles: 5,
                beam_angle_deg: 20.0,
                cell_m: 8.0,
                ensemble_interval_s: None,
            },
            LogEvent::ClockEstimated {
                offset_s: 1.0,
                method: LagMethod::FullCast,
                correlation: 0.9,
                n_windows_used: 0,
                spread_s: 0.0,
            },
            LogEvent::UpClockNotEstimated {
                error: LagError::BadConfig("window_s"),
            },
            LogEvent::Editing(EditCounts::default()),
            LogEvent::Inversion(Box::new(d.clone())),
            LogEvent::Constraints {
                diagnostics: Box::new(d),
                barotropic: BarotropicReferences::default(),
            },
            LogEvent::Warning(CastWarning::RelativeOnly),
        ];
        for e in &events {
            let s = e.to_string();
            for bad in ["{", "}", "Some(", "None", "\n"] {
                assert!(!s.contains(bad), "{s}");
            }
        }
        assert_eq!(
            events[6].to_string(),
            "WARNING: neither navigation nor bottom track: relative profile only"
        );
        assert_eq!(events[6].warning(), Some(CastWarning::RelativeOnly));
        assert_eq!(events[0].warning(), None);
    }
}
