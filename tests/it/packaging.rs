//! The crates as packages a user depends on (issue 33): one version across the workspace and
//! every requirement on it, a front page and registry metadata on each published crate, and the
//! dependency tree of `flexarm-dynamics` without default features equal to the list its README
//! gives.

use std::fs;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// `key = "value"` of the first line in `section` (a `[table]` header) whose key is `key`.
fn field(manifest: &str, section: &str, key: &str) -> Option<String> {
    let mut inside = false;
    for line in manifest.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            inside = l == section;
            continue;
        }
        if inside && let Some(rest) = l.strip_prefix(key) {
            let rest = rest.trim_start();
            if let Some(v) = rest.strip_prefix('=') {
                return Some(v.trim().trim_matches('"').to_string());
            }
        }
    }
    None
}

/// Every requirement on a local crate written in a manifest: `(crate, version requirement)` of
/// each `flexarm-x = { ... version = "V" ... }` line, in any table.
fn local_requirements(manifest: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for line in manifest.lines() {
        let l = line.trim();
        let Some((name, spec)) = l.split_once('=') else { continue };
        let name = name.trim();
        if !name.starts_with("flexarm-") || !spec.contains("version") {
            continue;
        }
        let after = &spec[spec.find("version").unwrap() + "version".len()..];
        let value = after.trim_start().trim_start_matches('=').trim_start();
        if let Some(v) = value.strip_prefix('"').and_then(|v| v.split('"').next()) {
            out.push((name.to_string(), v.to_string()));
        }
    }
    out
}

/// The workspace's manifests: the root's and each member's, by package name.
fn manifests() -> (String, Vec<(String, PathBuf, String)>) {
    let root_manifest = fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let members = field(&root_manifest, "[workspace]", "members").unwrap();
    let mut out = Vec::new();
    for dir in members.trim_matches(['[', ']']).split(',') {
        let dir = root().join(dir.trim().trim_matches('"'));
        let text = fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let name = field(&text, "[package]", "name").unwrap();
        out.push((name, dir, text));
    }
    (root_manifest, out)
}

/// A package's version: its own, or the workspace's where it inherits it.
fn version_of(manifest: &str, workspace_version: &str) -> String {
    match field(manifest, "[package]", "version") {
        Some(v) => v,
        None => {
            assert!(manifest.contains("version.workspace = true"), "a package without a version");
            workspace_version.to_string()
        }
    }
}

/// Whether a requirement `req` (Cargo's default caret form, `"0.1.0"` or `"=0.1.0"`) admits `version`.
fn admits(req: &str, version: &str) -> bool {
    let parse = |s: &str| -> Vec<u64> { s.split('.').map(|p| p.parse().unwrap()).collect() };
    if let Some(exact) = req.strip_prefix('=') {
        return exact == version;
    }
    let (r, v) = (parse(req.trim_start_matches('^')), parse(version));
    // Caret: the same left-most non-zero component, and not below the requirement.
    let lead = r.iter().position(|&x| x != 0).unwrap_or(r.len() - 1);
    r[..=lead] == v[..=lead] && v >= r
}

