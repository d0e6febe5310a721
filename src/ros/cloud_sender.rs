//! Sending a frame's cloud as paced tiles, on a thread of its own.
//!
//! Owns: the `fluid/particles` publisher and the pacing. RustDDS sends one sample as an unpaced
//! burst of datagrams, which floods a stock receiver's socket buffer once a sample is larger
//! than about 100 KB (docs/ros.md). Separate samples can be paced: the publishing loop hands over a
//! frame's [`tiles`](crate::ros::point_cloud::tiles) with a time [`window`], and this thread
//! sends them spread evenly over it, so that the loop never waits on the network.
//! Reads: frames of tiles. Writes: DDS.
//!
//! A frame that comes while the previous one is still going out waits; a third replaces it (a
//! skipped frame, reported in the log). A link slower than the frames so falls behind by whole
//! frames: a frame is never cut short for a newer one. What it has sent, skipped and failed to
//! write is counted ([`CloudSender::counts`]) for `/diagnostics`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use ros2_client::Publisher;

use crate::ros::msgs::PointCloud2;

/// The share of the publish period over which a frame's tiles are spread.
pub const PACE_FRACTION: f64 = 0.8;

/// The longest gap between two tiles (s): at slow publish rates a frame goes out at this pace
/// instead of over most of a long period. It is the widest gap measured (100 000 points at
/// 10 Hz: 25 tiles over 80 ms).
pub const MAX_TILE_GAP: f64 = 3.2e-3;

/// The time over which `tiles` tiles of a frame go out at `rate` Hz: [`PACE_FRACTION`] of the
/// period, but no more than [`MAX_TILE_GAP`] a tile.
pub fn window(tiles: usize, rate: f64) -> Duration {
    let n = tiles.max(1) as f64;
    Duration::from_secs_f64((PACE_FRACTION / rate).min(n * MAX_TILE_GAP))
}

#[derive(Default)]
struct Slot {
    next: Option<(Vec<PointCloud2>, Duration)>,
    closed: bool,
}

#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
    skip_reports: Mutex<Reports>,
    frames: AtomicU64,
    skipped: AtomicU64,
    sent: AtomicU64,
    failed: AtomicU64,
}

/// What the sending thread has done since it started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CloudCounts {
    /// Frames handed over.
    pub frames: u64,
    /// Frames replaced by a newer one before they went out.
    pub skipped: u64,
    /// Messages (tiles) written.
    pub sent: u64,
    /// Messages whose write failed (a reliable subscriber that does not acknowledge holds the
    /// writer's history full).
    pub failed: u64,
}

/// The sending thread and the frame waiting for it.
pub struct CloudSender {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl CloudSender {
    /// Starts the thread that owns `publisher`.
    pub fn new(publisher: Publisher<PointCloud2>) -> std::io::Result<CloudSender> {
        let shared = Arc::new(Shared::default());
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("cloud-sender".into())
            .spawn(move || send_frames(&s, &publisher))?;
        Ok(CloudSender {
            shared,
            thread: Some(thread),
        })
    }

    /// What has been sent, skipped and failed so far.
    pub fn counts(&self) -> CloudCounts {
        let s = &self.shared;
        CloudCounts {
            frames: s.frames.load(Ordering::Relaxed),
            skipped: s.skipped.load(Ordering::Relaxed),
            sent: s.sent.load(Ordering::Relaxed),
            failed: s.failed.load(Ordering::Relaxed),
        }
    }

    /// Hands over one frame's tiles, to be sent spread over `window`. Replaces (and reports) a
    /// frame that has not started going out yet.
    pub fn send(&self, tiles: Vec<PointCloud2>, window: Duration) {
        let mut slot = self.shared.slot.lock().unwrap_or_else(|e| e.into_inner());
        let replaced = slot.next.replace((tiles, window)).is_some();
        drop(slot);
        self.shared.frames.fetch_add(1, Ordering::Relaxed);
        if replaced {
            self.shared.skipped.fetch_add(1, Ordering::Relaxed);
            let mut r = self
                .shared
                .skip_reports
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            if let Some(n) = r.note() {
                log::warn!(
                    "cloud: {n} frame(s) skipped: a frame takes longer to send than the publish \
                     period; lower cloud_max_points or publish_rate"
                );
            }
        }
        self.shared.wake.notify_one();
    }
}

impl Drop for CloudSender {
    fn drop(&mut self) {
        self.shared
            .slot
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .closed = true;
        self.shared.wake.notify_one();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn send_frames(shared: &Shared, publisher: &Publisher<PointCloud2>) {
    let mut failed = Reports::default();
    loop {
        let (tiles, window) = {
            let mut slot = shared.slot.lock().unwrap_or_else(|e| e.into_inner());
            loop {
                if slot.closed {
                    return;
                }
                if let Some(next) = slot.next.take() {
                    break next;
                }
                slot = shared.wake.wait(slot).unwrap_or_else(|e| e.into_inner());
            }
        };
        let start = Instant::now();
        let gap = window.div_f64(tiles.len().max(1) as f64);
        for (k, tile) in tiles.into_iter().enumerate() {
            let due = start + gap.mul_f64(k as f64);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            match publisher.publish(tile) {
                Ok(()) => {
                    shared.sent.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) => {
                    shared.failed.fetch_add(1, Ordering::Relaxed);
                    if let Some(n) = failed.note() {
                        log::warn!(
                            "cloud: {n} message(s) not sent ({e}): a reliable subscriber that \
                             stops acknowledging holds the cloud back until the writer's history \
                             is free again"
                        );
                    }
                }
            }
        }
    }
}

/// Events counted and reported at most once per [`Reports::PERIOD`]: failed writes (while a
/// reliable subscriber does not acknowledge, stopped or slower than the cloud, every write may
/// fail) and skipped frames (the cloud is more than the link sends at the publish rate).
#[derive(Default)]
struct Reports {
    count: u64,
    since: Option<Instant>,
}

impl Reports {
    const PERIOD: Duration = Duration::from_secs(5);

    /// Counts one; returns the count to report when a report is due.
    fn note(&mut self) -> Option<u64> {
        self.count += 1;
        let now = Instant::now();
        if self
            .since
            .is_none_or(|t| now.duration_since(t) >= Self::PERIOD)
        {
            self.since = Some(now);
            Some(std::mem::take(&mut self.count))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_spreads_over_most_of_the_period_but_never_slower_than_the_widest_gap() {
        let ms = |d: Duration| (d.as_secs_f64() * 1e3 * 1e6).round() / 1e6;
        assert_eq!(
            ms(window(25, 10.0)),
            80.0,
            "100k points at 10 Hz: 3.2 ms a tile"
        );
        assert_eq!(
            ms(window(25, 30.0)),
            26.666667,
            "at 30 Hz: most of the period"
        );
        assert_eq!(ms(window(250, 2.0)), 400.0, "1M points at 2 Hz");
        assert_eq!(
            ms(window(7, 0.1)),
            22.4,
            "a slow rate: the widest gap, not 8 s"
        );
        assert_eq!(ms(window(0, 30.0)), 3.2);
    }
}
