//! Which frames to decode: bursts of consecutive frames spread over the episode.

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
    /// the stream; otherwise `budget` frames as bursts of [`BURST_LEN`] spread evenly from the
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
    fn runs_split_on_gaps() {
        assert_eq!(runs(&[0, 1, 2, 5, 6, 9]), vec![(0, 2), (5, 6), (9, 9)]);
        assert!(runs(&[]).is_empty());
    }
}
