//! Tidy checks of the workspace itself: the layering of the crates (each depends only on the
//! layers below it), module docs on every source file, and no printing in library code.

use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The allowed local dependencies of each crate: the layering of docs/ARCHITECTURE.md.
const ALLOWED: &[(&str, &[&str])] = &[
    ("flexarm-numeric", &[]),
    ("flexarm-opcount", &[]),
    ("flexarm-estimation", &["flexarm-numeric"]),
    ("flexarm-model", &["flexarm-numeric"]),
    ("flexarm-dynamics", &["flexarm-numeric", "flexarm-opcount", "flexarm-model"]),
    ("flexarm-timescale", &["flexarm-numeric", "flexarm-model", "flexarm-dynamics"]),
    (
        "flexarm-control",
        &[
            "flexarm-numeric",
            "flexarm-opcount",
            "flexarm-estimation",
            "flexarm-model",
            "flexarm-dynamics",
            "flexarm-timescale",
        ],
    ),
    (
        "flexarm-sim",
        &[
            "flexarm-numeric",
            "flexarm-opcount",
            "flexarm-estimation",
            "flexarm-model",
            "flexarm-dynamics",
            "flexarm-control",
        ],
    ),
    ("flexarm-report", &["flexarm-model", "flexarm-dynamics", "flexarm-timescale", "flexarm-control", "flexarm-sim"]),
    (
        "flexarm-py",
        &["flexarm-model", "flexarm-dynamics", "flexarm-timescale", "flexarm-control", "flexarm-sim", "flexarm-report"],
    ),
    ("flexarm-ffi", &["flexarm-model", "flexarm-control", "flexarm-sim"]),
    (
        "flexarm-cli",
        &["flexarm-model", "flexarm-dynamics", "flexarm-timescale", "flexarm-control", "flexarm-sim", "flexarm-report"],
    ),
];

/// Local dependencies named in the `[dependencies]` table of a manifest (not dev-dependencies).
fn local_deps(manifest: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_deps = false;
    for line in manifest.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            in_deps = l == "[dependencies]";
            continue;
        }
        if in_deps
            && let Some(name) = l.split(['.', ' ', '=']).next()
            && name.starts_with("flexarm-")
        {
            out.push(name.to_string());
        }
    }
    out
}

#[test]
fn layering() {
    let crates = root().join("crates");
    let mut seen = Vec::new();
    for entry in fs::read_dir(&crates).unwrap() {
        let dir = entry.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let manifest = fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        assert!(manifest.contains(&format!("name = \"{name}\"")), "{name}: folder name = crate name");
        let allowed =
            ALLOWED.iter().find(|(c, _)| *c == name).unwrap_or_else(|| panic!("{name} is not in the layering table")).1;
        for dep in local_deps(&manifest) {
            assert!(allowed.contains(&dep.as_str()), "{name} may not depend on {dep} (layering, docs/ARCHITECTURE.md)");
        }
        seen.push(name);
    }
    assert_eq!(seen.len(), ALLOWED.len(), "every crate is in the table: {seen:?}");
    // The checker can fail: a manifest with a forbidden edge is caught.
    assert_eq!(
        local_deps("[dependencies]\nflexarm-sim.workspace = true\n[dev-dependencies]\nflexarm-control = 1\n"),
        vec!["flexarm-sim"]
    );
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn library_sources_have_module_docs_and_do_not_print() {
    let mut files = Vec::new();
    for e in fs::read_dir(root().join("crates")).unwrap() {
        let src = e.unwrap().path().join("src");
        rust_files(&src, &mut files);
    }
    assert!(files.len() > 20);
    for f in files {
        let text = fs::read_to_string(&f).unwrap();
        // A crate root may open with its README as the front page (issue 33), then its own `//!`.
        let body = text.strip_prefix("#![doc = include_str!(\"../README.md\")]\n").unwrap_or(&text);
        assert!(body.starts_with("//!"), "{} must start with a //! module doc", f.display());
        // The command-line tool is an edge (like xtask): it prints.
        // Test modules (`tests.rs`, `*_tests.rs`, files under `src/tests/`) may print their measurements.
        let is_test = f.file_name().is_some_and(|n| n == "tests.rs" || n.to_string_lossy().ends_with("_tests.rs"))
            || f.parent().is_some_and(|d| d.ends_with("src/tests"))
            || f.starts_with(root().join("crates/flexarm-cli"));
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            if !is_test && (code.contains("println!") || code.contains("eprintln!") || code.contains("dbg!(")) {
                panic!("{}:{}: libraries do not print", f.display(), i + 1);
            }
        }
    }
}
