//! Figures of a cast and of a cruise, as PNG and SVG.
//!
//! Drawn with plotters using the bundled DejaVu Sans font (registered as
//! `sans-serif`), so no system font or library is needed. Depth is drawn
//! increasing downward; every axis names its quantity and unit; legends sit
//! beside the data, never over it.
//!
//! Per cast ([`cast_figures`]): `<cast>_summary` (one page, as LDEO's
//! Figure 1: profiles with both SADCP windows, the heading fit, attitude,
//! track, key numbers and warnings), `profiles` (u and v against depth: final,
//! down, up, shear method, bottom track, SADCP start and end), `track` (the
//! package relative to the ship), `attitude` (heading, pitch, roll and
//! tilt over time), `error_field` (the (A, B) field, raw and smoothed, with
//! the chosen minimum). Per cruise ([`cruise_figures`]): `err_before_after`
//! (LADCP-SADCP difference magnitude per cast before and after the heading
//! correction), `heading_per_cast` (correction amplitude and u, v
//! differences per cast), `amplitude_dip_pole` (amplitude against distance
//! to the magnetic dip pole), `stations` (a map of the stations),
//! `section` (final u and v against along-track distance and depth).

use std::error::Error;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::atomic::{OutputError, write_bytes_atomic};

mod section;
mod summary;

use crate::products::{
    CastProduct, CruiseProduct, ErrorField, HeadingResult, ProfileKind, SadcpWindow,
    VelocityProfile,
};
pub use summary::SUMMARY_SIZE;

type DrawResult = Result<(), Box<dyn Error>>;

/// An image format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Portable Network Graphics (raster, RGB).
    Png,
    /// Scalable Vector Graphics (text stays text).
    Svg,
}

impl Format {
    /// File extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// One figure, borrowing the product it shows.
#[derive(Clone, Copy, Debug)]
pub enum Figure<'a> {
    /// The one-page summary of a cast (LDEO's Figure 1).
    Summary(&'a CastProduct),
    /// u and v against depth, all profiles and the SADCP windows.
    Profiles(&'a CastProduct),
    /// The package track relative to the ship.
    Track(&'a CastProduct),
    /// Heading, pitch, roll and tilt over time.
    Attitude(&'a CastProduct),
    /// The (A, B) heading-error field, raw and smoothed.
    ErrorField(&'a CastProduct, &'a ErrorField),
    /// LADCP-SADCP difference magnitude per cast, before and after.
    ErrBeforeAfter(&'a CruiseProduct),
    /// Correction amplitude and u, v differences per cast.
    HeadingPerCast(&'a CruiseProduct),
    /// Correction amplitude against distance to the magnetic dip pole.
    AmplitudeDipPole(&'a CruiseProduct),
    /// Map of the stations.
    Stations(&'a CruiseProduct),
    /// Final u and v against along-track distance and depth.
    Section(&'a CruiseProduct),
}

/// The figures a cast has data for.
pub fn cast_figures(cast: &CastProduct) -> Vec<Figure<'_>> {
    let mut v = vec![Figure::Summary(cast)];
    if cast.profiles.iter().next().is_some()
        || cast.sadcp_start.is_some()
        || cast.sadcp_end.is_some()
    {
        v.push(Figure::Profiles(cast));
    }
    if cast.track.time.len() >= 2 {
        v.push(Figure::Track(cast));
    }
    if cast.attitude.time.len() >= 2 {
        v.push(Figure::Attitude(cast));
    }
    if let Some(f) = &cast.error_field
        && f.is_consistent()
        && !f.a_deg.is_empty()
        && !f.b_deg.is_empty()
    {
        v.push(Figure::ErrorField(cast, f));
    }
    v
}

/// The figures a cruise has data for (the heading figures need heading
/// results; the map needs casts).
pub fn cruise_figures(cruise: &CruiseProduct) -> Vec<Figure<'_>> {
    let mut v = Vec::new();
    if !cruise.heading.is_empty() {
        v.push(Figure::ErrBeforeAfter(cruise));
        v.push(Figure::HeadingPerCast(cruise));
        v.push(Figure::AmplitudeDipPole(cruise));
    }
    if !cruise.casts.is_empty() {
        v.push(Figure::Stations(cruise));
    }
    if section::section_casts(cruise).len() >= 2 {
        v.push(Figure::Section(cruise));
    }
    v
}

/// Renders `figures` into `dir` (created if missing) as `<name>.<ext>`,
/// one file per format, each written atomically. Returns the paths written.
pub fn write_figures(
    dir: &Path,
    figures: &[Figure<'_>],
    formats: &[Format],
) -> Result<Vec<PathBuf>, OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for fig in figures {
        for &format in formats {
            let path = dir.join(format!("{}.{}", fig.file_stem(), format.extension()));
            let bytes = match format {
                Format::Png => fig.png()?,
                Format::Svg => fig.svg()?.into_bytes(),
            };
            write_bytes_atomic(&path, &bytes)?;
            written.push(path);
        }
    }
    Ok(written)
}

impl Figure<'_> {
    /// The figure's name: `summary`, `profiles`, `track`, `attitude`,
    /// `error_field`, `err_before_after`, `heading_per_cast`,
    /// `amplitude_dip_pole`, `stations`, `section`.
    pub fn name(&self) -> &'static str {
        match self {
            Figure::Summary(_) => "summary",
            Figure::Profiles(_) => "profiles",
            Figure::Track(_) => "track",
            Figure::Attitude(_) => "attitude",
            Figure::ErrorField(..) => "error_field",
            Figure::ErrBeforeAfter(_) => "err_before_after",
            Figure::HeadingPerCast(_) => "heading_per_cast",
            Figure::AmplitudeDipPole(_) => "amplitude_dip_pole",
            Figure::Stations(_) => "stations",
            Figure::Section(_) => "section",
        }
    }

    /// File stem: the name, but `<cast>_summary` for the summary (so that
    /// the summaries of a cruise can be gathered in one folder). Characters
    /// other than ASCII letters, digits, `-`, `_` and `.` become `_`.
    pub fn file_stem(&self) -> String {
        match self {
            Figure::Summary(c) => {
                c.id.chars()
                    .map(|ch| {
                        if ch.is_ascii_alphanumeric() || "-_.".contains(ch) {
                            ch
                        } else {
                            '_'
                        }
                    })
                    .chain("_summary".chars())
                    .collect()
            }
            _ => self.name().to_string(),
        }
    }

    /// A one-line description, for captions.
    pub fn caption(&self) -> &'static str {
        match self {
            Figure::Profiles(_) => "Velocity profiles: east (u) and north (v) against depth",
            Figure::Track(_) => "Package track relative to the ship",
            Figure::Attitude(_) => "Package heading and tilt over time",
            Figure::ErrorField(..) => {
                "Heading-error field over (A, B), raw and smoothed, with the chosen minimum"
            }
            Figure::ErrBeforeAfter(_) => {
                "LADCP-SADCP difference magnitude per cast, before and after the heading correction"
            }
            Figure::HeadingPerCast(_) => {
                "Heading-correction amplitude and LADCP-SADCP u and v differences per cast"
            }
            Figure::AmplitudeDipPole(_) => {
                "Correction amplitude against distance to the magnetic dip pole"
            }
            Figure::Stations(_) => "Station map",
            Figure::Summary(_) => {
                "Summary: profiles with both SADCP windows, heading fit, attitude, track, key numbers and warnings"
            }
            Figure::Section(_) => {
                "Section: final u and v against along-track distance (great circle between casts) and depth"
            }
        }
    }

    /// Size in pixels (PNG) or user units (SVG).
    pub fn size(&self) -> (u32, u32) {
        match self {
            Figure::Profiles(_) => (1400, 1000),
            Figure::Track(_) => (1150, 900),
            Figure::Attitude(_) => (1400, 900),
            Figure::ErrorField(..) => (1500, 760),
            Figure::ErrBeforeAfter(_) => (1400, 700),
            Figure::HeadingPerCast(_) => (1400, 1200),
            Figure::AmplitudeDipPole(_) => (1200, 800),
            Figure::Stations(_) => (1100, 1000),
            Figure::Summary(_) => SUMMARY_SIZE,
            Figure::Section(_) => (1500, 1100),
        }
    }

    /// The figure as PNG bytes.
    pub fn png(&self) -> Result<Vec<u8>, OutputError> {
        let (w, h) = self.size();
        let mut rgb = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(&root).map_err(|e| self.error(e))?;
            root.present().map_err(|e| self.error(e.into()))?;
        }
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        // One filter for every row, Paeth: the adaptive choice tries all
        // five per row for files only a few per cent smaller
        // (docs/benchmarks.md, session 8).
        enc.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
        enc.set_filter(png::FilterType::Paeth);
        enc.write_header()
            .and_then(|mut wr| wr.write_image_data(&rgb).and_then(|()| wr.finish()))
            .map_err(|e| self.error(e.into()))?;
        Ok(out)
    }

    /// The figure as an SVG document.
    pub fn svg(&self) -> Result<String, OutputError> {
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, self.size()).into_drawing_area();
            self.draw(&root).map_err(|e| self.error(e))?;
            root.present().map_err(|e| self.error(e.into()))?;
        }
        Ok(s)
    }

    fn error(&self, e: Box<dyn Error>) -> OutputError {
        OutputError::Plot {
            name: self.name().to_string(),
            message: e.to_string(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        register_fonts()?;
        root.fill(&WHITE)?;
        match *self {
            Figure::Profiles(c) => profiles(root, c),
            Figure::Track(c) => track(root, c),
            Figure::Attitude(c) => attitude(root, c),
            Figure::ErrorField(c, f) => error_field(root, c, f),
            Figure::ErrBeforeAfter(c) => err_before_after(root, c),
            Figure::HeadingPerCast(c) => heading_per_cast(root, c),
            Figure::AmplitudeDipPole(c) => amplitude_dip_pole(root, c),
            Figure::Stations(c) => stations(root, c),
            Figure::Summary(c) => summary::summary(root, c),
            Figure::Section(c) => section::section(root, c),
        }
    }
}

// ---------------------------------------------------------------- style

const FONT: &str = "sans-serif";
const TITLE_PX: f64 = 30.0;
const CAPTION_PX: f64 = 24.0;
const DESC_PX: f64 = 22.0;
const TICK_PX: f64 = 18.0;
const LEGEND_PX: f64 = 19.0;
const LEGEND_W: u32 = 290;

// Okabe-Ito colours: distinguishable with the common colour-vision deficiencies.
const INK: RGBColor = RGBColor(0, 0, 0);
const ORANGE: RGBColor = RGBColor(230, 159, 0);
const SKY: RGBColor = RGBColor(86, 180, 233);
const GREEN_: RGBColor = RGBColor(0, 158, 115);
const BLUE_: RGBColor = RGBColor(0, 114, 178);
const VERMILLION: RGBColor = RGBColor(213, 94, 0);
const PURPLE: RGBColor = RGBColor(204, 121, 167);
const GREY: RGBColor = RGBColor(120, 120, 120);
const BAND: RGBColor = RGBColor(215, 215, 215);
const GROUP_COLOURS: [RGBColor; 6] = [BLUE_, VERMILLION, GREEN_, PURPLE, ORANGE, SKY];

fn register_fonts() -> Result<(), Box<dyn Error>> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the bundled DejaVu Sans font could not be loaded".into())
    }
}

fn font(px: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, px).into_font()).color(&INK)
}

