//! The quality spec: `roboqc.toml`, versioned with the dataset.
//!
//! Two layers, as in ruff and uv: [`Spec`] is the file as written (every field optional through
//! serde defaults, unknown keys rejected so a typo never silently does nothing), and
//! [`Settings`] is the spec resolved against the files it names (the URDF's position, velocity
//! and effort limits, parsed channel references and kind overrides) plus its hash, which every
//! result carries. Each check's `[checks.<name>]` settings live in the check's own file; the
//! check table gathers them into [`ChecksSpec`]. The defaults are the thresholds of the two
//! guides this project grew from; `roboqc spec init` prints [`spec_template`], and a test keeps
//! that template equal to [`Spec::default`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use roboqc_model::{ChannelRef, ChannelRefError, Column, ColumnKind, JointLimits, Quantity};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::urdf::{UrdfError, joint_limits};
use roboqc_findings::score::Weights;

pub use crate::table::ChecksSpec;

/// The hand-written part of the template: every section but `[checks]`.
const TEMPLATE_HEAD: &str = include_str!("spec_template.toml");

/// The commented default spec printed by `roboqc spec init`: the sections above `[checks]`,
/// then the `[checks]` sections generated from the check table ([`crate::table`]).
pub fn spec_template() -> String {
    format!("{TEMPLATE_HEAD}\n{}", crate::table::checks_template())
}

/// A spec that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The file cannot be read.
    #[error("cannot read the quality spec {}: {source}", path.display())]
    Read {
        /// The spec file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The TOML is malformed or has unknown keys.
    #[error("the quality spec {} is not valid: {message}\nhint: run `roboqc spec init` to see every key with its default", path.display())]
    Parse {
        /// The spec file.
        path: PathBuf,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A channel reference does not parse.
    #[error("in the quality spec, [streams] {key}: {source}")]
    Channel {
        /// The key.
        key: String,
        /// Why.
        source: ChannelRefError,
    },
    /// The URDF cannot be used.
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// A value is out of its allowed range.
    #[error("in the quality spec, {key} = {value}: {reason}")]
    Invalid {
        /// The key.
        key: String,
        /// The value.
        value: String,
        /// Why it is wrong.
        reason: String,
    },
}

/// `roboqc.toml` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Spec {
    /// `[dataset]`: how to read the dataset.
    pub dataset: DatasetSpec,
    /// `[streams]`: which stream plays which role (overrides what the reader inferred).
    pub streams: StreamsSpec,
    /// `[metadata]`: metadata field → the key your dataset uses for it.
    pub metadata: BTreeMap<String, String>,
    /// `[limits]`: valid `[min, max]` per joint position (by joint name) or per column
    /// (`stream[i]`), and `[limits.position]`, `[limits.velocity]`, `[limits.effort]` tables of
    /// per-joint bounds for each quantity.
    pub limits: BTreeMap<String, LimitEntry>,
    /// `[kinds]`: what a column measures, overriding what the reader inferred
    /// (`"observation.state[0:6]" = "joint_position"`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub kinds: BTreeMap<String, String>,
    /// `[tasks."<task>"]`: per-task expectations.
    pub tasks: BTreeMap<String, TaskSpec>,
    /// `[score]`: composite score weights.
    pub score: ScoreSpec,
    /// `[checks]` and `[checks.<name>]`: selection and thresholds.
    pub checks: ChecksSpec,
    /// `[rates]`: expected rate per stream (ROS topic), Hz, for `topic_rate`.
    pub rates: BTreeMap<String, f64>,
    /// `[pixels]`: how many frames the pixel checks decode.
    pub pixels: PixelsSpec,
}

/// One entry of `[limits]`: the `[min, max]` of a joint position or a `stream[i]` column, or
/// (under the keys `position`, `velocity`, `effort`) a table of per-joint bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LimitEntry {
    /// `shoulder_pan = [-3.14, 3.14]` or `"observation.state[6]" = [0.0, 100.0]`.
    Bounds([f64; 2]),
    /// `[limits.velocity]` with `shoulder_pan = [-2.0, 2.0]` under it.
    Table(BTreeMap<String, [f64; 2]>),
}

