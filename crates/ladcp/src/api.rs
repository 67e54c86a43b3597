//! In-memory results for programs that embed the driver (the Python front in
//! `python/`): a cruise processed, or processed and heading-corrected, with
//! each cast's NetCDF product handed back as named arrays and the heading
//! table as rows, instead of files under `--out`.
//!
//! - [`load`]: `cruise.toml`, a cast selection and configuration overrides
//!   (`section.key` = value, see [`apply_override`]); errors are
//!   [`ConfigError`]s naming the file and key.
//! - [`process`] (as `ladcp process`) and [`heading`] (as `ladcp heading`):
//!   the same passes as the commands, with the same configuration, and
//!   nothing written but one temporary file per cast (below).
//! - [`Dataset`]: the content of a NetCDF-3 file (dimensions, attributes,
//!   variables with their attributes and values as stored: missing doubles
//!   are [`crate::netcdf::FILL_F64`], as declared in `_FillValue`).
//!   [`cast_dataset`] is a cast's product exactly as `nc/<cast>.nc` holds
//!   it: the cast is written by [`crate::netcdf::write_cast`] to a private
//!   temporary folder and read back, so there is one definition of the file's
//!   content. [`read_netcdf`] reads any NetCDF-3 file the same way.
//! - [`HeadingRow`]: one row of `heading.csv`, its columns as fields.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use ladcp_compass::{HeadingCorrection, NoCorrection, Sinusoid};
use netcdf3::{DataType, DataVector, FileReader};

use crate::atomic::OutputError;
use crate::config::{ConfigError, Cruise};
use crate::convert::cruise_product;
use crate::netcdf;
use crate::pipeline::{
    CastOutcome, Comparisons, HeadingFit, Verbosity, comparisons, constrained_pass, corrected_pass,
    corrections, first_again, first_pass, first_pass_for_fit, fit_parts, group_of,
    process_for_products, read_inputs,
};
use crate::products::CastProduct;

/// Why an embedded run failed.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The configuration, the cast selection or an override (nothing processed).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Reading or processing the inputs failed (the message names the file
    /// and where), or writing the temporary product failed.
    #[error("{0:#}")]
    Input(anyhow::Error),
}

impl From<OutputError> for ApiError {
    fn from(e: OutputError) -> Self {
        ApiError::Input(e.into())
    }
}

/// The `cruise.toml` sections an override may name: the processing
/// configuration (`[cruise]`, `[nav]`, `[sadcp]` and `[[cast]]` name files
/// and are not overridden).
pub const OVERRIDE_SECTIONS: [&str; 5] =
    ["processing", "editing", "inversion", "heading", "output"];

/// Read `file`, keep only the casts `casts` (all when empty; an unknown id
/// is an error naming it) and apply `overrides` in order.
pub fn load(
    file: &Path,
    casts: &[String],
    overrides: &[(String, toml::Value)],
) -> Result<Cruise, ConfigError> {
    let mut cruise = Cruise::load(file)?;
    if let Some(id) = casts
        .iter()
        .find(|id| !cruise.casts.iter().any(|c| &c.id == *id))
    {
        return Err(config_error(
            &cruise.file,
            "cast",
            format!("no cast '{id}'"),
        ));
    }
    if !casts.is_empty() {
        cruise.casts.retain(|c| casts.contains(&c.id));
    }
    for (key, value) in overrides {
        apply_override(&mut cruise, key, value.clone())?;
    }
    Ok(cruise)
}

fn config_error(file: &Path, key: &str, message: String) -> ConfigError {
    ConfigError {
        file: file.to_path_buf(),
        key: Some(key.to_string()),
        line: None,
        message,
    }
}

