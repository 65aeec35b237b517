//! The `.msg` parser and both wire decoders: the input is `definition NUL message bytes`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roboqc_rosbag::msg::{Wire, decode, parse};

fuzz_target!(|data: &[u8]| {
    let (text, bytes) = match data.iter().position(|&byte| byte == 0) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[][..]),
    };
    let Ok(text) = std::str::from_utf8(text) else {
        return;
    };
    if let Ok(set) = parse("fuzz/Root", text) {
        let _ = decode(&set, Wire::Cdr, bytes);
        let _ = decode(&set, Wire::Ros1, bytes);
    }
});
