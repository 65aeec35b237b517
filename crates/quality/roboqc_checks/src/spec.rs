//! The quality spec: `roboqc.toml`, versioned with the dataset.
//!
//! Two layers, as in ruff and uv: [`Spec`] is the file as written (every field optional through
//! serde defaults, unknown keys rejected so a typo never silently does nothing), and
//! [`Settings`] is the spec resolved against the files it names (the URDF's joint limits, parsed
//! channel references) plus its hash, which every result carries. The defaults are the
//! thresholds of the two guides this project grew from; `roboqc spec init` prints
//! [`SPEC_TEMPLATE`], and a test keeps that template equal to [`Spec::default`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use roboqc_model::{ChannelRef, ChannelRefError};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::score::Weights;
use crate::urdf::{UrdfError, joint_limits};

/// The commented default spec printed by `roboqc spec init`.
pub const SPEC_TEMPLATE: &str = include_str!("spec_template.toml");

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
    /// `[limits]`: valid `[min, max]` per joint/column name or `stream[i]` reference.
    pub limits: BTreeMap<String, [f64; 2]>,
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
    /// `auto`, `lerobot`, `hdf5` or `rlds` (also `tfds`, `tfrecord`).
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

/// `[checks]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChecksSpec {
    /// Codes, code prefixes or names to run (`ALL`, `T`, `T001`, `dropped_frames`).
    pub select: Vec<String>,
    /// Codes, prefixes or names not to run.
    pub ignore: Vec<String>,
    /// Lowest severity that makes `roboqc check` exit 1: `info`, `warn` or `fail`.
    pub fail_on: String,
    /// Thresholds per check.
    pub dropped_frames: DroppedFrames,
    /// Thresholds per check.
    pub irregular_timestamps: IrregularTimestamps,
    /// Thresholds per check.
    pub camera_action_desync: CameraActionDesync,
    /// Thresholds per check.
    pub value_out_of_range: ValueOutOfRange,
    /// Thresholds per check.
    pub saturated_signal: SaturatedSignal,
    /// Thresholds per check.
    pub episode_duration_out_of_range: EpisodeDuration,
    /// Thresholds per check.
    pub excessive_jerk: ExcessiveJerk,
    /// Thresholds per check.
    pub gripper_never_actuated: GripperNeverActuated,
    /// Thresholds per check.
    pub idle_segments: IdleSegments,
    /// Thresholds per check.
    pub missing_annotation: MissingAnnotation,
    /// Thresholds per check.
    pub metadata_mismatch: MetadataMismatch,
    /// Thresholds for the action-normality score component.
    pub action_normality: ActionNormality,
    /// Thresholds per check.
    pub reward_discount_inconsistent: RewardDiscountInconsistent,
    /// Thresholds per check.
    pub content_flag_mismatch: ContentFlagMismatch,
    /// Thresholds per check.
    pub topic_rate: TopicRate,
    /// Thresholds per check.
    pub frozen_timestamps: FrozenTimestamps,
    /// Thresholds per check.
    pub out_of_order_receipt: OutOfOrderReceipt,
    /// Thresholds per check.
    pub stamp_latency: StampLatency,
    /// Thresholds per check.
    pub undecodable_frames: UndecodableFrames,
    /// Thresholds per check.
    pub black_frames: BlackFrames,
    /// Thresholds per check.
    pub frozen_camera: FrozenCamera,
    /// Thresholds per check.
    pub blurry_frames: BlurryFrames,
    /// Thresholds per check.
    pub bad_exposure: BadExposure,
    /// Thresholds per check.
    pub camera_motion: CameraMotion,
    /// Thresholds per check.
    pub depth_holes: DepthHoles,
}

