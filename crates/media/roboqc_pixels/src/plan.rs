//! Which frames to decode: bursts of consecutive frames spread over the episode, re-aligned to
//! keyframes when the video's keyframes are too far apart for the exact bursts to be cheap.

use std::collections::BTreeSet;

/// Consecutive frames per burst: enough for a frozen run (3 identical differences) and for a
/// motion estimate, few enough to spread a small budget over the episode.
pub const BURST_LEN: usize = 4;

/// The frames of one camera to decode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FramePlan {
    /// Frame indices, sorted and unique.
    pub frames: Vec<usize>,
    /// Frames to also render in colour for the thumbnail (first, middle, last).
    pub thumbnails: Vec<usize>,
    /// Whether every frame is in `frames`.
    pub every_frame: bool,
}

impl FramePlan {
    /// A plan for a stream of `count` frames: every frame when `all` is set or the budget covers
    /// the stream; otherwise `budget` frames as bursts of 4 (`BURST_LEN`) spread evenly from the
    /// first frame to the last, always including the first, middle and last frames.
    pub fn new(count: usize, budget: usize, all: bool) -> Self {
        let thumbnails: Vec<usize> = if count == 0 {
            Vec::new()
        } else {
            let set: BTreeSet<usize> = [0, count / 2, count - 1].into_iter().collect();
            set.into_iter().collect()
        };
        if all || budget >= count {
            return Self {
                frames: (0..count).collect(),
                thumbnails,
                every_frame: true,
            };
        }
        let mut frames: BTreeSet<usize> = thumbnails.iter().copied().collect();
        let bursts = (budget / BURST_LEN).max(2);
        let span = count.saturating_sub(BURST_LEN);
        for burst in 0..bursts {
            let start = span * burst / (bursts - 1).max(1);
            frames.extend(start..(start + BURST_LEN).min(count));
        }
        Self {
            frames: frames.into_iter().collect(),
            thumbnails,
            every_frame: false,
        }
    }

    /// The runs of consecutive frames in the plan, as `(first, last)` inclusive.
    pub fn runs(&self) -> Vec<(usize, usize)> {
        runs(&self.frames)
    }
}

/// Decoding a plan may cost at most this many times its frame count (frames through the decoder,
/// pre-roll included) before the bursts are moved to keyframes ([`FramePlan::keyframe_aligned`]).
#[cfg_attr(
    not(any(feature = "video", test)),
    expect(dead_code, reason = "only video decoding moves plans onto keyframes")
)]
pub const MAX_DECODE_FACTOR: usize = 4;

impl FramePlan {
    /// Frames through the decoder to decode this plan, given the stream's keyframes (sorted
    /// frame indices): per run, the cheaper of going straight on from the previous run and seeking
    /// to the last keyframe at or before its first frame.
    pub fn decode_cost(&self, keyframes: &[usize]) -> usize {
        let mut cost = 0;
        let mut position: Option<usize> = None; // the last frame decoded
        for (start, end) in self.runs() {
            let keyframe = keyframes
                .get(keyframes.partition_point(|&k| k <= start).wrapping_sub(1))
                .copied()
                .unwrap_or(0);
            let seek = start - keyframe;
            let straight = position.map_or(usize::MAX, |p| start.saturating_sub(p + 1));
            cost += seek.min(straight) + (end - start + 1);
            position = Some(end);
        }
        cost
    }

    /// The same budget as bursts that start on keyframes (`keyframes`: the stream's keyframes as
    /// sorted frame indices), so that no burst needs pre-roll: `budget / BURST_LEN` bursts (at
    /// least 2) on keyframes spread evenly from the first keyframe to the last, one of them the
    /// keyframe nearest the middle; with fewer keyframes than bursts, each keyframe starts a
    /// longer run (the bursts shared out between them). Thumbnails: the first frame of the first
    /// burst, the keyframe nearest the middle, the last frame of the last burst. `None` when
    /// there is no keyframe below `count`.
    pub fn keyframe_aligned(count: usize, budget: usize, keyframes: &[usize]) -> Option<Self> {
        let keys: Vec<usize> = keyframes.iter().copied().filter(|&k| k < count).collect();
        let (&first, &last) = (keys.first()?, keys.last()?);
        let bursts = (budget / BURST_LEN).max(2);
        let middle_key = keys
            .iter()
            .copied()
            .min_by_key(|&k| k.abs_diff(count / 2))
            .unwrap_or(first);
        // (keyframe, bursts starting there)
        let starts: Vec<(usize, usize)> = if keys.len() >= bursts {
            let mut chosen: BTreeSet<usize> = (0..bursts)
                .filter_map(|b| keys.get(b * (keys.len() - 1) / (bursts - 1)).copied())
                .collect();
            if !chosen.contains(&middle_key)
                && let Some(nearest) = chosen
                    .iter()
                    .copied()
                    .filter(|&k| k != first && k != last)
                    .min_by_key(|&k| k.abs_diff(middle_key))
            {
                chosen.remove(&nearest);
                chosen.insert(middle_key);
            }
            chosen.into_iter().map(|k| (k, 1)).collect()
        } else {
            keys.iter()
                .enumerate()
                .map(|(i, &k)| {
                    (
                        k,
                        bursts / keys.len() + usize::from(i < bursts % keys.len()),
                    )
                })
                .collect()
        };
        let mut frames: BTreeSet<usize> = BTreeSet::new();
        for &(key, share) in &starts {
            frames.extend(key..(key + share * BURST_LEN).min(count));
        }
        let last_frame = frames.last().copied().unwrap_or(last);
        let thumbnails: BTreeSet<usize> = [first, middle_key, last_frame].into_iter().collect();
        Some(Self {
            frames: frames.into_iter().collect(),
            thumbnails: thumbnails.into_iter().collect(),
            every_frame: false,
        })
    }
}

