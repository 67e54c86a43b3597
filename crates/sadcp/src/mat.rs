//! A minimal MATLAB v5 reader for the CODAS `adp` structure.

use std::io::Read;

use flate2::read::ZlibDecoder;

use crate::{
    DEFAULT_DURATION_S, ReadError, SadcpCell, SadcpData, SadcpProfile, UtcTime, finish_cells,
    finish_diagnostics,
};

/// MAT v5 data types used here.
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
/// Largest decompressed element accepted (a guard against corrupt lengths).
const MAX_INFLATED_BYTES: u64 = 1 << 30;
/// MAT v5 array classes.
const CLASS_CHAR: u8 = 4;
const CLASS_STRUCT: u8 = 2;

/// A decoded MATLAB value (only what the `adp` structure holds).
enum Value {
    /// Numeric array: dimensions and values (column-major) as f64.
    Numeric(Vec<usize>, Vec<f64>),
    /// Character array as text.
    Text(String),
    /// 1 x 1 structure: field names and values.
    Struct(Vec<(String, Value)>),
    /// Anything else (cells, objects, sparse, struct arrays): skipped.
    Other,
}

impl Value {
    fn field(&self, name: &str) -> Option<&Value> {
        match self {
            Value::Struct(fields) => fields.iter().find(|(n, _)| n == name).map(|(_, v)| v),
            _ => None,
        }
    }
}

/// Read the CODAS MATLAB v5 product as delivered with WS1501: a structure
/// `adp` with `u`, `v` (cm/s, depth cell x profile, NaN for no data),
/// `depth` (m, one grid or one per profile), `lon`, `lat`, `tday` (decimal
/// day of the year, 0 at 1 January 00:00, end of each averaging interval),
/// and `notes` with `tday_info` (`"<year> decimal year day"`),
/// `velocity_units` (`cm/s` or `m/s`) and optionally `average_interval`
/// (`"<n> minutes"` or `"<n> seconds"`, default 300 s). Times are returned
/// as interval centres. Compressed (`miCOMPRESSED`) and plain elements,
/// either byte order; `name` is used in errors.
pub fn read_mat(bytes: &[u8], name: &str) -> Result<SadcpData, ReadError> {
    let err = |offset: usize, reason: String| ReadError::Mat {
        file: name.to_string(),
        offset,
        reason,
    };
    let big_endian = match bytes.get(126..128) {
        Some(b"IM") => false,
        Some(b"MI") => true,
        _ => {
            return Err(err(
                126,
                "not a MATLAB v5 file (no endian indicator)".into(),
            ));
        }
    };
    let mut adp = None;
    let mut at = 128;
    while at + 8 <= bytes.len() && adp.is_none() {
        let (kind, data, next) =
            element(bytes, at, big_endian).map_err(|(o, r)| err(o, r.to_string()))?;
        let inflated;
        let matrix = match kind {
            MI_COMPRESSED => {
                let mut out = Vec::new();
                ZlibDecoder::new(data)
                    .take(MAX_INFLATED_BYTES)
                    .read_to_end(&mut out)
                    .map_err(|e| err(at, format!("cannot inflate compressed element: {e}")))?;
                inflated = out;
                let (kind, data, _) = element(&inflated, 0, big_endian).map_err(|(o, r)| {
                    err(at, format!("byte {o} of the compressed element: {r}"))
                })?;
                (kind == MI_MATRIX).then_some(data)
            }
            MI_MATRIX => Some(data),
            _ => None,
        };
        if let Some(data) = matrix {
            let (var, value) = matrix_value(data, big_endian)
                .map_err(|(o, r)| err(at, format!("byte {o} of the variable: {r}")))?;
            if var == "adp" {
                adp = Some(value);
            }
        }
        at = next;
    }
    let adp = adp.ok_or_else(|| err(128, "no variable `adp`".into()))?;
    adp_profiles(&adp, name)
}

