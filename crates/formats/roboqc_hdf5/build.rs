//! Links Debian's static HDF5 (`libhdf5.a`, shipped by `libhdf5-dev`) when it is there.
//!
//! Why: Debian builds its shared `libhdf5_serial.so` with the ROS3 (S3) driver, so loading it pulls
//! in libcurl, `GnuTLS`, OpenSSL, Kerberos, LDAP and more: 38 libraries and ~10,000 symbol
//! relocations, about 6 ms before `main` on every run, HDF5 dataset or not. Linking the static
//! archive takes only the objects roboqc calls (no ROS3, so no libcurl) and their few real
//! dependencies (szip, zlib).
//!
//! How: `hdf5-metno-sys` asks for `-lhdf5` and points the linker at pkg-config's HDF5 directory.
//! This script puts a directory holding only a link to `libhdf5.a` ahead of it: cargo lists the
//! search paths of a package with a build script before those of its dependencies, and the
//! linker takes the first directory that has the library, shared or static. When there is no
//! `libhdf5.a`, or `ROBOQC_HDF5_DYNAMIC` is set, nothing changes and HDF5 is linked as a shared
//! library as before. `hdf5-metno-sys`'s own `static` feature is not used: it builds HDF5 from
//! source with `CMake`, minutes of CI time for the same result.

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo::rustc-check-cfg=cfg(hdf5_linked_statically)");
    println!("cargo::rerun-if-env-changed=ROBOQC_HDF5_DYNAMIC");
    println!("cargo::rerun-if-env-changed=HDF5_DIR");
    if std::env::var_os("ROBOQC_HDF5_DYNAMIC").is_some() || std::env::var_os("HDF5_DIR").is_some() {
        return;
    }
    let Some(archive) = static_archive() else {
        return;
    };
    println!("cargo::rerun-if-changed={}", archive.display());
    let out =
        PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("hdf5-static");
    if link_archive(&archive, &out).is_err() {
        return;
    }
    println!("cargo::rustc-link-search=native={}", out.display());
    println!("cargo::rustc-cfg=hdf5_linked_statically");
    // What the archive's objects need (Debian's hdf5.pc lists no private libraries). With
    // `--as-needed`, one that ends up unused is not recorded in the binary.
    for lib in ["sz", "z", "dl", "m"] {
        println!("cargo::rustc-link-lib=dylib={lib}");
    }
}

/// Debian's `libhdf5.a` in the directories pkg-config gives for `hdf5`, the ones
/// `hdf5-metno-sys` links from.
fn static_archive() -> Option<PathBuf> {
    let library = pkg_config::Config::new()
        .cargo_metadata(false)
        .probe("hdf5")
        .ok()?;
    library
        .link_paths
        .iter()
        .map(|dir| dir.join("libhdf5.a"))
        .find(|archive| archive.is_file())
}

/// `out/libhdf5.a` as a symbolic link to `archive`, replacing an older one.
fn link_archive(archive: &Path, out: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(out)?;
    let link = out.join("libhdf5.a");
    match std::fs::remove_file(&link) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
        _ => {}
    }
    #[cfg(unix)]
    return std::os::unix::fs::symlink(archive, &link);
    #[cfg(not(unix))]
    return std::fs::copy(archive, &link).map(|_| ());
}
