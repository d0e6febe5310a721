//! The solver loop on its own thread: it owns the [`Simulation`], takes validated changes over a
//! channel between steps, advances simulated time at `time_scale` × wall time, and hands out
//! [`Snapshot`]s (frame + statistics) through a watch channel at the publish rate.
//!
//! Owns: the pacing. Each frame period it steps until simulated time has advanced by
//! `time_scale × period` or the period's wall time is spent, whichever comes first (at least one
//! step). When it runs out of wall time the debt is dropped, not carried: the snapshot then says
//! `keeping_up = false` and the achieved `realtime_factor`, so nobody is told the fluid runs in
//! real time when it does not. If the solver diverges it pauses itself and reports why.
//! Reads: [`Command`]s. Writes: snapshots. Never touches DDS.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, TryRecvError};
use std::time::{Duration, Instant};

use crate::backend::Frame;
use crate::ros::store::{Effect, NodeSettings};
use crate::solver::{Simulation, SolverError, StepStats};

/// A reply to a control command: Ok(message) or Err(reason).
pub type Reply = tokio::sync::oneshot::Sender<Result<String, String>>;

/// What the node asks of the solver thread.
#[derive(Debug)]
pub enum Command {
    /// Validated parameter effects, applied between steps.
    Apply(Vec<Effect>),
    /// Back to the scene's initial state.
    Reset(Reply),
    /// Pause (true) or resume (false) simulated time.
    Pause(bool, Reply),
    /// End the thread.
    Stop,
}

/// The way in to the solver thread: a channel of [`Command`]s, and the simulation's interrupt
/// flag, so that a command that must not wait (pause, reset, stop) stops the running step at its
/// next pass (CPU backend) instead of after it.
#[derive(Debug, Clone)]
pub struct Commands {
    tx: std::sync::mpsc::Sender<Command>,
    interrupt: Arc<AtomicBool>,
}

impl Commands {
    /// Queues a command for the next point between steps (parameter effects).
    pub fn send(&self, c: Command) -> Result<(), std::sync::mpsc::SendError<Command>> {
        self.tx.send(c)
    }

    /// Queues a command and interrupts the running step, which is rolled back to its start and
    /// taken again after the command.
    pub fn send_now(&self, c: Command) -> Result<(), std::sync::mpsc::SendError<Command>> {
        self.tx.send(c)?;
        self.interrupt.store(true, Ordering::Relaxed);
        Ok(())
    }
}

/// The latest state, as the publisher sees it.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// Positions, velocities, scalars of the active particles.
    pub frame: Frame,
    /// The last step's statistics (zero before the first step).
    pub last: StepStats,
    /// Particles emitted since start or reset.
    pub emitted: u64,
    /// Particles removed by sinks since start or reset.
    pub sunk: u64,
    /// DFSPH solves that stopped at the iteration cap unconverged, since start or reset.
    pub cap_hits: u64,
    /// Escape-guard corrections since start or reset (healthy: 0).
    pub escapes: u64,
    /// Wall contacts (velocities limited before a wall) since start or reset.
    pub wall_contacts: u64,
    /// The fluid's force and torque on each of the scene's obstacles ([`crate::bodies`]), in
    /// their order; empty without obstacles.
    pub wrenches: Vec<crate::bodies::Wrench>,
    /// Particle capacity.
    pub capacity: usize,
    /// Requested simulated seconds per wall second.
    pub time_scale: f64,
    /// Achieved simulated seconds per wall second over the last frame period.
    pub realtime_factor: f64,
    /// Whether the last period reached `time_scale`.
    pub keeping_up: bool,
    /// Paused (by the service, or after a divergence).
    pub paused: bool,
    /// Why the solver stopped itself, if it did.
    pub failure: Option<String>,
    /// Solver method name.
    pub solver: String,
    /// The DFSPH linear solver in force (`Simulation::linear_solver`: `auto` resolved).
    pub linear_solver: String,
    /// Kinematic viscosity in use (m²/s).
    pub viscosity: f64,
    /// Backend name.
    pub backend: &'static str,
    /// Wall seconds since the solver loop started or the last reset went through (the span
    /// over which `frame.t` was simulated).
    pub wall_s: f64,
    /// The last fluid-parameter change the solver took back because it made the solver diverge
    /// (until the next reset).
    pub reverted: Option<String>,
}

