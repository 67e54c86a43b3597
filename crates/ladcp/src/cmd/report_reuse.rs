//! `ladcp report` after `ladcp heading` on the same folder: the report
//! pages, figures and NetCDF files that `heading` wrote are reused, without
//! reading, processing or fitting any cast again, when they are current.
//!
//! Current means: the folder's `COMPLETE` says a `heading` run (or a
//! `report` run that reused one) finished over as many casts as the cruise
//! has, none failed; every cast's `nc/<cast>.nc` records as its inputs
//! (`input_files`: role, path, sha256) exactly the files the cruise names
//! now, with the same SHA-256, and as its `configuration` the effective
//! configuration of now; the pages of `report/` and the figures they link
//! are there. Anything else (a changed input or configuration, a missing
//! product) and the cruise is processed again as a first `report` would:
//! the heading fit couples the casts (running mean, cruise-wide field
//! model), so one changed cast can change the others' corrections.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::atomic::write_bytes_atomic;
use crate::config::Cruise;
use crate::layout::Layout;
use crate::provenance::sha256_file;
use crate::report;

/// What an earlier run left in the output folder: its `COMPLETE` marker,
/// read before the folder is prepared (which removes it).
pub(crate) struct Earlier(Option<String>);

impl Earlier {
    /// The `COMPLETE` of folder `out`, if there is one.
    pub(crate) fn read(out: &Path) -> Self {
        Earlier(std::fs::read_to_string(out.join("COMPLETE")).ok())
    }
}

/// The reused report: the pages of `report/` relinked for the folder's root.
pub(crate) struct Reused {
    /// Casts whose products were found current.
    pub(crate) casts: usize,
    /// Pages written, index first.
    pub(crate) pages: Vec<PathBuf>,
}

fn marker_value<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    text.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then(|| v.trim().trim_matches('"'))
    })
}

/// Why the earlier products are not current, in words, or `None` when
/// they are (see the module documentation).
fn stale(cruise: &Cruise, out: &Layout, earlier: &Earlier) -> Option<String> {
    let Some(text) = &earlier.0 else {
        return Some("no finished earlier run in the folder (no COMPLETE)".into());
    };
    let command = marker_value(text, "command").unwrap_or_default();
    if !(command == "heading" || command == "report" && marker_value(text, "reused").is_some()) {
        return Some(format!(
            "the earlier run was `{command}`, not `heading`: its products hold no heading fit to report"
        ));
    }
    let n = cruise.casts.len().to_string();
    if marker_value(text, "casts") != Some(n.as_str()) || marker_value(text, "failed") != Some("0")
    {
        let of = |key| marker_value(text, key).unwrap_or("?");
        return Some(format!(
            "the earlier run covered {} casts ({} failed), this report covers {n}",
            of("casts"),
            of("failed")
        ));
    }
    // The cruise-wide inputs, hashed once.
    let shared: Vec<String> = [("nav", &cruise.nav), ("sadcp", &cruise.sadcp)]
        .into_iter()
        .filter_map(|(role, p)| Some(input_line(role, p.as_ref()?, sha256_file(p.as_ref()?))))
        .collect();
    let configuration = cruise.effective_toml();
    cruise.casts.par_iter().find_map_first(|c| {
        let why = |what: String| Some(format!("cast {}: {what}", c.id));
        let path = match out.netcdf(&c.id) {
            Ok(p) => p,
            Err(e) => return why(e.to_string()),
        };
        let reader = match netcdf3::FileReader::open(&path) {
            Ok(r) => r,
            Err(e) => return why(format!("{}: {e:?}", path.display())),
        };
        let ds = reader.data_set();
        let attr = |name: &str| ds.get_global_attr_as_string(name).unwrap_or_default();
        if attr("configuration") != configuration {
            return why(format!(
                "the configuration differs from that recorded in {}",
                path.display()
            ));
        }
        let mut lines: Vec<String> = [
            ("down", Some(&c.down)),
            ("up", c.up.as_ref()),
            ("ctd", c.ctd.as_ref()),
        ]
        .into_iter()
        .filter_map(|(role, p)| Some(input_line(role, p?, sha256_file(p?))))
        .collect();
        lines.extend(shared.iter().cloned());
        let recorded = attr("input_files");
        let recorded: Vec<&str> = recorded.lines().collect();
        match lines.iter().find(|l| !recorded.contains(&l.as_str())) {
            Some(l) => why(format!(
                "input {l} is not what {} records: changed or new",
                path.display()
            )),
            None if recorded.len() != lines.len() => why(format!(
                "{} records inputs the cruise no longer names",
                path.display()
            )),
            None => None,
        }
    })
}

