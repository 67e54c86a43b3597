//! The crate-layering invariants of `ARCHITECTURE.md`, checked against `cargo metadata`.

use anyhow::{Context, Result, bail};
use serde_json::Value;

/// Which workspace crates each workspace crate may depend on (normal and
/// build dependencies). Dev-dependencies are free, so tests may use `ladcp-sim`.
pub const ALLOWED: &[(&str, &[&str])] = &[
    ("ladcp-units", &[]),
    ("ladcp-rdi", &[]),
    ("ladcp-compass", &["ladcp-units"]),
    ("ladcp-io", &["ladcp-units"]),
    ("ladcp-sadcp", &["ladcp-units", "ladcp-io"]),
    (
        "ladcp-shear",
        &["ladcp-units", "ladcp-rdi", "ladcp-compass", "ladcp-io"],
    ),
    (
        "ladcp-gridopt",
        &["ladcp-units", "ladcp-compass", "ladcp-shear", "ladcp-sadcp"],
    ),
    (
        "ladcp-sim",
        &["ladcp-units", "ladcp-rdi", "ladcp-compass", "ladcp-sadcp"],
    ),
    (
        "ladcp",
        &[
            "ladcp-units",
            "ladcp-rdi",
            "ladcp-compass",
            "ladcp-io",
            "ladcp-shear",
            "ladcp-sadcp",
            "ladcp-gridopt",
        ],
    ),
    (
        "xtask",
        &[
            "ladcp-units",
            "ladcp-rdi",
            "ladcp-compass",
            "ladcp-io",
            "ladcp-shear",
            "ladcp-sadcp",
            "ladcp-gridopt",
            "ladcp-sim",
            "ladcp",
        ],
    ),
];

/// Crates that may parse a command line (depend on `clap`).
pub const CLI_CRATES: &[&str] = &["ladcp", "xtask"];

/// Every breach of the layering rules in a `cargo metadata` document.
pub fn violations(metadata: &Value) -> Result<Vec<String>> {
    let packages = metadata["packages"]
        .as_array()
        .context("cargo metadata has no packages")?;
    let members: Vec<&str> = metadata["workspace_members"]
        .as_array()
        .context("cargo metadata has no workspace_members")?
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let mut out = Vec::new();
    for p in packages {
        let id = p["id"].as_str().unwrap_or_default();
        if !members.contains(&id) {
            continue;
        }
        let name = p["name"].as_str().unwrap_or_default();
        let Some((_, allowed)) = ALLOWED.iter().find(|(n, _)| *n == name) else {
            out.push(format!(
                "workspace crate `{name}` is not in the layering table (xtask/src/layering.rs)"
            ));
            continue;
        };
        for dep in p["dependencies"].as_array().into_iter().flatten() {
            let dep_name = dep["name"].as_str().unwrap_or_default();
            let kind = dep["kind"].as_str().unwrap_or("normal");
            if kind == "dev" {
                continue;
            }
            let is_workspace = ALLOWED.iter().any(|(n, _)| *n == dep_name);
            if is_workspace && !allowed.contains(&dep_name) {
                out.push(format!("`{name}` must not depend on `{dep_name}`"));
            }
            if dep_name == "clap" && !CLI_CRATES.contains(&name) {
                out.push(format!(
                    "`{name}` depends on `clap`: only {CLI_CRATES:?} parse command lines"
                ));
            }
        }
    }
    Ok(out)
}

/// Run `cargo metadata` on this workspace.
pub fn workspace_metadata() -> Result<Value> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .context("running cargo metadata")?;
    if !out.status.success() {
        bail!(
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    serde_json::from_slice(&out.stdout).context("parsing cargo metadata")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workspace_obeys_layering() {
        let meta = workspace_metadata().unwrap();
        let v = violations(&meta).unwrap();
        assert!(v.is_empty(), "layering violations:\n{}", v.join("\n"));
        // Every crate of the table is a member: a renamed crate cannot
        // silently escape the check.
        let names: Vec<&str> = meta["packages"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|p| p["name"].as_str())
            .collect();
        for (n, _) in ALLOWED {
            assert!(names.contains(n), "{n} missing from the workspace");
        }
    }

    #[test]
    fn rdi_depending_on_shear_is_caught() {
        let mut meta = workspace_metadata().unwrap();
        let rdi = meta["packages"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .find(|p| p["name"] == "ladcp-rdi")
            .unwrap();
        rdi["dependencies"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"name": "ladcp-shear", "kind": null}));
        let v = violations(&meta).unwrap();
        assert_eq!(v, vec!["`ladcp-rdi` must not depend on `ladcp-shear`"]);
    }

    #[test]
    fn clap_outside_the_driver_is_caught() {
        let mut meta = workspace_metadata().unwrap();
        let sim = meta["packages"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .find(|p| p["name"] == "ladcp-sim")
            .unwrap();
        sim["dependencies"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"name": "clap", "kind": null}));
        assert_eq!(violations(&meta).unwrap().len(), 1);
    }
}
