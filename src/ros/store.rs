//! Everything the node serves as parameters: the core's fluid parameters ([`ValidParams`]), the
//! node's own settings ([`NodeSettings`]) and the emitters and sinks (`dynamic`).
//!
//! Owns: [`NodeStore`], the all-or-nothing application of a batch across the three parts, and
//! the translation of an accepted batch into [`Effect`]s for the solver thread and the node.
//! Values arrive range-checked (the parameter services' `check`, the one check); the store
//! converts their types, checks what spans parameters and hands on typed values.
//! Reads: the scene (domain, initial emitters and sinks). Writes: only its own values.

use std::collections::BTreeMap;

use crate::emit::{EmitterDef, SinkDef};
use crate::params::{FLUID_PARAMS, FluidParams, ParamValue, ValidParams};
use crate::ros::dynamic::{
    EMITTER_FIELDS, SINK_FIELDS, default_emitter, default_sink, emitter_decl, emitter_get,
    emitter_set, list_decl, sink_decl, sink_get, sink_set, split_dynamic,
};
use crate::ros::parameters::{Decl, Outcome, ParamStore};

pub use crate::ros::dynamic::{emitter_batch, emitter_to_msg, valid_name};
pub use crate::ros::params_file::params_yaml;
pub use crate::ros::settings::{BACKENDS, NODE_PARAMS, NodeSettings, RELIABILITY};

/// What an accepted batch asks of the rest of the node.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// The fluid parameters after the batch, checked, for `Simulation::set_params`.
    Fluid(ValidParams),
    /// Create or replace an emitter.
    SetEmitter(EmitterDef),
    /// Remove an emitter.
    RemoveEmitter(String),
    /// Create or replace a sink.
    SetSink(SinkDef),
    /// Remove a sink.
    RemoveSink(String),
    /// The node settings after the batch (publish rate, fields, clock …).
    Node(NodeSettings),
}

/// The node's whole parameter state.
#[derive(Debug, Clone)]
pub struct NodeStore {
    /// The core's parameters (what the solver runs with).
    pub fluid: ValidParams,
    /// The node's own settings.
    pub node: NodeSettings,
    emitters: Vec<EmitterDef>,
    sinks: Vec<SinkDef>,
    scene_emitters: Vec<EmitterDef>,
    scene_sinks: Vec<SinkDef>,
    domain: ([f64; 3], [f64; 3]),
}

impl NodeStore {
    /// A store for a scene: its parameters, domain, emitters and sinks, and the node defaults.
    pub fn new(
        fluid: ValidParams,
        node: NodeSettings,
        domain: ([f64; 3], [f64; 3]),
        emitters: Vec<EmitterDef>,
        sinks: Vec<SinkDef>,
    ) -> NodeStore {
        NodeStore {
            fluid,
            node,
            scene_emitters: emitters.clone(),
            scene_sinks: sinks.clone(),
            emitters,
            sinks,
            domain,
        }
    }

    /// Live emitter definitions.
    pub fn emitters(&self) -> &[EmitterDef] {
        &self.emitters
    }

    /// Live sink definitions.
    pub fn sinks(&self) -> &[SinkDef] {
        &self.sinks
    }

    /// Emitter names.
    pub fn emitter_names(&self) -> Vec<String> {
        self.emitters.iter().map(|e| e.name.clone()).collect()
    }

    fn sink_names(&self) -> Vec<String> {
        self.sinks.iter().map(|s| s.name.clone()).collect()
    }

    fn emitter_params(e: &EmitterDef) -> Vec<(String, ParamValue)> {
        EMITTER_FIELDS
            .iter()
            .filter_map(|f| emitter_get(e, f).map(|v| (format!("emitters.{}.{f}", e.name), v)))
            .collect()
    }

    fn sink_params(s: &SinkDef) -> Vec<(String, ParamValue)> {
        SINK_FIELDS
            .iter()
            .filter_map(|f| sink_get(s, f).map(|v| (format!("sinks.{}.{f}", s.name), v)))
            .collect()
    }

    /// Takes the fluid parameters back to `p` (the solver went back to them after a change made it
    /// diverge); reports the ones that change. No effects: the solver has them already.
    pub fn revert_fluid(&mut self, p: ValidParams) -> Outcome<Effect> {
        let changed = (self.fluid.changes_to(&p).into_iter())
            .map(|(name, _, back)| (name.to_string(), back))
            .collect();
        self.fluid = p;
        Outcome {
            changed,
            ..Outcome::default()
        }
    }

