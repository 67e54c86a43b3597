//! CF-1.8 and ACDD-1.3 NetCDF-3 classic files: one per cast and one for
//! the cruise (`docs/products.md`).
//!
//! # Both
//!
//! Global ACDD discovery attributes (`title`, `summary`, `keywords`,
//! `geospatial_*`, `time_coverage_*`, `date_created`, ...) and the
//! provenance: `software_version`, `input_files` (one line per file:
//! `role: path sha256:<hex>`), `configuration` (the effective
//! `cruise.toml`). Every data variable has its `coverage_content_type`.
//!
//! # Per cast (`write_cast`)
//!
//! Scalars `time` (cast start, with `time_bnds` = start and end), `lat`,
//! `lon`. The final profile on dimension `depth`: `depth`, `u`, `v`,
//! `u_err`, `v_err`, `n_samples` (bins per cell); each other profile `k`
//! (`down`, `up`, `shear`, `bt`) on its own dimension `depth_k`:
//! `depth_k`, `u_k`, `v_k`, `u_err_k`, `v_err_k` (and `n_samples_k` when
//! counted). Each SADCP window `w` (`sadcp_start`, `sadcp_end`) on
//! `depth_w`: `u_w`, `v_w`, `u_std_w`, `v_std_w`, `n_w`, with the window
//! centre in the scalar `time_w` and its limits in `time_w_bnds`. Global
//! attributes: the clock offset (`clock_offset_s`, `_method`,
//! `_correlation`), `magnetic_declination_deg` and `_model`, each head's
//! `instrument_<head>_serial_number`, `_frequency_khz`, `_setup`,
//! `editing_settings` and `editing_counts`, `sadcp_constraint` (the
//! SADCP-constrained final inversion in words, or `none`), the heading correction
//! (`heading_correction_model`, `_a_deg`, `_b_deg`, `_sigma_a_deg`,
//! `_sigma_b_deg`, `_flags`, `_applied`, `_why`), the chosen point of the
//! search (`heading_fit_chosen_a_deg`, ...), the comparison before and after
//! the correction (`comparison_before_err_m_s`, `_du_m_s`, `_dv_m_s`,
//! `_n_compared`, same with `after`), the profile diagnostics, and the
//! notes and warnings in `comment`. The (A, B) misfit fields are in
//! `fields/<cruise>.nc` (`crate::fields`) and the figures. Absent products are simply not in the
//! file.
//!
//! # Cruise (`write_cruise`)
//!
//! CF `featureType = "profile"`, orthogonal multidimensional layout:
//! dimensions `cast` and `depth` (a common regular grid, see
//! [`common_depth_grid`]); `cast(cast, cast_strlen)` the cast ids (`cf_role =
//! "profile_id"`, `_Encoding = "utf-8"`: xarray reads it as the string
//! index, `ds.sel(cast="004")`), `time`, `time_bnds`, `lat`, `lon`,
//! `max_depth`, `bottom_depth`, `declination`, the final profiles `u`, `v`,
//! `u_err`, `v_err`, `n_samples` (`cast`, `depth`), and the heading results
//! per cast (`group`, `heading_correction`, `coef_a`, `coef_b`,
//! `amplitude`, `phase`, `err_before`, `err_after`, `du_before`,
//! `dv_before`, `du_after`, `dv_after`, `n_compared_before`,
//! `n_compared_after`, `dip_pole_distance`), missing where a cast has none.
//! The per-cast values are auxiliary coordinates of the profiles.
//!
//! Missing values are written as the NetCDF default double fill value
//! [`FILL_F64`], declared in each variable's `_FillValue`. Times are
//! `seconds since 1970-01-01 00:00:00` (UTC, standard calendar). Every file
//! is written atomically.

use std::io;
use std::path::Path;

use ladcp_units::UtcTime;
use netcdf3::error::InvalidDataSet;
use netcdf3::{DataSet, FileWriter, Version};

use crate::atomic::{OutputError, write_atomic_buffered};
use crate::products::{
    CastProduct, CruiseProduct, ProfileKind, Provenance, SadcpComparison, SadcpWindow,
    VelocityProfile,
};

/// The fill value written for missing doubles (NetCDF's `NC_FILL_DOUBLE`).
pub const FILL_F64: f64 = netcdf3::NC_FILL_F64;

const TIME_UNITS: &str = "seconds since 1970-01-01 00:00:00";

/// A data set being defined, with the data to write once it is complete.
struct Nc {
    ds: DataSet,
    f64s: Vec<(String, Vec<f64>)>,
    i32s: Vec<(String, Vec<i32>)>,
    chars: Vec<(String, Vec<u8>)>,
}

/// Attributes of a variable: (name, text value).
type Attrs<'a> = &'a [(&'a str, &'a str)];

