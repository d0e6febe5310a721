//! Packing `sensor_msgs/PointCloud2` from a solver [`Frame`], with a point cap.
//!
//! Owns: the cloud layout (ROS.md): `height = 1`, `width = N`, little-endian, `is_dense = true`,
//! float32 fields at packed offsets in the order asked for, `point_step = 4·fields`,
//! `row_step = point_step·width`; and the decimation that keeps a cloud under
//! `cloud_max_points`.
//! Reads: a `Frame` (positions, velocities, density, pressure, ids). Writes: a `PointCloud2`
//! (reusing a buffer).
//!
//! Decimation keeps the particles whose *id* is a multiple of `k = ceil(n / max_points)`, so the
//! same particles are shown frame after frame (the solver re-sorts its arrays every step, so an
//! index stride would flicker), then truncates to `max_points`.
//!
//! Tiles: a cloud larger than `cloud_tile_bytes` goes out as [`tiles`], T messages with the
//! cloud's header in which tile t holds points t, t + T, t + 2T, … of the cloud. The cloud's
//! points follow the solver's cell order, so each tile is an even subsample of the whole fluid:
//! a viewer that shows only the latest message sees all of the liquid, thinner, and one that
//! keeps the messages of a stamp sees every point.

use crate::backend::Frame;
use crate::ros::msgs::{Header, PointCloud2, PointField};

/// Why a cloud could not be built.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum CloudError {
    /// An empty field list.
    #[error("a cloud needs at least one field")]
    NoFields,
    /// A field name that is not one of [`CLOUD_FIELDS`].
    #[error("unknown cloud field '{0}' (one of: x, y, z, vx, vy, vz, speed, density, pressure)")]
    UnknownField(String),
    /// The same field twice.
    #[error("cloud field '{0}' appears twice")]
    DuplicateField(String),
    /// More bytes than a PointCloud2 can describe.
    #[error("cloud of {points} points × {fields} fields is too large for a PointCloud2")]
    TooLarge {
        /// Points.
        points: usize,
        /// Fields.
        fields: usize,
    },
}

/// Cloud field names the node can publish, in the parameter's vocabulary.
pub const CLOUD_FIELDS: &[&str] = &[
    "x", "y", "z", "vx", "vy", "vz", "speed", "density", "pressure",
];

/// One float32 cloud field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudField {
    /// Position x (m).
    X,
    /// Position y (m).
    Y,
    /// Position z (m).
    Z,
    /// Velocity x (m/s).
    Vx,
    /// Velocity y (m/s).
    Vy,
    /// Velocity z (m/s).
    Vz,
    /// |v| (m/s).
    Speed,
    /// Density (kg/m³).
    Density,
    /// Pressure (Pa).
    Pressure,
}

impl CloudField {
    /// Parses a field name.
    pub fn parse(name: &str) -> Option<CloudField> {
        Some(match name {
            "x" => CloudField::X,
            "y" => CloudField::Y,
            "z" => CloudField::Z,
            "vx" => CloudField::Vx,
            "vy" => CloudField::Vy,
            "vz" => CloudField::Vz,
            "speed" => CloudField::Speed,
            "density" => CloudField::Density,
            "pressure" => CloudField::Pressure,
            _ => return None,
        })
    }

    /// The field's name in the cloud.
    pub fn name(self) -> &'static str {
        match self {
            CloudField::X => "x",
            CloudField::Y => "y",
            CloudField::Z => "z",
            CloudField::Vx => "vx",
            CloudField::Vy => "vy",
            CloudField::Vz => "vz",
            CloudField::Speed => "speed",
            CloudField::Density => "density",
            CloudField::Pressure => "pressure",
        }
    }

    fn value(self, f: &Frame, i: usize) -> f32 {
        let at = |v: &[f32]| v.get(i).copied().unwrap_or(0.0);
        match self {
            CloudField::X => f.pos[i].x,
            CloudField::Y => f.pos[i].y,
            CloudField::Z => f.pos[i].z,
            CloudField::Vx => f.vel[i].x,
            CloudField::Vy => f.vel[i].y,
            CloudField::Vz => f.vel[i].z,
            CloudField::Speed => f.vel[i].truncate().length(),
            CloudField::Density => at(&f.density),
            CloudField::Pressure => at(&f.pressure),
        }
    }
}