/// `[pixels]`: frame sampling for the pixel checks (`P`) and content-based sync.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PixelsSpec {
    /// Frames decoded per camera and episode, as bursts of 4 consecutive frames spread over the
    /// episode (`roboqc check --all-frames` decodes every frame). 0 turns pixel decoding off.
    pub frames_per_camera: usize,
    /// Estimate the camera-to-action lag from the pixels (decodes every frame of one camera
    /// over `content_sync_window_secs`) when the timestamps cannot show it (nominal, as in
    /// LeRobot).
    pub content_sync: bool,
    /// Seconds of the episode content-based sync decodes: the stretch where the robot's speed
    /// varies most. 0 decodes the whole episode (slower, for offline runs).
    pub content_sync_window_secs: f64,
    /// Lowest confidence (0–1) at which `camera_action_desync` reports the content-based lag.
    pub content_sync_min_confidence: f64,
}

impl Default for PixelsSpec {
    fn default() -> Self {
        Self {
            frames_per_camera: 32,
            content_sync: true,
            content_sync_window_secs: 6.0,
            content_sync_min_confidence: 0.5,
        }
    }
}

/// `[dataset]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetSpec {
    /// `auto`, `lerobot`, `hdf5`, `rlds` (also `tfds`, `tfrecord`) or `rosbag`.
    pub format: Option<String>,
    /// Sample rate to assume when the dataset does not declare one, Hz.
    pub fps: Option<f64>,
    /// A URDF whose `<limit lower upper>` give joint limits (relative to the spec file).
    pub urdf: Option<PathBuf>,
    /// For layouts no convention describes: stream name → dataset path in the file.
    pub layout: BTreeMap<String, String>,
    /// Dataset path of per-step timestamps, for layouts no convention describes.
    pub timestamps: Option<String>,
    /// Factor turning those timestamps into seconds (e.g. 0.001 for milliseconds).
    pub timestamps_to_secs: Option<f64>,
}

/// `[streams]`: role overrides, as channel references (`observation.state[6]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct StreamsSpec {
    /// The action stream.
    pub action: Option<String>,
    /// Gripper channels.
    pub gripper: Vec<String>,
    /// End-effector position (3 columns, metres).
    pub ee_position: Option<String>,
    /// Joint positions.
    pub joint_positions: Option<String>,
}

/// `[tasks."<task>"]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct TaskSpec {
    /// Expected episode duration for this task, seconds.
    pub expected_duration_secs: Option<f64>,
}

/// `[score]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ScoreSpec {
    /// Component weights (renormalised over the components that can be computed).
    pub weights: Weights,
}

/// The spec resolved for use: limits from the URDF merged in, channel references parsed, hashed.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The spec as written (after defaults).
    pub spec: Spec,
    /// Joint limits by quantity and joint name: from `[limits]`, then from the URDF for joints
    /// not given there.
    pub limits: JointLimits,
    /// Limits of single columns, by `stream[i]` reference (`[limits]` keys with a `[`): they
    /// bound that column whatever its kind.
    pub column_limits: BTreeMap<String, (f64, f64)>,
    /// Parsed `[kinds]` overrides, in key order.
    pub kinds: Vec<(ChannelRef, ColumnKind)>,
    /// Parsed role overrides.
    pub roles: RoleOverrides,
    /// Hex SHA-256 of the resolved settings (spec and limits), carried by every result.
    pub hash: String,
    /// Where the spec came from (`None` for the built-in defaults).
    pub source: Option<PathBuf>,
}

/// Parsed `[streams]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RoleOverrides {
    /// Action override.
    pub action: Option<ChannelRef>,
    /// Gripper override (replaces the inferred list when non-empty).
    pub grippers: Vec<ChannelRef>,
    /// End-effector override.
    pub ee_position: Option<ChannelRef>,
    /// Joint-position override.
    pub joint_positions: Option<ChannelRef>,
}

impl Spec {
    /// Parses a spec from TOML text (`path` is only for messages).
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, SpecError> {
        toml::from_str(text).map_err(|error| SpecError::Parse {
            path: path.to_owned(),
            message: error.to_string(),
        })
    }

