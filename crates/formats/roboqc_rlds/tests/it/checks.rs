//! End to end: the checks on what this reader produces. The RLDS semantics checks find their
//! streams by the names the reader gives them, so these tests pin that contract down.

use std::collections::BTreeSet;
use std::path::PathBuf;

use roboqc_checks::{Runner, Selection, Settings, Severity};
use roboqc_model::ReadOptions;
use roboqc_rlds::RldsDataset;

/// `(entry id, code, stream)` of every finding at warn or above, over the whole dataset.
fn serious(root: &std::path::Path) -> BTreeSet<(String, &'static str, Option<String>)> {
    let dataset = RldsDataset::open(root, &ReadOptions::default()).unwrap();
    let runner = Runner::new(Settings::defaults(), Selection::new(&[], &[]).unwrap());
    let mut found = BTreeSet::new();
    for entry in dataset.entries() {
        let out = match dataset.read_episode(entry) {
            Ok(mut episode) => runner.check_episode(&mut episode).0,
            Err(error) => runner.unreadable(&error),
        };
        for finding in out.findings.iter().filter(|f| f.severity >= Severity::Warn) {
            found.insert((entry.id.clone(), finding.code, finding.stream.clone()));
        }
    }
    found
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

#[test]
fn clean_fixture_passes_every_check() {
    assert_eq!(serious(&fixture("clean")), BTreeSet::new());
}

#[test]
fn defects_fixture_findings_are_exactly_the_injected_defects() {
    let found = serious(&fixture("defects"));
    let s = |id: &str, code: &'static str, stream: Option<&str>| {
        (id.to_owned(), code, stream.map(str::to_owned))
    };
    let expected: BTreeSet<_> = [
        s("train_000001", "I003", Some("is_first")),
        s("train_000001", "I003", Some("is_last")),
        s("train_000001", "I003", Some("is_terminal")),
        // is_terminal on step 3, whose discount is 1.
        s("train_000001", "I004", Some("discount")),
        s("train_000002", "I004", Some("reward")),
        s("train_000002", "I004", Some("discount")),
        s("train_000003", "I005", Some("observation/image_1")),
        // Bad data CRC (decoded), damaged length field, truncated shard.
        s("train_000004", "I001", None),
        s("train_000005", "I001", None),
        s("train_000008", "I001", None),
    ]
    .into_iter()
    .collect();
    assert_eq!(found, expected);
}
