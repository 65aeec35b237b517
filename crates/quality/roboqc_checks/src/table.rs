//! The check table: every check, once, in report order.
//!
//! Adding a check is one new file under `checks/` and one line in the table, which
//! `checks/mod.rs` holds (so that the line also declares the check's module). From it come the
//! registry the runner uses ([`CHECKS`]), the `[checks]` section of `roboqc.toml`
//! ([`ChecksSpec`], one field per check), `roboqc spec init`'s template and `roboqc explain`'s
//! current thresholds. Codes and names are unique by construction: each line becomes a variant
//! of [`CheckCode`] and a field of [`ChecksSpec`], so a repeated code or name does not compile,
//! and a line whose code or name differs from the check's own declaration fails to compile too
//! (the `const` assertions below).

use roboqc_findings::{Category, CheckInfo};

use crate::check::Check;
pub use crate::checks::{CHECKS, CheckCode, ChecksSpec};
use crate::settings::{FieldDoc, section_lines};

/// One line of the table, as the rest of the crate sees it.
pub struct TableEntry {
    /// The check's code as a type.
    pub code: CheckCode,
    /// The check.
    pub check: &'static dyn Check,
    /// Its description.
    pub info: &'static CheckInfo,
    /// Its settings' fields, with their docs.
    pub fields: &'static [FieldDoc],
    /// Its `[checks.<name>]` lines (docs as comments) with the values in a spec.
    pub section: fn(&ChecksSpec) -> Vec<String>,
    /// Its settings' values in a spec, `(key, TOML value)`.
    pub values: fn(&ChecksSpec) -> Vec<(&'static str, String)>,
}

impl std::fmt::Debug for TableEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TableEntry")
            .field("code", &self.code)
            .finish_non_exhaustive()
    }
}

/// Byte equality of two strings in a `const` context.
pub(crate) const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Whether a code starts with its family's letter.
pub(crate) const fn in_family(code: &str, category: Category) -> bool {
    let bytes = code.as_bytes();
    !bytes.is_empty() && bytes[0] == category.letter() as u8
}

/// Declares the check table: one line `CODE name: Type` per check, in report order. Invoked once,
/// in `checks/mod.rs`, where each line also declares the module `checks/<name>.rs`.
macro_rules! check_table {
    ($($code:ident $name:ident : $check:ident),* $(,)?) => {
        $(
            mod $name;
            pub use self::$name::$check;
        )*

        /// Every check's code, as a type: a code listed twice in the table does not compile.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum CheckCode {
            $(
                #[doc = concat!("`", stringify!($code), "`: `", stringify!($name), "`.")]
                $code,
            )*
        }

        /// `[checks]`: the selection, the exit-code gate and one section of settings per check.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct ChecksSpec {
            /// Codes, code prefixes or names to run (`ALL`, `T`, `T001`, `dropped_frames`).
            pub select: Vec<String>,
            /// Codes, prefixes or names not to run.
            pub ignore: Vec<String>,
            /// Lowest severity that makes `roboqc check` exit 1: `info`, `warn` or `fail`.
            pub fail_on: String,
            /// `[checks.action_normality]`: the action-normality score component (not a check).
            pub action_normality: $crate::dataset::ActionNormalitySettings,
            $(
                #[doc = concat!("`[checks.", stringify!($name), "]`: ", stringify!($code), "'s settings.")]
                pub $name: <$check as $crate::check::CheckDef>::Settings,
            )*
        }

        impl Default for ChecksSpec {
            fn default() -> Self {
                Self {
                    select: vec!["ALL".to_owned()],
                    ignore: Vec::new(),
                    fail_on: "fail".to_owned(),
                    action_normality: $crate::dataset::ActionNormalitySettings::default(),
                    $($name: Default::default(),)*
                }
            }
        }

        /// Every check, in report order.
        pub static CHECKS: &[$crate::table::TableEntry] = &[
            $(
                $crate::table::TableEntry {
                    code: CheckCode::$code,
                    check: &$check,
                    info: &<$check as $crate::check::CheckDef>::INFO,
                    fields: <<$check as $crate::check::CheckDef>::Settings as $crate::settings::CheckSettings>::FIELDS,
                    section: |spec| $crate::settings::section_lines(&spec.$name),
                    values: |spec| $crate::settings::current_values(&spec.$name),
                },
            )*
        ];

        $(
            const _: () = {
                let info = &<$check as $crate::check::CheckDef>::INFO;
                assert!($crate::table::same(info.code, stringify!($code)), "the table's code differs from the check's");
                assert!($crate::table::same(info.name, stringify!($name)), "the table's name differs from the check's");
                assert!($crate::table::in_family(info.code, info.category), "a code starts with its family's letter");
            };
        )*
    };
}
pub(crate) use check_table;

/// The table line of a check by code or name (case-insensitive).
pub fn entry(key: &str) -> Option<&'static TableEntry> {
    CHECKS.iter().find(|entry| {
        entry.info.code.eq_ignore_ascii_case(key) || entry.info.name.eq_ignore_ascii_case(key)
    })
}

/// The `[checks]` part of `roboqc spec init`'s template, from the table: the selection keys,
/// then one section per check with settings, each value the default.
pub fn checks_template() -> String {
    let defaults = ChecksSpec::default();
    let mut text = String::from(
        "[checks]\n\
         select = [\"ALL\"]        # codes, prefixes or names: \"T\", \"T001\", \"dropped_frames\"\n\
         ignore = []\n\
         fail_on = \"fail\"        # lowest severity that makes `roboqc check` exit 1: info | warn | fail\n",
    );
    let mut section = |title: String, lines: Vec<String>| {
        if lines.is_empty() {
            return;
        }
        text.push('\n');
        text.push_str(&title);
        text.push('\n');
        for line in lines {
            text.push_str(&line);
            text.push('\n');
        }
    };
    section(
        "[checks.action_normality]           # score component: actions within the dataset's spread"
            .to_owned(),
        section_lines(&defaults.action_normality),
    );
    for entry in CHECKS {
        section(
            format!(
                "[checks.{}]   # {}: {}",
                entry.info.name, entry.info.code, entry.info.summary
            ),
            (entry.section)(&defaults),
        );
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_check_is_listed_once_and_documented() {
        let mut codes: Vec<&str> = CHECKS.iter().map(|e| e.info.code).collect();
        codes.sort_unstable();
        codes.dedup();
        assert_eq!(codes.len(), CHECKS.len());
        for entry in CHECKS {
            assert!(
                entry.info.doc.contains("**How to fix.**"),
                "{} lacks a How to fix section",
                entry.info.code
            );
            assert!(
                std::ptr::eq(entry.check.info(), entry.info)
                    || entry.check.info().code == entry.info.code,
                "{}",
                entry.info.code
            );
            // Every setting is documented, so the template and `explain` can say what it does.
            for field in entry.fields {
                assert!(
                    !field.doc.trim().is_empty(),
                    "{}.{} has no doc",
                    entry.info.name,
                    field.name
                );
            }
        }
    }

    #[test]
    fn the_template_parses_back_to_the_defaults() {
        let parsed: ChecksSpec = toml::from_str::<toml::Table>(&checks_template())
            .ok()
            .and_then(|table| table.get("checks").cloned())
            .and_then(|checks| checks.try_into().ok())
            .unwrap_or_else(|| panic!("the generated template does not parse"));
        assert_eq!(parsed, ChecksSpec::default());
        for entry in CHECKS {
            if !entry.fields.is_empty() {
                assert!(
                    checks_template().contains(&format!("[checks.{}]", entry.info.name)),
                    "{}",
                    entry.info.name
                );
            }
        }
    }
}
