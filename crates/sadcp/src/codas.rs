//! CODAS short-form NetCDF-3: the reader and the writer.

use std::cell::RefCell;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::rc::Rc;

use netcdf3::{DataSet, DataVector, FileReader, FileWriter, Version};

use crate::{
    DEFAULT_DURATION_S, ReadError, SadcpCell, SadcpData, SadcpProfile, UtcTime, WriteError,
    finish_cells, finish_diagnostics,
};

/// CODAS fill value for missing data.
const CODAS_FILL: f64 = 1e38;
/// Values at or beyond this magnitude are fill, whatever the attributes say.
const FILL_THRESHOLD: f64 = 1e37;

/// Read a CODAS short-form NetCDF-3 file (`name` is used in errors).
///
/// Dimensions `time` and `depth_cell`; variables `time` (its `units`
/// attribute `"<unit> since <date>"` gives the base; days in CODAS), `lon`,
/// `lat` (`time`), `depth` (`time, depth_cell`, or `depth_cell` for one grid),
/// `u`, `v` (`time, depth_cell`), optional `pflag` (nonzero = rejected) and
/// `ensemble_seconds` (one value per profile, or equal values per
/// configuration; 300 s when absent).
/// A value is missing when it is NaN, at least 1e37 in magnitude (CODAS
/// writes 1e38), or equal to the variable's `_FillValue`/`missing_value`.
/// Time stamps mark the end of each interval and are returned as centres.
pub fn read_codas_nc(bytes: &[u8], name: &str) -> Result<SadcpData, ReadError> {
    check_header(bytes).map_err(|(offset, what)| ReadError::NotNetcdf {
        file: name.to_string(),
        reason: format!("byte {offset}: {what}"),
    })?;
    let mut reader = FileReader::open_seek_read(name, Box::new(Cursor::new(bytes.to_vec())))
        .map_err(|e| ReadError::NotNetcdf {
            file: name.to_string(),
            reason: format!("{e}"),
        })?;
    let bad = |variable: &str, reason: String| ReadError::Variable {
        file: name.to_string(),
        variable: variable.to_string(),
        reason,
    };
    let ds = reader.data_set();
    let dim = |d: &str| {
        ds.dim_size(d)
            .ok_or_else(|| bad(d, format!("no dimension `{d}`")))
    };
    let n_time = dim("time")?;
    let n_cell = dim("depth_cell")?;
    let units = ds
        .get_var_attr_as_string("time", "units")
        .ok_or_else(|| bad("time", "no `units` attribute".to_string()))?;
    let (base, unit_s) = parse_time_units(&units).ok_or_else(|| {
        bad(
            "time",
            format!(
                "units '{}' are not '<days|hours|minutes|seconds> since <date>'",
                ladcp_io::text::Excerpt(&units)
            ),
        )
    })?;
    let fills: Vec<(&str, Vec<f64>)> = ["time", "lon", "lat", "depth", "u", "v"]
        .into_iter()
        .map(|v| (v, fill_values(ds, v)))
        .collect();
    let present = ds.get_var_names();
    let has = |v: &str| present.iter().any(|p| p == v);
    let (has_pflag, has_seconds) = (has("pflag"), has("ensemble_seconds"));

    let mut var = |v: &str, lens: &[usize]| -> Result<Vec<f64>, ReadError> {
        if !has(v) {
            return Err(bad(v, "missing".to_string()));
        }
        let data = reader
            .read_var(v)
            .map_err(|e| bad(v, format!("cannot read: {e}")))?;
        let values = to_f64(data);
        if !lens.is_empty() && !lens.contains(&values.len()) {
            return Err(bad(
                v,
                format!("expected {lens:?} values, found {}", values.len()),
            ));
        }
        Ok(values)
    };
    let grid = n_time
        .checked_mul(n_cell)
        .ok_or_else(|| bad("depth_cell", format!("{n_time} x {n_cell} cells overflow")))?;
    let time = var("time", &[n_time])?;
    let lon = var("lon", &[n_time])?;
    let lat = var("lat", &[n_time])?;
    let depth = var("depth", &[grid, n_cell])?;
    let u = var("u", &[grid])?;
    let v = var("v", &[grid])?;
    let pflag = if has_pflag {
        Some(var("pflag", &[grid])?)
    } else {
        None
    };
    let seconds = if has_seconds {
        let s = var("ensemble_seconds", &[])?;
        durations(s, n_time).map_err(|reason| bad("ensemble_seconds", reason))?
    } else {
        vec![DEFAULT_DURATION_S]
    };

    let missing = |v: &str, x: f64| {
        !x.is_finite()
            || x.abs() >= FILL_THRESHOLD
            || fills.iter().any(|(name, f)| *name == v && f.contains(&x))
    };
    let mut data = SadcpData::default();
    for k in 0..n_time {
        if missing("time", time[k]) {
            data.diagnostics.n_bad_time_profiles += 1;
            continue;
        }
        let duration_s = seconds[if seconds.len() == 1 { 0 } else { k }];
        let end = base + time[k] * unit_s;
        let position = |x: f64, v: &str| if missing(v, x) { f64::NAN } else { x };
        let mut cells = Vec::new();
        for j in 0..n_cell {
            let at = k * n_cell + j;
            let z = depth[if depth.len() == n_cell { j } else { at }];
            if pflag.as_ref().is_some_and(|p| p[at] != 0.0) {
                data.diagnostics.n_flagged_cells += 1;
            } else if missing("depth", z) || missing("u", u[at]) || missing("v", v[at]) {
                data.diagnostics.n_fill_cells += 1;
            } else if data
                .diagnostics
                .cell_plausible(k, j, [u[at], v[at]], ["u", "v"])
            {
                cells.push(SadcpCell {
                    depth_m: z,
                    u_m_s: u[at],
                    v_m_s: v[at],
                });
            }
        }
        finish_cells(&mut cells)
            .map_err(|z| bad("depth", format!("profile {k} has depth {z} m twice")))?;
        let mut profile = SadcpProfile {
            time: end - 0.5 * duration_s,
            lat_deg: position(lat[k], "lat"),
            lon_deg: position(lon[k], "lon"),
            duration_s,
            cells,
        };
        if !data
            .diagnostics
            .profile_plausible(k, &mut profile, ["time", "lat", "lon"])
        {
            continue;
        }
        if let Some(prev) = data.profiles.last()
            && profile.time <= prev.time
        {
            return Err(bad(
                "time",
                format!(
                    "profile {k} at {} does not follow {}: times must increase",
                    profile.time, prev.time
                ),
            ));
        }
        data.profiles.push(profile);
    }
    finish_diagnostics(&mut data);
    Ok(data)
}

