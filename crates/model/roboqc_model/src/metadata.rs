//! Episode metadata, what the source declares about itself, and non-fatal read problems.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

/// Everything about an episode that is not a time series. Missing is `None`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct EpisodeMetadata {
    /// Dataset name (folder or file stem).
    pub dataset: String,
    /// Position of the episode in the dataset (LeRobot `episode_index`, robomimic `demo_N`).
    pub episode_index: u64,
    /// The source's own identifier, when it has one (`demo_3`, a file name, a UUID).
    pub episode_id: Option<String>,
    /// Task name or description.
    pub task: Option<String>,
    /// Natural-language instruction given to the policy.
    pub language_instruction: Option<String>,
    /// Who teleoperated.
    pub operator: Option<String>,
    /// Collection session.
    pub session: Option<String>,
    /// Scene identifier or description.
    pub scene: Option<String>,
    /// Object configuration.
    pub objects: Option<String>,
    /// Success label.
    pub success: Option<bool>,
    /// Dataset split (`train`, `valid`, `test`).
    pub split: Option<String>,
    /// Robot type.
    pub robot_type: Option<String>,
    /// Nominal sample rate of the episode's table, Hz.
    pub fps: Option<f64>,
    /// Files this episode was read from.
    pub source_files: Vec<PathBuf>,
    /// Other metadata keys the source has, as text, sorted by key.
    pub extra: BTreeMap<String, String>,
}

/// What the source declares about the episode, to be compared with what it holds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Declared {
    /// Declared number of frames/steps, with the place that declares it.
    pub length: Option<(u64, String)>,
    /// Declared shapes and dtypes per stream.
    pub shapes: Vec<DeclaredShape>,
    /// Declared per-stream, per-dimension `[min, max]` (LeRobot per-episode stats).
    pub ranges: BTreeMap<String, (Vec<f64>, Vec<f64>, String)>,
    /// Declared video frame rate per camera, Hz.
    pub video_fps: BTreeMap<String, f64>,
    /// Declared presence of real content per stream (RLDS `episode_metadata/has_image_0`:
    /// `false` means the stream holds placeholders), with the place that declares it.
    pub content: BTreeMap<String, (bool, String)>,
    /// Joint limits the dataset itself declares (a URDF it carries, such as a ROS bag's
    /// `/robot_description`), by quantity and joint name; used where roboqc.toml and `--urdf`
    /// give none.
    pub joint_limits: crate::JointLimits,
    /// Where `joint_limits` come from (`/robot_description in the bag`).
    pub joint_limits_source: Option<String>,
}

/// A declared feature shape.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct DeclaredShape {
    /// The stream.
    pub stream: String,
    /// Declared per-sample shape (e.g. `[26]`).
    pub shape: Vec<usize>,
    /// Declared dtype (`float32`, `video`, …).
    pub dtype: String,
    /// The place that declares it (`meta/info.json`).
    pub source: String,
}

/// A problem met while reading that did not stop the rest of the episode from being read.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct ReadIssue {
    /// What kind of problem.
    pub kind: ReadIssueKind,
    /// The stream concerned, if one.
    pub stream: Option<String>,
    /// The file concerned, if one.
    pub path: Option<PathBuf>,
    /// What is wrong, with the numbers.
    pub message: String,
    /// What the user can do about it.
    pub hint: String,
}

/// Kinds of read problems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReadIssueKind {
    /// A file the source refers to is not there.
    MissingFile,
    /// A file is there but cannot be parsed (corrupt, truncated).
    Corrupt,
    /// A stream the source declares is absent.
    MissingStream,
    /// A stream has a type roboqc cannot use as declared.
    WrongType,
    /// The episode holds no samples.
    Empty,
}

impl ReadIssueKind {
    /// The snake-case name used in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::MissingFile => "missing_file",
            Self::Corrupt => "corrupt",
            Self::MissingStream => "missing_stream",
            Self::WrongType => "wrong_type",
            Self::Empty => "empty",
        }
    }
}

impl EpisodeMetadata {
    /// Files one metadata key/value pair under the field it names, recognising the common
    /// spellings (`operator` / `operator_id`, `scene` / `scene_id`, `success` / `is_success`,
    /// `task` / `task_name`, `language_instruction` / `instruction` / `lang`, …). Keys it does
    /// not recognise go to [`EpisodeMetadata::extra`]. Readers call this for every key they find
    /// so that all formats agree on the spellings.
    pub fn apply_key(&mut self, key: &str, value: &str) {
        let text = || Some(value.to_owned());
        match key.to_ascii_lowercase().as_str() {
            "operator" | "operator_id" | "operator_name" | "teleoperator" | "collector" => {
                self.operator = text();
            }
            "session" | "session_id" | "session_name" => self.session = text(),
            "scene" | "scene_id" | "scene_name" | "environment" | "env_config" => {
                self.scene = text();
            }
            "objects" | "object" | "object_id" | "object_config" | "objects_config" => {
                self.objects = text();
            }
            "success" | "is_success" | "succeeded" | "task_success" => {
                self.success = parse_bool(value);
            }
            "split" => self.split = text(),
            "task" | "task_name" | "task_description" => self.task = text(),
            "language_instruction" | "instruction" | "lang" | "language" | "prompt" => {
                self.language_instruction = text();
            }
            "robot_type" | "robot" => self.robot_type = text(),
            _ => {
                self.extra.insert(key.to_owned(), value.to_owned());
            }
        }
    }
}

/// `true`/`false`, `1`/`0`, `yes`/`no` (any case); anything else is unknown.
pub fn parse_bool(value: &str) -> Option<bool> {
    match value.trim().to_ascii_lowercase().as_str() {
        "true" | "1" | "yes" | "y" | "1.0" => Some(true),
        "false" | "0" | "no" | "n" | "0.0" => Some(false),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recognises_common_spellings() {
        let mut meta = EpisodeMetadata::default();
        meta.apply_key("operator_id", "alice");
        meta.apply_key("is_success", "True");
        meta.apply_key("lang", "pick the cube");
        meta.apply_key("scene_id", "kitchen_2");
        meta.apply_key("camera_serial", "123");
        assert_eq!(meta.operator.as_deref(), Some("alice"));
        assert_eq!(meta.success, Some(true));
        assert_eq!(meta.language_instruction.as_deref(), Some("pick the cube"));
        assert_eq!(meta.scene.as_deref(), Some("kitchen_2"));
        assert_eq!(
            meta.extra.get("camera_serial").map(String::as_str),
            Some("123")
        );
        meta.apply_key("success", "maybe");
        assert_eq!(meta.success, None);
    }
}
