//! `sph_bench pareto`: run time against error. Every method runs the same two cases at the same
//! resolutions in one process: the Martin & Moyce dam break (mean front error over their 15
//! points; the run stops after the last one) and the hydrostatic tank (slab pressure error and
//! average density error at the end). Wall time counts the solver's steps only (measurements
//! excluded), for ours and for salva3d alike.
//!
//! Writes `pareto.csv`, `pareto.md` and `pareto.png` into the output folder; rows can also be
//! printed as JSON lines.
//!
//! Reads: the validation cases. Writes: the three files.

use super::{BenchError, plot_err};
use plotters::prelude::*;
use serde::Serialize;
use sph_fluid::choice::BackendChoice;
use sph_fluid::params::{LinearSolver, Method, ParamValue};
use sph_fluid::scene::Scene;
use sph_fluid::solver::Simulation;
use sph_fluid::validate::{CaseConfig, dam_break, hydrostatic};
use std::fmt::Write as _;

/// One method with its settings.
#[derive(Debug, Clone, PartialEq)]
pub enum MethodSpec {
    /// Our DFSPH with relaxed Jacobi (`dfsph_linear_solver = jacobi`, pinned so that the sweep
    /// compares the two solves rather than what `auto` picked) at a density tolerance (%).
    Dfsph(f64),
    /// Our DFSPH with the two-level solve (`dfsph_linear_solver = twolevel`) at a density
    /// tolerance (%).
    TwoLevel(f64),
    /// Our WCSPH with c0 = factor × v_max.
    Wcsph(f64),
    /// The seed method with a neighbour cap (0 = none).
    Seed(i64),
    /// salva3d's DFSPH at a density tolerance (%).
    Salva(f64),
}

impl MethodSpec {
    /// The method column.
    pub fn method(&self) -> &'static str {
        match self {
            MethodSpec::Dfsph(_) => "dfsph",
            MethodSpec::TwoLevel(_) => "dfsph-twolevel",
            MethodSpec::Wcsph(_) => "wcsph",
            MethodSpec::Seed(_) => "seed",
            MethodSpec::Salva(_) => "salva3d",
        }
    }
    /// The settings column.
    pub fn settings(&self) -> String {
        match self {
            MethodSpec::Dfsph(t) | MethodSpec::TwoLevel(t) | MethodSpec::Salva(t) => {
                format!("tol={t}%")
            }
            MethodSpec::Wcsph(f) => format!("c0={f}*v_max"),
            MethodSpec::Seed(0) => "no cap".into(),
            MethodSpec::Seed(n) => format!("cap={n}"),
        }
    }
    /// Whether the method runs on the CPU only: salva3d (a CPU library).
    pub fn cpu_only(&self) -> bool {
        matches!(self, MethodSpec::Salva(_))
    }
    /// Series label.
    pub fn label(&self) -> String {
        format!("{} {}", self.method(), self.settings())
    }
    /// Whether a `--methods` entry selects this method: `dfsph` (every setting) or
    /// `dfsph@1` (tolerance 1 %), `dfsph-twolevel@0.05`, `wcsph@10` (c0 = 10 v_max), `seed@0`
    /// (no cap), `seed@32`, `salva3d@0.1`.
    pub fn matches(&self, entry: &str) -> bool {
        let (name, setting) = match entry.split_once('@') {
            Some((n, v)) => (n, Some(v)),
            None => (entry, None),
        };
        if name != self.method() {
            return false;
        }
        let Some(v) = setting else { return true };
        let Ok(x) = v.parse::<f64>() else {
            return false;
        };
        match self {
            MethodSpec::Dfsph(t)
            | MethodSpec::TwoLevel(t)
            | MethodSpec::Salva(t)
            | MethodSpec::Wcsph(t) => *t == x,
            MethodSpec::Seed(n) => *n as f64 == x,
        }
    }
}

