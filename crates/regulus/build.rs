//! Embeds the TOML presets of the workspace's `configs/` in the library, so that a `regulus`
//! installed anywhere still finds them (`train::presets` falls back to these copies).

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let dir = Path::new(&manifest).join("../../configs");
    // A new or removed preset changes the directory; an edited one reaches the build through
    // `include_str!`, which rustc tracks itself.
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut presets: Vec<(String, String)> = std::fs::read_dir(&dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .filter_map(|p| {
                    let name = p.file_stem()?.to_str()?.to_string();
                    let path = p.canonicalize().ok()?.to_str()?.to_string();
                    Some((name, path))
                })
                .collect()
        })
        .unwrap_or_default();
    presets.sort();
    let mut code = String::from("/// The presets of `configs/` at build time: (`ENV.AGENT`, TOML text).\n");
    code.push_str("pub(crate) static EMBEDDED: &[(&str, &str)] = &[\n");
    for (name, path) in &presets {
        let _ = writeln!(code, "    ({name:?}, include_str!({path:?})),");
    }
    code.push_str("];\n");
    let out = Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("presets.rs");
    std::fs::write(out, code).expect("OUT_DIR is writable");
}
