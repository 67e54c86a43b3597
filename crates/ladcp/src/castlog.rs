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
    format!(
        "heading: {} correction A {:.2}, B {:.2} degrees{} {} ({})",
        app.model,
        app.a_deg,
        app.b_deg,
        app.sigma_deg
            .map_or(String::new(), |(a, b)| format!(" (1-sigma {a:.2}, {b:.2})")),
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
                .filter_map(|l| l.strip_prefix("WARNING: "))
                .map(str::to_string),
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
            // The shear crate's own editing and inversion lines are
            // replaced by the fuller ones in words below.
            for line in r.log.iter().filter(|l| {
                !l.starts_with("editing: ")
                    && !l.starts_with("inversion: ")
                    && !l.starts_with("WARNING: ")
            }) {
                if seen.insert(line.as_str()) {
                    let _ = writeln!(s, "{line}");
                }
            }
            let _ = writeln!(
                s,
                "editing: {}",
                provenance::edit_counts(&r.profiles.mask.counts)
            );
            let _ = writeln!(
                s,
                "inversion: {}",
                provenance::inversion_words(&r.profiles.inversion.diagnostics)
            );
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