impl Default for ChecksSpec {
    fn default() -> Self {
        Self {
            select: vec!["ALL".to_owned()],
            ignore: Vec::new(),
            fail_on: "fail".to_owned(),
            dropped_frames: DroppedFrames::default(),
            irregular_timestamps: IrregularTimestamps::default(),
            camera_action_desync: CameraActionDesync::default(),
            value_out_of_range: ValueOutOfRange::default(),
            saturated_signal: SaturatedSignal::default(),
            episode_duration_out_of_range: EpisodeDuration::default(),
            excessive_jerk: ExcessiveJerk::default(),
            gripper_never_actuated: GripperNeverActuated::default(),
            idle_segments: IdleSegments::default(),
            missing_annotation: MissingAnnotation::default(),
            metadata_mismatch: MetadataMismatch::default(),
            action_normality: ActionNormality::default(),
            reward_discount_inconsistent: RewardDiscountInconsistent::default(),
            content_flag_mismatch: ContentFlagMismatch::default(),
            topic_rate: TopicRate::default(),
            frozen_timestamps: FrozenTimestamps::default(),
            out_of_order_receipt: OutOfOrderReceipt::default(),
            stamp_latency: StampLatency::default(),
            undecodable_frames: UndecodableFrames::default(),
            black_frames: BlackFrames::default(),
            frozen_camera: FrozenCamera::default(),
            blurry_frames: BlurryFrames::default(),
            bad_exposure: BadExposure::default(),
            camera_motion: CameraMotion::default(),
            depth_holes: DepthHoles::default(),
        }
    }
}