/// Why a NetCDF data set could not be defined: each names the dimension,
/// variable or attribute (the file is named by [`OutputError::NetCdfDefinition`]).
#[derive(Debug, thiserror::Error)]
pub enum NetCdfError {
    /// The writer rejected a dimension.
    #[error("dimension `{name}`: {reason}")]
    Dimension {
        /// The dimension.
        name: String,
        /// What the writer reported (its error type holds `Rc`s: not
        /// `Send`, so kept in words).
        reason: String,
    },
    /// The writer rejected a variable.
    #[error("variable `{name}`: {reason}")]
    Variable {
        /// The variable.
        name: String,
        /// What the writer reported (its error type holds `Rc`s: not
        /// `Send`, so kept in words).
        reason: String,
    },
    /// The writer rejected a variable's attribute.
    #[error("attribute `{attribute}` of `{variable}`: {reason}")]
    VariableAttribute {
        /// The variable.
        variable: String,
        /// The attribute.
        attribute: String,
        /// What the writer reported (its error type holds `Rc`s: not
        /// `Send`, so kept in words).
        reason: String,
    },
    /// The writer rejected a global attribute.
    #[error("global attribute `{name}`: {reason}")]
    GlobalAttribute {
        /// The attribute.
        name: String,
        /// What the writer reported (its error type holds `Rc`s: not
        /// `Send`, so kept in words).
        reason: String,
    },
    /// A coordinate (or time) has a missing value.
    #[error("coordinate `{name}` has a missing value at index {index}")]
    MissingCoordinate {
        /// The variable.
        name: String,
        /// The first missing value's index.
        index: usize,
    },
    /// A series of a product has another length than its depths.
    #[error("{product}: {series} has {len} values for {n_depths} depths")]
    Length {
        /// The product (`down profile`, `sadcp_start`, `cast 004`).
        product: String,
        /// The series.
        series: &'static str,
        /// Its length.
        len: usize,
        /// The number of depths.
        n_depths: usize,
    },
    /// The (A, B) error field's values do not fill its grid.
    #[error("error field: {n_a} x {n_b} grid but {n_raw} raw and {n_smoothed} smoothed values")]
    ErrorField {
        /// A values.
        n_a: usize,
        /// B values.
        n_b: usize,
        /// Raw misfits.
        n_raw: usize,
        /// Smoothed misfits.
        n_smoothed: usize,
    },
    /// The cruise file of a cruise without casts.
    #[error("the cruise has no casts")]
    NoCasts,
    /// The cruise file when no cast has a final profile.
    #[error("no cast has a final profile")]
    NoProfiles,
    /// In the file of this cast.
    #[error("cast {cast}: {source}")]
    Cast {
        /// The cast id.
        cast: String,
        /// What went wrong.
        source: Box<NetCdfError>,
    },
}

/// The error of variable `name`'s definition.
fn variable(name: &str) -> impl FnOnce(InvalidDataSet) -> NetCdfError + '_ {
    move |e| NetCdfError::Variable {
        name: name.to_string(),
        reason: format!("{e:?}"),
    }
}

/// The error of attribute `attribute` of variable `variable`.
fn var_attr<'a>(
    variable: &'a str,
    attribute: &'a str,
) -> impl FnOnce(InvalidDataSet) -> NetCdfError + 'a {
    move |e| NetCdfError::VariableAttribute {
        variable: variable.to_string(),
        attribute: attribute.to_string(),
        reason: format!("{e:?}"),
    }
}

/// The error of global attribute `name`.
fn global_attr(name: &str) -> impl FnOnce(InvalidDataSet) -> NetCdfError + '_ {
    move |e| NetCdfError::GlobalAttribute {
        name: name.to_string(),
        reason: format!("{e:?}"),
    }
}

impl Nc {
    fn new() -> Self {
        Nc {
            ds: DataSet::new(),
            f64s: Vec::new(),
            i32s: Vec::new(),
            chars: Vec::new(),
        }
    }

    fn dim(&mut self, name: &str, size: usize) -> Result<(), NetCdfError> {
        self.ds
            .add_fixed_dim(name, size)
            .map_err(|e| NetCdfError::Dimension {
                name: name.to_string(),
                reason: format!("{e:?}"),
            })
    }

    fn text_attrs(&mut self, var: &str, attrs: Attrs) -> Result<(), NetCdfError> {
        for (k, v) in attrs {
            self.ds
                .add_var_attr_string(var, k, v)
                .map_err(var_attr(var, k))?;
        }
        Ok(())
    }

    /// A data variable's attributes plus its ACDD `coverage_content_type`
    /// (unless given): `coordinate` for coordinates and times,
    /// `qualityInformation` for standard errors and deviations,
    /// `auxiliaryInformation` for counts, else `physicalMeasurement`.
    fn var_attrs(&mut self, var: &str, coordinate: bool, attrs: Attrs) -> Result<(), NetCdfError> {
        self.text_attrs(var, attrs)?;
        if attrs.iter().any(|(k, _)| *k == "coverage_content_type") {
            return Ok(());
        }
        let std_name = attrs
            .iter()
            .find(|(k, _)| *k == "standard_name")
            .map_or("", |(_, v)| *v);
        let kind = if coordinate || matches!(std_name, "latitude" | "longitude" | "depth" | "time")
        {
            "coordinate"
        } else if std_name.ends_with("standard_error") || var.contains("_std") {
            "qualityInformation"
        } else if std_name == "number_of_observations" {
            "auxiliaryInformation"
        } else {
            "physicalMeasurement"
        };
        self.ds
            .add_var_attr_string(var, "coverage_content_type", kind)
            .map_err(var_attr(var, "coverage_content_type"))
    }

    /// A double variable; `NaN` becomes the fill value. Coordinates (a
    /// variable named like its only dimension) and times (`time`, `time_*`,
    /// their bounds) have no fill value and must have no missing value.
    fn f64(
        &mut self,
        name: &str,
        dims: &[&str],
        data: &[f64],
        attrs: Attrs,
    ) -> Result<(), NetCdfError> {
        self.ds.add_var_f64(name, dims).map_err(variable(name))?;
        let coordinate = dims == [name] || name == "time" || name.starts_with("time_");
        if !name.ends_with("_bnds") {
            self.var_attrs(name, coordinate, attrs)?;
        }
        if coordinate {
            if let Some(i) = data.iter().position(|x| !x.is_finite()) {
                return Err(NetCdfError::MissingCoordinate {
                    name: name.to_string(),
                    index: i,
                });
            }
        } else {
            self.ds
                .add_var_attr_f64(name, "_FillValue", vec![FILL_F64])
                .map_err(var_attr(name, "_FillValue"))?;
        }
        let data = data
            .iter()
            .map(|&x| if x.is_finite() { x } else { FILL_F64 })
            .collect();
        self.f64s.push((name.to_string(), data));
        Ok(())
    }

    fn i32(
        &mut self,
        name: &str,
        dims: &[&str],
        data: Vec<i32>,
        attrs: Attrs,
    ) -> Result<(), NetCdfError> {
        self.ds.add_var_i32(name, dims).map_err(variable(name))?;
        self.var_attrs(name, false, attrs)?;
        self.i32s.push((name.to_string(), data));
        Ok(())
    }

