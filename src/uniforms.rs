//! The per-step constants shared with WGSL: [`SimUniforms`], the twin of `struct SimUniforms` in
//! `shaders/common.wgsl` (`tests/gpu_layout.rs` checks sizes and offsets through naga), and the
//! `FLAG_*` bits of its `flags` word. Both backends read it; neither owns it.

use crate::grid::Grid;
use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// Per-step constants, laid out exactly like `struct SimUniforms` in `shaders/common.wgsl`.
/// Every field is a 4-byte scalar; the struct is padded to a multiple of 16 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct SimUniforms {
    /// Grid origin x (m).
    pub origin_x: f32,
    /// Grid origin y (m).
    pub origin_y: f32,
    /// Grid origin z (m).
    pub origin_z: f32,
    /// Grid cell size (= h) (m).
    pub cell: f32,
    /// Cells along x.
    pub nx: u32,
    /// Cells along y.
    pub ny: u32,
    /// Cells along z.
    pub nz: u32,
    /// Total cells.
    pub n_cells: u32,
    /// Domain min x.
    pub dmin_x: f32,
    /// Domain min y.
    pub dmin_y: f32,
    /// Domain min z.
    pub dmin_z: f32,
    /// Particle spacing dp.
    pub dp: f32,
    /// Domain max x.
    pub dmax_x: f32,
    /// Domain max y.
    pub dmax_y: f32,
    /// Domain max z.
    pub dmax_z: f32,
    /// Support radius h.
    pub h: f32,
    /// Gravity x.
    pub g_x: f32,
    /// Gravity y.
    pub g_y: f32,
    /// Gravity z.
    pub g_z: f32,
    /// Time step of this step (s).
    pub dt: f32,
    /// Active fluid particles.
    pub n: u32,
    /// Boundary particles.
    pub n_boundary: u32,
    /// Method: 0 dfsph, 1 wcsph, 2 seed.
    pub method: u32,
    /// Feature flags (`FLAG_*`).
    pub flags: u32,
    /// Fluid particle mass (kg).
    pub mass: f32,
    /// Rest density ρ0.
    pub rho0: f32,
    /// Kinematic viscosity ν.
    pub viscosity: f32,
    /// XSPH ε.
    pub xsph: f32,
    /// Surface tension γ.
    pub surface_tension: f32,
    /// Tait B = ρ0 c0²/γ (WCSPH) or seed stiffness k.
    pub stiffness: f32,
    /// Speed clamp (0 = off).
    pub max_speed: f32,
    /// Seed neighbour cap (0 = none).
    pub seed_cap: u32,
    /// Step index (seeds the seed method's random scan offset).
    pub step: u32,
    /// Velocity damping rate c of the settle phase (1/s; 0 = none): the kick divides the new
    /// velocity by 1 + c·dt.
    pub damping: f32,
    /// The no-slip faces of the domain, a bit each (`scene::Face::bit`; 0 = all free-slip).
    pub no_slip: u32,
}

/// `flags`: the viscosity/XSPH pass ran, so `accel` holds non-pressure accelerations.
pub const FLAG_ACCEL: u32 = 1;
/// `flags`: integrate adds `dt * (g + accel)` to the velocity.
pub const FLAG_KICK: u32 = 2;
/// `flags`: integrate moves positions by `dt * v` and applies the escape guard.
pub const FLAG_DRIFT: u32 = 4;

impl SimUniforms {
    /// The grid described by these uniforms.
    pub fn grid(&self) -> Grid {
        Grid {
            origin: Vec3::new(self.origin_x, self.origin_y, self.origin_z),
            cell: self.cell,
            dims: glam::UVec3::new(self.nx, self.ny, self.nz),
        }
    }
    /// Gravity.
    pub fn gravity(&self) -> Vec3 {
        Vec3::new(self.g_x, self.g_y, self.g_z)
    }
    /// Domain min.
    pub fn dmin(&self) -> Vec3 {
        Vec3::new(self.dmin_x, self.dmin_y, self.dmin_z)
    }
    /// Domain max.
    pub fn dmax(&self) -> Vec3 {
        Vec3::new(self.dmax_x, self.dmax_y, self.dmax_z)
    }
}

/// Uniforms carrying only the grid and a count (for the one-off boundary stages).
pub fn grid_uniforms(g: &Grid, n: usize) -> SimUniforms {
    let mut u: SimUniforms = Zeroable::zeroed();
    u.origin_x = g.origin.x;
    u.origin_y = g.origin.y;
    u.origin_z = g.origin.z;
    u.cell = g.cell;
    u.nx = g.dims.x;
    u.ny = g.dims.y;
    u.nz = g.dims.z;
    u.n_cells = g.num_cells() as u32;
    u.n = n as u32;
    u.n_boundary = n as u32;
    u.h = g.cell;
    u
}
