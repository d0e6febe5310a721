//! The node clock: system time, or simulated time (our own solver's, or the last `/clock`).
//!
//! Reads: `/clock` (when the node does not publish it itself). Writes: nothing.

use std::sync::{
    Arc, Mutex,
    atomic::{AtomicBool, Ordering},
};

use futures::StreamExt;
use ros2_client::{MessageTypeName, Node, QosProfile, Subscription, qos::History};

use crate::ros::discovery::topic_name;
use crate::ros::msgs::{self, Time};
use crate::ros::node::{NodeError, dds};

/// Wall-clock time as a ROS Time.
pub fn system_time() -> Time {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
    Time::from_nanos(ns)
}

pub(crate) fn time_ns(t: Time) -> u64 {
    u64::try_from(t.sec).unwrap_or(0) * 1_000_000_000 + u64::from(t.nanosec)
}

/// The node clock: system time, or simulated time under `use_sim_time` (the last `/clock`, or
/// our own solver's time when the node publishes `/clock` itself).
///
/// ros2-client 0.12.1's own sim time (`node.time_now()`) subscribes `/clock` with the type
/// `builtin_interfaces/Time`, which a real ROS `/clock` publisher (rosgraph_msgs/Clock) never
/// matches, so the node keeps its own.
#[derive(Clone, Default)]
pub struct NodeClock {
    use_sim_time: Arc<AtomicBool>,
    last: Arc<Mutex<Time>>,
}

impl NodeClock {
    /// Switches sim time on or off.
    pub fn set_use_sim_time(&self, on: bool) {
        self.use_sim_time.store(on, Ordering::SeqCst);
    }

    /// Whether sim time is on.
    pub fn use_sim_time(&self) -> bool {
        self.use_sim_time.load(Ordering::SeqCst)
    }

    /// The time to stamp with now. Sim time is zero until the first `/clock` arrives (as rcl).
    pub fn now(&self) -> Time {
        if self.use_sim_time() {
            *self.last.lock().unwrap_or_else(|e| e.into_inner())
        } else {
            system_time()
        }
    }

    /// Feeds one sim time sample (a `/clock` message, or our own solver's time).
    pub fn update(&self, t: Time) {
        *self.last.lock().unwrap_or_else(|e| e.into_inner()) = t;
    }

    /// Subscribes `/clock` (best-effort, keep-last 1, like rclcpp's ClockQoS) and returns the
    /// task that feeds this clock. Spawn it.
    pub fn subscribe(
        &self,
        node: &mut Node,
    ) -> Result<impl Future<Output = ()> + Send + use<>, NodeError> {
        let qos = QosProfile::subscription_default().history(History::KeepLast { depth: 1 });
        let name = topic_name("/clock")?;
        let topic = node
            .create_topic(&name, MessageTypeName::new("rosgraph_msgs", "Clock"), &qos)
            .map_err(dds("/clock"))?;
        let sub: Subscription<msgs::Clock> = node
            .create_subscription(&topic, None)
            .map_err(dds("/clock"))?;
        let me = self.clone();
        Ok(async move {
            let mut stream = std::pin::pin!(sub.async_stream());
            while let Some(item) = stream.next().await {
                if let Ok((msg, _info)) = item {
                    me.update(msg.clock);
                }
            }
        })
    }
}