/// Defines a thresholds struct with serde defaults that are also its `Default`.
macro_rules! thresholds {
    ($(#[doc = $doc:expr])* $name:ident { $($(#[doc = $fdoc:expr])* $field:ident : $ty:ty = $default:expr),* $(,)? }) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name { $($(#[doc = $fdoc])* pub $field: $ty),* }
        impl Default for $name {
            fn default() -> Self { Self { $($field: $default),* } }
        }
    };
}

thresholds!(
    /// `[checks.dropped_frames]`: fraction of expected camera frames missing.
    DroppedFrames {
        /// Warn above this fraction.
        warn: f64 = 0.01,
        /// Fail above this fraction (the pipeline guide: > 2% missing fails).
        fail: f64 = 0.02,
    }
);

thresholds!(
    /// `[checks.irregular_timestamps]`.
    IrregularTimestamps {
        /// Warn when the largest deviation from the sample grid exceeds this fraction of a period.
        jitter_warn: f64 = 0.25,
        /// Fail above this fraction of a period.
        jitter_fail: f64 = 0.5,
        /// A step longer than this many periods is a gap.
        gap_periods: f64 = 1.5,
        /// Fail when gaps add up to more than this fraction of the episode.
        gap_fail_fraction: f64 = 0.02,
    }
);

thresholds!(
    /// `[checks.camera_action_desync]`: nearest-action distance per camera frame.
    CameraActionDesync {
        /// Warn above this many ms. Unset: 10 ms, or 100 ms / control rate when that is
        /// lower (the evaluation guide: < 10 ms at 10 Hz control, < 5 ms at 20 Hz).
        warn_ms: Option<f64> = None,
        /// Fail above this many ms. Unset: twice the warn threshold, at most 20 ms (the
        /// pipeline guide: 20+ ms is problematic).
        fail_ms: Option<f64> = None,
        /// Share of frames whose offset has the median's sign for the offset to count as constant.
        constant_sign_share: f64 = 0.9,
        /// Camera and action stamps this many seconds apart, consistently, are on different
        /// clocks (reported as such, not judged as desync).
        clock_offset_secs: f64 = 1.0,
    }
);

thresholds!(
    /// `[checks.value_out_of_range]`.
    ValueOutOfRange {
        /// Excess beyond a limit, as a fraction of the limit span, up to which it is only a warning.
        warn_margin: f64 = 0.02,
    }
);

thresholds!(
    /// `[checks.saturated_signal]`: flat at the edge of the valid range.
    SaturatedSignal {
        /// Warn when flat at a limit for longer than this, seconds.
        warn_secs: f64 = 0.5,
        /// Fail when longer than this, seconds.
        fail_secs: f64 = 2.0,
        /// Distance to the edge that still counts as "at" it, as a fraction of the span.
        tolerance: f64 = 0.001,
    }
);

thresholds!(
    /// `[checks.episode_duration_out_of_range]`: duration / expected duration.
    EpisodeDuration {
        /// Fail below this ratio (the pipeline guide: 0.5×).
        fail_below: f64 = 0.5,
        /// Fail above this ratio (the pipeline guide: 3×).
        fail_above: f64 = 3.0,
        /// Warn below this ratio.
        warn_below: f64 = 0.67,
        /// Warn above this ratio.
        warn_above: f64 = 2.0,
        /// Episodes of a task needed before its median serves as the expectation.
        min_episodes_for_median: u64 = 3,
    }
);

thresholds!(
    /// `[checks.excessive_jerk]`.
    ExcessiveJerk {
        /// End-effector jerk that warns, m/s³.
        warn_m_per_s3: f64 = 5.0,
        /// End-effector jerk that fails, m/s³ (the pipeline guide: < 10 m/s³).
        fail_m_per_s3: f64 = 10.0,
        /// Smoothing window of the Savitzky–Golay jerk estimate, seconds.
        window_secs: f64 = 0.3,
        /// A joint sample this far from its rolling median, as a share of the joint's range of
        /// motion in the episode, is a teleop glitch.
        glitch_fraction: f64 = 0.1,
        /// Width of the rolling median for glitches, seconds.
        glitch_window_secs: f64 = 0.2,
        /// Fail when spikes cover more than this fraction of the episode.
        spike_fail_fraction: f64 = 0.05,
    }
);

thresholds!(
    /// `[checks.gripper_never_actuated]`.
    GripperNeverActuated {
        /// Minimum travel, as a fraction of the channel's limit span (when limits are known).
        min_travel_fraction: f64 = 0.05,
        /// Minimum travel in the channel's own units (when no limits are known).
        min_travel: f64 = 0.005,
    }
);

thresholds!(
    /// `[checks.idle_segments]`.
    IdleSegments {
        /// Below this fraction of the episode's 95th-percentile speed counts as idle.
        speed_fraction: f64 = 0.05,
        /// Idle at the start or end longer than this warns, seconds.
        edge_warn_secs: f64 = 1.0,
        /// A pause in the middle longer than this warns, seconds.
        pause_warn_secs: f64 = 3.0,
        /// Fail when idle time exceeds this fraction of the episode.
        fail_fraction: f64 = 0.6,
    }
);

thresholds!(
    /// `[checks.missing_annotation]`.
    MissingAnnotation {
        /// Task / instruction texts that count as missing (compared case-insensitively, trimmed).
        placeholders: Vec<String> = ["", "todo", "tbd", "none", "null", "nan", "test", "n/a", "na", "task", "default", "placeholder", "xxx", "..."].iter().map(|s| (*s).to_owned()).collect(),
        /// Fail (not warn) when the task or instruction is missing.
        task_required: bool = false,
        /// Require a success label on every episode.
        require_success: bool = false,
    }
);

thresholds!(
    /// `[checks.metadata_mismatch]`.
    MetadataMismatch {
        /// Relative tolerance when comparing declared and actual min/max.
        range_tolerance: f64 = 1e-3,
        /// Relative tolerance when comparing declared and measured rates.
        fps_tolerance: f64 = 0.02,
    }
);

thresholds!(
    /// `[checks.reward_discount_inconsistent]`.
    RewardDiscountInconsistent {
        /// Smallest valid discount.
        discount_min: f64 = 0.0,
        /// Largest valid discount.
        discount_max: f64 = 1.0,
        /// Severity of a terminal step whose discount is not 0: `info`, `warn`, `fail` or `off`.
        terminal_discount: String = "warn".to_owned(),
    }
);

thresholds!(
    /// `[checks.content_flag_mismatch]`.
    ContentFlagMismatch {
        /// A stream declared absent (`has_image_1 = false`) may hold at most this many distinct
        /// frames or values (a placeholder).
        placeholder_max_distinct: usize = 1,
    }
);

thresholds!(
    /// `[checks.topic_rate]`: effective rate per stream vs `[rates]` or its median period.
    TopicRate {
        /// Warn when the effective rate deviates by more than this fraction.
        warn_fraction: f64 = 0.05,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.2,
        /// A step longer than this many expected periods is a gap.
        gap_periods: f64 = 1.5,
        /// Gaps listed with their times in a finding.
        max_listed_gaps: usize = 5,
    }
);

thresholds!(
    /// `[checks.frozen_timestamps]`.
    FrozenTimestamps {
        /// This many consecutive samples with one capture stamp (while receipt advances) fail.
        fail_run: usize = 3,
    }
);

thresholds!(
    /// `[checks.out_of_order_receipt]`.
    OutOfOrderReceipt {
        /// Fail when receipt times go backwards in more than this fraction of the samples.
        fail_fraction: f64 = 0.01,
    }
);

thresholds!(
    /// `[checks.stamp_latency]`: capture→receipt latency, judged on its p95.
    StampLatency {
        /// Warn above this p95, ms.
        warn_ms: f64 = 50.0,
        /// Fail above this p95, ms.
        fail_ms: f64 = 200.0,
        /// A median latency beyond this many seconds …
        clock_offset_secs: f64 = 1.0,
        /// … with a p5–p95 spread within this many ms is a clock offset, not latency …
        clock_spread_ms: f64 = 50.0,
        /// … and so is one whose spread is within this fraction of the offset (sim time drifting
        /// against wall time over a recording).
        clock_spread_fraction: f64 = 0.1,
    }
);

thresholds!(
    /// `[checks.action_normality]`: the score component for action outliers.
    ActionNormality {
        /// Values beyond this many dataset standard deviations from the dataset mean are outliers.
        sigma: f64 = 3.0,
    }
);

thresholds!(
    /// `[checks.undecodable_frames]`: requested camera frames that do not decode.
    UndecodableFrames {
        /// Warn above this fraction of the requested frames (0: any).
        warn_fraction: f64 = 0.0,
        /// Fail above this fraction (the pipeline guide: > 2% missing frames fails).
        fail_fraction: f64 = 0.02,
    }
);

thresholds!(
    /// `[checks.black_frames]`: dark and featureless frames.
    BlackFrames {
        /// A frame is black at or below this mean luma (0–255)...
        max_mean: f64 = 10.0,
        /// ... and at or below this spread (99th − 1st percentile of luma).
        max_spread: f64 = 12.0,
        /// Warn above this fraction of judged frames (0: any).
        warn_fraction: f64 = 0.0,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.1,
    }
);

thresholds!(
    /// `[checks.frozen_camera]`: identical consecutive frames.
    FrozenCamera {
        /// Neighbouring frames are identical when at most this fraction of their pixels differs
        /// by more than 2 grey levels.
        max_changed_fraction: f64 = 0.001,
        /// Warn for a run spanning at least this many frames.
        warn_frames: usize = 8,
        /// Fail for a run of at least this many seconds.
        fail_secs: f64 = 1.0,
        /// A still image counts only while the robot moves: its speed above this share of its
        /// 95th-percentile speed for at least half of the run (a still scene looks still).
        moving_speed_fraction: f64 = 0.2,
    }
);

thresholds!(
    /// `[checks.blurry_frames]`: variance of the Laplacian.
    BlurryFrames {
        /// A frame is blurry below this Laplacian variance (8-bit luma, at most 640 px wide).
        min_laplacian_variance: f64 = 25.0,
        /// Frames narrower than this (working pixels) are not judged.
        min_width_px: u32 = 128,
        /// Warn above this fraction of judged frames.
        warn_fraction: f64 = 0.2,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.5,
    }
);

thresholds!(
    /// `[checks.bad_exposure]`: luma histogram.
    BadExposure {
        /// Too dark below this mean luma.
        min_mean: f64 = 40.0,
        /// Too bright above this mean luma.
        max_mean: f64 = 215.0,
        /// Flat below this spread (99th − 1st percentile).
        min_spread: f64 = 40.0,
        /// Clipped when more than this fraction of pixels sits at 0–2 or at 253–255.
        max_clipped_fraction: f64 = 0.25,
        /// Warn above this fraction of judged frames.
        warn_fraction: f64 = 0.2,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.5,
    }
);

thresholds!(
    /// `[checks.camera_motion]`: global motion of fixed cameras.
    CameraMotion {
        /// A pair of frames moves when its global shift is at least this many working pixels...
        min_shift_px: f64 = 2.0,
        /// ... and at least this share of textured blocks agrees on it.
        min_agreement: f64 = 0.6,
        /// Warn above this fraction of measured pairs.
        warn_fraction: f64 = 0.3,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.6,
        /// Cameras whose name contains one of these ride on the robot: measured, not judged.
        moving_mounts: Vec<String> = ["wrist", "hand", "gripper", "eef", "eye_in_hand", "arm"].iter().map(|s| (*s).to_owned()).collect(),
    }
);

thresholds!(
    /// `[checks.depth_holes]`: invalid depth pixels.
    DepthHoles {
        /// Warn above this mean fraction of invalid pixels.
        warn_fraction: f64 = 0.1,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.3,
    }
);

/// The spec resolved for use: limits from the URDF merged in, channel references parsed, hashed.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The spec as written (after defaults).
    pub spec: Spec,
    /// Joint/column limits: from `[limits]`, then from the URDF for names not given there.
    pub limits: BTreeMap<String, (f64, f64)>,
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
        let mut limits: BTreeMap<String, (f64, f64)> = BTreeMap::new();
        let urdf = urdf_override
            .map(Path::to_path_buf)
            .or_else(|| spec.dataset.urdf.as_ref().map(|path| base_dir.join(path)));
        if let Some(urdf) = &urdf {
            limits.extend(joint_limits(urdf)?.position);
        }
        for (name, [low, high]) in &spec.limits {
            limits.insert(name.clone(), (*low, *high));
        }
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
            roles,
            hash,
            source,
        })
    }

    /// The built-in defaults.
    pub fn defaults() -> Self {
        let spec = Spec::default();
        let hash = hash_of(&spec, &BTreeMap::new());
        Self {
            spec,
            limits: BTreeMap::new(),
            roles: RoleOverrides::default(),
            hash,
            source: None,
        }
    }

    /// The limits for a column, looked up by `stream[i]`, then the column name, then the column
    /// name without a `.pos`/`_pos`/`.position` suffix (LeRobot writes `shoulder_pan.pos` for the
    /// URDF joint `shoulder_pan`).
    ///
    /// Checks ask this for every column of every episode, so the `stream[i]` key is found
    /// without formatting it (a `format!` per column was a tenth of some checks' cost).
    pub fn limit_for(&self, stream: &str, dim: usize, name: &str) -> Option<(f64, f64)> {
        limit_by_reference(&self.limits, stream, dim)
            .or_else(|| limit_by_joint_name(&self.limits, name))
    }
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