/// The profiles' durations from `ensemble_seconds`: one per profile, or one
/// per configuration (`num_configs`), which must then agree (returned as
/// one value): the file does not say which profile used which. Else why
/// not.
fn durations(s: Vec<f64>, n_time: usize) -> Result<Vec<f64>, String> {
    if let Some(bad_s) = s.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        return Err(format!("{bad_s} is not a positive duration"));
    }
    match s.first() {
        _ if s.len() == n_time => Ok(s),
        Some(&first) if s.iter().all(|&x| x == first) => Ok(vec![first]),
        _ => Err(format!(
            "{} differing values for {n_time} profiles: which applies where is unknown",
            s.len()
        )),
    }
}

/// Walks a NetCDF-3 header and checks that every count it declares fits in
/// the bytes that follow, and every fixed-size variable in the file: the
/// `netcdf3` crate sizes vectors from these counts before reading, so a
/// corrupt one would otherwise allocate far more than the input holds.
/// Errors are (byte offset, what is wrong).
fn check_header(b: &[u8]) -> Result<(), (usize, &'static str)> {
    let n = b.len();
    let word = |at: usize| -> Result<usize, (usize, &'static str)> {
        b.get(at..at + 4)
            .map(|w| u32::from_be_bytes([w[0], w[1], w[2], w[3]]) as usize)
            .ok_or((at, "header ends early"))
    };
    let version = match b.get(..4) {
        Some([b'C', b'D', b'F', v @ (1 | 2)]) => *v,
        _ => return Err((0, "not a NetCDF-3 classic or 64-bit-offset file")),
    };
    // A count of `k` items of at least `min` bytes each must fit in the rest.
    let count = |at: usize, min: usize| -> Result<usize, (usize, &'static str)> {
        let k = word(at)?;
        if k.saturating_mul(min) > n.saturating_sub(at + 4) {
            return Err((at, "count larger than the file"));
        }
        Ok(k)
    };
    let padded = |len: usize| len.div_ceil(4) * 4;
    let name = |at: usize| -> Result<usize, (usize, &'static str)> {
        let len = count(at, 1)?;
        Ok(at + 4 + padded(len))
    };
    let type_size = |t: usize, at: usize| match t {
        1 | 2 => Ok(1),
        3 => Ok(2),
        4 | 5 => Ok(4),
        6 => Ok(8),
        _ => Err((at, "unknown data type")),
    };
    let attrs = |mut at: usize| -> Result<usize, (usize, &'static str)> {
        let k = count(at + 4, 12)?;
        at += 8;
        for _ in 0..k {
            at = name(at)?;
            let size = type_size(word(at)?, at)?;
            let values = count(at + 4, size)?;
            at += 8 + padded(values * size);
        }
        Ok(at)
    };
    // Dimensions: lengths kept to size the variables.
    let k = count(12, 8)?;
    let mut at = 16;
    let mut dims = Vec::with_capacity(k);
    for _ in 0..k {
        at = name(at)?;
        dims.push(word(at)?);
        at += 4;
    }
    at = attrs(at)?;
    let k = count(at + 4, 24)?;
    at += 8;
    for _ in 0..k {
        at = name(at)?;
        let rank = count(at, 4)?;
        let mut elements: usize = 1;
        let mut record = false;
        for j in 0..rank {
            let id = word(at + 4 + 4 * j)?;
            match dims.get(id) {
                Some(0) if j == 0 => record = true,
                Some(&len) => elements = elements.saturating_mul(len),
                None => return Err((at + 4 + 4 * j, "dimension id out of range")),
            }
        }
        at = attrs(at + 4 + 4 * rank)?;
        let size = type_size(word(at)?, at)?;
        let begin = if version == 1 {
            word(at + 8)?
        } else {
            word(at + 8)?.saturating_mul(1 << 32) | word(at + 12)?
        };
        if !record && begin.saturating_add(elements.saturating_mul(size)) > n {
            return Err((at, "variable extends past the end of the file"));
        }
        at += if version == 1 { 12 } else { 16 };
    }
    Ok(())
}

