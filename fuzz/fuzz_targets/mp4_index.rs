//! The MP4 index: `roboqc_lerobot`'s box walk, then `re_mp4`'s sample tables, on the bytes of
//! a video (the same function `read_episode` calls for every camera, without the dataset around
//! it, so that it runs thousands of times a second rather than once).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = roboqc_lerobot::fuzzing::mp4_index(data);
});