/// One line of a NetCDF file's `input_files` for the file at `path` now
/// (its checksum, or why it could not be read).
fn input_line(role: &str, path: &Path, sha256: anyhow::Result<String>) -> String {
    match sha256 {
        // As `netcdf::write_cast` writes each of `input_files`.
        Ok(sha256) => format!("{role}: {} sha256:{sha256}", path.display()),
        Err(e) => format!("{role}: {} unreadable ({e:#})", path.display()),
    }
}

/// `page`, written by `heading` into `report/` (its casts' pages one folder
/// further down: `up` is `""` or `"../"`), as the report of the folder's
/// root shows it: figures linked from `figures/`, or embedded when
/// `embed`. `None` when a figure it names is missing or the page embeds
/// its figures already while links are asked for.
fn relink(page: &str, up: &str, root: &Path, embed: bool) -> Option<String> {
    let from = format!(" src=\"{up}../figures/");
    if !page.contains(&from) {
        // No linked figure: either none at all, or embedded ones, which
        // stay as they are only where embedding is asked for.
        return (embed || !page.contains(" src=\"data:")).then(|| page.to_string());
    }
    let mut out = String::with_capacity(page.len());
    let mut rest = page;
    while let Some(i) = rest.find(&from) {
        out.push_str(&rest[..i]);
        let after = &rest[i + from.len()..];
        let end = after.find('"')?;
        let link = &after[..end];
        if embed {
            let bytes = std::fs::read(root.join("figures").join(percent_decode(link)?)).ok()?;
            out.push_str(" src=\"data:image/png;base64,");
            out.push_str(&report::base64(&bytes));
        } else {
            if !root.join("figures").join(percent_decode(link)?).is_file() {
                return None;
            }
            out.push_str(&format!(" src=\"{up}figures/{link}"));
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    Some(out)
}

/// A figure link's path (`<folder>/<stem>.png`, percent-encoded segments).
fn percent_decode(link: &str) -> Option<PathBuf> {
    let b = link.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    let s = String::from_utf8(out).ok()?;
    // Only `<folder>/<file>`, plain components.
    let mut parts = s.split('/');
    let (Some(a), Some(f), None) = (parts.next(), parts.next(), parts.next()) else {
        return None;
    };
    let plain = |p: &str| !p.is_empty() && p != "." && p != ".." && !p.contains('\\');
    (plain(a) && plain(f)).then(|| Path::new(a).join(f))
}

/// The report of folder `out` from the products an earlier `heading` run
/// left there, when they are current (the module documentation says when);
/// otherwise why not, in words.
pub(crate) fn reuse(
    cruise: &Cruise,
    out: &Layout,
    earlier: &Earlier,
    embed: bool,
) -> Result<Reused, String> {
    if let Some(why) = stale(cruise, out, earlier) {
        return Err(why);
    }
    let root = out.root();
    let from = out.report();
    let ids: Vec<&str> = cruise.casts.iter().map(|c| c.id.as_str()).collect();
    let mut jobs = vec![(from.join("index.html"), root.join("index.html"), "")];
    for stem in report::page_stems(&ids) {
        let name = format!("{stem}.html");
        jobs.push((
            from.join("casts").join(&name),
            root.join("casts").join(&name),
            "../",
        ));
    }
    let pages: Vec<(PathBuf, String)> = jobs
        .par_iter()
        .map(|(src, dst, up)| {
            let page = std::fs::read_to_string(src)
                .map_err(|e| format!("{}: {e}", src.display()))?;
            let page = relink(&page, up, root, embed).ok_or_else(|| {
                format!(
                    "{}: a figure it shows is missing, or its figures are embedded where links are asked for",
                    src.display()
                )
            })?;
            Ok((dst.clone(), page))
        })
        .collect::<Result<_, String>>()?;
    let casts = root.join("casts");
    std::fs::create_dir_all(&casts).map_err(|e| format!("{}: {e}", casts.display()))?;
    for (dst, page) in &pages {
        write_bytes_atomic(dst, page.as_bytes()).map_err(|e| e.to_string())?;
    }
    Ok(Reused {
        casts: cruise.casts.len(),
        pages: pages.into_iter().map(|(p, _)| p).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure_links_decode_to_plain_folder_and_file_only() {
        assert_eq!(
            percent_decode("001/track.png"),
            Some(Path::new("001").join("track.png"))
        );
        assert_eq!(
            percent_decode("a%20b/x.png"),
            Some(Path::new("a b").join("x.png"))
        );
        for bad in [
            "../x.png",
            "a/b/c.png",
            "x.png",
            "%2E%2E/x.png",
            "a/%zz.png",
        ] {
            assert_eq!(percent_decode(bad), None, "{bad}");
        }
    }
}
