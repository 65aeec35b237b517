//! `FFmpeg`, loaded at first use with `dlopen`, behind a few safe RAII wrappers.
//!
//! **Why not link it.** Debian's `FFmpeg` 5.1 libraries pull in ~135 shared libraries (codecs,
//! libjxl and its libhwy, X11, VA-API, …); the dynamic loader spent ~45 ms resolving them at
//! every start of `roboqc`, most of which never decode a frame (`--help`, numeric checks,
//! datasets without video). So nothing in the binary refers to an `FFmpeg` symbol: the libraries
//! are opened here, once, when a video is first probed or decoded, and with Rust's default
//! `--as-needed` linking they drop out of the binary's `DT_NEEDED` (a test in the app's
//! integration tests keeps it so).
//!
//! **Which libraries.** Exactly the soname majors of the headers `ffmpeg-sys-next` was built
//! against (`libavcodec.so.{LIBAVCODEC_VERSION_MAJOR}`, …): `FFmpeg` keeps the ABI within a major
//! and breaks it between majors, so another major is never tried. After loading, each library's
//! run-time version must have that major and at least the headers' minor (struct fields are
//! only appended within a major, so an older minor may lack fields the headers have).
//!
//! **Why by hand.** `ffmpeg-next` (safe wrappers) and `ffmpeg-sys-next` (bindgen bindings) link
//! `FFmpeg` at build time; no maintained crate on crates.io loads it at run time (searched:
//! `ffmpeg4-ffi`, `ffmpeg-dev`, `rsmpeg`, `ffmpeg-sys`, `avformat-sys` all link, or are
//! unmaintained). `ffmpeg-sys-next` is kept for its struct layouts and constants only; the 30
//! functions `video.rs` needs are resolved with `libloading` into a table ([`Ffmpeg`]), each
//! declared with the bindings' own signature, which a test-only compile-time assertion checks
//! (`signatures_match_the_bindings`). C enums taken from `FFmpeg`'s memory (codec ids, pixel
//! formats, colour ranges) are read and passed as `c_int`, never as the bindings' Rust enums: a
//! newer library may hold a value those enums lack.
//!
//! **Ownership.** Every `FFmpeg` object lives in a wrapper whose `Drop` frees it ([`Input`],
//! [`Decoder`], [`Packet`], [`Frame`], [`Scaler`]), so every path (errors included) frees
//! everything. Raw pointers make the wrappers neither `Send` nor `Sync`: each camera decodes on
//! the thread that opened it.

use std::ffi::{CStr, CString, c_char, c_int, c_uint};
use std::fmt;
use std::path::Path;
use std::ptr;
use std::sync::{Arc, OnceLock};

use ffi::{
    AVCodec, AVCodecContext, AVCodecParameters, AVDictionary, AVFormatContext, AVFrame,
    AVInputFormat, AVMediaType, AVPacket, AVStream, SwsContext, SwsFilter,
};
use ffmpeg_sys_next as ffi;
use libloading::Library;

/// The soname (file name the loader searches for) of each library.
#[derive(Debug, Clone)]
pub(super) struct Sonames {
    avutil: String,
    swscale: String,
    avcodec: String,
    avformat: String,
}

fn soname(name: &str, major: c_int) -> String {
    if cfg!(target_os = "macos") {
        format!("lib{name}.{major}.dylib")
    } else if cfg!(windows) {
        format!("{name}-{major}.dll")
    } else {
        format!("lib{name}.so.{major}")
    }
}

impl Sonames {
    /// The majors of the headers this build was compiled against.
    pub(super) fn built() -> Self {
        Self {
            avutil: soname("avutil", ffi::LIBAVUTIL_VERSION_MAJOR),
            swscale: soname("swscale", ffi::LIBSWSCALE_VERSION_MAJOR),
            avcodec: soname("avcodec", ffi::LIBAVCODEC_VERSION_MAJOR),
            avformat: soname("avformat", ffi::LIBAVFORMAT_VERSION_MAJOR),
        }
    }
}

