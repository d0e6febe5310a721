//! The uniform grid: cell size `h`, cell coordinates and linear cell ids (CPU twin of the grid
//! helpers in `shaders/common.wgsl`).
//!
//! Cell ids are `x + nx*(y + ny*z)`, x fastest, so the three cells x-1..x+1 of a row are
//! consecutive and the 27-cell search reads 9 contiguous ranges of the sorted particle arrays.
//! Coordinates are clamped to `[1, dims-2]`, so a neighbour cell always exists.

use glam::{UVec3, Vec3};

/// Grid geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// World position of the corner of cell (0, 0, 0).
    pub origin: Vec3,
    /// Cell edge length (= support radius h).
    pub cell: f32,
    /// Cells per axis.
    pub dims: UVec3,
}

/// The largest grid we build (cells), so a bad scene fails instead of exhausting memory.
pub const MAX_CELLS: u64 = 1 << 28;

impl Grid {
    /// A grid covering `[min, max]` plus two cells of padding on every side (boundary particles
    /// sit up to 1.5 dp outside the domain, and the clamped border cells stay empty).
    pub fn covering(min: Vec3, max: Vec3, cell: f32) -> Grid {
        let origin = min - Vec3::splat(2.0 * cell);
        let ext = (max - min) / cell;
        let dims = UVec3::new(
            ext.x.ceil() as u32 + 4,
            ext.y.ceil() as u32 + 4,
            ext.z.ceil() as u32 + 4,
        );
        Grid { origin, cell, dims }
    }

    /// Number of cells.
    pub fn num_cells(&self) -> u64 {
        self.dims.x as u64 * self.dims.y as u64 * self.dims.z as u64
    }

    /// Clamped integer cell coordinates of a position.
    #[inline]
    pub fn coords(&self, p: Vec3) -> UVec3 {
        let c = ((p - self.origin) / self.cell).floor();
        let hi = self.dims.as_vec3() - Vec3::splat(2.0);
        let c = c.clamp(Vec3::ONE, hi);
        c.as_uvec3()
    }

    /// Linear id of integer cell coordinates.
    #[inline]
    pub fn id(&self, c: UVec3) -> u32 {
        c.x + self.dims.x * (c.y + self.dims.y * c.z)
    }

    /// Linear cell id of a position.
    #[inline]
    pub fn cell_id(&self, p: Vec3) -> u32 {
        self.id(self.coords(p))
    }

    /// The 9 contiguous index ranges `[start, end)` of the sorted arrays covering the 27 cells
    /// around `c`, given the exclusive-scan `cell_start` (length cells + 1).
    #[inline]
    pub fn ranges(&self, c: UVec3, cell_start: &[u32]) -> [(u32, u32); 9] {
        let mut out = [(0, 0); 9];
        let mut k = 0;
        for dz in 0..3u32 {
            for dy in 0..3u32 {
                let first = self.id(UVec3::new(c.x - 1, c.y + dy - 1, c.z + dz - 1)) as usize;
                out[k] = (cell_start[first], cell_start[first + 3]);
                k += 1;
            }
        }
        out
    }
}
