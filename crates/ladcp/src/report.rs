//! The HTML report of a cruise (`ladcp report`).
//!
//! `index.html` holds the cruise tables (casts, heading results, the
//! Table 2 statistics before and after) and the cruise figures; one page per
//! cast, `casts/<cast>.html`, holds its figures and tables. Pages have
//! inline CSS and no scripts. Figures are linked to the PNG files written
//! beside the report ([`Figures::Linked`]), or embedded as base64 PNG
//! ([`Figures::Embedded`], `--self-contained`), so that one folder (or one
//! page) can be mailed or opened offline. Every string from the data is
//! HTML-escaped.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::atomic::{OutputError, write_bytes_atomic};
use crate::plot::{Figure, cast_figures, cruise_figures};
use crate::products::{CastProduct, CruiseProduct, DiffStats, HeadingResult, SadcpComparison};

const CSS: &str = "body{font-family:DejaVu Sans,Verdana,sans-serif;margin:2em auto;max-width:1500px;padding:0 1em;color:#111}\
h1{font-size:1.6em}h2{font-size:1.3em;margin-top:2em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:1em 0;font-size:.9em}\
th,td{border:1px solid #bbb;padding:.25em .6em;text-align:right}\
th{background:#eee}td.t,th.t{text-align:left}tr:nth-child(even) td{background:#f7f7f7}\
figure{margin:1.5em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}\
figcaption{font-size:.9em;color:#333}.flag{color:#a40}.note{color:#555}nav a{margin-right:1em}";

