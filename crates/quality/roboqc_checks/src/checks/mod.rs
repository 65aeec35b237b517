//! One file per check. Codes are stable and never reused; the first letter is the category.

mod camera_action_desync;
mod dropped_frames;
mod duplicate_frame_index;
mod episode_duration_out_of_range;
mod excessive_jerk;
mod gripper_never_actuated;
mod idle_segments;
mod irregular_timestamps;
mod metadata_mismatch;
mod missing_annotation;
mod missing_frame_index;
mod non_finite_values;
mod non_monotonic_timestamps;
mod saturated_signal;
mod unreadable_episode;
mod value_out_of_range;

pub use camera_action_desync::CameraActionDesync;
pub use dropped_frames::DroppedFrames;
pub use duplicate_frame_index::DuplicateFrameIndex;
pub use episode_duration_out_of_range::EpisodeDurationOutOfRange;
pub use excessive_jerk::ExcessiveJerk;
pub use gripper_never_actuated::GripperNeverActuated;
pub use idle_segments::IdleSegments;
pub use irregular_timestamps::IrregularTimestamps;
pub use metadata_mismatch::MetadataMismatch;
pub use missing_annotation::MissingAnnotation;
pub use missing_frame_index::MissingFrameIndex;
pub use non_finite_values::NonFiniteValues;
pub use non_monotonic_timestamps::NonMonotonicTimestamps;
pub use saturated_signal::SaturatedSignal;
pub use unreadable_episode::UnreadableEpisode;
pub use value_out_of_range::ValueOutOfRange;

// RLDS step semantics (I) and measured-time checks for ROS-style streams (T).
mod content_flag_mismatch;
mod episode_step_flags;
mod frozen_timestamps;
mod out_of_order_receipt;
mod reward_discount_inconsistent;
mod stamp_latency;
mod topic_rate;

pub use content_flag_mismatch::ContentFlagMismatch;
pub use episode_step_flags::EpisodeStepFlags;
pub use frozen_timestamps::FrozenTimestamps;
pub use out_of_order_receipt::OutOfOrderReceipt;
pub use reward_discount_inconsistent::RewardDiscountInconsistent;
pub use stamp_latency::StampLatency;
pub use topic_rate::TopicRate;

// Pixel checks (P): they judge the decoded sampled frames passed in `EpisodeContext::pixels`.
mod bad_exposure;
mod black_frames;
mod blurry_frames;
mod camera_motion;
mod depth_holes;
mod frozen_camera;
mod undecodable_frames;

pub use bad_exposure::BadExposure;
pub use black_frames::BlackFrames;
pub use blurry_frames::BlurryFrames;
pub use camera_motion::CameraMotion;
pub use depth_holes::DepthHoles;
pub use frozen_camera::FrozenCamera;
pub use undecodable_frames::UndecodableFrames;