/// `"<unit> since <date>"` as (base time, seconds per unit).
fn parse_time_units(units: &str) -> Option<(UtcTime, f64)> {
    let (unit, date) = units.trim().split_once(" since ")?;
    let unit_s = match unit.trim().to_ascii_lowercase().as_str() {
        "days" | "day" | "d" => 86_400.0,
        "hours" | "hour" | "h" => 3600.0,
        "minutes" | "minute" | "min" => 60.0,
        "seconds" | "second" | "s" => 1.0,
        _ => return None,
    };
    Some((UtcTime::parse_iso8601(date).ok()?, unit_s))
}

/// The `_FillValue` and `missing_value` attributes of a variable, as f64.
fn fill_values(ds: &DataSet, var: &str) -> Vec<f64> {
    let mut out = Vec::new();
    for attr in ["_FillValue", "missing_value"] {
        if let Some(a) = ds.get_var_attr(var, attr) {
            let values: Vec<f64> = if let Some(x) = a.get_f32() {
                x.iter().map(|&x| f64::from(x)).collect()
            } else if let Some(x) = a.get_f64() {
                x.to_vec()
            } else if let Some(x) = a.get_i32() {
                x.iter().map(|&x| f64::from(x)).collect()
            } else if let Some(x) = a.get_i16() {
                x.iter().map(|&x| f64::from(x)).collect()
            } else if let Some(x) = a.get_i8() {
                x.iter().map(|&x| f64::from(x)).collect()
            } else {
                Vec::new()
            };
            out.extend(values);
        }
    }
    out
}

fn to_f64(data: DataVector) -> Vec<f64> {
    match data {
        DataVector::I8(x) => x.into_iter().map(f64::from).collect(),
        DataVector::U8(x) => x.into_iter().map(f64::from).collect(),
        DataVector::I16(x) => x.into_iter().map(f64::from).collect(),
        DataVector::I32(x) => x.into_iter().map(f64::from).collect(),
        DataVector::F32(x) => x.into_iter().map(f64::from).collect(),
        DataVector::F64(x) => x,
    }
}

