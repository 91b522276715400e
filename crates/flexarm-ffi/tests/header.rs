//! The committed header `include/flexarm.h` is cbindgen's output from `src/lib.rs` with
//! `cbindgen.toml`: regenerated here and compared, so that a change of the ABI that forgets the
//! header fails. `FLEXARM_BLESS=1 cargo test -p flexarm-ffi --test header` rewrites it.

#[test]
fn the_committed_header_is_cbindgens_output() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings =
        cbindgen::Builder::new().with_config(config).with_src(dir.join("src/lib.rs")).generate().expect("cbindgen");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let fresh = String::from_utf8(fresh).expect("UTF-8");
    let path = dir.join("include/flexarm.h");
    if std::env::var_os("FLEXARM_BLESS").is_some() {
        std::fs::write(&path, &fresh).expect("write the header");
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "include/flexarm.h is stale: regenerate it with FLEXARM_BLESS=1 cargo test -p flexarm-ffi --test header"
    );
    for f in ["flexarm_controller_load", "flexarm_controller_step", "flexarm_last_error", "FLEXARM_ERR_NONFINITE"] {
        assert!(fresh.contains(f), "{f} missing from the header");
    }
}