/// Why `FFmpeg` could not be loaded: which library, and what the loader or the library said.
///
/// Every message names the libraries this build needs and the packages to install: that is what
/// the user can act on, and it is what each video camera's failure says (the same error for
/// every video of the run, hence `Clone`).
#[derive(Debug, Clone, thiserror::Error)]
pub enum FfmpegLoadError {
    /// The loader cannot open a library (not installed, or one of its own dependencies is
    /// missing).
    #[error("{} ({source}); {}", needed(), install())]
    Open {
        /// The library's soname (`libavcodec.so.59`).
        soname: String,
        /// The loader's error, which names the file ("libavcodec.so.59: cannot open shared
        /// object file…").
        source: Arc<libloading::Error>,
    },
    /// A library lacks a function roboqc calls (a stripped or patched build).
    #[error(
        "{} ({soname} has no function {function}: {source}); {}",
        needed(),
        install()
    )]
    MissingFunction {
        /// The library's soname.
        soname: String,
        /// The function.
        function: &'static str,
        /// The loader's error.
        source: Arc<libloading::Error>,
    },
    /// A library's run-time version is another major, or an older minor, than the headers'.
    #[error(
        "{} ({soname} is version {found_major}.{found_minor}, roboqc was built against {major}.{minor} or later within major {major}); {}",
        needed(),
        install()
    )]
    Version {
        /// The library's soname.
        soname: String,
        /// The run-time major.
        found_major: u32,
        /// The run-time minor.
        found_minor: u32,
        /// The headers' major.
        major: i32,
        /// The headers' minor.
        minor: i32,
    },
}

/// What video decoding needs: the `FFmpeg` release and the sonames of the built majors.
fn needed() -> String {
    let built = Sonames::built();
    // libavcodec 58 is FFmpeg 4, 59 is 5, … 62 is 8.
    let release = match ffi::LIBAVCODEC_VERSION_MAJOR {
        major @ 58..=62 => format!("FFmpeg {}", major - 54),
        _ => "FFmpeg".to_owned(),
    };
    format!(
        "video decoding needs {release}'s {}, {}, {} and {}",
        built.avcodec, built.avformat, built.swscale, built.avutil
    )
}

/// How to install what [`needed`] names.
fn install() -> String {
    let packages = [
        ("avcodec", ffi::LIBAVCODEC_VERSION_MAJOR),
        ("avformat", ffi::LIBAVFORMAT_VERSION_MAJOR),
        ("swscale", ffi::LIBSWSCALE_VERSION_MAJOR),
        ("avutil", ffi::LIBAVUTIL_VERSION_MAJOR),
    ]
    .map(|(name, major)| format!("lib{name}{major}"))
    .join(" ");
    format!("install them (Debian/Ubuntu: apt install {packages})")
}

/// Declares the function table: one field per `FFmpeg` function, its library, and its signature
/// (the bindings' own, or with `c_int` for C enums: `int_enums`).
macro_rules! functions {
    ($( $lib:ident { $( $kind:ident fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?; )* } )*) => {
        /// The `FFmpeg` functions `video.rs` calls, resolved from the loaded libraries.
        #[expect(non_snake_case, reason = "the fields are FFmpeg's function names")]
        pub(super) struct Functions {
            $( $( $name: unsafe extern "C" fn($($ty),*) $(-> $ret)?, )* )*
        }

        impl Functions {
            fn resolve(libraries: &Libraries) -> Result<Self, FfmpegLoadError> {
                Ok(Self {
                    $( $(
                        // SAFETY: the field's type is the function's C signature (checked
                        // against the bindings by `signatures_match_the_bindings`).
                        $name: unsafe { symbol(&libraries.$lib, &libraries.sonames.$lib, stringify!($name))? },
                    )* )*
                })
            }
        }

        /// Each signature is the bindings' own (compile-time check, test builds only, so that
        /// the binary refers to no `FFmpeg` symbol).
        #[cfg(test)]
        mod signatures_match_the_bindings {
            use super::*;
            $( $( signature_check!($kind, $name, unsafe extern "C" fn($($ty),*) $(-> $ret)?); )* )*
        }
    };
}

#[cfg(test)]
macro_rules! signature_check {
    (same, $name:ident, $signature:ty) => {
        const _: $signature = ffi::$name;
    };
    (int_enums, $name:ident, $signature:ty) => {};
}

