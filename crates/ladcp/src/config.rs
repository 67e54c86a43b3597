//! `cruise.toml`: the one configuration file of a cruise.
//!
//! The layout of the `[cruise]`, `[nav]`, `[sadcp]` and `[[cast]]` tables is
//! fixed by `shared/spec/interchange.md`. Paths are relative to the TOML
//! file. Every error names the file, the key and its line.

use std::fmt;
use std::path::{Path, PathBuf};

use ladcp_gridopt::SearchConfig;
use ladcp_shear::{EditConfig, InversionConfig, ProcessingConfig};
use serde::{Deserialize, Serialize};
use toml::Spanned;

/// A cruise as configured, with every path resolved against the TOML file's folder.
#[derive(Clone, Debug)]
pub struct Cruise {
    /// The TOML file this was read from.
    pub file: PathBuf,
    /// `[cruise] name`.
    pub name: String,
    /// `[nav] path`, when present.
    pub nav: Option<PathBuf>,
    /// `[sadcp] path`, when present.
    pub sadcp: Option<PathBuf>,
    /// `[sadcp] constraint_sigma_m_s`: when set, the final profiles (the
    /// products, never the heading fit) are inverted with the cast's
    /// shipboard ADCP as a constraint of this standard error per
    /// component, m/s (LDEO's `sadcpfac`). Default: unset, no constraint.
    pub sadcp_constraint_sigma_m_s: Option<f64>,
    /// The casts, in station order.
    pub casts: Vec<CastConfig>,
    /// `[processing]`, `[editing]`, `[inversion]`: the profile computation.
    pub shear: ladcp_shear::Config,
    /// `[heading]`: the heading-error fit.
    pub heading: HeadingConfig,
    /// `[output]`: which products are written.
    pub output: OutputConfig,
    /// `[checks]`: what the input coverage checks do.
    pub checks: ChecksConfig,
}

/// `[lag]`: the CTD-lag (clock offset) search, field for field
/// [`ladcp_shear::lag::LagConfig`], whose documentation says what each
/// does; the defaults are its defaults.
macro_rules! lag_settings {
    ($($(#[$doc:meta])* $name:ident: $ty:ty,)*) => {
        /// `[lag]`: the CTD-lag (clock offset) search settings
        /// ([`ladcp_shear::lag::LagConfig`]).
        #[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct LagSettings {
            $($(#[$doc])* pub $name: $ty,)*
        }

        impl Default for LagSettings {
            fn default() -> Self {
                LagSettings::from(&ladcp_shear::lag::LagConfig::default())
            }
        }

        impl From<&ladcp_shear::lag::LagConfig> for LagSettings {
            fn from(c: &ladcp_shear::lag::LagConfig) -> Self {
                LagSettings { $($name: c.$name,)* }
            }
        }

        impl From<&LagSettings> for ladcp_shear::lag::LagConfig {
            fn from(s: &LagSettings) -> Self {
                ladcp_shear::lag::LagConfig { $($name: s.$name,)* }
            }
        }
    };
}

lag_settings! {
    /// Grid step of the resampled series, s.
    grid_s: f64,
    /// Centre of the search range (a prior guess of the offset), s.
    search_center_s: f64,
    /// Half-width of the search range, s.
    search_half_width_s: f64,
    /// Step of the coarse search, s.
    coarse_step_s: f64,
    /// Running-mean length separating profile shape from heave, s.
    smoothing_s: f64,
    /// Running-median length for despiking pressure, s.
    despike_window_s: f64,
    /// A scan further than this from the running median is a spike, dbar.
    spike_threshold_dbar: f64,
    /// Longest gap interpolated across, s.
    max_gap_s: f64,
    /// Least overlap of the two series at an accepted offset, s.
    min_overlap_s: f64,
    /// Number of windows of the fine search.
    n_windows: usize,
    /// Half-width of the per-window search, s.
    window_search_s: f64,
    /// Least coarse and full-cast correlation.
    min_correlation: f64,
    /// Least correlation of a used window.
    min_window_correlation: f64,
    /// Largest lag standard error of a used window, s.
    max_window_sigma_s: f64,
    /// Least number of used windows.
    min_windows: usize,
    /// Largest spread of the used windows' offsets, s.
    tolerance_s: f64,
    /// Whether calm seas may fall back to the full-cast offset.
    allow_profile_shape: bool,
    /// Least full-cast correlation for that fallback.
    min_profile_correlation: f64,
}

/// `[checks]`: the input coverage checks (`docs/reliability.md`).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChecksConfig {
    /// Process a cast whose CTD record looks binned or does not cover the
    /// LADCP's in-water period, with a warning, instead of failing it.
    /// Default false.
    pub force: bool,
}

/// Which heading-error model `ladcp heading` fits: the configuration's
/// names of [`ladcp_gridopt::Model`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum HeadingModel {
    /// Per compass group, the model of lowest leave-one-cast-out misfit;
    /// the field model only where the casts are consistent with one field.
    #[default]
    Auto,
    /// The seed's first-order `A sin H + B cos H`, per cast, on the grid.
    Sinusoid,
    /// The exact 2-D spurious-field model `(r, alpha)`, per cast.
    Exact,
    /// One spurious field per group, `r = S / H_horizontal` (IGRF) per cast.
    Field,
}

impl HeadingModel {
    /// The model in `ladcp-gridopt`.
    pub fn model(self) -> ladcp_gridopt::Model {
        match self {
            HeadingModel::Auto => ladcp_gridopt::Model::Auto,
            HeadingModel::Sinusoid => ladcp_gridopt::Model::Sinusoid,
            HeadingModel::Exact => ladcp_gridopt::Model::Exact,
            HeadingModel::Field => ladcp_gridopt::Model::Field,
        }
    }

    /// The name used in `cruise.toml`, on the command line and in `heading.csv`.
    pub fn name(self) -> &'static str {
        self.model().name()
    }
}