/// Set one configuration key, `section.key` or `section.table.key` (e.g.
/// `editing.max_tilt_deg`, `heading.model`, `heading.search.window`), as
/// if `cruise.toml` said `key = value` in that section. The section must
/// be one of [`OVERRIDE_SECTIONS`]; an unknown key or a value of the wrong
/// type is a [`ConfigError`] naming the key (its `line` is `None`: the
/// value is not in the file).
pub fn apply_override(
    cruise: &mut Cruise,
    key: &str,
    value: toml::Value,
) -> Result<(), ConfigError> {
    let file = cruise.file.clone();
    let err = |message: String| config_error(&file, key, format!("override: {message}"));
    let mut path = key.split('.');
    let section = path.next().unwrap_or_default();
    let rest: Vec<&str> = path.collect();
    if rest.is_empty() || rest.iter().any(|p| p.is_empty()) {
        return Err(err(format!(
            "expected `section.key` with a section of {}",
            OVERRIDE_SECTIONS.join(", ")
        )));
    }
    fn set<T: serde::Serialize + serde::de::DeserializeOwned>(
        target: &mut T,
        path: &[&str],
        value: toml::Value,
    ) -> Result<(), String> {
        let mut table = toml::Table::try_from(&*target).map_err(|e| e.to_string())?;
        let (last, parents) = path.split_last().ok_or("empty key")?;
        let mut here = &mut table;
        for p in parents {
            here = here
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .ok_or_else(|| format!("`{p}` is not a table"))?;
        }
        here.insert(last.to_string(), value);
        *target = table
            .try_into()
            .map_err(|e: toml::de::Error| e.message().to_string())?;
        Ok(())
    }
    let result = match section {
        "processing" => set(&mut cruise.shear.processing, &rest, value),
        "editing" => set(&mut cruise.shear.editing, &rest, value),
        "inversion" => set(&mut cruise.shear.inversion, &rest, value),
        "heading" => set(&mut cruise.heading, &rest, value),
        "output" => set(&mut cruise.output, &rest, value),
        other => Err(format!(
            "unknown section `{other}` (accepted: {})",
            OVERRIDE_SECTIONS.join(", ")
        )),
    };
    result.map_err(err)
}

/// A processed cruise, in memory.
#[derive(Debug, Clone)]
pub struct Processed {
    /// The processed casts, in station order.
    pub casts: Vec<CastData>,
    /// The casts that failed: (id, why).
    pub failed: Vec<(String, String)>,
    /// The rows of `heading.csv` ([`heading`] only; empty for [`process`]).
    pub heading: Vec<HeadingRow>,
}

/// One processed cast.
#[derive(Debug, Clone)]
pub struct CastData {
    /// Cast id.
    pub id: String,
    /// Its NetCDF product (`nc/<id>.nc`).
    pub dataset: Dataset,
    /// Recoverable defects found reading its files (the cast log's lines).
    pub defects: Vec<String>,
}

/// `ladcp process` in memory: every cast without heading correction.
pub fn process(cruise: &Cruise) -> Result<Processed, ApiError> {
    let required = cruise.sadcp_constraint_sigma_m_s.is_some();
    let inputs = read_inputs(cruise, required).map_err(ApiError::Input)?;
    let before = process_for_products(
        &first_pass(cruise, false),
        &inputs,
        |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>,
        "process",
        Verbosity::Quiet,
    );
    let fin = constrained_pass(
        cruise,
        &inputs,
        &before,
        |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>,
        Verbosity::Quiet,
    );
    let shown = fin.as_deref().unwrap_or(&before);
    let product = cruise_product(cruise, shown, None);
    processed(shown, &product.casts, Vec::new())
}

/// `ladcp heading` in memory: process, fit the heading correction and
/// reprocess with it; the casts are the corrected ones and
/// [`Processed::heading`] holds `heading.csv`.
pub fn heading(cruise: &Cruise) -> Result<Processed, ApiError> {
    if cruise.sadcp.is_none() {
        return Err(ConfigError {
            file: cruise.file.clone(),
            key: Some("sadcp".into()),
            line: None,
            message: "no [sadcp] table: the heading fit compares with the shipboard ADCP".into(),
        }
        .into());
    }
    let inputs = read_inputs(cruise, true).map_err(ApiError::Input)?;
    // As `ladcp heading`: each cast's part of the fit made in its first
    // pass, which keeps no pings; the corrected pass from the files.
    let (mut before, mut parts) =
        first_pass_for_fit(cruise, &inputs, Verbosity::Quiet).map_err(ApiError::Input)?;
    let fit = fit_parts(cruise, &inputs, &mut parts, |k| {
        first_again(cruise, &inputs, k)
    })
    .map_err(ApiError::Input)?;
    drop(parts);
    let after = corrected_pass(
        cruise,
        &inputs,
        &mut before,
        corrections(&fit),
        Verbosity::Quiet,
    );
    let cmp = comparisons(cruise, &before, &after, &fit);
    // The products with the SADCP as a constraint, when asked; the fit and
    // its comparisons above never see it.
    let fin = constrained_pass(cruise, &inputs, &after, corrections(&fit), Verbosity::Quiet);
    let shown = fin.as_deref().unwrap_or(&after);
    let product = cruise_product(cruise, &before, Some((shown, &fit, &cmp)));
    processed(shown, &product.casts, heading_rows(&before, &fit, &cmp))
}

