//! One TFRecord shard of `tf.train.Example` episodes, beside the clean fixture's
//! `dataset_info.json` and `features.json`, through `RldsDataset::open` and every episode read.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let root = roboqc_fuzz::scratch().join("rlds/1.0.0");
    if !root.exists() {
        std::fs::create_dir_all(&root).expect("create");
        for name in ["dataset_info.json", "features.json"] {
            let from = roboqc_fuzz::fixture("roboqc_rlds/tests/fixtures/clean/toy_rlds/1.0.0").join(name);
            std::fs::copy(from, root.join(name)).expect("copy");
        }
    }
    let shard = root.join("toy_rlds-train.tfrecord-00000-of-00001");
    if std::fs::write(&shard, data).is_ok() {
        roboqc_fuzz::read_rlds(&root);
    }
});
