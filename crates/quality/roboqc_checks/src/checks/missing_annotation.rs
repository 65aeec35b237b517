use crate::check::{Check, EpisodeContext, declare_check};
use crate::settings::check_settings;
use roboqc_findings::score::Component;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** That the episode's task and language instruction are present and are
    /// not placeholders (`""`, `TODO`, `none`, `null`, `test`, … — the list is
    /// `[checks.missing_annotation] placeholders`), and, when `require_success = true`, that it
    /// has a success label. It also turns the success label into the score's success component.
    ///
    /// **Why it matters.** A language-conditioned policy trained on "TODO" learns nothing from
    /// the instruction; a release without success labels cannot be filtered.
    ///
    /// **Thresholds.** Missing or placeholder task/instruction warns (fails with
    /// `task_required = true`); a missing success label fails when `require_success = true`.
    ///
    /// **How to fix.** Fill in the task text (LeRobot: `meta/tasks.jsonl` and the episode's
    /// `tasks`; robomimic: the demo's `ep_meta` `lang`) and the success label in the review tool.
    pub struct MissingAnnotation {
        code: "A001",
        name: "missing_annotation",
        category: Annotation,
        summary: "empty or placeholder task / instruction, missing success label",
        judges: [],
        scope: Episode,
        settings: MissingAnnotationSettings,
    }
}

check_settings! {
    /// `[checks.missing_annotation]`.
    pub struct MissingAnnotationSettings {
        /// Task / instruction texts that count as missing (compared case-insensitively, trimmed).
        placeholders: Vec<String> = ["", "todo", "tbd", "none", "null", "nan", "test", "n/a", "na", "task", "default", "placeholder", "xxx", "..."].iter().map(|s| (*s).to_owned()).collect(),
        /// Fail (not warn) when the task or instruction is missing.
        task_required: bool = false,
        /// Require a success label on every episode.
        require_success: bool = false,
    }
}

impl Check for MissingAnnotation {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.missing_annotation;
        let meta = &cx.episode.meta;
        let is_placeholder = |text: &str| {
            let text = text.trim().to_ascii_lowercase();
            thresholds
                .placeholders
                .iter()
                .any(|p| p.trim().eq_ignore_ascii_case(&text))
        };
        let severity = if thresholds.task_required {
            Severity::Fail
        } else {
            Severity::Warn
        };
        let hint = "fill in the task text (LeRobot meta/tasks.jsonl and the episode's tasks; robomimic ep_meta lang) before release";
        match (&meta.task, &meta.language_instruction) {
            (None, None) => out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    "the episode has no task and no language instruction",
                )
                .hint(hint),
            ),
            (task, instruction) => {
                for (field, value) in [("task", task), ("language instruction", instruction)] {
                    if let Some(value) = value
                        && is_placeholder(value)
                    {
                        out.push(
                            Finding::new(
                                &Self::INFO,
                                severity,
                                format!("the {field} is a placeholder: {value:?}"),
                            )
                            .hint(hint),
                        );
                    }
                }
            }
        }
        if let Some(success) = meta.success {
            out.component(Component::Success, if success { 1.0 } else { 0.0 });
        } else {
            out.unavailable(Component::Success, "no success label");
            if thresholds.require_success {
                out.push(
                    Finding::new(&Self::INFO, Severity::Fail, "the episode has no success label, and the spec requires one")
                        .hint("label success during collection or review (LeRobot: a `success` key in meta/episodes.jsonl; robomimic: a `success` attribute on the demo)"),
                );
            }
        }
    }
}