fn processed(
    outcomes: &[CastOutcome],
    products: &[CastProduct],
    heading: Vec<HeadingRow>,
) -> Result<Processed, ApiError> {
    let mut casts = Vec::with_capacity(products.len());
    for p in products {
        let defects = outcomes
            .iter()
            .find(|o| o.config.id == p.id)
            .map(|o| o.defects.clone())
            .unwrap_or_default();
        casts.push(CastData {
            id: p.id.clone(),
            dataset: cast_dataset(p)?,
            defects,
        });
    }
    let failed = outcomes
        .iter()
        .filter_map(|o| {
            o.result
                .as_ref()
                .err()
                .map(|e| (o.config.id.clone(), e.to_string()))
        })
        .collect();
    Ok(Processed {
        casts,
        failed,
        heading,
    })
}

/// One row of `heading.csv` (the interchange spec's columns, same values).
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingRow {
    /// Cast id.
    pub cast: String,
    /// Coefficient A applied, degrees (0 when recorded but not applied).
    pub a_deg: f64,
    /// Coefficient B applied, degrees (0 when recorded but not applied).
    pub b_deg: f64,
    /// Amplitude of the applied sinusoid, degrees.
    pub amplitude_deg: f64,
    /// Phase of the applied sinusoid, degrees.
    pub phase_deg: f64,
    /// Mean |SADCP - LADCP| before the correction, m/s (`NaN` if not compared).
    pub err_before_m_s: f64,
    /// Mean |SADCP - LADCP| after the correction, m/s (`NaN` if not compared).
    pub err_after_m_s: f64,
    /// Cells compared after the correction.
    pub n_compared: usize,
    /// Compass group.
    pub group: String,
    /// Model fitted.
    pub model: String,
    /// One-sigma uncertainty of the fitted A, degrees (`NaN` if none).
    pub sigma_a_deg: f64,
    /// One-sigma uncertainty of the fitted B, degrees (`NaN` if none).
    pub sigma_b_deg: f64,
    /// Flags, `;`-separated.
    pub flags: String,
    /// Whether the correction is applied.
    pub applied: bool,
    /// Why it is or is not applied.
    pub why: String,
    /// Fitted A, degrees.
    pub fitted_a_deg: f64,
    /// Fitted B, degrees.
    pub fitted_b_deg: f64,
    /// The model's A against the SADCP before the cast's own evidence was
    /// combined with it, degrees (the fitted A where nothing was).
    pub model_a_deg: f64,
    /// The model's B likewise, degrees.
    pub model_b_deg: f64,
    /// One-sigma uncertainty of `model_a_deg` (`NaN` if none).
    pub model_sigma_a_deg: f64,
    /// One-sigma uncertainty of `model_b_deg` (`NaN` if none).
    pub model_sigma_b_deg: f64,
    /// A under which the cast's own pings agree best, degrees (`NaN` if not fitted).
    pub own_a_deg: f64,
    /// B likewise, degrees (`NaN` if not fitted).
    pub own_b_deg: f64,
    /// One-sigma uncertainty of `own_a_deg` (`NaN` if none).
    pub own_sigma_a_deg: f64,
    /// One-sigma uncertainty of `own_b_deg` (`NaN` if none).
    pub own_sigma_b_deg: f64,
}

