//! One `tf.train.Example` record → one [`Episode`].
//!
//! RLDS flattens an episode's steps into one list per feature: `steps/action` holds
//! `T × 7` floats, `steps/is_first` `T` integers, `steps/observation/image_0` `T` JPEGs.
//! Stream names are the keys without `steps/` (`action`, `observation/state`, `is_first`,
//! `reward`, `observation/image_0`), the names RLDS itself uses inside a step; the flag and
//! reward streams keep exactly the RLDS names `is_first`, `is_last`, `is_terminal`, `reward`
//! and `discount`, which the RLDS semantics checks look for.

use std::collections::BTreeMap;
use std::path::Path;

use roboqc_model::{
    ChannelRef, Declared, DeclaredShape, Episode, EpisodeMetadata, FrameData, FrameSource,
    NumericData, ReadIssue, ReadIssueKind, Stream, StreamData, StreamRoles, Timestamps,
};

use crate::example::{Example, Kind};
use crate::features::{FeatureClass, FeatureSpec, FeatureTree};
use crate::kinds;
use crate::tfrecord::RecordSpan;

/// Everything about the dataset an episode needs to be built.
pub(crate) struct EpisodeContext<'a> {
    pub dataset: &'a str,
    pub split: &'a str,
    pub features: &'a FeatureTree,
    pub fps: f64,
    pub fps_source: &'a str,
    pub shard: &'a Path,
    pub span: &'a RecordSpan,
    pub index: u64,
    pub id: &'a str,
}

const STEPS: &str = "steps/";
const EPISODE_METADATA: &str = "episode_metadata/";

/// Builds the episode; `issues` already holds problems found before decoding (a bad CRC).
pub(crate) fn convert(
    example: Example,
    cx: &EpisodeContext<'_>,
    issues: Vec<ReadIssue>,
) -> Episode {
    let features = example.features.map(|f| f.feature).unwrap_or_default();
    let mut builder = Builder {
        cx,
        issues,
        streams: Vec::new(),
        declared: Declared {
            length: cx
                .features
                .steps_length
                .map(|length| (length, "features.json (steps length)".to_owned())),
            ..Declared::default()
        },
        meta: EpisodeMetadata {
            dataset: cx.dataset.to_owned(),
            episode_index: cx.index,
            split: Some(cx.split.to_owned()),
            fps: Some(cx.fps),
            source_files: vec![cx.shard.to_path_buf()],
            ..EpisodeMetadata::default()
        },
    };
    builder
        .meta
        .extra
        .insert("fps_source".to_owned(), cx.fps_source.to_owned());
    builder.meta.extra.insert(
        "rlds_record".to_owned(),
        format!(
            "record {} at byte {} of {}",
            cx.span.number,
            cx.span.header_offset,
            file_name(cx.shard)
        ),
    );
    let steps = step_count(&features, cx.features);
    for (key, feature) in &features {
        let Some(kind) = &feature.kind else { continue };
        if let Some(name) = key.strip_prefix(STEPS) {
            builder.step_feature(key, name, kind, steps);
        } else {
            let name = key.strip_prefix(EPISODE_METADATA).unwrap_or(key);
            builder.metadata(name, kind);
        }
    }
    for spec in cx.features.leaves.iter().filter(|spec| spec.per_step) {
        if !features.contains_key(&spec.key) {
            builder.issues.push(ReadIssue {
                kind: ReadIssueKind::MissingStream,
                stream: Some(stream_name(&spec.key).to_owned()),
                path: Some(cx.shard.to_path_buf()),
                message: format!(
                    "features.json declares {} but record {} ({}) does not hold it",
                    spec.key, cx.span.number, cx.id
                ),
                hint: "the record was written with another feature set than features.json describes; regenerate one of the two".to_owned(),
            });
        }
    }
    if steps == 0 {
        builder.issues.push(ReadIssue {
            kind: ReadIssueKind::Empty,
            stream: None,
            path: Some(cx.shard.to_path_buf()),
            message: format!(
                "record {} ({}) holds no steps{}",
                cx.span.number,
                cx.id,
                if features.keys().any(|k| k.starts_with(STEPS)) {
                    ""
                } else {
                    " (no `steps/…` feature: not an RLDS episode, or a tf.train.SequenceExample, which roboqc does not read)"
                }
            ),
            hint: "check that the dataset is RLDS (one tf.train.Example per episode with flattened steps)".to_owned(),
        });
    }
    builder.finish(&features)
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// A record key without `steps/`.
fn stream_name(key: &str) -> &str {
    key.strip_prefix(STEPS).unwrap_or(key)
}

/// The number of steps: the length of the first flag list, else of the first feature whose
/// per-step size is declared, else of any scalar-looking list.
fn step_count(features: &BTreeMap<String, crate::example::Feature>, tree: &FeatureTree) -> usize {
    let len_of = |key: &str| -> Option<usize> {
        let kind = features.get(key)?.kind.as_ref()?;
        Some(list_len(kind))
    };
    for flag in ["is_first", "is_last", "is_terminal", "reward", "discount"] {
        if let Some(len) = len_of(&format!("{STEPS}{flag}")) {
            return len;
        }
    }
    for (key, feature) in features.iter().filter(|(k, _)| k.starts_with(STEPS)) {
        let Some(kind) = &feature.kind else { continue };
        let per_step = match tree.get(key) {
            Some(spec) if spec.class != FeatureClass::Tensor => Some(1),
            Some(spec) => spec.values_per_step(),
            None => None,
        };
        if let Some(per_step) = per_step.filter(|n| *n > 0) {
            return list_len(kind) / per_step;
        }
    }
    0
}

fn list_len(kind: &Kind) -> usize {
    match kind {
        Kind::Bytes(list) => list.value.len(),
        Kind::Float(list) => list.value.len(),
        Kind::Int64(list) => list.value.len(),
    }
}

struct Builder<'a> {
    cx: &'a EpisodeContext<'a>,
    issues: Vec<ReadIssue>,
    streams: Vec<Stream>,
    declared: Declared,
    meta: EpisodeMetadata,
}

