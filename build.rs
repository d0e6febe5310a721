//! Embeds every stage shader: writes `$OUT_DIR/shaders.rs` with one `include_str!` per
//! `shaders/*.wgsl` (`common.wgsl` aside, which `gpu::wgsl` prepends to each), so a new stage's
//! WGSL file is picked up without a list to edit.

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("shaders/ is readable")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".wgsl") && n != "common.wgsl")
        .collect();
    names.sort();
    let mut out = String::from(
        "/// Every stage file, by name (`shaders/*.wgsl` but `common.wgsl`; made by `build.rs`).\npub const FILES: &[Source] = &[\n",
    );
    for n in &names {
        let path = dir.join(n);
        println!("cargo:rerun-if-changed={}", path.display());
        writeln!(
            out,
            "    ({n:?}, include_str!({:?})),",
            path.display().to_string()
        )
        .expect("writing to a String");
    }
    out.push_str("];\n");
    let dest = Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("shaders.rs");
    std::fs::write(dest, out).expect("OUT_DIR is writable");
}