    /// A `(n, strlen)` character variable holding `texts`, NUL-padded.
    fn strings(
        &mut self,
        name: &str,
        dim: &str,
        texts: &[&str],
        attrs: Attrs,
    ) -> Result<(), NetCdfError> {
        let len_dim = format!("{name}_strlen");
        let width = texts.iter().map(|t| t.len()).max().unwrap_or(0).max(1);
        self.dim(&len_dim, width)?;
        self.ds
            .add_var_u8(name, &[dim, len_dim.as_str()])
            .map_err(variable(name))?;
        self.text_attrs(name, attrs)?;
        // xarray and netCDF4 decode the characters to strings with it.
        self.ds
            .add_var_attr_string(name, "_Encoding", "utf-8")
            .map_err(var_attr(name, "_Encoding"))?;
        let mut data = vec![0u8; texts.len() * width];
        for (chunk, t) in data.chunks_mut(width).zip(texts) {
            chunk[..t.len()].copy_from_slice(t.as_bytes());
        }
        self.chars.push((name.to_string(), data));
        Ok(())
    }

    fn global(&mut self, name: &str, value: &str) -> Result<(), NetCdfError> {
        self.ds
            .add_global_attr_string(name, value)
            .map_err(global_attr(name))
    }

    fn global_f64(&mut self, name: &str, value: f64) -> Result<(), NetCdfError> {
        self.ds
            .add_global_attr_f64(name, vec![value])
            .map_err(global_attr(name))
    }

    fn time_scalar(
        &mut self,
        name: &str,
        start: UtcTime,
        end: UtcTime,
        time: UtcTime,
    ) -> Result<(), NetCdfError> {
        let bnds = format!("{name}_bnds");
        self.f64(
            name,
            &[],
            &[time.unix_seconds()],
            &[
                ("standard_name", "time"),
                ("long_name", "time"),
                ("units", TIME_UNITS),
                ("calendar", "standard"),
                ("bounds", &bnds),
            ],
        )?;
        self.f64(
            &bnds,
            &["nv"],
            &[start.unix_seconds(), end.unix_seconds()],
            &[],
        )
    }

    fn write(self, path: &Path) -> Result<(), OutputError> {
        let Nc {
            ds,
            f64s,
            i32s,
            chars,
        } = self;
        let name = path.to_string_lossy().into_owned();
        write_atomic_buffered(path, |out| {
            let mut w = FileWriter::open_seek_write(&name, Box::new(out)).map_err(io_err)?;
            w.set_def(&ds, Version::Classic, 0).map_err(io_err)?;
            for (var, data) in &f64s {
                w.write_var_f64(var, data).map_err(io_err)?;
            }
            for (var, data) in &i32s {
                w.write_var_i32(var, data).map_err(io_err)?;
            }
            for (var, data) in &chars {
                w.write_var_u8(var, data).map_err(io_err)?;
            }
            w.close().map_err(io_err)
        })
    }
}

fn io_err(e: netcdf3::error::WriteError) -> io::Error {
    match e {
        netcdf3::error::WriteError::IOErrorKind(kind) => io::Error::from(kind),
        other => io::Error::other(format!("netcdf writer: {other:?}")),
    }
}

fn nc_error(path: &Path, source: NetCdfError) -> OutputError {
    OutputError::NetCdfDefinition {
        path: path.to_path_buf(),
        source: Box::new(source),
    }
}

fn history() -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0);
    format!(
        "{} created by ladcp {}",
        UtcTime(now.floor()).to_iso8601(),
        env!("CARGO_PKG_VERSION")
    )
}

fn u_attrs<'a>(long_name: &'a str, extra: &'a str) -> [(&'a str, &'a str); 4] {
    [
        ("standard_name", "eastward_sea_water_velocity"),
        ("long_name", long_name),
        ("units", "m s-1"),
        ("ancillary_variables", extra),
    ]
}

fn profile_vars(nc: &mut Nc, kind: ProfileKind, p: &VelocityProfile) -> Result<(), NetCdfError> {
    if let Some((series, len)) = p.mismatch() {
        return Err(NetCdfError::Length {
            product: format!("{} profile", kind.key()),
            series,
            len,
            n_depths: p.len(),
        });
    }
    let sfx = match kind {
        ProfileKind::Combined => String::new(),
        k => format!("_{}", k.key()),
    };
    let depth = format!("depth{sfx}");
    let label = kind.label();
    nc.dim(&depth, p.len())?;
    nc.f64(
        &depth,
        &[&depth],
        &p.depth_m,
        &[
            ("standard_name", "depth"),
            ("long_name", &format!("depth of the {label} profile")),
            ("units", "m"),
            ("positive", "down"),
            ("axis", "Z"),
        ],
    )?;
    let (u, v, ue, ve) = (
        format!("u{sfx}"),
        format!("v{sfx}"),
        format!("u_err{sfx}"),
        format!("v_err{sfx}"),
    );
    nc.f64(
        &u,
        &[&depth],
        &p.u_m_s,
        &u_attrs(&format!("eastward velocity, {label}"), &ue),
    )?;
    nc.f64(
        &v,
        &[&depth],
        &p.v_m_s,
        &[
            ("standard_name", "northward_sea_water_velocity"),
            ("long_name", &format!("northward velocity, {label}")),
            ("units", "m s-1"),
            ("ancillary_variables", &ve),
        ],
    )?;
    nc.f64(
        &ue,
        &[&depth],
        &p.u_err_m_s,
        &[
            (
                "standard_name",
                "eastward_sea_water_velocity standard_error",
            ),
            (
                "long_name",
                &format!("standard error of eastward velocity, {label}"),
            ),
            ("units", "m s-1"),
        ],
    )?;
    nc.f64(
        &ve,
        &[&depth],
        &p.v_err_m_s,
        &[
            (
                "standard_name",
                "northward_sea_water_velocity standard_error",
            ),
            (
                "long_name",
                &format!("standard error of northward velocity, {label}"),
            ),
            ("units", "m s-1"),
        ],
    )?;
    let mut vars = vec![u, v, ue, ve];
    if !p.n_samples.is_empty() {
        let n = format!("n_samples{sfx}");
        nc.i32(
            &n,
            &[&depth],
            p.n_samples
                .iter()
                .map(|&c| i32::try_from(c).unwrap_or(i32::MAX))
                .collect(),
            &[
                ("standard_name", "number_of_observations"),
                (
                    "long_name",
                    &format!("number of bin velocities in each depth cell, {label}"),
                ),
                ("units", "1"),
            ],
        )?;
        vars.push(n);
    }
    for var in &vars {
        nc.text_attrs(var, &[("coordinates", "time lat lon")])?;
    }
    Ok(())
}