/// Good steps after a fluid-parameter change during which a divergence is blamed on it (and the
/// change is taken back instead of pausing the solver).
pub const REVERT_WINDOW: u64 = 200;

struct Loop {
    sim: Simulation,
    rx: Receiver<Command>,
    /// The simulation's interrupt flag, cleared before the commands that raised it are taken.
    interrupt: Arc<AtomicBool>,
    tx: tokio::sync::watch::Sender<Arc<Snapshot>>,
    period: Duration,
    paused: bool,
    failure: Option<String>,
    last: StepStats,
    realtime_factor: f64,
    keeping_up: bool,
    /// When the loop started or the last reset went through.
    since: Instant,
    /// The fluid parameters before the latest change, and the good steps since that change
    /// (dropped after [`REVERT_WINDOW`]).
    before_change: Option<(crate::params::ValidParams, u64)>,
    /// The last change taken back, for the snapshots.
    reverted: Option<String>,
    /// Where the parameters the solver took back go (the node's parameter store).
    on_revert: RevertSink,
}

/// Receives the fluid parameters the solver went back to after a change made it diverge.
pub type RevertSink = Box<dyn Fn(crate::params::ValidParams) + Send>;

impl Loop {
    /// A running, unpaused loop over `sim` that has stepped nothing yet.
    fn new(
        sim: Simulation,
        rx: Receiver<Command>,
        tx: tokio::sync::watch::Sender<Arc<Snapshot>>,
        period: Duration,
        on_revert: RevertSink,
    ) -> Loop {
        Loop {
            interrupt: sim.interrupter(),
            sim,
            rx,
            tx,
            period,
            paused: false,
            failure: None,
            last: StepStats::default(),
            realtime_factor: 0.0,
            keeping_up: true,
            since: Instant::now(),
            before_change: None,
            reverted: None,
            on_revert,
        }
    }

    /// Handles one command; false means stop.
    fn handle(&mut self, c: Command) -> bool {
        match c {
            Command::Apply(effects) => {
                for e in effects {
                    self.apply(e);
                }
            }
            Command::Reset(reply) => {
                let before = (self.sim.steps(), self.sim.len());
                let r = self.sim.reset().map_err(|e| e.to_string()).map(|()| {
                    self.failure = None;
                    self.reverted = None;
                    self.before_change = None;
                    self.last = StepStats::default();
                    self.since = Instant::now();
                    format!(
                        "reset after {} steps: {} particles back to the scene's {}",
                        before.0,
                        before.1,
                        self.sim.len()
                    )
                });
                match &r {
                    Ok(m) => log::info!("{m}"),
                    Err(e) => log::warn!("reset failed: {e}"),
                }
                self.publish();
                let _ = reply.send(r);
            }
            Command::Pause(p, reply) => {
                let msg = if self.failure.is_some() && !p {
                    Err(format!(
                        "cannot resume: {} (call reset)",
                        self.failure.as_deref().unwrap_or_default()
                    ))
                } else if p == self.paused {
                    Ok(format!("already {}", if p { "paused" } else { "running" }))
                } else {
                    self.paused = p;
                    log::info!("pause = {p} at t = {:.4} s", self.sim.time());
                    Ok(if p { "paused" } else { "resumed" }.to_string())
                };
                self.publish();
                let _ = reply.send(msg);
            }
            Command::Stop => return false,
        }
        true
    }