/// Runs of consecutive values in a sorted list, as `(first, last)` inclusive.
pub(crate) fn runs(sorted: &[usize]) -> Vec<(usize, usize)> {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &index in sorted {
        match runs.last_mut() {
            Some((_, last)) if *last + 1 == index => *last = index,
            _ => runs.push((index, index)),
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bursts_cover_both_ends_and_the_middle() {
        let plan = FramePlan::new(900, 32, false);
        assert!(!plan.every_frame);
        assert_eq!(plan.thumbnails, vec![0, 450, 899]);
        for frame in [0, 1, 2, 3, 450, 896, 899] {
            assert!(plan.frames.contains(&frame), "{frame}");
        }
        assert!(plan.frames.len() <= 32 + 1, "{}", plan.frames.len());
        assert!(plan.runs().iter().all(|(a, b)| b >= a));
        assert_eq!(plan.runs().first(), Some(&(0, 3)));
    }

    #[test]
    fn small_streams_and_all_frames_take_everything() {
        assert_eq!(FramePlan::new(10, 32, false).frames.len(), 10);
        assert!(FramePlan::new(10, 32, false).every_frame);
        assert_eq!(FramePlan::new(500, 8, true).frames.len(), 500);
        assert!(FramePlan::new(0, 8, false).frames.is_empty());
        assert_eq!(FramePlan::new(1, 8, false).thumbnails, vec![0]);
    }

    #[test]
    fn long_gops_move_the_bursts_to_keyframes() {
        let plan = FramePlan::new(900, 32, false);
        // LeRobot's AV1: a keyframe every 2 frames, the exact plan is cheap.
        let every_other: Vec<usize> = (0..900).step_by(2).collect();
        assert!(plan.decode_cost(&every_other) <= plan.frames.len() + plan.runs().len());
        // A 250-frame GOP: the exact plan costs most of the video, the aligned one its budget.
        let long = [0, 250, 500, 750];
        assert!(plan.decode_cost(&long) > MAX_DECODE_FACTOR * plan.frames.len());
        let aligned = FramePlan::keyframe_aligned(900, 32, &long).unwrap();
        assert_eq!(aligned.frames.len(), 32);
        assert_eq!(aligned.decode_cost(&long), 32);
        assert_eq!(
            aligned.runs(),
            vec![(0, 7), (250, 257), (500, 507), (750, 757)]
        );
        assert_eq!(aligned.thumbnails, vec![0, 500, 757]);
        // Many keyframes: 8 bursts of 4, each on a keyframe, the middle one among them.
        let gop60: Vec<usize> = (0..900).step_by(60).collect();
        let aligned = FramePlan::keyframe_aligned(900, 32, &gop60).unwrap();
        assert_eq!(aligned.frames.len(), 32);
        assert!(
            aligned
                .runs()
                .iter()
                .all(|&(a, b)| a % 60 == 0 && b == a + 3)
        );
        assert_eq!(aligned.runs().first(), Some(&(0, 3)));
        assert_eq!(aligned.runs().last(), Some(&(840, 843)));
        assert!(aligned.frames.contains(&420) || aligned.frames.contains(&480));
        assert_eq!(aligned.thumbnails.len(), 3);
        assert!(FramePlan::keyframe_aligned(900, 32, &[]).is_none());
        let one = FramePlan::keyframe_aligned(900, 32, &[0]).unwrap();
        assert_eq!(one.frames, (0..32).collect::<Vec<_>>());
        assert_eq!(one.thumbnails, vec![0, 31]);
    }

    #[test]
    fn runs_split_on_gaps() {
        assert_eq!(runs(&[0, 1, 2, 5, 6, 9]), vec![(0, 2), (5, 6), (9, 9)]);
        assert!(runs(&[]).is_empty());
    }
}
