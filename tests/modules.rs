//! The library's top-level modules form no cycle, and neither backend imports the other: every
//! `crate::<module>` reference in `src/` (comments aside) is an edge from the module whose file
//! holds it. Binaries (`src/main.rs`, `src/bin/`) are leaves and not part of the graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src/ is readable") {
        let p = e.expect("dir entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The top-level modules `name` refers to with `crate::name` or `crate::{name, ...}`.
fn references(code: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = BTreeSet::new();
    for (k, _) in code.match_indices("crate::") {
        let rest = &code[k + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // the first identifier of every item at depth 0 of the group
            let mut depth = 0;
            let mut item_start = true;
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if item_start && (c.is_ascii_alphabetic() || c == '_') && depth == 0 => {
                        out.insert(ident(&group[i..]));
                        item_start = false;
                    }
                    _ => {}
                }
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out
}

/// Module → the top-level modules it references.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let top = |p: &Path| -> Option<String> {
        let rel = p.strip_prefix(&src).ok()?;
        let first = rel.components().next()?.as_os_str().to_str()?.to_string();
        match first.as_str() {
            "lib.rs" | "main.rs" | "bin" => None,
            f => Some(f.trim_end_matches(".rs").to_string()),
        }
    };
    for f in &files {
        if let Some(m) = top(f) {
            g.entry(m).or_default();
        }
    }
    let modules: BTreeSet<String> = g.keys().cloned().collect();
    for f in &files {
        let Some(m) = top(f) else { continue };
        let text = std::fs::read_to_string(f).expect("source is readable");
        let code: String = text
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        for r in references(&code) {
            if r != m && modules.contains(&r) {
                g.get_mut(&m).expect("module").insert(r);
            }
        }
    }
    g
}

/// A cycle through `m`, if any (depth-first search).
fn cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        g: &BTreeMap<String, BTreeSet<String>>,
        m: &str,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(k) = path.iter().position(|p| p == m) {
            let mut c = path[k..].to_vec();
            c.push(m.to_string());
            return Some(c);
        }
        if done.contains(m) {
            return None;
        }
        path.push(m.to_string());
        for n in &g[m] {
            if let Some(c) = visit(g, n, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for m in g.keys() {
        if let Some(c) = visit(g, m, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn the_reference_scanner_sees_grouped_and_plain_paths() {
    let r = references("use crate::{a::B, b, c::{d, e}};\nlet x = crate::f::g();");
    let want: BTreeSet<String> = ["a", "b", "c", "f"].iter().map(|s| s.to_string()).collect();
    assert_eq!(r, want);
    let mut g = BTreeMap::new();
    g.insert("x".to_string(), BTreeSet::from(["y".to_string()]));
    g.insert("y".to_string(), BTreeSet::from(["x".to_string()]));
    assert!(cycle(&g).is_some(), "a two-module cycle is found");
}

#[test]
fn modules_form_no_cycle_and_the_backends_do_not_import_each_other() {
    let g = graph();
    for (m, deps) in &g {
        eprintln!("{m} -> {deps:?}");
    }
    assert!(
        g["cpu"].len() > 2 && g["gpu"].len() > 2,
        "the scan found the backends' imports"
    );
    assert!(!g["cpu"].contains("gpu"), "cpu imports gpu");
    assert!(!g["gpu"].contains("cpu"), "gpu imports cpu");
    if let Some(c) = cycle(&g) {
        panic!("module cycle: {}", c.join(" -> "));
    }
}

/// Every stage of the vocabulary has its WGSL file, except those declared CPU only
/// (`Stage::CPU_ONLY`, which the GPU refuses with a reason), and its CPU twin except the GPU's
/// own helpers (`reduce`, `control`: the CPU sums and tests inside its interpreter).
#[test]
fn every_stage_has_its_shader_and_its_cpu_twin() {
    use sph_fluid::recipe::Stage;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for s in Stage::ALL {
        let wgsl = root.join(format!("shaders/{}.wgsl", s.name()));
        assert_eq!(
            wgsl.exists(),
            !Stage::CPU_ONLY.contains(s),
            "{s}: {} exists: {} (CPU only: {:?})",
            wgsl.display(),
            wgsl.exists(),
            Stage::CPU_ONLY
        );
        let cpu = root.join(format!("src/cpu/{}.rs", s.name()));
        let gpu_only = matches!(s, Stage::Reduce | Stage::Control);
        assert_eq!(
            cpu.exists(),
            !gpu_only,
            "{s}: {} exists: {}",
            cpu.display(),
            cpu.exists()
        );
    }
}