    fn apply(&mut self, e: Effect) {
        let r = match e {
            Effect::Fluid(params) => {
                let before = crate::params::ValidParams::new(self.sim.params().clone());
                let r = self.sim.set_params(params).map_err(|e| e.to_string());
                if let (Ok(()), Ok(before)) = (&r, before) {
                    // blame a divergence on the oldest change not yet proven by good steps
                    let keep = self.before_change.take().map(|(b, _)| b);
                    self.before_change = Some((keep.unwrap_or(before), 0));
                }
                r
            }
            Effect::SetEmitter(def) => self.sim.set_emitter(def).map_err(|e| e.to_string()),
            Effect::RemoveEmitter(name) => {
                self.sim.remove_emitter(&name);
                Ok(())
            }
            Effect::SetSink(def) => self.sim.set_sink(def).map_err(|e| e.to_string()),
            Effect::RemoveSink(name) => {
                self.sim.remove_sink(&name);
                Ok(())
            }
            Effect::Node(settings) => {
                self.period = period(settings.publish_rate);
                self.sim.set_surface_flags(settings.surface_cloud());
                Ok(())
            }
        };
        if let Err(e) = r {
            // The node validated the change against the same rules; this is a bug, say so.
            log::error!("the solver refused a change the node had accepted: {e}");
        }
    }

    /// A divergence soon after a fluid-parameter change: goes back to the parameters from before
    /// it (the state is the last good one: the step's rollbacks restored it), restarts the time
    /// step, tells the node's parameter store, and says so.
    fn take_back(&mut self, e: &SolverError) {
        let Some((before, _)) = self.before_change.take() else {
            return;
        };
        let changed: Vec<String> = (self.sim.params().changes_to(&before).into_iter())
            .map(|(name, now, back)| format!("{name} {now} -> {back}"))
            .collect();
        let msg = format!(
            "the parameter change before t = {:.4} s made the solver diverge ({e}); took it back: {}",
            self.sim.time(),
            changed.join(", ")
        );
        match self.sim.set_params(before.clone()) {
            Ok(()) => {
                self.sim.restart_time_step();
                log::warn!("{msg}");
                self.reverted = Some(msg);
                (self.on_revert)(before);
            }
            Err(err) => {
                let msg = format!("{msg}, but the old parameters were refused: {err}");
                log::error!("{msg}; paused until reset");
                self.failure = Some(msg);
                self.paused = true;
            }
        }
    }

    fn publish(&mut self) {
        let p = self.sim.params();
        let (solver, viscosity, time_scale) = (p.solver.clone(), p.viscosity, p.time_scale);
        let frame = self.sim.frame().clone();
        let wrenches = if self.sim.statics().obstacles.is_empty() {
            Vec::new()
        } else {
            crate::bodies::wrenches(&frame, self.sim.statics(), self.sim.params())
        };
        let snap = Snapshot {
            frame,
            wrenches,
            last: self.last.clone(),
            emitted: u64::from(self.sim.totals.emitted),
            sunk: u64::from(self.sim.totals.sunk),
            cap_hits: u64::from(self.sim.totals.cap_hits),
            escapes: u64::from(self.sim.totals.escapes),
            wall_contacts: u64::from(self.sim.totals.wall_contacts),
            capacity: self.sim.scene().capacity,
            time_scale,
            realtime_factor: if self.paused {
                0.0
            } else {
                self.realtime_factor
            },
            keeping_up: self.keeping_up || self.paused,
            paused: self.paused,
            failure: self.failure.clone(),
            solver,
            linear_solver: self.sim.linear_solver().to_string(),
            viscosity,
            backend: self.sim.backend_name(),
            wall_s: self.since.elapsed().as_secs_f64(),
            reverted: self.reverted.clone(),
        };
        self.tx.send_replace(Arc::new(snap));
    }

    /// Drains pending commands; false means stop.
    fn drain(&mut self) -> bool {
        self.interrupt.store(false, Ordering::Relaxed);
        loop {
            match self.rx.try_recv() {
                Ok(c) => {
                    if !self.handle(c) {
                        return false;
                    }
                }
                Err(TryRecvError::Empty) => return true,
                Err(TryRecvError::Disconnected) => return false,
            }
        }
    }

