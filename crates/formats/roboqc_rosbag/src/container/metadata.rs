//! rosbag2's `metadata.yaml` (versions 4 to 9), parsed with `serde-saphyr`. Every field is
//! optional: versions add fields (`files` in 5, `custom_data` in 6, `ros_distro` in 7,
//! `type_description_hash` in 8, `QoS` profiles as a list in 9) and this reader needs only a few.

use std::collections::BTreeMap;

use serde::Deserialize;

/// The file's root.
#[derive(Debug, Clone, Deserialize)]
pub struct MetadataFile {
    /// The only key.
    pub rosbag2_bagfile_information: BagInfo,
}

/// `rosbag2_bagfile_information`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct BagInfo {
    /// Metadata format version.
    pub version: u32,
    /// `sqlite3` or `mcap`.
    pub storage_identifier: String,
    /// Storage files, relative to the folder, in recording order.
    pub relative_file_paths: Vec<String>,
    /// Per-file details (version 5 on).
    pub files: Vec<FileInfo>,
    /// Bag duration.
    pub duration: Nanoseconds,
    /// Bag start.
    pub starting_time: SinceEpoch,
    /// Total messages.
    pub message_count: u64,
    /// Topics and their counts.
    pub topics_with_message_count: Vec<TopicCount>,
    /// `zstd` or empty.
    pub compression_format: String,
    /// `FILE`, `MESSAGE` or empty.
    pub compression_mode: String,
    /// User metadata given to `ros2 bag record --custom-data` (version 6 on).
    pub custom_data: Option<BTreeMap<String, Scalar>>,
    /// ROS distribution (version 7 on).
    pub ros_distro: String,
}

/// A YAML scalar of `custom_data` (written as strings by rosbag2, but hand-edited files have
/// numbers and booleans too).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Scalar {
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// Text.
    Text(String),
}

impl std::fmt::Display for Scalar {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(value) => write!(f, "{value}"),
            Self::Int(value) => write!(f, "{value}"),
            Self::Float(value) => write!(f, "{value}"),
            Self::Text(value) => f.write_str(value),
        }
    }
}

/// `{nanoseconds: N}`.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(default)]
pub struct Nanoseconds {
    /// The value.
    pub nanoseconds: i64,
}

/// `{nanoseconds_since_epoch: N}`.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(default)]
pub struct SinceEpoch {
    /// The value.
    pub nanoseconds_since_epoch: i64,
}

/// One entry of `files`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct FileInfo {
    /// Relative path.
    pub path: String,
    /// Messages in the file.
    pub message_count: u64,
}

/// One entry of `topics_with_message_count`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct TopicCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Messages recorded on it.
    pub message_count: u64,
}

/// `topic_metadata`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct TopicMetadata {
    /// Topic name.
    pub name: String,
    /// Message type.
    #[serde(rename = "type")]
    pub msg_type: String,
    /// `cdr` (or anything else a writer chose).
    pub serialization_format: String,
}

/// Parses the text of a `metadata.yaml`.
pub fn parse(text: &str) -> Result<BagInfo, String> {
    serde_saphyr::from_str::<MetadataFile>(text)
        .map(|file| file.rosbag2_bagfile_information)
        .map_err(|error| error.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_v4_and_v9_shapes() {
        let v4 = "rosbag2_bagfile_information:\n  version: 4\n  storage_identifier: sqlite3\n  relative_file_paths:\n    - talker.db3\n  duration:\n    nanoseconds: 4531096768\n  starting_time:\n    nanoseconds_since_epoch: 1604343210061498324\n  message_count: 20\n  topics_with_message_count:\n    - topic_metadata:\n        name: /topic\n        type: std_msgs/msg/String\n        serialization_format: cdr\n        offered_qos_profiles: \"- history: 3\\n  depth: 0\"\n      message_count: 10\n  compression_format: \"\"\n  compression_mode: \"\"\n";
        let info = parse(v4).unwrap();
        assert_eq!(info.version, 4);
        assert_eq!(info.relative_file_paths, ["talker.db3"]);
        assert_eq!(info.topics_with_message_count[0].message_count, 10);
        let v9 = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  relative_file_paths: [a_0.mcap, a_1.mcap]\n  files:\n    - path: a_0.mcap\n      starting_time: {nanoseconds_since_epoch: 1}\n      duration: {nanoseconds: 2}\n      message_count: 3\n  topics_with_message_count:\n    - topic_metadata:\n        name: /js\n        type: sensor_msgs/msg/JointState\n        serialization_format: cdr\n        offered_qos_profiles:\n          - history: keep_last\n            depth: 10\n        type_description_hash: RIHS01_abc\n      message_count: 3\n  custom_data:\n    operator: alice\n  ros_distro: jazzy\n";
        let info = parse(v9).unwrap();
        assert_eq!(info.files[0].message_count, 3);
        assert_eq!(
            info.custom_data.unwrap().get("operator"),
            Some(&Scalar::Text("alice".to_owned()))
        );
        assert!(parse("not: [valid").is_err());
    }
}
