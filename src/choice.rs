//! Which backend a simulation runs on: [`BackendChoice`] (the `backend` parameter, `--backend`)
//! and [`make_backend`]. The one module that knows both backends.

use crate::backend::{Backend, Statics};
use crate::cpu::CpuSolver;
use crate::gpu::{AdapterPolicy, GpuContext, GpuError, GpuSolver};
use crate::particles::Particles;

/// Which backend a simulation runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A real GPU (discrete or integrated) when there is one, else the CPU backend (on a
    /// CPU-only adapter such as lavapipe the CPU backend is faster: see the README).
    #[default]
    Auto,
    /// wgpu on any adapter, lavapipe included.
    Gpu,
    /// The CPU reference.
    Cpu,
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "gpu" => Ok(Self::Gpu),
            "cpu" => Ok(Self::Cpu),
            o => Err(format!("unknown backend '{o}' (want auto|gpu|cpu)")),
        }
    }
}

impl BackendChoice {
    /// Whether [`make_backend`] builds the CPU backend for this choice: `cpu`, or `auto` where no
    /// real GPU exists (`auto` also falls back when the GPU backend fails to come up, which only
    /// trying tells).
    pub fn runs_on_cpu(self) -> bool {
        match self {
            BackendChoice::Cpu => true,
            BackendChoice::Gpu => false,
            BackendChoice::Auto => !crate::gpu::device::has_adapter(AdapterPolicy::Gpu),
        }
    }
}

/// Builds the backend `choice` asks for. `auto` falls back to the CPU backend when no real GPU
/// exists or when bringing the GPU backend up fails (the typed error is logged); `gpu` returns
/// the error instead.
pub fn make_backend(
    choice: BackendChoice,
    statics: &Statics,
    p: Particles,
) -> Result<Box<dyn Backend>, GpuError> {
    match choice {
        BackendChoice::Cpu => Ok(Box::new(CpuSolver::new(statics, p))),
        BackendChoice::Gpu => {
            let ctx = GpuContext::new(AdapterPolicy::Auto)?;
            Ok(Box::new(GpuSolver::new(ctx, statics, &p)?))
        }
        BackendChoice::Auto => match GpuContext::new(AdapterPolicy::Gpu)
            .and_then(|ctx| GpuSolver::new(ctx, statics, &p))
        {
            Ok(g) => Ok(Box::new(g)),
            Err(e) => {
                if matches!(e, GpuError::NoAdapter { .. }) {
                    // what auto is for: no real GPU here
                    log::info!("backend auto: using the CPU backend ({e})");
                } else {
                    log::warn!("backend auto: the GPU backend failed, using the CPU backend ({e})");
                }
                Ok(Box::new(CpuSolver::new(statics, p)))
            }
        },
    }
}