    /// Waits for a command until `deadline`; false means stop.
    fn wait_until(&mut self, deadline: Instant) -> bool {
        loop {
            let now = Instant::now();
            if now >= deadline {
                return true;
            }
            match self.rx.recv_timeout(deadline - now) {
                Ok(c) => {
                    if !self.handle(c) {
                        return false;
                    }
                }
                Err(RecvTimeoutError::Timeout) => return true,
                Err(RecvTimeoutError::Disconnected) => return false,
            }
        }
    }

    fn run(&mut self) {
        self.publish();
        let mut frame_start = Instant::now();
        loop {
            if !self.drain() {
                return;
            }
            let deadline = frame_start + self.period;
            if self.paused {
                if !self.wait_until(deadline) {
                    return;
                }
            } else {
                let mut t0 = self.sim.time();
                let want = self.sim.params().time_scale * self.period.as_secs_f64();
                // One test for "the period's simulated time is reached", used both to guess
                // before a step and to stop after it.
                let ends_period = |t: f64, t0: f64| t - t0 >= want - 1e-12;
                let mut reached = false;
                loop {
                    // The step that will end the period captures its frame inside its own
                    // submit (GPU), so publishing it costs no second round trip. A wrong guess
                    // only costs a copy: `frame()` reads back afresh when the capture is stale.
                    let step_wall = Duration::from_secs_f64(self.last.wall_ms.max(0.0) / 1e3);
                    if ends_period(self.sim.time() + self.sim.next_dt(), t0)
                        || Instant::now() + step_wall >= deadline
                    {
                        self.sim.request_frame();
                    }
                    match self.sim.step() {
                        Ok(st) => {
                            self.last = st;
                            if let Some((_, good)) = &mut self.before_change {
                                *good += 1;
                                if *good >= REVERT_WINDOW {
                                    self.before_change = None;
                                }
                            }
                        }
                        // a command is waiting; the step is rolled back and taken again after it
                        Err(SolverError::Interrupted) => {}
                        Err(e @ SolverError::Diverged(..)) if self.before_change.is_some() => {
                            self.take_back(&e);
                        }
                        Err(e) => {
                            let msg =
                                format!("solver stopped at t = {:.4} s: {e}", self.sim.time());
                            log::error!("{msg}; paused until reset");
                            self.failure = Some(msg);
                            self.paused = true;
                            break;
                        }
                    }
                    if !self.drain() {
                        return;
                    }
                    if self.sim.time() < t0 {
                        // A reset went through: pace from the new start.
                        t0 = self.sim.time();
                    }
                    if ends_period(self.sim.time(), t0) {
                        reached = true;
                        break;
                    }
                    if self.paused || Instant::now() >= deadline {
                        break;
                    }
                }
                let advanced = self.sim.time() - t0;
                // Ahead of wall time: wait out the period (commands still get through).
                if reached && !self.wait_until(deadline) {
                    return;
                }
                let wall = frame_start.elapsed().as_secs_f64().max(1e-9);
                self.realtime_factor = advanced / wall;
                self.keeping_up = reached;
            }
            self.publish();
            let now = Instant::now();
            frame_start = if now.duration_since(frame_start) > 2 * self.period {
                now
            } else {
                frame_start + self.period
            };
            if frame_start > now + self.period {
                frame_start = now;
            }
        }
    }
}

fn period(hz: f64) -> Duration {
    Duration::from_secs_f64(1.0 / hz.clamp(0.1, 1000.0))
}

/// Handle of the running solver thread.
pub struct SolverThread {
    /// Commands in.
    pub commands: Commands,
    /// Snapshots out.
    pub snapshots: tokio::sync::watch::Receiver<Arc<Snapshot>>,
    /// The fluid parameters the solver went back to after a change made it diverge (for the
    /// node's parameter store; take it once).
    pub reverts: Option<tokio::sync::mpsc::UnboundedReceiver<crate::params::ValidParams>>,
    join: Option<std::thread::JoinHandle<()>>,
}

