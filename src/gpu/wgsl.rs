//! WGSL sources embedded from `shaders/` and their assembly: `common.wgsl`, the stage file's
//! binding declarations generated from `stages::TABLE` (each binding is declared once, there),
//! and the stage file with its `neighbors!` blocks expanded into the one 27-cell loop and its
//! `particle!` blocks into the one per-particle entry point. Naga
//! reflection for the tests: struct layouts and offline validation of every assembled stage.

use std::collections::BTreeMap;

use super::device::GpuContext;
use super::error::{GpuError, GpuResult};
use super::stages::{self, Bind};

/// `shaders/common.wgsl`.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");

/// A stage file: (file name, source).
pub type Source = (&'static str, &'static str);

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));

/// The source of a stage file (None for an unknown name).
pub fn file(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// The one exception to "a resource has the WGSL type of its `stages::RESOURCES` row":
/// these (file, resource) bindings are declared `array<atomic<u32>>`, the same bytes seen as
/// words for `atomicAdd` / `atomicMax` (`CTRL_*` in common.wgsl index `ctrl`'s words).
pub const ATOMIC_VIEWS: &[(&str, &str)] = &[
    ("cell_id.wgsl", "cell_start"),
    ("check.wgsl", "ctrl"),
    ("coarse.wgsl", "cmat"),
    ("coarse.wgsl", "cnode"),
    ("integrate.wgsl", "ctrl"),
    ("reduce.wgsl", "ctrl"),
];

/// The WGSL variable and type a binding of `res` has in `file`.
fn declared(file: &str, res: &str) -> Result<(String, &'static str), String> {
    let r = stages::resource(res)
        .ok_or_else(|| format!("{file}: resource `{res}` is not in gpu::stages::RESOURCES"))?;
    let var = match res.strip_suffix('~') {
        Some(_) => format!("{}_next", r.var),
        None => r.var.to_string(),
    };
    let ty = if ATOMIC_VIEWS.contains(&(file, r.name)) {
        "array<atomic<u32>>"
    } else {
        r.ty
    };
    Ok((var, ty))
}

/// The binding declarations of a stage file: the union of the bindings of its rows in
/// `stages::TABLE` (several entry points share a file), in binding order. Rows that share a
/// binding number must agree on its declaration.
pub fn header(file: &str) -> Result<String, String> {
    let mut decls: BTreeMap<u32, String> = BTreeMap::new();
    for row in stages::TABLE.iter().filter(|r| r.file == file) {
        for &(binding, kind, res) in row.bindings {
            let (var, ty) = declared(file, res)?;
            let space = match kind {
                Bind::Uniform => "uniform",
                Bind::Read => "storage, read",
                Bind::ReadWrite => "storage, read_write",
            };
            let decl = format!("@group(0) @binding({binding}) var<{space}> {var}: {ty};");
            match decls.get(&binding) {
                Some(d) if *d != decl => {
                    return Err(format!(
                        "{file}: `{:?}` declares binding {binding} as `{decl}`, another row as `{d}`",
                        row.key
                    ));
                }
                _ => {
                    decls.insert(binding, decl);
                }
            }
        }
    }
    if decls.is_empty() {
        return Err(format!("{file}: no row of gpu::stages::TABLE uses it"));
    }
    let mut out = format!("// {file}: bindings generated from gpu::stages::TABLE\n");
    for d in decls.values() {
        out.push_str(d);
        out.push('\n');
    }
    Ok(out)
}

/// A kind of neighbour loop: (name, index variable, start array, the lines that form `d`).
type Neighbors = (
    &'static str,
    &'static str,
    &'static str,
    &'static [&'static str],
);

/// `neighbors!(fluid)`: the fluid particles `j` (pos, sorted by cell); `neighbors!(boundary)`:
/// the boundary particles `k` (bpos, w = Psi), `q = bpos[k]`.
const NEIGHBOR_KINDS: &[Neighbors] = &[
    ("fluid", "j", "cell_start", &["let d = x - pos[j].xyz;"]),
    (
        "boundary",
        "k",
        "bstart",
        &["let q = bpos[k];", "let d = x - q.xyz;"],
    ),
];

