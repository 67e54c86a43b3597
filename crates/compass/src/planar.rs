//! The 2-D model: the earth's horizontal field plus a spurious field fixed in
//! the package, its exact forward and inverse maps, its small-`r` expansions,
//! the first-order sinusoid and first-harmonic fits.
//!
//! Everything is in compass convention (clockwise from north, from the
//! package's forward axis). See `docs/compass.md` for the derivation.

use serde::{Deserialize, Serialize};

use crate::CompassError;

/// Wrap an angle in degrees to `[0, 360)`.
pub fn wrap_360(angle_deg: f64) -> f64 {
    let w = angle_deg.rem_euclid(360.0);
    // rem_euclid can return 360.0 for tiny negative inputs.
    if w >= 360.0 { 0.0 } else { w }
}

/// Convert between compass angles (clockwise from north) and mathematical
/// angles (counter-clockwise from east), degrees: `theta = 90 - H`. The map
/// is its own inverse. This is the one place the two conventions meet (the
/// seed paper's appendix uses mathematical angles; see `docs/compass.md`).
pub fn compass_math_deg(angle_deg: f64) -> f64 {
    wrap_360(90.0 - angle_deg)
}

/// Wrap an angle in degrees to `[-180, 180)`.
pub fn wrap_180(angle_deg: f64) -> f64 {
    wrap_360(angle_deg + 180.0) - 180.0
}

/// The exact 2-D model of a compass disturbed by a field fixed in the package.
///
/// The earth's horizontal field `B_h` points to magnetic north. A spurious
/// field `b`, fixed in the package, has relative strength `r = |b| / |B_h|`
/// and points `alpha_deg` clockwise from the package's forward axis. The
/// compass takes the direction of `B_h + b` for magnetic north.
///
/// With true heading `H` (clockwise from magnetic north) and `psi = H + alpha`:
///
/// * measured heading `H_meas = H - atan2(r sin psi, 1 + r cos psi)`;
/// * correction `H_err(H_meas) = H - H_meas = asin(r sin(H_meas + alpha))`.
///
/// Both are closed forms. For `r < 1` they are exact inverses; `r >= 1`
/// (the spurious field at least as strong as the earth's) is rejected by
/// [`Planar::new`], because the compass then no longer sees every heading:
/// the measured heading stays within `+-asin(1/r)` of `-alpha` (mod 360)
/// and each value it does show belongs to two true headings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PlanarRaw", into = "PlanarRaw")]
pub struct Planar {
    r: f64,
    alpha_deg: f64,
}

#[derive(Serialize, Deserialize)]
struct PlanarRaw {
    r: f64,
    alpha_deg: f64,
}

impl TryFrom<PlanarRaw> for Planar {
    type Error = CompassError;
    fn try_from(raw: PlanarRaw) -> Result<Self, CompassError> {
        Planar::new(raw.r, raw.alpha_deg)
    }
}

impl From<Planar> for PlanarRaw {
    fn from(p: Planar) -> Self {
        PlanarRaw {
            r: p.r,
            alpha_deg: p.alpha_deg,
        }
    }
}

impl Planar {
    /// A spurious field of relative strength `r` (0 <= r < 1) at `alpha_deg`
    /// clockwise from the package's forward axis.
    pub fn new(r: f64, alpha_deg: f64) -> Result<Self, CompassError> {
        if !(r.is_finite() && alpha_deg.is_finite() && (0.0..1.0).contains(&r)) {
            return Err(CompassError::BadParameter {
                name: "r",
                value: r,
                reason: "the 2-D model needs 0 <= r < 1 and a finite alpha_deg",
            });
        }
        Ok(Planar { r, alpha_deg })
    }

    /// The relative strength `r = |b| / |B_h|`.
    pub fn r(&self) -> f64 {
        self.r
    }

    /// The direction of the spurious field, degrees clockwise from forward.
    pub fn alpha_deg(&self) -> f64 {
        self.alpha_deg
    }

    /// Measured heading (degrees, [0, 360)) for a true magnetic heading.
    pub fn measured_from_true_deg(&self, true_heading_deg: f64) -> f64 {
        let psi = (true_heading_deg + self.alpha_deg).to_radians();
        let delta = (self.r * psi.sin()).atan2(1.0 + self.r * psi.cos());
        wrap_360(true_heading_deg - delta.to_degrees())
    }