fn title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
) -> Result<DrawingArea<DB, Shift>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    Ok(area.margin(12, 0, 0, 0).titled(
        text,
        TextStyle::from((FONT, TITLE_PX, FontStyle::Bold).into_font()),
    )?)
}

// ---------------------------------------------------------------- data helpers

/// Finite minimum and maximum of `values`.
fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// `extent` widened by `frac` of its span on both sides; a degenerate or
/// missing extent becomes a unit-wide range.
fn padded(ext: Option<(f64, f64)>, frac: f64) -> Range<f64> {
    match ext {
        Some((lo, hi)) if hi > lo => {
            let pad = (hi - lo) * frac;
            (lo - pad)..(hi + pad)
        }
        Some((v, _)) => (v - 0.5)..(v + 0.5),
        None => 0.0..1.0,
    }
}

/// Splits a polyline at its non-finite points.
fn runs(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for p in points {
        if p.0.is_finite() && p.1.is_finite() {
            if let Some(last) = out.last_mut() {
                last.push(p);
            }
        } else if out.last().is_some_and(|l| !l.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

fn num(v: f64, decimals: usize) -> String {
    // Rounded first, then `+ 0.0` turns -0.0 into 0.0, so that axes never
    // read "-0" (nor "-0.00" for a small negative value).
    let scale = 10f64.powi(decimals as i32);
    let r = (v * scale).round() / scale;
    format!("{:.*}", decimals, if r == 0.0 { 0.0 } else { r })
}

/// Decimals that resolve ticks over a span of `span`.
fn decimals(span: f64) -> usize {
    if !(span.is_finite() && span > 0.0) {
        return 1;
    }
    let step = span / 8.0;
    (-step.log10().floor()).clamp(0.0, 4.0) as usize
}

// ---------------------------------------------------------------- chart helpers

#[derive(Clone, Copy, PartialEq)]
enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
}

/// A legend entry: an optional line (width, dashed) and an optional marker
/// (shape, filled).
struct Key {
    label: String,
    color: RGBColor,
    line: Option<(u32, bool)>,
    marker: Option<(Marker, bool)>,
    band: bool,
}

impl Key {
    fn line(label: &str, color: RGBColor, width: u32, dashed: bool) -> Key {
        Key {
            label: label.to_string(),
            color,
            line: Some((width, dashed)),
            marker: None,
            band: false,
        }
    }
    fn marker(label: &str, color: RGBColor, marker: Marker, filled: bool) -> Key {
        Key {
            label: label.to_string(),
            color,
            line: None,
            marker: Some((marker, filled)),
            band: false,
        }
    }
    fn with_marker(mut self, marker: Marker, filled: bool) -> Key {
        self.marker = Some((marker, filled));
        self
    }
}

fn draw_marker<DB: DrawingBackend, C>(
    area: &DrawingArea<DB, C>,
    at: C::From,
    m: Marker,
    color: RGBColor,
    filled: bool,
    r: i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
    C: CoordTranslate,
    C::From: Clone + 'static,
{
    let style = if filled {
        color.filled()
    } else {
        color.stroke_width(2)
    };
    let e = EmptyElement::at(at);
    match m {
        Marker::Circle => area.draw(&(e + Circle::new((0, 0), r, style)))?,
        Marker::Square => area.draw(&(e + Rectangle::new([(-r, -r), (r, r)], style)))?,
        Marker::Triangle => area.draw(&(e + TriangleMarker::new((0, 0), r + 1, style)))?,
        Marker::Diamond => area.draw(
            &(e + Polygon::new(
                vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)],
                style,
            )),
        )?,
        Marker::Cross => area.draw(&(e + Cross::new((0, 0), r + 2, color.stroke_width(3))))?,
    }
    Ok(())
}

fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    keys: &[Key],
    cols: usize,
    top: i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, _) = area.dim_in_pixel();
    let cols = cols.max(1);
    let col_w = (w as i32 - 10) / cols as i32;
    let row_h = (LEGEND_PX * 1.6) as i32;
    for (i, k) in keys.iter().enumerate() {
        let x = 10 + (i % cols) as i32 * col_w;
        let y = top + (i / cols) as i32 * row_h;
        if k.band {
            area.draw(&Rectangle::new(
                [(x, y - 8), (x + 44, y + 8)],
                BAND.filled(),
            ))?;
        }
        if let Some((width, dashed)) = k.line {
            let style = k.color.stroke_width(width);
            if dashed {
                for s in [0, 16, 32] {
                    area.draw(&PathElement::new(vec![(x + s, y), (x + s + 10, y)], style))?;
                }
            } else {
                area.draw(&PathElement::new(vec![(x, y), (x + 44, y)], style))?;
            }
        }
        if let Some((m, filled)) = k.marker {
            draw_marker(area, (x + 22, y), m, k.color, filled, 6)?;
        }
        area.draw(&Text::new(
            k.label.clone(),
            (x + 54, y),
            font(LEGEND_PX).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

type XY =
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>;

fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<ChartContext<'a, DB, XY>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let mut b = ChartBuilder::on(area);
    b.margin(18).x_label_area_size(62).y_label_area_size(92);
    if !caption.is_empty() {
        b.caption(caption, font(CAPTION_PX));
    }
    Ok(b.build_cartesian_2d(x, y)?)
}

/// Grid, ticks and axis descriptions.
fn mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, XY>,
    x_desc: &str,
    y_desc: &str,
    x_fmt: &dyn Fn(&f64) -> String,
    y_fmt: &dyn Fn(&f64) -> String,
    x_labels: usize,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    mesh_with(chart, x_desc, y_desc, x_fmt, y_fmt, x_labels, true)
}

fn mesh_with<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, XY>,
    x_desc: &str,
    y_desc: &str,
    x_fmt: &dyn Fn(&f64) -> String,
    y_fmt: &dyn Fn(&f64) -> String,
    x_labels: usize,
    grid: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut m = chart.configure_mesh();
    if !grid {
        m.disable_mesh();
    }
    m.x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(x_fmt)
        .y_label_formatter(y_fmt)
        .x_labels(x_labels)
        .y_labels(8)
        .axis_desc_style(font(DESC_PX))
        .label_style(font(TICK_PX))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(RGBColor(244, 244, 244))
        .draw()?;
    Ok(())
}

