//! From the processing crates' results to the plain product model.

use ladcp_compass::{GeoPoint, Sinusoid, dip_pole_distance_km};
use ladcp_sadcp::{CastSadcp, Metrics};
use ladcp_shear::CastResult;

use crate::config::Cruise;
use crate::pipeline::{Applied, CastOutcome, Comparisons, HeadingFit, group_of};
use crate::products::{
    AttitudeSeries, CastProduct, CruiseProduct, DiffStats, ErrorField, HeadingRecord,
    HeadingResult, InputFile, Profiles, Provenance, SadcpComparison, SadcpWindow, Table2Row, Track,
    VelocityProfile,
};
use crate::provenance::{self, Sources};

fn profile(p: &ladcp_shear::Profile) -> VelocityProfile {
    VelocityProfile {
        depth_m: p.depth_m.clone(),
        u_m_s: p.u_m_s.clone(),
        v_m_s: p.v_m_s.clone(),
        u_err_m_s: p.u_err_m_s.clone(),
        v_err_m_s: p.v_err_m_s.clone(),
        n_samples: p
            .n_samples
            .iter()
            .map(|&n| u32::try_from(n).unwrap_or(u32::MAX))
            .collect(),
    }
}

fn window(w: &ladcp_sadcp::SadcpWindow) -> SadcpWindow {
    SadcpWindow {
        start: w.from,
        end: w.to,
        depth_m: w.cells.iter().map(|c| c.depth_m).collect(),
        u_m_s: w.cells.iter().map(|c| c.u_m_s).collect(),
        v_m_s: w.cells.iter().map(|c| c.v_m_s).collect(),
        u_std_m_s: w.cells.iter().map(|c| c.u_std_m_s).collect(),
        v_std_m_s: w.cells.iter().map(|c| c.v_std_m_s).collect(),
        n: w.cells.iter().map(|c| c.n as u32).collect(),
    }
}

/// SADCP - LADCP, as everywhere in the products.
fn comparison(m: Metrics) -> SadcpComparison {
    SadcpComparison {
        du_m_s: m.mean_du_m_s,
        dv_m_s: m.mean_dv_m_s,
        err_m_s: m.mean_diff_magnitude_m_s,
        n_compared: m.n_compared as u32,
    }
}

/// The package track relative to the ship: the integral of the inversion's
/// package velocity, minus a ship moving uniformly over the cast's
/// displacement (the ship's own track between fixes is not resolved).
fn track(r: &CastResult) -> Track {
    let cast = &r.cast;
    let pkg = &r.profiles.inversion.package;
    let (t0, t1) = match (cast.ensembles.first(), cast.ensembles.last()) {
        (Some(a), Some(b)) => (a.time, b.time),
        _ => return Track::default(),
    };
    let span = (t1 - t0).max(1.0);
    let (se, sn) = cast
        .ship_displacement
        .map_or((f64::NAN, f64::NAN), |d| (d.east_m, d.north_m));
    let mut out = Track::default();
    let (mut x, mut y) = (0.0, 0.0);
    let mut last = t0;
    for ((&i, &u), &v) in pkg.ensemble.iter().zip(&pkg.u_m_s).zip(&pkg.v_m_s) {
        let Some(e) = cast.ensembles.get(i) else {
            continue;
        };
        let dt = e.time - last;
        last = e.time;
        x += u * dt;
        y += v * dt;
        let f = (e.time - t0) / span;
        out.time.push(e.time);
        out.x_east_m.push(x - f * se);
        out.y_north_m.push(y - f * sn);
    }
    out
}

fn attitude(r: &CastResult) -> AttitudeSeries {
    let mut a = AttitudeSeries::default();
    for e in &r.cast.ensembles {
        if let Some(h) = &e.down {
            a.time.push(e.time);
            a.heading_deg.push(h.heading_deg);
            a.pitch_deg.push(h.pitch_deg);
            a.roll_deg.push(h.roll_deg);
        }
    }
    a
}

