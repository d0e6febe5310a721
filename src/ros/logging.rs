//! Logging: one `log` backend for the whole process (the core's `log::warn!` included) that
//! writes to stderr always and to `/rosout` (rcl_interfaces/Log) once the node exists.
//!
//! Owns: the global logger, the `--log-level` filter, rcl's logger name (`ns.node`).
//! Reads: log records. Writes: stderr, `/rosout`.

use std::sync::OnceLock;

use ros2_client::{NodeLoggingHandle, log::LogLevel, rosout::RosoutRaw};

use crate::ros::args::Severity;

struct RosLogger {
    target: OnceLock<(NodeLoggingHandle, String)>,
}

static LOGGER: RosLogger = RosLogger { target: OnceLock::new() };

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

/// Starts sending records to `/rosout` through the node's handle, under rcl's logger name.
pub fn attach(handle: NodeLoggingHandle, logger_name: String) {
    let _ = LOGGER.target.set((handle, logger_name));
}

impl log::Log for RosLogger {
    fn enabled(&self, m: &log::Metadata<'_>) -> bool {
        m.level() <= log::max_level()
    }

    fn log(&self, r: &log::Record<'_>) {
        if !self.enabled(r.metadata()) {
            return;
        }
        // RustDDS and ros2-client log through `log` too; keep their chatter off /rosout.
        let ours = r.target().starts_with("sph_fluid");
        if !ours && r.level() > log::Level::Warn {
            return;
        }
        let msg = r.args().to_string();
        let name = self.target.get().map_or("sph_fluid", |(_, n)| n.as_str());
        eprintln!("[{}] [{name}]: {msg}", r.level());
        if !ours {
            return;
        }
        if let Some((handle, name)) = self.target.get() {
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
