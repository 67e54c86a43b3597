//! IGRF-14: the geomagnetic main field 1900.0-2030.0, from the official
//! coefficient table (embedded), and the north magnetic dip pole.

use std::sync::OnceLock;

pub use ladcp_units::geo::EARTH_RADIUS_KM;
use ladcp_units::geo::{WGS84_A_M, WGS84_F};

use crate::CompassError;

/// The official IGRF-14 coefficient table (IAGA V-MOD, released November
/// 2024; see `data/README.md` for its source and checksum).
const TABLE: &str = include_str!("../data/igrf14coeffs.txt");

/// Highest degree of the main field.
const N_MAX: usize = 13;
/// IGRF reference radius, km: the sphere of every great-circle distance
/// of the project ([`EARTH_RADIUS_KM`]) is IGRF's.
const REFERENCE_RADIUS_KM: f64 = EARTH_RADIUS_KM;
/// WGS84 semi-major axis, km.
const WGS84_A_KM: f64 = WGS84_A_M / 1000.0;

/// First and last decimal year the model covers.
pub const IGRF_YEARS: (f64, f64) = (1900.0, 2030.0);

type Gauss = [[f64; N_MAX + 1]; N_MAX + 1];

struct Coefficients {
    /// Epochs of the main-field models (1900, 1905, ..., 2025).
    epochs: Vec<f64>,
    /// `g[e][n][m]`, `h[e][n][m]` at each epoch, nT.
    g: Vec<Gauss>,
    h: Vec<Gauss>,
    /// Secular variation after the last epoch, nT/year.
    sv_g: Gauss,
    sv_h: Gauss,
}

fn parse_table(text: &str) -> Result<Coefficients, CompassError> {
    let bad = |line: usize, reason: String| CompassError::CoefficientTable { line, reason };
    let mut epochs: Vec<f64> = Vec::new();
    let mut g: Vec<Gauss> = Vec::new();
    let mut h: Vec<Gauss> = Vec::new();
    let (mut sv_g, mut sv_h) = ([[0.0; N_MAX + 1]; N_MAX + 1], [[0.0; N_MAX + 1]; N_MAX + 1]);
    let mut rows = 0;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let fields: Vec<&str> = line.split_whitespace().collect();
        match fields.first() {
            None | Some(&"c/s") => continue,
            Some(f) if f.starts_with('#') => continue,
            Some(&"g/h") => {
                // g/h n m 1900.0 ... 2025.0 2025-30
                let years = fields.get(3..fields.len().saturating_sub(1)).unwrap_or(&[]);
                epochs = years
                    .iter()
                    .map(|y| {
                        y.parse::<f64>()
                            .map_err(|e| bad(line_no, format!("epoch {y:?}: {e}")))
                    })
                    .collect::<Result<_, _>>()?;
                if epochs.len() < 2 || epochs.windows(2).any(|w| w[1] - w[0] != 5.0) {
                    return Err(bad(line_no, "epochs must be 5 years apart".into()));
                }
                g = vec![[[0.0; N_MAX + 1]; N_MAX + 1]; epochs.len()];
                h = g.clone();
            }
            Some(&kind) if kind == "g" || kind == "h" => {
                if epochs.is_empty() {
                    return Err(bad(line_no, "coefficient row before the g/h header".into()));
                }
                if fields.len() != epochs.len() + 4 {
                    return Err(bad(
                        line_no,
                        format!(
                            "expected {} fields, found {}",
                            epochs.len() + 4,
                            fields.len()
                        ),
                    ));
                }
                let int = |s: &str| {
                    s.parse::<usize>()
                        .map_err(|e| bad(line_no, format!("{s:?}: {e}")))
                };
                let (n, m) = (int(fields[1])?, int(fields[2])?);
                if n == 0 || n > N_MAX || m > n || (kind == "h" && m == 0) {
                    return Err(bad(line_no, format!("bad degree/order {n} {m}")));
                }
                let values = fields[3..]
                    .iter()
                    .map(|v| {
                        v.parse::<f64>()
                            .map_err(|e| bad(line_no, format!("{v:?}: {e}")))
                    })
                    .collect::<Result<Vec<f64>, _>>()?;
                let (main, sv) = values.split_at(epochs.len());
                let (target, target_sv) = if kind == "g" {
                    (&mut g, &mut sv_g)
                } else {
                    (&mut h, &mut sv_h)
                };
                for (e, v) in main.iter().enumerate() {
                    target[e][n][m] = *v;
                }
                target_sv[n][m] = sv[0];
                rows += 1;
            }
            Some(other) => return Err(bad(line_no, format!("unexpected {other:?}"))),
        }
    }
    // Degrees 1..=13 have 2n+1 coefficients: 195 in all.
    if rows != 195 {
        return Err(bad(
            text.lines().count(),
            format!("expected 195 coefficient rows, found {rows}"),
        ));
    }
    Ok(Coefficients {
        epochs,
        g,
        h,
        sv_g,
        sv_h,
    })
}

