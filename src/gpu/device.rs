//! Device bring-up and error plumbing. Owns: adapter selection (`WGPU_BACKEND` + the
//! `auto|gpu|cpu` policy), `GpuContext` (device, queue, the uncaptured-error and device-lost
//! records), checked shader/pipeline/buffer creation through error scopes, blocking waits and
//! buffer readback. Reads: env `WGPU_BACKEND`, `WGPU_DEBUG`/`WGPU_VALIDATION` (instance flags),
//! `SPH_GPU_ADAPTER`.

use std::str::FromStr;
use std::sync::{Arc, Mutex, mpsc};

use super::error::{GpuError, GpuResult, ShaderMessage};

/// Which kind of adapter to accept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AdapterPolicy {
    /// Prefer a real GPU, fall back to a CPU rasteriser (lavapipe/llvmpipe).
    #[default]
    Auto,
    /// Only a real GPU (discrete, integrated, virtual or unknown type); never `DeviceType::Cpu`.
    Gpu,
    /// Only a CPU adapter (`DeviceType::Cpu`, e.g. lavapipe), as CI uses.
    Cpu,
}

impl FromStr for AdapterPolicy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" | "" => Ok(Self::Auto),
            "gpu" => Ok(Self::Gpu),
            "cpu" => Ok(Self::Cpu),
            other => Err(format!(
                "unknown adapter policy '{other}' (want auto|gpu|cpu)"
            )),
        }
    }
}

impl std::fmt::Display for AdapterPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Auto => "auto",
            Self::Gpu => "gpu",
            Self::Cpu => "cpu",
        })
    }
}

/// Rank of an adapter under a policy: `None` = rejected, lower = better.
/// Pure function so that the policy is testable without a device.
pub fn adapter_rank(
    device_type: wgpu::DeviceType,
    backend: wgpu::Backend,
    policy: AdapterPolicy,
) -> Option<u32> {
    use wgpu::DeviceType as D;
    let is_cpu = device_type == D::Cpu;
    match policy {
        AdapterPolicy::Gpu if is_cpu => return None,
        AdapterPolicy::Cpu if !is_cpu => return None,
        _ => {}
    }
    let type_rank = match device_type {
        D::DiscreteGpu => 0,
        D::IntegratedGpu => 1,
        D::VirtualGpu => 2,
        D::Other => 3,
        D::Cpu => 4,
    };
    // GL is wgpu's second-tier backend (downlevel on llvmpipe): rank it after the others.
    let backend_rank = match backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    };
    Some(type_rank * 4 + backend_rank)
}

/// The backend mask: `WGPU_BACKEND` (comma list: vulkan, gl, metal, dx12) or all.
pub fn backends_from_env() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all())
}

/// The features we use when the adapter has them.
pub fn wanted_features() -> wgpu::Features {
    wgpu::Features::TIMESTAMP_QUERY
        | wgpu::Features::TIMESTAMP_QUERY_INSIDE_PASSES
        | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS
        | wgpu::Features::SUBGROUP
}

/// What was picked, for logs and test output.
#[derive(Debug, Clone)]
pub struct AdapterReport {
    /// Adapter name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// Backend (Vulkan, Gl, ...).
    pub backend: wgpu::Backend,
    /// Device type.
    pub device_type: wgpu::DeviceType,
    /// True for `DeviceType::Cpu` (lavapipe / llvmpipe).
    pub is_cpu: bool,
    /// Driver and driver info strings.
    pub driver: String,
    /// WebGPU-compliant (not a downlevel adapter such as GL on llvmpipe).
    pub compliant: bool,
    /// The features requested (wanted ∩ adapter).
    pub features: wgpu::Features,
    /// The limits requested (= the adapter's).
    pub limits: wgpu::Limits,
    /// Subgroup size range reported by the adapter.
    pub subgroup_size: (u32, u32),
}

