//! The (A, B) error fields of the heading search (`docs/products.md`):
//! one CF NetCDF-3 file per cruise, `fields/<cruise>.nc`, with dimensions
//! `(cast, a, b)`, and, only when `[output] field_csv = true`, the same
//! fields as CSV per cast (`fields/<cast>_raw.csv`, `_smoothed.csv`).
//!
//! The file: `cast(cast, cast_strlen)` the cast ids; `a(a)` and `b(b)` the
//! first-harmonic coefficients of the heading correction
//! `A sin H + B cos H` (degrees); `err_raw(cast, a, b)` the cast's own
//! criterion (mean LADCP - SADCP vector difference magnitude, m s-1) and
//! `err_smoothed(cast, a, b)` its running mean over neighbouring casts;
//! `chosen_a(cast)`, `chosen_b(cast)` the search's refined minimum. A cast
//! whose field was not computed is filled with `_FillValue`. Written
//! atomically, like every product.

use std::fmt::Write as _;
use std::io;
use std::path::Path;

use ladcp_gridopt::CastSearch;
use ladcp_gridopt::parts::Field;
use netcdf3::{DataSet, FileWriter, Version};

use crate::atomic::{OutputError, write_atomic_buffered, write_bytes_atomic};
use crate::layout::Layout;
use crate::netcdf::FILL_F64;

/// One cast's search, by id.
pub struct CastFields<'a> {
    /// The cast's id.
    pub id: &'a str,
    /// Its search (its fields, when computed, and its chosen point).
    pub search: &'a CastSearch,
}

/// The common axis of the casts' fields; the fields themselves must all
/// be on it.
fn common_axis<'a>(casts: &[CastFields<'a>]) -> Result<Option<&'a [f64]>, String> {
    let mut axis: Option<&[f64]> = None;
    for c in casts {
        for f in [&c.search.raw, &c.search.smoothed].into_iter().flatten() {
            match axis {
                None => axis = Some(&f.axis_deg),
                Some(a) if a == f.axis_deg.as_slice() => {}
                Some(_) => return Err(format!("cast {}: its field has another (A, B) grid", c.id)),
            }
            if f.values.len() != f.axis_deg.len().pow(2) {
                return Err(format!("cast {}: field size does not match its grid", c.id));
            }
        }
    }
    Ok(axis)
}

