//! Products: NetCDF files read back, figures decoded, the report checked
//! for self-containment and escaping. Include from `tests/it/main.rs` with
//! `#[path = "../products/mod.rs"] mod products;`.

mod synthetic;

use std::path::{Path, PathBuf};

use ladcp::netcdf::{FILL_F64, common_depth_grid, write_cast, write_cruise};
use ladcp::plot::{Figure, Format, cast_figures, cruise_figures, write_figures};
use ladcp::products::{CruiseProduct, VelocityProfile};
use netcdf3::FileReader;

fn scratch(name: &str) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("products-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text_attr(r: &FileReader, var: &str, attr: &str) -> String {
    r.data_set()
        .get_var_attr_as_string(var, attr)
        .unwrap_or_else(|| panic!("{var}:{attr} missing"))
}

fn read_f64(r: &mut FileReader, var: &str) -> Vec<f64> {
    r.read_var_f64(var)
        .unwrap_or_else(|e| panic!("{var}: {e:?}"))
}

/// Same value, with the fill value standing for NaN.
fn same(written: f64, input: f64) -> bool {
    if input.is_finite() {
        written == input
    } else {
        written == FILL_F64
    }
}

#[test]
fn cast_netcdf_reads_back_with_cf_attributes_and_exact_values() {
    let dir = scratch("cast-nc");
    let mut cast = synthetic::cast(2, 10, 5.0);
    // A missing value in the final profile must come back as the fill value.
    if let Some(p) = cast.profiles.combined.as_mut() {
        p.u_m_s[3] = f64::NAN;
    }
    let path = dir.join("003.nc");
    write_cast(&path, &cast).unwrap();
    let mut r = FileReader::open(&path).unwrap();
    let ds = r.data_set();
    assert_eq!(
        ds.get_global_attr_as_string("Conventions").as_deref(),
        Some("CF-1.8, ACDD-1.3")
    );
    assert_eq!(
        ds.get_global_attr_as_string("cast_id").as_deref(),
        Some("003")
    );
    assert_eq!(
        ds.get_global_attr_f64("latitude"),
        Some(&[cast.lat_deg][..])
    );
    assert_eq!(
        ds.get_global_attr_as_string("time_coverage_start")
            .as_deref(),
        Some(cast.start.to_iso8601().as_str())
    );
    assert!(
        ds.get_global_attr_as_string("history")
            .is_some_and(|h| h.contains("ladcp"))
    );

    let combined = cast.profiles.combined.clone().unwrap();
    assert_eq!(ds.dim_size("depth"), Some(combined.len()));
    assert_eq!(text_attr(&r, "depth", "positive"), "down");
    assert_eq!(text_attr(&r, "depth", "standard_name"), "depth");
    assert_eq!(
        text_attr(&r, "u", "standard_name"),
        "eastward_sea_water_velocity"
    );
    assert_eq!(
        text_attr(&r, "v", "standard_name"),
        "northward_sea_water_velocity"
    );
    assert_eq!(
        text_attr(&r, "u_err", "standard_name"),
        "eastward_sea_water_velocity standard_error"
    );
    assert_eq!(text_attr(&r, "u", "units"), "m s-1");
    assert_eq!(
        r.data_set().get_var_attr_f64("u", "_FillValue"),
        Some(&[FILL_F64][..])
    );
    // Coordinates carry no fill value (CF: coordinates have no missing data).
    assert!(
        r.data_set()
            .get_var_attr_f64("depth", "_FillValue")
            .is_none()
    );
    assert_eq!(
        r.data_set().get_var("u").unwrap().dim_names(),
        vec!["depth".to_string()]
    );

    // Every profile round-trips exactly on its own depth dimension.
    for (var_sfx, p) in [
        ("", &combined),
        ("_down", cast.profiles.down.as_ref().unwrap()),
        ("_up", cast.profiles.up.as_ref().unwrap()),
        ("_shear", cast.profiles.shear.as_ref().unwrap()),
        ("_bt", cast.profiles.bottom_track.as_ref().unwrap()),
    ] {
        assert_eq!(
            r.data_set().dim_size(&format!("depth{var_sfx}")),
            Some(p.len()),
            "{var_sfx}"
        );
        for (name, input) in [
            ("depth", &p.depth_m),
            ("u", &p.u_m_s),
            ("v", &p.v_m_s),
            ("u_err", &p.u_err_m_s),
            ("v_err", &p.v_err_m_s),
        ] {
            let got = read_f64(&mut r, &format!("{name}{var_sfx}"));
            assert_eq!(got.len(), input.len());
            assert!(
                got.iter().zip(input).all(|(g, i)| same(*g, *i)),
                "{name}{var_sfx}"
            );
        }
    }
    assert_eq!(read_f64(&mut r, "u")[3], FILL_F64);

    // SADCP windows: values, counts, and the window time inside its bounds.
    let w = cast.sadcp_start.as_ref().unwrap();
    assert_eq!(read_f64(&mut r, "v_std_sadcp_start"), w.v_std_m_s);
    assert_eq!(
        r.read_var_i32("n_sadcp_start").unwrap(),
        w.n.iter().map(|&n| n as i32).collect::<Vec<_>>()
    );
    assert_eq!(
        read_f64(&mut r, "time_sadcp_start_bnds"),
        vec![w.start.0, w.end.0]
    );
    let t = read_f64(&mut r, "time_sadcp_start")[0];
    assert!(w.start.0 < t && t < w.end.0);
    assert_eq!(
        text_attr(&r, "time", "units"),
        "seconds since 1970-01-01 00:00:00"
    );
    assert_eq!(
        read_f64(&mut r, "time_bnds"),
        vec![cast.start.0, cast.end.0]
    );

    // The chosen (A, B) and the comparison are global attributes; the
    // (A, B) misfit fields are in fields/<cruise>.nc, not in the file.
    let f = cast.error_field.as_ref().unwrap();
    assert!(r.data_set().get_var("err_smoothed").is_none());
    assert_eq!(
        r.data_set().get_global_attr_f64("heading_fit_chosen_a_deg"),
        Some(&[f.chosen_a_deg][..])
    );
    assert_eq!(
        r.data_set()
            .get_global_attr_f64("comparison_after_n_compared"),
        Some(&[48.0][..])
    );

    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cruise_netcdf_puts_casts_on_a_common_grid() {
    let dir = scratch("cruise-nc");
    let mut cruise = synthetic::cruise(4, 10.0);
    // Cast 2 on a coarser 40 m grid, with u linear in depth: linear
    // interpolation onto the 20 m grid must reproduce u = 0.001 z exactly
    // (to rounding) between its levels.
    let depth_m: Vec<f64> = (0..20).map(|k| 10.0 + 40.0 * f64::from(k)).collect();
    cruise.casts[2].profiles.combined = Some(VelocityProfile {
        u_m_s: depth_m.iter().map(|z| 0.001 * z).collect(),
        v_m_s: vec![0.1; 20],
        u_err_m_s: vec![0.01; 20],
        v_err_m_s: vec![f64::NAN; 20],
        n_samples: vec![7; 20],
        depth_m,
    });
    // Cast 3 has no heading result.
    cruise.heading.retain(|h| h.cast != cruise.casts[3].id);

    let grid = common_depth_grid(&cruise);
    assert_eq!(grid[0], 10.0);
    assert_eq!(grid[1] - grid[0], 20.0);
    let deepest = cruise
        .casts
        .iter()
        .filter_map(|c| c.profiles.combined.as_ref())
        .filter_map(|p| p.depth_m.last().copied())
        .fold(0.0, f64::max);
    assert_eq!(*grid.last().unwrap(), deepest);

    let path = dir.join("cruise.nc");
    write_cruise(&path, &cruise).unwrap();
    let mut r = FileReader::open(&path).unwrap();
    assert_eq!(
        r.data_set()
            .get_global_attr_as_string("featureType")
            .as_deref(),
        Some("profile")
    );
    assert_eq!(r.data_set().dim_size("cast"), Some(4));
    assert_eq!(r.data_set().dim_size("depth"), Some(grid.len()));
    assert_eq!(
        r.data_set().get_var("u").unwrap().dim_names(),
        vec!["cast".to_string(), "depth".to_string()]
    );
    assert_eq!(text_attr(&r, "cast", "cf_role"), "profile_id");
    let ids = r.read_var_u8("cast").unwrap();
    let width = ids.len() / 4;
    let id_of = |k: usize| {
        String::from_utf8(
            ids[k * width..(k + 1) * width]
                .iter()
                .copied()
                .filter(|&c| c != 0)
                .collect(),
        )
        .unwrap()
    };
    assert_eq!(
        (0..4).map(id_of).collect::<Vec<_>>(),
        cruise
            .casts
            .iter()
            .map(|c| c.id.clone())
            .collect::<Vec<_>>()
    );

    let nz = grid.len();
    let u = read_f64(&mut r, "u");
    let ve = read_f64(&mut r, "v_err");
    // Cast 0 is on the grid itself: exact.
    let p0 = cruise.casts[0].profiles.combined.as_ref().unwrap();
    for (k, z) in grid.iter().enumerate() {
        match p0.depth_m.iter().position(|d| d == z) {
            Some(i) => assert_eq!(u[k], p0.u_m_s[i]),
            None => assert_eq!(u[k], FILL_F64, "below cast 0 at {z} m"),
        }
    }
    // Cast 2: u = 0.001 z at every grid depth within its range (10..770 m),
    // fill below; its v_err is missing everywhere.
    for (k, z) in grid.iter().enumerate() {
        let got = u[2 * nz + k];
        if *z <= 770.0 {
            // Two f64 operations of rounding on values below 1.
            assert!((got - 0.001 * z).abs() < 1e-15, "{z}: {got}");
        } else {
            assert_eq!(got, FILL_F64);
        }
        assert_eq!(ve[2 * nz + k], FILL_F64);
    }
    // Heading results per cast; the cast without one has fill values and 0 compared.
    let amp = read_f64(&mut r, "amplitude");
    let (ca, cb) = (read_f64(&mut r, "coef_a"), read_f64(&mut r, "coef_b"));
    for k in 0..3 {
        assert!((amp[k] - ca[k].hypot(cb[k])).abs() < 1e-12);
    }
    assert_eq!(amp[3], FILL_F64);
    assert_eq!(
        r.read_var_i32("n_compared_before").unwrap(),
        vec![48, 48, 48, 0]
    );
    assert_eq!(text_attr(&r, "dip_pole_distance", "units"), "km");
    // Cast 2's sample counts are on its own 40 m levels: every other grid
    // depth (20 m grid) has a count of 7, the ones between have 0.
    let n = r.read_var_i32("n_samples").unwrap();
    assert_eq!(&n[2 * nz..2 * nz + 4], &[7, 0, 7, 0]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn inconsistent_products_are_errors_and_leave_no_file() {
    let dir = scratch("bad-nc");
    let mut cast = synthetic::cast(0, 2, 10.0);
    if let Some(p) = cast.profiles.down.as_mut() {
        p.v_err_m_s.pop();
    }
    let path = dir.join("bad.nc");
    let err = write_cast(&path, &cast).unwrap_err().to_string();
    assert!(
        err.contains("down profile") && err.contains("v_err_m_s"),
        "{err}"
    );
    let empty = CruiseProduct {
        name: "X".into(),
        casts: vec![],
        heading: vec![],
        table2: vec![],
        provenance: Default::default(),
    };
    let err = write_cruise(&dir.join("cruise.nc"), &empty)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no casts"), "{err}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// PNG size and the number of distinct colours, decoded with the `png` crate.
fn png_stats(bytes: &[u8]) -> (u32, u32, usize, f64) {
    let decoder = png::Decoder::new(bytes);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let px: Vec<[u8; 3]> = buf[..info.buffer_size()]
        .chunks(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let mut distinct = px.clone();
    distinct.sort_unstable();
    distinct.dedup();
    let inked = px.iter().filter(|p| **p != [255, 255, 255]).count() as f64 / px.len() as f64;
    (info.width, info.height, distinct.len(), inked)
}

fn check_figures(figs: &[Figure<'_>], dir: &Path, svg_words: &[(&str, &[&str])]) {
    let written = write_figures(dir, figs, &[Format::Png, Format::Svg]).unwrap();
    assert_eq!(written.len(), 2 * figs.len());
    for fig in figs {
        let png = std::fs::read(dir.join(format!("{}.png", fig.file_stem()))).unwrap();
        let (w, h, colours, inked) = png_stats(&png);
        assert_eq!((w, h), fig.size(), "{}", fig.name());
        // Anti-aliased text and several series give hundreds of colours; a
        // blank or single-colour image would give 1 or 2.
        assert!(colours > 100, "{}: {colours} colours", fig.name());
        assert!(inked > 0.02, "{}: {inked} of the pixels drawn", fig.name());
        let svg = std::fs::read_to_string(dir.join(format!("{}.svg", fig.file_stem()))).unwrap();
        assert!(svg.starts_with("<svg"), "{}", fig.name());
        if let Some((_, words)) = svg_words.iter().find(|(n, _)| *n == fig.name()) {
            for word in *words {
                assert!(svg.contains(word), "{}: no {word:?} in the SVG", fig.name());
            }
        }
    }
}

#[test]
fn cast_figures_are_drawn_with_labelled_axes() {
    let dir = scratch("cast-fig");
    let cast = synthetic::cast(1, 4, 2.0);
    let figs = cast_figures(&cast);
    assert_eq!(
        figs.iter().map(|f| f.name()).collect::<Vec<_>>(),
        ["summary", "profiles", "track", "attitude", "error_field"]
    );
    assert_eq!(figs[0].file_stem(), format!("{}_summary", cast.id));
    check_figures(
        &figs,
        &dir,
        &[
            (
                "profiles",
                &[
                    "u (m/s)",
                    "v (m/s)",
                    "depth (m)",
                    "shear method",
                    "bottom track",
                    "SADCP, cast start",
                    "SADCP, cast end",
                    "down-cast",
                    "up-cast",
                ],
            ),
            (
                "summary",
                &[
                    "u (m/s)",
                    "v (m/s)",
                    "depth (m)",
                    "SADCP, cast start",
                    "SADCP, cast end",
                    "A (°)",
                    "heading (° clockwise from north)",
                    "eastward distance from the ship (m)",
                    "key numbers",
                    "clock offset",
                    "declination",
                    "warnings (0)",
                ],
            ),
            (
                "track",
                &[
                    "eastward distance from the ship (m)",
                    "northward distance from the ship (m)",
                ],
            ),
            (
                "attitude",
                &[
                    "heading (° clockwise from north)",
                    "angle (°)",
                    "tilt from vertical",
                    "(minutes)",
                ],
            ),
            (
                "error_field",
                &["A (°)", "B (°)", "raw (this cast)", "smoothed", "(m/s)"],
            ),
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cruise_figures_are_drawn_with_labelled_axes() {
    let dir = scratch("cruise-fig");
    let cruise = synthetic::cruise(8, 10.0);
    let figs = cruise_figures(&cruise);
    assert_eq!(
        figs.iter().map(|f| f.name()).collect::<Vec<_>>(),
        [
            "err_before_after",
            "heading_per_cast",
            "amplitude_dip_pole",
            "stations",
            "section"
        ]
    );
    check_figures(
        &figs,
        &dir,
        &[
            (
                "err_before_after",
                &[
                    "mean |LADCP - SADCP| (m/s)",
                    "cast (station order)",
                    "before correction",
                    "after correction",
                ],
            ),
            (
                "heading_per_cast",
                &["amplitude (°)", "Δu (m/s)", "Δv (m/s)"],
            ),
            (
                "amplitude_dip_pole",
                &[
                    "distance to the magnetic dip pole (km)",
                    "correction amplitude (°)",
                    "group 1",
                    "group 2",
                ],
            ),
            (
                "stations",
                &[
                    "longitude (° east)",
                    "latitude (° north)",
                    "\n001\n",
                    "\n008\n",
                ],
            ),
            (
                "section",
                &[
                    "along-track distance (km)",
                    "depth (m)",
                    "u: eastward velocity",
                    "v: northward velocity",
                    "velocity (m/s)",
                ],
            ),
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// RFC 4648 base64 decoding, written independently of the report's encoder.
fn unbase64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').map(val).collect();
    let mut out = Vec::new();
    for chunk in bytes.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |acc, (i, &v)| acc | (u32::from(v) << (18 - 6 * i)));
        out.extend(n.to_be_bytes()[1..chunk.len()].iter());
    }
    out
}

#[test]
fn report_is_self_contained_and_escaped() {
    let dir = scratch("report");
    let mut cruise = synthetic::cruise(3, 10.0);
    cruise.casts[1].id = "<b>&\"x\"".to_string();
    cruise.casts[1].notes = vec!["bottom <track> only".to_string()];
    cruise.heading[1].cast = cruise.casts[1].id.clone();
    let written =
        ladcp::report::write_report(&dir, &cruise, ladcp::report::Figures::Embedded).unwrap();
    assert_eq!(written.len(), 4);
    let index = std::fs::read_to_string(dir.join("index.html")).unwrap();
    for page in &written {
        let html = std::fs::read_to_string(page).unwrap();
        assert!(html.starts_with("<!DOCTYPE html>"));
        // No external resources: nothing fetched, nothing run.
        for forbidden in ["http://", "https://", "<script", "<link", "url(", "<b>"] {
            assert!(!html.contains(forbidden), "{}: {forbidden}", page.display());
        }
        // Every embedded source is inline data.
        for (pos, _) in html.match_indices("src=\"") {
            assert!(
                html[pos..].starts_with("src=\"data:image/png;base64,"),
                "{}",
                page.display()
            );
        }
    }
    assert!(index.contains("&lt;b&gt;&amp;&quot;x&quot;"));
    assert!(index.contains("bottom &lt;track&gt; only"));
    // The odd id gets a safe page name, linked from the index.
    assert!(dir.join("casts/_b___x_.html").exists());
    assert!(index.contains("href=\"casts/_b___x_.html\""));
    // One image per cruise figure, each a PNG of the figure's size.
    let imgs: Vec<&str> = index
        .split("src=\"data:image/png;base64,")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect();
    assert_eq!(imgs.len(), cruise_figures(&cruise).len());
    let png = unbase64(imgs[0]);
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian, at bytes 16..24.
    let w = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
    assert_eq!(w, cruise_figures(&cruise)[0].size().0);
    // Table 2 rows for both groups and the whole cruise.
    for group in [
        "<td class=\"t\">1</td>",
        "<td class=\"t\">2</td>",
        "<td class=\"t\">all</td>",
    ] {
        assert!(index.contains(group), "{group}");
    }
    let cast_page = std::fs::read_to_string(dir.join("casts/001.html")).unwrap();
    assert_eq!(
        cast_page.matches("<figure>").count(),
        cast_figures(&cruise.casts[0]).len()
    );
    assert!(cast_page.contains("href=\"../index.html\""));
    std::fs::remove_dir_all(&dir).unwrap();
}