/// The provenance of one processed cast: its files and instruments
/// (`sources`), the configuration it was processed with, the clock offset,
/// declination and editing.
fn cast_provenance(
    cruise: &Cruise,
    r: &CastResult,
    sources: &Sources,
    shared: &[InputFile],
) -> Provenance {
    let (method, correlation) = provenance::clock_words(r);
    let cfg = &cruise.shear;
    let configured_declination = cfg.processing.declination_deg.is_some();
    let mut inputs = sources.inputs.clone();
    inputs.extend_from_slice(shared);
    Provenance {
        inputs,
        configuration_toml: cruise.effective_toml(),
        clock_offset_s: r.clock.offset_s,
        clock_offset_method: method,
        clock_offset_correlation: correlation,
        declination_model: if configured_declination {
            "configured in cruise.toml".into()
        } else {
            "IGRF-14 at the cast's position and start time".into()
        },
        instruments: sources.instruments.clone(),
        editing_settings: toml::to_string(&cfg.editing).unwrap_or_default(),
        editing_counts: r.profiles.mask.counts.to_string(),
        sadcp_constraint: match (
            cruise.sadcp_constraint_sigma_m_s,
            r.profiles.inversion.diagnostics.n_reference_rows,
        ) {
            (Some(s), n) if n > 0 => format!(
                "final profile constrained by {n} SADCP reference rows (the SADCP averaged over the cast, {s} m/s per component); the heading fit used the unconstrained profile"
            ),
            (Some(s), _) => format!(
                "configured ({s} m/s per component), but no SADCP cell constrained this cast"
            ),
            (None, _) => "none".into(),
        },
        heading: None,
    }
}

/// The cruise-wide input files (navigation, SADCP) with their checksums;
/// a file that cannot be read again is left out.
pub fn cruise_inputs(cruise: &Cruise) -> Vec<InputFile> {
    [("nav", &cruise.nav), ("sadcp", &cruise.sadcp)]
        .into_iter()
        .filter_map(|(role, p)| provenance::input_file(role, p.as_ref()?).ok())
        .collect()
}

/// The product of one processed cast.
pub fn cast_product(
    cruise: &Cruise,
    r: &CastResult,
    sadcp: Option<&CastSadcp>,
    sources: &Sources,
    shared: &[InputFile],
) -> CastProduct {
    let s = &r.summary;
    let mut notes: Vec<String> = r
        .log
        .iter()
        .filter(|e| e.warning().is_some())
        .map(ToString::to_string)
        .collect();
    if let Some(w) = sadcp.and_then(|w| w.position_warning.as_ref()) {
        notes.push(format!(
            "SADCP positions up to {:.1} km from the cast",
            w.distance_km
        ));
    }
    let inv = &r.profiles.inversion;
    CastProduct {
        cruise: cruise.name.clone(),
        id: String::new(),
        lat_deg: s.lat_deg,
        lon_deg: s.lon_deg,
        start: s.start_time,
        end: s.end_time,
        max_depth_m: s.max_depth_m,
        bottom_depth_m: s.bottom_depth_m.unwrap_or(f64::NAN),
        declination_deg: s.declination_deg,
        notes,
        profiles: Profiles {
            combined: Some(profile(&inv.combined)),
            down: Some(profile(&inv.down)),
            up: Some(profile(&inv.up)),
            shear: Some(profile(&r.profiles.shear)),
            bottom_track: r.bottom_track_profile.as_ref().map(profile),
        },
        sadcp_start: sadcp.map(|w| window(&w.start)),
        sadcp_end: sadcp.map(|w| window(&w.end)),
        track: track(r),
        attitude: attitude(r),
        error_field: None,
        before: None,
        after: None,
        diagnostics: diagnostics(r),
        provenance: cast_provenance(cruise, r, sources, shared),
        warnings: sources.warnings.clone(),
    }
}