/// The data set of the error fields, and its variables' data.
struct Defined {
    ds: DataSet,
    f64s: Vec<(&'static str, Vec<f64>)>,
    ids: Vec<u8>,
}

fn define(
    cruise: &str,
    casts: &[CastFields<'_>],
    axis: &[f64],
) -> Result<Defined, netcdf3::error::InvalidDataSet> {
    let n = axis.len();
    let width = casts.iter().map(|c| c.id.len()).max().unwrap_or(1).max(1);
    let mut ds = DataSet::new();
    ds.add_fixed_dim("cast", casts.len())?;
    ds.add_fixed_dim("cast_strlen", width)?;
    ds.add_fixed_dim("a", n)?;
    ds.add_fixed_dim("b", n)?;
    ds.add_global_attr_string("Conventions", "CF-1.8")?;
    ds.add_global_attr_string(
        "title",
        format!("{cruise}: (A, B) heading-correction error fields of the LADCP-SADCP comparison"),
    )?;
    ds.add_global_attr_string(
        "history",
        format!("created by ladcp {}", env!("CARGO_PKG_VERSION")),
    )?;
    ds.add_var_u8("cast", &["cast", "cast_strlen"])?;
    ds.add_var_attr_string("cast", "long_name", "cast identifier")?;
    ds.add_var_attr_string("cast", "_Encoding", "utf-8")?;
    let mut ids = vec![0u8; casts.len() * width];
    for (chunk, c) in ids.chunks_mut(width).zip(casts) {
        chunk[..c.id.len()].copy_from_slice(c.id.as_bytes());
    }
    for (name, long_name) in [
        (
            "a",
            "coefficient A of the heading correction A sin(heading) + B cos(heading)",
        ),
        (
            "b",
            "coefficient B of the heading correction A sin(heading) + B cos(heading)",
        ),
    ] {
        ds.add_var_f64(name, &[name])?;
        ds.add_var_attr_string(name, "long_name", long_name)?;
        ds.add_var_attr_string(name, "units", "degree")?;
    }
    let mut data: Vec<(&'static str, Vec<f64>)> = vec![("a", axis.to_vec()), ("b", axis.to_vec())];
    let grid = |pick: fn(&CastSearch) -> Option<&Field>| {
        let mut v = Vec::with_capacity(casts.len() * n * n);
        for c in casts {
            match pick(c.search) {
                Some(f) => v.extend_from_slice(&f.values),
                None => v.resize(v.len() + n * n, FILL_F64),
            }
        }
        v.iter_mut().for_each(|x| {
            if !x.is_finite() {
                *x = FILL_F64;
            }
        });
        v
    };
    for (name, long_name, pick) in [
        (
            "err_raw",
            "mean LADCP - SADCP vector difference magnitude of the cast alone",
            (|s: &CastSearch| s.raw.as_ref()) as fn(&CastSearch) -> Option<&Field>,
        ),
        (
            "err_smoothed",
            "mean LADCP - SADCP vector difference magnitude, running mean over neighbouring casts",
            |s: &CastSearch| s.smoothed.as_ref(),
        ),
    ] {
        ds.add_var_f64(name, &["cast", "a", "b"])?;
        ds.add_var_attr_string(name, "long_name", long_name)?;
        ds.add_var_attr_string(name, "units", "m s-1")?;
        ds.add_var_attr_f64(name, "_FillValue", vec![FILL_F64])?;
        ds.add_var_attr_string(name, "coordinates", "cast")?;
        data.push((name, grid(pick)));
    }
    for (name, long_name, pick) in [
        (
            "chosen_a",
            "coefficient A chosen by the search (refined minimum of err_smoothed)",
            (|s: &CastSearch| s.a_deg) as fn(&CastSearch) -> f64,
        ),
        (
            "chosen_b",
            "coefficient B chosen by the search (refined minimum of err_smoothed)",
            |s: &CastSearch| s.b_deg,
        ),
    ] {
        ds.add_var_f64(name, &["cast"])?;
        ds.add_var_attr_string(name, "long_name", long_name)?;
        ds.add_var_attr_string(name, "units", "degree")?;
        ds.add_var_attr_f64(name, "_FillValue", vec![FILL_F64])?;
        let v = casts
            .iter()
            .map(|c| {
                let x = pick(c.search);
                if c.search.smoothed.is_some() && x.is_finite() {
                    x
                } else {
                    FILL_F64
                }
            })
            .collect();
        data.push((name, v));
    }
    Ok(Defined {
        ds,
        f64s: data,
        ids,
    })
}

fn io_err(e: netcdf3::error::WriteError) -> io::Error {
    match e {
        netcdf3::error::WriteError::IOErrorKind(kind) => io::Error::from(kind),
        other => io::Error::other(format!("netcdf writer: {other:?}")),
    }
}

/// Writes the error fields of `casts` to `path` (atomically). Nothing is
/// written when no cast has a field.
pub fn write_netcdf(
    path: &Path,
    cruise: &str,
    casts: &[CastFields<'_>],
) -> Result<(), OutputError> {
    let nc_error = |message: String| OutputError::NetCdf {
        path: path.to_path_buf(),
        message,
    };
    let Some(axis) = common_axis(casts).map_err(nc_error)? else {
        return Ok(());
    };
    let Defined { ds, f64s, ids } =
        define(cruise, casts, axis).map_err(|e| nc_error(format!("{e:?}")))?;
    let name = path.to_string_lossy().into_owned();
    write_atomic_buffered(path, |out| {
        let mut w = FileWriter::open_seek_write(&name, Box::new(out)).map_err(io_err)?;
        w.set_def(&ds, Version::Classic, 0).map_err(io_err)?;
        w.write_var_u8("cast", &ids).map_err(io_err)?;
        for (var, values) in &f64s {
            w.write_var_f64(var, values).map_err(io_err)?;
        }
        w.close().map_err(io_err)
    })
}

/// One field as CSV: `a_deg,b_deg,err_m_s`, A slow and B fast.
fn field_csv(f: &Field) -> String {
    let mut t = String::from("a_deg,b_deg,err_m_s\n");
    let n = f.axis_deg.len();
    for (idx, v) in f.values.iter().enumerate() {
        let _ = write!(t, "{},{},", f.axis_deg[idx / n], f.axis_deg[idx % n]);
        if v.is_finite() {
            let _ = writeln!(t, "{v:.6}");
        } else {
            t.push('\n');
        }
    }
    t
}

/// Writes `fields/<cast>_raw.csv` and `fields/<cast>_smoothed.csv` of every
/// cast with a field.
pub fn write_csv(out: &Layout, casts: &[CastFields<'_>]) -> Result<(), OutputError> {
    for c in casts {
        for (name, f) in [("raw", &c.search.raw), ("smoothed", &c.search.smoothed)] {
            if let Some(f) = f {
                write_bytes_atomic(&out.field_csv(c.id, name)?, field_csv(f).as_bytes())?;
            }
        }
    }
    Ok(())
}