/// Parses and checks a field list (non-empty, known names, no duplicates).
pub fn parse_fields(names: &[String]) -> Result<Vec<CloudField>, CloudError> {
    if names.is_empty() {
        return Err(CloudError::NoFields);
    }
    let mut out = Vec::with_capacity(names.len());
    for n in names {
        let f = CloudField::parse(n).ok_or_else(|| CloudError::UnknownField(n.clone()))?;
        if out.contains(&f) {
            return Err(CloudError::DuplicateField(n.clone()));
        }
        out.push(f);
    }
    Ok(out)
}

/// Size in bytes of the `data` of `points` points of `fields` float32 fields.
pub fn data_len(points: usize, fields: usize) -> usize {
    points.saturating_mul(fields).saturating_mul(4)
}

/// The id stride that brings `n` particles to at most about `max_points` (1 = every particle;
/// `max_points` 0 = no cap).
pub fn decimation(n: usize, max_points: usize) -> usize {
    if max_points == 0 || n <= max_points {
        1
    } else {
        n.div_ceil(max_points)
    }
}

/// A cloud of `width` points of the float32 fields `names`, packed in that order, over `data`
/// (`width` × 4 bytes per field): the layout every cloud of the node shares.
fn float32_cloud(
    header: Header,
    names: &[&str],
    width: usize,
    data: Vec<u8>,
) -> Result<PointCloud2, CloudError> {
    let too_large = || CloudError::TooLarge {
        points: width,
        fields: names.len(),
    };
    let point_step = u32::try_from(names.len() * 4).map_err(|_| too_large())?;
    let width_u32 = u32::try_from(width).map_err(|_| too_large())?;
    let row_step = point_step.checked_mul(width_u32).ok_or_else(too_large)?;
    let fields = names
        .iter()
        .enumerate()
        .map(|(k, name)| PointField {
            name: (*name).to_string(),
            offset: (k * 4) as u32,
            datatype: PointField::FLOAT32,
            count: 1,
        })
        .collect();
    Ok(PointCloud2 {
        header,
        height: 1,
        width: width_u32,
        fields,
        is_bigendian: false,
        point_step,
        row_step,
        data,
        is_dense: true,
    })
}

/// Builds the cloud of `frame`'s active particles, at most `max_points` of them (0 = all),
/// reusing `buf`'s allocation for `data`. `surface_only`: only the particles the frame flags as
/// free surface ([`Frame::surface`]); a frame without flags (none computed yet: the first frame
/// after the switch, or a paused solver) shows every particle.
pub fn build_cloud(
    header: Header,
    frame: &Frame,
    fields: &[CloudField],
    max_points: usize,
    surface_only: bool,
    mut buf: Vec<u8>,
) -> Result<PointCloud2, CloudError> {
    if fields.is_empty() {
        return Err(CloudError::NoFields);
    }
    let n = frame.n.min(frame.pos.len()).min(frame.vel.len());
    let only = (surface_only && frame.surface.len() >= n).then(|| &frame.surface[..n]);
    let shown = only.map_or(n, |s| s.iter().filter(|&&f| f).count());
    let k = decimation(shown, max_points) as u32;
    let cap = if max_points == 0 { n } else { max_points };
    let stride = fields.len() * 4;
    buf.clear();
    buf.reserve(cap.min(n) * stride);
    let mut width = 0usize;
    for i in 0..n {
        if width == cap {
            break;
        }
        if only.is_some_and(|s| !s[i]) {
            continue;
        }
        let id = frame.id.get(i).copied().unwrap_or(i as u32);
        if k > 1 && id % k != 0 {
            continue;
        }
        for f in fields {
            buf.extend_from_slice(&f.value(frame, i).to_le_bytes());
        }
        width += 1;
    }
    let names: Vec<&str> = fields.iter().map(|f| f.name()).collect();
    float32_cloud(header, &names, width, buf)
}