/// The methods of the sweep, in table order (salva3d last, when compiled in).
pub fn methods() -> Vec<MethodSpec> {
    let mut m = vec![
        MethodSpec::Dfsph(1.0),
        MethodSpec::Dfsph(0.1),
        MethodSpec::Dfsph(0.01),
        MethodSpec::TwoLevel(0.05),
        MethodSpec::Wcsph(10.0),
        MethodSpec::Wcsph(20.0),
        MethodSpec::Wcsph(40.0),
        MethodSpec::Seed(0),
        MethodSpec::Seed(32),
    ];
    if cfg!(feature = "salva") {
        m.push(MethodSpec::Salva(0.1));
    }
    m
}

/// A case of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Case {
    /// Martin & Moyce dam break.
    DamBreak,
    /// Hydrostatic tank.
    Hydrostatic,
}

impl Case {
    /// Name.
    pub fn name(self) -> &'static str {
        match self {
            Case::DamBreak => "dam-break",
            Case::Hydrostatic => "hydrostatic",
        }
    }
}

/// One run of the sweep.
#[derive(Debug, Clone)]
pub struct Job {
    /// Method.
    pub method: MethodSpec,
    /// Case.
    pub case: Case,
    /// a/dp (dam break) or H/dp (hydrostatic).
    pub resolution: usize,
}

/// The sweep's plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Runs, in order.
    pub jobs: Vec<Job>,
    /// Simulated time of the hydrostatic runs (s).
    pub hydro_t: f64,
}

/// The default sweep (fits 30 minutes on the 2-core box): every method at resolution 10 for
/// both cases and at 20 for the dam break, except salva3d at 20 (it alone took over 20 minutes
/// there), and the dam break at 40 for DFSPH 1 %, WCSPH c0 = 10 v_max and the seed method.
/// `quick`: every method at resolution 10, hydrostatic for 0.5 s. `resolutions`, when given,
/// replaces the resolution lists (every method, both cases; `--methods` and `--cases` narrow
/// it).
pub fn plan(quick: bool, resolutions: Option<&[usize]>) -> Plan {
    let ms = methods();
    let mut jobs = Vec::new();
    let push_all = |jobs: &mut Vec<Job>, case: Case, res: usize| {
        for m in &ms {
            jobs.push(Job {
                method: m.clone(),
                case,
                resolution: res,
            });
        }
    };
    if let Some(rs) = resolutions {
        for &r in rs {
            push_all(&mut jobs, Case::DamBreak, r);
            push_all(&mut jobs, Case::Hydrostatic, r);
        }
        return Plan {
            jobs,
            hydro_t: if quick { 0.5 } else { 1.0 },
        };
    }
    if quick {
        push_all(&mut jobs, Case::DamBreak, 10);
        push_all(&mut jobs, Case::Hydrostatic, 10);
        return Plan { jobs, hydro_t: 0.5 };
    }
    push_all(&mut jobs, Case::DamBreak, 10);
    push_all(&mut jobs, Case::Hydrostatic, 10);
    for m in &ms {
        if !matches!(m, MethodSpec::Salva(_)) {
            jobs.push(Job {
                method: m.clone(),
                case: Case::DamBreak,
                resolution: 20,
            });
        }
    }
    for m in [
        MethodSpec::Dfsph(1.0),
        MethodSpec::Wcsph(10.0),
        MethodSpec::Seed(0),
    ] {
        jobs.push(Job {
            method: m,
            case: Case::DamBreak,
            resolution: 40,
        });
    }
    Plan { jobs, hydro_t: 1.0 }
}

/// One row of the table.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Row {
    /// dfsph, wcsph, seed or salva3d.
    pub method: String,
    /// The method's settings.
    pub settings: String,
    /// cpu or gpu: the backend that ran (salva3d: cpu).
    pub backend: String,
    /// dam-break or hydrostatic.
    pub case: String,
    /// a/dp or H/dp.
    pub resolution: usize,
    /// Fluid particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// Wall time of the steps (s).
    pub wall_s: f64,
    /// Simulated time (s).
    pub sim_s: f64,
    /// wall_s / sim_s.
    pub wall_per_sim_s: f64,
    /// Dam break: mean relative front error (%).
    pub front_error_mean_pct: Option<f64>,
    /// Hydrostatic: slab pressure error (%).
    pub pressure_error_pct: Option<f64>,
    /// Hydrostatic: mean density error (%).
    pub density_error_avg_pct: Option<f64>,
    /// Escape-guard corrections (ours) or particles outside the domain at the end (salva3d).
    pub escaped: u64,
    /// Caveats (what could not be measured and why).
    pub note: String,
}

