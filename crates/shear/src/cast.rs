//! The assembled cast: everything the profile methods need, independent of
//! file formats.

use ladcp_units::UtcTime;

/// Which way a head looks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Looking {
    /// Downward-looking (the master head of a standard LADCP).
    Down,
    /// Upward-looking (the optional slave head).
    Up,
}

/// Fixed properties of one head, used by the editing rules.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadSetup {
    /// Beam angle from the instrument axis, degrees (20 or 30 for Workhorses).
    pub beam_angle_deg: f64,
    /// Depth-cell length along the instrument axis, metres.
    pub cell_m: f64,
    /// Time between pings of this head, seconds, when known; the
    /// previous-ping interference rule needs it and is skipped without it.
    pub ping_interval_s: Option<f64>,
}

/// One depth cell ("bin") of one ensemble of one head.
///
/// Velocities are the water velocity relative to the instrument, in earth
/// coordinates rotated with the MEASURED heading (no compass correction, no
/// declination); `NaN` marks a value the instrument did not deliver (the
/// editing counts such bins as missing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bin {
    /// Vertical distance of the bin centre from the transducer, metres (>= 0).
    pub range_m: f64,
    /// Depth of the bin centre, metres, positive down.
    pub depth_m: f64,
    /// East velocity relative to the instrument, m/s.
    pub u_m_s: f64,
    /// North velocity relative to the instrument, m/s.
    pub v_m_s: f64,
    /// Upward velocity relative to the instrument, m/s.
    pub w_m_s: f64,
    /// Error velocity, m/s (`NaN` for three-beam solutions).
    pub err_m_s: f64,
    /// Smallest beam correlation used, counts (0 to 255).
    pub correlation: u8,
    /// Percent good of the velocity solution, 0 to 100.
    pub percent_good: u8,
    /// Echo intensity, mean over the beams, counts (`None` where the file
    /// has none): what shows previous-ping interference.
    pub echo_counts: Option<f64>,
}

/// Bottom-track velocity and range of one ensemble of the downlooker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BottomTrack {
    /// East velocity of the bottom relative to the instrument, m/s (rotated
    /// with the measured heading, like the bins).
    pub u_m_s: f64,
    /// North velocity of the bottom relative to the instrument, m/s.
    pub v_m_s: f64,
    /// Upward velocity of the bottom relative to the instrument, m/s.
    pub w_m_s: f64,
    /// Vertical distance from the transducer to the bottom, metres.
    pub range_m: f64,
}

/// One ensemble of one head.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadEnsemble {
    /// Measured (compass) heading, degrees clockwise from magnetic north.
    /// In an uplooker ensemble assembled by [`crate::process_cast`] with
    /// `up_compass_from_down`, the downlooker's heading at the uplooker's
    /// ping time (the compass whose error its velocities carry). The
    /// constant up/down offset rotates the velocities, never this reading.
    pub heading_deg: f64,
    /// Measured pitch, degrees.
    pub pitch_deg: f64,
    /// Measured roll, degrees.
    pub roll_deg: f64,
    /// The bins, nearest the transducer first.
    pub bins: Vec<Bin>,
    /// Bottom track, when this head tracked the bottom (downlooker only).
    pub bottom_track: Option<BottomTrack>,
}

impl HeadEnsemble {
    /// Tilt of the instrument axis from the vertical, degrees
    /// (`cos tilt = cos pitch cos roll`).
    pub fn tilt_deg(&self) -> f64 {
        let c = self.pitch_deg.to_radians().cos() * self.roll_deg.to_radians().cos();
        c.clamp(-1.0, 1.0).acos().to_degrees()
    }
}

/// One ping time of the package: the downlooker's ensemble and the
/// uplooker's ensemble matched to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Ensemble {
    /// Time on the CTD (true) clock.
    pub time: UtcTime,
    /// Depth of the package (transducers), metres.
    pub depth_m: f64,
    /// The downlooker's ensemble, if it has one at this time.
    pub down: Option<HeadEnsemble>,
    /// The uplooker's ensemble matched to this time, if any.
    pub up: Option<HeadEnsemble>,
}

impl Ensemble {
    /// The ensemble of the head looking `looking`.
    pub fn head(&self, looking: Looking) -> Option<&HeadEnsemble> {
        match looking {
            Looking::Down => self.down.as_ref(),
            Looking::Up => self.up.as_ref(),
        }
    }
}

/// Displacement of the ship (and so of the package, which starts and ends
/// at the surface beneath it) from the time of the cast's first ensemble to
/// that of its last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShipDisplacement {
    /// Eastward displacement, metres.
    pub east_m: f64,
    /// Northward displacement, metres.
    pub north_m: f64,
}