impl Builder<'_> {
    fn issue(&mut self, kind: ReadIssueKind, stream: &str, message: String, hint: &str) {
        self.issues.push(ReadIssue {
            kind,
            stream: Some(stream.to_owned()),
            path: Some(self.cx.shard.to_path_buf()),
            message,
            hint: hint.to_owned(),
        });
    }

    fn step_feature(&mut self, key: &str, name: &str, kind: &Kind, steps: usize) {
        let spec = self.cx.features.get(key);
        if let Some(spec) = spec {
            self.declared.shapes.push(DeclaredShape {
                stream: name.to_owned(),
                shape: spec.shape_or_zero(),
                dtype: match (spec.class, &spec.encoding) {
                    (FeatureClass::Image, Some(format)) => format.clone(),
                    _ => spec.dtype.clone(),
                },
                source: "features.json".to_owned(),
            });
        }
        match kind {
            Kind::Bytes(list) => self.bytes_feature(key, name, &list.value, spec, steps),
            Kind::Float(list) => {
                let values = list.value.iter().map(|v| f64::from(*v)).collect();
                self.numeric(name, values, spec, steps);
            }
            Kind::Int64(list) => {
                let values = list.value.iter().map(|v| *v as f64).collect();
                self.numeric(name, values, spec, steps);
            }
        }
    }

    fn numeric(&mut self, name: &str, values: Vec<f64>, spec: Option<&FeatureSpec>, steps: usize) {
        if steps == 0 {
            return;
        }
        let declared = spec.and_then(FeatureSpec::values_per_step);
        let dims = declared.unwrap_or(values.len() / steps).max(1);
        if values.len() != steps * dims {
            let shape = spec.map_or_else(
                || "an inferred shape".to_owned(),
                |s| format!("shape {:?} (features.json)", s.shape_or_zero()),
            );
            self.issue(
                ReadIssueKind::WrongType,
                name,
                format!(
                    "steps/{name} holds {} values; {steps} steps of {shape} need {}",
                    values.len(),
                    steps * dims
                ),
                "the writer stored a different shape than features.json declares, or steps of unequal length; the stream was left out",
            );
            return;
        }
        let Ok(data) = NumericData::new(dims, values, Vec::new()) else {
            return;
        };
        let description = spec.and_then(|s| s.description.as_deref());
        let data = data.with_kinds(kinds::column_kinds(
            self.cx.dataset,
            name,
            dims,
            description,
        ));
        self.streams.push(Stream {
            name: name.to_owned(),
            timestamps: Timestamps::nominal(steps, self.cx.fps),
            frame_index: None,
            unit: None,
            data: StreamData::Numeric(data),
        });
    }

    fn bytes_feature(
        &mut self,
        key: &str,
        name: &str,
        values: &[Vec<u8>],
        spec: Option<&FeatureSpec>,
        steps: usize,
    ) {
        let is_image = match spec {
            Some(spec) => spec.class == FeatureClass::Image,
            None => values.iter().any(|v| image_format(v).is_some()),
        };
        if is_image {
            self.camera(key, name, values, spec, steps);
            return;
        }
        let is_text = spec.is_none_or(|spec| spec.class == FeatureClass::Text);
        if !is_text {
            // Serialized tensors (`encoding: bytes/zlib`): their layout is TensorFlow's, left alone.
            self.meta.extra.insert(
                format!("not_decoded/{name}"),
                format!(
                    "{} encoded tensors ({})",
                    values.len(),
                    spec.and_then(|s| s.encoding.clone())
                        .unwrap_or_else(|| "bytes".to_owned())
                ),
            );
            return;
        }
        let texts: Vec<String> = values
            .iter()
            .map(|v| String::from_utf8_lossy(v).trim().to_owned())
            .collect();
        let first = texts.iter().find(|t| !t.is_empty()).cloned();
        let distinct = {
            let mut unique: Vec<&String> = texts.iter().filter(|t| !t.is_empty()).collect();
            unique.sort();
            unique.dedup();
            unique.len()
        };
        if name.ends_with("language_instruction") || name == "instruction" {
            self.meta.language_instruction = first;
            if distinct > 1 {
                self.meta.extra.insert(
                    "language_instruction_variants".to_owned(),
                    distinct.to_string(),
                );
            }
        } else if let Some(first) = first {
            self.meta.extra.insert(format!("steps/{name}"), first);
        }
    }

    fn camera(
        &mut self,
        key: &str,
        name: &str,
        values: &[Vec<u8>],
        spec: Option<&FeatureSpec>,
        steps: usize,
    ) {
        if values.len() != steps {
            self.issue(
                ReadIssueKind::WrongType,
                name,
                format!("{key} holds {} images for {steps} steps", values.len()),
                "every step needs one image (a placeholder when the camera is absent); regenerate the episode",
            );
        }
        let first = values.iter().find(|v| !v.is_empty());
        let encoding = first
            .and_then(|v| image_format(v))
            .map(str::to_owned)
            .or_else(|| spec.and_then(|s| s.encoding.clone()));
        let size = first
            .and_then(|v| jpeg_size(v).or_else(|| png_size(v)))
            .or_else(|| {
                spec.and_then(|s| match s.shape.as_slice() {
                    [Some(h), Some(w), ..] => Some((*w as u32, *h as u32)),
                    _ => None,
                })
            });
        self.streams.push(Stream {
            name: name.to_owned(),
            timestamps: Timestamps::nominal(values.len(), self.cx.fps),
            frame_index: None,
            unit: None,
            data: StreamData::Frames(FrameData {
                source: FrameSource::Record {
                    path: self.cx.shard.to_path_buf(),
                    offset: self.cx.span.data_offset,
                    len: self.cx.span.len,
                    feature: key.to_owned(),
                    frame_sizes: values.iter().map(|v| v.len() as u64).collect(),
                    frame_crc32c: values.iter().map(|v| crc32c::crc32c(v)).collect(),
                },
                count: values.len(),
                size,
                encoding,
            }),
        });
    }

    fn metadata(&mut self, name: &str, kind: &Kind) {
        let value = match kind {
            Kind::Bytes(list) => list
                .value
                .iter()
                .map(|v| String::from_utf8_lossy(v).into_owned())
                .collect::<Vec<_>>()
                .join(", "),
            Kind::Float(list) => list
                .value
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            Kind::Int64(list) => list
                .value
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", "),
        };
        let key = format!("{EPISODE_METADATA}{name}");
        let is_bool = self
            .cx
            .features
            .get(&key)
            .is_some_and(|spec| spec.dtype == "bool");
        let value = if is_bool {
            match value.as_str() {
                "0" => "false".to_owned(),
                "1" => "true".to_owned(),
                _ => value,
            }
        } else {
            value
        };
        if let Some(content) = name.strip_prefix("has_")
            && let Some(flag) = roboqc_model::parse_bool(&value)
        {
            self.declared
                .content
                .insert(content.to_owned(), (flag, format!("{key} = {value}")));
            self.meta.extra.insert(name.to_owned(), value);
            return;
        }
        match name {
            "episode_id" => self.meta.episode_id = Some(value),
            "file_path" => {
                self.meta.extra.insert(name.to_owned(), value);
            }
            _ => self.meta.apply_key(name, &value),
        }
    }

    fn finish(mut self, features: &BTreeMap<String, crate::example::Feature>) -> Episode {
        // `has_image_0` names a content, not a stream: resolve it to the stream holding it.
        let content = std::mem::take(&mut self.declared.content);
        for (what, declaration) in content {
            let stream = self
                .streams
                .iter()
                .map(|s| s.name.as_str())
                .find(|s| *s == what || s.rsplit('/').next() == Some(what.as_str()))
                .map(str::to_owned)
                .or_else(|| {
                    (what == "language"
                        && features.contains_key(&format!("{STEPS}language_instruction")))
                    .then(|| "language_instruction".to_owned())
                })
                .unwrap_or(what);
            self.declared.content.insert(stream, declaration);
        }
        let numeric = || {
            self.streams
                .iter()
                .filter(|s| matches!(s.data, StreamData::Numeric(_)))
        };
        let with_role = |role| {
            numeric()
                .filter(move |s| stream_role(&s.name) == Some(role))
                .map(|s| ChannelRef::whole(&s.name))
        };
        let roles = StreamRoles {
            action: with_role(Role::Action).next(),
            joint_positions: with_role(Role::JointPositions).next(),
            ee_position: None,
            grippers: with_role(Role::Gripper).collect(),
        };
        Episode {
            meta: self.meta,
            streams: self.streams,
            roles,
            declared: self.declared,
            read_issues: self.issues,
        }
    }
}