fn auto_fmt(range: &Range<f64>) -> impl Fn(&f64) -> String + use<> {
    let d = decimals(range.end - range.start);
    move |v: &f64| num(*v, d)
}

fn line<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, XY>,
    pts: impl IntoIterator<Item = (f64, f64)>,
    color: RGBColor,
    width: u32,
    dashed: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for run in runs(pts) {
        if run.len() < 2 {
            continue;
        }
        let style = color.stroke_width(width);
        if dashed {
            chart.draw_series(DashedLineSeries::new(run, 10, 6, style))?;
        } else {
            chart.draw_series(LineSeries::new(run, style))?;
        }
    }
    Ok(())
}

fn markers<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, XY>,
    pts: impl IntoIterator<Item = (f64, f64)>,
    m: Marker,
    color: RGBColor,
    filled: bool,
    r: i32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let area = chart.plotting_area();
    for p in pts
        .into_iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
    {
        draw_marker(area, p, m, color, filled, r)?;
    }
    Ok(())
}

fn segment<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, XY>,
    a: (f64, f64),
    b: (f64, f64),
    style: ShapeStyle,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    if a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite() {
        chart
            .plotting_area()
            .draw(&PathElement::new(vec![a, b], style))?;
    }
    Ok(())
}

// ---------------------------------------------------------------- per-cast figures

/// Which velocity component a panel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Component {
    U,
    V,
}

impl Component {
    fn of(self, p: &VelocityProfile) -> (&[f64], &[f64]) {
        match self {
            Component::U => (&p.u_m_s, &p.u_err_m_s),
            Component::V => (&p.v_m_s, &p.v_err_m_s),
        }
    }
    fn of_window(self, w: &SadcpWindow) -> (&[f64], &[f64]) {
        match self {
            Component::U => (&w.u_m_s, &w.u_std_m_s),
            Component::V => (&w.v_m_s, &w.v_std_m_s),
        }
    }
    fn symbol(self) -> &'static str {
        match self {
            Component::U => "u",
            Component::V => "v",
        }
    }
    fn name(self) -> &'static str {
        match self {
            Component::U => "eastward",
            Component::V => "northward",
        }
    }
}

/// The two SADCP windows' legend label, colour and marker.
const WINDOW_STYLE: [(&str, RGBColor, Marker); 2] = [
    ("SADCP, cast start", ORANGE, Marker::Square),
    ("SADCP, cast end", SKY, Marker::Diamond),
];
const BOTTOM: RGBColor = RGBColor(140, 90, 40);

