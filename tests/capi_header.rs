//! include/stepstack.h is what cbindgen makes of src/capi today: the test
//! regenerates it and fails when the checked-in header is stale.
//! `STEPSTACK_WRITE_HEADER=1 cargo test --release --test capi_header`
//! rewrites it.

use std::path::Path;

#[test]
fn the_checked_in_header_is_generated_from_the_sources() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).expect("cbindgen.toml reads");
    let mut builder = cbindgen::Builder::new().with_config(config);
    let mut sources: Vec<_> = std::fs::read_dir(root.join("src/capi")).unwrap().map(|e| e.unwrap().path()).collect();
    sources.sort();
    for source in &sources {
        builder = builder.with_src(source);
    }
    let mut generated = Vec::new();
    builder.generate().expect("cbindgen parses src/capi").write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = root.join("include/stepstack.h");
    if std::env::var_os("STEPSTACK_WRITE_HEADER").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == generated,
        "include/stepstack.h is stale: regenerate it with `STEPSTACK_WRITE_HEADER=1 cargo test --release --test capi_header`"
    );
}
