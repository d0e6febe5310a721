//! Logging: one `log` backend for the whole process (the core's `log::warn!` included) that
//! writes to stderr always and to `/rosout` (rcl_interfaces/Log) once the node exists.
//!
//! Owns: the global logger, the `--log-level` filter, rcl's logger name (`ns.node`).
//! Reads: log records. Writes: stderr, `/rosout`.

use std::sync::OnceLock;

use ros2_client::{NodeLoggingHandle, log::LogLevel, rosout::RosoutRaw};

use crate::ros::args::Severity;

struct RosLogger {
    /// rcl's logger name, once the node's name is known (before that, the default node name).
    name: OnceLock<String>,
    /// The node's `/rosout` handle, once the node exists.
    handle: OnceLock<NodeLoggingHandle>,
}

static LOGGER: RosLogger = RosLogger {
    name: OnceLock::new(),
    handle: OnceLock::new(),
};

fn level_of(s: Severity) -> log::LevelFilter {
    match s {
        Severity::Debug => log::LevelFilter::Debug,
        Severity::Info => log::LevelFilter::Info,
        Severity::Warn => log::LevelFilter::Warn,
        Severity::Error | Severity::Fatal => log::LevelFilter::Error,
    }
}

/// Installs the logger at `level` (stderr only until [`attach`]). Calling it twice only changes
/// the level.
pub fn init(level: Severity) {
    let _ = log::set_logger(&LOGGER);
    log::set_max_level(level_of(level));
}

/// Names every record from now on by rcl's logger name (`ns.node`), on stderr and `/rosout`
/// alike; the first name set stays.
pub fn set_name(logger_name: String) {
    let _ = LOGGER.name.set(logger_name);
}

/// Starts sending records to `/rosout` through the node's handle, under rcl's logger name.
pub fn attach(handle: NodeLoggingHandle, logger_name: String) {
    set_name(logger_name);
    let _ = LOGGER.handle.set(handle);
}

impl log::Log for RosLogger {
    fn enabled(&self, m: &log::Metadata<'_>) -> bool {
        m.level() <= log::max_level()
    }

    fn log(&self, r: &log::Record<'_>) {
        if !self.enabled(r.metadata()) {
            return;
        }
        // RustDDS and ros2-client log through `log` too: keep them off /rosout, and on stderr
        // show only their errors (their warnings are per-datagram chatter) unless at debug.
        let ours = r.target().starts_with("sph_fluid");
        let msg = r.args().to_string();
        if !ours {
            let floor = if log::max_level() >= log::LevelFilter::Debug {
                log::Level::Warn
            } else {
                log::Level::Error
            };
            // ros2-client declares its own `/clock` as builtin_interfaces/Time beside ours (the
            // real rosgraph_msgs/Clock); RustDDS then reports the mismatch. Known and harmless.
            // "Cannot remove Writer/Reader" is RustDDS tearing down after its event loop at exit.
            if r.level() > floor
                || msg.contains("Inconsistent topic update")
                || msg.starts_with("Cannot remove ")
            {
                return;
            }
        }
        let name = self.name.get().map_or("sph_fluid", String::as_str);
        eprintln!("[{}] [{name}]: {msg}", r.level());
        if !ours {
            return;
        }
        if let Some(handle) = self.handle.get() {
            let level = match r.level() {
                log::Level::Error => LogLevel::Error,
                log::Level::Warn => LogLevel::Warn,
                log::Level::Info => LogLevel::Info,
                log::Level::Debug | log::Level::Trace => LogLevel::Debug,
            };
            handle.rosout_raw(
                ros2_client::builtin_interfaces::Time::now(),
                level,
                name,
                &msg,
                r.file().unwrap_or(""),
                r.module_path().unwrap_or(""),
                r.line().unwrap_or(0),
            );
        }
    }

    fn flush(&self) {}
}