/// An independent reference velocity at one depth (for example from the
/// shipboard ADCP), used as an optional constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceVelocity {
    /// Depth, metres.
    pub depth_m: f64,
    /// East velocity, m/s.
    pub u_m_s: f64,
    /// North velocity, m/s.
    pub v_m_s: f64,
    /// Standard error of each component, m/s (> 0).
    pub sigma_m_s: f64,
}

/// An assembled cast.
#[derive(Debug, Clone, PartialEq)]
pub struct Cast {
    /// The downlooker's setup.
    pub down_setup: HeadSetup,
    /// The uplooker's setup, when there is an uplooker.
    pub up_setup: Option<HeadSetup>,
    /// Ensembles in time order.
    pub ensembles: Vec<Ensemble>,
    /// Ship displacement over the cast, when navigation is known.
    pub ship_displacement: Option<ShipDisplacement>,
    /// Optional reference velocities (e.g. SADCP) for the inversion.
    pub reference: Vec<ReferenceVelocity>,
}

impl Cast {
    /// The setup of the head looking `looking`.
    pub fn setup(&self, looking: Looking) -> Option<&HeadSetup> {
        match looking {
            Looking::Down => Some(&self.down_setup),
            Looking::Up => self.up_setup.as_ref(),
        }
    }

    /// Index of the deepest ensemble: the end of the down-cast.
    pub fn bottom_index(&self) -> usize {
        let mut best = 0;
        for (i, e) in self.ensembles.iter().enumerate() {
            if let Some(b) = self.ensembles.get(best)
                && e.depth_m > b.depth_m
            {
                best = i;
            }
        }
        best
    }

    /// Depth of the sea floor seen by bottom track, metres: the median of
    /// package depth plus bottom-track range over the ensembles that have a
    /// finite range. `None` when the bottom was not seen.
    pub fn bottom_depth_m(&self) -> Option<f64> {
        let mut d: Vec<f64> = self
            .ensembles
            .iter()
            .filter_map(|e| {
                let bt = e.down.as_ref()?.bottom_track?;
                (bt.range_m.is_finite() && e.depth_m.is_finite()).then_some(e.depth_m + bt.range_m)
            })
            .collect();
        median(&mut d)
    }

    /// Maximum package depth, metres.
    pub fn max_depth_m(&self) -> f64 {
        self.ensembles
            .get(self.bottom_index())
            .map_or(0.0, |e| e.depth_m)
    }
}

/// Heading changes applied to the velocities of each head of each ensemble
/// (compass correction plus declination), degrees clockwise.
///
/// `down_deg[i]` applies to ensemble `i`'s downlooker, `up_deg[i]` to its
/// uplooker; both have one value per ensemble (values for absent heads are
/// ignored).
#[derive(Debug, Clone, PartialEq)]
pub struct Deltas {
    /// Per-ensemble heading change of the downlooker, degrees.
    pub down_deg: Vec<f64>,
    /// Per-ensemble heading change of the uplooker, degrees.
    pub up_deg: Vec<f64>,
}

impl Deltas {
    /// The same heading change for every head of every ensemble.
    pub fn uniform(cast: &Cast, delta_deg: f64) -> Self {
        let n = cast.ensembles.len();
        Deltas {
            down_deg: vec![delta_deg; n],
            up_deg: vec![delta_deg; n],
        }
    }

    /// Heading changes from a function of each head's measured attitude
    /// (heading, pitch, roll in degrees) returning the correction in degrees,
    /// plus a declination (degrees, positive east).
    pub fn from_fn(cast: &Cast, declination_deg: f64, f: impl Fn(&HeadEnsemble) -> f64) -> Self {
        let pick = |h: Option<&HeadEnsemble>| h.map_or(declination_deg, |h| f(h) + declination_deg);
        Deltas {
            down_deg: cast
                .ensembles
                .iter()
                .map(|e| pick(e.down.as_ref()))
                .collect(),
            up_deg: cast.ensembles.iter().map(|e| pick(e.up.as_ref())).collect(),
        }
    }

    /// The heading change of ensemble `i`'s head `looking`, degrees (0 when
    /// absent).
    pub fn get(&self, i: usize, looking: Looking) -> f64 {
        let v = match looking {
            Looking::Down => &self.down_deg,
            Looking::Up => &self.up_deg,
        };
        v.get(i).copied().unwrap_or(0.0)
    }
}

/// Rotate a horizontal earth velocity by a heading change `delta_rad`
/// (clockwise seen from above): what adding `delta` to the heading of RDI's
/// earth transform does.
#[inline]
pub fn rotate(u: f64, v: f64, cos_d: f64, sin_d: f64) -> (f64, f64) {
    (u * cos_d + v * sin_d, -u * sin_d + v * cos_d)
}

/// Median of finite values (reorders the slice); `None` when empty.
pub(crate) fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let mid = values.get(n / 2).copied()?;
    if n % 2 == 1 {
        Some(mid)
    } else {
        values.get(n / 2 - 1).map(|lo| 0.5 * (lo + mid))
    }
}