functions! {
    avutil {
        same fn avutil_version() -> c_uint;
        same fn av_log_set_level(level: c_int);
        same fn av_strerror(errnum: c_int, errbuf: *mut c_char, errbuf_size: usize) -> c_int;
        same fn av_frame_alloc() -> *mut AVFrame;
        same fn av_frame_free(frame: *mut *mut AVFrame);
        same fn av_frame_get_buffer(frame: *mut AVFrame, align: c_int) -> c_int;
    }
    swscale {
        same fn swscale_version() -> c_uint;
        int_enums fn sws_getContext(
            src_w: c_int, src_h: c_int, src_format: c_int,
            dst_w: c_int, dst_h: c_int, dst_format: c_int,
            flags: c_int, src_filter: *mut SwsFilter, dst_filter: *mut SwsFilter, param: *const f64,
        ) -> *mut SwsContext;
        same fn sws_scale(
            context: *mut SwsContext, src: *const *const u8, src_stride: *const c_int,
            src_slice_y: c_int, src_slice_h: c_int, dst: *const *mut u8, dst_stride: *const c_int,
        ) -> c_int;
        same fn sws_freeContext(context: *mut SwsContext);
    }
    avcodec {
        same fn avcodec_version() -> c_uint;
        same fn avcodec_alloc_context3(codec: *const AVCodec) -> *mut AVCodecContext;
        same fn avcodec_free_context(context: *mut *mut AVCodecContext);
        same fn avcodec_parameters_to_context(
            context: *mut AVCodecContext, parameters: *const AVCodecParameters,
        ) -> c_int;
        int_enums fn avcodec_find_decoder(id: c_int) -> *const AVCodec;
        int_enums fn avcodec_get_name(id: c_int) -> *const c_char;
        same fn avcodec_open2(
            context: *mut AVCodecContext, codec: *const AVCodec, options: *mut *mut AVDictionary,
        ) -> c_int;
        same fn avcodec_send_packet(context: *mut AVCodecContext, packet: *const AVPacket) -> c_int;
        same fn avcodec_receive_frame(context: *mut AVCodecContext, frame: *mut AVFrame) -> c_int;
        same fn avcodec_flush_buffers(context: *mut AVCodecContext);
        same fn av_packet_alloc() -> *mut AVPacket;
        same fn av_packet_free(packet: *mut *mut AVPacket);
        same fn av_packet_unref(packet: *mut AVPacket);
    }
    avformat {
        same fn avformat_version() -> c_uint;
        same fn avformat_open_input(
            context: *mut *mut AVFormatContext, url: *const c_char,
            format: *const AVInputFormat, options: *mut *mut AVDictionary,
        ) -> c_int;
        same fn avformat_find_stream_info(
            context: *mut AVFormatContext, options: *mut *mut AVDictionary,
        ) -> c_int;
        same fn avformat_close_input(context: *mut *mut AVFormatContext);
        same fn av_find_best_stream(
            context: *mut AVFormatContext, media_type: AVMediaType, wanted: c_int, related: c_int,
            decoder: *mut *const AVCodec, flags: c_int,
        ) -> c_int;
        same fn av_read_frame(context: *mut AVFormatContext, packet: *mut AVPacket) -> c_int;
        same fn avformat_seek_file(
            context: *mut AVFormatContext, stream_index: c_int,
            min_ts: i64, ts: i64, max_ts: i64, flags: c_int,
        ) -> c_int;
    }
}

/// Resolves one function.
///
/// # Safety
/// `T` must be the function's C signature.
unsafe fn symbol<T: Copy>(
    library: &Library,
    soname: &str,
    name: &'static str,
) -> Result<T, FfmpegLoadError> {
    // SAFETY: the caller guarantees `T`; the pointer stays valid while `library` is loaded, and
    // the libraries are never unloaded (they live in `Ffmpeg`, in a static).
    unsafe { library.get::<T>(name.as_bytes()) }
        .map(|symbol| *symbol)
        .map_err(|error| FfmpegLoadError::MissingFunction {
            soname: soname.to_owned(),
            function: name,
            source: Arc::new(error),
        })
}

/// The opened libraries (kept loaded for the life of the process).
struct Libraries {
    sonames: Sonames,
    avutil: Library,
    swscale: Library,
    avcodec: Library,
    avformat: Library,
}

/// Loaded `FFmpeg`: the libraries and the function table.
pub(super) struct Ffmpeg {
    functions: Functions,
    _libraries: Libraries,
}

impl fmt::Debug for Ffmpeg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Ffmpeg").finish_non_exhaustive()
    }
}

fn open(soname: &str) -> Result<Library, FfmpegLoadError> {
    #[cfg(unix)]
    let opened = {
        use libloading::os::unix::{Library as UnixLibrary, RTLD_LOCAL, RTLD_NOW};
        // SAFETY: FFmpeg's libraries run no initialisers with preconditions (their static
        // constructors, and their dependencies', only fill tables). RTLD_NOW: a broken install
        // fails here, with a message, rather than in the middle of decoding.
        unsafe { UnixLibrary::open(Some(soname), RTLD_NOW | RTLD_LOCAL) }.map(Library::from)
    };
    #[cfg(not(unix))]
    // SAFETY: as above.
    let opened = unsafe { Library::new(soname) };
    // The loader's message names the file: "libavcodec.so.59: cannot open shared object file…".
    opened.map_err(|error| FfmpegLoadError::Open {
        soname: soname.to_owned(),
        source: Arc::new(error),
    })
}

/// Checks a library's run-time version (`AV_VERSION_INT`: major << 16 | minor << 8 | micro).
fn check_version(
    soname: &str,
    found: c_uint,
    major: c_int,
    minor: c_int,
) -> Result<(), FfmpegLoadError> {
    let (found_major, found_minor) = (found >> 16, (found >> 8) & 0xff);
    if i64::from(found_major) == i64::from(major) && i64::from(found_minor) >= i64::from(minor) {
        return Ok(());
    }
    Err(FfmpegLoadError::Version {
        soname: soname.to_owned(),
        found_major,
        found_minor,
        major,
        minor,
    })
}