/// `[heading]`: the heading-error fit (`ladcp heading`).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeadingConfig {
    /// The model. Default `auto`.
    pub model: HeadingModel,
    /// Which fitted corrections are applied: `supported` (default: those
    /// from at least a running-mean window of compared casts that beat
    /// their own noise), `always` or `never`.
    pub apply: ladcp_gridopt::Apply,
    /// SADCP window at the start and at the end of the cast, minutes. Default 20.
    pub window_minutes: f64,
    /// Warn when the SADCP positions are farther from the cast, km. Default 5.
    pub max_distance_km: f64,
    /// Shallowest depth compared, m. Default: the SADCP's first good cell.
    pub min_depth_m: Option<f64>,
    /// Deepest depth compared, m. Default 400.
    pub max_depth_m: f64,
    /// In the fit's second round, judge the outliers of every cast the
    /// first round corrects again under that correction (docs/heading.md,
    /// "The fit's second round"). Default false.
    pub rejudge_outliers: bool,
    /// `[heading.search]`: grid, running mean, refinement, flags.
    pub search: SearchConfig,
}

impl Default for HeadingConfig {
    fn default() -> Self {
        HeadingConfig {
            model: HeadingModel::Auto,
            apply: ladcp_gridopt::Apply::Supported,
            window_minutes: 20.0,
            max_distance_km: 5.0,
            min_depth_m: None,
            max_depth_m: 400.0,
            rejudge_outliers: false,
            search: SearchConfig::default(),
        }
    }
}

/// `[output]`: products beyond the fixed CSV tables.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputConfig {
    /// Write CF NetCDF-3 files per cast and for the cruise. Default true.
    pub netcdf: bool,
    /// Write PNG figures. Default true.
    pub figures: bool,
    /// Write each figure as SVG too. Default false.
    pub svg: bool,
    /// Write the (A, B) error fields as CSV per cast too
    /// (`fields/<cast>_raw.csv`, `_smoothed.csv`), beside the cruise's
    /// NetCDF `fields/<cruise>.nc`. Default false.
    pub field_csv: bool,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            netcdf: true,
            figures: true,
            svg: false,
            field_csv: false,
        }
    }
}

