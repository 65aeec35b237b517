//! Findings most episodes share, with one cause: a video folder left out of a copy, a flag an
//! exporter never sets, a channel nobody named. Listed once per episode they bury everything
//! else (97 "video missing" rows above 7 real warnings), so the report leads with one
//! dataset-level line for each and the per-episode rows show what is left.
//!
//! "One cause" is decided from the findings alone: the same check, severity, stream, hint,
//! measured value and frame range, and the same message once digit runs (episode numbers in
//! file names) are set aside. A finding whose value or range differs between episodes (a jerk
//! peak, a glitch at 4.1 s) is a per-episode finding and never grouped. Nothing is dropped:
//! the JSON keeps every finding and lists the groups beside them.

use std::collections::BTreeMap;

use roboqc_findings::{EpisodeReport, Finding, Severity};
use serde::Serialize;

/// A group is formed from this many episodes at least…
const MIN_EPISODES: usize = 3;

/// A finding most episodes of the run share, with one cause.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SharedFinding {
    /// Check code.
    pub code: String,
    /// Check name.
    pub check: String,
    /// Severity of every finding in the group.
    pub severity: Severity,
    /// The stream concerned, if one.
    pub stream: Option<String>,
    /// How many episodes have it.
    pub episodes: usize,
    /// Episodes checked in the run.
    pub of: usize,
    /// What the messages have in common (the episode-specific tail, such as a file name, cut).
    pub message: String,
    /// One episode's full message.
    pub example: String,
    /// What to do about it.
    pub hint: String,
    /// The ids of the episodes that have it, in dataset order.
    pub episode_ids: Vec<String>,
    /// What a finding must match to belong here.
    #[serde(skip)]
    key: String,
}

impl SharedFinding {
    /// Whether `finding` belongs to this group (the episode must be among `episode_ids`, too).
    pub fn matches(&self, finding: &Finding) -> bool {
        key(finding) == self.key
    }

    /// Whether the group is videos a copy left out or cannot be read, which `--no-media` sets
    /// aside.
    pub fn is_media(&self) -> bool {
        self.code == "I001" && (self.message.contains("video") || self.message.contains(".mp4"))
    }

    /// One line: `97 of 100 episodes: I001 unreadable_episode: …`.
    pub fn headline(&self) -> String {
        format!(
            "{} of {} episodes: {} {}: {}",
            self.episodes, self.of, self.code, self.check, self.message
        )
    }
}

/// The finding's cause as far as the report can tell.
fn key(finding: &Finding) -> String {
    let mut message = String::with_capacity(finding.message.len());
    let mut in_digits = false;
    for c in finding.message.chars() {
        if c.is_ascii_digit() {
            if !in_digits {
                message.push('#');
            }
            in_digits = true;
        } else {
            message.push(c);
            in_digits = false;
        }
    }
    format!(
        "{}\u{1f}{}\u{1f}{:?}\u{1f}{}\u{1f}{:?}\u{1f}{:?}\u{1f}{message}",
        finding.code,
        finding.severity.as_str(),
        finding.stream,
        finding.hint,
        finding.value.map(f64::to_bits),
        finding.range.map(|r| (r.start_frame, r.end_frame)),
    )
}

/// The groups of a run's findings: each shared by more than half the episodes (and at least
/// [`MIN_EPISODES`]), worst first, then by how many episodes.
pub fn shared_findings(episodes: &[EpisodeReport]) -> Vec<SharedFinding> {
    let mut groups: BTreeMap<String, (Vec<&str>, &Finding, Vec<&str>)> = BTreeMap::new();
    for episode in episodes {
        for finding in &episode.findings {
            let slot = groups
                .entry(key(finding))
                .or_insert_with(|| (Vec::new(), finding, Vec::new()));
            // An episode with the same finding twice counts once.
            if slot.0.last() != Some(&episode.id.as_str()) {
                slot.0.push(&episode.id);
                slot.2.push(&finding.message);
            }
        }
    }
    let mut shared: Vec<SharedFinding> = groups
        .into_iter()
        .filter(|(_, (ids, _, _))| ids.len() >= MIN_EPISODES && ids.len() * 2 > episodes.len())
        .map(|(key, (ids, first, messages))| SharedFinding {
            code: first.code.to_owned(),
            check: first.check.to_owned(),
            severity: first.severity,
            stream: first.stream.clone(),
            episodes: ids.len(),
            of: episodes.len(),
            message: common_message(&messages),
            example: first.message.clone(),
            hint: first.hint.clone(),
            episode_ids: ids.into_iter().map(str::to_owned).collect(),
            key,
        })
        .collect();
    shared.sort_by(|a, b| {
        b.severity
            .cmp(&a.severity)
            .then(b.episodes.cmp(&a.episodes))
            .then_with(|| a.code.cmp(&b.code))
            .then_with(|| a.stream.cmp(&b.stream))
    });
    shared
}

/// What the messages have in common: all of it when they are equal, else their common
/// beginning cut back to the last `: `, ` (` or `, ` (a file name, an episode number), else
/// the first message.
fn common_message(messages: &[&str]) -> String {
    let Some((first, rest)) = messages.split_first() else {
        return String::new();
    };
    let mut common = first.len();
    for message in rest {
        common = common.min(
            first
                .char_indices()
                .zip(message.chars())
                .find(|((_, a), b)| a != b)
                .map_or(first.len().min(message.len()), |((i, _), _)| i),
        );
    }
    if common == first.len() && rest.iter().all(|m| m.len() == first.len()) {
        return (*first).to_owned();
    }
    let prefix = first.get(..common).unwrap_or(first);
    let cut = [": ", " (", ", "]
        .iter()
        .filter_map(|separator| prefix.rfind(separator))
        .max();
    match cut {
        Some(end) if end >= 12 => prefix.get(..end).unwrap_or(prefix).to_owned(),
        _ => (*first).to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_common_message_cuts_the_episodes_file_name() {
        let messages = [
            "missing file: video for camera cam_high is missing: /d/videos/episode_000000.mp4",
            "missing file: video for camera cam_high is missing: /d/videos/episode_000013.mp4",
        ];
        assert_eq!(
            common_message(&messages),
            "missing file: video for camera cam_high is missing"
        );
        assert_eq!(common_message(&["same", "same"]), "same");
        assert_eq!(common_message(&["abc 1", "xyz 2"]), "abc 1");
    }
}