impl AdapterReport {
    /// One line for logs: name, backend, type, and the limits that matter to us.
    pub fn summary(&self) -> String {
        let l = &self.limits;
        format!(
            "adapter `{}` backend={:?} type={:?} cpu={} compliant={} driver=`{}` \
             storage_buffers/stage={} max_storage_binding={} MiB max_buffer={} MiB \
             max_wg_per_dim={} max_wg_invocations={} wg_storage={} KiB subgroup={}..{} \
             timestamps={} inside_passes={} subgroups={}",
            self.name,
            self.backend,
            self.device_type,
            self.is_cpu,
            self.compliant,
            self.driver,
            l.max_storage_buffers_per_shader_stage,
            l.max_storage_buffer_binding_size >> 20,
            l.max_buffer_size >> 20,
            l.max_compute_workgroups_per_dimension,
            l.max_compute_invocations_per_workgroup,
            l.max_compute_workgroup_storage_size >> 10,
            self.subgroup_size.0,
            self.subgroup_size.1,
            self.features.contains(wgpu::Features::TIMESTAMP_QUERY),
            self.features
                .contains(wgpu::Features::TIMESTAMP_QUERY_INSIDE_PASSES),
            self.features.contains(wgpu::Features::SUBGROUP),
        )
    }
}

/// The device, its queue and the error records. One per solver thread; a clone shares them (a
/// backend rebuilt on the same device after a reset).
#[derive(Clone)]
pub struct GpuContext {
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What was picked.
    pub report: AdapterReport,
    errors: Arc<Mutex<Vec<String>>>,
    lost: Arc<Mutex<Option<(String, String)>>>,
}

/// Block on a future (pollster); wgpu-core futures are ready or driven by `device.poll`.
pub fn block_on<F: std::future::Future>(f: F) -> F::Output {
    pollster::block_on(f)
}

/// An instance honouring the env (`WGPU_BACKEND`), its backends and every adapter it sees.
fn adapters() -> (wgpu::Instance, wgpu::Backends, Vec<wgpu::Adapter>) {
    let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    let backends = desc.backends;
    let instance = wgpu::Instance::new(desc);
    let adapters = block_on(instance.enumerate_adapters(backends));
    (instance, backends, adapters)
}

/// Whether an adapter that `policy` allows exists (found as [`GpuContext::new`] would, without
/// creating a device).
pub fn has_adapter(policy: AdapterPolicy) -> bool {
    adapters().2.iter().any(|a| {
        let i = a.get_info();
        adapter_rank(i.device_type, i.backend, policy).is_some()
    })
}

impl GpuContext {
    /// Policy from `SPH_GPU_ADAPTER` (default `auto`), backends from `WGPU_BACKEND`.
    pub fn from_env() -> GpuResult<Self> {
        let policy = match std::env::var("SPH_GPU_ADAPTER") {
            Ok(s) => AdapterPolicy::from_str(&s).map_err(|detail| GpuError::NoAdapter {
                backends: format!("{:?}", backends_from_env()),
                policy: s.clone(),
                detail,
            })?,
            Err(_) => AdapterPolicy::Auto,
        };
        Self::new(policy)
    }

