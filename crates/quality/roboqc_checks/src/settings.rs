//! A check's settings: the `[checks.<name>]` section of `roboqc.toml`, declared next to the
//! check with `check_settings!`, defaults included.
//!
//! The macro records each field's doc comment beside the struct, so that `roboqc spec init`'s
//! template and `roboqc explain` print the same words as the API docs, and the template's
//! values are the defaults themselves (serialised), never a copy that could drift.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// One setting's name and documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldDoc {
    /// The TOML key.
    pub name: &'static str,
    /// Its doc comment, one line per doc line.
    pub doc: &'static str,
}

/// What every check's settings type provides.
pub trait CheckSettings:
    Default + Clone + PartialEq + std::fmt::Debug + Serialize + DeserializeOwned + Send + Sync
{
    /// The fields, in declaration order, with their docs.
    const FIELDS: &'static [FieldDoc];
}

/// The settings of a check that has none.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoSettings {}

impl CheckSettings for NoSettings {
    const FIELDS: &'static [FieldDoc] = &[];
}

/// Declares a check's settings: a struct with serde defaults that are also its `Default`, and
/// unknown keys rejected (a typo never silently does nothing).
macro_rules! check_settings {
    (
        $(#[doc = $doc:expr])*
        $vis:vis struct $name:ident {
            $($(#[doc = $fdoc:expr])* $field:ident : $ty:ty = $default:expr),* $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(default, deny_unknown_fields)]
        $vis struct $name {
            $($(#[doc = $fdoc])* pub $field: $ty),*
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $($field: $default),* }
            }
        }

        impl $crate::settings::CheckSettings for $name {
            const FIELDS: &'static [$crate::settings::FieldDoc] = &[
                $($crate::settings::FieldDoc {
                    name: stringify!($field),
                    doc: concat!($($fdoc, "\n"),*),
                }),*
            ];
        }
    };
}
pub(crate) use check_settings;

/// The lines of a `[checks.<name>]` section: each field's doc as a comment, then `key = value`
/// for `values` (a field whose value is unset is shown commented out, as `# key = unset`).
pub fn section_lines<S: CheckSettings>(values: &S) -> Vec<String> {
    let table = toml::Table::try_from(values).unwrap_or_default();
    let mut lines = Vec::new();
    for field in S::FIELDS {
        for line in field.doc.lines() {
            let line = line.trim();
            if !line.is_empty() {
                lines.push(format!("# {line}"));
            }
        }
        match table.get(field.name) {
            Some(value) => lines.push(format!("{} = {value}", field.name)),
            None => lines.push(format!("# {} = (unset)", field.name)),
        }
    }
    lines
}

/// `key = value` for each field of `values`, for `roboqc explain`.
pub fn current_values<S: CheckSettings>(values: &S) -> Vec<(&'static str, String)> {
    let table = toml::Table::try_from(values).unwrap_or_default();
    S::FIELDS
        .iter()
        .map(|field| {
            let value = table
                .get(field.name)
                .map_or_else(|| "(unset)".to_owned(), ToString::to_string);
            (field.name, value)
        })
        .collect()
}
