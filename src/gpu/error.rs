//! Typed errors of the GPU layer. Owns: `GpuError`. Every fallible wgpu interaction in this
//! crate ends in one of these variants instead of a panic.

use thiserror::Error;

/// One message of a failed shader compilation, with its location mapped back to the file
/// it came from (`common.wgsl` or the stage file).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShaderMessage {
    /// `common.wgsl` or `<stage>.wgsl`.
    pub file: String,
    /// 1-based line in `file` (0 when unknown).
    pub line: u32,
    /// 1-based column (0 when unknown).
    pub column: u32,
    /// The compiler's text.
    pub message: String,
}

impl std::fmt::Display for ShaderMessage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

/// What an adapter policy asks for, in words.
fn wanted(policy: &str) -> String {
    match policy {
        "gpu" => "wanted a real GPU, not a CPU adapter such as lavapipe".into(),
        "cpu" => "wanted a CPU adapter such as lavapipe".into(),
        "auto" => "wanted any adapter".into(),
        other => format!("adapter policy '{other}'"),
    }
}

/// Errors at the boundary of the GPU module.
#[derive(Debug, Error)]
pub enum GpuError {
    /// The GPU backend cannot run the scene's recipe (a stage with no WGSL form yet).
    #[error(transparent)]
    Unsupported(#[from] crate::backend::Unsupported),
    /// No adapter matched the backend mask and the adapter policy.
    #[error(
        "no suitable GPU adapter ({}, backends {backends}): {detail}",
        wanted(policy)
    )]
    NoAdapter {
        /// The backend mask (from `WGPU_BACKEND` or the default).
        backends: String,
        /// `auto`, `gpu` or `cpu`.
        policy: String,
        /// What was found instead.
        detail: String,
    },
    /// `request_device` failed.
    #[error("request_device failed on {adapter}: {source}")]
    RequestDevice {
        /// The adapter name.
        adapter: String,
        /// wgpu's error.
        #[source]
        source: wgpu::RequestDeviceError,
    },
    /// WGSL did not compile (parse or validation). Carries the compiler's messages.
    #[error("shader '{label}' failed to compile:\n{}", fmt_messages(.messages))]
    ShaderCompile {
        /// The wgpu label, `sph.<stage>`.
        label: String,
        /// The compiler messages (errors first).
        messages: Vec<ShaderMessage>,
    },
    /// A validation error captured by an error scope around a named operation.
    #[error("validation error in '{label}': {message}")]
    Validation {
        /// The label of the object or operation.
        label: String,
        /// wgpu's text.
        message: String,
    },
    /// An out-of-memory error captured by an error scope.
    #[error("out of GPU memory in '{label}': {message}")]
    OutOfMemory {
        /// The label of the object or operation.
        label: String,
        /// wgpu's text.
        message: String,
    },
    /// An internal error captured by an error scope.
    #[error("internal GPU error in '{label}': {message}")]
    Internal {
        /// The label of the object or operation.
        label: String,
        /// wgpu's text.
        message: String,
    },
    /// Errors that reached the device's uncaptured-error handler since the last check.
    #[error("{} uncaptured GPU error(s): {}", .0.len(), .0.join(" | "))]
    Uncaptured(Vec<String>),
    /// The device was lost (driver reset, destroy, ...).
    #[error("GPU device lost ({reason}): {message}")]
    DeviceLost {
        /// `DeviceLostReason` as text.
        reason: String,
        /// The driver's message.
        message: String,
    },
    /// Waiting on the device failed (timeout or device loss).
    #[error("device poll failed: {0}")]
    Poll(#[from] wgpu::PollError),
    /// Mapping a buffer for readback failed.
    #[error("buffer map failed for '{label}': {message}")]
    Map {
        /// The label of the buffer.
        label: String,
        /// What went wrong.
        message: String,
    },
    /// A request exceeded the capacity the buffers were sized for, or a device limit.
    #[error("capacity exceeded: {0}")]
    Capacity(String),
    /// The WGSL of a shared struct could not be reflected (naga).
    #[error("reflection of '{name}' failed: {message}")]
    Reflection {
        /// Struct or file name.
        name: String,
        /// What went wrong.
        message: String,
    },
}

fn fmt_messages(m: &[ShaderMessage]) -> String {
    m.iter()
        .map(|x| format!("  {x}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Result alias of this module.
pub type GpuResult<T> = Result<T, GpuError>;
