//! A plausible synthetic cruise of products, computed from closed-form
//! fields, for tests and for `cargo run -p ladcp --example figures`.
//!
//! The ocean: a surface-intensified eastward jet over a weak northward
//! flow, u(z) = 0.25 exp(-z/400) + 0.04 cos(2 pi z/900) m/s and
//! v(z) = -0.05 + 0.12 exp(-z/700) m/s (with a small per-cast phase).
//! Down- and up-cast solutions differ from it by +-0.02 sin(z/150) m/s, the
//! shear method by a linear drift, bottom track covers the deepest 250 m.
//! The heading-error field of each cast is the hyperboloid
//! e(A, B) = sqrt(e0^2 + k^2 ((A - A0)^2 + (B - B0)^2)) with its minimum at
//! the cast's true (A0, B0); the raw field adds a deterministic ripple.
//! The correction amplitude grows towards the magnetic dip pole as
//! 2 + 15000 / distance_km degrees; the compass is swapped half-way (group
//! "2" has a different phase).

use ladcp::products::{
    AttitudeSeries, CastProduct, CruiseProduct, DiffStats, ErrorField, HeadingResult, Profiles,
    SadcpComparison, SadcpWindow, Table2Row, Track, VelocityProfile,
};
use ladcp_units::UtcTime;

/// A north dip pole position near 1997 (degrees): only for distances.
pub const DIP_POLE: (f64, f64) = (78.6, -104.0);

/// Great-circle distance on a sphere of radius 6371.2 km.
pub fn distance_km((lat1, lon1): (f64, f64), (lat2, lon2): (f64, f64)) -> f64 {
    let (p1, p2) = (lat1.to_radians(), lat2.to_radians());
    let s = ((p2 - p1) / 2.0).sin().powi(2)
        + p1.cos() * p2.cos() * ((lon2 - lon1).to_radians() / 2.0).sin().powi(2);
    2.0 * 6371.2 * s.sqrt().atan2((1.0 - s).sqrt())
}

/// True eastward velocity of cast `i` at depth `z_m`, m/s.
pub fn u_true(i: usize, z_m: f64) -> f64 {
    0.25 * (-z_m / 400.0).exp()
        + 0.04 * (2.0 * std::f64::consts::PI * z_m / 900.0 + 0.3 * i as f64).cos()
}

/// True northward velocity of cast `i` at depth `z_m`, m/s.
pub fn v_true(i: usize, z_m: f64) -> f64 {
    -0.05 + 0.12 * (-z_m / 700.0).exp() + 0.01 * (0.5 * i as f64).sin()
}

/// The true (A0, B0) of cast `i` of `n`, degrees, and its group.
pub fn true_ab(i: usize, n: usize, lat: f64, lon: f64) -> (f64, f64, &'static str) {
    let r = 2.0 + 15000.0 / distance_km((lat, lon), DIP_POLE);
    let (group, phase_deg) = if i < n / 2 { ("1", 35.0) } else { ("2", 160.0) };
    let phi = (phase_deg + 3.0 * i as f64).to_radians();
    // A sin H + B cos H = R sin(H + phi): A = R cos(phi), B = R sin(phi).
    (r * phi.cos(), r * phi.sin(), group)
}

/// The hyperboloid error field of a cast with its minimum at (a0, b0), m/s.
pub fn field_value(a: f64, b: f64, a0: f64, b0: f64) -> f64 {
    let (e0, k) = (0.03, 0.0025);
    (e0 * e0 + k * k * ((a - a0).powi(2) + (b - b0).powi(2))).sqrt()
}

fn profile(i: usize, depth_m: Vec<f64>, du: impl Fn(f64) -> f64, err: f64) -> VelocityProfile {
    let max = depth_m.last().copied().unwrap_or(1.0);
    VelocityProfile {
        u_m_s: depth_m.iter().map(|&z| u_true(i, z) + du(z)).collect(),
        v_m_s: depth_m.iter().map(|&z| v_true(i, z) - du(z)).collect(),
        u_err_m_s: depth_m.iter().map(|&z| err * (1.0 + z / max)).collect(),
        v_err_m_s: depth_m.iter().map(|&z| err * (1.0 + z / max)).collect(),
        n_samples: vec![],
        depth_m,
    }
}