#[test]
fn each_requirement_on_a_local_crate_admits_its_version() {
    let (root_manifest, members) = manifests();
    let workspace_version = field(&root_manifest, "[workspace.package]", "version").unwrap();
    let versions: Vec<(String, String)> =
        members.iter().map(|(name, _, text)| (name.clone(), version_of(text, &workspace_version))).collect();
    let mut checked = 0;
    for (source, text) in std::iter::once(("Cargo.toml".to_string(), &root_manifest))
        .chain(members.iter().map(|(name, _, text)| (format!("{name}'s Cargo.toml"), text)))
    {
        for (dep, req) in local_requirements(text) {
            let version = &versions.iter().find(|(n, _)| *n == dep).unwrap_or_else(|| panic!("{dep}: not a member")).1;
            assert!(admits(&req, version), "{source}: requires {dep} {req}, but {dep} is at {version}");
            checked += 1;
        }
    }
    // Every library crate is required through the workspace table: one line each, all checked.
    assert!(checked >= 9, "only {checked} requirements found");
    // The check can fail: a requirement the version does not meet is caught.
    assert_eq!(
        local_requirements(r#"flexarm-sim = { path = "x", version = "0.2.0" }"#),
        [("flexarm-sim".into(), "0.2.0".into())]
    );
    assert!(!admits("0.2.0", "0.1.0") && !admits("0.1.1", "0.1.0") && !admits("1.0.0", "2.0.0"));
    assert!(admits("0.1.0", "0.1.3") && admits("=0.1.0", "0.1.0") && admits("1.2.0", "1.9.0"));
}

/// The members a user depends on: every one not marked `publish = false`.
fn published() -> Vec<(String, PathBuf, String)> {
    manifests()
        .1
        .into_iter()
        .filter(|(_, _, text)| field(text, "[package]", "publish").as_deref() != Some("false"))
        .collect()
}

#[test]
fn each_published_crate_has_registry_metadata_and_its_readme_as_front_page() {
    let crates = published();
    let names: Vec<&str> = crates.iter().map(|(n, _, _)| n.as_str()).collect();
    for must in [
        "flexarm-numeric",
        "flexarm-opcount",
        "flexarm-estimation",
        "flexarm-model",
        "flexarm-dynamics",
        "flexarm-timescale",
        "flexarm-control",
        "flexarm-sim",
        "flexarm-report",
        "flexarm-cli",
    ] {
        assert!(names.contains(&must), "{must} is published (not `publish = false`): {names:?}");
    }
    for (name, dir, text) in &crates {
        for key in ["description", "readme", "documentation", "keywords", "categories", "include"] {
            assert!(field(text, "[package]", key).is_some(), "{name}: no `{key}` in [package]");
        }
        for key in ["license", "rust-version", "edition"] {
            assert!(text.contains(&format!("{key}.workspace = true")), "{name}: `{key}` not from the workspace");
        }
        let readme = fs::read_to_string(dir.join("README.md")).unwrap_or_else(|_| panic!("{name}: no README.md"));
        assert!(readme.starts_with(&format!("# {name}\n")), "{name}: README's title is the crate's name");
        assert!(readme.contains("**Layer**"), "{name}: README says where the crate sits in the layers");
        assert!(readme.contains("## Example"), "{name}: README has an example");
        let entry = if dir.join("src/lib.rs").exists() { dir.join("src/lib.rs") } else { dir.join("src/main.rs") };
        let source = fs::read_to_string(&entry).unwrap();
        assert!(
            source.starts_with("#![doc = include_str!(\"../README.md\")]"),
            "{name}: the README is the front page of {}",
            entry.display()
        );
        // A library's example is Rust, so that the front page is a doc-test.
        if entry.ends_with("lib.rs") && name != "flexarm-ffi" {
            assert!(readme.contains("```rust\n"), "{name}: README's example is a Rust doc-test");
        }
    }
}

/// The crate names in `cargo tree`'s output (`name vX.Y.Z ...` per line), sorted, each once.
fn tree_names(output: &str) -> Vec<String> {
    let mut names: Vec<String> =
        output.lines().filter_map(|l| l.split_whitespace().next()).map(str::to_string).collect();
    names.sort();
    names.dedup();
    names
}

/// The list between the README's `dependency-tree` markers (`- name` per line), sorted.
fn readme_list(readme: &str) -> Vec<String> {
    let begin = readme.find("<!-- dependency-tree:begin -->").expect("the README marks its list");
    let end = readme.find("<!-- dependency-tree:end -->").expect("the README marks its list's end");
    let mut names: Vec<String> =
        readme[begin..end].lines().filter_map(|l| l.trim().strip_prefix("- ")).map(|s| s.trim().to_string()).collect();
    names.sort();
    names
}

#[test]
fn dynamics_without_default_features_pulls_what_its_readme_lists() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(root())
        .args([
            "tree",
            "-p",
            "flexarm-dynamics",
            "--no-default-features",
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo tree: {}", String::from_utf8_lossy(&out.stderr));
    let mut pulled = tree_names(&String::from_utf8(out.stdout).unwrap());
    pulled.retain(|n| n != "flexarm-dynamics");
    let readme = fs::read_to_string(root().join("crates/flexarm-dynamics/README.md")).unwrap();
    assert_eq!(pulled, readme_list(&readme), "crates/flexarm-dynamics/README.md's list vs `cargo tree`");
    // Without `load`, none of the loader's crates is pulled.
    for heavy in ["urdf-rs", "ron", "serde", "faer"] {
        assert!(!pulled.iter().any(|n| n == heavy), "{heavy} is pulled without default features");
    }
    // The comparison can fail: a list with an extra or a missing name differs.
    assert_ne!(
        tree_names("a v1\nb v2 (*)\n"),
        readme_list("<!-- dependency-tree:begin -->\n- a\n<!-- dependency-tree:end -->")
    );
}

#[test]
fn the_model_package_carries_the_models_its_sample_compiles_in() {
    // `sample` reads `../models/*` inside the crate; each there is the top-level model (a link).
    let dir = root().join("crates/flexarm-model/models");
    let mut n = 0;
    for entry in fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let top = root().join("models").join(path.file_name().unwrap());
        assert_eq!(fs::read(&path).unwrap(), fs::read(&top).unwrap(), "{} is not models/'s", path.display());
        n += 1;
    }
    assert_eq!(n, 10, "five shipped models, RON + URDF each");
    let sample = fs::read_to_string(root().join("crates/flexarm-model/src/sample.rs")).unwrap();
    assert!(!sample.contains("../../../models"), "sample.rs reads from outside the package");
}