    /// Create an instance honouring the env, pick the best adapter allowed by `policy`,
    /// and request a device with the adapter's own limits and the wanted features it has.
    pub fn new(policy: AdapterPolicy) -> GpuResult<Self> {
        let (_instance, backends, adapters) = adapters();
        let seen: Vec<String> = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
            })
            .collect();
        let best = adapters
            .into_iter()
            .filter_map(|a| {
                let i = a.get_info();
                adapter_rank(i.device_type, i.backend, policy).map(|r| (r, a))
            })
            .min_by_key(|(r, _)| *r)
            .map(|(_, a)| a);
        let adapter = best.ok_or_else(|| GpuError::NoAdapter {
            backends: format!("{backends:?}"),
            policy: policy.to_string(),
            detail: if seen.is_empty() {
                "no adapters at all (is mesa-vulkan-drivers installed?)".into()
            } else {
                format!("found only: {}", seen.join(", "))
            },
        })?;
        let info = adapter.get_info();
        let features = wanted_features() & adapter.features();
        let limits = adapter.limits();
        let compliant = adapter.get_downlevel_capabilities().is_webgpu_compliant();
        let (device, queue) = block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sph.device"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|source| GpuError::RequestDevice {
            adapter: info.name.clone(),
            source,
        })?;

        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&errors);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let text = match &e {
                wgpu::Error::OutOfMemory { .. } => format!("out of memory: {e}"),
                wgpu::Error::Validation { description, .. } => format!("validation: {description}"),
                wgpu::Error::Internal { description, .. } => format!("internal: {description}"),
            };
            log::error!("uncaptured wgpu error: {text}");
            if let Ok(mut v) = sink.lock() {
                v.push(text);
            }
        }));
        let lost = Arc::new(Mutex::new(None));
        let lost_sink = Arc::clone(&lost);
        device.set_device_lost_callback(move |reason, message| {
            log::error!("device lost: {reason:?}: {message}");
            if let Ok(mut l) = lost_sink.lock() {
                *l = Some((format!("{reason:?}"), message));
            }
        });

        let report = AdapterReport {
            name: info.name.clone(),
            backend: info.backend,
            device_type: info.device_type,
            is_cpu: info.device_type == wgpu::DeviceType::Cpu,
            driver: format!("{} {}", info.driver, info.driver_info),
            compliant,
            features,
            limits,
            subgroup_size: (info.subgroup_min_size, info.subgroup_max_size),
        };
        log::info!("{}", report.summary());
        Ok(Self {
            device,
            queue,
            report,
            errors,
            lost,
        })
    }

    /// Whether pass timestamp writes are available.
    pub fn has_timestamps(&self) -> bool {
        self.report
            .features
            .contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Why the device was lost (reason: message), if it was; it never comes back.
    pub fn lost_reason(&self) -> Option<String> {
        let l = self.lost.lock().ok()?;
        l.as_ref()
            .map(|(reason, message)| format!("{reason}: {message}"))
    }

    /// Fails with `DeviceLost` or `Uncaptured` (draining the record) if anything went wrong
    /// outside an error scope since the last call.
    pub fn check(&self) -> GpuResult<()> {
        if let Ok(l) = self.lost.lock()
            && let Some((reason, message)) = l.as_ref()
        {
            return Err(GpuError::DeviceLost {
                reason: reason.clone(),
                message: message.clone(),
            });
        }
        let drained: Vec<String> = match self.errors.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(_) => Vec::new(),
        };
        if drained.is_empty() {
            Ok(())
        } else {
            Err(GpuError::Uncaptured(drained))
        }
    }

    /// Run `f` inside validation + out-of-memory + internal error scopes; a captured error
    /// becomes a typed `GpuError` naming `label`.
    pub fn scoped<T>(&self, label: &str, f: impl FnOnce() -> T) -> GpuResult<T> {
        let internal = self.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        // Pop in reverse order of pushing.
        let v = block_on(validation.pop());
        let o = block_on(oom.pop());
        let i = block_on(internal.pop());
        let label = label.to_string();
        if let Some(e) = o {
            return Err(GpuError::OutOfMemory {
                label,
                message: e.to_string(),
            });
        }
        if let Some(e) = v {
            return Err(GpuError::Validation {
                label,
                message: format_error_chain(&e),
            });
        }
        if let Some(e) = i {
            return Err(GpuError::Internal {
                label,
                message: e.to_string(),
            });
        }
        Ok(out)
    }

    /// Compile WGSL assembled from `parts` (file name, source), concatenated in order.
    /// Compilation messages are mapped back to the part they came from.
    pub fn create_shader(
        &self,
        label: &str,
        parts: &[(&str, &str)],
    ) -> GpuResult<wgpu::ShaderModule> {
        let source: String = parts.iter().map(|(_, s)| format!("{s}\n")).collect();
        let guard = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.as_str().into()),
            });
        let scope_error = block_on(guard.pop());
        let info = block_on(module.get_compilation_info());
        let mut messages: Vec<ShaderMessage> = info
            .messages
            .iter()
            .filter(|m| m.message_type == wgpu::CompilationMessageType::Error)
            .map(|m| {
                let (file, line) = match &m.location {
                    Some(loc) => map_line(parts, loc.line_number),
                    None => (String::new(), 0),
                };
                ShaderMessage {
                    file,
                    line,
                    column: m.location.map_or(0, |l| l.line_position),
                    message: m.message.trim().to_string(),
                }
            })
            .collect();
        if messages.is_empty()
            && let Some(e) = scope_error
        {
            messages.push(ShaderMessage {
                file: String::new(),
                line: 0,
                column: 0,
                message: format_error_chain(&e),
            });
        }
        if messages.is_empty() {
            Ok(module)
        } else {
            Err(GpuError::ShaderCompile {
                label: label.to_string(),
                messages,
            })
        }
    }

    /// A buffer checked against the device limit and created inside error scopes.
    pub fn create_buffer(
        &self,
        label: &str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> GpuResult<wgpu::Buffer> {
        let max = self.report.limits.max_buffer_size;
        if size > max {
            return Err(GpuError::Capacity(format!(
                "buffer '{label}' needs {size} bytes, device max is {max}"
            )));
        }
        // wgpu requires a non-zero size multiple of 4 for mapping/copies; round up.
        let size = size.max(16).div_ceil(16) * 16;
        self.scoped(label, || {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        })
    }

    /// Block until all submitted work is done, then `check()`.
    pub fn wait(&self) -> GpuResult<()> {
        self.device.poll(wgpu::PollType::wait_indefinitely())?;
        self.check()
    }

    /// Copy `count` elements of `T` from `buffer` (starting at element `first`) back to the host.
    /// The buffer needs `COPY_SRC`.
    pub fn read_buffer<T: bytemuck::Pod>(
        &self,
        buffer: &wgpu::Buffer,
        first: u64,
        count: u64,
    ) -> GpuResult<Vec<T>> {
        let elem = std::mem::size_of::<T>() as u64;
        let bytes = count * elem;
        if bytes == 0 {
            return Ok(Vec::new());
        }
        let padded = bytes.div_ceil(wgpu::COPY_BUFFER_ALIGNMENT) * wgpu::COPY_BUFFER_ALIGNMENT;
        let staging = self.create_buffer(
            "sph.readback",
            padded,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        )?;
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sph.readback"),
            });
        enc.copy_buffer_to_buffer(buffer, first * elem, &staging, 0, Some(padded));
        self.queue.submit([enc.finish()]);
        let (tx, rx) = mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, 0..padded, move |r| {
            // The receiver lives until recv below; a send error only means we already gave up.
            let _ = tx.send(r);
        });
        self.device.poll(wgpu::PollType::wait_indefinitely())?;
        let label = "sph.readback".to_string();
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                return Err(GpuError::Map {
                    label,
                    message: e.to_string(),
                });
            }
            Err(e) => {
                return Err(GpuError::Map {
                    label,
                    message: e.to_string(),
                });
            }
        }
        let out = {
            let view = staging
                .get_mapped_range(0..padded)
                .map_err(|e| GpuError::Map {
                    label: label.clone(),
                    message: e.to_string(),
                })?;
            let all: &[u8] = &view;
            bytemuck::pod_collect_to_vec::<u8, T>(&all[..bytes as usize])
        };
        staging.unmap();
        self.check()?;
        Ok(out)
    }
}