    /// Back to the scene's emitters and sinks (what `Simulation::reset` does to the solver's);
    /// reports the parameters that appear, change or go. No effects: the solver resets itself.
    pub fn reset_dynamic(&mut self) -> Outcome<Effect> {
        let before: BTreeMap<String, ParamValue> = self.dynamic_values().into_iter().collect();
        self.emitters = self.scene_emitters.clone();
        self.sinks = self.scene_sinks.clone();
        let after: Vec<(String, ParamValue)> = self.dynamic_values();
        let mut o = Outcome::default();
        for (n, v) in &after {
            match before.get(n) {
                None => o.new.push((n.clone(), v.clone())),
                Some(old) if old != v => o.changed.push((n.clone(), v.clone())),
                Some(_) => {}
            }
        }
        o.deleted = before
            .keys()
            .filter(|n| !after.iter().any(|(a, _)| a == *n))
            .cloned()
            .collect();
        o
    }

    fn dynamic_values(&self) -> Vec<(String, ParamValue)> {
        let mut v = vec![
            (
                "emitters".to_string(),
                ParamValue::StringArray(self.emitter_names()),
            ),
            (
                "sinks".to_string(),
                ParamValue::StringArray(self.sink_names()),
            ),
        ];
        for e in &self.emitters {
            v.extend(Self::emitter_params(e));
        }
        for s in &self.sinks {
            v.extend(Self::sink_params(s));
        }
        v
    }

    fn check_emitter(&self, e: &EmitterDef) -> Result<(), String> {
        e.check()?;
        let (lo, hi) = self.domain;
        if (0..3).any(|a| e.position[a] < lo[a] || e.position[a] > hi[a]) {
            return Err(format!(
                "emitter '{}': position {:?} is outside the domain {lo:?} .. {hi:?}",
                e.name, e.position
            ));
        }
        Ok(())
    }
}

/// The list a batch leaves for `which`, if the batch sets it.
fn pending_list<'a>(pending: &'a [(String, ParamValue)], which: &str) -> Option<&'a [String]> {
    pending
        .iter()
        .rev()
        .find(|(n, _)| n == which)
        .and_then(|(_, v)| match v {
            ParamValue::StringArray(a) => Some(a.as_slice()),
            _ => None,
        })
}

impl ParamStore for NodeStore {
    type Effect = Effect;

    fn decls(&self) -> Vec<Decl> {
        let mut v: Vec<Decl> = FLUID_PARAMS.iter().map(Decl::from).collect();
        v.extend(NODE_PARAMS.iter().map(Decl::from));
        v.push(list_decl("emitters"));
        for e in &self.emitters {
            v.extend(
                EMITTER_FIELDS
                    .iter()
                    .filter_map(|f| emitter_decl(&e.name, f)),
            );
        }
        v.push(list_decl("sinks"));
        for s in &self.sinks {
            v.extend(SINK_FIELDS.iter().filter_map(|f| sink_decl(&s.name, f)));
        }
        v
    }

    fn decl_after(&self, pending: &[(String, ParamValue)], name: &str) -> Option<Decl> {
        if let Some(s) = FLUID_PARAMS
            .iter()
            .chain(NODE_PARAMS)
            .find(|s| s.name == name)
        {
            return Some(Decl::from(s));
        }
        if name == "emitters" || name == "sinks" {
            return Some(list_decl(name));
        }
        if let Some((n, f)) = split_dynamic("emitters", name, EMITTER_FIELDS) {
            let names = pending_list(pending, "emitters")
                .map(<[String]>::to_vec)
                .unwrap_or_else(|| self.emitter_names());
            return names
                .iter()
                .any(|x| x == n)
                .then(|| emitter_decl(n, f))
                .flatten();
        }
        if let Some((n, f)) = split_dynamic("sinks", name, SINK_FIELDS) {
            let names = pending_list(pending, "sinks")
                .map(<[String]>::to_vec)
                .unwrap_or_else(|| self.sink_names());
            return names
                .iter()
                .any(|x| x == n)
                .then(|| sink_decl(n, f))
                .flatten();
        }
        None
    }