fn sadcp_vars(nc: &mut Nc, key: &str, w: &SadcpWindow) -> Result<(), NetCdfError> {
    let n = w.depth_m.len();
    for (series, len) in [
        ("u_m_s", w.u_m_s.len()),
        ("v_m_s", w.v_m_s.len()),
        ("u_std_m_s", w.u_std_m_s.len()),
        ("v_std_m_s", w.v_std_m_s.len()),
        ("n", w.n.len()),
    ] {
        if len != n {
            return Err(NetCdfError::Length {
                product: key.to_string(),
                series,
                len,
                n_depths: n,
            });
        }
    }
    if n == 0 {
        return Ok(());
    }
    let depth = format!("depth_{key}");
    let time = format!("time_{key}");
    let what = if key.ends_with("start") {
        "start"
    } else {
        "end"
    };
    nc.time_scalar(&time, w.start, w.end, UtcTime(0.5 * (w.start.0 + w.end.0)))?;
    nc.dim(&depth, n)?;
    nc.f64(
        &depth,
        &[&depth],
        &w.depth_m,
        &[
            ("standard_name", "depth"),
            (
                "long_name",
                &format!("depth of the SADCP cells, cast {what}"),
            ),
            ("units", "m"),
            ("positive", "down"),
            ("axis", "Z"),
        ],
    )?;
    for (var, std_name, data, long, method) in [
        (
            "u",
            "eastward_sea_water_velocity",
            &w.u_m_s,
            "mean eastward velocity",
            "mean",
        ),
        (
            "v",
            "northward_sea_water_velocity",
            &w.v_m_s,
            "mean northward velocity",
            "mean",
        ),
        (
            "u_std",
            "eastward_sea_water_velocity",
            &w.u_std_m_s,
            "standard deviation of eastward velocity",
            "standard_deviation",
        ),
        (
            "v_std",
            "northward_sea_water_velocity",
            &w.v_std_m_s,
            "standard deviation of northward velocity",
            "standard_deviation",
        ),
    ] {
        nc.f64(
            &format!("{var}_{key}"),
            &[&depth],
            data,
            &[
                ("standard_name", std_name),
                (
                    "long_name",
                    &format!("SADCP {long} over the window at the cast {what}"),
                ),
                ("units", "m s-1"),
                ("cell_methods", &format!("{time}: {method}")),
                ("coordinates", &time),
            ],
        )?;
    }
    let counts =
        w.n.iter()
            .map(|&c| i32::try_from(c).unwrap_or(i32::MAX))
            .collect();
    nc.i32(
        &format!("n_{key}"),
        &[&depth],
        counts,
        &[
            ("standard_name", "number_of_observations"),
            (
                "long_name",
                &format!("number of SADCP profiles averaged, cast {what}"),
            ),
            ("units", "1"),
            ("coordinates", &time),
        ],
    )
}

/// The comparison with the SADCP, before or after the heading correction,
/// as global attributes (`comparison_before_err_m_s`, ...).
fn comparison_attrs(nc: &mut Nc, when: &str, c: &SadcpComparison) -> Result<(), NetCdfError> {
    for (what, value) in [
        ("err_m_s", c.err_m_s),
        ("du_m_s", c.du_m_s),
        ("dv_m_s", c.dv_m_s),
        ("n_compared", f64::from(c.n_compared)),
    ] {
        if value.is_finite() {
            nc.global_f64(&format!("comparison_{when}_{what}"), value)?;
        }
    }
    Ok(())
}

/// The ACDD-1.3 discovery attributes and the provenance shared by the cast
/// and the cruise files.
fn acdd_globals(
    nc: &mut Nc,
    title: &str,
    summary: &str,
    extent: &Extent,
    prov: &Provenance,
) -> Result<(), NetCdfError> {
    nc.global("Conventions", "CF-1.8, ACDD-1.3")?;
    nc.global("title", title)?;
    nc.global("summary", summary)?;
    nc.global(
        "keywords",
        "ocean currents, eastward sea water velocity, northward sea water velocity, LADCP, lowered acoustic Doppler current profiler, compass correction",
    )?;
    nc.global("standard_name_vocabulary", "CF Standard Name Table v93")?;
    nc.global("history", &history())?;
    nc.global("date_created", &now_iso())?;
    nc.global(
        "source",
        "lowered acoustic Doppler current profiler (LADCP)",
    )?;
    nc.global("instrument", "Teledyne RDI Workhorse ADCP (LADCP)")?;
    nc.global("processing_level", "absolute velocity profiles from the shear and inverse methods, heading corrected where stated")?;
    nc.global("software", &format!("ladcp {}", env!("CARGO_PKG_VERSION")))?;
    nc.global("software_version", env!("CARGO_PKG_VERSION"))?;
    nc.global("product_version", env!("CARGO_PKG_VERSION"))?;
    nc.global_f64("geospatial_lat_min", extent.lat.0)?;
    nc.global_f64("geospatial_lat_max", extent.lat.1)?;
    nc.global_f64("geospatial_lon_min", extent.lon.0)?;
    nc.global_f64("geospatial_lon_max", extent.lon.1)?;
    nc.global("geospatial_lat_units", "degrees_north")?;
    nc.global("geospatial_lon_units", "degrees_east")?;
    if extent.depth.0.is_finite() && extent.depth.1.is_finite() {
        nc.global_f64("geospatial_vertical_min", extent.depth.0)?;
        nc.global_f64("geospatial_vertical_max", extent.depth.1)?;
        nc.global("geospatial_vertical_units", "m")?;
        nc.global("geospatial_vertical_positive", "down")?;
    }
    nc.global("time_coverage_start", &extent.time.0.to_iso8601())?;
    nc.global("time_coverage_end", &extent.time.1.to_iso8601())?;
    nc.global(
        "time_coverage_duration",
        &format!("PT{:.0}S", (extent.time.1.0 - extent.time.0.0).max(0.0)),
    )?;
    if !prov.inputs.is_empty() {
        let lines: Vec<String> = prov
            .inputs
            .iter()
            .map(|f| format!("{}: {} sha256:{}", f.role, f.path, f.sha256))
            .collect();
        nc.global("input_files", &lines.join("\n"))?;
    }
    if !prov.configuration_toml.is_empty() {
        nc.global("configuration", &prov.configuration_toml)?;
    }
    Ok(())
}

