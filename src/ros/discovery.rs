//! Joining DDS the ROS way: `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` (and legacy
//! `ROS_LOCALHOST_ONLY`), the RustDDS participant (restricted to 127.0.0.1 for LOCALHOST), node
//! and topic names.
//!
//! Reads: the environment, the command line's remaps. Writes: nothing (builds the context).

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::{Context, Name, NodeName, dds::rustdds::DomainParticipantBuilder};

use crate::ros::args::RosArgs;
use crate::ros::node::{NodeError, dds};

/// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Loopback only: participant restricted to 127.0.0.1.
    Localhost,
    /// Every interface (RustDDS default). Also used for SYSTEM_DEFAULT.
    Subnet,
    /// No automatic discovery. RustDDS cannot switch discovery off, so this behaves like
    /// Localhost (never leaves the host).
    Off,
}

impl DiscoveryRange {
    /// From the environment: ROS_AUTOMATIC_DISCOVERY_RANGE, else ROS_LOCALHOST_ONLY=1, else SUBNET.
    pub fn from_env() -> Self {
        match std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .ok()
            .as_deref()
            .map(str::to_ascii_uppercase)
        {
            Some(r) if r == "LOCALHOST" => DiscoveryRange::Localhost,
            Some(r) if r == "OFF" => DiscoveryRange::Off,
            Some(r) if r == "SUBNET" || r == "SYSTEM_DEFAULT" => DiscoveryRange::Subnet,
            _ if std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v == "1") => {
                DiscoveryRange::Localhost
            }
            _ => DiscoveryRange::Subnet,
        }
    }

    /// Whether the participant must stay on 127.0.0.1.
    pub fn loopback_only(self) -> bool {
        !matches!(self, DiscoveryRange::Subnet)
    }
}

/// `ROS_DOMAIN_ID` (default 0).
pub fn domain_id_from_env() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or(NodeError::DomainId(s)),
        _ => Ok(0),
    }
}

/// A context whose participant joins `domain`; with `loopback_only`, multicast joins, sends and
/// advertised locators are restricted to 127.0.0.1.
pub fn make_context(domain: u16, loopback_only: bool) -> Result<Context, NodeError> {
    let mut builder = DomainParticipantBuilder::new(domain);
    if loopback_only {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let participant = builder.build().map_err(dds("participant"))?;
    Context::from_domain_participant(participant).map_err(dds("context"))
}

/// Node name and namespace: `--ros-args -r __node:=… -r __ns:=…` over the defaults.
pub fn node_name(args: &RosArgs, default_name: &str) -> Result<NodeName, NodeError> {
    let name = args
        .node_name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    let mut ns = args.namespace.clone().unwrap_or_else(|| "/".to_string());
    if !ns.starts_with('/') {
        ns.insert(0, '/');
    }
    while ns.len() > 1 && ns.ends_with('/') {
        ns.pop();
    }
    NodeName::new(&ns, &name).map_err(|e| NodeError::Name {
        name: format!("{ns} {name}"),
        reason: format!("{e:?}"),
    })
}

/// rcl's logger name for a node: namespace and name joined with dots, no leading dot
/// (`/sim/fluid` → `sim.fluid`).
pub fn logger_name(name: &NodeName) -> String {
    name.fully_qualified_name()
        .trim_start_matches('/')
        .replace('/', ".")
}

/// A topic name, parsed.
pub fn topic_name(name: &str) -> Result<Name, NodeError> {
    Name::parse(name).map_err(|e| NodeError::Name {
        name: name.to_string(),
        reason: format!("{e:?}"),
    })
}
