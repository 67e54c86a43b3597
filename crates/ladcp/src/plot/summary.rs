//! The one-page summary of a cast, as LDEO's Figure 1: the u and v
//! profiles with both SADCP windows, the heading fit, the attitude, the
//! package track, the key numbers and the cast's warnings.

use super::*;
use crate::products::HeadingRecord;

/// Size of the summary figure, pixels.
pub const SUMMARY_SIZE: (u32, u32) = (1800, 1250);

/// What the heading-fit panel shows: the cast's (A, B) error field when
/// the search kept one (the sinusoid model), else the correction curve
/// against heading of the fitted model, else nothing.
#[derive(Debug, PartialEq)]
pub(super) enum HeadingPanel<'a> {
    Field(&'a ErrorField),
    Curve(&'a HeadingRecord),
    Nothing,
}

pub(super) fn heading_panel(cast: &CastProduct) -> HeadingPanel<'_> {
    match (&cast.error_field, &cast.provenance.heading) {
        (Some(f), _) if f.is_consistent() && !f.a_deg.is_empty() && !f.b_deg.is_empty() => {
            HeadingPanel::Field(f)
        }
        (_, Some(h)) if h.a_deg.is_finite() && h.b_deg.is_finite() => HeadingPanel::Curve(h),
        _ => HeadingPanel::Nothing,
    }
}

/// `(H, H_err)` with `H_err = A sin H + B cos H`, degrees, every `step_deg`
/// from 0 to 360 inclusive.
pub(super) fn correction_curve(a_deg: f64, b_deg: f64, step_deg: f64) -> Vec<(f64, f64)> {
    let n = (360.0 / step_deg).round().max(1.0) as usize;
    (0..=n)
        .map(|i| {
            let h = 360.0 * i as f64 / n as f64;
            let r = h.to_radians();
            (h, a_deg * r.sin() + b_deg * r.cos())
        })
        .collect()
}

fn hemisphere(v: f64, pos: char, neg: char) -> String {
    if v.is_finite() {
        format!("{:.4}° {}", v.abs(), if v < 0.0 { neg } else { pos })
    } else {
        "unknown".to_string()
    }
}

/// The cast's key numbers, one line each (wrapped when drawn).
pub(super) fn key_numbers(cast: &CastProduct) -> Vec<String> {
    let p = &cast.provenance;
    let mut v = vec![
        format!("cruise {}, cast {}", cast.cruise, cast.id),
        format!("start {}", cast.start.to_iso8601()),
        format!(
            "end {} ({} min)",
            cast.end.to_iso8601(),
            num((cast.end.0 - cast.start.0) / 60.0, 1)
        ),
        format!(
            "position {}, {}",
            hemisphere(cast.lat_deg, 'N', 'S'),
            hemisphere(cast.lon_deg, 'E', 'W')
        ),
    ];
    let bottom = if cast.bottom_depth_m.is_finite() {
        format!("bottom {} m", num(cast.bottom_depth_m, 0))
    } else {
        "bottom not seen".to_string()
    };
    v.push(format!(
        "max depth {} m, {bottom}",
        num(cast.max_depth_m, 0)
    ));
    let mut clock = if p.clock_offset_s.is_finite() {
        format!("clock offset {} s", num(p.clock_offset_s, 2))
    } else {
        "clock offset unknown".to_string()
    };
    if p.clock_offset_correlation.is_finite() {
        clock.push_str(&format!(
            " (correlation {})",
            num(p.clock_offset_correlation, 3)
        ));
    }
    if !p.clock_offset_method.is_empty() {
        clock.push_str(&format!(", {}", p.clock_offset_method));
    }
    v.push(clock);
    let mut decl = format!("declination {}°", num(cast.declination_deg, 2));
    if !p.declination_model.is_empty() {
        decl.push_str(&format!(" ({})", p.declination_model));
    }
    v.push(decl);
    v.push(match &p.heading {
        Some(h) => {
            let mut s = format!(
                "heading correction: {} A {}°, B {}°",
                h.model,
                num(h.a_deg, 2),
                num(h.b_deg, 2)
            );
            if h.sigma_a_deg.is_finite() && h.sigma_b_deg.is_finite() {
                s.push_str(&format!(
                    " (1σ {}°, {}°)",
                    num(h.sigma_a_deg, 2),
                    num(h.sigma_b_deg, 2)
                ));
            }
            s.push_str(if h.applied {
                ", applied"
            } else {
                ", not applied"
            });
            if !h.why.is_empty() {
                s.push_str(&format!(" ({})", h.why));
            }
            s
        }
        None => "heading correction: none (no heading fit)".to_string(),
    });
    if let (Some(b), Some(a)) = (&cast.before, &cast.after) {
        v.push(format!(
            "mean |LADCP - SADCP| {} m/s before, {} m/s after ({} cells)",
            num(b.err_m_s, 4),
            num(a.err_m_s, 4),
            a.n_compared
        ));
    }
    v
}