/// Latitude, longitude, depth (min, max) and time (start, end) of a file.
struct Extent {
    lat: (f64, f64),
    lon: (f64, f64),
    depth: (f64, f64),
    time: (UtcTime, UtcTime),
}

fn now_iso() -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0);
    UtcTime(now.floor()).to_iso8601()
}

/// The cast's own provenance: clock offset, declination, instruments,
/// editing and the heading correction.
fn cast_provenance_attrs(nc: &mut Nc, cast: &CastProduct) -> Result<(), NetCdfError> {
    let prov = &cast.provenance;
    if prov.clock_offset_s.is_finite() {
        nc.global_f64("clock_offset_s", prov.clock_offset_s)?;
    }
    if !prov.clock_offset_method.is_empty() {
        nc.global("clock_offset_method", &prov.clock_offset_method)?;
    }
    if prov.clock_offset_correlation.is_finite() {
        nc.global_f64("clock_offset_correlation", prov.clock_offset_correlation)?;
    }
    nc.global_f64("magnetic_declination_deg", cast.declination_deg)?;
    if !prov.declination_model.is_empty() {
        nc.global("magnetic_declination_model", &prov.declination_model)?;
    }
    for i in &prov.instruments {
        let h = &i.head;
        if !i.serial.is_empty() {
            nc.global(&format!("instrument_{h}_serial_number"), &i.serial)?;
        }
        if i.frequency_khz.is_finite() {
            nc.global_f64(&format!("instrument_{h}_frequency_khz"), i.frequency_khz)?;
        }
        nc.global(&format!("instrument_{h}_setup"), &i.setup)?;
    }
    if !prov.editing_settings.is_empty() {
        nc.global("editing_settings", &prov.editing_settings)?;
    }
    if !prov.editing_counts.is_empty() {
        nc.global("editing_counts", &prov.editing_counts)?;
    }
    if !prov.sadcp_constraint.is_empty() {
        nc.global("sadcp_constraint", &prov.sadcp_constraint)?;
    }
    match &prov.heading {
        Some(h) => {
            nc.global("heading_correction_model", &h.model)?;
            nc.global(
                "heading_correction_formula",
                "corrected heading = measured heading + A sin(measured heading) + B cos(measured heading) + declination (first-order form of the model)",
            )?;
            nc.global_f64("heading_correction_a_deg", h.a_deg)?;
            nc.global_f64("heading_correction_b_deg", h.b_deg)?;
            if h.sigma_a_deg.is_finite() && h.sigma_b_deg.is_finite() {
                nc.global_f64("heading_correction_sigma_a_deg", h.sigma_a_deg)?;
                nc.global_f64("heading_correction_sigma_b_deg", h.sigma_b_deg)?;
            }
            nc.global(
                "heading_correction_flags",
                &if h.flags.is_empty() {
                    "none".to_string()
                } else {
                    h.flags.join(" ")
                },
            )?;
            nc.global(
                "heading_correction_applied",
                if h.applied { "true" } else { "false" },
            )?;
            nc.global("heading_correction_why", &h.why)?;
        }
        None => nc.global("heading_correction_applied", "false (no heading fit ran)")?,
    }
    Ok(())
}