/// How many tiles of at most `max_bytes` of data a cloud of `points` points of `point_step`
/// bytes needs (1 with `max_bytes` 0, for an empty cloud, or for one that fits).
pub fn tile_count(points: usize, point_step: usize, max_bytes: usize) -> usize {
    let per_tile = if max_bytes == 0 {
        points
    } else {
        (max_bytes / point_step.max(1)).max(1)
    };
    points.div_ceil(per_tile.max(1)).max(1)
}

/// Splits `cloud` into [`tile_count`] interleaved tiles of at most `max_bytes` of data each
/// (see the module docs), each with the cloud's header, fields and layout; a cloud that fits
/// comes back whole, as the only tile.
pub fn tiles(cloud: PointCloud2, max_bytes: usize) -> Vec<PointCloud2> {
    let step = cloud.point_step as usize;
    let points = cloud.width as usize;
    let count = tile_count(points, step, max_bytes);
    if count == 1 || step == 0 {
        return vec![cloud];
    }
    let mut data: Vec<Vec<u8>> = (0..count)
        .map(|t| Vec::with_capacity((points - t).div_ceil(count) * step))
        .collect();
    for (j, point) in cloud.data.chunks_exact(step).enumerate() {
        data[j % count].extend_from_slice(point);
    }
    data.into_iter()
        .map(|d| {
            let width = (d.len() / step) as u32;
            PointCloud2 {
                header: cloud.header.clone(),
                height: 1,
                width,
                fields: cloud.fields.clone(),
                is_bigendian: cloud.is_bigendian,
                point_step: cloud.point_step,
                row_step: cloud.point_step * width,
                data: d,
                is_dense: cloud.is_dense,
            }
        })
        .collect()
}