fn coefficients() -> Result<&'static Coefficients, CompassError> {
    static PARSED: OnceLock<Result<Coefficients, CompassError>> = OnceLock::new();
    PARSED
        .get_or_init(|| parse_table(TABLE))
        .as_ref()
        .map_err(Clone::clone)
}

impl Coefficients {
    /// Gauss coefficients at a decimal year: linear between epochs, secular
    /// variation after the last one.
    fn at(&self, year: f64) -> Result<(Gauss, Gauss), CompassError> {
        if !(IGRF_YEARS.0..=IGRF_YEARS.1).contains(&year) {
            return Err(CompassError::DateOutOfRange { year });
        }
        let last = self.epochs.len() - 1;
        let (mut g, mut h) = ([[0.0; N_MAX + 1]; N_MAX + 1], [[0.0; N_MAX + 1]; N_MAX + 1]);
        let lerp = |a: &Gauss, b: &Gauss, w: f64, out: &mut Gauss, sv: bool| {
            for n in 1..=N_MAX {
                for m in 0..=n {
                    out[n][m] = if sv {
                        a[n][m] + w * b[n][m]
                    } else {
                        a[n][m] + w * (b[n][m] - a[n][m])
                    };
                }
            }
        };
        if year >= self.epochs[last] {
            let dt = year - self.epochs[last];
            lerp(&self.g[last], &self.sv_g, dt, &mut g, true);
            lerp(&self.h[last], &self.sv_h, dt, &mut h, true);
        } else {
            let i = (((year - self.epochs[0]) / 5.0).floor() as usize).min(last - 1);
            let w = (year - self.epochs[i]) / 5.0;
            lerp(&self.g[i], &self.g[i + 1], w, &mut g, false);
            lerp(&self.h[i], &self.h[i + 1], w, &mut h, false);
        }
        Ok((g, h))
    }
}

/// The geomagnetic field at one place and time (geodetic frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldElements {
    /// Northward component X, nT.
    pub north_nt: f64,
    /// Eastward component Y, nT.
    pub east_nt: f64,
    /// Downward component Z, nT.
    pub down_nt: f64,
    /// Horizontal intensity H, nT.
    pub horizontal_nt: f64,
    /// Total intensity F, nT.
    pub total_nt: f64,
    /// Declination D, degrees east of true north.
    pub declination_deg: f64,
    /// Inclination I, degrees below the horizontal (positive down).
    pub inclination_deg: f64,
}