/// `heading.csv`'s rows, computed as [`crate::pipeline::write_heading`] does.
fn heading_rows(before: &[CastOutcome], fit: &HeadingFit, cmp: &Comparisons) -> Vec<HeadingRow> {
    let mut rows = Vec::new();
    for (k, o) in before.iter().enumerate() {
        let Some(app) = &fit.applied[k] else { continue };
        let (a, b) = if app.applied() {
            (app.a_deg, app.b_deg)
        } else {
            (0.0, 0.0)
        };
        let s = Sinusoid { a_deg: a, b_deg: b };
        let (mb, ma) = cmp.casts[k];
        let (sa, sb) = app.sigma_deg.unwrap_or((f64::NAN, f64::NAN));
        let model = app.model_evidence();
        let (ma_deg, mb_deg) = (model.a_deg, model.b_deg);
        let model_sigma = model.sigma_deg.unwrap_or((f64::NAN, f64::NAN));
        let own = app.own.map_or((f64::NAN, f64::NAN), |e| (e.a_deg, e.b_deg));
        let own_sigma = app
            .own
            .and_then(|e| e.sigma_deg)
            .unwrap_or((f64::NAN, f64::NAN));
        rows.push(HeadingRow {
            cast: o.config.id.clone(),
            a_deg: a,
            b_deg: b,
            amplitude_deg: s.amplitude_deg(),
            phase_deg: s.phase_deg(),
            err_before_m_s: mb.map_or(f64::NAN, |m| m.mean_diff_magnitude_m_s),
            err_after_m_s: ma.map_or(f64::NAN, |m| m.mean_diff_magnitude_m_s),
            n_compared: ma.map_or(0, |m| m.n_compared),
            group: group_of(o),
            model: app.model.name().to_string(),
            sigma_a_deg: sa,
            sigma_b_deg: sb,
            flags: app
                .flags
                .iter()
                .map(|f| format!("{f:?}"))
                .collect::<Vec<_>>()
                .join(";"),
            applied: app.applied(),
            why: app.why.to_string(),
            fitted_a_deg: app.a_deg,
            fitted_b_deg: app.b_deg,
            model_a_deg: ma_deg,
            model_b_deg: mb_deg,
            model_sigma_a_deg: model_sigma.0,
            model_sigma_b_deg: model_sigma.1,
            own_a_deg: own.0,
            own_b_deg: own.1,
            own_sigma_a_deg: own_sigma.0,
            own_sigma_b_deg: own_sigma.1,
        });
    }
    rows
}

/// The content of a NetCDF-3 file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dataset {
    /// Dimensions: (name, size), in file order.
    pub dims: Vec<(String, usize)>,
    /// Global attributes, in file order.
    pub attrs: Vec<(String, Value)>,
    /// Variables, in file order.
    pub variables: Vec<Variable>,
}

impl Dataset {
    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The global attribute called `name`.
    pub fn attr(&self, name: &str) -> Option<&Value> {
        self.attrs.iter().find(|a| a.0 == name).map(|a| &a.1)
    }
}

/// One variable of a [`Dataset`].
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name.
    pub name: String,
    /// Its dimensions' names (none for a scalar).
    pub dims: Vec<String>,
    /// Attributes, in file order.
    pub attrs: Vec<(String, Value)>,
    /// Values, C order over `dims`.
    pub values: Value,
}

/// Values of a variable or attribute, in their NetCDF type.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `NC_CHAR`: text attributes, and the bytes of character variables.
    Text(Vec<u8>),
    /// `NC_BYTE`.
    I8(Vec<i8>),
    /// `NC_SHORT`.
    I16(Vec<i16>),
    /// `NC_INT`.
    I32(Vec<i32>),
    /// `NC_FLOAT`.
    F32(Vec<f32>),
    /// `NC_DOUBLE`.
    F64(Vec<f64>),
}

impl Value {
    /// The values as doubles (`None` for text).
    pub fn as_f64(&self) -> Option<Vec<f64>> {
        match self {
            Value::Text(_) => None,
            Value::I8(v) => Some(v.iter().map(|&x| f64::from(x)).collect()),
            Value::I16(v) => Some(v.iter().map(|&x| f64::from(x)).collect()),
            Value::I32(v) => Some(v.iter().map(|&x| f64::from(x)).collect()),
            Value::F32(v) => Some(v.iter().map(|&x| f64::from(x)).collect()),
            Value::F64(v) => Some(v.clone()),
        }
    }

    /// Text, for `NC_CHAR` values (trailing NULs dropped).
    pub fn as_text(&self) -> Option<String> {
        match self {
            Value::Text(b) => Some(
                String::from_utf8_lossy(b)
                    .trim_end_matches('\0')
                    .to_string(),
            ),
            _ => None,
        }
    }
}

impl From<DataVector> for Value {
    fn from(v: DataVector) -> Self {
        match v {
            DataVector::I8(x) => Value::I8(x),
            DataVector::U8(x) => Value::Text(x),
            DataVector::I16(x) => Value::I16(x),
            DataVector::I32(x) => Value::I32(x),
            DataVector::F32(x) => Value::F32(x),
            DataVector::F64(x) => Value::F64(x),
        }
    }
}