/// One `[[cast]]` table.
#[derive(Clone, Debug)]
pub struct CastConfig {
    /// Cast identifier, unique within the cruise.
    pub id: String,
    /// PD0 file of the downward-looking instrument.
    pub down: PathBuf,
    /// PD0 file of the upward-looking instrument.
    pub up: Option<PathBuf>,
    /// CTD time series (SBE `.cnv` or CSV).
    pub ctd: Option<PathBuf>,
    /// Instrument group: the heading fit's running mean never crosses groups
    /// (e.g. a compass swap mid-cruise). Default: one group.
    pub group: Option<String>,
    /// LADCP clock minus CTD clock for this cast, seconds, instead of estimating it.
    pub clock_offset_s: Option<f64>,
    /// Declination for this cast, degrees east, instead of IGRF.
    pub declination_deg: Option<f64>,
}

/// A configuration error, with the file, the key and the line where it is.
#[derive(Debug)]
pub struct ConfigError {
    /// The configuration file.
    pub file: PathBuf,
    /// The key (`cast[2].down`), when one is to blame.
    pub key: Option<String>,
    /// 1-based line in the file, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": key `{key}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ConfigError {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCruise {
    cruise: RawCruiseTable,
    nav: Option<RawPathTable>,
    sadcp: Option<RawSadcpTable>,
    #[serde(default)]
    cast: Vec<RawCast>,
    #[serde(default)]
    processing: ProcessingConfig,
    #[serde(default)]
    editing: EditConfig,
    #[serde(default)]
    inversion: InversionConfig,
    #[serde(default)]
    heading: HeadingConfig,
    #[serde(default)]
    output: OutputConfig,
    #[serde(default)]
    checks: ChecksConfig,
    #[serde(default)]
    lag: LagSettings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCruiseTable {
    name: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPathTable {
    path: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSadcpTable {
    path: Spanned<String>,
    constraint_sigma_m_s: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCast {
    id: Spanned<String>,
    down: Spanned<String>,
    up: Option<Spanned<String>>,
    ctd: Option<Spanned<String>>,
    group: Option<String>,
    clock_offset_s: Option<f64>,
    declination_deg: Option<f64>,
}

/// Names of the cruise-wide products that share a folder with per-cast ones
/// (`figures/cruise/`, `logs/inputs.log`, `logs/heading.log`): no cast may
/// be called so. The cruise name is reserved too (`nc/<cruise>.nc` beside
/// `nc/<cast>.nc`).
pub const RESERVED_IDS: [&str; 3] = ["cruise", "inputs", "heading"];

/// The longest cast id or cruise name accepted.
pub const MAX_NAME_LEN: usize = 64;

/// Why a name cannot be a cast id or cruise name ([`check_name`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BadName {
    /// Nothing.
    #[error("is empty")]
    Empty,
    /// Longer than [`MAX_NAME_LEN`] characters.
    #[error("is {0} characters long (at most {MAX_NAME_LEN})")]
    TooLong(usize),
    /// `.` or `..`.
    #[error("is not a file name")]
    Dots,
    /// A character outside letters, digits, `-`, `_`, `.`.
    #[error("contains '{}' (allowed: letters, digits, '-', '_', '.')", .0.escape_debug())]
    Character(char),
}

/// Why `name` cannot be a cast id or cruise name, which become file and
/// folder names: allowed are 1 to [`MAX_NAME_LEN`] ASCII letters, digits,
/// `-`, `_` and `.`, but not `.` or `..` alone.
pub fn check_name(name: &str) -> Result<(), BadName> {
    if name.is_empty() {
        return Err(BadName::Empty);
    }
    let n = name.chars().count();
    if n > MAX_NAME_LEN {
        return Err(BadName::TooLong(n));
    }
    if name == "." || name == ".." {
        return Err(BadName::Dots);
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')))
    {
        return Err(BadName::Character(c));
    }
    Ok(())
}

/// Why `path` cannot be read as an input file, or `None` when it can be
/// opened as a regular file (symbolic links followed).
pub fn input_file_problem(path: &Path) -> Option<String> {
    let shown = path.display();
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Some(format!("file not found: {shown}"))
        }
        Err(e) => Some(format!("cannot read {shown}: {e}")),
        Ok(m) if m.is_dir() => Some(format!("{shown} is a folder, not a file")),
        Ok(m) if !m.is_file() => Some(format!(
            "{shown} is not a regular file (a device, pipe or socket cannot be read as data)"
        )),
        Ok(_) => None,
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The configuration in force, every default filled in, as written beside
/// the outputs (`config.effective.toml`).
#[derive(Serialize)]
struct Effective<'a> {
    cruise: EffectiveName<'a>,
    #[serde(skip_serializing_if = "Option::is_none")]
    nav: Option<EffectivePath>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sadcp: Option<EffectiveSadcp>,
    processing: &'a ProcessingConfig,
    editing: &'a EditConfig,
    inversion: &'a InversionConfig,
    lag: LagSettings,
    heading: &'a HeadingConfig,
    output: &'a OutputConfig,
    checks: &'a ChecksConfig,
    cast: Vec<EffectiveCast<'a>>,
}

#[derive(Serialize)]
struct EffectiveName<'a> {
    name: &'a str,
}

#[derive(Serialize)]
struct EffectivePath {
    path: String,
}

#[derive(Serialize)]
struct EffectiveSadcp {
    path: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    constraint_sigma_m_s: Option<f64>,
}

#[derive(Serialize)]
struct EffectiveCast<'a> {
    id: &'a str,
    down: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    up: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ctd: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    group: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    clock_offset_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    declination_deg: Option<f64>,
}

impl Cruise {
    /// The effective configuration as TOML: every section with its defaults
    /// filled in, and the casts with their resolved paths.
    pub fn effective_toml(&self) -> String {
        let path = |p: &Option<PathBuf>| {
            p.as_ref().map(|p| EffectivePath {
                path: p.display().to_string(),
            })
        };
        let e = Effective {
            cruise: EffectiveName { name: &self.name },
            nav: path(&self.nav),
            sadcp: self.sadcp.as_ref().map(|p| EffectiveSadcp {
                path: p.display().to_string(),
                constraint_sigma_m_s: self.sadcp_constraint_sigma_m_s,
            }),
            processing: &self.shear.processing,
            editing: &self.shear.editing,
            inversion: &self.shear.inversion,
            lag: LagSettings::from(&self.shear.lag),
            heading: &self.heading,
            output: &self.output,
            checks: &self.checks,
            cast: self
                .casts
                .iter()
                .map(|c| EffectiveCast {
                    id: &c.id,
                    down: c.down.display().to_string(),
                    up: c.up.as_ref().map(|p| p.display().to_string()),
                    ctd: c.ctd.as_ref().map(|p| p.display().to_string()),
                    group: c.group.as_deref(),
                    clock_offset_s: c.clock_offset_s,
                    declination_deg: c.declination_deg,
                })
                .collect(),
        };
        let body =
            toml::to_string(&e).unwrap_or_else(|err| format!("# could not serialise: {err}\n"));
        format!(
            "# Effective configuration of cruise {} ({}), every default filled in.\n{body}",
            self.name,
            self.file.display()
        )
    }