fn define_cast(nc: &mut Nc, cast: &CastProduct) -> Result<(), NetCdfError> {
    let depths = cast
        .profiles
        .combined
        .as_ref()
        .map(|p| &p.depth_m[..])
        .unwrap_or(&[]);
    let extent = Extent {
        lat: (cast.lat_deg, cast.lat_deg),
        lon: (cast.lon_deg, cast.lon_deg),
        depth: (
            depths.iter().copied().fold(f64::INFINITY, f64::min),
            depths.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
        time: (cast.start, cast.end),
    };
    acdd_globals(
        nc,
        &format!(
            "LADCP velocity profiles, cruise {} cast {}",
            cast.cruise, cast.id
        ),
        &format!(
            "Absolute ocean velocity profiles of cast {} of cruise {} from a lowered ADCP: the final (inverse) profile, the down-cast, up-cast, shear-method and bottom-track solutions, the shipboard ADCP averages at the start and end of the cast, and the heading correction fitted against them.",
            cast.id, cast.cruise
        ),
        &extent,
        &cast.provenance,
    )?;
    nc.global("cruise", &cast.cruise)?;
    nc.global("cast_id", &cast.id)?;
    nc.global_f64("latitude", cast.lat_deg)?;
    nc.global_f64("longitude", cast.lon_deg)?;
    let mut comments = cast.notes.clone();
    comments.extend(cast.warnings.iter().map(|w| format!("warning: {w}")));
    if !comments.is_empty() {
        nc.global("comment", &comments.join("; "))?;
    }
    for (name, value) in &cast.diagnostics {
        nc.global_f64(name, *value)?;
    }
    cast_provenance_attrs(nc, cast)?;
    if let Some(c) = &cast.before {
        comparison_attrs(nc, "before", c)?;
    }
    if let Some(c) = &cast.after {
        comparison_attrs(nc, "after", c)?;
    }
    nc.dim("nv", 2)?;
    nc.time_scalar("time", cast.start, cast.end, cast.start)?;
    nc.f64(
        "lat",
        &[],
        &[cast.lat_deg],
        &[
            ("standard_name", "latitude"),
            ("long_name", "latitude"),
            ("units", "degrees_north"),
        ],
    )?;
    nc.f64(
        "lon",
        &[],
        &[cast.lon_deg],
        &[
            ("standard_name", "longitude"),
            ("long_name", "longitude"),
            ("units", "degrees_east"),
        ],
    )?;
    for (kind, p) in cast.profiles.iter() {
        profile_vars(nc, kind, p)?;
    }
    if let Some(w) = &cast.sadcp_start {
        sadcp_vars(nc, "sadcp_start", w)?;
    }
    if let Some(w) = &cast.sadcp_end {
        sadcp_vars(nc, "sadcp_end", w)?;
    }
    if let Some(f) = &cast.error_field {
        if !f.is_consistent() {
            return Err(NetCdfError::ErrorField {
                n_a: f.a_deg.len(),
                n_b: f.b_deg.len(),
                n_raw: f.raw_m_s.len(),
                n_smoothed: f.smoothed_m_s.len(),
            });
        }
        // The (A, B) misfit fields themselves are in `fields/<cruise>.nc`
        // and the figures; the file keeps the chosen point.
        for (name, value) in [
            ("heading_fit_chosen_a_deg", f.chosen_a_deg),
            ("heading_fit_chosen_b_deg", f.chosen_b_deg),
            ("heading_fit_chosen_a_err_deg", f.a_err_deg),
            ("heading_fit_chosen_b_err_deg", f.b_err_deg),
        ] {
            if value.is_finite() {
                nc.global_f64(name, value)?;
            }
        }
    }
    Ok(())
}

/// Writes the NetCDF file of one cast to `path` (atomically).
pub fn write_cast(path: &Path, cast: &CastProduct) -> Result<(), OutputError> {
    let mut nc = Nc::new();
    define_cast(&mut nc, cast).map_err(|e| {
        nc_error(
            path,
            NetCdfError::Cast {
                cast: cast.id.clone(),
                source: Box::new(e),
            },
        )
    })?;
    nc.write(path)
}

/// The common depth grid of the cruise file, m: regular, from the shallowest
/// to the deepest level of the casts' final profiles, with the smallest of
/// the casts' median level spacings as its step. Empty when no cast has a
/// final profile.
pub fn common_depth_grid(cruise: &CruiseProduct) -> Vec<f64> {
    let depths = || {
        cruise
            .casts
            .iter()
            .filter_map(|c| c.profiles.combined.as_ref())
            .flat_map(|p| p.depth_m.iter().copied())
            .filter(|d| d.is_finite())
    };
    let (Some(lo), Some(hi)) = (
        depths().min_by(f64::total_cmp),
        depths().max_by(f64::total_cmp),
    ) else {
        return Vec::new();
    };
    let step = cruise
        .casts
        .iter()
        .filter_map(|c| c.profiles.combined.as_ref())
        .filter_map(|p| {
            let mut d: Vec<f64> = p
                .depth_m
                .windows(2)
                .map(|w| w[1] - w[0])
                .filter(|d| d.is_finite() && *d > 0.0)
                .collect();
            d.sort_by(f64::total_cmp);
            d.get(d.len() / 2).copied()
        })
        .min_by(f64::total_cmp)
        .unwrap_or(1.0);
    // Tolerate rounding in (hi - lo) / step: levels closer than 1e-6 of a
    // step to `hi` count as reaching it.
    let n = ((hi - lo) / step + 1e-6).floor() as usize + 1;
    (0..n).map(|k| lo + k as f64 * step).collect()
}

/// Linear interpolation of `(x, y)` (x increasing) at `at`; `NaN` outside
/// the range of `x` or next to a missing value. A level within 1e-9 m of a
/// grid depth is taken as is.
fn interpolate(x: &[f64], y: &[f64], at: f64) -> f64 {
    const EXACT_M: f64 = 1e-9;
    let i = x.partition_point(|&d| d < at - EXACT_M);
    match (x.get(i), y.get(i)) {
        (Some(&xi), Some(&yi)) if (xi - at).abs() <= EXACT_M => yi,
        (Some(&x1), Some(&y1)) if i > 0 => match (x.get(i - 1), y.get(i - 1)) {
            (Some(&x0), Some(&y0)) => y0 + (y1 - y0) * (at - x0) / (x1 - x0),
            _ => f64::NAN,
        },
        _ => f64::NAN,
    }
}

fn define_cruise(nc: &mut Nc, cruise: &CruiseProduct) -> Result<(), NetCdfError> {
    if cruise.casts.is_empty() {
        return Err(NetCdfError::NoCasts);
    }
    let grid = common_depth_grid(cruise);
    if grid.is_empty() {
        return Err(NetCdfError::NoProfiles);
    }
    cruise_globals(nc, cruise, &grid)?;
    cruise_coordinates(nc, &cruise.casts, &grid)?;
    cruise_profiles(nc, &cruise.casts, &grid)?;
    // The per-cast values describe each profile: auxiliary coordinates of
    // the profiles (xarray keeps them with `sel(cast=...)`).
    let mut coords = String::from("time lat lon max_depth bottom_depth declination");
    if !cruise.heading.is_empty() {
        coords.push_str(" group heading_correction coef_a coef_b amplitude phase err_before err_after du_before dv_before du_after dv_after dip_pole_distance n_compared_before n_compared_after");
    }
    for var in ["u", "v", "u_err", "v_err", "n_samples"] {
        nc.text_attrs(var, &[("coordinates", &coords)])?;
    }
    if cruise.heading.is_empty() {
        return Ok(());
    }
    cruise_heading(nc, cruise)
}

/// The cruise file's global attributes: ACDD discovery over the casts'
/// extent on the depth `grid`, and the CF feature type.
fn cruise_globals(nc: &mut Nc, cruise: &CruiseProduct, grid: &[f64]) -> Result<(), NetCdfError> {
    let casts = &cruise.casts;
    let first = casts
        .iter()
        .map(|c| c.start.0)
        .fold(f64::INFINITY, f64::min);
    let last = casts
        .iter()
        .map(|c| c.end.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let range = |f: &dyn Fn(&CastProduct) -> f64| {
        casts
            .iter()
            .map(f)
            .filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            })
    };
    let extent = Extent {
        lat: range(&|c| c.lat_deg),
        lon: range(&|c| c.lon_deg),
        depth: (grid[0], grid[grid.len() - 1]),
        time: (UtcTime(first), UtcTime(last)),
    };
    acdd_globals(
        nc,
        &format!(
            "LADCP velocity profiles and heading corrections, cruise {}",
            cruise.name
        ),
        &format!(
            "Absolute ocean velocity profiles of the {} casts of cruise {} from a lowered ADCP on a common depth grid, with each cast's heading correction fitted against the shipboard ADCP. Per-cast provenance is in the per-cast files.",
            casts.len(),
            cruise.name
        ),
        &extent,
        &cruise.provenance,
    )?;
    nc.global("featureType", "profile")?;
    nc.global("cdm_data_type", "Profile")?;
    nc.global("cruise", &cruise.name)?;
    Ok(())
}

