//! Text exports for LDEO and ODV users (`docs/products.md`): the `.lad`
//! profile of each cast and the ODV spreadsheet of the cruise, both of the
//! final profile. The CSV tables stay the interchange contract.

use std::fmt::Write as _;

use crate::products::{CastProduct, CruiseProduct, VelocityProfile};

/// A number with `decimals` places, `NaN` when missing.
fn fixed(x: f64, decimals: usize) -> String {
    if x.is_finite() {
        format!("{:.*}", decimals, x + 0.0)
    } else {
        "NaN".to_string()
    }
}

/// The velocity error of a level: the rms of the two components' standard
/// errors, `sqrt((u_err^2 + v_err^2) / 2)`, m/s (one column, as LDEO's).
fn error_m_s(p: &VelocityProfile, i: usize) -> f64 {
    let (eu, ev) = (p.u_err_m_s[i], p.v_err_m_s[i]);
    (0.5 * (eu * eu + ev * ev)).sqrt()
}

fn samples(p: &VelocityProfile, i: usize) -> String {
    p.n_samples
        .get(i)
        .map_or_else(|| "NaN".to_string(), |n| n.to_string())
}

/// `lad/<cast>.lad`: a header of `# key = value` lines (cruise, cast,
/// start, end, lat, lon, bottom depth, max depth, declination, heading
/// correction, software), a `# columns:` line, then one line per level:
/// depth (m), u, v, error (m/s), samples. `None` without a final profile.
pub fn lad(cast: &CastProduct) -> Option<String> {
    let p = cast.profiles.combined.as_ref()?;
    let mut s = String::from("# LADCP velocity profile, LDEO-style .lad (ladcp)\n");
    let heading = cast.provenance.heading.as_ref().map_or_else(
        || "none".to_string(),
        |h| {
            format!(
                "{} A {} B {} degrees, {}",
                h.model,
                fixed(h.a_deg, 3),
                fixed(h.b_deg, 3),
                if h.applied { "applied" } else { "not applied" }
            )
        },
    );
    for (key, value) in [
        ("cruise", cast.cruise.clone()),
        ("cast", cast.id.clone()),
        ("start_time", cast.start.to_iso8601_millis()),
        ("end_time", cast.end.to_iso8601_millis()),
        ("lat_deg", fixed(cast.lat_deg, 6)),
        ("lon_deg", fixed(cast.lon_deg, 6)),
        ("bottom_depth_m", fixed(cast.bottom_depth_m, 1)),
        ("max_depth_m", fixed(cast.max_depth_m, 1)),
        ("declination_deg", fixed(cast.declination_deg, 3)),
        ("heading_correction", heading),
        ("software", format!("ladcp {}", env!("CARGO_PKG_VERSION"))),
    ] {
        let _ = writeln!(s, "# {key} = {value}");
    }
    s.push_str("# columns: depth_m u_m_s v_m_s err_m_s samples\n");
    for i in 0..p.len() {
        let _ = writeln!(
            s,
            "{:>8} {:>9} {:>9} {:>8} {:>6}",
            fixed(p.depth_m[i], 1),
            fixed(p.u_m_s[i], 4),
            fixed(p.v_m_s[i], 4),
            fixed(error_m_s(p, i), 4),
            samples(p, i)
        );
    }
    Some(s)
}

/// The columns of the ODV spreadsheet, in order.
pub const ODV_COLUMNS: [&str; 13] = [
    "Cruise",
    "Station",
    "Type",
    "yyyy-mm-ddThh:mm:ss.sss",
    "Longitude [degrees_east]",
    "Latitude [degrees_north]",
    "Bot. Depth [m]",
    "Depth [m]",
    "U [m/s]",
    "V [m/s]",
    "U error [m/s]",
    "V error [m/s]",
    "Samples",
];

/// `odv/<cruise>.txt`: an ODV generic spreadsheet (tab-separated, `//`
/// comment lines, one row per level of each cast's final profile, the
/// station metadata on every row, empty cells for missing values, type `C`,
/// the cast start as its time).
pub fn odv(cruise: &CruiseProduct) -> String {
    let mut s = format!(
        "//ODV spreadsheet of LADCP velocity profiles, cruise {}, written by ladcp {}\n//<DataType>Profiles</DataType>\n",
        cruise.name,
        env!("CARGO_PKG_VERSION")
    );
    s.push_str(&ODV_COLUMNS.join("\t"));
    s.push('\n');
    let cell = |x: f64, d: usize| {
        if x.is_finite() {
            format!("{:.*}", d, x + 0.0)
        } else {
            String::new()
        }
    };
    for c in &cruise.casts {
        let Some(p) = &c.profiles.combined else {
            continue;
        };
        let time = c.start.to_iso8601_millis();
        let time = time.trim_end_matches('Z');
        for i in 0..p.len() {
            let row = [
                cruise.name.clone(),
                c.id.clone(),
                "C".to_string(),
                time.to_string(),
                cell(c.lon_deg, 6),
                cell(c.lat_deg, 6),
                cell(c.bottom_depth_m, 1),
                cell(p.depth_m[i], 1),
                cell(p.u_m_s[i], 4),
                cell(p.v_m_s[i], 4),
                cell(p.u_err_m_s[i], 4),
                cell(p.v_err_m_s[i], 4),
                p.n_samples.get(i).map_or(String::new(), u32::to_string),
            ];
            s.push_str(&row.join("\t"));
            s.push('\n');
        }
    }
    s
}