/// A role a whole numeric stream plays in the checks ([`StreamRoles`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Action,
    JointPositions,
    Gripper,
}

/// The role of a numeric step feature, from the names RLDS datasets use. What each column
/// measures is [`kinds::column_kinds`]'s business; this only picks the streams the checks
/// look at first, and a name that matches an earlier rule (a velocity, an end-effector pose,
/// a force) plays no role even if it also says `joint` or `state`.
fn stream_role(name: &str) -> Option<Role> {
    let last = name.rsplit('/').next().unwrap_or(name).to_ascii_lowercase();
    if name == "action" || last == "action" || last == "actions" {
        Some(Role::Action)
    } else if last.contains("gripper") {
        Some(Role::Gripper)
    } else if last.contains("vel")
        || last.contains("eef")
        || last.contains("ee_pos")
        || last.contains("tcp")
        || last.contains("cartesian")
        || last.contains("force")
        || last.contains("torque")
        || last.contains("wrench")
        || last.contains("effort")
    {
        None
    } else if last == "state" || last.contains("joint") || last == "qpos" || last == "proprio" {
        Some(Role::JointPositions)
    } else {
        None
    }
}

/// `jpeg` or `png` from the magic bytes.
fn image_format(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some("jpeg")
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("png")
    } else {
        None
    }
}