/// The cruise file's dimensions and coordinates: the cast ids, their times,
/// positions and depths, and the depth `grid`.
fn cruise_coordinates(nc: &mut Nc, casts: &[CastProduct], grid: &[f64]) -> Result<(), NetCdfError> {
    let (nz, ncast) = (grid.len(), casts.len());
    nc.dim("cast", ncast)?;
    nc.dim("depth", nz)?;
    nc.dim("nv", 2)?;
    let ids: Vec<&str> = casts.iter().map(|c| c.id.as_str()).collect();
    // A character array named like its dimension: xarray reads it as the
    // string index of `cast` (`ds.sel(cast="004")`).
    nc.strings(
        "cast",
        "cast",
        &ids,
        &[("cf_role", "profile_id"), ("long_name", "cast identifier")],
    )?;
    let per_cast = |f: &dyn Fn(&CastProduct) -> f64| casts.iter().map(f).collect::<Vec<f64>>();
    nc.f64(
        "time",
        &["cast"],
        &per_cast(&|c| c.start.0),
        &[
            ("standard_name", "time"),
            ("long_name", "start of the cast"),
            ("units", TIME_UNITS),
            ("calendar", "standard"),
            ("bounds", "time_bnds"),
        ],
    )?;
    let bnds: Vec<f64> = casts.iter().flat_map(|c| [c.start.0, c.end.0]).collect();
    nc.f64("time_bnds", &["cast", "nv"], &bnds, &[])?;
    nc.f64(
        "lat",
        &["cast"],
        &per_cast(&|c| c.lat_deg),
        &[
            ("standard_name", "latitude"),
            ("long_name", "latitude"),
            ("units", "degrees_north"),
        ],
    )?;
    nc.f64(
        "lon",
        &["cast"],
        &per_cast(&|c| c.lon_deg),
        &[
            ("standard_name", "longitude"),
            ("long_name", "longitude"),
            ("units", "degrees_east"),
        ],
    )?;
    nc.f64(
        "max_depth",
        &["cast"],
        &per_cast(&|c| c.max_depth_m),
        &[
            ("long_name", "deepest package depth"),
            ("units", "m"),
            ("positive", "down"),
        ],
    )?;
    nc.f64(
        "bottom_depth",
        &["cast"],
        &per_cast(&|c| c.bottom_depth_m),
        &[
            ("standard_name", "sea_floor_depth_below_sea_surface"),
            ("long_name", "bottom depth"),
            ("units", "m"),
            ("positive", "down"),
        ],
    )?;
    nc.f64(
        "declination",
        &["cast"],
        &per_cast(&|c| c.declination_deg),
        &[
            ("long_name", "magnetic declination applied, positive east"),
            ("units", "degree"),
        ],
    )?;
    nc.f64(
        "depth",
        &["depth"],
        grid,
        &[
            ("standard_name", "depth"),
            ("long_name", "depth"),
            ("units", "m"),
            ("positive", "down"),
            ("axis", "Z"),
        ],
    )?;

    Ok(())
}

/// The casts' final profiles interpolated to the depth `grid` (`cast`,
/// `depth`), and their bin counts.
fn cruise_profiles(nc: &mut Nc, casts: &[CastProduct], grid: &[f64]) -> Result<(), NetCdfError> {
    let (nz, ncast) = (grid.len(), casts.len());
    let mut fields: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(ncast * nz));
    for c in casts {
        match &c.profiles.combined {
            Some(p) => {
                if let Some((series, len)) = p.mismatch() {
                    return Err(NetCdfError::Length {
                        product: format!("cast {}", c.id),
                        series,
                        len,
                        n_depths: p.len(),
                    });
                }
                let series = [&p.u_m_s, &p.v_m_s, &p.u_err_m_s, &p.v_err_m_s];
                for (out, y) in fields.iter_mut().zip(series) {
                    out.extend(grid.iter().map(|&d| interpolate(&p.depth_m, y, d)));
                }
            }
            None => fields
                .iter_mut()
                .for_each(|out| out.extend(std::iter::repeat_n(f64::NAN, nz))),
        }
    }
    let [u, v, ue, ve] = fields;
    let counts: Vec<i32> = casts
        .iter()
        .flat_map(|c| {
            let p = c
                .profiles
                .combined
                .as_ref()
                .filter(|p| !p.n_samples.is_empty());
            grid.iter().map(move |&d| {
                p.and_then(|p| {
                    let i = p.depth_m.iter().position(|&z| (z - d).abs() <= 1e-9)?;
                    i32::try_from(p.n_samples[i]).ok()
                })
                .unwrap_or(0)
            })
        })
        .collect();
    let dims = ["cast", "depth"];
    nc.f64(
        "u",
        &dims,
        &u,
        &u_attrs("eastward velocity, final profile", "u_err"),
    )?;
    nc.f64(
        "v",
        &dims,
        &v,
        &[
            ("standard_name", "northward_sea_water_velocity"),
            ("long_name", "northward velocity, final profile"),
            ("units", "m s-1"),
            ("ancillary_variables", "v_err"),
        ],
    )?;
    nc.f64(
        "u_err",
        &dims,
        &ue,
        &[
            (
                "standard_name",
                "eastward_sea_water_velocity standard_error",
            ),
            ("long_name", "standard error of eastward velocity"),
            ("units", "m s-1"),
        ],
    )?;
    nc.f64(
        "v_err",
        &dims,
        &ve,
        &[
            (
                "standard_name",
                "northward_sea_water_velocity standard_error",
            ),
            ("long_name", "standard error of northward velocity"),
            ("units", "m s-1"),
        ],
    )?;

    nc.i32(
        "n_samples",
        &dims,
        counts,
        &[
            ("standard_name", "number_of_observations"),
            (
                "long_name",
                "number of bin velocities in the depth cell of the final profile (0 where the grid is between a cast's cells)",
            ),
            ("units", "1"),
        ],
    )?;
    Ok(())
}

