//! A single `.db3` file through `RosbagDataset::open` and every episode read.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = roboqc_fuzz::scratch().join("input.db3");
    if std::fs::write(&path, data).is_ok() {
        roboqc_fuzz::read_rosbag(&path);
    }
});