/// The residual of each constraint and the barotropic velocity from each
/// reference, named with their units; absent quantities are left out.
fn diagnostics(r: &CastResult) -> Vec<(String, f64)> {
    let d = &r.profiles.inversion.diagnostics;
    let b = &r.barotropic;
    let mut out = Vec::new();
    let mut pair = |name: &str, units: (&str, &str), p: Option<(f64, f64)>| {
        if let Some((x, y)) = p {
            out.push((format!("{name}_{}", units.0), x));
            out.push((format!("{name}_{}", units.1), y));
        }
    };
    const UV: (&str, &str) = ("u_m_s", "v_m_s");
    pair("barotropic_final", UV, Some(b.final_m_s));
    pair("barotropic_navigation_only", UV, b.navigation_only_m_s);
    pair("barotropic_bottom_track_only", UV, b.bottom_track_only_m_s);
    pair(
        "navigation_displacement_residual",
        ("east_m", "north_m"),
        d.barotropic_residual_m,
    );
    pair(
        "bottom_track_residual_mean",
        UV,
        d.bottom_track_residual_mean_m_s,
    );
    pair("down_minus_up_mean", UV, d.down_up_mean_m_s);
    // The heads' mean heading difference (their mounting) and whether the
    // uplooker went on the downlooker's compass (docs/heading.md, "Two
    // heads, one compass").
    let mounting = r.mounting();
    let singles = [
        (
            "bottom_track_residual_rms_m_s",
            d.bottom_track_residual_rms_m_s,
        ),
        ("smoothness_residual_rms_m_s", d.smoothness_residual_rms_m_s),
        ("down_minus_up_rms_m_s", d.down_up_rms_m_s),
        ("bin_residual_rms_m_s", Some(d.bin_residual_rms_m_s)),
        (
            "up_down_compass_offset_deg",
            r.up_down_offset.map(|o| o.offset_deg),
        ),
        (
            "up_down_compass_offset_sigma_deg",
            r.up_down_offset.map(|o| o.sigma_deg),
        ),
        (
            "up_down_compass_offset_removed",
            r.up_down_offset.map(|o| if o.removed { 1.0 } else { 0.0 }),
        ),
        ("up_down_heading_difference_deg", mounting.map(|m| m.0)),
        (
            "uplooker_on_downlooker_compass",
            mounting.map(|m| if m.1 { 1.0 } else { 0.0 }),
        ),
    ];
    out.extend(
        singles
            .into_iter()
            .filter_map(|(k, v)| v.map(|v| (k.to_string(), v))),
    );
    out
}

fn stats(st: ladcp_sadcp::CruiseStats) -> DiffStats {
    DiffStats {
        mean_du_m_s: st.mean_du_m_s,
        mean_dv_m_s: st.mean_dv_m_s,
        mean_magnitude_m_s: st.mean_diff_magnitude_m_s,
        rms_du_m_s: st.rms_du_m_s,
        rms_dv_m_s: st.rms_dv_m_s,
        n: st.n_casts as u32,
    }
}