/// Opens the libraries (dependencies first) and resolves the functions.
pub(super) fn load_from(sonames: &Sonames) -> Result<Ffmpeg, FfmpegLoadError> {
    let libraries = Libraries {
        avutil: open(&sonames.avutil)?,
        swscale: open(&sonames.swscale)?,
        avcodec: open(&sonames.avcodec)?,
        avformat: open(&sonames.avformat)?,
        sonames: sonames.clone(),
    };
    let functions = Functions::resolve(&libraries)?;
    // SAFETY: the version functions take nothing and only return a constant.
    let versions = unsafe {
        [
            (
                &sonames.avutil,
                (functions.avutil_version)(),
                ffi::LIBAVUTIL_VERSION_MAJOR,
                ffi::LIBAVUTIL_VERSION_MINOR,
            ),
            (
                &sonames.swscale,
                (functions.swscale_version)(),
                ffi::LIBSWSCALE_VERSION_MAJOR,
                ffi::LIBSWSCALE_VERSION_MINOR,
            ),
            (
                &sonames.avcodec,
                (functions.avcodec_version)(),
                ffi::LIBAVCODEC_VERSION_MAJOR,
                ffi::LIBAVCODEC_VERSION_MINOR,
            ),
            (
                &sonames.avformat,
                (functions.avformat_version)(),
                ffi::LIBAVFORMAT_VERSION_MAJOR,
                ffi::LIBAVFORMAT_VERSION_MINOR,
            ),
        ]
    };
    for (soname, found, major, minor) in versions {
        check_version(soname, found, major, minor)?;
    }
    // Errors are reported as findings with FFmpeg's message; its own log would only repeat
    // them on stderr, once per corrupt packet.
    // SAFETY: sets a global integer; any level is valid.
    unsafe { (functions.av_log_set_level)(ffi::AV_LOG_FATAL) };
    Ok(Ffmpeg {
        functions,
        _libraries: libraries,
    })
}

/// `FFmpeg`, loaded on the first call (from any thread); the same reason on every call when it
/// cannot be loaded.
pub(super) fn ffmpeg() -> Result<&'static Ffmpeg, FfmpegLoadError> {
    static FFMPEG: OnceLock<Result<Ffmpeg, FfmpegLoadError>> = OnceLock::new();
    FFMPEG
        .get_or_init(|| load_from(&Sonames::built()))
        .as_ref()
        .map_err(Clone::clone)
}

/// An `FFmpeg` error code; displays as `FFmpeg`'s own message (`av_strerror`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AvError(c_int);

impl std::error::Error for AvError {}

impl AvError {
    /// The code (a negative `AVERROR` value).
    pub fn code(self) -> c_int {
        self.0
    }

    pub(super) fn is_eof(self) -> bool {
        self.0 == ffi::AVERROR_EOF
    }

    pub(super) fn is_invalid_data(self) -> bool {
        self.0 == ffi::AVERROR_INVALIDDATA
    }
}

impl fmt::Display for AvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Ok(ff) = ffmpeg() else {
            return write!(f, "FFmpeg error {}", self.0);
        };
        let mut buffer = [0 as c_char; ffi::AV_ERROR_MAX_STRING_SIZE];
        // SAFETY: the buffer is writable for its length; av_strerror always NUL-terminates it
        // (with a generic message for unknown codes).
        unsafe { (ff.functions.av_strerror)(self.0, buffer.as_mut_ptr(), buffer.len()) };
        // SAFETY: NUL-terminated within the buffer (above).
        let text = unsafe { CStr::from_ptr(buffer.as_ptr()) };
        f.write_str(&text.to_string_lossy())
    }
}

fn check(code: c_int) -> Result<c_int, AvError> {
    if code < 0 {
        Err(AvError(code))
    } else {
        Ok(code)
    }
}

/// A rational (time base, frame rate).
#[derive(Debug, Clone, Copy)]
pub(super) struct Rational {
    pub numerator: i32,
    pub denominator: i32,
}

impl From<ffi::AVRational> for Rational {
    fn from(value: ffi::AVRational) -> Self {
        Self {
            numerator: value.num,
            denominator: value.den,
        }
    }
}

/// What a stream's header says.
#[derive(Debug, Clone, Copy)]
pub(super) struct StreamInfo {
    pub time_base: Rational,
    pub avg_frame_rate: Rational,
    /// Frames the container declares (0 when unknown).
    pub frames: i64,
}

/// An opened input file (`AVFormatContext`), its stream info read.
pub(super) struct Input {
    ff: &'static Ffmpeg,
    context: *mut AVFormatContext,
}