impl Row {
    fn new(job: &Job) -> Row {
        Row {
            method: job.method.method().into(),
            settings: job.method.settings(),
            backend: "cpu".into(),
            case: job.case.name().into(),
            resolution: job.resolution,
            particles: 0,
            steps: 0,
            wall_s: 0.0,
            sim_s: 0.0,
            wall_per_sim_s: 0.0,
            front_error_mean_pct: None,
            pressure_error_pct: None,
            density_error_avg_pct: None,
            escaped: 0,
            note: String::new(),
        }
    }

    /// The error metrics of this row: (name, value).
    pub fn errors(&self) -> Vec<(&'static str, f64)> {
        let mut v = Vec::new();
        if let Some(x) = self.front_error_mean_pct {
            v.push(("front_error_mean_pct", x));
        }
        if let Some(x) = self.pressure_error_pct {
            v.push(("pressure_error_pct", x));
        }
        if let Some(x) = self.density_error_avg_pct {
            v.push(("density_error_avg_pct", x));
        }
        v
    }
}

/// Simulated time of the dam-break runs: just past the last Martin & Moyce front point.
pub fn dam_t_end() -> f64 {
    let t_last = dam_break::front_table().last().map_or(0.0, |p| p.0);
    t_last / (2.0 * 9.81 / dam_break::A).sqrt() + 2e-3
}

fn our_config(job: &Job) -> CaseConfig {
    let mut cfg = CaseConfig::new(Method::Dfsph, job.resolution);
    match job.method {
        MethodSpec::Dfsph(t) => {
            cfg.density_tol_pct = Some(t);
            let jacobi = ParamValue::String(LinearSolver::Jacobi.to_string());
            cfg.extra.push(("dfsph_linear_solver".into(), jacobi));
        }
        MethodSpec::Salva(t) => cfg.density_tol_pct = Some(t),
        MethodSpec::TwoLevel(t) => {
            cfg.density_tol_pct = Some(t);
            let twolevel = ParamValue::String(LinearSolver::TwoLevel.to_string());
            cfg.extra.push(("dfsph_linear_solver".into(), twolevel));
        }
        MethodSpec::Wcsph(_) => cfg.solver = Method::Wcsph,
        MethodSpec::Seed(n) => {
            cfg.solver = Method::Seed;
            cfg.seed_cap = Some(n);
        }
    }
    if let MethodSpec::Wcsph(f) = job.method {
        // c0 = f · v_max with v_max from the scene's own estimate
        let scene = case_scene(job.case, &cfg);
        cfg.c0 = Some(f * scene.v_max_estimate(&scene.params));
    }
    cfg
}

fn case_scene(case: Case, cfg: &CaseConfig) -> Scene {
    match case {
        Case::DamBreak => dam_break::scene(cfg),
        Case::Hydrostatic => hydrostatic::scene(cfg),
    }
}