    /// Read and check a `cruise.toml`: syntax, keys, types, that cast ids
    /// are unique and that every named file exists.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(file).map_err(|e| ConfigError {
            file: file.to_path_buf(),
            key: None,
            line: None,
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(file, &text)
    }

    /// Parse the text of a `cruise.toml` that lives at `file`.
    pub fn parse(file: &Path, text: &str) -> Result<Self, ConfigError> {
        let err = |key: Option<String>, span: Option<std::ops::Range<usize>>, message: String| {
            ConfigError {
                file: file.to_path_buf(),
                key,
                line: span.map(|s| line_of(text, s.start)),
                message,
            }
        };
        let raw: RawCruise = toml::from_str(text).map_err(|e| {
            let message = e.message().to_string();
            err(None, e.span(), message)
        })?;
        let base = file.parent().unwrap_or(Path::new("."));
        let resolve = |key: String, value: &Spanned<String>| -> Result<PathBuf, ConfigError> {
            let path = base.join(value.get_ref());
            input_file_problem(&path)
                .map_or(Ok(path), |why| Err(err(Some(key), Some(value.span()), why)))
        };
        let name = raw.cruise.name.get_ref().trim().to_string();
        if let Err(why) = check_name(&name) {
            return Err(err(
                Some("cruise.name".into()),
                Some(raw.cruise.name.span()),
                format!("cruise name '{}' {why}", name.escape_debug()),
            ));
        }
        let nav = raw
            .nav
            .as_ref()
            .map(|t| resolve("nav.path".into(), &t.path))
            .transpose()?;
        let sadcp = raw
            .sadcp
            .as_ref()
            .map(|t| resolve("sadcp.path".into(), &t.path))
            .transpose()?;
        let sadcp_constraint_sigma_m_s = match raw
            .sadcp
            .as_ref()
            .and_then(|t| t.constraint_sigma_m_s.as_ref())
        {
            Some(v) if !(v.get_ref().is_finite() && *v.get_ref() > 0.0) => {
                return Err(err(
                    Some("sadcp.constraint_sigma_m_s".into()),
                    Some(v.span()),
                    format!(
                        "the SADCP constraint's standard error must be a positive number of m/s, not {}",
                        v.get_ref()
                    ),
                ));
            }
            v => v.map(|v| *v.get_ref()),
        };
        let mut casts: Vec<CastConfig> = Vec::with_capacity(raw.cast.len());
        for (i, c) in raw.cast.iter().enumerate() {
            let id = c.id.get_ref().clone();
            let problem = check_name(&id).err().map(|e| e.to_string()).or_else(|| {
                if RESERVED_IDS.iter().any(|r| r.eq_ignore_ascii_case(&id))
                    || id.eq_ignore_ascii_case(&name)
                {
                    Some(format!(
                        "is taken by a cruise-wide product (reserved: {}, and the cruise name)",
                        RESERVED_IDS.join(", ")
                    ))
                } else {
                    casts
                        .iter()
                        .any(|other| other.id.eq_ignore_ascii_case(&id))
                        .then(|| "is used twice (ids differing only in case count as one: they are one file on some file systems)".into())
                }
            });
            if let Some(why) = problem {
                return Err(err(
                    Some(format!("cast[{i}].id")),
                    Some(c.id.span()),
                    format!("cast id '{}' {why}", id.escape_debug()),
                ));
            }
            let opt = |name: &str, v: &Option<Spanned<String>>| {
                v.as_ref()
                    .map(|v| resolve(format!("cast[{i}].{name}"), v))
                    .transpose()
            };
            casts.push(CastConfig {
                down: resolve(format!("cast[{i}].down"), &c.down)?,
                up: opt("up", &c.up)?,
                ctd: opt("ctd", &c.ctd)?,
                group: c.group.clone(),
                clock_offset_s: c.clock_offset_s,
                declination_deg: c.declination_deg,
                id,
            });
        }
        if casts.is_empty() {
            return Err(err(None, None, "no [[cast]] tables".into()));
        }
        Ok(Cruise {
            file: file.to_path_buf(),
            name,
            nav,
            sadcp,
            sadcp_constraint_sigma_m_s,
            casts,
            shear: ladcp_shear::Config {
                processing: raw.processing,
                editing: raw.editing,
                inversion: raw.inversion,
                lag: (&raw.lag).into(),
                ..ladcp_shear::Config::default()
            },
            heading: raw.heading,
            output: raw.output,
            checks: raw.checks,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch folder with `files` in it, removed when dropped.
    fn dir_with(files: &[&str]) -> crate::api::TempDir {
        let dir = crate::api::TempDir::new().unwrap();
        for f in files {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        dir
    }

    #[test]
    fn reads_the_spec_example() {
        let dir = dir_with(&["m.000", "s.000", "c.cnv"]);
        let text = "[cruise]\nname = \"AB1705\"\n\n[[cast]]\nid = \"004\"\ndown = \"m.000\"\nup = \"s.000\"\nctd = \"c.cnv\"\n";
        let c = Cruise::parse(&dir.join("cruise.toml"), text).unwrap();
        assert_eq!(c.name, "AB1705");
        assert_eq!(c.casts.len(), 1);
        assert_eq!(c.casts[0].up.as_deref(), Some(dir.join("s.000").as_path()));
        assert!(c.nav.is_none());
    }

    #[test]
    fn unknown_key_names_line() {
        let dir = dir_with(&["m.000"]);
        let text =
            "[cruise]\nname = \"X\"\n\n[[cast]]\nid = \"1\"\ndown = \"m.000\"\ndwn = \"m.000\"\n";
        let e = Cruise::parse(&dir.join("cruise.toml"), text).unwrap_err();
        assert_eq!(e.line, Some(7), "{e}");
        assert!(e.to_string().contains("dwn"), "{e}");
    }

    #[test]
    fn missing_file_names_key_and_line() {
        let dir = dir_with(&["m.000"]);
        let text = "[cruise]\nname = \"X\"\n[[cast]]\nid = \"1\"\ndown = \"m.000\"\n[[cast]]\nid = \"2\"\ndown = \"nope.000\"\n";
        let e = Cruise::parse(&dir.join("cruise.toml"), text).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("cast[1].down"));
        assert_eq!(e.line, Some(8));
    }

    /// The SADCP constraint's standard error: read, round-tripped through
    /// the effective configuration, and a non-positive one is an error
    /// naming the key and its line.
    #[test]
    fn sadcp_constraint_key() {
        let dir = dir_with(&["m.000", "s.nc"]);
        let text = |v: &str| {
            format!(
                "[cruise]\nname = \"X\"\n[sadcp]\npath = \"s.nc\"\nconstraint_sigma_m_s = {v}\n[[cast]]\nid = \"1\"\ndown = \"m.000\"\n"
            )
        };
        let c = Cruise::parse(&dir.join("cruise.toml"), &text("0.02")).unwrap();
        assert_eq!(c.sadcp_constraint_sigma_m_s, Some(0.02));
        let b = Cruise::parse(&dir.join("effective.toml"), &c.effective_toml()).unwrap();
        assert_eq!(b.sadcp_constraint_sigma_m_s, Some(0.02));
        for bad in ["0.0", "-0.01", "nan"] {
            let e = Cruise::parse(&dir.join("cruise.toml"), &text(bad)).unwrap_err();
            assert_eq!(e.key.as_deref(), Some("sadcp.constraint_sigma_m_s"), "{e}");
            assert_eq!(e.line, Some(5), "{e}");
        }
    }

    /// The effective configuration is itself a complete cruise file that
    /// reads back to the same configuration.
    #[test]
    fn effective_configuration_round_trips() {
        let dir = dir_with(&["m.000", "c.cnv"]);
        let text = "[cruise]\nname = \"X\"\n[editing]\nmax_tilt_deg = 15.0\n[heading]\nmodel = \"field\"\n[heading.search]\nwindow = 3\n[lag]\nsearch_half_width_s = 120.0\nmin_windows = 2\n[checks]\nforce = true\n[[cast]]\nid = \"1\"\ndown = \"m.000\"\nctd = \"c.cnv\"\ngroup = \"g\"\nclock_offset_s = 2.5\n";
        let a = Cruise::parse(&dir.join("cruise.toml"), text).unwrap();
        let eff = a.effective_toml();
        let b = Cruise::parse(&dir.join("effective.toml"), &eff).unwrap();
        assert_eq!(a.shear.editing, b.shear.editing);
        assert_eq!(a.shear.editing.max_tilt_deg, 15.0);
        assert_eq!(a.heading, b.heading);
        assert_eq!(b.heading.search.window, 3);
        // The lag search settings reach the shear crate's configuration.
        assert_eq!(a.shear.lag, b.shear.lag);
        assert_eq!(b.shear.lag.search_half_width_s, 120.0);
        assert_eq!(b.shear.lag.min_windows, 2);
        assert_eq!(b.shear.lag.grid_s, 1.0);
        assert!(b.checks.force);
        assert_eq!(a.shear.inversion, b.shear.inversion);
        assert_eq!(a.shear.processing, b.shear.processing);
        assert_eq!(a.casts[0].down, b.casts[0].down);
        assert_eq!(b.casts[0].clock_offset_s, Some(2.5));
        assert_eq!(b.casts[0].group.as_deref(), Some("g"));
    }

    #[test]
    fn duplicate_id_and_wrong_type() {
        let dir = dir_with(&["m.000"]);
        let dup = "[cruise]\nname = \"X\"\n[[cast]]\nid = \"1\"\ndown = \"m.000\"\n[[cast]]\nid = \"1\"\ndown = \"m.000\"\n";
        let e = Cruise::parse(&dir.join("cruise.toml"), dup).unwrap_err();
        assert!(e.message.contains("twice"), "{e}");
        let wrong = "[cruise]\nname = 5\n[[cast]]\nid = \"1\"\ndown = \"m.000\"\n";
        let e = Cruise::parse(&dir.join("cruise.toml"), wrong).unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
    }
}