fn c_path(path: &Path) -> Result<CString, AvError> {
    #[cfg(unix)]
    let bytes = {
        use std::os::unix::ffi::OsStrExt;
        path.as_os_str().as_bytes().to_vec()
    };
    #[cfg(not(unix))]
    let bytes = path.to_string_lossy().into_owned().into_bytes();
    CString::new(bytes).map_err(|_| AvError(ffi::AVERROR(ffi::EINVAL)))
}

impl Input {
    /// Opens the file and reads its stream info (`avformat_open_input` +
    /// `avformat_find_stream_info`).
    pub(super) fn open(ff: &'static Ffmpeg, path: &Path) -> Result<Self, AvError> {
        let url = c_path(path)?;
        let mut context: *mut AVFormatContext = ptr::null_mut();
        // SAFETY: `context` is a valid out-pointer, `url` a NUL-terminated string; on failure
        // FFmpeg frees what it allocated and leaves `context` null.
        check(unsafe {
            (ff.functions.avformat_open_input)(
                &raw mut context,
                url.as_ptr(),
                ptr::null(),
                ptr::null_mut(),
            )
        })?;
        // From here `Drop` closes it on every path.
        let input = Self { ff, context };
        // SAFETY: an opened context.
        check(unsafe { (ff.functions.avformat_find_stream_info)(input.context, ptr::null_mut()) })?;
        Ok(input)
    }

    /// The index of the best video stream.
    pub(super) fn best_video_stream(&self) -> Option<usize> {
        // SAFETY: an opened context; no decoder is asked for.
        let index = unsafe {
            (self.ff.functions.av_find_best_stream)(
                self.context,
                AVMediaType::AVMEDIA_TYPE_VIDEO,
                -1,
                -1,
                ptr::null_mut(),
                0,
            )
        };
        usize::try_from(index).ok()
    }

    fn stream_ptr(&self, index: usize) -> Option<*mut AVStream> {
        // SAFETY: an opened context: `streams` holds `nb_streams` valid stream pointers.
        unsafe {
            let context = &*self.context;
            if index >= context.nb_streams as usize || context.streams.is_null() {
                return None;
            }
            let stream = *context.streams.add(index);
            (!stream.is_null()).then_some(stream)
        }
    }

    /// A stream's header values.
    pub(super) fn stream_info(&self, index: usize) -> Option<StreamInfo> {
        let stream = self.stream_ptr(index)?;
        // SAFETY: a valid stream of this context (above).
        let stream = unsafe { &*stream };
        Some(StreamInfo {
            time_base: stream.time_base.into(),
            avg_frame_rate: stream.avg_frame_rate.into(),
            frames: stream.nb_frames,
        })
    }

    /// Reads the next packet of any stream into `packet` (`av_read_frame`).
    pub(super) fn read(&mut self, packet: &mut Packet) -> Result<(), AvError> {
        // SAFETY: an opened context and an allocated packet, whose previous contents are
        // released first (`av_read_frame` does not).
        unsafe {
            (self.ff.functions.av_packet_unref)(packet.packet);
            check((self.ff.functions.av_read_frame)(
                self.context,
                packet.packet,
            ))
            .map(|_| ())
        }
    }

    /// Seeks to the keyframe nearest `ts` within `min_ts..=max_ts`, in microseconds
    /// (`avformat_seek_file` on no particular stream).
    pub(super) fn seek(&mut self, min_ts: i64, ts: i64, max_ts: i64) -> Result<(), AvError> {
        // SAFETY: an opened context.
        check(unsafe {
            (self.ff.functions.avformat_seek_file)(self.context, -1, min_ts, ts, max_ts, 0)
        })
        .map(|_| ())
    }
}

impl Drop for Input {
    fn drop(&mut self) {
        // SAFETY: opened by `avformat_open_input` and not yet closed; sets the pointer to null.
        unsafe { (self.ff.functions.avformat_close_input)(&raw mut self.context) };
    }
}

/// An opened video decoder (`AVCodecContext`).
pub(super) struct Decoder {
    ff: &'static Ffmpeg,
    context: *mut AVCodecContext,
}

/// Why a decoder did not open.
#[derive(Debug, Clone)]
pub(super) enum OpenError {
    /// The stream's codec parameters do not fit a codec context.
    Parameters(AvError),
    /// No decoder for the codec (`FFmpeg`'s name for it), or it would not open.
    Decoder { codec: String, error: AvError },
}