fn window(i: usize, start: UtcTime, sign: f64) -> SadcpWindow {
    let depth_m: Vec<f64> = (0..28).map(|k| 25.0 + 10.0 * f64::from(k)).collect();
    let ripple = |z: f64| 0.008 * sign * (z / 37.0).sin();
    SadcpWindow {
        start,
        end: start + 1800.0,
        u_m_s: depth_m.iter().map(|&z| u_true(i, z) + ripple(z)).collect(),
        v_m_s: depth_m.iter().map(|&z| v_true(i, z) - ripple(z)).collect(),
        u_std_m_s: depth_m.iter().map(|&z| 0.015 + z / 20000.0).collect(),
        v_std_m_s: depth_m.iter().map(|&z| 0.012 + z / 20000.0).collect(),
        n: depth_m
            .iter()
            .map(|&z| if z > 250.0 { 4 } else { 6 })
            .collect(),
        depth_m,
    }
}

/// Cast `i` of a cruise of `n` casts; `grid_step_deg` sets the (A, B) grid.
pub fn cast(i: usize, n: usize, grid_step_deg: f64) -> CastProduct {
    let (lat, lon) = (58.0 + 0.6 * i as f64, -50.0 - 1.5 * i as f64);
    let start =
        UtcTime::from_ymd_hms(1997, 11, 3, 6, 0, 0.0).unwrap_or(UtcTime(0.0)) + 21600.0 * i as f64;
    let duration_s = 7200.0;
    let bottom = 1800.0 + 400.0 * (i as f64).sin();
    let max_depth = bottom - 12.0;
    let levels: Vec<f64> = (0..)
        .map(|k| 10.0 + 20.0 * f64::from(k))
        .take_while(|&z| z <= max_depth)
        .collect();
    let drift = |z: f64| 0.03 * (z / max_depth - 0.5);
    let bt_depths: Vec<f64> = levels
        .iter()
        .copied()
        .filter(|&z| z > max_depth - 250.0)
        .collect();

    let times: Vec<UtcTime> = (0..=720).map(|k| start + 10.0 * f64::from(k)).collect();
    let s: Vec<f64> = (0..=720).map(|k| f64::from(k) / 720.0).collect();
    let pi = std::f64::consts::PI;
    let track = Track {
        time: times.clone(),
        x_east_m: s
            .iter()
            .map(|&s| 350.0 * (pi * s).sin() + 120.0 * s)
            .collect(),
        y_north_m: s
            .iter()
            .map(|&s| -180.0 * (pi * s).sin() + 60.0 * (2.0 * pi * s).sin())
            .collect(),
    };
    let attitude = AttitudeSeries {
        time: times,
        heading_deg: (0..=720)
            .map(|k| {
                (f64::from(k) * 10.0 * 360.0 / 900.0 + 30.0 * (f64::from(k) / 13.0).sin())
                    .rem_euclid(360.0)
            })
            .collect(),
        pitch_deg: (0..=720)
            .map(|k| 1.0 + 3.0 * (2.0 * pi * f64::from(k) / 47.0).sin())
            .collect(),
        roll_deg: (0..=720)
            .map(|k| -0.5 + 2.5 * (2.0 * pi * f64::from(k) / 31.0).cos())
            .collect(),
    };

    let (a0, b0, _) = true_ab(i, n, lat, lon);
    let axis: Vec<f64> = (0..)
        .map(|k| -70.0 + grid_step_deg * f64::from(k))
        .take_while(|&x| x <= 70.0 + 1e-9)
        .collect();
    let nb = axis.len();
    let mut raw = Vec::with_capacity(nb * nb);
    let mut smoothed = Vec::with_capacity(nb * nb);
    for &a in &axis {
        for &b in &axis {
            let e = field_value(a, b, a0, b0);
            raw.push(e + 0.006 * ((a + 3.0 * i as f64) / 6.0).sin() * (b / 9.0).cos());
            smoothed.push(e + 0.001 * (a / 6.0).sin() * (b / 9.0).cos());
        }
    }
    let error_field = ErrorField {
        a_deg: axis.clone(),
        b_deg: axis,
        raw_m_s: raw,
        smoothed_m_s: smoothed,
        chosen_a_deg: a0,
        chosen_b_deg: b0,
        a_err_deg: 1.2 + 0.1 * (i % 3) as f64,
        b_err_deg: 1.6,
    };
    let (before, after) = comparisons(i, a0, b0);
    CastProduct {
        cruise: "SYN97".to_string(),
        id: format!("{:03}", i + 1),
        lat_deg: lat,
        lon_deg: lon,
        start,
        end: start + duration_s,
        max_depth_m: max_depth,
        bottom_depth_m: bottom,
        declination_deg: -25.0 + 0.4 * i as f64,
        notes: Vec::new(),
        profiles: Profiles {
            combined: Some(profile(i, levels.clone(), |_| 0.0, 0.01)),
            down: Some(profile(
                i,
                levels.clone(),
                |z| 0.02 * (z / 150.0).sin(),
                0.015,
            )),
            up: Some(profile(
                i,
                levels.clone(),
                |z| -0.02 * (z / 150.0).sin(),
                0.015,
            )),
            shear: Some(profile(i, levels, drift, 0.02)),
            bottom_track: Some(profile(i, bt_depths, |_| 0.005, 0.008)),
        },
        sadcp_start: Some(window(i, start - 1800.0, 1.0)),
        sadcp_end: Some(window(i, start + duration_s, -1.0)),
        track,
        attitude,
        error_field: Some(error_field),
        before: Some(before),
        after: Some(after),
        diagnostics: vec![("barotropic_final_u_m_s".into(), 0.1)],
        provenance: Default::default(),
        warnings: vec![],
    }
}