    /// True magnetic heading (degrees, [0, 360)) for a measured heading.
    pub fn true_from_measured_deg(&self, measured_heading_deg: f64) -> f64 {
        wrap_360(measured_heading_deg + self.correction_deg(measured_heading_deg))
    }

    /// The correction `H_err = H_true - H_meas` (degrees, in (-90, 90)) at a
    /// measured heading: `asin(r sin(H_meas + alpha))`.
    pub fn correction_deg(&self, measured_heading_deg: f64) -> f64 {
        let s = (measured_heading_deg + self.alpha_deg).to_radians().sin();
        (self.r * s).asin().to_degrees()
    }

    /// Magnitude of the total horizontal field seen by the compass, relative
    /// to `|B_h|`, at a true heading: `sqrt(1 + 2 r cos psi + r^2)`.
    pub fn field_magnitude_at_true(&self, true_heading_deg: f64) -> f64 {
        let psi = (true_heading_deg + self.alpha_deg).to_radians();
        (1.0 + self.r * psi.cos()).hypot(self.r * psi.sin())
    }

    /// The 2-D model whose correction's first harmonic (least squares over a
    /// turn) is `s`. The correction `asin(r sin(H + alpha))` is odd in
    /// `H + alpha`, so its first harmonic is `c1(r) sin(H + alpha)`: alpha
    /// is the sinusoid's phase, and `r` solves `c1(r) = R` (bisection;
    /// `c1` grows from 0 to `4 / pi` radians, 72.9 degrees, as `r` goes to
    /// 1). Fails for an amplitude no 2-D model reaches.
    pub fn from_first_harmonic(s: &Sinusoid) -> Result<Planar, CompassError> {
        let amplitude = s.amplitude_deg();
        let c1 = |r: f64| {
            let p = Planar { r, alpha_deg: 0.0 };
            first_harmonic(|h| p.correction_deg(h), 720)
                .sinusoid
                .amplitude_deg()
        };
        let (mut lo, mut hi) = (0.0, 0.999);
        if !(amplitude.is_finite() && amplitude < c1(hi)) {
            return Err(CompassError::BadParameter {
                name: "amplitude_deg",
                value: amplitude,
                reason: "beyond the first harmonic of any 2-D model (r < 0.999)",
            });
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if c1(mid) < amplitude {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Planar::new(0.5 * (lo + hi), s.phase_deg())
    }

    /// The first-order sinusoid of this model: `A = r cos alpha`,
    /// `B = r sin alpha` (r in radians turned to degrees).
    pub fn first_order(&self) -> Sinusoid {
        let r_deg = self.r.to_degrees();
        let a = self.alpha_deg.to_radians();
        Sinusoid {
            a_deg: r_deg * a.cos(),
            b_deg: r_deg * a.sin(),
        }
    }
}

/// Coefficient of `r^k` in the expansion of the field angle
/// `delta = atan2(r sin psi, 1 + r cos psi)` (radians) in powers of `r`:
/// `(-1)^(k+1) sin(k psi) / k` (zero for `k = 0`).
pub fn angle_coefficient(k: u32, psi_deg: f64) -> f64 {
    if k == 0 {
        return 0.0;
    }
    let sign = if k % 2 == 1 { 1.0 } else { -1.0 };
    sign * (f64::from(k) * psi_deg.to_radians()).sin() / f64::from(k)
}

/// Coefficient of `r^k` in the expansion of the total field magnitude
/// `F / |B_h| = sqrt(1 + 2 r cos psi + r^2)` in powers of `r`: the Gegenbauer
/// polynomial `C_k^(-1/2)(-cos psi)` (1, cos psi, sin^2 psi / 2,
/// -cos psi sin^2 psi / 2, ...), by its three-term recurrence.
pub fn magnitude_coefficient(k: u32, psi_deg: f64) -> f64 {
    let x = -psi_deg.to_radians().cos();
    let lambda = -0.5;
    let (mut c_prev, mut c) = (1.0, 2.0 * lambda * x);
    if k == 0 {
        return c_prev;
    }
    for n in 2..=k {
        let n = f64::from(n);
        let next = (2.0 * x * (n + lambda - 1.0) * c - (n + 2.0 * lambda - 2.0) * c_prev) / n;
        c_prev = c;
        c = next;
    }
    c
}

/// The field angle `delta` (degrees) to order `r^order`: the deviation of the
/// total field from magnetic north, positive clockwise, so that
/// `H_meas = H_true - delta`, as a function of `psi = H_true + alpha`.
pub fn field_angle_expansion_deg(r: f64, psi_deg: f64, order: u32) -> f64 {
    (1..=order)
        .map(|k| angle_coefficient(k, psi_deg) * r.powi(k as i32))
        .sum::<f64>()
        .to_degrees()
}

/// The total field magnitude `F / |B_h|` to order `r^order`, as a function
/// of `psi = H_true + alpha`.
pub fn field_magnitude_expansion(r: f64, psi_deg: f64, order: u32) -> f64 {
    (0..=order)
        .map(|k| magnitude_coefficient(k, psi_deg) * r.powi(k as i32))
        .sum()
}

/// The first-order model `H_err = A sin(H_meas) + B cos(H_meas)` (degrees),
/// as fixed by the interchange contract: the corrected heading is
/// `H_meas + H_err`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SinusoidRaw")]
pub struct Sinusoid {
    /// Coefficient of `sin(H_meas)`, degrees.
    pub a_deg: f64,
    /// Coefficient of `cos(H_meas)`, degrees.
    pub b_deg: f64,
}

#[derive(Deserialize)]
struct SinusoidRaw {
    a_deg: f64,
    b_deg: f64,
}

impl TryFrom<SinusoidRaw> for Sinusoid {
    type Error = CompassError;
    fn try_from(raw: SinusoidRaw) -> Result<Self, CompassError> {
        for (name, value) in [("a_deg", raw.a_deg), ("b_deg", raw.b_deg)] {
            if !value.is_finite() {
                return Err(CompassError::BadParameter {
                    name,
                    value,
                    reason: "must be finite",
                });
            }
        }
        Ok(Sinusoid {
            a_deg: raw.a_deg,
            b_deg: raw.b_deg,
        })
    }
}

impl Sinusoid {
    /// From amplitude and phase: `R sin(H + phi)` = `A sin H + B cos H` with
    /// `A = R cos phi`, `B = R sin phi`.
    pub fn from_amplitude_phase(amplitude_deg: f64, phase_deg: f64) -> Self {
        let p = phase_deg.to_radians();
        Sinusoid {
            a_deg: amplitude_deg * p.cos(),
            b_deg: amplitude_deg * p.sin(),
        }
    }

    /// Amplitude `R = hypot(A, B)`, degrees.
    pub fn amplitude_deg(&self) -> f64 {
        self.a_deg.hypot(self.b_deg)
    }

    /// Phase `phi = atan2(B, A)`, degrees in [0, 360).
    pub fn phase_deg(&self) -> f64 {
        wrap_360(self.b_deg.atan2(self.a_deg).to_degrees())
    }

    /// The correction at a measured heading, degrees.
    pub fn correction_deg(&self, measured_heading_deg: f64) -> f64 {
        let h = measured_heading_deg.to_radians();
        self.a_deg * h.sin() + self.b_deg * h.cos()
    }

    /// The 2-D model this sinusoid is the first order of: `r = R` (in
    /// radians), `alpha = phi`. Fails when `R >= 57.3 deg` (r >= 1).
    pub fn to_planar(&self) -> Result<Planar, CompassError> {
        Planar::new(self.amplitude_deg().to_radians(), self.phase_deg())
    }
}

/// The best first harmonic (least squares over a full turn) of a periodic
/// correction curve `f(H_meas)` (degrees in, degrees out): its mean and its
/// `sin`/`cos` Fourier coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstHarmonic {
    /// Mean of the curve over a turn, degrees (a heading-independent offset).
    pub offset_deg: f64,
    /// The first harmonic.
    pub sinusoid: Sinusoid,
}

/// Fourier coefficients of `f` by the trapezoid rule on `n` equally spaced
/// headings (spectrally accurate for smooth periodic `f`; 720 points resolve
/// the 2-D model to machine precision for `r < 0.9`).
pub fn first_harmonic(f: impl Fn(f64) -> f64, n: usize) -> FirstHarmonic {
    let n = n.max(4);
    let (mut m, mut s, mut c) = (0.0, 0.0, 0.0);
    for j in 0..n {
        let h_deg = 360.0 * j as f64 / n as f64;
        let v = f(h_deg);
        let h = h_deg.to_radians();
        m += v;
        s += v * h.sin();
        c += v * h.cos();
    }
    let nf = n as f64;
    FirstHarmonic {
        offset_deg: m / nf,
        sinusoid: Sinusoid {
            a_deg: 2.0 * s / nf,
            b_deg: 2.0 * c / nf,
        },
    }
}
