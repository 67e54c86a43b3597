//! The cruise section: the final u and v of every cast against along-track
//! distance and depth.

use super::*;
use crate::products::VelocityProfile;

/// One cast of the section.
#[derive(Debug)]
pub(super) struct SectionCast<'a> {
    pub id: &'a str,
    /// Along-track distance from the first positioned cast, km: the sum
    /// of the great-circle distances between consecutive cast positions.
    pub distance_km: f64,
    pub bottom_depth_m: f64,
    /// The final profile.
    pub profile: &'a VelocityProfile,
}

/// The casts of the section in station order. A cast without a position
/// cannot be placed and is left out; one without a final profile still
/// counts for the distance but is not drawn.
pub(super) fn section_casts(cruise: &CruiseProduct) -> Vec<SectionCast<'_>> {
    let mut out = Vec::new();
    let mut distance_km = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    for c in &cruise.casts {
        if !(c.lat_deg.is_finite() && c.lon_deg.is_finite()) {
            continue;
        }
        if let Some((lat, lon)) = prev {
            distance_km +=
                ladcp_units::geo::great_circle_distance_km(lat, lon, c.lat_deg, c.lon_deg);
        }
        prev = Some((c.lat_deg, c.lon_deg));
        if let Some(p) = c.profiles.combined.as_ref().filter(|p| !p.is_empty()) {
            out.push(SectionCast {
                id: &c.id,
                distance_km,
                bottom_depth_m: c.bottom_depth_m,
                profile: p,
            });
        }
    }
    out
}

/// A diverging map for signed values: `t` in [-1, 1], blue through white
/// to red (the five stops of ColorBrewer's RdBu, reversed).
pub(super) fn diverging(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (5, 48, 97),
        (67, 147, 195),
        (247, 247, 247),
        (214, 96, 77),
        (103, 0, 31),
    ];
    let x = (t.clamp(-1.0, 1.0) + 1.0) * 0.5 * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Each cast's column edges, km: halfway to its neighbours, at least
/// `min_km` wide (casts at one station would otherwise vanish).
fn columns(d: &[f64], min_km: f64) -> Vec<(f64, f64)> {
    let e = edges(d);
    d.iter()
        .enumerate()
        .map(|(i, &x)| (e[i].min(x - 0.5 * min_km), e[i + 1].max(x + 0.5 * min_km)))
        .collect()
}

pub(super) fn section<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cruise: &CruiseProduct,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = title(
        root,
        &format!("{}: final u and v along the track", cruise.name),
    )?;
    let casts = section_casts(cruise);
    let (w, _) = root.dim_in_pixel();
    let (plots, bar_area) = root.split_horizontally(w - 190);
    let panels = plots.split_evenly((2, 1));
    let d: Vec<f64> = casts.iter().map(|c| c.distance_km).collect();
    let span_km = extent(d.iter().copied()).map_or(1.0, |(lo, hi)| (hi - lo).max(1.0));
    let cols = columns(&d, span_km / 150.0);
    let xr = padded(extent(cols.iter().flat_map(|c| [c.0, c.1])), 0.01);
    let max_depth = extent(casts.iter().flat_map(|c| {
        edges(&c.profile.depth_m)
            .into_iter()
            .chain([c.bottom_depth_m])
    }))
    .map_or(100.0, |(_, hi)| hi.max(1.0));
    let yr = -(max_depth * 1.03)..0.0;
    let vmax = extent(
        casts
            .iter()
            .flat_map(|c| c.profile.u_m_s.iter().chain(&c.profile.v_m_s))
            .map(|v| v.abs()),
    )
    .map_or(0.1, |(_, hi)| hi.max(0.01));
    for (panel, comp) in panels.iter().zip([Component::U, Component::V]) {
        let caption = format!("{}: {} velocity", comp.symbol(), comp.name());
        let mut ch = chart(panel, &caption, xr.clone(), yr.clone())?;
        ch.plotting_area().fill(&RGBColor(225, 225, 225))?;
        let mut cells = Vec::new();
        for (c, &(x0, x1)) in casts.iter().zip(&cols) {
            let (v, _) = comp.of(c.profile);
            let de = edges(&c.profile.depth_m);
            for (j, v) in v.iter().enumerate().filter(|(_, v)| v.is_finite()) {
                cells.push(Rectangle::new(
                    [(x0, -de[j]), (x1, -de[j + 1])],
                    diverging(v / vmax).filled(),
                ));
            }
        }
        ch.draw_series(cells)?;
        let fx = auto_fmt(&xr);
        mesh_with(
            &mut ch,
            "along-track distance (km)",
            "depth (m)",
            &fx,
            &|y| num(-*y, 0),
            10,
            false,
        )?;
        line(
            &mut ch,
            casts.iter().map(|c| (c.distance_km, -c.bottom_depth_m)),
            BOTTOM,
            3,
            false,
        )?;
        let every = casts.len().div_ceil(30).max(1);
        let area = ch.plotting_area();
        for (i, c) in casts.iter().enumerate() {
            let top = (c.distance_km, 0.0);
            area.draw(&(EmptyElement::at(top) + TriangleMarker::new((0, 6), 6, INK.filled())))?;
            if i % every == 0 {
                area.draw(
                    &(EmptyElement::at(top) + Text::new(c.id.to_string(), (6, 14), font(TICK_PX))),
                )?;
            }
        }
    }
    colour_bar(&bar_area, vmax)
}