impl Decoder {
    /// Opens a decoder for one stream of `input` with `threads` frame threads (`None`: `FFmpeg`'s
    /// default).
    pub(super) fn open(
        input: &Input,
        stream: usize,
        threads: Option<usize>,
    ) -> Result<Self, OpenError> {
        let ff = input.ff;
        let stream = input
            .stream_ptr(stream)
            .ok_or(OpenError::Parameters(AvError(
                ffi::AVERROR_STREAM_NOT_FOUND,
            )))?;
        // SAFETY: allocation with defaults; null on failure.
        let context = unsafe { (ff.functions.avcodec_alloc_context3)(ptr::null()) };
        if context.is_null() {
            return Err(OpenError::Parameters(AvError(ffi::AVERROR(ffi::ENOMEM))));
        }
        // From here `Drop` frees it on every path.
        let decoder = Self { ff, context };
        // SAFETY: a fresh context and the stream's own parameters (valid while `input` is).
        check(unsafe { (ff.functions.avcodec_parameters_to_context)(context, (*stream).codecpar) })
            .map_err(OpenError::Parameters)?;
        // SAFETY: a valid context; the enum fields are read as the C `int`s they are.
        let (codec_id, codec_type) = unsafe {
            (
                ptr::addr_of!((*context).codec_id).cast::<c_int>().read(),
                ptr::addr_of!((*context).codec_type).cast::<c_int>().read(),
            )
        };
        // SAFETY: a lookup in FFmpeg's static codec descriptors: a static NUL-terminated
        // string for any id ("unknown_codec" when it has none), checked for null all the same.
        let codec_name = unsafe {
            let name = (ff.functions.avcodec_get_name)(codec_id);
            if name.is_null() {
                "unknown_codec".to_owned()
            } else {
                CStr::from_ptr(name).to_string_lossy().into_owned()
            }
        };
        let no_decoder = |code: c_int| OpenError::Decoder {
            codec: codec_name.clone(),
            error: AvError(code),
        };
        // SAFETY: a lookup in FFmpeg's static codec list; null when there is none.
        let codec = unsafe { (ff.functions.avcodec_find_decoder)(codec_id) };
        if codec.is_null() {
            return Err(no_decoder(ffi::AVERROR_DECODER_NOT_FOUND));
        }
        if codec_type != AVMediaType::AVMEDIA_TYPE_VIDEO as c_int {
            return Err(no_decoder(ffi::AVERROR_INVALIDDATA));
        }
        if let Some(threads) = threads {
            // SAFETY: a valid, not yet opened context; plain integer fields.
            unsafe {
                (*context).thread_type = ffi::FF_THREAD_FRAME;
                (*context).thread_count = c_int::try_from(threads.max(1)).unwrap_or(1);
            }
        }
        // SAFETY: a valid context and a decoder for its codec.
        check(unsafe { (ff.functions.avcodec_open2)(context, codec, ptr::null_mut()) })
            .map_err(|error| no_decoder(error.0))?;
        Ok(decoder)
    }

    /// The decoder's name (`libdav1d`, `h264`, `hevc`, `mpeg4`).
    pub(super) fn codec_name(&self) -> Option<String> {
        // SAFETY: an opened context: `codec` is null or a static AVCodec whose `name` is a
        // static NUL-terminated string.
        unsafe {
            let codec = (*self.context).codec;
            if codec.is_null() || (*codec).name.is_null() {
                return None;
            }
            Some(CStr::from_ptr((*codec).name).to_string_lossy().into_owned())
        }
    }

    /// Coded frame size from the stream header.
    pub(super) fn size(&self) -> (u32, u32) {
        // SAFETY: a valid context; plain integer fields.
        let (width, height) = unsafe { ((*self.context).width, (*self.context).height) };
        (
            u32::try_from(width).unwrap_or(0),
            u32::try_from(height).unwrap_or(0),
        )
    }

    /// Sends a packet (`avcodec_send_packet`; the decoder takes its own reference).
    pub(super) fn send(&mut self, packet: &Packet) -> Result<(), AvError> {
        // SAFETY: an opened decoder and a valid packet.
        check(unsafe { (self.ff.functions.avcodec_send_packet)(self.context, packet.packet) })
            .map(|_| ())
    }

    /// Signals the end of the stream (drain mode).
    pub(super) fn send_eof(&mut self) -> Result<(), AvError> {
        // SAFETY: an opened decoder; a null packet means end of stream.
        check(unsafe { (self.ff.functions.avcodec_send_packet)(self.context, ptr::null()) })
            .map(|_| ())
    }

    /// The next decoded frame, into `frame` (which is unreferenced first).
    pub(super) fn receive(&mut self, frame: &mut Frame) -> Result<(), AvError> {
        // SAFETY: an opened decoder and an allocated frame.
        check(unsafe { (self.ff.functions.avcodec_receive_frame)(self.context, frame.frame) })
            .map(|_| ())
    }

    /// Drops buffered frames and packets (after a seek).
    pub(super) fn flush(&mut self) {
        // SAFETY: an opened decoder.
        unsafe { (self.ff.functions.avcodec_flush_buffers)(self.context) };
    }
}