/// `fluid/voxels`: the occupied voxels as a cloud of their centres with a `fill` field
/// (float32 x, y, z, fill), in the same layout as the particle cloud.
pub fn voxel_cloud(
    header: Header,
    voxels: &[crate::regions::Voxel],
) -> Result<PointCloud2, CloudError> {
    let mut data = Vec::with_capacity(voxels.len() * 16);
    for v in voxels {
        for x in [v.center[0], v.center[1], v.center[2], v.fill] {
            data.extend_from_slice(&x.to_le_bytes());
        }
    }
    float32_cloud(header, &["x", "y", "z", "fill"], voxels.len(), data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    fn frame(n: usize) -> Frame {
        Frame {
            n,
            pos: (0..n).map(|i| Vec4::new(i as f32, 1.0, 2.0, 0.0)).collect(),
            vel: (0..n).map(|_| Vec4::new(3.0, 4.0, 0.0, 0.0)).collect(),
            id: (0..n as u32).rev().collect(),
            density: vec![1000.0; n],
            pressure: vec![5.0; n],
            nbr: vec![0; n],
            surface: (0..n).map(|i| i % 3 == 0).collect(),
            t: 0.0,
            steps: 0,
        }
    }

    fn floats(c: &PointCloud2) -> Vec<f32> {
        c.data
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    }

    #[test]
    fn packs_interleaved_le() {
        let fields = parse_fields(&["x".into(), "speed".into(), "density".into()]).expect("valid");
        let c = build_cloud(Header::default(), &frame(2), &fields, 0, false, Vec::new())
            .expect("valid");
        assert_eq!(
            (c.width, c.height, c.point_step, c.row_step),
            (2, 1, 12, 24)
        );
        assert_eq!(
            c.fields.iter().map(|f| f.offset).collect::<Vec<_>>(),
            vec![0, 4, 8]
        );
        assert!(c.is_dense && !c.is_bigendian);
        assert_eq!(floats(&c), vec![0.0, 5.0, 1000.0, 1.0, 5.0, 1000.0]);
    }

    #[test]
    fn rejects_bad_fields() {
        assert_eq!(parse_fields(&[]), Err(CloudError::NoFields));
        assert_eq!(
            parse_fields(&["w".into()]),
            Err(CloudError::UnknownField("w".into()))
        );
        assert_eq!(
            parse_fields(&["x".into(), "x".into()]),
            Err(CloudError::DuplicateField("x".into()))
        );
    }

    #[test]
    fn decimates_by_id_under_the_cap() {
        assert_eq!(decimation(10, 0), 1);
        assert_eq!(decimation(10, 10), 1);
        assert_eq!(decimation(10, 4), 3);
        let fields = [CloudField::X];
        let c = build_cloud(Header::default(), &frame(10), &fields, 4, false, Vec::new())
            .expect("valid");
        // ids are 9..0 for x = 0..9: ids 9, 6, 3, 0 are kept (x = 0, 3, 6, 9).
        assert_eq!(floats(&c), vec![0.0, 3.0, 6.0, 9.0]);
        assert_eq!(c.row_step as usize, c.data.len());
        let c = build_cloud(Header::default(), &frame(10), &fields, 3, false, Vec::new())
            .expect("valid");
        assert!(c.width <= 3);
    }

    #[test]
    fn a_surface_cloud_shows_the_flagged_particles_and_falls_back_without_flags() {
        let fields = [CloudField::X];
        // the test frame flags every third index (x = 0, 3, 6, 9)
        let c = build_cloud(Header::default(), &frame(10), &fields, 0, true, Vec::new())
            .expect("valid");
        assert_eq!(floats(&c), vec![0.0, 3.0, 6.0, 9.0]);
        // decimated among the flagged ones: 4 flagged, at most 2 shown
        let c = build_cloud(Header::default(), &frame(10), &fields, 2, true, Vec::new())
            .expect("valid");
        assert!(
            c.width == 2 && floats(&c).iter().all(|x| (*x as usize).is_multiple_of(3)),
            "{c:?}"
        );
        let mut unflagged = frame(10);
        unflagged.surface.clear();
        let c = build_cloud(Header::default(), &unflagged, &fields, 0, true, Vec::new())
            .expect("valid");
        assert_eq!(c.width, 10, "no flags yet: every particle");
    }

    #[test]
    fn tiles_partition_the_cloud_into_even_subsamples_under_the_size() {
        let fields = [CloudField::X, CloudField::Y];
        let f = frame(1000);
        let whole =
            build_cloud(Header::default(), &f, &fields, 0, false, Vec::new()).expect("valid");
        assert_eq!(tile_count(1000, 8, 0), 1);
        assert_eq!(tile_count(1000, 8, 8000), 1);
        assert_eq!(tile_count(1000, 8, 7999), 2);
        assert_eq!(tile_count(1000, 8, 3), 1000, "at least one point a tile");
        assert_eq!(tile_count(0, 8, 100), 1);
        assert_eq!(tiles(whole.clone(), 0), vec![whole.clone()]);
        let t = tiles(whole.clone(), 800);
        assert_eq!(t.len(), 10);
        let mut xs: Vec<f32> = Vec::new();
        for tile in &t {
            assert!(
                tile.data.len() <= 800 && tile.width == 100,
                "{}",
                tile.width
            );
            assert_eq!(tile.row_step as usize, tile.data.len());
            assert_eq!(
                (tile.header.clone(), tile.fields.clone()),
                (whole.header.clone(), whole.fields.clone())
            );
            let x: Vec<f32> = floats(tile).chunks(2).map(|p| p[0]).collect();
            // interleaved: every tile spans the whole cloud, in steps of the tile count
            assert!(x.windows(2).all(|w| w[1] - w[0] == 10.0), "{x:?}");
            assert!(x[0] < 10.0 && x[x.len() - 1] >= 990.0);
            xs.extend(x);
        }
        xs.sort_by(f32::total_cmp);
        assert_eq!(
            xs,
            (0..1000).map(|i| i as f32).collect::<Vec<_>>(),
            "every point once"
        );
        // an uneven split: 1000 points into 3 tiles of 334, 333, 333
        let t = tiles(whole, 2672);
        assert_eq!(
            t.iter().map(|c| c.width).collect::<Vec<_>>(),
            vec![334, 333, 333]
        );
    }

    #[test]
    fn empty_cloud_is_valid() {
        let c = build_cloud(
            Header::default(),
            &frame(0),
            &[CloudField::X],
            10,
            false,
            Vec::new(),
        )
        .expect("valid");
        assert_eq!((c.width, c.row_step, c.data.len()), (0, 0, 0));
    }
}