/// IGRF-14 main field at geodetic latitude and longitude (degrees, WGS84),
/// altitude above the ellipsoid (km) and decimal year (1900.0 to 2030.0).
///
/// The position is converted to geocentric spherical coordinates, the field
/// is synthesised to degree 13 with Schmidt semi-normalised Legendre
/// functions, and its north and down components are rotated back to the
/// geodetic frame. At the geographic poles the east direction is that of the
/// given longitude's meridian. Latitudes outside [-90, 90], non-finite
/// longitudes and altitudes outside -100 to 10 000 km are `BadPosition`;
/// dates outside the model `DateOutOfRange`.
pub fn geomagnetic_field(
    lat_deg: f64,
    lon_deg: f64,
    alt_km: f64,
    year: f64,
) -> Result<FieldElements, CompassError> {
    if !(lat_deg.is_finite() && (-90.0..=90.0).contains(&lat_deg)) {
        return Err(CompassError::BadPosition {
            name: "latitude",
            value: lat_deg,
        });
    }
    if !lon_deg.is_finite() {
        return Err(CompassError::BadPosition {
            name: "longitude",
            value: lon_deg,
        });
    }
    if !(alt_km.is_finite() && (-100.0..=10_000.0).contains(&alt_km)) {
        return Err(CompassError::BadPosition {
            name: "altitude",
            value: alt_km,
        });
    }
    let (g, h) = coefficients()?.at(year)?;

    // Geodetic to geocentric (WGS84): Cartesian p (from the axis), z.
    let b = WGS84_A_KM * (1.0 - WGS84_F);
    let (sin_lat, cos_lat) = lat_deg.to_radians().sin_cos();
    let n_radius = WGS84_A_KM * WGS84_A_KM
        / (WGS84_A_KM * WGS84_A_KM * cos_lat * cos_lat + b * b * sin_lat * sin_lat).sqrt();
    let p = (n_radius + alt_km) * cos_lat;
    let z = (n_radius * b * b / (WGS84_A_KM * WGS84_A_KM) + alt_km) * sin_lat;
    let r = p.hypot(z);
    // Colatitude theta: cos theta = z / r, sin theta = p / r (kept off zero
    // so that B_phi / sin theta has its limit at the poles).
    let (st, ct) = if p / r < 1e-12 {
        (1e-12, (z / r).signum() * (1.0 - 1e-24_f64).sqrt())
    } else {
        (p / r, z / r)
    };
    // Angle from the geocentric to the geodetic vertical.
    let (sin_psi, cos_psi) = (sin_lat * st - cos_lat * ct, cos_lat * st + sin_lat * ct);

    // Schmidt semi-normalised P_n^m(cos theta) and dP/dtheta.
    let mut pnm = [[0.0; N_MAX + 1]; N_MAX + 1];
    let mut dpnm = [[0.0; N_MAX + 1]; N_MAX + 1];
    pnm[0][0] = 1.0;
    pnm[1][1] = st;
    dpnm[1][1] = ct;
    for n in 2..=N_MAX {
        let k = ((2 * n - 1) as f64 / (2 * n) as f64).sqrt();
        pnm[n][n] = k * st * pnm[n - 1][n - 1];
        dpnm[n][n] = k * (ct * pnm[n - 1][n - 1] + st * dpnm[n - 1][n - 1]);
    }
    for m in 0..N_MAX {
        for n in (m + 1)..=N_MAX {
            let nf = n as f64;
            let mf = m as f64;
            let a = (2.0 * nf - 1.0) / (nf * nf - mf * mf).sqrt();
            let c = (((nf - 1.0) * (nf - 1.0) - mf * mf) / (nf * nf - mf * mf)).sqrt();
            let (p2, dp2) = if n >= 2 {
                (pnm[n - 2][m], dpnm[n - 2][m])
            } else {
                (0.0, 0.0)
            };
            pnm[n][m] = a * ct * pnm[n - 1][m] - c * p2;
            dpnm[n][m] = a * (ct * dpnm[n - 1][m] - st * pnm[n - 1][m]) - c * dp2;
        }
    }

    let lon = lon_deg.to_radians();
    let (mut b_r, mut b_theta, mut b_phi) = (0.0, 0.0, 0.0);
    let ratio = REFERENCE_RADIUS_KM / r;
    let mut f = ratio * ratio;
    for n in 1..=N_MAX {
        f *= ratio;
        for m in 0..=n {
            let (sm, cm) = (m as f64 * lon).sin_cos();
            let gc = g[n][m] * cm + h[n][m] * sm;
            b_r += (n as f64 + 1.0) * f * gc * pnm[n][m];
            b_theta -= f * gc * dpnm[n][m];
            b_phi += f * m as f64 * (g[n][m] * sm - h[n][m] * cm) * pnm[n][m];
        }
    }
    b_phi /= st;
    let (x_c, y, z_c) = (-b_theta, b_phi, -b_r);
    let x = x_c * cos_psi + z_c * sin_psi;
    let z_down = z_c * cos_psi - x_c * sin_psi;
    let horizontal = x.hypot(y);
    Ok(FieldElements {
        north_nt: x,
        east_nt: y,
        down_nt: z_down,
        horizontal_nt: horizontal,
        total_nt: horizontal.hypot(z_down),
        declination_deg: y.atan2(x).to_degrees(),
        inclination_deg: z_down.atan2(horizontal).to_degrees(),
    })
}

