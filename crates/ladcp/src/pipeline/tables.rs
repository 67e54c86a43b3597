//! The CSV tables and text logs of a run: `summary.csv`, `profiles/`,
//! `logs/`, `heading.csv`, `table2.csv`, and the error fields' files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Result;
use ladcp_compass::Sinusoid;
use ladcp_shear::CastResult;

use crate::atomic::{OutputError, write_bytes_atomic};
use crate::castlog::{cast_log, decision_line};
use crate::config::Cruise;
use crate::fields::CastFields;
use crate::layout::Layout;
use crate::provenance::{self};

use super::CastOutcome;
use super::heading::{Comparisons, HeadingFit, group_of};
use super::read::CruiseInputs;

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6}")
    } else {
        String::new()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// `summary.csv` as the interchange spec fixes it, plus `status` and `error`.
pub fn summary_csv(outcomes: &[CastOutcome]) -> String {
    let mut s = String::from(
        "cast,start_time,end_time,lat,lon,max_depth_m,bottom_depth_m,n_ensembles,clock_offset_s,declination_deg,status,error\n",
    );
    for o in outcomes {
        match &o.result {
            Ok(r) => {
                let m = &r.summary;
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{},{},{},{},ok,",
                    csv_field(&o.config.id),
                    m.start_time.to_iso8601_millis(),
                    m.end_time.to_iso8601_millis(),
                    num(m.lat_deg),
                    num(m.lon_deg),
                    num(m.max_depth_m),
                    opt(m.bottom_depth_m),
                    m.n_ensembles,
                    num(m.clock_offset_s),
                    num(m.declination_deg),
                );
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "{},,,,,,,,,,failed,{}",
                    csv_field(&o.config.id),
                    csv_field(&e.to_string())
                );
            }
        }
    }
    s
}

/// One CSV field (RFC 4180): quoted when it holds a comma, a quote, a
/// line break or leading/trailing space, with quotes doubled; every text
/// round-trips through a CSV reader unchanged.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) || text.trim() != text {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// `profiles/<cast>.csv`: the final absolute profile.
pub fn profile_csv(r: &CastResult) -> String {
    let p = r.final_profile();
    let mut s = String::from("depth_m,u_m_s,v_m_s,u_err_m_s,v_err_m_s\n");
    for i in 0..p.depth_m.len() {
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            num(p.depth_m[i]),
            num(p.u_m_s[i]),
            num(p.v_m_s[i]),
            num(p.u_err_m_s[i]),
            num(p.v_err_m_s[i])
        );
    }
    s
}

/// Write `logs/inputs.log`: the cruise-wide inputs (navigation, SADCP) and
/// every recoverable defect found reading them, one `input defect:` line
/// each (the per-cast files' defects are in the cast logs).
pub fn write_inputs_log(out: &Layout, cruise: &Cruise, inputs: &CruiseInputs) -> Result<()> {
    let path = out.inputs_log();
    create_parent(&path)?;
    let mut log = format!("cruise {}\n", cruise.name);
    let shown = |p: &Option<PathBuf>| {
        p.as_ref()
            .map_or("none".into(), |p| p.display().to_string())
    };
    let _ = writeln!(log, "navigation {}", shown(&cruise.nav));
    if let Some(nav) = &inputs.nav {
        let _ = writeln!(
            log,
            "navigation: {} fixes kept, {} outside the casts' time spans not kept",
            nav.time.len(),
            nav.outside_window
        );
    }
    let _ = writeln!(log, "sadcp {}", shown(&cruise.sadcp));
    for d in &inputs.defects {
        let _ = writeln!(log, "input defect: {d}");
    }
    let _ = writeln!(log, "{} input defects", inputs.defects.len());
    Ok(write_bytes_atomic(&path, log.as_bytes())?)
}

/// Write `summary.csv`, `profiles/<cast>.csv` and `logs/<cast>.log` under
/// `out`; with a heading fit, each log says the cast's correction.
pub fn write_cast_tables(
    out: &Layout,
    cruise: &Cruise,
    outcomes: &[CastOutcome],
    fit: Option<&HeadingFit>,
) -> Result<()> {
    create_dir(&out.folder(&["profiles"])?)?;
    create_dir(&out.folder(&["logs"])?)?;
    for (k, o) in outcomes.iter().enumerate() {
        if let Ok(r) = &o.result {
            write_bytes_atomic(&out.profile_csv(&o.config.id)?, profile_csv(r).as_bytes())?;
        }
        let applied = fit.and_then(|f| f.applied.get(k)?.as_ref());
        write_bytes_atomic(
            &out.cast_log(&o.config.id)?,
            cast_log(cruise, o, applied).as_bytes(),
        )?;
    }
    write_bytes_atomic(&out.summary_csv(), summary_csv(outcomes).as_bytes())?;
    Ok(())
}