/// One SADCP window in a profile panel: its index in [`WINDOW_STYLE`], the
/// mean points `(value, -depth)` and the one-standard-deviation bars
/// `(lo, hi, -depth)`.
type WindowSeries = (usize, Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// What one profile panel draws, every series as `(value, -depth)` points:
/// the figure's data, taken from the product alone.
#[derive(Debug)]
struct ProfilePanel {
    comp: Component,
    x_range: Range<f64>,
    y_range: Range<f64>,
    bottom_depth_m: f64,
    /// The final profile's one-standard-error band, as polygons.
    band: Vec<Vec<(f64, f64)>>,
    /// The SADCP windows present.
    sadcp: Vec<WindowSeries>,
    /// The LADCP profiles in drawing order, the final one last.
    lines: Vec<(ProfileKind, Vec<(f64, f64)>)>,
    /// Whether the final profile has errors (its legend entry is a band).
    final_has_errors: bool,
}

fn profile_panel(cast: &CastProduct, comp: Component) -> ProfilePanel {
    let windows = [cast.sadcp_start.as_ref(), cast.sadcp_end.as_ref()];
    let max_depth = extent(
        cast.profiles
            .iter()
            .flat_map(|(_, p)| p.depth_m.iter().copied())
            .chain(
                windows
                    .iter()
                    .flatten()
                    .flat_map(|w| w.depth_m.iter().copied()),
            )
            .chain([cast.bottom_depth_m, cast.max_depth_m]),
    )
    .map_or(100.0, |(_, hi)| hi.max(1.0));
    let with_spread = |v: &[f64], e: &[f64]| -> Vec<f64> {
        v.iter()
            .zip(e)
            .flat_map(|(v, e)| [v - e.max(0.0), v + e.max(0.0), *v])
            .chain(v.iter().copied())
            .collect()
    };
    let mut xs: Vec<f64> = vec![0.0];
    for (_, p) in cast.profiles.iter() {
        let (v, e) = comp.of(p);
        xs.extend(with_spread(v, e));
    }
    let mut sadcp = Vec::new();
    for (i, w) in windows.iter().enumerate() {
        let Some(w) = w else { continue };
        let (v, s) = comp.of_window(w);
        xs.extend(with_spread(v, s));
        let pts = w.depth_m.iter().zip(v).map(|(d, v)| (*v, -d)).collect();
        let bars = w
            .depth_m
            .iter()
            .zip(v)
            .zip(s)
            .map(|((d, v), s)| (v - s, v + s, -d))
            .collect();
        sadcp.push((i, pts, bars));
    }
    let mut band = Vec::new();
    if let Some(p) = &cast.profiles.combined {
        let (v, e) = comp.of(p);
        let lo = p
            .depth_m
            .iter()
            .zip(v)
            .zip(e)
            .map(|((d, v), e)| (v - e, -d));
        let hi = p
            .depth_m
            .iter()
            .zip(v)
            .zip(e)
            .map(|((d, v), e)| (v + e, -d));
        let hi: Vec<(f64, f64)> = hi.rev().collect();
        for (lo, hi) in runs(lo).into_iter().zip(runs(hi).into_iter().rev()) {
            let poly: Vec<(f64, f64)> = lo.into_iter().chain(hi).collect();
            if poly.len() >= 4 {
                band.push(poly);
            }
        }
    }
    let order = [
        ProfileKind::Down,
        ProfileKind::Up,
        ProfileKind::Shear,
        ProfileKind::BottomTrack,
        ProfileKind::Combined,
    ];
    let lines = order
        .into_iter()
        .filter_map(|kind| {
            let p = cast.profiles.get(kind).filter(|p| !p.is_empty())?;
            let (v, _) = comp.of(p);
            Some((
                kind,
                p.depth_m.iter().zip(v).map(|(d, v)| (*v, -d)).collect(),
            ))
        })
        .collect();
    ProfilePanel {
        comp,
        x_range: padded(extent(xs), 0.06),
        y_range: -(max_depth * 1.04)..0.0,
        bottom_depth_m: cast.bottom_depth_m,
        band,
        sadcp,
        lines,
        final_has_errors: cast
            .profiles
            .combined
            .as_ref()
            .is_some_and(|p| p.u_err_m_s.iter().any(|e| e.is_finite())),
    }
}

fn profile_style(kind: ProfileKind) -> (RGBColor, u32, bool) {
    match kind {
        ProfileKind::Combined => (INK, 4, false),
        ProfileKind::Down => (BLUE_, 2, false),
        ProfileKind::Up => (VERMILLION, 2, false),
        ProfileKind::Shear => (GREEN_, 3, true),
        ProfileKind::BottomTrack => (PURPLE, 2, false),
    }
}

/// Draws one profile panel; returns its legend, the final profile first.
fn draw_profile_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &ProfilePanel,
    caption: &str,
) -> Result<Vec<Key>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let (xr, yr) = (panel.x_range.clone(), panel.y_range.clone());
    let mut ch = chart(area, caption, xr.clone(), yr.clone())?;
    let fx = auto_fmt(&xr);
    let x_desc = format!("{} (m/s)", panel.comp.symbol());
    mesh(&mut ch, &x_desc, "depth (m)", &fx, &|y| num(-*y, 0), 7)?;
    let mut keys = Vec::new();
    // Zero line and bottom.
    segment(&ch, (0.0, yr.start), (0.0, 0.0), GREY.stroke_width(1))?;
    if panel.bottom_depth_m.is_finite() {
        let b = -panel.bottom_depth_m;
        segment(&ch, (xr.start, b), (xr.end, b), BOTTOM.stroke_width(3))?;
        keys.push(Key::line("bottom", BOTTOM, 3, false));
    }
    for poly in &panel.band {
        ch.draw_series(std::iter::once(Polygon::new(poly.clone(), BAND.filled())))?;
    }
    // SADCP window averages with one standard deviation.
    for (i, pts, bars) in &panel.sadcp {
        let (label, color, m) = WINDOW_STYLE[*i];
        for &(lo, hi, y) in bars {
            segment(&ch, (lo, y), (hi, y), color.stroke_width(1))?;
        }
        line(&mut ch, pts.iter().copied(), color, 2, false)?;
        markers(&ch, pts.iter().copied(), m, color, true, 8)?;
        keys.push(Key::line(&format!("{label} (±1 s.d.)"), color, 2, false).with_marker(m, true));
    }
    // The LADCP profiles, final one on top.
    for (kind, pts) in &panel.lines {
        let (color, width, dashed) = profile_style(*kind);
        line(&mut ch, pts.iter().copied(), color, width, dashed)?;
        let mut key = Key::line(kind.label(), color, width, dashed);
        if *kind == ProfileKind::BottomTrack {
            markers(&ch, pts.iter().copied(), Marker::Circle, color, true, 4)?;
            key = key.with_marker(Marker::Circle, true);
        }
        if *kind == ProfileKind::Combined && panel.final_has_errors {
            key.band = true;
            key.label = "final ± 1 std. error".to_string();
        }
        keys.push(key);
    }
    keys.reverse(); // final profile first
    Ok(keys)
}

/// The u and v panels side by side in `area`; returns the legend.
fn profile_pair<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    cast: &CastProduct,
) -> Result<Vec<Key>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let mut keys = Vec::new();
    for (panel, comp) in area
        .split_evenly((1, 2))
        .iter()
        .zip([Component::U, Component::V])
    {
        let caption = format!("{}: {} velocity", comp.symbol(), comp.name());
        let k = draw_profile_panel(panel, &profile_panel(cast, comp), &caption)?;
        if comp == Component::U {
            keys = k;
        }
    }
    Ok(keys)
}

