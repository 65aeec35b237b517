//! What every container (MCAP, rosbag2 SQLite, ROS 1 `.bag`) hands to the episode builder: a
//! stream of messages on connections, and what it found about the file's structure.

use std::path::PathBuf;

/// One topic as a container declares it (an MCAP channel + schema, a `.db3` `topics` row, a
/// ROS 1 connection).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    /// Topic name as recorded.
    pub topic: String,
    /// Message type as recorded (`sensor_msgs/msg/JointState`, `sensor_msgs/JointState`).
    pub msg_type: String,
    /// Message encoding: `cdr`, `ros1`, `json`, `protobuf`, ….
    pub encoding: String,
    /// Schema encoding: `ros2msg`, `ros1msg`, `ros2idl`, `jsonschema`, `protobuf`, or empty.
    pub schema_encoding: String,
    /// The definition text (empty when the container does not carry one).
    pub definition: String,
}

/// Time window of an episode inside a bag, `[start, end)` in log-time nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First log time included.
    pub start: i64,
    /// First log time excluded.
    pub end: i64,
}

impl Window {
    /// Whether `time` is inside.
    pub fn contains(&self, time: i64) -> bool {
        time >= self.start && time < self.end
    }

    /// Whether `[first, last]` overlaps the window.
    pub fn overlaps(&self, first: i64, last: i64) -> bool {
        last >= self.start && first < self.end
    }
}

/// Whether the sorted `times` hold one in `[first, last]`: a pass that reads only some log times
/// skips a chunk that holds none of them without decompressing it.
pub fn holds_any(times: &[i64], first: i64, last: i64) -> bool {
    let at = times.partition_point(|&time| time < first);
    times.get(at).is_some_and(|&time| time <= last)
}

/// A structural problem found while reading (a CRC, an index, a truncation).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Defect {
    /// The file.
    pub path: PathBuf,
    /// What is wrong, with the numbers.
    pub message: String,
    /// What the user can do.
    pub hint: String,
}

/// What a pass over a container found, besides the messages.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Integrity {
    /// Structural problems.
    pub defects: Vec<Defect>,
    /// Messages delivered.
    pub messages: u64,
    /// Smallest log time delivered.
    pub first_log_time: Option<i64>,
    /// Largest log time delivered.
    pub last_log_time: Option<i64>,
    /// The pass stopped before the end of a file (truncated, crashed, corrupt).
    pub stopped_early: bool,
    /// Key/value metadata found in the file (MCAP metadata records, ROS 1 bag header fields).
    pub metadata: Vec<(String, String)>,
}

impl Integrity {
    /// Counts one delivered message.
    pub fn delivered(&mut self, log_time: i64) {
        self.messages += 1;
        self.first_log_time = Some(
            self.first_log_time
                .map_or(log_time, |first| first.min(log_time)),
        );
        self.last_log_time = Some(
            self.last_log_time
                .map_or(log_time, |last| last.max(log_time)),
        );
    }

    /// Records a defect.
    pub fn defect(&mut self, path: &std::path::Path, message: String, hint: &str) {
        self.defects.push(Defect {
            path: path.to_path_buf(),
            message,
            hint: hint.to_owned(),
        });
    }
}

/// The callback containers deliver messages to: connection, log time (ns), serialised bytes.
pub type Visit<'v> = dyn FnMut(&Connection, i64, &[u8]) + 'v;

/// Formats nanoseconds since the epoch (or since the bag's zero) as seconds, for messages.
pub fn secs(nanos: i64) -> String {
    format!("{:.3} s", nanos as f64 / 1e9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_any_is_inclusive_at_both_ends() {
        let times = [10, 20, 30];
        assert!(holds_any(&times, 10, 10) && holds_any(&times, 25, 30));
        assert!(!holds_any(&times, 11, 19) && !holds_any(&times, 31, 99));
        assert!(!holds_any(&[], 0, 100));
    }
}