    fn get(&self, name: &str) -> Option<ParamValue> {
        if let Some(v) = self.fluid.get(name).or_else(|| self.node.get(name)) {
            return Some(v);
        }
        match name {
            "emitters" => return Some(ParamValue::StringArray(self.emitter_names())),
            "sinks" => return Some(ParamValue::StringArray(self.sink_names())),
            _ => {}
        }
        if let Some((n, f)) = split_dynamic("emitters", name, EMITTER_FIELDS) {
            return self
                .emitters
                .iter()
                .find(|e| e.name == n)
                .and_then(|e| emitter_get(e, f));
        }
        if let Some((n, f)) = split_dynamic("sinks", name, SINK_FIELDS) {
            return self
                .sinks
                .iter()
                .find(|s| s.name == n)
                .and_then(|s| sink_get(s, f));
        }
        None
    }

    fn set_batch(
        &mut self,
        batch: &[(String, ParamValue)],
        running: bool,
    ) -> Result<Outcome<Effect>, String> {
        let mut next = self.clone();
        for which in ["emitters", "sinks"] {
            if let Some(list) = pending_list(batch, which) {
                next.set_list(which, list)?;
            }
        }
        let (fluid, node) = next.set_values(batch, running)?;
        for e in &next.emitters {
            next.check_emitter(e)?;
        }
        for s in &next.sinks {
            s.check()?;
        }
        let mut o = self.changes_to(&next, batch);
        if fluid {
            o.effects.push(Effect::Fluid(next.fluid.clone()));
        }
        if node {
            o.effects.push(Effect::Node(next.node.clone()));
        }
        o.effects.extend(self.dynamic_effects(&next));
        *self = next;
        Ok(o)
    }
}

impl NodeStore {
    /// Whether some node could declare `name`: a fluid parameter, a node setting, the `emitters`
    /// and `sinks` lists or a field of one of their entries (whether that entry exists is the
    /// set's business). Start-up ignores overrides of any other name, as rclcpp does.
    pub fn declares(name: &str) -> bool {
        FluidParams::spec(name).is_some()
            || NodeSettings::spec(name).is_some()
            || name == "emitters"
            || name == "sinks"
            || split_dynamic("emitters", name, EMITTER_FIELDS).is_some()
            || split_dynamic("sinks", name, SINK_FIELDS).is_some()
    }

    /// A batch's `emitters` or `sinks` list: declares new names (at their defaults), undeclares
    /// removed ones.
    fn set_list(&mut self, which: &str, list: &[String]) -> Result<(), String> {
        for (i, n) in list.iter().enumerate() {
            if !valid_name(n) {
                return Err(format!(
                    "{which} name '{n}' must be a parameter name token ([A-Za-z_][A-Za-z0-9_]*)"
                ));
            }
            if list[..i].contains(n) {
                return Err(format!("{which} name '{n}' appears twice"));
            }
        }
        let (lo, hi) = self.domain;
        if which == "emitters" {
            let old = std::mem::take(&mut self.emitters);
            self.emitters = list
                .iter()
                .map(|n| {
                    let kept = old.iter().find(|e| &e.name == n).cloned();
                    kept.unwrap_or_else(|| default_emitter(n, lo, hi))
                })
                .collect();
        } else {
            let old = std::mem::take(&mut self.sinks);
            self.sinks = list
                .iter()
                .map(|n| {
                    let kept = old.iter().find(|s| &s.name == n).cloned();
                    kept.unwrap_or_else(|| default_sink(n, lo, hi))
                })
                .collect();
        }
        Ok(())
    }