    /// Reads and parses a spec file.
    pub fn load(path: &Path) -> Result<Self, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|source| SpecError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml(&text, path)
    }
}

impl Settings {
    /// Resolves a spec. `base_dir` is where relative paths in it (the URDF) are resolved from;
    /// `urdf_override` (from `--urdf`) wins over `[dataset] urdf`.
    pub fn resolve(
        spec: Spec,
        base_dir: &Path,
        urdf_override: Option<&Path>,
        source: Option<PathBuf>,
    ) -> Result<Self, SpecError> {
        validate(&spec)?;
        let (mut limits, column_limits) = spec_limits(&spec.limits);
        let urdf = urdf_override
            .map(Path::to_path_buf)
            .or_else(|| spec.dataset.urdf.as_ref().map(|path| base_dir.join(path)));
        if let Some(urdf) = &urdf {
            limits.fill_from(&joint_limits(urdf)?);
        }
        let kinds = spec
            .kinds
            .iter()
            .map(|(channel, kind)| {
                let channel = ChannelRef::parse(channel).map_err(|source| SpecError::Channel {
                    key: format!("[kinds] {channel}"),
                    source,
                })?;
                Ok((channel, parse_kind(kind)?))
            })
            .collect::<Result<Vec<_>, SpecError>>()?;
        let parse = |key: &str, text: &str| {
            ChannelRef::parse(text).map_err(|source| SpecError::Channel {
                key: key.to_owned(),
                source,
            })
        };
        let roles = RoleOverrides {
            action: spec
                .streams
                .action
                .as_deref()
                .map(|t| parse("action", t))
                .transpose()?,
            grippers: spec
                .streams
                .gripper
                .iter()
                .map(|t| parse("gripper", t))
                .collect::<Result<_, _>>()?,
            ee_position: spec
                .streams
                .ee_position
                .as_deref()
                .map(|t| parse("ee_position", t))
                .transpose()?,
            joint_positions: spec
                .streams
                .joint_positions
                .as_deref()
                .map(|t| parse("joint_positions", t))
                .transpose()?,
        };
        let hash = hash_of(&spec, &limits);
        Ok(Self {
            spec,
            limits,
            column_limits,
            kinds,
            roles,
            hash,
            source,
        })
    }

    /// The built-in defaults.
    pub fn defaults() -> Self {
        let spec = Spec::default();
        let hash = hash_of(&spec, &JointLimits::default());
        Self {
            spec,
            limits: JointLimits::default(),
            column_limits: BTreeMap::new(),
            kinds: Vec::new(),
            roles: RoleOverrides::default(),
            hash,
            source: None,
        }
    }

    /// The limits of a column: a `stream[i]` entry of `[limits]` first (it bounds that column
    /// whatever its kind), else the joint limits of the quantity the column's kind measures,
    /// matched by joint name ([`JointLimits::lookup`]). A velocity column is only ever compared
    /// with velocity limits: the quantity comes from its kind.
    ///
    /// Checks ask this for every column of every episode, so the `stream[i]` key is found
    /// without formatting it (a `format!` per column was a tenth of some checks' cost).
    pub fn limit_for(&self, column: &Column<'_>) -> Option<(f64, f64)> {
        self.limit_of(&column.stream.name, column.dim, column.name, column.kind)
    }

    /// [`Settings::limit_for`] from a column's parts.
    pub fn limit_of(
        &self,
        stream: &str,
        dim: usize,
        name: &str,
        kind: ColumnKind,
    ) -> Option<(f64, f64)> {
        limit_by_reference(&self.column_limits, stream, dim).or_else(|| {
            kind.limited_quantity()
                .and_then(|quantity| self.limits.lookup(quantity, name))
        })
    }
}