impl Drop for Decoder {
    fn drop(&mut self) {
        // SAFETY: allocated by `avcodec_alloc_context3`, not yet freed; closes the codec too.
        unsafe { (self.ff.functions.avcodec_free_context)(&raw mut self.context) };
    }
}

/// A demuxed packet (`AVPacket`).
pub(super) struct Packet {
    ff: &'static Ffmpeg,
    packet: *mut AVPacket,
}

fn timestamp(value: i64) -> Option<i64> {
    (value != ffi::AV_NOPTS_VALUE).then_some(value)
}

impl Packet {
    pub(super) fn new(ff: &'static Ffmpeg) -> Result<Self, AvError> {
        // SAFETY: allocation; null on failure.
        let packet = unsafe { (ff.functions.av_packet_alloc)() };
        if packet.is_null() {
            return Err(AvError(ffi::AVERROR(ffi::ENOMEM)));
        }
        Ok(Self { ff, packet })
    }

    fn fields(&self) -> &AVPacket {
        // SAFETY: allocated (never null) and only written through `&mut self` methods.
        unsafe { &*self.packet }
    }

    pub(super) fn stream(&self) -> usize {
        usize::try_from(self.fields().stream_index).unwrap_or(usize::MAX)
    }

    pub(super) fn pts(&self) -> Option<i64> {
        timestamp(self.fields().pts)
    }

    pub(super) fn dts(&self) -> Option<i64> {
        timestamp(self.fields().dts)
    }

    pub(super) fn is_key(&self) -> bool {
        self.fields().flags & ffi::AV_PKT_FLAG_KEY != 0
    }
}

impl Drop for Packet {
    fn drop(&mut self) {
        // SAFETY: allocated by `av_packet_alloc`; unreferences and frees it.
        unsafe { (self.ff.functions.av_packet_free)(&raw mut self.packet) };
    }
}

/// A decoded or converted picture (`AVFrame`).
pub(super) struct Frame {
    ff: &'static Ffmpeg,
    frame: *mut AVFrame,
}

impl Frame {
    pub(super) fn new(ff: &'static Ffmpeg) -> Option<Self> {
        // SAFETY: allocation; null on failure.
        let frame = unsafe { (ff.functions.av_frame_alloc)() };
        (!frame.is_null()).then_some(Self { ff, frame })
    }

    fn fields(&self) -> &AVFrame {
        // SAFETY: allocated (never null) and only written through `&mut self` methods.
        unsafe { &*self.frame }
    }

    /// The pixel format (an `AVPixelFormat` value).
    pub(super) fn format(&self) -> c_int {
        self.fields().format
    }

    pub(super) fn width(&self) -> u32 {
        u32::try_from(self.fields().width).unwrap_or(0)
    }

    pub(super) fn height(&self) -> u32 {
        u32::try_from(self.fields().height).unwrap_or(0)
    }

    /// Whether the frame says it is full range (`AVCOL_RANGE_JPEG`).
    pub(super) fn full_range(&self) -> bool {
        // SAFETY: a valid frame; the enum field is read as the C `int` it is.
        let range = unsafe {
            ptr::addr_of!((*self.frame).color_range)
                .cast::<c_int>()
                .read()
        };
        range == ffi::AVColorRange::AVCOL_RANGE_JPEG as c_int
    }

    /// The best-effort presentation timestamp.
    pub(super) fn best_effort_timestamp(&self) -> Option<i64> {
        timestamp(self.fields().best_effort_timestamp)
    }

    pub(super) fn pts(&self) -> Option<i64> {
        timestamp(self.fields().pts)
    }

    /// The first plane: its stride and its `stride × height` bytes. `None` for a frame without
    /// data or with a negative stride (bottom-up).
    pub(super) fn plane0(&self) -> Option<(usize, &[u8])> {
        let fields = self.fields();
        let stride = usize::try_from(*fields.linesize.first()?).ok()?;
        let data = *fields.data.first()?;
        if data.is_null() {
            return None;
        }
        let len = stride.checked_mul(self.height() as usize)?;
        // SAFETY: FFmpeg allocates at least `linesize[0] × height` bytes for the first plane of
        // a picture (decoded or from `av_frame_get_buffer`); the slice borrows `self`, and the
        // frame is only rewritten through `&mut self`.
        Some((stride, unsafe { std::slice::from_raw_parts(data, len) }))
    }
}

impl Drop for Frame {
    fn drop(&mut self) {
        // SAFETY: allocated by `av_frame_alloc`; unreferences and frees it.
        unsafe { (self.ff.functions.av_frame_free)(&raw mut self.frame) };
    }
}