impl SolverThread {
    /// Starts the thread on `sim`, pacing its snapshots at the settings' publish rate, with a
    /// rayon pool of `settings.threads()` workers for the CPU stages. Later settings come as
    /// [`Effect::Node`] over [`SolverThread::commands`]. `paused`: it holds the scene at t = 0
    /// until a `Pause(false)` (the lifecycle mode's start).
    pub fn spawn(
        mut sim: Simulation,
        settings: &NodeSettings,
        paused: bool,
    ) -> std::io::Result<SolverThread> {
        sim.set_surface_flags(settings.surface_cloud());
        let (rate_hz, threads) = (settings.publish_rate, settings.threads());
        let (ctx, rx) = std::sync::mpsc::channel();
        let interrupt = sim.interrupter();
        let commands = Commands {
            tx: ctx,
            interrupt: interrupt.clone(),
        };
        let (tx, snapshots) = tokio::sync::watch::channel(Arc::new(Snapshot::default()));
        let (revert_tx, reverts) = tokio::sync::mpsc::unbounded_channel();
        let on_revert: RevertSink = Box::new(move |p| {
            // nobody listening (tests, shutdown) is fine
            let _ = revert_tx.send(p);
        });
        let join = std::thread::Builder::new()
            .name("sph-solver".into())
            .spawn(move || {
                let mut lp = Loop::new(sim, rx, tx, period(rate_hz), on_revert);
                lp.paused = paused;
                match rayon::ThreadPoolBuilder::new()
                    .num_threads(threads.max(1))
                    .thread_name(|i| format!("sph-cpu-{i}"))
                    .build()
                {
                    Ok(pool) => pool.install(|| lp.run()),
                    Err(e) => {
                        log::warn!(
                            "cannot build a {threads}-thread pool ({e}); using the global one"
                        );
                        lp.run();
                    }
                }
            })?;
        Ok(SolverThread {
            commands,
            snapshots,
            reverts: Some(reverts),
            join: Some(join),
        })
    }

