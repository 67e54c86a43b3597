//! `ladcp._ladcp`: the Rust half of the Python package. It decodes and
//! processes with the library crates, with the GIL released, and hands
//! flat numpy arrays (moved, not copied) and plain dicts to
//! `ladcp/__init__.py`, which builds the xarray and pandas objects.

use std::path::PathBuf;

use ladcp::api::{self, ApiError, Dataset, Value};
use ladcp::config::ConfigError as RustConfigError;
use ladcp_rdi::{DefectKind, FixedLeader};
use numpy::IntoPyArray;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};

mod pd0;

create_exception!(
    _ladcp,
    LadcpError,
    PyException,
    "Base class of every ladcp error."
);
create_exception!(
    _ladcp,
    InputError,
    LadcpError,
    "Bad or unreadable input data; the message names the file and where (byte offset, line)."
);
create_exception!(
    _ladcp,
    ConfigError,
    LadcpError,
    "Bad configuration or arguments; the message names the file, key and line."
);

/// An InputError with `file` and `offset` attributes (None when unknown).
fn input_error(
    py: Python<'_>,
    message: String,
    file: Option<PathBuf>,
    offset: Option<u64>,
) -> PyErr {
    let err = InputError::new_err(message);
    let v = err.value(py);
    let _ = v.setattr("file", file.map(|f| f.display().to_string()));
    let _ = v.setattr("offset", offset);
    let _ = v.setattr("line", None::<usize>);
    err
}

fn config_error(py: Python<'_>, e: &RustConfigError) -> PyErr {
    let err = ConfigError::new_err(e.to_string());
    let v = err.value(py);
    let _ = v.setattr("file", e.file.display().to_string());
    let _ = v.setattr("key", e.key.clone());
    let _ = v.setattr("line", e.line);
    err
}

fn api_error(py: Python<'_>, e: ApiError) -> PyErr {
    match e {
        ApiError::Config(c) => config_error(py, &c),
        ApiError::Input(e) => input_error(py, format!("{e:#}"), None, None),
    }
}

fn kind_name(kind: &DefectKind) -> &'static str {
    match kind {
        DefectKind::Junk => "junk",
        DefectKind::Corrupt => "corrupt",
        DefectKind::Truncated { .. } => "truncated",
        DefectKind::Invalid(_) => "invalid",
        DefectKind::BadBlock { .. } => "bad_block",
        DefectKind::OtherRecord { .. } => "other_record",
        DefectKind::Io(_) => "io",
    }
}