/// A joint's limits by column name, also without a `.pos`/`_pos`/`.position` suffix (LeRobot
/// writes `shoulder_pan.pos` for the URDF joint `shoulder_pan`).
pub fn limit_by_joint_name(
    limits: &BTreeMap<String, (f64, f64)>,
    name: &str,
) -> Option<(f64, f64)> {
    limits
        .get(name)
        .or_else(|| {
            [".pos", "_pos", ".position", "_position"]
                .iter()
                .find_map(|suffix| name.strip_suffix(suffix))
                .and_then(|base| limits.get(base))
        })
        .copied()
}

fn validate(spec: &Spec) -> Result<(), SpecError> {
    let invalid = |key: &str, value: String, reason: &str| SpecError::Invalid {
        key: key.to_owned(),
        value,
        reason: reason.to_owned(),
    };
    if crate::finding::Severity::parse(&spec.checks.fail_on).is_none() {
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
    if !terminal.eq_ignore_ascii_case("off") && crate::finding::Severity::parse(terminal).is_none()
    {
        return Err(invalid(
            "checks.reward_discount_inconsistent.terminal_discount",
            terminal.clone(),
            "must be \"info\", \"warn\", \"fail\" or \"off\"",
        ));
    }
    for (name, [low, high]) in &spec.limits {
        if low >= high || low.is_nan() || high.is_nan() {
            return Err(invalid(
                &format!("limits.{name}"),
                format!("[{low}, {high}]"),
                "the lower limit must be below the upper one",
            ));
        }
    }
    spec.score
        .weights
        .validate()
        .map_err(|reason| invalid("score.weights", String::new(), &reason))?;
    Ok(())
}

fn hash_of(spec: &Spec, limits: &BTreeMap<String, (f64, f64)>) -> String {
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
        let parsed = Spec::from_toml(SPEC_TEMPLATE, Path::new("template")).unwrap();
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

    #[test]
    fn limits_match_lerobot_suffixes_and_refs() {
        let spec = Spec::from_toml(
            "[limits]\nshoulder_pan = [-1.0, 1.0]\n\"observation.state[5]\" = [0.0, 100.0]\n",
            Path::new("x"),
        )
        .unwrap();
        let settings = Settings::resolve(spec, Path::new("."), None, None).unwrap();
        assert_eq!(
            settings.limit_for("observation.state", 0, "shoulder_pan.pos"),
            Some((-1.0, 1.0))
        );
        assert_eq!(
            settings.limit_for("observation.state", 5, "gripper.pos"),
            Some((0.0, 100.0))
        );
        assert_eq!(settings.limit_for("observation.state", 1, "elbow"), None);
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