    /// Stops the thread: it stops at the end of its current step. Waits for that at most
    /// `patience`; a step still running then is left to end with the process (nothing of it is
    /// kept: the bag and the last frame are already out), so shutdown never waits for a long step.
    pub fn stop(mut self, patience: Duration) {
        let _ = self.commands.send_now(Command::Stop);
        let Some(j) = self.join.take() else {
            return;
        };
        let until = Instant::now() + patience;
        while !j.is_finished() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(5));
        }
        if !j.is_finished() {
            log::info!(
                "the solver is in the middle of a step; not waiting for it ({:.1} s)",
                patience.as_secs_f64()
            );
        } else if j.join().is_err() {
            log::error!("the solver thread panicked");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    const TINY: &str = "
name: tiny
domain: {min: [0, 0, 0], max: [0.2, 0.2, 0.2]}
params: {particle_spacing: 0.02}
fluid_blocks: [{min: [0, 0, 0], max: [0.1, 0.1, 0.1]}]
";

    fn tiny() -> Simulation {
        Simulation::new(Scene::from_yaml(TINY).expect("valid scene"))
    }

    fn t_params() -> crate::params::FluidParams {
        tiny().params().clone()
    }

    fn wait_for(
        rx: &mut tokio::sync::watch::Receiver<Arc<Snapshot>>,
        pred: impl Fn(&Snapshot) -> bool,
    ) -> Arc<Snapshot> {
        let end = Instant::now() + Duration::from_secs(20);
        loop {
            let s = rx.borrow_and_update().clone();
            if pred(&s) {
                return s;
            }
            assert!(
                Instant::now() < end,
                "timed out; last snapshot t = {}",
                s.frame.t
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn ask(t: &SolverThread, make: impl FnOnce(Reply) -> Command) -> Result<String, String> {
        let (tx, rx) = tokio::sync::oneshot::channel();
        t.commands.send(make(tx)).expect("thread alive");
        rx.blocking_recv().expect("reply")
    }

    #[test]
    fn advances_pauses_resets_and_applies() {
        let settings = NodeSettings {
            publish_rate: 50.0,
            solver_threads: 1,
            ..NodeSettings::default()
        };
        let t = SolverThread::spawn(tiny(), &settings, false).expect("spawn");
        let mut rx = t.snapshots.clone();
        let s = wait_for(&mut rx, |s| s.frame.t > 0.05);
        assert!(s.frame.n > 0 && s.last.steps > 0);
        // pause freezes simulated time
        assert_eq!(ask(&t, |r| Command::Pause(true, r)), Ok("paused".into()));
        let t_paused = wait_for(&mut rx, |s| s.paused).frame.t;
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(rx.borrow().frame.t, t_paused);
        assert_eq!(
            ask(&t, |r| Command::Pause(true, r)),
            Ok("already paused".into())
        );
        assert_eq!(ask(&t, |r| Command::Pause(false, r)), Ok("resumed".into()));
        wait_for(&mut rx, |s| s.frame.t > t_paused);
        // a change reaches the solver between steps
        t.commands
            .send(Command::Apply(vec![Effect::Fluid(
                crate::params::ValidParams::new(crate::params::FluidParams {
                    viscosity: 1e-3,
                    ..t_params()
                })
                .expect("valid"),
            )]))
            .expect("alive");
        wait_for(&mut rx, |s| s.viscosity == 1e-3);
        // reset goes back to t = 0, and the wall span of the real-time factor restarts with it
        let wall_before = rx.borrow().wall_s;
        assert!(wall_before >= 0.2, "wall span before reset = {wall_before}");
        let r = ask(&t, Command::Reset);
        assert!(
            r.as_deref().is_ok_and(|m| m.starts_with("reset after")),
            "{r:?}"
        );
        let s = rx.borrow().clone();
        assert!(s.frame.t < 0.05, "t after reset = {}", s.frame.t);
        assert!(
            s.wall_s < wall_before,
            "wall span after reset {} ≥ before {wall_before}",
            s.wall_s
        );
        t.stop(Duration::from_secs(10));
    }

    /// A divergence soon after a fluid-parameter change takes the change back: the solver goes
    /// on with the parameters from before it, unpaused, says so in its snapshots and hands the
    /// old parameters to the node's store. (No value inside the declared ranges is known to
    /// diverge since the viscous limit was fixed, so the divergence is the loop's input here.)
    #[test]
    fn a_change_that_makes_the_solver_diverge_is_taken_back() {
        let (tx, _rx_unused) = tokio::sync::watch::channel(Arc::new(Snapshot::default()));
        let (_ctx, rx) = std::sync::mpsc::channel();
        let got = Arc::new(std::sync::Mutex::new(None));
        let sink = got.clone();
        let on_revert: RevertSink = Box::new(move |p| *sink.lock().expect("lock") = Some(p));
        let mut lp = Loop::new(tiny(), rx, tx, period(50.0), on_revert);
        lp.sim.step().expect("a good step");
        let mut bad = t_params();
        bad.viscosity = 0.5;
        bad.dt_max = 0.05;
        lp.apply(Effect::Fluid(
            crate::params::ValidParams::new(bad).expect("in range"),
        ));
        assert_eq!(lp.sim.params().viscosity, 0.5, "the change went through");
        lp.take_back(&SolverError::Diverged(24, 1e-6));
        assert_eq!(lp.sim.params().viscosity, t_params().viscosity);
        assert_eq!(lp.sim.params().dt_max, t_params().dt_max);
        let why = lp.reverted.clone().unwrap_or_default();
        assert!(
            why.contains("viscosity 0.5 -> ") && why.contains("dt_max 0.05 -> 0.005"),
            "{why}"
        );
        assert!(!lp.paused && lp.failure.is_none());
        let back = got.lock().expect("lock").take().expect("the store is told");
        assert_eq!(back.viscosity, t_params().viscosity);
        assert!(lp.before_change.is_none(), "taken back once");
    }
}