/// A growable in-memory file the NetCDF writer can own and we can read back.
#[derive(Clone, Default)]
struct SharedBuffer(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Write for SharedBuffer {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for SharedBuffer {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

/// The CODAS short-form data set (dimensions, variables, attributes) that
/// [`write_codas_nc`] fills.
fn codas_definition(
    n_time: usize,
    n_cell: usize,
    yearbase: i32,
    cruise_id: &str,
    sonar: &str,
    one_config: bool,
) -> Result<DataSet, WriteError> {
    let nc = |e: netcdf3::InvalidDataSet| WriteError::Netcdf(format!("{e}"));
    let mut ds = DataSet::new();
    ds.add_fixed_dim("time", n_time).map_err(nc)?;
    ds.add_fixed_dim("depth_cell", n_cell).map_err(nc)?;
    ds.add_global_attr_string("cruise_id", cruise_id)
        .map_err(nc)?;
    ds.add_global_attr_string("sonar", sonar).map_err(nc)?;
    ds.add_global_attr_i32("yearbase", vec![yearbase])
        .map_err(nc)?;
    ds.add_global_attr_string("Conventions", "COARDS")
        .map_err(nc)?;
    let cells = ["time", "depth_cell"];
    for (var, long_name) in [
        ("u", "Zonal velocity component"),
        ("v", "Meridional velocity component"),
    ] {
        ds.add_var_f32(var, &cells).map_err(nc)?;
        ds.add_var_attr_string(var, "units", "meter second-1")
            .map_err(nc)?;
        ds.add_var_attr_string(var, "long_name", long_name)
            .map_err(nc)?;
        ds.add_var_attr_f32(var, "_FillValue", vec![1e38])
            .map_err(nc)?;
        ds.add_var_attr_f32(var, "missing_value", vec![1e38])
            .map_err(nc)?;
    }
    ds.add_var_f32("depth", &cells).map_err(nc)?;
    ds.add_var_attr_string("depth", "units", "meter")
        .map_err(nc)?;
    ds.add_var_attr_string("depth", "long_name", "Depth")
        .map_err(nc)?;
    ds.add_var_attr_string("depth", "positive", "down")
        .map_err(nc)?;
    ds.add_var_attr_f32("depth", "_FillValue", vec![1e38])
        .map_err(nc)?;
    ds.add_var_i8("pflag", &cells).map_err(nc)?;
    ds.add_var_attr_string("pflag", "long_name", "Editing flags")
        .map_err(nc)?;
    ds.add_var_f64("time", &["time"]).map_err(nc)?;
    ds.add_var_attr_string(
        "time",
        "units",
        format!("days since {yearbase:04}-01-01 00:00:00"),
    )
    .map_err(nc)?;
    ds.add_var_attr_string(
        "time",
        "long_name",
        "Decimal day (end of averaging interval)",
    )
    .map_err(nc)?;
    ds.add_var_attr_string("time", "standard_name", "time")
        .map_err(nc)?;
    ds.add_var_attr_string("time", "calendar", "proleptic_gregorian")
        .map_err(nc)?;
    for (var, units, standard_name) in [
        ("lon", "degrees_east", "longitude"),
        ("lat", "degrees_north", "latitude"),
    ] {
        ds.add_var_f64(var, &["time"]).map_err(nc)?;
        ds.add_var_attr_string(var, "units", units).map_err(nc)?;
        ds.add_var_attr_string(var, "standard_name", standard_name)
            .map_err(nc)?;
        ds.add_var_attr_f64(var, "_FillValue", vec![CODAS_FILL])
            .map_err(nc)?;
    }
    if one_config {
        ds.add_fixed_dim("num_configs", 1).map_err(nc)?;
        ds.add_var_f64("ensemble_seconds", &["num_configs"])
            .map_err(nc)?;
    } else {
        ds.add_var_f64("ensemble_seconds", &["time"]).map_err(nc)?;
    }
    ds.add_var_attr_string("ensemble_seconds", "units", "s")
        .map_err(nc)?;
    Ok(ds)
}

/// Write profiles as a CODAS short-form NetCDF-3 classic file, the form
/// [`read_codas_nc`] reads.
///
/// `time` is written in days since `<yearbase>-01-01 00:00:00`, stamped at
/// the end of each interval (centre + `duration_s / 2`); `depth_cell` is the
/// largest number of cells of any profile, shorter profiles padded with the
/// fill value 1e38 (`pflag` 0); `u`, `v`, `depth` are `f32`; missing
/// positions are written as fill. `ensemble_seconds` is one value
/// (dimension `num_configs` = 1) when all profiles share a duration, else one
/// per profile. Global attributes `cruise_id`, `sonar`, `yearbase`,
/// `Conventions`.
pub fn write_codas_nc(
    data: &SadcpData,
    yearbase: i32,
    cruise_id: &str,
    sonar: &str,
) -> Result<Vec<u8>, WriteError> {
    let n_time = data.profiles.len();
    if n_time == 0 {
        return Err(WriteError::Profile {
            index: 0,
            reason: "no profiles to write".into(),
        });
    }
    let n_cell = data
        .profiles
        .iter()
        .map(|p| p.cells.len())
        .max()
        .unwrap_or(0)
        .max(1);
    for (index, w) in data.profiles.windows(2).enumerate() {
        if w[1].time <= w[0].time {
            return Err(WriteError::Profile {
                index: index + 1,
                reason: "time does not increase".into(),
            });
        }
    }
    if let Some(index) = data
        .profiles
        .iter()
        .position(|p| !(p.time.0.is_finite() && p.duration_s.is_finite() && p.duration_s > 0.0))
    {
        return Err(WriteError::Profile {
            index,
            reason: "time or duration_s is not finite and positive".into(),
        });
    }
    let fill32 = |x: f64| if x.is_finite() { x as f32 } else { 1e38_f32 };
    let fill64 = |x: f64| if x.is_finite() { x } else { CODAS_FILL };
    let mut depth = vec![1e38_f32; n_time * n_cell];
    let mut u = depth.clone();
    let mut v = depth.clone();
    for (k, p) in data.profiles.iter().enumerate() {
        for (j, c) in p.cells.iter().enumerate() {
            depth[k * n_cell + j] = fill32(c.depth_m);
            u[k * n_cell + j] = fill32(c.u_m_s);
            v[k * n_cell + j] = fill32(c.v_m_s);
        }
    }
    let time: Vec<f64> = data
        .profiles
        .iter()
        .map(|p| (p.time + 0.5 * p.duration_s).days_since_year_start(yearbase))
        .collect();
    let lon: Vec<f64> = data.profiles.iter().map(|p| fill64(p.lon_deg)).collect();
    let lat: Vec<f64> = data.profiles.iter().map(|p| fill64(p.lat_deg)).collect();
    let seconds: Vec<f64> = data.profiles.iter().map(|p| p.duration_s).collect();
    let one_config = seconds.windows(2).all(|w| w[0] == w[1]);

    let ds = codas_definition(n_time, n_cell, yearbase, cruise_id, sonar, one_config)?;

    let buffer = SharedBuffer::default();
    let w = |e: netcdf3::WriteError| WriteError::Netcdf(format!("{e:?}"));
    let mut writer =
        FileWriter::open_seek_write("sadcp.nc", Box::new(buffer.clone())).map_err(w)?;
    writer.set_def(&ds, Version::Classic, 0).map_err(w)?;
    writer.write_var_f32("u", &u).map_err(w)?;
    writer.write_var_f32("v", &v).map_err(w)?;
    writer.write_var_f32("depth", &depth).map_err(w)?;
    writer
        .write_var_i8("pflag", &vec![0_i8; n_time * n_cell])
        .map_err(w)?;
    writer.write_var_f64("time", &time).map_err(w)?;
    writer.write_var_f64("lon", &lon).map_err(w)?;
    writer.write_var_f64("lat", &lat).map_err(w)?;
    let seconds = if one_config {
        vec![seconds.first().copied().unwrap_or(DEFAULT_DURATION_S)]
    } else {
        seconds
    };
    writer
        .write_var_f64("ensemble_seconds", &seconds)
        .map_err(w)?;
    writer.close().map_err(w)?;
    let bytes = buffer.0.borrow().get_ref().clone();
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_units_give_the_base_and_the_unit_length() {
        let base = UtcTime::from_ymd_hms(2015, 1, 1, 0, 0, 0.0).unwrap();
        assert_eq!(
            parse_time_units("days since 2015-01-01 00:00:00"),
            Some((base, 86_400.0))
        );
        assert_eq!(
            parse_time_units(" hours since 2015-01-01T06:00:00Z "),
            Some((base + 6.0 * 3600.0, 3600.0))
        );
        assert_eq!(
            parse_time_units("seconds since 2015-01-01"),
            Some((base, 1.0))
        );
        assert_eq!(parse_time_units("days"), None);
        assert_eq!(parse_time_units("weeks since 2015-01-01"), None);
        assert_eq!(parse_time_units("days since yesterday"), None);
    }
}
