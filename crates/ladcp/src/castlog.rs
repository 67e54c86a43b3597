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
        (_, None) => app.own_missing.as_ref().map_or(String::new(), |why| {
            format!("; no evidence from the cast's own pings ({why})")
        }),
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

/// The note of the first cast after a break in its group's package field
/// (its log and its product's notes).
pub(crate) fn break_note(t: &ladcp_gridopt::BreakTest) -> String {
    format!("heading fit: just before this cast, {}", t.describe())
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
        if let Some(t) = &app.break_before {
            w.push(break_note(t));
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use ladcp_gridopt::{Evidence, Model, Why};

    fn applied(own: Option<Evidence>, own_missing: Option<&str>) -> Applied {
        Applied {
            id: "001".into(),
            group: "g".into(),
            model: Model::Sinusoid,
            a_deg: 3.0,
            b_deg: -1.0,
            planar: None,
            sigma_deg: Some((0.5, 0.4)),
            flags: Vec::new(),
            why: Why::Supported,
            model_fit: None,
            own,
            own_missing: own_missing.map(str::to_string),
            break_before: None,
        }
    }

    /// A cast whose own fit was tried and gave nothing says why in its
    /// log; one whose fit was not tried says nothing of it, and one with
    /// its own evidence gives that, not a reason.
    #[test]
    fn the_log_says_why_a_cast_has_no_own_evidence() {
        let why = "the inversion's misfit has no curvature in the heading correction";
        let line = decision_line(&applied(None, Some(why)));
        assert!(
            line.ends_with(&format!("; no evidence from the cast's own pings ({why})")),
            "{line}"
        );
        assert!(!decision_line(&applied(None, None)).contains("own pings"));
        let own = Evidence {
            a_deg: 2.5,
            b_deg: -0.5,
            sigma_deg: Some((1.0, 1.0)),
        };
        let line = decision_line(&applied(Some(own), None));
        assert!(
            line.contains("the cast's own pings alone (not combined) A 2.50, B -0.50"),
            "{line}"
        );
    }
}
