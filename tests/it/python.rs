//! The Python package's tests (`crates/flexarm-py/tests`, pytest), run here when
//! `FLEXARM_PYTHON` names an interpreter with `flexarm` installed (`cargo xtask test` builds it into a
//! virtual environment under `target/` with maturin and sets the variable); skipped otherwise.

use std::path::Path;
use std::process::Command;

#[test]
fn the_python_package_passes_its_tests() {
    let Ok(python) = std::env::var("FLEXARM_PYTHON") else {
        println!("FLEXARM_PYTHON is not set: the Python package's tests were skipped (cargo xtask test sets it)");
        return;
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let out = Command::new(&python)
        .args(["-m", "pytest", "-q", "crates/flexarm-py/tests"])
        .current_dir(root)
        .output()
        .unwrap_or_else(|e| panic!("running {python}: {e}"));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "pytest failed:\n{text}");
    assert!(text.contains(" passed"), "pytest ran tests:\n{text}");
}