/// Escapes `&`, `<`, `>`, `"` and `'` for HTML text and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 (RFC 4648, with padding).
pub(crate) fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ALPHABET[((n >> (18 - 6 * k)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// File stems for the cast pages: the id with every character other than
/// ASCII letters, digits, `-`, `_` and `.` replaced by `_`, made unique by
/// a `-<n>` suffix where two ids would collide, never starting with `.`.
pub fn cast_page_stems(cruise: &CruiseProduct) -> Vec<String> {
    let ids: Vec<&str> = cruise.casts.iter().map(|c| c.id.as_str()).collect();
    page_stems(&ids)
}

/// [`cast_page_stems`] of the casts `ids`, in their order.
pub fn page_stems(ids: &[&str]) -> Vec<String> {
    let mut stems: Vec<String> = Vec::with_capacity(ids.len());
    for (i, id) in ids.iter().enumerate() {
        let mut s: String = id
            .chars()
            .map(|ch| {
                if ch.is_ascii_alphanumeric() || "-_.".contains(ch) {
                    ch
                } else {
                    '_'
                }
            })
            .collect();
        if s.is_empty() || s.starts_with('.') {
            s.insert_str(0, "cast_");
        }
        if stems.contains(&s) {
            s = format!("{s}-{i}");
        }
        stems.push(s);
    }
    stems
}

fn fmt(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{:.*}", decimals, v + 0.0)
    } else {
        "–".to_string()
    }
}

/// How the report shows its figures.
#[derive(Clone, Copy, Debug)]
pub enum Figures<'a> {
    /// Rendered and embedded in each page as base64 PNG: self-contained
    /// pages, at the cost of rendering every figure again.
    Embedded,
    /// Linked to the PNG files already written: the figures folder as a
    /// URL relative to the report's folder (e.g. `../figures`), which holds
    /// `<cast>/<name>.png` and `cruise/<name>.png`.
    Linked(&'a str),
}

/// Percent-encodes what a relative URL path segment may not hold as it is
/// (cast ids are checked plain names, but `.` and `-` are all they need).
fn url_segment(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// One figure; `folder` is its figures subfolder (`cruise` or the cast id)
/// and `up` the path from the page to the report's folder (`""` or `"../"`).
fn figure_html(
    out: &mut String,
    fig: &Figure<'_>,
    figures: Figures<'_>,
    folder: &str,
    up: &str,
) -> Result<(), OutputError> {
    let (w, h) = fig.size();
    let caption = escape(fig.caption());
    let src = match figures {
        Figures::Embedded => format!("data:image/png;base64,{}", base64(&fig.png()?)),
        Figures::Linked(rel) => format!(
            "{up}{}/{}/{}.png",
            escape(rel),
            url_segment(folder),
            url_segment(&fig.file_stem())
        ),
    };
    let _ = writeln!(
        out,
        "<figure><img width=\"{w}\" height=\"{h}\" alt=\"{caption}\" src=\"{src}\"><figcaption>{caption}</figcaption></figure>"
    );
    Ok(())
}

fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n{body}<p class=\"note\">Written by ladcp {}.</p>\n</body>\n</html>\n",
        escape(title),
        env!("CARGO_PKG_VERSION")
    )
}

fn table(
    out: &mut String,
    head: &[&str],
    rows: impl IntoIterator<Item = Vec<String>>,
    text_cols: usize,
) {
    out.push_str("<table>\n<tr>");
    for (i, h) in head.iter().enumerate() {
        let class = if i < text_cols { " class=\"t\"" } else { "" };
        let _ = write!(out, "<th{class}>{}</th>", escape(h));
    }
    out.push_str("</tr>\n");
    for row in rows {
        out.push_str("<tr>");
        for (i, cell) in row.iter().enumerate() {
            let class = if i < text_cols { " class=\"t\"" } else { "" };
            // Cells are escaped by the caller where they hold data text;
            // links are built from escaped parts.
            let _ = write!(out, "<td{class}>{cell}</td>");
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
}

fn cast_row(c: &CastProduct, link: Option<&str>) -> Vec<String> {
    let id = escape(&c.id);
    vec![
        link.map_or(id.clone(), |href| {
            format!("<a href=\"{}\">{id}</a>", escape(href))
        }),
        escape(&c.start.to_iso8601()),
        escape(&c.end.to_iso8601()),
        fmt(c.lat_deg, 4),
        fmt(c.lon_deg, 4),
        fmt(c.max_depth_m, 0),
        fmt(c.bottom_depth_m, 0),
        fmt(c.declination_deg, 2),
        escape(
            &c.notes
                .iter()
                .chain(c.warnings.iter())
                .cloned()
                .collect::<Vec<_>>()
                .join("; "),
        ),
    ]
}

/// The warnings of every cast, as a list per cast (empty string when none).
fn warnings_html(casts: &[CastProduct]) -> String {
    let mut b = String::new();
    for c in casts.iter().filter(|c| !c.warnings.is_empty()) {
        let _ = writeln!(
            b,
            "<h3>cast {}</h3>\n<ul class=\"warnings\">",
            escape(&c.id)
        );
        for w in &c.warnings {
            let _ = writeln!(b, "<li>{}</li>", escape(w));
        }
        b.push_str("</ul>\n");
    }
    b
}

const CAST_HEAD: [&str; 9] = [
    "cast",
    "start (UTC)",
    "end (UTC)",
    "lat (°N)",
    "lon (°E)",
    "max depth (m)",
    "bottom (m)",
    "declination (°E)",
    "notes",
];

const HEADING_HEAD: [&str; 17] = [
    "cast",
    "group",
    "A (°)",
    "B (°)",
    "R (°)",
    "φ (°)",
    "|Δ| before (m/s)",
    "|Δ| after (m/s)",
    "Δu before (m/s)",
    "Δv before (m/s)",
    "Δu after (m/s)",
    "Δv after (m/s)",
    "n before",
    "n after",
    "dip-pole distance (km)",
    "flags",
    "correction",
];

fn heading_row(h: &HeadingResult) -> Vec<String> {
    vec![
        escape(&h.cast),
        escape(&h.group),
        fmt(h.a_deg, 2),
        fmt(h.b_deg, 2),
        fmt(h.amplitude_deg, 2),
        fmt(h.phase_deg, 1),
        fmt(h.before.err_m_s, 4),
        fmt(h.after.err_m_s, 4),
        fmt(h.before.du_m_s, 4),
        fmt(h.before.dv_m_s, 4),
        fmt(h.after.du_m_s, 4),
        fmt(h.after.dv_m_s, 4),
        h.before.n_compared.to_string(),
        h.after.n_compared.to_string(),
        fmt(h.dip_pole_distance_km, 0),
        format!(
            "<span class=\"flag\">{}</span>",
            escape(
                &h.flags
                    .iter()
                    .map(|f| format!("{f}: {}", crate::provenance::flag_words(f)))
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        ),
        escape(&h.decision),
    ]
}

fn stats_cells(s: &DiffStats) -> [String; 6] {
    [
        fmt(s.mean_du_m_s, 4),
        fmt(s.mean_dv_m_s, 4),
        fmt(s.mean_magnitude_m_s, 4),
        fmt(s.rms_du_m_s, 4),
        fmt(s.rms_dv_m_s, 4),
        s.n.to_string(),
    ]
}

fn comparison_rows(
    before: Option<&SadcpComparison>,
    after: Option<&SadcpComparison>,
) -> Vec<Vec<String>> {
    [("before correction", before), ("after correction", after)]
        .into_iter()
        .filter_map(|(label, c)| {
            c.map(|c| {
                vec![
                    label.to_string(),
                    fmt(c.du_m_s, 4),
                    fmt(c.dv_m_s, 4),
                    fmt(c.err_m_s, 4),
                    c.n_compared.to_string(),
                ]
            })
        })
        .collect()
}

fn index_html(
    cruise: &CruiseProduct,
    stems: &[String],
    figures: Figures<'_>,
) -> Result<String, OutputError> {
    let mut b = String::new();
    let _ = writeln!(b, "<h1>{}: LADCP report</h1>", escape(&cruise.name));
    b.push_str("<nav><a href=\"#casts\">casts</a><a href=\"#warnings\">warnings</a><a href=\"#heading\">heading correction</a><a href=\"#table2\">Table 2</a><a href=\"#figures\">figures</a></nav>\n");
    let _ = writeln!(b, "<h2 id=\"casts\">Casts ({})</h2>", cruise.casts.len());
    let links: Vec<String> = stems.iter().map(|s| format!("casts/{s}.html")).collect();
    table(
        &mut b,
        &CAST_HEAD,
        cruise
            .casts
            .iter()
            .zip(&links)
            .map(|(c, l)| cast_row(c, Some(l))),
        1,
    );

    let n_warned = cruise
        .casts
        .iter()
        .filter(|c| !c.warnings.is_empty())
        .count();
    let _ = writeln!(b, "<h2 id=\"warnings\">Warnings ({n_warned} casts)</h2>");
    if n_warned == 0 {
        b.push_str("<p>No warnings.</p>\n");
    } else {
        b.push_str(&warnings_html(&cruise.casts));
    }

    b.push_str("<h2 id=\"heading\">Heading correction</h2>\n");
    if cruise.heading.is_empty() {
        b.push_str("<p>No heading fit in these products.</p>\n");
    } else {
        b.push_str("<p>H<sub>err</sub> = A sin H + B cos H = R sin(H + φ); Δ is LADCP minus SADCP, averaged over the compared depth cells at the start and end of each cast.</p>\n");
        table(
            &mut b,
            &HEADING_HEAD,
            cruise.heading.iter().map(heading_row),
            2,
        );
    }

    b.push_str("<h2 id=\"table2\">LADCP - SADCP differences before and after the correction (Table 2)</h2>\n");
    if cruise.table2.is_empty() {
        b.push_str("<p>No statistics in these products.</p>\n");
    } else {
        let head = [
            "group",
            "mean Δu before (m/s)",
            "mean Δv before (m/s)",
            "mean |Δ| before (m/s)",
            "RMS Δu before (m/s)",
            "RMS Δv before (m/s)",
            "n before",
            "mean Δu after (m/s)",
            "mean Δv after (m/s)",
            "mean |Δ| after (m/s)",
            "RMS Δu after (m/s)",
            "RMS Δv after (m/s)",
            "n after",
        ];
        let rows = cruise.table2.iter().map(|r| {
            let mut row = vec![escape(&r.group)];
            row.extend(stats_cells(&r.before));
            row.extend(stats_cells(&r.after));
            row
        });
        table(&mut b, &head, rows, 1);
    }

    b.push_str("<h2 id=\"figures\">Figures</h2>\n");
    for fig in cruise_figures(cruise) {
        figure_html(&mut b, &fig, figures, "cruise", "")?;
    }
    Ok(page(&format!("{}: LADCP report", cruise.name), &b))
}

fn cast_html(
    cruise: &CruiseProduct,
    cast: &CastProduct,
    figures: Figures<'_>,
) -> Result<String, OutputError> {
    let mut b = String::new();
    let _ = writeln!(
        b,
        "<p><a href=\"../index.html\">{}: all casts</a></p>",
        escape(&cruise.name)
    );
    let _ = writeln!(
        b,
        "<h1>{} cast {}</h1>",
        escape(&cast.cruise),
        escape(&cast.id)
    );
    table(&mut b, &CAST_HEAD, [cast_row(cast, None)], 1);
    if !cast.warnings.is_empty() {
        b.push_str("<h2>Warnings</h2>\n");
        b.push_str(&warnings_html(std::slice::from_ref(cast)));
    }

    let rows = comparison_rows(cast.before.as_ref(), cast.after.as_ref());
    if !rows.is_empty() {
        b.push_str("<h2>Comparison with the SADCP</h2>\n");
        table(
            &mut b,
            &[
                "",
                "mean Δu (m/s)",
                "mean Δv (m/s)",
                "mean |Δ| (m/s)",
                "cells compared",
            ],
            rows,
            1,
        );
    }
    if let Some(h) = cruise.heading_of(&cast.id) {
        b.push_str("<h2>Heading correction</h2>\n");
        table(&mut b, &HEADING_HEAD, [heading_row(h)], 2);
    }
    if let Some(f) = &cast.error_field {
        let _ = writeln!(
            b,
            "<p>Chosen (A, B) = ({}°, {}°) ± ({}°, {}°), one standard deviation.</p>",
            fmt(f.chosen_a_deg, 2),
            fmt(f.chosen_b_deg, 2),
            fmt(f.a_err_deg, 2),
            fmt(f.b_err_deg, 2)
        );
    }
    b.push_str("<h2>Figures</h2>\n");
    for fig in cast_figures(cast) {
        figure_html(&mut b, &fig, figures, &cast.id, "../")?;
    }
    if let Some(p) = &cast.profiles.combined {
        b.push_str("<h2>Final profile</h2>\n");
        let rows = (0..p.len()).map(|i| {
            let at = |v: &[f64], d| v.get(i).map_or("–".to_string(), |x| fmt(*x, d));
            vec![
                at(&p.depth_m, 1),
                at(&p.u_m_s, 4),
                at(&p.v_m_s, 4),
                at(&p.u_err_m_s, 4),
                at(&p.v_err_m_s, 4),
            ]
        });
        table(
            &mut b,
            &[
                "depth (m)",
                "u (m/s)",
                "v (m/s)",
                "u error (m/s)",
                "v error (m/s)",
            ],
            rows,
            0,
        );
    }
    Ok(page(&format!("{} cast {}", cast.cruise, cast.id), &b))
}

/// Writes `index.html` and `casts/<cast>.html` under `dir` (created if
/// missing), each atomically; cast pages are rendered in parallel. Returns
/// the paths written, index first.
pub fn write_report(
    dir: &Path,
    cruise: &CruiseProduct,
    figures: Figures<'_>,
) -> Result<Vec<PathBuf>, OutputError> {
    let casts_dir = dir.join("casts");
    std::fs::create_dir_all(&casts_dir).map_err(|source| OutputError::Io {
        path: casts_dir.clone(),
        source,
    })?;
    let stems = cast_page_stems(cruise);
    let index = dir.join("index.html");
    write_bytes_atomic(&index, index_html(cruise, &stems, figures)?.as_bytes())?;
    let pages: Vec<PathBuf> = cruise
        .casts
        .par_iter()
        .zip(stems.par_iter())
        .map(|(cast, stem)| {
            let path = casts_dir.join(format!("{stem}.html"));
            write_bytes_atomic(&path, cast_html(cruise, cast, figures)?.as_bytes())?;
            Ok(path)
        })
        .collect::<Result<_, OutputError>>()?;
    Ok(std::iter::once(index).chain(pages).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_the_five_specials() {
        assert_eq!(
            escape(r#"<a href="x">&'</a>"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;"
        );
        assert_eq!(escape("plain 004 é"), "plain 004 é");
    }

    #[test]
    fn base64_matches_rfc4648_test_vectors() {
        // RFC 4648 section 10.
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), expected, "{input}");
        }
    }
}
