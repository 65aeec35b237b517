//! The static description of a check: its stable code, name, family, documentation, and what it
//! judges.

use roboqc_model::ColumnKind;
use serde::Serialize;

/// The families checks are grouped in; the first letter of each code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    /// `I`: can the episode be read, does it match what it declares.
    Integrity,
    /// `T`: frame completeness, timestamps, synchronisation.
    Timing,
    /// `V`: sensor and action values.
    Values,
    /// `M`: demonstration quality (motion, gripper, pauses, duration).
    Motion,
    /// `A`: labels and instructions.
    Annotation,
    /// `P`: decoded pixels (blur, exposure, frozen or moving cameras, depth holes).
    Pixels,
}

impl Category {
    /// The snake-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Integrity => "integrity",
            Self::Timing => "timing",
            Self::Values => "values",
            Self::Motion => "motion",
            Self::Annotation => "annotation",
            Self::Pixels => "pixels",
        }
    }

    /// The first letter of the family's codes.
    pub const fn letter(self) -> char {
        match self {
            Self::Integrity => 'I',
            Self::Timing => 'T',
            Self::Values => 'V',
            Self::Motion => 'M',
            Self::Annotation => 'A',
            Self::Pixels => 'P',
        }
    }
}

/// What a check looks at at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scope {
    /// One episode at a time, as it is read.
    Episode,
    /// Every episode's summary, after the last one was read (a task's median duration).
    Dataset,
}

/// Static description of a check.
#[derive(Debug, Serialize)]
pub struct CheckInfo {
    /// Stable code, never reused: `T001`.
    pub code: &'static str,
    /// The defect it detects, snake case: `dropped_frames`.
    pub name: &'static str,
    /// Its family.
    pub category: Category,
    /// One line for `roboqc checks`.
    pub summary: &'static str,
    /// Full documentation (What it checks / Why it matters / Thresholds / How to fix), the same
    /// text as the check's rustdoc.
    pub doc: &'static str,
    /// The column kinds it judges: the runner hands it only columns of these kinds. Empty for
    /// checks that judge no numeric column (timing, pixels, labels).
    pub judges: &'static [ColumnKind],
    /// One episode at a time, or the whole dataset.
    pub scope: Scope,
}

impl CheckInfo {
    /// Whether the check judges columns of `kind`.
    pub fn judges(&self, kind: ColumnKind) -> bool {
        self.judges.contains(&kind)
    }
}