/// The instrument setup of the first ensemble, as attribute values.
fn setup<'py>(py: Python<'py>, f: &FixedLeader) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("firmware", format!("{}.{:02}", f.fw_version, f.fw_revision))?;
    if let Some(khz) = f.frequency_khz() {
        d.set_item("frequency_khz", khz)?;
    }
    if let Some(a) = f.beam_angle_deg() {
        d.set_item("beam_angle_deg", a)?;
    }
    d.set_item(
        "beam_pattern",
        if f.is_convex() { "convex" } else { "concave" },
    )?;
    d.set_item("orientation", if f.is_up_looking() { "up" } else { "down" })?;
    d.set_item("coordinate_system", f.coordinate_system().name())?;
    d.set_item("tilts_used", i32::from(f.tilts_used()))?;
    d.set_item("three_beam_solutions", i32::from(f.three_beam_allowed()))?;
    d.set_item("bin_mapping", i32::from(f.bin_mapping()))?;
    d.set_item("n_beams", f.n_beams)?;
    d.set_item("n_cells", f.n_cells)?;
    d.set_item("cell_size_m", f.cell_size_m())?;
    d.set_item("blank_m", f.blank_m())?;
    d.set_item("bin1_distance_m", f.bin1_distance_m())?;
    d.set_item("transmit_pulse_m", f64::from(f.xmit_pulse_cm) / 100.0)?;
    d.set_item("transmit_lag_m", f64::from(f.xmit_lag_cm) / 100.0)?;
    d.set_item("pings_per_ensemble", f.pings_per_ensemble)?;
    d.set_item("ping_interval_s", f.ping_interval_s())?;
    d.set_item("profiling_mode", f.profiling_mode)?;
    d.set_item("low_correlation_threshold", f.low_corr_threshold)?;
    d.set_item("code_repetitions", f.code_reps)?;
    d.set_item("percent_good_min", f.percent_good_min)?;
    d.set_item(
        "error_velocity_max_m_s",
        f64::from(f.error_velocity_max_mm_s) / 1000.0,
    )?;
    d.set_item(
        "heading_alignment_deg",
        f64::from(f.heading_alignment_cdeg) / 100.0,
    )?;
    d.set_item("heading_bias_deg", f64::from(f.heading_bias_cdeg) / 100.0)?;
    d.set_item("sensor_source", f.sensor_source)?;
    d.set_item("sensors_available", f.sensors_available)?;
    d.set_item("system_config", f.system_config)?;
    d.set_item("real_sim_flag", f.real_sim_flag)?;
    if let Some(s) = f.serial_number {
        d.set_item("serial_number", s)?;
    }
    if let Some(b) = f.system_bandwidth {
        d.set_item("system_bandwidth", b)?;
    }
    if let Some(p) = f.system_power {
        d.set_item("system_power", p)?;
    }
    Ok(d)
}

/// Decode a PD0 file: a dict of flat arrays (`time_s`, `offset`, ...,
/// `profiles`, `bottom_track`), its shape, the setup and the diagnostics.
#[pyfunction]
#[pyo3(signature = (path, strict=false))]
fn read_pd0<'py>(py: Python<'py>, path: PathBuf, strict: bool) -> PyResult<Bound<'py, PyDict>> {
    let a = py
        .detach(|| pd0::read(&path))
        .map_err(|e| input_error(py, e.to_string(), Some(path.clone()), None))?;
    let name = path.display();
    let first_defect = a.diagnostics.iter().find(|d| d.kind.is_defect());
    if let (true, Some(d)) = (strict, first_defect) {
        return Err(input_error(
            py,
            format!("{name}: {d}"),
            Some(path.clone()),
            Some(d.offset),
        ));
    }
    let Some(first) = &a.first else {
        let why = first_defect.map_or("the file is empty".to_string(), |d| {
            format!("first defect: {d}")
        });
        return Err(input_error(
            py,
            format!(
                "{name}: no PD0 ensemble in {} bytes ({} defects; {why})",
                a.bytes,
                a.counts.defects()
            ),
            Some(path.clone()),
            first_defect.map(|d| d.offset),
        ));
    };
    let out = PyDict::new(py);
    out.set_item("shape", (a.n_time, a.n_cell, a.n_beam))?;
    out.set_item("setup", setup(py, first)?)?;
    out.set_item("coordinate_system", first.coordinate_system().name())?;
    let diagnostics = PyList::empty(py);
    for d in &a.diagnostics {
        let item = PyDict::new(py);
        item.set_item("offset", d.offset)?;
        item.set_item("length", d.len)?;
        item.set_item("kind", kind_name(&d.kind))?;
        item.set_item("defect", d.kind.is_defect())?;
        item.set_item("message", format!("{name}: {d}"))?;
        diagnostics.append(item)?;
    }
    out.set_item("diagnostics", diagnostics)?;
    out.set_item("bytes", a.bytes)?;
    out.set_item("config_varies", a.config_varies)?;
    out.set_item("time_s", a.time_s.into_pyarray(py))?;
    out.set_item("offset", a.offset.into_pyarray(py))?;
    out.set_item("number", a.number.into_pyarray(py))?;
    out.set_item("up_looking", a.up_looking.into_pyarray(py))?;
    let series = PyDict::new(py);
    for (name, values) in pd0::SERIES.iter().zip(a.series) {
        series.set_item(*name, values.into_pyarray(py))?;
    }
    out.set_item("series", series)?;
    let profiles = PyDict::new(py);
    for (name, values) in pd0::PROFILES.iter().zip(a.profiles) {
        profiles.set_item(*name, values.into_pyarray(py))?;
    }
    out.set_item("profiles", profiles)?;
    let bt = PyDict::new(py);
    for (name, values) in pd0::BOTTOM_TRACK.iter().zip(a.bottom_track) {
        bt.set_item(*name, values.into_pyarray(py))?;
    }
    out.set_item("bottom_track", bt)?;
    Ok(out)
}

