//! `ladcp config`: the complete configuration with every default, documented.

/// The documented template: every key of `cruise.toml` at its default.
pub const TEMPLATE: &str = include_str!("../cruise-template.toml");

/// Print the template.
pub fn run() {
    print!("{TEMPLATE}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Cruise, HeadingConfig, OutputConfig};

    /// The template stays true: with its one cast's file present it parses,
    /// and every section equals the code's defaults.
    #[test]
    fn template_is_the_defaults() {
        let dir = crate::api::TempDir::new().unwrap();
        std::fs::create_dir_all(dir.join("raw")).unwrap();
        std::fs::write(dir.join("raw/001_01m.000"), b"x").unwrap();
        let c = Cruise::parse(&dir.join("cruise.toml"), TEMPLATE).unwrap();
        assert_eq!(c.shear.processing, Default::default());
        assert_eq!(c.shear.editing, Default::default());
        assert_eq!(c.shear.inversion, Default::default());
        assert_eq!(c.heading, HeadingConfig::default());
        assert_eq!(c.output, OutputConfig::default());
        assert_eq!(c.shear.lag, Default::default());
        assert_eq!(c.checks, Default::default());
        // Every commented-out optional key, uncommented, is a known key.
        let uncommented: String = TEMPLATE
            .lines()
            .map(|l| match l.strip_prefix("# ") {
                Some(rest) if rest.contains(" = ") && !rest.starts_with('[') => rest.to_string(),
                _ => l.to_string(),
            })
            .map(|l| l + "\n")
            .collect();
        std::fs::create_dir_all(dir.join("nav")).unwrap();
        std::fs::create_dir_all(dir.join("sadcp")).unwrap();
        std::fs::create_dir_all(dir.join("ctd")).unwrap();
        for f in [
            "raw/001_01s.000",
            "nav/nav.csv",
            "sadcp/os75nb.nc",
            "ctd/001.cnv",
        ] {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        let with_nav = uncommented
            .replace("# [nav]", "[nav]")
            .replace("# [sadcp]", "[sadcp]");
        let c = Cruise::parse(&dir.join("cruise.toml"), &with_nav).unwrap();
        assert_eq!(c.casts[0].group.as_deref(), Some("compass-1"));
        assert_eq!(c.shear.processing.clock_offset_s, Some(0.0));

        // Every key of the configuration is in the template: the keys of
        // the effective configuration (every section the code reads,
        // serialised from its structs, with the template's optional keys
        // filled in) are the template's keys, commented-out ones included.
        // A field added to a configuration struct without its line in the
        // template fails here (an optional field as soon as it is set).
        let template_keys = keys(&toml::from_str(&with_nav).unwrap());
        let effective = c.effective_toml();
        let effective_keys = keys(&toml::from_str(&effective).unwrap());
        let missing: Vec<&String> = effective_keys.difference(&template_keys).collect();
        assert!(missing.is_empty(), "not in the template: {missing:?}");
        let unknown: Vec<&String> = template_keys.difference(&effective_keys).collect();
        assert!(unknown.is_empty(), "in the template only: {unknown:?}");
        let defaults = Cruise::parse(&dir.join("cruise.toml"), TEMPLATE).unwrap();
        let default_keys = keys(&toml::from_str(&defaults.effective_toml()).unwrap());
        let missing: Vec<&String> = default_keys.difference(&template_keys).collect();
        assert!(
            missing.is_empty(),
            "defaults not in the template: {missing:?}"
        );
    }

    /// Dotted keys of a TOML document (`editing.max_tilt_deg`; arrays of
    /// tables by their name, `cast.id`).
    fn keys(t: &toml::Table) -> std::collections::BTreeSet<String> {
        fn walk(prefix: &str, v: &toml::Value, out: &mut std::collections::BTreeSet<String>) {
            match v {
                toml::Value::Table(t) => {
                    for (k, v) in t {
                        walk(&format!("{prefix}{k}."), v, out);
                    }
                }
                toml::Value::Array(a) if a.iter().all(|x| x.is_table()) && !a.is_empty() => {
                    for x in a {
                        walk(prefix, x, out);
                    }
                }
                _ => {
                    out.insert(prefix.trim_end_matches('.').to_string());
                }
            }
        }
        let mut out = std::collections::BTreeSet::new();
        walk("", &toml::Value::Table(t.clone()), &mut out);
        out
    }
}
