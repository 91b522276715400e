//! The Python package's tests (`crates/flexarm-py/tests`, pytest), run here when
//! `FLEXARM_PYTHON` names an interpreter with `flexarm` installed (`cargo xtask test` builds it into a
//! virtual environment under `target/` with maturin and sets the variable); skipped otherwise,
//! except under CI (`CI` set), where a missing interpreter fails. The count of pytest's passed
//! tests goes to `target/tmp/pytest-passed.txt`, which `.ci/run` reads and prints.

use std::path::Path;
use std::process::Command;

#[test]
fn the_python_package_passes_its_tests() {
    let Ok(python) = std::env::var("FLEXARM_PYTHON") else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but FLEXARM_PYTHON is not: the Python package's tests would be skipped silently (run `cargo xtask test`)"
        );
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
    // "N passed" of pytest's summary line, for `.ci/run`'s count.
    let passed = text
        .lines()
        .rev()
        .filter(|l| l.contains(" passed"))
        .find_map(|l| {
            l.split(" passed").next().and_then(|a| a.rsplit(' ').next()).and_then(|n| n.parse::<usize>().ok())
        })
        .unwrap_or(0);
    assert!(passed > 0, "pytest passed no test:\n{text}");
    std::fs::write(Path::new(env!("CARGO_TARGET_TMPDIR")).join("pytest-passed.txt"), passed.to_string()).unwrap();
}
