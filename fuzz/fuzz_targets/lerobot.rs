//! LeRobot parquet and meta: the first byte picks which file of the v2.1 fixture the rest
//! replaces (an episode's parquet, `info.json`, `episodes.jsonl`, `episodes_stats.jsonl`,
//! `tasks.jsonl`, or the v3.0 fixture's data or episodes parquet); then the dataset is opened and
//! every episode read.
#![no_main]

use libfuzzer_sys::fuzz_target;

const TARGETS: [(&str, &str); 7] = [
    ("v21", "data/chunk-000/episode_000000.parquet"),
    ("v21", "meta/info.json"),
    ("v21", "meta/episodes.jsonl"),
    ("v21", "meta/episodes_stats.jsonl"),
    ("v21", "meta/tasks.jsonl"),
    ("v30", "data/chunk-000/file-000.parquet"),
    ("v30", "meta/episodes/chunk-000/file-000.parquet"),
];

fuzz_target!(|data: &[u8]| {
    let Some((&selector, bytes)) = data.split_first() else {
        return;
    };
    let (fixture, file) = TARGETS[usize::from(selector) % TARGETS.len()];
    let root = roboqc_fuzz::copied(&format!("roboqc_lerobot/tests/fixtures/{fixture}"), fixture);
    let path = root.join(file);
    let original = std::fs::read(&path).expect("fixture file");
    if std::fs::write(&path, bytes).is_ok() {
        roboqc_fuzz::read_lerobot(&root);
    }
    std::fs::write(&path, original).expect("restore");
});
