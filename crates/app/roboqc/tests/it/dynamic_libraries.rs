//! The binary does not link `FFmpeg`: `roboqc_pixels` loads it at the first decoded video, so
//! that starting `roboqc` (every `check`, `--help`) does not pay the dynamic loader for the
//! ~135 libraries `FFmpeg` pulls in. Read from the ELF dynamic section itself (program headers →
//! `PT_DYNAMIC` → `DT_NEEDED` names in `DT_STRTAB`), a few kilobytes of the file: no `readelf`
//! or `ldd` needed.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

const PT_LOAD: u32 = 1;
const PT_DYNAMIC: u32 = 2;
const DT_NULL: u64 = 0;
const DT_NEEDED: u64 = 1;
const DT_STRTAB: u64 = 5;

fn read_at(file: &mut File, offset: u64, len: usize) -> Vec<u8> {
    let mut bytes = vec![0; len];
    file.seek(SeekFrom::Start(offset)).unwrap();
    file.read_exact(&mut bytes).unwrap();
    bytes
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    u16::from_le_bytes(bytes[at..at + 2].try_into().unwrap())
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
}

fn u64_at(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap())
}

/// The `DT_NEEDED` entries of a 64-bit little-endian ELF executable.
fn needed_libraries(path: &Path) -> Vec<String> {
    let mut file = File::open(path).unwrap();
    let header = read_at(&mut file, 0, 64);
    assert_eq!(
        &header[..4],
        b"\x7fELF",
        "{} is not an ELF file",
        path.display()
    );
    assert_eq!(
        (header[4], header[5]),
        (2, 1),
        "not a 64-bit little-endian ELF"
    );
    let (ph_offset, ph_size, ph_count) = (
        u64_at(&header, 0x20),
        usize::from(u16_at(&header, 0x36)),
        usize::from(u16_at(&header, 0x38)),
    );
    let headers = read_at(&mut file, ph_offset, ph_size * ph_count);
    // (type, file offset, virtual address, file size) of each segment.
    let segments: Vec<(u32, u64, u64, u64)> = headers
        .chunks(ph_size)
        .map(|h| (u32_at(h, 0), u64_at(h, 8), u64_at(h, 16), u64_at(h, 32)))
        .collect();
    let &(_, dyn_offset, _, dyn_size) = segments
        .iter()
        .find(|s| s.0 == PT_DYNAMIC)
        .expect("a dynamically linked binary has a PT_DYNAMIC segment");
    let dynamic = read_at(&mut file, dyn_offset, usize::try_from(dyn_size).unwrap());
    let entries: Vec<(u64, u64)> = dynamic
        .chunks_exact(16)
        .map(|e| (u64_at(e, 0), u64_at(e, 8)))
        .take_while(|&(tag, _)| tag != DT_NULL)
        .collect();
    let strtab_address = entries.iter().find(|e| e.0 == DT_STRTAB).unwrap().1;
    // DT_STRTAB is a virtual address: map it to the file through its PT_LOAD segment.
    let &(_, load_offset, load_address, _) = segments
        .iter()
        .find(|&&(kind, _, address, size)| {
            kind == PT_LOAD && (address..address + size).contains(&strtab_address)
        })
        .unwrap();
    let strtab = strtab_address - load_address + load_offset;
    entries
        .iter()
        .filter(|e| e.0 == DT_NEEDED)
        .map(|&(_, name_offset)| {
            let bytes = read_at(&mut file, strtab + name_offset, 256);
            let end = bytes.iter().position(|&b| b == 0).unwrap();
            String::from_utf8(bytes[..end].to_vec()).unwrap()
        })
        .collect()
}

#[test]
fn the_binary_does_not_link_ffmpeg() {
    let needed = needed_libraries(Path::new(env!("CARGO_BIN_EXE_roboqc")));
    // The parse found the C library: a broken parse cannot pass by finding nothing.
    assert!(
        needed.iter().any(|name| name.starts_with("libc.so")),
        "{needed:?}"
    );
    let ffmpeg: Vec<&String> = needed
        .iter()
        .filter(|name| {
            ["libavcodec", "libavformat", "libavutil", "libswscale"]
                .iter()
                .any(|lib| name.starts_with(lib))
        })
        .collect();
    assert!(
        ffmpeg.is_empty(),
        "roboqc links {ffmpeg:?}: something calls an FFmpeg function directly instead of through roboqc_pixels' run-time loader (src/video/ffmpeg_runtime.rs)"
    );
}

/// When the build found Debian's static `libhdf5.a` (`roboqc_hdf5/build.rs`), the binary does
/// not need the shared libhdf5, whose dependencies (libcurl, `GnuTLS`, Kerberos, …) cost every
/// start ~6 ms in the dynamic loader. A cargo change in the order of link search paths would
/// silently bring the shared library back; this says so.
#[cfg(feature = "hdf5")]
#[test]
fn the_binary_links_hdf5_statically_when_the_archive_is_there() {
    let needed = needed_libraries(Path::new(env!("CARGO_BIN_EXE_roboqc")));
    let shared_hdf5: Vec<&String> = needed
        .iter()
        .filter(|name| name.starts_with("libhdf5"))
        .collect();
    if roboqc_formats::HDF5_LINKED_STATICALLY {
        assert!(
            shared_hdf5.is_empty(),
            "the build linked libhdf5.a, yet roboqc needs {shared_hdf5:?}: the shared library's search path came first (see crates/formats/roboqc_hdf5/build.rs)"
        );
    } else {
        assert!(
            !shared_hdf5.is_empty(),
            "no static HDF5, and no shared one either: {needed:?}"
        );
    }
}