/// Runs one job.
pub fn run_job(job: &Job, hydro_t: f64, backend: BackendChoice) -> Result<Row, BenchError> {
    let mut row = Row::new(job);
    let mut cfg = our_config(job);
    cfg.backend = backend;
    if let MethodSpec::Wcsph(f) = job.method {
        row.settings = format!("c0={f}*v_max={:.2}m/s", cfg.c0.unwrap_or(0.0));
    }
    if let MethodSpec::Salva(tol) = job.method {
        return run_salva(job, &cfg, tol, hydro_t, row);
    }
    match job.case {
        Case::DamBreak => {
            let mut sim = cfg.simulation(dam_break::scene(&cfg))?;
            row.particles = sim.len();
            let k = (2.0 * 9.81 / dam_break::A).sqrt();
            let mut fronts = vec![(0.0, 1.0)];
            sim.run_until(dam_t_end(), |s, st| {
                let (xf, _) = dam_break::front_and_height(s);
                fronts.push((st.t * k, xf / dam_break::A));
            })?;
            row.front_error_mean_pct = Some(dam_break::front_error_pct(&fronts, 0.0));
            fill_times(&mut row, &sim);
        }
        Case::Hydrostatic => {
            let (r, sim) = hydrostatic::run(&cfg, hydro_t)?;
            row.particles = r.particles;
            row.pressure_error_pct = Some(r.pressure_error_pct);
            row.density_error_avg_pct = Some(r.density_error_avg_pct);
            fill_times(&mut row, &sim);
        }
    }
    Ok(row)
}

fn fill_times(row: &mut Row, sim: &Simulation) {
    row.backend = sim.backend_name().into();
    row.steps = sim.steps();
    row.wall_s = sim.totals.wall_ms / 1e3;
    row.sim_s = sim.time();
    row.wall_per_sim_s = row.wall_s / row.sim_s.max(1e-12);
    row.escaped = sim.totals.escapes as u64;
}

#[cfg(feature = "salva")]
fn run_salva(
    job: &Job,
    cfg: &CaseConfig,
    tol: f64,
    hydro_t: f64,
    mut row: Row,
) -> Result<Row, BenchError> {
    use super::salva::SalvaSim;
    let scene = case_scene(job.case, cfg);
    let dp = scene.params.particle_spacing;
    let h = 2.0 * dp as f32;
    let mut s = SalvaSim::new(&scene, tol);
    row.particles = scene.positions.len();
    let (dmin, dmax) = scene.domain();
    match job.case {
        Case::DamBreak => {
            let k = (2.0 * 9.81 / dam_break::A).sqrt();
            let mut fronts = vec![(0.0, 1.0)];
            while s.t < dam_t_end() - 1e-12 {
                let _ = s.step();
                let pos = s.positions();
                let nbr = super::neighbor_counts(&pos, h);
                let xf = pos
                    .iter()
                    .zip(&nbr)
                    .filter(|(_, c)| **c >= dam_break::FRONT_MIN_NEIGHBORS)
                    .map(|(p, _)| p.x as f64 + 0.5 * dp)
                    .fold(0.0, f64::max);
                fronts.push((s.t * k, xf / dam_break::A));
            }
            row.front_error_mean_pct = Some(dam_break::front_error_pct(&fronts, 0.0));
        }
        Case::Hydrostatic => {
            while s.t < hydro_t - 1e-12 {
                let _ = s.step();
            }
            let pos = s.positions();
            let kern = sph_fluid::kernel::CubicSpline::new(h);
            let m = (scene.params.rest_density * dp.powi(3)) as f32;
            let rho0 = scene.params.rest_density;
            let top = hydrostatic::HEIGHT as f32 - h;
            let interior: Vec<usize> = (0..pos.len())
                .filter(|&i| {
                    let p = pos[i];
                    p.z < top
                        && (p - dmin).min_element() >= h
                        && (dmax - p).x >= h
                        && (dmax - p).y >= h
                })
                .collect();
            let (mut sum, mut n) = (0.0f64, 0usize);
            for &i in &interior {
                let rho: f32 = pos.iter().map(|q| kern.w((*q - pos[i]).length()) * m).sum();
                sum += ((rho as f64 - rho0) / rho0).abs();
                n += 1;
            }
            row.density_error_avg_pct = if n > 0 {
                Some(100.0 * sum / n as f64)
            } else {
                None
            };
            row.note = "it exposes no pressure field (its DFSPH stiffness and densities are private): no pressure error; density error = fluid summation density of interior particles (>= h from walls) from its positions".into();
        }
    }
    row.escaped = s
        .positions()
        .iter()
        .filter(|p| p.cmplt(dmin - 1e-4).any() || p.cmpgt(dmax + 1e-4).any())
        .count() as u64;
    row.steps = s.steps;
    row.wall_s = s.wall_s;
    row.sim_s = s.t;
    row.wall_per_sim_s = row.wall_s / row.sim_s.max(1e-12);
    Ok(row)
}