/// Greedy word wrap at `width` characters (a longer word stands alone).
pub(super) fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() || out.is_empty() {
        out.push(line);
    }
    out
}

pub(super) fn summary<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cast: &CastProduct,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(root, &format!("{} cast {}: summary", cast.cruise, cast.id))?;
    let (w, h) = root.dim_in_pixel();
    let (left, rest) = root.split_horizontally(w * 2 / 5);
    let (mid, right) = rest.split_horizontally(w * 3 / 10);

    // Profiles, with their legend below in two columns.
    let (plots, key_area) = left.split_vertically(h - 150);
    let keys = profile_pair(&plots, cast)?;
    legend(&key_area, &keys, 2, 16)?;

    // Heading fit above, attitude below.
    let (fit, att) = mid.split_vertically(h * 2 / 5);
    heading_fit(&fit, cast)?;
    if cast.attitude.time.len() >= 2 {
        let (att, att_keys) = att.split_vertically(att.dim_in_pixel().1 - 40);
        let (top, bottom) = att.split_vertically(att.dim_in_pixel().1 / 2);
        attitude_charts(&top, &bottom, cast)?;
        let keys = [
            Key::line("pitch", SKY, 2, false),
            Key::line("roll", ORANGE, 2, false),
            Key::line("tilt", INK, 2, false),
        ];
        legend(&att_keys, &keys, 3, 12)?;
    } else {
        note(&att, "no attitude data")?;
    }

    // Track (square) above, key numbers and warnings below.
    let (rw, _) = right.dim_in_pixel();
    let (track_area, text_area) = right.split_vertically(rw.min(h / 2));
    if cast.track.time.len() >= 2 {
        let (chart_area, keys_area) = track_area.split_vertically(rw.min(h / 2) - 70);
        track_chart(&chart_area, cast)?;
        legend(&keys_area, &track_keys(cast), 2, 14)?;
    } else {
        note(&track_area, "no package track")?;
    }
    text_panel(&text_area, cast)
}

/// A centred remark where a panel has nothing to show.
fn note<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, text: &str) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    area.draw(&Text::new(
        text.to_string(),
        (w as i32 / 2, h as i32 / 2),
        font(DESC_PX).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(())
}

fn heading_fit<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, cast: &CastProduct) -> DrawResult
where
    DB::ErrorType: 'static,
{
    match heading_panel(cast) {
        HeadingPanel::Field(f) => {
            let (chart_area, key_area) = area.split_vertically(area.dim_in_pixel().1 - 40);
            let (lo, hi) = extent(f.smoothed_m_s.iter().copied()).unwrap_or((0.0, 1.0));
            let span = if hi > lo { hi - lo } else { 1.0 };
            field_chart(
                &chart_area,
                f,
                &f.smoothed_m_s,
                "heading fit: smoothed misfit |LADCP - SADCP| over (A, B)",
                (lo, span),
            )?;
            key_area.draw(&Text::new(
                format!(
                    "misfit {} (dark) to {} m/s; cross: chosen (A, B) ± 1σ",
                    num(lo, 3),
                    num(lo + span, 3)
                ),
                (10, 14),
                font(TICK_PX),
            ))?;
        }
        HeadingPanel::Curve(h) => {
            let curve = correction_curve(h.a_deg, h.b_deg, 2.0);
            let yr = padded(extent(curve.iter().map(|p| p.1).chain([0.0])), 0.1);
            let caption = format!("heading fit: {} model, first harmonic", h.model);
            let mut ch = chart(area, &caption, 0.0..360.0, yr.clone())?;
            let fy = auto_fmt(&yr);
            mesh(
                &mut ch,
                "measured heading H (° clockwise from north)",
                "H_err = A sin H + B cos H (°)",
                &|x| num(*x, 0),
                &fy,
                9,
            )?;
            segment(&ch, (0.0, 0.0), (360.0, 0.0), GREY.stroke_width(1))?;
            line(&mut ch, curve, BLUE_, 3, !h.applied)?;
        }
        HeadingPanel::Nothing => note(area, "no heading fit for this cast")?,
    }
    Ok(())
}

