//! The `ladcp` binary on the bundled cruises, checked against the
//! simulator's truth (`fixtures/example/truth/`), not against itself.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_ladcp");
const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn example() -> PathBuf {
    Path::new(ROOT).join("fixtures/example/cruise.toml")
}

fn temp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

/// A CSV file as its header and rows of fields (RFC 4180 quoting, as the
/// writers quote a field holding a comma or a quote).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let fields = |line: &str| {
        let (mut out, mut field, mut quoted) = (Vec::new(), String::new(), false);
        let mut chars = line.chars().peekable();
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                ('"', _) => quoted = !quoted,
                (',', false) => out.push(std::mem::take(&mut field)),
                _ => field.push(c),
            }
        }
        out.push(field);
        out
    };
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = fields(lines.next().unwrap());
    let rows = lines.map(fields).collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn num(s: &str) -> f64 {
    s.parse().unwrap_or(f64::NAN)
}

struct Truth {
    casts: Vec<toml::Table>,
}

fn truth() -> Truth {
    let text =
        std::fs::read_to_string(Path::new(ROOT).join("fixtures/example/truth/truth.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    let casts = t["cast"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_table().unwrap().clone())
        .collect();
    Truth { casts }
}

fn f(t: &toml::Table, key: &str) -> f64 {
    match &t[key] {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        other => panic!("{key}: {other:?}"),
    }
}

/// `ladcp heading` on the bundled example, run once for all the tests that read its outputs.
fn heading_out() -> &'static PathBuf {
    static OUT: OnceLock<PathBuf> = OnceLock::new();
    OUT.get_or_init(|| {
        let out = temp("heading");
        let o = run(&[
            "heading",
            example().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains("before") && stdout.contains("after"),
            "{stdout}"
        );
        out
    })
}

#[test]
fn summary_matches_the_truth() {
    let out = heading_out();
    let (h, rows) = csv(&out.join("summary.csv"));
    let spec = [
        "cast",
        "start_time",
        "end_time",
        "lat",
        "lon",
        "max_depth_m",
        "bottom_depth_m",
        "n_ensembles",
        "clock_offset_s",
        "declination_deg",
    ];
    assert_eq!(
        &h[..spec.len()],
        spec.map(String::from).as_slice(),
        "spec columns first, in order"
    );
    let truth = truth();
    assert_eq!(rows.len(), truth.casts.len());
    for (row, t) in rows.iter().zip(&truth.casts) {
        assert_eq!(row[0], t["id"].as_str().unwrap());
        // Positions from 1 Hz GPS with metres of noise: 0.01 degree is ~1 km.
        assert!(
            (num(&row[col(&h, "lat")]) - f(t, "lat")).abs() < 0.01,
            "{row:?}"
        );
        assert!(
            (num(&row[col(&h, "lon")]) - f(t, "lon")).abs() < 0.02,
            "{row:?}"
        );
        // One ensemble is 1.3 s: the bound for the clock offset. The
        // CTD clock is the simulator's true time.
        let dt = num(&row[col(&h, "clock_offset_s")]) - f(t, "clock_offset_s");
        assert!(
            dt.abs() < 1.3,
            "cast {}: clock offset off by {dt} s",
            row[0]
        );
        // Package depth from CTD pressure (z_from_p): within a metre.
        assert!(
            (num(&row[col(&h, "max_depth_m")]) - f(t, "max_depth_m")).abs() < 1.0,
            "{row:?}"
        );
        // IGRF at the cast position and date, as the simulator used.
        assert!(
            (num(&row[col(&h, "declination_deg")]) - f(t, "declination_deg")).abs() < 0.05,
            "{row:?}"
        );
        let bottom = num(&row[col(&h, "bottom_depth_m")]);
        assert!(
            (bottom - f(t, "bottom_depth_m")).abs() < 10.0,
            "bottom {bottom} vs {}",
            f(t, "bottom_depth_m")
        );
    }
}

#[test]
fn corrected_profiles_match_the_true_ocean() {
    let out = heading_out();
    for t in truth().casts {
        let id = t["id"].as_str().unwrap();
        let (h, rows) = csv(&out.join("profiles").join(format!("{id}.csv")));
        assert_eq!(h, ["depth_m", "u_m_s", "v_m_s", "u_err_m_s", "v_err_m_s"]);
        let (th, trows) =
            csv(&Path::new(ROOT).join(format!("fixtures/example/truth/profiles/{id}.csv")));
        let (tz, tu, tv) = (col(&th, "depth_m"), col(&th, "u_m_s"), col(&th, "v_m_s"));
        let truth_at = |z: f64| {
            trows
                .iter()
                .find(|r| (num(&r[tz]) - z.round()).abs() < 0.5)
                .map(|r| (num(&r[tu]), num(&r[tv])))
        };
        let mut depths = Vec::new();
        let (mut sum, mut n) = (0.0, 0);
        for r in &rows {
            let z = num(&r[0]);
            depths.push(z);
            if let Some((u, v)) = truth_at(z) {
                sum += (num(&r[1]) - u).powi(2) + (num(&r[2]) - v).powi(2);
                n += 1;
            }
        }
        assert!(
            depths.windows(2).all(|w| w[1] > w[0]),
            "cast {id}: depths increase"
        );
        assert!(n > 10, "cast {id}: {n} cells compared");
        // Issue 6's bar for the inversion with correct headings is 2 cm/s RMS
        // per component; the vector RMS here allows 2 * sqrt(2) cm/s.
        let rms = (sum / n as f64).sqrt();
        assert!(
            rms < 0.0283,
            "cast {id}: vector RMS {rms} m/s against the true ocean"
        );
    }
}

#[test]
fn heading_recovers_the_true_first_harmonic() {
    let out = heading_out();
    let (h, rows) = csv(&out.join("heading.csv"));
    let spec = [
        "cast",
        "a_deg",
        "b_deg",
        "amplitude_deg",
        "phase_deg",
        "err_before_m_s",
        "err_after_m_s",
        "n_compared",
    ];
    assert_eq!(&h[..spec.len()], spec.map(String::from).as_slice());
    let truth = truth();
    let mut with_sigma = 0;
    for row in &rows {
        let t = truth
            .casts
            .iter()
            .find(|t| t["id"].as_str() == Some(row[0].as_str()))
            .unwrap();
        let flags = &row[col(&h, "flags")];
        let (a, b) = (num(&row[1]), num(&row[2]));
        // Amplitude and phase as the interchange spec defines them.
        assert!((num(&row[3]) - a.hypot(b)).abs() < 1e-5);
        let (sa, sb) = (
            num(&row[col(&h, "sigma_a_deg")]),
            num(&row[col(&h, "sigma_b_deg")]),
        );
        if sa.is_finite() && sb.is_finite() {
            with_sigma += 1;
            // Every cast with an uncertainty, flagged or not, within three of
            // its own standard errors (plus half a degree for the exact
            // model's higher harmonics, r^2/8 of the amplitude) of the
            // truth's first harmonic: the uncertainty must be honest where
            // the fit is poor. (Issue 8's 2-degree bar is assessed in
            // docs/validation.md.)
            assert!(sa > 0.0 && sb > 0.0, "cast {}: sigma ({sa}, {sb})", row[0]);
            let (ea, eb) = ((a - f(t, "a_deg")).abs(), (b - f(t, "b_deg")).abs());
            assert!(
                ea < 3.0 * sa + 0.5 && eb < 3.0 * sb + 0.5,
                "cast {}: ({a}, {b}) +- ({sa}, {sb}) vs truth ({}, {})",
                row[0],
                f(t, "a_deg"),
                f(t, "b_deg")
            );
        }
        if flags.is_empty() {
            // A well-defined correction does not make its own cast worse.
            assert!(
                num(&row[6]) <= num(&row[5]) * 1.05,
                "cast {}: worse after",
                row[0]
            );
        }
    }
    assert!(with_sigma >= 8, "{with_sigma} casts with an uncertainty");
}

#[test]
fn netcdf_and_figures_are_written() {
    let out = heading_out();
    let file = out.join("nc/001.nc");
    let mut r = netcdf3::FileReader::open(&file).unwrap();
    let names: Vec<String> = r.data_set().get_var_names();
    assert!(names.iter().any(|n| n.starts_with('u')), "{names:?}");
    let depth = r
        .data_set()
        .get_var("depth")
        .or_else(|| r.data_set().get_var(&names[0]))
        .unwrap();
    assert!(depth.get_attr("units").is_some());
    let _ = r.read_var(&names[0]).unwrap();
    for fig in ["profiles", "error_field", "attitude", "track"] {
        let png = std::fs::read(out.join(format!("figures/001/{fig}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG") && png.len() > 10_000,
            "{fig}.png: {} bytes",
            png.len()
        );
        // SVG is opt-in (`[output] svg = true`); its labels are checked in
        // tests/products.
        assert!(!out.join(format!("figures/001/{fig}.svg")).exists());
    }
    // The one-page summary of every cast of the example cruise, a PNG of
    // its stated size (IHDR: width and height, big-endian, bytes 16..24),
    // linked from the cast's page.
    let (_, rows) = csv(&out.join("summary.csv"));
    assert!(rows.len() >= 10, "{} casts", rows.len());
    for row in &rows {
        let id = &row[0];
        let png = std::fs::read(out.join(format!("figures/{id}/{id}_summary.png")))
            .unwrap_or_else(|e| panic!("cast {id}: {e}"));
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "cast {id}");
        let be = |i: usize| u32::from_be_bytes([png[i], png[i + 1], png[i + 2], png[i + 3]]);
        assert_eq!((be(16), be(20)), ladcp::plot::SUMMARY_SIZE, "cast {id}");
        let page = std::fs::read_to_string(out.join(format!("report/casts/{id}.html"))).unwrap();
        assert!(
            page.contains(&format!("src=\"../../figures/{id}/{id}_summary.png\"")),
            "cast {id}"
        );
    }
    assert!(out.join("figures/cruise/section.png").is_file());
    // The report links the PNG files written beside it: every image of
    // every page resolves to a PNG file, and none is embedded.
    let pages: Vec<PathBuf> = std::iter::once(out.join("report/index.html"))
        .chain(
            std::fs::read_dir(out.join("report/casts"))
                .unwrap()
                .map(|e| e.unwrap().path()),
        )
        .collect();
    let mut images = 0;
    for page in &pages {
        let html = std::fs::read_to_string(page).unwrap();
        assert!(!html.contains("data:image"), "{}", page.display());
        for src in html.split("src=\"").skip(1) {
            let src = &src[..src.find('"').unwrap()];
            let file = page.parent().unwrap().join(src);
            let png = std::fs::read(&file).unwrap_or_else(|e| panic!("{src}: {e}"));
            assert!(png.starts_with(b"\x89PNG"), "{src}");
            images += 1;
        }
    }
    assert!(images >= 4 * 12, "{images} images in {} pages", pages.len());
    // The per-cast log: steps, diagnostics and the parameters used.
    let log = std::fs::read_to_string(out.join("logs/001.log")).unwrap();
    assert!(
        log.contains("clock offset") && log.contains("inversion") && log.contains("[editing]"),
        "{log}"
    );
    let eff = std::fs::read_to_string(out.join("config.effective.toml")).unwrap();
    assert!(eff.contains("[heading.search]") && eff.contains("max_tilt_deg"));
}

/// The (A, B) error fields are one NetCDF for the cruise, `(cast, a, b)`,
/// with CF units; no CSV per cast unless `[output] field_csv`. Each cast's
/// smoothed field (`err_smoothed`) has its minimum near the simulator's
/// true first harmonic, within what the SADCP comparison alone supports:
/// the sinusoid's fit of that field before the cast's own evidence is
/// combined with it (`model_*` of `heading.csv`).
#[test]
fn error_fields_are_one_cruise_netcdf_near_the_truth() {
    let out = temp("heading-sinusoid");
    let o = run(&[
        "heading",
        example().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--model",
        "sinusoid",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csvs: Vec<_> = std::fs::read_dir(out.join("fields"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv"))
        .collect();
    assert!(csvs.is_empty(), "CSV fields by default: {csvs:?}");
    let mut r = netcdf3::FileReader::open(out.join("fields/EXAMPLE.nc")).unwrap();
    let ds = r.data_set();
    let dim = |n: &str| ds.get_dim(n).unwrap().size();
    let (n_cast, n_a, n_b) = (dim("cast"), dim("a"), dim("b"));
    assert_eq!(n_a, n_b);
    let var_dims = |v: &str| ds.get_var(v).unwrap().dim_names();
    assert_eq!(var_dims("err_raw"), ["cast", "a", "b"]);
    assert_eq!(var_dims("err_smoothed"), ["cast", "a", "b"]);
    for (v, units) in [("a", "degree"), ("b", "degree"), ("err_raw", "m s-1")] {
        assert_eq!(
            ds.get_var_attr_as_string(v, "units").as_deref(),
            Some(units),
            "{v}"
        );
    }
    let cast_ids: Vec<String> = match r.read_var("cast").unwrap() {
        netcdf3::DataVector::U8(b) => b
            .chunks(b.len() / n_cast)
            .map(|c| {
                String::from_utf8_lossy(c)
                    .trim_end_matches('\0')
                    .to_string()
            })
            .collect(),
        other => panic!("cast: {other:?}"),
    };
    let a = r.read_var_f64("a").unwrap();
    let b = r.read_var_f64("b").unwrap();
    let raw = r.read_var_f64("err_raw").unwrap();
    let smoothed = r.read_var_f64("err_smoothed").unwrap();
    assert_eq!(raw.len(), n_cast * n_a * n_b);
    assert_eq!(smoothed.len(), n_cast * n_a * n_b);
    let truth = truth();
    let (h, rows) = csv(&out.join("heading.csv"));
    let mut checked = 0;
    for (k, id) in cast_ids.iter().enumerate() {
        let cells = k * n_a * n_b..(k + 1) * n_a * n_b;
        let field = &smoothed[cells.clone()];
        if field.iter().all(|&x| x == ladcp::netcdf::FILL_F64) {
            continue;
        }
        // Mean vector difference magnitudes: positive, and far below the
        // 1 m/s of any plausible misfit on this cruise.
        assert!(
            raw[cells].iter().chain(field).all(|&x| x > 0.0 && x < 1.0),
            "cast {id}: values out of range"
        );
        let Some(row) = rows.iter().find(|r| &r[0] == id) else {
            continue;
        };
        let (sa, sb) = (
            num(&row[col(&h, "model_sigma_a_deg")]),
            num(&row[col(&h, "model_sigma_b_deg")]),
        );
        if !(sa.is_finite() && sb.is_finite()) {
            continue;
        }
        let t = truth
            .casts
            .iter()
            .find(|t| t["id"].as_str() == Some(id))
            .unwrap();
        let best = (0..field.len())
            .min_by(|&i, &j| field[i].total_cmp(&field[j]))
            .unwrap();
        let (ga, gb) = (a[best / n_b], b[best % n_b]);
        // The smoothed field's grid minimum against the truth: three of the
        // SADCP-only fit's standard errors plus half a degree for the exact
        // compass error's higher harmonics, plus one grid step (the minimum
        // is a node, the truth anywhere between). The same minimum against
        // that fit of the field: within two grid steps (the fit is a
        // quadratic about the minimum, not the node).
        let step = a[1] - a[0];
        let (ea, eb) = ((ga - f(t, "a_deg")).abs(), (gb - f(t, "b_deg")).abs());
        assert!(
            ea < 3.0 * sa + 0.5 + step && eb < 3.0 * sb + 0.5 + step,
            "cast {id}: grid minimum ({ga}, {gb}) vs truth ({}, {}), sigma ({sa}, {sb})",
            f(t, "a_deg"),
            f(t, "b_deg")
        );
        let (fa, fb) = (
            num(&row[col(&h, "model_a_deg")]),
            num(&row[col(&h, "model_b_deg")]),
        );
        assert!(
            (ga - fa).abs() <= 2.0 * step && (gb - fb).abs() <= 2.0 * step,
            "cast {id}: grid minimum ({ga}, {gb}) vs the fit of the field ({fa}, {fb})"
        );
        checked += 1;
    }
    assert!(checked >= 8, "{checked} casts checked against the truth");
}

/// `[output] field_csv = true` adds the CSV per cast: `a_deg,b_deg,err_m_s`,
/// A slow and B fast, the same numbers as `fields/<cruise>.nc` to the CSV's
/// six decimals.
#[test]
fn error_field_csv_when_asked_matches_the_netcdf() {
    let dir = temp("field-csv");
    let cruise = crate::reliability::example_copy(&dir, &["001", "002", "003"], false);
    let text = std::fs::read_to_string(&cruise).unwrap();
    std::fs::write(
        &cruise,
        text.replace("[output]\n", "[output]\nfield_csv = true\n"),
    )
    .unwrap();
    let out = dir.join("out");
    let o = run(&[
        "heading",
        cruise.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = netcdf3::FileReader::open(out.join("fields/EXAMPLE.nc")).unwrap();
    let a = r.read_var_f64("a").unwrap();
    let b = r.read_var_f64("b").unwrap();
    let smoothed = r.read_var_f64("err_smoothed").unwrap();
    let n = a.len() * b.len();
    let mut checked = 0;
    for (k, id) in ["001", "002", "003"].iter().enumerate() {
        let field = &smoothed[k * n..(k + 1) * n];
        let path = out.join(format!("fields/{id}_smoothed.csv"));
        if field.iter().all(|&x| x == ladcp::netcdf::FILL_F64) {
            assert!(!path.exists(), "{}", path.display());
            continue;
        }
        let (h, rows) = csv(&path);
        assert_eq!(h, ["a_deg", "b_deg", "err_m_s"]);
        assert_eq!(rows.len(), n);
        for (i, row) in rows.iter().enumerate() {
            assert_eq!(num(&row[0]), a[i / b.len()], "{id} row {i}");
            assert_eq!(num(&row[1]), b[i % b.len()], "{id} row {i}");
            // Six decimals: within half a unit of the last.
            assert!((num(&row[2]) - field[i]).abs() <= 5e-7, "{id} row {i}");
        }
        checked += 1;
    }
    assert!(checked > 0, "no cast had a field");
    let _ = std::fs::remove_dir_all(&dir);
}

/// SHA-256 of a file by the system's `sha256sum` (coreutils), an
/// implementation independent of ours; `None` where it is not installed.
fn sha256sum(path: &Path) -> Option<String> {
    let o = Command::new("sha256sum").arg(path).output().ok()?;
    let text = String::from_utf8(o.stdout).ok()?;
    Some(text.split_whitespace().next()?.to_string())
}

/// Every cast NetCDF of the heading run carries its provenance: the input
/// files with checksums that `sha256sum` confirms, the clock offset and
/// declination of `summary.csv`, the correction of `heading.csv`, and the
/// per-cell sample counts; the cruise file's `cast` holds the ids.
#[test]
fn netcdf_provenance_matches_the_other_products() {
    let out = heading_out();
    let (sh, srows) = csv(&out.join("summary.csv"));
    let (hh, hrows) = csv(&out.join("heading.csv"));
    for row in &srows {
        let id = &row[0];
        let mut r = netcdf3::FileReader::open(out.join(format!("nc/{id}.nc"))).unwrap();
        let n = r.read_var_i32("n_samples").unwrap();
        let ds = r.data_set();
        let text = |k: &str| {
            ds.get_global_attr_as_string(k)
                .unwrap_or_else(|| panic!("{id}: no attribute {k}"))
        };
        let num_attr = |k: &str| {
            ds.get_global_attr_f64(k)
                .unwrap_or_else(|| panic!("{id}: no attribute {k}"))[0]
        };
        assert_eq!(text("Conventions"), "CF-1.8, ACDD-1.3");
        assert_eq!(text("software_version"), env!("CARGO_PKG_VERSION"));
        let inputs = text("input_files");
        for role in ["down", "ctd", "nav", "sadcp"] {
            let line = inputs
                .lines()
                .find(|l| l.starts_with(&format!("{role}: ")))
                .unwrap_or_else(|| panic!("{id}: no {role} in {inputs}"));
            let (path, sum) = line[role.len() + 2..].rsplit_once(" sha256:").unwrap();
            if let Some(expected) = sha256sum(Path::new(path)) {
                assert_eq!(sum, expected, "{id}: {path}");
            }
        }
        // summary.csv writes 6 decimals.
        let clock = num(&row[col(&sh, "clock_offset_s")]);
        assert!((num_attr("clock_offset_s") - clock).abs() < 1e-6, "{id}");
        let corr = num_attr("clock_offset_correlation");
        assert!((0.0..=1.0).contains(&corr), "{id}: {corr}");
        let decl = num(&row[col(&sh, "declination_deg")]);
        assert!((num_attr("magnetic_declination_deg") - decl).abs() < 1e-6);
        assert!(text("magnetic_declination_model").contains("IGRF-14"));
        assert!(!text("instrument_downlooker_serial_number").is_empty());
        assert!(num_attr("instrument_downlooker_frequency_khz") > 0.0);
        assert!(text("editing_settings").contains("max_tilt_deg"));
        assert!(text("configuration").contains("[heading.search]"));
        let h = hrows.iter().find(|h| &h[0] == id).unwrap();
        let applied = &h[col(&hh, "applied")];
        assert_eq!(&text("heading_correction_applied"), applied, "{id}");
        assert_eq!(text("heading_correction_model"), h[col(&hh, "model")]);
        // `a_deg` is the coefficient applied (0 when not applied); the
        // columns after `why` are not read, as `why` may hold a comma.
        // heading.csv writes 6 decimals.
        if applied == "true" {
            let a = num(&h[col(&hh, "a_deg")]);
            assert!(
                (num_attr("heading_correction_a_deg") - a).abs() < 1e-6,
                "{id}"
            );
        }
        let flags = &h[col(&hh, "flags")];
        let nc_flags = text("heading_correction_flags");
        if flags.is_empty() {
            assert_eq!(nc_flags, "none");
        } else {
            assert_eq!(nc_flags, flags.replace(';', " "));
        }
        // Every cell of the final profile rests on at least one bin, and
        // the counts add up to no more than the bins the editing kept.
        assert!(n.iter().all(|&c| c > 0), "{id}: {n:?}");
        let kept: i64 = text("editing_counts")
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(n.iter().map(|&c| i64::from(c)).sum::<i64>() <= kept);
    }
    let mut r = netcdf3::FileReader::open(out.join("nc/EXAMPLE.nc")).unwrap();
    let width = r.data_set().dim_size("cast_strlen").unwrap();
    let ids = r.read_var_u8("cast").unwrap();
    let got: Vec<String> = ids
        .chunks(width)
        .map(|c| String::from_utf8(c.iter().copied().filter(|&b| b != 0).collect()).unwrap())
        .collect();
    let want: Vec<String> = srows.iter().map(|r| r[0].clone()).collect();
    assert_eq!(got, want);
}

/// The logs are for people: no debug dumps, no line twice (outside the
/// parameters section), the heading decision after `heading`, a warnings
/// section last; a flagged cast's flags are in its log and in the report's
/// notes, in words.
#[test]
fn logs_are_readable_and_warnings_reach_the_report() {
    let out = heading_out();
    let (hh, hrows) = csv(&out.join("heading.csv"));
    let index = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    let mut flagged = 0;
    for h in &hrows {
        let id = &h[0];
        let log = std::fs::read_to_string(out.join(format!("logs/{id}.log"))).unwrap();
        for bad in ["{ ", "Some(", "None", "}"] {
            assert!(!log.contains(bad), "{id}.log holds {bad:?}:\n{log}");
        }
        let (steps, rest) = log.split_once("# parameters used").unwrap();
        let mut seen = std::collections::HashSet::new();
        for line in steps.lines().filter(|l| !l.is_empty()) {
            assert!(seen.insert(line), "{id}.log: twice: {line}");
        }
        assert_eq!(
            steps.lines().filter(|l| l.starts_with("heading: ")).count(),
            1,
            "{log}"
        );
        let warnings = rest.split_once("\n# warnings (").unwrap().1;
        assert!(!warnings.contains("\n["), "warnings come last: {log}");
        let flags = &h[col(&hh, "flags")];
        for flag in flags.split(';').filter(|f| !f.is_empty()) {
            flagged += 1;
            let line = format!("heading fit flag {flag}: ");
            assert!(warnings.contains(&line), "{id}: {flag} not in\n{warnings}");
            let cell = index
                .lines()
                .find(|l| l.contains(&format!("casts/{id}.html")))
                .unwrap();
            assert!(
                cell.contains(&line),
                "{id}: {flag} not in the notes: {cell}"
            );
        }
    }
    assert!(flagged > 0, "the example cruise has flagged casts");
}

#[test]
fn one_broken_cast_does_not_stop_the_others() {
    let dir = temp("broken");
    std::fs::create_dir_all(&dir).unwrap();
    let src = Path::new(ROOT).join("fixtures/example");
    // Copy the cruise; cut cast 003's downlooker file to its first 700 bytes.
    let cruise = std::fs::read_to_string(src.join("cruise.toml")).unwrap();
    for line in cruise.lines() {
        if let Some(p) = line.split('"').nth(1).filter(|_| {
            ["down", "up", "ctd", "path"]
                .iter()
                .any(|k| line.starts_with(&format!("{k} = ")))
        }) {
            let to = dir.join(p);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::copy(src.join(p), &to).unwrap();
        }
    }
    std::fs::write(dir.join("cruise.toml"), &cruise).unwrap();
    let broken = cruise
        .lines()
        .find(|l| l.starts_with("down = ") && l.contains("003"))
        .unwrap()
        .split('"')
        .nth(1)
        .unwrap();
    let bytes = std::fs::read(dir.join(broken)).unwrap();
    std::fs::write(dir.join(broken), &bytes[..700]).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "process",
        dir.join("cruise.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--cast",
        "002",
        "--cast",
        "003",
        "--cast",
        "004",
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "partial failure exit code; {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (h, rows) = csv(&out.join("summary.csv"));
    let status = col(&h, "status");
    assert_eq!(rows.len(), 3);
    assert_eq!(rows.iter().filter(|r| r[status] == "ok").count(), 2);
    let bad = rows.iter().find(|r| r[0] == "003").unwrap();
    assert_eq!(bad[status], "failed");
    assert!(!bad[col(&h, "error")].is_empty());
    assert!(String::from_utf8_lossy(&o.stdout).contains("cast 003 failed"));
    assert!(out.join("profiles/002.csv").is_file() && !out.join("profiles/003.csv").exists());
}

#[test]
fn configuration_and_output_errors_are_usage_errors() {
    let dir = temp("config");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("cruise.toml");
    std::fs::write(&cfg, "[cruise]\nname = \"X\"\n[editing]\nmax_tilt = 3.0\n[[cast]]\nid = \"1\"\ndown = \"none.000\"\n").unwrap();
    let o = run(&[
        "process",
        cfg.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cruise.toml:4") && err.contains("max_tilt"),
        "{err}"
    );
    // An existing, non-empty output folder is refused without --force.
    let out = heading_out();
    let o = run(&[
        "process",
        example().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--cast",
        "001",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn config_template_and_help() {
    let o = run(&["config"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("[heading.search]") && text.contains("[[cast]]"));
    for cmd in ["process", "heading", "report", "pd0", "magnetic", "config"] {
        let o = run(&[cmd, "--help"]);
        assert!(o.status.success(), "{cmd} --help");
    }
    // Negative coordinates are accepted as values.
    let o = run(&[
        "magnetic",
        "--lat",
        "-62.5",
        "--lon",
        "-38",
        "--date",
        "1997-11-15",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["declination_deg"].is_number() && v["dip_pole_distance_km"].is_number());
}

/// The `.lad` and ODV exports read back with parsers written here from
/// `docs/products.md` alone, against `profiles/<cast>.csv` and
/// `summary.csv` (the contract) and the cast NetCDF's sample counts.
#[test]
fn lad_and_odv_exports_read_back() {
    let out = heading_out();
    let (sh, srows) = csv(&out.join("summary.csv"));
    let odv = std::fs::read_to_string(out.join("odv/EXAMPLE.txt")).unwrap();
    let mut odv_lines = odv.lines().filter(|l| !l.starts_with("//"));
    let odv_head: Vec<&str> = odv_lines.next().unwrap().split('\t').collect();
    assert_eq!(
        odv_head[..4],
        ["Cruise", "Station", "Type", "yyyy-mm-ddThh:mm:ss.sss"]
    );
    let odv_rows: Vec<Vec<&str>> = odv_lines.map(|l| l.split('\t').collect()).collect();
    let ocol = |name: &str| odv_head.iter().position(|h| *h == name).unwrap();
    let mut n_levels = 0;
    for row in &srows {
        let id = &row[0];
        let text = std::fs::read_to_string(out.join(format!("lad/{id}.lad"))).unwrap();
        let header: std::collections::HashMap<&str, &str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("# ")?.split_once(" = "))
            .collect();
        assert_eq!(header["cast"], id);
        assert_eq!(header["cruise"], "EXAMPLE");
        // summary.csv has 6 decimals, the .lad header too.
        assert!((num(header["lat_deg"]) - num(&row[col(&sh, "lat")])).abs() < 1e-6);
        assert!((num(header["lon_deg"]) - num(&row[col(&sh, "lon")])).abs() < 1e-6);
        let bottom = num(&row[col(&sh, "bottom_depth_m")]);
        assert!(
            (num(header["bottom_depth_m"]) - bottom).abs() <= 0.05,
            "{id}"
        );
        let start = ladcp_units::UtcTime::parse_iso8601(header["start_time"]).unwrap();
        let start_csv = ladcp_units::UtcTime::parse_iso8601(&row[col(&sh, "start_time")]).unwrap();
        assert!((start.0 - start_csv.0).abs() < 1.0, "{id}: whole seconds");
        let columns = text.lines().find(|l| l.starts_with("# columns:")).unwrap();
        assert_eq!(columns, "# columns: depth_m u_m_s v_m_s err_m_s samples");
        let data: Vec<Vec<f64>> = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split_whitespace().map(num).collect())
            .collect();
        let (ph, prows) = csv(&out.join(format!("profiles/{id}.csv")));
        assert_eq!(data.len(), prows.len(), "{id}");
        let mut r = netcdf3::FileReader::open(out.join(format!("nc/{id}.nc"))).unwrap();
        let counts = r.read_var_i32("n_samples").unwrap();
        for ((d, p), n) in data.iter().zip(&prows).zip(&counts) {
            assert_eq!(d.len(), 5);
            let at = |c: &str| num(&p[col(&ph, c)]);
            // .lad rounds depth to 0.1 m and velocities to 0.1 mm/s.
            assert!((d[0] - at("depth_m")).abs() <= 0.05 + 1e-9);
            assert!((d[1] - at("u_m_s")).abs() <= 5e-5 + 1e-9);
            assert!((d[2] - at("v_m_s")).abs() <= 5e-5 + 1e-9);
            // The error is recomputed here from profiles.csv's errors,
            // themselves rounded to 1e-6 m/s: up to 5e-7 more.
            let err = (0.5 * (at("u_err_m_s").powi(2) + at("v_err_m_s").powi(2))).sqrt();
            assert!((d[3] - err).abs() <= 5e-5 + 5e-7 + 1e-9);
            assert_eq!(d[4], f64::from(*n));
        }
        // The ODV rows of this station are the same levels.
        let rows: Vec<&Vec<&str>> = odv_rows.iter().filter(|r| r[1] == id).collect();
        assert_eq!(rows.len(), prows.len(), "{id}");
        for (o, p) in rows.iter().zip(&prows) {
            assert_eq!(o.len(), odv_head.len());
            assert_eq!(o[0], "EXAMPLE");
            assert!(
                (num(o[ocol("Depth [m]")]) - num(&p[col(&ph, "depth_m")])).abs() <= 0.05 + 1e-9
            );
            assert!((num(o[ocol("U [m/s]")]) - num(&p[col(&ph, "u_m_s")])).abs() <= 5e-5 + 1e-9);
            assert!(
                (num(o[ocol("V error [m/s]")]) - num(&p[col(&ph, "v_err_m_s")])).abs()
                    <= 5e-5 + 1e-9
            );
            assert!(
                (num(o[ocol("Latitude [degrees_north]")]) - num(&row[col(&sh, "lat")])).abs()
                    < 1e-6
            );
        }
        n_levels += prows.len();
    }
    assert_eq!(odv_rows.len(), n_levels);
}

/// The README's exit codes: bad command-line input exits 2, for `magnetic`
/// too; `heading` without SADCP stops before processing anything (2); the
/// `-v` help says what it does and where.
#[test]
fn exit_codes_and_help_match_the_readme() {
    for (args, says) in [
        (
            ["--lat", "95", "--lon", "10", "--date", "2000-01-01"],
            "latitude 95",
        ),
        (
            ["--lat", "10", "--lon", "10", "--date", "1997-13-01"],
            "--date",
        ),
        (
            ["--lat", "10", "--lon", "10", "--date", "1850-01-01"],
            "IGRF-14",
        ),
    ] {
        let o = run(&[&["magnetic"][..], &args[..]].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let dir = temp("nosadcp");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(example())
        .unwrap()
        .replace("[sadcp]\npath = \"sadcp/sadcp.nc\"\n", "");
    let base = example().parent().unwrap().to_path_buf();
    let text = text
        .replace("\"raw/", &format!("\"{}/raw/", base.display()))
        .replace("\"ctd/", &format!("\"{}/ctd/", base.display()))
        .replace("\"nav/", &format!("\"{}/nav/", base.display()));
    assert!(!text.contains("[sadcp]"));
    let cfg = dir.join("cruise.toml");
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "heading",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("[sadcp]") && !err.contains("[1/"), "{err}");
    assert!(!out.join("summary.csv").exists());
    let help = run(&["magnetic", "--help"]);
    let help = String::from_utf8_lossy(&help.stdout);
    let v = help.lines().find(|l| l.contains("--verbose")).unwrap();
    assert!(v.contains("process, heading and report"), "{help}");
}

/// `ladcp report --self-contained` embeds every figure (one page is
/// enough to share) and writes no figure files; without it the report
/// links the PNG files it writes beside itself.
#[test]
fn report_embeds_figures_only_when_self_contained() {
    let cruise = example();
    for (embed, name) in [(true, "report-embed"), (false, "report-link")] {
        let out = temp(name);
        let mut args = vec![
            "report",
            cruise.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--cast",
            "001",
            "-q",
        ];
        if embed {
            args.push("--self-contained");
        }
        let o = run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let page = std::fs::read_to_string(out.join("casts/001.html")).unwrap();
        let embedded = page.matches("src=\"data:image/png;base64,").count();
        let linked = page.matches("src=\"../figures/001/").count();
        if embed {
            assert!(embedded >= 4 && linked == 0, "{embedded} {linked}");
            assert!(!out.join("figures").exists());
        } else {
            assert!(embedded == 0 && linked >= 4, "{embedded} {linked}");
            assert!(out.join("figures/001/profiles.png").is_file());
        }
    }
}

/// The vector RMS (m/s) of a profile CSV against the true ocean above
/// `max_depth_m`.
fn rms_against_truth(profile: &Path, id: &str, max_depth_m: f64) -> f64 {
    let (_, rows) = csv(profile);
    let (th, trows) =
        csv(&Path::new(ROOT).join(format!("fixtures/example/truth/profiles/{id}.csv")));
    let (tz, tu, tv) = (col(&th, "depth_m"), col(&th, "u_m_s"), col(&th, "v_m_s"));
    let (mut sum, mut n) = (0.0, 0);
    for r in rows.iter().filter(|r| num(&r[0]) <= max_depth_m) {
        let z = num(&r[0]);
        if let Some(t) = trows.iter().find(|t| (num(&t[tz]) - z.round()).abs() < 0.5) {
            sum += (num(&r[1]) - num(&t[tu])).powi(2) + (num(&r[2]) - num(&t[tv])).powi(2);
            n += 1;
        }
    }
    assert!(n > 5, "cast {id}: {n} cells compared");
    (sum / n as f64).sqrt()
}

/// Issue 19 item 7: `[sadcp] constraint_sigma_m_s` constrains the final
/// profiles by the SADCP averaged over the cast, and never the heading
/// fit: `heading.csv` (the fit and its before/after comparisons) is
/// byte for byte the unconstrained run's, while the products move towards
/// the SADCP. The simulated SADCP is the true ocean plus 1.5 cm/s of noise
/// per 5-minute profile, averaged over a cast of dozens of profiles, so
/// in its range it is closer to the truth than the LADCP (about 1 cm/s):
/// the constrained profiles' RMS against the true ocean, averaged over the
/// casts, must come out lower there. The NetCDF and the cast logs record
/// the constraint.
#[test]
fn sadcp_constrained_final_inversion_never_reaches_the_fit() {
    let dir = temp("sadcp-constraint");
    let ids = ["001", "002", "003", "004", "005"];
    let cruise = crate::reliability::example_copy(&dir, &ids, true);
    let text = std::fs::read_to_string(&cruise).unwrap();
    let constrained = dir.join("constrained.toml");
    std::fs::write(
        &constrained,
        text.replace("[sadcp]\n", "[sadcp]\nconstraint_sigma_m_s = 0.005\n"),
    )
    .unwrap();
    let runs: Vec<PathBuf> = [(&cruise, "plain"), (&constrained, "constrained")]
        .into_iter()
        .map(|(c, tag)| {
            let out = dir.join(tag);
            let o = run(&[
                "heading",
                c.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "-q",
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            out
        })
        .collect();
    let (plain, cons) = (&runs[0], &runs[1]);
    assert_eq!(
        std::fs::read(plain.join("heading.csv")).unwrap(),
        std::fs::read(cons.join("heading.csv")).unwrap(),
        "the heading fit saw the constraint"
    );
    let (mut before, mut after) = (0.0, 0.0);
    for id in ids {
        before += rms_against_truth(&plain.join(format!("profiles/{id}.csv")), id, 300.0);
        after += rms_against_truth(&cons.join(format!("profiles/{id}.csv")), id, 300.0);
        let log = std::fs::read_to_string(cons.join(format!("logs/{id}.log"))).unwrap();
        assert!(log.contains("reference-velocity rows"), "cast {id}: {log}");
        let r = netcdf3::FileReader::open(cons.join(format!("nc/{id}.nc"))).unwrap();
        let attr = r
            .data_set()
            .get_global_attr_as_string("sadcp_constraint")
            .expect("sadcp_constraint attribute");
        assert!(attr.starts_with("final profile constrained by"), "{attr}");
    }
    let n = ids.len() as f64;
    eprintln!(
        "RMS against the true ocean above 300 m, mean over casts: {:.4} m/s unconstrained, {:.4} constrained",
        before / n,
        after / n
    );
    assert!(after < before, "constrained {after} vs {before}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The real cast AB1705_004's heads read 18.5-25.9 degrees apart as the
/// package turned (docs/validation.md, "Real-cast offset"): mounted apart,
/// so its NetCDF says the uplooker went on the downlooker's compass, with
/// the mounting and the offset that remained.
#[test]
fn a_real_cast_netcdf_says_which_compass_the_uplooker_used() {
    let cruise = Path::new(ROOT).join("fixtures/AB1705/cruise.toml");
    let out = temp("ab1705-compass");
    let o = run(&[
        "process",
        cruise.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let nc = std::fs::read_dir(out.join("nc"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_stem()
                .is_some_and(|s| s.to_string_lossy().contains("004"))
        })
        .expect("the cast's NetCDF");
    let r = netcdf3::FileReader::open(&nc).unwrap();
    let ds = r.data_set();
    let attr = |k: &str| {
        ds.get_global_attr_f64(k)
            .unwrap_or_else(|| panic!("no attribute {k}"))[0]
    };
    assert_eq!(attr("uplooker_on_downlooker_compass"), 1.0);
    let m = attr("up_down_heading_difference_deg");
    assert!((15.0..30.0).contains(&m), "mounting {m}");
    assert!(attr("up_down_compass_offset_deg").abs() < 10.0);
    let _ = std::fs::remove_dir_all(&out);
}

/// A copy of the example cruise (its inputs only) in a folder of its own.
fn example_copy(name: &str) -> PathBuf {
    let dst = temp(name);
    let src = Path::new(ROOT).join("fixtures/example");
    for sub in ["raw", "ctd", "nav", "sadcp"] {
        std::fs::create_dir_all(dst.join(sub)).unwrap();
        for e in std::fs::read_dir(src.join(sub)).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, dst.join(sub).join(p.file_name().unwrap())).unwrap();
        }
    }
    std::fs::copy(src.join("cruise.toml"), dst.join("cruise.toml")).unwrap();
    dst.join("cruise.toml")
}

/// Every file under `dir` (relative path, bytes), sorted.
fn files_under(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// The report's pages (index and cast pages) under `dir`.
fn report_pages(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut pages = vec![(
        PathBuf::from("index.html"),
        std::fs::read(dir.join("index.html")).unwrap(),
    )];
    pages.extend(
        files_under(&dir.join("casts"))
            .into_iter()
            .map(|(p, b)| (Path::new("casts").join(p), b)),
    );
    pages
}

#[test]
fn report_after_heading_reuses_its_products_until_an_input_changes() {
    let cruise = example_copy("reuse-cruise");
    let cruise = cruise.to_str().unwrap();
    // What a first report makes: processed from the files.
    let fresh = temp("reuse-fresh");
    let o = run(&["report", cruise, "--out", fresh.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fresh_embedded = temp("reuse-fresh-embedded");
    let o = run(&[
        "report",
        cruise,
        "--out",
        fresh_embedded.to_str().unwrap(),
        "--self-contained",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let out = temp("reuse");
    let o = run(&["heading", cruise, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let products = files_under(&out.join("nc"));
    let report_run = |extra: &[&str]| {
        let mut args = vec!["report", cruise, "--out", out.to_str().unwrap(), "--force"];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // Every cast's progress line (`[k/n pass] cast ...`) says it was read and
    // processed; a reusing report says none.
    let processed = |log: &str| log.lines().filter(|l| l.contains("] cast ")).count();

    let log = report_run(&[]);
    assert!(
        log.contains("reused the products of the earlier heading run (12 casts"),
        "{log}"
    );
    assert_eq!(processed(&log), 0, "{log}");
    // The same pages as the first report's, byte for byte, and the
    // products left as they were.
    assert_eq!(report_pages(&out), report_pages(&fresh));
    assert_eq!(files_under(&out.join("nc")), products);
    assert!(
        std::fs::read_to_string(out.join("COMPLETE"))
            .unwrap()
            .contains("reused = 12")
    );

    // Self-contained: the figures' files embedded, as a first report renders them.
    let log = report_run(&["--self-contained"]);
    assert_eq!(processed(&log), 0, "{log}");
    assert_eq!(report_pages(&out), report_pages(&fresh_embedded));

    // One changed input (a junk byte after the last ensemble of cast 003's
    // PD0 file): every cast is processed again, and the log says why.
    let pd0 = Path::new(cruise).parent().unwrap().join("raw/003_dn.000");
    let mut bytes = std::fs::read(&pd0).unwrap();
    bytes.push(0);
    std::fs::write(&pd0, bytes).unwrap();
    let log = report_run(&[]);
    assert!(
        log.contains("report: processing every cast: cast 003: input down:")
            && log.contains("003_dn.000"),
        "{log}"
    );
    assert_eq!(
        processed(&log),
        24,
        "first pass and corrected pass of 12 casts: {log}"
    );
}