/// Width and height from a JPEG's first start-of-frame marker (no decoding).
fn jpeg_size(bytes: &[u8]) -> Option<(u32, u32)> {
    let mut at = 2;
    loop {
        let marker = bytes.get(at..at + 4)?;
        if marker.first() != Some(&0xff) {
            return None;
        }
        let kind = *marker.get(1)?;
        let len = usize::from(u16::from_be_bytes([*marker.get(2)?, *marker.get(3)?]));
        // SOF0..SOF15 except DHT (c4), JPG (c8) and DAC (cc).
        if (0xc0..=0xcf).contains(&kind) && !matches!(kind, 0xc4 | 0xc8 | 0xcc) {
            let sof = bytes.get(at + 5..at + 9)?;
            let height = u32::from(u16::from_be_bytes([*sof.first()?, *sof.get(1)?]));
            let width = u32::from(u16::from_be_bytes([*sof.get(2)?, *sof.get(3)?]));
            return Some((width, height));
        }
        at += 2 + len;
    }
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    if image_format(bytes) != Some("png") {
        return None;
    }
    let ihdr = bytes.get(16..24)?;
    let width = u32::from_be_bytes(ihdr.get(..4)?.try_into().ok()?);
    let height = u32::from_be_bytes(ihdr.get(4..)?.try_into().ok()?);
    Some((width, height))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_from_names() {
        assert_eq!(stream_role("action"), Some(Role::Action));
        assert_eq!(stream_role("observation/state"), Some(Role::JointPositions));
        assert_eq!(
            stream_role("observation/joint_pos"),
            Some(Role::JointPositions)
        );
        assert_eq!(
            stream_role("observation/gripper_position"),
            Some(Role::Gripper)
        );
        assert_eq!(stream_role("observation/joint_vel"), None);
        assert_eq!(stream_role("observation/eef_pose"), None);
        assert_eq!(stream_role("observation/joint_effort"), None);
        assert_eq!(stream_role("reward"), None);
        assert_eq!(stream_role("is_first"), None);
    }

    #[test]
    fn image_headers() {
        // A minimal JPEG prefix: SOI, APP0 (length 4), SOF0 with height 48, width 64.
        let jpeg = [
            0xff, 0xd8, 0xff, 0xe0, 0x00, 0x04, 0x00, 0x00, 0xff, 0xc0, 0x00, 0x11, 0x08, 0x00,
            0x30, 0x00, 0x40, 0x03,
        ];
        assert_eq!(image_format(&jpeg), Some("jpeg"));
        assert_eq!(jpeg_size(&jpeg), Some((64, 48)));
        assert_eq!(jpeg_size(&jpeg[..12]), None);
        assert_eq!(jpeg_size(b"not a jpeg"), None);
        let mut png = b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR".to_vec();
        png.extend(640_u32.to_be_bytes());
        png.extend(480_u32.to_be_bytes());
        assert_eq!(png_size(&png), Some((640, 480)));
    }
}