#[cfg(not(feature = "salva"))]
fn run_salva(_: &Job, _: &CaseConfig, _: f64, _: f64, mut row: Row) -> Result<Row, BenchError> {
    row.note = "salva3d not compiled in (build with --features salva)".into();
    Ok(row)
}

/// Indices of the rows on the Pareto front of one metric: no other row is both faster and
/// more accurate.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut best = f64::INFINITY;
    let mut front = Vec::new();
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:.4}"))
}

/// The CSV text.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "method,settings,backend,case,resolution,particles,steps,wall_s,sim_s,wall_per_sim_s,front_error_mean_pct,pressure_error_pct,density_error_avg_pct,escaped,note\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.3},{:.4},{:.3},{},{},{},{},\"{}\"",
            r.method,
            r.settings,
            r.backend,
            r.case,
            r.resolution,
            r.particles,
            r.steps,
            r.wall_s,
            r.sim_s,
            r.wall_per_sim_s,
            opt(r.front_error_mean_pct),
            opt(r.pressure_error_pct),
            opt(r.density_error_avg_pct),
            r.escaped,
            r.note.replace('"', "'")
        );
    }
    s
}

/// The markdown table (with a * on the Pareto-front rows of each metric).
pub fn markdown(rows: &[Row]) -> String {
    let fronts = front_sets(rows);
    let mut s = String::from(
        "| case | method | settings | backend | res | particles | steps | wall s | wall s / sim s | front err % | p err % | rho err % | escaped |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (i, r) in rows.iter().enumerate() {
        let mark = |m: &str, x: Option<f64>| match x {
            Some(v) if fronts.iter().any(|(n, f)| *n == m && f.contains(&i)) => {
                format!("**{v:.3}***")
            }
            Some(v) => format!("{v:.3}"),
            None => "–".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.1} | {} | {} | {} | {} |",
            r.case,
            r.method,
            r.settings,
            r.backend,
            r.resolution,
            r.particles,
            r.steps,
            r.wall_s,
            r.wall_per_sim_s,
            mark("front_error_mean_pct", r.front_error_mean_pct),
            mark("pressure_error_pct", r.pressure_error_pct),
            mark("density_error_avg_pct", r.density_error_avg_pct),
            r.escaped
        );
    }
    s.push_str("\n`**x***`: on the Pareto front of that metric (no row is both faster and more accurate).\n");
    let notes: Vec<String> = rows
        .iter()
        .filter(|r| !r.note.is_empty())
        .map(|r| format!("{}: {}", r.method, r.note))
        .collect();
    let mut notes_u = notes.clone();
    notes_u.dedup();
    for n in notes_u {
        let _ = writeln!(s, "\nNote: {n}.");
    }
    s
}

const METRICS: [(&str, &str); 3] = [
    ("front_error_mean_pct", "dam break: mean front error (%)"),
    ("pressure_error_pct", "hydrostatic: pressure error (%)"),
    (
        "density_error_avg_pct",
        "hydrostatic: mean density error (%)",
    ),
];

fn metric(r: &Row, m: &str) -> Option<f64> {
    match m {
        "front_error_mean_pct" => r.front_error_mean_pct,
        "pressure_error_pct" => r.pressure_error_pct,
        _ => r.density_error_avg_pct,
    }
}