/// The 27-cell neighbour loop, written once: the 27 cells around `c` read as 9 rows (dy, dz) of
/// 3 consecutive cells, each one contiguous range `start[first]..start[first + 3]` (grid.rs
/// `ranges`); the body runs for every neighbour with `d = x - x_nbr` and `r2 = |d|^2 < h2`.
/// Needs `x`, `c` and `h2` in scope. `neighbors!(kind; k, n)` visits every n-th candidate of
/// each range from its k-th, for n threads that share one particle's neighbours.
pub const NEIGHBOR_LOOP: &str = "\
for (var dz = 0u; dz < 3u; dz++) {
    for (var dy = 0u; dy < 3u; dy++) {
        let first = row_first(u, c, dy, dz);
        for (var $i = $start[first]$from; $i < $start[first + 3u]; $i += $step) {
            $d
            let r2 = dot(d, d);
            if (r2 < h2) {
                $body
            }
        }
    }
}";

/// `particle!(entry)`: an entry point with one thread per fluid particle `i < u.n`, its
/// workgroup size from the file's rows in `stages::TABLE`.
pub const PARTICLE_ENTRY: &str = "\
@compute @workgroup_size($wg)
fn $entry(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= u.n) {
        return;
    }
    $body
}";

/// A template and the values of its `$` placeholders.
type Filled = (&'static str, Vec<(&'static str, String)>);

/// The template of a `name!(arg)` block in `file`.
fn template(file: &str, name: &str, arg: &str) -> Result<Filled, String> {
    if name == "particle" {
        let mut sizes = stages::TABLE
            .iter()
            .filter(|r| r.file == file && r.entry == arg)
            .map(|r| r.workgroup);
        let wg = sizes
            .next()
            .ok_or_else(|| format!("no row of gpu::stages::TABLE has entry `{arg}`"))?;
        if sizes.any(|w| w != wg) {
            return Err(format!(
                "the rows of entry `{arg}` disagree on the workgroup size"
            ));
        }
        return Ok((
            PARTICLE_ENTRY,
            vec![("$entry", arg.to_string()), ("$wg", wg.to_string())],
        ));
    }
    let (kind, stride) = match arg.split_once(';') {
        Some((kind, stride)) => {
            let (k, n) = stride
                .split_once(',')
                .ok_or_else(|| format!("expected `{kind}; first, step`, got `{arg}`"))?;
            (kind.trim(), Some((k.trim(), n.trim())))
        }
        None => (arg, None),
    };
    let &(_, i, start, d) = NEIGHBOR_KINDS
        .iter()
        .find(|k| k.0 == kind)
        .ok_or_else(|| format!("unknown neighbour kind `{kind}` (fluid, boundary)"))?;
    let (from, step) = match stride {
        Some((k, n)) => (format!(" + {k}"), n.to_string()),
        None => (String::new(), "1u".to_string()),
    };
    Ok((
        NEIGHBOR_LOOP,
        vec![
            ("$start", start.to_string()),
            ("$i", i.to_string()),
            ("$d", d.join("\n")),
            ("$from", from),
            ("$step", step),
        ],
    ))
}

