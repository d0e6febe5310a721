//! WGSL sources embedded from `shaders/`, assembly of `common.wgsl` + a stage file, and naga
//! reflection for the tests: struct layouts and offline validation of every stage.

/// `shaders/common.wgsl`.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");

/// A stage file: (file name, source).
pub type Source = (&'static str, &'static str);

/// Every stage file, by name.
pub const FILES: &[Source] = &[
    ("cell_id.wgsl", include_str!("../../shaders/cell_id.wgsl")),
    (
        "cell_range.wgsl",
        include_str!("../../shaders/cell_range.wgsl"),
    ),
    ("sort.wgsl", include_str!("../../shaders/sort.wgsl")),
    ("reorder.wgsl", include_str!("../../shaders/reorder.wgsl")),
    ("density.wgsl", include_str!("../../shaders/density.wgsl")),
    (
        "dfsph_alpha.wgsl",
        include_str!("../../shaders/dfsph_alpha.wgsl"),
    ),
    (
        "divergence.wgsl",
        include_str!("../../shaders/divergence.wgsl"),
    ),
    ("pressure.wgsl", include_str!("../../shaders/pressure.wgsl")),
    (
        "wall_pressure.wgsl",
        include_str!("../../shaders/wall_pressure.wgsl"),
    ),
    (
        "pressure_accel.wgsl",
        include_str!("../../shaders/pressure_accel.wgsl"),
    ),
    (
        "viscosity.wgsl",
        include_str!("../../shaders/viscosity.wgsl"),
    ),
    (
        "surface_normal.wgsl",
        include_str!("../../shaders/surface_normal.wgsl"),
    ),
    (
        "surface_tension.wgsl",
        include_str!("../../shaders/surface_tension.wgsl"),
    ),
    (
        "seed_forces.wgsl",
        include_str!("../../shaders/seed_forces.wgsl"),
    ),
    (
        "integrate.wgsl",
        include_str!("../../shaders/integrate.wgsl"),
    ),
    ("reduce.wgsl", include_str!("../../shaders/reduce.wgsl")),
    ("control.wgsl", include_str!("../../shaders/control.wgsl")),
    ("check.wgsl", include_str!("../../shaders/check.wgsl")),
    ("emit.wgsl", include_str!("../../shaders/emit.wgsl")),
    ("sink.wgsl", include_str!("../../shaders/sink.wgsl")),
];

/// The source of a stage file (None for an unknown name).
pub fn file(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// The parts `GpuContext::create_shader` concatenates for a stage file.
pub fn parts(name: &'static str, src: &'static str) -> [(&'static str, &'static str); 2] {
    [("common.wgsl", COMMON), (name, src)]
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
pub fn validate(name: &'static str, src: &'static str) -> Result<(), String> {
    let text: String = parts(name, src)
        .iter()
        .map(|(_, s)| format!("{s}\n"))
        .collect();
    let module = naga::front::wgsl::parse_str(&text).map_err(|e| e.emit_to_string(&text))?;
    let mut v = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    v.validate(&module)
        .map(|_| ())
        .map_err(|e| e.emit_to_string(&text))
}