/// Map a 1-based line of the concatenated source back to (file, line).
fn map_line(parts: &[(&str, &str)], line: u32) -> (String, u32) {
    let mut first = 1u32;
    for (name, src) in parts {
        // Each part is followed by one '\n' we added.
        let n = src.lines().count() as u32 + u32::from(src.ends_with('\n'));
        if line < first + n.max(1) {
            return ((*name).to_string(), line - first + 1);
        }
        first += n.max(1);
    }
    (
        parts.last().map_or(String::new(), |p| p.0.to_string()),
        line,
    )
}

/// wgpu's Display for validation errors is terse; append the source chain.
fn format_error_chain(e: &wgpu::Error) -> String {
    let mut s = e.to_string();
    let mut src = std::error::Error::source(e);
    while let Some(inner) = src {
        let t = inner.to_string();
        if !s.contains(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        src = inner.source();
    }
    s
}

/// Split a workgroup count over (x, y) so that neither exceeds `max_per_dim`
/// (65535 on every adapter we know). The shader rebuilds the linear id as
/// `wg.x + wg.y * num_workgroups.x`.
pub fn dispatch_dims(groups: u32, max_per_dim: u32) -> (u32, u32) {
    if groups <= max_per_dim {
        return (groups.max(1), 1);
    }
    let y = groups.div_ceil(max_per_dim);
    let x = groups.div_ceil(y);
    (x, y)
}