/// Expand every `neighbors!(kind) {` and `particle!(entry) {` block of a stage file (closed by
/// `}` on its own line at the opening line's indentation) into [`NEIGHBOR_LOOP`] or
/// [`PARTICLE_ENTRY`], the body re-indented and expanded in turn.
pub fn expand(file: &str, src: &str) -> Result<String, String> {
    let mut out = String::with_capacity(src.len() * 2);
    let mut lines = src.lines().enumerate();
    while let Some((n, line)) = lines.next() {
        let t = line.trim_start();
        let Some((name, rest)) = ["neighbors", "particle"]
            .iter()
            .find_map(|m| Some((*m, t.strip_prefix(m)?.strip_prefix("!(")?)))
        else {
            out.push_str(line);
            out.push('\n');
            continue;
        };
        let at = format!("{file}:{}", n + 1);
        let arg = rest
            .strip_suffix(") {")
            .ok_or_else(|| format!("{at}: expected `{name}!(...) {{`"))?;
        let (tpl, fills) = template(file, name, arg).map_err(|e| format!("{at}: {e}"))?;
        let indent = &line[..line.len() - t.len()];
        let close = format!("{indent}}}");
        let inner = format!("{indent}    ");
        let mut body = Vec::new();
        loop {
            let (_, l) = lines
                .next()
                .ok_or_else(|| format!("{at}: `{name}!` block not closed by `{close}`"))?;
            if l.trim_end() == close {
                break;
            }
            if !l.trim().is_empty() && !l.starts_with(&inner) {
                return Err(format!("{at}: a `{name}!` body must be indented under it"));
            }
            body.push(l.get(inner.len()..).unwrap_or(""));
        }
        let inner_text = expand(file, &body.join("\n"))?;
        let body: Vec<&str> = inner_text.lines().collect();
        for tl in tpl.lines() {
            let tt = tl.trim_start();
            let pad = format!("{indent}{}", &tl[..tl.len() - tt.len()]);
            let filled = fills
                .iter()
                .fold(tt.to_string(), |a, (k, v)| a.replace(k, v));
            let block: Vec<&str> = match tt {
                "$body" => body.clone(),
                "" => vec![""],
                _ => filled.lines().collect(),
            };
            for b in block {
                if !b.is_empty() {
                    out.push_str(&pad);
                    out.push_str(b);
                }
                out.push('\n');
            }
        }
    }
    Ok(out)
}

/// The parts `GpuContext::create_shader` concatenates for stage file `name`: common.wgsl, the
/// generated bindings, and the file with its `neighbors!` / `particle!` blocks expanded (named
/// `name` when it has none, so compiler lines are the file's own).
pub fn assemble(name: &str) -> Result<Vec<(String, String)>, String> {
    let src = file(name).ok_or_else(|| format!("missing shader file {name}"))?;
    let body = expand(name, src)?;
    let body_name = if body.trim_end() == src.trim_end() {
        name.to_string()
    } else {
        format!("{name}, expanded")
    };
    Ok(vec![
        ("common.wgsl".into(), COMMON.into()),
        (format!("{name} bindings"), header(name)?),
        (body_name, body),
    ])
}

/// The whole assembled source of stage file `name`, as the device compiles it.
pub fn source(name: &str) -> Result<String, String> {
    Ok(assemble(name)?
        .iter()
        .map(|(_, s)| format!("{s}\n"))
        .collect())
}

/// Compile stage file `name`, assembled, on the device.
pub fn compile(ctx: &GpuContext, label: &str, name: &str) -> GpuResult<wgpu::ShaderModule> {
    let parts = assemble(name).map_err(|message| GpuError::Validation {
        label: label.to_string(),
        message,
    })?;
    let parts: Vec<(&str, &str)> = parts
        .iter()
        .map(|(n, s)| (n.as_str(), s.as_str()))
        .collect();
    ctx.create_shader(label, &parts)
}

/// Layout of a WGSL struct as naga computes it: total size and (member name, offset).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructLayout {
    /// Struct size in bytes.
    pub size: u32,
    /// Alignment in bytes.
    pub align: u32,
    /// Members in declaration order.
    pub members: Vec<(String, u32)>,
}

/// Parse `src` with naga and return the layout of struct `name`.
pub fn struct_layout(src: &str, name: &str) -> Result<StructLayout, String> {
    let module = naga::front::wgsl::parse_str(src).map_err(|e| e.emit_to_string(src))?;
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .map_err(|e| e.to_string())?;
    for (handle, ty) in module.types.iter() {
        if ty.name.as_deref() != Some(name) {
            continue;
        }
        if let naga::TypeInner::Struct { members, span } = &ty.inner {
            let l = &layouter[handle];
            return Ok(StructLayout {
                size: *span,
                align: l.alignment.round_up(1),
                members: members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect(),
            });
        }
        return Err(format!("`{name}` is not a struct"));
    }
    Err(format!("no struct `{name}` in the WGSL"))
}

/// Parse and validate (naga, all capabilities) one assembled stage; Err carries the message.
pub fn validate(name: &str) -> Result<(naga::Module, naga::valid::ModuleInfo), String> {
    let text = source(name)?;
    let module = naga::front::wgsl::parse_str(&text).map_err(|e| e.emit_to_string(&text))?;
    let mut v = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    let info = v.validate(&module).map_err(|e| e.emit_to_string(&text))?;
    Ok((module, info))
}