/// A point on the earth, geodetic degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoPoint {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east, in [-180, 180).
    pub lon_deg: f64,
}

/// Great-circle distance (haversine) on a sphere of radius
/// [`EARTH_RADIUS_KM`], km, between two points given in degrees.
pub fn great_circle_distance_km(a: GeoPoint, b: GeoPoint) -> f64 {
    ladcp_units::geo::great_circle_distance_km(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)
}

/// The north magnetic dip pole at a decimal year: the point at the
/// ellipsoid's surface where IGRF-14's horizontal intensity vanishes and the
/// field points down.
///
/// Found by Newton's method on the horizontal field, with a finite-difference
/// Jacobian, in a polar azimuthal frame with fixed axes (`x`, `y` in km from
/// the geographic pole towards longitudes 0 and 90 E, so the geographic pole
/// is no singularity), started at the north geomagnetic (centred-dipole)
/// pole; steps are capped at 300 km. It converges in a few iterations of
/// five field evaluations each (tens of microseconds).
pub fn north_dip_pole(year: f64) -> Result<GeoPoint, CompassError> {
    let (g, h) = coefficients()?.at(year)?;
    let m0 = (g[1][0].powi(2) + g[1][1].powi(2) + h[1][1].powi(2)).sqrt();
    let colat0 = (-g[1][0] / m0).acos();
    let lon0 = (-h[1][1]).atan2(-g[1][1]);
    let (mut x, mut y) = (
        EARTH_RADIUS_KM * colat0 * lon0.cos(),
        EARTH_RADIUS_KM * colat0 * lon0.sin(),
    );
    let to_point = |x: f64, y: f64| GeoPoint {
        lat_deg: 90.0 - (x.hypot(y) / EARTH_RADIUS_KM).to_degrees(),
        lon_deg: y.atan2(x).to_degrees(),
    };
    // Horizontal field in the frame's axes: local north is -(cos lon, sin lon),
    // local east (-sin lon, cos lon).
    let field_xy = |x: f64, y: f64| -> Result<[f64; 2], CompassError> {
        let p = to_point(x, y);
        let f = geomagnetic_field(p.lat_deg.clamp(-90.0, 90.0), p.lon_deg, 0.0, year)?;
        let (s, c) = p.lon_deg.to_radians().sin_cos();
        Ok([
            -f.north_nt * c - f.east_nt * s,
            -f.north_nt * s + f.east_nt * c,
        ])
    };
    let d = 0.5;
    for _ in 0..60 {
        let f0 = field_xy(x, y)?;
        let (fxp, fxm) = (field_xy(x + d, y)?, field_xy(x - d, y)?);
        let (fyp, fym) = (field_xy(x, y + d)?, field_xy(x, y - d)?);
        let j = [
            [(fxp[0] - fxm[0]) / (2.0 * d), (fyp[0] - fym[0]) / (2.0 * d)],
            [(fxp[1] - fxm[1]) / (2.0 * d), (fyp[1] - fym[1]) / (2.0 * d)],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !det.is_finite() || det == 0.0 {
            break;
        }
        let mut dx = -(j[1][1] * f0[0] - j[0][1] * f0[1]) / det;
        let mut dy = -(j[0][0] * f0[1] - j[1][0] * f0[0]) / det;
        let len = dx.hypot(dy);
        if len > 300.0 {
            dx *= 300.0 / len;
            dy *= 300.0 / len;
        }
        x += dx;
        y += dy;
        if len < 1e-6 {
            let p = to_point(x, y);
            let f = geomagnetic_field(p.lat_deg, p.lon_deg, 0.0, year)?;
            if f.down_nt > 0.0 && f.horizontal_nt < 1e-3 {
                return Ok(p);
            }
            break;
        }
    }
    Err(CompassError::NoDipPole { year })
}

/// Great-circle distance (km) from a position to the north magnetic dip pole
/// of that decimal year.
pub fn dip_pole_distance_km(at: GeoPoint, year: f64) -> Result<f64, CompassError> {
    Ok(great_circle_distance_km(at, north_dip_pole(year)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The embedded table parses to 27 epochs and the values printed in the
    /// IGRF-14 release: g(1,0) = -29350.0 nT, g(1,1) = -1410.3, h(1,1) =
    /// 4545.5 at 2025.0, SV of g(1,0) 12.6 nT/yr; g(1,0) = -31543 at 1900.0.
    #[test]
    fn embedded_table_has_the_published_values() {
        let c = coefficients().unwrap();
        assert_eq!(c.epochs.len(), 26);
        assert_eq!((c.epochs[0], c.epochs[25]), (1900.0, 2025.0));
        assert_eq!(c.g[25][1][0], -29350.0);
        assert_eq!(c.g[25][1][1], -1410.3);
        assert_eq!(c.h[25][1][1], 4545.5);
        assert_eq!(c.sv_g[1][0], 12.6);
        assert_eq!(c.g[0][1][0], -31543.0);
        // Degrees 11-13 start in 2000; the SV stops at degree 8.
        assert_eq!(c.g[19][13][13], 0.0);
        assert_eq!(c.sv_g[9][0], 0.0);
        assert_eq!(TABLE.lines().count(), 199);
    }

    /// The centred-dipole (geomagnetic) north pole from g(1,0), g(1,1),
    /// h(1,1), geocentric, as listed by WHOI's deep-tow group from the
    /// DGRF models (0.01 degree rounding). Their 2020 entry predates the
    /// definitive 2020 model and is left out.
    #[test]
    fn dipole_pole_matches_published_geomagnetic_pole() {
        let published = [
            (1900.0, 78.61, -68.79),
            (1950.0, 78.47, -68.85),
            (1980.0, 78.81, -70.76),
            (2000.0, 79.54, -71.57),
        ];
        for (year, lat, lon) in published {
            let (g, h) = coefficients().unwrap().at(year).unwrap();
            let m0 = (g[1][0].powi(2) + g[1][1].powi(2) + h[1][1].powi(2)).sqrt();
            let plat = 90.0 - (-g[1][0] / m0).acos().to_degrees();
            let plon = (-h[1][1]).atan2(-g[1][1]).to_degrees();
            assert!(
                (plat - lat).abs() < 0.006 && (plon - lon).abs() < 0.006,
                "{year}: {plat} {plon}"
            );
        }
    }

    #[test]
    fn malformed_tables_are_errors_with_line_numbers() {
        let e = parse_table("g/h n m 1900.0 1905.0 SV\ng 1 0 1 2\n")
            .err()
            .unwrap();
        assert!(
            matches!(e, CompassError::CoefficientTable { line: 2, .. }),
            "{e}"
        );
        let e = parse_table("g 1 0 1 2 3\n").err().unwrap();
        assert!(e.to_string().contains("before the g/h header"), "{e}");
    }
}