/// `[limits]` split into joint limits by quantity (bare joint names are positions) and
/// `stream[i]` column limits.
fn spec_limits(
    entries: &BTreeMap<String, LimitEntry>,
) -> (JointLimits, BTreeMap<String, (f64, f64)>) {
    let mut joints = JointLimits::default();
    let mut columns = BTreeMap::new();
    for (key, entry) in entries {
        match entry {
            LimitEntry::Bounds([low, high]) if key.contains('[') => {
                columns.insert(key.clone(), (*low, *high));
            }
            LimitEntry::Bounds([low, high]) => {
                joints.position.insert(key.clone(), (*low, *high));
            }
            LimitEntry::Table(table) => {
                let Some(quantity) = Quantity::ALL.into_iter().find(|q| q.as_str() == key) else {
                    continue; // refused by `validate`
                };
                for (joint, [low, high]) in table {
                    joints.of_mut(quantity).insert(joint.clone(), (*low, *high));
                }
            }
        }
    }
    (joints, columns)
}

fn parse_kind(text: &str) -> Result<ColumnKind, SpecError> {
    ColumnKind::parse(text).ok_or_else(|| SpecError::Invalid {
        key: "kinds".to_owned(),
        value: text.to_owned(),
        reason: format!(
            "is not a column kind; use one of {}",
            ColumnKind::ALL.map(ColumnKind::as_str).join(", ")
        ),
    })
}

/// The limits under the key `format!("{stream}[{dim}]")`, found without building it: keys that
/// start with `stream` are contiguous in the map's order, and at most one of them is that key.
fn limit_by_reference(
    limits: &BTreeMap<String, (f64, f64)>,
    stream: &str,
    dim: usize,
) -> Option<(f64, f64)> {
    limits
        .range::<str, _>((
            std::ops::Bound::Included(stream),
            std::ops::Bound::Unbounded,
        ))
        .take_while(|(key, _)| key.starts_with(stream))
        .find(|(key, _)| is_reference(key, stream, dim))
        .map(|(_, limit)| *limit)
}

/// Whether `key` is exactly `format!("{stream}[{dim}]")`: `dim` in decimal, with no sign and
/// no leading zero (which `str::parse` alone would accept).
fn is_reference(key: &str, stream: &str, dim: usize) -> bool {
    key.strip_prefix(stream)
        .and_then(|rest| rest.strip_prefix('['))
        .and_then(|rest| rest.strip_suffix(']'))
        .is_some_and(|digits| {
            !digits.is_empty()
                && digits.bytes().all(|b| b.is_ascii_digit())
                && (digits == "0" || !digits.starts_with('0'))
                && digits.parse::<usize>() == Ok(dim)
        })
}

fn validate(spec: &Spec) -> Result<(), SpecError> {
    let invalid = |key: &str, value: String, reason: &str| SpecError::Invalid {
        key: key.to_owned(),
        value,
        reason: reason.to_owned(),
    };
    if roboqc_findings::Severity::parse(&spec.checks.fail_on).is_none() {
        return Err(invalid(
            "checks.fail_on",
            spec.checks.fail_on.clone(),
            "must be \"info\", \"warn\" or \"fail\"",
        ));
    }
    if let Some(fps) = spec.dataset.fps
        && !(fps.is_finite() && fps > 0.0)
    {
        return Err(invalid(
            "dataset.fps",
            fps.to_string(),
            "must be a positive number",
        ));
    }
    let window = spec.pixels.content_sync_window_secs;
    if !(window.is_finite() && window >= 0.0) {
        return Err(invalid(
            "pixels.content_sync_window_secs",
            window.to_string(),
            "must be 0 (the whole episode) or a positive number of seconds",
        ));
    }
    for (stream, hz) in &spec.rates {
        if !(hz.is_finite() && *hz > 0.0) {
            return Err(invalid(
                &format!("rates.{stream}"),
                hz.to_string(),
                "must be a positive rate in Hz",
            ));
        }
    }
    let terminal = &spec.checks.reward_discount_inconsistent.terminal_discount;
    if !terminal.eq_ignore_ascii_case("off") && roboqc_findings::Severity::parse(terminal).is_none()
    {
        return Err(invalid(
            "checks.reward_discount_inconsistent.terminal_discount",
            terminal.clone(),
            "must be \"info\", \"warn\", \"fail\" or \"off\"",
        ));
    }
    let bounds_ok = |key: &str, [low, high]: [f64; 2]| {
        if low >= high || low.is_nan() || high.is_nan() {
            Err(invalid(
                key,
                format!("[{low}, {high}]"),
                "the lower limit must be below the upper one",
            ))
        } else {
            Ok(())
        }
    };
    for (name, entry) in &spec.limits {
        match entry {
            LimitEntry::Bounds(bounds) => bounds_ok(&format!("limits.{name}"), *bounds)?,
            LimitEntry::Table(table) => {
                if !Quantity::ALL.iter().any(|q| q.as_str() == name) {
                    return Err(invalid(
                        &format!("limits.{name}"),
                        "a table".to_owned(),
                        "only [limits.position], [limits.velocity] and [limits.effort] hold tables; a joint's limits are `joint = [min, max]`",
                    ));
                }
                for (joint, bounds) in table {
                    bounds_ok(&format!("limits.{name}.{joint}"), *bounds)?;
                }
            }
        }
    }
    spec.score
        .weights
        .validate()
        .map_err(|reason| invalid("score.weights", String::new(), &reason.to_string()))?;
    Ok(())
}

