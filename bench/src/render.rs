//! Side views (x–z) of the particles, coloured by speed or pressure, with the Martin & Moyce
//! front marked for the dam break (`sph_bench render`, `sph_bench validate … --png`). Drawn with
//! plotters' bitmap backend; text needs a TrueType font from the system (DejaVu or Liberation):
//! without one the picture is drawn without labels.
//!
//! Reads: a [`Frame`] and the scene. Writes: a PNG file.

use super::{BenchError, plot_err};
use plotters::prelude::*;
use sph_fluid::backend::Frame;
use sph_fluid::scene::{Obstacle, Scene};
use sph_fluid::solver::Simulation;
use std::sync::OnceLock;

/// What the colour shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorBy {
    /// |v| (m/s).
    Speed,
    /// Pressure (Pa).
    Pressure,
}

/// Picture settings.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Colour field.
    pub color: ColorBy,
    /// Column width a (m) of a Martin & Moyce dam break: marks their front at the frame's time.
    pub dam_break_a: Option<f64>,
    /// Title line.
    pub title: String,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 1200,
            height: 600,
            color: ColorBy::Speed,
            dam_break_a: None,
            title: String::new(),
        }
    }
}

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers a system font for plotters' `ab_glyph` text once; false when none was found.
pub fn have_font() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        for p in FONT_PATHS {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// A blue → cyan → yellow → red ramp for `s` in [0, 1].
pub fn ramp(s: f64) -> RGBColor {
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let stops: [(f64, [f64; 3]); 4] = [
        (0.0, [30.0, 60.0, 200.0]),
        (0.35, [40.0, 200.0, 230.0]),
        (0.7, [250.0, 220.0, 40.0]),
        (1.0, [220.0, 30.0, 30.0]),
    ];
    for w in stops.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if s <= b {
            let f = (s - a) / (b - a);
            let c = |k: usize| (ca[k] + f * (cb[k] - ca[k])) as u8;
            return RGBColor(c(0), c(1), c(2));
        }
    }
    RGBColor(220, 30, 30)
}

/// The simulated front: the largest x + dp/2 among particles with enough fluid neighbours.
pub fn frame_front(f: &Frame, dp: f64) -> f64 {
    (0..f.n)
        .filter(|&i| f.nbr[i] >= sph_fluid::validate::dam_break::FRONT_MIN_NEIGHBORS)
        .map(|i| f.pos[i].x as f64 + 0.5 * dp)
        .fold(0.0, f64::max)
}

/// The particles of `f` flagged as free surface ([`Frame::surface`]; none when it has no flags).
pub fn surface_only(f: &Frame) -> Frame {
    let keep: Vec<usize> = (0..f.n)
        .filter(|&i| f.surface.get(i) == Some(&true))
        .collect();
    let pick = |v: &Vec<_>| keep.iter().map(|&i| v[i]).collect();
    Frame {
        n: keep.len(),
        pos: pick(&f.pos),
        vel: pick(&f.vel),
        id: keep.iter().map(|&i| f.id[i]).collect(),
        density: keep.iter().map(|&i| f.density[i]).collect(),
        pressure: keep.iter().map(|&i| f.pressure[i]).collect(),
        nbr: keep.iter().map(|&i| f.nbr[i]).collect(),
        surface: vec![true; keep.len()],
        t: f.t,
        steps: f.steps,
    }
}

/// Renders the simulation's current frame to `path`.
pub fn render_sim(sim: &mut Simulation, path: &str, opt: &RenderOptions) -> Result<(), BenchError> {
    let scene = sim.scene().clone();
    let frame = sim.frame().clone();
    render_frame(&scene, &frame, path, opt)
}