fn colour_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, vmax: f64) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut bar = ChartBuilder::on(area)
        .margin(18)
        .margin_top(60)
        .y_label_area_size(100)
        .x_label_area_size(62)
        .build_cartesian_2d(0.0..1.0, -vmax..vmax)?;
    bar.draw_series((0..LEVELS).map(|l| {
        let y0 = -vmax + 2.0 * vmax * l as f64 / LEVELS as f64;
        let y1 = -vmax + 2.0 * vmax * (l + 1) as f64 / LEVELS as f64;
        Rectangle::new(
            [(0.0, y0), (1.0, y1)],
            diverging((0.5 * (y0 + y1)) / vmax).filled(),
        )
    }))?;
    let fy = auto_fmt(&(-vmax..vmax));
    bar.configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .x_labels(0)
        .y_labels(9)
        .y_label_formatter(&fy)
        .y_desc("velocity (m/s); grey: no data")
        .axis_desc_style(font(DESC_PX))
        .label_style(font(TICK_PX))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::tests::cast;
    use super::*;

    fn cruise(casts: Vec<CastProduct>) -> CruiseProduct {
        CruiseProduct {
            name: "TEST".to_string(),
            casts,
            heading: vec![],
            table2: vec![],
            provenance: Default::default(),
        }
    }

    /// Three casts one degree apart along the equator and then a meridian:
    /// each step is R pi / 180 = 111.198 km on the 6371.2 km sphere, so the
    /// section sits at 0, 111.198 and 222.397 km (1e-3 km: the printed
    /// digits).
    #[test]
    fn section_distances_are_great_circle_sums() {
        let deg_km = 6371.2 * std::f64::consts::PI / 180.0;
        assert!((deg_km - 111.198).abs() < 1e-3);
        let c = cruise(vec![
            cast("001", 0.0, 0.0, Some(0.1)),
            cast("002", 0.0, 1.0, Some(0.2)),
            cast("003", 1.0, 1.0, Some(0.3)),
        ]);
        let s = section_casts(&c);
        let ids: Vec<&str> = s.iter().map(|c| c.id).collect();
        assert_eq!(ids, ["001", "002", "003"]);
        for (sc, want) in s.iter().zip([0.0, 111.198, 222.397]) {
            assert!(
                (sc.distance_km - want).abs() < 1e-3,
                "{}: {}",
                sc.id,
                sc.distance_km
            );
        }
        // The section's velocities are the final profiles' own.
        assert_eq!(
            s[1].profile.u_m_s,
            c.casts[1].profiles.combined.as_ref().unwrap().u_m_s
        );

        // A cast without a position is left out and adds no distance; one
        // without a final profile is not drawn but its position counts.
        let c = cruise(vec![
            cast("001", 0.0, 0.0, Some(0.1)),
            cast("lost", f64::NAN, f64::NAN, Some(0.1)),
            cast("002", 0.0, 1.0, None),
            cast("003", 1.0, 1.0, Some(0.3)),
        ]);
        let s = section_casts(&c);
        let got: Vec<(&str, f64)> = s.iter().map(|c| (c.id, c.distance_km)).collect();
        assert_eq!(got.len(), 2);
        assert_eq!((got[0].0, got[1].0), ("001", "003"));
        assert!(got[0].1 == 0.0 && (got[1].1 - 2.0 * deg_km).abs() < 1e-9);
    }

    #[test]
    fn columns_meet_halfway_and_never_vanish() {
        assert_eq!(
            columns(&[0.0, 10.0, 30.0], 1.0),
            [(-5.0, 5.0), (5.0, 20.0), (20.0, 40.0)]
        );
        // Two casts at one station keep a width of min_km.
        let c = columns(&[0.0, 0.0], 2.0);
        assert!(c.iter().all(|(lo, hi)| hi - lo >= 2.0 - 1e-12), "{c:?}");
    }

    #[test]
    fn diverging_map_is_blue_white_red() {
        assert_eq!(diverging(-1.0), RGBColor(5, 48, 97));
        assert_eq!(diverging(0.0), RGBColor(247, 247, 247));
        assert_eq!(diverging(1.0), RGBColor(103, 0, 31));
        assert_eq!(diverging(7.0), diverging(1.0));
    }
}