    /// Every value of a batch but the lists; returns whether fluid parameters and node settings
    /// changed.
    fn set_values(
        &mut self,
        batch: &[(String, ParamValue)],
        running: bool,
    ) -> Result<(bool, bool), String> {
        let mut fluid = Vec::new();
        let mut node = false;
        for (name, value) in batch {
            if name == "emitters" || name == "sinks" {
                continue;
            }
            if FluidParams::spec(name).is_some() {
                fluid.push((name.clone(), value.clone()));
            } else if let Some(spec) = NodeSettings::spec(name) {
                if running && !spec.runtime {
                    return Err(format!("parameter '{name}' is read-only while running"));
                }
                self.node.assign(name, value).map_err(|e| e.to_string())?;
                node = true;
            } else if let Some((n, f)) = split_dynamic("emitters", name, EMITTER_FIELDS) {
                let e = self.emitters.iter_mut().find(|e| e.name == n);
                let e = e.ok_or_else(|| format!("parameter '{name}' is not declared"))?;
                emitter_set(e, f, value, name)?;
            } else if let Some((n, f)) = split_dynamic("sinks", name, SINK_FIELDS) {
                let s = self.sinks.iter_mut().find(|s| s.name == n);
                let s = s.ok_or_else(|| format!("parameter '{name}' is not declared"))?;
                sink_set(s, f, value, name)?;
            } else {
                return Err(format!("parameter '{name}' is not declared"));
            }
        }
        if node {
            self.node.check_relations()?;
        }
        if !fluid.is_empty() {
            self.fluid = self
                .fluid
                .with_checked(&fluid, running)
                .map_err(|e| e.to_string())?;
        }
        Ok((!fluid.is_empty(), node))
    }

    /// The parameters `batch` changed, declared and undeclared, going from `self` to `next`.
    fn changes_to(&self, next: &NodeStore, batch: &[(String, ParamValue)]) -> Outcome<Effect> {
        let before: BTreeMap<String, ParamValue> = self.dynamic_values().into_iter().collect();
        let after = next.dynamic_values();
        let mut o = Outcome::default();
        for (name, _) in batch {
            let existed = before.contains_key(name)
                || FluidParams::spec(name).is_some()
                || NodeSettings::spec(name).is_some();
            if existed
                && !o.changed.iter().any(|(n, _)| n == name)
                && let Some(v) = next.get(name)
            {
                o.changed.push((name.clone(), v));
            }
        }
        for (n, v) in &after {
            if !before.contains_key(n) {
                o.new.push((n.clone(), v.clone()));
            }
        }
        o.deleted = before
            .keys()
            .filter(|n| !after.iter().any(|(a, _)| a == *n))
            .cloned()
            .collect();
        o
    }