fn profiles<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cast: &CastProduct) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!("{} cast {}: velocity profiles", cast.cruise, cast.id),
    )?;
    let (w, _) = root.dim_in_pixel();
    let (plots, key_area) = root.split_horizontally(w - LEGEND_W);
    let keys = profile_pair(&plots, cast)?;
    legend(&key_area, &keys, 1, 120)
}

fn track<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cast: &CastProduct) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!(
            "{} cast {}: package track relative to the ship",
            cast.cruise, cast.id
        ),
    )?;
    let (w, _) = root.dim_in_pixel();
    let (plot, key_area) = root.split_horizontally(w - LEGEND_W);
    track_chart(&plot, cast)?;
    legend(&key_area, &track_keys(cast), 1, 120)
}

/// The package track relative to the ship, on equal scales, in a square
/// plotting area inside `plot`.
fn track_chart<DB: DrawingBackend>(plot: &DrawingArea<DB, Shift>, cast: &CastProduct) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let t = &cast.track;
    let ex = extent(t.x_east_m.iter().copied().chain([0.0]));
    let ey = extent(t.y_north_m.iter().copied().chain([0.0]));
    // Equal scales on both axes: a square range around the data's centre.
    let (cx, sx) = ex.map_or((0.0, 1.0), |(a, b)| (0.5 * (a + b), b - a));
    let (cy, sy) = ey.map_or((0.0, 1.0), |(a, b)| (0.5 * (a + b), b - a));
    let half = 0.55 * sx.max(sy).max(1.0);
    let (pw, ph) = plot.dim_in_pixel();
    // Keep the plotting area square: pad the wider side of the panel.
    let side = pw.min(ph);
    let plot = plot.margin(0, (ph - side) as i32, 0, (pw - side) as i32);
    let (xr, yr) = ((cx - half)..(cx + half), (cy - half)..(cy + half));
    let mut ch = chart(&plot, "", xr.clone(), yr.clone())?;
    let (fx, fy) = (auto_fmt(&xr), auto_fmt(&yr));
    mesh(
        &mut ch,
        "eastward distance from the ship (m)",
        "northward distance from the ship (m)",
        &fx,
        &fy,
        8,
    )?;
    line(
        &mut ch,
        t.x_east_m.iter().copied().zip(t.y_north_m.iter().copied()),
        BLUE_,
        2,
        false,
    )?;
    let first = t
        .x_east_m
        .iter()
        .zip(&t.y_north_m)
        .find(|(x, y)| x.is_finite() && y.is_finite());
    let last = t
        .x_east_m
        .iter()
        .zip(&t.y_north_m)
        .rev()
        .find(|(x, y)| x.is_finite() && y.is_finite());
    if let Some((x, y)) = first {
        markers(&ch, [(*x, *y)], Marker::Circle, GREEN_, true, 9)?;
    }
    if let Some((x, y)) = last {
        markers(&ch, [(*x, *y)], Marker::Square, VERMILLION, true, 8)?;
    }
    ch.plotting_area()
        .draw(&Cross::new((0.0, 0.0), 12, INK.stroke_width(3)))?;
    Ok(())
}

fn track_keys(cast: &CastProduct) -> Vec<Key> {
    let t = &cast.track;
    vec![
        Key::line("package track", BLUE_, 2, false),
        Key::marker(
            &format!("start {}", time_hm(t.time.first())),
            GREEN_,
            Marker::Circle,
            true,
        ),
        Key::marker(
            &format!("end {}", time_hm(t.time.last())),
            VERMILLION,
            Marker::Square,
            true,
        ),
        Key::line("ship (origin)", INK, 3, false),
    ]
}

fn time_hm(t: Option<&ladcp_units::UtcTime>) -> String {
    t.map_or(String::new(), |t| {
        let s = t.to_iso8601();
        s.get(11..16).map_or(s.clone(), |hm| format!("{hm} UTC"))
    })
}

fn attitude<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cast: &CastProduct) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!("{} cast {}: heading and tilt", cast.cruise, cast.id),
    )?;
    let (w, _) = root.dim_in_pixel();
    let (plots, key_area) = root.split_horizontally(w - LEGEND_W);
    let (top, bottom) = {
        let (_, h) = plots.dim_in_pixel();
        plots.split_vertically(h / 2)
    };
    attitude_charts(&top, &bottom, cast)?;
    let keys = vec![
        Key::line("heading", BLUE_, 2, false),
        Key::line("pitch", SKY, 2, false),
        Key::line("roll", ORANGE, 2, false),
        Key::line("tilt from vertical", INK, 2, false),
    ];
    legend(&key_area, &keys, 1, 120)
}

/// Heading over time in `top`; pitch, roll and tilt over time in `bottom`.
fn attitude_charts<DB: DrawingBackend>(
    top: &DrawingArea<DB, Shift>,
    bottom: &DrawingArea<DB, Shift>,
    cast: &CastProduct,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let a = &cast.attitude;
    let t0 = cast.start.0;
    let minutes: Vec<f64> = a.time.iter().map(|t| (t.0 - t0) / 60.0).collect();
    let xr = padded(extent(minutes.iter().copied()), 0.01);
    let x_desc = format!("time since {} (minutes)", cast.start.to_iso8601());
    let fx = auto_fmt(&xr);

    let mut ch = chart(top, "heading", xr.clone(), 0.0..360.0)?;
    mesh(
        &mut ch,
        &x_desc,
        "heading (° clockwise from north)",
        &fx,
        &|y| num(*y, 0),
        10,
    )?;
    // Break the line where the heading wraps through north.
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(minutes.len());
    let mut prev: Option<f64> = None;
    for (x, h) in minutes.iter().zip(&a.heading_deg) {
        let h = h.rem_euclid(360.0);
        if prev.is_some_and(|p| (h - p).abs() > 180.0) {
            pts.push((f64::NAN, f64::NAN));
        }
        pts.push((*x, h));
        prev = h.is_finite().then_some(h);
    }
    line(&mut ch, pts, BLUE_, 2, false)?;

    let tilt = a.tilt_deg();
    let yr = padded(
        extent(
            a.pitch_deg
                .iter()
                .chain(&a.roll_deg)
                .chain(&tilt)
                .copied()
                .chain([0.0]),
        ),
        0.05,
    );
    let fy = auto_fmt(&yr);
    let mut ch = chart(bottom, "pitch, roll and tilt", xr.clone(), yr)?;
    mesh(&mut ch, &x_desc, "angle (°)", &fx, &fy, 10)?;
    line(
        &mut ch,
        minutes.iter().copied().zip(a.pitch_deg.iter().copied()),
        SKY,
        1,
        false,
    )?;
    line(
        &mut ch,
        minutes.iter().copied().zip(a.roll_deg.iter().copied()),
        ORANGE,
        1,
        false,
    )?;
    line(
        &mut ch,
        minutes.iter().copied().zip(tilt.iter().copied()),
        INK,
        2,
        false,
    )?;
    Ok(())
}

/// The viridis colour map at `t` in [0, 1] (nine samples of matplotlib's
/// table, linearly interpolated).
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Number of colour levels of the error-field map.
const LEVELS: usize = 48;