/// Key numbers, then the warnings; lines that do not fit are counted.
fn text_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, cast: &CastProduct) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let px = LEGEND_PX;
    // DejaVu Sans averages about 0.55 em per character.
    let width = ((f64::from(w) - 30.0) / (0.55 * px)).max(20.0) as usize;
    let mut lines: Vec<(String, bool)> = vec![("key numbers".to_string(), true)];
    for k in key_numbers(cast) {
        let wrapped = wrap(&k, width);
        for (i, l) in wrapped.into_iter().enumerate() {
            lines.push((if i == 0 { l } else { format!("   {l}") }, false));
        }
    }
    lines.push((String::new(), false));
    lines.push((format!("warnings ({})", cast.warnings.len()), true));
    if cast.warnings.is_empty() {
        lines.push(("none".to_string(), false));
    }
    for warning in &cast.warnings {
        for (i, l) in wrap(warning, width - 2).into_iter().enumerate() {
            lines.push((format!("{} {l}", if i == 0 { "-" } else { " " }), false));
        }
    }
    let row = (px * 1.35) as i32;
    let fit = ((h as i32 - 30) / row).max(1) as usize;
    let (shown, more) = if lines.len() > fit {
        (fit - 1, lines.len() - (fit - 1))
    } else {
        (lines.len(), 0)
    };
    let mut y = 20;
    for (text, bold) in &lines[..shown] {
        let style = if *bold {
            TextStyle::from((FONT, px, FontStyle::Bold).into_font())
        } else {
            font(px)
        };
        area.draw(&Text::new(text.clone(), (15, y), style))?;
        y += row;
    }
    if more > 0 {
        area.draw(&Text::new(
            format!("… {more} more lines: see the cast's log"),
            (15, y),
            font(px),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::tests::cast;
    use super::*;
    use crate::products::SadcpWindow;

    /// The profile panels draw the product's own numbers: each line's
    /// points are (value, -depth) of its profile, each SADCP window's of
    /// the window, for u and for v.
    #[test]
    fn profile_panels_draw_the_products_values() {
        let mut c = cast("004", 61.49, -39.4, Some(0.1));
        c.sadcp_end = Some(SadcpWindow {
            start: c.end,
            end: c.end,
            depth_m: vec![15.0, 25.0],
            u_m_s: vec![0.3, 0.4],
            v_m_s: vec![-0.3, -0.2],
            u_std_m_s: vec![0.01; 2],
            v_std_m_s: vec![0.01; 2],
            n: vec![4; 2],
        });
        for comp in [Component::U, Component::V] {
            let panel = profile_panel(&c, comp);
            let kinds: Vec<ProfileKind> = panel.lines.iter().map(|l| l.0).collect();
            assert_eq!(kinds, [ProfileKind::Down, ProfileKind::Combined]);
            let fin = c.profiles.combined.as_ref().unwrap();
            let (values, _) = comp.of(fin);
            let expected: Vec<(f64, f64)> = fin
                .depth_m
                .iter()
                .zip(values)
                .map(|(d, v)| (*v, -d))
                .collect();
            assert_eq!(panel.lines[1].1, expected);
            // u of the final profile is 0.1 + depth / 1000: 0.11, 0.12, 0.13.
            if comp == Component::U {
                assert_eq!(panel.lines[1].1[0], (0.1 + 10.0 / 1000.0, -10.0));
            }
            // Only the end window is present: style index 1.
            assert_eq!(panel.sadcp.len(), 1);
            assert_eq!(panel.sadcp[0].0, 1);
            let w = c.sadcp_end.as_ref().unwrap();
            let (wv, _) = comp.of_window(w);
            assert_eq!(panel.sadcp[0].1, vec![(wv[0], -15.0), (wv[1], -25.0)]);
            // The depth axis reaches past the bottom (320 m), down from 0.
            assert!(panel.y_range.start <= -320.0 && panel.y_range.end == 0.0);
            for (x, _) in panel.lines.iter().flat_map(|l| l.1.iter()) {
                assert!(panel.x_range.contains(x), "{x}");
            }
        }
    }

    /// H_err = A sin H + B cos H: B at north, A at east, -B at south.
    #[test]
    fn correction_curve_is_the_first_harmonic() {
        let c = correction_curve(3.0, 4.0, 90.0);
        let expected = [
            (0.0, 4.0),
            (90.0, 3.0),
            (180.0, -4.0),
            (270.0, -3.0),
            (360.0, 4.0),
        ];
        assert_eq!(c.len(), expected.len());
        for ((h, e), (h0, e0)) in c.iter().zip(expected) {
            // Rounding of sin and cos only.
            assert!((h - h0).abs() < 1e-12 && (e - e0).abs() < 1e-12, "{h} {e}");
        }
    }

    #[test]
    fn heading_panel_prefers_the_field_then_the_curve() {
        let mut c = cast("004", 0.0, 0.0, Some(0.0));
        assert_eq!(heading_panel(&c), HeadingPanel::Nothing);
        let record = HeadingRecord {
            model: "exact".to_string(),
            a_deg: 3.0,
            b_deg: 4.0,
            sigma_a_deg: 0.5,
            sigma_b_deg: 0.6,
            flags: vec![],
            applied: true,
            why: "supported by the data".to_string(),
        };
        c.provenance.heading = Some(record.clone());
        assert_eq!(heading_panel(&c), HeadingPanel::Curve(&record));
        let field = ErrorField {
            a_deg: vec![0.0, 1.0],
            b_deg: vec![0.0, 1.0],
            raw_m_s: vec![0.1; 4],
            smoothed_m_s: vec![0.1; 4],
            chosen_a_deg: 0.0,
            chosen_b_deg: 1.0,
            a_err_deg: 0.1,
            b_err_deg: 0.1,
        };
        c.error_field = Some(field.clone());
        assert_eq!(heading_panel(&c), HeadingPanel::Field(&field));
    }

    #[test]
    fn key_numbers_say_the_cast_its_clock_declination_and_correction() {
        let mut c = cast("004", 61.490828, -39.396729, Some(0.0));
        c.provenance.clock_offset_s = 1.5;
        c.provenance.clock_offset_correlation = 0.95;
        c.provenance.declination_model = "IGRF-14".to_string();
        let lines = key_numbers(&c);
        let all = lines.join("\n");
        for want in [
            "cruise TEST, cast 004",
            "position 61.4908° N, 39.3967° W",
            "max depth 300 m, bottom 320 m",
            "clock offset 1.50 s (correlation 0.950)",
            "declination -20.53° (IGRF-14)",
            "heading correction: none (no heading fit)",
            "(60.0 min)",
        ] {
            assert!(all.contains(want), "no {want:?} in {all}");
        }
        c.provenance.heading = Some(HeadingRecord {
            model: "sinusoid".to_string(),
            a_deg: 3.0,
            b_deg: -4.0,
            sigma_a_deg: 0.5,
            sigma_b_deg: 0.6,
            flags: vec![],
            applied: false,
            why: "does not beat its own noise".to_string(),
        });
        let all = key_numbers(&c).join("\n");
        assert!(
            all.contains("heading correction: sinusoid A 3.00°, B -4.00° (1σ 0.50°, 0.60°), not applied (does not beat its own noise)"),
            "{all}"
        );
    }

    #[test]
    fn wrap_breaks_at_words() {
        assert_eq!(wrap("aa bb cc", 5), ["aa bb", "cc"]);
        assert_eq!(wrap("toolongword x", 4), ["toolongword", "x"]);
        assert_eq!(wrap("", 10), [""]);
    }
}
