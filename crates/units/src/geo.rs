//! The figure of the Earth, named once: the sphere of every great-circle
//! distance (IGRF's mean radius) and the WGS-84 ellipsoid of geodetic
//! coordinates (local radii of curvature, geodetic to geocentric).
//!
//! Positions are geodetic degrees, latitude north and longitude east.

/// Radius of the sphere of every great-circle distance, km: the IGRF
/// reference radius (the mean Earth radius of the geomagnetic model).
pub const EARTH_RADIUS_KM: f64 = 6371.2;

/// WGS-84 semi-major axis, m.
pub const WGS84_A_M: f64 = 6_378_137.0;

/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// WGS-84 first eccentricity squared, `f (2 - f)`, as published.
pub const WGS84_E2: f64 = 6.694_379_990_14e-3;

/// Great-circle distance (haversine) on the sphere of [`EARTH_RADIUS_KM`],
/// km, between two points in degrees; NaN if any input is not finite.
pub fn great_circle_distance_km(lat1_deg: f64, lon1_deg: f64, lat2_deg: f64, lon2_deg: f64) -> f64 {
    if ![lat1_deg, lon1_deg, lat2_deg, lon2_deg]
        .iter()
        .all(|x| x.is_finite())
    {
        return f64::NAN;
    }
    let (la, lb) = (lat1_deg.to_radians(), lat2_deg.to_radians());
    let dlat = lb - la;
    let dlon = (lon2_deg - lon1_deg).to_radians();
    let s = (dlat / 2.0).sin().powi(2) + la.cos() * lb.cos() * (dlon / 2.0).sin().powi(2);
    // atan2 keeps full precision up to antipodal points, where asin does not.
    2.0 * EARTH_RADIUS_KM * s.sqrt().atan2((1.0 - s).max(0.0).sqrt())
}

/// The WGS-84 radii of curvature at a latitude, m: meridional `M` (metres
/// per radian of latitude) and prime vertical `N` (`N cos(lat)` metres per
/// radian of longitude).
pub fn wgs84_radii_m(lat_deg: f64) -> (f64, f64) {
    let s = lat_deg.to_radians().sin();
    let w = 1.0 - WGS84_E2 * s * s;
    (
        WGS84_A_M * (1.0 - WGS84_E2) / (w * w.sqrt()),
        WGS84_A_M / w.sqrt(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quarter meridian is a quarter of the sphere's circumference; one
    /// degree of the equator is R pi / 180. Rounding only: 1e-9 km.
    #[test]
    fn distances_on_the_sphere() {
        let quarter = great_circle_distance_km(0.0, 10.0, 90.0, 10.0);
        assert!((quarter - EARTH_RADIUS_KM * std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let degree = great_circle_distance_km(0.0, -0.5, 0.0, 0.5);
        assert!((degree - EARTH_RADIUS_KM * std::f64::consts::PI / 180.0).abs() < 1e-9);
        // Antipodes: half the circumference, where an asin form loses digits.
        let half = great_circle_distance_km(30.0, 0.0, -30.0, 180.0);
        assert!((half - EARTH_RADIUS_KM * std::f64::consts::PI).abs() < 1e-9);
        // Along a parallel at 60 N the small-distance limit is cos(60)
        // times the arc (relative 1e-6: the chord-to-arc term is ~1e-9).
        let d = great_circle_distance_km(60.0, 0.0, 60.0, 0.01);
        let expected = EARTH_RADIUS_KM * 0.01_f64.to_radians() * 0.5;
        assert!((d - expected).abs() / expected < 1e-6);
        assert!(great_circle_distance_km(f64::NAN, 0.0, 0.0, 0.0).is_nan());
    }

    /// The published WGS-84 values: e^2 = f (2 - f) to the 12 digits given;
    /// at the equator M = a (1 - e^2) and N = a, at the pole M = N = a^2 / b.
    #[test]
    fn wgs84_radii_are_the_ellipsoids() {
        assert!((WGS84_E2 - WGS84_F * (2.0 - WGS84_F)).abs() < 1e-14);
        let (m, n) = wgs84_radii_m(0.0);
        assert!((n - WGS84_A_M).abs() < 1e-6);
        assert!((m - WGS84_A_M * (1.0 - WGS84_E2)).abs() < 1e-6);
        let (m, n) = wgs84_radii_m(90.0);
        let b = WGS84_A_M * (1.0 - WGS84_F);
        // a^2 / b; the published e^2 is rounded by 1e-15, nanometres here,
        // below the 1e-6 m tolerance.
        assert!((m - WGS84_A_M * WGS84_A_M / b).abs() < 1e-6, "{m}");
        assert!((n - m).abs() < 1e-6);
    }
}