/// Cell edges around increasing node positions.
fn edges(nodes: &[f64]) -> Vec<f64> {
    let n = nodes.len();
    let mut e = Vec::with_capacity(n + 1);
    let half = |i: usize| {
        if n > 1 {
            0.5 * (nodes[i + 1] - nodes[i])
        } else {
            0.5
        }
    };
    if let Some(&first) = nodes.first() {
        e.push(first - half(0));
        for i in 0..n.saturating_sub(1) {
            e.push(0.5 * (nodes[i] + nodes[i + 1]));
        }
        e.push(nodes[n - 1] + half(n.saturating_sub(2)));
    }
    e
}

/// One (A, B) field of `f` in `panel`, coloured over `(lo, lo + span)`,
/// with the field's grid minimum and the chosen (A, B) with its sigma.
fn field_chart<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    f: &ErrorField,
    field: &[f64],
    name: &str,
    (lo, span): (f64, f64),
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let level =
        |v: f64| (((v - lo) / span * LEVELS as f64).floor().max(0.0) as usize).min(LEVELS - 1);
    let (ea, eb) = (edges(&f.a_deg), edges(&f.b_deg));
    let (xr, yr) = (ea[0]..ea[ea.len() - 1], eb[0]..eb[eb.len() - 1]);
    let nb = f.b_deg.len();
    let mut ch = chart(panel, name, xr.clone(), yr.clone())?;
    // Colour cells, merged into runs of equal level along B.
    let mut cells = Vec::new();
    for ia in 0..f.a_deg.len() {
        let mut jb = 0;
        while jb < nb {
            let v = field.get(ia * nb + jb).copied().unwrap_or(f64::NAN);
            let lv = v.is_finite().then(|| level(v));
            let mut end = jb + 1;
            while end < nb
                && field
                    .get(ia * nb + end)
                    .copied()
                    .filter(|x| x.is_finite())
                    .map(level)
                    == lv
            {
                end += 1;
            }
            let color = lv.map_or(RGBColor(200, 200, 200), |l| {
                viridis((l as f64 + 0.5) / LEVELS as f64)
            });
            cells.push(Rectangle::new(
                [(ea[ia], eb[jb]), (ea[ia + 1], eb[end])],
                color.filled(),
            ));
            jb = end;
        }
    }
    ch.draw_series(cells)?;
    let fmt = |v: &f64| num(*v, 0);
    mesh_with(&mut ch, "A (°)", "B (°)", &fmt, &fmt, 8, false)?;
    segment(
        &ch,
        (0.0, yr.start),
        (0.0, yr.end),
        WHITE.mix(0.6).stroke_width(1),
    )?;
    segment(
        &ch,
        (xr.start, 0.0),
        (xr.end, 0.0),
        WHITE.mix(0.6).stroke_width(1),
    )?;
    // This panel's own grid minimum.
    if let Some(i) = (0..field.len())
        .filter(|&i| field[i].is_finite())
        .min_by(|&i, &j| field[i].total_cmp(&field[j]))
    {
        let p = (f.a_deg[i / nb], f.b_deg[i % nb]);
        markers(&ch, [p], Marker::Circle, INK, false, 11)?;
        markers(&ch, [p], Marker::Circle, WHITE, false, 9)?;
    }
    // The chosen (A, B) with its one-sigma uncertainty.
    let (a, b) = (f.chosen_a_deg, f.chosen_b_deg);
    for (style, size) in [(INK.stroke_width(6), 13), (WHITE.stroke_width(2), 12)] {
        if f.a_err_deg.is_finite() {
            segment(&ch, (a - f.a_err_deg, b), (a + f.a_err_deg, b), style)?;
        }
        if f.b_err_deg.is_finite() {
            segment(&ch, (a, b - f.b_err_deg), (a, b + f.b_err_deg), style)?;
        }
        if a.is_finite() && b.is_finite() {
            ch.plotting_area().draw(&Cross::new((a, b), size, style))?;
        }
    }
    Ok(())
}

fn error_field<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cast: &CastProduct,
    f: &ErrorField,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!(
            "{} cast {}: heading-error field, H_err = A sin H + B cos H",
            cast.cruise, cast.id
        ),
    )?;
    let (w, h) = root.dim_in_pixel();
    let (main, key_area) = root.split_vertically(h - 70);
    let (fields, bar_area) = main.split_horizontally(w - 170);
    let panels = fields.split_evenly((1, 2));
    let (lo, hi) = extent(f.raw_m_s.iter().chain(&f.smoothed_m_s).copied()).unwrap_or((0.0, 1.0));
    let span = if hi > lo { hi - lo } else { 1.0 };
    for (panel, (field, name)) in panels.iter().zip([
        (&f.raw_m_s, "raw (this cast)"),
        (&f.smoothed_m_s, "smoothed (running mean over casts)"),
    ]) {
        field_chart(panel, f, field, name, (lo, span))?;
    }
    // Colour bar.
    let mut bar = ChartBuilder::on(&bar_area)
        .margin(18)
        .margin_top(60)
        .y_label_area_size(92)
        .x_label_area_size(62)
        .build_cartesian_2d(0.0..1.0, lo..(lo + span))?;
    bar.draw_series((0..LEVELS).map(|l| {
        let y0 = lo + span * l as f64 / LEVELS as f64;
        let y1 = lo + span * (l + 1) as f64 / LEVELS as f64;
        Rectangle::new(
            [(0.0, y0), (1.0, y1)],
            viridis((l as f64 + 0.5) / LEVELS as f64).filled(),
        )
    }))?;
    let fy = auto_fmt(&(lo..(lo + span)));
    bar.configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .x_labels(0)
        .y_labels(8)
        .y_label_formatter(&fy)
        .y_desc("mean |LADCP - SADCP| (m/s)")
        .axis_desc_style(font(DESC_PX))
        .label_style(font(TICK_PX))
        .draw()?;
    let mut chosen = format!(
        "chosen (A, B) = ({}°, {}°)",
        num(f.chosen_a_deg, 1),
        num(f.chosen_b_deg, 1)
    );
    if f.a_err_deg.is_finite() && f.b_err_deg.is_finite() {
        chosen.push_str(&format!(
            " ± ({}°, {}°), 1σ",
            num(f.a_err_deg, 1),
            num(f.b_err_deg, 1)
        ));
    }
    let keys = vec![
        Key::marker(&chosen, INK, Marker::Cross, true),
        Key::marker(
            "grid minimum of the panel's field",
            INK,
            Marker::Circle,
            false,
        ),
    ];
    legend(&key_area, &keys, 2, 30)
}

// ---------------------------------------------------------------- per-cruise figures

/// x axis over casts in station order: index `i` labelled with the id.
fn cast_axis(results: &[HeadingResult]) -> (Range<f64>, impl Fn(&f64) -> String + use<>, usize) {
    let ids: Vec<String> = results.iter().map(|h| h.cast.clone()).collect();
    let n = ids.len();
    let fmt = move |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < ids.len() {
            ids[i as usize].clone()
        } else {
            String::new()
        }
    };
    (-0.5..(n as f64 - 0.5).max(0.5), fmt, n.clamp(1, 24))
}