/// For each metric, the row indices on its front.
fn front_sets(rows: &[Row]) -> Vec<(&'static str, Vec<usize>)> {
    METRICS
        .iter()
        .map(|(m, _)| {
            let idx: Vec<usize> = (0..rows.len())
                .filter(|&i| metric(&rows[i], m).is_some())
                .collect();
            let pts: Vec<(f64, f64)> = idx
                .iter()
                .map(|&i| {
                    (
                        rows[i].wall_per_sim_s,
                        metric(&rows[i], m).unwrap_or(f64::NAN),
                    )
                })
                .collect();
            (*m, pareto_front(&pts).into_iter().map(|k| idx[k]).collect())
        })
        .collect()
}

const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(23, 190, 207),
    RGBColor(44, 60, 140),
    RGBColor(255, 127, 14),
    RGBColor(214, 39, 40),
    RGBColor(140, 86, 75),
    RGBColor(44, 160, 44),
    RGBColor(120, 200, 80),
    RGBColor(148, 103, 189),
];

/// Draws the plot: one panel per metric, error (log) against wall s per simulated s (log), one
/// series per method (its resolutions joined), the Pareto front as a black dashed line.
pub fn plot(rows: &[Row], path: &str) -> Result<(), BenchError> {
    let text = super::render::have_font();
    let root = BitMapBackend::new(path, (1800, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let panels = root.split_evenly((1, 3));
    let labels: Vec<String> = {
        let mut l: Vec<String> = Vec::new();
        for r in rows {
            let k = series_label(r);
            if !l.contains(&k) {
                l.push(k);
            }
        }
        l
    };
    let fronts = front_sets(rows);
    for (pi, ((m, title), area)) in METRICS.iter().zip(panels.iter()).enumerate() {
        let pts: Vec<(usize, f64, f64)> = rows
            .iter()
            .enumerate()
            .filter_map(|(i, r)| metric(r, m).map(|e| (i, r.wall_per_sim_s, e)))
            .filter(|(_, x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
            .collect();
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (_, x, y) in &pts {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
        if pts.is_empty() {
            (x0, x1, y0, y1) = (1.0, 10.0, 0.1, 10.0);
        }
        let mut b = ChartBuilder::on(area);
        b.margin(15);
        if text {
            b.caption(*title, ("sans-serif", 20))
                .x_label_area_size(45)
                .y_label_area_size(60);
        }
        let mut chart = b
            .build_cartesian_2d(
                (x0 / 1.5..x1 * 1.5).log_scale(),
                (y0 / 1.5..y1 * 1.5).log_scale(),
            )
            .map_err(plot_err)?;
        if text {
            chart
                .configure_mesh()
                .x_desc("wall s per simulated s (cpu)")
                .y_desc("error (%)")
                .x_labels(6)
                .y_labels(8)
                .x_label_formatter(&|v| num(*v))
                .y_label_formatter(&|v| num(*v))
                .draw()
                .map_err(plot_err)?;
        }
        for (li, label) in labels.iter().enumerate() {
            let color = PALETTE[li % PALETTE.len()];
            let mut series: Vec<(f64, f64, usize)> = pts
                .iter()
                .filter(|(i, _, _)| series_label(&rows[*i]) == *label)
                .map(|(i, x, y)| (*x, *y, rows[*i].resolution))
                .collect();
            if series.is_empty() {
                continue;
            }
            series.sort_by_key(|s| s.2);
            let line: Vec<(f64, f64)> = series.iter().map(|s| (s.0, s.1)).collect();
            let drawn = chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .map_err(plot_err)?;
            if pi == 0 {
                drawn.label(label.clone()).legend(move |(x, y)| {
                    EmptyElement::at((x, y)) + Circle::new((10, 0), 5, color.filled())
                });
            }
            chart
                .draw_series(line.iter().map(|p| Circle::new(*p, 5, color.filled())))
                .map_err(plot_err)?;
        }
        let front: Vec<(f64, f64)> = fronts
            .iter()
            .find(|(n, _)| n == m)
            .map(|(_, f)| {
                f.iter()
                    .filter_map(|&i| metric(&rows[i], m).map(|e| (rows[i].wall_per_sim_s, e)))
                    .collect()
            })
            .unwrap_or_default();
        if !front.is_empty() {
            // staircase: the best error reachable at each wall time
            let mut stairs = Vec::new();
            for (k, p) in front.iter().enumerate() {
                if k > 0 {
                    stairs.push((p.0, front[k - 1].1));
                }
                stairs.push(*p);
            }
            stairs.push((x1 * 1.5, front[front.len() - 1].1));
            let d = chart
                .draw_series(DashedLineSeries::new(stairs, 6, 4, BLACK.stroke_width(2)))
                .map_err(plot_err)?;
            if pi == 0 {
                d.label("Pareto front").legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
            }
            chart
                .draw_series(
                    front
                        .iter()
                        .map(|p| Circle::new(*p, 9, BLACK.stroke_width(2))),
                )
                .map_err(plot_err)?;
        }
        if text && pi == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
        }
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

fn num(v: f64) -> String {
    if v >= 10.0 {
        format!("{v:.0}")
    } else if v >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

/// The plot series of a row: method and settings, and the backend when it is not the CPU.
fn series_label(r: &Row) -> String {
    let k = format!("{} {}", r.method, short_settings(&r.settings));
    if r.backend == "cpu" {
        k
    } else {
        format!("{k} ({})", r.backend)
    }
}

/// Settings without the resolved c0 value (series are per setting, not per resolution).
fn short_settings(s: &str) -> String {
    match s.find("*v_max") {
        Some(k) => s[..k + 6].to_string(),
        None => s.to_string(),
    }
}

/// Writes pareto.csv, pareto.md and pareto.png into `dir`.
pub fn write_all(rows: &[Row], dir: &str) -> Result<(), BenchError> {
    std::fs::create_dir_all(dir).map_err(|source| BenchError::Io {
        path: dir.into(),
        source,
    })?;
    let w = |name: &str, text: String| {
        let p = format!("{dir}/{name}");
        std::fs::write(&p, text).map_err(|source| BenchError::Io { path: p, source })
    };
    w("pareto.csv", csv(rows))?;
    w("pareto.md", markdown(rows))?;
    plot(rows, &format!("{dir}/pareto.png"))
}

/// Mean error ratio of method `a` against method `b` over the rows of one metric at matched
/// resolutions, with their wall-time ratio: (error ratio, wall ratio, pairs). Helps the README's
/// "at equal wall time" sentences; the plot shows the full picture.
pub fn ratio(
    rows: &[Row],
    metric_name: &str,
    a: (&str, &str),
    b: (&str, &str),
) -> Option<(f64, f64, usize)> {
    let pick = |m: (&str, &str)| -> Vec<&Row> {
        rows.iter()
            .filter(|r| {
                r.method == m.0
                    && short_settings(&r.settings) == m.1
                    && metric(r, metric_name).is_some()
            })
            .collect()
    };
    let (ra, rb) = (pick(a), pick(b));
    let (mut le, mut lw, mut n) = (0.0, 0.0, 0);
    for x in &ra {
        if let Some(y) = rb
            .iter()
            .find(|y| y.resolution == x.resolution && y.case == x.case)
        {
            let (ex, ey) = (metric(x, metric_name)?, metric(y, metric_name)?);
            if ex > 0.0 && ey > 0.0 {
                le += (ex / ey).ln();
                lw += (x.wall_per_sim_s / y.wall_per_sim_s).ln();
                n += 1;
            }
        }
    }
    (n > 0).then(|| ((le / n as f64).exp(), (lw / n as f64).exp(), n))
}

/// Parameter overrides of a method (for the README).
pub fn overrides(m: &MethodSpec) -> Vec<(String, ParamValue)> {
    let job = Job {
        method: m.clone(),
        case: Case::DamBreak,
        resolution: 10,
    };
    our_config(&job).overrides()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [
            (1.0, 10.0),
            (2.0, 5.0),
            (3.0, 7.0),
            (4.0, 1.0),
            (0.5, 20.0),
            (5.0, 1.0),
        ];
        let f = pareto_front(&pts);
        assert_eq!(f, vec![4, 0, 1, 3]);
    }
}