/// A Python scalar as a TOML value.
fn toml_value(v: &Bound<'_, PyAny>) -> Option<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        v.extract::<bool>().ok().map(toml::Value::Boolean)
    } else if v.is_instance_of::<PyInt>() {
        v.extract::<i64>().ok().map(toml::Value::Integer)
    } else if v.is_instance_of::<PyFloat>() {
        v.extract::<f64>().ok().map(toml::Value::Float)
    } else if v.is_instance_of::<PyString>() {
        v.extract::<String>().ok().map(toml::Value::String)
    } else if let Ok(items) = v.extract::<Vec<Bound<'_, PyAny>>>() {
        items
            .iter()
            .map(toml_value)
            .collect::<Option<Vec<_>>>()
            .map(toml::Value::Array)
    } else {
        None
    }
}

fn value_to_py<'py>(py: Python<'py>, v: Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Text(b) => b.into_pyarray(py).into_any(),
        Value::I8(x) => x.into_pyarray(py).into_any(),
        Value::I16(x) => x.into_pyarray(py).into_any(),
        Value::I32(x) => x.into_pyarray(py).into_any(),
        Value::F32(x) => x.into_pyarray(py).into_any(),
        Value::F64(x) => x.into_pyarray(py).into_any(),
    })
}

fn attrs_to_py<'py>(py: Python<'py>, attrs: Vec<(String, Value)>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in attrs {
        match v.as_text() {
            Some(text) => d.set_item(k, text)?,
            None => d.set_item(k, value_to_py(py, v)?)?,
        }
    }
    Ok(d)
}

/// A NetCDF data set as {dims, attrs, variables: [(name, dims, attrs, values, kind)]}.
fn dataset_to_py<'py>(py: Python<'py>, ds: Dataset) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("dims", ds.dims)?;
    out.set_item("attrs", attrs_to_py(py, ds.attrs)?)?;
    let vars = PyList::empty(py);
    for v in ds.variables {
        let is_char = matches!(v.values, Value::Text(_));
        vars.append((
            v.name,
            v.dims,
            attrs_to_py(py, v.attrs)?,
            value_to_py(py, v.values)?,
            is_char,
        ))?;
    }
    out.set_item("variables", vars)?;
    Ok(out)
}

fn heading_to_py<'py>(py: Python<'py>, rows: &[api::HeadingRow]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    macro_rules! col {
        ($($f:ident),*) => {$(
            d.set_item(stringify!($f), rows.iter().map(|r| r.$f.clone()).collect::<Vec<_>>())?;
        )*};
    }
    col!(
        cast,
        a_deg,
        b_deg,
        amplitude_deg,
        phase_deg,
        err_before_m_s,
        err_after_m_s,
        n_compared,
        group,
        model,
        sigma_a_deg,
        sigma_b_deg,
        flags,
        applied,
        why,
        fitted_a_deg,
        fitted_b_deg,
        model_a_deg,
        model_b_deg,
        model_sigma_a_deg,
        model_sigma_b_deg,
        own_a_deg,
        own_b_deg,
        own_sigma_a_deg,
        own_sigma_b_deg
    );
    Ok(d)
}

