//! The checks, one file each, and the check table that lists them (`crate::table` says what
//! the table derives). Codes are stable and never reused; the first letter is the family.

use serde::{Deserialize, Serialize};

crate::table::check_table! {
    I001 unreadable_episode: UnreadableEpisode,
    I002 metadata_mismatch: MetadataMismatch,
    I003 episode_step_flags: EpisodeStepFlags,
    I004 reward_discount_inconsistent: RewardDiscountInconsistent,
    I005 content_flag_mismatch: ContentFlagMismatch,
    T001 dropped_frames: DroppedFrames,
    T002 duplicate_frame_index: DuplicateFrameIndex,
    T003 missing_frame_index: MissingFrameIndex,
    T004 non_monotonic_timestamps: NonMonotonicTimestamps,
    T005 irregular_timestamps: IrregularTimestamps,
    T006 camera_action_desync: CameraActionDesync,
    T007 topic_rate: TopicRate,
    T008 frozen_timestamps: FrozenTimestamps,
    T009 out_of_order_receipt: OutOfOrderReceipt,
    T010 stamp_latency: StampLatency,
    V001 non_finite_values: NonFiniteValues,
    V002 value_out_of_range: ValueOutOfRange,
    V003 saturated_signal: SaturatedSignal,
    M001 excessive_jerk: ExcessiveJerk,
    M002 gripper_never_actuated: GripperNeverActuated,
    M003 idle_segments: IdleSegments,
    M004 episode_duration_out_of_range: EpisodeDurationOutOfRange,
    A001 missing_annotation: MissingAnnotation,
    P001 undecodable_frames: UndecodableFrames,
    P002 black_frames: BlackFrames,
    P003 frozen_camera: FrozenCamera,
    P004 blurry_frames: BlurryFrames,
    P005 bad_exposure: BadExposure,
    P006 camera_motion: CameraMotion,
    P007 depth_holes: DepthHoles,
}