/// Turn the `adp` structure into profiles.
fn adp_profiles(adp: &Value, name: &str) -> Result<SadcpData, ReadError> {
    let bad = |variable: &str, reason: String| ReadError::Variable {
        file: name.to_string(),
        variable: variable.to_string(),
        reason,
    };
    let numeric = |field: &str| match adp.field(field) {
        Some(Value::Numeric(dims, data)) => Ok((dims.clone(), data.as_slice())),
        _ => Err(bad(
            &format!("adp.{field}"),
            "missing or not numeric".into(),
        )),
    };
    let note = |field: &str| match adp.field("notes").and_then(|n| n.field(field)) {
        Some(Value::Text(t)) => Some(t.trim().to_string()),
        _ => None,
    };
    let tday_info = note("tday_info").ok_or_else(|| {
        bad(
            "adp.notes.tday_info",
            "missing: the year of tday is unknown".into(),
        )
    })?;
    let year: i32 = tday_info
        .split_whitespace()
        .next()
        .and_then(|y| y.parse().ok())
        .ok_or_else(|| {
            bad(
                "adp.notes.tday_info",
                format!(
                    "'{}' does not start with a year",
                    ladcp_io::text::Excerpt(&tday_info)
                ),
            )
        })?;
    let scale = match note("velocity_units").as_deref() {
        Some("cm/s") => 0.01,
        Some("m/s") => 1.0,
        other => {
            return Err(bad(
                "adp.notes.velocity_units",
                format!("{other:?} is neither cm/s nor m/s"),
            ));
        }
    };
    let duration_s = match note("average_interval") {
        None => DEFAULT_DURATION_S,
        Some(text) => parse_interval(&text).ok_or_else(|| {
            bad(
                "adp.notes.average_interval",
                format!(
                    "'{}' is not '<n> minutes' or '<n> seconds'",
                    ladcp_io::text::Excerpt(&text)
                ),
            )
        })?,
    };
    let (u_dims, u) = numeric("u")?;
    let (_, v) = numeric("v")?;
    let (_, tday) = numeric("tday")?;
    let (_, lon) = numeric("lon")?;
    let (_, lat) = numeric("lat")?;
    let (_, depth) = numeric("depth")?;
    let n_time = tday.len();
    let n_cell = u_dims.first().copied().unwrap_or(0);
    if u_dims.len() != 2 || n_cell.checked_mul(n_time) != Some(u.len()) {
        return Err(bad(
            "adp.u",
            format!("dimensions {u_dims:?} are not depth cell x {n_time} profiles"),
        ));
    }
    for (field, len, want) in [
        ("v", v.len(), vec![u.len()]),
        ("lon", lon.len(), vec![n_time]),
        ("lat", lat.len(), vec![n_time]),
        ("depth", depth.len(), vec![n_cell, u.len()]),
    ] {
        if !want.contains(&len) {
            return Err(bad(
                &format!("adp.{field}"),
                format!("{len} values, expected {want:?}"),
            ));
        }
    }

    let mut data = SadcpData::default();
    for k in 0..n_time {
        if !tday[k].is_finite() {
            data.diagnostics.n_bad_time_profiles += 1;
            continue;
        }
        let mut cells = Vec::new();
        for j in 0..n_cell {
            let at = k * n_cell + j;
            let z = depth[if depth.len() == n_cell { j } else { at }];
            let (uu, vv) = (u[at] * scale, v[at] * scale);
            if !(z.is_finite() && uu.is_finite() && vv.is_finite()) {
                data.diagnostics.n_fill_cells += 1;
            } else if data
                .diagnostics
                .cell_plausible(k, j, [uu, vv], ["adp.u", "adp.v"])
            {
                cells.push(SadcpCell {
                    depth_m: z,
                    u_m_s: uu,
                    v_m_s: vv,
                });
            }
        }
        finish_cells(&mut cells)
            .map_err(|z| bad("adp.depth", format!("profile {k} has depth {z} m twice")))?;
        let mut profile = SadcpProfile {
            time: UtcTime::from_days_since_year_start(year, tday[k]) - 0.5 * duration_s,
            lat_deg: if lat[k].is_finite() { lat[k] } else { f64::NAN },
            lon_deg: if lon[k].is_finite() { lon[k] } else { f64::NAN },
            duration_s,
            cells,
        };
        if !data
            .diagnostics
            .profile_plausible(k, &mut profile, ["adp.tday", "adp.lat", "adp.lon"])
        {
            continue;
        }
        if let Some(prev) = data.profiles.last()
            && profile.time <= prev.time
        {
            return Err(bad(
                "adp.tday",
                format!("profile {k} does not follow the one before: times must increase"),
            ));
        }
        data.profiles.push(profile);
    }
    finish_diagnostics(&mut data);
    Ok(data)
}

/// `"<n> minutes"` or `"<n> seconds"` in seconds.
fn parse_interval(text: &str) -> Option<f64> {
    let mut words = text.split_whitespace();
    let n: f64 = words.next()?.parse().ok()?;
    let unit = match words.next()?.to_ascii_lowercase().as_str() {
        "minutes" | "minute" | "min" => 60.0,
        "seconds" | "second" | "sec" | "s" => 1.0,
        _ => return None,
    };
    (n > 0.0).then_some(n * unit)
}