/// Renders a frame of `scene` to `path` (side view: x right, z up; y is projected away).
pub fn render_frame(
    scene: &Scene,
    f: &Frame,
    path: &str,
    opt: &RenderOptions,
) -> Result<(), BenchError> {
    let text = have_font();
    let (dmin, dmax) = scene.domain();
    let dp = scene.params.particle_spacing;
    let root = BitMapBackend::new(path, (opt.width, opt.height)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let values: Vec<f64> = (0..f.n)
        .map(|i| match opt.color {
            ColorBy::Speed => f.vel[i].truncate().length() as f64,
            ColorBy::Pressure => f.pressure.get(i).copied().unwrap_or(0.0) as f64,
        })
        .collect();
    let vmax = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-12);
    let vmin = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::MAX, f64::min)
        .min(vmax)
        .min(0.0);
    let (plot_area, bar_area) = root.split_horizontally(opt.width.saturating_sub(110).max(10));
    let mut builder = ChartBuilder::on(&plot_area);
    builder.margin(12);
    if text {
        let title = if opt.title.is_empty() {
            format!("t = {:.3} s, {} particles", f.t, f.n)
        } else {
            opt.title.clone()
        };
        builder
            .caption(title, ("sans-serif", 20))
            .x_label_area_size(40)
            .y_label_area_size(55);
    }
    let mut chart = builder
        .build_cartesian_2d(dmin.x as f64..dmax.x as f64, dmin.z as f64..dmax.z as f64)
        .map_err(plot_err)?;
    if text {
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("z (m)")
            .disable_mesh()
            .draw()
            .map_err(plot_err)?;
    }
    // particle radius in pixels: dp/2 in plot units
    let px_per_m = {
        let (w, _) = plot_area.dim_in_pixel();
        w as f64 / (dmax.x - dmin.x).max(1e-9) as f64
    };
    let r = ((0.5 * dp * px_per_m).round() as i32).clamp(1, 12);
    let mut order: Vec<usize> = (0..f.n).collect();
    order.sort_by(|&a, &b| f.pos[b].y.total_cmp(&f.pos[a].y)); // far particles first
    chart
        .draw_series(order.iter().map(|&i| {
            let p = f.pos[i];
            let s = (values[i] - vmin) / (vmax - vmin).max(1e-12);
            Circle::new((p.x as f64, p.z as f64), r, ramp(s).filled())
        }))
        .map_err(plot_err)?;
    for o in &scene.file.obstacles {
        match o {
            Obstacle::Box { min, max, .. } => {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(min[0], min[2]), (max[0], max[2])],
                        BLACK.stroke_width(2),
                    )))
                    .map_err(plot_err)?;
            }
            Obstacle::Sphere { center, radius, .. } => {
                let pts: Vec<(f64, f64)> = (0..=64)
                    .map(|k| {
                        let a = k as f64 / 64.0 * std::f64::consts::TAU;
                        (center[0] + radius * a.cos(), center[2] + radius * a.sin())
                    })
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        pts,
                        BLACK.stroke_width(2),
                    )))
                    .map_err(plot_err)?;
            }
        }
    }
    if let Some(a) = opt.dam_break_a {
        let zt = (dmin.z as f64, dmax.z as f64);
        let sim_x = frame_front(f, dp);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(sim_x, zt.0), (sim_x, zt.1)],
                BLUE.stroke_width(2),
            )))
            .map_err(plot_err)?
            .label("simulated front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        if let Some(x) = super::martin_moyce_front(f.t, a) {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x, zt.0), (x, zt.1)],
                    8,
                    5,
                    RED.stroke_width(3),
                ))
                .map_err(plot_err)?
                .label("Martin & Moyce 1952 front")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(3)));
        }
        if text {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .label_font(("sans-serif", 16))
                .draw()
                .map_err(plot_err)?;
        }
    }
    // colour bar
    let (bw, bh) = bar_area.dim_in_pixel();
    let top = 40i32;
    let bottom = bh as i32 - 50;
    let x0 = 15i32;
    let x1 = (bw as i32 / 3).max(x0 + 10);
    for yy in top..bottom {
        let s = 1.0 - (yy - top) as f64 / (bottom - top).max(1) as f64;
        bar_area
            .draw(&Rectangle::new([(x0, yy), (x1, yy + 1)], ramp(s).filled()))
            .map_err(plot_err)?;
    }
    if text {
        let unit = match opt.color {
            ColorBy::Speed => "|v| m/s",
            ColorBy::Pressure => "p Pa",
        };
        let style = ("sans-serif", 14).into_font();
        bar_area
            .draw(&Text::new(unit.to_string(), (x0, top - 25), style.clone()))
            .map_err(plot_err)?;
        bar_area
            .draw(&Text::new(
                format!("{vmax:.3}"),
                (x1 + 4, top),
                style.clone(),
            ))
            .map_err(plot_err)?;
        bar_area
            .draw(&Text::new(
                format!("{vmin:.3}"),
                (x1 + 4, bottom - 12),
                style,
            ))
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

/// Reads width and height from a PNG file's IHDR chunk (tests check the picture's size).
pub fn png_size(path: &str) -> Option<(u32, u32)> {
    let b = std::fs::read(path).ok()?;
    if b.len() < 24 || &b[1..4] != b"PNG" {
        return None;
    }
    let w = u32::from_be_bytes([b[16], b[17], b[18], b[19]]);
    let h = u32::from_be_bytes([b[20], b[21], b[22], b[23]]);
    Some((w, h))
}