/// Process a cruise (`fit`: also fit and apply the heading correction):
/// {casts: [(id, dataset, defects)], failed: [(id, why)], heading: {column: list}}.
#[pyfunction]
#[pyo3(signature = (cruise_toml, casts=None, overrides=Vec::new(), fit=false))]
fn process<'py>(
    py: Python<'py>,
    cruise_toml: PathBuf,
    casts: Option<Vec<String>>,
    overrides: Vec<(String, Bound<'py, PyAny>)>,
    fit: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut values = Vec::with_capacity(overrides.len());
    for (key, v) in &overrides {
        let value = toml_value(v).ok_or_else(|| {
            config_error(
                py,
                &RustConfigError {
                    file: cruise_toml.clone(),
                    key: Some(key.clone()),
                    line: None,
                    message: format!(
                        "override: a value of type {} is not a configuration value (bool, int, float, str or a list of them)",
                        v.get_type().name().map_or("?".into(), |n| n.to_string())
                    ),
                },
            )
        })?;
        values.push((key.clone(), value));
    }
    let casts = casts.unwrap_or_default();
    let result = py.detach(|| -> Result<api::Processed, ApiError> {
        let cruise = api::load(&cruise_toml, &casts, &values)?;
        if fit {
            api::heading(&cruise)
        } else {
            api::process(&cruise)
        }
    });
    let processed = result.map_err(|e| api_error(py, e))?;
    let out = PyDict::new(py);
    let list = PyList::empty(py);
    for c in processed.casts {
        list.append((c.id, dataset_to_py(py, c.dataset)?, c.defects))?;
    }
    out.set_item("casts", list)?;
    out.set_item("failed", processed.failed)?;
    out.set_item("heading", heading_to_py(py, &processed.heading)?)?;
    Ok(out)
}

/// Read a NetCDF-3 file as `process` returns a cast's data set.
#[pyfunction]
fn read_netcdf<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let ds = py
        .detach(|| api::read_netcdf(&path))
        .map_err(|e| input_error(py, e.to_string(), Some(e.path.clone()), None))?;
    dataset_to_py(py, ds)
}

/// IGRF-14 at a place and date (`ladcp magnetic --json`'s keys).
#[pyfunction]
#[pyo3(signature = (lat, lon, date, alt_km=0.0))]
fn magnetic<'py>(
    py: Python<'py>,
    lat: f64,
    lon: f64,
    date: String,
    alt_km: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let args = ladcp::cmd::magnetic::MagneticArgs {
        lat,
        lon,
        date,
        alt_km,
        json: true,
    };
    let report = ladcp::cmd::magnetic::MagneticReport::compute(&args).map_err(|e| {
        let err = ConfigError::new_err(format!("{e:#}"));
        let _ = err.value(py).setattr("key", None::<String>);
        err
    })?;
    let d = PyDict::new(py);
    let f = &report.field;
    for (k, v) in [
        ("declination_deg", f.declination_deg),
        ("inclination_deg", f.inclination_deg),
        ("horizontal_nT", f.horizontal_nt),
        ("total_nT", f.total_nt),
        ("north_nT", f.north_nt),
        ("east_nT", f.east_nt),
        ("down_nT", f.down_nt),
        ("dip_pole_distance_km", report.dip_pole_distance_km),
        ("dip_pole_lat_deg", report.dip_pole.lat_deg),
        ("dip_pole_lon_deg", report.dip_pole.lon_deg),
        ("decimal_year", report.decimal_year),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

#[pymodule]
fn _ladcp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("LadcpError", py.get_type::<LadcpError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("OVERRIDE_SECTIONS", api::OVERRIDE_SECTIONS.to_vec())?;
    m.add_function(wrap_pyfunction!(read_pd0, m)?)?;
    m.add_function(wrap_pyfunction!(process, m)?)?;
    m.add_function(wrap_pyfunction!(read_netcdf, m)?)?;
    m.add_function(wrap_pyfunction!(magnetic, m)?)?;
    Ok(())
}