type Fail = (usize, &'static str);

fn word(b: &[u8], at: usize, big_endian: bool) -> Result<u32, Fail> {
    let w: [u8; 4] = b
        .get(at..at + 4)
        .and_then(|w| w.try_into().ok())
        .ok_or((at, "truncated element tag"))?;
    Ok(if big_endian {
        u32::from_be_bytes(w)
    } else {
        u32::from_le_bytes(w)
    })
}

/// One data element at `at`: (type, data bytes, offset of the next element).
/// Small elements pack type and length into the first word; others are
/// padded to 8 bytes (compressed elements are not padded).
fn element(b: &[u8], at: usize, big_endian: bool) -> Result<(u32, &[u8], usize), Fail> {
    let first = word(b, at, big_endian)?;
    if first >> 16 != 0 {
        let n = (first >> 16) as usize;
        let data = b
            .get(at + 4..at + 4 + n)
            .ok_or((at, "truncated small element"))?;
        return Ok((first & 0xffff, data, at + 8));
    }
    let n = word(b, at + 4, big_endian)? as usize;
    let data = b
        .get(at + 8..at + 8 + n)
        .ok_or((at, "element runs past the end of the data"))?;
    let end = at + 8 + n;
    let next = if first == MI_COMPRESSED {
        end
    } else {
        end.div_ceil(8) * 8
    };
    Ok((first, data, next))
}

/// Numeric data of a MAT element type as f64.
fn numbers(kind: u32, data: &[u8], big_endian: bool) -> Result<Vec<f64>, &'static str> {
    macro_rules! decode {
        ($t:ty) => {{
            const N: usize = std::mem::size_of::<$t>();
            data.chunks_exact(N)
                .map(|c| {
                    let mut a = [0u8; N];
                    a.copy_from_slice(c);
                    let x = if big_endian {
                        <$t>::from_be_bytes(a)
                    } else {
                        <$t>::from_le_bytes(a)
                    };
                    x as f64
                })
                .collect()
        }};
    }
    Ok(match kind {
        1 => decode!(i8),
        2 => decode!(u8),
        3 => decode!(i16),
        4 => decode!(u16),
        5 => decode!(i32),
        6 => decode!(u32),
        7 => decode!(f32),
        9 => decode!(f64),
        12 => decode!(i64),
        13 => decode!(u64),
        _ => return Err("unsupported numeric data type"),
    })
}

/// Decode the body of an `miMATRIX` element: (name, value).
fn matrix_value(body: &[u8], big_endian: bool) -> Result<(String, Value), Fail> {
    let (_, flags, at) = element(body, 0, big_endian)?;
    let class = *flags
        .get(if big_endian { 3 } else { 0 })
        .ok_or((0, "no array flags"))?;
    let (kind, dims, at) = element(body, at, big_endian)?;
    let dims: Vec<usize> = numbers(kind, dims, big_endian)
        .map_err(|r| (at, r))?
        .into_iter()
        .map(|d| d as usize)
        .collect();
    let (_, name, mut at) = element(body, at, big_endian)?;
    let name = String::from_utf8_lossy(name).into_owned();
    let count = dims
        .iter()
        .try_fold(1_usize, |n, &d| n.checked_mul(d))
        .ok_or((0, "dimensions overflow"))?;
    let value = match class {
        CLASS_STRUCT if count == 1 => {
            let (kind, len, next) = element(body, at, big_endian)?;
            let len = numbers(kind, len, big_endian)
                .map_err(|r| (at, r))?
                .first()
                .map_or(0, |&l| l as usize);
            let (_, names, next) = element(body, next, big_endian)?;
            at = next;
            let mut fields = Vec::new();
            for field in names.chunks(len.max(1)) {
                let (kind, data, next) = element(body, at, big_endian)?;
                if kind != MI_MATRIX {
                    return Err((at, "struct field is not a matrix"));
                }
                let field_name = String::from_utf8_lossy(field)
                    .trim_end_matches('\0')
                    .to_string();
                let (_, value) =
                    matrix_value(data, big_endian).map_err(|(o, r)| (at + 8 + o, r))?;
                fields.push((field_name, value));
                at = next;
            }
            Value::Struct(fields)
        }
        CLASS_CHAR => {
            let (kind, data, _) = element(body, at, big_endian)?;
            let text = match kind {
                16 | 2 => String::from_utf8_lossy(data).into_owned(),
                _ => numbers(kind, data, big_endian)
                    .map_err(|r| (at, r))?
                    .into_iter()
                    .map(|c| char::from_u32(c as u32).unwrap_or('\u{fffd}'))
                    .collect(),
            };
            // Column-major: a 1 x n row reads in order; more rows are not needed here.
            Value::Text(text)
        }
        6..=15 => {
            let (kind, data, _) = element(body, at, big_endian)?;
            let values = numbers(kind, data, big_endian).map_err(|r| (at, r))?;
            if values.len() != count {
                return Err((at, "number of values does not match the dimensions"));
            }
            Value::Numeric(dims, values)
        }
        _ => Value::Other,
    };
    Ok((name, value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averaging_intervals_read_in_seconds() {
        assert_eq!(parse_interval("5 minutes"), Some(300.0));
        assert_eq!(parse_interval("120 seconds"), Some(120.0));
        assert_eq!(parse_interval("2.5 min"), Some(150.0));
        assert_eq!(parse_interval("5"), None);
        assert_eq!(parse_interval("0 minutes"), None);
        assert_eq!(parse_interval("five minutes"), None);
    }

    #[test]
    fn small_elements_pack_type_and_length_in_one_word() {
        // A 3-byte miINT8 small element, then a regular 2-byte one padded to 8.
        let b = [
            1, 0, 3, 0, 7, 8, 9, 0, //
            1, 0, 0, 0, 2, 0, 0, 0, 4, 5, 0, 0, 0, 0, 0, 0,
        ];
        let (kind, data, next) = element(&b, 0, false).unwrap();
        assert_eq!((kind, data, next), (1, &[7, 8, 9][..], 8));
        let (kind, data, next) = element(&b, 8, false).unwrap();
        assert_eq!((kind, data, next), (1, &[4, 5][..], 24));
        assert!(element(&b, 20, false).is_err());
    }
}
