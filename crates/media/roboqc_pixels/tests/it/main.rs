//! Integration tests of `roboqc_pixels`: fixtures encoded by ffmpeg and written by Pillow
//! (`scripts/make_pixel_fixtures.py`), the pixel checks on what they decode, content-based sync
//! on generated episodes with known offsets, and opt-in real data (`ROBOQC_REAL_DATA_DIR`).

#![expect(
    clippy::unwrap_used,
    reason = "tests state expectations with unwrap, also in helpers outside #[test] functions"
)]

mod checks;
mod decode;
mod real_data;
mod sync;

use std::path::PathBuf;

use roboqc_model::{
    ChannelRef, ColumnKind, Episode, EpisodeMetadata, FrameData, FrameSource, NumericData, Stream,
    StreamData, StreamRoles, Timestamps,
};

pub(crate) fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// A camera stream of `count` frames at 30 fps (nominal timestamps, as LeRobot has) reading
/// `path`.
pub(crate) fn camera(name: &str, path: PathBuf, count: usize) -> Stream {
    Stream {
        name: name.to_owned(),
        timestamps: Timestamps::nominal(count, 30.0),
        frame_index: None,
        unit: None,
        data: StreamData::Frames(FrameData {
            source: FrameSource::Video {
                path,
                from_secs: 0.0,
                to_secs: None,
            },
            count,
            size: None,
            encoding: None,
        }),
    }
}

/// An episode with the given cameras and, when given, a joint-position table at 30 fps that is
/// also the action.
pub(crate) fn episode(cameras: Vec<Stream>, joints: Option<Vec<Vec<f64>>>) -> Episode {
    let mut streams = cameras;
    let mut roles = StreamRoles::default();
    if let Some(rows) = joints {
        let dims = rows.first().map_or(1, Vec::len);
        let count = rows.len();
        let data = NumericData::new(dims, rows.into_iter().flatten().collect(), vec![]).unwrap();
        for (name, kind) in [
            ("observation.state", ColumnKind::JointPosition),
            ("action", ColumnKind::AbsoluteAction),
        ] {
            streams.push(Stream {
                name: name.to_owned(),
                timestamps: Timestamps::nominal(count, 30.0),
                frame_index: Some((0..count as i64).collect()),
                unit: Some("rad".to_owned()),
                data: StreamData::Numeric(data.clone().with_kind(kind)),
            });
        }
        roles.action = Some(ChannelRef::whole("action"));
        roles.joint_positions = Some(ChannelRef::whole("observation.state"));
    }
    Episode {
        meta: EpisodeMetadata {
            fps: Some(30.0),
            ..EpisodeMetadata::default()
        },
        streams,
        roles,
        ..Episode::default()
    }
}