    /// The emitters and sinks that went, appeared or changed from `self` to `next`.
    fn dynamic_effects(&self, next: &NodeStore) -> Vec<Effect> {
        let mut v = Vec::new();
        for e in &self.emitters {
            if !next.emitters.iter().any(|x| x.name == e.name) {
                v.push(Effect::RemoveEmitter(e.name.clone()));
            }
        }
        for e in &next.emitters {
            if self.emitters.iter().find(|x| x.name == e.name) != Some(e) {
                v.push(Effect::SetEmitter(e.clone()));
            }
        }
        for s in &self.sinks {
            if !next.sinks.iter().any(|x| x.name == s.name) {
                v.push(Effect::RemoveSink(s.name.clone()));
            }
        }
        for s in &next.sinks {
            if self.sinks.iter().find(|x| x.name == s.name) != Some(s) {
                v.push(Effect::SetSink(s.clone()));
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::dynamic::default_emitter;
    use crate::ros::msgs;
    use crate::ros::parameters::{ParamTable, to_wire};

    fn p(name: &str, v: ParamValue) -> msgs::Parameter {
        msgs::Parameter {
            name: name.into(),
            value: to_wire(&v),
        }
    }

    fn fluid() -> ValidParams {
        ValidParams::new(FluidParams::default()).expect("defaults validate")
    }

    fn table() -> ParamTable<NodeStore> {
        ParamTable::new(NodeStore::new(
            fluid(),
            NodeSettings::default(),
            ([0.0; 3], [1.0, 0.2, 0.6]),
            Vec::new(),
            Vec::new(),
        ))
    }

    #[test]
    fn integer_accepted_for_double() {
        let mut t = table();
        let (r, o) = t.set_each(&[p("viscosity", ParamValue::Integer(1))]);
        assert!(r[0].successful, "{}", r[0].reason);
        assert_eq!(
            o.changed,
            vec![("viscosity".to_string(), ParamValue::Double(1.0))]
        );
        assert!(
            matches!(&o.effects[..], [Effect::Fluid(f)] if f.viscosity == 1.0),
            "{:?}",
            o.effects
        );
        let (r, _) = t.set_each(&[p("publish_rate", ParamValue::Integer(20))]);
        assert!(r[0].successful, "{}", r[0].reason);
        assert_eq!(t.get("publish_rate"), Some(ParamValue::Double(20.0)));
    }

    #[test]
    fn rejects_with_reason_and_keeps_state() {
        let mut t = table();
        let cases = [
            (
                p("publish_rate", ParamValue::Double(1000.0)),
                "out of range",
            ),
            (
                p("publish_rate", ParamValue::String("x".into())),
                "has type double, got string",
            ),
            (
                p("particle_spacing", ParamValue::Double(0.02)),
                "read-only while running",
            ),
            (p("nope", ParamValue::Bool(true)), "not declared"),
            (
                p("dfsph_max_iterations", ParamValue::Double(3.0)),
                "has type integer",
            ),
            (
                p("cloud_fields", ParamValue::StringArray(vec!["w".into()])),
                "not one of",
            ),
            (
                p("cloud_fields", ParamValue::StringArray(vec![])),
                "at least one field",
            ),
            (
                p("gravity", ParamValue::DoubleArray(vec![0.0, 1e9, 0.0])),
                "[1]",
            ),
            (p("dt_min", ParamValue::Double(0.01)), "larger than dt_max"),
            (
                p("emitters.a.radius", ParamValue::Double(0.1)),
                "not declared",
            ),
            (
                p("emitters", ParamValue::StringArray(vec!["a b".into()])),
                "name token",
            ),
        ];
        for (param, want) in cases {
            let (r, o) = t.set_each(std::slice::from_ref(&param));
            assert!(
                !r[0].successful && r[0].reason.contains(want),
                "{}: {}",
                param.name,
                r[0].reason
            );
            assert!(o.is_empty() && o.effects.is_empty());
        }
        assert_eq!(t.get("publish_rate"), Some(ParamValue::Double(30.0)));
        assert_eq!(t.get("dt_min"), Some(ParamValue::Double(1.0e-6)));
    }

    #[test]
    fn atomic_all_or_nothing_across_parts() {
        let mut t = table();
        let pair = [
            p("dt_min", ParamValue::Double(0.01)),
            p("dt_max", ParamValue::Double(0.05)),
        ];
        assert!(t.set_each(&pair[..1]).0[0].reason.contains("larger than"));
        assert_eq!(
            t.set_atomically(&pair, true)
                .expect("valid together")
                .changed
                .len(),
            2
        );
        let bad = [
            p("dt_max", ParamValue::Double(0.06)),
            p("cloud_fields", ParamValue::StringArray(vec![])),
        ];
        assert!(t.set_atomically(&bad, true).is_err());
        assert_eq!(t.get("dt_max"), Some(ParamValue::Double(0.05)));
    }

    #[test]
    fn emitters_declare_and_remove() {
        let mut t = table();
        let batch = [
            p("emitters", ParamValue::StringArray(vec!["nozzle".into()])),
            p(
                "emitters.nozzle.position",
                ParamValue::DoubleArray(vec![0.5, 0.1, 0.5]),
            ),
            p("emitters.nozzle.speed", ParamValue::Integer(2)),
        ];
        let o = t.set_atomically(&batch, true).expect("valid");
        assert!(o.new.iter().any(|(n, _)| n == "emitters.nozzle.radius"));
        assert_eq!(
            o.changed
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>(),
            vec!["emitters"]
        );
        let Some(Effect::SetEmitter(e)) = o.effects.first() else {
            panic!("{:?}", o.effects)
        };
        assert_eq!((e.position, e.speed), ([0.5, 0.1, 0.5], 2.0));
        assert!(
            t.list(&["emitters".into()], 0)
                .names
                .contains(&"emitters.nozzle.enabled".to_string())
        );
        // outside the domain: rejected, nothing changes
        let r = t.set_atomically(
            &[p(
                "emitters.nozzle.position",
                ParamValue::DoubleArray(vec![5.0, 0.1, 0.5]),
            )],
            true,
        );
        assert!(r.is_err_and(|e| e.contains("outside the domain")));
        let o = t
            .set_atomically(&[p("emitters.nozzle.stop", ParamValue::Double(3.0))], true)
            .expect("valid");
        assert!(matches!(&o.effects[..], [Effect::SetEmitter(e)] if e.stop == Some(3.0)));
        let o = t
            .set_atomically(&[p("emitters", ParamValue::StringArray(vec![]))], true)
            .expect("valid");
        assert_eq!(o.effects, vec![Effect::RemoveEmitter("nozzle".into())]);
        assert_eq!(o.deleted.len(), EMITTER_FIELDS.len());
        assert_eq!(t.get("emitters.nozzle.radius"), None);
        // a sink through the batch
        let o = t
            .set_atomically(
                &[
                    p("sinks", ParamValue::StringArray(vec!["drain".into()])),
                    p(
                        "sinks.drain.min",
                        ParamValue::DoubleArray(vec![0.9, 0.0, 0.0]),
                    ),
                    p(
                        "sinks.drain.max",
                        ParamValue::DoubleArray(vec![1.0, 0.2, 0.1]),
                    ),
                    p("sinks.drain.enabled", ParamValue::Bool(true)),
                ],
                true,
            )
            .expect("valid");
        assert!(
            matches!(&o.effects[..], [Effect::SetSink(s)] if s.enabled && s.max == [1.0, 0.2, 0.1])
        );
    }

    /// What the solver took back is the parameters' value again, and reported as changed (the
    /// server announces it on /parameter_events).
    #[test]
    fn a_taken_back_change_is_reported() {
        let mut t = table();
        let (r, _) = t.set_each(&[p("viscosity", ParamValue::Double(0.5))]);
        assert!(r[0].successful, "{}", r[0].reason);
        let o = t.store_mut().revert_fluid(fluid());
        assert_eq!(
            o.changed,
            vec![("viscosity".to_string(), ParamValue::Double(1e-6))]
        );
        assert_eq!(t.store().fluid.viscosity, 1e-6);
    }

    #[test]
    fn reset_restores_scene_emitters() {
        let scene = vec![default_emitter("scene_nozzle", [0.0; 3], [1.0; 3])];
        let mut s = NodeStore::new(
            fluid(),
            NodeSettings::default(),
            ([0.0; 3], [1.0; 3]),
            scene,
            Vec::new(),
        );
        s.set_batch(
            &[("emitters".into(), ParamValue::StringArray(vec!["x".into()]))],
            true,
        )
        .expect("valid");
        assert_eq!(s.emitter_names(), vec!["x"]);
        let o = s.reset_dynamic();
        assert_eq!(s.emitter_names(), vec!["scene_nozzle"]);
        assert!(o.deleted.contains(&"emitters.x.radius".to_string()));
        assert!(
            o.new
                .iter()
                .any(|(n, _)| n == "emitters.scene_nozzle.radius")
        );
    }

    /// The parameter's choices and the typed backend choice the node converts them to are one
    /// list: every choice converts, and the conversion knows nothing the parameter refuses.
    #[test]
    fn backend_choices_are_the_typed_choices() {
        use crate::choice::BackendChoice;
        for c in BACKENDS {
            assert!(c.parse::<BackendChoice>().is_ok(), "`{c}` does not convert");
        }
        for typed in [BackendChoice::Auto, BackendChoice::Gpu, BackendChoice::Cpu] {
            assert!(
                BACKENDS
                    .iter()
                    .any(|c| c.parse::<BackendChoice>().ok() == Some(typed)),
                "{typed:?} has no parameter choice"
            );
        }
        assert!("tpu".parse::<BackendChoice>().is_err());
    }

    #[test]
    fn descriptors_carry_ranges() {
        let t = table();
        let d = t.describe(&[
            "publish_rate".into(),
            "dfsph_max_iterations".into(),
            "particle_spacing".into(),
            "solver".into(),
        ]);
        assert_eq!(d[0].floating_point_range[0].to_value, 120.0);
        assert!(d[0].description.ends_with("[Hz]"));
        assert_eq!(d[1].integer_range[0].to_value, 1000);
        assert!(d[2].read_only && !d[0].read_only);
        assert!(
            d[3].additional_constraints
                .contains("one of: dfsph, wcsph, seed")
        );
        // every declared parameter has a description and a readable value
        for decl in t.store().decls() {
            assert!(!decl.description.is_empty(), "{}", decl.name);
            assert!(t.get(&decl.name).is_some(), "{}", decl.name);
        }
    }
}
