//! A cast's log in words: its processing steps, the heading decision, the
//! parameters it was processed with and its warnings (`logs/<cast>.log`).

use std::fmt::Write as _;

use crate::config::{CastConfig, Cruise};
use crate::pipeline::{Applied, CastOutcome, shear_config};
use crate::provenance;

/// The parameters a cast was processed with, as TOML sections.
pub(crate) fn cast_parameters(cruise: &Cruise, cast: &CastConfig) -> String {
    #[derive(serde::Serialize)]
    struct Params<'a> {
        processing: &'a ladcp_shear::ProcessingConfig,
        editing: &'a ladcp_shear::EditConfig,
        inversion: &'a ladcp_shear::InversionConfig,
        lag: crate::config::LagSettings,
    }
    let cfg = shear_config(cruise, cast);
    toml::to_string(&Params {
        processing: &cfg.processing,
        editing: &cfg.editing,
        inversion: &cfg.inversion,
        lag: (&cfg.lag).into(),
    })
    .unwrap_or_else(|e| format!("# parameters could not be written: {e}\n"))
}

/// The heading decision of a cast in words (`heading: ...` in its log).
pub(crate) fn decision_line(app: &Applied) -> String {
    let sigma = |s: Option<(f64, f64)>| {
        s.map_or(String::new(), |(a, b)| format!(" (1-sigma {a:.2}, {b:.2})"))
    };
    let evidence = match (&app.model_fit, &app.own) {
        (Some(m), Some(o)) => format!(
            "; from the SADCP A {:.2}, B {:.2}{}, from the cast's own pings A {:.2}, B {:.2}{}",
            m.a_deg,
            m.b_deg,
            sigma(m.sigma_deg),
            o.a_deg,
            o.b_deg,
            sigma(o.sigma_deg)
        ),
        (None, Some(o)) => format!(
            "; the cast's own pings alone (not combined) A {:.2}, B {:.2}{}",
            o.a_deg,
            o.b_deg,
            sigma(o.sigma_deg)
        ),
        _ => String::new(),
    };
    format!(
        "heading: {} correction A {:.2}, B {:.2} degrees{} {} ({}){evidence}",
        app.model,
        app.a_deg,
        app.b_deg,
        sigma(app.sigma_deg),
        if app.applied() {
            "applied"
        } else {
            "recorded, not applied"
        },
        app.why
    )
}

/// A cast's warnings in words: input defects, input coverage, processing
/// warnings and the heading fit's flags.
pub fn cast_warnings(o: &CastOutcome, applied: Option<&Applied>) -> Vec<String> {
    let mut w: Vec<String> = o
        .defects
        .iter()
        .map(|d| format!("input defect: {d}"))
        .collect();
    w.extend(o.sources.warnings.iter().cloned());
    if let Ok(r) = &o.result {
        w.extend(
            r.log
                .iter()
                .filter_map(|e| e.warning())
                .map(|w| w.to_string()),
        );
    }
    if let Some(app) = applied {
        for f in &app.flags {
            let name = provenance::flag_name(f);
            w.push(format!(
                "heading fit flag {name}: {}",
                provenance::flag_words(&name)
            ));
        }
    }
    let mut seen = std::collections::HashSet::new();
    w.retain(|l| seen.insert(l.clone()));
    w
}

/// A cast's log: its processing steps, once each and in words, the
/// heading decision, the parameters, and the warnings at the end.
pub(crate) fn cast_log(cruise: &Cruise, o: &CastOutcome, applied: Option<&Applied>) -> String {
    let mut s = format!("cast {}\n", o.config.id);
    match &o.result {
        Ok(r) => {
            let mut seen = std::collections::HashSet::new();
            // The warnings are listed at the end.
            for line in r.log.iter().filter(|e| e.warning().is_none()) {
                let line = line.to_string();
                if seen.insert(line.clone()) {
                    let _ = writeln!(s, "{line}");
                }
            }
        }
        Err(e) => {
            let _ = writeln!(s, "FAILED: {e}");
        }
    }
    if let Some(app) = applied {
        let _ = writeln!(s, "{}", decision_line(app));
    }
    let _ = write!(
        s,
        "\n# parameters used\n{}",
        cast_parameters(cruise, &o.config)
    );
    let warnings = cast_warnings(o, applied);
    let _ = writeln!(s, "\n# warnings ({})", warnings.len());
    if warnings.is_empty() {
        let _ = writeln!(s, "none");
    }
    for w in &warnings {
        let _ = writeln!(s, "- {w}");
    }
    s
}
