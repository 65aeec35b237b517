use roboqc_model::{EpisodeReadError, ReadIssue};

use crate::check::{Check, EpisodeContext, declare_check};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Whether the episode could be read: a corrupt or truncated file, a
    /// missing video, a declared stream that is absent, a column of the wrong type, an episode
    /// with no samples. Each problem is one finding for that episode; the run goes on.
    ///
    /// **Why it matters.** The pipeline guide puts file corruption at 0.1–0.5% of episodes in
    /// large datasets; a loader that meets one mid-training crashes the run or silently skips it.
    ///
    /// **Thresholds.** Every problem fails.
    ///
    /// **How to fix.** Re-copy the file from the recording machine (check its checksum), or
    /// re-record; the finding names the file and stream.
    pub struct UnreadableEpisode {
        code: "I001",
        name: "unreadable_episode",
        category: Integrity,
        summary: "corrupt/truncated file, missing video or stream, wrong dtype, empty episode",
        judges: [],
        scope: Episode,
        settings: crate::settings::NoSettings,
    }
}

impl Check for UnreadableEpisode {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        for issue in &cx.episode.read_issues {
            out.push(Self::from_issue(issue));
        }
    }
}

impl UnreadableEpisode {
    /// The finding for a problem met while reading.
    pub fn from_issue(issue: &ReadIssue) -> Finding {
        let mut finding = Finding::new(
            &Self::INFO,
            Severity::Fail,
            format!(
                "{}: {}",
                issue.kind.as_str().replace('_', " "),
                issue.message
            ),
        )
        .hint(issue.hint.clone());
        finding.stream.clone_from(&issue.stream);
        finding
    }

    /// The finding for an episode that could not be read at all.
    pub fn from_error(error: &EpisodeReadError) -> Finding {
        let mut finding = Finding::new(
            &Self::INFO,
            Severity::Fail,
            format!("cannot read the episode: {error}"),
        )
        .hint(error.hint.clone());
        finding.stream.clone_from(&error.stream);
        finding
    }
}