fn attr_value(a: &netcdf3::Attribute) -> Value {
    match a.data_type() {
        DataType::U8 => Value::Text(a.get_u8().unwrap_or_default().to_vec()),
        DataType::I8 => Value::I8(a.get_i8().unwrap_or_default().to_vec()),
        DataType::I16 => Value::I16(a.get_i16().unwrap_or_default().to_vec()),
        DataType::I32 => Value::I32(a.get_i32().unwrap_or_default().to_vec()),
        DataType::F32 => Value::F32(a.get_f32().unwrap_or_default().to_vec()),
        DataType::F64 => Value::F64(a.get_f64().unwrap_or_default().to_vec()),
    }
}

/// Why a NetCDF file could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

/// Read a NetCDF-3 file (classic or 64-bit offset) whole.
pub fn read_netcdf(path: &Path) -> Result<Dataset, ReadError> {
    let fail = |e: netcdf3::error::ReadError| ReadError {
        path: path.to_path_buf(),
        message: format!("{e:?}"),
    };
    let mut reader = FileReader::open(path).map_err(fail)?;
    let mut data = reader.read_all_vars().map_err(fail)?;
    let ds = reader.data_set();
    let dims = ds
        .get_dims()
        .iter()
        .map(|d| (d.name().to_string(), d.size()))
        .collect();
    let attrs = ds
        .get_global_attrs()
        .iter()
        .map(|a| (a.name().to_string(), attr_value(a)))
        .collect();
    let mut variables = Vec::new();
    for v in ds.get_vars() {
        let values = data.remove(v.name()).ok_or_else(|| ReadError {
            path: path.to_path_buf(),
            message: format!("variable `{}` has no data", v.name()),
        })?;
        variables.push(Variable {
            name: v.name().to_string(),
            dims: v.dim_names(),
            attrs: v
                .get_attrs()
                .iter()
                .map(|a| (a.name().to_string(), attr_value(a)))
                .collect(),
            values: values.into(),
        });
    }
    Ok(Dataset {
        dims,
        attrs,
        variables,
    })
}