/// Dashed separators where the group changes, with the group's name.
fn group_marks<DB: DrawingBackend>(
    ch: &ChartContext<'_, DB, XY>,
    results: &[HeadingResult],
    y: &Range<f64>,
    names: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let area = ch.plotting_area();
    let distinct = results.windows(2).any(|w| w[0].group != w[1].group);
    for (i, h) in results.iter().enumerate() {
        let starts = i == 0 || results[i - 1].group != h.group;
        if !starts {
            continue;
        }
        let x = i as f64 - 0.5;
        if i > 0 {
            let (y0, y1) = (y.start, y.end);
            let dash = (y1 - y0) / 40.0;
            let mut s = y0;
            while s < y1 {
                area.draw(&PathElement::new(
                    vec![(x, s), (x, (s + dash).min(y1))],
                    GREY.stroke_width(2),
                ))?;
                s += 2.0 * dash;
            }
        }
        if names && distinct && !h.group.is_empty() {
            area.draw(
                &(EmptyElement::at((x, y.end))
                    + Text::new(format!("group {}", h.group), (8, 6), font(TICK_PX))),
            )?;
        }
    }
    Ok(())
}

fn err_before_after<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cruise: &CruiseProduct,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!("{}: LADCP - SADCP difference per cast", cruise.name),
    )?;
    let (w, _) = root.dim_in_pixel();
    let (plot, key_area) = root.split_horizontally(w - LEGEND_W);
    let hs = &cruise.heading;
    let (xr, fx, nx) = cast_axis(hs);
    let top = extent(hs.iter().flat_map(|h| [h.before.err_m_s, h.after.err_m_s]))
        .map_or(1.0, |(_, hi)| hi.max(1e-3));
    let yr = 0.0..top * 1.12;
    let mut ch = chart(&plot, "", xr, yr.clone())?;
    let fy = auto_fmt(&yr);
    mesh(
        &mut ch,
        "cast (station order)",
        "mean |LADCP - SADCP| (m/s)",
        &fx,
        &fy,
        nx,
    )?;
    group_marks(&ch, hs, &yr, true)?;
    let before: Vec<(f64, f64)> = hs
        .iter()
        .enumerate()
        .map(|(i, h)| (i as f64, h.before.err_m_s))
        .collect();
    let after: Vec<(f64, f64)> = hs
        .iter()
        .enumerate()
        .map(|(i, h)| (i as f64, h.after.err_m_s))
        .collect();
    line(&mut ch, before.iter().copied(), VERMILLION, 2, false)?;
    markers(&ch, before, Marker::Circle, VERMILLION, true, 6)?;
    line(&mut ch, after.iter().copied(), BLUE_, 2, false)?;
    markers(&ch, after, Marker::Triangle, BLUE_, true, 6)?;
    let keys = vec![
        Key::line("before correction", VERMILLION, 2, false).with_marker(Marker::Circle, true),
        Key::line("after correction", BLUE_, 2, false).with_marker(Marker::Triangle, true),
    ];
    legend(&key_area, &keys, 1, 120)
}

fn heading_per_cast<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cruise: &CruiseProduct,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!(
            "{}: heading correction and SADCP - LADCP differences per cast",
            cruise.name
        ),
    )?;
    let (w, _) = root.dim_in_pixel();
    let (plots, key_area) = root.split_horizontally(w - LEGEND_W);
    let panels = plots.split_evenly((3, 1));
    let hs = &cruise.heading;

    // Amplitude: filled where the minimum is well defined, open where flagged.
    let yr =
        0.0..extent(hs.iter().map(|h| h.amplitude_deg)).map_or(1.0, |(_, hi)| hi.max(1.0) * 1.15);
    let (xr, fx, nx) = cast_axis(hs);
    let mut ch = chart(
        &panels[0],
        "correction amplitude R = hypot(A, B)",
        xr,
        yr.clone(),
    )?;
    let fy = auto_fmt(&yr);
    mesh(
        &mut ch,
        "cast (station order)",
        "amplitude (°)",
        &fx,
        &fy,
        nx,
    )?;
    group_marks(&ch, hs, &yr, true)?;
    let pts: Vec<(f64, f64)> = hs
        .iter()
        .enumerate()
        .map(|(i, h)| (i as f64, h.amplitude_deg))
        .collect();
    line(&mut ch, pts.iter().copied(), GREY, 1, false)?;
    for (p, h) in pts.iter().zip(hs) {
        markers(&ch, [*p], Marker::Circle, INK, h.flags.is_empty(), 6)?;
    }

    for (panel, comp) in panels[1..].iter().zip(["u", "v"]) {
        let get =
            |c: &crate::products::SadcpComparison| if comp == "u" { c.du_m_s } else { c.dv_m_s };
        let yr = padded(
            extent(
                hs.iter()
                    .flat_map(|h| [get(&h.before), get(&h.after)])
                    .chain([0.0]),
            ),
            0.1,
        );
        let (xr, fx, nx) = cast_axis(hs);
        let name = if comp == "u" { "eastward" } else { "northward" };
        let mut ch = chart(
            panel,
            &format!("{name} difference {comp}(SADCP) - {comp}(LADCP)"),
            xr.clone(),
            yr.clone(),
        )?;
        let fy = auto_fmt(&yr);
        mesh(
            &mut ch,
            "cast (station order)",
            &format!("Δ{comp} (m/s)"),
            &fx,
            &fy,
            nx,
        )?;
        group_marks(&ch, hs, &yr, false)?;
        segment(&ch, (xr.start, 0.0), (xr.end, 0.0), GREY.stroke_width(1))?;
        let before: Vec<(f64, f64)> = hs
            .iter()
            .enumerate()
            .map(|(i, h)| (i as f64, get(&h.before)))
            .collect();
        let after: Vec<(f64, f64)> = hs
            .iter()
            .enumerate()
            .map(|(i, h)| (i as f64, get(&h.after)))
            .collect();
        line(&mut ch, before.iter().copied(), VERMILLION, 2, false)?;
        markers(&ch, before, Marker::Circle, VERMILLION, true, 5)?;
        line(&mut ch, after.iter().copied(), BLUE_, 2, false)?;
        markers(&ch, after, Marker::Triangle, BLUE_, true, 5)?;
    }
    let keys = vec![
        Key::marker("amplitude, well defined", INK, Marker::Circle, true),
        Key::marker("amplitude, flagged", INK, Marker::Circle, false),
        Key::line("difference before", VERMILLION, 2, false).with_marker(Marker::Circle, true),
        Key::line("difference after", BLUE_, 2, false).with_marker(Marker::Triangle, true),
        Key::line("group boundary", GREY, 2, true),
    ];
    legend(&key_area, &keys, 1, 120)
}

fn groups(hs: &[HeadingResult]) -> Vec<&str> {
    let mut g: Vec<&str> = Vec::new();
    for h in hs {
        if !g.contains(&h.group.as_str()) {
            g.push(&h.group);
        }
    }
    g
}