/// The cruise product: casts processed without correction (`before`) and,
/// when a heading fit ran, reprocessed with it (`after`, with the fit and
/// its [`Comparisons`]).
pub fn cruise_product(
    cruise: &Cruise,
    before: &[CastOutcome],
    after: Option<(&[CastOutcome], &HeadingFit, &Comparisons)>,
) -> CruiseProduct {
    let mut casts = Vec::new();
    let mut heading = Vec::new();
    let shared = cruise_inputs(cruise);
    for (k, o) in before.iter().enumerate() {
        let Ok(r0) = &o.result else { continue };
        let sadcp = after.and_then(|(_, f, _)| f.windows[k].as_ref().ok());
        let final_result = after
            .and_then(|(a, _, _)| a[k].result.as_ref().ok())
            .unwrap_or(r0);
        let sources = after.map_or(&o.sources, |(a, _, _)| &a[k].sources);
        let mut p = cast_product(cruise, final_result, sadcp, sources, &shared);
        p.id = o.config.id.clone();
        if let Some((_, fit, cmp)) = after {
            let (mb, ma) = cmp.casts[k];
            p.before = mb.map(comparison);
            p.after = ma.map(comparison);
            let j = fit.cast_index.iter().position(|&c| c == k);
            let res = j.map(|j| &fit.search[j]);
            let applied: Option<&Applied> = fit.applied[k].as_ref();
            if let (Some(res), Some((raw, sm))) = (
                res,
                res.and_then(|r| r.raw.as_ref().zip(r.smoothed.as_ref())),
            ) {
                let (sa, sb) = applied
                    .map_or(res.sigma_deg, |a| a.sigma_deg)
                    .unwrap_or((f64::NAN, f64::NAN));
                p.error_field = Some(ErrorField {
                    a_deg: raw.axis_deg.clone(),
                    b_deg: raw.axis_deg.clone(),
                    raw_m_s: raw.values.clone(),
                    smoothed_m_s: sm.values.clone(),
                    chosen_a_deg: applied.map_or(res.a_deg, |a| a.a_deg),
                    chosen_b_deg: applied.map_or(res.b_deg, |a| a.b_deg),
                    a_err_deg: sa,
                    b_err_deg: sb,
                });
            }
            if let Some(app) = applied {
                if let Some(t) = &app.break_before {
                    p.notes.push(crate::castlog::break_note(t));
                }
                let s = Sinusoid {
                    a_deg: app.a_deg,
                    b_deg: app.b_deg,
                };
                let group = group_of(o);
                let dip = dip_pole_distance_km(
                    GeoPoint {
                        lat_deg: r0.summary.lat_deg,
                        lon_deg: r0.summary.lon_deg,
                    },
                    r0.summary.start_time.decimal_year(),
                )
                .unwrap_or(f64::NAN);
                let flags: Vec<String> = app.flags.iter().map(provenance::flag_name).collect();
                let (sa, sb) = app.sigma_deg.unwrap_or((f64::NAN, f64::NAN));
                p.provenance.heading = Some(HeadingRecord {
                    model: app.model.to_string(),
                    a_deg: app.a_deg,
                    b_deg: app.b_deg,
                    sigma_a_deg: sa,
                    sigma_b_deg: sb,
                    flags: flags.clone(),
                    applied: app.applied(),
                    why: app.why.to_string(),
                });
                for f in &flags {
                    p.warnings.push(format!(
                        "heading fit flag {f}: {}",
                        provenance::flag_words(f)
                    ));
                }
                heading.push(HeadingResult {
                    cast: o.config.id.clone(),
                    group,
                    a_deg: app.a_deg,
                    b_deg: app.b_deg,
                    amplitude_deg: s.amplitude_deg(),
                    phase_deg: s.phase_deg(),
                    before: mb.map_or(SadcpComparison::NONE, comparison),
                    after: ma.map_or(SadcpComparison::NONE, comparison),
                    dip_pole_distance_km: dip,
                    flags,
                    decision: format!(
                        "{} {} ({})",
                        app.model,
                        if app.applied() {
                            "applied"
                        } else {
                            "not applied"
                        },
                        app.why
                    ),
                });
            }
        }
        casts.push(p);
    }
    let table2 = after
        .map(|(_, _, cmp)| {
            cmp.table2
                .iter()
                .map(|r| Table2Row {
                    group: r.group.clone(),
                    before: stats(r.before),
                    after: stats(r.after),
                })
                .collect()
        })
        .unwrap_or_default();
    CruiseProduct {
        name: cruise.name.clone(),
        casts,
        heading,
        table2,
        provenance: Provenance {
            inputs: shared,
            configuration_toml: cruise.effective_toml(),
            ..Provenance::default()
        },
    }
}