/// A pixel-format converter at one size (`SwsContext`), bilinear.
pub(super) struct Scaler {
    ff: &'static Ffmpeg,
    context: *mut SwsContext,
    source: (c_int, u32, u32),
    target_format: c_int,
}

impl Scaler {
    /// A converter from `format` at `width × height` to `target_format`, same size. `None`
    /// when swscale does not support the conversion.
    pub(super) fn new(
        ff: &'static Ffmpeg,
        format: c_int,
        width: u32,
        height: u32,
        target_format: c_int,
    ) -> Option<Self> {
        let (w, h) = (c_int::try_from(width).ok()?, c_int::try_from(height).ok()?);
        // SAFETY: plain values; swscale validates formats and sizes and returns null when it
        // cannot convert.
        let context = unsafe {
            (ff.functions.sws_getContext)(
                w,
                h,
                format,
                w,
                h,
                target_format,
                ffi::SWS_BILINEAR,
                ptr::null_mut(),
                ptr::null_mut(),
                ptr::null(),
            )
        };
        (!context.is_null()).then_some(Self {
            ff,
            context,
            source: (format, width, height),
            target_format,
        })
    }

    /// Whether this converter takes frames of this format and size.
    pub(super) fn converts(&self, format: c_int, width: u32, height: u32) -> bool {
        self.source == (format, width, height)
    }

    /// Converts `frame` into a new frame. `None` when the frame is not of this converter's
    /// format and size (swscale would read past it) or the conversion fails.
    pub(super) fn run(&mut self, frame: &Frame) -> Option<Frame> {
        if (frame.format(), frame.width(), frame.height()) != self.source {
            return None;
        }
        let out = Frame::new(self.ff)?;
        let (_, width, height) = self.source;
        // SAFETY: a fresh frame: its size and format set, then its buffers allocated (32-byte
        // aligned, as swscale prefers); source and target are this context's format and size
        // (checked above), so swscale reads and writes within both frames' planes.
        unsafe {
            (*out.frame).width = c_int::try_from(width).ok()?;
            (*out.frame).height = c_int::try_from(height).ok()?;
            (*out.frame).format = self.target_format;
            check((self.ff.functions.av_frame_get_buffer)(out.frame, 32)).ok()?;
            let source = &*frame.frame;
            let target = &*out.frame;
            let rows = (self.ff.functions.sws_scale)(
                self.context,
                source.data.as_ptr().cast::<*const u8>(),
                source.linesize.as_ptr(),
                0,
                source.height,
                target.data.as_ptr(),
                target.linesize.as_ptr(),
            );
            (rows > 0).then_some(())?;
        }
        Some(out)
    }
}

impl Drop for Scaler {
    fn drop(&mut self) {
        // SAFETY: created by `sws_getContext`, not yet freed.
        unsafe { (self.ff.functions.sws_freeContext)(self.context) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_is_a_clean_reason() {
        let mut sonames = Sonames::built();
        sonames.avcodec = "libavcodec.so.0-roboqc-test-absent".to_owned();
        let Err(error) = load_from(&sonames) else {
            panic!("a library that does not exist loaded");
        };
        assert!(
            matches!(&error, FfmpegLoadError::Open { soname, .. } if *soname == sonames.avcodec),
            "{error:?}"
        );
        let message = error.to_string();
        assert!(
            message.starts_with("video decoding needs FFmpeg"),
            "{message}"
        );
        assert!(
            message.contains("libavcodec.so.0-roboqc-test-absent: "),
            "{message}"
        );
        assert!(message.contains(&Sonames::built().avcodec), "{message}");
        let package = format!("libavcodec{}", ffi::LIBAVCODEC_VERSION_MAJOR);
        assert!(
            message.contains(&format!("apt install {package} ")),
            "{message}"
        );
    }

    #[test]
    fn the_built_majors_load() {
        if let Err(error) = ffmpeg() {
            panic!("FFmpeg's run-time libraries are installed where the tests run: {error}");
        }
        assert_eq!(AvError(ffi::AVERROR_EOF).to_string(), "End of file");
    }

    #[test]
    fn another_major_or_an_older_minor_is_refused() {
        let found = |major: c_uint, minor: c_uint| (major << 16) | (minor << 8);
        assert!(check_version("libavcodec.so.59", found(59, 37), 59, 37).is_ok());
        assert!(check_version("libavcodec.so.59", found(59, 40), 59, 37).is_ok());
        let older = check_version("libavcodec.so.59", found(59, 18), 59, 37)
            .unwrap_err()
            .to_string();
        assert!(older.starts_with("video decoding needs FFmpeg"), "{older}");
        assert!(
            older.contains("libavcodec.so.59 is version 59.18"),
            "{older}"
        );
        assert!(check_version("libavcodec.so.59", found(60, 3), 59, 37).is_err());
    }
}