fn amplitude_dip_pole<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cruise: &CruiseProduct,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!(
            "{}: correction amplitude against distance to the magnetic dip pole",
            cruise.name
        ),
    )?;
    let (w, _) = root.dim_in_pixel();
    let (plot, key_area) = root.split_horizontally(w - LEGEND_W);
    let hs = &cruise.heading;
    let xr = padded(extent(hs.iter().map(|h| h.dip_pole_distance_km)), 0.05);
    let yr =
        0.0..extent(hs.iter().map(|h| h.amplitude_deg)).map_or(1.0, |(_, hi)| hi.max(1.0) * 1.12);
    let mut ch = chart(&plot, "", xr.clone(), yr.clone())?;
    let (fx, fy) = (auto_fmt(&xr), auto_fmt(&yr));
    mesh(
        &mut ch,
        "distance to the magnetic dip pole (km)",
        "correction amplitude (°)",
        &fx,
        &fy,
        8,
    )?;
    let mut keys = Vec::new();
    for (g, name) in groups(hs).into_iter().enumerate() {
        let color = GROUP_COLOURS[g % GROUP_COLOURS.len()];
        let m = [
            Marker::Circle,
            Marker::Square,
            Marker::Triangle,
            Marker::Diamond,
        ][g % 4];
        for h in hs.iter().filter(|h| h.group == name) {
            markers(
                &ch,
                [(h.dip_pole_distance_km, h.amplitude_deg)],
                m,
                color,
                h.flags.is_empty(),
                7,
            )?;
        }
        let label = if name.is_empty() {
            "all casts".to_string()
        } else {
            format!("group {name}")
        };
        keys.push(Key::marker(&label, color, m, true));
    }
    keys.push(Key::marker(
        "open: minimum flagged",
        GREY,
        Marker::Circle,
        false,
    ));
    legend(&key_area, &keys, 1, 120)
}

fn stations<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cruise: &CruiseProduct) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(root, &format!("{}: stations", cruise.name))?;
    let casts = &cruise.casts;
    let (elon, elat) = (
        extent(casts.iter().map(|c| c.lon_deg)),
        extent(casts.iter().map(|c| c.lat_deg)),
    );
    let (lon0, lon1) = elon.unwrap_or((0.0, 1.0));
    let (lat0, lat1) = elat.unwrap_or((0.0, 1.0));
    let (clon, clat) = (0.5 * (lon0 + lon1), 0.5 * (lat0 + lat1));
    // Equal distances on both axes at the central latitude: one degree of
    // longitude is cos(latitude) degrees of latitude long.
    let coslat = clat.to_radians().cos().max(0.05);
    let (pw, ph) = root.dim_in_pixel();
    let (aw, ah) = (f64::from(pw) - 150.0, f64::from(ph) - 120.0);
    let mut half_lat = 0.6
        * (lat1 - lat0)
            .max((lon1 - lon0) * coslat * ah / aw)
            .max(0.05);
    let half_lon = half_lat * aw / ah / coslat;
    half_lat = half_lat.max(0.05);
    let (xr, yr) = (
        (clon - half_lon)..(clon + half_lon),
        (clat - half_lat)..(clat + half_lat),
    );
    let mut ch = chart(&root, "", xr.clone(), yr.clone())?;
    let (fx, fy) = (auto_fmt(&xr), auto_fmt(&yr));
    mesh(
        &mut ch,
        "longitude (° east)",
        "latitude (° north)",
        &fx,
        &fy,
        8,
    )?;
    line(
        &mut ch,
        casts.iter().map(|c| (c.lon_deg, c.lat_deg)),
        GREY,
        1,
        false,
    )?;
    markers(
        &ch,
        casts.iter().map(|c| (c.lon_deg, c.lat_deg)),
        Marker::Circle,
        BLUE_,
        true,
        6,
    )?;
    let every = casts.len().div_ceil(40).max(1);
    let area = ch.plotting_area();
    for (i, c) in casts.iter().enumerate() {
        if i % every == 0 && c.lon_deg.is_finite() && c.lat_deg.is_finite() {
            area.draw(
                &(EmptyElement::at((c.lon_deg, c.lat_deg))
                    + Text::new(c.id.clone(), (9, -22), font(TICK_PX))),
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::products::{Profiles, Provenance};
    use ladcp_units::UtcTime;

    /// A profile whose u is `u0 + depth / 1000` and v is `-u`, m/s.
    pub(super) fn profile(depths_m: &[f64], u0: f64) -> VelocityProfile {
        let u: Vec<f64> = depths_m.iter().map(|d| u0 + d / 1000.0).collect();
        VelocityProfile {
            depth_m: depths_m.to_vec(),
            v_m_s: u.iter().map(|u| -u).collect(),
            u_m_s: u,
            u_err_m_s: vec![0.01; depths_m.len()],
            v_err_m_s: vec![0.02; depths_m.len()],
            n_samples: vec![5; depths_m.len()],
        }
    }

    /// A cast at `(lat, lon)` with a final profile when `final_u0` is given.
    pub(super) fn cast(id: &str, lat_deg: f64, lon_deg: f64, final_u0: Option<f64>) -> CastProduct {
        CastProduct {
            cruise: "TEST".to_string(),
            id: id.to_string(),
            lat_deg,
            lon_deg,
            start: UtcTime(1.5e9),
            end: UtcTime(1.5e9 + 3600.0),
            max_depth_m: 300.0,
            bottom_depth_m: 320.0,
            declination_deg: -20.534,
            notes: vec![],
            profiles: Profiles {
                combined: final_u0.map(|u0| profile(&[10.0, 20.0, 30.0], u0)),
                down: Some(profile(&[10.0, 20.0], 0.5)),
                ..Profiles::default()
            },
            sadcp_start: None,
            sadcp_end: None,
            track: Default::default(),
            attitude: Default::default(),
            error_field: None,
            before: None,
            after: None,
            diagnostics: vec![],
            provenance: Provenance::default(),
            warnings: vec![],
        }
    }

    #[test]
    fn runs_split_at_missing_points() {
        let r = runs([
            (0.0, 0.0),
            (1.0, 1.0),
            (f64::NAN, 2.0),
            (3.0, 3.0),
            (4.0, f64::NAN),
            (f64::NAN, 0.0),
        ]);
        assert_eq!(r, vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 3.0)]]);
    }

    #[test]
    fn cell_edges_are_midpoints() {
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(edges(&[5.0]), vec![4.5, 5.5]);
    }

    #[test]
    fn viridis_ends_are_the_table_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(0.5), RGBColor(33, 144, 141));
    }

    #[test]
    fn axis_numbers_never_read_minus_zero() {
        assert_eq!(num(-0.0, 0), "0");
        assert_eq!(num(-(0.0f64), 1), "0.0");
        assert_eq!(num(-0.001, 2), "0.00");
        assert_eq!(num(-0.006, 2), "-0.01");
    }
}