fn hash_of(spec: &Spec, limits: &JointLimits) -> String {
    // serde_json over BTreeMaps and structs is deterministic: same settings, same hash.
    let text = serde_json::to_string(&(spec, limits)).unwrap_or_default();
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().take(8).fold(String::new(), |mut hex, byte| {
        use std::fmt::Write as _;
        let _ = write!(hex, "{byte:02x}");
        hex
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn template_is_the_defaults() {
        let parsed = Spec::from_toml(&spec_template(), Path::new("template")).unwrap();
        assert_eq!(parsed, Spec::default());
    }

    #[test]
    fn unknown_keys_are_rejected_with_the_file() {
        let error = Spec::from_toml(
            "[checks.dropped_frame]\nwarn = 1\n",
            Path::new("roboqc.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(error.contains("roboqc.toml"), "{error}");
        assert!(error.contains("dropped_frame"), "{error}");
    }

    /// A one-row stream of `names` with `kinds`, for limit lookups.
    fn stream(name: &str, names: &[&str], kinds: &[ColumnKind]) -> roboqc_model::Stream {
        roboqc_model::Stream {
            name: name.to_owned(),
            timestamps: roboqc_model::Timestamps::nominal(1, 30.0),
            frame_index: None,
            unit: None,
            data: roboqc_model::StreamData::Numeric(
                roboqc_model::NumericData::new(
                    names.len(),
                    vec![0.0; names.len()],
                    names.iter().map(|n| (*n).to_owned()).collect(),
                )
                .unwrap()
                .with_kinds(kinds.to_vec()),
            ),
        }
    }

    fn limit(settings: &Settings, stream: &roboqc_model::Stream, dim: usize) -> Option<(f64, f64)> {
        let episode = roboqc_model::Episode {
            streams: vec![stream.clone()],
            ..roboqc_model::Episode::default()
        };
        let column = episode.columns().nth(dim).unwrap();
        settings.limit_for(&column)
    }

    #[test]
    fn limits_match_lerobot_suffixes_and_refs() {
        let spec = Spec::from_toml(
            "[limits]\nshoulder_pan = [-1.0, 1.0]\n\"observation.state[5]\" = [0.0, 100.0]\n",
            Path::new("x"),
        )
        .unwrap();
        let settings = Settings::resolve(spec, Path::new("."), None, None).unwrap();
        let state = stream(
            "observation.state",
            &["shoulder_pan.pos", "elbow", "2", "3", "4", "gripper.pos"],
            &[ColumnKind::JointPosition; 6],
        );
        assert_eq!(limit(&settings, &state, 0), Some((-1.0, 1.0)));
        assert_eq!(limit(&settings, &state, 5), Some((0.0, 100.0)));
        assert_eq!(limit(&settings, &state, 1), None);
    }

    #[test]
    fn each_kind_meets_the_limits_of_its_quantity() {
        let spec = Spec::from_toml(
            "[limits]\nshoulder = [-1.0, 1.0]\n[limits.velocity]\nshoulder = [-2.0, 2.0]\n[limits.effort]\nshoulder = [-30.0, 30.0]\n",
            Path::new("x"),
        )
        .unwrap();
        let settings = Settings::resolve(spec, Path::new("."), None, None).unwrap();
        let position = stream("pos", &["shoulder"], &[ColumnKind::JointPosition]);
        let velocity = stream("vel", &["shoulder"], &[ColumnKind::JointVelocity]);
        let effort = stream("eff", &["shoulder"], &[ColumnKind::JointEffort]);
        let other = stream("x", &["shoulder"], &[ColumnKind::Other]);
        assert_eq!(limit(&settings, &position, 0), Some((-1.0, 1.0)));
        assert_eq!(limit(&settings, &velocity, 0), Some((-2.0, 2.0)));
        assert_eq!(limit(&settings, &effort, 0), Some((-30.0, 30.0)));
        assert_eq!(limit(&settings, &other, 0), None);
        // Only the three quantities hold tables.
        let spec =
            Spec::from_toml("[limits.speed]\nshoulder = [-1.0, 1.0]\n", Path::new("x")).unwrap();
        let error = Settings::resolve(spec, Path::new("."), None, None)
            .unwrap_err()
            .to_string();
        assert!(error.contains("limits.speed"), "{error}");
    }

    #[test]
    fn kinds_are_parsed_and_unknown_kinds_named() {
        let spec = Spec::from_toml(
            "[kinds]\n\"observation.state[0:2]\" = \"joint_velocity\"\n",
            Path::new("x"),
        )
        .unwrap();
        let settings = Settings::resolve(spec, Path::new("."), None, None).unwrap();
        assert_eq!(
            settings.kinds,
            vec![(
                ChannelRef::columns("observation.state", vec![0, 1]),
                ColumnKind::JointVelocity
            )]
        );
        let spec = Spec::from_toml("[kinds]\naction = \"speed\"\n", Path::new("x")).unwrap();
        let error = Settings::resolve(spec, Path::new("."), None, None)
            .unwrap_err()
            .to_string();
        assert!(error.contains("joint_velocity"), "{error}");
    }

    #[test]
    fn references_are_found_exactly_as_formatted() {
        let mut limits: BTreeMap<String, (f64, f64)> = BTreeMap::new();
        for (i, key) in [
            "a[1]",
            "a[01]",
            "a[+2]",
            "a[]",
            "a[3",
            "a3]",
            "ab[3]",
            "a[10]",
            "a[0]",
            "a.b[4]",
            "a",
            "[5]",
            "a[ 6]",
            "a[18446744073709551615]",
        ]
        .into_iter()
        .enumerate()
        {
            limits.insert(key.to_owned(), (i as f64, 100.0));
        }
        for stream in ["a", "ab", "a.b", "", "b", "a["] {
            for dim in [0, 1, 2, 3, 4, 5, 6, 10, 100, usize::MAX] {
                assert_eq!(
                    limit_by_reference(&limits, stream, dim),
                    limits.get(&format!("{stream}[{dim}]")).copied(),
                    "{stream} {dim}"
                );
            }
        }
        assert_eq!(limit_by_reference(&limits, "a", 1), Some((0.0, 100.0)));
        assert_eq!(limit_by_reference(&limits, "a", 2), None);
        assert_eq!(limit_by_reference(&BTreeMap::new(), "a", 1), None);
    }

    #[test]
    fn bad_values_are_named() {
        let spec = Spec::from_toml("[limits]\nj = [1.0, -1.0]\n", Path::new("x")).unwrap();
        let error = Settings::resolve(spec, Path::new("."), None, None)
            .unwrap_err()
            .to_string();
        assert!(error.contains("limits.j"), "{error}");
        let spec = Spec::from_toml("[checks]\nfail_on = \"sometimes\"\n", Path::new("x")).unwrap();
        assert!(Settings::resolve(spec, Path::new("."), None, None).is_err());
    }

    #[test]
    fn hash_changes_with_thresholds() {
        let a = Settings::defaults().hash;
        let mut spec = Spec::default();
        spec.checks.dropped_frames.fail = 0.05;
        let b = Settings::resolve(spec, Path::new("."), None, None)
            .unwrap()
            .hash;
        assert_ne!(a, b);
        assert_eq!(
            a,
            Settings::resolve(Spec::default(), Path::new("."), None, None)
                .unwrap()
                .hash
        );
    }
}