/// The heading results per cast (missing where a cast has none).
fn cruise_heading(nc: &mut Nc, cruise: &CruiseProduct) -> Result<(), NetCdfError> {
    let casts = &cruise.casts;
    let results: Vec<_> = casts.iter().map(|c| cruise.heading_of(&c.id)).collect();
    let groups: Vec<&str> = results
        .iter()
        .map(|h| h.map_or("", |h| h.group.as_str()))
        .collect();
    nc.strings(
        "group",
        "cast",
        &groups,
        &[(
            "long_name",
            "instrument-configuration group of the heading fit",
        )],
    )?;
    let decisions: Vec<&str> = results
        .iter()
        .map(|h| h.map_or("", |h| h.decision.as_str()))
        .collect();
    nc.strings(
        "heading_correction",
        "cast",
        &decisions,
        &[(
            "long_name",
            "heading correction's model, whether it was applied, and why",
        )],
    )?;
    let col = |f: &dyn Fn(&crate::products::HeadingResult) -> f64| -> Vec<f64> {
        results.iter().map(|h| h.map_or(f64::NAN, f)).collect()
    };
    let degree = "degree";
    let ms = "m s-1";
    let columns: [(&str, Vec<f64>, &str, &str); 11] = [
        (
            "coef_a",
            col(&|h| h.a_deg),
            "heading error coefficient A fitted, H_err = A sin(H) + B cos(H) (applied where heading_correction says so)",
            degree,
        ),
        (
            "coef_b",
            col(&|h| h.b_deg),
            "heading error coefficient B fitted (applied where heading_correction says so)",
            degree,
        ),
        (
            "amplitude",
            col(&|h| h.amplitude_deg),
            "amplitude of the heading correction, hypot(A, B)",
            degree,
        ),
        (
            "phase",
            col(&|h| h.phase_deg),
            "phase of the heading correction, atan2(B, A)",
            degree,
        ),
        (
            "err_before",
            col(&|h| h.before.err_m_s),
            "mean magnitude of the LADCP-SADCP velocity difference without the heading correction",
            ms,
        ),
        (
            "err_after",
            col(&|h| h.after.err_m_s),
            "mean magnitude of the LADCP-SADCP velocity difference with the heading correction",
            ms,
        ),
        (
            "du_before",
            col(&|h| h.before.du_m_s),
            "mean SADCP - LADCP eastward velocity difference without the heading correction",
            ms,
        ),
        (
            "dv_before",
            col(&|h| h.before.dv_m_s),
            "mean SADCP - LADCP northward velocity difference without the heading correction",
            ms,
        ),
        (
            "du_after",
            col(&|h| h.after.du_m_s),
            "mean SADCP - LADCP eastward velocity difference with the heading correction",
            ms,
        ),
        (
            "dv_after",
            col(&|h| h.after.dv_m_s),
            "mean SADCP - LADCP northward velocity difference with the heading correction",
            ms,
        ),
        (
            "dip_pole_distance",
            col(&|h| h.dip_pole_distance_km),
            "great-circle distance to the magnetic dip pole",
            "km",
        ),
    ];
    for (name, data, long, units) in &columns {
        nc.f64(
            name,
            &["cast"],
            data,
            &[("long_name", long), ("units", units)],
        )?;
    }
    for (name, pick) in [
        (
            "n_compared_before",
            (|h: &crate::products::HeadingResult| h.before.n_compared) as fn(&_) -> u32,
        ),
        ("n_compared_after", |h| h.after.n_compared),
    ] {
        let data = results
            .iter()
            .map(|h| h.map_or(0, |h| i32::try_from(pick(h)).unwrap_or(i32::MAX)))
            .collect();
        nc.i32(
            name,
            &["cast"],
            data,
            &[
                (
                    "long_name",
                    "number of depth cells compared (0 when not fitted)",
                ),
                ("units", "1"),
            ],
        )?;
    }
    Ok(())
}

/// Writes the NetCDF file of the whole cruise to `path` (atomically).
///
/// Fails (writing nothing) when the cruise has no casts or no cast has a
/// final profile.
pub fn write_cruise(path: &Path, cruise: &CruiseProduct) -> Result<(), OutputError> {
    let mut nc = Nc::new();
    define_cruise(&mut nc, cruise).map_err(|e| nc_error(path, e))?;
    nc.write(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_on_levels_and_linear_between() {
        let x = [10.0, 20.0, 30.0];
        let y = [1.0, 3.0, f64::NAN];
        assert_eq!(interpolate(&x, &y, 10.0), 1.0);
        assert_eq!(interpolate(&x, &y, 20.0), 3.0);
        assert!((interpolate(&x, &y, 15.0) - 2.0).abs() < 1e-15);
        assert!((interpolate(&x, &y, 12.5) - 1.5).abs() < 1e-15);
        // Outside the range, and next to a missing value: missing.
        assert!(interpolate(&x, &y, 5.0).is_nan());
        assert!(interpolate(&x, &y, 35.0).is_nan());
        assert!(interpolate(&x, &y, 25.0).is_nan());
    }
}
