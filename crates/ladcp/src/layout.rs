//! The output folder's layout: every product path is built here, and only
//! here, from the `--out` folder and names (cast ids, the cruise name,
//! figure names) that come from the configuration.
//!
//! Each name becomes exactly one path component. A name that would not
//! (empty, `.` or `..`, a separator, an absolute path, a NUL) is refused with
//! [`OutputError::UnsafeName`], so no product can land outside `--out`
//! whatever a `cruise.toml` says. The configuration already refuses such
//! ids (`config::check_name`); this is the second wall, for library callers
//! that build a [`crate::config::Cruise`] by hand.

use std::path::{Component, Path, PathBuf};

use crate::atomic::OutputError;

/// The output folder of one run.
#[derive(Clone, Debug)]
pub struct Layout {
    root: PathBuf,
}

/// `name` as one plain path component, or why not.
fn component(name: &str) -> Result<&str, &'static str> {
    if name.is_empty() {
        return Err("empty");
    }
    if name.contains(['/', '\\', '\0']) {
        return Err("contains a path separator or NUL");
    }
    let mut parts = Path::new(name).components();
    match (parts.next(), parts.next()) {
        (Some(Component::Normal(_)), None) => Ok(name),
        _ => Err("is not a plain file name"),
    }
}

impl Layout {
    /// The layout under `root` (the `--out` folder).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Layout { root: root.into() }
    }

    /// The `--out` folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `root/folder/.../<name><suffix>`: every folder and `name` must be one
    /// plain path component; `suffix` is ours (an extension).
    pub fn path(&self, folders: &[&str], name: &str, suffix: &str) -> Result<PathBuf, OutputError> {
        let mut path = self.root.clone();
        for part in folders.iter().copied().chain([name]) {
            let part = component(part).map_err(|why| OutputError::UnsafeName {
                root: self.root.clone(),
                name: part.to_string(),
                why,
            })?;
            path.push(part);
        }
        if !suffix.is_empty() {
            let mut s = path.into_os_string();
            s.push(suffix);
            path = PathBuf::from(s);
        }
        debug_assert!(path.starts_with(&self.root));
        Ok(path)
    }

    /// A folder under the root (`nc`, `figures/<cast>`, ...).
    pub fn folder(&self, folders: &[&str]) -> Result<PathBuf, OutputError> {
        match folders.split_last() {
            Some((last, parents)) => self.path(parents, last, ""),
            None => Ok(self.root.clone()),
        }
    }

    /// `summary.csv`.
    pub fn summary_csv(&self) -> PathBuf {
        self.root.join("summary.csv")
    }

    /// `heading.csv`.
    pub fn heading_csv(&self) -> PathBuf {
        self.root.join("heading.csv")
    }

    /// `table2.csv`.
    pub fn table2_csv(&self) -> PathBuf {
        self.root.join("table2.csv")
    }

    /// `logs/inputs.log`.
    pub fn inputs_log(&self) -> PathBuf {
        self.root.join("logs").join("inputs.log")
    }

    /// `logs/heading.log`: the heading fit's decisions.
    pub fn heading_log(&self) -> PathBuf {
        self.root.join("logs").join("heading.log")
    }

    /// `profiles/<cast>.csv`.
    pub fn profile_csv(&self, cast: &str) -> Result<PathBuf, OutputError> {
        self.path(&["profiles"], cast, ".csv")
    }

    /// `logs/<cast>.log`.
    pub fn cast_log(&self, cast: &str) -> Result<PathBuf, OutputError> {
        self.path(&["logs"], cast, ".log")
    }

    /// `nc/<cast>.nc` (and `nc/<cruise>.nc` for the cruise file).
    pub fn netcdf(&self, name: &str) -> Result<PathBuf, OutputError> {
        self.path(&["nc"], name, ".nc")
    }

    /// `lad/<cast>.lad`: the LDEO-style ASCII profile.
    pub fn lad(&self, cast: &str) -> Result<PathBuf, OutputError> {
        self.path(&["lad"], cast, ".lad")
    }

    /// `odv/<cruise>.txt`: the ODV spreadsheet of the cruise.
    pub fn odv(&self, cruise: &str) -> Result<PathBuf, OutputError> {
        self.path(&["odv"], cruise, ".txt")
    }

    /// `figures/<cast>/` (and `figures/cruise/`).
    pub fn figures(&self, name: &str) -> Result<PathBuf, OutputError> {
        self.path(&["figures"], name, "")
    }

    /// `fields/<cruise>.nc`: the (A, B) error fields of every cast.
    pub fn fields_netcdf(&self, cruise: &str) -> Result<PathBuf, OutputError> {
        self.path(&["fields"], cruise, ".nc")
    }

    /// `fields/<cast>_<field>.csv`.
    pub fn field_csv(&self, cast: &str, field: &str) -> Result<PathBuf, OutputError> {
        self.path(&["fields"], cast, "")?;
        self.path(&["fields"], &format!("{cast}_{field}"), ".csv")
    }

    /// `report/` (for `ladcp heading`; `ladcp report` writes into the root).
    pub fn report(&self) -> PathBuf {
        self.root.join("report")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every traversal the hostile-inputs issue tried, and a few more: each is
    /// refused by every path builder that takes a name.
    #[test]
    fn no_name_reaches_outside_the_root() {
        let out = Layout::new("/tmp/ladcp-layout-out");
        let hostile = [
            "../../escaped",
            "/tmp/x/ESCAPE",
            "../summary",
            "..",
            ".",
            "",
            "a/b",
            "a\\b",
            "nul\0byte",
            "/",
            "../",
        ];
        for name in hostile {
            for result in [
                out.profile_csv(name),
                out.cast_log(name),
                out.netcdf(name),
                out.figures(name),
                out.field_csv(name, "raw"),
            ] {
                match result {
                    Err(OutputError::UnsafeName { name: n, .. }) => {
                        assert!(n.contains(name) || name.is_empty(), "{n} for {name:?}")
                    }
                    other => panic!("{name:?} gave {other:?}"),
                }
            }
        }
    }

    #[test]
    fn plain_names_stay_one_component_below_their_folder() {
        let out = Layout::new("/tmp/o");
        assert_eq!(
            out.profile_csv("004").unwrap(),
            Path::new("/tmp/o/profiles/004.csv")
        );
        assert_eq!(
            out.field_csv("a.b-1_x", "raw").unwrap(),
            Path::new("/tmp/o/fields/a.b-1_x_raw.csv")
        );
        assert_eq!(out.figures("...").unwrap(), Path::new("/tmp/o/figures/..."));
        assert_eq!(out.folder(&["nc"]).unwrap(), Path::new("/tmp/o/nc"));
    }
}