/// A temporary folder of its own, removed when dropped (also the unit
/// tests' scratch folder).
pub(crate) struct TempDir(PathBuf);

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl TempDir {
    pub(crate) fn new() -> std::io::Result<Self> {
        static COUNT: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let dir = std::env::temp_dir().join(format!(
            "ladcp-api-{}-{}-{nanos}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir(&dir)?;
        Ok(TempDir(dir))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A cast's product as its NetCDF file holds it (see the module docs).
pub fn cast_dataset(cast: &CastProduct) -> Result<Dataset, ApiError> {
    let dir =
        TempDir::new().map_err(|e| ApiError::Input(anyhow::anyhow!("temporary folder: {e}")))?;
    let path = dir.0.join("cast.nc");
    netcdf::write_cast(&path, cast)?;
    read_netcdf(&path).map_err(|e| ApiError::Input(e.into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/example/cruise.toml")
    }

    #[test]
    fn overrides_set_keys_and_name_bad_ones() {
        let over = |k: &str, v: toml::Value| (k.to_string(), v);
        let cruise = load(
            &example(),
            &["002".into()],
            &[
                over("editing.max_tilt_deg", toml::Value::Float(15.0)),
                over("heading.search.window", toml::Value::Integer(3)),
                over("heading.model", toml::Value::String("sinusoid".into())),
            ],
        )
        .unwrap();
        assert_eq!(cruise.casts.len(), 1);
        assert_eq!(cruise.casts[0].id, "002");
        assert_eq!(cruise.shear.editing.max_tilt_deg, 15.0);
        assert_eq!(cruise.heading.search.window, 3);
        assert_eq!(cruise.heading.model, crate::config::HeadingModel::Sinusoid);

        for (key, value, says) in [
            (
                "editing.no_such_key",
                toml::Value::Integer(1),
                "no_such_key",
            ),
            (
                "nav.path",
                toml::Value::String("x".into()),
                "unknown section `nav`",
            ),
            ("editing", toml::Value::Integer(1), "section.key"),
            (
                "editing.max_tilt_deg",
                toml::Value::String("steep".into()),
                "",
            ),
        ] {
            let e = load(&example(), &[], &[over(key, value)]).unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key), "{e}");
            assert!(e.to_string().contains(says), "{e}");
            assert!(e.to_string().contains("cruise.toml"), "{e}");
        }
        let e = load(&example(), &["nope".into()], &[]).unwrap_err();
        assert!(e.to_string().contains("no cast 'nope'"), "{e}");
    }

    /// A file written with the netcdf3 writer directly, with known values,
    /// read back whole: dimensions, attributes and every type used.
    #[test]
    fn read_netcdf_gives_back_what_was_written() {
        let dir = TempDir::new().unwrap();
        let path = dir.0.join("t.nc");
        let mut ds = netcdf3::DataSet::new();
        ds.add_fixed_dim("x", 3).unwrap();
        ds.add_fixed_dim("s", 2).unwrap();
        ds.add_var_f64("u", &["x"]).unwrap();
        ds.add_var_attr_string("u", "units", "m s-1").unwrap();
        ds.add_var_attr_f64("u", "_FillValue", vec![netcdf::FILL_F64])
            .unwrap();
        ds.add_var_i32("n", &["x"]).unwrap();
        ds.add_var_u8("name", &["s"]).unwrap();
        ds.add_var_f64::<&str>("scalar", &[]).unwrap();
        ds.add_global_attr_string("title", "test").unwrap();
        ds.add_global_attr_f64("lat", vec![62.5]).unwrap();
        {
            let mut w = netcdf3::FileWriter::open(&path).unwrap();
            w.set_def(&ds, netcdf3::Version::Classic, 0).unwrap();
            w.write_var_f64("u", &[1.5, netcdf::FILL_F64, -2.0])
                .unwrap();
            w.write_var_i32("n", &[7, 8, 9]).unwrap();
            w.write_var_u8("name", b"ab").unwrap();
            w.write_var_f64("scalar", &[4.25]).unwrap();
            w.close().unwrap();
        }
        let got = read_netcdf(&path).unwrap();
        assert_eq!(got.dims, vec![("x".to_string(), 3), ("s".to_string(), 2)]);
        assert_eq!(
            got.attr("title").and_then(Value::as_text).as_deref(),
            Some("test")
        );
        assert_eq!(got.attr("lat"), Some(&Value::F64(vec![62.5])));
        let u = got.variable("u").unwrap();
        assert_eq!(u.dims, vec!["x".to_string()]);
        assert_eq!(u.values, Value::F64(vec![1.5, netcdf::FILL_F64, -2.0]));
        assert_eq!(
            u.attrs[0],
            ("units".to_string(), Value::Text(b"m s-1".to_vec()))
        );
        assert_eq!(got.variable("n").unwrap().values, Value::I32(vec![7, 8, 9]));
        assert_eq!(
            got.variable("name").unwrap().values.as_text().as_deref(),
            Some("ab")
        );
        let s = got.variable("scalar").unwrap();
        assert!(s.dims.is_empty());
        assert_eq!(s.values, Value::F64(vec![4.25]));
        assert!(read_netcdf(&dir.0.join("missing.nc")).is_err());
    }

    /// One cast of the example cruise processed in memory: its data set
    /// holds the product's final profile and the cast's metadata.
    #[test]
    fn process_hands_back_the_cast_product() {
        let cruise = load(&example(), &["001".into()], &[]).unwrap();
        let out = process(&cruise).unwrap();
        assert!(out.failed.is_empty(), "{:?}", out.failed);
        assert!(out.heading.is_empty());
        assert_eq!(out.casts.len(), 1);
        let ds = &out.casts[0].dataset;
        assert_eq!(out.casts[0].id, "001");
        assert_eq!(
            ds.attr("cast_id").and_then(Value::as_text).as_deref(),
            Some("001")
        );
        assert_eq!(
            ds.attr("cruise").and_then(Value::as_text).as_deref(),
            Some("EXAMPLE")
        );
        let depth = ds.variable("depth").unwrap().values.as_f64().unwrap();
        let u = ds.variable("u").unwrap();
        assert_eq!(u.dims, vec!["depth".to_string()]);
        assert_eq!(u.values.as_f64().unwrap().len(), depth.len());
        // Depth levels increase, positive down, above the deepest ocean.
        assert!(!depth.is_empty() && depth.windows(2).all(|w| w[1] > w[0]));
        assert!(depth[0] >= 0.0 && *depth.last().unwrap() < 11_000.0);
        // Missing values are the declared fill value, never NaN.
        assert!(u.values.as_f64().unwrap().iter().all(|x| x.is_finite()));
    }
}