/// LADCP-SADCP comparison before and after: before, a velocity of 0.2 m/s
/// rotated by the mean heading error (about hypot(A0, B0) / 2 over the
/// headings sampled); after, a residual of 0.02 m/s.
fn comparisons(i: usize, a0: f64, b0: f64) -> (SadcpComparison, SadcpComparison) {
    let rot = (0.5 * a0.hypot(b0)).to_radians();
    let dir = (40.0 * i as f64).to_radians();
    let mag_before = 2.0 * 0.2 * (rot / 2.0).sin() + 0.02;
    let before = SadcpComparison {
        du_m_s: mag_before * dir.sin(),
        dv_m_s: mag_before * dir.cos(),
        err_m_s: mag_before,
        n_compared: 48,
    };
    let after = SadcpComparison {
        du_m_s: 0.02 * (dir + 1.0).sin(),
        dv_m_s: 0.02 * (dir + 1.0).cos(),
        err_m_s: 0.02 + 0.002 * (i % 4) as f64,
        n_compared: 48,
    };
    (before, after)
}

fn stats(rows: &[&HeadingResult], pick: fn(&HeadingResult) -> SadcpComparison) -> DiffStats {
    let n = rows.len() as f64;
    let c: Vec<SadcpComparison> = rows.iter().map(|h| pick(h)).collect();
    let mean = |f: fn(&SadcpComparison) -> f64| c.iter().map(f).sum::<f64>() / n;
    DiffStats {
        mean_du_m_s: mean(|c| c.du_m_s),
        mean_dv_m_s: mean(|c| c.dv_m_s),
        mean_magnitude_m_s: mean(|c| c.err_m_s),
        rms_du_m_s: mean(|c| c.du_m_s * c.du_m_s).sqrt(),
        rms_dv_m_s: mean(|c| c.dv_m_s * c.dv_m_s).sqrt(),
        n: rows.len() as u32,
    }
}

/// A cruise of `n` casts with heading results and Table 2 statistics.
pub fn cruise(n: usize, grid_step_deg: f64) -> CruiseProduct {
    let casts: Vec<CastProduct> = (0..n).map(|i| cast(i, n, grid_step_deg)).collect();
    let heading: Vec<HeadingResult> = casts
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (a, b, group) = true_ab(i, n, c.lat_deg, c.lon_deg);
            HeadingResult {
                cast: c.id.clone(),
                group: group.to_string(),
                a_deg: a,
                b_deg: b,
                amplitude_deg: a.hypot(b),
                phase_deg: b.atan2(a).to_degrees().rem_euclid(360.0),
                before: c.before.unwrap_or(SadcpComparison::NONE),
                after: c.after.unwrap_or(SadcpComparison::NONE),
                dip_pole_distance_km: distance_km((c.lat_deg, c.lon_deg), DIP_POLE),
                flags: if i % 7 == 3 {
                    vec!["little heading coverage".to_string()]
                } else {
                    Vec::new()
                },
                decision: "sinusoid applied (supported by the data)".to_string(),
            }
        })
        .collect();
    let mut table2 = Vec::new();
    for group in ["1", "2", "all"] {
        let rows: Vec<&HeadingResult> = heading
            .iter()
            .filter(|h| group == "all" || h.group == group)
            .collect();
        if !rows.is_empty() {
            table2.push(Table2Row {
                group: group.to_string(),
                before: stats(&rows, |h| h.before),
                after: stats(&rows, |h| h.after),
            });
        }
    }
    CruiseProduct {
        name: "SYN97".to_string(),
        casts,
        heading,
        table2,
        provenance: Default::default(),
    }
}