/// `heading.csv` rows, `fields/` (the cruise's NetCDF, and CSV per cast
/// when `[output] field_csv`), and the Table 2 statistics, written under `out`.
pub fn write_heading(
    out: &Layout,
    cruise: &Cruise,
    before: &[CastOutcome],
    fit: &HeadingFit,
    cmp: &Comparisons,
) -> Result<String> {
    create_dir(&out.folder(&["fields"])?)?;
    let mut csv = String::from(
        "cast,a_deg,b_deg,amplitude_deg,phase_deg,err_before_m_s,err_after_m_s,n_compared,group,model,sigma_a_deg,sigma_b_deg,flags,applied,why,fitted_a_deg,fitted_b_deg,model_a_deg,model_b_deg,model_sigma_a_deg,model_sigma_b_deg,own_a_deg,own_b_deg,own_sigma_a_deg,own_sigma_b_deg\n",
    );
    let mut heading_log = format!("heading fit, model {}\n", fit.model.name());
    let mut fields = Vec::new();
    for g in &fit.groups {
        for note in &g.notes {
            let _ = writeln!(heading_log, "{note}");
        }
    }
    for (k, o) in before.iter().enumerate() {
        let Some(app) = &fit.applied[k] else { continue };
        // `a_deg`, `b_deg` are the coefficients applied (the interchange
        // spec): zero for a correction recorded but not applied, whose
        // fitted values are in `fitted_a_deg`, `fitted_b_deg`.
        let (a_applied, b_applied) = if app.applied() {
            (app.a_deg, app.b_deg)
        } else {
            (0.0, 0.0)
        };
        let s = Sinusoid {
            a_deg: a_applied,
            b_deg: b_applied,
        };
        let (mb, ma) = cmp.casts[k];
        let j = fit.cast_index.iter().position(|&c| c == k);
        let res = j.map(|j| &fit.search[j]);
        let group = group_of(o);
        let flags: Vec<String> = app.flags.iter().map(provenance::flag_name).collect();
        // The model's fit against the SADCP, before the cast's own evidence
        // was combined with it (the fitted values where nothing was).
        let model = app.model_evidence();
        let (sa, sb) = app
            .sigma_deg
            .map_or((None, None), |(a, b)| (Some(a), Some(b)));
        let _ = writeln!(heading_log, "cast {}: {}", o.config.id, decision_line(app));
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(&o.config.id),
            num(a_applied),
            num(b_applied),
            num(s.amplitude_deg()),
            num(s.phase_deg()),
            opt(mb.map(|m| m.mean_diff_magnitude_m_s)),
            opt(ma.map(|m| m.mean_diff_magnitude_m_s)),
            ma.map_or(0, |m| m.n_compared),
            csv_field(&group),
            app.model.name(),
            opt(sa),
            opt(sb),
            flags.join(";"),
            app.applied(),
            csv_field(&app.why.to_string()),
            num(app.a_deg),
            num(app.b_deg),
            num(model.a_deg),
            num(model.b_deg),
            opt(model.sigma_deg.map(|s| s.0)),
            opt(model.sigma_deg.map(|s| s.1)),
            opt(app.own.map(|e| e.a_deg)),
            opt(app.own.map(|e| e.b_deg)),
            opt(app.own.and_then(|e| e.sigma_deg).map(|s| s.0)),
            opt(app.own.and_then(|e| e.sigma_deg).map(|s| s.1)),
        );
        if let Some(search) = res {
            fields.push(CastFields {
                id: &o.config.id,
                search,
            });
        }
    }
    crate::fields::write_netcdf(&out.fields_netcdf(&cruise.name)?, &cruise.name, &fields)?;
    if cruise.output.field_csv {
        crate::fields::write_csv(out, &fields)?;
    }
    write_bytes_atomic(&out.heading_csv(), csv.as_bytes())?;
    create_dir(&out.folder(&["logs"])?)?;
    write_bytes_atomic(&out.heading_log(), heading_log.as_bytes())?;
    // Table 2: SADCP - LADCP pooled over the compared cells, per group and all.
    let mut table = String::from(
        "group,when,n_casts,n_cells,mean_du_m_s,mean_dv_m_s,mean_magnitude_m_s,rms_du_m_s,rms_dv_m_s\n",
    );
    let mut text = String::from(
        "group      when    casts  cells  mean u   mean v   mean |d|  rms u    rms v   (m/s, SADCP - LADCP)\n",
    );
    for row in &cmp.table2 {
        let g = &row.group;
        for (when, st) in [("before", &row.before), ("after", &row.after)] {
            let _ = writeln!(
                table,
                "{},{when},{},{},{},{},{},{},{}",
                csv_field(g),
                st.n_casts,
                st.n_cells,
                num(st.mean_du_m_s),
                num(st.mean_dv_m_s),
                num(st.mean_diff_magnitude_m_s),
                num(st.rms_du_m_s),
                num(st.rms_dv_m_s)
            );
            let _ = writeln!(
                text,
                "{:<10} {:<7} {:>5} {:>6} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.4}",
                g,
                when,
                st.n_casts,
                st.n_cells,
                st.mean_du_m_s,
                st.mean_dv_m_s,
                st.mean_diff_magnitude_m_s,
                st.rms_du_m_s,
                st.rms_dv_m_s
            );
        }
    }
    write_bytes_atomic(&out.table2_csv(), table.as_bytes())?;
    Ok(text)
}

/// Creates a product folder, naming it when that fails.
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

fn create_parent(path: &Path) -> Result<(), OutputError> {
    path.parent().map_or(Ok(()), create_dir)
}
