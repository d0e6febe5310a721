//! Validation cases shared by the tests and `sph_bench validate` (PHYSICS.md, "Validation
//! cases"): the hydrostatic tank and the Martin & Moyce (1952) dam break. The experimental tables
//! are compiled in from `src/validate/data/`.

pub mod archimedes;
pub mod dam_break;
pub mod hydrostatic;

use crate::params::Method;
use serde::Serialize;

/// Common settings of a validation run.
#[derive(Debug, Clone, Serialize)]
pub struct CaseConfig {
    /// Solver method.
    pub solver: Method,
    /// Resolution: H/dp (hydrostatic) or a/dp (dam break).
    pub resolution: usize,
    /// DFSPH density tolerance override (%), if any.
    pub density_tol_pct: Option<f64>,
    /// WCSPH speed of sound override (m/s), if any.
    pub c0: Option<f64>,
    /// Seed neighbour cap override.
    pub seed_cap: Option<i64>,
    /// Further parameter overrides (`name`, value).
    pub extra: Vec<(String, crate::ParamValue)>,
    /// The backend to run on.
    #[serde(skip)]
    pub backend: crate::choice::BackendChoice,
}

impl CaseConfig {
    /// A config with the method's defaults.
    pub fn new(solver: Method, resolution: usize) -> Self {
        CaseConfig {
            solver,
            resolution,
            density_tol_pct: None,
            c0: None,
            seed_cap: None,
            extra: Vec::new(),
            backend: crate::choice::BackendChoice::Cpu,
        }
    }

    /// A simulation of `scene` on this config's backend.
    pub fn simulation(
        &self,
        scene: crate::Scene,
    ) -> Result<crate::Simulation, crate::solver::SolverError> {
        let choice = self.backend;
        crate::Simulation::try_with_backend(scene, |s, p| crate::choice::make_backend(choice, s, p))
            .map_err(|e| crate::solver::SolverError::Backend(e.to_string()))
    }

    /// A closed box `[0, domain_max]` with one fluid block `[0, block_max]` at rest, at spacing `dp`,
    /// with this config's parameter overrides.
    pub fn scene(
        &self,
        name: &str,
        dp: f64,
        domain_max: [f64; 3],
        block_max: [f64; 3],
        duration: f64,
    ) -> crate::Scene {
        use crate::scene::{Domain, FluidBlock, SceneFile};
        let mut params = serde_yaml_ng::Mapping::new();
        params.insert("particle_spacing".into(), dp.into());
        for (k, v) in self.overrides() {
            params.insert(k.into(), serde_yaml_ng::to_value(&v).unwrap_or_default());
        }
        let file = SceneFile {
            name: name.to_string(),
            domain: Domain {
                min: [0.0; 3],
                max: domain_max,
            },
            capacity: None,
            duration: Some(duration),
            params,
            fluid_blocks: vec![FluidBlock {
                min: [0.0; 3],
                max: block_max,
                velocity: [0.0; 3],
            }],
            obstacles: vec![],
            emitters: vec![],
            sinks: vec![],
            regions: vec![],
            no_slip_walls: vec![],
        };
        crate::Scene::from_file(file).expect("the validation scenes are valid by construction")
    }

    /// The parameter overrides this config implies (beyond spacing and solver).
    pub fn overrides(&self) -> Vec<(String, crate::ParamValue)> {
        use crate::ParamValue::*;
        let mut v = vec![("solver".to_string(), String(self.solver.name().to_string()))];
        if let Some(t) = self.density_tol_pct {
            v.push(("dfsph_max_density_error".into(), Double(t)));
        }
        if let Some(c) = self.c0 {
            v.push(("wcsph_speed_of_sound".into(), Double(c)));
        }
        if let Some(c) = self.seed_cap {
            v.push(("seed_neighbor_cap".into(), Integer(c)));
        }
        v.extend(self.extra.iter().cloned());
        v
    }
}

/// Parses a two-column CSV table with `#` comments and a header line.
pub fn parse_table(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .filter_map(|l| {
            let mut it = l.split(',').map(|s| s.trim().parse::<f64>());
            match (it.next(), it.next()) {
                (Some(Ok(a)), Some(Ok(b))) => Some((a, b)),
                _ => None,
            }
        })
        .collect()
}

/// Linear interpolation in a time series sorted by time.
pub fn interp(series: &[(f64, f64)], t: f64) -> Option<f64> {
    let k = series.partition_point(|(s, _)| *s < t);
    if k == 0 || k >= series.len() {
        return None;
    }
    let (t0, y0) = series[k - 1];
    let (t1, y1) = series[k];
    Some(y0 + (y1 - y0) * (t - t0) / (t1 - t0).max(1e-300))
}
